//! POV-Ray scenes of one frame: particles as spheres coloured by material, walls as triangle
//! meshes ([`crate::walls::tess`]) with their colour and transparency, a camera that frames the
//! particles (overridable) and two lights. Coordinates are scaled so the scene is about ten units
//! across (POV-Ray's intersection tolerances suit that size better than millimetres).

use super::mcap::PALETTE;
use super::Frame;
use crate::state::V3;
use crate::walls::tess::tessellate;
use crate::walls::{rotate, Geometry, Wall};
use std::fmt::Write as _;

/// Camera placement; `None` fields are chosen to frame the particles.
#[derive(Clone, Copy, Debug, Default)]
pub struct Camera {
    /// Camera position, m (scene units).
    pub location: Option<V3>,
    /// Point looked at, m.
    pub look_at: Option<V3>,
    /// Up direction (default +z).
    pub up: Option<V3>,
}

/// The POV-Ray scene text of `frame` with `walls` placed at the frame's time.
pub fn scene(frame: &Frame, walls: &[Wall], camera: &Camera, aspect: f64) -> String {
    let (mut lo, mut hi) = (V3::repeat(f64::INFINITY), V3::repeat(f64::NEG_INFINITY));
    for (i, x) in frame.pos.iter().enumerate() {
        if !frame.removed[i] {
            lo = lo.inf(&(x - V3::repeat(frame.radius[i])));
            hi = hi.sup(&(x + V3::repeat(frame.radius[i])));
        }
    }
    // bounded walls are framed too (planes and infinite cylinders would swamp the view)
    for w in walls.iter().filter(|w| w.transparency < 1.0 && !matches!(w.geometry, Geometry::Plane | Geometry::CylinderInfinite { .. })) {
        let (o, angle) = (w.origin_at(frame.time), w.angle_at(frame.time));
        for q in tessellate(w, 1.0).points {
            let x = o + rotate(&q, &w.orient, angle);
            lo = lo.inf(&x);
            hi = hi.sup(&x);
        }
    }
    if !lo.iter().all(|x| x.is_finite()) {
        (lo, hi) = (V3::repeat(-1.0), V3::repeat(1.0));
    }
    let centre = 0.5 * (lo + hi);
    let size = (hi - lo).norm().max(1e-12);
    let scale = 10.0 / size;
    let up = camera.up.unwrap_or_else(V3::z).normalize();
    let look = camera.look_at.unwrap_or(centre);
    // from the front-left, above: the particles' bounding sphere fills the 40 degree view
    let side = if up.cross(&V3::x()).norm() > 0.5 { V3::x() } else { V3::y() };
    let dir = (up.cross(&side).normalize() * -1.6 + side * -0.8 + up * 0.9).normalize();
    let loc = camera.location.unwrap_or(look + dir * size * 1.6);
    let p = |v: &V3| format!("<{:.6}, {:.6}, {:.6}>", (v[0] - centre[0]) * scale, (v[1] - centre[1]) * scale, (v[2] - centre[2]) * scale);
    let d = |v: &V3| format!("<{:.6}, {:.6}, {:.6}>", v[0], v[1], v[2]);
    let mut s = String::new();
    let _ = writeln!(s, "// dem-cli render: frame {} of {}, t = {:.6e} s; 1 unit = {:.6e} m", frame.index, frame.frames, frame.time, 1.0 / scale);
    let _ = writeln!(s, "#version 3.7;\nglobal_settings {{ assumed_gamma 1.0 }}\nbackground {{ rgb <0.97, 0.97, 1.0> }}");
    let _ = writeln!(
        s,
        "camera {{ perspective location {} sky {} up {} right {} look_at {} angle 40 }}",
        p(&loc),
        d(&up),
        d(&up),
        "<-1.333,0,0>".replace("1.333", &format!("{aspect:.4}")),
        p(&look)
    );
    let light = loc + up * size * 2.0 + up.cross(&(look - loc)).normalize() * size;
    let _ = writeln!(s, "light_source {{ {} color rgb 1.0 }}", p(&light));
    let _ = writeln!(s, "light_source {{ {} color rgb 0.35 shadowless }}", p(&(loc + up * size * 0.3)));
    for (k, c) in PALETTE.iter().enumerate() {
        let _ = writeln!(
            s,
            "#declare M{k} = texture {{ pigment {{ rgb <{}, {}, {}> }} finish {{ phong 0.4 diffuse 0.8 ambient 0.08 }} }}",
            c[0], c[1], c[2]
        );
    }
    for (i, x) in frame.pos.iter().enumerate() {
        if !frame.removed[i] {
            let _ = writeln!(s, "sphere {{ {}, {:.6} texture {{ M{} }} }}", p(x), frame.radius[i] * scale, frame.species[i] as usize % PALETTE.len());
        }
    }
    for w in walls.iter().filter(|w| w.transparency < 1.0) {
        let t = tessellate(w, 0.75 * size);
        if t.indices.is_empty() {
            continue;
        }
        let (o, angle) = (w.origin_at(frame.time), w.angle_at(frame.time));
        let _ = write!(s, "mesh2 {{ vertex_vectors {{ {}", t.points.len());
        for q in &t.points {
            let _ = write!(s, ", {}", p(&(o + rotate(q, &w.orient, angle))));
        }
        let _ = write!(s, " }} face_indices {{ {}", t.indices.len());
        for f in &t.indices {
            let _ = write!(s, ", <{}, {}, {}>", f[0], f[1], f[2]);
        }
        let c = w.color;
        let _ = writeln!(
            s,
            " }} texture {{ pigment {{ rgbt <{}, {}, {}, {}> }} finish {{ diffuse 0.7 ambient 0.15 }} }} double_illuminate{} }} // wall {}",
            c[0],
            c[1],
            c[2],
            w.transparency.min(0.999),
            if w.transparency > 0.0 { " no_shadow" } else { "" },
            w.name
        );
    }
    s
}
