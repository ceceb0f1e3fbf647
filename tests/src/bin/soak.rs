//! `ibri-soak`: the service under sustained load. N cameras x M targets,
//! each camera playing a synthetic scene forwards and backwards (the target
//! never jumps) at a frame rate and size, for a duration; then latency
//! histograms per stage and end to end, frame accounting, status counts and
//! precision against the scene's truth per target, the daemon's CPU use and
//! memory, as text, JSON and a PNG timeline. It checks itself and exits
//! non-zero when a frame is unaccounted for, when a target is tracking in
//! fewer than `--min-tracking` of its frames or its precision is below
//! `--min-precision`, when p99 grows over the run beyond
//! `--max-p99-growth`, or when the daemon's memory grows beyond
//! `--max-rss-growth-mib`.

use std::collections::BTreeMap;
use std::path::PathBuf;
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::{ensure, Context};
use clap::Parser;
use hdrhistogram::Histogram;
use ibri_client::Connection;
use ibri_dataset::Sequence;
use ibri_proto::{Instance, PixelFormat, TargetId, TrackStatus, TrackUpdate};
use ibri_service::eval::plot::{draw_timeline, TimelinePoint};
use ibri_service::eval::{centre_error, PRECISION_THRESHOLD};
use ibri_service::follow::latency::{Latency, Stage, STAGES};
use ibri_service::replay::looped_frame;
use ibri_tests::{
    cpu_seconds, ibri_bin, rss_kib, start_target, synth_sized, wait_for_daemon, Process,
};
use serde::Serialize;

#[derive(Debug, Parser)]
#[command(name = "ibri-soak", about = "Soak test of the IBRI tracking service")]
struct Args {
    /// Cameras.
    #[arg(long, default_value_t = 1)]
    cameras: usize,
    /// Targets per camera.
    #[arg(long, default_value_t = 2)]
    targets: usize,
    /// Frames per second of each camera.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    #[arg(long, default_value_t = 640)]
    width: u32,
    #[arg(long, default_value_t = 480)]
    height: u32,
    /// Publish gray frames (one byte per pixel) instead of RGB ones.
    #[arg(long)]
    gray: bool,
    /// Seconds the cameras publish.
    #[arg(long, default_value_t = 30.0)]
    duration: f64,
    /// Daemon worker threads (0: one per core).
    #[arg(long, default_value_t = 0)]
    workers: usize,
    /// Microseconds the daemon's workers stay awake around each camera's
    /// next frame, 0 = sleep until the frame's event (default: the daemon's).
    #[arg(long)]
    frame_spin_us: Option<u64>,
    /// Seconds per timeline window.
    #[arg(long, default_value_t = 1.0)]
    window: f64,
    /// Fail if the last third's end-to-end p99 exceeds the first third's by
    /// this factor (plus 2 ms, below which a 2-core machine's scheduling
    /// noise dominates).
    #[arg(long, default_value_t = 2.0)]
    max_p99_growth: f64,
    /// Fail if the daemon's resident memory grows by more than this after
    /// the first window (MiB).
    #[arg(long, default_value_t = 64.0)]
    max_rss_growth_mib: f64,
    /// Fail if a target is tracking in fewer of its frames than this.
    #[arg(long, default_value_t = 0.95)]
    min_tracking: f64,
    /// Fail if a target's precision (centre within 20 px of the scene's
    /// truth) is below this.
    #[arg(long, default_value_t = 0.9)]
    min_precision: f64,
    /// A camera program to run instead of `ibri camera`, given the same
    /// arguments: a whitespace-separated command such as `python3
    /// client/python/examples/camera.py`.
    #[arg(long)]
    camera_command: Option<String>,
    /// Write the report as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Draw latency and memory over time into this PNG.
    #[arg(long)]
    plot: Option<PathBuf>,
}

#[derive(Debug, Default, Serialize)]
struct Quantiles {
    p50_us: u64,
    p90_us: u64,
    p99_us: u64,
    p999_us: u64,
    max_us: u64,
}

#[derive(Debug, Serialize)]
struct TargetReport {
    camera: String,
    published: u64,
    processed: u64,
    skipped: u64,
    updates_received: u64,
    /// Updates per status name.
    statuses: BTreeMap<&'static str, u64>,
    /// Of the updates carrying a frame, the fraction reporting tracking.
    tracking_fraction: f64,
    /// Of the updates carrying a frame, the fraction whose centre lies
    /// within 20 px of the scene's truth.
    precision: f64,
}

/// What one target's updates said.
#[derive(Debug, Default)]
struct Seen {
    statuses: BTreeMap<&'static str, u64>,
    frames: u64,
    tracking: u64,
    within: u64,
}

impl Seen {
    fn record(&mut self, u: &TrackUpdate, scene: &Sequence) {
        let status = u.status();
        *self.statuses.entry(status.name()).or_default() += 1;
        if !status.carries_frame() {
            return;
        }
        self.frames += 1;
        self.tracking += (status == TrackStatus::Tracking) as u64;
        // Frame sequence numbers count from 1 in publishing order.
        let k = looped_frame(
            u.frame_sequence.saturating_sub(1) as usize,
            scene.frames.len(),
        );
        if let Some(truth) = scene.groundtruth[k] {
            self.within += (centre_error(&truth, &u.rect) <= PRECISION_THRESHOLD) as u64;
        }
    }

    fn fraction(&self, n: u64) -> f64 {
        n as f64 / self.frames.max(1) as f64
    }
}

#[derive(Debug, Serialize)]
struct Memory {
    start_mib: f64,
    peak_mib: f64,
    end_mib: f64,
}

#[derive(Debug, Serialize)]
struct Report {
    cameras: usize,
    targets_per_camera: usize,
    fps: f64,
    width: u32,
    height: u32,
    rgb: bool,
    scene_frames: usize,
    duration_s: f64,
    latency: BTreeMap<String, Quantiles>,
    targets: BTreeMap<String, TargetReport>,
    daemon_cpu_percent_of_one_core: f64,
    daemon_memory: Memory,
    p99_first_third_ms: f64,
    p99_last_third_ms: f64,
    timeline: Vec<TimelinePoint>,
    failures: Vec<String>,
}

fn quantiles(h: &Histogram<u64>) -> Quantiles {
    Quantiles {
        p50_us: h.value_at_quantile(0.5),
        p90_us: h.value_at_quantile(0.9),
        p99_us: h.value_at_quantile(0.99),
        p999_us: h.value_at_quantile(0.999),
        max_us: h.max(),
    }
}

/// The decoded frames a camera loops: 60 (2 s at 30 fps), or fewer at
/// large frame sizes so that they stay within 256 MiB. A camera holds a few
/// frame buffers, not gigabytes (60 RGB 4K frames would be 1.5 GB per
/// camera), and streaming frames out of a large store loads the machine
/// the service is measured on (docs/performance.md).
fn scene_frames(width: u32, height: u32, format: PixelFormat) -> usize {
    const SCENE_BYTES: usize = 256 << 20;
    let frame = width as usize * height as usize * format.bytes_per_pixel();
    (SCENE_BYTES / frame.max(1)).clamp(8, 60)
}

/// How much of the synthetic path a scene covers, so that its target moves
/// as many pixels per frame as in the 60-frame, 640-wide scene whatever the
/// frame size and count (the whole path at 1080p in 43 frames would be 23 px
/// a frame for a 24 x 14 px vehicle, more than the tracker's search area
/// allows).
fn scene_span(frames: usize, width: u32) -> f64 {
    ((frames.max(2) - 1) as f64 / 59.0 * 640.0 / width as f64).min(1.0)
}

fn mib(kib: u64) -> f64 {
    kib as f64 / 1024.0
}

fn main() -> anyhow::Result<()> {
    let a = Args::parse();
    ensure!(
        a.cameras > 0 && a.targets > 0,
        "need at least one camera and one target"
    );
    ensure!(
        a.duration > 0.0 && a.window > 0.0,
        "duration and window must be positive"
    );
    let instance = Instance::new(&format!("soak-{}", std::process::id()))?;
    let dir = tempfile::tempdir()?;
    let bin = ibri_bin();

    // One synthetic scene per camera, looped.
    let format = if a.gray {
        PixelFormat::Gray8
    } else {
        PixelFormat::Rgb8
    };
    let scene_frames = scene_frames(a.width, a.height, format);
    let mut scenes = Vec::new();
    for k in 0..a.cameras {
        let name = format!("cam{k}");
        let size = Some((a.width as usize, a.height as usize));
        let seq = synth_sized(
            dir.path(),
            &name,
            scene_frames,
            k as u64 + 1,
            size,
            !a.gray,
            scene_span(scene_frames, a.width),
        )?;
        scenes.push(Sequence::open(&seq)?);
    }

    let mut daemon_args = vec!["daemon", "--instance", instance.as_str()];
    let workers = a.workers.to_string();
    if a.workers > 0 {
        daemon_args.extend(["--workers", &workers]);
    }
    let frame_spin = a.frame_spin_us.map(|us| us.to_string());
    if let Some(us) = &frame_spin {
        daemon_args.extend(["--frame-spin-us", us]);
    }
    let daemon = Process::spawn(&daemon_args);
    wait_for_daemon(&instance, Duration::from_secs(20));
    let rss_start = rss_kib(daemon.pid());
    let cpu_start = cpu_seconds(daemon.pid());

    let connection = Connection::open(&instance)?;
    let mut updates = connection.updates()?;
    let mut cameras = Vec::new();
    for (k, scene) in scenes.iter().enumerate() {
        let mut camera = match &a.camera_command {
            Some(command) => {
                let mut words = command.split_whitespace();
                let program = words.next().context("--camera-command is empty")?;
                let mut c = Command::new(program);
                c.args(words);
                c
            }
            None => {
                let mut c = Command::new(&bin);
                c.arg("camera");
                c
            }
        };
        let child = camera
            .args([scene.dir.to_str().unwrap(), "--instance", instance.as_str()])
            .args(["--name", &format!("cam{k}"), "--fps", &a.fps.to_string()])
            .args(["--duration", &a.duration.to_string()])
            // The first frame waits for every target, so that all start on
            // it, with its box.
            .args(["--wait-targets", &a.targets.to_string()])
            .stdin(Stdio::null())
            .stderr(Stdio::piped())
            .spawn()
            .context("spawning a camera")?;
        cameras.push(child);
    }
    // Each start returns once its camera's first frame came, and the camera
    // publishes it once all its targets are registered: start them at once.
    let starts: Vec<_> = scenes
        .iter()
        .enumerate()
        .flat_map(|(k, scene)| (0..a.targets).map(move |_| (k, scene.initial_box())))
        .map(|(k, rect)| {
            let instance = instance.clone();
            std::thread::spawn(move || {
                let mut control =
                    ibri_tests::control(&instance).with_timeout(Duration::from_secs(20));
                (
                    k,
                    start_target(&mut control, &format!("cam{k}"), rect, None, None),
                )
            })
        })
        .collect();
    let mut camera_of: BTreeMap<TargetId, usize> = BTreeMap::new();
    for start in starts {
        let (k, id) = start
            .join()
            .map_err(|_| anyhow::anyhow!("a start failed"))?;
        camera_of.insert(id, k);
    }
    let mut client = connection.control()?;
    println!(
        "soak: {} camera(s) x {} target(s), {}x{} {} at {} fps for {} s, a {}-frame scene played back and forth (instance {})",
        a.cameras,
        a.targets,
        a.width,
        a.height,
        if a.gray { "gray" } else { "RGB" },
        a.fps,
        a.duration,
        scene_frames,
        instance.as_str()
    );

    let mut latency = Latency::default();
    let mut seen: BTreeMap<TargetId, Seen> = BTreeMap::new();
    let mut timeline = Vec::new();
    let mut window = Histogram::<u64>::new(3).expect("valid precision");
    let start = Instant::now();
    let mut next_tick = Duration::from_secs_f64(a.window);
    let mut rss_peak = rss_start;
    let mut cameras_done = vec![false; cameras.len()];
    let mut published = vec![0u64; cameras.len()];
    // Run until every camera has finished, then drain what is in flight.
    let mut drain_until: Option<Instant> = None;
    loop {
        if let Some(u) = updates.next_timeout(Duration::from_millis(20))? {
            if let Some(&k) = camera_of.get(&u.target) {
                seen.entry(u.target).or_default().record(&u, &scenes[k]);
                if u.status().carries_frame() {
                    latency.record(&u);
                    let _ = window.record(Latency::stages(&u)[0] / 1000);
                }
            }
        }
        // Windows while the cameras publish: the drain after them has no
        // frames, and its empty windows would read as 0 ms latency.
        if drain_until.is_none() && start.elapsed() >= next_tick {
            let rss = rss_kib(daemon.pid());
            rss_peak = rss_peak.max(rss);
            timeline.push(TimelinePoint {
                t: start.elapsed().as_secs_f64(),
                p50_ms: window.value_at_quantile(0.5) as f64 / 1e3,
                p99_ms: window.value_at_quantile(0.99) as f64 / 1e3,
                rss_mib: mib(rss),
            });
            window.reset();
            next_tick += Duration::from_secs_f64(a.window);
        }
        for (k, cam) in cameras.iter_mut().enumerate() {
            if !cameras_done[k] {
                if let Some(status) = cam.try_wait()? {
                    let mut err = String::new();
                    use std::io::Read;
                    cam.stderr.take().map(|mut e| e.read_to_string(&mut err));
                    ensure!(status.success(), "camera {k} failed: {err}");
                    published[k] = err
                        .split_whitespace()
                        .skip_while(|w| *w != "published")
                        .nth(1)
                        .and_then(|n| n.parse().ok())
                        .with_context(|| format!("camera {k} did not report its count: {err}"))?;
                    cameras_done[k] = true;
                }
            }
        }
        match drain_until {
            None if cameras_done.iter().all(|d| *d) => {
                drain_until = Some(Instant::now() + Duration::from_secs(2))
            }
            Some(t) if Instant::now() >= t => break,
            _ => {}
        }
        ensure!(
            start.elapsed() < Duration::from_secs_f64(a.duration + 120.0),
            "the cameras did not finish"
        );
    }
    let cpu = cpu_seconds(daemon.pid()) - cpu_start;
    let wall = start.elapsed().as_secs_f64();
    let rss_end = rss_kib(daemon.pid());
    rss_peak = rss_peak.max(rss_end);

    let mut failures = Vec::new();
    let mut targets = BTreeMap::new();
    for info in client.list_targets()? {
        let Some(&k) = camera_of.get(&info.target) else {
            continue;
        };
        let got = seen.remove(&info.target).unwrap_or_default();
        let r = TargetReport {
            camera: info.camera.clone(),
            published: published[k],
            processed: info.frames_processed,
            skipped: info.frames_skipped,
            updates_received: got.frames,
            tracking_fraction: got.fraction(got.tracking),
            precision: got.fraction(got.within),
            statuses: got.statuses,
        };
        if r.tracking_fraction < a.min_tracking {
            failures.push(format!(
                "target {}: tracking in {:.1} % of its frames (at least {:.1} % wanted)",
                info.target,
                100.0 * r.tracking_fraction,
                100.0 * a.min_tracking
            ));
        }
        if r.precision < a.min_precision {
            failures.push(format!(
                "target {}: precision {:.3} against the scene's truth (at least {} wanted)",
                info.target, r.precision, a.min_precision
            ));
        }
        if r.processed + r.skipped != r.published {
            failures.push(format!(
                "target {}: published {} != processed {} + skipped {}",
                info.target, r.published, r.processed, r.skipped
            ));
        }
        if r.updates_received != r.processed {
            failures.push(format!(
                "target {}: {} updates received for {} frames processed",
                info.target, r.updates_received, r.processed
            ));
        }
        targets.insert(info.target.to_string(), r);
    }
    if targets.len() != camera_of.len() {
        failures.push(format!(
            "{} of {} targets still listed",
            targets.len(),
            camera_of.len()
        ));
    }
    let third = (timeline.len() / 3).max(1);
    let p99 = |w: &[TimelinePoint]| {
        let mut v: Vec<f64> = w.iter().map(|p| p.p99_ms).collect();
        v.sort_by(f64::total_cmp);
        v.get(v.len() / 2).copied().unwrap_or(0.0)
    };
    let (first, last) = if timeline.len() >= 3 {
        (
            p99(&timeline[..third]),
            p99(&timeline[timeline.len() - third..]),
        )
    } else {
        (0.0, 0.0)
    };
    if last > first * a.max_p99_growth + 2.0 {
        failures.push(format!(
            "p99 grew from {first:.2} ms (first third, median window) to {last:.2} ms (last third)"
        ));
    }
    let settled = timeline.first().map_or(mib(rss_start), |p| p.rss_mib);
    if mib(rss_peak) > settled + a.max_rss_growth_mib {
        failures.push(format!(
            "daemon memory grew from {settled:.1} MiB to {:.1} MiB",
            mib(rss_peak)
        ));
    }

    let mut lat = BTreeMap::new();
    for (i, stage) in STAGES.iter().enumerate() {
        lat.insert(stage.name.to_string(), quantiles(latency.histogram(i)));
    }
    let report = Report {
        cameras: a.cameras,
        targets_per_camera: a.targets,
        fps: a.fps,
        width: a.width,
        height: a.height,
        rgb: !a.gray,
        scene_frames,
        duration_s: a.duration,
        latency: lat,
        targets,
        daemon_cpu_percent_of_one_core: 100.0 * cpu / wall,
        daemon_memory: Memory {
            start_mib: mib(rss_start),
            peak_mib: mib(rss_peak),
            end_mib: mib(rss_end),
        },
        p99_first_third_ms: first,
        p99_last_third_ms: last,
        timeline,
        failures,
    };
    print_report(&report);
    if let Some(path) = &a.json {
        std::fs::write(path, serde_json::to_string_pretty(&report)?)
            .with_context(|| format!("writing {}", path.display()))?;
    }
    if let Some(path) = &a.plot {
        let title = format!(
            "soak: {} x {} targets, {}x{} @ {} fps, {} s",
            a.cameras, a.targets, a.width, a.height, a.fps, a.duration
        );
        draw_timeline(path, &title, &report.timeline)?;
    }
    drop(daemon);
    instance.remove_leftovers();
    ensure!(
        report.failures.is_empty(),
        "soak failed: {:?}",
        report.failures
    );
    Ok(())
}

fn print_report(r: &Report) {
    println!("latency (us)      p50      p90      p99    p99.9      max");
    for Stage { name, .. } in STAGES {
        let q = &r.latency[name];
        println!(
            "  {name:<11} {:>8} {:>8} {:>8} {:>8} {:>8}",
            q.p50_us, q.p90_us, q.p99_us, q.p999_us, q.max_us
        );
    }
    println!(
        "target   camera   published processed  skipped  received  tracking precision  statuses"
    );
    for (id, t) in &r.targets {
        let statuses: Vec<String> = t.statuses.iter().map(|(s, n)| format!("{s} {n}")).collect();
        println!(
            "  {id:<6} {:<8} {:>9} {:>9} {:>8} {:>9} {:>8.1}% {:>9.3}  {}",
            t.camera,
            t.published,
            t.processed,
            t.skipped,
            t.updates_received,
            100.0 * t.tracking_fraction,
            t.precision,
            statuses.join(", ")
        );
    }
    let m = &r.daemon_memory;
    println!(
        "daemon: CPU {:.0}% of one core; RSS start {:.1} MiB, peak {:.1} MiB, end {:.1} MiB",
        r.daemon_cpu_percent_of_one_core, m.start_mib, m.peak_mib, m.end_mib
    );
    println!(
        "end-to-end p99 (median window): first third {:.2} ms, last third {:.2} ms",
        r.p99_first_third_ms, r.p99_last_third_ms
    );
    for f in &r.failures {
        println!("FAIL: {f}");
    }
}
