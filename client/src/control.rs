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

/// A connection to a daemon's control service.
pub struct Client {
    instance: Instance,
    timeout: Duration,
    client: IoxClient<ipc::Service, [u8], (), [u8], ()>,
    wake_server: Notifier<ipc::Service>,
    replies: Listener<ipc::Service>,
    _node: Node<ipc::Service>,
}

impl std::fmt::Debug for Client {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Client")
            .field("instance", &self.instance)
            .field("timeout", &self.timeout)
            .finish()
    }
}

impl Client {
    /// Connects to the control service of `instance`. This succeeds whether
    /// or not the daemon runs; calls then time out until it answers, and a
    /// restarted daemon is picked up without reconnecting.
    pub fn connect(instance: &Instance) -> Result<Client, ClientError> {
        let node = crate::node(instance)?;
        let service = services::control(&node, instance)?;
        let client = service
            .client_builder()
            .initial_max_slice_len(256)
            .allocation_strategy(AllocationStrategy::PowerOfTwo)
            .create()
            .map_err(|e| ClientError::Transport(format!("control client: {e:?}")))?;
        let wake_server = services::event(&node, &instance.control_request_event())?
            .notifier_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("control notifier: {e:?}")))?;
        let replies = services::event(&node, &instance.control_response_event())?
            .listener_builder()
            .create()
            .map_err(|e| ClientError::Transport(format!("control listener: {e:?}")))?;
        Ok(Client {
            instance: instance.clone(),
            timeout: DEFAULT_TIMEOUT,
            client,
            wake_server,
            replies,
            _node: node,
        })
    }

    /// Sets how long each call waits for its reply.
    pub fn with_timeout(mut self, timeout: Duration) -> Client {
        self.timeout = timeout;
        self
    }

    /// Starts tracking `rect` on the next frame of `camera`; `preset` is a
    /// built-in preset name (the daemon's default when `None`).
    pub fn start(
        &mut self,
        camera: &str,
        rect: Rect,
        preset: Option<&str>,
        name: Option<&str>,
    ) -> Result<TargetId, ClientError> {
        self.start_leased(camera, rect, preset, name, None)
    }

    /// Like [`Client::start`], with a lease: the daemon stops the target
    /// unless [`Client::renew`] is called within `lease` each time.
    pub fn start_leased(
        &mut self,
        camera: &str,
        rect: Rect,
        preset: Option<&str>,
        name: Option<&str>,
        lease: Option<Duration>,
    ) -> Result<TargetId, ClientError> {
        let req = Request::Start(StartRequest {
            camera: camera.into(),
            rect,
            preset: preset.map(Into::into),
            name: name.map(Into::into),
            lease_ms: lease.map(|d| d.as_millis() as u64),
        });
        match self.call(&req, "start")? {
            Response::Started { target } => Ok(target),
            other => Err(unexpected("start", other)),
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
            // Woken by any reply of the daemon; re-checked above.
            let _ = self
                .replies
                .timed_wait(|_| {}, (deadline - now).min(Duration::from_millis(50)));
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
