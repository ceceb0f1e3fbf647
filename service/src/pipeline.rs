//! A camera from a GStreamer pipeline (`ibri camera --pipeline ...`, cargo
//! feature `gstreamer`): USB cameras (`v4l2src`), Jetson and Raspberry Pi
//! camera stacks and RTSP streams through one code path. The pipeline ends
//! in an `appsink` delivering RGB or GRAY8; each buffer is written once
//! into a loaned shared-memory frame at its own stride, with the capture
//! time of the buffer's timestamp.

use std::time::{Duration, Instant};

use anyhow::{bail, Context};
use gstreamer as gst;
use gstreamer::prelude::*;
use gstreamer_app::AppSink;
use gstreamer_video::{VideoFrameExt, VideoFrameRef, VideoInfo};
use hdrhistogram::Histogram;
use ibri_client::Connection;
use ibri_proto::{clock, Instance, PixelFormat};
use tracing::{info, warn};

/// How long a pull waits before the bus is looked at again.
const PULL: Duration = Duration::from_millis(100);

/// The pipeline `description` with the conversion to `format` and the sink
/// appended.
fn full_description(description: &str, format: PixelFormat) -> anyhow::Result<String> {
    let caps = match format {
        PixelFormat::Rgb8 => "RGB",
        PixelFormat::Gray8 => "GRAY8",
        other => bail!(
            "a pipeline camera publishes rgb8 or gray8, not {}",
            other.name()
        ),
    };
    Ok(format!(
        "{description} ! videoconvert ! video/x-raw,format={caps} ! appsink name=ibri_sink \
         max-buffers=2 drop=true sync=false"
    ))
}

/// What a pipeline camera did.
#[derive(Debug)]
pub struct PipelineStats {
    pub published: u64,
    /// Microseconds from a buffer's arrival to its frame's publication
    /// (mapping, the copy into shared memory, the publish).
    pub write_us: Histogram<u64>,
}

/// Publishes the pipeline's frames as camera `name` until the pipeline
/// ends (end of stream: `Ok`) or fails (an error naming the element and the
/// reason).
pub fn run(
    instance: &Instance,
    name: &str,
    description: &str,
    format: PixelFormat,
) -> anyhow::Result<PipelineStats> {
    gst::init().context("initialising GStreamer")?;
    let pipeline = gst::parse::launch(&full_description(description, format)?)
        .with_context(|| format!("parsing the pipeline {description:?}"))?
        .downcast::<gst::Pipeline>()
        .map_err(|_| anyhow::anyhow!("{description:?} is not a pipeline"))?;
    let sink = pipeline
        .by_name("ibri_sink")
        .and_then(|e| e.downcast::<AppSink>().ok())
        .context("the pipeline's appsink")?;
    let connection = Connection::open(instance)?;
    let mut camera = connection.camera(name, 1 << 20)?;
    let bus = pipeline.bus().context("the pipeline's bus")?;
    if pipeline.set_state(gst::State::Playing).is_err() {
        let _ = pipeline.set_state(gst::State::Null);
        let reason = bus
            .pop_filtered(&[gst::MessageType::Error])
            .and_then(|m| match m.view() {
                gst::MessageView::Error(e) => Some(e.error().to_string()),
                _ => None,
            })
            .unwrap_or_else(|| "an element refused to start".into());
        bail!("starting the pipeline {description:?}: {reason}");
    }
    let result = (|| {
        let mut stats = PipelineStats {
            published: 0,
            write_us: Histogram::new(3).expect("valid precision"),
        };
        loop {
            if let Some(msg) = bus.pop_filtered(&[gst::MessageType::Error, gst::MessageType::Eos]) {
                match msg.view() {
                    gst::MessageView::Eos(_) => {
                        info!(
                            camera = name,
                            stats.published, "pipeline ended (end of stream)"
                        );
                        return Ok(stats);
                    }
                    gst::MessageView::Error(e) => bail!(
                        "pipeline failed in {}: {} ({})",
                        e.src()
                            .map(|s| s.path_string().to_string())
                            .unwrap_or_default(),
                        e.error(),
                        e.debug().map(|d| d.to_string()).unwrap_or_default()
                    ),
                    _ => {}
                }
            }
            let Some(sample) =
                sink.try_pull_sample(gst::ClockTime::from_nseconds(PULL.as_nanos() as u64))
            else {
                if sink.is_eos() {
                    info!(
                        camera = name,
                        stats.published, "pipeline ended (end of stream)"
                    );
                    return Ok(stats);
                }
                continue;
            };
            let arrived = Instant::now();
            camera.connect_readers()?;
            publish_sample(&mut camera, &sample, format, capture_ns(&pipeline, &sample))?;
            let _ = stats.write_us.record(arrived.elapsed().as_micros() as u64);
            stats.published += 1;
        }
    })();
    let _ = pipeline.set_state(gst::State::Null);
    result
}

/// The buffer's capture time on CLOCK_MONOTONIC: the pipeline's base time
/// plus the buffer's running time (the system clock GStreamer uses is
/// monotonic). Now, if the buffer has no time or it is implausible.
fn capture_ns(pipeline: &gst::Pipeline, sample: &gst::Sample) -> u64 {
    let now = clock::monotonic_ns();
    let at = sample
        .buffer()
        .and_then(|b| b.pts())
        .zip(pipeline.base_time())
        .map(|(pts, base)| (base + pts).nseconds());
    match at {
        Some(t) if t <= now && now - t < 10_000_000_000 => t,
        _ => now,
    }
}

fn publish_sample(
    camera: &mut ibri_client::Camera,
    sample: &gst::Sample,
    format: PixelFormat,
    capture_ns: u64,
) -> anyhow::Result<()> {
    let caps = sample.caps().context("a sample without caps")?;
    let info = VideoInfo::from_caps(caps).context("a sample's video caps")?;
    let buffer = sample.buffer().context("a sample without a buffer")?;
    // The frame's own layout (a VideoMeta may give strides other than the
    // caps' defaults).
    let frame = VideoFrameRef::from_buffer_ref_readable(buffer, &info)
        .map_err(|_| anyhow::anyhow!("mapping a buffer"))?;
    let (width, height) = (frame.width(), frame.height());
    let stride = frame.plane_stride()[0];
    let data = frame.plane_data(0).context("the frame's pixels")?;
    let row = width as usize * format.bytes_per_pixel();
    let stride = usize::try_from(stride)
        .ok()
        .filter(|s| *s >= row)
        .context("a frame with a negative or short stride")?;
    let loan = camera.loan_copy(data, width, height, stride as u32, format)?;
    if let Err(e) = camera.publish(loan, capture_ns) {
        warn!(error = %e, "publishing a frame");
    }
    Ok(())
}
