//! Double-double arithmetic: an unevaluated sum `hi + lo` of two f64 with about 106 bits of
//! significand (Dekker 1971; Hida, Li & Bailey, "Library for double-double and quad-double
//! arithmetic", 2007). Enough for a reference about 1e-30 relative, far below f64 round-off.

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A double-double number.
#[derive(Clone, Copy, Debug, Default, PartialEq, PartialOrd)]
pub struct Dd {
    /// Leading part.
    pub hi: f64,
    /// Trailing part, `|lo| ≤ ulp(hi)/2`.
    pub lo: f64,
}

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

#[inline]
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

impl Dd {
    /// Zero.
    pub const ZERO: Dd = Dd { hi: 0.0, lo: 0.0 };
    /// An exact conversion.
    pub fn from_f64(x: f64) -> Dd {
        Dd { hi: x, lo: 0.0 }
    }
    /// Nearest f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }
    /// Square root (one Newton correction of the f64 root).
    pub fn sqrt(self) -> Dd {
        if self.hi <= 0.0 {
            return Dd::ZERO;
        }
        let x = self.hi.sqrt();
        let (p, e) = two_prod(x, x);
        let r = ((self.hi - p) - e + self.lo) / (2.0 * x);
        let (hi, lo) = quick_two_sum(x, r);
        Dd { hi, lo }
    }
    /// Absolute value.
    pub fn abs(self) -> Dd {
        if self.hi < 0.0 { -self } else { self }
    }
}

impl Add for Dd {
    type Output = Dd;
    fn add(self, b: Dd) -> Dd {
        let (s1, s2) = two_sum(self.hi, b.hi);
        let (t1, t2) = two_sum(self.lo, b.lo);
        let (s1, s2) = quick_two_sum(s1, s2 + t1);
        let (hi, lo) = quick_two_sum(s1, s2 + t2);
        Dd { hi, lo }
    }
}
impl Neg for Dd {
    type Output = Dd;
    fn neg(self) -> Dd {
        Dd {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}
impl Sub for Dd {
    type Output = Dd;
    fn sub(self, b: Dd) -> Dd {
        self + (-b)
    }
}
impl Mul for Dd {
    type Output = Dd;
    fn mul(self, b: Dd) -> Dd {
        let (p1, p2) = two_prod(self.hi, b.hi);
        let p2 = p2 + (self.hi * b.lo + self.lo * b.hi);
        let (hi, lo) = quick_two_sum(p1, p2);
        Dd { hi, lo }
    }
}
impl Div for Dd {
    type Output = Dd;
    fn div(self, b: Dd) -> Dd {
        let q1 = self.hi / b.hi;
        let r = self - b * Dd::from_f64(q1);
        let q2 = r.hi / b.hi;
        let r = r - b * Dd::from_f64(q2);
        let q3 = r.hi / b.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        Dd { hi, lo } + Dd::from_f64(q3)
    }
}

/// A 3-vector of double-doubles.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct V3(pub [Dd; 3]);

impl V3 {
    /// From f64 components (exact).
    pub fn from_f64(v: [f64; 3]) -> V3 {
        V3(v.map(Dd::from_f64))
    }
    /// Nearest f64 components.
    pub fn to_f64(self) -> [f64; 3] {
        self.0.map(Dd::to_f64)
    }
    /// Dot product.
    pub fn dot(self, b: V3) -> Dd {
        self.0[0] * b.0[0] + self.0[1] * b.0[1] + self.0[2] * b.0[2]
    }
    /// Componentwise sum.
    pub fn plus(self, b: V3) -> V3 {
        V3([self.0[0] + b.0[0], self.0[1] + b.0[1], self.0[2] + b.0[2]])
    }
    /// Componentwise difference.
    pub fn minus(self, b: V3) -> V3 {
        V3([self.0[0] - b.0[0], self.0[1] - b.0[1], self.0[2] - b.0[2]])
    }
    /// Scaling.
    pub fn scale(self, s: Dd) -> V3 {
        V3([self.0[0] * s, self.0[1] * s, self.0[2] * s])
    }
    /// Euclidean norm.
    pub fn norm(self) -> Dd {
        self.dot(self).sqrt()
    }
    /// Unit vector.
    pub fn normalize(self) -> V3 {
        self.scale(Dd::from_f64(1.0) / self.norm())
    }
}

/// A symmetric 3×3 matrix of double-doubles, stored by rows.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct M3(pub [[Dd; 3]; 3]);

impl M3 {
    /// Matrix–vector product.
    pub fn mul(&self, v: V3) -> V3 {
        V3([0, 1, 2].map(|i| V3(self.0[i]).dot(v)))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn carries_digits_beyond_f64() {
        let third = Dd::from_f64(1.0) / Dd::from_f64(3.0);
        let back = third * Dd::from_f64(3.0) - Dd::from_f64(1.0);
        assert!(back.to_f64().abs() < 1e-31);
        let two = Dd::from_f64(2.0).sqrt();
        assert!((two * two - Dd::from_f64(2.0)).to_f64().abs() < 1e-31);
        // 1 + 1e-20 − 1 survives in double-double, not in f64.
        let tiny = (Dd::from_f64(1.0) + Dd::from_f64(1e-20)) - Dd::from_f64(1.0);
        assert!((tiny.to_f64() - 1e-20).abs() < 1e-35);
    }
}
