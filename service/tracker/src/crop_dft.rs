//! The ADMM's two transforms between spectra and the filter support: the
//! support's values of an inverse DFT, and the forward DFT of an array that
//! is zero outside the support (the projection `H = DFT(P(IDFT(m)))` is
//! the one after the other). They are pruned DFTs: only the support's rows
//! and columns of the spatial array are produced and read, as small matrix
//! products against precomputed twiddles. With a support of `rows x cols`
//! cells in an `n x n` grid the pair costs `2 rows n^2` real-by-complex and
//! `2 rows cols n` complex multiply-adds instead of two full 2-D
//! transforms, and is exact up to floating-point rounding. A support
//! taller than wide is handled on transposed arrays (the 2-D DFT commutes
//! with transposition), so the `n^2` term always carries the support's
//! shorter side; the caller keeps its arrays in that layout, converting
//! with `load` and `store`.
//!
//! The two `n^2` products (over the frequency rows u) use the twiddles'
//! symmetry `w(n - u) = conj(w(u))`, which halves their arithmetic: the
//! inverse sums `c_u (m_u + m_{n-u}) + s_u i (m_u - m_{n-u})` over half
//! the rows, with real coefficients `w(u) = c_u + i s_u`, and the forward
//! one computes `A = sum c p` and `B = sum s p` once for the outputs `A +
//! iB` at u and `A - iB` at `n - u`. Both keep the `folded` layout of `n`
//! rows: the `c` rows `u = 0 .. n - pairs` first, then the `s` rows `u = 1
//! ..= pairs`. This sums in another order than the plain products, so the
//! results differ from theirs in the last bits (docs/performance.md).

use rustfft::num_complex::{Complex32, Complex64};

use super::combine::{combine, fold, unfold, Rows};
use super::filter::Crop;
use super::planes::Planes;
use super::simd::MulAdd;
use super::transpose::transposed_product;

#[derive(Debug)]
pub(crate) struct CropDft {
    n: usize,
    /// The support as it is applied: transposed when `transposed`.
    crop: Crop,
    transposed: bool,
    /// Twiddles: `e^{+2 pi i u r / n} / n^2` for the support rows r,
    /// folded (`rows x n` real), `e^{+2 pi i v c / n}` for the support
    /// columns c (`n x cols`, real and imaginary planes), `e^{-2 pi i v c /
    /// n}` (`cols x n`, planes) and `e^{-2 pi i u r / n}` folded (`n x rows`
    /// real), each laid out as the products read it.
    inv_rows: Vec<f32>,
    inv_cols: Planes,
    fwd_cols: Planes,
    fwd_rows: Vec<f32>,
    /// An `n x n` array in the folded layout (also the scratch of the
    /// transposed `load` and `store`), the support rows of the
    /// half-transformed array (`rows x n`) and the spatial support (`rows x
    /// cols`).
    folded: Planes,
    partial: Planes,
    support: Planes,
}

impl CropDft {
    pub(crate) fn new(n: usize, crop: Crop) -> CropDft {
        let transposed = crop.cols < crop.rows;
        let crop = if transposed { crop.transposed() } else { crop };
        // Twiddles in f64, rounded once: as accurate as the FFT's own.
        let w = |k: usize, sign: f64, scale: f64| {
            let angle = sign * 2.0 * std::f64::consts::PI * (k % n) as f64 / n as f64;
            let z = Complex64::from_polar(scale, angle);
            Complex32::new(z.re as f32, z.im as f32)
        };
        // The folded row t's coefficient of `w(u r)`: its real part for a
        // `c` row, its imaginary part for an `s` row.
        let pairs = (n - 1) / 2;
        let folded_twiddle = |t: usize, r: usize, sign: f64, scale: f64| {
            if t < n - pairs {
                w(t * r, sign, scale).re
            } else {
                w((t + 1 + pairs - n) * r, sign, scale).im
            }
        };
        let inv_scale = 1.0 / (n * n) as f64;
        let rows: Vec<usize> = (crop.r0..crop.r0 + crop.rows).collect();
        let cols: Vec<usize> = (crop.c0..crop.c0 + crop.cols).collect();
        CropDft {
            n,
            crop,
            transposed,
            inv_rows: rows
                .iter()
                .flat_map(|&r| (0..n).map(move |t| folded_twiddle(t, r, 1.0, inv_scale)))
                .collect(),
            inv_cols: Planes::from_iter(
                (0..n).flat_map(|v| cols.iter().map(move |&c| w(v * c, 1.0, 1.0))),
            ),
            fwd_cols: Planes::from_iter(
                cols.iter()
                    .flat_map(|&c| (0..n).map(move |v| w(v * c, -1.0, 1.0))),
            ),
            fwd_rows: (0..n)
                .flat_map(|t| rows.iter().map(move |&r| folded_twiddle(t, r, -1.0, 1.0)))
                .collect(),
            folded: Planes::zeros(n * n),
            partial: Planes::zeros(crop.rows * n),
            support: Planes::zeros(crop.rows * crop.cols),
        }
    }

    /// Copies interleaved `n x n` spectra into `planes` in the layout
    /// [`Self::inverse`] and [`Self::forward`] work in (transposed for a
    /// tall support).
    pub(crate) fn load(&mut self, planes: &mut Planes, values: &[Complex32]) {
        if !self.transposed {
            return planes.load(values);
        }
        let t = self.n * self.n;
        let blocks = planes
            .re
            .chunks_exact_mut(t)
            .zip(planes.im.chunks_exact_mut(t));
        for ((re, im), block) in blocks.zip(values.chunks_exact(t)) {
            self.folded.load(block);
            transposed_product(&self.folded.re, &[], self.n, re);
            transposed_product(&self.folded.im, &[], self.n, im);
        }
    }

    /// Copies `planes`, in the layout of [`Self::load`], out as
    /// interleaved `n x n` spectra.
    pub(crate) fn store(&mut self, planes: &Planes, out: &mut [Complex32]) {
        if !self.transposed {
            return planes.store(out);
        }
        let t = self.n * self.n;
        let blocks = planes.re.chunks_exact(t).zip(planes.im.chunks_exact(t));
        for ((re, im), block) in blocks.zip(out.chunks_exact_mut(t)) {
            transposed_product(re, &[], self.n, &mut self.folded.re);
            transposed_product(im, &[], self.n, &mut self.folded.im);
            self.folded.store(block);
        }
    }

    /// The support in the caller's (untransposed) layout.
    #[cfg(test)]
    pub(crate) fn crop(&self) -> Crop {
        if self.transposed {
            self.crop.transposed()
        } else {
            self.crop
        }
    }

    /// The cell (row, col, untransposed) of element `k` of the support's
    /// values in the layout of [`Self::inverse`].
    pub(crate) fn support_cell(&self, k: usize) -> (usize, usize) {
        let (i, j) = (k / self.crop.cols, k % self.crop.cols);
        let (r, c) = (self.crop.r0 + i, self.crop.c0 + j);
        if self.transposed {
            (c, r)
        } else {
            (r, c)
        }
    }

    /// The index of element (row, col) of an `n x n` array in the layout
    /// of [`Self::load`].
    pub(crate) fn index(&self, row: usize, col: usize) -> usize {
        if self.transposed {
            col * self.n + row
        } else {
            row * self.n + col
        }
    }

    /// Values in the support, `rows x cols` in the layout of [`Self::load`].
    pub(crate) fn support_len(&self) -> usize {
        self.crop.rows * self.crop.cols
    }

    /// The support's values of `IDFT(m)` for one `n x n` spectrum `m` in
    /// the layout of [`Self::load`]: row-major, `rows x cols`.
    #[inline(always)]
    pub(crate) fn inverse<M: MulAdd>(&mut self, m: (&[f32], &[f32])) -> (&[f32], &[f32]) {
        let (n, cols) = (self.n, self.crop.cols);
        let (folded, partial) = (&mut self.folded, &mut self.partial);
        // Over u, only for the support rows: partial[i][v].
        fold::<true>(m, Rows::contiguous(n, n), folded.all_mut());
        combine::<4, M, _>(partial.all_mut(), &self.inv_rows[..], folded.all(), n);
        // Over v at the support columns: sum_v partial[i][v] e^{+i v c_j}.
        let support = self.support.all_mut();
        combine::<2, M, _>(support, partial.all(), self.inv_cols.all(), cols);
        self.support.all()
    }

    /// `out = DFT(s)` of the `n x n` array that is `s` (from
    /// [`Self::inverse`]'s layout) on the support and 0 elsewhere, in the
    /// layout of [`Self::load`].
    #[inline(always)]
    pub(crate) fn forward<M: MulAdd>(
        &mut self,
        s: (&[f32], &[f32]),
        out: (&mut [f32], &mut [f32]),
    ) {
        let n = self.n;
        let (folded, partial) = (&mut self.folded, &mut self.partial);
        // Over c: partial[i][v] = sum_j s[i][j] e^{-i v c_j}.
        combine::<2, M, _>(partial.all_mut(), s, self.fwd_cols.all(), n);
        // Over r: out[u][v] = sum_i e^{-i u r_i} partial[i][v].
        combine::<4, M, _>(folded.all_mut(), &self.fwd_rows[..], partial.all(), n);
        unfold(folded.all(), out, n, n);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fft::Fft2;
    use crate::simd::{Fused, Separate};

    /// `out = DFT(scale P(IDFT(m)))`.
    fn project<M: MulAdd>(
        dft: &mut CropDft,
        m: (&[f32], &[f32]),
        scale: f32,
        out: (&mut [f32], &mut [f32]),
    ) {
        let (re, im) = dft.inverse::<M>(m);
        let scaled = Planes {
            re: re.iter().map(|v| v * scale).collect(),
            im: im.iter().map(|v| v * scale).collect(),
        };
        assert_eq!(scaled.re.len(), dft.support_len());
        dft.forward::<M>(scaled.all(), out);
    }

    /// The inverse then the forward transform against the plain definition
    /// (full inverse, crop, full forward), with multiply-adds fused and
    /// separate.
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
                    want[r * n + c] = if crop.contains(r, c) {
                        want[r * n + c] * scale
                    } else {
                        Complex32::default()
                    };
                }
            }
            fft.forward(&mut want);
            let mut dft = CropDft::new(n, crop);
            assert_eq!(dft.crop(), crop);
            assert_eq!(dft.transposed, fw < fh);
            let mut input = Planes::zeros(n * n);
            let mut got = vec![Complex32::default(); n * n];
            let mut out = Planes::zeros(n * n);
            dft.load(&mut input, &m);
            let norm = want.iter().map(|v| v.norm()).fold(0.0f32, f32::max);
            for fused in [false, true] {
                if fused {
                    project::<Fused>(&mut dft, input.all(), scale, out.all_mut());
                } else {
                    project::<Separate>(&mut dft, input.all(), scale, out.all_mut());
                }
                dft.store(&out, &mut got);
                for (g, w) in got.iter().zip(&want) {
                    assert!((g - w).norm() <= 1e-5 * norm, "n={n}, {fused}: {g} vs {w}");
                }
            }
        }
    }
}
