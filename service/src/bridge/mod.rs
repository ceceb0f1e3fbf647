//! `ibri mavlink`: the daemon as a MAVLink camera component, so that a
//! ground station (through the autopilot's router) selects and follows
//! targets with the camera protocol's tracking commands.
//!
//! One thread reads the MAVLink link and hands messages over a channel;
//! the bridge loop owns the client ports (iceoryx2 ports stay on one
//! thread), answers each command with its `COMMAND_ACK`, follows its
//! target's updates and sends `CAMERA_TRACKING_IMAGE_STATUS` at the
//! requested rate. Its target is leased, so a dead bridge leaves nothing
//! running; a restarted daemon gets the target back from its last box.

mod messages;

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{self, Receiver};
use std::sync::Arc;
use std::time::{Duration, Instant};

use anyhow::Context;
use hdrhistogram::Histogram;
use ibri_client::{ClientError, Connection, Control, Updates};
use ibri_proto::{clock, ControlError, Instance, Rect, TargetId, TrackStatus, TrackUpdate};
use mavlink::dialects::common::{MavCmd, MavMessage, MavResult, COMMAND_LONG_DATA};
use mavlink::{MavConnection, MavHeader};
use tracing::{debug, info, warn};

pub use messages::Identity;
use messages::{Report, TrackingMode, TRACKING_IMAGE_STATUS_ID};

/// How the bridge is set up.
#[derive(Debug, Clone)]
pub struct BridgeOptions {
    pub instance: Instance,
    /// The camera whose frames the commands refer to.
    pub camera: String,
    /// A MAVLink address: `udpout:HOST:PORT` or `udpin:ADDR:PORT`.
    pub connect: String,
    pub identity: Identity,
    /// Preset of the targets it starts (the daemon's default if none).
    pub preset: Option<String>,
    /// Lease of its target: a dead bridge's target stops within it.
    pub lease: Duration,
    /// Default interval of `CAMERA_TRACKING_IMAGE_STATUS`.
    pub status_interval: Duration,
    /// How long a control call waits for the daemon.
    pub timeout: Duration,
}

/// What the bridge measured, reported when it stops.
#[derive(Debug)]
pub struct BridgeStats {
    pub commands: u64,
    pub status_messages: u64,
    /// Microseconds from a track update's publication to the status
    /// message carrying it.
    pub latency_us: Histogram<u64>,
}

/// A command's answer: its ACK's result, and a message to send after the
/// ACK (what `MAV_CMD_REQUEST_MESSAGE` asked for, or a refusal's reason as
/// text: COMMAND_ACK has no room for one).
struct Reply {
    result: MavResult,
    then: Option<MavMessage>,
}

impl Reply {
    fn ack(result: MavResult) -> Reply {
        Reply { result, then: None }
    }

    fn accept_then(message: MavMessage) -> Reply {
        Reply {
            result: MavResult::MAV_RESULT_ACCEPTED,
            then: Some(message),
        }
    }

    fn refuse(result: MavResult, reason: &str) -> Reply {
        warn!(reason, "command refused");
        Reply {
            result,
            then: Some(messages::status_text(reason)),
        }
    }
}

/// The target the bridge follows.
#[derive(Debug)]
struct Followed {
    target: TargetId,
    mode: TrackingMode,
    /// Its newest update.
    last: Option<TrackUpdate>,
    /// The daemon lost it (restart) or cannot be reached: reported as an
    /// error, re-started from `restart_rect` while it lasts.
    broken: bool,
    /// The newest box to restart from: the command's (in fractions of the
    /// frame) until the daemon's first box (in pixels).
    restart_rect: Rect,
    restart_normalized: bool,
    /// A point's box (fractions of the frame) to square up in pixels once
    /// an update gives the frame's size.
    unsquared: Option<Rect>,
    renewed: Instant,
}

struct Bridge {
    opts: BridgeOptions,
    link: Arc<mavlink::Connection<MavMessage>>,
    sequence: u8,
    control: Control,
    updates: Updates,
    followed: Option<Followed>,
    /// `None`: status messages switched off by the ground station.
    interval: Option<Duration>,
    last_status: Instant,
    /// After a stop, idle status goes on until then (a lost datagram
    /// must not hide the end).
    idle_until: Option<Instant>,
    last_heartbeat: Option<Instant>,
    stats: BridgeStats,
}

/// Runs the bridge until `stop` is set (SIGINT or SIGTERM in `ibri mavlink`).
pub fn run(opts: BridgeOptions, stop: &AtomicBool) -> anyhow::Result<BridgeStats> {
    let link: Arc<mavlink::Connection<MavMessage>> = Arc::new(
        mavlink::connect(&opts.connect)
            .with_context(|| format!("opening the MAVLink link {}", opts.connect))?,
    );
    let inbox = spawn_reader(Arc::clone(&link));
    let connection = Connection::open(&opts.instance)?;
    let mut bridge = Bridge {
        control: connection.control()?.with_timeout(opts.timeout),
        updates: connection.updates()?,
        interval: Some(opts.status_interval),
        opts,
        link,
        sequence: 0,
        followed: None,
        last_status: Instant::now(),
        idle_until: None,
        last_heartbeat: None,
        stats: BridgeStats {
            commands: 0,
            status_messages: 0,
            latency_us: Histogram::new(3).expect("valid precision"),
        },
    };
    info!(link = %bridge.opts.connect, camera = %bridge.opts.camera, "MAVLink bridge ready");
    bridge.send(&messages::camera_information());
    while !stop.load(Ordering::Relaxed) {
        bridge.tick(&inbox);
    }
    bridge.stop_target();
    Ok(bridge.stats)
}

/// Reads the link on a thread of its own; a link error (the ground station
/// gone, a datagram that is not MAVLink) is logged and reading goes on.
fn spawn_reader(link: Arc<mavlink::Connection<MavMessage>>) -> Receiver<(MavHeader, MavMessage)> {
    let (tx, rx) = mpsc::channel();
    std::thread::spawn(move || loop {
        match link.recv() {
            Ok(m) => {
                if tx.send(m).is_err() {
                    return;
                }
            }
            Err(e) => {
                debug!(error = %e, "MAVLink receive");
                std::thread::sleep(Duration::from_millis(5));
            }
        }
    });
    rx
}

/// How long the loop waits for a track update before looking at the link.
const SLICE: Duration = Duration::from_millis(5);

/// How long idle status goes on after tracking ends.
const IDLE_AFTER_STOP: Duration = Duration::from_secs(1);

impl Bridge {
    fn tick(&mut self, inbox: &Receiver<(MavHeader, MavMessage)>) {
        while let Ok((header, message)) = inbox.try_recv() {
            self.handle(header, message);
        }
        // Every queued update is taken (a blocking control call may have
        // let several pile up); only the newest box goes out.
        let mut next = self.updates.next_timeout(SLICE);
        let mut newest = None;
        loop {
            match next {
                Ok(Some(u)) => newest = self.on_update(u).or(newest),
                Ok(None) => break,
                // A signal interrupts the wait (the loop then sees `stop`).
                Err(e) => {
                    debug!(error = %e, "waiting for updates");
                    std::thread::sleep(SLICE);
                    break;
                }
            }
            next = self.updates.try_next();
        }
        if let Some(u) = newest {
            self.send_box(u);
        }
        let now = Instant::now();
        if self
            .last_heartbeat
            .is_none_or(|t| now - t >= Duration::from_secs(1))
        {
            self.last_heartbeat = Some(now);
            self.send(&messages::heartbeat());
        }
        self.keep_target(now);
        self.maybe_send_status(now);
    }

    fn send(&mut self, message: &MavMessage) {
        let header = MavHeader {
            system_id: self.opts.identity.system.into(),
            component_id: self.opts.identity.component,
            sequence: self.sequence,
        };
        self.sequence = self.sequence.wrapping_add(1);
        // Nobody listening (a ground station not up yet) is no error here.
        if let Err(e) = self.link.send(&header, message) {
            debug!(error = %e, "MAVLink send");
        }
    }

    fn handle(&mut self, header: MavHeader, message: MavMessage) {
        let MavMessage::COMMAND_LONG(cmd) = message else {
            return;
        };
        let id = &self.opts.identity;
        let ours = (cmd.target_system == 0 || cmd.target_system == id.system)
            && (cmd.target_component == 0 || cmd.target_component == id.component);
        if !ours {
            return;
        }
        self.stats.commands += 1;
        let reply = self.command(&cmd);
        debug!(command = ?cmd.command, result = ?reply.result, "command");
        self.send(&messages::ack(&cmd, reply.result, header));
        if let Some(m) = reply.then {
            self.send(&m);
        }
    }

    fn command(&mut self, cmd: &COMMAND_LONG_DATA) -> Reply {
        let denied = MavResult::MAV_RESULT_DENIED;
        match cmd.command {
            MavCmd::MAV_CMD_CAMERA_TRACK_RECTANGLE => {
                match messages::rectangle(cmd.param1, cmd.param2, cmd.param3, cmd.param4) {
                    Ok(rect) => self.start(rect, TrackingMode::Rectangle),
                    Err(reason) => Reply::refuse(denied, &reason),
                }
            }
            MavCmd::MAV_CMD_CAMERA_TRACK_POINT => {
                match messages::point(cmd.param1, cmd.param2, cmd.param3) {
                    Ok(rect) => self.start(rect, TrackingMode::Point),
                    Err(reason) => Reply::refuse(denied, &reason),
                }
            }
            MavCmd::MAV_CMD_CAMERA_STOP_TRACKING => {
                self.stop_target();
                Reply::ack(MavResult::MAV_RESULT_ACCEPTED)
            }
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL
                if cmd.param1 as u32 == TRACKING_IMAGE_STATUS_ID =>
            {
                self.interval = match cmd.param2 {
                    -1.0 => None,
                    0.0 => Some(self.opts.status_interval),
                    us if us > 0.0 && us.is_finite() => Some(Duration::from_micros(us as u64)),
                    _ => {
                        return Reply::refuse(
                            denied,
                            "interval: -1 (off), 0 (default) or microseconds",
                        )
                    }
                };
                Reply::ack(MavResult::MAV_RESULT_ACCEPTED)
            }
            MavCmd::MAV_CMD_REQUEST_MESSAGE
                if cmd.param1 as u32 == messages::CAMERA_INFORMATION_ID =>
            {
                Reply::accept_then(messages::camera_information())
            }
            MavCmd::MAV_CMD_REQUEST_MESSAGE if cmd.param1 as u32 == TRACKING_IMAGE_STATUS_ID => {
                self.last_status = Instant::now();
                Reply::accept_then(self.status_message())
            }
            MavCmd::MAV_CMD_SET_MESSAGE_INTERVAL | MavCmd::MAV_CMD_REQUEST_MESSAGE => {
                Reply::refuse(denied, "ibri: no such message of this camera")
            }
            _ => Reply::ack(MavResult::MAV_RESULT_UNSUPPORTED),
        }
    }

    /// Starts tracking `rect` (fractions of the frame) in place of any
    /// current target.
    fn start(&mut self, rect: Rect, mode: TrackingMode) -> Reply {
        self.stop_target();
        match self.start_on_daemon(rect, true) {
            Ok(target) => {
                info!(target = target.0, ?rect, "tracking started");
                self.followed = Some(Followed {
                    target,
                    mode,
                    last: None,
                    broken: false,
                    restart_rect: rect,
                    restart_normalized: true,
                    unsquared: (mode == TrackingMode::Point).then_some(rect),
                    renewed: Instant::now(),
                });
                Reply::ack(MavResult::MAV_RESULT_ACCEPTED)
            }
            Err(ClientError::Timeout { .. }) => Reply::refuse(
                MavResult::MAV_RESULT_TEMPORARILY_REJECTED,
                "ibri: the tracking daemon does not answer",
            ),
            Err(ClientError::Rejected(
                e @ (ControlError::InvalidBox { .. } | ControlError::BoxOutsideFrame { .. }),
            )) => Reply::refuse(MavResult::MAV_RESULT_DENIED, &format!("ibri: {e}")),
            Err(e) => Reply::refuse(MavResult::MAV_RESULT_FAILED, &format!("ibri: {e}")),
        }
    }

    fn start_on_daemon(&mut self, rect: Rect, normalized: bool) -> Result<TargetId, ClientError> {
        let mut start = self
            .control
            .start(&self.opts.camera, rect)
            .name("mavlink")
            .lease(self.opts.lease);
        if normalized {
            start = start.normalized();
        }
        if let Some(p) = &self.opts.preset {
            start = start.preset(p);
        }
        start.send()
    }

    /// A point's box is square in pixels, which takes the frame's aspect:
    /// started as a square in fractions, it is re-initialised to the square
    /// in pixels on the first update, which gives the frame's size `w x h`.
    fn square_up(&mut self, w: u32, h: u32) {
        let Some(f) = self.followed.as_mut() else {
            return;
        };
        let Some(fractions) = f.unsquared.take() else {
            return;
        };
        let target = f.target;
        let px = fractions.from_fractions(w as usize, h as usize);
        let side = px.width;
        let cy = px.centre()[1];
        let square = Rect {
            y: cy - side / 2.0,
            height: side,
            ..px
        };
        if let Err(e) = self.control.reinitialise(target, square) {
            warn!(error = %e, "squaring the point's box");
        }
    }

    fn stop_target(&mut self) {
        if let Some(f) = self.followed.take() {
            if !f.broken {
                if let Err(e) = self.control.stop(f.target) {
                    debug!(error = %e, "stopping the target");
                }
            }
            info!(target = f.target.0, "tracking stopped");
            self.idle_until = Some(Instant::now() + IDLE_AFTER_STOP);
            self.send_status();
        }
    }

    /// Takes one of the target's updates in; returns it if it is news to
    /// send.
    fn on_update(&mut self, u: TrackUpdate) -> Option<TrackUpdate> {
        let f = self.followed.as_mut().filter(|f| f.target == u.target)?;
        if u.status() == TrackStatus::Stopped {
            // Stopped by someone else (or its lease lapsed): nothing to follow.
            info!(target = u.target.0, "the daemon stopped the target");
            self.followed = None;
            self.idle_until = Some(Instant::now() + IDLE_AFTER_STOP);
            self.send_status();
            return None;
        }
        f.last = Some(u);
        if matches!(u.status(), TrackStatus::Tracking | TrackStatus::Uncertain) {
            f.restart_rect = u.rect;
            f.restart_normalized = false;
        }
        if u.frame_width > 0 && u.frame_height > 0 {
            self.square_up(u.frame_width, u.frame_height);
        }
        Some(u)
    }

    /// A new box goes out at once if the interval (nearly) passed, so it
    /// never waits for a tick; between boxes, `maybe_send_status` repeats.
    fn send_box(&mut self, u: TrackUpdate) {
        if self
            .interval
            .is_some_and(|i| self.last_status.elapsed() >= i.mul_f64(0.9))
        {
            self.send_status();
            let us = clock::monotonic_ns().saturating_sub(u.telemetry.box_publish_ns) / 1000;
            let _ = self.stats.latency_us.record(us);
        }
    }

    /// Renews the lease; gets the target back from a restarted daemon.
    fn keep_target(&mut self, now: Instant) {
        let lease = self.opts.lease;
        let Some(f) = self.followed.as_mut() else {
            return;
        };
        if now - f.renewed < lease / 3 {
            return;
        }
        f.renewed = now;
        let (target, broken) = (f.target, f.broken);
        let (rect, normalized) = (f.restart_rect, f.restart_normalized);
        let result = if broken {
            self.start_on_daemon(rect, normalized).map(Some)
        } else {
            self.control.renew(target).map(|()| None)
        };
        let f = self.followed.as_mut().expect("checked above");
        match result {
            Ok(Some(new)) => {
                info!(
                    old = target.0,
                    new = new.0,
                    "target restarted on the daemon"
                );
                f.target = new;
                f.broken = false;
            }
            Ok(None) => {}
            Err(e) => {
                if !f.broken {
                    warn!(error = %e, "the daemon lost the target; restarting it");
                }
                f.broken = true;
                f.last = None;
            }
        }
    }

    fn maybe_send_status(&mut self, now: Instant) {
        let Some(interval) = self.interval else {
            return;
        };
        let since = now - self.last_status;
        let Some(f) = &self.followed else {
            if self.idle_until.is_some_and(|t| now < t) && since >= interval {
                self.send_status();
            }
            return;
        };
        // Boxes go out as they come (`on_update`); without one for two
        // intervals, or while broken, the last state is repeated.
        if since >= interval * 2 || (f.broken && since >= interval) {
            self.send_status();
        }
    }

    fn send_status(&mut self) {
        self.last_status = Instant::now();
        let message = self.status_message();
        self.send(&message);
    }

    /// The status now.
    fn status_message(&mut self) -> MavMessage {
        let Some(f) = &self.followed else {
            return messages::tracking_status(Report::Idle, TrackingMode::Rectangle);
        };
        let report = if f.broken {
            Report::Error
        } else {
            Report::Following(f.last.as_ref())
        };
        let message = messages::tracking_status(report, f.mode);
        self.stats.status_messages += 1;
        message
    }
}
