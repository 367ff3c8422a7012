//! The scene file as written: serde structures, unknown keys denied, kebab-case keys.

use serde::Deserialize;

/// The whole file.
#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields)]
pub struct RawScene {
    pub simulation: RawSimulation,
    pub domain: Option<RawDomain>,
    pub output: Option<RawOutput>,
    #[serde(default)]
    pub material: Vec<RawMaterial>,
    #[serde(default)]
    pub particles: Vec<RawParticles>,
    #[serde(default)]
    pub wall: Vec<RawWall>,
    #[serde(default)]
    pub pair: Vec<RawPair>,
    #[serde(rename = "self-gravity")]
    pub self_gravity: Option<RawSelfGravity>,
    pub bonds: Option<RawBonds>,
    pub cohesion: Option<RawCohesion>,
    #[serde(default)]
    pub insert: Vec<RawInsert>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawInsert {
    pub material: String,
    pub radius: toml::Value,
    pub region: RawRegion,
    pub rate: f64,
    pub count: usize,
    pub start: Option<f64>,
    pub every: Option<f64>,
    pub velocity: Option<[f64; 3]>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawSelfGravity {
    #[serde(rename = "G")]
    pub g: Option<f64>,
    pub theta: Option<f64>,
    pub softening: Option<f64>,
    pub method: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawBonds {
    pub form: Option<String>,
    pub capture_distance: Option<f64>,
    pub young_modulus: f64,
    pub poisson_ratio: Option<f64>,
    pub radius_ratio: Option<f64>,
    pub damping_ratio: Option<f64>,
    pub max_strain: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawCohesion {
    pub hamaker: Option<f64>,
    pub min_gap: Option<f64>,
    pub range: Option<f64>,
    pub energy_density: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawSimulation {
    pub integrator: Option<String>,
    pub dt: Option<toml::Value>,
    pub dt_fraction: Option<f64>,
    pub duration: f64,
    pub gravity: Option<[f64; 3]>,
    pub seed: Option<u64>,
    pub skin: Option<f64>,
    pub friction_overflow: Option<String>,
    pub damping_velocity: Option<String>,
    pub overlap_tolerance: Option<f64>,
    pub impact_speed: Option<f64>,
    pub collapse_speed: Option<f64>,
    pub collapse_tangential_restitution: Option<f64>,
    pub max_collisions_per_step: Option<u64>,
    pub hybrid_overlap: Option<f64>,
    pub hybrid_substeps: Option<bool>,
    pub separate_overlaps: Option<bool>,
    pub sort_every: Option<u64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawDomain {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub periodic: Option<[bool; 3]>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawOutput {
    pub interval: Option<f64>,
    pub formats: Option<Vec<String>>,
    pub color_by: Option<String>,
    pub checkpoint_interval: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawMaterial {
    pub name: String,
    pub density: f64,
    pub normal: Option<String>,
    pub stiffness: Option<f64>,
    pub tangential_stiffness: Option<f64>,
    pub young_modulus: Option<f64>,
    pub poisson_ratio: Option<f64>,
    pub restitution: f64,
    pub tangential_restitution: Option<f64>,
    pub tangential_damping: Option<f64>,
    pub friction: Option<f64>,
    pub rolling_friction: Option<f64>,
    pub twisting_friction: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawParticles {
    pub material: String,
    pub radius: Option<toml::Value>,
    pub radii: Option<Vec<f64>>,
    pub lattice: Option<RawLattice>,
    pub positions: Option<Vec<[f64; 3]>>,
    pub random: Option<RawRandom>,
    pub velocities: Option<Vec<[f64; 3]>>,
    pub angular_velocities: Option<Vec<[f64; 3]>>,
    pub velocity: Option<[f64; 3]>,
    pub random_velocity: Option<RawRandomVelocity>,
    pub glued_to: Option<String>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawRandomVelocity {
    pub speed: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawLattice {
    pub min: [f64; 3],
    pub max: [f64; 3],
    pub spacing: f64,
    pub jitter: Option<f64>,
    pub inside: Option<RawRegion>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawRandom {
    pub region: RawRegion,
    pub count: usize,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawRegion {
    #[serde(rename = "box")]
    pub box_: Option<RawBox>,
    pub sphere: Option<RawSphere>,
    pub cylinder: Option<RawCylinder>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawCylinder {
    pub origin: [f64; 3],
    pub orient: Option<[f64; 3]>,
    pub radius: f64,
    pub length: f64,
    pub taper: Option<f64>,
    pub hole_radius: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawSphere {
    pub center: [f64; 3],
    pub radius: f64,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawBox {
    pub min: [f64; 3],
    pub max: [f64; 3],
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawWall {
    #[serde(rename = "type")]
    pub kind: String,
    pub name: Option<String>,
    pub origin: Option<[f64; 3]>,
    pub orient: Option<[f64; 3]>,
    pub material: Option<String>,
    pub color: Option<[f64; 3]>,
    pub transparency: Option<f64>,
    pub velocity: Option<[f64; 3]>,
    pub oscillation_amplitude: Option<f64>,
    pub oscillation_frequency: Option<f64>,
    pub angular_speed: Option<f64>,
    pub radius: Option<f64>,
    pub hole_radius: Option<f64>,
    pub length: Option<f64>,
    pub taper: Option<f64>,
    pub open_angle: Option<f64>,
    pub vertex1: Option<[f64; 3]>,
    pub vertex2: Option<[f64; 3]>,
    pub file: Option<String>,
    pub scale: Option<f64>,
    pub restitution: Option<f64>,
    pub tangential_restitution: Option<f64>,
}

#[derive(Deserialize, Debug)]
#[serde(deny_unknown_fields, rename_all = "kebab-case")]
pub struct RawPair {
    pub materials: [String; 2],
    pub restitution: Option<f64>,
    pub tangential_restitution: Option<f64>,
    pub friction: Option<f64>,
    pub rolling_friction: Option<f64>,
    pub twisting_friction: Option<f64>,
}
