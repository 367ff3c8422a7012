//! The batched pair pass (Hooke or Hertz, tangential spring or none, rolling spring or none, no
//! twisting resistance) gives bit-for-bit the scalar pass's results: every position, velocity and spin,
//! after thousands of steps of collisions, lasting contacts and Coulomb overflows, for each
//! overflow rule, with and without friction and rolling resistance, in a periodic box, with two
//! materials of different laws and with one, and with particles removed between neighbour builds. One
//! differing bit anywhere fails the test. Each call runs many steps, so that the batched pass mostly
//! takes the reach records the last particle pass wrote (a stale one could lose contacts).

use dem_suite::{bits, sim};

/// Two streams of polydisperse spheres of two materials colliding head-on above a floor and
/// between side walls; `extra` goes into `[simulation]`, `fric` into both materials.
fn streams(extra: &str, fric: &str, domain: &str, walls: &str) -> String {
    format!(
        r#"
[simulation]
duration = 1.0
gravity = [0.0, 0.0, -9.81]
seed = 5
{extra}
{domain}

[[material]]
name = "a"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
tangential-damping = 0.5
{fric}

[[material]]
name = "b"
density = 1500.0
stiffness = 3000.0
restitution = 0.8
{fric}

[[particles]]
material = "a"
radius = {{ min = 0.3e-3, max = 0.7e-3 }}
random = {{ region = {{ box = {{ min = [0.0, 0.0, 0.001], max = [0.015, 0.015, 0.012] }} }}, count = 700 }}
velocity = [0.3, 0.0, 1.5]

[[particles]]
material = "b"
radius = {{ min = 0.3e-3, max = 0.7e-3 }}
random = {{ region = {{ box = {{ min = [0.0, 0.0, 0.0122], max = [0.015, 0.015, 0.024] }} }}, count = 700 }}
velocity = [-0.3, 0.0, -1.5]
{walls}
"#
    )
}

const BOX: &str = r#"
[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
[[wall]]
type = "plane"
orient = [1.0, 0.0, 0.0]
[[wall]]
type = "plane"
origin = [0.015, 0.0, 0.0]
orient = [-1.0, 0.0, 0.0]
"#;

/// Runs the scene with the batched and with the scalar pass; returns the contacts seen.
fn agree(text: &str, steps: u64) -> u64 {
    let run = |batched: bool| {
        let mut s = sim(text);
        s.set_batched_pairs(batched);
        let mut contacts = 0;
        for _ in 0..10 {
            s.steps(steps / 10).unwrap();
            contacts += s.observe().contacts;
        }
        (bits(&s), contacts, s.kernel_name())
    };
    let (a, ca, name) = run(true);
    let (b, cb, _) = run(false);
    let differing = a.iter().zip(&b).filter(|(x, y)| x != y).count();
    println!("{name}: {ca} contacts sampled, {differing} of {} numbers differ", a.len());
    assert_eq!(a.len(), b.len());
    assert_eq!(differing, 0, "{name}: the batched pair pass differs from the scalar one");
    assert_eq!(ca, cb);
    ca
}

#[test]
fn friction_with_truncation_agrees_bit_for_bit() {
    let c = agree(&streams("", "friction = 0.5", "", BOX), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

#[test]
fn friction_with_reset_agrees_bit_for_bit() {
    let c = agree(&streams("friction-overflow = \"reset\"", "friction = 0.3", "", BOX), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

#[test]
fn rolling_resistance_agrees_bit_for_bit() {
    let c = agree(&streams("", "friction = 0.5\nrolling-friction = 0.1", "", BOX), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

/// Hertz contacts instead of Hooke's (the stiffness keys replaced by elastic moduli).
fn hertz(text: &str) -> String {
    text.replace("stiffness = 2000.0", "normal = \"hertz\"\nyoung-modulus = 2.0e6\npoisson-ratio = 0.3")
        .replace("stiffness = 3000.0", "normal = \"hertz\"\nyoung-modulus = 3.0e6\npoisson-ratio = 0.25")
}

#[test]
fn hertz_with_friction_and_rolling_agrees_bit_for_bit() {
    let c = agree(&hertz(&streams("", "friction = 0.5\nrolling-friction = 0.1", "", BOX)), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

#[test]
fn hertz_frictionless_agrees_bit_for_bit() {
    let c = agree(&hertz(&streams("", "", "", BOX)), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

#[test]
fn frictionless_periodic_box_agrees_bit_for_bit() {
    let domain = "[domain]\nmin = [0.0, 0.0, 0.0]\nmax = [0.015, 0.015, 0.03]\nperiodic = [true, true, false]";
    let floor = "[[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n";
    let c = agree(&streams("", "", domain, floor), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

#[test]
fn removals_between_list_builds_agree_bit_for_bit() {
    // a destroying side plane, which the lower stream drifts into: grains are removed while the
    // neighbour list still holds them
    let walls = format!("{BOX}[[wall]]\ntype = \"plane\"\norigin = [0.0135, 0.0, 0.0]\norient = [-1.0, 0.0, 0.0]\nrestitution = -1.0\n");
    let text = streams("", "friction = 0.5", "", &walls);
    let c = agree(&text, 15000);
    let mut s = sim(&text);
    s.steps(15000).unwrap();
    let left = s.observe().particles;
    println!("{left} of 1400 particles left");
    assert!(left < 1400, "the destroying floor must remove grains");
    assert!(c > 300, "the streams must collide");
}

/// The streams with material "a" alone (the pair table holds one entry, which the vector fetch
/// broadcasts instead of gathering).
fn one_material(text: &str) -> String {
    let start = text.find("[[material]]\nname = \"b\"").expect("material b");
    let end = start + text[start..].find("[[particles]]").expect("particles after material b");
    let text = format!("{}{}", &text[..start], &text[end..]);
    assert_eq!(text.matches("[[material]]").count(), 1);
    text.replace("material = \"b\"", "material = \"a\"")
}

#[test]
fn one_material_agrees_bit_for_bit() {
    let c = agree(&one_material(&streams("", "friction = 0.5\nrolling-friction = 0.05", "", BOX)), 15000);
    assert!(c > 300, "the streams must collide and pile up");
}

/// Pairs of a sphere at rest and one approaching it at 2 m/s, with gaps from a tenth of the
/// distance the mover covers in a step to twice it: the contacts that begin within the first
/// steps' windows, which the batched pass must keep by each pair's own speeds (half the mover's
/// reach, the resting sphere adding none) as the scalar pass does.
#[test]
fn contacts_beginning_within_a_step_agree_bit_for_bit() {
    let (r, v, dt) = (0.5e-3, 2.0, 1.0e-6);
    let (mut rest, mut movers) = (vec![], vec![]);
    for k in 1..=20 {
        let (y, gap) = (4.0 * r * k as f64, 0.1 * k as f64 * v * dt);
        rest.push(format!("[0.0, {y:.9e}, 0.0]"));
        movers.push(format!("[{:.12e}, {y:.9e}, 0.0]", -(2.0 * r + gap)));
    }
    let text = format!(
        r#"
[simulation]
dt = {dt:e}
duration = 1.0
gravity = [0.0, 0.0, 0.0]

[[material]]
name = "a"
density = 2500.0
stiffness = 2000.0
restitution = 0.5
friction = 0.5

[[particles]]
material = "a"
radius = {r:e}
positions = [{}]

[[particles]]
material = "a"
radius = {r:e}
positions = [{}]
velocity = [{v:e}, 0.0, 0.0]
"#,
        rest.join(", "),
        movers.join(", ")
    );
    let c = agree(&text, 20);
    assert!(c >= 10, "the pairs must come into contact within the first steps");
}

/// The wall contacts, which the batched kernel computes in the pair pass's lanes: the streams
/// on an oscillating floor inside a spinning cylinder (its surface moving under the grains),
/// under a spinning tapered cone, a tilted rectangle and a spinning shell, with friction and
/// rolling resistance, each of Hooke's and Hertz's law.
#[test]
fn moving_and_curved_walls_agree_bit_for_bit() {
    let walls = r#"
[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
oscillation-amplitude = 2.0e-4
oscillation-frequency = 40.0
[[wall]]
type = "cylinder-finite"
origin = [0.0075, 0.0075, 0.015]
orient = [0.0, 0.0, 1.0]
radius = 0.0115
length = 0.03
angular-speed = 20.0
[[wall]]
type = "cylinder-finite"
origin = [0.0075, 0.0075, 0.028]
orient = [0.0, 0.0, 1.0]
radius = 0.0115
length = 0.006
taper = 0.5
angular-speed = -20.0
[[wall]]
type = "rectangle"
origin = [0.0075, 0.0075, 0.0265]
vertex1 = [-0.004, 0.004, 0.001]
vertex2 = [0.004, 0.004, -0.001]
[[wall]]
type = "shell"
origin = [0.0075, 0.0075, 0.029]
radius = 0.002
angular-speed = -30.0
"#;
    let fric = "friction = 0.5\nrolling-friction = 0.05";
    for text in [streams("", fric, "", walls), hertz(&streams("", fric, "", walls))] {
        let c = agree(&text, 15000);
        assert!(c > 300, "the streams must collide and pile up");
    }
}
