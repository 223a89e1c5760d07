//! Whole-engine throughput: particle-steps per second per core on dense beds.
//!
//! `cargo run --release -p benches --bin throughput -- [--scene spheres|ellipsoids] [--n N]
//! [--threads T] [--steps S]` (or `cargo xtask bench`). Each scene is a dense, axis-aligned
//! lattice of touching grains in an open box under gravity — every grain has its face neighbours
//! in contact, so the cost per particle-step is the contact kernel plus the per-particle work, as
//! in a settled bed. It ends with one line per scene:
//! `bench scene=<name> n=<N> threads=<T> particle_steps_per_s=<x>`.

use std::time::Instant;

use glam::{DQuat, DVec3};
use micromorph_contact::{Law, Material};
use micromorph_dem::{EngineConfig, Grains, Simulation, open_box};
use micromorph_geometry::{Ellipsoid, SolverOptions};
use micromorph_integrator::{BodyFlags, RigidBody};

fn scene(ellipsoids: bool, n: usize) -> Simulation {
    let axes = if ellipsoids {
        DVec3::new(2e-3, 1.6e-3, 1.2e-3)
    } else {
        DVec3::splat(1.5e-3)
    };
    // Spacing 2·axes·(1 − 1e-4): face neighbours overlap by 0.01 % of their size.
    let spacing = axes * 2.0 * (1.0 - 1e-4);
    let side = (n as f64).cbrt().ceil() as usize;
    let (nx, ny) = (side, side);
    let mut grains = Grains::default();
    for k in 0..n {
        let (i, j, l) = (k % nx, (k / nx) % ny, k / (nx * ny));
        let x = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * spacing;
        let e = Ellipsoid::new(x, DQuat::IDENTITY, axes).unwrap();
        grains.push(
            k as u64,
            axes,
            0,
            RigidBody::new(
                x,
                DQuat::IDENTITY,
                e.mass(2650.0),
                e.principal_inertia(2650.0),
                BodyFlags::default(),
            ),
        );
    }
    let max = DVec3::new(nx as f64 * spacing.x, ny as f64 * spacing.y, 1.0);
    let walls = open_box(DVec3::ZERO, max, 0).unwrap();
    let config = EngineConfig {
        dt: 5e-6,
        gravity: DVec3::new(0.0, 0.0, -9.81),
        law: Law::HertzMindlin,
        materials: vec![Material::new(2.9e10, 0.25, 2650.0).unwrap()],
        friction: 0.5,
        wall_friction: 0.5,
        pair_friction: vec![],
        damping_ratio: 0.05,
        background_damping: 0.0,
        skin: 0.5e-3,
        solver: SolverOptions::default(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    };
    Simulation::new(config, grains, walls, vec![], 1).unwrap()
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let scenes: Vec<&str> = match get("--scene").as_deref() {
        Some("spheres") => vec!["spheres"],
        Some("ellipsoids") => vec!["ellipsoids"],
        _ => vec!["spheres", "ellipsoids"],
    };
    let sizes: Vec<usize> = get("--n")
        .map(|s| vec![s.parse().expect("--n N")])
        .unwrap_or(vec![2_000, 10_000, 50_000]);
    let threads: Vec<usize> = get("--threads")
        .map(|s| vec![s.parse().expect("--threads T")])
        .unwrap_or(vec![1, 2]);
    let steps: usize = get("--steps")
        .map(|s| s.parse().expect("--steps S"))
        .unwrap_or(200);
    for name in &scenes {
        for &n in &sizes {
            for &t in &threads {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(t)
                    .build()
                    .unwrap();
                let (rate, contacts, narrow) = pool.install(|| {
                    let mut sim = scene(*name == "ellipsoids", n);
                    for _ in 0..20 {
                        sim.step().unwrap();
                    }
                    let solves0 = sim.stats.solves;
                    let start = Instant::now();
                    for _ in 0..steps {
                        sim.step().unwrap();
                    }
                    let secs = start.elapsed().as_secs_f64();
                    eprintln!(
                        "  {name} n={n} threads={t}: {} Verlet builds in total",
                        sim.rebuilds()
                    );
                    let contacts = sim.contacts().len() as f64 / n as f64;
                    let solves = (sim.stats.solves - solves0) as f64 / steps as f64;
                    ((n * steps) as f64 / secs, contacts, solves / n as f64)
                });
                println!(
                    "bench scene={name} n={n} threads={t} particle_steps_per_s={rate:.4e} per_core={:.4e} contacts_per_particle={contacts:.2} candidate_pairs_per_particle={narrow:.2}",
                    rate / t as f64
                );
            }
        }
    }
}
