//! Following targets: a subscription to the daemon's track updates,
//! optionally filtered by target.
//!
//! [`Updates`] is a blocking iterator (ending when no update comes within
//! its timeout, if it has one). A program that waits on more than one
//! source attaches [`Updates::listener`] to its own iceoryx2 `WaitSet` and
//! calls [`Updates::try_next`] until it returns `None` on each wake-up.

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
    timeout: Option<Duration>,
    subscriber: Subscriber<ipc::Service, TrackUpdate, ()>,
    listener: Listener<ipc::Service>,
}

impl std::fmt::Debug for Updates {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Updates")
            .field("filter", &self.filter)
            .field("timeout", &self.timeout)
            .finish()
    }
}

impl Updates {
    pub(crate) fn subscribe(
        node: &Node<ipc::Service>,
        instance: &Instance,
    ) -> Result<Updates, ClientError> {
        let service = services::tracks(node, instance)?;
        let subscriber = service
            .subscriber_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("track subscriber: {e:?}")))?;
        let listener = services::event(node, &instance.tracks_event())?
            .listener_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("track listener: {e:?}")))?;
        // Connect now, so that updates published from here on are queued.
        let _ = subscriber.receive();
        Ok(Updates {
            filter: None,
            timeout: None,
            subscriber,
            listener,
        })
    }

    /// Only `target`'s updates from here on.
    pub fn only(mut self, target: TargetId) -> Updates {
        self.filter = Some(target);
        self
    }

    /// Iteration ends when no update comes within `timeout` (it blocks
    /// until the next update otherwise).
    pub fn with_timeout(mut self, timeout: Duration) -> Updates {
        self.timeout = Some(timeout);
        self
    }

    /// The event the daemon raises after publishing updates, to attach to
    /// a caller's `WaitSet` (`attach_notification`).
    pub fn listener(&self) -> &Listener<ipc::Service> {
        &self.listener
    }

    /// The next queued update, if any.
    pub fn try_next(&mut self) -> Result<Option<TrackUpdate>, ClientError> {
        if let Some(u) = self.receive()? {
            return Ok(Some(u));
        }
        // None queued: consume the events, then look once more. An update
        // published after that look leaves its event pending, so neither a
        // wait here nor a caller's wait set sleeps through it.
        self.listener
            .try_wait(|_| {})
            .map_err(|e| ClientError::Transport(format!("track listener: {e:?}")))?;
        self.receive()
    }

    /// The next queued update of the filter's target, if any.
    fn receive(&mut self) -> Result<Option<TrackUpdate>, ClientError> {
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
            self.wait(Some(deadline - now))?;
        }
    }

    fn wait(&self, timeout: Option<Duration>) -> Result<(), ClientError> {
        match timeout {
            Some(t) => self.listener.timed_wait(|_| {}, t),
            None => self.listener.blocking_wait(|_| {}),
        }
        .map(drop)
        .map_err(|e| ClientError::Transport(format!("waiting for updates: {e:?}")))
    }
}

impl Iterator for Updates {
    type Item = Result<TrackUpdate, ClientError>;

    /// The next update; `None` once none came within the timeout.
    fn next(&mut self) -> Option<Self::Item> {
        match self.timeout {
            Some(t) => self.next_timeout(t).transpose(),
            None => loop {
                match self.try_next() {
                    Ok(None) => {}
                    other => return other.transpose(),
                }
                if let Err(e) = self.wait(None) {
                    return Some(Err(e));
                }
            },
        }
    }
}
