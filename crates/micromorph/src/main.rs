//! `micromorph`: the command-line driver.
//!
//! Subcommands:
//! * `contact --cases IN.json --out OUT.json` — batch ellipsoid contact geometry
//!   (see [`contact_cmd`] for the file formats).
//! * `homogenize --snapshot SNAP.json --domain DOMAIN.toml --out OUT.json [--csv stress.csv]` —
//!   micromorphic stresses of DEM snapshots (see [`homogenize_cmd`]).

use std::path::PathBuf;

use clap::{Parser, Subcommand};

mod contact_cmd;
mod homogenize_cmd;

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
}

fn main() -> anyhow::Result<()> {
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
    }
}
