//! Filter training: the ADMM of the BACF/ARCF family with IBRI's interval
//! term (spec 8.4), on Fourier-domain features.

use rustfft::num_complex::Complex32;

use super::crop_dft::CropDft;
#[cfg(test)]
use super::fft::Fft2;
use super::params::Params;

/// The target-sized support of the filter (matrix P of the paper), centred
/// in the `n x n` grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Crop {
    pub r0: usize,
    pub c0: usize,
    pub rows: usize,
    pub cols: usize,
}

impl Crop {
    /// `(fh, fw)` cells, clamped to 1..=n (spec 14).
    pub(crate) fn centred(n: usize, fh: usize, fw: usize) -> Crop {
        let (rows, cols) = (fh.clamp(1, n), fw.clamp(1, n));
        Crop {
            r0: n / 2 - rows / 2,
            c0: n / 2 - cols / 2,
            rows,
            cols,
        }
    }
}

/// ADMM state and buffers, sized once per tracker.
#[derive(Debug)]
pub(crate) struct Admm {
    n: usize,
    channels: usize,
    /// The learned filter (the last Q of the iterations), `channels x n x n`.
    pub(crate) q: Vec<Complex32>,
    h: Vec<Complex32>,
    l: Vec<Complex32>,
    sxx: Vec<f32>,
    slx: Vec<Complex32>,
    shx: Vec<Complex32>,
    common: Vec<Complex32>,
    spatial: Vec<Complex32>,
    projection: CropDft,
}

impl Admm {
    pub(crate) fn new(n: usize, channels: usize, crop: Crop) -> Admm {
        let t = n * n;
        let z = Complex32::default();
        Admm {
            n,
            channels,
            q: vec![z; channels * t],
            h: vec![z; channels * t],
            l: vec![z; channels * t],
            sxx: vec![0.0; t],
            slx: vec![z; t],
            shx: vec![z; t],
            common: vec![z; t],
            spatial: vec![z; t],
            projection: CropDft::new(n, crop),
        }
    }

    #[cfg(test)]
    pub(crate) fn crop(&self) -> Crop {
        self.projection.crop()
    }

    /// Trains the filter on the model spectrum `x` with label spectrum
    /// `yhat`, history term `g` and `c = 1 + sum gamma`; the result is in
    /// `self.q`.
    pub(crate) fn train(
        &mut self,
        x: &[Complex32],
        yhat: &[Complex32],
        g: &[Complex32],
        c: f64,
        p: &Params,
    ) {
        let t = self.n * self.n;
        let tf = t as f64;
        self.q.fill(Complex32::default());
        self.h.fill(Complex32::default());
        self.l.fill(Complex32::default());
        self.sxx.fill(0.0);
        for xd in x.chunks_exact(t) {
            for (s, v) in self.sxx.iter_mut().zip(xd) {
                *s += v.norm_sqr();
            }
        }
        let inv_t = (1.0 / tf) as f32;
        let mut mu = p.admm_mu0;
        for it in 0..p.admm_iterations {
            let muf = mu as f32;
            let b_add = (tf * mu / c) as f32;
            self.slx.fill(Complex32::default());
            self.shx.fill(Complex32::default());
            for ((xd, ld), hd) in x
                .chunks_exact(t)
                .zip(self.l.chunks_exact(t))
                .zip(self.h.chunks_exact(t))
            {
                for i in 0..t {
                    let xc = xd[i].conj();
                    self.slx[i] += xc * ld[i];
                    self.shx[i] += xc * hd[i];
                }
            }
            for i in 0..t {
                let s = self.sxx[i];
                let b = s + b_add;
                self.common[i] =
                    (yhat[i] * (s * inv_t) + g[i] * s - self.slx[i] + self.shx[i] * muf) / b;
            }
            let inv_mu = 1.0 / muf;
            for ((qd, xd), (ld, hd)) in self
                .q
                .chunks_exact_mut(t)
                .zip(x.chunks_exact(t))
                .zip(self.l.chunks_exact(t).zip(self.h.chunks_exact(t)))
            {
                for i in 0..t {
                    let v = yhat[i] * xd[i] * inv_t + g[i] * xd[i] - ld[i] + hd[i] * muf;
                    qd[i] = (v - xd[i] * self.common[i]) * inv_mu;
                }
            }
            // The last Q is the filter: the w-step and multiplier update
            // after it would not change it.
            if it + 1 == p.admm_iterations {
                break;
            }
            let w_scale = (tf / (mu * tf + p.admm_lambda)) as f32;
            for d in 0..self.channels {
                let (qd, hd, ld) = (
                    &self.q[d * t..][..t],
                    &mut self.h[d * t..][..t],
                    &mut self.l[d * t..][..t],
                );
                for i in 0..t {
                    self.spatial[i] = qd[i] * muf + ld[i];
                }
                self.projection.project(&self.spatial, w_scale, hd);
                for i in 0..t {
                    ld[i] += (qd[i] - hd[i]) * muf;
                }
            }
            mu = (p.admm_beta * mu).min(p.admm_mu_max);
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
                        let inside = (crop.r0..crop.r0 + crop.rows).contains(&r)
                            && (crop.c0..crop.c0 + crop.cols).contains(&c);
                        if !inside {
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
}
