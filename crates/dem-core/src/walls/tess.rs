//! Triangles of a wall's surface, for viewers (Foxglove triangle lists, POV-Ray meshes).
//!
//! Points are relative to the wall's origin, at rotation angle zero; a viewer places them at time
//! t as `origin_at(t) + rotate(p, orient, angle_at(t))`. Unbounded shapes (plane, infinite
//! cylinder) are cut to `extent` from the origin; zero-size forms (a point, a line) give no
//! triangles.

use super::{perpendicular, Geometry, Wall};
use crate::state::V3;
use std::f64::consts::{PI, TAU};

/// Segments around a circle.
const SEGMENTS: usize = 48;

/// A triangle list.
#[derive(Clone, Debug, Default)]
pub struct Triangles {
    /// Vertices relative to the wall origin, m.
    pub points: Vec<V3>,
    /// Vertex indices, three per triangle.
    pub indices: Vec<[u32; 3]>,
}

impl Triangles {
    fn quad_strip(&mut self, a: &[V3], b: &[V3]) {
        let base = self.points.len() as u32;
        let n = a.len() as u32;
        self.points.extend_from_slice(a);
        self.points.extend_from_slice(b);
        for k in 0..n - 1 {
            self.indices.push([base + k, base + k + 1, base + n + k]);
            self.indices.push([base + k + 1, base + n + k + 1, base + n + k]);
        }
    }
}

/// The wall's surface as triangles (unbounded shapes cut at `extent`).
pub fn tessellate(w: &Wall, extent: f64) -> Triangles {
    let a = w.orient;
    let u = perpendicular(&a);
    let v = a.cross(&u);
    let ring = |r: f64, z: f64, from: f64, to: f64| -> Vec<V3> {
        (0..=SEGMENTS).map(|k| from + (to - from) * k as f64 / SEGMENTS as f64).map(|p| (u * p.cos() + v * p.sin()) * r + a * z).collect()
    };
    let mut t = Triangles::default();
    match &w.geometry {
        Geometry::Plane => {
            let e = extent;
            t.points = vec![(-u - v) * e, (u - v) * e, (u + v) * e, (-u + v) * e];
            t.indices = vec![[0, 1, 2], [0, 2, 3]];
        }
        Geometry::Triangle { v1, v2 } => {
            if v1.cross(v2).norm() > 0.0 {
                t.points = vec![V3::zeros(), *v1, *v2];
                t.indices = vec![[0, 1, 2]];
            }
        }
        Geometry::Rectangle { v1, v2 } => {
            if v1.cross(v2).norm() > 0.0 {
                t.points = vec![V3::zeros(), *v1, v1 + v2, *v2];
                t.indices = vec![[0, 1, 2], [0, 2, 3]];
            }
        }
        Geometry::Disk { radius, hole } => {
            if *radius > 0.0 {
                t.quad_strip(&ring(*hole, 0.0, 0.0, TAU), &ring(*radius, 0.0, 0.0, TAU));
            }
        }
        Geometry::CylinderInfinite { radius } => {
            if *radius > 0.0 {
                t.quad_strip(&ring(*radius, -extent, 0.0, TAU), &ring(*radius, extent, 0.0, TAU));
            }
        }
        Geometry::CylinderFinite { radius, length, taper } => {
            if *radius > 0.0 && *length > 0.0 {
                t.quad_strip(&ring(radius * (1.0 - taper), -0.5 * length, 0.0, TAU), &ring(*radius, 0.5 * length, 0.0, TAU));
            }
        }
        Geometry::Shell { radius, open } => {
            if *radius > 0.0 {
                // polar angle from +orient, from the rim of the opening (open / 2) to the bottom (pi)
                let bands = SEGMENTS / 2;
                let theta = |k: usize| 0.5 * open + (PI - 0.5 * open) * k as f64 / bands as f64;
                for k in 0..bands {
                    let (t0, t1) = (theta(k), theta(k + 1));
                    t.quad_strip(&ring(radius * t0.sin(), radius * t0.cos(), 0.0, TAU), &ring(radius * t1.sin(), radius * t1.cos(), 0.0, TAU));
                }
            }
        }
        Geometry::Mesh(m) => {
            t.points = m.vertices().iter().map(|p| p.coords).collect();
            t.indices = m.indices().to_vec();
        }
    }
    t
}

#[cfg(test)]
mod tests {
    use super::*;

    fn wall(geometry: Geometry) -> Wall {
        Wall::new("w", geometry, V3::new(1.0, 2.0, 3.0), V3::new(0.0, 0.6, 0.8))
    }

    /// Every vertex lies on the wall's surface (the closest-point distance is zero).
    #[test]
    fn vertices_lie_on_the_surface() {
        for g in [
            Geometry::Plane,
            Geometry::Disk { radius: 0.5, hole: 0.2 },
            Geometry::CylinderInfinite { radius: 0.3 },
            Geometry::CylinderFinite { radius: 0.4, length: 1.0, taper: 0.5 },
            Geometry::Shell { radius: 0.7, open: 1.0 },
            Geometry::Rectangle { v1: V3::new(1.0, 0.0, 0.0), v2: V3::new(0.0, 0.8, -0.6) },
        ] {
            let w = wall(g.clone());
            let t = tessellate(&w, 2.0);
            assert!(!t.indices.is_empty(), "{g:?}");
            for p in &t.points {
                let x = w.origin + p;
                let d = w.closest(&x, 0.0, 1.0).map(|s| s.dist).unwrap_or(f64::INFINITY);
                assert!(d < 1e-12, "{g:?}: vertex {p:?} is {d} off the surface");
            }
            assert!(t.indices.iter().flatten().all(|&k| (k as usize) < t.points.len()));
        }
        assert!(tessellate(&wall(Geometry::Disk { radius: 0.0, hole: 0.0 }), 1.0).indices.is_empty());
    }
}
