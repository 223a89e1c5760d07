//! Closed-form cases of `research/homogenization.md` §4 (T2, T3, T4, T5, T12) at round-off.

use glam::DVec3;
use micromorph_homogenize::{
    Contact, ContactRule, DomainBox, Faces, Options, Particle, Tensor2, Xi, homogenize,
};

const R: f64 = 1e-3;
const F: f64 = 2.0;

/// A simple cubic lattice of spheres (radius R, spacing 2R, 8³ sites) with a compressive force
/// F on every nearest-neighbour contact, both surface points at the touching point.
fn lattice() -> (Vec<Particle>, Vec<Contact>) {
    let n = 8;
    let id = |i: usize, j: usize, k: usize| (i + n * (j + n * k)) as u64;
    let mut particles = Vec::new();
    let mut contacts = Vec::new();
    let mass = 2650.0 * 4.0 / 3.0 * std::f64::consts::PI * R * R * R;
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = DVec3::new(i as f64, j as f64, k as f64) * 2.0 * R;
                particles.push(Particle {
                    id: id(i, j, k),
                    position: x,
                    mass,
                    velocity: DVec3::ZERO,
                    acceleration: DVec3::ZERO,
                });
                for (axis, next) in [(0, (i + 1, j, k)), (1, (i, j + 1, k)), (2, (i, j, k + 1))] {
                    if next.0 < n && next.1 < n && next.2 < n {
                        let e = DVec3::AXES[axis];
                        let point = x + e * R;
                        contacts.push(Contact {
                            p: id(i, j, k),
                            q: id(next.0, next.1, next.2),
                            point,
                            point_p: Some(point),
                            point_q: Some(point),
                            force: -e * F, // on p (lower), from q (upper): repulsive
                        });
                    }
                }
            }
        }
    }
    (particles, contacts)
}

/// 12R cube whose faces sit at lattice coordinate + R/2: away from centres and contact points.
fn domain(rves: [usize; 3]) -> DomainBox {
    let lo = 2.0 * R + 0.5 * R;
    DomainBox {
        min: DVec3::splat(lo),
        max: DVec3::splat(lo + 12.0 * R),
        rves,
    }
}

fn close(a: &Tensor2, b: &Tensor2, tol: f64) -> bool {
    (0..3).all(|i| (0..3).all(|j| (a[i][j] - b[i][j]).abs() <= tol))
}

fn diag(x: [f64; 3]) -> Tensor2 {
    [[x[0], 0.0, 0.0], [0.0, x[1], 0.0], [0.0, 0.0, x[2]]]
}

#[test]
fn t3_simple_cubic_lattice_gives_closed_form_rve_stress_and_density() {
    let (p, c) = lattice();
    let opts = Options {
        xi: Xi::BoxCentre,
        ..Options::default()
    };
    let r = homogenize(&p, &c, &domain([2, 3, 1]), DVec3::ZERO, &[], &opts).unwrap();
    let sp = -F / (4.0 * R * R);
    let tol = 1e-9 * sp.abs();
    for rve in &r.rves {
        assert!(
            close(&rve.sigma_prime, &diag([sp; 3]), tol),
            "{:?}",
            rve.sigma_prime
        );
        let rho = 2650.0 * std::f64::consts::PI / 6.0;
        assert!((rve.rho - rho).abs() < 1e-9 * rho);
    }
    assert!(close(&r.s, &diag([sp; 3]), tol));
    // Uniform field: m = 0 with symmetric box-centre ξ, sym σ^Ω = s (no contact straddles Γ).
    assert!(
        r.m.iter()
            .flatten()
            .flatten()
            .all(|x| x.abs() < 1e-12 * sp.abs() * R)
    );
    assert!(close(&r.sigma_omega, &r.s, tol));
    // T4, F1 (boundary faces): σ_mk = σ'_mk / N_m.
    assert!(close(
        &r.sigma_no_inertia_no_body_couple,
        &diag([sp / 2.0, sp / 3.0, sp]),
        tol
    ));
}

#[test]
fn t4_face_schemes_and_gravity_couple() {
    let (p, c) = lattice();
    // F2 (all faces): D = 0 and σ = σ' exactly (T12 in a uniform field).
    let all = Options {
        xi: Xi::BoxCentre,
        faces: Faces::All,
        ..Options::default()
    };
    let r = homogenize(&p, &c, &domain([2, 3, 1]), DVec3::ZERO, &[], &all).unwrap();
    let sp = -F / (4.0 * R * R);
    assert!(close(
        &r.sigma_no_inertia_no_body_couple,
        &diag([sp; 3]),
        1e-9 * sp.abs()
    ));
    assert!(
        r.divergence
            .iter()
            .flatten()
            .all(|d| d.abs() < 1e-12 * sp.abs() * r.volume)
    );
    // Uniform ρ' and symmetric ξ: the gravity couple vanishes.
    let opts = Options {
        xi: Xi::BoxCentre,
        ..Options::default()
    };
    let g = homogenize(
        &p,
        &c,
        &domain([2, 2, 2]),
        DVec3::new(0.0, 0.0, -9.81),
        &[],
        &opts,
    )
    .unwrap();
    assert!(close(
        &g.sigma_no_inertia,
        &g.sigma_no_inertia_no_body_couple,
        1e-9 * sp.abs()
    ));
    assert!(close(
        &g.sigma_no_inertia,
        &diag([sp / 2.0; 3]),
        1e-9 * sp.abs()
    ));
}

#[test]
fn t5_single_rve_gives_sigma_equal_s_equal_sym_sigma_omega() {
    let (p, c) = lattice();
    for faces in [Faces::Boundary, Faces::All] {
        let opts = Options {
            xi: Xi::BoxCentre,
            faces,
            ..Options::default()
        };
        let r = homogenize(
            &p,
            &c,
            &domain([1, 1, 1]),
            DVec3::new(0.0, 0.0, -9.81),
            &[],
            &opts,
        )
        .unwrap();
        let tol = 1e-9 * r.s[0][0].abs();
        assert!(close(&r.sigma_no_inertia, &r.s, tol));
        assert!(close(&r.sigma_omega, &r.s, tol));
        assert!(r.m.iter().flatten().flatten().all(|x| *x == 0.0));
    }
}

#[test]
fn t2_label_swap_changes_nothing() {
    let (p, c) = lattice();
    let swapped: Vec<Contact> = c
        .iter()
        .enumerate()
        .map(|(i, c)| {
            if i % 3 == 0 {
                Contact {
                    p: c.q,
                    q: c.p,
                    point_p: c.point_q,
                    point_q: c.point_p,
                    force: -c.force,
                    ..*c
                }
            } else {
                *c
            }
        })
        .collect();
    for rule in [ContactRule::BothPointsInside, ContactRule::ContactPoint] {
        let opts = Options {
            contacts: rule,
            ..Options::default()
        };
        let a = homogenize(&p, &c, &domain([2, 2, 2]), DVec3::ZERO, &[], &opts).unwrap();
        let b = homogenize(&p, &swapped, &domain([2, 2, 2]), DVec3::ZERO, &[], &opts).unwrap();
        assert_eq!(a.s, b.s);
        assert_eq!(a.sigma_omega, b.sigma_omega);
    }
}

#[test]
fn t12_all_faces_divergence_vanishes_for_any_data() {
    // Random-looking forces and positions (deterministic), ParticleMean ξ.
    let (mut p, mut c) = lattice();
    for (i, q) in p.iter_mut().enumerate() {
        let s = (i as f64 * 0.618).fract() - 0.5;
        q.position += DVec3::new(s, -s * 0.7, s * 0.3) * 0.2 * R;
    }
    for (i, k) in c.iter_mut().enumerate() {
        let s = (i as f64 * 0.377).fract();
        k.force = DVec3::new(-s, s * 0.3 - 0.1, 0.2 - s) * F;
        k.point_p = None;
        k.point_q = None;
    }
    let opts = Options {
        faces: Faces::All,
        contacts: ContactRule::ContactPoint,
        ..Options::default()
    };
    let r = homogenize(&p, &c, &domain([3, 2, 2]), DVec3::ZERO, &[], &opts).unwrap();
    let scale = r.s.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs())) * r.volume;
    assert!(
        r.divergence
            .iter()
            .flatten()
            .all(|d| d.abs() <= 1e-12 * scale)
    );
}
