//! XDMF 3 index beside an H5MD file, so ParaView and VisIt open the trajectory directly: a
//! temporal collection of one polyvertex grid per frame, positions as geometry, radius, velocity,
//! angular velocity, species and id as point data (ParaView's Point Gaussian representation with
//! "radius" as the scale array draws the spheres). The XDMF only points into the HDF5 file.

use std::fmt::Write as _;
use std::path::Path;

/// Writes `<stem>.xmf` beside `h5` for `n` particles and the frame times so far.
pub fn write_xdmf(h5: &Path, n: usize, times: &[f64]) -> std::io::Result<()> {
    let file = h5.file_name().map(|f| f.to_string_lossy().into_owned()).unwrap_or_default();
    let frames = times.len();
    let mut x = String::new();
    let _ = writeln!(x, r#"<?xml version="1.0" ?>"#);
    let _ = writeln!(x, r#"<Xdmf Version="3.0"><Domain><Grid Name="particles" GridType="Collection" CollectionType="Temporal">"#);
    let slab = |k: usize, path: &str, comps: usize| -> String {
        let (dims, start, count, full) = if comps == 1 {
            (format!("{n}"), format!("{k} 0"), format!("1 {n}"), format!("{frames} {n}"))
        } else {
            (format!("{n} {comps}"), format!("{k} 0 0"), format!("1 {n} {comps}"), format!("{frames} {n} {comps}"))
        };
        let rank = if comps == 1 { 2 } else { 3 };
        let stride = vec!["1"; rank].join(" ");
        format!(
            r#"<DataItem ItemType="HyperSlab" Dimensions="{dims}" Type="HyperSlab"><DataItem Dimensions="3 {rank}" Format="XML">{start} {stride} {count}</DataItem><DataItem Dimensions="{full}" NumberType="Float" Precision="8" Format="HDF">{file}:{path}</DataItem></DataItem>"#
        )
    };
    for (k, t) in times.iter().enumerate() {
        let _ = writeln!(x, r#"<Grid Name="frame {k}" GridType="Uniform"><Time Value="{t:e}"/>"#);
        let _ = writeln!(x, r#"<Topology TopologyType="Polyvertex" NumberOfElements="{n}"/>"#);
        let _ = writeln!(x, r#"<Geometry GeometryType="XYZ">{}</Geometry>"#, slab(k, "/particles/all/position/value", 3));
        for (name, path) in [("velocity", "/particles/all/velocity/value"), ("angular_velocity", "/particles/all/angular_velocity/value")] {
            let _ = writeln!(x, r#"<Attribute Name="{name}" AttributeType="Vector" Center="Node">{}</Attribute>"#, slab(k, path, 3));
        }
        for (name, path, ty, prec) in [("radius", "radius", "Float", 8), ("species", "species", "UInt", 4), ("id", "id", "UInt", 8)] {
            let _ = writeln!(
                x,
                r#"<Attribute Name="{name}" AttributeType="Scalar" Center="Node"><DataItem Dimensions="{n}" NumberType="{ty}" Precision="{prec}" Format="HDF">{file}:/particles/all/{path}</DataItem></Attribute>"#
            );
        }
        let _ = writeln!(x, "</Grid>");
    }
    let _ = writeln!(x, "</Grid></Domain></Xdmf>");
    // write beside, then rename: a reader never sees half a file
    let out = h5.with_extension("xmf");
    let tmp = h5.with_extension("xmf.tmp");
    std::fs::write(&tmp, x)?;
    std::fs::rename(&tmp, &out)
}
