//! `ibri daemon`: run the tracking service.

use std::path::PathBuf;

use clap::Args;

use crate::daemon::{self, DaemonConfig, LogFormat};

#[derive(Debug, Args)]
pub(crate) struct DaemonArgs {
    /// TOML configuration (every field optional; README, "Daemon configuration").
    #[arg(long)]
    config: Option<PathBuf>,
    /// Instance name (overrides the file).
    #[arg(long)]
    instance: Option<String>,
    /// Worker threads, 0 = one per core (overrides the file).
    #[arg(long)]
    workers: Option<usize>,
    /// Microseconds a worker stays awake around each camera's next frame,
    /// 0 = sleep until the frame's event (overrides the file).
    #[arg(long)]
    frame_spin_us: Option<u64>,
    /// Color Names table (overrides the file).
    #[arg(long)]
    colornames: Option<PathBuf>,
}

/// Logs go to standard error; `RUST_LOG` filters (default `info`), and
/// iceoryx2's own records arrive through the same subscriber.
pub(crate) fn init_logging(format: LogFormat) {
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new("info"));
    let builder = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr);
    let _ = match format {
        LogFormat::Text => builder.try_init(),
        LogFormat::Json => builder.json().try_init(),
    };
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Warn);
}

pub(crate) fn run(a: DaemonArgs) -> anyhow::Result<()> {
    let mut config = match &a.config {
        Some(p) => DaemonConfig::load(p)?,
        None => DaemonConfig::default(),
    };
    if let Some(i) = a.instance {
        config.instance = i;
    }
    if let Some(w) = a.workers {
        config.workers = w;
    }
    if let Some(us) = a.frame_spin_us {
        config.frame_spin_us = us;
    }
    if a.colornames.is_some() {
        config.colornames = a.colornames;
    }
    init_logging(config.log_format);
    daemon::run(config)
}
