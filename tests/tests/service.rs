//! The service end to end, with a daemon process, camera processes
//! replaying real sequences, and this test as the client.

use std::collections::BTreeMap;
use std::path::Path;
use std::sync::Arc;
use std::time::Duration;

use ibri_client::{ClientError, Connection, TargetId, Updates};
use ibri_dataset::Sequence;
use ibri_proto::{codec, ControlError, Instance, Rect, Request, TrackUpdate};
use ibri_service::eval::run::{run_sequence, Run};
use ibri_service::resources;
use ibri_tests::{daemon, sequence, shm_files, Process, TestInstance};
use ibri_tracker::presets;

const PRESET: &str = "ibri-reference";

/// Starts a target with `preset` from a thread (the call returns once the
/// camera's first frame initialised it).
fn start_in_thread(
    instance: &Instance,
    camera: &str,
    rect: Rect,
    preset: &str,
) -> std::thread::JoinHandle<Result<TargetId, ClientError>> {
    let (instance, camera, preset) = (instance.clone(), camera.to_string(), preset.to_string());
    std::thread::spawn(move || {
        let mut c = Connection::open(&instance)?
            .control()?
            .with_timeout(Duration::from_secs(60));
        // The camera process may not have created its stream yet.
        let deadline = std::time::Instant::now() + Duration::from_secs(30);
        loop {
            match c.start(&camera, rect).preset(&preset).send() {
                Err(ClientError::Rejected(ControlError::UnknownCamera { .. }))
                    if std::time::Instant::now() < deadline =>
                {
                    std::thread::sleep(Duration::from_millis(20))
                }
                r => return r,
            }
        }
    })
}

/// Collects updates until every target has `frames` of them.
fn collect(
    updates: &mut Updates,
    frames: &BTreeMap<TargetId, usize>,
) -> BTreeMap<TargetId, Vec<TrackUpdate>> {
    let mut got: BTreeMap<TargetId, Vec<TrackUpdate>> = BTreeMap::new();
    let done = |got: &BTreeMap<TargetId, Vec<TrackUpdate>>| {
        frames
            .iter()
            .all(|(t, n)| got.get(t).map_or(0, Vec::len) >= *n)
    };
    while !done(&got) {
        let u = updates
            .next_timeout(Duration::from_secs(60))
            .unwrap()
            .expect("updates stopped arriving");
        // Boxes of processed frames (not, say, a later source-lost notice).
        if frames.contains_key(&u.target) && u.status().carries_frame() {
            got.entry(u.target).or_default().push(u);
        }
    }
    got
}

/// What `ibri track` computes for `seq` started from `rect` with `preset`.
fn single_run(seq: &Sequence, rect: Rect, preset: &str) -> Run {
    let mut s = seq.clone();
    s.groundtruth[0] = Some(rect);
    let table = resources::colornames(None).unwrap();
    let params = presets::load(preset, &[]).unwrap();
    run_sequence(&params, Arc::clone(&table), &s, |_| {}).unwrap()
}

/// The size (width, height) of the frames of the sequence at `seq`.
fn frame_size(seq: &Path) -> (u32, u32) {
    let s = Sequence::open(seq).unwrap();
    let first = ibri_dataset::images::decode(&s.frames[0]).unwrap();
    (first.width as u32, first.height as u32)
}

/// The updates served for a target carry the boxes and statuses of `track`
/// and the size of the frames they are for.
fn assert_same_boxes(what: &str, service: &[TrackUpdate], track: &Run, frame: (u32, u32)) {
    assert_eq!(service.len(), track.boxes.len(), "{what}: frames");
    let expected = track.boxes.iter().zip(&track.statuses);
    for (k, (u, (r, status))) in service.iter().zip(expected).enumerate() {
        assert_eq!(u.frame_sequence, k as u64 + 1, "{what}: frame order");
        assert_eq!(
            u.telemetry.skipped_frames, 0,
            "{what}: lock-step skips nothing"
        );
        assert_eq!(u.rect, *r, "{what}: frame {}", k + 1);
        assert_eq!(u.status(), *status, "{what}: frame {}", k + 1);
        // Every frame after the first runs every stage, each timed apart
        // and within the tracker's time.
        if k > 0 {
            let t = &u.telemetry;
            let stages = [
                t.features_ns,
                t.fft_ns,
                t.detection_ns,
                t.scale_ns,
                t.training_ns,
            ];
            let tracker = t.processing_end_ns - t.processing_start_ns;
            assert!(
                stages.iter().all(|&ns| ns > 0) && stages.iter().sum::<u64>() <= tracker,
                "{what}: frame {}: stages {stages:?}, tracker {tracker} ns",
                k + 1
            );
        }
        assert_eq!(
            (u.frame_width, u.frame_height),
            frame,
            "{what}: frame {}",
            k + 1
        );
    }
}

#[test]
fn service_boxes_equal_ibri_track_frame_for_frame() {
    served_as_ibri_track_computes(PRESET, false);
}

#[test]
fn the_fused_tracker_serves_what_ibri_track_computes() {
    served_as_ibri_track_computes("ibri-fused", false);
}

#[test]
fn a_gray_camera_is_served_as_ibri_track_computes_in_gray() {
    served_as_ibri_track_computes("ibri-fused", true);
}

/// A target of `preset` served by the daemon from a lock-step camera gets
/// the boxes the `ibri track` process writes and the statuses the tracker
/// reports, frame for frame.
fn served_as_ibri_track_computes(preset: &str, gray: bool) {
    let Some(seq) = sequence("S0601") else {
        return;
    };
    // A gray run: the camera publishes the frames in gray, `track` tracks
    // them so and names the run as the sequence's gray run.
    let s = Sequence::open(&seq).unwrap();
    let s = if gray { s.in_gray() } else { s };
    let (gray_arg, suffix) = if gray {
        (&["--gray"][..], "-gray")
    } else {
        (&[][..], "")
    };
    let t = TestInstance::new(&format!("equal-{preset}{suffix}"));
    let _d = daemon(&t, &["--workers", "1"]);
    let mut updates = ibri_tests::updates(&t.instance);
    let camera = [
        "camera",
        seq.to_str().unwrap(),
        "--instance",
        t.name(),
        "--name",
        "uavdt",
        "--fps",
        "0",
        "--wait-targets",
        "1",
        "--lockstep",
    ];
    let _cam = Process::spawn(&[&camera[..], gray_arg].concat());
    let target = start_in_thread(&t.instance, "uavdt", s.initial_box(), preset)
        .join()
        .unwrap()
        .unwrap();

    // `ibri track` itself, as a process, for the same sequence and preset.
    let out = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(ibri_tests::ibri_bin())
        .args([
            "track",
            seq.to_str().unwrap(),
            "--preset",
            preset,
            "--out",
            out.path().to_str().unwrap(),
        ])
        .args(gray_arg)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let results = out.path().join(format!("{}.txt", s.name));
    let track: Vec<Rect> = ibri_dataset::read_results(&results)
        .unwrap()
        .into_iter()
        .map(Option::unwrap)
        .collect();

    let got = collect(&mut updates, &BTreeMap::from([(target, s.frames.len())]));
    let served: Vec<Rect> = got[&target].iter().map(|u| u.rect).collect();
    assert_eq!(
        served, track,
        "{preset} on {}: the service's boxes and ibri track's",
        s.name
    );
    let computed = single_run(&s, s.initial_box(), preset);
    assert_same_boxes(preset, &got[&target], &computed, frame_size(&seq));
}

#[test]
fn targets_on_two_cameras_are_independent() {
    let t = TestInstance::new("indep");
    // Event-only waits here (the other tests run the default window), so
    // that both ways of taking a frame are held to the same boxes.
    let _d = daemon(&t, &["--workers", "2", "--frame-spin-us", "0"]);
    let (Some(a), Some(b)) = (sequence("S0601"), sequence("wakeboard7")) else {
        return;
    };
    let (sa, sb) = (Sequence::open(&a).unwrap(), Sequence::open(&b).unwrap());
    let a1 = sa.initial_box();
    // A second target on the same camera: another patch of the scene.
    let a2 = Rect {
        x: a1.x - 200.0,
        y: a1.y + 150.0,
        width: 40.0,
        height: 30.0,
    };
    let b1 = sb.initial_box();
    let mut updates = ibri_tests::updates(&t.instance);
    let _ca = Process::spawn(&[
        "camera",
        a.to_str().unwrap(),
        "--instance",
        t.name(),
        "--name",
        "cam-a",
        "--fps",
        "0",
        "--wait-targets",
        "2",
        "--lockstep",
    ]);
    let _cb = Process::spawn(&[
        "camera",
        b.to_str().unwrap(),
        "--instance",
        t.name(),
        "--name",
        "cam-b",
        "--fps",
        "0",
        "--wait-targets",
        "1",
        "--lockstep",
    ]);
    let starts = [
        start_in_thread(&t.instance, "cam-a", a1, PRESET),
        start_in_thread(&t.instance, "cam-a", a2, PRESET),
        start_in_thread(&t.instance, "cam-b", b1, PRESET),
    ];
    let ids: Vec<TargetId> = starts
        .into_iter()
        .map(|h| h.join().unwrap().unwrap())
        .collect();
    let frames = BTreeMap::from([
        (ids[0], sa.frames.len()),
        (ids[1], sa.frames.len()),
        (ids[2], sb.frames.len()),
    ]);
    let got = collect(&mut updates, &frames);
    // The cameras' frames differ in size: each target's updates carry its own.
    let (size_a, size_b) = (frame_size(&a), frame_size(&b));
    assert_ne!(size_a, size_b);
    let same = |what, id: usize, seq, rect, size| {
        assert_same_boxes(what, &got[&ids[id]], &single_run(seq, rect, PRESET), size)
    };
    same("cam-a target 1", 0, &sa, a1, size_a);
    same("cam-a target 2", 1, &sa, a2, size_a);
    same("cam-b target", 2, &sb, b1, size_b);
}

#[test]
fn control_errors_are_typed_and_leave_the_daemon_serving() {
    let t = TestInstance::new("errors");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = ibri_tests::synth(dir.path(), "scene", 300, 1);
    let _cam = ibri_tests::camera(&t, &seq, "synth", 30);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    // Wait for the camera's stream to exist.
    let good = Rect {
        x: 150.0,
        y: 180.0,
        width: 24.0,
        height: 14.0,
    };
    let rejected = |r: Result<TargetId, ClientError>| match r {
        Err(ClientError::Rejected(e)) => e,
        other => panic!("expected a typed refusal, got {other:?}"),
    };
    for _ in 0..200 {
        match c.start("synth", good).send() {
            Err(ClientError::Rejected(ControlError::UnknownCamera { .. })) => {
                std::thread::sleep(Duration::from_millis(20))
            }
            other => {
                other.unwrap();
                break;
            }
        }
    }
    assert!(matches!(
        rejected(c.start("nope", good).send()),
        ControlError::UnknownCamera { .. }
    ));
    let nan = Rect {
        x: f64::NAN,
        ..good
    };
    assert!(matches!(
        rejected(c.start("synth", nan).send()),
        ControlError::InvalidBox { .. }
    ));
    let inf = Rect {
        width: f64::INFINITY,
        ..good
    };
    assert!(matches!(
        rejected(c.start("synth", inf).send()),
        ControlError::InvalidBox { .. }
    ));
    let zero = Rect { width: 0.0, ..good };
    assert!(matches!(
        rejected(c.start("synth", zero).send()),
        ControlError::InvalidBox { .. }
    ));
    let negative = Rect {
        height: -5.0,
        ..good
    };
    assert!(matches!(
        rejected(c.start("synth", negative).send()),
        ControlError::InvalidBox { .. }
    ));
    let outside = Rect { x: 5000.0, ..good };
    assert!(matches!(
        rejected(c.start("synth", outside).send()),
        ControlError::BoxOutsideFrame {
            width: 640,
            height: 360,
            ..
        }
    ));
    // Samples grow with the box: one far larger than the frame would
    // exhaust the daemon's memory.
    let huge = Rect {
        x: 0.0,
        y: 0.0,
        width: 1e9,
        height: 1e9,
    };
    assert!(matches!(
        rejected(c.start("synth", huge).send()),
        ControlError::InvalidBox { .. }
    ));
    assert!(matches!(
        rejected(c.start("synth", good).preset("no-such-preset").send()),
        ControlError::BadPreset { .. }
    ));
    for (key, value) in [
        ("no_such_parameter", "1"),
        ("learning_rate", "fast"),
        ("max_image_sample_size", "1e12"),
    ] {
        assert!(matches!(
            rejected(c.start("synth", good).set(key, value).send()),
            ControlError::BadPreset { .. }
        ));
    }
    assert!(matches!(
        rejected(c.start("bad name!", good).send()),
        ControlError::InvalidName { .. }
    ));
    assert!(matches!(
        c.stop(TargetId(987654)),
        Err(ClientError::Rejected(ControlError::UnknownTarget {
            target: TargetId(987654)
        }))
    ));
    assert!(matches!(
        c.reinitialise(TargetId(987654), good),
        Err(ClientError::Rejected(ControlError::UnknownTarget { .. }))
    ));
    // Undecodable bytes and a future protocol version.
    for bytes in [b"garbage!".to_vec(), {
        let mut v = codec::encode_request(&Request::Status);
        v[4] = 99;
        v
    }] {
        let reply = codec::decode_response(&c.call_raw(&bytes, "raw").unwrap()).unwrap();
        assert!(
            matches!(
                reply,
                ibri_proto::Response::Error(ControlError::BadRequest { .. })
            ),
            "{reply:?}"
        );
    }
    // Still serving: the first target runs, a new one starts, status counts the refusals.
    let targets = c.list_targets().unwrap();
    assert_eq!(targets.len(), 1);
    let id = c
        .start("synth", good)
        .name("second")
        .set("learning_rate", 0.02)
        .send()
        .unwrap();
    c.reinitialise(id, good).unwrap();
    let s = c.status().unwrap();
    assert_eq!(s.targets, 2);
    assert!(s.request_errors >= 12, "{s:?}");
    c.stop(id).unwrap();
    assert_eq!(c.list_targets().unwrap().len(), 1);
}

#[test]
fn demo_runs_the_whole_service_and_top_shows_targets() {
    demo_follows_its_target(&[]);
    demo_follows_its_target(&["--preset", "ibri-fused"]);

    // `ibri top` against a daemon with one target of the fused tracker.
    let t = TestInstance::new("top");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = ibri_tests::synth(dir.path(), "scene", 200, 1);
    let _cam = ibri_tests::camera(&t, &seq, "topcam", 20);
    let s = Sequence::open(&seq).unwrap();
    start_in_thread(&t.instance, "topcam", s.initial_box(), "ibri-fused")
        .join()
        .unwrap()
        .unwrap();
    let o = std::process::Command::new(ibri_tests::ibri_bin())
        .args([
            "top",
            "--instance",
            t.name(),
            "--count",
            "2",
            "--interval",
            "0.5",
        ])
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    let row = text
        .lines()
        .rev()
        .find(|l| l.contains("topcam"))
        .unwrap_or_else(|| panic!("no target row in {text}"));
    let words: Vec<&str> = row.split_whitespace().collect();
    assert_eq!(words[3..5], ["ibri-fused", "tracking"], "{row}");
    let confidence: f64 = words[5].parse().unwrap();
    assert!(confidence > 0.0, "{row}");
}

/// `ibri demo` with `args` follows its synthetic target and loses no frame.
fn demo_follows_its_target(args: &[&str]) {
    let o = std::process::Command::new(ibri_tests::ibri_bin())
        .args(["demo", "--frames", "40", "--fps", "20"])
        .args(args)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(
        o.status.success(),
        "{text}{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let summary = text
        .lines()
        .find(|l| l.starts_with("summary:"))
        .unwrap_or_else(|| panic!("no summary in {text}"));
    // Under load a real-time service may skip frames, but loses none.
    let number = |after: &str| -> u64 {
        let words: Vec<&str> = summary.split_whitespace().collect();
        let i = words.iter().position(|w| *w == after).unwrap();
        words[i - 1].trim_end_matches(',').parse().unwrap()
    };
    let (updates, skipped) = (number("updates"), number("frames"));
    assert_eq!(updates + skipped, 40, "{summary}");
    let precision: f64 = summary
        .split("precision ")
        .nth(1)
        .unwrap()
        .split(',')
        .next()
        .unwrap()
        .parse()
        .unwrap();
    assert!(precision > 0.9, "{summary}");
    assert!(text.contains("end-to-end  p50"), "{text}");
}

#[test]
fn sigterm_stops_the_daemon_cleanly_and_releases_its_shared_memory() {
    let t = TestInstance::new("sigterm");
    let mut d = daemon(&t, &[]);
    let files = || shm_files(&t);
    assert!(
        files().len() > 1,
        "a running daemon holds shared memory: {:?}",
        files()
    );
    d.signal(rustix::process::Signal::TERM);
    let status = d
        .wait(Duration::from_secs(10))
        .expect("daemon exits on SIGTERM");
    assert!(status.success(), "{status:?}");
    // Only iceoryx2's per-prefix management file (never removed by design) is left.
    let left: Vec<_> = files()
        .into_iter()
        .filter(|p| !p.to_string_lossy().ends_with("global_mgmt"))
        .collect();
    assert!(left.is_empty(), "left behind: {left:?}");
}
