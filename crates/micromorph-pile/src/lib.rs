//! The pile-penetration scenario of the paper (§3.1, Fig. 4–5): a prolate ellipsoid "pile" with
//! a vertical long axis, driven down at constant speed into a deposited bed as a kinematic body
//! (infinite mass, no rotation, its contact force logged), and the averaging box on its axis
//! just below the initial tip, split into fixed RVEs.
//!
//! ```
//! use glam::{DVec2, DVec3};
//! use micromorph_dem::{settle, surface_height};
//! use micromorph_pile::Pile;
//! use micromorph_scenario::demo;
//!
//! let mut sim = demo::small_bed(60, 0.008, 0.05).build(demo::soft_config(0.5), 7).unwrap();
//! settle(&mut sim, 20_000, 1e-10, 0.05).unwrap();
//! let pile = Pile { axis: DVec2::ZERO, radius: 2e-3, half_length: 6e-3, speed: 0.25, gap: 5e-4 };
//! let surface = surface_height(sim.grains());
//! let k = pile.place(&mut sim, surface).unwrap();
//! for _ in 0..400 {
//!     sim.step().unwrap();
//! }
//! assert!(Pile::tip_height(&sim, k) < surface); // it has entered the bed
//! assert!(sim.body_forces()[k].z > 0.0);        // and the bed pushes back
//! ```
#![forbid(unsafe_code)]

use glam::{DQuat, DVec2, DVec3};
use micromorph_dem::{DemError, KinematicBody, Simulation};
use micromorph_geometry::{Ellipsoid, SolverOptions, ellipsoid_ellipsoid};

/// The pile: a prolate ellipsoid of revolution with its long axis vertical (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pile {
    /// Horizontal position of the axis `(x, y)` (m).
    pub axis: DVec2,
    /// Equatorial semi-axis (m): the pile is `2·radius` wide.
    pub radius: f64,
    /// Vertical semi-axis (m).
    pub half_length: f64,
    /// Downward speed (m/s).
    pub speed: f64,
    /// Height of the tip above the bed surface at the start (m).
    pub gap: f64,
}

impl Pile {
    /// Checks the values; the error names the key.
    pub fn validate(&self) -> Result<(), DemError> {
        for (k, v) in [
            ("radius", self.radius),
            ("half_length", self.half_length),
            ("speed", self.speed),
        ] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DemError::Invalid(format!(
                    "pile.{k} = {v}: must be finite and > 0"
                )));
            }
        }
        if self.half_length < self.radius {
            return Err(DemError::Invalid(format!(
                "pile.half_length = {} m < pile.radius = {} m: the pile is prolate, its vertical semi-axis the longest",
                self.half_length, self.radius
            )));
        }
        if !(self.gap >= 0.0 && self.gap.is_finite() && self.axis.is_finite()) {
            return Err(DemError::Invalid(format!(
                "pile.gap = {} m, pile.axis = {:?}: need a finite gap ≥ 0 and a finite axis",
                self.gap,
                self.axis.to_array()
            )));
        }
        Ok(())
    }

    /// Adds the pile to `sim` as a kinematic body of material 0 with its tip at
    /// [`Pile::start_tip`] (`gap` above `surface`, m, unless a grain is in the way); returns its
    /// body index.
    pub fn place(&self, sim: &mut Simulation, surface: f64) -> Result<usize, DemError> {
        self.validate()?;
        let tip = self.start_tip(sim, surface);
        sim.add_body(KinematicBody {
            semi_axes: self.semi_axes(),
            position: self.centre_at(tip),
            orientation: DQuat::IDENTITY,
            velocity: DVec3::new(0.0, 0.0, -self.speed),
            material: 0,
        })
    }

    /// Height of the tip at the start (m): `gap` above `surface`. The surface is a percentile of
    /// the bed (`surface_height`), so a grain that came to rest on top of the others can reach
    /// above it; when such a grain would overlap the pile there, the tip starts `gap` above the
    /// bounding sphere of the highest grain under the pile instead, so the pile never starts
    /// inside a grain (which the watchdog would stop at once).
    pub fn start_tip(&self, sim: &Simulation, surface: f64) -> f64 {
        let nominal = surface + self.gap;
        let Ok(pile) = Ellipsoid::new(self.centre_at(nominal), DQuat::IDENTITY, self.semi_axes())
        else {
            return nominal; // not a valid shape: add_body reports it
        };
        let g = sim.grains();
        // Grains whose bounding sphere reaches into the pile's vertical cylinder, with the tops
        // of those spheres.
        let under: Vec<(usize, f64)> = (0..g.len())
            .filter_map(|k| {
                let (x, r) = (g.body[k].position, g.semi_axes[k].max_element());
                let off = DVec2::new(x.x, x.y) - self.axis;
                (off.length() < self.radius + r).then_some((k, x.z + r))
            })
            .collect();
        let in_the_way = under.iter().any(|&(k, _)| {
            Ellipsoid::new(g.body[k].position, g.body[k].orientation, g.semi_axes[k]).is_ok_and(
                |e| ellipsoid_ellipsoid(&pile, &e, None, &SolverOptions::default()).depth > 0.0,
            )
        });
        if !in_the_way {
            return nominal;
        }
        under.iter().map(|&(_, top)| top).fold(surface, f64::max) + self.gap
    }

    fn semi_axes(&self) -> DVec3 {
        DVec3::new(self.radius, self.radius, self.half_length)
    }

    /// The pile's centre when its tip is at height `tip` (m).
    fn centre_at(&self, tip: f64) -> DVec3 {
        DVec3::new(self.axis.x, self.axis.y, tip + self.half_length)
    }

    /// Height of the tip of body `k` (m).
    pub fn tip_height(sim: &Simulation, k: usize) -> f64 {
        let b = &sim.bodies[k];
        b.position.z - b.semi_axes.z
    }

    /// The averaging box on the pile axis: `width = (wx, wy)` (m) wide, `depth` (m) deep, its top
    /// `top_below_surface` (m) under `surface`. Returns `(min, max)`.
    pub fn averaging_box(
        &self,
        surface: f64,
        width: DVec2,
        depth: f64,
        top_below_surface: f64,
    ) -> (DVec3, DVec3) {
        let top = surface - top_below_surface;
        let half = 0.5 * width;
        (
            DVec3::new(self.axis.x - half.x, self.axis.y - half.y, top - depth),
            DVec3::new(self.axis.x + half.x, self.axis.y + half.y, top),
        )
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use micromorph_dem::{settle, surface_height};
    use micromorph_scenario::demo;

    fn bed() -> Simulation {
        let (config, bed) = (demo::soft_config(0.5), demo::small_bed(80, 0.008, 0.06));
        let mut sim = bed.build(config, 11).unwrap();
        settle(&mut sim, 30_000, 1e-10, 0.05).unwrap();
        sim
    }

    fn pile() -> Pile {
        Pile {
            axis: DVec2::ZERO,
            radius: 2e-3,
            half_length: 6e-3,
            speed: 0.25,
            gap: 5e-4,
        }
    }

    /// The tip descends at the prescribed speed, exactly; nothing touches it until it reaches
    /// the surface, and then the bed resists (an upward force that grows with the penetration).
    #[test]
    fn pile_moves_at_its_speed_and_meets_resistance() {
        let mut sim = bed();
        let surface = surface_height(sim.grains());
        let p = pile();
        let k = p.place(&mut sim, surface).unwrap();
        let tip0 = Pile::tip_height(&sim, k);
        assert!((tip0 - surface - p.gap).abs() < 1e-15);
        let steps_to_surface = (p.gap / (p.speed * sim.config.dt)) as usize;
        let mut first_force = None;
        let mut force_at = Vec::new();
        for s in 1..=600 {
            sim.step().unwrap();
            if first_force.is_none() && sim.body_forces()[k].z > 0.0 {
                first_force = Some(s);
            }
            force_at.push(sim.body_forces()[k].z);
        }
        // The bed is deposited (not at step 0), so the body moves speed·dt in every step.
        let expected = tip0 - p.speed * sim.config.dt * 600.0;
        assert!((Pile::tip_height(&sim, k) - expected).abs() < 1e-12);
        let first = first_force.expect("the pile met the bed");
        // The surface estimate is good to about a grain diameter (2 mm).
        let per_step = p.speed * sim.config.dt;
        assert!(
            first as f64 <= (p.gap + 2e-3) / per_step,
            "contact at step {first}"
        );
        assert!(first as f64 >= steps_to_surface as f64 - 2e-3 / per_step);
        // Once in, the bed pushes back: the mean force of the last 100 steps is upward.
        let late: f64 = force_at[500..].iter().sum::<f64>() / 100.0;
        assert!(late > 0.0, "mean force {late} N");
    }

    /// A grain resting on top of the bed, on the axis and above the percentile surface, would sit
    /// inside the pile at its nominal start: the pile starts above it instead, untouched.
    #[test]
    fn a_grain_above_the_surface_on_the_axis_lifts_the_start() {
        let mut sim = bed();
        let surface = surface_height(sim.grains());
        let p = pile();
        // The grain nearest the axis among the top ones, moved onto the axis just under the
        // nominal tip (so the pile there would hold it half inside).
        let k = (0..sim.grains().len())
            .max_by(|&a, &b| {
                let z = |i: usize| sim.grains().body[i].position.z;
                z(a).total_cmp(&z(b))
            })
            .unwrap();
        let a = sim.grains().semi_axes[k];
        sim.grains_mut().body[k].position = DVec3::new(0.0, 0.0, surface + p.gap);
        let nominal =
            Ellipsoid::new(p.centre_at(surface + p.gap), DQuat::IDENTITY, p.semi_axes()).unwrap();
        let grain = Ellipsoid::new(
            sim.grains().body[k].position,
            sim.grains().body[k].orientation,
            a,
        )
        .unwrap();
        let depth = ellipsoid_ellipsoid(&nominal, &grain, None, &SolverOptions::default()).depth;
        assert!(
            depth > 0.1 * a.min_element(),
            "the nominal pile would overlap by {depth} m"
        );
        let b = p.place(&mut sim, surface).unwrap();
        let tip = Pile::tip_height(&sim, b);
        assert!(
            (tip - (surface + p.gap + a.max_element() + p.gap)).abs() < 1e-12,
            "tip {tip} m"
        );
        sim.step().unwrap();
        assert_eq!(
            sim.body_forces()[b],
            DVec3::ZERO,
            "nothing touches the pile at the start"
        );
    }

    #[test]
    fn bad_pile_values_are_named() {
        let mut sim = bed();
        let mut p = pile();
        p.radius = -1.0;
        let e = p.place(&mut sim, 0.01).unwrap_err().to_string();
        assert!(e.contains("pile.radius = -1"), "{e}");
        let mut p = pile();
        p.half_length = 1e-3;
        let e = p.place(&mut sim, 0.01).unwrap_err().to_string();
        assert!(e.contains("pile.half_length"), "{e}");
    }

    #[test]
    fn averaging_box_sits_on_the_axis_below_the_surface() {
        let p = Pile {
            axis: DVec2::new(0.01, -0.02),
            ..pile()
        };
        let (lo, hi) = p.averaging_box(0.05, DVec2::new(0.02, 0.01), 0.03, 0.002);
        assert_eq!(hi.z, 0.048);
        assert!((lo.z - 0.018).abs() < 1e-15);
        assert_eq!(0.5 * (lo.x + hi.x), 0.01);
        assert_eq!(0.5 * (lo.y + hi.y), -0.02);
    }
}
