//! Scalar measures of the stress tensors (paper eqs. 14–15; `research/homogenization.md` §3).

use crate::{Tensor2, Tensor3};

/// Mean stress `tr T / 3` (Pa); the skew part does not contribute.
pub fn mean(t: &Tensor2) -> f64 {
    (t[0][0] + t[1][1] + t[2][2]) / 3.0
}

/// Octahedral shear stress `√(1/3) ‖dev T‖` of the full (possibly unsymmetric) deviator,
/// Frobenius norm (Pa). For a symmetric tensor this is `√(2J₂/3)`.
pub fn octahedral(t: &Tensor2) -> f64 {
    let p = mean(t);
    let mut sum = 0.0;
    for i in 0..3 {
        for j in 0..3 {
            let d = t[i][j] - if i == j { p } else { 0.0 };
            sum += d * d;
        }
    }
    (sum / 3.0).sqrt()
}

/// Octahedral shear stress of the symmetric part only (Pa).
pub fn octahedral_sym(t: &Tensor2) -> f64 {
    let sym: Tensor2 = std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (t[i][j] + t[j][i])));
    octahedral(&sym)
}

/// Couple mean stress vector `p^c_m = m_aam / 3` (over the arm index m; Pa·m, or Pa for m̂).
pub fn couple_mean(m: &Tensor3) -> [f64; 3] {
    std::array::from_fn(|a| (m[0][0][a] + m[1][1][a] + m[2][2][a]) / 3.0)
}

/// `|p^c|`, the norm of the couple mean vector.
pub fn couple_mean_norm(m: &Tensor3) -> f64 {
    couple_mean(m).iter().map(|x| x * x).sum::<f64>().sqrt()
}

/// Deviatoric couple stress `τ^c = √(1/3) ‖dev m‖`, `dev m_lkm = m_lkm − p^c_m δ_lk`.
pub fn couple_octahedral(m: &Tensor3) -> f64 {
    let p = couple_mean(m);
    let mut sum = 0.0;
    for l in 0..3 {
        for k in 0..3 {
            for a in 0..3 {
                let d = m[l][k][a] - if l == k { p[a] } else { 0.0 };
                sum += d * d;
            }
        }
    }
    (sum / 3.0).sqrt()
}

#[cfg(test)]
mod tests {
    //! T11 of `research/homogenization.md`.
    use super::*;

    #[test]
    fn t11_scalar_sanity() {
        let hydro = [[-3.0, 0.0, 0.0], [0.0, -3.0, 0.0], [0.0, 0.0, -3.0]];
        assert_eq!(mean(&hydro), -3.0);
        assert_eq!(octahedral(&hydro), 0.0);
        let w = [[0.0, 2.0, -1.0], [-2.0, 0.0, 0.5], [1.0, -0.5, 0.0]];
        let fro = (2.0f64 * (4.0 + 1.0 + 0.25)).sqrt();
        assert!((octahedral(&w) - fro / 3f64.sqrt()).abs() < 1e-15);
        assert_eq!(octahedral_sym(&w), 0.0);
        // Uniaxial σ₁: √2|σ₁|/3; pure shear τ: √(2/3)τ.
        let uni = [[6.0, 0.0, 0.0], [0.0; 3], [0.0; 3]];
        assert!((octahedral(&uni) - 2f64.sqrt() * 2.0).abs() < 1e-14);
        let shear = [[0.0, 1.5, 0.0], [1.5, 0.0, 0.0], [0.0; 3]];
        assert!((octahedral(&shear) - (2.0f64 / 3.0).sqrt() * 1.5).abs() < 1e-15);
        // m_lkm = q_m δ_lk: dev m = 0, τ^c = 0, |p^c| = |q|.
        let q = [1.0, -2.0, 2.0];
        let m: Tensor3 = std::array::from_fn(|l| {
            std::array::from_fn(|k| std::array::from_fn(|a| if l == k { q[a] } else { 0.0 }))
        });
        assert_eq!(couple_mean(&m), q);
        assert_eq!(couple_octahedral(&m), 0.0);
        assert!((couple_mean_norm(&m) - 3.0).abs() < 1e-15);
        // Transposing leaves p and τ_oct unchanged.
        let t = [[1.0, 2.0, 3.0], [-4.0, 5.0, 0.5], [7.0, -8.0, 9.0]];
        let tt: Tensor2 = std::array::from_fn(|i| std::array::from_fn(|j| t[j][i]));
        assert_eq!(mean(&t), mean(&tt));
        assert!((octahedral(&t) - octahedral(&tt)).abs() < 1e-14);
    }
}
