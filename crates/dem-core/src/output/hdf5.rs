//! H5MD 1.1 writer (de Buyl, Colberg & Höfling 2014), readable by h5py and pyh5md.
//!
//! Layout: `/h5md` (version, author, creator); `/particles/all/{position,velocity,angular_velocity}`
//! as time series (`step`, `time`, `value`); `radius`, `mass`, `id`, `species` as fixed datasets;
//! `/particles/all/box`; `/observables/<name>` time series; `/parameters/scene` holds the scene text.
//! Every frame is flushed, so a run killed part-way keeps every frame written before it.

use crate::diag::Observables;
use crate::state::V3;
use crate::Simulation;
use hdf5::types::VarLenUnicode;
use ndarray::s;
use std::path::{Path, PathBuf};
use std::str::FromStr;

/// An output failure, naming the file.
#[derive(Debug, thiserror::Error)]
#[error("{path}: {message}")]
pub struct OutputError {
    /// File concerned.
    pub path: PathBuf,
    /// What went wrong.
    pub message: String,
}

struct Series {
    step: hdf5::Dataset,
    time: hdf5::Dataset,
    value: hdf5::Dataset,
}

/// Writes one H5MD file.
pub struct H5mdWriter {
    path: PathBuf,
    file: hdf5::File,
    n: usize,
    frames: usize,
    position: Series,
    velocity: Series,
    angular_velocity: Series,
    removed: Series,
    observables: Vec<(&'static str, Series)>,
    /// Frame times, for the XDMF index beside the file.
    times: Vec<f64>,
}

const OBSERVABLES: [(&str, &str); 11] = [
    ("kinetic_energy", "J"),
    ("rotational_energy", "J"),
    ("potential_energy", "J"),
    ("elastic_energy", "J"),
    ("contact_count", ""),
    ("max_overlap", "m"),
    ("particle_count", ""),
    // hard spheres: cumulative impact counts (per frame: their differences); zero for soft spheres
    ("collision_count", ""),
    ("collapse_count", ""),
    // `[bonds]`: intact bonds, and bonds broken so far
    ("bond_count", ""),
    ("broken_bond_count", ""),
];

/// The numbers of 3-vectors, x, y, z of each in turn.
fn flat(v: &[V3]) -> &[f64] {
    const _: () = assert!(std::mem::size_of::<V3>() == 3 * std::mem::size_of::<f64>() && std::mem::align_of::<V3>() == std::mem::align_of::<f64>());
    // SAFETY: a V3 (nalgebra's Vector3<f64>) is three f64 in a row, with their alignment (checked
    // above), so a slice of n of them is one of 3 n numbers; the borrow carries over
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f64, 3 * v.len()) }
}

fn vstr(s: &str) -> VarLenUnicode {
    VarLenUnicode::from_str(s).unwrap_or_else(|_| VarLenUnicode::from_str("").expect("empty string"))
}

/// The file's access options: a chunk cache of 64 kB per dataset (the library's default is 1 MB).
/// The time series' chunks (256 numbers) stay cached between the frames that append to them;
/// a frame's chunk of positions, velocities or spins (24 bytes a particle) is written whole,
/// once, and above 2,730 particles no longer fits, so it goes straight to the file instead of
/// staying in memory to the run's end (at N = 10^4, 0.15 kB a particle).
fn options() -> hdf5::FileBuilder {
    release_freed_blocks();
    let mut b = hdf5::File::with_options();
    b.with_fapl(|p| p.chunk_cache(521, 64 * 1024, 0.75));
    b
}

/// The library keeps the blocks it frees on its own free lists (up to 16 MB of them by default),
/// for its next allocations: here the conversion buffers of the scene's text and of each frame,
/// 0.2-0.5 kB a particle held to the run's end. With no room on those lists, each block goes back
/// to the allocator when freed. Set once per process.
fn release_freed_blocks() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // SAFETY: a plain call with integer limits, under the crate's lock on the library
        hdf5::sync::sync(|| unsafe { hdf5_sys::h5::H5set_free_list_limits(0, 0, 0, 0, 0, 0) });
    });
}

impl H5mdWriter {
    /// Creates the file (replacing an old one) and writes the fixed data.
    /// `scene_file` names the scene the text came from (meshes are found relative to it when the
    /// file is rendered later).
    pub fn create(path: &Path, sim: &Simulation, scene_text: &str, scene_file: &str) -> Result<Self, OutputError> {
        Self::write_fixed(path, sim, scene_text, scene_file)?;
        // reopened, with an empty metadata cache: the one that wrote the fixed data holds it all,
        // the scene's text among it (in a global heap of about 2.5 times its size), to the run's
        // end (a text listing 10^4 particles: 0.13 kB a particle)
        Self::open_append(path, sim, 0)
    }

    /// Creates the file and writes the fixed data and the empty series; every handle is closed
    /// on return.
    fn write_fixed(path: &Path, sim: &Simulation, scene_text: &str, scene_file: &str) -> Result<(), OutputError> {
        let err = |e: hdf5::Error| OutputError { path: path.to_path_buf(), message: e.to_string() };
        let file = options().create(path).map_err(err)?;
        let n = sim.particles.len();
        let h5md = file.create_group("h5md").map_err(err)?;
        h5md.new_attr_builder().with_data(&[1i32, 1]).create("version").map_err(err)?;
        let author = h5md.create_group("author").map_err(err)?;
        author.new_attr::<VarLenUnicode>().shape(()).create("name").map_err(err)?.write_scalar(&vstr("dem-cli user")).map_err(err)?;
        let creator = h5md.create_group("creator").map_err(err)?;
        creator.new_attr::<VarLenUnicode>().shape(()).create("name").map_err(err)?.write_scalar(&vstr("dem")).map_err(err)?;
        creator.new_attr::<VarLenUnicode>().shape(()).create("version").map_err(err)?.write_scalar(&vstr(env!("CARGO_PKG_VERSION"))).map_err(err)?;

        let all = file.create_group("particles").map_err(err)?.create_group("all").map_err(err)?;
        let bx = all.create_group("box").map_err(err)?;
        bx.new_attr::<i32>().shape(()).create("dimension").map_err(err)?.write_scalar(&3).map_err(err)?;
        let boundary: Vec<VarLenUnicode> = sim.domain.periodic.iter().map(|&p| vstr(if p { "periodic" } else { "none" })).collect();
        bx.new_attr_builder().with_data(&boundary).create("boundary").map_err(err)?;
        let (lo, hi) = extent(sim);
        bx.new_dataset_builder().with_data(&[hi[0] - lo[0], hi[1] - lo[1], hi[2] - lo[2]]).create("edges").map_err(err)?;
        bx.new_dataset_builder().with_data(&[lo[0], lo[1], lo[2]]).create("offset").map_err(err)?;

        let p = &sim.particles;
        let unit = |d: &hdf5::Dataset, u: &str| -> Result<(), OutputError> {
            if !u.is_empty() {
                d.new_attr::<VarLenUnicode>().shape(()).create("unit").map_err(err)?.write_scalar(&vstr(u)).map_err(err)?;
            }
            Ok(())
        };
        unit(&all.new_dataset_builder().with_data(&p.radius).create("radius").map_err(err)?, "m")?;
        unit(&all.new_dataset_builder().with_data(&p.mass).create("mass").map_err(err)?, "kg")?;
        all.new_dataset_builder().with_data(&p.id).create("id").map_err(err)?;
        all.new_dataset_builder().with_data(&p.material).create("species").map_err(err)?;

        let chunk_n = n.clamp(1, 1 << 16);
        let vector_series = |name: &str, u: &str| -> Result<(), OutputError> {
            let g = all.create_group(name).map_err(err)?;
            time_series(&g, path)?;
            let value = g.new_dataset::<f64>().chunk((1, chunk_n, 3)).shape((0.., n, 3)).create("value").map_err(err)?;
            unit(&value, u)
        };
        vector_series("position", "m")?;
        vector_series("velocity", "m s-1")?;
        vector_series("angular_velocity", "rad s-1")?;
        let removed = all.create_group("removed").map_err(err)?;
        time_series(&removed, path)?;
        removed.new_dataset::<i8>().chunk((1, chunk_n)).shape((0.., n)).create("value").map_err(err)?;

        let obs = file.create_group("observables").map_err(err)?;
        for (name, u) in OBSERVABLES {
            let g = obs.create_group(name).map_err(err)?;
            time_series(&g, path)?;
            let value = g.new_dataset::<f64>().chunk(256).shape(0..).create("value").map_err(err)?;
            unit(&value, u)?;
        }

        let params = file.create_group("parameters").map_err(err)?;
        params.new_attr::<VarLenUnicode>().shape(()).create("scene").map_err(err)?.write_scalar(&vstr(scene_text)).map_err(err)?;
        let scene_path = std::fs::canonicalize(scene_file).map(|p| p.display().to_string()).unwrap_or_else(|_| scene_file.to_string());
        params.new_attr::<VarLenUnicode>().shape(()).create("scene_file").map_err(err)?.write_scalar(&vstr(&scene_path)).map_err(err)?;
        params.new_attr::<f64>().shape(()).create("dt").map_err(err)?.write_scalar(&sim.dt).map_err(err)?;
        params.new_attr_builder().with_data(sim.gravity.as_slice()).create("gravity").map_err(err)?;
        let integrator = sim.integrator_name();
        params.new_attr::<VarLenUnicode>().shape(()).create("integrator").map_err(err)?.write_scalar(&vstr(integrator)).map_err(err)?;
        // walls: one group each with type, frame, motion, drawing attributes and shape parameters
        let walls = params.create_group("walls").map_err(err)?;
        for (k, w) in sim.walls.iter().enumerate() {
            let g = walls.create_group(&format!("{k}")).map_err(err)?;
            let text = |name: &str, value: &str| -> Result<(), OutputError> {
                g.new_attr::<VarLenUnicode>().shape(()).create(name).map_err(err)?.write_scalar(&vstr(value)).map_err(err)
            };
            let nums = |name: &str, value: &[f64]| -> Result<(), OutputError> {
                g.new_attr_builder().with_data(value).create(name).map_err(err).map(|_| ())
            };
            text("name", &w.name)?;
            text("type", w.geometry.type_name())?;
            nums("origin", w.origin.as_slice())?;
            nums("orient", w.orient.as_slice())?;
            nums("velocity", w.motion.velocity.as_slice())?;
            nums("oscillation-amplitude", &[w.motion.amplitude])?;
            nums("oscillation-frequency", &[w.motion.frequency])?;
            nums("angular-speed", &[w.motion.angular_speed])?;
            nums("color", &w.color)?;
            nums("transparency", &[w.transparency])?;
            if let Some(e) = w.restitution {
                nums("restitution", &[e])?;
            }
            for (key, value) in w.geometry.parameters() {
                nums(key, &value)?;
            }
        }
        params.new_attr::<VarLenUnicode>().shape(()).create("contact_model").map_err(err)?.write_scalar(&vstr(&sim.kernel_name())).map_err(err)?;
        file.flush().map_err(err)?;
        Ok(())
    }

    /// Appends one frame (state and observables) and flushes the file. The values of every
    /// series are written and flushed first, and only then the frame's `step` and `time`
    /// entries (and flushed again): a reader counts a frame by its steps, so a run killed while
    /// writing one leaves either the whole frame or no trace of it (a frame's steps written
    /// before its values reached the disk read as a frame of zeros).
    pub fn write_frame(&mut self, sim: &Simulation, o: &Observables) -> Result<(), OutputError> {
        let err = |e: hdf5::Error| OutputError { path: self.path.clone(), message: e.to_string() };
        let k = self.frames;
        let n = self.n;
        let p = &sim.particles;
        for (series, data) in [(&self.position, &p.pos), (&self.velocity, &p.vel), (&self.angular_velocity, &p.omega)] {
            // the particles' own numbers, not a copy (0.24 MB at each frame at N = 10^4)
            let arr = ndarray::ArrayView3::from_shape((1, n, 3), flat(&data[..n])).map_err(|e| OutputError { path: self.path.clone(), message: e.to_string() })?;
            series.value.resize((k + 1, n, 3)).map_err(err)?;
            series.value.write_slice(arr, s![k..k + 1, .., ..]).map_err(err)?;
        }
        let flags = ndarray::Array2::from_shape_fn((1, n), |(_, i)| p.removed[i] as i8);
        self.removed.value.resize((k + 1, n)).map_err(err)?;
        self.removed.value.write_slice(&flags, s![k..k + 1, ..]).map_err(err)?;
        let values = [
            o.kinetic,
            o.rotational,
            o.potential,
            o.elastic,
            o.contacts as f64,
            o.max_overlap,
            o.particles as f64,
            o.collisions as f64,
            o.collapsed as f64,
            o.bonds as f64,
            o.broken_bonds as f64,
        ];
        for ((_, series), v) in self.observables.iter().zip(values) {
            series.value.resize(k + 1).map_err(err)?;
            series.value.write_slice(&[v], s![k..k + 1]).map_err(err)?;
        }
        self.file.flush().map_err(err)?;
        let state = [&self.position, &self.velocity, &self.angular_velocity, &self.removed];
        for series in state.into_iter().chain(self.observables.iter().map(|(_, s)| s)) {
            append(series, k, sim.step_count, sim.time).map_err(err)?;
        }
        self.frames += 1;
        self.times.push(sim.time);
        self.file.flush().map_err(err)?;
        super::xdmf::write_xdmf(&self.path, n, &self.times)
            .map_err(|e| OutputError { path: self.path.with_extension("xmf"), message: format!("cannot write the XDMF index: {e}") })
    }

    /// Frames written.
    pub fn frames(&self) -> usize {
        self.frames
    }

    /// Reopens a file this writer made, to go on from a checkpoint at step `upto`: frames after
    /// that step (written after the checkpoint, or left incomplete by a kill) are cut off, and
    /// the next frame is appended after the last one kept.
    pub fn open_append(path: &Path, sim: &Simulation, upto: u64) -> Result<Self, OutputError> {
        let err = |e: hdf5::Error| OutputError { path: path.to_path_buf(), message: e.to_string() };
        let file = options().open_rw(path).map_err(err)?;
        let all = file.group("particles/all").map_err(err)?;
        let series = |g: &hdf5::Group| -> Result<Series, OutputError> {
            Ok(Series { step: g.dataset("step").map_err(err)?, time: g.dataset("time").map_err(err)?, value: g.dataset("value").map_err(err)? })
        };
        let position = series(&all.group("position").map_err(err)?)?;
        let velocity = series(&all.group("velocity").map_err(err)?)?;
        let angular_velocity = series(&all.group("angular_velocity").map_err(err)?)?;
        let removed = series(&all.group("removed").map_err(err)?)?;
        let obs = file.group("observables").map_err(err)?;
        let mut observables = Vec::new();
        for (name, _) in OBSERVABLES {
            observables.push((name, series(&obs.group(name).map_err(err)?)?));
        }
        let n = position.value.shape().get(1).copied().unwrap_or(0);
        if n != sim.particles.len() {
            return Err(OutputError { path: path.to_path_buf(), message: format!("holds {n} particles, the scene {}", sim.particles.len()) });
        }
        // frames complete in every series, up to the checkpoint's step
        let mut keep = usize::MAX;
        for s in [&position, &velocity, &angular_velocity, &removed].into_iter().chain(observables.iter().map(|o| &o.1)) {
            let steps: Vec<i64> = s.step.read_raw().map_err(err)?;
            let frames = s.value.shape().first().copied().unwrap_or(0).min(s.time.shape().first().copied().unwrap_or(0));
            keep = keep.min(steps.iter().take(frames).take_while(|&&k| k >= 0 && k as u64 <= upto).count());
        }
        for s in [&position, &velocity, &angular_velocity, &removed].into_iter().chain(observables.iter().map(|o| &o.1)) {
            s.step.resize(keep).map_err(err)?;
            s.time.resize(keep).map_err(err)?;
            let mut shape = s.value.shape();
            shape[0] = keep;
            s.value.resize(shape).map_err(err)?;
        }
        let times: Vec<f64> = position.time.read_raw().map_err(err)?;
        file.flush().map_err(err)?;
        Ok(H5mdWriter { path: path.to_path_buf(), file, n, frames: keep, position, velocity, angular_velocity, removed, observables, times })
    }
}

fn append(s: &Series, k: usize, step: u64, time: f64) -> hdf5::Result<()> {
    s.step.resize(k + 1)?;
    s.step.write_slice(&[step as i64], s![k..k + 1])?;
    s.time.resize(k + 1)?;
    s.time.write_slice(&[time], s![k..k + 1])?;
    Ok(())
}

fn time_series(g: &hdf5::Group, path: &Path) -> Result<(hdf5::Dataset, hdf5::Dataset), OutputError> {
    let err = |e: hdf5::Error| OutputError { path: path.to_path_buf(), message: e.to_string() };
    let step = g.new_dataset::<i64>().chunk(256).shape(0..).create("step").map_err(err)?;
    let time = g.new_dataset::<f64>().chunk(256).shape(0..).create("time").map_err(err)?;
    time.new_attr::<VarLenUnicode>().shape(()).create("unit").map_err(err)?.write_scalar(&vstr("s")).map_err(err)?;
    Ok((step, time))
}

/// Box extent: the domain where periodic, the particles' bounding box otherwise.
fn extent(sim: &Simulation) -> ([f64; 3], [f64; 3]) {
    let mut lo = [f64::INFINITY; 3];
    let mut hi = [f64::NEG_INFINITY; 3];
    for (x, r) in sim.particles.pos.iter().zip(&sim.particles.radius) {
        for k in 0..3 {
            lo[k] = lo[k].min(x[k] - r);
            hi[k] = hi[k].max(x[k] + r);
        }
    }
    for k in 0..3 {
        if sim.domain.periodic[k] || !lo[k].is_finite() {
            lo[k] = sim.domain.min[k];
            hi[k] = sim.domain.max[k];
        }
    }
    (lo, hi)
}

/// One frame of an H5MD file written by [`H5mdWriter`], with what a renderer needs.
#[derive(Clone, Debug)]
pub struct Frame {
    /// Frame index and the number of frames in the file.
    pub index: usize,
    /// Frames in the file.
    pub frames: usize,
    /// Simulated time, s.
    pub time: f64,
    /// Positions, m.
    pub pos: Vec<V3>,
    /// Radii, m.
    pub radius: Vec<f64>,
    /// Material index per particle.
    pub species: Vec<u32>,
    /// Removed flags.
    pub removed: Vec<bool>,
    /// The scene text and the scene file it came from.
    pub scene: String,
    /// Path of the scene file when the run was made.
    pub scene_file: String,
}

/// Reads frame `k` of an H5MD file written by this engine.
pub fn read_frame(path: &Path, k: usize) -> Result<Frame, OutputError> {
    let err = |e: hdf5::Error| OutputError { path: path.to_path_buf(), message: e.to_string() };
    let file = hdf5::File::open(path).map_err(err)?;
    let all = file.group("particles/all").map_err(err)?;
    let pos = all.dataset("position/value").map_err(err)?;
    let shape = pos.shape();
    let frames = shape.first().copied().unwrap_or(0);
    if k >= frames {
        return Err(OutputError {
            path: path.to_path_buf(),
            message: format!("frame {k} does not exist: the file has {frames} frames (0 to {})", frames.saturating_sub(1)),
        });
    }
    let x: ndarray::Array2<f64> = pos.read_slice(s![k, .., ..]).map_err(err)?;
    let time: Vec<f64> = all.dataset("position/time").map_err(err)?.read_raw().map_err(err)?;
    let removed: ndarray::Array1<i8> = all.dataset("removed/value").map_err(err)?.read_slice(s![k, ..]).map_err(err)?;
    let params = file.group("parameters").map_err(err)?;
    let text = |name: &str| -> String {
        params.attr(name).and_then(|a| a.read_scalar::<VarLenUnicode>()).map(|s| s.as_str().to_string()).unwrap_or_default()
    };
    Ok(Frame {
        index: k,
        frames,
        time: time.get(k).copied().unwrap_or(0.0),
        pos: x.rows().into_iter().map(|r| V3::new(r[0], r[1], r[2])).collect(),
        radius: all.dataset("radius").map_err(err)?.read_raw().map_err(err)?,
        species: all.dataset("species").map_err(err)?.read_raw().map_err(err)?,
        removed: removed.iter().map(|&r| r != 0).collect(),
        scene: text("scene"),
        scene_file: text("scene_file"),
    })
}
