//! Closed-form contact of two spheres.

use glam::{DMat3, DVec3};

use crate::{ContactGeometry, ContactStatus};

/// Contact of spheres `(c1, r1)` and `(c2, r2)` (m): normal along the centre line, depth
/// `r1 + r2 − |c2 − c1|`, effective radius `r1 r2/(r1 + r2)`. Coincident centres take the normal
/// `+x`. Never fails.
#[inline]
pub fn sphere_sphere(c1: DVec3, r1: f64, c2: DVec3, r2: f64) -> ContactGeometry {
    let d = c2 - c1;
    let dist = d.length();
    let normal = if dist > 0.0 {
        d * (1.0 / dist)
    } else {
        DVec3::X
    };
    let rel1 = normal * r1;
    let rel2 = d - normal * r2;
    let p = tangent_projector(normal);
    ContactGeometry {
        depth: (r1 + r2) - dist,
        normal,
        point1: c1 + rel1,
        point2: c1 + rel2,
        point: c1 + 0.5 * (rel1 + rel2),
        curvature1: p * r1,
        curvature2: p * r2,
        effective_radius: r1 * r2 / (r1 + r2),
        iterations: 0,
        status: ContactStatus::ClosedForm,
    }
}

/// `I − n nᵀ` (unit `n`): the projector onto the plane normal to `n`, whose multiples are a
/// sphere's curvature tensors at a contact with normal `n`.
#[inline(always)]
pub(crate) fn tangent_projector(n: DVec3) -> DMat3 {
    DMat3::IDENTITY - DMat3::from_cols(n * n.x, n * n.y, n * n.z)
}
