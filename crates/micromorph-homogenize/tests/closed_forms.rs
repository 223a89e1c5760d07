//! The closed-form cases T1–T12 of `research/homogenization.md` §4, at round-off tolerance.
#![allow(
    clippy::needless_range_loop,
    reason = "index loops mirror the tensor formulas"
)]

use glam::DVec3;
use micromorph_homogenize::{
    BoundaryContact, Contact, ContactRule, DomainBox, DomainSpec, Faces, Inertia,
    MicroAcceleration, Options, Particle, SampleInput, Sampler, Tensor2, Xi, homogenize, scalars,
};

const R: f64 = 1e-3;
const F: f64 = 2.0;

fn particle(id: u64, x: DVec3, mass: f64) -> Particle {
    Particle {
        id,
        position: x,
        mass,
        velocity: DVec3::ZERO,
        acceleration: DVec3::ZERO,
    }
}

fn input<'a>(p: &'a [Particle], c: &'a [Contact], gravity: DVec3) -> SampleInput<'a> {
    SampleInput {
        particles: p,
        contacts: c,
        boundary_contacts: &[],
        gravity,
    }
}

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
                particles.push(particle(id(i, j, k), x, mass));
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

fn box_centre() -> Options {
    Options {
        xi: Xi::BoxCentre,
        ..Options::default()
    }
}

#[test]
fn t1_love_weber_identity_and_skew_part() {
    // Arbitrary forces on an irregular cloud: Σ b⊗f = −Σ x_p ⊗ F_p, skew part = Σ contact moments.
    let (mut p, mut c) = lattice();
    for (i, q) in p.iter_mut().enumerate() {
        let s = (i as f64 * 0.618_034).fract() - 0.5;
        q.position += DVec3::new(s, -0.7 * s, 0.3 * s) * 0.3 * R;
    }
    for (i, k) in c.iter_mut().enumerate() {
        let s = (i as f64 * 0.377).fract();
        k.force = DVec3::new(-s, 0.3 * s - 0.1, 0.2 - s) * F;
        k.point += DVec3::new(0.1, -0.2, 0.05) * s * R;
        (k.point_p, k.point_q) = (None, None);
    }
    // One RVE containing everything, contact-point rule: V T = Σ b⊗f.
    let all = DomainBox {
        min: DVec3::splat(-R),
        max: DVec3::splat(16.0 * R),
        rves: [1, 1, 1],
    };
    let opts = Options {
        contacts: ContactRule::ContactPoint,
        ..box_centre()
    };
    let r = homogenize(
        &input(&p, &c, DVec3::ZERO),
        &all,
        Inertia::Unavailable,
        &opts,
    )
    .unwrap();
    let v = r.volume;
    let mut net = vec![DVec3::ZERO; p.len()];
    let mut moments = DVec3::ZERO;
    for k in &c {
        let (ip, iq) = (k.p as usize, k.q as usize);
        net[ip] += k.force;
        net[iq] -= k.force;
        moments +=
            (k.point - p[ip].position).cross(k.force) + (k.point - p[iq].position).cross(-k.force);
    }
    let mut rhs = [[0.0; 3]; 3];
    for (q, f) in p.iter().zip(&net) {
        for i in 0..3 {
            for j in 0..3 {
                rhs[i][j] -= q.position[i] * f[j];
            }
        }
    }
    let t = r.sigma_omega.map(|row| row.map(|x| x * v));
    let scale = rhs.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs()));
    assert!(close(&t, &rhs, 1e-12 * scale));
    // ε_kij T_ij = Σ contact moments about the centroids.
    let skew = DVec3::new(t[1][2] - t[2][1], t[2][0] - t[0][2], t[0][1] - t[1][0]);
    assert!((skew - moments).length() <= 1e-12 * scale);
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
        let a = homogenize(
            &input(&p, &c, DVec3::ZERO),
            &domain([2, 2, 2]),
            Inertia::Unavailable,
            &opts,
        )
        .unwrap();
        let b = homogenize(
            &input(&p, &swapped, DVec3::ZERO),
            &domain([2, 2, 2]),
            Inertia::Unavailable,
            &opts,
        )
        .unwrap();
        assert_eq!(a.s, b.s);
        assert_eq!(a.sigma_omega, b.sigma_omega);
        assert_eq!(a.sigma_no_inertia, b.sigma_no_inertia);
    }
}

#[test]
fn t3_simple_cubic_lattice_and_aligned_ellipsoids() {
    let (p, c) = lattice();
    let r = homogenize(
        &input(&p, &c, DVec3::ZERO),
        &domain([2, 3, 1]),
        Inertia::Unavailable,
        &box_centre(),
    )
    .unwrap();
    let sp = -F / (4.0 * R * R);
    let tol = 1e-9 * sp.abs();
    let rho = 2650.0 * std::f64::consts::PI / 6.0;
    for rve in &r.rves {
        assert!(
            close(&rve.sigma_prime, &diag([sp; 3]), tol),
            "{:?}",
            rve.sigma_prime
        );
        assert!((rve.rho - rho).abs() < 1e-9 * rho);
    }
    // Uniaxial forces only along x: σ'_xx = −F/(4R²), the rest 0; a tangential y-force on the
    // x-contacts adds T_xy = f_y/(4R²) and σ'_xy = T_xy/2.
    let fy = 0.3;
    let cx: Vec<Contact> = c
        .iter()
        .filter(|k| k.force.x != 0.0)
        .map(|k| Contact {
            force: k.force + DVec3::new(0.0, fy, 0.0),
            ..*k
        })
        .collect();
    let r = homogenize(
        &input(&p, &cx, DVec3::ZERO),
        &domain([2, 2, 2]),
        Inertia::Unavailable,
        &box_centre(),
    )
    .unwrap();
    let mut want = diag([sp, 0.0, 0.0]);
    want[0][1] = 0.5 * fy / (4.0 * R * R);
    want[1][0] = want[0][1];
    for rve in &r.rves {
        assert!(close(&rve.sigma_prime, &want, tol));
        assert!((rve.t[0][1] - fy / (4.0 * R * R)).abs() < tol && rve.t[1][0].abs() < tol);
    }
    // Aligned ellipsoids (semi-axes a, b, c; spacing 2a, 2b, 2c): σ'_xx = −F/(4bc), etc.
    let (a, b, cc) = (1.5 * R, 1.2 * R, 0.9 * R);
    let scaled: Vec<Particle> = p
        .iter()
        .map(|q| Particle {
            position: q.position / R * 0.5 * DVec3::new(2.0 * a, 2.0 * b, 2.0 * cc),
            ..*q
        })
        .collect();
    let sc = |x: DVec3| x / R * 0.5 * DVec3::new(2.0 * a, 2.0 * b, 2.0 * cc);
    let ce: Vec<Contact> = c
        .iter()
        .map(|k| Contact {
            point: sc(k.point),
            point_p: k.point_p.map(sc),
            point_q: k.point_q.map(sc),
            ..*k
        })
        .collect();
    let dom = DomainBox {
        min: sc(domain([1, 1, 1]).min),
        max: sc(domain([1, 1, 1]).max),
        rves: [2, 2, 2],
    };
    let r = homogenize(
        &input(&scaled, &ce, DVec3::ZERO),
        &dom,
        Inertia::Unavailable,
        &box_centre(),
    )
    .unwrap();
    let want = diag([-F / (4.0 * b * cc), -F / (4.0 * a * cc), -F / (4.0 * a * b)]);
    assert!(close(&r.s, &want, 1e-9 * F / (4.0 * a * b)));
}

#[test]
fn t4_uniform_field_face_schemes() {
    let (p, c) = lattice();
    let sp = -F / (4.0 * R * R);
    let tol = 1e-9 * sp.abs();
    // s = σ', m = 0, sym σ^Ω = s; F1: σ_mk = σ'_mk/N_m; F2: σ = σ'. The F1 ratios do not change
    // when Ω is scaled by 0.5 and 2 (whole lattice cells, so σ' is the same).
    for (scale, grid) in [(1.0, [2, 3, 1]), (0.5, [1, 3, 1]), (2.0, [2, 3, 1])] {
        let base = domain([1, 1, 1]);
        let lo = base.min;
        let dom = DomainBox {
            min: lo,
            max: lo + (base.max - base.min) * scale,
            rves: grid,
        };
        // The 2× box needs a bigger lattice: reuse the 8³ one at half the size instead.
        let dom = if scale > 1.0 { domain(grid) } else { dom };
        let r = homogenize(
            &input(&p, &c, DVec3::ZERO),
            &dom,
            Inertia::Unavailable,
            &box_centre(),
        )
        .unwrap();
        assert!(close(&r.s, &diag([sp; 3]), tol));
        assert!(
            r.m.iter()
                .flatten()
                .flatten()
                .all(|x| x.abs() < 1e-12 * sp.abs() * R)
        );
        assert!(close(&r.sigma_omega, &r.s, tol));
        let n = grid.map(|k| k as f64);
        assert!(close(
            &r.sigma_no_inertia_no_body_couple,
            &diag([sp / n[0], sp / n[1], sp / n[2]]),
            tol
        ));
    }
    let all = Options {
        faces: Faces::All,
        ..box_centre()
    };
    let r = homogenize(
        &input(&p, &c, DVec3::ZERO),
        &domain([2, 3, 1]),
        Inertia::Unavailable,
        &all,
    )
    .unwrap();
    assert!(close(
        &r.sigma_no_inertia_no_body_couple,
        &diag([sp; 3]),
        tol
    ));
    // F3 (neighbours) through the sampler: m = 0 in a uniform field, so σ = σ'.
    let spec = DomainSpec {
        name: "a".into(),
        min: domain([1, 1, 1]).min,
        max: domain([1, 1, 1]).max,
        rves: [2, 3, 1],
        options: Options {
            faces: Faces::Neighbours,
            ..box_centre()
        },
        a_xi: MicroAcceleration::CentralDifference,
        tracked: false,
    };
    let mut sampler = Sampler::new(vec![spec]).unwrap();
    assert!(
        sampler
            .push(0.0, &input(&p, &c, DVec3::ZERO))
            .unwrap()
            .is_empty()
    );
    let out = sampler.finish();
    assert!(close(
        &out[0].domains[0].stresses.sigma_no_inertia_no_body_couple,
        &diag([sp; 3]),
        tol
    ));
    // Uniform ρ' and symmetric ξ: the gravity couple vanishes.
    let g = homogenize(
        &input(&p, &c, DVec3::new(0.0, 0.0, -9.81)),
        &domain([2, 2, 2]),
        Inertia::Unavailable,
        &box_centre(),
    )
    .unwrap();
    assert!(close(
        &g.sigma_no_inertia,
        &g.sigma_no_inertia_no_body_couple,
        tol
    ));
}

#[test]
fn t5_single_rve_gives_sigma_equal_s_equal_sym_sigma_omega() {
    let (p, c) = lattice();
    for faces in [Faces::Boundary, Faces::All] {
        let opts = Options {
            faces,
            ..box_centre()
        };
        let r = homogenize(
            &input(&p, &c, DVec3::new(0.0, 0.0, -9.81)),
            &domain([1, 1, 1]),
            Inertia::Unavailable,
            &opts,
        )
        .unwrap();
        let tol = 1e-9 * r.s[0][0].abs();
        assert!(close(&r.sigma_no_inertia, &r.s, tol));
        assert!(close(&r.sigma_omega, &r.s, tol));
        assert!(r.m.iter().flatten().flatten().all(|x| *x == 0.0));
    }
}

/// A static gravity column: N_z layers of one RVE each; layer r carries σ'_zz = σ₀ + G ξ_z and
/// σ'_xx = σ'_yy = K₀ σ'_zz through one synthetic contact per axis, and mass ρ_b v.
fn column(
    nz: usize,
    sigma0: f64,
    grad: f64,
    k0: f64,
    rho_b: f64,
) -> (Vec<Particle>, Vec<Contact>, DomainBox) {
    let (lx, lz) = (4e-3, 8e-3);
    let h = lz / nz as f64;
    let v = lx * lx * h;
    let mut p = Vec::new();
    let mut c = Vec::new();
    for r in 0..nz {
        let zc = (r as f64 + 0.5) * h;
        let xi = zc - 0.5 * lz;
        let szz = sigma0 + grad * xi;
        let base = (r * 10) as u64;
        let centre = DVec3::new(0.5 * lx, 0.5 * lx, zc);
        // Particle pairs straddling the layer centre along each axis, 0.2 h apart.
        for (axis, s) in [(0, k0 * szz), (1, k0 * szz), (2, szz)] {
            let e = DVec3::AXES[axis];
            let arm = 0.2 * h;
            let (a, b) = (centre - e * (0.5 * arm), centre + e * (0.5 * arm));
            let id = base + 2 * axis as u64;
            p.push(particle(id, a, rho_b * v / 6.0));
            p.push(particle(id + 1, b, rho_b * v / 6.0));
            // b f = σ v along the axis: f = σ v / arm on p (negative = compression).
            c.push(Contact {
                p: id,
                q: id + 1,
                point: centre,
                point_p: Some(centre),
                point_q: Some(centre),
                force: e * (s * v / arm),
            });
        }
    }
    (
        p,
        c,
        DomainBox {
            min: DVec3::ZERO,
            max: DVec3::new(lx, lx, lz),
            rves: [1, 1, nz],
        },
    )
}

#[test]
fn t6_gravity_column() {
    let (sigma0, k0, rho_b, g) = (-1000.0, 0.5, 1600.0, 9.81);
    let grad = rho_b * g;
    for nz in [2usize, 3, 4] {
        let (p, c, dom) = column(nz, sigma0, grad, k0, rho_b);
        let inp = input(&p, &c, DVec3::new(0.0, 0.0, -g));
        let r = homogenize(&inp, &dom, Inertia::Unavailable, &box_centre()).unwrap();
        let lz = dom.max.z;
        let tol = 1e-9 * sigma0.abs();
        assert!((r.s[2][2] - sigma0).abs() < tol);
        let xi2 = lz * lz / 12.0 * (1.0 - 1.0 / (nz * nz) as f64);
        assert!((r.m[2][2][2] - grad * xi2).abs() < 1e-9 * grad * xi2);
        assert!((r.m[0][0][2] - k0 * grad * xi2).abs() < 1e-9 * grad * xi2);
        let pc = scalars::couple_mean(&r.m);
        assert!((pc[2] - (1.0 + 2.0 * k0) * grad * xi2 / 3.0).abs() < 1e-9 * grad * xi2);
        // Uniform ρ' and symmetric ξ: no gravity couple. F1: σ_zz = σ₀/N_z.
        assert!(close(
            &r.sigma_no_inertia,
            &r.sigma_no_inertia_no_body_couple,
            1e-9
        ));
        assert!((r.sigma_no_inertia[2][2] - sigma0 / nz as f64).abs() < tol);
        // m̂_zzz = G·(1/N_z)Σ|ξ_z|, G L_z/4 for N_z = 2.
        if nz == 2 {
            assert!((r.m_normalised[2][2][2] - grad * lz / 4.0).abs() < 1e-9 * grad * lz);
        }
        // Linear-momentum residual (F1 faces) = −ρ_b g V / N_z in z.
        let want = -rho_b * g * r.volume / nz as f64;
        assert!(
            (r.momentum_residual.z - want).abs() < 1e-9 * want.abs(),
            "{} vs {want}",
            r.momentum_residual.z
        );
    }
}

#[test]
fn t7_rigid_rotation_central_difference_is_exact_for_the_stencil() {
    // RVE centroids (mode B: one particle at each RVE centre) rotating rigidly about z through
    // c_α at rate Ω, sampled every h: a^ξ = −κ ξ⊥, κ = 2(1 − cos Ωh)/h².
    let (omega, h) = (40.0, 1e-3);
    let dom = DomainBox {
        min: DVec3::splat(-2e-3),
        max: DVec3::splat(2e-3),
        rves: [2, 2, 1],
    };
    let spec = DomainSpec {
        name: "spin".into(),
        min: dom.min,
        max: dom.max,
        rves: dom.rves,
        options: Options {
            xi: Xi::ParticleMean,
            ..Options::default()
        },
        a_xi: MicroAcceleration::CentralDifference,
        tracked: false,
    };
    let mut sampler = Sampler::new(vec![spec]).unwrap();
    let xi0 = [
        DVec3::new(-1e-3, -1e-3, 0.0),
        DVec3::new(1e-3, -1e-3, 0.0),
        DVec3::new(-1e-3, 1e-3, 0.0),
        DVec3::new(1e-3, 1e-3, 0.0),
    ];
    let mass = 1e-3;
    let mut out = Vec::new();
    // A tiny angle keeps every particle in its own RVE.
    for step in 0..3 {
        let q = glam::DQuat::from_rotation_z(omega * h * step as f64);
        let p: Vec<Particle> = xi0
            .iter()
            .enumerate()
            .map(|(i, x)| particle(i as u64, q * *x, mass))
            .collect();
        out.extend(
            sampler
                .push(step as f64 * h, &input(&p, &[], DVec3::ZERO))
                .unwrap(),
        );
    }
    let mid = &out[1].domains[0].stresses;
    let kappa = 2.0 * (1.0 - (omega * h).cos()) / (h * h);
    let v = mid.rves[0].volume;
    let rho = mass / v;
    let sig = mid.sigma.expect("middle sample has σ");
    let xx: f64 = mid.rves.iter().map(|r| r.xi.x * r.xi.x).sum::<f64>() / 4.0;
    let want = -kappa * rho * xx;
    assert!(
        (sig[0][0] - want).abs() <= 1e-12 * want.abs(),
        "{} vs {want}",
        sig[0][0]
    );
    assert!((sig[1][1] - want).abs() <= 1e-12 * want.abs());
    for (i, j) in [(0, 2), (2, 0), (1, 2), (2, 1), (2, 2)] {
        assert!(sig[i][j].abs() <= 1e-12 * want.abs());
    }
    assert!(
        out[0].domains[0]
            .unavailable
            .iter()
            .any(|(n, why)| n == "sigma" && why.contains("first"))
    );
}

#[test]
fn t8_translation_and_quarter_turns() {
    let (p, c) = lattice();
    // Irregular forces so every component is populated.
    let c: Vec<Contact> = c
        .iter()
        .enumerate()
        .map(|(i, k)| Contact {
            force: k.force + DVec3::new(0.1, -0.2, 0.3) * ((i % 7) as f64),
            ..*k
        })
        .collect();
    let opts = Options {
        contacts: ContactRule::ContactPoint,
        ..box_centre()
    };
    let dom = domain([2, 2, 2]);
    let base = homogenize(
        &input(&p, &c, DVec3::new(0.0, 0.0, -9.81)),
        &dom,
        Inertia::Unavailable,
        &opts,
    )
    .unwrap();
    // Translation (by a whole number of cells' worth that is exact in binary): unchanged.
    let t = DVec3::new(0.25, -0.5, 1.0);
    let pt: Vec<Particle> = p
        .iter()
        .map(|q| Particle {
            position: q.position + t,
            ..*q
        })
        .collect();
    let ct: Vec<Contact> = c
        .iter()
        .map(|k| Contact {
            point: k.point + t,
            point_p: k.point_p.map(|x| x + t),
            point_q: k.point_q.map(|x| x + t),
            ..*k
        })
        .collect();
    let dt = DomainBox {
        min: dom.min + t,
        max: dom.max + t,
        rves: dom.rves,
    };
    let moved = homogenize(
        &input(&pt, &ct, DVec3::new(0.0, 0.0, -9.81)),
        &dt,
        Inertia::Unavailable,
        &opts,
    )
    .unwrap();
    let scale = F / (R * R);
    assert!(close(&moved.s, &base.s, 1e-9 * scale));
    assert!(close(
        &moved.sigma_no_inertia,
        &base.sigma_no_inertia,
        1e-9 * scale
    ));
    // Quarter turn about z, x → y, y → −x, applied to everything (boxes map to boxes).
    let q = |x: DVec3| DVec3::new(-x.y, x.x, x.z);
    let pq: Vec<Particle> = p
        .iter()
        .map(|k| Particle {
            position: q(k.position),
            ..*k
        })
        .collect();
    let cq: Vec<Contact> = c
        .iter()
        .map(|k| Contact {
            point: q(k.point),
            point_p: k.point_p.map(q),
            point_q: k.point_q.map(q),
            force: q(k.force),
            ..*k
        })
        .collect();
    let (a, b) = (q(dom.min), q(dom.max));
    let dq = DomainBox {
        min: a.min(b),
        max: a.max(b),
        rves: [2, 2, 2],
    };
    let rot = homogenize(
        &input(&pq, &cq, DVec3::new(0.0, 0.0, -9.81)),
        &dq,
        Inertia::Unavailable,
        &opts,
    )
    .unwrap();
    let qm = [[0.0, -1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, 1.0]];
    let rotate = |t: &Tensor2| -> Tensor2 {
        std::array::from_fn(|i| {
            std::array::from_fn(|j| {
                let mut s = 0.0;
                for a in 0..3 {
                    for b in 0..3 {
                        s += qm[i][a] * qm[j][b] * t[a][b];
                    }
                }
                s
            })
        })
    };
    for (x, y) in [
        (&rot.s, &base.s),
        (&rot.sigma_omega, &base.sigma_omega),
        (&rot.sigma_no_inertia, &base.sigma_no_inertia),
    ] {
        assert!(close(x, &rotate(y), 1e-9 * scale));
        assert!((scalars::mean(x) - scalars::mean(y)).abs() < 1e-9 * scale);
        assert!((scalars::octahedral(x) - scalars::octahedral(y)).abs() < 1e-9 * scale);
    }
    assert!(
        (scalars::couple_octahedral(&rot.m) - scalars::couple_octahedral(&base.m)).abs()
            < 1e-9 * scale * R
    );
}

#[test]
fn t9_uniform_acceleration_lagrangian_versus_eulerian() {
    // A contact-free cloud accelerating uniformly: a tracked domain (moving with the grains)
    // sees a^ξ = 0; a fixed domain in particle-mean mode sees a^ξ = a₀ where membership holds.
    let a0 = DVec3::new(0.0, 0.0, -9.81);
    let h = 1e-3;
    let mass = 1e-4;
    let pts: Vec<DVec3> = (0..8)
        .map(|i| {
            DVec3::new(
                ((i & 1) as f64 - 0.5) * 2e-3,
                (((i >> 1) & 1) as f64 - 0.5) * 2e-3,
                (((i >> 2) & 1) as f64 - 0.5) * 2e-3,
            )
        })
        .collect();
    let spec = |name: &str, tracked| DomainSpec {
        name: name.into(),
        min: DVec3::splat(-2e-3),
        max: DVec3::splat(2e-3),
        rves: [2, 2, 2],
        options: Options {
            xi: Xi::ParticleMean,
            ..Options::default()
        },
        a_xi: MicroAcceleration::CentralDifference,
        tracked,
    };
    let mut sampler = Sampler::new(vec![spec("tracked", true), spec("fixed", false)]).unwrap();
    let mut out = Vec::new();
    for k in 0..3 {
        let t = k as f64 * h;
        let p: Vec<Particle> = pts
            .iter()
            .enumerate()
            .map(|(i, x)| particle(i as u64, *x + 0.5 * a0 * t * t, mass))
            .collect();
        out.extend(sampler.push(t, &input(&p, &[], DVec3::ZERO)).unwrap());
    }
    let tracked = out[1].domains[0].stresses.inertia.unwrap();
    assert!(tracked.iter().flatten().all(|x| x.abs() < 1e-15));
    let fixed = &out[1].domains[1].stresses;
    // Σ ρ' v ξ_m a_k with a = a₀: [m][z] = Σ m ξ_m (−9.81); ξ_z = ±1e-3 minus the drift.
    let want: f64 = fixed
        .rves
        .iter()
        .map(|r| r.rho * r.volume * r.xi.z * a0.z)
        .sum();
    let got = fixed.inertia.unwrap()[2][2];
    assert!((got - want).abs() <= 1e-9 * want.abs(), "{got} vs {want}");
}

#[test]
fn t10_three_sphere_stack_on_a_floor() {
    // d = m = g = 1: spheres at z = 0.5, 1.5, 2.5 on a floor at z = 0; contact forces 2, 1 and
    // the floor's 3. Love–Weber with the boundary arm gives V σ_zz = −Σ z_p m g = −4.5.
    let p: Vec<Particle> = (0..3)
        .map(|i| particle(i, DVec3::new(0.5, 0.5, 0.5 + i as f64), 1.0))
        .collect();
    let c = [
        Contact {
            p: 0,
            q: 1,
            point: DVec3::new(0.5, 0.5, 1.0),
            point_p: None,
            point_q: None,
            force: DVec3::new(0.0, 0.0, -2.0),
        },
        Contact {
            p: 1,
            q: 2,
            point: DVec3::new(0.5, 0.5, 2.0),
            point_p: None,
            point_q: None,
            force: DVec3::new(0.0, 0.0, -1.0),
        },
    ];
    let floor = [BoundaryContact {
        p: 0,
        point: DVec3::new(0.5, 0.5, 0.0),
        point_p: None,
        force: DVec3::new(0.0, 0.0, 3.0),
    }];
    let inp = SampleInput {
        particles: &p,
        contacts: &c,
        boundary_contacts: &floor,
        gravity: DVec3::new(0.0, 0.0, -1.0),
    };
    let dom = DomainBox {
        min: DVec3::ZERO,
        max: DVec3::new(1.0, 1.0, 3.0),
        rves: [1, 1, 1],
    };
    let opts = Options {
        contacts: ContactRule::ContactPoint,
        boundary_contacts: true,
        ..box_centre()
    };
    let r = homogenize(&inp, &dom, Inertia::Unavailable, &opts).unwrap();
    assert!((r.rves[0].rho - 1.0).abs() < 1e-15);
    assert!(
        (r.s[2][2] * r.volume + 4.5).abs() < 1e-9,
        "{}",
        r.s[2][2] * r.volume
    );
    assert!((r.sigma_omega[2][2] * r.volume + 4.5).abs() < 1e-9);
    // Without the wall term (paper mode) the floor contact is left out: −3.
    let paper = Options {
        boundary_contacts: false,
        ..opts
    };
    let r = homogenize(&inp, &dom, Inertia::Unavailable, &paper).unwrap();
    assert!((r.s[2][2] * r.volume + 3.0).abs() < 1e-9);
}

#[test]
fn t12_all_faces_divergence_vanishes_for_any_data() {
    let (mut p, mut c) = lattice();
    for (i, q) in p.iter_mut().enumerate() {
        let s = (i as f64 * 0.618).fract() - 0.5;
        q.position += DVec3::new(s, -s * 0.7, s * 0.3) * 0.2 * R;
    }
    for (i, k) in c.iter_mut().enumerate() {
        let s = (i as f64 * 0.377).fract();
        k.force = DVec3::new(-s, s * 0.3 - 0.1, 0.2 - s) * F;
        (k.point_p, k.point_q) = (None, None);
    }
    let opts = Options {
        faces: Faces::All,
        contacts: ContactRule::ContactPoint,
        ..Options::default()
    };
    let r = homogenize(
        &input(&p, &c, DVec3::ZERO),
        &domain([3, 2, 2]),
        Inertia::Unavailable,
        &opts,
    )
    .unwrap();
    let scale = r.s.iter().flatten().fold(0.0f64, |a, x| a.max(x.abs())) * r.volume;
    assert!(
        r.divergence
            .iter()
            .flatten()
            .all(|d| d.abs() <= 1e-12 * scale)
    );
}

#[test]
fn bad_inputs_give_errors_or_documented_results() {
    let (p, c) = lattice();
    let inp = input(&p, &c, DVec3::ZERO);
    let bad = DomainBox {
        min: DVec3::ONE,
        max: DVec3::ZERO,
        rves: [1, 1, 1],
    };
    assert!(
        homogenize(&inp, &bad, Inertia::Unavailable, &Options::default())
            .unwrap_err()
            .to_string()
            .contains("max > min")
    );
    let zero = DomainBox {
        rves: [0, 1, 1],
        ..domain([1, 1, 1])
    };
    assert!(homogenize(&inp, &zero, Inertia::Unavailable, &Options::default()).is_err());
    let unknown = [Contact {
        p: 1,
        q: 99_999,
        ..c[0]
    }];
    let e = homogenize(
        &input(&p, &unknown, DVec3::ZERO),
        &domain([1, 1, 1]),
        Inertia::Unavailable,
        &Options::default(),
    )
    .unwrap_err();
    assert!(e.to_string().contains("99999"));
    let nan = [Contact {
        force: DVec3::new(f64::NAN, 0.0, 0.0),
        ..c[0]
    }];
    assert!(
        homogenize(
            &input(&p, &nan, DVec3::ZERO),
            &domain([1, 1, 1]),
            Inertia::Unavailable,
            &Options::default()
        )
        .is_err()
    );
    let no_points = [Contact {
        point_p: None,
        ..c[0]
    }];
    assert!(
        homogenize(
            &input(&p, &no_points, DVec3::ZERO),
            &domain([1, 1, 1]),
            Inertia::Unavailable,
            &Options::default()
        )
        .is_err()
    );
    // An empty domain: ρ' = 0, ξ = 0 (particle mean), all stresses 0 — no NaN anywhere.
    let far = DomainBox {
        min: DVec3::splat(1.0),
        max: DVec3::splat(1.1),
        rves: [2, 2, 2],
    };
    let r = homogenize(
        &inp,
        &far,
        Inertia::ParticleAcceleration,
        &Options::default(),
    )
    .unwrap();
    assert!(r.rves.iter().all(|v| v.rho == 0.0 && v.xi == DVec3::ZERO));
    assert!(r.sigma.unwrap().iter().flatten().all(|x| *x == 0.0));
    assert!(
        r.m_normalised
            .iter()
            .flatten()
            .flatten()
            .all(|x| x.is_finite())
    );
}

#[test]
fn tracked_domain_follows_its_grains_with_the_initial_padding() {
    // Grains inside [0, 1]³ at the first sample (centres spanning [0.2, 0.7]) plus one outside;
    // later they all move by +0.5 in x and spread ×2 in z: the box is their bounding box padded
    // by the first sample's padding (0.2 below, 0.3 above on each axis).
    let pts = [
        DVec3::new(0.2, 0.2, 0.2),
        DVec3::new(0.7, 0.7, 0.7),
        DVec3::new(0.45, 0.3, 0.6),
    ];
    let outside = DVec3::new(2.0, 2.0, 2.0);
    let spec = DomainSpec {
        name: "cavity".into(),
        min: DVec3::ZERO,
        max: DVec3::ONE,
        rves: [2, 2, 2],
        options: box_centre(),
        a_xi: MicroAcceleration::ParticleAcceleration,
        tracked: true,
    };
    let mut sampler = Sampler::new(vec![spec]).unwrap();
    let make = |f: &dyn Fn(DVec3) -> DVec3| -> Vec<Particle> {
        let mut v: Vec<Particle> = pts
            .iter()
            .enumerate()
            .map(|(i, x)| particle(i as u64, f(*x), 1.0))
            .collect();
        v.push(particle(99, f(outside), 1.0));
        v
    };
    let first = make(&|x| x);
    let mut out = sampler.push(0.0, &input(&first, &[], DVec3::ZERO)).unwrap();
    let later = make(&|x| DVec3::new(x.x + 0.5, x.y, 2.0 * x.z));
    out.extend(sampler.push(0.1, &input(&later, &[], DVec3::ZERO)).unwrap());
    out.extend(sampler.finish());
    assert_eq!(out[0].domains[0].domain.min, DVec3::ZERO);
    assert_eq!(out[0].domains[0].domain.max, DVec3::ONE);
    let d = out[1].domains[0].domain;
    let want_min = DVec3::new(0.7, 0.2, 0.4) - DVec3::splat(0.2);
    let want_max = DVec3::new(1.2, 0.7, 1.4) + DVec3::splat(0.3);
    assert!(
        (d.min - want_min).length() < 1e-12 && (d.max - want_max).length() < 1e-12,
        "{d:?}"
    );
    let counts: Vec<usize> = out[1].domains[0]
        .stresses
        .rves
        .iter()
        .map(|r| r.particles)
        .collect();
    assert_eq!(
        out[1].domains[0].particles,
        3,
        "{counts:?} {:?}",
        later.iter().map(|p| p.position).collect::<Vec<_>>()
    );
}
