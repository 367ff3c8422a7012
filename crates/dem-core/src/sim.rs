//! [`Simulation`]: the state, the chosen kernel and scratch buffers; `step()`.

use crate::contact::{build_kernel, ContactRecord, Finish, FinishCtx, FinishOut, FinishState, ForceCtx, StepKernel};
use crate::diag::StageTimes;
use crate::domain::Domain;
use crate::forces::self_gravity::morton;
use crate::forces::{Extra, ExtraCtx};
use crate::hard::hybrid::Hybrid;
use crate::hard::{HardCounts, HardState, World};
use crate::insert::Inserter;
use crate::integrate::ss;
use crate::material::{Material, NormalLaw, PairTable};
use crate::neighbor::NeighborList;
use crate::scene::Integrator;
use crate::scene::{DampingVelocity, Scene};
use crate::state::{Particles, V3};
use crate::walls::{rotate, Wall, WallMode};
use std::time::Instant;

/// A runtime failure, naming the particle, step and time.
#[derive(Debug, Clone, thiserror::Error)]
pub enum StepError {
    /// Position, velocity or spin became NaN or infinite.
    #[error("particle {id}: non-finite state at step {step} (t = {time:.6e} s); the time step {dt:.3e} s is too large for the contact stiffness (try {safe:.3e} s or less) or the input is invalid")]
    NonFinite {
        /// Particle id.
        id: u64,
        /// Step.
        step: u64,
        /// Time, s.
        time: f64,
        /// The time step, s.
        dt: f64,
        /// A time step to try instead, s.
        safe: f64,
    },
    /// A contact far deeper than a soft-sphere contact can be: the integration is unstable (or the
    /// impacts are faster than the stiffness was chosen for).
    #[error("particles {id} and {partner} overlap by {fraction:.2} of the smaller radius at step {step} (t = {time:.6e} s), beyond the limit of {limit}: {advice}")]
    Overlap {
        /// Particle id.
        id: u64,
        /// Partner particle id, or the wall's name.
        partner: String,
        /// Overlap / smaller radius.
        fraction: f64,
        /// The limit.
        limit: f64,
        /// Step.
        step: u64,
        /// Time, s.
        time: f64,
        /// The time step, s.
        dt: f64,
        /// A time step to try instead, s.
        safe: f64,
        /// What to change: the time step, or (a resolved contact) the stiffness.
        advice: String,
    },
    /// The total energy grew although nothing in the scene feeds energy in: the integration is
    /// unstable.
    #[error("the total energy grew by {growth:.3e} J at step {step} (t = {time:.6e} s), more than {limit} of the largest mechanical energy so far ({scale:.3e} J), with nothing in the scene to feed it: the run is unstable; use a time step of {safe:.3e} s or less (now {dt:.3e} s)")]
    EnergyGrowth {
        /// Growth above the lowest total energy so far, J.
        growth: f64,
        /// Largest kinetic + rotational + elastic energy so far, J.
        scale: f64,
        /// The limit, as a fraction of `scale`.
        limit: f64,
        /// Step.
        step: u64,
        /// Time, s.
        time: f64,
        /// The time step, s.
        dt: f64,
        /// A time step to try instead, s.
        safe: f64,
    },
    /// The hard-sphere collapse guard: too many impacts in one step.
    #[error("more than {cap} impacts in step {step} (t = {time:.6e} s), the last between particle {id} and {partner}: inelastic collapse or a jammed packing; raise `simulation.collapse-speed` (impacts slower than it are elastic), use the soft-sphere integrator for dense packings, or raise `simulation.max-collisions-per-step`")]
    TooManyCollisions {
        /// Step.
        step: u64,
        /// Time, s.
        time: f64,
        /// The cap.
        cap: u64,
        /// Particle id.
        id: u64,
        /// The other party.
        partner: String,
    },
}

/// Largest overlap, as a fraction of the smaller radius, a soft-sphere run accepts before it
/// stops as unstable ([`Simulation::check_overlaps`]). Contacts resolved at the automatic dt stay
/// near 1% at the scene's reference impact speed.
pub const OVERLAP_LIMIT: f64 = 0.5;

/// The other side of a contact: a particle or a wall (by index).
#[derive(Clone, Copy, Debug)]
enum Partner {
    Particle(usize),
    Wall(usize),
}

/// A particle stuck to a wall: its position in the wall's frame.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Stuck {
    pub(crate) wall: usize,
    /// Offset from the wall origin, rotated back to the wall's angle zero.
    pub(crate) local: V3,
}

impl Stuck {
    /// Particle at x stuck to wall `w` (the wall `wall`, with its origin `origin`) at time t.
    pub(crate) fn at(w: usize, wall: &Wall, origin: V3, t: f64, x: V3) -> Self {
        Stuck { wall: w, local: rotate(&(x - origin), &wall.orient, -wall.angle_at(t)) }
    }

    /// Particle i of `n` stuck as `s` in `stuck`, which holds no record (is empty) until the first
    /// particle sticks: most scenes have no sticky wall, and a record is 40 bytes a particle.
    pub(crate) fn put(stuck: &mut Vec<Option<Stuck>>, n: usize, i: usize, s: Stuck) {
        if stuck.len() != n {
            stuck.resize(n, None);
        }
        stuck[i] = Some(s);
    }

    /// Particle i's record in `stuck` ([`Stuck::put`]), if it is stuck.
    pub(crate) fn of(stuck: &[Option<Stuck>], i: usize) -> Option<Stuck> {
        stuck.get(i).copied().flatten()
    }
}

/// A running simulation (soft-sphere, or hard-sphere when the scene says `integrator = "hard"`).
pub struct Simulation {
    /// Particle state.
    pub particles: Particles,
    /// Walls.
    pub walls: Vec<Wall>,
    /// Box.
    pub domain: Domain,
    /// Materials.
    pub materials: Vec<Material>,
    /// Pair parameters.
    pub table: PairTable,
    /// Uniform gravity, m/s^2.
    pub gravity: V3,
    /// Time step, s.
    pub dt: f64,
    /// Simulated time, s.
    pub time: f64,
    /// Steps taken.
    pub step_count: u64,
    /// Velocities seen by the dashpots.
    pub damping_velocity: DampingVelocity,
    nl: NeighborList,
    kernel: Box<dyn StepKernel>,
    vel_pred: Vec<V3>,
    omega_pred: Vec<V3>,
    v_max: f64,
    forces_ready: bool,
    /// Time spent per stage.
    pub times: StageTimes,
    /// True when some wall sticks or removes particles.
    special_walls: bool,
    /// Removed particles at the last neighbour build (the list leaves them out). A removal does
    /// not rebuild the list: until the next build the pair pass skips the pairs of particles
    /// removed since ([`ForceCtx::inert`]); a hopper removes a grain every few steps.
    removed_at_build: usize,
    /// Particles the integrator leaves alone (stuck or removed).
    pub(crate) frozen: Vec<bool>,
    pub(crate) stuck: Vec<Option<Stuck>>,
    pub(crate) stuck_list: Vec<usize>,
    /// Worker pool for callers outside any rayon pool (tests, Python), built on first use.
    pool: Option<std::sync::Arc<rayon::ThreadPool>>,
    /// The threads of the step's two passes, as many as the pool's ([`crate::team`]).
    team: crate::team::Team,
    /// The hard-sphere integrator's state (`None` for soft-sphere and hybrid runs).
    hard: Option<Box<HardState>>,
    /// The hybrid integrator's event-driven drift (`None` unless `integrator = "hybrid"`).
    hybrid: Option<Box<HardState>>,
    /// Self-gravity, bonds and cohesion (`None` when the scene uses none of them).
    pub extra: Option<Box<Extra>>,
    /// Particle insertion (`None` without `[[insert]]` blocks).
    pub inserter: Option<Inserter>,
    /// Renumber in Hilbert order at steps that are multiples of this (`simulation.sort-every`; 0:
    /// never).
    sort_every: u64,
    /// The skin is chosen at each build for the speeds of the moment
    /// ([`NeighborList::cheapest_skin`]): soft spheres in an open box with no force modules and
    /// no `simulation.skin` given. The list only decides which pairs are tested, so no result
    /// depends on it.
    auto_skin: bool,
    /// Renumberings so far (each way).
    renumberings: u64,
    /// The particles' order at the last renumbering into Hilbert order (at a step that is a
    /// multiple of `sort_every`): slot k held particle `order[k]`. Each call of `steps` starts
    /// by putting them back in it, so the numbering of every step, and with it every bit, does
    /// not depend on how a run is cut into calls. Kept in checkpoints.
    pub(crate) order: Option<Vec<u32>>,
    /// The hybrid's sub-stepped region of the current step (empty outside it).
    sub: SubRegion,
}

/// The particles a hybrid step sub-steps ([`crate::hard::hybrid`], "Sub-steps"), found afresh
/// at every step from the state at its start.
#[derive(Default)]
struct SubRegion {
    /// Whether each particle is sub-stepped.
    mask: Vec<bool>,
    /// The sub-stepped particles.
    active: Vec<u32>,
    /// Owner, partner and list entry of every pair with a sub-stepped member.
    entries: Vec<[u32; 3]>,
    /// The other members of those pairs.
    partners: Vec<u32>,
    /// The sub-step, s (0 while no step is being sub-stepped).
    delta: f64,
    /// The fastest relative speed of the region's pairs and walls, m/s (the reach of its
    /// sub-steps' contact search).
    speed: f64,
}

impl SubRegion {
    fn ctx(&self) -> Option<(&[bool], f64)> {
        (self.delta > 0.0).then_some((&self.mask[..], self.delta))
    }
}

/// Deepest overlap, as a fraction of the smaller radius, that a fast approach may reach as a
/// sub-stepped soft contact ([`Simulation::fast_region`]): beyond it the springs are too soft for
/// the impact and it stays an impulse (a quarter radius, the overlap advice's bound).
const SOFT_REACH: f64 = 0.25;

/// Most sub-steps a hybrid step takes ([`Simulation::fast_region`]).
const MAX_SUBSTEPS: usize = 64;

/// Fewest particles for renumbering: below two force blocks every pair is summed within one
/// block and the state fits in cache anyway.
const SORT_MIN_PARTICLES: usize = 2048;

/// Reorders `v` so that slot k holds what slot `perm[k]` held, in its own allocation: the
/// particle arrays are never reallocated once a scene is built (the Python module's live views
/// point into them).
fn permute<T: Copy>(v: &mut [T], perm: &[u32]) {
    if v.len() == perm.len() {
        let moved: Vec<T> = perm.iter().map(|&i| v[i as usize]).collect();
        v.copy_from_slice(&moved);
    }
}

impl Simulation {
    /// Builds the simulation of a validated scene, choosing the contact kernel once.
    pub fn new(scene: &Scene) -> Self {
        Self::with_particles(scene, scene.particles.clone())
    }

    /// [`Self::new`], leaving the scene without its particles: for a caller that keeps the scene
    /// for its text, file and settings while the run goes on (its copy, with the room its vectors
    /// grew into, was a quarter of a kilobyte a particle held to the run's end). The simulation
    /// still copies them: running on the scene's own vectors, grown by pushes, made the particle
    /// pass 6-7% slower (segment C, one thread, twelve runs in turn).
    pub fn from_scene(scene: &mut Scene) -> Self {
        let particles = std::mem::take(&mut scene.particles);
        Self::with_particles(scene, particles.clone())
    }

    /// The simulation of `scene` with its particles `particles`.
    fn with_particles(scene: &Scene, particles: Particles) -> Self {
        let mut kernel =
            build_kernel(scene.materials[0].normal, scene.uses_friction.then_some(scene.overflow), scene.uses_rolling, scene.uses_twisting);
        let table = PairTable::new(&scene.materials, &scene.overrides).with_walls(&scene.materials, &scene.walls);
        let rule = Hybrid::new(scene.materials[0].normal, scene.hybrid_overlap, scene.hybrid_substeps, &table, &particles);
        if scene.integrator == Integrator::Hybrid {
            kernel.set_hybrid(rule);
        }
        let n = particles.len();
        let frozen = particles.removed.clone();
        let mut sim = Simulation {
            particles,
            walls: scene.walls.clone(),
            domain: scene.domain.clone(),
            materials: scene.materials.clone(),
            table,
            gravity: scene.gravity,
            dt: scene.dt,
            time: 0.0,
            step_count: 0,
            damping_velocity: scene.damping_velocity,
            // the hybrid's fast region reads the reverse index
            nl: NeighborList::with_range(scene.skin, scene.extra.range()).with_reverse(scene.integrator == Integrator::Hybrid),
            kernel,
            vel_pred: vec![V3::zeros(); n],
            omega_pred: vec![V3::zeros(); n],
            v_max: 0.0,
            forces_ready: false,
            times: StageTimes::default(),
            special_walls: scene.walls.iter().any(|w| w.mode() != WallMode::Contact) || !scene.glued.is_empty(),
            removed_at_build: usize::MAX,
            frozen,
            stuck: vec![],
            stuck_list: vec![],
            pool: None,
            team: crate::team::Team::new(1),
            hard: (scene.integrator == Integrator::Hard).then(|| Box::new(HardState::new(scene.hard, scene.skin, n))),
            hybrid: (scene.integrator == Integrator::Hybrid).then(|| {
                let mut h = HardState::new(scene.hard, scene.skin, n);
                h.hybrid = Some(rule);
                Box::new(h)
            }),
            extra: Extra::new(&scene.extra, n).map(Box::new),
            inserter: (!scene.inserts.is_empty()).then(|| Inserter::new(scene.inserts.clone(), scene.seed, 0.0)),
            sort_every: scene.sort_every,
            renumberings: 0,
            order: None,
            sub: SubRegion::default(),
            auto_skin: scene.skin_auto && scene.integrator == Integrator::Soft && scene.extra.range() == 0.0 && !scene.domain.any_periodic(),
        };
        for &(i, w) in &scene.glued {
            sim.glue(i, w);
        }
        if scene.extra.bonds.is_some() {
            // the starting bonds exist from the start (the first frame's energy includes them)
            sim.update_neighbors(f64::INFINITY);
            if let Some(mut x) = sim.extra.take() {
                x.start(&sim.extra_ctx());
                sim.extra = Some(x);
            }
        }
        sim
    }

    /// The contact law combination in use.
    pub fn kernel_name(&self) -> String {
        if self.hard.is_some() {
            return "hard spheres (eps_n, eps_t impulses; exact parabolas between impacts)".into();
        }
        if let Some(h) = self.hybrid.as_ref().and_then(|h| h.hybrid) {
            let sub = if h.substep { " but for those onto grains with a third body within reach, which are sub-stepped soft contacts" } else { "" };
            return format!(
                "hybrid: {}; approaches faster than a {} % overlap are eps_n, eps_t impulses{sub}",
                self.kernel.describe(),
                100.0 * h.overlap
            );
        }
        self.kernel.describe()
    }

    /// Uses the batched pair pass where the laws allow it (the default) or the scalar one; both
    /// give bit-identical results, which `tests/batched_pairs.rs` checks with this switch.
    #[doc(hidden)]
    pub fn set_batched_pairs(&mut self, on: bool) {
        self.kernel.set_batched(on);
    }

    /// Bytes of contact history per contact.
    pub fn history_bytes(&self) -> usize {
        if self.hard.is_some() {
            return 0;
        }
        self.kernel.history_bytes()
    }

    /// Renumberings of the particles so far (into Hilbert order and back to id order count one
    /// each).
    pub fn renumberings(&self) -> u64 {
        self.renumberings
    }

    /// Particles stuck to walls.
    pub fn stuck_count(&self) -> usize {
        self.stuck_list.len()
    }

    /// Neighbour-list builds so far.
    pub fn neighbor_builds(&self) -> u64 {
        self.hard.as_ref().map_or(self.nl.builds, |h| h.builds())
    }

    /// Impact counters of a hard-sphere or hybrid run (`None` for soft spheres).
    pub fn hard_counts(&self) -> Option<HardCounts> {
        self.hard.as_ref().or(self.hybrid.as_ref()).map(|h| h.counts)
    }

    /// Runs later steps on a pool of `n` worker threads (results do not depend on n).
    pub fn set_threads(&mut self, n: usize) -> Result<(), String> {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(n).build().map_err(|e| format!("cannot start {n} worker threads: {e}"))?;
        self.pool = Some(std::sync::Arc::new(pool));
        Ok(())
    }

    /// Tells the engine that positions, velocities or spins were changed from outside: forces are
    /// evaluated afresh and the neighbour list is rebuilt before the next step.
    pub fn state_changed(&mut self) {
        self.forces_ready = false;
        for h in [self.hard.as_mut(), self.hybrid.as_mut()].into_iter().flatten() {
            h.invalidate();
        }
    }

    /// Contact history of the current list (for checkpoints).
    pub(crate) fn save_history(&self) -> Vec<crate::contact::HistoryRecord> {
        if self.hard.is_some() {
            return vec![];
        }
        self.kernel.save_history(&self.nl)
    }

    /// Restores the hard-sphere counters (pair, wall, collapsed, resyncs).
    pub(crate) fn set_hard_counts(&mut self, c: [u64; 4]) {
        if let Some(h) = self.hard.as_mut().or(self.hybrid.as_mut()) {
            h.counts = HardCounts { pair: c[0], wall: c[1], collapsed: c[2], resyncs: c[3] };
        }
    }

    /// After a restore: rebuilds the neighbour list, puts the saved contact history on it, and
    /// takes the restored forces as those of the current state.
    pub(crate) fn resume_with_history(&mut self, hist: &[crate::contact::HistoryRecord]) {
        if let Some(h) = self.hard.as_mut() {
            h.invalidate();
        } else {
            if let Some(h) = self.hybrid.as_mut() {
                h.invalidate();
            }
            self.v_max = 0.0;
            let p = &self.particles;
            self.nl.build(&p.pos, &p.radius, &self.domain, &self.walls, self.time, &p.removed);
            self.removed_at_build = count_removed(&p.removed);
            self.kernel.load_history(&self.nl, hist);
        }
        self.forces_ready = true;
    }

    /// True for a hard-sphere run.
    pub fn is_hard(&self) -> bool {
        self.hard.is_some()
    }

    /// True for a hybrid run.
    pub fn is_hybrid(&self) -> bool {
        self.hybrid.is_some()
    }

    /// The integrator's scene name: "soft", "hard" or "hybrid".
    pub fn integrator_name(&self) -> &'static str {
        match (self.is_hard(), self.is_hybrid()) {
            (true, _) => "hard",
            (_, true) => "hybrid",
            _ => "soft",
        }
    }

    fn update_neighbors(&mut self, max_disp2: f64) {
        let wall_disp = if self.walls.is_empty() { 0.0 } else { self.nl.wall_drift(&self.walls, self.time) };
        let reach = self.v_max * self.dt + self.walls.iter().map(|w| w.max_normal_speed()).fold(0.0, f64::max) * self.dt;
        // a dilute hybrid gas moves by a good part of the skin each step: widen it rather than rebuild every step
        let widen = self.nl.widen_for(reach);
        if widen || self.nl.stale(max_disp2, wall_disp, reach, self.particles.len()) {
            let t0 = Instant::now();
            if self.auto_skin && !widen {
                self.nl.skin = NeighborList::cheapest_skin(2.0 * self.particles.max_radius(), reach);
            }
            let p = &self.particles;
            let old = self.nl.build(&p.pos, &p.radius, &self.domain, &self.walls, self.time, &p.removed);
            self.removed_at_build = count_removed(&p.removed);
            self.kernel.carry_history(&self.nl, &old);
            self.times.neighbor += t0.elapsed().as_secs_f64();
        }
    }

    /// Whether the particle pass's reach records reach the next pair pass intact: not where walls
    /// stick or destroy, whose events between the passes may move or remove particles.
    fn reach_carries(&self) -> bool {
        !self.special_walls
    }

    /// Pass 1: pair forces at the current positions with the dashpot velocities `vel_pred`.
    /// `stretch` false evaluates without advancing the springs (the initial evaluation). With
    /// `fresh`, nothing has moved the particles since the last particle pass ([`ForceCtx`]'s
    /// `reach_fresh`).
    fn pair_pass(&mut self, stretch: bool, fresh: bool) -> Option<(u32, u32)> {
        let inert = self.inert();
        let p = &mut self.particles;
        let ctx = ForceCtx {
            inert: inert.then_some(&p.removed[..]),
            team: &self.team,
            pos: &p.pos,
            vel: &self.vel_pred,
            omega: &self.omega_pred,
            radius: &p.radius,
            mass: &p.mass,
            material: &p.material,
            nl: &self.nl,
            walls: &self.walls,
            domain: &self.domain,
            table: &self.table,
            gravity: self.gravity,
            dt: if stretch { self.dt } else { 0.0 },
            t: self.time,
            v_max: self.v_max,
            sub: self.sub.ctx(),
            reach_fresh: fresh,
        };
        self.kernel.pairs(&ctx, (&mut p.force, &mut p.torque), &mut self.times)
    }

    /// True when some particle was removed (or a removed slot refilled) since the last neighbour
    /// build, so the pair pass must skip the removed particles the list still holds.
    fn inert(&self) -> bool {
        self.special_walls && count_removed(&self.particles.removed) != self.removed_at_build
    }

    /// The error for a pair found overlapping beyond [`OVERLAP_LIMIT`] during the step.
    fn deep_overlap(&self, (i, j): (u32, u32)) -> StepError {
        let p = &self.particles;
        let (i, j) = (i as usize, j as usize);
        let x = p.radius[i] + p.radius[j] - self.domain.delta(&p.pos[i], &p.pos[j]).norm();
        let (safe, advice) = self.overlap_advice(i, Partner::Particle(j), x);
        StepError::Overlap {
            id: p.id[i],
            partner: p.id[j].to_string(),
            fraction: x / p.radius[i].min(p.radius[j]),
            limit: OVERLAP_LIMIT,
            step: self.step_count + 1,
            time: self.time,
            dt: self.dt,
            safe,
            advice,
        }
    }

    /// The force modules at the current positions (dashpots see `vel_pred`); `stretch` false
    /// evaluates without advancing bond springs.
    fn extra_pass(&mut self, stretch: bool) {
        let Some(mut x) = self.extra.take() else { return };
        let t0 = Instant::now();
        let c = ExtraCtx { vel: &self.vel_pred, omega: &self.omega_pred, dt: if stretch { self.dt } else { 0.0 }, ..self.extra_ctx() };
        x.compute(&c);
        self.extra = Some(x);
        self.times.extra += t0.elapsed().as_secs_f64();
    }

    /// What the force modules read, at the current state.
    pub(crate) fn extra_ctx(&self) -> ExtraCtx<'_> {
        let p = &self.particles;
        ExtraCtx {
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            vel_half: &p.vel,
            omega_half: &p.omega,
            radius: &p.radius,
            mass: &p.mass,
            removed: &p.removed,
            domain: &self.domain,
            nl: &self.nl,
            dt: 0.0,
        }
    }

    /// Pass 2: sums, and the integrator work of `mode`.
    fn finish_pass(&mut self, mode: Finish) -> FinishOut {
        let reach_next = self.reach_carries() && mode == Finish::KickDrift;
        let p = &mut self.particles;
        let c = FinishCtx {
            team: &self.team,
            radius: &p.radius,
            mass: &p.mass,
            inertia: &p.inertia,
            nl: &self.nl,
            domain: &self.domain,
            gravity: self.gravity,
            dt: if mode == Finish::None { 0.0 } else { self.dt },
            mode,
            predict: self.damping_velocity == DampingVelocity::Predicted,
            frozen: self.special_walls.then_some(&self.frozen[..]),
            extra: self.extra.as_ref().map(|e| (&e.force[..], &e.torque[..])),
            reach_next,
        };
        let st = FinishState {
            pos: &mut p.pos,
            vel: &mut p.vel,
            omega: &mut p.omega,
            force: &mut p.force,
            torque: &mut p.torque,
            vp: &mut self.vel_pred,
            wp: &mut self.omega_pred,
            x_ref: self.nl.reference(),
        };
        self.kernel.finish(&c, st, &mut self.times)
    }

    /// Advances one step of dt.
    pub fn step(&mut self) -> Result<(), StepError> {
        self.steps(1)
    }

    /// Advances `n` steps. Between the steps of one call the closing half kick of a step and the
    /// opening half kick and drift of the next run in one pass (the same arithmetic as separate
    /// passes); on return the state is at a full step, with the particles in id order.
    ///
    /// On a soft-sphere scene of at least 2048 particles (no insertion or force modules) the
    /// particles are renumbered in Hilbert order at every step that is a multiple of
    /// `sort-every`; a call starts in the numbering of the last such step and ends back in id
    /// order ([`Self::renumber`]; two renumberings per call, each about a neighbour build's
    /// cost). The numbering of a step thus depends on the step count alone: the result does not
    /// depend on how a run is cut into calls, nor on the thread count.
    pub fn steps(&mut self, n: u64) -> Result<(), StepError> {
        if n == 0 {
            return Ok(());
        }
        // Run on a worker of a pool: a parallel loop started from outside every pool would wake
        // a worker at each of the step's parallel regions.
        if rayon::current_thread_index().is_none() {
            if self.pool.is_none() {
                self.pool = rayon::ThreadPoolBuilder::new().build().ok().map(std::sync::Arc::new);
            }
            if let Some(pool) = self.pool.clone() {
                return pool.install(|| self.steps_on_pool(n));
            }
        }
        self.steps_on_pool(n)
    }

    /// The forces of the current state, without advancing any spring (before the first step and
    /// after the state was edited).
    fn initial_forces(&mut self) {
        if !self.forces_ready {
            self.vel_pred.clone_from(&self.particles.vel);
            self.omega_pred.clone_from(&self.particles.omega);
            self.update_neighbors(f64::INFINITY);
            self.pair_pass(false, false);
            self.extra_pass(false);
            self.finish_pass(Finish::None);
            self.forces_ready = true;
        }
    }

    /// `n` steps, cut at the insertion batches (each runs at the start of the step at its time).
    fn steps_on_pool(&mut self, n: u64) -> Result<(), StepError> {
        let threads = rayon::current_num_threads();
        if self.team.size() != threads {
            self.team = crate::team::Team::new(threads);
        }
        let mut left = n;
        while left > 0 {
            let k = match self.inserter.as_mut() {
                None => left,
                Some(ins) => {
                    // a batch runs at the step boundary nearest its time
                    let (t, h) = (self.step_count as f64 * self.dt, 0.5 * self.dt);
                    let woke = ins.next_time(t - h) <= t + h && ins.run(t + h, &mut self.particles, &mut self.frozen, &self.walls, &self.domain);
                    let next = ins.next_time(t + h);
                    if woke {
                        self.state_changed();
                    }
                    if next.is_finite() {
                        (((next - t) / self.dt).round().max(1.0) as u64).min(left)
                    } else {
                        left
                    }
                }
            };
            self.run_steps(k)?;
            left -= k;
        }
        Ok(())
    }

    fn run_steps(&mut self, n: u64) -> Result<(), StepError> {
        if self.hard.is_some() {
            return self.hard_steps(n);
        }
        if let Some(mut h) = self.hybrid.take() {
            let res = self.hybrid_steps(&mut h, n);
            self.hybrid = Some(h);
            return res;
        }
        self.initial_forces();
        let sort = self.may_renumber();
        // the numbering of the last renumbering (slot k holds particle order[k]), unless the
        // call's first step renumbers anew
        if sort && !self.step_count.is_multiple_of(self.sort_every) {
            if let Some(order) = self.order.clone() {
                if order.len() == self.particles.len() {
                    self.renumber(&order);
                }
            }
        }
        let res = self.soft_steps(n, sort);
        if sort {
            // every caller, output and checkpoint sees the particles in id order
            self.renumber(&self.id_order());
        }
        res
    }

    /// True when soft-sphere steps renumber the particles in Hilbert order of their positions: a
    /// scene large enough to gain, with no per-particle state beyond the particle arrays, the
    /// contact history and the stuck and removed particles (no insertion, bonds, cohesion or
    /// self-gravity). An array added to the particles or the simulation must be added to
    /// [`Self::renumber`] too.
    fn may_renumber(&self) -> bool {
        self.sort_every > 0
            && self.particles.len() >= SORT_MIN_PARTICLES
            && self.hard.is_none()
            && self.hybrid.is_none()
            && self.extra.is_none()
            && self.inserter.is_none()
    }

    /// The particles in Hilbert order of their neighbour-search cells, ties by id: pairs then
    /// lie mostly within a force block and their partners' data near in memory. A particle's
    /// partners are otherwise wherever the scene listed them, and a flowing bed scatters them.
    /// The Hilbert curve's runs of cells are compact regions, where a Morton (Z-order) run
    /// jumps: at the end of the settle scene 18% fewer pairs reach past their pair block
    /// (2,670 against 3,275), and two threads' halves of the particles touch less of each other.
    fn space_order(&self) -> Vec<u32> {
        let p = &self.particles;
        // a cell size fixed by the radii (not the skin, which may change): the order then
        // depends on the positions alone
        let h = 2.4 * p.max_radius();
        let lo = p.pos.iter().fold(V3::repeat(f64::INFINITY), |a, x| a.inf(x));
        let key = |x: &V3| {
            let c = (x - lo) / h;
            hilbert(c[0] as u32, c[1] as u32, c[2] as u32)
        };
        let keys: Vec<(u64, u64)> = p.pos.iter().zip(&p.id).map(|(x, &id)| (key(x), id)).collect();
        let mut perm: Vec<u32> = (0..p.len() as u32).collect();
        perm.sort_unstable_by_key(|&k| keys[k as usize]);
        perm
    }

    /// The particles in id order (ids are the slots a scene builds: 0..n).
    fn id_order(&self) -> Vec<u32> {
        let mut perm = vec![0u32; self.particles.len()];
        for (k, &id) in self.particles.id.iter().enumerate() {
            perm[id as usize] = k as u32;
        }
        perm
    }

    /// Moves particle `perm[k]` to slot k, with every per-particle array, the neighbour list and
    /// the contact history (a pair whose two particles change places sees its springs from the
    /// other side). No result changes beyond round-off: the sums over a particle's contacts take
    /// them in another order.
    fn renumber(&mut self, perm: &[u32]) {
        if perm.iter().enumerate().all(|(k, &o)| k == o as usize) {
            return;
        }
        let t0 = Instant::now();
        let mut inv = vec![0u32; perm.len()];
        for (new, &old) in perm.iter().enumerate() {
            inv[old as usize] = new as u32;
        }
        for i in self.stuck_list.iter_mut() {
            *i = inv[*i] as usize;
        }
        let moved = self.nl.renumber(&inv);
        self.kernel.renumber_history(&moved);
        let p = &mut self.particles;
        permute(&mut p.id, perm);
        permute(&mut p.pos, perm);
        permute(&mut p.vel, perm);
        permute(&mut p.omega, perm);
        permute(&mut p.radius, perm);
        permute(&mut p.mass, perm);
        permute(&mut p.inertia, perm);
        permute(&mut p.material, perm);
        permute(&mut p.force, perm);
        permute(&mut p.torque, perm);
        permute(&mut p.removed, perm);
        permute(&mut self.vel_pred, perm);
        permute(&mut self.omega_pred, perm);
        permute(&mut self.frozen, perm);
        permute(&mut self.stuck, perm);
        self.renumberings += 1;
        self.times.neighbor += t0.elapsed().as_secs_f64();
    }

    /// `n` soft-sphere steps; with `sort`, the particles are renumbered in Hilbert order at every
    /// step that is a multiple of `sort_every`.
    fn soft_steps(&mut self, n: u64, sort: bool) -> Result<(), StepError> {
        let t0 = Instant::now();
        let (mut v_max, mut disp2) = ss::kick_drift(
            &mut self.particles,
            self.dt,
            &self.domain,
            self.damping_velocity == DampingVelocity::Predicted,
            &mut self.vel_pred,
            &mut self.omega_pred,
            self.nl.reference(),
            self.special_walls.then_some(&self.frozen[..]),
        );
        self.times.drift += t0.elapsed().as_secs_f64();
        for k in 0..n {
            self.v_max = v_max;
            self.time = (self.step_count + 1) as f64 * self.dt;
            let sorted = sort && self.step_count.is_multiple_of(self.sort_every);
            if sorted {
                self.renumber(&self.space_order());
                self.order = Some(self.particles.id.iter().map(|&id| id as u32).collect());
            }
            // rebuilds only past skin/2
            self.update_neighbors(disp2);
            // the last step's particle pass (a KickDrift) wrote the reach records, unless the
            // particles were renumbered since
            let fresh = k > 0 && !sorted && self.reach_carries();
            if let Some(pair) = self.pair_pass(true, fresh) {
                // checked every step, so a run cannot tunnel through between frames
                self.forces_ready = false;
                return Err(self.deep_overlap(pair));
            }
            self.extra_pass(true);
            let mode = if k + 1 < n { Finish::KickDrift } else { Finish::Kick };
            let out = self.finish_pass(mode);
            self.step_count += 1;
            if let Some(i) = out.bad {
                // after a fused drift the forces are not all complete (the particle pass's
                // plain particles keep their block sums)
                self.forces_ready = false;
                return Err(StepError::NonFinite {
                    id: self.particles.id[i],
                    step: self.step_count,
                    time: self.time,
                    dt: self.dt,
                    safe: 0.25 * self.dt,
                });
            }
            (v_max, disp2) = (out.v_max, out.max_disp2);
            if self.special_walls {
                // positions are at t + dt after a fused drift
                let t_pos = if mode == Finish::KickDrift { self.time + self.dt } else { self.time };
                disp2 = disp2.max(self.wall_events(t_pos));
            }
        }
        Ok(())
    }

    /// Hybrid steps ([`crate::hard::hybrid`]): the soft-sphere leapfrog whose drift is the
    /// hard-sphere event loop in a field-free world (the uniform field is in the kicks, as in the
    /// soft integrator), so approaches faster than their threshold become impulses. With
    /// `hybrid-substeps`, the region of fast approaches onto grains in lasting contact is
    /// sub-stepped instead ([`Self::fast_region`], [`Self::substeps`]).
    fn hybrid_steps(&mut self, h: &mut HardState, n: u64) -> Result<(), StepError> {
        self.initial_forces();
        let rule = h.hybrid.filter(|r| r.substep);
        for _ in 0..n {
            let (a, b) = (self.step_count as f64 * self.dt, (self.step_count + 1) as f64 * self.dt);
            let m = rule.map_or(0, |r| self.fast_region(&r));
            let t0 = Instant::now();
            // the sub-stepped particles' opening half kick is of the sub-step, and they keep their
            // start positions through the event loop (which leaves them alone)
            let held: Vec<(V3, V3, V3)> = self
                .sub
                .active
                .iter()
                .map(|&i| {
                    let i = i as usize;
                    let (p, hd) = (&self.particles, 0.5 * self.sub.delta);
                    (p.pos[i], p.vel[i] + p.force[i] * (hd / p.mass[i]), p.omega[i] + p.torque[i] * (hd / p.inertia[i]))
                })
                .collect();
            ss::kick(&mut self.particles, self.dt, self.special_walls.then_some(&self.frozen[..]));
            self.times.drift += t0.elapsed().as_secs_f64();
            let mut w = World {
                p: &mut self.particles,
                walls: &self.walls,
                domain: &self.domain,
                table: &self.table,
                gravity: V3::zeros(),
                frozen: &mut self.frozen,
                stuck: &mut self.stuck,
                stuck_list: &mut self.stuck_list,
                exclude: (m > 0).then_some(&self.sub.mask[..]),
            };
            if let Err(e) = h.step(&mut w, a, b, self.dt, self.step_count, &mut self.times) {
                self.forces_ready = false;
                self.sub.delta = 0.0;
                return Err(e);
            }
            if m > 0 {
                self.substeps(&held, a, b, m);
            }
            let t0 = Instant::now();
            let predict = self.damping_velocity == DampingVelocity::Predicted;
            let frozen = self.special_walls.then_some(&self.frozen[..]);
            let (v_max, disp2) =
                ss::predict(&self.particles, self.dt, &self.domain, predict, &mut self.vel_pred, &mut self.omega_pred, self.nl.reference(), frozen);
            self.sub_predict(predict);
            self.times.drift += t0.elapsed().as_secs_f64();
            self.v_max = v_max;
            self.time = b;
            self.update_neighbors(disp2);
            if let Some(pair) = self.pair_pass(true, false) {
                self.forces_ready = false;
                self.sub.delta = 0.0;
                return Err(self.deep_overlap(pair));
            }
            self.extra_pass(true);
            let out = self.finish_pass(Finish::Kick);
            self.sub_close();
            self.step_count += 1;
            if let Some(i) = out.bad {
                return Err(StepError::NonFinite {
                    id: self.particles.id[i],
                    step: self.step_count,
                    time: self.time,
                    dt: self.dt,
                    safe: 0.25 * self.dt,
                });
            }
            if self.special_walls {
                self.wall_events(self.time);
            }
        }
        Ok(())
    }

    /// The region a hybrid step sub-steps, from the state at the step's start. A pair within
    /// reach (a gap below twice its relative speed times dt: the step's pass at its end already
    /// feels a contact that begins within half a step after it) is fast when its relative speed
    /// u exceeds half its threshold speed u_h; a fast pair is a binary impact (an impulse of the
    /// event loop) only if neither member can reach a third body (another particle or a wall)
    /// while the impact lasts, that is within the overlap it reaches
    /// ([`Hybrid::impact_overlap`]); or if that overlap would pass a quarter of the smaller
    /// radius ([`SOFT_REACH`]: springs too soft for the impact). Otherwise both members join the
    /// region, and so does the other member of a fast pair with one member in it, until no more
    /// join. Returns the number of sub-steps (0: no region; the step is the plain hybrid's):
    /// for Hertz contacts, whose duration goes as v^(-1/5), ceil((v / u_min)^(1/5)) for the
    /// fastest relative speed v of the region's pairs and walls against the scene's lowest
    /// threshold u_min (dt resolves a contact at u_min); for Hooke contacts, whose duration does
    /// not depend on the speed, 1.
    ///
    /// Only particles faster than u_min / 4 can be in a fast pair, so a scene at rest pays one
    /// pass over the speeds.
    fn fast_region(&mut self, rule: &Hybrid) -> usize {
        let p = &self.particles;
        let n = p.len();
        let sub = &mut self.sub;
        sub.mask.clear();
        sub.mask.resize(n, false);
        sub.active.clear();
        sub.entries.clear();
        sub.partners.clear();
        sub.delta = 0.0;
        let nl = &self.nl;
        if nl.start.len() != n + 1 {
            return 0;
        }
        let q2 = (0.25 * rule.floor).powi(2);
        let fast_particles: Vec<usize> = (0..n).filter(|&i| !p.removed[i] && p.vel[i].norm_squared() > q2).collect();
        if fast_particles.is_empty() {
            return 0;
        }
        let still = |i: usize| p.removed[i] || self.frozen[i];
        // the list entries of particle k (k the owner or the partner) as (entry, owner, partner),
        // but those whose other member is `skip`ped (a set whose entries are listed too, so each
        // pair comes once)
        let entries_of = |k: usize, skip: &dyn Fn(usize) -> bool, out: &mut Vec<(usize, usize, usize)>| {
            for e in nl.start[k] as usize..nl.start[k + 1] as usize {
                out.push((e, k, nl.nbr[e] as usize));
            }
            for &e in &nl.rev_entry[nl.rev_start[k] as usize..nl.rev_start[k + 1] as usize] {
                let (e, owner) = (e as usize, nl.owner[e as usize] as usize);
                if !skip(owner) {
                    out.push((e, owner, k));
                }
            }
        };
        let geometry = |i: usize, j: usize| {
            let gap = self.domain.delta(&p.pos[i], &p.pos[j]).norm() - (p.radius[i] + p.radius[j]);
            (gap, (p.vel[i] - p.vel[j]).norm())
        };
        let threshold2 = |i: usize, j: usize| {
            let (ri, rj, mi, mj) = (p.radius[i], p.radius[j], p.mass[i], p.mass[j]);
            rule.threshold2(self.table.get(p.material[i], p.material[j]), mi * mj / (mi + mj), ri * rj / (ri + rj), ri.min(rj))
        };
        // the pairs of a fast particle: (entry, owner, partner)
        let mut is_fast = vec![false; n];
        fast_particles.iter().for_each(|&k| is_fast[k] = true);
        let mut buf = vec![];
        for &k in &fast_particles {
            entries_of(k, &|o| is_fast[o], &mut buf);
        }
        // the fast pairs within reach: (owner, partner, relative speed, squared threshold)
        let mut fast: Vec<(usize, usize, f64, f64)> = vec![];
        for &(_, i, j) in &buf {
            if p.removed[i] || p.removed[j] {
                continue;
            }
            let (gap, u) = geometry(i, j);
            if gap >= 2.0 * u * self.dt {
                continue; // out of reach: no threshold needed
            }
            let u2 = threshold2(i, j);
            if u * u > 0.25 * u2 {
                fast.push((i, j, u, u2));
            }
        }
        let placed: Vec<_> = self.walls.iter().map(|w| w.at(self.step_count as f64 * self.dt)).collect();
        // the smallest gap of particle k to a particle other than `partner`, or to a wall
        let mut around = vec![];
        let mut nearest = |k: usize, partner: usize| {
            around.clear();
            entries_of(k, &|_| false, &mut around);
            let pairs = around
                .iter()
                .map(|&(_, a, b)| if a == k { b } else { a })
                .filter(|&o| o != partner && !p.removed[o])
                .map(|o| geometry(k, o).0)
                .fold(f64::INFINITY, f64::min);
            let walls = nl.wall_ids[nl.wall_start[k] as usize..nl.wall_start[k + 1] as usize]
                .iter()
                .filter_map(|&w| placed[w as usize].closest(&p.pos[k], f64::INFINITY).map(|sp| sp.dist - p.radius[k]))
                .fold(f64::INFINITY, f64::min);
            pairs.min(walls)
        };
        for &(i, j, u, u2) in &fast {
            let r_min = p.radius[i].min(p.radius[j]);
            let reach = rule.impact_overlap(u, u2, r_min);
            if reach <= SOFT_REACH * r_min && (nearest(i, j) < reach || nearest(j, i) < reach) {
                sub.mask[i] |= !still(i);
                sub.mask[j] |= !still(j);
            }
        }
        // fast approaches to walls, likewise: an impact only if no other particle is within reach
        for &k in &fast_particles {
            if still(k) || sub.mask[k] {
                continue;
            }
            for &w in &nl.wall_ids[nl.wall_start[k] as usize..nl.wall_start[k + 1] as usize] {
                let (w, at) = (w as usize, &placed[w as usize]);
                let Some(sp) = at.closest(&p.pos[k], f64::INFINITY) else { continue };
                let u = (p.vel[k] - at.velocity_at(&sp.point)).norm();
                let u2 = rule.threshold2(self.table.wall(w, p.material[k]), p.mass[k], p.radius[k], p.radius[k]);
                if sp.dist - p.radius[k] >= 2.0 * u * self.dt || u * u <= 0.25 * u2 {
                    continue;
                }
                let reach = rule.impact_overlap(u, u2, p.radius[k]);
                if reach <= SOFT_REACH * p.radius[k] && nearest(k, k) < reach {
                    sub.mask[k] = true;
                }
            }
        }
        loop {
            let mut grew = false;
            for &(i, j, ..) in &fast {
                if sub.mask[i] != sub.mask[j] && !still(i) && !still(j) {
                    sub.mask[i] = true;
                    sub.mask[j] = true;
                    grew = true;
                }
            }
            if !grew {
                break;
            }
        }
        let wall_speed = self.walls.iter().map(|w| w.max_normal_speed()).fold(0.0, f64::max);
        let mut v = 0.0f64;
        buf.clear();
        let mask = &sub.mask;
        for i in 0..n {
            if mask[i] {
                sub.active.push(i as u32);
                v = v.max(p.vel[i].norm() + wall_speed);
                entries_of(i, &|o| mask[o], &mut buf);
            }
        }
        if sub.active.is_empty() {
            return 0;
        }
        for &(e, i, j) in &buf {
            if p.removed[i] || p.removed[j] {
                continue;
            }
            sub.entries.push([i as u32, j as u32, e as u32]);
            let (gap, u) = geometry(i, j);
            if gap < 2.0 * u * self.dt {
                v = v.max(u);
            }
            for k in [i, j] {
                if !sub.mask[k] {
                    sub.partners.push(k as u32);
                }
            }
        }
        sub.partners.sort_unstable();
        sub.partners.dedup();
        let m = match rule.law {
            crate::material::NormalLaw::Hooke => 1,
            crate::material::NormalLaw::Hertz => ((v / rule.floor).powf(0.2).ceil() as usize).clamp(1, MAX_SUBSTEPS),
        };
        sub.delta = self.dt / m as f64;
        sub.speed = v;
        m
    }

    /// The sub-steps of the region: its particles start from `held` (position, and velocity and
    /// spin after their opening half kick of the sub-step) and take `m` leapfrog sub-steps of
    /// dt / m to t1, with the forces of their pairs and walls at each inner sub-step; their
    /// partners outside the region stand at their own straight path back from t1 (where the
    /// event loop left them). Leaves the region's forces of the last inner sub-step in
    /// `force` and `torque` (the closing half kick then uses the forces at t1).
    fn substeps(&mut self, held: &[(V3, V3, V3)], t0: f64, t1: f64, m: usize) {
        let clock = Instant::now();
        let delta = self.sub.delta;
        let predict = self.damping_velocity == DampingVelocity::Predicted;
        let p = &mut self.particles;
        for (&i, &(x, v, w)) in self.sub.active.iter().zip(held) {
            let i = i as usize;
            (p.pos[i], p.vel[i], p.omega[i]) = (x, v, w);
        }
        let at_t1: Vec<V3> = self.sub.partners.iter().map(|&s| p.pos[s as usize]).collect();
        let extra = self.extra.as_ref().map(|e| (&e.force[..], &e.torque[..]));
        for k in 1..=m {
            if k > 1 {
                kick_some(p, &self.sub.active, 0.5 * delta);
            }
            for &i in &self.sub.active {
                let i = i as usize;
                let v = p.vel[i];
                p.pos[i] += v * delta;
                self.domain.wrap(&mut p.pos[i]);
            }
            if k == m {
                break;
            }
            let t = t0 + k as f64 * delta;
            for (&s, x) in self.sub.partners.iter().zip(&at_t1) {
                let s = s as usize;
                let mut y = x - p.vel[s] * (t1 - t);
                self.domain.wrap(&mut y);
                p.pos[s] = y;
                self.vel_pred[s] = p.vel[s];
                self.omega_pred[s] = p.omega[s];
            }
            for &i in &self.sub.active {
                let i = i as usize;
                let hd = if predict { 0.5 * delta } else { 0.0 };
                self.vel_pred[i] = p.vel[i] + p.force[i] * (hd / p.mass[i]);
                self.omega_pred[i] = p.omega[i] + p.torque[i] * (hd / p.inertia[i]);
            }
            let ctx = ForceCtx {
                inert: None,
                team: &self.team,
                pos: &p.pos,
                vel: &self.vel_pred,
                omega: &self.omega_pred,
                radius: &p.radius,
                mass: &p.mass,
                material: &p.material,
                nl: &self.nl,
                walls: &self.walls,
                domain: &self.domain,
                table: &self.table,
                gravity: self.gravity,
                dt: self.dt,
                t,
                v_max: self.sub.speed,
                sub: self.sub.ctx(),
                reach_fresh: false,
            };
            self.kernel.sub_forces(&ctx, &self.sub.entries, &self.sub.active, extra, &mut p.force, &mut p.torque);
            kick_some(p, &self.sub.active, 0.5 * delta);
        }
        for (&s, x) in self.sub.partners.iter().zip(&at_t1) {
            p.pos[s as usize] = *x;
        }
        self.times.extra += clock.elapsed().as_secs_f64();
    }

    /// The region's dashpot velocities for the pass at t1: predicted over half a sub-step.
    fn sub_predict(&mut self, predict: bool) {
        let (p, hd) = (&self.particles, if predict { 0.5 * self.sub.delta } else { 0.0 });
        for &i in &self.sub.active {
            let i = i as usize;
            self.vel_pred[i] = p.vel[i] + p.force[i] * (hd / p.mass[i]);
            self.omega_pred[i] = p.omega[i] + p.torque[i] * (hd / p.inertia[i]);
        }
    }

    /// The region's closing half kick is of the sub-step: takes back the rest of the step's.
    fn sub_close(&mut self) {
        kick_some(&mut self.particles, &self.sub.active, -0.5 * (self.dt - self.sub.delta));
        self.sub.delta = 0.0;
    }

    /// Hard-sphere steps. With self-gravity each step is a kick-drift-kick leapfrog (Richardson
    /// et al. 2011): half a kick of the module forces, the event-driven drift (exact parabolas in
    /// the uniform field, impacts in time order), the forces at the new positions, half a kick.
    fn hard_steps(&mut self, n: u64) -> Result<(), StepError> {
        let Some(mut h) = self.hard.take() else {
            return Ok(());
        };
        if self.extra.is_some() && !self.forces_ready {
            self.vel_pred.clone_from(&self.particles.vel);
            self.omega_pred.clone_from(&self.particles.omega);
            self.extra_pass(false);
            self.forces_ready = true;
        }
        let mut res = Ok(());
        for _ in 0..n {
            let (a, b) = (self.step_count as f64 * self.dt, (self.step_count + 1) as f64 * self.dt);
            self.extra_kick();
            let mut w = World {
                p: &mut self.particles,
                walls: &self.walls,
                domain: &self.domain,
                table: &self.table,
                gravity: self.gravity,
                frozen: &mut self.frozen,
                stuck: &mut self.stuck,
                stuck_list: &mut self.stuck_list,
                exclude: None,
            };
            res = h.step(&mut w, a, b, self.dt, self.step_count, &mut self.times);
            if res.is_err() {
                break;
            }
            self.step_count += 1;
            self.time = b;
            if self.extra.is_some() {
                self.vel_pred.clone_from(&self.particles.vel);
                self.omega_pred.clone_from(&self.particles.omega);
                self.extra_pass(true);
                self.extra_kick();
            }
        }
        self.hard = Some(h);
        res
    }

    /// Half a kick of the force modules' forces and torques (hard spheres), skipping frozen
    /// particles.
    fn extra_kick(&mut self) {
        let Some(x) = self.extra.as_ref() else { return };
        let p = &mut self.particles;
        let h = 0.5 * self.dt;
        for i in 0..p.len() {
            if !self.frozen[i] {
                p.vel[i] += x.force[i] * (h / p.mass[i]);
                p.omega[i] += x.torque[i] * (h / p.inertia[i]);
            }
            p.force[i] = x.force[i] + self.gravity * p.mass[i];
            p.torque[i] = x.torque[i];
        }
    }

    /// Glues particle i to wall w where it is now (at t = 0): it moves with the wall from then on.
    fn glue(&mut self, i: usize, w: usize) {
        let wall = &self.walls[w];
        let at = wall.at(self.time);
        self.frozen[i] = true;
        Stuck::put(&mut self.stuck, self.particles.len(), i, Stuck::at(w, wall, at.origin, self.time, self.particles.pos[i]));
        self.stuck_list.push(i);
        self.particles.vel[i] = at.velocity_at(&self.particles.pos[i]);
        self.particles.omega[i] = at.spin;
        self.vel_pred[i] = self.particles.vel[i];
        self.omega_pred[i] = self.particles.omega[i];
    }

    /// Sticks or removes the particles touching sticking or destroying walls at time `t` (their
    /// positions are at t), and moves every stuck particle with its wall. Returns the largest
    /// squared displacement of a stuck particle since the last neighbour build (a removed
    /// particle stays in the list until its next build, inert: [`Simulation::inert`]).
    fn wall_events(&mut self, t: f64) -> f64 {
        let p = &mut self.particles;
        let nl = &self.nl;
        let placed: Vec<_> = self.walls.iter().map(|w| w.at(t)).collect(); // once per call, not per particle
        let mut disp2 = 0.0f64;
        if nl.wall_start.len() == p.len() + 1 {
            for i in 0..p.len() {
                if self.frozen[i] {
                    continue;
                }
                for g in nl.wall_start[i] as usize..nl.wall_start[i + 1] as usize {
                    let w = nl.wall_ids[g] as usize;
                    let wall = &self.walls[w];
                    let mode = wall.mode();
                    if mode == WallMode::Contact || placed[w].closest(&p.pos[i], p.radius[i]).is_none() {
                        continue;
                    }
                    self.frozen[i] = true;
                    if mode == WallMode::Destroy {
                        // the list keeps it until the next build; the pair pass skips it
                        p.removed[i] = true;
                        p.vel[i] = V3::zeros();
                        p.omega[i] = V3::zeros();
                    } else {
                        Stuck::put(&mut self.stuck, p.len(), i, Stuck::at(w, wall, placed[w].origin, t, p.pos[i]));
                        self.stuck_list.push(i);
                    }
                    break;
                }
            }
        }
        let x_ref = nl.reference();
        for &i in &self.stuck_list {
            let Some(st) = Stuck::of(&self.stuck, i) else { continue };
            let (wall, at) = (&self.walls[st.wall], &placed[st.wall]);
            let x = at.origin + rotate(&st.local, &wall.orient, wall.angle_at(t));
            if x_ref.len() == p.len() {
                disp2 = disp2.max(self.domain.delta(&x, &x_ref[i]).norm_squared());
            }
            p.pos[i] = x;
            p.vel[i] = at.velocity_at(&x);
            p.omega[i] = at.spin;
            self.vel_pred[i] = p.vel[i];
            self.omega_pred[i] = p.omega[i];
        }
        disp2
    }

    /// Stops an unstable soft-sphere run: an error if some contact overlaps by more than
    /// [`OVERLAP_LIMIT`] of the smaller radius, naming both particles and a safer dt. Runs call it
    /// before writing each frame, so no frame of an unstable state reaches the output.
    pub fn check_overlaps(&self) -> Result<(), StepError> {
        let p = &self.particles;
        let mut worst: Option<(f64, usize, Partner, f64, String)> = None;
        for c in self.contacts() {
            let i = c.i as usize;
            let (r, j, partner) = if c.wall {
                (p.radius[i], Partner::Wall(c.j as usize), format!("wall `{}`", self.walls[c.j as usize].name))
            } else {
                (p.radius[i].min(p.radius[c.j as usize]), Partner::Particle(c.j as usize), p.id[c.j as usize].to_string())
            };
            let f = c.overlap / r;
            if worst.as_ref().is_none_or(|w| f > w.0) {
                worst = Some((f, i, j, c.overlap, partner));
            }
        }
        match worst {
            Some((fraction, i, j, x, partner)) if fraction > OVERLAP_LIMIT => {
                let (safe, advice) = self.overlap_advice(i, j, x);
                Err(StepError::Overlap {
                    id: p.id[i],
                    partner,
                    fraction,
                    limit: OVERLAP_LIMIT,
                    step: self.step_count,
                    time: self.time,
                    dt: self.dt,
                    safe,
                    advice,
                })
            }
            _ => Ok(()),
        }
    }

    /// What to change when particle i overlaps a particle or a wall by x: from the pair's energy
    /// (kinetic along the normal plus elastic) the speed at which it met, and from that the
    /// contact's duration t_c. If dt resolves that contact (t_c >= 10 dt) a smaller dt cannot
    /// help: the material is too soft for the impact, and the advice is the stiffness that keeps
    /// its peak overlap under a quarter radius. Otherwise: a dt of t_c / 20. Returns (safe dt,
    /// advice).
    fn overlap_advice(&self, i: usize, other: Partner, x: f64) -> (f64, String) {
        let p = &self.particles;
        let (pp, m, r_eff, r_min, vn) = match other {
            Partner::Particle(j) => {
                let n = self.domain.delta(&p.pos[i], &p.pos[j]).normalize();
                let (mi, mj) = (p.mass[i], p.mass[j]);
                let (ri, rj) = (p.radius[i], p.radius[j]);
                (self.table.get(p.material[i], p.material[j]), mi * mj / (mi + mj), ri * rj / (ri + rj), ri.min(rj), (p.vel[i] - p.vel[j]).dot(&n))
            }
            Partner::Wall(w) => {
                let at = self.walls[w].at(self.time);
                let vn = at.closest(&p.pos[i], f64::INFINITY).map_or(p.vel[i].norm(), |sp| (p.vel[i] - at.velocity_at(&sp.point)).dot(&sp.normal));
                (self.table.wall(w, p.material[i]), p.mass[i], p.radius[i], p.radius[i], vn)
            }
        };
        let hertz = self.materials[0].normal == NormalLaw::Hertz;
        let x = x.max(0.0);
        let target = 0.25 * r_min;
        // approach speed from the energy; duration at that speed; the stiffness for the target
        let (v, t_c, k_needed) = if hertz {
            let e_star = 0.75 * pp.k_n;
            let v = (vn * vn + 0.8 * pp.k_n * r_eff.sqrt() * x.powf(2.5) / m).sqrt();
            let t_c = 2.87 * (m * m / (r_eff * e_star * e_star * v.max(1e-12))).powf(0.2);
            (v, t_c, 1.25 * m * v * v / (r_eff.sqrt() * target.powf(2.5)))
        } else {
            let v = (vn * vn + pp.k_n * x * x / m).sqrt();
            (v, std::f64::consts::PI * (m / pp.k_n).sqrt(), m * v * v / (target * target))
        };
        let what = if hertz { "young-modulus" } else { "stiffness" };
        let need = if hertz { format!("4/3 E* >= {k_needed:.3e} Pa") } else { format!("k_N >= {k_needed:.3e} N/m") };
        if t_c >= 10.0 * self.dt {
            let advice = format!(
                "the contact is resolved (it lasts about {:.0} steps of {:.3e} s), so a smaller time step will not help: the pair met at about {v:.3} m/s, too fast for this stiffness; raise the material's `{what}` about {:.1}-fold ({need}) to keep such impacts under a quarter radius, or slow them",
                t_c / self.dt,
                self.dt,
                k_needed / pp.k_n,
            );
            (self.dt, advice)
        } else {
            let safe = 0.05 * t_c;
            let advice = format!(
                "the run is unstable: the contact lasts about {:.1} steps (the pair met at about {v:.3} m/s); use a time step of {safe:.3e} s or less (now {:.3e} s), a stiffer material, or give `simulation.impact-speed` for Hertz contacts",
                t_c / self.dt,
                self.dt
            );
            (safe, advice)
        }
    }

    /// True when something can feed energy into the scene (moving walls, simplified-JKR
    /// cohesion, whose work is not in the energy observable): the energy guard is then off.
    pub fn has_energy_sources(&self) -> bool {
        let moving = self.walls.iter().any(|w| w.motion.velocity != V3::zeros() || w.motion.amplitude != 0.0 || w.motion.angular_speed != 0.0);
        let sjkr = self.extra.as_ref().and_then(|x| x.cohesion.as_ref()).is_some_and(|c| c.cfg.sjkr.is_some());
        moving || sjkr
    }

    /// Every current contact, with overlap, force on p and elastic energy (none for hard spheres).
    pub fn contacts(&self) -> Vec<ContactRecord> {
        let mut v = vec![];
        self.each_contact(&mut |c| v.push(c));
        v
    }

    /// [`Simulation::contacts`] handed to `f` one at a time, without a list of them (at 10^4
    /// particles in a pile, 0.5 MB at each frame).
    pub fn each_contact(&self, f: &mut dyn FnMut(ContactRecord)) {
        if self.hard.is_some() {
            return;
        }
        if self.nl.start.len() != self.particles.len() + 1 {
            let mut nl = NeighborList::new(self.nl.skin);
            nl.build(&self.particles.pos, &self.particles.radius, &self.domain, &self.walls, self.time, &self.particles.removed);
            return self.contacts_with(&nl, f);
        }
        self.contacts_with(&self.nl, f)
    }

    fn contacts_with(&self, nl: &NeighborList, f: &mut dyn FnMut(ContactRecord)) {
        let p = &self.particles;
        let ctx = ForceCtx {
            inert: (std::ptr::eq(nl, &self.nl) && self.inert()).then_some(&p.removed[..]),
            team: &self.team,
            pos: &p.pos,
            vel: &p.vel,
            omega: &p.omega,
            radius: &p.radius,
            mass: &p.mass,
            material: &p.material,
            nl,
            walls: &self.walls,
            domain: &self.domain,
            table: &self.table,
            gravity: self.gravity,
            dt: 0.0,
            t: self.time,
            v_max: 0.0,
            sub: None,
            reach_fresh: false,
        };
        self.kernel.each_contact(&ctx, f)
    }
}

/// A kick of `h` seconds for the particles `idx`: v += F / m h, w += T / I h.
fn kick_some(p: &mut Particles, idx: &[u32], h: f64) {
    for &i in idx {
        let i = i as usize;
        p.vel[i] += p.force[i] * (h / p.mass[i]);
        p.omega[i] += p.torque[i] * (h / p.inertia[i]);
    }
}

/// Number of removed particles.
fn count_removed(removed: &[bool]) -> usize {
    removed.iter().filter(|&&r| r).count()
}

/// The Hilbert key of a cell, 21 bits per coordinate (larger coordinates are clamped): its
/// place along the curve through the 2^21 cube's cells that steps from each cell to a face
/// neighbour. Skilling's transform of the axes into the key's "transpose" (J. Skilling 2004,
/// "Programming the Hilbert curve", AIP Conf. Proc. 707, 381), then the transpose's bits
/// interleaved as [`morton`] interleaves a cell's.
fn hilbert(x: u32, y: u32, z: u32) -> u64 {
    const BITS: u32 = 21;
    let mut a = [x.min((1 << BITS) - 1), y.min((1 << BITS) - 1), z.min((1 << BITS) - 1)];
    let m = 1u32 << (BITS - 1);
    let mut q = m;
    while q > 1 {
        let p = q - 1;
        for i in 0..3 {
            if a[i] & q != 0 {
                a[0] ^= p;
            } else {
                let t = (a[0] ^ a[i]) & p;
                a[0] ^= t;
                a[i] ^= t;
            }
        }
        q >>= 1;
    }
    a[1] ^= a[0];
    a[2] ^= a[1];
    let mut t = 0;
    let mut q = m;
    while q > 1 {
        if a[2] & q != 0 {
            t ^= q - 1;
        }
        q >>= 1;
    }
    // the transpose's bits interleaved, a[0]'s the highest of each three: a Morton key
    let [x, y, z] = a.map(|c| (c ^ t) as u64);
    morton(z, y, x)
}

#[cfg(test)]
mod tests {
    use super::hilbert;

    #[test]
    fn hilbert_keys_number_every_cell_once_and_step_to_a_face_neighbour() {
        // the 8^3 cells at the cube's corner: the curve's first 512 cells (a Morton order
        // numbers them too, but jumps between its octants)
        let mut cells: Vec<(u64, [i64; 3])> = Vec::new();
        for x in 0..8 {
            for y in 0..8 {
                for z in 0..8 {
                    cells.push((hilbert(x, y, z), [x as i64, y as i64, z as i64]));
                }
            }
        }
        cells.sort_unstable();
        assert!(cells.iter().enumerate().all(|(k, c)| c.0 == k as u64), "the keys of the corner cube are 0..512");
        for w in cells.windows(2) {
            let step: i64 = (0..3).map(|a| (w[0].1[a] - w[1].1[a]).abs()).sum();
            assert_eq!(step, 1, "cells {:?} and {:?} follow each other on the curve", w[0].1, w[1].1);
        }
        // far corners and the clamp
        assert_ne!(hilbert((1 << 21) - 1, 0, 0), hilbert(0, 0, 0));
        assert_eq!(hilbert(u32::MAX, 5, 7), hilbert((1 << 21) - 1, 5, 7));
    }
}
