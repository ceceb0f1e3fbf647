//! The client library of the IBRI tracking service.
//!
//! * Camera processes publish frames with a [`Camera`]: loan a buffer in
//!   shared memory, write the pixels straight into it, publish.
//! * Perception modules control the daemon with a [`Client`] (start, stop,
//!   re-initialise, list, status; each call with a timeout and a typed error)
//!   and follow targets with [`Updates`].
//!
//! All of it talks to one daemon instance, named by an
//! [`Instance`](ibri_proto::Instance).

mod camera;
mod control;
mod error;
mod updates;

pub use camera::{Camera, FrameLoan};
pub use control::Client;
pub use error::ClientError;
pub use ibri_proto as proto;
pub use updates::Updates;

use ibri_proto::Instance;
use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, NodeBuilder};

/// A node of the instance (its iceoryx2 configuration and prefix).
pub(crate) fn node(instance: &Instance) -> Result<Node<ipc::Service>, ClientError> {
    NodeBuilder::new()
        .config(&instance.config())
        .create::<ipc::Service>()
        .map_err(|e| {
            // iceoryx2 reports another user's resources only as an internal error.
            ClientError::Transport(format!(
                "creating a node of instance {}: {e:?} (iceoryx2's files are owner-only: \
                 run as the daemon's user)",
                instance.as_str()
            ))
        })
}
