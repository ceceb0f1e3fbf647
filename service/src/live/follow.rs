//! A perception module in miniature: starts a target on a camera and
//! collects its boxes with their latency telemetry.

use std::time::{Duration, Instant};

use ibri_client::{Client, Updates};
use ibri_proto::{Instance, Rect, TargetId, TrackUpdate};

use super::latency::Latency;

/// What a follower saw.
#[derive(Debug, Default)]
pub struct Followed {
    pub target: TargetId,
    pub updates: Vec<TrackUpdate>,
    pub latency: Latency,
}

/// Starts `rect` on `camera` and collects updates until `idle` passes
/// without one (or `max_updates` arrived). `each` sees every update.
pub fn follow(
    instance: &Instance,
    camera: &str,
    rect: Rect,
    preset: Option<&str>,
    idle: Duration,
    max_updates: usize,
    mut each: impl FnMut(&TrackUpdate, &Latency),
) -> anyhow::Result<Followed> {
    let mut client = Client::connect(instance)?.with_timeout(Duration::from_secs(20));
    // Subscribe first, so the start frame's update is not missed.
    let mut updates = Updates::subscribe(instance, None)?;
    let target = client.start(camera, rect, preset, None)?;
    let mut out = Followed {
        target,
        ..Followed::default()
    };
    let mut last = Instant::now();
    while out.updates.len() < max_updates && last.elapsed() < idle {
        if let Some(u) = updates.next_timeout(Duration::from_millis(100))? {
            if u.target != target {
                continue;
            }
            out.latency.record(&u);
            each(&u, &out.latency);
            out.updates.push(u);
            last = Instant::now();
        }
    }
    let _ = client.stop(target);
    Ok(out)
}
