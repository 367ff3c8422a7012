//! Self-gravity (`[self-gravity]`): the Barnes-Hut tree against direct summation, the potential
//! energy of a uniform sphere, a two-body circular orbit, momentum conservation, and a soft-sphere
//! cloud that collapses into a bound pile.

use dem_core::forces::self_gravity::{GravityConfig, Method, SelfGravity};
use dem_core::rng::Rng;
use dem_core::V3;
use dem_suite::{sim, uniform_ball};

fn forces(method: Method, theta: f64, pos: &[V3], mass: &[f64]) -> (Vec<V3>, f64) {
    let mut g = SelfGravity::new(GravityConfig { g: 1.0, theta, softening: 0.0, method });
    let mut f = vec![V3::zeros(); pos.len()];
    g.add_forces(pos, mass, &vec![false; pos.len()], &mut f);
    let e = g.energy(mass);
    (f, e)
}

fn quantile(v: &mut [f64], q: f64) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// Relative force error |F_tree - F_direct| / |F_direct| over 4000 particles of a uniform ball
/// with masses varying by 10x. Bounds: a quadrupole tree with the Salmon-Warren opening test
/// errs by about theta^4 / 100 in the median (Barnes & Hut 1989; PKDGRAV's quadrupole trees);
/// the bounds below are that estimate rounded up (median) and 20x it (99th percentile, the
/// cells accepted at the edge of the criterion).
#[test]
fn tree_matches_direct_summation() {
    let pos = uniform_ball(4000, 11);
    let mut rng = Rng::new(12);
    let mass: Vec<f64> = (0..pos.len()).map(|_| rng.range(0.1, 1.0)).collect();
    let (direct, e_direct) = forces(Method::Direct, 0.5, &pos, &mass);
    let net = direct.iter().fold(V3::zeros(), |a, f| a + f).norm() / direct.iter().map(|f| f.norm()).sum::<f64>();
    assert!(net < 1e-13, "direct summation must conserve momentum to round-off ({net:.1e})");
    for (theta, med_bound, p99_bound) in [(0.3, 1e-4, 2e-3), (0.5, 1e-3, 2e-2), (0.7, 3e-3, 6e-2)] {
        let (tree, e_tree) = forces(Method::Tree, theta, &pos, &mass);
        let mut err: Vec<f64> = tree.iter().zip(&direct).map(|(t, d)| (t - d).norm() / d.norm()).collect();
        let (med, p99) = (quantile(&mut err, 0.5), quantile(&mut err, 0.99));
        let de = ((e_tree - e_direct) / e_direct).abs();
        // tree forces are not pairwise opposite: the net force (zero for direct summation) is
        // the momentum the tree injects per unit time, bounded by the force error
        let net = tree.iter().fold(V3::zeros(), |a, f| a + f).norm() / tree.iter().map(|f| f.norm()).sum::<f64>();
        println!("theta = {theta}: median relative force error {med:.2e}, 99th percentile {p99:.2e}, potential energy error {de:.2e}, net force / sum |F| {net:.1e}");
        assert!(net < med_bound, "theta = {theta}: net force {net:.1e} of the force scale (momentum not conserved to the force error)");
        assert!(med < med_bound, "theta = {theta}: median error {med:.2e} above {med_bound:e}");
        assert!(p99 < p99_bound, "theta = {theta}: 99th-percentile error {p99:.2e} above {p99_bound:e}");
        assert!(de < med_bound, "theta = {theta}: potential energy error {de:.2e} above {med_bound:e}");
    }
}

/// N = 4000 equal spheres placed at random in a ball of radius R (the scene's sphere region): the
/// potential energy is -3/5 G M^2 / R (1 - 1/N) for random points (the expected 1/r of two
/// uniform points in a ball is 6 / (5R)), within 1% (the sample's fluctuation is ~0.3%).
#[test]
fn uniform_sphere_potential_energy() {
    let (n, r_ball, rho, r) = (4000usize, 1.0, 1000.0, 0.01);
    let text = format!(
        "[simulation]\ndt = 1e-4\nduration = 1.0\nseed = 7\n[self-gravity]\nG = 1.0\ntheta = 0.5\n\
         [[material]]\nname = \"m\"\ndensity = {rho}\nstiffness = 1e3\nrestitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = {r}\nrandom = {{ region = {{ sphere = {{ center = [0.0, 0.0, 0.0], radius = {} }} }}, count = {n} }}\n",
        r_ball + r
    );
    let s = sim(&text);
    assert_eq!(s.particles.len(), n);
    let m_tot: f64 = s.particles.mass.iter().sum();
    let expect = -0.6 * m_tot * m_tot / r_ball * (1.0 - 1.0 / n as f64);
    let u = s.observe().potential;
    let rel = (u - expect) / expect;
    println!("uniform sphere of {n}: U = {u:.6e} J, -3/5 G M^2/R (1 - 1/N) = {expect:.6e} J, relative difference {rel:.2e}");
    assert!(rel.abs() < 0.01, "potential energy off by {rel:.2e} (limit 1%)");
}

fn binary(integrator: &str, method: &str) -> String {
    // two unit masses a = 1 apart in G = 1 units: omega^2 = G (m1 + m2) / a^3 = 2
    let r = 0.01;
    let rho = 1.0 / (4.0 / 3.0 * std::f64::consts::PI * r * r * r);
    let v = 0.5 * 2f64.sqrt();
    format!(
        "[simulation]\nintegrator = \"{integrator}\"\ndt = 7.0e-4\nduration = 500.0\n[self-gravity]\nG = 1.0\nmethod = \"{method}\"\n\
         [[material]]\nname = \"m\"\ndensity = {rho:e}\nstiffness = 1e3\nrestitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = {r}\npositions = [[0.5, 0.0, 0.0], [-0.5, 0.0, 0.0]]\nvelocities = [[0.0, {v:e}, 0.0], [0.0, {:e}, 0.0]]\n",
        -v
    )
}

/// Two unit masses on a circular orbit (G = 1, a = 1, period 2 pi / sqrt 2): after 100 orbits at
/// omega dt = 1e-3 the separation has stayed within 1e-6 of a (leapfrog's radius error on a
/// circular orbit is of order (omega dt)^2 / 10), with the soft-sphere leapfrog and with the
/// hard-sphere integrator's kick-drift-kick.
#[test]
fn circular_orbit_keeps_its_radius() {
    for integrator in ["soft", "hard"] {
        let mut s = sim(&binary(integrator, "tree"));
        let period = std::f64::consts::TAU / 2f64.sqrt();
        let steps = (100.0 * period / s.dt).ceil() as u64;
        let mut worst = 0.0f64;
        let p0 = s.linear_momentum();
        for _ in 0..steps / 50 {
            s.steps(50).unwrap();
            let d = (s.particles.pos[0] - s.particles.pos[1]).norm();
            worst = worst.max((d - 1.0).abs());
        }
        let dp = (s.linear_momentum() - p0).norm();
        println!("{integrator}: {steps} steps over 100 orbits, max |r - a| / a = {worst:.2e}, momentum change {dp:.1e}");
        assert!(worst < 1e-6, "{integrator}: separation strayed by {worst:.2e} (limit 1e-6)");
        assert!(dp < 1e-12, "{integrator}: momentum changed by {dp:.1e}");
    }
}

/// A soft-sphere cloud of 300 inelastic, frictional spheres at rest collapses under its own
/// gravity into a bound pile: most of the energy is dissipated, the kinetic energy ends small
/// against the binding energy, and the total momentum stays at zero (direct summation: pair forces
/// are equal and opposite, to round-off; 1e-10 of the momentum scale sum m |v|).
#[test]
fn cloud_collapses_into_a_bound_pile() {
    let text = "[simulation]\ndt = \"auto\"\nduration = 1.0\nseed = 3\n[self-gravity]\nG = 1.0\nmethod = \"direct\"\n\
         [[material]]\nname = \"m\"\ndensity = 100.0\nstiffness = 1e4\nrestitution = 0.3\nfriction = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = 0.05\nrandom = { region = { sphere = { center = [0.0, 0.0, 0.0], radius = 1.0 } }, count = 300 }\n";
    let mut s = sim(text);
    let e0 = s.observe();
    // free-fall time of the cloud: sqrt(3 pi / (32 G rho_cloud))
    let m_tot: f64 = s.particles.mass.iter().sum();
    let t_ff = (3.0 * std::f64::consts::PI / (32.0 * m_tot / (4.0 / 3.0 * std::f64::consts::PI))).sqrt();
    let steps = (6.0 * t_ff / s.dt).ceil() as u64;
    let mut p_scale = 0.0f64;
    for _ in 0..100 {
        s.steps(steps / 100).unwrap();
        p_scale = p_scale.max((0..s.particles.len()).map(|i| s.particles.mass[i] * s.particles.vel[i].norm()).sum());
    }
    let o = s.observe();
    let p = s.linear_momentum().norm();
    let com = (0..s.particles.len()).fold(V3::zeros(), |a, i| a + s.particles.pos[i] * s.particles.mass[i]) / m_tot;
    let r_max = s.particles.pos.iter().map(|x| (x - com).norm()).fold(0.0, f64::max);
    println!(
        "collapse over {:.2} s ({steps} steps): U {:.3e} -> {:.3e} J, kinetic {:.3e} J, {} contacts, radius 1.0 -> {r_max:.3} m, |p| = {p:.1e} (scale {p_scale:.1e})",
        6.0 * t_ff, e0.potential, o.potential, o.kinetic, o.contacts
    );
    assert!(o.potential < 1.5 * e0.potential, "the pile should be more bound than the cloud");
    assert!(o.kinetic < 0.05 * o.potential.abs(), "kinetic energy {:.3e} is not small against the binding energy", o.kinetic);
    assert!(o.contacts as usize > s.particles.len(), "a collapsed pile has more contacts than particles");
    assert!(p < 1e-10 * p_scale, "momentum {p:.1e} not conserved");
}
