//! Micromorphic continuum stresses from DEM particle and contact records.
//!
//! For one snapshot and an axis-aligned averaging domain split into an `nx × ny × nz` grid of RVEs,
//! [`homogenize`] computes the RVE micro-element stresses `σ'`, densities `ρ'` and relative
//! positions `ξ`, and from them the micro-stress `s`, the couple stress `m` (and `m̂`, normalised
//! by |ξ|), the granular stress `σ^Ω`, the unsymmetric Cauchy stress `σ` in its three variants and
//! the linear-momentum residual (paper eqs. 1–13). [`Sampler`] runs a time series: tracked
//! domains, `a^ξ` by central difference, the neighbour face scheme and `stress.csv` rows.
//! [`scalars`] has the mean, octahedral and couple measures of Figs. 5–6. The records are plain
//! structs, so data from any DEM code can be used; `docs/homogenization.md` maps every formula
//! and switch to the paper.
//!
//! Conventions: tension positive; tensors stored branch-first, `T_ij = b_i f_j`, with `f` the
//! force on particle `p` from `q` and `b = x_q − x_p`; `σ_mk` with `m` the arm (normal) slot;
//! couple stress `m_lkm` with `m` the arm index. SI units.
//!
//! ```
//! use glam::DVec3;
//! use micromorph_homogenize::{
//!     Contact, ContactRule, DomainBox, Inertia, Options, Particle, SampleInput, homogenize,
//! };
//!
//! // Two particles 2 mm apart along x pressed together by 1 N, in a 4 mm cube with one RVE.
//! let p = |id, x| Particle { id, position: DVec3::new(x, 0.0, 0.0), mass: 1e-5,
//!                            velocity: DVec3::ZERO, acceleration: DVec3::ZERO };
//! let particles = [p(1, -1e-3), p(2, 1e-3)];
//! let contacts = [Contact { p: 1, q: 2, point: DVec3::ZERO, point_p: None, point_q: None,
//!                           force: DVec3::new(-1.0, 0.0, 0.0) }];
//! let domain = DomainBox { min: DVec3::splat(-2e-3), max: DVec3::splat(2e-3), rves: [1, 1, 1] };
//! let opts = Options { contacts: ContactRule::ContactPoint, ..Options::default() };
//! let input = SampleInput { particles: &particles, contacts: &contacts,
//!                           boundary_contacts: &[], gravity: DVec3::ZERO };
//! let r = homogenize(&input, &domain, Inertia::Unavailable, &opts).unwrap();
//! // σ'_xx = b_x f_x / v = (2e-3 · −1) / (4e-3)³ (compression negative).
//! assert!((r.s[0][0] - (-2e-3 / 64e-9)).abs() < 1e-6);
//! ```
#![forbid(unsafe_code)]
#![allow(
    clippy::needless_range_loop,
    reason = "index loops mirror the tensor formulas they implement"
)]

mod domain;
mod sampler;
pub mod scalars;

pub use domain::{
    BoundaryContact, Contact, ContactRule, DomainBox, Faces, HomogenizeError, Inertia, Options,
    Particle, Rve, SampleInput, Stresses, Tensor2, Tensor3, Xi, homogenize,
};
pub use sampler::{
    DomainSample, DomainSpec, MicroAcceleration, SECOND_ORDER, Sample, Sampler, SamplerState,
    THIRD_ORDER, csv_header, csv_row,
};
