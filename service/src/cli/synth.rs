//! `ibri synth`: write a synthetic sequence.

use std::path::PathBuf;

use clap::Args;

use crate::synth::{self, SynthConfig};

/// The scene options `ibri synth` and `ibri demo` share.
#[derive(Debug, Clone, Args)]
pub(crate) struct SceneArgs {
    #[arg(long, default_value_t = SynthConfig::default().frames)]
    frames: usize,
    #[arg(long, default_value_t = SynthConfig::default().seed)]
    seed: u64,
    /// Frame width in pixels.
    #[arg(long, default_value_t = SynthConfig::default().width)]
    width: usize,
    /// Frame height in pixels.
    #[arg(long, default_value_t = SynthConfig::default().height)]
    height: usize,
    /// Write RGB frames (the gray scene in every channel) instead of gray.
    #[arg(long)]
    rgb: bool,
}

impl SceneArgs {
    /// The scene, checked.
    pub(crate) fn config(&self) -> anyhow::Result<SynthConfig> {
        anyhow::ensure!(self.frames >= 2, "--frames must be at least 2");
        anyhow::ensure!(
            self.width >= 64 && self.height >= 64,
            "--width and --height must be at least 64"
        );
        Ok(SynthConfig {
            frames: self.frames,
            seed: self.seed,
            width: self.width,
            height: self.height,
            rgb: self.rgb,
            ..SynthConfig::default()
        })
    }
}

#[derive(Debug, Args)]
pub(crate) struct SynthArgs {
    /// Output sequence folder (gets img/ and groundtruth.txt).
    dir: PathBuf,
    #[command(flatten)]
    scene: SceneArgs,
    /// Target size in the last frame relative to the first.
    #[arg(long, default_value_t = 1.0)]
    growth: f64,
    /// Aspect ratio in the last frame relative to the first.
    #[arg(long, default_value_t = 1.0)]
    aspect_change: f64,
    /// Hide the target completely: START:LENGTH (0-based frames).
    #[arg(long, value_name = "START:LENGTH", value_parser = parse_occlusion)]
    occlusion: Option<(usize, usize)>,
    /// Leave out the look-alike vehicle in the next lane.
    #[arg(long)]
    no_distractor: bool,
    /// The part of the whole path the scene covers (0 to 1; less moves the
    /// target slower per frame).
    #[arg(long, default_value_t = SynthConfig::default().span)]
    span: f64,
}

fn parse_occlusion(s: &str) -> Result<(usize, usize), String> {
    let (a, b) = s.split_once(':').ok_or("expected START:LENGTH")?;
    Ok((
        a.parse().map_err(|e| format!("{e}"))?,
        b.parse().map_err(|e| format!("{e}"))?,
    ))
}

pub(crate) fn run(a: SynthArgs) -> anyhow::Result<()> {
    anyhow::ensure!(
        a.growth > 0.0 && a.aspect_change > 0.0,
        "--growth and --aspect-change must be positive"
    );
    anyhow::ensure!(a.span > 0.0 && a.span <= 1.0, "--span must lie in (0, 1]");
    let cfg = SynthConfig {
        growth: a.growth,
        aspect_change: a.aspect_change,
        occlusion: a.occlusion,
        distractor: !a.no_distractor,
        span: a.span,
        ..a.scene.config()?
    };
    synth::write(&a.dir, &cfg)?;
    println!("wrote {} frames to {}", cfg.frames, a.dir.display());
    Ok(())
}
