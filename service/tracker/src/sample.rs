//! Image samples: replicate-padded patches read from a borrowed frame and
//! resized with `resize_auto` (spec 5), or resampled at an exact continuous
//! centre and size, without copying the frame.

use super::frame::Frame;
use super::resize::{reserve_len, Resizer, RowSource};

/// A patch of a frame given by its (clamped, 0-based) row and column tables.
struct Patch<'a, 'f> {
    frame: &'a Frame<'f>,
    rows: &'a [usize],
    cols: &'a [usize],
    channels: usize,
    /// The first column when the columns are one run (the patch lies
    /// inside the image) and the frame's pixels can be copied as they are.
    run: Option<usize>,
}

impl RowSource for Patch<'_, '_> {
    fn rows(&self) -> usize {
        self.rows.len()
    }
    fn cols(&self) -> usize {
        self.cols.len()
    }
    fn channels(&self) -> usize {
        self.channels
    }
    fn read_row(&self, r: usize, out: &mut [u8]) {
        match self.run {
            Some(first) => self.frame.copy_run(self.rows[r], first, out),
            None => self
                .frame
                .gather_row(self.rows[r], self.cols, self.channels, out),
        }
    }
}

/// Extracts and resizes patches; owns its tables and resize buffers.
#[derive(Debug, Default)]
pub struct Sampler {
    rows: Vec<usize>,
    cols: Vec<usize>,
    resizer: Resizer,
    exact: Exact,
}

/// Buffers of [`Sampler::sample_exact`].
#[derive(Debug, Default)]
struct Exact {
    rows: Taps,
    cols: Taps,
    /// Source columns of the patch, clamped into the image.
    source_cols: Vec<usize>,
    /// One source row over those columns.
    line: Vec<u8>,
    /// One output row summed vertically, at every source column.
    acc: Vec<f32>,
}

/// Resampling weights along one axis: output `k` is the sum of
/// `weights[i] * source[index[i]]` over `i` in `spans[k]`.
#[derive(Debug, Default)]
struct Taps {
    spans: Vec<std::ops::Range<usize>>,
    index: Vec<usize>,
    weights: Vec<f32>,
}

impl Taps {
    /// Output pixels `0..out` covering source pixels `[start, start + len)`
    /// (0-based edge coordinates: pixel `i` covers `[i, i + 1)`), clamped
    /// into `0..size`. Shrinking averages the covered area (fractional at
    /// the ends), enlarging interpolates linearly between pixel centres.
    fn build(&mut self, start: f64, len: f64, out: usize, size: usize) {
        self.spans.clear();
        self.index.clear();
        self.weights.clear();
        let step = len / out as f64;
        let last = size as i64 - 1;
        for k in 0..out {
            let first = self.index.len();
            let lo = start + k as f64 * step;
            let hi = lo + step;
            if step >= 1.0 {
                for i in lo.floor() as i64..hi.ceil() as i64 {
                    let w = (hi.min(i as f64 + 1.0) - lo.max(i as f64)) / step;
                    if w > 0.0 {
                        self.push(i.clamp(0, last), w);
                    }
                }
            } else {
                let x = (lo + hi) / 2.0 - 0.5;
                let i = x.floor();
                let f = x - i;
                self.push((i as i64).clamp(0, last), 1.0 - f);
                self.push((i as i64 + 1).clamp(0, last), f);
            }
            self.spans.push(first..self.index.len());
        }
    }

    /// Room for `taps` taps over `out` outputs.
    fn reserve(&mut self, taps: usize, out: usize) {
        self.spans.reserve(out);
        self.index.reserve(taps);
        self.weights.reserve(taps);
    }

    fn push(&mut self, index: i64, weight: f64) {
        self.index.push(index as usize);
        self.weights.push(weight as f32);
    }

    /// Output pixels of `C` channels from `source`, a row of pixels whose
    /// first is index `first`, rounded into `out`. The channel count is a
    /// constant so the sums stay in registers.
    #[inline(always)]
    fn apply<const C: usize>(&self, source: &[f32], first: usize, out: &mut [u8]) {
        for (span, o) in self.spans.iter().zip(out.chunks_exact_mut(C)) {
            let mut sum = [0.0f32; C];
            for t in span.clone() {
                let px = &source[(self.index[t] - first) * C..][..C];
                for c in 0..C {
                    sum[c] += self.weights[t] * px[c];
                }
            }
            for c in 0..C {
                o[c] = sum[c].round().clamp(0.0, 255.0) as u8;
            }
        }
    }

    /// The smallest and largest source index used (the indices never
    /// decrease along the axis).
    fn bounds(&self) -> (usize, usize) {
        let lo = self.index.first().copied().unwrap_or(0);
        let hi = self.index.last().copied().unwrap_or(0);
        (lo, hi)
    }
}

/// 0-based indices `centre + k - floor(len/2) - 1`, k = 1..=len, of a
/// 1-based centre, clamped into the image (replicate padding).
fn axis(out: &mut Vec<usize>, centre: i64, len: usize, size: usize) {
    out.clear();
    let first = centre.saturating_sub((len / 2) as i64);
    out.extend(
        (1..=len as i64).map(|k| first.saturating_add(k).clamp(1, size as i64) as usize - 1),
    );
}

impl Sampler {
    /// Room for [`Sampler::sample`] of patches up to `patch` (rows, cols)
    /// into `out_size` with up to `channels`, so that those allocate
    /// nothing.
    pub(crate) fn reserve(&mut self, patch: [usize; 2], out_size: [usize; 2], channels: usize) {
        reserve_len(&mut self.rows, patch[0]);
        reserve_len(&mut self.cols, patch[1]);
        self.resizer.reserve(patch, out_size, channels);
    }

    /// Room for [`Sampler::sample_exact`] of patches up to `size` (rows,
    /// cols, pixels) into `out_size` with up to `channels`, so that those
    /// allocate nothing.
    pub(crate) fn reserve_exact(&mut self, size: [f64; 2], out_size: [usize; 2], channels: usize) {
        let e = &mut self.exact;
        // The pixels read span at most the size plus one on either side
        // (enlarging, the first and last centres' neighbours).
        let source = size.map(|v| v.ceil() as usize + 2);
        // Shrinking, an output covers at most its step plus two partial
        // pixels; enlarging, it has two taps.
        e.rows.reserve(source[0] + 2 * out_size[0], out_size[0]);
        e.cols.reserve(source[1] + 2 * out_size[1], out_size[1]);
        e.source_cols.reserve(source[1]);
        e.line.reserve(source[1] * channels);
        e.acc.reserve(source[1] * channels);
    }

    simd_dispatch! {
        /// The `patch_rows x patch_cols` patch whose 1-based integer centre is
        /// `centre` (row, col), resized to `out_rows x out_cols` into `out`
        /// (interleaved, `channels` 3 or 1).
        #[allow(clippy::too_many_arguments)]
        pub fn sample / sample_avx512 / sample_avx2 / sample_any(
            &mut self,
            frame: &Frame<'_>,
            centre: [i64; 2],
            patch: [usize; 2],
            out_size: [usize; 2],
            channels: usize,
            out: &mut Vec<u8>,
        ) {
            axis(&mut self.rows, centre[0], patch[0], frame.height());
            axis(&mut self.cols, centre[1], patch[1], frame.width());
            let is_run = self.cols.windows(2).all(|w| w[1] == w[0] + 1);
            let src = Patch {
                frame,
                rows: &self.rows,
                cols: &self.cols,
                channels,
                run: (self.cols.first().copied()).filter(|_| is_run && frame.copies_as_is(channels)),
            };
            self.resizer.resize(&src, out_size[0], out_size[1], out);
        }
    }

    simd_dispatch! {
        /// The `size` (rows, cols; any positive reals) patch centred at the
        /// continuous 1-based `centre`, resampled to `out_size` into `out`
        /// (interleaved, `channels` 3 or 1) with area weights when shrinking
        /// and bilinear ones when enlarging. Nothing is rounded to whole pixels,
        /// so patches of nearby sizes differ however small they are; outside
        /// the image the border pixels repeat.
        pub fn sample_exact / sample_exact_avx512 / sample_exact_avx2 / sample_exact_any(
            &mut self,
            frame: &Frame<'_>,
            centre: [f64; 2],
            size: [f64; 2],
            out_size: [usize; 2],
            channels: usize,
            out: &mut Vec<u8>,
        ) {
            let e = &mut self.exact;
            // The 1-based centre of pixel i (0-based) is i + 1, its edge
            // coordinates are [i, i + 1).
            let start = |axis: usize| centre[axis] - 0.5 - size[axis] / 2.0;
            e.rows.build(start(0), size[0], out_size[0], frame.height());
            e.cols.build(start(1), size[1], out_size[1], frame.width());
            let (c0, c1) = e.cols.bounds();
            e.source_cols.clear();
            e.source_cols.extend(c0..=c1);
            let line = e.source_cols.len() * channels;
            e.line.resize(line, 0);
            e.acc.resize(line, 0.0);
            let as_is = frame.copies_as_is(channels);
            // Vertically first, over whole contiguous rows (which vectorises),
            // so the horizontal taps run on one summed row per output row
            // instead of on every source row. A row shared by two output rows
            // is read twice rather than kept: the buffers depend on the
            // patch's width only, so a steady-state update does not allocate.
            let width = out_size[1] * channels;
            out.resize(out_size[0] * width, 0);
            for (span, o) in e.rows.spans.iter().zip(out.chunks_exact_mut(width)) {
                e.acc.fill(0.0);
                for t in span.clone() {
                    let (r, w) = (e.rows.index[t], e.rows.weights[t]);
                    if as_is {
                        frame.copy_run(r, c0, &mut e.line);
                    } else {
                        frame.gather_row(r, &e.source_cols, channels, &mut e.line);
                    }
                    for (a, &p) in e.acc.iter_mut().zip(&e.line) {
                        *a += w * p as f32;
                    }
                }
                match channels {
                    1 => e.cols.apply::<1>(&e.acc, c0, o),
                    _ => e.cols.apply::<3>(&e.acc, c0, o),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use ibri_proto::PixelFormat;

    /// `sample_exact` of a gray image into an `out_size` patch.
    fn exact(img: &[u8], w: usize, centre: [f64; 2], size: [f64; 2], out: [usize; 2]) -> Vec<u8> {
        let f = Frame::packed(img, w, img.len() / w, PixelFormat::Gray8).unwrap();
        let mut patch = Vec::new();
        Sampler::default().sample_exact(&f, centre, size, out, 1, &mut patch);
        patch
    }

    #[test]
    fn exact_sampling_copies_averages_and_interpolates() {
        // 8 x 8 ramp: pixel (r, c) = 10 r + c.
        let img: Vec<u8> = (0..64).map(|i| (10 * (i / 8) + i % 8) as u8).collect();
        // A whole-pixel window of its own size is a copy: 1-based centre
        // (4.5, 4.5) is the middle of the 4 x 4 block at rows/cols 2..=5.
        let copy = exact(&img, 8, [4.5, 4.5], [4.0, 4.0], [4, 4]);
        assert_eq!(&copy[..4], &[22, 23, 24, 25]);
        assert_eq!(&copy[12..], &[52, 53, 54, 55]);
        // Halving averages 2 x 2 blocks: (22 + 23 + 32 + 33) / 4 = 27.5.
        let half = exact(&img, 8, [4.5, 4.5], [4.0, 4.0], [2, 2]);
        assert_eq!(half, [28, 30, 48, 50]);
        // A half-pixel shift of a same-size window averages neighbours
        // (22.5 rounds to 23).
        let shifted = exact(&img, 8, [4.5, 5.0], [4.0, 4.0], [4, 4]);
        assert_eq!(&shifted[..4], &[23, 24, 25, 26]);
        // Enlarging interpolates linearly between pixel centres.
        let zoom = exact(&img, 8, [4.5, 4.5], [2.0, 2.0], [4, 4]);
        assert_eq!(&zoom[4..8], &[35, 36, 36, 37]);
        // Beyond the border the edge pixels repeat: the window over the
        // top-right corner, half of it outside on both axes.
        let corner = exact(&img, 8, [0.5, 8.5], [2.0, 2.0], [2, 2]);
        assert_eq!(corner, [7, 7, 7, 7]);
    }

    /// The weight of 0-based source pixel `i` in output `k` of `out` over
    /// `[start, start + len)`, straight from the definition: the covered
    /// fraction of the output's span when shrinking, the linear
    /// interpolation weight at the span's centre when enlarging.
    fn naive_weight(start: f64, len: f64, out: usize, k: usize, i: f64) -> f64 {
        let step = len / out as f64;
        let lo = start + k as f64 * step;
        if step >= 1.0 {
            ((lo + step).min(i + 1.0) - lo.max(i)).max(0.0) / step
        } else {
            (1.0 - (lo + step / 2.0 - 0.5 - i).abs()).max(0.0)
        }
    }

    /// Against the double sum over the border-padded image of the naive
    /// weights: shrinking, enlarging, both at once and over the border.
    #[test]
    fn exact_sampling_matches_the_naive_double_sum() {
        let (w, h) = (60usize, 50usize);
        let img = crate::simd::noise_bytes(w * h, 9);
        let pad = 20i64;
        for (centre, size, out) in [
            ([25.3, 30.7], [31.4, 17.9], [12, 9]),
            ([25.5, 30.2], [6.3, 9.7], [12, 14]),
            ([24.1, 29.9], [30.2, 5.1], [10, 12]),
            ([3.2, 57.6], [14.5, 11.0], [8, 8]),
        ] {
            let got = exact(&img, w, centre, size, out);
            let start = |axis: usize| centre[axis] - 0.5 - size[axis] / 2.0;
            for k in 0..out[0] {
                for l in 0..out[1] {
                    let mut sum = 0.0;
                    for y in -pad..h as i64 + pad {
                        let wy = naive_weight(start(0), size[0], out[0], k, y as f64);
                        for x in -pad..w as i64 + pad {
                            let wx = naive_weight(start(1), size[1], out[1], l, x as f64);
                            let (r, c) = (y.clamp(0, h as i64 - 1), x.clamp(0, w as i64 - 1));
                            sum += wy * wx * img[r as usize * w + c as usize] as f64;
                        }
                    }
                    let v = got[k * out[1] + l] as f64;
                    assert!(
                        (v - sum).abs() <= 0.5 + 1e-3,
                        "{centre:?} {size:?} ({k}, {l}): {v} {sum}"
                    );
                }
            }
        }
    }

    #[test]
    fn exact_sampling_tells_nearby_sizes_apart() {
        // Whole-pixel patches of a small target round 1.03 apart sizes to
        // the same patch (spec 17.5); continuous ones do not.
        let img: Vec<u8> = (0..40 * 40)
            .map(|i| ((i % 40) * 6 + (i / 40) * 3 % 97) as u8)
            .collect();
        let a = exact(&img, 40, [20.3, 20.7], [12.0, 12.0], [12, 12]);
        let b = exact(&img, 40, [20.3, 20.7], [12.36, 12.36], [12, 12]);
        assert_ne!(a, b);
    }

    /// Vector copies of `sample` and `sample_exact`.
    #[cfg(target_arch = "x86_64")]
    type Copies = (
        unsafe fn(&mut Sampler, &Frame<'_>, [i64; 2], [usize; 2], [usize; 2], usize, &mut Vec<u8>),
        unsafe fn(&mut Sampler, &Frame<'_>, [f64; 2], [f64; 2], [usize; 2], usize, &mut Vec<u8>),
    );

    /// The copies give the baseline's bytes, for each resize method and at
    /// the borders.
    #[cfg(target_arch = "x86_64")]
    fn sample_the_baseline_bytes((sample, sample_exact): Copies) {
        let (w, h) = (200, 150);
        for (format, ch) in [(PixelFormat::Rgb8, 3), (PixelFormat::Gray8, 1)] {
            let img = crate::simd::noise_bytes(w * h * ch, 5);
            let f = Frame::packed(&img, w, h, format).unwrap();
            // Non-integer and integer area shrinks, bilinear enlargements
            // (both rules), a patch over the corner.
            for (centre, patch, out) in [
                ([75, 100], [97, 97], [64, 64]),
                ([75, 100], [128, 128], [64, 64]),
                ([75, 100], [40, 40], [64, 64]),
                ([75, 100], [80, 40], [64, 64]),
                ([3, 198], [50, 50], [32, 32]),
            ] {
                let (mut base, mut vector) = (Vec::new(), Vec::new());
                Sampler::default().sample_any(&f, centre, patch, out, ch, &mut base);
                // SAFETY: the CPU has the copies' instruction sets (the
                // callers are ignored elsewhere).
                unsafe {
                    sample(
                        &mut Sampler::default(),
                        &f,
                        centre,
                        patch,
                        out,
                        ch,
                        &mut vector,
                    )
                };
                assert_eq!(base, vector, "{centre:?} {patch:?}");
            }
            for (centre, size) in [([75.3, 100.6], [97.4, 61.2]), ([2.0, 197.5], [20.2, 20.2])] {
                let (mut base, mut vector) = (Vec::new(), Vec::new());
                Sampler::default().sample_exact_any(&f, centre, size, [32, 16], ch, &mut base);
                // SAFETY: as above.
                let mut sampler = Sampler::default();
                unsafe { sample_exact(&mut sampler, &f, centre, size, [32, 16], ch, &mut vector) };
                assert_eq!(base, vector, "{centre:?} {size:?}");
            }
        }
    }

    vector_copy_tests! {
        sample_the_baseline_bytes:
            avx2_copies_sample_the_same_bytes((Sampler::sample_avx2, Sampler::sample_exact_avx2)),
            avx512_copies_sample_the_same_bytes((
                Sampler::sample_avx512,
                Sampler::sample_exact_avx512
            ))
    }

    #[test]
    fn patch_rows_follow_the_spec_and_replicate_at_borders() {
        let mut v = Vec::new();
        // S0601 frame 1: centre row 137, side 109 -> rows 84..=192 (1-based).
        axis(&mut v, 137, 109, 540);
        assert_eq!((v[0], v[108]), (83, 191));
        // The centre lands on 0-based index floor(n/2) - 1, odd and even n.
        assert_eq!(v[109 / 2 - 1], 136);
        axis(&mut v, 10, 8, 540);
        assert_eq!(v[8 / 2 - 1], 9);
        axis(&mut v, 2, 6, 5);
        assert_eq!(v, [0, 0, 1, 2, 3, 4]);
        axis(&mut v, 5, 6, 5);
        assert_eq!(v, [2, 3, 4, 4, 4, 4]);
    }
}
