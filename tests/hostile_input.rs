//! The hostile-input corpus in `tests/hostile/`: truncated TOML, wrong types, huge counts, NaN
//! and infinite values, empty, truncated and self-intersecting meshes, zero orientation vectors,
//! deep nesting and random bytes. Each file says what its error must contain (`# expect:` lines,
//! or a `.expect` file beside it). `dem-cli check` and `dem-cli run` must both reject it with exit
//! status 2 and that message, within 30 s, without a panic and without writing a trajectory.

use dem_suite::{cli_path, scratch};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn expectations(path: &std::path::Path) -> Vec<String> {
    let side = path.with_extension("expect");
    let text =
        if side.exists() { std::fs::read_to_string(&side).unwrap() } else { String::from_utf8_lossy(&std::fs::read(path).unwrap()).into_owned() };
    text.lines().filter_map(|l| l.strip_prefix("# expect:")).map(|s| s.trim().to_string()).collect()
}

/// Runs dem-cli with a deadline; returns (status, stderr).
fn run_bounded(args: &[&str]) -> (i32, String) {
    let mut child = Command::new(cli_path()).args(args).stdout(Stdio::null()).stderr(Stdio::piped()).spawn().expect("run dem-cli");
    let start = Instant::now();
    loop {
        if let Some(status) = child.try_wait().unwrap() {
            let mut err = String::new();
            use std::io::Read;
            child.stderr.take().unwrap().read_to_string(&mut err).unwrap();
            return (status.code().unwrap_or(-1), err);
        }
        if start.elapsed() > Duration::from_secs(30) {
            let _ = child.kill();
            panic!("dem-cli {args:?} did not finish in 30 s (a hang)");
        }
        std::thread::sleep(Duration::from_millis(10));
    }
}

#[test]
fn every_hostile_input_gives_its_error() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/hostile");
    let mut files: Vec<_> =
        std::fs::read_dir(&dir).unwrap().map(|e| e.unwrap().path()).filter(|p| p.extension().is_some_and(|e| e == "toml")).collect();
    files.sort();
    assert!(files.len() >= 20, "the corpus has {} scenes", files.len());
    let out = scratch("hostile");
    for f in &files {
        let expect = expectations(f);
        assert!(!expect.is_empty(), "{} says nothing about its error", f.display());
        let name = f.file_stem().unwrap().to_string_lossy().into_owned();
        let o = out.join(&name);
        for args in [vec!["check", f.to_str().unwrap()], vec!["run", f.to_str().unwrap(), "--out", o.to_str().unwrap(), "--quiet"]] {
            let (code, err) = run_bounded(&args);
            assert_eq!(code, 2, "{name} ({}): exit status {code}:\n{err}", args[0]);
            assert!(!err.contains("panicked"), "{name} ({}) panicked:\n{err}", args[0]);
            assert!(err.len() < 20_000, "{name} ({}): a {} byte message", args[0], err.len());
            for e in &expect {
                assert!(err.contains(e.as_str()), "{name} ({}): message lacks {e:?}:\n{err}", args[0]);
            }
        }
        assert!(!o.join(format!("{name}.h5")).exists(), "{name}: a rejected scene wrote a trajectory");
    }
}
