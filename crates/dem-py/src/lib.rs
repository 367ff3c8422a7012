//! `dem._dem`: the Python face of dem-core.
//!
//! One engine: a scene built from Python is assembled as the same TOML document a scene file
//! holds (`[simulation]`, `[[material]]`, `[[particles]]`, `[[wall]]`, ...) and goes through the
//! same validation (`Scene::parse`) and the same `Simulation`, so a scene file and its Python
//! construction run identical code. The scene is fixed at the first step (or state access); from
//! then on the state is read and written as numpy arrays.

use dem_core::output::H5mdWriter;
use dem_core::{Scene, SceneError as CoreSceneError, SceneErrors, Simulation as Engine, V3};
use numpy::ndarray::Array2;
use numpy::{IntoPyArray, PyArray1, PyArray2, PyReadonlyArray2};
use pyo3::create_exception;
use pyo3::exceptions::{PyFileNotFoundError, PyOSError, PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};
use std::collections::HashMap;
use std::path::PathBuf;
use std::time::Instant;

create_exception!(_dem, SceneError, PyValueError, "A scene file that cannot be used: the message names the file, line, column and key.");
create_exception!(
    _dem,
    SimulationError,
    PyRuntimeError,
    "A run that cannot go on (non-finite state, the hard-sphere impact cap, an output failure)."
);

/// Label of scenes built from Python in messages.
const PY_SCENE: &str = "<python scene>";

/// A Python value as a TOML value (numbers, strings, booleans, sequences, numpy arrays, dicts).
fn to_toml(v: &Bound<'_, PyAny>, key: &str) -> PyResult<toml_edit::Value> {
    if v.is_instance_of::<PyBool>() {
        return Ok(v.extract::<bool>()?.into());
    }
    if v.is_instance_of::<PyInt>() {
        return Ok(v.extract::<i64>()?.into());
    }
    if v.is_instance_of::<PyFloat>() {
        return Ok(v.extract::<f64>()?.into());
    }
    if v.is_instance_of::<PyString>() {
        return Ok(v.extract::<String>()?.into());
    }
    if let Ok(d) = v.cast::<PyDict>() {
        let mut t = toml_edit::InlineTable::new();
        for (k, x) in d.iter() {
            let k: String = k.extract()?;
            let x = to_toml(&x, &format!("{key}.{k}"))?;
            t.insert(k.replace('_', "-"), x);
        }
        return Ok(toml_edit::Value::InlineTable(t));
    }
    // numpy scalars, arrays and other sequences
    if let Ok(x) = v.extract::<f64>() {
        return Ok(x.into());
    }
    if v.hasattr("tolist")? {
        return to_toml(&v.call_method0("tolist")?, key);
    }
    if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
        let mut a = toml_edit::Array::new();
        for x in v.try_iter()? {
            a.push(to_toml(&x?, key)?);
        }
        return Ok(toml_edit::Value::Array(a));
    }
    Err(PyTypeError::new_err(format!("`{key}`: cannot use a value of type {} (numbers, strings, booleans, sequences, dicts)", v.get_type().name()?)))
}

/// The engine's scene errors as one message, one problem per line.
fn scene_message(e: &SceneErrors) -> String {
    let lines: Vec<String> = e
        .errors
        .iter()
        .map(|x| match x {
            CoreSceneError::UnknownKey { suggestion: Some(s), .. } => format!("{x}; did you mean `{}`?", s.replace('-', "_")),
            CoreSceneError::UnknownKey { valid, .. } => format!("{x}; valid: {}", valid.join(", ").replace('-', "_")),
            _ => x.to_string(),
        })
        .collect();
    lines.join("\n")
}

fn nx3(a: &[V3]) -> Array2<f64> {
    Array2::from_shape_fn((a.len(), 3), |(i, k)| a[i][k])
}

/// A simulation: built from a scene file (`Simulation.from_toml`) or piece by piece (the
/// constructor, then `add_material`, `add_particles`, `add_wall`), then stepped.
#[pyclass(module = "dem._dem")]
struct Simulation {
    /// The scene as TOML while it is being built.
    doc: toml_edit::DocumentMut,
    /// The engine, once the scene is fixed.
    engine: Option<Engine>,
    scene: Option<Scene>,
    writers: HashMap<PathBuf, H5mdWriter>,
    threads: Option<usize>,
}

/// The engine of a scene on `threads` threads. It takes the scene's particles; the scene keeps
/// what the module reads of it later (its text, file and duration).
fn start(scene: &mut Scene, threads: Option<usize>) -> PyResult<Engine> {
    let mut engine = Engine::from_scene(scene);
    if let Some(n) = threads {
        engine.set_threads(n).map_err(PyValueError::new_err)?;
    }
    Ok(engine)
}

impl Simulation {
    fn from_scene(mut scene: Scene, threads: Option<usize>) -> PyResult<Self> {
        let engine = start(&mut scene, threads)?;
        Ok(Simulation { doc: toml_edit::DocumentMut::new(), engine: Some(engine), scene: Some(scene), writers: HashMap::new(), threads })
    }

    fn building(&self, what: &str) -> PyResult<()> {
        if self.engine.is_some() {
            return Err(PyRuntimeError::new_err(format!(
                "{what}: the scene is fixed once the simulation has stepped or its state was read; build a new Simulation"
            )));
        }
        Ok(())
    }

    /// Validates the document so far, reporting only the errors under `prefix` (the block just
    /// added), so each `add_*` call fails at once with its own problems.
    fn check_block(&self, prefix: &str) -> PyResult<()> {
        if let Err(e) = Scene::parse(&self.doc.to_string(), PY_SCENE, &[]) {
            let own: Vec<CoreSceneError> = e
                .errors
                .iter()
                .filter(|x| match x {
                    CoreSceneError::Invalid { key, .. } => key.starts_with(prefix),
                    _ => true,
                })
                .cloned()
                .collect();
            if !own.is_empty() {
                return Err(PyValueError::new_err(scene_message(&SceneErrors { errors: own, ..e })));
            }
        }
        Ok(())
    }

    /// Appends a `[[section]]` entry from keyword arguments (snake_case -> kebab-case keys).
    fn push_table(&mut self, section: &str, fixed: Vec<(&str, toml_edit::Value)>, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<usize> {
        let mut t = toml_edit::Table::new();
        for (k, v) in fixed {
            t.insert(k, toml_edit::value(v));
        }
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let k: String = k.extract()?;
                if v.is_none() {
                    continue;
                }
                let val = to_toml(&v, &k)?;
                t.insert(&k.replace('_', "-"), toml_edit::value(val));
            }
        }
        if self.doc.get(section).is_none() {
            self.doc.insert(section, toml_edit::Item::ArrayOfTables(toml_edit::ArrayOfTables::new()));
        }
        let arr = self.doc[section].as_array_of_tables_mut().ok_or_else(|| PyRuntimeError::new_err("internal: section is not a list"))?;
        arr.push(t);
        Ok(arr.len() - 1)
    }

    /// The engine, fixing the scene first if it is still being built.
    fn engine(&mut self) -> PyResult<&mut Engine> {
        if self.engine.is_none() {
            let text = self.doc.to_string();
            let mut scene = Scene::parse(&text, PY_SCENE, &[]).map_err(|e| PyValueError::new_err(scene_message(&e)))?;
            self.engine = Some(start(&mut scene, self.threads)?);
            self.scene = Some(scene);
        }
        Ok(self.engine.as_mut().expect("engine"))
    }

    /// Runs k steps without the GIL, then checks for Ctrl-C; returns the next chunk size (0.2 to
    /// 0.8 s of stepping: an interrupt is seen within a second, and the two renumberings a call
    /// costs a large scene stay a small part of it).
    fn advance(&mut self, py: Python<'_>, k: u64) -> PyResult<u64> {
        let e = self.engine()?;
        let t0 = Instant::now();
        py.detach(|| e.steps(k).and_then(|_| e.check_overlaps())).map_err(|x| SimulationError::new_err(x.to_string()))?;
        py.check_signals()?;
        let took = t0.elapsed().as_secs_f64();
        Ok(if took < 0.2 {
            (k * 2).min(1 << 20)
        } else if took > 0.8 {
            (k / 2).max(1)
        } else {
            k
        })
    }

    fn set_vectors(&mut self, value: &Bound<'_, PyAny>, name: &str, which: fn(&mut dem_core::Particles) -> &mut Vec<V3>) -> PyResult<()> {
        let arr: PyReadonlyArray2<f64> = value.extract().map_err(|_| {
            let dtype = value.getattr("dtype").map(|d| d.to_string()).unwrap_or_else(|_| value.get_type().to_string());
            PyTypeError::new_err(format!("{name} must be a float64 numpy array of shape (N, 3), got {dtype}"))
        })?;
        let e = self.engine()?;
        let n = e.particles.len();
        let view = arr.as_array();
        if view.shape() != [n, 3] {
            return Err(PyValueError::new_err(format!("{name} must have shape ({n}, 3), got {:?}", view.shape())));
        }
        if view.iter().any(|x| !x.is_finite()) {
            return Err(PyValueError::new_err(format!("{name} must be finite")));
        }
        let dst = which(&mut e.particles);
        for i in 0..n {
            dst[i] = V3::new(view[[i, 0]], view[[i, 1]], view[[i, 2]]);
        }
        e.state_changed();
        Ok(())
    }
}

#[pymethods]
impl Simulation {
    /// Starts a scene: the `[simulation]` section. `dt` is seconds or "auto"; `duration` is the
    /// scene's nominal length (`run()`'s default end, and what a hard-sphere "auto" dt is capped
    /// by); `domain = {"min": [...], "max": [...], "periodic": [bool, bool, bool]}`; other keyword
    /// arguments are `[simulation]` keys with underscores (`skin`, `friction_overflow`, ...).
    #[new]
    #[pyo3(signature = (integrator = "soft", dt = None, gravity = None, duration = 1.0, seed = 1, domain = None, threads = None, **kwargs))]
    #[allow(clippy::too_many_arguments)]
    fn new(
        integrator: &str,
        dt: Option<&Bound<'_, PyAny>>,
        gravity: Option<&Bound<'_, PyAny>>,
        duration: f64,
        seed: u64,
        domain: Option<&Bound<'_, PyDict>>,
        threads: Option<usize>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<Self> {
        if threads == Some(0) {
            return Err(PyValueError::new_err("threads must be at least 1"));
        }
        let mut doc = toml_edit::DocumentMut::new();
        let mut s = toml_edit::Table::new();
        s.insert("integrator", toml_edit::value(integrator));
        s.insert("duration", toml_edit::value(duration));
        s.insert("seed", toml_edit::value(seed as i64));
        if let Some(dt) = dt {
            s.insert("dt", toml_edit::value(to_toml(dt, "dt")?));
        }
        if let Some(g) = gravity {
            s.insert("gravity", toml_edit::value(to_toml(g, "gravity")?));
        }
        if let Some(kw) = kwargs {
            for (k, v) in kw.iter() {
                let k: String = k.extract()?;
                s.insert(&k.replace('_', "-"), toml_edit::value(to_toml(&v, &k)?));
            }
        }
        doc.insert("simulation", toml_edit::Item::Table(s));
        if let Some(d) = domain {
            let mut t = toml_edit::Table::new();
            for (k, v) in d.iter() {
                let k: String = k.extract()?;
                t.insert(&k, toml_edit::value(to_toml(&v, &format!("domain.{k}"))?));
            }
            doc.insert("domain", toml_edit::Item::Table(t));
        }
        let sim = Simulation { doc, engine: None, scene: None, writers: HashMap::new(), threads };
        sim.check_block("simulation")?;
        sim.check_block("domain")?;
        Ok(sim)
    }

    /// Loads a scene file; `overrides` maps dotted keys to values, as `dem-cli run --set` does
    /// (`{"simulation.dt": 1e-6, "material.0.restitution": 0.9}`). Raises FileNotFoundError for a
    /// missing file and `dem.SceneError` (a ValueError) naming file, line, column and key.
    #[staticmethod]
    #[pyo3(signature = (path, overrides = None, threads = None))]
    fn from_toml(path: PathBuf, overrides: Option<&Bound<'_, PyDict>>, threads: Option<usize>) -> PyResult<Self> {
        if !path.is_file() {
            return Err(PyFileNotFoundError::new_err(format!("no scene file at {}", path.display())));
        }
        let mut sets = Vec::new();
        if let Some(o) = overrides {
            for (k, v) in o.iter() {
                let k: String = k.extract()?;
                sets.push(format!("{k}={}", to_toml(&v, &k)?));
            }
        }
        let scene = Scene::load(&path, &sets).map_err(|e| SceneError::new_err(e.to_string()))?;
        Simulation::from_scene(scene, threads)
    }

    /// Adds a `[[material]]`: `density` (kg/m^3), then any material key with underscores:
    /// `restitution`, `tangential_restitution`, `friction`, `rolling_friction`,
    /// `twisting_friction`, `stiffness`, `tangential_stiffness`, `normal` ("hooke" | "hertz"),
    /// `young_modulus`, `poisson_ratio`, `tangential_damping`.
    #[pyo3(signature = (name, density, **kwargs))]
    fn add_material(&mut self, name: &str, density: f64, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.building("add_material")?;
        let k = self.push_table("material", vec![("name", name.into()), ("density", density.into())], kwargs)?;
        self.check_block(&format!("material[{k}]"))
    }

    /// Adds particles at `positions` (N x 3, m) with `radii` (one number or N), optional
    /// `velocities` and `angular_velocities` (N x 3), of the named material. Extra keyword
    /// arguments are `[[particles]]` keys (e.g. `random_velocity={"speed": 1.0}`).
    #[pyo3(signature = (positions, radii, material, velocities = None, angular_velocities = None, **kwargs))]
    fn add_particles(
        &mut self,
        positions: &Bound<'_, PyAny>,
        radii: &Bound<'_, PyAny>,
        material: &str,
        velocities: Option<&Bound<'_, PyAny>>,
        angular_velocities: Option<&Bound<'_, PyAny>>,
        kwargs: Option<&Bound<'_, PyDict>>,
    ) -> PyResult<()> {
        self.building("add_particles")?;
        let n = shape_n3(positions, "positions")?;
        let mut fixed = vec![("material", material.into()), ("positions", to_toml(positions, "positions")?)];
        if radii.extract::<f64>().is_ok() {
            fixed.push(("radius", to_toml(radii, "radii")?));
        } else {
            let as_list = if radii.hasattr("tolist")? { radii.call_method0("tolist")? } else { radii.clone() };
            let r: Vec<f64> = as_list.extract().map_err(|_| PyTypeError::new_err("radii must be a number or a sequence of N numbers"))?;
            if r.len() != n {
                return Err(PyValueError::new_err(format!("radii has {} entries for {n} positions", r.len())));
            }
            fixed.push(("radii", to_toml(radii, "radii")?));
        }
        for (arr, name) in [(velocities, "velocities"), (angular_velocities, "angular-velocities")] {
            if let Some(a) = arr {
                let m = shape_n3(a, name)?;
                if m != n {
                    return Err(PyValueError::new_err(format!("{name} has {m} rows for {n} positions")));
                }
                fixed.push((name, to_toml(a, name)?));
            }
        }
        let k = self.push_table("particles", fixed, kwargs)?;
        self.check_block(&format!("particles[{k}]"))
    }

    /// Adds a `[[wall]]` of `type` ("plane", "triangle", "rectangle", "disk",
    /// "cylinder-infinite", "cylinder-finite", "shell", "mesh"), with its keys as keyword arguments
    /// with underscores: `origin`, `orient`, `radius`, `length`, `taper`, `hole_radius`,
    /// `open_angle`, `vertex1`, `vertex2`, `file`, `velocity`, `oscillation_amplitude`,
    /// `oscillation_frequency`, `angular_speed`, `restitution`, `material`, `color`, `transparency`.
    #[pyo3(signature = (r#type, **kwargs))]
    fn add_wall(&mut self, r#type: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.building("add_wall")?;
        let k = self.push_table("wall", vec![("type", r#type.into())], kwargs)?;
        self.check_block(&format!("wall[{k}]"))
    }

    /// Overrides the mixed parameters of two materials (`[[pair]]`): `restitution`, `friction`, ...
    #[pyo3(signature = (a, b, **kwargs))]
    fn add_pair(&mut self, a: &str, b: &str, kwargs: Option<&Bound<'_, PyDict>>) -> PyResult<()> {
        self.building("add_pair")?;
        let mut arr = toml_edit::Array::new();
        arr.push(a);
        arr.push(b);
        let k = self.push_table("pair", vec![("materials", toml_edit::Value::Array(arr))], kwargs)?;
        self.check_block(&format!("pair[{k}]"))
    }

    /// The scene as TOML text (what a scene file for it would hold).
    #[getter]
    fn scene_toml(&self) -> String {
        match &self.scene {
            Some(s) => s.source.clone(),
            None => self.doc.to_string(),
        }
    }

    /// Advances `n` steps with the GIL released; Ctrl-C stops between chunks of steps with a
    /// KeyboardInterrupt, the state intact at a whole step.
    #[pyo3(signature = (n = 1))]
    fn step(&mut self, py: Python<'_>, n: u64) -> PyResult<()> {
        self.engine()?;
        let mut left = n;
        let mut chunk = 1u64;
        while left > 0 {
            let k = chunk.min(left);
            chunk = self.advance(py, k)?;
            left -= k;
        }
        Ok(())
    }

    /// Runs until simulated time `until` (default: the scene's duration). `callback(sim)` is
    /// called every `every` simulated seconds (and at the end); `progress` shows a bar (tqdm when
    /// installed, which also draws in notebooks; else a line on a terminal): None shows it on a
    /// terminal or in a notebook, False never. Ctrl-C raises KeyboardInterrupt with the state
    /// intact at a whole step.
    #[pyo3(signature = (until = None, callback = None, every = None, progress = None))]
    fn run(
        slf: &Bound<'_, Self>,
        until: Option<f64>,
        callback: Option<Bound<'_, PyAny>>,
        every: Option<f64>,
        progress: Option<bool>,
    ) -> PyResult<()> {
        let py = slf.py();
        let (dt, t_end, start) = {
            let mut me = slf.borrow_mut();
            let duration = me.duration()?;
            let e = me.engine()?;
            (e.dt, until.unwrap_or(duration), e.step_count)
        };
        if !t_end.is_finite() {
            return Err(PyValueError::new_err("until must be a finite time in s"));
        }
        if let Some(x) = every {
            if !(x.is_finite() && x > 0.0) {
                return Err(PyValueError::new_err("every must be a positive number of simulated seconds"));
            }
        }
        let last = ((t_end / dt).round() as u64).max(start);
        let every_steps = every.map(|x| ((x / dt).round() as u64).max(1));
        let bar = Progress::new(py, progress, last - start)?;
        let mut chunk = 1u64;
        let mut next_cb = every_steps.map(|k| start + k);
        loop {
            let now = slf.borrow().engine.as_ref().map(|e| e.step_count).unwrap_or(start);
            if now >= last {
                break;
            }
            let stop = next_cb.map_or(last, |c| c.min(last));
            let k = chunk.min(stop - now);
            let res = slf.borrow_mut().advance(py, k);
            let time = slf.borrow().engine.as_ref().map(|e| e.time).unwrap_or(0.0);
            bar.update(py, k, time)?;
            chunk = match res {
                Ok(c) => c,
                Err(err) => {
                    bar.close(py)?;
                    return Err(err);
                }
            };
            if let (Some(cb), Some(c)) = (&callback, next_cb) {
                if now + k >= c {
                    cb.call1((slf,))?;
                    next_cb = Some(c + every_steps.unwrap_or(1));
                }
            }
        }
        bar.close(py)?;
        if let Some(cb) = &callback {
            if every.is_none() || (last - start) % every_steps.unwrap_or(1) != 0 {
                cb.call1((slf,))?;
            }
        }
        Ok(())
    }

    /// Simulated time, s.
    #[getter]
    fn time(&mut self) -> PyResult<f64> {
        Ok(self.engine()?.time)
    }

    /// Steps taken.
    #[getter]
    fn step_count(&mut self) -> PyResult<u64> {
        Ok(self.engine()?.step_count)
    }

    /// Time step, s.
    #[getter]
    fn dt(&mut self) -> PyResult<f64> {
        Ok(self.engine()?.dt)
    }

    /// The scene's nominal duration, s.
    #[getter]
    fn duration(&mut self) -> PyResult<f64> {
        self.engine()?;
        Ok(self.scene.as_ref().map(|s| s.duration).unwrap_or(0.0))
    }

    /// Number of particles (removed ones included).
    fn __len__(&mut self) -> PyResult<usize> {
        Ok(self.engine()?.particles.len())
    }

    /// Positions, m (N x 3 float64, a copy; assign an array of the same shape to move particles).
    #[getter]
    fn positions<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(nx3(&self.engine()?.particles.pos).into_pyarray(py))
    }
    #[setter]
    fn set_positions(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_vectors(value, "positions", |p| &mut p.pos)
    }

    /// Velocities, m/s (N x 3 float64, a copy; assignable).
    #[getter]
    fn velocities<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(nx3(&self.engine()?.particles.vel).into_pyarray(py))
    }
    #[setter]
    fn set_velocities(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_vectors(value, "velocities", |p| &mut p.vel)
    }

    /// Angular velocities, rad/s (N x 3 float64, a copy; assignable).
    #[getter]
    fn angular_velocities<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        Ok(nx3(&self.engine()?.particles.omega).into_pyarray(py))
    }
    #[setter]
    fn set_angular_velocities(&mut self, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.set_vectors(value, "angular_velocities", |p| &mut p.omega)
    }

    /// A live, read-only view of engine memory (no copy): "positions", "velocities",
    /// "angular_velocities" (N x 3) or "radii", "masses" (N). It changes as the simulation steps
    /// (copy it to keep a snapshot) and stays valid as long as the simulation does.
    fn view<'py>(slf: Bound<'py, Self>, name: &str) -> PyResult<Bound<'py, PyAny>> {
        let (ptr, n, cols) = {
            let mut me = slf.borrow_mut();
            let p = &me.engine()?.particles;
            let n = p.len();
            match name {
                "positions" => (p.pos.as_ptr() as *const f64, n, 3),
                "velocities" => (p.vel.as_ptr() as *const f64, n, 3),
                "angular_velocities" => (p.omega.as_ptr() as *const f64, n, 3),
                "radii" => (p.radius.as_ptr(), n, 1),
                "masses" => (p.mass.as_ptr(), n, 1),
                other => {
                    return Err(PyValueError::new_err(format!(
                        "no view named \"{other}\"; valid: \"positions\", \"velocities\", \"angular_velocities\", \"radii\", \"masses\""
                    )))
                }
            }
        };
        let owner = slf.into_any();
        // SAFETY: the particle arrays are allocated once when the scene is fixed and never
        // resized (removal only sets a flag), a V3 is three contiguous f64, and `owner` keeps the
        // simulation (and so the buffer) alive as long as the array exists.
        let arr = unsafe {
            if cols == 3 {
                let v = numpy::ndarray::ArrayView2::from_shape_ptr((n, 3), ptr);
                PyArray2::borrow_from_array(&v, owner).into_any()
            } else {
                let v = numpy::ndarray::ArrayView1::from_shape_ptr(n, ptr);
                PyArray1::borrow_from_array(&v, owner).into_any()
            }
        };
        arr.call_method1("setflags", (false,))?;
        Ok(arr)
    }

    /// Radii, m (N float64).
    #[getter]
    fn radii<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.engine()?.particles.radius))
    }

    /// Masses, kg (N float64).
    #[getter]
    fn masses<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<f64>>> {
        Ok(PyArray1::from_slice(py, &self.engine()?.particles.mass))
    }

    /// Particle ids (N uint64), in the order of the other arrays.
    #[getter]
    fn ids<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u64>>> {
        Ok(PyArray1::from_slice(py, &self.engine()?.particles.id))
    }

    /// Material index of each particle (N uint32, in the order materials were added).
    #[getter]
    fn materials<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<u32>>> {
        Ok(PyArray1::from_slice(py, &self.engine()?.particles.material))
    }

    /// True for particles removed by a destroying wall (N bool).
    #[getter]
    fn removed<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyArray1<bool>>> {
        Ok(PyArray1::from_slice(py, &self.engine()?.particles.removed))
    }

    /// Energies, J: kinetic, rotational, gravitational (-sum m g.r, plus self-gravity), elastic
    /// (contact springs, bonds, van der Waals), total; the bond counts when bonds are on; and for
    /// hard spheres the impact counts.
    fn energy<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let o = self.engine()?.observe();
        let d = PyDict::new(py);
        d.set_item("kinetic", o.kinetic)?;
        d.set_item("rotational", o.rotational)?;
        d.set_item("gravitational", o.potential)?;
        d.set_item("elastic", o.elastic)?;
        d.set_item("total", o.total())?;
        if self.engine()?.extra.as_ref().is_some_and(|x| x.bonds.is_some()) {
            d.set_item("bonds", o.bonds)?;
            d.set_item("broken_bonds", o.broken_bonds)?;
        }
        if self.engine()?.hard_counts().is_some() {
            d.set_item("collisions", o.collisions)?;
            d.set_item("collapsed", o.collapsed)?;
        }
        Ok(d)
    }

    /// Current contacts as arrays: `i` (particle id), `j` (partner id, or wall index where `wall`
    /// is true), `wall` (bool), `overlap` (m), `force` (M x 3, N, on particle i), `energy` (J).
    fn contacts<'py>(&mut self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let e = self.engine()?;
        let c = e.contacts();
        let ids = &e.particles.id;
        let d = PyDict::new(py);
        let i: Vec<u64> = c.iter().map(|r| ids[r.i as usize]).collect();
        let j: Vec<u64> = c.iter().map(|r| if r.wall { r.j as u64 } else { ids[r.j as usize] }).collect();
        d.set_item("i", PyArray1::from_vec(py, i))?;
        d.set_item("j", PyArray1::from_vec(py, j))?;
        d.set_item("wall", PyArray1::from_vec(py, c.iter().map(|r| r.wall).collect()))?;
        d.set_item("overlap", PyArray1::from_vec(py, c.iter().map(|r| r.overlap).collect()))?;
        d.set_item("force", nx3(&c.iter().map(|r| r.force).collect::<Vec<_>>()).into_pyarray(py))?;
        d.set_item("energy", PyArray1::from_vec(py, c.iter().map(|r| r.energy).collect()))?;
        Ok(d)
    }

    /// Appends the current state as a frame to an H5MD file (the CLI's format), creating it on
    /// the first call for that path; `dem.load(path)` reads it back.
    fn write(&mut self, path: PathBuf) -> PyResult<()> {
        self.engine()?;
        let e = self.engine.as_ref().expect("engine");
        let text = self.scene.as_ref().map(|s| s.source.clone()).unwrap_or_default();
        let file = self.scene.as_ref().map(|s| s.file.clone()).unwrap_or_default();
        if !self.writers.contains_key(&path) {
            let w = H5mdWriter::create(&path, e, &text, &file).map_err(|x| SimulationError::new_err(x.to_string()))?;
            self.writers.insert(path.clone(), w);
        }
        let w = self.writers.get_mut(&path).expect("writer");
        w.write_frame(e, &e.observe()).map_err(|x| SimulationError::new_err(x.to_string()))
    }

    /// Writes a checkpoint of the whole state to `path` (atomically: a temporary file, fsync,
    /// rename); `load_checkpoint` on a simulation of the same scene continues bit-identically.
    fn save_checkpoint(&mut self, path: PathBuf) -> PyResult<()> {
        self.engine()?;
        let e = self.engine.as_ref().expect("engine");
        let text = self.scene.as_ref().map(|s| s.source.clone()).unwrap_or_default();
        dem_core::checkpoint::write_atomic(&path, &e.checkpoint(&text))
            .map_err(|x| PyOSError::new_err(format!("cannot write the checkpoint {}: {x}", path.display())))
    }

    /// Restores a checkpoint written by `save_checkpoint` (or `dem-cli run`) for this scene.
    fn load_checkpoint(&mut self, path: PathBuf) -> PyResult<()> {
        self.engine()?;
        let bytes = std::fs::read(&path).map_err(|x| PyOSError::new_err(format!("cannot read the checkpoint {}: {x}", path.display())))?;
        let text = self.scene.as_ref().map(|s| s.source.clone()).unwrap_or_default();
        let e = self.engine.as_mut().expect("engine");
        e.restore(&bytes, &text).map_err(|x| SimulationError::new_err(format!("{}: {x}", path.display())))
    }

    /// Closes the H5MD files opened by `write` (they are complete after every frame anyway).
    fn close(&mut self) {
        self.writers.clear();
    }

    fn __repr__(&mut self) -> String {
        match &self.engine {
            Some(e) => {
                format!("<dem.Simulation: {} particles, {} walls, t = {:.6e} s, step {}>", e.particles.len(), e.walls.len(), e.time, e.step_count)
            }
            None => "<dem.Simulation: being built>".to_string(),
        }
    }
}

/// A progress bar: tqdm's when installed (`tqdm.auto`, which draws in notebooks too), else a
/// line redrawn on a terminal's stderr, else nothing.
struct Progress {
    bar: Option<Py<PyAny>>,
    line: bool,
    total: u64,
    done: std::cell::Cell<u64>,
}

impl Progress {
    fn new(py: Python<'_>, want: Option<bool>, total: u64) -> PyResult<Self> {
        let off = Progress { bar: None, line: false, total, done: 0.into() };
        if want == Some(false) || total == 0 {
            return Ok(off);
        }
        let sys = py.import("sys")?;
        let tty = sys.getattr("stderr")?.call_method0("isatty").and_then(|x| x.extract::<bool>()).unwrap_or(false);
        let notebook = sys.getattr("modules")?.contains("ipykernel")?;
        if want.is_none() && !tty && !notebook {
            return Ok(off);
        }
        if let Ok(tq) = py.import("tqdm.auto") {
            let kw = PyDict::new(py);
            kw.set_item("total", total)?;
            kw.set_item("unit", "step")?;
            kw.set_item("desc", "dem")?;
            let bar = tq.getattr("tqdm")?.call((), Some(&kw))?;
            return Ok(Progress { bar: Some(bar.unbind()), line: false, total, done: 0.into() });
        }
        Ok(Progress { bar: None, line: true, total, done: 0.into() })
    }

    fn update(&self, py: Python<'_>, k: u64, time: f64) -> PyResult<()> {
        self.done.set(self.done.get() + k);
        if let Some(b) = &self.bar {
            b.bind(py).call_method1("update", (k,))?;
            b.bind(py).call_method1("set_postfix_str", (format!("t = {time:.4e} s"),))?;
        } else if self.line {
            let err = py.import("sys")?.getattr("stderr")?;
            err.call_method1("write", (format!("\r  t = {time:.4e} s  {}/{} steps ", self.done.get(), self.total),))?;
        }
        Ok(())
    }

    fn close(&self, py: Python<'_>) -> PyResult<()> {
        if let Some(b) = &self.bar {
            b.bind(py).call_method0("close")?;
        } else if self.line {
            py.import("sys")?.getattr("stderr")?.call_method1("write", ("\n",))?;
        }
        Ok(())
    }
}

/// Rows of an N x 3 array-like (numpy array or nested sequence), checking the shape.
fn shape_n3(a: &Bound<'_, PyAny>, name: &str) -> PyResult<usize> {
    let shape: Vec<usize> = match a.getattr("shape") {
        Ok(s) => s.extract()?,
        Err(_) => {
            let rows: Vec<Vec<f64>> = a.extract().map_err(|_| PyTypeError::new_err(format!("{name} must be an (N, 3) array of numbers")))?;
            if rows.iter().any(|r| r.len() != 3) {
                return Err(PyValueError::new_err(format!("{name} must have shape (N, 3)")));
            }
            return Ok(rows.len());
        }
    };
    if shape.len() != 2 || shape[1] != 3 {
        return Err(PyValueError::new_err(format!("{name} must have shape (N, 3), got {shape:?}")));
    }
    Ok(shape[0])
}

/// The extension module; the package `dem` (python/dem/__init__.py) re-exports it.
#[pymodule]
fn _dem(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_class::<Simulation>()?;
    m.add("SceneError", m.py().get_type::<SceneError>())?;
    m.add("SimulationError", m.py().get_type::<SimulationError>())?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
