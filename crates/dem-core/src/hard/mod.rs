//! The hard-sphere integrator (Richardson et al. 2011; `docs/physics.md`, "Hard spheres").
//!
//! A step of dt, in five lines:
//! 1. rebuild the neighbour list if a particle could come within reach of a pair it lacks, the
//!    reach being the distance any particle can travel in the step (speed bound x dt);
//! 2. predict, in parallel, every particle's first impact within the step with its neighbours
//!    and walls ([`toi`]);
//! 3. process the impacts in time order from a heap; each changes the two particles' velocities
//!    and spins by the eps_n / eps_t impulse, and their events are predicted again (per-particle
//!    event counters invalidate the stale ones);
//! 4. move every particle to the end of the step on its exact parabola;
//! 5. place particles stuck to walls on their walls.
//!
//! Stage times: neighbour (speed bound and rebuilds), pairs (the parallel prediction), particles
//! (the time-ordered processing), drift (the move to the end of the step).
//!
//! Between impacts a particle feels only the uniform gravity, so its motion is an exact parabola
//! and elastic runs conserve energy to round-off. Particles are advanced lazily: each keeps the
//! time of its last update.
//!
//! Inelastic collapse: an impact whose normal approach speed is below `collapse_speed` is made
//! elastic (eps_n = 1, eps_t = `collapse_eps_t`, 1 unless the scene says: a dense bed that must
//! keep its grip, a drum's, sets the material's) and counted; more than `max_collisions_per_step` impacts in one step
//! stop the run with an error naming the busiest particle.

pub mod hybrid;
pub mod toi;

use crate::diag::StageTimes;
use crate::domain::Domain;
use crate::material::{PairParams, PairTable};
use crate::neighbor::NeighborList;
use crate::sim::{StepError, Stuck};
use crate::state::{Particles, V3};
use crate::walls::{rotate, Geometry, Wall, WallMode};
use hybrid::Hybrid;
use rayon::prelude::*;
use std::collections::BinaryHeap;
use std::time::Instant;
use toi::{Gap, Hit};

/// Hard-sphere settings of a scene.
#[derive(Clone, Copy, Debug)]
pub struct HardConfig {
    /// Normal approach speed below which an impact is elastic (the collapse rule), m/s.
    pub collapse_speed: f64,
    /// Tangential restitution of the impacts the collapse rule makes elastic (1: smooth).
    pub collapse_eps_t: f64,
    /// Impacts allowed in one step before the run stops.
    pub max_collisions_per_step: u64,
}

/// Counters of a hard-sphere run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct HardCounts {
    /// Particle-particle impacts.
    pub pair: u64,
    /// Particle-wall impacts.
    pub wall: u64,
    /// Impacts made elastic by the collapse rule (included in the two above).
    pub collapsed: u64,
    /// Mid-step neighbour rebuilds (an impact raised a speed past the step's bound).
    pub resyncs: u64,
}

/// Partner code of a wall event: `WALL | w`.
const WALL: u32 = 1 << 31;
/// Partner code of a recheck event (a grazing wall search to resume).
const RECHECK: u32 = u32::MAX;

/// A predicted impact. Ordered so that `BinaryHeap` pops the earliest first (ties by particle).
#[derive(Clone, Copy, Debug)]
struct Event {
    t: f64,
    i: u32,
    other: u32,
    ci: u32,
    cj: u32,
}

impl PartialEq for Event {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == std::cmp::Ordering::Equal
    }
}
impl Eq for Event {}
impl PartialOrd for Event {
    fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
        Some(self.cmp(o))
    }
}
impl Ord for Event {
    fn cmp(&self, o: &Self) -> std::cmp::Ordering {
        o.t.total_cmp(&self.t).then(o.i.cmp(&self.i)).then(o.other.cmp(&self.other)).then(o.ci.cmp(&self.ci)).then(o.cj.cmp(&self.cj))
    }
}

/// State of the hard-sphere integrator between steps.
pub struct HardState {
    /// Settings.
    pub cfg: HardConfig,
    /// Counters.
    pub counts: HardCounts,
    nl: NeighborList,
    /// Owner i of each half-list entry (for the full neighbour set of a particle).
    owner: Vec<u32>,
    /// Time of each particle's last update, s.
    t_loc: Vec<f64>,
    /// Impacts (and other changes) of each particle, for invalidating events.
    count: Vec<u32>,
    heap: BinaryHeap<Event>,
    /// Largest squared displacement since the last build.
    disp2: f64,
    /// Speed no particle may exceed during the current step, m/s.
    v_bound: f64,
    /// The hybrid rule (`None` for pure hard spheres).
    pub(crate) hybrid: Option<Hybrid>,
}

/// Everything a prediction reads.
struct View<'a> {
    p: &'a Particles,
    t_loc: &'a [f64],
    frozen: &'a [bool],
    walls: &'a [Wall],
    domain: &'a Domain,
    g: V3,
    nl: &'a NeighborList,
    owner: &'a [u32],
    count: &'a [u32],
    table: &'a PairTable,
    hybrid: Option<&'a Hybrid>,
    /// The step's speed bound.
    v_bound: f64,
    /// Particles the hybrid sub-steps this step: they take no impacts.
    exclude: Option<&'a [bool]>,
}

impl View<'_> {
    /// Position and velocity of particle i at time t (free: parabola; frozen: straight line).
    #[inline]
    fn at(&self, i: usize, t: f64) -> (V3, V3) {
        let h = t - self.t_loc[i];
        let (x, v) = (self.p.pos[i], self.p.vel[i]);
        if self.frozen[i] {
            (x + v * h, v)
        } else {
            (x + v * h + self.g * (0.5 * h * h), v + self.g * h)
        }
    }

    fn event(&self, t: f64, i: usize, other: u32) -> Event {
        let cj = if other & WALL == 0 { self.count[other as usize] } else { 0 };
        Event { t, i: i as u32, other, ci: self.count[i], cj }
    }

    /// First impact of i with j in [t, t_end].
    fn pair(&self, i: usize, j: usize, t: f64, t_end: f64) -> Option<Event> {
        let p = self.p;
        if p.removed[j] || (self.frozen[i] && self.frozen[j]) || self.exclude.is_some_and(|x| x[j]) {
            return None;
        }
        let (xi, vi) = self.at(i, t);
        let (xj, vj) = self.at(j, t);
        let d = self.domain.delta(&xi, &xj);
        let w = vi - vj;
        let sigma = p.radius[i] + p.radius[j];
        let a = match (self.frozen[i], self.frozen[j]) {
            (false, true) => self.g,
            (true, false) => -self.g,
            _ => V3::zeros(),
        };
        // hybrid: only approaches faster than the pair's threshold are impacts
        let slow2 = match self.hybrid {
            Some(h) => {
                let (ri, rj) = (p.radius[i], p.radius[j]);
                let (mi, mj) = (p.mass[i], p.mass[j]);
                let mu = if self.frozen[j] {
                    mi
                } else if self.frozen[i] {
                    mj
                } else {
                    mi * mj / (mi + mj)
                };
                let u2 = h.threshold2(self.table.get(p.material[i], p.material[j]), mu, ri * rj / (ri + rj), ri.min(rj));
                let bound = w.norm() + a.norm() * (t_end - t);
                if bound * bound <= u2 || d.norm_squared() <= sigma * sigma {
                    return None; // too slow, or a lasting (soft) contact
                }
                u2
            }
            None => -1.0,
        };
        let tau = if self.frozen[i] == self.frozen[j] {
            toi::pair(&d, &w, sigma, t_end - t)?
        } else {
            // one stuck particle: the relative motion is a parabola
            let eval = |s: f64| {
                let r = d + w * s + a * (0.5 * s * s);
                let dist = r.norm();
                Gap { f: dist - sigma, df: (w + a * s).dot(&r) / dist.max(f64::MIN_POSITIVE) }
            };
            match toi::first_root(eval, w.norm() + a.norm() * (t_end - t), t_end - t, 1e-12 * sigma) {
                Hit::At(s) => s,
                _ => return None,
            }
        };
        if slow2 >= 0.0 {
            let r = d + w * tau + a * (0.5 * tau * tau);
            let un = (w + a * tau).dot(&r) / r.norm();
            if un * un <= slow2 {
                return None; // a soft contact
            }
        }
        Some(self.event(t + tau, i, j as u32))
    }

    /// First impact of free particle i with wall w in [t, t_end] (or a recheck time).
    fn wall(&self, i: usize, w: usize, t: f64, t_end: f64) -> Option<Event> {
        let wall = &self.walls[w];
        let (x0, v0) = self.at(i, t);
        let s = self.p.radius[i];
        let g = self.g;
        let window = t_end - t;
        let m = &wall.motion;
        // hybrid: only approaches faster than the threshold against this wall are impacts
        let slow2 = match self.hybrid {
            Some(h) => {
                let u2 = h.threshold2(self.table.wall(w, self.p.material[i]), self.p.mass[i], s, s);
                let bound = (v0 - m.velocity).norm() + g.norm() * window + wall.max_normal_speed();
                if bound * bound <= u2 || wall.at(t).closest(&x0, s).is_some_and(|sp| sp.dist <= s) {
                    return None; // too slow, or a lasting (soft) contact
                }
                u2
            }
            None => -1.0,
        };
        let fast = |un: f64| slow2 < 0.0 || un * un > slow2;
        if matches!(wall.geometry, Geometry::Plane) && m.amplitude == 0.0 {
            // gap along the normal: a quadratic (the plane's spin does not move its surface)
            let o = wall.origin_at(t);
            let h0 = (x0 - o).dot(&wall.orient);
            let side = if h0 >= 0.0 { 1.0 } else { -1.0 };
            let n = wall.orient * side;
            let tau = toi::quadratic_gap(0.5 * g.dot(&n), (v0 - m.velocity).dot(&n), h0.abs() - s, window)?;
            return fast((v0 + g * tau - m.velocity).dot(&n)).then(|| self.event(t + tau, i, WALL | w as u32));
        }
        let eval = |tau: f64| {
            let x = x0 + v0 * tau + g * (0.5 * tau * tau);
            let at = wall.at(t + tau);
            match at.closest(&x, f64::INFINITY) {
                Some(sp) => Gap { f: sp.dist - s, df: (v0 + g * tau - at.velocity).dot(&sp.normal) },
                None => Gap { f: f64::INFINITY, df: 0.0 },
            }
        };
        let lipschitz = v0.norm() + g.norm() * window + wall.max_normal_speed();
        match toi::first_root(eval, lipschitz, window, 1e-12 * s) {
            Hit::At(tau) => fast(eval(tau).df).then(|| self.event(t + tau, i, WALL | w as u32)),
            Hit::Recheck(tau) => {
                // a particle grazing a curved wall (within 1e-3 radii, e.g. carried round a drum)
                // would make the search creep on by conservative advancement until the cap. Hybrid:
                // closing slower than the threshold, it is a soft contact in the making. Hard
                // spheres: closing, it is an impact now (1e-3 radii early); not closing, the wall
                // is left alone for the rest of the step (the next step's search starts afresh)
                let gap = eval(tau);
                if gap.f <= 1e-3 * s {
                    if slow2 >= 0.0 && !fast(gap.df) {
                        return None;
                    }
                    if slow2 < 0.0 {
                        return (gap.df < 0.0).then(|| self.event(t + tau, i, WALL | w as u32));
                    }
                }
                Some(self.event(t + tau, i, RECHECK))
            }
            Hit::None => None,
        }
    }

    /// Every first impact of particle i from time t on: with the partners of its half-list row
    /// (`all` false: j > i only, for the start-of-step sweep) or all its neighbours, and walls.
    fn particle(&self, i: usize, t: f64, t_end: f64, all: bool, out: &mut Vec<Event>) {
        if self.p.removed[i] || self.exclude.is_some_and(|x| x[i]) {
            return;
        }
        let mut all = all;
        let mut pairs = true;
        if let Some(h) = self.hybrid {
            // no approach of i can reach the lowest threshold within the step
            let s = self.p.vel[i].norm();
            if s + self.v_bound <= h.floor {
                return;
            }
            // in the field-free drift no pair of two particles each slower than half the lowest
            // threshold is an impact: the start-of-step sweep predicts a pair from its faster
            // member(s), with all of its neighbours
            pairs = all || s > 0.5 * h.floor;
            all |= pairs;
        }
        let nl = self.nl;
        if pairs {
            for &j in &nl.nbr[nl.start[i] as usize..nl.start[i + 1] as usize] {
                out.extend(self.pair(i, j as usize, t, t_end));
            }
        }
        if all {
            for &e in &nl.rev_entry[nl.rev_start[i] as usize..nl.rev_start[i + 1] as usize] {
                out.extend(self.pair(i, self.owner[e as usize] as usize, t, t_end));
            }
        }
        if !self.frozen[i] {
            for &w in &nl.wall_ids[nl.wall_start[i] as usize..nl.wall_start[i + 1] as usize] {
                out.extend(self.wall(i, w as usize, t, t_end));
            }
        }
    }
}

impl HardState {
    /// A fresh state for n particles.
    pub fn new(cfg: HardConfig, skin: f64, n: usize) -> Self {
        HardState {
            cfg,
            counts: HardCounts::default(),
            nl: NeighborList::new(skin).with_reverse(true),
            owner: vec![],
            t_loc: vec![0.0; n],
            count: vec![0; n],
            heap: BinaryHeap::new(),
            disp2: f64::INFINITY,
            v_bound: 0.0,
            hybrid: None,
        }
    }

    /// Forces a neighbour-list rebuild before the next step (the state was edited).
    pub fn invalidate(&mut self) {
        self.disp2 = f64::INFINITY;
    }

    /// Neighbour-list builds so far.
    pub fn builds(&self) -> u64 {
        self.nl.builds
    }
}

/// The mutable world a step works on (borrowed from the `Simulation`).
pub(crate) struct World<'a> {
    pub p: &'a mut Particles,
    pub walls: &'a [Wall],
    pub domain: &'a Domain,
    pub table: &'a PairTable,
    pub gravity: V3,
    pub frozen: &'a mut Vec<bool>,
    pub stuck: &'a mut Vec<Option<Stuck>>,
    pub stuck_list: &'a mut Vec<usize>,
    /// Particles the hybrid sub-steps this step (no impacts), if any.
    pub exclude: Option<&'a [bool]>,
}

impl HardState {
    fn view<'a>(&'a self, w: &'a World) -> View<'a> {
        View {
            p: w.p,
            t_loc: &self.t_loc,
            frozen: w.frozen,
            walls: w.walls,
            domain: w.domain,
            g: w.gravity,
            nl: &self.nl,
            owner: &self.owner,
            count: &self.count,
            table: w.table,
            hybrid: self.hybrid.as_ref(),
            v_bound: self.v_bound,
            exclude: w.exclude,
        }
    }

    /// Moves particle i to time t.
    fn advance(&mut self, w: &mut World, i: usize, t: f64) {
        let h = t - self.t_loc[i];
        if h != 0.0 && !w.p.removed[i] {
            let v = w.p.vel[i];
            if w.frozen[i] {
                w.p.pos[i] += v * h;
            } else {
                w.p.pos[i] += v * h + w.gravity * (0.5 * h * h);
                w.p.vel[i] = v + w.gravity * h;
            }
        }
        self.t_loc[i] = t;
    }

    /// Speed bound for a step of dt starting now: headroom over the fastest particle, plus what
    /// gravity and the walls can add within the step.
    fn speed_bound(w: &World, dt: f64) -> f64 {
        let v_max = w.p.vel.par_iter().with_min_len(4096).map(|v| v.norm_squared()).reduce(|| 0.0, f64::max).sqrt();
        let v_wall = w.walls.iter().map(|x| x.max_normal_speed()).fold(0.0, f64::max);
        1.25 * v_max + w.gravity.norm() * dt + 2.0 * v_wall
    }

    /// Rebuilds the neighbour list at the particles' current positions (all at time t).
    fn rebuild(&mut self, w: &World, t: f64) {
        self.nl.build(&w.p.pos, &w.p.radius, w.domain, w.walls, t, &w.p.removed);
        let n = w.p.len();
        self.owner.clear();
        self.owner.reserve(self.nl.nbr.len());
        for i in 0..n {
            let k = (self.nl.start[i + 1] - self.nl.start[i]) as usize;
            self.owner.extend(std::iter::repeat_n(i as u32, k));
        }
        self.disp2 = 0.0;
    }

    /// Predicts every particle's impacts in [t, t_end] into a fresh heap (all particles at t).
    fn predict_all(&mut self, w: &World, t: f64, t_end: f64) {
        let v = self.view(w);
        let events: Vec<Event> = (0..w.p.len())
            .into_par_iter()
            .with_min_len(512)
            .fold(Vec::new, |mut out, i| {
                v.particle(i, t, t_end, false, &mut out);
                out
            })
            .flatten()
            .collect();
        self.heap = BinaryHeap::from(events);
    }

    /// Re-predicts particle i's impacts from time t.
    fn repredict(&mut self, w: &World, i: usize, t: f64, t_end: f64, buf: &mut Vec<Event>) {
        buf.clear();
        self.view(w).particle(i, t, t_end, true, buf);
        self.heap.extend(buf.drain(..));
    }

    /// One step from t0 to t1 (= t0 + dt up to round-off).
    pub(crate) fn step(&mut self, w: &mut World, t0: f64, t1: f64, dt: f64, step: u64, times: &mut StageTimes) -> Result<(), StepError> {
        let clock = Instant::now();
        let n = w.p.len();
        if self.t_loc.len() != n {
            self.t_loc = vec![t0; n];
            self.count = vec![0; n];
        }
        self.v_bound = Self::speed_bound(w, dt);
        let wall_disp = if w.walls.is_empty() { 0.0 } else { self.nl.wall_drift(w.walls, t0) };
        let widened = self.nl.widen_for(self.v_bound * dt);
        if widened || self.nl.stale(self.disp2, wall_disp, self.v_bound * dt, n) {
            self.rebuild(w, t0);
        }
        let built = Instant::now();
        times.neighbor += (built - clock).as_secs_f64();
        self.t_loc.iter_mut().for_each(|t| *t = t0);
        self.predict_all(w, t0, t1);
        let predicted = Instant::now();
        times.pairs += (predicted - built).as_secs_f64();
        let mut buf = Vec::new();
        let mut done = 0u64;
        while let Some(e) = self.heap.pop() {
            let i = e.i as usize;
            if self.count[i] != e.ci || w.p.removed[i] {
                continue;
            }
            if e.other == RECHECK {
                // a resumed grazing search counts against the cap too, so no step can spin forever
                done += 1;
                if done > self.cfg.max_collisions_per_step {
                    return Err(StepError::TooManyCollisions {
                        step: step + 1,
                        time: e.t,
                        cap: self.cfg.max_collisions_per_step,
                        id: w.p.id[i],
                        partner: "a grazing wall".into(),
                    });
                }
                self.advance(w, i, e.t);
                self.repredict(w, i, e.t, t1, &mut buf);
                continue;
            }
            let is_wall = e.other & WALL != 0;
            if !is_wall && (self.count[e.other as usize] != e.cj || w.p.removed[e.other as usize]) {
                continue;
            }
            done += 1;
            if done > self.cfg.max_collisions_per_step {
                let partner = if is_wall {
                    format!("wall {}", w.walls[(e.other & !WALL) as usize].name)
                } else {
                    format!("particle {}", w.p.id[e.other as usize])
                };
                return Err(StepError::TooManyCollisions {
                    step: step + 1,
                    time: e.t,
                    cap: self.cfg.max_collisions_per_step,
                    id: w.p.id[i],
                    partner,
                });
            }
            self.advance(w, i, e.t);
            let fast = if is_wall {
                self.wall_impact(w, i, (e.other & !WALL) as usize, e.t)
            } else {
                let j = e.other as usize;
                self.advance(w, j, e.t);
                self.pair_impact(w, i, j)
            };
            if fast {
                // a speed rose past the bound the neighbour list was checked with: bring everyone to
                // e.t, rebuild, predict afresh
                self.counts.resyncs += 1;
                for k in 0..n {
                    self.advance(w, k, e.t);
                }
                self.v_bound = Self::speed_bound(w, t1 - e.t);
                self.nl.widen_for(self.v_bound * (t1 - e.t));
                self.rebuild(w, e.t);
                self.predict_all(w, e.t, t1);
                continue;
            }
            self.repredict(w, i, e.t, t1, &mut buf);
            if !is_wall {
                self.repredict(w, e.other as usize, e.t, t1, &mut buf);
            }
        }
        let processed = Instant::now();
        times.particles += (processed - predicted).as_secs_f64();
        // to the end of the step
        let (g, domain) = (w.gravity, w.domain);
        let x_ref = self.nl.reference();
        let p = &mut *w.p;
        let frozen = &*w.frozen;
        let t_loc = &self.t_loc;
        // the move, the displacement since the last build, and the first non-finite particle, in one pass
        let (disp2, bad) = p
            .pos
            .par_iter_mut()
            .zip(p.vel.par_iter_mut())
            .enumerate()
            .with_min_len(4096)
            .map(|(i, (x, v))| {
                if p.removed[i] {
                    return (0.0, usize::MAX);
                }
                // a particle untouched since the step began moves by exactly dt (t1 - t0 can differ
                // from dt by round-off), so a hybrid step without impacts is the soft leapfrog's
                let h = if t_loc[i] == t0 { dt } else { t1 - t_loc[i] };
                if frozen[i] {
                    *x += *v * h;
                } else {
                    *x += *v * h + g * (0.5 * h * h);
                    *v += g * h;
                }
                domain.wrap(x);
                let bad = if x.iter().chain(v.iter()).all(|c| c.is_finite()) { usize::MAX } else { i };
                let d2 = if x_ref.len() == t_loc.len() { domain.delta(x, &x_ref[i]).norm_squared() } else { f64::INFINITY };
                (d2, bad)
            })
            .reduce(|| (0.0, usize::MAX), |a, b| (a.0.max(b.0), a.1.min(b.1)));
        self.t_loc.iter_mut().for_each(|t| *t = t1);
        let mut disp2 = disp2;
        // stuck particles sit exactly where their walls have carried them
        for &i in w.stuck_list.iter() {
            let Some(st) = Stuck::of(w.stuck, i) else { continue };
            let wall = &w.walls[st.wall];
            let at = wall.at(t1);
            let x = at.origin + rotate(&st.local, &wall.orient, wall.angle_at(t1));
            if x_ref.len() == p.len() {
                disp2 = disp2.max(domain.delta(&x, &x_ref[i]).norm_squared());
            }
            p.pos[i] = x;
            p.vel[i] = at.velocity_at(&x);
            p.omega[i] = at.spin;
        }
        self.disp2 = disp2;
        times.drift += processed.elapsed().as_secs_f64();
        if bad != usize::MAX {
            return Err(StepError::NonFinite { id: p.id[bad], step: step + 1, time: t1, dt, safe: 0.25 * dt });
        }
        Ok(())
    }

    /// The impulse from its normal and tangential parts. Under the hybrid rule the tangential part
    /// is limited to mu_s times the normal one (Coulomb sliding during the impact, as the soft
    /// contacts' friction limits their tangential force); pure hard spheres use eps_t alone.
    #[inline]
    fn coulomb(&self, j_n: V3, j_t: V3, mu_s: f64) -> V3 {
        if self.hybrid.is_none() {
            return j_n + j_t;
        }
        j_n + capped(j_t, mu_s * j_n.norm())
    }

    /// Under the hybrid rule, the angular impulse of rolling and twisting resistance in an impact:
    /// the soft contacts' limited springs give at most mu_r R* |F_N| (rolling, against the relative
    /// spin perpendicular to n) and mu_t R* |F_N| (twisting, about n) over a contact, so an impact
    /// with normal impulse `j_n` takes at most mu_r R* j_n and mu_t R* j_n, and no more than
    /// stops the relative rolling and twist (`w_rel` = w_i - w_j after the linear impulse,
    /// `inv_i` the sum of the inverse moments of inertia). Returns the angular impulse on i (minus
    /// it acts on j: a couple, so momentum and angular momentum are kept). Pure hard spheres: zero.
    fn resistance(&self, w_rel: V3, n: V3, inv_i: f64, j_n: f64, r_eff: f64, pp: &PairParams) -> V3 {
        if self.hybrid.is_none() || inv_i <= 0.0 {
            return V3::zeros();
        }
        let twist = n * w_rel.dot(&n);
        capped((w_rel - twist) * (-1.0 / inv_i), pp.mu_r * r_eff * j_n) + capped(twist * (-1.0 / inv_i), pp.mu_t * r_eff * j_n)
    }

    /// The eps_n / eps_t impulse between particles i and j (both at the impact time). A stuck
    /// particle has infinite mass. Returns true if a speed now exceeds the step's bound.
    fn pair_impact(&mut self, w: &mut World, i: usize, j: usize) -> bool {
        let p = &mut *w.p;
        let d = w.domain.delta(&p.pos[i], &p.pos[j]);
        let n = d / d.norm();
        let (si, sj) = (p.radius[i], p.radius[j]);
        let u = p.vel[i] - p.vel[j] - (p.omega[i] * si + p.omega[j] * sj).cross(&n);
        let un = u.dot(&n);
        self.count[i] += 1;
        self.count[j] += 1;
        if un >= 0.0 {
            return false; // separating already (round-off at a touching pair)
        }
        self.counts.pair += 1;
        let pp = w.table.get(p.material[i], p.material[j]);
        let (mut en, mut et) = (pp.restitution, pp.eps_t);
        if -un < self.cfg.collapse_speed {
            (en, et) = (1.0, self.cfg.collapse_eps_t);
            self.counts.collapsed += 1;
        }
        let inv = |k: usize| {
            if w.frozen[k] {
                (0.0, 0.0)
            } else {
                (1.0 / p.mass[k], 1.0 / p.inertia[k])
            }
        };
        let ((mi, ii), (mj, ij)) = (inv(i), inv(j));
        let inv_n = mi + mj;
        let inv_t = inv_n + si * si * ii + sj * sj * ij;
        let u_n = n * un;
        let u_t = u - u_n;
        let jimp = self.coulomb(u_n * (-(1.0 + en) / inv_n), u_t * (-(1.0 - et) / inv_t), pp.mu_s);
        p.vel[i] += jimp * mi;
        p.vel[j] -= jimp * mj;
        p.omega[i] += (n * -si).cross(&jimp) * ii;
        p.omega[j] += (n * sj).cross(&-jimp) * ij;
        let l = self.resistance(p.omega[i] - p.omega[j], n, ii + ij, jimp.dot(&n).abs(), si * sj / (si + sj), pp);
        p.omega[i] += l * ii;
        p.omega[j] -= l * ij;
        p.vel[i].norm() > self.v_bound || p.vel[j].norm() > self.v_bound
    }

    /// The impulse of wall `k` on particle i (infinite mass; sticking and removal by the wall's
    /// mode). Returns true if the particle's speed now exceeds the step's bound.
    fn wall_impact(&mut self, w: &mut World, i: usize, k: usize, t: f64) -> bool {
        let wall = &w.walls[k];
        let at = wall.at(t);
        let p = &mut *w.p;
        self.count[i] += 1;
        let Some(sp) = at.closest(&p.pos[i], f64::INFINITY) else {
            return false;
        };
        let n = sp.normal;
        let s = p.radius[i];
        let vw = at.velocity_at(&sp.point);
        let u = p.vel[i] - (p.omega[i] * s).cross(&n) - vw;
        let un = u.dot(&n);
        if un >= 0.0 {
            return false;
        }
        self.counts.wall += 1;
        match wall.mode() {
            WallMode::Destroy => {
                p.removed[i] = true;
                p.vel[i] = V3::zeros();
                p.omega[i] = V3::zeros();
                w.frozen[i] = true;
                return false;
            }
            WallMode::Stick => {
                w.frozen[i] = true;
                Stuck::put(w.stuck, p.len(), i, Stuck::at(k, wall, at.origin, t, p.pos[i]));
                w.stuck_list.push(i);
                p.vel[i] = at.velocity_at(&p.pos[i]);
                p.omega[i] = at.spin;
                return p.vel[i].norm() > self.v_bound;
            }
            WallMode::Contact => {}
        }
        let pp = w.table.wall(k, p.material[i]);
        let (mut en, mut et) = (pp.restitution, pp.eps_t);
        if -un < self.cfg.collapse_speed {
            (en, et) = (1.0, self.cfg.collapse_eps_t);
            self.counts.collapsed += 1;
        }
        let (mi, ii) = (1.0 / p.mass[i], 1.0 / p.inertia[i]);
        let inv_t = mi + s * s * ii;
        let u_n = n * un;
        let u_t = u - u_n;
        let jimp = self.coulomb(u_n * (-(1.0 + en) / mi), u_t * (-(1.0 - et) / inv_t), pp.mu_s);
        p.vel[i] += jimp * mi;
        p.omega[i] += (n * -s).cross(&jimp) * ii;
        let l = self.resistance(p.omega[i] - at.spin, n, ii, jimp.dot(&n).abs(), s, pp);
        p.omega[i] += l * ii;
        p.vel[i].norm() > self.v_bound
    }
}

/// `v` shortened to length `cap` if longer (the limit of a frictional or resisting impulse).
#[inline]
fn capped(v: V3, cap: f64) -> V3 {
    let len = v.norm();
    if len > cap {
        v * (cap / len)
    } else {
        v
    }
}
