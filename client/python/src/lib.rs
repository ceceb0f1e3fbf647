//! `ibri._ibri`: the Python binding of the client library. It wraps
//! [`ibri_client`] so that the wire contract (bincode control messages,
//! the `#[repr(C)]` frame header and track update) has one implementation;
//! the package `ibri` (python/ibri) re-exports it with its exception types.
//!
//! Every object belongs to the thread that made it (iceoryx2's ports are
//! not `Send`): a Python program that uses several threads opens a
//! `Connection` in each.

mod camera;
mod control;
mod errors;
mod updates;

use std::time::Duration;

use ibri_proto::{Instance, Rect};
use numpy::PyArray3;
use pyo3::exceptions::PyValueError;
use pyo3::prelude::*;

use crate::errors::to_py;

/// A process's connection to one daemon instance. Opening succeeds whether
/// or not the daemon runs; the ports taken from it find it when it does.
#[pyclass(unsendable, module = "ibri")]
#[derive(Debug)]
struct Connection {
    connection: ibri_client::Connection,
}

#[pymethods]
impl Connection {
    /// `instance` names the daemon instance (the daemon's default, "ibri",
    /// if not given).
    #[new]
    #[pyo3(signature = (instance = None))]
    fn new(instance: Option<&str>) -> PyResult<Connection> {
        let instance = match instance {
            Some(name) => Instance::new(name).map_err(|e| to_py(e.into()))?,
            None => Instance::default(),
        };
        let connection = ibri_client::Connection::open(&instance).map_err(to_py)?;
        Ok(Connection { connection })
    }

    /// The instance's name.
    #[getter]
    fn instance(&self) -> String {
        self.connection.instance().as_str().to_string()
    }

    /// Opens (or creates) the frame stream of camera `name`;
    /// `initial_frame_bytes` sizes its first shared-memory segment (larger
    /// frames grow it).
    #[pyo3(signature = (name, initial_frame_bytes = 1 << 20))]
    fn camera(&self, name: &str, initial_frame_bytes: usize) -> PyResult<camera::Camera> {
        camera::Camera::open(&self.connection, name, initial_frame_bytes)
    }

    /// The daemon's control service; each call waits up to `timeout`
    /// seconds for its reply unless given its own.
    #[pyo3(signature = (timeout = 2.0))]
    fn control(&self, timeout: f64) -> PyResult<control::Control> {
        control::Control::open(&self.connection, seconds(timeout)?)
    }

    /// A subscription to track updates from now on: every target's, or
    /// only `target`'s. Iterating it ends once no update came within
    /// `timeout` seconds (it waits forever if `None`).
    #[pyo3(signature = (target = None, timeout = None))]
    fn updates(&self, target: Option<u64>, timeout: Option<f64>) -> PyResult<updates::Updates> {
        let mut updates = updates::Updates::subscribe(&self.connection, target)?;
        updates.set_timeout(timeout)?;
        Ok(updates)
    }

    fn __repr__(&self) -> String {
        format!("Connection(instance={:?})", self.instance())
    }
}

/// Reads a JPEG or PNG file into an H x W x C uint8 array (RGB, or one
/// channel for grey images) with the decoder `ibri camera` and `ibri track`
/// use, so that frames published from Python are the frames they see. A
/// JPEG cut short is returned as decoded, with a `UserWarning`.
#[pyfunction]
fn read_image<'py>(
    py: Python<'py>,
    path: std::path::PathBuf,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let img =
        ibri_dataset::images::decode(&path).map_err(|e| PyValueError::new_err(e.to_string()))?;
    if img.truncated {
        let message = format!("{}: {}", path.display(), ibri_dataset::images::TRUNCATED);
        let message =
            std::ffi::CString::new(message).map_err(|e| PyValueError::new_err(e.to_string()))?;
        let category = py.get_type::<pyo3::exceptions::PyUserWarning>();
        PyErr::warn(py, &category, &message, 1)?;
    }
    let channels = img.format.bytes_per_pixel();
    let array = numpy::ndarray::Array3::from_shape_vec((img.height, img.width, channels), img.data)
        .map_err(|e| PyValueError::new_err(e.to_string()))?;
    Ok(PyArray3::from_owned_array(py, array))
}

/// CLOCK_MONOTONIC in nanoseconds: the clock of capture times and
/// telemetry (the same as Python's `time.monotonic_ns()` on Linux).
#[pyfunction]
fn monotonic_ns() -> u64 {
    ibri_proto::clock::monotonic_ns()
}

/// A timeout in seconds from Python, checked.
fn seconds(s: f64) -> PyResult<Duration> {
    Duration::try_from_secs_f64(s)
        .map_err(|_| PyValueError::new_err(format!("timeout {s} s: need a finite number >= 0")))
}

/// A box from Python: `(x, y, width, height)` in pixels, 0-based top-left.
fn rect((x, y, width, height): (f64, f64, f64, f64)) -> Rect {
    Rect {
        x,
        y,
        width,
        height,
    }
}

fn rect_tuple(r: Rect) -> (f64, f64, f64, f64) {
    (r.x, r.y, r.width, r.height)
}

/// Runs `f` with the GIL released, so that other Python threads run while
/// this one waits on shared memory.
///
/// The client's ports are not `Send`, which `Python::detach` asks of what
/// it runs. That closure runs on this same thread, while this thread holds
/// the only borrow of the objects it uses; every object is `unsendable`
/// (pyo3 refuses access from other threads), so no other thread can reach
/// them meanwhile.
fn without_gil<T: Send>(py: Python<'_>, f: impl FnOnce() -> T) -> T {
    struct SameThread<F>(F);
    // SAFETY: see above; the closure never leaves the calling thread.
    unsafe impl<F> Send for SameThread<F> {}
    impl<F> SameThread<F> {
        fn into_inner(self) -> F {
            self.0
        }
    }
    let f = SameThread(f);
    py.detach(move || f.into_inner()())
}

/// The IBRI tracking service's client.
#[pymodule]
mod _ibri {
    #[pymodule_export]
    use super::camera::{Camera, FrameLoan};
    #[pymodule_export]
    use super::control::{CameraInfo, Control, DaemonStatus, TargetInfo};
    #[pymodule_export]
    use super::updates::{Status, Telemetry, Update, Updates};
    #[pymodule_export]
    use super::{monotonic_ns, read_image, Connection};
}
