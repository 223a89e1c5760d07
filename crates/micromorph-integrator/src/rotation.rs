//! Free rigid-body rotation by symplectic splitting.
//!
//! The free rotor `H = Σᵢ Lᵢ²/(2Iᵢ)` (body-frame angular momentum `L`, principal moments `Iᵢ`) is
//! split into three exactly solvable rotations about the principal axes and composed
//! symmetrically, `X(h/2) Y(h/2) Z(h) Y(h/2) X(h/2)` — Dullweber, Leimkuhler & McLachlan,
//! "Symplectic splitting methods for rigid body molecular dynamics", J. Chem. Phys. 107, 5840
//! (1997). Each sub-step rotates the body about axis i by `h Lᵢ/Iᵢ` and the body-frame `L` back
//! by the same angle, so the world angular momentum is conserved exactly (to round-off) and the
//! scheme is symplectic and time-reversible: the energy error stays bounded, O(h²), without drift.
//! Gyroscopic (Euler) terms are part of the exact sub-flows; nothing is linearised.

use glam::{DQuat, DVec3};

/// `(sin φ, cos φ, sin(φ/2), cos(φ/2))` for one sub-rotation. A DEM step turns a grain by
/// far less than 0.02 rad, where Taylor series (sines to the 7th power, cosines to the 8th, both
/// of φ and of φ/2; next terms below 1e-19 of the value) are exact to round-off. The full
/// angle and the half angle come from independent series of φ², so the body-frame momentum's
/// update (full angle) does not wait for the quaternion's factors (half angle): six
/// sub-rotations in a row make this the rotor's critical chain.
#[inline(always)]
fn rotation_factors(phi: f64) -> (f64, f64, f64, f64) {
    if phi.abs() < 0.02 {
        let p2 = phi * phi;
        let p4 = p2 * p2;
        // Estrin's scheme: two short chains joined once, instead of one Horner chain.
        let sf = phi * ((1.0 - p2 * (1.0 / 6.0)) + p4 * ((1.0 / 120.0) - p2 * (1.0 / 5040.0)));
        let cf =
            (1.0 - p2 * 0.5) + p4 * (((1.0 / 24.0) - p2 * (1.0 / 720.0)) + p4 * (1.0 / 40320.0));
        let x2 = 0.25 * p2;
        let x4 = x2 * x2;
        let s =
            (0.5 * phi) * ((1.0 - x2 * (1.0 / 6.0)) + x4 * ((1.0 / 120.0) - x2 * (1.0 / 5040.0)));
        let c = (1.0 - x2 * 0.5) + x4 * ((1.0 / 24.0) - x2 * (1.0 / 720.0));
        (sf, cf, s, c)
    } else {
        let (s, c) = (0.5 * phi).sin_cos();
        (2.0 * s * c, c * c - s * s, s, c)
    }
}

/// Rotates about body axis `axis` (0, 1, 2) by `φ = L_axis · rate[axis]` (`rate` = sub-step
/// length over the principal moments, 1/(kg m² s)): orientation `q` (body to world) and
/// body-frame angular momentum `l` are updated in place.
#[inline(always)]
fn sub_rotation(q: &mut DQuat, l: &mut DVec3, rate: DVec3, axis: usize) {
    let (sf, cf, s, c) = rotation_factors(l[axis] * rate[axis]);
    let (i, j) = ((axis + 1) % 3, (axis + 2) % 3);
    // L_body ← R_axis(φ)ᵀ L_body.
    let (li, lj) = (l[i], l[j]);
    l[i] = cf * li + sf * lj;
    l[j] = cf * lj - sf * li;
    // q ← q ⊗ exp(φ/2 e_axis).
    *q = mul_axis(*q, axis, s, c);
}

/// `q ⊗ (c + s e_axis)`: the quaternion product with the two zero components of the factor
/// left out, term for term as the full product adds them (the same bits, up to the sign of
/// an exact zero), at half the multiplications.
#[inline(always)]
fn mul_axis(q: DQuat, axis: usize, s: f64, c: f64) -> DQuat {
    let (x, y, z, w) = (q.x, q.y, q.z, q.w);
    match axis {
        0 => DQuat::from_xyzw(
            w * s + x * c,
            y * c + z * s,
            -(y * s) + z * c,
            w * c - x * s,
        ),
        1 => DQuat::from_xyzw(x * c - z * s, w * s + y * c, x * s + z * c, w * c - y * s),
        _ => DQuat::from_xyzw(
            x * c + y * s,
            -(x * s) + y * c,
            w * s + z * c,
            w * c - z * s,
        ),
    }
}

/// Turns the orientation `q` (body to world) by the world rotation vector `phi` (rad: axis times
/// angle), renormalised. A grain turns by far less than 0.02 rad per step: there the rotation
/// quaternion is built from `|phi|²` by series (no root, no division; next terms below 3e-21
/// relative) and a unit `q` is renormalised by one Newton step of `1/√(q·q)`, exact to
/// round-off when `q·q` is within 1e-8 of one.
#[inline]
pub fn rotate_world(q: DQuat, phi: DVec3) -> DQuat {
    let theta2 = phi.length_squared();
    if theta2 == 0.0 {
        return q;
    }
    // The rotation quaternion (v, c) = (φ sin(θ/2)/θ, cos(θ/2)).
    let (v, c) = if theta2 < 4e-4 {
        // Half angle x = θ/2: sin x / x and cos x in x² = θ²/4.
        let x2 = 0.25 * theta2;
        let sinc = 1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0) * (1.0 - x2 * (1.0 / 42.0)));
        let c = 1.0 - x2 * 0.5 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0)));
        (phi * (0.5 * sinc), c)
    } else {
        let angle = theta2.sqrt();
        let (s, c) = (0.5 * angle).sin_cos();
        (phi * (s / angle), c)
    };
    renormalised(DQuat::from_xyzw(v.x, v.y, v.z, c) * q)
}

/// `q/|q|`; within 1e-8 of unit length (every step of a run: products of unit quaternions)
/// by one Newton step of `1/√(q·q)` from 1, `1/√n² = 1 − (n² − 1)/2 + O((n² − 1)²)`, which
/// is exact to round-off there and needs no root or division.
#[inline(always)]
fn renormalised(q: DQuat) -> DQuat {
    let n2 = q.length_squared();
    if (n2 - 1.0).abs() < 1e-8 {
        q * (1.5 - 0.5 * n2)
    } else {
        q.normalize()
    }
}

/// Advances a free rotor by `h` (s): orientation `q` (body to world, renormalised on return) and
/// body-frame angular momentum `l_body` (kg m²/s), principal moments `inertia` (kg m²).
/// Returns the world angular velocity at the middle of the step (rad/s), taken at the centre of
/// the symmetric composition: the half-step value that contact laws need for second order.
pub fn free_rotor(q: &mut DQuat, l_body: &mut DVec3, inertia: DVec3, h: f64) -> DVec3 {
    let inv = DVec3::ONE / inertia;
    if inertia.x == inertia.y && inertia.y == inertia.z {
        // Isotropic body (a sphere): ω ∥ L is constant, one exact rotation about it; the body
        // frame L is unchanged by a rotation about itself.
        let w = *l_body * inv.x;
        let angle = w.length() * h;
        if angle > 0.0 {
            let (_, _, s, c) = rotation_factors(angle);
            let axis = w * (s / w.length());
            *q = (*q * DQuat::from_xyzw(axis.x, axis.y, axis.z, c)).normalize();
        }
        return *q * w;
    }
    let rate = inv * (0.5 * h);
    sub_rotation(q, l_body, rate, 0);
    sub_rotation(q, l_body, rate, 1);
    sub_rotation(q, l_body, rate, 2);
    let mid = *q * (*l_body * inv);
    sub_rotation(q, l_body, rate, 2);
    sub_rotation(q, l_body, rate, 1);
    sub_rotation(q, l_body, rate, 0);
    *q = renormalised(*q);
    mid
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn axis_product_equals_the_full_product() {
        let mut q = DQuat::from_xyzw(0.3, -0.5, 0.7, 0.2).normalize();
        for k in 0..300 {
            let axis = k % 3;
            let (s, c) = (0.1 + 1e-3 * k as f64).sin_cos();
            let mut v = [0.0; 3];
            v[axis] = s;
            let full = q * DQuat::from_xyzw(v[0], v[1], v[2], c);
            assert_eq!(mul_axis(q, axis, s, c), full, "axis {axis}, step {k}");
            q = full;
        }
    }

    /// The series branch of `rotate_world` against the library's axis–angle quaternion, on both
    /// sides of its switch at 0.02 rad, and its cheap renormalisation: a thousand small turns
    /// leave a unit quaternion unit to round-off.
    #[test]
    fn rotate_world_matches_the_axis_angle_rotation() {
        let q = DQuat::from_xyzw(0.3, -0.5, 0.7, 0.2).normalize();
        let axis = DVec3::new(1.0, -2.0, 0.5).normalize();
        for angle in [1e-12, 1e-7, 3e-4, 0.0199, 0.02, 0.0201, 0.5, 3.0] {
            let exact = DQuat::from_axis_angle(axis, angle) * q;
            let got = rotate_world(q, axis * angle);
            assert!(
                (got - exact).length() <= 4.0 * f64::EPSILON,
                "{angle}: {got:?} {exact:?}"
            );
        }
        let mut p = q;
        for k in 0..1000 {
            p = rotate_world(p, axis * (1e-5 * (k % 7) as f64));
        }
        assert!((p.length() - 1.0).abs() <= 2.0 * f64::EPSILON);
    }

    /// The sub-rotation's series against libm on both sides of their switch at 0.02 rad.
    #[test]
    fn rotation_factors_match_the_library() {
        for phi in [
            0.0, 1e-9, -4e-5, 3e-3, -0.011, 0.0199, -0.019_999, 0.02, -0.5,
        ] {
            let (sf, cf, s, c) = rotation_factors(phi);
            let (hs, hc) = (0.5 * phi).sin_cos();
            let eps = f64::EPSILON;
            assert!((sf - phi.sin()).abs() <= 2.0 * eps * phi.abs(), "sin {phi}");
            assert!((cf - phi.cos()).abs() <= 2.0 * eps, "cos {phi}");
            assert!((s - hs).abs() <= 2.0 * eps * hs.abs(), "half sin {phi}");
            assert!((c - hc).abs() <= 2.0 * eps, "half cos {phi}");
        }
    }
}
