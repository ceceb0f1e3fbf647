//! A perception module: starts a target on a camera from a sequence's
//! first ground-truth box and prints every box with its latency.
//!
//!     cargo run --release -p ibri-client --example follow -- SEQ [CAMERA] [INSTANCE]

use std::time::Duration;

use ibri_client::proto::Instance;
use ibri_client::Connection;
use ibri_dataset::Sequence;

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let seq = Sequence::open(args.first().map(String::as_str).unwrap_or(".").as_ref())?;
    let camera = args.get(1).map(String::as_str).unwrap_or("camera0");
    let instance = Instance::new(args.get(2).map(String::as_str).unwrap_or("ibri"))?;

    let connection = Connection::open(&instance)?;
    let mut control = connection.control()?.with_timeout(Duration::from_secs(10));
    let updates = connection.updates()?;
    let target = control
        .start(camera, seq.initial_box())
        .name("example")
        .send()?;
    for u in updates.only(target).with_timeout(Duration::from_secs(3)) {
        let u = u?;
        let t = &u.telemetry;
        println!(
            "frame {:>5} {:<11} box {:.1},{:.1} {:.1}x{:.1}  capture->box {:>6} us  tracker {:>6} us",
            u.frame_sequence,
            u.status().name(),
            u.rect.x,
            u.rect.y,
            u.rect.width,
            u.rect.height,
            t.box_publish_ns.saturating_sub(t.capture_ns) / 1000,
            t.processing_end_ns.saturating_sub(t.processing_start_ns) / 1000,
        );
    }
    control.stop(target)?;
    Ok(())
}
