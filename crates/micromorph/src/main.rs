//! `micromorph`: the command-line driver.
//!
//! Subcommands:
//! * `contact --cases IN.json --out OUT.json` — batch ellipsoid contact geometry
//!   (see [`contact_cmd`] for the file formats).
//! * `homogenize --snapshot SNAP.json --domain DOMAIN.toml --out OUT.json [--csv stress.csv]` —
//!   micromorphic stresses of DEM snapshots (see `micromorph::homogenize_cmd`).
//! * `run CONFIG [--out DIR] [--threads N] [--set key.path=value]…` — a scenario end to end.
//! * `check CONFIG [--set …]` — validate and print Δt margins, grain count, memory estimate.
//! * `resume CHECKPOINT [--threads N]` — continue a run from `RUN/checkpoints/*.ckpt`.
//! * `figure RUN [--title T]` — redraw `RUN/figure.png` from `RUN/stress.csv`.

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use micromorph::config::Config;
use micromorph::run::{RunOptions, Status};
use micromorph::{contact_cmd, homogenize_cmd, run};

/// micromorph: ellipsoid DEM and micromorphic homogenization.
#[derive(Parser)]
#[command(version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Contact geometry for a batch of ellipsoid–ellipsoid and ellipsoid–plane cases.
    Contact {
        /// Input JSON: {"cases": [{"id", "kind", "body1", "body2" | "plane"}]}.
        #[arg(long)]
        cases: PathBuf,
        /// Output JSON: {"results": [...]}, one entry per case, in input order.
        #[arg(long)]
        out: PathBuf,
    },
    /// Micromorphic stresses (s, m, σ, σ^Ω) of DEM snapshots over averaging domains.
    Homogenize {
        /// One snapshot or a list of snapshots in time order (JSON).
        #[arg(long)]
        snapshot: PathBuf,
        /// Averaging domains: [[domain]] tables (TOML).
        #[arg(long)]
        domain: PathBuf,
        /// Output JSON: {"samples": [...]}, one per snapshot.
        #[arg(long)]
        out: PathBuf,
        /// Also write the series as stress.csv columns.
        #[arg(long)]
        csv: Option<PathBuf>,
    },
    /// Run a scenario config (configs/*.toml) end to end.
    Run {
        /// The config file.
        config: PathBuf,
        /// Run folder (default: runs/<config name>).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Worker threads (default: the config's `threads`, 0 = one per core).
        #[arg(long)]
        threads: Option<usize>,
        /// Override a key: --set pile.speed=0.5 (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        overrides: Vec<String>,
        /// Folder of cached deposited beds.
        #[arg(long)]
        bed_cache: Option<PathBuf>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
    /// Validate a config and print its derived quantities.
    Check {
        /// The config file.
        config: PathBuf,
        /// Override a key (repeatable).
        #[arg(long = "set", value_name = "KEY.PATH=VALUE")]
        overrides: Vec<String>,
    },
    /// Redraw a run's figure.png from its stress.csv (e.g. after editing the CSV).
    Figure {
        /// The run folder.
        run: PathBuf,
        /// Figure title.
        #[arg(long, default_value = "")]
        title: String,
    },
    /// Continue a run from one of its checkpoints.
    Resume {
        /// RUN/checkpoints/<name>.ckpt
        checkpoint: PathBuf,
        /// Worker threads.
        #[arg(long)]
        threads: Option<usize>,
        /// No progress output.
        #[arg(long)]
        quiet: bool,
    },
}

fn report(summary: &run::RunSummary) {
    match summary.status {
        Status::Finished => eprintln!(
            "finished: {} grains, {} steps, {:.3e} particle-steps/s -> {}",
            summary.grains,
            summary.steps,
            summary.particle_steps_per_s,
            summary.out.display()
        ),
        Status::Interrupted => {
            eprintln!("outputs so far in {}", summary.out.display());
            std::process::exit(130);
        }
    }
}

/// Prints an error as `Error: …` with its causes, and never a backtrace: users of the driver
/// want the message (which names the key, the value and what is allowed), whatever
/// `RUST_BACKTRACE` says. Exit code 1, as before.
fn main() -> std::process::ExitCode {
    match run_cli() {
        Ok(()) => std::process::ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("Error: {e}");
            let mut causes = e.chain().skip(1).peekable();
            if causes.peek().is_some() {
                eprintln!("\nCaused by:");
                for cause in causes {
                    eprintln!("    {cause}");
                }
            }
            std::process::ExitCode::FAILURE
        }
    }
}

fn run_cli() -> anyhow::Result<()> {
    let cli = Cli::parse();
    match cli.command {
        Command::Contact { cases, out } => {
            let summary = contact_cmd::run(&cases, &out)?;
            eprintln!(
                "{} cases: {} answered, {} with input errors -> {}",
                summary.total,
                summary.total - summary.errors,
                summary.errors,
                out.display()
            );
            Ok(())
        }
        Command::Homogenize {
            snapshot,
            domain,
            out,
            csv,
        } => {
            let n = homogenize_cmd::run(&snapshot, &domain, &out, csv.as_deref())?;
            eprintln!("{n} samples -> {}", out.display());
            Ok(())
        }
        Command::Run {
            config,
            out,
            threads,
            overrides,
            bed_cache,
            quiet,
        } => {
            let cfg = Config::read(&config, &overrides)?;
            let out = out.unwrap_or_else(|| {
                let stem = config.file_stem().unwrap_or_default();
                PathBuf::from("runs").join(stem)
            });
            let opts = RunOptions {
                out,
                threads,
                bed_cache,
                quiet,
            };
            report(&run::run(&cfg, &opts)?);
            Ok(())
        }
        Command::Check { config, overrides } => {
            let cfg = Config::read(&config, &overrides)?;
            print!("{}", run::check(&cfg)?);
            println!("{}: valid", config.display());
            Ok(())
        }
        Command::Figure { run, title } => {
            let png = run.join("figure.png");
            micromorph::figure::draw(&run.join("stress.csv"), "domain", &title, &png)?;
            eprintln!("-> {}", png.display());
            Ok(())
        }
        Command::Resume {
            checkpoint,
            threads,
            quiet,
        } => {
            let opts = RunOptions {
                threads,
                quiet,
                ..Default::default()
            };
            report(&run::resume(&checkpoint, &opts)?);
            Ok(())
        }
    }
}
