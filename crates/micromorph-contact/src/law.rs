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
    pub tangential: DVec3,
    /// The contact normal of the last evaluation (from body 1 to 2); zero for a new contact.
    /// It transports `tangential` and warm-starts the geometry solve.
    pub normal: DVec3,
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
    /// Energy dissipated this step (J): dashpot `F_d δ̇ Δt` plus Coulomb slip `μFₙ |Δslip|`.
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
    ((x - c1).cross(-force_on_2), (x - c2).cross(force_on_2))
}

/// Carries the stored spring from the old tangent plane into the new one: the minimal rotation
/// taking the old normal to `n`, then the twist of the pair about `n` by `twist` rad. Both are
/// rigid rotations, so `|ξ|` and hence `|Fₜ|` are unchanged when the pair turns as a whole.
#[inline]
fn transport(history: &ContactHistory, n: DVec3, twist: f64) -> DVec3 {
    let mut xi = history.tangential;
    let old = history.normal;
    if old != DVec3::ZERO && xi != DVec3::ZERO {
        // Rodrigues without trigonometry: R ξ = ξ c + k × ξ + k (k·ξ)/(1 + c), k = old × n.
        let c = old.dot(n);
        if c > -0.999_999 {
            let k = old.cross(n);
            xi = xi * c + k.cross(xi) + k * (k.dot(xi) / (1.0 + c));
        }
        if twist != 0.0 {
            let (s, co) = twist.sin_cos();
            xi = xi * co + n.cross(xi) * s + n * (n.dot(xi) * (1.0 - co));
        }
        xi -= n * n.dot(xi); // round-off back into the plane
    }
    xi
}

/// Evaluates `law` for one contact.
///
/// `relative_velocity` is the velocity of body 2 relative to body 1 at the contact point (m/s,
/// see [`relative_velocity`]); `spin` the mean angular velocity of the pair about the normal,
/// `½(ω₁ + ω₂)·n` (rad/s); `effective_mass` `m*` (kg, see [`crate::effective_mass`]); `dt` the
/// step (s). The history is transported, incremented by the tangential relative displacement,
/// capped by Coulomb, and reset when the bodies no longer overlap.
#[allow(
    clippy::too_many_arguments,
    reason = "each argument is one physical input"
)]
pub fn evaluate(
    law: Law,
    params: &PairParameters,
    geometry: &ContactGeometry,
    relative_velocity: DVec3,
    spin: f64,
    effective_mass: f64,
    history: &mut ContactHistory,
    dt: f64,
) -> ContactResponse {
    let delta = geometry.depth;
    if !(delta > 0.0) {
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
    let vn = relative_velocity.dot(n);
    let approach = -vn;
    let damping = 2.0 * params.damping_ratio * (effective_mass * kn).sqrt();
    let normal_force = (fn_elastic + damping * approach).max(0.0);
    let damping_applied = normal_force - fn_elastic;

    // Tangential: transport, increment, Coulomb cap.
    let mut xi = transport(history, n, spin * dt);
    let vt = relative_velocity - n * vn;
    xi += vt * dt;
    let mut ft = -xi * kt;
    let cap = params.friction * normal_force;
    let ft_len = ft.length();
    let mut sliding = false;
    let mut slip_loss = 0.0;
    if ft_len > cap {
        sliding = true;
        let scale = if ft_len > 0.0 { cap / ft_len } else { 0.0 };
        let trial = xi.length();
        ft *= scale;
        xi *= scale;
        slip_loss = cap * (trial - xi.length());
    }
    history.tangential = xi;
    history.normal = n;
    ContactResponse {
        force: n * normal_force + ft,
        normal_force,
        tangential_force: ft,
        sliding,
        elastic_energy: normal_energy + 0.5 * kt * xi.length_squared(),
        dissipated: damping_applied * approach * dt + slip_loss,
    }
}
