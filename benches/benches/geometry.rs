//! Contact-kernel benches: cold and warm-started ellipsoid pairs, sphere pairs, ellipsoid–plane.
//!
//! Inputs are a fixed seeded set of touching pairs drawn like the project's grains
//! (a = 1–2.5 mm, b = 0.8a, c = 0.6a, random orientations, overlaps 1e-6 to 1e-2 of the minor
//! semi-axis). Each bench solves the whole set per iteration; criterion's throughput line gives
//! contacts per second (ns per contact = 1e9 / throughput).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use micromorph_geometry::{
    Ellipsoid, Plane, SolverOptions, ellipsoid_ellipsoid, ellipsoid_plane, sphere_sphere,
};
use micromorph_testkit::{Rng, samples};

const PAIRS: usize = 1024;

struct Set {
    cold: Vec<(Ellipsoid, Ellipsoid)>,
    /// Pairs one step later, with the previous normal.
    warm: Vec<(Ellipsoid, Ellipsoid, DVec3)>,
    spheres: Vec<(DVec3, f64, DVec3, f64)>,
    planes: Vec<(Ellipsoid, Plane)>,
}

fn set() -> Set {
    let mut rng = Rng::new(42);
    let mut s = Set {
        cold: Vec::new(),
        warm: Vec::new(),
        spheres: Vec::new(),
        planes: Vec::new(),
    };
    for _ in 0..PAIRS {
        let sp = samples::stepped_pair(&mut rng);
        let (p, moved, ell) = (sp.pair, sp.moved, sp.ell);
        let (a1, a2) = (p.body1.semi_axes(), p.body2.semi_axes());
        let rel = p.depth / ell;
        let before = ellipsoid_ellipsoid(&p.body1, &p.body2, None, &SolverOptions::default());
        s.cold.push((p.body1, p.body2));
        s.warm.push((p.body1, moved, before.normal));
        let (r1, r2) = (a1.x, a2.x);
        let n = samples::random_direction(&mut rng);
        s.spheres.push((
            p.body1.center(),
            r1,
            p.body1.center() + n * (r1 + r2 - rel * r1),
            r2,
        ));
        let m = samples::random_direction(&mut rng);
        let q = -m * (p.body1.support(-m) - rel * ell) + p.body1.center() * 0.0;
        s.planes.push((p.body1, Plane::new(q, m).unwrap()));
    }
    s
}

fn geometry(c: &mut Criterion) {
    let s = set();
    let opts = SolverOptions::default();
    let mut g = c.benchmark_group("geometry");
    g.throughput(Throughput::Elements(PAIRS as u64));
    g.bench_function("ellipsoid_cold", |b| {
        b.iter(|| {
            for (e1, e2) in &s.cold {
                black_box(ellipsoid_ellipsoid(
                    black_box(e1),
                    black_box(e2),
                    None,
                    &opts,
                ));
            }
        });
    });
    g.bench_function("ellipsoid_warm", |b| {
        b.iter(|| {
            for (e1, e2, n) in &s.warm {
                black_box(ellipsoid_ellipsoid(
                    black_box(e1),
                    black_box(e2),
                    Some(*n),
                    &opts,
                ));
            }
        });
    });
    g.bench_function("sphere_pair", |b| {
        b.iter(|| {
            for &(c1, r1, c2, r2) in &s.spheres {
                black_box(sphere_sphere(black_box(c1), r1, black_box(c2), r2));
            }
        });
    });
    g.bench_function("ellipsoid_plane", |b| {
        b.iter(|| {
            for (e, p) in &s.planes {
                black_box(ellipsoid_plane(black_box(e), black_box(p)));
            }
        });
    });
    g.finish();
}

criterion_group!(benches, geometry);
criterion_main!(benches);
