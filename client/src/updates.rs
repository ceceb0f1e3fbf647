//! Following targets: a subscription to the daemon's track updates,
//! optionally filtered by target.

use std::time::{Duration, Instant};

use ibri_proto::services;
use ibri_proto::{Instance, TargetId, TrackUpdate};
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::ipc;

use crate::ClientError;

/// A subscription to track updates.
pub struct Updates {
    filter: Option<TargetId>,
    subscriber: Subscriber<ipc::Service, TrackUpdate, ()>,
    listener: Listener<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Updates {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Updates")
            .field("filter", &self.filter)
            .finish()
    }
}

impl Updates {
    /// Subscribes to every update of `instance`, or only `target`'s.
    pub fn subscribe(
        instance: &Instance,
        target: Option<TargetId>,
    ) -> Result<Updates, ClientError> {
        let node = crate::node(instance)?;
        let service = services::tracks(&node, instance)?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("track subscriber: {e:?}")))?;
        let listener = services::event(&node, &instance.tracks_event())?
            .listener_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("track listener: {e:?}")))?;
        // Connect now, so that updates published from here on are queued.
        let _ = subscriber.receive();
        Ok(Updates {
            filter: target,
            subscriber,
            listener,
            _node: node,
        })
    }

    /// The next queued update, if any.
    pub fn try_next(&mut self) -> Result<Option<TrackUpdate>, ClientError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|e| ClientError::Transport(format!("receiving updates: {e:?}")))?;
            match sample {
                None => return Ok(None),
                Some(s) if self.filter.is_none_or(|t| t == s.target) => return Ok(Some(*s)),
                Some(_) => continue,
            }
        }
    }

    /// Waits up to `timeout` for the next update.
    pub fn next_timeout(&mut self, timeout: Duration) -> Result<Option<TrackUpdate>, ClientError> {
        let deadline = Instant::now() + timeout;
        loop {
            if let Some(u) = self.try_next()? {
                return Ok(Some(u));
            }
            let now = Instant::now();
            if now >= deadline {
                return Ok(None);
            }
            let _ = self
                .listener
                .timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(50)));
        }
    }
}
