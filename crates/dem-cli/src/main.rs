//! `dem-cli`: runs and checks scene files. Thin over `dem-core`: parses arguments, loads the scene,
//! drives the `Simulation`, writes output and reports errors (exit 2 for bad input, 1 for a failed run).

mod render;

use clap::{Parser, Subcommand};
use dem_core::output::{H5mdWriter, McapWriter};
use dem_core::scene::Format;
use dem_core::{Scene, Simulation};
use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::{Duration, Instant};

/// Like `println!`, but a closed stdout (e.g. piped into `head`) is not a panic.
macro_rules! out {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stdout(), $($t)*);
    }};
}

/// Like `eprintln!`, ignoring a closed stderr.
macro_rules! err {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = writeln!(std::io::stderr(), $($t)*);
    }};
}

/// Like `eprint!`, ignoring a closed stderr.
macro_rules! err_raw {
    ($($t:tt)*) => {{
        use std::io::Write;
        let _ = write!(std::io::stderr(), $($t)*);
    }};
}

#[derive(Parser)]
#[command(name = "dem-cli", version, about = "Granular dynamics with the soft- and hard-sphere discrete element methods")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Run a scene and write its trajectory.
    Run {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Output directory (default: out/<scene stem>/).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Override a scene key, e.g. --set simulation.dt=1e-6 (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
        /// Worker threads (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// No progress bar and no summary.
        #[arg(long)]
        quiet: bool,
        /// Print a TIMING line at every frame, for benchmarks: the step, the cumulative stepping
        /// seconds, the same by stage (drift, neighbour builds, pairs, particles, force modules) and
        /// the neighbour builds so far.
        #[arg(long)]
        timing: bool,
        /// Continue from the newest checkpoint in the output directory (bit-identical to a run
        /// that was never stopped).
        #[arg(long)]
        resume: bool,
    },
    /// Write a POV-Ray scene of a frame of a run (and render it to PNG when povray is installed).
    Render {
        /// The run's HDF5 file (from `dem-cli run`).
        run: PathBuf,
        /// Frame index (default: the last frame).
        #[arg(long)]
        frame: Option<usize>,
        /// Every frame (frames for a movie).
        #[arg(long, conflicts_with = "frame")]
        all: bool,
        /// Output directory (default: beside the run file).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Camera position "x,y,z" in m (default: framing the particles from the front-left, above).
        #[arg(long)]
        camera: Option<String>,
        /// Point the camera looks at, "x,y,z" in m (default: the particles' centre).
        #[arg(long)]
        look_at: Option<String>,
        /// Image width, pixels.
        #[arg(long, default_value_t = 800)]
        width: u32,
        /// Image height, pixels.
        #[arg(long, default_value_t = 600)]
        height: u32,
        /// Write the .pov files only.
        #[arg(long)]
        no_png: bool,
    },
    /// Validate a scene and print what the engine derives from it.
    Check {
        /// Scene file (TOML).
        scene: PathBuf,
        /// Override a scene key (repeatable).
        #[arg(long = "set", value_name = "KEY=VALUE")]
        set: Vec<String>,
    },
}

/// Keeps glibc's mmap threshold at its starting 128 kB. By default malloc raises it to the size
/// of each large block freed (up to 32 MB); from then on such blocks come from the heap, where a
/// run's lists, growing from build to build, leave holes it does not give back. At N = 10^4 that
/// was 0.14 kB a particle of the settle scene's peak resident set (21.4-21.7 MB against 22.8).
#[cfg(all(target_os = "linux", target_env = "gnu"))]
fn fix_mmap_threshold() {
    unsafe extern "C" {
        fn mallopt(param: i32, value: i32) -> i32;
    }
    const M_MMAP_THRESHOLD: i32 = -3; // glibc's malloc.h
    // SAFETY: glibc's mallopt, called before any thread starts
    unsafe { mallopt(M_MMAP_THRESHOLD, 128 * 1024) };
}

#[cfg(not(all(target_os = "linux", target_env = "gnu")))]
fn fix_mmap_threshold() {}

fn main() -> ExitCode {
    fix_mmap_threshold();
    let cli = Cli::parse();
    match cli.command {
        Command::Check { scene, set } => match Scene::load(&scene, &set) {
            Ok(s) => {
                print_check(&s);
                ExitCode::SUCCESS
            }
            Err(e) => {
                err_raw!("{e}");
                ExitCode::from(2)
            }
        },
        Command::Run { scene, out, set, threads, quiet, timing, resume } => run(&scene, out, &set, threads, &RunFlags { quiet, timing, resume }),
        Command::Render { run, frame, all, out, camera, look_at, width, height, no_png } => {
            render::render(&render::Options { run, frame, all, out, camera, look_at, width, height, png: !no_png })
        }
    }
}

fn print_check(s: &Scene) {
    let sim = Simulation::new(s);
    let steps = (s.duration / s.dt).round() as u64;
    out!("scene            {}", s.file);
    if s.inserts.is_empty() {
        out!("particles        {}", s.particles.len());
    } else {
        let later: usize = s.inserts.iter().map(|p| p.count).sum();
        out!("particles        {} at the start, {later} more inserted by {} [[insert]] block(s)", s.particles.len() - later, s.inserts.len());
        for (k, p) in s.inserts.iter().enumerate() {
            out!("  insert[{k}]      {} particles at {} per s in batches every {} s from t = {} s", p.count, p.rate, p.every, p.start);
        }
    }
    out!("materials        {}", s.materials.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(", "));
    out!("walls            {}", s.walls.len());
    for w in &s.walls {
        let params: Vec<String> = w.geometry.parameters().iter().map(|(k, v)| format!("{k} = {v:?}")).collect();
        let mode = match w.mode() {
            dem_core::walls::WallMode::Contact => String::new(),
            dem_core::walls::WallMode::Stick => " (sticks particles)".into(),
            dem_core::walls::WallMode::Destroy => " (removes particles)".into(),
        };
        out!("  {:<14} {:<17} origin {:?} {}{mode}", w.name, w.geometry.type_name(), w.origin.as_slice(), params.join(", "));
    }
    out!("contact model    {}", sim.kernel_name());
    if sim.is_hard() {
        out!(
            "dt               {:.4e} s ({})",
            s.dt,
            if s.dt_auto { "auto: a tenth of the smallest radius at the fastest expected speed" } else { "fixed" }
        );
        out!(
            "collapse rule    impacts slower than {:.3e} m/s are elastic; at most {} impacts per step",
            s.hard.collapse_speed,
            s.hard.max_collisions_per_step
        );
    } else {
        out!("contact duration {:.4e} s (shortest: {})", s.contact_time.t_c, s.contact_time.pair);
        out!(
            "dt               {:.4e} s ({}; {:.1} steps per contact)",
            s.dt,
            if s.dt_auto { format!("auto, {} of t_c", s.dt_fraction) } else { "fixed".into() },
            s.contact_time.t_c / s.dt
        );
        if sim.is_hybrid() {
            out!(
                "hybrid rule      approaches that would overlap a soft contact by more than {} of the smaller radius are hard-sphere impacts",
                s.hybrid_overlap
            );
        }
    }
    out!("steps            {steps} over {} s", s.duration);
    out!("frames           {}", (s.duration / s.output.interval).floor() as u64 + 1);
    out!("memory (est.)    {:.1} MB", s.estimated_memory(sim.history_bytes()) as f64 / 1e6);
}

/// Switches of `dem-cli run`.
struct RunFlags {
    quiet: bool,
    timing: bool,
    resume: bool,
}

fn run(path: &Path, out: Option<PathBuf>, set: &[String], threads: Option<usize>, flags: &RunFlags) -> ExitCode {
    if threads == Some(0) {
        err!("error: --threads must be at least 1");
        return ExitCode::from(2);
    }
    let pool = match rayon::ThreadPoolBuilder::new().num_threads(threads.unwrap_or(0)).build() {
        Ok(p) => p,
        Err(e) => {
            err!("error: cannot start the worker threads: {e}");
            return ExitCode::from(1);
        }
    };
    // The whole run lives on the pool, so parallel loops start without waking another thread.
    pool.install(|| run_on_pool(path, out, set, flags))
}

/// Wall-clock time between automatic checkpoints (no `checkpoint-interval` in the scene).
const AUTO_CHECKPOINT: Duration = Duration::from_secs(120);

/// Bytes free for an unprivileged writer on the file system holding `dir`.
fn free_bytes(dir: &Path) -> Option<u64> {
    use std::os::unix::ffi::OsStrExt;
    let c = std::ffi::CString::new(dir.as_os_str().as_bytes()).ok()?;
    let mut st: libc::statvfs = unsafe { std::mem::zeroed() };
    // SAFETY: `c` is a valid NUL-terminated path and `st` a writable statvfs.
    let rc = unsafe { libc::statvfs(c.as_ptr(), &mut st) };
    (rc == 0).then(|| st.f_bavail as u64 * st.f_frsize as u64)
}

/// Before a run: the output directory exists and is writable, and has room for the trajectory.
fn preflight(dir: &Path, scene: &Scene) -> Result<(), String> {
    std::fs::create_dir_all(dir).map_err(|e| format!("cannot create the output directory {}: {e}", dir.display()))?;
    let probe = dir.join(".dem-write-test");
    std::fs::write(&probe, b"dem").map_err(|e| format!("the output directory {} is not writable: {e}", dir.display()))?;
    let _ = std::fs::remove_file(&probe);
    let steps = (scene.duration / scene.dt).round();
    let frames = (scene.duration / scene.output.interval).floor().min(steps) + 2.0; // at most a frame per step
                                                                                    // position, velocity, spin (3 x 3 doubles) and the removed flag per particle and frame
    let need = frames * scene.particles.len() as f64 * 73.0 * if scene.output.formats.len() > 1 { 1.5 } else { 1.0 };
    if let Some(free) = free_bytes(dir) {
        if need > free as f64 {
            return Err(format!(
                "the output needs about {:.1} MB ({} frames of {} particles) but {} has {:.1} MB free; free some space, choose another --out, or raise `output.interval`",
                need / 1e6,
                frames,
                scene.particles.len(),
                dir.display(),
                free as f64 / 1e6
            ));
        }
    }
    Ok(())
}

fn run_on_pool(path: &Path, out: Option<PathBuf>, set: &[String], flags: &RunFlags) -> ExitCode {
    let (quiet, timing) = (flags.quiet, flags.timing);
    let mut scene = match Scene::load(path, set) {
        Ok(s) => s,
        Err(e) => {
            err_raw!("{e}");
            return ExitCode::from(2);
        }
    };
    let stem = path.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "scene".into());
    let dir = out.unwrap_or_else(|| PathBuf::from("out").join(&stem));
    if let Err(e) = preflight(&dir, &scene) {
        err!("error: {e}");
        return ExitCode::from(2);
    }
    let h5 = dir.join(format!("{stem}.h5"));
    let ckpt = dir.join(format!("{stem}.ckpt"));
    let mut sim = Simulation::from_scene(&mut scene);
    let mut fresh = true;
    let mut writer = if flags.resume {
        let bytes = match std::fs::read(&ckpt) {
            Ok(b) => b,
            Err(e) => {
                err!("error: cannot resume: no checkpoint {} ({e}); run without --resume to start afresh", ckpt.display());
                return ExitCode::from(2);
            }
        };
        if let Err(e) = sim.restore(&bytes, &scene.source) {
            err!("error: cannot resume from {}: {e}", ckpt.display());
            return ExitCode::from(2);
        }
        match H5mdWriter::open_append(&h5, &sim, sim.step_count) {
            Ok(w) => {
                fresh = false;
                w
            }
            Err(e) => {
                // keep the unreadable file aside; the new one starts at the checkpoint
                let aside = dir.join(format!("{stem}.unreadable-{}.h5", std::process::id()));
                if h5.exists() && std::fs::rename(&h5, &aside).is_ok() {
                    err!(
                        "warning: the trajectory could not be reopened ({e}); kept it as {} and started a new one at the checkpoint",
                        aside.display()
                    );
                }
                match H5mdWriter::create(&h5, &sim, &scene.source, &scene.file) {
                    Ok(w) => w,
                    Err(e) => {
                        err!("error: cannot write the output: {e}");
                        return ExitCode::from(2);
                    }
                }
            }
        }
    } else {
        match H5mdWriter::create(&h5, &sim, &scene.source, &scene.file) {
            Ok(w) => w,
            Err(e) => {
                err!("error: cannot write the output: {e}");
                return ExitCode::from(2);
            }
        }
    };
    // the trajectory holds the scene's text now; the checkpoints need only its digest (a scene
    // listing 10^4 particles: 55 bytes a particle, to the run's end)
    let digest = dem_core::checkpoint::scene_digest(&scene.source);
    scene.source = String::new();
    let mut mcap = None;
    if scene.output.formats.contains(&Format::Mcap) {
        // an MCAP file cannot be reopened for appending: a resumed run writes its own
        let name = if flags.resume { format!("{stem}.from-step-{}.mcap", sim.step_count) } else { format!("{stem}.mcap") };
        match McapWriter::create(&dir.join(name), &sim, scene.output.color_by) {
            Ok(w) => mcap = Some(w),
            Err(e) => {
                err!("error: cannot write the output: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let stop = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    {
        let stop = stop.clone();
        // SIGINT, SIGTERM, SIGHUP: finish the current frame, write a checkpoint, stop
        let _ = ctrlc::set_handler(move || stop.store(true, std::sync::atomic::Ordering::SeqCst));
    }
    let total = (scene.duration / scene.dt).round() as u64;
    let bar = if quiet || !std::io::stderr().is_terminal() {
        ProgressBar::hidden()
    } else {
        let b = ProgressBar::with_draw_target(Some(total), ProgressDrawTarget::stderr_with_hz(4));
        b.set_style(
            ProgressStyle::with_template("{bar:30} t = {msg} s  {human_pos}/{human_len} steps  {per_sec}  ETA {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b.set_position(sim.step_count);
        b
    };
    let mut stepping = Duration::ZERO;
    let mut guard = dem_core::EnergyGuard::new(&sim);
    let write = |w: &mut H5mdWriter, m: &mut Option<McapWriter>, sim: &Simulation, guard: &mut dem_core::EnergyGuard| -> Result<(), String> {
        let o = sim.observe();
        // an unstable state is reported, not written
        guard.check(sim, &o).map_err(|e| e.to_string())?;
        w.write_frame(sim, &o).map_err(|e| e.to_string())?;
        m.as_mut().map_or(Ok(()), |m| m.write_frame(sim, &o)).map_err(|e| e.to_string())
    };
    let checkpoint = |sim: &Simulation| {
        dem_core::checkpoint::write_atomic(&ckpt, &sim.checkpoint_of(digest))
            .map_err(|e| format!("cannot write the checkpoint {}: {e}", ckpt.display()))
    };
    if fresh {
        if let Err(e) = write(&mut writer, &mut mcap, &sim, &mut guard) {
            err!("error: {e}");
            return ExitCode::from(1);
        }
    }
    // Frame k is written at step round(k interval / dt), and the last state always; checkpoints
    // every `checkpoint-interval` (cut into the steps, which changes no result) or, without one,
    // at the first frame after each AUTO_CHECKPOINT of run time.
    let frame_step = |k: u64| ((k as f64 * scene.output.interval / scene.dt).round() as u64).max(k);
    let ckpt_every = scene.output.checkpoint_interval.map(|t| ((t / scene.dt).round() as u64).max(1));
    let mut next_ckpt = ckpt_every.map(|c| (sim.step_count / c + 1) * c);
    let mut last_ckpt = Instant::now();
    let mut next = 1u64;
    while frame_step(next) <= sim.step_count {
        next += 1;
    }
    let steps_done = sim.step_count;
    while sim.step_count < total {
        let target = frame_step(next).min(total).min(next_ckpt.unwrap_or(u64::MAX));
        let t0 = Instant::now();
        let res = sim.steps(target - sim.step_count);
        stepping += t0.elapsed();
        let res = res.and_then(|_| sim.check_overlaps());
        if let Err(e) = res {
            bar.abandon();
            err!("error: {e}");
            err!("{} frames were written to {} before the failure", writer.frames(), h5.display());
            return ExitCode::from(1);
        }
        let at_frame = sim.step_count >= frame_step(next) || sim.step_count == total;
        while frame_step(next) <= sim.step_count {
            next += 1;
        }
        if at_frame {
            if timing {
                let t = &sim.times;
                err!(
                    "TIMING step={} stepping_s={:.6} drift_s={:.3} neighbor_s={:.3} pairs_s={:.3} particles_s={:.3} extra_s={:.3} builds={}",
                    sim.step_count,
                    stepping.as_secs_f64(),
                    t.drift,
                    t.neighbor,
                    t.pairs,
                    t.particles,
                    t.extra,
                    sim.neighbor_builds()
                );
            }
            if let Err(e) = write(&mut writer, &mut mcap, &sim, &mut guard) {
                bar.abandon();
                err!("error: {e}");
                err!("the {} frames written before it are kept in {}", writer.frames(), h5.display());
                return ExitCode::from(1);
            }
        }
        let stopping = stop.load(std::sync::atomic::Ordering::SeqCst) && at_frame;
        let due = next_ckpt == Some(sim.step_count) || (ckpt_every.is_none() && at_frame && last_ckpt.elapsed() >= AUTO_CHECKPOINT);
        if due || stopping {
            if let Err(e) = checkpoint(&sim) {
                bar.abandon();
                err!("error: {e}");
                return ExitCode::from(1);
            }
            last_ckpt = Instant::now();
            if let (Some(c), Some(n)) = (ckpt_every, next_ckpt.as_mut()) {
                while *n <= sim.step_count {
                    *n += c;
                }
            }
        }
        if stopping {
            bar.abandon();
            let _ = mcap.as_mut().map(|m| m.finish());
            err!(
                "stopped by a signal at t = {:.6e} s (step {}): {} frames in {}, checkpoint {}; continue with `dem-cli run {} --resume`",
                sim.time,
                sim.step_count,
                writer.frames(),
                h5.display(),
                ckpt.display(),
                path.display()
            );
            return ExitCode::from(130);
        }
        bar.set_position(sim.step_count);
        bar.set_message(format!("{:.4e}", sim.time));
    }
    bar.finish_and_clear();
    if let Some(Err(e)) = mcap.as_mut().map(|m| m.finish()) {
        err!("error: {e}");
        return ExitCode::from(1);
    }
    if !quiet {
        let ps = (sim.particles.len() as f64 * (total - steps_done) as f64).max(1.0);
        out!(
            "{}: {} particles, {} steps (t = {:.4e} s) in {:.2} s stepping, {:.4} us per particle-step, {} threads, vectors {}; {} frames -> {}",
            scene.file,
            sim.particles.len(),
            total,
            sim.time,
            stepping.as_secs_f64(),
            stepping.as_secs_f64() * 1e6 / ps,
            rayon::current_num_threads(),
            dem_core::simd::describe(),
            writer.frames(),
            h5.display()
        );
        let t = &sim.times;
        let us = |x: f64| x * 1e6 / ps;
        if let Some(h) = sim.hard_counts() {
            out!(
                "  {}impacts: {} pair, {} wall ({:.3e} per s of run time), {} made elastic by the collapse rule, {} neighbour builds ({} mid-step)",
                if sim.is_hybrid() { "hard-sphere " } else { "" },
                h.pair,
                h.wall,
                (h.pair + h.wall) as f64 / stepping.as_secs_f64().max(1e-12),
                h.collapsed,
                sim.neighbor_builds(),
                h.resyncs
            );
            out!(
                "  per particle-step: speed bound + neighbour {:.4} us, prediction {:.4} us, impacts {:.4} us, drift {:.4} us",
                us(t.neighbor),
                us(t.pairs),
                us(t.particles),
                us(t.drift)
            );
        }
        if !sim.is_hard() {
            if sim.is_hybrid() {
                out!("  (hybrid: the impact prediction is in pairs, the impacts in sums+kick, the event-driven drift in drift)");
            }
            out!(
                "  per particle-step: drift {:.4} us, neighbour {:.4} us ({} builds), pairs+walls {:.4} us, sums+kick {:.4} us",
                us(t.drift),
                us(t.neighbor),
                sim.neighbor_builds(),
                us(t.pairs),
                us(t.particles)
            );
        }
        if let Some(ins) = &sim.inserter {
            out!("  inserted {} particles, {} slots given up (no free place in 100 tries)", ins.inserted, ins.failed);
        }
        if let Some(x) = &sim.extra {
            let (intact, broken) = x.bond_counts();
            let bonds = if x.bonds.is_some() { format!(", {intact} bonds intact, {broken} broken") } else { String::new() };
            out!("  self-gravity, bonds, cohesion: {:.4} us per particle-step{bonds}", us(t.extra));
        }
    }
    ExitCode::SUCCESS
}
