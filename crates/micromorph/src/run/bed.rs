//! The deposited bed: generation on the lattice, deposition with progress, and the bed cache
//! (keyed by a hash of everything that shapes the bed).

use std::path::{Path, PathBuf};
use std::sync::atomic::Ordering;
use std::time::Instant;

use anyhow::{Context, bail};
use micromorph_dem::{FORMAT_VERSION, Simulation, check_time_step, fnv1a, settle_observed};
use micromorph_scenario::Bed;
use serde_json::{Value, json};

use super::progress::Progress;
use super::{INTERRUPTED, RunOptions};
use crate::config::Config;

fn default_cache() -> PathBuf {
    if let Some(p) = std::env::var_os("MICROMORPH_BED_CACHE") {
        return PathBuf::from(p);
    }
    let base = std::env::var_os("XDG_CACHE_HOME")
        .map(PathBuf::from)
        .or_else(|| std::env::var_os("HOME").map(|h| PathBuf::from(h).join(".cache")))
        .unwrap_or_else(|| PathBuf::from(".cache"));
    base.join("micromorph").join("beds")
}

/// Key of a deposited bed: everything that shapes it.
fn bed_key(c: &Config) -> u64 {
    let text = format!(
        "{:?}|{:?}|{:?}|{}|{:?}|{:?}|{:?}|{}|{:?}|{}",
        c.material,
        c.gradation,
        c.container,
        c.bed.count,
        c.bed.jitter,
        c.bed.start_speed,
        c.deposit,
        c.seed,
        (
            c.engine.skin_ratio,
            c.engine.max_overlap_ratio,
            c.engine.reorder_every,
            c.engine.contact_angle_tolerance
        ),
        FORMAT_VERSION
    );
    fnv1a(text.as_bytes())
}

/// The deposited bed: from the cache when one matches, else deposited now (and cached).
pub(super) fn deposited_bed(
    config: &Config,
    opts: &RunOptions,
    out: &Path,
    info: &mut serde_json::Map<String, Value>,
) -> anyhow::Result<Simulation> {
    let engine = config.deposit_engine();
    let cache_dir = opts.bed_cache.clone().unwrap_or_else(default_cache);
    let cached = cache_dir.join(format!("bed-{:016x}.ckpt", bed_key(config)));
    if config.bed.cache && cached.exists() {
        match Simulation::read_checkpoint(engine.clone(), &cached) {
            Ok(sim) => {
                if !opts.quiet {
                    eprintln!("deposited bed: reusing {}", cached.display());
                }
                info.insert("bed_cache".into(), json!(cached.display().to_string()));
                info.insert("bed_cache_hit".into(), json!(true));
                return Ok(sim);
            }
            Err(e) => eprintln!(
                "warning: ignoring the cached bed {} ({e}); depositing anew",
                cached.display()
            ),
        }
    }
    let (lo, hi) = config.container();
    let bed = Bed {
        count: config.bed.count,
        container_min: lo,
        container_max: hi,
        gradation: config.gradation(),
        jitter: config.bed.jitter,
        start_speed: config.bed.start_speed,
    };
    let mut sim = bed
        .build(engine.clone(), config.seed)
        .map_err(|e| anyhow::anyhow!("bed: {e}"))?;
    let top = sim
        .grains()
        .body
        .iter()
        .map(|b| b.position.z)
        .fold(0.0, f64::max);
    let impact = (config.bed.start_speed.powi(2) + 2.0 * 9.81 * top).sqrt();
    let check = check_time_step(
        &engine,
        sim.grains(),
        impact,
        config.engine.allow_unstable_dt,
    )
    .map_err(|e| anyhow::anyhow!("deposit.dt: {e}"))?;
    for w in &check.warnings {
        eprintln!("warning: deposit: {w}");
    }
    info.insert("deposit_dt_warnings".into(), json!(check.warnings));
    let max_steps = (config.deposit.max_time / config.deposit.dt).round() as u64;
    // Free fall of the top grain to the floor: after it, every grain has landed.
    let v0 = config.bed.start_speed;
    let fall_time = ((v0 * v0 + 2.0 * 9.81 * top).sqrt() - v0) / 9.81;
    let fall_steps = (1.2 * fall_time / config.deposit.dt).ceil() as u64;
    let mut progress = Progress::new("deposit", max_steps, config.output.log_every, opts.quiet);
    let start = Instant::now();
    let mut done = 0;
    let mut landed_at = None;
    // Deposition reads no contact records.
    sim.set_record_contacts(false);
    let result = settle_observed(
        &mut sim,
        max_steps,
        config.deposit.max_kinetic,
        config.deposit.unbalanced,
        |s| {
            done += 1;
            // Spin damping once the top grain has had time to land (implicit, like the
            // background damping: L ← L/(1 + αΔt)).
            if done >= fall_steps && config.deposit.spin_damping > 0.0 {
                landed_at.get_or_insert(done);
                let f = 1.0 / (1.0 + config.deposit.spin_damping * config.deposit.dt);
                for b in &mut s.grains_mut().body {
                    b.angular_momentum_world *= f;
                    b.angular_velocity *= f;
                }
            }
            let n = s.grains().len().max(1) as f64;
            let extra = format!(
                ", mean kinetic {:.1e} J, unbalanced {:.3}",
                (s.energy.kinetic + s.energy.rotational) / n,
                s.unbalanced_force_ratio()
            );
            progress.update(done, s.time, &extra);
            !INTERRUPTED.load(Ordering::SeqCst)
        },
    );
    if INTERRUPTED.load(Ordering::SeqCst) {
        bail!("interrupted during deposition: no bed was cached and there is nothing to resume");
    }
    progress.finish();
    sim.set_record_contacts(true);
    let report = match result {
        Ok(r) => r,
        Err(e) => {
            let path = out.join("checkpoints").join("deposit-unstable.ckpt");
            std::fs::create_dir_all(out.join("checkpoints"))?;
            sim.write_checkpoint(&path)?;
            bail!(
                "deposition stopped: {e}; the last finite state is in {}",
                path.display()
            );
        }
    };
    let wall = start.elapsed().as_secs_f64();
    info.insert(
        "deposit".into(),
        json!({
            "steps": report.steps,
            "spin_damping_from_step": landed_at,
            "settled": report.settled,
            "max_kinetic_J": report.max_kinetic,
            "unbalanced_force_ratio": report.unbalanced,
            "wall_s": wall,
            "particle_steps_per_s": (report.steps as f64 * sim.grains().len() as f64) / wall.max(1e-9),
        }),
    );
    info.insert("bed_cache_hit".into(), json!(false));
    if !report.settled {
        eprintln!(
            "warning: the bed did not come to rest within deposit.max_time = {} s (largest grain kinetic energy {:e} J, unbalanced-force ratio {:.3}); continuing with it",
            config.deposit.max_time, report.max_kinetic, report.unbalanced
        );
    }
    if config.bed.cache {
        std::fs::create_dir_all(&cache_dir)
            .with_context(|| format!("cannot create the bed cache {}", cache_dir.display()))?;
        sim.write_checkpoint(&cached)?;
        info.insert("bed_cache".into(), json!(cached.display().to_string()));
    }
    Ok(sim)
}
