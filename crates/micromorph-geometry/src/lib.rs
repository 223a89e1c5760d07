//! Ellipsoid shapes and the contact geometry between them.
//!
//! This crate is the innermost kernel of micromorph: for every candidate pair at every time step
//! it answers *do these two bodies touch, how deep, along which normal, where, and how curved are
//! the surfaces there*. It depends on [`glam`] alone and can be used without the rest of the
//! workspace.
//!
//! * [`Ellipsoid`] — centre, unit quaternion (body to world), semi-axes along the body x, y, z
//!   axes; world shape matrix, support function, mass properties, bounding volumes.
//! * [`ellipsoid_ellipsoid`] — contact by the *common-normal iteration* (see [`contact`] for the
//!   method, its failure modes and how they are handled); exact spheres take
//!   [`sphere_sphere`], a closed form. [`ellipsoid_ellipsoid_without_tensors`] is the same
//!   solve without the curvature tensors, for a DEM step whose laws read only the effective
//!   radius; [`sphere_pair_without_tensors`] is its answer for two bodies known to be spheres.
//! * [`ellipsoid_plane`] — closed-form contact with a plane wall ([`sphere_plane`] for a sphere).
//!
//! Conventions: SI units (metres), f64 throughout, world frame unless a name says otherwise.
//! Signed depth: `> 0` overlap, `< 0` gap. The contact normal points from body 1 to body 2
//! (into the wall for planes).
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use micromorph_geometry::{ellipsoid_ellipsoid, ContactStatus, Ellipsoid, SolverOptions};
//!
//! // Two grains of the project's shape (a : b : c = 1 : 0.8 : 0.6), 2 mm long semi-axis,
//! // pushed together along x by 10 µm.
//! let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
//! let e1 = Ellipsoid::new(DVec3::ZERO, DQuat::IDENTITY, axes)?;
//! let e2 = Ellipsoid::new(DVec3::new(4e-3 - 1e-5, 0.0, 0.0), DQuat::IDENTITY, axes)?;
//! let c = ellipsoid_ellipsoid(&e1, &e2, None, &SolverOptions::default());
//! assert_eq!(c.status, ContactStatus::Converged);
//! assert!((c.depth - 1e-5).abs() < 1e-15);
//! assert!((c.normal - DVec3::X).length() < 1e-12);
//! # Ok::<(), micromorph_geometry::ShapeError>(())
//! ```
#![forbid(unsafe_code)]

mod aabb;
pub mod contact;
mod ellipsoid;
mod plane;
mod sphere;

pub use aabb::Aabb;
pub use contact::{
    ContactGeometry, ContactStatus, SolverOptions, bounding_sphere_gap, bounding_spheres_apart,
    ellipsoid_ellipsoid, ellipsoid_ellipsoid_without_tensors, separated_along, separation_along,
    sphere_pair_without_tensors, sphere_sphere_without_tensors, spheres_apart,
};
pub use ellipsoid::{Ellipsoid, ShapeError, rigid_drift_squared};
pub use plane::{Plane, ellipsoid_plane, sphere_plane};
pub use sphere::sphere_sphere;
