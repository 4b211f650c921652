//! Row-to-lane transposes shared by the AVX2 and AVX-512 lanes: four rows of four consecutive
//! doubles (one row per lane) become four registers of one field each, and back.
//!
//! Only called from methods of `Avx2` and `Avx512`, which are inlined into functions compiled with
//! at least AVX2 after the CPU check. These functions move bits only: no value changes.
use std::arch::x86_64::*;

/// The 4 × 4 transpose: lane k of output f is element f of input k (its own inverse).
///
/// # Safety
/// AVX must be available.
#[inline(always)]
pub(super) unsafe fn transpose4(r: [__m256d; 4]) -> [__m256d; 4] {
    // SAFETY: register operations; the caller's contract.
    unsafe {
        let t0 = _mm256_unpacklo_pd(r[0], r[1]); // r0[0] r1[0] r0[2] r1[2]
        let t1 = _mm256_unpackhi_pd(r[0], r[1]); // r0[1] r1[1] r0[3] r1[3]
        let t2 = _mm256_unpacklo_pd(r[2], r[3]);
        let t3 = _mm256_unpackhi_pd(r[2], r[3]);
        [
            _mm256_permute2f128_pd::<0x20>(t0, t2),
            _mm256_permute2f128_pd::<0x20>(t1, t3),
            _mm256_permute2f128_pd::<0x31>(t0, t2),
            _mm256_permute2f128_pd::<0x31>(t1, t3),
        ]
    }
}

/// Fields `off .. off + 4` of the rows that start at `base.add(idx[k])`, k = 0..4, one register
/// per field.
///
/// # Safety
/// AVX must be available; every `base.add(idx[k] + off + f)`, f < 4, is a readable, initialised
/// f64.
#[inline(always)]
pub(super) unsafe fn load4(base: *const f64, idx: &[i32], off: usize) -> [__m256d; 4] {
    // SAFETY: the caller's contract.
    unsafe {
        let row = |k: usize| base.add(idx[k] as usize + off);
        transpose4([
            _mm256_loadu_pd(row(0)),
            _mm256_loadu_pd(row(1)),
            _mm256_loadu_pd(row(2)),
            _mm256_loadu_pd(row(3)),
        ])
    }
}

/// The inverse of [`load4`]: fields `off .. off + 4` of rows k = 0..4 whose bit is set in `mask`
/// (low four bits) are written from the four field registers.
///
/// # Safety
/// AVX must be available; every `base.add(idx[k] + off + f)` of a masked-in row, f < 4, is a
/// writable f64 that no other live reference covers.
#[inline(always)]
pub(super) unsafe fn store4(
    fields: [__m256d; 4],
    base: *mut f64,
    idx: &[i32],
    off: usize,
    mask: u8,
) {
    // SAFETY: the caller's contract.
    unsafe {
        let rows = transpose4(fields);
        for (k, row) in rows.iter().enumerate() {
            if mask >> k & 1 == 1 {
                _mm256_storeu_pd(base.add(idx[k] as usize + off), *row);
            }
        }
    }
}
