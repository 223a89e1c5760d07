//! The simulation: particle store, contacts with history, and the step of DESIGN §2.

use glam::DVec3;
use micromorph_broadphase::VerletList;
use micromorph_contact::{
    BodyMotion, ContactHistory, PairParameters, RelativeMotion, effective_mass, evaluate,
    torque_about,
};
use micromorph_geometry::{
    ContactStatus, Ellipsoid, bounding_sphere_gap, ellipsoid_ellipsoid,
    ellipsoid_ellipsoid_without_tensors, ellipsoid_plane, rigid_drift_squared, separated_along,
    separation_along, sphere_plane, sphere_sphere_without_tensors, spheres_apart,
};
use micromorph_integrator::{InverseInertia, RigidBody};
use rayon::prelude::*;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

use crate::config::{DemError, EngineConfig, KinematicBody, Wall};
use crate::energy::{EnergyLedger, SolverStats};
use crate::pair_ranges::{self, PairRange};
use crate::pair_sleep;
use crate::prefetch::prefetch;
use crate::rng::Rng;
use crate::timing::{Lap, PhaseTimes};
use crate::wall_neighbours::{self, WallNeighbours};

/// Most kinematic bodies a scene may have (their forces are reduced in fixed-size arrays).
pub const MAX_KINEMATIC: usize = 4;

/// The particle store (structure of arrays, stable ids).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Grains {
    /// Stable ids.
    pub id: Vec<u64>,
    /// Semi-axes along body x, y, z (m).
    pub semi_axes: Vec<DVec3>,
    /// Material index.
    pub material: Vec<usize>,
    /// Dynamic state.
    pub body: Vec<RigidBody>,
}

impl Grains {
    /// Number of grains.
    pub fn len(&self) -> usize {
        self.id.len()
    }
    /// True when there are no grains.
    pub fn is_empty(&self) -> bool {
        self.id.is_empty()
    }
    /// Adds a grain.
    pub fn push(&mut self, id: u64, semi_axes: DVec3, material: usize, body: RigidBody) {
        self.id.push(id);
        self.semi_axes.push(semi_axes);
        self.material.push(material);
        self.body.push(body);
    }
}

/// The partner of a grain in a contact.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Partner {
    /// Another grain (index into the store).
    Grain(u32),
    /// A wall (index).
    Wall(u16),
    /// A kinematic body (index).
    Body(u16),
}

/// One active contact of the last step (what homogenization, output and energy read).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ContactRecord {
    /// Grain index (body 1 of the contact).
    pub grain: u32,
    /// Partner (body 2).
    pub partner: Partner,
    /// Contact point (m).
    pub point: DVec3,
    /// Surface point on the grain (m).
    pub point_grain: DVec3,
    /// Surface point on the partner (m).
    pub point_partner: DVec3,
    /// Normal from the grain to the partner.
    pub normal: DVec3,
    /// Force on the grain from the partner (N).
    pub force: DVec3,
    /// Overlap (m).
    pub depth: f64,
}

/// Forgets a contact's history, writing only when there is something to forget: most slots are
/// already empty, and skipping the store keeps their cache lines clean (large beds are
/// memory-bound).
#[inline(always)]
fn reset(h: &mut ContactHistory) {
    if holds_contact(h) {
        *h = ContactHistory::default();
    }
}

/// True when a history slot holds a contact (anything [`reset`] would forget).
#[inline(always)]
fn holds_contact(h: &ContactHistory) -> bool {
    h.normal != DVec3::ZERO || h.stiffness != 0.0
}

/// Result of one pair in the narrow phase.
#[derive(Clone, Copy, Debug, Default)]
struct PairResult {
    force2: DVec3,
    /// `|force2|` (N).
    force_magnitude: f64,
    point: DVec3,
    elastic: f64,
    dissipated: f64,
    depth_ratio: f64,
    status: Option<(ContactStatus, u32)>,
}

/// What one chunk of pair results adds up to.
#[derive(Clone, Copy, Debug, Default)]
struct PairSummary {
    stats: SolverStats,
    elastic: f64,
    dissipated: f64,
    /// The sum of the pairs' force magnitudes (N), each counted once.
    force_magnitudes: f64,
    /// Deepest overlap ratio and its pair index.
    worst: (f64, usize),
}

impl PairSummary {
    /// Adds pair `p`'s result; pairs are added in pair order.
    #[inline]
    fn add(&mut self, r: &PairResult, p: usize) {
        if let Some((status, it)) = r.status {
            self.stats.add(status, it);
        }
        self.elastic += r.elastic;
        self.dissipated += r.dissipated;
        self.force_magnitudes += r.force_magnitude;
        if r.depth_ratio > self.worst.0 {
            self.worst = (r.depth_ratio, p);
        }
    }
}

/// A task's part of one pair chunk's summary. A chunk is summed in pair order from its first
/// pair; when a task's pairs begin inside a chunk, it keeps their results, and they are added,
/// in order, to the sum of the task before it.
enum SummaryPiece {
    /// A chunk summed from its first pair.
    Sum(PairSummary),
    /// The rest of the previous piece's chunk: pair indices and results.
    Continue(Vec<(usize, PairResult)>),
}

/// Force and torque on one grain (N, N m, world): what the integrator reads. (The sum of the
/// force magnitudes the unbalanced-force ratio needs is kept per pair and per wall contact, not
/// per grain: a pair's force counts for both its grains, so it is one root per pair instead of
/// two, and the pair loop reads and writes 48 bytes of its partner's load instead of 56.)
#[derive(Clone, Copy, Debug, Default)]
struct GrainLoad {
    force: DVec3,
    torque: DVec3,
}

impl GrainLoad {
    /// Adds the contact force `f` (N) acting at `point` on the grain centred at `centre`: the
    /// one place walls, bodies and pairs add forces. The pair loop skips a pair out of contact
    /// (a zero force): the sums start at +0, and adding ±0 to +0 or to a non-zero number
    /// changes nothing.
    #[inline]
    fn add(&mut self, f: DVec3, point: DVec3, centre: DVec3) {
        self.force += f;
        self.torque += torque_about(point, centre, f);
    }
}

/// What the pair loop reads of a grain besides its shape: its motion, and in the spare bytes of
/// the motion's second cache line its bounding radius (m). A pair of spheres reads nothing else
/// of its grains, one line fewer per partner than with the shape's leading line (cachegrind:
/// 5 % fewer L2 misses on the peer's 20k spheres); a pair out of reach is rejected from it too.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct GrainMotion {
    motion: BodyMotion,
    /// `Ellipsoid::bounding_radius` of the grain's shape (m): a sphere's radius.
    bounding_radius: f64,
}

impl GrainMotion {
    /// `bounding_spheres_apart` of the two grains' shapes, from their motions: the same bits.
    #[inline(always)]
    fn bounding_spheres_apart(&self, other: &GrainMotion) -> bool {
        spheres_apart(
            self.motion.centre,
            self.bounding_radius,
            other.motion.centre,
            other.bounding_radius,
        )
    }

    /// `sphere_pair_without_tensors` of two spheres, from their motions: the same bits.
    #[inline(always)]
    fn sphere_pair(&self, other: &GrainMotion) -> micromorph_geometry::ContactGeometry {
        sphere_sphere_without_tensors(
            self.motion.centre,
            self.bounding_radius,
            other.motion.centre,
            other.bounding_radius,
        )
    }
}

/// Grains per chunk of the per-grain passes; their sums are added in this fixed grouping, so
/// the bits do not depend on the thread count.
const GRAIN_CHUNK: usize = 1024;

/// What one grain's wall and kinematic-body contacts add up to in a step: the start of its load
/// (force, torque) and its shares of the step's totals (contact energies, power on kinematic
/// bodies, the sum of the force magnitudes, its deepest wall or body overlap as a ratio of its
/// minor semi-axis). Its pair contacts' energies are summed per pair chunk instead.
#[derive(Clone, Copy, Debug, Default)]
struct GrainSums {
    load: GrainLoad,
    elastic: f64,
    dissipated: f64,
    power: f64,
    depth_ratio: f64,
    /// The sum of the contacts' force magnitudes (N).
    force_magnitudes: f64,
}

/// What one chunk of grains' wall and body contacts add up to (energies, power, force
/// magnitudes, body forces) and what the watchdog needs from them: the deepest wall or body
/// overlap (ratio, grain; ties to the lower index).
#[derive(Clone, Copy, Debug, Default)]
struct GrainTotals {
    elastic: f64,
    dissipated: f64,
    power: f64,
    force_magnitudes: f64,
    body_force: [DVec3; MAX_KINEMATIC],
    worst: (f64, usize),
}

/// What one chunk of the wall and body pass gives: its totals, the grains it found near a wall
/// or body (on a full pass) and its contact records (on a recorded step), in grain order.
type WallChunk = (GrainTotals, (Vec<u32>, Vec<ContactRecord>));

/// How the narrow phase splits the pair list between its tasks (`pair_ranges`), kept from
/// step to step: it depends only on the pair list, the number of grains and the thread count.
#[derive(Clone, Debug)]
struct NarrowSplit {
    threads: usize,
    grains: usize,
    ranges: Vec<PairRange>,
    /// The indices of the pairs that cross from a block to a later one, ascending.
    crossing: Vec<u32>,
}

/// What one chunk of the integration pass found: its sums (kinetic, rotational, damping and
/// gravitational energy terms, then the unbalanced-force numerator), whether some grain cannot
/// be a shape, whether some grain moved beyond the skin, and the largest square of the grains'
/// rigid support drifts (`micromorph_geometry::rigid_drift_squared`).
type IntegratedChunk = ([f64; 5], bool, bool, f64);

/// What [`prepare`] found.
#[derive(Clone, Copy, Debug)]
struct Prepared {
    /// Some grain cannot be a shape (a non-finite pose or invalid semi-axes).
    invalid: bool,
    /// The pair list must be rebuilt: it is stale, or some grain moved more than skin/2.
    rebuild: bool,
    /// Every grain is an exact sphere: the pair loop can take the closed form without asking
    /// each pair (the same bits as the general path, which would take it too). Only semi-axes
    /// decide it, and they change only between steps, so [`prepare`] finds it and the
    /// integration passes it on.
    spheres: bool,
    /// A bound on the support drift of every grain from the shapes before (m,
    /// `Ellipsoid::support_drift`); `None` when there were none to compare with.
    drift: Option<f64>,
}

/// One parallel pass over the bodies that writes everything the pair and grain loops read of
/// them: the shape, the motion, and the mass packed apart (the pair loop would otherwise touch a
/// whole rigid body's cache line for one number). The same pass checks each
/// grain's displacement against the Verlet skin. Needed only when the last step's integration,
/// which does the same per grain while it holds the body, did not (see `Scratch::next`).
fn prepare(
    grains: &Grains,
    verlet: &VerletList,
    built_radii: &[f64],
    scratch: &mut Scratch,
    dt: f64,
) -> Prepared {
    let n = grains.len();
    let invalid = AtomicBool::new(false);
    let stale = verlet.stale(n) || built_radii.len() != n;
    let moved = AtomicBool::new(false);
    let not_sphere = AtomicBool::new(false);
    // The largest parts of the drifts, as the bits of non-negative f64s (ordered like the
    // numbers).
    let (rigid2, grow) = (AtomicU64::new(0), AtomicU64::new(0));
    // Unposed shapes (a sphere step's, met only by a reorder within the next sphere step,
    // which keeps no sleep) give no drift to measure: every shape is written below anyway.
    let known = scratch.shapes.len() == n && !std::mem::take(&mut scratch.shapes_unposed);
    let reference = verlet.reference_positions();
    scratch.resize_prepared(n);
    grains
        .body
        .par_iter()
        .zip(&grains.semi_axes)
        .zip(scratch.shapes.par_iter_mut())
        .zip(scratch.motions.par_iter_mut())
        .zip(scratch.masses.par_iter_mut())
        .enumerate()
        .for_each(|(k, ((((b, a), shape), motion), mass))| {
            let old = *shape;
            let (bad, far) = prepare_grain(
                b,
                &b.inverse_inertia(),
                *a,
                (!stale).then(|| reference[k]),
                verlet,
                dt,
                (&mut *shape, motion, mass),
            );
            if known {
                let d = old.support_drift_parts(shape);
                rigid2.fetch_max(d.0.to_bits(), Ordering::Relaxed);
                grow.fetch_max(d.1.to_bits(), Ordering::Relaxed);
            }
            if bad {
                invalid.store(true, Ordering::Relaxed);
            }
            // A grain grown since the build (its semi-axes changed between steps) may reach
            // pairs the list does not hold.
            if far || (!stale && a.max_element() > built_radii[k]) {
                moved.store(true, Ordering::Relaxed);
            }
            if !shape.is_sphere() {
                not_sphere.store(true, Ordering::Relaxed);
            }
        });
    Prepared {
        invalid: invalid.load(Ordering::Relaxed),
        rebuild: stale || moved.load(Ordering::Relaxed),
        spheres: !not_sphere.load(Ordering::Relaxed),
        drift: known.then(|| {
            let max = |x: &AtomicU64| f64::from_bits(x.load(Ordering::Relaxed));
            drift_bound(max(&rigid2), max(&grow))
        }),
    }
}

/// The bound on every grain's support drift from the largest rigid part squared (m²) and the
/// largest growth (m) of any grain (`Ellipsoid::support_drift_parts`): one root for all.
fn drift_bound(max_rigid2: f64, max_grow: f64) -> f64 {
    max_rigid2.sqrt() + max_grow
}

/// One grain's part of [`prepare`]: writes its shape (a unit-sphere placeholder when the pose
/// cannot be one), motion and mass, and returns (invalid, moved beyond the skin
/// from `reference`). `inverse` is the body's inverse inertia at its current orientation.
#[inline(always)]
fn prepare_grain(
    b: &RigidBody,
    inverse: &InverseInertia,
    a: DVec3,
    reference: Option<DVec3>,
    verlet: &VerletList,
    dt: f64,
    (shape, motion, mass): (&mut Ellipsoid, &mut GrainMotion, &mut f64),
) -> (bool, bool) {
    let invalid = pose_shape(shape, b, a);
    let moved = reference.is_some_and(|r| verlet.moved_beyond_skin(b.position, r));
    *motion = grain_motion(b, inverse, a.max_element(), dt);
    *mass = b.mass;
    (invalid, moved)
}

/// Writes the shape of the grain with body `b` and semi-axes `a` (m) to `shape`, or the
/// placeholder when the pose cannot be one; returns whether it could not.
#[inline(always)]
fn pose_shape(shape: &mut Ellipsoid, b: &RigidBody, a: DVec3) -> bool {
    // A sphere whose slot already holds its semi-axes (every step but the first) is moved in
    // place, which writes only its centre and orientation: the same bits as a new shape.
    // Other grains are built anew, without reading the old slot.
    let built = if a.x == a.y && a.y == a.z && shape.semi_axes() == a {
        shape.set_pose(b.position, b.orientation)
    } else {
        Ellipsoid::new(b.position, b.orientation, a).map(|e| *shape = e)
    };
    let invalid = built.is_err();
    if invalid {
        *shape = placeholder_shape();
    }
    invalid
}

/// What the pair loop reads of the grain with body `b` (inverse inertia `inverse` at its
/// orientation) and bounding radius `bounding_radius` (m) for a step of `dt` (s).
#[inline(always)]
fn grain_motion(
    b: &RigidBody,
    inverse: &InverseInertia,
    bounding_radius: f64,
    dt: f64,
) -> GrainMotion {
    GrainMotion {
        motion: BodyMotion {
            centre: b.position,
            velocity_half: b.velocity,
            angular_velocity_half: b.angular_velocity,
            velocity: b.velocity_now(dt),
            angular_velocity: b.angular_velocity_now_with(inverse, dt),
        },
        bounding_radius,
    }
}

/// The shape that stands in for a grain whose pose is not a shape (the step stops on it).
fn placeholder_shape() -> Ellipsoid {
    Ellipsoid::sphere(DVec3::ZERO, 1.0).expect("unit sphere")
}

/// Buffers reused from step to step (never part of the state: checkpoints skip them). Fresh
/// vectors every step cost page faults and copies that dominated large beds.
#[derive(Clone, Debug, Default)]
struct Scratch {
    shapes: Vec<Ellipsoid>,
    /// The shapes' centres and orientations are those of an earlier step, the rest is current:
    /// a step of spheres without kinematic bodies reads no shape, and does not pose them
    /// (2 of the 19.5 cache lines per grain it fetched on the peer's 20k spheres).
    /// [`Scratch::pose_shapes`] brings them up to date.
    shapes_unposed: bool,
    positions: Vec<DVec3>,
    motions: Vec<GrainMotion>,
    masses: Vec<f64>,
    /// Results of the pairs that cross between the narrow phase's tasks, by pair index
    /// (only those entries are written and read).
    results: Vec<PairResult>,
    /// On a recorded step, the record (or none) of each crossing pair, by its place in the
    /// split's list of them.
    crossing_records: Vec<Option<ContactRecord>>,
    /// On a recorded step, each narrow-phase task's contact records, in pair order (kept so
    /// their room is reused: a recorded step of 20k spheres lists 6 MB of them).
    task_records: Vec<Vec<ContactRecord>>,
    loads: Vec<GrainLoad>,
    /// Every load is zero: the last step's integration cleared each after reading it, while
    /// its line was at hand, so the next wall pass need not clear the grains it does not visit.
    loads_cleared: bool,
    /// Force of each grain on each kinematic body (`bodies.len()` per grain, at least one slot).
    body_force: Vec<DVec3>,
    /// The next step's [`prepare`], done by the integration pass of the last step while it
    /// held each body, for the time step it was done at (`None` once anything it read may
    /// have changed).
    next: Option<(f64, Prepared)>,
    /// The grains the wall and body pass visits between its full passes (`None`: the next
    /// pass is a full one).
    near_walls: Option<WallNeighbours>,
}

impl Scratch {
    /// Sizes the buffers [`prepare`] writes for `n` grains.
    fn resize_prepared(&mut self, n: usize) {
        self.shapes.resize(n, placeholder_shape());
        self.motions.resize(n, GrainMotion::default());
        self.masses.resize(n, 0.0);
    }

    /// Poses the shapes that the last steps left unposed (`shapes_unposed`) at the grains'
    /// poses: the shapes those steps would have left, to the bit (`Ellipsoid::set_pose`). To
    /// be called before anything changes the grains.
    fn pose_shapes(&mut self, grains: &Grains) {
        if std::mem::take(&mut self.shapes_unposed) {
            self.shapes
                .par_iter_mut()
                .zip(&grains.body)
                .zip(&grains.semi_axes)
                .for_each(|((shape, b), a)| {
                    pose_shape(shape, b, *a);
                });
        }
    }
}

/// A DEM simulation of ellipsoidal grains.
#[derive(Clone, Debug)]
pub struct Simulation {
    /// Settings.
    pub config: EngineConfig,
    /// The grains: read with [`Simulation::grains`], changed between steps through
    /// [`Simulation::grains_mut`].
    pub(crate) grains: Grains,
    /// Plane walls.
    pub walls: Vec<Wall>,
    /// Kinematic bodies (the pile).
    pub bodies: Vec<KinematicBody>,
    /// Steps taken.
    pub step: u64,
    /// Time (s).
    pub time: f64,
    /// Energy account.
    pub energy: EnergyLedger,
    /// Contact-solver statistics.
    pub stats: SolverStats,
    /// The seeded generator (state saved in checkpoints).
    pub rng: Rng,
    pub(crate) verlet: VerletList,
    /// Each grain's bounding radius at the last Verlet build (m): a grain grown since (through
    /// [`Simulation::grains_mut`]) may reach pairs the list does not hold, so it forces a build.
    pub(crate) built_radii: Vec<f64>,
    pub(crate) pair_hist: Vec<ContactHistory>,
    /// How far any supporting plane of any pair may have moved since the run began (m): twice
    /// the largest support drift of a grain, summed over the steps and over changes between
    /// them. A pair found a gap `g` apart may be skipped until this has grown by `g/2`
    /// (`pair_sleep`).
    pub(crate) travel: f64,
    /// Some pair may be asleep. A bed of spheres steps without sleep and without counting
    /// `travel`: its first step wakes every pair.
    pub(crate) pairs_may_sleep: bool,
    /// Wall then body histories, `walls.len() + bodies.len()` per grain.
    pub(crate) ext_hist: Vec<ContactHistory>,
    /// Per grain: some wall or body slot of `ext_hist` holds a contact. A grain without one
    /// that is far from every wall skips its slots altogether (large beds are memory-bound,
    /// and most grains touch no wall).
    ext_touched: Vec<bool>,
    adjacency_start: Vec<u32>,
    adjacency: Vec<u32>,
    /// The narrow phase's split of the pair list for a thread count and number of grains, and
    /// the pairs that cross between its blocks (`pair_ranges::balanced_split`); `None` until a
    /// step needs them, and again whenever the pair list changes.
    split: Option<NarrowSplit>,
    records: Vec<ContactRecord>,
    record_contacts: bool,
    body_forces: Vec<DVec3>,
    unbalanced: f64,
    phase_times: PhaseTimes,
    scratch: Scratch,
}

impl Simulation {
    /// A simulation of `grains` between `walls` with kinematic `bodies`, seeded by `seed`.
    /// Validates the settings and the bodies; the error names the key and the value.
    pub fn new(
        config: EngineConfig,
        grains: Grains,
        walls: Vec<Wall>,
        bodies: Vec<KinematicBody>,
        seed: u64,
    ) -> Result<Self, DemError> {
        let mut sim = Self::assemble(config, grains, walls, bodies, seed)?;
        sim.check_initial_overlaps()?;
        for b in &sim.bodies {
            sim.check_body_overlaps(b)?;
        }
        Ok(sim)
    }

    /// Validates and builds the simulation without the initial-overlap check (a checkpoint's
    /// state comes from a run, possibly one the watchdog stopped for an overlap).
    pub(crate) fn assemble(
        config: EngineConfig,
        grains: Grains,
        walls: Vec<Wall>,
        bodies: Vec<KinematicBody>,
        seed: u64,
    ) -> Result<Self, DemError> {
        config.validate()?;
        let nm = config.materials.len();
        for (i, m) in grains.material.iter().enumerate() {
            if *m >= nm {
                return Err(DemError::Invalid(format!(
                    "grain {} material = {m}: only {nm} materials",
                    grains.id[i]
                )));
            }
        }
        for (i, w) in walls.iter().enumerate() {
            if w.material >= nm {
                return Err(DemError::Invalid(format!(
                    "walls[{i}].material = {}: only {nm} materials",
                    w.material
                )));
            }
        }
        if bodies.len() > MAX_KINEMATIC {
            return Err(DemError::Invalid(format!(
                "kinematic bodies: {} given, at most {MAX_KINEMATIC} allowed",
                bodies.len()
            )));
        }
        for (i, (x, a)) in grains
            .body
            .iter()
            .map(|b| b.position)
            .zip(&grains.semi_axes)
            .enumerate()
        {
            if !x.is_finite() || !a.is_finite() || a.min_element() <= 0.0 {
                return Err(DemError::Invalid(format!(
                    "grain {}: position {:?}, semi_axes {:?}: need finite values and positive semi-axes",
                    grains.id[i],
                    x.to_array(),
                    a.to_array()
                )));
            }
            for (k, w) in walls.iter().enumerate() {
                if (x - w.plane.point()).dot(w.plane.normal()) < 0.0 {
                    return Err(DemError::Invalid(format!(
                        "grain {} at {:?} lies behind walls[{k}] (point {:?}, normal {:?})",
                        grains.id[i],
                        x.to_array(),
                        w.plane.point().to_array(),
                        w.plane.normal().to_array()
                    )));
                }
            }
        }
        let n = grains.len();
        let ext = walls.len() + bodies.len();
        let mut sim = Simulation {
            verlet: VerletList::new(config.skin),
            built_radii: Vec::new(),
            config,
            grains,
            walls,
            bodies,
            step: 0,
            time: 0.0,
            energy: EnergyLedger::default(),
            stats: SolverStats::default(),
            rng: Rng::new(seed),
            pair_hist: Vec::new(),
            travel: 0.0,
            pairs_may_sleep: false,
            ext_hist: vec![ContactHistory::default(); n * ext.max(1)],
            ext_touched: vec![false; n],
            adjacency_start: vec![0; n + 1],
            adjacency: Vec::new(),
            split: None,
            records: Vec::new(),
            record_contacts: true,
            body_forces: Vec::new(),
            unbalanced: 0.0,
            phase_times: PhaseTimes::default(),
            scratch: Scratch::default(),
        };
        sim.body_forces = vec![DVec3::ZERO; sim.bodies.len()];
        Ok(sim)
    }

    /// The grains (ids, semi-axes, materials and dynamic state, in the store's current order).
    pub fn grains(&self) -> &Grains {
        &self.grains
    }

    /// The grains, to change between steps (positions, velocities, orientations, semi-axes,
    /// flags). The shapes and motions the last step prepared for the next one are dropped, so
    /// the next step sees every change: a grain moved by more than skin/2, or grown beyond its
    /// bounding radius at the last pair-list build, gets a new pair list. The number of grains
    /// must not change (the next step refuses it).
    pub fn grains_mut(&mut self) -> &mut Grains {
        self.forget_prepared();
        &mut self.grains
    }

    /// Drops the shapes and motions prepared for the next step (anything they were made from
    /// may change), and first poses the shapes the last steps left unposed, while the grains
    /// are still what those steps left.
    fn forget_prepared(&mut self) {
        self.scratch.pose_shapes(&self.grains);
        self.scratch.next = None;
        self.scratch.near_walls = None;
    }

    /// Adds twice the largest support drift of a grain (m) since the shapes before to
    /// `travel`; with none to compare with (`None`), every sleeping pair wakes.
    fn account_drift(&mut self, drift: Option<f64>) {
        match drift {
            Some(d) => self.travel += 2.0 * d,
            None => pair_sleep::wake_all(&mut self.pair_hist),
        }
    }

    /// The travel (m) the next step starts from: `travel`, plus what its [`prepare`] will add
    /// for grains changed since the last step (through `grains_mut`), so that a checkpoint
    /// written in between resumes to the same sleeps. (A bed now of exact spheres adds
    /// nothing: its step keeps no sleep.)
    pub(crate) fn travel_at_next_step(&self) -> f64 {
        let shapes = &self.scratch.shapes;
        if self.scratch.next.is_some() || shapes.len() != self.grains.len() {
            return self.travel;
        }
        let g = &self.grains;
        // (The same bound as that `prepare` will find.)
        let (rigid2, grow, spheres) = g
            .body
            .iter()
            .zip(&g.semi_axes)
            .zip(shapes)
            .map(|((b, a), old)| {
                let new = Ellipsoid::new(b.position, b.orientation, *a)
                    .unwrap_or_else(|_| placeholder_shape());
                (old.support_drift_parts(&new), new.is_sphere())
            })
            .fold((0.0, 0.0, true), |(r, g, s), ((x, y), z)| {
                (f64::max(r, x), f64::max(g, y), s && z)
            });
        if spheres {
            self.travel
        } else {
            self.travel + 2.0 * drift_bound(rigid2, grow)
        }
    }

    /// How many candidate pairs are skipped by the next step because they cannot touch yet
    /// (their last rejection found them too far apart; see docs/engine.md).
    pub fn sleeping_pairs(&self) -> usize {
        let travel = self.travel;
        self.pair_hist
            .iter()
            .filter(|h| pair_sleep::asleep(h, travel))
            .count()
    }

    /// Refuses a start with overlaps beyond the watchdog limit (they would explode at once).
    fn check_initial_overlaps(&mut self) -> Result<(), DemError> {
        let positions: Vec<DVec3> = self.grains.body.iter().map(|b| b.position).collect();
        self.rebuild(&positions);
        let shape = |k: usize| {
            let b = &self.grains.body[k];
            Ellipsoid::new(b.position, b.orientation, self.grains.semi_axes[k])
        };
        for &(i, j) in self.verlet.pairs() {
            let (a, b) = (shape(i as usize), shape(j as usize));
            let (Ok(a), Ok(b)) = (a, b) else { continue };
            let g = ellipsoid_ellipsoid(&a, &b, None, &self.config.solver);
            let ratio = g.depth / a.min_semi_axis().min(b.min_semi_axis());
            if ratio > self.config.max_overlap_ratio {
                return Err(DemError::Invalid(format!(
                    "grains {} and {} start overlapping by {:.3} × the minor semi-axis (limit max_overlap_ratio = {})",
                    self.grains.id[i as usize],
                    self.grains.id[j as usize],
                    ratio,
                    self.config.max_overlap_ratio
                )));
            }
        }
        Ok(())
    }

    /// Refuses a kinematic body that starts overlapping a grain beyond the watchdog limit (the
    /// first step would stop with a misleading diagnosis about Δt).
    fn check_body_overlaps(&self, body: &KinematicBody) -> Result<(), DemError> {
        let shape = Ellipsoid::new(body.position, body.orientation, body.semi_axes)
            .map_err(|e| DemError::Invalid(format!("kinematic body: {e}")))?;
        let g = &self.grains;
        for k in 0..g.len() {
            let b = &g.body[k];
            let reach = shape.bounding_radius() + g.semi_axes[k].max_element();
            if b.position.distance_squared(body.position) > reach * reach {
                continue;
            }
            let Ok(e) = Ellipsoid::new(b.position, b.orientation, g.semi_axes[k]) else {
                continue; // an invalid grain is refused by the shape pass, with its id
            };
            let ratio = ellipsoid_ellipsoid(&e, &shape, None, &self.config.solver).depth
                / e.min_semi_axis();
            if ratio > self.config.max_overlap_ratio {
                return Err(DemError::Invalid(format!(
                    "kinematic body at {:?} m starts overlapping grain {} by {ratio:.3} × its minor semi-axis (limit max_overlap_ratio = {})",
                    body.position.to_array(),
                    g.id[k],
                    self.config.max_overlap_ratio
                )));
            }
        }
        Ok(())
    }

    /// Replaces the settings between stages (e.g. deposition, then pile driving at another
    /// damping); validated first. Contacts keep their history; the Verlet list is rebuilt when
    /// the skin changes.
    pub fn set_config(&mut self, config: EngineConfig) -> Result<(), DemError> {
        config.validate()?;
        self.forget_prepared();
        let nm = config.materials.len();
        let used = self.grains.material.iter().copied();
        let used = used.chain(self.walls.iter().map(|w| w.material));
        if let Some(m) = used
            .chain(self.bodies.iter().map(|b| b.material))
            .find(|&m| m >= nm)
        {
            return Err(DemError::Invalid(format!(
                "materials: {nm} given, but material {m} is in use"
            )));
        }
        if config.skin != self.config.skin {
            let positions: Vec<DVec3> = self.grains.body.iter().map(|b| b.position).collect();
            let radii = self.bounding_radii();
            let old_pairs = self.verlet.pairs().to_vec();
            let old_hist = std::mem::take(&mut self.pair_hist);
            self.verlet = VerletList::new(config.skin);
            self.config = config;
            self.rebuild_from(&old_pairs, &old_hist, &positions, &radii);
        } else {
            self.config = config;
        }
        Ok(())
    }

    /// Adds a kinematic body to a running simulation (the pile, after deposition) and returns
    /// its index in [`Simulation::bodies`]; its contact histories start empty.
    pub fn add_body(&mut self, body: KinematicBody) -> Result<usize, DemError> {
        if self.bodies.len() >= MAX_KINEMATIC {
            return Err(DemError::Invalid(format!(
                "kinematic bodies: at most {MAX_KINEMATIC} allowed"
            )));
        }
        if body.material >= self.config.materials.len() {
            return Err(DemError::Invalid(format!(
                "kinematic body material = {}: only {} materials",
                body.material,
                self.config.materials.len()
            )));
        }
        self.check_body_overlaps(&body)?;
        let old = (self.walls.len() + self.bodies.len()).max(1);
        let used = self.walls.len() + self.bodies.len();
        let ext = std::mem::take(&mut self.ext_hist);
        self.ext_hist = ext
            .chunks(old)
            .flat_map(|c| {
                c[..used]
                    .iter()
                    .copied()
                    .chain(std::iter::once(ContactHistory::default()))
            })
            .collect();
        self.bodies.push(body);
        self.body_forces.push(DVec3::ZERO);
        Ok(self.bodies.len() - 1)
    }

    /// Contacts active in the last step, when it was recorded (see
    /// [`Simulation::set_record_contacts`]); empty after a step that was not.
    pub fn contacts(&self) -> &[ContactRecord] {
        &self.records
    }

    /// Whether the next steps write their contact records (on by default). A driver that reads
    /// [`Simulation::contacts`] only every N steps turns this off in between: records are the
    /// larger part of the per-pair output, and memory traffic is what a step costs at large N.
    /// Forces, energies, statistics and the watchdog do not depend on it.
    pub fn set_record_contacts(&mut self, on: bool) {
        self.record_contacts = on;
    }

    /// Forces on the kinematic bodies in the last step (N).
    pub fn body_forces(&self) -> &[DVec3] {
        &self.body_forces
    }

    /// Unbalanced-force ratio of the last step: mean |net force| over mean |contact force|.
    pub fn unbalanced_force_ratio(&self) -> f64 {
        self.unbalanced
    }

    /// Wall-clock seconds spent in each phase of the step so far (profiling only).
    pub fn phase_times(&self) -> PhaseTimes {
        self.phase_times
    }

    /// Number of Verlet-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.verlet.builds()
    }

    /// Parameters of the material pair (m1, m2): the per-pair friction override when the config
    /// has one (either order), else `friction`.
    fn pair_parameters(&self, m1: usize, m2: usize, friction: f64) -> PairParameters {
        let mats = &self.config.materials;
        let mu = self
            .config
            .pair_friction
            .iter()
            .find(|((a, b), _)| (*a == m1 && *b == m2) || (*a == m2 && *b == m1))
            .map_or(friction, |(_, mu)| *mu);
        PairParameters::new(&mats[m1], &mats[m2], mu, self.config.damping_ratio)
    }

    /// Sorts the grains by grid cell (z, then y, then x; ties by current index, so the order is
    /// deterministic) and permutes every per-grain array and the pair list with its histories to
    /// match. Ids do not change.
    pub fn reorder_by_cell(&mut self) {
        let mut scratch = std::mem::take(&mut self.scratch);
        self.reorder_by_cell_with(&mut scratch);
        self.scratch = scratch;
    }

    /// [`Simulation::reorder_by_cell`] with the step's buffers (taken out of `self` during a
    /// step): the shapes of the last step are permuted too, so the next [`prepare`] measures
    /// the grains' drift from their own shapes.
    fn reorder_by_cell_with(&mut self, scratch: &mut Scratch) {
        self.forget_prepared();
        scratch.next = None;
        scratch.near_walls = None;
        let n = self.grains.len();
        if n < 2 {
            return;
        }
        let rmax = self
            .grains
            .semi_axes
            .iter()
            .map(|a| a.max_element())
            .fold(0.0, f64::max);
        let positions: Vec<DVec3> = self.grains.body.iter().map(|b| b.position).collect();
        let perm = crate::sphere_bed::cell_order(&positions, 2.0 * rmax + self.config.skin);
        let mut inv = vec![0u32; n];
        for (new, &old) in perm.iter().enumerate() {
            inv[old] = new as u32;
        }
        if scratch.shapes.len() == n {
            scratch.shapes = perm.iter().map(|&k| scratch.shapes[k]).collect();
        }
        let g = &self.grains;
        self.grains = Grains {
            id: perm.iter().map(|&k| g.id[k]).collect(),
            semi_axes: perm.iter().map(|&k| g.semi_axes[k]).collect(),
            material: perm.iter().map(|&k| g.material[k]).collect(),
            body: perm.iter().map(|&k| g.body[k]).collect(),
        };
        let chunk = (self.walls.len() + self.bodies.len()).max(1);
        let ext = std::mem::take(&mut self.ext_hist);
        self.ext_hist = perm
            .iter()
            .flat_map(|&k| ext[k * chunk..(k + 1) * chunk].iter().copied())
            .collect();
        self.ext_touched = perm.iter().map(|&k| self.ext_touched[k]).collect();
        if self.built_radii.len() == n {
            self.built_radii = perm.iter().map(|&k| self.built_radii[k]).collect();
        }
        let reference = self.verlet.reference_positions();
        let reference: Vec<DVec3> = if reference.len() == n {
            perm.iter().map(|&k| reference[k]).collect()
        } else {
            Vec::new()
        };
        let mut remapped: Vec<((u32, u32), ContactHistory)> = self
            .verlet
            .pairs()
            .iter()
            .zip(&self.pair_hist)
            .map(|(&(i, j), h)| {
                let (a, b) = (inv[i as usize], inv[j as usize]);
                let pair = if a < b { (a, b) } else { (b, a) };
                // Swapping the pair's order flips its frame: body 1 ↔ body 2 (out of contact
                // the tangential slot holds the pair's sleep, which does not change).
                let h = if a < b {
                    *h
                } else if h.normal == DVec3::ZERO {
                    // Out of contact: the separating direction turns round.
                    ContactHistory {
                        point: -h.point,
                        ..*h
                    }
                } else {
                    ContactHistory {
                        tangential: -h.tangential,
                        normal: -h.normal,
                        ..*h
                    }
                };
                (pair, h)
            })
            .collect();
        remapped.sort_unstable_by_key(|(p, _)| *p);
        let builds = self.verlet.builds();
        self.verlet = VerletList::restore(
            self.config.skin,
            remapped.iter().map(|(p, _)| *p).collect(),
            reference,
            builds,
        );
        self.pair_hist = remapped.into_iter().map(|(_, h)| h).collect();
        self.build_adjacency();
    }

    /// Bounding-sphere radius of every grain: its largest semi-axis (m).
    fn bounding_radii(&self) -> Vec<f64> {
        self.grains
            .semi_axes
            .iter()
            .map(|a| a.max_element())
            .collect()
    }

    /// Rebuilds the candidate pairs and carries every history across by a sorted merge.
    fn rebuild(&mut self, positions: &[DVec3]) {
        let radii = self.bounding_radii();
        let old_pairs = self.verlet.pairs().to_vec();
        let old_hist = std::mem::take(&mut self.pair_hist);
        self.rebuild_from(&old_pairs, &old_hist, positions, &radii);
    }

    /// Builds the pair list and carries the histories of `old_pairs` across by a sorted merge.
    fn rebuild_from(
        &mut self,
        old_pairs: &[(u32, u32)],
        old_hist: &[ContactHistory],
        positions: &[DVec3],
        radii: &[f64],
    ) {
        self.verlet.build(positions, radii);
        self.built_radii = radii.to_vec();
        let pairs = self.verlet.pairs();
        let mut hist = vec![ContactHistory::default(); pairs.len()];
        let mut k = 0;
        for (p, h) in pairs.iter().zip(hist.iter_mut()) {
            while k < old_pairs.len() && old_pairs[k] < *p {
                k += 1;
            }
            if k < old_pairs.len() && old_pairs[k] == *p {
                *h = old_hist[k];
            }
        }
        self.pair_hist = hist;
        self.build_adjacency();
    }

    /// CSR adjacency: the pairs of each grain in pair order; bit 31 marks "grain is j".
    fn build_adjacency(&mut self) {
        let pairs = self.verlet.pairs();
        let n = self.grains.len();
        let mut count = vec![0u32; n + 1];
        for &(i, j) in pairs {
            count[i as usize + 1] += 1;
            count[j as usize + 1] += 1;
        }
        for g in 0..n {
            count[g + 1] += count[g];
        }
        let mut fill = count.clone();
        let mut adj = vec![0u32; pairs.len() * 2];
        for (k, &(i, j)) in pairs.iter().enumerate() {
            adj[fill[i as usize] as usize] = k as u32;
            fill[i as usize] += 1;
            adj[fill[j as usize] as usize] = k as u32 | 1 << 31;
            fill[j as usize] += 1;
        }
        self.adjacency_start = count;
        self.adjacency = adj;
        self.split = None;
    }

    /// Advances one step (DESIGN §2). On an instability (an overlap beyond the watchdog limit
    /// or a non-finite state) it stops before integrating and returns the diagnosis; the state
    /// is then the last finite one, ready to be checkpointed.
    pub fn step(&mut self) -> Result<(), DemError> {
        let mut scratch = std::mem::take(&mut self.scratch);
        // A bed of exact spheres (as found when the shapes the last step left were first built)
        // takes the instance whose pair loop skips the per-pair shape tests. Any other step
        // takes the general one, which gives the same bits for spheres, only slower.
        let n = self.grains.len();
        let spheres = matches!(scratch.next, Some((at, p))
            if p.spheres && at == self.config.dt && scratch.shapes.len() == n);
        let result = if spheres {
            self.step_with::<true>(&mut scratch)
        } else {
            self.step_with::<false>(&mut scratch)
        };
        self.scratch = scratch;
        result
    }

    /// One step; `SPHERES`: every grain is an exact sphere (see [`Simulation::step`]).
    fn step_with<const SPHERES: bool>(&mut self, scratch: &mut Scratch) -> Result<(), DemError> {
        let dt = self.config.dt;
        let first = self.step == 0;
        // Time since the last force evaluation: 0 at the very first one (pre-existing contacts
        // start with unloaded springs).
        let elapsed = if first { 0.0 } else { dt };
        let n = self.grains.len();
        self.check_store(n)?;
        let mut clock = Lap::start();
        let mut times = self.phase_times;
        // A step of spheres without kinematic bodies reads no shape and leaves them unposed;
        // any other step reads them.
        let poses_shapes = !SPHERES || !self.bodies.is_empty();
        if poses_shapes {
            scratch.pose_shapes(&self.grains);
        }

        // 1. Kinematics of prescribed bodies.
        if !first {
            for b in &mut self.bodies {
                b.position += b.velocity * dt;
            }
        }
        // 2. Shapes of this step, and whether the pair list is due for a rebuild: written by the
        // last step's integration, unless something they were made from has changed since.
        let mut prepared = match scratch.next.take() {
            Some((at, p)) if at == dt && scratch.shapes.len() == n => p,
            _ => prepare(&self.grains, &self.verlet, &self.built_radii, scratch, dt),
        };
        // A bed of exact spheres keeps no sleep, in either instance of the step (the same bits):
        // its rejection is one bounding-sphere test, cheaper than a sleep; timed 6 % slower with
        // sleep on the peer's 20k spheres. It does not count the drift either, so no pair may
        // sleep across its steps. (Only semi-axes decide it, and a reorder keeps them.)
        let sleeps = !SPHERES && !prepared.spheres;
        if sleeps {
            self.account_drift(prepared.drift);
        } else if self.pairs_may_sleep {
            pair_sleep::wake_all(&mut self.pair_hist);
        }
        self.pairs_may_sleep = sleeps;
        // A grain that cannot be a shape (a non-finite pose) stops the step before anything
        // else reads it or reorders it, and the lowest such index is reported, as a serial
        // scan would.
        if prepared.invalid {
            let grains = &self.grains;
            let failure = grains
                .body
                .iter()
                .zip(&grains.semi_axes)
                .enumerate()
                .find_map(|(k, (b, a))| {
                    Ellipsoid::new(b.position, b.orientation, *a)
                        .err()
                        .map(|e| (k, e))
                });
            if let Some((k, e)) = failure {
                return Err(self.unstable(format!("grain {}: {e}", grains.id[k])));
            }
        }
        // Reorder for locality only just before a rebuild, so the pair list is rebuilt anyway;
        // the shapes are then prepared again in the new order.
        if prepared.rebuild
            && self.config.reorder_every > 0
            && self
                .verlet
                .builds()
                .is_multiple_of(self.config.reorder_every)
        {
            self.reorder_by_cell_with(scratch);
            prepared = prepare(&self.grains, &self.verlet, &self.built_radii, scratch, dt);
            if sleeps {
                self.account_drift(prepared.drift);
            }
        }
        let rebuild = prepared.rebuild;
        // (The grains' shapes are what they were when `step` looked: a reorder permutes them.)
        assert!(
            !SPHERES || prepared.spheres,
            "a sphere step for a bed that is not"
        );
        let (spheres, all_spheres) = (SPHERES, prepared.spheres);
        let shapes = &scratch.shapes;
        times.shapes += clock.lap();
        if rebuild {
            let mut positions = std::mem::take(&mut scratch.positions);
            positions.clear();
            positions.par_extend(self.grains.body.par_iter().map(|b| b.position));
            self.rebuild(&positions);
            scratch.positions = positions;
        }
        times.broadphase += clock.lap();

        let cfg = &self.config;
        let grains = &self.grains;
        let motions = &scratch.motions;
        let masses = &scratch.masses;
        let nm = cfg.materials.len();
        let record = self.record_contacts;

        // How many listed grains ahead the wall pass asks for a grain's data: with 4 (or 8) the
        // pass's share of the step on the peer's 20k spheres fell from 0.15 to 0.11.
        const LISTED_AHEAD: usize = 4;

        // 3. Per grain: walls and kinematic bodies. They read no pair result, so they go first
        // and start each grain's load; the pairs add their forces to it as they are solved.
        let ext = self.walls.len() + self.bodies.len();
        let chunk = ext.max(1);
        let walls = &self.walls;
        let bodies = &self.bodies;
        let body_shapes: Vec<Ellipsoid> = bodies
            .iter()
            .map(|b| Ellipsoid::new(b.position, b.orientation, b.semi_axes))
            .collect::<Result<_, _>>()
            .map_err(|e| DemError::Invalid(format!("kinematic body: {e}")))?;
        let wall_params: Vec<PairParameters> = (0..nm * nm)
            .map(|k| self.pair_parameters(k / nm, k % nm, cfg.wall_friction))
            .collect();
        let skin = cfg.skin;
        // Kept out of `GrainSums` (most beds have no kinematic body): one slot per grain and
        // body, and one unused slot per grain without bodies so the chunks line up.
        let nb = bodies.len().max(1);
        scratch.body_force.resize(n * nb, DVec3::ZERO);
        // The sums of one grain's walls and kinematic bodies. `touched` says whether a wall or
        // body slot of the grain held a contact before the step, and is updated for the next.
        // Also whether the grain is within the margin of `wall_neighbours` of some wall or body.
        let margin = wall_neighbours::MARGIN_IN_SKINS * skin;
        let wall_and_body_load = |g: usize,
                                  touched: &mut bool,
                                  hist: &mut [ContactHistory],
                                  recs: &mut Vec<ContactRecord>,
                                  body_force: &mut [DVec3]| {
            let mut s = GrainSums::default();
            let mut near = false;
            if !bodies.is_empty() {
                body_force.fill(DVec3::ZERO);
            }
            let shape = &shapes[g];
            let me = &motions[g].motion;
            let mass = masses[g];
            // A sphere's centre, bounding radius and least semi-axis (its radius) come from its
            // motion record, so a bed of spheres reads no shape here but for kinematic bodies.
            let (centre, reach, least) = if SPHERES {
                let r = motions[g].bounding_radius;
                (me.centre, r, r)
            } else {
                (
                    shape.center(),
                    shape.bounding_radius(),
                    shape.min_semi_axis(),
                )
            };
            // The grain's row of the parameter table. A bed of one material, the common case,
            // does not read it: the material array is the one thing of the grain's not fetched
            // ahead, and the read missed the cache on every wall contact (perf: a tenth of the
            // pass's samples on the peer's spheres).
            let row = || if nm == 1 { 0 } else { grains.material[g] * nm };
            let apply = |geom: micromorph_geometry::ContactGeometry,
                         other: BodyMotion,
                         params: &PairParameters,
                         h: &mut ContactHistory,
                         partner: Partner,
                         recs: &mut Vec<ContactRecord>,
                         s: &mut GrainSums| {
                if !geom.overlaps() {
                    reset(h);
                    return None;
                }
                let rel = RelativeMotion::new(geom.point, geom.normal, h, me, &other, elapsed);
                let r = evaluate(
                    cfg.law,
                    params,
                    &geom,
                    &rel,
                    mass,
                    h,
                    elapsed.max(f64::MIN_POSITIVE),
                );
                let f = -r.force;
                s.load.add(f, geom.point, me.centre);
                s.force_magnitudes += f.length();
                s.elastic += r.elastic_energy;
                s.dissipated += r.dissipated;
                s.depth_ratio = s.depth_ratio.max(geom.depth / least);
                // A recorded step lists the contact, in grain order and then wall and body order.
                if record {
                    recs.push(ContactRecord {
                        grain: g as u32,
                        partner,
                        point: geom.point,
                        point_grain: geom.point1,
                        point_partner: geom.point2,
                        normal: geom.normal,
                        force: f,
                        depth: geom.depth,
                    });
                }
                Some(r.force)
            };
            let was_touched = *touched;
            let mut now_touched = false;
            for (w, wall) in walls.iter().enumerate() {
                // Cheap cull: a centre farther than the bounding radius cannot touch.
                let height = (centre - wall.plane.point()).dot(wall.plane.normal());
                near |= height <= reach + margin;
                if height > reach {
                    if was_touched {
                        reset(&mut hist[w]);
                    }
                    continue;
                }
                // (The general form takes the same closed form for a sphere: the same bits.)
                let geom = if SPHERES {
                    sphere_plane(centre, reach, &wall.plane)
                } else {
                    ellipsoid_plane(shape, &wall.plane)
                };
                let params = &wall_params[row() + wall.material];
                let still = BodyMotion::steady(geom.point2, DVec3::ZERO, DVec3::ZERO);
                apply(
                    geom,
                    still,
                    params,
                    &mut hist[w],
                    Partner::Wall(w as u16),
                    recs,
                    &mut s,
                );
                now_touched |= holds_contact(&hist[w]);
            }
            for (b, body) in bodies.iter().enumerate() {
                let h = &mut hist[walls.len() + b];
                let reach = reach + body_shapes[b].bounding_radius() + skin;
                let distance_squared = centre.distance_squared(body.position);
                near |= distance_squared <= (reach + margin) * (reach + margin);
                if distance_squared > reach * reach {
                    if was_touched {
                        reset(h);
                    }
                    continue;
                }
                let warm = (h.normal != DVec3::ZERO).then_some(h.normal);
                let geom =
                    ellipsoid_ellipsoid_without_tensors(shape, &body_shapes[b], warm, &cfg.solver);
                let params = &wall_params[row() + body.material];
                let moving = BodyMotion::steady(body.position, body.velocity, DVec3::ZERO);
                if let Some(on_body) = apply(
                    geom,
                    moving,
                    params,
                    h,
                    Partner::Body(b as u16),
                    recs,
                    &mut s,
                ) {
                    body_force[b] = on_body;
                    s.power += (-on_body).dot(body.velocity);
                }
                now_touched |= holds_contact(&hist[walls.len() + b]);
            }
            *touched = now_touched;
            (s, near)
        };
        // Grains in fixed chunks: each chunk sums its grains' wall and body contacts in index
        // order (energies, body forces, the deepest overlap): they start the grains' loads,
        // which the pairs add to below. The chunks are combined in order below: the same bits
        // for any thread count. A full pass visits every grain and lists those near a wall or
        // body; with `only`, a pass visits just the listed grains and zeroes the others' loads
        // (nothing else of theirs would change: the same bits). On a recorded step each chunk
        // also lists its contacts, in grain order (walls, then bodies, for each grain).
        let grain_pass = |loads: &mut [GrainLoad],
                          touched: &mut [bool],
                          hist: &mut [ContactHistory],
                          forces: &mut [DVec3],
                          only: Option<&WallNeighbours>,
                          cleared: bool|
         -> Vec<WallChunk> {
            loads
                .par_chunks_mut(GRAIN_CHUNK)
                .zip(touched.par_chunks_mut(GRAIN_CHUNK))
                .zip(hist.par_chunks_mut(GRAIN_CHUNK * chunk))
                .zip(forces.par_chunks_mut(GRAIN_CHUNK * nb))
                .enumerate()
                .map(|(c, (((loads, touched), hist), forces))| {
                    let mut t = GrainTotals::default();
                    let (mut near_list, mut recs) = (Vec::new(), Vec::new());
                    let c0 = c * GRAIN_CHUNK;
                    let listed = only.map(|near| near.chunk(c));
                    if listed.is_some() && !cleared {
                        loads.fill(GrainLoad::default());
                    }
                    for v in 0..listed.map_or(loads.len(), <[u32]>::len) {
                        let k = listed.map_or(v, |l| l[v] as usize - c0);
                        let g = c0 + k;
                        // Listed grains lie apart (most grains are not listed), where the
                        // hardware's prefetch does not follow: ask for the data of the one some
                        // places ahead, as the pair loop asks for its partners.
                        if let Some(&ahead) = listed.and_then(|l| l.get(v + LISTED_AHEAD)) {
                            let (a, ka) = (ahead as usize, ahead as usize - c0);
                            // (The whole shape: an ellipsoid's wall contact reads its shape
                            // matrix. A bed of spheres reads it only for a kinematic body.)
                            if !SPHERES || !bodies.is_empty() {
                                prefetch(&shapes[a]);
                            }
                            prefetch(&motions[a]);
                            prefetch(&masses[a]);
                            prefetch(&loads[ka]);
                            for h in &hist[ka * chunk..][..chunk] {
                                prefetch(h);
                            }
                        }
                        let body_force = &mut forces[k * nb..][..nb];
                        let (s, near) = wall_and_body_load(
                            g,
                            &mut touched[k],
                            &mut hist[k * chunk..][..chunk],
                            &mut recs,
                            body_force,
                        );
                        if near && only.is_none() {
                            near_list.push(g as u32);
                        }
                        loads[k] = s.load;
                        t.elastic += s.elastic;
                        t.dissipated += s.dissipated;
                        t.power += s.power;
                        t.force_magnitudes += s.force_magnitudes;
                        // (Without kinematic bodies the one slot per grain stays zero: not read.)
                        if !bodies.is_empty() {
                            for (f, b) in t.body_force.iter_mut().zip(body_force.iter()) {
                                *f += *b;
                            }
                        }
                        if s.depth_ratio > t.worst.0 {
                            t.worst = (s.depth_ratio, g);
                        }
                    }
                    (t, (near_list, recs))
                })
                .collect()
        };
        scratch.loads.resize(n, GrainLoad::default());
        let cleared = std::mem::take(&mut scratch.loads_cleared);
        // (A recorded step can visit only the listed grains too: the others have no contact
        // to record.)
        let near_walls = scratch
            .near_walls
            .take()
            .filter(|near| !rebuild && near.covers(n, skin, walls, bodies));
        let (totals, (lists, wall_records)): (Vec<GrainTotals>, (Vec<Vec<u32>>, Vec<_>)) =
            grain_pass(
                &mut scratch.loads,
                &mut self.ext_touched,
                &mut self.ext_hist,
                &mut scratch.body_force,
                near_walls.as_ref(),
                cleared,
            )
            .into_iter()
            .unzip();
        scratch.near_walls =
            near_walls.or_else(|| Some(WallNeighbours::new(lists, n, skin, walls, bodies)));
        times.grains += clock.lap();

        // 4. Narrow phase over candidate pairs, each with its own history slot.
        let grain_params: Vec<PairParameters> = (0..nm * nm)
            .map(|k| self.pair_parameters(k / nm, k % nm, cfg.friction))
            .collect();
        let pairs = self.verlet.pairs();
        let travel = self.travel;
        // One pair's solve; on a recorded step its contact record goes to `rec` (written in
        // place: returned with the result it would be copied once more per pair).
        let solve = |&(i, j): &(u32, u32),
                     h: &mut ContactHistory,
                     rec: Option<&mut Option<ContactRecord>>| {
            let (i, j) = (i as usize, j as usize);
            // Not in contact last step: most such pairs still are not, and are rejected
            // exactly without a solve, first when their bounding spheres are apart (one cache
            // line of each shape), then along the direction that separated them last time,
            // which `h.point` holds out of contact (the law reads it only in contact). Either
            // gives the answer the solve would.
            // (A pair of spheres never keeps a direction: their closed form is exact, and all its
            // misses reset the slot.)
            // Off a bed of spheres, a pair so rejected sleeps for a while (`pair_sleep`): it is
            // skipped with the same result, reading nothing of its grains.
            if h.normal == DVec3::ZERO {
                if sleeps && pair_sleep::asleep(h, travel) {
                    return PairResult {
                        status: Some((pair_sleep::status(h), 0)),
                        ..Default::default()
                    };
                }
                let (e1, e2) = (&shapes[i], &shapes[j]);
                let by_spheres = motions[i].bounding_spheres_apart(&motions[j]);
                if by_spheres
                    || (!spheres && h.point != DVec3::ZERO && separated_along(e1, e2, h.point))
                {
                    // Nothing to forget: out of contact the slot holds at most that direction
                    // and a sleep.
                    let status = if spheres || (e1.is_sphere() && e2.is_sphere()) {
                        ContactStatus::ClosedForm
                    } else {
                        ContactStatus::Separated
                    };
                    if sleeps {
                        let gap = if by_spheres {
                            bounding_sphere_gap(e1, e2)
                        } else {
                            separation_along(e1, e2, h.point)
                        };
                        pair_sleep::put_to_sleep(h, travel, gap, status);
                    }
                    return PairResult {
                        status: Some((status, 0)),
                        ..Default::default()
                    };
                }
            }
            let geom = if spheres {
                motions[i].sphere_pair(&motions[j])
            } else {
                let warm = (h.normal != DVec3::ZERO).then_some(h.normal);
                ellipsoid_ellipsoid_without_tensors(&shapes[i], &shapes[j], warm, &cfg.solver)
            };
            let status = Some((geom.status, geom.iterations));
            if !geom.overlaps() {
                reset(h);
                if geom.status == ContactStatus::Separated && geom.depth < 0.0 {
                    h.point = geom.normal;
                }
                let r = PairResult {
                    status,
                    ..Default::default()
                };
                return r;
            }
            // (A bed of one material, the common case, reads neither grain's material.)
            let params = if nm == 1 {
                &grain_params[0]
            } else {
                &grain_params[grains.material[i] * nm + grains.material[j]]
            };
            let rel = RelativeMotion::new(
                geom.point,
                geom.normal,
                h,
                &motions[i].motion,
                &motions[j].motion,
                elapsed,
            );
            let m = effective_mass(masses[i], masses[j]);
            let r = evaluate(
                cfg.law,
                params,
                &geom,
                &rel,
                m,
                h,
                elapsed.max(f64::MIN_POSITIVE),
            );
            // (A sphere's least semi-axis is its radius.)
            let ell = if spheres {
                motions[i].bounding_radius.min(motions[j].bounding_radius)
            } else {
                shapes[i].min_semi_axis().min(shapes[j].min_semi_axis())
            };
            let result = PairResult {
                force2: r.force,
                force_magnitude: r.force.length(),
                point: geom.point,
                elastic: r.elastic_energy,
                dissipated: r.dissipated,
                depth_ratio: geom.depth / ell,
                status,
            };
            if let Some(rec) = rec {
                *rec = Some(ContactRecord {
                    grain: i as u32,
                    partner: Partner::Grain(j as u32),
                    point: geom.point,
                    point_grain: geom.point1,
                    point_partner: geom.point2,
                    normal: geom.normal,
                    force: -r.force,
                    depth: geom.depth,
                });
            }
            result
        };
        // The pairs in one task per thread, each a block of grains with their pairs
        // (`pair_ranges`). A task adds each pair's force to both grains' loads as soon as it is
        // solved, in pair order, which is each grain's CSR order. The pairs that cross into a
        // later block are solved first, in parallel, and each side adds their stored result:
        // a grain's pairs from earlier blocks before all its others, its pairs to later blocks
        // after all its others, which is again CSR order. So each load is summed in the same
        // order for any split, and the energies and statistics in fixed chunks of pairs: the
        // same bits for any thread count. Records are written only on recorded steps: they are
        // the larger part of the per-pair output, and memory traffic is what the step costs at
        // large N.
        const PAIR_CHUNK: usize = 1024;
        // How many pairs ahead the pair loop asks for the partner's shape, motion and load: 16
        // (about 2.5 grains) timed best of 4, 8, 16 and 24 on the settled 10k ellipsoids.
        const PREFETCH_AHEAD: usize = 16;
        // A pair of spheres reads nothing of the shapes: a sphere's centre and radius are in its
        // motion's lines too (`GrainMotion`).
        let prefetch_shape = |e: &Ellipsoid| {
            if !SPHERES {
                prefetch(e);
            }
        };
        let threads = rayon::current_num_threads();
        if self
            .split
            .as_ref()
            .is_none_or(|s| (s.threads, s.grains) != (threads, n))
        {
            let (ranges, crossing) = pair_ranges::balanced_split(pairs, n, threads);
            self.split = Some(NarrowSplit {
                threads,
                grains: n,
                ranges,
                crossing,
            });
        }
        let NarrowSplit {
            ranges, crossing, ..
        } = self.split.as_ref().expect("just set");
        if record {
            scratch.crossing_records.resize(crossing.len(), None);
        }
        // First the crossing pairs, each solved in place (history and result at its pair index,
        // record at its place in the list), in equal pieces of the list, spread over the
        // threads.
        let pieces = pair_ranges::pieces(crossing.len(), threads);
        if !pieces.is_empty() {
            scratch.results.resize(pairs.len(), PairResult::default());
            // Each piece's pairs lie in one span of the pair list, from its first to its last.
            let spans = || {
                pieces.iter().map(|k| {
                    let list = &crossing[k.clone()];
                    list[0] as usize..list[list.len() - 1] as usize + 1
                })
            };
            let hist = pair_ranges::split_spans(&mut self.pair_hist, spans());
            let res = pair_ranges::split_spans(&mut scratch.results, spans());
            let mut recs = pair_ranges::split_spans_if(
                record,
                &mut scratch.crossing_records,
                pieces.iter().cloned(),
            );
            pieces
                .par_iter()
                .zip(spans().collect::<Vec<_>>())
                .zip(hist)
                .zip(res)
                .zip(recs.par_iter_mut())
                .with_max_len(1)
                .for_each(|((((piece, span), hist), res), recs)| {
                    let list = &crossing[piece.clone()];
                    for (q, &p) in list.iter().enumerate() {
                        // Both grains of a crossing pair are far from the last pair's: ask for
                        // them and the pair's history some pairs ahead (see the main loop).
                        if let Some(&ahead) = list.get(q + PREFETCH_AHEAD) {
                            let (i, j) = pairs[ahead as usize];
                            prefetch_shape(&shapes[i as usize]);
                            prefetch_shape(&shapes[j as usize]);
                            prefetch(&motions[i as usize]);
                            prefetch(&motions[j as usize]);
                            prefetch(&hist[ahead as usize - span.start]);
                        }
                        let (p, k) = (p as usize, p as usize - span.start);
                        // (Every slot is written: a pair out of contact leaves none.)
                        let rec = recs.as_deref_mut().map(|r| {
                            r[q] = None;
                            &mut r[q]
                        });
                        res[k] = solve(&pairs[p], &mut hist[k], rec);
                    }
                });
        }
        let results = &scratch.results;
        let crossing_records = &scratch.crossing_records;
        let (start, adjacency) = (&self.adjacency_start, &self.adjacency);
        // A task's pairs, solved in order; on a recorded step it lists their contacts in pair
        // order, a crossing pair's taken from the pass above.
        let range_of_pairs = |range: &PairRange,
                              loads: &mut [GrainLoad],
                              hist: &mut [ContactHistory],
                              records: &mut Vec<ContactRecord>|
         -> (Vec<SummaryPiece>, Option<usize>) {
            let g0 = range.grains.start;
            records.clear();
            // The place in the list of crossing pairs of the next one met.
            let mut next_crossing = crossing.partition_point(|&c| (c as usize) < range.pairs.start);
            // First the pairs from earlier blocks, which lead each grain's CSR order.
            if g0 > 0 {
                for g in range.grains.clone() {
                    let centre = motions[g].motion.centre;
                    for &e in &adjacency[start[g] as usize..start[g + 1] as usize] {
                        let p = (e & !(1 << 31)) as usize;
                        if e & (1 << 31) == 0 || pairs[p].0 as usize >= g0 {
                            break;
                        }
                        let r = &results[p];
                        if r.force2 != DVec3::ZERO {
                            loads[g - g0].add(r.force2, r.point, centre);
                        }
                    }
                }
            }
            // The range's pairs cut at the chunk boundaries: a piece that starts a chunk is
            // summed here; one that starts inside a chunk keeps its results for the sum of the
            // task before. Each pair is solved here, or its stored result taken when it
            // crosses, and its force added.
            let (first, end) = (range.pairs.start, range.pairs.end);
            let mut pieces = Vec::new();
            let mut a = first;
            while a < end {
                let b = (a - a % PAIR_CHUNK + PAIR_CHUNK).min(end);
                let starts_chunk = a.is_multiple_of(PAIR_CHUNK);
                let (mut sum, mut rest) = (PairSummary::default(), Vec::new());
                let piece = pairs[a..b].iter().zip(&mut hist[a - first..b - first]);
                for (k, (pair, h)) in piece.enumerate() {
                    let p = a + k;
                    // The partner of a pair some places ahead, which is not in cache yet (the
                    // grain itself is: pairs run in grain order).
                    if let Some(&(_, ahead)) = pairs.get(p + PREFETCH_AHEAD) {
                        prefetch_shape(&shapes[ahead as usize]);
                        prefetch(&motions[ahead as usize]);
                        prefetch(&masses[ahead as usize]);
                        // And its load, which the pair's force is added to (the task's slice:
                        // a partner in a later block has none here).
                        if let Some(load) =
                            (ahead as usize).checked_sub(g0).and_then(|k| loads.get(k))
                        {
                            prefetch(load);
                        }
                    }
                    let crosses = range.crosses(*pair);
                    let r = if crosses {
                        if record {
                            records.extend(crossing_records[next_crossing]);
                        }
                        next_crossing += 1;
                        results[p]
                    } else if record {
                        let mut rec = None;
                        let r = solve(pair, h, Some(&mut rec));
                        records.extend(rec);
                        r
                    } else {
                        solve(pair, h, None)
                    };
                    if r.force2 != DVec3::ZERO {
                        let (i, j) = (pair.0 as usize, pair.1 as usize);
                        loads[i - g0].add(-r.force2, r.point, motions[i].motion.centre);
                        if !crosses {
                            loads[j - g0].add(r.force2, r.point, motions[j].motion.centre);
                        }
                    }
                    if starts_chunk {
                        sum.add(&r, p);
                    } else {
                        rest.push((p, r));
                    }
                }
                pieces.push(if starts_chunk {
                    SummaryPiece::Sum(sum)
                } else {
                    SummaryPiece::Continue(rest)
                });
                a = b;
            }
            // The range's loads are complete now (pairs to later blocks were added above, and
            // those from earlier blocks first): the first grain whose load is not finite, read
            // while the loads are still in cache.
            let non_finite = loads
                .iter()
                .position(|l| !(l.force.is_finite() && l.torque.is_finite()))
                .map(|k| g0 + k);
            (pieces, non_finite)
        };
        let loads =
            pair_ranges::split_spans(&mut scratch.loads, ranges.iter().map(|r| r.grains.clone()));
        let hist =
            pair_ranges::split_spans(&mut self.pair_hist, ranges.iter().map(|r| r.pairs.clone()));
        scratch.task_records.resize_with(ranges.len(), Vec::new);
        let tasks: Vec<_> = ranges
            .iter()
            .zip(loads)
            .zip(hist)
            .zip(&mut scratch.task_records)
            .map(|(((r, l), h), rec)| (r, l, h, rec))
            .collect();
        let (pieces, non_finite): (Vec<Vec<SummaryPiece>>, Vec<Option<usize>>) = tasks
            .into_par_iter()
            .with_max_len(1)
            .map(|(r, loads, hist, records)| range_of_pairs(r, loads, hist, records))
            .unzip();
        // The tasks' ranges follow the grain order: the first one found is the lowest index.
        let non_finite = non_finite.into_iter().flatten().next();
        let mut summaries: Vec<PairSummary> = Vec::new();
        for piece in pieces.into_iter().flatten() {
            match piece {
                SummaryPiece::Sum(sum) => summaries.push(sum),
                SummaryPiece::Continue(rest) => {
                    let sum = summaries
                        .last_mut()
                        .expect("a chunk's first pair lies in an earlier task");
                    for (p, r) in &rest {
                        sum.add(r, *p);
                    }
                }
            }
        }
        times.narrow += clock.lap();

        let loads = &scratch.loads;

        // 5. The pair chunks' sums combined in order; the deepest overlap (ties to the lower
        // index).
        let mut pair_total = PairSummary::default();
        for sum in &summaries {
            pair_total.stats.merge(&sum.stats);
            pair_total.elastic += sum.elastic;
            pair_total.dissipated += sum.dissipated;
            pair_total.force_magnitudes += sum.force_magnitudes;
            if sum.worst.0 > pair_total.worst.0 {
                pair_total.worst = sum.worst;
            }
        }
        let mut worst = (0.0f64, String::new());
        if pair_total.worst.0 > 0.0 {
            let (i, j) = pairs[pair_total.worst.1];
            worst = (
                pair_total.worst.0,
                format!(
                    "grains {} and {}",
                    grains.id[i as usize], grains.id[j as usize]
                ),
            );
        }
        if let Some(g) = non_finite {
            return Err(self.unstable(format!(
                "grain {}: non-finite force {:?}",
                grains.id[g],
                loads[g].force.to_array()
            )));
        }
        for t in &totals {
            if t.worst.0 > worst.0 {
                worst = (
                    t.worst.0,
                    format!("grain {} against a wall or body", grains.id[t.worst.1]),
                );
            }
        }
        if worst.0 > cfg.max_overlap_ratio {
            return Err(self.unstable(format!(
                "{}: overlap = {:.3} × minor semi-axis (limit {}): Δt = {:e} s is too large for these impacts",
                worst.1, worst.0, cfg.max_overlap_ratio, dt
            )));
        }

        // 6. Records (the pairs' in pair order, then the walls' and bodies' in grain order),
        // statistics, contact energies.
        self.stats.merge(&pair_total.stats);
        let mut elastic = pair_total.elastic;
        let mut dissipated = pair_total.dissipated;
        // The first task's list becomes the records (its room and the old records' trade places),
        // and the others' are appended: on one thread nothing is copied.
        self.records.clear();
        if record {
            let (first, others) = scratch.task_records.split_at_mut(1);
            std::mem::swap(&mut self.records, &mut first[0]);
            for list in others {
                self.records.extend_from_slice(list);
            }
        }
        let mut power = 0.0;
        let mut body_forces = vec![DVec3::ZERO; bodies.len()];
        let mut wall_force_magnitudes = 0.0;
        for t in &totals {
            elastic += t.elastic;
            dissipated += t.dissipated;
            power += t.power;
            wall_force_magnitudes += t.force_magnitudes;
            for (f, g) in body_forces.iter_mut().zip(&t.body_force[..bodies.len()]) {
                *f += *g;
            }
        }
        if record {
            self.records.extend(wall_records.into_iter().flatten());
        }
        self.body_forces = body_forces;

        times.reduce += clock.lap();

        // 7. Integrate (first step: shift to the leapfrog half step).
        let gravity = cfg.gravity;
        let alpha = cfg.background_damping;
        let factors = micromorph_integrator::damping_factors(alpha, dt);
        // Fixed chunks again (see the grain loads above): each chunk integrates its grains and
        // sums their energies and unbalanced-force terms in index order.
        let stale = self.verlet.stale(n);
        let verlet = &self.verlet;
        let reference = verlet.reference_positions();
        let (shapes, motions) = (&mut scratch.shapes, &mut scratch.motions);
        // (The masses the pair loop reads stay: no step changes a grain's mass.)
        let parts: Vec<IntegratedChunk> = self
            .grains
            .body
            .par_chunks_mut(GRAIN_CHUNK)
            .zip(scratch.loads.par_chunks_mut(GRAIN_CHUNK))
            .zip(self.grains.semi_axes.par_chunks(GRAIN_CHUNK))
            .zip(shapes.par_chunks_mut(GRAIN_CHUNK))
            .zip(motions.par_chunks_mut(GRAIN_CHUNK))
            .enumerate()
            .map(|(c, ((((bodies, loads), axes), shapes), motions))| {
                let mut a = [0.0; 5];
                let (mut invalid, mut moved, mut drift) = (false, false, 0.0f64);
                for (k, (b, load)) in bodies.iter_mut().zip(loads).enumerate() {
                    // Read, and cleared for the next step's wall pass (`loads_cleared`).
                    let s = std::mem::take(load);
                    // The unbalanced-force numerator (N): |contact forces + weight|.
                    let weight = if b.flags.gravity {
                        gravity * b.mass
                    } else {
                        DVec3::ZERO
                    };
                    a[4] += (s.force + weight).length();
                    if first {
                        b.start_half_step(s.force, s.torque, gravity, dt);
                    }
                    let (v0, l0) = (b.velocity, b.angular_momentum_world);
                    // (A bed of spheres counts no drift.)
                    let pose = sleeps.then_some((b.position, b.orientation));
                    b.step_with_factors(s.force, s.torque, gravity, dt, factors);
                    // Full-step velocity at n = mean of the half steps around it.
                    let v = 0.5 * (v0 + b.velocity);
                    let l = 0.5 * (l0 + b.angular_momentum_world);
                    // One inverse inertia at the new orientation for this ω and the
                    // next step's motion.
                    let inverse = b.inverse_inertia();
                    let w = if b.flags.rotation {
                        inverse.angular_velocity(l)
                    } else {
                        DVec3::ZERO
                    };
                    a[0] += 0.5 * b.mass * v.length_squared();
                    a[1] += 0.5 * w.dot(l);
                    a[2] += alpha * dt * (b.mass * v.length_squared() + w.dot(l));
                    a[3] += -b.mass * gravity.dot(b.position - b.velocity * dt);
                    // The next step's shape and motion while the body is at hand. A
                    // sphere left unposed keeps its bounding radius in its motion, and
                    // reads neither its shape nor its semi-axes.
                    let g = c * GRAIN_CHUNK + k;
                    let (bad, radius) = if poses_shapes {
                        let a = axes[k];
                        (pose_shape(&mut shapes[k], b, a), a.max_element())
                    } else {
                        let bad = !Ellipsoid::pose_is_valid(b.position, b.orientation);
                        (bad, motions[k].bounding_radius)
                    };
                    motions[k] = grain_motion(b, &inverse, radius, dt);
                    invalid |= bad;
                    moved |= !stale && verlet.moved_beyond_skin(b.position, reference[g]);
                    // The step's drift, from the body's pose (the semi-axes stay): the
                    // shape it overwrote was made from the pose before the step.
                    if let Some(pose) = pose {
                        let a = axes[k];
                        let turning = (a.x != a.y || a.y != a.z).then(|| a.max_element());
                        let to = (b.position, b.orientation);
                        drift = drift.max(rigid_drift_squared(pose, to, turning));
                    }
                }
                (a, invalid, moved, drift)
            })
            .collect();
        scratch.shapes_unposed = !poses_shapes;
        scratch.loads_cleared = true;
        scratch.next = Some((
            dt,
            Prepared {
                invalid: parts.iter().any(|p| p.1),
                rebuild: stale || parts.iter().any(|p| p.2),
                spheres: all_spheres,
                // Counted here, so a checkpoint between steps holds it.
                drift: Some(0.0),
            },
        ));
        let rigid2 = parts.iter().map(|p| p.3).fold(0.0, f64::max);
        if sleeps {
            self.account_drift(Some(rigid2.sqrt()));
        }
        let mut sum = [0.0; 5];
        for (a, ..) in &parts {
            for (s, x) in sum.iter_mut().zip(a) {
                *s += x;
            }
        }
        let mut e = self.energy;
        e.kinetic = sum[0];
        e.rotational = sum[1];
        e.gravitational = sum[3];
        e.elastic = elastic;
        // Losses of the step before this force evaluation belong to the interval just ended;
        // background damping acts over the coming step.
        e.dissipated += dissipated;
        e.work_by_bodies += power * elapsed;
        self.energy = e;
        self.energy.dissipated_pending = sum[2];
        self.energy.dissipated += self.energy.dissipated_pending;
        // The sum over grains of their contact forces' magnitudes: each pair's force acts on
        // both its grains, a wall's or body's on one.
        let contact = 2.0 * pair_total.force_magnitudes + wall_force_magnitudes;
        let net = sum[4];
        self.unbalanced = if contact > 0.0 { net / contact } else { 0.0 };
        self.step += 1;
        self.time += dt;
        times.integrate += clock.lap();
        self.phase_times = times;
        Ok(())
    }

    /// Installs a saved Verlet list, the grains' bounding radii it was built for (m; `None`:
    /// the grains' own, as a version-1 checkpoint implies), the histories and the pairs'
    /// `travel` (m; see `pair_sleep`) (checkpoint restore); rebuilds the adjacency.
    pub(crate) fn restore_contacts(
        &mut self,
        verlet: VerletList,
        pair_hist: Vec<ContactHistory>,
        ext_hist: Vec<ContactHistory>,
        built_radii: Option<Vec<f64>>,
        travel: f64,
    ) -> Result<(), DemError> {
        if pair_hist.len() != verlet.pairs().len() || ext_hist.len() != self.ext_hist.len() {
            return Err(DemError::Checkpoint(
                "contact histories do not match the pair list".into(),
            ));
        }
        let n = self.grains.len();
        // (None were kept when no list had been built yet.)
        if let Some(radii) = &built_radii
            && !radii.is_empty()
            && radii.len() != n
        {
            return Err(DemError::Checkpoint(format!(
                "{} bounding radii of the pair list for {n} grains",
                radii.len()
            )));
        }
        self.forget_prepared();
        self.verlet = verlet;
        self.built_radii = built_radii.unwrap_or_else(|| self.bounding_radii());
        self.pair_hist = pair_hist;
        self.ext_hist = ext_hist;
        let chunk = (self.walls.len() + self.bodies.len()).max(1);
        self.ext_touched = self
            .ext_hist
            .chunks(chunk)
            .map(|c| c.iter().any(holds_contact))
            .collect();
        self.build_adjacency();
        self.travel = travel;
        self.pairs_may_sleep = true;
        // The shapes of the saved poses, which the sleeping pairs were measured against: a
        // change through `grains_mut` before the first step is then measured from them.
        let dt = self.config.dt;
        let mut scratch = std::mem::take(&mut self.scratch);
        let p = prepare(
            &self.grains,
            &self.verlet,
            &self.built_radii,
            &mut scratch,
            dt,
        );
        scratch.next = Some((
            dt,
            Prepared {
                drift: Some(0.0),
                ..p
            },
        ));
        self.scratch = scratch;
        Ok(())
    }

    /// Refuses a particle store whose arrays no longer match (grains pushed or removed through
    /// `grains_mut` after construction): the per-grain state of the contacts would be
    /// misaligned, so the step stops instead of pairing grains with the wrong histories.
    fn check_store(&self, n: usize) -> Result<(), DemError> {
        let g = &self.grains;
        let ext = (self.walls.len() + self.bodies.len()).max(1);
        let lengths = [
            ("semi_axes", g.semi_axes.len(), n),
            ("material", g.material.len(), n),
            ("body", g.body.len(), n),
            (
                "wall and body contact histories",
                self.ext_hist.len(),
                n * ext,
            ),
            ("wall contact flags", self.ext_touched.len(), n),
        ];
        match lengths.iter().find(|(_, have, want)| have != want) {
            Some((what, have, want)) => Err(DemError::Invalid(format!(
                "grains: {n} ids but {have} entries of {what} (expected {want}); grains cannot be \
                 added or removed after Simulation::new — build a new simulation"
            ))),
            None => Ok(()),
        }
    }

    fn unstable(&self, diagnosis: String) -> DemError {
        DemError::Unstable {
            step: self.step,
            time: self.time,
            diagnosis,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DQuat;
    use micromorph_integrator::BodyFlags;

    /// The step of a bed of spheres is taken only when every grain is an exact sphere: one
    /// grain a thousandth off makes the bed general (tests/engine.rs checks that the two steps
    /// agree to the bit on spheres).
    #[test]
    fn only_a_bed_of_exact_spheres_steps_as_spheres() {
        let config = crate::config::test_config(1e-6, 1e8);
        let r = 1e-3;
        for (last, spheres) in [
            (DVec3::splat(r), true),
            (DVec3::new(r, r, 0.999 * r), false),
        ] {
            let mut grains = Grains::default();
            for k in 0..3u64 {
                let axes = if k == 2 { last } else { DVec3::splat(r) };
                let at = DVec3::new(2.5 * r * k as f64, 0.0, 0.0);
                let body = RigidBody::new(
                    at,
                    DQuat::IDENTITY,
                    1e-5,
                    DVec3::splat(4e-12),
                    BodyFlags::default(),
                );
                grains.push(k, axes, 0, body);
            }
            let mut sim = Simulation::new(config.clone(), grains, vec![], vec![], 1).unwrap();
            sim.step().unwrap();
            assert_eq!(sim.scratch.next.map(|(_, p)| p.spheres), Some(spheres));
        }
    }

    /// A grain of shape `e` at rest, of quartz (2650 kg/m³).
    fn quartz_at_rest(e: &Ellipsoid) -> RigidBody {
        let (m, inertia) = (e.mass(2650.0), e.principal_inertia(2650.0));
        RigidBody::new(
            e.center(),
            e.orientation(),
            m,
            inertia,
            BodyFlags::default(),
        )
    }

    /// 300 ellipsoids (1 : 0.8 : 0.6) in a 40 mm box, on a jittered lattice.
    fn box_of_ellipsoids(config: EngineConfig, seed: u64) -> Simulation {
        let side = 0.04;
        let spec = crate::BedSpec {
            count: 300,
            min: DVec3::ZERO,
            max: DVec3::new(side, side, 1.0),
            gradation: crate::Gradation {
                semi_axis: vec![2.5e-3, 2.0e-3, 1.5e-3],
                fraction: vec![0.3, 0.4, 0.3],
                ratio_b: 0.8,
                ratio_c: 0.6,
            },
            material: 0,
            density: 2650.0,
            jitter: 0.5,
        };
        let grains = crate::lattice_bed(&spec, &mut Rng::new(seed)).unwrap();
        let walls = crate::open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
        Simulation::new(config, grains, walls, vec![], seed).unwrap()
    }

    /// Steps `sim` `steps` times beside a twin whose pairs are all woken before each step, and
    /// checks after each that both hold the same grains, energies and contacts to the bit:
    /// sleeping pairs change no force. Returns the most pairs asleep after a step.
    fn assert_sleep_changes_no_force(sim: Simulation, steps: usize) -> usize {
        assert_sleep_changes_no_force_with(sim, steps, |_, _| {})
    }

    /// [`assert_sleep_changes_no_force`] with `change(k, sim)` applied to both before step `k`.
    fn assert_sleep_changes_no_force_with(
        sim: Simulation,
        steps: usize,
        change: impl Fn(usize, &mut Simulation),
    ) -> usize {
        let (mut sleepy, mut awake) = (sim.clone(), sim);
        let mut most = 0;
        for k in 0..steps {
            change(k, &mut sleepy);
            change(k, &mut awake);
            sleepy.step().unwrap();
            pair_sleep::wake_all(&mut awake.pair_hist);
            awake.step().unwrap();
            most = most.max(sleepy.sleeping_pairs());
            assert!(
                sleepy.grains == awake.grains
                    && sleepy.energy == awake.energy
                    && sleepy.contacts() == awake.contacts(),
                "step {k}: the run with sleeping pairs differs"
            );
        }
        most
    }

    /// Grains thrown at 2 m/s with spins of up to 500 rad/s: pairs put to sleep far apart
    /// must wake before they touch.
    #[test]
    fn sleeping_pairs_of_thrown_grains_change_no_force() {
        let mut sim = box_of_ellipsoids(crate::config::test_config(2e-6, 5e7), 21);
        let mut rng = Rng::new(22);
        for b in &mut sim.grains_mut().body {
            b.velocity = DVec3::new(
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
                rng.range(-2.0, 2.0),
            );
            let spin = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * 300.0;
            b.set_angular_velocity(spin);
        }
        let most = assert_sleep_changes_no_force(sim, 3000);
        assert!(most > 100, "at most {most} pairs asleep");
    }

    /// A pair asleep when its bed turns into spheres must be awake when it turns back: a
    /// sphere step counts no drift. Two near-spheres (r = 2 mm, one axis 1e-6 shorter) at rest
    /// 0.15 mm apart: the pair sleeps for 0.075 mm of travel. As exact spheres they approach to
    /// 0.01 mm at 0.35 m/s each, within skin/2 of where the list was built (no rebuild), and
    /// turned back into near-spheres they touch 0.02 mm of travel later.
    #[test]
    fn a_pair_asleep_before_its_bed_turns_to_spheres_wakes() {
        let mut config = crate::config::test_config(2e-6, 5e7);
        config.gravity = DVec3::ZERO;
        let r = 2e-3;
        let near = DVec3::new(r, r, r * (1.0 - 1e-6));
        let mut grains = Grains::default();
        for (k, x) in [0.0, 2.0 * r + 1.5e-4].into_iter().enumerate() {
            let e = Ellipsoid::new(DVec3::new(x, 0.0, 0.0), DQuat::IDENTITY, near).unwrap();
            grains.push(k as u64, near, 0, quartz_at_rest(&e));
        }
        let mut probe = Simulation::new(config, grains, vec![], vec![], 1).unwrap();
        let sim = probe.clone();
        // (Only at the changes: `grains_mut` drops the prepared shapes, and the step after it
        // takes the general instance.)
        let change = |k: usize, sim: &mut Simulation| match k {
            100 => {
                let g = sim.grains_mut();
                g.semi_axes.fill(DVec3::splat(r));
                g.body[0].velocity = DVec3::X * 0.35;
                g.body[1].velocity = DVec3::X * -0.35;
            }
            200 => sim.grains_mut().semi_axes.fill(near),
            _ => {}
        };
        let most = assert_sleep_changes_no_force_with(sim, 300, change);
        assert_eq!(most, 1, "the pair never slept");
        // They did touch in the last phase, and not before.
        let mut first = None;
        for k in 0..300 {
            change(k, &mut probe);
            probe.step().unwrap();
            if first.is_none() && !probe.contacts().is_empty() {
                first = Some(k);
            }
        }
        assert!(
            first.is_some_and(|k| k >= 200),
            "first contact at step {first:?}"
        );
        assert_eq!(probe.rebuilds(), 1, "the list was rebuilt");
    }

    /// Grains that only spin, in place and without gravity: nothing moves their centres, so
    /// only the turns (`Ellipsoid::support_drift`) can wake a pair before the grains' tips
    /// sweep into each other. 10 × 10 grains (2.5, 2.0, 1.5 mm) with their long axes across
    /// the rows, 0.6 mm apart along and across them, spin at ±300 rad/s about the vertical.
    #[test]
    fn a_pair_of_spinning_grains_wakes_before_their_tips_meet() {
        let mut config = crate::config::test_config(1e-6, 5e7);
        config.gravity = DVec3::ZERO;
        let axes = DVec3::new(2.5e-3, 2.0e-3, 1.5e-3);
        let across = DQuat::from_rotation_z(std::f64::consts::FRAC_PI_2);
        let mut grains = Grains::default();
        for k in 0..100u64 {
            let (ix, iy) = ((k % 10) as f64, (k / 10) as f64);
            let e = Ellipsoid::new(DVec3::new(4.6e-3 * ix, 5.6e-3 * iy, 0.0), across, axes);
            let mut body = quartz_at_rest(&e.unwrap());
            let sign = if (k + k / 10) % 2 == 0 { 1.0 } else { -1.0 };
            body.set_angular_velocity(DVec3::Z * 300.0 * sign);
            grains.push(k, axes, 0, body);
        }
        let sim = Simulation::new(config, grains, vec![], vec![], 1).unwrap();
        let mut probe = sim.clone();
        let most = assert_sleep_changes_no_force(sim, 3000);
        assert!(most > 50, "at most {most} pairs asleep");
        // The tips did meet: no contact at first, many later.
        probe.step().unwrap();
        assert!(probe.contacts().is_empty());
        let mut later = 0;
        for _ in 0..3000 {
            probe.step().unwrap();
            later = later.max(probe.contacts().len());
        }
        assert!(later > 50, "at most {later} contacts");
    }
}
