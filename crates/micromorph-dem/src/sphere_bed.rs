//! A lean engine for beds of spheres only: [`SphereBed`].
//!
//! The general [`Simulation`](crate::Simulation) steps any ellipsoid as a rigid body, with the
//! energy account, the spring's twist and the contact records that the homogenization reads. A
//! bed of spheres needs none of that to move, and most sphere DEM runs (deposition, packing,
//! the peer benchmark's settled bed) want only speed. `SphereBed` steps such a bed with the
//! same Hertz–Mindlin normal law and Coulomb-capped Mindlin spring as the general engine, on a
//! compact layout: one array per quantity, and one 32-byte record per candidate pair (partner
//! and tangential spring).
//!
//! What it does not do, by design (use the general engine for these):
//! * no energy account, contact records, kinematic bodies or background damping;
//! * one grain material and one wall material;
//! * orientations are not tracked: a sphere's spin is, but its turned-through angle is not.
//!
//! Its tangential spring is carried into each step's tangent plane by projection with its
//! length kept (so a pair that turns rigidly keeps its spring; LIGGGHTS projects without
//! rescaling), not by the general engine's rotation with twist; a new
//! contact is credited a whole step of sliding; the damping and the spring both read the
//! half-step velocities. So the two engines agree to the discretization, not to the bit
//! (tested: a resting sphere, a rebound, a sliding sphere, and a bed against the general
//! engine).
//!
//! The step is a leapfrog: forces at `x(n)` with velocities at `n − ½`, then
//! `v(n + ½) = v(n − ½) + Δt a(n)`, `x(n + 1) = x(n) + Δt v(n + ½)`, the same as the general
//! engine's [`RigidBody`](micromorph_integrator::RigidBody) state, so [`SphereBed::new`] takes
//! [`Grains`] and [`SphereBed::write_to`] gives them back.
//!
//! Determinism: the pairs are split into one block of grains per thread; the pairs that cross
//! into a later block are solved first and each side adds their result where the serial loop
//! would. Every sum is taken in the same order for any thread count: the same bits.
//!
//! ```
//! use glam::{DQuat, DVec3};
//! use micromorph_contact::{Law, Material};
//! use micromorph_dem::{EngineConfig, Grains, SphereBed, open_box};
//! use micromorph_geometry::{Ellipsoid, SolverOptions};
//! use micromorph_integrator::{BodyFlags, RigidBody};
//!
//! let config = EngineConfig {
//!     dt: 1e-6, gravity: DVec3::new(0.0, 0.0, -9.81), law: Law::HertzMindlin,
//!     materials: vec![Material::new(1e7, 0.25, 2650.0).unwrap()],
//!     friction: 0.5, wall_friction: 0.5, pair_friction: vec![], damping_ratio: 0.3, background_damping: 0.0,
//!     skin: 1e-4, solver: SolverOptions::default(), max_overlap_ratio: 0.2, reorder_every: 0,
//! };
//! // One sphere of radius 1 mm, 0.1 mm above the floor of a 1 cm box.
//! let e = Ellipsoid::sphere(DVec3::new(5e-3, 5e-3, 1.1e-3), 1e-3).unwrap();
//! let mut grains = Grains::default();
//! grains.push(7, e.semi_axes(), 0, RigidBody::new(e.center(), DQuat::IDENTITY,
//!     e.mass(2650.0), e.principal_inertia(2650.0), BodyFlags::default()));
//! let walls = open_box(DVec3::ZERO, DVec3::new(1e-2, 1e-2, 1.0), 0).unwrap();
//! let mut bed = SphereBed::new(config, &grains, walls).unwrap();
//! for _ in 0..20_000 {
//!     bed.step().unwrap();
//! }
//! // It fell, bounced and came to rest on the floor, pressed in by its weight.
//! let z = bed.positions().next().unwrap().z;
//! assert!(z < 1e-3 && z > 0.99e-3, "z = {z}");
//! //! ```

use std::ops::Range;

use glam::DVec3;
use micromorph_broadphase::VerletList;
use micromorph_contact::{Law, PairParameters};
use rayon::prelude::*;

use crate::config::{DemError, EngineConfig, Wall};
use crate::pair_ranges::{self, PairRange};
use crate::sim::Grains;
use crate::timing::{Lap, PhaseTimes};

/// A sphere's state, as the pair solve reads it: one record, so a partner costs two cache lines,
/// not one per quantity.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct Sphere {
    /// Centre at step n (m).
    position: DVec3,
    radius: f64,
    /// Velocity at n − ½ (m/s).
    velocity: DVec3,
    /// Mass (kg).
    mass: f64,
    /// Angular velocity at n − ½ (rad/s, world).
    spin: DVec3,
}

/// Force (N) and torque (N m) on a grain.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
struct Load {
    force: DVec3,
    torque: DVec3,
}

/// A candidate pair's record: the later grain of the pair and the tangential spring.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
struct PairSlot {
    /// Tangential spring ξ (m), in the last step's tangent plane; zero out of contact.
    spring: DVec3,
    /// The pair's later grain (the earlier one is the CSR row).
    partner: u32,
}

/// The result of a crossing pair, solved before the blocks (see the module docs).
#[derive(Clone, Copy, Debug, Default)]
struct Crossing {
    /// The contact, if the pair touches.
    solved: Option<PairForce>,
    /// The spring after this step.
    spring: DVec3,
}

/// How the pairs are split over the threads ([`pair_ranges`]), remade with the pair list.
#[derive(Clone, Debug, Default)]
struct Split {
    threads: usize,
    ranges: Vec<PairRange>,
    /// The pairs whose grains lie in different ranges, as pair indices in pair order.
    crossing: Vec<u32>,
    /// Per range: its part of `crossing` (the pairs starting in it) and of `incoming`.
    crossing_of: Vec<Range<usize>>,
    incoming_of: Vec<Range<usize>>,
    /// `(later grain, place in crossing)`, sorted by the later grain and then the place: the
    /// order in which the serial loop adds them to the later grain.
    incoming: Vec<(u32, u32)>,
}

/// What one step's contact passes found: counted for [`SphereBed::contacts`] and checked
/// against the watchdog.
#[derive(Clone, Copy, Debug, Default)]
struct PassStats {
    contacts: usize,
    /// Deepest overlap over the smaller radius, and the grain it is on.
    deepest: (f64, usize),
}

impl PassStats {
    fn merge(self, other: PassStats) -> PassStats {
        PassStats {
            contacts: self.contacts + other.contacts,
            // Ties keep the lower grain index: the same for any split.
            deepest: if other.deepest.0 > self.deepest.0
                || (other.deepest.0 == self.deepest.0 && other.deepest.1 < self.deepest.1)
            {
                other.deepest
            } else {
                self.deepest
            },
        }
    }

    fn add(&mut self, ratio: f64, grain: usize) {
        self.contacts += 1;
        if ratio > self.deepest.0 {
            self.deepest = (ratio, grain);
        }
    }
}

/// A bed of spheres, stepped by the lean engine (see the module docs).
#[derive(Clone, Debug)]
pub struct SphereBed {
    config: EngineConfig,
    walls: Vec<Wall>,
    grain_params: PairParameters,
    wall_params: PairParameters,
    ids: Vec<u64>,
    spheres: Vec<Sphere>,
    /// Force and torque on each grain at step n: the walls' once a step is ready, the pairs'
    /// added by the pair pass.
    loads: Vec<Load>,
    /// Tangential spring per grain and wall (m), `walls.len()` per grain.
    wall_spring: Vec<DVec3>,
    /// Candidate pairs in CSR rows by earlier grain: `row[i]..row[i + 1]` of `slots`.
    row: Vec<u32>,
    slots: Vec<PairSlot>,
    verlet: VerletList,
    /// A bound on any grain's travel since the pair list was built (m).
    travel: f64,
    split: Split,
    crossing: Vec<Crossing>,
    /// Whether `loads` hold the walls' at the current positions.
    walls_ready: bool,
    /// What the wall pass that readied them found.
    wall_stats: PassStats,
    /// The force on each wall from that pass (N).
    wall_forces: Vec<DVec3>,
    step: u64,
    contacts: usize,
    wall_contacts: usize,
    times: PhaseTimes,
}

/// How many grains a task of the per-grain passes takes.
const GRAIN_CHUNK: usize = 1024;

impl SphereBed {
    /// A bed of the spheres `grains` in the walls `walls`.
    ///
    /// Errors name the key or grain: a grain that is not an exact sphere or has its rotation or
    /// gravity switched off, more than one grain or wall material, a law other than
    /// Hertz–Mindlin, background damping, per-pair friction, an overlap past the watchdog's
    /// limit, or an invalid `config`.
    pub fn new(config: EngineConfig, grains: &Grains, walls: Vec<Wall>) -> Result<Self, DemError> {
        config.validate()?;
        let bad = |key: &str, value: String, allowed: &str| {
            Err(DemError::Invalid(format!(
                "sphere bed: {key} = {value}: {allowed}"
            )))
        };
        if config.law != Law::HertzMindlin {
            return bad(
                "law",
                format!("{:?}", config.law),
                "the sphere bed steps Hertz–Mindlin only (the general engine takes the others)",
            );
        }
        if config.background_damping != 0.0 {
            return bad(
                "background_damping",
                format!("{} 1/s", config.background_damping),
                "the sphere bed has none: 0 (the general engine has it)",
            );
        }
        if !config.pair_friction.is_empty() {
            return bad(
                "pair_friction",
                format!("{:?}", config.pair_friction),
                "the sphere bed has one grain material: [] (friction and wall_friction apply)",
            );
        }
        let n = grains.len();
        let nm = config.materials.len();
        let grain_material = grains.material.first().copied().unwrap_or(0);
        for k in 0..n {
            let (a, b, id) = (grains.semi_axes[k], &grains.body[k], grains.id[k]);
            if !(a.x > 0.0 && a.x.is_finite() && a.y == a.x && a.z == a.x) {
                return bad(
                    &format!("grain {id} semi_axes"),
                    format!("{:?} m", a.to_array()),
                    "three equal, finite, positive semi-axes (a sphere)",
                );
            }
            if !b.flags.rotation || !b.flags.gravity {
                return bad(
                    &format!("grain {id} flags"),
                    format!("{:?}", b.flags),
                    "rotation and gravity on (the general engine takes the others)",
                );
            }
            if grains.material[k] != grain_material || grain_material >= nm {
                return bad(
                    &format!("grain {id} material"),
                    grains.material[k].to_string(),
                    &format!(
                        "the sphere bed takes one grain material, {grain_material}, of {nm} defined"
                    ),
                );
            }
            if !(b.position.is_finite() && b.velocity.is_finite() && b.angular_velocity.is_finite())
            {
                return bad(
                    &format!("grain {id} state"),
                    format!(
                        "x = {:?}, v = {:?}, ω = {:?}",
                        b.position.to_array(),
                        b.velocity.to_array(),
                        b.angular_velocity.to_array()
                    ),
                    "finite values",
                );
            }
            if !(b.mass > 0.0 && b.mass.is_finite()) {
                return bad(
                    &format!("grain {id} mass"),
                    format!("{} kg", b.mass),
                    "finite and > 0",
                );
            }
        }
        let wall_material = walls.first().map_or(0, |w| w.material);
        if let Some(w) = walls
            .iter()
            .position(|w| w.material != wall_material || w.material >= nm)
        {
            return bad(
                &format!("walls[{w}].material"),
                walls[w].material.to_string(),
                &format!(
                    "the sphere bed takes one wall material, {wall_material}, of {nm} defined"
                ),
            );
        }
        let mats = &config.materials;
        let grain_params = PairParameters::new(
            &mats[grain_material],
            &mats[grain_material],
            config.friction,
            config.damping_ratio,
        );
        let wall_params = PairParameters::new(
            &mats[grain_material],
            &mats[wall_material],
            config.wall_friction,
            config.damping_ratio,
        );
        let nw = walls.len();
        let mut bed = SphereBed {
            verlet: VerletList::new(config.skin),
            grain_params,
            wall_params,
            ids: grains.id.clone(),
            spheres: (0..n)
                .map(|k| {
                    let b = &grains.body[k];
                    Sphere {
                        position: b.position,
                        radius: grains.semi_axes[k].x,
                        velocity: b.velocity,
                        mass: b.mass,
                        spin: b.angular_velocity,
                    }
                })
                .collect(),
            loads: vec![Load::default(); n],
            wall_spring: vec![DVec3::ZERO; n * wall_slots(nw)],
            row: vec![0; n + 1],
            slots: Vec::new(),
            travel: 0.0,
            split: Split::default(),
            crossing: Vec::new(),
            walls_ready: false,
            wall_stats: PassStats::default(),
            wall_forces: Vec::new(),
            step: 0,
            contacts: 0,
            wall_contacts: 0,
            times: PhaseTimes::default(),
            walls,
            config,
        };
        let carried = if bed.config.reorder_every > 0 {
            bed.reorder_by_cell()
        } else {
            Vec::new()
        };
        bed.rebuild(carried);
        // The initial overlaps must pass the watchdog, as the general engine's do.
        bed.motion_and_walls(false)?;
        let stats = bed.wall_stats.merge(bed.pair_pass());
        if let Err(DemError::Unstable { diagnosis, .. }) = bed.check(stats) {
            return Err(DemError::Invalid(format!(
                "sphere bed: the grains start overlapping too deep: {diagnosis}"
            )));
        }
        // That pass was only the check: the first step starts from unloaded springs.
        for s in &mut bed.slots {
            s.spring = DVec3::ZERO;
        }
        bed.wall_spring.fill(DVec3::ZERO);
        bed.walls_ready = false;
        Ok(bed)
    }

    /// Number of grains.
    pub fn len(&self) -> usize {
        self.ids.len()
    }

    /// Whether the bed has no grain.
    pub fn is_empty(&self) -> bool {
        self.ids.is_empty()
    }

    /// Steps taken.
    pub fn steps(&self) -> u64 {
        self.step
    }

    /// Simulated time (s).
    pub fn time(&self) -> f64 {
        self.step as f64 * self.config.dt
    }

    /// Grain ids, in the bed's current order (it reorders the grains by cell for locality).
    pub fn ids(&self) -> &[u64] {
        &self.ids
    }

    /// Centres at the current step (m), in [`SphereBed::ids`] order.
    pub fn positions(&self) -> impl ExactSizeIterator<Item = DVec3> + '_ {
        self.spheres.iter().map(|s| s.position)
    }

    /// Velocities at the last half step, n − ½ (m/s).
    pub fn velocities(&self) -> impl ExactSizeIterator<Item = DVec3> + '_ {
        self.spheres.iter().map(|s| s.velocity)
    }

    /// Angular velocities at the last half step, n − ½ (rad/s, world).
    pub fn spins(&self) -> impl ExactSizeIterator<Item = DVec3> + '_ {
        self.spheres.iter().map(|s| s.spin)
    }

    /// Radii (m).
    pub fn radii(&self) -> impl ExactSizeIterator<Item = f64> + '_ {
        self.spheres.iter().map(|s| s.radius)
    }

    /// Grain–grain contacts of the last step.
    pub fn contacts(&self) -> usize {
        self.contacts
    }

    /// Grain–wall contacts of the last step.
    pub fn wall_contacts(&self) -> usize {
        self.wall_contacts
    }

    /// Candidate pairs in the current pair list.
    pub fn candidate_pairs(&self) -> usize {
        self.slots.len()
    }

    /// Pair-list builds so far.
    pub fn rebuilds(&self) -> u64 {
        self.verlet.builds()
    }

    /// Wall-clock time spent per phase so far (s): `broadphase` (pair list), `narrow` (pairs),
    /// `integrate` (motion and walls).
    pub fn phase_times(&self) -> PhaseTimes {
        self.times
    }

    /// Kinetic energy, translation and rotation, at the half step n − ½ (J).
    pub fn kinetic_energy(&self) -> f64 {
        self.spheres
            .iter()
            .map(|s| {
                let inertia = 0.4 * s.mass * s.radius * s.radius;
                0.5 * s.mass * s.velocity.length_squared() + 0.5 * inertia * s.spin.length_squared()
            })
            .sum()
    }

    /// Sum of the forces the grains exert on wall `w` at the current positions (N): the wall
    /// forces of the next step.
    ///
    /// # Panics
    /// If there is no wall `w`.
    pub fn wall_force(&self, w: usize) -> DVec3 {
        self.wall_forces[w]
    }

    /// Writes the bed's state into `grains`, matched by id: position, velocity, angular velocity
    /// and angular momentum. Orientations are left as they are (the bed does not track them).
    ///
    /// # Errors
    /// If `grains` lacks an id of the bed.
    pub fn write_to(&self, grains: &mut Grains) -> Result<(), DemError> {
        let mut place: Vec<(u64, usize)> = grains.id.iter().copied().zip(0..).collect();
        place.sort_unstable();
        for k in 0..self.len() {
            let id = self.ids[k];
            let Ok(at) = place.binary_search_by_key(&id, |p| p.0) else {
                return Err(DemError::Invalid(format!(
                    "sphere bed: write_to: grain {id} is not in the grains given"
                )));
            };
            let b = &mut grains.body[place[at].1];
            let s = &self.spheres[k];
            b.position = s.position;
            b.velocity = s.velocity;
            b.angular_velocity = s.spin;
            b.angular_momentum_world = b.inertia * s.spin;
        }
        Ok(())
    }

    /// One step of `config.dt`.
    ///
    /// # Errors
    /// [`DemError::Unstable`] when an overlap passes `config.max_overlap_ratio` of the smaller
    /// radius (before the grains move: the bed is left at the step that fired, which
    /// [`SphereBed::write_to`] and [`Simulation::write_checkpoint`](crate::Simulation::write_checkpoint)
    /// can save) or a grain's motion becomes non-finite (that grain is not moved).
    pub fn step(&mut self) -> Result<(), DemError> {
        let mut clock = Lap::start();
        if !self.walls_ready {
            self.motion_and_walls(false)?;
        }
        let walls = self.wall_stats;
        self.times.integrate += clock.lap();
        if 2.0 * self.travel >= self.config.skin {
            let carried = if self.config.reorder_every > 0
                && self
                    .verlet
                    .builds()
                    .is_multiple_of(self.config.reorder_every)
            {
                self.reorder_by_cell()
            } else {
                self.live_springs(None)
            };
            self.rebuild(carried);
        }
        self.times.broadphase += clock.lap();
        let pairs = self.pair_pass();
        self.times.narrow += clock.lap();
        (self.contacts, self.wall_contacts) = (pairs.contacts, walls.contacts);
        self.check(walls.merge(pairs))?;
        let moved = self.motion_and_walls(true);
        self.times.integrate += clock.lap();
        moved
    }

    /// Moves the grains one step (when `move_grains`) and readies the walls' forces at the
    /// positions then: `force` and `torque` start from them for the next pair pass.
    fn motion_and_walls(&mut self, move_grains: bool) -> Result<(), DemError> {
        let (dt, gravity) = (self.config.dt, self.config.gravity);
        let (walls, params) = (&self.walls, &self.wall_params);
        let (nw, per_grain) = (walls.len(), wall_slots(walls.len()));
        let outcomes: Vec<GrainOutcome> = self
            .spheres
            .par_chunks_mut(GRAIN_CHUNK)
            .zip(self.loads.par_chunks_mut(GRAIN_CHUNK))
            .zip(self.wall_spring.par_chunks_mut(GRAIN_CHUNK * per_grain))
            .enumerate()
            .map(|(c, ((spheres, loads), springs))| {
                let mut out = GrainOutcome {
                    walls: vec![DVec3::ZERO; nw],
                    ..GrainOutcome::default()
                };
                for (k, (s, load)) in spheres.iter_mut().zip(loads.iter_mut()).enumerate() {
                    let g = c * GRAIN_CHUNK + k;
                    let (r, m) = (s.radius, s.mass);
                    if move_grains {
                        let v = s.velocity + (load.force / m + gravity) * dt;
                        let w = s.spin + load.torque * (dt / (0.4 * m * r * r));
                        let x = s.position + v * dt;
                        if v.is_finite() && w.is_finite() && x.is_finite() {
                            (s.position, s.velocity, s.spin) = (x, v, w);
                            out.speed2 = out.speed2.max(v.length_squared());
                        } else if out.bad.is_none() {
                            out.bad = Some(g);
                        }
                    }
                    let mut walls_load = Load::default();
                    for (q, wall) in walls.iter().enumerate() {
                        let spring = &mut springs[k * per_grain + q];
                        let normal = wall.plane.normal();
                        let height = (s.position - wall.plane.point()).dot(normal);
                        if height >= r {
                            if *spring != DVec3::ZERO {
                                *spring = DVec3::ZERO;
                            }
                            continue;
                        }
                        // The wall is the contact's first body, at rest; the grain the second.
                        let delta = r - height;
                        let lever = r - 0.5 * delta;
                        let v_rel = s.velocity - s.spin.cross(normal) * lever;
                        let (on_grain, turn) =
                            hertz_mindlin(params, normal, delta, r, m, v_rel, spring, dt);
                        walls_load.force += on_grain;
                        walls_load.torque -= turn * lever;
                        out.walls[q] -= on_grain;
                        out.stats.add(delta / r, g);
                    }
                    *load = walls_load;
                }
                out
            })
            .collect();
        let mut total = GrainOutcome {
            walls: vec![DVec3::ZERO; nw],
            ..GrainOutcome::default()
        };
        // In chunk order: the same sums for any thread count.
        for o in outcomes {
            total.stats = total.stats.merge(o.stats);
            total.speed2 = total.speed2.max(o.speed2);
            total.bad = total.bad.or(o.bad);
            for (a, b) in total.walls.iter_mut().zip(&o.walls) {
                *a += *b;
            }
        }
        self.wall_stats = total.stats;
        self.wall_forces = total.walls;
        self.walls_ready = true;
        if move_grains {
            self.travel += total.speed2.sqrt() * dt;
            self.step += 1;
        }
        match total.bad {
            Some(g) => Err(self.unstable(format!(
                "grain {}: its motion is no longer finite (force {:?} N, torque {:?} N m); it was not moved",
                self.ids[g],
                self.loads[g].force.to_array(),
                self.loads[g].torque.to_array()
            ))),
            None => Ok(()),
        }
    }

    /// Adds every pair's force and torque to both grains' (see the module docs for the split).
    fn pair_pass(&mut self) -> PassStats {
        let threads = rayon::current_num_threads();
        if self.split.threads != threads {
            self.make_split(threads);
        }
        let kernel = PairKernel {
            spheres: &self.spheres,
            params: &self.grain_params,
            dt: self.config.dt,
        };
        let (split, pairs, row) = (&self.split, self.verlet.pairs(), &self.row);
        // 1. The crossing pairs, each written to its own place.
        self.crossing
            .resize(split.crossing.len(), Crossing::default());
        let slots = &self.slots;
        let crossing_stats = self
            .crossing
            .par_chunks_mut(256)
            .zip(split.crossing.par_chunks(256))
            .map(|(out, list)| {
                let mut stats = PassStats::default();
                for (o, &p) in out.iter_mut().zip(list) {
                    let (i, j) = pairs[p as usize];
                    let mut spring = slots[p as usize].spring;
                    let solved = kernel.solve(i as usize, j as usize, &mut spring);
                    if let Some(c) = &solved {
                        stats.add(c.ratio, i as usize);
                    }
                    *o = Crossing { solved, spring };
                }
                stats
            })
            .reduce(PassStats::default, PassStats::merge);
        // 2. The blocks, each on its own grains' forces and pairs.
        let crossing = &self.crossing;
        let mut parts = Vec::with_capacity(split.ranges.len());
        let (mut l, mut s) = (&mut self.loads[..], &mut self.slots[..]);
        for range in &split.ranges {
            let (la, lb) = l.split_at_mut(range.grains.len());
            let (sa, sb) = s.split_at_mut(range.pairs.len());
            parts.push((la, sa));
            (l, s) = (lb, sb);
        }
        let block_stats = parts
            .into_par_iter()
            .enumerate()
            .map(|(k, (loads, slots))| {
                let range = &split.ranges[k];
                let (g0, p0) = (range.grains.start, range.pairs.start);
                let mut stats = PassStats::default();
                // The pairs from earlier blocks come first in each grain's sum, as serially.
                for &(j, q) in &split.incoming[split.incoming_of[k].clone()] {
                    if let Some(c) = &crossing[q as usize].solved {
                        let load = &mut loads[j as usize - g0];
                        load.force += c.force;
                        load.torque += c.torque[1];
                    }
                }
                let mut q = split.crossing_of[k].start;
                for i in range.grains.clone() {
                    for p in row[i] as usize..row[i + 1] as usize {
                        let slot = &mut slots[p - p0];
                        let j = slot.partner as usize;
                        let solved = if j >= range.grains.end {
                            let c = &crossing[q];
                            q += 1;
                            slot.spring = c.spring;
                            c.solved
                        } else {
                            let solved = kernel.solve(i, j, &mut slot.spring);
                            if let Some(c) = &solved {
                                stats.add(c.ratio, i);
                                let load = &mut loads[j - g0];
                                load.force += c.force;
                                load.torque += c.torque[1];
                            }
                            solved
                        };
                        if let Some(c) = solved {
                            let load = &mut loads[i - g0];
                            load.force -= c.force;
                            load.torque += c.torque[0];
                        }
                    }
                }
                stats
            })
            .reduce(PassStats::default, PassStats::merge);
        crossing_stats.merge(block_stats)
    }

    /// The split of the current pair list over `threads`.
    fn make_split(&mut self, threads: usize) {
        let pairs = self.verlet.pairs();
        let (ranges, crossing) = pair_ranges::balanced_split(pairs, self.len(), threads);
        let part_of = |list: &[u32], r: &Range<usize>| {
            list.partition_point(|&p| (p as usize) < r.start)
                ..list.partition_point(|&p| (p as usize) < r.end)
        };
        let crossing_of = ranges
            .iter()
            .map(|r| part_of(&crossing, &r.pairs))
            .collect();
        let mut incoming: Vec<(u32, u32)> = crossing
            .iter()
            .enumerate()
            .map(|(q, &p)| (pairs[p as usize].1, q as u32))
            .collect();
        incoming.sort_unstable();
        let later: Vec<u32> = incoming.iter().map(|c| c.0).collect();
        let incoming_of = ranges.iter().map(|r| part_of(&later, &r.grains)).collect();
        self.split = Split {
            threads,
            ranges,
            crossing,
            crossing_of,
            incoming_of,
            incoming,
        };
    }

    /// The pairs in contact with their springs, as `(first, second, spring)` sorted by grain,
    /// with the grains renumbered by `new_index` when given (a pair whose grains swap order
    /// has its spring reversed: it is the second grain's displacement relative to the first).
    fn live_springs(&self, new_index: Option<&[u32]>) -> Vec<(u32, u32, DVec3)> {
        let mut live = Vec::new();
        for i in 0..self.len() {
            for s in &self.slots[self.row[i] as usize..self.row[i + 1] as usize] {
                if s.spring == DVec3::ZERO {
                    continue;
                }
                let (a, b) = match new_index {
                    Some(to) => (to[i], to[s.partner as usize]),
                    None => (i as u32, s.partner),
                };
                live.push(if a < b {
                    (a, b, s.spring)
                } else {
                    (b, a, -s.spring)
                });
            }
        }
        if new_index.is_some() {
            live.sort_unstable_by_key(|c| (c.0, c.1));
        }
        live
    }

    /// Rebuilds the pair list at the current positions, with the springs `carried` (sorted,
    /// see [`SphereBed::live_springs`]) put back on their pairs. A pair that left the list is
    /// more than a skin apart: out of contact, its spring is dropped as the pair pass would.
    fn rebuild(&mut self, carried: Vec<(u32, u32, DVec3)>) {
        let positions: Vec<DVec3> = self.positions().collect();
        let radii: Vec<f64> = self.radii().collect();
        self.verlet.build(&positions, &radii);
        let pairs = self.verlet.pairs();
        self.row.clear();
        self.row.resize(self.len() + 1, 0);
        for &(i, _) in pairs {
            self.row[i as usize + 1] += 1;
        }
        for k in 0..self.len() {
            self.row[k + 1] += self.row[k];
        }
        self.slots.clear();
        self.slots.extend(pairs.iter().map(|&(_, j)| PairSlot {
            spring: DVec3::ZERO,
            partner: j,
        }));
        let mut c = 0;
        for (slot, &(i, j)) in self.slots.iter_mut().zip(pairs) {
            while c < carried.len() && (carried[c].0, carried[c].1) < (i, j) {
                c += 1;
            }
            if c < carried.len() && (carried[c].0, carried[c].1) == (i, j) {
                slot.spring = carried[c].2;
                c += 1;
            }
        }
        self.travel = 0.0;
        self.split.threads = 0;
    }

    /// Sorts the grains by grid cell, as the general engine does (see
    /// [`Simulation::reorder_by_cell`](crate::Simulation::reorder_by_cell)), and returns the
    /// live springs renumbered for the rebuild that must follow.
    fn reorder_by_cell(&mut self) -> Vec<(u32, u32, DVec3)> {
        let n = self.len();
        let rmax = self.radii().fold(0.0, f64::max);
        let positions: Vec<DVec3> = self.positions().collect();
        let order = cell_order(&positions, 2.0 * rmax + self.config.skin);
        let mut new_index = vec![0u32; n];
        for (new, &old) in order.iter().enumerate() {
            new_index[old] = new as u32;
        }
        let carried = self.live_springs(Some(&new_index));
        fn permute<T: Copy>(v: &mut Vec<T>, order: &[usize], per: usize) {
            *v = order
                .iter()
                .flat_map(|&k| v[k * per..(k + 1) * per].iter().copied())
                .collect();
        }
        permute(&mut self.ids, &order, 1);
        permute(&mut self.spheres, &order, 1);
        permute(&mut self.loads, &order, 1);
        permute(&mut self.wall_spring, &order, wall_slots(self.walls.len()));
        carried
    }

    /// Stops the run when an overlap is past the watchdog's limit.
    fn check(&self, stats: PassStats) -> Result<(), DemError> {
        let (ratio, g) = stats.deepest;
        let limit = self.config.max_overlap_ratio;
        if ratio > limit {
            return Err(self.unstable(format!(
                "grain {}: overlap {ratio:.4} of the smaller radius, past max_overlap_ratio = {limit} \
                 (a smaller dt, softer impacts or stiffer grains keep overlaps small)",
                self.ids[g]
            )));
        }
        Ok(())
    }

    fn unstable(&self, diagnosis: String) -> DemError {
        DemError::Unstable {
            step: self.step,
            time: self.time(),
            diagnosis,
        }
    }
}

/// Wall spring slots per grain: one per wall, and one unused when there is none, so the
/// per-grain chunks line up.
fn wall_slots(walls: usize) -> usize {
    walls.max(1)
}

/// What one chunk of the motion-and-walls pass found.
#[derive(Clone, Debug, Default)]
struct GrainOutcome {
    stats: PassStats,
    /// The largest squared speed after the move (m²/s²).
    speed2: f64,
    /// The first grain whose motion became non-finite.
    bad: Option<usize>,
    /// The force of the chunk's grains on each wall (N).
    walls: Vec<DVec3>,
}

/// A contact's force on the pair's later grain (N), the torques on both grains (N m), and its
/// overlap over the smaller radius.
#[derive(Clone, Copy, Debug)]
struct PairForce {
    force: DVec3,
    torque: [DVec3; 2],
    ratio: f64,
}

/// What the pair solve reads: the grains' state and the pair parameters.
struct PairKernel<'a> {
    spheres: &'a [Sphere],
    params: &'a PairParameters,
    dt: f64,
}

impl PairKernel<'_> {
    /// Pair `(i, j)`: its contact, or `None` (and the spring zeroed) when the spheres are apart.
    #[inline(always)]
    fn solve(&self, i: usize, j: usize, spring: &mut DVec3) -> Option<PairForce> {
        let (a, b) = (&self.spheres[i], &self.spheres[j]);
        let d = b.position - a.position;
        let (ri, rj) = (a.radius, b.radius);
        let reach = ri + rj;
        let d2 = d.length_squared();
        if d2 >= reach * reach {
            // (Written only when set: a pair apart stays apart for many steps.)
            if *spring != DVec3::ZERO {
                *spring = DVec3::ZERO;
            }
            return None;
        }
        let dist = d2.sqrt();
        let n = d / dist;
        let delta = reach - dist;
        let (li, lj) = (ri - 0.5 * delta, rj - 0.5 * delta);
        let (mi, mj) = (a.mass, b.mass);
        // The contact point's velocity on j relative to that on i.
        let v_rel = b.velocity - a.velocity - (a.spin * li + b.spin * lj).cross(n);
        let (force, turn) = hertz_mindlin(
            self.params,
            n,
            delta,
            ri * rj / reach,
            mi * mj / (mi + mj),
            v_rel,
            spring,
            self.dt,
        );
        Some(PairForce {
            force,
            torque: [turn * -li, turn * -lj],
            ratio: delta / ri.min(rj),
        })
    }
}

/// Hertz–Mindlin on one contact, as the general engine's law
/// ([`micromorph_contact::evaluate`]): the normal force `4/3 E* √(R* δ) δ` plus the dashpot
/// `2ζ √(m* kₙ)` on the approach rate, never attractive; the tangential spring ξ carried into
/// the plane of `n` with its length kept, advanced by the tangential velocity over `dt`, with
/// stiffness `8 G* √(R* δ)` and capped at `μ Fₙ`.
///
/// `n` is the unit normal from the first body to the second, `delta` the overlap (m), `r_eff`
/// and `m_eff` the effective radius (m) and mass (kg), `v_rel` the second body's velocity
/// relative to the first's at the contact point (m/s). Returns the force on the second body (N)
/// and `n ×` its tangential part (the torques are that times minus each lever arm).
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn hertz_mindlin(
    p: &PairParameters,
    n: DVec3,
    delta: f64,
    r_eff: f64,
    m_eff: f64,
    v_rel: DVec3,
    spring: &mut DVec3,
    dt: f64,
) -> (DVec3, DVec3) {
    let a = (r_eff * delta).sqrt();
    let kn = 2.0 * p.e_star * a;
    let elastic = 4.0 / 3.0 * p.e_star * a * delta;
    let vn = v_rel.dot(n);
    let damping = 2.0 * p.damping_ratio * (m_eff * kn).sqrt();
    let normal = (elastic - damping * vn).max(0.0);
    let mut xi = *spring;
    if xi != DVec3::ZERO {
        let before = xi.length_squared();
        xi -= n * xi.dot(n);
        let after = xi.length_squared();
        xi = if after > 0.0 {
            xi * (before / after).sqrt()
        } else {
            DVec3::ZERO
        };
    }
    xi += (v_rel - n * vn) * dt;
    let kt = 8.0 * p.g_star * a;
    let mut tangential = xi * -kt;
    let cap = p.friction * normal;
    // Compared squared (cap ≥ 0): the root only for a sliding contact.
    if tangential.length_squared() > cap * cap {
        let scale = cap / tangential.length();
        tangential *= scale;
        xi *= scale;
    }
    *spring = xi;
    (n * normal + tangential, n.cross(tangential))
}

/// The grains' order sorted by grid cell of side `cell` (z, then y, then x; ties by index, so
/// the order is deterministic): `order[new] = old`.
pub(crate) fn cell_order(positions: &[DVec3], cell: f64) -> Vec<usize> {
    let lo = positions
        .iter()
        .fold(DVec3::splat(f64::INFINITY), |m, x| m.min(*x));
    let hi = positions
        .iter()
        .fold(DVec3::splat(f64::NEG_INFINITY), |m, x| m.max(*x));
    let dims = ((hi - lo) / cell).floor() + DVec3::ONE;
    let key = |x: DVec3| {
        let c = ((x - lo) / cell).floor();
        ((c.z * dims.y + c.y) * dims.x + c.x) as u64
    };
    let mut order: Vec<(u64, u32)> = positions
        .iter()
        .enumerate()
        .map(|(k, x)| (key(*x), k as u32))
        .collect();
    order.sort_unstable();
    order.iter().map(|&(_, k)| k as usize).collect()
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::test_config;
    use crate::{BedSpec, Gradation, Simulation, lattice_bed, open_box, rng::Rng};
    use glam::DQuat;
    use micromorph_geometry::Ellipsoid;
    use micromorph_integrator::{BodyFlags, RigidBody};

    const DENSITY: f64 = 2650.0;

    fn push_sphere(grains: &mut Grains, id: u64, x: DVec3, r: f64, v: DVec3) {
        let e = Ellipsoid::sphere(x, r).unwrap();
        let mut body = RigidBody::new(
            x,
            DQuat::IDENTITY,
            e.mass(DENSITY),
            e.principal_inertia(DENSITY),
            BodyFlags::default(),
        );
        body.velocity = v;
        grains.push(id, e.semi_axes(), 0, body);
    }

    /// `count` spheres of radius 1–2.5 mm on a jittered lattice in a 40 mm box, at rest: 64 to
    /// a layer, so 600 fall into a bed in about 5000 steps of 10 µs.
    fn lattice(count: usize, seed: u64) -> (Grains, Vec<Wall>) {
        let side = 0.04;
        let spec = BedSpec {
            count,
            min: DVec3::ZERO,
            max: DVec3::new(side, side, 1.0),
            gradation: Gradation {
                semi_axis: vec![1.0e-3, 1.5e-3, 2.0e-3, 2.5e-3],
                fraction: vec![1.0; 4],
                ratio_b: 1.0,
                ratio_c: 1.0,
            },
            material: 0,
            density: DENSITY,
            jitter: 0.5,
        };
        let grains = lattice_bed(&spec, &mut Rng::new(seed)).unwrap();
        let walls = open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
        (grains, walls)
    }

    /// Equal spheres of radius 1 mm stacked face-centred cubic, 8 × 8 to a layer with 7 × 7
    /// in the hollows between, `layers` layers from the floor of a box just wide enough,
    /// touching at rest but for a stir of random velocities of `stir` (m/s): a packing that
    /// gravity compresses into a static, every-grain-in-contact bed in a few thousand steps.
    fn fcc_stack(layers: usize, stir: f64, seed: u64) -> (Grains, Vec<Wall>) {
        let (r, side) = (1e-3, 8);
        let mut grains = Grains::default();
        let mut rng = Rng::new(seed);
        for k in 0..layers {
            let (count, offset) = if k % 2 == 0 {
                (side, r)
            } else {
                (side - 1, 2.0 * r)
            };
            for a in 0..count {
                for b in 0..count {
                    let x = DVec3::new(
                        offset + 2.0 * r * a as f64,
                        offset + 2.0 * r * b as f64,
                        r + std::f64::consts::SQRT_2 * r * k as f64,
                    );
                    let v = DVec3::new(rng.normal(), rng.normal(), rng.normal()) * stir;
                    let id = grains.len() as u64;
                    push_sphere(&mut grains, id, x, r, v);
                }
            }
        }
        let walls = open_box(DVec3::ZERO, DVec3::new(16e-3, 16e-3, 1.0), 0).unwrap();
        (grains, walls)
    }

    /// Steps `bed` until it has fallen and settled: `steps` steps.
    fn run(bed: &mut SphereBed, steps: usize) {
        for _ in 0..steps {
            bed.step().unwrap();
        }
    }

    #[test]
    fn a_resting_sphere_carries_its_weight_at_the_hertz_overlap() {
        let mut config = test_config(2e-6, 1e7);
        config.damping_ratio = 0.5;
        let r = 1e-3;
        let mut grains = Grains::default();
        push_sphere(&mut grains, 1, DVec3::new(5e-3, 5e-3, r), r, DVec3::ZERO);
        let m = grains.body[0].mass;
        let walls = open_box(DVec3::ZERO, DVec3::new(1e-2, 1e-2, 1.0), 0).unwrap();
        let mut bed = SphereBed::new(config.clone(), &grains, walls).unwrap();
        run(&mut bed, 40_000);
        // m g = 4/3 E* √R δ^{3/2}, with E* = E / (2 (1 − ν²)) for two equal materials.
        let p = PairParameters::new(&config.materials[0], &config.materials[0], 0.5, 0.5);
        let weight = m * 9.81;
        let delta = (weight / (4.0 / 3.0 * p.e_star * r.sqrt())).powf(2.0 / 3.0);
        let sunk = r - bed.spheres[0].position.z;
        assert!(
            (sunk - delta).abs() < 1e-4 * delta,
            "overlap {sunk:e} m against Hertz's {delta:e} m"
        );
        // The floor (wall 0 of the open box) carries the weight; the side walls nothing.
        let floor = bed.wall_force(0);
        assert!(
            (floor - DVec3::new(0.0, 0.0, -weight)).length() < 1e-6 * weight,
            "floor {floor} N against {weight} N"
        );
        assert_eq!((bed.contacts(), bed.wall_contacts()), (0, 1));
    }

    #[test]
    fn a_head_on_rebound_has_the_restitution_of_the_damping_ratio() {
        for zeta in [0.0, 0.1, 0.3] {
            let mut config = test_config(1e-7, 1e7);
            (config.damping_ratio, config.gravity) = (zeta, DVec3::ZERO);
            let (r, v) = (1e-3, 0.2);
            let mut grains = Grains::default();
            push_sphere(&mut grains, 1, DVec3::ZERO, r, DVec3::X * v);
            push_sphere(
                &mut grains,
                2,
                DVec3::new(2.0 * r + 1e-6, 0.0, 0.0),
                r,
                -DVec3::X * v,
            );
            let mut bed = SphereBed::new(config, &grains, vec![]).unwrap();
            let mut touched = false;
            for _ in 0..100_000 {
                bed.step().unwrap();
                touched |= bed.contacts() == 1;
                if touched && bed.contacts() == 0 {
                    break;
                }
            }
            assert!(touched && bed.contacts() == 0, "ζ = {zeta}: no rebound");
            let k = bed.ids().iter().position(|&id| id == 1).unwrap();
            let e = -bed.spheres[k].velocity.x / v;
            let want = micromorph_contact::restitution::restitution(zeta);
            assert!(
                (e - want).abs() < 2e-3,
                "ζ = {zeta}: restitution {e} against {want}"
            );
            // Head on, nothing turns.
            assert!(bed.spins().all(|w| w.length() < 1e-9));
        }
    }

    #[test]
    fn a_sliding_sphere_ends_rolling_at_five_sevenths_of_its_speed() {
        // A sphere set sliding on the floor without spin: friction slows it and spins it up
        // until it rolls, at v = 5/7 v₀ (angular momentum about the contact point is kept).
        let mut config = test_config(1e-6, 1e7);
        config.wall_friction = 0.3;
        let (r, v0) = (1e-3, 0.05);
        let mut grains = Grains::default();
        push_sphere(&mut grains, 1, DVec3::new(2e-3, 5e-2, r), r, DVec3::X * v0);
        let walls = open_box(DVec3::ZERO, DVec3::new(1.0, 1e-1, 1.0), 0).unwrap();
        let mut bed = SphereBed::new(config, &grains, walls).unwrap();
        // It rolls from about step 5000; the spring left loaded at the end of the slip makes
        // the speed swing by about 1 % (no tangential damping), with a period of 750 steps:
        // averaged over 40 of them.
        run(&mut bed, 20_000);
        let (mut v, mut w) = (DVec3::ZERO, DVec3::ZERO);
        for _ in 0..30_000 {
            bed.step().unwrap();
            v += bed.spheres[0].velocity / 30_000.0;
            w += bed.spheres[0].spin / 30_000.0;
        }
        assert!(
            (v.x - 5.0 / 7.0 * v0).abs() < 1e-3 * v0,
            "rolling speed {} against {}",
            v.x,
            5.0 / 7.0 * v0
        );
        // Rolling: the contact point is at rest, ω = v / r about −y… here +y (x forward, z up).
        assert!(
            (w.y * r - v.x).abs() < 1e-3 * v0,
            "ω r = {} against v = {}",
            w.y * r,
            v.x
        );
    }

    #[test]
    fn a_packing_follows_the_general_engine_and_carries_its_weight() {
        // The two engines differ in how the spring is carried and in which velocity the laws
        // read, by O(Δt). In a packing that gravity compresses (stirred, so that every spring
        // works) they must agree far closer than the overlaps, about 1 µm, and both floors
        // must carry the weight once it is still.
        let mut config = test_config(1e-5, 1e7);
        config.damping_ratio = 0.5;
        let (grains, walls) = fcc_stack(6, 2e-3, 3);
        let weight: f64 = grains.body.iter().map(|b| b.mass * 9.81).sum();
        let mut sim =
            Simulation::new(config.clone(), grains.clone(), walls.clone(), vec![], 1).unwrap();
        let mut bed = SphereBed::new(config, &grains, walls).unwrap();
        let mut worst = 0.0f64;
        for _ in 0..8 {
            for _ in 0..500 {
                sim.step().unwrap();
                bed.step().unwrap();
            }
            let mut ours = grains.clone();
            bed.write_to(&mut ours).unwrap();
            for (a, b) in ours.body.iter().zip(&sim.grains().body) {
                worst = worst.max((a.position - b.position).length());
            }
        }
        let deepest = (0..bed.len())
            .map(|k| bed.spheres[k].radius - bed.spheres[k].position.z)
            .fold(0.0, f64::max);
        assert!(bed.contacts() > 1000, "{} contacts", bed.contacts());
        assert!(
            deepest > 1e-6,
            "the floor's overlap {deepest:e} m: not pressed"
        );
        // (Measured 0.01: a torque of the wrong sign gives 5, springs dropped at each step 1.6.)
        assert!(
            worst < 5e-2 * deepest,
            "apart by {worst:e} m, overlaps {deepest:e} m"
        );
        // (The side walls carry part of it by friction.)
        let walls: DVec3 = (0..5).map(|w| bed.wall_force(w)).sum();
        assert!(
            (walls + DVec3::Z * weight).length() < 1e-3 * weight,
            "walls {walls} N against the weight {weight} N"
        );
    }

    #[test]
    fn the_same_bits_for_any_thread_count() {
        let mut config = test_config(1e-5, 1e7);
        config.reorder_every = 2;
        let (grains, walls) = lattice(600, 5);
        let run_on = |threads: usize| {
            let pool = rayon::ThreadPoolBuilder::new()
                .num_threads(threads)
                .build()
                .unwrap();
            pool.install(|| {
                let mut bed = SphereBed::new(config.clone(), &grains, walls.clone()).unwrap();
                let mut crossing = 0;
                for _ in 0..6000 {
                    bed.step().unwrap();
                    crossing = crossing.max(bed.split.crossing.len());
                }
                (bed, crossing)
            })
        };
        // (A bed falling into its box: collisions make any difference grow.)
        let (one, _) = run_on(1);
        assert!(one.rebuilds() > 3, "{} rebuilds", one.rebuilds());
        assert!(one.contacts() > 50, "{} contacts", one.contacts());
        for threads in [2, 3, 5] {
            let (many, crossing) = run_on(threads);
            assert!(
                crossing > 0,
                "{threads} threads: no pair crossed between blocks"
            );
            assert_eq!(many.ids, one.ids);
            assert_eq!(many.spheres, one.spheres, "{threads} threads");
            assert_eq!(many.slots, one.slots, "{threads} threads");
        }
    }

    /// Each grain's force and torque by id after one pair pass at the bed's positions.
    fn loads_by_id(bed: &mut SphereBed) -> Vec<(u64, DVec3, DVec3)> {
        bed.motion_and_walls(false).unwrap();
        bed.pair_pass();
        let mut loads: Vec<_> = (0..bed.len())
            .map(|k| (bed.ids[k], bed.loads[k].force, bed.loads[k].torque))
            .collect();
        loads.sort_by_key(|l| l.0);
        loads
    }

    #[test]
    fn a_reorder_keeps_every_spring() {
        let config = test_config(1e-5, 1e7);
        let (grains, walls) = fcc_stack(4, 5e-3, 9);
        let mut bed = SphereBed::new(config, &grains, walls).unwrap();
        run(&mut bed, 2000);
        assert!(bed.slots.iter().filter(|s| s.spring != DVec3::ZERO).count() > 500);
        let (mut kept, mut moved) = (bed.clone(), bed.clone());
        // Reverse the grains first, so that most pairs swap their order in the reorder.
        let reversed: Vec<u32> = (0..bed.len() as u32).rev().collect();
        let carried = moved.live_springs(Some(&reversed));
        moved.spheres.reverse();
        moved.loads.reverse();
        moved.ids.reverse();
        let slots = wall_slots(moved.walls.len());
        let springs: Vec<DVec3> = moved
            .wall_spring
            .chunks(slots)
            .rev()
            .flatten()
            .copied()
            .collect();
        moved.wall_spring = springs;
        moved.rebuild(carried);
        let carried = moved.reorder_by_cell();
        moved.rebuild(carried);
        let (a, b) = (loads_by_id(&mut kept), loads_by_id(&mut moved));
        let scale = a.iter().map(|l| l.1.length()).fold(0.0, f64::max);
        for (x, y) in a.iter().zip(&b) {
            assert_eq!(x.0, y.0);
            // Summed in another order: equal to round-off.
            assert!(
                (x.1 - y.1).length() < 1e-12 * scale,
                "grain {}: {} against {}",
                x.0,
                x.1,
                y.1
            );
            assert!((x.2 - y.2).length() < 1e-12 * scale * 2.5e-3);
        }
    }

    #[test]
    fn an_overlap_past_the_limit_stops_the_step_before_anything_moves() {
        let mut config = test_config(1e-5, 1e7);
        config.gravity = DVec3::ZERO;
        let r = 1e-3;
        let mut grains = Grains::default();
        push_sphere(&mut grains, 1, DVec3::ZERO, r, DVec3::X * 30.0);
        push_sphere(
            &mut grains,
            2,
            DVec3::new(2.0 * r + 1e-5, 0.0, 0.0),
            r,
            DVec3::ZERO,
        );
        let mut bed = SphereBed::new(config, &grains, vec![]).unwrap();
        let err = loop {
            let before = bed.spheres.clone();
            match bed.step() {
                Ok(()) => assert!(bed.steps() < 100, "never stopped"),
                Err(e) => {
                    assert_eq!(bed.spheres, before, "the failing step moved grains");
                    break e.to_string();
                }
            }
        };
        assert!(
            err.contains("grain ") && err.contains("max_overlap_ratio"),
            "{err}"
        );
    }

    #[test]
    fn bad_input_names_the_key_and_value() {
        let config = test_config(1e-5, 1e7);
        let mut grains = Grains::default();
        push_sphere(&mut grains, 1, DVec3::ZERO, 1e-3, DVec3::ZERO);
        let expect_err = |config: EngineConfig, grains: &Grains, key: &str| {
            let err = SphereBed::new(config, grains, vec![])
                .unwrap_err()
                .to_string();
            assert!(err.contains(key), "{err}");
        };
        let mut ellipsoid = grains.clone();
        ellipsoid.semi_axes[0].z = 0.5e-3;
        expect_err(config.clone(), &ellipsoid, "grain 1 semi_axes");
        let mut linear = config.clone();
        linear.law = Law::Linear {
            normal_stiffness: 1e4,
            tangential_stiffness: 1e4,
        };
        expect_err(linear, &grains, "law");
        let mut damped = config.clone();
        damped.background_damping = 10.0;
        expect_err(damped, &grains, "background_damping = 10");
        let mut two = grains.clone();
        push_sphere(&mut two, 2, DVec3::X * 5e-3, 1e-3, DVec3::ZERO);
        two.material[1] = 1;
        expect_err(config.clone(), &two, "grain 2 material");
        let mut overlapping = grains.clone();
        push_sphere(&mut overlapping, 2, DVec3::X * 1e-3, 1e-3, DVec3::ZERO);
        expect_err(config, &overlapping, "max_overlap_ratio");
    }
}
