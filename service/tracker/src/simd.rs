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
//! [`avx2_dispatch!`]: compiled twice, the copy for AVX2 and FMA taken when
//! the CPU has both. The helpers they call are `#[inline(always)]` so that
//! the AVX2 copy includes them.
//!
//! Both copies are the same Rust with the same operations in the same
//! order, and Rust never fuses a multiply and an add on its own. The
//! linear-algebra kernels (the matrix DFTs and the ADMM) spell their
//! multiply-adds as [`MulAdd::mul_add`] instead: fused in the AVX2 copy,
//! where one instruction does both with one rounding (criterion
//! `admm/train` 1.67 -> 1.48 ms on 38 x 38 on the AMD host with the matrix
//! DFTs' products fused), and two operations in the baseline, where a
//! fused one would be a call to a software `fmaf`. So on CPUs with and
//! without FMA these kernels differ in the last bits, as rustfft's
//! transforms already do (its planner picks AVX code where it can, whose
//! bins differ from its scalar code's in the last bit). The other copies give the baseline's bits.

/// How a kernel computes `a * b + c`.
pub(crate) trait MulAdd {
    fn mul_add(a: f32, b: f32, c: f32) -> f32;
}

/// One fused multiply-add, rounded once.
pub(crate) enum Fused {}

impl MulAdd for Fused {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a.mul_add(b, c)
    }
}

/// A multiply, then an add.
pub(crate) enum Separate {}

impl MulAdd for Separate {
    #[inline(always)]
    fn mul_add(a: f32, b: f32, c: f32) -> f32 {
        a * b + c
    }
}

/// A method `$name` that runs `$body`, compiled once more with AVX2 and
/// FMA as `$avx2` and taken when the CPU has both; `$any` is the body
/// itself. A body generic over `<M>` computes its multiply-adds with
/// `M: MulAdd`, which is [`Fused`] in the AVX2 copy and [`Separate`] in the
/// baseline.
macro_rules! avx2_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx2:ident / $any:ident <$m:ident>
            (&mut $self:ident $(, $arg:ident : $ty:ty)* $(,)?) $body:block
    ) => {
        avx2_dispatch!(@entries [$(#[$meta])*] $vis $name $avx2 $any
            [::<$crate::simd::Fused>] [::<$crate::simd::Separate>]
            ($self $(, $arg: $ty)*));

        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $any<$m: $crate::simd::MulAdd>(&mut $self $(, $arg: $ty)*) $body
    };
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx2:ident / $any:ident
            (&mut $self:ident $(, $arg:ident : $ty:ty)* $(,)?) $body:block
    ) => {
        avx2_dispatch!(@entries [$(#[$meta])*] $vis $name $avx2 $any [] []
            ($self $(, $arg: $ty)*));

        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn $any(&mut $self $(, $arg: $ty)*) $body
    };
    (
        @entries [$($meta:tt)*] $vis:vis $name:ident $avx2:ident $any:ident
            [$($fused:tt)*] [$($separate:tt)*] ($self:ident $(, $arg:ident : $ty:ty)*)
    ) => {
        $($meta)*
        $vis fn $name(&mut $self $(, $arg: $ty)*) {
            #[cfg(target_arch = "x86_64")]
            if $crate::simd::has_avx2_fma() {
                // SAFETY: the CPU has AVX2 and FMA, checked just above.
                return unsafe { $self.$avx2($($arg),*) };
            }
            $self.$any $($separate)* ($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2(&mut $self $(, $arg: $ty)*) {
            $self.$any $($fused)* ($($arg),*)
        }
    };
}

/// Whether the CPU can run the AVX2 copies (which use FMA too).
#[cfg(target_arch = "x86_64")]
pub(crate) fn has_avx2_fma() -> bool {
    std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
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

/// Asserts that `got` is `want` up to rounding: no element further from it
/// than `rel` times `want`'s largest magnitude.
#[cfg(test)]
pub(crate) fn assert_close(want: &[f32], got: &[f32], rel: f32, what: &str) {
    assert_eq!(want.len(), got.len(), "{what}");
    let scale = want.iter().fold(0.0f32, |m, v| m.max(v.abs()));
    for (w, g) in want.iter().zip(got) {
        assert!((w - g).abs() <= rel * scale, "{what}: {g} against {w}");
    }
}
