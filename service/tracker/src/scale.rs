//! DSST-style scale estimation (spec 10): a 1-D correlation filter over
//! `count` fHOG samples of the target at geometrically spaced sizes.
//!
//! The same filter, over samples whose width grows as their height shrinks,
//! estimates the aspect ratio (not in the paper). Beyond the paper too, and
//! switched by preset parameters: samples read at exact continuous sizes
//! (spec 17.5: small targets otherwise round neighbouring scales to the same
//! patch), a minimum model area, and the response interpolated to a finer
//! grid (as fDSST does) instead of an argmax over the bins.
//!
//! The samples are real, so their spectra over the scales are Hermitian:
//! the filter keeps the bins `0 ..= count / 2` only, transforms two
//! features in one complex FFT, and mirrors the response's other half.

use std::sync::Arc;

use rustfft::num_complex::Complex64;
use rustfft::{Fft, FftDirection};

use super::features::fhog::{cells, Fhog, HOG_CHANNELS};
use super::frame::Frame;
use super::params::Params;
use super::sample::Sampler;

/// Smallest scale-model side in pixels: two HOG cells (spec 14).
const MIN_MODEL_SIDE: usize = 8;

/// Symmetric Hann window of length `n` (for even `n`, the code's Hann of
/// length `n + 1` without its first sample).
fn hann(n: usize) -> Vec<f64> {
    let tau = 2.0 * std::f64::consts::PI;
    if n == 1 {
        return vec![1.0];
    }
    if n % 2 == 1 {
        (0..n)
            .map(|k| 0.5 * (1.0 - (tau * k as f64 / (n - 1) as f64).cos()))
            .collect()
    } else {
        (1..=n)
            .map(|k| 0.5 * (1.0 - (tau * k as f64 / n as f64).cos()))
            .collect()
    }
}

/// What the samples of a [`ScaleFilter`] vary.
#[derive(Debug, Clone, Copy)]
pub(crate) enum Axis {
    /// Both sides by the factor (spec 10).
    Scale,
    /// Width by the square root of the factor, height by its inverse: the
    /// aspect ratio changes by the factor, the area stays.
    Aspect,
}

impl Axis {
    /// Patch size multipliers (rows, cols) of a sample at `factor`.
    fn sides(self, factor: f64) -> [f64; 2] {
        match self {
            Axis::Scale => [factor, factor],
            Axis::Aspect => {
                let r = factor.sqrt();
                [1.0 / r, r]
            }
        }
    }
}

/// Where a sample is taken: the frame, its index (the tracker's count: it
/// tells one frame's cached patches from the next's), the target's centre
/// (1-based row, col) and the frame's channels.
pub(crate) struct Site<'a, 'f> {
    pub(crate) frame: &'a Frame<'f>,
    pub(crate) frame_index: u64,
    pub(crate) pos: [f64; 2],
    pub(crate) channels: usize,
}

/// A 1-D correlation filter over patch sizes: the scale filter of one
/// tracker, or its aspect filter.
pub(crate) struct ScaleFilter {
    step: f64,
    /// `ceil(count / 2)`: the label peaks at 0-based index `mid - 1`.
    mid: f64,
    /// Patch size multipliers (rows, cols) of each sample.
    sides: Vec<[f64; 2]>,
    window: Vec<f64>,
    /// The label's spectrum, bins `0 ..= count / 2` (as every spectrum
    /// the filter keeps).
    label: Vec<Complex64>,
    /// Scale model size (rows, cols) in pixels.
    model: [usize; 2],
    pub(crate) min_factor: f64,
    pub(crate) max_factor: f64,
    lambda: f64,
    subpixel: bool,
    /// Feature length per scale.
    len: usize,
    /// Model numerator (`len x kept`, row-major, `kept = count / 2 + 1`)
    /// and denominator.
    num: Vec<Complex64>,
    den: Vec<f64>,
    /// Per bin, the current sample's energy (the denominator's update).
    energy: Vec<f64>,
    /// Spectrum of the current sample, `len x kept`.
    xs: Vec<Complex64>,
    /// The current sample's features in pairs, one as the real and one as
    /// the imaginary part (`len.div_ceil(2) x count`), transformed in place.
    pairs: Vec<Complex64>,
    /// The response spectrum zero-padded to `count * interp` bins.
    response: Vec<Complex64>,
    interp: usize,
    /// The last detection's best bin (of `count * interp`).
    best: usize,
    forward: Arc<dyn Fft<f64>>,
    inverse: Arc<dyn Fft<f64>>,
    scratch: Vec<Complex64>,
    sampler: Sampler,
    fhog: Fhog,
    patch: Vec<u8>,
    hogs: HogCache,
}

/// The fHOG of every patch sampled on the current frame, by what was
/// sampled. Neighbouring sizes of a small target round to the same patch
/// (spec 17.5), and the model update after a scale change samples mostly
/// the sizes the detection just did; a patch is a function of the frame
/// and its key only, so a cached one is the same to the bit.
struct HogCache {
    frame: Option<u64>,
    keys: Vec<[u64; 4]>,
    /// `keys.len()` feature vectors of `len` each.
    hogs: Vec<f32>,
    len: usize,
    capacity: usize,
}

impl HogCache {
    /// Room for two full pyramids a frame (detection and model update).
    fn new(len: usize, count: usize) -> HogCache {
        let capacity = 2 * count;
        HogCache {
            frame: None,
            keys: Vec::with_capacity(capacity),
            hogs: Vec::with_capacity(capacity * len),
            len,
            capacity,
        }
    }

    /// The entry of `key` on frame index `frame`, forgetting the entries of
    /// any other frame.
    fn find(&mut self, frame: u64, key: [u64; 4]) -> Option<usize> {
        if self.frame != Some(frame) {
            self.frame = Some(frame);
            self.keys.clear();
            self.hogs.clear();
        }
        self.keys.iter().position(|k| *k == key)
    }

    /// A new entry for `key`, its features to be written (a third pyramid
    /// on one frame starts the cache afresh, so it never grows).
    fn insert(&mut self, key: [u64; 4]) -> usize {
        if self.keys.len() == self.capacity {
            self.keys.clear();
            self.hogs.clear();
        }
        self.keys.push(key);
        self.hogs.resize(self.keys.len() * self.len, 0.0);
        self.keys.len() - 1
    }

    fn features(&self, i: usize) -> &[f32] {
        &self.hogs[i * self.len..][..self.len]
    }

    fn features_mut(&mut self, i: usize) -> &mut [f32] {
        &mut self.hogs[i * self.len..][..self.len]
    }
}

/// The bins a spectrum of `count` real samples is kept as, `0 ..= count /
/// 2`: the others are their conjugates.
const fn kept_bins(count: usize) -> usize {
    count / 2 + 1
}

/// Completes the kept bins at the start of `response` (zero after them)
/// into the spectrum of `count` bins zero-padded between its positive and
/// negative frequencies, which interpolates the response to
/// `response.len()` bins (identity for as many): the negative frequencies
/// mirror the positive ones, and an even count's middle bin goes with
/// them.
fn pad_spectrum(response: &mut [Complex64], count: usize) {
    let bins = response.len();
    if count.is_multiple_of(2) {
        let middle = std::mem::take(&mut response[count / 2]);
        response[bins - count / 2] = middle;
    }
    for j in count - (count - 1) / 2..count {
        response[bins - count + j] = response[count - j].conj();
    }
}

/// The spectra (`len x kept`, bins `0 .. kept`) of the real rows packed in
/// pairs into the transformed `pairs` (`len.div_ceil(2) x count`): the
/// pair z = a + ib has Z(k) = A(k) + iB(k) with A and B Hermitian, so
/// A(k) = (Z(k) + conj Z(-k)) / 2 and B(k) = (Z(k) - conj Z(-k)) / 2i.
fn split_pairs(pairs: &[Complex64], count: usize, xs: &mut [Complex64]) {
    let kept = kept_bins(count);
    // The last pair of an odd length has no second row.
    for (z, spectra) in pairs.chunks_exact(count).zip(xs.chunks_mut(2 * kept)) {
        let (a, b) = spectra.split_at_mut(kept);
        for k in 0..kept {
            let (zk, zc) = (z[k], z[(count - k) % count].conj());
            a[k] = (zk + zc) * 0.5;
            if let Some(b) = b.get_mut(k) {
                *b = Complex64::new(0.0, -0.5) * (zk - zc);
            }
        }
    }
}

impl std::fmt::Debug for ScaleFilter {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("ScaleFilter")
            .field("model", &self.model)
            .field("len", &self.len)
            .finish()
    }
}

/// Reserves `sampler` for the largest sample of a `target` (rows, cols)
/// sized target at any aspect ratio allowed: within it, the per-frame path
/// does not allocate.
fn reserve(
    sampler: &mut Sampler,
    p: &Params,
    sides: &[[f64; 2]],
    target: [f64; 2],
    model: [usize; 2],
) {
    let side = sides.iter().flatten().fold(1.0f64, |a, &b| a.max(b));
    let reach = side
        * if p.aspect_count > 0 {
            p.aspect_limit.sqrt()
        } else {
            1.0
        };
    if p.scale_subpixel {
        sampler.reserve_exact(target.map(|v| v * reach), model, 3);
    } else {
        sampler.reserve(target.map(|v| (v * reach).ceil() as usize + 1), model, 3);
    }
}

impl ScaleFilter {
    /// The scale filter (spec 10). `target` is the initial target size
    /// (rows, cols) in pixels, `base` the base target size, `support` the
    /// translation sample side, `image` the frame size (rows, cols).
    pub(crate) fn scale(
        p: &Params,
        target: [f64; 2],
        base: [f64; 2],
        support: usize,
        image: [usize; 2],
    ) -> ScaleFilter {
        let mut s = ScaleFilter::new(p, Axis::Scale, p.scale_count, p.scale_step, target);
        let (step, ln) = (p.scale_step, p.scale_step.ln());
        s.min_factor = step.powf(((5.0 / support as f64).ln() / ln).ceil());
        let room = (image[0] as f64 / base[0]).min(image[1] as f64 / base[1]);
        // A box far larger than the frame would give an upper limit below
        // the lower one (where the code's if-elseif swings between the
        // two): the upper limit is at least the lower one.
        s.max_factor = step.powf((room.ln() / ln).floor()).max(s.min_factor);
        // The target never grows past the largest factor.
        let largest = base.map(|b| b * s.max_factor);
        reserve(&mut s.sampler, p, &s.sides, largest, s.model);
        s
    }

    /// The aspect filter: the scale filter's model and rates over
    /// `aspect_count` aspect ratios `aspect_step` apart; its factors are
    /// not limited here (the tracker bounds the aspect ratio).
    pub(crate) fn aspect(p: &Params, target: [f64; 2]) -> ScaleFilter {
        ScaleFilter::new(p, Axis::Aspect, p.aspect_count, p.aspect_step, target)
    }

    fn new(p: &Params, axis: Axis, count: usize, step: f64, target: [f64; 2]) -> ScaleFilter {
        let mid = count.div_ceil(2) as f64;
        let sides: Vec<[f64; 2]> = (0..count)
            .map(|j| axis.sides(step.powf(mid - (j + 1) as f64)))
            .collect();
        let sigma = (count as f64).sqrt() * p.scale_sigma_factor;
        let mut label: Vec<Complex64> = (0..count)
            .map(|j| {
                Complex64::new(
                    (-0.5 * ((j + 1) as f64 - mid).powi(2) / (sigma * sigma)).exp(),
                    0.0,
                )
            })
            .collect();
        let interp = p.scale_interp_factor;
        let forward = ibri_fft::plan_f64(count, FftDirection::Forward);
        let inverse = ibri_fft::plan_f64(count * interp, FftDirection::Inverse);
        let mut scratch = vec![
            Complex64::default();
            forward
                .get_inplace_scratch_len()
                .max(inverse.get_inplace_scratch_len())
        ];
        forward.process_with_scratch(&mut label, &mut scratch);
        let kept = kept_bins(count);
        label.truncate(kept);
        let area = target[0] * target[1];
        let model_factor = if area > p.scale_model_max_area {
            (p.scale_model_max_area / area).sqrt()
        } else if area < p.scale_model_min_area {
            (p.scale_model_min_area / area).sqrt()
        } else {
            p.scale_model_factor
        };
        let model = [
            ((target[0] * model_factor).floor() as usize).max(MIN_MODEL_SIDE),
            ((target[1] * model_factor).floor() as usize).max(MIN_MODEL_SIDE),
        ];
        let len = HOG_CHANNELS * cells(model[0]) * cells(model[1]);
        let mut sampler = Sampler::default();
        reserve(&mut sampler, p, &sides, target, model);
        ScaleFilter {
            step,
            mid,
            sides,
            window: hann(count),
            label,
            model,
            min_factor: 0.0,
            max_factor: f64::INFINITY,
            lambda: p.scale_lambda,
            subpixel: p.scale_subpixel,
            len,
            num: vec![Complex64::default(); len * kept],
            den: vec![0.0; kept],
            energy: vec![0.0; kept],
            xs: vec![Complex64::default(); len * kept],
            pairs: vec![Complex64::default(); len.div_ceil(2) * count],
            response: vec![Complex64::default(); count * interp],
            interp,
            best: 0,
            forward,
            inverse,
            scratch,
            sampler,
            fhog: Fhog::default(),
            patch: Vec::new(),
            hogs: HogCache::new(len, count),
        }
    }

    /// The factor of (fractional) sample index `t`: `step^(mid - 1 - t)`,
    /// spec 10.1's `a_j` at whole `t = j`.
    fn factor_at(&self, t: f64) -> f64 {
        self.step.powf(self.mid - 1.0 - t)
    }

    /// Model denominator at scale-DFT bin `j`.
    #[cfg(test)]
    pub(crate) fn den(&self, j: usize) -> f64 {
        self.den[j]
    }

    /// Samples the pyramid around the target of size `size` (rows, cols,
    /// pixels: spec 10.2's `base * csf`) at `at` into `self.xs` (spec 10.2).
    pub(crate) fn sample(&mut self, at: &Site<'_, '_>, size: [f64; 2]) {
        for j in 0..self.sides.len() {
            self.column(at, j, size, j, self.window[j]);
        }
        self.transform();
    }

    /// AutoTrack's model-update sample after the detection sample (taken at
    /// `before`) moved `shift` bins (`shift_sample_scale.m`): each column
    /// is the detection's column `shift` further on, its window divided out
    /// (plus 1e-5, as the code does) and this column's put in; the columns
    /// that move in from outside are sampled at `after`.
    pub(crate) fn sample_shifted(
        &mut self,
        at: &Site<'_, '_>,
        before: [f64; 2],
        after: [f64; 2],
        shift: isize,
    ) {
        let count = self.sides.len();
        for j in 0..count {
            let from = j as isize + shift;
            if (0..count as isize).contains(&from) {
                let (wf, wj) = (self.window[from as usize], self.window[j]);
                self.column(at, j, before, from as usize, wf / (wf + 1e-5) * wj);
            } else {
                self.column(at, j, after, j, self.window[j]);
            }
        }
        self.transform();
    }

    /// Column `j` of the sample: the fHOG of the patch of scale `scale`
    /// around a target of size `size`, times `weight`.
    fn column(&mut self, at: &Site<'_, '_>, j: usize, size: [f64; 2], scale: usize, weight: f64) {
        let count = self.sides.len();
        if weight == 0.0 {
            // The window zeroes the extreme scales: their features never count.
            for pair in self.pairs.chunks_exact_mut(count) {
                pair[j] = Complex64::default();
            }
            return;
        }
        let pos = at.pos;
        let centre = [pos[0].floor() as i64, pos[1].floor() as i64];
        let [sy, sx] = self.sides[scale];
        let exact = [size[0] * sy, size[1] * sx];
        let whole = exact.map(|v| (v.floor() as usize).max(1));
        // What the patch is a function of (besides the frame).
        let key = if self.subpixel {
            [pos[0], pos[1], exact[0], exact[1]].map(f64::to_bits)
        } else {
            [
                centre[0] as u64,
                centre[1] as u64,
                whole[0] as u64,
                whole[1] as u64,
            ]
        };
        let i = match self.hogs.find(at.frame_index, key) {
            Some(i) => i,
            None => {
                if self.subpixel {
                    self.sampler.sample_exact(
                        at.frame,
                        pos,
                        exact,
                        self.model,
                        at.channels,
                        &mut self.patch,
                    );
                } else {
                    self.sampler.sample(
                        at.frame,
                        centre,
                        whole,
                        self.model,
                        at.channels,
                        &mut self.patch,
                    );
                }
                let i = self.hogs.insert(key);
                let hog = self.hogs.features_mut(i);
                self.fhog
                    .compute(&self.patch, self.model[0], self.model[1], at.channels, hog);
                i
            }
        };
        let hog = self.hogs.features(i);
        for (pair, v) in self.pairs.chunks_exact_mut(count).zip(hog.chunks(2)) {
            let im = v.get(1).map_or(0.0, |&v| v as f64 * weight);
            pair[j] = Complex64::new(v[0] as f64 * weight, im);
        }
    }

    /// The spectra of the columns written.
    fn transform(&mut self) {
        // One call transforms every pair (rustfft takes a whole number of
        // transforms), without a call per feature.
        self.forward
            .process_with_scratch(&mut self.pairs, &mut self.scratch);
        split_pairs(&self.pairs, self.sides.len(), &mut self.xs);
    }

    /// Blends the current sample into the model (rate 1 replaces it).
    pub(crate) fn learn(&mut self, rate: f64) {
        let kept = self.den.len();
        let keep = 1.0 - rate;
        // Row by row in memory order; each bin's energy is still summed
        // over the features in their order.
        let energy = &mut self.energy;
        energy.fill(0.0);
        for (num, xs) in self
            .num
            .chunks_exact_mut(kept)
            .zip(self.xs.chunks_exact(kept))
        {
            for j in 0..kept {
                let x = xs[j];
                num[j] = num[j] * keep + self.label[j] * x.conj() * rate;
                energy[j] += x.norm_sqr();
            }
        }
        for (den, &e) in self.den.iter_mut().zip(energy.iter()) {
            *den = *den * keep + e * rate;
        }
    }

    /// The factor of the best sample for the current one (first maximum
    /// of the response; with interpolation, on the finer grid).
    pub(crate) fn detect(&mut self) -> f64 {
        let count = self.sides.len();
        let kept = self.den.len();
        let bins = self.response.len();
        self.response.fill(Complex64::default());
        for (num, xs) in self.num.chunks_exact(kept).zip(self.xs.chunks_exact(kept)) {
            for j in 0..kept {
                self.response[j] += num[j] * xs[j];
            }
        }
        for j in 0..kept {
            self.response[j] /= self.den[j] + self.lambda;
        }
        pad_spectrum(&mut self.response, count);
        self.inverse
            .process_with_scratch(&mut self.response, &mut self.scratch);
        let mut best = 0;
        for i in 1..bins {
            if self.response[i].re > self.response[best].re {
                best = i;
            }
        }
        self.best = best;
        self.factor_at(best as f64 / self.interp as f64)
    }

    /// Whole bins from the middle sample to the last detection's best one.
    pub(crate) fn best_offset(&self) -> isize {
        (self.best as f64 / self.interp as f64).round() as isize - (self.mid as isize - 1)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::Frame;

    /// A gray frame's site.
    fn site<'a, 'f>(frame: &'a Frame<'f>, frame_index: u64, pos: [f64; 2]) -> Site<'a, 'f> {
        Site {
            frame,
            frame_index,
            pos,
            channels: 1,
        }
    }

    /// A smooth texture about `(cy, cx)`, its rows scaled by `sides[0]` and
    /// its columns by `sides[1]`.
    fn textured(sides: [f64; 2], cy: f64, cx: f64) -> Vec<u8> {
        let (h, w) = (200usize, 200usize);
        let mut img = vec![0u8; h * w];
        for y in 0..h {
            for x in 0..w {
                let (u, v) = ((y as f64 - cy) / sides[0], (x as f64 - cx) / sides[1]);
                let t = (u * 0.31).sin() * (v * 0.23).cos()
                    + (u * 0.11 + v * 0.17).sin()
                    + ((u - v) * 0.41).cos() * 0.5;
                img[y * w + x] = (128.0 + 50.0 * t) as u8;
            }
        }
        img
    }

    /// Trains `s` on the texture, shows it changed by `1.03^steps` along
    /// `axis` and, as over consecutive frames, applies each detected factor
    /// until the filter sees no further change: the first step points the
    /// right way and the end is within one step of the truth.
    fn follows(mut s: ScaleFilter, axis: Axis, step: f64, interp: usize) {
        let (cy, cx) = (100.0, 100.0);
        let target = [40.0, 40.0];
        // 1-based centre of the texture's origin.
        let pos = [cy + 1.0, cx + 1.0];
        let size = |factor: f64| {
            let [sy, sx] = axis.sides(factor);
            [target[0] * sy, target[1] * sx]
        };
        let frame0 = textured([1.0, 1.0], cy, cx);
        let f0 = Frame::packed(&frame0, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
        s.sample(&site(&f0, 0, pos), target);
        s.learn(1.0);
        for (index, steps) in (1..).zip([-8i32, -3, -1, 0, 2, 5, 8]) {
            let img = textured(axis.sides(step.powi(steps)), cy, cx);
            let f = Frame::packed(&img, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
            let mut estimate = 1.0;
            for round in 0..20 * interp {
                s.sample(&site(&f, index, pos), size(estimate));
                let factor = s.detect();
                if round == 0 {
                    let first = (factor.ln() / step.ln() * interp as f64).round() as i32;
                    assert_eq!(
                        first.signum(),
                        steps.signum(),
                        "{axis:?} 1.03^{steps}: first step {factor}"
                    );
                }
                if factor == 1.0 {
                    break;
                }
                estimate *= factor;
            }
            let found = estimate.ln() / step.ln();
            assert!(
                (found - steps as f64).abs() <= 1.0 + 1e-9,
                "{axis:?} 1.03^{steps}: converged to 1.03^{found:.2}"
            );
        }
    }

    /// Pairs of real rows through one complex FFT give each row's own
    /// spectrum, for odd and even lengths and an odd number of rows.
    #[test]
    fn split_pairs_gives_each_rows_spectrum() {
        for (count, rows) in [(33usize, 5usize), (8, 4), (1, 3)] {
            let row = |l: usize| -> Vec<f64> {
                (0..count)
                    .map(|j| ((l * 7 + j * 3) as f64 * 0.37).sin())
                    .collect()
            };
            let fft = ibri_fft::plan_f64(count, FftDirection::Forward);
            let mut pairs: Vec<Complex64> = (0..rows.div_ceil(2))
                .flat_map(|p| {
                    let (a, b) = (row(2 * p), row(2 * p + 1));
                    let second = 2 * p + 1 < rows;
                    (0..count).map(move |j| Complex64::new(a[j], if second { b[j] } else { 0.0 }))
                })
                .collect();
            fft.process(&mut pairs);
            let kept = kept_bins(count);
            let mut xs = vec![Complex64::default(); rows * kept];
            split_pairs(&pairs, count, &mut xs);
            for l in 0..rows {
                let mut want: Vec<Complex64> = row(l).into_iter().map(Complex64::from).collect();
                fft.process(&mut want);
                for k in 0..kept {
                    let got = xs[l * kept + k];
                    assert!(
                        (got - want[k]).norm() < 1e-12,
                        "{count} {l} {k}: {got} {want:?}"
                    );
                }
            }
        }
    }

    #[test]
    fn picks_the_scale_of_a_zoomed_target() {
        for preset in ["ibri-reference", "ibri-shape"] {
            let p = crate::presets::load(preset, &[]).unwrap();
            let s = ScaleFilter::scale(&p, [40.0, 40.0], [40.0, 40.0], 200, [200, 200]);
            follows(s, Axis::Scale, p.scale_step, p.scale_interp_factor);
        }
    }

    /// The padded spectrum from the kept bins against the full spectrum
    /// placed bin by bin (positive frequencies `0 ..= (count - 1) / 2` at
    /// the start, the others at the end), for odd and even counts.
    #[test]
    fn padded_spectrum_places_every_bin_of_the_full_one() {
        for (count, interp) in [(33usize, 1usize), (33, 3), (32, 1), (32, 3), (2, 2)] {
            let bins = count * interp;
            let full: Vec<Complex64> = (0..count)
                .map(|j| {
                    let k = j.min(count - j) as f64;
                    let im = if j == 0 || 2 * j == count {
                        0.0
                    } else {
                        k.cos()
                    };
                    Complex64::new(k.sin() + 2.0, if j > count / 2 { -im } else { im })
                })
                .collect();
            let mut want = vec![Complex64::default(); bins];
            for (j, &v) in full.iter().enumerate() {
                want[if j <= (count - 1) / 2 {
                    j
                } else {
                    bins - count + j
                }] = v;
            }
            let mut got = vec![Complex64::default(); bins];
            got[..kept_bins(count)].copy_from_slice(&full[..kept_bins(count)]);
            pad_spectrum(&mut got, count);
            assert_eq!(got, want, "count {count}, interp {interp}");
        }
    }

    /// An even number of scales, whose middle bin has no partner, with and
    /// without interpolation.
    #[test]
    fn picks_the_scale_with_an_even_count() {
        for interp in [1, 3] {
            let set = [
                "scale_count=32".to_string(),
                format!("scale_interp_factor={interp}"),
            ];
            let p = crate::presets::load("ibri-reference", &set).unwrap();
            let s = ScaleFilter::scale(&p, [40.0, 40.0], [40.0, 40.0], 200, [200, 200]);
            follows(s, Axis::Scale, p.scale_step, p.scale_interp_factor);
        }
    }

    #[test]
    fn picks_the_aspect_ratio_of_a_stretched_target() {
        let p = crate::presets::load("ibri-shape", &[]).unwrap();
        let s = ScaleFilter::aspect(&p, [40.0, 40.0]);
        follows(s, Axis::Aspect, p.aspect_step, p.scale_interp_factor);
    }

    #[test]
    fn constants_match_spec_17_1() {
        let p = crate::presets::load("ibri-reference", &[]).unwrap();
        let base = [32.17141588429083, 27.975144247209414];
        let s = ScaleFilter::scale(&p, [23.0, 20.0], base, 152, [540, 1024]);
        assert!((s.factor_at(0.0) - 1.6047064390987882).abs() < 1e-12);
        assert_eq!(s.factor_at(16.0), 1.0);
        assert!((s.factor_at(32.0) - 0.6231669392201139).abs() < 1e-12);
        assert!((s.window[1] - 0.009607359798384785).abs() < 1e-12 && s.window[16] == 1.0);
        assert_eq!((s.model, s.len), ([23, 20], 775));
        assert!((s.min_factor - 0.033397899914836646).abs() < 1e-12);
        assert!((s.max_factor - 16.578160770533067).abs() < 1e-9);
    }

    /// The patch cache: a second pyramid on the same frame, partly at the
    /// same sizes, and a pyramid on a new frame with the same sizes, each
    /// equal to the bit to what a filter without history samples.
    #[test]
    fn cached_patches_change_nothing_and_never_outlive_their_frame() {
        let p = crate::presets::load("ibri-reference", &[]).unwrap();
        let new = || ScaleFilter::scale(&p, [20.0, 20.0], [20.0, 20.0], 100, [200, 200]);
        let (img0, img1) = (
            textured([1.0, 1.0], 100.0, 100.0),
            textured([1.1, 1.1], 100.0, 100.0),
        );
        let f0 = Frame::packed(&img0, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
        let f1 = Frame::packed(&img1, 200, 200, ibri_proto::PixelFormat::Gray8).unwrap();
        let pos = [101.0, 101.0];
        let fresh = |f: &Frame<'_>, size: [f64; 2]| {
            let mut s = new();
            s.sample(&site(f, 7, pos), size);
            s.xs
        };
        let mut s = new();
        s.sample(&site(&f0, 0, pos), [20.0, 20.0]);
        s.sample(&site(&f0, 0, pos), [20.6, 20.6]);
        assert_eq!(s.xs, fresh(&f0, [20.6, 20.6]));
        s.sample(&site(&f1, 1, pos), [20.6, 20.6]);
        assert_eq!(s.xs, fresh(&f1, [20.6, 20.6]));
        assert_ne!(s.xs, fresh(&f0, [20.6, 20.6]));
    }
}
