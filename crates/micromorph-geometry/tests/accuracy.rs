//! Accuracy of the contact kernel against the independent double-double reference of
//! `micromorph-testkit` (dense direction scan + extended-precision Newton polish).
//!
//! Tolerances (issue #2): |depth error| ≤ 1e-8·|δ| + 1e-12·ℓ with ℓ the smallest semi-axis
//! involved; normal error ≤ 1e-8 rad, loosened only where the minimum is ill-conditioned: the
//! normal of a minimum with smallest Hessian eigenvalue λ (m) is determined by the gradient only
//! to about ε·L/λ (L the size of the terms summed, ε the f64 epsilon), so we allow
//! max(1e-8, 1e3·ε·L/λ). The overlap flag must always be right.

use glam::{DQuat, DVec3};
use micromorph_geometry::{
    ContactGeometry, ContactStatus, Ellipsoid, Plane, SolverOptions, ellipsoid_ellipsoid,
    ellipsoid_plane,
};
use micromorph_testkit::{Rng, reference, samples};

#[derive(Default, Debug)]
struct Tally {
    cases: usize,
    other_branch: usize,
    worst_depth_ratio: f64,
    worst_normal: f64,
}

fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

fn check(e1: &Ellipsoid, e2: &Ellipsoid, label: &str, tally: &mut Tally) -> ContactGeometry {
    let c = ellipsoid_ellipsoid(e1, e2, None, &SolverOptions::exact_gap());
    let r = reference::contact(e1, e2);
    let ell = e1.min_semi_axis().min(e2.min_semi_axis());
    assert!(
        c.status == ContactStatus::Converged || c.status == ContactStatus::ClosedForm,
        "{label}: status {:?} after {} iterations",
        c.status,
        c.iterations
    );
    assert_eq!(
        c.overlaps(),
        r.depth > 0.0,
        "{label}: overlap flag (ours {}, ref {})",
        c.depth,
        r.depth
    );
    // Which reference minimum did we land in? The global one unless documented otherwise.
    let target = if angle(c.normal, r.normal) < 1e-4 {
        reference::LocalMin {
            depth: r.depth,
            normal: r.normal,
            point: r.point,
            hessian_min: r.minima[0].hessian_min,
            hessian_max: r.minima[0].hessian_max,
        }
    } else {
        tally.other_branch += 1;
        let local = reference::polish(e1, e2, c.normal).expect("polish");
        // A local minimum (possibly one point of a degenerate ring of minima, as for coaxial
        // bodies of revolution) that is at least as deep as the global one.
        assert!(
            local.hessian_min >= -1e-9 * local.hessian_max,
            "{label}: our answer is not a local minimum"
        );
        assert!(
            c.depth >= r.depth - 1e-12 * ell,
            "{label}: landed off the global minimum (ours δ={:e} n={}, ref δ={:e} n={})",
            c.depth,
            c.normal,
            r.depth,
            r.normal
        );
        local
    };
    let depth_err = (c.depth - target.depth).abs();
    let depth_tol = 1e-8 * target.depth.abs() + 1e-12 * ell;
    assert!(
        depth_err <= depth_tol,
        "{label}: depth {:e} vs {:e} (err {:e} > tol {:e})",
        c.depth,
        target.depth,
        depth_err,
        depth_tol
    );
    let size = e1.bounding_radius() + e2.bounding_radius() + (e2.center() - e1.center()).length();
    let normal_tol = 1e-8f64.max(1e3 * f64::EPSILON * size / target.hessian_min);
    let nerr = angle(c.normal, target.normal);
    assert!(
        nerr <= normal_tol,
        "{label}: normal error {nerr:e} rad > {normal_tol:e}"
    );
    if nerr > 1e-8 {
        eprintln!(
            "{label}: loose normal {nerr:e} (tol {normal_tol:e}, λmin {:e}, ours δ {:e}, target δ {:e}, iters {})",
            target.hessian_min, c.depth, target.depth, c.iterations
        );
    }
    tally.cases += 1;
    tally.worst_depth_ratio = tally.worst_depth_ratio.max(depth_err / depth_tol);
    tally.worst_normal = tally.worst_normal.max(nerr);
    c
}

fn body(c: DVec3, q: DQuat, axes: DVec3) -> Ellipsoid {
    Ellipsoid::new(c, q, axes).unwrap()
}

#[test]
fn exact_and_near_spheres() {
    let mut rng = Rng::new(1);
    let mut t = Tally::default();
    for i in 0..40 {
        let r1 = rng.range(1e-3, 2.5e-3);
        let r2 = rng.range(1e-3, 2.5e-3);
        let depth = if i % 2 == 0 { 1e-5 * r1 } else { -1e-4 * r2 };
        let near = 1.0 + 1e-6 * (i % 3) as f64;
        let axes1 = DVec3::new(r1, r1 * near, r1);
        let axes2 = DVec3::new(r2 * near, r2, r2);
        let p = samples::touching_pair(&mut rng, axes1, axes2, depth);
        let c = check(&p.body1, &p.body2, &format!("sphere {i}"), &mut t);
        if near == 1.0 {
            assert_eq!(c.status, ContactStatus::ClosedForm);
            assert!((c.effective_radius - r1 * r2 / (r1 + r2)).abs() < 1e-15);
        }
    }
    eprintln!("{t:?}");
}

#[test]
fn project_grains_grazing_and_deep() {
    let mut rng = Rng::new(2);
    let mut t = Tally::default();
    for i in 0..300 {
        let a1 = samples::project_axes(&mut rng);
        let a2 = samples::project_axes(&mut rng);
        let ell = a1.min_element().min(a2.min_element());
        // Grazing on both sides of touching, moderate, and deep (10–30 % of ℓ).
        let rel = match i % 4 {
            0 => rng.log_range(1e-9, 1e-6),
            1 => -rng.log_range(1e-9, 1e-6),
            2 => rng.log_range(1e-6, 1e-2),
            _ => rng.range(0.1, 0.3),
        };
        let p = samples::touching_pair(&mut rng, a1, a2, rel * ell);
        check(
            &p.body1,
            &p.body2,
            &format!("grain {i} rel {rel:e}"),
            &mut t,
        );
    }
    eprintln!("{t:?}");
}

#[test]
fn elongated_bodies_in_every_arrangement() {
    let mut rng = Rng::new(3);
    let mut t = Tally::default();
    let prolate = DVec3::new(10e-3, 1e-3, 1e-3);
    let oblate = DVec3::new(10e-3, 10e-3, 1e-3);
    let ell = 1e-3;
    // (shape, q1, q2, normal) for tip-to-tip, rim-to-rim, side by side, crossed.
    let flip_z = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
    let arrangements: Vec<(&str, DVec3, DQuat, DVec3)> = vec![
        ("prolate tip-to-tip", prolate, DQuat::IDENTITY, DVec3::X),
        ("prolate side-by-side", prolate, DQuat::IDENTITY, DVec3::Y),
        ("prolate crossed", prolate, flip_z, DVec3::Z),
        ("oblate rim-to-rim", oblate, DQuat::IDENTITY, DVec3::X),
        ("oblate face-to-face", oblate, DQuat::IDENTITY, DVec3::Z),
        (
            "oblate crossed",
            oblate,
            DQuat::from_rotation_x(std::f64::consts::FRAC_PI_2),
            DVec3::Y,
        ),
    ];
    for (name, axes, q2, n) in arrangements {
        for k in 0..12 {
            // Small random tilt so the cases are generic, depths from grazing to 30 % of ℓ.
            let tilt =
                DQuat::from_axis_angle(samples::random_direction(&mut rng), rng.range(0.0, 0.05));
            let rel = [
                1e-9, -1e-9, 1e-6, -1e-6, 1e-4, 1e-2, 0.1, 0.2, 0.3, -1e-3, 3e-2, 0.15,
            ][k];
            let b1 = body(DVec3::ZERO, tilt, axes);
            let p = samples::place(
                b1,
                (tilt * q2).normalize(),
                axes,
                (tilt * n).normalize(),
                rel * ell,
            );
            check(&p.body1, &p.body2, &format!("{name} rel {rel:e}"), &mut t);
        }
    }
    eprintln!("{t:?}");
}

#[test]
fn identical_orientations_large_partner_far_from_origin() {
    let mut rng = Rng::new(4);
    let mut t = Tally::default();
    for i in 0..60 {
        let a = samples::project_axes(&mut rng);
        let q = samples::random_rotation(&mut rng);
        let n = samples::random_direction(&mut rng);
        let rel = [1e-8, -1e-7, 1e-4, 0.2][i % 4];
        let far = DVec3::new(0.2, -0.2, 0.15) * if i % 3 == 0 { 1.0 } else { 0.0 }; // ~100 sizes
        // Identical orientation and shape.
        let p = samples::place(body(far, q, a), q, a, n, rel * a.z);
        check(&p.body1, &p.body2, &format!("identical {i}"), &mut t);
        // A partner 20× larger (the pile) and the reverse order.
        let big = a * 20.0;
        let qb = samples::random_rotation(&mut rng);
        let p = samples::place(body(far, q, a), qb, big, n, rel * a.z);
        check(&p.body1, &p.body2, &format!("large partner {i}"), &mut t);
        check(
            &p.body2,
            &p.body1,
            &format!("large partner swapped {i}"),
            &mut t,
        );
    }
    eprintln!("{t:?}");
}

#[test]
fn planes_random_normals_and_lying_flat() {
    let mut rng = Rng::new(5);
    for i in 0..200 {
        let a = samples::project_axes(&mut rng);
        let flat = i % 2 == 0;
        let q = if flat {
            DQuat::IDENTITY
        } else {
            samples::random_rotation(&mut rng)
        };
        let m = if flat {
            DVec3::Z
        } else {
            samples::random_direction(&mut rng)
        };
        let rel = [1e-9, -1e-9, 1e-5, 0.2][i % 4];
        let e = body(DVec3::new(0.3, 0.1, -0.2), q, a);
        // Put the plane so the ellipsoid's depth is rel·c, by the support function along −m.
        let h = e.support(-m); // max over the body of −m·x
        let q0 = -m * (h - rel * a.z);
        let plane = Plane::new(q0, m).unwrap();
        let c = ellipsoid_plane(&e, &plane);
        // Reference in double-double: the minimum over the body of (x − q)·m is exact at the
        // support point; evaluate δ = √(mᵀMm) − (c − q)·m from the rebuilt shape.
        let r = reference::plane_depth(&e, q0, m);
        let tol = 1e-8 * r.abs() + 1e-12 * a.z;
        assert!(
            (c.depth - r).abs() <= tol,
            "plane {i}: {:e} vs {:e}",
            c.depth,
            r
        );
        assert_eq!(c.overlaps(), r > 0.0);
        assert!((c.normal + m).length() < 1e-15);
        if flat {
            // Lying flat: the deepest point is straight below the centre, R* = √(a b)·(c/…)
            // closed form: radii a²/c and b²/c at the pole of the c axis.
            let rstar = ((a.x * a.x / a.z) * (a.y * a.y / a.z)).sqrt();
            assert!((c.effective_radius - rstar).abs() < 1e-12 * rstar);
            assert!((c.point1.x - 0.3).abs() < 1e-15 && (c.point1.y - 0.1).abs() < 1e-15);
        }
    }
}

/// The Hertz effective radius against its closed form at two poles: body 1 (semi-axes a, b, c,
/// unrotated) under body 2 (a′, b′, c′, turned by θ about the common z axis), pole to pole.
/// There the radius-of-curvature tensors are diag(a²/c, b²/c) and the turned diag(a′²/c′,
/// b′²/c′), so `R* = √(det W₁ det W₂ / det(W₁ + W₂))` is written out by hand here, cold and
/// warm, with and without the 3 × 3 tensors, at the kernel's and at the DEM's tolerance.
#[test]
fn effective_radius_at_crossed_poles_is_the_closed_form() {
    use micromorph_geometry::ellipsoid_ellipsoid_without_tensors;
    let (a1, a2) = (DVec3::new(1.0, 0.8, 0.6), DVec3::new(0.7, 1.3, 0.9));
    for theta in [0.0f64, 0.4, 1.1, std::f64::consts::FRAC_PI_2] {
        for overlap in [1e-6, 1e-3, 0.05] {
            let e1 = body(DVec3::ZERO, DQuat::IDENTITY, a1);
            let centre2 = DVec3::new(0.0, 0.0, a1.z + a2.z - overlap);
            let e2 = body(centre2, DQuat::from_rotation_z(theta), a2);
            let (r1x, r1y) = (a1.x * a1.x / a1.z, a1.y * a1.y / a1.z);
            let (r2x, r2y) = (a2.x * a2.x / a2.z, a2.y * a2.y / a2.z);
            let (co, si) = (theta.cos(), theta.sin());
            // W₂ = R diag(r2x, r2y) Rᵀ in the plane.
            let w2 = [
                r2x * co * co + r2y * si * si,
                (r2x - r2y) * co * si,
                r2x * si * si + r2y * co * co,
            ];
            let sum = [r1x + w2[0], w2[1], r1y + w2[2]];
            let det_sum = sum[0] * sum[2] - sum[1] * sum[1];
            let want = (r1x * r1y * r2x * r2y / det_sum).sqrt();
            for options in [SolverOptions::default(), SolverOptions::dem()] {
                for warm in [None, Some(DVec3::new(1e-4, -2e-4, 1.0))] {
                    for c in [
                        ellipsoid_ellipsoid(&e1, &e2, warm, &options),
                        ellipsoid_ellipsoid_without_tensors(&e1, &e2, warm, &options),
                    ] {
                        assert_eq!(c.status, ContactStatus::Converged, "θ {theta}");
                        assert!(
                            (c.depth - overlap).abs() <= 1e-12,
                            "θ {theta}: depth {:e}",
                            c.depth
                        );
                        assert!(
                            (c.effective_radius - want).abs() <= 1e-9 * want,
                            "θ {theta}, overlap {overlap}, warm {warm:?}: R* {} against {want}",
                            c.effective_radius
                        );
                    }
                }
            }
        }
    }
}
