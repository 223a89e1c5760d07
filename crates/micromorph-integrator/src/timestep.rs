//! Time-step estimates for Hertzian grains: the one set of numbers the engine's stability guard
//! and `micromorph check` report.
//!
//! * Rayleigh time (Thornton's form, as LIGGGHTS `fix check/timestep/gran`):
//!   `T_R = π r √(ρ/G) / (0.1631 ν + 0.8766)` with `G = E/(2(1 + ν))` and `r` the **minor**
//!   semi-axis (the stiffest, lightest direction of an ellipsoid).
//! * Hertz collision time at impact speed `v`: `t_c = 2.9432 δ_max/v`,
//!   `δ_max = (15 m* v²/(16 E* √R*))^{2/5}`; the constant is `2∫₀¹(1 − x^{5/2})^{−1/2} dx`.
//! * Stability of leapfrog with a dashpot: for stiffness `k`, mass `m` and damping ratio `ζ`,
//!   `Δt < (2/ω₀)(√(1 + ζ²) − ζ)`, `ω₀ = √(k/m)`. For Hertz, `k` is the tangent stiffness
//!   `2E*√(R*δ)` at the largest expected overlap.

/// `2∫₀¹ (1 − x^{5/2})^{−1/2} dx`, the Hertz contact-time constant.
pub const HERTZ_TIME_CONSTANT: f64 = 2.943_275_4;

/// Rayleigh time (s) of a grain with minor semi-axis `r` (m), density (kg/m³), Young's modulus
/// (Pa) and Poisson's ratio.
pub fn rayleigh_time(r: f64, density: f64, young: f64, poisson: f64) -> f64 {
    let shear = young / (2.0 * (1.0 + poisson));
    std::f64::consts::PI * r * (density / shear).sqrt() / (0.1631 * poisson + 0.8766)
}

/// Largest overlap (m) of a Hertz impact at speed `v` (m/s): `(15 m* v²/(16 E* √R*))^{2/5}`.
pub fn hertz_max_overlap(effective_mass: f64, effective_radius: f64, e_star: f64, v: f64) -> f64 {
    (15.0 * effective_mass * v * v / (16.0 * e_star * effective_radius.sqrt())).powf(0.4)
}

/// Duration (s) of an undamped Hertz impact at speed `v` (m/s).
pub fn hertz_collision_time(
    effective_mass: f64,
    effective_radius: f64,
    e_star: f64,
    v: f64,
) -> f64 {
    HERTZ_TIME_CONSTANT * hertz_max_overlap(effective_mass, effective_radius, e_star, v) / v
}

/// Largest stable step (s) of the leapfrog scheme for a linear spring `k` (N/m) and mass `m`
/// (kg) with a dashpot of damping ratio `zeta`: `(2/ω₀)(√(1 + ζ²) − ζ)`.
pub fn stable_step(k: f64, m: f64, zeta: f64) -> f64 {
    let w0 = (k / m).sqrt();
    2.0 / w0 * ((1.0 + zeta * zeta).sqrt() - zeta)
}

/// All estimates for one contact type.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimates {
    /// Rayleigh time (s).
    pub rayleigh: f64,
    /// Hertz collision time at the given speed (s).
    pub collision: f64,
    /// Stability bound of the damped scheme at the impact's largest overlap (s).
    pub stable: f64,
}

/// The estimates for a grain of minor semi-axis `r` meeting a partner with effective mass
/// `effective_mass`, effective radius `effective_radius`, `e_star`, at speed `v`, damping `zeta`.
#[allow(clippy::too_many_arguments, reason = "plain numbers, each documented")]
pub fn estimates(
    r: f64,
    density: f64,
    young: f64,
    poisson: f64,
    effective_mass: f64,
    effective_radius: f64,
    e_star: f64,
    v: f64,
    zeta: f64,
) -> Estimates {
    let dmax = hertz_max_overlap(effective_mass, effective_radius, e_star, v);
    let k = 2.0 * e_star * (effective_radius * dmax).sqrt();
    Estimates {
        rayleigh: rayleigh_time(r, density, young, poisson),
        collision: hertz_collision_time(effective_mass, effective_radius, e_star, v),
        stable: stable_step(k, effective_mass, zeta),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hertz_constant_is_the_integral() {
        // Substitute x = 1 − u², which removes the end-point singularity.
        let n = 200_000;
        let mut s = 0.0;
        for i in 0..n {
            let u = (i as f64 + 0.5) / n as f64;
            let x: f64 = 1.0 - u * u;
            s += 2.0 * u / (1.0 - x.powf(2.5)).sqrt() / n as f64;
        }
        assert!((2.0 * s - HERTZ_TIME_CONSTANT).abs() < 1e-6, "{}", 2.0 * s);
    }

    #[test]
    fn paper_step_against_rayleigh() {
        // peer-bench: Δt = 5e-6 s is about 3 Rayleigh times of a 1 mm grain at E = 29 GPa.
        let t = rayleigh_time(1e-3, 2650.0, 2.9e10, 0.25);
        assert!((5e-6 / t - 3.05).abs() < 0.05, "{}", 5e-6 / t);
    }
}
