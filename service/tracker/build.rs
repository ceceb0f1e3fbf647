//! Tells the tests whether the building machine has the instruction sets
//! the vector copies use: a test of a copy this machine cannot run is then
//! reported as ignored rather than passed.

include!("src/isa_features.rs");

fn main() {
    println!("cargo::rustc-check-cfg=cfg(test_avx, test_avx2_fma, test_avx512)");
    println!("cargo::rerun-if-changed=build.rs");
    println!("cargo::rerun-if-changed=src/isa_features.rs");
    let native = std::env::var("HOST").ok() == std::env::var("TARGET").ok();
    #[cfg(target_arch = "x86_64")]
    if native {
        if has_avx() {
            println!("cargo::rustc-cfg=test_avx");
        }
        if has_avx2_fma() {
            println!("cargo::rustc-cfg=test_avx2_fma");
        }
        if has_avx512() {
            println!("cargo::rustc-cfg=test_avx512");
        }
    }
    let _ = native;
}
