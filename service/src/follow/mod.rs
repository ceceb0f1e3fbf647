//! A perception module in miniature: starts a target on a camera and
//! collects its boxes with their latency telemetry (`ibri follow`, `ibri
//! demo`, the soak).

use std::time::Duration;

use ibri_client::Connection;
use ibri_proto::{Instance, Rect, TargetId, TrackUpdate};

pub mod latency;

use latency::Latency;

/// What a follower saw.
#[derive(Debug, Default)]
pub struct Followed {
    pub target: TargetId,
    pub updates: Vec<TrackUpdate>,
    pub latency: Latency,
}

impl Followed {
    /// The updates that carry a frame's box: all but the notices (a camera
    /// gone silent, a target stopped), which the latency leaves out too.
    pub fn framed(&self) -> impl Iterator<Item = &TrackUpdate> {
        self.updates.iter().filter(|u| u.status().carries_frame())
    }
}

/// Starts `rect` on `camera` and collects updates until `idle` passes
/// without one or `max_updates` frames' updates arrived (notices do not
/// count, so one cannot end the follow a frame early). `each` sees every
/// update.
pub fn follow(
    instance: &Instance,
    camera: &str,
    rect: Rect,
    preset: Option<&str>,
    idle: Duration,
    max_updates: usize,
    mut each: impl FnMut(&TrackUpdate, &Latency),
) -> anyhow::Result<Followed> {
    let connection = Connection::open(instance)?;
    let mut control = connection.control()?.with_timeout(Duration::from_secs(20));
    // Subscribe first, so the start frame's update is not missed.
    let updates = connection.updates()?;
    let mut start = control.start(camera, rect);
    if let Some(p) = preset {
        start = start.preset(p);
    }
    let target = start.send()?;
    let mut out = Followed {
        target,
        ..Followed::default()
    };
    let mut framed = 0;
    let mut stream = updates.only(target).with_timeout(idle);
    while framed < max_updates {
        let Some(u) = stream.next() else { break };
        let u = u?;
        framed += usize::from(u.status().carries_frame());
        out.latency.record(&u);
        each(&u, &out.latency);
        out.updates.push(u);
    }
    let _ = control.stop(target);
    Ok(out)
}
