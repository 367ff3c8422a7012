//! Every wall primitive: a frictionless sphere sent along the expected normal onto a face, an
//! edge, a rim or a degenerate form rebounds with the requested restitution (0.5%, as the
//! normal-impact tests) straight back along that normal (angle below 1e-6 rad). The closest-point
//! code itself is checked against a brute-force sampler in `dem-core` (walls::closest).

use dem_core::V3;
use dem_suite::{material, run_through_contact, sim, v};

const R: f64 = 0.01;
const E: f64 = 0.6;

/// Sends the sphere at 0.5 m/s along -n onto the surface point c of `wall`.
fn bounce(name: &str, wall: &str, c: V3, n: V3) {
    let n = n.normalize();
    let x0 = c + n * (R * 1.05);
    let text = format!(
        "[simulation]\nduration = 1.0\n\n{}\n[[particles]]\nmaterial = \"m\"\nradius = {R}\npositions = [{}]\nvelocities = [{}]\n\n[[wall]]\n{wall}\n",
        material("m", &format!("stiffness = 1.0e5\nrestitution = {E}")),
        v(x0),
        v(-n * 0.5)
    );
    let mut s = sim(&text);
    let touched = run_through_contact(&mut s, 1_000_000);
    assert!(touched, "{name}: the sphere never touched the wall");
    let vel = s.particles.vel[0];
    let e = vel.norm() / 0.5;
    let angle = (vel.normalize().dot(&n)).clamp(-1.0, 1.0).acos();
    let rel = (e - E).abs() / E;
    println!("{name}: eps requested {E}, achieved {e:.5} (rel err {rel:.2e}), angle to the normal {angle:.2e} rad");
    assert!(rel < 5e-3, "{name}: eps requested {E}, achieved {e:.5} (rel err {rel:.2e})");
    assert!(angle < 1e-6, "{name}: rebound {angle:.2e} rad off the expected normal {n:?}");
}

#[test]
fn disk_face_rim_hole_and_point() {
    let w = "type = \"disk\"\norigin = [0.0, 0.0, 0.0]\norient = [0.0, 0.0, 1.0]\nradius = 0.1\nhole-radius = 0.03";
    bounce("disk face (top)", w, V3::new(0.06, 0.0, 0.0), V3::z());
    bounce("disk face (bottom)", w, V3::new(0.0, 0.06, 0.0), -V3::z());
    bounce("disk outer rim", w, V3::new(0.1, 0.0, 0.0), V3::new(1.0, 0.0, 0.3));
    bounce("disk hole rim", w, V3::new(0.0, 0.03, 0.0), V3::new(0.0, -1.0, 0.2));
    bounce("disk of zero radius (a point)", "type = \"disk\"\nradius = 0.0", V3::zeros(), V3::new(1.0, 1.0, 1.0));
}

#[test]
fn cylinders_inside_outside_rim_cone_ring_line() {
    let inf = "type = \"cylinder-infinite\"\norient = [0.0, 0.0, 1.0]\nradius = 0.1";
    bounce("infinite cylinder, inside", inf, V3::new(0.1, 0.0, 0.3), -V3::x());
    bounce("infinite cylinder, outside", inf, V3::new(0.0, -0.1, -0.2), -V3::y());
    bounce("infinite cylinder of zero radius (a line)", "type = \"cylinder-infinite\"\nradius = 0.0", V3::new(0.0, 0.0, 0.5), V3::y());
    let fin = "type = \"cylinder-finite\"\norient = [0.0, 0.0, 1.0]\nradius = 0.1\nlength = 0.2";
    bounce("finite cylinder, inside", fin, V3::new(-0.1, 0.0, 0.05), V3::x());
    bounce("finite cylinder, top rim", fin, V3::new(0.1, 0.0, 0.1), V3::z());
    bounce("finite cylinder, bottom rim from outside", fin, V3::new(0.0, 0.1, -0.1), V3::new(0.0, 1.0, -1.0));
    // a hopper: taper 0.5 narrows the radius to 0.05 at the bottom
    let (r, l, taper) = (0.1, 0.2, 0.5);
    let cone = format!("type = \"cylinder-finite\"\norient = [0.0, 0.0, 1.0]\nradius = {r}\nlength = {l}\ntaper = {taper}");
    let rho = r * (1.0 - 0.5 * taper);
    let inward = V3::new(-l, 0.0, r * taper); // perpendicular to the generator (l, 0, r taper), towards the axis
    bounce("tapered cylinder (hopper), inside", &cone, V3::new(rho, 0.0, 0.0), inward);
    bounce("finite cylinder of zero length (a ring)", "type = \"cylinder-finite\"\nradius = 0.1\nlength = 0.0", V3::new(0.0, 0.1, 0.0), V3::z());
}

#[test]
fn shell_inside_outside_and_lip() {
    let w = "type = \"shell\"\norient = [0.0, 0.0, 1.0]\nradius = 0.1\nopen-angle = 90.0";
    bounce("shell, inside the bowl", w, V3::new(0.0, 0.0, -0.1), V3::z());
    bounce("shell, outside", w, V3::new(0.1, 0.0, 0.0), V3::x());
    let lip = V3::new(0.1 * std::f64::consts::FRAC_PI_4.sin(), 0.0, 0.1 * std::f64::consts::FRAC_PI_4.cos());
    bounce("shell, lip from above", w, lip, V3::z());
    bounce("shell of zero radius (a point)", "type = \"shell\"\nradius = 0.0", V3::zeros(), V3::new(-1.0, 2.0, 0.5));
}

#[test]
fn triangle_and_rectangle_faces_edges_vertices_and_degenerate() {
    let tri = "type = \"triangle\"\norigin = [0.0, 0.0, 0.0]\nvertex1 = [0.2, 0.0, 0.0]\nvertex2 = [0.0, 0.2, 0.0]";
    bounce("triangle face", tri, V3::new(0.05, 0.05, 0.0), V3::z());
    bounce("triangle hypotenuse edge", tri, V3::new(0.1, 0.1, 0.0), V3::new(1.0, 1.0, 0.5));
    bounce("triangle vertex", tri, V3::new(0.2, 0.0, 0.0), V3::new(1.0, -0.5, -0.3));
    bounce(
        "triangle with a zero vector (a line)",
        "type = \"triangle\"\nvertex1 = [0.2, 0.0, 0.0]\nvertex2 = [0.0, 0.0, 0.0]",
        V3::new(0.1, 0.0, 0.0),
        V3::new(0.0, 1.0, 1.0),
    );
    let rect = "type = \"rectangle\"\norigin = [0.0, 0.0, 0.0]\nvertex1 = [0.2, 0.0, 0.0]\nvertex2 = [0.0, 0.1, 0.0]";
    bounce("rectangle face", rect, V3::new(0.15, 0.08, 0.0), -V3::z());
    bounce("rectangle far edge", rect, V3::new(0.1, 0.1, 0.0), V3::new(0.0, 1.0, 0.0));
    bounce(
        "rectangle of zero vectors (a point)",
        "type = \"rectangle\"\nvertex1 = [0.0, 0.0, 0.0]\nvertex2 = [0.0, 0.0, 0.0]",
        V3::zeros(),
        V3::new(0.3, 0.3, 1.0),
    );
}

#[test]
fn example_configuration_scene_loads_and_runs() {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/example-configuration.toml");
    let scene = dem_core::Scene::load(std::path::Path::new(path), &[]).unwrap_or_else(|e| panic!("{e}"));
    assert_eq!(scene.walls.len(), 5);
    let mut s = dem_core::Simulation::new(&scene);
    // 0.3 s: the grains reach the walls and the floor
    let steps = (0.3 / s.dt) as u64;
    s.steps(steps).unwrap();
    let o = s.observe();
    println!("after {steps} steps: {} contacts, max overlap {:.3e} m", o.contacts, o.max_overlap);
    assert!(o.contacts > 0, "the grains should have landed");
    assert!(o.max_overlap < 0.1 * 0.018, "overlap {:.3e} beyond 10% of the smallest radius", o.max_overlap);
    assert!(s.particles.pos.iter().all(|x| x[2] > 0.0), "a grain fell through the floor");
}
