//! The instruction set of the hottest loops, chosen at run time.
//!
//! The build targets its architecture's baseline (SSE2 on x86-64) so that
//! one binary runs on any onboard computer. The per-pixel stages (patch
//! sampling, fHOG, cell averages) run about twice as fast with AVX2, the
//! ADMM's projection (pruned DFTs) about 15 % faster, and the whole ADMM
//! once its per-frequency steps are in the AVX2 copy too 10 % faster again
//! on a 38 x 38 grid with its arrays in cache (criterion `admm/train` 1.43
//! -> 1.29 ms; 2 % on 50 x 50; in the tracker, where the features compete
//! for the cache, about 3 %). So their entry points are written with
//! [`avx2_dispatch!`]: compiled twice, the AVX2 copy taken when the CPU
//! has it. Both copies are the same Rust with the same operations in the
//! same order (Rust never fuses a multiply and an add on its own), so their
//! results are identical to the bit. The helpers they call are
//! `#[inline(always)]` so that the AVX2 copy includes them.

/// A method `$name` that runs `$body`, compiled once more with AVX2 as
/// `$avx2` and taken when the CPU has AVX2; `$any` is the body itself.
macro_rules! avx2_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx2:ident / $any:ident
            (&mut $self:ident $(, $arg:ident : $ty:ty)* $(,)?) $body:block
    ) => {
        $(#[$meta])*
        $vis fn $name(&mut $self $(, $arg: $ty)*) {
            #[cfg(target_arch = "x86_64")]
            if std::arch::is_x86_feature_detected!("avx2") {
                // SAFETY: the CPU has AVX2, checked just above.
                return unsafe { $self.$avx2($($arg),*) };
            }
            $self.$any($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2(&mut $self $(, $arg: $ty)*) {
            $self.$any($($arg),*)
        }

        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn $any(&mut $self $(, $arg: $ty)*) $body
    };
}

/// Random bytes for tests (a linear congruential generator).
#[cfg(test)]
pub(crate) fn noise_bytes(len: usize, seed: u32) -> Vec<u8> {
    let mut state = seed;
    (0..len)
        .map(|_| {
            state = state.wrapping_mul(1664525).wrapping_add(1013904223);
            (state >> 24) as u8
        })
        .collect()
}

/// The bit patterns of `v`, to compare floats exactly (NaNs included).
#[cfg(test)]
pub(crate) fn bits(v: &[f32]) -> Vec<u32> {
    v.iter().map(|x| x.to_bits()).collect()
}

/// Whether this machine can run the AVX2 copies; the tests comparing them
/// with the baseline have nothing to compare otherwise.
#[cfg(all(test, target_arch = "x86_64"))]
pub(crate) fn has_avx2() -> bool {
    let has = std::arch::is_x86_feature_detected!("avx2");
    if !has {
        eprintln!("no AVX2 on this CPU: only the baseline copy runs");
    }
    has
}
