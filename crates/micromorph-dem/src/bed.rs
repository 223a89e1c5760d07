//! Bed generation: grains on a jittered lattice drawn from a gradation, and deposition until the
//! bed is at rest.

use glam::DVec3;
use micromorph_geometry::Ellipsoid;
use micromorph_integrator::{BodyFlags, RigidBody};

use micromorph_geometry::Plane;

use crate::{DemError, Grains, Simulation, Wall, rng::Rng};

/// The five walls of an open-top box `[min, max]` (floor and four sides; normals inward).
pub fn open_box(min: DVec3, max: DVec3, material: usize) -> Result<Vec<Wall>, DemError> {
    let size = max - min;
    if !(size.min_element() > 0.0) || !size.is_finite() {
        return Err(DemError::Invalid(format!(
            "container min = {:?}, max = {:?}: need finite corners with max > min on every axis",
            min.to_array(),
            max.to_array()
        )));
    }
    let planes = [
        (min, DVec3::Z),
        (min, DVec3::X),
        (max, DVec3::NEG_X),
        (min, DVec3::Y),
        (max, DVec3::NEG_Y),
    ];
    Ok(planes
        .into_iter()
        .map(|(p, n)| Wall {
            plane: Plane::new(p, n).expect("unit axis normal"),
            material,
        })
        .collect())
}

/// A discrete gradation of semi-axes `a` (m) with number fractions; `b = ratio_b·a`,
/// `c = ratio_c·a`.
#[derive(Clone, Debug, PartialEq)]
pub struct Gradation {
    /// Long semi-axes of the size classes (m).
    pub semi_axis: Vec<f64>,
    /// Number fraction of each class (normalised here; must be ≥ 0, not all 0).
    pub fraction: Vec<f64>,
    /// `b/a`.
    pub ratio_b: f64,
    /// `c/a`.
    pub ratio_c: f64,
}

impl Gradation {
    /// Checks the gradation.
    pub fn validate(&self) -> Result<(), DemError> {
        if self.semi_axis.is_empty() || self.semi_axis.len() != self.fraction.len() {
            return Err(DemError::Invalid(format!(
                "gradation: {} sizes and {} fractions: need the same, non-zero number",
                self.semi_axis.len(),
                self.fraction.len()
            )));
        }
        if let Some(a) = self
            .semi_axis
            .iter()
            .find(|a| !(**a > 0.0 && a.is_finite()))
        {
            return Err(DemError::Invalid(format!(
                "gradation.semi_axis contains {a} m: sizes must be > 0"
            )));
        }
        if self.fraction.iter().any(|f| !(*f >= 0.0)) || self.fraction.iter().sum::<f64>() <= 0.0 {
            return Err(DemError::Invalid(format!(
                "gradation.fraction = {:?}: fractions must be ≥ 0 and not all zero",
                self.fraction
            )));
        }
        for (k, r) in [("ratio_b", self.ratio_b), ("ratio_c", self.ratio_c)] {
            if !(r > 0.0 && r <= 1.0) {
                return Err(DemError::Invalid(format!(
                    "gradation.{k} = {r}: must lie in (0, 1]"
                )));
            }
        }
        Ok(())
    }

    /// Largest semi-axis of any grain (m).
    pub fn max_semi_axis(&self) -> f64 {
        self.semi_axis.iter().copied().fold(0.0, f64::max)
    }

    /// Draws the semi-axes of one grain.
    pub fn draw(&self, rng: &mut Rng) -> DVec3 {
        let total: f64 = self.fraction.iter().sum();
        let mut u = rng.uniform() * total;
        let mut a = *self.semi_axis.last().unwrap_or(&0.0);
        for (s, f) in self.semi_axis.iter().zip(&self.fraction) {
            if u < *f {
                a = *s;
                break;
            }
            u -= f;
        }
        DVec3::new(a, self.ratio_b * a, self.ratio_c * a)
    }
}

/// Where and how many grains to place.
#[derive(Clone, Debug, PartialEq)]
pub struct BedSpec {
    /// Number of grains.
    pub count: usize,
    /// Lower corner of the region to fill (m).
    pub min: DVec3,
    /// Upper corner (m).
    pub max: DVec3,
    /// Sizes.
    pub gradation: Gradation,
    /// Material index of the grains.
    pub material: usize,
    /// Density (kg/m³) for mass and inertia.
    pub density: f64,
    /// Random offset of each grain inside its lattice cell, as a fraction of the free room (0–1).
    pub jitter: f64,
}

/// Places `spec.count` grains on a cubic lattice of spacing `2.1 a_max`, filled from the bottom
/// layer up, each jittered and randomly oriented. Ids are 0..count.
pub fn lattice_bed(spec: &BedSpec, rng: &mut Rng) -> Result<Grains, DemError> {
    spec.gradation.validate()?;
    let size = spec.max - spec.min;
    if !(size.min_element() > 0.0) {
        return Err(DemError::Invalid(format!(
            "bed region min = {:?}, max = {:?}: need max > min on every axis",
            spec.min.to_array(),
            spec.max.to_array()
        )));
    }
    let amax = spec.gradation.max_semi_axis();
    let spacing = 2.1 * amax;
    let dims: Vec<usize> = (0..3)
        .map(|a| (size[a] / spacing).floor() as usize)
        .collect();
    let capacity = dims[0] * dims[1] * dims[2];
    if spec.count > capacity {
        return Err(DemError::Invalid(format!(
            "bed.count = {}: the region {:?} to {:?} holds at most {capacity} grains at lattice spacing {spacing:e} m (2.1 × the largest semi-axis)",
            spec.count,
            spec.min.to_array(),
            spec.max.to_array()
        )));
    }
    let room = 0.5 * spacing - amax;
    let mut grains = Grains::default();
    let (nx, ny) = (dims[0], dims[1]);
    for k in 0..spec.count {
        let (i, j, l) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let centre = spec.min
            + DVec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * spacing
            + DVec3::new(
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
                rng.range(-1.0, 1.0),
            ) * (room * spec.jitter);
        let axes = spec.gradation.draw(rng);
        let q = rng.rotation();
        let e = Ellipsoid::new(centre, q, axes)
            .map_err(|e| DemError::Invalid(format!("bed grain {k}: {e}")))?;
        let body = RigidBody::new(
            centre,
            e.orientation(),
            e.mass(spec.density),
            e.principal_inertia(spec.density),
            BodyFlags::default(),
        );
        grains.push(k as u64, axes, spec.material, body);
    }
    Ok(grains)
}

/// How a deposition ended.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SettleReport {
    /// Steps taken.
    pub steps: u64,
    /// Largest kinetic energy (translation + rotation) of any grain at the end (J).
    pub max_kinetic: f64,
    /// Unbalanced-force ratio at the end.
    pub unbalanced: f64,
    /// True when both thresholds were met before `max_steps`.
    pub settled: bool,
}

/// Largest kinetic energy of any grain (J), from the half-step velocities.
fn max_kinetic(sim: &Simulation) -> f64 {
    sim.grains
        .body
        .iter()
        .map(|b| {
            let w = b.angular_velocity;
            0.5 * (b.mass * b.velocity.length_squared() + w.dot(b.angular_momentum_world))
        })
        .fold(0.0, f64::max)
}

/// Steps until every grain's kinetic energy is below `max_kinetic` (J) and the unbalanced-force
/// ratio below `unbalanced` (checked every 100 steps), or `max_steps`. Every grain, not the
/// mean: a grain still in the air fails it, even when it sinks slowly through heavy damping.
pub fn settle(
    sim: &mut Simulation,
    max_steps: u64,
    max_kinetic: f64,
    unbalanced: f64,
) -> Result<SettleReport, DemError> {
    settle_observed(sim, max_steps, max_kinetic, unbalanced, |_| true)
}

/// [`settle`] that calls `observe` after every step (progress; it may also change settings,
/// e.g. switch on damping once the grains have landed). `observe` returning `false` stops the
/// deposition there (the report then has `settled == false`).
pub fn settle_observed(
    sim: &mut Simulation,
    max_steps: u64,
    max_kinetic_limit: f64,
    unbalanced: f64,
    mut observe: impl FnMut(&mut Simulation) -> bool,
) -> Result<SettleReport, DemError> {
    let report = |sim: &Simulation, steps, settled| SettleReport {
        steps,
        max_kinetic: max_kinetic(sim),
        unbalanced: sim.unbalanced_force_ratio(),
        settled,
    };
    let mut steps = 0;
    while steps < max_steps {
        sim.step()?;
        steps += 1;
        if !observe(sim) {
            return Ok(report(sim, steps, false));
        }
        if steps % 100 == 0 {
            let r = report(sim, steps, true);
            if r.max_kinetic < max_kinetic_limit && r.unbalanced < unbalanced {
                return Ok(r);
            }
        }
    }
    Ok(report(sim, steps, false))
}

/// Height of a bed's free surface (m): the 98th percentile of the grain centre heights plus the
/// mean minor semi-axis (settled grains lie with their shortest axis near vertical). The
/// percentile ignores the odd grain that came to rest on top of the others.
pub fn surface_height(grains: &Grains) -> f64 {
    if grains.is_empty() {
        return f64::NAN;
    }
    let mut z: Vec<f64> = grains.body.iter().map(|b| b.position.z).collect();
    z.sort_by(f64::total_cmp);
    let k = ((z.len() - 1) as f64 * 0.98).round() as usize;
    let c = grains
        .semi_axes
        .iter()
        .map(|a| a.min_element())
        .sum::<f64>()
        / grains.len() as f64;
    z[k] + c
}
