//! Frictional contact with the floor.
//!
//! 1. A sphere sliding without spin at v0 on a floor with friction mu ends rolling at 5/7 v0 after
//!    t_s = 2 v0 / (7 mu g) (the friction force mu m g decelerates it at mu g while its torque
//!    spins it up at 5 mu g / (2 r)). Tolerance: 0.5% on the final speed (issue 2), 2% on t_s (the
//!    slip-to-stick transition is resolved only to the contact's oscillation and the step).
//! 2. Oblique impact in the sliding regime (Chung & Ooi 2011, test 6 regime): Coulomb friction over
//!    the whole contact changes the tangential speed by mu (1 + e) v_n and the spin by
//!    5 mu (1 + e) v_n / (2 r), turning the sphere the way the floor's friction pushes it.
//!    Tolerance 1% at e = 0.9; at lower e the dashpot's end-of-contact pull adds compressive
//!    impulse (see the assertion's comment), which the test bounds from the right side.
//! 3. Rolling resistance mu_r on a rolling sphere decelerates it at 5/7 mu_r g (torque mu_r r m g),
//!    within 1%.

use dem_core::V3;
use dem_suite::{material, sim, v};

const R: f64 = 1.0e-3;
const G: f64 = 9.81;

fn floor_scene(mat: &str, overflow: &str, x: V3, vel: V3, omega: V3, gravity: f64) -> String {
    format!(
        "[simulation]\nduration = 1.0\ngravity = [0.0, 0.0, {}]\nfriction-overflow = \"{overflow}\"\n\n{mat}\n[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\nangular-velocities = [{}]\n\n[[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n",
        -gravity,
        v(x),
        v(vel),
        v(omega)
    )
}

#[test]
fn sliding_sphere_ends_rolling_at_five_sevenths() {
    let mu = 0.3;
    let k = 1.0e4;
    let v0 = 0.1;
    for overflow in ["truncate", "reset"] {
        let mat = material("m", &format!("stiffness = {k}\nrestitution = 0.5\nfriction = {mu}"));
        let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
        let z0 = R - m * G / k; // resting overlap
        let mut s = sim(&floor_scene(&mat, overflow, V3::new(0.0, 0.0, z0), V3::new(v0, 0.0, 0.0), V3::zeros(), G));
        let t_s = 2.0 * v0 / (7.0 * mu * G);
        let mut t_stick = None;
        while s.time < 3.0 * t_s {
            s.step().unwrap();
            let p = &s.particles;
            let slip = p.vel[0][0] - p.omega[0][1] * R; // contact-point speed (rolling: v = w_y r)
            if t_stick.is_none() && slip.abs() < 1e-4 * v0 {
                t_stick = Some(s.time);
            }
        }
        let vf = s.particles.vel[0][0];
        let rel = (vf / v0 - 5.0 / 7.0).abs() / (5.0 / 7.0);
        println!("{overflow}: final speed {:.6} v0 (analytic 5/7 = {:.6}), rel err {rel:.2e}", vf / v0, 5.0 / 7.0);
        assert!(rel < 5e-3, "{overflow}: final speed {:.6} v0, analytic 5/7, rel err {rel:.2e}", vf / v0);
        let ts = t_stick.expect("the sphere never stopped slipping");
        let rel_t = (ts - t_s).abs() / t_s;
        println!("{overflow}: sliding time {ts:.5e} s (analytic {t_s:.5e}), rel err {rel_t:.2e}");
        if overflow == "truncate" {
            assert!(rel_t < 2e-2, "{overflow}: sliding time {ts:.5e} s, analytic {t_s:.5e}, rel err {rel_t:.2e}");
        } else {
            // Resetting the spring to zero drops the friction below mu F_N on the steps after each
            // overflow, so sliding lasts longer than the Coulomb value (measured: +5%).
            assert!(ts > t_s && rel_t < 0.1, "reset: sliding time {ts:.5e} s against the Coulomb {t_s:.5e} s");
        }
    }
}

#[test]
fn oblique_impact_sliding_regime_spin_and_tangential_speed() {
    for e in [0.9, 0.7, 0.5] {
        oblique(e);
    }
}

fn oblique(e: f64) {
    oblique_at(e, 0.1, 1.0, 0.2);
}

/// Chung & Ooi (2011) test 6, the gross-sliding branch: incidence angles from 2x to 10x the
/// sliding threshold tan(theta) = 7/2 mu (1 + e), at mu = 0.3, e = 0.9, 1% tolerance.
#[test]
fn oblique_impact_sweep_over_incidence_angles() {
    let (mu, e) = (0.3, 0.9);
    let threshold = 3.5 * mu * (1.0 + e);
    for factor in [2.0, 3.0, 5.0, 10.0] {
        let tan = factor * threshold;
        oblique_at(e, mu, 0.5 * tan / (1.0 + tan * tan).sqrt(), 0.5 / (1.0 + tan * tan).sqrt());
    }
}

fn oblique_at(e: f64, mu: f64, vt: f64, vn: f64) {
    let mat = material("m", &format!("stiffness = 1.0e4\nrestitution = {e}\nfriction = {mu}"));
    let mut s = sim(&floor_scene(&mat, "truncate", V3::new(0.0, 0.0, 1.01 * R), V3::new(vt, 0.0, -vn), V3::zeros(), 0.0));
    while !(s.particles.pos[0][2] > 1.01 * R && s.particles.vel[0][2] > 0.0) {
        s.step().unwrap();
    }
    let p = &s.particles;
    let want_vt = vt - mu * (1.0 + e) * vn;
    let want_w = 2.5 * mu * (1.0 + e) * vn / R;
    let rel_v = (p.vel[0][0] - want_vt).abs() / (vt - want_vt);
    let rel_w = (p.omega[0][1] - want_w).abs() / want_w;
    print!("e = {e}, mu = {mu}, tan(theta) = {:.3}: ", vt / vn);
    println!("tangential speed change: analytic {:.6e}, simulated {:.6e} (rel err {rel_v:.2e})", vt - want_vt, vt - p.vel[0][0]);
    println!("spin w_y: analytic {want_w:.6e}, simulated {:.6e} (rel err {rel_w:.2e})", p.omega[0][1]);
    assert!(p.omega[0][1] > 0.0, "the spin must turn the sphere the way the floor's friction pushes it");
    if e >= 0.9 {
        assert!(rel_v < 1e-2, "e = {e}: tangential speed change rel err {rel_v:.2e}");
        assert!(rel_w < 1e-2, "e = {e}: spin rel err {rel_w:.2e}");
    } else {
        // The unclipped dashpot pulls briefly at the end of the contact (physics.md), so the
        // compressive impulse P+ exceeds the net m (1 + e) v_n and friction mu P+ exceeds the
        // analytic value: by 1.1% at e = 0.7 and 3% at e = 0.5 (LAMMPS' and LIGGGHTS' model too).
        assert!(vt - p.vel[0][0] > vt - want_vt && rel_v < 5e-2, "e = {e}: tangential change rel err {rel_v:.2e}");
    }
    assert!(p.omega[0][0].abs() < 1e-12 && p.omega[0][2].abs() < 1e-12);
}

#[test]
fn rolling_resistance_decelerates_at_five_sevenths_mu_r_g() {
    let mu_r = 0.02;
    let k = 1.0e5;
    let v0 = 0.05;
    let mat = material("m", &format!("stiffness = {k}\nrestitution = 0.3\nfriction = 0.5\nrolling-friction = {mu_r}"));
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let z0 = R - m * G / k;
    let mut s = sim(&floor_scene(&mat, "truncate", V3::new(0.0, 0.0, z0), V3::new(v0, 0.0, 0.0), V3::new(0.0, v0 / z0, 0.0), G));
    // let the rolling spring load, then measure the deceleration over a window
    while s.time < 0.02 {
        s.step().unwrap();
    }
    let (t1, v1) = (s.time, s.particles.vel[0][0]);
    while s.time < 0.12 {
        s.step().unwrap();
    }
    let (t2, v2) = (s.time, s.particles.vel[0][0]);
    let decel = (v1 - v2) / (t2 - t1);
    let want = 5.0 / 7.0 * mu_r * G;
    let rel = (decel - want).abs() / want;
    println!("rolling deceleration: analytic {want:.6e} m/s^2, simulated {decel:.6e} (rel err {rel:.2e})");
    assert!(rel < 1e-2, "rolling deceleration: analytic {want:.6e}, simulated {decel:.6e}, rel err {rel:.2e}");
}
