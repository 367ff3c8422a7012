//! Helpers shared by the physics tests: scenes from TOML text, and small measurements.

use dem_core::{Scene, Simulation, V3};

/// Parses scene text (panicking with the rendered errors: a test's own scene must be valid).
pub fn scene(text: &str) -> Scene {
    Scene::parse(text, "test.toml", &[]).unwrap_or_else(|e| panic!("test scene invalid:\n{e}"))
}

/// A simulation of scene text.
pub fn sim(text: &str) -> Simulation {
    Simulation::new(&scene(text))
}

/// The bits of every position, velocity and angular velocity, for bit-for-bit comparisons.
pub fn bits(s: &Simulation) -> Vec<u64> {
    let p = &s.particles;
    p.pos.iter().chain(&p.vel).chain(&p.omega).flat_map(|v| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>()).collect()
}

/// The median of some measurements (the upper of the two middle ones for an even count).
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

/// Formats a vector for TOML.
pub fn v(x: V3) -> String {
    format!("[{:e}, {:e}, {:e}]", x[0], x[1], x[2])
}

/// One material block.
pub fn material(name: &str, extra: &str) -> String {
    format!("[[material]]\nname = \"{name}\"\ndensity = 2500.0\n{extra}\n")
}

/// Path of the `dem-cli` binary built beside the test (the test script builds it first).
pub fn cli_path() -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let dir = exe.parent().and_then(|d| d.parent()).expect("target directory");
    let bin = dir.join(if cfg!(windows) { "dem-cli.exe" } else { "dem-cli" });
    assert!(bin.exists(), "{} is missing: build it first with `cargo build --release -p dem-cli` (./test.sh does)", bin.display());
    bin
}

/// Runs `dem-cli` with arguments; returns (exit code, stdout, stderr).
pub fn cli(args: &[&str]) -> (i32, String, String) {
    let out = std::process::Command::new(cli_path()).args(args).output().expect("run dem-cli");
    (out.status.code().unwrap_or(-1), String::from_utf8_lossy(&out.stdout).into_owned(), String::from_utf8_lossy(&out.stderr).into_owned())
}

/// A fresh scratch directory under the target directory.
pub fn scratch(name: &str) -> std::path::PathBuf {
    let exe = std::env::current_exe().expect("test executable path");
    let d = exe.parent().and_then(|d| d.parent()).expect("target directory").join("test-scratch").join(name);
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).expect("create scratch directory");
    d
}

/// Steps until a contact has begun and every contact has ended again (at most `max_steps`);
/// returns whether a contact happened.
pub fn run_through_contact(s: &mut Simulation, max_steps: u64) -> bool {
    let mut touched = false;
    for _ in 0..max_steps {
        s.step().expect("step");
        let c = s.observe().contacts;
        touched |= c > 0;
        if touched && c == 0 {
            break;
        }
    }
    touched
}

/// n points uniform in the unit ball (rejection sampling from the scene RNG).
pub fn uniform_ball(n: usize, seed: u64) -> Vec<V3> {
    let mut rng = dem_core::rng::Rng::new(seed);
    let mut out = Vec::with_capacity(n);
    while out.len() < n {
        let x = V3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), rng.range(-1.0, 1.0));
        if x.norm() <= 1.0 {
            out.push(x);
        }
    }
    out
}

/// The elastic (restitution 1), frictionless pile of tests/conservation.rs and the stress bench:
/// a touching 7 x 7 x 7 lattice of 1.1 mm spheres in a box under gravity, which compresses under
/// its weight and keeps ringing.
pub fn elastic_pile(integrator: &str, duration: f64) -> String {
    format!(
        "[simulation]\nintegrator = \"{integrator}\"\ndt = \"auto\"\nduration = {duration}\ngravity = [0.0, 0.0, -9.81]\nseed = 3\n\n{}\n\
         [[particles]]\nmaterial = \"m\"\nradius = 1.1e-3\n\
         lattice = {{ min = [0.0, 0.0, 0.0], max = [0.0154, 0.0154, 0.0154], spacing = 2.2e-3 }}\n\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 0.0, 1.0]\n\
         [[wall]]\ntype = \"plane\"\norient = [1.0, 0.0, 0.0]\n\
         [[wall]]\ntype = \"plane\"\norigin = [0.0154, 0.0, 0.0]\norient = [-1.0, 0.0, 0.0]\n\
         [[wall]]\ntype = \"plane\"\norient = [0.0, 1.0, 0.0]\n\
         [[wall]]\ntype = \"plane\"\norigin = [0.0, 0.0154, 0.0]\norient = [0.0, -1.0, 0.0]\n",
        material("m", "stiffness = 2.0e3\nrestitution = 1.0")
    )
}
