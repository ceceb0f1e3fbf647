//! The client's errors as the Python exceptions of `ibri.errors` (defined
//! in Python, where an exception can also be a `TimeoutError` or a
//! `ValueError`).

use ibri_client::ClientError;
use ibri_proto::ControlError;
use pyo3::prelude::*;

pyo3::import_exception!(ibri.errors, TransportError);
pyo3::import_exception!(ibri.errors, TimeoutError);
pyo3::import_exception!(ibri.errors, ProtocolError);
pyo3::import_exception!(ibri.errors, FrameError);
pyo3::import_exception!(ibri.errors, InvalidNameError);
pyo3::import_exception!(ibri.errors, UnknownCameraError);
pyo3::import_exception!(ibri.errors, UnknownTargetError);
pyo3::import_exception!(ibri.errors, InvalidBoxError);
pyo3::import_exception!(ibri.errors, BadPresetError);
pyo3::import_exception!(ibri.errors, LimitError);
pyo3::import_exception!(ibri.errors, NoFramesError);
pyo3::import_exception!(ibri.errors, TrackerFailedError);
pyo3::import_exception!(ibri.errors, BadRequestError);
pyo3::import_exception!(ibri.errors, ShuttingDownError);

/// The exception of a client error; its message is the error's own.
pub fn to_py(e: ClientError) -> PyErr {
    let message = e.to_string();
    match e {
        ClientError::Name(_) => InvalidNameError::new_err(message),
        ClientError::Service(_) | ClientError::Transport(_) => TransportError::new_err(message),
        ClientError::Timeout { .. } => TimeoutError::new_err(message),
        ClientError::Codec(_) | ClientError::Unexpected { .. } => ProtocolError::new_err(message),
        ClientError::Frame(_) => FrameError::new_err(message),
        ClientError::Rejected(refusal) => match refusal {
            ControlError::UnknownCamera { .. } => UnknownCameraError::new_err(message),
            ControlError::UnknownTarget { .. } => UnknownTargetError::new_err(message),
            ControlError::InvalidBox { .. } | ControlError::BoxOutsideFrame { .. } => {
                InvalidBoxError::new_err(message)
            }
            ControlError::InvalidName { .. } => InvalidNameError::new_err(message),
            ControlError::BadPreset { .. } => BadPresetError::new_err(message),
            ControlError::TooManyTargets { .. } | ControlError::TooManyCameras { .. } => {
                LimitError::new_err(message)
            }
            ControlError::NoFrames { .. } => NoFramesError::new_err(message),
            ControlError::TrackerFailed { .. } => TrackerFailedError::new_err(message),
            ControlError::BadRequest { .. } => BadRequestError::new_err(message),
            ControlError::ShuttingDown => ShuttingDownError::new_err(message),
        },
    }
}
