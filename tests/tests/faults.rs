//! Faults with real processes: a camera killed mid-stream and restarted.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use ibri_client::{Control, Updates};
use ibri_dataset::Sequence;
use ibri_proto::{TrackStatus, TrackUpdate};
use ibri_service::follow::follow;
use ibri_tests::{
    camera, daemon, daemon_with_env, rss_kib, start_target, synth, Process, TestInstance,
};
use iceoryx2::node::{Node, NodeState};
use iceoryx2::prelude::{ipc, CallbackProgression};
use rustix::process::Signal;

fn dead_nodes(t: &TestInstance) -> usize {
    let mut dead = 0;
    let _ = Node::<ipc::Service>::list(&t.instance.config(), |s| {
        if matches!(s, NodeState::Dead(_)) {
            dead += 1;
        }
        CallbackProgression::Continue
    });
    dead
}

/// A daemon of `t` started with the configuration `config`, and cameras
/// `cam-a` and `cam-b` at 30 fps on scenes of the two seeds, all in `dir`.
/// Dropped cameras first, then the daemon.
struct TwoCameras {
    cameras: [Process; 2],
    _daemon: Process,
    scenes: [PathBuf; 2],
}

impl TwoCameras {
    fn start(t: &TestInstance, dir: &Path, config: &str, seeds: [u64; 2]) -> TwoCameras {
        let file = dir.join("daemon.toml");
        std::fs::write(&file, config).unwrap();
        let daemon = daemon(t, &["--config", file.to_str().unwrap()]);
        let scenes = [
            synth(dir, "a", 600, seeds[0]),
            synth(dir, "b", 600, seeds[1]),
        ];
        let cameras = [
            camera(t, &scenes[0], "cam-a", 30),
            camera(t, &scenes[1], "cam-b", 30),
        ];
        TwoCameras {
            cameras,
            _daemon: daemon,
            scenes,
        }
    }
}

#[test]
fn killed_camera_reports_source_lost_is_cleaned_up_and_resumes() {
    let t = TestInstance::new("camkill");
    let dir = tempfile::tempdir().unwrap();
    // No periodic clean-up within the test: the camera's silence triggers it.
    let mut two = TwoCameras::start(&t, dir.path(), "cleanup_interval_ms = 600000\n", [1, 2]);
    let [sa, sb] = two.scenes.clone();
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let mut updates = ibri_tests::updates(&t.instance);
    let first = |seq: &std::path::Path| Sequence::open(seq).unwrap().initial_box();
    let (ta, tb) = (
        start_target(&mut c, "cam-a", first(&sa), None, None),
        start_target(&mut c, "cam-b", first(&sb), None, None),
    );
    let seen = |updates: &mut Updates,
                until: &dyn Fn(&ibri_proto::TrackUpdate) -> bool,
                timeout: Duration|
     -> (bool, Vec<ibri_proto::TrackUpdate>) {
        let deadline = Instant::now() + timeout;
        let mut all = Vec::new();
        while Instant::now() < deadline {
            if let Some(u) = updates.next_timeout(Duration::from_millis(50)).unwrap() {
                all.push(u);
                if until(&u) {
                    return (true, all);
                }
            }
        }
        (false, all)
    };
    // Both track.
    let (ok, _) = seen(
        &mut updates,
        &|u| u.target == ta && u.frame_sequence >= 10,
        Duration::from_secs(20),
    );
    assert!(ok, "camera A's target never tracked");

    two.cameras[0].signal(Signal::KILL);
    let killed = Instant::now();
    let (ok, during) = seen(
        &mut updates,
        &|u| u.target == ta && u.status() == TrackStatus::SourceLost,
        Duration::from_secs(5),
    );
    let waited = killed.elapsed();
    assert!(ok, "no source-lost update within 5 s");
    // Documented bound: source_lost_ms (500) + one worker tick (100) + scheduling.
    assert!(
        waited < Duration::from_millis(1500),
        "source-lost after {waited:?}"
    );
    assert!(
        during
            .iter()
            .any(|u| u.target == tb && u.status() == TrackStatus::Tracking),
        "camera B's target stopped too"
    );
    let _ = two.cameras[0].wait(Duration::from_secs(2));

    // The daemon removes the dead camera's resources once it finds the camera silent.
    let deadline = Instant::now() + Duration::from_secs(5);
    while dead_nodes(&t) > 0 {
        assert!(Instant::now() < deadline, "dead camera node not cleaned up");
        std::thread::sleep(Duration::from_millis(50));
    }
    assert_eq!(
        c.list_targets()
            .unwrap()
            .iter()
            .find(|i| i.target == ta)
            .unwrap()
            .status,
        TrackStatus::SourceLost
    );

    // A camera of the same name comes back: the target resumes.
    let _cam_a2 = camera(&t, &sa, "cam-a", 30);
    let (ok, _) = seen(
        &mut updates,
        &|u| u.target == ta && u.status() == TrackStatus::Tracking,
        Duration::from_secs(10),
    );
    assert!(ok, "target did not resume on the restarted camera");
    // Re-initialising on the restarted camera works too.
    c.reinitialise(ta, Sequence::open(&sa).unwrap().initial_box())
        .unwrap();
}

/// A follower asked for N frames gets N frames' boxes even when a notice
/// (the camera gone silent and back) arrives between them.
#[test]
fn a_follow_counts_frames_not_the_notices_between_them() {
    let t = TestInstance::new("follownotice");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "a", 600, 5);
    let first = Sequence::open(&seq).unwrap().initial_box();
    let cam = camera(&t, &seq, "cam", 30);
    // `follow` starts its target at once: wait for the camera's stream.
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let probe = start_target(&mut c, "cam", first, None, None);
    c.stop(probe).unwrap();
    let (mut framed, mut killed, mut restarted) = (0, false, None);
    let f = follow(
        &t.instance,
        "cam",
        first,
        None,
        Duration::from_secs(10),
        30,
        |u, _| {
            framed += usize::from(u.status().carries_frame());
            if framed == 10 && !killed {
                cam.signal(Signal::KILL);
                killed = true;
            }
            if u.status() == TrackStatus::SourceLost && restarted.is_none() {
                restarted = Some(camera(&t, &seq, "cam", 30));
            }
        },
    )
    .unwrap();
    assert!(
        restarted.is_some(),
        "no source-lost notice: {:?}",
        f.updates
    );
    assert_eq!(f.framed().count(), 30);
    assert_eq!(f.updates.len(), 31);
}

/// A node of the test's own and a camera's frame service, opened through
/// it as the daemon's peers open it.
fn frames_service(
    t: &TestInstance,
    camera: &ibri_proto::CameraName,
    how: ibri_proto::services::Open,
) -> (Node<ipc::Service>, ibri_proto::services::FrameService) {
    let node = iceoryx2::prelude::NodeBuilder::new()
        .config(&t.instance.config())
        .create::<ipc::Service>()
        .unwrap();
    let svc = ibri_proto::services::frames(&node, &t.instance, camera, how).unwrap();
    (node, svc)
}

/// New frames on a camera's stream, read with a plain subscriber.
fn frames_flow(t: &TestInstance, camera: &str, within: Duration) -> bool {
    let name = ibri_proto::CameraName::new(camera).unwrap();
    let (_node, svc) = frames_service(t, &name, ibri_proto::services::Open::Existing);
    let sub = svc.subscriber_builder().create().unwrap();
    let _ = sub.receive();
    let deadline = Instant::now() + within;
    while Instant::now() < deadline {
        if sub.receive().unwrap().is_some() {
            return true;
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    false
}

#[test]
fn killed_daemon_restarts_without_cleanup_and_clients_reconnect() {
    let t = TestInstance::new("dkill");
    let mut d1 = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "a", 600, 3);
    let mut cam = camera(&t, &seq, "cam", 30);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_millis(500));
    let rect = Sequence::open(&seq).unwrap().initial_box();
    start_target(&mut c, "cam", rect, None, None);

    d1.signal(Signal::KILL);
    let _ = d1.wait(Duration::from_secs(2));
    // The outage is a typed error, and the camera goes on without blocking.
    assert!(matches!(
        c.status(),
        Err(ibri_client::ClientError::Timeout { .. })
    ));
    assert!(
        cam.child.try_wait().unwrap().is_none(),
        "camera died with the daemon"
    );
    assert!(
        frames_flow(&t, "cam", Duration::from_secs(2)),
        "camera blocked while the daemon was dead"
    );

    // A new daemon starts over the dead one's resources, and the same
    // client object reaches it.
    let _d2 = daemon(&t, &[]);
    let s = c
        .status()
        .expect("client reconnects to the restarted daemon");
    assert_eq!(s.targets, 0);
    c.start("cam", rect).send().unwrap();
    assert!(cam.child.try_wait().unwrap().is_none());
}

#[test]
fn killed_or_stuck_clients_do_not_disturb_the_daemon() {
    let t = TestInstance::new("ckill");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "a", 600, 4);
    let _cam = camera(&t, &seq, "cam", 30);
    // A stuck client: subscribed, never reading.
    let _stuck = ibri_tests::updates(&t.instance);
    // A client process that starts a target and is then killed.
    let mut follower = Process::spawn(&[
        "follow",
        seq.to_str().unwrap(),
        "--instance",
        t.name(),
        "--camera",
        "cam",
    ]);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(5));
    let deadline = Instant::now() + Duration::from_secs(20);
    while c
        .list_targets()
        .unwrap()
        .iter()
        .all(|i| i.status != TrackStatus::Tracking)
    {
        assert!(
            Instant::now() < deadline,
            "the follower's target never started"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    follower.signal(Signal::KILL);
    let _ = follower.wait(Duration::from_secs(2));
    let target = c.list_targets().unwrap()[0].target;
    // Its target keeps running, and updates keep coming although one
    // subscriber never reads (its queue overflows; nobody blocks).
    let mut updates = ibri_tests::updates(&t.instance).only(target);
    let mut got = 0;
    let until = Instant::now() + Duration::from_secs(12);
    while got < 300 && Instant::now() < until {
        if updates
            .next_timeout(Duration::from_millis(200))
            .unwrap()
            .is_some()
        {
            got += 1;
        }
    }
    assert!(got >= 300, "only {got} updates after the client was killed");
    let info = c.list_targets().unwrap();
    assert_eq!(info.len(), 1);
    assert!(info[0].frames_processed > 300);
}

#[test]
fn overload_skips_to_the_newest_frame_and_accounts_for_every_frame() {
    let t = TestInstance::new("overload");
    let d = daemon(&t, &["--workers", "1"]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "a", 600, 5);
    let frames = Sequence::open(&seq).unwrap().frames.len() as u64;
    let mut updates = ibri_tests::updates(&t.instance);
    // As fast as the camera can decode and publish: faster than the tracker.
    let mut cam = Process::spawn(&[
        "camera",
        seq.to_str().unwrap(),
        "--instance",
        t.name(),
        "--name",
        "fast",
        "--fps",
        "0",
        "--wait-targets",
        "1",
    ]);
    let rss_start = rss_kib(d.pid());
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(20));
    let rect = Sequence::open(&seq).unwrap().initial_box();
    let target = start_target(&mut c, "fast", rect, None, None);
    let (mut processed, mut skipped, mut last) = (0u64, 0u64, 0u64);
    let mut rss_peak = rss_start;
    let until = Instant::now() + Duration::from_secs(60);
    while last < frames && Instant::now() < until {
        if let Some(u) = updates.next_timeout(Duration::from_millis(200)).unwrap() {
            if u.target == target && u.status().carries_frame() {
                processed += 1;
                skipped += u.telemetry.skipped_frames;
                last = u.frame_sequence;
                rss_peak = rss_peak.max(rss_kib(d.pid()));
            }
        }
    }
    let status = cam.wait(Duration::from_secs(30)).expect("camera finished");
    assert!(
        status.success(),
        "the camera never blocked and finished: {status:?}"
    );
    assert_eq!(last, frames, "the newest frame is always processed");
    assert_eq!(
        processed + skipped,
        frames,
        "published = processed + skipped"
    );
    assert!(
        skipped > 0,
        "the camera was not faster than the tracker (nothing skipped)"
    );
    // Memory stays bounded: frames are read in place, queues are bounded.
    assert!(
        rss_peak < rss_start + 200 * 1024,
        "daemon RSS grew from {rss_start} KiB to {rss_peak} KiB"
    );
    eprintln!("overload: {processed} processed, {skipped} skipped of {frames}; daemon RSS {rss_start} -> {rss_peak} KiB");
}

#[test]
fn bad_frames_are_rejected_counted_and_the_daemon_keeps_serving() {
    use ibri_proto::{clock, FrameHeader, PixelFormat, FRAME_PROTOCOL_VERSION};
    let t = TestInstance::new("badframes");
    let _d = daemon(&t, &["--workers", "1"]);
    // A hand-made camera that writes whatever header it likes.
    let cam = ibri_proto::CameraName::new("raw").unwrap();
    let (node, svc) = frames_service(&t, &cam, ibri_proto::services::Open::OrCreate);
    let publisher = svc
        .publisher_builder()
        .initial_max_slice_len(640 * 360)
        .allocation_strategy(iceoryx2::prelude::AllocationStrategy::PowerOfTwo)
        .create()
        .unwrap();
    let notifier = ibri_proto::services::event(&node, &t.instance.frames_event(&cam))
        .unwrap()
        .notifier_builder()
        .create()
        .unwrap();
    let texture: Vec<u8> = (0..640 * 360).map(|i| ((i * 7919) % 251) as u8).collect();
    let good = |sequence: u64| FrameHeader {
        protocol_version: FRAME_PROTOCOL_VERSION,
        pixel_format: PixelFormat::Gray8.code(),
        width: 640,
        height: 360,
        stride: 640,
        sequence,
        capture_ns: clock::monotonic_ns(),
        publish_ns: clock::monotonic_ns(),
        ..FrameHeader::default()
    };
    let send = |h: FrameHeader, len: usize| {
        let sample = publisher.loan_slice_uninit(len).unwrap();
        let mut sample = sample.write_from_fn(|i| texture[i % texture.len()]);
        *sample.user_header_mut() = h;
        sample.send().unwrap();
        notifier.notify().unwrap();
    };
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let inst = t.instance.clone();
    let starter = std::thread::spawn(move || {
        let mut c = ibri_tests::control(&inst).with_timeout(Duration::from_secs(10));
        c.start(
            "raw",
            ibri_proto::Rect {
                x: 300.0,
                y: 150.0,
                width: 30.0,
                height: 20.0,
            },
        )
        .send()
    });
    let mut seq = 0;
    while !starter.is_finished() {
        seq += 1;
        send(good(seq), 640 * 360);
        std::thread::sleep(Duration::from_millis(30));
    }
    let target = starter.join().unwrap().unwrap();

    let counter =
        |c: &mut Control, f: fn(&ibri_proto::control::DaemonStatus) -> u64| f(&c.status().unwrap());
    let wait_for =
        |c: &mut Control, f: fn(&ibri_proto::control::DaemonStatus) -> u64, want: u64| {
            let deadline = Instant::now() + Duration::from_secs(5);
            while counter(c, f) < want {
                assert!(
                    Instant::now() < deadline,
                    "counter stuck at {} (want {want})",
                    counter(c, f)
                );
                std::thread::sleep(Duration::from_millis(10));
            }
        };
    let bad: Vec<(FrameHeader, usize)> = vec![
        (
            FrameHeader {
                protocol_version: 9,
                ..good(0)
            },
            640 * 360,
        ),
        (
            FrameHeader {
                pixel_format: 77,
                ..good(0)
            },
            640 * 360,
        ),
        (
            FrameHeader {
                width: 0,
                ..good(0)
            },
            640 * 360,
        ),
        (
            FrameHeader {
                width: 100_000,
                height: 100_000,
                ..good(0)
            },
            640 * 360,
        ),
        (
            FrameHeader {
                stride: 100,
                ..good(0)
            },
            640 * 360,
        ),
        (good(0), 1000),
        (
            FrameHeader {
                pixel_format: PixelFormat::Rgba8.code(),
                width: 4000,
                height: 3000,
                stride: 16000,
                ..good(0)
            },
            640 * 360,
        ),
    ];
    for (k, (mut h, len)) in bad.into_iter().enumerate() {
        seq += 1;
        h.sequence = seq;
        send(h, len);
        wait_for(&mut c, |s| s.frames_rejected, k as u64 + 1);
    }
    // Going backwards, repeating, and a capture time in the future.
    send(good(1), 640 * 360);
    wait_for(&mut c, |s| s.frames_out_of_order, 1);
    send(good(1), 640 * 360);
    wait_for(&mut c, |s| s.frames_out_of_order, 2);
    seq += 1;
    send(
        FrameHeader {
            capture_ns: clock::monotonic_ns() + 3_600_000_000_000,
            ..good(seq)
        },
        640 * 360,
    );
    wait_for(&mut c, |s| s.frames_bad_timestamp, 1);

    // Still serving: the target tracks the next good frame.
    let mut updates = ibri_tests::updates(&t.instance).only(target);
    seq += 1;
    send(good(seq), 640 * 360);
    // (Updates for earlier frames may still be on their way.)
    let u = loop {
        let u = updates
            .next_timeout(Duration::from_secs(5))
            .unwrap()
            .expect("an update for the good frame");
        if u.frame_sequence >= seq {
            break u;
        }
    };
    assert_eq!((u.frame_sequence, u.status()), (seq, TrackStatus::Tracking));
    assert_eq!(c.status().unwrap().frames_rejected, 7);
}

#[test]
fn configured_limits_are_enforced_with_typed_errors() {
    let t = TestInstance::new("limits");
    let dir = tempfile::tempdir().unwrap();
    let two = TwoCameras::start(&t, dir.path(), "max_targets = 2\nmax_cameras = 1\n", [6, 7]);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let rect = Sequence::open(&two.scenes[0]).unwrap().initial_box();
    start_target(&mut c, "cam-a", rect, None, None);
    let refused = |r: Result<ibri_client::TargetId, ibri_client::ClientError>| match r {
        Err(ibri_client::ClientError::Rejected(e)) => e,
        other => panic!("expected a refusal, got {other:?}"),
    };
    // A second camera is over the limit of one.
    std::thread::sleep(Duration::from_millis(200));
    assert_eq!(
        refused(c.start("cam-b", rect).send()),
        ibri_proto::ControlError::TooManyCameras { limit: 1 }
    );
    c.start("cam-a", rect).send().unwrap();
    assert_eq!(
        refused(c.start("cam-a", rect).send()),
        ibri_proto::ControlError::TooManyTargets { limit: 2 }
    );
    assert_eq!(c.status().unwrap().targets, 2);
}

#[test]
fn a_leased_target_lives_while_renewed_and_stops_when_its_client_goes_silent() {
    let t = TestInstance::new("lease");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "a", 600, 8);
    let _cam = camera(&t, &seq, "cam", 30);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let rect = Sequence::open(&seq).unwrap().initial_box();
    let lease = Duration::from_millis(500);
    let target = start_target(&mut c, "cam", rect, None, Some(lease));
    for _ in 0..8 {
        std::thread::sleep(Duration::from_millis(200));
        c.renew(target).unwrap();
    }
    assert_eq!(
        c.list_targets().unwrap().len(),
        1,
        "renewed target must live past its lease"
    );
    // The client goes silent (as if killed): the lease runs out.
    let silent = Instant::now();
    while !c.list_targets().unwrap().is_empty() {
        assert!(
            silent.elapsed() < Duration::from_secs(3),
            "lease never expired"
        );
        std::thread::sleep(Duration::from_millis(20));
    }
    assert!(silent.elapsed() >= lease - Duration::from_millis(50));
    assert!(matches!(
        c.renew(target),
        Err(ibri_client::ClientError::Rejected(
            ibri_proto::ControlError::UnknownTarget { .. }
        ))
    ));
}

#[test]
fn a_start_the_client_gave_up_on_leaves_no_target_behind() {
    use ibri_client::{Camera, ClientError, Connection};
    use ibri_proto::{clock, PixelFormat, Rect};
    let t = TestInstance::new("latestart");
    // The daemon's own start timeout (3 s) outlasts the client's default (2 s).
    let _d = daemon(&t, &[]);
    let connection = Connection::open(&t.instance).unwrap();
    let (w, h) = (320u32, 240u32);
    let mut camera = connection.camera("late", (w * h) as usize).unwrap();
    let texture: Vec<u8> = (0..w * h).map(|i| ((i * 7919) % 251) as u8).collect();
    let publish = |camera: &mut Camera| {
        camera.connect_readers().unwrap();
        let mut loan = camera.loan(w, h, w, PixelFormat::Gray8).unwrap();
        loan.write_rows(&texture, w as usize).unwrap();
        camera.publish(loan, clock::monotonic_ns()).unwrap();
    };
    let mut updates = connection.updates().unwrap();
    let rect = Rect {
        x: 140.0,
        y: 100.0,
        width: 40.0,
        height: 30.0,
    };
    let start = |rect: Rect| {
        let inst = t.instance.clone();
        std::thread::spawn(move || ibri_tests::control(&inst).start("late", rect).send())
    };
    // A camera still starting up: its first frame comes 2.5 s after the
    // start, when the client (default timeout) has given up.
    let starter = start(rect);
    std::thread::sleep(Duration::from_millis(2500));
    let result = starter.join().unwrap();
    assert!(
        matches!(
            result,
            Err(ClientError::Rejected(
                ibri_proto::ControlError::NoFrames { .. }
            ))
        ),
        "{result:?}"
    );
    for _ in 0..20 {
        publish(&mut camera);
        std::thread::sleep(Duration::from_millis(50));
    }
    let mut c = ibri_tests::control(&t.instance);
    assert_eq!(c.list_targets().unwrap(), []);
    // At most the notice that the abandoned target stopped; no frame tracked.
    while let Some(u) = updates.next_timeout(Duration::ZERO).unwrap() {
        assert_eq!(u.status(), TrackStatus::Stopped, "{u:?}");
    }
    // With frames flowing, the same start succeeds and its target runs.
    let starter = start(rect);
    let target = loop {
        publish(&mut camera);
        if starter.is_finished() {
            break starter.join().unwrap().unwrap();
        }
        std::thread::sleep(Duration::from_millis(50));
    };
    publish(&mut camera);
    let u = updates
        .next_timeout(Duration::from_secs(5))
        .unwrap()
        .unwrap();
    assert_eq!(u.target, target);
    assert_eq!(c.list_targets().unwrap().len(), 1);
}

#[test]
fn a_tracker_whose_numbers_go_bad_is_lost_and_the_others_go_on() {
    let t = TestInstance::new("badnum");
    let _d = daemon(&t, &[]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "cam", 300, 3);
    // Valid parameters whose ADMM penalty overflows f32 by the third
    // iteration: the filter turns into NaN on the first frame.
    let bad = dir.path().join("overflowing.toml");
    std::fs::write(
        &bad,
        "base = \"ibri-reference\"\nadmm_beta = 1e30\nadmm_mu_max = 1e300\n",
    )
    .unwrap();
    let mut updates = ibri_tests::updates(&t.instance);
    let _cam = camera(&t, &seq, "cam", 30);
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let rect = Sequence::open(&seq).unwrap().initial_box();
    let good = start_target(&mut c, "cam", rect, None, None);
    let bad_id = start_target(&mut c, "cam", rect, Some(bad.to_str().unwrap()), None);
    let (mut good_tracking, mut bad_lost, mut bad_tracking) = (0, 0, 0);
    for_updates(&mut updates, Duration::from_secs(3), |u| {
        if u.target == good {
            assert_eq!(u.status(), TrackStatus::Tracking, "{u:?}");
            good_tracking += 1;
        } else if u.target == bad_id {
            // The published box is always a real one, the last good box.
            assert!(u.rect.is_finite(), "{u:?}");
            match u.status() {
                TrackStatus::Lost => bad_lost += 1,
                TrackStatus::Tracking => bad_tracking += 1,
                s => panic!("unexpected status {s:?}"),
            }
        }
    });
    assert!(
        good_tracking >= 30,
        "the good target went on: {good_tracking}"
    );
    assert!(bad_lost >= 30, "the bad target reports lost: {bad_lost}");
    // Only the start frame (no update yet) can report tracking.
    assert!(bad_tracking <= 1, "{bad_tracking}");
    let status = c.status().unwrap();
    assert_eq!(status.targets, 2, "{status:?}");
}

/// A tracker's bug costs its own target only. Debug builds of the daemon
/// make every update of the targets of the camera `IBRI_PANIC_CAMERA`
/// panic (no input is known to): that target reports lost at its last box
/// once and gets no more updates, the worker (one for both cameras) serves
/// the other target on, and a re-initialise starts a new tracker.
#[test]
fn a_panicking_tracker_costs_only_its_own_target() {
    let t = TestInstance::new("panic");
    let _d = daemon_with_env(&t, &["--workers", "1"], &[("IBRI_PANIC_CAMERA", "faulty")]);
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "cam", 300, 5);
    let rect = Sequence::open(&seq).unwrap().initial_box();
    let mut updates = ibri_tests::updates(&t.instance);
    let (_cam, _faulty) = (camera(&t, &seq, "cam", 30), camera(&t, &seq, "faulty", 30));
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(10));
    let good = start_target(&mut c, "cam", rect, None, None);
    let bad = start_target(&mut c, "faulty", rect, None, None);
    // The bad target's statuses, and how many updates the good one had.
    let watch = |updates: &mut Updates, seconds: u64| {
        let (mut statuses, mut good_tracking) = (Vec::new(), 0);
        for_updates(updates, Duration::from_secs(seconds), |u| {
            if u.target == good {
                assert_eq!(u.status(), TrackStatus::Tracking, "{u:?}");
                good_tracking += 1;
            } else if u.target == bad {
                if u.status() == TrackStatus::Lost {
                    assert!(u.rect.iou(&rect) > 0.9, "lost at its last box: {u:?}");
                }
                statuses.push(u.status());
            }
        });
        (statuses, good_tracking)
    };
    let (statuses, good_tracking) = watch(&mut updates, 3);
    assert_eq!(
        statuses,
        [TrackStatus::Tracking, TrackStatus::Lost],
        "the start, then one lost update (a release build of ibri injects no fault)"
    );
    assert!(
        good_tracking >= 30,
        "the other target went on: {good_tracking}"
    );
    assert_eq!(c.status().unwrap().targets, 2);
    c.reinitialise(bad, rect).unwrap();
    let (statuses, good_tracking) = watch(&mut updates, 2);
    assert_eq!(statuses, [TrackStatus::Tracking, TrackStatus::Lost]);
    assert!(good_tracking >= 20, "{good_tracking}");
}

/// Every update that arrives `within` the next while, to `each`.
fn for_updates(updates: &mut Updates, within: Duration, mut each: impl FnMut(TrackUpdate)) {
    let until = Instant::now() + within;
    while Instant::now() < until {
        if let Some(u) = updates.next_timeout(Duration::from_millis(100)).unwrap() {
            each(u);
        }
    }
}
