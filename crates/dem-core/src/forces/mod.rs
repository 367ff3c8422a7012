//! Forces beyond contacts and uniform gravity, each switched on by its own scene table:
//! `[self-gravity]` ([`self_gravity`]), `[bonds]` ([`bonds`]) and `[cohesion]` ([`cohesion`]).
//! A scene with none of them builds no [`Extra`] and pays nothing.

pub mod bonds;
pub mod cohesion;
pub mod self_gravity;

use crate::domain::Domain;
use crate::neighbor::NeighborList;
use crate::state::V3;
use bonds::{BondConfig, Bonds, Formation};
use cohesion::{Cohesion, CohesionConfig};
use self_gravity::{GravityConfig, SelfGravity};

/// The force modules a scene switches on.
#[derive(Clone, Copy, Debug, Default)]
pub struct ExtraConfig {
    /// `[self-gravity]`.
    pub gravity: Option<GravityConfig>,
    /// `[bonds]`.
    pub bonds: Option<BondConfig>,
    /// `[cohesion]`.
    pub cohesion: Option<CohesionConfig>,
}

impl ExtraConfig {
    /// True when some module is on.
    pub fn any(&self) -> bool {
        self.gravity.is_some() || self.bonds.is_some() || self.cohesion.is_some()
    }

    /// Extra reach the neighbour list needs beyond touching, m.
    pub fn range(&self) -> f64 {
        let bonds = self.bonds.map_or(0.0, |b| b.capture);
        self.cohesion.map_or(0.0, |c| c.range()).max(bonds)
    }
}

/// What the force modules read.
pub struct ExtraCtx<'a> {
    /// Positions.
    pub pos: &'a [V3],
    /// Velocities seen by dashpots.
    pub vel: &'a [V3],
    /// Angular velocities seen by dashpots.
    pub omega: &'a [V3],
    /// Velocities that moved the particles to `pos` (the leapfrog's half-step ones): springs
    /// stretch by these, so a spring's stretch matches the motion and elastic bonds dissipate
    /// nothing (stretching by the dashpot velocities would add a damping ratio of about
    /// omega dt / 4).
    pub vel_half: &'a [V3],
    /// Angular velocities, likewise.
    pub omega_half: &'a [V3],
    /// Radii.
    pub radius: &'a [f64],
    /// Masses.
    pub mass: &'a [f64],
    /// Removed particles.
    pub removed: &'a [bool],
    /// Box.
    pub domain: &'a Domain,
    /// Neighbour list (current).
    pub nl: &'a NeighborList,
    /// Step, s (0: evaluate only).
    pub dt: f64,
}

/// The switched-on force modules and their per-particle sums.
#[derive(Clone, Debug)]
pub struct Extra {
    /// Self-gravity.
    pub gravity: Option<SelfGravity>,
    /// Bonds.
    pub bonds: Option<Bonds>,
    /// Van der Waals / SJKR cohesion.
    pub cohesion: Option<Cohesion>,
    /// Force on each particle from the modules, N.
    pub force: Vec<V3>,
    /// Torque on each particle from the modules, N m.
    pub torque: Vec<V3>,
    started: bool,
}

impl Extra {
    /// The modules of `cfg` for n particles (`None` when none is on).
    pub fn new(cfg: &ExtraConfig, n: usize) -> Option<Self> {
        cfg.any().then(|| Extra {
            gravity: cfg.gravity.map(SelfGravity::new),
            bonds: cfg.bonds.map(|b| Bonds::new(b, n)),
            cohesion: cfg.cohesion.map(Cohesion::new),
            force: vec![V3::zeros(); n],
            torque: vec![V3::zeros(); n],
            started: false,
        })
    }

    /// Evaluates every module at the current state into `force` and `torque` (in a fixed order:
    /// self-gravity, bonds, cohesion). The first call forms the starting bonds.
    pub fn compute(&mut self, c: &ExtraCtx) {
        let n = c.pos.len();
        self.force.clear();
        self.force.resize(n, V3::zeros());
        self.torque.clear();
        self.torque.resize(n, V3::zeros());
        if let Some(g) = self.gravity.as_mut() {
            g.add_forces(c.pos, c.mass, c.removed, &mut self.force);
        }
        let first = !self.started;
        self.start(c);
        if let Some(b) = self.bonds.as_mut() {
            if !first && b.cfg.form == Formation::Contact {
                b.form(c);
            }
            b.add_forces(c, &mut self.force, &mut self.torque);
        }
        if let Some(k) = self.cohesion.as_mut() {
            k.add_forces(c.pos, c.radius, c.domain, c.nl, &mut self.force);
        }
    }

    /// Forms the starting bonds (once; `c.nl` must be built).
    pub fn start(&mut self, c: &ExtraCtx) {
        if self.started {
            return;
        }
        if let Some(b) = self.bonds.as_mut() {
            b.form(c);
        }
        self.started = true;
    }

    /// Self-gravity potential energy of the state of `c` (evaluated afresh), J.
    pub fn gravity_energy(&self, c: &ExtraCtx) -> f64 {
        self.gravity.as_ref().map_or(0.0, |g| g.energy_of(c.pos, c.mass, c.removed))
    }

    /// Energy stored in bonds and cohesive pairs at the state of `c`, J.
    pub fn binding_energy(&self, c: &ExtraCtx) -> f64 {
        let mut u = 0.0;
        if let Some(b) = &self.bonds {
            u += b.energy(c.pos, c.domain);
        }
        if let Some(k) = &self.cohesion {
            u += k.energy(c.pos, c.radius, c.domain, c.nl);
        }
        u
    }

    /// (intact, broken) bonds.
    pub fn bond_counts(&self) -> (u64, u64) {
        self.bonds.as_ref().map_or((0, 0), |b| (b.intact() as u64, b.broken))
    }
}
