//! Who can reach a daemon's shared memory: iceoryx2 makes every resource
//! owner-only, and the `user` setting pins the daemon to one user.

use std::os::unix::fs::{MetadataExt, PermissionsExt};
use std::process::{Command, Stdio};
use std::time::Duration;

use ibri_dataset::Sequence;
use ibri_tests::{camera, daemon, ibri_bin, shm_files, start_target, synth, TestInstance};

#[test]
fn shared_memory_and_service_files_are_owner_only() {
    let t = TestInstance::new("perm");
    let dir = tempfile::tempdir().unwrap();
    let seq = synth(dir.path(), "permcam", 200, 1);
    let _d = daemon(&t, &[]);
    let _cam = camera(&t, &seq, "permcam", 30);
    let mut c = ibri_tests::control(&t.instance);
    let rect = Sequence::open(&seq).unwrap().initial_box();
    start_target(&mut c, "permcam", rect, None, None);

    let me = rustix::process::geteuid().as_raw();
    let services = std::path::Path::new("/tmp/iceoryx2/services");
    let prefix = t.instance.file_prefix();
    let mut files = shm_files(&t);
    files.extend(
        std::fs::read_dir(services)
            .unwrap()
            .flatten()
            .filter(|e| e.file_name().to_string_lossy().starts_with(&prefix))
            .map(|e| e.path()),
    );
    // Frames, tracks, control, events: each has data segments and a static config.
    assert!(files.len() >= 8, "{files:?}");
    for f in files {
        // iceoryx2's 16-byte per-prefix management file holds no data and is 0666 by design.
        if f.to_string_lossy().ends_with("global_mgmt") {
            continue;
        }
        let meta = std::fs::metadata(&f).unwrap();
        let mode = meta.permissions().mode() & 0o777;
        assert_eq!(mode & 0o077, 0, "{} has mode {mode:o}", f.display());
        assert_eq!(
            meta.uid(),
            me,
            "{} owned by uid {}",
            f.display(),
            meta.uid()
        );
    }
}

#[test]
fn a_daemon_configured_for_another_user_refuses_to_start() {
    let t = TestInstance::new("user");
    let dir = tempfile::tempdir().unwrap();
    let other = rustix::process::geteuid().as_raw() + 1;
    let config = dir.path().join("daemon.toml");
    std::fs::write(&config, format!("user = \"{other}\"\n")).unwrap();
    let out = Command::new(ibri_bin())
        .args(["daemon", "--instance", t.name(), "--config"])
        .arg(&config)
        .stdin(Stdio::null())
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("allows only user"), "{err}");
    assert!(shm_files(&t).is_empty(), "{:?}", shm_files(&t));
}

#[test]
#[cfg_attr(
    not(test_as_root),
    ignore = "needs root and setpriv to run a client as another user"
)]
fn another_user_cannot_reach_the_daemon_and_it_keeps_serving() {
    assert!(
        rustix::process::geteuid().is_root(),
        "built by root, run by another user"
    );
    let t = TestInstance::new("nobody");
    let _d = daemon(&t, &[]);
    let out = Command::new("/usr/bin/setpriv")
        .args(["--reuid=65534", "--regid=65534", "--clear-groups"])
        .arg(ibri_bin())
        .args(["top", "--instance", t.name(), "--count", "1"])
        .stdin(Stdio::null())
        .output()
        .unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    // Exit codes 126/127 would mean setpriv could not even run the binary.
    assert_eq!(out.status.code(), Some(1), "{:?}: {err}", out.status);
    assert!(err.contains("run as the daemon's user"), "{err}");
    let mut c = ibri_tests::control(&t.instance).with_timeout(Duration::from_secs(2));
    assert!(c.status().is_ok());
}
