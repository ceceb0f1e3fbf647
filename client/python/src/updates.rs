//! Following targets: track updates as small read-only objects, from an
//! iterator that waits with the GIL released and stays interruptible.

use std::time::{Duration, Instant};

use ibri_proto::{TargetId, TrackStatus, TrackUpdate};
use pyo3::prelude::*;

use crate::errors::to_py;
use crate::{rect_tuple, seconds, without_gil};

/// What a target's box means.
#[pyclass(eq, eq_int, frozen, module = "ibri")]
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Status {
    /// Following the target.
    #[pyo3(name = "TRACKING")]
    Tracking = 1,
    /// The response is weak or ambiguous; the box may be off.
    #[pyo3(name = "UNCERTAIN")]
    Uncertain = 2,
    /// The target is lost; the box is the last known (or predicted) one.
    #[pyo3(name = "LOST")]
    Lost = 3,
    /// The target's camera stopped sending frames.
    #[pyo3(name = "SOURCE_LOST")]
    SourceLost = 4,
    /// The target was stopped; this is its last update.
    #[pyo3(name = "STOPPED")]
    Stopped = 5,
    /// Waiting for the first frame after start or re-initialisation.
    #[pyo3(name = "STARTING")]
    Starting = 6,
}

impl From<TrackStatus> for Status {
    fn from(s: TrackStatus) -> Status {
        match s {
            TrackStatus::Tracking => Status::Tracking,
            TrackStatus::Uncertain => Status::Uncertain,
            TrackStatus::Lost => Status::Lost,
            TrackStatus::SourceLost => Status::SourceLost,
            TrackStatus::Stopped => Status::Stopped,
            TrackStatus::Starting => Status::Starting,
        }
    }
}

impl Status {
    fn wire(self) -> TrackStatus {
        TrackStatus::from_code(self as u32).expect("every Status is a TrackStatus")
    }

    /// The name used in logs, the CLI and the docs ("tracking", "lost", ...).
    pub fn name(&self) -> &'static str {
        self.wire().name()
    }
}

#[pymethods]
impl Status {
    /// Whether an update with this status carries a processed frame's box
    /// (tracking, uncertain, lost) rather than a notice about the target.
    #[getter]
    fn carries_frame(&self) -> bool {
        self.wire().carries_frame()
    }

    /// The name used in logs, the CLI and the docs ("tracking", "lost", ...).
    fn __str__(&self) -> &'static str {
        self.name()
    }
}

/// Where the time of one update went: CLOCK_MONOTONIC timestamps and
/// stage times, all in nanoseconds.
#[pyclass(frozen, get_all, module = "ibri")]
#[derive(Debug, Clone)]
pub struct Telemetry {
    capture_ns: u64,
    publish_ns: u64,
    receive_ns: u64,
    processing_start_ns: u64,
    processing_end_ns: u64,
    box_publish_ns: u64,
    features_ns: u64,
    fft_ns: u64,
    detection_ns: u64,
    scale_ns: u64,
    training_ns: u64,
    /// Frames of the camera not processed for this target since its
    /// previous update.
    skipped_frames: u64,
}

#[pymethods]
impl Telemetry {
    /// From the frame's capture to this update's publication.
    #[getter]
    fn latency_ns(&self) -> u64 {
        self.box_publish_ns.saturating_sub(self.capture_ns)
    }

    fn __repr__(&self) -> String {
        format!(
            "Telemetry(latency_ns={}, processing_ns={}, skipped_frames={})",
            self.latency_ns(),
            self.processing_end_ns
                .saturating_sub(self.processing_start_ns),
            self.skipped_frames
        )
    }
}

/// One target's state after one frame.
#[pyclass(frozen, get_all, module = "ibri")]
#[derive(Debug)]
pub struct Update {
    target: u64,
    camera: String,
    /// Sequence number of the frame the box is for.
    frame_sequence: u64,
    /// (x, y, width, height) in pixels, 0-based top-left.
    rect: (f64, f64, f64, f64),
    status: Status,
    /// Peak-to-sidelobe ratio of the response.
    confidence: f32,
    /// Response peak value.
    peak: f32,
    /// Size of the frame the box is for, in pixels (0 in a notice such as
    /// `stopped`, which carries no frame).
    frame_width: u32,
    frame_height: u32,
    /// Target size relative to its initial box.
    scale: f64,
    telemetry: Telemetry,
}

impl From<TrackUpdate> for Update {
    fn from(u: TrackUpdate) -> Update {
        let t = u.telemetry;
        Update {
            target: u.target.0,
            camera: u.camera.as_str().to_string(),
            frame_sequence: u.frame_sequence,
            rect: rect_tuple(u.rect),
            status: u.status().into(),
            confidence: u.confidence,
            peak: u.peak,
            frame_width: u.frame_width,
            frame_height: u.frame_height,
            scale: u.scale,
            telemetry: Telemetry {
                capture_ns: t.capture_ns,
                publish_ns: t.publish_ns,
                receive_ns: t.receive_ns,
                processing_start_ns: t.processing_start_ns,
                processing_end_ns: t.processing_end_ns,
                box_publish_ns: t.box_publish_ns,
                features_ns: t.features_ns,
                fft_ns: t.fft_ns,
                detection_ns: t.detection_ns,
                scale_ns: t.scale_ns,
                training_ns: t.training_ns,
                skipped_frames: t.skipped_frames,
            },
        }
    }
}

#[pymethods]
impl Update {
    fn __repr__(&self) -> String {
        format!(
            "Update(target={}, frame_sequence={}, status={}, rect={:?}, confidence={})",
            self.target,
            self.frame_sequence,
            self.status.name(),
            self.rect,
            self.confidence
        )
    }
}

/// A subscription to track updates. Iterating blocks for the next update
/// and ends once none came within `timeout` seconds (never, if `None`).
#[pyclass(unsendable, module = "ibri")]
#[derive(Debug)]
pub struct Updates {
    updates: ibri_client::Updates,
    /// Seconds iteration waits for an update; `None` waits forever.
    #[pyo3(get)]
    timeout: Option<f64>,
}

/// How long one wait lasts before Python's signals are checked, so that
/// Ctrl-C interrupts a wait.
const SIGNAL_CHECK: Duration = Duration::from_millis(100);

impl Updates {
    pub fn subscribe(
        connection: &ibri_client::Connection,
        target: Option<u64>,
    ) -> PyResult<Updates> {
        let mut updates = connection.updates().map_err(to_py)?;
        if let Some(t) = target {
            updates = updates.only(TargetId(t));
        }
        Ok(Updates {
            updates,
            timeout: None,
        })
    }

    fn wait(&mut self, py: Python<'_>, timeout: Option<Duration>) -> PyResult<Option<Update>> {
        let deadline = timeout.map(|t| Instant::now() + t);
        loop {
            let slice = match deadline {
                Some(d) => d
                    .saturating_duration_since(Instant::now())
                    .min(SIGNAL_CHECK),
                None => SIGNAL_CHECK,
            };
            let updates = &mut self.updates;
            if let Some(u) = without_gil(py, || updates.next_timeout(slice)).map_err(to_py)? {
                return Ok(Some(u.into()));
            }
            py.check_signals()?;
            if deadline.is_some_and(|d| Instant::now() >= d) {
                return Ok(None);
            }
        }
    }
}

#[pymethods]
impl Updates {
    #[setter(timeout)]
    pub fn set_timeout(&mut self, timeout: Option<f64>) -> PyResult<()> {
        timeout.map(seconds).transpose()?;
        self.timeout = timeout;
        Ok(())
    }

    /// The next update, waiting up to `timeout` seconds (forever if
    /// `None`); `None` if none came.
    #[pyo3(signature = (timeout = None))]
    fn next(&mut self, py: Python<'_>, timeout: Option<f64>) -> PyResult<Option<Update>> {
        let timeout = timeout.map(seconds).transpose()?;
        self.wait(py, timeout)
    }

    /// The next update already queued, if any, without waiting.
    fn try_next(&mut self) -> PyResult<Option<Update>> {
        Ok(self.updates.try_next().map_err(to_py)?.map(Update::from))
    }

    fn __iter__(slf: PyRef<'_, Self>) -> PyRef<'_, Self> {
        slf
    }

    fn __next__(&mut self, py: Python<'_>) -> PyResult<Option<Update>> {
        let timeout = self.timeout.map(seconds).transpose()?;
        self.wait(py, timeout)
    }
}
