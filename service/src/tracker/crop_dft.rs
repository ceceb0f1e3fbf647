//! The ADMM's projection onto the filter support, `H = DFT(s * P(IDFT(M)))`,
//! computed as pruned DFTs: only the support's rows and columns of the
//! spatial array are produced and read, as small matrix products against
//! precomputed twiddles. With a support of `rows x cols` cells in an
//! `n x n` grid this costs `2 rows n^2 + 2 rows cols n` complex
//! multiply-adds instead of four full 2-D transforms, and is exact up to
//! floating-point rounding. A support taller than wide is handled on the
//! transposed arrays (the 2-D DFT commutes with transposition), so the
//! `n^2` term always carries the support's shorter side.

use rustfft::num_complex::{Complex32, Complex64};

use super::filter::Crop;

#[derive(Debug)]
pub(crate) struct CropDft {
    n: usize,
    /// The support as it is applied: transposed when `transposed`.
    crop: Crop,
    transposed: bool,
    /// The transposed input and output when `transposed`.
    t_in: Vec<Complex32>,
    t_out: Vec<Complex32>,
    /// `e^{+2 pi i u r / n} / n^2` for the support rows r: `rows x n`.
    inv_rows: Vec<Complex32>,
    /// `e^{+2 pi i v c / n}` for the support columns c: `cols x n`.
    inv_cols: Vec<Complex32>,
    /// `e^{-2 pi i v c / n}` for the support columns c: `cols x n`.
    fwd_cols: Vec<Complex32>,
    /// `e^{-2 pi i u r / n}` for the support rows r: `n x rows`.
    fwd_rows: Vec<Complex32>,
    /// Support rows of the half-transformed array: `rows x n`.
    partial: Vec<Complex32>,
    /// The spatial values on the support: `rows x cols`.
    support: Vec<Complex32>,
}

impl CropDft {
    pub(crate) fn new(n: usize, crop: Crop) -> CropDft {
        let transposed = crop.cols < crop.rows;
        let crop = if transposed {
            Crop {
                r0: crop.c0,
                c0: crop.r0,
                rows: crop.cols,
                cols: crop.rows,
            }
        } else {
            crop
        };
        // Twiddles in f64, rounded once: as accurate as the FFT's own.
        let w = |k: usize, sign: f64, scale: f64| {
            let angle = sign * 2.0 * std::f64::consts::PI * (k % n) as f64 / n as f64;
            let z = Complex64::from_polar(scale, angle);
            Complex32::new(z.re as f32, z.im as f32)
        };
        let inv_scale = 1.0 / (n * n) as f64;
        let rows: Vec<usize> = (crop.r0..crop.r0 + crop.rows).collect();
        let cols: Vec<usize> = (crop.c0..crop.c0 + crop.cols).collect();
        let z = Complex32::default();
        let buffer = if transposed {
            vec![z; n * n]
        } else {
            Vec::new()
        };
        CropDft {
            n,
            crop,
            transposed,
            t_in: buffer.clone(),
            t_out: buffer,
            inv_rows: rows
                .iter()
                .flat_map(|&r| (0..n).map(move |u| w(u * r, 1.0, inv_scale)))
                .collect(),
            inv_cols: cols
                .iter()
                .flat_map(|&c| (0..n).map(move |v| w(v * c, 1.0, 1.0)))
                .collect(),
            fwd_cols: cols
                .iter()
                .flat_map(|&c| (0..n).map(move |v| w(v * c, -1.0, 1.0)))
                .collect(),
            fwd_rows: (0..n)
                .flat_map(|u| rows.iter().map(move |&r| w(u * r, -1.0, 1.0)))
                .collect(),
            partial: vec![z; crop.rows * n],
            support: vec![z; crop.rows * crop.cols],
        }
    }

    #[cfg(test)]
    pub(crate) fn crop(&self) -> Crop {
        if self.transposed {
            Crop {
                r0: self.crop.c0,
                c0: self.crop.r0,
                rows: self.crop.cols,
                cols: self.crop.rows,
            }
        } else {
            self.crop
        }
    }

    /// `out = DFT(scale * P(IDFT(m)))` for one `n x n` spectrum `m`.
    pub(crate) fn project(&mut self, m: &[Complex32], scale: f32, out: &mut [Complex32]) {
        if self.transposed {
            let (mut t_in, mut t_out) = (
                std::mem::take(&mut self.t_in),
                std::mem::take(&mut self.t_out),
            );
            transpose(m, &mut t_in, self.n);
            self.project_rows(&t_in, scale, &mut t_out);
            transpose(&t_out, out, self.n);
            (self.t_in, self.t_out) = (t_in, t_out);
        } else {
            self.project_rows(m, scale, out);
        }
    }

    /// [`Self::project`] with the support's rows as the shorter side.
    fn project_rows(&mut self, m: &[Complex32], scale: f32, out: &mut [Complex32]) {
        let (n, rows, cols) = (self.n, self.crop.rows, self.crop.cols);
        // Inverse over u, only for the support rows: partial[i][v].
        for (p, e) in self
            .partial
            .chunks_exact_mut(n)
            .zip(self.inv_rows.chunks_exact(n))
        {
            p.fill(Complex32::default());
            for (mu, &eu) in m.chunks_exact(n).zip(e) {
                axpy(p, eu, mu);
            }
        }
        // Inverse over v at the support columns, times the w-step scale.
        for (s, p) in self
            .support
            .chunks_exact_mut(cols)
            .zip(self.partial.chunks_exact(n))
        {
            for (sj, e) in s.iter_mut().zip(self.inv_cols.chunks_exact(n)) {
                *sj = dot(p, e) * scale;
            }
        }
        // Forward over c: partial[i][v] = sum_j support[i][j] e^{-i v c_j}.
        for (p, s) in self
            .partial
            .chunks_exact_mut(n)
            .zip(self.support.chunks_exact(cols))
        {
            p.fill(Complex32::default());
            for (&sj, e) in s.iter().zip(self.fwd_cols.chunks_exact(n)) {
                axpy(p, sj, e);
            }
        }
        // Forward over r: out[u][v] = sum_i e^{-i u r_i} partial[i][v].
        for (o, e) in out
            .chunks_exact_mut(n)
            .zip(self.fwd_rows.chunks_exact(rows))
        {
            o.fill(Complex32::default());
            for (&eu, p) in e.iter().zip(self.partial.chunks_exact(n)) {
                axpy(o, eu, p);
            }
        }
    }
}

fn transpose(src: &[Complex32], dst: &mut [Complex32], n: usize) {
    for r in 0..n {
        for c in 0..n {
            dst[c * n + r] = src[r * n + c];
        }
    }
}

/// `y += a * x`.
#[inline]
fn axpy(y: &mut [Complex32], a: Complex32, x: &[Complex32]) {
    for (yi, xi) in y.iter_mut().zip(x) {
        *yi += a * *xi;
    }
}

/// `sum x_k * w_k`.
#[inline]
fn dot(x: &[Complex32], w: &[Complex32]) -> Complex32 {
    x.iter().zip(w).map(|(a, b)| a * b).sum()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tracker::fft::Fft2;

    /// Against the plain definition: full inverse, crop, full forward.
    #[test]
    fn matches_full_transforms_with_cropping() {
        for (n, fh, fw) in [
            (12, 4, 3),
            (13, 5, 7),
            (38, 8, 6),
            (50, 14, 6),
            (9, 9, 9),
            (7, 1, 1),
        ] {
            let crop = Crop::centred(n, fh, fw);
            let m: Vec<Complex32> = (0..n * n)
                .map(|i| Complex32::new((i as f32 * 0.37).sin(), (i as f32 * 0.71).cos()))
                .collect();
            let scale = 0.8;
            let mut fft = Fft2::new(n);
            let mut want = m.clone();
            fft.inverse(&mut want);
            for r in 0..n {
                for c in 0..n {
                    let inside = (crop.r0..crop.r0 + crop.rows).contains(&r)
                        && (crop.c0..crop.c0 + crop.cols).contains(&c);
                    want[r * n + c] = if inside {
                        want[r * n + c] * scale
                    } else {
                        Complex32::default()
                    };
                }
            }
            fft.forward(&mut want);
            let mut got = vec![Complex32::default(); n * n];
            let mut dft = CropDft::new(n, crop);
            assert_eq!(dft.crop(), crop);
            dft.project(&m, scale, &mut got);
            let norm = want.iter().map(|v| v.norm()).fold(0.0f32, f32::max);
            for (g, w) in got.iter().zip(&want) {
                assert!((g - w).norm() <= 1e-5 * norm, "n={n}: {g} vs {w}");
            }
        }
    }
}
