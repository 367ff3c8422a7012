//! Hard-sphere integrator (`integrator = "hard"`) against analytic results: the impulse of one
//! impact, exact parabolas under gravity, moving walls, energy over 10^6 impacts, the collapse rule,
//! sticking and removal, and determinism.

use dem_core::{Simulation, StepError, V3};
use dem_suite::{scene, sim, v};

const G: f64 = 9.81;

fn two_particles(extra: &str, mat: &str, x: [V3; 2], vel: [V3; 2], w: [V3; 2]) -> String {
    format!(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\n{extra}\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\n{mat}\n\
         [[particles]]\nmaterial = \"m\"\nradius = 0.01\npositions = [{}, {}]\nvelocities = [{}, {}]\nangular-velocities = [{}, {}]\n",
        v(x[0]),
        v(x[1]),
        v(vel[0]),
        v(vel[1]),
        v(w[0]),
        v(w[1])
    )
}

/// An oblique impact of two spinning spheres: the outcome is the impulse of docs/physics.md,
/// J = mu [(1 + eps_n) u_N + (2/7)(1 - eps_t) u_T], written here independently of the engine's
/// general-inertia form; momentum and angular momentum are conserved to round-off.
#[test]
fn oblique_impact_with_spin_gives_the_physics_md_impulse() {
    let (r, b, speed) = (0.01, 0.008, 0.5);
    let sigma = 2.0 * r;
    let x0 = [V3::new(0.0, 0.0, 0.0), V3::new(0.1, b, 0.0)];
    let v0 = [V3::new(speed, 0.0, 0.02), V3::zeros()];
    let w0 = [V3::new(3.0, -20.0, 7.0), V3::new(-5.0, 2.0, 11.0)];
    for (en, et) in [(0.7, 0.3), (1.0, 1.0), (0.5, -1.0), (0.0, 0.0)] {
        let mut s = sim(&two_particles("", &format!("restitution = {en}\ntangential-restitution = {et}"), x0, v0, w0));
        let (p0, l0) = (s.linear_momentum(), s.angular_momentum());
        s.steps(400).expect("steps");
        let h = s.hard_counts().unwrap();
        assert_eq!(h.pair, 1, "one impact");
        // the impact: A at (v t, 0, 0.02 t) and B at rest; |A - B| = sigma
        // => (0.1 - v t)^2 + b^2 + (0.02 t)^2 = sigma^2
        let (qa, qb, qc) = (speed * speed + 0.02 * 0.02, -2.0 * 0.1 * speed, 0.01 + b * b - sigma * sigma);
        let t_hit = (-qb - (qb * qb - 4.0 * qa * qc).sqrt()) / (2.0 * qa);
        let xa = x0[0] + v0[0] * t_hit;
        let n = (xa - x0[1]) / sigma;
        let m = s.particles.mass[0];
        let mu = 0.5 * m;
        let u = v0[0] - v0[1] - (w0[0] * r + w0[1] * r).cross(&n);
        let u_n = n * u.dot(&n);
        let u_t = u - u_n;
        let j = -(u_n * (1.0 + en) + u_t * (2.0 / 7.0 * (1.0 - et))) * mu;
        let inertia = 0.4 * m * r * r;
        let va = v0[0] + j / m;
        let vb = v0[1] - j / m;
        let wa = w0[0] + (n * -r).cross(&j) / inertia;
        let wb = w0[1] + (n * r).cross(&-j) / inertia;
        let p = &s.particles;
        for (got, want, what) in [(p.vel[0], va, "v_a"), (p.vel[1], vb, "v_b"), (p.omega[0], wa, "w_a"), (p.omega[1], wb, "w_b")] {
            assert!((got - want).norm() <= 1e-12 * want.norm().max(1.0), "eps_n {en} eps_t {et}: {what} {got:?} vs {want:?}");
        }
        // contact-point relative velocity after: -eps_n u_N + eps_t u_T
        let u2 = p.vel[0] - p.vel[1] - (p.omega[0] * r + p.omega[1] * r).cross(&n);
        let want = -u_n * en + u_t * et;
        assert!((u2 - want).norm() <= 1e-12 * u.norm(), "eps_n {en} eps_t {et}: u' {u2:?} vs {want:?}");
        let (p1, l1) = (s.linear_momentum(), s.angular_momentum());
        assert!((p1 - p0).norm() <= 1e-15 * p0.norm(), "linear momentum {p0:?} -> {p1:?}");
        // the impulse changes L by (|d| - sigma) n x J: zero at exact contact, so the bound is the
        // round-off of the contact distance (1e-13 sigma) times |J|
        let bound = 1e-13 * sigma * j.norm() + 1e-15 * l0.norm();
        assert!((l1 - l0).norm() <= bound, "angular momentum {l0:?} -> {l1:?} (bound {bound:e})");
    }
}

/// A ball dropped on a floor of restitution e: impacts at the analytic times, the state at any
/// later time on the exact parabola (dt = 1 ms, not aligned with the impacts).
#[test]
fn bouncing_ball_follows_exact_parabolas() {
    let (r, h0, e) = (0.01, 0.5, 0.5);
    let text = format!(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\ngravity = [0.0, 0.0, -{G}]\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = {e}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {r}\npositions = [[0.0, 0.0, {h0}]]\n\
         [[wall]]\ntype = \"plane\"\n"
    );
    let mut s = sim(&text);
    let steps = 900u64; // 0.9 s: four impacts, the speed still far above the collapse speed
    s.steps(steps).expect("steps");
    // analytic: first impact after falling h0 - r, then flights of 2 v_k / g with v_k = e^k v_1
    let v1 = (2.0 * G * (h0 - r)).sqrt();
    let mut t_imp = v1 / G;
    let mut vk = v1;
    let t_end = steps as f64 * 1e-3;
    let mut impacts = 1;
    while t_imp + 2.0 * e * vk / G < t_end && impacts < 8 {
        vk *= e;
        t_imp += 2.0 * vk / G;
        impacts += 1;
    }
    let up = e * vk; // speed leaving the last impact
    let tau = t_end - t_imp;
    let z = r + up * tau - 0.5 * G * tau * tau;
    let vz = up - G * tau;
    assert_eq!(impacts, 4);
    assert_eq!(s.hard_counts().unwrap().wall, impacts as u64);
    let p = &s.particles;
    assert!((p.pos[0][2] - z).abs() < 1e-12, "z {} vs {z}", p.pos[0][2]);
    assert!((p.vel[0][2] - vz).abs() < 1e-12, "vz {} vs {vz}", p.vel[0][2]);
}

/// Walls in motion: a plane moving at constant speed and an oscillating plate (the root-finder
/// path). After the impact the relative normal velocity is -e times the approach.
#[test]
fn moving_and_oscillating_planes_reflect_in_their_own_frame() {
    let (r, e, z0) = (0.01, 0.8, 0.2);
    // a plane rising at 0.3 m/s
    let text = |wall: &str| {
        format!(
            "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\ngravity = [0.0, 0.0, -{G}]\n\
             [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = {e}\n\
             [[particles]]\nmaterial = \"m\"\nradius = {r}\npositions = [[0.0, 0.0, {z0}]]\n\
             [[wall]]\ntype = \"plane\"\n{wall}\n"
        )
    };
    let vw = 0.3;
    let mut s = sim(&text(&format!("velocity = [0.0, 0.0, {vw}]")));
    // gap: z0 - r - vw t - g t^2/2 = 0
    let t_hit = (-vw + (vw * vw + 2.0 * G * (z0 - r)).sqrt()) / G;
    let steps = ((t_hit / 1e-3).ceil() as u64) + 3;
    s.steps(steps).expect("steps");
    let t = steps as f64 * 1e-3;
    let v_in = -G * t_hit;
    let v_out = vw - e * (v_in - vw);
    let want = v_out - G * (t - t_hit);
    assert_eq!(s.hard_counts().unwrap().wall, 1);
    assert!((s.particles.vel[0][2] - want).abs() < 1e-12, "moving plane: vz {} vs {want}", s.particles.vel[0][2]);

    // a plate oscillating as A sin(2 pi f t) along z
    let (amp, f) = (0.02, 15.0);
    let mut s = sim(&text(&format!("oscillation-amplitude = {amp}\noscillation-frequency = {f}")));
    let w = std::f64::consts::TAU * f;
    let gap = |t: f64| z0 - 0.5 * G * t * t - amp * (w * t).sin() - r;
    // the first root, bracketed by a fine scan then bisected
    let mut a = 0.0;
    while gap(a + 1e-5) > 0.0 {
        a += 1e-5;
    }
    let mut b = a + 1e-5;
    for _ in 0..200 {
        let m = 0.5 * (a + b);
        if gap(m) > 0.0 {
            a = m
        } else {
            b = m
        }
    }
    let t_hit = 0.5 * (a + b);
    let steps = ((t_hit / 1e-3).ceil() as u64) + 1;
    s.steps(steps).expect("steps");
    let t = steps as f64 * 1e-3;
    let v_plate = amp * w * (w * t_hit).cos();
    let v_in = -G * t_hit;
    let want = v_plate - e * (v_in - v_plate) - G * (t - t_hit);
    assert_eq!(s.hard_counts().unwrap().wall, 1);
    assert!((s.particles.vel[0][2] - want).abs() < 1e-9, "oscillating plate: vz {} vs {want}", s.particles.vel[0][2]);
    // and the ball is where the parabola from the impact point puts it
    let z_hit = r + amp * (w * t_hit).sin();
    let v_up = v_plate - e * (v_in - v_plate);
    let z = z_hit + v_up * (t - t_hit) - 0.5 * G * (t - t_hit).powi(2);
    assert!((s.particles.pos[0][2] - z).abs() < 1e-9, "oscillating plate: z {} vs {z}", s.particles.pos[0][2]);
}

/// 10^6 impacts of rough elastic spheres (eps_n = 1, eps_t = -1: the tangential contact velocity
/// reverses, so spin and translation trade energy but the sum is conserved) in a periodic box:
/// the brief's bound is 1e-10 relative per 10^6 impacts (round-off only).
#[test]
fn million_elastic_rough_impacts_conserve_energy() {
    let text = "[simulation]\nintegrator = \"hard\"\nduration = 1.0\nseed = 5\n\
        [domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.015, 0.015, 0.015]\nperiodic = [true, true, true]\n\
        [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 1.0\ntangential-restitution = -1.0\n\
        [[particles]]\nmaterial = \"m\"\nradius = { min = 0.4e-3, max = 0.6e-3 }\n\
        random = { region = { box = { min = [0.0, 0.0, 0.0], max = [0.015, 0.015, 0.015] } }, count = 1000 }\n\
        random-velocity = { speed = 1.0 }\n";
    let mut s = sim(text);
    let e = |s: &Simulation| {
        let o = s.observe();
        o.kinetic + o.rotational
    };
    let e0 = e(&s);
    let mut worst = 0.0f64;
    while s.observe().collisions < 1_000_000 {
        s.steps(200).expect("steps");
        worst = worst.max((e(&s) - e0).abs() / e0);
    }
    let o = s.observe();
    assert!(o.rotational > 0.1 * o.kinetic, "rough impacts spin the particles up: rotational {} kinetic {}", o.rotational, o.kinetic);
    let bound = 1e-10 * o.collisions as f64 / 1e6;
    assert!(worst < bound, "energy error {worst:e} after {} impacts (bound {bound:e})", o.collisions);
}

/// Smooth elastic balls bouncing inside a closed spherical shell under gravity (curved wall: the
/// conservative-advancement path): energy conserved, and no ball ever leaves the shell.
#[test]
fn balls_in_a_shell_stay_inside_and_conserve_energy() {
    let (rs, r) = (0.1, 0.005);
    let text = format!(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\ngravity = [0.0, 0.0, -{G}]\nseed = 2\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 1.0\n\
         [[particles]]\nmaterial = \"m\"\nradius = {r}\nrandom = {{ region = {{ box = {{ min = [-0.05, -0.05, -0.05], max = [0.05, 0.05, 0.05] }} }}, count = 60 }}\n\
         random-velocity = {{ speed = 0.8 }}\n\
         [[wall]]\ntype = \"shell\"\nradius = {rs}\n"
    );
    let mut s = sim(&text);
    let e = |s: &Simulation| s.observe().total();
    let e0 = e(&s);
    for _ in 0..100 {
        s.steps(20).expect("steps");
        for x in &s.particles.pos {
            assert!(x.norm() <= rs - r + 1e-9, "a ball left the shell: |x| = {}", x.norm());
        }
    }
    let h = s.hard_counts().unwrap();
    assert!(h.wall > 500 && h.pair > 50, "impacts: {h:?}");
    let rel = (e(&s) - e0).abs() / e0.abs();
    assert!(rel < 1e-12, "energy error {rel:e} after {h:?}");
}

/// Restitution 0 on a wall sticks the ball to it (and it moves with the wall); a negative value
/// removes it.
#[test]
fn sticking_and_destroying_walls() {
    let text = |restitution: f64| {
        format!(
            "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\ngravity = [0.0, 0.0, -{G}]\n\
             [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 1.0\n\
             [[particles]]\nmaterial = \"m\"\nradius = 0.01\npositions = [[0.0, 0.0, 0.1]]\n\
             [[wall]]\ntype = \"plane\"\nvelocity = [0.2, 0.0, 0.0]\nrestitution = {restitution}\n"
        )
    };
    let mut s = sim(&text(0.0));
    s.steps(300).expect("steps");
    let p = &s.particles;
    assert!((p.pos[0][2] - 0.01).abs() < 1e-12, "stuck at contact height: z = {}", p.pos[0][2]);
    assert_eq!(p.vel[0], V3::new(0.2, 0.0, 0.0), "moves with the wall");
    let x_then = p.pos[0][0];
    s.steps(100).expect("steps");
    assert!((s.particles.pos[0][0] - x_then - 0.2 * 0.1).abs() < 1e-12, "carried by the wall");

    let mut s = sim(&text(-1.0));
    s.steps(300).expect("steps");
    assert!(s.particles.removed[0], "removed by the destroying wall");
    assert_eq!(s.observe().particles, 0);
}

/// Inelastic collapse: a ball on an inelastic floor makes infinitely many impacts in finite time.
/// With the collapse rule (default collapse speed |g| dt) the run goes on, counting the elastic
/// impacts; without it the impact cap stops the run with a clear error instead of hanging.
#[test]
fn inelastic_collapse_is_caught() {
    let text = |extra: &str| {
        format!(
            "[simulation]\nintegrator = \"hard\"\nduration = 2.0\ndt = 1e-3\ngravity = [0.0, 0.0, -{G}]\n{extra}\n\
             [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 0.5\n\
             [[particles]]\nmaterial = \"m\"\nradius = 0.01\npositions = [[0.0, 0.0, 0.05]]\n\
             [[wall]]\ntype = \"plane\"\n"
        )
    };
    let mut s = sim(&text(""));
    s.steps(2000).expect("the collapse rule keeps the run going");
    let h = s.hard_counts().unwrap();
    assert!(h.collapsed > 100, "slow impacts made elastic: {h:?}");
    // it ends bouncing at about the collapse speed: height of order (g dt)^2 / (2 g)
    assert!(s.particles.pos[0][2] - 0.01 < 1e-5, "z = {}", s.particles.pos[0][2]);

    let mut s = sim(&text("collapse-speed = 0.0\nmax-collisions-per-step = 50"));
    match s.steps(2000) {
        Err(StepError::TooManyCollisions { cap, id, .. }) => {
            assert_eq!((cap, id), (50, 0));
        }
        other => panic!("expected the impact cap, got {other:?}"),
    }
}

/// The same hard-sphere scene on 1 and 2 threads: bit-identical states.
#[test]
fn hard_spheres_identical_for_any_thread_count() {
    let text = format!(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 2e-4\ngravity = [0.0, 0.0, -{G}]\nseed = 9\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 0.8\ntangential-restitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = {{ min = 0.004, max = 0.006 }}\n\
         random = {{ region = {{ box = {{ min = [-0.1, -0.1, 0.0], max = [0.1, 0.1, 0.2] }} }}, count = 800 }}\n\
         random-velocity = {{ speed = 0.5 }}\n\
         [[wall]]\ntype = \"plane\"\n\n[[wall]]\ntype = \"cylinder-infinite\"\nradius = 0.15\nangular-speed = 3.0\n"
    );
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut s = sim(&text);
            s.steps(1000).expect("steps");
            (s.particles.pos.clone(), s.particles.vel.clone(), s.particles.omega.clone(), s.hard_counts().unwrap())
        })
    };
    let (a, b) = (run(1), run(2));
    assert!(a.3.pair > 100 && a.3.wall > 100, "{:?}", a.3);
    assert_eq!(a.3, b.3);
    assert!(a.0 == b.0 && a.1 == b.1 && a.2 == b.2, "states differ between 1 and 2 threads");
}

/// `random-velocity`: isotropic, Maxwellian magnitudes of the given RMS speed.
#[test]
fn random_velocity_is_maxwellian() {
    let text = "[simulation]\nintegrator = \"hard\"\nduration = 1.0\nseed = 4\n\
        [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = 1.0\n\
        [[particles]]\nmaterial = \"m\"\nradius = 0.001\nlattice = { min = [0.0, 0.0, 0.0], max = [0.1, 0.1, 0.1], spacing = 0.004 }\n\
        random-velocity = { speed = 2.0 }\n";
    let s = scene(text);
    let n = s.particles.len() as f64;
    assert!(n > 15000.0);
    let rms = (s.particles.vel.iter().map(|v| v.norm_squared()).sum::<f64>() / n).sqrt();
    let mean = s.particles.vel.iter().map(|v| v.norm()).sum::<f64>() / n;
    let drift = s.particles.vel.iter().sum::<V3>() / n;
    // statistical errors at n = 15,625: about 0.6% on the RMS, 0.3% on the ratio
    assert!((rms / 2.0 - 1.0).abs() < 0.02, "rms {rms}");
    let ratio = mean / rms; // Maxwell: sqrt(8 / (3 pi)) = 0.9213
    assert!((ratio - (8.0 / (3.0 * std::f64::consts::PI)).sqrt()).abs() < 0.01, "<|v|> / v_rms = {ratio}");
    assert!(drift.norm() < 0.05 * rms, "mean velocity {drift:?}");
}

/// The seed talk's example configuration (plane, disk, finite cylinder, open shell, rectangle) with
/// hard spheres, all elastic: energy conserved and no particle ever inside a wall.
#[test]
fn every_primitive_of_the_example_configuration_with_hard_spheres() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/example-configuration.toml");
    let sets: Vec<String> = ["simulation.integrator=\"hard\"", "simulation.duration=0.6", "material.0.restitution=1.0"].map(String::from).into();
    let sc = dem_core::Scene::load(std::path::Path::new(path), &sets).unwrap_or_else(|e| panic!("{e}"));
    let mut s = Simulation::new(&sc);
    let e0 = s.observe().total();
    let steps = (0.6 / s.dt).round() as u64;
    for _ in 0..30 {
        s.steps(steps / 30).expect("steps");
        let p = &s.particles;
        for w in &s.walls {
            for i in 0..p.len() {
                if let Some(sp) = w.closest(&p.pos[i], s.time, p.radius[i]) {
                    assert!(sp.dist >= p.radius[i] * (1.0 - 1e-9), "particle {i} inside {} by {:e} m", w.name, p.radius[i] - sp.dist);
                }
            }
        }
    }
    let h = s.hard_counts().unwrap();
    assert!(h.wall > 1000 && h.pair > 1000, "{h:?}");
    let rel = (s.observe().total() - e0).abs() / e0.abs();
    assert!(rel < 1e-11, "energy error {rel:e} over {h:?}");
}

/// A ball thrown at a spinning cylinder with eps_t = 0: its contact point leaves with the wall's
/// surface velocity (u_T' = 0), so it gains spin and sideways speed; the normal part obeys eps_n.
#[test]
fn spinning_cylinder_transfers_spin_with_tangential_restitution() {
    let (r, big, omega, en) = (0.01, 0.1, 20.0, 0.6);
    let text = format!(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ndt = 1e-3\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\nrestitution = {en}\ntangential-restitution = 0.0\n\
         [[particles]]\nmaterial = \"m\"\nradius = {r}\npositions = [[0.3, 0.0, 0.0]]\nvelocities = [[-1.0, 0.0, 0.0]]\n\
         [[wall]]\ntype = \"cylinder-infinite\"\nradius = {big}\nangular-speed = {omega}\n"
    );
    let mut s = sim(&text);
    s.steps(250).expect("steps"); // impact at 0.19 s, then flying away
    assert_eq!(s.hard_counts().unwrap().wall, 1);
    let p = &s.particles;
    // impact on the +x side: normal +x, wall surface velocity omega x (R, 0, 0) = (0, omega R, 0)
    let n = V3::new(1.0, 0.0, 0.0);
    let u = p.vel[0] - (p.omega[0] * r).cross(&n) - V3::new(0.0, omega * big, 0.0);
    assert!((p.vel[0][0] - en * 1.0).abs() < 1e-12, "normal: {:?}", p.vel[0]);
    assert!((u.dot(&n) - en * 1.0).abs() < 1e-12 && (u - n * u.dot(&n)).norm() < 1e-12, "tangential contact velocity {u:?}");
    // solid sphere: the tangential change splits 2/7 (2/7 into v, 5/7 into spin) of omega R
    assert!((p.vel[0][1] - 2.0 / 7.0 * omega * big).abs() < 1e-12, "sideways speed {:?}", p.vel[0]);
}
