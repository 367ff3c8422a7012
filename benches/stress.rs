//! Long-run stability: 10^6 steps of the elastic, frictionless 343-sphere pile of
//! tests/conservation.rs (a touching lattice in a box under gravity that compresses under its
//! weight and keeps ringing), under the soft and the hybrid integrators at the automatic dt.
//! Prints the largest relative energy error |E - E0| / E0 within each decade of steps (10^3 ..
//! 10^6): a symplectic integrator keeps it bounded, a drifting one shows it growing with the
//! step count. Run: `cargo bench --bench stress [-- STEPS]` (default 10^6).

use dem_suite::{elastic_pile, sim};
use std::time::Instant;

fn main() {
    let steps: u64 = std::env::args().skip(1).find_map(|a| a.parse().ok()).unwrap_or(1_000_000);
    for integrator in ["soft", "hybrid"] {
        let mut s = sim(&elastic_pile(integrator, 100.0));
        let e0 = s.observe().total();
        let t0 = Instant::now();
        let (mut done, mut decade, mut worst) = (0u64, 1000u64, 0.0f64);
        let mut line = format!("{integrator:6} dt {:.3e} s:", s.dt);
        while done < steps {
            s.steps(1000).expect("steps");
            done += 1000;
            worst = worst.max((s.observe().total() - e0).abs() / e0);
            if done >= decade || done >= steps {
                line += &format!("  <= {done:.0e} steps {worst:.2e}");
                decade *= 10;
            }
        }
        let hc = s.hard_counts().map_or(String::new(), |h| format!(", {} impulses", h.pair + h.wall));
        println!("{line}  ({:.1} s{hc})", t0.elapsed().as_secs_f64());
    }
}
