//! What the micromorph scenarios (pile penetration, cavity expansion) share.
//!
//! * [`Bed`]: a bed of grains on a jittered lattice in an open box, given a downward start
//!   speed so it deposits in less simulated time, ready for [`micromorph_dem::settle`].
//! * [`Snapshot`]: the engine's state as [`micromorph_homogenize`] records — particles,
//!   grain–grain contacts and wall/body contacts — at the instant of the last force evaluation,
//!   so positions, contact points and forces belong together.
//!
//! ```
//! use glam::DVec3;
//! use micromorph_dem::settle;
//! use micromorph_homogenize::{DomainBox, Inertia, Options, homogenize};
//! use micromorph_scenario::{Snapshot, demo};
//!
//! let mut sim = demo::small_bed(40, 0.006, 0.05).build(demo::soft_config(0.5), 7).unwrap();
//! settle(&mut sim, 20_000, 1e-10, 0.05).unwrap();
//! let snap = Snapshot::of(&sim);
//! let domain = DomainBox { min: DVec3::new(-0.006, -0.006, 0.0), max: DVec3::new(0.006, 0.006, 0.004), rves: [1, 1, 1] };
//! let options = Options { boundary_contacts: true, ..Options::default() };
//! let stresses = homogenize(&snap.input(sim.config.gravity), &domain, Inertia::ParticleAcceleration, &options).unwrap();
//! assert!(stresses.s[2][2] < 0.0); // the bottom layer carries the weight in compression
//! ```
#![forbid(unsafe_code)]

pub mod demo;

use glam::DVec3;
use micromorph_dem::{
    BedSpec, DemError, EngineConfig, Gradation, Partner, Simulation, lattice_bed, open_box,
    rng::Rng,
};
use micromorph_homogenize::{BoundaryContact, Contact, Particle, SampleInput};

/// A bed to deposit: grains on a lattice filling an open box `[container_min, container_max]`
/// from the floor up (SI units; z is up).
#[derive(Clone, Debug, PartialEq)]
pub struct Bed {
    /// Number of grains.
    pub count: usize,
    /// Lower corner of the container (m); the floor is at `container_min.z`.
    pub container_min: DVec3,
    /// Upper corner (m); the box has no lid, the lattice fills up to this height at most.
    pub container_max: DVec3,
    /// Grain sizes.
    pub gradation: Gradation,
    /// Random offset of each grain in its lattice cell, as a fraction of the free room (0–1).
    pub jitter: f64,
    /// Downward speed every grain starts with (m/s), so a tall lattice lands sooner.
    pub start_speed: f64,
}

impl Bed {
    /// The simulation of the undeposited bed under `config` (grains of material 0, walls of
    /// material 0), seeded by `seed`. Errors name the value at fault.
    pub fn build(&self, config: EngineConfig, seed: u64) -> Result<Simulation, DemError> {
        if !(self.start_speed >= 0.0 && self.start_speed.is_finite()) {
            return Err(DemError::Invalid(format!(
                "start_speed = {} m/s: must be finite and ≥ 0",
                self.start_speed
            )));
        }
        let Some(material) = config.materials.first() else {
            return Err(DemError::Invalid(
                "materials: at least one material is needed".into(),
            ));
        };
        let spec = BedSpec {
            count: self.count,
            min: self.container_min,
            max: self.container_max,
            gradation: self.gradation.clone(),
            material: 0,
            density: material.density,
            jitter: self.jitter,
        };
        let mut rng = Rng::new(seed);
        let mut grains = lattice_bed(&spec, &mut rng)?;
        for b in &mut grains.body {
            b.velocity = DVec3::new(0.0, 0.0, -self.start_speed);
        }
        let walls = open_box(self.container_min, self.container_max, 0)?;
        Simulation::new(config, grains, walls, vec![], seed)
    }
}

/// The engine's state as homogenization records. The engine evaluates forces at step n and
/// then integrates to n + 1; the snapshot puts every grain back at step n
/// (`x_n = x_{n+1} − v_{n+½}Δt`, `v_n ≈ v_{n+½} − ½Δt a_n`), where its contacts were found.
#[derive(Clone, Debug, Default)]
pub struct Snapshot {
    /// Time of the force evaluation (s).
    pub time: f64,
    /// One record per grain (id, centre, mass, velocity, acceleration with gravity).
    pub particles: Vec<Particle>,
    /// Grain–grain contacts; the force is the force on `p`.
    pub contacts: Vec<Contact>,
    /// Contacts with walls and kinematic bodies; the force is the force on the grain.
    pub boundary: Vec<BoundaryContact>,
}

impl Snapshot {
    /// The records of the last step of `sim`.
    pub fn of(sim: &Simulation) -> Self {
        let dt = sim.config.dt;
        let g = sim.grains();
        let particles = g
            .body
            .iter()
            .zip(&g.id)
            .map(|(b, &id)| Particle {
                id,
                position: b.position - b.velocity * dt,
                mass: b.mass,
                velocity: b.velocity - b.acceleration * (0.5 * dt),
                acceleration: b.acceleration,
            })
            .collect();
        let mut contacts = Vec::new();
        let mut boundary = Vec::new();
        for c in sim.contacts() {
            let p = g.id[c.grain as usize];
            match c.partner {
                Partner::Grain(j) => contacts.push(Contact {
                    p,
                    q: g.id[j as usize],
                    point: c.point,
                    point_p: Some(c.point_grain),
                    point_q: Some(c.point_partner),
                    force: c.force,
                }),
                Partner::Wall(_) | Partner::Body(_) => boundary.push(BoundaryContact {
                    p,
                    point: c.point,
                    point_p: Some(c.point_grain),
                    force: c.force,
                }),
            }
        }
        Snapshot {
            time: sim.time - dt,
            particles,
            contacts,
            boundary,
        }
    }

    /// The homogenization input borrowing these records.
    pub fn input(&self, gravity: DVec3) -> SampleInput<'_> {
        SampleInput {
            particles: &self.particles,
            contacts: &self.contacts,
            boundary_contacts: &self.boundary,
            gravity,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use micromorph_dem::settle;

    fn config() -> EngineConfig {
        demo::soft_config(0.5)
    }

    fn bed(count: usize) -> Bed {
        Bed {
            gradation: Gradation {
                semi_axis: vec![1.2e-3, 1e-3],
                fraction: vec![0.5, 0.5],
                ratio_b: 0.8,
                ratio_c: 0.6,
            },
            ..demo::small_bed(count, 0.006, 0.06)
        }
    }

    /// Grain momentum balance through the snapshot: for every grain, the contact forces on it
    /// (grain–grain, counted with both signs, and boundary) plus its weight equal m·a.
    #[test]
    fn snapshot_forces_balance_each_grain() {
        let mut sim = bed(30).build(config(), 3).unwrap();
        for _ in 0..3000 {
            sim.step().unwrap();
        }
        let snap = Snapshot::of(&sim);
        assert!(!snap.contacts.is_empty() && !snap.boundary.is_empty());
        let mut net: std::collections::HashMap<u64, DVec3> = Default::default();
        for c in &snap.contacts {
            *net.entry(c.p).or_default() += c.force;
            *net.entry(c.q).or_default() -= c.force;
        }
        for c in &snap.boundary {
            *net.entry(c.p).or_default() += c.force;
        }
        for p in &snap.particles {
            let f = net.get(&p.id).copied().unwrap_or_default() + sim.config.gravity * p.mass;
            let ma = p.acceleration * p.mass;
            assert!(
                (f - ma).length() <= 1e-9 * (ma.length() + p.mass * 9.81),
                "{f} vs {ma}"
            );
        }
    }

    /// Snapshot positions are those of the force evaluation: every contact point lies within
    /// the two grains' bounding spheres at those positions (and not after the move).
    #[test]
    fn snapshot_positions_are_those_of_the_contacts() {
        let mut sim = bed(30).build(config(), 5).unwrap();
        for _ in 0..1500 {
            sim.step().unwrap();
        }
        let snap = Snapshot::of(&sim);
        let pos: std::collections::HashMap<u64, DVec3> =
            snap.particles.iter().map(|p| (p.id, p.position)).collect();
        for c in &snap.contacts {
            let arm = c.point_p.unwrap() - pos[&c.p];
            assert!(
                arm.length() <= 1.2e-3 * (1.0 + 1e-9),
                "arm {}",
                arm.length()
            );
        }
        assert!((snap.time - (sim.time - sim.config.dt)).abs() < 1e-15);
    }

    /// A settled column: the floor's boundary contacts carry the weight of every grain.
    #[test]
    fn settled_bed_weight_reaches_the_floor() {
        let mut sim = bed(40).build(config(), 9).unwrap();
        let r = settle(&mut sim, 60_000, 1e-8, 0.02).unwrap();
        assert!(r.settled, "{r:?}");
        let snap = Snapshot::of(&sim);
        let up: f64 = snap.boundary.iter().map(|c| c.force.z).sum();
        let weight: f64 = snap.particles.iter().map(|p| p.mass * 9.81).sum();
        assert!((up - weight).abs() < 0.02 * weight, "{up} vs {weight}");
    }

    #[test]
    fn bad_start_speed_is_named() {
        let mut b = bed(10);
        b.start_speed = -1.0;
        let e = b.build(config(), 1).unwrap_err().to_string();
        assert!(e.contains("start_speed = -1"), "{e}");
    }
}
