//! Assembling a [`Simulation`]: particles, walls, the bond rule, the contact law and physical
//! effects ([`crate::engine::effect`]). [`SimulationBuilder::build`] applies the effects' material
//! and contact-law hooks, checks the inputs, installs the bonds stress-free (each through the
//! effects' bond hook), finds the contacts and chooses the time step.

use super::{Simulation, StageTimers, new_pool};
use crate::engine::V3;
use crate::engine::assign;
use crate::engine::bonds::{Bond, BondStore};
use crate::engine::contact_batch::ContactKernel;
use crate::engine::contacts::ContactStore;
use crate::engine::effect::{BondSite, EffectHooks, EffectList};
use crate::engine::grid::NeighborGrid;
use crate::engine::laws::{BondState, ContactLaw};
use crate::engine::params::{EngineParams, Material};
use crate::engine::particles::Particles;
use crate::engine::wall_stage;
use crate::engine::walls::{self, Wall};
use crate::error::{Error, Result};

/// Which particle pairs receive a parallel bond at installation.
#[derive(Debug, Clone, PartialEq)]
pub enum BondRule {
    /// No bonds (granular material).
    None,
    /// Pairs whose surface gap d − (R1+R2) is at most this [m] (PFC `bond gap`).
    GapTolerance(f64),
    /// Pairs with centre distance below factor·(R1+R2) (YADE `interactionDetectionFactor` rule).
    DistanceFactor(f64),
    /// Exactly these pairs (i < j).
    Pairs(Vec<(u32, u32)>),
}

/// Assembles a [`Simulation`].
#[derive(Debug, Clone)]
pub struct SimulationBuilder {
    material: Material,
    params: EngineParams,
    positions: Vec<V3>,
    radii: Vec<f64>,
    walls: Vec<Wall>,
    bond_rule: BondRule,
    contact_law: ContactLaw,
    effects: EffectList,
}

impl SimulationBuilder {
    /// Start from particle centres and radii [m].
    pub fn new(
        material: Material,
        params: EngineParams,
        positions: Vec<V3>,
        radii: Vec<f64>,
    ) -> Self {
        Self {
            material,
            params,
            positions,
            radii,
            walls: Vec::new(),
            bond_rule: BondRule::None,
            contact_law: ContactLaw::LINEAR,
            effects: EffectList::default(),
        }
    }

    /// Add walls.
    pub fn walls(mut self, walls: Vec<Wall>) -> Self {
        self.walls = walls;
        self
    }

    /// Choose which pairs are bonded.
    pub fn bonds(mut self, rule: BondRule) -> Self {
        self.bond_rule = rule;
        self
    }

    /// Choose the contact law.
    pub fn contact_law(mut self, law: ContactLaw) -> Self {
        self.contact_law = law;
        self
    }

    /// Switch on physical effects ([`crate::engine::effect`]): their material, contact-law and
    /// bond hooks are applied, in list order, in [`SimulationBuilder::build`].
    pub fn effects<E>(mut self, effects: &[E]) -> Self
    where
        E: EffectHooks + Clone + std::fmt::Debug + Send + Sync + 'static,
    {
        self.effects = EffectList::new(effects);
        self
    }

    /// Build: install bonds (stress-free), find contacts, choose the time step.
    pub fn build(mut self) -> Result<Simulation> {
        self.effects.validate()?;
        self.material = self.effects.material(&self.material);
        self.contact_law = self.effects.contact_law(self.contact_law);
        self.check_particles()?;
        let n = self.positions.len();
        let particles = Particles::new(&self.positions, &self.radii, self.material.density);
        let mut grid = NeighborGrid::default();
        let bond_pairs = self.bond_pairs(&mut grid)?;
        let bonds = self.install_bonds(&bond_pairs)?;
        let pool = new_pool(self.params.threads)?;
        let skin =
            self.params.verlet_skin_fraction * particles.mean_radius().max(f64::MIN_POSITIVE);
        let sim = Simulation {
            material: self.material,
            params: self.params,
            bonds: BondStore::new(bonds, n),
            particles,
            contacts: ContactStore::default(),
            walls: self.walls,
            contact_law: self.contact_law,
            dt: 0.0,
            time: 0.0,
            step_count: 0,
            breaks: Vec::new(),
            timers: StageTimers::default(),
            critical_dt: 0.0,
            max_mass_scale: 1.0,
            grid,
            pairs_scratch: Vec::new(),
            pos_at_build: Vec::new(),
            max_disp_since_build: 0.0,
            skin,
            pool,
            contact_kernel: ContactKernel::Auto,
            batch_lanes: ContactKernel::Auto.resolve().unwrap_or(None),
            busy: Default::default(),
        };
        sim.start()
    }

    /// Radii and positions finite, radii > 0, one radius per position; walls and particle count
    /// within the supported limits.
    fn check_particles(&self) -> Result<()> {
        let n = self.positions.len();
        if self.radii.len() != n {
            return Err(Error::Setup(format!(
                "{} positions but {} radii",
                n,
                self.radii.len()
            )));
        }
        for (p, (&r, x)) in self.radii.iter().zip(&self.positions).enumerate() {
            if !(r.is_finite() && r > 0.0 && x.iter().all(|c| c.is_finite())) {
                return Err(Error::Setup(format!(
                    "particle {p}: radius {r} m and position {x:?} must be finite, radius > 0"
                )));
            }
        }
        if self.walls.len() > wall_stage::MAX_WALLS {
            return Err(Error::Setup(format!(
                "{} walls: at most {} are supported",
                self.walls.len(),
                wall_stage::MAX_WALLS
            )));
        }
        if n > u32::MAX as usize / 2 {
            return Err(Error::Setup(format!(
                "{n} particles is more than supported"
            )));
        }
        Ok(())
    }

    /// The pairs the bond rule bonds, sorted by (i, j) (the grid is the one the simulation then
    /// keeps).
    fn bond_pairs(&self, grid: &mut NeighborGrid) -> Result<Vec<(u32, u32)>> {
        let n = self.positions.len();
        let r_max = self.radii.iter().cloned().fold(0.0, f64::max);
        let mut pairs = Vec::new();
        let bond_pairs: Vec<(u32, u32)> = match &self.bond_rule {
            BondRule::None => Vec::new(),
            BondRule::GapTolerance(g) => {
                if !(g.is_finite() && *g >= 0.0) {
                    return Err(crate::error::invalid("bond_gap_m", g, "a finite gap >= 0"));
                }
                grid.find_pairs(&self.positions, &self.radii, *g, &mut pairs);
                pairs
                    .iter()
                    .copied()
                    .filter(|&(i, j)| {
                        let (i, j) = (i as usize, j as usize);
                        (self.positions[j] - self.positions[i]).norm()
                            - self.radii[i]
                            - self.radii[j]
                            <= *g
                    })
                    .collect()
            }
            BondRule::DistanceFactor(f) => {
                if !(f.is_finite() && *f >= 1.0) {
                    return Err(crate::error::invalid(
                        "bond_distance_factor",
                        f,
                        "a finite factor >= 1",
                    ));
                }
                grid.find_pairs(
                    &self.positions,
                    &self.radii,
                    (f - 1.0) * 2.0 * r_max,
                    &mut pairs,
                );
                pairs
                    .iter()
                    .copied()
                    .filter(|&(i, j)| {
                        let (i, j) = (i as usize, j as usize);
                        (self.positions[j] - self.positions[i]).norm()
                            < f * (self.radii[i] + self.radii[j])
                    })
                    .collect()
            }
            BondRule::Pairs(p) => {
                for &(i, j) in p {
                    if i >= j || j as usize >= n {
                        return Err(Error::Setup(format!(
                            "bond pair ({i}, {j}) must satisfy i < j < {n}"
                        )));
                    }
                }
                // The store keeps bonds sorted by (i, j); ids follow that order.
                let mut sorted = p.clone();
                sorted.sort_unstable();
                sorted.dedup();
                sorted
            }
        };
        Ok(bond_pairs)
    }

    /// One stress-free bond per pair, its parameters from the material and the effects' bond hook
    /// (which may leave a pair unbonded); ids follow the pair order.
    fn install_bonds(&self, bond_pairs: &[(u32, u32)]) -> Result<Vec<Bond>> {
        let mut bonds = Vec::with_capacity(bond_pairs.len());
        for &(i, j) in bond_pairs {
            let (iu, ju) = (i as usize, j as usize);
            let delta = self.positions[ju] - self.positions[iu];
            let d = delta.norm();
            if d == 0.0 {
                return Err(Error::Setup(format!(
                    "particles {i} and {j} share a centre"
                )));
            }
            let site = BondSite {
                i,
                j,
                position_i: self.positions[iu],
                position_j: self.positions[ju],
                radius_i: self.radii[iu],
                radius_j: self.radii[ju],
            };
            let base = assign::parallel_bond(&self.material, self.radii[iu], self.radii[ju]);
            let Some(params) = self.effects.assign_bond(&site, base) else {
                continue;
            };
            bonds.push(Bond {
                id: bonds.len() as u32,
                i,
                j,
                params,
                state: BondState::new(delta / d, d),
                broken: false,
                break_mode: None,
                pending_record: false,
            });
        }
        Ok(bonds)
    }
}

impl Simulation {
    /// First neighbour search and time step of a new simulation: contacts that already overlap
    /// count in the first estimate; their history then starts from zero.
    fn start(mut self) -> Result<Self> {
        walls::update_areas(&mut self.walls);
        self.rebuild();
        // Count contacts that already overlap so the first estimate sees them.
        let contacts = &mut self.contacts;
        for (s, &[i, j]) in contacts.slots.iter_mut().zip(&contacts.pairs) {
            let (i, j) = (i as usize, j as usize);
            let d = (self.particles.position[j] - self.particles.position[i]).norm();
            s.state.touching = d < self.particles.radius[i] + self.particles.radius[j];
        }
        self.choose_timestep()?;
        for s in &mut self.contacts.slots {
            s.state = Default::default();
        }
        Ok(self)
    }
}
