//! Fixtures shared by the tests, benches and xtask accuracy runs of micromorph.
//!
//! * [`Rng`] — the engine's seeded generator (SplitMix64), so fixtures are identical on every
//!   machine and in every crate.
//! * [`samples`] — grain shapes like the project's (a = 1–2.5 mm, b = 0.8a, c = 0.6a), random
//!   orientations, and pairs built to touch with a known common normal and depth.
//! * [`reference`] — an independent reference for ellipsoid contact: a dense search over
//!   directions followed by Newton polishing in double-double arithmetic ([`dd`]).
//!
//! ```
//! use micromorph_testkit::{Rng, samples};
//! let mut rng = Rng::new(7);
//! let (a1, a2) = (samples::project_axes(&mut rng), samples::project_axes(&mut rng));
//! let pair = samples::touching_pair(&mut rng, a1, a2, 1e-6);
//! let r = micromorph_testkit::reference::contact(&pair.body1, &pair.body2);
//! assert!((r.depth - pair.depth).abs() < 1e-15);
//! ```
#![forbid(unsafe_code)]

pub mod dd;
pub mod reference;
pub mod samples;

/// The engine's seeded generator (SplitMix64), so fixtures and simulations share one sequence.
pub use micromorph_dem::rng::Rng;
