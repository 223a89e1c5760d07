//! The contact laws and the per-contact history.

use glam::DVec3;
use micromorph_geometry::ContactGeometry;

use crate::PairParameters;

/// Which force law.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Law {
    /// Hertz normal force, Mindlin tangential spring, dashpot `2ζ√(m* kₙ)`, Coulomb friction.
    HertzMindlin,
    /// Linear springs `kₙ`, `kₜ` (N/m) with dashpot `2ζ√(m* kₙ)` and Coulomb friction.
    Linear {
        /// Normal stiffness (N/m).
        normal_stiffness: f64,
        /// Tangential stiffness (N/m).
        tangential_stiffness: f64,
    },
}

/// What a persistent contact carries from step to step.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactHistory {
    /// Stored tangential spring displacement (m, world frame, in the tangent plane of `normal`).
    /// Read only in contact (`normal` ≠ 0): a new contact starts with an unloaded spring, and
    /// out of contact a DEM engine may keep its own data here (micromorph's: how long the pair
    /// can be skipped).
    pub tangential: DVec3,
    /// The contact normal of the last evaluation (from body 1 to 2); zero for a new contact.
    /// It transports `tangential` and warm-starts the geometry solve.
    pub normal: DVec3,
    /// The contact point of the last evaluation (m); with the current one it gives the
    /// mid-step lever arms of the tangential increment. Read only in contact (`normal` ≠ 0):
    /// out of contact a DEM engine may keep a separating direction of the pair here.
    pub point: DVec3,
    /// Tangential stiffness `kₜ` of the last evaluation (N/m), for the energy account.
    pub stiffness: f64,
}

/// The motion of one body as a contact law needs it (SI units, world frame). Leapfrog keeps
/// velocities at half steps: the tangential spring integrates the mid-step velocity over the
/// step, while the dashpot needs the velocity at the current time.
/// (120 bytes: a DEM engine's array of them may pad each to two cache lines, as micromorph's
/// does with the grain's bounding radius in the spare bytes.)
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct BodyMotion {
    /// Centre of mass now (m).
    pub centre: DVec3,
    /// Velocity over the last step, at its middle (m/s).
    pub velocity_half: DVec3,
    /// Angular velocity over the last step, at its middle (rad/s).
    pub angular_velocity_half: DVec3,
    /// Velocity now (m/s), e.g. the half-step value plus half a step of the last acceleration.
    pub velocity: DVec3,
    /// Angular velocity now (rad/s).
    pub angular_velocity: DVec3,
}

impl BodyMotion {
    /// A body at rest (walls) or moving steadily (kinematic bodies: both velocities equal).
    pub fn steady(centre: DVec3, velocity: DVec3, angular_velocity: DVec3) -> Self {
        BodyMotion {
            centre,
            velocity_half: velocity,
            angular_velocity_half: angular_velocity,
            velocity,
            angular_velocity,
        }
    }
}

/// The relative motion at a contact: body 2 relative to body 1 at the contact point.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct RelativeMotion {
    /// Mid-step relative velocity (m/s): the tangential increment is this times Δt. Lever arms
    /// are taken at mid-step (centres half a step back, the contact point averaged with the last
    /// one), which keeps the spring second-order accurate.
    pub step_velocity: DVec3,
    /// Relative velocity now (m/s), for the dashpot.
    pub velocity: DVec3,
    /// Mean spin of the pair about the normal over the step, `½(ω₁ + ω₂)·n` (rad/s).
    pub spin: f64,
}

impl RelativeMotion {
    /// The relative motion at contact point `point` with normal `normal`, for a step `dt` (s);
    /// `history` supplies the previous contact point when the contact persists.
    #[inline(always)]
    pub fn new(
        point: DVec3,
        normal: DVec3,
        history: &ContactHistory,
        b1: &BodyMotion,
        b2: &BodyMotion,
        dt: f64,
    ) -> Self {
        let mid_point = if history.normal != DVec3::ZERO {
            0.5 * (point + history.point)
        } else {
            point
        };
        let c1 = b1.centre - b1.velocity_half * (0.5 * dt);
        let c2 = b2.centre - b2.velocity_half * (0.5 * dt);
        RelativeMotion {
            step_velocity: relative_velocity(
                mid_point,
                c1,
                b1.velocity_half,
                b1.angular_velocity_half,
                c2,
                b2.velocity_half,
                b2.angular_velocity_half,
            ),
            velocity: relative_velocity(
                point,
                b1.centre,
                b1.velocity,
                b1.angular_velocity,
                b2.centre,
                b2.velocity,
                b2.angular_velocity,
            ),
            spin: 0.5 * (b1.angular_velocity_half + b2.angular_velocity_half).dot(normal),
        }
    }

    /// The same velocity for both uses (a prescribed motion, or tests of the law alone).
    pub fn uniform(velocity: DVec3, spin: f64) -> Self {
        RelativeMotion {
            step_velocity: velocity,
            velocity,
            spin,
        }
    }
}

/// The result of one law evaluation.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ContactResponse {
    /// Total force on body 2 (N, world); body 1 gets `−force`. Zero when not touching.
    pub force: DVec3,
    /// Normal force magnitude (N), never negative.
    pub normal_force: f64,
    /// Tangential force on body 2 (N).
    pub tangential_force: DVec3,
    /// True when the Coulomb cap was active this step.
    pub sliding: bool,
    /// Elastic energy stored in the contact (J): normal `(2/5)Fₙδ` (Hertz) or `½kₙδ²`, plus
    /// tangential `½kₜ|ξ|²`.
    pub elastic_energy: f64,
    /// Energy dissipated this step (J): dashpot `F_d δ̇ Δt`, Coulomb slip `μFₙ |Δslip|`, minus
    /// the energy `½(kₜ − kₜ,old)|ξ|²` the spring gains when its stiffness changes under a
    /// stored displacement (the incremental Mindlin spring is not conservative; counting this
    /// here keeps the energy account closed).
    pub dissipated: f64,
}

/// Velocity of body 2 relative to body 1 at the world point `x` (m/s): centres `c`, velocities
/// `v`, angular velocities `w` (rad/s, world).
#[inline]
pub fn relative_velocity(
    x: DVec3,
    c1: DVec3,
    v1: DVec3,
    w1: DVec3,
    c2: DVec3,
    v2: DVec3,
    w2: DVec3,
) -> DVec3 {
    (v2 + w2.cross(x - c2)) - (v1 + w1.cross(x - c1))
}

/// Torques (N m) on bodies 1 and 2 about their centres from `force_on_2` acting at `x`.
#[inline]
pub fn torques(x: DVec3, c1: DVec3, c2: DVec3, force_on_2: DVec3) -> (DVec3, DVec3) {
    (
        torque_about(x, c1, -force_on_2),
        torque_about(x, c2, force_on_2),
    )
}

/// Torque (N m) about `centre` of `force` (N) acting at the point `x` (m).
#[inline]
pub fn torque_about(x: DVec3, centre: DVec3, force: DVec3) -> DVec3 {
    (x - centre).cross(force)
}

/// Carries the stored spring from the old tangent plane into the new one: the minimal rotation
/// taking the old normal to `n`, then the twist of the pair about `n` by `twist` rad. Both are
/// rigid rotations, so `|ξ|` and hence `|Fₜ|` are unchanged when the pair turns as a whole.
#[inline(always)]
fn transport(history: &ContactHistory, n: DVec3, twist: f64) -> DVec3 {
    let old = history.normal;
    if old == DVec3::ZERO {
        return DVec3::ZERO; // a new contact
    }
    let mut xi = history.tangential;
    if xi != DVec3::ZERO {
        // The minimal rotation as two reflections, through the planes normal to old + n and
        // to n: R ξ = ξ − ((old + n)·ξ)/(1 + c) (old + n) + 2 (old·ξ) n, c = old·n. The stored
        // ξ lies in the old tangent plane (it ended the last evaluation there), so old·ξ is
        // round-off: R ξ = ξ − (n·ξ)/(1 + c) (old + n), with no trigonometry and half the
        // products of Rodrigues' form.
        let c = old.dot(n);
        if c > -0.999_999 {
            xi -= (old + n) * (n.dot(xi) / (1.0 + c));
        }
        // The twist about n of a ξ in the plane of n: ξ cos θ + (n × ξ) sin θ.
        if twist != 0.0 {
            let (s, one_minus_cos) = sin_and_versine(twist);
            xi = xi * (1.0 - one_minus_cos) + n.cross(xi) * s;
        }
        xi -= n * n.dot(xi); // round-off back into the plane
    }
    xi
}

/// `(sin x, 1 − cos x)`. A contact twists by ~1e-5 rad per step: below 1e-3 rad the Taylor
/// series (cut after x⁵ and x⁶, whose next terms are < 1e-18 of the value) is exact to
/// round-off and saves the libm call, which cost a few per cent of a sphere bed's step.
#[inline]
fn sin_and_versine(x: f64) -> (f64, f64) {
    if x.abs() < 1e-3 {
        let x2 = x * x;
        (
            // Reciprocal constants: a multiplication where a division by 6 would stall.
            x * (1.0 - x2 * (1.0 / 6.0) * (1.0 - x2 * (1.0 / 20.0))),
            0.5 * x2 * (1.0 - x2 * (1.0 / 12.0) * (1.0 - x2 * (1.0 / 30.0))),
        )
    } else {
        // 1 − cos x = sin²x / (1 + cos x) keeps its digits where the difference would cancel.
        let (s, c) = x.sin_cos();
        (s, if c > 0.0 { s * s / (1.0 + c) } else { 1.0 - c })
    }
}

/// Evaluates `law` for one contact.
///
/// `motion` is the relative motion at the contact point ([`RelativeMotion::new`]);
/// `effective_mass` `m*` (kg, see [`crate::effective_mass`]); `dt` the time since the last
/// evaluation (s; 0 for the first evaluation of a run, so pre-existing contacts start with an
/// unloaded spring). The history is transported, incremented by the tangential relative
/// displacement, capped by Coulomb, and reset when the bodies no longer overlap.
// Always inlined, with `RelativeMotion::new` and `transport`: out of line, the pair loops built
// the whole geometry and response in memory for it (cachegrind: -2.3 % instructions per
// particle-step on the peer's spheres, -1.5 % on settled ellipsoids; docs/performance.md).
#[inline(always)]
pub fn evaluate(
    law: Law,
    params: &PairParameters,
    geometry: &ContactGeometry,
    motion: &RelativeMotion,
    effective_mass: f64,
    history: &mut ContactHistory,
    dt: f64,
) -> ContactResponse {
    let delta = geometry.depth;
    if delta.is_nan() || delta <= 0.0 {
        *history = ContactHistory::default();
        return ContactResponse::default();
    }
    let n = geometry.normal;
    let (fn_elastic, kn, kt, normal_energy) = match law {
        Law::HertzMindlin => {
            let a = (geometry.effective_radius * delta).sqrt(); // contact radius √(R*δ)
            let fe = 4.0 / 3.0 * params.e_star * a * delta;
            (
                fe,
                2.0 * params.e_star * a,
                8.0 * params.g_star * a,
                0.4 * fe * delta,
            )
        }
        Law::Linear {
            normal_stiffness,
            tangential_stiffness,
        } => (
            normal_stiffness * delta,
            normal_stiffness,
            tangential_stiffness,
            0.5 * normal_stiffness * delta * delta,
        ),
    };
    // Normal: elastic + dashpot on the approach rate δ̇ = −v·n, never attractive.
    let approach = -motion.velocity.dot(n);
    let damping = 2.0 * params.damping_ratio * (effective_mass * kn).sqrt();
    let normal_force = (fn_elastic + damping * approach).max(0.0);
    let damping_applied = normal_force - fn_elastic;

    // Tangential: transport, increment, Coulomb cap.
    let mut xi = transport(history, n, motion.spin * dt);
    // The incremental spring is not conservative when kₜ changes under a stored ξ: the energy
    // it gains that way is counted (negatively) in the dissipation, keeping the account closed.
    let restiffen = 0.5 * (kt - history.stiffness) * xi.length_squared();
    let vt = motion.step_velocity - n * motion.step_velocity.dot(n);
    // A contact that formed during this step has existed for about δ/δ̇, not a whole step:
    // crediting a full Δt of sliding would leave an O(Δt) error in the spring for the whole
    // contact.
    let elapsed = if history.normal == DVec3::ZERO && approach > 0.0 {
        dt.min(delta / approach)
    } else {
        dt
    };
    xi += vt * elapsed;
    let mut ft = -xi * kt;
    let cap = params.friction * normal_force;
    let mut sliding = false;
    let mut slip_loss = 0.0;
    // Compared squared (cap ≥ 0): the square root is needed only for a sliding contact, and
    // it no longer stalls every contact on its latency.
    if ft.length_squared() > cap * cap {
        sliding = true;
        let ft_len = ft.length();
        let scale = if ft_len > 0.0 { cap / ft_len } else { 0.0 };
        let trial = xi.length();
        ft *= scale;
        xi *= scale;
        slip_loss = cap * (trial - xi.length());
    }
    history.tangential = xi;
    history.normal = n;
    history.point = geometry.point;
    history.stiffness = kt;
    ContactResponse {
        force: n * normal_force + ft,
        normal_force,
        tangential_force: ft,
        sliding,
        elastic_energy: normal_energy + 0.5 * kt * xi.length_squared(),
        dissipated: damping_applied * approach * dt + slip_loss - restiffen,
    }
}

#[cfg(test)]
mod tests {
    use super::{ContactHistory, sin_and_versine, transport};
    use glam::{DQuat, DVec3};

    /// The transport is the rigid rotation of the spring that quaternions give independently:
    /// the shortest arc from the old normal to the new one, then the twist about the new one,
    /// for turns from 1e-6 rad to 3 rad and twists of either sign, to round-off.
    #[test]
    fn transport_is_the_arc_then_the_twist() {
        let old = DVec3::new(0.3, -0.8, 0.52).normalize();
        let along = old.any_orthonormal_vector();
        for (k, angle) in [1e-6, 1e-3, 0.2, 1.5, 3.0].into_iter().enumerate() {
            let axis = old.cross(DVec3::new(0.1, 0.7 * k as f64, -1.0)).normalize();
            let n = DQuat::from_axis_angle(axis, angle) * old;
            let xi = (along * 2e-6).rotate_axis(old, 0.4 * k as f64);
            let history = ContactHistory {
                tangential: xi,
                normal: old,
                ..Default::default()
            };
            for twist in [0.0, 2e-5, -0.3] {
                let want = DQuat::from_axis_angle(n, twist) * DQuat::from_rotation_arc(old, n) * xi;
                let got = transport(&history, n, twist);
                // (Round-off grows as 1/(1 + c) towards a flip: both forms divide by it.)
                assert!(
                    (got - want).length() <= 1e-14 * xi.length() / (1.0 + old.dot(n)),
                    "turn {angle}, twist {twist}: {got} against {want}"
                );
            }
        }
    }

    /// The series branch agrees with libm to round-off on both sides of its cut-off, and the
    /// versine with `2 sin²(x/2)`, which keeps its digits where `1 − cos x` cancels.
    #[test]
    fn sin_and_versine_is_exact_to_round_off() {
        for k in -1200..=300 {
            let x = 10f64.powf(k as f64 / 100.0);
            for x in [x, -x] {
                let (s, v) = sin_and_versine(x);
                let h = (0.5 * x).sin();
                let exact_v = 2.0 * h * h;
                assert!(
                    (s - x.sin()).abs() <= 2.0 * f64::EPSILON * x.sin().abs(),
                    "sin {x}"
                );
                assert!(
                    (v - exact_v).abs() <= 4.0 * f64::EPSILON * exact_v,
                    "versine {x}: {v} vs {exact_v}"
                );
            }
        }
    }
}
