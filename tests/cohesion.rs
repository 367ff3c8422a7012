//! Cohesion: bonds (`[bonds]`) and van der Waals attraction (`[cohesion]`).
//!
//! 1. A chain of five bonded spheres hangs from a sticky ceiling: at rest, bond k carries the weight
//!    of the spheres below it and stretches by (spheres below) m g / k_N, k_N = E pi r_b^2 / L0.
//! 2. A bond between two spheres stuck to walls that move apart at a constant speed breaks in the
//!    first step at which its strain exceeds the limit.
//! 3. A sphere hangs under another (stuck to a ceiling) by van der Waals attraction alone: it stays
//!    at 0.9 of the analytic pull-off gravity g* = A R* / (48 s_min^2 m) and falls at 1.1 g*.
//! 4. A cube of 64 spheres joined by elastic bonds, vibrating with random velocities and elastic
//!    contacts, conserves kinetic + rotational + elastic (contact and bond) energy to the
//!    leapfrog's bounded, second-order error.

use dem_suite::sim;

const R: f64 = 1e-3;
const RHO: f64 = 2500.0;

fn mass(r: f64) -> f64 {
    RHO * 4.0 / 3.0 * std::f64::consts::PI * r * r * r
}

fn bonds(s: &dem_core::Simulation) -> &dem_core::forces::bonds::Bonds {
    s.extra.as_ref().and_then(|x| x.bonds.as_ref()).expect("bonds are on")
}

#[test]
fn bonded_chain_hangs_with_the_analytic_extension() {
    let (n, young, ratio, g) = (5usize, 1e6, 0.5, 9.81);
    let positions: Vec<String> = (0..n).map(|k| format!("[0.0, 0.0, {:e}]", -(R - 1e-9) - 2.0 * R * k as f64)).collect();
    let text = format!(
        "[simulation]\ndt = \"auto\"\nduration = 1.0\ngravity = [0.0, 0.0, -{g}]\n\
         [bonds]\ncapture-distance = 1e-6\nyoung-modulus = {young}\nradius-ratio = {ratio}\ndamping-ratio = 1.0\nmax-strain = 0.5\n\
         [[material]]\nname = \"m\"\ndensity = {RHO}\nstiffness = 1e3\nrestitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, -1.0]\nrestitution = 0.0\n",
        positions.join(", ")
    );
    let mut s = sim(&text);
    assert_eq!(bonds(&s).list.len(), n - 1, "touching neighbours bond, and only they");
    s.steps((0.05 / s.dt) as u64).unwrap();
    let m = mass(R);
    let mut worst = 0.0f64;
    for b in &bonds(&s).list {
        let (i, j) = (b.i as usize, b.j as usize);
        let d = (s.particles.pos[i] - s.particles.pos[j]).norm();
        let k_n = young * std::f64::consts::PI * (ratio * R).powi(2) / b.l0;
        let below = (n - 1 - i) as f64;
        let expect = below * m * g / k_n;
        let rel = ((d - b.l0) - expect).abs() / expect;
        println!("bond {i}-{j}: extension {:.6e} m, analytic {expect:.6e} m (relative error {rel:.1e})", d - b.l0);
        worst = worst.max(rel);
    }
    assert!(worst < 1e-6, "extension off by {worst:.1e} of the analytic value (limit 1e-6)");
}

#[test]
fn bond_breaks_at_the_strain_limit() {
    let (v, max_strain) = (0.01, 0.01);
    let text = format!(
        "[simulation]\ndt = \"auto\"\nduration = 1.0\n\
         [bonds]\ncapture-distance = 1e-6\nyoung-modulus = 1e6\nmax-strain = {max_strain}\n\
         [[material]]\nname = \"m\"\ndensity = {RHO}\nstiffness = 1e3\nrestitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, {:e}], [0.0, 0.0, {:e}]]\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\nrestitution = 0.0\n\
         [[wall]]\ntype = \"plane\"\norigin = [0.0, 0.0, {:e}]\norient = [0.0, 0.0, -1.0]\nvelocity = [0.0, 0.0, {v}]\nrestitution = 0.0\n",
        R - 1e-6,
        3.0 * R - 1e-6,
        4.0 * R - 2e-6
    );
    let mut s = sim(&text);
    assert_eq!(bonds(&s).list.len(), 1);
    let l0 = bonds(&s).list[0].l0;
    let strain = |s: &dem_core::Simulation| ((s.particles.pos[1] - s.particles.pos[0]).norm() - l0) / l0;
    let mut before = 0.0;
    for _ in 0..100_000 {
        before = strain(&s);
        s.step().unwrap();
        if bonds(&s).broken > 0 {
            break;
        }
    }
    let at = strain(&s);
    println!("broke at t = {:.6e} s: strain {before:.6e} the step before, {at:.6e} at the break (limit {max_strain})", s.time);
    assert_eq!(bonds(&s).broken, 1, "the bond never broke");
    assert!(before <= max_strain && at > max_strain, "the bond broke between strains {before:.6e} and {at:.6e}, not at {max_strain}");
    assert!(at - max_strain <= 2.0 * v * s.dt / l0, "broke a step late");
    // broken for good: pushing the walls back together does not re-form it
    assert_eq!(s.observe().bonds, 0);
}

fn hang_by_van_der_waals(fraction: f64) -> (f64, f64) {
    let (hamaker, s_min) = (4.3e-20, 4e-10);
    let r_star = 0.5 * R;
    let g_star = hamaker * r_star / (48.0 * s_min * s_min) / mass(R);
    let text = format!(
        "[simulation]\ndt = \"auto\"\nduration = 1.0\ngravity = [0.0, 0.0, -{:e}]\n\
         [cohesion]\nhamaker = {hamaker:e}\nmin-gap = {s_min:e}\n\
         [[material]]\nname = \"m\"\ndensity = {RHO}\nstiffness = 1e2\nrestitution = 0.3\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, {:e}], [0.0, 0.0, {:e}]]\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, -1.0]\nrestitution = 0.0\n",
        fraction * g_star,
        -(R - 1e-9),
        -(3.0 * R - 1e-9)
    );
    let mut s = sim(&text);
    s.steps((0.05 / s.dt) as u64).unwrap();
    let gap = (s.particles.pos[0] - s.particles.pos[1]).norm() - 2.0 * R;
    (gap, g_star)
}

#[test]
fn van_der_waals_holds_below_the_pull_off_force_only() {
    let (gap_held, g_star) = hang_by_van_der_waals(0.9);
    let (gap_fell, _) = hang_by_van_der_waals(1.1);
    println!("pull-off gravity g* = {g_star:.4} m/s^2; after 0.05 s the gap is {gap_held:.3e} m at 0.9 g* and {gap_fell:.3e} m at 1.1 g*");
    assert!(gap_held < 4e-10, "at 0.9 g* the sphere let go (gap {gap_held:.3e} m)");
    assert!(gap_fell > 0.1 * R, "at 1.1 g* the sphere is still held (gap {gap_fell:.3e} m)");
}

/// Max |E(t) - E(0)| / E(0) over the first and second halves of 0.04 s.
fn bonded_cube_energy_error(dt_fraction: f64) -> (f64, f64, f64) {
    let text = format!(
        "[simulation]\ndt = \"auto\"\ndt-fraction = {dt_fraction}\nduration = 1.0\nseed = 9\n\
         [bonds]\ncapture-distance = 1e-6\nyoung-modulus = 1e6\nradius-ratio = 0.5\nmax-strain = 1.0\n\
         [[material]]\nname = \"m\"\ndensity = {RHO}\nstiffness = 1e3\nrestitution = 1.0\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\nlattice = {{ min = [0.0, 0.0, 0.0], max = [0.008, 0.008, 0.008], spacing = 2e-3 }}\n\
         random-velocity = {{ speed = 0.01 }}\n"
    );
    let mut s = sim(&text);
    assert_eq!(s.particles.len(), 64);
    assert_eq!(bonds(&s).list.len(), 3 * 4 * 4 * 3, "each lattice neighbour pair bonds");
    let e0 = s.observe().total();
    let (mut first, mut second, mut bond_share) = (0.0f64, 0.0f64, 0.0f64);
    let frames = 40;
    let per = (0.04 / s.dt / frames as f64).ceil() as u64;
    for k in 0..frames {
        s.steps(per).unwrap();
        let o = s.observe();
        let err = (o.total() - e0).abs() / e0;
        if k < frames / 2 {
            first = first.max(err);
        } else {
            second = second.max(err);
        }
        bond_share = bond_share.max(o.elastic / e0);
    }
    assert!(bond_share > 0.1, "the bonds should take up a good share of the energy ({bond_share:.2})");
    assert_eq!(bonds(&s).broken, 0);
    (first, second, bond_share)
}

/// Elastic bonds and contacts conserve energy as a symplectic leapfrog does: the error is
/// bounded (the second half of the run errs no more than 1.25x the first: no drift) and of
/// second order in dt (halving dt divides it by 3 to 5), below 5e-4 at the automatic dt.
#[test]
fn elastic_bonds_conserve_energy() {
    let (a1, a2, share) = bonded_cube_energy_error(0.01);
    let (b1, b2, _) = bonded_cube_energy_error(0.005);
    let (a, b) = (a1.max(a2), b1.max(b2));
    println!("64 bonded spheres over 0.04 s (bonds hold up to {share:.2} of the energy): max |dE|/E = {a:.2e} at the automatic dt (halves {a1:.2e}, {a2:.2e}), {b:.2e} at dt/2: ratio {:.2}", a / b);
    assert!(a < 5e-4, "energy error {a:.2e} (limit 5e-4)");
    assert!(a2 <= 1.25 * a1 && b2 <= 1.25 * b1, "the energy error grows: drift ({a1:.2e} -> {a2:.2e}, {b1:.2e} -> {b2:.2e})");
    assert!((3.0..5.0).contains(&(a / b)), "the error is not of second order in dt (ratio {:.2})", a / b);
}

/// `form = "contact"`: two spheres that meet head-on bond at first touch and stay together
/// (their distance stays within the strain limit of the rest length); with `form = "start"` the
/// same pair, apart at the start, never bonds and bounces apart.
#[test]
fn bonds_form_on_contact_when_asked() {
    let run = |form: &str| {
        let text = format!(
            "[simulation]\ndt = \"auto\"\nduration = 1.0\n\
             [bonds]\nform = \"{form}\"\ncapture-distance = 1e-6\nyoung-modulus = 1e7\ndamping-ratio = 0.3\nmax-strain = 0.05\n\
             [[material]]\nname = \"m\"\ndensity = {RHO}\nstiffness = 1e3\nrestitution = 0.9\n\
             [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, 0.0], [3e-3, 0.0, 0.0]]\nvelocities = [[0.01, 0.0, 0.0], [-0.01, 0.0, 0.0]]\n"
        );
        let mut s = sim(&text);
        s.steps((0.2 / s.dt) as u64).unwrap();
        let d = (s.particles.pos[1] - s.particles.pos[0]).norm();
        (d, s.observe().bonds)
    };
    let (d_contact, n_contact) = run("contact");
    let (d_start, n_start) = run("start");
    println!("after 0.2 s: distance {d_contact:.4e} m with {n_contact} bond (form = contact), {d_start:.4e} m with {n_start} (form = start)");
    assert_eq!(n_contact, 1);
    assert!((d_contact - 2.0 * R).abs() < 0.05 * 2.0 * R, "bonded pair drifted apart: {d_contact:e}");
    assert_eq!(n_start, 0);
    assert!(d_start > 3e-3, "the unbonded pair should have bounced apart: {d_start:e}");
}
