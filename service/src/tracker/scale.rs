//! DSST-style scale estimation (spec 10): a 1-D correlation filter over
//! `scale_count` fHOG samples of the target at geometrically spaced sizes.

use std::sync::Arc;

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftPlanner};

use super::features::fhog::{cells, Fhog, HOG_CHANNELS};
use super::frame::Frame;
use super::params::Params;
use super::sample::Sampler;

/// Smallest scale-model side in pixels: two HOG cells (spec 14).
const MIN_MODEL_SIDE: usize = 8;

/// Symmetric Hann window of length `n` (for even `n`, the code's Hann of
/// length `n + 1` without its first sample).
fn hann(n: usize) -> Vec<f64> {
    let tau = 2.0 * std::f64::consts::PI;
    if n == 1 {
        return vec![1.0];
    }
    if n % 2 == 1 {
        (0..n)
            .map(|k| 0.5 * (1.0 - (tau * k as f64 / (n - 1) as f64).cos()))
            .collect()
    } else {
        (1..=n)
            .map(|k| 0.5 * (1.0 - (tau * k as f64 / n as f64).cos()))
            .collect()
    }
}

/// The scale filter of one tracker.
pub(crate) struct ScaleFilter {
    factors: Vec<f64>,
    window: Vec<f64>,
    label: Vec<Complex64>,
    /// Scale model size (rows, cols) in pixels.
    model: [usize; 2],
    pub(crate) min_factor: f64,
    pub(crate) max_factor: f64,
    lambda: f64,
    /// Feature length per scale.
    len: usize,
    /// Model numerator (`len x count`, row-major) and denominator.
    num: Vec<Complex64>,
    den: Vec<f64>,
    /// Spectrum of the current sample, `len x count`.
    xs: Vec<Complex64>,
    response: Vec<Complex64>,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    scratch: Vec<Complex64>,
    sampler: Sampler,
    fhog: Fhog,
    patch: Vec<u8>,
    hog: Vec<f32>,
}

impl std::fmt::Debug for ScaleFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScaleFilter")
            .field("model", &self.model)
            .field("len", &self.len)
            .finish()
    }
}

impl ScaleFilter {
    /// `target` is the initial target size (rows, cols) in pixels, `base` the
    /// base target size, `support` the translation sample side, `image` the
    /// frame size (rows, cols).
    pub(crate) fn new(
        p: &Params,
        target: [f64; 2],
        base: [f64; 2],
        support: usize,
        image: [usize; 2],
    ) -> ScaleFilter {
        let count = p.scale_count;
        let step = p.scale_step;
        let mid = count.div_ceil(2) as f64;
        let factors = (0..count)
            .map(|j| step.powf(mid - (j + 1) as f64))
            .collect();
        let sigma = (count as f64).sqrt() * p.scale_sigma_factor;
        let mut label: Vec<Complex64> = (0..count)
            .map(|j| {
                Complex64::new(
                    (-0.5 * ((j + 1) as f64 - mid).powi(2) / (sigma * sigma)).exp(),
                    0.0,
                )
            })
            .collect();
        let mut planner = FftPlanner::new();
        let forward = planner.plan_fft_forward(count);
        let inverse = planner.plan_fft_inverse(count);
        let mut scratch = vec![
            Complex64::default();
            forward
                .get_inplace_scratch_len()
                .max(inverse.get_inplace_scratch_len())
        ];
        forward.process_with_scratch(&mut label, &mut scratch);
        let area = target[0] * target[1];
        let model_factor = if area > p.scale_model_max_area {
            (p.scale_model_max_area / area).sqrt()
        } else {
            p.scale_model_factor
        };
        let model = [
            ((target[0] * model_factor).floor() as usize).max(MIN_MODEL_SIDE),
            ((target[1] * model_factor).floor() as usize).max(MIN_MODEL_SIDE),
        ];
        let ln = step.ln();
        let min_factor = step.powf(((5.0 / support as f64).ln() / ln).ceil());
        let room = (image[0] as f64 / base[0]).min(image[1] as f64 / base[1]);
        let max_factor = step.powf((room.ln() / ln).floor());
        let len = HOG_CHANNELS * cells(model[0]) * cells(model[1]);
        ScaleFilter {
            factors,
            window: hann(count),
            label,
            model,
            min_factor,
            max_factor,
            lambda: p.scale_lambda,
            len,
            num: vec![Complex64::default(); len * count],
            den: vec![0.0; count],
            xs: vec![Complex64::default(); len * count],
            response: vec![Complex64::default(); count],
            forward,
            inverse,
            scratch,
            sampler: Sampler::default(),
            fhog: Fhog::default(),
            patch: Vec::new(),
            hog: vec![0.0; len],
        }
    }

    pub(crate) fn factor(&self, j: usize) -> f64 {
        self.factors[j]
    }

    /// Model denominator at scale-DFT bin `j`.
    #[cfg(test)]
    pub(crate) fn den(&self, j: usize) -> f64 {
        self.den[j]
    }

    /// Samples the scale pyramid at `pos` (1-based, row/col) for scale
    /// factor `csf` into `self.xs` (spec 10.2).
    pub(crate) fn sample(
        &mut self,
        frame: &Frame<'_>,
        pos: [f64; 2],
        base: [f64; 2],
        csf: f64,
        channels: usize,
    ) {
        let count = self.factors.len();
        let centre = [pos[0].floor() as i64, pos[1].floor() as i64];
        for j in 0..count {
            let w = self.window[j];
            if w == 0.0 {
                // The window zeroes the extreme scales: their features never count.
                for l in 0..self.len {
                    self.xs[l * count + j] = Complex64::default();
                }
                continue;
            }
            let size = [
                ((base[0] * csf * self.factors[j]).floor() as usize).max(1),
                ((base[1] * csf * self.factors[j]).floor() as usize).max(1),
            ];
            self.sampler
                .sample(frame, centre, size, self.model, channels, &mut self.patch);
            self.fhog.compute(
                &self.patch,
                self.model[0],
                self.model[1],
                channels,
                &mut self.hog,
            );
            for (l, &v) in self.hog.iter().enumerate() {
                self.xs[l * count + j] = Complex64::new(v as f64 * w, 0.0);
            }
        }
        for row in self.xs.chunks_exact_mut(count) {
            self.forward.process_with_scratch(row, &mut self.scratch);
        }
    }

    /// Blends the current sample into the model (rate 1 replaces it).
    pub(crate) fn learn(&mut self, rate: f64) {
        let count = self.factors.len();
        let keep = 1.0 - rate;
        for j in 0..count {
            let mut d = 0.0;
            for l in 0..self.len {
                let x = self.xs[l * count + j];
                let i = l * count + j;
                self.num[i] = self.num[i] * keep + self.label[j] * x.conj() * rate;
                d += x.norm_sqr();
            }
            self.den[j] = self.den[j] * keep + d * rate;
        }
    }

    /// Index of the best scale for the current sample (first maximum).
    pub(crate) fn detect(&mut self) -> usize {
        let count = self.factors.len();
        self.response.fill(Complex64::default());
        for (num, xs) in self
            .num
            .chunks_exact(count)
            .zip(self.xs.chunks_exact(count))
        {
            for j in 0..count {
                self.response[j] += num[j] * xs[j];
            }
        }
        for j in 0..count {
            self.response[j] /= self.den[j] + self.lambda;
        }
        self.inverse
            .process_with_scratch(&mut self.response, &mut self.scratch);
        let mut best = 0;
        for j in 1..count {
            if self.response[j].re > self.response[best].re {
                best = j;
            }
        }
        best
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::Frame;

    /// A smooth texture, rendered zoomed by `zoom` about `(cy, cx)`.
    fn textured(zoom: f64, cy: f64, cx: f64) -> Vec<u8> {
        let (h, w) = (200usize, 200usize);
        let mut img = vec![0u8; h * w];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = ((y as f64 - cy) / zoom, (x as f64 - cx) / zoom);
                let t = (u * 0.31).sin() * (v * 0.23).cos()
                    + (u * 0.11 + v * 0.17).sin()
                    + ((u - v) * 0.41).cos() * 0.5;
                img[y * w + x] = (128.0 + 50.0 * t) as u8;
            }
        }
        img
    }

    #[test]
    fn picks_the_scale_of_a_zoomed_target() {
        let p = crate::presets::load("ibri-reference", &[]).unwrap();
        let (cy, cx) = (100.0, 100.0);
        let frame0 = textured(1.0, cy, cx);
        let f0 = Frame::packed(&frame0, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
        let target = [40.0, 40.0];
        let mut s = ScaleFilter::new(&p, target, target, 200, [200, 200]);
        // 1-based centre of the zoom origin.
        let pos = [cy + 1.0, cx + 1.0];
        s.sample(&f0, pos, target, 1.0, 1);
        s.learn(1.0);
        for steps in [-8i32, -3, -1, 0, 2, 5, 8] {
            let zoom = p.scale_step.powi(steps);
            let img = textured(zoom, cy, cx);
            let f = Frame::packed(&img, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
            // As over consecutive frames: detect, apply, until the filter
            // sees no further change. The first step already points the right way.
            let mut csf = 1.0;
            for round in 0..20 {
                s.sample(&f, pos, target, csf, 1);
                let j = s.detect();
                if round == 0 {
                    assert_eq!(
                        (j as i32 - 16).signum(),
                        -steps.signum(),
                        "zoom 1.03^{steps}: first step {j}"
                    );
                }
                if j == 16 {
                    break;
                }
                csf *= s.factor(j);
            }
            let found = csf.ln() / p.scale_step.ln();
            assert!(
                (found - steps as f64).abs() <= 1.0 + 1e-9,
                "zoom 1.03^{steps}: converged to 1.03^{found:.2}"
            );
        }
    }

    #[test]
    fn constants_match_spec_17_1() {
        let p = crate::presets::load("ibri-reference", &[]).unwrap();
        let base = [32.17141588429083, 27.975144247209414];
        let s = ScaleFilter::new(&p, [23.0, 20.0], base, 152, [540, 1024]);
        assert!((s.factor(0) - 1.6047064390987882).abs() < 1e-12);
        assert_eq!(s.factor(16), 1.0);
        assert!((s.factor(32) - 0.6231669392201139).abs() < 1e-12);
        assert!((s.window[1] - 0.009607359798384785).abs() < 1e-12 && s.window[16] == 1.0);
        assert_eq!((s.model, s.len), ([23, 20], 775));
        assert!((s.min_factor - 0.033397899914836646).abs() < 1e-12);
        assert!((s.max_factor - 16.578160770533067).abs() < 1e-9);
    }
}
