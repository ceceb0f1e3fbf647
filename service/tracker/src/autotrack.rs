//! AutoTrack's filter (Li et al., "AutoTrack: Towards High-Performance
//! Visual Tracking for UAV with Automatic Spatio-Temporal Regularization",
//! CVPR 2020; docs/autotrack.md): trained on the current sample alone by an
//! ADMM with a spatial weight and a temporal term towards the previous
//! filter (STRCF's), both set on every frame from how the response varies
//! between frames. The sequence of operations is the authors' code's
//! (`AutoTrack_optimized.m`), quirks included; docs/autotrack.md lists them.

use std::ops::Range;

use rustfft::num_complex::Complex32;

use super::crop_dft::CropDft;
use super::detect::signed_index;
use super::filter::Crop;
use super::params::Params;
use super::planes::Planes;
use super::simd::MulAdd;

/// The code divides the response variation's spectral norm by this.
const VARIATION_SCALE: f64 = 1e4;

/// AutoTrack's filter and the state it is refined from.
#[derive(Debug)]
pub(crate) struct SpatioTemporal {
    n: usize,
    channels: usize,
    /// The learned filter (channels x n x n spectra).
    pub(crate) filter: Vec<Complex32>,
    /// The training's arrays, channels x n x n (n x n for the per-bin
    /// ones) as planes in the projection's layout (transposed for a tall
    /// target; every step but the transforms is per bin): the sample and
    /// the label, the filter being trained and the previous frame's, which
    /// the temporal term pulls towards, the ADMM's auxiliary filter and
    /// multiplier.
    x: Planes,
    yhat: Planes,
    g: Planes,
    previous: Planes,
    h: Planes,
    l: Planes,
    /// Per bin: sum_d |x_d|^2 and sum_d conj(x_d) times the previous
    /// filter, the auxiliary filter and the multiplier.
    sxx: Vec<f32>,
    sxp: Planes,
    sxh: Planes,
    sxl: Planes,
    shared: Planes,
    /// Scratch of [`shift_spectra`].
    pub(crate) phases: Vec<Complex32>,
    /// The spatial step on the target's cells, one channel at a time: the
    /// step's input and the DFT of its support part, and the support's
    /// values.
    projection: CropDft,
    plane: Planes,
    output: Planes,
    support: Planes,
    /// Spatial weight on the target's cells, in the projection's support
    /// order; it is `spatial_weight_max` everywhere else.
    weight: Vec<f32>,
    /// Per support cell, the spatial step's factor there less the one
    /// outside.
    excess: Vec<f32>,
    /// The previous response (n x n) and, once there is one, the
    /// displacement (cells) it pointed at.
    previous_response: Vec<f32>,
    previous_disp: Option<[f64; 2]>,
    /// The response variation between the last two frames.
    variation: Vec<f32>,
    /// Scratch of the variation's norm.
    norm: Vec<f64>,
    /// The temporal penalty's reference for the current frame, from the
    /// third frame on.
    reference: Option<f64>,
    /// Whether the current frame is learnt (its global variation is below
    /// `variation_threshold`).
    pub(crate) learn: bool,
}

impl SpatioTemporal {
    /// For an `n x n` grid of `channels` channels whose target covers the
    /// cells of `region`.
    /// `yhat` is the label spectrum (n x n).
    pub(crate) fn new(
        n: usize,
        channels: usize,
        region: Crop,
        yhat: &[Complex32],
        p: &Params,
    ) -> SpatioTemporal {
        let t = n * n;
        let z = Complex32::default();
        let mut projection = CropDft::new(n, region);
        let cells = projection.support_len();
        let mut label = Planes::zeros(t);
        projection.load(&mut label, yhat);
        SpatioTemporal {
            n,
            channels,
            filter: vec![z; channels * t],
            x: Planes::zeros(channels * t),
            yhat: label,
            g: Planes::zeros(channels * t),
            previous: Planes::zeros(channels * t),
            h: Planes::zeros(channels * t),
            l: Planes::zeros(channels * t),
            sxx: vec![0.0; t],
            sxp: Planes::zeros(t),
            sxh: Planes::zeros(t),
            sxl: Planes::zeros(t),
            shared: Planes::zeros(t),
            phases: Vec::with_capacity(2 * n),
            projection,
            plane: Planes::zeros(t),
            output: Planes::zeros(t),
            support: Planes::zeros(cells),
            weight: vec![p.spatial_weight_min as f32; cells],
            excess: vec![0.0; cells],
            previous_response: vec![0.0; t],
            previous_disp: None,
            variation: vec![0.0; t],
            norm: vec![0.0; 3 * n],
            reference: None,
            learn: true,
        }
    }

    /// Takes the response of the current frame and the displacement it
    /// points at (cells), and from its variation against the previous
    /// frame's sets the temporal reference, the spatial weight inside the
    /// target and whether this frame is learnt.
    pub(crate) fn observe(&mut self, response: &[f32], disp: [f64; 2], p: &Params) {
        let n = self.n;
        let wrap = |i: i64| i.rem_euclid(n as i64) as usize;
        self.learn = true;
        if let Some(at) = self.previous_disp {
            let before = &self.previous_response;
            // Both maps moved so that their peaks sit at the origin.
            let (fr, fc) = (disp[0].floor() as i64, disp[1].floor() as i64);
            let (pr, pc) = (at[0].floor() as i64, at[1].floor() as i64);
            for r in 0..n as i64 {
                for c in 0..n as i64 {
                    let now = response[wrap(r + fr) * n + wrap(c + fc)];
                    let then = before[wrap(r + pr) * n + wrap(c + pc)];
                    self.variation[r as usize * n + c as usize] = ((now - then) / then).abs();
                }
            }
            let global = spectral_norm(&self.variation, n, &mut self.norm) / VARIATION_SCALE;
            if global < p.variation_threshold {
                self.reference =
                    Some(p.temporal_reference / (1.0 + (p.temporal_nu * global).ln_1p()));
            } else {
                self.learn = false;
            }
            // The local variation, centred like the weight, inside the target.
            let half = (n / 2) as i64;
            for (k, weight) in self.weight.iter_mut().enumerate() {
                let (r, c) = self.projection.support_cell(k);
                let v = self.variation[wrap(r as i64 - half) * n + wrap(c as i64 - half)];
                let w = p.spatial_delta * (v as f64).ln_1p();
                // A flat previous response divides by zero: no trust there.
                *weight = if w.is_finite() {
                    w as f32
                } else {
                    p.spatial_weight_max as f32
                };
            }
        }
        self.previous_response.copy_from_slice(response);
        self.previous_disp = Some(disp);
    }

    simd_dispatch! {
    /// Trains the filter on the sample spectrum `x` (channels x n x n);
    /// `first` on the tracker's first frame, which has no previous filter
    /// to keep to.
    pub(crate) fn train / train_avx512 / train_avx2 / train_any<M>(
        &mut self,
        x: &[Complex32],
        p: &Params,
        first: bool,
    ) {
        let t = self.n * self.n;
        let tf = t as f64;
        self.projection.load(&mut self.x, x);
        // The products below are Complex32's, spelled out on the planes in
        // the same order (planes.rs), so the numbers are the interleaved
        // code's.
        let (xr, xi) = (&self.x.re, &self.x.im);
        self.sxx.fill(0.0);
        self.sxp.clear();
        for d in 0..self.channels {
            let r = d * t..(d + 1) * t;
            let (xr, xi) = (&xr[r.clone()], &xi[r.clone()]);
            for ((s, &r), &i) in self.sxx.iter_mut().zip(xr).zip(xi) {
                *s += r * r + i * i;
            }
            add_conj_product(self.sxp.all_mut(), (xr, xi), self.previous.range(r));
        }
        // With h = l = 0 (the first iteration does not read them) their
        // sums with the sample are 0 too.
        self.sxh.clear();
        self.sxl.clear();
        let mut gamma = p.admm_mu0;
        let mut mu = if first { 0.0 } else { p.temporal_reference };
        for iter in 1..=p.admm_iterations {
            // Subproblem g: Sherman-Morrison at every bin.
            let a = gamma + mu;
            let (k_y, k_l, k_h, k_p) = (
                (1.0 / (tf * a)) as f32,
                (1.0 / a) as f32,
                (gamma / a) as f32,
                (mu / a) as f32,
            );
            // Per bin, what every channel's solution shares: the label's
            // factor and the Sherman-Morrison term over B = Sxx + T a.
            let b_add = (tf * a) as f32;
            let (yr, yi) = self.yhat.all();
            let (pr, pi) = self.sxp.all();
            let (lr, li) = self.sxl.all();
            let (hr, hi) = self.sxh.all();
            let (cr, ci) = self.shared.all_mut();
            for i in 0..t {
                let sxx = self.sxx[i];
                let b = sxx + b_add;
                let common_r = yr[i] * sxx * k_y + pr[i] * k_p - lr[i] * k_l + hr[i] * k_h;
                let common_i = yi[i] * sxx * k_y + pi[i] * k_p - li[i] * k_l + hi[i] * k_h;
                (cr[i], ci[i]) = (yr[i] * k_y - common_r / b, yi[i] * k_y - common_i / b);
            }
            // The filter is the last g: the last iteration's h, l and mu
            // would not be read.
            let last = iter == p.admm_iterations;
            // Subproblem h: h = s IDFT(q) with q = gamma (g + l) and the
            // cell's factor s = T / (lambda w^2 + gamma T). Outside the
            // target s is one constant s_out, so DFT(h) = s_out q +
            // DFT(P((s - s_out) IDFT(q))), P keeping the target's cells:
            // the pruned transforms of the support instead of two full 2-D
            // DFTs per channel (equal up to rounding). Each channel's g, h,
            // multiplier and share of the next iteration's sums with the
            // sample are computed while the channel is in cache.
            let factor = |w: f64| tf / (p.admm_lambda * w * w + gamma * tf);
            let outside = factor(p.spatial_weight_max);
            if !last {
                for (e, &w) in self.excess.iter_mut().zip(&self.weight) {
                    *e = (factor(w as f64) - outside) as f32;
                }
                self.sxh.clear();
                self.sxl.clear();
            }
            let step = Step {
                k_l,
                k_h,
                k_p,
                gamma: gamma as f32,
                outside: outside as f32,
                last,
            };
            for d in 0..self.channels {
                if iter == 1 {
                    self.channel_step::<M, true>(d * t..(d + 1) * t, step);
                } else {
                    self.channel_step::<M, false>(d * t..(d + 1) * t, step);
                }
            }
            if last {
                break;
            }
            // Subproblem mu, as the code computes it: from one element, the
            // one at the channel count's linear (column-major) index.
            if let Some(reference) = self.reference.filter(|_| !first) {
                let k = self.channels - 1;
                let at = self.projection.index(k % self.n, k / self.n);
                let (dr, di) = (
                    self.g.re[at] - self.previous.re[at],
                    self.g.im[at] - self.previous.im[at],
                );
                let z = (dr * dr + di * di) as f64 / (2.0 * p.temporal_epsilon);
                mu = reference - z;
            }
            gamma = (p.admm_beta * gamma).min(p.admm_mu_max);
        }
        // The filter becomes the previous one; the g-step overwrites the
        // other array whole before reading it.
        std::mem::swap(&mut self.g, &mut self.previous);
        self.projection.store(&self.previous, &mut self.filter);
    }
    }

    /// One iteration's g-step for the channel at `r` and, but in the last
    /// iteration, its h-step, multiplier and share of the next iteration's
    /// sums with the sample, while the channel is in cache. `FIRST`: h = l
    /// = 0, not read.
    #[inline(always)]
    fn channel_step<M: MulAdd, const FIRST: bool>(&mut self, r: Range<usize>, step: Step) {
        let t = r.len();
        let Step {
            k_l,
            k_h,
            k_p,
            gamma,
            outside,
            last,
        } = step;
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r.clone()]);
        let (pr, pi) = (&self.previous.re[r.clone()], &self.previous.im[r.clone()]);
        let (sr, si) = self.shared.all();
        let (hr, hi) = self.h.range_mut(r.clone());
        let (lr, li) = self.l.range_mut(r.clone());
        let (gr, gi) = self.g.range_mut(r);
        let (qr, qi) = self.plane.all_mut();
        for i in 0..t {
            let xs_r = xr[i] * sr[i] - xi[i] * si[i];
            let xs_i = xr[i] * si[i] + xi[i] * sr[i];
            let (l_r, l_i, h_r, h_i) = if FIRST {
                (0.0, 0.0, 0.0, 0.0)
            } else {
                (lr[i], li[i], hr[i], hi[i])
            };
            gr[i] = xs_r - l_r * k_l + h_r * k_h + pr[i] * k_p;
            gi[i] = xs_i - l_i * k_l + h_i * k_h + pi[i] * k_p;
            (qr[i], qi[i]) = ((gr[i] + l_r) * gamma, (gi[i] + l_i) * gamma);
        }
        if last {
            return;
        }
        let (re, im) = self.projection.inverse::<M>(self.plane.all());
        let (sr, si) = self.support.all_mut();
        for (k, &e) in self.excess.iter().enumerate() {
            (sr[k], si[k]) = (re[k] * e, im[k] * e);
        }
        self.projection
            .forward::<M>(self.support.all(), self.output.all_mut());
        let (qr, qi) = self.plane.all();
        let (mr, mi) = self.output.all();
        for i in 0..t {
            (hr[i], hi[i]) = (qr[i] * outside + mr[i], qi[i] * outside + mi[i]);
            let (l_r, l_i) = if FIRST { (0.0, 0.0) } else { (lr[i], li[i]) };
            lr[i] = l_r + (gr[i] - hr[i]) * gamma;
            li[i] = l_i + (gi[i] - hi[i]) * gamma;
        }
        add_conj_product(self.sxh.all_mut(), (xr, xi), (hr, hi));
        add_conj_product(self.sxl.all_mut(), (xr, xi), (lr, li));
    }
}

/// The constants of one iteration: the g-step's factors of the
/// multiplier, the auxiliary filter and the previous filter, the penalty,
/// the spatial step's factor outside the target and whether the iteration
/// is the last.
#[derive(Debug, Clone, Copy)]
struct Step {
    k_l: f32,
    k_h: f32,
    k_p: f32,
    gamma: f32,
    outside: f32,
    last: bool,
}

/// `s += conj(x) y` per bin, with Complex32's operations in its order.
#[inline(always)]
fn add_conj_product(s: (&mut [f32], &mut [f32]), x: (&[f32], &[f32]), y: (&[f32], &[f32])) {
    let ((sr, si), (xr, xi), (yr, yi)) = (s, x, y);
    for i in 0..sr.len() {
        sr[i] += xr[i] * yr[i] - -xi[i] * yi[i];
        si[i] += xr[i] * yi[i] + -xi[i] * yr[i];
    }
}

/// Moves a sample's spectra (channels x n x n) by `shift` (rows, cols;
/// radians per unit frequency), as a translation of the patch would;
/// `phases` is scratch.
pub(crate) fn shift_spectra(
    x: &mut [Complex32],
    n: usize,
    shift: [f64; 2],
    phases: &mut Vec<Complex32>,
) {
    phases.clear();
    for s in shift {
        phases.extend((0..n).map(|k| {
            let z = rustfft::num_complex::Complex64::from_polar(1.0, s * signed_index(k, n) as f64);
            Complex32::new(z.re as f32, z.im as f32)
        }));
    }
    let (ey, ex) = phases.split_at(n);
    for channel in x.chunks_exact_mut(n * n) {
        for (row, &ey) in channel.chunks_exact_mut(n).zip(ey) {
            for (x, &ex) in row.iter_mut().zip(ex) {
                *x = *x * ey * ex;
            }
        }
    }
}

/// Largest singular value of the `n x n` row-major matrix `a` (MATLAB's
/// `norm(a)`), by power iteration on `a^T a`; infinite if `a` holds a
/// non-finite value. `scratch` holds `3 n` values.
fn spectral_norm(a: &[f32], n: usize, scratch: &mut [f64]) -> f64 {
    if a.iter().any(|v| !v.is_finite()) {
        return f64::INFINITY;
    }
    let (v, rest) = scratch.split_at_mut(n);
    let (u, w) = rest.split_at_mut(n);
    v.fill(1.0 / (n as f64).sqrt());
    let mut last = 0.0;
    for _ in 0..200 {
        for (r, u) in u.iter_mut().enumerate() {
            *u = a[r * n..(r + 1) * n]
                .iter()
                .zip(&*v)
                .map(|(&x, y)| x as f64 * y)
                .sum();
        }
        w.fill(0.0);
        for (r, &ur) in u.iter().enumerate() {
            for (w, &x) in w.iter_mut().zip(&a[r * n..(r + 1) * n]) {
                *w += x as f64 * ur;
            }
        }
        let s = w.iter().map(|x| x * x).sum::<f64>().sqrt();
        if s == 0.0 {
            return 0.0;
        }
        v.iter_mut().zip(&*w).for_each(|(v, w)| *v = w / s);
        if (s - last).abs() <= 1e-12 * s {
            return s.sqrt();
        }
        last = s;
    }
    last.sqrt()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fft::Fft2;
    use crate::presets;
    use crate::simd::noise_spectrum;

    #[test]
    fn spectral_norm_matches_known_matrices() {
        // diag(3, 1) and a rank-one matrix u v^T of norm |u| |v|.
        let s = &mut [0.0; 9];
        assert!((spectral_norm(&[3.0, 0.0, 0.0, 1.0], 2, s) - 3.0).abs() < 1e-9);
        let (u, v) = ([1.0f32, 2.0, 2.0], [2.0f32, 0.0, 1.0]);
        let a: Vec<f32> = u
            .iter()
            .flat_map(|&x| v.iter().map(move |&y| x * y))
            .collect();
        assert!((spectral_norm(&a, 3, s) - 3.0 * 5f64.sqrt()).abs() < 1e-6);
        assert_eq!(
            spectral_norm(&[f32::NAN, 0.0, 0.0, 1.0], 2, s),
            f64::INFINITY
        );
    }

    #[test]
    fn shifting_spectra_translates_the_signal() {
        // A delta at (1, 2) moved by (2, -1) cells lands at (3, 1).
        let n = 8;
        let mut fft = Fft2::new(n);
        let mut x = vec![Complex32::default(); n * n];
        x[n + 2] = Complex32::new(1.0, 0.0);
        fft.forward(&mut x);
        let tau = 2.0 * std::f64::consts::PI / n as f64;
        shift_spectra(&mut x, n, [-2.0 * tau, tau], &mut Vec::new());
        fft.inverse(&mut x);
        let peak = (0..n * n)
            .max_by(|&a, &b| x[a].re.total_cmp(&x[b].re))
            .unwrap();
        assert_eq!(peak, 3 * n + 1);
        assert!((x[peak].re - 1.0).abs() < 1e-5);
    }

    /// A vector copy of `train`.
    #[cfg(target_arch = "x86_64")]
    type Copy = unsafe fn(&mut SpatioTemporal, &[Complex32], &Params, bool);

    /// `copy` learns the filters of the portable code with fused
    /// multiply-adds to the bit, on a first frame and on one after it
    /// (temporal term and a spatial weight refined from a response), for a
    /// wide and a tall (transposed) target.
    #[cfg(target_arch = "x86_64")]
    fn trains_as_the_portable_code_with_fused_multiply_adds(copy: Copy) {
        use crate::simd::{bits, Fused};
        let (n, d) = (13, 5);
        let t = n * n;
        let p = presets::load("autotrack", &[]).unwrap();
        let yhat = noise_spectrum(t, 7);
        let response: Vec<f32> = crate::simd::noise_bytes(t, 8)
            .iter()
            .map(|&b| b as f32 / 255.0)
            .collect();
        let flat = |q: &[Complex32]| q.iter().flat_map(|v| [v.re, v.im]).collect::<Vec<_>>();
        for (fh, fw) in [(4, 6), (7, 3)] {
            let region = Crop::centred(n, fh, fw);
            let [mut portable, mut vector] =
                [(); 2].map(|_| SpatioTemporal::new(n, d, region, &yhat, &p));
            for (frame, seed) in [(0, 1), (1, 2)] {
                let x = noise_spectrum(d * t, seed);
                if frame > 0 {
                    portable.observe(&response, [1.0, -2.0], &p);
                    vector.observe(&response, [1.0, -2.0], &p);
                }
                portable.train_any::<Fused>(&x, &p, frame == 0);
                // SAFETY: the CPU has the copy's instruction sets (the
                // callers are ignored elsewhere).
                unsafe { copy(&mut vector, &x, &p, frame == 0) };
                let what = format!("target {fh} x {fw}, frame {frame}");
                assert_eq!(
                    bits(&flat(&portable.filter)),
                    bits(&flat(&vector.filter)),
                    "{what}"
                );
            }
        }
    }

    vector_copy_tests! {
        trains_as_the_portable_code_with_fused_multiply_adds:
            avx2_copy_trains_as_the_portable_code_with_fused_multiply_adds(SpatioTemporal::train_avx2),
            avx512_copy_trains_as_the_portable_code_with_fused_multiply_adds(SpatioTemporal::train_avx512)
    }
}
