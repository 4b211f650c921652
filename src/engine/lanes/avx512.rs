//! The methods are `#[inline(always)]` wrappers over AVX-512F intrinsics: they are only ever
//! inlined into functions compiled with `#[target_feature(enable = "avx512f")]` that were
//! entered after [`super::avx512_available`] returned true, which is what makes the `unsafe`
//! blocks sound.
//!
//! Gathers and scatters are element loads and stores (and whole-row loads with in-register
//! transposes, `x86.rs`), not `vgatherdpd`/`vscatterdpd`: on an Intel Xeon (Ice Lake-SP, family 6
//! model 106) the microcoded instructions made the bond stage 1.5× slower than element loads.
use super::{LANES, Lanes};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// AVX-512 implementation: one 512-bit register of eight doubles.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx512(__m512d);

macro_rules! avx_binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Avx512 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                // SAFETY: see the module documentation.
                Avx512(unsafe { $intr(self.0, o.0) })
            }
        }
    };
}
avx_binop!(Add, add, _mm512_add_pd);
avx_binop!(Sub, sub, _mm512_sub_pd);
avx_binop!(Mul, mul, _mm512_mul_pd);
avx_binop!(Div, div, _mm512_div_pd);

impl Neg for Avx512 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // Flip the sign bit, as scalar negation does (also for ±0 and NaN).
        // SAFETY: see the module documentation.
        Avx512(unsafe {
            _mm512_castsi512_pd(_mm512_xor_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MIN),
            ))
        })
    }
}

impl Lanes for Avx512 {
    const WHOLE_ROWS: bool = true;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: see the module documentation.
        Avx512(unsafe { _mm512_set1_pd(x) })
    }
    #[inline(always)]
    fn load(a: &[f64; LANES]) -> Self {
        // SAFETY: `a` is 8 readable doubles; the load is unaligned.
        Avx512(unsafe { _mm512_loadu_pd(a.as_ptr()) })
    }
    #[inline(always)]
    fn store(self, a: &mut [f64; LANES]) {
        // SAFETY: `a` is 8 writable doubles; the store is unaligned.
        unsafe { _mm512_storeu_pd(a.as_mut_ptr(), self.0) }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        // SAFETY: see the module documentation.
        Avx512(unsafe { _mm512_sqrt_pd(self.0) })
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // vminpd returns the second operand unless the first is smaller, as `a < b ? a : b`.
        // SAFETY: see the module documentation.
        Avx512(unsafe { _mm512_min_pd(self.0, o.0) })
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // SAFETY: see the module documentation.
        Avx512(unsafe {
            _mm512_castsi512_pd(_mm512_and_si512(
                _mm512_castpd_si512(self.0),
                _mm512_set1_epi64(i64::MAX),
            ))
        })
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LT_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn le(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_LE_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn eq(self, o: Self) -> u8 {
        // SAFETY: see the module documentation.
        unsafe { _mm512_cmp_pd_mask::<_CMP_EQ_OQ>(self.0, o.0) }
    }
    #[inline(always)]
    fn select(mask: u8, a: Self, b: Self) -> Self {
        // SAFETY: see the module documentation.
        Avx512(unsafe { _mm512_mask_blend_pd(mask, b.0, a.0) })
    }
    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: &[i32; LANES]) -> Self {
        // Element loads, not `vgatherdpd` (module documentation).
        // SAFETY: the caller's contract.
        unsafe {
            let at = |l: usize| *base.add(idx[l] as usize);
            let (a0, a1, a2, a3) = (at(0), at(1), at(2), at(3));
            let (a4, a5, a6, a7) = (at(4), at(5), at(6), at(7));
            Avx512(_mm512_set_pd(a7, a6, a5, a4, a3, a2, a1, a0))
        }
    }
    #[inline(always)]
    unsafe fn gather_rows<const W: usize>(base: *const f64, idx: &[i32; LANES]) -> [Self; W] {
        const { assert!(W.is_multiple_of(4), "rows of a multiple of four f64") };
        let mut out = [Self::splat(0.0); W];
        for b in 0..W / 4 {
            // SAFETY: the caller's contract (rows of W initialised f64).
            unsafe {
                let lo = super::x86::load4(base, &idx[..4], 4 * b);
                let hi = super::x86::load4(base, &idx[4..], 4 * b);
                for k in 0..4 {
                    out[4 * b + k] = Avx512(_mm512_insertf64x4::<1>(
                        _mm512_castpd256_pd512(lo[k]),
                        hi[k],
                    ));
                }
            }
        }
        out
    }
    #[inline(always)]
    unsafe fn scatter_rows<const W: usize>(
        rows: &[Self; W],
        base: *mut f64,
        idx: &[i32; LANES],
        mask: u8,
    ) {
        const { assert!(W.is_multiple_of(4), "rows of a multiple of four f64") };
        for b in 0..W / 4 {
            // SAFETY: the caller's contract; lanes 0..4, then 4..8, in lane order.
            unsafe {
                let r = |k: usize| rows[4 * b + k].0;
                // (No closure around the intrinsics: it would not inherit the target features.)
                let lo = [
                    _mm512_castpd512_pd256(r(0)),
                    _mm512_castpd512_pd256(r(1)),
                    _mm512_castpd512_pd256(r(2)),
                    _mm512_castpd512_pd256(r(3)),
                ];
                let hi = [
                    _mm512_extractf64x4_pd::<1>(r(0)),
                    _mm512_extractf64x4_pd::<1>(r(1)),
                    _mm512_extractf64x4_pd::<1>(r(2)),
                    _mm512_extractf64x4_pd::<1>(r(3)),
                ];
                super::x86::store4(lo, base, &idx[..4], 4 * b, mask);
                super::x86::store4(hi, base, &idx[4..], 4 * b, mask >> 4);
            }
        }
    }
}
