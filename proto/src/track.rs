//! Track updates: one fixed-size message per target per processed frame,
//! published by the daemon on the instance's track stream.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::names::CameraName;
use crate::{Rect, TargetId};

/// What a target's box means.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[repr(u32)]
pub enum TrackStatus {
    /// Following the target.
    Tracking = 1,
    /// The response is weak or ambiguous; the box may be off.
    Uncertain = 2,
    /// The target is lost; the box is the last known (or predicted) one.
    Lost = 3,
    /// The target's camera stopped sending frames.
    SourceLost = 4,
    /// The target was stopped; this is its last update.
    Stopped = 5,
    /// Waiting for the first frame after start or re-initialisation.
    Starting = 6,
}

impl TrackStatus {
    pub const ALL: [TrackStatus; 6] = [
        TrackStatus::Tracking,
        TrackStatus::Uncertain,
        TrackStatus::Lost,
        TrackStatus::SourceLost,
        TrackStatus::Stopped,
        TrackStatus::Starting,
    ];

    pub fn from_code(code: u32) -> Option<TrackStatus> {
        TrackStatus::ALL.into_iter().find(|s| *s as u32 == code)
    }

    /// Whether an update with this status carries a processed frame's box
    /// (tracking, uncertain, lost) rather than a notice about the target.
    pub fn carries_frame(self) -> bool {
        matches!(
            self,
            TrackStatus::Tracking | TrackStatus::Uncertain | TrackStatus::Lost
        )
    }

    /// The name used in logs, the CLI and the docs.
    pub fn name(self) -> &'static str {
        match self {
            TrackStatus::Tracking => "tracking",
            TrackStatus::Uncertain => "uncertain",
            TrackStatus::Lost => "lost",
            TrackStatus::SourceLost => "source-lost",
            TrackStatus::Stopped => "stopped",
            TrackStatus::Starting => "starting",
        }
    }
}

/// Where the time of one update went. Timestamps are CLOCK_MONOTONIC ns.
#[derive(Debug, Default, Clone, Copy, PartialEq, Eq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("ibri::TelemetryV2")
)]
#[repr(C)]
pub struct Telemetry {
    /// The camera captured the frame.
    pub capture_ns: u64,
    /// The camera published it.
    pub publish_ns: u64,
    /// The daemon's worker took it from shared memory.
    pub receive_ns: u64,
    /// The tracker started on it.
    pub processing_start_ns: u64,
    /// The tracker finished.
    pub processing_end_ns: u64,
    /// This update was published.
    pub box_publish_ns: u64,
    /// Tracker stages, in ns, as `ibri bench` names them: features (the
    /// samples' feature maps), fft (their transforms), detection, scale,
    /// training.
    pub features_ns: u64,
    pub fft_ns: u64,
    pub detection_ns: u64,
    pub scale_ns: u64,
    pub training_ns: u64,
    /// Frames of this target's camera not processed for this target since
    /// its previous update (newer frames arrived while it was busy).
    pub skipped_frames: u64,
}

/// One target's state after one frame.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("ibri::TrackUpdateV3")
)]
#[repr(C)]
pub struct TrackUpdate {
    pub target: TargetId,
    pub camera: CameraName,
    /// Sequence number of the frame this box is for.
    pub frame_sequence: u64,
    /// The box (see [`Rect`] for the convention).
    pub rect: Rect,
    /// [`TrackStatus`] code: read it with [`TrackUpdate::status`].
    pub status_code: u32,
    /// Peak-to-sidelobe ratio of the response.
    pub confidence: f32,
    /// Response peak value.
    pub peak: f32,
    /// Size of the frame this box is for, in pixels (0 in a notice that
    /// carries no frame): what a box in fractions of the frame is taken
    /// against.
    pub frame_width: u32,
    pub frame_height: u32,
    pub reserved: u32,
    /// Target size relative to its initial box.
    pub scale: f64,
    pub telemetry: Telemetry,
}

impl TrackUpdate {
    /// The update's status. A code this protocol version does not define
    /// (only a foreign publisher could send one) reads as lost: a box
    /// nobody vouches for.
    pub fn status(&self) -> TrackStatus {
        TrackStatus::from_code(self.status_code).unwrap_or(TrackStatus::Lost)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn only_per_frame_statuses_carry_a_frame() {
        let carrying: Vec<&str> = TrackStatus::ALL
            .into_iter()
            .filter(|s| s.carries_frame())
            .map(TrackStatus::name)
            .collect();
        assert_eq!(carrying, ["tracking", "uncertain", "lost"]);
    }
}
