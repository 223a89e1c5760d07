//! Seeded grain shapes and contact pairs.

use glam::{DQuat, DVec3};
use micromorph_geometry::Ellipsoid;

use crate::Rng;

/// A uniformly random rotation (Shoemake's method).
pub fn random_rotation(rng: &mut Rng) -> DQuat {
    rng.rotation()
}

/// A uniformly random unit vector.
pub fn random_direction(rng: &mut Rng) -> DVec3 {
    loop {
        let v = DVec3::new(rng.normal(), rng.normal(), rng.normal());
        if let Some(n) = v.try_normalize() {
            return n;
        }
    }
}

/// Semi-axes like the project's grains: `a` uniform in 1–2.5 mm, `b = 0.8a`, `c = 0.6a` (m).
pub fn project_axes(rng: &mut Rng) -> DVec3 {
    let a = rng.range(1.0e-3, 2.5e-3);
    DVec3::new(a, 0.8 * a, 0.6 * a)
}

/// A pair with a known common normal and depth.
#[derive(Clone, Copy, Debug)]
pub struct Pair {
    /// Body 1.
    pub body1: Ellipsoid,
    /// Body 2.
    pub body2: Ellipsoid,
    /// The common normal the pair was built on (from 1 to 2).
    pub normal: DVec3,
    /// The signed depth it was built with (m).
    pub depth: f64,
}

/// Two randomly oriented bodies placed so that `normal` is a common normal with signed depth
/// `depth` (m): `c₂` is chosen so that `s₁(n) − s₂(−n) = depth·n` exactly. For depths below the
/// surfaces' radii of curvature this stationary point is the minimum, i.e. the true contact.
pub fn touching_pair(rng: &mut Rng, axes1: DVec3, axes2: DVec3, depth: f64) -> Pair {
    let c1 = DVec3::new(
        rng.range(-1e-2, 1e-2),
        rng.range(-1e-2, 1e-2),
        rng.range(-1e-2, 1e-2),
    );
    let body1 = Ellipsoid::new(c1, random_rotation(rng), axes1).unwrap();
    let q2 = random_rotation(rng);
    let normal = random_direction(rng);
    place(body1, q2, axes2, normal, depth)
}

/// Places body 2 (orientation `q2`, semi-axes `axes2`) against `body1` along `normal` with
/// signed depth `depth` (m).
pub fn place(body1: Ellipsoid, q2: DQuat, axes2: DVec3, normal: DVec3, depth: f64) -> Pair {
    let shape2 = Ellipsoid::new(DVec3::ZERO, q2, axes2).unwrap();
    let p1 = body1.support_point(normal);
    // s₂(−n) = c₂ − M₂n/σ₂ must equal p1 − depth·n.
    let offset = shape2.support_point(normal); // = M₂n/σ₂ for a centre at the origin
    let c2 = p1 - normal * depth + offset;
    Pair {
        body1,
        body2: Ellipsoid::new(c2, q2, axes2).unwrap(),
        normal,
        depth,
    }
}

/// Moves body 2 of a pair by a small rigid motion: translation of `dx` (m) in a random
/// direction and rotation by `dphi` (rad) about a random axis through its centre.
pub fn nudge(rng: &mut Rng, e: &Ellipsoid, dx: f64, dphi: f64) -> Ellipsoid {
    let t = random_direction(rng) * dx;
    let r = DQuat::from_axis_angle(random_direction(rng), dphi);
    Ellipsoid::new(
        e.center() + t,
        (r * e.orientation()).normalize(),
        e.semi_axes(),
    )
    .unwrap()
}

/// A touching pair of project grains and the same pair one DEM step later.
#[derive(Clone, Copy, Debug)]
pub struct SteppedPair {
    /// The touching pair (overlap log-uniform in 1e-6…1e-2 of the minor semi-axis).
    pub pair: Pair,
    /// Body 2 after one step of relative motion (5e-4 ℓ √overlap of travel, 1e-4 rad).
    pub moved: Ellipsoid,
    /// The smallest semi-axis of the pair (m).
    pub ell: f64,
}

/// Draws a [`SteppedPair`]: the fixture of the warm-start benches and accuracy sweep.
pub fn stepped_pair(rng: &mut Rng) -> SteppedPair {
    let (a1, a2) = (project_axes(rng), project_axes(rng));
    let ell = a1.z.min(a2.z);
    let rel = rng.log_range(1e-6, 1e-2);
    let pair = touching_pair(rng, a1, a2, rel * ell);
    let moved = nudge(rng, &pair.body2, 5e-4 * ell * rel.sqrt(), 1e-4);
    SteppedPair { pair, moved, ell }
}
