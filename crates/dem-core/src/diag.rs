//! Diagnostics: energies, contact counts, overlaps, momenta. Sums run in a fixed order so they are
//! bit-identical for any thread count.

use crate::state::V3;
use crate::Simulation;

/// Wall-clock time spent in each stage of the step, accumulated over the run.
#[derive(Clone, Copy, Debug, Default)]
pub struct StageTimes {
    /// Half kick and drift (with the rebuild test), s.
    pub drift: f64,
    /// Neighbour-list rebuilds and history carry-over, s.
    pub neighbor: f64,
    /// Pair contact forces, s.
    pub pairs: f64,
    /// Walls, per-particle sums and the closing half kick, s.
    pub particles: f64,
    /// Force modules (self-gravity, bonds, cohesion), s.
    pub extra: f64,
}

impl StageTimes {
    /// Total, s.
    pub fn total(&self) -> f64 {
        self.drift + self.neighbor + self.pairs + self.particles + self.extra
    }
}

/// Observables of one frame (SI units).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Observables {
    /// Step count.
    pub step: u64,
    /// Simulated time, s.
    pub time: f64,
    /// sum 1/2 m v^2, J.
    pub kinetic: f64,
    /// sum 1/2 I w^2, J.
    pub rotational: f64,
    /// Gravitational energy: for uniform gravity sum -m g.r (zero at the origin), plus the
    /// self-gravity energy 1/2 sum m phi when `[self-gravity]` is on, J.
    pub potential: f64,
    /// Energy in contact springs (normal, tangential, rolling, twisting), bonds and cohesive
    /// pairs (van der Waals), J.
    pub elastic: f64,
    /// Number of contacts (pairs and walls).
    pub contacts: u64,
    /// Largest overlap, m.
    pub max_overlap: f64,
    /// Number of particles.
    pub particles: u64,
    /// Hard spheres: impacts so far (pairs and walls).
    pub collisions: u64,
    /// Hard spheres: impacts so far made elastic by the collapse rule.
    pub collapsed: u64,
    /// Intact bonds.
    pub bonds: u64,
    /// Bonds broken so far.
    pub broken_bonds: u64,
}

impl Observables {
    /// Kinetic + rotational + potential + elastic, J.
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.potential + self.elastic
    }
}

impl Simulation {
    /// Computes the observables of the current state.
    pub fn observe(&self) -> Observables {
        let p = &self.particles;
        let mut o = Observables { step: self.step_count, time: self.time, particles: p.active() as u64, ..Default::default() };
        for i in (0..p.len()).filter(|&i| !p.removed[i]) {
            o.kinetic += 0.5 * p.mass[i] * p.vel[i].norm_squared();
            o.rotational += 0.5 * p.inertia[i] * p.omega[i].norm_squared();
            o.potential -= p.mass[i] * self.gravity.dot(&p.pos[i]);
        }
        if let Some(h) = self.hard_counts() {
            o.collisions = h.pair + h.wall;
            o.collapsed = h.collapsed;
        }
        if let Some(x) = &self.extra {
            let c = self.extra_ctx();
            o.potential += x.gravity_energy(&c);
            o.elastic += x.binding_energy(&c);
            (o.bonds, o.broken_bonds) = x.bond_counts();
        }
        self.each_contact(&mut |c| {
            o.contacts += 1;
            o.elastic += c.energy;
            o.max_overlap = o.max_overlap.max(c.overlap);
        });
        o
    }

    /// Total linear momentum, kg m/s.
    pub fn linear_momentum(&self) -> V3 {
        let p = &self.particles;
        (0..p.len()).fold(V3::zeros(), |acc, i| acc + p.vel[i] * p.mass[i])
    }

    /// Total angular momentum about the origin (orbital + spin), kg m^2/s.
    pub fn angular_momentum(&self) -> V3 {
        let p = &self.particles;
        (0..p.len()).fold(V3::zeros(), |acc, i| acc + p.pos[i].cross(&(p.vel[i] * p.mass[i])) + p.omega[i] * p.inertia[i])
    }
}

/// Fraction of the largest mechanical energy by which the total may rise above its lowest value
/// before [`EnergyGuard`] stops the run. A stable leapfrog's energy error is bounded, of order
/// (omega dt)^2 / 10 of the mechanical energy (1e-4 at the automatic dt): 10% is far beyond it,
/// while an unstable integration grows geometrically and crosses it within a few steps.
pub const ENERGY_GROWTH_LIMIT: f64 = 0.1;

/// Watches the total energy frame by frame: in a scene where nothing feeds energy in, a total
/// that rises more than [`ENERGY_GROWTH_LIMIT`] of the largest kinetic + rotational + elastic
/// energy above its lowest value so far means an unstable run.
#[derive(Clone, Debug)]
pub struct EnergyGuard {
    enabled: bool,
    self_gravity: bool,
    e_min: f64,
    scale: f64,
}

impl EnergyGuard {
    /// A guard for `sim` (off when the scene has energy sources).
    pub fn new(sim: &Simulation) -> Self {
        let self_gravity = sim.extra.as_ref().is_some_and(|x| x.gravity.is_some());
        EnergyGuard { enabled: !sim.has_energy_sources(), self_gravity, e_min: f64::INFINITY, scale: 0.0 }
    }

    /// Checks one frame's observables.
    pub fn check(&mut self, sim: &Simulation, o: &Observables) -> Result<(), crate::StepError> {
        if !self.enabled {
            return Ok(());
        }
        let e = o.total();
        self.scale = self.scale.max(o.kinetic + o.rotational + o.elastic);
        // a tree's potential energy errs by ~1e-5 of itself (tests/self_gravity.rs): allow 100x
        let tree = if self.self_gravity { 1e-3 * o.potential.abs() } else { 0.0 };
        let growth = e - self.e_min;
        if e.is_finite() && self.e_min.is_finite() && growth > ENERGY_GROWTH_LIMIT * self.scale + tree && growth > 0.0 {
            return Err(crate::StepError::EnergyGrowth {
                growth,
                scale: self.scale,
                limit: ENERGY_GROWTH_LIMIT,
                step: sim.step_count,
                time: sim.time,
                dt: sim.dt,
                safe: 0.25 * sim.dt,
            });
        }
        self.e_min = self.e_min.min(e);
        Ok(())
    }
}
