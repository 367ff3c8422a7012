//! Tumbler: a nearly half-filled (45%) drum (radius R = 10 diameters, length 8 diameters, both end disks turning
//! with it) rotating at Froude number Fr = Omega^2 R / g = 0.1 reaches a steady dynamic angle of
//! repose. The angle is measured from the bed's centre of mass: for a flat free surface through
//! the half-filled drum the centre of mass lies on the surface's normal, so the surface is
//! tilted by beta = atan(-x_com / -z_com). Checked: the means of beta over three half-turn
//! windows (ten samples each, after 1.5 turns) agree within 2 degrees and lie between 15 and 45 degrees (the range of glass
//! beads in the rolling regime; the comparison with Brucks et al. 2007 over Fr is issue 10's). The
//! drum's roughness comes from wall friction (mu = 0.5), not glued particles.

use dem_suite::sim;

/// Lattice blocks filling 45% of the drum (radii 1.9-2.1 mm, spacing 4.2 mm): the square
/// inscribed in the cross-section plus a two-row block on each of its sides.
fn fill() -> String {
    let block = |x0: f64, x1: f64, z0: f64, z1: f64| {
        format!(
            "[[particles]]\nmaterial = \"glass\"\nradius = {{ min = 1.9e-3, max = 2.1e-3 }}\n\
             lattice = {{ min = [{x0}, -0.0126, {z0}], max = [{x1}, 0.0126, {z1}], spacing = 4.2e-3 }}\n"
        )
    };
    let (a, b, c) = (0.0273, 0.0126, 0.0357);
    [block(-a, a, -a, a), block(-b, b, -c, -a), block(-b, b, a, c), block(-c, -a, -b, b), block(a, c, -b, b)].concat()
}

#[test]
fn half_filled_drum_at_froude_0_1_reaches_a_steady_angle() {
    let (r_drum, length, g): (f64, f64, f64) = (0.04, 0.032, 9.81);
    let omega = (0.1 * g / r_drum).sqrt();
    let text = format!(
        r#"
[simulation]
duration = 10.0
gravity = [0.0, 0.0, -{g}]
dt-fraction = 0.05
seed = 4

[[material]]
name = "glass"
density = 2500.0
stiffness = 1000.0
restitution = 0.5
friction = 0.5
rolling-friction = 0.05

{blocks}

[[wall]]
type = "cylinder-finite"
orient = [0.0, 1.0, 0.0]
radius = {r_drum}
length = {length}
angular-speed = {omega}

[[wall]]
type = "disk"
origin = [0.0, {h}, 0.0]
orient = [0.0, 1.0, 0.0]
radius = {r_drum}
angular-speed = {omega}

[[wall]]
type = "disk"
origin = [0.0, -{h}, 0.0]
orient = [0.0, 1.0, 0.0]
radius = {r_drum}
angular-speed = {omega}
"#,
        h = length / 2.0,
        blocks = fill()
    );
    let mut s = sim(&text);
    let period = std::f64::consts::TAU / omega;
    let angle = |s: &dem_core::Simulation| {
        let p = &s.particles;
        let m: f64 = p.mass.iter().sum();
        let (x, z) = (0..p.len()).fold((0.0, 0.0), |(x, z), i| (x + p.mass[i] * p.pos[i][0], z + p.mass[i] * p.pos[i][2]));
        (-x / m).atan2(-z / m).to_degrees()
    };
    // three windows of half a turn after 1.5 turns, ten samples each: the bed avalanches
    // intermittently, so single snapshots scatter by a few degrees around a steady mean
    let mut means = vec![];
    for w in 0..3 {
        let mut sum = 0.0;
        for k in 0..10 {
            let until = (1.5 + 0.5 * w as f64 + 0.05 * k as f64) * period;
            s.steps(((until - s.time) / s.dt).round() as u64).unwrap();
            sum += angle(&s);
        }
        let p = &s.particles;
        let inside = (0..p.len()).all(|i| {
            let x = p.pos[i];
            (x[0] * x[0] + x[2] * x[2]).sqrt() < r_drum && x[1].abs() < length / 2.0
        });
        assert!(inside, "a particle left the drum");
        means.push(sum / 10.0);
        println!("turns {:.1}-{:.1}: mean dynamic angle of repose {:.2} deg", 1.5 + 0.5 * w as f64, 2.0 + 0.5 * w as f64, sum / 10.0);
    }
    let (lo, hi) = means.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    println!("Fr = 0.1: {} particles, angle {:.2} deg (window means spread {:.2} deg)", s.particles.len(), means.iter().sum::<f64>() / 3.0, hi - lo);
    assert!(hi - lo < 2.0, "the mean angle is not steady: {means:?}");
    assert!(lo > 15.0 && hi < 45.0, "angle outside the rolling-regime range: {means:?}");
}
