//! Small, soft demonstration beds for doc examples and tests: E = 1e7 Pa, Δt = 2e-5 s, grains
//! of a = 1 mm (b = 0.8 mm, c = 0.6 mm), so a few thousand steps deposit them in milliseconds.

use glam::DVec3;
use micromorph_contact::{Law, Material};
use micromorph_dem::{EngineConfig, Gradation};
use micromorph_geometry::SolverOptions;

use crate::Bed;

/// Engine settings of the demonstration beds, with normal damping ratio `damping_ratio`.
pub fn soft_config(damping_ratio: f64) -> EngineConfig {
    EngineConfig {
        dt: 2e-5,
        gravity: DVec3::new(0.0, 0.0, -9.81),
        law: Law::HertzMindlin,
        materials: vec![Material::new(1e7, 0.25, 2650.0).expect("valid material")],
        friction: 0.5,
        wall_friction: 0.5,
        pair_friction: vec![],
        damping_ratio,
        background_damping: 0.0,
        skin: 2e-4,
        solver: SolverOptions::dem(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    }
}

/// `count` grains of a = 1 mm in a square open box of side `2·half_width` (m) and height
/// `height` (m), centred on the z axis, starting down at 0.3 m/s.
pub fn small_bed(count: usize, half_width: f64, height: f64) -> Bed {
    Bed {
        count,
        container_min: DVec3::new(-half_width, -half_width, 0.0),
        container_max: DVec3::new(half_width, half_width, height),
        gradation: Gradation {
            semi_axis: vec![1e-3],
            fraction: vec![1.0],
            ratio_b: 0.8,
            ratio_c: 0.6,
        },
        jitter: 0.5,
        start_speed: 0.3,
    }
}
