//! `cargo xtask bench --peer`: micromorph and the peer DEM (LIGGGHTS, research/peer-bench.md) on
//! the very same settled sphere bed, one core each, interleaved, with the ratio of the medians.
//!
//! The LIGGGHTS scripts are `benches/peer/liggghts/` (copied from the project's shared bench
//! folder). They run from a copy under `target/peer/`, where they write their beds, logs and
//! results; the first run installs the Debian package `liggghts` if it is missing (root and the
//! Debian registry needed) and prepares the bed (about 7 minutes at 20 000 grains on two
//! cores, about 30 at 50 000). micromorph
//! reads the bed that LIGGGHTS exports as text and starts from it at rest.
//!
//! With `--instructions` both codes are counted under cachegrind instead of timed
//! ([`count_instructions`]): exact on a busy machine, but blind to what an instruction costs.

use std::path::Path;
use std::process::Command;

use anyhow::{Context, bail};

use crate::ab::median;

/// Options of the side-by-side run.
pub struct PeerOptions {
    /// Grain count of the bed: 5000, 20000 (the peer's two beds) or 50000.
    pub n: usize,
    /// Timed steps per run.
    pub steps: usize,
    /// Interleaved repeats of each code.
    pub repeats: usize,
    /// Count instructions under cachegrind instead of timing ([`count_instructions`]).
    pub instructions: bool,
}

fn rate(stdout: &str, prefix: &str) -> anyhow::Result<f64> {
    line_field(stdout, prefix, "particle_steps_per_s=")
}

/// The number after `key` (e.g. `n=`) on the last line of `stdout` that starts with `prefix`.
pub fn line_field(stdout: &str, prefix: &str, key: &str) -> anyhow::Result<f64> {
    let line = stdout
        .lines()
        .rev()
        .find(|l| l.starts_with(prefix))
        .with_context(|| format!("no line starting with `{prefix}` in:\n{stdout}"))?;
    let value = line
        .split_whitespace()
        .find_map(|w| w.strip_prefix(key))
        .with_context(|| format!("no {key} in `{line}`"))?;
    value.parse().with_context(|| format!("{key}{value}"))
}

/// Runs the three codes (micromorph's general engine, its sphere bed, LIGGGHTS) and prints one
/// line per run and the summary
/// `peer scene=spheres n=<N> threads=1 micromorph=<x> sphere_bed=<s> liggghts=<y> ratio=<x/y>
/// paired_ratio=<r> sphere_bed_ratio=<s/y> sphere_bed_paired_ratio=<q>` (the ratios of the
/// medians, and the medians of each repeat's ratios).
pub fn run(root: &Path, opts: &PeerOptions) -> anyhow::Result<()> {
    if ![5000, 20000, 50000].contains(&opts.n) {
        bail!(
            "--n {}: the peer beds are 5000, 20000 and 50000 grains",
            opts.n
        );
    }
    let scripts = root.join("benches/peer/liggghts");
    let work = root.join("target/peer/liggghts");
    std::fs::create_dir_all(&work)?;
    for entry in std::fs::read_dir(&scripts)? {
        let entry = entry?;
        std::fs::copy(entry.path(), work.join(entry.file_name()))
            .with_context(|| format!("copy {}", entry.path().display()))?;
    }
    crate::cargo(&["build", "--release", "-p", "benches", "--bin", "throughput"])?;
    let bed = work.join(format!("beds/bed_N{}.txt", opts.n));
    let liggghts = |prep_only: bool| -> anyhow::Result<String> {
        let out = Command::new("bash")
            .arg(work.join("run.sh"))
            .env("NS", opts.n.to_string())
            .env("RANKS", "1")
            .env("REPEATS", "1")
            .env("NSTEPS", opts.steps.to_string())
            .env("PREP_ONLY", if prep_only { "1" } else { "0" })
            // One LIGGGHTS run may take this long (s): a settling run of the 50k bed exceeds
            // the scripts' default of 480 s. A TMO set by the caller wins.
            .env(
                "TMO",
                std::env::var("TMO")
                    .unwrap_or_else(|_| if prep_only { "3600" } else { "480" }.into()),
            )
            .output()
            .context("cannot start bash")?;
        if !out.status.success() {
            bail!(
                "LIGGGHTS run failed ({}):\n{}",
                out.status,
                String::from_utf8_lossy(&out.stderr)
            );
        }
        Ok(String::from_utf8_lossy(&out.stdout).into_owned())
    };
    if !bed.exists() {
        eprintln!("xtask: preparing the peer bed with LIGGGHTS (installs it if missing) ...");
        liggghts(true)?;
    }
    if opts.instructions {
        return count_instructions(root, &work, &bed, opts.n);
    }
    // `engine`: "general" (the ellipsoid engine, `Simulation`) or "spheres" (`SphereBed`).
    let ours = |engine: &str| -> anyhow::Result<f64> {
        let out = Command::new(root.join("target/release/throughput"))
            .arg("--peer-bed")
            .arg(&bed)
            .args(["--engine", engine])
            .args(["--threads", "1", "--steps", &opts.steps.to_string()])
            .output()
            .context("cannot start target/release/throughput")?;
        if !out.status.success() {
            bail!(
                "micromorph run failed:\n{}",
                String::from_utf8_lossy(&out.stderr)
            );
        }
        let stdout = String::from_utf8_lossy(&out.stdout);
        print!("{stdout}");
        rate(&stdout, "bench scene=peer-bed")
    };
    // Per repeat: the general engine, the sphere bed, LIGGGHTS.
    let mut runs: [Vec<f64>; 3] = [vec![], vec![], vec![]];
    for rep in 1..=opts.repeats {
        // The order reverses from repeat to repeat (ABC, CBA): on a shared machine a run is
        // not always timed under the same conditions as the one before it, and a drift over
        // the repeats cancels in pairs of rounds.
        let mut order = [0, 1, 2];
        if rep % 2 == 0 {
            order.reverse();
        }
        let mut got = [0.0; 3];
        for code in order {
            got[code] = match code {
                0 => ours("general")?,
                1 => ours("spheres")?,
                _ => {
                    let t = rate(&liggghts(false)?, "liggghts N=")?;
                    println!(
                        "liggghts n={} ranks=1 rep={rep} particle_steps_per_s={t:.4e}",
                        opts.n
                    );
                    t
                }
            };
        }
        for (all, x) in runs.iter_mut().zip(got) {
            all.push(x);
        }
    }
    let [general, spheres, theirs] = &runs;
    let t = median(theirs);
    // Each repeat's runs are back to back: the median of their ratios is immune to a machine
    // whose speed drifts between repeats, which the ratio of the medians is not.
    let paired = |mine: &[f64]| {
        median(
            &mine
                .iter()
                .zip(theirs)
                .map(|(a, b)| a / b)
                .collect::<Vec<_>>(),
        )
    };
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.3e}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let (g, s) = (median(general), median(spheres));
    let content = format!(
        "Measured {}, {} grains, {} timed steps, {} repeats (the three codes back to back, \
         the order reversed from repeat to repeat), one core each:\n\n\
         | code | runs (particle-steps/s) | median | / LIGGGHTS (medians) | / LIGGGHTS (paired) |\n\
         |---|---|---|---|---|\n\
         | micromorph, general engine (`Simulation`) | {} | {g:.3e} | **{:.3}×** | {:.3}× |\n\
         | micromorph, sphere bed (`SphereBed`) | {} | {s:.3e} | **{:.3}×** | {:.3}× |\n\
         | LIGGGHTS | {} | {t:.3e} | | |\n",
        crate::docs::stamp(),
        opts.n,
        opts.steps,
        opts.repeats,
        list(general),
        g / t,
        paired(general),
        list(spheres),
        s / t,
        paired(spheres),
        list(theirs),
    );
    println!(
        "peer scene=spheres n={} threads=1 micromorph={g:.4e} sphere_bed={s:.4e} liggghts={t:.4e} ratio={:.3} paired_ratio={:.3} sphere_bed_ratio={:.3} sphere_bed_paired_ratio={:.3}",
        opts.n,
        g / t,
        paired(general),
        s / t,
        paired(spheres)
    );
    crate::docs::write_section(
        &root.join("docs/performance.md"),
        &format!("bench-peer-{}", opts.n),
        &content,
    )
}

/// The path of the `liggghts` executable, when it is installed.
pub fn liggghts_on_path() -> Option<String> {
    let out = Command::new("sh")
        .args(["-c", "command -v liggghts"])
        .output()
        .ok()
        .filter(|o| o.status.success())?;
    let path = String::from_utf8_lossy(&out.stdout).trim().to_string();
    (!path.is_empty()).then_some(path)
}

/// Whether a LIGGGHTS function (a demangled name from cachegrind) computes contact forces: the
/// granular pair style, the granular walls (templates of the contact models too) and the
/// contact models, which both call.
fn is_contact_force(function: &str) -> bool {
    function.contains("PairStyles::") || function.contains("ContactModels::")
}

/// `--instructions`: both codes on the peer bed under cachegrind, each at two step counts
/// (`ab::COUNTED_STEPS`), one process and thread each. The counts' difference per
/// particle-step is what one step costs, with setup and bed loading cancelled, and it is the
/// same on a loaded machine as on an idle one. Prints
/// `peer-instructions scene=spheres n=<N> micromorph=<x> liggghts=<y> ratio=<x/y> liggghts_contact_share=<s>`
/// and writes the table into docs/performance.md. Instructions are not time: what a cache miss
/// or a dependency chain costs shows only in the timed comparison.
fn count_instructions(root: &Path, work: &Path, bed: &Path, n: usize) -> anyhow::Result<()> {
    let ours_with = |engine: &str| {
        crate::ab::instructions_per_particle_step(
            root,
            &root.join("target/release/throughput").display().to_string(),
            &[
                "--peer-bed".into(),
                bed.display().to_string(),
                "--engine".into(),
                engine.into(),
            ],
        )
    };
    let (ours, spheres) = (ours_with("general")?, ours_with("spheres")?);
    // LIGGGHTS itself (an MPI singleton), not `mpirun`, is what cachegrind must see.
    let Some(program) = liggghts_on_path() else {
        bail!("liggghts is not on PATH (the first `cargo xtask bench --peer` installs it)");
    };
    let env = [
        ("OMPI_ALLOW_RUN_AS_ROOT", "1"),
        ("OMPI_ALLOW_RUN_AS_ROOT_CONFIRM", "1"),
    ];
    let (mut totals, mut contact) = ([0.0; 2], [0.0; 2]);
    for (k, steps) in crate::ab::COUNTED_STEPS.into_iter().enumerate() {
        let log = std::env::temp_dir().join(format!("xtask-liggghts-{steps}.log"));
        let args: Vec<String> = [
            "-in",
            "in.bench",
            "-var",
            "N",
            &n.to_string(),
            "-var",
            "nsteps",
            &steps.to_string(),
            // A short warm-up (the timed runs take 200 steps): the same in both counts, so it
            // cancels.
            "-var",
            "nwarm",
            "5",
            "-log",
            &log.display().to_string(),
        ]
        .map(String::from)
        .to_vec();
        let (_, text) = crate::ab::cachegrind(Path::new(&program), &args, work, &env)?;
        totals[k] = crate::ab::cachegrind_total(&text)? as f64;
        contact[k] = crate::ab::cachegrind_by_function(&text)
            .iter()
            .filter(|(f, _)| is_contact_force(f))
            .map(|(_, c)| *c as f64)
            .sum();
    }
    let theirs = crate::ab::per_particle_step(totals, n as f64);
    let their_contacts = crate::ab::per_particle_step(contact, n as f64);
    let share = their_contacts / theirs;
    println!(
        "peer-instructions scene=spheres n={n} micromorph={ours:.0} sphere_bed={spheres:.0} liggghts={theirs:.0} ratio={:.3} sphere_bed_ratio={:.3} liggghts_contact_share={share:.3}",
        ours / theirs,
        spheres / theirs
    );
    let content = format!(
        "Counted {}, {n} grains, cachegrind, one thread each; instructions per particle-step, \
         from runs of {} and {} steps:\n\n\
         | code | instructions per particle-step | of which contact forces (pairs and walls) |\n|---|---|---|\n\
         | micromorph, general engine | {ours:.0} | |\n| micromorph, sphere bed | {spheres:.0} | |\n\
         | LIGGGHTS | {theirs:.0} | {their_contacts:.0} ({:.0} %) |\n\n\
         - micromorph / LIGGGHTS: **{:.3}×** the instructions (the sphere bed **{:.3}×**). Their \
         time ratio differs by what an instruction costs in each code (cache misses, \
         dependency chains).\n",
        crate::docs::stamp(),
        crate::ab::COUNTED_STEPS[0],
        crate::ab::COUNTED_STEPS[1],
        100.0 * share,
        ours / theirs,
        spheres / theirs
    );
    crate::docs::write_section(
        &root.join("docs/performance.md"),
        &format!("bench-peer-instructions-{n}"),
        &content,
    )
}

#[cfg(test)]
mod tests {
    use super::is_contact_force;

    /// The contact forces are the granular pair style, the granular walls and the contact
    /// models; the integrator, the wall fix's bookkeeping and the neighbour list are not.
    #[test]
    fn liggghts_contact_force_functions_are_recognised() {
        assert!(is_contact_force(
            "LIGGGHTS::PairStyles::Granular<LIGGGHTS::ContactModels::ContactModel<...>>::compute_force(...)"
        ));
        assert!(is_contact_force(
            "LIGGGHTS::ContactModels::TangentialModel<2>::surfacesIntersect(...)"
        ));
        assert!(is_contact_force(
            "LIGGGHTS::Walls::Granular<LIGGGHTS::ContactModels::ContactModel<...>>::compute_force(...)"
        ));
        assert!(!is_contact_force(
            "LAMMPS_NS::FixNVESphere::initial_integrate(int)"
        ));
        assert!(!is_contact_force(
            "LAMMPS_NS::FixWallGran::post_force_primitive(int)"
        ));
        assert!(!is_contact_force("LAMMPS_NS::Neighbor::check_distance()"));
    }
}
