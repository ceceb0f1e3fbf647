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
/// `Planes`; the inputs and the filter are interleaved like every other
/// spectrum of the tracker.
///
/// The iterations of spec 8.4 are rewritten so that no spectrum but the
/// model's is carried from one iteration to the next. With `k = yhat / T +
/// G`, the Sherman-Morrison term `c` and `f = k - c`, iteration i's steps
/// are, per channel, `p = x f + mu H` (the w-step's input `mu Q + L`),
/// `Q = (p - L) / mu`, `H' = DFT(P(w IDFT(p)))` and `L' = L + mu (Q - H')`,
/// which is `p - mu H'`. So
/// - the w-step needs only the support of `IDFT(p)`, which is that of
///   `IDFT(x f)` plus `mu h`, `h` being the support's values of the last
///   H (H is their DFT, so its inverse is exactly them);
/// - the next iteration (penalty `mu'`) reads L and H only as
///   `E = mu' H' - L' = DFT(P((mu' + mu) h' - mu h)) - x f`: in the
///   correlation `sum_d conj(x_d) E_d` of its Sherman-Morrison term and, in
///   the last iteration, in `Q = (x f + E) / mu`.
///
/// An iteration is then one pass over the channels, each one transformed
/// to its support and back, that reads the model and keeps per channel only
/// the support's values (a few hundred bytes); E is kept for the last
/// iteration only. The plain iterations stream five spectra per channel
/// from memory in each pass (Q, H, L and their inputs: MiBs for 42
/// channels), and were bound by that.
#[derive(Debug)]
pub struct Admm {
    n: usize,
    channels: usize,
    /// The learned filter (the last Q of the iterations), `channels x n x n`.
    pub q: Vec<Complex32>,
    x: Planes,
    g: Planes,
    /// `k = yhat / T + G`: the data term `yhat x / T + G x` is `x k` for
    /// every channel, so one array serves them all.
    data_factor: Planes,
    sxx: Vec<f32>,
    /// `sum_d conj(x_d) E_d` of the last iteration.
    sxe: Planes,
    /// `f = k - c`, c the Sherman-Morrison term shared by the channels.
    q_factor: Planes,
    /// E of the iteration before the last, `channels x n x n`.
    e: Planes,
    /// The support's values of the last H per channel, `channels x rows x
    /// cols`, and one channel's `(mu' + mu) h' - mu h`.
    h: Planes,
    combined: Planes,
    /// One channel's `x f`, and the DFT of its `combined`.
    xf: Planes,
    spectrum: Planes,
    projection: CropDft,
}

impl Admm {
    pub fn new(n: usize, channels: usize, crop: Crop) -> Admm {
        let t = n * n;
        let all = channels * t;
        let projection = CropDft::new(n, crop);
        let support = projection.support_len();
        Admm {
            n,
            channels,
            q: vec![Complex32::default(); all],
            x: Planes::zeros(all),
            g: Planes::zeros(t),
            data_factor: Planes::zeros(t),
            sxx: vec![0.0; t],
            sxe: Planes::zeros(t),
            q_factor: Planes::zeros(t),
            e: Planes::zeros(all),
            h: Planes::zeros(channels * support),
            combined: Planes::zeros(support),
            xf: Planes::zeros(t),
            spectrum: Planes::zeros(t),
            projection,
        }
    }

    #[cfg(test)]
    pub(crate) fn crop(&self) -> Crop {
        self.projection.crop()
    }

    simd_dispatch! {
    /// Trains the filter on the model spectrum `x` with label spectrum
    /// `yhat`, history term `g` and `c = 1 + sum gamma`; the result is in
    /// `self.q`.
    pub fn train / train_avx512 / train_avx2 / train_any<M>(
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
        // The iterations are per frequency except for the transforms to the
        // support, so they run in those transforms' layout (transposed for a
        // support taller than wide), converted once here and back at the end.
        self.projection.load(&mut self.x, x);
        self.projection.load(&mut self.data_factor, yhat);
        self.projection.load(&mut self.g, g);
        let (kr, ki) = self.data_factor.all_mut();
        for ((kr, ki), (&gr, &gi)) in kr.iter_mut().zip(ki).zip(self.g.re.iter().zip(&self.g.im)) {
            (*kr, *ki) = (M::mul_add(*kr, inv_t, gr), M::mul_add(*ki, inv_t, gi));
        }
        self.sxx.fill(0.0);
        for (xr, xi) in self.x.re.chunks_exact(t).zip(self.x.im.chunks_exact(t)) {
            for ((s, &r), &i) in self.sxx.iter_mut().zip(xr).zip(xi) {
                *s = M::mul_add(r, r, M::mul_add(i, i, *s));
            }
        }
        // L = H = 0 before the first iteration.
        self.sxe.clear();
        let support = self.projection.support_len();
        let mut mu = p.admm_mu0;
        for it in 0..p.admm_iterations {
            let b_add = (tf * mu / c) as f32;
            self.q_factor_step::<M>(t, b_add);
            let next_mu = (p.admm_beta * mu).min(p.admm_mu_max);
            if it + 1 == p.admm_iterations {
                // The last Q is the filter.
                let e_read = it > 0;
                for d in 0..self.channels {
                    self.filter_step::<M>(d * t..(d + 1) * t, mu as f32, e_read);
                }
                break;
            }
            let step = Step {
                mu: mu as f32,
                next_mu: next_mu as f32,
                w: (tf / (mu * tf + p.admm_lambda)) as f32,
                keep_e: it + 2 == p.admm_iterations,
            };
            self.sxe.clear();
            for d in 0..self.channels {
                let (r, h) = (d * t..(d + 1) * t, d * support..(d + 1) * support);
                if it == 0 {
                    self.channel_pass::<M, true>(r, h, step);
                } else {
                    self.channel_pass::<M, false>(r, h, step);
                }
            }
            mu = next_mu;
        }
    }
    }

    /// `f = k - (k Sxx + sum_d conj(x_d) E_d) / B`, B = Sxx + `b_add`.
    #[inline(always)]
    fn q_factor_step<M: MulAdd>(&mut self, t: usize, b_add: f32) {
        let (kr, ki) = (&self.data_factor.re[..t], &self.data_factor.im[..t]);
        let (er, ei) = (&self.sxe.re[..t], &self.sxe.im[..t]);
        let sxx = &self.sxx[..t];
        let (fr, fi) = (&mut self.q_factor.re[..t], &mut self.q_factor.im[..t]);
        for i in 0..t {
            let (s, b) = (sxx[i], sxx[i] + b_add);
            let common_r = M::mul_add(kr[i], s, er[i]) / b;
            let common_i = M::mul_add(ki[i], s, ei[i]) / b;
            (fr[i], fi[i]) = (kr[i] - common_r, ki[i] - common_i);
        }
    }

    /// `x f` for the channel at `r` into `self.xf`.
    #[inline(always)]
    fn data_step<M: MulAdd>(&mut self, r: std::ops::Range<usize>) {
        let t = r.len();
        let (fr, fi) = (&self.q_factor.re[..t], &self.q_factor.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r]);
        let (pr, pi) = (&mut self.xf.re[..t], &mut self.xf.im[..t]);
        for i in 0..t {
            pr[i] = M::mul_add(xr[i], fr[i], -(xi[i] * fi[i]));
            pi[i] = M::mul_add(xr[i], fi[i], xi[i] * fr[i]);
        }
    }

    /// One iteration but the last for the channel at `r` (its support
    /// values at `h`): the w-step, then its E and E's term of the next
    /// Sherman-Morrison correlation. `FIRST`: H = 0, not read.
    #[inline(always)]
    fn channel_pass<M: MulAdd, const FIRST: bool>(
        &mut self,
        r: std::ops::Range<usize>,
        h: std::ops::Range<usize>,
        step: Step,
    ) {
        self.data_step::<M>(r.clone());
        let (ar, ai) = self.projection.inverse::<M>(self.xf.all());
        let (hr, hi) = self.h.range_mut(h);
        let (cr, ci) = self.combined.all_mut();
        let both = step.next_mu + step.mu;
        for j in 0..ar.len() {
            let (old_r, old_i) = if FIRST { (0.0, 0.0) } else { (hr[j], hi[j]) };
            let new_r = M::mul_add(step.mu, old_r, ar[j]) * step.w;
            let new_i = M::mul_add(step.mu, old_i, ai[j]) * step.w;
            cr[j] = M::mul_add(both, new_r, -(step.mu * old_r));
            ci[j] = M::mul_add(both, new_i, -(step.mu * old_i));
            (hr[j], hi[j]) = (new_r, new_i);
        }
        // E goes where the last iteration reads it, if it does.
        let (er, ei) = if step.keep_e {
            self.e.range_mut(r.clone())
        } else {
            self.spectrum.all_mut()
        };
        self.projection
            .forward::<M>(self.combined.all(), (&mut *er, &mut *ei));
        let t = r.len();
        let (pr, pi) = (&self.xf.re[..t], &self.xf.im[..t]);
        let (xr, xi) = (&self.x.re[r.clone()], &self.x.im[r]);
        let (er, ei) = (&mut er[..t], &mut ei[..t]);
        let (sr, si) = (&mut self.sxe.re[..t], &mut self.sxe.im[..t]);
        for i in 0..t {
            (er[i], ei[i]) = (er[i] - pr[i], ei[i] - pi[i]);
            // conj(x) E = (x_r E_r + x_i E_i) + i (x_r E_i - x_i E_r).
            sr[i] = M::mul_add(xr[i], er[i], M::mul_add(xi[i], ei[i], sr[i]));
            si[i] = M::mul_add(xr[i], ei[i], M::mul_add(-xi[i], er[i], si[i]));
        }
    }

    /// The last iteration's `Q = (x f + E) / mu` for the channel at `r`
    /// into `self.q`; without `e_read` (a single iteration, no E yet) `Q =
    /// x f / mu`.
    #[inline(always)]
    fn filter_step<M: MulAdd>(&mut self, r: std::ops::Range<usize>, muf: f32, e_read: bool) {
        self.data_step::<M>(r.clone());
        let t = r.len();
        let inv_mu = 1.0 / muf;
        let (pr, pi) = self.xf.all_mut();
        let (pr, pi) = (&mut pr[..t], &mut pi[..t]);
        if e_read {
            let (er, ei) = (&self.e.re[r.clone()], &self.e.im[r.clone()]);
            for i in 0..t {
                (pr[i], pi[i]) = ((pr[i] + er[i]) * inv_mu, (pi[i] + ei[i]) * inv_mu);
            }
        } else {
            for i in 0..t {
                (pr[i], pi[i]) = (pr[i] * inv_mu, pi[i] * inv_mu);
            }
        }
        self.projection.store(&self.xf, &mut self.q[r]);
    }
}

/// The constants of one iteration but the last: its penalty `mu`, the
/// next one's, the w-step's scale and whether its E is kept for the last.
#[derive(Debug, Clone, Copy)]
struct Step {
    mu: f32,
    next_mu: f32,
    w: f32,
    keep_e: bool,
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::presets;
    use crate::simd::noise_spectrum;
    use rustfft::num_complex::Complex64;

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

    /// Spec 8.4 step by step, with full transforms, in f64.
    fn plain_admm(
        n: usize,
        crop: Crop,
        x: &[Complex32],
        y: &[Complex32],
        g: &[Complex32],
        c: f64,
        p: &Params,
    ) -> Vec<Complex64> {
        let t = n * n;
        let tf = t as f64;
        let z = |v: Complex32| Complex64::new(v.re as f64, v.im as f64);
        let (x, y, g): (Vec<_>, Vec<_>, Vec<_>) = (
            x.iter().map(|&v| z(v)).collect(),
            y.iter().map(|&v| z(v)).collect(),
            g.iter().map(|&v| z(v)).collect(),
        );
        let d = x.len() / t;
        let plan = |direction| ibri_fft::plan_f64(n, direction);
        let (fwd, inv) = (
            plan(rustfft::FftDirection::Forward),
            plan(rustfft::FftDirection::Inverse),
        );
        let dft2 = |a: &mut Vec<Complex64>, plan: &dyn rustfft::Fft<f64>| {
            for row in a.chunks_exact_mut(n) {
                plan.process(row);
            }
            let mut tr = vec![Complex64::default(); t];
            for r in 0..n {
                for col in 0..n {
                    tr[col * n + r] = a[r * n + col];
                }
            }
            for row in tr.chunks_exact_mut(n) {
                plan.process(row);
            }
            for r in 0..n {
                for col in 0..n {
                    a[r * n + col] = tr[col * n + r];
                }
            }
        };
        let sxx: Vec<f64> = (0..t)
            .map(|i| (0..d).map(|k| x[k * t + i].norm_sqr()).sum())
            .collect();
        let (mut q, mut h, mut l) = (
            vec![Complex64::default(); d * t],
            vec![Complex64::default(); d * t],
            vec![Complex64::default(); d * t],
        );
        let mut mu = p.admm_mu0;
        for _ in 0..p.admm_iterations {
            for i in 0..t {
                let b = sxx[i] + tf * mu / c;
                let (mut slx, mut shx) = (Complex64::default(), Complex64::default());
                for k in 0..d {
                    slx += x[k * t + i].conj() * l[k * t + i];
                    shx += x[k * t + i].conj() * h[k * t + i];
                }
                let common = (y[i] * sxx[i] / tf + g[i] * sxx[i] - slx + shx * mu) / b;
                for k in 0..d {
                    let j = k * t + i;
                    let v = y[i] * x[j] / tf + g[i] * x[j] - l[j] + h[j] * mu;
                    q[j] = (v - x[j] * common) / mu;
                }
            }
            for k in 0..d {
                let r = k * t..(k + 1) * t;
                let mut s: Vec<Complex64> = (r.clone()).map(|j| q[j] * mu + l[j]).collect();
                dft2(&mut s, &*inv);
                let w = tf / (mu * tf + p.admm_lambda) / tf;
                for rr in 0..n {
                    for col in 0..n {
                        s[rr * n + col] *= if crop.contains(rr, col) { w } else { 0.0 };
                    }
                }
                dft2(&mut s, &*fwd);
                h[r.clone()].copy_from_slice(&s);
                for j in r {
                    l[j] += (q[j] - h[j]) * mu;
                }
            }
            mu = (p.admm_beta * mu).min(p.admm_mu_max);
        }
        q
    }

    /// The rewritten iterations learn the filter of the plain ones, for a
    /// wide and a tall support, one to five iterations, with a history term
    /// that is not Hermitian (the reference code's spatial maps).
    #[test]
    fn trains_the_filter_of_the_plain_iterations() {
        let (n, d) = (13, 4);
        let t = n * n;
        let (x, y) = (noise_spectrum(d * t, 4), noise_spectrum(t, 5));
        let g: Vec<Complex32> = noise_spectrum(t, 6)
            .iter()
            .map(|v| Complex32::new(v.re, 0.0))
            .collect();
        let base = presets::load("ibri-reference", &[]).unwrap();
        for (fh, fw) in [(4, 6), (7, 3)] {
            let crop = Crop::centred(n, fh, fw);
            for iters in 1..=5 {
                let p = Params {
                    admm_iterations: iters,
                    ..base.clone()
                };
                let want = plain_admm(n, crop, &x, &y, &g, 1.726187307, &p);
                let mut admm = Admm::new(n, d, crop);
                admm.train(&x, &y, &g, 1.726187307, &p);
                let scale = want.iter().fold(0.0f64, |m, v| m.max(v.norm()));
                for (got, want) in admm.q.iter().zip(&want) {
                    let err = ((got.re as f64 - want.re).powi(2)
                        + (got.im as f64 - want.im).powi(2))
                    .sqrt();
                    assert!(
                        err <= 1e-5 * scale,
                        "{fh} x {fw}, {iters} iterations: {got} against {want}"
                    );
                }
            }
        }
    }

    /// A vector copy of `train`.
    #[cfg(target_arch = "x86_64")]
    type Copy = unsafe fn(&mut Admm, &[Complex32], &[Complex32], &[Complex32], f64, &Params);

    /// `copy` learns the filter of the portable code with fused
    /// multiply-adds to the bit, and the baseline's up to rounding, for a
    /// wide and a tall (transposed) support, with a history term.
    #[cfg(target_arch = "x86_64")]
    fn trains_as_the_portable_code_with_fused_multiply_adds(copy: Copy) {
        use crate::simd::{assert_close, bits, Fused, Separate};
        let (n, d) = (13, 5);
        let t = n * n;
        let (x, y, g) = (
            noise_spectrum(d * t, 1),
            noise_spectrum(t, 2),
            noise_spectrum(t, 3),
        );
        let p = presets::load("ibri-reference", &[]).unwrap();
        let flat = |q: &[Complex32]| q.iter().flat_map(|v| [v.re, v.im]).collect::<Vec<_>>();
        for (fh, fw) in [(4, 6), (7, 3)] {
            let [mut fused, mut separate, mut vector] =
                [(); 3].map(|_| Admm::new(n, d, Crop::centred(n, fh, fw)));
            fused.train_any::<Fused>(&x, &y, &g, 1.726187307, &p);
            separate.train_any::<Separate>(&x, &y, &g, 1.726187307, &p);
            // SAFETY: the CPU has the copy's instruction sets (the callers
            // are ignored elsewhere).
            unsafe { copy(&mut vector, &x, &y, &g, 1.726187307, &p) };
            let what = format!("support {fh} x {fw}");
            assert_eq!(bits(&flat(&fused.q)), bits(&flat(&vector.q)), "{what}");
            assert_close(&flat(&vector.q), &flat(&separate.q), 1e-4, &what);
        }
    }

    vector_copy_tests! {
        trains_as_the_portable_code_with_fused_multiply_adds:
            avx2_copy_trains_as_the_portable_code_with_fused_multiply_adds(Admm::train_avx2),
            avx512_copy_trains_as_the_portable_code_with_fused_multiply_adds(Admm::train_avx512)
    }
}
