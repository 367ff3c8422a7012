//! Walls that set the restitution, stick particles (restitution 0) or remove them (< 0).
//!
//! 1. A wall's `restitution` overrides the materials' for contacts with it (0.5% tolerance).
//! 2. A particle that touches a sticky disk moving and spinning about its axis moves with it from
//!    then on, rotation included: its offset from the disk centre keeps its length (1e-12 m) and
//!    turns at the disk's angular speed (1e-9 rad).
//! 3. A destroying wall removes exactly the particle that touches it; the particle count drops by
//!    one and the others carry on.
//! 4. A removed particle takes part in no contact from the moment it is removed, although the
//!    neighbour list is not rebuilt for it: a particle falling onto the spot where one was just
//!    removed passes through it to the wall.

use dem_core::V3;
use dem_suite::{material, sim, v};

const R: f64 = 0.005;

#[test]
fn wall_restitution_overrides_the_material() {
    let text = format!(
        "[simulation]\nduration = 1.0\n\n{}\n[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n\
         [[wall]]\ntype = \"plane\"\nrestitution = 0.3\n",
        material("m", "stiffness = 1.0e4\nrestitution = 0.8"),
        v(V3::new(0.0, 0.0, 1.05 * R)),
        v(V3::new(0.0, 0.0, -0.5))
    );
    let mut s = sim(&text);
    while !(s.particles.pos[0][2] > 1.05 * R && s.particles.vel[0][2] > 0.0) {
        s.step().unwrap();
    }
    let e = s.particles.vel[0][2] / 0.5;
    println!("wall restitution 0.3 (material 0.8): achieved {e:.5}");
    assert!((e - 0.3).abs() / 0.3 < 5e-3, "achieved {e:.5}, wall asks 0.3");
}

#[test]
fn sticky_wall_carries_the_particle_with_its_motion_and_spin() {
    let (omega, drift) = (3.0, V3::new(0.05, 0.0, 0.0));
    let text = format!(
        "[simulation]\nduration = 10.0\ngravity = [0.0, 0.0, -9.81]\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\n\n\
         [[wall]]\ntype = \"disk\"\nradius = 0.2\nrestitution = 0.0\nangular-speed = {omega}\nvelocity = {}\n",
        material("m", "stiffness = 1.0e4\nrestitution = 0.5\nfriction = 0.5"),
        v(V3::new(0.1, 0.0, 0.02)),
        v(drift)
    );
    let mut s = sim(&text);
    let center = |t: f64| drift * t;
    // fall onto the disk (about 50 ms), then watch for 1 s
    s.steps((0.1 / s.dt) as u64).unwrap();
    let (t0, d0) = (s.time, s.particles.pos[0] - center(s.time));
    s.steps((1.0 / s.dt) as u64).unwrap();
    let (t1, d1) = (s.time, s.particles.pos[0] - center(s.time));
    let turned = d1.y.atan2(d1.x) - d0.y.atan2(d0.x);
    let want = (omega * (t1 - t0) + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    let turned = (turned + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU) - std::f64::consts::PI;
    println!("stuck particle: offset {:.9} -> {:.9} m, turned {turned:.9} rad (disk {want:.9})", d0.norm(), d1.norm());
    assert!((d1.norm() - d0.norm()).abs() < 1e-12, "the offset from the disk centre changed");
    assert!((turned - want).abs() < 1e-9, "turned {turned} rad, the disk {want}");
    assert!((d1.z - d0.z).abs() < 1e-12, "the particle left the disk's plane");
}

#[test]
fn destroying_wall_removes_exactly_one_particle() {
    let text = format!(
        "[simulation]\nduration = 10.0\ngravity = [0.0, 0.0, -9.81]\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, 0.05], [0.1, 0.0, 0.05], [0.2, 0.0, 0.05]]\n\n\
         [[wall]]\ntype = \"disk\"\norigin = [0.1, 0.0, 0.02]\nradius = 0.02\nrestitution = -1.0\n\
         [[wall]]\ntype = \"plane\"\n",
        material("m", "stiffness = 1.0e4\nrestitution = 0.5")
    );
    let mut s = sim(&text);
    assert_eq!(s.observe().particles, 3);
    s.steps((0.5 / s.dt) as u64).unwrap();
    let o = s.observe();
    let p = &s.particles;
    println!("after 0.5 s: {} particles, removed flags {:?}", o.particles, p.removed);
    assert_eq!(o.particles, 2, "exactly one particle must be removed");
    assert_eq!(p.removed, vec![false, true, false]);
    // the others fell past the disk's height and rest on the floor
    for i in [0, 2] {
        assert!((p.pos[i][2] - R).abs() < 1e-4, "particle {i} at z = {}", p.pos[i][2]);
    }
}

#[test]
fn a_removed_particle_is_no_obstacle_before_the_next_list_build() {
    // b falls 2.5 R behind a onto a destroying plane: when a is removed, b is a bit more than a
    // diameter above it, well inside the list's range, and the list is not rebuilt for the
    // removal; b must fall through a's place to the plane and be removed there too. With a still
    // a contact partner, b lands on it, bounces, and is not removed within the window.
    let text = format!(
        "[simulation]\nduration = 10.0\ndt = 1.0e-5\ngravity = [0.0, 0.0, -9.81]\nskin = {skin}\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [[0.0, 0.0, {za}], [0.0, 0.0, {zb}]]\nvelocities = [[0.0, 0.0, -1.0], [0.0, 0.0, -1.0]]\n\n\
         [[wall]]\ntype = \"plane\"\nrestitution = -1.0\n",
        material("m", "stiffness = 1.0e4\nrestitution = 0.5"),
        skin = 4.0 * R,
        za = 1.5 * R,
        zb = 4.0 * R,
    );
    let mut s = sim(&text);
    let mut removed_a_at = None;
    let mut builds_at_removal = 0;
    for _ in 0..2000 {
        s.step().unwrap();
        if removed_a_at.is_none() && s.particles.removed[0] {
            removed_a_at = Some(s.time);
            builds_at_removal = s.neighbor_builds();
            let gap = s.particles.pos[1][2] - s.particles.pos[0][2] - 2.0 * R;
            assert!(gap > 0.0 && gap < R, "b is {gap} m above a when a is removed: the test needs it close");
        }
        // above the plane's reach, only a (resting at z = R, its top at 2 R) could push b up
        if s.particles.pos[1][2] > 1.5 * R {
            assert!(s.particles.vel[1][2] < 0.0, "b was pushed up at t = {} s: the removed particle was still an obstacle", s.time);
        }
        if s.particles.removed[1] {
            break;
        }
    }
    let t_a = removed_a_at.expect("a reached the plane");
    println!(
        "a removed at {t_a:.5} s; b removed at {:.5} s; list builds {} at a's removal, {} at the end",
        s.time,
        builds_at_removal,
        s.neighbor_builds()
    );
    assert!(s.particles.removed[1], "b never reached the plane");
    assert!(s.time - t_a < 3.0 * R / 1.0, "b took {} s after a to reach the plane (free fall from 2.5 R at >= 1 m/s needs < 0.0125 s)", s.time - t_a);
}
