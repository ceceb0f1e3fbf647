//! Per-stage benchmarks of the tracker core on the sizes of the dev
//! sequences: `cargo bench -p ibri-tracker --bench stages`. The whole
//! update on real frames, per stage, is `ibri bench`.

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use ibri_proto::PixelFormat;

use ibri_tracker::detect::{refine_peak, NewtonScratch};
use ibri_tracker::features::fhog::Fhog;
use ibri_tracker::fft::Fft2;
use ibri_tracker::filter::{Admm, Crop};
use ibri_tracker::real_dft::RealDft2;
use ibri_tracker::sample::Sampler;
use ibri_tracker::{Frame, Params};
use rustfft::num_complex::Complex32;

/// Grid side and filter support (rows, cols) of S0601 and of boat1.
const GRIDS: [(usize, usize, usize); 2] = [(38, 8, 6), (50, 14, 6)];
/// Feature channels of a colour sequence (fHOG 31 + Color Names 10 + gray).
const CHANNELS: usize = 42;

fn noise(len: usize, seed: u32) -> Vec<f32> {
    let mut s = seed.wrapping_mul(2654435761).max(1);
    (0..len)
        .map(|_| {
            s ^= s << 13;
            s ^= s >> 17;
            s ^= s << 5;
            (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5
        })
        .collect()
}

fn spectrum(fft: &mut Fft2, n: usize, seed: u32) -> Vec<Complex32> {
    let mut a: Vec<Complex32> = noise(n * n, seed)
        .into_iter()
        .map(|v| Complex32::new(v, 0.0))
        .collect();
    fft.forward(&mut a);
    a
}

fn fft(c: &mut Criterion) {
    let mut g = c.benchmark_group("fft");
    for (n, _, _) in GRIDS {
        let mut fft = Fft2::new(n);
        let mut a = spectrum(&mut fft, n, 1);
        g.bench_function(BenchmarkId::new("forward", n), |bench| {
            bench.iter(|| fft.forward(&mut a))
        });
        let (x, y, window) = (noise(n * n, 3), noise(n * n, 4), noise(n * n, 5));
        let mut dft = RealDft2::new(n);
        let mut out = vec![Complex32::default(); 2 * n * n];
        g.bench_function(BenchmarkId::new("real_pair", n), |bench| {
            bench.iter(|| dft.forward_pair((&x, &y), &window, &mut out))
        });
    }
}

fn admm(c: &mut Criterion) {
    let params = Params::default();
    let mut g = c.benchmark_group("admm");
    for (n, rows, cols) in GRIDS {
        let mut fft = Fft2::new(n);
        let x: Vec<Complex32> = (0..CHANNELS as u32)
            .flat_map(|d| spectrum(&mut fft, n, 10 + d))
            .collect();
        let y = spectrum(&mut fft, n, 3);
        let hist = spectrum(&mut fft, n, 4);
        let mut admm = Admm::new(n, CHANNELS, Crop::centred(n, rows, cols));
        g.bench_function(BenchmarkId::new("train", n), |bench| {
            bench.iter(|| admm.train(&x, &y, &hist, 1.726187307, &params))
        });
    }
}

fn newton(c: &mut Criterion) {
    let mut g = c.benchmark_group("newton");
    for (n, _, _) in GRIDS {
        let mut fft = Fft2::new(n);
        // A smooth peak off the grid, as real responses have.
        let mut resp = vec![Complex32::default(); n * n];
        for r in 0..n {
            for col in 0..n {
                let (dr, dc) = (r as f32 - 3.3, col as f32 - 2.6);
                resp[r * n + col] = Complex32::new((-(dr * dr + dc * dc) / 8.0).exp(), 0.0);
            }
        }
        let spatial: Vec<f32> = resp.iter().map(|z| z.re).collect();
        fft.forward(&mut resp);
        let mut scratch = NewtonScratch::default();
        g.bench_function(BenchmarkId::new("refine_peak", n), |bench| {
            bench.iter(|| refine_peak(&resp, &spatial, n, 5, &mut scratch))
        });
    }
}

fn features(c: &mut Criterion) {
    let (w, h) = (1280, 720);
    let img: Vec<u8> = noise(w * h * 3, 7)
        .into_iter()
        .map(|v| ((v + 0.5) * 255.0) as u8)
        .collect();
    let frame = Frame::packed(&img, w, h, PixelFormat::Rgb8).expect("frame");
    let mut g = c.benchmark_group("features");
    for (n, _, _) in GRIDS {
        let side = 4 * n;
        let mut sampler = Sampler::default();
        let mut patch = Vec::new();
        // A patch 1.6 times the support, shrunk as for a large target.
        let raw = side * 8 / 5;
        g.bench_function(BenchmarkId::new("sample", side), |bench| {
            bench.iter(|| {
                sampler.sample(&frame, [360, 640], [raw, raw], [side, side], 3, &mut patch)
            })
        });
        let mut fhog = Fhog::default();
        let mut out = vec![0.0f32; 31 * n * n];
        g.bench_function(BenchmarkId::new("fhog", side), |bench| {
            bench.iter(|| fhog.compute(&patch, side, side, 3, &mut out))
        });
    }
    // One of the scale filter's 33 samples per frame: a small target's
    // scale model (23 x 20 pixels, 5 x 5 cells).
    let (mh, mw) = (23, 20);
    let mut sampler = Sampler::default();
    let mut patch = Vec::new();
    sampler.sample(&frame, [360, 640], [mh, mw], [mh, mw], 3, &mut patch);
    let mut fhog = Fhog::default();
    let mut out = vec![0.0f32; 31 * (mh / 4) * (mw / 4)];
    g.bench_function(BenchmarkId::new("fhog", format!("{mh}x{mw}")), |bench| {
        bench.iter(|| fhog.compute(&patch, mh, mw, 3, &mut out))
    });
    // One scale sample at factor 1.3, whole-pixel (spec 10) and exact
    // (`scale_subpixel`), of that small target and of boat1's 155 x 319
    // pixel one (its model 15 x 32).
    for (name, size, model) in [
        ("small", [29.9, 26.0], [mh, mw]),
        ("large", [201.5, 414.7], [15, 32]),
    ] {
        let whole = size.map(|v| v as usize);
        g.bench_function(BenchmarkId::new("scale_sample", name), |bench| {
            bench.iter(|| sampler.sample(&frame, [360, 640], whole, model, 3, &mut patch))
        });
        g.bench_function(BenchmarkId::new("scale_sample_exact", name), |bench| {
            bench.iter(|| sampler.sample_exact(&frame, [360.3, 640.6], size, model, 3, &mut patch))
        });
    }
}

criterion_group!(stages, fft, admm, newton, features);
criterion_main!(stages);
