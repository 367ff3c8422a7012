//! Walls: infinite-mass surfaces with motion, a material and drawing attributes.
//!
//! A wall is a [`Geometry`] (one tagged enum: adding a variant makes the compiler list every `match`
//! to extend) plus a [`Motion`]. The engines ask a wall one question, [`Wall::closest`]: the closest
//! point of its surface to a sphere centre at a time t, with the unit normal towards the centre.
//! The wall's velocity at that point enters the contact law.

mod closest;
pub mod mesh;
pub mod tess;

use crate::state::V3;
pub use closest::perpendicular;

/// Wall shapes (`docs/physics.md`), each in the frame of the wall's origin and unit `orient`.
/// All are two-sided surfaces: a particle is pushed away from whichever side its centre is on.
#[derive(Clone, Debug)]
pub enum Geometry {
    /// Infinite plane through the origin, normal `orient`.
    Plane,
    /// Triangle (origin, origin + v1, origin + v2); a zero or parallel vector makes a line or a point.
    Triangle {
        /// Vector to the second vertex, m.
        v1: V3,
        /// Vector to the third vertex, m.
        v2: V3,
    },
    /// Parallelogram origin + s v1 + t v2 (s, t in [0, 1]): a rectangle when v1 . v2 = 0.
    Rectangle {
        /// First edge vector, m.
        v1: V3,
        /// Second edge vector, m.
        v2: V3,
    },
    /// Disk centred at the origin, normal `orient`, with a central hole; radius 0 is a point.
    Disk {
        /// Outer radius, m.
        radius: f64,
        /// Hole radius, m.
        hole: f64,
    },
    /// Infinite cylinder about the axis through the origin along `orient`; radius 0 is a line.
    CylinderInfinite {
        /// Radius, m.
        radius: f64,
    },
    /// Finite cylinder without caps, centred at the origin along `orient`, radius `radius` at
    /// +length/2 and radius (1 - taper) at -length/2 (a funnel or hopper for taper > 0).
    /// Zero length is a ring, zero radius a line, both a point.
    CylinderFinite {
        /// Radius at the +orient end, m.
        radius: f64,
        /// Length along the axis, m.
        length: f64,
        /// Fractional narrowing towards the -orient end, in [0, 1].
        taper: f64,
    },
    /// Triangle mesh (from STL or OBJ), its vertices relative to the origin.
    Mesh(std::sync::Arc<parry3d_f64::shape::TriMesh>),
    /// Spherical shell centred at the origin without the cap of full angle `open` around +orient
    /// (0: whole sphere; pi: a bowl open towards +orient); radius 0 is a point.
    Shell {
        /// Radius, m.
        radius: f64,
        /// Opening angle, rad.
        open: f64,
    },
}

impl Geometry {
    /// The scene-file name of the type.
    pub fn type_name(&self) -> &'static str {
        match self {
            Geometry::Plane => "plane",
            Geometry::Triangle { .. } => "triangle",
            Geometry::Rectangle { .. } => "rectangle",
            Geometry::Disk { .. } => "disk",
            Geometry::CylinderInfinite { .. } => "cylinder-infinite",
            Geometry::CylinderFinite { .. } => "cylinder-finite",
            Geometry::Mesh(_) => "mesh",
            Geometry::Shell { .. } => "shell",
        }
    }

    /// The shape's parameters by scene key (lengths in m, angles in degrees); a mesh gives its
    /// triangle count.
    pub fn parameters(&self) -> Vec<(&'static str, Vec<f64>)> {
        let v = |x: &V3| vec![x[0], x[1], x[2]];
        match self {
            Geometry::Plane => vec![],
            Geometry::Triangle { v1, v2 } | Geometry::Rectangle { v1, v2 } => {
                vec![("vertex1", v(v1)), ("vertex2", v(v2))]
            }
            Geometry::Disk { radius, hole } => {
                vec![("radius", vec![*radius]), ("hole-radius", vec![*hole])]
            }
            Geometry::CylinderInfinite { radius } => vec![("radius", vec![*radius])],
            Geometry::CylinderFinite { radius, length, taper } => {
                vec![("radius", vec![*radius]), ("length", vec![*length]), ("taper", vec![*taper])]
            }
            Geometry::Mesh(m) => vec![("triangles", vec![m.num_triangles() as f64])],
            Geometry::Shell { radius, open } => vec![("radius", vec![*radius]), ("open-angle", vec![open.to_degrees()])],
        }
    }

    /// True for shapes symmetric about `orient` (they may spin about it).
    pub fn axisymmetric(&self) -> bool {
        !matches!(self, Geometry::Triangle { .. } | Geometry::Rectangle { .. } | Geometry::Mesh(_))
    }
}

/// Rigid motion of a wall: the origin moves as o(t) = o0 + v t + A sin(2 pi f t) orient,
/// and the wall spins at `angular_speed` about `orient` through the origin.
#[derive(Clone, Debug, Default)]
pub struct Motion {
    /// Translational velocity, m/s.
    pub velocity: V3,
    /// Oscillation amplitude along `orient`, m.
    pub amplitude: f64,
    /// Oscillation frequency, Hz.
    pub frequency: f64,
    /// Spin about `orient`, rad/s.
    pub angular_speed: f64,
}

/// One wall.
#[derive(Clone, Debug)]
pub struct Wall {
    /// Scene name (or `wall[i]`).
    pub name: String,
    /// Shape.
    pub geometry: Geometry,
    /// Origin at t = 0, m.
    pub origin: V3,
    /// Unit orientation vector.
    pub orient: V3,
    /// Motion.
    pub motion: Motion,
    /// Material index; `None` pairs each particle with its own material.
    pub material: Option<u32>,
    /// Drawing colour, RGB in 0..1.
    pub color: [f64; 3],
    /// Drawing transparency, 0 (opaque) ..1.
    pub transparency: f64,
    /// Restitution of contacts with this wall, overriding the materials' (`None`: theirs).
    /// 0 sticks a particle to the wall; a negative value removes it.
    pub restitution: Option<f64>,
    /// Hard-sphere tangential restitution of contacts with this wall (`None`: the materials').
    pub tangential_restitution: Option<f64>,
}

/// What a wall does to a particle that touches it.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WallMode {
    /// An ordinary contact.
    Contact,
    /// The particle sticks and moves with the wall from then on (restitution 0).
    Stick,
    /// The particle is removed from the simulation (restitution < 0).
    Destroy,
}

/// The closest point of a wall's surface to a sphere centre.
#[derive(Clone, Copy, Debug)]
pub struct SurfacePoint {
    /// The point, m.
    pub point: V3,
    /// Unit normal from the point towards the centre.
    pub normal: V3,
    /// Distance from the point to the centre, m.
    pub dist: f64,
}

/// A wall at one instant: its origin, surface velocity and spin evaluated once per step.
#[derive(Clone, Copy, Debug)]
pub struct Placed<'a> {
    /// The wall.
    pub wall: &'a Wall,
    /// Origin at this time, m.
    pub origin: V3,
    /// Translational velocity (drift plus oscillation) at this time, m/s.
    pub velocity: V3,
    /// Angular velocity, rad/s.
    pub spin: V3,
    /// Largest normal speed of the surface, m/s.
    pub normal_speed: f64,
}

impl Placed<'_> {
    /// Closest surface point to `x`, if within `reach` of it.
    #[inline(always)]
    pub fn closest(&self, x: &V3, reach: f64) -> Option<SurfacePoint> {
        let w = self.wall;
        let (o, a) = (&self.origin, &w.orient);
        let point = match w.geometry {
            Geometry::Plane => {
                let d = (x - o).dot(a);
                if d.abs() >= reach {
                    return None;
                }
                let normal = if d >= 0.0 { *a } else { -a };
                return Some(SurfacePoint { point: x - a * d, normal, dist: d.abs() });
            }
            Geometry::Triangle { v1, v2 } => closest::triangle(x, o, &v1, &v2),
            Geometry::Rectangle { v1, v2 } => closest::rectangle(x, o, &v1, &v2),
            Geometry::Disk { radius, hole } => closest::disk(x, o, a, radius, hole),
            Geometry::CylinderInfinite { radius } => closest::cylinder_infinite(x, o, a, radius),
            Geometry::CylinderFinite { radius, length, taper } => closest::cylinder_finite(x, o, a, radius, length, taper),
            Geometry::Shell { radius, open } => closest::shell(x, o, a, radius, open),
            Geometry::Mesh(ref m) => {
                use parry3d_f64::query::PointQuery;
                let local = parry3d_f64::math::Point::from(x - o);
                m.project_local_point_with_max_dist(&local, false, reach)?.point.coords + o
            }
        };
        let d = x - point;
        let dist2 = d.norm_squared();
        if dist2 >= reach * reach {
            return None;
        }
        let dist = dist2.sqrt();
        // a centre exactly on the surface: push along the wall's axis (any fixed choice works)
        let normal = if dist > 0.0 { d * (1.0 / dist) } else { *a };
        Some(SurfacePoint { point, normal, dist })
    }

    /// Velocity of the wall's material point at `c`, m/s.
    #[inline(always)]
    pub fn velocity_at(&self, c: &V3) -> V3 {
        if self.wall.motion.angular_speed != 0.0 {
            self.velocity + self.spin.cross(&(c - self.origin))
        } else {
            self.velocity
        }
    }
}

impl Wall {
    /// A static wall of the given shape with the defaults of a scene file: no material of its
    /// own, grey, opaque, the materials' restitution.
    pub fn new(name: &str, geometry: Geometry, origin: V3, orient: V3) -> Wall {
        Wall {
            name: name.into(),
            geometry,
            origin,
            orient,
            motion: Motion::default(),
            material: None,
            color: [0.5; 3],
            transparency: 0.0,
            restitution: None,
            tangential_restitution: None,
        }
    }

    /// What the wall does to a particle that touches it.
    pub fn mode(&self) -> WallMode {
        match self.restitution {
            Some(e) if e < 0.0 => WallMode::Destroy,
            Some(0.0) => WallMode::Stick,
            _ => WallMode::Contact,
        }
    }

    /// Rotation angle about `orient` at time t, rad.
    pub fn angle_at(&self, t: f64) -> f64 {
        self.motion.angular_speed * t
    }

    /// The wall at time t.
    pub fn at(&self, t: f64) -> Placed<'_> {
        let m = &self.motion;
        let mut velocity = m.velocity;
        if m.amplitude != 0.0 {
            let w = std::f64::consts::TAU * m.frequency;
            velocity += self.orient * (m.amplitude * w * (w * t).cos());
        }
        Placed { wall: self, origin: self.origin_at(t), velocity, spin: self.spin(), normal_speed: self.max_normal_speed() }
    }

    /// Origin at time t, s.
    #[inline]
    pub fn origin_at(&self, t: f64) -> V3 {
        let m = &self.motion;
        let mut o = self.origin + m.velocity * t;
        if m.amplitude != 0.0 {
            o += self.orient * (m.amplitude * (std::f64::consts::TAU * m.frequency * t).sin());
        }
        o
    }

    /// Velocity of the wall's material point at `c` at time t, m/s.
    pub fn velocity_at(&self, c: &V3, t: f64) -> V3 {
        self.at(t).velocity_at(c)
    }

    /// Largest speed of the surface along its own normal, m/s (translation and oscillation; a spin
    /// about the axis of a symmetric wall does not move its surface).
    #[inline]
    pub fn max_normal_speed(&self) -> f64 {
        self.motion.velocity.norm() + self.motion.amplitude * std::f64::consts::TAU * self.motion.frequency
    }

    /// Angular velocity of the wall, rad/s.
    #[inline]
    pub fn spin(&self) -> V3 {
        self.orient * self.motion.angular_speed
    }

    /// Closest surface point to `x` at time `t`, if within `reach` of it.
    pub fn closest(&self, x: &V3, t: f64, reach: f64) -> Option<SurfacePoint> {
        self.at(t).closest(x, reach)
    }
}

/// Rotates `v` by `angle` about the unit axis `a` (Rodrigues).
pub fn rotate(v: &V3, a: &V3, angle: f64) -> V3 {
    if angle == 0.0 {
        return *v;
    }
    let (s, c) = angle.sin_cos();
    v * c + a.cross(v) * s + a * (a.dot(v) * (1.0 - c))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_closest_point_from_both_sides() {
        let w = Wall::new("floor", Geometry::Plane, V3::new(0.0, 0.0, 1.0), V3::new(0.0, 0.0, 1.0));
        let above = w.closest(&V3::new(3.0, -2.0, 1.25), 0.0, 0.5).unwrap();
        assert_eq!(above.point, V3::new(3.0, -2.0, 1.0));
        assert_eq!(above.normal, V3::new(0.0, 0.0, 1.0));
        assert!((above.dist - 0.25).abs() < 1e-15);
        let below = w.closest(&V3::new(0.0, 0.0, 0.9), 0.0, 0.5).unwrap();
        assert_eq!(below.normal, V3::new(0.0, 0.0, -1.0));
        assert!(w.closest(&V3::new(0.0, 0.0, 2.0), 0.0, 0.5).is_none());
    }
}
