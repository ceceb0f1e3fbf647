//! The control side: the Rust client's calls, each with a timeout, and the
//! daemon's listings as small read-only objects.

use std::collections::BTreeMap;
use std::time::Duration;

use ibri_proto::control::TargetInfo as WireTarget;
use ibri_proto::control::{CameraInfo as WireCamera, DaemonStatus as WireStatus};
use ibri_proto::TargetId;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyFloat, PyInt};

use crate::errors::to_py;
use crate::updates::Status;
use crate::{rect_tuple, seconds, without_gil};

/// The daemon's control service. Every call waits up to `timeout` seconds
/// for its reply (or its own `timeout=`) and raises a subclass of
/// `ibri.IbriError` naming the cause.
#[pyclass(unsendable, module = "ibri")]
#[derive(Debug)]
pub struct Control {
    control: ibri_client::Control,
}

impl Control {
    pub fn open(connection: &ibri_client::Connection, timeout: Duration) -> PyResult<Control> {
        let control = connection.control().map_err(to_py)?.with_timeout(timeout);
        Ok(Control { control })
    }

    /// Runs one call without the GIL, under `timeout` if given.
    fn call<T: Send>(
        &mut self,
        py: Python<'_>,
        timeout: Option<f64>,
        f: impl FnOnce(&mut ibri_client::Control) -> Result<T, ibri_client::ClientError>,
    ) -> PyResult<T> {
        let default = self.control.timeout();
        if let Some(t) = timeout {
            self.control.set_timeout(seconds(t)?);
        }
        let control = &mut self.control;
        let result = without_gil(py, || f(control));
        self.control.set_timeout(default);
        result.map_err(to_py)
    }
}

/// A parameter value as a preset file writes it.
fn preset_value(value: &Bound<'_, PyAny>) -> PyResult<String> {
    Ok(if value.is_instance_of::<PyBool>() {
        value.extract::<bool>()?.to_string()
    } else if value.is_instance_of::<PyInt>() || value.is_instance_of::<PyFloat>() {
        value.repr()?.to_string()
    } else {
        value.str()?.to_string()
    })
}

#[pymethods]
impl Control {
    /// Seconds each call waits for its reply unless given its own timeout.
    #[getter]
    fn timeout(&self) -> f64 {
        self.control.timeout().as_secs_f64()
    }

    #[setter(timeout)]
    fn set_timeout(&mut self, timeout: f64) -> PyResult<()> {
        self.control.set_timeout(seconds(timeout)?);
        Ok(())
    }

    /// Starts tracking `rect` (x, y, width, height in pixels, 0-based
    /// top-left) on the next frame of `camera`; returns the target id once
    /// the tracker was created on that frame. `preset` names a built-in
    /// preset (the daemon's default if not given), `name` labels the target
    /// in listings, `lease` (seconds) stops it unless `renew()` is called
    /// within each lease, `overrides` sets parameters of the preset for this
    /// target; `normalized` takes `rect` in fractions of the frame (0..1).
    /// A start that fails or times out leaves no target behind.
    #[pyo3(signature = (camera, rect, *, preset = None, name = None, lease = None, overrides = None, normalized = false, timeout = None))]
    #[allow(clippy::too_many_arguments)]
    fn start(
        &mut self,
        py: Python<'_>,
        camera: &str,
        rect: (f64, f64, f64, f64),
        preset: Option<&str>,
        name: Option<&str>,
        lease: Option<f64>,
        overrides: Option<BTreeMap<String, Bound<'_, PyAny>>>,
        normalized: bool,
        timeout: Option<f64>,
    ) -> PyResult<u64> {
        let lease = lease.map(seconds).transpose()?;
        let overrides = overrides
            .unwrap_or_default()
            .iter()
            .map(|(k, v)| Ok((k.clone(), preset_value(v)?)))
            .collect::<PyResult<Vec<_>>>()?;
        let target = self.call(py, timeout, |c| {
            let mut start = c.start(camera, crate::rect(rect));
            if normalized {
                start = start.normalized();
            }
            if let Some(p) = preset {
                start = start.preset(p);
            }
            if let Some(n) = name {
                start = start.name(n);
            }
            if let Some(l) = lease {
                start = start.lease(l);
            }
            for (k, v) in &overrides {
                start = start.set(k, v);
            }
            start.send()
        })?;
        Ok(target.0)
    }

    /// Stops a target; its last update has status `Status.STOPPED`.
    #[pyo3(signature = (target, *, timeout = None))]
    fn stop(&mut self, py: Python<'_>, target: u64, timeout: Option<f64>) -> PyResult<()> {
        self.call(py, timeout, |c| c.stop(TargetId(target)))
    }

    /// Extends a leased target's lease by its length.
    #[pyo3(signature = (target, *, timeout = None))]
    fn renew(&mut self, py: Python<'_>, target: u64, timeout: Option<f64>) -> PyResult<()> {
        self.call(py, timeout, |c| c.renew(TargetId(target)))
    }

    /// Restarts a target's tracker from `rect` on the next frame; the
    /// target keeps its id, name and subscriptions.
    #[pyo3(signature = (target, rect, *, timeout = None))]
    fn reinitialise(
        &mut self,
        py: Python<'_>,
        target: u64,
        rect: (f64, f64, f64, f64),
        timeout: Option<f64>,
    ) -> PyResult<()> {
        let r = crate::rect(rect);
        self.call(py, timeout, |c| c.reinitialise(TargetId(target), r))
    }

    /// Every target with its state.
    #[pyo3(signature = (*, timeout = None))]
    fn list_targets(&mut self, py: Python<'_>, timeout: Option<f64>) -> PyResult<Vec<TargetInfo>> {
        let targets = self.call(py, timeout, |c| c.list_targets())?;
        Ok(targets.into_iter().map(TargetInfo::from).collect())
    }

    /// The daemon's cameras, targets, workers and counters.
    #[pyo3(signature = (*, timeout = None))]
    fn status(&mut self, py: Python<'_>, timeout: Option<f64>) -> PyResult<DaemonStatus> {
        let status = self.call(py, timeout, |c| c.status())?;
        DaemonStatus::new(py, status)
    }

    fn __repr__(&self) -> String {
        format!("Control(timeout={})", self.timeout())
    }
}

/// A target as the daemon lists it.
#[pyclass(frozen, get_all, module = "ibri")]
#[derive(Debug)]
pub struct TargetInfo {
    target: u64,
    name: String,
    camera: String,
    preset: String,
    /// The daemon worker that runs it.
    worker: usize,
    status: Status,
    /// (x, y, width, height) in pixels.
    rect: (f64, f64, f64, f64),
    confidence: f32,
    frames_processed: u64,
    frames_skipped: u64,
    last_frame_sequence: u64,
    /// Size of the target's newest frame (0 before its first).
    frame_width: u32,
    frame_height: u32,
}

impl From<WireTarget> for TargetInfo {
    fn from(t: WireTarget) -> TargetInfo {
        TargetInfo {
            target: t.target.0,
            name: t.name,
            camera: t.camera,
            preset: t.preset,
            worker: t.worker,
            status: t.status.into(),
            rect: rect_tuple(t.rect),
            confidence: t.confidence,
            frames_processed: t.frames_processed,
            frames_skipped: t.frames_skipped,
            last_frame_sequence: t.last_frame_sequence,
            frame_width: t.frame_width,
            frame_height: t.frame_height,
        }
    }
}

#[pymethods]
impl TargetInfo {
    fn __repr__(&self) -> String {
        format!(
            "TargetInfo(target={}, name={:?}, camera={:?}, status={}, rect={:?})",
            self.target,
            self.name,
            self.camera,
            self.status.name(),
            self.rect
        )
    }
}

/// A camera as the daemon sees it.
#[pyclass(frozen, get_all, module = "ibri")]
#[derive(Debug)]
pub struct CameraInfo {
    name: String,
    targets: usize,
    frames_received: u64,
    frames_rejected: u64,
}

impl From<WireCamera> for CameraInfo {
    fn from(c: WireCamera) -> CameraInfo {
        CameraInfo {
            name: c.name,
            targets: c.targets,
            frames_received: c.frames_received,
            frames_rejected: c.frames_rejected,
        }
    }
}

#[pymethods]
impl CameraInfo {
    fn __repr__(&self) -> String {
        format!(
            "CameraInfo(name={:?}, targets={}, frames_received={})",
            self.name, self.targets, self.frames_received
        )
    }
}

/// The daemon's state and counters.
#[pyclass(frozen, get_all, module = "ibri")]
#[derive(Debug)]
pub struct DaemonStatus {
    instance: String,
    pid: u32,
    workers: usize,
    uptime_ms: u64,
    cameras: Vec<Py<CameraInfo>>,
    targets: usize,
    requests: u64,
    request_errors: u64,
    frames_received: u64,
    frames_rejected: u64,
    frames_out_of_order: u64,
    frames_bad_timestamp: u64,
    updates_published: u64,
}

impl DaemonStatus {
    fn new(py: Python<'_>, s: WireStatus) -> PyResult<DaemonStatus> {
        Ok(DaemonStatus {
            instance: s.instance,
            pid: s.pid,
            workers: s.workers,
            uptime_ms: s.uptime_ms,
            cameras: s
                .cameras
                .into_iter()
                .map(|c| Py::new(py, CameraInfo::from(c)))
                .collect::<PyResult<_>>()?,
            targets: s.targets,
            requests: s.requests,
            request_errors: s.request_errors,
            frames_received: s.frames_received,
            frames_rejected: s.frames_rejected,
            frames_out_of_order: s.frames_out_of_order,
            frames_bad_timestamp: s.frames_bad_timestamp,
            updates_published: s.updates_published,
        })
    }
}

#[pymethods]
impl DaemonStatus {
    fn __repr__(&self) -> String {
        format!(
            "DaemonStatus(instance={:?}, pid={}, workers={}, targets={}, cameras={})",
            self.instance,
            self.pid,
            self.workers,
            self.targets,
            self.cameras.len()
        )
    }
}
