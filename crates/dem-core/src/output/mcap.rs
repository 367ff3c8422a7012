//! MCAP output for Foxglove: per frame a `foxglove.SceneUpdate` on `/scene` (particles as
//! spheres, walls as triangle lists with their colour and transparency), a
//! `foxglove.FrameTransform` on `/tf` (frame `dem` in `world`), and a JSON stats message on
//! `/stats` (time, step, energies, contacts, impacts).
//!
//! Messages are JSON with the Foxglove JSON Schemas (schema encoding `jsonschema`), so Foxglove
//! opens the file as it is and any MCAP reader decodes it without generated code. The writer
//! chunks (zstd) and indexes the file, so long runs seek quickly.

use crate::diag::Observables;
use crate::output::OutputError;
use crate::state::V3;
use crate::walls::tess::{tessellate, Triangles};
use crate::Simulation;
use serde_json::{json, Value};
use std::collections::BTreeMap;
use std::fs::File;
use std::io::BufWriter;
use std::path::{Path, PathBuf};

const SCENE_UPDATE: &str = include_str!("schemas/SceneUpdate.json");
const FRAME_TRANSFORM: &str = include_str!("schemas/FrameTransform.json");
const STATS: &str = r#"{"title":"dem.Stats","type":"object","properties":{"time":{"type":"number"},"step":{"type":"integer"},"kinetic_energy":{"type":"number"},"rotational_energy":{"type":"number"},"potential_energy":{"type":"number"},"elastic_energy":{"type":"number"},"total_energy":{"type":"number"},"contacts":{"type":"integer"},"max_overlap":{"type":"number"},"particles":{"type":"integer"},"collisions":{"type":"integer"}},"required":["time","step","kinetic_energy","total_energy","contacts","particles"]}"#;

/// How particles are coloured.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ColorBy {
    /// One colour per material.
    Material,
    /// Blue (at rest) to red (the frame's fastest); one colour when all move alike.
    Speed,
    /// Blue (lowest) to red (highest) along -gravity (or z).
    Height,
}

/// Distinct colours for materials, RGB in 0..1.
pub const PALETTE: [[f64; 3]; 8] = [
    [0.90, 0.62, 0.20],
    [0.25, 0.55, 0.85],
    [0.35, 0.70, 0.35],
    [0.80, 0.30, 0.30],
    [0.60, 0.45, 0.75],
    [0.55, 0.55, 0.55],
    [0.95, 0.85, 0.30],
    [0.30, 0.75, 0.75],
];

/// A blue-to-red ramp for s in [0, 1].
pub fn ramp(s: f64) -> [f64; 3] {
    let s = s.clamp(0.0, 1.0);
    [s, 0.3 * (1.0 - (2.0 * s - 1.0).abs()) + 0.1, 1.0 - s]
}

/// Particle colours of one frame.
pub fn particle_colors(sim: &Simulation, by: ColorBy) -> Vec<[f64; 3]> {
    let p = &sim.particles;
    // values mapped from `from_zero ? 0 : min` to max; a range of round-off is uniform
    let scaled = |f: &dyn Fn(usize) -> f64, from_zero: bool| {
        let vals: Vec<f64> = (0..p.len()).map(f).collect();
        let (lo, hi) = vals.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
        let lo = if from_zero { 0.0 } else { lo };
        let span = hi - lo;
        #[allow(clippy::neg_cmp_op_on_partial_ord)] // a NaN fails the test too
        if !(span > 1e-9 * hi.abs().max(lo.abs())) {
            return vec![ramp(0.5); vals.len()];
        }
        vals.iter().map(|x| ramp((x - lo) / span)).collect::<Vec<_>>()
    };
    match by {
        ColorBy::Material => p.material.iter().map(|&m| PALETTE[m as usize % PALETTE.len()]).collect(),
        ColorBy::Speed => scaled(&|i| p.vel[i].norm(), true),
        ColorBy::Height => {
            let up = if sim.gravity.norm() > 0.0 { -sim.gravity.normalize() } else { V3::z() };
            scaled(&|i| p.pos[i].dot(&up), false)
        }
    }
}

/// Half-size used for unbounded walls: three times the particles' extent.
pub fn scene_extent(sim: &Simulation) -> f64 {
    let p = &sim.particles;
    let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
    for x in &p.pos {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let size = (hi - lo).max() + 2.0 * p.max_radius();
    if size.is_finite() && size > 0.0 {
        1.5 * size
    } else {
        1.0
    }
}

/// An MCAP file being written; finished (summary and indexes) by [`McapWriter::finish`] or drop.
pub struct McapWriter {
    path: PathBuf,
    w: Option<mcap::Writer<BufWriter<File>>>,
    scene: u16,
    tf: u16,
    stats: u16,
    walls: Vec<Triangles>,
    color_by: ColorBy,
    seq: u32,
}

fn vec3(v: &V3) -> Value {
    json!({"x": v[0], "y": v[1], "z": v[2]})
}

fn color(c: [f64; 3], alpha: f64) -> Value {
    json!({"r": c[0], "g": c[1], "b": c[2], "a": alpha})
}

fn stamp(t: f64) -> Value {
    let ns = (t.max(0.0) * 1e9).round() as u64;
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

impl McapWriter {
    /// Creates the file and writes its schemas and channels; walls are tessellated once.
    pub fn create(path: &Path, sim: &Simulation, color_by: ColorBy) -> Result<Self, OutputError> {
        let err = |e: &dyn std::fmt::Display| OutputError { path: path.to_path_buf(), message: e.to_string() };
        let file = File::create(path).map_err(|e| err(&e))?;
        let mut w = mcap::Writer::new(BufWriter::new(file)).map_err(|e| err(&e))?;
        let none = BTreeMap::new();
        let s = w.add_schema("foxglove.SceneUpdate", "jsonschema", SCENE_UPDATE.as_bytes()).map_err(|e| err(&e))?;
        let scene = w.add_channel(s, "/scene", "json", &none).map_err(|e| err(&e))?;
        let s = w.add_schema("foxglove.FrameTransform", "jsonschema", FRAME_TRANSFORM.as_bytes()).map_err(|e| err(&e))?;
        let tf = w.add_channel(s, "/tf", "json", &none).map_err(|e| err(&e))?;
        let s = w.add_schema("dem.Stats", "jsonschema", STATS.as_bytes()).map_err(|e| err(&e))?;
        let stats = w.add_channel(s, "/stats", "json", &none).map_err(|e| err(&e))?;
        let extent = scene_extent(sim);
        let walls = sim.walls.iter().map(|x| tessellate(x, extent)).collect();
        Ok(McapWriter { path: path.to_path_buf(), w: Some(w), scene, tf, stats, walls, color_by, seq: 0 })
    }

    /// Appends one frame: the scene, the transform and the stats.
    pub fn write_frame(&mut self, sim: &Simulation, o: &Observables) -> Result<(), OutputError> {
        let t = sim.time;
        let ts = stamp(t);
        let p = &sim.particles;
        let colors = particle_colors(sim, self.color_by);
        let identity = json!({"x": 0.0, "y": 0.0, "z": 0.0, "w": 1.0});
        let spheres: Vec<Value> = (0..p.len())
            .filter(|&i| !p.removed[i])
            .map(|i| {
                let d = 2.0 * p.radius[i];
                json!({"pose": {"position": vec3(&p.pos[i]), "orientation": identity}, "size": {"x": d, "y": d, "z": d}, "color": color(colors[i], 1.0)})
            })
            .collect();
        let entity = |id: &str, spheres: Vec<Value>, triangles: Vec<Value>| {
            json!({
                "timestamp": ts, "frame_id": "dem", "id": id, "lifetime": {"sec": 0, "nsec": 0}, "frame_locked": false,
                "metadata": [], "arrows": [], "cubes": [], "spheres": spheres, "cylinders": [], "lines": [],
                "triangles": triangles, "texts": [], "models": []
            })
        };
        let mut entities = vec![entity("particles", spheres, vec![])];
        for (w, tri) in sim.walls.iter().zip(&self.walls) {
            let angle = w.angle_at(t);
            let (s, c) = (0.5 * angle).sin_cos();
            let q = json!({"x": w.orient[0] * s, "y": w.orient[1] * s, "z": w.orient[2] * s, "w": c});
            let points: Vec<Value> = tri.indices.iter().flatten().map(|&k| vec3(&tri.points[k as usize])).collect();
            let prim = json!({
                "pose": {"position": vec3(&w.origin_at(t)), "orientation": q},
                "points": points, "color": color(w.color, 1.0 - w.transparency), "colors": [], "indices": []
            });
            entities.push(entity(&format!("wall/{}", w.name), vec![], vec![prim]));
        }
        let scene = json!({"deletions": [], "entities": entities});
        let tf = json!({
            "timestamp": ts, "parent_frame_id": "world", "child_frame_id": "dem",
            "translation": {"x": 0.0, "y": 0.0, "z": 0.0}, "rotation": identity
        });
        let stats = json!({
            "time": t, "step": sim.step_count, "kinetic_energy": o.kinetic, "rotational_energy": o.rotational,
            "potential_energy": o.potential, "elastic_energy": o.elastic, "total_energy": o.total(), "contacts": o.contacts,
            "max_overlap": o.max_overlap, "particles": o.particles, "collisions": o.collisions
        });
        let ns = (t.max(0.0) * 1e9).round() as u64;
        let path = self.path.clone();
        let err = |e: &dyn std::fmt::Display| OutputError { path: path.clone(), message: e.to_string() };
        let w = self.w.as_mut().ok_or_else(|| err(&"the MCAP file is already finished"))?;
        for (ch, msg) in [(self.tf, tf), (self.scene, scene), (self.stats, stats)] {
            let header = mcap::records::MessageHeader { channel_id: ch, sequence: self.seq, log_time: ns, publish_time: ns };
            w.write_to_known_channel(&header, msg.to_string().as_bytes()).map_err(|e| err(&e))?;
        }
        self.seq += 1;
        Ok(())
    }

    /// Writes the summary and indexes and closes the file.
    pub fn finish(&mut self) -> Result<(), OutputError> {
        if let Some(mut w) = self.w.take() {
            w.finish().map_err(|e| OutputError { path: self.path.clone(), message: e.to_string() })?;
        }
        Ok(())
    }
}

impl Drop for McapWriter {
    fn drop(&mut self) {
        let _ = self.finish();
    }
}
