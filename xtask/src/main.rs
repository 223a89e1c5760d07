//! `cargo xtask`: project automation (matklad's xtask convention).
//!
//! * `cargo xtask ci` — everything CI checks: formatting, clippy with warnings denied, the
//!   workspace tests, each criterion bench once (`--test`), and the contact-kernel fuzz.
//! * `cargo xtask fuzz-geometry [--pairs N] [--seed S]` — random contact pairs with aspect ratios
//!   up to 20:1: no panic, no NaN; prints non-convergence rates and iteration distributions.
//! * `cargo xtask bench [--scene spheres|ellipsoids] [--n N] [--threads T] [--steps S]
//!   [--repeats R] [--tolerance RAD] [--settled] [--no-peer]` — whole-engine throughput in
//!   release mode (`benches/src/bin/throughput.rs`), one `bench scene=… n=… threads=… particle_steps_per_s=…`
//!   line per scene (the median of R rounds), a markdown table, and the scaling and two-thread
//!   ratios of the medians. A complete set (no selection; or `--settled [--n N]`) runs 3 rounds
//!   unless told otherwise and writes its table into docs/performance.md; with liggghts
//!   installed, a complete lattice run ends with the peer comparison below.
//! * `cargo xtask bench --peer [--n 5000|20000|50000] [--steps S] [--repeats R] [--instructions]`
//!   — micromorph and LIGGGHTS on the same settled sphere bed, one core each, interleaved
//!   (`peer.rs`), or with `--instructions` both counted under cachegrind (exact on a loaded
//!   machine); the result goes into docs/performance.md.
//! * `cargo xtask ab BIN BIN… [--rounds R] [--instructions] -- ARGS…` — A/B timing of builds of
//!   the throughput binary on one scene, the order rotating from round to round (`ab.rs`):
//!   median rates, the median per-round ratio to the first binary, phases in ns per grain; or
//!   with `--instructions` their instructions per particle-step under cachegrind (exact).
//! * `cargo xtask accuracy [--dt]` — the contact kernel's tolerance and iteration-cap sweep
//!   against the double-double reference (`benches/src/bin/accuracy.rs`), or the time-step sweep
//!   on the cavity quick preset (`benches/src/bin/dt_sweep.rs`); the tables go into
//!   docs/accuracy.md (sections between `<!-- begin generated: … -->` markers, `docs.rs`).
//! * `cargo xtask run-scenario pile|cavity [--preset quick|paper] [--out DIR] [-- ARGS…]` —
//!   builds the driver in release mode and runs `configs/<scenario>[-quick].toml` into
//!   `runs/<scenario>-<preset>/` (deposited beds cached in `target/beds/`).

use std::process::Command;

use anyhow::{Context, bail};
use clap::{Parser, Subcommand};

mod ab;
mod docs;
mod fuzz_geometry;
mod peer;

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
        /// Arguments passed on: --scene spheres|ellipsoids, --n N, --threads T, --steps S,
        /// --repeats R, --tolerance RAD, --settled, --records, --no-peer; or --peer [--n N]
        /// [--steps S] [--repeats R] [--instructions] for the side-by-side run against LIGGGHTS.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// A/B timing of builds of the throughput binary, in rotating order (`ab.rs`).
    Ab {
        /// Two or more throughput binaries (copies of target/release/throughput); the first is
        /// the base of the ratios.
        #[arg(required = true, num_args = 2..)]
        binaries: Vec<String>,
        /// Rounds; each runs every binary once.
        #[arg(long, default_value_t = 10)]
        rounds: usize,
        /// Count instructions per particle-step under cachegrind instead of timing (one
        /// thread; needs valgrind).
        #[arg(long)]
        instructions: bool,
        /// Arguments for every run, after `--`, e.g. `--settled --scene ellipsoids --n 10000
        /// --threads 1 --steps 300`.
        #[arg(last = true)]
        args: Vec<String>,
    },
    /// Speed against error: the contact kernel's tolerance and iteration-cap sweep, or with
    /// `--dt` the time-step sweep on the cavity quick preset.
    Accuracy {
        /// Run the time-step sweep instead (a few minutes).
        #[arg(long)]
        dt: bool,
    },
    /// Run the pile or cavity scenario end to end (release build).
    RunScenario {
        /// `pile` or `cavity`.
        scenario: String,
        /// `quick` (~2k grains, a few minutes) or `paper` (~9k grains).
        #[arg(long, default_value = "quick")]
        preset: String,
        /// Run folder (default: runs/<scenario>-<preset>).
        #[arg(long)]
        out: Option<String>,
        /// More `micromorph run` arguments, e.g. `--threads 1 --set pile.speed=0.5`.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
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
        Task::Ab {
            binaries,
            instructions: true,
            args,
            ..
        } => ab::count(&workspace_root()?, &binaries, &args),
        Task::Ab {
            binaries,
            rounds,
            args,
            ..
        } => ab::run(&workspace_root()?, &binaries, rounds, &args),
        Task::Accuracy { dt } => {
            let (bin, section) = if dt {
                ("dt_sweep", "accuracy-dt")
            } else {
                ("accuracy", "accuracy-kernel")
            };
            let out = docs::cargo_tee(&["run", "--release", "-p", "benches", "--bin", bin])?;
            let content = format!("Measured {}:\n\n{}", docs::stamp(), docs::markdown_of(&out));
            docs::write_section(
                &workspace_root()?.join("docs/accuracy.md"),
                section,
                &content,
            )
        }
        Task::Bench { args } if args.iter().any(|a| a == "--peer") => {
            let get = |key: &str, default: usize| -> anyhow::Result<usize> {
                match args.iter().position(|a| a == key) {
                    Some(i) => args
                        .get(i + 1)
                        .and_then(|v| v.parse().ok())
                        .with_context(|| format!("{key} needs a positive integer")),
                    None => Ok(default),
                }
            };
            let opts = peer::PeerOptions {
                n: get("--n", 20_000)?,
                steps: get("--steps", 2000)?,
                repeats: get("--repeats", 3)?,
                instructions: args.iter().any(|a| a == "--instructions"),
            };
            // A count takes its own step counts and needs no repeats: say so, not ignore them.
            if opts.instructions
                && let Some(a) = args.iter().find(|a| *a == "--steps" || *a == "--repeats")
            {
                bail!(
                    "bench --peer --instructions: {a} is not used (the count runs {:?} steps, once)",
                    ab::COUNTED_STEPS
                );
            }
            peer::run(&workspace_root()?, &opts)
        }
        Task::Bench { args } => {
            let no_peer = args.iter().any(|a| a == "--no-peer");
            let args: Vec<String> = args.into_iter().filter(|a| a != "--no-peer").collect();
            let settled = args.iter().any(|a| a == "--settled");
            // Only a complete set of scenes replaces the table in the docs: the lattice beds with
            // no selection, or the settled beds of one size.
            let selects = |a: &String| {
                [
                    "--scene",
                    "--threads",
                    "--steps",
                    "--records",
                    "--tolerance",
                ]
                .contains(&a.as_str())
                    || (!settled && a == "--n")
            };
            let complete = !args.iter().any(selects);
            let mut args = args;
            // A complete set goes into the docs: medians of 3 rounds on a shared machine.
            if complete && !args.iter().any(|a| a == "--repeats") {
                args.extend(["--repeats".to_string(), "3".to_string()]);
            }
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
            let out = docs::cargo_tee(&all)?;
            let root = workspace_root()?;
            if complete {
                let value = |key: &str, default: &'static str| {
                    args.iter()
                        .position(|a| a == key)
                        .and_then(|i| args.get(i + 1))
                        .map_or(default, String::as_str)
                        .to_string()
                };
                let content = format!(
                    "Measured {}, {} steps per scene, the median of {} rounds over all scenes \
                     (slowest–fastest round in brackets; `cargo xtask bench {}`):\n\n{}",
                    docs::stamp(),
                    value("--steps", "200"),
                    value("--repeats", "1"),
                    args.join(" "),
                    docs::markdown_of(&out)
                );
                let section = if settled { "bench-settled" } else { "bench" };
                docs::write_section(&root.join("docs/performance.md"), section, &content)?;
            }
            let peer_installed = peer::liggghts_on_path().is_some();
            if peer_installed && complete && !settled && !no_peer {
                eprintln!(
                    "xtask: liggghts is installed: the peer comparison follows (--no-peer skips it)"
                );
                let opts = peer::PeerOptions {
                    n: 20_000,
                    steps: 2000,
                    repeats: 3,
                    instructions: false,
                };
                peer::run(&root, &opts)?;
            } else if !peer_installed {
                println!(
                    "the peer DEM (liggghts) is not installed: `cargo xtask bench --peer` installs it and times both codes on its settled bed"
                );
            }
            Ok(())
        }
        Task::RunScenario {
            scenario,
            preset,
            out,
            args,
        } => run_scenario(&scenario, &preset, out, &args),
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

fn workspace_root() -> anyhow::Result<std::path::PathBuf> {
    Ok(std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .parent()
        .context("xtask lies in the workspace")?
        .to_path_buf())
}

fn run_scenario(
    scenario: &str,
    preset: &str,
    out: Option<String>,
    args: &[String],
) -> anyhow::Result<()> {
    if !["pile", "cavity"].contains(&scenario) {
        bail!("scenario = \"{scenario}\": allowed are pile, cavity");
    }
    let config = match preset {
        "quick" => format!("configs/{scenario}-quick.toml"),
        "paper" => format!("configs/{scenario}.toml"),
        _ => bail!("--preset {preset}: allowed are quick, paper"),
    };
    let root = workspace_root()?;
    let out = out.unwrap_or_else(|| format!("runs/{scenario}-{preset}"));
    std::env::set_current_dir(&root)?;
    let mut all = vec![
        "run",
        "--release",
        "-p",
        "micromorph",
        "--",
        "run",
        &config,
        "--out",
        &out,
        "--bed-cache",
        "target/beds",
    ];
    all.extend(args.iter().map(String::as_str));
    cargo(&all)?;
    let dir = root.join(&out);
    println!("outputs in {}:", dir.display());
    for (f, what) in [
        (
            "figure.png",
            "the paper-style figure (mean and octahedral shear stress)",
        ),
        (
            "stress.csv",
            "stress histories, every measure and component",
        ),
        ("energy.csv", "energy account"),
        (
            if scenario == "pile" {
                "pile.csv"
            } else {
                "cavity.csv"
            },
            "scenario log",
        ),
        ("particles.pvd", "ParaView: grains (Tensor Glyph) over time"),
        ("contacts.pvd", "ParaView: contact network over time"),
        (
            "run.json",
            "versions, seed, timings, throughput, solver statistics",
        ),
        ("config.toml", "the resolved config"),
    ] {
        println!("  {:<14} {what}", f);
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
