//! Materials and per-pair contact parameters.

/// Why a material was rejected.
#[derive(Clone, Debug, PartialEq)]
pub struct MaterialError(pub String);

impl std::fmt::Display for MaterialError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for MaterialError {}

/// An elastic material.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Material {
    /// Young's modulus (Pa); `f64::INFINITY` for a rigid wall or body.
    pub young: f64,
    /// Poisson's ratio, in (−1, 0.5).
    pub poisson: f64,
    /// Density (kg/m³); unused for walls and kinematic bodies.
    pub density: f64,
}

impl Material {
    /// A validated material: `young > 0` (may be infinite), `−1 < poisson < 0.5`, `density > 0`.
    pub fn new(young: f64, poisson: f64, density: f64) -> Result<Self, MaterialError> {
        if young.is_nan() || young <= 0.0 {
            return Err(MaterialError(format!(
                "young = {young} Pa: must be > 0 (inf for rigid)"
            )));
        }
        if !(poisson > -1.0 && poisson < 0.5) {
            return Err(MaterialError(format!(
                "poisson = {poisson}: must lie in (-1, 0.5)"
            )));
        }
        if !(density > 0.0 && density.is_finite()) {
            return Err(MaterialError(format!(
                "density = {density} kg/m³: must be finite and > 0"
            )));
        }
        Ok(Material {
            young,
            poisson,
            density,
        })
    }

    /// Shear modulus `E/(2(1 + ν))` (Pa).
    pub fn shear(&self) -> f64 {
        self.young / (2.0 * (1.0 + self.poisson))
    }
}

/// The parameters of one material pair.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PairParameters {
    /// Effective modulus `1/E* = (1 − ν₁²)/E₁ + (1 − ν₂²)/E₂` (Pa).
    pub e_star: f64,
    /// Effective shear modulus `1/G* = (2 − ν₁)/G₁ + (2 − ν₂)/G₂` (Pa) for Mindlin's `8G*a`.
    pub g_star: f64,
    /// Coulomb friction coefficient μ.
    pub friction: f64,
    /// Normal damping ratio ζ (the paper's "contact damping ratio": 5 % pile, 30 % cavity).
    pub damping_ratio: f64,
}

impl PairParameters {
    /// Parameters of the pair (`m1`, `m2`) with friction `friction` and damping ratio `zeta`.
    pub fn new(m1: &Material, m2: &Material, friction: f64, zeta: f64) -> Self {
        let e_term = |m: &Material| (1.0 - m.poisson * m.poisson) / m.young;
        let g_term = |m: &Material| (2.0 - m.poisson) / m.shear();
        PairParameters {
            e_star: 1.0 / (e_term(m1) + e_term(m2)),
            g_star: 1.0 / (g_term(m1) + g_term(m2)),
            friction,
            damping_ratio: zeta,
        }
    }
}

/// Effective mass `m₁m₂/(m₁ + m₂)` (kg); an infinite `m2` (wall, kinematic body) gives `m1`.
pub fn effective_mass(m1: f64, m2: f64) -> f64 {
    if m2.is_infinite() {
        m1
    } else if m1.is_infinite() {
        m2
    } else {
        m1 * m2 / (m1 + m2)
    }
}
