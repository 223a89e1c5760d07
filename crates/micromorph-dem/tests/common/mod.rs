//! Shared settings of the engine's integration tests.

use glam::DVec3;
use micromorph_contact::{Law, Material};
use micromorph_dem::EngineConfig;
use micromorph_geometry::SolverOptions;

/// Quartz-like settings: step `dt` (s), Young's modulus `young` (Pa), contact damping ratio
/// `zeta`, background damping `alpha` (1/s); μ = 0.5, skin 0.2 mm, watchdog at 0.3 ℓ.
pub fn config(dt: f64, young: f64, zeta: f64, alpha: f64) -> EngineConfig {
    EngineConfig {
        dt,
        gravity: DVec3::new(0.0, 0.0, -9.81),
        law: Law::HertzMindlin,
        materials: vec![Material::new(young, 0.25, 2650.0).unwrap()],
        friction: 0.5,
        wall_friction: 0.5,
        pair_friction: vec![],
        damping_ratio: zeta,
        background_damping: alpha,
        skin: 2e-4,
        solver: SolverOptions::default(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    }
}
