//! Transposes of row-major f32 matrices, optionally times a window
//! element-wise: the layouts of the matrix DFTs' two axes and the ADMM's
//! layout for a support taller than wide. With AVX they move 8 x 8 tiles
//! transposed in registers; element by element, the moves took a quarter
//! of the feature transforms' time.

/// Column c of `x * window` (rows of `cols` values, the product
/// element-wise; no `window` is ones) into row c of `out` (rows of as many
/// values as `x` has rows).
#[inline(always)]
pub(crate) fn transposed_product(x: &[f32], window: &[f32], cols: usize, out: &mut [f32]) {
    let rows = x.len() / cols;
    assert!(out.len() == x.len() && (window.is_empty() || window.len() == x.len()));
    #[cfg(target_arch = "x86_64")]
    if rows >= 8 && cols >= 8 && crate::simd::has_avx() {
        // SAFETY: the CPU has AVX (checked just above), and the sizes are
        // those `tiles_avx` requires (asserted above).
        return unsafe { tiles_avx(x, window, rows, cols, out) };
    }
    elementwise(x, window, rows, cols, out);
}

/// [`transposed_product`] one element at a time.
#[inline(always)]
fn elementwise(x: &[f32], window: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    for (c, to) in out.chunks_exact_mut(rows).enumerate() {
        for (r, t) in to.iter_mut().enumerate() {
            let w = window.get(r * cols + c).copied().unwrap_or(1.0);
            *t = x[r * cols + c] * w;
        }
    }
}

/// [`transposed_product`] by 8 x 8 tiles, the last of a row or column of
/// tiles overlapping the one before when 8 does not divide its length (it
/// writes the same values again). Requires `rows, cols >= 8`, `x` of `rows
/// x cols` values, `out` as long and `window` empty or as long.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn tiles_avx(x: &[f32], window: &[f32], rows: usize, cols: usize, out: &mut [f32]) {
    use std::arch::x86_64::*;
    let starts = |len: usize| (0..len - 8).step_by(8).chain([len - 8]);
    for r0 in starts(rows) {
        for c0 in starts(cols) {
            // Row i of the tile, its columns from `half` (0 or 4) in the
            // low 128 bits and row i + 4's in the high ones.
            let at = |r: usize, half: usize| (r0 + r) * cols + c0 + half;
            let load = |i: usize, half: usize| {
                let (lo, hi) = (at(i, half), at(i + 4, half));
                // SAFETY: the CPU has AVX (this function requires it), and
                // r0 + 7 < rows, c0 + 7 < cols keep the reads inside `x`
                // (and `window`, as long).
                unsafe {
                    let values = row_halves(x, lo, hi);
                    if window.is_empty() {
                        values
                    } else {
                        _mm256_mul_ps(values, row_halves(window, lo, hi))
                    }
                }
            };
            let r = [load(0, 0), load(1, 0), load(2, 0), load(3, 0)];
            let h = [load(0, 4), load(1, 4), load(2, 4), load(3, 4)];
            for (j0, r) in [(0, r), (4, h)] {
                // Columns j0 .. j0 + 4 of the tile, rows 0-3 low, 4-7 high.
                let (t0, t1) = (
                    _mm256_unpacklo_ps(r[0], r[1]),
                    _mm256_unpackhi_ps(r[0], r[1]),
                );
                let (t2, t3) = (
                    _mm256_unpacklo_ps(r[2], r[3]),
                    _mm256_unpackhi_ps(r[2], r[3]),
                );
                let columns = [
                    _mm256_shuffle_ps::<0x44>(t0, t2),
                    _mm256_shuffle_ps::<0xee>(t0, t2),
                    _mm256_shuffle_ps::<0x44>(t1, t3),
                    _mm256_shuffle_ps::<0xee>(t1, t3),
                ];
                for (j, column) in columns.into_iter().enumerate() {
                    let to = &mut out[(c0 + j0 + j) * rows + r0..][..8];
                    // SAFETY: `to` holds the 8 values written.
                    unsafe { _mm256_storeu_ps(to.as_mut_ptr(), column) };
                }
            }
        }
    }
}

/// `v[lo..lo + 4]` in the low 128 bits and `v[hi..hi + 4]` in the high
/// ones, which must lie inside `v`. A function of its own with the target feature, so that the
/// intrinsics are compiled with AVX whether or not the compiler lets
/// closures inherit it (rustc does from 1.86; the workspace allows 1.85).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
#[inline]
unsafe fn row_halves(v: &[f32], lo: usize, hi: usize) -> std::arch::x86_64::__m256 {
    use std::arch::x86_64::*;
    // Checked by the caller's tile bounds (a check here cost 4 % of the
    // transform).
    debug_assert!(lo.max(hi) + 4 <= v.len());
    // SAFETY: the caller keeps both reads inside `v`.
    unsafe {
        let (lo, hi) = (
            _mm_loadu_ps(v.as_ptr().add(lo)),
            _mm_loadu_ps(v.as_ptr().add(hi)),
        );
        _mm256_insertf128_ps(_mm256_castps128_ps256(lo), hi, 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn noise(len: usize, k: f32) -> Vec<f32> {
        (0..len).map(|i| (i as f32 * k).sin() + 0.25).collect()
    }

    /// The AVX tiles move the same values as the element loop, with and
    /// without a window, on sizes 8 does and does not divide.
    #[cfg(target_arch = "x86_64")]
    #[test]
    #[cfg_attr(not(test_avx), ignore = "needs AVX")]
    fn avx_tiles_transpose_like_the_element_loop() {
        for (rows, cols) in [(38, 38), (40, 38), (8, 8), (9, 8), (8, 13), (52, 50)] {
            let x = noise(rows * cols, 0.37);
            for window in [noise(rows * cols, 0.11), Vec::new()] {
                let (mut want, mut got) = (vec![0.0; rows * cols], vec![1.0; rows * cols]);
                elementwise(&x, &window, rows, cols, &mut want);
                // SAFETY: the CPU has AVX (checked above); the sizes fit.
                unsafe { tiles_avx(&x, &window, rows, cols, &mut got) };
                assert_eq!(want, got, "{rows} x {cols}");
            }
        }
    }
}
