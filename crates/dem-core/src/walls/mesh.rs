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
    from_bytes(&bytes, &ext, scale).map_err(|e| format!("{}: {e}", path.display()))
}

/// Parses mesh bytes of the format named by `ext` ("stl" or "obj") and checks the mesh: at least
/// one triangle, finite vertices, and no two triangles crossing each other.
pub fn from_bytes(bytes: &[u8], ext: &str, scale: f64) -> Result<TriMesh, String> {
    let (vertices, triangles) = match ext {
        "stl" => parse_stl(bytes),
        "obj" => parse_obj(&String::from_utf8_lossy(bytes)),
        _ => Err("the mesh format is taken from the extension: .stl or .obj".to_string()),
    }?;
    if triangles.is_empty() {
        return Err("the mesh has no triangles".into());
    }
    let vertices: Vec<V3> = vertices.into_iter().map(|v| v * scale).collect();
    if let Some((a, b)) = crossing_pair(&vertices, &triangles) {
        return Err(format!(
            "triangles {a} and {b} cross each other: a wall mesh must not intersect itself (a particle between them would be pushed both ways); repair the mesh"
        ));
    }
    let vertices: Vec<Point<f64>> = vertices.into_iter().map(Point::from).collect();
    TriMesh::new(vertices, triangles).map_err(|e| format!("invalid mesh: {e:?}"))
}

/// The first pair of triangles (by index) where an edge of one passes through the inside of the
/// other, among pairs that share no vertex position. Candidates come from a uniform grid over the
/// triangles' bounding boxes. Coplanar overlaps are not detected.
fn crossing_pair(v: &[V3], tris: &[[u32; 3]]) -> Option<(usize, usize)> {
    let corner = |t: &[u32; 3], k: usize| v[t[k] as usize];
    let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
    for x in v {
        lo = lo.inf(x);
        hi = hi.sup(x);
    }
    let size = (hi - lo).max().max(f64::MIN_POSITIVE);
    let eps = 1e-9;
    let cells_per_axis = ((tris.len() as f64).cbrt().ceil() as usize).clamp(1, 128);
    let h = size / cells_per_axis as f64;
    let cell = |x: f64, k: usize| (((x - lo[k]) / h) as usize).min(cells_per_axis - 1);
    let mut grid: std::collections::HashMap<(usize, usize, usize), Vec<u32>> = std::collections::HashMap::new();
    for (ti, t) in tris.iter().enumerate() {
        let (a, b) =
            (0..3).fold((V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY)), |(a, b), k| (a.inf(&corner(t, k)), b.sup(&corner(t, k))));
        for x in cell(a.x, 0)..=cell(b.x, 0) {
            for y in cell(a.y, 1)..=cell(b.y, 1) {
                for z in cell(a.z, 2)..=cell(b.z, 2) {
                    grid.entry((x, y, z)).or_default().push(ti as u32);
                }
            }
        }
    }
    let mut keys: Vec<_> = grid.keys().copied().collect();
    keys.sort_unstable(); // the first crossing found does not depend on hashing
    let mut best: Option<(usize, usize)> = None;
    for key in keys {
        let list = &grid[&key];
        for (p, &a) in list.iter().enumerate() {
            for &b in &list[p + 1..] {
                let (ta, tb) = (&tris[a as usize], &tris[b as usize]);
                let shares = (0..3).any(|i| (0..3).any(|j| corner(ta, i) == corner(tb, j)));
                if shares || best.is_some_and(|x| x <= (a.min(b) as usize, a.max(b) as usize)) {
                    continue;
                }
                let pa = [corner(ta, 0), corner(ta, 1), corner(ta, 2)];
                let pb = [corner(tb, 0), corner(tb, 1), corner(tb, 2)];
                if edges_cross(&pa, &pb, eps * size) || edges_cross(&pb, &pa, eps * size) {
                    best = Some((a.min(b) as usize, a.max(b) as usize));
                }
            }
        }
    }
    best
}

/// True when an edge of triangle `a` passes through the inside of triangle `b` (Moller-Trumbore,
/// with `tol` kept clear of edges and vertices so that touching is not crossing).
fn edges_cross(a: &[V3; 3], b: &[V3; 3], tol: f64) -> bool {
    let (e1, e2) = (b[1] - b[0], b[2] - b[0]);
    let n = e1.cross(&e2);
    let area2 = n.norm();
    if area2 <= tol * tol {
        return false; // a degenerate triangle has no inside
    }
    for k in 0..3 {
        let (p, q) = (a[k], a[(k + 1) % 3]);
        let d = q - p;
        let s = d.cross(&e2);
        let det = e1.dot(&s);
        if det.abs() <= 1e-12 * area2 * d.norm() {
            continue; // edge parallel to the plane
        }
        let inv = 1.0 / det;
        let r = p - b[0];
        let u = r.dot(&s) * inv;
        let qv = r.cross(&e1);
        let w = d.dot(&qv) * inv;
        let t = e2.dot(&qv) * inv;
        let margin = tol / area2.sqrt();
        let len = d.norm().max(f64::MIN_POSITIVE);
        if t > tol / len && t < 1.0 - tol / len && u > margin && w > margin && u + w < 1.0 - margin {
            return true;
        }
    }
    false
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
