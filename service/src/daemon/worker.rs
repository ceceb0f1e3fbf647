//! A tracker worker: one thread that owns some targets, reads each of their
//! cameras' newest frame in place from shared memory, runs their trackers and
//! publishes one update per target per processed frame.
//!
//! iceoryx2 ports are bound to their thread, so each worker has its own
//! node, subscribers, publisher and wait set; commands arrive on a bounded
//! channel with an event to wake the worker.

use std::cell::Cell;
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::Arc;
use std::time::{Duration, Instant};

use ibri_proto::services::{self, Open};
use ibri_proto::{
    clock, CameraName, ControlError, FrameHeader, Instance, Rect, TargetId, Telemetry, TrackStatus,
    TrackUpdate,
};
use iceoryx2::identifiers::UniquePublisherId;
use iceoryx2::node::Node;
use iceoryx2::port::listener::Listener;
use iceoryx2::port::notifier::Notifier;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::prelude::{ipc, CallbackProgression, SignalHandlingMode, WaitSetBuilder};
use tracing::{error, info, warn};

use super::cadence::{soonest, Cadence};
use super::registry::Registry;
use ibri_tracker::{ColorNames, Frame, Params, Tracker, TrackerError};

/// Capture times older than this are implausible (a minute, in ns).
const STALE_CAPTURE_NS: u64 = 60_000_000_000;
/// How often an idle worker looks at its command queue anyway.
const TICK: Duration = Duration::from_millis(100);
/// The wait set rounds its timeout up to whole milliseconds (epoll), so a
/// worker that must be awake at a given time waits until this much before
/// it, then sleeps the rest precisely.
const WAIT_GRAIN: Duration = Duration::from_millis(1);

/// Work for a worker.
#[derive(Debug)]
pub(crate) enum Command {
    Start {
        target: TargetId,
        camera: CameraName,
        params: Box<Params>,
        rect: Rect,
        /// `rect` is in fractions of the frame.
        normalized: bool,
    },
    Reinitialise {
        target: TargetId,
        rect: Rect,
    },
    Stop {
        target: TargetId,
    },
    Shutdown,
}

/// A start or re-initialise that finished (or failed) on a frame.
#[derive(Debug)]
pub(crate) struct Completion {
    pub target: TargetId,
    pub result: Result<(), ControlError>,
}

/// Everything a worker thread needs, sent to it at spawn.
pub(crate) struct WorkerSetup {
    pub index: usize,
    pub instance: Instance,
    pub commands: Receiver<Command>,
    pub completions: SyncSender<Completion>,
    pub registry: Registry,
    pub colornames: Arc<ColorNames>,
    pub max_frame_bytes: u64,
    /// A camera silent this long has its targets reported `source-lost`.
    pub source_lost_after: Duration,
    /// Half the width of the window around a camera's next due frame in
    /// which the worker stays awake (ns; 0: it sleeps until the event).
    pub frame_spin_ns: u64,
}

struct CameraPorts {
    name: CameraName,
    subscriber: Subscriber<ipc::Service, [u8], FrameHeader>,
    listener: Listener<ipc::Service>,
    /// When the last frame arrived, and whether the silence was reported.
    last_frame: Cell<Instant>,
    lost: Cell<bool>,
    /// The camera process that sent the last frame (a restarted camera
    /// counts its frames from 1 again).
    origin: Cell<Option<UniquePublisherId>>,
    /// Sequence number of the last frame taken.
    last_sequence: Cell<Option<u64>>,
    /// When its next frame is due.
    cadence: Cell<Cadence>,
}

struct Target {
    id: TargetId,
    camera: CameraName,
    params: Box<Params>,
    tracker: Option<Tracker>,
    /// A box to (re)start from on the next frame.
    pending: Option<Rect>,
    /// `pending` is in fractions of the frame.
    pending_normalized: bool,
    last_sequence: Option<u64>,
    processed: u64,
    skipped: u64,
}

/// The worker's ports besides its cameras.
struct Ports {
    updates: Publisher<ipc::Service, TrackUpdate, ()>,
    updates_event: Notifier<ipc::Service>,
    done_event: Notifier<ipc::Service>,
    node: Node<ipc::Service>,
}

/// The worker's ports, and the listener that wakes it for commands.
fn ports(setup: &WorkerSetup) -> anyhow::Result<(Ports, Listener<ipc::Service>)> {
    let node = iceoryx2::prelude::NodeBuilder::new()
        .config(&setup.instance.config())
        .create::<ipc::Service>()
        .map_err(|e| anyhow::anyhow!("worker node: {e:?}"))?;
    let tracks = services::tracks(&node, &setup.instance)?;
    let updates = tracks
        .publisher_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("track publisher: {e:?}"))?;
    let updates_event = services::event(&node, &setup.instance.tracks_event())?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("track notifier: {e:?}"))?;
    let done_event = services::event(&node, &setup.instance.daemon_wake())?
        .notifier_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("daemon notifier: {e:?}"))?;
    let wake = services::event(&node, &setup.instance.worker_wake(setup.index))?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("worker listener: {e:?}"))?;
    Ok((
        Ports {
            updates,
            updates_event,
            done_event,
            node,
        },
        wake,
    ))
}

fn open_camera(
    node: &Node<ipc::Service>,
    instance: &Instance,
    name: &CameraName,
) -> anyhow::Result<CameraPorts> {
    let service = services::frames(node, instance, name, Open::Existing)?;
    // The listener first: a camera that sees our subscriber may publish at
    // once, and its wake-up must not be lost.
    let listener = services::event(node, &instance.frames_event(name))?
        .listener_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("frame listener: {e:?}"))?;
    let subscriber = service
        .subscriber_builder()
        .create()
        .map_err(|e| anyhow::anyhow!("frame subscriber: {e:?}"))?;
    // Connect at once, so that the camera's next frame reaches us.
    let _ = subscriber.receive();
    Ok(CameraPorts {
        name: *name,
        subscriber,
        listener,
        last_frame: Cell::new(Instant::now()),
        lost: Cell::new(false),
        origin: Cell::new(None),
        last_sequence: Cell::new(None),
        cadence: Cell::new(Cadence::default()),
    })
}

/// The worker thread's body.
pub(crate) fn run(setup: WorkerSetup) {
    let (ports, wake) = match ports(&setup) {
        Ok(p) => p,
        Err(e) => {
            warn!(worker = setup.index, error = %e, "worker cannot start");
            return;
        }
    };
    #[cfg(debug_assertions)]
    let panic_camera = std::env::var("IBRI_PANIC_CAMERA")
        .ok()
        .and_then(|name| CameraName::new(&name).ok());
    #[cfg(debug_assertions)]
    if let Some(camera) = panic_camera {
        warn!(worker = setup.index, %camera, "fault injection: this camera's tracker updates panic");
    }
    let mut w = Worker {
        setup,
        ports,
        targets: Vec::new(),
        shutdown: false,
        #[cfg(debug_assertions)]
        panic_camera,
    };
    let mut cameras: Vec<CameraPorts> = Vec::new();
    while !w.shutdown {
        if let Err(e) = w.serve(&wake, &cameras) {
            warn!(worker = w.setup.index, error = %e, "worker wait failed");
            std::thread::sleep(TICK);
        }
        // Open the cameras new targets need, close those no target uses.
        cameras.retain(|c| w.targets.iter().any(|t| t.camera == c.name));
        let wanted: Vec<CameraName> = w.targets.iter().map(|t| t.camera).collect();
        for name in wanted {
            if cameras.iter().any(|c| c.name == name) {
                continue;
            }
            match open_camera(&w.ports.node, &w.setup.instance, &name) {
                Ok(c) => cameras.push(c),
                Err(e) => {
                    warn!(camera = %name, error = %e, "cannot open camera");
                    let failed: Vec<TargetId> = w
                        .targets
                        .iter()
                        .filter(|t| t.camera == name)
                        .map(|t| t.id)
                        .collect();
                    for id in failed {
                        w.complete(
                            id,
                            Err(ControlError::UnknownCamera {
                                camera: name.to_string(),
                            }),
                        );
                    }
                    w.targets.retain(|t| t.camera != name);
                }
            }
        }
    }
}

struct Worker {
    setup: WorkerSetup,
    ports: Ports,
    targets: Vec<Target>,
    shutdown: bool,
    /// Debug builds only: the camera whose targets' updates panic
    /// (`IBRI_PANIC_CAMERA`), so that a multi-process test can show what a
    /// tracker's bug costs (tests/tests/faults.rs); no input is known to
    /// make a tracker panic.
    #[cfg(debug_assertions)]
    panic_camera: Option<CameraName>,
}

impl Worker {
    /// Waits for frames and commands until the set of cameras must change.
    fn serve(
        &mut self,
        wake: &Listener<ipc::Service>,
        cameras: &[CameraPorts],
    ) -> anyhow::Result<()> {
        let ws = WaitSetBuilder::new()
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| anyhow::anyhow!("wait set: {e:?}"))?;
        let wake_guard = ws
            .attach_notification(wake)
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let guards = cameras
            .iter()
            .map(|c| ws.attach_notification(&c.listener))
            .collect::<Result<Vec<_>, _>>()
            .map_err(|e| anyhow::anyhow!("{e:?}"))?;
        let wait = |timeout: Duration| -> anyhow::Result<()> {
            ws.wait_and_process_once_with_timeout(
                |id| {
                    // Drain what woke us, or the wait set would spin.
                    if id.has_event_from(&wake_guard) {
                        let _ = wake.try_wait(|_| {});
                    }
                    for (c, g) in cameras.iter().zip(&guards) {
                        if id.has_event_from(g) {
                            let _ = c.listener.try_wait(|_| {});
                        }
                    }
                    CallbackProgression::Continue
                },
                timeout,
            )
            .map(|_| ())
            .map_err(|e| anyhow::anyhow!("{e:?}"))
        };
        loop {
            let now = clock::monotonic_ns();
            let window = (self.setup.frame_spin_ns > 0)
                .then(|| {
                    let half = self.setup.frame_spin_ns;
                    let windows = cameras.iter().filter_map(|c| c.cadence.get().window(half));
                    soonest(windows, now)
                })
                .flatten();
            match window {
                Some((start, end)) => {
                    let ahead = Duration::from_nanos(start.saturating_sub(now));
                    if ahead > WAIT_GRAIN {
                        wait((ahead - WAIT_GRAIN).min(TICK))?;
                    } else {
                        std::thread::sleep(ahead);
                        spin_until_frame(cameras, end);
                    }
                }
                None => wait(TICK)?,
            }
            let mut changed = self.commands();
            for cam in cameras {
                self.frames(cam);
                if !cam.lost.get() && cam.last_frame.get().elapsed() >= self.setup.source_lost_after
                {
                    cam.lost.set(true);
                    self.source_lost(cam);
                }
            }
            changed |= self
                .targets
                .iter()
                .any(|t| !cameras.iter().any(|c| c.name == t.camera));
            if changed || self.shutdown {
                return Ok(());
            }
        }
    }

    /// Applies queued commands; true when the set of cameras may change.
    fn commands(&mut self) -> bool {
        let mut changed = false;
        while let Ok(cmd) = self.setup.commands.try_recv() {
            match cmd {
                Command::Start {
                    target,
                    camera,
                    params,
                    rect,
                    normalized,
                } => {
                    self.targets.push(Target {
                        id: target,
                        camera,
                        params,
                        tracker: None,
                        pending: Some(rect),
                        pending_normalized: normalized,
                        last_sequence: None,
                        processed: 0,
                        skipped: 0,
                    });
                    changed = true;
                }
                Command::Reinitialise { target, rect } => {
                    if let Some(t) = self.targets.iter_mut().find(|t| t.id == target) {
                        t.pending = Some(rect);
                        t.pending_normalized = false;
                    }
                }
                Command::Stop { target } => {
                    if let Some(i) = self.targets.iter().position(|t| t.id == target) {
                        let t = self.targets.remove(i);
                        let rect = t.tracker.as_ref().map(Tracker::rect).unwrap_or_default();
                        let update = TrackUpdate {
                            target: t.id,
                            camera: t.camera,
                            frame_sequence: t.last_sequence.unwrap_or(0),
                            rect,
                            status_code: TrackStatus::Stopped as u32,
                            ..TrackUpdate::default()
                        };
                        self.publish(update);
                        info!(target = t.id.0, camera = %t.camera, "target stopped");
                        changed = true;
                    }
                }
                Command::Shutdown => self.shutdown = true,
            }
        }
        changed
    }

    fn complete(&self, target: TargetId, result: Result<(), ControlError>) {
        if self
            .setup
            .completions
            .try_send(Completion { target, result })
            .is_err()
        {
            warn!(
                target = target.0,
                "completion queue full; the start will time out"
            );
        }
        let _ = self.ports.done_event.notify();
    }

    fn publish(&self, mut update: TrackUpdate) {
        update.telemetry.box_publish_ns = clock::monotonic_ns();
        match self.ports.updates.send_copy(update) {
            Ok(_) => {
                let _ = self.ports.updates_event.notify();
                self.setup.registry.lock().updates_published += 1;
            }
            Err(e) => warn!(target = update.target.0, error = ?e, "cannot publish update"),
        }
    }

    /// Reports every running target of a silent camera as `source-lost`,
    /// once; they resume from their last state when frames return.
    fn source_lost(&self, cam: &CameraPorts) {
        warn!(camera = %cam.name, silent_ms = cam.last_frame.get().elapsed().as_millis() as u64, "camera lost");
        self.setup.registry.lock().cameras_lost += 1;
        for t in self.targets.iter().filter(|t| t.camera == cam.name) {
            let Some(tracker) = &t.tracker else { continue };
            if let Some(info) = self.setup.registry.lock().targets.get_mut(&t.id) {
                info.status = TrackStatus::SourceLost;
            }
            self.publish(TrackUpdate {
                target: t.id,
                camera: t.camera,
                frame_sequence: t.last_sequence.unwrap_or(0),
                rect: tracker.rect(),
                status_code: TrackStatus::SourceLost as u32,
                ..TrackUpdate::default()
            });
        }
    }

    /// Takes the camera's newest frame (older queued ones are skipped) and
    /// runs every target of this worker that follows it.
    fn frames(&mut self, cam: &CameraPorts) {
        let mut newest = None;
        let mut received = 0u64;
        loop {
            match cam.subscriber.receive() {
                Ok(Some(s)) => {
                    received += 1;
                    newest = Some(s);
                }
                Ok(None) => break,
                Err(e) => {
                    warn!(camera = %cam.name, error = ?e, "receive failed");
                    break;
                }
            }
        }
        let Some(sample) = newest else { return };
        let receive_ns = clock::monotonic_ns();
        cam.last_frame.set(Instant::now());
        if cam.lost.replace(false) {
            info!(camera = %cam.name, "camera back");
        }
        let origin = sample.origin();
        if cam
            .origin
            .replace(Some(origin))
            .is_some_and(|o| o != origin)
        {
            // A new camera process numbers its frames afresh.
            info!(camera = %cam.name, "camera restarted");
            cam.last_sequence.set(None);
            // It keeps its own rate and phase.
            cam.cadence.set(Cadence::default());
            for t in self.targets.iter_mut().filter(|t| t.camera == cam.name) {
                t.last_sequence = None;
            }
        }
        let header = *sample.user_header();
        let payload = sample.payload();
        let layout = match header.validate(payload.len(), self.setup.max_frame_bytes) {
            Ok(l) => l,
            Err(e) => {
                warn!(camera = %cam.name, sequence = header.sequence, error = %e, "frame rejected");
                let mut reg = self.setup.registry.lock();
                reg.frames_received += received;
                reg.frames_rejected += 1;
                if let Some(c) = reg.cameras.get_mut(cam.name.as_str()) {
                    c.frames_received += received;
                    c.frames_rejected += 1;
                }
                return;
            }
        };
        // Sequence numbers must increase; capture times must be plausible.
        let in_order = cam
            .last_sequence
            .get()
            .is_none_or(|last| header.sequence > last);
        let now_ns = clock::monotonic_ns();
        let plausible =
            header.capture_ns <= now_ns && now_ns - header.capture_ns <= STALE_CAPTURE_NS;
        {
            let mut reg = self.setup.registry.lock();
            reg.frames_received += received;
            reg.frames_out_of_order += !in_order as u64;
            reg.frames_bad_timestamp += !plausible as u64;
            if let Some(c) = reg.cameras.get_mut(cam.name.as_str()) {
                c.frames_received += received;
            }
        }
        if !plausible {
            warn!(camera = %cam.name, sequence = header.sequence, capture_ns = header.capture_ns, "implausible capture time");
        }
        if !in_order {
            warn!(camera = %cam.name, sequence = header.sequence, last = cam.last_sequence.get(), "frame out of order, ignored");
            return;
        }
        cam.last_sequence.set(Some(header.sequence));
        let mut cadence = cam.cadence.get();
        cadence.observe(header.sequence, header.publish_ns);
        cam.cadence.set(cadence);
        let frame = match Frame::new(
            payload,
            layout.width,
            layout.height,
            layout.stride,
            layout.format,
        ) {
            Ok(f) => f,
            Err(e) => {
                warn!(camera = %cam.name, error = %e, "frame rejected");
                return;
            }
        };
        let base = Telemetry {
            capture_ns: header.capture_ns,
            publish_ns: header.publish_ns,
            receive_ns,
            ..Telemetry::default()
        };
        let mut failed = Vec::new();
        for i in 0..self.targets.len() {
            if self.targets[i].camera != cam.name {
                continue;
            }
            if let Some(update) = self.track(i, &frame, header.sequence, base, &mut failed) {
                self.publish(update);
            }
        }
        self.targets.retain(|t| !failed.contains(&t.id));
    }

    /// One target on one frame: start, re-initialise or update.
    fn track(
        &mut self,
        i: usize,
        frame: &Frame<'_>,
        sequence: u64,
        base: Telemetry,
        failed: &mut Vec<TargetId>,
    ) -> Option<TrackUpdate> {
        let t = &mut self.targets[i];
        let mut telemetry = base;
        telemetry.processing_start_ns = clock::monotonic_ns();
        let (rect, status, confidence, peak, scale) = if let Some(rect) = t.pending.take() {
            let rect = if t.pending_normalized {
                rect.from_fractions(frame.width(), frame.height())
            } else {
                rect
            };
            // The tracker judges the box on this frame.
            let colornames = self.setup.colornames.clone();
            let started = contained(t.id, || {
                Tracker::with_colornames(&t.params, colornames, frame, rect)
            });
            let result = match started {
                Err(reason) => Err(ControlError::TrackerFailed { reason }),
                Ok(Ok(tracker)) => Ok(tracker),
                Ok(Err(TrackerError::OutsideFrame {
                    rect,
                    width,
                    height,
                })) => Err(ControlError::BoxOutsideFrame {
                    rect,
                    width: width as u32,
                    height: height as u32,
                }),
                Ok(Err(e @ TrackerError::Params(_))) => Err(ControlError::TrackerFailed {
                    reason: e.to_string(),
                }),
                Ok(Err(e)) => Err(ControlError::InvalidBox {
                    reason: e.to_string(),
                }),
            };
            let id = t.id;
            match result {
                Ok(tracker) => {
                    t.tracker = Some(tracker);
                    // A new tracker starts on the newest frame; for a new
                    // target the frames before it that arrived are skipped.
                    // Every frame of the camera before its first counts as
                    // skipped, whether or not this worker took it.
                    if t.last_sequence.is_none() {
                        telemetry.skipped_frames = sequence.saturating_sub(1);
                    } else if let Some(last) = t.last_sequence.filter(|&l| sequence > l) {
                        telemetry.skipped_frames = sequence - last - 1;
                    }
                    t.skipped += telemetry.skipped_frames;
                    t.last_sequence = Some(sequence);
                    t.processed += 1;
                    info!(target = id.0, camera = %t.camera, ?rect, "target started");
                    self.complete(id, Ok(()));
                }
                Err(e) => {
                    // A failed start removes the target; a failed
                    // re-initialise keeps the running tracker.
                    if t.tracker.is_none() {
                        failed.push(id);
                    }
                    self.complete(id, Err(e));
                    return None;
                }
            }
            (rect, TrackStatus::Tracking, 0.0, 0.0, 1.0)
        } else {
            let tracker = t.tracker.as_mut()?;
            if let Some(last) = t.last_sequence {
                if sequence <= last {
                    return None;
                }
                telemetry.skipped_frames = sequence - last - 1;
            }
            let before = tracker.rect();
            #[cfg(debug_assertions)]
            let injected = self.panic_camera == Some(t.camera);
            let estimate = contained(t.id, || {
                #[cfg(debug_assertions)]
                if injected {
                    panic!("injected by IBRI_PANIC_CAMERA");
                }
                tracker.update(frame)
            });
            t.last_sequence = Some(sequence);
            t.processed += 1;
            t.skipped += telemetry.skipped_frames;
            match estimate {
                Ok(e) => {
                    telemetry.features_ns = e.times.features.as_nanos() as u64;
                    telemetry.fft_ns = e.times.fft.as_nanos() as u64;
                    telemetry.detection_ns = e.times.detection.as_nanos() as u64;
                    telemetry.scale_ns = e.times.scale.as_nanos() as u64;
                    telemetry.training_ns = e.times.training.as_nanos() as u64;
                    (e.rect, e.status, e.confidence, e.peak, e.scale)
                }
                // The tracker's state is suspect: it is dropped, and the
                // target reported lost at its last box (once; re-initialise
                // starts a new tracker).
                Err(_) => {
                    t.tracker = None;
                    (before, TrackStatus::Lost, 0.0, 0.0, 1.0)
                }
            }
        };
        telemetry.processing_end_ns = clock::monotonic_ns();
        let t = &self.targets[i];
        {
            let mut reg = self.setup.registry.lock();
            if let Some(info) = reg.targets.get_mut(&t.id) {
                info.status = status;
                info.rect = rect;
                info.confidence = confidence;
                info.frames_processed = t.processed;
                info.frames_skipped = t.skipped;
                info.last_frame_sequence = sequence;
                info.frame_width = frame.width() as u32;
                info.frame_height = frame.height() as u32;
            }
        }
        Some(TrackUpdate {
            target: t.id,
            camera: t.camera,
            frame_sequence: sequence,
            rect,
            status_code: status as u32,
            confidence,
            peak,
            frame_width: frame.width() as u32,
            frame_height: frame.height() as u32,
            reserved: 0,
            scale,
            telemetry,
        })
    }
}

/// Runs a call into target `target`'s tracker, so that a panic there (a
/// bug) costs that target only, not this worker and its other targets;
/// the panic's message is logged and returned.
fn contained<T>(target: TargetId, call: impl FnOnce() -> T) -> Result<T, String> {
    std::panic::catch_unwind(std::panic::AssertUnwindSafe(call)).map_err(|panic| {
        let message = (panic.downcast_ref::<&str>().map(|m| m.to_string()))
            .or_else(|| panic.downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "a panic".into());
        error!(target = target.0, panic = %message, "tracker failed");
        format!("the tracker failed: {message}")
    })
}

/// Stays awake until a frame waits on one of the cameras or the clock
/// reaches `end_ns` (see `cadence`). It yields rather than spins: on a
/// 2-core machine the camera may need this core to publish the very frame
/// waited for (docs/service.md, "Waiting for frames": a pure spin's p99 was 277-419 us
/// with most window widths). Frames found here still raise their event;
/// the next wait drains it and finds nothing more to take.
fn spin_until_frame(cameras: &[CameraPorts], end_ns: u64) {
    while clock::monotonic_ns() < end_ns {
        if cameras
            .iter()
            .any(|c| c.subscriber.has_samples().unwrap_or(false))
        {
            return;
        }
        std::thread::yield_now();
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_panicking_tracker_call_is_contained_and_its_message_returned() {
        assert_eq!(contained(TargetId(1), || 7), Ok(7));
        let literal = contained(TargetId(1), || -> u32 { panic!("scale limits crossed") });
        assert_eq!(
            literal.unwrap_err(),
            "the tracker failed: scale limits crossed"
        );
        let formatted = contained(TargetId(2), || -> u32 {
            panic!("index {} out of range", 9)
        });
        assert_eq!(
            formatted.unwrap_err(),
            "the tracker failed: index 9 out of range"
        );
    }
}
