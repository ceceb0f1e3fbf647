//! The pytest suites: the Python client's (client/python/tests) and the
//! service's own tests written in Python (tests/python: `ibri mavlink`
//! against pymavlink as the ground station). The package is built with
//! `pip install ./client/python` into a virtual environment under
//! `target/`, as a user installs it, and the suites run against the `ibri`
//! binary this workspace built.

use std::path::{Path, PathBuf};
use std::process::Command;

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .expect("tests/ lies in the workspace")
        .to_path_buf()
}

fn run(what: &str, cmd: &mut Command) {
    let out = cmd
        .output()
        .unwrap_or_else(|e| panic!("{what}: cannot run {cmd:?}: {e}"));
    assert!(
        out.status.success(),
        "{what} failed ({}):\n{}\n{}",
        out.status,
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    eprintln!("{what}: ok\n{}", String::from_utf8_lossy(&out.stdout));
}

#[test]
fn the_pytest_suites_pass() {
    let root = workspace();
    let target = root.join("target");
    let venv = target.join("python-venv");
    let python = venv.join("bin/python");
    if !python.exists() {
        run(
            "creating the virtual environment",
            Command::new("python3").arg("-m").arg("venv").arg(&venv),
        );
    }
    // The extension builds in a target folder of its own with the release
    // profile, as pip builds it. The suites test behaviour, not speed, so
    // that build optimises less (opt-level 1), leaves out link-time
    // optimisation and generates code in parallel units.
    run(
        "pip install ./client/python[test] pymavlink",
        Command::new(&python)
            .args([
                "-m",
                "pip",
                "install",
                "--quiet",
                "--disable-pip-version-check",
            ])
            .arg(format!("{}[test]", root.join("client/python").display()))
            .arg("pymavlink")
            .env("CARGO_TARGET_DIR", target.join("python-build"))
            .env("CARGO_PROFILE_RELEASE_LTO", "false")
            .env("CARGO_PROFILE_RELEASE_CODEGEN_UNITS", "16")
            .env("CARGO_PROFILE_RELEASE_DEBUG", "false")
            .env("CARGO_PROFILE_RELEASE_OPT_LEVEL", "1"),
    );
    run(
        "pytest",
        Command::new(&python)
            .args(["-m", "pytest", "-q", "-p", "no:cacheprovider"])
            .arg(root.join("client/python/tests"))
            .arg(root.join("tests/python"))
            .env("IBRI_BIN", ibri_tests::ibri_bin()),
    );
}
