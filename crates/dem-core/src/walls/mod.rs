//! Walls: infinite-mass surfaces with motion, a material and drawing attributes.
//!
//! A wall is a [`Geometry`] (one tagged enum: adding a variant makes the compiler list every `match`
//! to extend) plus a [`Motion`]. The engines ask a wall one question, [`Wall::closest`]: the closest
//! point of its surface to a sphere centre at a time t, with the unit normal towards the centre.
//! The wall's velocity at that point enters the contact law.

use crate::state::V3;

/// Wall shapes. (The other primitives of `docs/physics.md` extend this enum.)
#[derive(Clone, Debug)]
pub enum Geometry {
    /// Infinite plane through the origin, normal `orient`. Two-sided: a particle is pushed away
    /// from whichever side its centre is on.
    Plane,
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
        match w.geometry {
            Geometry::Plane => {
                let d = (x - self.origin).dot(&w.orient);
                if d.abs() >= reach {
                    return None;
                }
                let normal = if d >= 0.0 { w.orient } else { -w.orient };
                Some(SurfacePoint { point: x - w.orient * d, normal, dist: d.abs() })
            }
        }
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn plane_closest_point_from_both_sides() {
        let w = Wall {
            name: "floor".into(),
            geometry: Geometry::Plane,
            origin: V3::new(0.0, 0.0, 1.0),
            orient: V3::new(0.0, 0.0, 1.0),
            motion: Motion::default(),
            material: None,
            color: [0.5; 3],
            transparency: 0.0,
        };
        let above = w.closest(&V3::new(3.0, -2.0, 1.25), 0.0, 0.5).unwrap();
        assert_eq!(above.point, V3::new(3.0, -2.0, 1.0));
        assert_eq!(above.normal, V3::new(0.0, 0.0, 1.0));
        assert!((above.dist - 0.25).abs() < 1e-15);
        let below = w.closest(&V3::new(0.0, 0.0, 0.9), 0.0, 0.5).unwrap();
        assert_eq!(below.normal, V3::new(0.0, 0.0, -1.0));
        assert!(w.closest(&V3::new(0.0, 0.0, 2.0), 0.0, 0.5).is_none());
    }
}
