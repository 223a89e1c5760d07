//! Contact laws for ellipsoid DEM.
//!
//! Given the geometry of a contact (`micromorph_geometry::ContactGeometry`: depth, normal,
//! contact point, Hertz effective radius), the relative motion of the two bodies and the stored
//! history, a law returns the force on body 2 (body 1 gets the opposite) and updates the history.
//!
//! * [`Law::HertzMindlin`] (default): Hertz normal force `(4/3)E*√R* δ^{3/2}`, dashpot
//!   `2ζ√(m* kₙ)` with the tangent stiffness `kₙ = 2E*√(R*δ)`, Mindlin tangential spring
//!   `kₜ = 8G*√(R*δ)` whose stored displacement is carried into the current tangent plane every
//!   step, Coulomb cap `μFₙ` with the spring rescaled on slip; the normal force is never
//!   attractive. (No tangential dashpot, as in the authors' code: sticking contacts ring until
//!   background damping or slip removes the energy.)
//! * [`Law::Linear`]: spring–dashpot with Coulomb friction, for comparison.
//! * [`restitution`]: the coefficient of restitution of the damped Hertz law as a function of
//!   `ζ` (and back), from the law's dimensionless equation of motion.
//! * [`Material`], [`PairParameters`]: per-body materials (E, ν, density; a rigid wall may have
//!   `E = ∞`) and per-pair effective moduli, friction and damping.
//!
//! ```
//! use glam::DVec3;
//! use micromorph_contact::{ContactHistory, Law, Material, PairParameters, RelativeMotion, evaluate};
//! use micromorph_geometry::{Ellipsoid, SolverOptions, ellipsoid_ellipsoid};
//!
//! let quartz = Material::new(2.9e10, 0.25, 2650.0).unwrap();
//! let pair = PairParameters::new(&quartz, &quartz, 0.5, 0.05);
//! let a = Ellipsoid::sphere(DVec3::ZERO, 1e-3).unwrap();
//! let b = Ellipsoid::sphere(DVec3::new(2e-3 - 1e-6, 0.0, 0.0), 1e-3).unwrap();
//! let geom = ellipsoid_ellipsoid(&a, &b, None, &SolverOptions::default());
//! let mut history = ContactHistory::default();
//! let still = RelativeMotion::uniform(DVec3::ZERO, 0.0);
//! let r = evaluate(Law::HertzMindlin, &pair, &geom, &still, 1e-6, &mut history, 1e-7);
//! // Hertz: (4/3) E* √R δ^{3/2} with E* = E/(2(1 − ν²)), R = 0.5 mm, δ = 1 µm.
//! let e_star = 2.9e10 / (2.0 * (1.0 - 0.0625));
//! let want = 4.0 / 3.0 * e_star * (0.5e-3f64).sqrt() * (1e-6f64).powf(1.5);
//! assert!((r.normal_force - want).abs() < 1e-9 * want);
//! assert!((r.force - DVec3::X * want).length() < 1e-9 * want); // pushes body 2 along +x
//! ```
#![forbid(unsafe_code)]

mod law;
mod material;
pub mod restitution;

pub use law::{
    BodyMotion, ContactHistory, ContactResponse, Law, RelativeMotion, evaluate, relative_velocity,
    torque_about, torques,
};
pub use material::{Material, MaterialError, PairParameters, effective_mass};
