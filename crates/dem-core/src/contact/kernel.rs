//! The contact kernel: every pair and wall contact of one step, monomorphised per law combination.

use super::batch::{self, Batch, Reach, LANES};
use super::laws::*;
use crate::diag::StageTimes;
use crate::domain::Domain;
use crate::hard::hybrid::Hybrid;
use crate::integrate::ss;
use crate::material::{NormalLaw, Overflow, PairParams, PairTable};
use crate::neighbor::{NeighborList, OldList, Renumbering};
use crate::state::V3;
use crate::team::Team;
use crate::walls::{Placed, SurfacePoint, Wall};
use std::time::Instant;

/// Particles per block of the pair pass ([`crate::neighbor::PAIR_BLOCK`]).
const CHUNK: usize = crate::neighbor::PAIR_BLOCK;

thread_local! {
    /// A thread's batch, kept from block to block: a new one (20 kB) at each block of the batched
    /// pair pass cost 2% of the dilute start of the settle scene in allocation and copies.
    static BATCH: std::cell::Cell<Option<Box<Batch>>> = const { std::cell::Cell::new(None) };
}

/// Particles per task of pass 2 (its sums do not depend on how it is cut). 1024 against 256: the
/// pass 4% cheaper on one thread (segment C of the settle scene) and no dearer on two (segments
/// A and C), though the cost per particle varies (cross-block pairs; then wall contacts too).
const FINISH_TASK: usize = 1024;

/// Particles of a task whose sums pass 2 completes before it kicks them, so that the sums are
/// still in a near cache for the kicks. Runs of 128 against whole tasks: the pass 8% cheaper in
/// segment C of the settle scene, 14% in segment A, when it summed every particle (Zen 3,
/// 2026-12-22). Since it sums only the particles on the neighbour list's `special` list (about
/// 30% of them in a packed pile) a run's fixed costs weigh more: on Zen 2 (2026-12-24) runs of
/// 512 made the pass 2-6% cheaper than runs of 128 in segments B, C and D, runs of 256 2-3%,
/// whole tasks (1024) the same as 512 within the noise.
const FINISH_RUN: usize = 512;

/// What the force pass reads.
pub struct ForceCtx<'a> {
    /// Particles that take part in no pair although the list holds them (removed since its last
    /// build), if any.
    pub inert: Option<&'a [bool]>,
    /// The threads that share the pass out.
    pub team: &'a Team,
    /// Positions at the force time.
    pub pos: &'a [V3],
    /// Velocities used by the dashpots and springs (the predicted full-step velocities).
    pub vel: &'a [V3],
    /// Angular velocities, likewise.
    pub omega: &'a [V3],
    /// Radii.
    pub radius: &'a [f64],
    /// Masses.
    pub mass: &'a [f64],
    /// Material indices.
    pub material: &'a [u32],
    /// The neighbour list (current).
    pub nl: &'a NeighborList,
    /// Walls.
    pub walls: &'a [Wall],
    /// Periodic box.
    pub domain: &'a Domain,
    /// Pair parameters.
    pub table: &'a PairTable,
    /// Uniform gravity, m/s^2.
    pub gravity: V3,
    /// Step, s.
    pub dt: f64,
    /// Time of the force evaluation, s.
    pub t: f64,
    /// Largest particle speed, m/s: pairs closer than s_p + s_n + v_max dt are tested, so a contact
    /// that begins within the step is found ([`Normal::window`]).
    pub v_max: f64,
    /// The hybrid's sub-stepped particles and their sub-step, if any
    /// ([`crate::hard::hybrid`], "Sub-steps"): a pair with one of them advances its springs by the
    /// sub-step and is a soft contact however fast it closes.
    pub sub: Option<(&'a [bool], f64)>,
    /// The last particle pass wrote the reach records ([`FinishCtx::reach_next`]) and nothing
    /// has moved the particles since: the batched pass takes them rather than compute them.
    pub reach_fresh: bool,
}

/// What pass 2 does after summing the forces.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Finish {
    /// Nothing (the initial force evaluation).
    None,
    /// The closing half kick of the step: v += F/m dt/2, w += T/I dt/2.
    Kick,
    /// The closing half kick, then the next step's opening half kick and drift, so consecutive
    /// steps need no separate drift pass.
    KickDrift,
}

/// Read-only inputs of pass 2.
pub struct FinishCtx<'a> {
    /// The threads that share the pass out.
    pub team: &'a Team,
    /// Radii.
    pub radius: &'a [f64],
    /// Masses.
    pub mass: &'a [f64],
    /// Moments of inertia.
    pub inertia: &'a [f64],
    /// Neighbour list of pass 1.
    pub nl: &'a NeighborList,
    /// Box.
    pub domain: &'a Domain,
    /// Uniform gravity.
    pub gravity: V3,
    /// Step, s (0: the springs are not stretched).
    pub dt: f64,
    /// Integrator work after the sums.
    pub mode: Finish,
    /// Predict the dashpot velocities for the next step.
    pub predict: bool,
    /// Particles the integrator leaves alone (stuck to a wall or removed), if any.
    pub frozen: Option<&'a [bool]>,
    /// Forces and torques of the scene's force modules (self-gravity, bonds, cohesion), if any.
    pub extra: Option<(&'a [V3], &'a [V3])>,
    /// Write the next pair pass's reach records (a batched kernel only): set with a
    /// [`Finish::KickDrift`] after which nothing moves the particles before that pass.
    pub reach_next: bool,
}

/// State pass 2 writes.
pub struct FinishState<'a> {
    /// Positions.
    pub pos: &'a mut [V3],
    /// Velocities.
    pub vel: &'a mut [V3],
    /// Angular velocities.
    pub omega: &'a mut [V3],
    /// Forces (written).
    pub force: &'a mut [V3],
    /// Torques (written).
    pub torque: &'a mut [V3],
    /// Velocities the dashpots see (read; written for the next step after a drift).
    pub vp: &'a mut [V3],
    /// Angular velocities the dashpots see.
    pub wp: &'a mut [V3],
    /// Positions at the last neighbour build.
    pub x_ref: &'a [V3],
}

/// What pass 2 reports.
#[derive(Clone, Copy, Debug)]
pub struct FinishOut {
    /// First particle whose state is not finite.
    pub bad: Option<usize>,
    /// Largest dashpot speed after a drift, m/s.
    pub v_max: f64,
    /// Largest squared displacement since the last neighbour build after a drift, m^2.
    pub max_disp2: f64,
}

/// Splits `s` into consecutive chunks of the given sizes, as they are taken (the two passes split
/// fifteen arrays every step: a vector of chunks for each cost some 3 us of a 410 us step).
pub(crate) fn split_chunks<T>(mut s: &mut [T], sizes: impl Iterator<Item = usize>) -> impl Iterator<Item = &mut [T]> {
    sizes.map(move |len| {
        let (a, b) = std::mem::take(&mut s).split_at_mut(len);
        s = b;
        a
    })
}

/// One contact, for diagnostics and the Python `contacts()`.
#[derive(Clone, Copy, Debug)]
pub struct ContactRecord {
    /// Particle slot p.
    pub i: u32,
    /// Partner slot n, or the wall index when `wall` is true.
    pub j: u32,
    /// True for a wall contact.
    pub wall: bool,
    /// Overlap, m.
    pub overlap: f64,
    /// Force on p, N.
    pub force: V3,
    /// Elastic energy of the contact, J.
    pub energy: f64,
}

/// The per-scene contact kernel behind one virtual call per step.
pub trait StepKernel: Send + Sync {
    /// Pass 1: every pair and wall contact force, into the kernel's pair buffers and block sums.
    /// Returns the first pair (lowest i, then j) overlapping by more than
    /// [`crate::OVERLAP_LIMIT`] of its smaller radius, if any: the step is unstable.
    ///
    /// Each block's sums go into `sums` (force, torque), which pass 2 completes.
    fn pairs(&mut self, ctx: &ForceCtx, sums: (&mut [V3], &mut [V3]), times: &mut StageTimes) -> Option<(u32, u32)>;
    /// Pass 2, per particle: gravity, the records of pairs from earlier blocks and the block sums
    /// (its own pairs and wall contacts) in a fixed order into
    /// `force` and `torque`, then the integrator's kicks and drift as `mode` says.
    fn finish(&mut self, ctx: &FinishCtx, st: FinishState, times: &mut StageTimes) -> FinishOut;
    /// Carries contact history over a neighbour-list rebuild.
    fn carry_history(&mut self, nl: &NeighborList, old: &OldList);
    /// Carries contact history over a renumbering of the particles ([`NeighborList::renumber`]).
    fn renumber_history(&mut self, r: &Renumbering);
    /// Every current contact with its force and elastic energy, each handed to `f` in turn (no
    /// state is changed).
    fn each_contact(&self, ctx: &ForceCtx, f: &mut dyn FnMut(ContactRecord));
    /// The contact forces and torques of the hybrid's sub-stepped particles `active` at a
    /// sub-step (`ctx.sub` names them and the sub-step): the pairs `entries` (owner, partner and
    /// list entry of every pair with an active member) and the active particles' walls, springs
    /// advanced by the sub-step; written to `force` and `torque` of the active particles (the
    /// uniform field and `extra` included), the other particles' left alone.
    #[allow(clippy::too_many_arguments)]
    fn sub_forces(
        &mut self,
        ctx: &ForceCtx,
        entries: &[[u32; 3]],
        active: &[u32],
        extra: Option<(&[V3], &[V3])>,
        force: &mut [V3],
        torque: &mut [V3],
    );
    /// The law combination, e.g. "hooke + tangential spring".
    fn describe(&self) -> String;
    /// Bytes of history per pair entry.
    fn history_bytes(&self) -> usize;
    /// The history of every listed pair and wall candidate, as (i, j or wall, wall?, touching?,
    /// numbers), for checkpoints; empty when the laws keep none.
    fn save_history(&self, nl: &NeighborList) -> Vec<HistoryRecord>;
    /// Restores saved history onto a freshly built list (entries absent from `records` start
    /// fresh).
    fn load_history(&mut self, nl: &NeighborList, records: &[HistoryRecord]);
    /// Switches the hybrid rule on: a pair that touches only within the step (no overlap at the
    /// force time) while approaching or separating faster than its threshold gets no force.
    fn set_hybrid(&mut self, rule: Hybrid);
    /// Uses the batched pair pass where the laws allow it (the default), or the scalar one
    /// (for the test that they agree bit for bit).
    fn set_batched(&mut self, on: bool);
}

/// One pair's or wall contact's saved history.
#[derive(Clone, Debug, PartialEq)]
pub struct HistoryRecord {
    /// Particle slot.
    pub i: u32,
    /// Partner slot, or wall index.
    pub j: u32,
    /// A wall contact.
    pub wall: bool,
    /// The wall contact was touching (its history is reset when it ends).
    pub touching: bool,
    /// The history's numbers.
    pub values: Vec<f64>,
}

fn put_hist<T: Tangential, R: Rolling, W: Twisting>(h: &Hist<T, R, W>) -> Vec<f64> {
    let mut v = Vec::with_capacity(<T::History as Flat>::LEN + <R::History as Flat>::LEN + <W::History as Flat>::LEN);
    h.0.put(&mut v);
    h.1.put(&mut v);
    h.2.put(&mut v);
    v
}

fn get_hist<T: Tangential, R: Rolling, W: Twisting>(v: &[f64]) -> Hist<T, R, W> {
    let (a, b) = (<T::History as Flat>::LEN, <R::History as Flat>::LEN);
    (T::History::get(&v[..a]), R::History::get(&v[a..a + b]), W::History::get(&v[a + b..]))
}

#[derive(Clone, Copy, Default)]
struct PairOut {
    /// Force on i (minus it acts on j).
    f: V3,
    /// Torque on j.
    tj: V3,
}

type Hist<T, R, W> = (<T as Tangential>::History, <R as Rolling>::History, <W as Twisting>::History);

#[derive(Clone, Copy)]
struct Laws<N, T, R, W> {
    normal: N,
    tan: T,
    roll: R,
    twist: W,
    /// Under the hybrid rule, approaches and separations faster than their threshold are the
    /// event-driven drift's impulses: no window force for them.
    hybrid: Option<Hybrid>,
}

struct Kernel<N: Normal, T: Tangential, R: Rolling, W: Twisting> {
    laws: Laws<N, T, R, W>,
    names: [&'static str; 4],
    /// Use the batched pair pass where it covers the laws.
    batch: bool,
    pair_hist: Vec<Hist<T, R, W>>,
    /// The cross entries' forces and whether each pair touches, by slot
    /// ([`NeighborList::out_shift`]): the pair pass writes them, the particle pass adds them.
    pair_out: Vec<PairOut>,
    touch: Vec<bool>,
    wall_hist: Vec<Hist<T, R, W>>,
    wall_touch: Vec<bool>,
    /// The batched pass's positions and reach radii ([`reach_radii`], or the particle pass's).
    reach: Vec<Reach>,
}

/// One particle as a wall contact sees it.
struct Body {
    x: V3,
    v: V3,
    w: V3,
    r: f64,
    m: f64,
    mat: u32,
}

/// Result of one contact evaluation on p: force, torque on p, torque on n.
struct Out {
    f: V3,
    tp: V3,
    tn: V3,
    energy: f64,
}

impl<N: Normal, T: Tangential, R: Rolling, W: Twisting> Laws<N, T, R, W> {
    /// One contact: the laws of `docs/physics.md` between p and n (or a wall point).
    /// `l_p`, `l_n` are the moment arms to the contact point; torques follow
    /// M_p = -l_p (n x F_T) + M_roll + M_twist and M_n = -l_n (n x F_T) - M_roll - M_twist.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn contact(
        &self,
        n: V3,
        x: f64,
        l_p: f64,
        l_n: f64,
        dv: V3,
        w_p: V3,
        w_n: V3,
        r_eff: f64,
        mu: f64,
        r_min: f64,
        dt: f64,
        h: &mut Hist<T, R, W>,
        p: &PairParams,
        want_energy: bool,
        impacts: bool,
    ) -> Option<Out> {
        let u = dv + n.cross(&w_p) * l_p + n.cross(&w_n) * l_n;
        let vn = u.dot(&n);
        // overlap at the window edges t -+ dt/2 (it grows at the rate -vn)
        let (x0, x1) = (x + 0.5 * vn * dt, x - 0.5 * vn * dt);
        let nf = if x0 >= 0.0 && x1 >= 0.0 && x > 0.0 {
            self.normal.force(x, vn, r_eff, mu, p)
        } else if x0.max(x1) > 0.0 && dt > 0.0 {
            if let Some(h) = self.hybrid.as_ref().filter(|_| impacts) {
                if x <= 0.0 && vn * vn > h.threshold2(p, mu, r_eff, r_min) {
                    return None; // an impact of the drift, just before or after it
                }
            }
            self.normal.window(x0, x1, dt, r_eff, mu, p)
        } else {
            return None;
        };
        let u_t = u - n * vn;
        let g = Geom { n, overlap: x, u, w_rel: w_p - w_n, r_eff, mu, dt };
        let ft = self.tan.force(&g, u_t, &nf, &mut h.0, p);
        let m = self.roll.torque(&g, &nf, &mut h.1, p) + self.twist.torque(&g, &nf, &mut h.2, p);
        let nxft = n.cross(&ft);
        let energy = if want_energy {
            self.normal.energy(x, r_eff, p) + self.tan.energy(&h.0, &nf) + self.roll.energy(&h.1, &g, &nf, p) + self.twist.energy(&h.2, &g, &nf, p)
        } else {
            0.0
        };
        Some(Out { f: n * nf.f + ft, tp: m - nxft * l_p, tn: -m - nxft * l_n, energy })
    }

    /// Pair i-j geometry: `Some((n, overlap, l_p, l_n))` when touching or about to touch within
    /// the step (the overlap may then be negative). `INERT`: the scene has particles removed
    /// since the list's build ([`ForceCtx::inert`]); a parameter, so the pair pass of every other
    /// step pays nothing for the test.
    #[inline(always)]
    fn pair_geom<const INERT: bool>(ctx: &ForceCtx, i: usize, j: usize) -> Option<(V3, f64, f64, f64)> {
        if INERT {
            if let Some(r) = ctx.inert {
                if r[i] | r[j] {
                    return None;
                }
            }
        }
        let d = ctx.domain.delta(&ctx.pos[i], &ctx.pos[j]);
        let r2 = d.norm_squared();
        let rs = ctx.radius[i] + ctx.radius[j];
        let reach = rs + ctx.v_max * ctx.dt;
        if r2 >= reach * reach {
            return None;
        }
        let dist = r2.sqrt();
        // 1/dist as dist / r2: the division then runs beside the root instead of after it
        let n = if dist > 0.0 { d * (dist * (1.0 / r2)) } else { V3::z() };
        let x = rs - dist;
        Some((n, x, ctx.radius[i] - 0.5 * x, ctx.radius[j] - 0.5 * x))
    }

    /// Pass 1 over block `c` of the pair pass: its pairs' forces, summed into the block's
    /// particles (`af`, `at`), with a record for each pair reaching past the block.
    #[allow(clippy::too_many_arguments)]
    #[inline(always)]
    fn pair_block<const INERT: bool>(
        &self,
        ctx: &ForceCtx,
        c: usize,
        n: usize,
        h: &mut [Hist<T, R, W>],
        o: &mut [PairOut],
        t: &mut [bool],
        af: &mut [V3],
        at: &mut [V3],
    ) -> Option<(u32, u32)> {
        let nl = ctx.nl;
        let c0 = c * CHUNK;
        let c1 = (c0 + CHUNK).min(n);
        let base = nl.start[c0] as usize;
        // the block's slots: a cross entry's flag is set where the pair touches
        let slot0 = nl.block_slot[c] as usize;
        t.fill(false);
        af.fill(V3::zeros());
        at.fill(V3::zeros());
        let mut deep: Option<(u32, u32)> = None;
        for i in c0..c1 {
            for e in nl.start[i] as usize..nl.start[i + 1] as usize {
                let j = nl.nbr[e] as usize;
                let kk = e - base;
                let geom = Self::pair_geom::<INERT>(ctx, i, j);
                match geom.and_then(|g| self.pair(ctx, i, j, g, &mut h[kk], false).map(|o| (o, g.1))) {
                    None => h[kk] = Default::default(),
                    Some((out, x)) => {
                        if x > crate::OVERLAP_LIMIT * ctx.radius[i].min(ctx.radius[j]) && deep.is_none() {
                            deep = Some((i as u32, j as u32));
                        }
                        if j < c1 {
                            af[i - c0] += out.f;
                            at[i - c0] += out.tp;
                            af[j - c0] -= out.f;
                            at[j - c0] += out.tn;
                        } else {
                            af[i - c0] += out.f;
                            at[i - c0] += out.tp;
                            let slot = nl.slot(i, e) - slot0;
                            o[slot] = PairOut { f: out.f, tj: out.tn };
                            t[slot] = true;
                        }
                    }
                }
            }
        }
        deep
    }

    /// The wall contacts of block `c`'s particles by the scalar laws, added to the block sums
    /// (`af`, `at`) after its pairs (the batched kernel's are [`Self::wall_block_batched`]).
    /// `wh`, `wt`: the block's wall histories and touch flags.
    #[allow(clippy::too_many_arguments)]
    fn wall_block(
        &self,
        ctx: &ForceCtx,
        placed: &[Placed],
        c: usize,
        n: usize,
        wh: &mut [Hist<T, R, W>],
        wt: &mut [bool],
        af: &mut [V3],
        at: &mut [V3],
    ) {
        let nl = ctx.nl;
        let c0 = c * CHUNK;
        let c1 = (c0 + CHUNK).min(n);
        let (wall_base, wall_end) = (nl.wall_start[c0] as usize, nl.wall_start[c1] as usize);
        // the block's candidate slots, by particle, then wall (most particles have none)
        for g in wall_base..wall_end {
            let i = nl.wall_owner[g] as usize;
            let b = Body { x: ctx.pos[i], v: ctx.vel[i], w: ctx.omega[i], r: ctx.radius[i], m: ctx.mass[i], mat: ctx.material[i] };
            let (dt, impacts) = match ctx.sub {
                Some((s, d)) if s[i] && ctx.dt > 0.0 => (d, false),
                _ => (ctx.dt, true),
            };
            let (w, slot) = (nl.wall_ids[g] as usize, g - wall_base);
            match self.wall(&b, ctx.table, dt, ctx.v_max, w, &placed[w], &mut wh[slot], false, impacts) {
                Some((o, _)) => {
                    af[i - c0] += o.f;
                    at[i - c0] += o.tp;
                    wt[slot] = true;
                }
                None if wt[slot] => {
                    // the contact ended: forget its history
                    wh[slot] = Default::default();
                    wt[slot] = false;
                }
                None => {}
            }
        }
    }

    /// [`Self::wall_block`] in batches: each candidate's closest point, wall velocity and
    /// parameters filled into a lane as the scalar path hands them to `contact`, the contact law
    /// computed by the pair pass's lane arithmetic (its wall variant), the results added in the
    /// scalar path's order: the same results, bit for bit. The positions are read from the
    /// pair pass's reach records (`reach`), which hold them bit for bit.
    #[allow(clippy::too_many_arguments)]
    fn wall_block_batched<const FRICTION: bool, const TRUNCATE: bool>(
        &self,
        ctx: &ForceCtx,
        placed: &[Placed],
        c: usize,
        n: usize,
        wh: &mut [Hist<T, R, W>],
        wt: &mut [bool],
        af: &mut [V3],
        at: &mut [V3],
        reach: &[Reach],
    ) {
        let nl = ctx.nl;
        let c0 = c * CHUNK;
        let c1 = (c0 + CHUNK).min(n);
        let wall_base = nl.wall_start[c0] as usize;
        let mut b = BATCH.take().unwrap_or_else(Batch::new);
        b.len = 0;
        let mut flush = |b: &mut Batch, wh: &mut [Hist<T, R, W>], wt: &mut [bool]| {
            match (R::SPRING, N::HERTZ) {
                (false, false) => batch::compute::<FRICTION, TRUNCATE, false, false, true>(b, ctx.dt),
                (true, false) => batch::compute::<FRICTION, TRUNCATE, true, false, true>(b, ctx.dt),
                (false, true) => batch::compute::<FRICTION, TRUNCATE, false, true, true>(b, ctx.dt),
                (true, true) => batch::compute::<FRICTION, TRUNCATE, true, true, true>(b, ctx.dt),
            }
            for k in 0..b.len {
                let (slot, i) = (b.kk[k] as usize, b.i[k] as usize);
                if !b.ok[k] {
                    if wt[slot] {
                        // the contact ended: forget its history
                        wh[slot] = Default::default();
                        wt[slot] = false;
                    }
                    continue;
                }
                let (f, tp, _) = batch::out(b, k);
                af[i - c0] += f;
                at[i - c0] += tp;
                wt[slot] = true;
                T::set_spring(&mut wh[slot].0, [b.s[0][k], b.s[1][k], b.s[2][k]]);
                R::set_spring(&mut wh[slot].1, [b.th[0][k], b.th[1][k], b.th[2][k]]);
            }
            b.len = 0;
        };
        // the block's candidate slots, in the scalar path's order (by particle, then wall),
        // without a test of every particle's row (most have no candidate wall)
        let wall_end = nl.wall_start[c1] as usize;
        for g in wall_base..wall_end {
            let i = nl.wall_owner[g] as usize;
            // the position from the particle's reach record, which the block's pair gather has
            // just read (`ctx.pos` was last written by the previous step's kick, and is further
            // out in the caches); the velocities, spin and mass only for a candidate within reach
            let (x, r) = (reach[i].position(), ctx.radius[i]);
            let (w, slot) = (nl.wall_ids[g] as usize, g - wall_base);
            let wall = &placed[w];
            let Some((sp, p, dv)) = wall_point(&x, r, ctx.material[i], || ctx.vel[i], ctx.table, ctx.dt, ctx.v_max, w, wall) else {
                if wt[slot] {
                    wh[slot] = Default::default();
                    wt[slot] = false;
                }
                continue;
            };
            let (s, th) = (T::spring(&wh[slot].0), R::spring(&wh[slot].1));
            let l = b.len;
            (b.kk[l], b.i[l], b.j[l]) = (slot as u32, i as u32, i as u32);
            for a in 0..3 {
                b.d[a][l] = sp.normal[a];
                b.dv[a][l] = dv[a];
                b.wi[a][l] = ctx.omega[i][a];
                b.wj[a][l] = wall.spin[a];
                b.s[a][l] = s[a];
                b.th[a][l] = th[a];
            }
            let m = ctx.mass[i];
            (b.r2[l], b.ri[l], b.rj[l], b.mi[l], b.mj[l]) = (r - sp.dist, r, sp.dist, m, m);
            (b.k_n[l], b.k_t[l], b.damp[l], b.ct[l], b.mu_s[l], b.mu_r[l]) = (p.k_n, p.k_t, p.damp_n, p.ct_frac, p.mu_s, p.mu_r);
            b.len = l + 1;
            if b.len == LANES {
                flush(&mut b, wh, wt);
            }
        }
        if b.len > 0 {
            flush(&mut b, wh, wt);
        }
        BATCH.set(Some(b));
    }

    /// The batched pass's gather, `WIDTH` (8 or 4) entries at a time from entry `e` on while that
    /// many remain before `e1` ([`batch::gather8`] or [`batch::gather4`]), flushing full batches;
    /// leaves `e` at the first entry not gathered. Compiled for AVX2, so that the four-wide
    /// gather is inlined into the loop.
    ///
    /// # Safety
    /// The machine has the features of the width: AVX-512 F and VL for 8, AVX2 for 4
    /// ([`batch::gather_width`]).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2")]
    #[allow(clippy::too_many_arguments)]
    unsafe fn gather_entries<const WIDTH: usize, const FRICTION: bool, const TRUNCATE: bool>(
        ctx: &ForceCtx,
        sink: &mut Sink<T, R, W>,
        b: &mut Batch,
        e: &mut usize,
        e1: usize,
        base: usize,
        reach: &[Reach],
    ) {
        let nl = ctx.nl;
        // a history that is the tangential spring alone (three numbers at its start) is read and
        // cleared by the gather in vectors
        let spring_alone = FRICTION && !R::SPRING && size_of::<Hist<T, R, W>>() == 24 && std::mem::offset_of!(Hist<T, R, W>, 0) == 0;
        // the entries gathered here lie within the list's arrays and the block's histories, so
        // that the loop indexes them unchecked (the entry-by-entry gather takes any others, and
        // reports one out of range)
        let e1 = e1.min(nl.nbr.len()).min(nl.owner.len()).min(base + sink.h.len());
        if *e < base {
            return;
        }
        while *e + WIDTH <= e1 {
            if b.len + WIDTH > LANES {
                sink.flush::<N, FRICTION, TRUNCATE>(ctx, b);
            }
            let (l0, k0) = (b.len, *e - base);
            // SAFETY: base <= *e and *e + WIDTH <= e1, within the four arrays (above)
            let (nbr, owner, springs) = unsafe {
                (
                    nl.nbr.get_unchecked(*e..*e + WIDTH),
                    nl.owner.get_unchecked(*e..*e + WIDTH),
                    // with `spring_alone` the histories are three numbers each, the spring
                    spring_alone.then(|| sink.h.as_mut_ptr().add(k0) as *mut f64),
                )
            };
            // SAFETY: the machine has the width's features (the caller's promise); `springs`
            // points to 3 WIDTH numbers, as above
            let gathered = unsafe {
                if WIDTH == 8 {
                    let (Ok(nbr), Ok(owner)) = (nbr.try_into(), owner.try_into()) else { break };
                    batch::gather8(reach, nbr, owner, k0 as u32, springs.map(|p| &mut *(p as *mut [f64; 24])), b)
                } else {
                    let (Ok(nbr), Ok(owner)) = (nbr.try_into(), owner.try_into()) else { break };
                    batch::gather4(reach, nbr, owner, k0 as u32, springs.map(|p| &mut *(p as *mut [f64; 12])), b)
                }
            };
            if !gathered {
                break; // an index out of range: the entry-by-entry gather reports it
            }
            if !spring_alone {
                for l in l0..b.len {
                    let kk = b.kk[l] as usize;
                    let (s, th) = (T::spring(&sink.h[kk].0), R::spring(&sink.h[kk].1));
                    for a in 0..3 {
                        b.s[a][l] = s[a];
                        b.th[a][l] = th[a];
                    }
                }
                sink.h[k0..k0 + WIDTH].fill(Default::default());
            }
            *e += WIDTH;
        }
        if b.len == LANES {
            sink.flush::<N, FRICTION, TRUNCATE>(ctx, b);
        }
    }

    /// Pass 1 over block `c` in batches ([`super::batch`]), for the laws it covers (Hooke or
    /// Hertz, a tangential spring or none, a rolling spring or none, no twisting resistance, no
    /// hybrid rule): the same results as [`Self::pair_block`], bit for bit.
    #[allow(clippy::too_many_arguments)]
    fn pair_block_batched<const INERT: bool, const FRICTION: bool, const TRUNCATE: bool>(
        &self,
        ctx: &ForceCtx,
        c: usize,
        n: usize,
        h: &mut [Hist<T, R, W>],
        o: &mut [PairOut],
        t: &mut [bool],
        af: &mut [V3],
        at: &mut [V3],
        reach: &[Reach],
    ) -> Option<(u32, u32)> {
        let nl = ctx.nl;
        let c0 = c * CHUNK;
        let c1 = (c0 + CHUNK).min(n);
        let base = nl.start[c0] as usize;
        t.fill(false);
        af.fill(V3::zeros());
        at.fill(V3::zeros());
        let mut deep: Option<(u32, u32)> = None;
        // the thread's batch from its last block: the lanes past the count hold an earlier pair's
        // finite values, which the arithmetic (in eights) may compute but nothing reads
        let mut b = BATCH.take().unwrap_or_else(Batch::new);
        b.len = 0;
        let slot0 = nl.block_slot[c] as usize;
        let mut sink: Sink<T, R, W> = Sink { c0, c1, base, slot0, h, o, t, af, at, deep: &mut deep };
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let (mut e, e1) = (base, nl.start[c1] as usize);
        // eight (AVX-512) or four (AVX2) entries at a time where the machine gathers in vectors
        // (an open box, no inert particles): the same lanes as the entry-by-entry gather below
        #[cfg(target_arch = "x86_64")]
        if !INERT && !ctx.domain.any_periodic() {
            // SAFETY: the machine has the features of the width (`gather_width`)
            match batch::gather_width() {
                8 => unsafe { Self::gather_entries::<8, FRICTION, TRUNCATE>(ctx, &mut sink, &mut b, &mut e, e1, base, reach) },
                4 => unsafe { Self::gather_entries::<4, FRICTION, TRUNCATE>(ctx, &mut sink, &mut b, &mut e, e1, base, reach) },
                _ => {}
            }
        }
        for e in e..e1 {
            let (i, j) = (nl.owner[e] as usize, nl.nbr[e] as usize);
            let kk = e - base;
            // the gather, without a branch on the outcome (which no predictor guesses): the
            // pair fills the next lane whether or not it is within reach, and the lane is
            // kept (the count advances) only if it is; its history is read, then cleared,
            // and the scatter writes it back for a pair in contact.
            let d = ctx.domain.delta(&ctx.pos[i], &ctx.pos[j]);
            let r2 = d.norm_squared();
            let reach = reach[i].radius() + reach[j].radius();
            let mut keep = r2 < reach * reach;
            if INERT {
                keep &= !ctx.inert.is_some_and(|r| r[i] | r[j]);
            }
            let l = b.len;
            let (s, th) = (T::spring(&sink.h[kk].0), R::spring(&sink.h[kk].1));
            sink.h[kk] = Default::default();
            (b.kk[l], b.i[l], b.j[l]) = (kk as u32, i as u32, j as u32);
            for a in 0..3 {
                b.d[a][l] = d[a];
                b.s[a][l] = s[a];
                b.th[a][l] = th[a];
            }
            b.r2[l] = r2;
            b.len = l + keep as usize;
            if b.len == LANES {
                sink.flush::<N, FRICTION, TRUNCATE>(ctx, &mut b);
            }
        }
        if b.len > 0 {
            sink.flush::<N, FRICTION, TRUNCATE>(ctx, &mut b);
        }
        BATCH.set(Some(b));
        deep
    }

    #[inline(always)]
    fn pair(&self, ctx: &ForceCtx, i: usize, j: usize, g: (V3, f64, f64, f64), h: &mut Hist<T, R, W>, e: bool) -> Option<Out> {
        let (n, x, l_p, l_n) = g;
        let (mi, mj) = (ctx.mass[i], ctx.mass[j]);
        let (ri, rj) = (ctx.radius[i], ctx.radius[j]);
        let p = ctx.table.get(ctx.material[i], ctx.material[j]);
        // a pair of the hybrid's sub-stepped region: the sub-step, and no impacts
        let (dt, impacts) = match ctx.sub {
            Some((m, d)) if m[i] || m[j] => (if ctx.dt > 0.0 { d } else { 0.0 }, false),
            _ => (ctx.dt, true),
        };
        self.contact(
            n,
            x,
            l_p,
            l_n,
            ctx.vel[i] - ctx.vel[j],
            ctx.omega[i],
            ctx.omega[j],
            ri * rj / (ri + rj),
            mi * mj / (mi + mj),
            ri.min(rj),
            dt,
            h,
            p,
            e,
            impacts,
        )
    }

    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    fn wall(
        &self,
        b: &Body,
        table: &PairTable,
        dt: f64,
        v_max: f64,
        w: usize,
        wall: &Placed,
        h: &mut Hist<T, R, W>,
        e: bool,
        impacts: bool,
    ) -> Option<(Out, f64)> {
        let (sp, p, dv) = wall_point(&b.x, b.r, b.mat, || b.v, table, dt, v_max, w, wall)?;
        let x = b.r - sp.dist;
        self.contact(sp.normal, x, sp.dist, 0.0, dv, b.w, wall.spin, b.r, b.m, b.r, dt, h, p, e, impacts).map(|o| (o, x))
    }
}

/// What a wall contact needs besides the particle (at `x`, of radius `r` and material `mat`), if
/// the wall is within reach (its radius and the largest speeds over the step): the closest
/// surface point, the pair parameters and the particle's velocity (`v`, read only then)
/// relative to the wall's material at that point. Shared by the scalar law ([`Laws::wall`]) and
/// the batched fill ([`Laws::wall_block_batched`]).
#[inline(always)]
#[allow(clippy::too_many_arguments)]
fn wall_point<'t>(
    x: &V3,
    r: f64,
    mat: u32,
    v: impl FnOnce() -> V3,
    table: &'t PairTable,
    dt: f64,
    v_max: f64,
    w: usize,
    wall: &Placed,
) -> Option<(SurfacePoint, &'t PairParams, V3)> {
    let reach = r + (v_max + wall.normal_speed) * dt;
    let sp = wall.closest(x, reach)?;
    let dv = v() - wall.velocity_at(&sp.point);
    Some((sp, table.wall(w, mat), dv))
}

/// Where a batch's results go: the block's history, records and sums, as in [`Laws::pair_block`].
struct Sink<'a, T: Tangential, R: Rolling, W: Twisting> {
    c0: usize,
    c1: usize,
    /// The block's first entry and first slot: a cross entry kk (within the block) of particle i
    /// has slot `nl.slot(i, base + kk) - slot0` within `o` and `t`.
    base: usize,
    slot0: usize,
    h: &'a mut [Hist<T, R, W>],
    o: &'a mut [PairOut],
    t: &'a mut [bool],
    af: &'a mut [V3],
    at: &'a mut [V3],
    deep: &'a mut Option<(u32, u32)>,
}

impl<T: Tangential, R: Rolling, W: Twisting> Sink<'_, T, R, W> {
    /// Computes the batch's lanes and scatters them in entry order (so every sum is the scalar
    /// pass's, in its order); empties the batch.
    fn flush<N: Normal, const FRICTION: bool, const TRUNCATE: bool>(&mut self, ctx: &ForceCtx, b: &mut Batch) {
        // the rest of the kept lanes' inputs (the gather took only what the reach test needs),
        // eight or four lanes at a time where the machine gathers in vectors
        #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
        let mut l0 = 0;
        #[cfg(target_arch = "x86_64")]
        if batch::gather_width() > 0 {
            let x = batch::Inputs {
                vel: ctx.vel,
                omega: ctx.omega,
                radius: ctx.radius,
                mass: ctx.mass,
                material: ctx.material,
                table: ctx.table.pairs(),
            };
            // SAFETY: the machine has the features (checked above).
            l0 = unsafe { batch::fetch_lanes(&x, b) };
        }
        for l in l0..b.len {
            let (i, j) = (b.i[l] as usize, b.j[l] as usize);
            let (dv, wi, wj) = (ctx.vel[i] - ctx.vel[j], ctx.omega[i], ctx.omega[j]);
            for a in 0..3 {
                b.dv[a][l] = dv[a];
                b.wi[a][l] = wi[a];
                b.wj[a][l] = wj[a];
            }
            (b.ri[l], b.rj[l], b.mi[l], b.mj[l]) = (ctx.radius[i], ctx.radius[j], ctx.mass[i], ctx.mass[j]);
            let p = ctx.table.get(ctx.material[i], ctx.material[j]);
            (b.k_n[l], b.k_t[l], b.damp[l], b.ct[l], b.mu_s[l], b.mu_r[l]) = (p.k_n, p.k_t, p.damp_n, p.ct_frac, p.mu_s, p.mu_r);
        }
        match (R::SPRING, N::HERTZ) {
            (false, false) => batch::compute::<FRICTION, TRUNCATE, false, false, false>(b, ctx.dt),
            (true, false) => batch::compute::<FRICTION, TRUNCATE, true, false, false>(b, ctx.dt),
            (false, true) => batch::compute::<FRICTION, TRUNCATE, false, true, false>(b, ctx.dt),
            (true, true) => batch::compute::<FRICTION, TRUNCATE, true, true, false>(b, ctx.dt),
        }
        let (c0, c1) = (self.c0, self.c1);
        for k in 0..b.len {
            let (kk, i, j) = (b.kk[k] as usize, b.i[k] as usize, b.j[k] as usize);
            if !b.ok[k] {
                continue; // its history was cleared by the gather
            }
            if b.x[k] > crate::OVERLAP_LIMIT * b.ri[k].min(b.rj[k]) && self.deep.is_none() {
                *self.deep = Some((i as u32, j as u32));
            }
            let (f, tp, tn) = batch::out(b, k);
            self.af[i - c0] += f;
            self.at[i - c0] += tp;
            if j < c1 {
                self.af[j - c0] -= f;
                self.at[j - c0] += tn;
            } else {
                let slot = ctx.nl.slot(i, self.base + kk) - self.slot0;
                self.o[slot] = PairOut { f, tj: tn };
                self.t[slot] = true;
            }
            T::set_spring(&mut self.h[kk].0, [b.s[0][k], b.s[1][k], b.s[2][k]]);
            R::set_spring(&mut self.h[kk].1, [b.th[0][k], b.th[1][k], b.th[2][k]]);
        }
        b.len = 0;
    }
}

impl<N: Normal, T: Tangential, R: Rolling, W: Twisting> Kernel<N, T, R, W> {
    /// The pair pass runs in batches ([`super::batch`]): the laws it covers (decided at compile
    /// time but for the hybrid rule) and not switched off.
    fn batched(&self) -> bool {
        (N::HOOKE || N::HERTZ) && W::OFF && self.laws.hybrid.is_none() && self.batch
    }

    /// Frees the pair records and touch flags, which index the entries of a list no longer
    /// current (the next pair pass makes them anew): before a new history is made from the old,
    /// so that the two histories and the records are never held at once.
    fn drop_records(&mut self) {
        self.pair_out = Vec::new();
        self.touch = Vec::new();
    }
}

impl<N: Normal, T: Tangential, R: Rolling, W: Twisting> StepKernel for Kernel<N, T, R, W> {
    fn pairs(&mut self, ctx: &ForceCtx, sums: (&mut [V3], &mut [V3]), times: &mut StageTimes) -> Option<(u32, u32)> {
        let t0 = Instant::now();
        let n = ctx.pos.len();
        let nl = ctx.nl;
        let m = nl.nbr.len();
        let slots = nl.block_slot.last().map_or(0, |&s| s as usize);
        self.pair_hist.resize(m, Default::default());
        self.pair_out.resize(slots, PairOut::default());
        self.touch.resize(slots, false);
        self.wall_hist.resize(nl.wall_ids.len(), Default::default());
        self.wall_touch.resize(nl.wall_ids.len(), false);
        let placed: Vec<Placed> = ctx.walls.iter().map(|w| w.at(ctx.t)).collect();

        // Pass 1, over pairs: each task owns the entries of a fixed block of CHUNK particles. A
        // pair inside the block adds its force to both particles' block sums at once (kept in the
        // particles' force and torque, which pass 2 completes: no array of its own to stream); a
        // pair reaching past the block leaves a record for pass 2. The blocks do not depend on
        // the thread count, so neither does the order of any sum.
        let batched = self.batched();
        let entry_sizes = (0..n).step_by(CHUNK).map(|c0| (nl.start[(c0 + CHUNK).min(n)] - nl.start[c0]) as usize);
        let sizes = || (0..n).step_by(CHUNK).map(move |c0| (c0 + CHUNK).min(n) - c0);
        let wall_sizes = || (0..n).step_by(CHUNK).map(move |c0| (nl.wall_start[(c0 + CHUNK).min(n)] - nl.wall_start[c0]) as usize);
        let slot_sizes = || nl.block_slot.windows(2).map(|w| (w[1] - w[0]) as usize);
        let tasks: Vec<_> = split_chunks(&mut self.pair_hist, entry_sizes)
            .zip(split_chunks(&mut self.pair_out, slot_sizes()))
            .zip(split_chunks(&mut self.touch, slot_sizes()))
            .zip(split_chunks(&mut sums.0[..n], sizes()))
            .zip(split_chunks(&mut sums.1[..n], sizes()))
            .zip(split_chunks(&mut self.wall_hist, wall_sizes()))
            .zip(split_chunks(&mut self.wall_touch, wall_sizes()))
            .enumerate()
            .collect();
        let k = self.laws;
        // the batched pass's reach records: those the last particle pass wrote if nothing has
        // moved the particles since, else computed here
        if batched && !(ctx.reach_fresh && self.reach.len() == n) {
            reach_radii(ctx, &mut self.reach);
        }
        let reach = &self.reach[..];
        let rule = k.tan.batch_rule();
        let placed = &placed[..];
        let deep = ctx.team.map(tasks, |(c, ((((((h, o), t), af), at), wh), wt))| {
            let deep = match (batched, ctx.inert.is_some(), rule) {
                (false, true, _) => k.pair_block::<true>(ctx, c, n, h, o, t, af, at),
                (false, false, _) => k.pair_block::<false>(ctx, c, n, h, o, t, af, at),
                (true, false, None) => k.pair_block_batched::<false, false, false>(ctx, c, n, h, o, t, af, at, reach),
                (true, false, Some(false)) => k.pair_block_batched::<false, true, false>(ctx, c, n, h, o, t, af, at, reach),
                (true, false, Some(true)) => k.pair_block_batched::<false, true, true>(ctx, c, n, h, o, t, af, at, reach),
                (true, true, None) => k.pair_block_batched::<true, false, false>(ctx, c, n, h, o, t, af, at, reach),
                (true, true, Some(false)) => k.pair_block_batched::<true, true, false>(ctx, c, n, h, o, t, af, at, reach),
                (true, true, Some(true)) => k.pair_block_batched::<true, true, true>(ctx, c, n, h, o, t, af, at, reach),
            };
            match (batched, rule) {
                (false, _) => k.wall_block(ctx, placed, c, n, wh, wt, af, at),
                (true, None) => k.wall_block_batched::<false, false>(ctx, placed, c, n, wh, wt, af, at, reach),
                (true, Some(false)) => k.wall_block_batched::<true, false>(ctx, placed, c, n, wh, wt, af, at, reach),
                (true, Some(true)) => k.wall_block_batched::<true, true>(ctx, placed, c, n, wh, wt, af, at, reach),
            }
            deep
        });
        let deep = deep.into_iter().flatten().min();
        times.pairs += t0.elapsed().as_secs_f64();
        deep
    }

    fn finish(&mut self, c: &FinishCtx, st: FinishState, times: &mut StageTimes) -> FinishOut {
        let t1 = Instant::now();
        let n = st.pos.len();
        let nl = c.nl;
        // after a drift, the next pair pass's reach records, each run's as soon as it is kicked
        // (from the first-level cache, and no pass of their own)
        let write_reach = self.batched() && c.reach_next;
        let sizes = || (0..n).step_by(FINISH_TASK).map(move |c0| (c0 + FINISH_TASK).min(n) - c0);
        // without them, each task's part of the records is empty
        if write_reach {
            self.reach.resize(n, Reach::default());
        }
        let reach_parts = split_chunks(&mut self.reach, sizes().map(|len| if write_reach { len } else { 0 }));
        let (out, touch) = (&self.pair_out, &self.touch);
        let have_ref = st.x_ref.len() == n;
        let tasks: Vec<_> = split_chunks(st.pos, sizes())
            .zip(split_chunks(st.vel, sizes()))
            .zip(split_chunks(st.omega, sizes()))
            .zip(split_chunks(st.force, sizes()))
            .zip(split_chunks(st.torque, sizes()))
            .zip(split_chunks(st.vp, sizes()))
            .zip(split_chunks(st.wp, sizes()))
            .zip(reach_parts)
            .enumerate()
            .collect();
        let h = 0.5 * c.dt;
        #[cfg(target_arch = "x86_64")]
        let kick_width = match (c.frozen.is_none() && !c.domain.any_periodic(), ss::have_kick8(), ss::have_kick4()) {
            (true, true, _) => 8,
            (true, false, true) => 4,
            _ => 0,
        };
        let (bad, v2, d2) = c
            .team
            .map(tasks, |(ci, (((((((xs, vs), ws), fs), ts), vps), wps), rr))| {
                let c0 = ci * FINISH_TASK;
                let (mut bad, mut v2, mut d2) = (usize::MAX, 0.0f64, 0.0f64);
                let drift = c.mode == Finish::KickDrift;
                // this task's positions at the last build, if they match
                let x_ref = have_ref.then(|| &st.x_ref[c0..c0 + xs.len()]);
                #[cfg(target_arch = "x86_64")]
                let mut max = ss::Maxima8::default();
                // where the four-wide kick runs between two steps (KickDrift, no force module),
                // the sums below skip the particles it kicks (a run's whole groups of four) that
                // have no pair record from an earlier block (most of them in the settle
                // scene's packed pile), flagged in `plain`, and the kick completes their sums
                // (F = g m + block sum, T = 0 + block sum) in its registers ([`ss::kick4`]).
                // Their `fs` and `ts` keep the block sums until the next pair pass clears them;
                // the last step of a call (Kick) completes every particle's, which the next
                // call's opening kick reads.
                #[cfg(target_arch = "x86_64")]
                let lean = drift && kick_width == 4 && c.extra.is_none();
                #[cfg(not(target_arch = "x86_64"))]
                let lean = false;
                let mut plain = [false; FINISH_TASK];
                // with `lean`, the particles whose sums are more than the block sums and gravity
                // (a cross-block record: the list's `special`) are visited
                // from that list, the others not at all
                let mut next = if lean { nl.special.partition_point(|&s| (s as usize) < c0) } else { 0 };
                // in runs of FINISH_RUN particles, the sums and then the kicks of each, so that
                // the kicks read the sums from the nearest cache
                for s0 in (0..xs.len()).step_by(FINISH_RUN) {
                    let s1 = (s0 + FINISH_RUN).min(xs.len());
                    let grouped = s0 + (s1 - s0) / 4 * 4; // the four-wide kick takes s0..grouped
                    let mut sum = |a: usize| {
                        let i = c0 + a;
                        let cross = nl.cross_start[i] as usize..nl.cross_start[i + 1] as usize;
                        let mut fi = c.gravity * c.mass[i];
                        let mut ti = V3::zeros();
                        // pairs with partners in earlier blocks, in entry order
                        for &s in &nl.cross_slot[cross] {
                            let s = s as usize;
                            if touch[s] {
                                fi -= out[s].f;
                                ti += out[s].tj;
                            }
                        }
                        // pairs within the block, this particle's own pairs and its wall contacts
                        // (pass 1's block sums)
                        fi += fs[a];
                        ti += ts[a];
                        if let Some((ef, et)) = c.extra {
                            fi += ef[i];
                            ti += et[i];
                        }
                        fs[a] = fi;
                        ts[a] = ti;
                    };
                    if lean {
                        // the run's special particles; those of the scalar kick's tail are summed
                        // with the rest of the tail, unflagged
                        plain[s0..grouped].fill(true);
                        while let Some(a) = nl.special.get(next).map(|&sp| sp as usize - c0).filter(|&a| a < s1) {
                            if a < grouped {
                                plain[a] = false;
                                sum(a);
                            }
                            next += 1;
                        }
                        (grouped..s1).for_each(&mut sum);
                    } else {
                        (s0..s1).for_each(&mut sum);
                    }
                    if c.mode == Finish::None {
                        continue;
                    }
                    // the integrator's work, eight (AVX-512) or four (AVX2) particles at a time in
                    // vectors where it can run so (an open box, none frozen), then the rest one by
                    // one; both the same arithmetic
                    #[cfg_attr(not(target_arch = "x86_64"), allow(unused_mut))]
                    let mut a0 = s0;
                    #[cfg(target_arch = "x86_64")]
                    if kick_width > 0 {
                        while a0 + kick_width <= s1 {
                            // SAFETY: AVX-512 F or AVX2 was detected (`kick_width`); the kicks check
                            // the lengths
                            let stop = unsafe {
                                let end = s1;
                                let (m, inertia) = (&c.mass[c0..], &c.inertia[c0..]);
                                match (kick_width, drift) {
                                    (8, true) => {
                                        ss::kick8::<true>(a0, end, xs, vs, ws, vps, wps, fs, ts, m, inertia, h, c.dt, c.predict, x_ref, &mut max)
                                    }
                                    (8, false) => {
                                        ss::kick8::<false>(a0, end, xs, vs, ws, vps, wps, fs, ts, m, inertia, h, c.dt, c.predict, x_ref, &mut max)
                                    }
                                    (_, true) => {
                                        let plain = lean.then_some((&plain[..], c.gravity));
                                        ss::kick4::<true>(
                                            a0, end, xs, vs, ws, vps, wps, fs, ts, m, inertia, h, c.dt, c.predict, x_ref, &mut max, plain,
                                        )
                                    }
                                    (_, false) => ss::kick4::<false>(
                                        a0, end, xs, vs, ws, vps, wps, fs, ts, m, inertia, h, c.dt, c.predict, x_ref, &mut max, None,
                                    ),
                                }
                            };
                            if stop + kick_width > s1 {
                                a0 = stop;
                                break;
                            }
                            // a number not finite or near overflow in the group at `stop`: the
                            // scalar notes find which
                            for a in stop..stop + kick_width {
                                ss::note_kicked(
                                    c0 + a,
                                    drift,
                                    (&xs[a], &vs[a], &ws[a], &vps[a]),
                                    x_ref.map(|r| &r[a]),
                                    c.domain,
                                    &mut bad,
                                    &mut v2,
                                    &mut d2,
                                );
                            }
                            a0 = stop + kick_width;
                        }
                    }
                    for a in a0..s1 {
                        let i = c0 + a;
                        let (fi, ti) = (fs[a], ts[a]);
                        if c.frozen.is_some_and(|f| f[i]) {
                            continue;
                        }
                        // closing half kick of this step, on copies held in registers (a reload of
                        // a position just stored a component at a time stalls the store buffer)
                        let (mut x, mut v, mut w) = (xs[a], vs[a], ws[a]);
                        let dv = fi * (h / c.mass[i]);
                        let dw = ti * (h / c.inertia[i]);
                        v += dv;
                        w += dw;
                        if drift {
                            // opening half kick and drift of the next step (the same function as the
                            // separate pass, so results do not depend on the fusion)
                            let (mut vp, mut wp) = (vps[a], wps[a]);
                            ss::open_step(&mut x, &mut v, &mut w, &mut vp, &mut wp, dv, dw, c.dt, c.domain, c.predict);
                            vps[a] = vp;
                            wps[a] = wp;
                            xs[a] = x;
                        }
                        vs[a] = v;
                        ws[a] = w;
                        ss::note_kicked(i, drift, (&x, &v, &w, &vps[a]), x_ref.map(|r| &r[a]), c.domain, &mut bad, &mut v2, &mut d2);
                    }
                    if write_reach {
                        reach_run(&mut rr[s0..s1], &c.radius[c0 + s0..c0 + s1], &xs[s0..s1], &vps[s0..s1], h);
                    }
                }
                #[cfg(target_arch = "x86_64")]
                {
                    let (mv, md) = max.max();
                    (v2, d2) = (v2.max(mv), d2.max(md));
                }
                (bad, v2, d2)
            })
            .into_iter()
            .fold((usize::MAX, 0.0f64, 0.0f64), |a, b| (a.0.min(b.0), a.1.max(b.1), a.2.max(b.2)));
        times.particles += t1.elapsed().as_secs_f64();
        FinishOut { bad: (bad != usize::MAX).then_some(bad), v_max: v2.sqrt(), max_disp2: d2 }
    }

    fn carry_history(&mut self, nl: &NeighborList, old: &OldList) {
        self.drop_records();
        let wall_map = nl.wall_carry_map(old);
        let prev_touch = std::mem::take(&mut self.wall_touch);
        self.wall_touch = wall_map.iter().map(|&a| a != u32::MAX && prev_touch[a as usize]).collect();
        if std::mem::size_of::<Hist<T, R, W>>() == 0 {
            self.wall_hist.resize(nl.wall_ids.len(), Default::default());
            return;
        }
        let carry = |map: &[u32], prev: &[Hist<T, R, W>]| -> Vec<Hist<T, R, W>> {
            map.iter().map(|&a| if a == u32::MAX { Default::default() } else { prev[a as usize] }).collect()
        };
        self.pair_hist = carry(&nl.carry_map(old), &self.pair_hist);
        self.wall_hist = carry(&wall_map, &self.wall_hist);
    }

    fn renumber_history(&mut self, r: &Renumbering) {
        self.drop_records();
        if self.pair_hist.len() == r.src.len() {
            let h = &self.pair_hist;
            let swap = |x: Hist<T, R, W>| (x.0.swapped(), x.1.swapped(), x.2.swapped());
            self.pair_hist = r.src.iter().zip(&r.flip).map(|(&e, &f)| if f { swap(h[e as usize]) } else { h[e as usize] }).collect();
        }
        if self.wall_hist.len() == r.wall_src.len() && self.wall_touch.len() == r.wall_src.len() {
            self.wall_hist = r.wall_src.iter().map(|&g| self.wall_hist[g as usize]).collect();
            self.wall_touch = r.wall_src.iter().map(|&g| self.wall_touch[g as usize]).collect();
        }
    }

    fn sub_forces(
        &mut self,
        ctx: &ForceCtx,
        entries: &[[u32; 3]],
        active: &[u32],
        extra: Option<(&[V3], &[V3])>,
        force: &mut [V3],
        torque: &mut [V3],
    ) {
        let Some((sub, dt)) = ctx.sub else { return };
        let k = self.laws;
        for &i in active {
            let i = i as usize;
            force[i] = ctx.gravity * ctx.mass[i] + extra.map_or(V3::zeros(), |e| e.0[i]);
            torque[i] = extra.map_or(V3::zeros(), |e| e.1[i]);
        }
        for &[i, j, e] in entries {
            let (i, j, e) = (i as usize, j as usize, e as usize);
            let h = &mut self.pair_hist[e];
            match Laws::<N, T, R, W>::pair_geom::<false>(ctx, i, j).and_then(|g| k.pair(ctx, i, j, g, h, false)) {
                Some(out) => {
                    if sub[i] {
                        force[i] += out.f;
                        torque[i] += out.tp;
                    }
                    if sub[j] {
                        force[j] -= out.f;
                        torque[j] += out.tn;
                    }
                }
                None => *h = Default::default(),
            }
        }
        let nl = ctx.nl;
        self.wall_hist.resize(nl.wall_ids.len(), Default::default());
        self.wall_touch.resize(nl.wall_ids.len(), false);
        for &i in active {
            let i = i as usize;
            let b = Body { x: ctx.pos[i], v: ctx.vel[i], w: ctx.omega[i], r: ctx.radius[i], m: ctx.mass[i], mat: ctx.material[i] };
            for g in nl.wall_start[i] as usize..nl.wall_start[i + 1] as usize {
                let w = nl.wall_ids[g] as usize;
                match k.wall(&b, ctx.table, dt, ctx.v_max, w, &ctx.walls[w].at(ctx.t), &mut self.wall_hist[g], false, false) {
                    Some((o, _)) => {
                        force[i] += o.f;
                        torque[i] += o.tp;
                        self.wall_touch[g] = true;
                    }
                    None if self.wall_touch[g] => {
                        self.wall_hist[g] = Default::default();
                        self.wall_touch[g] = false;
                    }
                    None => {}
                }
            }
        }
    }

    fn each_contact(&self, ctx: &ForceCtx, f: &mut dyn FnMut(ContactRecord)) {
        let diag = ForceCtx { dt: 0.0, ..*ctx };
        let n = ctx.pos.len();
        for i in 0..n {
            for e in ctx.nl.start[i] as usize..ctx.nl.start[i + 1] as usize {
                let j = ctx.nl.nbr[e] as usize;
                if let Some(g) = Laws::<N, T, R, W>::pair_geom::<true>(&diag, i, j) {
                    let mut h = self.pair_hist.get(e).copied().unwrap_or_default();
                    let Some(o) = self.laws.pair(&diag, i, j, g, &mut h, true) else {
                        continue;
                    };
                    f(ContactRecord { i: i as u32, j: j as u32, wall: false, overlap: g.1, force: o.f, energy: o.energy });
                }
            }
            if ctx.inert.is_some_and(|r| r[i]) {
                continue;
            }
            for g in ctx.nl.wall_start[i] as usize..ctx.nl.wall_start[i + 1] as usize {
                let w = ctx.nl.wall_ids[g] as usize;
                let wall = &ctx.walls[w];
                let mut h = self.wall_hist.get(g).copied().unwrap_or_default();
                let b = Body { x: ctx.pos[i], v: ctx.vel[i], w: ctx.omega[i], r: ctx.radius[i], m: ctx.mass[i], mat: ctx.material[i] };
                if let Some((o, x)) = self.laws.wall(&b, ctx.table, 0.0, 0.0, w, &wall.at(ctx.t), &mut h, true, true) {
                    f(ContactRecord { i: i as u32, j: w as u32, wall: true, overlap: x, force: o.f, energy: o.energy });
                }
            }
        }
    }

    fn describe(&self) -> String {
        self.names.iter().filter(|s| !s.is_empty()).cloned().collect::<Vec<_>>().join(" + ")
    }

    fn history_bytes(&self) -> usize {
        std::mem::size_of::<Hist<T, R, W>>()
    }

    fn save_history(&self, nl: &NeighborList) -> Vec<HistoryRecord> {
        if std::mem::size_of::<Hist<T, R, W>>() == 0 || nl.start.is_empty() {
            return vec![];
        }
        let zero = put_hist::<T, R, W>(&Default::default());
        let mut out = Vec::new();
        for i in 0..nl.start.len() - 1 {
            for e in nl.start[i] as usize..nl.start[i + 1] as usize {
                if let Some(h) = self.pair_hist.get(e) {
                    let values = put_hist::<T, R, W>(h);
                    if values != zero {
                        out.push(HistoryRecord { i: i as u32, j: nl.nbr[e], wall: false, touching: true, values });
                    }
                }
            }
            for g in nl.wall_start[i] as usize..nl.wall_start[i + 1] as usize {
                if let Some(h) = self.wall_hist.get(g) {
                    let values = put_hist::<T, R, W>(h);
                    let touching = self.wall_touch.get(g).copied().unwrap_or(false);
                    if values != zero || touching {
                        out.push(HistoryRecord { i: i as u32, j: nl.wall_ids[g], wall: true, touching, values });
                    }
                }
            }
        }
        out
    }

    fn set_hybrid(&mut self, rule: Hybrid) {
        self.laws.hybrid = Some(rule);
    }

    fn set_batched(&mut self, on: bool) {
        self.batch = on;
    }

    fn load_history(&mut self, nl: &NeighborList, records: &[HistoryRecord]) {
        let n = nl.start.len().saturating_sub(1);
        self.pair_hist = vec![Default::default(); nl.nbr.len()];
        self.wall_hist = vec![Default::default(); nl.wall_ids.len()];
        self.wall_touch = vec![false; nl.wall_ids.len()];
        self.drop_records();
        let width = <T::History as Flat>::LEN + <R::History as Flat>::LEN + <W::History as Flat>::LEN;
        for r in records.iter().filter(|r| (r.i as usize) < n && r.values.len() == width) {
            let i = r.i as usize;
            if r.wall {
                let slots = nl.wall_start[i] as usize..nl.wall_start[i + 1] as usize;
                if let Some(g) = slots.clone().find(|&g| nl.wall_ids[g] == r.j) {
                    self.wall_hist[g] = get_hist::<T, R, W>(&r.values);
                    self.wall_touch[g] = r.touching;
                }
            } else {
                let entries = nl.start[i] as usize..nl.start[i + 1] as usize;
                if let Ok(k) = nl.nbr[entries.clone()].binary_search(&r.j) {
                    self.pair_hist[entries.start + k] = get_hist::<T, R, W>(&r.values);
                }
            }
        }
    }
}

/// Each particle's reach radius for the batched pass's test of which pairs are computed: its
/// radius plus half the distance its speed covers within the step. A pair can touch within the
/// step's window only where its distance is below r_i + r_j + |v_n| dt / 2, and |v_n| (spin adds
/// nothing along the normal) is at most |v_i| + |v_j|, so the pairs beyond the sum of their
/// reach radii are out of contact. The margins, a millionth of a millionth, cover rounding; the
/// radius's also covers the spin's rounding along the normal (a few 1e-16 of |w| r dt, below
/// 1e-12 r for any spin short of a thousand radians a step). Per particle, rather than with the
/// fastest particle's speed for all: in a settling pile most pairs within that wider reach are
/// not in contact. Written with each particle's position, as the record the gather reads
/// ([`Reach`]).
fn reach_radii(ctx: &ForceCtx, out: &mut Vec<Reach>) {
    let h = 0.5 * ctx.dt;
    out.resize(ctx.radius.len(), Reach::default());
    let tasks: Vec<_> = out.chunks_mut(FINISH_TASK).enumerate().collect();
    ctx.team.map(tasks, |(c, out)| {
        let c0 = c * FINISH_TASK;
        let c1 = c0 + out.len();
        reach_run(out, &ctx.radius[c0..c1], &ctx.pos[c0..c1], &ctx.vel[c0..c1], h)
    });
}

/// [`reach_block`] in vectors where the machine has them.
fn reach_run(out: &mut [Reach], radius: &[f64], pos: &[V3], vel: &[V3], h: f64) {
    #[cfg(target_arch = "x86_64")]
    if crate::simd::level() != crate::simd::Level::Off {
        // SAFETY: the machine has AVX2 (every level above Off does)
        return unsafe { reach_block_avx2(out, radius, pos, vel, h) };
    }
    reach_block(out, radius, pos, vel, h)
}

/// [`reach_block`] compiled for AVX2 (four particles at a time rather than two).
///
/// # Safety
/// The machine has AVX2.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
unsafe fn reach_block_avx2(out: &mut [Reach], radius: &[f64], pos: &[V3], vel: &[V3], h: f64) {
    reach_block(out, radius, pos, vel, h)
}

/// [`reach_radii`] for one task's particles, `h` half the step: each particle's position and
/// reach radius.
#[inline(always)]
fn reach_block(out: &mut [Reach], radius: &[f64], pos: &[V3], vel: &[V3], h: f64) {
    const MARGIN: f64 = 1.0 + 1e-12;
    for (((o, &r), x), v) in out.iter_mut().zip(radius).zip(pos).zip(vel) {
        // |v| at most its components' absolute sum (no square root)
        let speed = (v.x.abs() + v.y.abs()) + v.z.abs();
        *o = Reach([x.x, x.y, x.z, r * MARGIN + h * speed * MARGIN]);
    }
}

/// Builds the kernel for one scene: one monomorphised combination of laws, chosen here once.
/// `tangential` is `None` for a frictionless scene.
pub fn build_kernel(normal: NormalLaw, tangential: Option<Overflow>, rolling: bool, twisting: bool) -> Box<dyn StepKernel> {
    fn mk<N: Normal, T: Tangential, R: Rolling, W: Twisting>(n: N, t: T, r: R, w: W, names: [&'static str; 4]) -> Box<dyn StepKernel> {
        Box::new(Kernel {
            laws: Laws { normal: n, tan: t, roll: r, twist: w, hybrid: None },
            names,
            batch: true,
            pair_hist: vec![],
            pair_out: vec![],
            touch: vec![],
            wall_hist: vec![],
            wall_touch: vec![],
            reach: vec![],
        })
    }
    macro_rules! pick {
        ($n:expr, $nn:expr) => {
            match (tangential, rolling, twisting) {
                (None, false, false) => mk($n, Off, Off, Off, [$nn, "", "", ""]),
                (None, true, false) => mk($n, Off, RollingSpring, Off, [$nn, "", "rolling spring", ""]),
                (None, false, true) => mk($n, Off, Off, TwistingSpring, [$nn, "", "", "twisting spring"]),
                (None, true, true) => mk($n, Off, RollingSpring, TwistingSpring, [$nn, "", "rolling spring", "twisting spring"]),
                (Some(o), false, false) => mk($n, TangentialSpring { overflow: o }, Off, Off, [$nn, "tangential spring", "", ""]),
                (Some(o), true, false) => {
                    mk($n, TangentialSpring { overflow: o }, RollingSpring, Off, [$nn, "tangential spring", "rolling spring", ""])
                }
                (Some(o), false, true) => {
                    mk($n, TangentialSpring { overflow: o }, Off, TwistingSpring, [$nn, "tangential spring", "", "twisting spring"])
                }
                (Some(o), true, true) => mk(
                    $n,
                    TangentialSpring { overflow: o },
                    RollingSpring,
                    TwistingSpring,
                    [$nn, "tangential spring", "rolling spring", "twisting spring"],
                ),
            }
        };
    }
    match normal {
        NormalLaw::Hooke => pick!(Hooke, "hooke"),
        NormalLaw::Hertz => pick!(Hertz, "hertz"),
    }
}
