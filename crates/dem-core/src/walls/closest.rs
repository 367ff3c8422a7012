//! Closest points on the wall primitives, in the wall's frame: origin `o`, unit axis `a`.
//!
//! Every function returns the point of the surface nearest to `x` and never NaN, including the
//! degenerate forms (a zero vector, radius or length makes a line, a ring or a point). Where a
//! direction is undefined (a point exactly on a symmetry axis) a fixed perpendicular is used.
//! The triangle uses parry's projection; the others are closed forms checked against a
//! brute-force sampler in the tests.

use crate::state::V3;
use parry3d_f64::math::Point;
use parry3d_f64::query::PointQuery;
use parry3d_f64::shape::Triangle;

/// A unit vector perpendicular to unit `a` (fixed choice).
#[inline]
pub fn perpendicular(a: &V3) -> V3 {
    let t = if a[0].abs() < 0.9 { V3::x() } else { V3::y() };
    (t - a * a.dot(&t)).normalize()
}

/// Closest point of the segment [p, q] to x (a point when p = q).
#[inline]
pub fn segment(x: &V3, p: &V3, q: &V3) -> V3 {
    let d = q - p;
    let l2 = d.norm_squared();
    if l2 == 0.0 {
        return *p;
    }
    let t = ((x - p).dot(&d) / l2).clamp(0.0, 1.0);
    p + d * t
}

/// Closest point of the triangle (o, o + v1, o + v2).
pub fn triangle(x: &V3, o: &V3, v1: &V3, v2: &V3) -> V3 {
    let (b, c) = (o + v1, o + v2);
    let area2 = v1.cross(v2).norm_squared();
    if area2 <= 1e-24 * v1.norm_squared() * v2.norm_squared() || area2 == 0.0 {
        // degenerate: a segment or a point; the nearest of the three edges
        return nearest(x, &[segment(x, o, &b), segment(x, &b, &c), segment(x, &c, o)]);
    }
    let tri = Triangle::new(Point::from(*o), Point::from(b), Point::from(c));
    tri.project_local_point(&Point::from(*x), false).point.coords
}

/// Closest point of the parallelogram o + s v1 + t v2, s, t in [0, 1] (a rectangle when
/// v1 . v2 = 0), as the nearer of its two triangles.
pub fn rectangle(x: &V3, o: &V3, v1: &V3, v2: &V3) -> V3 {
    let far = o + v1 + v2;
    nearest(x, &[triangle(x, o, v1, v2), triangle(x, &far, &(-v1), &(-v2))])
}

/// Closest point of the annulus (disk with a hole) centred at o, normal a.
pub fn disk(x: &V3, o: &V3, a: &V3, radius: f64, hole: f64) -> V3 {
    let d = x - o;
    let radial = d - a * d.dot(a);
    let rho = radial.norm();
    let dir = if rho > 0.0 { radial / rho } else { perpendicular(a) };
    o + dir * rho.clamp(hole, radius)
}

/// Closest point of the infinite cylinder of the given radius about the axis through o along a.
pub fn cylinder_infinite(x: &V3, o: &V3, a: &V3, radius: f64) -> V3 {
    let d = x - o;
    let h = d.dot(a);
    let radial = d - a * h;
    let rho = radial.norm();
    let dir = if rho > 0.0 { radial / rho } else { perpendicular(a) };
    o + a * h + dir * radius
}

/// Closest point of the finite tapered cylinder (a cone frustum without caps) centred at o with
/// axis a: radius `radius` at h = +length/2 and radius (1 - taper) at h = -length/2, so with a
/// pointing up and taper > 0 it narrows downwards like a hopper.
pub fn cylinder_finite(x: &V3, o: &V3, a: &V3, radius: f64, length: f64, taper: f64) -> V3 {
    let d = x - o;
    let h = d.dot(a);
    let radial = d - a * h;
    let rho = radial.norm();
    let dir = if rho > 0.0 { radial / rho } else { perpendicular(a) };
    // closest point of the generating segment in the (h, rho) half-plane
    let p = (-0.5 * length, radius * (1.0 - taper));
    let q = (0.5 * length, radius);
    let (dh, dr) = (q.0 - p.0, q.1 - p.1);
    let l2 = dh * dh + dr * dr;
    let t = if l2 > 0.0 { (((h - p.0) * dh + (rho - p.1) * dr) / l2).clamp(0.0, 1.0) } else { 0.0 };
    o + a * (p.0 + t * dh) + dir * (p.1 + t * dr)
}

/// Closest point of the spherical shell of radius `radius` centred at o, with the cap around +a
/// of full opening angle `open` (radians) removed: 0 is a whole sphere, pi a hemispherical bowl
/// open towards +a.
pub fn shell(x: &V3, o: &V3, a: &V3, radius: f64, open: f64) -> V3 {
    let d = x - o;
    let r = d.norm();
    let u = if r > 0.0 { d / r } else { -a };
    let half = 0.5 * open;
    let cos_t = u.dot(a).clamp(-1.0, 1.0);
    if cos_t <= half.cos() {
        return o + u * radius; // outside the opening: the sphere's own closest point
    }
    // inside the opening cone: the nearest point of the rim at the same azimuth
    let radial = u - a * cos_t;
    let rn = radial.norm();
    let dir = if rn > 0.0 { radial / rn } else { perpendicular(a) };
    o + (a * half.cos() + dir * half.sin()) * radius
}

fn nearest(x: &V3, candidates: &[V3]) -> V3 {
    let mut best = candidates[0];
    for c in &candidates[1..] {
        if (x - c).norm_squared() < (x - best).norm_squared() {
            best = *c;
        }
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;

    /// Brute force: the minimum distance over a parametrised surface f(s, t), (s, t) in [0, 1]^2,
    /// by a grid search refined around the best sample until the cell is below 1e-13.
    fn brute(x: &V3, f: &dyn Fn(f64, f64) -> V3) -> f64 {
        let n = 96;
        let (mut s0, mut s1, mut t0, mut t1) = (0.0f64, 1.0f64, 0.0f64, 1.0f64);
        let mut best = f64::INFINITY;
        let (mut bs, mut bt) = (0.0, 0.0);
        for _ in 0..200 {
            for i in 0..=n {
                for j in 0..=n {
                    let s = s0 + (s1 - s0) * i as f64 / n as f64;
                    let t = t0 + (t1 - t0) * j as f64 / n as f64;
                    let d = (x - f(s, t)).norm();
                    if d < best {
                        best = d;
                        bs = s;
                        bt = t;
                    }
                }
            }
            let (ws, wt) = ((s1 - s0) * 12.0 / n as f64, (t1 - t0) * 12.0 / n as f64);
            s0 = (bs - ws).max(0.0);
            s1 = (bs + ws).min(1.0);
            t0 = (bt - wt).max(0.0);
            t1 = (bt + wt).min(1.0);
            if s1 - s0 < 1e-13 && t1 - t0 < 1e-13 {
                break;
            }
        }
        best
    }

    /// Azimuth over one and a half turns, so a minimum is never at the parameter's edge.
    fn ang(t: f64) -> f64 {
        std::f64::consts::TAU * (1.5 * t - 0.25)
    }

    fn frame(a: V3) -> (V3, V3, V3) {
        let a = a.normalize();
        let e1 = perpendicular(&a);
        (a, e1, a.cross(&e1))
    }

    fn check(name: &str, closest: &dyn Fn(&V3) -> V3, surface: &dyn Fn(f64, f64) -> V3, on: &dyn Fn(&V3) -> bool) {
        let mut rng = Rng::new(42);
        for k in 0..60 {
            let x = V3::new(rng.range(-2.0, 2.0), rng.range(-2.0, 2.0), rng.range(-2.0, 2.0));
            let c = closest(&x);
            assert!(c.iter().all(|v| v.is_finite()), "{name}: NaN for {x:?}");
            assert!(on(&c), "{name}: closest point {c:?} is not on the surface");
            let (d, b) = ((x - c).norm(), brute(&x, surface));
            assert!((d - b).abs() < 1e-9, "{name} sample {k}: closest {d:.12}, brute force {b:.12}");
        }
    }

    #[test]
    fn primitives_match_brute_force() {
        let o = V3::new(0.1, -0.2, 0.3);
        let (a, e1, e2) = frame(V3::new(0.3, 0.4, 1.0));
        // disk with a hole
        let (r, hole) = (1.0, 0.4);
        check("disk", &|x| disk(x, &o, &a, r, hole), &|s, t| o + (e1 * (ang(t)).cos() + e2 * (ang(t)).sin()) * (hole + (r - hole) * s), &|c| {
            ((c - o).dot(&a)).abs() < 1e-12 && (hole - 1e-12..=r + 1e-12).contains(&(c - o).norm())
        });
        // finite tapered cylinder
        let (r, l, taper) = (0.8, 1.5, 0.6);
        check(
            "frustum",
            &|x| cylinder_finite(x, &o, &a, r, l, taper),
            &|s, t| o + a * (-0.5 * l + l * s) + (e1 * (ang(t)).cos() + e2 * (ang(t)).sin()) * (r * (1.0 - taper) + r * taper * s),
            &|c| {
                let h = (c - o).dot(&a);
                let rho = ((c - o) - a * h).norm();
                h.abs() <= 0.5 * l + 1e-12 && (rho - r * (1.0 - taper * (0.5 - h / l))).abs() < 1e-12
            },
        );
        // spherical shell with an opening of 100 degrees
        let (r, open) = (0.9, 100f64.to_radians());
        let half = 0.5 * open;
        check(
            "shell",
            &|x| shell(x, &o, &a, r, open),
            &|s, t| {
                let th = half + (std::f64::consts::PI - half) * s;
                o + (a * th.cos() + (e1 * (ang(t)).cos() + e2 * (ang(t)).sin()) * th.sin()) * r
            },
            &|c| ((c - o).norm() - r).abs() < 1e-12 && (c - o).dot(&a) / r <= half.cos() + 1e-12,
        );
        // triangle and rectangle
        let (v1, v2) = (V3::new(1.0, 0.2, -0.3), V3::new(-0.4, 0.9, 0.5));
        check("triangle", &|x| triangle(x, &o, &v1, &v2), &|s, t| o + v1 * (s * (1.0 - t)) + v2 * (s * t), &|c| {
            ((c - o).dot(&v1.cross(&v2))).abs() < 1e-12
        });
        check("rectangle", &|x| rectangle(x, &o, &v1, &v2), &|s, t| o + v1 * s + v2 * t, &|c| ((c - o).dot(&v1.cross(&v2))).abs() < 1e-12);
        // infinite cylinder, within |h| <= 2 of the origin (the samples' range)
        check(
            "cylinder-infinite",
            &|x| cylinder_infinite(x, &o, &a, 0.7),
            &|s, t| o + a * (-6.0 + 12.0 * s) + (e1 * (ang(t)).cos() + e2 * (ang(t)).sin()) * 0.7,
            &|c| (((c - o) - a * (c - o).dot(&a)).norm() - 0.7).abs() < 1e-12,
        );
    }

    #[test]
    fn degenerate_forms_never_give_nan() {
        let o = V3::zeros();
        let a = V3::z();
        let x = V3::new(0.3, -0.1, 0.5);
        let on_axis = V3::new(0.0, 0.0, 0.5);
        // a disk of zero radius is a point
        assert_eq!(disk(&x, &o, &a, 0.0, 0.0), o);
        // a point on the axis of a disk with a hole goes to the hole's rim
        assert!((disk(&on_axis, &o, &a, 1.0, 0.25).norm() - 0.25).abs() < 1e-15);
        // zero-radius cylinders are lines, zero length and radius a point, zero length a ring
        assert_eq!(cylinder_infinite(&x, &o, &a, 0.0), V3::new(0.0, 0.0, 0.5));
        assert_eq!(cylinder_finite(&x, &o, &a, 0.0, 0.4, 0.0), V3::new(0.0, 0.0, 0.2));
        assert_eq!(cylinder_finite(&x, &o, &a, 0.0, 0.0, 0.0), o);
        let ring = cylinder_finite(&x, &o, &a, 1.0, 0.0, 0.0);
        assert!((ring.norm() - 1.0).abs() < 1e-15 && ring[2] == 0.0);
        assert!(cylinder_finite(&on_axis, &o, &a, 1.0, 1.0, 0.5).iter().all(|c| c.is_finite()));
        // a shell of zero radius is a point; the centre of a shell maps onto it
        assert_eq!(shell(&x, &o, &a, 0.0, 1.0), o);
        assert!((shell(&o, &o, &a, 1.0, 1.0) - V3::new(0.0, 0.0, -1.0)).norm() < 1e-15);
        // a point on the axis inside the opening goes to the rim
        let rim = shell(&V3::new(0.0, 0.0, 2.0), &o, &a, 1.0, std::f64::consts::FRAC_PI_2);
        assert!((rim[2] - std::f64::consts::FRAC_PI_4.cos()).abs() < 1e-15);
        // triangles and rectangles with a zero or parallel vector are segments or points
        let v = V3::new(1.0, 0.0, 0.0);
        assert_eq!(triangle(&x, &o, &v, &V3::zeros()), V3::new(0.3, 0.0, 0.0));
        assert_eq!(triangle(&x, &o, &V3::zeros(), &V3::zeros()), o);
        assert_eq!(triangle(&x, &o, &v, &(v * 2.0)), V3::new(0.3, 0.0, 0.0));
        assert_eq!(rectangle(&x, &o, &V3::zeros(), &v), V3::new(0.3, 0.0, 0.0));
        assert_eq!(rectangle(&x, &o, &V3::zeros(), &V3::zeros()), o);
    }
}
