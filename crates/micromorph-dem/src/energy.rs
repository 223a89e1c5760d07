//! Energy account and contact-solver statistics of a run.

use micromorph_geometry::ContactStatus;

/// Energies (J) at the last force evaluation, and cumulative losses and work.
///
/// Balance: `kinetic + rotational + elastic + gravitational + dissipated − work_by_bodies` is
/// constant up to the integrator's O(Δt²) error.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct EnergyLedger {
    /// Translational kinetic energy at the full step (J).
    pub kinetic: f64,
    /// Rotational kinetic energy (J).
    pub rotational: f64,
    /// Elastic energy stored in the contacts (J).
    pub elastic: f64,
    /// Gravitational potential `−Σ m g·x` (J).
    pub gravitational: f64,
    /// Cumulative dissipation: dashpots, Coulomb slip, background damping (J).
    pub dissipated: f64,
    /// Cumulative work done on the grains by kinematic bodies (J).
    pub work_by_bodies: f64,
    /// Background-damping loss of the current step (J), already in `dissipated`.
    pub dissipated_pending: f64,
}

impl EnergyLedger {
    /// All fields in declaration order (the checkpoint layout).
    pub fn to_array(&self) -> [f64; 7] {
        [
            self.kinetic,
            self.rotational,
            self.elastic,
            self.gravitational,
            self.dissipated,
            self.work_by_bodies,
            self.dissipated_pending,
        ]
    }

    /// The inverse of [`EnergyLedger::to_array`].
    pub fn from_array(e: [f64; 7]) -> Self {
        EnergyLedger {
            kinetic: e[0],
            rotational: e[1],
            elastic: e[2],
            gravitational: e[3],
            dissipated: e[4],
            work_by_bodies: e[5],
            dissipated_pending: e[6],
        }
    }

    /// `kinetic + rotational + elastic + gravitational + dissipated − work_by_bodies` (J).
    pub fn total(&self) -> f64 {
        self.kinetic + self.rotational + self.elastic + self.gravitational + self.dissipated
            - self.work_by_bodies
    }
}

/// Contact-geometry solver statistics over all narrow-phase solves of a run.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct SolverStats {
    /// Solves.
    pub solves: u64,
    /// Rejected early by a separating direction.
    pub separated: u64,
    /// Solves that hit the iteration cap (reported, never silently dropped).
    pub not_converged: u64,
    /// Total Newton iterations.
    pub iterations: u64,
    /// Largest iteration count of one solve.
    pub max_iterations: u32,
}

impl SolverStats {
    /// Adds another set of counts.
    pub fn merge(&mut self, other: &SolverStats) {
        self.solves += other.solves;
        self.separated += other.separated;
        self.not_converged += other.not_converged;
        self.iterations += other.iterations;
        self.max_iterations = self.max_iterations.max(other.max_iterations);
    }

    /// Counts one solve.
    pub fn add(&mut self, status: ContactStatus, iterations: u32) {
        self.solves += 1;
        self.iterations += u64::from(iterations);
        self.max_iterations = self.max_iterations.max(iterations);
        match status {
            ContactStatus::Separated => self.separated += 1,
            ContactStatus::NotConverged => self.not_converged += 1,
            _ => {}
        }
    }
}

/// The `energy.csv` header: time and every ledger term in joules.
pub const ENERGY_CSV_HEADER: &str = "time,step,kinetic,rotational,elastic,gravitational,dissipated,work_by_bodies,total,contacts,unbalanced_force_ratio";

/// One `energy.csv` row for a simulation's current state.
pub fn energy_csv_row(sim: &crate::Simulation) -> String {
    let e = &sim.energy;
    format!(
        "{:e},{},{:e},{:e},{:e},{:e},{:e},{:e},{:e},{},{:e}",
        sim.time,
        sim.step,
        e.kinetic,
        e.rotational,
        e.elastic,
        e.gravitational,
        e.dissipated,
        e.work_by_bodies,
        e.total(),
        sim.contacts().len(),
        sim.unbalanced_force_ratio()
    )
}

impl SolverStats {
    /// The statistics as a JSON object (for `run.json`).
    pub fn to_json(&self) -> String {
        let mean = if self.solves > 0 {
            self.iterations as f64 / self.solves as f64
        } else {
            0.0
        };
        format!(
            "{{\"solves\": {}, \"separated\": {}, \"not_converged\": {}, \"mean_iterations\": {mean}, \"max_iterations\": {}}}",
            self.solves, self.separated, self.not_converged, self.max_iterations
        )
    }
}
