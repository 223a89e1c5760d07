//! Fixtures shared by the tests, benches and xtask accuracy runs of micromorph.
//!
//! * [`Rng`] — a tiny seeded generator (SplitMix64), so fixtures are identical on every machine
//!   and in every crate without pulling a random-number crate into the libraries.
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

/// SplitMix64: a small, fast, seedable generator with a fixed output sequence.
#[derive(Clone, Debug)]
pub struct Rng(u64);

impl Rng {
    /// A generator seeded with `seed`.
    pub fn new(seed: u64) -> Self {
        Rng(seed)
    }
    /// The next 64 random bits.
    pub fn next_u64(&mut self) -> u64 {
        self.0 = self.0.wrapping_add(0x9E37_79B9_7F4A_7C15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
        z ^ (z >> 31)
    }
    /// Uniform in `[0, 1)`.
    pub fn uniform(&mut self) -> f64 {
        (self.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
    }
    /// Uniform in `[lo, hi)`.
    pub fn range(&mut self, lo: f64, hi: f64) -> f64 {
        lo + (hi - lo) * self.uniform()
    }
    /// Log-uniform in `[lo, hi)` (both positive).
    pub fn log_range(&mut self, lo: f64, hi: f64) -> f64 {
        (lo.ln() + (hi.ln() - lo.ln()) * self.uniform()).exp()
    }
    /// A standard normal deviate (Box–Muller).
    pub fn normal(&mut self) -> f64 {
        let u1 = 1.0 - self.uniform();
        let u2 = self.uniform();
        (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos()
    }
}
