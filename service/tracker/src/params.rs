//! Tracker parameters. Every number the algorithm uses is a field here, and
//! the named presets in `presets/` are data, loaded from TOML.

use std::ops::Bound::{self, Excluded, Included, Unbounded};
use std::ops::RangeBounds;

use serde::{Deserialize, Serialize};
use thiserror::Error;

use super::features::FeatureSet;

/// How the stored response maps enter the g-step (spec 8.3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HistoryTerm {
    /// The authors' code: the spatial (fftshifted) maps used as if they were
    /// spectra, without the label's 1/T.
    Spatial,
    /// The paper's eq. (11): maps moved back to the origin, transformed and
    /// scaled like the label.
    Spectrum,
}

/// How stored maps are moved onto the current peak (spec 12).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HistoryShift {
    /// The authors' code: the recorded peak is never updated, so a map's
    /// shifts accumulate while it stays in the history.
    Accumulate,
    /// The paper: each map is moved once onto the current peak.
    ToPeak,
}

/// What the tracker does when it judges the target uncertain or lost.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LossHandling {
    /// Status and confidence are reported; tracking is the paper's.
    Report,
    /// Learning slows while uncertain and stops while lost; a lost target's
    /// box holds a constant-velocity prediction and the frozen filter
    /// searches around it.
    Adapt,
}

/// Which correlation filter is trained, and how it follows the target.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// IBRI (spec 13): an averaged appearance model, a filter cropped to the
    /// target and the interval term over past responses.
    Ibri,
    /// AutoTrack (Li et al., CVPR 2020, docs/autotrack.md): the current
    /// sample only, a spatial weight and a temporal term to the previous
    /// filter, both refined from the response's variation.
    Autotrack,
    /// Several of these (`experts`) on every frame, and a per-frame choice
    /// of whose box to report (docs/fusion.md).
    Fused,
}

/// The cosine window over the feature grid.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum CosineWindow {
    /// Symmetric Hann of length n, zero at both ends (spec 7).
    Hann,
    /// Hann of length n + 2 without its two zero ends (AutoTrack, STRCF).
    HannInterior,
}

/// Parameters of the IBRI tracker (spec 2). Field names are the keys of the
/// preset files and of `--set key=value`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Params {
    /// The filter and its per-frame pipeline.
    pub algorithm: Algorithm,

    /// Grayscale feature channel (1 channel).
    pub feature_gray: bool,
    /// fHOG feature channels (31 channels).
    pub feature_hog: bool,
    /// Color Names feature channels (10 channels; colour input only).
    pub feature_colornames: bool,

    /// Search area side as a multiple of the target side.
    pub search_area_scale: f64,
    /// Smallest search area in pixels^2 (smaller ones are upsampled).
    pub min_image_sample_size: f64,
    /// Largest search area in pixels^2 (larger ones are downsampled).
    pub max_image_sample_size: f64,
    /// Label sigma as a fraction of the target size in cells.
    pub output_sigma_factor: f64,
    /// Window applied to every feature channel before its DFT.
    pub cosine_window: CosineWindow,

    /// Model learning rate from frame `learning_rate_early_frames + 1` on.
    pub learning_rate: f64,
    /// Model learning rate in frames 2..=`learning_rate_early_frames`.
    pub learning_rate_early: f64,
    /// Last frame (1-based) that uses `learning_rate_early`; 0 for none.
    pub learning_rate_early_frames: u32,

    /// ADMM iterations per frame.
    pub admm_iterations: u32,
    /// Initial ADMM penalty mu (reset every frame).
    pub admm_mu0: f64,
    /// Growth factor of mu per iteration.
    pub admm_beta: f64,
    /// Largest mu.
    pub admm_mu_max: f64,
    /// Filter regularisation lambda of the w-step.
    pub admm_lambda: f64,

    /// AutoTrack: reference temporal penalty (zeta); the first update
    /// learns with it, later ones with it lowered by the response's
    /// global variation.
    pub temporal_reference: f64,
    /// AutoTrack: sensitivity of the temporal penalty to the global
    /// variation (nu).
    pub temporal_nu: f64,
    /// AutoTrack: step size of the penalty's ADMM subproblem (epsilon).
    pub temporal_epsilon: f64,
    /// AutoTrack: a frame whose global response variation reaches this is
    /// not learnt (phi, the code's occlusion test).
    pub variation_threshold: f64,
    /// AutoTrack: scale of the spatial weight inside the target, from the
    /// local response variation (delta).
    pub spatial_delta: f64,
    /// AutoTrack: spatial weight outside the target.
    pub spatial_weight_max: f64,
    /// AutoTrack: spatial weight inside the target on the first two frames.
    pub spatial_weight_min: f64,

    /// Fused: the experts (2 to [`MAX_EXPERTS`]), as presets of single
    /// trackers (built-in names or `.toml` files); the first is the one a
    /// tie goes to.
    pub experts: Vec<String>,
    /// Fused: `key=value` overrides applied to every expert's preset. A
    /// single tracker's parameter set on a fused preset (by `--set`, or by
    /// a preset file on a base) lands here, since the fused tracker itself
    /// reads only `experts` and the `fusion_` parameters.
    pub expert_overrides: Vec<String>,
    /// Fused: rate of the running mean of each expert's peak-to-sidelobe
    /// ratio, its response quality's baseline.
    pub fusion_rate: f64,
    /// Fused: experts whose boxes overlap by less than this IoU disagree,
    /// and the ones not chosen are moved onto the chosen box.
    pub fusion_agree_iou: f64,
    /// Fused: weight of the distance from the fused track's
    /// constant-velocity prediction, in target sizes, against the log
    /// quality ratio.
    pub fusion_motion_weight: f64,
    /// Fused: what an expert's score is lowered by while its loss detector
    /// judges it uncertain.
    pub fusion_status_weight: f64,
    /// Fused: where the boxes part, weight of the log quality ratio of the
    /// other experts' filters evaluated on an expert's box.
    pub fusion_cross_weight: f64,
    /// Fused: what the first expert's score is raised by.
    pub fusion_bias: f64,
    /// Fused: while every two experts' boxes agree (overlap by at least
    /// `fusion_agree_iou`), the first expert's box is reported; the scores
    /// decide only where they part.
    pub fusion_hold_agreed: bool,
    /// Fused: every expert continues from the reported box's centre and
    /// scale on every frame (not only when it parts), so that all take the
    /// same search sample and compute its features once.
    pub fusion_follow: bool,

    /// Interval length F: how many past response maps are kept.
    pub history_length: usize,
    /// Frame weight base: map f (1 = newest) has weight `base^f`.
    pub history_gamma_base: f64,
    /// How stored maps enter training.
    pub history_term: HistoryTerm,
    /// How stored maps follow the current peak.
    pub history_shift: HistoryShift,

    /// Disruptor-aware bucketing of the response maps (spec 11).
    pub bucketing: bool,
    /// Buckets per side (alpha).
    pub bucket_count: usize,
    /// Disruptor threshold pi, relative to the global maximum.
    pub disruptor_threshold: f64,
    /// Disruptor factor delta.
    pub disruptor_factor: f64,

    /// Newton iterations of the sub-cell peak refinement.
    pub newton_iterations: u32,

    /// Number of scales of the scale filter.
    pub scale_count: usize,
    /// Ratio between neighbouring scales.
    pub scale_step: f64,
    /// Scale label sigma as a fraction of sqrt(scale_count).
    pub scale_sigma_factor: f64,
    /// Scale model learning rate.
    pub scale_learning_rate: f64,
    /// Scale filter regularisation.
    pub scale_lambda: f64,
    /// Scale model size relative to the target.
    pub scale_model_factor: f64,
    /// Largest scale model area in pixels^2.
    pub scale_model_max_area: f64,
    /// Smallest scale model area in pixels^2: smaller targets are enlarged
    /// to it (not in the paper; 0 keeps their own size).
    pub scale_model_min_area: f64,
    /// Scale (and aspect) samples read at the exact continuous centre and
    /// size instead of whole-pixel patches (not in the paper).
    pub scale_subpixel: bool,
    /// The scale (and aspect) response is interpolated to this many times
    /// as many bins before its maximum is taken, as fDSST does (not in the
    /// paper; 1 is the paper's argmax over the bins).
    pub scale_interp_factor: usize,

    /// Aspect-ratio filter (not in the paper): number of aspect samples,
    /// 0 keeps the first frame's aspect ratio.
    pub aspect_count: usize,
    /// Ratio between neighbouring aspect samples (width over height).
    pub aspect_step: f64,
    /// The aspect ratio stays within 1/limit..limit times the first frame's.
    pub aspect_limit: f64,
    /// Fraction of each detected aspect change applied (smoothing).
    pub aspect_rate: f64,

    /// What the tracker does with its loss judgement (not in the paper;
    /// the judgement itself is always made and reported).
    pub loss_handling: LossHandling,
    /// Frames judged tracking at the start, while the history fills.
    pub loss_warmup_frames: u32,
    /// Rate of the running means of the response's peak and
    /// peak-to-sidelobe ratio, and of the velocity.
    pub loss_rate: f64,
    /// Uncertain when the peak and the peak-to-sidelobe ratio are both
    /// below this fraction of their running means.
    pub uncertain_ratio: f64,
    /// Evidence of loss below this fraction, both at once ...
    pub lost_ratio: f64,
    /// ... on this many frames in a row.
    pub lost_frames: u32,
    /// A lost target is found again where either is back at this fraction
    /// of its mean (and its box is wholly in view).
    pub recover_ratio: f64,
    /// Learning rate factor of the model and the scale model while
    /// uncertain (`adapt` only).
    pub uncertain_learning: f64,
    /// Extra search windows evaluated per lost frame (the cost bound).
    pub redetect_windows: usize,
    /// Distance between search windows, as a fraction of the window side.
    pub redetect_spacing: f64,
    /// Lost frames per ring of windows added to the search.
    pub redetect_grow_frames: u32,
    /// Largest search radius, in rings of windows.
    pub redetect_max_rings: usize,
}

/// A parameter set that cannot run.
#[derive(Debug, Error, PartialEq)]
pub enum ParamsError {
    #[error("parameter {name} = {value} is out of range ({expected})")]
    OutOfRange {
        name: &'static str,
        value: f64,
        expected: String,
    },
    #[error("no feature is enabled")]
    NoFeatures,
    #[error("experts: {0}")]
    Experts(String),
}

/// The most experts a fused tracker runs.
pub const MAX_EXPERTS: usize = 4;

impl Params {
    /// The parameters of the fused tracker's experts (their built-in
    /// presets'), each a single tracker.
    fn expert_params(&self) -> Result<Vec<Params>, ParamsError> {
        let expert = |name: &String| {
            let p = crate::presets::load(name, &self.expert_overrides)
                .map_err(|e| ParamsError::Experts(format!("expert {name}: {e}")))?;
            if p.algorithm == Algorithm::Fused {
                return Err(ParamsError::Experts(format!(
                    "expert {name} is itself fused"
                )));
            }
            Ok(p)
        };
        self.experts.iter().map(expert).collect()
    }

    /// The feature channels to compute for colour (or grayscale) input.
    pub fn feature_set(&self, colour: bool) -> FeatureSet {
        FeatureSet {
            gray: self.feature_gray,
            hog: self.feature_hog,
            colornames: self.feature_colornames && colour,
        }
    }

    /// Learning rate of frame `k` (1-based, k >= 2).
    pub fn learning_rate_at(&self, k: u64) -> f64 {
        if k <= u64::from(self.learning_rate_early_frames) {
            self.learning_rate_early
        } else {
            self.learning_rate
        }
    }

    /// Frame weights gamma_1..gamma_F.
    pub fn history_gammas(&self) -> impl Iterator<Item = f64> + '_ {
        (1..=self.history_length).map(|f| self.history_gamma_base.powi(f as i32))
    }

    /// Rejects values the algorithm cannot run with.
    pub fn validate(&self) -> Result<(), ParamsError> {
        self.validated_experts().map(drop)
    }

    /// [`Params::validate`], and the fused tracker's experts' parameters
    /// it resolved (none for a single tracker).
    pub(crate) fn validated_experts(&self) -> Result<Vec<Params>, ParamsError> {
        fn check(
            name: &'static str,
            value: f64,
            ok: bool,
            expected: impl FnOnce() -> String,
        ) -> Result<(), ParamsError> {
            if ok && value.is_finite() {
                Ok(())
            } else {
                Err(ParamsError::OutOfRange {
                    name,
                    value,
                    expected: expected(),
                })
            }
        }
        /// A range as the error gives it.
        fn describe((lo, hi): (Bound<f64>, Bound<f64>)) -> String {
            match (lo, hi) {
                (Unbounded, Unbounded) => "finite".into(),
                (Included(a), Unbounded) => format!(">= {a}"),
                (Excluded(a), Unbounded) => format!("> {a}"),
                (Unbounded, Included(b)) => format!("<= {b}"),
                (Unbounded, Excluded(b)) => format!("< {b}"),
                (Included(a), Included(b)) => format!("{a}..={b}"),
                (Excluded(a), Included(b)) => format!("{a} < value <= {b}"),
                (Included(a), Excluded(b)) => format!("{a} <= value < {b}"),
                (Excluded(a), Excluded(b)) => format!("{a} < value < {b}"),
            }
        }
        if !(self.feature_gray || self.feature_hog || self.feature_colornames) {
            return Err(ParamsError::NoFeatures);
        }
        // Every numeric parameter's range. The upper bounds keep a frame's work
        // and memory bounded: a client's overrides reach a worker serving
        // other targets too.
        let positive = (Excluded(0.0), Unbounded);
        let non_negative = (Included(0.0), Unbounded);
        let fraction = (Included(0.0), Included(1.0));
        let rate = (Excluded(0.0), Included(1.0));
        let at_least_one = (Included(1.0), Unbounded);
        let above_one = (Excluded(1.0), Unbounded);
        // Each row names its field once; counts are checked as reals (every
        // bound is exact).
        macro_rules! ranges {
            ($params:expr; $($field:ident: $range:expr,)*) => {
                [$((stringify!($field), $params.$field as f64, $range)),*]
            };
        }
        let table = ranges![self;
            output_sigma_factor: positive,
            admm_mu0: positive,
            temporal_reference: positive,
            temporal_nu: positive,
            temporal_epsilon: positive,
            variation_threshold: positive,
            spatial_delta: positive,
            spatial_weight_min: positive,
            disruptor_factor: positive,
            scale_sigma_factor: positive,
            scale_lambda: positive,
            admm_lambda: non_negative,
            fusion_motion_weight: non_negative,
            fusion_status_weight: non_negative,
            fusion_cross_weight: non_negative,
            history_gamma_base: non_negative,
            scale_model_min_area: non_negative,
            uncertain_ratio: non_negative,
            lost_ratio: non_negative,
            recover_ratio: non_negative,
            learning_rate: fraction,
            learning_rate_early: fraction,
            fusion_agree_iou: fraction,
            disruptor_threshold: fraction,
            scale_learning_rate: fraction,
            uncertain_learning: fraction,
            fusion_rate: rate,
            aspect_rate: rate,
            loss_rate: rate,
            redetect_spacing: rate,
            scale_model_factor: rate,
            admm_beta: at_least_one,
            aspect_limit: at_least_one,
            scale_step: above_one,
            aspect_step: above_one,
            fusion_bias: (Unbounded, Unbounded),
            search_area_scale: (Included(1.0), Included(16.0)),
            min_image_sample_size: (Included(64.0), Unbounded),
            max_image_sample_size: (Unbounded, Included(250_000.0)),
            scale_model_max_area: (Included(64.0), Included(1e5)),
            admm_iterations: (Included(1.0), Included(100.0)),
            newton_iterations: (Included(0.0), Included(100.0)),
            history_length: (Included(0.0), Included(16.0)),
            bucket_count: (Included(1.0), Included(64.0)),
            scale_count: (Included(1.0), Included(255.0)),
            scale_interp_factor: (Included(1.0), Included(16.0)),
            lost_frames: at_least_one,
            redetect_windows: (Included(0.0), Included(24.0)),
            redetect_grow_frames: at_least_one,
            redetect_max_rings: (Included(1.0), Included(8.0)),
        ];
        for (name, v, range) in table {
            check(name, v, range.contains(&v), || describe(range))?;
        }
        // Lower bounds set by another parameter.
        for (name, v, other, at_least) in [
            (
                "max_image_sample_size",
                self.max_image_sample_size,
                "min_image_sample_size",
                self.min_image_sample_size,
            ),
            ("admm_mu_max", self.admm_mu_max, "admm_mu0", self.admm_mu0),
            (
                "spatial_weight_max",
                self.spatial_weight_max,
                "spatial_weight_min",
                self.spatial_weight_min,
            ),
            (
                "scale_model_max_area",
                self.scale_model_max_area,
                "scale_model_min_area",
                self.scale_model_min_area,
            ),
        ] {
            check(name, v, v >= at_least, || format!(">= {other}"))?;
        }
        for (name, step, count) in [
            ("scale_step", self.scale_step, self.scale_count),
            ("aspect_step", self.aspect_step, self.aspect_count),
        ] {
            // The pyramid's widest factor, step^(count / 2).
            let widest = step.powf((count / 2) as f64);
            check(name, step, widest <= 8.0, || {
                "with step^(count / 2) <= 8".into()
            })?;
        }
        check(
            "aspect_count",
            self.aspect_count as f64,
            self.aspect_count != 1 && self.aspect_count <= 255,
            || "0 or 2..=255".into(),
        )?;
        if self.algorithm == Algorithm::Fused {
            // Each expert costs a tracker's memory and work per frame.
            if !(2..=MAX_EXPERTS).contains(&self.experts.len()) {
                return Err(ParamsError::Experts(format!(
                    "a fused tracker runs 2 to {MAX_EXPERTS} experts, not {}",
                    self.experts.len()
                )));
            }
            return self.expert_params();
        }
        Ok(Vec::new())
    }
}
