//! Hard cases: none may end in NaN, a panic or a silent explosion. Each either runs with its
//! energy account intact or stops with a diagnosis naming the grains.

use glam::{DQuat, DVec3};
use micromorph_dem::{
    DemError, EngineConfig, Grains, KinematicBody, Simulation, Wall, check_time_step, open_box,
    rng::Rng,
};
use micromorph_geometry::{Ellipsoid, Plane};
use micromorph_integrator::{BodyFlags, RigidBody};

mod common;

fn config(dt: f64, young: f64) -> EngineConfig {
    common::config(dt, young, 0.3, 0.0)
}

fn grain(grains: &mut Grains, id: u64, x: DVec3, q: DQuat, axes: DVec3) {
    let e = Ellipsoid::new(x, q, axes).unwrap();
    grains.push(
        id,
        axes,
        0,
        RigidBody::new(
            x,
            e.orientation(),
            e.mass(2650.0),
            e.principal_inertia(2650.0),
            BodyFlags::default(),
        ),
    );
}

/// Steps until `steps` or the first error; checks that the state stayed finite.
fn run(sim: &mut Simulation, steps: usize) -> Result<(), DemError> {
    for _ in 0..steps {
        sim.step()?;
    }
    assert!(
        sim.grains()
            .body
            .iter()
            .all(|b| b.position.is_finite() && b.velocity.is_finite())
    );
    Ok(())
}

/// A dense random-orientation bed of `axes` grains on a lattice that just fits them.
fn dense_bed(axes: DVec3, n_side: usize, young: f64, dt: f64, seed: u64) -> Simulation {
    let mut rng = Rng::new(seed);
    let spacing = 2.05 * axes.max_element();
    let mut grains = Grains::default();
    for k in 0..n_side * n_side * n_side {
        let (i, j, l) = (k % n_side, (k / n_side) % n_side, k / (n_side * n_side));
        let x = DVec3::new(i as f64 + 0.5, j as f64 + 0.5, l as f64 + 0.5) * spacing;
        grain(&mut grains, k as u64, x, rng.rotation(), axes);
    }
    let side = n_side as f64 * spacing;
    let walls = open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
    Simulation::new(config(dt, young), grains, walls, vec![], seed).unwrap()
}

#[test]
fn cavity_impact_speed_at_the_paper_step_is_refused_with_the_margins() {
    // Quartz grains meeting at 5 m/s (a cavity cluster's throw) with Δt = 5e-6 s.
    let mut grains = Grains::default();
    grain(
        &mut grains,
        0,
        DVec3::ZERO,
        DQuat::IDENTITY,
        DVec3::new(1e-3, 0.8e-3, 0.6e-3),
    );
    let err = check_time_step(&config(5e-6, 2.9e10), &grains, 5.0, false)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("exceeds the stability bound") && err.contains("5 m/s"),
        "{err}"
    );
    // The guard's own bound is safe: the same impact at that step stays bounded and finite.
    let ok = check_time_step(&config(1e-7, 2.9e10), &grains, 5.0, false).unwrap();
    let mut grains = Grains::default();
    let axes = DVec3::new(1e-3, 0.8e-3, 0.6e-3);
    grain(
        &mut grains,
        1,
        DVec3::new(-1.05e-3, 0.0, 0.01),
        DQuat::IDENTITY,
        axes,
    );
    grain(
        &mut grains,
        2,
        DVec3::new(1.05e-3, 0.0, 0.01),
        DQuat::IDENTITY,
        axes,
    );
    grains.body[0].velocity = DVec3::X * 2.5;
    grains.body[1].velocity = -DVec3::X * 2.5;
    let mut cfg = config(0.5 * ok.stable.min(ok.collision / 20.0), 2.9e10);
    cfg.damping_ratio = 0.0;
    cfg.gravity = DVec3::ZERO;
    let mut sim = Simulation::new(cfg, grains, vec![], vec![], 0).unwrap();
    sim.step().unwrap();
    let e0 = sim.energy.total();
    run(&mut sim, 4000).unwrap();
    let ke0 = 2.0 * 0.5 * sim.grains().body[0].mass * 2.5 * 2.5;
    assert!(
        (sim.energy.total() - e0).abs() < 1e-2 * ke0,
        "energy error {:e} of {ke0:e} J",
        sim.energy.total() - e0
    );
    assert!(
        sim.grains().body[0].velocity.x < 0.0,
        "the grains bounced apart"
    );
}

#[test]
fn dense_beds_of_near_spheres_and_of_elongated_grains_stay_finite() {
    for (axes, name) in [
        (DVec3::new(1e-3, 1e-3 * (1.0 - 1e-6), 1e-3), "near-spheres"),
        (DVec3::new(5e-3, 0.5e-3, 0.5e-3), "10:1 grains"),
    ] {
        let mut sim = dense_bed(axes, 5, 5e7, 4e-6, 3);
        let mut touched = false;
        let mut outcome = Ok(());
        for _ in 0..12_000 {
            if let Err(e) = sim.step() {
                outcome = Err(e);
                break;
            }
            touched |= sim
                .contacts()
                .iter()
                .any(|c| matches!(c.partner, micromorph_dem::Partner::Grain(_)));
        }
        assert!(
            sim.grains()
                .body
                .iter()
                .all(|b| b.position.is_finite() && b.velocity.is_finite())
        );
        match outcome {
            Ok(()) => assert!(
                sim.stats.not_converged == 0,
                "{name}: {} solves did not converge",
                sim.stats.not_converged
            ),
            Err(DemError::Unstable { diagnosis, .. }) => {
                assert!(diagnosis.contains("grain"), "{name}: {diagnosis}");
            }
            Err(e) => panic!("{name}: {e}"),
        }
        assert!(touched, "{name}: grains met grains");
    }
}

#[test]
fn a_kinematic_body_placed_deep_inside_a_grain_is_refused_naming_both() {
    // Not a Δt problem, so the engine says what it is before the first step, whether the body
    // comes with the scene or is added later (as the pile is, after deposition).
    let axes = DVec3::new(1e-3, 0.8e-3, 0.6e-3);
    let mut grains = Grains::default();
    grain(
        &mut grains,
        7,
        DVec3::new(0.0, 0.0, 0.6e-3),
        DQuat::IDENTITY,
        axes,
    );
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    // Its tip 0.5 mm into the grain's top (0.83 × the minor semi-axis).
    let pile = |tip: f64| KinematicBody {
        semi_axes: DVec3::new(2e-3, 2e-3, 6e-3),
        position: DVec3::new(0.0, 0.0, tip + 6e-3),
        orientation: DQuat::IDENTITY,
        velocity: DVec3::new(0.0, 0.0, -0.25),
        material: 0,
    };
    let err = Simulation::new(
        config(1e-6, 2.9e10),
        grains.clone(),
        vec![floor],
        vec![pile(0.7e-3)],
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("kinematic body")
            && err.contains("grain 7 by 0.833")
            && err.contains("max_overlap_ratio"),
        "{err}"
    );
    let mut sim = Simulation::new(config(1e-6, 2.9e10), grains, vec![floor], vec![], 0).unwrap();
    let err = sim.add_body(pile(0.7e-3)).unwrap_err().to_string();
    assert!(
        err.contains("grain 7") && err.contains("overlapping"),
        "{err}"
    );
    // Clear of the grain, the same body is accepted.
    sim.add_body(pile(1.3e-3)).unwrap();
}

#[test]
fn grain_trapped_between_the_pile_and_a_wall_is_stopped_with_a_diagnosis() {
    // A pile driven down at 0.25 m/s onto a grain lying on the floor: the grain is squeezed;
    // the run must stop with the grain named before anything turns non-finite.
    let mut grains = Grains::default();
    let axes = DVec3::new(1e-3, 0.8e-3, 0.6e-3);
    grain(
        &mut grains,
        42,
        DVec3::new(0.0, 0.0, 0.6e-3 + 1e-7),
        DQuat::IDENTITY,
        axes,
    );
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    let pile = KinematicBody {
        semi_axes: DVec3::new(4e-3, 4e-3, 20e-3),
        position: DVec3::new(0.0, 0.0, 1.2e-3 + 20e-3 + 1e-4),
        orientation: DQuat::IDENTITY,
        velocity: DVec3::new(0.0, 0.0, -0.25),
        material: 0,
    };
    let mut sim =
        Simulation::new(config(1e-6, 2.9e10), grains, vec![floor], vec![pile], 0).unwrap();
    let mut pushed: f64 = 0.0;
    let mut err = None;
    for _ in 0..20_000 {
        if let Err(e) = sim.step() {
            err = Some(e.to_string());
            break;
        }
        pushed = pushed.max(sim.body_forces()[0].z);
    }
    let err = err.expect("the watchdog must stop the squeeze");
    assert!(err.contains("grain 42") && err.contains("overlap"), "{err}");
    assert!(
        pushed > 0.0,
        "the grain pushed back on the pile before the stop (max {pushed} N)"
    );
    assert!(sim.grains().body.iter().all(|b| b.position.is_finite()));
}
