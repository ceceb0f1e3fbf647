//! Detection: the response map of the filter on a search sample, its first
//! maximum and the Newton sub-cell refinement (spec 9).

use rustfft::num_complex::{Complex32, Complex64};

use super::fft::Fft2;

/// Signed frequency (or displacement) of index `k` on an axis of length
/// `n`: 0, 1, ..., ceil((n-1)/2), -floor((n-1)/2), ..., -1.
pub(crate) fn signed_index(k: usize, n: usize) -> i64 {
    if k <= (n - 1).div_ceil(2) {
        k as i64
    } else {
        k as i64 - n as i64
    }
}

/// First maximum in column-major order (MATLAB's tie-break): (row, col).
pub(crate) fn first_max(map: &[f32], n: usize) -> (usize, usize) {
    let mut best = (0, 0);
    let mut best_v = f32::NEG_INFINITY;
    for c in 0..n {
        for r in 0..n {
            let v = map[r * n + c];
            if v > best_v {
                best_v = v;
                best = (r, c);
            }
        }
    }
    best
}

/// Response spectrum `rf = sum_d conj(q_d) z_d`.
fn response_spectrum(q: &[Complex32], z: &[Complex32], rf: &mut [Complex32]) {
    let t = rf.len();
    rf.fill(Complex32::default());
    for (qd, zd) in q.chunks_exact(t).zip(z.chunks_exact(t)) {
        for i in 0..t {
            rf[i] += qd[i].conj() * zd[i];
        }
    }
}

/// The response map of filter `q` to sample `z` (channels x n x n each):
/// its spectrum into `rf`, the map into `resp`; `work` is scratch.
pub(crate) fn response(
    q: &[Complex32],
    z: &[Complex32],
    n: usize,
    fft: &mut Fft2,
    rf: &mut [Complex32],
    work: &mut [Complex32],
    resp: &mut [f32],
) {
    response_spectrum(q, z, rf);
    symmetric_inverse(rf, n, fft, work, resp);
}

/// MATLAB's `ifft2(rf, 'symmetric')` (spec 9.1): the real inverse DFT of the
/// Hermitian array built from the non-redundant half of `rf` (columns
/// 0..=n/2; in columns 0 and n/2 only rows 0..=n/2). `work` is scratch.
fn symmetric_inverse(
    rf: &[Complex32],
    n: usize,
    fft: &mut Fft2,
    work: &mut [Complex32],
    resp: &mut [f32],
) {
    let half = n / 2;
    for u in 0..n {
        for v in 0..n {
            let self_half_column = v == 0 || (n.is_multiple_of(2) && v == half);
            work[u * n + v] = if v > half {
                rf[((n - u) % n) * n + (n - v)].conj()
            } else if self_half_column && u > half {
                rf[(n - u) * n + v].conj()
            } else {
                rf[u * n + v]
            };
        }
    }
    // Columns v > n/2 mirror the kept half: n - v stays inside 1..=n/2.
    fft.inverse(work);
    for (r, w) in resp.iter_mut().zip(work.iter()) {
        *r = w.re;
    }
}

/// Result of the sub-cell peak search.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Peak {
    /// Displacement in cells (row, col), wrapped into [-n/2, n/2).
    pub disp: [f64; 2],
    /// Response value at the integer peak.
    pub integer_max: f32,
    /// Interpolated response at the refined peak (the integer value when
    /// Newton fell back).
    pub max: f64,
    /// Integer peak (row, col) in the unshifted response.
    pub index: (usize, usize),
}

/// Newton refinement of the integer peak of `resp` on the trigonometric
/// interpolant of `rf` (spec 9.3).
pub fn refine_peak(
    rf: &[Complex32],
    resp: &[f32],
    n: usize,
    iterations: u32,
    scratch: &mut NewtonScratch,
) -> Peak {
    let (r_star, c_star) = first_max(resp, n);
    let m_int = resp[r_star * n + c_star];
    let tau = 2.0 * std::f64::consts::PI;
    let nn = n as f64;
    let wrap = |i: usize| {
        let h = ((n - 1) / 2) as i64;
        ((i as i64 + h).rem_euclid(n as i64) - h) as f64
    };
    let (y0, x0) = (tau * wrap(r_star) / nn, tau * wrap(c_star) / nn);
    let (mut y, mut x) = (y0, x0);
    let NewtonScratch { kf, er, rowsum } = scratch;
    kf.clear();
    kf.extend((0..n).map(|i| signed_index(i, n) as f64));
    er.resize(n, Complex64::default());
    rowsum.resize(3 * n, Complex64::default());
    // Sums of rf * exp(i (kr y + kc x)) weighted by kr^a kc^b.
    let mut eval = |y: f64, x: f64| -> [Complex64; 6] {
        for (e, k) in er.iter_mut().zip(kf.iter()) {
            *e = Complex64::from_polar(1.0, k * x);
        }
        for u in 0..n {
            let (mut a0, mut a1, mut a2) = (
                Complex64::default(),
                Complex64::default(),
                Complex64::default(),
            );
            for v in 0..n {
                let r = rf[u * n + v];
                let t = Complex64::new(r.re as f64, r.im as f64) * er[v];
                a0 += t;
                a1 += t * kf[v];
                a2 += t * (kf[v] * kf[v]);
            }
            rowsum[3 * u] = a0;
            rowsum[3 * u + 1] = a1;
            rowsum[3 * u + 2] = a2;
        }
        let mut s = [Complex64::default(); 6];
        for u in 0..n {
            let e = Complex64::from_polar(1.0, kf[u] * y);
            let (a0, a1, a2) = (
                rowsum[3 * u] * e,
                rowsum[3 * u + 1] * e,
                rowsum[3 * u + 2] * e,
            );
            let ku = kf[u];
            s[0] += a0; // f
            s[1] += a0 * ku; // sum kr
            s[2] += a1; // sum kc
            s[3] += a0 * (ku * ku); // sum kr^2
            s[4] += a2; // sum kc^2
            s[5] += a1 * ku; // sum kr kc
        }
        s
    };
    for _ in 0..iterations {
        let [f, skr, skc, skr2, skc2, skrkc] = eval(y, x);
        let gy = -skr.im;
        let gx = -skc.im;
        let hyy = -skr2.re - f.im;
        let hxx = -skc2.re - f.im;
        let hxy = -skrkc.re;
        let det = hyy * hxx - hxy * hxy;
        y -= (hxx * gy - hxy * gx) / det;
        x -= (hyy * gx - hxy * gy) / det;
    }
    let t = (n * n) as f64;
    let mut m = eval(y, x)[0].re / t;
    // A NaN refinement falls back too.
    if m.is_nan() || m < m_int as f64 {
        (y, x, m) = (y0, x0, m_int as f64);
    }
    let cells =
        |a: f64| ((a + std::f64::consts::PI).rem_euclid(tau) - std::f64::consts::PI) * nn / tau;
    Peak {
        disp: [cells(y), cells(x)],
        integer_max: m_int,
        max: m,
        index: (r_star, c_star),
    }
}

/// Buffers of [`refine_peak`].
#[derive(Debug, Default)]
pub struct NewtonScratch {
    kf: Vec<f64>,
    er: Vec<Complex64>,
    rowsum: Vec<Complex64>,
}

#[cfg(test)]
#[allow(clippy::excessive_precision)]
mod tests {
    use super::*;

    /// Direct circular cross-correlation against the Fourier-domain response.
    #[test]
    fn fourier_correlation_equals_direct_circular_correlation() {
        let n = 9;
        let t = n * n;
        let q_sp: Vec<f32> = (0..t).map(|i| ((i * 7 % 13) as f32 - 6.0) / 6.0).collect();
        let z_sp: Vec<f32> = (0..t).map(|i| ((i * 5 % 11) as f32 - 5.0) / 5.0).collect();
        let mut fft = Fft2::new(n);
        let to_c = |v: &[f32]| {
            v.iter()
                .map(|&x| Complex32::new(x, 0.0))
                .collect::<Vec<_>>()
        };
        let (mut q, mut z) = (to_c(&q_sp), to_c(&z_sp));
        fft.forward(&mut q);
        fft.forward(&mut z);
        let mut rf = vec![Complex32::default(); t];
        response_spectrum(&q, &z, &mut rf);
        let mut work = vec![Complex32::default(); t];
        let mut resp = vec![0.0; t];
        symmetric_inverse(&rf, n, &mut fft, &mut work, &mut resp);
        for dr in 0..n {
            for dc in 0..n {
                let mut s = 0.0f64;
                for r in 0..n {
                    for c in 0..n {
                        s +=
                            q_sp[r * n + c] as f64 * z_sp[((r + dr) % n) * n + (c + dc) % n] as f64;
                    }
                }
                assert!((resp[dr * n + dc] as f64 - s).abs() < 1e-3, "({dr},{dc})");
            }
        }
    }

    /// Only the non-redundant half is read (spec 9.1): changing the ignored
    /// half changes nothing; the kept half is used.
    #[test]
    fn symmetric_inverse_reads_only_the_specified_half() {
        for n in [8usize, 9] {
            let t = n * n;
            let rf: Vec<Complex32> = (0..t)
                .map(|i| Complex32::new((i as f32 * 0.3).sin(), (i as f32 * 0.7).cos()))
                .collect();
            let mut fft = Fft2::new(n);
            let mut work = vec![Complex32::default(); t];
            let mut a = vec![0.0; t];
            symmetric_inverse(&rf, n, &mut fft, &mut work, &mut a);
            let mut changed = rf.clone();
            let half = n / 2;
            for u in 0..n {
                for v in 0..n {
                    let in_self_col = v == 0 || (n.is_multiple_of(2) && v == half);
                    if v > half || (in_self_col && u > half) {
                        changed[u * n + v] += Complex32::new(5.0, -3.0);
                    }
                }
            }
            // Imaginary parts of self-conjugate entries are ignored too.
            changed[0].im += 4.0;
            let mut b = vec![0.0; t];
            symmetric_inverse(&changed, n, &mut fft, &mut work, &mut b);
            for (x, y) in a.iter().zip(&b) {
                assert!((x - y).abs() < 1e-5, "n = {n}");
            }
        }
    }

    fn periodic_gaussian_peak(n: usize, cr: f64, sr: f64, cc: f64, sc: f64) -> Peak {
        let d = |k: usize, c: f64| {
            let x = k as f64 - c;
            (x + n as f64 / 2.0).rem_euclid(n as f64) - n as f64 / 2.0
        };
        let t = n * n;
        let mut resp = vec![0.0f32; t];
        let mut rf = vec![Complex32::default(); t];
        for r in 0..n {
            for c in 0..n {
                let v = (-0.5 * d(r, cr).powi(2) / sr.powi(2)).exp()
                    * (-0.5 * d(c, cc).powi(2) / sc.powi(2)).exp();
                resp[r * n + c] = v as f32;
                rf[r * n + c] = Complex32::new(v as f32, 0.0);
            }
        }
        Fft2::new(n).forward(&mut rf);
        refine_peak(&rf, &resp, n, 5, &mut NewtonScratch::default())
    }

    /// Spec 17.3: Newton refinement on analytic peaks.
    #[test]
    fn newton_finds_analytic_peaks() {
        let p = periodic_gaussian_peak(38, 2.3, 1.5, -1.6, 1.5);
        assert_eq!(p.index, (2, 36));
        assert!((p.integer_max - 0.9459594689).abs() < 1e-6);
        assert!(
            (p.disp[0] - 2.29998223).abs() < 1e-5 && (p.disp[1] + 1.60001098).abs() < 1e-5,
            "{p:?}"
        );
        assert!((p.max - 0.99999148).abs() < 1e-5);
        let p = periodic_gaussian_peak(38, -18.7, 1.2, 0.45, 1.0);
        assert_eq!(p.index, (19, 0));
        assert!(
            (p.disp[0] + 18.70069783).abs() < 1e-4 && (p.disp[1] - 0.44841344).abs() < 1e-4,
            "{p:?}"
        );
    }

    #[test]
    fn signed_indices_and_column_major_ties() {
        let k: Vec<i64> = (0..38).map(|i| signed_index(i, 38)).collect();
        assert_eq!((k[0], k[19], k[20], k[37]), (0, 19, -18, -1));
        let mut m = vec![0.0; 9];
        m[1] = 1.0; // (0, 1)
        m[3] = 1.0; // (1, 0): first in column-major order
        assert_eq!(first_max(&m, 3), (1, 0));
    }
}
