//! Scene files: TOML text -> validated [`Scene`].
//!
//! Parsing denies unknown keys (with the nearest valid key as a suggestion); validation then
//! collects every physically meaningless value before reporting, each with file, line, column and
//! key (see [`SceneErrors`]).

mod error;
mod lists;
mod raw;
mod spans;
mod validate;

pub use error::{line_col, SceneError, SceneErrors};
pub use spans::Spans;

use crate::domain::Domain;
use crate::material::{Material, Overflow, PairOverride};
use crate::state::{Particles, V3};
use crate::walls::Wall;
use std::path::Path;

/// Which velocities the dashpots and springs see during the force evaluation.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum DampingVelocity {
    /// v(t + dt) predicted as v(t + dt/2) + a(t) dt/2: second-order accurate restitution (default).
    Predicted,
    /// v(t + dt/2) as LAMMPS' and LIGGGHTS' velocity Verlet use: first order in dt.
    HalfStep,
}

/// The time integrator of a scene.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Integrator {
    /// Soft spheres: spring-dashpot contacts, leapfrog.
    Soft,
    /// Hard spheres: instantaneous impacts predicted within each step.
    Hard,
    /// Soft spheres whose fast approaches are hard-sphere impacts ([`crate::hard::hybrid`]).
    Hybrid,
}

/// Output formats.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// H5MD 1.1 in HDF5 (with an XDMF index beside it).
    Hdf5,
    /// MCAP with Foxglove SceneUpdate messages.
    Mcap,
}

/// Output settings.
#[derive(Clone, Debug)]
pub struct OutputConfig {
    /// Simulated seconds between frames.
    pub interval: f64,
    /// Formats to write.
    pub formats: Vec<Format>,
    /// Particle colours in viewers.
    pub color_by: crate::output::ColorBy,
    /// Simulated seconds between checkpoints; `None`: one every 2 minutes of run time.
    pub checkpoint_interval: Option<f64>,
}

/// Shortest contact duration among the scene's pairs, and which pair it is.
#[derive(Clone, Debug)]
pub struct ContactTime {
    /// Duration, s.
    pub t_c: f64,
    /// E.g. "glass-glass" or "glass-wall".
    pub pair: String,
}

/// A validated scene, ready to build a [`crate::Simulation`].
#[derive(Clone, Debug)]
pub struct Scene {
    /// File name as given.
    pub file: String,
    /// Scene text (after `--set` overrides).
    pub source: String,
    /// Time step, s.
    pub dt: f64,
    /// True when `dt = "auto"`.
    pub dt_auto: bool,
    /// Fraction of the shortest contact duration used by `dt = "auto"`.
    pub dt_fraction: f64,
    /// Shortest contact duration.
    pub contact_time: ContactTime,
    /// Simulated duration, s.
    pub duration: f64,
    /// Uniform gravity, m/s^2.
    pub gravity: V3,
    /// RNG seed.
    pub seed: u64,
    /// Insertion blocks (their particles are the dormant slots at the end of `particles`).
    pub inserts: Vec<crate::insert::InsertPlan>,
    /// Neighbour skin, m.
    pub skin: f64,
    /// No `simulation.skin` was given (a soft-sphere run then chooses it at each build).
    pub skin_auto: bool,
    /// Steps between renumberings of the particles in Hilbert order (0: never).
    pub sort_every: u64,
    /// Coulomb-overflow rule.
    pub overflow: Overflow,
    /// Velocities seen by the dashpots.
    pub damping_velocity: DampingVelocity,
    /// The box.
    pub domain: Domain,
    /// Output settings.
    pub output: OutputConfig,
    /// Materials.
    pub materials: Vec<Material>,
    /// Per-pair overrides.
    pub overrides: Vec<PairOverride>,
    /// Initial particles.
    pub particles: Particles,
    /// Particles glued to a wall from the start: (particle, wall) pairs.
    pub glued: Vec<(usize, usize)>,
    /// Walls.
    pub walls: Vec<Wall>,
    /// The integrator.
    pub integrator: Integrator,
    /// The hybrid threshold overlap, as a fraction of the smaller radius.
    pub hybrid_overlap: f64,
    /// The hybrid sub-steps the region of its fast approaches onto grains in lasting contact
    /// instead of making them impulses ([`crate::hard::hybrid`], "Sub-steps").
    pub hybrid_substeps: bool,
    /// Hard-sphere settings (collapse rule, impact cap).
    pub hard: crate::hard::HardConfig,
    /// Whether any pair has friction, rolling or twisting resistance (picks the kernel).
    pub uses_friction: bool,
    /// Rolling friction in use.
    pub uses_rolling: bool,
    /// Twisting friction in use.
    pub uses_twisting: bool,
    /// Self-gravity, bonds and cohesion.
    pub extra: crate::forces::ExtraConfig,
}

impl Scene {
    /// Reads and validates a scene file, applying `key=value` overrides (TOML values) first.
    pub fn load(path: &Path, overrides: &[String]) -> Result<Scene, SceneErrors> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| SceneErrors {
            file: file.clone(),
            source: String::new(),
            errors: vec![SceneError::Syntax { message: format!("cannot read the scene file: {e}"), span: None }],
        })?;
        Scene::parse(&text, &file, overrides)
    }

    /// Validates scene text; `file` names it in messages.
    pub fn parse(text: &str, file: &str, overrides: &[String]) -> Result<Scene, SceneErrors> {
        let text = apply_overrides(text, overrides).map_err(|e| SceneErrors { file: file.to_string(), source: text.to_string(), errors: vec![e] })?;
        validate::validate(&text, file)
    }

    /// Estimated memory of the run, bytes (state, neighbour list with history, output buffers).
    pub fn estimated_memory(&self, history_bytes: usize) -> usize {
        let n = self.particles.len();
        let per_particle = 156 + 48 + 40 + self.walls.len() * history_bytes;
        let pairs_per_particle = 8;
        let per_pair = 4 + 4 + 72 + 1 + history_bytes;
        n * (per_particle + pairs_per_particle * per_pair)
    }
}

/// Applies `section.key=value` and `section.N.key=value` overrides (TOML values; a bare word is a
/// string) to the text, keeping its layout and so its line numbers.
fn apply_overrides(text: &str, overrides: &[String]) -> Result<String, SceneError> {
    if overrides.is_empty() {
        return Ok(text.to_string());
    }
    let mut doc: toml_edit::DocumentMut =
        text.parse().map_err(|e: toml_edit::TomlError| SceneError::Syntax { message: e.message().to_string(), span: e.span() })?;
    for o in overrides {
        let Some((path, value)) = o.split_once('=') else {
            return Err(bad_override(o, "an override is `key=value`, e.g. `simulation.dt=1e-6`"));
        };
        let value: toml_edit::Value = value.trim().parse().unwrap_or_else(|_| toml_edit::Value::from(value.trim()));
        let parts: Vec<&str> = path.trim().split('.').collect();
        match parts.as_slice() {
            [sec, key] => {
                if doc.get(sec).is_none() {
                    doc[sec] = toml_edit::table();
                }
                match doc[sec].as_table_like_mut() {
                    Some(t) => {
                        t.insert(key, toml_edit::value(value));
                    }
                    None => return Err(bad_override(o, &format!("`{sec}` is a list: name its entry, e.g. `{sec}.0.{key}`"))),
                }
            }
            [sec, idx, key] if idx.parse::<usize>().is_ok() => {
                let i: usize = idx.parse().unwrap_or(0);
                match doc.get_mut(sec).and_then(|t| t.as_array_of_tables_mut()).and_then(|a| a.get_mut(i)) {
                    Some(t) => {
                        t.insert(key, toml_edit::value(value));
                    }
                    None => return Err(bad_override(o, &format!("there is no `[[{sec}]]` entry {i}"))),
                }
            }
            _ => return Err(bad_override(o, "override paths are `section.key` or `section.N.key`")),
        }
    }
    Ok(doc.to_string())
}

fn bad_override(o: &str, why: &str) -> SceneError {
    SceneError::Invalid { key: o.to_string(), reason: format!("cannot apply override: {why}"), span: None }
}
