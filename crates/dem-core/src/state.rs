//! Particle state, struct-of-arrays: one `Vec` per field.

use nalgebra::Vector3;

/// 3-vector of f64 (SI units throughout).
pub type V3 = Vector3<f64>;

/// All particles of a simulation, one `Vec` per field, indexed by particle slot.
#[derive(Clone, Debug, Default)]
pub struct Particles {
    /// Stable particle identifier (written to the output).
    pub id: Vec<u64>,
    /// Centre position r, m.
    pub pos: Vec<V3>,
    /// Velocity v, m/s.
    pub vel: Vec<V3>,
    /// Angular velocity w, rad/s.
    pub omega: Vec<V3>,
    /// Radius s, m.
    pub radius: Vec<f64>,
    /// Mass m, kg.
    pub mass: Vec<f64>,
    /// Moment of inertia I = 2/5 m s^2 (solid sphere), kg m^2.
    pub inertia: Vec<f64>,
    /// Index into the scene's material list.
    pub material: Vec<u32>,
    /// Total force on each particle from the last force evaluation, N.
    pub force: Vec<V3>,
    /// Total torque on each particle from the last force evaluation, N m.
    pub torque: Vec<V3>,
    /// Removed by a destroying wall (kept in place for the output, out of the simulation).
    pub removed: Vec<bool>,
}

impl Particles {
    /// Number of particles.
    pub fn len(&self) -> usize {
        self.pos.len()
    }

    /// True when there are no particles.
    pub fn is_empty(&self) -> bool {
        self.pos.is_empty()
    }

    /// Appends one solid sphere of the given density.
    #[allow(clippy::too_many_arguments)]
    pub fn push(&mut self, id: u64, pos: V3, vel: V3, omega: V3, radius: f64, density: f64, material: u32) {
        let mass = density * 4.0 / 3.0 * std::f64::consts::PI * radius.powi(3);
        self.id.push(id);
        self.pos.push(pos);
        self.vel.push(vel);
        self.omega.push(omega);
        self.radius.push(radius);
        self.mass.push(mass);
        self.inertia.push(0.4 * mass * radius * radius);
        self.material.push(material);
        self.force.push(V3::zeros());
        self.torque.push(V3::zeros());
        self.removed.push(false);
    }

    /// Number of particles not removed.
    pub fn active(&self) -> usize {
        self.removed.iter().filter(|&&r| !r).count()
    }

    /// Largest radius (0 when empty).
    pub fn max_radius(&self) -> f64 {
        self.radius.iter().cloned().fold(0.0, f64::max)
    }
}
