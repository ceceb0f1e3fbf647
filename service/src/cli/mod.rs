//! The `ibri` command line: argument parsing and dispatch. Each subcommand
//! lives in its own module.

mod bench;
mod camera;
mod daemon;
mod demo;
mod eval;
mod follow;
mod mavlink;
mod presets;
mod synth;
mod top;
mod track;
mod tune;

use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::Arc;

use clap::{Args, Parser, Subcommand};

use crate::resources::{self, ResourceError};
use ibri_dataset::Sequence;
use ibri_tracker::{ColorNames, Params};

#[derive(Debug, Parser)]
#[command(
    name = "ibri",
    version,
    about = "IBRI visual object tracking: tracker, evaluation and service tools"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Track image sequences and score them against their ground truth.
    ///
    /// A sequence that fails (a frame that does not decode) is named and left
    /// without result files while the others are tracked; the command then
    /// exits non-zero. A JPEG frame cut short is tracked as decoded, with a
    /// warning.
    Track(track::TrackArgs),
    /// Time the tracker on one core: per-stage milliseconds and frames per
    /// second per sequence, and their median.
    Bench(bench::BenchArgs),
    /// Score result files with One-Pass Evaluation (precision and success AUC).
    Eval(eval::EvalArgs),
    /// Choose parameters by leave-one-sequence-out cross-validation and
    /// report the out-of-fold scores.
    Tune(tune::TuneArgs),
    /// Write a deterministic synthetic aerial sequence.
    Synth(synth::SynthArgs),
    /// Print the built-in parameter presets (or one, fully resolved).
    Presets(presets::PresetsArgs),
    /// The whole service on a synthetic scene: daemon, camera and client
    /// processes, boxes, latency and scores. No data needed.
    Demo(demo::DemoArgs),
    /// Run the tracking daemon.
    Daemon(daemon::DaemonArgs),
    /// Publish a sequence folder as a camera stream.
    Camera(camera::CameraArgs),
    /// Start a target from a sequence's first box and print its updates.
    Follow(follow::FollowArgs),
    /// Live view of a running daemon's targets.
    Top(top::TopArgs),
    /// Bridge MAVLink's camera tracking commands (a ground station selecting
    /// targets) to the daemon, and its boxes back as tracking status.
    Mavlink(mavlink::MavlinkArgs),
}

/// Tracker selection shared by the commands that run a tracker.
#[derive(Debug, Clone, Args)]
pub(crate) struct TrackerArgs {
    /// Parameter preset: a built-in name or a .toml file.
    #[arg(long, default_value = ibri_tracker::presets::Preset::default().name())]
    preset: String,
    /// Override one parameter, e.g. --set admm_lambda=9.1 (repeatable).
    #[arg(long = "set", value_name = "KEY=VALUE")]
    overrides: Vec<String>,
    /// Color Names table (else $IBRI_COLORNAMES, else the built-in one).
    #[arg(long, value_name = "PATH")]
    colornames: Option<PathBuf>,
}

impl TrackerArgs {
    fn params(&self) -> anyhow::Result<Params> {
        Ok(ibri_tracker::presets::load(&self.preset, &self.overrides)?)
    }

    /// The Color Names table: the one named, else the built-in one.
    fn colornames(&self) -> Result<Arc<ColorNames>, ResourceError> {
        resources::colornames(self.colornames.as_deref())
    }
}

/// The run of each sequence a command reads (`track` writes its result
/// files, `eval` scores them, `bench` times it).
#[derive(Debug, Clone, Args)]
pub(crate) struct RunArgs {
    /// Every k-th frame only, or with a negative k backwards from the last
    /// frame with ground truth (as `ibri tune --strides` runs them); such a
    /// run of a sequence is named `<seq>@k`.
    #[arg(long, default_value_t = 1, allow_negative_numbers = true)]
    stride: isize,
    /// The frames in gray, as a monochrome camera would give them (a colour
    /// JPEG's luma; as `ibri tune --gray` runs them); the run is named
    /// `<seq>~gray`.
    #[arg(long)]
    gray: bool,
}

impl RunArgs {
    /// The runs of the sequences under `roots` (folders of sequences, or
    /// sequences).
    fn discover(&self, roots: &[PathBuf]) -> anyhow::Result<Vec<Sequence>> {
        anyhow::ensure!(self.stride != 0, "--stride: a stride is not 0");
        let mut seqs = Vec::new();
        for root in roots {
            for q in ibri_dataset::discover(root)? {
                let q = if self.gray { q.in_gray() } else { q };
                seqs.push(q.every(self.stride));
            }
        }
        Ok(seqs)
    }
}

/// The width of the tables' first column: the longest of `names`, and at
/// least 14.
fn name_width<'a>(names: impl Iterator<Item = &'a str>) -> usize {
    names.map(str::len).fold(14, usize::max)
}

/// Runs the command line; errors are printed with their causes.
pub fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = check_environment().and_then(|()| match cli.command {
        Command::Track(a) => track::run(a),
        Command::Bench(a) => bench::run(a),
        Command::Eval(a) => eval::run(a),
        Command::Tune(a) => tune::run(a),
        Command::Synth(a) => synth::run(a),
        Command::Presets(a) => presets::run(a),
        Command::Demo(a) => demo::run(a),
        Command::Daemon(a) => daemon::run(a),
        Command::Camera(a) => camera::run(a),
        Command::Follow(a) => follow::run(a),
        Command::Top(a) => top::run(a),
        Command::Mavlink(a) => mavlink::run(a),
    });
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

/// Rejects a cap on the tracker's vector code that names no instruction set
/// (the tracker itself would ignore it).
fn check_environment() -> anyhow::Result<()> {
    ibri_tracker::VectorIsa::requested()?;
    Ok(())
}
