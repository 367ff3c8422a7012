//! What a second thread adds on this machine: `cargo bench --bench cores`.
//!
//! Runs four loops on one thread alone and then on two threads at once (each its own copy of
//! the work) and prints the medians of five runs and each run's time of two at once over one
//! alone:
//! - a chain of dependent square roots (bound by latency: two cores, or two hardware threads of
//!   one core, both run it at full speed, ratio near 1);
//! - sixteen independent multiply-add chains (bound by the floating-point units' throughput);
//! - a load, multiply-add and store over an 8 kB and a 256 kB array (bound by the loads and
//!   stores; the arrays stay in the first- and second-level caches, which two separate cores do
//!   not share).
//!
//! On two separate cores every ratio is near 1. A ratio near 2 for the last three says the two
//! threads shared one core's units in that run: two hardware threads (SMT siblings) of one core,
//! whatever `lscpu` says under a hypervisor, which may also move a virtual machine's processors
//! between host cores from one moment to the next (so the ratios vary from run to run). Code
//! limited by latency gains nearly 2x from the second thread even then, code limited by
//! throughput little (docs/performance.md).

use dem_suite::median;
use std::hint::black_box;
use std::time::Instant;

fn chain(reps: usize) -> f64 {
    let mut s = 2.0f64;
    for k in 0..reps {
        s = (s * 1.000_000_1 + k as f64).sqrt();
    }
    s
}

fn throughput(reps: usize) -> f64 {
    let mut a = [0.0f64; 64];
    for (k, x) in a.iter_mut().enumerate() {
        *x = 1.0 + 0.01 * k as f64;
    }
    for _ in 0..reps {
        for x in a.iter_mut() {
            *x = *x * 0.999_999_9 + 1e-7;
        }
    }
    a.iter().sum()
}

fn stream(reps: usize) -> f64 {
    stream_over(1024, reps)
}

fn stream_l2(reps: usize) -> f64 {
    stream_over(32 * 1024, reps / 32)
}

fn stream_over(len: usize, reps: usize) -> f64 {
    let mut buf = vec![1.0f64; len];
    let mut s = 0.0;
    for r in 0..reps {
        for x in buf.iter_mut() {
            *x = *x * 0.999 + r as f64;
        }
        s += buf[r % len];
    }
    s
}

/// Seconds of `f` alone, and of two copies at once (the slower of the two).
fn alone_and_paired(f: fn(usize) -> f64, reps: usize) -> (f64, f64) {
    let t0 = Instant::now();
    black_box(f(reps));
    let one = t0.elapsed().as_secs_f64();
    let t0 = Instant::now();
    std::thread::scope(|s| {
        let other = s.spawn(move || black_box(f(reps)));
        black_box(f(reps));
        other.join().expect("the second thread ran");
    });
    (one, t0.elapsed().as_secs_f64())
}

/// A loop to time: its name, the loop (its argument the iterations) and the iterations.
type Loop = (&'static str, fn(usize) -> f64, usize);

fn main() {
    let cores = std::thread::available_parallelism().map_or(1, |n| n.get());
    println!("threads available: {cores}");
    let loops: [Loop; 4] = [
        ("dependent square roots (latency)", chain, 20_000_000),
        ("16 multiply-add chains (FP throughput)", throughput, 10_000_000),
        ("load-multiply-add-store, 8 kB (L1 loads and stores)", stream, 200_000),
        ("load-multiply-add-store, 256 kB (L2 loads and stores)", stream_l2, 200_000),
    ];
    for (name, f, reps) in loops {
        let runs: Vec<(f64, f64)> = (0..5).map(|_| alone_and_paired(f, reps)).collect();
        let one = median(&runs.iter().map(|r| r.0).collect::<Vec<_>>());
        let two = median(&runs.iter().map(|r| r.1).collect::<Vec<_>>());
        let each: Vec<String> = runs.iter().map(|r| format!("{:.2}", r.1 / r.0)).collect();
        println!("{name}: one thread {:.1} ms, two at once {:.1} ms (medians), ratio per run {}", one * 1e3, two * 1e3, each.join(" "));
    }
    println!("(ratio near 1: the second thread runs at full speed; near 2: the threads share the resource)");
}
