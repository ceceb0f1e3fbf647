//! Forward 2-D DFTs of windowed real `n x n` arrays (the feature
//! channels), two at a time, as vector matrix products instead of FFTs.
//!
//! The grid sides of the presets have large prime factors (38 = 2 x 19),
//! for which rustfft has only scalar kernels; a product against a twiddle
//! matrix runs on whole vectors. Each axis takes one radix-2 step for an
//! even n (two DFTs of length n/2, over the even and the odd rows) and does
//! each length-`len` DFT as a product against `len x len` twiddles, halved
//! by their symmetry `w(len - k) = conj(w(k))` (`combine::fold`).
//!
//! The arrays are windowed into the transposed layout, so that the first
//! axis (along the rows) runs down the columns of what is loaded, with the
//! two real arrays as the real and imaginary planes of one. A real array's
//! spectrum is Hermitian, so only its columns v = 0 ..= n/2 are computed.
//! They are transposed, the two arrays side by side, for the second axis,
//! whose result is then the spectra's left halves in row-major order; the
//! right halves follow by symmetry. This sums in another order than an
//! FFT, so the results differ from rustfft's in the last bits.
//!
//! The products grow as `n^3` where an FFT grows as `n^2 log n`: on the
//! presets' grids (38 to 50 cells a side) they are faster than rustfft
//! (docs/performance.md), on a much larger grid they would not be.

use rustfft::num_complex::{Complex32, Complex64};

use super::combine::{combine, fold, unfold, Rows};
use super::planes::Planes;
use super::simd::MulAdd;
use super::transpose::transposed_product;

#[derive(Debug)]
pub struct RealDft2 {
    n: usize,
    /// Columns of the spectrum computed (v = 0 ..= n/2).
    half: usize,
    /// Sub-transforms per axis (2 for an even n, else 1) and their length.
    radix: usize,
    len: usize,
    /// The folded length-`len` DFT: `cos(2 pi v k / len)` for v, k in 0 ..
    /// len - pairs (the `c` rows), then `-sin(2 pi v k / len)` for v, k in 1
    /// ..= pairs (the `s` rows), row-major.
    cos: Vec<f32>,
    sin: Vec<f32>,
    /// `e^{-2 pi i k / n}`, k = 0 ..= len: the radix-2 steps' twiddles.
    twiddle: Vec<Complex32>,
    /// A row of zeros: the imaginary part of the sums that have none.
    zeros: Vec<f32>,
    /// Scratch: the windowed arrays transposed; one sub-transform's folded
    /// rows; the sub-transforms' sums (radix blocks of `len` rows in the
    /// folded layout); the first axis's result (rows v, the first array's
    /// then the second's); that transposed for the second axis (rows r,
    /// the arrays side by side: `2 half` values); the
    /// second axis's sub-spectra and its result (rows u).
    input: Planes,
    folded: Planes,
    sums: Planes,
    first: Planes,
    columns: Planes,
    spectra: Planes,
    rows: Planes,
}

impl RealDft2 {
    pub fn new(n: usize) -> RealDft2 {
        assert!(n > 0, "an empty grid has no transform");
        let radix = if n.is_multiple_of(2) { 2 } else { 1 };
        let len = n / radix;
        let pairs = (len - 1) / 2;
        let half = n / 2 + 1;
        // In f64, rounded once: as accurate as an FFT's twiddles.
        let angle = |k: usize, of: usize| 2.0 * std::f64::consts::PI * (k % of) as f64 / of as f64;
        let cos = (0..len - pairs)
            .flat_map(|v| (0..len - pairs).map(move |k| angle(v * k, len).cos() as f32))
            .collect();
        let sin = (1..=pairs)
            .flat_map(|v| (1..=pairs).map(move |k| -angle(v * k, len).sin() as f32))
            .collect();
        let twiddle = (0..=len)
            .map(|k| {
                let z = Complex64::from_polar(1.0, -angle(k, n));
                Complex32::new(z.re as f32, z.im as f32)
            })
            .collect();
        let size = n * 2 * half;
        RealDft2 {
            n,
            half,
            radix,
            len,
            cos,
            sin,
            twiddle,
            zeros: vec![0.0; n],
            input: Planes::zeros(n * n),
            folded: Planes::zeros(size),
            sums: Planes::zeros(size),
            first: Planes::zeros(size),
            columns: Planes::zeros(size),
            spectra: Planes::zeros(size),
            rows: Planes::zeros(size),
        }
    }

    simd_dispatch! {
    /// The spectra of `x.0 * window` and `x.1 * window` (real `n x n`
    /// arrays, row-major, the product element-wise) into `out` (`n x n`
    /// interleaved, the first's then the second's), unnormalised as
    /// `Fft2::forward`. An `out` of one spectrum takes the first only.
    pub fn forward_pair / forward_pair_avx512 / forward_pair_avx2 / forward_pair_any<M>(
        &mut self,
        x: (&[f32], &[f32]),
        window: &[f32],
        out: &mut [Complex32],
    ) {
        let (n, radix, len, half) = (self.n, self.radix, self.len, self.half);
        let wide = 2 * half;
        assert!(x.0.len() == n * n && x.1.len() == n * n && window.len() == n * n);
        assert!(out.len() == n * n || out.len() == 2 * n * n);
        transposed_product(x.0, window, n, &mut self.input.re);
        transposed_product(x.1, window, n, &mut self.input.im);
        // First axis: sub-transform p over the loaded rows p, p + radix, ...
        for p in 0..radix {
            let rows = Rows { first: p, step: radix, len, width: n };
            let block = p * len * n..(p + 1) * len * n;
            let twiddles = (&self.cos[..], &self.sin[..]);
            let sums = self.sums.range_mut(block);
            sub_dft::<M>(self.input.all(), rows, twiddles, self.folded.all_mut(), sums);
        }
        self.first_radix_step::<M>();
        // Column r of `first` is row r of `columns`.
        transposed_product(&self.first.re, &[], n, &mut self.columns.re);
        transposed_product(&self.first.im, &[], n, &mut self.columns.im);
        // Second axis, down the columns of `columns`.
        for p in 0..radix {
            let rows = Rows { first: p, step: radix, len, width: wide };
            let block = p * len * wide..(p + 1) * len * wide;
            let twiddles = (&self.cos[..], &self.sin[..]);
            let sums = self.sums.range_mut(block.clone());
            sub_dft::<M>(self.columns.all(), rows, twiddles, self.folded.all_mut(), sums);
            let sums = (&self.sums.re[block.clone()], &self.sums.im[block.clone()]);
            let spectra = if radix == 1 { &mut self.rows } else { &mut self.spectra };
            unfold(sums, spectra.range_mut(block), len, wide);
        }
        if radix == 2 {
            self.second_radix_step::<M>();
        }
        self.write_out(out);
    }
    }

    /// The first axis's columns v = 0 ..= n/2, as rows of `self.first`
    /// (the first array's, then the second's), from its sub-transforms'
    /// sums.
    #[inline(always)]
    fn first_radix_step<M: MulAdd>(&mut self) {
        let (n, radix, len, half) = (self.n, self.radix, self.len, self.half);
        let pairs = (len - 1) / 2;
        let sums = &self.sums;
        let (re, im) = self.first.all_mut();
        let (re_a, re_b) = re.split_at_mut(half * n);
        let (im_a, im_b) = im.split_at_mut(half * n);
        for v in 0..half {
            // Sub-transform p's value at v (mod len): the real part from
            // its `c` rows, the imaginary part from its `s` rows (none at 0
            // and len/2), conjugated above len/2 (real input, Hermitian).
            let sub = |p: usize| {
                let e = v % len;
                let (k, sign) = if e <= len / 2 {
                    (e, 1.0)
                } else {
                    (len - e, -1.0)
                };
                let at = |row: usize| (p * len + row) * n..(p * len + row + 1) * n;
                let imag = (1..=pairs).contains(&k).then(|| at(len - pairs + k - 1));
                (at(k), imag, sign)
            };
            let row = v * n..(v + 1) * n;
            let (ra, ia) = (&mut re_a[row.clone()], &mut im_a[row.clone()]);
            let (rb, ib) = (&mut re_b[row.clone()], &mut im_b[row]);
            let (real, imag, sign) = sub(0);
            ra.copy_from_slice(&sums.re[real.clone()]);
            rb.copy_from_slice(&sums.im[real]);
            match imag {
                Some(imag) => {
                    let (sa, sb) = (&sums.re[imag.clone()], &sums.im[imag]);
                    for c in 0..n {
                        (ia[c], ib[c]) = (sign * sa[c], sign * sb[c]);
                    }
                }
                None => {
                    ia.fill(0.0);
                    ib.fill(0.0);
                }
            }
            if radix == 2 {
                let (real, imag, sign) = sub(1);
                let w = self.twiddle[v];
                let (xa, xb) = (&sums.re[real.clone()], &sums.im[real]);
                let (ya, yb) = match imag {
                    Some(imag) => (&sums.re[imag.clone()], &sums.im[imag]),
                    None => (&self.zeros[..], &self.zeros[..]),
                };
                for c in 0..n {
                    // E_0 + w E_1.
                    let (xr, xi) = (xa[c], sign * ya[c]);
                    ra[c] = M::mul_add(w.re, xr, M::mul_add(-w.im, xi, ra[c]));
                    ia[c] = M::mul_add(w.re, xi, M::mul_add(w.im, xr, ia[c]));
                    let (xr, xi) = (xb[c], sign * yb[c]);
                    rb[c] = M::mul_add(w.re, xr, M::mul_add(-w.im, xi, rb[c]));
                    ib[c] = M::mul_add(w.re, xi, M::mul_add(w.im, xr, ib[c]));
                }
            }
        }
    }

    /// The second axis's radix-2 step: rows u and `u + len` of `self.rows`
    /// from the two sub-spectra's rows u.
    #[inline(always)]
    fn second_radix_step<M: MulAdd>(&mut self) {
        let (len, wide) = (self.len, 2 * self.half);
        let (spectra, rows) = (&self.spectra, &mut self.rows);
        let (lo_re, hi_re) = rows.re.split_at_mut(len * wide);
        let (lo_im, hi_im) = rows.im.split_at_mut(len * wide);
        for u in 0..len {
            let w = self.twiddle[u];
            let at = |p: usize| (p * len + u) * wide..(p * len + u + 1) * wide;
            let (er, ei) = (&spectra.re[at(0)], &spectra.im[at(0)]);
            let (or, oi) = (&spectra.re[at(1)], &spectra.im[at(1)]);
            let row = u * wide..(u + 1) * wide;
            let (lr, li) = (&mut lo_re[row.clone()], &mut lo_im[row.clone()]);
            let (hr, hi) = (&mut hi_re[row.clone()], &mut hi_im[row]);
            for l in 0..wide {
                let tr = M::mul_add(w.re, or[l], -(w.im * oi[l]));
                let ti = M::mul_add(w.re, oi[l], w.im * or[l]);
                (lr[l], hr[l]) = (er[l] + tr, er[l] - tr);
                (li[l], hi[l]) = (ei[l] + ti, ei[l] - ti);
            }
        }
    }

    /// `self.rows` (rows u, the arrays' values at v = 0 ..= n/2 side by
    /// side) out as interleaved `n x n` spectra, the columns v > n/2 from
    /// the symmetry `X[u][v] = conj(X[n - u][n - v])` of real arrays'
    /// spectra.
    #[inline(always)]
    fn write_out(&self, out: &mut [Complex32]) {
        let (n, half) = (self.n, self.half);
        let wide = 2 * half;
        let rows = &self.rows;
        for (array, spectrum) in out.chunks_exact_mut(n * n).enumerate() {
            let lane = array * half;
            let values = |u: usize| {
                let at = u * wide + lane..u * wide + lane + half;
                (&rows.re[at.clone()], &rows.im[at])
            };
            for (u, row) in spectrum.chunks_exact_mut(n).enumerate() {
                let (left, right) = row.split_at_mut(half);
                let (re, im) = values(u);
                for ((z, &re), &im) in left.iter_mut().zip(re).zip(im) {
                    *z = Complex32::new(re, im);
                }
                // v = half .. n from the mirror row's v = n - half down to 1.
                let (re, im) = values((n - u) % n);
                for (j, z) in right.iter_mut().enumerate() {
                    let v = n - half - j;
                    *z = Complex32::new(re[v], -im[v]);
                }
            }
        }
    }
}

/// One length-`len` DFT over `rows` of `x`: its folded rows into `folded`,
/// then their sums into `sums` in the folded layout (`c` rows: the real
/// parts of a real input's spectrum, or `A`; `s` rows: the imaginary parts,
/// or `B`, of `A + iB`, see `unfold`).
#[inline(always)]
fn sub_dft<M: MulAdd>(
    x: (&[f32], &[f32]),
    rows: Rows,
    (cos, sin): (&[f32], &[f32]),
    folded: (&mut [f32], &mut [f32]),
    sums: (&mut [f32], &mut [f32]),
) {
    let (len, width) = (rows.len, rows.width);
    let pairs = (len - 1) / 2;
    let size = len * width;
    let folded = (&mut folded.0[..size], &mut folded.1[..size]);
    fold::<false>(x, rows, (&mut *folded.0, &mut *folded.1));
    let split = (len - pairs) * width;
    let (c_re, s_re) = sums.0.split_at_mut(split);
    let (c_im, s_im) = sums.1.split_at_mut(split);
    combine::<4, M, _>(
        (c_re, c_im),
        cos,
        (&folded.0[..split], &folded.1[..split]),
        width,
    );
    if pairs > 0 {
        combine::<4, M, _>(
            (s_re, s_im),
            sin,
            (&folded.0[split..], &folded.1[split..]),
            width,
        );
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(len: usize, k: f32) -> Vec<f32> {
        (0..len).map(|i| (i as f32 * k).sin() + 0.25).collect()
    }

    /// Against the definition, summed in f64.
    #[test]
    fn matches_the_definition() {
        for n in [1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13, 38, 39, 50] {
            let (a, b) = (noise(n * n, 0.37), noise(n * n, 1.3));
            let mut dft = RealDft2::new(n);
            let mut got = vec![Complex32::default(); 2 * n * n];
            let window: Vec<f32> = (0..n * n)
                .map(|i| 1.0 - 0.5 * (i % 7) as f32 / 7.0)
                .collect();
            dft.forward_pair((&a, &b), &window, &mut got);
            let mut single = vec![Complex32::default(); n * n];
            dft.forward_pair((&a, &b), &window, &mut single);
            assert_eq!(single[..], got[..n * n], "n={n}");
            for (x, spectrum) in [&a, &b].into_iter().zip(got.chunks_exact(n * n)) {
                let mut norm = 0.0f64;
                let want: Vec<Complex64> = (0..n * n)
                    .map(|i| {
                        let (u, v) = (i / n, i % n);
                        let mut s = Complex64::default();
                        for r in 0..n {
                            for c in 0..n {
                                let ang =
                                    -2.0 * std::f64::consts::PI * ((u * r + v * c) % n) as f64
                                        / n as f64;
                                let x = x[r * n + c] * window[r * n + c];
                                s += Complex64::from_polar(x as f64, ang);
                            }
                        }
                        norm = norm.max(s.norm());
                        s
                    })
                    .collect();
                for (g, w) in spectrum.iter().zip(&want) {
                    let g = Complex64::new(g.re as f64, g.im as f64);
                    assert!((g - w).norm() <= 1e-5 * norm, "n={n}: {g} vs {w}");
                }
            }
        }
    }

    /// A vector copy of `forward_pair`.
    #[cfg(target_arch = "x86_64")]
    type Copy = unsafe fn(&mut RealDft2, (&[f32], &[f32]), &[f32], &mut [Complex32]);

    /// `copy` gives the bits of the portable code with fused multiply-adds
    /// (`f32::mul_add`, a software `fmaf` there), and the baseline's
    /// results up to rounding.
    #[cfg(target_arch = "x86_64")]
    fn transforms_as_the_portable_code_with_fused_multiply_adds(copy: Copy) {
        use crate::simd::{assert_close, bits, Fused, Separate};
        for n in [38, 39, 50, 7] {
            let (a, b) = (noise(n * n, 0.37), noise(n * n, 1.3));
            let window = noise(n * n, 0.11);
            let mut dft = RealDft2::new(n);
            let mut fused = vec![Complex32::default(); 2 * n * n];
            let (mut separate, mut vector) = (fused.clone(), fused.clone());
            dft.forward_pair_any::<Fused>((&a, &b), &window, &mut fused);
            dft.forward_pair_any::<Separate>((&a, &b), &window, &mut separate);
            // SAFETY: the CPU has the copy's instruction sets (the callers
            // are ignored elsewhere).
            unsafe { copy(&mut dft, (&a, &b), &window, &mut vector) };
            let flat = |v: &[Complex32]| v.iter().flat_map(|z| [z.re, z.im]).collect::<Vec<_>>();
            assert_eq!(bits(&flat(&fused)), bits(&flat(&vector)), "n={n}");
            assert_close(&flat(&vector), &flat(&separate), 1e-6, &format!("n={n}"));
        }
    }

    vector_copy_tests! {
        transforms_as_the_portable_code_with_fused_multiply_adds:
            avx2_copy_transforms_as_the_portable_code_with_fused_multiply_adds(RealDft2::forward_pair_avx2),
            avx512_copy_transforms_as_the_portable_code_with_fused_multiply_adds(RealDft2::forward_pair_avx512)
    }
}
