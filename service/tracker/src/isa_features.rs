// Which of the vector code's instruction sets the running CPU has. Shared
// by the crate (the dispatch in `simd.rs`, the transposes) and its build
// script (which tells the tests which copies the building machine can run),
// so that both test the same features.

/// AVX: the tiled transposes' set.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx() -> bool {
    std::arch::is_x86_feature_detected!("avx")
}

/// AVX2 with FMA: the AVX2 copy's set.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
}

/// AVX-512 F, VL, BW and DQ: what the AVX-512 copy adds to AVX2 with FMA.
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx512() -> bool {
    use std::arch::is_x86_feature_detected as has;
    has!("avx512f") && has!("avx512vl") && has!("avx512bw") && has!("avx512dq")
}
