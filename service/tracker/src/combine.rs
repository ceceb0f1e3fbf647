//! Vector kernels of the matrix DFTs (the ADMM's projection and the
//! features' forward transforms): linear combinations of rows and
//! sum-and-difference passes, over arrays kept as separate real and
//! imaginary planes. They are `#[inline(always)]`, so that each caller's
//! vector copies include them, and the products' multiply-adds are `M`'s (see
//! `simd`).

use super::simd::MulAdd;

/// Where `len` rows of `width` values lie in an array: row k at `(first +
/// k * step) * width`.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Rows {
    pub first: usize,
    pub step: usize,
    pub len: usize,
    pub width: usize,
}

impl Rows {
    /// `len` rows one after the other from the start.
    pub(crate) fn contiguous(len: usize, width: usize) -> Rows {
        Rows {
            first: 0,
            step: 1,
            len,
            width,
        }
    }

    fn at(self, k: usize) -> std::ops::Range<usize> {
        let start = (self.first + k * self.step) * self.width;
        start..start + self.width
    }
}

/// The rows `y_k` of `x` in the folded layout of a length-`len` DFT over
/// them (`len` rows of `width` values): the `c` rows `t = 0 .. len - pairs`
/// hold `y_t + y_{len-t}` (`y_t` alone for t = 0 and len/2), the `s` rows
/// after them `y_k - y_{len-k}` for k = 1 ..= pairs, times i if `TIMES_I`.
/// With `w(len - k) = conj(w(k))`, a DFT's outputs are then sums of these
/// rows with real coefficients.
#[inline(always)]
pub(crate) fn fold<const TIMES_I: bool>(
    x: (&[f32], &[f32]),
    rows: Rows,
    out: (&mut [f32], &mut [f32]),
) {
    let (len, width) = (rows.len, rows.width);
    let pairs = (len - 1) / 2;
    let (c_re, s_re) = out.0.split_at_mut((len - pairs) * width);
    let (c_im, s_im) = out.1.split_at_mut((len - pairs) * width);
    let row = |k: usize| (&x.0[rows.at(k)], &x.1[rows.at(k)]);
    for t in unpaired(len) {
        c_re[t * width..][..width].copy_from_slice(row(t).0);
        c_im[t * width..][..width].copy_from_slice(row(t).1);
    }
    for k in 1..=pairs {
        let ((ar, ai), (br, bi)) = (row(k), row(len - k));
        let (cr, ci) = (
            &mut c_re[k * width..][..width],
            &mut c_im[k * width..][..width],
        );
        let s = (k - 1) * width;
        let (sr, si) = (&mut s_re[s..][..width], &mut s_im[s..][..width]);
        if TIMES_I {
            // i (a - b) = (b_im - a_im) + i (a_re - b_re).
            butterfly(ar, br, cr, si);
            butterfly(bi, ai, ci, sr);
        } else {
            butterfly(ar, br, cr, sr);
            butterfly(ai, bi, ci, si);
        }
    }
}

/// The `len` rows (of `width` values) that are `A_k + i B_k` at k and `A_k -
/// i B_k` at `len - k`, from the sums `A` (`c` rows) and `B` (`s` rows) of
/// the folded layout.
#[inline(always)]
pub(crate) fn unfold(
    ab: (&[f32], &[f32]),
    out: (&mut [f32], &mut [f32]),
    len: usize,
    width: usize,
) {
    let pairs = (len - 1) / 2;
    let row = |t: usize| (&ab.0[t * width..][..width], &ab.1[t * width..][..width]);
    for k in unpaired(len) {
        out.0[k * width..][..width].copy_from_slice(row(k).0);
        out.1[k * width..][..width].copy_from_slice(row(k).1);
    }
    for k in 1..=pairs {
        let ((ar, ai), (br, bi)) = (row(k), row(len - pairs + k - 1));
        let (lo_re, hi_re) = out.0.split_at_mut((len - k) * width);
        let (lo_im, hi_im) = out.1.split_at_mut((len - k) * width);
        let (kr, ki) = (
            &mut lo_re[k * width..][..width],
            &mut lo_im[k * width..][..width],
        );
        let (mr, mi) = (&mut hi_re[..width], &mut hi_im[..width]);
        // A + iB = (A_re - B_im) + i (A_im + B_re); A - iB the other way.
        butterfly(ar, bi, mr, kr);
        butterfly(ai, br, ki, mi);
    }
}

/// The rows k that are their own partner `len - k` (mod len): 0, and
/// len/2 for an even len.
fn unpaired(len: usize) -> impl Iterator<Item = usize> {
    [0].into_iter()
        .chain(len.is_multiple_of(2).then_some(len / 2))
}

/// `plus = a + b` and `minus = a - b`, lane by lane, in blocks of 8 (an
/// element-wise tail cost as much as the rest).
#[inline(always)]
pub(crate) fn butterfly(a: &[f32], b: &[f32], plus: &mut [f32], minus: &mut [f32]) {
    if a.len() >= 8 {
        butterfly_blocks::<8>(a, b, plus, minus);
    } else {
        butterfly_blocks::<1>(a, b, plus, minus);
    }
}

/// [`butterfly`] in blocks of `W <= a.len()` lanes, the last one
/// overlapping the one before when W does not divide the length (the
/// outputs are separate from the inputs, so recomputing some is harmless).
#[inline(always)]
fn butterfly_blocks<const W: usize>(a: &[f32], b: &[f32], plus: &mut [f32], minus: &mut [f32]) {
    let len = a.len();
    for k0 in (0..len - W).step_by(W).chain([len - W]) {
        let (a, b) = (&a[k0..][..W], &b[k0..][..W]);
        let (p, m) = (&mut plus[k0..][..W], &mut minus[k0..][..W]);
        for l in 0..W {
            (p[l], m[l]) = (a[l] + b[l], a[l] - b[l]);
        }
    }
}

/// The coefficient matrix of a [`combine`], row-major: complex (as real
/// and imaginary planes) or real.
pub(crate) trait Coefficients: Copy {
    /// Values in the whole matrix.
    fn len(self) -> usize;
    /// Row q of a matrix with `terms` columns.
    fn row(self, q: usize, terms: usize) -> Self;
    /// `sums += a_j x` for the coefficient `a_j` of a row.
    fn add_term<M: MulAdd, const W: usize>(
        self,
        j: usize,
        x: (&[f32], &[f32]),
        sums: (&mut [f32; W], &mut [f32; W]),
    );
}

impl Coefficients for (&[f32], &[f32]) {
    fn len(self) -> usize {
        self.0.len().min(self.1.len())
    }

    fn row(self, q: usize, terms: usize) -> Self {
        (&self.0[q * terms..][..terms], &self.1[q * terms..][..terms])
    }

    /// The complex product in `Complex32`'s order of operations.
    #[inline(always)]
    fn add_term<M: MulAdd, const W: usize>(
        self,
        j: usize,
        (xr, xi): (&[f32], &[f32]),
        (sr, si): (&mut [f32; W], &mut [f32; W]),
    ) {
        let (ar, ai) = (self.0[j], self.1[j]);
        for l in 0..W {
            sr[l] = M::mul_add(ar, xr[l], M::mul_add(-ai, xi[l], sr[l]));
            si[l] = M::mul_add(ar, xi[l], M::mul_add(ai, xr[l], si[l]));
        }
    }
}

impl Coefficients for &[f32] {
    fn len(self) -> usize {
        <[f32]>::len(self)
    }

    fn row(self, q: usize, terms: usize) -> Self {
        &self[q * terms..][..terms]
    }

    #[inline(always)]
    fn add_term<M: MulAdd, const W: usize>(
        self,
        j: usize,
        (xr, xi): (&[f32], &[f32]),
        (sr, si): (&mut [f32; W], &mut [f32; W]),
    ) {
        let a = self[j];
        for l in 0..W {
            sr[l] = M::mul_add(a, xr[l], sr[l]);
            si[l] = M::mul_add(a, xi[l], si[l]);
        }
    }
}

/// For each row q of `out` (rows of `stride` values, as many as `a` has
/// rows): `out_q = sum_j a_qj x_j`, `x_j` being the row at `j * stride` of
/// `x`, summed in order of j. `R` output rows are computed together,
/// sharing the loads of x and multiplying the independent sums.
#[inline(always)]
pub(crate) fn combine<const R: usize, M: MulAdd, A: Coefficients>(
    out: (&mut [f32], &mut [f32]),
    a: A,
    x: (&[f32], &[f32]),
    stride: usize,
) {
    // The last group's rows have an arm below for any R up to 4.
    const { assert!(R >= 1 && R <= 4) };
    let rows = out.0.len() / stride;
    let terms = a.len() / rows;
    let groups = out
        .0
        .chunks_mut(R * stride)
        .zip(out.1.chunks_mut(R * stride));
    for (g, o) in groups.enumerate() {
        // The last group has fewer rows when R does not divide them.
        let q0 = g * R;
        match o.0.len() / stride {
            r if r == R => combine_width::<R, M, A>(o, a, q0, x, stride, terms),
            3 => combine_width::<3, M, A>(o, a, q0, x, stride, terms),
            2 => combine_width::<2, M, A>(o, a, q0, x, stride, terms),
            _ => combine_width::<1, M, A>(o, a, q0, x, stride, terms),
        }
    }
}

/// [`combine`] for the `R` output rows from row `q0` of `a`: in blocks of
/// columns summed in registers, so that each term costs loads only (and
/// the sums of a block are independent chains); a row that is not a whole
/// number of blocks ends with a block overlapping the one before (its
/// outputs are computed twice, the same way).
#[inline(always)]
fn combine_width<const R: usize, M: MulAdd, A: Coefficients>(
    out: (&mut [f32], &mut [f32]),
    a: A,
    q0: usize,
    x: (&[f32], &[f32]),
    stride: usize,
    terms: usize,
) {
    let a: [A; R] = std::array::from_fn(|q| a.row(q0 + q, terms));
    if stride >= 8 {
        combine_blocks::<8, R, M, A>(out, a, x, stride, terms);
    } else if stride >= 4 {
        combine_blocks::<4, R, M, A>(out, a, x, stride, terms);
    } else if stride > 0 {
        combine_blocks::<1, R, M, A>(out, a, x, stride, terms);
    }
}

/// [`combine_width`] in blocks of `W <= stride` columns.
#[inline(always)]
fn combine_blocks<const W: usize, const R: usize, M: MulAdd, A: Coefficients>(
    out: (&mut [f32], &mut [f32]),
    a: [A; R],
    x: (&[f32], &[f32]),
    stride: usize,
    terms: usize,
) {
    let (out_re, out_im) = out;
    debug_assert!(out_re.len() == R * stride && x.0.len() >= terms * stride);
    // Lets the compiler drop the coefficients' bounds checks in the loop.
    assert!(a.iter().all(|a| a.len() == terms));
    for k0 in (0..stride - W).step_by(W).chain([stride - W]) {
        let (mut sr, mut si) = ([[0.0f32; W]; R], [[0.0f32; W]; R]);
        // Walking x by rows lets the compiler hoist the bounds checks out
        // of the loop over the terms (indexing at j * stride did not).
        for (j, (xr, xi)) in
            x.0.chunks_exact(stride)
                .zip(x.1.chunks_exact(stride))
                .take(terms)
                .enumerate()
        {
            let x = (&xr[k0..k0 + W], &xi[k0..k0 + W]);
            for q in 0..R {
                a[q].add_term::<M, W>(j, x, (&mut sr[q], &mut si[q]));
            }
        }
        for q in 0..R {
            out_re[q * stride + k0..][..W].copy_from_slice(&sr[q]);
            out_im[q * stride + k0..][..W].copy_from_slice(&si[q]);
        }
    }
}
