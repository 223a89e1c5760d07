//! Invariances of the contact kernel (proptest): body swap, rigid motions, change of units,
//! and monotonicity of the depth under separation.

use glam::{DMat3, DQuat, DVec3};
use micromorph_geometry::{
    ContactGeometry, Ellipsoid, SolverOptions, bounding_spheres_apart, ellipsoid_ellipsoid,
    ellipsoid_ellipsoid_without_tensors, separated_along,
};
use micromorph_testkit::{Rng, samples};
use proptest::prelude::*;

/// A generic pair: semi-axes with aspect ratios up to 5:1, random orientations, a common normal
/// with relative depth `rel` of the smallest semi-axis.
fn pair(seed: u64, rel: f64) -> (Ellipsoid, Ellipsoid) {
    let mut rng = Rng::new(seed);
    let mut axes = || {
        let a = rng.range(1e-3, 2.5e-3);
        DVec3::new(a, a * rng.range(0.2, 1.0), a * rng.range(0.2, 1.0))
    };
    let (a1, a2) = (axes(), axes());
    let ell = a1.min_element().min(a2.min_element());
    let p = samples::touching_pair(&mut rng, a1, a2, rel * ell);
    (p.body1, p.body2)
}

fn solve(e1: &Ellipsoid, e2: &Ellipsoid) -> ContactGeometry {
    ellipsoid_ellipsoid(e1, e2, None, &SolverOptions::exact_gap())
}

fn ell(e1: &Ellipsoid, e2: &Ellipsoid) -> f64 {
    e1.min_semi_axis().min(e2.min_semi_axis())
}

fn moved(e: &Ellipsoid, q: DQuat, t: DVec3, scale: f64) -> Ellipsoid {
    Ellipsoid::new(
        q * e.center() * scale + t,
        q * e.orientation(),
        e.semi_axes() * scale,
    )
    .unwrap()
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(256))]

    #[test]
    fn swapping_bodies_flips_normal_keeps_depth_and_point(seed in any::<u64>(), rel in -0.05f64..0.05) {
        let (e1, e2) = pair(seed, rel);
        let (a, b) = (solve(&e1, &e2), solve(&e2, &e1));
        let l = ell(&e1, &e2);
        prop_assert!((a.depth - b.depth).abs() <= 1e-12 * l, "{} vs {}", a.depth, b.depth);
        prop_assert!((a.normal + b.normal).length() <= 1e-9);
        prop_assert!((a.point - b.point).length() <= 1e-12 * l + 1e-9 * l);
        prop_assert!((a.effective_radius - b.effective_radius).abs() <= 1e-9 * a.effective_radius);
    }

    #[test]
    fn rigid_motion_and_units_change_nothing(
        seed in any::<u64>(), rel in -0.05f64..0.05,
        (qx, qy, qz, qw) in (-1.0f64..1.0, -1.0f64..1.0, -1.0f64..1.0, 0.1f64..1.0),
        t in prop::array::uniform3(-0.5f64..0.5),
        scale in prop::sample::select(vec![1.0, 1e-3, 1e3, 3.7]),
    ) {
        let (e1, e2) = pair(seed, rel);
        let q = DQuat::from_xyzw(qx, qy, qz, qw).normalize();
        let t = DVec3::from_array(t) * scale;
        let a = solve(&e1, &e2);
        let b = solve(&moved(&e1, q, t, scale), &moved(&e2, q, t, scale));
        let l = ell(&e1, &e2);
        // Positions round off at the size of the translation (0.5 m ≈ 300 grain sizes).
        let tol = 1e-12 * l + 4.0 * f64::EPSILON * (t.length() / scale + 0.1);
        prop_assert!((b.depth / scale - a.depth).abs() <= tol, "{} vs {}", b.depth / scale, a.depth);
        prop_assert!((b.normal - q * a.normal).length() <= 1e-9);
        prop_assert!(((b.point - t) / scale - q * a.point).length() <= 1e-9 * l + tol);
    }

    #[test]
    fn pulling_apart_along_the_normal_lowers_the_depth(seed in any::<u64>(), rel in -0.05f64..0.05,
                                                       step in 1e-9f64..1e-2) {
        let (e1, e2) = pair(seed, rel);
        let a = solve(&e1, &e2);
        let l = ell(&e1, &e2);
        let eps = step * l;
        let e2b = Ellipsoid::new(e2.center() + a.normal * eps, e2.orientation(), e2.semi_axes()).unwrap();
        let b = solve(&e1, &e2b);
        // min δ moves by exactly −eps to first order and never by less (δ(n*) − eps bounds it).
        prop_assert!(b.depth < a.depth);
        prop_assert!(b.depth <= a.depth - eps + 1e-12 * l, "{} {} {}", a.depth, b.depth, eps);
    }
}

proptest! {
    /// The separation test agrees with the exact solve: the normal of a separated pair proves
    /// the separation, and no direction at all "separates" an overlapping pair.
    #[test]
    fn separated_along_agrees_with_the_exact_gap(seed in 0u64..10_000, rel in 1e-6f64..0.3, dir in 0u64..1000) {
        let (e1, e2) = pair(seed, -rel);
        let g = solve(&e1, &e2);
        prop_assert!(g.depth < 0.0);
        prop_assert!(separated_along(&e1, &e2, g.normal));
        let (o1, o2) = pair(seed, rel);
        let mut rng = Rng::new(dir);
        let n = DVec3::new(rng.normal(), rng.normal(), rng.normal());
        prop_assert!(!separated_along(&o1, &o2, n));
        prop_assert!(!separated_along(&o1, &o2, solve(&o1, &o2).normal));
    }

    /// No overlapping pair has its bounding spheres apart: what lets a DEM engine reject a pair
    /// from the centres and `bounding_radius` alone, before any solve.
    #[test]
    fn overlapping_pairs_have_touching_bounding_spheres(seed in 0u64..10_000, rel in 0.0f64..0.3) {
        let (e1, e2) = pair(seed, rel);
        prop_assert!(solve(&e1, &e2).depth >= 0.0);
        prop_assert!(!bounding_spheres_apart(&e1, &e2));
        let reach = e1.bounding_radius() + e2.bounding_radius();
        prop_assert!(e1.center().distance(e2.center()) <= reach);
    }
}

proptest! {
    /// Leaving the curvature tensors out changes nothing else, to the bit: the same depth,
    /// normal, points, effective radius, iterations and status, cold and warm, at the kernel's
    /// and at the DEM tolerance. What a DEM step reads stays what it was.
    #[test]
    fn leaving_the_tensors_out_changes_nothing_else(seed in 0u64..10_000, rel in -0.3f64..0.3, warm in proptest::bool::ANY) {
        let (e1, e2) = pair(seed, rel);
        for options in [SolverOptions::default(), SolverOptions::dem()] {
            let start = warm.then(|| solve(&e1, &e2).normal + DVec3::new(1e-4, -2e-4, 1e-4));
            let a = ellipsoid_ellipsoid(&e1, &e2, start, &options);
            let b = ellipsoid_ellipsoid_without_tensors(&e1, &e2, start, &options);
            prop_assert_eq!(
                (a.depth, a.normal, a.point1, a.point2, a.point, a.effective_radius),
                (b.depth, b.normal, b.point1, b.point2, b.point, b.effective_radius)
            );
            prop_assert_eq!((a.iterations, a.status), (b.iterations, b.status));
            prop_assert_eq!((b.curvature1, b.curvature2), (DMat3::ZERO, DMat3::ZERO));
            if a.overlaps() {
                // The full solve's tensor is the surface's curvature at its point.
                let w1 = e1.radius_of_curvature(a.normal);
                let tol = 1e-12 * e1.bounding_radius();
                prop_assert!((a.curvature1 - w1).to_cols_array().iter().all(|x| x.abs() <= tol));
            }
        }
    }
}

/// Two spheres take the closed form in both functions; without the tensors it leaves them
/// zero too (the engine's contact law reads the geometry out of line, so an unread tensor would
/// still be built) and changes nothing else.
#[test]
fn spheres_leave_the_tensors_out_as_well() {
    let e1 = Ellipsoid::new(DVec3::ZERO, DQuat::IDENTITY, DVec3::splat(1e-3)).unwrap();
    let e2 = Ellipsoid::new(
        DVec3::new(1.9e-3, 0.1e-3, 0.0),
        DQuat::IDENTITY,
        DVec3::splat(1.2e-3),
    )
    .unwrap();
    let options = SolverOptions::dem();
    let a = ellipsoid_ellipsoid(&e1, &e2, None, &options);
    let b = ellipsoid_ellipsoid_without_tensors(&e1, &e2, None, &options);
    assert!(a.overlaps());
    assert_eq!(
        (
            a.depth,
            a.normal,
            a.point1,
            a.point2,
            a.point,
            a.effective_radius
        ),
        (
            b.depth,
            b.normal,
            b.point1,
            b.point2,
            b.point,
            b.effective_radius
        )
    );
    assert_eq!((a.iterations, a.status), (b.iterations, b.status));
    assert_ne!(a.curvature1, DMat3::ZERO);
    assert_eq!((b.curvature1, b.curvature2), (DMat3::ZERO, DMat3::ZERO));
}
