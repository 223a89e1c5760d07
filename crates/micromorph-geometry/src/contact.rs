//! Ellipsoid–ellipsoid contact by the common-normal iteration.
//!
//! # The method
//!
//! Ellipsoid *i* has centre `cᵢ` and world shape matrix `Mᵢ`; its support function is
//! `hᵢ(n) = n·cᵢ + σᵢ(n)` with `σᵢ(n) = √(nᵀMᵢn)`, and `sᵢ(n) = cᵢ + Mᵢn/σᵢ` is the surface point
//! whose outward normal is `n`. For a unit direction `n` pointing from body 1 towards body 2 let
//!
//! ```text
//! δ(n) = σ₁(n) + σ₂(n) − n·(c₂ − c₁)
//! ```
//!
//! This is the support function of the Minkowski difference `B₁ ⊖ B₂` in direction `n`, so:
//!
//! * `δ(n) < 0` for **any** `n` proves that the plane with normal `n` separates the bodies. One
//!   evaluation costs two quadratic forms and two square roots; it is tried first, with the warm
//!   start direction, and after every step (exact cheap rejection).
//! * The minimum of `δ` over the unit sphere is the signed distance: the penetration depth (the
//!   shortest translation that separates the bodies) when positive, minus the gap when negative.
//!   One smooth function covers approach, touching and overlap.
//! * Its stationary points are exactly the common-normal pairs: the tangential gradient is
//!   `P(p₁ − p₂)` with `p₁ = s₁(n)`, `p₂ = s₂(−n)` and `P = I − nnᵀ`, so `∇δ = 0` means `p₁ − p₂ ∥ n`
//!   with anti-parallel surface normals.
//!
//! The tangential Hessian is `W₁ + W₂ − δ I₂`, where `Wᵢ = (Mᵢ − uᵢuᵢᵀ)/σᵢ` (`uᵢ = Mᵢn/σᵢ`) is the
//! radius-of-curvature tensor of surface *i* at its point. The solver takes **minimising** Newton
//! steps on the sphere: a Newton step when the Hessian is positive definite, otherwise a
//! Levenberg–Marquardt step with the Hessian shifted to be positive definite; every step is capped
//! in angle and must pass an Armijo decrease test (backtracking otherwise). Plain Newton on the
//! common-normal *equations* converges to saddles or far-side solutions for elongated bodies;
//! minimising `δ` does not, because every accepted step lowers it.
//!
//! Starting direction: the previous step's normal when the caller has one (warm start, typically
//! one or two Newton steps); for a new pair the best (smallest `δ`) of the centre line and the
//! six body axes signed towards the other body — seven cheap evaluations that put the iteration
//! into the right basin for elongated or crossed bodies.
//!
//! Convergence: the iteration stops when a step turns the normal by less than
//! [`SolverOptions::angle_tolerance`] (dimensionless), so no tolerance depends on units.
//! Coordinates are taken relative to `c₁`; the depth is reported as `δ(n)` at the final normal,
//! never as `|p₁ − p₂|`, which would lose its sign and most of its digits in grazing contacts.
//! Since `δ` is stationary there, its error is second order in the normal error.
//!
//! # Failure modes and how they are handled
//!
//! * **Several common normals.** Deep overlaps of elongated bodies (tip to tip, crossed) can have
//!   several local minima of `δ`. The solver returns the minimum reached by monotone descent from
//!   its start: with a warm start this is the solution continuous with the previous step, so the
//!   force direction does not jump between branches; for a new pair it is the basin of the best
//!   start direction, which in shallow contacts is the global minimum (the true signed distance).
//! * **Indefinite Hessian** (`δ` larger than a principal radius sum, very deep overlaps): handled
//!   by the Levenberg–Marquardt shift and the line search.
//! * **No convergence within [`SolverOptions::max_iterations`]**: the last iterate is returned
//!   with [`ContactStatus::NotConverged`]; all values are still finite. Callers count these.
//! * **Coincident centres**: the centre line is undefined; the body axes still give starts.
//!
//! Inputs are validated by [`Ellipsoid::new`](crate::Ellipsoid::new) (finite, semi-axes and
//! coordinates within `[1e-30, 1e30]` m), inside which no intermediate overflows: every result
//! is finite.

use glam::{DMat3, DVec3};

use crate::Ellipsoid;
use crate::ellipsoid::near_unit_scale;

/// Tuning of the common-normal iteration. The defaults are the engine's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SolverOptions {
    /// Converged when a Newton step turns the normal by less than this angle (rad).
    pub angle_tolerance: f64,
    /// Iteration cap; past it the result is flagged [`ContactStatus::NotConverged`].
    pub max_iterations: u32,
    /// Largest rotation of the normal in one step (rad).
    pub max_step: f64,
    /// Return [`ContactStatus::Separated`] as soon as some direction proves the bodies apart
    /// (the engine's cheap rejection). When false the gap is resolved exactly.
    pub stop_when_separated: bool,
}

impl Default for SolverOptions {
    fn default() -> Self {
        SolverOptions {
            angle_tolerance: 1e-10,
            max_iterations: 50,
            max_step: 0.5,
            stop_when_separated: true,
        }
    }
}

impl SolverOptions {
    /// Angle tolerance (rad) of [`SolverOptions::dem`].
    pub const DEM_ANGLE_TOLERANCE: f64 = 1e-6;

    /// The options of a DEM step (the engine's and the scenarios' default): the default's
    /// with an angle tolerance of 1e-6 rad instead of 1e-10. A contact normal turns by
    /// ~1e-5–1e-4 rad per step, and at 1e-6 rad the depth is still exact to ~1e-12 of the
    /// minor semi-axis and the normal to ~1e-6 rad, while a warm solve often needs one Newton
    /// step instead of two (16–19 % faster on settled ellipsoid beds; docs/accuracy.md,
    /// "The tolerance of a DEM run"). [`SolverOptions::default`] keeps the kernel's accuracy
    /// contract, 1e-10 rad.
    pub fn dem() -> Self {
        SolverOptions {
            angle_tolerance: Self::DEM_ANGLE_TOLERANCE,
            ..Self::default()
        }
    }

    /// Options that resolve gaps exactly instead of stopping at the first separating direction.
    pub fn exact_gap() -> Self {
        SolverOptions {
            stop_when_separated: false,
            ..Self::default()
        }
    }
}

/// How a contact result was obtained.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum ContactStatus {
    /// The common-normal iteration converged.
    Converged,
    /// A closed form applied (sphere pair, plane wall).
    ClosedForm,
    /// A separating direction was found and the solve stopped early. `depth` is then negative
    /// and an upper bound of the signed distance (the true gap is at least `−depth`); the
    /// curvature fields are zero.
    Separated,
    /// The iteration cap was reached. All fields hold the last (finite) iterate.
    NotConverged,
}

impl ContactStatus {
    /// A short lowercase name for files and logs.
    pub fn as_str(&self) -> &'static str {
        match self {
            ContactStatus::Converged => "converged",
            ContactStatus::ClosedForm => "closed_form",
            ContactStatus::Separated => "separated",
            ContactStatus::NotConverged => "not_converged",
        }
    }
}

/// The geometry of one contact (world frame, metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactGeometry {
    /// Signed depth: `> 0` overlap, `< 0` gap (m).
    pub depth: f64,
    /// Unit common normal, from body 1 towards body 2 (into the wall for a plane).
    pub normal: DVec3,
    /// Surface point of body 1 whose outward normal is `normal` (m).
    pub point1: DVec3,
    /// Surface point of body 2 whose outward normal is `−normal` (m).
    pub point2: DVec3,
    /// Midpoint of the two surface points: where forces act (m).
    pub point: DVec3,
    /// Radius-of-curvature tensor of body 1 at `point1` (m); `curvature1 · normal = 0`. Zero
    /// from [`ellipsoid_ellipsoid_without_tensors`].
    pub curvature1: DMat3,
    /// Radius-of-curvature tensor of body 2 at `point2` (m); zero for a plane (infinite radius),
    /// and zero like `curvature1` from [`ellipsoid_ellipsoid_without_tensors`].
    pub curvature2: DMat3,
    /// Hertz effective radius `R* = 1/√det(W₁⁻¹ + W₂⁻¹)` (m), tangent plane only.
    pub effective_radius: f64,
    /// Newton iterations taken (0 for closed forms and immediate rejections).
    pub iterations: u32,
    /// How the result was obtained.
    pub status: ContactStatus,
}

impl ContactGeometry {
    /// True when the bodies overlap (`depth > 0`).
    pub fn overlaps(&self) -> bool {
        self.depth > 0.0
    }
}

/// `W = (M − uuᵀ)/σ`, the radius-of-curvature tensor at the point with support offset `u`;
/// `inv_sigma = 1/σ`.
#[inline(always)]
pub(crate) fn curvature_tensor(m: DMat3, u: DVec3, inv_sigma: f64) -> DMat3 {
    let uu = DMat3::from_cols(u * u.x, u * u.y, u * u.z);
    (m - uu) * inv_sigma
}

/// Determinant of a tangent-plane tensor `W` (symmetric, `W n = 0`) restricted to the tangent
/// plane: with one eigenvalue zero it equals the second invariant, the sum of the principal 2×2
/// minors. No tangent basis needed.
#[inline(always)]
pub(crate) fn tangent_det(w: &DMat3) -> f64 {
    let (x, y, z) = (w.x_axis, w.y_axis, w.z_axis);
    (x.x * y.y - x.y * x.y) + (x.x * z.z - x.z * x.z) + (y.y * z.z - y.z * y.z)
}

/// The two radius-of-curvature tensors at one evaluation, restricted to its tangent plane and
/// written in the orthonormal basis `(t1, t2)` of that plane: `[W₁₁, W₁₂, W₂₂]` of each body
/// (m). The Newton step's Hessian is their sum minus `δ I`, and the Hertz effective radius is
/// read from them, so a solve that converges without moving its last normal builds them once.
#[derive(Clone, Copy)]
struct TangentCurvatures {
    t1: DVec3,
    t2: DVec3,
    w1: [f64; 3],
    w2: [f64; 3],
}

impl TangentCurvatures {
    /// At evaluation `e`: `W t = (M t − u (u·t))/σ` for each body and basis vector.
    #[inline(always)]
    fn at(m1: &DMat3, m2: &DMat3, e: &Eval) -> Self {
        let (t1, t2) = e.n.any_orthonormal_pair();
        let (u1t1, u1t2) = (e.u1.dot(t1), e.u1.dot(t2));
        let (u2t1, u2t2) = (e.u2.dot(t1), e.u2.dot(t2));
        let (m1t1, m1t2) = (*m1 * t1, *m1 * t2);
        let (m2t1, m2t2) = (*m2 * t1, *m2 * t2);
        let (r1, r2) = (e.r1, e.r2);
        TangentCurvatures {
            t1,
            t2,
            w1: [
                (t1.dot(m1t1) - u1t1 * u1t1) * r1,
                (t1.dot(m1t2) - u1t1 * u1t2) * r1,
                (t2.dot(m1t2) - u1t2 * u1t2) * r1,
            ],
            w2: [
                (t1.dot(m2t1) - u2t1 * u2t1) * r2,
                (t1.dot(m2t2) - u2t1 * u2t2) * r2,
                (t2.dot(m2t2) - u2t2 * u2t2) * r2,
            ],
        }
    }

    /// Hertz effective radius `R* = 1/√det(W₁⁻¹ + W₂⁻¹)` (m), computed as
    /// `√(det W₁ det W₂ / det(W₁ + W₂))` (since `W₁⁻¹ + W₂⁻¹ = W₁⁻¹ (W₁ + W₂) W₂⁻¹`).
    #[inline(always)]
    fn effective_radius(&self) -> f64 {
        let det = |w: [f64; 3]| w[0] * w[2] - w[1] * w[1];
        let (a, b) = (self.w1, self.w2);
        (det(a) * det(b) / det([a[0] + b[0], a[1] + b[1], a[2] + b[2]])).sqrt()
    }
}

/// `w/|w|`, or `None` for a zero direction. A warm start is the last step's unit normal, which
/// [`near_unit_scale`] renormalises without the root and the division at the head of every warm
/// solve.
#[inline(always)]
fn unit_direction(w: DVec3) -> Option<DVec3> {
    match near_unit_scale(w.length_squared()) {
        Some(scale) => Some(w * scale),
        None => w.try_normalize(),
    }
}

/// One evaluation of `δ` and the support offsets at a direction.
#[derive(Clone, Copy)]
struct Eval {
    n: DVec3,
    /// `M₁n/σ₁`: point1 − c1.
    u1: DVec3,
    /// `M₂n/σ₂`: c2 − point2.
    u2: DVec3,
    s1: f64,
    s2: f64,
    /// `1/σ₁`, `1/σ₂`.
    r1: f64,
    r2: f64,
    delta: f64,
}

#[inline(always)]
fn eval(m1: &DMat3, m2: &DMat3, d: DVec3, n: DVec3) -> Eval {
    let a1 = *m1 * n;
    let a2 = *m2 * n;
    let s1 = n.dot(a1).sqrt();
    let s2 = n.dot(a2).sqrt();
    // One division for both reciprocals: divisions and roots bound this kernel's latency.
    let inv = 1.0 / (s1 * s2);
    let (r1, r2) = (s2 * inv, s1 * inv);
    Eval {
        n,
        u1: a1 * r1,
        u2: a2 * r2,
        s1,
        s2,
        r1,
        r2,
        delta: s1 + s2 - n.dot(d),
    }
}

/// `δ` alone, for start selection.
#[inline(always)]
fn delta_at(m1: &DMat3, m2: &DMat3, d: DVec3, n: DVec3) -> f64 {
    n.dot(*m1 * n).sqrt() + n.dot(*m2 * n).sqrt() - n.dot(d)
}

/// Cheapest exact separation test: `true` when the bounding spheres are apart (a margin of
/// 1e-12 on the squares covers their round-off), read from the centres and semi-axes alone, no
/// shape matrix and no root. `false` proves nothing.
#[inline(always)]
pub fn bounding_spheres_apart(e1: &Ellipsoid, e2: &Ellipsoid) -> bool {
    spheres_apart(
        e1.center(),
        e1.bounding_radius(),
        e2.center(),
        e2.bounding_radius(),
    )
}

/// [`bounding_spheres_apart`] for spheres of centres `c1`, `c2` (m) and radii `r1`, `r2` (m),
/// for a caller that keeps them apart from the shapes: the same bits.
#[inline(always)]
pub fn spheres_apart(c1: DVec3, r1: f64, c2: DVec3, r2: f64) -> bool {
    let reach = r1 + r2;
    c1.distance_squared(c2) > reach * reach * (1.0 + 1e-12)
}

/// Exact separation test along one direction: `true` when `δ(n) < 0`, i.e. the plane with
/// normal `n` (any length, from body 1 to body 2) separates the two ellipsoids. Two square roots
/// and two matrix–vector products; a DEM engine keeps the separating direction of a pair that
/// is not in contact and rejects it with this test until it fails. `false` proves nothing.
pub fn separated_along(e1: &Ellipsoid, e2: &Ellipsoid, n: DVec3) -> bool {
    let d = e2.center() - e1.center();
    delta_at(&e1.shape_matrix(), &e2.shape_matrix(), d, n) < 0.0
}

/// The gap (m) between the two planes of normal `n` (any non-zero length, from body 1 to body
/// 2) that support the ellipsoids, `(n·d − √(nᵀM₁n) − √(nᵀM₂n))/|n|`: positive when that plane
/// direction separates them, and then a lower bound on their distance.
pub fn separation_along(e1: &Ellipsoid, e2: &Ellipsoid, n: DVec3) -> f64 {
    let d = e2.center() - e1.center();
    -delta_at(&e1.shape_matrix(), &e2.shape_matrix(), d, n) / n.length()
}

/// The gap (m) between the bounding spheres, `|d| − r₁ − r₂`: positive when they are apart,
/// and then a lower bound on the ellipsoids' distance.
pub fn bounding_sphere_gap(e1: &Ellipsoid, e2: &Ellipsoid) -> f64 {
    e1.center().distance(e2.center()) - e1.bounding_radius() - e2.bounding_radius()
}

/// Contact geometry of two ellipsoids.
///
/// `warm_start` is the previous step's normal (from 1 to 2) for a persistent contact; `None`
/// starts a new pair from the best of the centre line and the body axes. Exact spheres take the
/// closed form [`sphere_sphere`](crate::sphere_sphere). Never panics; every field is finite.
#[inline(always)]
pub fn ellipsoid_ellipsoid(
    e1: &Ellipsoid,
    e2: &Ellipsoid,
    warm_start: Option<DVec3>,
    options: &SolverOptions,
) -> ContactGeometry {
    contact::<true>(e1, e2, warm_start, options)
}

/// [`ellipsoid_ellipsoid`] without the curvature tensors of a Newton solve: `curvature1` and
/// `curvature2` are left zero and never built (the effective radius comes from the Newton
/// step's tangent-plane curvatures either way). Every other field is the same to the bit.
/// What a DEM step calls: its contact laws read the effective radius, never the tensors (3 %
/// faster on a settled ellipsoid bed, docs/performance.md).
#[inline(always)]
pub fn ellipsoid_ellipsoid_without_tensors(
    e1: &Ellipsoid,
    e2: &Ellipsoid,
    warm_start: Option<DVec3>,
    options: &SolverOptions,
) -> ContactGeometry {
    contact::<false>(e1, e2, warm_start, options)
}

/// The sphere test and closed form inline at the caller; the solve stays out of line.
#[inline(always)]
fn contact<const TENSORS: bool>(
    e1: &Ellipsoid,
    e2: &Ellipsoid,
    warm_start: Option<DVec3>,
    options: &SolverOptions,
) -> ContactGeometry {
    if e1.is_sphere() && e2.is_sphere() {
        return if TENSORS {
            crate::sphere_sphere(e1.center(), e1.semi_axes().x, e2.center(), e2.semi_axes().x)
        } else {
            sphere_pair_without_tensors(e1, e2)
        };
    }
    solve::<TENSORS>(e1, e2, warm_start, options)
}

/// [`ellipsoid_ellipsoid_without_tensors`] of two bodies the caller knows to be exact spheres
/// (not checked: a bed of spheres asks once, not per pair). The same bits.
#[inline(always)]
pub fn sphere_pair_without_tensors(e1: &Ellipsoid, e2: &Ellipsoid) -> ContactGeometry {
    sphere_sphere_without_tensors(e1.center(), e1.semi_axes().x, e2.center(), e2.semi_axes().x)
}

/// [`crate::sphere_sphere`] without its curvature tensors (zero): the geometry
/// [`sphere_pair_without_tensors`] gives for spheres of centres `c1`, `c2` (m) and radii `r1`,
/// `r2` (m), for a caller that keeps them apart from the shapes. The same bits.
#[inline(always)]
pub fn sphere_sphere_without_tensors(c1: DVec3, r1: f64, c2: DVec3, r2: f64) -> ContactGeometry {
    let mut g = crate::sphere_sphere(c1, r1, c2, r2);
    // Stated, not left to the optimiser: a caller that passes the geometry on by reference
    // (a contact law out of line) would otherwise have them built.
    g.curvature1 = DMat3::ZERO;
    g.curvature2 = DMat3::ZERO;
    g
}

/// The Newton solve of [`ellipsoid_ellipsoid`] for a pair that is not two spheres; the
/// 3 × 3 curvature tensors are returned when `TENSORS` (two instances, so that without them
/// they are never built).
#[inline]
fn solve<const TENSORS: bool>(
    e1: &Ellipsoid,
    e2: &Ellipsoid,
    warm_start: Option<DVec3>,
    options: &SolverOptions,
) -> ContactGeometry {
    let c1 = e1.center();
    let d = e2.center() - c1;
    let m1 = e1.shape_matrix();
    let m2 = e2.shape_matrix();

    let warm = warm_start
        .filter(|w| w.is_finite())
        .and_then(unit_direction);
    let start = match warm {
        Some(n) => n,
        None => cold_start(e1, e2, d),
    };
    let mut cur = eval(&m1, &m2, d, start);
    let d_len = d.length();
    let tol2 = options.angle_tolerance * options.angle_tolerance;
    let mut iterations = 0;
    let mut converged = false;
    let mut prev_newton_theta2: Option<f64> = None;
    // The tangent-plane curvatures at `cur`, when the loop built them there.
    let mut curvatures_of_cur: Option<TangentCurvatures> = None;

    while iterations < options.max_iterations {
        if options.stop_when_separated && cur.delta < 0.0 {
            return separated(c1, d, cur, iterations);
        }
        iterations += 1;
        let n = cur.n;
        let tc = TangentCurvatures::at(&m1, &m2, &cur);
        let (t1, t2) = (tc.t1, tc.t2);
        let grad3 = cur.u1 + cur.u2 - d;
        let g = [t1.dot(grad3), t2.dot(grad3)];
        // Tangential Hessian W₁ + W₂ − δI in the basis (t1, t2).
        let h11 = tc.w1[0] + tc.w2[0] - cur.delta;
        let h12 = tc.w1[1] + tc.w2[1];
        let h22 = tc.w1[2] + tc.w2[2] - cur.delta;
        curvatures_of_cur = Some(tc);

        // The gradient sums terms of size ~|d| + σ₁ + σ₂; below this it is round-off, and no
        // f64 iteration can place the normal better (flat minima near branch points).
        let noise = 8.0 * f64::EPSILON * (cur.s1 + cur.s2 + d_len);
        let flat_gradient = g[0].abs() <= noise && g[1].abs() <= noise;
        let positive_definite = h11 > 0.0 && h11 * h22 - h12 * h12 > 1e-16 * h11 * h22.abs();
        let mut pure_newton = false;
        let step = if flat_gradient {
            let (lambda_min, v) = min_eigen(h11, h12, h22);
            if lambda_min >= -1e-9 * (h11.abs() + h22.abs()) {
                converged = true;
                break;
            }
            // A saddle or maximum of δ (deep tip-to-tip contact, or a start exactly on the axis):
            // leave it along the direction of negative curvature; the line search picks the length.
            [v[0] * options.max_step, v[1] * options.max_step]
        } else if positive_definite {
            let inv_det = 1.0 / (h11 * h22 - h12 * h12);
            let s = [
                (h12 * g[1] - h22 * g[0]) * inv_det,
                (h12 * g[0] - h11 * g[1]) * inv_det,
            ];
            let len2 = s[0] * s[0] + s[1] * s[1];
            if len2 <= options.max_step * options.max_step {
                pure_newton = true;
                s
            } else {
                let f = options.max_step / len2.sqrt();
                [s[0] * f, s[1] * f]
            }
        } else {
            let (lambda_min, _) = min_eigen(h11, h12, h22);
            levenberg_marquardt_step(h11, h12, h22, lambda_min, g, options.max_step)
        };
        let full2 = step[0] * step[0] + step[1] * step[1];
        if full2 <= tol2 || full2.is_nan() {
            converged = true;
            break;
        }
        let slope = g[0] * step[0] + g[1] * step[1]; // derivative along the full step (< 0)
        // Armijo backtracking: every accepted step lowers δ (up to round-off). The trial normal
        // is the retraction n + θ·(step direction), renormalised: no trigonometry needed.
        let mut frac = 1.0;
        let mut next;
        loop {
            let trial = n + (t1 * step[0] + t2 * step[1]) * frac;
            // |n + θt|² = 1 + θ² exactly for orthonormal n, t; small steps use the series of
            // 1/√(1 + θ²), exact to round-off below θ = 1e-3, which saves a root and a division.
            let theta2 = full2 * frac * frac;
            let inv_len = if theta2 < 1e-6 {
                1.0 - theta2 * (0.5 - 0.375 * theta2)
            } else {
                1.0 / (1.0 + theta2).sqrt()
            };
            next = eval(&m1, &m2, d, trial * inv_len);
            if next.delta <= cur.delta + 1e-4 * slope * frac + noise || theta2 <= tol2 {
                break;
            }
            frac *= 0.5;
            pure_newton = false;
        }
        cur = next;
        curvatures_of_cur = None;
        let theta2 = full2 * frac * frac;
        if theta2 <= tol2 {
            converged = true;
            break;
        }
        // Two full Newton steps in a row measure the quadratic contraction θₖ ≈ C θₖ₋₁²; when the
        // next step is predicted below tolerance, the current iterate is already converged and
        // one Hessian evaluation is saved (the common warm-start case: 2 iterations, not 3).
        // In squares: (θ³/θₖ₋₁²)² ≤ tol², free of roots and divisions.
        if pure_newton {
            if let Some(prev2) = prev_newton_theta2
                && theta2 * theta2 * theta2 <= tol2 * prev2 * prev2
            {
                converged = true;
                break;
            }
            prev_newton_theta2 = Some(theta2);
        } else {
            prev_newton_theta2 = None;
        }
    }
    if options.stop_when_separated && cur.delta < 0.0 {
        return separated(c1, d, cur, iterations);
    }
    let curvatures = curvatures_of_cur.unwrap_or_else(|| TangentCurvatures::at(&m1, &m2, &cur));
    finish::<TENSORS>(
        c1,
        d,
        &m1,
        &m2,
        cur,
        &curvatures,
        iterations,
        if converged {
            ContactStatus::Converged
        } else {
            ContactStatus::NotConverged
        },
    )
}

/// A Levenberg–Marquardt step for gradient `g` where the tangential Hessian
/// `[[h11, h12], [h12, h22]]` (smallest eigenvalue `lambda_min`) is not positive definite: the
/// shift makes it so and keeps the step near `max_step` rad, a guaranteed descent direction.
fn levenberg_marquardt_step(
    h11: f64,
    h12: f64,
    h22: f64,
    lambda_min: f64,
    g: [f64; 2],
    max_step: f64,
) -> [f64; 2] {
    let gnorm = (g[0] * g[0] + g[1] * g[1]).sqrt();
    let floor = 1e-8 * (h11.abs() + h22.abs());
    let shift = floor - lambda_min + gnorm / max_step;
    let (a, b, c) = (h11 + shift, h12, h22 + shift);
    let det = a * c - b * b;
    let mut s = [-(c * g[0] - b * g[1]) / det, -(a * g[1] - b * g[0]) / det];
    let len = (s[0] * s[0] + s[1] * s[1]).sqrt();
    if !len.is_finite() || len == 0.0 {
        // Degenerate shift (cannot happen for valid shapes; kept so nothing turns NaN):
        // a capped gradient step.
        return if gnorm > 0.0 {
            [-g[0] / gnorm * max_step, -g[1] / gnorm * max_step]
        } else {
            [0.0, 0.0]
        };
    }
    if len > max_step {
        s = [s[0] * max_step / len, s[1] * max_step / len];
    }
    s
}

/// Smallest eigenvalue of `[[h11, h12], [h12, h22]]` and a unit eigenvector for it.
#[inline(always)]
fn min_eigen(h11: f64, h12: f64, h22: f64) -> (f64, [f64; 2]) {
    let half_tr = 0.5 * (h11 + h22);
    let disc = (0.25 * (h11 - h22) * (h11 - h22) + h12 * h12).sqrt();
    let lambda = half_tr - disc;
    // (h12, λ − h11) and (λ − h22, h12) both solve (H − λI)v = 0; take the better conditioned.
    let (a, b) = ([h12, lambda - h11], [lambda - h22, h12]);
    let v = if a[0] * a[0] + a[1] * a[1] >= b[0] * b[0] + b[1] * b[1] {
        a
    } else {
        b
    };
    let len = (v[0] * v[0] + v[1] * v[1]).sqrt();
    if len > 0.0 {
        (lambda, [v[0] / len, v[1] / len])
    } else {
        (lambda, [1.0, 0.0]) // H = λI: every direction is an eigenvector
    }
}

/// The start for a new pair: the smallest-`δ` of the centre line and the six body axes signed
/// towards the other body.
fn cold_start(e1: &Ellipsoid, e2: &Ellipsoid, d: DVec3) -> DVec3 {
    let (m1, m2) = (e1.shape_matrix(), e2.shape_matrix());
    let mut best = d.try_normalize().unwrap_or(DVec3::X);
    let mut best_delta = delta_at(&m1, &m2, d, best);
    let (r1, r2) = (e1.rotation(), e2.rotation());
    for axis in [
        r1.x_axis, r1.y_axis, r1.z_axis, r2.x_axis, r2.y_axis, r2.z_axis,
    ] {
        let n = if axis.dot(d) < 0.0 { -axis } else { axis };
        let delta = delta_at(&m1, &m2, d, n);
        if delta < best_delta {
            best = n;
            best_delta = delta;
        }
    }
    best
}

fn separated(c1: DVec3, d: DVec3, e: Eval, iterations: u32) -> ContactGeometry {
    let point1 = c1 + e.u1;
    let point2 = c1 + (d - e.u2);
    ContactGeometry {
        depth: e.delta,
        normal: e.n,
        point1,
        point2,
        point: c1 + 0.5 * (e.u1 + (d - e.u2)),
        curvature1: DMat3::ZERO,
        curvature2: DMat3::ZERO,
        effective_radius: 0.0,
        iterations,
        status: ContactStatus::Separated,
    }
}

/// The contact geometry at the converged evaluation `e`, whose tangent-plane curvatures are
/// `curvatures`; the 3 × 3 curvature tensors are built only when `TENSORS`, else left zero.
#[allow(clippy::too_many_arguments)]
fn finish<const TENSORS: bool>(
    c1: DVec3,
    d: DVec3,
    m1: &DMat3,
    m2: &DMat3,
    e: Eval,
    curvatures: &TangentCurvatures,
    iterations: u32,
    status: ContactStatus,
) -> ContactGeometry {
    let rel2 = d - e.u2;
    let (curvature1, curvature2) = if TENSORS {
        (
            curvature_tensor(*m1, e.u1, e.r1),
            curvature_tensor(*m2, e.u2, e.r2),
        )
    } else {
        (DMat3::ZERO, DMat3::ZERO)
    };
    ContactGeometry {
        depth: e.delta,
        normal: e.n,
        point1: c1 + e.u1,
        point2: c1 + rel2,
        point: c1 + 0.5 * (e.u1 + rel2),
        curvature1,
        curvature2,
        effective_radius: curvatures.effective_radius(),
        iterations,
        status,
    }
}
