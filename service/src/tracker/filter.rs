//! Filter training: the ADMM of the BACF/ARCF family with IBRI's interval
//! term (spec 8.4), on Fourier-domain features.

use rustfft::num_complex::Complex32;

use super::crop_dft::CropDft;
#[cfg(test)]
use super::fft::Fft2;
use super::params::Params;
use super::planes::Planes;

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
    yhat: Planes,
    g: Planes,
    h: Planes,
    l: Planes,
    /// The data term `yhat x / T + G x` per channel: the same in every
    /// iteration, so computed in the first and read in the others.
    data: Planes,
    sxx: Vec<f32>,
    slx: Planes,
    shx: Planes,
    common: Planes,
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
            yhat: Planes::zeros(t),
            g: Planes::zeros(t),
            h: Planes::zeros(all),
            l: Planes::zeros(all),
            data: Planes::zeros(all),
            sxx: vec![0.0; t],
            slx: Planes::zeros(t),
            shx: Planes::zeros(t),
            common: Planes::zeros(t),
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
    pub fn train / train_avx2 / train_any(
        &mut self,
        x: &[Complex32],
        yhat: &[Complex32],
        g: &[Complex32],
        c: f64,
        p: &Params,
    ) {
        let t = self.n * self.n;
        let tf = t as f64;
        // The iterations are per frequency except for the projection, so
        // they run in the projection's layout (transposed for a support
        // taller than wide), converted once here and back at the end.
        self.projection.load(&mut self.x, x);
        self.projection.load(&mut self.yhat, yhat);
        self.projection.load(&mut self.g, g);
        // L = H = 0 at the start: the first iteration does not read them
        // (it writes both), and their correlations with X are zero.
        self.slx.clear();
        self.shx.clear();
        self.sxx.fill(0.0);
        for (xr, xi) in self.x.re.chunks_exact(t).zip(self.x.im.chunks_exact(t)) {
            for ((s, &r), &i) in self.sxx.iter_mut().zip(xr).zip(xi) {
                *s += r * r + i * i;
            }
        }
        let inv_t = (1.0 / tf) as f32;
        let mut mu = p.admm_mu0;
        for it in 0..p.admm_iterations {
            let muf = mu as f32;
            let b_add = (tf * mu / c) as f32;
            self.common_term(t, muf, b_add, inv_t);
            // The last Q is the filter: the w-step and multiplier update
            // after it would not change it.
            let last = it + 1 == p.admm_iterations;
            let w_scale = (tf / (mu * tf + p.admm_lambda)) as f32;
            if !last {
                // Accumulated anew, channel by channel, for the next
                // iteration's common term.
                self.slx.clear();
                self.shx.clear();
            }
            for d in 0..self.channels {
                let r = d * t..(d + 1) * t;
                if it == 0 {
                    self.channel_pass::<true>(r, muf, inv_t, w_scale, last);
                } else {
                    self.channel_pass::<false>(r, muf, inv_t, w_scale, last);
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
    fn channel_pass<const FIRST: bool>(
        &mut self,
        r: std::ops::Range<usize>,
        muf: f32,
        inv_t: f32,
        w_scale: f32,
        last: bool,
    ) {
        self.q_step::<FIRST>(r.clone(), muf, inv_t);
        if last {
            self.projection.store(&self.qp, &mut self.q[r]);
            return;
        }
        self.projection
            .project(self.spatial.all(), w_scale, self.h.range_mut(r.clone()));
        self.multiplier_step::<FIRST>(r, muf);
    }

    /// `(yhat Sxx / T + G Sxx - Slx + mu Shx) / B`, the Sherman-Morrison
    /// term shared by the channels.
    #[inline(always)]
    fn common_term(&mut self, t: usize, muf: f32, b_add: f32, inv_t: f32) {
        let (yr, yi, gr, gi) = (
            &self.yhat.re[..t],
            &self.yhat.im[..t],
            &self.g.re[..t],
            &self.g.im[..t],
        );
        let (slr, sli, shr, shi) = (
            &self.slx.re[..t],
            &self.slx.im[..t],
            &self.shx.re[..t],
            &self.shx.im[..t],
        );
        let sxx = &self.sxx[..t];
        let (cr, ci) = (&mut self.common.re[..t], &mut self.common.im[..t]);
        for i in 0..t {
            let s = sxx[i];
            let b = s + b_add;
            let k = s * inv_t;
            cr[i] = (yr[i] * k + gr[i] * s - slr[i] + shr[i] * muf) / b;
            ci[i] = (yi[i] * k + gi[i] * s - sli[i] + shi[i] * muf) / b;
        }
    }

    /// For the channel at `r`: `Q = (yhat x / T + G x - L + mu H - x
    /// common) / mu` into `qp`, and the w-step's input `mu Q + L` into
    /// `spatial`. `FIRST`: L = H = 0, not read (adding zeros could only
    /// change the sign of a zero), and the data term is computed into
    /// `data`; the later iterations read it there.
    #[inline(always)]
    fn q_step<const FIRST: bool>(&mut self, r: std::ops::Range<usize>, muf: f32, inv_t: f32) {
        let t = r.len();
        let inv_mu = 1.0 / muf;
        // Every slice cut to `t` so that the loop runs without bounds checks.
        let (yr, yi, gr, gi) = (
            &self.yhat.re[..t],
            &self.yhat.im[..t],
            &self.g.re[..t],
            &self.g.im[..t],
        );
        let (cr, ci) = (&self.common.re[..t], &self.common.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r.clone()]);
        let (lr, li) = (&self.l.re[r.clone()], &self.l.im[r.clone()]);
        let (hr, hi) = (&self.h.re[r.clone()], &self.h.im[r.clone()]);
        let (dr, di) = (&mut self.data.re[r.clone()], &mut self.data.im[r]);
        let (qr, qi) = (&mut self.qp.re[..t], &mut self.qp.im[..t]);
        let (sr, si) = (&mut self.spatial.re[..t], &mut self.spatial.im[..t]);
        for i in 0..t {
            let (x_r, x_i) = (xr[i], xi[i]);
            let (v_r, v_i) = if FIRST {
                let yx_r = (yr[i] * x_r - yi[i] * x_i) * inv_t;
                let yx_i = (yr[i] * x_i + yi[i] * x_r) * inv_t;
                let gx_r = gr[i] * x_r - gi[i] * x_i;
                let gx_i = gr[i] * x_i + gi[i] * x_r;
                let data = (yx_r + gx_r, yx_i + gx_i);
                (dr[i], di[i]) = data;
                data
            } else {
                (dr[i] - lr[i] + hr[i] * muf, di[i] - li[i] + hi[i] * muf)
            };
            let xc_r = x_r * cr[i] - x_i * ci[i];
            let xc_i = x_r * ci[i] + x_i * cr[i];
            qr[i] = (v_r - xc_r) * inv_mu;
            qi[i] = (v_i - xc_i) * inv_mu;
            (sr[i], si[i]) = if FIRST {
                (qr[i] * muf, qi[i] * muf)
            } else {
                (qr[i] * muf + lr[i], qi[i] * muf + li[i])
            };
        }
    }

    /// For the channel at `r`, after its projection: `L += mu (Q - H)`
    /// (`FIRST`: L was 0 and is written, not read), then its terms of `slx
    /// = sum_d conj(x_d) L_d` and `shx = sum_d conj(x_d) H_d` (summed in
    /// channel order).
    #[inline(always)]
    fn multiplier_step<const FIRST: bool>(&mut self, r: std::ops::Range<usize>, muf: f32) {
        let t = r.len();
        let (qr, qi) = (&self.qp.re[..t], &self.qp.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r.clone()]);
        let (hr, hi) = (&self.h.re[r.clone()], &self.h.im[r.clone()]);
        let (lr, li) = (&mut self.l.re[r.clone()], &mut self.l.im[r]);
        let (slr, sli) = (&mut self.slx.re[..t], &mut self.slx.im[..t]);
        let (shr, shi) = (&mut self.shx.re[..t], &mut self.shx.im[..t]);
        for i in 0..t {
            let (dr, di) = ((qr[i] - hr[i]) * muf, (qi[i] - hi[i]) * muf);
            (lr[i], li[i]) = if FIRST {
                (dr, di)
            } else {
                (lr[i] + dr, li[i] + di)
            };
            // conj(x) * v, as Complex32 computes it.
            let (ar, ai) = (xr[i], -xi[i]);
            slr[i] += ar * lr[i] - ai * li[i];
            sli[i] += ar * li[i] + ai * lr[i];
            shr[i] += ar * hr[i] - ai * hi[i];
            shi[i] += ar * hi[i] + ai * hr[i];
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

    /// The AVX2 copy of `train` learns the baseline's filter to the bit, for
    /// a wide and a tall (transposed) support, with a history term.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn avx2_copy_trains_the_same_bits() {
        use crate::tracker::simd::{has_avx2, noise_bytes};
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
        for (fh, fw) in [(4, 6), (7, 3)] {
            let (mut base, mut avx2) = (
                Admm::new(n, d, Crop::centred(n, fh, fw)),
                Admm::new(n, d, Crop::centred(n, fh, fw)),
            );
            base.train_any(&x, &y, &g, 1.726187307, &p);
            // SAFETY: the CPU has AVX2 (checked above).
            unsafe { avx2.train_avx2(&x, &y, &g, 1.726187307, &p) };
            let bits = |q: &[Complex32]| -> Vec<(u32, u32)> {
                q.iter().map(|v| (v.re.to_bits(), v.im.to_bits())).collect()
            };
            assert_eq!(bits(&base.q), bits(&avx2.q), "support {fh} x {fw}");
        }
    }
}
