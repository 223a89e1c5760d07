//! `micromorph`: the command-line driver.
//!
//! Subcommands:
//! * `contact --cases IN.json --out OUT.json` — batch ellipsoid contact geometry
//!   (see [`contact_cmd`] for the file formats).

use std::path::PathBuf;

use clap::{Parser, Subcommand};

mod contact_cmd;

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
    }
}
