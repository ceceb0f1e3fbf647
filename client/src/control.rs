//! The tracking side: typed control calls to the daemon, each with a
//! timeout and a typed error.

use std::time::{Duration, Instant};

use ibri_proto::codec;
use ibri_proto::control::{DaemonStatus, StartRequest, TargetInfo};
use ibri_proto::services;
use ibri_proto::{Instance, Rect, Request, Response, TargetId};
use iceoryx2::node::Node;
use iceoryx2::port::client::Client as IoxClient;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::prelude::{ipc, AllocationStrategy};

use crate::ClientError;

/// How long a call waits for its reply unless told otherwise.
pub const DEFAULT_TIMEOUT: Duration = Duration::from_secs(2);

/// The daemon's control service: typed calls, each waiting up to its
/// timeout for the reply.
pub struct Control {
    instance: Instance,
    timeout: Duration,
    client: IoxClient<ipc::Service, [u8], (), [u8], ()>,
    wake_server: Notifier<ipc::Service>,
    replies: Listener<ipc::Service>,
}

impl std::fmt::Debug for Control {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Control")
            .field("instance", &self.instance)
            .field("timeout", &self.timeout)
            .finish()
    }
}

/// A start request being put together: [`Control::start`], then any of
/// the options, then [`Start::send`].
#[derive(Debug)]
#[must_use = "a start does nothing until it is sent"]
pub struct Start<'c> {
    control: &'c mut Control,
    request: StartRequest,
}

impl Start<'_> {
    /// A built-in preset by name (the daemon's default otherwise).
    pub fn preset(mut self, preset: &str) -> Self {
        self.request.preset = Some(preset.into());
        self
    }

    /// The box is in fractions of the frame's width and height (0..1),
    /// converted to pixels on the first frame.
    pub fn normalized(mut self) -> Self {
        self.request.normalized = true;
        self
    }

    /// A name for logs and listings.
    pub fn name(mut self, name: &str) -> Self {
        self.request.name = Some(name.into());
        self
    }

    /// The daemon stops the target unless [`Control::renew`] is called
    /// within `lease` each time (a client that dies takes its targets with it).
    pub fn lease(mut self, lease: Duration) -> Self {
        self.request.lease_ms = Some(lease.as_millis() as u64);
        self
    }

    /// Overrides parameter `key` of the preset for this target (`value` as
    /// in a preset file); the daemon refuses unknown keys and bad values.
    pub fn set(mut self, key: &str, value: impl std::fmt::Display) -> Self {
        self.request.overrides.push((key.into(), value.to_string()));
        self
    }

    /// Sends the request. The target starts on the camera's next frame; the
    /// reply comes once the tracker has been created on it. A start that
    /// fails or times out leaves no target behind.
    pub fn send(mut self) -> Result<TargetId, ClientError> {
        self.request.wait_ms = Some(self.control.timeout.as_millis() as u64);
        match self.control.call(&Request::Start(self.request), "start")? {
            Response::Started { target } => Ok(target),
            other => Err(unexpected("start", other)),
        }
    }
}

impl Control {
    /// The control ports of `instance` on `node`. This succeeds whether or
    /// not the daemon runs; calls then time out until it answers, and a
    /// restarted daemon is picked up without reconnecting.
    pub(crate) fn open(
        node: &Node<ipc::Service>,
        instance: &Instance,
    ) -> Result<Control, ClientError> {
        let service = services::control(node, instance)?;
        let client = service
            .client_builder()
            .initial_max_slice_len(256)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ClientError::Transport(format!("control client: {e:?}")))?;
        let wake_server = services::event(node, &instance.control_request_event())?
            .notifier_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("control notifier: {e:?}")))?;
        let replies = services::event(node, &instance.control_response_event())?
            .listener_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("control listener: {e:?}")))?;
        Ok(Control {
            instance: instance.clone(),
            timeout: DEFAULT_TIMEOUT,
            client,
            wake_server,
            replies,
        })
    }

    /// Sets how long each call waits for its reply.
    pub fn with_timeout(mut self, timeout: Duration) -> Control {
        self.set_timeout(timeout);
        self
    }

    /// Sets how long each call from now on waits for its reply.
    pub fn set_timeout(&mut self, timeout: Duration) {
        self.timeout = timeout;
    }

    /// How long each call waits for its reply.
    pub fn timeout(&self) -> Duration {
        self.timeout
    }

    /// Starts tracking `rect` on the next frame of `camera`: add options to
    /// the returned [`Start`], then send it.
    pub fn start(&mut self, camera: &str, rect: Rect) -> Start<'_> {
        Start {
            control: self,
            request: StartRequest {
                camera: camera.into(),
                rect,
                normalized: false,
                preset: None,
                name: None,
                lease_ms: None,
                overrides: Vec::new(),
                wait_ms: None,
            },
        }
    }

    /// Renews a leased target's lease.
    pub fn renew(&mut self, target: TargetId) -> Result<(), ClientError> {
        match self.call(&Request::Renew { target }, "renew")? {
            Response::Renewed { .. } => Ok(()),
            other => Err(unexpected("renew", other)),
        }
    }

    pub fn stop(&mut self, target: TargetId) -> Result<(), ClientError> {
        match self.call(&Request::Stop { target }, "stop")? {
            Response::Stopped { .. } => Ok(()),
            other => Err(unexpected("stop", other)),
        }
    }

    /// Restarts a target's tracker from `rect` on the next frame.
    pub fn reinitialise(&mut self, target: TargetId, rect: Rect) -> Result<(), ClientError> {
        match self.call(&Request::Reinitialise { target, rect }, "reinitialise")? {
            Response::Reinitialised { .. } => Ok(()),
            other => Err(unexpected("reinitialise", other)),
        }
    }

    pub fn list_targets(&mut self) -> Result<Vec<TargetInfo>, ClientError> {
        match self.call(&Request::ListTargets, "list-targets")? {
            Response::Targets(t) => Ok(t),
            other => Err(unexpected("list-targets", other)),
        }
    }

    pub fn status(&mut self) -> Result<DaemonStatus, ClientError> {
        match self.call(&Request::Status, "status")? {
            Response::Status(s) => Ok(s),
            other => Err(unexpected("status", other)),
        }
    }

    /// Sends raw bytes as a request and returns the raw reply (for tests of
    /// the daemon's input checks).
    pub fn call_raw(
        &mut self,
        bytes: &[u8],
        request: &'static str,
    ) -> Result<Vec<u8>, ClientError> {
        let deadline = Instant::now() + self.timeout;
        let mut loan = self
            .client
            .loan_slice_uninit(bytes.len())
            .map_err(|e| ClientError::Transport(format!("loaning a request: {e:?}")))?;
        for (d, s) in loan.payload_mut().iter_mut().zip(bytes) {
            d.write(*s);
        }
        // SAFETY: every element was written just above.
        let pending = unsafe { loan.assume_init() }
            .send()
            .map_err(|e| ClientError::Transport(format!("sending a request: {e:?}")))?;
        // A daemon without a listener yet is the same as no daemon.
        let _ = self.wake_server.notify();
        loop {
            let reply = pending
                .receive()
                .map_err(|e| ClientError::Transport(format!("receiving a reply: {e:?}")))?;
            if let Some(r) = reply {
                return Ok(r.payload().to_vec());
            }
            let now = Instant::now();
            if now >= deadline {
                return Err(ClientError::Timeout {
                    instance: self.instance.as_str().into(),
                    request,
                    waited_ms: self.timeout.as_millis() as u64,
                });
            }
            // Woken by any reply of the daemon: one that came since the check
            // above has left its event pending, so it is never slept through.
            let _ = self.replies.timed_wait(|_| {}, deadline - now);
        }
    }

    fn call(&mut self, req: &Request, name: &'static str) -> Result<Response, ClientError> {
        let bytes = self.call_raw(&codec::encode_request(req), name)?;
        match codec::decode_response(&bytes)? {
            Response::Error(e) => Err(ClientError::Rejected(e)),
            r => Ok(r),
        }
    }
}

fn unexpected(request: &'static str, reply: Response) -> ClientError {
    ClientError::Unexpected {
        request,
        reply: format!("{reply:?}"),
    }
}
