//! The hybrid integrator (`integrator = "hybrid"`, `dem_core::hard::hybrid`).
//!
//! - Consistency: a head-on impact gives the requested restitution whether it is slow (a soft
//!   contact) or fast (a hard-sphere impulse): within 1% of eps_n and of each other (the issue's
//!   bound), for Hooke and Hertz, pair and wall.
//! - Fast impacts never compress a spring past the threshold: a 100 m/s impact that the soft
//!   integrator stops as unstable at the same dt is one impulse, no overlap.
//! - Dense limit: a settling bed in which nothing is fast runs bit for bit as under
//!   `integrator = "soft"`.
//! - The automatic dt of a Hertz scene is set at the threshold speed, not the fastest impact.
//! - Sub-steps (`hybrid-substeps = true`): a 10 m/s impact into a block of touching grains
//!   converges to the soft-sphere answer where impulses keep a 26% error; momentum is kept to
//!   second order in dt; the result does not depend on the thread count.

use dem_core::{Scene, Simulation, V3};
use dem_suite::{material, scene, sim, v};

const R: f64 = 1.0e-3;

fn hooke(e: f64) -> String {
    material("m", &format!("normal = \"hooke\"\nstiffness = 1.0e4\nrestitution = {e}"))
}
fn hertz(e: f64) -> String {
    material("m", &format!("normal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3\nrestitution = {e}"))
}

/// A head-on impact at relative speed `speed` (two equal spheres, or one on a plane) under the
/// integrator `integ`; returns (restitution, hard-sphere impacts, largest overlap / R).
fn impact(integ: &str, mat: &str, wall: bool, speed: f64, extra: &str) -> (f64, u64, f64) {
    let gap = 0.05 * R;
    let body = if wall {
        format!(
            "[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n",
            v(V3::new(0.0, 0.0, R + gap)),
            v(V3::new(0.0, 0.0, -speed))
        )
    } else {
        format!(
            "[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}, {}]\nvelocities = [{}, {}]\n",
            v(V3::new(-R - gap / 2.0, 0.0, 0.0)),
            v(V3::new(R + gap / 2.0, 0.0, 0.0)),
            v(V3::new(speed / 2.0, 0.0, 0.0)),
            v(V3::new(-speed / 2.0, 0.0, 0.0))
        )
    };
    let text = format!("[simulation]\nintegrator = \"{integ}\"\ndt = \"auto\"\nduration = 1.0\n{extra}\n{mat}\n{body}");
    let mut s = sim(&text);
    let rel = |s: &Simulation| if wall { -s.particles.vel[0][2] } else { s.particles.vel[0][0] - s.particles.vel[1][0] };
    let overlap = |s: &Simulation| if wall { R - s.particles.pos[0][2] } else { 2.0 * R - (s.particles.pos[1] - s.particles.pos[0]).norm() };
    let u0 = rel(&s);
    let mut worst = 0.0f64;
    // until the pair separates (relative velocity reversed and no overlap), with a step budget
    for _ in 0..200_000 {
        s.step().expect("step");
        worst = worst.max(overlap(&s));
        if rel(&s) < 0.0 && overlap(&s) < 0.0 {
            break;
        }
    }
    assert!(rel(&s) < 0.0 && overlap(&s) < 0.0, "no rebound within the step budget");
    let hs = s.hard_counts().map_or(0, |h| h.pair + h.wall);
    (-rel(&s) / u0, hs, worst / R)
}

/// The threshold speed of two equal spheres of this scene (Hooke: 0.02 R sqrt(k / mu)).
fn hooke_threshold(pair: bool) -> f64 {
    let m = 2500.0 * 4.0 / 3.0 * std::f64::consts::PI * R.powi(3);
    let mu = if pair { m / 2.0 } else { m };
    0.02 * R * (1.0e4 / mu).sqrt()
}

#[test]
fn restitution_does_not_depend_on_which_method_resolved_the_impact() {
    for wall in [false, true] {
        let u_h = hooke_threshold(!wall);
        for e in [0.3, 0.6, 0.9] {
            for (mat, law) in [(hooke(e), "hooke"), (hertz(e), "hertz")] {
                // Hertz soft contacts realise eps_n through the damping fit: within 1% of it
                let tol = 0.01;
                let (e_soft, n_soft, _) = impact("hybrid", &mat, wall, 0.1 * u_h, "");
                let (e_hard, n_hard, x_hard) = impact("hybrid", &mat, wall, 30.0 * u_h, "");
                assert_eq!(n_soft, 0, "{law} wall={wall}: a slow impact must be a soft contact");
                assert_eq!(n_hard, 1, "{law} wall={wall}: a fast impact must be one hard-sphere impulse");
                assert!(x_hard <= 0.0, "{law}: a hard-sphere impact must not overlap ({x_hard:e} R)");
                for (name, got) in [("soft", e_soft), ("hard", e_hard)] {
                    assert!((got / e - 1.0).abs() < tol, "{law} wall={wall} e={e}: {name} restitution {got:.5}");
                }
                assert!((e_soft / e_hard - 1.0).abs() < tol, "{law} wall={wall} e={e}: soft {e_soft:.5} vs hard {e_hard:.5}");
            }
        }
    }
}

#[test]
fn a_fast_impact_is_an_impulse_where_the_soft_integrator_fails() {
    // 100 m/s against k = 1e4 N/m, R = 1 mm: a soft contact would overlap by v sqrt(mu/k) = 2.3 R
    let speed = 100.0;
    let r = std::panic::catch_unwind(|| impact("soft", &hooke(0.5), false, speed, ""));
    assert!(r.is_err(), "the soft integrator should stop this impact as unstable");
    let (e, n, x) = impact("hybrid", &hooke(0.5), false, speed, "");
    assert_eq!(n, 1);
    assert!((e - 0.5).abs() < 1e-12, "restitution {e}");
    assert!(x <= 0.0, "overlap {x:e} R");
}

/// A settling bed of 512 spheres dropped from rest: every approach is slower than its threshold
/// (the top layer's fall of 1 cm gives at most 0.44 m/s against pair thresholds of 0.58 m/s and
/// more; the bottom layer meets the floor at 0.1 m/s against 0.41 m/s).
fn bed(integ: &str) -> String {
    format!(
        r#"[simulation]
integrator = "{integ}"
dt = "auto"
duration = 0.1
gravity = [0.0, 0.0, -9.81]
seed = 3

[[material]]
name = "glass"
density = 2500.0
stiffness = 2.0e3
restitution = 0.5
friction = 0.5
rolling-friction = 0.05

[[particles]]
material = "glass"
radius = {{ min = 0.45e-3, max = 0.5e-3 }}
lattice = {{ min = [0.0005, 0.0005, 0.0005], max = [0.0095, 0.0095, 0.0095], spacing = 1.25e-3 }}

[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]

[[wall]]
type = "cylinder-infinite"
origin = [0.005, 0.005, 0.0]
orient = [0.0, 0.0, 1.0]
radius = 0.008
"#
    )
}

/// Both hybrid rules: with `hybrid-substeps` a region found here is stepped in one sub-step
/// (Hooke contacts), which is the soft step.
#[test]
fn a_slow_dense_bed_runs_exactly_as_under_soft_spheres() {
    let mut soft = sim(&bed("soft"));
    let steps = (0.1 / soft.dt) as u64;
    soft.steps(steps).unwrap();
    assert!(soft.observe().contacts > 100, "the bed must have settled into contacts");
    for text in [bed("hybrid"), bed("hybrid").replace("seed = 3", "seed = 3\nhybrid-substeps = true")] {
        let mut hyb = sim(&text);
        assert_eq!(soft.dt, hyb.dt);
        for _ in 0..steps {
            hyb.step().unwrap(); // cut into single steps: the hybrid has no fused passes
        }
        assert_eq!(hyb.hard_counts().unwrap().pair + hyb.hard_counts().unwrap().wall, 0, "nothing here is fast");
        for i in 0..soft.particles.len() {
            assert_eq!(soft.particles.pos[i], hyb.particles.pos[i], "particle {i}");
            assert_eq!(soft.particles.omega[i], hyb.particles.omega[i], "particle {i}");
        }
    }
}

#[test]
fn hertz_dt_is_set_at_the_threshold_not_the_fastest_impact() {
    let text = |integ: &str| {
        format!(
            "[simulation]\nintegrator = \"{integ}\"\nduration = 1.0\nimpact-speed = 1000.0\n{}\n[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, 0.0]]\n",
            hertz(0.5)
        )
    };
    let (soft, hyb): (Scene, Scene) = (scene(&text("soft")), scene(&text("hybrid")));
    // Hertz t_c ~ v^(-1/5): 1000 m/s against a threshold near 0.5 m/s gives (2000)^(1/5) ~ 4.6
    let ratio = hyb.dt / soft.dt;
    assert!(ratio > 3.0, "hybrid dt {:.3e} vs soft {:.3e}", hyb.dt, soft.dt);
}

/// An oblique impact on a plane at 60 degrees from the normal, mu_s = 0.1, e = 0.5: the contact
/// slides throughout (the sticking limit needs 7/2 mu (1 + e) u_n > u_t), so the rebound spin is
/// omega r = 5/2 mu (1 + e) u_n whichever method resolves it. Returns omega r / u_n and the
/// hard-sphere impact count.
fn oblique(speed: f64, fraction: f64) -> (f64, u64) {
    let (un, ut) = (speed * 0.5, speed * 3f64.sqrt() / 2.0);
    let text = format!(
        "[simulation]\nintegrator = \"hybrid\"\ndt = \"auto\"\ndt-fraction = {fraction}\nduration = 1.0\n\n{}\nfriction = 0.1\n\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\ntype = \"plane\"\n",
        hooke(0.5),
        v(V3::new(0.0, 0.0, R * 1.05)),
        v(V3::new(ut, 0.0, -un))
    );
    let mut s = sim(&text);
    for _ in 0..200_000 {
        s.step().unwrap();
        if s.particles.vel[0][2] > 0.0 && s.particles.pos[0][2] > R && s.observe().contacts == 0 {
            break;
        }
    }
    (s.particles.omega[0][1] * R / un, s.hard_counts().map_or(0, |h| h.wall))
}

/// An upper bound of the soft contact's sliding friction impulse over m u_n: mu times the integral
/// of max(F_N, 0), F_N = k x + c x', over the damped half oscillation (units omega_0 = u_n = 1; the
/// Coulomb limit of the tangential spring). Near the end the dashpot pulls (F_N < 0) and carries
/// no friction, while the hard-sphere (1 + e) nets that pull out: this exceeds mu (1 + e) by 3.4%
/// at e = 0.5.
fn soft_sliding_impulse(e: f64, mu: f64) -> f64 {
    let zeta = -e.ln() / (std::f64::consts::PI.powi(2) + e.ln().powi(2)).sqrt();
    let wd = (1.0 - zeta * zeta).sqrt();
    let n = 200_000;
    let t_c = std::f64::consts::PI / wd;
    let h = t_c / n as f64;
    let f = |t: f64| {
        let a = (-zeta * t).exp();
        let x = a * (wd * t).sin() / wd;
        let xd = a * ((wd * t).cos() - zeta / wd * (wd * t).sin());
        (x + 2.0 * zeta * xd).max(0.0)
    };
    mu * (0..n).map(|k| f((k as f64 + 0.5) * h)).sum::<f64>() * h
}

#[test]
fn a_sliding_oblique_impact_spins_as_each_method_predicts() {
    let u_h = hooke_threshold(false);
    let coulomb = 2.5 * 0.1 * 1.5; // omega r / u_n = 5/2 mu (1 + e)
    let soft_model = 2.5 * soft_sliding_impulse(0.5, 0.1);
    let (soft, n_soft) = oblique(0.1 * u_h / 0.5, 0.01);
    let (hard, n_hard) = oblique(30.0 * u_h / 0.5, 0.01);
    assert_eq!((n_soft, n_hard), (0, 1));
    assert!((hard / coulomb - 1.0).abs() < 1e-12, "hard-sphere spin {hard} vs {coulomb}");
    // soft spheres: friction mu F_N while F_N > 0, so at least the hard-sphere mu (1 + e) and at
    // most mu times the positive part of the undamped-end F_N (measured: 2.4% above Coulomb)
    assert!(soft > coulomb && soft < soft_model, "soft-sphere spin {soft}: outside ({coulomb}, {soft_model})");
}

/// A sphere spinning about the normal of a plane falls onto it; returns (spin lost x R / u_n,
/// wall impulses) once it has left the plane. Twisting friction mu_t = 0.1, no sliding.
fn twist(speed: f64, fraction: f64) -> (f64, u64) {
    let w0 = 50.0 * speed / R; // fast enough that twisting never stops within the contact
    let text = format!(
        "[simulation]\nintegrator = \"hybrid\"\ndt = \"auto\"\ndt-fraction = {fraction}\nduration = 1.0\n\n{}\nfriction = 0.5\ntwisting-friction = 0.1\n\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\nangular-velocities = [{}]\n\n[[wall]]\ntype = \"plane\"\n",
        hooke(0.5),
        v(V3::new(0.0, 0.0, R * 1.05)),
        v(V3::new(0.0, 0.0, -speed)),
        v(V3::new(0.0, 0.0, w0))
    );
    let mut s = sim(&text);
    for _ in 0..200_000 {
        s.step().unwrap();
        if s.particles.vel[0][2] > 0.0 && s.particles.pos[0][2] > R && s.observe().contacts == 0 {
            break;
        }
    }
    ((w0 - s.particles.omega[0][2]) * R / speed, s.hard_counts().map_or(0, |h| h.wall))
}

/// Twisting (and likewise rolling) resistance takes the same spin from an impact whichever method
/// resolves it. Soft contacts: a spring limited to mu_t R* |F_N|, so a contact takes at most
/// mu_t R* times the integral of max(F_N, 0); a hybrid impulse takes mu_t R* j_n (no more than
/// stops the relative twist), i.e. spin 2.5 mu_t (1 + e) u_n / R for a sphere on a wall. Measured:
/// soft 0.3876, impulse 0.3750 (the soft contact takes 3.3% more: near its end the dashpot pulls
/// and the spring's limit rests on max(F_N, 0), as in the sliding test above). Without that
/// angular impulse the fast impact kept all its spin (lost 0).
#[test]
fn twisting_resistance_takes_the_same_spin_from_a_soft_contact_and_an_impulse() {
    let u_h = hooke_threshold(false);
    let cap = 2.5 * 0.1 * 1.5;
    let soft_model = 2.5 * soft_sliding_impulse(0.5, 0.1);
    let (soft, n_soft) = twist(0.1 * u_h, 0.01);
    let (hard, n_hard) = twist(30.0 * u_h, 0.01);
    println!("spin lost x R / u_n: soft {soft:.5}, impulse {hard:.5}, bound {cap:.5}, soft model {soft_model:.5}");
    assert_eq!((n_soft, n_hard), (0, 1));
    assert!((hard / cap - 1.0).abs() < 1e-9, "impulse: spin lost {hard} vs {cap}");
    // the soft spring first winds up to its limit, so it may take a little less than the bound
    assert!(soft > 0.97 * cap && soft < soft_model, "soft contact: spin lost {soft}, outside (0.97 x {cap}, {soft_model})");
}

/// Grains carried round inside a spinning drum graze its curved wall: apart by a hair, moving
/// along it faster than the threshold but closing on it far slower. Such an approach is a soft
/// contact in the making, not an impact; the hard-sphere search must not creep towards it by
/// conservative advancement until the step's impact cap stops the run (it did, in the tumbler
/// at Fr = 0.1, after 1.4 s). Ten grains at gaps of 1e-9 to 1e-6 radii from the wall, moving
/// along it at 0.3 m/s (the threshold is 0.14 m/s), run 200 steps without error, and the wall
/// gives no impulse.
#[test]
fn grazing_a_curved_wall_is_not_an_endless_search() {
    let r_drum = 0.04;
    let mut pos = Vec::new();
    let mut vel = Vec::new();
    for k in 0..10 {
        let phi = k as f64 * 0.6;
        let rho = r_drum - R - R * 10f64.powf(-9.0 + k as f64 / 3.0);
        pos.push(v(V3::new(rho * phi.cos(), 0.0, rho * phi.sin())));
        vel.push(v(V3::new(-0.3 * phi.sin(), 0.0, 0.3 * phi.cos())));
    }
    let text = format!(
        "[simulation]\nintegrator = \"hybrid\"\nduration = 0.01\ngravity = [0.0, 0.0, 0.0]\ndt-fraction = 0.05\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n\
         [[wall]]\ntype = \"cylinder-finite\"\norient = [0.0, 1.0, 0.0]\nradius = {r_drum}\nlength = 0.01\nangular-speed = 5.0\n",
        material("m", "stiffness = 1.0e3\nrestitution = 0.5\nfriction = 0.5"),
        pos.join(", "),
        vel.join(", ")
    );
    let mut s = sim(&text);
    s.steps(200).expect("grazing grains stop the run");
    let wall_impacts = s.hard_counts().unwrap().wall;
    assert_eq!(wall_impacts, 0, "a grazing approach took an impulse");
}

/// A 10 m/s projectile into the middle of a face of a floating 6 x 6 x 4 block of just-touching
/// Hertz spheres (no field): a fast impact onto grains with lasting contacts. `sub`: the value of
/// `hybrid-substeps` (None: the soft integrator). Returns the simulation after `duration` s.
fn block_impact(sub: Option<bool>, fraction: f64, duration: f64) -> Simulation {
    let mat = material("m", "normal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3\nrestitution = 0.5\nfriction = 0.3");
    block(sub, &mat, 10.0, &format!("dt-fraction = {fraction}\nimpact-speed = 10.0"), duration)
}

/// The block of [`block_impact`] of material `mat`, struck at `speed`, with `extra` simulation
/// keys.
fn block(sub: Option<bool>, mat: &str, speed: f64, extra: &str, duration: f64) -> Simulation {
    let integ = match sub {
        Some(on) => format!("integrator = \"hybrid\"\nhybrid-substeps = {on}"),
        None => "integrator = \"soft\"".into(),
    };
    let top = 7.0 * R;
    let text = format!(
        "[simulation]\n{integ}\ndt = \"auto\"\n{extra}\nduration = 1.0\n\n{mat}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\nlattice = {{ min = [0.0, 0.0, 0.0], max = [0.012, 0.012, 0.008], spacing = {} }}\n\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [[0.0, 0.0, {}]]\n",
        2.0 * R,
        v(V3::new(5.0 * R, 5.0 * R, top + 2.0 * R + 2e-5)),
        -speed
    );
    let mut s = sim(&text);
    s.steps((duration / s.dt).round() as u64).expect("steps");
    s
}

/// With Hooke contacts (one sub-step: their duration does not depend on the speed) and the only
/// fast approach onto grains in contact, the sub-stepped hybrid is the soft integrator bit for
/// bit: the region's contacts are soft contacts at the soft dt, from the step before they touch
/// (a pass at a step's end feels a contact that begins within half a step after it). The impulse
/// rule is not (one impulse).
#[test]
fn with_one_substep_the_region_is_integrated_as_by_soft_spheres() {
    let mat = material("m", "stiffness = 1.0e4\nrestitution = 0.5\nfriction = 0.5\nrolling-friction = 0.1");
    let run = |sub: Option<bool>| block(sub, &mat, 3.0, "", 2e-3);
    let (soft, sub, imp) = (run(None), run(Some(true)), run(Some(false)));
    assert_eq!(soft.dt, sub.dt);
    assert_eq!(sub.hard_counts().map(|c| c.pair + c.wall), Some(0));
    assert!(imp.hard_counts().unwrap().pair > 0, "the scene must make the impulse rule act");
    assert_eq!(dem_suite::bits(&soft), dem_suite::bits(&sub), "sub-stepped hybrid against soft spheres");
    assert_ne!(dem_suite::bits(&soft), dem_suite::bits(&imp));
}

/// The mixed scene of the issue in small: with `hybrid-substeps`, the fast impact onto grains in
/// lasting contact is a soft contact sub-stepped at its own dt, and the result converges to the
/// soft-sphere answer; as impulses (`hybrid-substeps = false`) it keeps an error no dt removes.
/// Errors at 0.3 ms against soft spheres at t_c / 800 (t_c at 10 m/s), kinetic energy and the
/// projectile's height / R. Measured (2026-12-14): t_c / 50, soft (5.0e-4, 1.7e-5), substeps
/// (3.5e-4, 2.1e-4), impulses (0.26, 0.067); t_c / 200, soft (4.4e-5, 3.0e-5), substeps
/// (2.5e-5, 8.5e-6), impulses (0.26, 0.067). The bounds: 1e-3 for both (67 times below the
/// impulses' depth error and 260 below their energy error, 3 times above the largest measured).
#[test]
fn substeps_lift_the_impulse_floor_on_a_fast_impact_into_a_block() {
    let t = 3e-4;
    let reference = block_impact(None, 0.00125, t);
    let n = reference.particles.len();
    let ke = |s: &Simulation| s.observe().kinetic;
    let depth = |s: &Simulation| s.particles.pos[n - 1][2];
    let err = |s: &Simulation| ((ke(s) / ke(&reference) - 1.0).abs(), ((depth(s) - depth(&reference)) / R).abs());
    for f in [0.02, 0.005] {
        let sub = block_impact(Some(true), f, t);
        let imp = block_impact(Some(false), f, t);
        let (e_sub, e_imp) = (err(&sub), err(&imp));
        assert_eq!(sub.hard_counts().map(|c| c.pair + c.wall), Some(0), "t_c x {f}: an impact in lasting contact became an impulse");
        assert!(imp.hard_counts().unwrap().pair > 0, "t_c x {f}: the impulse rule made no impulse: the scene does not test the rule");
        assert!(e_sub.0 < 1e-3 && e_sub.1 < 1e-3, "t_c x {f}: substeps' errors (energy, depth / R) {e_sub:?}");
        assert!(e_imp.0 > 0.1, "t_c x {f}: the impulse rule's energy error {e_imp:?} is not the model error it was");
        // the larger step outside the impact region: dt at the threshold speed, not at 10 m/s
        assert!(sub.dt > 1.5 * block_impact(None, f, 0.0).dt, "t_c x {f}: hybrid dt {:.3e}", sub.dt);
    }
}

/// Momentum across the region's edge: a pair of a sub-stepped grain and one outside takes the
/// sub-steps' impulses on one side and the step's end-point kicks on the other (two quadratures
/// of the same force), so the total momentum is kept to second order in dt, not to round-off.
/// Measured (2026-12-14): |dP| / P = 5.2e-5 at t_c / 50 and 2.5e-6 at t_c / 200 (21 times
/// smaller for 4 times the steps). Bounds: 1e-4, and at least 8 times smaller at t_c / 200.
#[test]
fn substeps_keep_the_momentum_to_second_order_in_dt() {
    let drift = |f: f64| {
        let s = block_impact(Some(true), f, 3e-4);
        let p = &s.particles;
        let total: V3 = (0..p.len()).map(|i| p.vel[i] * p.mass[i]).sum();
        let p0 = 10.0 * p.mass[p.len() - 1];
        (total + V3::new(0.0, 0.0, p0)).norm() / p0
    };
    let (coarse, fine) = (drift(0.02), drift(0.005));
    assert!(coarse < 1e-4, "|dP| / P = {coarse:e} at t_c / 50");
    assert!(fine * 8.0 < coarse, "|dP| / P = {coarse:e} at t_c / 50, {fine:e} at t_c / 200: not second order");
}

/// The sub-stepped region is found and stepped serially and in a fixed order: any thread count
/// gives the same bits.
#[test]
fn substeps_do_not_depend_on_the_thread_count() {
    let run = |threads: usize| {
        let mut s = block_impact(Some(true), 0.02, 0.0);
        s.set_threads(threads).unwrap();
        s.steps(200).unwrap();
        dem_suite::bits(&s)
    };
    assert_eq!(run(1), run(2));
}
