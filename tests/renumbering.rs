//! Renumbering the particles in Hilbert order (`simulation.sort-every`) moves every per-particle
//! array, the neighbour list and the contact history together: the physics is unchanged beyond
//! the round-off of summing a particle's contacts in another order, outputs stay in id order,
//! and the bits still do not depend on the thread count.

use dem_core::{Simulation, V3};
use dem_suite::{bits, sim};

/// Two frictional streams of 1500 grains each (rolling and twisting springs too) meeting head
/// on over a floor: many lasting contacts with tangential, rolling and twisting history, and
/// grains that change neighbours.
fn scene(sort_every: u64) -> String {
    scene_with(sort_every, "")
}

/// The same with more walls.
fn scene_with(sort_every: u64, walls: &str) -> String {
    format!(
        r#"
[simulation]
duration = 0.004
gravity = [0.0, 0.0, -9.81]
seed = 5
sort-every = {sort_every}

[[material]]
name = "a"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
tangential-damping = 0.5
friction = 0.5
rolling-friction = 0.05
twisting-friction = 0.05

[[particles]]
material = "a"
radius = {{ min = 0.45e-3, max = 0.5e-3 }}
lattice = {{ min = [0.0, 0.0, 0.0], max = [0.0147, 0.0147, 0.0085], spacing = 1.05e-3, jitter = 0.01 }}
velocity = [0.05, 0.0, 1.0]

[[particles]]
material = "a"
radius = {{ min = 0.45e-3, max = 0.5e-3 }}
lattice = {{ min = [0.0003, 0.0003, 0.0086], max = [0.0149, 0.0149, 0.017], spacing = 1.05e-3, jitter = 0.01 }}
velocity = [-0.05, 0.0, -1.0]

[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
{walls}
"#
    )
}

fn largest_difference(a: &Simulation, b: &Simulation) -> [f64; 3] {
    let (p, q) = (&a.particles, &b.particles);
    let d = |x: &[V3], y: &[V3]| x.iter().zip(y).map(|(u, v)| (u - v).norm()).fold(0.0, f64::max);
    [d(&p.pos, &q.pos), d(&p.vel, &q.vel), d(&p.omega, &q.omega)]
}

/// The renumbered run stays closer to the plain one than a run whose velocities were all nudged
/// by one unit in the last place: renumbering adds nothing but summation round-off. (A history
/// seen from the wrong side after a swap puts it 160 rad/s off in spin by step 700; the nudge
/// 5e-10 rad/s; the renumbering itself 3e-13.)
#[test]
fn renumbering_changes_nothing_but_round_off() {
    let mut plain = sim(&scene(0));
    let mut sorted = sim(&scene(20));
    let mut nudged = sim(&scene(0));
    for v in nudged.particles.vel.iter_mut() {
        v.x = f64::from_bits(v.x.to_bits() + 1);
    }
    for s in [&mut plain, &mut sorted, &mut nudged] {
        s.steps(700).unwrap();
    }
    let o = plain.observe();
    assert!(o.contacts > 150, "the test needs lasting contacts ({})", o.contacts);
    assert!(sorted.renumberings() >= 20, "renumbered {} times", sorted.renumberings());
    assert_eq!(plain.renumberings(), 0);
    let ids: Vec<u64> = (0..sorted.particles.len() as u64).collect();
    assert_eq!(sorted.particles.id, ids, "a call must end with the particles in id order");
    let (d, nudge) = (largest_difference(&plain, &sorted), largest_difference(&plain, &nudged));
    for (k, name) in ["position", "velocity", "angular velocity"].iter().enumerate() {
        assert!(d[k] <= nudge[k], "{name}: renumbered run {:e} from the plain one, a one-ulp nudge {:e}", d[k], nudge[k]);
    }
}

/// With renumbering (here every 20 steps) the bits still do not depend on the thread count.
#[test]
fn renumbered_runs_are_bit_identical_for_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut s = sim(&scene(20));
            s.steps(400).unwrap();
            assert!(s.renumberings() >= 20);
            (bits(&s), s.observe())
        })
    };
    let (a, oa) = run(1);
    let (b, ob) = run(2);
    assert_eq!(oa, ob, "observables differ between 1 and 2 threads");
    assert!(a == b, "state differs between 1 and 2 threads");
}

/// The numbering of each step depends on the step count alone: the run cut into uneven calls
/// (as the Python module cuts it, by elapsed time) ends with the same bits as one call, and so
/// does a run checkpointed between renumberings and restored into a new simulation.
#[test]
fn a_renumbered_run_does_not_depend_on_its_cuts_and_resumes_bit_for_bit() {
    let s = dem_suite::scene(&scene(20));
    let mut whole = Simulation::new(&s);
    // cuts a few steps past renumberings, most while many contacts carry history
    let cuts = [1, 7, 33, 100, 259, 613, 3, 187, 297];
    let total: u64 = cuts.iter().sum();
    whole.steps(total).unwrap();
    let mut cut = Simulation::new(&s);
    for n in cuts {
        cut.steps(n).unwrap();
    }
    assert!(whole.observe().contacts > 150);
    let plain = {
        let mut p = sim(&scene(0));
        p.steps(total).unwrap();
        p
    };
    assert!(bits(&whole) != bits(&plain), "the renumbering changed no sum: the test cannot see the numbering");
    assert!(bits(&whole) == bits(&cut), "the run cut into calls differs");
    let mut a = Simulation::new(&s);
    a.steps(1010).unwrap(); // 10 steps past a renumbering, many contacts
    let mut b = Simulation::new(&s);
    b.restore(&a.checkpoint(&s.source), &s.source).unwrap();
    a.steps(total - 1010).unwrap();
    b.steps(total - 1010).unwrap();
    assert!(bits(&a) == bits(&b), "the resumed run differs");
    assert!(bits(&a) == bits(&whole));
}

/// Particles stuck to a wall and removed by one are renumbered with the rest: a sticking side
/// wall (sliding upwards, carrying its stuck particles along) and a removing one give the same stuck and removed particles, and the same state to
/// round-off, with and without renumbering.
#[test]
fn stuck_and_removed_particles_follow_the_renumbering() {
    let walls = r#"
[[wall]]
type = "plane"
origin = [0.0005, 0.0, 0.0]
orient = [1.0, 0.0, 0.0]
restitution = 0.0
velocity = [0.0, 0.0, 0.5]
[[wall]]
type = "plane"
origin = [0.0145, 0.0, 0.0]
orient = [-1.0, 0.0, 0.0]
restitution = -1.0
"#;
    let mut plain = sim(&scene_with(0, walls));
    let mut sorted = sim(&scene_with(20, walls));
    let mut nudged = sim(&scene_with(0, walls));
    for v in nudged.particles.vel.iter_mut() {
        v.x = f64::from_bits(v.x.to_bits() + 1);
    }
    for s in [&mut plain, &mut sorted, &mut nudged] {
        s.steps(700).unwrap();
    }
    assert!(sorted.renumberings() >= 20, "renumbered {} times", sorted.renumberings());
    let removed = plain.particles.removed.iter().filter(|&&r| r).count();
    let stuck = plain.stuck_count();
    assert!(removed > 10 && stuck > 10, "the test needs stuck ({stuck}) and removed ({removed}) particles");
    assert_eq!(plain.particles.removed, sorted.particles.removed, "other particles were removed");
    assert_eq!(stuck, sorted.stuck_count(), "other particles were stuck");
    let (d, nudge) = (largest_difference(&plain, &sorted), largest_difference(&plain, &nudged));
    for (k, name) in ["position", "velocity", "angular velocity"].iter().enumerate() {
        assert!(d[k] <= nudge[k], "{name}: renumbered run {:e} from the plain one, a one-ulp nudge {:e}", d[k], nudge[k]);
    }
}
