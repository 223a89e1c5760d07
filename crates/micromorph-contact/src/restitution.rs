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
    // x^{3/2} and x^{1/4} by square roots: a few times cheaper than `powf`, and as exact.
    let root = x.sqrt();
    -(x * root + c * root.sqrt() * v).max(0.0)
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

/// The damping ratio that gives restitution `e` in (0, 1], to 1e-12: the root of
/// [`restitution`]`(ζ) = e`, which falls monotonically from 1 at `ζ = 0`, by regula falsi with the
/// Illinois modification (about ten evaluations, where bisection took fifty).
///
/// # Panics
/// When `e` is not in (0, 1], or so small that no `ζ ≤ 64` reaches it.
pub fn damping_ratio_for(e: f64) -> f64 {
    assert!(
        e > 0.0 && e <= 1.0,
        "restitution e = {e}: allowed is 0 < e <= 1"
    );
    if e == 1.0 {
        return 0.0;
    }
    let f = |zeta: f64| restitution(zeta) - e;
    // A bracket [a, b] with f(a) > 0 > f(b).
    let (mut a, mut fa) = (0.0, 1.0 - e);
    let mut b = 2.0;
    let mut fb = f(b);
    while fb > 0.0 {
        assert!(
            b < 64.0,
            "restitution e = {e}: below what any damping ratio up to 64 gives"
        );
        (a, fa) = (b, fb);
        b *= 2.0;
        fb = f(b);
    }
    for _ in 0..200 {
        let c = b - fb * (b - a) / (fb - fa);
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            // The same end moved twice: halve the other's weight, so it moves too.
            fa *= 0.5;
        } else {
            (a, fa) = (b, fb);
        }
        (b, fb) = (c, fc);
        if (b - a).abs() < 1e-12 {
            break;
        }
    }
    b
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

    /// The inverse over the range of restitutions in use, to the integrator's accuracy, with
    /// ζ falling as e rises, and the elastic end exact.
    #[test]
    fn the_damping_ratio_for_a_restitution_inverts_it() {
        assert_eq!(damping_ratio_for(1.0), 0.0);
        let mut last = f64::INFINITY;
        for e in [0.05, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999] {
            let zeta = damping_ratio_for(e);
            assert!((restitution(zeta) - e).abs() < 1e-9, "{e}: {zeta}");
            assert!(zeta < last && zeta > 0.0, "{e}: {zeta}");
            last = zeta;
        }
    }

    #[test]
    #[should_panic(expected = "restitution e = 1.5: allowed is 0 < e <= 1")]
    fn a_restitution_above_one_is_refused() {
        damping_ratio_for(1.5);
    }
}
