//! Self-gravity cost against N: `cargo bench --bench gravity [-- --max 1000000] [-- --threads 1]`.
//!
//! For N = 10^3 .. 10^6 particles uniform in a ball, times one tree evaluation (build and walk,
//! theta = 0.5) and, up to N = 10^4, direct summation; prints the median of several repetitions in
//! microseconds per particle, the interactions per particle, and the tree's cost divided by log2 N
//! (flat for N log N scaling). Writes docs/gravity-scaling.csv.

use dem_core::forces::self_gravity::{GravityConfig, Method, SelfGravity};
use dem_core::rng::Rng;
use dem_core::V3;
use dem_suite::median;
use std::time::Instant;

/// (median seconds per evaluation, interactions per particle)
fn time(method: Method, pos: &[V3], mass: &[f64], reps: usize) -> (f64, f64) {
    let mut g = SelfGravity::new(GravityConfig { g: 1.0, theta: 0.5, softening: 0.0, method });
    let skip = vec![false; pos.len()];
    let mut f = vec![V3::zeros(); pos.len()];
    let mut t = Vec::new();
    for _ in 0..reps {
        let t0 = Instant::now();
        g.add_forces(pos, mass, &skip, &mut f);
        t.push(t0.elapsed().as_secs_f64());
    }
    (median(&t), g.interactions as f64 / pos.len() as f64)
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let opt = |name: &str| args.iter().position(|a| a == name).and_then(|i| args.get(i + 1)).and_then(|v| v.parse::<usize>().ok());
    let max = opt("--max").unwrap_or(1_000_000);
    if let Some(t) = opt("--threads") {
        rayon::ThreadPoolBuilder::new().num_threads(t).build_global().expect("thread pool");
    }
    let threads = rayon::current_num_threads();
    let mut csv = String::from("n,method,threads,us_per_particle,interactions_per_particle,us_per_particle_per_log2n\n");
    println!("self-gravity, theta = 0.5, {threads} threads: median of repetitions");
    for n in [1_000usize, 10_000, 100_000, 1_000_000].into_iter().filter(|&n| n <= max) {
        let pos = dem_suite::uniform_ball(n, 5);
        let mut rng = Rng::new(6);
        let mass: Vec<f64> = (0..n).map(|_| rng.range(0.5, 1.5)).collect();
        let reps = (2_000_000 / n).clamp(3, 21);
        let (t, k) = time(Method::Tree, &pos, &mass, reps);
        let us = t * 1e6 / n as f64;
        let per_log = us / (n as f64).log2();
        println!("MEDIAN tree   N = {n:>8}: {us:8.3} us/particle, {k:7.1} interactions/particle, {per_log:.4} us/particle/log2 N ({reps} reps)");
        csv += &format!("{n},tree,{threads},{us:.5},{k:.1},{per_log:.5}\n");
        if n <= 10_000 {
            let (t, k) = time(Method::Direct, &pos, &mass, reps.min(5));
            let us = t * 1e6 / n as f64;
            println!("MEDIAN direct N = {n:>8}: {us:8.3} us/particle, {k:7.1} interactions/particle");
            csv += &format!("{n},direct,{threads},{us:.5},{k:.1},\n");
        }
    }
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("docs/gravity-scaling.csv");
    if let Err(e) = std::fs::write(&path, csv) {
        eprintln!("cannot write {}: {e}", path.display());
    } else {
        println!("wrote {}", path.display());
    }
}
