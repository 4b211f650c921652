//! The integration stage's update of one chunk of particles (after their cross-block records were
//! added, [`crate::engine::blocks`]): Cundall local damping and central differences.
//!
//! For particle k with resultant force F and torque T (SI units), inverse inertial mass 1/m
//! [1/kg] and inverse moment of inertia 1/I [1/(kg·m²)], time step Δt [s] and damping α [-]:
//! - damping force, per component c: F_d,c = −α·|F_c|·sign(v_c) (sign 0 at rest), likewise for
//!   the torque with ω;
//! - v ← v + (F + F_d)·(Δt/m) unless the velocity is fixed, ω ← ω + (T + T_d)·(Δt/I) unless the
//!   spin is fixed, x ← x + v·Δt (Cundall & Strack 1979; Itasca PFC 6 documentation, "Local
//!   Damping").
//!
//! Each particle's stability data are reported with it: the squared displacement since the last
//! neighbour-list build, whether |v|·Δt exceeds R/2, and whether x, v and ω are finite.
//!
//! Eight consecutive particles run at once in AVX-512 lanes when the CPU has them: the same
//! operations in the same order per particle, so the results equal the scalar code bit for bit
//! (the engine's kernel-equality test runs whole simulations through both). The lanes stay with the
//! group of eight at indices 8g…8g + 7, so which particles share a vector never depends on the
//! thread count; a last group shorter than eight runs the scalar code. The scalar and lane updates
//! are deliberate twins, guarded by the bit-identity test
//! `integrate::tests::lane_update_equals_the_scalar_update_bit_for_bit` and by
//! `every_contact_kernel_gives_the_same_state` (`tests/invariants.rs`); a change to one is a
//! change to both.

use super::V3;
use super::contact_batch::BatchLanes;
use super::lanes::{LANES, Lanes, V3Lanes, simd_entries};
use super::particles::{FIX_SPIN, FIX_VELOCITY};

/// Loop-invariant inputs and the per-particle arrays the update reads (all of the same length).
pub(crate) struct IntegrateInputs<'a> {
    /// Time step Δt [s].
    pub dt: f64,
    /// Local damping α [-].
    pub alpha: f64,
    /// Radius [m].
    pub radius: &'a [f64],
    /// 1/m [1/kg].
    pub inv_mass: &'a [f64],
    /// 1/I [1/(kg·m²)].
    pub inv_inertia: &'a [f64],
    /// Fixity flags ([`FIX_VELOCITY`], [`FIX_SPIN`]).
    pub fixed: &'a [u8],
    /// Positions at the last neighbour-list build [m].
    pub pos_at_build: &'a [V3],
}

/// Stability data of a set of particles (combined with [`IntegrateStats::merge`], which does not
/// depend on the order).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct IntegrateStats {
    /// Largest squared displacement since the last build [m²].
    pub max_disp2: f64,
    /// Some particle moved more than half its radius in one step.
    pub too_fast: bool,
    /// Every position, velocity and spin is finite.
    pub finite: bool,
}

impl IntegrateStats {
    /// The data of no particle.
    pub const NONE: IntegrateStats = IntegrateStats {
        max_disp2: 0.0,
        too_fast: false,
        finite: true,
    };

    /// Both sets together.
    pub fn merge(self, o: Self) -> Self {
        IntegrateStats {
            max_disp2: self.max_disp2.max(o.max_disp2),
            too_fast: self.too_fast || o.too_fast,
            finite: self.finite && o.finite,
        }
    }
}

/// The particles' arrays of one chunk, starting at particle `first` (a multiple of eight).
pub(crate) struct ChunkState<'a> {
    /// Index of the chunk's first particle.
    pub first: usize,
    /// Positions [m].
    pub x: &'a mut [V3],
    /// Velocities [m/s].
    pub v: &'a mut [V3],
    /// Angular velocities [rad/s].
    pub w: &'a mut [V3],
    /// Resultant forces [N].
    pub f: &'a [V3],
    /// Resultant torques [N·m].
    pub t: &'a [V3],
}

/// Update one chunk: groups of eight in AVX-512 lanes when `lanes` is AVX-512, the rest (and
/// everything otherwise) with the scalar code.
pub(crate) fn integrate_chunk(
    lanes: Option<BatchLanes>,
    inputs: &IntegrateInputs<'_>,
    mut chunk: ChunkState<'_>,
) -> IntegrateStats {
    let n = chunk.x.len();
    assert!(
        chunk.first.is_multiple_of(LANES)
            && [chunk.v.len(), chunk.w.len(), chunk.f.len(), chunk.t.len()] == [n; 4]
            && chunk.first + n <= inputs.radius.len(),
        "integrate chunk out of shape"
    );
    let inputs_fit = [
        inputs.inv_mass.len(),
        inputs.inv_inertia.len(),
        inputs.fixed.len(),
        inputs.pos_at_build.len(),
    ] == [inputs.radius.len(); 4];
    assert!(inputs_fit, "integrate inputs of different lengths");
    match lanes {
        #[cfg(target_arch = "x86_64")]
        Some(BatchLanes::Avx512) => {
            assert!(
                super::lanes::avx512_available(),
                "AVX-512 lanes on a CPU without AVX-512F"
            );
            // SAFETY: the CPU has AVX-512F.
            unsafe { integrate_chunk_avx512(inputs, &mut chunk) }
        }
        #[cfg(target_arch = "x86_64")]
        Some(BatchLanes::Avx2) => {
            assert!(
                super::lanes::avx2_available(),
                "AVX2 lanes on a CPU without AVX2"
            );
            // SAFETY: the CPU has AVX2.
            unsafe { integrate_chunk_avx2(inputs, &mut chunk) }
        }
        _ => scalar_range(inputs, &mut chunk, 0),
    }
}

/// Groups of eight particles in lanes `L`, the rest with the scalar code. Only reached from
/// [`integrate_chunk`], which checks the shapes, through the entries below, which it calls after
/// the CPU check.
#[inline(always)]
fn integrate_chunk_lanes<L: Lanes>(
    inputs: &IntegrateInputs<'_>,
    chunk: &mut ChunkState<'_>,
) -> IntegrateStats {
    let full = chunk.x.len() / LANES * LANES;
    let mut stats = IntegrateStats::NONE;
    for g in (0..full).step_by(LANES) {
        // SAFETY: g + 8 ≤ the chunk's length; shapes and CPU as documented above.
        stats = stats.merge(unsafe { group::<L>(inputs, chunk, g) });
    }
    stats.merge(scalar_range(inputs, chunk, full))
}

simd_entries!([integrate_chunk_avx2, integrate_chunk_avx512] (
    inputs: &IntegrateInputs<'_>,
    chunk: &mut ChunkState<'_>,
) -> IntegrateStats => integrate_chunk_lanes);

/// The scalar update of chunk particles `from..`.
fn scalar_range(
    inputs: &IntegrateInputs<'_>,
    chunk: &mut ChunkState<'_>,
    from: usize,
) -> IntegrateStats {
    let mut stats = IntegrateStats::NONE;
    for l in from..chunk.x.len() {
        let k = chunk.first + l;
        let (x, v, w) = (&mut chunk.x[l], &mut chunk.v[l], &mut chunk.w[l]);
        stats = stats.merge(particle(inputs, k, x, v, w, &chunk.f[l], &chunk.t[l]));
    }
    stats
}

/// F + F_d with Cundall local damping F_d,k = −α·|F_k|·sign(v_k) (sign 0 at rest).
#[inline]
fn damped(f: &V3, v: &V3, alpha: f64) -> V3 {
    if alpha == 0.0 {
        return *f;
    }
    // sign(v) from two comparisons, without branches: the sign of a velocity component is
    // unpredictable (it flips as particles oscillate), so a branch here was mispredicted often.
    V3::from_fn(|k, _| {
        let s = f64::from(u8::from(v[k] > 0.0)) - f64::from(u8::from(v[k] < 0.0));
        f[k] - alpha * f[k].abs() * s
    })
}

/// The update of particle k (scalar code).
#[inline(always)]
fn particle(
    c: &IntegrateInputs<'_>,
    k: usize,
    x: &mut V3,
    v: &mut V3,
    w: &mut V3,
    f: &V3,
    t: &V3,
) -> IntegrateStats {
    let dt = c.dt;
    // The update runs on copies in registers, stored once: read back from memory, the checks
    // below loaded 16 bytes across the halves of two separate stores, which cannot be forwarded
    // (a stall on every particle; 12 % of the stage's samples).
    let (mut vk, mut wk) = (*v, *w);
    let flags = c.fixed[k];
    if flags & FIX_VELOCITY == 0 {
        vk += damped(f, &vk, c.alpha) * (c.inv_mass[k] * dt);
    }
    if flags & FIX_SPIN == 0 {
        wk += damped(t, &wk, c.alpha) * (c.inv_inertia[k] * dt);
    }
    let xk = *x + vk * dt;
    (*x, *v, *w) = (xk, vk, wk);
    // One sum carries any NaN/inf of the nine components.
    let finite = (xk.sum() + vk.sum() + wk.sum()).is_finite();
    let r = c.radius[k];
    IntegrateStats {
        max_disp2: (xk - c.pos_at_build[k]).norm_squared(),
        too_fast: vk.norm_squared() * (dt * dt) > 0.25 * r * r,
        finite,
    }
}

/// [`damped`] in lanes, the same operations per lane.
#[inline(always)]
fn damped_lanes<L: Lanes>(f: V3Lanes<L>, v: V3Lanes<L>, alpha: f64) -> V3Lanes<L> {
    if alpha == 0.0 {
        return f;
    }
    let a = L::splat(alpha);
    V3Lanes {
        x: damped_component(f.x, v.x, a),
        y: damped_component(f.y, v.y, a),
        z: damped_component(f.z, v.z, a),
    }
}

/// One component of [`damped_lanes`] (a function, not a closure: a closure would be compiled
/// without the caller's AVX-512 target feature and could not inline the lane operations).
#[inline(always)]
fn damped_component<L: Lanes>(f: L, v: L, a: L) -> L {
    let (zero, one) = (L::splat(0.0), L::splat(1.0));
    let s = L::select(zero.lt(v), one, zero) - L::select(v.lt(zero), one, zero);
    f - a * f.abs() * s
}

/// nalgebra's `sum` of a 3-vector per lane: ((0 + x) + y) + z.
#[inline(always)]
fn sum_lanes<L: Lanes>(u: V3Lanes<L>) -> L {
    L::splat(0.0) + u.x + u.y + u.z
}

/// Chunk particles g..g + 8 in lanes: [`particle`] lane by lane.
///
/// # Safety
/// g + 8 ≤ the chunk's length, the shapes checked by [`integrate_chunk`], and the CPU runs `L`.
#[inline(always)]
unsafe fn group<L: Lanes>(
    c: &IntegrateInputs<'_>,
    s: &mut ChunkState<'_>,
    g: usize,
) -> IntegrateStats {
    /// Offsets in f64 of eight consecutive 3-vectors.
    const STRIDE3: [i32; LANES] = [0, 3, 6, 9, 12, 15, 18, 21];
    let k0 = s.first + g;
    let lane_array = |a: &[f64]| -> [f64; LANES] { a[k0..k0 + LANES].try_into().expect("8 lanes") };
    let at = |a: &[V3], from: usize| a[from..from + LANES].as_ptr().cast::<f64>();
    let (mut free_v, mut free_w) = (0u8, 0u8);
    for (l, &flags) in c.fixed[k0..k0 + LANES].iter().enumerate() {
        free_v |= u8::from(flags & FIX_VELOCITY == 0) << l;
        free_w |= u8::from(flags & FIX_SPIN == 0) << l;
    }
    let dt = L::splat(c.dt);
    // SAFETY: each pointer starts eight whole 3-vectors inside its slice (the slicing above
    // checks the bounds).
    let (x, v, w, f, t, p0) = unsafe {
        (
            V3Lanes::<L>::gather(at(s.x, g), &STRIDE3),
            V3Lanes::<L>::gather(at(s.v, g), &STRIDE3),
            V3Lanes::<L>::gather(at(s.w, g), &STRIDE3),
            V3Lanes::<L>::gather(at(s.f, g), &STRIDE3),
            V3Lanes::<L>::gather(at(s.t, g), &STRIDE3),
            V3Lanes::<L>::gather(at(c.pos_at_build, k0), &STRIDE3),
        )
    };
    let im_dt = L::load(&lane_array(c.inv_mass)) * dt;
    let ii_dt = L::load(&lane_array(c.inv_inertia)) * dt;
    let v_new = V3Lanes::select(free_v, v + damped_lanes(f, v, c.alpha).scale(im_dt), v);
    let w_new = V3Lanes::select(free_w, w + damped_lanes(t, w, c.alpha).scale(ii_dt), w);
    let x_new = x + v_new.scale(dt);
    // SAFETY: as for the gathers; the chunk's arrays are borrowed mutably here.
    unsafe {
        x_new.scatter(s.x[g..g + LANES].as_mut_ptr().cast(), &STRIDE3, 0xff);
        v_new.scatter(s.v[g..g + LANES].as_mut_ptr().cast(), &STRIDE3, 0xff);
        w_new.scatter(s.w[g..g + LANES].as_mut_ptr().cast(), &STRIDE3, 0xff);
    }
    let mut total = [0.0; LANES];
    (sum_lanes(x_new) + sum_lanes(v_new) + sum_lanes(w_new)).store(&mut total);
    let mut disp2 = [0.0; LANES];
    (x_new - p0).norm_squared().store(&mut disp2);
    let r = L::load(&lane_array(c.radius));
    let too_fast = (L::splat(0.25) * r * r).lt(v_new.norm_squared() * L::splat(c.dt * c.dt));
    IntegrateStats {
        max_disp2: disp2.iter().fold(0.0, |m: f64, &d| m.max(d)),
        too_fast: too_fast != 0,
        finite: total.iter().all(|t| t.is_finite()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::lanes::Portable;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    struct Case {
        x: Vec<V3>,
        v: Vec<V3>,
        w: Vec<V3>,
        f: Vec<V3>,
        t: Vec<V3>,
        radius: Vec<f64>,
        inv_mass: Vec<f64>,
        inv_inertia: Vec<f64>,
        fixed: Vec<u8>,
        pos_at_build: Vec<V3>,
    }

    /// Particles covering the update's branches: free and fixed velocity and spin, components at
    /// rest (+0 and −0), a particle too fast for the step and one with a non-finite force.
    fn case(n: usize, seed: u64) -> Case {
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let v3 = |scale: f64, rng: &mut ChaCha8Rng| {
            V3::from_fn(|_, _| match rng.random_range(0..8u32) {
                0 => 0.0,
                1 => -0.0,
                _ => rng.random_range(-1.0..1.0) * scale,
            })
        };
        let mut c = Case {
            x: (0..n).map(|_| v3(1e-2, &mut rng)).collect(),
            v: (0..n).map(|_| v3(1e-2, &mut rng)).collect(),
            w: (0..n).map(|_| v3(10.0, &mut rng)).collect(),
            f: (0..n).map(|_| v3(1.0, &mut rng)).collect(),
            t: (0..n).map(|_| v3(1e-4, &mut rng)).collect(),
            radius: (0..n).map(|_| rng.random_range(4e-4..9e-4)).collect(),
            inv_mass: (0..n).map(|_| rng.random_range(1e5..1e6)).collect(),
            inv_inertia: (0..n).map(|_| rng.random_range(1e11..1e12)).collect(),
            fixed: (0..n).map(|_| rng.random_range(0..4u8)).collect(),
            pos_at_build: Vec::new(),
        };
        c.pos_at_build = c.x.iter().map(|x| x + v3(1e-5, &mut rng)).collect();
        c.v[13] = V3::new(1e4, 0.0, 0.0);
        c.fixed[13] = 0;
        c.f[21].y = f64::NAN;
        c.fixed[21] = 0;
        c
    }

    fn run(c: &mut Case, alpha: f64, lanes: Option<&str>) -> Vec<IntegrateStats> {
        let inputs = IntegrateInputs {
            dt: 1e-7,
            alpha,
            radius: &c.radius,
            inv_mass: &c.inv_mass,
            inv_inertia: &c.inv_inertia,
            fixed: &c.fixed,
            pos_at_build: &c.pos_at_build,
        };
        let n = c.x.len();
        let mut chunk = ChunkState {
            first: 0,
            x: &mut c.x,
            v: &mut c.v,
            w: &mut c.w,
            f: &c.f,
            t: &c.t,
        };
        let mut stats = Vec::new();
        for g in (0..n / LANES * LANES).step_by(LANES) {
            stats.push(match lanes {
                // SAFETY: g + 8 ≤ n, shapes as built; Portable runs on any CPU.
                Some("portable") => unsafe { group::<Portable>(&inputs, &mut chunk, g) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above; only called after the AVX-512F check.
                Some("avx512") => unsafe { group_avx512(&inputs, &mut chunk, g) },
                #[cfg(target_arch = "x86_64")]
                // SAFETY: as above; only called after the AVX2 check.
                Some("avx2") => unsafe { group_avx2(&inputs, &mut chunk, g) },
                Some(other) => panic!("no lanes named {other}"),
                _ => {
                    let mut s = IntegrateStats::NONE;
                    for l in g..g + LANES {
                        let (x, v, w) = (&mut chunk.x[l], &mut chunk.v[l], &mut chunk.w[l]);
                        s = s.merge(particle(&inputs, l, x, v, w, &chunk.f[l], &chunk.t[l]));
                    }
                    s
                }
            });
        }
        stats
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f")]
    unsafe fn group_avx512(
        c: &IntegrateInputs<'_>,
        s: &mut ChunkState<'_>,
        g: usize,
    ) -> IntegrateStats {
        // SAFETY: the caller's contract.
        unsafe { group::<crate::engine::lanes::Avx512>(c, s, g) }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    unsafe fn group_avx2(
        c: &IntegrateInputs<'_>,
        s: &mut ChunkState<'_>,
        g: usize,
    ) -> IntegrateStats {
        // SAFETY: the caller's contract.
        unsafe { group::<crate::engine::lanes::Avx2>(c, s, g) }
    }

    fn bits(c: &Case) -> Vec<u64> {
        [&c.x, &c.v, &c.w]
            .iter()
            .flat_map(|a| a.iter().flat_map(|p| p.iter().map(|x| x.to_bits())))
            .collect()
    }

    /// Eight particles in lanes give the scalar update's positions, velocities, spins and
    /// stability data bit for bit, with and without damping, over several steps.
    #[test]
    fn lane_update_equals_the_scalar_update_bit_for_bit() {
        let (here, missing) = BatchLanes::on_this_cpu();
        if let Some(m) = missing {
            eprintln!("{m}");
        }
        let kinds: Vec<&str> = here.into_iter().map(BatchLanes::name).collect();
        for alpha in [0.0, 0.7] {
            let mut scalar = case(64, 5);
            let expected: Vec<_> = (0..3).map(|_| run(&mut scalar, alpha, None)).collect();
            let flagged = expected[0].iter().filter(|s| s.too_fast).count();
            let broken = expected[0].iter().filter(|s| !s.finite).count();
            assert!(
                flagged >= 1 && broken >= 1,
                "{flagged} too fast, {broken} non-finite"
            );
            for &kind in &kinds {
                let mut lanes = case(64, 5);
                let got: Vec<_> = (0..3).map(|_| run(&mut lanes, alpha, Some(kind))).collect();
                assert_eq!(got, expected, "{kind} stats, alpha {alpha}");
                assert!(bits(&lanes) == bits(&scalar), "{kind} state, alpha {alpha}");
            }
        }
    }
}
