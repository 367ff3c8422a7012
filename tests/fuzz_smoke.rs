//! A short, deterministic fuzz run on stable Rust, in the test suite: mutated scene files, mesh
//! bytes and HDF5 files go through the parsers, which must return (an error or a value) without
//! panicking. The coverage-guided fuzzers are in `fuzz/` (`cargo +nightly fuzz run scene`).

use dem_core::rng::Rng;
use dem_core::Scene;
use std::panic::{catch_unwind, AssertUnwindSafe};

const TOKENS: &[&str] = &[
    "nan",
    "inf",
    "-inf",
    "1e308",
    "-1",
    "0",
    "\"\"",
    "[]",
    "{}",
    "[[",
    "]]",
    "=",
    "\n",
    "#",
    "\"",
    "'",
    "true",
    "1e-308",
    "[[wall]]\n",
    "[[particles]]\n",
    ".",
];

fn mutate(rng: &mut Rng, src: &[u8]) -> Vec<u8> {
    let mut b = src.to_vec();
    for _ in 0..1 + (rng.next_u64() % 4) as usize {
        let at = if b.is_empty() { 0 } else { (rng.next_u64() as usize) % b.len() };
        match rng.next_u64() % 5 {
            0 if !b.is_empty() => b[at] ^= 1 << (rng.next_u64() % 8),
            1 => b.truncate(at),
            2 => {
                let t = TOKENS[(rng.next_u64() as usize) % TOKENS.len()];
                b.splice(at..at, t.bytes());
            }
            3 if !b.is_empty() => {
                let end = (at + 1 + (rng.next_u64() % 16) as usize).min(b.len());
                b.drain(at..end);
            }
            _ => {
                let from = (rng.next_u64() as usize) % src.len().max(1);
                let chunk: Vec<u8> = src[from..(from + 24).min(src.len())].to_vec();
                b.splice(at..at, chunk);
            }
        }
    }
    b
}

#[test]
fn mutated_scenes_never_panic() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut seeds: Vec<Vec<u8>> = Vec::new();
    for dir in ["scenes", "tests/hostile"] {
        for e in std::fs::read_dir(root.join(dir)).unwrap() {
            let p = e.unwrap().path();
            if p.extension().is_some_and(|x| x == "toml") {
                let text = std::fs::read(&p).unwrap();
                // keep the smoke run quick: shrink the big scenes' counts
                let small = String::from_utf8_lossy(&text).replace("count = 2000", "count = 20").replace("count = 999", "count = 9");
                seeds.push(small.into_bytes());
            }
        }
    }
    let mut rng = Rng::new(2026);
    let mut rejected = 0;
    let n = 3000;
    for k in 0..n {
        let src = &seeds[k % seeds.len()];
        let input = mutate(&mut rng, src);
        let text = String::from_utf8_lossy(&input).into_owned();
        let res = catch_unwind(AssertUnwindSafe(|| Scene::parse(&text, "fuzz.toml", &[]).map(|_| ()).map_err(|e| e.to_string())));
        match res {
            Ok(Err(msg)) => {
                assert!(msg.contains("fuzz.toml"), "a rejection must name the file:\n{msg}");
                rejected += 1;
            }
            Ok(Ok(())) => {}
            Err(_) => panic!("Scene::parse panicked on input {k}:\n{text}"),
        }
    }
    println!("{n} mutated scenes: {rejected} rejected with a message, {} accepted, none panicked", n - rejected);
    assert!(rejected > n / 2, "the mutations should mostly break the scenes");
}

#[test]
fn mutated_meshes_never_panic() {
    let obj = b"v 0 0 0\nv 1 0 0\nv 0 1 0\nv 0 0 1\nf 1 2 3\nf 1 2 4\nf 1 3 4\nf 2 3 4\n".to_vec();
    let mut stl = vec![0u8; 80];
    stl.extend_from_slice(&2u32.to_le_bytes());
    for t in 0..2u32 {
        stl.extend_from_slice(&[0u8; 12]);
        for k in 0..9u32 {
            stl.extend_from_slice(&(((t + k) % 3) as f32).to_le_bytes());
        }
        stl.extend_from_slice(&[0u8; 2]);
    }
    let mut rng = Rng::new(7);
    for k in 0..3000 {
        let (src, ext) = if k % 2 == 0 { (&obj, "obj") } else { (&stl, "stl") };
        let input = mutate(&mut rng, src);
        let res = catch_unwind(AssertUnwindSafe(|| dem_core::walls::mesh::from_bytes(&input, ext, 1.0).map(|_| ())));
        assert!(res.is_ok(), "the {ext} loader panicked on input {k}: {:?}", String::from_utf8_lossy(&input));
    }
}

#[test]
fn damaged_trajectories_never_panic_the_reader() {
    // a real trajectory, then truncated and bit-flipped copies of it
    let dir = dem_suite::scratch("fuzz-h5");
    let scene_path = dir.join("s.toml");
    std::fs::write(
        &scene_path,
        "[simulation]\ndt = \"auto\"\nduration = 1e-4\n[output]\ninterval = 5e-5\n[[material]]\nname = \"m\"\ndensity = 2500.0\nstiffness = 2000.0\nrestitution = 0.5\n\
         [[particles]]\nmaterial = \"m\"\nradius = 0.5e-3\npositions = [[0.0, 0.0, 0.001], [0.0, 0.0, 0.003]]\n",
    )
    .unwrap();
    let (code, _, err) = dem_suite::cli(&["run", scene_path.to_str().unwrap(), "--out", dir.to_str().unwrap(), "--quiet"]);
    assert_eq!(code, 0, "{err}");
    let good = std::fs::read(dir.join("s.h5")).unwrap();
    let mut rng = Rng::new(11);
    let bad = dir.join("bad.h5");
    for k in 0..200 {
        let mut b = good.clone();
        if k % 2 == 0 {
            b.truncate((rng.next_u64() as usize) % good.len());
        } else {
            for _ in 0..8 {
                let at = (rng.next_u64() as usize) % b.len();
                b[at] ^= 1 << (rng.next_u64() % 8);
            }
        }
        std::fs::write(&bad, &b).unwrap();
        let res = catch_unwind(AssertUnwindSafe(|| dem_core::output::read_frame(&bad, 0).map(|_| ())));
        assert!(res.is_ok(), "read_frame panicked on damaged copy {k}");
    }
}
