//! Contact-law benches: one Hertz–Mindlin evaluation with a sticking and with a sliding spring,
//! on 1024 seeded project-grain contacts (history transport included).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use micromorph_contact::{ContactHistory, Law, Material, PairParameters, RelativeMotion, evaluate};
use micromorph_geometry::{ContactGeometry, SolverOptions, ellipsoid_ellipsoid};
use micromorph_testkit::{Rng, samples};

const N: usize = 1024;

fn contacts() -> Vec<(ContactGeometry, ContactHistory)> {
    let mut rng = Rng::new(3);
    (0..N)
        .map(|_| {
            let (a1, a2) = (
                samples::project_axes(&mut rng),
                samples::project_axes(&mut rng),
            );
            let depth = rng.log_range(1e-6, 1e-3) * a1.z;
            let p = samples::touching_pair(&mut rng, a1, a2, depth);
            let g = ellipsoid_ellipsoid(&p.body1, &p.body2, None, &SolverOptions::default());
            let t = g.normal.any_orthonormal_vector() * 1e-9;
            (
                g,
                ContactHistory {
                    tangential: t,
                    normal: g.normal,
                    point: g.point,
                    stiffness: 0.0,
                },
            )
        })
        .collect()
}

fn bench(c: &mut Criterion) {
    let quartz = Material::new(2.9e10, 0.25, 2650.0).unwrap();
    let params = PairParameters::new(&quartz, &quartz, 0.5, 0.05);
    let set = contacts();
    let mut g = c.benchmark_group("contact");
    g.throughput(Throughput::Elements(N as u64));
    for (name, speed) in [
        ("hertz_mindlin_sticking", 1e-6),
        ("hertz_mindlin_sliding", 10.0),
    ] {
        g.bench_function(name, |b| {
            let mut work = set.clone();
            b.iter(|| {
                for (geom, h) in work.iter_mut() {
                    let motion = RelativeMotion {
                        step_velocity: geom.normal.any_orthonormal_vector() * speed,
                        velocity: DVec3::new(0.0, 0.0, -0.01),
                        spin: 1.0,
                    };
                    black_box(evaluate(
                        Law::HertzMindlin,
                        &params,
                        geom,
                        &motion,
                        1e-5,
                        h,
                        5e-6,
                    ));
                }
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
