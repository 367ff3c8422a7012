//! Times of impact for the hard-sphere integrator.
//!
//! Two free particles in a common uniform field move in straight lines relative to each other, so
//! their impact time is the smaller root of a quadratic ([`pair`]). A particle on its parabola
//! against a static or uniformly moving plane is a quadratic too ([`plane`]). Everything else (curved
//! walls, oscillating walls, meshes, particles stuck to walls) goes through [`first_root`]:
//! conservative advancement, whose steps can never pass the first root, plus a probe that turns a
//! sign change into a bracket refined by the Illinois method.

use crate::state::V3;

/// Outcome of a search for the first impact in a time window.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Hit {
    /// Impact at this offset from the window's start.
    At(f64),
    /// No root before this offset, but the iteration budget ran out (a grazing approach): search
    /// again from there.
    Recheck(f64),
    /// No impact in the window.
    None,
}

/// Earliest tau in [0, t_max] with |d + w tau| = sigma while approaching (d . w < 0); a pair
/// already touching or overlapped and approaching collides at once.
#[inline]
pub fn pair(d: &V3, w: &V3, sigma: f64, t_max: f64) -> Option<f64> {
    let b = d.dot(w);
    if b >= 0.0 {
        return None;
    }
    let c = d.norm_squared() - sigma * sigma;
    if c <= 0.0 {
        return Some(0.0);
    }
    // quick reject: the gap cannot close within t_max
    let a = w.norm_squared();
    let disc = b * b - a * c;
    if disc < 0.0 {
        return None;
    }
    let tau = c / (-b + disc.sqrt()); // the smaller root, in a form without cancellation
    (tau <= t_max).then_some(tau)
}

/// Smallest tau in [0, t_max] at which q(tau) = a tau^2 + b tau + c reaches zero while decreasing
/// (q is the gap: positive apart). A negative gap that is already closing gives 0.
pub fn quadratic_gap(a: f64, b: f64, c: f64, t_max: f64) -> Option<f64> {
    if c <= 0.0 && b < 0.0 {
        return Some(0.0);
    }
    let closing = |t: f64| 2.0 * a * t + b < 0.0;
    let mut roots = [f64::NAN; 2];
    if a == 0.0 {
        if b != 0.0 {
            roots[0] = -c / b;
        }
    } else {
        let disc = b * b - 4.0 * a * c;
        if disc < 0.0 {
            return None;
        }
        let q = -0.5 * (b + b.signum() * disc.sqrt());
        if q != 0.0 {
            roots = [q / a, c / q];
        } else {
            roots = [0.0, 0.0];
        }
        if roots[0] > roots[1] {
            roots.swap(0, 1);
        }
    }
    roots.into_iter().find(|&t| t >= 0.0 && t <= t_max && closing(t))
}

/// Gap `f` and its rate `df` (negative while approaching) at one instant.
#[derive(Clone, Copy, Debug)]
pub struct Gap {
    /// Distance to contact, m (negative when overlapped).
    pub f: f64,
    /// d f / d t, m/s.
    pub df: f64,
}

/// Conservative-advancement iterations before a search hands back a [`Hit::Recheck`].
pub const MAX_ITERATIONS: usize = 64;

/// First time in [0, t_max] at which the gap closes while approaching, for a gap whose rate is
/// bounded by `lipschitz` (m/s) over the window. `tol` is the gap treated as contact, m.
///
/// Conservative advancement: from a time with gap f > 0 no root lies within f / L, so each step
/// t += f / L is safe and the iterates rise monotonically to the first root. A probe at the
/// later time that finds the gap negative gives a bracket with a sign
/// change, refined by Illinois regula falsi (the lower end always keeps a positive gap, so the
/// impact is reported just before contact, never inside it). The probe sits at twice the
/// straight-line estimate t + 2 f / |df|, so it lands past the root of concave gaps (a falling
/// ball) and of convex ones (a straight line passing a curved surface) alike. A bracket holding
/// three roots (in, out and in again within one probe distance) would be resolved to one of them.
pub fn first_root(eval: impl Fn(f64) -> Gap, lipschitz: f64, t_max: f64, tol: f64) -> Hit {
    #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN fails the test too
    if !(lipschitz > 0.0) {
        return Hit::None;
    }
    let mut t = 0.0;
    let mut g = eval(t);
    for _ in 0..MAX_ITERATIONS {
        if g.f <= tol {
            if g.df < 0.0 {
                return Hit::At(t);
            }
            // touching but separating (just after a bounce): step off the surface
            t += (2.0 * tol - g.f) / lipschitz;
        } else {
            let safe = g.f / lipschitz;
            if g.df < 0.0 {
                // twice the straight-line estimate: past the root of a convex gap too
                let probe = t + 2.0 * g.f / -g.df;
                if probe > t + safe && probe <= t_max {
                    let gp = eval(probe);
                    if gp.f < 0.0 {
                        return Hit::At(illinois(&eval, t, g.f, probe, gp.f, tol));
                    }
                }
            }
            t += safe;
        }
        if t > t_max {
            return Hit::None;
        }
        g = eval(t);
    }
    Hit::Recheck(t)
}

/// Refines a bracket (f(a) > 0 > f(b)) to a point with gap in [0, tol], or a bracket narrower than
/// round-off; returns the positive-gap end.
fn illinois(eval: &impl Fn(f64) -> Gap, mut a: f64, mut fa: f64, mut b: f64, mut fb: f64, tol: f64) -> f64 {
    let mut side = 0i8;
    for _ in 0..100 {
        if fa <= tol || b - a <= 1e-15 * b.abs().max(1e-300) {
            break;
        }
        let m = (a * fb - b * fa) / (fb - fa);
        let m = if m > a && m < b { m } else { 0.5 * (a + b) };
        let fm = eval(m).f;
        if fm >= 0.0 {
            (a, fa) = (m, fm);
            if side == 1 {
                fb *= 0.5;
            }
            side = 1;
        } else {
            (b, fb) = (m, fm);
            if side == -1 {
                fa *= 0.5;
            }
            side = -1;
        }
    }
    a
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn head_on_pair() {
        let d = V3::new(3.0, 0.0, 0.0);
        let w = V3::new(-2.0, 0.0, 0.0);
        assert!((pair(&d, &w, 1.0, 10.0).unwrap() - 1.0).abs() < 1e-15);
        assert_eq!(pair(&d, &(-w), 1.0, 10.0), None);
        assert_eq!(pair(&d, &w, 1.0, 0.5), None);
        // a miss: offset by more than sigma
        assert_eq!(pair(&V3::new(3.0, 1.5, 0.0), &w, 1.0, 10.0), None);
    }

    #[test]
    fn quadratic_gap_falling_and_rising() {
        // gap 1 - t^2/2: reaches zero at sqrt(2) while closing
        let t = quadratic_gap(-0.5, 0.0, 1.0, 10.0).unwrap();
        assert!((t - 2f64.sqrt()).abs() < 1e-15);
        // just bounced: gap ~0, rising at 1, falling back under g = 1: next impact at t = 2
        let t = quadratic_gap(-0.5, 1.0, -1e-17, 10.0).unwrap();
        assert!((t - 2.0).abs() < 1e-12, "{t}");
        assert_eq!(quadratic_gap(0.0, 1.0, 1.0, 10.0), None);
    }

    #[test]
    fn first_root_matches_the_parabola_and_never_passes_the_first_root() {
        // a ball falling onto a plane at height 0 from h = 1 with v = 0.3 upwards, g = 9.81
        let (h, v, g) = (1.0, 0.3, 9.81);
        let eval = |t: f64| Gap { f: h + v * t - 0.5 * g * t * t, df: v - g * t };
        let exact = (v + (v * v + 2.0 * g * h).sqrt()) / g;
        let l = v + g * 1.0;
        match first_root(eval, l, 1.0, 1e-13) {
            Hit::At(t) => {
                assert!(t <= exact && exact - t < 1e-12, "{t} vs {exact}");
            }
            other => panic!("{other:?}"),
        }
        // a gap that dips below zero twice (enter at 1, leave at 2, enter at 3): the first
        let eval = |t: f64| Gap { f: -((t - 1.0) * (t - 2.0) * (t - 3.0)), df: -(3.0 * t * t - 12.0 * t + 11.0) };
        match first_root(eval, 11.0, 4.0, 1e-13) {
            Hit::At(t) => assert!((t - 1.0).abs() < 1e-10, "{t}"),
            other => panic!("{other:?}"),
        }
    }
}
