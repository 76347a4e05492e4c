//! Lane-wise comparisons of the block tests, kept in SIMD registers until one final bit mask.
//!
//! Why: written as `mask(|k| (det[k] != 0.0) & …)`, the acceptance conditions of a block test were
//! compiled lane by lane — compare, `setcc`, shift, or — about 55 instructions per block for
//! Möller–Trumbore, more than its arithmetic (cachegrind, bunny incoherent rays, BENCHMARKS.md,
//! issue 7). Here each comparison is one packed compare, the conditions are combined with packed
//! `and`/`or`, and one `movmskps` gives the lane bits. Every comparison has the IEEE semantics of
//! the scalar operator it stands for, NaN included (`<`, `<=`, `>`, `>=`, `==` are false on NaN,
//! `!=` is true), so a lane's bit is exactly the scalar condition's value. A portable loop stands
//! in on other targets.

use super::Lanes;
#[cfg(not(target_arch = "x86_64"))]
use super::BLOCK_LANES;

#[cfg(target_arch = "x86_64")]
use std::arch::x86_64::*;

/// Four `f32` lanes of a block, in a SIMD register where there is one.
#[derive(Clone, Copy)]
pub(crate) struct F4(#[cfg(target_arch = "x86_64")] __m128, #[cfg(not(target_arch = "x86_64"))] Lanes);

/// Four lane conditions.
#[derive(Clone, Copy)]
pub(crate) struct M4(#[cfg(target_arch = "x86_64")] __m128, #[cfg(not(target_arch = "x86_64"))] [bool; BLOCK_LANES]);

/// The six comparisons, each the packed SSE compare with the scalar operator's semantics (or, off
/// x86-64, the operator lane by lane).
macro_rules! comparisons {
    ($($(#[$doc:meta])* $name:ident, $sse:ident, $op:tt;)*) => {
        impl F4 {
            $(
                $(#[$doc])*
                #[inline(always)]
                pub(crate) fn $name(self, b: F4) -> M4 {
                    // SAFETY: SSE is enabled on every x86-64 target.
                    #[cfg(target_arch = "x86_64")]
                    let m = M4(unsafe { $sse(self.0, b.0) });
                    #[cfg(not(target_arch = "x86_64"))]
                    let m = M4(std::array::from_fn(|k| self.0[k] $op b.0[k]));
                    m
                }
            )*
        }
    };
}

comparisons! {
    /// `self < b`.
    lt, _mm_cmplt_ps, <;
    /// `self <= b`.
    le, _mm_cmple_ps, <=;
    /// `self > b`.
    gt, _mm_cmpgt_ps, >;
    /// `self >= b`.
    ge, _mm_cmpge_ps, >=;
    /// `self == b`.
    eq, _mm_cmpeq_ps, ==;
    /// `self != b` (true on NaN, as Rust's `!=`).
    ne, _mm_cmpneq_ps, !=;
}

#[cfg(target_arch = "x86_64")]
mod imp {
    use super::*;

    impl F4 {
        /// The lanes of `a`.
        #[inline(always)]
        pub(crate) fn load(a: &Lanes) -> F4 {
            // SAFETY: reads the 4 f32 of `a` (unaligned loads are allowed).
            F4(unsafe { _mm_loadu_ps(a.as_ptr()) })
        }
        /// `x` in every lane.
        #[inline(always)]
        pub(crate) fn splat(x: f32) -> F4 {
            // SAFETY: SSE and SSE2 are enabled on every x86-64 target.
            F4(unsafe { _mm_set1_ps(x) })
        }
        /// `self.is_finite()`: `|self| < ∞` (false on NaN and ±∞).
        #[inline(always)]
        pub(crate) fn is_finite(self) -> M4 {
            // SAFETY: as above.
            let abs = unsafe { _mm_and_ps(self.0, _mm_castsi128_ps(_mm_set1_epi32(0x7fff_ffff))) };
            // SAFETY: SSE and SSE2 are enabled on every x86-64 target.
            M4(unsafe { _mm_cmplt_ps(abs, _mm_set1_ps(f32::INFINITY)) })
        }
    }

    impl M4 {
        /// Bit `k` set when lane `k` holds.
        #[inline(always)]
        pub(crate) fn bits(self) -> u32 {
            // SAFETY: as above.
            (unsafe { _mm_movemask_ps(self.0) }) as u32
        }
    }

    impl std::ops::BitAnd for M4 {
        type Output = M4;
        #[inline(always)]
        fn bitand(self, b: M4) -> M4 {
            // SAFETY: SSE and SSE2 are enabled on every x86-64 target.
            M4(unsafe { _mm_and_ps(self.0, b.0) })
        }
    }

    impl std::ops::BitOr for M4 {
        type Output = M4;
        #[inline(always)]
        fn bitor(self, b: M4) -> M4 {
            // SAFETY: SSE and SSE2 are enabled on every x86-64 target.
            M4(unsafe { _mm_or_ps(self.0, b.0) })
        }
    }

    impl std::ops::Not for M4 {
        type Output = M4;
        #[inline(always)]
        fn not(self) -> M4 {
            // SAFETY: SSE and SSE2 are enabled on every x86-64 target.
            M4(unsafe { _mm_xor_ps(self.0, _mm_castsi128_ps(_mm_set1_epi32(-1))) })
        }
    }
}

#[cfg(not(target_arch = "x86_64"))]
mod imp {
    use super::*;

    impl F4 {
        #[inline(always)]
        pub(crate) fn load(a: &Lanes) -> F4 {
            F4(*a)
        }
        #[inline(always)]
        pub(crate) fn splat(x: f32) -> F4 {
            F4([x; BLOCK_LANES])
        }
        #[inline(always)]
        pub(crate) fn is_finite(self) -> M4 {
            M4(self.0.map(f32::is_finite))
        }
    }

    impl M4 {
        #[inline(always)]
        pub(crate) fn bits(self) -> u32 {
            let mut m = 0;
            for k in 0..BLOCK_LANES {
                m |= (self.0[k] as u32) << k;
            }
            m
        }
    }

    impl std::ops::BitAnd for M4 {
        type Output = M4;
        #[inline(always)]
        fn bitand(self, b: M4) -> M4 {
            let mut m = self.0;
            for k in 0..BLOCK_LANES {
                m[k] &= b.0[k];
            }
            M4(m)
        }
    }

    impl std::ops::BitOr for M4 {
        type Output = M4;
        #[inline(always)]
        fn bitor(self, b: M4) -> M4 {
            let mut m = self.0;
            for k in 0..BLOCK_LANES {
                m[k] |= b.0[k];
            }
            M4(m)
        }
    }

    impl std::ops::Not for M4 {
        type Output = M4;
        #[inline(always)]
        fn not(self) -> M4 {
            let mut m = self.0;
            for k in 0..BLOCK_LANES {
                m[k] = !m[k];
            }
            M4(m)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::intersect::BLOCK_LANES;

    /// Every comparison and combination gives the scalar operator's value lane by lane, on
    /// ordinary values, ±0, ±∞, NaN and subnormals.
    #[test]
    fn lane_conditions_equal_the_scalar_operators() {
        let special = [0.0, -0.0, 1.0, -1.0, f32::INFINITY, f32::NEG_INFINITY, f32::NAN, 1e-40, -1e-40, 3.5, f32::MAX];
        let mut n = 0;
        for &a0 in &special {
            for &b0 in &special {
                let a: Lanes = [a0, b0, -a0, 0.5];
                let b: Lanes = [b0, a0, b0, f32::NAN];
                let (fa, fb) = (F4::load(&a), F4::load(&b));
                let want =
                    |f: &dyn Fn(f32, f32) -> bool| (0..BLOCK_LANES).fold(0, |m, k| m | ((f(a[k], b[k]) as u32) << k));
                assert_eq!(fa.lt(fb).bits(), want(&|x, y| x < y));
                assert_eq!(fa.le(fb).bits(), want(&|x, y| x <= y));
                assert_eq!(fa.gt(fb).bits(), want(&|x, y| x > y));
                assert_eq!(fa.ge(fb).bits(), want(&|x, y| x >= y));
                assert_eq!(fa.eq(fb).bits(), want(&|x, y| x == y));
                assert_eq!(fa.ne(fb).bits(), want(&|x, y| x != y));
                assert_eq!(fa.is_finite().bits(), want(&|x, _| x.is_finite()));
                assert_eq!((fa.lt(fb) & fa.ne(F4::splat(0.0))).bits(), want(&|x, y| x < y && x != 0.0));
                assert_eq!((fa.gt(fb) | fa.is_finite()).bits(), want(&|x, y| x > y || x.is_finite()));
                assert_eq!((!fa.le(fb)).bits(), want(&|x, y| !(x <= y)));
                n += 1;
            }
        }
        assert_eq!(n, special.len() * special.len());
    }
}
