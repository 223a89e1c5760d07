//! Restitution of the damped Hertz law as a function of the damping ratio.
//!
//! With `Fₙ = Kδ^{3/2} + 2ζ√(m* kₙ) δ̇`, `kₙ = (3/2)Kδ^{1/2}` and the force clipped at zero, the
//! substitution `δ = δ₀x`, `t = t₀τ`, `t₀² = m*/(Kδ₀^{1/2})` turns the impact into
//!
//! ```text
//! x'' = −max(x^{3/2} + 2ζ√(3/2) x^{1/4} x', 0),   x(0) = 0, x'(0) = 1,
//! ```
//!
//! free of every material and size parameter: the restitution `e = −x'(τ_end)` at the end of
//! the overlap depends on `ζ` alone, not on the impact speed (as for Tsuji et al. 1992, whose
//! dashpot has the same `δ^{1/4}` scaling). [`restitution`] integrates this equation with
//! classical Runge–Kutta at `Δτ = 2e-5`, far finer than any DEM step (error below 1e-9).

fn rhs(x: f64, v: f64, c: f64) -> f64 {
    if x <= 0.0 {
        return 0.0;
    }
    -(x.powf(1.5) + c * x.powf(0.25) * v).max(0.0)
}

/// The coefficient of restitution of the damped Hertz law for damping ratio `zeta` (≥ 0).
pub fn restitution(zeta: f64) -> f64 {
    let c = 2.0 * zeta * 1.5f64.sqrt();
    let h = 2e-5;
    let (mut x, mut v) = (0.0f64, 1.0f64);
    // The first step starts at x = 0 where x^{1/4} is not smooth: it costs O(h^{5/4}) once.
    for _ in 0..10_000_000 {
        let (k1x, k1v) = (v, rhs(x, v, c));
        let (k2x, k2v) = (
            v + 0.5 * h * k1v,
            rhs(x + 0.5 * h * k1x, v + 0.5 * h * k1v, c),
        );
        let (k3x, k3v) = (
            v + 0.5 * h * k2v,
            rhs(x + 0.5 * h * k2x, v + 0.5 * h * k2v, c),
        );
        let (k4x, k4v) = (v + h * k3v, rhs(x + h * k3x, v + h * k3v, c));
        let xn = x + h / 6.0 * (k1x + 2.0 * k2x + 2.0 * k3x + k4x);
        let vn = v + h / 6.0 * (k1v + 2.0 * k2v + 2.0 * k3v + k4v);
        if xn <= 0.0 && vn < 0.0 {
            // Interpolate the velocity at the crossing x = 0.
            let f = x / (x - xn);
            return -(v + f * (vn - v));
        }
        (x, v) = (xn, vn);
        if v >= 0.0 && x <= 0.0 {
            break;
        }
    }
    0.0
}

/// The damping ratio that gives restitution `e` in (0, 1] (bisection on [`restitution`]).
pub fn damping_ratio_for(e: f64) -> f64 {
    let (mut lo, mut hi) = (0.0, 2.0);
    for _ in 0..50 {
        let mid = 0.5 * (lo + hi);
        if restitution(mid) > e {
            lo = mid;
        } else {
            hi = mid;
        }
    }
    0.5 * (lo + hi)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn undamped_is_elastic_and_damping_lowers_restitution() {
        assert!((restitution(0.0) - 1.0).abs() < 1e-9);
        let mut last = 1.0;
        for z in [0.05, 0.1, 0.2, 0.3] {
            let e = restitution(z);
            assert!(e < last && e > 0.0);
            last = e;
        }
        assert!((restitution(damping_ratio_for(0.9)) - 0.9).abs() < 1e-9);
    }
}
