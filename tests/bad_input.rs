//! Bad input: each class of error gives a message that names the file, line, column and key and
//! says what would be valid, exits with status 2, and never panics.

use dem_suite::{cli, scratch};

const GOOD: &str = r#"[simulation]
dt = "auto"
duration = 0.001

[[material]]
name = "glass"
density = 2500.0
stiffness = 2000.0
restitution = 0.5

[[particles]]
material = "glass"
radius = 0.5e-3
positions = [[0.0, 0.0, 0.001], [0.0, 0.0, 0.003]]

[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
"#;

/// Writes `text` as a scene, runs `dem-cli check` and `dem-cli run` on it, and checks both fail
/// with status 2 and a message containing every `expect` string.
fn rejects(name: &str, text: &str, expect: &[&str]) {
    let dir = scratch(&format!("bad-{name}"));
    let path = dir.join(format!("{name}.toml"));
    std::fs::write(&path, text).unwrap();
    for args in [vec!["check", path.to_str().unwrap()], vec!["run", path.to_str().unwrap(), "--out", dir.to_str().unwrap()]] {
        let cmd = args[0];
        let (code, _, err) = cli(&args);
        assert_eq!(code, 2, "{name} ({cmd}): exit status {code}, stderr:\n{err}");
        assert!(!err.contains("panicked"), "{name} ({cmd}) panicked:\n{err}");
        for e in expect {
            assert!(err.contains(e), "{name} ({cmd}): message lacks {e:?}:\n{err}");
        }
    }
    assert!(!dir.join(format!("{name}.h5")).exists(), "{name}: no output may be written for a rejected scene");
}

#[test]
fn the_good_scene_is_accepted() {
    let dir = scratch("good");
    let path = dir.join("good.toml");
    std::fs::write(&path, GOOD).unwrap();
    let (code, out, err) = cli(&["check", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("particles        2"), "{out}");
}

#[test]
fn unknown_key_names_line_column_and_suggests() {
    let text = GOOD.replace("restitution = 0.5", "restitusion = 0.5");
    rejects("unknown-key", &text, &["unknown key `restitusion` in [[material]]", "unknown-key.toml:9:1", "did you mean `restitution`?"]);
}

#[test]
fn unknown_section_key_lists_valid_keys() {
    let text = GOOD.replace("duration = 0.001", "duration = 0.001\nthreads = 4");
    rejects("unknown-sim-key", &text, &["unknown key `threads` in [simulation]", ":4:1", "valid keys here:", "`duration`"]);
}

#[test]
fn negative_radius() {
    let text = GOOD.replace("radius = 0.5e-3", "radius = -0.5e-3");
    rejects("negative-radius", &text, &["`particles[0].radius`", "positive radius", "negative-radius.toml:13:10"]);
}

#[test]
fn restitution_above_one() {
    let text = GOOD.replace("restitution = 0.5", "restitution = 1.5");
    rejects("restitution", &text, &["`material[0].restitution`", "must be in [0, 1]", "restitution.toml:9:15"]);
}

#[test]
fn overlapping_particles() {
    let text = GOOD.replace("[0.0, 0.0, 0.003]", "[0.0, 0.0, 0.0015]");
    rejects("overlap", &text, &["overlap at the start", "particles 0 and 1", "overlap-tolerance"]);
}

#[test]
fn dt_too_large_names_the_largest_safe_value() {
    let text = GOOD.replace("dt = \"auto\"", "dt = 1.0e-4");
    rejects("dt", &text, &["`simulation.dt`", "largest safe value is", "dt.toml:2:6"]);
}

#[test]
fn unknown_material_suggests_the_defined_one() {
    let text = GOOD.replace("material = \"glass\"", "material = \"glas\"");
    rejects("material", &text, &["no material named \"glas\"", "did you mean \"glass\"?", "material.toml:12:12"]);
}

#[test]
fn negative_count_says_a_whole_number() {
    let text = GOOD.replace("duration = 0.001", "duration = 0.001\nsort-every = -5");
    rejects("count", &text, &["expected a whole number >= 0", "count.toml:4:14", "sort-every = -5"]);
}

#[test]
fn wrong_type() {
    let text = GOOD.replace("density = 2500.0", "density = \"heavy\"");
    rejects("type", &text, &["invalid type", "type.toml:7:11"]);
}

#[test]
fn syntax_error() {
    let text = GOOD.replace("density = 2500.0", "density = 2500.0 kg");
    rejects("syntax", &text, &["syntax.toml:7:"]);
}

#[test]
fn several_errors_are_reported_together() {
    let text = GOOD
        .replace("restitution = 0.5", "restitution = -1.0")
        .replace("radius = 0.5e-3", "radius = 0.0")
        .replace("duration = 0.001", "duration = -1.0");
    rejects("several", &text, &["`simulation.duration`", "`material[0].restitution`", "`particles[0].radius`"]);
}

#[test]
fn missing_file() {
    let (code, _, err) = cli(&["run", "/nonexistent/scene.toml"]);
    assert_eq!(code, 2);
    assert!(err.contains("/nonexistent/scene.toml") && err.contains("cannot read the scene file"), "{err}");
}

#[test]
fn bad_override() {
    let dir = scratch("override");
    let path = dir.join("o.toml");
    std::fs::write(&path, GOOD).unwrap();
    let (code, _, err) = cli(&["check", path.to_str().unwrap(), "--set", "simulation.dt=-1"]);
    assert_eq!(code, 2, "{err}");
    assert!(err.contains("`simulation.dt`") && err.contains("positive number of seconds"), "{err}");
    let (code, out, err) = cli(&["check", path.to_str().unwrap(), "--set", "material.0.restitution=0.9"]);
    assert_eq!(code, 0, "{err}");
    assert!(out.contains("contact duration"), "{out}");
}

#[test]
fn zero_orientation_vector() {
    let text = GOOD.replace("orient = [0.0, 0.0, 1.0]", "orient = [0.0, 0.0, 0.0]");
    rejects("orient", &text, &["`wall[0].orient`", "non-zero vector"]);
}

#[test]
fn unknown_wall_type_and_misplaced_wall_key() {
    let text = GOOD.replace("type = \"plane\"", "type = \"cylindre\"");
    rejects("wall-type", &text, &["`wall[0].type`", "\"cylindre\" is not a wall type", "did you mean \"cylinder-infinite\" or \"cylinder-finite\"?"]);
    let text = GOOD.replace("type = \"plane\"", "type = \"disk\"\nradius = 0.1\nlength = 0.2");
    rejects("wall-key", &text, &["`wall[0].length`", "does not apply to a \"disk\" wall", "radius, hole-radius"]);
}

#[test]
fn closed_stdout_is_not_a_panic() {
    // `dem-cli check scene | head -1` closes the pipe early; the CLI must not panic on it (the
    // settle scene takes long enough to load that the pipe is closed before the first line)
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/scenes/settle.toml");
    let mut child = std::process::Command::new(dem_suite::cli_path())
        .args(["check", path])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!err.contains("panicked"), "{err}");
}

const HARD: &str = r#"[simulation]
integrator = "hard"
duration = 0.01

[[material]]
name = "glass"
density = 2500.0
restitution = 0.9

[[particles]]
material = "glass"
radius = 0.5e-3
positions = [[0.0, 0.0, 0.001], [0.0, 0.0, 0.0019]]

[[wall]]
type = "plane"
"#;

#[test]
fn hard_spheres_overlapping_at_the_start_are_named() {
    rejects("hard-overlap", HARD, &["hard-overlap.toml:10:1", "particles 0 and 1", "separate-overlaps = true"]);
    // a ball sunk into the floor
    let sunk = HARD.replace("[0.0, 0.0, 0.0019]", "[0.0, 0.0, 0.0003]");
    rejects("hard-wall-overlap", &sunk, &["particle 1", "wall `wall[0]`", "separate-overlaps"]);
}

#[test]
fn separate_overlaps_pushes_hard_spheres_apart() {
    let text = HARD.replace("duration = 0.01", "duration = 0.01\nseparate-overlaps = true");
    let dir = scratch("hard-separate");
    let path = dir.join("sep.toml");
    std::fs::write(&path, &text).unwrap();
    let (code, out, err) = cli(&["check", path.to_str().unwrap()]);
    assert_eq!(code, 0, "{out}{err}");
    let s = dem_core::Scene::parse(&text, "sep.toml", &[]).expect("valid after separation");
    let d = (s.particles.pos[0] - s.particles.pos[1]).norm();
    assert!(d >= 1e-3, "centres {d} apart, diameter 1e-3");
    assert!(s.particles.pos.iter().all(|x| x[2] >= 0.5e-3), "above the floor: {:?}", s.particles.pos);
}

#[test]
fn hard_sphere_keys_are_checked() {
    let base = HARD.replace("[0.0, 0.0, 0.0019]", "[0.0, 0.0, 0.003]");
    rejects(
        "hard-et",
        &base.replace("restitution = 0.9", "restitution = 0.9\ntangential-restitution = 1.5"),
        &["material[0].tangential-restitution", "[-1, 1]"],
    );
    rejects("hard-collapse", &base.replace("duration = 0.01", "duration = 0.01\ncollapse-speed = -1.0"), &["simulation.collapse-speed", ">= 0"]);
    rejects(
        "hard-collapse-et",
        &base.replace("duration = 0.01", "duration = 0.01\ncollapse-tangential-restitution = 2.0"),
        &["simulation.collapse-tangential-restitution", "[-1, 1]"],
    );
    rejects(
        "soft-collapse-et",
        &GOOD.replace("duration = 0.001", "duration = 0.001\ncollapse-tangential-restitution = 0.5"),
        &["simulation.collapse-tangential-restitution", "integrator = \"hard\""],
    );
    rejects(
        "soft-collapse",
        &GOOD.replace("duration = 0.001", "duration = 0.001\ncollapse-speed = 0.01"),
        &["simulation.collapse-speed", "integrator = \"hard\""],
    );
    rejects(
        "hard-random-velocity",
        &base.replace("positions = [", "random-velocity = { speed = 1.0 }\nvelocities = [[0.0, 0.0, 0.0], [0.0, 0.0, 0.0]]\npositions = ["),
        &["particles[0].random-velocity", "not both"],
    );
    // the hybrid's soft contacts need a stiffness; its threshold is a fraction of a radius
    rejects("hybrid-no-stiffness", &base.replace("\"hard\"", "\"hybrid\""), &["material[0].name", "needs `stiffness`"]);
    rejects(
        "hybrid-overlap",
        &GOOD.replace("duration = 0.001", "duration = 0.001\nintegrator = \"hybrid\"\nhybrid-overlap = 0.5"),
        &["simulation.hybrid-overlap", "(0, 0.2]"],
    );
    rejects(
        "soft-hybrid-overlap",
        &GOOD.replace("duration = 0.001", "duration = 0.001\nhybrid-overlap = 0.01"),
        &["simulation.hybrid-overlap", "integrator = \"hybrid\""],
    );
    rejects(
        "soft-hybrid-substeps",
        &GOOD.replace("duration = 0.001", "duration = 0.001\nhybrid-substeps = true"),
        &["simulation.hybrid-substeps", "integrator = \"hybrid\""],
    );
    rejects(
        "hybrid-substeps-type",
        &GOOD.replace("duration = 0.001", "duration = 0.001\nintegrator = \"hybrid\"\nhybrid-substeps = 2"),
        &["hybrid-substeps", "bool"],
    );
}

#[test]
fn force_module_keys_are_checked() {
    let text = format!(
        "{GOOD}\n[self-gravity]\ntheta = 1.5\nmethod = \"fmm\"\nsoftening = -1.0\n\n[bonds]\nyoung-modulus = -1.0\nmax-strain = 0.0\nform = \"later\"\n\n[cohesion]\nhamaker = 4.3e-20\n"
    );
    rejects(
        "force-modules",
        &text,
        &[
            "self-gravity.theta",
            "(0, 1]",
            "self-gravity.method",
            "\"direct\"",
            "self-gravity.softening",
            "bonds.young-modulus",
            "bonds.max-strain",
            "bonds.form",
            "\"contact\"",
            "cohesion.hamaker",
            "min-gap",
        ],
    );
    let periodic = GOOD.replace("duration = 0.001\n", "duration = 0.001\n[self-gravity]\n")
        + "\n[domain]\nmin = [-0.01, -0.01, 0.0]\nmax = [0.01, 0.01, 0.01]\nperiodic = [true, true, false]\n";
    rejects("gravity-periodic", &periodic, &["self-gravity", "open domain", "Ewald"]);
    let hard_bonds = GOOD.replace("dt = \"auto\"\n", "integrator = \"hard\"\n") + "\n[bonds]\nyoung-modulus = 1e6\nmax-strain = 0.01\n";
    rejects("hard-bonds", &hard_bonds, &["bonds", "soft-sphere"]);
}

#[test]
fn insert_keys_are_checked() {
    let block = "\n[[insert]]\nmaterial = \"sand\"\nradius = -1.0\nregion = { box = { min = [0.0, 0.0, 0.0], max = [0.0001, 0.01, 0.01] } }\nrate = 0.0\ncount = 0\nevery = -1.0\n";
    let text = format!("{GOOD}{block}");
    rejects(
        "insert",
        &text,
        &["insert[0].material", "no material named \"sand\"", "insert[0].rate", "particles per second", "insert[0].count", "insert[0].every"],
    );
    let mat = GOOD.lines().find_map(|l| l.strip_prefix("name = \"").and_then(|r| r.strip_suffix('"'))).expect("GOOD names a material");
    let text = format!(
        "{GOOD}{}",
        block
            .replace("\"sand\"", &format!("\"{mat}\""))
            .replace("rate = 0.0", "rate = 10.0")
            .replace("count = 0", "count = 5")
            .replace("every = -1.0", "every = 0.01")
    );
    rejects("insert-radius", &text, &["insert[0].radius"]);
    let text = text.replace("radius = -1.0", "radius = 1.0e-3");
    rejects("insert-region", &text, &["insert[0].region.box.max", "wider than the largest diameter"]);
    let cone = text.replace(
        "region = { box = { min = [0.0, 0.0, 0.0], max = [0.0001, 0.01, 0.01] } }",
        "region = { cylinder = { origin = [0.0, 0.0, 0.0], orient = [0.0, 0.0, 0.0], radius = 0.01, length = 0.001, taper = 1.0 } }",
    );
    rejects("insert-cylinder", &cone, &["insert[0].region.cylinder.orient", "insert[0].region.cylinder.taper", "insert[0].region.cylinder.length"]);
    let shell =
        cone.replace("orient = [0.0, 0.0, 0.0], radius = 0.01, length = 0.001, taper = 1.0", "radius = 0.01, length = 0.01, hole-radius = 0.0095");
    rejects("insert-shell", &shell, &["insert[0].region.cylinder.hole-radius", "thicker than the largest diameter"]);
    let both = text.replace("region = { box =", "region = { sphere = { center = [0.0, 0.0, 0.0], radius = 0.01 }, box =");
    rejects("insert-two-regions", &both, &["insert[0].region", "one of them"]);
}

#[test]
fn glued_particles_name_a_wall() {
    let text =
        GOOD.replace("radius = 0.5e-3\n", "radius = 0.5e-3\nglued-to = \"drum\"\n").replace("type = \"plane\"", "name = \"floor\"\ntype = \"plane\"");
    rejects("glued-to", &text, &["particles[0].glued-to", "names no wall (`drum`)", "walls: `floor`"]);
}

#[test]
fn lattice_spacing_below_a_diameter_names_the_smallest_valid_one() {
    let text = GOOD.replace(
        "positions = [[0.0, 0.0, 0.001], [0.0, 0.0, 0.003]]",
        "lattice = { min = [0.0, 0.0, 0.0], max = [0.01, 0.01, 0.01], spacing = 1.0e-3, jitter = 0.1 }",
    );
    assert_ne!(text, GOOD, "GOOD's positions line changed: update this test");
    // 1 mm less twice 10% is 0.8 mm, below the 1 mm diameter; the smallest valid spacing is 1.25 mm
    rejects("lattice-spacing", &text, &["particles[0].lattice.spacing", "smaller than the largest diameter 0.001", "at least 0.00125"]);
}
