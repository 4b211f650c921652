//! The index work around the batched kernels ([`ChunkSetup`]): the overlap pass of a contact chunk
//! and the set-up of each group of eight lanes, scalar for [`Portable`] lanes and in vector
//! registers for the SIMD lanes (AVX2: the overlap pass and the indices of eight consecutive
//! pairs; AVX-512: all of it). All give the same lists and indices; they move no floating-point
//! value, so they cannot change a result.

use super::{CHUNK, PairIndex, ParticleSource};
use crate::engine::V3;
use crate::engine::bonds::Bond;
use crate::engine::contacts::ContactSlot;
use crate::engine::lanes::{LANES, Portable};
use crate::engine::particles::Particles;

/// The index work of a chunk around the kernels: the overlap pass and the set-up of each batch of
/// eight lanes (scalar by default, vectorised for [`crate::engine::lanes::Avx512`]).
pub(crate) trait ChunkSetup {
    /// Step 1 of a contact chunk: for every candidate k, `overlapping[k] = d² < (Ri + Rj)²`; the
    /// slots that touch and the slots that stopped touching are listed in increasing order
    /// (counts returned). `overlapping` and `pairs` have the same length ≤ [`CHUNK`].
    #[inline(always)]
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize) {
        overlap_pass_scalar(p, overlapping, pairs, touching, separated, 0, (0, 0))
    }

    /// Step 2 set-up of the lanes for entries `8g .. 8g + len` of the touching list (`len` ≤ 8;
    /// a short group repeats its last entry): the pairs' particle indices, each slot's offset in
    /// f64 units (k · size of a slot / 8) and the mask of lanes whose slot touched before this
    /// step (`state.touching`).
    #[inline(always)]
    fn group_setup(
        source: &ParticleSource<'_>,
        touching: &[u32; CHUNK],
        g: usize,
        len: usize,
        pairs: &[[u32; 2]],
        slots: &[ContactSlot],
    ) -> (PairIndex, [i32; LANES], u8) {
        let mut idx = PairIndex::default();
        let mut slot_idx = [0i32; LANES];
        let mut was_touching = 0u8;
        let slot_stride = (std::mem::size_of::<ContactSlot>() / 8) as i32;
        for l in 0..LANES {
            let k = touching[g * LANES + l.min(len - 1)] as usize;
            let [i, j] = pairs[k];
            source.set(&mut idx, l, i, j);
            slot_idx[l] = k as i32 * slot_stride;
            was_touching |= (slots[k].state.touching as u8) << l;
        }
        (idx, slot_idx, was_touching)
    }

    /// The lane indices of eight consecutive pairs `(i, j)`, each checked below the particle
    /// count (scalar by default; split in vector registers on x86-64 SIMD lanes).
    #[inline(always)]
    fn pair_index(source: &ParticleSource<'_>, pairs: &[[u32; 2]; LANES]) -> PairIndex {
        source.index_of(pairs)
    }

    /// Lane set-up of the bond stage for entries `8g .. 8g + len` of the list of intact bonds
    /// (`len` ≤ 8; a short group repeats its last entry): the pairs' particle indices and each
    /// bond's offset in f64 units (k · size of a bond / 8).
    #[inline(always)]
    fn bond_group_setup(
        source: &ParticleSource<'_>,
        intact: &[u32; CHUNK],
        g: usize,
        len: usize,
        bonds: &[Bond],
    ) -> (PairIndex, [i32; LANES]) {
        let mut idx = PairIndex::default();
        let mut bond_idx = [0i32; LANES];
        let bond_stride = std::mem::size_of::<Bond>() / 8;
        for l in 0..LANES {
            let k = intact[g * LANES + l.min(len - 1)] as usize;
            source.set(&mut idx, l, bonds[k].i, bonds[k].j);
            bond_idx[l] = (k * bond_stride) as i32;
        }
        (idx, bond_idx)
    }
}

/// The overlap test of candidates `from..overlapping.len()`, one at a time; both lists are
/// appended without a branch (whether a candidate touches is unpredictable).
#[inline(always)]
fn overlap_pass_scalar(
    p: &Particles,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    touching: &mut [u32; CHUNK],
    separated: &mut [u32; CHUNK],
    from: usize,
    (mut n_touching, mut n_separated): (usize, usize),
) -> (usize, usize) {
    for k in from..overlapping.len() {
        let [i, j] = pairs[k];
        let (i, j) = (i as usize, j as usize);
        let rsum = p.radius[i] + p.radius[j];
        let d2 = (p.position[j] - p.position[i]).norm_squared();
        let now = d2 < rsum * rsum;
        separated[n_separated] = k as u32;
        n_separated += (!now & overlapping[k]) as usize;
        overlapping[k] = now;
        touching[n_touching] = k as u32;
        n_touching += now as usize;
    }
    (n_touching, n_separated)
}

/// AVX2 lanes: the overlap pass eight candidates at a time ([`overlap_pass_avx2`]) and the indices
/// of eight consecutive pairs split in registers ([`pair_index_avx2`]); the group set-ups stay
/// scalar (without AVX-512's masked compares and gathers of 32-bit words they do not gain).
#[cfg(target_arch = "x86_64")]
impl ChunkSetup for crate::engine::lanes::Avx2 {
    #[inline(always)]
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize) {
        // SAFETY: `Avx2` lanes exist after the CPU check and run inside avx2 code.
        unsafe { overlap_pass_avx2::<Self>(p, overlapping, pairs, touching, separated) }
    }

    #[inline(always)]
    fn pair_index(source: &ParticleSource<'_>, pairs: &[[u32; 2]; LANES]) -> PairIndex {
        // SAFETY: `Avx2` lanes exist after the CPU check and run inside avx2 code.
        unsafe { pair_index_avx2(source, pairs) }
    }
}

/// The overlap pass eight candidates at a time in AVX2 lanes: the pairs split in registers, the
/// positions read as whole rows and the radii by index ([`ParticleSource::overlapping`], the
/// scalar pass's test), the previous flags read as eight bytes, and each list appended with one
/// permute and one store ([`COMPRESS`]). The tail of fewer than eight candidates uses the scalar
/// loop.
///
/// # Safety
/// AVX2 must be available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn overlap_pass_avx2<L: crate::engine::lanes::Lanes>(
    p: &Particles,
    overlapping: &mut [bool],
    pairs: &[[u32; 2]],
    touching: &mut [u32; CHUNK],
    separated: &mut [u32; CHUNK],
) -> (usize, usize) {
    use std::arch::x86_64::*;
    let len = overlapping.len();
    assert!(pairs.len() == len && len <= CHUNK);
    let source = ParticleSource::new(p);
    let (mut n_touching, mut n_separated) = (0usize, 0usize);
    let mut k0 = 0;
    // Append the lanes of `mask` from `ks` to `list` at `at` (eight entries written; those past
    // the lanes appended are overwritten later or never read). `at + 8 ≤ k0 + 8 ≤ CHUNK`.
    let append = |list: &mut [u32; CHUNK], at: usize, ks: __m256i, mask: u8| {
        let dst: &mut [u32; LANES] = (&mut list[at..at + LANES])
            .try_into()
            .expect("eight entries");
        // SAFETY: the caller's contract (AVX2); the table entry and `dst` hold eight u32.
        unsafe {
            let order = _mm256_loadu_si256(COMPRESS[mask as usize].as_ptr().cast());
            _mm256_storeu_si256(
                dst.as_mut_ptr().cast(),
                _mm256_permutevar8x32_epi32(ks, order),
            );
        }
        at + mask.count_ones() as usize
    };
    while k0 + LANES <= len {
        let group: &[[u32; 2]; LANES] = pairs[k0..k0 + LANES].try_into().expect("eight pairs");
        // SAFETY: the caller's contract; the indices are checked by `pair_index_avx2`.
        let now = unsafe { source.overlapping::<L>(&pair_index_avx2(&source, group)) };
        let flags: &mut [bool; LANES] = (&mut overlapping[k0..k0 + LANES])
            .try_into()
            .expect("eight flags");
        let was = bool_bits(flags);
        // SAFETY: the caller's contract (AVX2).
        let ks = unsafe {
            _mm256_add_epi32(
                _mm256_set1_epi32(k0 as i32),
                _mm256_setr_epi32(0, 1, 2, 3, 4, 5, 6, 7),
            )
        };
        n_touching = append(touching, n_touching, ks, now);
        n_separated = append(separated, n_separated, ks, !now & was);
        set_bool_bits(flags, now);
        k0 += LANES;
    }
    overlap_pass_scalar(
        p,
        overlapping,
        pairs,
        touching,
        separated,
        k0,
        (n_touching, n_separated),
    )
}

/// Bit l set when flag l is: byte l (0 or 1) of the flags read as a little-endian word is moved
/// to bit 56 + l by the multiplication (byte m of the constant has bit 7 − m set, and no two
/// products meet in the top byte), and the top byte is kept.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn bool_bits(flags: &[bool; LANES]) -> u8 {
    (u64::from_le_bytes(flags.map(u8::from)).wrapping_mul(0x0102_0408_1020_4080) >> 56) as u8
}

/// Flag l set to bit l of `mask` (the inverse of [`bool_bits`]), as eight bytes from a table.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn set_bool_bits(flags: &mut [bool; LANES], mask: u8) {
    // SAFETY: eight bytes of the borrowed array, written unaligned; each byte of a table entry
    // is 0 or 1, a valid `bool`.
    unsafe {
        std::ptr::write_unaligned(
            (flags as *mut [bool; LANES]).cast::<u64>(),
            BITS_TO_BOOL_BYTES[mask as usize].to_le(),
        )
    }
}

/// Entry m: the lanes whose bit is set in m, in increasing order (the rest 0), the permutation
/// that packs those lanes to the front of a register.
#[cfg(target_arch = "x86_64")]
const COMPRESS: [[u32; LANES]; 256] = {
    let mut t = [[0u32; LANES]; 256];
    let mut m = 0;
    while m < 256 {
        let (mut l, mut at) = (0, 0);
        while l < LANES {
            if m >> l & 1 == 1 {
                t[m][at] = l as u32;
                at += 1;
            }
            l += 1;
        }
        m += 1;
    }
    t
};

/// The indices of eight consecutive `(i, j)` pairs: two 256-bit loads, split into the i and the j
/// words (an in-lane shuffle, a 64-bit permute, then a 128-bit lane permute), checked below the
/// particle count and tripled for the 3-vector rows. The same values as
/// [`ParticleSource::index_of`].
///
/// # Safety
/// AVX2 must be available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn pair_index_avx2(source: &ParticleSource<'_>, pairs: &[[u32; 2]; LANES]) -> PairIndex {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract; `pairs` holds sixteen u32 (two 256-bit loads).
    unsafe {
        let at = pairs.as_ptr().cast::<__m256i>();
        // [i0 j0 i1 j1 | i2 j2 i3 j3] → [i0 i1 j0 j1 | i2 i3 j2 j3] → [i0 i1 i2 i3 | j0 j1 j2 j3]
        let split = |v: __m256i| {
            _mm256_permute4x64_epi64::<0b11_01_10_00>(_mm256_shuffle_epi32::<0b11_01_10_00>(v))
        };
        let (lo, hi) = (
            split(_mm256_loadu_si256(at)),
            split(_mm256_loadu_si256(at.add(1))),
        );
        let i = _mm256_permute2x128_si256::<0x20>(lo, hi);
        let j = _mm256_permute2x128_si256::<0x31>(lo, hi);
        index_lanes(source, i, j, "")
    }
}

/// The lane indices of pairs (i, j) (eight u32 each), checked below the particle count; `what`
/// names the pairs in the message.
///
/// # Safety
/// AVX2 must be available.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
unsafe fn index_lanes(
    source: &ParticleSource<'_>,
    i: std::arch::x86_64::__m256i,
    j: std::arch::x86_64::__m256i,
    what: &str,
) -> PairIndex {
    use std::arch::x86_64::*;
    // SAFETY: the caller's contract; register operations and stores into local arrays of eight
    // i32.
    unsafe {
        // The largest of the sixteen indices: across the halves, then the pairs, then neighbours.
        let m = _mm256_max_epu32(i, j);
        let m = _mm256_max_epu32(m, _mm256_permute2x128_si256::<1>(m, m));
        let m = _mm256_max_epu32(m, _mm256_shuffle_epi32::<0b01_00_11_10>(m));
        let m = _mm256_max_epu32(m, _mm256_shuffle_epi32::<0b10_11_00_01>(m));
        let top = _mm256_cvtsi256_si32(m) as u32;
        assert!(
            (top as usize) < source.n,
            "{what}pair outside the particle arrays"
        );
        let times3 = |v: __m256i| _mm256_add_epi32(_mm256_slli_epi32::<1>(v), v);
        let mut idx = PairIndex {
            top,
            ..Default::default()
        };
        let store =
            |dst: &mut [i32; LANES], v: __m256i| _mm256_storeu_si256(dst.as_mut_ptr().cast(), v);
        store(&mut idx.i1, i);
        store(&mut idx.j1, j);
        store(&mut idx.i3, times3(i));
        store(&mut idx.j3, times3(j));
        idx
    }
}

impl ChunkSetup for Portable {}

/// The pieces both AVX-512 lane set-ups share. Only called from `Avx512` methods, which run
/// inside `#[target_feature(enable = "avx512f")]` code after the CPU check.
#[cfg(target_arch = "x86_64")]
mod avx512_setup {
    use super::{CHUNK, LANES};
    use std::arch::x86_64::*;

    /// Entries 8g .. 8g + len of `list` (`len` in 1..=8; the last one repeated in the remaining
    /// lanes), each checked below `count`.
    ///
    /// # Safety
    /// AVX-512F must be available.
    #[inline(always)]
    pub(super) unsafe fn list_group(
        list: &[u32; CHUNK],
        g: usize,
        len: usize,
        count: usize,
        what: &str,
    ) -> __m256i {
        assert!((1..=LANES).contains(&len) && (g + 1) * LANES <= CHUNK);
        // SAFETY: the masked load reads entries 8g .. 8g + len, inside `list` (above).
        unsafe {
            let valid = ((1u32 << len) - 1) as u16;
            let last = list[g * LANES + len - 1] as i32;
            let ks = _mm512_mask_loadu_epi32(
                _mm512_set1_epi32(last),
                valid,
                list.as_ptr().add(g * LANES).cast(),
            );
            let bad = _mm512_mask_cmpge_epu32_mask(0xff, ks, _mm512_set1_epi32(count as i32));
            assert!(bad == 0, "{what} list entry outside the chunk");
            _mm512_castsi512_si256(ks)
        }
    }

    /// `ks · factor` per lane (offsets in f64 units).
    ///
    /// # Safety
    /// AVX-512F must be available.
    #[inline(always)]
    pub(super) unsafe fn scaled(ks: __m256i, factor: usize) -> [i32; LANES] {
        let mut out = [0i32; LANES];
        // SAFETY: register operations and a store into a local array of eight i32.
        unsafe {
            store(
                &mut out,
                _mm256_mullo_epi32(ks, _mm256_set1_epi32(factor as i32)),
            )
        };
        out
    }

    #[inline(always)]
    unsafe fn store(dst: &mut [i32; LANES], v: __m256i) {
        // SAFETY: `dst` holds exactly eight i32.
        unsafe { _mm256_storeu_si256(dst.as_mut_ptr().cast(), v) }
    }
}

/// Eight candidates per iteration: positions and radii gathered by index, the comparison
/// d² < (Ri + Rj)² in one register (d² as the scalar code sums it; the scalar code's extra `0 +`
/// cannot change the comparison), the two index lists appended by a compress in a register and a
/// store of eight entries. The tail of fewer than eight candidates uses the scalar loop.
#[cfg(target_arch = "x86_64")]
impl ChunkSetup for crate::engine::lanes::Avx512 {
    #[inline(always)]
    fn pair_index(source: &ParticleSource<'_>, pairs: &[[u32; 2]; LANES]) -> PairIndex {
        // SAFETY: `Avx512` lanes exist after the CPU check and run inside avx512f code, which
        // implies AVX2.
        unsafe { pair_index_avx2(source, pairs) }
    }

    /// The set-up in vector registers (no per-lane scalar stores that the gathers would then
    /// have to wait for): slot numbers loaded eight at a time, the pairs gathered as 64-bit
    /// (i, j) words and split, `state.touching` gathered as the low byte of a 32-bit word.
    #[inline(always)]
    fn group_setup(
        source: &ParticleSource<'_>,
        touching: &[u32; CHUNK],
        g: usize,
        len: usize,
        pairs: &[[u32; 2]],
        slots: &[ContactSlot],
    ) -> (PairIndex, [i32; LANES], u8) {
        use std::arch::x86_64::*;
        const SLOT_BYTES: usize = std::mem::size_of::<ContactSlot>();
        const TOUCHING_AT: usize = std::mem::offset_of!(ContactSlot, state.touching);
        const { assert!(TOUCHING_AT + 4 <= SLOT_BYTES && SLOT_BYTES.is_multiple_of(8)) };
        assert!(slots.len() == pairs.len() && slots.len() * SLOT_BYTES < i32::MAX as usize);
        // SAFETY: only reached through `Avx512` (CPU checked, avx512f code). `list_group` checks
        // every slot number below the slot count before the gathers of `pairs` and of the slots'
        // bytes (4 bytes from `state.touching`, inside the slot by the assertion above);
        // `index_lanes` checks every particle index.
        unsafe {
            let ks = avx512_setup::list_group(touching, g, len, slots.len(), "touching");
            let pr = _mm512_i32gather_epi64::<8>(ks, pairs.as_ptr().cast());
            let i = _mm512_cvtepi64_epi32(pr);
            let j = _mm512_cvtepi64_epi32(_mm512_srli_epi64::<32>(pr));
            let idx = index_lanes(source, i, j, "contact ");
            let bytes = _mm256_mullo_epi32(ks, _mm256_set1_epi32(SLOT_BYTES as i32));
            let flag = _mm256_i32gather_epi32::<1>(
                slots.as_ptr().cast::<u8>().add(TOUCHING_AT).cast(),
                bytes,
            );
            let flag = _mm256_and_si256(flag, _mm256_set1_epi32(0xff));
            let was = _mm512_mask_cmpneq_epi32_mask(
                0xff,
                _mm512_castsi256_si512(flag),
                _mm512_setzero_si512(),
            ) as u8;
            (idx, avx512_setup::scaled(ks, SLOT_BYTES / 8), was)
        }
    }

    /// The bond set-up in vector registers: bond numbers loaded eight at a time, `i` and `j`
    /// gathered as 32-bit words from the bonds.
    #[inline(always)]
    fn bond_group_setup(
        source: &ParticleSource<'_>,
        intact: &[u32; CHUNK],
        g: usize,
        len: usize,
        bonds: &[Bond],
    ) -> (PairIndex, [i32; LANES]) {
        use std::arch::x86_64::*;
        const BOND_BYTES: usize = std::mem::size_of::<Bond>();
        const I_AT: usize = std::mem::offset_of!(Bond, i);
        const J_AT: usize = std::mem::offset_of!(Bond, j);
        const { assert!(BOND_BYTES.is_multiple_of(8)) };
        assert!(bonds.len() * BOND_BYTES < i32::MAX as usize);
        // SAFETY: as in `group_setup`: bond numbers checked below the bond count before the
        // gathers of the u32 fields `i` and `j`; particle indices checked by `index_lanes`.
        unsafe {
            let ks = avx512_setup::list_group(intact, g, len, bonds.len(), "intact");
            let bytes = _mm256_mullo_epi32(ks, _mm256_set1_epi32(BOND_BYTES as i32));
            let base = bonds.as_ptr().cast::<u8>();
            let i = _mm256_i32gather_epi32::<1>(base.add(I_AT).cast(), bytes);
            let j = _mm256_i32gather_epi32::<1>(base.add(J_AT).cast(), bytes);
            let idx = index_lanes(source, i, j, "bond ");
            (idx, avx512_setup::scaled(ks, BOND_BYTES / 8))
        }
    }

    #[inline(always)]
    fn overlap_pass(
        p: &Particles,
        overlapping: &mut [bool],
        pairs: &[[u32; 2]],
        touching: &mut [u32; CHUNK],
        separated: &mut [u32; CHUNK],
    ) -> (usize, usize) {
        use std::arch::x86_64::*;
        let len = overlapping.len();
        assert!(pairs.len() == len && len <= CHUNK);
        let n = p.len();
        let flat = |v: &[V3]| v.as_ptr().cast::<f64>();
        let pos = flat(&p.position);
        let radius = p.radius.as_ptr();
        let (mut n_touching, mut n_separated) = (0usize, 0usize);
        let mut k0 = 0;
        // SAFETY (whole block): only reached through `Avx512`, which exists after the CPU check
        // and is used inside `#[target_feature(enable = "avx512f")]` code; every pair index is
        // checked against the particle count before the gathers; the stores of the packed lists
        // write 8 entries at offsets below k0 + 8 ≤ len ≤ CHUNK.
        unsafe {
            let even = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 14, 12, 10, 8, 6, 4, 2, 0);
            let odd = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 15, 13, 11, 9, 7, 5, 3, 1);
            let lane = _mm512_set_epi32(0, 0, 0, 0, 0, 0, 0, 0, 7, 6, 5, 4, 3, 2, 1, 0);
            let limit = _mm512_set1_epi32(n as i32);
            while k0 + 8 <= len {
                let pr = _mm512_loadu_si512(pairs.as_ptr().add(k0).cast());
                let out_of_range = _mm512_mask_cmpge_epu32_mask(0xffff, pr, limit);
                assert!(
                    out_of_range == 0,
                    "contact pair outside the particle arrays"
                );
                let i = _mm512_castsi512_si256(_mm512_permutexvar_epi32(even, pr));
                let j = _mm512_castsi512_si256(_mm512_permutexvar_epi32(odd, pr));
                let i3 = _mm256_add_epi32(_mm256_slli_epi32::<1>(i), i);
                let j3 = _mm256_add_epi32(_mm256_slli_epi32::<1>(j), j);
                let g =
                    |idx: __m256i, off: usize| _mm512_i32gather_pd::<8>(idx, pos.add(off).cast());
                let dx = _mm512_sub_pd(g(j3, 0), g(i3, 0));
                let dy = _mm512_sub_pd(g(j3, 1), g(i3, 1));
                let dz = _mm512_sub_pd(g(j3, 2), g(i3, 2));
                let d2 = _mm512_add_pd(
                    _mm512_add_pd(_mm512_mul_pd(dx, dx), _mm512_mul_pd(dy, dy)),
                    _mm512_mul_pd(dz, dz),
                );
                let rsum = _mm512_add_pd(
                    _mm512_i32gather_pd::<8>(i, radius.cast()),
                    _mm512_i32gather_pd::<8>(j, radius.cast()),
                );
                let now = _mm512_cmp_pd_mask::<_CMP_LT_OQ>(d2, _mm512_mul_pd(rsum, rsum));
                let was = bool_bits(&*overlapping.as_ptr().add(k0).cast::<[bool; LANES]>());
                let sep = !now & was;
                let ks = _mm512_add_epi32(_mm512_set1_epi32(k0 as i32), lane);
                // Compress in a register, then one plain store of eight entries: the memory
                // form of `vpcompressd` is slow on AMD Zen 4 (on Zen 5 both forms time
                // the same, docs/benchmarks.md).
                let packed_touching = _mm512_maskz_compress_epi32(now as u16, ks);
                let packed_separated = _mm512_maskz_compress_epi32(sep as u16, ks);
                _mm256_storeu_si256(
                    touching.as_mut_ptr().add(n_touching).cast(),
                    _mm512_castsi512_si256(packed_touching),
                );
                _mm256_storeu_si256(
                    separated.as_mut_ptr().add(n_separated).cast(),
                    _mm512_castsi512_si256(packed_separated),
                );
                n_touching += now.count_ones() as usize;
                n_separated += sep.count_ones() as usize;
                set_bool_bits(&mut *overlapping.as_mut_ptr().add(k0).cast(), now);
                k0 += 8;
            }
        }
        overlap_pass_scalar(
            p,
            overlapping,
            pairs,
            touching,
            separated,
            k0,
            (n_touching, n_separated),
        )
    }
}

/// Byte l of entry m is 1 when bit l of m is set (eight `bool`s from a lane mask).
#[cfg(target_arch = "x86_64")]
const BITS_TO_BOOL_BYTES: [u64; 256] = {
    let mut t = [0u64; 256];
    let mut m = 0;
    while m < 256 {
        let mut l = 0;
        while l < 8 {
            if m >> l & 1 == 1 {
                t[m] |= 1 << (8 * l);
            }
            l += 1;
        }
        m += 1;
    }
    t
};
