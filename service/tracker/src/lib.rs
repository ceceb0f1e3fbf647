//! The IBRI tracker (Fu et al., "Disruptor-Aware Interval-Based Response
//! Inconsistency for Correlation Filters in Real-Time Aerial Tracking",
//! IEEE TGRS 2020): pure computation on frames the caller owns.
//!
//! A [`Tracker`] is created from parameters, the first frame and the initial
//! box (`initialize` in pytracking's terms), then [`Tracker::update`] takes
//! each new frame (`track`) and returns the box, its status (tracking,
//! uncertain, lost) and confidence. Everything it needs per frame is
//! allocated at creation; the per-frame path only reuses buffers.
//!
//! ```
//! use ibri_tracker::presets::Preset;
//! use ibri_tracker::{Frame, PixelFormat, Rect, Tracker};
//!
//! // A grey 160 x 120 frame with a textured 20 x 16 target at column x.
//! let frame_at = |x: usize| -> Vec<u8> {
//!     let pixel = |r: usize, c: usize| match (r.wrapping_sub(50), c.wrapping_sub(x)) {
//!         (dr, dc) if dr < 16 && dc < 20 => (40 + (dr * 37 + dc * 91) % 200) as u8,
//!         _ => ((r * 13 + c * 7) % 31) as u8,
//!     };
//!     (0..120).flat_map(|r| (0..160).map(move |c| pixel(r, c))).collect()
//! };
//! let first = frame_at(60);
//! let frame = Frame::packed(&first, 160, 120, PixelFormat::Gray8).unwrap();
//! let init = Rect { x: 60.0, y: 50.0, width: 20.0, height: 16.0 };
//! let mut tracker = Tracker::new(&Preset::default().params(), &frame, init).unwrap();
//! for x in (62..80).step_by(2) {
//!     let pixels = frame_at(x);
//!     let frame = Frame::packed(&pixels, 160, 120, PixelFormat::Gray8).unwrap();
//!     let estimate = tracker.update(&frame);
//!     println!("{:?} {:?} {:.1}", estimate.rect, estimate.status, estimate.confidence);
//! }
//! let rect = tracker.rect();
//! assert!((rect.x + rect.width / 2.0 - 88.0).abs() < 2.0, "{rect:?}");
//! ```
//!
//! Parameters come from named [`presets`]; the numbered steps follow the
//! per-frame pipeline of `docs/algorithm.md` (section 13), whose section
//! numbers the code's comments cite as "spec N". One tracker, IBRI or
//! AutoTrack, is an `expert` (its frame-by-frame pipeline); `fused` runs
//! several and picks each frame's box; the other modules are the stages
//! they share: sampling, features, transforms, training, detection, scale.

#[macro_use]
mod simd;

mod autotrack;
pub mod features;
pub mod frame;
pub mod params;
pub mod presets;

mod bucketing;
mod combine;
mod crop_dft;
pub mod detect;
mod expert;
mod feature_cache;
pub mod fft;
pub mod filter;
mod fused;
mod history;
mod loss;
mod planes;
pub mod real_dft;
mod resize;
pub mod sample;
mod scale;
mod transpose;

use std::sync::Arc;
use std::time::Duration;

use thiserror::Error;

pub use features::ColorNames;
pub use frame::{Frame, FrameError};
pub use ibri_proto::{PixelFormat, Rect, TrackStatus};
pub use params::{
    Algorithm, CosineWindow, HistoryShift, HistoryTerm, LossHandling, Params, ParamsError,
};
pub use simd::{UnknownIsa, VectorIsa};

use expert::Expert;
use feature_cache::FeatureCache;
use fused::Fused;

/// How many times the frame's width (height) an initial box may be wide
/// (high): a target partly out of view may be larger than the frame, but
/// the samples grow with the box, so a box of any size would let one start
/// exhaust the memory.
pub const MAX_BOX_FRAMES: f64 = 2.0;

/// Time spent in each stage of one update.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct StageTimes {
    /// Sampling, resizing and feature extraction (search and training).
    pub features: Duration,
    /// The DFTs of the search and training features.
    pub fft: Duration,
    /// Response, peak refinement, bucketing and history alignment.
    pub detection: Duration,
    /// Scale sampling, detection and model update.
    pub scale: Duration,
    /// Model update and ADMM.
    pub training: Duration,
}

impl std::ops::AddAssign for StageTimes {
    fn add_assign(&mut self, o: StageTimes) {
        self.features += o.features;
        self.fft += o.fft;
        self.detection += o.detection;
        self.scale += o.scale;
        self.training += o.training;
    }
}

/// What the tracker reports for a frame.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Estimate {
    /// The target box.
    pub rect: Rect,
    /// Response at the refined peak (the integer peak where Newton fell back).
    pub peak: f32,
    /// Peak-to-sidelobe ratio of the response: (peak - mean) / std over the
    /// response cells outside the 11 x 11 cells centred on the integer peak
    /// (wrapping around); 0 when the sidelobe is flat.
    pub confidence: f32,
    /// Target size relative to the initial box.
    pub scale: f64,
    /// Tracking, uncertain or lost, judged against the target's history.
    pub status: TrackStatus,
    /// Extra windows the frozen filter was evaluated on while lost (at most
    /// `redetect_windows`, with `loss_handling = "adapt"`; 0 on other
    /// frames): the search's cost.
    pub searched: usize,
    pub times: StageTimes,
}

/// Why a tracker could not start.
#[derive(Debug, Error, PartialEq)]
pub enum TrackerError {
    #[error("initial box {0:?} is not finite")]
    NotFinite(Rect),
    #[error("initial box {0:?} has a side shorter than 1 pixel")]
    TooSmall(Rect),
    #[error("initial box {rect:?} lies outside the {width}x{height} frame")]
    OutsideFrame {
        rect: Rect,
        width: usize,
        height: usize,
    },
    #[error("initial box {rect:?} is more than {MAX_BOX_FRAMES} times the {width}x{height} frame")]
    TooLarge {
        rect: Rect,
        width: usize,
        height: usize,
    },
    #[error(transparent)]
    Params(#[from] ParamsError),
}

/// A tracker: one expert, or several fused (`Params::algorithm`).
#[derive(Debug)]
pub struct Tracker(Kind);

#[derive(Debug)]
enum Kind {
    Single(Box<Expert>, FeatureCache),
    Fused(Box<Fused>),
}

impl Tracker {
    /// Initialises on the first frame with the initial box (frame 1 of
    /// spec 13), with the built-in Color Names table.
    pub fn new(params: &Params, frame: &Frame<'_>, init: Rect) -> Result<Tracker, TrackerError> {
        Tracker::with_colornames(params, ColorNames::builtin(), frame, init)
    }

    /// [`Tracker::new`] with another Color Names table.
    pub fn with_colornames(
        params: &Params,
        colornames: Arc<ColorNames>,
        frame: &Frame<'_>,
        init: Rect,
    ) -> Result<Tracker, TrackerError> {
        Ok(Tracker(match params.algorithm {
            Algorithm::Fused => Kind::Fused(Box::new(Fused::new(params, colornames, frame, init)?)),
            _ => {
                let mut cache = FeatureCache::default();
                let expert = Expert::with_colornames(params, colornames, frame, init, &mut cache)?;
                Kind::Single(Box::new(expert), cache)
            }
        }))
    }

    /// Tracks the target into the next frame.
    pub fn update(&mut self, frame: &Frame<'_>) -> Estimate {
        match &mut self.0 {
            Kind::Single(e, cache) => {
                cache.start_frame();
                e.update(frame, cache)
            }
            Kind::Fused(f) => f.update(frame),
        }
    }

    /// The current box.
    pub fn rect(&self) -> Rect {
        match &self.0 {
            Kind::Single(e, _) => e.rect(),
            Kind::Fused(f) => f.rect(),
        }
    }

    pub fn params(&self) -> &Params {
        match &self.0 {
            Kind::Single(e, _) => &e.params,
            Kind::Fused(f) => f.params(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use expert::round_pos;

    fn rect(x: f64, y: f64, w: f64, h: f64) -> Rect {
        Rect {
            x,
            y,
            width: w,
            height: h,
        }
    }

    /// A textured target sliding right on a textured background.
    fn sliding(x: usize) -> Vec<u8> {
        (0..120 * 160usize)
            .map(|i| {
                let (r, c) = (i / 160, i % 160);
                match (r.wrapping_sub(50), c.wrapping_sub(x)) {
                    (dr, dc) if dr < 16 && dc < 20 => (40 + (dr * 37 + dc * 91) % 200) as u8,
                    _ => ((r * 13 + c * 7) % 31) as u8,
                }
            })
            .collect()
    }

    /// A tracker of `p` started with `init` on the frame with the sliding
    /// target at x = 60.
    fn on_sliding(p: &Params, init: Rect) -> Tracker {
        let first = sliding(60);
        let f = Frame::packed(&first, 160, 120, PixelFormat::Gray8).unwrap();
        Tracker::new(p, &f, init).unwrap()
    }

    /// `t` updated on the frame with the sliding target at `x`.
    fn slide(t: &mut Tracker, x: usize) -> Estimate {
        let pixels = sliding(x);
        t.update(&Frame::packed(&pixels, 160, 120, PixelFormat::Gray8).unwrap())
    }

    fn fused(t: &mut Tracker) -> &mut Fused {
        match &mut t.0 {
            Kind::Fused(f) => f,
            Kind::Single(..) => panic!("not fused"),
        }
    }

    #[test]
    fn every_algorithm_follows_a_sliding_target() {
        for name in ["ibri-reference", "autotrack", "ibri-fused"] {
            let p = crate::presets::load(name, &[]).unwrap();
            let mut t = on_sliding(&p, rect(60.0, 50.0, 20.0, 16.0));
            assert_eq!(t.params(), &p);
            for x in (62..80).step_by(2) {
                let e = slide(&mut t, x);
                assert_eq!(e.status, TrackStatus::Tracking, "{name} at {x}");
                assert_eq!(e.rect, t.rect());
            }
            let r = t.rect();
            assert!((r.x + r.width / 2.0 - 88.0).abs() < 2.0, "{name}: {r:?}");
        }
    }

    #[test]
    fn a_fused_expert_that_parts_from_the_chosen_box_is_moved_onto_it() {
        let p = crate::presets::load("ibri-fused", &[]).unwrap();
        let mut t = on_sliding(&p, rect(60.0, 50.0, 20.0, 16.0));
        // The second expert is pushed off the target; the first holds it.
        fused(&mut t).experts[1].pos[1] += 30.0;
        let e = slide(&mut t, 60);
        let experts = &fused(&mut t).experts;
        let (a, b) = (experts[0].rect(), experts[1].rect());
        assert!(a.iou(&e.rect) > 0.9, "{a:?} {e:?}");
        assert!(b.iou(&e.rect) > 0.8, "the drifted expert stays at {b:?}");
    }

    #[test]
    fn agreeing_experts_report_the_first_ones_box_when_held() {
        for hold in [false, true] {
            let mut p = crate::presets::load("ibri-fused", &[]).unwrap();
            // Scores that always favour the second expert.
            (p.fusion_bias, p.fusion_hold_agreed) = (-100.0, hold);
            let mut t = on_sliding(&p, rect(60.0, 50.0, 20.0, 16.0));
            for x in (62..80).step_by(2) {
                let e = slide(&mut t, x);
                let experts = &fused(&mut t).experts;
                let (a, b) = (experts[0].rect(), experts[1].rect());
                assert!(a.iou(&b) >= p.fusion_agree_iou, "they agree at {x}");
                assert_eq!(e.rect, if hold { a } else { b }, "hold {hold} at {x}");
            }
        }
    }

    #[test]
    fn following_experts_share_their_search_features_and_sharing_changes_no_number() {
        let mut p = crate::presets::load("ibri-fused", &[]).unwrap();
        p.fusion_follow = true;
        let init = rect(60.3, 50.6, 20.0, 16.0);
        let (mut shared, mut alone) = (on_sliding(&p, init), on_sliding(&p, init));
        fused(&mut alone).unshare();
        for x in (61..80).step_by(3) {
            let (a, b) = (slide(&mut shared, x), slide(&mut alone, x));
            assert_eq!((a.rect, a.confidence), (b.rect, b.confidence), "at {x}");
            let [e0, e1] = &fused(&mut shared).experts[..] else {
                panic!("two experts")
            };
            // Where both search in the next frame: one patch.
            assert_eq!(round_pos(e0.pos), round_pos(e1.pos), "at {x}");
            assert_eq!(e0.csf, e1.csf);
        }
    }
}
