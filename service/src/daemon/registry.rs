//! What the daemon knows about its targets and cameras, shared between the
//! control thread (which answers list and status) and the workers (which
//! update it after each frame). One short lock per update.

use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};

use ibri_proto::control::{CameraInfo, TargetInfo};
use ibri_proto::TargetId;

#[derive(Debug, Default)]
pub(crate) struct State {
    pub targets: BTreeMap<TargetId, TargetInfo>,
    pub cameras: BTreeMap<String, CameraInfo>,
    pub frames_received: u64,
    pub frames_rejected: u64,
    pub frames_out_of_order: u64,
    pub frames_bad_timestamp: u64,
    pub updates_published: u64,
    /// Times a camera went silent: likely a dead process, whose resources
    /// the control thread then removes at once.
    pub cameras_lost: u64,
}

/// The shared state behind a mutex.
#[derive(Debug, Clone, Default)]
pub(crate) struct Registry(Arc<Mutex<State>>);

impl Registry {
    pub(crate) fn lock(&self) -> MutexGuard<'_, State> {
        // A worker that panicked while holding the lock leaves consistent
        // counters behind; keep serving.
        self.0.lock().unwrap_or_else(|p| p.into_inner())
    }
}
