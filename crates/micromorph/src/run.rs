//! `micromorph run | resume | check`: a scenario end to end — the deposited bed (from the bed
//! cache when one matches), the pile or cavity stage, the observers (stress.csv, energy.csv,
//! the scenario log, VTU snapshots, checkpoints, progress), run.json and figure.png.
//!
//! Run folder (DESIGN §7): `config.toml` (resolved, every default written out), `stress.csv`,
//! `energy.csv`, `pile.csv` or `cavity.csv`, `particles.pvd` and `contacts.pvd` with
//! `snapshots/`, `checkpoints/`, `run.json`, `figure.png`.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Instant;

use anyhow::{Context, bail};
use glam::{DVec2, DVec3};
use micromorph_cavity::Cavity;
use micromorph_dem::{
    DemError, FORMAT_VERSION, Simulation, check_time_step, energy_csv_row, lattice_bed,
    surface_height,
};
use micromorph_homogenize::{DomainSpec, Sampler};
use micromorph_pile::Pile;
use micromorph_scenario::Snapshot;
use serde_json::{Value, json};

use crate::config::{Config, Scenario};

mod bed;
mod outputs;
mod progress;
mod state;

use outputs::Outputs;
use progress::Progress;
use state::{read_v3, sampler_state_from_json, sampler_state_json, v3};

/// How to run.
#[derive(Clone, Debug, Default)]
pub struct RunOptions {
    /// Run folder (created).
    pub out: PathBuf,
    /// Worker threads, overriding the config (0 or `None`: the config's).
    pub threads: Option<usize>,
    /// Folder of cached deposited beds (default: `$MICROMORPH_BED_CACHE`, else
    /// `$XDG_CACHE_HOME/micromorph/beds`, else `~/.cache/micromorph/beds`).
    pub bed_cache: Option<PathBuf>,
    /// No progress output.
    pub quiet: bool,
}

/// How a run ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Status {
    /// Ran to the end.
    Finished,
    /// Stopped by Ctrl-C with a checkpoint.
    Interrupted,
}

/// What a run did.
#[derive(Clone, Debug)]
pub struct RunSummary {
    /// Run folder.
    pub out: PathBuf,
    /// How it ended.
    pub status: Status,
    /// Grains.
    pub grains: usize,
    /// Scenario-stage steps taken in this invocation.
    pub steps: u64,
    /// Scenario-stage particle-steps per second over all threads.
    pub particle_steps_per_s: f64,
    /// The last checkpoint written, if any.
    pub checkpoint: Option<PathBuf>,
}

static INTERRUPTED: AtomicBool = AtomicBool::new(false);

/// Installs the Ctrl-C handler once per process: it only raises a flag the step loop checks.
fn install_interrupt_handler() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // Without a handler Ctrl-C still stops the run, just without a checkpoint.
        let _ = ctrlc::set_handler(|| INTERRUPTED.store(true, Ordering::SeqCst));
    });
}

/// Where the scenario stage stands: what a checkpoint needs besides the engine state.
struct Stage {
    /// Engine step at which the stage began.
    step0: u64,
    /// Bed surface height at the start (m).
    surface: f64,
    /// The averaging domain as placed.
    domain: DomainSpec,
    /// Pile body index.
    pile: Option<usize>,
    /// Grains launched (cavity).
    launched: usize,
    /// Ids of the launched grains (cavity), for the cavity log.
    cluster: Vec<u64>,
    /// The cluster to launch after the first step, so the first sample is the bed at rest.
    cavity: Option<Cavity>,
    /// Verlet builds before the stage.
    rebuilds0: u64,
}

fn domain_spec(config: &Config, min: DVec3, max: DVec3) -> anyhow::Result<DomainSpec> {
    let (options, a_xi) = config.domain_switches().resolve("domain")?;
    Ok(DomainSpec {
        name: "domain".into(),
        min,
        max,
        rves: config.domain.rves,
        options,
        a_xi,
        tracked: config.tracked(),
    })
}

/// Sets up the pile or the cavity on the deposited bed.
fn start_stage(
    config: &Config,
    sim: &mut Simulation,
    info: &mut serde_json::Map<String, Value>,
) -> anyhow::Result<Stage> {
    sim.set_config(config.drive_engine())
        .map_err(|e| anyhow::anyhow!("drive: {e}"))?;
    // The stage's clock and energy account start at zero.
    sim.time = 0.0;
    sim.energy.dissipated = 0.0;
    sim.energy.work_by_bodies = 0.0;
    let surface = surface_height(sim.grains());
    let d = &config.domain;
    let size = DVec3::from_array(d.size);
    let (lo, hi) = config.container();
    let (stage, min, max, impact) = match config.scenario() {
        Scenario::Pile => {
            let p = config.pile.as_ref().expect("validated");
            let pile = Pile {
                axis: config.pile_axis(),
                radius: p.radius,
                half_length: p.half_length,
                speed: p.speed,
                gap: p.gap,
            };
            let k = pile
                .place(sim, surface)
                .map_err(|e| anyhow::anyhow!("{e}"))?;
            let (min, max) = pile.averaging_box(
                surface,
                DVec2::new(size.x, size.y),
                size.z,
                d.top_below_surface,
            );
            (
                Stage {
                    step0: sim.step,
                    surface,
                    domain: domain_spec(config, min, max)?,
                    pile: Some(k),
                    launched: 0,
                    cluster: vec![],
                    cavity: None,
                    rebuilds0: sim.rebuilds(),
                },
                min,
                max,
                p.speed,
            )
        }
        Scenario::Cavity => {
            let c = config.cavity.as_ref().expect("validated");
            let cavity = Cavity {
                centre: DVec3::new(0.0, 0.0, surface - c.depth),
                radius: c.radius,
                speed: c.speed,
            };
            let cluster: Vec<u64> = sim
                .grains()
                .body
                .iter()
                .zip(&sim.grains().id)
                .filter(|(b, _)| (b.position - cavity.centre).length() < cavity.radius)
                .map(|(_, id)| *id)
                .collect();
            cavity.validate().map_err(|e| anyhow::anyhow!("{e}"))?;
            if cluster.is_empty() {
                bail!(
                    "cavity.radius = {} m: no grain centre lies within it of the cluster centre {:?} (cavity.depth = {} m under the surface at {surface:.4} m)",
                    c.radius,
                    cavity.centre.to_array(),
                    c.depth
                );
            }
            let (min, max) = cavity.averaging_box(size);
            (
                Stage {
                    step0: sim.step,
                    surface,
                    domain: domain_spec(config, min, max)?,
                    pile: None,
                    launched: cluster.len(),
                    cluster,
                    cavity: Some(cavity),
                    rebuilds0: sim.rebuilds(),
                },
                min,
                max,
                c.speed,
            )
        }
    };
    if min.x < lo.x || min.y < lo.y || max.x > hi.x || max.y > hi.y || min.z < lo.z {
        bail!(
            "domain.size = {:?}, domain.top_below_surface = {}: the averaging box {:?}–{:?} m leaves the container {:?}–{:?} m (bed surface at {surface:.4} m)",
            d.size,
            d.top_below_surface,
            min.to_array(),
            max.to_array(),
            lo.to_array(),
            hi.to_array()
        );
    }
    let check = check_time_step(
        &sim.config,
        sim.grains(),
        impact,
        config.engine.allow_unstable_dt,
    )
    .map_err(|e| anyhow::anyhow!("drive.dt: {e}"))?;
    for w in &check.warnings {
        eprintln!("warning: drive: {w}");
    }
    info.insert(
        "time_step".into(),
        json!({"dt": check.dt, "rayleigh_s": check.rayleigh, "collision_s": check.collision, "stable_s": check.stable, "warnings": check.warnings}),
    );
    Ok(stage)
}

fn scenario_row(sim: &Simulation, stage: &Stage) -> String {
    match stage.pile {
        Some(k) => {
            let f = sim.body_forces()[k];
            let tip = Pile::tip_height(sim, k);
            let n = sim
                .contacts()
                .iter()
                .filter(|c| c.partner == micromorph_dem::Partner::Body(k as u16))
                .count();
            format!(
                "{:e},{:e},{:e},{:e},{:e},{:e},{n}",
                sim.time,
                tip,
                stage.surface - tip,
                f.x,
                f.y,
                f.z
            )
        }
        None => {
            let g = sim.grains();
            let centre = |filter: &dyn Fn(u64) -> bool| {
                let (m, mz) = g
                    .body
                    .iter()
                    .zip(&g.id)
                    .filter(|(_, id)| filter(**id))
                    .fold((0.0, 0.0), |(m, mz), (b, _)| {
                        (m + b.mass, mz + b.mass * b.position.z)
                    });
                mz / m
            };
            let cluster: std::collections::HashSet<u64> = stage.cluster.iter().copied().collect();
            format!(
                "{:e},{:e},{:e},{},{:e}",
                sim.time,
                centre(&|_| true),
                centre(&|id| cluster.contains(&id)),
                sim.contacts().len(),
                sim.energy.kinetic + sim.energy.rotational
            )
        }
    }
}

/// The running scenario stage.
struct Driver<'a> {
    config: &'a Config,
    sim: Simulation,
    stage: Stage,
    sampler: Sampler,
    out: Outputs,
    snapshot_index: usize,
    info: serde_json::Map<String, Value>,
    checkpoint: Option<PathBuf>,
    quiet: bool,
}

impl Driver<'_> {
    fn drive_step(&self) -> u64 {
        self.sim.step - self.stage.step0
    }

    /// Writes a checkpoint at a sample step (the sampler is flushed first, see
    /// [`Sampler::flush`]) with the stage state beside it.
    fn write_checkpoint(&mut self, name: &str) -> anyhow::Result<PathBuf> {
        let flushed = self.sampler.flush();
        self.out.samples(&flushed)?;
        self.out.flush()?;
        let dir = self.out.dir.join("checkpoints");
        std::fs::create_dir_all(&dir)?;
        let path = dir.join(format!("{name}.ckpt"));
        self.sim.write_checkpoint(&path)?;
        let state = self.sampler.state().expect("flushed");
        let last_sample = state.previous.as_ref().map_or(-1.0, |p| p.0);
        let side = json!({
            "checkpoint": path.file_name().map(|f| f.to_string_lossy().to_string()),
            "step0": self.stage.step0,
            "surface": self.stage.surface,
            "domain_min": v3(self.stage.domain.min),
            "domain_max": v3(self.stage.domain.max),
            "pile": self.stage.pile,
            "launched": self.stage.launched,
            "cluster": self.stage.cluster,
            "sampler": sampler_state_json(&state),
            "last_sample_time": last_sample,
            "last_row_time": self.sim.time,
            "snapshot_index": self.snapshot_index,
            "particles_pvd": self.out.particles.entries(),
            "contacts_pvd": self.out.contacts.entries(),
        });
        std::fs::write(
            path.with_extension("json"),
            serde_json::to_string_pretty(&side)? + "\n",
        )?;
        self.checkpoint = Some(path.clone());
        Ok(path)
    }

    fn observe(&mut self, total: u64) -> anyhow::Result<()> {
        let k = self.drive_step();
        let o = &self.config.output;
        // Samples at drive steps 1, 1 + sample_every, …: the force evaluations at t = 0, …
        if (k - 1).is_multiple_of(o.sample_every) {
            let snap = Snapshot::of(&self.sim);
            let done = self
                .sampler
                .push(snap.time, &snap.input(self.sim.config.gravity))
                .map_err(|e| anyhow::anyhow!("homogenization at t = {} s: {e}", snap.time))?;
            self.out.samples(&done)?;
            writeln!(self.out.energy, "{}", energy_csv_row(&self.sim))?;
            writeln!(self.out.log, "{}", scenario_row(&self.sim, &self.stage))?;
        }
        if self.snapshot_due(k, total) {
            self.snapshot_index += 1;
            self.out.snapshot(&self.sim, self.snapshot_index)?;
        }
        if o.checkpoint_every > 0
            && k > 1
            && (k - 1).is_multiple_of(o.checkpoint_every)
            && k < total
        {
            self.write_checkpoint(&format!("step_{k:09}"))?;
        }
        Ok(())
    }

    /// Drive step `k` writes a VTU snapshot.
    fn snapshot_due(&self, k: u64, total: u64) -> bool {
        let every = self.config.output.snapshot_every;
        k == total
            || if every > 0 {
                (k - 1).is_multiple_of(every)
            } else {
                k == 1
            }
    }

    /// Drive step `k` is observed (a sample or a snapshot), so the engine records its contacts.
    fn observed(&self, k: u64, total: u64) -> bool {
        (k - 1).is_multiple_of(self.config.output.sample_every) || self.snapshot_due(k, total)
    }

    /// Steps to the end of the stage, or to Ctrl-C, or to an instability.
    fn run(&mut self) -> anyhow::Result<(Status, u64, f64)> {
        let total = self.config.drive_steps();
        let mut progress = Progress::new("drive", total, self.config.output.log_every, self.quiet);
        let start = Instant::now();
        let first = self.drive_step();
        while self.drive_step() < total {
            if INTERRUPTED.load(Ordering::SeqCst)
                && self.drive_step() > 0
                && (self.drive_step() - 1).is_multiple_of(self.config.output.sample_every)
            {
                progress.finish();
                let path = self.write_checkpoint(&format!("step_{:09}", self.drive_step()))?;
                eprintln!(
                    "interrupted: checkpoint {}; continue with `micromorph resume {}`",
                    path.display(),
                    path.display()
                );
                let steps = self.drive_step() - first;
                return Ok((Status::Interrupted, steps, start.elapsed().as_secs_f64()));
            }
            let next = self.drive_step() + 1;
            self.sim.set_record_contacts(self.observed(next, total));
            if let Err(e) = self.sim.step() {
                progress.finish();
                return Err(self.unstable(e));
            }
            self.observe(total)?;
            if self.drive_step() == 1
                && let Some(c) = self.stage.cavity.take()
            {
                self.stage.launched = c
                    .launch(&mut self.sim)
                    .map_err(|e| anyhow::anyhow!("{e}"))?;
            }
            let k = self.drive_step();
            progress.update(k, self.sim.time, "");
        }
        progress.finish();
        let rest = self.sampler.finish();
        self.out.samples(&rest)?;
        self.out.flush()?;
        Ok((
            Status::Finished,
            self.drive_step() - first,
            start.elapsed().as_secs_f64(),
        ))
    }

    fn unstable(&mut self, e: DemError) -> anyhow::Error {
        let path = self.out.dir.join("checkpoints").join("unstable.ckpt");
        let written = std::fs::create_dir_all(self.out.dir.join("checkpoints"))
            .and_then(|_| self.sim.write_checkpoint(&path));
        let _ = self.out.flush();
        self.info.insert("status".into(), json!("unstable"));
        self.info.insert("diagnosis".into(), json!(e.to_string()));
        let _ = write_run_json(&self.out.dir, &self.info);
        match written {
            Ok(()) => anyhow::anyhow!(
                "run stopped: {e}\nthe last finite state is in {} (readable with micromorph_dem::Simulation::read_checkpoint under the drive settings); outputs up to here are in {}; a smaller drive.dt or a softer material.young usually cures it",
                path.display(),
                self.out.dir.display()
            ),
            Err(w) => anyhow::anyhow!("run stopped: {e} (and the checkpoint failed: {w})"),
        }
    }
}

fn write_run_json(dir: &Path, info: &serde_json::Map<String, Value>) -> anyhow::Result<()> {
    std::fs::write(
        dir.join("run.json"),
        serde_json::to_string_pretty(&Value::Object(info.clone()))? + "\n",
    )?;
    Ok(())
}

fn thread_pool(config: &Config, opts: &RunOptions) -> anyhow::Result<rayon::ThreadPool> {
    let n = match opts.threads {
        Some(n) if n > 0 => n,
        _ => config.threads,
    };
    rayon::ThreadPoolBuilder::new()
        .num_threads(n)
        .build()
        .context("cannot start the worker threads")
}

fn finish(mut d: Driver, status: Status, steps: u64, wall: f64) -> anyhow::Result<RunSummary> {
    let n = d.sim.grains().len();
    let rate = steps as f64 * n as f64 / wall.max(1e-9);
    let threads = rayon::current_num_threads();
    d.info.insert(
        "status".into(),
        json!(match status {
            Status::Finished => "finished",
            Status::Interrupted => "interrupted",
        }),
    );
    d.info.insert(
        "drive".into(),
        json!({
            "steps_this_invocation": steps,
            "steps_total": d.drive_step(),
            "wall_s": wall,
            "particle_steps_per_s": rate,
            "particle_steps_per_s_per_core": rate / threads as f64,
            "threads": threads,
            "rebuilds": d.sim.rebuilds() - d.stage.rebuilds0,
        }),
    );
    let stats: Value = serde_json::from_str(&d.sim.stats.to_json())?;
    d.info.insert("contact_solver".into(), stats);
    d.info.insert(
        "energy".into(),
        json!({
            "kinetic": d.sim.energy.kinetic, "rotational": d.sim.energy.rotational,
            "elastic": d.sim.energy.elastic, "gravitational": d.sim.energy.gravitational,
            "dissipated": d.sim.energy.dissipated, "work_by_bodies": d.sim.energy.work_by_bodies,
        }),
    );
    write_run_json(&d.out.dir, &d.info)?;
    if status == Status::Finished {
        let title = match d.config.scenario() {
            Scenario::Pile => "Pile penetration",
            Scenario::Cavity => "Cavity expansion",
        };
        crate::figure::draw(
            &d.out.dir.join("stress.csv"),
            "domain",
            title,
            &d.out.dir.join("figure.png"),
        )?;
    }
    Ok(RunSummary {
        out: d.out.dir.clone(),
        status,
        grains: n,
        steps,
        particle_steps_per_s: rate,
        checkpoint: d.checkpoint,
    })
}

/// Runs `config` into `opts.out`.
pub fn run(config: &Config, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    install_interrupt_handler();
    let out = opts.out.clone();
    std::fs::create_dir_all(&out).with_context(|| format!("cannot create {}", out.display()))?;
    std::fs::write(out.join("config.toml"), config.to_toml())?;
    let pool = thread_pool(config, opts)?;
    pool.install(|| {
        let mut info = serde_json::Map::new();
        info.insert("micromorph".into(), json!(env!("CARGO_PKG_VERSION")));
        info.insert("checkpoint_format".into(), json!(FORMAT_VERSION));
        info.insert("seed".into(), json!(config.seed));
        info.insert("status".into(), json!("running"));
        let mut sim = bed::deposited_bed(config, opts, &out, &mut info)?;
        info.insert("grains".into(), json!(sim.grains().len()));
        let stage = start_stage(config, &mut sim, &mut info)?;
        info.insert("surface_m".into(), json!(stage.surface));
        info.insert("launched".into(), json!(stage.launched));
        info.insert(
            "domain".into(),
            json!({"min": v3(stage.domain.min), "max": v3(stage.domain.max), "rves": stage.domain.rves, "tracked": stage.domain.tracked}),
        );
        write_run_json(&out, &info)?;
        let outputs = Outputs::create(&out, config.scenario(), &stage.domain)?;
        let sampler = Sampler::new(vec![stage.domain.clone()]).map_err(|e| anyhow::anyhow!("{e}"))?;
        let mut d = Driver {
            config,
            sim,
            stage,
            sampler,
            out: outputs,
            snapshot_index: 0,
            info,
            checkpoint: None,
            quiet: opts.quiet,
        };
        let (status, steps, wall) = d.run()?;
        finish(d, status, steps, wall)
    })
}

/// Continues the run whose checkpoint is `checkpoint` (`RUN/checkpoints/*.ckpt`, with its
/// `.json` beside it and `RUN/config.toml` two levels up); outputs are appended in `RUN`.
pub fn resume(checkpoint: &Path, opts: &RunOptions) -> anyhow::Result<RunSummary> {
    install_interrupt_handler();
    let dir = checkpoint
        .parent()
        .and_then(Path::parent)
        .context("the checkpoint must lie in RUN/checkpoints/")?
        .to_path_buf();
    let config = Config::read(&dir.join("config.toml"), &[])?;
    let side_path = checkpoint.with_extension("json");
    let side: Value = serde_json::from_str(
        &std::fs::read_to_string(&side_path)
            .with_context(|| format!("cannot read {}", side_path.display()))?,
    )
    .with_context(|| format!("{}: invalid JSON", side_path.display()))?;
    let sim = Simulation::read_checkpoint(config.drive_engine(), checkpoint)
        .map_err(|e| anyhow::anyhow!("{}: {e}", checkpoint.display()))?;
    let pool = thread_pool(&config, opts)?;
    pool.install(|| {
        let ctx = |k: &str| format!("{}: {k}", side_path.display());
        let domain = domain_spec(
            &config,
            read_v3(&side["domain_min"]).with_context(|| ctx("domain_min"))?,
            read_v3(&side["domain_max"]).with_context(|| ctx("domain_max"))?,
        )?;
        let stage = Stage {
            step0: side["step0"].as_u64().with_context(|| ctx("step0"))?,
            surface: side["surface"].as_f64().with_context(|| ctx("surface"))?,
            domain: domain.clone(),
            pile: side["pile"].as_u64().map(|k| k as usize),
            launched: side["launched"].as_u64().unwrap_or(0) as usize,
            cluster: serde_json::from_value(side["cluster"].clone()).unwrap_or_default(),
            cavity: None,
            rebuilds0: sim.rebuilds(),
        };
        let state = sampler_state_from_json(&side["sampler"]).with_context(|| ctx("sampler"))?;
        let sampler = Sampler::restore(vec![domain], state).map_err(|e| anyhow::anyhow!("{e}"))?;
        let pvd = |k: &str| -> Vec<(f64, String)> {
            serde_json::from_value(side[k].clone()).unwrap_or_default()
        };
        let outputs = Outputs::reopen(
            &dir,
            config.scenario(),
            side["last_sample_time"].as_f64().unwrap_or(-1.0),
            side["last_row_time"].as_f64().unwrap_or(-1.0),
            pvd("particles_pvd"),
            pvd("contacts_pvd"),
        )?;
        let mut info: serde_json::Map<String, Value> =
            std::fs::read_to_string(dir.join("run.json"))
                .ok()
                .and_then(|t| serde_json::from_str(&t).ok())
                .unwrap_or_default();
        info.insert(
            "resumed_from".into(),
            json!(checkpoint.display().to_string()),
        );
        let mut d = Driver {
            config: &config,
            sim,
            stage,
            sampler,
            out: outputs,
            snapshot_index: side["snapshot_index"].as_u64().unwrap_or(0) as usize,
            info,
            checkpoint: None,
            quiet: opts.quiet,
        };
        let (status, steps, wall) = d.run()?;
        finish(d, status, steps, wall)
    })
}

/// `micromorph check`: validates and prints the derived quantities.
pub fn check(config: &Config) -> anyhow::Result<String> {
    let mut out = String::new();
    use std::fmt::Write as _;
    let (lo, hi) = config.container();
    let spec = micromorph_dem::BedSpec {
        count: config.bed.count,
        min: lo,
        max: hi,
        gradation: config.gradation(),
        material: 0,
        density: config.material.density,
        jitter: config.bed.jitter,
    };
    let grains = lattice_bed(&spec, &mut micromorph_dem::rng::Rng::new(config.seed))
        .map_err(|e| anyhow::anyhow!("{e}"))?;
    let scenario = match config.scenario() {
        Scenario::Pile => "pile penetration",
        Scenario::Cavity => "cavity expansion",
    };
    let _ = writeln!(out, "scenario: {scenario}");
    let _ = writeln!(
        out,
        "grains: {}  (container {} × {} × {} m, expected bed depth {:.4} m at solid fraction 0.6)",
        config.bed.count,
        config.container.width[0],
        config.container.width[1],
        config.container.height,
        config.expected_bed_depth()
    );
    let top = grains.body.iter().map(|b| b.position.z).fold(0.0, f64::max);
    let impact_deposit = (config.bed.start_speed.powi(2) + 2.0 * 9.81 * top).sqrt();
    let impact_drive = match (&config.pile, &config.cavity) {
        (Some(p), _) => p.speed,
        (_, Some(c)) => c.speed,
        _ => 0.0,
    };
    for (name, engine, v) in [
        ("deposit", config.deposit_engine(), impact_deposit),
        ("drive", config.drive_engine(), impact_drive),
    ] {
        let c = check_time_step(&engine, &grains, v, true).map_err(|e| anyhow::anyhow!("{e}"))?;
        let _ = writeln!(
            out,
            "{name}: dt = {:e} s; Rayleigh time {:.3e} s; Hertz collision time at {v:.2} m/s {:.3e} s ({:.1} steps); stability bound {:.3e} s ({})",
            c.dt,
            c.rayleigh,
            c.collision,
            c.collision / c.dt,
            c.stable,
            if c.dt <= c.stable {
                "ok"
            } else {
                "EXCEEDED: the run will refuse"
            }
        );
        for w in c.warnings {
            let _ = writeln!(out, "  warning: {w}");
        }
    }
    let steps_deposit = (config.deposit.max_time / config.deposit.dt).round() as u64;
    let _ = writeln!(
        out,
        "steps: deposit ≤ {steps_deposit}, drive {} ({:.3e} particle-steps)",
        config.drive_steps(),
        config.drive_steps() as f64 * config.bed.count as f64
    );
    // Grains, their step scratch, and about 8 candidate pairs each with history and result.
    let per_grain = size_of::<micromorph_integrator::RigidBody>()
        + 6 * size_of::<micromorph_contact::ContactHistory>()
        + 8 * (size_of::<micromorph_contact::ContactHistory>() + 256)
        + 512;
    let mib = (config.bed.count * per_grain) as f64 / (1024.0 * 1024.0);
    let _ = writeln!(out, "memory: about {mib:.0} MiB");
    Ok(out)
}
