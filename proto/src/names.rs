//! Naming: every service of a daemon derives from its instance name
//! (default `ibri`), so several daemons, and parallel tests, never collide.
//!
//! | service | name | pattern |
//! | --- | --- | --- |
//! | frames of camera `C` | `ibri/<instance>/cameras/<C>/frames` | publish-subscribe, `[u8]` + [`FrameHeader`](crate::FrameHeader) |
//! | its wake-up | `ibri/<instance>/cameras/<C>/frames/event` | event, notified after each frame |
//! | track updates | `ibri/<instance>/tracks` | publish-subscribe, [`TrackUpdate`](crate::TrackUpdate) |
//! | their wake-up | `ibri/<instance>/tracks/event` | event |
//! | control | `ibri/<instance>/control` | request-response, `[u8]` (bincode envelopes) |
//! | control wake-ups | `ibri/<instance>/control/request-event`, `.../control/response-event` | event |
//! | daemon-internal wake-ups | `ibri/<instance>/daemon/wake`, `ibri/<instance>/daemon/workers/<i>/wake` | event |
//!
//! iceoryx2's resource prefix is `ibri_<instance>_` too, so the node lists,
//! dead-node cleanup and shared-memory files of one instance are its own.

#[cfg(feature = "iceoryx2")]
use iceoryx2::prelude::ZeroCopySend;
use thiserror::Error;

/// The instance name used when none is given.
pub const DEFAULT_INSTANCE: &str = "ibri";
/// Longest instance name.
pub const MAX_INSTANCE_LEN: usize = 32;
/// Longest camera name (bytes).
pub const MAX_CAMERA_LEN: usize = 47;

#[derive(Debug, Error, Clone, PartialEq, Eq)]
pub enum NameError {
    #[error("{kind} name {name:?} must be 1 to {max} characters of A-Z a-z 0-9 _ -")]
    Invalid {
        kind: &'static str,
        name: String,
        max: usize,
    },
}

fn check(kind: &'static str, name: &str, max: usize) -> Result<(), NameError> {
    let ok = !name.is_empty()
        && name.len() <= max
        && name
            .bytes()
            .all(|b| b.is_ascii_alphanumeric() || b == b'_' || b == b'-');
    if ok {
        Ok(())
    } else {
        Err(NameError::Invalid {
            kind,
            name: name.into(),
            max,
        })
    }
}

/// A daemon instance: the root of all its service names.
#[derive(Debug, Clone, PartialEq, Eq, Hash)]
pub struct Instance(String);

impl Instance {
    pub fn new(name: &str) -> Result<Instance, NameError> {
        check("instance", name, MAX_INSTANCE_LEN)?;
        Ok(Instance(name.into()))
    }

    pub fn as_str(&self) -> &str {
        &self.0
    }

    /// The start of every file name iceoryx2 creates for this instance.
    pub fn file_prefix(&self) -> String {
        format!("ibri_{}_", self.0)
    }

    /// Removes the files iceoryx2 keeps in `/dev/shm` for this instance's
    /// prefix (one management file is never deleted by iceoryx2 itself).
    /// Call only when no process of the instance runs any more.
    pub fn remove_leftovers(&self) {
        let prefix = self.file_prefix();
        for e in std::fs::read_dir("/dev/shm")
            .into_iter()
            .flatten()
            .flatten()
        {
            if e.file_name().to_string_lossy().starts_with(&prefix) {
                let _ = std::fs::remove_file(e.path());
            }
        }
    }
}

impl Default for Instance {
    fn default() -> Self {
        Instance(DEFAULT_INSTANCE.into())
    }
}

/// A camera name, stored inline so that it fits fixed-size messages.
#[derive(Clone, Copy, PartialEq, Eq, Hash)]
#[cfg_attr(
    feature = "iceoryx2",
    derive(ZeroCopySend),
    type_name("ibri::CameraNameV1")
)]
#[repr(C)]
pub struct CameraName {
    len: u8,
    bytes: [u8; MAX_CAMERA_LEN],
}

impl CameraName {
    pub fn new(name: &str) -> Result<CameraName, NameError> {
        check("camera", name, MAX_CAMERA_LEN)?;
        let mut bytes = [0u8; MAX_CAMERA_LEN];
        bytes[..name.len()].copy_from_slice(name.as_bytes());
        Ok(CameraName {
            len: name.len() as u8,
            bytes,
        })
    }

    pub fn as_str(&self) -> &str {
        let len = (self.len as usize).min(MAX_CAMERA_LEN);
        // Only validated ASCII is ever stored; anything else reads as empty.
        std::str::from_utf8(&self.bytes[..len]).unwrap_or("")
    }
}

impl Default for CameraName {
    fn default() -> Self {
        CameraName {
            len: 0,
            bytes: [0; MAX_CAMERA_LEN],
        }
    }
}

impl std::fmt::Debug for CameraName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{:?}", self.as_str())
    }
}

impl std::fmt::Display for CameraName {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.as_str())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn names_are_validated() {
        assert!(Instance::new("").is_err());
        assert!(Instance::new("a/b").is_err());
        assert!(Instance::new(&"x".repeat(33)).is_err());
        assert_eq!(
            Instance::new("test-1").unwrap().file_prefix(),
            "ibri_test-1_"
        );
        assert_eq!(CameraName::new("front_0").unwrap().as_str(), "front_0");
        assert!(CameraName::new(&"c".repeat(48)).is_err());
        assert!(CameraName::new("bad name").is_err());
    }
}
