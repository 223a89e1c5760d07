//! The cavity-expansion scenario of the paper (§3.2, Fig. 6–7): the grains whose centres lie
//! within a radius of a point inside a deposited bed are launched radially outward; they throw
//! the bed up and it settles again. The averaging domain follows the grains it started with
//! (a tracked domain of [`micromorph_homogenize::Sampler`]).
//!
//! ```
//! use glam::DVec3;
//! use micromorph_cavity::Cavity;
//! use micromorph_dem::settle;
//! use micromorph_scenario::demo;
//!
//! let mut sim = demo::small_bed(100, 0.008, 0.05).build(demo::soft_config(0.3), 7).unwrap();
//! settle(&mut sim, 20_000, 1e-10, 0.05).unwrap();
//! let cavity = Cavity { centre: DVec3::new(0.0, 0.0, 0.004), radius: 4e-3, speed: 1.0 };
//! let launched = cavity.launch(&mut sim).unwrap();
//! assert!(launched > 0);
//! ```
#![forbid(unsafe_code)]

use glam::DVec3;
use micromorph_dem::{DemError, Simulation};

/// The launched cluster (SI units).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Cavity {
    /// Centre of the cluster (m).
    pub centre: DVec3,
    /// Grains whose centres lie within this distance of `centre` are launched (m).
    pub radius: f64,
    /// Radial outward speed given to them (m/s).
    pub speed: f64,
}

impl Cavity {
    /// Checks the values; the error names the key.
    pub fn validate(&self) -> Result<(), DemError> {
        for (k, v) in [("radius", self.radius), ("speed", self.speed)] {
            if !(v > 0.0 && v.is_finite()) {
                return Err(DemError::Invalid(format!(
                    "cavity.{k} = {v}: must be finite and > 0"
                )));
            }
        }
        if !self.centre.is_finite() {
            return Err(DemError::Invalid(format!(
                "cavity.centre = {:?}: must be finite",
                self.centre.to_array()
            )));
        }
        Ok(())
    }

    /// Sets the velocity of every grain within `radius` of `centre` to `speed` along the ray
    /// from the centre (a grain exactly at the centre goes up), leaving its spin; returns how
    /// many were launched. An empty cluster is an error naming the radius.
    pub fn launch(&self, sim: &mut Simulation) -> Result<usize, DemError> {
        self.validate()?;
        let mut n = 0;
        for b in &mut sim.grains_mut().body {
            let r = b.position - self.centre;
            if r.length() < self.radius {
                b.velocity = r.try_normalize().unwrap_or(DVec3::Z) * self.speed;
                n += 1;
            }
        }
        if n == 0 {
            return Err(DemError::Invalid(format!(
                "cavity.radius = {} m: no grain centre lies within it of cavity.centre = {:?}",
                self.radius,
                self.centre.to_array()
            )));
        }
        Ok(n)
    }

    /// The averaging domain centred on the cavity, `size` (m) along x, y, z: `(min, max)`.
    pub fn averaging_box(&self, size: DVec3) -> (DVec3, DVec3) {
        (self.centre - 0.5 * size, self.centre + 0.5 * size)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use micromorph_dem::settle;
    use micromorph_scenario::demo;

    fn bed() -> Simulation {
        let (config, bed) = (demo::soft_config(0.3), demo::small_bed(100, 0.008, 0.08));
        let mut sim = bed.build(config, 13).unwrap();
        settle(&mut sim, 40_000, 1e-10, 0.05).unwrap();
        sim
    }

    /// Exactly the grains inside the radius move, radially, at the given speed; the bed then
    /// rises (its centre of mass goes up) and comes down again under gravity.
    #[test]
    fn launch_is_radial_and_throws_the_bed_up() {
        let mut sim = bed();
        let c = Cavity {
            centre: DVec3::new(0.0, 0.0, 0.005),
            radius: 4e-3,
            speed: 1.5,
        };
        let before: Vec<DVec3> = sim.grains().body.iter().map(|b| b.velocity).collect();
        let n = c.launch(&mut sim).unwrap();
        let mut inside = 0;
        for (b, v0) in sim.grains().body.iter().zip(&before) {
            let r = b.position - c.centre;
            if r.length() < c.radius {
                inside += 1;
                assert!((b.velocity.length() - 1.5).abs() < 1e-12);
                assert!(b.velocity.normalize().dot(r.normalize()) > 1.0 - 1e-12);
            } else {
                assert_eq!(b.velocity, *v0);
            }
        }
        assert_eq!(n, inside);
        let height = |s: &Simulation| {
            let m: f64 = s.grains().body.iter().map(|b| b.mass).sum();
            s.grains()
                .body
                .iter()
                .map(|b| b.mass * b.position.z)
                .sum::<f64>()
                / m
        };
        let h0 = height(&sim);
        let mut peak = h0;
        for _ in 0..6000 {
            sim.step().unwrap();
            peak = peak.max(height(&sim));
        }
        assert!(peak > h0 + 1e-5, "bed rose by {}", peak - h0);
        assert!(height(&sim) < peak, "and came down again");
    }

    #[test]
    fn empty_cluster_is_an_error_naming_the_radius() {
        let mut sim = bed();
        let c = Cavity {
            centre: DVec3::new(0.0, 0.0, 1.0),
            radius: 1e-3,
            speed: 1.0,
        };
        let e = c.launch(&mut sim).unwrap_err().to_string();
        assert!(e.contains("cavity.radius = 0.001"), "{e}");
    }
}
