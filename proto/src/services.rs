//! The services of an instance with their quality of service, defined once
//! for both sides (on `create` the values are taken as they are, on `open`
//! they are minimum requirements, so both sides must ask for the same).

use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, FileName, SemanticString, ServiceName};
use iceoryx2::service::port_factory::{event, publish_subscribe, request_response};
use thiserror::Error;

use crate::{CameraName, FrameHeader, Instance, TrackUpdate};

/// The iceoryx2 side of an instance: its configuration and service names.
impl Instance {
    /// The iceoryx2 configuration of this instance (its resource prefix).
    pub fn config(&self) -> iceoryx2::config::Config {
        let mut cfg = iceoryx2::config::Config::default();
        let prefix = self.file_prefix();
        cfg.global.prefix =
            FileName::new(prefix.as_bytes()).expect("validated instance names are file names");
        cfg
    }

    fn service(&self, tail: &str) -> ServiceName {
        let name = format!("ibri/{}/{tail}", self.as_str());
        ServiceName::new(&name).expect("validated names form valid service names")
    }

    pub fn frames(&self, camera: &CameraName) -> ServiceName {
        self.service(&format!("cameras/{}/frames", camera.as_str()))
    }

    pub fn frames_event(&self, camera: &CameraName) -> ServiceName {
        self.service(&format!("cameras/{}/frames/event", camera.as_str()))
    }

    pub fn tracks(&self) -> ServiceName {
        self.service("tracks")
    }

    pub fn tracks_event(&self) -> ServiceName {
        self.service("tracks/event")
    }

    pub fn control(&self) -> ServiceName {
        self.service("control")
    }

    pub fn control_request_event(&self) -> ServiceName {
        self.service("control/request-event")
    }

    pub fn control_response_event(&self) -> ServiceName {
        self.service("control/response-event")
    }

    /// Wakes the daemon's control thread (workers finishing a start).
    pub fn daemon_wake(&self) -> ServiceName {
        self.service("daemon/wake")
    }

    /// Wakes daemon worker `i` (a new command).
    pub fn worker_wake(&self, i: usize) -> ServiceName {
        self.service(&format!("daemon/workers/{i}/wake"))
    }
}

/// Frame stream of one camera.
pub type FrameService = publish_subscribe::PortFactory<ipc::Service, [u8], FrameHeader>;
/// Track-update stream of an instance.
pub type TrackService = publish_subscribe::PortFactory<ipc::Service, TrackUpdate, ()>;
/// Control requests and responses (codec envelopes).
pub type ControlService = request_response::PortFactory<ipc::Service, [u8], (), [u8], ()>;
/// A wake-up event beside a data service.
pub type EventService = event::PortFactory<ipc::Service>;

/// Subscribers a camera's frame stream admits: the daemon's workers plus
/// viewers or recorders. Each costs `FRAME_BUFFER + FRAME_BORROWED` chunks of
/// shared memory (sparse: only chunks in use are touched).
pub const FRAME_MAX_SUBSCRIBERS: usize = 8;
/// Frames queued per subscriber; older ones are overwritten (safe overflow:
/// a camera never blocks on a slow reader).
pub const FRAME_BUFFER: usize = 2;
/// Frames a subscriber may hold at once.
pub const FRAME_BORROWED: usize = 2;
/// Publishers per camera stream: a restarted camera while its dead
/// predecessor awaits cleanup.
pub const FRAME_MAX_PUBLISHERS: usize = 2;
/// Track updates queued per subscriber before the oldest is overwritten.
pub const TRACK_BUFFER: usize = 256;
/// Publishers (daemon workers) and subscribers (clients) of track updates.
pub const TRACK_MAX_PORTS: usize = 64;
/// Control clients at once.
pub const CONTROL_MAX_CLIENTS: usize = 64;
/// Nodes per service.
pub const MAX_NODES: usize = 128;

#[derive(Debug, Error)]
#[error("{service}: {message}")]
pub struct ServiceError {
    pub service: String,
    pub message: String,
}

impl ServiceError {
    pub fn new(service: &ServiceName, e: impl std::fmt::Debug) -> ServiceError {
        ServiceError {
            service: service.as_str().to_string(),
            message: format!("{e:?}"),
        }
    }
}

/// Whether `open` (daemon, must exist) or `open_or_create` (camera).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Open {
    Existing,
    OrCreate,
}

pub fn frames(
    node: &Node<ipc::Service>,
    instance: &Instance,
    camera: &CameraName,
    how: Open,
) -> Result<FrameService, ServiceError> {
    let name = instance.frames(camera);
    let b = node
        .service_builder(&name)
        .publish_subscribe::<[u8]>()
        .user_header::<FrameHeader>()
        .max_publishers(FRAME_MAX_PUBLISHERS)
        .max_subscribers(FRAME_MAX_SUBSCRIBERS)
        .subscriber_max_buffer_size(FRAME_BUFFER)
        .subscriber_max_borrowed_samples(FRAME_BORROWED)
        .history_size(0)
        .enable_safe_overflow(true)
        .max_nodes(MAX_NODES);
    match how {
        Open::Existing => b.open().map_err(|e| ServiceError::new(&name, e)),
        Open::OrCreate => b.open_or_create().map_err(|e| ServiceError::new(&name, e)),
    }
}

pub fn event(node: &Node<ipc::Service>, name: &ServiceName) -> Result<EventService, ServiceError> {
    node.service_builder(name)
        .event()
        .max_nodes(MAX_NODES)
        .max_listeners(TRACK_MAX_PORTS)
        .max_notifiers(TRACK_MAX_PORTS)
        .open_or_create()
        .map_err(|e| ServiceError::new(name, e))
}

pub fn tracks(
    node: &Node<ipc::Service>,
    instance: &Instance,
) -> Result<TrackService, ServiceError> {
    let name = instance.tracks();
    node.service_builder(&name)
        .publish_subscribe::<TrackUpdate>()
        .max_publishers(TRACK_MAX_PORTS)
        .max_subscribers(TRACK_MAX_PORTS)
        .subscriber_max_buffer_size(TRACK_BUFFER)
        .subscriber_max_borrowed_samples(2)
        .history_size(0)
        .enable_safe_overflow(true)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| ServiceError::new(&name, e))
}

pub fn control(
    node: &Node<ipc::Service>,
    instance: &Instance,
) -> Result<ControlService, ServiceError> {
    let name = instance.control();
    node.service_builder(&name)
        .request_response::<[u8], [u8]>()
        .max_clients(CONTROL_MAX_CLIENTS)
        // One daemon per instance: a second one is refused.
        .max_servers(1)
        .max_active_requests_per_client(4)
        .max_response_buffer_size(4)
        .enable_safe_overflow_for_requests(true)
        .enable_safe_overflow_for_responses(true)
        .max_nodes(MAX_NODES)
        .open_or_create()
        .map_err(|e| ServiceError::new(&name, e))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn services_derive_from_the_instance() {
        let i = Instance::new("test-1").unwrap();
        let cam = CameraName::new("front_0").unwrap();
        assert_eq!(
            i.frames(&cam).as_str(),
            "ibri/test-1/cameras/front_0/frames"
        );
        assert_eq!(i.tracks().as_str(), "ibri/test-1/tracks");
        assert_eq!(i.config().global.prefix.as_bytes(), b"ibri_test-1_");
    }
}
