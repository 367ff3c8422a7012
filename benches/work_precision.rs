//! Work-precision: run time against error on problems with known answers, sweeping the accuracy
//! knob (the time step) of each integrator. Writes `docs/work-precision-<problem>.csv`; draw the
//! diagrams with `python3 scripts/plot_work_precision.py`. Run: `cargo bench --bench work_precision`.
//!
//! Problems:
//! - `restitution-hooke`, `restitution-hertz`: a sphere dropped on a plane at 0.5 m/s with
//!   eps_N = 0.5; error |e_achieved / e - 1|; soft spheres over dt = t_c / 10 .. t_c / 400, and
//!   the hard-sphere impact (exact by construction) on the same axes;
//! - `contact-duration-hooke`: the elastic contact duration against pi sqrt(mu / k);
//! - `sliding-rolling`: a sphere sliding without spin on a floor (mu = 0.3) ends rolling at 5/7 of
//!   its speed; error |<v_f> / v0 - 5/7| / (5/7), <v_f> averaged over 20 periods of the stuck
//!   contact's tangential oscillation (a one-instant value samples its phase);
//! - `gas-energy`: 1000 elastic frictionless spheres in a periodic box for 5 ms; error max |dE| / E,
//!   stiff soft spheres (Hooke, e = 1) against hard spheres;
//! - `impact-bed`: a projectile into a bed of touching spheres (the hybrid issue's mixed scene),
//!   soft against the hybrid with impulses and with `hybrid-substeps` ([`impact_bed`]);
//! - `packing-fraction`: a settled pile's packing fraction ([`packing_fraction`]).
//!
//! Wall time is the stepping only, the fastest of three runs (the machine is shared).

use dem_core::{Simulation, V3};
use dem_suite::{sim, v};
use std::fmt::Write as _;
use std::time::Instant;

const R: f64 = 1.0e-3;
const V0: f64 = 0.5;

struct Row {
    integrator: &'static str,
    knob: String,
    dt: f64,
    wall_s: f64,
    error: f64,
}

/// Fastest of three runs of `f`, which returns (stepping seconds, error, dt).
fn best(f: impl Fn() -> (f64, f64, f64)) -> (f64, f64, f64) {
    let mut out = f();
    for _ in 0..2 {
        let r = f();
        if r.0 < out.0 {
            out = r;
        }
    }
    out
}

fn drop_scene(integrator: &str, law: &str, e: f64, knob: &str) -> String {
    let gap = 0.05 * R;
    format!(
        "[simulation]\nintegrator = \"{integrator}\"\n{knob}\nduration = 1.0\n\n[[material]]\nname = \"m\"\ndensity = 2500.0\n{law}\nrestitution = {e}\n\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\ntype = \"plane\"\n",
        v(V3::new(0.0, 0.0, R + gap)),
        v(V3::new(0.0, 0.0, -V0))
    )
}

/// Steps until the sphere has touched the plane and left it; returns (seconds, rebound speed,
/// contact duration).
fn bounce(s: &mut Simulation) -> (f64, f64, f64) {
    let t0 = Instant::now();
    let (mut t_in, mut t_out) = (None, None);
    let mut prev = R - s.particles.pos[0][2];
    while t_out.is_none() && s.time < 0.1 {
        s.step().expect("step");
        let x = R - s.particles.pos[0][2];
        if prev <= 0.0 && x > 0.0 && t_in.is_none() {
            t_in = Some(s.time - s.dt * x / (x - prev));
        }
        if prev > 0.0 && x <= 0.0 && t_in.is_some() {
            t_out = Some(s.time - s.dt * x / (x - prev));
        }
        if s.is_hard() && s.particles.vel[0][2] > 0.0 {
            break;
        }
        prev = x;
    }
    let dur = match (t_in, t_out) {
        (Some(a), Some(b)) => b - a,
        _ => 0.0,
    };
    (t0.elapsed().as_secs_f64(), s.particles.vel[0][2], dur)
}

const FRACTIONS: [f64; 7] = [0.1, 0.05, 0.02, 0.01, 0.005, 0.0025, 0.00125];

fn restitution(law: &str) -> Vec<Row> {
    let e = 0.5;
    let mut rows = vec![];
    for f in FRACTIONS {
        let (wall_s, error, dt) = best(|| {
            let mut s = sim(&drop_scene("soft", law, e, &format!("dt = \"auto\"\ndt-fraction = {f}")));
            let (t, up, _) = bounce(&mut s);
            (t, ((up / V0) / e - 1.0).abs(), s.dt)
        });
        rows.push(Row { integrator: "soft", knob: format!("t_c/{:.0}", 1.0 / f), dt, wall_s, error });
    }
    let (wall_s, error, dt) = best(|| {
        let mut s = sim(&drop_scene("hard", "", e, "dt = 1e-5"));
        let (t, up, _) = bounce(&mut s);
        (t, ((up / V0) / e - 1.0).abs(), s.dt)
    });
    rows.push(Row { integrator: "hard", knob: "dt=1e-5".into(), dt, wall_s, error });
    rows
}

fn contact_duration() -> Vec<Row> {
    let k = 1.0e4;
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let exact = std::f64::consts::PI * (m / k).sqrt();
    FRACTIONS
        .iter()
        .map(|&f| {
            let (wall_s, error, dt) = best(|| {
                let mut s = sim(&drop_scene("soft", &format!("stiffness = {k}"), 1.0, &format!("dt = \"auto\"\ndt-fraction = {f}")));
                let (t, _, dur) = bounce(&mut s);
                (t, (dur / exact - 1.0).abs(), s.dt)
            });
            Row { integrator: "soft", knob: format!("t_c/{:.0}", 1.0 / f), dt, wall_s, error }
        })
        .collect()
}

fn sliding_rolling() -> Vec<Row> {
    let (mu, k, v0, g) = (0.3, 1.0e4, 0.1, 9.81);
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let z0 = R - m * g / k;
    let t_s = 2.0 * v0 / (7.0 * mu * g);
    // once stuck, the undamped tangential spring (k_t = 2/7 k on the effective mass 2/7 m) makes v
    // oscillate about 5/7 v0 with period 2 pi sqrt(m / k): average over 20 periods
    let period = std::f64::consts::TAU * (m / k).sqrt();
    FRACTIONS
        .iter()
        .map(|&f| {
            let (wall_s, error, dt) = best(|| {
                let text = format!(
                    "[simulation]\ndt = \"auto\"\ndt-fraction = {f}\nduration = 1.0\ngravity = [0.0, 0.0, -{g}]\n\n[[material]]\nname = \"m\"\ndensity = 2500.0\nstiffness = {k}\nrestitution = 0.5\nfriction = {mu}\n\n\
                     [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\ntype = \"plane\"\n",
                    v(V3::new(0.0, 0.0, z0)),
                    v(V3::new(v0, 0.0, 0.0))
                );
                let mut s = sim(&text);
                let t0 = Instant::now();
                s.steps((2.0 * t_s / s.dt).ceil() as u64).expect("steps");
                let window = (20.0 * period / s.dt).round() as u64;
                let mut sum = 0.0;
                for _ in 0..window {
                    s.step().expect("step");
                    sum += s.particles.vel[0][0];
                }
                let t = t0.elapsed().as_secs_f64();
                (t, (sum / window as f64 / v0 / (5.0 / 7.0) - 1.0).abs(), s.dt)
            });
            Row { integrator: "soft", knob: format!("t_c/{:.0}", 1.0 / f), dt, wall_s, error }
        })
        .collect()
}

fn gas_energy() -> Vec<Row> {
    let side = 0.015;
    let body = format!(
        "[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [{side}, {side}, {side}]\nperiodic = [true, true, true]\n\n\
         [[particles]]\nmaterial = \"m\"\nradius = 0.5e-3\nrandom = {{ region = {{ box = {{ min = [0.0, 0.0, 0.0], max = [{side}, {side}, {side}] }} }}, count = 1000 }}\n\
         random-velocity = {{ speed = 1.7 }}\n"
    );
    let duration = 5e-3;
    let run = |integrator: &str, knob: &str, law: &str| {
        best(|| {
            let text = format!(
                "[simulation]\nintegrator = \"{integrator}\"\n{knob}\nduration = {duration}\nseed = 3\n\n[[material]]\nname = \"m\"\ndensity = 2500.0\n{law}\nrestitution = 1.0\n\n{body}"
            );
            let mut s = sim(&text);
            let e0 = s.observe().total();
            let steps = (duration / s.dt).round() as u64;
            let chunk = (steps / 50).max(1);
            let (mut done, mut worst, mut t) = (0, 0.0f64, 0.0);
            while done < steps {
                let k = chunk.min(steps - done);
                let t0 = Instant::now();
                s.steps(k).expect("steps");
                t += t0.elapsed().as_secs_f64();
                done += k;
                worst = worst.max((s.observe().total() - e0).abs() / e0);
            }
            (t, worst, s.dt)
        })
    };
    let mut rows = vec![];
    for f in [0.1, 0.05, 0.02, 0.01, 0.005] {
        let (wall_s, error, dt) = run("soft", &format!("dt = \"auto\"\ndt-fraction = {f}"), "stiffness = 5.0e5");
        rows.push(Row { integrator: "soft", knob: format!("t_c/{:.0}", 1.0 / f), dt, wall_s, error });
    }
    for dt in [1e-5, 3e-5, 1e-4] {
        let (wall_s, error, dt) = run("hard", &format!("dt = {dt}"), "");
        rows.push(Row { integrator: "hard", knob: format!("dt={dt:e}"), dt, wall_s, error });
    }
    rows
}

/// A projectile into a bed (the mixed scene of the hybrid issue): 400 Hertz spheres (R = 1 mm,
/// E = 1e8 Pa, e = 0.5, mu = 0.3) poured at random into a 12 x 12 mm box and settled for 100 ms by
/// soft spheres, then hit from above at the centre by one more sphere at 10 m/s; error
/// |E_k(T) / E_k,ref(T) - 1|, the kinetic energy 1 ms after the first touch, against soft
/// spheres at t_c / 800 (t_c at the projectile's speed). Soft spheres take dt from the
/// projectile's speed; the hybrid from its threshold speed: as impulses (rows "hybrid") or, with
/// `hybrid-substeps = true` (rows "substep"), as soft contacts of a sub-stepped region when the
/// struck grain has other grains within the impact's reach.
fn impact_bed() -> Vec<Row> {
    let side = 12.0 * R;
    let walls = format!(
        "[[wall]]\ntype = \"plane\"\n\n[[wall]]\ntype = \"plane\"\norient = [1.0, 0.0, 0.0]\n\n[[wall]]\ntype = \"plane\"\norient = [0.0, 1.0, 0.0]\n\n\
         [[wall]]\ntype = \"plane\"\norigin = [{side}, 0.0, 0.0]\norient = [-1.0, 0.0, 0.0]\n\n[[wall]]\ntype = \"plane\"\norigin = [0.0, {side}, 0.0]\norient = [0.0, -1.0, 0.0]\n"
    );
    let mat = "[[material]]\nname = \"m\"\ndensity = 2500.0\nnormal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3\nrestitution = 0.5\nfriction = 0.3\n";
    let settle = format!(
        "[simulation]\nduration = 0.1\ngravity = [0.0, 0.0, -9.81]\nseed = 5\n\n{mat}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\nrandom = {{ region = {{ box = {{ min = [{R}, {R}, {R}], max = [{m}, {m}, 0.07] }} }}, count = 400 }}\n\n{walls}",
        m = side - R
    );
    let mut bed = sim(&settle);
    bed.steps((0.1 / bed.dt).round() as u64).expect("settle the bed");
    let top = bed.particles.pos.iter().map(|x| x[2]).fold(0.0, f64::max);
    let pos: Vec<String> = bed.particles.pos.iter().map(|x| v(*x)).collect();
    // the projectile meets the bed after 0.1 ms
    let (t_hit, duration) = (1e-4, 1e-3);
    let start = V3::new(0.5 * side, 0.5 * side, top + 2.0 * R + 10.0 * t_hit);
    let body = format!(
        "[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\n\n[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [[0.0, 0.0, -10.0]]\n\n{walls}",
        pos.join(", "),
        v(start)
    );
    let run = |integrator: &str, f: f64| {
        best(|| {
            let (integrator, sub) = match integrator {
                "substep" => ("hybrid", "hybrid-substeps = true\n"),
                other => (other, ""),
            };
            let text = format!(
                "[simulation]\nintegrator = \"{integrator}\"\n{sub}dt = \"auto\"\ndt-fraction = {f}\nduration = {}\ngravity = [0.0, 0.0, -9.81]\n\n{mat}\n{body}",
                t_hit + duration
            );
            let mut s = sim(&text);
            let steps = ((t_hit + duration) / s.dt).round() as u64;
            let t0 = Instant::now();
            s.steps(steps).expect("steps");
            let t = t0.elapsed().as_secs_f64();
            (t, s.observe().kinetic, s.dt)
        })
    };
    let (_, reference, _) = run("soft", 0.00125);
    soft_and_hybrid(&["soft", "hybrid", "substep"], &[0.1, 0.05, 0.02, 0.01, 0.005, 0.0025], |integrator, f| {
        let (wall_s, ke, dt) = run(integrator, f);
        (wall_s, (ke / reference - 1.0).abs(), dt)
    })
}

/// Rows of soft spheres and the hybrid over dt = t_c x each fraction; `run(integrator, fraction)`
/// gives (stepping seconds, error, dt).
fn soft_and_hybrid(integrators: &[&'static str], fractions: &[f64], run: impl Fn(&'static str, f64) -> (f64, f64, f64)) -> Vec<Row> {
    let mut rows = vec![];
    for &integrator in integrators {
        for &f in fractions {
            let (wall_s, error, dt) = run(integrator, f);
            rows.push(Row { integrator, knob: format!("t_c/{:.0}", 1.0 / f), dt, wall_s, error });
        }
    }
    rows
}

/// A settled pile's packing fraction (the work-precision issue's last problem): 1000 grains
/// (radii 0.9-1.1 mm, k_N = 1000 N/m, e = 0.5, mu_s = 0.5) on a jittered lattice in a 20 x 20 mm
/// box with periodic sides, settled for 0.25 s; the packing fraction of the slab 4-12 mm above the
/// floor. Error: |phi / phi_ref - 1| against soft spheres at t_c / 400. A random packing is
/// chaotic in its initial state, so below some dt the error is the scatter between packings, not
/// the integrator's (stated in docs/performance.md).
fn packing_fraction() -> Vec<Row> {
    let text = |integrator: &str, f: f64| {
        format!(
            "[simulation]\nintegrator = \"{integrator}\"\ndt = \"auto\"\ndt-fraction = {f}\nduration = 0.25\ngravity = [0.0, 0.0, -9.81]\nseed = 9\n\n\
             [domain]\nmin = [0.0, 0.0, -0.01]\nmax = [0.02, 0.02, 0.1]\nperiodic = [true, true, false]\n\n\
             [[material]]\nname = \"m\"\ndensity = 2500.0\nstiffness = 1000.0\nrestitution = 0.5\nfriction = 0.5\n\n\
             [[particles]]\nmaterial = \"m\"\nradius = {{ min = 0.9e-3, max = 1.1e-3 }}\n\
             lattice = {{ min = [0.0, 0.0, 0.0002], max = [0.02, 0.02, 0.03], spacing = 2.3e-3, jitter = 0.02 }}\n\
             random-velocity = {{ speed = 0.05 }}\n\n[[wall]]\ntype = \"plane\"\n"
        )
    };
    let phi = |s: &Simulation| {
        let (lo, hi) = (0.004, 0.012);
        let p = &s.particles;
        // the volume of each sphere inside the slab (spherical caps cut at lo and hi)
        let cap = |r: f64, h: f64| std::f64::consts::PI * h * h * (3.0 * r - h) / 3.0;
        let inside = |z: f64, r: f64| {
            let full = 4.0 / 3.0 * std::f64::consts::PI * r.powi(3);
            let below = if z + r <= lo {
                full
            } else if z - r >= lo {
                0.0
            } else {
                cap(r, lo - (z - r))
            };
            let above = if z - r >= hi {
                full
            } else if z + r <= hi {
                0.0
            } else {
                cap(r, z + r - hi)
            };
            (full - below - above).max(0.0)
        };
        let v: f64 = (0..p.len()).map(|i| inside(p.pos[i][2], p.radius[i])).sum();
        v / (0.02 * 0.02 * (hi - lo))
    };
    let run = |integrator: &str, f: f64| {
        best(|| {
            let mut s = sim(&text(integrator, f));
            let steps = (0.25 / s.dt).round() as u64;
            let t0 = Instant::now();
            s.steps(steps).expect("steps");
            (t0.elapsed().as_secs_f64(), phi(&s), s.dt)
        })
    };
    let (_, reference, _) = run("soft", 0.0025);
    soft_and_hybrid(&["soft", "hybrid"], &[0.1, 0.05, 0.02, 0.01, 0.005], |integrator, f| {
        let (wall_s, value, dt) = run(integrator, f);
        println!("packing-fraction {integrator} t_c/{:.0}: phi = {value:.4} (reference {reference:.4})", 1.0 / f);
        (wall_s, (value / reference - 1.0).abs(), dt)
    })
}

fn main() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let host = std::fs::read_to_string("/etc/hostname").unwrap_or_default().trim().to_string();
    let cores = std::thread::available_parallelism().map(|n| n.get()).unwrap_or(1);
    let date = std::process::Command::new("date")
        .arg("-u")
        .arg("+%Y-%m-%dT%H:%M:%SZ")
        .output()
        .map(|o| String::from_utf8_lossy(&o.stdout).trim().to_string())
        .unwrap_or_default();
    // `cargo bench --bench work_precision -- NAME` runs the problems whose name contains NAME
    let filter: Vec<String> = std::env::args().skip(1).filter(|a| !a.starts_with("--")).collect();
    let wanted = |name: &str| filter.is_empty() || filter.iter().any(|f| name.contains(f.as_str()));
    type Problem = (&'static str, &'static str, fn() -> Vec<Row>);
    let problems: Vec<Problem> = vec![
        ("restitution-hooke", "|e_achieved/e - 1|, sphere on plane, Hooke, e = 0.5", || restitution("stiffness = 1.0e4")),
        ("restitution-hertz", "|e_achieved/e - 1|, sphere on plane, Hertz, e = 0.5", || {
            restitution("normal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3")
        }),
        ("contact-duration-hooke", "|t_c/(pi sqrt(m/k)) - 1|, elastic sphere on plane", contact_duration),
        ("sliding-rolling", "|<v_f>/v0 / (5/7) - 1|, sliding sphere, mu = 0.3, <v_f> over 20 periods", sliding_rolling),
        ("gas-energy", "max |dE|/E over 5 ms, 1000 elastic spheres, periodic", gas_energy),
        ("impact-bed", "|E_k/E_k,ref - 1| 1 ms after a 10 m/s projectile hits a settled 400-sphere Hertz bed", impact_bed),
        ("packing-fraction", "|phi/phi_ref - 1|, slab of a 1000-grain pile settled 0.25 s, periodic sides", packing_fraction),
    ];
    for (name, what, run) in problems {
        if !wanted(name) {
            continue;
        }
        let rows = run();
        let mut csv = String::new();
        let _ = writeln!(csv, "# work precision: {name}: error = {what}");
        let _ = writeln!(csv, "# machine: {host}, {cores} cores; {date}; cargo bench --bench work_precision");
        let _ = writeln!(csv, "integrator,knob,dt_s,wall_s,error");
        for r in &rows {
            let _ = writeln!(csv, "{},{},{:e},{:e},{:e}", r.integrator, r.knob, r.dt, r.wall_s, r.error);
            println!("{name:24} {:5} {:>10} dt {:.3e} s  {:.3e} s  error {:.3e}", r.integrator, r.knob, r.dt, r.wall_s, r.error);
        }
        let path = root.join("docs").join(format!("work-precision-{name}.csv"));
        std::fs::write(&path, csv).expect("write csv");
    }
}
