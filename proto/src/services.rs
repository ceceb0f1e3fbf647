//! The services of an instance with their quality of service, defined once
//! for both sides (on `create` the values are taken as they are, on `open`
//! they are minimum requirements, so both sides must ask for the same).

use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, ServiceName};
use iceoryx2::service::port_factory::{event, publish_subscribe, request_response};
use thiserror::Error;

use crate::{CameraName, FrameHeader, Instance, TrackUpdate};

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
