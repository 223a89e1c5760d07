//! Speed against error of the contact kernel: a sweep of the convergence tolerance and the
//! iteration cap, each measured for time per contact (warm and cold) and for depth and normal
//! error against the double-double reference of `micromorph-testkit`.
//!
//! `cargo run --release -p benches --bin accuracy` (or `cargo xtask accuracy`). Prints a
//! markdown table (the source of docs/accuracy.md).

use std::hint::black_box;
use std::time::Instant;

use glam::DVec3;
use micromorph_geometry::{Ellipsoid, SolverOptions, ellipsoid_ellipsoid};
use micromorph_testkit::{Rng, reference, samples};

struct Case {
    e1: Ellipsoid,
    e2: Ellipsoid,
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
                e2: p.body2,
                moved,
                warm: before.normal,
                depth: r.depth,
                normal: r.normal,
                ell,
            }
        })
        .collect()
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

fn main() {
    let set = cases(400);
    println!(
        "| angle tolerance (rad) | iteration cap | warm ns/contact | cold ns/contact | max depth error / ℓ | max normal error (rad) | not converged |"
    );
    println!("|---|---|---|---|---|---|---|");
    for (tol, cap) in [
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
        let (mut dmax, mut nmax, mut nc) = (0.0f64, 0.0f64, 0);
        for c in &set {
            let g = ellipsoid_ellipsoid(&c.e1, &c.moved, Some(c.warm), &opts);
            dmax = dmax.max((g.depth - c.depth).abs() / c.ell);
            nmax = nmax.max(
                g.normal
                    .cross(c.normal)
                    .length()
                    .atan2(g.normal.dot(c.normal)),
            );
            nc += usize::from(g.status == micromorph_geometry::ContactStatus::NotConverged);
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
                    black_box(&c.e2),
                    None,
                    &opts,
                ));
            }
            set.len()
        });
        println!("| {tol:e} | {cap} | {warm:.0} | {cold:.0} | {dmax:.1e} | {nmax:.1e} | {nc} |");
    }
}
