//! An independent reference for ellipsoid–ellipsoid contact.
//!
//! It shares no code with the solver in `micromorph-geometry`: it rebuilds the shape matrices from
//! semi-axes and quaternions in double-double arithmetic, finds the basin of the global minimum
//! of `δ(n) = √(nᵀM₁n) + √(nᵀM₂n) − n·(c₂ − c₁)` by a dense Fibonacci-sphere scan plus the centre
//! line and the body axes (no warm start, no line search, no tolerances to tune), and polishes
//! each candidate by Newton iterations in double-double until the step is below 1e-28 rad. The
//! result is exact to far below f64 round-off, so any difference is the solver's error.

use glam::{DQuat, DVec3};
use micromorph_geometry::Ellipsoid;

use crate::dd::{Dd, M3, V3};

/// A local minimum of `δ` on the unit sphere.
#[derive(Clone, Copy, Debug)]
pub struct LocalMin {
    /// Signed depth `δ` there (m), rounded from double-double.
    pub depth: f64,
    /// The unit normal (from body 1 to body 2).
    pub normal: DVec3,
    /// Midpoint of the two surface points (m).
    pub point: DVec3,
    /// Smallest eigenvalue of the tangential Hessian (m); > 0 for a strict minimum.
    pub hessian_min: f64,
    /// Largest eigenvalue of the tangential Hessian (m).
    pub hessian_max: f64,
}

/// The reference answer: the global minimum and every distinct local minimum found.
#[derive(Clone, Debug)]
pub struct Reference {
    /// Signed depth of the global minimum (m).
    pub depth: f64,
    /// Its normal.
    pub normal: DVec3,
    /// Its contact point (midpoint of the surface points, m).
    pub point: DVec3,
    /// All distinct local minima found, deepest-first by `δ` (the global one first).
    pub minima: Vec<LocalMin>,
}

struct Problem {
    m1: M3,
    m2: M3,
    d: V3,
    c1: V3,
}

fn shape_dd(q: DQuat, axes: DVec3) -> M3 {
    let (w, x, y, z) = (
        Dd::from_f64(q.w),
        Dd::from_f64(q.x),
        Dd::from_f64(q.y),
        Dd::from_f64(q.z),
    );
    let norm2 = w * w + x * x + y * y + z * z;
    let two = Dd::from_f64(2.0) / norm2;
    let one = Dd::from_f64(1.0);
    // Rotation body → world of the normalised quaternion.
    let r = [
        [
            one - two * (y * y + z * z),
            two * (x * y - w * z),
            two * (x * z + w * y),
        ],
        [
            two * (x * y + w * z),
            one - two * (x * x + z * z),
            two * (y * z - w * x),
        ],
        [
            two * (x * z - w * y),
            two * (y * z + w * x),
            one - two * (x * x + y * y),
        ],
    ];
    let a2 = axes.to_array().map(|a| Dd::from_f64(a) * Dd::from_f64(a));
    let mut m = M3::default();
    for i in 0..3 {
        for j in 0..3 {
            let mut s = Dd::ZERO;
            for k in 0..3 {
                s = s + r[i][k] * a2[k] * r[j][k];
            }
            m.0[i][j] = s;
        }
    }
    m
}

impl Problem {
    fn new(e1: &Ellipsoid, e2: &Ellipsoid) -> Self {
        let c1 = V3::from_f64(e1.center().to_array());
        let c2 = V3::from_f64(e2.center().to_array());
        Problem {
            m1: shape_dd(e1.orientation(), e1.semi_axes()),
            m2: shape_dd(e2.orientation(), e2.semi_axes()),
            d: c2.minus(c1),
            c1,
        }
    }

    fn delta_f64(&self, n: DVec3) -> f64 {
        let nn = V3::from_f64(n.to_array());
        (self.m1.mul(nn).dot(nn).sqrt() + self.m2.mul(nn).dot(nn).sqrt() - nn.dot(self.d)).to_f64()
    }

    /// Newton polishing in double-double from `n0`; `None` if it does not settle.
    fn polish(&self, n0: DVec3) -> Option<LocalMin> {
        let mut n = V3::from_f64(n0.to_array()).normalize();
        let one = Dd::from_f64(1.0);
        for _ in 0..400 {
            let a1 = self.m1.mul(n);
            let a2 = self.m2.mul(n);
            let s1 = a1.dot(n).sqrt();
            let s2 = a2.dot(n).sqrt();
            let u1 = a1.scale(one / s1);
            let u2 = a2.scale(one / s2);
            let delta = s1 + s2 - n.dot(self.d);
            let g3 = u1.plus(u2).minus(self.d);
            let (t1, t2) = basis(n);
            let g = [t1.dot(g3), t2.dot(g3)];
            let w =
                |m: &M3, u: V3, s: Dd, a: V3, b: V3| (m.mul(b).dot(a) - u.dot(a) * u.dot(b)) / s;
            let h11 = w(&self.m1, u1, s1, t1, t1) + w(&self.m2, u2, s2, t1, t1) - delta;
            let h12 = w(&self.m1, u1, s1, t1, t2) + w(&self.m2, u2, s2, t1, t2);
            let h22 = w(&self.m1, u1, s1, t2, t2) + w(&self.m2, u2, s2, t2, t2) - delta;
            let (h11f, h12f, h22f) = (h11.to_f64(), h12.to_f64(), h22.to_f64());
            let tr = 0.5 * (h11f + h22f);
            let disc = (0.25 * (h11f - h22f).powi(2) + h12f * h12f).sqrt();
            let gn = (g[0] * g[0] + g[1] * g[1]).sqrt().to_f64();
            let scale = (s1 + s2).to_f64();
            let step: [Dd; 2] = if tr - disc > 0.0 {
                let det = h11 * h22 - h12 * h12;
                [
                    -(h22 * g[0] - h12 * g[1]) / det,
                    -(h11 * g[1] - h12 * g[0]) / det,
                ]
            } else {
                // Not convex here: a short steepest-descent step.
                let f = Dd::from_f64(-0.05 / gn.max(1e-300));
                [g[0] * f, g[1] * f]
            };
            let len = (step[0] * step[0] + step[1] * step[1]).sqrt().to_f64();
            let cap = if len > 0.3 { 0.3 / len } else { 1.0 };
            let capd = Dd::from_f64(cap);
            n = n
                .plus(t1.scale(step[0] * capd))
                .plus(t2.scale(step[1] * capd))
                .normalize();
            if len < 1e-28 || gn < 1e-30 * scale {
                let point = self
                    .c1
                    .plus(u1.plus(self.d.minus(u2)).scale(Dd::from_f64(0.5)));
                let nf = n.to_f64();
                return Some(LocalMin {
                    depth: delta.to_f64(),
                    normal: DVec3::from_array(nf),
                    point: DVec3::from_array(point.to_f64()),
                    hessian_min: tr - disc,
                    hessian_max: tr + disc,
                });
            }
        }
        None
    }
}

fn basis(n: V3) -> (V3, V3) {
    let nf = DVec3::from_array(n.to_f64());
    let (a, _) = nf.any_orthonormal_pair();
    let a = V3::from_f64(a.to_array());
    let t1 = a.minus(n.scale(n.dot(a))).normalize();
    let (x, y) = (n.0, t1.0);
    let t2 = V3([
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    ]);
    (t1, t2)
}

/// Number of scan directions of the global search.
pub const SCAN_DIRECTIONS: usize = 6000;

/// The reference contact of two ellipsoids: global minimum of `δ` and all local minima found.
pub fn contact(e1: &Ellipsoid, e2: &Ellipsoid) -> Reference {
    let p = Problem::new(e1, e2);
    let mut starts: Vec<(f64, DVec3)> = fibonacci(SCAN_DIRECTIONS)
        .map(|n| (p.delta_f64(n), n))
        .collect();
    starts.sort_by(|a, b| a.0.total_cmp(&b.0));
    starts.truncate(12);
    let d = e2.center() - e1.center();
    if let Some(n) = d.try_normalize() {
        starts.push((0.0, n));
    }
    for r in [e1.rotation(), e2.rotation()] {
        for axis in [r.x_axis, r.y_axis, r.z_axis] {
            starts.push((0.0, axis));
            starts.push((0.0, -axis));
        }
    }
    let mut minima: Vec<LocalMin> = Vec::new();
    for (_, n) in starts {
        if let Some(m) = p.polish(n)
            && m.hessian_min > 0.0
            && minima.iter().all(|o| o.normal.dot(m.normal) < 1.0 - 1e-12)
        {
            minima.push(m);
        }
    }
    minima.sort_by(|a, b| a.depth.total_cmp(&b.depth));
    let best = minima[0];
    Reference {
        depth: best.depth,
        normal: best.normal,
        point: best.point,
        minima,
    }
}

/// The local minimum of `δ` reached by double-double Newton from `n0` (used to check a solver
/// answer against the exact stationary point of its own basin).
pub fn polish(e1: &Ellipsoid, e2: &Ellipsoid, n0: DVec3) -> Option<LocalMin> {
    Problem::new(e1, e2).polish(n0)
}

/// `count` nearly uniform unit directions (Fibonacci sphere).
pub fn fibonacci(count: usize) -> impl Iterator<Item = DVec3> {
    let golden = std::f64::consts::PI * (3.0 - 5f64.sqrt());
    (0..count).map(move |i| {
        let z = 1.0 - (2.0 * i as f64 + 1.0) / count as f64;
        let r = (1.0 - z * z).sqrt();
        let phi = golden * i as f64;
        DVec3::new(r * phi.cos(), r * phi.sin(), z)
    })
}

/// Reference depth of an ellipsoid against the plane through `point` with unit normal `normal`
/// into the free side, in double-double: `√(mᵀMm) − (c − q)·m`.
pub fn plane_depth(e: &Ellipsoid, point: DVec3, normal: DVec3) -> f64 {
    let m = shape_dd(e.orientation(), e.semi_axes());
    let n = V3::from_f64(normal.to_array()).normalize();
    let rel = V3::from_f64(e.center().to_array()).minus(V3::from_f64(point.to_array()));
    (m.mul(n).dot(n).sqrt() - rel.dot(n)).to_f64()
}
