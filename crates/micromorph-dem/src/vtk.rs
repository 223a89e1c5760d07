//! ParaView output: XML unstructured-grid files (`.vtu`) and a `.pvd` time collection.
//!
//! Grains are points with a 9-component `shape` tensor `R·diag(a, b, c)` (row-major, so its
//! columns are the body axes scaled by the semi-axes): in ParaView, apply *Tensor Glyph* with a
//! sphere source, *Extract Eigenvalues* off and scale factor 2 to see the true ellipsoids. The
//! contact network is a second file of line cells from grain centre to partner (the contact point
//! for walls and bodies) with the force on the grain as cell data. ASCII, with f64 printed in
//! Rust's shortest round-trip form, so values read back exactly.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

use glam::DMat3;

use crate::{Partner, Simulation};

fn header(out: &mut String, points: usize, cells: usize) {
    out.push_str("<?xml version=\"1.0\"?>\n<VTKFile type=\"UnstructuredGrid\" version=\"1.0\" byte_order=\"LittleEndian\" header_type=\"UInt64\">\n<UnstructuredGrid>\n");
    let _ = writeln!(
        out,
        "<Piece NumberOfPoints=\"{points}\" NumberOfCells=\"{cells}\">"
    );
}

fn array<I: IntoIterator<Item = String>>(
    out: &mut String,
    ty: &str,
    name: &str,
    comps: usize,
    values: I,
) {
    let _ = writeln!(
        out,
        "<DataArray type=\"{ty}\" Name=\"{name}\" NumberOfComponents=\"{comps}\" format=\"ascii\">"
    );
    for v in values {
        out.push_str(&v);
        out.push(' ');
    }
    out.push_str("\n</DataArray>\n");
}

fn cells(out: &mut String, n: usize, per: usize, vtk_type: u8) {
    out.push_str("<Cells>\n");
    array(
        out,
        "Int64",
        "connectivity",
        1,
        (0..n * per).map(|i| i.to_string()),
    );
    array(
        out,
        "Int64",
        "offsets",
        1,
        (1..=n).map(|i| (i * per).to_string()),
    );
    array(
        out,
        "UInt8",
        "types",
        1,
        (0..n).map(|_| vtk_type.to_string()),
    );
    out.push_str("</Cells>\n");
}

const FOOTER: &str = "</Piece>\n</UnstructuredGrid>\n</VTKFile>\n";

/// The grains as a `.vtu` document.
pub fn particles_vtu(sim: &Simulation) -> String {
    let g = &sim.grains;
    let n = g.len();
    let mut out = String::with_capacity(n * 400);
    header(&mut out, n, n);
    out.push_str("<Points>\n");
    array(
        &mut out,
        "Float64",
        "position",
        3,
        g.body
            .iter()
            .flat_map(|b| b.position.to_array())
            .map(|x| x.to_string()),
    );
    out.push_str("</Points>\n");
    cells(&mut out, n, 1, 1);
    out.push_str("<PointData Tensors=\"shape\" Vectors=\"velocity\">\n");
    array(
        &mut out,
        "Float64",
        "shape",
        9,
        g.body.iter().zip(&g.semi_axes).flat_map(|(b, a)| {
            let r = DMat3::from_quat(b.orientation);
            let m = DMat3::from_cols(r.x_axis * a.x, r.y_axis * a.y, r.z_axis * a.z);
            // Row-major: T_ij = R_ij a_j.
            let t = m.transpose().to_cols_array();
            t.map(|x| x.to_string())
        }),
    );
    array(
        &mut out,
        "Float64",
        "velocity",
        3,
        g.body
            .iter()
            .flat_map(|b| b.velocity.to_array())
            .map(|x| x.to_string()),
    );
    array(
        &mut out,
        "Float64",
        "angular_velocity",
        3,
        g.body
            .iter()
            .flat_map(|b| b.angular_velocity.to_array())
            .map(|x| x.to_string()),
    );
    array(
        &mut out,
        "Int64",
        "id",
        1,
        g.id.iter().map(|x| x.to_string()),
    );
    array(
        &mut out,
        "Int32",
        "material",
        1,
        g.material.iter().map(|x| x.to_string()),
    );
    out.push_str("</PointData>\n");
    out.push_str(FOOTER);
    out
}

/// The contact network of the last step as a `.vtu` document.
pub fn contacts_vtu(sim: &Simulation) -> String {
    let recs = sim.contacts();
    let n = recs.len();
    let mut out = String::with_capacity(n * 300);
    header(&mut out, 2 * n, n);
    out.push_str("<Points>\n");
    let ends = recs.iter().flat_map(|c| {
        let a = sim.grains.body[c.grain as usize].position;
        let b = match c.partner {
            Partner::Grain(j) => sim.grains.body[j as usize].position,
            Partner::Wall(_) | Partner::Body(_) => c.point,
        };
        [a, b]
    });
    array(
        &mut out,
        "Float64",
        "position",
        3,
        ends.flat_map(|x| x.to_array()).map(|x| x.to_string()),
    );
    out.push_str("</Points>\n");
    cells(&mut out, n, 2, 3);
    out.push_str("<CellData Vectors=\"force\">\n");
    array(
        &mut out,
        "Float64",
        "force",
        3,
        recs.iter()
            .flat_map(|c| c.force.to_array())
            .map(|x| x.to_string()),
    );
    array(
        &mut out,
        "Float64",
        "normal_force",
        1,
        recs.iter().map(|c| (-c.force.dot(c.normal)).to_string()),
    );
    out.push_str("</CellData>\n");
    out.push_str(FOOTER);
    out
}

/// A `.pvd` collection that grows as snapshots are written.
#[derive(Clone, Debug)]
pub struct Pvd {
    path: PathBuf,
    entries: Vec<(f64, String)>,
}

impl Pvd {
    /// A collection written to `path` (e.g. `run/particles.pvd`).
    pub fn new(path: &Path) -> Self {
        Pvd {
            path: path.to_path_buf(),
            entries: Vec::new(),
        }
    }

    /// A collection that continues `entries` (time, file relative to the collection), as
    /// returned by [`Pvd::entries`] — for a resumed run.
    pub fn with_entries(path: &Path, entries: Vec<(f64, String)>) -> Self {
        Pvd {
            path: path.to_path_buf(),
            entries,
        }
    }

    /// The snapshots so far: (time in s, file relative to the collection).
    pub fn entries(&self) -> &[(f64, String)] {
        &self.entries
    }

    /// Writes `snapshots/<stem>_<index>.vtu` next to the collection, adds it, rewrites the `.pvd`.
    pub fn add(
        &mut self,
        time: f64,
        stem: &str,
        index: usize,
        document: &str,
    ) -> std::io::Result<PathBuf> {
        let dir = self
            .path
            .parent()
            .unwrap_or(Path::new("."))
            .join("snapshots");
        std::fs::create_dir_all(&dir)?;
        let name = format!("snapshots/{stem}_{index:06}.vtu");
        let file = self.path.parent().unwrap_or(Path::new(".")).join(&name);
        std::fs::write(&file, document)?;
        self.entries.push((time, name));
        let mut out = String::from(
            "<?xml version=\"1.0\"?>\n<VTKFile type=\"Collection\" version=\"1.0\">\n<Collection>\n",
        );
        for (t, f) in &self.entries {
            let _ = writeln!(out, "<DataSet timestep=\"{t}\" part=\"0\" file=\"{f}\"/>");
        }
        out.push_str("</Collection>\n</VTKFile>\n");
        std::fs::write(&self.path, out)?;
        Ok(file)
    }
}
