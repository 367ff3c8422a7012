//! Conservation laws.
//!
//! 1. An elastic (restitution 1), frictionless dense pile in a box under gravity conserves
//!    kinetic + potential + elastic energy to 1e-4 relative over 10^5 steps at the automatic dt
//!    (a touching lattice that compresses under its weight and keeps ringing: contacts persist)
//!    (leapfrog is symplectic; the windowed force at contact onset keeps the kick symmetric).
//! 2. A gravity-free, wall-free collision of two frictional, rolling- and twisting-resistant
//!    clusters conserves linear and angular momentum to round-off: every pair force acts equal and
//!    opposite, and the torques use moment arms l_p + l_n = |r_p - r_n| (physics.md).

use dem_core::V3;
use dem_suite::{elastic_pile, material, sim};

#[test]
fn elastic_pile_conserves_energy() {
    let text = elastic_pile("soft", 1.0);
    let mut s = sim(&text);
    let n = s.particles.len();
    assert_eq!(n, 343);
    let e0 = s.observe().total();
    let mut worst = 0.0f64;
    let mut contacts = 0;
    for k in 0..100 {
        s.steps(1000).unwrap();
        let o = s.observe();
        worst = worst.max((o.total() - e0).abs() / e0);
        if k == 99 {
            contacts = o.contacts;
        }
    }
    println!("343 spheres, 1e5 steps (dt = {:.3e} s): max |dE|/E = {worst:.3e}, {contacts} contacts at the end", s.dt);
    assert!(contacts > n as u64, "the pile should be dense at the end ({contacts} contacts)");
    assert!(worst < 1e-4, "energy drift {worst:.3e} exceeds 1e-4");
}

#[test]
fn cluster_collision_conserves_momentum() {
    cluster_collision([0.01, 0.006, 0.006], 40);
}

/// The same with 2,592 particles: pairs then reach across the pair pass's blocks of 1024 (their
/// forces are summed by the particle pass) and the particles are renumbered in Hilbert order.
#[test]
fn large_cluster_collision_conserves_momentum() {
    cluster_collision([0.02, 0.012, 0.012], 40);
}

/// Two lattice clusters of the given size (m) meet head on; `rounds` x 500 steps.
fn cluster_collision(size: [f64; 3], rounds: usize) {
    let mut text = format!(
        "[simulation]\ndt = \"auto\"\nduration = 1.0\nseed = 5\n\n{}\n",
        material(
            "m",
            "stiffness = 1.0e4\nrestitution = 0.4\nfriction = 0.6\nrolling-friction = 0.1\ntwisting-friction = 0.1\ntangential-damping = 0.3"
        )
    );
    let gap = 0.0002;
    for (lo, vx) in [(0.0, 0.4), (size[0] + gap, -0.3)] {
        text += &format!(
            "[[particles]]\nmaterial = \"m\"\nradius = {{ min = 0.5e-3, max = 0.6e-3 }}\n\
             lattice = {{ min = [{lo}, 0.0, 0.0], max = [{}, {}, {}], spacing = 1.21e-3 }}\n\
             velocity = [{vx}, 0.05, 0.0]\n",
            lo + size[0],
            size[1],
            size[2]
        );
    }
    let mut s = sim(&text);
    // give every particle a different spin so the torques matter
    for i in 0..s.particles.len() {
        let f = i as f64;
        s.particles.omega[i] = V3::new((f * 0.7).sin(), (f * 1.3).cos(), (f * 0.3).sin()) * 50.0;
    }
    let (p0, l0) = (s.linear_momentum(), s.angular_momentum());
    let p_scale = (0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm()).sum::<f64>();
    let l_scale = (0..s.particles.len())
        .map(|i| s.particles.mass[i] * s.particles.pos[i].norm() * s.particles.vel[i].norm() + s.particles.inertia[i] * s.particles.omega[i].norm())
        .sum::<f64>();
    let mut max_contacts = 0;
    for _ in 0..rounds {
        s.steps(500).unwrap();
        max_contacts = max_contacts.max(s.observe().contacts);
    }
    let dp = (s.linear_momentum() - p0).norm() / p_scale;
    let dl = (s.angular_momentum() - l0).norm() / l_scale;
    println!("{} particles, {max_contacts} contacts at most: |dP|/P = {dp:.2e}, |dL|/L = {dl:.2e}", s.particles.len());
    assert!(max_contacts > 50, "the clusters must collide");
    assert!(dp < 1e-12, "linear momentum changed by {dp:.2e} (relative)");
    assert!(dl < 1e-12, "angular momentum changed by {dl:.2e} (relative)");
}
