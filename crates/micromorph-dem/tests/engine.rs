//! Engine behaviour: determinism across thread counts, bit-exact resume, energy balance, static
//! equilibrium, guards and bad inputs.

use glam::{DQuat, DVec3};
use micromorph_contact::Material;
use micromorph_dem::{
    BedSpec, DemError, EngineConfig, Gradation, Grains, KinematicBody, Simulation, Wall,
    check_time_step, lattice_bed, open_box, rng::Rng,
};
use micromorph_geometry::{Ellipsoid, Plane};
use micromorph_integrator::{BodyFlags, RigidBody};

mod common;
use common::config;

fn project_gradation() -> Gradation {
    Gradation {
        semi_axis: vec![2.5e-3, 2.3e-3, 2.0e-3, 1.5e-3, 1.0e-3],
        fraction: vec![0.05, 0.20, 0.38, 0.27, 0.10],
        ratio_b: 0.8,
        ratio_c: 0.6,
    }
}

/// `n` grains in a square open box of side `side` (m), on a lattice from the floor up.
fn bed(n: usize, side: f64, cfg: EngineConfig, seed: u64) -> Simulation {
    bed_of(n, side, cfg, seed, project_gradation())
}

fn bed_of(n: usize, side: f64, cfg: EngineConfig, seed: u64, gradation: Gradation) -> Simulation {
    let spec = BedSpec {
        count: n,
        min: DVec3::ZERO,
        max: DVec3::new(side, side, 1.0),
        gradation,
        material: 0,
        density: 2650.0,
        jitter: 0.5,
    };
    let mut rng = Rng::new(seed);
    let grains = lattice_bed(&spec, &mut rng).unwrap();
    let walls = open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
    Simulation::new(cfg, grains, walls, vec![], seed).unwrap()
}

/// Throws every grain at up to 2 m/s along each axis, with a small random spin (seeded).
fn throw(sim: &mut Simulation, seed: u64) {
    let mut rng = Rng::new(seed);
    for b in &mut sim.grains_mut().body {
        b.velocity = DVec3::new(
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
            rng.range(-2.0, 2.0),
        );
        b.angular_momentum_world = 1e-9 * DVec3::new(rng.normal(), rng.normal(), rng.normal());
    }
}

/// Grain–grain contacts of the last step.
fn grain_pairs(sim: &Simulation) -> usize {
    sim.contacts()
        .iter()
        .filter(|c| matches!(c.partner, micromorph_dem::Partner::Grain(_)))
        .count()
}

/// `f` run on a pool of `threads` threads.
fn on_threads<T: Send>(threads: usize, f: impl FnOnce() -> T + Send) -> T {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .unwrap();
    pool.install(f)
}

fn run(sim: &mut Simulation, steps: usize) {
    for _ in 0..steps {
        sim.step().unwrap();
    }
}

/// A quartz grain (2650 kg/m³) of shape `e`, at rest, rotating and under gravity.
fn quartz_at_rest(e: &Ellipsoid) -> RigidBody {
    RigidBody::new(
        e.center(),
        e.orientation(),
        e.mass(2650.0),
        e.principal_inertia(2650.0),
        BodyFlags::default(),
    )
}

#[test]
fn deposition_is_bitwise_identical_for_any_thread_count() {
    // With reordering by cell at every rebuild, so the permutation is covered too. The grains
    // are thrown at each other and at the walls, so that many pairs are in contact within the
    // steps. Each thread owns a block of grains; the pairs that cross between blocks are solved
    // first and added from both sides, and pair chunks straddle the blocks (more so with 3 and
    // 5 threads): every count must agree to the bit, in the state, the energy account, the
    // solver statistics (all in the checkpoint) and the contact records.
    let make = || {
        let mut cfg = config(2e-6, 5e7, 0.3, 0.0);
        cfg.reorder_every = 1;
        let mut sim = bed(2000, 0.06, cfg, 11);
        throw(&mut sim, 3);
        sim
    };
    let run_with = |threads: usize| {
        on_threads(threads, || {
            let mut sim = make();
            run(&mut sim, 1000);
            let pairs = grain_pairs(&sim);
            (sim.checkpoint_bytes(), sim.contacts().to_vec(), pairs)
        })
    };
    let (one, records, pairs) = run_with(1);
    assert!(pairs > 40, "only {pairs} grain pairs in contact at the end");
    for threads in [2, 3, 5] {
        let (state, their_records, _) = run_with(threads);
        assert!(
            state == one,
            "checkpoints differ between 1 and {threads} threads"
        );
        assert!(
            their_records == records,
            "contact records differ between 1 and {threads} threads"
        );
    }
}

#[test]
fn a_run_that_changes_its_thread_count_between_steps_keeps_the_bits() {
    // The engine keeps the pairs that cross between its blocks of grains for the thread count
    // it found them for; a run stepped on pools of changing sizes must find them again each
    // time the count changes, and agree to the bit with the same run on one thread.
    let make = || {
        let mut sim = bed(600, 0.05, config(2e-6, 5e7, 0.3, 0.0), 23);
        throw(&mut sim, 3);
        sim
    };
    let mut one = make();
    on_threads(1, || run(&mut one, 400));
    let mut mixed = make();
    for (k, threads) in [2, 2, 3, 1, 5, 2].into_iter().cycle().take(400).enumerate() {
        on_threads(threads, || mixed.step())
            .unwrap_or_else(|e| panic!("step {k} on {threads} threads: {e}"));
    }
    assert!(grain_pairs(&one) > 10, "too few grain pairs in contact");
    assert!(
        mixed.checkpoint_bytes() == one.checkpoint_bytes(),
        "a run on changing thread counts differs from the run on one thread"
    );
    assert!(mixed.contacts() == one.contacts());
}

#[test]
fn a_sphere_bed_takes_its_own_pair_loop_to_the_same_bits() {
    // From its second step on, a bed of exact spheres takes the step whose pair loop skips the
    // per-pair shape tests. Touching the grains before every step (`grains_mut` drops what the
    // last step prepared) keeps the twin on the general loop, which asks each pair. Thrown at
    // each other and at the walls, both must agree to the bit: state, energy account, solver
    // statistics (the checkpoint) and contact records, with the sphere loop on three threads
    // (so that its pairs crossing between blocks are covered). Half way a kinematic body drops in:
    // the sphere loop, which left the shapes unposed, must pose them for it. Reordered at every
    // rebuild, so that a reorder within a sphere step is covered too.
    let spheres = Gradation {
        semi_axis: vec![2.0e-3, 1.5e-3, 1.0e-3],
        fraction: vec![0.3, 0.4, 0.3],
        ratio_b: 1.0,
        ratio_c: 1.0,
    };
    let mut cfg = config(2e-6, 5e7, 0.3, 0.0);
    cfg.reorder_every = 1;
    let mut fast = bed_of(600, 0.04, cfg, 4, spheres);
    throw(&mut fast, 7);
    let mut general = fast.clone();
    let three = rayon::ThreadPoolBuilder::new()
        .num_threads(3)
        .build()
        .unwrap();
    // Pair, wall and body contacts summed over the recorded steps: the collisions the
    // comparison has covered.
    let (mut contact_steps, mut wall_steps, mut body_steps) = (0, 0, 0);
    for step in 0..4000 {
        if step == 2000 {
            // 1 µm above the highest grain, and onto it at 4 m/s: in contact from the first
            // step, the one that reads the shapes the sphere steps left unposed.
            let g = fast.grains();
            let top = (0..g.len())
                .max_by(|&i, &j| g.body[i].position.z.total_cmp(&g.body[j].position.z))
                .unwrap();
            let radius = 2e-3;
            let probe = KinematicBody {
                semi_axes: DVec3::splat(radius),
                position: g.body[top].position + DVec3::Z * (g.semi_axes[top].x + radius + 1e-6),
                orientation: DQuat::from_rotation_x(0.4),
                velocity: DVec3::new(0.0, 0.0, -4.0),
                material: 0,
            };
            fast.add_body(probe).unwrap();
            general.add_body(probe).unwrap();
        }
        // Every third step recorded: the sphere loop takes another path when it lists no
        // contacts.
        let recorded = step % 3 == 0;
        fast.set_record_contacts(recorded);
        general.set_record_contacts(recorded);
        three.install(|| fast.step()).unwrap();
        general.grains_mut();
        general.step().unwrap();
        let body = fast
            .contacts()
            .iter()
            .filter(|c| matches!(c.partner, micromorph_dem::Partner::Body(_)))
            .count();
        contact_steps += grain_pairs(&fast);
        body_steps += body;
        wall_steps += fast.contacts().len() - grain_pairs(&fast) - body;
    }
    assert!(
        contact_steps > 40_000 && wall_steps > 12_000 && body_steps > 250,
        "only {contact_steps} pair, {wall_steps} wall and {body_steps} body contacts over the steps"
    );
    assert!(
        fast.checkpoint_bytes() == general.checkpoint_bytes(),
        "the sphere loop and the general loop differ"
    );
    assert_eq!(fast.contacts(), general.contacts());
}

#[test]
fn a_sphere_bed_turned_to_ellipsoids_keeps_the_bits() {
    // The sphere loop leaves the shapes unposed; a bed changed between steps (`grains_mut`)
    // must find them posed where its grains were, so that its first ellipsoid step measures
    // the grains' drift (and the pairs' `travel`, in the checkpoint) as a bed stepped on the
    // general loop throughout does. Then both sleep their pairs alike.
    let spheres = Gradation {
        semi_axis: vec![2.0e-3, 1.5e-3],
        fraction: vec![0.5, 0.5],
        ratio_b: 1.0,
        ratio_c: 1.0,
    };
    let mut fast = bed_of(400, 0.04, config(2e-6, 5e7, 0.3, 0.0), 6, spheres);
    throw(&mut fast, 8);
    let mut general = fast.clone();
    let flatten = |sim: &mut Simulation| {
        for a in &mut sim.grains_mut().semi_axes {
            *a = DVec3::new(a.x, 0.8 * a.x, 0.6 * a.x);
        }
    };
    for step in 0..1500 {
        if step == 1000 {
            flatten(&mut fast);
            flatten(&mut general);
        }
        fast.step().unwrap();
        general.grains_mut();
        general.step().unwrap();
    }
    assert!(
        fast.sleeping_pairs() > 50,
        "{} pairs asleep",
        fast.sleeping_pairs()
    );
    assert!(
        fast.checkpoint_bytes() == general.checkpoint_bytes(),
        "the bed turned to ellipsoids after sphere steps differs"
    );
}

#[test]
fn resumed_run_ends_bitwise_identical() {
    // Past the first landings, so contacts with tangential history cross the checkpoint.
    let mut a = bed(300, 0.04, config(4e-6, 5e7, 0.3, 0.0), 5);
    run(&mut a, 5000);
    let mid = a.checkpoint_bytes();
    run(&mut a, 500);
    let mut b = Simulation::from_checkpoint(config(4e-6, 5e7, 0.3, 0.0), &mid).unwrap();
    run(&mut b, 500);
    assert!(
        a.checkpoint_bytes() == b.checkpoint_bytes(),
        "resume diverged"
    );
    assert!(!a.contacts().is_empty());
}

#[test]
fn phase_times_account_for_the_wall_time_of_the_steps() {
    let mut sim = bed(300, 0.04, config(4e-6, 5e7, 0.3, 0.0), 9);
    assert_eq!(sim.phase_times().total(), 0.0);
    let start = std::time::Instant::now();
    run(&mut sim, 2000);
    let wall = start.elapsed().as_secs_f64();
    let t = sim.phase_times();
    for (name, secs) in t.phases() {
        assert!(secs >= 0.0 && secs.is_finite(), "{name}: {secs} s");
    }
    // The phases cover the step, and nothing outside it (a margin for the loop around it and
    // for the scheduler on a loaded machine).
    assert!(
        t.total() <= wall && t.total() > 0.8 * wall,
        "phases {} s against {wall} s of stepping",
        t.total()
    );
    assert!(t.narrow > 0.0 && t.integrate > 0.0 && t.broadphase > 0.0);
}

#[test]
fn contact_records_change_nothing_but_the_records() {
    let mut a = bed(300, 0.04, config(4e-6, 5e7, 0.3, 0.0), 8);
    let mut b = a.clone();
    b.set_record_contacts(false);
    run(&mut a, 4000);
    run(&mut b, 4000);
    assert!(
        a.checkpoint_bytes() == b.checkpoint_bytes(),
        "recording changed the state"
    );
    assert!(b.contacts().is_empty() && !a.contacts().is_empty());
    // Switched back on, the next step records the same contacts as the recording run.
    b.set_record_contacts(true);
    run(&mut a, 1);
    run(&mut b, 1);
    assert_eq!(a.contacts(), b.contacts());
}

/// Steps `sim` `steps` times in two copies, both recording their contacts. One is touched
/// through `grains_mut` before every step, which makes each of its wall and body passes visit
/// every grain; the other's passes between pair-list builds visit only the grains listed near
/// a wall or body. Both must agree to the bit, in their state and in every step's records.
/// Returns the wall and body contacts, summed over the steps.
fn assert_sparse_wall_passes_agree(sim: Simulation, steps: usize) -> usize {
    let mut full = sim.clone();
    full.set_record_contacts(true);
    let mut sparse = sim;
    sparse.set_record_contacts(true);
    let mut external = 0;
    for _ in 0..steps {
        full.grains_mut();
        full.step().unwrap();
        sparse.step().unwrap();
        assert_eq!(full.contacts(), sparse.contacts(), "the records differ");
        external += full
            .contacts()
            .iter()
            .filter(|c| !matches!(c.partner, micromorph_dem::Partner::Grain(_)))
            .count();
    }
    assert!(
        full.checkpoint_bytes() == sparse.checkpoint_bytes(),
        "the wall pass over the listed grains differs from the full one"
    );
    external
}

#[test]
fn the_wall_pass_over_the_grains_near_walls_keeps_the_bits() {
    // Grains thrown at 2 m/s arrive at the walls between pair-list builds from up to the
    // margin away: a grain left off the list would miss its wall contact.
    let mut sim = bed(300, 0.04, config(2e-6, 5e7, 0.3, 0.0), 12);
    throw(&mut sim, 13);
    let wall_contacts = assert_sparse_wall_passes_agree(sim, 4000);
    assert!(
        wall_contacts > 20_000,
        "only {wall_contacts} wall contacts over the steps"
    );
}

#[test]
fn a_kinematic_body_moving_through_a_resting_bed_keeps_the_bits() {
    // Without gravity the lattice rests and the pair list is never rebuilt: only the body's
    // own motion (1 m/s, skin/2 every 50 steps) can renew the list of grains near it.
    let mut cfg = config(2e-6, 5e7, 0.3, 0.0);
    cfg.gravity = DVec3::ZERO;
    let mut sim = bed(300, 0.04, cfg, 14);
    let top = sim
        .grains()
        .body
        .iter()
        .map(|b| b.position.z)
        .fold(0.0, f64::max);
    sim.add_body(KinematicBody {
        semi_axes: DVec3::new(4e-3, 4e-3, 8e-3),
        position: DVec3::new(0.02, 0.02, top + 12e-3),
        orientation: DQuat::IDENTITY,
        velocity: DVec3::new(0.0, 0.0, -1.0),
        material: 0,
    })
    .unwrap();
    let body_contacts = assert_sparse_wall_passes_agree(sim, 12_000);
    assert!(
        body_contacts > 1000,
        "only {body_contacts} body contacts over the steps"
    );
}

#[test]
fn a_wall_moved_between_steps_is_seen_by_the_next_step() {
    // One sphere at rest, 1 mm (five skins) above the floor: no wall pass lists it. Raised
    // between steps to 1 µm into the sphere, the floor must push it up on the next step.
    let mut cfg = config(1e-6, 1e8, 0.0, 0.0);
    cfg.gravity = DVec3::ZERO;
    let r = 1e-3;
    let e = Ellipsoid::sphere(DVec3::new(0.0, 0.0, r + 1e-3), r).unwrap();
    let mut grains = Grains::default();
    grains.push(0, DVec3::splat(r), 0, quartz_at_rest(&e));
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    let mut sim = Simulation::new(cfg, grains, vec![floor], vec![], 1).unwrap();
    sim.set_record_contacts(false);
    run(&mut sim, 5);
    assert_eq!(sim.grains().body[0].velocity, DVec3::ZERO);
    sim.walls[0].plane = Plane::new(DVec3::new(0.0, 0.0, 1e-3 + 1e-6), DVec3::Z).unwrap();
    run(&mut sim, 1);
    assert!(
        sim.grains().body[0].velocity.z > 0.0,
        "the raised floor did not push: {:?}",
        sim.grains().body[0].velocity
    );
}

#[test]
fn corrupt_or_foreign_checkpoints_are_refused() {
    let mut a = bed(50, 0.03, config(2e-6, 5e7, 0.3, 0.0), 5);
    run(&mut a, 10);
    let bytes = a.checkpoint_bytes();
    let cfg = || config(2e-6, 5e7, 0.3, 0.0);
    let msg = |r: Result<Simulation, DemError>| r.err().map(|e| e.to_string()).unwrap_or_default();
    assert!(
        msg(Simulation::from_checkpoint(
            cfg(),
            &bytes[..bytes.len() - 5]
        ))
        .contains("checksum")
    );
    let mut flipped = bytes.clone();
    flipped[100] ^= 1;
    assert!(msg(Simulation::from_checkpoint(cfg(), &flipped)).contains("checksum"));
    assert!(
        msg(Simulation::from_checkpoint(
            config(3e-6, 5e7, 0.3, 0.0),
            &bytes
        ))
        .contains("another engine configuration")
    );
    let mut other = bytes.clone();
    other[8] = 9; // version field
    let n = other.len();
    let sum = micromorph_dem::fnv1a(&other[..n - 8]);
    other[n - 8..].copy_from_slice(&sum.to_le_bytes());
    assert!(msg(Simulation::from_checkpoint(cfg(), &other)).contains("version 9"));
    assert!(
        msg(Simulation::from_checkpoint(
            cfg(),
            b"not a checkpoint at all"
        ))
        .contains("magic")
    );
}

fn single_grain(height: f64, zeta: f64, q: DQuat) -> Simulation {
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let e = Ellipsoid::new(DVec3::new(0.0, 0.0, height), q, axes).unwrap();
    let mut grains = Grains::default();
    grains.push(0, axes, 0, quartz_at_rest(&e));
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    let mut cfg = config(1e-6, 1e8, zeta, 0.0);
    cfg.friction = 0.0;
    cfg.wall_friction = 0.0;
    Simulation::new(cfg, grains, vec![floor], vec![], 1).unwrap()
}

#[test]
fn undamped_drop_and_bounce_conserves_energy() {
    let mut sim = single_grain(1.5e-3, 0.0, DQuat::IDENTITY);
    sim.step().unwrap();
    let e0 = sim.energy.total();
    let drop = 9.81 * sim.grains().body[0].mass * 0.3e-3; // potential released before impact
    let mut worst: f64 = 0.0;
    let mut bounced = false;
    for _ in 0..40_000 {
        sim.step().unwrap();
        worst = worst.max((sim.energy.total() - e0).abs());
        bounced |= !sim.contacts().is_empty();
    }
    assert!(bounced);
    // The energy.csv row carries every term, and its total is the ledger's.
    let row = micromorph_dem::energy_csv_row(&sim);
    let cols: Vec<&str> = row.split(',').collect();
    assert_eq!(
        cols.len(),
        micromorph_dem::ENERGY_CSV_HEADER.split(',').count()
    );
    assert_eq!(cols[8].parse::<f64>().unwrap(), sim.energy.total());
    assert!(sim.stats.to_json().contains("\"not_converged\": 0"));
    assert!(
        worst < 1e-3 * drop,
        "energy error {worst:e} J of a drop of {drop:e} J"
    );
}

#[test]
fn settling_bed_keeps_its_energy_account() {
    let mut sim = bed(200, 0.04, config(4e-6, 2e7, 0.3, 0.0), 3);
    sim.step().unwrap();
    let e0 = sim.energy.total();
    let g0 = sim.energy.gravitational;
    for _ in 0..30_000 {
        sim.step().unwrap();
    }
    let drop = g0 - sim.energy.gravitational;
    assert!(drop > 0.0);
    let err = (sim.energy.total() - e0).abs();
    assert!(
        err < 0.01 * drop,
        "energy error {err:e} J of a potential drop {drop:e} J"
    );
    assert!(
        sim.energy.dissipated > 0.5 * drop,
        "most of the drop should be dissipated"
    );
}

#[test]
fn static_bed_rests_on_its_walls_with_its_weight() {
    let mut sim = bed(100, 0.04, config(4e-6, 2e7, 0.3, 0.0), 4);
    run(&mut sim, 40_000);
    // Bring it to rest with background damping (rotation decays at the same rate α, which is
    // what stops grains rolling); at rest the damping force vanishes and the walls must carry
    // everything.
    sim.config.background_damping = 200.0;
    run(&mut sim, 40_000);
    let vmax = sim
        .grains()
        .body
        .iter()
        .map(|b| b.velocity.length())
        .fold(0.0, f64::max);
    // A few grains may still creep (sliding at the damped terminal speed); their damping force
    // α m v is far below 0.1 % of the weight, so the balance below still tests the walls.
    eprintln!("static bed after {} steps: vmax = {vmax:e} m/s", sim.step);
    assert!(
        sim.unbalanced_force_ratio() < 1e-2,
        "unbalanced {}",
        sim.unbalanced_force_ratio()
    );
    let walls: DVec3 = sim
        .contacts()
        .iter()
        .filter(|c| matches!(c.partner, micromorph_dem::Partner::Wall(_)))
        .map(|c| c.force)
        .sum();
    let weight: f64 = sim.grains().body.iter().map(|b| b.mass * 9.81).sum();
    assert!(
        (walls.z / weight - 1.0).abs() < 1e-3,
        "walls carry {} N of {} N",
        walls.z,
        weight
    );
}

/// The unbalanced-force ratio of a step, recomputed from that step's contact records: the sum
/// over grains of |their contact forces + weight| over the sum over grains of their contact
/// forces' magnitudes, where a grain–grain contact acts on both grains and a wall contact on
/// one. A settling bed is far from equilibrium, so both sums are large and the ratio is not
/// near 0 or 1; it must agree to round-off on one thread and on two.
#[test]
fn the_unbalanced_force_ratio_is_that_of_the_recorded_forces() {
    let mut sim = bed(200, 0.04, config(4e-6, 2e7, 0.3, 0.0), 3);
    run(&mut sim, 12_000);
    sim.set_record_contacts(true);
    for threads in [1, 2] {
        let mut s = sim.clone();
        on_threads(threads, || s.step().unwrap());
        let g = s.config.gravity;
        let (mut net, mut walls) = (vec![DVec3::ZERO; s.grains().len()], 0);
        let mut magnitudes = 0.0;
        for c in s.contacts() {
            net[c.grain as usize] += c.force;
            magnitudes += c.force.length();
            match c.partner {
                micromorph_dem::Partner::Grain(j) => {
                    net[j as usize] -= c.force;
                    magnitudes += c.force.length();
                }
                _ => walls += 1,
            }
        }
        let weighed: f64 = net
            .iter()
            .zip(&s.grains().body)
            .map(|(f, b)| (*f + g * b.mass).length())
            .sum();
        let expected = weighed / magnitudes;
        let got = s.unbalanced_force_ratio();
        assert!(
            walls > 0 && grain_pairs(&s) > 0,
            "{walls} {}",
            grain_pairs(&s)
        );
        assert!(
            (got - expected).abs() <= 1e-9 * expected && expected > 0.05,
            "{threads} threads: {got} against {expected} from the records"
        );
    }
}

#[test]
fn bad_inputs_name_the_offending_value() {
    let err = open_box(DVec3::ZERO, DVec3::new(0.0, 1.0, 1.0), 0)
        .unwrap_err()
        .to_string();
    assert!(err.contains("max > min"), "{err}");
    // A grain behind a wall.
    let mut grains = Grains::default();
    let b = RigidBody::new(
        DVec3::new(0.0, 0.0, -0.01),
        DQuat::IDENTITY,
        1e-5,
        DVec3::ONE * 1e-11,
        BodyFlags::default(),
    );
    grains.push(7, DVec3::splat(1e-3), 0, b);
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    let err = Simulation::new(config(1e-6, 1e8, 0.1, 0.0), grains, vec![floor], vec![], 0)
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("grain 7") && err.contains("behind walls[0]"),
        "{err}"
    );
    // Deep initial overlap.
    let mut grains = Grains::default();
    for (id, x) in [(1, 0.0), (2, 1.0e-3)] {
        grains.push(
            id,
            DVec3::splat(1e-3),
            0,
            RigidBody::new(
                DVec3::new(x, 0.0, 0.01),
                DQuat::IDENTITY,
                1e-5,
                DVec3::ONE * 1e-11,
                BodyFlags::default(),
            ),
        );
    }
    let err = Simulation::new(
        config(1e-6, 1e8, 0.1, 0.0),
        grains.clone(),
        vec![],
        vec![],
        0,
    )
    .unwrap_err()
    .to_string();
    assert!(
        err.contains("grains 1 and 2") && err.contains("max_overlap_ratio"),
        "{err}"
    );
    // Δt beyond the stability bound, and a bed that does not fit.
    let err = check_time_step(&config(1e-3, 2.9e10, 0.3, 0.0), &grains, 1.0, false)
        .unwrap_err()
        .to_string();
    assert!(err.contains("exceeds the stability bound"), "{err}");
    let ok = check_time_step(&config(5e-6, 2.9e10, 0.05, 0.0), &grains, 0.1, false).unwrap();
    assert!(ok.stable > 5e-6 && ok.rayleigh < 5e-6);
    let spec = BedSpec {
        count: 10_000,
        min: DVec3::ZERO,
        max: DVec3::splat(0.02),
        gradation: project_gradation(),
        material: 0,
        density: 2650.0,
        jitter: 0.5,
    };
    let err = lattice_bed(&spec, &mut Rng::new(1))
        .unwrap_err()
        .to_string();
    assert!(
        err.contains("bed.count = 10000") && err.contains("holds at most"),
        "{err}"
    );
    let err = config(0.0, 1e8, 0.1, 0.0)
        .validate()
        .unwrap_err()
        .to_string();
    assert!(err.contains("dt = 0e0"), "{err}");
}

#[test]
fn watchdog_stops_an_explosion_with_a_diagnosis() {
    // Two grains thrown at each other far too fast for the step: stopped, not NaN.
    let mut grains = Grains::default();
    for (id, x, v) in [(1u64, -1.2e-3, 50.0), (2, 1.2e-3, -50.0)] {
        let mut b = RigidBody::new(
            DVec3::new(x, 0.0, 0.01),
            DQuat::IDENTITY,
            1e-5,
            DVec3::ONE * 1e-11,
            BodyFlags {
                rotation: true,
                gravity: false,
            },
        );
        b.velocity = DVec3::X * v;
        grains.push(id, DVec3::splat(1e-3), 0, b);
    }
    let mut cfg = config(2e-6, 2.9e10, 0.0, 0.0);
    cfg.max_overlap_ratio = 0.1;
    let mut sim = Simulation::new(cfg, grains, vec![], vec![], 0).unwrap();
    let mut err = None;
    for _ in 0..1000 {
        if let Err(e) = sim.step() {
            err = Some(e);
            break;
        }
    }
    let msg = err.expect("the watchdog must fire").to_string();
    assert!(
        msg.contains("grains 1 and 2") && msg.contains("overlap"),
        "{msg}"
    );
    assert!(sim.grains().body.iter().all(|b| b.position.is_finite()));
    // The stopped state checkpoints and reads back (for inspection or a resume at a smaller Δt).
    let bytes = sim.checkpoint_bytes();
    let back = Simulation::from_checkpoint(sim.config.clone(), &bytes).unwrap();
    assert!(back.checkpoint_bytes() == bytes);
}

#[test]
fn a_non_finite_pose_stops_the_step_naming_the_grain() {
    // State corrupted from outside (a user's edit, a bad restart): the step refuses it before
    // any force is computed, names the lowest bad grain, and leaves the rest untouched.
    let mut sim = bed(50, 0.02, config(1e-6, 1e8, 0.3, 0.0), 3);
    run(&mut sim, 5);
    let before = sim.grains().clone();
    let (k, later) = (17, 31);
    sim.grains_mut().body[k].position.y = f64::NAN;
    sim.grains_mut().body[later].orientation = DQuat::from_xyzw(0.0, 0.0, 0.0, 0.0);
    let msg = sim
        .step()
        .expect_err("a NaN centre must stop the step")
        .to_string();
    let id = sim.grains().id[k];
    assert!(msg.contains(&format!("grain {id}:")), "{msg}");
    assert!(msg.contains("center"), "{msg}");
    assert_eq!(sim.step, 5);
    for g in (0..50).filter(|&g| g != k && g != later) {
        assert_eq!(sim.grains().body[g], before.body[g]);
    }
    // With the centre repaired, the zero quaternion of the later grain is the one named.
    sim.grains_mut().body[k].position = before.body[k].position;
    let msg = sim
        .step()
        .expect_err("a zero quaternion must stop the step")
        .to_string();
    let id = sim.grains().id[later];
    assert!(msg.contains(&format!("grain {id}:")), "{msg}");
}

#[test]
fn a_non_finite_force_stops_the_step_before_anything_moves() {
    // A finite pose with a non-finite velocity (a corrupted restart): the dashpots of its
    // contacts turn it into non-finite forces on it and its partners. The step stops before
    // integrating any grain, and names the lowest grain whose load is not finite, the same for
    // any thread count (each thread checks its own block of grains).
    let stop = |threads: usize| {
        on_threads(threads, || {
            let mut sim = bed(300, 0.04, config(4e-6, 5e7, 0.3, 0.0), 5);
            throw(&mut sim, 2);
            run(&mut sim, 1000);
            // The highest-index grain with a grain partner: some lower grain shares its NaN.
            let k = sim
                .contacts()
                .iter()
                .filter_map(|c| match c.partner {
                    micromorph_dem::Partner::Grain(j) => Some(j as usize),
                    _ => None,
                })
                .max()
                .expect("grain pairs in contact");
            sim.grains_mut().body[k].velocity.x = f64::NAN;
            // (Compared as printed: the NaN is not equal to itself.)
            let before = format!("{:?}", sim.grains());
            let msg = sim
                .step()
                .expect_err("a NaN force must stop the step")
                .to_string();
            assert!(
                format!("{:?}", sim.grains()) == before,
                "grains moved in the stopped step"
            );
            (msg, sim.grains().id[k])
        })
    };
    let (msg, id) = stop(1);
    assert!(msg.contains("non-finite force"), "{msg}");
    assert!(
        !msg.contains(&format!("grain {id}:")),
        "not the lowest grain: {msg}"
    );
    assert_eq!(stop(2).0, msg);
}

#[test]
fn grains_added_after_construction_are_refused() {
    // The contact state is laid out per grain at construction: a grain pushed through the
    // public store afterwards would be paired with another grain's histories.
    let mut sim = bed(20, 0.02, config(1e-6, 1e8, 0.3, 0.0), 4);
    run(&mut sim, 2);
    let b = sim.grains().body[0];
    let a = sim.grains().semi_axes[0];
    sim.grains_mut().push(999, a, 0, b);
    let msg = sim
        .step()
        .expect_err("a grown store must be refused")
        .to_string();
    assert!(
        msg.contains("21 ids") && msg.contains("Simulation::new"),
        "{msg}"
    );
}

/// Two ellipsoids (semi-axes 2, 1.6, 1.2 mm) end to end along x, 3 skins apart (no candidate
/// pair), after 3 steps without gravity.
fn two_grains_three_skins_apart() -> Simulation {
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let mut grains = Grains::default();
    for (id, x) in [(0, 0.0), (1, 4e-3 + 6e-4)] {
        let e = Ellipsoid::new(DVec3::new(x, 0.0, 0.0), DQuat::IDENTITY, axes).unwrap();
        grains.push(id, axes, 0, quartz_at_rest(&e));
    }
    let mut sim = Simulation::new(two_grains_config(), grains, vec![], vec![], 1).unwrap();
    run(&mut sim, 3);
    assert!(sim.contacts().is_empty());
    sim
}

/// The engine settings of [`two_grains_three_skins_apart`]: no gravity, no damping.
fn two_grains_config() -> EngineConfig {
    let mut cfg = config(1e-6, 1e8, 0.0, 0.0);
    cfg.gravity = DVec3::ZERO;
    cfg
}

/// The next step finds the one contact of depth `overlap` (m) between the two grains of
/// [`two_grains_three_skins_apart`], and pushes them apart.
fn assert_tips_overlap(sim: &mut Simulation, overlap: f64) {
    sim.step().unwrap();
    let contacts = sim.contacts();
    assert_eq!(
        contacts.len(),
        1,
        "the changed grain's contact was not seen"
    );
    // Two ellipsoids end to end along their major axes: the depth is the overlap of the tips.
    assert!(
        (contacts[0].depth - overlap).abs() < 1e-12,
        "depth {} m, expected {overlap} m",
        contacts[0].depth
    );
    assert!(sim.grains().body[1].velocity.x > 0.0, "no push apart");
}

/// Grows grain 1 of [`two_grains_three_skins_apart`] in place along its major axis by the
/// 0.6 mm gap and 1 µm, through `grains_mut`; returns that overlap (m).
fn grow_into_contact(sim: &mut Simulation) -> f64 {
    let overlap = 1e-6;
    sim.grains_mut().semi_axes[1].x += 6e-4 + overlap;
    overlap
}

#[test]
fn a_change_through_grains_mut_is_seen_by_the_next_step() {
    // Each step prepares the next one's shapes and motions while it integrates; a grain moved
    // between steps must drop them. Grain 1 is moved to overlap grain 0 by 1 µm along x.
    let mut sim = two_grains_three_skins_apart();
    let overlap = 1e-6;
    sim.grains_mut().body[1].position.x = 4e-3 - overlap;
    assert_tips_overlap(&mut sim, overlap);
}

#[test]
fn a_grain_grown_through_grains_mut_gets_its_new_pairs() {
    // Grain 1 stays where it is, but its major semi-axis grows by the gap and 1 µm: the pair
    // list, built for the old bounding radius, holds no pair for it, and the displacement
    // check sees no motion. The grown radius must force a new list.
    let mut sim = two_grains_three_skins_apart();
    let overlap = grow_into_contact(&mut sim);
    assert_tips_overlap(&mut sim, overlap);
}

#[test]
fn a_grain_grown_before_a_checkpoint_gets_its_new_pairs_after_the_resume() {
    // The same growth, checkpointed before the next step: the checkpoint keeps the radii the
    // pair list was built for, so the resumed run also sees that the grain outgrew its list,
    // builds a new one and finds the contact, and then goes on like the original to the bit.
    let mut sim = two_grains_three_skins_apart();
    let overlap = grow_into_contact(&mut sim);
    let bytes = sim.checkpoint_bytes();
    let mut resumed = Simulation::from_checkpoint(two_grains_config(), &bytes).unwrap();
    assert_tips_overlap(&mut resumed, overlap);
    assert_tips_overlap(&mut sim, overlap);
    run(&mut sim, 20);
    run(&mut resumed, 20);
    assert!(resumed.checkpoint_bytes() == sim.checkpoint_bytes());
}

#[test]
fn friction_per_material_pair_overrides_the_defaults() {
    // A grain sliding on the floor: decelerates with the default wall friction, keeps its
    // speed when the (grain material, wall material) pair is made frictionless.
    let run_slide = |override_mu: Option<f64>| {
        let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
        let e = Ellipsoid::new(DVec3::new(0.0, 0.0, 1.2e-3 - 1e-6), DQuat::IDENTITY, axes).unwrap();
        let mut b = RigidBody::new(
            e.center(),
            e.orientation(),
            e.mass(2650.0),
            e.principal_inertia(2650.0),
            BodyFlags {
                rotation: false,
                gravity: true,
            },
        );
        b.velocity = DVec3::new(0.01, 0.0, 0.0);
        let mut grains = Grains::default();
        grains.push(0, axes, 0, b);
        let mut cfg = config(1e-6, 1e8, 0.3, 0.0);
        cfg.materials
            .push(Material::new(f64::INFINITY, 0.25, 2650.0).unwrap());
        if let Some(mu) = override_mu {
            cfg.pair_friction = vec![((1, 0), mu)];
        }
        let floor = Wall {
            plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
            material: 1,
        };
        let mut sim = Simulation::new(cfg, grains, vec![floor], vec![], 0).unwrap();
        run(&mut sim, 2000);
        sim.grains().body[0].velocity.x
    };
    assert!(
        run_slide(None) < 0.0095,
        "default μ = 0.5 must slow the grain"
    );
    assert!(
        (run_slide(Some(0.0)) - 0.01).abs() < 1e-9,
        "a frictionless pair keeps the speed"
    );
    let mut bad = config(1e-6, 1e8, 0.3, 0.0);
    bad.pair_friction = vec![((0, 3), 0.2)];
    assert!(
        bad.validate()
            .unwrap_err()
            .to_string()
            .contains("pair_friction[0]")
    );
}

#[test]
fn reordering_by_cell_keeps_ids_and_physics() {
    // The same deposition, its grains stored in reverse lattice order, with and without
    // reordering: same ids, same places up to the round-off of a different summation order.
    let spec = BedSpec {
        count: 300,
        min: DVec3::ZERO,
        max: DVec3::new(0.04, 0.04, 1.0),
        gradation: project_gradation(),
        material: 0,
        density: 2650.0,
        jitter: 0.5,
    };
    let g = lattice_bed(&spec, &mut Rng::new(8)).unwrap();
    let mut reversed = Grains::default();
    for k in (0..g.len()).rev() {
        reversed.push(g.id[k], g.semi_axes[k], g.material[k], g.body[k]);
    }
    let walls = || open_box(DVec3::ZERO, DVec3::new(0.04, 0.04, 1.0), 0).unwrap();
    let mut plain = Simulation::new(
        config(4e-6, 5e7, 0.3, 0.0),
        reversed.clone(),
        walls(),
        vec![],
        8,
    )
    .unwrap();
    let mut cfg = config(4e-6, 5e7, 0.3, 0.0);
    cfg.reorder_every = 1;
    let mut sorted = Simulation::new(cfg, reversed, walls(), vec![], 8).unwrap();
    run(&mut plain, 4000);
    run(&mut sorted, 4000);
    assert!(sorted.rebuilds() > 1);
    assert_ne!(plain.grains().id, sorted.grains().id, "the order changed");
    for (k, id) in sorted.grains().id.iter().enumerate() {
        let j = plain.grains().id.iter().position(|x| x == id).unwrap();
        let d = (sorted.grains().body[k].position - plain.grains().body[j].position).length();
        assert!(d < 1e-6, "grain {id} moved {d:e} m apart");
    }
    assert_eq!(plain.contacts().len(), sorted.contacts().len());
}
