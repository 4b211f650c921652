//! Walls: planar platens with prescribed velocity or a stress servo, and the lateral boundary of a
//! cylindrical specimen.
//!
//! **Lateral boundary choice: a rigid frictionless cylinder whose radius is servo-controlled.** This
//! is PFC's own triaxial set-up (the seed paper ran PFC3D 5.0), so it is the boundary against which
//! the paper's numbers were produced; it is deterministic, costs one distance per boundary particle,
//! and its radial stress is measured exactly as the sum of contact forces over 2πR·H. Its known
//! limitation: it imposes a uniform radial displacement (no bulging or localised shear band through
//! the sleeve), so post-peak softening is stiffer than with a flexible membrane. Documented in
//! docs/engine.md; a particle-membrane can be added as another [`WallShape`] later.
//!
//! Particle–wall contacts use the linear law with r = R_ball and L = R_ball
//! ([`crate::engine::assign::wall_contact`]). Geometry: plane with point p and unit normal m into the
//! specimen: gap = (x − p)·m − R; cylinder of radius Rc about the z-axis through (cx, cy):
//! gap = Rc − ρ − R with ρ the radial distance of the centre.
//!
//! Servo (PFC triaxial practice, Itasca "fishtank" servo): the wall speed is
//! v = G·(σ_target − σ_measured) towards the specimen, G = α·A/(Σkn·Δt) with α ∈ (0, 1] the
//! relaxation factor, A the loaded area and Σkn the summed normal stiffness of the wall's contacts;
//! |v| ≤ v_max. With no contacts the wall approaches at v_max.

use super::V3;
use super::laws::ContactState;
use serde::{Deserialize, Serialize};

/// Shape and position of a wall.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallShape {
    /// Infinite plane through `point` with unit `normal` pointing into the specimen.
    Plane {
        /// A point on the plane [m].
        point: V3,
        /// Unit normal into the specimen.
        normal: V3,
    },
    /// Cylinder with axis parallel to z through (`center_x`, `center_y`), particles inside.
    Cylinder {
        /// Axis x [m].
        center_x: f64,
        /// Axis y [m].
        center_y: f64,
        /// Radius [m].
        radius: f64,
    },
}

/// How a wall moves.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallMotion {
    /// At rest.
    Fixed,
    /// Plane: translation velocity [m/s]. Cylinder: only the component `x` is used, as the radial
    /// speed [m/s] (positive = expanding).
    Velocity(V3),
    /// Stress servo (see module docs).
    Servo {
        /// Target normal stress on the wall [Pa] (compression positive).
        target_stress_pa: f64,
        /// Relaxation factor α ∈ (0, 1].
        relaxation: f64,
        /// Speed limit [m/s].
        max_speed_m_s: f64,
    },
}

/// How the loaded area of a wall (for its stress) is obtained.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub enum WallArea {
    /// A fixed area [m²].
    Fixed(f64),
    /// π·Rc² of the cylinder wall with this index (platens of a cylindrical specimen).
    CylinderSection(usize),
    /// 2π·Rc·H of this cylinder, H the distance between the two plane walls with these indices.
    CylinderLateral {
        /// Bottom platen index.
        bottom: usize,
        /// Top platen index.
        top: usize,
    },
}

/// One wall contact candidate with its history.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct WallSlot {
    /// Particle index.
    pub particle: u32,
    /// History.
    pub state: ContactState,
}

/// A wall with its motion, candidates and measured load.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct Wall {
    /// Name used in outputs ("bottom", "top", "sleeve").
    pub name: String,
    /// Geometry.
    pub shape: WallShape,
    /// Motion law.
    pub motion: WallMotion,
    /// Area rule for the stress.
    pub area: WallArea,
    /// Candidate particles (within R + skin), sorted, with history.
    pub slots: Vec<WallSlot>,
    /// Total force exerted by the particles on the wall in the last step [N].
    pub force_on_wall: V3,
    /// Sum of contact normal forces [N].
    pub normal_force: f64,
    /// Sum of contact normal stiffnesses [N/m].
    pub stiffness: f64,
    /// Number of touching particles.
    pub contacts: usize,
    /// Current speed along the inward normal (plane) or radial speed (cylinder) [m/s].
    pub speed: f64,
    /// Loaded area in the last step [m²].
    pub current_area: f64,
    /// Accumulated movement since the last neighbour rebuild [m].
    pub(crate) moved_since_build: f64,
    /// Per-slot output of the last wall stage (scratch, rebuilt every step).
    #[serde(skip)]
    pub(crate) slot_out: Vec<WallSlotOutput>,
}

/// What the wall stage computed for one slot (scratch between its parallel and serial parts).
#[derive(Debug, Clone, Copy, Default)]
pub(crate) struct WallSlotOutput {
    /// Force on the wall [N] (the particle receives its negative).
    pub force_on_wall: V3,
    /// Torque on the particle [N·m].
    pub torque_on_particle: V3,
    /// Normal force [N].
    pub normal_force: f64,
    /// Normal stiffness [N/m].
    pub kn: f64,
    /// Whether the particle touches the wall.
    pub touching: bool,
}

impl Wall {
    /// A wall at rest with a fixed unit area.
    pub fn new(name: &str, shape: WallShape) -> Self {
        let shape = match shape {
            WallShape::Plane { point, normal } => WallShape::Plane {
                point,
                normal: normal.normalize(),
            },
            c => c,
        };
        Self {
            name: name.to_string(),
            shape,
            motion: WallMotion::Fixed,
            area: WallArea::Fixed(1.0),
            slots: Vec::new(),
            force_on_wall: V3::zeros(),
            normal_force: 0.0,
            stiffness: 0.0,
            contacts: 0,
            speed: 0.0,
            current_area: 1.0,
            moved_since_build: 0.0,
            slot_out: Vec::new(),
        }
    }

    /// Builder: set the motion.
    pub fn with_motion(mut self, m: WallMotion) -> Self {
        self.motion = m;
        self
    }

    /// Builder: set the area rule.
    pub fn with_area(mut self, a: WallArea) -> Self {
        self.area = a;
        self
    }

    /// Normal stress on the wall in the last step [Pa] (compression positive).
    pub fn stress(&self) -> f64 {
        if self.current_area > 0.0 {
            self.normal_force / self.current_area
        } else {
            0.0
        }
    }

    /// A slot-free copy of the wall for geometry queries while its slots are borrowed.
    pub fn clone_geometry(&self) -> WallGeometry {
        WallGeometry {
            shape: self.shape,
            motion: self.motion,
            speed: self.speed,
        }
    }

    /// Gap between particle surface and wall [m] (negative = overlap), contact normal from the
    /// particle to the wall, and the wall's velocity at the contact.
    #[inline]
    pub fn gap(&self, x: &V3, r: f64) -> (f64, V3, V3) {
        self.clone_geometry().gap(x, r)
    }
}

/// Geometry and motion of a wall, without its contact slots.
#[derive(Debug, Clone, Copy)]
pub struct WallGeometry {
    shape: WallShape,
    motion: WallMotion,
    speed: f64,
}

impl WallGeometry {
    /// See [`Wall::gap`].
    #[inline]
    pub fn gap(&self, x: &V3, r: f64) -> (f64, V3, V3) {
        match self.shape {
            WallShape::Plane { point, normal } => {
                let v = match self.motion {
                    WallMotion::Velocity(v) => v,
                    _ => normal * self.speed,
                };
                ((x - point).dot(&normal) - r, -normal, v)
            }
            WallShape::Cylinder {
                center_x,
                center_y,
                radius,
            } => {
                let d = V3::new(x[0] - center_x, x[1] - center_y, 0.0);
                let rho = d.norm();
                let e = if rho > 0.0 { d / rho } else { V3::x() };
                (radius - rho - r, e, e * self.speed)
            }
        }
    }
}

/// Loaded area of every wall from the current geometry ([`WallArea`]) [m²].
pub fn update_areas(walls: &mut [Wall]) {
    for k in 0..walls.len() {
        let shape = |i: usize| walls.get(i).map(|w| w.shape);
        let area = match walls[k].area {
            WallArea::Fixed(a) => a,
            WallArea::CylinderSection(c) => match shape(c) {
                Some(WallShape::Cylinder { radius, .. }) => std::f64::consts::PI * radius * radius,
                _ => 0.0,
            },
            WallArea::CylinderLateral { bottom, top } => {
                let r = match walls[k].shape {
                    WallShape::Cylinder { radius, .. } => radius,
                    _ => 0.0,
                };
                match (shape(bottom), shape(top)) {
                    (
                        Some(WallShape::Plane { point: a, normal }),
                        Some(WallShape::Plane { point: b, .. }),
                    ) => 2.0 * std::f64::consts::PI * r * (b - a).dot(&normal).abs(),
                    _ => 0.0,
                }
            }
        };
        walls[k].current_area = area;
    }
}

/// One step of wall motion: areas updated, then each wall moved by its prescribed velocity or
/// its servo speed (module docs) over Δt = `dt` [s].
pub fn move_walls(walls: &mut [Wall], dt: f64) {
    update_areas(walls);
    for w in walls.iter_mut() {
        let speed = match w.motion {
            WallMotion::Fixed => 0.0,
            WallMotion::Velocity(v) => match w.shape {
                WallShape::Plane { normal, .. } => v.dot(&normal),
                WallShape::Cylinder { .. } => v[0],
            },
            WallMotion::Servo {
                target_stress_pa,
                relaxation,
                max_speed_m_s,
            } => {
                let inward = if w.stiffness > 0.0 {
                    let gain = relaxation * w.current_area / (w.stiffness * dt);
                    (gain * (target_stress_pa - w.stress())).clamp(-max_speed_m_s, max_speed_m_s)
                } else {
                    max_speed_m_s
                };
                match w.shape {
                    WallShape::Plane { .. } => inward,
                    WallShape::Cylinder { .. } => -inward,
                }
            }
        };
        w.speed = speed;
        match &mut w.shape {
            WallShape::Plane { point, normal } => {
                let v = match w.motion {
                    WallMotion::Velocity(v) => v,
                    _ => *normal * speed,
                };
                *point += v * dt;
                w.moved_since_build += v.norm() * dt;
            }
            WallShape::Cylinder { radius, .. } => {
                *radius += speed * dt;
                w.moved_since_build += speed.abs() * dt;
            }
        }
    }
}
