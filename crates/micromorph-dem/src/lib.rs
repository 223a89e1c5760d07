//! The micromorph DEM engine.
//!
//! [`Simulation`] holds the grains (a structure-of-arrays store with stable ids), plane walls,
//! kinematic bodies of prescribed motion (the pile), the persistent contacts with their
//! tangential history, and advances them by the step of DESIGN §2:
//!
//! 1. prescribed bodies move;
//! 2. the Verlet list ([`micromorph_broadphase`]) is rebuilt when a grain has moved more than
//!    skin/2, histories carried across by a sorted merge;
//! 3. in parallel over grains: walls and kinematic bodies, which start each grain's load;
//! 4. narrow phase over candidate pairs, one block of grains and their pairs per thread:
//!    pairs out of contact that cannot have closed their last gap are skipped (pair sleep),
//!    the others get common-normal geometry warm-started from the stored normal, then the
//!    contact law (each pair owns its history slot), each force added to both grains' loads
//!    as it is solved, in each grain's own pair order whatever the split — no atomics, no
//!    per-thread buffers, so results are **bitwise identical for any number of threads**;
//! 5. a watchdog (overlap / minor semi-axis, non-finite state) that stops the run with a
//!    diagnosis before anything moves;
//! 6. leapfrog integration with background damping; energies and solver statistics.
//!
//! A bed of spheres only can be stepped by [`SphereBed`] instead: the same Hertz–Mindlin law
//! on a compact layout, about twice as fast, without the energy account, contact records or
//! kinematic bodies (its module docs list what it leaves out).
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use micromorph_contact::{Law, Material};
//! use micromorph_dem::{EngineConfig, Grains, Simulation, Wall};
//! use micromorph_geometry::{Ellipsoid, Plane, SolverOptions};
//! use micromorph_integrator::{BodyFlags, RigidBody};
//!
//! let config = EngineConfig {
//!     dt: 1e-6, gravity: DVec3::new(0.0, 0.0, -9.81), law: Law::HertzMindlin,
//!     materials: vec![Material::new(1e8, 0.25, 2650.0).unwrap()],
//!     friction: 0.5, wall_friction: 0.5, pair_friction: vec![], damping_ratio: 0.3, background_damping: 0.0,
//!     skin: 1e-4, solver: SolverOptions::default(), max_overlap_ratio: 0.2, reorder_every: 0,
//! };
//! let shape = Ellipsoid::new(DVec3::new(0.0, 0.0, 1.21e-3), DQuat::IDENTITY,
//!                            DVec3::new(2e-3, 1.6e-3, 1.2e-3)).unwrap();
//! let mut grains = Grains::default();
//! grains.push(0, shape.semi_axes(), 0, RigidBody::new(shape.center(), shape.orientation(),
//!     shape.mass(2650.0), shape.principal_inertia(2650.0), BodyFlags::default()));
//! let floor = Wall { plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(), material: 0 };
//! let mut sim = Simulation::new(config, grains, vec![floor], vec![], 1).unwrap();
//! for _ in 0..3000 {
//!     sim.step().unwrap();
//! }
//! assert!(!sim.contacts().is_empty()); // it has landed on the floor
//! ```
// One `unsafe` block, a prefetch hint, in `prefetch.rs`; none anywhere else.
#![deny(unsafe_code)]

mod bed;
mod checkpoint;
mod config;
mod energy;
mod guard;
mod pair_ranges;
mod pair_sleep;
mod prefetch;
pub mod rng;
mod sim;
mod sphere_bed;
mod timing;
pub mod vtk;
mod wall_neighbours;

pub use bed::{
    BedSpec, Gradation, SettleReport, lattice_bed, open_box, settle, settle_observed,
    surface_height,
};
pub use checkpoint::{FORMAT_VERSION, config_hash, fnv1a};
pub use config::{DemError, EngineConfig, KinematicBody, Wall};
pub use energy::{ENERGY_CSV_HEADER, EnergyLedger, SolverStats, energy_csv_row};
pub use guard::{StepCheck, check_time_step};
pub use sim::{ContactRecord, Grains, MAX_KINEMATIC, Partner, Simulation};
pub use sphere_bed::SphereBed;
pub use timing::PhaseTimes;
