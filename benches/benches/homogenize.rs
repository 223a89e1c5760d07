//! Homogenization bench: one sample of a 10k-particle, 30k-contact snapshot over a domain of
//! 4×4×3 RVEs (the budget is 2 ms on one thread).

use std::hint::black_box;

use criterion::{Criterion, criterion_group, criterion_main};
use glam::DVec3;
use micromorph_homogenize::{
    Contact, DomainBox, Inertia, Options, Particle, SampleInput, Xi, homogenize,
};
use micromorph_testkit::{Rng, samples};

fn snapshot() -> (Vec<Particle>, Vec<Contact>) {
    let mut rng = Rng::new(9);
    let side = 0.05;
    let particles: Vec<Particle> = (0..10_000u64)
        .map(|id| Particle {
            id,
            position: DVec3::new(
                rng.range(0.0, side),
                rng.range(0.0, side),
                rng.range(0.0, side),
            ),
            mass: 2e-5,
            velocity: DVec3::ZERO,
            acceleration: DVec3::ZERO,
        })
        .collect();
    let contacts: Vec<Contact> = (0..30_000)
        .map(|_| {
            let p = (rng.uniform() * 10_000.0) as usize;
            let dir = samples::random_direction(&mut rng);
            let x = particles[p].position;
            let point = x + dir * 1.5e-3;
            Contact {
                p: p as u64,
                q: ((p + 1 + (rng.uniform() * 50.0) as usize) % 10_000) as u64,
                point,
                point_p: Some(point - dir * 1e-6),
                point_q: Some(point + dir * 1e-6),
                force: -dir * rng.range(0.1, 2.0),
            }
        })
        .collect();
    (particles, contacts)
}

fn bench(c: &mut Criterion) {
    let (particles, contacts) = snapshot();
    let input = SampleInput {
        particles: &particles,
        contacts: &contacts,
        boundary_contacts: &[],
        gravity: DVec3::new(0.0, 0.0, -9.81),
    };
    let domain = DomainBox {
        min: DVec3::splat(0.005),
        max: DVec3::splat(0.045),
        rves: [4, 4, 3],
    };
    let mut g = c.benchmark_group("homogenize");
    for (name, xi) in [
        ("sample_10k_30k_4x4x3_particle_mean", Xi::ParticleMean),
        ("sample_10k_30k_4x4x3_box_centre", Xi::BoxCentre),
    ] {
        let opts = Options {
            xi,
            ..Options::default()
        };
        g.bench_function(name, |b| {
            b.iter(|| {
                black_box(
                    homogenize(
                        black_box(&input),
                        &domain,
                        Inertia::ParticleAcceleration,
                        &opts,
                    )
                    .unwrap(),
                )
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
