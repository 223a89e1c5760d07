//! One averaging domain split into RVEs: σ', ρ', ξ per RVE and s, m, σ^Ω, σ of the domain.

use std::collections::HashMap;

/// Particle index by id: a direct table when ids are dense (the usual 0..N), a hash map otherwise.
enum IdIndex {
    Dense(Vec<u32>),
    Sparse(HashMap<u64, usize>),
}

impl IdIndex {
    fn new(particles: &[Particle]) -> Self {
        let max = particles.iter().map(|p| p.id).max().unwrap_or(0);
        if max < 4 * particles.len() as u64 + 16 && particles.len() < u32::MAX as usize {
            let mut table = vec![u32::MAX; max as usize + 1];
            for (i, p) in particles.iter().enumerate() {
                table[p.id as usize] = i as u32;
            }
            IdIndex::Dense(table)
        } else {
            IdIndex::Sparse(
                particles
                    .iter()
                    .enumerate()
                    .map(|(i, p)| (p.id, i))
                    .collect(),
            )
        }
    }
    fn get(&self, id: u64) -> Option<usize> {
        match self {
            IdIndex::Dense(t) => t
                .get(id as usize)
                .copied()
                .filter(|&i| i != u32::MAX)
                .map(|i| i as usize),
            IdIndex::Sparse(m) => m.get(&id).copied(),
        }
    }
}

use glam::DVec3;

/// A second-order tensor, row-major: `t[i][j]`.
pub type Tensor2 = [[f64; 3]; 3];
/// A third-order tensor `t[l][k][m]` (for the couple stress, `m` is the arm index).
pub type Tensor3 = [[[f64; 3]; 3]; 3];

/// A particle record (SI units, world frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Particle {
    /// Stable id, referenced by contacts.
    pub id: u64,
    /// Centre of mass (m).
    pub position: DVec3,
    /// Mass (kg).
    pub mass: f64,
    /// Velocity (m/s).
    pub velocity: DVec3,
    /// Acceleration (m/s²).
    pub acceleration: DVec3,
}

/// A particle–particle contact record.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Contact {
    /// Id of particle p (the force is the force on p).
    pub p: u64,
    /// Id of particle q.
    pub q: u64,
    /// Contact point (m).
    pub point: DVec3,
    /// Surface point on p (m), needed by [`ContactRule::BothPointsInside`].
    pub point_p: Option<DVec3>,
    /// Surface point on q (m).
    pub point_q: Option<DVec3>,
    /// Total force on p from q (N), tension positive convention: repulsion gives `b·f < 0`.
    pub force: DVec3,
}

/// A contact of particle `p` with a wall or a kinematic body (the pile).
///
/// Its arm is `x_c − x_p`, from the particle centre to the contact point (Weinhart et al. 2012;
/// MercuryCG `I_TO_CONTACT`): the external body has no centre inside the domain, and splitting an
/// internal contact at its contact point gives each particle exactly this term.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BoundaryContact {
    /// Id of the particle.
    pub p: u64,
    /// Contact point (m).
    pub point: DVec3,
    /// Surface point on the particle (m), used by [`ContactRule::BothPointsInside`] together
    /// with `point`.
    pub point_p: Option<DVec3>,
    /// Force on the particle from the wall or body (N).
    pub force: DVec3,
}

/// One snapshot of DEM data.
#[derive(Clone, Copy, Debug)]
pub struct SampleInput<'a> {
    /// Particles (grains, and the pile if the code stores it as a particle).
    pub particles: &'a [Particle],
    /// Particle–particle contacts.
    pub contacts: &'a [Contact],
    /// Contacts with walls and kinematic bodies (used only with [`Options::boundary_contacts`]).
    pub boundary_contacts: &'a [BoundaryContact],
    /// Gravity vector (m/s²), e.g. `(0, 0, −9.81)`.
    pub gravity: DVec3,
}

/// The micro-spin inertia term `Σ ρ' a^ξ_k ξ_m v` of σ.
#[derive(Clone, Copy, Debug)]
pub enum Inertia<'a> {
    /// Not available for this sample (first or last sample of a central difference): `sigma`
    /// is `None`.
    Unavailable,
    /// `a^ξ` per RVE (m/s², same order as [`Stresses::rves`]), e.g. by central difference.
    PerRve(&'a [DVec3]),
    /// From the particles' own accelerations: `Σ_p m_p (a_p − ā)_k (x_p − c)_m` over the
    /// particles inside Ω (no time differencing; includes each RVE's internal inertia).
    ParticleAcceleration,
}

/// An axis-aligned averaging domain split into `rves[0] × rves[1] × rves[2]` equal RVE boxes.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DomainBox {
    /// Lower corner (m).
    pub min: DVec3,
    /// Upper corner (m).
    pub max: DVec3,
    /// RVE counts along x, y, z.
    pub rves: [usize; 3],
}

/// Faces used for the couple-stress divergence term `D` of σ.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Faces {
    /// RVE faces on the domain boundary Γ, with the outward normal of Ω (the paper; default).
    Boundary,
    /// All six faces of every RVE, each with its own σ'ξ (the authors' 2015 code): `D ≡ 0`.
    All,
    /// Continuum-consistent: `D = ∮ m n` over the domain's faces with face values
    /// `(m_α + m_β)/2` from the face-neighbouring domains β (one-sided `m_α` where there is
    /// none). [`homogenize`] alone sets `D = 0`; the [`Sampler`](crate::Sampler) fills it in from
    /// the other domains of the same sample.
    Neighbours,
}

/// How the relative position ξ of an RVE is defined.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Xi {
    /// Unweighted mean of `x_p − c` over the RVE's particles, 0 if empty (the pile; default).
    ParticleMean,
    /// RVE box centre minus `c` (the cavity).
    BoxCentre,
    /// Mass centroid of the RVE's particles minus `c`; the box centre if empty.
    MassCentroid,
}

/// Which contacts count for an RVE.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ContactRule {
    /// Both surface points strictly inside the RVE (the paper's code; default).
    BothPointsInside,
    /// The contact point in the half-open RVE box: every contact in Ω counts exactly once.
    ContactPoint,
}

/// Switches; `Default` is the paper's choice.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Options {
    /// Face set of the divergence term.
    pub faces: Faces,
    /// Definition of ξ.
    pub xi: Xi,
    /// Domain centre `c`: `false` the geometric box centre (paper), `true` the mass centroid.
    pub mass_centroid_centre: bool,
    /// Contact assignment rule.
    pub contacts: ContactRule,
    /// Include contacts with walls and kinematic bodies in σ' and σ^Ω (not in the paper).
    pub boundary_contacts: bool,
}

impl Default for Options {
    fn default() -> Self {
        Options {
            faces: Faces::Boundary,
            xi: Xi::ParticleMean,
            mass_centroid_centre: false,
            contacts: ContactRule::BothPointsInside,
            boundary_contacts: false,
        }
    }
}

/// Why a sample could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum HomogenizeError {
    /// A contact names a particle id that is not in the particle list.
    UnknownParticle {
        /// Index of the contact.
        contact: usize,
        /// The unknown id.
        id: u64,
    },
    /// `BothPointsInside` needs `point_p` and `point_q`.
    MissingSurfacePoints {
        /// Index of the contact.
        contact: usize,
    },
    /// The domain box is empty, inverted or not finite, or has a zero RVE count.
    BadDomain(String),
    /// A non-finite value in the input.
    NonFinite(String),
}

impl std::fmt::Display for HomogenizeError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            HomogenizeError::UnknownParticle { contact, id } => {
                write!(
                    f,
                    "contacts[{contact}] names particle id {id}, which is not in particles"
                )
            }
            HomogenizeError::MissingSurfacePoints { contact } => write!(
                f,
                "contacts[{contact}] has no point_p/point_q: contacts = both-points-inside needs them"
            ),
            HomogenizeError::BadDomain(s) => write!(f, "bad domain: {s}"),
            HomogenizeError::NonFinite(s) => write!(f, "non-finite input: {s}"),
        }
    }
}

impl std::error::Error for HomogenizeError {}

/// Per-RVE quantities.
#[derive(Clone, Debug, PartialEq)]
pub struct Rve {
    /// Unsymmetric `T = (1/v) Σ b⊗f` (Pa).
    pub t: Tensor2,
    /// `σ' = sym T` (Pa).
    pub sigma_prime: Tensor2,
    /// Density `ρ'` (kg/m³) by centroid membership.
    pub rho: f64,
    /// Relative position ξ (m).
    pub xi: DVec3,
    /// RVE volume (m³).
    pub volume: f64,
    /// Contacts counted.
    pub contacts: usize,
    /// Particles counted.
    pub particles: usize,
}

/// The stresses of one domain at one sample.
#[derive(Clone, Debug, PartialEq)]
pub struct Stresses {
    /// Domain volume `V = Σ v` (m³).
    pub volume: f64,
    /// Domain centre `c` (m).
    pub centre: DVec3,
    /// The RVEs, x fastest, then y, then z.
    pub rves: Vec<Rve>,
    /// Micro-stress `s` (Pa, symmetric).
    pub s: Tensor2,
    /// Couple stress `m[l][k][m]` (Pa·m).
    pub m: Tensor3,
    /// `|ξ|`-normalised couple stress (Pa), RVEs with ξ = 0 left out.
    pub m_normalised: Tensor3,
    /// Granular stress `σ^Ω = (1/V) Σ w b⊗f` (Pa).
    pub sigma_omega: Tensor2,
    /// σ with micro-spin inertia, when `a^ξ` was given (Pa; `[m][k]`, m the arm slot).
    pub sigma: Option<Tensor2>,
    /// σ without micro-spin inertia (Pa).
    pub sigma_no_inertia: Tensor2,
    /// σ without micro-spin inertia and body-force couple (Pa).
    pub sigma_no_inertia_no_body_couple: Tensor2,
    /// Couple-stress divergence term `D` (N·m).
    pub divergence: Tensor2,
    /// Linear-momentum residual `Σ_Γ σ'_lk n_l a + Σ ρ' v (g − a^ξ)_k` (N), Γ faces; with
    /// [`Inertia::Unavailable`] the acceleration part is left out.
    pub momentum_residual: DVec3,
    /// Body-force couple `Σ ρ' v ξ_m g_k` (N·m, `[m][k]`).
    pub body_couple: Tensor2,
    /// Micro-spin inertia `Σ ρ' v ξ_m a^ξ_k` (N·m, `[m][k]`), when available.
    pub inertia: Option<Tensor2>,
    /// `Σ_Γ σ'_lk n_l a` (N).
    pub traction: DVec3,
    /// `g Σ ρ' v` (N).
    pub weight: DVec3,
    /// `Σ ρ' v a^ξ` (N), when available.
    pub inertia_force: Option<DVec3>,
}

struct Grid {
    min: DVec3,
    h: DVec3,
    inv_h: DVec3,
    n: [usize; 3],
}

impl Grid {
    fn index(&self, i: [usize; 3]) -> usize {
        i[0] + self.n[0] * (i[1] + self.n[1] * i[2])
    }
    fn cell_centre(&self, i: [usize; 3]) -> DVec3 {
        self.min + self.h * DVec3::new(i[0] as f64 + 0.5, i[1] as f64 + 0.5, i[2] as f64 + 0.5)
    }
    /// The RVE that contains `x` strictly (points on RVE faces belong to none).
    fn strict(&self, x: DVec3) -> Option<usize> {
        let mut idx = [0; 3];
        for a in 0..3 {
            let i = self.cell(x[a], a)?;
            // Points on an RVE face belong to no RVE (the face is computed as the code does).
            let lo = self.min[a] + i as f64 * self.h[a];
            let hi = self.min[a] + (i + 1) as f64 * self.h[a];
            if !(x[a] > lo && x[a] < hi) {
                return None;
            }
            idx[a] = i;
        }
        Some(self.index(idx))
    }
    /// Cell index along axis `a` of coordinate `x`, `None` outside `[min, max)` or for NaN.
    /// Truncation equals floor for the non-negative values that pass the check, and avoids
    /// libm's `floor` call on baseline x86-64.
    #[inline(always)]
    fn cell(&self, x: f64, a: usize) -> Option<usize> {
        let t = (x - self.min[a]) * self.inv_h[a];
        if t >= 0.0 && t < self.n[a] as f64 {
            Some((t as usize).min(self.n[a] - 1))
        } else {
            None
        }
    }
    /// The RVE whose half-open box `[lo, hi)` contains `x`.
    fn half_open(&self, x: DVec3) -> Option<usize> {
        Some(self.index([self.cell(x.x, 0)?, self.cell(x.y, 1)?, self.cell(x.z, 2)?]))
    }
}

fn outer(a: DVec3, b: DVec3) -> Tensor2 {
    let (a, b) = (a.to_array(), b.to_array());
    std::array::from_fn(|i| std::array::from_fn(|j| a[i] * b[j]))
}

fn add_scaled(acc: &mut Tensor2, t: &Tensor2, s: f64) {
    for i in 0..3 {
        for j in 0..3 {
            acc[i][j] += t[i][j] * s;
        }
    }
}

/// Every face of every RVE, in a fixed order (RVEs x fastest, then axis, then the − face before
/// the + face): (RVE index, axis, outward sign, area, whether it lies on the domain boundary Γ).
fn rve_faces(grid: &Grid) -> impl Iterator<Item = (usize, usize, f64, f64, bool)> + '_ {
    let n = grid.n;
    let area = [
        grid.h.y * grid.h.z,
        grid.h.x * grid.h.z,
        grid.h.x * grid.h.y,
    ];
    (0..n[2]).flat_map(move |iz| {
        (0..n[1]).flat_map(move |iy| {
            (0..n[0]).flat_map(move |ix| {
                let idx = [ix, iy, iz];
                let r = grid.index(idx);
                (0..3).flat_map(move |axis| {
                    [-1.0f64, 1.0].into_iter().map(move |sign| {
                        let on_boundary = if sign < 0.0 {
                            idx[axis] == 0
                        } else {
                            idx[axis] == n[axis] - 1
                        };
                        (r, axis, sign, area[axis], on_boundary)
                    })
                })
            })
        })
    })
}

/// Which RVE a contact counts for and its weight in σ^Ω (1 both points in Ω, ½ one, 0 none),
/// by `rule`; `None` when the rule needs surface points that are missing.
fn assign(
    grid: &Grid,
    rule: ContactRule,
    point: DVec3,
    surface_points: Option<(DVec3, DVec3)>,
) -> Option<(Option<usize>, f64)> {
    match rule {
        ContactRule::BothPointsInside => {
            let (pp, pq) = surface_points?;
            let (rp, rq) = (grid.strict(pp), grid.strict(pq));
            let rve = if rp.is_some() && rp == rq { rp } else { None };
            Some((
                rve,
                0.5 * (rp.is_some() as u8 as f64 + rq.is_some() as u8 as f64),
            ))
        }
        ContactRule::ContactPoint => {
            let r = grid.half_open(point);
            Some((r, if r.is_some() { 1.0 } else { 0.0 }))
        }
    }
}

/// Adds one contact's `b ⊗ f` to its RVE and to σ^Ω.
#[allow(clippy::too_many_arguments, reason = "the accumulators of one pass")]
fn accumulate(
    t: &mut [Tensor2],
    ncont: &mut [usize],
    omega: &mut Tensor2,
    rve: Option<usize>,
    weight: f64,
    bf: &Tensor2,
    inv_v: f64,
    inv_volume: f64,
) {
    if let Some(r) = rve {
        add_scaled(&mut t[r], bf, inv_v);
        ncont[r] += 1;
    }
    if weight > 0.0 {
        add_scaled(omega, bf, weight * inv_volume);
    }
}

/// Homogenizes one snapshot over one domain.
pub fn homogenize(
    input: &SampleInput,
    domain: &DomainBox,
    inertia: Inertia,
    options: &Options,
) -> Result<Stresses, HomogenizeError> {
    let (particles, contacts, gravity) = (input.particles, input.contacts, input.gravity);
    if !gravity.is_finite() {
        return Err(HomogenizeError::NonFinite(format!(
            "gravity = {:?}",
            gravity.to_array()
        )));
    }
    let size = domain.max - domain.min;
    if !(domain.min.is_finite() && domain.max.is_finite()) || size.min_element() <= 0.0 {
        return Err(HomogenizeError::BadDomain(format!(
            "min = {:?}, max = {:?}: need finite corners with max > min on every axis",
            domain.min.to_array(),
            domain.max.to_array()
        )));
    }
    if domain.rves.contains(&0) {
        return Err(HomogenizeError::BadDomain(format!(
            "rves = {:?}: every count must be at least 1",
            domain.rves
        )));
    }
    let n = domain.rves;
    let h = size / DVec3::new(n[0] as f64, n[1] as f64, n[2] as f64);
    let grid = Grid {
        min: domain.min,
        h,
        inv_h: DVec3::ONE / h,
        n,
    };
    let count = n[0] * n[1] * n[2];
    if let Inertia::PerRve(a) = inertia
        && a.len() != count
    {
        return Err(HomogenizeError::BadDomain(format!(
            "a_xi has {} entries for {count} RVEs",
            a.len()
        )));
    }
    let v = grid.h.element_product();
    let volume = v * count as f64;
    let (inv_v, inv_volume) = (1.0 / v, 1.0 / volume);

    for p in particles {
        if !(p.position.is_finite() && p.mass.is_finite() && p.acceleration.is_finite()) {
            return Err(HomogenizeError::NonFinite(format!("particle id {}", p.id)));
        }
    }
    let by_id = IdIndex::new(particles);

    // Particles: mass, count, centroid sums per RVE (strict membership), RVE of each particle.
    let member: Vec<Option<usize>> = particles.iter().map(|p| grid.strict(p.position)).collect();
    let mut mass = vec![0.0; count];
    let mut npart = vec![0usize; count];
    let mut sum_x = vec![DVec3::ZERO; count];
    let mut sum_mx = vec![DVec3::ZERO; count];
    for (p, r) in particles.iter().zip(&member) {
        if let Some(r) = *r {
            mass[r] += p.mass;
            npart[r] += 1;
            sum_x[r] += p.position;
            sum_mx[r] += p.position * p.mass;
        }
    }
    let geometric = 0.5 * (domain.min + domain.max);
    let total_mass: f64 = mass.iter().sum();
    let centre = if options.mass_centroid_centre && total_mass > 0.0 {
        sum_mx.iter().copied().sum::<DVec3>() / total_mass
    } else {
        geometric
    };

    // Contacts: T per RVE and σ^Ω.
    let mut t = vec![[[0.0; 3]; 3]; count];
    let mut ncont = vec![0usize; count];
    let mut omega = [[0.0; 3]; 3];
    for (ci, c) in contacts.iter().enumerate() {
        let ip = by_id.get(c.p).ok_or(HomogenizeError::UnknownParticle {
            contact: ci,
            id: c.p,
        })?;
        let iq = by_id.get(c.q).ok_or(HomogenizeError::UnknownParticle {
            contact: ci,
            id: c.q,
        })?;
        if !(c.force.is_finite() && c.point.is_finite()) {
            return Err(HomogenizeError::NonFinite(format!("contacts[{ci}]")));
        }
        let bf = outer(particles[iq].position - particles[ip].position, c.force);
        let points = c.point_p.zip(c.point_q);
        let (rve, weight) = assign(&grid, options.contacts, c.point, points)
            .ok_or(HomogenizeError::MissingSurfacePoints { contact: ci })?;
        accumulate(
            &mut t, &mut ncont, &mut omega, rve, weight, &bf, inv_v, inv_volume,
        );
    }

    if options.boundary_contacts {
        for (ci, c) in input.boundary_contacts.iter().enumerate() {
            let ip = by_id.get(c.p).ok_or(HomogenizeError::UnknownParticle {
                contact: ci,
                id: c.p,
            })?;
            if !(c.force.is_finite() && c.point.is_finite()) {
                return Err(HomogenizeError::NonFinite(format!(
                    "boundary_contacts[{ci}]"
                )));
            }
            let bf = outer(c.point - particles[ip].position, c.force);
            // The wall side of the pair is the contact point itself.
            let points = c.point_p.map(|pp| (pp, c.point));
            let (rve, weight) = assign(&grid, options.contacts, c.point, points)
                .ok_or(HomogenizeError::MissingSurfacePoints { contact: ci })?;
            accumulate(
                &mut t, &mut ncont, &mut omega, rve, weight, &bf, inv_v, inv_volume,
            );
        }
    }

    let mut rves = Vec::with_capacity(count);
    for iz in 0..n[2] {
        for iy in 0..n[1] {
            for ix in 0..n[0] {
                let r = grid.index([ix, iy, iz]);
                let box_centre = grid.cell_centre([ix, iy, iz]);
                let xi = match options.xi {
                    Xi::BoxCentre => box_centre - centre,
                    Xi::ParticleMean if npart[r] > 0 => sum_x[r] / npart[r] as f64 - centre,
                    Xi::ParticleMean => DVec3::ZERO,
                    Xi::MassCentroid if mass[r] > 0.0 => sum_mx[r] / mass[r] - centre,
                    Xi::MassCentroid => box_centre - centre,
                };
                let tr = t[r];
                let sym =
                    std::array::from_fn(|i| std::array::from_fn(|j| 0.5 * (tr[i][j] + tr[j][i])));
                rves.push(Rve {
                    t: tr,
                    sigma_prime: sym,
                    rho: mass[r] / v,
                    xi,
                    volume: v,
                    contacts: ncont[r],
                    particles: npart[r],
                });
            }
        }
    }

    // s, m, m̂, gravity and inertia couples.
    let mut s = [[0.0; 3]; 3];
    let mut m = [[[0.0; 3]; 3]; 3];
    let mut m_hat = [[[0.0; 3]; 3]; 3];
    let mut body = [[0.0; 3]; 3]; // Σ ρ' v ξ_m g_k, stored [m][k]
    let mut inertia_sum = [[0.0; 3]; 3]; // Σ ρ' v ξ_m a^ξ_k
    let mut residual_acc = DVec3::ZERO; // Σ ρ' v a^ξ
    for (r, rve) in rves.iter().enumerate() {
        add_scaled(&mut s, &rve.sigma_prime, rve.volume / volume);
        let xi = rve.xi.to_array();
        let len = rve.xi.length();
        for l in 0..3 {
            for k in 0..3 {
                for a in 0..3 {
                    m[l][k][a] += rve.sigma_prime[l][k] * xi[a] * rve.volume / volume;
                    if len > 0.0 {
                        m_hat[l][k][a] += rve.sigma_prime[l][k] * xi[a] / len * rve.volume / volume;
                    }
                }
            }
        }
        add_scaled(&mut body, &outer(rve.xi, gravity), rve.rho * rve.volume);
        if let Inertia::PerRve(a) = inertia {
            add_scaled(&mut inertia_sum, &outer(rve.xi, a[r]), rve.rho * rve.volume);
            residual_acc += a[r] * (rve.rho * rve.volume);
        }
    }

    // Couple-stress divergence D_mk = Σ_f σ'_lk n_l a_f ξ_m.
    let mut divergence = [[0.0; 3]; 3];
    for (r, axis, sign, area, on_boundary) in rve_faces(&grid) {
        if options.faces == Faces::Neighbours || (options.faces == Faces::Boundary && !on_boundary)
        {
            continue;
        }
        let rve = &rves[r];
        for mm in 0..3 {
            for k in 0..3 {
                divergence[mm][k] += rve.sigma_prime[axis][k] * sign * area * rve.xi[mm];
            }
        }
    }

    let mut inertia_tensor = None;
    let mut inertia_force = None;
    match inertia {
        Inertia::Unavailable => {}
        Inertia::PerRve(_) => {
            inertia_tensor = Some(inertia_sum);
            inertia_force = Some(residual_acc);
        }
        Inertia::ParticleAcceleration => {
            let mut m_in = 0.0;
            let mut ma = DVec3::ZERO;
            for (p, r) in particles.iter().zip(&member) {
                if r.is_some() {
                    m_in += p.mass;
                    ma += p.acceleration * p.mass;
                }
            }
            let mean_a = if m_in > 0.0 { ma / m_in } else { DVec3::ZERO };
            for (p, r) in particles.iter().zip(&member) {
                if r.is_some() {
                    let arm = p.position - centre;
                    add_scaled(
                        &mut inertia_sum,
                        &outer(arm, p.acceleration - mean_a),
                        p.mass,
                    );
                }
            }
            inertia_tensor = Some(inertia_sum);
            inertia_force = Some(ma);
        }
    }
    // Σ_Γ σ'_lk n_l a: the traction part of the linear-momentum residual.
    let mut traction = DVec3::ZERO;
    for (r, axis, sign, area, on_boundary) in rve_faces(&grid) {
        if on_boundary {
            traction += DVec3::from_array(rves[r].sigma_prime[axis]) * (sign * area);
        }
    }
    let weight = gravity * total_rho_v(&rves);
    let mut out = Stresses {
        volume,
        centre,
        rves,
        s,
        m,
        m_normalised: m_hat,
        sigma_omega: omega,
        sigma: None,
        sigma_no_inertia: [[0.0; 3]; 3],
        sigma_no_inertia_no_body_couple: [[0.0; 3]; 3],
        divergence,
        body_couple: body,
        inertia: inertia_tensor,
        momentum_residual: DVec3::ZERO,
        traction,
        weight,
        inertia_force,
    };
    out.derive();
    Ok(out)
}

impl Stresses {
    /// Recomputes the three σ variants and the residual from `s`, `D`, the body couple and the
    /// inertia term (eq. 10 solved for σ).
    fn derive(&mut self) {
        let v = self.volume;
        for mm in 0..3 {
            for k in 0..3 {
                let no_both = self.s[mm][k] - self.divergence[mm][k] / v;
                self.sigma_no_inertia_no_body_couple[mm][k] = no_both;
                self.sigma_no_inertia[mm][k] = no_both - self.body_couple[mm][k] / v;
            }
        }
        self.sigma = self.inertia.map(|i| {
            std::array::from_fn(|mm| {
                std::array::from_fn(|k| self.sigma_no_inertia[mm][k] + i[mm][k] / v)
            })
        });
        self.momentum_residual =
            self.traction + self.weight - self.inertia_force.unwrap_or(DVec3::ZERO);
    }

    /// Supplies `a^ξ` per RVE (m/s², the order of [`Stresses::rves`]) after the fact, e.g. from
    /// a central difference over neighbouring samples; fills [`Stresses::sigma`].
    pub fn set_micro_acceleration(&mut self, a_xi: &[DVec3]) {
        let mut tensor = [[0.0; 3]; 3];
        let mut force = DVec3::ZERO;
        for (rve, a) in self.rves.iter().zip(a_xi) {
            add_scaled(&mut tensor, &outer(rve.xi, *a), rve.rho * rve.volume);
            force += *a * (rve.rho * rve.volume);
        }
        self.inertia = Some(tensor);
        self.inertia_force = Some(force);
        self.derive();
    }

    /// Replaces the couple-stress divergence term `D` (N·m), e.g. by the neighbour scheme.
    pub fn set_divergence(&mut self, d: Tensor2) {
        self.divergence = d;
        self.derive();
    }
}

fn total_rho_v(rves: &[Rve]) -> f64 {
    rves.iter().map(|r| r.rho * r.volume).sum()
}
