//! Checkpoint and restore in one process: a run cut at a checkpoint and continued in a fresh
//! `Simulation` ends bit-identical to the uninterrupted run, for every kind of state a scene can
//! carry (contact history with friction, rolling and twisting springs; stuck particles on a
//! moving wall; hard-sphere impacts; bonds; self-gravity). Damaged or foreign checkpoints are
//! refused with a message.

use dem_core::V3;
use dem_core::{Scene, Simulation};
use dem_suite::scene;

fn same_state(a: &Simulation, b: &Simulation) -> bool {
    let (p, q) = (&a.particles, &b.particles);
    let bits = |x: &[dem_core::V3], y: &[dem_core::V3]| x.iter().zip(y).all(|(u, v)| (0..3).all(|k| u[k].to_bits() == v[k].to_bits()));
    a.step_count == b.step_count && bits(&p.pos, &q.pos) && bits(&p.vel, &q.vel) && bits(&p.omega, &q.omega) && p.removed == q.removed
}

/// Runs `first` steps, checkpoints, restores into a new simulation, runs `second` more in both.
fn round_trip(s: &Scene, first: u64, second: u64) {
    let mut a = Simulation::new(s);
    a.steps(first).unwrap();
    let o = a.observe();
    assert!(a.is_hard() || o.contacts > 50, "{}: the cut should fall while contacts carry history ({} contacts)", s.file, o.contacts);
    let bytes = a.checkpoint(&s.source);
    let mut b = Simulation::new(s);
    b.restore(&bytes, &s.source).unwrap();
    assert!(same_state(&a, &b), "{}: the restored state differs", s.file);
    // cut the continuation differently too: results must not depend on it
    a.steps(second).unwrap();
    for _ in 0..4 {
        b.steps(second / 4).unwrap();
    }
    b.steps(second % 4).unwrap();
    assert!(same_state(&a, &b), "{}: the continued runs differ", s.file);
    let (oa, ob) = (a.observe(), b.observe());
    assert_eq!(oa.total().to_bits(), ob.total().to_bits());
    assert_eq!((oa.collisions, oa.bonds, oa.broken_bonds), (ob.collisions, ob.bonds, ob.broken_bonds));
}

const FRICTIONAL_BOX: &str = r#"
[simulation]
dt = "auto"
duration = 1.0
gravity = [0.0, 0.0, -9.81]
seed = 4
[[material]]
name = "m"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
friction = 0.5
rolling-friction = 0.05
twisting-friction = 0.05
tangential-damping = 0.3
[[particles]]
material = "m"
radius = { min = 0.45e-3, max = 0.55e-3 }
lattice = { min = [0.0, 0.0, 0.0005], max = [0.008, 0.008, 0.004], spacing = 1.2e-3, jitter = 0.02 }
[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
[[wall]]
type = "cylinder-infinite"
origin = [0.004, 0.004, 0.0]
radius = 0.0055
angular-speed = 3.0
[[wall]]
type = "disk"
origin = [0.004, 0.004, 0.002]
radius = 0.0015
velocity = [0.0, 0.0, 0.01]
restitution = 0.0
"#;

#[test]
fn soft_spheres_with_history_and_stuck_particles() {
    let s = scene(FRICTIONAL_BOX);
    round_trip(&s, 60000, 4000);
}

#[test]
fn hard_spheres() {
    let s = scene(
        "[simulation]\nintegrator = \"hard\"\nduration = 1.0\ngravity = [0.0, 0.0, -9.81]\nseed = 2\n\
         [[material]]\nname = \"m\"\ndensity = 1000.0\nrestitution = 0.8\ntangential-restitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = 1e-3\nrandom = { region = { box = { min = [0.003, 0.003, 0.0], max = [0.017, 0.017, 0.04] } }, count = 300 }\n\
         random-velocity = { speed = 0.2 }\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n\
         [[wall]]\ntype = \"cylinder-infinite\"\norigin = [0.01, 0.01, 0.0]\nradius = 0.012\n",
    );
    round_trip(&s, 200, 200);
}

#[test]
fn bonds_and_self_gravity() {
    let s = scene(
        "[simulation]\ndt = \"auto\"\nduration = 1.0\nseed = 6\n\
         [self-gravity]\nG = 1e-3\n\
         [bonds]\ncapture-distance = 1e-5\nyoung-modulus = 1e6\nradius-ratio = 0.5\ndamping-ratio = 0.1\nmax-strain = 0.002\n\
         [[material]]\nname = \"m\"\ndensity = 2500.0\nstiffness = 1e3\nrestitution = 0.5\nfriction = 0.3\n\
         [[particles]]\nmaterial = \"m\"\nradius = 1e-3\nlattice = { min = [0.0, 0.0, 0.0], max = [0.008, 0.008, 0.008], spacing = 2e-3 }\n\
         random-velocity = { speed = 0.05 }\n",
    );
    let mut probe = Simulation::new(&s);
    probe.steps(6000).unwrap();
    assert!(probe.observe().broken_bonds > 0, "the test should break some bonds before the cut");
    round_trip(&s, 6000, 3000);
}

#[test]
fn damaged_or_foreign_checkpoints_are_refused() {
    let s = scene(FRICTIONAL_BOX);
    let mut a = Simulation::new(&s);
    a.steps(100).unwrap();
    let bytes = a.checkpoint(&s.source);
    let mut b = Simulation::new(&s);
    let mut bad = bytes.clone();
    bad[100] ^= 1;
    assert!(b.restore(&bad, &s.source).unwrap_err().contains("checksum"));
    assert!(b.restore(&bytes[..bytes.len() / 2], &s.source).is_err());
    assert!(b.restore(b"not a checkpoint", &s.source).unwrap_err().contains("magic"));
    let other = s.source.replace("seed = 4", "seed = 5");
    assert!(b.restore(&bytes, &other).unwrap_err().contains("another scene"));
    for cut in [0, 8, 9, 16, 40, 1000] {
        assert!(b.restore(&bytes[..cut.min(bytes.len())], &s.source).is_err(), "a checkpoint cut at {cut} bytes was accepted");
    }
}

/// The hybrid with sub-steps, cut while a 10 m/s projectile is inside a Hertz block on a floor:
/// the sub-stepped region is found afresh at each step from the state alone, so a restored run
/// continues bit for bit.
#[test]
fn hybrid_substeps_mid_impact() {
    let r = 1.0e-3;
    let text = |projectile: &str| {
        format!(
            "[simulation]\nintegrator = \"hybrid\"\nhybrid-substeps = true\ndt = \"auto\"\ndt-fraction = 0.02\nimpact-speed = 10.0\nduration = 1.0\ngravity = [0.0, 0.0, -9.81]\n\n\
             [[material]]\nname = \"m\"\ndensity = 2500.0\nnormal = \"hertz\"\nyoung-modulus = 1.0e8\npoisson-ratio = 0.3\nrestitution = 0.5\nfriction = 0.3\n\n\
             [[particles]]\nmaterial = \"m\"\nradius = {r}\nlattice = {{ min = [0.0, 0.0, {r}], max = [0.012, 0.012, 0.009], spacing = 2e-3 }}\n\n{projectile}\
             [[wall]]\ntype = \"plane\"\n"
        )
    };
    // the projectile just above the top grain nearest the block's axis
    let block = scene(&text(""));
    let z_top = block.particles.pos.iter().map(|x| x[2]).fold(0.0, f64::max);
    let off_axis = |x: &V3| (x[0] - 0.006).hypot(x[1] - 0.006);
    let top = *block.particles.pos.iter().filter(|x| x[2] == z_top).min_by(|a, b| off_axis(a).total_cmp(&off_axis(b))).unwrap();
    let at = V3::new(top[0], top[1], top[2] + 2.0 * r + 2e-5);
    let s = scene(&text(&format!(
        "[[particles]]\nmaterial = \"m\"\nradius = {r}\npositions = [[{}, {}, {}]]\nvelocities = [[0.0, 0.0, -10.0]]\n\n",
        at[0], at[1], at[2]
    )));
    let mut probe = Simulation::new(&s);
    probe.steps(60).unwrap();
    let v = probe.particles.vel[probe.particles.len() - 1][2];
    assert!(v > -9.0, "the cut must fall inside the impact (projectile at {v} m/s)");
    round_trip(&s, 60, 40);
}
