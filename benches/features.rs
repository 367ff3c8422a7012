//! What each optional feature costs per particle-step, measured side by side on a resting pack:
//! the peers' settle lattice (10^4 spheres, Hooke) collapsed for 0.03 s, then restarted at rest
//! from those positions with the features switched on one at a time, so every variant runs the
//! same ~3 contacts per particle (a collapsing lattice has none in its first thousands of steps,
//! and would show no cost for any contact law). The engine builds one contact kernel per
//! combination of laws (`build_kernel`), so a scene without friction runs a kernel without
//! friction code, not a branch around it, which is what an engine built without the feature
//! runs: a zero friction coefficient (`friction = 0`) must cost the same as no friction key, and
//! a scene without cohesion, self-gravity or moving walls the same as the plain one.
//! Prints the minimum and median of 7 interleaved runs (on a shared machine the minimum is the
//! better estimate of a loop's own cost) and writes docs/features.csv.
//! Run: `cargo bench --bench features` (threads: `RAYON_NUM_THREADS`, default all cores).

use dem_suite::{median, sim, v};
use std::fmt::Write as _;
use std::time::Instant;

const BOX: &str =
    "[[wall]]\ntype = \"plane\"\norient = [1.0, 0.0, 0.0]\n\n[[wall]]\ntype = \"plane\"\norigin = [0.048, 0.0, 0.0]\norient = [-1.0, 0.0, 0.0]\n\n\
     [[wall]]\ntype = \"plane\"\norient = [0.0, 1.0, 0.0]\n\n[[wall]]\ntype = \"plane\"\norigin = [0.0, 0.03, 0.0]\norient = [0.0, -1.0, 0.0]\n";

/// A variant: `material` lines, floor `wall` lines, extra top-level sections, and the particles.
fn scene(material: &str, wall: &str, extra: &str, particles: &str) -> String {
    format!(
        "[simulation]\ndt = 1.0e-6\nduration = 1.0\ngravity = [0.0, 0.0, -9.81]\nseed = 1\n\n{extra}\n\
         [[material]]\nname = \"glass\"\ndensity = 2500.0\nstiffness = 2000.0\nrestitution = 0.5\n{material}\n\n\
         [[particles]]\nmaterial = \"glass\"\nradius = 0.5e-3\n{particles}\n\n\
         [[wall]]\ntype = \"plane\"\n{wall}\n{BOX}"
    )
}

fn main() {
    const STEPS: u64 = 3000;
    // the resting pack: the collapse with friction, 30,000 steps
    let lattice = "lattice = { min = [0.0, 0.0, 0.0], max = [0.048, 0.03, 0.012], spacing = 1.2e-3, jitter = 0.04 }";
    let mut settle = sim(&scene("friction = 0.5\ntangential-damping = 0.5", "", "", lattice));
    settle.steps(30_000).expect("settle");
    let pos: Vec<String> = settle.particles.pos.iter().map(|x| v(*x)).collect();
    let pack = format!("positions = [{}]", pos.join(", "));
    let fr = "friction = 0.5\ntangential-damping = 0.5";
    let variants: Vec<(&str, String, u64)> = vec![
        ("none", scene("", "", "", &pack), STEPS),
        ("friction = 0 (same kernel as none)", scene("friction = 0.0", "", "", &pack), STEPS),
        ("friction", scene(fr, "", "", &pack), STEPS),
        ("friction + rolling", scene(&format!("{fr}\nrolling-friction = 0.1"), "", "", &pack), STEPS),
        ("friction + rolling + twisting", scene(&format!("{fr}\nrolling-friction = 0.1\ntwisting-friction = 0.1"), "", "", &pack), STEPS),
        ("moving floor (oscillating)", scene("", "oscillation-amplitude = 1e-5\noscillation-frequency = 50.0", "", &pack), STEPS),
        ("cohesion (van der Waals)", scene("", "", "[cohesion]\nhamaker = 2.0e-19\nmin-gap = 4.0e-10\n", &pack), STEPS),
        ("self-gravity (tree, theta 0.5)", scene("", "", "[self-gravity]\nG = 6.674e-11\ntheta = 0.5\nmethod = \"tree\"\n", &pack), 100),
    ];
    let mut times: Vec<Vec<f64>> = vec![vec![]; variants.len()];
    let n = settle.particles.len();
    for _ in 0..7 {
        for (k, (_, text, steps)) in variants.iter().enumerate() {
            let mut s = sim(text);
            s.steps(10).expect("warm-up");
            let t0 = Instant::now();
            s.steps(*steps).expect("steps");
            times[k].push(t0.elapsed().as_secs_f64() * 1e6 / (n as f64 * *steps as f64));
        }
    }
    let min = |v: &[f64]| v.iter().cloned().fold(f64::INFINITY, f64::min);
    let max = |v: &[f64]| v.iter().cloned().fold(f64::NEG_INFINITY, f64::max);
    let base = min(&times[0]);
    let mut csv = String::new();
    let host = std::fs::read_to_string("/etc/hostname").unwrap_or_default().trim().to_string();
    let threads = rayon::current_num_threads();
    let _ = writeln!(
        csv,
        "# cargo bench --bench features: {n} spheres at rest in a settled pack, {STEPS} steps (self-gravity 100), {threads} threads, machine {host}"
    );
    let _ = writeln!(csv, "variant,us_per_particle_step_min,ratio_to_none_min,median,max");
    for (k, (name, text, _)) in variants.iter().enumerate() {
        let lo = min(&times[k]);
        let (m, hi) = (median(&times[k]), max(&times[k]));
        let kernel = sim(text).kernel_name();
        println!("{name:36} min {lo:.4} us/particle-step  x{:.3}   median {m:.4}  ({kernel})", lo / base);
        let _ = writeln!(csv, "{name},{lo:.5},{:.4},{m:.5},{hi:.5}", lo / base);
    }
    std::fs::write(std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs").join("features.csv"), csv).expect("write csv");
}
