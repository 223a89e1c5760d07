//! Whole-engine throughput: particle-steps per second per core on dense beds.
//!
//! `cargo run --release -p benches --bin throughput -- [--scene spheres|sphere-bed|ellipsoids]
//! [--n N] [--threads T] [--steps S] [--repeats R] [--settled] [--records]` (or `cargo xtask
//! bench`). `sphere-bed` is the spheres' bed stepped by the lean sphere engine
//! ([`SphereBed`]) instead of the general one.
//! `--repeats R` times every scene R times, in R rounds over all scenes (so that a burst of
//! outside load on a shared machine hits one round, not one scene; every second round in
//! reverse order), and reports the median round with the spread of all of them.
//! `--tolerance RAD` sets the contact solver's angle tolerance of the timed steps (default: the
//! engine's 1e-6 rad, `SolverOptions::dem`; the beds are built and cached at the default either
//! way; docs/accuracy.md). `--settled` times
//! a deposited bed instead of the lattice (built once, cached under `target/beds/`). Contact
//! records are written on one step in 100, as by a run that samples every 100 steps;
//! `--records` writes them on every step (the peer bed too). Each scene is a dense, axis-aligned
//! lattice of touching grains in an open box under gravity — every grain has its face neighbours
//! in contact, so the cost per particle-step is the contact kernel plus the per-particle work, as
//! in a settled bed. It ends with one line per scene:
//! `bench scene=<name> n=<N> threads=<T> particle_steps_per_s=<x> …`, followed by the contacts
//! and candidate pairs per grain, the share of each phase of the step (`phase_<name>=`, from
//! [`Simulation::phase_times`]) and the narrow phase's wall time per candidate pair (ns, the
//! law included). `--peer-bed FILE [--engine general|spheres]` times the peer benchmark's settled
//! sphere bed instead, in the general engine or the sphere bed (see `cargo xtask bench --peer`).
//! The sphere bed keeps no contact records: `--records` is refused with it. A markdown table of
//! all scenes (docs/performance.md) follows,
//! then the two ratios the engine issue asks for, from the medians: the cost per particle-step
//! of the largest bed over the smallest (`scaling scene=… threads=… cost_ratio=…`), and the
//! rate on 2 threads over 1 (`speedup scene=… n=… ratio=…`).

use std::time::Instant;

use glam::{DQuat, DVec3};
use micromorph_contact::{Law, Material};
use micromorph_dem::{EngineConfig, Grains, PhaseTimes, Simulation, SphereBed, Wall, open_box};
use micromorph_geometry::{Ellipsoid, SolverOptions};
use micromorph_integrator::{BodyFlags, RigidBody};

/// Adds grain `id` of shape `e` at rest, material 0, quartz density (2650 kg/m³).
fn push_quartz(grains: &mut Grains, id: u64, e: Ellipsoid) {
    let body = RigidBody::new(
        e.center(),
        e.orientation(),
        e.mass(2650.0),
        e.principal_inertia(2650.0),
        BodyFlags::default(),
    );
    grains.push(id, e.semi_axes(), 0, body);
}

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
        push_quartz(
            &mut grains,
            k as u64,
            Ellipsoid::new(x, DQuat::IDENTITY, axes).unwrap(),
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
        solver: SolverOptions::dem(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    };
    Simulation::new(config, grains, walls, vec![], 1).unwrap()
}

/// A deposited bed: `n` grains rained from a lattice into a square open box and settled under
/// gravity at a softened modulus (E = 1e7 Pa, for ellipsoids above 10k grains 1e7·(N/10⁴)^⅓ Pa;
/// Δt = 1e-5 s; the cost per step does not depend on the modulus, only the step does), and
/// timed at those settings. Cached as a checkpoint under `target/beds/` for reuse.
fn settled(ellipsoids: bool, n: usize) -> Simulation {
    use micromorph_dem::{BedSpec, Gradation, lattice_bed, rng::Rng, settle_observed};
    let gradation = if ellipsoids {
        Gradation {
            semi_axis: vec![2.5e-3, 2.3e-3, 2.0e-3, 1.5e-3, 1.0e-3],
            fraction: vec![0.05, 0.20, 0.38, 0.27, 0.10],
            ratio_b: 0.8,
            ratio_c: 0.6,
        }
    } else {
        // The peer benchmark's spheres: 16 radii 1.0…2.5 mm in equal numbers.
        Gradation {
            semi_axis: (0..16).map(|k| 1.0e-3 + 0.1e-3 * k as f64).collect(),
            fraction: vec![1.0; 16],
            ratio_b: 1.0,
            ratio_c: 1.0,
        }
    };
    // Box side for a bed about as tall as it is wide (the peer's 61 mm for 5000 spheres).
    let side = 0.061 * (n as f64 / 5000.0).cbrt();
    let mut config = scene(ellipsoids, 8).config;
    // Ellipsoids above 10k grains are stiffened as N^⅓: the fall height of the rain grows as
    // N^⅓ and the impact overlap as (v²/E)^⅖, measured against the minor semi-axis (0.6 a); at
    // 1e7 Pa the 50k ellipsoid rain stopped at an overlap of 0.302 ℓ (limit 0.3).
    let young = if ellipsoids {
        1e7 * (n as f64 / 10_000.0).cbrt().max(1.0)
    } else {
        1e7
    };
    config.materials = vec![Material::new(young, 0.25, 2650.0).unwrap()];
    config.dt = 1e-5;
    config.damping_ratio = 0.3;
    config.reorder_every = 10;
    let kind = if ellipsoids { "ellipsoids" } else { "spheres" };
    let path = std::path::PathBuf::from(format!("target/beds/{kind}_{n}.ckpt"));
    match Simulation::read_checkpoint(config.clone(), &path) {
        Ok(sim) => return sim,
        // Depositing takes minutes to an hour: say why the cached bed is not used.
        Err(e) if path.exists() => eprintln!(
            "throughput: the cached bed {} is not used ({e}); depositing it again",
            path.display()
        ),
        Err(_) => eprintln!(
            "throughput: no cached bed at {}; depositing it (once)",
            path.display()
        ),
    }
    let top = DVec3::new(side, side, 10.0);
    let spec = BedSpec {
        count: n,
        min: DVec3::ZERO,
        max: top,
        gradation,
        material: 0,
        density: 2650.0,
        jitter: 0.5,
    };
    let grains = lattice_bed(&spec, &mut Rng::new(7)).unwrap();
    let walls = open_box(DVec3::ZERO, top, 0).unwrap();
    let mut sim = Simulation::new(config, grains, walls, vec![], 7).unwrap();
    // Minutes to an hour: a line every 5000 steps says how far it is.
    let (max_steps, start) = (80_000, Instant::now());
    let progress = |s: &mut Simulation| {
        if s.step.is_multiple_of(5000) {
            eprintln!(
                "  depositing {n} {kind}: step {}/{max_steps} (t = {:.3} s), {:.0} s so far",
                s.step,
                s.time,
                start.elapsed().as_secs_f64()
            );
        }
        true
    };
    let report = settle_observed(&mut sim, max_steps, 1e-9, 0.05, progress).unwrap_or_else(|e| {
        eprintln!("throughput: depositing the {n}-grain {kind} bed failed: {e}");
        std::process::exit(1);
    });
    eprintln!("  deposited {n} {kind}: {report:?}");
    std::fs::create_dir_all("target/beds").unwrap();
    sim.write_checkpoint(&path).unwrap();
    sim
}

/// The peer benchmark's settled bed (research/peer-bench.md), read from LIGGGHTS's text export
/// (`beds/bed_N<N>.txt`: a dump with `id x y z radius` per line) and set up as that run is:
/// quartz spheres (E = 29 GPa, ν = 0.25, ρ = 2650 kg/m³), Hertz–Mindlin, μ = 0.5 for grains and
/// walls, restitution 0.9, gravity, the square open box of side L = ⌈1000·(N·V̄/0.6)^⅓⌉/1000 m,
/// Δt = 5e-6 s, skin 0.5 mm. Like the LAMMPS and Yade anchors it starts from rest with no
/// contact history. Returns the setup; [`peer_simulation`] and [`time_sphere_bed`] build on it.
fn peer_bed(path: &str) -> (EngineConfig, Grains, Vec<Wall>) {
    let text = std::fs::read_to_string(path).unwrap_or_else(|e| panic!("--peer-bed {path}: {e}"));
    let mut grains = Grains::default();
    for (k, line) in text.lines().enumerate() {
        let f: Vec<f64> = line
            .split_whitespace()
            .map(|w| w.parse::<f64>())
            .collect::<Result<_, _>>()
            .unwrap_or_default();
        // Header lines ("ITEM: …", the step, the count, the box bounds) are not 5 numbers.
        if f.len() != 5 || line.starts_with("ITEM") {
            continue;
        }
        let (x, r) = (DVec3::new(f[1], f[2], f[3]), f[4]);
        let e = Ellipsoid::sphere(x, r)
            .unwrap_or_else(|err| panic!("{path}, line {}: radius {r} m: {err}", k + 1));
        push_quartz(&mut grains, f[0] as u64, e);
    }
    let n = grains.len();
    assert!(n > 0, "--peer-bed {path}: no `id x y z radius` lines");
    // The peer's box rule (in.bench): mean grain volume 2.712e-8 m³, fill fraction 0.6.
    let side = (1000.0 * (n as f64 * 2.712_241_657_599_188_7e-8 / 0.6).cbrt()).ceil() / 1000.0;
    let walls = open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
    let mut config = scene(false, 8).config;
    config.damping_ratio = micromorph_contact::restitution::damping_ratio_for(0.9);
    config.reorder_every = 10;
    (config, grains, walls)
}

/// The peer bed in the general engine. The export lists grains by id, in insertion order: they
/// are sorted by cell once, as LIGGGHTS sorts its atoms (`atom_modify sort`, on by default), so
/// both codes start with spatial locality. (The sphere bed sorts them itself.)
fn peer_simulation(path: &str) -> Simulation {
    let (config, grains, walls) = peer_bed(path);
    let mut sim = Simulation::new(config, grains, walls, vec![], 1).unwrap();
    sim.reorder_by_cell();
    sim
}

/// The peer bed in the lean sphere engine ([`SphereBed`]): the peer's 200 untimed warm-up
/// steps, then `steps` timed ones; prints its `bench` line.
fn time_sphere_bed(path: &str, steps: usize, threads: usize) {
    let (config, grains, walls) = peer_bed(path);
    let mut bed = SphereBed::new(config, &grains, walls).unwrap();
    let run = timed_sphere_bed(&mut bed, 200, steps);
    let n = bed.len();
    let max_speed = bed.velocities().map(|v| v.length()).fold(0.0, f64::max);
    println!(
        "bench scene=peer-bed engine=spheres n={n} threads={threads} particle_steps_per_s={:.4e} contacts_per_particle={:.2} candidate_pairs_per_particle={:.2} max_speed={max_speed:.3e} rebuilds={}{}",
        run.rate,
        2.0 * run.grain_contacts as f64 / n as f64,
        run.candidates,
        bed.rebuilds(),
        run.phases
    );
}

/// [`timed`] for a [`SphereBed`]: `warmup` untimed steps, then `steps` timed ones. (Its
/// candidate pairs are all solved, and its phases are the pair list, the pairs and the motion
/// with the walls: `broadphase`, `narrow` and `integrate`.)
fn timed_sphere_bed(bed: &mut SphereBed, warmup: usize, steps: usize) -> Timed {
    for _ in 0..warmup {
        bed.step().unwrap();
    }
    let (n, times0) = (bed.len(), bed.phase_times());
    let mut solves = 0;
    let start = Instant::now();
    for _ in 0..steps {
        bed.step().unwrap();
        solves += bed.candidate_pairs();
    }
    let secs = start.elapsed().as_secs_f64();
    let contacts = bed.contacts();
    let (phases, shares, narrow_ns) = phase_fields(
        times0,
        bed.phase_times(),
        solves as f64,
        (contacts * steps).max(1) as f64,
    );
    Timed {
        rate: (n * steps) as f64 / secs,
        candidates: solves as f64 / (steps * n) as f64,
        phases,
        shares,
        narrow_ns,
        grain_contacts: contacts,
    }
}

/// The share of each phase of the step over the timed steps (`before` and `after` bracket them),
/// and the narrow phase's time per candidate pair and per grain–grain contact (ns), as
/// ` phase_<name>=<share>` fields.
fn phase_fields(
    before: PhaseTimes,
    after: PhaseTimes,
    candidate_pairs: f64,
    contacts: f64,
) -> (String, [f64; 6], [f64; 2]) {
    let (b, a) = (before.phases(), after.phases());
    let total = after.total() - before.total();
    let mut out = String::new();
    let mut shares = [0.0; 6];
    for (k, ((name, t0), (_, t1))) in b.iter().zip(a.iter()).enumerate() {
        shares[k] = (t1 - t0) / total;
        out += &format!(" phase_{name}={:.3}", shares[k]);
    }
    let narrow = (after.narrow - before.narrow) * 1e9;
    let ns = [narrow / candidate_pairs, narrow / contacts];
    out += &format!(
        " narrow_ns_per_pair={:.1} narrow_ns_per_contact={:.1}",
        ns[0], ns[1]
    );
    (out, shares, ns)
}

/// What a timed stretch of steps measured.
struct Timed {
    /// Particle-steps per second over all threads.
    rate: f64,
    /// Candidate pairs solved per grain and step.
    candidates: f64,
    /// The ` phase_…=` fields of [`phase_fields`].
    phases: String,
    /// Share of each phase, in [`PhaseTimes::phases`] order.
    shares: [f64; 6],
    /// Narrow-phase wall time per candidate pair and per grain–grain contact (ns).
    narrow_ns: [f64; 2],
    /// Grain–grain contacts of the last step.
    grain_contacts: usize,
}

/// `warmup` untimed steps, then `steps` timed ones with contact records on one step in 100 (as
/// a run sampling every 100 steps) or on every step with `all_records`.
fn timed(sim: &mut Simulation, warmup: usize, steps: usize, all_records: bool) -> Timed {
    for _ in 0..warmup {
        sim.step().unwrap();
    }
    let n = sim.grains().len();
    let solves0 = sim.stats.solves;
    let times0 = sim.phase_times();
    let start = Instant::now();
    for k in 0..steps {
        sim.set_record_contacts(all_records || (k + 1) % 100 == 0 || k + 1 == steps);
        sim.step().unwrap();
    }
    let secs = start.elapsed().as_secs_f64();
    let solves = (sim.stats.solves - solves0) as f64;
    // Grain–grain contacts of the last (recorded) step, taken for every timed step.
    let contacts = sim
        .contacts()
        .iter()
        .filter(|c| matches!(c.partner, micromorph_dem::Partner::Grain(_)))
        .count();
    let (mut phases, shares, narrow_ns) = phase_fields(
        times0,
        sim.phase_times(),
        solves,
        (contacts * steps).max(1) as f64,
    );
    // The candidate pairs the next step skips as too far apart to touch yet.
    phases += &format!(
        " sleeping_pairs_per_particle={:.2}",
        sim.sleeping_pairs() as f64 / n as f64
    );
    Timed {
        rate: (n * steps) as f64 / secs,
        candidates: solves / (steps * n) as f64,
        phases,
        shares,
        narrow_ns,
        grain_contacts: contacts,
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    let get = |key: &str| {
        args.iter()
            .position(|a| a == key)
            .and_then(|i| args.get(i + 1))
            .cloned()
    };
    let usage = "allowed: --scene spheres|sphere-bed|ellipsoids, --n N, --threads T, --steps S, --repeats R, --tolerance RAD, --settled, --records, --peer-bed FILE [--engine general|spheres]";
    let mut k = 1;
    while k < args.len() {
        match args[k].as_str() {
            "--settled" | "--records" => k += 1,
            "--scene" | "--n" | "--threads" | "--steps" | "--repeats" | "--tolerance"
            | "--peer-bed" | "--engine"
                if k + 1 < args.len() =>
            {
                k += 2;
            }
            other => {
                eprintln!("throughput: argument `{other}` not understood ({usage})");
                std::process::exit(2);
            }
        }
    }
    // `sphere-bed`: the spheres' bed stepped by the lean sphere engine (`SphereBed`).
    let scenes: Vec<&str> = match get("--scene").as_deref() {
        Some("spheres") => vec!["spheres"],
        Some("sphere-bed") => vec!["sphere-bed"],
        Some("ellipsoids") => vec!["ellipsoids"],
        None => vec!["spheres", "sphere-bed", "ellipsoids"],
        Some(other) => {
            eprintln!("throughput: --scene {other}: {usage}");
            std::process::exit(2);
        }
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
    let repeats: usize = match get("--repeats").map(|s| s.parse::<usize>()) {
        None => 1,
        Some(Ok(r)) if r > 0 => r,
        Some(_) => {
            eprintln!("throughput: --repeats needs a positive integer ({usage})");
            std::process::exit(2);
        }
    };
    let tolerance: Option<f64> = match get("--tolerance").map(|s| s.parse::<f64>()) {
        None => None,
        Some(Ok(t)) if t > 0.0 && t <= 1e-2 => Some(t),
        Some(_) => {
            eprintln!("throughput: --tolerance needs an angle in (0, 1e-2] rad ({usage})");
            std::process::exit(2);
        }
    };
    let settled_beds = args.iter().any(|a| a == "--settled");
    let all_records = args.iter().any(|a| a == "--records");
    if let Some(path) = get("--peer-bed") {
        let t: usize = get("--threads").map_or(1, |s| s.parse().expect("--threads T"));
        let steps: usize = get("--steps").map_or(2000, |s| s.parse().expect("--steps S"));
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(t)
            .build()
            .unwrap();
        let engine = get("--engine").unwrap_or_else(|| "general".into());
        if engine != "general" && engine != "spheres" {
            eprintln!("throughput: --engine {engine}: {usage}");
            std::process::exit(2);
        }
        if engine == "spheres" && all_records {
            eprintln!(
                "throughput: --records with --engine spheres: the sphere bed keeps no contact records (use --engine general)"
            );
            std::process::exit(2);
        }
        pool.install(|| {
            if engine == "spheres" {
                return time_sphere_bed(&path, steps, t);
            }
            let mut sim = peer_simulation(&path);
            let n = sim.grains().len();
            // The peer's 200 untimed warm-up steps.
            let run = timed(&mut sim, 200, steps, all_records);
            let pairs = run.grain_contacts;
            let max_speed = sim
                .grains()
                .body
                .iter()
                .map(|b| b.velocity.length())
                .fold(0.0f64, f64::max);
            println!(
                "bench scene=peer-bed n={n} threads={t} particle_steps_per_s={:.4e} contacts_per_particle={:.2} candidate_pairs_per_particle={:.2} max_speed={max_speed:.3e}{}",
                run.rate,
                2.0 * pairs as f64 / n as f64,
                run.candidates,
                run.phases
            );
        });
        return;
    }
    // The sphere bed keeps no contact records: asked for alone with --records it is refused,
    // among all scenes it is left out, and either way the run says so.
    let scenes: Vec<&str> = if all_records && scenes.contains(&"sphere-bed") {
        if scenes.len() == 1 {
            eprintln!(
                "throughput: --records with --scene sphere-bed: the sphere bed keeps no contact records"
            );
            std::process::exit(2);
        }
        eprintln!("throughput: --records: the sphere-bed scene is left out (it keeps no records)");
        scenes.into_iter().filter(|s| *s != "sphere-bed").collect()
    } else {
        scenes
    };
    // The table of docs/performance.md, printed at the end.
    let mut table = vec![
        "| scene | N | threads | particle-steps/s | per core | contacts / grain | candidates / grain | narrow ns / pair | narrow ns / contact | shapes | broadphase | narrow | grains | reduce | integrate |".to_string(),
        "|---|---|---|---|---|---|---|---|---|---|---|---|---|---|---|".to_string(),
    ];
    let mut cases: Vec<(&str, usize, usize)> = vec![];
    for name in &scenes {
        for &n in &sizes {
            for &t in &threads {
                cases.push((name, n, t));
            }
        }
    }
    // Rounds over all scenes; every round starts each scene afresh from the same bed. Every
    // second round runs them in reverse order (ABBA), so that neither a drift of the shared
    // machine over a round nor the position in it favours one scene, e.g. 2 threads over 1.
    let mut runs: Vec<Vec<(Timed, f64)>> = cases.iter().map(|_| vec![]).collect();
    for round in 1..=repeats {
        let mut order: Vec<usize> = (0..cases.len()).collect();
        if round % 2 == 0 {
            order.reverse();
        }
        for case in order {
            let (name, n, t) = cases[case];
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(t)
                .build()
                .unwrap();
            // Built (and for --settled deposited) on all cores: the bed is the same bit for
            // bit with any thread count.
            let mut sim = if settled_beds {
                settled(name == "ellipsoids", n)
            } else {
                scene(name == "ellipsoids", n)
            };
            if let Some(t) = tolerance {
                sim.config.solver.angle_tolerance = t;
            }
            let (run, contacts) = pool.install(|| {
                if name == "sphere-bed" {
                    let mut bed =
                        SphereBed::new(sim.config.clone(), sim.grains(), sim.walls.clone())
                            .unwrap();
                    let run = timed_sphere_bed(&mut bed, 20, steps);
                    eprintln!(
                        "  {name} n={n} threads={t} round {round}/{repeats}: {:.4e} particle-steps/s, {} pair-list builds in total",
                        run.rate,
                        bed.rebuilds()
                    );
                    // (Grain and wall contacts, as the general engine's records count them.)
                    let contacts = (bed.contacts() + bed.wall_contacts()) as f64 / n as f64;
                    return (run, contacts);
                }
                let run = timed(&mut sim, 20, steps, all_records);
                eprintln!(
                    "  {name} n={n} threads={t} round {round}/{repeats}: {:.4e} particle-steps/s, {} Verlet builds in total",
                    run.rate,
                    sim.rebuilds()
                );
                (run, sim.contacts().len() as f64 / n as f64)
            });
            runs[case].push((run, contacts));
        }
    }
    // The median round of each scene (the upper one for an even count), with the spread.
    let mut medians = vec![];
    for (&(name, n, t), mut rounds) in cases.iter().zip(runs) {
        rounds.sort_by(|a, b| a.0.rate.total_cmp(&b.0.rate));
        let (slowest, fastest) = (rounds[0].0.rate, rounds[repeats - 1].0.rate);
        let spread = if repeats > 1 {
            format!(" rounds={repeats} min={slowest:.4e} max={fastest:.4e}")
        } else {
            String::new()
        };
        let (run, contacts) = rounds.swap_remove(repeats / 2);
        println!(
            "bench scene={name} n={n} threads={t} particle_steps_per_s={:.4e} per_core={:.4e} contacts_per_particle={contacts:.2} candidate_pairs_per_particle={:.2}{}{spread}",
            run.rate,
            run.rate / t as f64,
            run.candidates,
            run.phases
        );
        let shares: Vec<String> = run.shares.iter().map(|x| format!("{x:.2}")).collect();
        let rate = if repeats > 1 {
            format!("{:.3e} ({slowest:.3e}–{fastest:.3e})", run.rate)
        } else {
            format!("{:.3e}", run.rate)
        };
        table.push(format!(
            "| {name} | {n} | {t} | {rate} | {:.3e} | {contacts:.2} | {:.2} | {:.1} | {:.1} | {} |",
            run.rate / t as f64,
            run.candidates,
            run.narrow_ns[0],
            run.narrow_ns[1],
            shares.join(" | ")
        ));
        medians.push(((name, n, t), run.rate, run.candidates));
    }
    println!();
    for row in table {
        println!("{row}");
    }
    let (bullets, lines) = ratios(&medians);
    println!();
    for line in bullets.iter().chain(&lines) {
        println!("{line}");
    }
}

/// A scene's median: `((scene, N, threads), particle-steps/s, candidate pairs per grain)`.
type Median<'a> = ((&'a str, usize, usize), f64, f64);

/// The scaling and two-thread ratios of the median rates, as markdown bullets and as
/// `scaling …`/`speedup …` lines. The scaling is also given per candidate pair: a small bed has
/// more grains at its walls and so fewer pairs per grain.
fn ratios(medians: &[Median]) -> (Vec<String>, Vec<String>) {
    let find = |name: &str, n: usize, t: usize| {
        medians
            .iter()
            .find(|((s, m, u), _, _)| *s == name && *m == n && *u == t)
            .map(|(_, r, c)| (*r, *c))
    };
    let rate = |name: &str, n: usize, t: usize| find(name, n, t).map(|(r, _)| r);
    let (mut out, mut lines) = (vec![], vec![]);
    let mut names: Vec<&str> = medians.iter().map(|((s, _, _), _, _)| *s).collect();
    names.dedup();
    let mut sizes: Vec<usize> = medians.iter().map(|((_, n, _), _, _)| *n).collect();
    sizes.sort_unstable();
    sizes.dedup();
    let mut threads: Vec<usize> = medians.iter().map(|((_, _, t), _, _)| *t).collect();
    threads.sort_unstable();
    threads.dedup();
    for name in &names {
        if let (Some(&lo), Some(&hi)) = (sizes.first(), sizes.last())
            && lo != hi
        {
            for &t in &threads {
                if let (Some((a, ca)), Some((b, cb))) = (find(name, lo, t), find(name, hi, t)) {
                    // Cost per particle-step is the inverse rate; per pair, the inverse of
                    // rate × pairs per grain.
                    let ratio = a / b;
                    let per_pair = (a * ca) / (b * cb);
                    out.push(format!(
                        "- {name}, {t} thread(s): cost per particle-step at {hi} grains / at {lo}: {ratio:.2} ({:+.0} %); per candidate pair {per_pair:.2} ({:+.0} %)",
                        (ratio - 1.0) * 100.0,
                        (per_pair - 1.0) * 100.0
                    ));
                    lines.push(format!(
                        "scaling scene={name} threads={t} n_small={lo} n_large={hi} cost_ratio={ratio:.3} cost_ratio_per_pair={per_pair:.3}"
                    ));
                }
            }
        }
        for &n in &sizes {
            if let (Some(one), Some(two)) = (rate(name, n, 1), rate(name, n, 2)) {
                out.push(format!(
                    "- {name}, {n} grains: 2 threads / 1 thread: {:.2}×",
                    two / one
                ));
                lines.push(format!(
                    "speedup scene={name} n={n} threads=2 ratio={:.3}",
                    two / one
                ));
            }
        }
    }
    (out, lines)
}

#[cfg(test)]
mod tests {
    use super::ratios;

    #[test]
    fn scaling_is_the_cost_ratio_and_speedup_the_rate_ratio() {
        // Cost per particle-step is 1/rate: 2e6 at 2k and 1.6e6 at 50k is +25 %.
        let medians = [
            (("spheres", 2000, 1), 2.0e6, 2.5),
            (("spheres", 2000, 2), 3.0e6, 2.5),
            (("spheres", 50000, 1), 1.6e6, 3.125),
            (("spheres", 50000, 2), 3.2e6, 3.125),
        ];
        let (bullets, lines) = ratios(&medians);
        assert!(
            lines.contains(
                // Per pair: 1/(2e6 · 2.5) at 2k and 1/(1.6e6 · 3.125) at 50k, the same cost.
                &"scaling scene=spheres threads=1 n_small=2000 n_large=50000 cost_ratio=1.250 cost_ratio_per_pair=1.000"
                    .to_string()
            ),
            "{lines:?}"
        );
        assert!(
            lines.contains(&"speedup scene=spheres n=50000 threads=2 ratio=2.000".to_string()),
            "{lines:?}"
        );
        assert!(
            lines.contains(&"speedup scene=spheres n=2000 threads=2 ratio=1.500".to_string()),
            "{lines:?}"
        );
        assert!(bullets.iter().any(|b| b.contains("+25 %")), "{bullets:?}");
        assert_eq!(bullets.len(), lines.len());
    }
}
