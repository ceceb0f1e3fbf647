//! Wire types shared by the IBRI tracking service and its clients.
//!
//! Everything that crosses a process boundary is defined here, once, so that
//! the daemon, the cameras and the perception modules agree on it by
//! construction: the frame stream's header, the track updates, the control
//! messages and their codec, the service names, and the services' QoS.
//!
//! The plain types need nothing beyond serde: the iceoryx2 side (the
//! `ZeroCopySend` derives, the service names and QoS in [`services`]) comes
//! with the `iceoryx2` feature, which the daemon and the client turn on.

pub mod clock;
pub mod codec;
pub mod control;
pub mod frame;
pub mod geometry;
pub mod names;
pub mod pixel;
#[cfg(feature = "iceoryx2")]
pub mod services;
pub mod track;

pub use control::{ControlError, Request, Response, TargetId};
pub use frame::{FrameHeader, FrameLayout, HeaderError, FRAME_PROTOCOL_VERSION};
pub use geometry::Rect;
pub use names::{CameraName, Instance};
pub use pixel::PixelFormat;
pub use track::{Telemetry, TrackStatus, TrackUpdate};
