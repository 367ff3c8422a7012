//! Normal impact of a sphere on a plane and of two spheres (Chung & Ooi 2011, tests 1-2).
//!
//! Analytic results:
//! - Hooke with C_N = 2 zeta sqrt(k mu): restitution exactly eps_N; elastic contact lasts
//!   t_c = pi sqrt(mu/k), peak overlap v sqrt(mu/k), peak force k x_max.
//! - Hertz (Johnson 1985): x_max = (15 mu v^2 / (16 E* sqrt(R*)))^(2/5),
//!   F_max = 4/3 E* sqrt(R*) x_max^(3/2), t_c = 2.9432 x_max / v; restitution from the
//!   calibrated Tsuji-type damping.
//!
//! Tolerances (from the foundation issue): restitution within 0.5% (Hooke) and 1% (Hertz) at the
//! automatic dt; elastic t_c, x_max, F_max within 1%.

use dem_core::V3;
use dem_suite::{material, sim, v};

const R: f64 = 1.0e-3;
const V0: f64 = 0.5;

fn hooke(e: f64) -> String {
    material("m", &format!("normal = \"hooke\"\nstiffness = 1.0e4\nrestitution = {e}"))
}
fn hertz(e: f64) -> String {
    material("m", &format!("normal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3\nrestitution = {e}"))
}

struct Impact {
    restitution: f64,
    duration: f64,
    max_overlap: f64,
    max_force: f64,
}

/// Runs one impact; `wall` = sphere on plane, else two equal spheres head-on.
fn impact(mat: &str, wall: bool, dt_fraction: Option<f64>) -> Impact {
    let gap = 0.05 * R;
    let body = if wall {
        format!(
            "[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n",
            v(V3::new(0.0, 0.0, R + gap)),
            v(V3::new(0.0, 0.0, -V0))
        )
    } else {
        format!(
            "[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}, {}]\nvelocities = [{}, {}]\n",
            v(V3::new(-R - gap / 2.0, 0.0, 0.0)),
            v(V3::new(R + gap / 2.0, 0.0, 0.0)),
            v(V3::new(V0 / 2.0, 0.0, 0.0)),
            v(V3::new(-V0 / 2.0, 0.0, 0.0))
        )
    };
    let fraction = dt_fraction.map(|f| format!("dt-fraction = {f}\n")).unwrap_or_default();
    let text = format!("[simulation]\ndt = \"auto\"\n{fraction}duration = 1.0\n\n{mat}\n{body}");
    let mut s = sim(&text);
    let overlap = |s: &dem_core::Simulation| {
        let p = &s.particles;
        if wall {
            R - p.pos[0][2]
        } else {
            2.0 * R - (p.pos[1] - p.pos[0]).norm()
        }
    };
    let (mut t_in, mut t_out) = (None, None);
    let (mut max_x, mut max_f) = (0.0f64, 0.0f64);
    let mut prev = overlap(&s);
    for _ in 0..10_000_000 {
        s.step().unwrap();
        let x = overlap(&s);
        let t = s.time;
        if prev <= 0.0 && x > 0.0 && t_in.is_none() {
            t_in = Some(t - s.dt * x / (x - prev));
        }
        if prev > 0.0 && x <= 0.0 && t_in.is_some() {
            t_out = Some(t - s.dt * x / (x - prev));
            break;
        }
        max_x = max_x.max(x);
        max_f = max_f.max(s.particles.force[0].norm());
        prev = x;
    }
    let rebound = if wall { s.particles.vel[0][2] } else { s.particles.vel[1][0] - s.particles.vel[0][0] };
    Impact { restitution: rebound / V0, duration: t_out.unwrap() - t_in.unwrap(), max_overlap: max_x, max_force: max_f }
}

fn mass() -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

#[test]
fn hooke_restitution_sphere_plane_and_sphere_sphere() {
    for wall in [true, false] {
        for e in [0.1, 0.3, 0.5, 0.7, 0.9, 1.0] {
            let got = impact(&hooke(e), wall, None).restitution;
            let rel = (got - e).abs() / e;
            println!("hooke wall={wall} eps requested {e}, achieved {got:.5} (rel err {rel:.2e})");
            assert!(rel < 5e-3, "hooke wall={wall}: eps requested {e}, achieved {got:.5} (rel err {rel:.2e})");
        }
    }
}

#[test]
fn hertz_restitution_sphere_plane_and_sphere_sphere() {
    for wall in [true, false] {
        for e in [0.1, 0.3, 0.5, 0.7, 0.9, 1.0] {
            let got = impact(&hertz(e), wall, None).restitution;
            let rel = (got - e).abs() / e;
            println!("hertz wall={wall} eps requested {e}, achieved {got:.5} (rel err {rel:.2e})");
            assert!(rel < 1e-2, "hertz wall={wall}: eps requested {e}, achieved {got:.5} (rel err {rel:.2e})");
        }
    }
}

#[test]
fn hooke_elastic_duration_overlap_force() {
    let k = 1.0e4;
    for wall in [true, false] {
        let mu = if wall { mass() } else { mass() / 2.0 };
        let got = impact(&hooke(1.0), wall, Some(0.001));
        let t_c = std::f64::consts::PI * (mu / k).sqrt();
        let x_max = V0 * (mu / k).sqrt();
        for (what, a, b) in [("t_c", got.duration, t_c), ("x_max", got.max_overlap, x_max), ("F_max", got.max_force, k * x_max)] {
            let rel = (a - b).abs() / b;
            println!("hooke wall={wall} {what}: analytic {b:.6e}, simulated {a:.6e} (rel err {rel:.2e})");
            assert!(rel < 1e-2, "hooke wall={wall} {what}: analytic {b:.6e}, simulated {a:.6e} (rel err {rel:.2e})");
        }
    }
}

#[test]
fn hertz_elastic_duration_overlap_force() {
    let (young, nu) = (1.0e8, 0.3);
    let e_star = young / (2.0 * (1.0 - nu * nu)); // the particle's material on both sides
    for wall in [true, false] {
        let (mu, r_eff) = if wall { (mass(), R) } else { (mass() / 2.0, R / 2.0) };
        let got = impact(&hertz(1.0), wall, Some(0.001));
        let x_max = (15.0 * mu * V0 * V0 / (16.0 * e_star * r_eff.sqrt())).powf(0.4);
        let f_max = 4.0 / 3.0 * e_star * r_eff.sqrt() * x_max.powf(1.5);
        let t_c = 2.9432 * x_max / V0;
        for (what, a, b) in [("t_c", got.duration, t_c), ("x_max", got.max_overlap, x_max), ("F_max", got.max_force, f_max)] {
            let rel = (a - b).abs() / b;
            println!("hertz wall={wall} {what}: analytic {b:.6e}, simulated {a:.6e} (rel err {rel:.2e})");
            assert!(rel < 1e-2, "hertz wall={wall} {what}: analytic {b:.6e}, simulated {a:.6e} (rel err {rel:.2e})");
        }
    }
}
