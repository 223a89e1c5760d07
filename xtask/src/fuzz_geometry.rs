//! Fuzzing the contact kernel: random pairs (aspect ratios up to 20:1, depths from grazing to
//! deep, random placements), each solved cold with the engine options, cold with exact gaps, and
//! warm after a small relative motion. Every result must be finite; statuses and iteration counts
//! are tallied.

use std::fmt;

use glam::DVec3;
use micromorph_geometry::{
    ContactGeometry, ContactStatus, Ellipsoid, SolverOptions, ellipsoid_ellipsoid,
};
use micromorph_testkit::{Rng, samples};

/// Tallies of one solve mode.
#[derive(Default)]
pub struct Tally {
    solves: usize,
    separated: usize,
    not_converged: usize,
    non_finite: usize,
    histogram: [usize; 8], // iterations 0, 1, 2, 3, 4, 5–8, 9–16, > 16
    total_iterations: u64,
}

impl Tally {
    fn add(&mut self, c: &ContactGeometry) {
        self.solves += 1;
        let finite = c.depth.is_finite()
            && c.normal.is_finite()
            && c.point.is_finite()
            && c.point1.is_finite()
            && c.point2.is_finite()
            && c.curvature1.is_finite()
            && c.curvature2.is_finite()
            && c.effective_radius.is_finite()
            && (c.normal.length() - 1.0).abs() < 1e-12;
        if !finite {
            self.non_finite += 1;
        }
        match c.status {
            ContactStatus::Separated => self.separated += 1,
            ContactStatus::NotConverged => self.not_converged += 1,
            _ => {}
        }
        let bin = match c.iterations {
            0..=4 => c.iterations as usize,
            5..=8 => 5,
            9..=16 => 6,
            _ => 7,
        };
        self.histogram[bin] += 1;
        self.total_iterations += u64::from(c.iterations);
    }
}

/// The fuzz report.
pub struct Report {
    pairs: usize,
    seed: u64,
    cold: Tally,
    exact: Tally,
    warm: Tally,
}

impl Report {
    /// Fails when any result was not finite.
    pub fn check(&self) -> anyhow::Result<()> {
        let bad = self.cold.non_finite + self.exact.non_finite + self.warm.non_finite;
        if bad > 0 {
            anyhow::bail!("fuzz-geometry: {bad} results with non-finite fields");
        }
        Ok(())
    }
}

fn random_axes(rng: &mut Rng) -> DVec3 {
    let a = rng.range(1e-3, 2.5e-3);
    // Aspect ratios up to 20:1, each axis shorter or longer than a.
    DVec3::new(
        a,
        a * rng.log_range(0.05, 1.0),
        a * rng.log_range(0.05, 1.0),
    )
}

/// Runs `pairs` random pairs from `seed`.
pub fn run(pairs: usize, seed: u64) -> Report {
    let mut rng = Rng::new(seed);
    let engine = SolverOptions::default();
    let exact = SolverOptions::exact_gap();
    let mut report = Report {
        pairs,
        seed,
        cold: Tally::default(),
        exact: Tally::default(),
        warm: Tally::default(),
    };
    for i in 0..pairs {
        let (a1, a2) = (random_axes(&mut rng), random_axes(&mut rng));
        let ell = a1.min_element().min(a2.min_element());
        let (e1, e2) = if i % 5 == 4 {
            // A random placement inside the bounding-sphere distance: anything goes.
            let e1 = Ellipsoid::new(DVec3::ZERO, samples::random_rotation(&mut rng), a1).unwrap();
            let dist = rng.range(0.0, 1.0) * (a1.max_element() + a2.max_element());
            let c2 = samples::random_direction(&mut rng) * dist;
            (
                e1,
                Ellipsoid::new(c2, samples::random_rotation(&mut rng), a2).unwrap(),
            )
        } else {
            let mag = rng.log_range(1e-9, 0.3);
            let rel = if rng.uniform() < 0.5 { mag } else { -mag };
            let p = samples::touching_pair(&mut rng, a1, a2, rel * ell);
            (p.body1, p.body2)
        };
        let cold = ellipsoid_ellipsoid(&e1, &e2, None, &engine);
        report.cold.add(&cold);
        let full = ellipsoid_ellipsoid(&e1, &e2, None, &exact);
        report.exact.add(&full);
        // One DEM step later: ~5e-4 ℓ of relative travel and 1e-4 rad of relative rotation.
        let e2b = samples::nudge(&mut rng, &e2, 5e-4 * ell, 1e-4);
        let warm = ellipsoid_ellipsoid(&e1, &e2b, Some(full.normal), &engine);
        report.warm.add(&warm);
    }
    report
}

impl fmt::Display for Report {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        writeln!(
            f,
            "fuzz-geometry: {} pairs, seed {}, aspect ratios up to 20:1",
            self.pairs, self.seed
        )?;
        writeln!(
            f,
            "| mode | solves | separated | not converged | non-finite | mean iter | 0 | 1 | 2 | 3 | 4 | 5–8 | 9–16 | >16 |"
        )?;
        writeln!(
            f,
            "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|"
        )?;
        for (name, t) in [
            ("cold, engine (early rejection)", &self.cold),
            ("cold, exact gap", &self.exact),
            ("warm, after one step", &self.warm),
        ] {
            write!(
                f,
                "| {name} | {} | {} | {} ({:.2e}) | {} | {:.2} |",
                t.solves,
                t.separated,
                t.not_converged,
                t.not_converged as f64 / t.solves.max(1) as f64,
                t.non_finite,
                t.total_iterations as f64 / t.solves.max(1) as f64
            )?;
            for h in t.histogram {
                write!(f, " {h} |")?;
            }
            writeln!(f)?;
        }
        Ok(())
    }
}
