//! The client library of the IBRI tracking service.
//!
//! A process opens one [`Connection`] to a daemon instance and takes its
//! ports from it:
//!
//! * camera processes publish frames through a [`Camera`]: loan a buffer in
//!   shared memory, write the pixels straight into it, publish;
//! * perception modules control the daemon through a [`Control`] (start,
//!   stop, re-initialise, list, status; each call with a timeout and a typed
//!   error) and follow targets through [`Updates`].
//!
//! ```no_run
//! use std::time::Duration;
//! use ibri_client::{proto::{Instance, Rect}, Connection};
//!
//! let connection = Connection::open(&Instance::default())?;
//! let mut control = connection.control()?;
//! let mut updates = connection.updates()?;
//! let rect = Rect { x: 300.0, y: 200.0, width: 40.0, height: 30.0 };
//! let target = control.start("front", rect).preset("ibri").name("car").send()?;
//! for update in updates.only(target).with_timeout(Duration::from_secs(1)) {
//!     let update = update?;
//!     println!("{:?} {}", update.rect, update.status().name());
//! }
//! # Ok::<(), ibri_client::ClientError>(())
//! ```

mod camera;
mod control;
mod error;
mod updates;

pub use camera::{Camera, FrameLoan};
pub use control::{Control, Start, DEFAULT_TIMEOUT};
pub use error::ClientError;
pub use ibri_proto as proto;
pub use ibri_proto::{TargetId, TrackStatus, TrackUpdate};
pub use updates::Updates;

use ibri_proto::Instance;
use iceoryx2::node::Node;
use iceoryx2::prelude::{ipc, NodeBuilder};

/// A process's connection to one daemon instance: one iceoryx2 node that
/// all the ports taken from it share. Opening succeeds whether or not the
/// daemon runs; the ports find it when it does.
pub struct Connection {
    instance: Instance,
    node: Node<ipc::Service>,
}

impl std::fmt::Debug for Connection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Connection")
            .field("instance", &self.instance)
            .finish()
    }
}

impl Connection {
    pub fn open(instance: &Instance) -> Result<Connection, ClientError> {
        let node = NodeBuilder::new()
            .config(&instance.config())
            .create::<ipc::Service>()
            .map_err(|e| {
                // iceoryx2 reports another user's resources only as an internal error.
                ClientError::Transport(format!(
                    "creating a node of instance {}: {e:?} (iceoryx2's files are owner-only: \
                     run as the daemon's user)",
                    instance.as_str()
                ))
            })?;
        Ok(Connection {
            instance: instance.clone(),
            node,
        })
    }

    pub fn instance(&self) -> &Instance {
        &self.instance
    }

    /// Opens (or creates) the stream of camera `name`. `initial_frame_bytes`
    /// sizes the first shared-memory segment; larger frames grow it.
    pub fn camera(&self, name: &str, initial_frame_bytes: usize) -> Result<Camera, ClientError> {
        Camera::open(&self.node, &self.instance, name, initial_frame_bytes)
    }

    /// The daemon's control service, with calls waiting [`DEFAULT_TIMEOUT`].
    pub fn control(&self) -> Result<Control, ClientError> {
        Control::open(&self.node, &self.instance)
    }

    /// A subscription to every target's updates from now on.
    pub fn updates(&self) -> Result<Updates, ClientError> {
        Updates::subscribe(&self.node, &self.instance)
    }
}
