//! Leapfrog kick-drift-kick for translation and spin (the soft-sphere integrator).
//!
//! One step from (x_n, v_n, F_n):
//!   v_{n+1/2} = v_n + F_n / m dt/2,   x_{n+1} = x_n + v_{n+1/2} dt      ([`kick_drift`])
//!   F_{n+1} = F(x_{n+1}, v*)                                           (the contact kernel)
//!   v_{n+1} = v_{n+1/2} + F_{n+1} / m dt/2                             ([`crate::contact::Finish`])
//! and likewise for w with torque / I. The dashpots see v* = v_{n+1/2} + F_n / m dt/2, a prediction
//! of v_{n+1} that makes the damping second order in dt ([`crate::scene::DampingVelocity`]).

use crate::domain::Domain;
use crate::state::{Particles, V3};
use rayon::prelude::*;

const MIN_LEN: usize = 4096;

/// One particle's opening half kick (`dv`, `dw`: F/m dt/2, T/I dt/2) and drift, and the dashpot
/// velocities for the force pass. Both the separate opening pass ([`kick_drift`]) and the
/// particle pass that fuses it into the previous step call this, so they agree to the bit.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn open_step(x: &mut V3, v: &mut V3, w: &mut V3, vp: &mut V3, wp: &mut V3, dv: V3, dw: V3, dt: f64, domain: &Domain, predict: bool) {
    *v += dv;
    *w += dw;
    *x += *v * dt;
    domain.wrap(x);
    if predict {
        *vp = *v + dv;
        *wp = *w + dw;
    } else {
        *vp = *v;
        *wp = *w;
    }
}

/// First half kick and drift; fills the predicted velocities `vp`, `wp` used by the force pass.
/// Returns the largest speed among `vp` and the largest squared displacement from `x_ref` (the
/// positions at the last neighbour build; infinite when it does not match), so the rebuild test
/// needs no pass of its own. Particles flagged in `frozen` (stuck to a wall) drift with their
/// wall's velocity and take no kick, as in the fused pass.
#[allow(clippy::too_many_arguments)]
pub fn kick_drift(
    p: &mut Particles,
    dt: f64,
    domain: &Domain,
    predict: bool,
    vp: &mut [V3],
    wp: &mut [V3],
    x_ref: &[V3],
    frozen: Option<&[bool]>,
) -> (f64, f64) {
    let have_ref = x_ref.len() == p.pos.len();
    let h = 0.5 * dt;
    let (force, torque, mass, inertia) = (&p.force, &p.torque, &p.mass, &p.inertia);
    let (v2, d2) = p
        .pos
        .par_iter_mut()
        .zip(p.vel.par_iter_mut())
        .zip(p.omega.par_iter_mut())
        .zip(vp.par_iter_mut())
        .zip(wp.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .map(|(i, ((((x, v), w), vp), wp))| {
            let still = frozen.is_some_and(|f| f[i]);
            let dv = if still { V3::zeros() } else { force[i] * (h / mass[i]) };
            let dw = if still { V3::zeros() } else { torque[i] * (h / inertia[i]) };
            open_step(x, v, w, vp, wp, dv, dw, dt, domain, predict);
            let disp2 = if have_ref { domain.delta(x, &x_ref[i]).norm_squared() } else { f64::INFINITY };
            (vp.norm_squared(), disp2)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    (v2.sqrt(), d2)
}

/// The opening half kick alone (the hybrid integrator drifts by events in between): v += F/m dt/2,
/// w += T/I dt/2, skipping particles flagged in `frozen`.
pub fn kick(p: &mut Particles, dt: f64, frozen: Option<&[bool]>) {
    let h = 0.5 * dt;
    let (force, torque, mass, inertia) = (&p.force, &p.torque, &p.mass, &p.inertia);
    p.vel.par_iter_mut().zip(p.omega.par_iter_mut()).enumerate().with_min_len(MIN_LEN).for_each(|(i, (v, w))| {
        if !frozen.is_some_and(|f| f[i]) {
            *v += force[i] * (h / mass[i]);
            *w += torque[i] * (h / inertia[i]);
        }
    });
}

/// After a drift: the dashpot velocities (as [`open_step`] sets them, from the half-step velocities
/// and the forces of the step's start), the largest of their speeds and the largest squared
/// displacement from `x_ref` (infinite when it does not match).
#[allow(clippy::too_many_arguments)]
pub fn predict(
    p: &Particles,
    dt: f64,
    domain: &Domain,
    predict: bool,
    vp: &mut [V3],
    wp: &mut [V3],
    x_ref: &[V3],
    frozen: Option<&[bool]>,
) -> (f64, f64) {
    let have_ref = x_ref.len() == p.pos.len();
    let h = 0.5 * dt;
    let (v2, d2) = vp
        .par_iter_mut()
        .zip(wp.par_iter_mut())
        .enumerate()
        .with_min_len(MIN_LEN)
        .map(|(i, (vp, wp))| {
            let still = !predict || frozen.is_some_and(|f| f[i]);
            *vp = if still { p.vel[i] } else { p.vel[i] + p.force[i] * (h / p.mass[i]) };
            *wp = if still { p.omega[i] } else { p.omega[i] + p.torque[i] * (h / p.inertia[i]) };
            let disp2 = if have_ref { domain.delta(&p.pos[i], &x_ref[i]).norm_squared() } else { f64::INFINITY };
            (vp.norm_squared(), disp2)
        })
        .reduce(|| (0.0, 0.0), |a, b| (a.0.max(b.0), a.1.max(b.1)));
    (v2.sqrt(), d2)
}
