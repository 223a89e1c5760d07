//! `cargo xtask ab BIN… [--rounds R] [--instructions] [-- THROUGHPUT-ARGS…]`: A/B of two or
//! more builds of the `throughput` binary on one scene, for changes whose effect is a few per
//! cent on a shared, noisy machine.
//!
//! Each round runs every binary once, back to back, and the order rotates from round to round,
//! so that each binary takes each place in the round equally often. On this project's shared
//! machine, two variants that gained 6 % and 7 % with the variant always second lost 3 % and
//! 2 % in shuffled order (docs/performance.md, 2026-12-19): the order is a variable to
//! control, like the load. The report is the median rate of each binary, the median of
//! its per-round ratios to the first binary (a drift of the machine between rounds cancels in
//! a ratio of one round), how many rounds it was faster, and the narrow and integration phases
//! in ns per grain and step.
//!
//! `--instructions` counts instead of timing: each binary runs once under valgrind's cachegrind
//! at two step counts, and the difference of the instruction counts over the difference of the
//! particle-steps is the instructions per particle-step of the step itself (setup and bed
//! loading cancel). On one thread the count is the same in every run, so a change of 1 % is
//! seen exactly where timing on a shared machine cannot see 5 %. It measures work, not
//! latency: a cache miss costs no instruction.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, bail};

use crate::peer::line_field;

/// The order of `k` binaries in round `round` (from 0): the identity rotated by `round`.
pub fn rotation(k: usize, round: usize) -> Vec<usize> {
    (0..k).map(|i| (i + round) % k).collect()
}

/// Median of `v` (the mean of the middle two for an even count); `NaN` for an empty `v`.
pub fn median(v: &[f64]) -> f64 {
    let mut v = v.to_vec();
    v.sort_by(f64::total_cmp);
    let n = v.len();
    match n {
        0 => f64::NAN,
        _ if n % 2 == 1 => v[n / 2],
        // An even count: the mean of the middle two, not the upper one (4 repeats are common).
        _ => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// One run's figures, read from its `bench scene=…` line: rate (particle-steps/s) and the
/// narrow and integration phases (ns per grain and step).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Figures {
    pub rate: f64,
    pub narrow_ns: f64,
    pub integrate_ns: f64,
}

/// The figures of the `bench scene=` line of `stdout`.
pub fn figures(stdout: &str) -> anyhow::Result<Figures> {
    let field = |key: &str| line_field(stdout, "bench scene=", key);
    let rate = field("particle_steps_per_s=")?;
    // A phase share over the rate is that phase's time per particle-step.
    let ns = |share: f64| share / rate * 1e9;
    Ok(Figures {
        rate,
        narrow_ns: ns(field("phase_narrow=")?),
        integrate_ns: ns(field("phase_integrate=")?),
    })
}

/// Per binary: its median figures, and against the first binary the median per-round ratio of
/// the rates and the number of rounds it was faster. `runs[b][r]` is binary `b`'s round `r`.
pub fn summary(runs: &[Vec<Figures>]) -> Vec<(Figures, f64, usize)> {
    let base = &runs[0];
    runs.iter()
        .map(|r| {
            let med = |f: fn(&Figures) -> f64| median(&r.iter().map(f).collect::<Vec<_>>());
            let ratios: Vec<f64> = r.iter().zip(base).map(|(a, b)| a.rate / b.rate).collect();
            (
                Figures {
                    rate: med(|f| f.rate),
                    narrow_ns: med(|f| f.narrow_ns),
                    integrate_ns: med(|f| f.integrate_ns),
                },
                median(&ratios),
                ratios.iter().filter(|&&x| x > 1.0).count(),
            )
        })
        .collect()
}

/// The timed steps of the two cachegrind runs of `--instructions`: the counts' difference is
/// the instructions of 40 steps.
pub const COUNTED_STEPS: [usize; 2] = [20, 60];

/// The instruction count of a cachegrind output file (its `summary:` line).
pub fn cachegrind_total(text: &str) -> anyhow::Result<u64> {
    text.lines()
        .find_map(|l| l.strip_prefix("summary:"))
        .context("no `summary:` line in the cachegrind output")?
        .trim()
        .parse()
        .context("the cachegrind summary is not a count")
}

/// The instruction counts of a cachegrind output file per function (`fn=` blocks; a function
/// that appears in several blocks, one per source file, is summed).
pub fn cachegrind_by_function(text: &str) -> std::collections::BTreeMap<String, u64> {
    let mut counts = std::collections::BTreeMap::new();
    let mut function: Option<&str> = None;
    for line in text.lines() {
        if let Some(name) = line.strip_prefix("fn=") {
            function = Some(name.trim());
        } else if let (Some(f), Some(first)) = (function, line.bytes().next())
            && first.is_ascii_digit()
        {
            // `<line> <Ir>`: with `--cache-sim=no` the one event is the instruction count.
            if let Some(ir) = line
                .split_whitespace()
                .nth(1)
                .and_then(|x| x.parse::<u64>().ok())
            {
                *counts.entry(f.to_string()).or_insert(0) += ir;
            }
        }
    }
    counts
}

/// One run of `program args…` from `dir` under cachegrind (instruction counts only):
/// its standard output and the text of its cachegrind file.
pub fn cachegrind(
    program: &Path,
    args: &[String],
    dir: &Path,
    env: &[(&str, &str)],
) -> anyhow::Result<(String, String)> {
    let file = std::env::temp_dir().join(format!(
        "xtask-cg-{}-{}.cg",
        std::process::id(),
        program
            .file_name()
            .and_then(|f| f.to_str())
            .unwrap_or("run")
    ));
    let out = Command::new("valgrind")
        .args(["--tool=cachegrind", "--cache-sim=no"])
        .arg(format!("--cachegrind-out-file={}", file.display()))
        .arg(program)
        .args(args)
        .current_dir(dir)
        .envs(env.iter().copied())
        .output()
        .context("cannot start valgrind (Debian: apt-get install valgrind)")?;
    if !out.status.success() {
        bail!(
            "valgrind {} failed:\n{}",
            program.display(),
            String::from_utf8_lossy(&out.stderr)
        );
    }
    let text =
        std::fs::read_to_string(&file).with_context(|| format!("read {}", file.display()))?;
    std::fs::remove_file(&file).ok();
    Ok((String::from_utf8_lossy(&out.stdout).into_owned(), text))
}

/// Instructions per particle-step from the counts of two runs `COUNTED_STEPS` apart, of
/// `particles` particles: what one step costs, with setup and loading cancelled.
pub fn per_particle_step(counts: [f64; 2], particles: f64) -> f64 {
    let steps = (COUNTED_STEPS[1] - COUNTED_STEPS[0]) as f64;
    (counts[1] - counts[0]) / (particles * steps)
}

/// Instructions per particle-step of one throughput binary: two cachegrind runs,
/// `COUNTED_STEPS` apart.
pub fn instructions_per_particle_step(
    root: &Path,
    binary: &str,
    args: &[String],
) -> anyhow::Result<f64> {
    let mut totals = [0.0; 2];
    let mut grains = 0.0;
    for (total, steps) in totals.iter_mut().zip(COUNTED_STEPS) {
        let mut args = args.to_vec();
        args.extend([
            "--threads".into(),
            "1".into(),
            "--steps".into(),
            steps.to_string(),
        ]);
        let (stdout, text) = cachegrind(Path::new(binary), &args, root, &[])?;
        grains = line_field(&stdout, "bench scene=", "n=")?;
        *total = cachegrind_total(&text)? as f64;
    }
    Ok(per_particle_step(totals, grains))
}

/// Checks the binaries both modes are given.
fn check(binaries: &[String]) -> anyhow::Result<()> {
    if binaries.len() < 2 {
        bail!(
            "ab: give at least two throughput binaries (e.g. copies of target/release/throughput)"
        );
    }
    for b in binaries {
        if !Path::new(b).is_file() {
            bail!("ab: {b} is not a file");
        }
    }
    Ok(())
}

/// Counts every binary's instructions per particle-step (`--instructions`) and prints them with
/// their ratios to the first binary's.
pub fn count(root: &Path, binaries: &[String], args: &[String]) -> anyhow::Result<()> {
    check(binaries)?;
    if let Some(a) = args.iter().find(|a| *a == "--threads" || *a == "--steps") {
        bail!(
            "ab --instructions: {a} is set by the count itself (one thread, {COUNTED_STEPS:?} steps)"
        );
    }
    let counts = binaries
        .iter()
        .map(|b| instructions_per_particle_step(root, b, args))
        .collect::<anyhow::Result<Vec<f64>>>()?;
    println!("\n| binary | instructions per particle-step | ratio to the first |\n|---|---|---|");
    for (b, c) in binaries.iter().zip(&counts) {
        println!("| {b} | {c:.0} | {:.4} |", c / counts[0]);
    }
    Ok(())
}

/// Runs the A/B and prints one line per run and the summary table.
pub fn run(root: &Path, binaries: &[String], rounds: usize, args: &[String]) -> anyhow::Result<()> {
    check(binaries)?;
    if rounds == 0 {
        bail!("--rounds 0: need at least one round");
    }
    let mut runs: Vec<Vec<Figures>> = vec![vec![]; binaries.len()];
    for round in 0..rounds {
        for b in rotation(binaries.len(), round) {
            // From the workspace root: the settled beds are cached under target/beds/.
            let out = Command::new(&binaries[b])
                .args(args)
                .current_dir(root)
                .output()
                .with_context(|| format!("cannot start {}", binaries[b]))?;
            if !out.status.success() {
                bail!(
                    "{} failed:\n{}",
                    binaries[b],
                    String::from_utf8_lossy(&out.stderr)
                );
            }
            let f = figures(&String::from_utf8_lossy(&out.stdout))?;
            println!(
                "ab round={} bin={} particle_steps_per_s={:.4e} narrow_ns={:.0} integrate_ns={:.0}",
                round + 1,
                binaries[b],
                f.rate,
                f.narrow_ns,
                f.integrate_ns
            );
            runs[b].push(f);
        }
    }
    println!(
        "\n| binary | median rate | paired ratio to the first (median) | faster rounds | narrow ns/grain | integrate ns/grain |\n|---|---|---|---|---|---|"
    );
    for (b, (f, ratio, wins)) in binaries.iter().zip(summary(&runs)) {
        println!(
            "| {b} | {:.4e} | {ratio:.3} | {wins}/{rounds} | {:.0} | {:.0} |",
            f.rate, f.narrow_ns, f.integrate_ns
        );
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_an_even_count_is_the_mean_of_the_middle_two() {
        assert_eq!(median(&[3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&[4.0, 1.0, 3.0, 2.0]), 2.5);
        assert!(median(&[]).is_nan());
    }

    /// Over any `k` consecutive rounds every binary takes every place exactly once, and each
    /// round runs every binary once.
    #[test]
    fn the_rotation_puts_every_binary_in_every_place() {
        for k in 2..6 {
            for start in 0..7 {
                let mut seen = vec![vec![0; k]; k];
                for round in start..start + k {
                    let order = rotation(k, round);
                    let mut sorted = order.clone();
                    sorted.sort_unstable();
                    assert_eq!(sorted, (0..k).collect::<Vec<_>>());
                    for (place, &b) in order.iter().enumerate() {
                        seen[b][place] += 1;
                    }
                }
                assert!(seen.iter().flatten().all(|&c| c == 1), "k = {k}: {seen:?}");
            }
        }
    }

    /// The figures come from the named fields, and the phases are share / rate in ns.
    #[test]
    fn figures_are_read_from_the_bench_line() {
        let out = "log line\nbench scene=ellipsoids n=10000 threads=1 particle_steps_per_s=1.0000e6 \
                   per_core=1.0e6 phase_shapes=0.000 phase_narrow=0.700 phase_grains=0.1 \
                   phase_integrate=0.190 narrow_ns_per_pair=12.0\n";
        let f = figures(out).unwrap();
        assert_eq!(f.rate, 1.0e6);
        assert!((f.narrow_ns - 700.0).abs() < 1e-9);
        assert!((f.integrate_ns - 190.0).abs() < 1e-9);
        assert!(figures("no bench here").is_err());
        assert!(figures("bench scene=x particle_steps_per_s=1e6").is_err());
    }

    /// The count is read from the `summary:` line, not from any other number in the file.
    #[test]
    fn the_cachegrind_total_is_the_summary_line() {
        let text = "desc: I1 cache: 32768 B\ncmd: ./throughput --steps 20\nevents: Ir\n\
                    fl=a.rs\nfn=f\n12 7\nsummary: 123456789\n";
        assert_eq!(cachegrind_total(text).unwrap(), 123_456_789);
        assert!(cachegrind_total("events: Ir\n12 7\n").is_err());
    }

    /// Each function's count is the sum of the `<line> <Ir>` lines of its blocks, in any file;
    /// header lines and the summary count for no function.
    #[test]
    fn cachegrind_counts_are_summed_per_function() {
        let text = "events: Ir\nfl=a.cpp\nfn=pair\n10 5\n11 7\nfn=fix\n3 2\n\
                    fl=b.h\nfn=pair\n40 100\nsummary: 114\n";
        let by = cachegrind_by_function(text);
        assert_eq!(by.get("pair"), Some(&112));
        assert_eq!(by.get("fix"), Some(&2));
        assert_eq!(by.len(), 2);
        assert_eq!(by.values().sum::<u64>(), cachegrind_total(text).unwrap());
        // 40 steps of 10 particles apart.
        assert_eq!(per_particle_step([1000.0, 1400.0], 10.0), 1.0);
    }

    /// The paired ratio is the median of the per-round ratios, not the ratio of the medians:
    /// a binary that wins every round by 10 % while the machine halves its speed between
    /// rounds shows 1.1, and its wins are counted.
    #[test]
    fn the_paired_ratio_follows_the_rounds() {
        let f = |rate| Figures {
            rate,
            narrow_ns: 0.0,
            integrate_ns: 0.0,
        };
        let a = vec![f(1.0), f(0.5), f(0.25)];
        let b = vec![f(1.1), f(0.55), f(0.275)];
        let s = summary(&[a, b]);
        assert!((s[1].1 - 1.1).abs() < 1e-12);
        assert_eq!(s[1].2, 3);
        assert_eq!(s[0].1, 1.0);
        assert_eq!(s[0].2, 0);
        assert_eq!(s[1].0.rate, 0.55);
    }
}
