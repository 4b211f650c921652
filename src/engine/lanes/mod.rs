//! Eight f64 lanes for kernels that run one interaction per lane (structure-of-arrays batches).
//!
//! A kernel written against [`Lanes`] is written once and runs unchanged on three
//! implementations, chosen at run time:
//! - `Avx512` (crate-private, `avx512.rs`): one `__m512d` register per value, when the CPU has
//!   AVX-512F ([`avx512_available`]);
//! - `Avx2` (crate-private, `avx2.rs`): two `__m256d` registers per value, when the CPU has AVX2
//!   ([`avx2_available`]);
//! - [`Portable`]: a plain `[f64; 8]` with element loops, for every other CPU and as the
//!   executable specification the others are tested against.
//!
//! All perform, lane by lane, the same IEEE-754 double operations in the same order as the scalar
//! code they replace (+, −, ×, ÷ and √ are correctly rounded in each; nothing is fused into an
//! FMA — Rust never contracts floating-point expressions, and no fused intrinsic is used), so a
//! batched kernel gives bit-identical results to the per-pair code, on any CPU, on any path and
//! with any number of threads.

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
    /// Whether [`Lanes::gather_rows`] loads whole rows (then reading a row one f64 longer than
    /// needed is cheaper than one more [`Lanes::gather`]).
    const WHOLE_ROWS: bool = false;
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
    ///
    /// Element stores for every implementation (AVX2 has no scatter, and AVX-512's microcoded
    /// `vscatterdpd` was slower than element stores; `avx512.rs`).
    #[inline(always)]
    unsafe fn scatter(self, base: *mut f64, idx: &[i32; LANES], mask: u8) {
        let mut a = [0.0; LANES];
        self.store(&mut a);
        for l in (0..LANES).filter(|l| mask >> l & 1 == 1) {
            // SAFETY: the caller's contract.
            unsafe { *base.add(idx[l] as usize) = a[l] };
        }
    }

    /// Rows of `W` consecutive f64 (one row per lane, starting at `base.add(idx[l])`), transposed:
    /// `out[f]` holds field f of every lane. The SIMD lanes load whole rows and transpose them in
    /// registers (`W` a multiple of 4); the values are those of `W` [`Lanes::gather`]s.
    ///
    /// # Safety
    /// Every `base.add(idx[l] + f)`, f < W, must be a readable, initialised f64 (indices ≥ 0).
    #[inline(always)]
    unsafe fn gather_rows<const W: usize>(base: *const f64, idx: &[i32; LANES]) -> [Self; W] {
        let mut out = [Self::splat(0.0); W];
        for (f, o) in out.iter_mut().enumerate() {
            // SAFETY: the caller's contract.
            *o = unsafe { Self::gather(base.add(f), idx) };
        }
        out
    }

    /// The inverse of [`Lanes::gather_rows`]: field f of every lane whose bit is set in `mask` is
    /// written to `base.add(idx[l] + f)` (in lane order, so a repeated index keeps the highest
    /// lane's row).
    ///
    /// # Safety
    /// Every `base.add(idx[l] + f)` of a masked-in lane, f < W, must be a writable f64 that no
    /// other live reference covers.
    #[inline(always)]
    unsafe fn scatter_rows<const W: usize>(
        rows: &[Self; W],
        base: *mut f64,
        idx: &[i32; LANES],
        mask: u8,
    ) {
        for (f, r) in rows.iter().enumerate() {
            // SAFETY: the caller's contract.
            unsafe { r.scatter(base.add(f), idx, mask) };
        }
    }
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

/// Whether this CPU can run the `Avx2` lanes (cached by the standard library after the first
/// call).
#[inline]
pub fn avx2_available() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::arch::is_x86_feature_detected!("avx2")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// Crate-private: its safe methods execute AVX2 instructions, so only the engine, which checks
/// the CPU first, may name it.
#[cfg(target_arch = "x86_64")]
pub(crate) use avx2::Avx2;

#[cfg(target_arch = "x86_64")]
mod avx2;

#[cfg(target_arch = "x86_64")]
mod x86;

/// Crate-private: its safe methods execute AVX-512 instructions, so only the engine, which checks
/// the CPU first, may name it.
#[cfg(target_arch = "x86_64")]
pub(crate) use avx512::Avx512;

#[cfg(target_arch = "x86_64")]
mod avx512;

/// The x86-64 entry points of a function generic over [`Lanes`]:
/// `simd_entries!([avx2_name, avx512_name] (a: A, …) -> R => f)` defines `unsafe fn avx2_name`,
/// compiled with AVX2 and calling `f::<Avx2>`, and `unsafe fn avx512_name`, compiled with
/// AVX-512F and calling `f::<Avx512>`. `f` must be `#[inline(always)]`, so that the lane
/// operations are compiled for that instruction set; a caller may only call an entry after the
/// CPU check ([`avx2_available`], [`avx512_available`]).
macro_rules! simd_entries {
    ($(#[$m:meta])* [$avx2:ident, $avx512:ident] ($($arg:ident: $ty:ty),* $(,)?) $(-> $ret:ty)? => $f:ident) => {
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx2")]
        $(#[$m])*
        unsafe fn $avx2($($arg: $ty),*) $(-> $ret)? {
            $f::<$crate::engine::lanes::Avx2>($($arg),*)
        }
        #[cfg(target_arch = "x86_64")]
        #[target_feature(enable = "avx512f")]
        $(#[$m])*
        unsafe fn $avx512($($arg: $ty),*) $(-> $ret)? {
            $f::<$crate::engine::lanes::Avx512>($($arg),*)
        }
    };
}
pub(crate) use simd_entries;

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

#[cfg(test)]
mod tests {
    use super::*;

    /// Inputs with the awkward values: ±0, ±∞, NaN, subnormals, and ordinary numbers. Opaque to
    /// the optimiser: a constant-folded 0/0 or √−x gives a NaN of another sign than the CPU's
    /// default NaN, and every path must be compared on what the CPU computes.
    fn inputs() -> ([f64; LANES], [f64; LANES]) {
        let inf = f64::INFINITY;
        std::hint::black_box((
            [0.0, -0.0, 1.5, f64::NAN, inf, -3.25, 5e-324, 2.0],
            [-0.0, 0.0, f64::NAN, 1.0, 7.0, -3.25, -1e300, -inf],
        ))
    }

    /// Every lane operation on [`inputs`], as bits, with the lane-mask results appended; rows and
    /// element gathers and scatters through a table of 24 f64.
    #[inline(always)]
    fn ops<L: Lanes>() -> Vec<u64> {
        let (a, b) = inputs();
        let (x, y) = (L::load(&a), L::load(&b));
        let mut out = Vec::new();
        let mut push = |v: L| {
            let mut s = [0.0; LANES];
            v.store(&mut s);
            out.extend(s.map(f64::to_bits));
        };
        for v in [
            x + y,
            x - y,
            x * y,
            x / y,
            -x,
            x.sqrt(),
            x.min(y),
            x.abs(),
            L::splat(-0.0),
        ] {
            push(v);
        }
        push(L::select(0b1010_0110, x, y));
        let table: Vec<f64> = (0..24).map(|k| k as f64 * 0.5 - 3.0).collect();
        let idx = [12, 0, 4, 16, 8, 20, 4, 0];
        // SAFETY: every index + 4 ≤ 24.
        unsafe {
            push(L::gather(table.as_ptr(), &idx));
            for r in L::gather_rows::<4>(table.as_ptr(), &idx) {
                push(r);
            }
        }
        let mut t = table.clone();
        // SAFETY: as above; rows 4 and 6 overlap (lane order decides) and lane 1 is masked out.
        unsafe {
            L::scatter_rows(&[x, y, x * y, -y], t.as_mut_ptr(), &idx, 0b1111_1101);
            y.scatter(t.as_mut_ptr().add(3), &idx, 0b0111_1111);
        }
        out.extend(t.iter().map(|v| v.to_bits()));
        out.extend([x.lt(y), x.le(y), x.eq(y)].map(u64::from));
        out
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    fn ops_avx2() -> Vec<u64> {
        ops::<Avx2>()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    fn ops_avx512() -> Vec<u64> {
        ops::<Avx512>()
    }

    /// The SIMD lanes give the portable lanes' bits for every operation, including NaN, ±0 and
    /// infinities, masks, selects, gathers, rows and masked scatters; lanes this CPU lacks are
    /// named as not tested.
    #[test]
    fn simd_lanes_equal_the_portable_lanes_bit_for_bit() {
        let expected = ops::<Portable>();
        let (a, b) = inputs();
        assert_eq!(expected[0], (a[0] + b[0]).to_bits());
        #[cfg(target_arch = "x86_64")]
        {
            if avx2_available() {
                // SAFETY: the CPU has AVX2.
                assert_eq!(unsafe { ops_avx2() }, expected, "avx2");
            } else {
                eprintln!("not tested on this CPU: avx2 (needs AVX2)");
            }
            if avx512_available() {
                // SAFETY: the CPU has AVX-512F.
                assert_eq!(unsafe { ops_avx512() }, expected, "avx512");
            } else {
                eprintln!("not tested on this CPU: avx512 (needs AVX-512F)");
            }
        }
    }
}
