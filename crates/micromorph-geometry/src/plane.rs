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
#[inline]
pub fn ellipsoid_plane(e: &Ellipsoid, plane: &Plane) -> ContactGeometry {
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
