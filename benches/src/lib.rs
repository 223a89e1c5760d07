//! Shared fixtures for the criterion benches (the benches themselves are under `benches/`).
//!
//! Run them with `cargo bench -p benches`; CI runs each once with `cargo bench -p benches -- --test`.
//! `src/bin/throughput.rs` measures whole-engine particle-steps per second (`cargo xtask bench`).

pub use micromorph_testkit as testkit;

pub mod sextic;
