//! `ibri camera`: publish a sequence folder, or a GStreamer pipeline's
//! frames (feature `gstreamer`), as a camera stream.

use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use ibri_proto::Instance;

use crate::replay::{replay, ReplayOptions};
use ibri_dataset::Sequence;

#[derive(Debug, Args)]
pub(crate) struct CameraArgs {
    /// Sequence folder (img/ and groundtruth.txt), e.g. `ibri synth` output.
    #[arg(required_unless_present = "pipeline", conflicts_with = "pipeline")]
    sequence: Option<PathBuf>,
    /// A GStreamer pipeline whose frames to publish instead, e.g.
    /// "v4l2src device=/dev/video0" (a conversion and the sink are appended).
    #[arg(long)]
    pipeline: Option<String>,
    /// Pixel format a pipeline's frames are published in: rgb8 or gray8.
    #[arg(long, default_value = "rgb8", requires = "pipeline")]
    format: String,
    /// Publish the sequence's frames in gray, as a monochrome camera would
    /// (a colour JPEG's luma: the frames `ibri track --gray` tracks).
    #[arg(long, conflicts_with = "pipeline")]
    gray: bool,
    #[arg(long, default_value = ibri_proto::names::DEFAULT_INSTANCE)]
    instance: String,
    /// Camera name.
    #[arg(long, default_value = "camera0")]
    name: String,
    /// Frames per second (0: as fast as frames decode).
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Before the first frame, wait for this many targets on this camera.
    #[arg(long, default_value_t = 0)]
    wait_targets: usize,
    /// Publish each frame only once those targets processed the previous one.
    #[arg(long, requires = "wait_targets")]
    lockstep: bool,
    /// Start at once instead of waiting for a reader.
    #[arg(long)]
    no_wait: bool,
    /// Seconds to wait for readers, targets and updates.
    #[arg(long, default_value_t = 30.0)]
    timeout: f64,
    /// Replay the sequence for this many seconds instead of once, forwards
    /// then backwards so the target never jumps (its frames are decoded
    /// once, up front).
    #[arg(long)]
    duration: Option<f64>,
}

fn seconds(v: f64, what: &str) -> anyhow::Result<Duration> {
    Duration::try_from_secs_f64(v)
        .map_err(|_| anyhow::anyhow!("{what} {v}: not a number of seconds"))
}

pub(crate) fn run(a: CameraArgs) -> anyhow::Result<()> {
    let instance = Instance::new(&a.instance)?;
    let Some(sequence) = &a.sequence else {
        let format = ibri_proto::PixelFormat::from_name(&a.format)
            .ok_or_else(|| anyhow::anyhow!("--format {}: rgb8 or gray8", a.format))?;
        let description = a.pipeline.as_deref().unwrap_or_default();
        return run_pipeline(&instance, &a.name, description, format);
    };
    let seq = Sequence::open(sequence)?;
    let seq = if a.gray { seq.in_gray() } else { seq };
    let opts = ReplayOptions {
        fps: a.fps,
        wait_targets: a.wait_targets,
        lockstep: a.lockstep,
        no_wait: a.no_wait,
        timeout: seconds(a.timeout, "--timeout")?,
        duration: a.duration.map(|d| seconds(d, "--duration")).transpose()?,
    };
    let n = replay(&instance, &a.name, &seq, &opts)?;
    eprintln!("camera {}: published {n} frames of {}", a.name, seq.name);
    Ok(())
}

#[cfg(feature = "gstreamer")]
fn run_pipeline(
    instance: &Instance,
    name: &str,
    description: &str,
    format: ibri_proto::PixelFormat,
) -> anyhow::Result<()> {
    let s = crate::pipeline::run(instance, name, description, format)?;
    let q = |p: f64| s.write_us.value_at_quantile(p);
    eprintln!(
        "camera {name}: published {} frames of the pipeline; buffer to published frame p50 {} us, p99 {} us",
        s.published,
        q(0.5),
        q(0.99)
    );
    Ok(())
}

#[cfg(not(feature = "gstreamer"))]
fn run_pipeline(_: &Instance, _: &str, _: &str, _: ibri_proto::PixelFormat) -> anyhow::Result<()> {
    anyhow::bail!(
        "this ibri was built without GStreamer: build it with `cargo build --release -p \
         ibri-service --features gstreamer` (needs libgstreamer1.0-dev and \
         libgstreamer-plugins-base1.0-dev)"
    )
}
