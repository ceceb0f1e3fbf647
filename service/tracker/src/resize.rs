//! `resize_auto`: the authors' `mexResize(..., 'auto')`, i.e. OpenCV 2.4's
//! `cv::resize` for 8-bit images, reproduced to the bit (spec 5.3).
//!
//! The source is any [`RowSource`], so a patch can be resized straight out of
//! a borrowed frame (through its replicate-padded index tables) without first
//! being copied. All buffers live in the [`Resizer`] and only grow.

/// A `rows x cols x channels` 8-bit image read one row at a time.
pub(crate) trait RowSource {
    fn rows(&self) -> usize;
    fn cols(&self) -> usize;
    fn channels(&self) -> usize;
    /// Writes row `r` (interleaved channels) into `out` (`cols * channels`).
    fn read_row(&self, r: usize, out: &mut [u8]);
}

/// Fixed-point precision of the bilinear weights (OpenCV's
/// `INTER_RESIZE_COEF_BITS`).
const COEF_ONE: f32 = 2048.0;

/// One destination index of a bilinear pass: source indices and weights.
#[derive(Debug, Clone, Copy, Default)]
struct Tap {
    s0: usize,
    s1: usize,
    w0: i32,
    w1: i32,
}

/// Evaluates `$body` with the channel count `$ch` rebound to a literal for
/// the usual counts (3 and 1), so that the inlined per-pixel loops unroll.
/// A macro, not a function taking a closure: the closure, called from three
/// arms, was not inlined (sampling took 1.44 times the instructions).
macro_rules! with_literal_channels {
    ($ch:ident, $body:expr) => {
        match $ch {
            1 => {
                let $ch = 1;
                $body
            }
            3 => {
                let $ch = 3;
                $body
            }
            _ => $body,
        }
    };
}

/// Scratch space and tables for [`Resizer::resize`].
#[derive(Debug, Default)]
pub(crate) struct Resizer {
    taps_x: Vec<Tap>,
    taps_y: Vec<Tap>,
    src_row: Vec<u8>,
    /// Two horizontally resized source rows, with the source row each holds.
    hrows: [Vec<i32>; 2],
    hrow_of: [Option<usize>; 2],
    /// Area shrink: the column terms (source column, overlap) in
    /// destination order, where each destination column's terms end, and
    /// one destination row's row terms.
    area_x: Vec<(usize, u32)>,
    area_x_ends: Vec<usize>,
    area_y: Vec<(usize, u32)>,
    /// Area shrink's sums (a destination row's vertical sums over the
    /// source columns, and its totals) in the narrowest type they fit;
    /// integer ratios use the u64 totals.
    sums32: [Vec<u32>; 2],
    sums64: [Vec<u64>; 2],
}

/// Round half to even, OpenCV's `cvRound`.
fn rne(v: f32) -> i32 {
    v.round_ties_even() as i32
}

/// Makes room in `v` for `n` elements in all.
pub(crate) fn reserve_len<T>(v: &mut Vec<T>, n: usize) {
    v.reserve(n.saturating_sub(v.len()));
}

// The methods a resize runs are `#[inline(always)]` so that the
// sampler's vector copies (tracker/simd.rs) include them.
impl Resizer {
    /// Reserves every buffer for sources up to `rows x cols` resized to
    /// `out_rows x out_cols` with `ch` channels, so that such resizes do
    /// not allocate.
    pub(crate) fn reserve(
        &mut self,
        [rows, cols]: [usize; 2],
        [out_rows, out_cols]: [usize; 2],
        ch: usize,
    ) {
        reserve_len(&mut self.taps_x, out_cols);
        reserve_len(&mut self.taps_y, out_rows);
        reserve_len(&mut self.src_row, cols * ch);
        for h in &mut self.hrows {
            reserve_len(h, out_cols * ch);
        }
        // Each destination column (row) overlaps at most 1 + its share.
        reserve_len(&mut self.area_x, cols + out_cols);
        reserve_len(&mut self.area_x_ends, out_cols);
        reserve_len(&mut self.area_y, rows + out_rows);
        for v in self.sums32.iter_mut() {
            reserve_len(v, (cols.max(out_cols)) * ch);
        }
        for v in self.sums64.iter_mut() {
            reserve_len(v, (cols.max(out_cols)) * ch);
        }
    }

    /// Resizes `src` to `out_rows x out_cols` into `out` (interleaved,
    /// resized to fit). The method choice reproduces the upstream quirk:
    /// LINEAR when the new column count exceeds the old row count, else AREA.
    #[inline(always)]
    pub(crate) fn resize(
        &mut self,
        src: &impl RowSource,
        out_rows: usize,
        out_cols: usize,
        out: &mut Vec<u8>,
    ) {
        let (h, w, ch) = (src.rows(), src.cols(), src.channels());
        out.resize(out_rows * out_cols * ch, 0);
        self.src_row.resize(w * ch, 0);
        if out_cols > h {
            self.bilinear(src, out_rows, out_cols, false, out);
        } else if out_rows <= h && out_cols <= w {
            let scale_y = 1.0 / (out_rows as f64 / h as f64);
            let scale_x = 1.0 / (out_cols as f64 / w as f64);
            let integer = |s: f64| (s - s.round_ties_even()).abs() < f64::EPSILON;
            if integer(scale_y) && integer(scale_x) {
                self.area_blocks(src, h / out_rows, w / out_cols, out_rows, out_cols, out);
            } else if <u32 as AreaSum>::fits(h * w) {
                self.area_exact::<u32>(src, out_rows, out_cols, out);
            } else {
                self.area_exact::<u64>(src, out_rows, out_cols, out);
            }
        } else {
            self.bilinear(src, out_rows, out_cols, true, out);
        }
    }

    /// Bilinear taps for one axis; `area_mode` selects the coordinate rule of
    /// AREA with enlargement, `clamp_weights` the column-axis clamping.
    fn taps(taps: &mut Vec<Tap>, l: usize, l_out: usize, area_mode: bool, clamp_weights: bool) {
        let inv_scale = l_out as f64 / l as f64;
        let scale = 1.0 / inv_scale;
        taps.clear();
        for d in 0..l_out {
            let (mut s, mut a) = if area_mode {
                let s = (d as f64 * scale).floor() as i64;
                let a = ((d + 1) as f64 - (s + 1) as f64 * inv_scale) as f32;
                (s, if a <= 0.0 { 0.0 } else { a - a.floor() })
            } else {
                let f = ((d as f64 + 0.5) * scale - 0.5) as f32;
                let s = f.floor();
                (s as i64, f - s)
            };
            if clamp_weights {
                if s < 0 {
                    s = 0;
                    a = 0.0;
                }
                if s >= l as i64 - 1 {
                    s = l as i64 - 1;
                    a = 0.0;
                }
            }
            let clamp = |i: i64| i.clamp(0, l as i64 - 1) as usize;
            taps.push(Tap {
                s0: clamp(s),
                s1: clamp(s + 1),
                w0: rne((1.0 - a) * COEF_ONE),
                w1: rne(a * COEF_ONE),
            });
        }
    }

    #[inline(always)]
    fn bilinear(
        &mut self,
        src: &impl RowSource,
        out_rows: usize,
        out_cols: usize,
        area_mode: bool,
        out: &mut [u8],
    ) {
        let (h, w, ch) = (src.rows(), src.cols(), src.channels());
        Self::taps(&mut self.taps_x, w, out_cols, area_mode, true);
        Self::taps(&mut self.taps_y, h, out_rows, area_mode, false);
        let width = out_cols * ch;
        for buf in &mut self.hrows {
            buf.resize(width, 0);
        }
        self.hrow_of = [None, None];
        for dy in 0..out_rows {
            let ty = self.taps_y[dy];
            let i0 = self.horizontal(src, ty.s0);
            let i1 = self.horizontal_keeping(src, ty.s1, i0);
            let (t0, t1) = (&self.hrows[i0], &self.hrows[i1]);
            let dst = &mut out[dy * width..][..width];
            // OpenCV 2.4.2's SSE2 vertical pass (VResizeLinearVec_32s8u).
            for ((o, &a), &b) in dst.iter_mut().zip(t0.iter()).zip(t1.iter()) {
                let v = (((a >> 4) * ty.w0) >> 16) + (((b >> 4) * ty.w1) >> 16) + 2;
                *o = (v >> 2).clamp(0, 255) as u8;
            }
        }
    }

    /// Index of the buffer holding the horizontal pass of source row `r`.
    #[inline(always)]
    fn horizontal(&mut self, src: &impl RowSource, r: usize) -> usize {
        self.horizontal_keeping(src, r, usize::MAX)
    }

    /// Like [`Self::horizontal`], never overwriting buffer `keep`.
    #[inline(always)]
    fn horizontal_keeping(&mut self, src: &impl RowSource, r: usize, keep: usize) -> usize {
        if let Some(i) = self.hrow_of.iter().position(|&x| x == Some(r)) {
            return i;
        }
        let slot = if keep == 0 {
            1
        } else if keep == 1 {
            0
        } else {
            // Rows come in increasing order: replace the older one.
            match self.hrow_of {
                [Some(a), Some(b)] if a > b => 1,
                [None, _] => 0,
                [_, None] => 1,
                _ => 0,
            }
        };
        src.read_row(r, &mut self.src_row);
        let (taps, row, buf) = (&self.taps_x, &self.src_row, &mut self.hrows[slot]);
        let ch = src.channels();
        with_literal_channels!(ch, interpolate_row(taps, row, buf, ch));
        self.hrow_of[slot] = Some(r);
        slot
    }

    /// AREA with integer ratios: block sums scaled by an f32 reciprocal, as
    /// OpenCV's `resizeAreaFast`.
    #[inline(always)]
    fn area_blocks(
        &mut self,
        src: &impl RowSource,
        ky: usize,
        kx: usize,
        out_rows: usize,
        out_cols: usize,
        out: &mut [u8],
    ) {
        let ch = src.channels();
        let width = out_cols * ch;
        let scale = 1.0f32 / (ky * kx) as f32;
        let acc = &mut self.sums64[1];
        acc.resize(width, 0);
        for dy in 0..out_rows {
            acc.fill(0);
            for r in dy * ky..(dy + 1) * ky {
                src.read_row(r, &mut self.src_row);
                for dx in 0..out_cols {
                    for c in 0..ch {
                        let mut s = 0u64;
                        for x in dx * kx..(dx + 1) * kx {
                            s += self.src_row[x * ch + c] as u64;
                        }
                        acc[dx * ch + c] += s;
                    }
                }
            }
            for (o, &b) in out[dy * width..][..width].iter_mut().zip(acc.iter()) {
                *o = rne(b as f32 * scale).clamp(0, 255) as u8;
            }
        }
    }

    /// AREA shrink with non-integer ratios: exact area averaging, rounded
    /// half to even (the specified rule; spec 5.3). Separable, and exact in
    /// integers so the order is free: for each destination row, the source
    /// rows it overlaps are weighted and summed (whole rows, which
    /// vectorise), then the columns (per destination row, not per source
    /// row, so the scalar pass runs fewer times on a shrink).
    #[inline(always)]
    fn area_exact<S: AreaSum>(
        &mut self,
        src: &impl RowSource,
        out_rows: usize,
        out_cols: usize,
        out: &mut [u8],
    ) {
        let (h, w, ch) = (src.rows(), src.cols(), src.channels());
        // In units where a source pixel is `l_out` long and a destination
        // pixel `l` long, overlaps are integers (at most `l`, which is at
        // most the source's side, so a u32).
        fn overlaps(l: usize, l_out: usize, d: usize, mut f: impl FnMut(usize, u32)) {
            let (lo, hi) = (d * l, (d + 1) * l);
            for s in lo / l_out..hi.div_ceil(l_out) {
                let o = hi.min((s + 1) * l_out) - lo.max(s * l_out);
                if o > 0 {
                    f(s, o as u32);
                }
            }
        }
        self.area_x.clear();
        self.area_x_ends.clear();
        for dx in 0..out_cols {
            let taps = &mut self.area_x;
            overlaps(w, out_cols, dx, |s, o| taps.push((s, o)));
            self.area_x_ends.push(taps.len());
        }
        let width = out_cols * ch;
        let denom = (h * w) as u64;
        let [mut vsum, mut acc] = std::mem::take(S::buffers(self));
        vsum.resize(w * ch, S::default());
        acc.resize(width, S::default());
        // A source row shared by two destination rows is read once.
        let mut row_of = None;
        for dy in 0..out_rows {
            let mut rows = std::mem::take(&mut self.area_y);
            rows.clear();
            overlaps(h, out_rows, dy, |s, o| rows.push((s, o)));
            for (k, &(r, oy)) in rows.iter().enumerate() {
                if row_of != Some(r) {
                    src.read_row(r, &mut self.src_row);
                    row_of = Some(r);
                }
                let oy = S::weight(oy);
                // The first row (every destination row overlaps one) starts
                // the sums, so they need no clearing pass.
                let terms = vsum.iter_mut().zip(&self.src_row);
                if k == 0 {
                    terms.for_each(|(v, &p)| *v = oy * S::from(p));
                } else {
                    terms.for_each(|(v, &p)| *v += oy * S::from(p));
                }
            }
            let (taps, ends) = (&self.area_x, &self.area_x_ends);
            if ch == 3 {
                sum_row::<S, 3>(taps, ends, &vsum, &mut acc, ch, 0);
            } else {
                for c in 0..ch {
                    sum_row::<S, 1>(taps, ends, &vsum, &mut acc, ch, c);
                }
            }
            S::average(&acc, denom, &mut out[dy * width..][..width]);
            self.area_y = rows;
        }
        *S::buffers(self) = [vsum, acc];
    }
}

/// The bilinear horizontal pass of one source row `row` into `out`.
#[inline(always)]
fn interpolate_row(taps: &[Tap], row: &[u8], out: &mut [i32], ch: usize) {
    for (tap, out) in taps.iter().zip(out.chunks_exact_mut(ch)) {
        let p0 = &row[tap.s0 * ch..][..ch];
        let p1 = &row[tap.s1 * ch..][..ch];
        for ((o, &a), &b) in out.iter_mut().zip(p0).zip(p1) {
            *o = a as i32 * tap.w0 + b as i32 * tap.w1;
        }
    }
}

/// The integer type of an area shrink's sums (at most 255 times the
/// source area): `u32` whenever they fit in 31 bits, since 32-bit integer
/// multiplies and conversions vectorise and 64-bit ones do not before
/// AVX-512; `u64` otherwise. Both give the same, exact, results.
trait AreaSum: Copy + Default + From<u8> + std::ops::Mul<Output = Self> + std::ops::AddAssign {
    /// Whether the sums over a source of `area` pixels fit.
    fn fits(area: usize) -> bool;
    fn weight(w: u32) -> Self;
    fn buffers(r: &mut Resizer) -> &mut [Vec<Self>; 2];
    /// `(s / d, s % d)` from a float estimate of the quotient made exact
    /// with the remainder: a hardware division per output pixel costs more
    /// than the rest of the resize.
    ///
    /// # Safety
    /// `d >= 1`, `inv_d = 1 / d` and `s < 2^52` in the signed range, so
    /// that the estimate converts to an integer without saturating.
    unsafe fn divide(s: Self, d: Self, inv_d: f64) -> (Self, Self);
    /// `out = round_half_even(sums / denom)`, saturated to 255.
    fn average(sums: &[Self], denom: u64, out: &mut [u8]);
}

/// [`AreaSum`] for an unsigned type, its signed twin (whose conversions to
/// and from f64 are single instructions, unlike the unsigned ones before
/// AVX-512) and its buffers.
macro_rules! area_sum {
    ($t:ty, $signed:ty, $buffers:ident) => {
        impl AreaSum for $t {
            fn fits(area: usize) -> bool {
                (area as u64).saturating_mul(255) <= <$signed>::MAX as u64
            }
            fn weight(w: u32) -> $t {
                w.into()
            }
            fn buffers(r: &mut Resizer) -> &mut [Vec<$t>; 2] {
                &mut r.$buffers
            }
            #[inline(always)]
            unsafe fn divide(s: $t, d: $t, inv_d: f64) -> ($t, $t) {
                // The estimate is off by at most one either way.
                let (s, d) = (s as $signed, d as $signed);
                // SAFETY: by the caller's contract `0 <= s * inv_d <= s` (to
                // rounding, below the next integer) is finite and inside the
                // signed range, so this is exactly `as $signed`, whose
                // per-lane saturation code would keep the caller's loop
                // from vectorising.
                let q = unsafe { (s as f64 * inv_d).to_int_unchecked::<$signed>() };
                let r = s - q * d;
                let (q, r) = if r < 0 {
                    (q - 1, r + d)
                } else if r >= d {
                    (q + 1, r - d)
                } else {
                    (q, r)
                };
                (q as $t, r as $t)
            }
            #[inline(always)]
            fn average(sums: &[$t], denom: u64, out: &mut [u8]) {
                // 255 * 2^44 < 2^52: divide's range.
                assert!(
                    (1..1 << 44).contains(&denom),
                    "area shrink of {denom} pixels"
                );
                let d = denom as $t;
                let inv_d = 1.0 / denom as f64;
                for (o, &s) in out.iter_mut().zip(sums) {
                    // SAFETY: `d >= 1`, and the sums are at most 255 * denom,
                    // below 2^52 and, by `fits`, in the signed range.
                    let (q, r) = unsafe { Self::divide(s, d, inv_d) };
                    let up = 2 * r > d || (2 * r == d && q % 2 == 1);
                    *o = (q + up as $t).min(255) as u8;
                }
            }
        }
    };
}

area_sum!(u32, i32, sums32);
area_sum!(u64, i64, sums64);

/// `sums[dst] = sum of weight * row[src]` over destination `dst`'s
/// `(src, weight)` taps (those before `ends[dst]`), for channels
/// `c0..c0 + C` of `ch`. Each destination is summed in registers and
/// stored once: adding every term into memory chained each store to the
/// next term's load (half the sampler's time on large targets).
#[inline(always)]
fn sum_row<S: AreaSum, const C: usize>(
    taps: &[(usize, u32)],
    ends: &[usize],
    row: &[S],
    sums: &mut [S],
    ch: usize,
    c0: usize,
) {
    let mut start = 0;
    for (dst, &end) in ends.iter().enumerate() {
        let mut v = [S::default(); C];
        for &(src, weight) in &taps[start..end] {
            let p = &row[src * ch + c0..][..C];
            let weight = S::weight(weight);
            for (v, &p) in v.iter_mut().zip(p) {
                *v += weight * p;
            }
        }
        sums[dst * ch + c0..][..C].copy_from_slice(&v);
        start = end;
    }
}

/// A plain in-memory image.
#[cfg(test)]
#[derive(Debug)]
pub(crate) struct Image<'a> {
    pub data: &'a [u8],
    pub rows: usize,
    pub cols: usize,
    pub channels: usize,
}

#[cfg(test)]
impl RowSource for Image<'_> {
    fn rows(&self) -> usize {
        self.rows
    }
    fn cols(&self) -> usize {
        self.cols
    }
    fn channels(&self) -> usize {
        self.channels
    }
    fn read_row(&self, r: usize, out: &mut [u8]) {
        let n = self.cols * self.channels;
        out.copy_from_slice(&self.data[r * n..][..n]);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn resize(data: &[u8], rows: usize, cols: usize, out_rows: usize, out_cols: usize) -> Vec<u8> {
        let mut out = Vec::new();
        let img = Image {
            data,
            rows,
            cols,
            channels: 1,
        };
        Resizer::default().resize(&img, out_rows, out_cols, &mut out);
        out
    }

    #[test]
    fn division_from_the_float_estimate_is_exact() {
        for d in [1u64, 2, 3, 7, 49, 1000, 59049, 65535 * 65535] {
            let inv = 1.0 / d as f64;
            for s in (0..2000u64).chain((1..300).flat_map(|k| [k * d - 1, k * d, k * d + 1])) {
                // SAFETY: d >= 1 and s < 2^41.
                assert_eq!(
                    unsafe { u64::divide(s, d, inv) },
                    (s / d, s % d),
                    "{s} / {d}"
                );
                // The u32 path holds sums up to 255 times an area below 2^31 / 255.
                if let (Ok(s), Ok(d)) = (u32::try_from(s), u32::try_from(d)) {
                    if <u32 as AreaSum>::fits(d as usize) && s <= 255 * d {
                        // SAFETY: d >= 1 and s <= 255 * d, which fits.
                        let got = unsafe { u32::divide(s, d, inv) };
                        assert_eq!(got, (s / d, s % d), "{s} / {d}");
                    }
                }
            }
        }
    }

    #[test]
    fn area_shrink_sums_in_u32_and_u64_agree() {
        let (rows, cols) = (97, 131);
        let data: Vec<u8> = crate::simd::noise_bytes(rows * cols * 3, 5);
        let img = Image {
            data: &data,
            rows,
            cols,
            channels: 3,
        };
        let (mut narrow, mut wide) = (vec![0; 61 * 83 * 3], vec![0; 61 * 83 * 3]);
        let mut r = Resizer::default();
        r.src_row.resize(cols * 3, 0);
        r.area_exact::<u32>(&img, 61, 83, &mut narrow);
        r.area_exact::<u64>(&img, 61, 83, &mut wide);
        assert_eq!(narrow, wide);
        assert!(narrow.iter().any(|&v| v != narrow[0]));
    }

    // The four cases of spec 17.3, outputs of the shipped mexResize binary.

    #[test]
    fn linear_enlarge_matches_opencv_2_4_2() {
        let src = [0, 100, 200, 50, 150, 250, 0, 0, 0];
        let want = [
            0, 40, 100, 160, 200, 20, 60, 120, 180, 220, 50, 90, 150, 210, 250, 20, 36, 60, 84,
            100, 0, 0, 0, 0, 0,
        ];
        assert_eq!(resize(&src, 3, 3, 5, 5), want);
    }

    #[test]
    fn area_shrink_is_the_exact_overlap_mean_for_any_channel_count() {
        let (rows, cols, out_rows, out_cols) = (23, 29, 10, 13);
        // Overlap of destination pixel `d` and source pixel `s` in units
        // where a source pixel is `l_out` long and a destination one `l`.
        let overlap = |d: usize, s: usize, l: usize, l_out: usize| {
            let lo = (d * l).max(s * l_out);
            let hi = ((d + 1) * l).min((s + 1) * l_out);
            hi.saturating_sub(lo) as u64
        };
        for ch in 1..=4 {
            let data = crate::simd::noise_bytes(rows * cols * ch, ch as u32);
            let img = Image {
                data: &data,
                rows,
                cols,
                channels: ch,
            };
            let mut got = vec![0; out_rows * out_cols * ch];
            let mut r = Resizer::default();
            r.src_row.resize(cols * ch, 0);
            r.area_exact::<u32>(&img, out_rows, out_cols, &mut got);
            let denom = (rows * cols) as u64;
            for (i, &g) in got.iter().enumerate() {
                let (dy, dx, c) = (i / ch / out_cols, i / ch % out_cols, i % ch);
                let mut sum = 0u64;
                for y in 0..rows {
                    for x in 0..cols {
                        let weight =
                            overlap(dy, y, rows, out_rows) * overlap(dx, x, cols, out_cols);
                        sum += weight * data[(y * cols + x) * ch + c] as u64;
                    }
                }
                let (q, r) = (sum / denom, sum % denom);
                let want = q + (2 * r > denom || (2 * r == denom && q % 2 == 1)) as u64;
                assert_eq!(g as u64, want, "{ch} channels, pixel {i}");
            }
        }
    }

    #[test]
    fn area_shrink_matches_opencv_2_4_2() {
        let src: Vec<u8> = (0..36).map(|i| (7 * i) as u8).collect();
        let want = [
            16, 26, 37, 47, 72, 82, 93, 103, 142, 152, 163, 173, 198, 208, 219, 229,
        ];
        assert_eq!(resize(&src, 6, 6, 4, 4), want);
    }

    #[test]
    fn method_choice_compares_new_columns_with_old_rows() {
        let src: Vec<u8> = (0..24).map(|i| (7 * i) as u8).collect();
        let want = [
            1, 9, 17, 26, 34, 30, 38, 47, 55, 64, 64, 72, 81, 89, 97, 97, 106, 114, 122, 131, 127,
            135, 143, 152, 160,
        ];
        assert_eq!(resize(&src, 4, 6, 5, 5), want);
    }

    #[test]
    fn area_with_enlarging_rows_uses_the_area_bilinear_variant() {
        let src: Vec<u8> = (0..30).map(|i| (8 * i) as u8).collect();
        let want = [
            2, 11, 21, 30, 35, 44, 54, 64, 68, 78, 87, 97, 102, 111, 121, 130, 135, 144, 154, 163,
            168, 178, 187, 197, 202, 211, 221, 230,
        ];
        assert_eq!(resize(&src, 6, 5, 7, 4), want);
    }

    #[test]
    fn integer_area_shrink_is_a_block_mean_and_same_size_a_copy() {
        let src: Vec<u8> = (0..16).map(|i| (i * 13) as u8).collect();
        assert_eq!(resize(&src, 4, 4, 4, 4), src);
        let half = resize(&src, 4, 4, 2, 2);
        let mean =
            |a: u32, b: u32, c: u32, d: u32| ((a + b + c + d) as f32 / 4.0).round_ties_even() as u8;
        assert_eq!(half[0], mean(0, 13, 52, 65));
    }
}
