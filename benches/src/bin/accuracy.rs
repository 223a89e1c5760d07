//! Speed against error of the contact kernel: a sweep of the convergence tolerance and the
//! iteration cap, each measured for time per contact (warm and cold) and for depth and normal
//! error against the double-double reference of `micromorph-testkit`.
//!
//! `cargo run --release -p benches --bin accuracy` (or `cargo xtask accuracy`). Prints a
//! markdown table (the source of docs/accuracy.md), then times the authors' closed-form sextic
//! method (`benches::sextic`) on the same pairs, and draws docs/figures/accuracy-kernel-*.png.

use std::hint::black_box;
use std::time::Instant;

use glam::DVec3;
use micromorph::figure::{CostError, cost_error_plot};
use micromorph_geometry::{Ellipsoid, SolverOptions, ellipsoid_ellipsoid};
use micromorph_testkit::{Rng, reference, samples};

/// A converged row of the sweep: tolerance, iteration cap, warm and cold ns per contact, largest
/// depth error / ℓ and normal error (rad), each warm and cold.
type Row = (f64, u32, f64, f64, [f64; 2], [f64; 2]);

struct Case {
    e1: Ellipsoid,
    moved: Ellipsoid,
    warm: DVec3,
    depth: f64,
    normal: DVec3,
    ell: f64,
}

fn cases(n: usize) -> Vec<Case> {
    let mut rng = Rng::new(77);
    (0..n)
        .map(|_| {
            let sp = samples::stepped_pair(&mut rng);
            let (p, moved, ell) = (sp.pair, sp.moved, sp.ell);
            let before = ellipsoid_ellipsoid(&p.body1, &p.body2, None, &SolverOptions::exact_gap());
            // The reference of the moved pair (the warm solve's target), in double-double.
            let r = reference::contact(&p.body1, &moved);
            Case {
                e1: p.body1,
                moved,
                warm: before.normal,
                depth: r.depth,
                normal: r.normal,
                ell,
            }
        })
        .collect()
}

/// Angle between two unit vectors (rad), accurate at small angles.
fn angle(a: DVec3, b: DVec3) -> f64 {
    a.cross(b).length().atan2(a.dot(b))
}

fn time_per_contact(reps: usize, f: impl Fn() -> usize) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..5 {
        let t = Instant::now();
        let mut n = 0;
        for _ in 0..reps {
            n += f();
        }
        best = best.min(t.elapsed().as_secs_f64() * 1e9 / n as f64);
    }
    best
}

/// The authors' closed-form sextic method on the same moved pairs: its time per contact (both
/// solves) and its depth and normal error against the same reference. Returns (ns, max depth
/// error / ℓ, max normal error).
fn sextic_row(set: &[Case]) -> (f64, f64, f64) {
    let (mut derr, mut nerr, mut failed) = (vec![], vec![], 0);
    let (mut deepest_failed, mut separated) = (0.0f64, 0);
    for c in set {
        match benches::sextic::contact(&c.e1, &c.moved) {
            Some(s) => {
                derr.push((s.depth - c.depth).abs() / c.ell);
                nerr.push(angle(s.normal, c.normal));
            }
            // A moved pair can have separated (the reference depth is then negative): "no
            // contact" is the right answer there, and only misses of real overlaps count.
            None if c.depth <= 0.0 => separated += 1,
            None => {
                failed += 1;
                deepest_failed = deepest_failed.max(c.depth / c.ell);
            }
        }
    }
    let ns = time_per_contact(20, || {
        for c in set {
            black_box(benches::sextic::contact(
                black_box(&c.e1),
                black_box(&c.moved),
            ));
        }
        set.len()
    });
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let dmax = derr.iter().fold(0.0f64, |m, &x| m.max(x));
    let nmax = nerr.iter().fold(0.0f64, |m, &x| m.max(x));
    println!();
    println!(
        "| method | ns/contact | median depth error / ℓ | max depth error / ℓ | median normal error (rad) | max normal error (rad) | no contact found |"
    );
    println!("|---|---|---|---|---|---|---|");
    println!(
        "| closed-form sextic (ELLIP3D root6 ×2) | {ns:.0} | {:.1e} | {dmax:.1e} | {:.1e} | {nmax:.1e} | {failed} of {} overlapping{} |",
        median(&mut derr),
        median(&mut nerr),
        set.len() - separated,
        if failed > 0 {
            format!(" (up to {deepest_failed:.1e} ℓ deep)")
        } else {
            String::new()
        }
    );
    (ns, dmax, nmax)
}

fn main() {
    let set = cases(400);
    let mut rows: Vec<Row> = vec![];
    println!(
        "| angle tolerance (rad) | iteration cap | warm ns/contact | cold ns/contact | max depth error / ℓ (warm / cold) | max normal error, rad (warm / cold) | not converged (of 800 solves) |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (tol, cap) in [
        (1e-2, 50),
        (1e-3, 50),
        (1e-4, 50),
        (1e-6, 50),
        (1e-8, 50),
        (1e-10, 50),
        (1e-12, 50),
        (1e-10, 1),
        (1e-10, 2),
        (1e-10, 3),
    ] {
        let opts = SolverOptions {
            angle_tolerance: tol,
            max_iterations: cap,
            ..SolverOptions::exact_gap()
        };
        // Largest depth error / ℓ and normal error (rad), warm [0] and cold [1].
        let (mut dmax, mut nmax, mut nc) = ([0.0f64; 2], [0.0f64; 2], 0);
        for c in &set {
            for (k, warm) in [Some(c.warm), None].into_iter().enumerate() {
                let g = ellipsoid_ellipsoid(&c.e1, &c.moved, warm, &opts);
                dmax[k] = dmax[k].max((g.depth - c.depth).abs() / c.ell);
                nmax[k] = nmax[k].max(angle(g.normal, c.normal));
                nc += usize::from(g.status == micromorph_geometry::ContactStatus::NotConverged);
            }
        }
        let warm = time_per_contact(200, || {
            for c in &set {
                black_box(ellipsoid_ellipsoid(
                    black_box(&c.e1),
                    black_box(&c.moved),
                    Some(c.warm),
                    &opts,
                ));
            }
            set.len()
        });
        let cold = time_per_contact(100, || {
            for c in &set {
                black_box(ellipsoid_ellipsoid(
                    black_box(&c.e1),
                    black_box(&c.moved),
                    None,
                    &opts,
                ));
            }
            set.len()
        });
        println!(
            "| {tol:e} | {cap} | {warm:.0} | {cold:.0} | {:.1e} / {:.1e} | {:.1e} / {:.1e} | {nc} |",
            dmax[0], dmax[1], nmax[0], nmax[1]
        );
        if nc == 0 {
            rows.push((tol, cap, warm, cold, dmax, nmax));
        }
    }
    let (sextic_ns, sextic_depth, sextic_normal) = sextic_row(&set);
    // The fastest converged common-normal setting at equal or better depth error (warm and cold
    // solves each, each against its own depth error).
    println!();
    for (k, kind) in ["warm", "cold"].into_iter().enumerate() {
        let ns = |r: &Row| if k == 0 { r.2 } else { r.3 };
        if let Some(r) = rows
            .iter()
            .filter(|r| r.4[k] <= sextic_depth)
            .min_by(|a, b| ns(a).total_cmp(&ns(b)))
        {
            println!(
                "- sextic / common normal at equal or better depth error, {kind}: **{:.1}×** ({:.0} against {sextic_ns:.0} ns; tolerance {:e} rad, cap {}, depth error {:.1e} ℓ against the sextic's {sextic_depth:.1e})",
                sextic_ns / ns(r),
                ns(r),
                r.0,
                r.1,
                r.4[k]
            );
        }
    }
    // The plots of docs/accuracy.md: time per contact against the largest error.
    let sweep = |cold: bool, error: fn(&Row) -> [f64; 2]| {
        rows.iter()
            .filter(|r| r.1 == 50)
            .map(|r| {
                let k = usize::from(cold);
                (if cold { r.3 } else { r.2 }, error(r)[k])
            })
            .collect::<Vec<_>>()
    };
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../docs/figures");
    for (file, what, error, sextic) in [
        (
            "accuracy-kernel-depth.png",
            "largest depth error / minor semi-axis",
            (|r: &Row| r.4) as fn(&_) -> [f64; 2],
            sextic_depth,
        ),
        (
            "accuracy-kernel-normal.png",
            "largest normal error (rad)",
            |r: &Row| r.5,
            sextic_normal,
        ),
    ] {
        let series = [
            CostError {
                label: "common normal, warm (tolerance 1e-4 … 1e-12 rad)",
                points: sweep(false, error),
            },
            CostError {
                label: "common normal, cold start",
                points: sweep(true, error),
            },
            CostError {
                label: "closed-form sextic (ELLIP3D)",
                points: vec![(sextic_ns, sextic)],
            },
        ];
        let png = root.join(file);
        cost_error_plot(
            &png,
            "Contact kernel: time per contact against error (400 grain pairs)",
            "time per contact (ns)",
            what,
            &series,
        )
        .expect("plot");
        eprintln!("plot: {}", png.display());
    }
}
