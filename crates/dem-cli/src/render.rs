//! `dem-cli render`: POV-Ray scenes of a run's frames, rendered to PNG when `povray` is installed.

use dem_core::output::{povray, read_frame};
use dem_core::{Scene, V3};
use std::path::PathBuf;
use std::process::{Command, ExitCode};

/// What to render.
pub struct Options {
    pub run: PathBuf,
    pub frame: Option<usize>,
    pub all: bool,
    pub out: Option<PathBuf>,
    pub camera: Option<String>,
    pub look_at: Option<String>,
    pub width: u32,
    pub height: u32,
    pub png: bool,
}

fn vector(s: &str, what: &str) -> Result<V3, String> {
    let v: Vec<f64> =
        s.split(',').map(|x| x.trim().parse::<f64>()).collect::<Result<_, _>>().map_err(|_| format!("--{what} takes \"x,y,z\" in m, got \"{s}\""))?;
    if v.len() != 3 || !v.iter().all(|x| x.is_finite()) {
        return Err(format!("--{what} takes three finite numbers \"x,y,z\", got \"{s}\""));
    }
    Ok(V3::new(v[0], v[1], v[2]))
}

pub fn render(o: &Options) -> ExitCode {
    match render_frames(o) {
        Ok(()) => ExitCode::SUCCESS,
        Err((code, msg)) => {
            eprintln!("error: {msg}");
            ExitCode::from(code)
        }
    }
}

fn render_frames(o: &Options) -> Result<(), (u8, String)> {
    let bad = |m: String| (2u8, m);
    let camera = povray::Camera {
        location: o.camera.as_deref().map(|s| vector(s, "camera")).transpose().map_err(bad)?,
        look_at: o.look_at.as_deref().map(|s| vector(s, "look-at")).transpose().map_err(bad)?,
        up: None,
    };
    if o.width == 0 || o.height == 0 {
        return Err(bad("--width and --height must be at least 1".into()));
    }
    if !o.run.is_file() {
        return Err(bad(format!("no run file at {}", o.run.display())));
    }
    let first = read_frame(&o.run, 0).map_err(|e| bad(e.to_string()))?;
    // the walls come from the scene text stored in the run (meshes relative to its scene file)
    let walls = match Scene::parse(&first.scene, &first.scene_file, &[]) {
        Ok(s) => s.walls,
        Err(e) => {
            eprintln!("warning: the run's scene cannot be re-read, so walls are left out:\n{e}");
            vec![]
        }
    };
    let frames: Vec<usize> = if o.all { (0..first.frames).collect() } else { vec![o.frame.unwrap_or(first.frames - 1)] };
    let dir = o.out.clone().unwrap_or_else(|| o.run.parent().map(|p| p.to_path_buf()).unwrap_or_default());
    std::fs::create_dir_all(&dir).map_err(|e| bad(format!("cannot create {}: {e}", dir.display())))?;
    let stem = o.run.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_else(|| "run".into());
    let povray_bin = o.png && Command::new("povray").arg("--version").output().is_ok();
    if o.png && !povray_bin {
        eprintln!("povray is not installed (Debian: apt-get install povray): writing .pov files only");
    }
    for k in frames {
        let f = read_frame(&o.run, k).map_err(|e| bad(e.to_string()))?;
        let pov = dir.join(format!("{stem}-frame{k:05}.pov"));
        let text = povray::scene(&f, &walls, &camera, o.width as f64 / o.height as f64);
        std::fs::write(&pov, text).map_err(|e| (1, format!("cannot write {}: {e}", pov.display())))?;
        if povray_bin {
            let png = pov.with_extension("png");
            let res = Command::new("povray")
                .args(["-D", "-V", "+FN", "+A0.3"])
                .arg(format!("+W{}", o.width))
                .arg(format!("+H{}", o.height))
                .arg(format!("+I{}", pov.display()))
                .arg(format!("+O{}", png.display()))
                .output()
                .map_err(|e| (1, format!("cannot run povray: {e}")))?;
            if !res.status.success() {
                return Err((1, format!("povray failed on {}:\n{}", pov.display(), String::from_utf8_lossy(&res.stderr))));
            }
            println!("{}", png.display());
        } else {
            println!("{}", pov.display());
        }
    }
    Ok(())
}
