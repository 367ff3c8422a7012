//! Triangle-mesh walls from STL (ASCII and binary) and OBJ: the three files of one cube give the
//! same closest points as the brute-force minimum over its twelve triangles (1e-12), a sphere
//! dropped on the top face rebounds with the material's restitution (0.5%) along the face
//! normal, and broken files are rejected with the file, the line and the key named.

use dem_core::walls::{Geometry, Wall};
use dem_core::V3;
use dem_suite::{material, run_through_contact, scratch, sim, v};

const CUBE_V: [[f64; 3]; 8] =
    [[0.0, 0.0, 0.0], [1.0, 0.0, 0.0], [1.0, 1.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [1.0, 0.0, 1.0], [1.0, 1.0, 1.0], [0.0, 1.0, 1.0]];
const CUBE_F: [[usize; 3]; 12] =
    [[0, 2, 1], [0, 3, 2], [4, 5, 6], [4, 6, 7], [0, 1, 5], [0, 5, 4], [1, 2, 6], [1, 6, 5], [2, 3, 7], [2, 7, 6], [3, 0, 4], [3, 4, 7]];

fn write_files(dir: &std::path::Path) {
    let mut ascii = String::from("solid cube\n");
    let mut binary = vec![0u8; 80];
    binary.extend_from_slice(&(CUBE_F.len() as u32).to_le_bytes());
    for f in CUBE_F {
        ascii += "  facet normal 0 0 0\n    outer loop\n";
        binary.extend_from_slice(&[0u8; 12]);
        for &k in &f {
            let p = CUBE_V[k];
            ascii += &format!("      vertex {} {} {}\n", p[0], p[1], p[2]);
            for c in p {
                binary.extend_from_slice(&(c as f32).to_le_bytes());
            }
        }
        ascii += "    endloop\n  endfacet\n";
        binary.extend_from_slice(&[0u8; 2]);
    }
    ascii += "endsolid cube\n";
    let mut obj = String::from("# cube\n");
    for p in CUBE_V {
        obj += &format!("v {} {} {}\n", p[0], p[1], p[2]);
    }
    // the faces as quads (fan-triangulated by the loader), with texture/normal slots
    for q in [[1, 4, 3, 2], [5, 6, 7, 8], [1, 2, 6, 5], [2, 3, 7, 6], [3, 4, 8, 7], [4, 1, 5, 8]] {
        obj += &format!("f {}/1/1 {}/1/1 {}/1/1 {}/1/1\n", q[0], q[1], q[2], q[3]);
    }
    std::fs::write(dir.join("cube-ascii.stl"), ascii).unwrap();
    std::fs::write(dir.join("cube-binary.stl"), binary).unwrap();
    std::fs::write(dir.join("cube.obj"), obj).unwrap();
}

fn mesh_scene(dir: &std::path::Path, file: &str, extra: &str) -> String {
    format!(
        "[simulation]\nduration = 1.0\n\n{}\n{extra}\n[[wall]]\ntype = \"mesh\"\nfile = \"{}\"\nscale = 0.1\n",
        material("m", "stiffness = 1.0e5\nrestitution = 0.6"),
        dir.join(file).display()
    )
}

#[test]
fn closest_points_match_the_triangles() {
    let dir = scratch("mesh-closest");
    write_files(&dir);
    // each triangle as a triangle wall anchored at its first vertex
    let anchored: Vec<Wall> = CUBE_F
        .iter()
        .map(|f| {
            let p = |k: usize| V3::from(CUBE_V[f[k]]) * 0.1;
            Wall::new("t", Geometry::Triangle { v1: p(1) - p(0), v2: p(2) - p(0) }, p(0), V3::z())
        })
        .collect();
    for file in ["cube-ascii.stl", "cube-binary.stl", "cube.obj"] {
        let particles = "[[particles]]\nmaterial = \"m\"\nradius = 0.001\npositions = [[0.5, 0.5, 0.5]]\n";
        let s = sim(&mesh_scene(&dir, file, particles));
        let mesh = &s.walls[0];
        let mut rng = dem_core::rng::Rng::new(3);
        for _ in 0..200 {
            let x = V3::new(rng.range(-0.1, 0.2), rng.range(-0.1, 0.2), rng.range(-0.1, 0.2));
            let got = mesh.closest(&x, 0.0, 1.0).expect("within reach");
            let best = anchored.iter().map(|w| w.closest(&x, 0.0, 1.0).unwrap().dist).fold(f64::INFINITY, f64::min);
            assert!((got.dist - best).abs() < 1e-12, "{file}: mesh distance {} against the triangles' {best}", got.dist);
        }
    }
}

#[test]
fn sphere_bounces_on_the_mesh_top_face() {
    let dir = scratch("mesh-bounce");
    write_files(&dir);
    for file in ["cube-ascii.stl", "cube-binary.stl", "cube.obj"] {
        let particles = format!(
            "[[particles]]\nmaterial = \"m\"\nradius = 0.01\npositions = [{}]\nvelocities = [{}]\n",
            v(V3::new(0.04, 0.06, 0.1105)),
            v(V3::new(0.0, 0.0, -0.5))
        );
        let mut s = sim(&mesh_scene(&dir, file, &particles));
        let touched = run_through_contact(&mut s, 100_000);
        let vel = s.particles.vel[0];
        let e = vel[2] / 0.5;
        println!("{file}: eps requested 0.6, achieved {e:.5}, sideways {:.2e} m/s", vel.xy().norm());
        assert!(touched && (e - 0.6).abs() / 0.6 < 5e-3, "{file}: eps requested 0.6, achieved {e:.5}");
        assert!(vel.xy().norm() < 1e-9, "{file}: the rebound left the face normal");
    }
}

#[test]
fn broken_mesh_files_are_rejected_with_file_and_line() {
    let dir = scratch("mesh-bad");
    let particles = "[[particles]]\nmaterial = \"m\"\nradius = 0.001\npositions = [[0.5, 0.5, 0.5]]\n";
    let cases: [(&str, &[u8], &str); 5] = [
        ("truncated.stl", &[0u8; 90], "binary STL declares 0 triangles"),
        ("empty.obj", b"# nothing\n", "the mesh has no triangles"),
        ("badindex.obj", b"v 0 0 0\nv 1 0 0\nv 0 1 0\nf 1 2 9\n", "line 4: face index 9"),
        ("badvertex.stl", b"solid x\n facet normal 0 0 1\n  outer loop\n   vertex 0 0 nan\n", "line 4"),
        ("shape.ply", b"ply\n", ".stl or .obj"),
    ];
    for (name, bytes, want) in cases {
        std::fs::write(dir.join(name), bytes).unwrap();
        let err = dem_core::Scene::parse(&mesh_scene(&dir, name, particles), "mesh.toml", &[]).unwrap_err().to_string();
        assert!(err.contains("`wall[0].file`") && err.contains(name) && err.contains(want), "{name}: {err}");
    }
    let err = dem_core::Scene::parse(&mesh_scene(&dir, "missing.stl", particles), "mesh.toml", &[]).unwrap_err().to_string();
    assert!(err.contains("cannot read") && err.contains("missing.stl"), "{err}");
}
