//! Felzenszwalb HOG as in Piotr Dollar's toolbox (`gradientMex`, v3.30),
//! with cell size 4, 9 orientations and clip 0.2 (spec 6.2).
//!
//! Every f32 operation follows the toolbox's order, so results agree with it
//! to rounding; the only deliberate difference is an exact square root where
//! the toolbox uses SSE approximations (spec 16).

use std::f32::consts::PI;
use std::sync::OnceLock;

/// Output channels (the toolbox's 32nd, all-zero channel is dropped).
pub const HOG_CHANNELS: usize = 31;
const CELL: usize = 4;
const ORIENTS: usize = 9;
const BINS: usize = 2 * ORIENTS;
const CLIP: f32 = 0.2;
/// The toolbox's `1e-4f/4/bin/bin/bin/bin` for bin = 4.
const NORM_EPS: f32 = 1e-4f32 / 4.0 / 4.0 / 4.0 / 4.0 / 4.0;

/// Entries of the toolbox's arc-cosine table, over `k / 10000` for
/// k = -10000..=10000.
const ACOS_STEPS: usize = 20001;

/// The orientation bin of each arc-cosine table entry, first for `gy >= 0`
/// and then for `gy < 0` (the angle plus pi): the toolbox's table lookup and
/// binning, done once for every possible index, so that per pixel the bin
/// is one byte load.
fn bin_table() -> &'static [u8] {
    static TABLE: OnceLock<Vec<u8>> = OnceLock::new();
    TABLE.get_or_init(|| {
        let acos: Vec<f32> = (-10000i32..=10000)
            .map(|i| {
                if i >= 10000 {
                    0.0
                } else {
                    (((i as f32 / 10000.0) as f64).acos() as f32).min(PI - 1e-6)
                }
            })
            .collect();
        let o_mult = BINS as f32 / (2.0 * PI);
        let bin = |theta: f32| {
            // theta is in [0, 2 pi], so the signed conversion truncates as
            // an unsigned one would.
            let o = (theta * o_mult + 0.5) as i32;
            if o >= BINS as i32 {
                0
            } else {
                o as u8
            }
        };
        let upper = acos.iter().map(|&theta| bin(theta));
        let lower = acos.iter().map(|&theta| bin(theta + PI));
        upper.chain(lower).collect()
    })
}

/// Per-axis bilinear cell assignment of one pixel coordinate.
#[derive(Debug, Clone, Copy)]
struct CellTap {
    /// Lower cell index, -1 before the first cell centre.
    lo: i32,
    /// Distance past the lower cell's centre, in cells.
    d: f32,
}

/// Reusable buffers for fHOG.
#[derive(Debug, Default)]
pub struct Fhog {
    mag: Vec<f32>,
    bin: Vec<u8>,
    /// The image as float planes, and one row's strongest gradients and
    /// bin table indices.
    planes: Vec<f32>,
    gx: Vec<f32>,
    gy: Vec<f32>,
    index: Vec<u32>,
    r1: Vec<f32>,
    r2: Vec<f32>,
    energy: Vec<f32>,
    norm: Vec<f32>,
    around: Vec<f32>,
    taps_r: Vec<CellTap>,
    taps_c: Vec<CellTap>,
}

/// Central differences inside, one-sided at the borders: the two
/// neighbours of index `i` of `n` and the factor (multiplying by 1 is exact).
fn neighbours(n: usize, i: usize) -> (usize, usize, f32) {
    if n < 2 {
        (0, 0, 0.0)
    } else if i == 0 {
        (1, 0, 1.0)
    } else if i == n - 1 {
        (n - 1, n - 2, 1.0)
    } else {
        (i + 1, i - 1, 0.5)
    }
}

/// Per pixel of row `r` (its neighbours `down` and `up`, factor `fy`), the
/// gradient of the channel with the largest squared magnitude (the first
/// on ties) into `gx`, `gy`, and that squared magnitude into `m2`.
/// `planes` holds the image as `C` float planes, channel after channel;
/// rows have at least 2 pixels (fHOG runs on whole cells).
///
/// The channels are compared per pixel in registers and each result is
/// stored once. A pass per channel that keeps the best so far in the output
/// compiles to masked stores, which cost 10 % of fHOG on AMD Zen.
#[inline(always)]
fn strongest<const C: usize>(
    planes: &[f32],
    [r, down, up]: [usize; 3],
    fy: f32,
    gx: &mut [f32],
    gy: &mut [f32],
    m2: &mut [f32],
) {
    let w = m2.len();
    let hw = planes.len() / C;
    let row = |y: usize| -> [&[f32]; C] { std::array::from_fn(|k| &planes[k * hw + y * w..][..w]) };
    let (row, row_d, row_u) = (row(r), row(down), row(up));
    let best = |dxs: [f32; C], dys: [f32; C]| {
        let mut b = (0.0, 0.0, -1.0);
        for (dx, dy) in dxs.into_iter().zip(dys) {
            let m = dx * dx + dy * dy;
            if m > b.2 {
                b = (dx, dy, m);
            }
        }
        b
    };
    // The interior, as equal-length slices, so that the loop has no bounds
    // checks and vectorises.
    let n = w - 2;
    let ahead: [&[f32]; C] = std::array::from_fn(|k| &row[k][2..][..n]);
    let behind: [&[f32]; C] = std::array::from_fn(|k| &row[k][..n]);
    let d: [&[f32]; C] = std::array::from_fn(|k| &row_d[k][1..][..n]);
    let u: [&[f32]; C] = std::array::from_fn(|k| &row_u[k][1..][..n]);
    let (bx, by, bm) = (&mut gx[1..][..n], &mut gy[1..][..n], &mut m2[1..][..n]);
    for i in 0..n {
        let dxs = std::array::from_fn(|k| (ahead[k][i] - behind[k][i]) * 0.5);
        let dys = std::array::from_fn(|k| (d[k][i] - u[k][i]) * fy);
        (bx[i], by[i], bm[i]) = best(dxs, dys);
    }
    // The two border columns, with one-sided differences.
    for x in [0, w - 1] {
        let (right, left, fx) = neighbours(w, x);
        let dxs = std::array::from_fn(|k| (row[k][right] - row[k][left]) * fx);
        let dys = std::array::from_fn(|k| (row_d[k][x] - row_u[k][x]) * fy);
        (gx[x], gy[x], m2[x]) = best(dxs, dys);
    }
}

/// One pixel column of the image and its cells' bilinear weights.
struct Column {
    x: usize,
    /// Image width.
    w: usize,
    tap: CellTap,
}

impl Column {
    /// Adds the column's pixels, top to bottom, into the cell histograms
    /// `r1`. A function of slices so that the compiler keeps their bounds in
    /// registers across the scatter-adds.
    #[inline(always)]
    fn vote(
        &self,
        r1: &mut [f32],
        mag: &[f32],
        bin: &[u8],
        taps_r: &[CellTap],
        hb: usize,
        wb: usize,
    ) {
        let (hb_i, wb_i) = (hb as i32, wb as i32);
        let tc = self.tap;
        let has_left = tc.lo >= 0;
        let has_right = tc.lo < wb_i - 1;
        let xd = tc.d;
        // Index steps to the next cell down and to the right, and to the
        // next bin (the histograms are bin-major).
        let (down, right, next_bin) = (wb as isize, 1, (hb * wb) as isize);
        for (y, tr) in taps_r.iter().enumerate() {
            // The toolbox stops its two-row branch once the lower row
            // reaches the last cell.
            let lo_r = tr.lo.min(hb_i - 1);
            let yd = tr.d;
            let xyd = xd * yd;
            let ms = [1.0 - xd - yd + xyd, yd - xyd, xd - xyd, xyd];
            let m = mag[y * self.w + self.x];
            let b = bin[y * self.w + self.x] as isize;
            // Index of the (lower row, lower column) cell's bin; negative
            // when that cell lies before the first, and then not used.
            let at = lo_r as isize * down + tc.lo as isize * right + b * next_bin;
            let top = lo_r >= 0;
            let bottom = lo_r < hb_i - 1;
            let mut add = |i: isize, wgt: f32| r1[i as usize] += wgt * m;
            if has_left {
                if top {
                    add(at, ms[0]);
                }
                if bottom {
                    add(at + down, ms[1]);
                }
            }
            if has_right {
                if top {
                    add(at + right, ms[2]);
                }
                if bottom {
                    add(at + down + right, ms[3]);
                }
            }
        }
    }
}

/// Number of HOG cells along an axis of `n` pixels.
pub const fn cells(n: usize) -> usize {
    n / CELL
}

impl Fhog {
    simd_dispatch! {
        /// Computes fHOG of the `h x w x c` 8-bit image `img` (interleaved;
        /// `c` = 1, gray, or 3, colour) into `out`, channel-major:
        /// `out[(k * hb + y) * wb + x]` for channel `k` of cell `(y, x)`,
        /// `hb = h / 4`, `wb = w / 4`.
        pub fn compute / compute_avx512 / compute_avx2 / compute_any
            (&mut self, img: &[u8], h: usize, w: usize, c: usize, out: &mut [f32]) {
            assert!(c == 1 || c == 3, "fHOG of {c} channels");
            let (hb, wb) = (cells(h), cells(w));
            assert_eq!(out.len(), HOG_CHANNELS * hb * wb);
            // Without a whole cell there is nothing to write; otherwise every
            // element of `out` is stored by `normalise`.
            if hb == 0 || wb == 0 {
                return;
            }
            self.gradients(img, h, w, c);
            self.histogram(w, hb, wb);
            self.normalise(hb, wb, out);
        }
    }

    /// Magnitude and orientation bin of the strongest channel per pixel.
    #[inline(always)]
    fn gradients(&mut self, img: &[u8], h: usize, w: usize, c: usize) {
        self.mag.resize(h * w, 0.0);
        self.bin.resize(h * w, 0);
        self.gx.resize(w, 0.0);
        self.gy.resize(w, 0.0);
        self.index.resize(w, 0);
        let hw = h * w;
        self.planes.resize(c * hw, 0.0);
        if c == 3 {
            // Colour, the usual case, in one pass the compiler can vectorise.
            let (r, gb) = self.planes.split_at_mut(hw);
            let (g, b) = gb.split_at_mut(hw);
            for (((r, g), b), px) in r.iter_mut().zip(g).zip(b).zip(img.chunks_exact(3)) {
                (*r, *g, *b) = (px[0] as f32, px[1] as f32, px[2] as f32);
            }
        } else {
            for (ch, plane) in self.planes.chunks_exact_mut(hw).enumerate() {
                for (v, px) in plane.iter_mut().zip(img.chunks_exact(c)) {
                    *v = px[ch] as f32;
                }
            }
        }
        let bins = bin_table();
        for r in 0..h {
            let (down, up, fy) = neighbours(h, r);
            // One pass per step over the row, each simple enough to
            // vectorise: the strongest channel's gradient, its magnitude
            // and bin table index, then the table lookups.
            let mag = &mut self.mag[r * w..][..w];
            let bin = &mut self.bin[r * w..][..w];
            let (gx, gy) = (&mut self.gx, &mut self.gy);
            if c == 3 {
                strongest::<3>(&self.planes, [r, down, up], fy, gx, gy, mag);
            } else {
                strongest::<1>(&self.planes, [r, down, up], fy, gx, gy, mag);
            }
            for ((m, k), (&gx, &gy)) in mag
                .iter_mut()
                .zip(self.index.iter_mut())
                .zip(self.gx.iter().zip(&self.gy))
            {
                let m2 = *m;
                let (v, minv) = if m2 > 0.0 {
                    let v = m2.sqrt();
                    (v, 1.0 / v)
                } else {
                    (1e-10, 1e10)
                };
                let t = gx * minv * 10000.0;
                let t = if gy < 0.0 { -t } else { t };
                let lower = if gy < 0.0 { ACOS_STEPS as u32 } else { 0 };
                let t = t.clamp(-10000.0, 10000.0);
                // SAFETY: `t` is finite (|gx| <= 255, and minv <= 2 where
                // gx is not 0) and clamped to +-10000, so this is exactly
                // `t as i32`, whose per-lane saturation code would keep the
                // loop from vectorising.
                *k = (unsafe { t.to_int_unchecked::<i32>() } + 10000) as u32 + lower;
                *m = v * (1.0 / (CELL * CELL) as f32);
            }
            for (b, &k) in bin.iter_mut().zip(&self.index) {
                *b = bins[k as usize];
            }
        }
    }

    /// Cell histograms with bilinear spatial weights, in the toolbox's
    /// column-major accumulation order, then the 8/7 border compensation.
    #[inline(always)]
    fn histogram(&mut self, w: usize, hb: usize, wb: usize) {
        fn taps(out: &mut Vec<CellTap>, n: usize) {
            out.clear();
            let mut f = (0.0 + 0.5f32) * 0.25 - 0.5;
            for i in 0..n {
                let lo = if i < CELL / 2 { -1 } else { f as i32 };
                out.push(CellTap {
                    lo,
                    d: f - lo as f32,
                });
                f += 0.25;
            }
        }
        taps(&mut self.taps_r, hb * CELL);
        taps(&mut self.taps_c, wb * CELL);
        self.r1.clear();
        self.r1.resize(hb * wb * BINS, 0.0);
        for x in 0..wb * CELL {
            let column = Column {
                x,
                w,
                tap: self.taps_c[x],
            };
            column.vote(&mut self.r1, &self.mag, &self.bin, &self.taps_r, hb, wb);
        }
        let k = 8.0f32 / 7.0;
        let r1 = &mut self.r1;
        let mut scale = |y: usize, x: usize| {
            for v in r1[y * wb + x..].iter_mut().step_by(hb * wb) {
                *v *= k;
            }
        };
        (0..hb).for_each(|y| scale(y, 0));
        (0..wb).for_each(|x| scale(0, x));
        (0..hb).for_each(|y| scale(y, wb - 1));
        (0..wb).for_each(|x| scale(hb - 1, x));
    }

    /// Block normalisation, clipping and the output channels. Everything is
    /// bin-major, so each step runs across the cells.
    #[inline(always)]
    fn normalise(&mut self, hb: usize, wb: usize, out: &mut [f32]) {
        let cells = hb * wb;
        self.r2.resize(cells * ORIENTS, 0.0);
        let (lower, upper) = self.r1.split_at(cells * ORIENTS);
        for ((r2, a), b) in self
            .r2
            .chunks_exact_mut(cells)
            .zip(lower.chunks_exact(cells))
            .zip(upper.chunks_exact(cells))
        {
            for ((r2, &a), &b) in r2.iter_mut().zip(a).zip(b) {
                *r2 = a + b;
            }
        }
        // Block normalisers on an (hb+1) x (wb+1) grid, block (y, x) at
        // (y+1, x+1), replicated into the border as the toolbox does.
        let (hb1, wb1) = (hb + 1, wb + 1);
        self.norm.clear();
        self.norm.resize(hb1 * wb1, 0.0);
        // Each cell's energy once (every block sums four of them), summed
        // over the orientations in order.
        self.energy.clear();
        self.energy.resize(cells, 0.0);
        for r2 in self.r2.chunks_exact(cells) {
            for (e, &v) in self.energy.iter_mut().zip(r2) {
                *e += v * v;
            }
        }
        let energy = |y: usize, x: usize| self.energy[y * wb + x];
        for y in 0..hb.saturating_sub(1) {
            for x in 0..wb.saturating_sub(1) {
                let s = energy(y, x) + energy(y + 1, x) + energy(y, x + 1) + energy(y + 1, x + 1);
                self.norm[(y + 1) * wb1 + x + 1] = 1.0 / (s + NORM_EPS).sqrt();
            }
        }
        let n = &mut self.norm;
        let mut copy = |y: usize, x: usize, dy: isize, dx: isize| {
            let src = ((y as isize + dy) as usize) * wb1 + (x as isize + dx) as usize;
            n[y * wb1 + x] = n[src];
        };
        copy(0, 0, 1, 1);
        (0..hb1).for_each(|y| copy(y, 0, 0, 1));
        copy(hb1 - 1, 0, -1, 1);
        copy(0, wb1 - 1, 1, -1);
        (0..hb1).for_each(|y| copy(y, wb1 - 1, 0, -1));
        copy(hb1 - 1, wb1 - 1, -1, -1);
        (0..wb1).for_each(|x| copy(0, x, 1, 0));
        (0..wb1).for_each(|x| copy(hb1 - 1, x, -1, 0));

        // The four blocks around each cell, in the toolbox's order, as
        // planes over the cells.
        self.around.resize(4 * cells, 0.0);
        let offsets = [wb1 + 1, 1, wb1, 0];
        for (plane, offset) in self.around.chunks_exact_mut(cells).zip(offsets) {
            for (y, row) in plane.chunks_exact_mut(wb).enumerate() {
                row.copy_from_slice(&self.norm[y * wb1 + offset..][..wb]);
            }
        }
        // Each output sums its terms from zero in the toolbox's order, in a
        // register: with a pass per term through the output, fHOG took 1.25
        // (152 px) to 1.44 (200 px) times as long.
        let around: [&[f32]; 4] = std::array::from_fn(|k| &self.around[k * cells..][..cells]);
        let sum = |v: &mut [f32], terms: &[&[f32]], other: &[f32], k: f32| {
            for (i, v) in v[..cells].iter_mut().enumerate() {
                *v = terms.iter().fold(0.0, |s, t| s + clip(t[i] * other[i]) * k);
            }
        };
        // The 27 orientation channels, then the 4 texture channels (one per
        // block).
        let (oriented, texture) = out.split_at_mut((BINS + ORIENTS) * cells);
        let hist = self
            .r1
            .chunks_exact(cells)
            .chain(self.r2.chunks_exact(cells));
        for (v, r) in oriented.chunks_exact_mut(cells).zip(hist) {
            sum(v, &around, r, 0.5);
        }
        let r1: [&[f32]; BINS] = std::array::from_fn(|b| &self.r1[b * cells..][..cells]);
        for (v, n) in texture.chunks_exact_mut(cells).zip(around) {
            sum(v, &r1, n, 0.2357);
        }
    }
}

/// `x.min(CLIP)` for every x, NaN included, written as the comparison one
/// SIMD minimum computes (`f32::min`'s NaN handling took two more).
#[inline(always)]
fn clip(x: f32) -> f32 {
    if x < CLIP {
        x
    } else {
        CLIP
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn fhog(img: &[u8], h: usize, w: usize, c: usize) -> Vec<f32> {
        let mut out = vec![0.0; HOG_CHANNELS * cells(h) * cells(w)];
        Fhog::default().compute(img, h, w, c, &mut out);
        out
    }

    fn at(f: &[f32], hb: usize, wb: usize, ch: usize, y: usize, x: usize) -> f32 {
        f[(ch * hb + y) * wb + x]
    }

    /// Spec 17.3: a vertical step edge.
    #[test]
    fn step_edge() {
        let img: Vec<u8> = (0..256)
            .map(|i| if i % 16 >= 8 { 255 } else { 0 })
            .collect();
        let f = fhog(&img, 16, 16, 1);
        for ch in 0..HOG_CHANNELS {
            for y in 0..4 {
                for x in 0..4 {
                    let inner = x == 1 || x == 2;
                    let want = match ch {
                        0 | 18 if inner => 0.4,
                        27..=30 if inner => 0.2357 * 0.2,
                        _ => 0.0,
                    };
                    let got = at(&f, 4, 4, ch, y, x);
                    assert!(
                        (got - want).abs() < 1e-5,
                        "ch {ch} cell ({y},{x}): {got} != {want}"
                    );
                }
            }
        }
    }

    /// Spec 17.3: a colour ramp where green has the strongest gradient.
    #[test]
    fn colour_ramp() {
        let mut img = vec![0u8; 12 * 12 * 3];
        for r in 0..12 {
            for c in 0..12 {
                let p = &mut img[(r * 12 + c) * 3..][..3];
                p.copy_from_slice(&[(10 * r + 5 * c) as u8, (255 - 20 * c) as u8, 50]);
            }
        }
        let f = fhog(&img, 12, 12, 3);
        let sum: f32 = f.iter().sum();
        assert!((sum - 8.89704).abs() < 1e-4, "sum {sum}");
        for ch in 0..HOG_CHANNELS {
            let want = match ch {
                9 | 18 => 0.4,
                27..=30 => 0.04714,
                _ => 0.0,
            };
            let got = at(&f, 3, 3, ch, 1, 1);
            assert!((got - want).abs() < 1e-5, "ch {ch}: {got} != {want}");
        }
    }

    /// A vector copy of `compute`.
    #[cfg(target_arch = "x86_64")]
    type Copy = unsafe fn(&mut Fhog, &[u8], usize, usize, usize, &mut [f32]);

    /// `copy` gives the baseline's bits.
    #[cfg(target_arch = "x86_64")]
    fn computes_the_baseline_bits(copy: Copy) {
        use crate::simd::{bits, noise_bytes};
        for (h, w, c) in [(52, 44, 3), (37, 61, 1), (8, 8, 3)] {
            let img = noise_bytes(h * w * c, 99);
            let mut base = vec![0.0f32; HOG_CHANNELS * cells(h) * cells(w)];
            let mut vector = vec![1.0f32; base.len()];
            Fhog::default().compute_any(&img, h, w, c, &mut base);
            // SAFETY: the CPU has the copy's instruction sets (the callers
            // are ignored elsewhere).
            unsafe { copy(&mut Fhog::default(), &img, h, w, c, &mut vector) };
            assert_eq!(bits(&base), bits(&vector), "{h} x {w} x {c}");
        }
    }

    vector_copy_tests! {
        computes_the_baseline_bits:
            avx2_copy_computes_the_same_bits(Fhog::compute_avx2),
            avx512_copy_computes_the_same_bits(Fhog::compute_avx512)
    }

    /// Against a plain per-pixel implementation written from the paper's
    /// definitions (float64, direct loops), on a random image.
    #[test]
    fn matches_naive_reference_on_random_image() {
        let (h, w) = (20, 24);
        let img = crate::simd::noise_bytes(h * w * 3, 12345);
        let got = fhog(&img, h, w, 3);
        let want = naive_fhog(&img, h, w, 3);
        let max = got
            .iter()
            .zip(&want)
            .map(|(a, b)| (*a as f64 - b).abs())
            .fold(0.0, f64::max);
        assert!(max < 1e-4, "max difference {max}");
    }

    #[allow(clippy::needless_range_loop)]
    fn naive_fhog(img: &[u8], h: usize, w: usize, c: usize) -> Vec<f64> {
        let px = |r: usize, x: usize, ch: usize| img[(r * w + x) * c + ch] as f64;
        let (hb, wb) = (h / 4, w / 4);
        let mut r1 = vec![[0.0f64; 18]; hb * wb];
        for r in 0..hb * 4 {
            for x in 0..w.min(wb * 4) {
                let mut best = (0.0, 0.0, -1.0);
                for ch in 0..c {
                    let gx = if x == 0 {
                        px(r, 1, ch) - px(r, 0, ch)
                    } else if x == w - 1 {
                        px(r, x, ch) - px(r, x - 1, ch)
                    } else {
                        (px(r, x + 1, ch) - px(r, x - 1, ch)) / 2.0
                    };
                    let gy = if r == 0 {
                        px(1, x, ch) - px(0, x, ch)
                    } else if r == h - 1 {
                        px(r, x, ch) - px(r - 1, x, ch)
                    } else {
                        (px(r + 1, x, ch) - px(r - 1, x, ch)) / 2.0
                    };
                    if gx * gx + gy * gy > best.2 {
                        best = (gx, gy, gx * gx + gy * gy);
                    }
                }
                let m = best.2.sqrt();
                let mut theta = best.1.atan2(best.0);
                if theta < 0.0 {
                    theta += 2.0 * std::f64::consts::PI;
                }
                let b = ((theta / (2.0 * std::f64::consts::PI) * 18.0 + 0.5) as usize) % 18;
                let weights = |p: usize, n: usize| -> Vec<(usize, f64)> {
                    let f = (p as f64 + 0.5) / 4.0 - 0.5;
                    if f < 0.0 {
                        return vec![(0, f + 1.0)];
                    }
                    let i0 = f as usize;
                    let d = f - i0 as f64;
                    let mut v = vec![(i0, 1.0 - d)];
                    if i0 + 1 < n {
                        v.push((i0 + 1, d));
                    }
                    v
                };
                for (cy, wy) in weights(r, hb) {
                    for (cx, wx) in weights(x, wb) {
                        r1[cy * wb + cx][b] += wy * wx * m / 16.0;
                    }
                }
            }
        }
        for y in 0..hb {
            for x in 0..wb {
                let mut k = 1.0;
                if y == 0 || y == hb - 1 {
                    k *= 8.0 / 7.0;
                }
                if x == 0 || x == wb - 1 {
                    k *= 8.0 / 7.0;
                }
                r1[y * wb + x].iter_mut().for_each(|v| *v *= k);
            }
        }
        let r2: Vec<[f64; 9]> = r1
            .iter()
            .map(|h| std::array::from_fn(|o| h[o] + h[o + 9]))
            .collect();
        let e: Vec<f64> = r2.iter().map(|h| h.iter().map(|v| v * v).sum()).collect();
        let block = |y: isize, x: isize| {
            let y = y.clamp(0, hb as isize - 2) as usize;
            let x = x.clamp(0, wb as isize - 2) as usize;
            let s =
                e[y * wb + x] + e[(y + 1) * wb + x] + e[y * wb + x + 1] + e[(y + 1) * wb + x + 1];
            1.0 / (s + 9.765625e-8).sqrt()
        };
        let mut out = vec![0.0; 31 * hb * wb];
        for y in 0..hb {
            for x in 0..wb {
                let (yi, xi) = (y as isize, x as isize);
                let n = [
                    block(yi, xi),
                    block(yi - 1, xi),
                    block(yi, xi - 1),
                    block(yi - 1, xi - 1),
                ];
                let cell = y * wb + x;
                let mut set = |ch: usize, v: f64| out[ch * hb * wb + cell] += v;
                for o in 0..18 {
                    for nj in n {
                        set(o, 0.5 * (r1[cell][o] * nj).min(0.2));
                    }
                }
                for o in 0..9 {
                    for nj in n {
                        set(18 + o, 0.5 * (r2[cell][o] * nj).min(0.2));
                    }
                }
                for (j, nj) in n.iter().enumerate() {
                    for o in 0..18 {
                        set(27 + j, 0.2357 * (r1[cell][o] * nj).min(0.2));
                    }
                }
            }
        }
        out
    }
}
