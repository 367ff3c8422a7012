//! Criterion benches of the peers' settle scene (../shared/peers/scenes.md): microseconds per
//! particle-step at N = 10^4 (free fall and first impacts, segment A; dense settling, segment C)
//! and N = 10^5 (segment A). Each iteration advances 100 steps of the same simulation; the
//! throughput is particle-steps per second. Whole-run figures, side by side with LAMMPS and
//! LIGGGHTS: see docs/performance.md. Also the hard-sphere step on an elastic gas (`hard-gas`).

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion, Throughput};
use dem_core::{Scene, Simulation};
use std::time::Duration;

const STEPS: u64 = 100;

fn settle_scene(n: usize) -> Scene {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/settle.toml");
    let text = std::fs::read_to_string(path).expect("scenes/settle.toml");
    let text = match n {
        10_000 => text,
        // 100 x 100 x 10 lattice in a 120 mm x 120 mm box (the peers' 10^5 case)
        100_000 => text
            .replace("max = [0.048, 0.030, 0.012]", "max = [0.120, 0.120, 0.012]")
            .replace("origin = [0.048, 0.0, 0.0]", "origin = [0.120, 0.0, 0.0]")
            .replace("origin = [0.0, 0.030, 0.0]", "origin = [0.0, 0.120, 0.0]"),
        _ => unreachable!(),
    };
    let s = Scene::parse(&text, path, &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(s.particles.len(), n);
    s
}

fn bench(c: &mut Criterion) {
    let mut g = c.benchmark_group("settle");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8));
    for (n, segment, skip) in [(10_000usize, "A", 0u64), (10_000, "C", 35_000), (100_000, "A", 0)] {
        let scene = settle_scene(n);
        let mut sim = Simulation::new(&scene);
        sim.steps(skip + 1).unwrap();
        g.throughput(Throughput::Elements(n as u64 * STEPS));
        g.bench_function(BenchmarkId::new(format!("segment-{segment}"), n), |b| b.iter(|| sim.steps(STEPS).unwrap()));
    }
    g.finish();
}

/// The hard-sphere step (prediction, time-ordered impacts, drift) on an elastic periodic gas at
/// packing fraction 0.05 (the peers' gas scene's density), N = 10^4 and 10^5, dt = 1e-5 s.
fn hard_gas(c: &mut Criterion) {
    let mut g = c.benchmark_group("hard-gas");
    g.sample_size(10).warm_up_time(Duration::from_secs(1)).measurement_time(Duration::from_secs(8));
    for n in [10_000usize, 100_000] {
        let side = (n as f64 * std::f64::consts::PI * 1e-9 / 6.0 / 0.05).cbrt();
        let text = format!(
            "[simulation]\nintegrator = \"hard\"\ndt = 1e-5\nduration = 1.0\nseed = 2\n\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [{side}, {side}, {side}]\nperiodic = [true, true, true]\n\n\
             [[material]]\nname = \"glass\"\ndensity = 2500.0\nrestitution = 1.0\n\n[[particles]]\nmaterial = \"glass\"\nradius = 0.5e-3\n\
             random = {{ region = {{ box = {{ min = [0.0, 0.0, 0.0], max = [{side}, {side}, {side}] }} }}, count = {n} }}\nrandom-velocity = {{ speed = 1.732 }}\n"
        );
        let scene = Scene::parse(&text, "hard-gas", &[]).unwrap_or_else(|e| panic!("{e}"));
        let mut sim = Simulation::new(&scene);
        sim.steps(10).unwrap();
        g.throughput(Throughput::Elements(n as u64 * STEPS));
        g.bench_function(BenchmarkId::new("steps", n), |b| b.iter(|| sim.steps(STEPS).unwrap()));
    }
    g.finish();
}

criterion_group!(benches, bench, hard_gas);
criterion_main!(benches);
