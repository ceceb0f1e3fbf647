//! The soak program's smoke run (what CI runs; the long run is a documented
//! command): it must pass its own checks and write a consistent report.
//! Latency growth is left to the long run: over 20 s on a shared 2-core CI
//! host it measures the host's other load, not the daemon.

use std::process::Command;

#[test]
fn a_short_soak_accounts_for_every_frame_keeps_its_targets_and_passes_its_checks() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("soak.json");
    let plot = dir.path().join("soak.png");
    let out = Command::new(env!("CARGO_BIN_EXE_ibri-soak"))
        .args(["--cameras", "2", "--targets", "2", "--duration", "20"])
        .args(["--window", "2", "--max-p99-growth", "inf", "--json"])
        .arg(&json)
        .arg("--plot")
        .arg(&plot)
        .env("IBRI_BIN", ibri_tests::ibri_bin())
        .output()
        .expect("run ibri-soak");
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{stdout}\n{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let targets = report["targets"].as_object().unwrap();
    assert_eq!(targets.len(), 4, "{stdout}");
    for t in targets.values() {
        let (p, done, skipped) = (
            t["published"].as_u64().unwrap(),
            t["processed"].as_u64().unwrap(),
            t["skipped"].as_u64().unwrap(),
        );
        // 20 s at 30 fps, give or take a frame period.
        assert!((590..=610).contains(&p), "published {p}");
        assert_eq!(done + skipped, p);
        assert!(done > 0);
        // The scene plays back and forth: its target stays on its object.
        let status = |name: &str| t["statuses"][name].as_u64().unwrap_or(0);
        let framed = status("tracking") + status("uncertain") + status("lost");
        assert_eq!(framed, t["updates_received"].as_u64().unwrap());
        assert!(status("tracking") as f64 >= 0.95 * framed as f64, "{t}");
        assert!(t["precision"].as_f64().unwrap() >= 0.9, "{t}");
    }
    assert!(report["latency"]["end-to-end"]["p99_us"].as_u64().unwrap() > 0);
    assert!(report["timeline"].as_array().unwrap().len() >= 8);
    assert!(report["failures"].as_array().unwrap().is_empty());
    assert!(
        std::fs::metadata(&plot).unwrap().len() > 10_000,
        "plot written"
    );
}
