//! Time stepping of rigid ellipsoids.
//!
//! * [`RigidBody`] — state in leapfrog form: position and orientation at step n, linear and
//!   angular momentum (world frame) at n − ½. [`RigidBody::step`] kicks with the force and torque
//!   of step n (background damping in implicit form) and drifts: translation by velocity Verlet
//!   in its leapfrog form, rotation by the symplectic splitting of Dullweber, Leimkuhler &
//!   McLachlan (see [`rotation`]).
//! * [`Kinematic`] — prescribed motion for bodies of infinite mass (the pile).
//! * [`timestep`] — Rayleigh time, Hertz collision time and the stability bound of the damped
//!   scheme, the one set of estimates the engine and `micromorph check` use.
//!
//! Conventions: SI units; quaternions rotate body to world (glam's `DQuat`, stored x, y, z, w
//! there; files use w, x, y, z); torques, angular momenta and angular velocities in the world
//! frame unless a name says `body`.
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use micromorph_integrator::{BodyFlags, RigidBody};
//!
//! // A free body spinning about its intermediate axis keeps its energy and angular momentum.
//! let mut b = RigidBody::new(DVec3::ZERO, DQuat::IDENTITY, 1.0, DVec3::new(1.0, 2.0, 3.0),
//!                            BodyFlags::default());
//! b.set_angular_velocity(DVec3::new(1e-3, 1.0, 1e-3));
//! let (e0, l0) = (b.rotational_energy(), b.angular_momentum().length());
//! for _ in 0..1000 {
//!     b.step(DVec3::ZERO, DVec3::ZERO, DVec3::ZERO, 1e-3, 0.0);
//! }
//! assert!((b.angular_momentum().length() - l0).abs() < 1e-12);
//! assert!((b.rotational_energy() - e0).abs() < 1e-6 * e0);
//! ```
#![forbid(unsafe_code)]

mod body;
pub mod rotation;
pub mod timestep;

pub use body::{BodyFlags, InverseInertia, Kinematic, RigidBody, damping_factors};
