//! Triangle-mesh walls from STL (binary and ASCII) and OBJ files, held as a parry `TriMesh`
//! (its bounding-volume hierarchy answers "closest point within reach" without visiting every
//! triangle).

use crate::state::V3;
use parry3d_f64::math::Point;
use parry3d_f64::shape::TriMesh;
use std::path::Path;

/// Reads a mesh file (`.stl` binary or ASCII, `.obj`), scaling every vertex by `scale`.
/// Errors name the file and, for text formats, the line.
pub fn load(path: &Path, scale: f64) -> Result<TriMesh, String> {
    let bytes = std::fs::read(path).map_err(|e| format!("cannot read {}: {e}", path.display()))?;
    let ext = path.extension().and_then(|e| e.to_str()).unwrap_or("").to_ascii_lowercase();
    let (vertices, triangles) = match ext.as_str() {
        "stl" => parse_stl(&bytes),
        "obj" => parse_obj(&String::from_utf8_lossy(&bytes)),
        _ => Err("the mesh format is taken from the extension: .stl or .obj".to_string()),
    }
    .map_err(|e| format!("{}: {e}", path.display()))?;
    if triangles.is_empty() {
        return Err(format!("{}: the mesh has no triangles", path.display()));
    }
    let vertices: Vec<Point<f64>> = vertices.into_iter().map(|v| Point::from(v * scale)).collect();
    TriMesh::new(vertices, triangles).map_err(|e| format!("{}: invalid mesh: {e:?}", path.display()))
}

fn parse_stl(bytes: &[u8]) -> Result<(Vec<V3>, Vec<[u32; 3]>), String> {
    let text_start = bytes.iter().take(512).position(|b| !b.is_ascii_whitespace()).unwrap_or(0);
    let looks_ascii = bytes[text_start..].starts_with(b"solid") && bytes.windows(5).take(4096).any(|w| w == b"facet");
    if !looks_ascii {
        if bytes.len() < 84 {
            return Err(format!("binary STL shorter than its 84-byte header ({} bytes)", bytes.len()));
        }
        let n = u32::from_le_bytes([bytes[80], bytes[81], bytes[82], bytes[83]]) as usize;
        let want = 84 + 50 * n;
        if bytes.len() != want {
            return Err(format!("binary STL declares {n} triangles ({want} bytes) but has {} bytes", bytes.len()));
        }
        let mut vertices = Vec::with_capacity(3 * n);
        for t in 0..n {
            let rec = &bytes[84 + 50 * t..84 + 50 * (t + 1)];
            for k in 0..3 {
                let f = |o: usize| f32::from_le_bytes([rec[o], rec[o + 1], rec[o + 2], rec[o + 3]]) as f64;
                let o = 12 + 12 * k;
                let v = V3::new(f(o), f(o + 4), f(o + 8));
                if !v.iter().all(|c| c.is_finite()) {
                    return Err(format!("triangle {t} has a non-finite vertex"));
                }
                vertices.push(v);
            }
        }
        let triangles = (0..n as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
        return Ok((vertices, triangles));
    }
    let text = String::from_utf8_lossy(bytes);
    let mut vertices = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        if w.next() == Some("vertex") {
            let v: Vec<f64> = w.map(|s| s.parse::<f64>()).collect::<Result<_, _>>().map_err(|e| format!("line {}: {e}", ln + 1))?;
            if v.len() != 3 || !v.iter().all(|c| c.is_finite()) {
                return Err(format!("line {}: a vertex needs three finite coordinates", ln + 1));
            }
            vertices.push(V3::new(v[0], v[1], v[2]));
        }
    }
    if vertices.len() % 3 != 0 {
        return Err(format!("{} vertices is not a whole number of triangles", vertices.len()));
    }
    let triangles = (0..(vertices.len() / 3) as u32).map(|t| [3 * t, 3 * t + 1, 3 * t + 2]).collect();
    Ok((vertices, triangles))
}

fn parse_obj(text: &str) -> Result<(Vec<V3>, Vec<[u32; 3]>), String> {
    let mut vertices: Vec<V3> = Vec::new();
    let mut triangles = Vec::new();
    for (ln, line) in text.lines().enumerate() {
        let mut w = line.split_whitespace();
        match w.next() {
            Some("v") => {
                let v: Vec<f64> = w.take(3).map(|s| s.parse::<f64>()).collect::<Result<_, _>>().map_err(|e| format!("line {}: {e}", ln + 1))?;
                if v.len() != 3 || !v.iter().all(|c| c.is_finite()) {
                    return Err(format!("line {}: a vertex needs three finite coordinates", ln + 1));
                }
                vertices.push(V3::new(v[0], v[1], v[2]));
            }
            Some("f") => {
                let mut idx = Vec::new();
                for s in w {
                    let first = s.split('/').next().unwrap_or("");
                    let i: i64 = first.parse().map_err(|_| format!("line {}: bad face index `{s}`", ln + 1))?;
                    let n = vertices.len() as i64;
                    let k = if i > 0 { i - 1 } else { n + i };
                    if k < 0 || k >= n {
                        return Err(format!("line {}: face index {i} outside the {n} vertices so far", ln + 1));
                    }
                    idx.push(k as u32);
                }
                if idx.len() < 3 {
                    return Err(format!("line {}: a face needs at least three vertices", ln + 1));
                }
                for k in 1..idx.len() - 1 {
                    triangles.push([idx[0], idx[k], idx[k + 1]]); // fan
                }
            }
            _ => {}
        }
    }
    Ok((vertices, triangles))
}
