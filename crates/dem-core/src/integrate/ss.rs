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

/// Whether [`kick8`] may run here (AVX-512, detected at run time: [`crate::simd::level`]).
pub fn have_kick8() -> bool {
    crate::simd::level() == crate::simd::Level::Avx512
}

/// What the particle pass notes of particle `i` after its kick (state `x, v, w`, dashpot velocity
/// `vp`): after a drift, the largest squared dashpot speed and squared displacement from the last
/// build (`x_ref`; infinite without one); and the first particle whose state is not finite.
/// [`kick8`] notes the same of its eight particles in vectors.
#[inline(always)]
#[allow(clippy::too_many_arguments)]
pub fn note_kicked(
    i: usize,
    drift: bool,
    (x, v, w, vp): (&V3, &V3, &V3, &V3),
    x_ref: Option<&V3>,
    domain: &Domain,
    bad: &mut usize,
    v2: &mut f64,
    d2: &mut f64,
) {
    if drift {
        *v2 = v2.max(vp.norm_squared());
        *d2 = d2.max(x_ref.map_or(f64::INFINITY, |r| domain.delta(x, r).norm_squared()));
    }
    // one test for NaN and infinity in all nine numbers: their sum is finite only if each is
    // (short of overflow near 1e308, itself a blown-up state)
    if !(v.sum() + w.sum() + x.sum()).is_finite() && *bad == usize::MAX {
        *bad = i;
    }
}

/// [`kick8`]'s running maxima of the squared dashpot speeds and displacements, a lane each
/// (their largest is [`note_kicked`]'s `v2` and `d2` over the same particles).
#[derive(Clone, Copy, Default)]
#[cfg_attr(not(target_arch = "x86_64"), allow(dead_code))]
pub struct Maxima8 {
    /// Squared dashpot speeds, m^2/s^2.
    pub v2: [f64; 8],
    /// Squared displacements since the last neighbour build, m^2.
    pub d2: [f64; 8],
}

impl Maxima8 {
    /// The largest of the lanes, (v2, d2).
    pub fn max(&self) -> (f64, f64) {
        (self.v2.iter().fold(0.0f64, |a, &b| a.max(b)), self.d2.iter().fold(0.0f64, |a, &b| a.max(b)))
    }
}

/// The particle pass's integrator work for the groups of eight particles `a..a + 8`,
/// `a + 8..a + 16`, ... that end by `end`, in vectors (one call per run of a task's particles,
/// the slices' lengths checked once per call): the closing half kick v += F (h/m), w += T (h/I) (h = dt/2) and, with `DRIFT`, the
/// next step's opening half kick, drift and dashpot velocities as in [`open_step`]. Eight
/// particles' vectors are 24 consecutive numbers, three registers; each particle's h/m is
/// spread over its three lanes by a permutation. Every operation is the scalar code's, in its
/// order, so the results are bit-identical to it. For an open box only ([`Domain::wrap`] is not
/// applied), and for particles the integrator moves (none frozen).
///
/// Then what [`note_kicked`] notes: with `DRIFT`, the squared dashpot speeds and displacements
/// from `x_ref` (infinite without it) into `max`, by the same sums once the components are
/// sorted into registers of x, y and z. Returns the first group not done: where fewer than
/// eight particles remain, or a group in which, for some component, |v| + |w| + |x| is 3e307
/// or more or not finite (kicked, not noted: the caller then calls [`note_kicked`] for its
/// eight and goes on after it; below that bound no sum of the nine numbers can overflow, so
/// each particle's is finite).
///
/// # Safety
/// The machine must have AVX-512 F ([`have_kick8`]). Every slice must hold at least `end`
/// entries (checked).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
#[inline]
#[allow(clippy::too_many_arguments)]
pub unsafe fn kick8<const DRIFT: bool>(
    mut a: usize,
    end: usize,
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
    x_ref: Option<&[V3]>,
    max: &mut Maxima8,
) -> usize {
    use std::arch::x86_64::*;
    let n = end;
    assert!(x.len() >= n && v.len() >= n && w.len() >= n && vp.len() >= n && wp.len() >= n);
    assert!(f.len() >= n && t.len() >= n && mass.len() >= n && inertia.len() >= n);
    assert!(x_ref.is_none_or(|r| r.len() >= n));
    // lane k of register r holds component (8 r + k) mod 3 of particle (8 r + k) / 3
    static SPREAD: [[i64; 8]; 3] = [[0, 0, 0, 1, 1, 1, 2, 2], [2, 3, 3, 3, 4, 4, 4, 5], [5, 5, 6, 6, 6, 7, 7, 7]];
    while a + 8 <= end {
        let ptr = |s: &[V3]| s.as_ptr().add(a) as *const f64;
        let mptr = |s: &mut [V3]| s.as_mut_ptr().add(a) as *mut f64;
        let hv = _mm512_set1_pd(h);
        let hm = _mm512_div_pd(hv, _mm512_loadu_pd(mass.as_ptr().add(a)));
        let hi = _mm512_div_pd(hv, _mm512_loadu_pd(inertia.as_ptr().add(a)));
        let dtv = _mm512_set1_pd(dt);
        let (px, pv, pw, pvp, pwp) = (mptr(x), mptr(v), mptr(w), mptr(vp), mptr(wp));
        let (pf, pt) = (ptr(f), ptr(t));
        // whether every lane's |v| + |w| + |x| is below 3e307, and each register's squared dashpot
        // velocity and displacement components
        let mut small: __mmask8 = 0xff;
        let (mut sv, mut sd) = ([_mm512_setzero_pd(); 3], [_mm512_setzero_pd(); 3]);
        for (r, spread) in SPREAD.iter().enumerate() {
            let o = 8 * r;
            let idx = _mm512_loadu_si512(spread.as_ptr() as *const _);
            let dv = _mm512_mul_pd(_mm512_loadu_pd(pf.add(o)), _mm512_permutexvar_pd(idx, hm));
            let dw = _mm512_mul_pd(_mm512_loadu_pd(pt.add(o)), _mm512_permutexvar_pd(idx, hi));
            let mut vv = _mm512_add_pd(_mm512_loadu_pd(pv.add(o)), dv);
            let mut ww = _mm512_add_pd(_mm512_loadu_pd(pw.add(o)), dw);
            let xx;
            if DRIFT {
                vv = _mm512_add_pd(vv, dv);
                ww = _mm512_add_pd(ww, dw);
                xx = _mm512_add_pd(_mm512_loadu_pd(px.add(o)), _mm512_mul_pd(vv, dtv));
                _mm512_storeu_pd(px.add(o), xx);
                let (vpp, wpp) = if predict { (_mm512_add_pd(vv, dv), _mm512_add_pd(ww, dw)) } else { (vv, ww) };
                _mm512_storeu_pd(pvp.add(o), vpp);
                _mm512_storeu_pd(pwp.add(o), wpp);
                sv[r] = _mm512_mul_pd(vpp, vpp);
                if let Some(xr) = x_ref {
                    let d = _mm512_sub_pd(xx, _mm512_loadu_pd((xr.as_ptr().add(a) as *const f64).add(o)));
                    sd[r] = _mm512_mul_pd(d, d);
                }
            } else {
                xx = _mm512_loadu_pd(px.add(o));
            }
            _mm512_storeu_pd(pv.add(o), vv);
            _mm512_storeu_pd(pw.add(o), ww);
            // false in a lane holding a NaN (the comparison is ordered), infinity or a large number
            let size = _mm512_add_pd(_mm512_add_pd(_mm512_abs_pd(vv), _mm512_abs_pd(ww)), _mm512_abs_pd(xx));
            small &= _mm512_cmp_pd_mask::<_CMP_LT_OQ>(size, _mm512_set1_pd(3e307));
        }
        if small != 0xff {
            return a;
        }
        if DRIFT {
            // norm_squared's sums, (x^2 + y^2) + z^2, once the components are sorted into registers
            use crate::simd::component;
            let norm2 = |s: &[__m512d; 3]| _mm512_add_pd(_mm512_add_pd(component(s, 0), component(s, 1)), component(s, 2));
            let v2 = _mm512_max_pd(norm2(&sv), _mm512_loadu_pd(max.v2.as_ptr()));
            _mm512_storeu_pd(max.v2.as_mut_ptr(), v2);
            let d2 = if x_ref.is_some() { _mm512_max_pd(norm2(&sd), _mm512_loadu_pd(max.d2.as_ptr())) } else { _mm512_set1_pd(f64::INFINITY) };
            _mm512_storeu_pd(max.d2.as_mut_ptr(), d2);
        }
        a += 8;
    }
    a
}

/// Whether [`kick4`] may run here (AVX2, detected at run time: [`crate::simd::level`]): the
/// kick of machines without AVX-512.
pub fn have_kick4() -> bool {
    crate::simd::level() >= crate::simd::Level::Avx2
}

/// [`kick8`] in groups of four particles, under AVX2: four particles' vectors are 12
/// numbers, three registers of four; the same operations in the same order, so bit-identical to
/// the scalar code as well. The notes go to lanes 0..4 of `max`.
///
/// With `plain` (flags indexed like the other slices, and the gravity), the flagged particles'
/// `f` and `t` are pass 1's block sums alone (the particle pass skipped them: no wall, no pair
/// record), and the kick completes them as the particle pass's sums would, F = g m + f and
/// T = 0 + t (the same additions: IEEE addition is commutative), without storing them. The
/// others' sums are complete; adding 0 to their torques changes no bit (a sum that starts from
/// +0 is never -0).
///
/// # Safety
/// The machine must have AVX2 ([`have_kick4`]). Every slice must hold at least `end` entries
/// (checked).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
#[inline]
#[allow(clippy::too_many_arguments)]
pub unsafe fn kick4<const DRIFT: bool>(
    mut a: usize,
    end: usize,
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
    x_ref: Option<&[V3]>,
    max: &mut Maxima8,
    plain: Option<(&[bool], V3)>,
) -> usize {
    use crate::simd::component4;
    use std::arch::x86_64::*;
    let n = end;
    assert!(x.len() >= n && v.len() >= n && w.len() >= n && vp.len() >= n && wp.len() >= n);
    assert!(f.len() >= n && t.len() >= n && mass.len() >= n && inertia.len() >= n);
    assert!(x_ref.is_none_or(|r| r.len() >= n));
    assert!(plain.is_none_or(|(p, _)| p.len() >= n));
    // lane k of register r holds component (4 r + k) mod 3 of particle (4 r + k) / 3: the
    // particles of the three registers' lanes are 0 0 0 1, 1 1 2 2 and 2 3 3 3
    let spread = |r: usize, q: __m256d| match r {
        0 => _mm256_permute4x64_pd::<0b01_00_00_00>(q),
        1 => _mm256_permute4x64_pd::<0b10_10_01_01>(q),
        _ => _mm256_permute4x64_pd::<0b11_11_11_10>(q),
    };
    // the gravity in the registers' layout of components
    let g = plain.map_or(V3::zeros(), |(_, g)| g);
    let gs = [_mm256_setr_pd(g.x, g.y, g.z, g.x), _mm256_setr_pd(g.y, g.z, g.x, g.y), _mm256_setr_pd(g.z, g.x, g.y, g.z)];
    while a + 4 <= end {
        let ptr = |s: &[V3]| s.as_ptr().add(a) as *const f64;
        let mptr = |s: &mut [V3]| s.as_mut_ptr().add(a) as *mut f64;
        let hv = _mm256_set1_pd(h);
        let m4 = _mm256_loadu_pd(mass.as_ptr().add(a));
        let hm = _mm256_div_pd(hv, m4);
        let hi = _mm256_div_pd(hv, _mm256_loadu_pd(inertia.as_ptr().add(a)));
        let dtv = _mm256_set1_pd(dt);
        let (px, pv, pw, pvp, pwp) = (mptr(x), mptr(v), mptr(w), mptr(vp), mptr(wp));
        let (pf, pt) = (ptr(f), ptr(t));
        let abs = |q: __m256d| _mm256_andnot_pd(_mm256_set1_pd(-0.0), q);
        let mut small = 0xf;
        let (mut sv, mut sd) = ([_mm256_setzero_pd(); 3], [_mm256_setzero_pd(); 3]);
        // with `plain`, all ones in the lanes of the flagged particles
        let flagged = plain.map(|(p, _)| {
            let bit = |k: usize| -(*p.get_unchecked(a + k) as i64);
            _mm256_castsi256_pd(_mm256_setr_epi64x(bit(0), bit(1), bit(2), bit(3)))
        });
        for r in 0..3 {
            let o = 4 * r;
            let (mut fr, mut tr) = (_mm256_loadu_pd(pf.add(o)), _mm256_loadu_pd(pt.add(o)));
            if let Some(keep) = flagged {
                let whole = _mm256_add_pd(fr, _mm256_mul_pd(gs[r], spread(r, m4)));
                fr = _mm256_blendv_pd(fr, whole, spread(r, keep));
                tr = _mm256_add_pd(tr, _mm256_setzero_pd());
            }
            let dv = _mm256_mul_pd(fr, spread(r, hm));
            let dw = _mm256_mul_pd(tr, spread(r, hi));
            let mut vv = _mm256_add_pd(_mm256_loadu_pd(pv.add(o)), dv);
            let mut ww = _mm256_add_pd(_mm256_loadu_pd(pw.add(o)), dw);
            let xx;
            if DRIFT {
                vv = _mm256_add_pd(vv, dv);
                ww = _mm256_add_pd(ww, dw);
                xx = _mm256_add_pd(_mm256_loadu_pd(px.add(o)), _mm256_mul_pd(vv, dtv));
                _mm256_storeu_pd(px.add(o), xx);
                let (vpp, wpp) = if predict { (_mm256_add_pd(vv, dv), _mm256_add_pd(ww, dw)) } else { (vv, ww) };
                _mm256_storeu_pd(pvp.add(o), vpp);
                _mm256_storeu_pd(pwp.add(o), wpp);
                sv[r] = _mm256_mul_pd(vpp, vpp);
                if let Some(xr) = x_ref {
                    let d = _mm256_sub_pd(xx, _mm256_loadu_pd((xr.as_ptr().add(a) as *const f64).add(o)));
                    sd[r] = _mm256_mul_pd(d, d);
                }
            } else {
                xx = _mm256_loadu_pd(px.add(o));
            }
            _mm256_storeu_pd(pv.add(o), vv);
            _mm256_storeu_pd(pw.add(o), ww);
            // false in a lane holding a NaN (the comparison is ordered), infinity or a large number
            let size = _mm256_add_pd(_mm256_add_pd(abs(vv), abs(ww)), abs(xx));
            small &= _mm256_movemask_pd(_mm256_cmp_pd::<_CMP_LT_OQ>(size, _mm256_set1_pd(3e307)));
        }
        if small != 0xf {
            return a;
        }
        if DRIFT {
            let norm2 = |s: &[__m256d; 3]| _mm256_add_pd(_mm256_add_pd(component4(s, 0), component4(s, 1)), component4(s, 2));
            let v2 = _mm256_max_pd(norm2(&sv), _mm256_loadu_pd(max.v2.as_ptr()));
            _mm256_storeu_pd(max.v2.as_mut_ptr(), v2);
            let d2 = if x_ref.is_some() { _mm256_max_pd(norm2(&sd), _mm256_loadu_pd(max.d2.as_ptr())) } else { _mm256_set1_pd(f64::INFINITY) };
            _mm256_storeu_pd(max.d2.as_mut_ptr(), d2);
        }
        a += 4;
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// x, v, w, vp, wp: the state a kick changes.
    type State<'a> = (&'a mut [V3], &'a mut [V3], &'a mut [V3], &'a mut [V3], &'a mut [V3]);

    /// kick8 (width 8) or kick4 (width 4) on the groups from `a` that end by `end`, if the
    /// machine runs it: the first group not done.
    #[cfg(target_arch = "x86_64")]
    #[allow(clippy::too_many_arguments)]
    fn kick_w(
        width: usize,
        drift: bool,
        (a, end): (usize, usize),
        (x, v, w, vp, wp): State,
        (f, t, mass, inertia): (&[V3], &[V3], &[f64], &[f64]),
        (h, dt, predict): (f64, f64, bool),
        x_ref: Option<&[V3]>,
        max: &mut Maxima8,
    ) -> Option<usize> {
        // SAFETY: each kick runs only where its feature was detected
        unsafe {
            Some(match (width, drift) {
                (8, _) if !have_kick8() => return None,
                (4, _) if !have_kick4() => return None,
                (8, true) => kick8::<true>(a, end, x, v, w, vp, wp, f, t, mass, inertia, h, dt, predict, x_ref, max),
                (8, false) => kick8::<false>(a, end, x, v, w, vp, wp, f, t, mass, inertia, h, dt, predict, x_ref, max),
                (4, true) => kick4::<true>(a, end, x, v, w, vp, wp, f, t, mass, inertia, h, dt, predict, x_ref, max, None),
                (4, false) => kick4::<false>(a, end, x, v, w, vp, wp, f, t, mass, inertia, h, dt, predict, x_ref, max, None),
                _ => unreachable!("no kick of width {width}"),
            })
        }
    }

    /// kick8 and kick4 against the particle pass's scalar code (closing kick, then
    /// `open_step`), for both modes and both dashpot predictions, on numbers of many magnitudes:
    /// bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn kick8_and_kick4_are_the_scalar_kick_bit_for_bit() {
        for width in [8, 4] {
            if !kick_bit_for_bit(width) {
                eprintln!("the kick of width {width} does not run here: nothing to compare");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn kick_bit_for_bit(width: usize) -> bool {
        let mut rng = Rng::new(7);
        let mut num = |scale: f64| (rng.uniform() - 0.5) * scale * 10f64.powi((rng.next_u64() % 7) as i32 - 3);
        let n = 3 + width; // a start offset of 3, then the particles kicked
        let vecs = |num: &mut dyn FnMut(f64) -> f64, s: f64| (0..n).map(|_| V3::new(num(s), num(s), num(s))).collect::<Vec<V3>>();
        for (drift, predict) in [(true, true), (true, false), (false, true)] {
            let (x0, v0, w0) = (vecs(&mut num, 1e-2), vecs(&mut num, 1.0), vecs(&mut num, 100.0));
            let (vp0, wp0) = (vecs(&mut num, 1.0), vecs(&mut num, 100.0));
            let (f, t) = (vecs(&mut num, 1e-5), vecs(&mut num, 1e-9));
            let mass: Vec<f64> = (0..n).map(|_| 1e-6 * (1.0 + num(1.0).abs())).collect();
            let inertia: Vec<f64> = (0..n).map(|_| 1e-13 * (1.0 + num(1.0).abs())).collect();
            let x_ref: Vec<V3> = x0.iter().map(|x| x + V3::new(num(1e-3), num(1e-3), num(1e-3))).collect();
            let (h, dt) = (0.5e-6, 1e-6);
            let (mut x, mut v, mut w, mut vp, mut wp) = (x0.clone(), v0.clone(), w0.clone(), vp0.clone(), wp0.clone());
            let mut max = Maxima8::default();
            let state = (&mut x[..], &mut v[..], &mut w[..], &mut vp[..], &mut wp[..]);
            let Some(stop) = kick_w(width, drift, (3, n), state, (&f, &t, &mass, &inertia), (h, dt, predict), Some(&x_ref), &mut max) else {
                return false;
            };
            let small = stop == n;
            let open = Domain::open();
            // the notes: the scalar code's maxima over the eight, bit for bit
            let (mut bad, mut v2, mut d2) = (usize::MAX, 0.0, 0.0);
            for i in 3..n {
                note_kicked(i, drift, (&x[i], &v[i], &w[i], &vp[i]), Some(&x_ref[i]), &open, &mut bad, &mut v2, &mut d2);
            }
            assert!(small && bad == usize::MAX);
            assert_eq!((max.max().0.to_bits(), max.max().1.to_bits()), (v2.to_bits(), d2.to_bits()), "drift {drift}, predict {predict}");
            // and lane by lane (one call: each lane holds its own particle's)
            for (k, i) in (3..n).enumerate() {
                let (v2, d2) = if drift { (vp[i].norm_squared(), open.delta(&x[i], &x_ref[i]).norm_squared()) } else { (0.0, 0.0) };
                assert_eq!(
                    (max.v2[k].to_bits(), max.d2[k].to_bits()),
                    (v2.to_bits(), d2.to_bits()),
                    "particle {i}, drift {drift}, predict {predict}"
                );
            }
            for i in 0..n {
                let (mut xs, mut vs, mut ws, mut vps, mut wps) = (x0[i], v0[i], w0[i], vp0[i], wp0[i]);
                if (3..n).contains(&i) {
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
        true
    }

    /// kick4 given block sums and `plain` flags is kick4 given the sums the particle pass would
    /// have completed (F = g m + f, T = 0 + t for the flagged particles), bit for bit, torques of
    /// -0 among them.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn kick4_completes_the_plain_particles_sums_as_the_particle_pass_would() {
        if !have_kick4() {
            eprintln!("the four-wide kick does not run here: nothing to compare");
            return;
        }
        let mut rng = Rng::new(11);
        let n = 16;
        let mut num = |scale: f64| (rng.uniform() - 0.5) * scale;
        let mut vecs = |s: f64| (0..n).map(|_| V3::new(num(s), num(s), num(s))).collect::<Vec<V3>>();
        let (x0, v0, mut w0, vp0, wp0) = (vecs(1e-2), vecs(1.0), vecs(100.0), vecs(1.0), vecs(100.0));
        let (f, mut t) = (vecs(1e-5), vecs(1e-9));
        // torques of -0 on spins of -0: only 0 + t (+0) leaves the spin +0
        for k in [2, 5] {
            (t[k], w0[k]) = (V3::new(-0.0, 0.0, -0.0), V3::new(-0.0, -0.0, -0.0));
        }
        let x_ref = vecs(1e-2);
        let mass: Vec<f64> = (0..n).map(|k| 1e-6 * (1.0 + 0.1 * k as f64)).collect();
        let inertia: Vec<f64> = (0..n).map(|k| 1e-13 * (1.0 + 0.2 * k as f64)).collect();
        let plain: Vec<bool> = (0..n).map(|k| k % 3 != 1).collect();
        let g = V3::new(0.3, -1.7, -9.81);
        // the sums as the particle pass's scalar code completes them
        let (mut fw, mut tw) = (f.clone(), t.clone());
        for k in (0..n).filter(|&k| plain[k]) {
            let (mut fi, mut ti) = (g * mass[k], V3::zeros());
            fi += f[k];
            ti += t[k];
            (fw[k], tw[k]) = (fi, ti);
        }
        let run = |f: &[V3], t: &[V3], plain: Option<(&[bool], V3)>| {
            let (mut x, mut v, mut w, mut vp, mut wp) = (x0.clone(), v0.clone(), w0.clone(), vp0.clone(), wp0.clone());
            let mut max = Maxima8::default();
            // SAFETY: AVX2 was detected; every slice holds n entries
            let stop = unsafe {
                kick4::<true>(
                    0,
                    n,
                    &mut x,
                    &mut v,
                    &mut w,
                    &mut vp,
                    &mut wp,
                    f,
                    t,
                    &mass,
                    &inertia,
                    0.5e-6,
                    1e-6,
                    true,
                    Some(&x_ref),
                    &mut max,
                    plain,
                )
            };
            assert_eq!(stop, n);
            let bits = |s: &[V3]| s.iter().map(|q| q.map(f64::to_bits)).collect::<Vec<_>>();
            (bits(&x), bits(&v), bits(&w), bits(&vp), bits(&wp), max.v2.map(f64::to_bits), max.d2.map(f64::to_bits))
        };
        assert!(run(&f, &t, Some((&plain, g))) == run(&fw, &tw, None));
        // and the flags matter: without them the block sums alone give other velocities
        assert!(run(&f, &t, None).1 != run(&fw, &tw, None).1);
    }

    /// One call of kick8 or kick4 over five groups is the same bits as a call per group, and stops
    /// at the first group it hands on (a NaN in the third), or where fewer than a group's
    /// particles remain.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn kicks_in_one_call_are_the_kicks_group_by_group_and_stop_at_a_blown_up_group() {
        for width in [8, 4] {
            let n = 5 * width + 3;
            let vecs = |s: f64| (0..n).map(|i| V3::new(s * i as f64, -s, 0.5 * s * i as f64)).collect::<Vec<V3>>();
            let (f, t, mass, inertia) = (vecs(1e-6), vecs(1e-9), vec![1e-6; n], vec![1e-13; n]);
            let x_ref = vecs(1e-3);
            let steps = (0.5e-6, 1e-6, true);
            for blown in [None, Some(2 * width + 1)] {
                let mut v0 = vecs(0.1);
                if let Some(b) = blown {
                    v0[b].x = f64::NAN;
                }
                // a call per group
                let (mut x1, mut v1, mut w1, mut vp1, mut wp1) = (vecs(1e-3), v0.clone(), vecs(1.0), vecs(0.0), vecs(0.0));
                let mut max1 = Maxima8::default();
                let mut stop1 = 0;
                while stop1 + width <= n {
                    let state = (&mut x1[..], &mut v1[..], &mut w1[..], &mut vp1[..], &mut wp1[..]);
                    match kick_w(width, true, (stop1, stop1 + width), state, (&f, &t, &mass, &inertia), steps, Some(&x_ref), &mut max1) {
                        Some(s) if s == stop1 + width => stop1 = s,
                        _ => break,
                    }
                }
                if stop1 == 0 && !(if width == 8 { have_kick8() } else { have_kick4() }) {
                    eprintln!("the kick of width {width} does not run here: nothing to compare");
                    break;
                }
                // in one call
                let (mut x2, mut v2, mut w2, mut vp2, mut wp2) = (vecs(1e-3), v0.clone(), vecs(1.0), vecs(0.0), vecs(0.0));
                let mut max2 = Maxima8::default();
                let state = (&mut x2[..], &mut v2[..], &mut w2[..], &mut vp2[..], &mut wp2[..]);
                let stop2 =
                    kick_w(width, true, (0, n), state, (&f, &t, &mass, &inertia), steps, Some(&x_ref), &mut max2).expect("the kick runs here");
                let want = blown.map_or(5 * width, |b| b / width * width);
                assert_eq!((stop1, stop2), (want, want), "width {width}, blown {blown:?}");
                let bits = |a: &[V3]| a.iter().map(|q| q.map(f64::to_bits)).collect::<Vec<_>>();
                for (a, b) in [(&x1, &x2), (&v1, &v2), (&w1, &w2), (&vp1, &vp2), (&wp1, &wp2)] {
                    assert_eq!(bits(a), bits(b), "width {width}, blown {blown:?}");
                }
                assert_eq!(max1.v2.map(f64::to_bits), max2.v2.map(f64::to_bits));
                assert_eq!(max1.d2.map(f64::to_bits), max2.d2.map(f64::to_bits));
            }
        }
    }

    /// kick8's and kick4's notes hand a state that is not finite, or near overflow, to the scalar
    /// notes; and without positions of the last build the displacement is infinite, as in
    /// `note_kicked`.
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn kick8_and_kick4_hand_blown_up_states_to_the_scalar_notes() {
        for width in [8, 4] {
            if !hands_blown_up_states_on(width) {
                eprintln!("the kick of width {width} does not run here: nothing to check");
            }
        }
    }

    #[cfg(target_arch = "x86_64")]
    fn hands_blown_up_states_on(width: usize) -> bool {
        let n = width;
        let one = |c: f64| vec![V3::new(c, -c, 0.5 * c); n];
        let (f, t, mass, inertia) = (one(1e-6), one(1e-9), vec![1e-6; n], vec![1e-13; n]);
        let run = |v0: Vec<V3>, x_ref: Option<&[V3]>| {
            let (mut x, mut v, mut w, mut vp, mut wp) = (one(1e-3), v0, one(1.0), one(0.0), one(0.0));
            let mut max = Maxima8::default();
            let state = (&mut x[..], &mut v[..], &mut w[..], &mut vp[..], &mut wp[..]);
            let small = kick_w(width, true, (0, n), state, (&f, &t, &mass, &inertia), (0.5e-6, 1e-6, true), x_ref, &mut max).map(|stop| stop == n);
            (small, max.max())
        };
        if run(one(0.1), None).0.is_none() {
            return false;
        }
        let run = |v0: Vec<V3>, x_ref: Option<&[V3]>| {
            let (small, m) = run(v0, x_ref);
            (small == Some(true), m)
        };
        let fine = one(0.1);
        let (small, (v2, d2)) = run(fine.clone(), None);
        assert!(small && v2 > 0.0 && d2 == f64::INFINITY);
        let (small, (_, d2)) = run(fine.clone(), Some(&one(1e-3)));
        assert!(small && d2 > 0.0 && d2.is_finite());
        for blown in [f64::NAN, f64::INFINITY, -f64::INFINITY, 4e307, -1e308] {
            let mut v0 = fine.clone();
            v0[width - 3].y = blown;
            let (small, (v2, d2)) = run(v0, None);
            assert!(!small, "{blown:e} not handed on");
            assert_eq!((v2, d2), (0.0, 0.0), "{blown:e}: the maxima were noted although handed on");
        }
        // below the bound the nine numbers' sum is finite, and kick8 keeps the notes
        let mut v0 = fine.clone();
        v0[width - 3].y = 2e307;
        assert!(run(v0, None).0);
        true
    }
}
