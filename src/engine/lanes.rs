//! Eight f64 lanes for kernels that run one interaction per lane (structure-of-arrays batches).
//!
//! A kernel written against [`Lanes`] runs unchanged on two implementations:
//! - `Avx512` (crate-private): one `__m512d` register per value, used when the CPU has AVX-512F
//!   (checked at run time, [`avx512_available`]);
//! - [`Portable`]: a plain `[f64; 8]` with element loops, for every other CPU and as the
//!   executable specification the AVX-512 path is tested against.
//!
//! Both perform, lane by lane, the same IEEE-754 double operations in the same order as the scalar
//! code they replace (+, −, ×, ÷ and √ are correctly rounded in both; nothing is fused into an FMA —
//! Rust never contracts floating-point expressions), so a batched kernel gives bit-identical
//! results to the per-pair code, on any CPU and with any number of threads.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// Number of lanes of every implementation.
pub const LANES: usize = 8;

/// One value per lane, with the operations the batched kernels need.
pub trait Lanes:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
{
    /// The same value in every lane.
    fn splat(x: f64) -> Self;
    /// Load eight values.
    fn load(a: &[f64; LANES]) -> Self;
    /// Store eight values.
    fn store(self, a: &mut [f64; LANES]);
    /// Correctly rounded square root.
    fn sqrt(self) -> Self;
    /// Lane-wise minimum (`self < other ? self : other`; equals `f64::min` for non-NaN inputs).
    fn min(self, other: Self) -> Self;
    /// Absolute value (sign bit cleared, as `f64::abs`).
    fn abs(self) -> Self;
    /// Bit l set where `self < other` in lane l.
    fn lt(self, other: Self) -> u8;
    /// Bit l set where `self <= other`.
    fn le(self, other: Self) -> u8;
    /// Bit l set where `self == other` (IEEE: −0 == +0).
    fn eq(self, other: Self) -> u8;
    /// Lane l from `a` where bit l of `mask` is set, else from `b`.
    fn select(mask: u8, a: Self, b: Self) -> Self;
    /// Lane l = `*base.add(idx[l])`.
    ///
    /// # Safety
    /// Every `base.add(idx[l])` must be a readable, initialised f64 (indices ≥ 0).
    unsafe fn gather(base: *const f64, idx: &[i32; LANES]) -> Self;
    /// `*base.add(idx[l]) = lane l` for the lanes whose bit is set in `mask` (in lane order, so a
    /// repeated index keeps the highest lane's value).
    ///
    /// # Safety
    /// Every `base.add(idx[l])` of a masked-in lane must be a writable f64 that no other live
    /// reference covers.
    unsafe fn scatter(self, base: *mut f64, idx: &[i32; LANES], mask: u8);
}

/// Portable implementation: element loops over `[f64; 8]`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Portable(pub [f64; LANES]);

macro_rules! portable_binop {
    ($tr:ident, $f:ident, $op:tt) => {
        impl $tr for Portable {
            type Output = Self;
            #[inline(always)]
            fn $f(self, o: Self) -> Self {
                let mut r = [0.0; LANES];
                for l in 0..LANES {
                    r[l] = self.0[l] $op o.0[l];
                }
                Portable(r)
            }
        }
    };
}
portable_binop!(Add, add, +);
portable_binop!(Sub, sub, -);
portable_binop!(Mul, mul, *);
portable_binop!(Div, div, /);

impl Neg for Portable {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Portable(self.0.map(|x| -x))
    }
}

#[inline(always)]
fn portable_mask(a: &Portable, b: &Portable, f: impl Fn(f64, f64) -> bool) -> u8 {
    let mut m = 0u8;
    for l in 0..LANES {
        m |= (f(a.0[l], b.0[l]) as u8) << l;
    }
    m
}

impl Lanes for Portable {
    #[inline(always)]
    fn splat(x: f64) -> Self {
        Portable([x; LANES])
    }
    #[inline(always)]
    fn load(a: &[f64; LANES]) -> Self {
        Portable(*a)
    }
    #[inline(always)]
    fn store(self, a: &mut [f64; LANES]) {
        *a = self.0;
    }
    #[inline(always)]
    fn sqrt(self) -> Self {
        Portable(self.0.map(f64::sqrt))
    }
    #[inline(always)]
    fn min(self, o: Self) -> Self {
        Portable(std::array::from_fn(|l| {
            if self.0[l] < o.0[l] {
                self.0[l]
            } else {
                o.0[l]
            }
        }))
    }
    #[inline(always)]
    fn abs(self) -> Self {
        Portable(self.0.map(f64::abs))
    }
    #[inline(always)]
    fn lt(self, o: Self) -> u8 {
        portable_mask(&self, &o, |a, b| a < b)
    }
    #[inline(always)]
    fn le(self, o: Self) -> u8 {
        portable_mask(&self, &o, |a, b| a <= b)
    }
    #[inline(always)]
    fn eq(self, o: Self) -> u8 {
        portable_mask(&self, &o, |a, b| a == b)
    }
    #[inline(always)]
    fn select(mask: u8, a: Self, b: Self) -> Self {
        Portable(std::array::from_fn(|l| {
            if mask >> l & 1 == 1 { a.0[l] } else { b.0[l] }
        }))
    }
    #[inline(always)]
    unsafe fn gather(base: *const f64, idx: &[i32; LANES]) -> Self {
        // SAFETY: the caller's contract.
        Portable(idx.map(|k| unsafe { *base.add(k as usize) }))
    }
    #[inline(always)]
    unsafe fn scatter(self, base: *mut f64, idx: &[i32; LANES], mask: u8) {
        for l in (0..LANES).filter(|l| mask >> l & 1 == 1) {
            // SAFETY: the caller's contract.
            unsafe { *base.add(idx[l] as usize) = self.0[l] };
        }
    }
}

/// Whether this CPU can run the `Avx512` lanes (cached by the standard library after the first
/// call).
#[inline]
pub fn avx512_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Crate-private: its safe methods execute AVX-512 instructions, so only the engine, which checks
/// the CPU first, may name it.
#[cfg(target_arch = "x86_64")]
pub(crate) use avx512::Avx512;

#[cfg(target_arch = "x86_64")]
mod avx512 {
    //! The methods are `#[inline(always)]` wrappers over AVX-512F intrinsics: they are only ever
    //! inlined into functions compiled with `#[target_feature(enable = "avx512f")]` that were
    //! entered after [`super::avx512_available`] returned true, which is what makes the `unsafe`
    //! blocks sound.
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
            // SAFETY: the caller's contract; `idx` is 8 readable i32.
            unsafe {
                let vidx = _mm256_loadu_si256(idx.as_ptr().cast());
                Avx512(_mm512_i32gather_pd::<8>(vidx, base.cast()))
            }
        }
        #[inline(always)]
        unsafe fn scatter(self, base: *mut f64, idx: &[i32; LANES], mask: u8) {
            // SAFETY: the caller's contract; `idx` is 8 readable i32.
            unsafe {
                let vidx = _mm256_loadu_si256(idx.as_ptr().cast());
                _mm512_mask_i32scatter_pd::<8>(base.cast(), mask, vidx, self.0)
            }
        }
    }
}

/// Three lane values: one 3-vector per lane.
#[derive(Debug, Clone, Copy)]
pub struct V3Lanes<L> {
    /// x components.
    pub x: L,
    /// y components.
    pub y: L,
    /// z components.
    pub z: L,
}

impl<L: Lanes> V3Lanes<L> {
    /// Load from three component arrays.
    #[inline(always)]
    pub fn load(a: &[[f64; LANES]; 3]) -> Self {
        Self {
            x: L::load(&a[0]),
            y: L::load(&a[1]),
            z: L::load(&a[2]),
        }
    }
    /// Gather the three components of the vectors that start at `base.add(idx[l])`.
    ///
    /// # Safety
    /// As [`Lanes::gather`], for the three consecutive f64 at each index.
    #[inline(always)]
    pub unsafe fn gather(base: *const f64, idx: &[i32; LANES]) -> Self {
        // SAFETY: the caller's contract.
        unsafe {
            Self {
                x: L::gather(base, idx),
                y: L::gather(base.add(1), idx),
                z: L::gather(base.add(2), idx),
            }
        }
    }
    /// Scatter the three components to the vectors that start at `base.add(idx[l])`, masked lanes
    /// only.
    ///
    /// # Safety
    /// As [`Lanes::scatter`], for the three consecutive f64 at each index.
    #[inline(always)]
    pub unsafe fn scatter(self, base: *mut f64, idx: &[i32; LANES], mask: u8) {
        // SAFETY: the caller's contract.
        unsafe {
            self.x.scatter(base, idx, mask);
            self.y.scatter(base.add(1), idx, mask);
            self.z.scatter(base.add(2), idx, mask);
        }
    }
    /// Store into three component arrays.
    #[inline(always)]
    pub fn store(self, a: &mut [[f64; LANES]; 3]) {
        self.x.store(&mut a[0]);
        self.y.store(&mut a[1]);
        self.z.store(&mut a[2]);
    }
    /// The zero vector in every lane.
    #[inline(always)]
    pub fn zeros() -> Self {
        let z = L::splat(0.0);
        Self { x: z, y: z, z }
    }
    /// Times a scalar per lane (nalgebra's `v * s`).
    #[inline(always)]
    pub fn scale(self, s: L) -> Self {
        Self {
            x: self.x * s,
            y: self.y * s,
            z: self.z * s,
        }
    }
    /// Dot product in nalgebra's order: (x·x' + y·y') + z·z'.
    #[inline(always)]
    pub fn dot(self, o: Self) -> L {
        self.x * o.x + self.y * o.y + self.z * o.z
    }
    /// Norm as nalgebra computes it: √(0 + dot(v, v)).
    #[inline(always)]
    pub fn norm(self) -> L {
        self.norm_squared().sqrt()
    }
    /// Squared norm as nalgebra computes it: 0 + dot(v, v).
    #[inline(always)]
    pub fn norm_squared(self) -> L {
        L::splat(0.0) + self.dot(self)
    }
    /// Cross product in nalgebra's form.
    #[inline(always)]
    pub fn cross(self, b: Self) -> Self {
        Self {
            x: self.y * b.z - self.z * b.y,
            y: self.z * b.x - self.x * b.z,
            z: self.x * b.y - self.y * b.x,
        }
    }
    /// Bit l set where all three components of lane l equal the other's.
    #[inline(always)]
    pub fn eq(self, o: Self) -> u8 {
        L::eq(self.x, o.x) & L::eq(self.y, o.y) & L::eq(self.z, o.z)
    }
    /// Per-lane choice between two vectors.
    #[inline(always)]
    pub fn select(mask: u8, a: Self, b: Self) -> Self {
        Self {
            x: L::select(mask, a.x, b.x),
            y: L::select(mask, a.y, b.y),
            z: L::select(mask, a.z, b.z),
        }
    }
}

/// Component-wise sum (nalgebra's `a + b`).
impl<L: Lanes> Add for V3Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn add(self, o: Self) -> Self {
        Self {
            x: self.x + o.x,
            y: self.y + o.y,
            z: self.z + o.z,
        }
    }
}

/// Component-wise difference (nalgebra's `a - b`).
impl<L: Lanes> Sub for V3Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn sub(self, o: Self) -> Self {
        Self {
            x: self.x - o.x,
            y: self.y - o.y,
            z: self.z - o.z,
        }
    }
}

/// Negation (nalgebra's `-v`).
impl<L: Lanes> Neg for V3Lanes<L> {
    type Output = Self;
    #[inline(always)]
    fn neg(self) -> Self {
        Self {
            x: -self.x,
            y: -self.y,
            z: -self.z,
        }
    }
}
