//! Integrator bench: one leapfrog step (translation + symplectic rotation + damping) of 1024
//! free ellipsoids with forces and torques, and of 1024 spheres (the isotropic rotor).

use std::hint::black_box;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use glam::DVec3;
use micromorph_geometry::Ellipsoid;
use micromorph_integrator::{BodyFlags, RigidBody};
use micromorph_testkit::{Rng, samples};

const N: usize = 1024;

fn bench(c: &mut Criterion) {
    let mut rng = Rng::new(5);
    let bodies: Vec<RigidBody> = (0..N)
        .map(|_| {
            let e = Ellipsoid::new(
                DVec3::ZERO,
                samples::random_rotation(&mut rng),
                samples::project_axes(&mut rng),
            )
            .unwrap();
            let mut b = RigidBody::new(
                e.center(),
                e.orientation(),
                e.mass(2650.0),
                e.principal_inertia(2650.0),
                BodyFlags::default(),
            );
            b.velocity = samples::random_direction(&mut rng) * 0.1;
            b.set_angular_velocity(samples::random_direction(&mut rng) * 50.0);
            b
        })
        .collect();
    let force = DVec3::new(1e-3, -2e-3, 5e-4);
    let torque = DVec3::new(1e-7, 2e-7, -1e-7);
    let gravity = DVec3::new(0.0, 0.0, -9.81);
    let mut g = c.benchmark_group("integrator");
    g.throughput(Throughput::Elements(N as u64));
    let spheres: Vec<RigidBody> = bodies
        .iter()
        .map(|b| {
            let mut s = *b;
            s.inertia = DVec3::splat(b.inertia.x);
            s.set_angular_velocity(b.angular_velocity);
            s
        })
        .collect();
    for (name, set) in [
        ("rigid_body_step", &bodies),
        ("rigid_body_step_sphere", &spheres),
    ] {
        g.bench_function(name, |b| {
            let mut work = set.clone();
            b.iter(|| {
                for body in work.iter_mut() {
                    body.step(black_box(force), black_box(torque), gravity, 5e-6, 0.0);
                }
                black_box(&work);
            });
        });
    }
    g.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
