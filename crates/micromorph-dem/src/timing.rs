//! Wall-clock time spent in each phase of the step, for profiling runs. Not part of the state:
//! it is neither checkpointed nor compared, and it never changes a result.

use std::time::Instant;

/// Seconds spent in each phase of [`crate::Simulation::step`], summed since the simulation was
/// built (or since [`PhaseTimes::default`] was stored back by the caller).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PhaseTimes {
    /// Prescribed bodies, pose checks, reordering, and the grain shapes of the step when the
    /// last step's integration did not prepare them (the first step, after a change through
    /// `grains_mut`, a reorder) (s).
    pub shapes: f64,
    /// Verlet-list checks and rebuilds with the history merge (s).
    pub broadphase: f64,
    /// Relative motions and the narrow phase with the contact law over candidate pairs, each
    /// force added to both grains' loads (s).
    pub narrow: f64,
    /// Per grain: walls and kinematic bodies, and the unbalanced-force sums of the loads (s).
    pub grains: f64,
    /// Energy and statistics reductions, the watchdog, contact records (s).
    pub reduce: f64,
    /// Leapfrog integration and its energies, and the next step's shapes and motions (s).
    pub integrate: f64,
}

impl PhaseTimes {
    /// Names and seconds of the phases, in step order.
    pub fn phases(&self) -> [(&'static str, f64); 6] {
        [
            ("shapes", self.shapes),
            ("broadphase", self.broadphase),
            ("narrow", self.narrow),
            ("grains", self.grains),
            ("reduce", self.reduce),
            ("integrate", self.integrate),
        ]
    }

    /// Total seconds over all phases.
    pub fn total(&self) -> f64 {
        self.phases().iter().map(|p| p.1).sum()
    }
}

/// A stopwatch handing out the time since its last lap.
pub(crate) struct Lap(Instant);

impl Lap {
    pub(crate) fn start() -> Lap {
        Lap(Instant::now())
    }

    /// Seconds since the previous lap (or the start).
    pub(crate) fn lap(&mut self) -> f64 {
        let now = Instant::now();
        let s = now.duration_since(self.0).as_secs_f64();
        self.0 = now;
        s
    }
}
