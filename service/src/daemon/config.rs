//! The daemon's configuration (TOML). Every field has a default, so an
//! empty file (or none) is a working configuration.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

/// How log records are written.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "lowercase")]
pub enum LogFormat {
    /// Human-readable lines.
    #[default]
    Text,
    /// One JSON object per line.
    Json,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct DaemonConfig {
    /// Instance name: the root of every service name (see `ibri_proto::names`).
    pub instance: String,
    /// Tracker worker threads; 0 means one per core.
    pub workers: usize,
    /// Most cameras served at once.
    pub max_cameras: usize,
    /// Most targets followed at once.
    pub max_targets: usize,
    /// Largest accepted frame in bytes (default: 3840x2160 RGBA).
    pub max_frame_bytes: u64,
    /// Preset of targets started without one.
    pub default_preset: String,
    /// Color Names table; else `$IBRI_COLORNAMES`; else the built-in one.
    pub colornames: Option<PathBuf>,
    /// How long a start or re-initialise waits for the camera's next frame (ms).
    pub start_timeout_ms: u64,
    /// The longest time between clean-ups of dead processes' iceoryx2
    /// resources (ms); one also runs as soon as a camera goes silent or a
    /// lease lapses.
    pub cleanup_interval_ms: u64,
    /// A camera silent this long has its targets reported `source-lost` (ms).
    pub source_lost_ms: u64,
    /// A worker stays awake this long before and after a camera's next frame
    /// is due (at most a quarter of the camera's period), so that it takes
    /// the frame without waiting for an idle core to wake (us; 0: it sleeps
    /// until the frame's event). Awake, it yields the core to any other
    /// thread that wants it.
    pub frame_spin_us: u64,
    /// Log format.
    pub log_format: LogFormat,
    /// The only user (name or uid) allowed to run the daemon. iceoryx2 makes
    /// every resource owner-only, so this pins the services to that user.
    pub user: Option<String>,
}

impl Default for DaemonConfig {
    fn default() -> Self {
        DaemonConfig {
            instance: ibri_proto::names::DEFAULT_INSTANCE.into(),
            workers: 0,
            max_cameras: 8,
            max_targets: 32,
            max_frame_bytes: 3840 * 2160 * 4,
            default_preset: ibri_tracker::presets::Preset::default().name().into(),
            colornames: None,
            start_timeout_ms: 3000,
            cleanup_interval_ms: 10_000,
            source_lost_ms: 500,
            frame_spin_us: 1000,
            log_format: LogFormat::Text,
            user: None,
        }
    }
}

impl DaemonConfig {
    pub fn load(path: &Path) -> anyhow::Result<DaemonConfig> {
        let text = std::fs::read_to_string(path)
            .map_err(|e| anyhow::anyhow!("reading {}: {e}", path.display()))?;
        toml::from_str(&text).map_err(|e| anyhow::anyhow!("{}: {e}", path.display()))
    }

    /// Refuses to go on unless the process runs as the configured `user`.
    pub fn check_user(&self) -> anyhow::Result<()> {
        let Some(wanted) = &self.user else {
            return Ok(());
        };
        let uid = match wanted.parse::<u32>() {
            Ok(uid) => uid,
            Err(_) => uzers::get_user_by_name(wanted)
                .ok_or_else(|| {
                    anyhow::anyhow!("user '{wanted}' (from the configuration) does not exist")
                })?
                .uid(),
        };
        let running = rustix::process::geteuid().as_raw();
        if running != uid {
            anyhow::bail!(
                "the configuration allows only user '{wanted}' (uid {uid}) to run the daemon; this process runs as uid {running}"
            );
        }
        Ok(())
    }

    /// Worker threads after resolving 0 to the core count.
    pub fn worker_count(&self) -> usize {
        if self.workers > 0 {
            self.workers
        } else {
            std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn empty_file_is_the_default_and_unknown_keys_are_refused() {
        assert_eq!(
            toml::from_str::<DaemonConfig>("").unwrap(),
            DaemonConfig::default()
        );
        let c: DaemonConfig = toml::from_str("workers = 3\nlog_format = \"json\"").unwrap();
        assert_eq!((c.workers, c.log_format), (3, LogFormat::Json));
        assert!(toml::from_str::<DaemonConfig>("wokers = 3").is_err());
    }

    #[test]
    fn the_user_setting_admits_only_that_user() {
        let me = rustix::process::geteuid().as_raw();
        let config = |user: &str| DaemonConfig {
            user: Some(user.into()),
            ..DaemonConfig::default()
        };
        assert!(DaemonConfig::default().check_user().is_ok());
        assert!(config(&me.to_string()).check_user().is_ok());
        let other = config(&(me + 1).to_string()).check_user().unwrap_err();
        assert!(other.to_string().contains("allows only user"), "{other}");
        let missing = config("no-such-user-ibri").check_user().unwrap_err();
        assert!(missing.to_string().contains("does not exist"), "{missing}");
    }
}
