//! The same scene and seed give bit-identical results with 1 thread and with 2: pair forces are
//! summed per particle in a fixed order, reductions are order-independent (max) or sequential.

use dem_suite::{bits, cli, scratch, sim};

const SCENE: &str = r#"
[simulation]
duration = 0.004
gravity = [0.0, 0.0, -9.81]
seed = 11

[output]
interval = 0.001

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
radius = { min = 0.4e-3, max = 0.6e-3 }
random = { region = { box = { min = [0.0, 0.0, 0.0], max = [0.02, 0.02, 0.02] } }, count = 2500 }
velocity = [0.05, 0.0, 2.0]

[[particles]]
material = "a"
radius = { min = 0.4e-3, max = 0.6e-3 }
random = { region = { box = { min = [0.0, 0.0, 0.0201], max = [0.02, 0.02, 0.04] } }, count = 2500 }
velocity = [-0.05, 0.0, -2.0]

[[wall]]
type = "plane"
orient = [0.0, 0.0, 1.0]
[[wall]]
type = "plane"
orient = [1.0, 0.0, 0.0]
[[wall]]
type = "plane"
origin = [0.02, 0.0, 0.0]
orient = [-1.0, 0.0, 0.0]
"#;

#[test]
fn state_is_bit_identical_for_1_and_2_threads() {
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut s = sim(SCENE);
            s.steps(6000).unwrap();
            (bits(&s), s.observe())
        })
    };
    let (a, oa) = run(1);
    let (b, ob) = run(2);
    assert!(oa.contacts > 200, "the test needs many contacts ({})", oa.contacts);
    assert_eq!(oa, ob, "observables differ between 1 and 2 threads");
    assert!(a == b, "state differs between 1 and 2 threads");
}

#[test]
fn cli_output_is_bit_identical_for_1_and_2_threads() {
    let dir = scratch("determinism");
    let scene = dir.join("det.toml");
    std::fs::write(&scene, SCENE).unwrap();
    let mut frames = vec![];
    for t in ["1", "2"] {
        let out = dir.join(format!("t{t}"));
        let (code, _, err) = cli(&["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", t, "--quiet"]);
        assert_eq!(code, 0, "dem-cli failed: {err}");
        let f = hdf5::File::open(out.join("det.h5")).unwrap();
        let mut all = vec![];
        for name in ["position", "velocity", "angular_velocity"] {
            let v: Vec<f64> = f.dataset(&format!("particles/all/{name}/value")).unwrap().read_raw().unwrap();
            all.extend(v.iter().map(|x| x.to_bits()));
        }
        let ke: Vec<f64> = f.dataset("observables/kinetic_energy/value").unwrap().read_raw().unwrap();
        assert_eq!(ke.len(), 5, "frames at t = 0, 1, 2, 3, 4 ms");
        frames.push(all);
    }
    assert!(frames[0] == frames[1], "HDF5 trajectories differ between --threads 1 and --threads 2");
}

/// The force modules too: self-gravity (tree), bonds formed on contact and van der Waals
/// cohesion give the same bits with 1 and 2 threads.
#[test]
fn force_modules_are_bit_identical_for_1_and_2_threads() {
    let text = SCENE.replace("seed = 11\n", "seed = 11\n[self-gravity]\nG = 1e-2\n[bonds]\nform = \"contact\"\ncapture-distance = 1e-5\nyoung-modulus = 1e6\nradius-ratio = 0.5\nmax-strain = 0.01\n[cohesion]\nhamaker = 1e-19\nmin-gap = 4e-10\nenergy-density = 1e3\n").replace("count = 2500", "count = 800");
    let run = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| {
            let mut s = sim(&text);
            s.steps(1200).unwrap();
            (bits(&s), s.observe())
        })
    };
    let (a, oa) = run(1);
    let (b, ob) = run(2);
    assert!(oa.bonds + oa.broken_bonds > 30, "the test needs bonds ({} formed)", oa.bonds + oa.broken_bonds);
    assert_eq!(oa, ob, "observables differ between 1 and 2 threads");
    assert!(a == b, "state differs between 1 and 2 threads");
}

/// The neighbour list only decides which pairs are tested, so the skin changes no bit: a run
/// whose skin is chosen at every build for the speeds of the moment (no `skin` given) and runs
/// with two fixed skins end in the same state, with different numbers of builds.
#[test]
fn state_does_not_depend_on_the_skin() {
    let run = |skin: &str| {
        let text = SCENE.replace("seed = 11\n", &format!("seed = 11\n{skin}\n")).replace("count = 2500", "count = 1200");
        let mut s = sim(&text);
        s.steps(8000).unwrap();
        (bits(&s), s.observe(), s.neighbor_builds())
    };
    let (a, oa, na) = run("");
    let (b, ob, nb) = run("skin = 0.6e-4");
    let (c, oc, nc) = run("skin = 3.0e-4");
    assert!(oa.contacts > 100, "the test needs many contacts ({})", oa.contacts);
    assert!(na != nb && nb != nc, "the lists should differ: {na}, {nb} and {nc} builds");
    assert_eq!(oa, ob);
    assert_eq!(oa, oc);
    assert!(a == b && a == c, "the state depends on the skin");
}

/// The vector paths (AVX-512, AVX2; `DEM_SIMD` picks one the machine has) and the scalar
/// code give the same bits: the CLI's frames of a pile with friction alone (the gathers' vector
/// springs) and with rolling resistance, at every level this machine runs and at its default
/// (which may mix two: AVX2 gathers with AVX-512 arithmetic on AMD), against `off`.
#[test]
fn cli_output_is_bit_identical_for_every_vector_level() {
    let dir = scratch("vector-levels");
    let levels = ["off", "avx2", "avx512", "default"];
    for (law, text) in [
        ("friction", SCENE.replace("rolling-friction = 0.05\n", "").replace("twisting-friction = 0.05\n", "")),
        ("rolling", SCENE.replace("twisting-friction = 0.05\n", "")),
    ] {
        let text = text.replace("count = 2500", "count = 1500").replace("duration = 0.004", "duration = 0.003");
        let scene = dir.join(format!("{law}.toml"));
        std::fs::write(&scene, &text).unwrap();
        let mut frames: Vec<(String, Vec<u64>)> = vec![];
        for level in levels {
            let out = dir.join(format!("{law}-{level}"));
            let mut cmd = std::process::Command::new(dem_suite::cli_path());
            cmd.args(["run", scene.to_str().unwrap(), "--out", out.to_str().unwrap(), "--threads", "2"]).env_remove("DEM_SIMD");
            if level != "default" {
                cmd.env("DEM_SIMD", level);
            }
            let run = cmd.output().expect("run dem-cli");
            let (stdout, stderr) = (String::from_utf8_lossy(&run.stdout), String::from_utf8_lossy(&run.stderr));
            assert!(run.status.success(), "dem-cli failed at DEM_SIMD={level}: {stderr}");
            // the summary names the levels used: the one asked for, or the best the machine has
            // (`vectors avx2;`), or by default perhaps two (`vectors avx2 (arithmetic avx512);`)
            let used = stdout.split("vectors ").nth(1).and_then(|r| r.split(';').next()).expect("summary names the vectors");
            if frames.iter().any(|(u, _)| u == used) {
                continue; // capped to a level already run
            }
            let f = hdf5::File::open(out.join(format!("{law}.h5"))).unwrap();
            let mut all = vec![];
            for name in ["position", "velocity", "angular_velocity"] {
                let v: Vec<f64> = f.dataset(&format!("particles/all/{name}/value")).unwrap().read_raw().unwrap();
                all.extend(v.iter().map(|x| x.to_bits()));
            }
            frames.push((used.to_string(), all));
        }
        eprintln!("{law}: levels run here: {:?}", frames.iter().map(|(l, _)| l.as_str()).collect::<Vec<_>>());
        for (level, bits) in &frames[1..] {
            assert!(*bits == frames[0].1, "{law}: the frames at DEM_SIMD={level} differ from the scalar code's");
        }
    }
}
