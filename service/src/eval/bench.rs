//! Tracker speed on one core: frames decoded beforehand, only the update
//! calls timed, per stage and per sequence (what `ibri bench` prints).

use std::collections::BTreeMap;
use std::sync::Arc;

use serde::Serialize;

use super::run::{decode_all, run_decoded, RunError};
use ibri_dataset::Sequence;
use ibri_tracker::{ColorNames, Params, StageTimes};

/// Mean milliseconds per update of each stage.
#[derive(Debug, Clone, Copy, Default, Serialize)]
pub struct StageMillis {
    pub features: f64,
    pub fft: f64,
    pub detection: f64,
    pub scale: f64,
    pub training: f64,
}

impl StageMillis {
    fn per_update(t: &StageTimes, updates: usize) -> StageMillis {
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3 / updates.max(1) as f64;
        StageMillis {
            features: ms(t.features),
            fft: ms(t.fft),
            detection: ms(t.detection),
            scale: ms(t.scale),
            training: ms(t.training),
        }
    }
}

/// One sequence's figures.
#[derive(Debug, Clone, Serialize)]
pub struct SequenceSpeed {
    /// Update calls timed (frames after the first).
    pub updates: usize,
    pub fps: f64,
    pub stages_ms: StageMillis,
}

/// Every sequence's figures and their median.
#[derive(Debug, Clone, Serialize)]
pub struct BenchReport {
    pub preset: String,
    /// The machine, as [`host`] describes it.
    pub host: String,
    /// The tracker's vector code ([`ibri_tracker::VectorIsa::name`]).
    pub vector_code: &'static str,
    /// The core the run was pinned to.
    pub core: usize,
    /// Runs per sequence; each sequence's figures are its fastest run's.
    pub rounds: usize,
    pub sequences: BTreeMap<String, SequenceSpeed>,
    pub median_fps: f64,
}

/// The processor's model name, family and model, and the CPUs this process
/// may use ("AMD EPYC (family 26, model 2), 2 CPUs"): figures name their host.
pub fn host() -> String {
    let info = std::fs::read_to_string("/proc/cpuinfo").unwrap_or_default();
    let field = |key: &str| {
        info.lines()
            .filter_map(|l| l.split_once(':'))
            .find(|(k, _)| k.trim() == key)
            .map(|(_, v)| v.trim().to_owned())
    };
    let cpu = match (field("model name"), field("cpu family"), field("model")) {
        (Some(name), Some(family), Some(model)) => {
            format!("{name} (family {family}, model {model})")
        }
        (Some(name), ..) => name,
        _ => "unknown processor".to_owned(),
    };
    match std::thread::available_parallelism().map_or(1, |n| n.get()) {
        1 => format!("{cpu}, 1 CPU"),
        cpus => format!("{cpu}, {cpus} CPUs"),
    }
}

/// Pins the calling thread to `core`, by default the last core it may run
/// on; the core's number.
pub fn pin_to_core(core: Option<usize>) -> std::io::Result<usize> {
    let allowed = rustix::thread::sched_getaffinity(None)?;
    let core = match core {
        Some(c) => c,
        None => (0..rustix::thread::CpuSet::MAX_CPU)
            .rev()
            .find(|&c| allowed.is_set(c))
            .unwrap_or(0),
    };
    let mut set = rustix::thread::CpuSet::new();
    set.set(core);
    rustix::thread::sched_setaffinity(None, &set)?;
    Ok(core)
}

/// Times the tracker on one sequence (decoding first, not timed) in
/// `rounds` runs (at least one) and keeps the fastest: the tracker's work
/// is the same in every run, so what other processes on the machine take
/// from it only adds time.
pub fn bench_sequence(
    params: &Params,
    colornames: Arc<ColorNames>,
    seq: &Sequence,
    rounds: usize,
) -> Result<SequenceSpeed, RunError> {
    let frames = decode_all(seq)?;
    let measure = || -> Result<SequenceSpeed, RunError> {
        let run = run_decoded(params, colornames.clone(), seq, &frames)?;
        let updates = run.boxes.len().saturating_sub(1);
        Ok(SequenceSpeed {
            updates,
            fps: run.fps(),
            stages_ms: StageMillis::per_update(&run.stages, updates),
        })
    };
    let mut best = measure()?;
    for _ in 1..rounds {
        let speed = measure()?;
        if speed.fps > best.fps {
            best = speed;
        }
    }
    Ok(best)
}

/// The median of `values` (the mean of the middle two for an even count).
pub fn median(values: &[f64]) -> f64 {
    let mut v = values.to_vec();
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => (v[n / 2 - 1] + v[n / 2]) / 2.0,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even_counts() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert_eq!(median(&[]), 0.0);
    }
}
