//! Closed-form contact of an ellipsoid with a plane wall.

use glam::{DMat3, DVec3};

use crate::contact::{curvature_tensor, tangent_det};
use crate::{ContactGeometry, ContactStatus, Ellipsoid, ShapeError};

/// An infinite plane wall. The solid side is `(x − point)·normal ≤ 0`; `normal` (unit) points
/// into the free side, where the grains are.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Plane {
    point: DVec3,
    normal: DVec3,
}

impl Plane {
    /// A plane through `point` (m) with normal `normal` into the free side (normalised here).
    pub fn new(point: DVec3, normal: DVec3) -> Result<Self, ShapeError> {
        if !point.is_finite() {
            return Err(ShapeError::NonFinite {
                field: "point",
                value: point.to_array().to_vec(),
            });
        }
        if !normal.is_finite() {
            return Err(ShapeError::NonFinite {
                field: "normal",
                value: normal.to_array().to_vec(),
            });
        }
        let Some(n) = normal.try_normalize() else {
            return Err(ShapeError::ZeroNormal(normal.to_array()));
        };
        Ok(Plane { point, normal: n })
    }
    /// A point of the plane (m).
    pub fn point(&self) -> DVec3 {
        self.point
    }
    /// Unit normal into the free side.
    pub fn normal(&self) -> DVec3 {
        self.normal
    }
}

/// Contact of an ellipsoid (body 1) with a plane wall (body 2), in closed form.
///
/// The deepest point is the support point `s(−m)`; depth `δ = √(mᵀMm) − (c − q)·m`; the normal
/// points into the wall (`−m`); `point2` is `point1` projected onto the plane; `curvature2` is
/// zero (a flat wall) and `effective_radius = √det W₁`.
///
/// A sphere (three equal semi-axes) takes [`sphere_plane`], exact where the general form rounds
/// its shape matrix `a² R Rᵀ`.
#[inline]
pub fn ellipsoid_plane(e: &Ellipsoid, plane: &Plane) -> ContactGeometry {
    if e.is_sphere() {
        return sphere_plane(e.center(), e.semi_axes().x, plane);
    }
    general_plane(e, plane)
}

/// Contact of the sphere of centre `c` (m) and radius `r` (m) with a plane wall, in closed
/// form: depth `δ = r − (c − q)·m`, normal `−m` into the wall, `point1 = c − r m`, `point2` its
/// projection onto the plane, the contact point halfway, `curvature1 = r (I − m mᵀ)`,
/// `curvature2 = 0` and effective radius `r`. What [`ellipsoid_plane`] gives for a sphere, to
/// the bit.
#[inline]
pub fn sphere_plane(c: DVec3, r: f64, plane: &Plane) -> ContactGeometry {
    let m = plane.normal;
    let depth = r - (c - plane.point).dot(m);
    let point1 = c - m * r;
    let tangent = crate::sphere::tangent_projector(m);
    ContactGeometry {
        depth,
        normal: -m,
        point1,
        point2: point1 + m * depth,
        point: point1 + m * (0.5 * depth),
        curvature1: tangent * r,
        curvature2: DMat3::ZERO,
        effective_radius: r,
        iterations: 0,
        status: ContactStatus::ClosedForm,
    }
}

/// [`ellipsoid_plane`] through the shape matrix, for any ellipsoid.
#[inline]
fn general_plane(e: &Ellipsoid, plane: &Plane) -> ContactGeometry {
    let m = plane.normal;
    let shape = e.shape_matrix();
    let a = shape * m;
    let sigma = m.dot(a).sqrt();
    let inv_sigma = 1.0 / sigma;
    let u = a * inv_sigma;
    let c = e.center();
    let depth = sigma - (c - plane.point).dot(m);
    let point1 = c - u;
    let point2 = point1 + m * depth;
    let curvature1 = curvature_tensor(shape, u, inv_sigma);
    ContactGeometry {
        depth,
        normal: -m,
        point1,
        point2,
        point: point1 + m * (0.5 * depth),
        curvature1,
        curvature2: DMat3::ZERO,
        effective_radius: tangent_det(&curvature1).sqrt(),
        iterations: 0,
        status: ContactStatus::ClosedForm,
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;

    /// The sphere's closed form against the general form through the shape matrix, for an
    /// exact sphere in several orientations (which the closed form ignores and the general one
    /// rounds) and walls in several directions, touching, overlapping and apart: the same
    /// contact to round-off, with the normal into the wall and `point2` on the plane.
    #[test]
    fn a_sphere_on_a_wall_is_the_general_contact_in_closed_form() {
        let r = 1.7e-3;
        let walls = [
            (DVec3::ZERO, DVec3::Z),
            (DVec3::new(0.1, 0.0, 0.0), -DVec3::X),
            (DVec3::new(0.0, 0.02, 0.0), DVec3::new(0.3, 1.0, -0.2)),
        ];
        let orientations = [
            DQuat::IDENTITY,
            DQuat::from_axis_angle(DVec3::new(1.0, -2.0, 0.5).normalize(), 2.1),
            DQuat::from_axis_angle(DVec3::Y, -0.7),
        ];
        for (point, normal) in walls {
            let plane = Plane::new(point, normal).unwrap();
            let m = plane.normal();
            for height in [r, 0.999 * r, 0.9 * r, 1.5 * r] {
                let c = point + m * height + (DVec3::ONE - m * m.dot(DVec3::ONE)) * 0.01;
                let closed = sphere_plane(c, r, &plane);
                // Round-off of coordinates of size |c| + |q|.
                let ulp = 4.0 * f64::EPSILON * (c.length() + point.length());
                assert!((closed.depth - (r - height)).abs() <= ulp, "{height}");
                assert_eq!(closed.normal, -m);
                assert!((closed.point2 - point).dot(m).abs() <= ulp);
                assert_eq!(closed.effective_radius, r);
                for q in orientations {
                    let e = Ellipsoid::new(c, q, DVec3::splat(r)).unwrap();
                    assert_eq!(ellipsoid_plane(&e, &plane), closed, "dispatch");
                    let general = general_plane(&e, &plane);
                    let eps = 8.0 * f64::EPSILON;
                    assert!(
                        (general.depth - closed.depth).abs() <= eps * r,
                        "depth {height}"
                    );
                    for (a, b) in [
                        (general.point1, closed.point1),
                        (general.point2, closed.point2),
                        (general.point, closed.point),
                    ] {
                        assert!((a - b).length() <= eps * (r + c.length()), "{a} {b}");
                    }
                    assert!((general.normal - closed.normal).length() <= eps);
                    let w = (general.curvature1 - closed.curvature1).to_cols_array();
                    assert!(w.iter().all(|x| x.abs() <= eps * r), "{w:?}");
                    assert!((general.effective_radius - r).abs() <= eps * r);
                }
            }
        }
    }
}
