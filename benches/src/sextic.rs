//! The authors' closed-form contact detection (ELLIP3D `root6`, research/ellip3d.md §2.2), kept
//! as a **comparison only**: it is what `cargo xtask accuracy` times and measures the error of
//! against the project's common-normal kernel. Nothing in the engine uses it.
//!
//! Each grain is the quadric `F(x) = xᵀAx + b·x + c` (negative inside). The point of surface 2
//! deepest inside grain 1 in the algebraic sense minimises `F₁` on `F₂ = 0`: `∇F₁ + λ∇F₂ = 0`,
//! a linear system in `x` for fixed `λ`, solved by Cramer's rule as `x(λ) = N(λ)/d(λ)` (cubic
//! numerators, cubic determinant). `F₂(x(λ))·d² = 0` is a sextic in `λ`; its real roots come
//! from the eigenvalues of the balanced companion matrix (Hessenberg QR, 30 iterations per root,
//! as ELLIP3D's `zrhqr`/`hqr`). Of the real roots, the one with `|F₂| ≈ 0` and the lowest
//! `F₁ < 0` wins. The routine runs twice (1 into 2 and 2 into 1); the depth is the chord between
//! the two points and the normal its direction.
//!
//! Departures from ELLIP3D, all in its favour: the polynomial is built by polynomial arithmetic
//! on the adjugate (not 1 800 lines of expanded formulas), the companion matrix is 6×6 on the
//! stack (ELLIP3D heap-allocates 50×50 on every call), the pair is shifted and scaled to unit
//! size first so that the tolerances are relative (ELLIP3D's are absolute, 1e-12 m²).

// The eigenvalue routines keep Numerical Recipes' 1-based index arithmetic, line for line, so
// that they can be checked against the original.
#![allow(clippy::needless_range_loop)]

use glam::{DMat3, DVec3};
use micromorph_geometry::Ellipsoid;

/// A polynomial in λ of degree ≤ 6, lowest coefficient first.
type Poly = [f64; 7];

fn mul(p: &Poly, q: &Poly) -> Poly {
    let mut r = [0.0; 7];
    for (i, &pi) in p.iter().enumerate() {
        if pi == 0.0 {
            continue;
        }
        for (j, &qj) in q.iter().enumerate().take(7 - i) {
            r[i + j] += pi * qj;
        }
    }
    r
}

fn add(p: &Poly, q: &Poly) -> Poly {
    std::array::from_fn(|k| p[k] + q[k])
}

fn scale(p: &Poly, s: f64) -> Poly {
    p.map(|c| c * s)
}

/// A grain as the quadric `xᵀAx + b·x + c` in the pair's scaled frame (dimensionless).
#[derive(Clone, Copy, Debug)]
struct Quadric {
    a: DMat3,
    b: DVec3,
    c: f64,
}

impl Quadric {
    fn new(e: &Ellipsoid, origin: DVec3, unit: f64) -> Quadric {
        let r = e.rotation();
        let inv = (e.semi_axes() / unit).map(|s| 1.0 / (s * s));
        let a = r * DMat3::from_diagonal(inv) * r.transpose();
        let x0 = (e.center() - origin) / unit;
        Quadric {
            a,
            b: -2.0 * (a * x0),
            c: x0.dot(a * x0) - 1.0,
        }
    }

    fn eval(&self, x: DVec3) -> f64 {
        x.dot(self.a * x) + self.b.dot(x) + self.c
    }
}

/// The sextic `F₂(x(λ))·det(λ)²` and the pieces that turn a root back into a point.
struct Sextic {
    poly: Poly,
    numer: [Poly; 3],
    det: Poly,
}

fn sextic(f1: &Quadric, f2: &Quadric) -> Sextic {
    // M(λ) = 2A₁ + 2λA₂ (the Hessian of F₁ + λF₂); g(λ) = b₁ + λb₂.
    let m = |i: usize, j: usize| -> Poly {
        let mut p = [0.0; 7];
        p[0] = 2.0 * f1.a.col(j)[i];
        p[1] = 2.0 * f2.a.col(j)[i];
        p
    };
    let g = |i: usize| -> Poly {
        let mut p = [0.0; 7];
        p[0] = f1.b[i];
        p[1] = f2.b[i];
        p
    };
    let minor = |a: (usize, usize), b: (usize, usize), c: (usize, usize), d: (usize, usize)| {
        add(
            &mul(&m(a.0, a.1), &m(b.0, b.1)),
            &scale(&mul(&m(c.0, c.1), &m(d.0, d.1)), -1.0),
        )
    };
    // The adjugate, adj[i][j] = cofactor(j, i): quadratic in λ.
    let adj = [
        [
            minor((1, 1), (2, 2), (1, 2), (2, 1)),
            minor((0, 2), (2, 1), (0, 1), (2, 2)),
            minor((0, 1), (1, 2), (0, 2), (1, 1)),
        ],
        [
            minor((1, 2), (2, 0), (1, 0), (2, 2)),
            minor((0, 0), (2, 2), (0, 2), (2, 0)),
            minor((0, 2), (1, 0), (0, 0), (1, 2)),
        ],
        [
            minor((1, 0), (2, 1), (1, 1), (2, 0)),
            minor((0, 1), (2, 0), (0, 0), (2, 1)),
            minor((0, 0), (1, 1), (0, 1), (1, 0)),
        ],
    ];
    let det = add(
        &add(&mul(&m(0, 0), &adj[0][0]), &mul(&m(0, 1), &adj[1][0])),
        &mul(&m(0, 2), &adj[2][0]),
    );
    // N = −adj·g (cubic), x(λ) = N/det.
    let numer: [Poly; 3] = std::array::from_fn(|i| {
        let mut s = [0.0; 7];
        for (j, a) in adj[i].iter().enumerate() {
            s = add(&s, &mul(a, &g(j)));
        }
        scale(&s, -1.0)
    });
    // F₂(N/d)·d² = NᵀA₂N + d·(b₂·N) + c₂·d².
    let mut poly = scale(&mul(&det, &det), f2.c);
    for i in 0..3 {
        poly = add(&poly, &scale(&mul(&det, &numer[i]), f2.b[i]));
        for j in 0..3 {
            poly = add(&poly, &scale(&mul(&numer[i], &numer[j]), f2.a.col(j)[i]));
        }
    }
    Sextic { poly, numer, det }
}

fn eval(p: &Poly, x: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, &c| acc * x + c)
}

/// Balances a matrix (Parlett–Reinsch, radix 2), 1-based indices `1..=n` as in Numerical Recipes.
fn balance(a: &mut [[f64; 7]; 7], n: usize) {
    const RADIX: f64 = 2.0;
    let mut done = false;
    while !done {
        done = true;
        for i in 1..=n {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (1..=n).filter(|&j| j != i) {
                c += a[j][i].abs();
                r += a[i][j].abs();
            }
            if c == 0.0 || r == 0.0 {
                continue;
            }
            let s = c + r;
            let mut f = 1.0;
            let mut g = r / RADIX;
            while c < g {
                f *= RADIX;
                c *= RADIX * RADIX;
            }
            g = r * RADIX;
            while c > g {
                f /= RADIX;
                c /= RADIX * RADIX;
            }
            if (c + r) / f < 0.95 * s {
                done = false;
                for j in 1..=n {
                    a[i][j] /= f;
                    a[j][i] *= f;
                }
            }
        }
    }
}

/// Eigenvalues of an upper Hessenberg matrix by the Francis double-shift QR (Numerical Recipes'
/// `hqr`, 1-based). Returns `None` when a root needs more than 30 iterations, as ELLIP3D.
#[allow(clippy::many_single_char_names)]
fn hqr(a: &mut [[f64; 7]; 7], n: usize) -> Option<([f64; 7], [f64; 7])> {
    let (mut wr, mut wi) = ([0.0; 7], [0.0; 7]);
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in (i.max(2) - 1)..=n {
            anorm += a[i][j].abs();
        }
    }
    let mut nn = n;
    let mut t = 0.0;
    while nn >= 1 {
        let mut its = 0;
        loop {
            let mut l = nn;
            while l >= 2 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[nn][nn];
            if l == nn {
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
            } else {
                let mut y = a[nn - 1][nn - 1];
                let mut w = a[nn][nn - 1] * a[nn - 1][nn];
                if l == nn - 1 {
                    let p = 0.5 * (y - x);
                    let q = p * p + w;
                    let mut z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        z = p + z.copysign(p);
                        wr[nn - 1] = x + z;
                        wr[nn] = x + z;
                        if z != 0.0 {
                            wr[nn] = x - w / z;
                        }
                        wi[nn - 1] = 0.0;
                        wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = x + p;
                        wr[nn] = x + p;
                        wi[nn - 1] = -z;
                        wi[nn] = z;
                    }
                    nn = nn.saturating_sub(2);
                } else {
                    if its == 30 {
                        return None;
                    }
                    if its == 10 || its == 20 {
                        t += x;
                        for i in 1..=nn {
                            a[i][i] -= x;
                        }
                        let s = a[nn][nn - 1].abs() + a[nn - 1][nn - 2].abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    let (mut p, mut q, mut r, mut z);
                    let mut m = nn - 2;
                    loop {
                        z = a[m][m];
                        r = x - z;
                        let s = y - z;
                        p = (r * s - w) / a[m + 1][m] + a[m][m + 1];
                        q = a[m + 1][m + 1] - z - r - s;
                        r = a[m + 2][m + 1];
                        let s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in (m + 2)..=nn {
                        a[i][i - 2] = 0.0;
                        if i != m + 2 {
                            a[i][i - 3] = 0.0;
                        }
                    }
                    for k in m..nn {
                        if k != m {
                            p = a[k][k - 1];
                            q = a[k + 1][k - 1];
                            r = if k != nn - 1 { a[k + 2][k - 1] } else { 0.0 };
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        let s = (p * p + q * q + r * r).sqrt().copysign(p);
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a[k][k - 1] = -a[k][k - 1];
                                }
                            } else {
                                a[k][k - 1] = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nn {
                                p = a[k][j] + q * a[k + 1][j];
                                if k != nn - 1 {
                                    p += r * a[k + 2][j];
                                    a[k + 2][j] -= p * z;
                                }
                                a[k + 1][j] -= p * y;
                                a[k][j] -= p * x;
                            }
                            for i in l..=nn.min(k + 3) {
                                p = x * a[i][k] + y * a[i][k + 1];
                                if k != nn - 1 {
                                    p += z * a[i][k + 2];
                                    a[i][k + 2] -= p * r;
                                }
                                a[i][k + 1] -= p * q;
                                a[i][k] -= p;
                            }
                        }
                    }
                }
            }
            if nn < 2 || l + 1 >= nn {
                break;
            }
        }
    }
    Some((wr, wi))
}

/// The real roots of `p` (relative coefficient cut-off 1e-12, imaginary parts below 1e-8·|λ|
/// counted as real). `None` if the QR iteration fails.
fn real_roots(p: &Poly) -> Option<Vec<f64>> {
    let big = p.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    let order = (0..7).rev().find(|&k| p[k].abs() > 1e-12 * big)?;
    if order == 0 {
        return Some(vec![]);
    }
    let mut h = [[0.0; 7]; 7];
    for k in 1..=order {
        h[1][k] = -p[order - k] / p[order];
        if k != order {
            h[k + 1][k] = 1.0;
        }
    }
    balance(&mut h, order);
    let (wr, wi) = hqr(&mut h, order)?;
    Some(
        (1..=order)
            .filter(|&k| wi[k].abs() <= 1e-8 * wr[k].abs().max(1.0))
            .map(|k| wr[k])
            .collect(),
    )
}

/// The point of surface 2 deepest inside grain 1 (ELLIP3D's `root6(F1, F2)`), scaled frame.
fn deepest(f1: &Quadric, f2: &Quadric) -> Option<DVec3> {
    let s = sextic(f1, f2);
    let mut best: Option<(f64, DVec3)> = None;
    for lambda in real_roots(&s.poly)? {
        let d = eval(&s.det, lambda);
        if d.abs() <= 1e-12 {
            continue;
        }
        let x = DVec3::new(
            eval(&s.numer[0], lambda),
            eval(&s.numer[1], lambda),
            eval(&s.numer[2], lambda),
        ) / d;
        let (itself, within) = (f2.eval(x), f1.eval(x));
        if itself.abs() < 1e-8 && within < 0.0 && best.is_none_or(|(f, _)| within < f) {
            best = Some((within, x));
        }
    }
    best.map(|(_, x)| x)
}

/// The closed-form result for one pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SexticContact {
    /// Chord length between the two algebraically deepest points (m).
    pub depth: f64,
    /// Unit chord from the point on grain 1 to the point on grain 2 (ELLIP3D's normal, 1 → 2).
    pub normal: DVec3,
    /// Midpoint of the chord, where ELLIP3D applies the forces (m).
    pub point: DVec3,
}

/// ELLIP3D's contact detection for two grains: `None` when either sextic solve finds no accepted
/// root (no contact, or one of the method's failure modes of research/ellip3d.md §2.2).
pub fn contact(e1: &Ellipsoid, e2: &Ellipsoid) -> Option<SexticContact> {
    let origin = 0.5 * (e1.center() + e2.center());
    let unit = e1.bounding_radius().max(e2.bounding_radius());
    let (f1, f2) = (
        Quadric::new(e1, origin, unit),
        Quadric::new(e2, origin, unit),
    );
    let on2 = deepest(&f1, &f2)?;
    let on1 = deepest(&f2, &f1)?;
    let chord = on2 - on1;
    let depth = chord.length() * unit;
    // ELLIP3D: n from point1 (on 1) toward point2 (on 2) would point into grain 1 for an overlap;
    // its `n = normalize(point1 − point2)` points from 1 to 2 because point1 lies inside 2.
    let normal = (on1 - on2).normalize_or_zero();
    Some(SexticContact {
        depth,
        normal,
        point: origin + 0.5 * (on1 + on2) * unit,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use micromorph_geometry::{SolverOptions, ellipsoid_ellipsoid};
    use micromorph_testkit::{Rng, samples};

    #[test]
    fn spheres_give_the_centre_line_overlap() {
        let e1 = Ellipsoid::sphere(DVec3::ZERO, 1e-3).unwrap();
        let dir = DVec3::new(1.0, 2.0, -0.5).normalize();
        let e2 = Ellipsoid::sphere(dir * 2.2e-3, 1.3e-3).unwrap();
        let c = contact(&e1, &e2).expect("overlapping spheres");
        assert!((c.depth - 0.1e-3).abs() < 1e-12, "{}", c.depth);
        assert!(c.normal.dot(dir) > 1.0 - 1e-12);
        // The chord runs from 2's surface point at 1.0 − 0.1 … to 1's at 1.0 mm along dir.
        assert!((c.point - dir * 0.95e-3).length() < 1e-12);
    }

    #[test]
    fn separated_grains_have_no_contact() {
        let e1 = Ellipsoid::new(
            DVec3::ZERO,
            DQuat::IDENTITY,
            DVec3::new(2e-3, 1.6e-3, 1.2e-3),
        );
        let e2 = Ellipsoid::new(
            DVec3::new(4.1e-3, 0.0, 0.0),
            DQuat::from_rotation_z(0.3),
            DVec3::new(2e-3, 1.6e-3, 1.2e-3),
        );
        assert_eq!(contact(&e1.unwrap(), &e2.unwrap()), None);
    }

    #[test]
    fn companion_roots_solve_the_polynomial() {
        // (λ−1)(λ+2)(λ−0.5)(λ²+1)(λ−3): four real roots, one complex pair.
        let mut p: Poly = [1.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        for r in [1.0, -2.0, 0.5, 3.0] {
            p = mul(&p, &[-r, 1.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        }
        p = mul(&p, &[1.0, 0.0, 1.0, 0.0, 0.0, 0.0, 0.0]);
        let mut roots = real_roots(&p).unwrap();
        roots.sort_by(f64::total_cmp);
        let want = [-2.0, 0.5, 1.0, 3.0];
        assert_eq!(roots.len(), 4, "{roots:?}");
        for (r, w) in roots.iter().zip(want) {
            assert!((r - w).abs() < 1e-12, "{roots:?}");
        }
    }

    #[test]
    fn ellipsoid_depth_is_close_to_the_common_normal_depth_at_small_overlaps() {
        // The chord between algebraically deepest points is not the common-normal depth, but
        // the two agree to first order as the overlap goes to zero: within 20 % at 1e-3 ℓ.
        let mut rng = Rng::new(5);
        for _ in 0..50 {
            let (a1, a2) = (
                samples::project_axes(&mut rng),
                samples::project_axes(&mut rng),
            );
            let ell = a1.z.min(a2.z);
            let p = samples::touching_pair(&mut rng, a1, a2, 1e-3 * ell);
            let ours = ellipsoid_ellipsoid(&p.body1, &p.body2, None, &SolverOptions::exact_gap());
            let c = contact(&p.body1, &p.body2).expect("overlapping pair");
            assert!(
                (c.depth - ours.depth).abs() < 0.2 * ours.depth,
                "{} vs {}",
                c.depth,
                ours.depth
            );
            assert!(c.normal.dot(ours.normal) > 0.9);
        }
    }
}
