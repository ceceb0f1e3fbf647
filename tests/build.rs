//! Tells the tests whether they are built by root on a machine with
//! `setpriv`: the test that runs a client as another user is otherwise
//! reported as ignored rather than passed.

fn main() {
    println!("cargo::rustc-check-cfg=cfg(test_as_root)");
    println!("cargo::rerun-if-changed=build.rs");
    let status = std::fs::read_to_string("/proc/self/status").unwrap_or_default();
    // "Uid:  real  effective  saved  filesystem"
    let root = status
        .lines()
        .find_map(|l| l.strip_prefix("Uid:"))
        .and_then(|ids| ids.split_whitespace().nth(1))
        == Some("0");
    if root && std::path::Path::new("/usr/bin/setpriv").exists() {
        println!("cargo::rustc-cfg=test_as_root");
    }
}
