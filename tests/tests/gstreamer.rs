//! `ibri camera --pipeline`: GStreamer's test source at 1080p feeding the
//! daemon, and pipelines that end or fail. Needs the `gstreamer` feature
//! here and an `ibri` built with ibri-service's `gstreamer` feature
//! (`.ci/run` builds both).
#![cfg(feature = "gstreamer")]

use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use ibri_client::{ClientError, Control, TargetId, TrackStatus};
use ibri_proto::{ControlError, Rect};
use ibri_tests::{control, daemon, ibri_bin, updates, TestInstance};

fn pipeline_camera(t: &TestInstance, name: &str, pipeline: &str, format: &str) -> Command {
    let mut c = Command::new(ibri_bin());
    c.args(["camera", "--instance", t.name(), "--name", name])
        .args(["--pipeline", pipeline, "--format", format])
        .stdin(Stdio::null())
        .stdout(Stdio::null())
        .stderr(Stdio::piped());
    c
}

/// Starts `rect` on `camera`, waiting for the camera process to create
/// its stream.
fn start_once_published(c: &mut Control, camera: &str, rect: Rect) -> TargetId {
    let deadline = Instant::now() + Duration::from_secs(20);
    loop {
        match c.start(camera, rect).send() {
            Err(ClientError::Rejected(ControlError::UnknownCamera { .. }))
                if Instant::now() < deadline =>
            {
                std::thread::sleep(Duration::from_millis(20))
            }
            r => return r.unwrap(),
        }
    }
}

#[test]
fn a_1080p_test_source_feeds_a_followed_target_at_its_frame_rate() {
    let t = TestInstance::new("gst-1080p");
    let _d = daemon(&t, &[]);
    let frames = 150;
    let source = format!(
        "videotestsrc is-live=true num-buffers={frames} pattern=smpte ! \
         video/x-raw,width=1920,height=1080,framerate=30/1"
    );
    let mut camera = pipeline_camera(&t, "gst", &source, "rgb8").spawn().unwrap();
    let mut updates = updates(&t.instance);
    let mut c = control(&t.instance).with_timeout(Duration::from_secs(5));
    // Around a corner of the SMPTE bars (the second bar's left edge meets
    // the strip below the bars), which pins the box both ways.
    let rect = Rect {
        x: 214.0,
        y: 673.0,
        width: 120.0,
        height: 100.0,
    };
    let target = start_once_published(&mut c, "gst", rect);
    let mut got = Vec::new();
    let mut ended = false;
    while let Some(u) = updates.next_timeout(Duration::from_secs(10)).unwrap() {
        if u.target != target {
            continue;
        }
        if u.status() == TrackStatus::SourceLost {
            ended = true;
            break;
        }
        if u.status().carries_frame() {
            got.push(u);
        }
    }
    let status = camera.wait().unwrap();
    let mut err = String::new();
    use std::io::Read;
    camera
        .stderr
        .take()
        .unwrap()
        .read_to_string(&mut err)
        .unwrap();
    assert!(status.success(), "{err}");
    // The sink drops a frame only when the camera falls behind the source.
    let published: usize = err
        .split_whitespace()
        .skip_while(|w| *w != "published")
        .nth(1)
        .and_then(|n| n.parse().ok())
        .unwrap_or_else(|| panic!("no count in {err}"));
    assert!(published >= frames * 95 / 100, "{err}");
    assert!(
        ended,
        "the pipeline's end reaches the target as source-lost"
    );

    // A worker that falls behind (a slow host, the source's own drawing on
    // the same cores) skips to the newest frame: every frame between two
    // updates is accounted for as skipped, and at least half are tracked.
    for pair in got.windows(2) {
        assert_eq!(
            pair[1].frame_sequence - pair[0].frame_sequence,
            1 + pair[1].telemetry.skipped_frames,
            "frames {} to {}",
            pair[0].frame_sequence,
            pair[1].frame_sequence
        );
    }
    assert!(
        got.len() >= published / 2,
        "{} of {published} frames",
        got.len()
    );
    assert!(got
        .iter()
        .all(|u| u.status() == TrackStatus::Tracking && u.rect.x.is_finite()));
    let last = got.last().unwrap();
    assert!((last.rect.x - rect.x).abs() < 2.0 && (last.rect.y - rect.y).abs() < 2.0);
    // Capture times are the buffers' own: 30 a second, as the source ran,
    // and each before its publication.
    let first = &got[0];
    let spacing = (last.telemetry.capture_ns - first.telemetry.capture_ns) as f64
        / (last.frame_sequence - first.frame_sequence) as f64;
    assert!(
        (spacing - 1e9 / 30.0).abs() < 1e9 / 30.0 * 0.05,
        "{spacing} ns"
    );
    for u in &got {
        let t = &u.telemetry;
        assert!(t.capture_ns <= t.publish_ns);
        assert!(t.publish_ns - t.capture_ns < 100_000_000, "{t:?}");
    }
}

#[test]
fn gray_frames_at_a_padded_stride_are_accepted() {
    let t = TestInstance::new("gst-gray");
    let _d = daemon(&t, &[]);
    // 642 gray pixels a row: GStreamer pads the rows to 644 bytes.
    let source = "videotestsrc is-live=true num-buffers=60 pattern=smpte ! \
                  video/x-raw,width=642,height=480,framerate=30/1";
    let mut camera = pipeline_camera(&t, "gray", source, "gray8")
        .spawn()
        .unwrap();
    let mut c = control(&t.instance).with_timeout(Duration::from_secs(5));
    let rect = Rect {
        x: 100.0,
        y: 100.0,
        width: 60.0,
        height: 60.0,
    };
    start_once_published(&mut c, "gray", rect);
    assert!(camera.wait().unwrap().success());
    let status = c.status().unwrap();
    assert!(status.frames_received > 30, "{status:?}");
    assert_eq!(status.frames_rejected, 0);
}

#[test]
fn a_failing_pipeline_ends_its_camera_with_the_reason() {
    let t = TestInstance::new("gst-fail");
    for (pipeline, reason) in [
        ("videotestsrc ! nosuchelement", "nosuchelement"),
        (
            "filesrc location=/nonexistent/video.mp4 ! decodebin",
            "nonexistent",
        ),
    ] {
        let started = Instant::now();
        let out = pipeline_camera(&t, "bad", pipeline, "rgb8")
            .output()
            .unwrap();
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{pipeline}: {err}");
        assert!(err.contains(reason), "{pipeline}: {err}");
        assert!(started.elapsed() < Duration::from_secs(10), "no hang");
    }
    let out = pipeline_camera(&t, "bad", "videotestsrc", "bgra8")
        .output()
        .unwrap();
    assert!(!out.status.success());
}
