//! `micromorph homogenize`: micromorphic stresses of DEM snapshots from any code.
//!
//! `--snapshot SNAP.json`: one snapshot or a list in time order, each `{"time": s, "gravity": [3],
//! "particles": [{"id", "position": [3], "mass", "velocity": [3], "acceleration": [3]}],
//! "contacts": [{"p", "q", "point": [3], "point_p": [3], "point_q": [3], "force": [3]}],
//! "boundary_contacts": [{"p", "point": [3], "point_p": [3], "force": [3]}]}` — SI units, force on
//! p from q, tension positive; `velocity`, `acceleration`, `point_p`, `point_q` and
//! `boundary_contacts` may be left out (zero / absent). Unknown keys are errors.
//!
//! `--domain DOMAIN.toml`: `[[domain]]` tables (see [`DomainTable`]).
//!
//! `--out OUT.json`: `{"samples": [{"time", "domains": [{"name", "volume", "centre", "contacts",
//! "particles", "measures": {NAME: ...}, "unavailable": {NAME: reason}}]}]}`; `--csv FILE`
//! optionally writes the same series as `stress.csv` columns.

use std::io::Write;
use std::path::Path;

use anyhow::{Context, bail};
use glam::DVec3;
use micromorph_homogenize::{
    BoundaryContact, Contact, DomainSample, DomainSpec, Particle, SECOND_ORDER, Sample,
    SampleInput, Sampler, THIRD_ORDER, csv_header, csv_row, scalars,
};

use crate::config::Switches;
use serde::Deserialize;
use serde_json::{Map, Value, json};

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SnapParticle {
    id: u64,
    position: [f64; 3],
    mass: f64,
    #[serde(default)]
    velocity: [f64; 3],
    #[serde(default)]
    acceleration: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SnapContact {
    p: u64,
    q: u64,
    point: [f64; 3],
    point_p: Option<[f64; 3]>,
    point_q: Option<[f64; 3]>,
    force: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct SnapBoundary {
    p: u64,
    point: [f64; 3],
    point_p: Option<[f64; 3]>,
    force: [f64; 3],
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct Snapshot {
    time: f64,
    gravity: [f64; 3],
    particles: Vec<SnapParticle>,
    #[serde(default)]
    contacts: Vec<SnapContact>,
    #[serde(default)]
    boundary_contacts: Vec<SnapBoundary>,
}

/// One `[[domain]]` table of DOMAIN.toml.
#[derive(Deserialize, Clone, Debug)]
#[serde(deny_unknown_fields)]
pub struct DomainTable {
    /// Name, used in output keys and CSV columns.
    pub name: String,
    /// Lower corner (m).
    pub min: [f64; 3],
    /// Upper corner (m).
    pub max: [f64; 3],
    /// RVE counts `[nx, ny, nz]`.
    pub rves: [usize; 3],
    /// `boundary` (paper) | `all` | `neighbours`.
    #[serde(default = "crate::config::defaults::faces")]
    pub faces: String,
    /// `particle-mean` (paper, pile) | `box-centre` (cavity) | `mass-centroid`.
    #[serde(default = "crate::config::defaults::xi")]
    pub xi: String,
    /// `geometric` (paper) | `mass-centroid`.
    #[serde(default = "crate::config::defaults::centre")]
    pub centre: String,
    /// `central-difference` (paper) | `particle-acceleration`.
    #[serde(default = "crate::config::defaults::a_xi")]
    pub a_xi: String,
    /// `both-points-inside` (paper) | `contact-point`.
    #[serde(default = "crate::config::defaults::contacts")]
    pub contacts: String,
    /// Follow the grains that started inside (default false).
    #[serde(default)]
    pub tracked: bool,
    /// Include wall and kinematic-body contacts (default false, as the paper).
    #[serde(default)]
    pub boundary_contacts: bool,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct DomainFile {
    domain: Vec<DomainTable>,
}

impl DomainTable {
    /// The library's domain spec; every switch error names its key and the allowed values.
    pub fn to_spec(&self, path: &str) -> anyhow::Result<DomainSpec> {
        let (options, a_xi) = Switches {
            faces: &self.faces,
            xi: &self.xi,
            centre: &self.centre,
            a_xi: &self.a_xi,
            contacts: &self.contacts,
            boundary_contacts: self.boundary_contacts,
        }
        .resolve(path)?;
        for axis in 0..3 {
            let (lo, hi) = (self.min[axis], self.max[axis]);
            if !(lo.is_finite() && hi.is_finite()) || hi <= lo {
                bail!(
                    "{}: min[{axis}] = {lo}, max[{axis}] = {hi}: need finite values with max > min",
                    path
                );
            }
            if self.rves[axis] == 0 {
                bail!(
                    "{}: rves[{axis}] = 0: every RVE count must be at least 1",
                    path
                );
            }
        }
        Ok(DomainSpec {
            name: self.name.clone(),
            min: DVec3::from_array(self.min),
            max: DVec3::from_array(self.max),
            rves: self.rves,
            options,
            a_xi,
            tracked: self.tracked,
        })
    }
}

/// Reads DOMAIN.toml into specs.
pub fn read_domains(path: &Path) -> anyhow::Result<Vec<DomainSpec>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let file: DomainFile = toml::from_str(&text)
        .with_context(|| format!("{}: invalid domain file", path.display()))?;
    if file.domain.is_empty() {
        bail!("{}: no [[domain]] table", path.display());
    }
    file.domain
        .iter()
        .enumerate()
        .map(|(i, d)| d.to_spec(&format!("domain[{i}] ({})", d.name)))
        .collect()
}

fn read_snapshots(path: &Path) -> anyhow::Result<Vec<Snapshot>> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let value: Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not valid JSON", path.display()))?;
    let list = match value {
        Value::Array(list) => list,
        obj @ Value::Object(_) => vec![obj],
        _ => bail!(
            "{}: expected a snapshot object or a list of them",
            path.display()
        ),
    };
    list.into_iter()
        .enumerate()
        .map(|(i, v)| {
            serde_json::from_value(v).with_context(|| format!("{}: snapshot {i}", path.display()))
        })
        .collect()
}

fn tensor2_json(t: &micromorph_homogenize::Tensor2) -> Value {
    json!({
        "tensor": t.iter().flatten().collect::<Vec<_>>(),
        "mean": scalars::mean(t),
        "oct": scalars::octahedral(t),
        "oct_sym": scalars::octahedral_sym(t),
    })
}

fn tensor3_json(m: &micromorph_homogenize::Tensor3) -> Value {
    json!({
        "tensor": m.iter().flatten().flatten().collect::<Vec<_>>(),
        "mean_vector": scalars::couple_mean(m),
        "mean_norm": scalars::couple_mean_norm(m),
        "oct": scalars::couple_octahedral(m),
    })
}

fn domain_json(d: &DomainSample) -> Value {
    let mut measures = Map::new();
    for name in SECOND_ORDER {
        if let Some(t) = d.tensor2(name) {
            measures.insert(name.into(), tensor2_json(&t));
        }
    }
    for name in THIRD_ORDER {
        if let Some(m) = d.tensor3(name) {
            measures.insert(name.into(), tensor3_json(&m));
        }
    }
    let unavailable: Map<String, Value> = d
        .unavailable
        .iter()
        .map(|(n, why)| (n.clone(), Value::String(why.clone())))
        .collect();
    json!({
        "name": d.name,
        "volume": d.stresses.volume,
        "centre": d.stresses.centre.to_array(),
        "min": d.domain.min.to_array(),
        "max": d.domain.max.to_array(),
        "contacts": d.contacts,
        "particles": d.particles,
        "momentum_residual": d.stresses.momentum_residual.to_array(),
        "measures": measures,
        "unavailable": unavailable,
    })
}

fn sample_json(s: &Sample) -> Value {
    json!({ "time": s.time, "domains": s.domains.iter().map(domain_json).collect::<Vec<_>>() })
}

/// Runs the command; returns the number of samples written.
pub fn run(
    snapshot: &Path,
    domain: &Path,
    out: &Path,
    csv: Option<&Path>,
) -> anyhow::Result<usize> {
    let specs = read_domains(domain)?;
    let snaps = read_snapshots(snapshot)?;
    let mut sampler =
        Sampler::new(specs).map_err(|e| anyhow::anyhow!("{}: {e}", domain.display()))?;
    let mut samples = Vec::new();
    for (i, s) in snaps.iter().enumerate() {
        let v = |a: [f64; 3]| DVec3::from_array(a);
        let particles: Vec<Particle> = s
            .particles
            .iter()
            .map(|p| Particle {
                id: p.id,
                position: v(p.position),
                mass: p.mass,
                velocity: v(p.velocity),
                acceleration: v(p.acceleration),
            })
            .collect();
        let contacts: Vec<Contact> = s
            .contacts
            .iter()
            .map(|c| Contact {
                p: c.p,
                q: c.q,
                point: v(c.point),
                point_p: c.point_p.map(v),
                point_q: c.point_q.map(v),
                force: v(c.force),
            })
            .collect();
        let boundary: Vec<BoundaryContact> = s
            .boundary_contacts
            .iter()
            .map(|c| BoundaryContact {
                p: c.p,
                point: v(c.point),
                point_p: c.point_p.map(v),
                force: v(c.force),
            })
            .collect();
        let input = SampleInput {
            particles: &particles,
            contacts: &contacts,
            boundary_contacts: &boundary,
            gravity: v(s.gravity),
        };
        let done = sampler.push(s.time, &input).map_err(|e| {
            anyhow::anyhow!(
                "{}: snapshot {i} (t = {} s): {e}",
                snapshot.display(),
                s.time
            )
        })?;
        samples.extend(done);
    }
    samples.extend(sampler.finish());
    let doc = json!({ "samples": samples.iter().map(sample_json).collect::<Vec<_>>() });
    std::fs::write(out, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("cannot write {}", out.display()))?;
    if let Some(csv) = csv {
        let mut f = std::io::BufWriter::new(
            std::fs::File::create(csv)
                .with_context(|| format!("cannot write {}", csv.display()))?,
        );
        writeln!(f, "{}", csv_header(sampler.specs()))?;
        for s in &samples {
            writeln!(f, "{}", csv_row(s))?;
        }
    }
    Ok(samples.len())
}
