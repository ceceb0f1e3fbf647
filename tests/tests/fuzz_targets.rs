//! The cargo-fuzz targets (`fuzz/`) build and survive a short run, so CI
//! keeps them working; the long coverage-guided runs use `cargo fuzz run`
//! (see the README).

use std::path::Path;
use std::process::Command;

#[test]
fn fuzz_targets_build_and_survive_a_short_run() {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    // A plain build (no sanitizer, no coverage instrumentation) needs no nightly features.
    let status = Command::new(&cargo)
        .args(["build", "--quiet", "--manifest-path"])
        .arg(fuzz.join("Cargo.toml"))
        .status()
        .expect("run cargo");
    assert!(status.success(), "building the fuzz targets failed");
    for target in ["control_decode", "frame_header"] {
        let corpus = tempfile::tempdir().unwrap();
        let out = Command::new(fuzz.join("target/debug").join(target))
            .arg(corpus.path())
            .args(["-runs=20000", "-seed=1"])
            .output()
            .expect("run a fuzz target");
        assert!(
            out.status.success(),
            "{target}: {}",
            String::from_utf8_lossy(&out.stderr)
        );
    }
}
