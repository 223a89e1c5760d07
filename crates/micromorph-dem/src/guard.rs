//! The stability guard at start: the time step against the Rayleigh time, the Hertz collision
//! time and the stability bound of the damped scheme (`micromorph_integrator::timestep`, the same
//! functions `micromorph check` prints).

use micromorph_contact::{PairParameters, effective_mass};
use micromorph_integrator::timestep;

use crate::{DemError, EngineConfig, Grains};

/// The margins of a time step.
#[derive(Clone, Debug, PartialEq)]
pub struct StepCheck {
    /// The time step (s).
    pub dt: f64,
    /// Rayleigh time of the grain with the smallest minor semi-axis (s).
    pub rayleigh: f64,
    /// Hertz collision time of two such grains at the reference impact speed (s).
    pub collision: f64,
    /// Stability bound of the leapfrog with the contact dashpot at that impact (s).
    pub stable: f64,
    /// Human-readable warnings (empty when the step is comfortable).
    pub warnings: Vec<String>,
}

/// Checks `config.dt` for `grains` meeting at `impact_speed` (m/s). Warns below 10 steps per
/// collision; refuses a step beyond the stability bound unless `allow_unstable`.
pub fn check_time_step(
    config: &EngineConfig,
    grains: &Grains,
    impact_speed: f64,
    allow_unstable: bool,
) -> Result<StepCheck, DemError> {
    let Some(k) = (0..grains.len()).min_by(|&a, &b| {
        grains.semi_axes[a]
            .min_element()
            .total_cmp(&grains.semi_axes[b].min_element())
    }) else {
        return Err(DemError::Invalid(
            "no grains: nothing to check the time step against".into(),
        ));
    };
    let axes = grains.semi_axes[k];
    let mat = config.materials[grains.material[k]];
    let mass = grains.body[k].mass;
    let pair = PairParameters::new(&mat, &mat, config.friction, config.damping_ratio);
    // The stiffest contact of two such grains: their flattest sides, R = a²/c each.
    let r_flat = axes.max_element().powi(2) / axes.min_element();
    let rstar = 0.5 * r_flat;
    let mstar = effective_mass(mass, mass);
    let v = impact_speed.max(1e-6);
    let est = timestep::estimates(
        axes.min_element(),
        mat.density,
        mat.young,
        mat.poisson,
        mstar,
        rstar,
        pair.e_star,
        v,
        config.damping_ratio,
    );
    let dt = config.dt;
    let mut warnings = Vec::new();
    if dt > 0.1 * est.collision {
        warnings.push(format!(
            "dt = {dt:e} s gives {:.1} steps per collision at {v} m/s (collision time {:e} s); 10 or more are advised",
            est.collision / dt,
            est.collision
        ));
    }
    if dt > est.stable && !allow_unstable {
        return Err(DemError::Invalid(format!(
            "dt = {dt:e} s exceeds the stability bound {:e} s of the damped scheme for two grains of minor semi-axis {:e} m meeting at {v} m/s (Rayleigh time {:e} s); lower dt, soften the modulus, or override",
            est.stable,
            axes.min_element(),
            est.rayleigh
        )));
    }
    Ok(StepCheck {
        dt,
        rayleigh: est.rayleigh,
        collision: est.collision,
        stable: est.stable,
        warnings,
    })
}
