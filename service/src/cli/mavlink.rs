//! `ibri mavlink`: the MAVLink camera-tracking bridge (see `crate::bridge`).

use std::sync::atomic::AtomicBool;
use std::sync::Arc;
use std::time::Duration;

use clap::Args;
use ibri_proto::Instance;

use crate::bridge::{self, BridgeOptions, Identity};
use crate::daemon::config::LogFormat;

#[derive(Debug, Args)]
pub(crate) struct MavlinkArgs {
    /// The camera that the ground station's commands refer to.
    #[arg(long, default_value = "camera0")]
    camera: String,
    #[arg(long, default_value = ibri_proto::names::DEFAULT_INSTANCE)]
    instance: String,
    /// MAVLink link: udpout:HOST:PORT (send to a router or ground station)
    /// or udpin:ADDR:PORT (listen; answer whoever sent last).
    #[arg(long, default_value = "udpout:127.0.0.1:14550")]
    connect: String,
    /// System id: the vehicle's.
    #[arg(long, default_value_t = 1)]
    system_id: u8,
    /// Component id (MAV_COMP_ID_CAMERA = 100; 101-105 for more cameras).
    #[arg(long, default_value_t = 100)]
    component_id: u8,
    /// Preset of the targets it starts (default: the daemon's).
    #[arg(long)]
    preset: Option<String>,
    /// Seconds of its target's lease: a dead bridge's target stops within it.
    #[arg(long, default_value_t = 2.0)]
    lease: f64,
    /// CAMERA_TRACKING_IMAGE_STATUS per second until MAV_CMD_SET_MESSAGE_INTERVAL changes it.
    #[arg(long, default_value_t = 10.0)]
    status_rate: f64,
}

pub(crate) fn run(a: MavlinkArgs) -> anyhow::Result<()> {
    super::daemon::init_logging(LogFormat::Text);
    anyhow::ensure!(
        a.status_rate > 0.0 && a.status_rate.is_finite(),
        "--status-rate {}: need a positive rate",
        a.status_rate
    );
    let lease = Duration::try_from_secs_f64(a.lease)
        .ok()
        .filter(|l| *l >= Duration::from_millis(300))
        .ok_or_else(|| anyhow::anyhow!("--lease {}: need at least 0.3 s", a.lease))?;
    let opts = BridgeOptions {
        instance: Instance::new(&a.instance)?,
        camera: a.camera,
        connect: a.connect,
        identity: Identity {
            system: a.system_id,
            component: a.component_id,
        },
        preset: a.preset,
        lease,
        status_interval: Duration::from_secs_f64(1.0 / a.status_rate),
        timeout: Duration::from_secs(2),
    };
    let stop = Arc::new(AtomicBool::new(false));
    for signal in [signal_hook::consts::SIGINT, signal_hook::consts::SIGTERM] {
        signal_hook::flag::register(signal, Arc::clone(&stop))?;
    }
    let stats = bridge::run(opts, &stop)?;
    let q = |p: f64| stats.latency_us.value_at_quantile(p);
    eprintln!(
        "mavlink: {} commands, {} status messages; update to status message p50 {} us, p99 {} us, max {} us",
        stats.commands,
        stats.status_messages,
        q(0.5),
        q(0.99),
        stats.latency_us.max()
    );
    Ok(())
}
