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
//! [`simd_dispatch!`]: compiled three times, and the copy for AVX-512 or
//! for AVX2 and FMA taken when the CPU has those. The AVX-512 copy is the
//! same code with 16-lane vectors: the whole tracker 4 to 8 % faster on a
//! CPU with full-width AVX-512 units (docs/performance.md). The copy is
//! chosen once per process ([`VectorIsa::in_use`]), and `IBRI_MAX_ISA` can
//! cap it. The helpers the entry points call are `#[inline(always)]` so
//! that every copy includes them.
//!
//! The copies are the same Rust with the same operations in the same
//! order, and Rust never fuses a multiply and an add on its own (nor
//! reorders a sum, so the vector width changes no result). The
//! linear-algebra kernels (the matrix DFTs and the ADMM) spell their
//! multiply-adds as [`MulAdd::mul_add`] instead: fused in the vector
//! copies, where one instruction does both with one rounding (criterion
//! `admm/train` 1.67 -> 1.48 ms on 38 x 38 on the AMD host with the matrix
//! DFTs' products fused), and two operations in the baseline, where a
//! fused one would be a call to a software `fmaf`. So on CPUs with and
//! without FMA these kernels differ in the last bits, as rustfft's
//! transforms already do (its planner picks AVX code where it can, whose
//! bins differ from its scalar code's in the last bit). The other kernels
//! give the baseline's bits in every copy.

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

/// A method `$name` that runs `$body`, compiled twice more: with AVX2 and
/// FMA as `$avx2`, and with AVX-512 (F, VL, BW, DQ) as `$avx512`, the
/// widest copy the CPU can run taken. `$any` is the body itself. A body
/// generic over `<M>` computes its multiply-adds with `M: MulAdd`, which is
/// [`Fused`] in the vector copies and [`Separate`] in the baseline.
macro_rules! simd_dispatch {
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx512:ident / $avx2:ident / $any:ident <$m:ident>
            (&mut $self:ident $(, $arg:ident : $ty:ty)* $(,)?) $body:block
    ) => {
        simd_dispatch!(@entries [$(#[$meta])*] $vis $name $avx512 $avx2 $any
            [::<$crate::simd::Fused>] [::<$crate::simd::Separate>]
            ($self $(, $arg: $ty)*));

        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        pub(crate) fn $any<$m: $crate::simd::MulAdd>(&mut $self $(, $arg: $ty)*) $body
    };
    (
        $(#[$meta:meta])*
        $vis:vis fn $name:ident / $avx512:ident / $avx2:ident / $any:ident
            (&mut $self:ident $(, $arg:ident : $ty:ty)* $(,)?) $body:block
    ) => {
        simd_dispatch!(@entries [$(#[$meta])*] $vis $name $avx512 $avx2 $any [] []
            ($self $(, $arg: $ty)*));

        #[inline(always)]
        #[allow(clippy::too_many_arguments)]
        fn $any(&mut $self $(, $arg: $ty)*) $body
    };
    (
        @entries [$($meta:tt)*] $vis:vis $name:ident $avx512:ident $avx2:ident $any:ident
            [$($fused:tt)*] [$($separate:tt)*] ($self:ident $(, $arg:ident : $ty:ty)*)
    ) => {
        $($meta)*
        $vis fn $name(&mut $self $(, $arg: $ty)*) {
            #[cfg(target_arch = "x86_64")]
            match $crate::simd::VectorIsa::in_use() {
                // SAFETY: the CPU has the copy's instruction sets, checked
                // by `in_use`.
                $crate::simd::VectorIsa::Avx512 => return unsafe { $self.$avx512($($arg),*) },
                $crate::simd::VectorIsa::Avx2 => return unsafe { $self.$avx2($($arg),*) },
                $crate::simd::VectorIsa::Baseline => {}
            }
            $self.$any $($separate)* ($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f,avx512vl,avx512bw,avx512dq,avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn $avx512(&mut $self $(, $arg: $ty)*) {
            $self.$any $($fused)* ($($arg),*)
        }

        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2,fma")]
        #[allow(clippy::too_many_arguments)]
        fn $avx2(&mut $self $(, $arg: $ty)*) {
            $self.$any $($fused)* ($($arg),*)
        }
    };
}

include!("isa_features.rs");

/// The instruction sets of the vector code's copies, narrowest first.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord)]
pub enum VectorIsa {
    /// The architecture's baseline (SSE2 on x86-64).
    Baseline,
    /// AVX2 and FMA.
    Avx2,
    /// AVX-512 F, VL, BW and DQ.
    Avx512,
}

/// The environment variable that caps [`VectorIsa::in_use`].
const MAX_ISA_VAR: &str = "IBRI_MAX_ISA";

/// An `IBRI_MAX_ISA` that names no instruction set.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("IBRI_MAX_ISA={0}: expected one of baseline, avx2, avx512")]
pub struct UnknownIsa(pub String);

impl VectorIsa {
    /// Every set, narrowest first.
    const ALL: [VectorIsa; 3] = [VectorIsa::Baseline, VectorIsa::Avx2, VectorIsa::Avx512];

    /// `baseline`, `avx2` or `avx512`.
    pub fn name(self) -> &'static str {
        match self {
            VectorIsa::Baseline => "baseline",
            VectorIsa::Avx2 => "avx2",
            VectorIsa::Avx512 => "avx512",
        }
    }

    /// The cap `IBRI_MAX_ISA` sets, if any.
    pub fn requested() -> Result<Option<VectorIsa>, UnknownIsa> {
        let Ok(name) = std::env::var(MAX_ISA_VAR) else {
            return Ok(None);
        };
        let isa = VectorIsa::ALL.into_iter().find(|i| i.name() == name);
        isa.map(Some).ok_or(UnknownIsa(name))
    }

    /// The widest set this CPU runs.
    pub fn detected() -> VectorIsa {
        #[cfg(target_arch = "x86_64")]
        {
            if !has_avx2_fma() {
                VectorIsa::Baseline
            } else if has_avx512() {
                VectorIsa::Avx512
            } else {
                VectorIsa::Avx2
            }
        }
        #[cfg(not(target_arch = "x86_64"))]
        VectorIsa::Baseline
    }

    /// The copy the tracker runs: [`VectorIsa::detected`], or narrower if
    /// `IBRI_MAX_ISA` names a narrower set (for CPUs whose wide vectors
    /// lower their clock, and to compare the copies; the AVX-512 and AVX2
    /// copies compute the same bits). A value that names no set is
    /// ignored here ([`VectorIsa::requested`] tells; the `ibri` tool
    /// rejects it). Read once per process.
    /// rustfft and the tiled transposes (moves only, the same bits with
    /// and without AVX) choose their code on their own.
    #[inline]
    pub fn in_use() -> VectorIsa {
        static IN_USE: std::sync::OnceLock<VectorIsa> = std::sync::OnceLock::new();
        *IN_USE.get_or_init(|| {
            let cap = VectorIsa::requested().ok().flatten();
            VectorIsa::detected().min(cap.unwrap_or(VectorIsa::Avx512))
        })
    }
}

/// The tests `$avx2_test` and `$avx512_test`: `$check` run on a kernel's
/// AVX2 and AVX-512 copies, each test ignored where the CPU lacks its
/// copy's instruction sets (so that it is not reported as passed).
#[cfg(test)]
macro_rules! vector_copy_tests {
    ($check:ident: $avx2_test:ident($avx2:expr), $avx512_test:ident($avx512:expr)) => {
        #[cfg(target_arch = "x86_64")]
        #[test]
        #[cfg_attr(not(test_avx2_fma), ignore = "needs AVX2 and FMA")]
        fn $avx2_test() {
            $check($avx2);
        }

        #[cfg(target_arch = "x86_64")]
        #[test]
        #[cfg_attr(not(test_avx512), ignore = "needs AVX-512")]
        fn $avx512_test() {
            $check($avx512);
        }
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

/// Random complex values with parts in [-2, 2), for tests.
#[cfg(test)]
pub(crate) fn noise_spectrum(len: usize, seed: u32) -> Vec<rustfft::num_complex::Complex32> {
    let b = noise_bytes(2 * len, seed);
    b.chunks_exact(2)
        .map(|p| {
            rustfft::num_complex::Complex32::new(p[0] as f32 / 64.0 - 2.0, p[1] as f32 / 64.0 - 2.0)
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
