//! Engine settings, bodies of the scene, and the engine's errors.

use glam::{DQuat, DVec3};
use micromorph_contact::{Law, Material};
use micromorph_geometry::{Plane, SolverOptions};

/// Engine-wide settings (SI units).
#[derive(Clone, Debug, PartialEq)]
pub struct EngineConfig {
    /// Time step (s).
    pub dt: f64,
    /// Gravity (m/s²).
    pub gravity: DVec3,
    /// Contact law.
    pub law: Law,
    /// Materials; grains, walls and kinematic bodies refer to them by index.
    pub materials: Vec<Material>,
    /// Grain–grain friction coefficient.
    pub friction: f64,
    /// Grain–wall and grain–kinematic-body friction coefficient.
    pub wall_friction: f64,
    /// Friction per material pair `((m1, m2), μ)`, overriding the two values above for contacts
    /// between those materials (either order).
    pub pair_friction: Vec<((usize, usize), f64)>,
    /// Normal damping ratio ζ of every contact.
    pub damping_ratio: f64,
    /// Background viscous damping rate α (1/s); `2/dt` is the paper's quasi-static relaxation.
    pub background_damping: f64,
    /// Verlet skin (m).
    pub skin: f64,
    /// Contact-geometry solver options ([`SolverOptions::dem`] is what a DEM step needs).
    pub solver: SolverOptions,
    /// Watchdog: the run stops when an overlap exceeds this fraction of the grain's minor
    /// semi-axis.
    pub max_overlap_ratio: f64,
    /// Reorder the grains by grid cell every this many Verlet rebuilds, for memory locality
    /// (ids stay stable; 0 = never).
    pub reorder_every: u64,
}

/// A plane wall.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Wall {
    /// The plane (normal into the free side).
    pub plane: Plane,
    /// Material index.
    pub material: usize,
}

/// A body of prescribed motion and infinite mass (the pile): an ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct KinematicBody {
    /// Semi-axes (m).
    pub semi_axes: DVec3,
    /// Centre (m).
    pub position: DVec3,
    /// Orientation, body to world.
    pub orientation: DQuat,
    /// Prescribed velocity (m/s).
    pub velocity: DVec3,
    /// Material index.
    pub material: usize,
}

/// What went wrong.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum DemError {
    /// A setting or body is invalid; the message names the key, the value and what is allowed.
    #[error("{0}")]
    Invalid(String),
    /// The run went unstable; the message names the grain, the step and the values.
    #[error("unstable at step {step} (t = {time:e} s): {diagnosis}")]
    Unstable {
        /// Step at which the watchdog fired.
        step: u64,
        /// Time (s).
        time: f64,
        /// Which grain, which value.
        diagnosis: String,
    },
    /// A checkpoint could not be read.
    #[error("checkpoint: {0}")]
    Checkpoint(String),
}

impl EngineConfig {
    /// Checks every setting; the error names the key.
    pub fn validate(&self) -> Result<(), DemError> {
        let bad = |k: &str, v: String, allowed: &str| {
            Err(DemError::Invalid(format!("{k} = {v}: {allowed}")))
        };
        if !(self.dt > 0.0 && self.dt.is_finite()) {
            return bad("dt", format!("{:e} s", self.dt), "must be finite and > 0");
        }
        if !self.gravity.is_finite() {
            return bad(
                "gravity",
                format!("{:?}", self.gravity.to_array()),
                "must be finite",
            );
        }
        if self.materials.is_empty() {
            return bad("materials", "[]".into(), "at least one material is needed");
        }
        for (k, v) in [
            ("friction", self.friction),
            ("wall_friction", self.wall_friction),
        ] {
            if !(v >= 0.0 && v.is_finite()) {
                return bad(k, v.to_string(), "must be finite and ≥ 0");
            }
        }
        for (k, ((m1, m2), mu)) in self.pair_friction.iter().enumerate() {
            let n = self.materials.len();
            if *m1 >= n || *m2 >= n || !(*mu >= 0.0 && mu.is_finite()) {
                return bad(
                    &format!("pair_friction[{k}]"),
                    format!("(({m1}, {m2}), {mu})"),
                    &format!("materials must be < {n} and μ finite and ≥ 0"),
                );
            }
        }
        if !(self.damping_ratio >= 0.0 && self.damping_ratio < 1.0) {
            return bad(
                "damping_ratio",
                self.damping_ratio.to_string(),
                "must lie in [0, 1)",
            );
        }
        if !(self.background_damping >= 0.0 && self.background_damping * self.dt <= 2.0 + 1e-12) {
            return bad(
                "background_damping",
                format!("{} 1/s", self.background_damping),
                "must lie in [0, 2/dt] (2/dt removes all velocity memory; more reverses velocities)",
            );
        }
        if !(self.skin >= 0.0 && self.skin.is_finite()) {
            return bad(
                "skin",
                format!("{:e} m", self.skin),
                "must be finite and ≥ 0",
            );
        }
        if !(self.max_overlap_ratio > 0.0) {
            return bad(
                "max_overlap_ratio",
                self.max_overlap_ratio.to_string(),
                "must be > 0",
            );
        }
        Ok(())
    }
}

/// Quartz-like settings for the crate's unit tests: step `dt` (s), Young's modulus `young`
/// (Pa), Poisson 0.25, 2650 kg/m³, μ = 0.5, damping ratio 0.3, skin 0.2 mm.
#[cfg(test)]
pub(crate) fn test_config(dt: f64, young: f64) -> EngineConfig {
    EngineConfig {
        dt,
        gravity: DVec3::new(0.0, 0.0, -9.81),
        law: Law::HertzMindlin,
        materials: vec![Material::new(young, 0.25, 2650.0).expect("a valid material")],
        friction: 0.5,
        wall_friction: 0.5,
        pair_friction: vec![],
        damping_ratio: 0.3,
        background_damping: 0.0,
        skin: 2e-4,
        solver: SolverOptions::default(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    }
}
