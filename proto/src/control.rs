//! Control messages (serde, carried by [`crate::codec`] inside a versioned
//! envelope over the instance's request-response service). Every request
//! gets exactly one typed reply; every error names its cause.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use serde::{Deserialize, Serialize};

use crate::{Rect, TrackStatus};

/// Identifies a target for the life of the daemon.
#[derive(
    Debug, Default, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize,
)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("ibri::TargetIdV1")
)]
#[serde(transparent)]
#[repr(C)]
pub struct TargetId(pub u64);

impl std::fmt::Display for TargetId {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        self.0.fmt(f)
    }
}

/// What a client asks.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Request {
    /// Start tracking `rect` on the next frame of `camera`.
    Start(StartRequest),
    /// Stop a target.
    Stop { target: TargetId },
    /// Restart a target's tracker from a new box on the next frame; the
    /// target keeps its id, name and subscriptions.
    Reinitialise { target: TargetId, rect: Rect },
    /// Extends a leased target's lease by its length.
    Renew { target: TargetId },
    /// Every target with its state.
    ListTargets,
    /// Cameras, targets, workers and counters.
    Status,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StartRequest {
    pub camera: String,
    pub rect: Rect,
    /// `rect` is in fractions of the frame's width and height (each
    /// coordinate 0..1, as MAVLink's camera protocol gives boxes); the
    /// daemon converts it to pixels on the first frame.
    pub normalized: bool,
    /// Parameter preset (built-in name); the daemon's default when absent.
    pub preset: Option<String>,
    /// A name for logs and listings.
    pub name: Option<String>,
    /// Stop the target unless renewed within this many milliseconds (a
    /// client that dies takes its targets with it); none: until stopped.
    pub lease_ms: Option<u64>,
    /// Parameter overrides on the preset for this target: name, value (as
    /// in a preset file).
    pub overrides: Vec<(String, String)>,
    /// How long the client waits for the reply. The daemon answers within
    /// four fifths of it (or its own start timeout, if shorter) and drops
    /// a start whose first frame comes later, so that a client never times
    /// out on a target that then runs.
    pub wait_ms: Option<u64>,
}

/// The daemon's answer.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub enum Response {
    Started { target: TargetId },
    Stopped { target: TargetId },
    Reinitialised { target: TargetId },
    Renewed { target: TargetId },
    Targets(Vec<TargetInfo>),
    Status(DaemonStatus),
    Error(ControlError),
}

/// Why a request was refused.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, thiserror::Error)]
pub enum ControlError {
    #[error("unknown camera '{camera}' (no camera publishes under that name)")]
    UnknownCamera { camera: String },
    #[error("unknown target {target}")]
    UnknownTarget { target: TargetId },
    #[error("invalid box: {reason}")]
    InvalidBox { reason: String },
    #[error("box {rect:?} lies outside the {width}x{height} frame")]
    BoxOutsideFrame { rect: Rect, width: u32, height: u32 },
    #[error("invalid name: {reason}")]
    InvalidName { reason: String },
    #[error("preset '{preset}': {reason}")]
    BadPreset { preset: String, reason: String },
    #[error("the daemon already follows its limit of {limit} targets")]
    TooManyTargets { limit: usize },
    #[error("the daemon already serves its limit of {limit} cameras")]
    TooManyCameras { limit: usize },
    #[error("camera '{camera}' sent no usable frame within {waited_ms} ms")]
    NoFrames { camera: String, waited_ms: u64 },
    #[error("the tracker could not start: {reason}")]
    TrackerFailed { reason: String },
    #[error("request not understood: {reason}")]
    BadRequest { reason: String },
    #[error("daemon is shutting down")]
    ShuttingDown,
}

/// A target as listed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TargetInfo {
    pub target: TargetId,
    pub name: String,
    pub camera: String,
    pub preset: String,
    /// The daemon worker that runs it.
    pub worker: usize,
    pub status: TrackStatus,
    pub rect: Rect,
    pub confidence: f32,
    pub frames_processed: u64,
    pub frames_skipped: u64,
    pub last_frame_sequence: u64,
    /// Size of the target's newest frame (0 before its first).
    pub frame_width: u32,
    pub frame_height: u32,
}

/// A camera as the daemon sees it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CameraInfo {
    pub name: String,
    pub targets: usize,
    pub frames_received: u64,
    pub frames_rejected: u64,
}

/// The daemon's state and counters.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DaemonStatus {
    pub instance: String,
    pub pid: u32,
    pub workers: usize,
    pub uptime_ms: u64,
    pub cameras: Vec<CameraInfo>,
    pub targets: usize,
    pub requests: u64,
    pub request_errors: u64,
    pub frames_received: u64,
    /// Frames whose header did not describe their payload or broke a limit.
    pub frames_rejected: u64,
    /// Frames whose sequence number went backwards or repeated (not tracked).
    pub frames_out_of_order: u64,
    /// Frames whose capture time lay in the future or over a minute in the
    /// past (tracked; their latency telemetry is meaningless).
    pub frames_bad_timestamp: u64,
    pub updates_published: u64,
}
