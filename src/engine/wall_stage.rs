//! The wall stage: particle–wall contacts, in parallel over ranges of particles, with the forces
//! applied to the particles inside the parallel tasks and in a fixed order.
//!
//! Every wall keeps its contact slots sorted by particle, one slot per particle at most. The
//! particle index range is cut in halves recursively (fork–join); a range owns the slots of its
//! particles in every wall, so each task may add to its particles' resultants without races.
//! Inside a task the walls run in wall order, each over its slots in slot order, so particle p
//! receives F_p −= F_w and T_p += T_w from wall 0, then wall 1, … — the same order as a serial
//! loop over walls and slots, whatever the number of threads.
//!
//! Per slot: gap g = d − R (negative = overlap), unit normal n from the particle to the wall,
//! contact point at R − |g|/2 from the centre; the contact law (the same as for particle pairs,
//! with the wall as body j: infinite mass, velocity from its motion) gives F_w on the wall and T_w
//! on the particle, and the slot keeps its shear history. Each wall's load sums (force, normal
//! force, stiffness, contacts) are then taken serially in slot order from the slots' outputs.

use super::V3;
use super::assign;
use super::busy::{BusyClock, BusyStage};
use super::geom::PairGeom;
use super::laws::ContactLaw;
use super::params::Material;
use super::particles::Particles;
use super::walls::{Wall, WallGeometry, WallSlot, WallSlotOutput};

/// Most walls a simulation may have: the per-range wall slices live in fixed arrays, so the
/// fork–join allocates nothing.
pub const MAX_WALLS: usize = 8;

/// A range is not split when its walls have at most this many slots together.
const MIN_SLOTS_PER_TASK: usize = 256;

struct Inputs<'a> {
    position: &'a [V3],
    velocity: &'a [V3],
    angular_velocity: &'a [V3],
    radius: &'a [f64],
    material: &'a Material,
    law: ContactLaw,
    dt: f64,
    geometry: [Option<WallGeometry>; MAX_WALLS],
    busy: &'a BusyClock,
}

/// One range of particles with its share of every wall's slots.
struct WallRange<'a> {
    first: usize,
    force: &'a mut [V3],
    torque: &'a mut [V3],
    slots: [&'a mut [WallSlot]; MAX_WALLS],
    outs: [&'a mut [WallSlotOutput]; MAX_WALLS],
}

impl<'a> WallRange<'a> {
    fn slot_count(&self) -> usize {
        self.slots.iter().map(|s| s.len()).sum()
    }

    /// Split after `at` particles; each wall's slots (sorted by particle) split with them.
    fn split_at(self, at: usize) -> (Self, Self) {
        let boundary = (self.first + at) as u32;
        let (f0, f1) = self.force.split_at_mut(at);
        let (t0, t1) = self.torque.split_at_mut(at);
        let mut s0: [&'a mut [WallSlot]; MAX_WALLS] = Default::default();
        let mut s1: [&'a mut [WallSlot]; MAX_WALLS] = Default::default();
        let mut o0: [&'a mut [WallSlotOutput]; MAX_WALLS] = Default::default();
        let mut o1: [&'a mut [WallSlotOutput]; MAX_WALLS] = Default::default();
        for (w, (slots, outs)) in self.slots.into_iter().zip(self.outs).enumerate() {
            let cut = slots.partition_point(|s| s.particle < boundary);
            (s0[w], s1[w]) = slots.split_at_mut(cut);
            (o0[w], o1[w]) = outs.split_at_mut(cut);
        }
        let lower = Self {
            first: self.first,
            force: f0,
            torque: t0,
            slots: s0,
            outs: o0,
        };
        let upper = Self {
            first: self.first + at,
            force: f1,
            torque: t1,
            slots: s1,
            outs: o1,
        };
        (lower, upper)
    }
}

/// Run the wall stage (see the module docs). Panics with more than [`MAX_WALLS`] walls (the
/// simulation builder rejects them).
pub fn wall_stage(
    walls: &mut [Wall],
    particles: &mut Particles,
    material: &Material,
    law: ContactLaw,
    dt: f64,
    busy: &BusyClock,
) {
    assert!(walls.len() <= MAX_WALLS, "at most {MAX_WALLS} walls");
    let mut geometry = [None; MAX_WALLS];
    let mut slots: [&mut [WallSlot]; MAX_WALLS] = Default::default();
    let mut outs: [&mut [WallSlotOutput]; MAX_WALLS] = Default::default();
    for (k, w) in walls.iter_mut().enumerate() {
        geometry[k] = Some(w.clone_geometry());
        w.slot_out.resize(w.slots.len(), WallSlotOutput::default());
        slots[k] = w.slots.as_mut_slice();
        outs[k] = w.slot_out.as_mut_slice();
    }
    let p = particles;
    let inputs = Inputs {
        position: &p.position,
        velocity: &p.velocity,
        angular_velocity: &p.angular_velocity,
        radius: &p.radius,
        material,
        law,
        dt,
        geometry,
        busy,
    };
    let all = WallRange {
        first: 0,
        force: &mut p.force,
        torque: &mut p.torque,
        slots,
        outs,
    };
    split_run(&inputs, all);
    for w in walls.iter_mut() {
        let mut total = V3::zeros();
        let mut fn_sum = 0.0;
        let mut k_sum = 0.0;
        let mut contacts = 0;
        for out in w.slot_out.iter().filter(|o| o.touching) {
            total += out.force_on_wall;
            fn_sum += out.normal_force;
            k_sum += out.kn;
            contacts += 1;
        }
        w.force_on_wall = total;
        w.normal_force = fn_sum;
        w.stiffness = k_sum;
        w.contacts = contacts;
    }
}

fn split_run(inputs: &Inputs, range: WallRange) {
    let n = range.force.len();
    if n < 2 || range.slot_count() <= MIN_SLOTS_PER_TASK {
        return inputs
            .busy
            .time(BusyStage::Walls, || run_range(inputs, range));
    }
    let (a, b) = range.split_at(n / 2);
    rayon::join(|| split_run(inputs, a), || split_run(inputs, b));
}

fn run_range(inputs: &Inputs, r: WallRange) {
    let walls = inputs.geometry.iter().zip(r.slots).zip(r.outs);
    for ((geometry, slots), outs) in walls {
        let Some(geometry) = geometry else { break };
        for (slot, out) in slots.iter_mut().zip(outs.iter_mut()) {
            let k = slot.particle as usize;
            *out = wall_contact(inputs, geometry, k, slot);
            if out.touching {
                r.force[k - r.first] -= out.force_on_wall;
                r.torque[k - r.first] += out.torque_on_particle;
            }
        }
    }
}

/// The contact of particle `i` with one wall; resets the history when they separate.
#[inline]
fn wall_contact(
    inputs: &Inputs,
    geometry: &WallGeometry,
    i: usize,
    slot: &mut WallSlot,
) -> WallSlotOutput {
    let r = inputs.radius[i];
    let (gap, n, v_wall) = geometry.gap(&inputs.position[i], r);
    if gap >= 0.0 {
        if slot.state.touching {
            slot.state = Default::default();
        }
        return WallSlotOutput::default();
    }
    let overlap = -gap;
    let arm_i = r - 0.5 * overlap;
    let w = inputs.angular_velocity[i];
    let g = PairGeom {
        normal: n,
        distance: r + gap,
        overlap,
        arm_i,
        arm_j: 0.0,
        relative_velocity: v_wall - (inputs.velocity[i] + w.cross(&(n * arm_i))),
        relative_angular_velocity: -w,
        mean_spin_about_normal: 0.5 * w.dot(&n),
    };
    let cp = assign::wall_contact(inputs.material, r);
    let f = inputs.law.wall_force(&g, &cp, inputs.dt, &mut slot.state);
    WallSlotOutput {
        force_on_wall: f.force_on_j,
        torque_on_particle: f.torque_on_i,
        normal_force: slot.state.normal_force,
        kn: cp.kn,
        touching: true,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::engine::walls::WallShape;

    /// 12³ spheres of 1 mm radius on a 2 mm grid in the corner of three slightly tilted planes;
    /// the spheres of the first layer overlap a plane by 0.1–0.6 mm (those along the edges touch
    /// two or three), and the second layer, 1.4–1.9 mm away, holds candidates that do not touch. Seeded velocities and spins give shear forces and
    /// torques.
    fn corner_case() -> (Vec<Wall>, Particles) {
        let r = 1e-3;
        let mut x = Vec::new();
        for i in 0..12 {
            for j in 0..12 {
                for k in 0..12 {
                    let c = |n: i32| 0.9e-3 + 2e-3 * n as f64;
                    x.push(V3::new(c(i), c(j), c(k)));
                }
            }
        }
        let mut p = Particles::new(&x, &vec![r; x.len()], 2650.0);
        let mut seed = 12345u64;
        let mut rnd = || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 53) as f64 - 0.5
        };
        for k in 0..p.len() {
            p.velocity[k] = V3::new(rnd(), rnd(), rnd()) * 5.0;
            p.angular_velocity[k] = V3::new(rnd(), rnd(), rnd()) * 5e3;
            p.force[k] = V3::new(rnd(), rnd(), rnd()) * 300.0;
            p.torque[k] = V3::new(rnd(), rnd(), rnd()) * 0.3;
        }
        let mut walls = Vec::new();
        // Tilted planes, so that every wall pushes along every axis and the order in which a
        // corner sphere receives its walls' forces shows in the rounding.
        for normal in [
            V3::new(1.0, 0.02, 0.01),
            V3::new(0.015, 1.0, 0.02),
            V3::new(0.01, 0.025, 1.0),
        ] {
            let mut w = Wall::new(
                "plane",
                WallShape::Plane {
                    point: normal.normalize() * 0.5e-3,
                    normal,
                },
            );
            for (k, xk) in x.iter().enumerate() {
                if w.gap(xk, r).0 < 2.5e-3 {
                    w.slots.push(WallSlot {
                        particle: k as u32,
                        state: Default::default(),
                    });
                }
            }
            walls.push(w);
        }
        (walls, p)
    }

    /// Regression for the range-parallel wall stage: forces, torques, slot histories and wall
    /// sums are bit-identical to a serial loop over walls and slots, on one and two threads, and
    /// over several steps (so shear histories carry over).
    #[test]
    fn wall_stage_matches_the_serial_wall_loop_bit_for_bit() {
        let material = Material::reference();
        let law = ContactLaw::LINEAR;
        let dt = 1e-7;
        let (walls0, p0) = corner_case();
        assert!(walls0.iter().map(|w| w.slots.len()).sum::<usize>() > 2 * MIN_SLOTS_PER_TASK);
        // Serial reference.
        let (mut ref_walls, mut ref_p) = (walls0.clone(), p0.clone());
        let busy = BusyClock::default();
        for _ in 0..3 {
            let inputs = Inputs {
                position: &ref_p.position,
                velocity: &ref_p.velocity,
                angular_velocity: &ref_p.angular_velocity,
                radius: &ref_p.radius,
                material: &material,
                law,
                dt,
                geometry: [None; MAX_WALLS],
                busy: &busy,
            };
            let (mut f, mut t) = (ref_p.force.clone(), ref_p.torque.clone());
            let mut sums = Vec::new();
            for w in &mut ref_walls {
                let g = w.clone_geometry();
                let (mut total, mut normal, mut touching) = (V3::zeros(), 0.0, 0);
                for slot in &mut w.slots {
                    let k = slot.particle as usize;
                    let out = wall_contact(&inputs, &g, k, slot);
                    if out.touching {
                        f[k] -= out.force_on_wall;
                        t[k] += out.torque_on_particle;
                        total += out.force_on_wall;
                        normal += out.normal_force;
                        touching += 1;
                    }
                }
                sums.push((total, normal, touching));
            }
            for (w, (total, normal, touching)) in ref_walls.iter_mut().zip(sums) {
                (w.force_on_wall, w.normal_force, w.contacts) = (total, normal, touching);
            }
            (ref_p.force, ref_p.torque) = (f, t);
        }
        assert!(
            ref_walls
                .iter()
                .all(|w| w.contacts > 50 && w.contacts < w.slots.len())
        );
        let touching_two = (0..ref_p.len())
            .filter(|&k| {
                let walls_touched = ref_walls.iter().filter(|w| {
                    w.slots
                        .iter()
                        .any(|s| s.particle as usize == k && s.state.touching)
                });
                walls_touched.count() >= 2
            })
            .count();
        assert!(touching_two > 10, "{touching_two} spheres touch two walls");
        for threads in [1, 2] {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            let (mut walls, mut p) = (walls0.clone(), p0.clone());
            pool.install(|| {
                for _ in 0..3 {
                    wall_stage(
                        &mut walls,
                        &mut p,
                        &material,
                        law,
                        dt,
                        &BusyClock::default(),
                    );
                }
            });
            // `assert!` rather than `assert_eq!`: a failure should not print 1,728 vectors.
            assert!(p.force == ref_p.force, "{threads} thread(s): forces differ");
            assert!(
                p.torque == ref_p.torque,
                "{threads} thread(s): torques differ"
            );
            for (w, rw) in walls.iter().zip(&ref_walls) {
                assert!(
                    w.slots == rw.slots,
                    "{threads} thread(s): slot histories differ"
                );
                assert_eq!(w.force_on_wall, rw.force_on_wall);
                assert_eq!(w.normal_force, rw.normal_force);
                assert_eq!(w.contacts, rw.contacts);
            }
        }
    }
}
