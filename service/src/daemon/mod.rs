//! The tracking daemon: a control thread answering requests, and a fixed
//! pool of worker threads running the trackers (see `worker`).
//!
//! The control thread waits on an iceoryx2 wait set (control requests,
//! workers' completions, a cleanup interval, and SIGINT/SIGTERM), so it uses
//! no CPU while idle and shuts down cleanly, releasing its shared memory.

mod cadence;
pub mod config;
mod registry;
mod worker;

use std::collections::HashMap;
use std::sync::mpsc::{self, Receiver, SyncSender};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use anyhow::Context;
use ibri_proto::codec;
use ibri_proto::control::{CameraInfo, DaemonStatus, StartRequest, TargetInfo};
use ibri_proto::services::{self, Open};
use ibri_proto::{
    CameraName, ControlError, Instance, Rect, Request, Response, TargetId, TrackStatus,
};
use iceoryx2::active_request::ActiveRequest;
use iceoryx2::node::{Node, NodeState};
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::server::Server;
use iceoryx2::prelude::{
    ipc, AllocationStrategy, CallbackProgression, NodeBuilder, WaitSetBuilder,
};
use iceoryx2::waitset::WaitSetRunResult;
use tracing::{info, warn};

pub use config::{DaemonConfig, LogFormat};
use registry::Registry;
use worker::{Command, Completion, WorkerSetup};

type Request_ = ActiveRequest<ipc::Service, [u8], (), [u8], ()>;

/// How often the control thread wakes when nothing happens.
const TICK: Duration = Duration::from_millis(50);
/// Commands queued per worker.
const COMMAND_QUEUE: usize = 256;
/// Finished starts queued for the control thread.
const COMPLETION_QUEUE: usize = 1024;

struct WorkerHandle {
    commands: SyncSender<Command>,
    wake: Notifier<ipc::Service>,
    thread: JoinHandle<()>,
    targets: usize,
}

/// A start or re-initialise waiting for the camera's next frame.
struct Pending {
    target: TargetId,
    request: Request_,
    deadline: Instant,
    /// How long it was given (for the error).
    waited: Duration,
    camera: String,
    is_start: bool,
}

struct Daemon {
    config: DaemonConfig,
    instance: Instance,
    node: Node<ipc::Service>,
    registry: Registry,
    workers: Vec<WorkerHandle>,
    owner: HashMap<TargetId, usize>,
    pending: Vec<Pending>,
    next_target: u64,
    /// Leased targets: lease length and when it runs out.
    leases: HashMap<TargetId, (Duration, Instant)>,
    started: Instant,
    requests: u64,
    request_errors: u64,
    responses: Notifier<ipc::Service>,
}

/// Removes what processes of this instance that died left in shared memory
/// and the file system (a killed daemon, camera or client).
fn cleanup_dead_nodes(instance: &Instance) {
    let cfg = instance.config();
    let mut removed = 0;
    let _ = Node::<ipc::Service>::list(&cfg, |state| {
        if let NodeState::Dead(view) = state {
            if view.try_remove_stale_resources().is_ok() {
                removed += 1;
            }
        }
        CallbackProgression::Continue
    });
    if removed > 0 {
        info!(removed, "cleaned up resources of dead processes");
    }
}

/// Runs the daemon until SIGINT or SIGTERM.
pub fn run(config: DaemonConfig) -> anyhow::Result<()> {
    config.check_user()?;
    let instance = Instance::new(&config.instance)?;
    cleanup_dead_nodes(&instance);
    let node = NodeBuilder::new()
        .config(&instance.config())
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("creating the daemon's node: {e:?}"))?;
    let control = services::control(&node, &instance)?;
    let server: Server<ipc::Service, [u8], (), [u8], ()> = control
        .server_builder()
        .initial_max_slice_len(4096)
        .allocation_strategy(AllocationStrategy::PowerOfTwo)
        .create()
        .map_err(|e| {
            anyhow::anyhow!(
                "control server (is another daemon of instance '{}' running?): {e:?}",
                instance.as_str()
            )
        })?;
    let request_events = services::event(&node, &instance.control_request_event())?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("control listener: {e:?}"))?;
    let responses = services::event(&node, &instance.control_response_event())?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("control notifier: {e:?}"))?;
    let completions_event = services::event(&node, &instance.daemon_wake())?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("daemon listener: {e:?}"))?;

    let colornames = crate::resources::colornames(config.colornames.as_deref())?;
    let registry = Registry::default();
    // Bounded like every queue here: at most one completion per pending start.
    let (done_tx, done_rx) = mpsc::sync_channel::<Completion>(COMPLETION_QUEUE);
    let mut workers = Vec::new();
    for index in 0..config.worker_count() {
        let (tx, rx) = mpsc::sync_channel(COMMAND_QUEUE);
        let setup = WorkerSetup {
            index,
            instance: instance.clone(),
            commands: rx,
            completions: done_tx.clone(),
            registry: registry.clone(),
            colornames: colornames.clone(),
            max_frame_bytes: config.max_frame_bytes,
            source_lost_after: Duration::from_millis(config.source_lost_ms),
            frame_spin_ns: config.frame_spin_us.saturating_mul(1_000),
        };
        let thread = std::thread::Builder::new()
            .name(format!("ibri-worker-{index}"))
            .spawn(move || worker::run(setup))
            .context("spawning a worker")?;
        let wake = services::event(&node, &instance.worker_wake(index))?
            .notifier_builder()
            .create()
            .map_err(|e| anyhow::anyhow!("worker notifier: {e:?}"))?;
        workers.push(WorkerHandle {
            commands: tx,
            wake,
            thread,
            targets: 0,
        });
    }
    info!(
        instance = instance.as_str(),
        workers = workers.len(),
        pid = std::process::id(),
        vector_code = ibri_tracker::VectorIsa::in_use().name(),
        "daemon ready"
    );

    let mut d = Daemon {
        config,
        instance,
        node,
        registry,
        workers,
        owner: HashMap::new(),
        pending: Vec::new(),
        next_target: 1,
        leases: HashMap::new(),
        started: Instant::now(),
        requests: 0,
        request_errors: 0,
        responses,
    };
    let result = d.serve(&server, &request_events, &completions_event, &done_rx);
    d.shutdown();
    result
}

impl Daemon {
    fn serve(
        &mut self,
        server: &Server<ipc::Service, [u8], (), [u8], ()>,
        request_events: &iceoryx2::port::listener::Listener<ipc::Service>,
        completions_event: &iceoryx2::port::listener::Listener<ipc::Service>,
        done: &Receiver<Completion>,
    ) -> anyhow::Result<()> {
        let ws = WaitSetBuilder::new()
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("wait set: {e:?}"))?;
        let g1 = ws
            .attach_notification(request_events)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let g2 = ws
            .attach_notification(completions_event)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let cleanup_every = Duration::from_millis(self.config.cleanup_interval_ms.max(10));
        let mut last_cleanup = Instant::now();
        let mut cameras_lost = 0;
        loop {
            let r = ws
                .wait_and_process_once_with_timeout(
                    |id| {
                        if id.has_event_from(&g1) {
                            let _ = request_events.try_wait(|_| {});
                        }
                        if id.has_event_from(&g2) {
                            let _ = completions_event.try_wait(|_| {});
                        }
                        CallbackProgression::Continue
                    },
                    TICK,
                )
                .map_err(|e| anyhow::anyhow!("{e:?}"))?;
            if matches!(
                r,
                WaitSetRunResult::TerminationRequest | WaitSetRunResult::Interrupt
            ) {
                info!("termination requested");
                return Ok(());
            }
            loop {
                match server.receive() {
                    Ok(Some(req)) => self.handle(req),
                    Ok(None) => break,
                    Err(e) => {
                        warn!(error = ?e, "control receive failed");
                        break;
                    }
                }
            }
            while let Ok(c) = done.try_recv() {
                self.completed(c);
            }
            let lease_lapsed = self.expire();
            // Cleaning up takes 1-2 ms of a core (iceoryx2 reads every
            // node's files), which a frame due meanwhile on that core
            // waits for: so it runs when a process has likely died (its
            // camera went silent, its lease lapsed), and otherwise rarely.
            let lost = self.registry.lock().cameras_lost;
            if lease_lapsed || lost != cameras_lost || last_cleanup.elapsed() >= cleanup_every {
                cleanup_dead_nodes(&self.instance);
                last_cleanup = Instant::now();
                cameras_lost = lost;
            }
        }
    }

    fn respond(&mut self, req: Request_, response: &Response) {
        if matches!(response, Response::Error(_)) {
            self.request_errors += 1;
        }
        let bytes = codec::encode_response(response);
        match req.loan_slice_uninit(bytes.len()) {
            Ok(mut loan) => {
                for (d, s) in loan.payload_mut().iter_mut().zip(&bytes) {
                    d.write(*s);
                }
                // SAFETY: every element was written just above.
                if let Err(e) = unsafe { loan.assume_init() }.send() {
                    warn!(error = ?e, "cannot send a control response");
                }
            }
            Err(e) => warn!(error = ?e, "cannot loan a control response"),
        }
        let _ = self.responses.notify();
    }

    fn handle(&mut self, req: Request_) {
        self.requests += 1;
        let request = match codec::decode_request(req.payload()) {
            Ok(r) => r,
            Err(e) => {
                warn!(error = %e, "undecodable control request");
                return self.respond(
                    req,
                    &Response::Error(ControlError::BadRequest {
                        reason: e.to_string(),
                    }),
                );
            }
        };
        let reply = match request {
            Request::Start(s) => {
                let wait = self.first_frame_wait(s.wait_ms);
                match self.start(s) {
                    Ok((target, camera)) => return self.defer(target, req, camera, true, wait),
                    Err(e) => Response::Error(e),
                }
            }
            Request::Reinitialise { target, rect } => match self.reinitialise(target, rect) {
                Ok(camera) => {
                    let wait = self.first_frame_wait(None);
                    return self.defer(target, req, camera, false, wait);
                }
                Err(e) => Response::Error(e),
            },
            Request::Renew { target } => match self.leases.get_mut(&target) {
                Some((len, until)) => {
                    *until = Instant::now() + *len;
                    Response::Renewed { target }
                }
                None if self.owner.contains_key(&target) => Response::Renewed { target },
                None => Response::Error(ControlError::UnknownTarget { target }),
            },
            Request::Stop { target } => match self.stop(target) {
                Ok(()) => Response::Stopped { target },
                Err(e) => Response::Error(e),
            },
            Request::ListTargets => {
                Response::Targets(self.registry.lock().targets.values().cloned().collect())
            }
            Request::Status => Response::Status(self.status()),
        };
        if let Response::Error(e) = &reply {
            warn!(error = %e, "control request refused");
        }
        self.respond(req, &reply);
    }

    /// How long a start waits for the camera's first frame: the start
    /// timeout, cut to four fifths of what the client waits for the reply
    /// (the rest is the reply's way back), so that no start the client has
    /// given up on completes.
    fn first_frame_wait(&self, client_wait_ms: Option<u64>) -> Duration {
        let ms = client_wait_ms.map_or(self.config.start_timeout_ms, |c| {
            self.config.start_timeout_ms.min(c / 5 * 4)
        });
        Duration::from_millis(ms)
    }

    /// Answers later: when the worker has tried the camera's next frame, or
    /// when `wait` passes.
    fn defer(
        &mut self,
        target: TargetId,
        request: Request_,
        camera: String,
        is_start: bool,
        wait: Duration,
    ) {
        self.pending.push(Pending {
            target,
            request,
            deadline: Instant::now() + wait,
            waited: wait,
            camera,
            is_start,
        });
    }

    fn check_rect(rect: &Rect) -> Result<(), ControlError> {
        if !rect.is_finite() {
            return Err(ControlError::InvalidBox {
                reason: format!("{rect:?} is not finite"),
            });
        }
        if rect.width < 1.0 || rect.height < 1.0 {
            return Err(ControlError::InvalidBox {
                reason: format!("{rect:?} has a side shorter than 1 pixel"),
            });
        }
        Ok(())
    }

    /// A box in fractions of the frame: inside it, of positive size (its
    /// size in pixels is checked on the frame).
    fn check_fractions(rect: &Rect) -> Result<(), ControlError> {
        let inside = |lo: f64, len: f64| lo >= 0.0 && len > 0.0 && lo + len <= 1.0;
        if !rect.is_finite() || !inside(rect.x, rect.width) || !inside(rect.y, rect.height) {
            return Err(ControlError::InvalidBox {
                reason: format!("{rect:?} is not a positive box within 0..1 of the frame"),
            });
        }
        Ok(())
    }

    fn send(&mut self, worker: usize, cmd: Command) -> Result<(), ControlError> {
        let w = &self.workers[worker];
        w.commands
            .try_send(cmd)
            .map_err(|_| ControlError::TrackerFailed {
                reason: "worker queue full".into(),
            })?;
        let _ = w.wake.notify();
        Ok(())
    }

    fn start(&mut self, s: StartRequest) -> Result<(TargetId, String), ControlError> {
        let camera = CameraName::new(&s.camera).map_err(|e| ControlError::InvalidName {
            reason: e.to_string(),
        })?;
        if s.normalized {
            Self::check_fractions(&s.rect)?;
        } else {
            Self::check_rect(&s.rect)?;
        }
        let preset = s
            .preset
            .clone()
            .unwrap_or_else(|| self.config.default_preset.clone());
        let overrides: Vec<String> = s
            .overrides
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        let params = ibri_tracker::presets::load(&preset, &overrides).map_err(|e| {
            ControlError::BadPreset {
                preset: preset.clone(),
                reason: e.to_string(),
            }
        })?;
        let (targets, in_use) = {
            let reg = self.registry.lock();
            (reg.targets.len(), reg.cameras.contains_key(camera.as_str()))
        };
        let cameras = self.registry.lock().cameras.len();
        if targets >= self.config.max_targets {
            return Err(ControlError::TooManyTargets {
                limit: self.config.max_targets,
            });
        }
        if !in_use && cameras >= self.config.max_cameras {
            return Err(ControlError::TooManyCameras {
                limit: self.config.max_cameras,
            });
        }
        if services::frames(&self.node, &self.instance, &camera, Open::Existing).is_err() {
            return Err(ControlError::UnknownCamera { camera: s.camera });
        }
        let target = TargetId(self.next_target);
        self.next_target += 1;
        let worker = (0..self.workers.len())
            .min_by_key(|&i| self.workers[i].targets)
            .unwrap_or(0);
        self.send(
            worker,
            Command::Start {
                target,
                camera,
                params: Box::new(params),
                rect: s.rect,
                normalized: s.normalized,
            },
        )?;
        self.workers[worker].targets += 1;
        self.owner.insert(target, worker);
        if let Some(ms) = s.lease_ms {
            let len = Duration::from_millis(ms);
            self.leases.insert(target, (len, Instant::now() + len));
        }
        let name = s.name.unwrap_or_else(|| format!("target-{target}"));
        let mut reg = self.registry.lock();
        reg.cameras
            .entry(camera.to_string())
            .or_insert_with(|| CameraInfo {
                name: camera.to_string(),
                targets: 0,
                frames_received: 0,
                frames_rejected: 0,
            })
            .targets += 1;
        reg.targets.insert(
            target,
            TargetInfo {
                target,
                name,
                camera: camera.to_string(),
                preset,
                worker,
                status: TrackStatus::Starting,
                rect: s.rect,
                confidence: 0.0,
                frames_processed: 0,
                frames_skipped: 0,
                last_frame_sequence: 0,
                frame_width: 0,
                frame_height: 0,
            },
        );
        info!(target = target.0, camera = %camera, "start requested");
        Ok((target, camera.to_string()))
    }

    fn reinitialise(&mut self, target: TargetId, rect: Rect) -> Result<String, ControlError> {
        let worker = *self
            .owner
            .get(&target)
            .ok_or(ControlError::UnknownTarget { target })?;
        Self::check_rect(&rect)?;
        self.send(worker, Command::Reinitialise { target, rect })?;
        let camera = self
            .registry
            .lock()
            .targets
            .get(&target)
            .map(|t| t.camera.clone())
            .unwrap_or_default();
        Ok(camera)
    }

    fn forget(&mut self, target: TargetId) {
        self.leases.remove(&target);
        if let Some(w) = self.owner.remove(&target) {
            self.workers[w].targets = self.workers[w].targets.saturating_sub(1);
        }
        let mut reg = self.registry.lock();
        if let Some(info) = reg.targets.remove(&target) {
            if let Some(c) = reg.cameras.get_mut(&info.camera) {
                c.targets = c.targets.saturating_sub(1);
                if c.targets == 0 {
                    reg.cameras.remove(&info.camera);
                }
            }
        }
    }

    fn stop(&mut self, target: TargetId) -> Result<(), ControlError> {
        let worker = *self
            .owner
            .get(&target)
            .ok_or(ControlError::UnknownTarget { target })?;
        self.send(worker, Command::Stop { target })?;
        self.forget(target);
        self.pending.retain(|p| p.target != target);
        Ok(())
    }

    fn completed(&mut self, c: Completion) {
        let Some(i) = self.pending.iter().position(|p| p.target == c.target) else {
            return;
        };
        let p = self.pending.swap_remove(i);
        let reply = match (c.result, p.is_start) {
            (Ok(()), true) => Response::Started { target: c.target },
            (Ok(()), false) => Response::Reinitialised { target: c.target },
            (Err(e), is_start) => {
                if is_start {
                    self.forget(c.target);
                }
                warn!(target = c.target.0, error = %e, "start refused");
                Response::Error(e)
            }
        };
        self.respond(p.request, &reply);
    }

    /// Starts whose camera sent no frame in time fail with `NoFrames`;
    /// leased targets not renewed in time stop (true if one did).
    fn expire(&mut self) -> bool {
        let now = Instant::now();
        let lapsed: Vec<TargetId> = self
            .leases
            .iter()
            .filter(|(_, (_, until))| *until <= now)
            .map(|(t, _)| *t)
            .collect();
        let any_lapsed = !lapsed.is_empty();
        for target in lapsed {
            info!(target = target.0, "lease expired; stopping");
            let _ = self.stop(target);
        }
        let mut i = 0;
        while i < self.pending.len() {
            if self.pending[i].deadline > now {
                i += 1;
                continue;
            }
            let p = self.pending.swap_remove(i);
            if p.is_start {
                if let Some(&w) = self.owner.get(&p.target) {
                    let _ = self.send(w, Command::Stop { target: p.target });
                }
                self.forget(p.target);
            }
            let e = ControlError::NoFrames {
                camera: p.camera.clone(),
                waited_ms: p.waited.as_millis() as u64,
            };
            warn!(target = p.target.0, error = %e, "start timed out");
            self.respond(p.request, &Response::Error(e));
        }
        any_lapsed
    }

    fn status(&self) -> DaemonStatus {
        let reg = self.registry.lock();
        DaemonStatus {
            instance: self.instance.as_str().into(),
            pid: std::process::id(),
            workers: self.workers.len(),
            uptime_ms: self.started.elapsed().as_millis() as u64,
            cameras: reg.cameras.values().cloned().collect(),
            targets: reg.targets.len(),
            requests: self.requests,
            request_errors: self.request_errors,
            frames_received: reg.frames_received,
            frames_rejected: reg.frames_rejected,
            frames_out_of_order: reg.frames_out_of_order,
            frames_bad_timestamp: reg.frames_bad_timestamp,
            updates_published: reg.updates_published,
        }
    }

    fn shutdown(&mut self) {
        for p in std::mem::take(&mut self.pending) {
            self.respond(p.request, &Response::Error(ControlError::ShuttingDown));
        }
        for w in &self.workers {
            let _ = w.commands.send(Command::Shutdown);
            let _ = w.wake.notify();
        }
        for w in std::mem::take(&mut self.workers) {
            let _ = w.thread.join();
        }
        info!("daemon stopped");
    }
}
