//! The micromorph driver as a library: the scenario config ([`config`]), the run loop with its
//! outputs ([`run`]), the paper-style figure ([`figure`]), and the batch tools behind
//! `micromorph contact` and `micromorph homogenize`. The `micromorph` binary is a thin CLI over
//! these; tests and scripts can call them directly.
//!
//! ```no_run
//! use micromorph::config::Config;
//! use micromorph::run::{RunOptions, run};
//!
//! let config = Config::read("configs/pile-quick.toml".as_ref(), &["bed.count=800".into()])?;
//! let summary = run(&config, &RunOptions { out: "runs/pile".into(), ..Default::default() })?;
//! println!("{} grains, {:.3e} particle-steps/s", summary.grains, summary.particle_steps_per_s);
//! # anyhow::Ok(())
//! ```
#![forbid(unsafe_code)]

pub mod config;
pub mod contact_cmd;
pub mod figure;
pub mod homogenize_cmd;
pub mod run;
