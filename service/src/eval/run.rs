//! Running a tracker over a whole sequence, timing the update calls only.

use std::borrow::Borrow;
use std::sync::Arc;
use std::time::{Duration, Instant};

use thiserror::Error;

use super::{LossFlags, Score};
use ibri_dataset::images::{Image, ImageError};
use ibri_dataset::Sequence;
use ibri_tracker::{
    ColorNames, Frame, FrameError, Params, Rect, StageTimes, TrackStatus, Tracker, TrackerError,
};

#[derive(Debug, Error)]
pub enum RunError {
    #[error(transparent)]
    Image(#[from] ImageError),
    // The cause in the message, not a `source`: a chain prints it once.
    #[error("{sequence}: {error}")]
    Tracker {
        sequence: String,
        error: TrackerError,
    },
    #[error("{sequence} frame {frame}: {message}")]
    Frame {
        sequence: String,
        frame: usize,
        message: String,
    },
}

/// The outcome of one run.
#[derive(Debug, Clone)]
pub struct Run {
    /// One box per frame; frame 1 is the initial box.
    pub boxes: Vec<Rect>,
    /// The tracker's status per frame (frame 1: tracking).
    pub statuses: Vec<TrackStatus>,
    /// Total time in `update` calls (decoding excluded).
    pub update_time: Duration,
    /// Per-stage totals over all updates.
    pub stages: StageTimes,
    /// Frames (1-based) whose JPEG data ended early, tracked on what the
    /// decoder made of them.
    pub truncated: Vec<usize>,
}

impl Run {
    /// The run's scores against `truth`.
    pub fn score(&self, truth: &[Option<Rect>]) -> Score {
        Score::new(truth, &self.boxes)
    }

    /// How the run's statuses match `truth`.
    pub fn loss_flags(&self, truth: &[Option<Rect>]) -> LossFlags {
        LossFlags::new(truth, &self.boxes, &self.statuses)
    }

    /// Frames per second of the update calls.
    pub fn fps(&self) -> f64 {
        let updates = self.boxes.len().saturating_sub(1);
        if self.update_time.is_zero() {
            0.0
        } else {
            updates as f64 / self.update_time.as_secs_f64()
        }
    }
}

/// Tracks `seq` from its first ground-truth box. `progress` is called after
/// each frame with the number of frames done.
pub fn run_sequence(
    params: &Params,
    colornames: Arc<ColorNames>,
    seq: &Sequence,
    progress: impl FnMut(usize),
) -> Result<Run, RunError> {
    let frames = (0..seq.frames.len()).map(|k| seq.decode(k));
    run_frames(params, colornames, seq, frames, progress)
}

/// Tracks `seq` over already decoded `frames` (all of them, the first included).
pub fn run_decoded<I: Borrow<Image>>(
    params: &Params,
    colornames: Arc<ColorNames>,
    seq: &Sequence,
    frames: &[I],
) -> Result<Run, RunError> {
    let frames = frames.iter().map(|f| Ok(f.borrow()));
    run_frames(params, colornames, seq, frames, |_| {})
}

/// The tracker's view of a decoded image (borrowed, nothing copied).
pub fn view(image: &Image) -> Result<Frame<'_>, FrameError> {
    Frame::packed(&image.data, image.width, image.height, image.format)
}

/// Decodes every frame of `seq`.
pub fn decode_all(seq: &Sequence) -> Result<Vec<Image>, ImageError> {
    (0..seq.frames.len()).map(|k| seq.decode(k)).collect()
}

fn run_frames<I: Borrow<Image>>(
    params: &Params,
    colornames: Arc<ColorNames>,
    seq: &Sequence,
    frames: impl Iterator<Item = Result<I, ImageError>>,
    mut progress: impl FnMut(usize),
) -> Result<Run, RunError> {
    let frame_err = |frame: usize, message: String| RunError::Frame {
        sequence: seq.name.clone(),
        frame,
        message,
    };
    let mut truncated = Vec::new();
    let mut frames = frames.enumerate().map(|(k, img)| {
        if img.as_ref().is_ok_and(|img| img.borrow().truncated) {
            truncated.push(k + 1);
        }
        img
    });
    let no_frames = || frame_err(1, "the sequence has no frames".into());
    let first = frames.next().ok_or_else(no_frames)??;
    let first = view(first.borrow()).map_err(|e| frame_err(1, e.to_string()))?;
    let mut tracker = Tracker::with_colornames(params, colornames, &first, seq.initial_box())
        .map_err(|error| RunError::Tracker {
            sequence: seq.name.clone(),
            error,
        })?;
    let mut boxes = vec![seq.initial_box()];
    let mut statuses = vec![TrackStatus::Tracking];
    let mut update_time = Duration::ZERO;
    let mut stages = StageTimes::default();
    progress(1);
    for (k, img) in frames.enumerate() {
        let img = img?;
        let frame = view(img.borrow()).map_err(|e| frame_err(k + 2, e.to_string()))?;
        let clock = Instant::now();
        let e = tracker.update(&frame);
        update_time += clock.elapsed();
        stages += e.times;
        boxes.push(e.rect);
        statuses.push(e.status);
        progress(k + 2);
    }
    Ok(Run {
        boxes,
        statuses,
        update_time,
        stages,
        truncated,
    })
}
