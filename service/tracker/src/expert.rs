//! One correlation-filter tracker, an expert: IBRI (spec 13's per-frame
//! pipeline), or AutoTrack on the same features, sampling, transforms and
//! scale filter. A [`crate::Tracker`] runs one, or several fused.

use std::sync::Arc;
use std::time::Instant;

use ndarray::{Array2, Array3};
use rustfft::num_complex::Complex32;

use crate::autotrack::{self, SpatioTemporal};
use crate::bucketing::Buckets;
use crate::detect::{self, NewtonScratch, Peak};
use crate::feature_cache::FeatureCache;
use crate::features::{Extractor, FeatureSet};
use crate::fft::Fft2;
use crate::filter::{Admm, Crop};
use crate::history::{self, History};
use crate::loss::{Candidate, Watch};
use crate::real_dft::RealDft2;
use crate::sample::Sampler;
use crate::scale::{ScaleFilter, Site};
use crate::{
    Algorithm, ColorNames, CosineWindow, Estimate, Frame, LossHandling, Params, Rect, StageTimes,
    TrackStatus, TrackerError, MAX_BOX_FRAMES,
};

/// Side of a feature cell in pixels.
const CELL: usize = 4;

/// Half-width in cells of the window around the peak that the
/// peak-to-sidelobe ratio leaves out.
const PSR_EXCLUDE: i64 = 5;

/// Fixed sizes derived at initialisation (spec 3).
#[derive(Debug, Clone, Copy)]
struct Geometry {
    /// Target size at scale factor 1 (rows, cols).
    base: [f64; 2],
    /// Sample side in pixels after resizing.
    support: usize,
    /// Feature grid side.
    n: usize,
    /// Channels read from the frame: 3 (colour) or 1.
    channels: usize,
}

/// One correlation-filter tracker: IBRI, or AutoTrack on the same
/// machinery.
#[derive(Debug)]
pub(crate) struct Expert {
    pub(crate) params: Params,
    geometry: Geometry,
    /// Target centre (1-based row, col) and scale factor.
    pub(crate) pos: [f64; 2],
    pub(crate) csf: f64,
    initial_csf: f64,
    /// Aspect ratio (width over height) relative to the first frame's.
    aspect: f64,
    /// 1-based index of the last frame seen (u64: it also tells the scale
    /// samples of one frame from the next, so it must never stop counting).
    frame_index: u64,
    sampler: Sampler,
    extractor: Extractor,
    /// The samples' transforms, and the other ones (label, history).
    dft: RealDft2,
    fft: Fft2,
    patch: Vec<u8>,
    /// Cosine window and label spectrum, n x n.
    window: Array2<f32>,
    yhat: Array2<Complex32>,
    /// Spectrum of the latest search or training sample, with the centre
    /// and scale factor it was taken at in the current frame.
    sample: Array3<Complex32>,
    sample_at: Option<([i64; 2], f64)>,
    learner: Learner,
    /// Response spectrum and scratch, n x n.
    rf: Array2<Complex32>,
    work: Array2<Complex32>,
    /// The response map, n x n, and the displacement (cells) its refined
    /// peak points at.
    resp: Array2<f32>,
    disp: [f64; 2],
    newton: NewtonScratch,
    scale: ScaleFilter,
    /// The aspect filter, with `aspect_count > 0`.
    aspect_filter: Option<ScaleFilter>,
    watch: Watch,
}

/// The filter a tracker trains, with what it learns from
/// (`Params::algorithm`).
// One per tracker, made once: the variants' sizes do not matter.
#[allow(clippy::large_enum_variant)]
#[derive(Debug)]
enum Learner {
    Ibri(Interval),
    Autotrack(SpatioTemporal),
}

/// IBRI's learning state (spec 8, 11, 12).
#[derive(Debug)]
struct Interval {
    /// The appearance model's spectrum, channels x n x n.
    model: Array3<Complex32>,
    admm: Admm,
    /// History term, n x n.
    g: Array2<Complex32>,
    /// The response fftshifted (then masked), n x n, and its first maximum.
    shifted: Array2<f32>,
    peak: (usize, usize),
    history: History,
    buckets: Option<Buckets>,
}

impl Interval {
    /// ADMM on the current model and history term into the filter.
    fn train(&mut self, yhat: &Array2<Complex32>, p: &Params) {
        let c = self.history.c();
        self.admm
            .train(flat(&self.model), flat(yhat), flat(&self.g), c, p);
    }
}

impl Learner {
    /// The filter's spectra, channels x n x n.
    fn filter(&self) -> &[Complex32] {
        match self {
            Learner::Ibri(i) => &i.admm.q,
            Learner::Autotrack(a) => &a.filter,
        }
    }
}

/// A box's 0-based centre as (row, col), the order positions are kept in.
pub(crate) fn row_col_centre(rect: &Rect) -> [f64; 2] {
    let [x, y] = rect.centre();
    [y, x]
}

/// MATLAB's `round` (half away from zero) of a 1-based position.
pub(crate) fn round_pos(p: [f64; 2]) -> [i64; 2] {
    [p[0].round() as i64, p[1].round() as i64]
}

impl Expert {
    /// Initialises on the first frame with the initial box (frame 1 of
    /// spec 13).
    pub(crate) fn with_colornames(
        params: &Params,
        colornames: Arc<ColorNames>,
        frame: &Frame<'_>,
        init: Rect,
        cache: &mut FeatureCache,
    ) -> Result<Expert, TrackerError> {
        params.validate()?;
        if !init.is_finite() {
            return Err(TrackerError::NotFinite(init));
        }
        if init.width < 1.0 || init.height < 1.0 {
            return Err(TrackerError::TooSmall(init));
        }
        let (width, height) = (frame.width(), frame.height());
        if !init.overlaps_image(width, height) {
            return Err(TrackerError::OutsideFrame {
                rect: init,
                width,
                height,
            });
        }
        if init.width > MAX_BOX_FRAMES * width as f64
            || init.height > MAX_BOX_FRAMES * height as f64
        {
            return Err(TrackerError::TooLarge {
                rect: init,
                width,
                height,
            });
        }
        let colour = frame.is_colour();
        let set = params.feature_set(colour);
        let colornames = set.colornames.then_some(colornames);
        let p = params.clone();

        // Spec 3: derived quantities.
        let [x1, y1, ..] = init.to_one_based();
        let autotrack = p.algorithm == Algorithm::Autotrack;
        let (target, pos) = if autotrack {
            // AutoTrack keeps whole pixels: the size's floor, and the centre
            // at the floor of half the size from the corner.
            let (h, w) = (init.height, init.width);
            let pos = [
                (y1 + (h / 2.0).floor()).floor(),
                (x1 + (w / 2.0).floor()).floor(),
            ];
            ([h.floor(), w.floor()], pos)
        } else {
            let t = [init.height, init.width];
            (t, [y1 + (t[0] - 1.0) / 2.0, x1 + (t[1] - 1.0) / 2.0])
        };
        let area = (p.search_area_scale * target[0]) * (p.search_area_scale * target[1]);
        let csf = if area > p.max_image_sample_size {
            (area / p.max_image_sample_size).sqrt()
        } else if area < p.min_image_sample_size {
            (area / p.min_image_sample_size).sqrt()
        } else {
            1.0
        };
        let base = [target[0] / csf, target[1] / csf];
        let side = ((p.search_area_scale * base[0]) * (p.search_area_scale * base[1])).sqrt();
        let support = ((side / CELL as f64).round() as usize).max(1) * CELL;
        let n = support / CELL;
        let geometry = Geometry {
            base,
            support,
            n,
            channels: if colour { 3 } else { 1 },
        };
        let cells = [
            (base[0] / CELL as f64).floor(),
            (base[1] / CELL as f64).floor(),
        ];
        let crop = Crop::centred(n, cells[0] as usize, cells[1] as usize);
        let sigma = (cells[0] * cells[1]).sqrt() * p.output_sigma_factor;

        // Spec 7: cosine window and Gaussian label.
        let tau = 2.0 * std::f64::consts::PI;
        let hann: Vec<f64> = match p.cosine_window {
            CosineWindow::Hann => (0..n)
                .map(|k| 0.5 * (1.0 - (tau * k as f64 / (n as f64 - 1.0)).cos()))
                .collect(),
            CosineWindow::HannInterior => (1..=n)
                .map(|k| 0.5 * (1.0 - (tau * k as f64 / (n as f64 + 1.0)).cos()))
                .collect(),
        };
        let window = Array2::from_shape_fn((n, n), |(r, c)| (hann[r] * hann[c]) as f32);
        let mut fft = Fft2::new(n);
        let mut yhat = Array2::from_shape_fn((n, n), |(r, c)| {
            let (r, c) = (
                detect::signed_index(r, n) as f64,
                detect::signed_index(c, n) as f64,
            );
            // Sigma 0 (a target under one cell) would divide by zero: a
            // delta label is its limit.
            let v = if sigma > 0.0 {
                (-0.5 * (r * r + c * c) / (sigma * sigma)).exp()
            } else {
                (r == 0.0 && c == 0.0) as u8 as f64
            };
            Complex32::new(v as f32, 0.0)
        });
        fft.forward(flat_mut(&mut yhat));

        let extractor = Extractor::new(set, colornames);
        let d = extractor.channels();
        let z = Complex32::default();
        let learner = if autotrack {
            Learner::Autotrack(SpatioTemporal::new(n, d, crop, flat(&yhat), &p))
        } else {
            let gammas: Vec<f64> = p.history_gammas().collect();
            Learner::Ibri(Interval {
                model: Array3::from_elem((d, n, n), z),
                admm: Admm::new(n, d, crop),
                g: Array2::from_elem((n, n), z),
                shifted: Array2::zeros((n, n)),
                peak: (0, 0),
                history: History::new(n, gammas, p.history_shift, p.history_term),
                buckets: p.bucketing.then(|| {
                    Buckets::new(n, p.bucket_count, p.disruptor_threshold, p.disruptor_factor)
                }),
            })
        };
        let scale = ScaleFilter::scale(&p, target, base, support, [frame.height(), frame.width()]);
        let aspect_filter = (p.aspect_count > 0).then(|| ScaleFilter::aspect(&p, target));
        // The search and training patches never exceed the largest scale
        // factor's: reserved now, so that a growing target does not make the
        // per-frame path allocate.
        let mut sampler = Sampler::default();
        let widest = (support as f64 * scale.max_factor.min(1e4)).ceil() as usize + 2;
        sampler.reserve([widest, widest], [support, support], geometry.channels);
        let mut tracker = Expert {
            geometry,
            pos,
            csf,
            initial_csf: csf,
            aspect: 1.0,
            frame_index: 1,
            sampler,
            extractor,
            dft: RealDft2::new(n),
            fft,
            patch: Vec::new(),
            window,
            yhat,
            sample: Array3::from_elem((d, n, n), z),
            sample_at: None,
            learner,
            rf: Array2::from_elem((n, n), z),
            work: Array2::from_elem((n, n), z),
            resp: Array2::zeros((n, n)),
            disp: [0.0; 2],
            newton: NewtonScratch::default(),
            scale,
            aspect_filter,
            watch: Watch::new(&p),
            params: p,
        };
        cache.start_frame();
        tracker.initialise(frame, cache);
        Ok(tracker)
    }

    fn initialise(&mut self, frame: &Frame<'_>, cache: &mut FeatureCache) {
        // Steps 2-3: training sample, model, filter with G = 0.
        self.take_sample(
            frame,
            cache,
            round_pos(self.pos),
            self.csf,
            &mut StageTimes::default(),
        );
        let x = flat(&self.sample);
        match &mut self.learner {
            Learner::Ibri(i) => {
                i.model.assign(&self.sample);
                i.g.fill(Complex32::default());
                i.train(&self.yhat, &self.params);
                // Step 4: the filter's response on its own training sample
                // (the model is that sample in frame 1).
                let n = self.geometry.n;
                let resp = flat_mut(&mut self.resp);
                let (rf, work) = (flat_mut(&mut self.rf), flat_mut(&mut self.work));
                detect::response(&i.admm.q, x, n, &mut self.fft, rf, work, resp);
                history::fftshift(resp, flat_mut(&mut i.shifted), n);
                let q = detect::first_max(flat(&i.shifted), n);
                i.history.start(flat(&i.shifted), q);
            }
            Learner::Autotrack(a) => a.train(x, &self.params, true),
        }
        // Step 5: scale model (and the aspect model).
        let size = self.size(self.csf, self.aspect);
        let at = self.site(frame);
        self.scale.sample(&at, size);
        self.scale.learn(1.0);
        if let Some(a) = &mut self.aspect_filter {
            a.sample(&at, size);
            a.learn(1.0);
        }
    }

    /// Where the scale and aspect samples of this frame are taken: the
    /// target's current centre.
    fn site<'a, 'f>(&self, frame: &'a Frame<'f>) -> Site<'a, 'f> {
        Site {
            frame,
            frame_index: self.frame_index,
            pos: self.pos,
            channels: self.geometry.channels,
        }
    }

    /// Target size (rows, cols) in pixels at scale factor `csf` and
    /// relative aspect ratio `aspect`.
    fn size(&self, csf: f64, aspect: f64) -> [f64; 2] {
        let base = self.geometry.base;
        // At aspect 1, r is exactly 1: the paper's base * csf to the bit.
        let r = aspect.sqrt();
        [base[0] * csf / r, base[1] * csf * r]
    }

    /// Features of the patch centred at `centre` for scale factor `csf`,
    /// windowed and transformed, into `self.sample`.
    fn take_sample(
        &mut self,
        frame: &Frame<'_>,
        cache: &mut FeatureCache,
        centre: [i64; 2],
        csf: f64,
        times: &mut StageTimes,
    ) {
        if self.sample_at == Some((centre, csf)) {
            return;
        }
        let clock = Instant::now();
        let g = self.geometry;
        // Spec 5.1: a raw side that rounds to 0 becomes 2.
        let raw = match (g.support as f64 * csf).round() as usize {
            0 => 2,
            side => side,
        };
        let (sampler, extractor, patch) = (&mut self.sampler, &mut self.extractor, &mut self.patch);
        let len = extractor.channels() * g.n * g.n;
        let features = cache.get_or_compute((centre, raw), len, |maps| {
            let support = [g.support, g.support];
            sampler.sample(frame, centre, [raw, raw], support, g.channels, patch);
            extractor.compute(patch, g.support, g.channels, maps);
        });
        times.features += clock.elapsed();
        let clock = Instant::now();
        // Features are real: two channels per call.
        let t = g.n * g.n;
        let features = features.chunks(2 * t);
        for (pair, out) in features.zip(flat_mut(&mut self.sample).chunks_mut(2 * t)) {
            let (a, b) = pair.split_at(t.min(pair.len()));
            // A lone last channel goes in both places; only the first is kept.
            let b = if b.is_empty() { a } else { b };
            self.dft.forward_pair((a, b), flat(&self.window), out);
        }
        self.sample_at = Some((centre, csf));
        times.fft += clock.elapsed();
    }

    /// The current box.
    pub(crate) fn rect(&self) -> Rect {
        self.box_at(self.pos, self.csf)
    }

    /// Whether this is AutoTrack (whole pixels, shifted samples).
    fn autotrack(&self) -> bool {
        matches!(self.learner, Learner::Autotrack(_))
    }

    /// Moves the target's centre onto `rect`'s, the inverse of
    /// [`Self::box_at`] (whole pixels for AutoTrack).
    pub(crate) fn recentre(&mut self, rect: &Rect) {
        self.pos = self.centre_of(rect);
    }

    /// Moves the target onto `rect` at scale factor `csf`, sampling the
    /// whole pixel IBRI's position rounds to (AutoTrack's own convention
    /// puts a box's centre half a pixel further up and left), so that
    /// experts that follow one box take the same search sample.
    pub(crate) fn follow(&mut self, rect: &Rect, csf: f64) {
        let centre = row_col_centre(rect).map(|c| c + 0.5);
        self.pos = match self.learner {
            Learner::Ibri(_) => centre,
            Learner::Autotrack(_) => centre.map(f64::round),
        };
        self.csf = csf.clamp(self.scale.min_factor, self.scale.max_factor);
    }

    /// What decides this expert's feature maps besides where it samples:
    /// experts equal in it can share a [`FeatureCache`].
    pub(crate) fn extraction(&self) -> (usize, usize, FeatureSet) {
        let g = self.geometry;
        let colour = g.channels == 3;
        (g.support, g.channels, self.params.feature_set(colour))
    }

    /// The position (1-based row, col) whose box is centred on `rect`'s.
    fn centre_of(&self, rect: &Rect) -> [f64; 2] {
        let centre = row_col_centre(rect);
        match self.learner {
            Learner::Ibri(_) => centre.map(|c| c + 0.5),
            Learner::Autotrack(_) => centre.map(|c| (c + 1.0).round()),
        }
    }

    /// The peak-to-sidelobe ratio of this expert's filter on a search
    /// sample centred on `rect` in `frame` (after this frame's update: it
    /// changes nothing the next update reads).
    pub(crate) fn probe(
        &mut self,
        frame: &Frame<'_>,
        cache: &mut FeatureCache,
        rect: &Rect,
        times: &mut StageTimes,
    ) -> f32 {
        let at = round_pos(self.centre_of(rect));
        self.detect_at(frame, cache, at, self.csf, times).psr
    }

    /// The box of the current aspect ratio centred at `pos` (1-based row,
    /// col) for scale factor `csf`.
    fn box_at(&self, pos: [f64; 2], csf: f64) -> Rect {
        let size = self.size(csf, self.aspect);
        if self.autotrack() {
            // AutoTrack reports whole-pixel sizes, the corner half of them
            // from the centre; at least a pixel (a 1 px side shrunk by the
            // scale filter would round to an empty box).
            let [h, w] = size.map(|v| v.round().max(1.0));
            Rect {
                x: pos[1] - w / 2.0 - 1.0,
                y: pos[0] - h / 2.0 - 1.0,
                width: w,
                height: h,
            }
        } else {
            Rect {
                x: pos[1] - (size[1] - 1.0) / 2.0 - 1.0,
                y: pos[0] - (size[0] - 1.0) / 2.0 - 1.0,
                width: size[1],
                height: size[0],
            }
        }
    }

    /// IBRI's learning state (the checkpoints' view).
    #[cfg(test)]
    fn interval(&self) -> &Interval {
        match &self.learner {
            Learner::Ibri(i) => i,
            Learner::Autotrack(_) => panic!("not an IBRI tracker"),
        }
    }

    /// Evaluates the filter on the sample centred at `centre` for scale
    /// factor `csf`: response, refined peak, the position it points at.
    fn detect_at(
        &mut self,
        frame: &Frame<'_>,
        cache: &mut FeatureCache,
        centre: [i64; 2],
        csf: f64,
        times: &mut StageTimes,
    ) -> Candidate {
        self.take_sample(frame, cache, centre, csf, times);
        let clock = Instant::now();
        let n = self.geometry.n;
        let (rf, work) = (flat_mut(&mut self.rf), flat_mut(&mut self.work));
        let (q, z) = (self.learner.filter(), flat(&self.sample));
        detect::response(q, z, n, &mut self.fft, rf, work, flat_mut(&mut self.resp));
        let peak: Peak = detect::refine_peak(
            flat(&self.rf),
            flat(&self.resp),
            n,
            self.params.newton_iterations,
            &mut self.newton,
        );
        let step = CELL as f64 * csf;
        let offset = peak.disp.map(|d| d * step);
        // AutoTrack moves by whole pixels.
        let offset = if self.autotrack() {
            offset.map(f64::round)
        } else {
            offset
        };
        let pos = [centre[0] as f64 + offset[0], centre[1] as f64 + offset[1]];
        self.disp = peak.disp;
        let b = self.box_at(pos, csf);
        let found = Candidate {
            pos,
            peak: peak.max,
            psr: psr(&self.resp, n, peak.index),
            in_view: b.inside_image(frame.width(), frame.height()),
        };
        times.detection += clock.elapsed();
        found
    }

    /// Searches for a lost target around the prediction `around` with the
    /// frozen filter: up to `redetect_windows` windows inside the image; the
    /// one of the highest peak-to-sidelobe ratio if it passes the recovery
    /// thresholds (the peak alone does not tell clutter from the target: a
    /// clutter window's peak is as high as the target's as often as not),
    /// and the number of windows evaluated.
    fn search(
        &mut self,
        frame: &Frame<'_>,
        cache: &mut FeatureCache,
        around: [f64; 2],
        times: &mut StageTimes,
    ) -> (Option<Candidate>, usize) {
        let step = self.params.redetect_spacing * self.geometry.support as f64 * self.csf;
        let (rows, cols) = (frame.height() as f64, frame.width() as f64);
        let mut best: Option<Candidate> = None;
        let total = self.watch.windows(&self.params);
        let (mut evaluated, mut tried) = (0, 0);
        while evaluated < self.params.redetect_windows && tried < total {
            tried += 1;
            let o = self.watch.next_window(&self.params);
            let at = [
                around[0] + o[0] as f64 * step,
                around[1] + o[1] as f64 * step,
            ];
            if !(1.0..=rows).contains(&at[0]) || !(1.0..=cols).contains(&at[1]) {
                continue;
            }
            evaluated += 1;
            let c = self.detect_at(frame, cache, round_pos(at), self.csf, times);
            if best.is_none_or(|b| c.psr > b.psr) {
                best = Some(c);
            }
        }
        let found = best.filter(|c| self.watch.recovers(&self.params, c));
        (found, evaluated)
    }

    /// Tracks the target into the next frame (frame k >= 2 of spec 13).
    /// `cache` holds the features of this frame's samples so far.
    pub(crate) fn update(&mut self, frame: &Frame<'_>, cache: &mut FeatureCache) -> Estimate {
        self.frame_index = self.frame_index.saturating_add(1);
        let n = self.geometry.n;
        let mut times = StageTimes::default();

        // Steps 2-3: search sample at the previous position and scale,
        // response, peak, the position it points at.
        self.sample_at = None;
        let prev_csf = self.csf;
        let from = self.pos;
        let centre = round_pos(from);
        let mut found = self.detect_at(frame, cache, centre, prev_csf, &mut times);

        // What the learner takes from the response. IBRI's steps 5-6 (they
        // depend on the response only, so they may come before the scale
        // step): bucketing of the shifted response, and the peak the
        // history is aligned to. AutoTrack's: the response's variation.
        let clock = Instant::now();
        match &mut self.learner {
            Learner::Ibri(i) => {
                history::fftshift(flat(&self.resp), flat_mut(&mut i.shifted), n);
                if let Some(b) = &mut i.buckets {
                    b.apply(flat_mut(&mut i.shifted));
                }
                i.peak = detect::first_max(flat(&i.shifted), n);
            }
            Learner::Autotrack(a) => a.observe(flat(&self.resp), self.disp, &self.params),
        }
        times.detection += clock.elapsed();

        // Loss detection: the judgement is reported; with `adapt` it also
        // sets how much is learnt, and a lost target is searched for.
        let adapt = self.params.loss_handling == LossHandling::Adapt;
        let was_lost = self.watch.status() == TrackStatus::Lost;
        let mut status = self.watch.judge(&self.params, &found);
        let mut searched = 0;
        if adapt && status == TrackStatus::Lost {
            let predicted = self.watch.predict(from, frame.height(), frame.width());
            let (recovered, evaluated) = self.search(frame, cache, predicted, &mut times);
            searched = evaluated;
            match recovered {
                Some(c) => {
                    found = c;
                    status = TrackStatus::Tracking;
                }
                None => found.pos = predicted,
            }
        }
        // Numbers gone bad (a degenerate frame or model): nothing is learnt
        // and the box stays where it was.
        let finite = found.peak.is_finite() && found.pos.iter().all(|v| v.is_finite());
        if finite {
            self.pos = found.pos;
            self.watch.record(&self.params, status, from, &found);
        } else {
            status = TrackStatus::Lost;
            found.psr = 0.0;
        }
        // Not learnt with `adapt`: lost frames, and the frame a lost target
        // is found again on (its sample may be a near miss).
        let learning = match adapt {
            _ if !finite => 0.0,
            false => 1.0,
            true if was_lost => 0.0,
            true => Watch::learning(&self.params, status),
        };
        if learning > 0.0 {
            let before = (self.csf, self.aspect);
            self.learn(frame, cache, prev_csf, centre, learning, &mut times);
            if !(self.csf.is_finite() && self.aspect.is_finite()) {
                (self.csf, self.aspect) = before;
                status = TrackStatus::Lost;
            }
        }
        let rect = self.rect();
        if !rect.overlaps_image(frame.width(), frame.height()) {
            status = TrackStatus::Lost;
        }

        Estimate {
            rect,
            status,
            peak: found.peak as f32,
            confidence: found.psr,
            scale: self.csf / self.initial_csf,
            searched,
            times,
        }
    }

    /// Steps 4 and 7-10 at the new position: scale, model, filter, history
    /// and scale model. `centre` is where the search sample was taken; the
    /// learning rates are the paper's times `learning`.
    fn learn(
        &mut self,
        frame: &Frame<'_>,
        cache: &mut FeatureCache,
        prev_csf: f64,
        centre: [i64; 2],
        learning: f64,
        times: &mut StageTimes,
    ) {
        // Step 4: scale at the new position with the previous scale factor,
        // then the aspect ratio at the new scale.
        let clock = Instant::now();
        let at = self.site(frame);
        let prev_aspect = self.aspect;
        self.scale.sample(&at, self.size(prev_csf, prev_aspect));
        self.csf =
            (prev_csf * self.scale.detect()).clamp(self.scale.min_factor, self.scale.max_factor);
        let size = self.size(self.csf, prev_aspect);
        if let Some(a) = &mut self.aspect_filter {
            a.sample(&at, size);
            let limit = self.params.aspect_limit;
            self.aspect =
                (prev_aspect * a.detect().powf(self.params.aspect_rate)).clamp(1.0 / limit, limit);
        }
        times.scale += clock.elapsed();

        // Step 7: training sample (IBRI samples the new position).
        if let Learner::Ibri(_) = self.learner {
            self.take_sample(frame, cache, round_pos(self.pos), self.csf, times);
        }
        let clock = Instant::now();
        match &mut self.learner {
            Learner::Ibri(i) => {
                // Model update, ADMM with the interval term (steps 8-9),
                // then the history push.
                i.history.align(i.peak);
                let eta = (self.params.learning_rate_at(self.frame_index) * learning) as f32;
                i.model
                    .zip_mut_with(&self.sample, |m, x| *m = *m * (1.0 - eta) + x * eta);
                i.history.term(flat_mut(&mut i.g), &mut self.fft);
                i.train(&self.yhat, &self.params);
                i.history.push(flat(&i.shifted), i.peak);
            }
            Learner::Autotrack(a) => {
                // AutoTrack trains on the search sample moved onto the new
                // position (in the Fourier domain, over the new scale's
                // patch side, as its code does) instead of sampling again.
                let side = self.csf * self.geometry.support as f64;
                let tau = 2.0 * std::f64::consts::PI;
                let moved = [
                    tau * (self.pos[0] - centre[0] as f64) / side,
                    tau * (self.pos[1] - centre[1] as f64) / side,
                ];
                let sample = flat_mut(&mut self.sample);
                autotrack::shift_spectra(sample, self.geometry.n, moved, &mut a.phases);
                self.sample_at = None;
                if a.learn {
                    a.train(flat(&self.sample), &self.params, false);
                }
            }
        }
        times.training += clock.elapsed();

        // Step 10: scale (and aspect) model update at the new size; a
        // detection sample is reused when it was taken at that size.
        // AutoTrack moves the detection sample's columns by the detected
        // scale change and samples only the ones that come in.
        let clock = Instant::now();
        let rate = self.params.scale_learning_rate * learning;
        let size = self.size(self.csf, self.aspect);
        let shift = self.scale.best_offset();
        match self.learner {
            Learner::Autotrack(_) if self.aspect == prev_aspect => {
                if shift != 0 {
                    let before = self.size(prev_csf, prev_aspect);
                    self.scale.sample_shifted(&at, before, size, shift);
                }
            }
            _ => {
                if self.csf != prev_csf || self.aspect != prev_aspect {
                    self.scale.sample(&at, size);
                }
            }
        }
        self.scale.learn(rate);
        if let Some(a) = &mut self.aspect_filter {
            if self.aspect != prev_aspect {
                a.sample(&at, size);
            }
            a.learn(rate);
        }
        times.scale += clock.elapsed();
    }
}

/// The elements of an array in standard (row-major) layout, as the
/// slice-based inner loops take them.
fn flat<A, D: ndarray::Dimension>(a: &ndarray::Array<A, D>) -> &[A] {
    a.as_slice().expect("tracker arrays are in standard layout")
}

fn flat_mut<A, D: ndarray::Dimension>(a: &mut ndarray::Array<A, D>) -> &mut [A] {
    a.as_slice_mut()
        .expect("tracker arrays are in standard layout")
}

/// Peak-to-sidelobe ratio of `resp` around its integer peak `at`.
fn psr(resp: &Array2<f32>, n: usize, at: (usize, usize)) -> f32 {
    let n_i = n as i64;
    let near = |i: usize, c: usize| {
        let d = (i as i64 - c as i64).rem_euclid(n_i);
        d.min(n_i - d) <= PSR_EXCLUDE
    };
    let (mut s, mut s2, mut k) = (0.0f64, 0.0f64, 0usize);
    for r in 0..n {
        for c in 0..n {
            if near(r, at.0) && near(c, at.1) {
                continue;
            }
            let v = resp[[r, c]] as f64;
            s += v;
            s2 += v * v;
            k += 1;
        }
    }
    if k < 2 {
        return 0.0;
    }
    let mean = s / k as f64;
    let std = (s2 / k as f64 - mean * mean).max(0.0).sqrt();
    let peak = resp[[at.0, at.1]] as f64;
    if std > 0.0 {
        ((peak - mean) / std) as f32
    } else {
        0.0
    }
}

#[cfg(test)]
mod checkpoints;

#[cfg(test)]
mod tests {
    use super::*;
    use crate::PixelFormat;

    impl Expert {
        pub(crate) fn new(
            params: &Params,
            frame: &Frame<'_>,
            init: Rect,
        ) -> Result<Expert, TrackerError> {
            let cache = &mut FeatureCache::default();
            Expert::with_colornames(params, ColorNames::builtin(), frame, init, cache)
        }

        /// [`Expert::update`] with features of its own.
        pub(crate) fn track(&mut self, frame: &Frame<'_>) -> Estimate {
            self.update(frame, &mut FeatureCache::default())
        }
    }

    fn params() -> Params {
        crate::presets::load("ibri-reference", &[]).unwrap()
    }

    fn rect(x: f64, y: f64, w: f64, h: f64) -> Rect {
        Rect {
            x,
            y,
            width: w,
            height: h,
        }
    }

    #[test]
    fn bad_numbers_are_lost_and_leave_the_box_where_it_was() {
        let img: Vec<u8> = (0..100 * 80).map(|i| (i * 7 % 251) as u8).collect();
        let f = Frame::packed(&img, 100, 80, PixelFormat::Gray8).unwrap();
        let mut t = Expert::new(&params(), &f, rect(40.0, 30.0, 12.0, 10.0)).unwrap();
        t.track(&f);
        let before = t.rect();
        t.window.fill(f32::NAN);
        for _ in 0..3 {
            let e = t.track(&f);
            assert_eq!((e.status, e.rect), (TrackStatus::Lost, before));
        }
    }

    #[test]
    fn a_box_that_leaves_the_image_is_lost() {
        let img: Vec<u8> = (0..100 * 80).map(|i| (i * 7 % 251) as u8).collect();
        let f = Frame::packed(&img, 100, 80, PixelFormat::Gray8).unwrap();
        let mut t = Expert::new(&params(), &f, rect(40.0, 30.0, 12.0, 10.0)).unwrap();
        t.pos = [-40.0, -40.0];
        assert_eq!(t.track(&f).status, TrackStatus::Lost);
    }

    #[test]
    fn grayscale_input_uses_32_channels_and_needs_no_table() {
        let img: Vec<u8> = (0..100 * 80).map(|i| (i * 7 % 251) as u8).collect();
        let f = Frame::packed(&img, 100, 80, PixelFormat::Gray8).unwrap();
        let t = Expert::new(&params(), &f, rect(40.0, 30.0, 12.0, 10.0)).unwrap();
        assert_eq!(t.extractor.channels(), 32);
        // An RGB frame whose red equals green is grayscale too (spec 4).
        let rgb: Vec<u8> = img.iter().flat_map(|&v| [v, v, 255 - v]).collect();
        let f = Frame::packed(&rgb, 100, 80, PixelFormat::Rgb8).unwrap();
        assert_eq!(
            Expert::new(&params(), &f, rect(40.0, 30.0, 12.0, 10.0))
                .unwrap()
                .extractor
                .channels(),
            32
        );
    }

    #[test]
    fn colour_input_uses_the_built_in_table_unless_the_preset_leaves_it_out() {
        let rgb: Vec<u8> = (0..100 * 80 * 3).map(|i| (i * 13 % 253) as u8).collect();
        let f = Frame::packed(&rgb, 100, 80, PixelFormat::Rgb8).unwrap();
        let t = Expert::new(&params(), &f, rect(40.0, 30.0, 12.0, 10.0)).unwrap();
        assert_eq!(t.extractor.channels(), 42);
        let mut no_cn = params();
        no_cn.feature_colornames = false;
        assert_eq!(
            Expert::new(&no_cn, &f, rect(40.0, 30.0, 12.0, 10.0))
                .unwrap()
                .extractor
                .channels(),
            32
        );
    }

    #[test]
    fn a_target_lost_in_a_corner_is_searched_with_the_whole_budget_inside_the_image() {
        // A textured target in the top-left corner, then a blank scene: the
        // target is lost where most ring windows fall outside the image.
        let (w, h) = (320, 240);
        let scene: Vec<u8> = (0..w * h)
            .map(|i| {
                let (x, y) = (i % w, i / w);
                if x < 40 && y < 40 {
                    ((x * 37 + y * 91) % 251) as u8
                } else {
                    128
                }
            })
            .collect();
        let blank = vec![128u8; w * h];
        let mut p = params();
        p.loss_handling = LossHandling::Adapt;
        let first = Frame::packed(&scene, w, h, PixelFormat::Gray8).unwrap();
        let mut t = Expert::new(&p, &first, rect(2.0, 2.0, 30.0, 30.0)).unwrap();
        // The target's history fills before it vanishes.
        for _ in 0..p.loss_warmup_frames {
            t.track(&first);
        }
        let blank = Frame::packed(&blank, w, h, PixelFormat::Gray8).unwrap();
        let estimates: Vec<Estimate> = (0..30).map(|_| t.track(&blank)).collect();
        let lost: Vec<&Estimate> = estimates
            .iter()
            .filter(|e| e.status == TrackStatus::Lost)
            .collect();
        assert!(lost.len() >= 20, "{} of 30 frames lost", lost.len());
        for e in &estimates {
            assert!(e.searched <= p.redetect_windows, "{e:?}");
            if e.status != TrackStatus::Lost {
                assert_eq!(e.searched, 0, "{e:?}");
            }
        }
        // Once the rings reach past the corner's first three windows, every
        // lost frame evaluates the whole budget inside the image.
        let late = &lost[lost.len() - 10..];
        assert!(
            late.iter().all(|e| e.searched == p.redetect_windows),
            "{:?}",
            late.iter().map(|e| e.searched).collect::<Vec<_>>()
        );
    }

    #[test]
    fn bad_initial_boxes_are_rejected() {
        let img = vec![100u8; 100 * 80];
        let f = Frame::packed(&img, 100, 80, PixelFormat::Gray8).unwrap();
        let p = params();
        let err = |r: Rect| Expert::new(&p, &f, r).unwrap_err();
        assert!(matches!(
            err(rect(f64::NAN, 1.0, 5.0, 5.0)),
            TrackerError::NotFinite(_)
        ));
        assert!(matches!(
            err(rect(1.0, 1.0, f64::INFINITY, 5.0)),
            TrackerError::NotFinite(_)
        ));
        assert!(matches!(
            err(rect(1.0, 1.0, 0.5, 5.0)),
            TrackerError::TooSmall(_)
        ));
        assert!(matches!(
            err(rect(1.0, 1.0, 5.0, -3.0)),
            TrackerError::TooSmall(_)
        ));
        assert!(matches!(
            err(rect(100.0, 10.0, 5.0, 5.0)),
            TrackerError::OutsideFrame { .. }
        ));
        assert!(matches!(
            err(rect(-10.0, 10.0, 5.0, 5.0)),
            TrackerError::OutsideFrame { .. }
        ));
        // Partly outside is fine, and so are tiny and very elongated boxes (spec 14).
        for r in [
            rect(-2.0, -2.0, 5.0, 5.0),
            rect(10.0, 10.0, 1.0, 1.0),
            rect(5.0, 40.0, 90.0, 1.0),
        ] {
            let mut t = Expert::new(&p, &f, r).unwrap();
            assert!(t.track(&f).rect.is_finite(), "{r:?}");
        }
    }
}
