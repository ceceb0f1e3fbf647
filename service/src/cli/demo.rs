//! `ibri demo`: the whole service on a fresh machine. Starts a daemon and a
//! camera process (this same binary) publishing a synthetic aerial scene,
//! follows the synthetic target as a client, and prints boxes, rolling
//! latency and a summary: precision and AUC against the synthetic truth,
//! latency per stage, skipped frames.

use std::process::{Child, Command, Stdio};
use std::time::{Duration, Instant};

use anyhow::Context;
use clap::Args;
use ibri_client::Connection;
use ibri_proto::{Instance, Rect};

use crate::eval::Score;
use crate::follow::follow;
use crate::synth;
use ibri_dataset::Sequence;

#[derive(Debug, Args)]
pub(crate) struct DemoArgs {
    #[command(flatten)]
    scene: super::synth::SceneArgs,
    /// Camera frame rate.
    #[arg(long, default_value_t = 30.0)]
    fps: f64,
    /// Preset of the target (the daemon's default when absent).
    #[arg(long)]
    preset: Option<String>,
}

/// A child process stopped with SIGTERM (then SIGKILL) when dropped.
struct Process(Child);

impl Drop for Process {
    fn drop(&mut self) {
        if let Some(pid) = rustix::process::Pid::from_raw(self.0.id() as i32) {
            let _ = rustix::process::kill_process(pid, rustix::process::Signal::TERM);
        }
        let deadline = Instant::now() + Duration::from_secs(3);
        while Instant::now() < deadline {
            if let Ok(Some(_)) = self.0.try_wait() {
                return;
            }
            std::thread::sleep(Duration::from_millis(20));
        }
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

fn spawn(args: &[&str]) -> anyhow::Result<Process> {
    let exe = std::env::current_exe().context("locating the ibri binary")?;
    let child = Command::new(exe)
        .args(args)
        .stdin(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .context("spawning")?;
    Ok(Process(child))
}

pub(crate) fn run(a: DemoArgs) -> anyhow::Result<()> {
    let cfg = a.scene.config()?;
    let dir = tempfile::tempdir()?;
    let seq_dir = dir.path().join("synthetic");
    synth::write(&seq_dir, &cfg)?;
    let seq = Sequence::open(&seq_dir)?;
    let name = format!("demo-{}", std::process::id());
    let instance = Instance::new(&name)?;
    println!(
        "synthetic scene: {} frames of {}x{}; instance {name}",
        cfg.frames, cfg.width, cfg.height
    );

    let daemon = spawn(&["daemon", "--instance", &name])?;
    let connection = Connection::open(&instance)?;
    let mut client = connection
        .control()?
        .with_timeout(Duration::from_millis(200));
    let deadline = Instant::now() + Duration::from_secs(10);
    while client.status().is_err() {
        anyhow::ensure!(Instant::now() < deadline, "the daemon did not come up");
    }
    println!("daemon up; camera publishing at {} fps", a.fps);
    let fps = a.fps.to_string();
    let camera = spawn(&[
        "camera",
        seq_dir.to_str().unwrap(),
        "--instance",
        &name,
        "--name",
        "synthetic",
        "--fps",
        &fps,
    ])?;

    let f = follow(
        &instance,
        "synthetic",
        seq.initial_box(),
        a.preset.as_deref(),
        Duration::from_secs(2),
        seq.frames.len(),
        |u, lat| {
            if u.frame_sequence % 15 == 1 {
                let [x, y, w, h] = u.rect.to_one_based();
                println!(
                "frame {:>4} {:<9} box {x:>6.1},{y:>6.1},{w:>5.1},{h:>5.1}  latency p50 {:>6} us p99 {:>6} us",
                u.frame_sequence,
                u.status().name(),
                lat.quantile_us(0, 0.5),
                lat.quantile_us(0, 0.99)
            );
            }
        },
    )?;
    // Score every frame: a skipped frame keeps the last box shown.
    let framed: Vec<_> = f.framed().collect();
    let mut boxes: Vec<Option<Rect>> = vec![None; seq.frames.len()];
    for u in &framed {
        if let Some(slot) = boxes.get_mut(u.frame_sequence.saturating_sub(1) as usize) {
            *slot = Some(u.rect);
        }
    }
    let mut last = None;
    for b in &mut boxes {
        if b.is_some() {
            last = *b;
        } else {
            *b = last;
        }
    }
    let score = Score::new(&seq.groundtruth, &boxes);
    let skipped: u64 = framed.iter().map(|u| u.telemetry.skipped_frames).sum();
    println!(
        "\nsummary: {} updates for {} frames, {skipped} frames skipped; precision {:.3}, success AUC {:.3}",
        framed.len(),
        seq.frames.len(),
        score.precision,
        score.auc
    );
    println!("latency per stage:\n{}", f.latency.report());
    drop((camera, daemon, client));
    instance.remove_leftovers();
    Ok(())
}
