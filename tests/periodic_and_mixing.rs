//! Periodic boundaries and material mixing.
//!
//! 1. Two spheres colliding head-on across a periodic boundary rebound with the requested
//!    restitution (0.5% tolerance, as for the normal-impact tests): the contact sees the
//!    minimum-image separation.
//! 2. An elastic, frictionless gas in a fully periodic box conserves energy (1e-6 relative over
//!    2*10^4 steps) and momentum (round-off), and every particle stays inside the box.
//! 3. Mixed materials: a pair's restitution is the arithmetic mean of the two materials', unless
//!    a `[[pair]]` block overrides it (0.5% tolerance).

use dem_core::V3;
use dem_suite::{material, run_through_contact, sim, v};

const R: f64 = 0.5e-3;

fn head_on(materials: &str, a: &str, b: &str, periodic: bool) -> f64 {
    let l = 0.01;
    let (x1, x2) = if periodic { (l - 1.05 * R, 1.05 * R) } else { (0.005 - 1.05 * R, 0.005 + 1.05 * R) };
    let (v1, v2) = (V3::new(0.25, 0.0, 0.0), V3::new(-0.25, 0.0, 0.0)); // towards each other (across the boundary if periodic)
    let domain =
        if periodic { format!("[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [{l}, {l}, {l}]\nperiodic = [true, true, true]\n") } else { String::new() };
    let text = format!(
        "[simulation]\nduration = 1.0\n{domain}\n{materials}\n\
         [[particles]]\nmaterial = \"{a}\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\
         [[particles]]\nmaterial = \"{b}\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n",
        v(V3::new(x1, 0.005, 0.005)),
        v(v1),
        v(V3::new(x2, 0.005, 0.005)),
        v(v2)
    );
    let mut s = sim(&text);
    let touched = run_through_contact(&mut s, 200_000);
    assert!(touched, "the spheres never met");
    let p = &s.particles;
    (p.vel[1][0] - p.vel[0][0]) / 0.5
}

#[test]
fn collision_across_the_periodic_boundary() {
    let m = material("m", "stiffness = 2000.0\nrestitution = 0.7");
    let e = head_on(&m, "m", "m", true);
    let rel = (e - 0.7).abs() / 0.7;
    println!("across the boundary: eps requested 0.7, achieved {e:.5} (rel err {rel:.2e})");
    assert!(rel < 5e-3, "across the boundary: eps requested 0.7, achieved {e:.5}");
}

#[test]
fn periodic_elastic_gas_conserves_energy_and_stays_in_the_box() {
    let l = 0.012;
    let text = format!(
        "[simulation]\nduration = 1.0\nseed = 9\n[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [{l}, {l}, {l}]\nperiodic = [true, true, true]\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {{ min = 0.4e-3, max = 0.6e-3 }}\nrandom = {{ region = {{ box = {{ min = [0.0, 0.0, 0.0], max = [{l}, {l}, {l}] }} }}, count = 800 }}\n",
        material("m", "stiffness = 2000.0\nrestitution = 1.0")
    );
    let mut s = sim(&text);
    for i in 0..s.particles.len() {
        let f = i as f64;
        s.particles.vel[i] = V3::new((f * 1.7).sin(), (f * 2.3).cos(), (f * 0.9).sin() * (f * 0.4).cos()) * 0.3;
    }
    let (e0, p0) = (s.observe().total(), s.linear_momentum());
    let mut collisions = 0u64;
    for _ in 0..40 {
        s.steps(500).unwrap();
        collisions += s.observe().contacts;
    }
    let de = (s.observe().total() - e0).abs() / e0;
    let dp = (s.linear_momentum() - p0).norm();
    let p_scale: f64 = (0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm()).sum();
    println!("periodic gas: |dE|/E = {de:.2e}, |dP|/P = {:.2e}, {collisions} contacts sampled", dp / p_scale);
    assert!(collisions > 20, "the gas must collide");
    assert!(de < 1e-6, "energy drift {de:.2e}");
    assert!(dp / p_scale < 1e-12, "momentum drift {:.2e}", dp / p_scale);
    assert!(s.particles.pos.iter().all(|x| x.iter().all(|&c| (0.0..l).contains(&c))), "a particle left the box");
}

#[test]
fn mixed_materials_use_the_mean_unless_a_pair_overrides() {
    let a = material("a", "stiffness = 2000.0\nrestitution = 0.9");
    let b = material("b", "stiffness = 2000.0\nrestitution = 0.3");
    let mean = head_on(&format!("{a}\n{b}"), "a", "b", false);
    let pair = "[[pair]]\nmaterials = [\"a\", \"b\"]\nrestitution = 0.5\n";
    let over = head_on(&format!("{a}\n{b}\n{pair}"), "a", "b", false);
    let same = head_on(&format!("{a}\n{b}\n{pair}"), "a", "a", false);
    for (what, got, want) in [("mean", mean, 0.6), ("override", over, 0.5), ("a-a", same, 0.9)] {
        let rel = (got - want).abs() / want;
        println!("{what}: eps requested {want}, achieved {got:.5} (rel err {rel:.2e})");
        assert!(rel < 5e-3, "{what}: eps requested {want}, achieved {got:.5} (rel err {rel:.2e})");
    }
}
