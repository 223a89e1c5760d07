//! `cargo xtask`: project automation (matklad's xtask convention).
//!
//! * `cargo xtask ci` — everything CI checks: formatting, clippy with warnings denied, the
//!   workspace tests, each criterion bench once (`--test`), and the contact-kernel fuzz.
//! * `cargo xtask fuzz-geometry [--pairs N] [--seed S]` — random contact pairs with aspect ratios
//!   up to 20:1: no panic, no NaN; prints non-convergence rates and iteration distributions.
//! * `cargo xtask bench [--scene spheres|ellipsoids] [--n N] [--threads T] [--steps S]` —
//!   whole-engine throughput in release mode (`benches/src/bin/throughput.rs`), one
//!   `bench scene=… n=… threads=… particle_steps_per_s=…` line per scene.
//! * `cargo xtask accuracy` — the contact kernel's tolerance and iteration-cap sweep against the
//!   double-double reference (`benches/src/bin/accuracy.rs`), as a markdown table.

use std::process::Command;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};

mod fuzz_geometry;

#[derive(Parser)]
#[command(about = "micromorph project tasks")]
struct Cli {
    #[command(subcommand)]
    task: Task,
}

#[derive(Subcommand)]
enum Task {
    /// Format check, clippy -D warnings, tests, benches in test mode, geometry fuzz.
    Ci,
    /// Whole-engine throughput (particle-steps per second) on dense beds, release build.
    Bench {
        /// Arguments passed on: --scene spheres|ellipsoids, --n N, --threads T, --steps S.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// Speed against error of the contact kernel (tolerance and iteration-cap sweep).
    Accuracy,
    /// Fuzz the contact kernel and report convergence statistics.
    FuzzGeometry {
        /// Number of random pairs (each solved cold, exact, and warm).
        #[arg(long, default_value_t = 100_000)]
        pairs: usize,
        /// Seed of the pair generator.
        #[arg(long, default_value_t = 2026)]
        seed: u64,
    },
}

fn main() -> anyhow::Result<()> {
    match Cli::parse().task {
        Task::Ci => ci(),
        Task::Accuracy => cargo(&["run", "--release", "-p", "benches", "--bin", "accuracy"]),
        Task::Bench { args } => {
            let mut all = vec![
                "run",
                "--release",
                "-p",
                "benches",
                "--bin",
                "throughput",
                "--",
            ];
            all.extend(args.iter().map(String::as_str));
            cargo(&all)
        }
        Task::FuzzGeometry { pairs, seed } => {
            let report = fuzz_geometry::run(pairs, seed);
            println!("{report}");
            report.check()
        }
    }
}

fn cargo(args: &[&str]) -> anyhow::Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("xtask: cargo {}", args.join(" "));
    let status = Command::new(&cargo)
        .args(args)
        .status()
        .with_context(|| format!("cannot start {cargo}"))?;
    if !status.success() {
        bail!("`cargo {}` failed ({status})", args.join(" "));
    }
    Ok(())
}

fn ci() -> anyhow::Result<()> {
    cargo(&["fmt", "--all", "--", "--check"])?;
    cargo(&[
        "clippy",
        "--workspace",
        "--all-targets",
        "--",
        "-D",
        "warnings",
    ])?;
    cargo(&["test", "--workspace"])?;
    cargo(&["bench", "-p", "benches", "--", "--test"])?;
    let report = fuzz_geometry::run(100_000, 2026);
    println!("{report}");
    report.check()?;
    eprintln!("xtask ci: all checks passed");
    Ok(())
}
