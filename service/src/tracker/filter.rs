//! Filter training: the ADMM of the BACF/ARCF family with IBRI's interval
//! term (spec 8.4), on Fourier-domain features.

use rustfft::num_complex::Complex32;

use super::crop_dft::CropDft;
#[cfg(test)]
use super::fft::Fft2;
use super::params::Params;
use super::planes::Planes;
use super::simd::MulAdd;

/// The target-sized support of the filter (matrix P of the paper), centred
/// in the `n x n` grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Crop {
    pub r0: usize,
    pub c0: usize,
    pub rows: usize,
    pub cols: usize,
}

impl Crop {
    /// `(fh, fw)` cells, clamped to 1..=n (spec 14).
    pub fn centred(n: usize, fh: usize, fw: usize) -> Crop {
        let (rows, cols) = (fh.clamp(1, n), fw.clamp(1, n));
        Crop {
            r0: n / 2 - rows / 2,
            c0: n / 2 - cols / 2,
            rows,
            cols,
        }
    }

    /// The same support on the transposed grid.
    pub fn transposed(&self) -> Crop {
        Crop {
            r0: self.c0,
            c0: self.r0,
            rows: self.cols,
            cols: self.rows,
        }
    }

    /// Whether cell `(r, c)` lies in the support (the tests' reference masks).
    #[cfg(test)]
    pub(crate) fn contains(&self, r: usize, c: usize) -> bool {
        (self.r0..self.r0 + self.rows).contains(&r) && (self.c0..self.c0 + self.cols).contains(&c)
    }
}

/// ADMM state and buffers, sized once per tracker. The iterations run on
/// [`Planes`]; the inputs and the filter are interleaved like every other
/// spectrum of the tracker. Each iteration is one pass over the channels
/// that does every per-channel step on one channel before the next, so the
/// working set of a pass is one channel's arrays (a few tens of KiB) rather
/// than all of them (MiBs for 42 channels).
#[derive(Debug)]
pub struct Admm {
    n: usize,
    channels: usize,
    /// The learned filter (the last Q of the iterations), `channels x n x n`.
    pub q: Vec<Complex32>,
    x: Planes,
    g: Planes,
    h: Planes,
    l: Planes,
    /// `k = yhat / T + G`: the data term `yhat x / T + G x` is `x k` for
    /// every channel, so one array serves them all.
    data_factor: Planes,
    sxx: Vec<f32>,
    slx: Planes,
    shx: Planes,
    /// `k` minus the Sherman-Morrison term shared by the channels: `Q = (x
    /// q_factor - L + mu H) / mu`.
    q_factor: Planes,
    /// One channel's Q and the w-step's input `mu Q + L`, reused by each
    /// channel in turn.
    qp: Planes,
    spatial: Planes,
    projection: CropDft,
}

impl Admm {
    pub fn new(n: usize, channels: usize, crop: Crop) -> Admm {
        let t = n * n;
        let all = channels * t;
        Admm {
            n,
            channels,
            q: vec![Complex32::default(); all],
            x: Planes::zeros(all),
            g: Planes::zeros(t),
            h: Planes::zeros(all),
            l: Planes::zeros(all),
            data_factor: Planes::zeros(t),
            sxx: vec![0.0; t],
            slx: Planes::zeros(t),
            shx: Planes::zeros(t),
            q_factor: Planes::zeros(t),
            qp: Planes::zeros(t),
            spatial: Planes::zeros(t),
            projection: CropDft::new(n, crop),
        }
    }

    #[cfg(test)]
    pub(crate) fn crop(&self) -> Crop {
        self.projection.crop()
    }

    avx2_dispatch! {
    /// Trains the filter on the model spectrum `x` with label spectrum
    /// `yhat`, history term `g` and `c = 1 + sum gamma`; the result is in
    /// `self.q`.
    pub fn train / train_avx2 / train_any<M>(
        &mut self,
        x: &[Complex32],
        yhat: &[Complex32],
        g: &[Complex32],
        c: f64,
        p: &Params,
    ) {
        let t = self.n * self.n;
        let tf = t as f64;
        let inv_t = (1.0 / tf) as f32;
        // The iterations are per frequency except for the projection, so
        // they run in the projection's layout (transposed for a support
        // taller than wide), converted once here and back at the end.
        self.projection.load(&mut self.x, x);
        self.projection.load(&mut self.data_factor, yhat);
        self.projection.load(&mut self.g, g);
        let (kr, ki) = self.data_factor.all_mut();
        for ((kr, ki), (&gr, &gi)) in kr.iter_mut().zip(ki).zip(self.g.re.iter().zip(&self.g.im)) {
            (*kr, *ki) = (M::mul_add(*kr, inv_t, gr), M::mul_add(*ki, inv_t, gi));
        }
        // L = H = 0 at the start: the first iteration does not read them
        // (it writes both), and their correlations with X are zero.
        self.slx.clear();
        self.shx.clear();
        self.sxx.fill(0.0);
        for (xr, xi) in self.x.re.chunks_exact(t).zip(self.x.im.chunks_exact(t)) {
            for ((s, &r), &i) in self.sxx.iter_mut().zip(xr).zip(xi) {
                *s = M::mul_add(r, r, M::mul_add(i, i, *s));
            }
        }
        let mut mu = p.admm_mu0;
        for it in 0..p.admm_iterations {
            let muf = mu as f32;
            let b_add = (tf * mu / c) as f32;
            self.q_factor_step::<M>(t, muf, b_add);
            // The last Q is the filter: the w-step and multiplier update
            // after it would not change it.
            let last = it + 1 == p.admm_iterations;
            let w_scale = (tf / (mu * tf + p.admm_lambda)) as f32;
            if !last {
                // Accumulated anew, channel by channel, for the next
                // iteration's Sherman-Morrison term.
                self.slx.clear();
                self.shx.clear();
            }
            for d in 0..self.channels {
                let r = d * t..(d + 1) * t;
                if it == 0 {
                    self.channel_pass::<M, true>(r, muf, w_scale, last);
                } else {
                    self.channel_pass::<M, false>(r, muf, w_scale, last);
                }
            }
            mu = (p.admm_beta * mu).min(p.admm_mu_max);
        }
    }
    }

    /// One iteration's steps for the channel at `r`: Q, then (unless it is
    /// the `last` iteration, whose Q is the filter) the projection into H
    /// and the multiplier update. `FIRST`: the first iteration, L = H = 0.
    #[inline(always)]
    fn channel_pass<M: MulAdd, const FIRST: bool>(
        &mut self,
        r: std::ops::Range<usize>,
        muf: f32,
        w_scale: f32,
        last: bool,
    ) {
        self.q_step::<M, FIRST>(r.clone(), muf);
        if last {
            self.projection.store(&self.qp, &mut self.q[r]);
            return;
        }
        self.projection
            .project::<M>(self.spatial.all(), w_scale, self.h.range_mut(r.clone()));
        self.multiplier_step::<M, FIRST>(r, muf);
    }

    /// `k - (k Sxx - Slx + mu Shx) / B`: `k` minus the Sherman-Morrison term
    /// shared by the channels.
    #[inline(always)]
    fn q_factor_step<M: MulAdd>(&mut self, t: usize, muf: f32, b_add: f32) {
        let (kr, ki) = (&self.data_factor.re[..t], &self.data_factor.im[..t]);
        let (slr, sli, shr, shi) = (
            &self.slx.re[..t],
            &self.slx.im[..t],
            &self.shx.re[..t],
            &self.shx.im[..t],
        );
        let sxx = &self.sxx[..t];
        let (fr, fi) = (&mut self.q_factor.re[..t], &mut self.q_factor.im[..t]);
        for i in 0..t {
            let (s, b) = (sxx[i], sxx[i] + b_add);
            let common_r = M::mul_add(kr[i], s, M::mul_add(shr[i], muf, -slr[i])) / b;
            let common_i = M::mul_add(ki[i], s, M::mul_add(shi[i], muf, -sli[i])) / b;
            (fr[i], fi[i]) = (kr[i] - common_r, ki[i] - common_i);
        }
    }

    /// For the channel at `r`: the w-step's input `mu Q + L = x q_factor +
    /// mu H` into `spatial` and `Q = (x q_factor - L + mu H) / mu` into
    /// `qp`. `FIRST`: L = H = 0, not read.
    #[inline(always)]
    fn q_step<M: MulAdd, const FIRST: bool>(&mut self, r: std::ops::Range<usize>, muf: f32) {
        let t = r.len();
        let inv_mu = 1.0 / muf;
        // Every slice cut to `t` so that the loop runs without bounds checks.
        let (fr, fi) = (&self.q_factor.re[..t], &self.q_factor.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r.clone()]);
        let (lr, li) = (&self.l.re[r.clone()], &self.l.im[r.clone()]);
        let (hr, hi) = (&self.h.re[r.clone()], &self.h.im[r]);
        let (qr, qi) = (&mut self.qp.re[..t], &mut self.qp.im[..t]);
        let (sr, si) = (&mut self.spatial.re[..t], &mut self.spatial.im[..t]);
        for i in 0..t {
            let (x_r, x_i) = (xr[i], xi[i]);
            let (mh_r, mh_i) = if FIRST {
                (0.0, 0.0)
            } else {
                (hr[i] * muf, hi[i] * muf)
            };
            let p_r = M::mul_add(x_r, fr[i], M::mul_add(-x_i, fi[i], mh_r));
            let p_i = M::mul_add(x_r, fi[i], M::mul_add(x_i, fr[i], mh_i));
            (sr[i], si[i]) = (p_r, p_i);
            (qr[i], qi[i]) = if FIRST {
                (p_r * inv_mu, p_i * inv_mu)
            } else {
                ((p_r - lr[i]) * inv_mu, (p_i - li[i]) * inv_mu)
            };
        }
    }

    /// For the channel at `r`, after its projection: `L += mu (Q - H)`
    /// (`FIRST`: L was 0 and is written, not read), then its terms of `slx
    /// = sum_d conj(x_d) L_d` and `shx = sum_d conj(x_d) H_d` (summed in
    /// channel order).
    #[inline(always)]
    fn multiplier_step<M: MulAdd, const FIRST: bool>(
        &mut self,
        r: std::ops::Range<usize>,
        muf: f32,
    ) {
        let t = r.len();
        let (qr, qi) = (&self.qp.re[..t], &self.qp.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r.clone()]);
        let (hr, hi) = (&self.h.re[r.clone()], &self.h.im[r.clone()]);
        let (lr, li) = (&mut self.l.re[r.clone()], &mut self.l.im[r]);
        let (slr, sli) = (&mut self.slx.re[..t], &mut self.slx.im[..t]);
        let (shr, shi) = (&mut self.shx.re[..t], &mut self.shx.im[..t]);
        for i in 0..t {
            let (l0r, l0i) = if FIRST { (0.0, 0.0) } else { (lr[i], li[i]) };
            (lr[i], li[i]) = (
                M::mul_add(qr[i] - hr[i], muf, l0r),
                M::mul_add(qi[i] - hi[i], muf, l0i),
            );
            // conj(x) v = (x_r v_r + x_i v_i) + i (x_r v_i - x_i v_r).
            let (ar, ai) = (xr[i], xi[i]);
            slr[i] = M::mul_add(ar, lr[i], M::mul_add(ai, li[i], slr[i]));
            sli[i] = M::mul_add(ar, li[i], M::mul_add(-ai, lr[i], sli[i]));
            shr[i] = M::mul_add(ar, hr[i], M::mul_add(ai, hi[i], shr[i]));
            shi[i] = M::mul_add(ar, hi[i], M::mul_add(-ai, hr[i], shi[i]));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;

    /// The ADMM objective the iterations minimise (spec 8.4, the augmented
    /// Lagrangian's primal part): data term with label and history plus the
    /// regulariser on the cropped filter. Each iteration must lower the
    /// residual between Q and its cropped projection and the fit stays good.
    #[test]
    fn admm_converges_on_random_data() {
        let (n, d) = (12, 3);
        let t = n * n;
        let mut state = 7u64;
        let mut rnd = || {
            state = state
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((state >> 33) as f32 / (1u64 << 31) as f32) - 0.5
        };
        let mut fft = Fft2::new(n);
        let mut x = vec![Complex32::default(); d * t];
        for xd in x.chunks_exact_mut(t) {
            for v in xd.iter_mut() {
                *v = Complex32::new(rnd(), 0.0);
            }
            fft.forward(xd);
        }
        let mut y = vec![Complex32::default(); t];
        y[0] = Complex32::new(1.0, 0.0);
        fft.forward(&mut y);
        let g = vec![Complex32::default(); t];
        let crop = Crop::centred(n, 4, 4);
        let base = presets::load("ibri-reference", &[]).unwrap();
        // Residual ||Q - P(Q)|| (energy outside the support) after k iterations.
        let outside = |iters: u32, fft: &mut Fft2| -> f64 {
            let p = Params {
                admm_iterations: iters,
                ..base.clone()
            };
            let mut admm = Admm::new(n, d, crop);
            admm.train(&x, &y, &g, 1.726187307, &p);
            let mut total = 0.0;
            for qd in admm.q.chunks_exact(t) {
                let mut s = qd.to_vec();
                fft.inverse(&mut s);
                for r in 0..n {
                    for c in 0..n {
                        if !crop.contains(r, c) {
                            total += s[r * n + c].norm_sqr() as f64;
                        }
                    }
                }
            }
            total
        };
        let r: Vec<f64> = (1..=5).map(|k| outside(k, &mut fft)).collect();
        for k in 1..r.len() {
            assert!(
                r[k] < r[k - 1],
                "constraint residual did not decrease: {r:?}"
            );
        }
        assert!(r[4] < 1e-3 * r[0], "residual {r:?}");
    }

    /// The AVX2 copy of `train` learns the filter of the portable code with
    /// fused multiply-adds to the bit, and the baseline's up to rounding, for
    /// a wide and a tall (transposed) support, with a history term.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_copy_trains_as_the_portable_code_with_fused_multiply_adds() {
        use crate::tracker::simd::{assert_close, bits, has_avx2, noise_bytes, Fused, Separate};
        if !has_avx2() {
            return;
        }
        let (n, d) = (13, 5);
        let t = n * n;
        let spectrum = |len: usize, seed: u32| -> Vec<Complex32> {
            let b = noise_bytes(2 * len, seed);
            b.chunks_exact(2)
                .map(|p| Complex32::new(p[0] as f32 / 64.0 - 2.0, p[1] as f32 / 64.0 - 2.0))
                .collect()
        };
        let (x, y, g) = (spectrum(d * t, 1), spectrum(t, 2), spectrum(t, 3));
        let p = presets::load("ibri-reference", &[]).unwrap();
        let flat = |q: &[Complex32]| q.iter().flat_map(|v| [v.re, v.im]).collect::<Vec<_>>();
        for (fh, fw) in [(4, 6), (7, 3)] {
            let [mut fused, mut separate, mut avx2] =
                [(); 3].map(|_| Admm::new(n, d, Crop::centred(n, fh, fw)));
            fused.train_any::<Fused>(&x, &y, &g, 1.726187307, &p);
            separate.train_any::<Separate>(&x, &y, &g, 1.726187307, &p);
            // SAFETY: the CPU has AVX2 and FMA (checked above).
            unsafe { avx2.train_avx2(&x, &y, &g, 1.726187307, &p) };
            let what = format!("support {fh} x {fw}");
            assert_eq!(bits(&flat(&fused.q)), bits(&flat(&avx2.q)), "{what}");
            assert_close(&flat(&avx2.q), &flat(&separate.q), 1e-4, &what);
        }
    }
}
