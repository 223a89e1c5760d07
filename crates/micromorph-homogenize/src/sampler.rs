//! Time series: a sampler over snapshots that tracks domains, differentiates ξ in time for the
//! micro-spin inertia, fills the neighbour face scheme, and writes `stress.csv` rows.

use std::collections::HashSet;

use glam::DVec3;

use crate::scalars::{couple_mean_norm, couple_octahedral, mean, octahedral};
use crate::{
    DomainBox, Faces, HomogenizeError, Inertia, Options, SampleInput, Stresses, Tensor2, Tensor3,
    homogenize,
};

/// How `a^ξ` is obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum MicroAcceleration {
    /// `a^ξ = 2[(ξ₊ − ξ)/h₊ − (ξ − ξ₋)/h₋]/(h₊ + h₋)` from the samples before and after
    /// (centred, any sample spacing; the paper's code lagged it by one step). Unavailable at the
    /// first and last sample.
    CentralDifference,
    /// From particle accelerations ([`Inertia::ParticleAcceleration`]): always available.
    ParticleAcceleration,
}

/// An averaging domain of a run or a post-processing job.
#[derive(Clone, Debug, PartialEq)]
pub struct DomainSpec {
    /// Name, used in output column names.
    pub name: String,
    /// Lower corner at the first sample (m).
    pub min: DVec3,
    /// Upper corner at the first sample (m).
    pub max: DVec3,
    /// RVE counts along x, y, z.
    pub rves: [usize; 3],
    /// Homogenization switches.
    pub options: Options,
    /// Source of `a^ξ`.
    pub a_xi: MicroAcceleration,
    /// `true`: follow the grains whose centres were inside at the first sample — the box is
    /// their centres' bounding box, padded per side by the padding it had at the first sample.
    pub tracked: bool,
}

/// One domain of one sample.
#[derive(Clone, Debug)]
pub struct DomainSample {
    /// Domain name.
    pub name: String,
    /// The box used at this sample (moves when tracked).
    pub domain: DomainBox,
    /// All stresses; `sigma` is `None` when unavailable (see `unavailable`).
    pub stresses: Stresses,
    /// Contacts counted in the RVEs.
    pub contacts: usize,
    /// Particles counted in the RVEs.
    pub particles: usize,
    /// Measures left out, with the reason.
    pub unavailable: Vec<(String, String)>,
}

/// All domains at one time.
#[derive(Clone, Debug)]
pub struct Sample {
    /// Time (s).
    pub time: f64,
    /// Domains, in the order of the specs.
    pub domains: Vec<DomainSample>,
}

/// What a [`Sampler`] carries between samples, for checkpoints (plain data).
#[derive(Clone, Debug, PartialEq)]
pub struct SamplerState {
    /// Per domain: the tracked grain ids (sorted) and the box padding below and above (m), or
    /// `None` for a fixed domain or before the first sample.
    pub tracks: Vec<Option<(Vec<u64>, DVec3, DVec3)>>,
    /// Time (s) and per-domain, per-RVE ξ (m) of the last emitted sample.
    pub previous: Option<(f64, Vec<Vec<DVec3>>)>,
    /// Samples pushed so far.
    pub count: usize,
}

#[derive(Clone, Debug)]
struct Track {
    ids: HashSet<u64>,
    pad_lo: DVec3,
    pad_hi: DVec3,
}

/// Feeds snapshots in time order and returns finished samples (one sample behind when a
/// central difference needs the next one); call [`Sampler::finish`] at the end.
#[derive(Debug)]
pub struct Sampler {
    specs: Vec<DomainSpec>,
    tracks: Vec<Option<Track>>,
    /// The sample before `current` (its ξ and time), if any.
    previous: Option<(f64, Vec<Vec<DVec3>>)>,
    /// The newest sample, not yet emitted.
    current: Option<Sample>,
    count: usize,
}

fn xis(sample: &Sample) -> Vec<Vec<DVec3>> {
    sample
        .domains
        .iter()
        .map(|d| d.stresses.rves.iter().map(|r| r.xi).collect())
        .collect()
}

impl Sampler {
    /// A sampler for `specs`; checks names and boxes.
    pub fn new(specs: Vec<DomainSpec>) -> Result<Self, HomogenizeError> {
        let mut names = HashSet::new();
        for s in &specs {
            if !names.insert(s.name.clone()) {
                return Err(HomogenizeError::BadDomain(format!(
                    "name \"{}\" is used twice",
                    s.name
                )));
            }
            let size = s.max - s.min;
            if !(s.min.is_finite() && s.max.is_finite()) || size.min_element() <= 0.0 {
                return Err(HomogenizeError::BadDomain(format!(
                    "{}: min = {:?}, max = {:?}: need max > min on every axis",
                    s.name,
                    s.min.to_array(),
                    s.max.to_array()
                )));
            }
            if s.rves.contains(&0) {
                return Err(HomogenizeError::BadDomain(format!(
                    "{}: rves = {:?}: every count must be at least 1",
                    s.name, s.rves
                )));
            }
        }
        Ok(Sampler {
            tracks: vec![None; specs.len()],
            specs,
            previous: None,
            current: None,
            count: 0,
        })
    }

    /// The domain specs.
    pub fn specs(&self) -> &[DomainSpec] {
        &self.specs
    }

    fn domain_box(&mut self, i: usize, input: &SampleInput) -> DomainBox {
        let spec = &self.specs[i];
        let fixed = DomainBox {
            min: spec.min,
            max: spec.max,
            rves: spec.rves,
        };
        if !spec.tracked {
            return fixed;
        }
        let track = self.tracks[i].get_or_insert_with(|| {
            let inside = |x: DVec3| x.cmpgt(spec.min).all() && x.cmplt(spec.max).all();
            let ids: HashSet<u64> = input
                .particles
                .iter()
                .filter(|p| inside(p.position))
                .map(|p| p.id)
                .collect();
            let (lo, hi) = bounds(input, &ids).unwrap_or((spec.min, spec.max));
            Track {
                ids,
                pad_lo: lo - spec.min,
                pad_hi: spec.max - hi,
            }
        });
        match bounds(input, &track.ids) {
            Some((lo, hi)) => DomainBox {
                min: lo - track.pad_lo,
                max: hi + track.pad_hi,
                rves: spec.rves,
            },
            None => fixed,
        }
    }

    /// Adds the snapshot at `time` (s, strictly increasing); returns the samples completed by it.
    pub fn push(&mut self, time: f64, input: &SampleInput) -> Result<Vec<Sample>, HomogenizeError> {
        if !time.is_finite() {
            return Err(HomogenizeError::NonFinite(format!("time = {time}")));
        }
        if let Some(cur) = &self.current
            && time <= cur.time
        {
            return Err(HomogenizeError::BadDomain(format!(
                "snapshot times must increase: {time} s after {} s",
                cur.time
            )));
        }
        let mut domains = Vec::with_capacity(self.specs.len());
        for i in 0..self.specs.len() {
            let domain = self.domain_box(i, input);
            let spec = &self.specs[i];
            let inertia = match spec.a_xi {
                MicroAcceleration::ParticleAcceleration => Inertia::ParticleAcceleration,
                MicroAcceleration::CentralDifference => Inertia::Unavailable,
            };
            let stresses = homogenize(input, &domain, inertia, &spec.options)
                .map_err(|e| HomogenizeError::BadDomain(format!("domain {}: {e}", spec.name)))?;
            domains.push(DomainSample {
                name: spec.name.clone(),
                domain,
                contacts: stresses.rves.iter().map(|r| r.contacts).sum(),
                particles: stresses.rves.iter().map(|r| r.particles).sum(),
                stresses,
                unavailable: Vec::new(),
            });
        }
        apply_neighbour_faces(&self.specs, &mut domains);
        let new = Sample { time, domains };
        self.count += 1;
        let mut done = Vec::new();
        if let Some(mut cur) = self.current.take() {
            let next_xi = xis(&new);
            let cur_xi = xis(&cur);
            for (d, spec) in cur.domains.iter_mut().zip(&self.specs) {
                if spec.a_xi != MicroAcceleration::CentralDifference {
                    continue;
                }
                let di = self
                    .specs
                    .iter()
                    .position(|s| s.name == d.name)
                    .unwrap_or(0);
                match &self.previous {
                    Some((t0, prev_xi)) => {
                        let (hm, hp) = (cur.time - t0, time - cur.time);
                        let a: Vec<DVec3> = (0..cur_xi[di].len())
                            .map(|r| {
                                let (xm, x0, xp) = (prev_xi[di][r], cur_xi[di][r], next_xi[di][r]);
                                2.0 * ((xp - x0) / hp - (x0 - xm) / hm) / (hp + hm)
                            })
                            .collect();
                        d.stresses.set_micro_acceleration(&a);
                    }
                    None => d.unavailable.push((
                        "sigma".into(),
                        "central difference of ξ needs a sample before this one (first sample)"
                            .into(),
                    )),
                }
            }
            self.previous = Some((cur.time, cur_xi));
            done.push(cur);
        }
        self.current = Some(new);
        Ok(done)
    }

    /// Emits the pending sample now, with σ unavailable where it would need the next one, and
    /// keeps its ξ for the next central difference. A run calls this where it writes a
    /// checkpoint, so a resumed run ([`Sampler::restore`]) writes the same rows as an
    /// uninterrupted one.
    pub fn flush(&mut self) -> Vec<Sample> {
        let Some(mut cur) = self.current.take() else {
            return Vec::new();
        };
        for (d, spec) in cur.domains.iter_mut().zip(&self.specs) {
            if spec.a_xi == MicroAcceleration::CentralDifference {
                d.unavailable.push((
                    "sigma".into(),
                    "central difference of ξ is cut at a checkpoint".into(),
                ));
            }
        }
        self.previous = Some((cur.time, xis(&cur)));
        vec![cur]
    }

    /// The state to save with a checkpoint, taken right after [`Sampler::flush`] (`None` while a
    /// sample is pending).
    pub fn state(&self) -> Option<SamplerState> {
        if self.current.is_some() {
            return None;
        }
        Some(SamplerState {
            tracks: self
                .tracks
                .iter()
                .map(|t| {
                    t.as_ref().map(|t| {
                        let mut ids: Vec<u64> = t.ids.iter().copied().collect();
                        ids.sort_unstable();
                        (ids, t.pad_lo, t.pad_hi)
                    })
                })
                .collect(),
            previous: self.previous.clone(),
            count: self.count,
        })
    }

    /// A sampler for `specs` continuing from a saved state (a resumed run).
    pub fn restore(specs: Vec<DomainSpec>, state: SamplerState) -> Result<Self, HomogenizeError> {
        let mut s = Sampler::new(specs)?;
        if state.tracks.len() != s.specs.len() {
            return Err(HomogenizeError::BadDomain(format!(
                "saved sampler state has {} domains, the run {}",
                state.tracks.len(),
                s.specs.len()
            )));
        }
        s.tracks = state
            .tracks
            .into_iter()
            .map(|t| {
                t.map(|(ids, pad_lo, pad_hi)| Track {
                    ids: ids.into_iter().collect(),
                    pad_lo,
                    pad_hi,
                })
            })
            .collect();
        s.previous = state.previous;
        s.count = state.count;
        Ok(s)
    }

    /// Ends the series: returns the last sample (σ unavailable where it needs a next sample).
    pub fn finish(&mut self) -> Vec<Sample> {
        let Some(mut cur) = self.current.take() else {
            return Vec::new();
        };
        let reason = if self.count == 1 {
            "central difference of ξ needs samples before and after (single snapshot)"
        } else {
            "central difference of ξ needs a sample after this one (last sample)"
        };
        for (d, spec) in cur.domains.iter_mut().zip(&self.specs) {
            if spec.a_xi == MicroAcceleration::CentralDifference {
                d.unavailable.push(("sigma".into(), reason.into()));
            }
        }
        vec![cur]
    }
}

fn bounds(input: &SampleInput, ids: &HashSet<u64>) -> Option<(DVec3, DVec3)> {
    let mut it = input
        .particles
        .iter()
        .filter(|p| ids.contains(&p.id))
        .map(|p| p.position);
    let first = it.next()?;
    Some(it.fold((first, first), |(lo, hi), x| (lo.min(x), hi.max(x))))
}

/// `D = ∮ m n da` with face values `(m_α + m_β)/2` for the domains with [`Faces::Neighbours`].
fn apply_neighbour_faces(specs: &[DomainSpec], domains: &mut [DomainSample]) {
    let boxes: Vec<DomainBox> = domains.iter().map(|d| d.domain).collect();
    let ms: Vec<Tensor3> = domains.iter().map(|d| d.stresses.m).collect();
    for (i, spec) in specs.iter().enumerate() {
        if spec.options.faces != Faces::Neighbours {
            continue;
        }
        let b = boxes[i];
        let size = b.max - b.min;
        let mut d: Tensor2 = [[0.0; 3]; 3];
        for axis in 0..3 {
            let area = size.element_product() / size[axis];
            for sign in [-1.0f64, 1.0] {
                let neighbour = boxes.iter().position(|o| {
                    let touches = if sign > 0.0 {
                        o.min[axis] == b.max[axis]
                    } else {
                        o.max[axis] == b.min[axis]
                    };
                    touches
                        && (0..3)
                            .filter(|&a| a != axis)
                            .all(|a| o.min[a] == b.min[a] && o.max[a] == b.max[a])
                });
                for mm in 0..3 {
                    for k in 0..3 {
                        let own = ms[i][axis][k][mm];
                        let face = neighbour.map_or(own, |j| 0.5 * (own + ms[j][axis][k][mm]));
                        d[mm][k] += sign * area * face;
                    }
                }
            }
        }
        domains[i].stresses.set_divergence(d);
    }
}

/// Measure names in output order: second-order stresses, then couple stresses.
pub const SECOND_ORDER: [&str; 5] = [
    "s",
    "sigma",
    "sigma_no_inertia",
    "sigma_no_inertia_no_body_couple",
    "sigma_omega",
];
/// Third-order measures.
pub const THIRD_ORDER: [&str; 2] = ["m", "m_normalised"];

impl DomainSample {
    /// A second-order measure by name (`None` when unavailable or unknown).
    pub fn tensor2(&self, name: &str) -> Option<Tensor2> {
        let s = &self.stresses;
        match name {
            "s" => Some(s.s),
            "sigma" => s.sigma,
            "sigma_no_inertia" => Some(s.sigma_no_inertia),
            "sigma_no_inertia_no_body_couple" => Some(s.sigma_no_inertia_no_body_couple),
            "sigma_omega" => Some(s.sigma_omega),
            _ => None,
        }
    }
    /// A third-order measure by name.
    pub fn tensor3(&self, name: &str) -> Option<Tensor3> {
        match name {
            "m" => Some(self.stresses.m),
            "m_normalised" => Some(self.stresses.m_normalised),
            _ => None,
        }
    }
}

const AXES: [char; 3] = ['x', 'y', 'z'];

/// The `stress.csv` header for `specs`: `time`, then per domain and measure `.mean`, `.oct` and
/// the components `.t<ij>` (`.t<lkm>` for m, i, j, l, k, m in x, y, z), then `.contacts` and
/// `.particles`. For m, `.mean` is `|p^c|` and `.oct` is `τ^c`.
pub fn csv_header(specs: &[DomainSpec]) -> String {
    let mut cols = vec!["time".to_string()];
    for spec in specs {
        let d = &spec.name;
        for name in SECOND_ORDER {
            cols.push(format!("{d}.{name}.mean"));
            cols.push(format!("{d}.{name}.oct"));
            for i in AXES {
                for j in AXES {
                    cols.push(format!("{d}.{name}.t{i}{j}"));
                }
            }
        }
        for name in THIRD_ORDER {
            cols.push(format!("{d}.{name}.mean"));
            cols.push(format!("{d}.{name}.oct"));
            for l in AXES {
                for k in AXES {
                    for m in AXES {
                        cols.push(format!("{d}.{name}.t{l}{k}{m}"));
                    }
                }
            }
        }
        cols.push(format!("{d}.contacts"));
        cols.push(format!("{d}.particles"));
    }
    cols.join(",")
}

/// One `stress.csv` row (columns of [`csv_header`]); unavailable measures are empty cells.
pub fn csv_row(sample: &Sample) -> String {
    let mut cols = vec![format!("{:e}", sample.time)];
    for d in &sample.domains {
        for name in SECOND_ORDER {
            match d.tensor2(name) {
                Some(t) => {
                    cols.push(format!("{:e}", mean(&t)));
                    cols.push(format!("{:e}", octahedral(&t)));
                    cols.extend(t.iter().flatten().map(|x| format!("{x:e}")));
                }
                None => cols.extend(std::iter::repeat_n(String::new(), 11)),
            }
        }
        for name in THIRD_ORDER {
            let m = d.tensor3(name).unwrap_or([[[0.0; 3]; 3]; 3]);
            cols.push(format!("{:e}", couple_mean_norm(&m)));
            cols.push(format!("{:e}", couple_octahedral(&m)));
            cols.extend(m.iter().flatten().flatten().map(|x| format!("{x:e}")));
        }
        cols.push(d.contacts.to_string());
        cols.push(d.particles.to_string());
    }
    cols.join(",")
}
