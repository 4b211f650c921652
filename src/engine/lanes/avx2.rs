//! AVX2 lanes: the eight values in two 256-bit registers of four doubles each.
//!
//! The methods are `#[inline(always)]` wrappers over AVX/AVX2 intrinsics: they are only ever
//! inlined into functions compiled with `#[target_feature(enable = "avx2")]` that were entered
//! after [`super::avx2_available`] returned true, which is what makes the `unsafe` blocks sound.
//! FMA is not enabled and no fused intrinsic is used, so every lane performs the same rounded
//! operations as the scalar code.
//!
//! Gathers are element loads assembled into registers (or whole rows transposed, `x86.rs`) rather
//! than `vgatherdpd`: the hardware gather is microcoded, and slower than element loads on AMD
//! Zen 2/3, on Intel cores whose microcode carries the gather-data-sampling mitigation, and on the
//! Ice Lake-SP host of `docs/benchmarks.md`. AVX2 has no scatter at all, so stores are element
//! stores or row stores.
use super::{LANES, Lanes};
use std::arch::x86_64::*;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// AVX2 implementation: lanes 0–3 in the first register, 4–7 in the second.
#[derive(Debug, Clone, Copy)]
pub(crate) struct Avx2([__m256d; 2]);

/// Both halves through one intrinsic (a macro, not a closure: a closure is compiled without the
/// caller's target features and could not inline the intrinsic).
macro_rules! halves {
    ($intr:ident, $a:expr) => {{
        let a: Avx2 = $a;
        // SAFETY: see the module documentation.
        unsafe { Avx2([$intr(a.0[0]), $intr(a.0[1])]) }
    }};
    ($intr:path, $a:expr, $b:expr) => {{
        let (a, b): (Avx2, Avx2) = ($a, $b);
        // SAFETY: see the module documentation.
        unsafe { Avx2([$intr(a.0[0], b.0[0]), $intr(a.0[1], b.0[1])]) }
    }};
}

/// The 8-bit lane mask of a comparison `a OP b` (`OP` an `_CMP_*` predicate).
macro_rules! cmp_mask {
    ($op:ident, $a:expr, $b:expr) => {{
        let (a, b): (Avx2, Avx2) = ($a, $b);
        // SAFETY: see the module documentation.
        unsafe {
            let lo = _mm256_movemask_pd(_mm256_cmp_pd::<$op>(a.0[0], b.0[0])) as u8;
            let hi = _mm256_movemask_pd(_mm256_cmp_pd::<$op>(a.0[1], b.0[1])) as u8;
            lo | hi << 4
        }
    }};
}

/// All bits set in the 64-bit lanes whose bit is set in the low four bits of `bits`.
#[inline(always)]
fn lane_mask(bits: u8) -> __m256d {
    // SAFETY: see the module documentation.
    unsafe {
        let one_hot = _mm256_set_epi64x(8, 4, 2, 1);
        let m = _mm256_and_si256(_mm256_set1_epi64x(i64::from(bits & 0xf)), one_hot);
        _mm256_castsi256_pd(_mm256_cmpeq_epi64(m, one_hot))
    }
}

macro_rules! avx2_binop {
    ($tr:ident, $f:ident, $intr:ident) => {
        impl $tr for Avx2 {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                halves!($intr, self, o)
            }
        }
    };
}
avx2_binop!(Add, add, _mm256_add_pd);
avx2_binop!(Sub, sub, _mm256_sub_pd);
avx2_binop!(Mul, mul, _mm256_mul_pd);
avx2_binop!(Div, div, _mm256_div_pd);

impl Neg for Avx2 {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        // Flip the sign bit, as scalar negation does (also for ±0 and NaN).
        halves!(_mm256_xor_pd, self, Self::splat(-0.0))
    }
}

impl Lanes for Avx2 {
    const WHOLE_ROWS: bool = true;
    #[inline(always)]
    fn splat(x: f64) -> Self {
        // SAFETY: see the module documentation.
        let v = unsafe { _mm256_set1_pd(x) };
        Avx2([v, v])
    }
    #[inline(always)]
    fn load(a: &[f64; LANES]) -> Self {
        // SAFETY: `a` is 8 readable doubles; the loads are unaligned.
        unsafe {
            Avx2([
                _mm256_loadu_pd(a.as_ptr()),
                _mm256_loadu_pd(a.as_ptr().add(4)),
            ])
        }
    }
    #[inline(always)]
    fn store(self, a: &mut [f64; LANES]) {
        // SAFETY: `a` is 8 writable doubles; the stores are unaligned.
        unsafe {
            _mm256_storeu_pd(a.as_mut_ptr(), self.0[0]);
            _mm256_storeu_pd(a.as_mut_ptr().add(4), self.0[1]);
        }
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        halves!(_mm256_sqrt_pd, self)
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        // vminpd returns the second operand unless the first is smaller, as `a < b ? a : b`.
        halves!(_mm256_min_pd, self, o)
    }
    #[inline(always)]
    fn abs(self) -> Self {
        // Clear the sign bit (andnot(−0, a) = a & !sign), as `f64::abs`.
        halves!(_mm256_andnot_pd, Self::splat(-0.0), self)
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u8 {
        cmp_mask!(_CMP_LT_OQ, self, o)
    }
    #[inline(always)]
    fn le(self, o: Self) -> u8 {
        cmp_mask!(_CMP_LE_OQ, self, o)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> u8 {
        cmp_mask!(_CMP_EQ_OQ, self, o)
    }
    #[inline(always)]
    fn select(mask: u8, a: Self, b: Self) -> Self {
        // SAFETY: see the module documentation.
        unsafe {
            Avx2([
                _mm256_blendv_pd(b.0[0], a.0[0], lane_mask(mask)),
                _mm256_blendv_pd(b.0[1], a.0[1], lane_mask(mask >> 4)),
            ])
        }
    }
    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: &[i32; LANES]) -> Self {
        // SAFETY: the caller's contract.
        unsafe {
            let at = |l: usize| *base.add(idx[l] as usize);
            let (a0, a1, a2, a3) = (at(0), at(1), at(2), at(3));
            let (a4, a5, a6, a7) = (at(4), at(5), at(6), at(7));
            Avx2([_mm256_set_pd(a3, a2, a1, a0), _mm256_set_pd(a7, a6, a5, a4)])
        }
    }
    #[inline(always)]
    unsafe fn gather_rows<const W: usize>(base: *const f64, idx: &[i32; LANES]) -> [Self; W] {
        const { assert!(W.is_multiple_of(4), "rows of a multiple of four f64") };
        let mut out = [Self::splat(0.0); W];
        for b in 0..W / 4 {
            for h in 0..2 {
                // SAFETY: the caller's contract (rows of W initialised f64).
                let f = unsafe { super::x86::load4(base, &idx[4 * h..4 * h + 4], 4 * b) };
                for (k, v) in f.into_iter().enumerate() {
                    out[4 * b + k].0[h] = v;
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
            for h in 0..2 {
                let f = [0, 1, 2, 3].map(|k| rows[4 * b + k].0[h]);
                // SAFETY: the caller's contract; lanes 4h..4h+4 in lane order.
                unsafe {
                    super::x86::store4(f, base, &idx[4 * h..4 * h + 4], 4 * b, mask >> (4 * h))
                };
            }
        }
    }
}
