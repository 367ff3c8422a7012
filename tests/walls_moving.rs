//! Moving walls: the wall's velocity at the contact point enters the contact law.
//!
//! 1. Ball on a turntable (e.g. Weltner 1979; Ehrlich & Tuszynski 1995): a solid ball set down at
//!    rest on a disk spinning at Omega slips, then rolls without slipping on a circle that it
//!    travels at 2/7 Omega in the lab frame. Measured as the turning rate of the ball's velocity,
//!    within 1%. With strong rolling friction the ball co-rotates with the disk instead (rate
//!    Omega, within 1%).
//! 2. Vibrated plate: a particle resting on a plate oscillating as A sin(2 pi f t) stays on it while
//!    Gamma = A (2 pi f)^2 / g < 1 and leaves it above: checked at Gamma = 0.98 (never leaves) and
//!    1.02 (leaves), i.e. the threshold within 2%.

use dem_core::V3;
use dem_suite::{material, sim, v};

const R: f64 = 5.0e-3;
const G: f64 = 9.81;

fn mass() -> f64 {
    2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3)
}

/// Turning rate (rad/s) of the ball's horizontal velocity between t1 and t2.
fn turntable(omega: f64, rolling: f64) -> f64 {
    let k = 1.0e4;
    let z0 = R - mass() * G / k;
    let text = format!(
        "[simulation]\nduration = 10.0\ngravity = [0.0, 0.0, {}]\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\n\n\
         [[wall]]\ntype = \"disk\"\norient = [0.0, 0.0, 1.0]\nradius = 1.0\nangular-speed = {omega}\n",
        -G,
        material("m", &format!("stiffness = {k}\nrestitution = 0.3\nfriction = 0.5\nrolling-friction = {rolling}")),
        v(V3::new(0.1, 0.0, z0))
    );
    let mut s = sim(&text);
    let angle = |s: &dem_core::Simulation| s.particles.vel[0][1].atan2(s.particles.vel[0][0]);
    s.steps((1.0 / s.dt) as u64).unwrap(); // slip phase over
    let (t1, mut a1) = (s.time, angle(&s));
    let mut turned = 0.0;
    let chunk = (0.01 / s.dt) as u64;
    while s.time < 3.0 {
        s.steps(chunk).unwrap();
        let a = angle(&s);
        let mut d = a - a1;
        d -= std::f64::consts::TAU * (d / std::f64::consts::TAU).round();
        turned += d;
        a1 = a;
    }
    turned / (s.time - t1)
}

#[test]
fn ball_on_turntable_rolls_at_two_sevenths_omega() {
    let omega = 2.0;
    let rate = turntable(omega, 0.0);
    let want = 2.0 / 7.0 * omega;
    let rel = (rate - want).abs() / want;
    println!("turntable: orbit rate {rate:.6} rad/s, analytic 2/7 Omega = {want:.6} (rel err {rel:.2e})");
    assert!(rel < 1e-2, "turntable: orbit rate {rate:.6} rad/s, analytic {want:.6} (rel err {rel:.2e})");
}

#[test]
fn ball_on_turntable_with_strong_rolling_friction_corotates() {
    let omega = 2.0;
    let rate = turntable(omega, 0.5);
    let rel = (rate - omega).abs() / omega;
    println!("turntable with rolling friction: orbit rate {rate:.6} rad/s, disk {omega} (rel err {rel:.2e})");
    assert!(rel < 1e-2, "with rolling friction: orbit rate {rate:.6} rad/s, disk {omega} (rel err {rel:.2e})");
}

/// True if the particle loses contact with the plate after the start-up transient.
fn leaves_plate(gamma: f64) -> bool {
    let f = 20.0;
    let w = std::f64::consts::TAU * f;
    let amp = gamma * G / (w * w);
    let k = 1.0e4;
    let z0 = R - mass() * G / k;
    let text = format!(
        "[simulation]\nduration = 10.0\ngravity = [0.0, 0.0, {}]\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\noscillation-amplitude = {amp}\noscillation-frequency = {f}\n",
        -G,
        material("m", &format!("stiffness = {k}\nrestitution = 0.3")),
        v(V3::new(0.0, 0.0, z0)),
        v(V3::new(0.0, 0.0, amp * w)) // moving with the plate at t = 0
    );
    let mut s = sim(&text);
    s.steps((5.0 / f / s.dt) as u64).unwrap();
    let per_cycle = (1.0 / f / s.dt) as u64;
    for _ in 0..10 * 50 {
        s.steps(per_cycle / 50).unwrap();
        if s.observe().contacts == 0 {
            return true;
        }
    }
    false
}

#[test]
fn vibrated_plate_throws_the_particle_above_gamma_one() {
    let below = leaves_plate(0.98);
    let above = leaves_plate(1.02);
    println!("vibrated plate: leaves at Gamma = 0.98: {below}, at Gamma = 1.02: {above}");
    assert!(!below, "the particle left the plate at Gamma = 0.98");
    assert!(above, "the particle stayed on the plate at Gamma = 1.02");
}
