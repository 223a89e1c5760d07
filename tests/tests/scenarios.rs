//! The paper's two examples on reduced beds (600 grains, CI-sized): each runs end to end through
//! the driver library and the test reads back the `stress.csv` it wrote, asserting the paper's
//! qualitative results (§3.1, §3.2, Figs. 5–6). A resumed cavity run must write the same rows as
//! the uninterrupted one.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use micromorph::config::Config;
use micromorph::run::{RunOptions, Status, resume, run};

fn workspace() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

/// The reduced bed shared by both scenarios (same deposition, so one cached bed).
const REDUCED_BED: [&str; 4] = [
    "bed.count=600",
    "container.width=[0.025, 0.025]",
    "container.height=0.21",
    "output.snapshot_every=0",
];

fn config(name: &str, extra: &[&str]) -> Config {
    let overrides: Vec<String> = REDUCED_BED
        .iter()
        .chain(extra)
        .map(|s| s.to_string())
        .collect();
    Config::read(&workspace().join("configs").join(name), &overrides).unwrap()
}

fn options(name: &str) -> RunOptions {
    let out = workspace().join("target").join("test-runs").join(name);
    let _ = std::fs::remove_dir_all(&out);
    RunOptions {
        out,
        threads: Some(2),
        bed_cache: Some(workspace().join("target").join("test-runs").join("beds")),
        quiet: true,
    }
}

fn read_csv(path: &Path) -> HashMap<String, Vec<f64>> {
    micromorph::figure::read_columns(path).unwrap()
}

fn mean_of(v: impl Iterator<Item = f64>) -> f64 {
    let (s, n) = v.fold((0.0, 0), |(s, n), x| (s + x, n + 1));
    s / n.max(1) as f64
}

#[test]
fn pile_penetration_reproduces_the_papers_trends() {
    let cfg = config(
        "pile-quick.toml",
        &[
            "pile.radius=0.003",
            "pile.half_length=0.009",
            "domain.size=[0.012, 0.012, 0.01]",
            "drive.duration=0.064",
        ],
    );
    let opts = options("pile");
    let summary = run(&cfg, &opts).unwrap();
    assert_eq!(summary.status, Status::Finished);
    for f in [
        "config.toml",
        "stress.csv",
        "energy.csv",
        "pile.csv",
        "particles.pvd",
        "contacts.pvd",
        "run.json",
        "figure.png",
    ] {
        assert!(opts.out.join(f).exists(), "{f} missing");
    }
    let stress = read_csv(&opts.out.join("stress.csv"));
    let pile = read_csv(&opts.out.join("pile.csv"));
    let s = &stress["domain.s.mean"];
    let sigma = &stress["domain.sigma.mean"];
    let tip = &pile["tip_depth"];
    assert_eq!(s.len(), tip.len());
    let top = cfg.domain.top_below_surface;
    let bottom = top + cfg.domain.size[2];

    // Compression (negative mean) grows while the tip approaches and crosses the box …
    let before = mean_of((0..s.len()).filter(|&k| tip[k] < 0.0).map(|k| s[k]));
    let (peak_k, peak) = s
        .iter()
        .copied()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .unwrap();
    assert!(
        before < 0.0,
        "the bed's weight compresses the box: {before} Pa"
    );
    assert!(
        peak < 2.0 * before,
        "peak {peak} Pa against {before} Pa before"
    );
    assert!(
        tip[peak_k] > top - 0.003 && tip[peak_k] < bottom + 0.003,
        "the peak is at tip depth {} m, box {top}–{bottom} m",
        tip[peak_k]
    );
    // … and falls once the tip has passed.
    let after = *s.last().unwrap();
    assert!(
        after > peak + 0.2 * (before - peak),
        "after the tip passed: {after} Pa, peak {peak} Pa"
    );
    // |mean σ| < |mean s| during penetration.
    let during: Vec<usize> = (0..s.len())
        .filter(|&k| tip[k] > top && tip[k] < bottom && sigma[k].is_finite())
        .collect();
    assert!(during.len() > 10);
    let abs_s = mean_of(during.iter().map(|&k| s[k].abs()));
    let abs_sigma = mean_of(during.iter().map(|&k| sigma[k].abs()));
    assert!(abs_sigma < abs_s, "|σ| {abs_sigma} Pa vs |s| {abs_s} Pa");
    // s and σ^Ω differ (the granular stress is unsymmetric under shearing).
    let diff = during
        .iter()
        .map(|&k| {
            let mut d = 0.0f64;
            let mut n = 0.0f64;
            for i in ["x", "y", "z"] {
                for j in ["x", "y", "z"] {
                    let a = stress[&format!("domain.s.t{i}{j}")][k];
                    let b = stress[&format!("domain.sigma_omega.t{i}{j}")][k];
                    d += (a - b).powi(2);
                    n += a * a;
                }
            }
            (d / n).sqrt()
        })
        .fold(0.0, f64::max);
    assert!(diff > 0.02, "‖s − σ^Ω‖/‖s‖ at most {diff}");
}

#[test]
fn cavity_expansion_reproduces_the_papers_trends_and_resumes_exactly() {
    let cfg = config(
        "cavity-quick.toml",
        &[
            "cavity.depth=0.012",
            "cavity.radius=0.006",
            "domain.size=[0.016, 0.016, 0.012]",
            "drive.duration=0.08",
            "output.checkpoint_every=8000",
        ],
    );
    let opts = options("cavity");
    let summary = run(&cfg, &opts).unwrap();
    assert_eq!(summary.status, Status::Finished);
    let csv = opts.out.join("stress.csv");
    let first = std::fs::read_to_string(&csv).unwrap();
    let stress = read_csv(&csv);
    let time = &stress["time"];
    let contacts = &stress["domain.contacts"];
    let s = &stress["domain.s.mean"];
    let omega = &stress["domain.sigma_omega.mean"];
    let sigma = &stress["domain.sigma.mean"];
    let bare = &stress["domain.sigma_no_inertia_no_body_couple.mean"];

    // The first sample is the bed at rest under gravity (the cluster is launched after it);
    // the next few hold the launch itself (dashpots at 5 m/s).
    let n = s.len();
    assert!(s[0] < 0.0, "the bed at rest is in compression: {} Pa", s[0]);
    let end = mean_of(s[n - 20..].iter().copied());
    let contacts_end = mean_of(contacts[n - 20..].iter().copied());
    assert!(end < 0.0, "settled mean stress {end} Pa");
    // The throw: the samples where the domain has lost most of its contacts (fewer than a
    // fifth of the settled count). It must happen, early, and mid-air every measure built from
    // contact forces is near zero: the median |mean stress| stays under a fifth of the bed's at
    // rest. (σ keeps its ρℓ term, the gravity couple, which does not vanish in flight.) The
    // rebuild is checked against the end of the run below; the end is not compared here, since
    // how far the bed has re-compacted by then varies from one realisation of the chaotic
    // throw to the next (moving the contact tolerance from 1e-10 to 1e-6 rad took it from
    // passing such a comparison to failing it, with the throw itself unchanged).
    let throw: Vec<usize> = (1..n)
        .filter(|&k| contacts[k] < 0.2 * contacts_end)
        .collect();
    assert!(throw.len() >= 5, "the domain never lost its contacts");
    let t_throw = time[throw[throw.len() / 2]];
    assert!(
        t_throw > 0.0 && t_throw < 0.05,
        "the throw is centred at t = {t_throw} s"
    );
    let median = |v: &[f64]| {
        let mut a: Vec<f64> = throw.iter().map(|&k| v[k].abs()).collect();
        a.sort_by(f64::total_cmp);
        a[a.len() / 2]
    };
    for (name, v) in [("s", s), ("σ^Ω", omega), ("σ(no ρω, ρℓ)", bare)] {
        let mid_air = median(v);
        assert!(
            mid_air < s[0].abs() / 5.0,
            "{name} in the throw: median {mid_air} Pa (at rest {} Pa, settled {end} Pa)",
            s[0]
        );
    }
    // … and compression rebuilds on settling. In this 16 mm domain the refilled crater levels
    // off from t ≈ 0.06 s at about a fifth of the stress at rest, 2.6 times the mid-air median
    // at the engine's default tolerance (2026-12-17); without a rebuild the ratio would be ~1.
    assert!(
        end.abs() > 2.0 * median(s),
        "settled {end} Pa against {} Pa in the throw",
        median(s)
    );
    // s ≈ σ^Ω (little shearing): their octahedral stresses agree on average.
    let so = &stress["domain.s.oct"];
    let oo = &stress["domain.sigma_omega.oct"];
    let rel =
        mean_of((0..n).map(|k| (so[k] - oo[k]).abs())) / mean_of(so.iter().copied()).max(1e-12);
    assert!(rel < 0.15, "mean |Δ oct| / oct = {rel}");
    // σ differs from σ without ρω and ρℓ while the grains fly.
    let change = throw
        .iter()
        .map(|&k| (sigma[k] - bare[k]).abs())
        .fold(0.0, f64::max);
    assert!(
        change > 0.1 * end.abs(),
        "largest |σ − σ(no ρω, ρℓ)| in the throw = {change} Pa (settled |s| = {} Pa)",
        end.abs()
    );

    // Resume from the mid-run checkpoint: the same rows, bit for bit.
    let ckpt = summary.checkpoint.expect("a checkpoint was written");
    let resumed = resume(
        &ckpt,
        &RunOptions {
            threads: Some(1),
            quiet: true,
            ..Default::default()
        },
    )
    .unwrap();
    assert_eq!(resumed.status, Status::Finished);
    let second = std::fs::read_to_string(&csv).unwrap();
    if let Some((row, (a, b))) = first
        .lines()
        .zip(second.lines())
        .enumerate()
        .find(|(_, (a, b))| a != b)
    {
        panic!(
            "stress.csv differs after resuming, first at line {}:\n{a}\n{b}",
            row + 1
        );
    }
    assert_eq!(
        first.lines().count(),
        second.lines().count(),
        "stress.csv has a different number of rows after resuming"
    );
}
