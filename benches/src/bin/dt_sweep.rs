//! Speed against error of the time step on the cavity quick preset (issue "speed against
//! error", part 2): the cavity stage is run at Δt, Δt/2 and Δt/4 on the same deposited bed
//! (cached in `target/beds/`), and each run is scored by its cost (wall time, particle-steps
//! per second), its energy error (largest drift of the total energy after the launch, relative
//! to the launch energy) and the change of its stress curves against the Δt/4 run (RMS
//! difference of the mean and octahedral stresses of s and σ^Ω at the common sample times,
//! relative to the RMS of the reference curve).
//!
//! `cargo run --release -p benches --bin dt_sweep [-- --duration S]` (or
//! `cargo xtask accuracy --dt`). Prints a markdown table for docs/accuracy.md and draws
//! docs/figures/accuracy-dt.png.

use std::collections::HashMap;
use std::path::Path;

use micromorph::config::Config;
use micromorph::run::{RunOptions, run};

fn read_csv(path: &Path) -> HashMap<String, Vec<f64>> {
    micromorph::figure::read_columns(path).unwrap()
}

struct Score {
    dt: f64,
    wall: f64,
    rate: f64,
    energy_error: f64,
    stress: HashMap<String, Vec<f64>>,
}

fn main() -> anyhow::Result<()> {
    let args: Vec<String> = std::env::args().collect();
    let duration: f64 = args
        .iter()
        .position(|a| a == "--duration")
        .and_then(|i| args.get(i + 1))
        .map_or(0.05, |s| s.parse().expect("--duration S"));
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let base = Config::read(&root.join("configs/cavity-quick.toml"), &[])?;
    let dt0 = base.drive.dt;
    let mut scores = Vec::new();
    for div in [1u64, 2, 4] {
        let dt = dt0 / div as f64;
        let overrides = vec![
            format!("drive.dt={dt:e}"),
            format!("drive.duration={duration}"),
            // Samples at the same times in every run.
            format!("output.sample_every={}", base.output.sample_every * div),
            "output.snapshot_every=0".into(),
            "output.checkpoint_every=0".into(),
        ];
        let cfg = Config::read(&root.join("configs/cavity-quick.toml"), &overrides)?;
        let out = root.join(format!("target/dt-sweep/dt{div}"));
        let start = std::time::Instant::now();
        let summary = run(
            &cfg,
            &RunOptions {
                out: out.clone(),
                threads: None,
                bed_cache: Some(root.join("target/beds")),
                quiet: true,
            },
        )?;
        // The stage alone: a first run also deposits the bed (then cached).
        let wall = summary.grains as f64 * summary.steps as f64 / summary.particle_steps_per_s;
        eprintln!(
            "  (run with set-up: {:.1} s)",
            start.elapsed().as_secs_f64()
        );
        let energy = read_csv(&out.join("energy.csv"));
        let total = &energy["total"];
        // Row 0 is the bed at rest; the cluster is launched after it.
        let launched = total[1] - total[0];
        let drift = total[1..]
            .iter()
            .map(|t| (t - total[1]).abs())
            .fold(0.0, f64::max);
        eprintln!(
            "Δt = {dt:e} s: {wall:.1} s, energy drift {:.2e} of the launch energy",
            drift / launched
        );
        scores.push(Score {
            dt,
            wall,
            rate: summary.particle_steps_per_s,
            energy_error: drift / launched,
            stress: read_csv(&out.join("stress.csv")),
        });
    }
    let reference = &scores.last().expect("three runs").stress;
    println!(
        "| Δt (s) | stage wall time (s) | particle-steps/s | energy drift / launch energy | Δ s mean | Δ s oct | Δ σ^Ω mean | Δ σ^Ω oct |"
    );
    println!("|---|---|---|---|---|---|---|---|");
    let (mut energy_pts, mut oct_pts) = (vec![], vec![]);
    for s in &scores {
        let change = |col: &str| {
            let (a, b) = (&s.stress[col], &reference[col]);
            let n = a.len().min(b.len());
            let (mut d, mut r) = (0.0, 0.0);
            for k in 1..n {
                if a[k].is_finite() && b[k].is_finite() {
                    d += (a[k] - b[k]).powi(2);
                    r += b[k].powi(2);
                }
            }
            (d / r).sqrt()
        };
        energy_pts.push((s.wall, s.energy_error));
        oct_pts.push((s.wall, change("domain.s.oct")));
        println!(
            "| {:.3e} | {:.1} | {:.3e} | {:.2e} | {:.3} | {:.3} | {:.3} | {:.3} |",
            s.dt,
            s.wall,
            s.rate,
            s.energy_error,
            change("domain.s.mean"),
            change("domain.s.oct"),
            change("domain.sigma_omega.mean"),
            change("domain.sigma_omega.oct"),
        );
    }
    let png = root.join("docs/figures/accuracy-dt.png");
    micromorph::figure::cost_error_plot(
        &png,
        "Time step on the cavity quick preset: Δt, Δt/2, Δt/4 (left to right)",
        "wall time of the cavity stage (s)",
        "relative error",
        &[
            micromorph::figure::CostError {
                label: "energy drift / launch energy",
                points: energy_pts,
            },
            micromorph::figure::CostError {
                label: "s octahedral: RMS change against the Δt/4 run",
                points: oct_pts,
            },
        ],
    )?;
    eprintln!("plot: {}", png.display());
    Ok(())
}
