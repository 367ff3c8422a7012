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

// kick8 reads eight particles' vectors as 24 consecutive numbers
const _: () = assert!(std::mem::size_of::<V3>() == 3 * std::mem::size_of::<f64>());

/// Whether [`kick8`] may run here (AVX-512 F, detected at run time).
pub fn have_kick8() -> bool {
    #[cfg(target_arch = "x86_64")]
    {
        std::is_x86_feature_detected!("avx512f")
    }
    #[cfg(not(target_arch = "x86_64"))]
    {
        false
    }
}

/// The particle pass's integrator work for the eight particles `a..a + 8` of its slices, in
/// vectors: the closing half kick v += F (h/m), w += T (h/I) (h = dt/2) and, with `DRIFT`, the
/// next step's opening half kick, drift and dashpot velocities as in [`open_step`]. Eight
/// particles' vectors are 24 consecutive numbers, three registers; each particle's h/m is
/// spread over its three lanes by a permutation. Every operation is the scalar code's, in its
/// order, so the results are bit-identical to it. For an open box only ([`Domain::wrap`] is not
/// applied), and for particles the integrator moves (none frozen).
///
/// # Safety
/// The machine must have AVX-512 F ([`have_kick8`]). Every slice must hold at least `a + 8`
/// entries (checked).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[allow(clippy::too_many_arguments)]
pub unsafe fn kick8<const DRIFT: bool>(
    a: usize,
    x: &mut [V3],
    v: &mut [V3],
    w: &mut [V3],
    vp: &mut [V3],
    wp: &mut [V3],
    f: &[V3],
    t: &[V3],
    mass: &[f64],
    inertia: &[f64],
    h: f64,
    dt: f64,
    predict: bool,
) {
    use std::arch::x86_64::*;
    let n = a + 8;
    assert!(x.len() >= n && v.len() >= n && w.len() >= n && vp.len() >= n && wp.len() >= n);
    assert!(f.len() >= n && t.len() >= n && mass.len() >= n && inertia.len() >= n);
    // lane k of register r holds component (8 r + k) mod 3 of particle (8 r + k) / 3
    static SPREAD: [[i64; 8]; 3] = [[0, 0, 0, 1, 1, 1, 2, 2], [2, 3, 3, 3, 4, 4, 4, 5], [5, 5, 6, 6, 6, 7, 7, 7]];
    let ptr = |s: &[V3]| s.as_ptr().add(a) as *const f64;
    let mptr = |s: &mut [V3]| s.as_mut_ptr().add(a) as *mut f64;
    let hv = _mm512_set1_pd(h);
    let hm = _mm512_div_pd(hv, _mm512_loadu_pd(mass.as_ptr().add(a)));
    let hi = _mm512_div_pd(hv, _mm512_loadu_pd(inertia.as_ptr().add(a)));
    let dtv = _mm512_set1_pd(dt);
    let (px, pv, pw, pvp, pwp) = (mptr(x), mptr(v), mptr(w), mptr(vp), mptr(wp));
    let (pf, pt) = (ptr(f), ptr(t));
    for (r, spread) in SPREAD.iter().enumerate() {
        let o = 8 * r;
        let idx = _mm512_loadu_si512(spread.as_ptr() as *const _);
        let dv = _mm512_mul_pd(_mm512_loadu_pd(pf.add(o)), _mm512_permutexvar_pd(idx, hm));
        let dw = _mm512_mul_pd(_mm512_loadu_pd(pt.add(o)), _mm512_permutexvar_pd(idx, hi));
        let mut vv = _mm512_add_pd(_mm512_loadu_pd(pv.add(o)), dv);
        let mut ww = _mm512_add_pd(_mm512_loadu_pd(pw.add(o)), dw);
        if DRIFT {
            vv = _mm512_add_pd(vv, dv);
            ww = _mm512_add_pd(ww, dw);
            let xx = _mm512_add_pd(_mm512_loadu_pd(px.add(o)), _mm512_mul_pd(vv, dtv));
            _mm512_storeu_pd(px.add(o), xx);
            let (vpp, wpp) = if predict { (_mm512_add_pd(vv, dv), _mm512_add_pd(ww, dw)) } else { (vv, ww) };
            _mm512_storeu_pd(pvp.add(o), vpp);
            _mm512_storeu_pd(pwp.add(o), wpp);
        }
        _mm512_storeu_pd(pv.add(o), vv);
        _mm512_storeu_pd(pw.add(o), ww);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// kick8 against the particle pass's scalar code (closing kick, then `open_step`), for both
    /// modes and both dashpot predictions, on numbers of many magnitudes: bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn kick8_is_the_scalar_kick_bit_for_bit() {
        if !have_kick8() {
            eprintln!("no AVX-512 F here: kick8 is not used, nothing to compare");
            return;
        }
        let mut rng = Rng::new(7);
        let mut num = |scale: f64| (rng.uniform() - 0.5) * scale * 10f64.powi((rng.next_u64() % 7) as i32 - 3);
        let n = 11; // a start offset of 3 and eight particles
        let vecs = |num: &mut dyn FnMut(f64) -> f64, s: f64| (0..n).map(|_| V3::new(num(s), num(s), num(s))).collect::<Vec<V3>>();
        for (drift, predict) in [(true, true), (true, false), (false, true)] {
            let (x0, v0, w0) = (vecs(&mut num, 1e-2), vecs(&mut num, 1.0), vecs(&mut num, 100.0));
            let (vp0, wp0) = (vecs(&mut num, 1.0), vecs(&mut num, 100.0));
            let (f, t) = (vecs(&mut num, 1e-5), vecs(&mut num, 1e-9));
            let mass: Vec<f64> = (0..n).map(|_| 1e-6 * (1.0 + num(1.0).abs())).collect();
            let inertia: Vec<f64> = (0..n).map(|_| 1e-13 * (1.0 + num(1.0).abs())).collect();
            let (h, dt) = (0.5e-6, 1e-6);
            let (mut x, mut v, mut w, mut vp, mut wp) = (x0.clone(), v0.clone(), w0.clone(), vp0.clone(), wp0.clone());
            unsafe {
                if drift {
                    kick8::<true>(3, &mut x, &mut v, &mut w, &mut vp, &mut wp, &f, &t, &mass, &inertia, h, dt, predict);
                } else {
                    kick8::<false>(3, &mut x, &mut v, &mut w, &mut vp, &mut wp, &f, &t, &mass, &inertia, h, dt, predict);
                }
            }
            let open = Domain::open();
            for i in 0..n {
                let (mut xs, mut vs, mut ws, mut vps, mut wps) = (x0[i], v0[i], w0[i], vp0[i], wp0[i]);
                if (3..11).contains(&i) {
                    let dv = f[i] * (h / mass[i]);
                    let dw = t[i] * (h / inertia[i]);
                    vs += dv;
                    ws += dw;
                    if drift {
                        open_step(&mut xs, &mut vs, &mut ws, &mut vps, &mut wps, dv, dw, dt, &open, predict);
                    }
                }
                let bits = |a: &V3| a.map(f64::to_bits);
                for (got, want) in [(&x[i], &xs), (&v[i], &vs), (&w[i], &ws), (&vp[i], &vps), (&wp[i], &wps)] {
                    assert_eq!(bits(got), bits(want), "particle {i}, drift {drift}, predict {predict}");
                }
            }
        }
    }
}
