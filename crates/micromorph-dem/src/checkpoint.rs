//! Checkpoints: everything a run needs to resume bit-exactly, in a versioned little-endian binary
//! file with a trailing checksum.
//!
//! Layout: magic `MMCHKPT\0`, format version (u32), hash of the engine configuration (u64),
//! step, time, RNG state, grains (id, semi-axes, material, full rigid-body state including the
//! last acceleration and torque), walls, kinematic bodies, the Verlet list (pairs, reference
//! positions, each grain's bounding radius at the build, build count), the pairs' travel (the
//! drift account their sleeps are measured against, `pair_sleep`), every contact history,
//! the energy ledger and solver statistics, then FNV-1a-64 of all preceding bytes. Version 1
//! files (no bounding radii; written before 2026-12-20) are still read, taking the grains'
//! radii as the build's, which is what their writers did; versions 1 and 2 (no travel) resume
//! with every pair awake, to the same forces. A truncated or corrupted file, one
//! from another format version, or one written under another configuration is refused with a
//! message saying which.

use glam::{DQuat, DVec3};
use micromorph_broadphase::VerletList;
use micromorph_contact::ContactHistory;
use micromorph_geometry::Plane;
use micromorph_integrator::{BodyFlags, RigidBody};

use crate::{
    DemError, EngineConfig, Grains, KinematicBody, Simulation, Wall, energy::EnergyLedger,
};

const MAGIC: &[u8; 8] = b"MMCHKPT\0";
/// Format version written by this build (it also reads versions 1 and 2).
pub const FORMAT_VERSION: u32 = 3;

/// FNV-1a, 64 bit.
pub fn fnv1a(bytes: &[u8]) -> u64 {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0000_0100_0000_01b3);
    }
    h
}

/// A stable hash of the engine configuration (its exact `Debug` text: f64 prints round-trip).
pub fn config_hash(config: &EngineConfig) -> u64 {
    fnv1a(format!("{config:?}").as_bytes())
}

struct W(Vec<u8>);
impl W {
    fn u32(&mut self, v: u32) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn u64(&mut self, v: u64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn f64(&mut self, v: f64) {
        self.0.extend_from_slice(&v.to_le_bytes());
    }
    fn v3(&mut self, v: DVec3) {
        v.to_array().into_iter().for_each(|x| self.f64(x));
    }
    fn q(&mut self, q: DQuat) {
        q.to_array().into_iter().for_each(|x| self.f64(x));
    }
    fn hist(&mut self, h: &ContactHistory) {
        self.v3(h.tangential);
        self.v3(h.normal);
        self.v3(h.point);
        self.f64(h.stiffness);
    }
}

struct R<'a> {
    b: &'a [u8],
    at: usize,
}
impl R<'_> {
    fn take(&mut self, n: usize) -> Result<&[u8], DemError> {
        if self.at + n > self.b.len() {
            return Err(DemError::Checkpoint(format!(
                "truncated: needed {n} more bytes at offset {}",
                self.at
            )));
        }
        let s = &self.b[self.at..self.at + n];
        self.at += n;
        Ok(s)
    }
    fn u32(&mut self) -> Result<u32, DemError> {
        Ok(u32::from_le_bytes(
            self.take(4)?.try_into().unwrap_or_default(),
        ))
    }
    fn u64(&mut self) -> Result<u64, DemError> {
        Ok(u64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn f64(&mut self) -> Result<f64, DemError> {
        Ok(f64::from_le_bytes(
            self.take(8)?.try_into().unwrap_or_default(),
        ))
    }
    fn v3(&mut self) -> Result<DVec3, DemError> {
        Ok(DVec3::new(self.f64()?, self.f64()?, self.f64()?))
    }
    fn q(&mut self) -> Result<DQuat, DemError> {
        Ok(DQuat::from_xyzw(
            self.f64()?,
            self.f64()?,
            self.f64()?,
            self.f64()?,
        ))
    }
    fn hist(&mut self) -> Result<ContactHistory, DemError> {
        Ok(ContactHistory {
            tangential: self.v3()?,
            normal: self.v3()?,
            point: self.v3()?,
            stiffness: self.f64()?,
        })
    }
    fn count(&mut self, what: &str) -> Result<usize, DemError> {
        let n = self.u64()? as usize;
        if n > self.b.len() {
            return Err(DemError::Checkpoint(format!(
                "corrupt: {what} count {n} exceeds the file size"
            )));
        }
        Ok(n)
    }
}

impl Simulation {
    /// The checkpoint bytes of the current state.
    pub fn checkpoint_bytes(&self) -> Vec<u8> {
        self.checkpoint_bytes_of_version(FORMAT_VERSION)
    }

    /// The bytes in format `version` (1 leaves out the bounding radii; tests write it to check
    /// that old files are still read).
    fn checkpoint_bytes_of_version(&self, version: u32) -> Vec<u8> {
        let mut w = W(Vec::new());
        w.0.extend_from_slice(MAGIC);
        w.u32(version);
        w.u64(config_hash(&self.config));
        w.u64(self.step);
        w.f64(self.time);
        w.u64(self.rng.state);
        let g = &self.grains;
        w.u64(g.len() as u64);
        for k in 0..g.len() {
            let b = &g.body[k];
            w.u64(g.id[k]);
            w.v3(g.semi_axes[k]);
            w.u64(g.material[k] as u64);
            w.v3(b.position);
            w.q(b.orientation);
            w.v3(b.velocity);
            w.v3(b.angular_momentum_world);
            w.v3(b.angular_velocity);
            w.f64(b.mass);
            w.v3(b.inertia);
            w.u32(u32::from(b.flags.rotation) | u32::from(b.flags.gravity) << 1);
            w.v3(b.acceleration);
            w.v3(b.torque);
        }
        w.u64(self.walls.len() as u64);
        for wall in &self.walls {
            w.v3(wall.plane.point());
            w.v3(wall.plane.normal());
            w.u64(wall.material as u64);
        }
        w.u64(self.bodies.len() as u64);
        for b in &self.bodies {
            w.v3(b.semi_axes);
            w.v3(b.position);
            w.q(b.orientation);
            w.v3(b.velocity);
            w.u64(b.material as u64);
        }
        w.f64(self.verlet.skin());
        w.u64(self.verlet.builds());
        w.u64(self.verlet.pairs().len() as u64);
        for &(i, j) in self.verlet.pairs() {
            w.u32(i);
            w.u32(j);
        }
        w.u64(self.verlet.reference_positions().len() as u64);
        for x in self.verlet.reference_positions() {
            w.v3(*x);
        }
        // A grain grown since the build (through `grains_mut`) forces the next one: the radii
        // the list was built for say whether it did, so the resumed run builds when the
        // original would.
        if version >= 2 {
            w.u64(self.built_radii.len() as u64);
            self.built_radii.iter().for_each(|&r| w.f64(r));
        }
        // The pairs' drift account: the sleeping pairs wake when the original's do.
        if version >= 3 {
            w.f64(self.travel_at_next_step());
        }
        w.u64(self.pair_hist.len() as u64);
        self.pair_hist.iter().for_each(|h| w.hist(h));
        w.u64(self.ext_hist.len() as u64);
        self.ext_hist.iter().for_each(|h| w.hist(h));
        for x in self.energy.to_array() {
            w.f64(x);
        }
        let s = &self.stats;
        for x in [s.solves, s.separated, s.not_converged, s.iterations] {
            w.u64(x);
        }
        w.u32(s.max_iterations);
        let sum = fnv1a(&w.0);
        w.u64(sum);
        w.0
    }

    /// Writes a checkpoint to `path` (through a temporary file, so a crash never leaves a
    /// half-written checkpoint under the final name).
    pub fn write_checkpoint(&self, path: &std::path::Path) -> std::io::Result<()> {
        let tmp = path.with_extension("tmp");
        std::fs::write(&tmp, self.checkpoint_bytes())?;
        std::fs::rename(tmp, path)
    }

    /// Restores a simulation from checkpoint bytes under `config` (which must be the one it was
    /// written with: its hash is checked).
    pub fn from_checkpoint(config: EngineConfig, bytes: &[u8]) -> Result<Self, DemError> {
        if bytes.len() < MAGIC.len() + 12 || &bytes[..8] != MAGIC {
            return Err(DemError::Checkpoint(
                "not a micromorph checkpoint (bad magic bytes)".into(),
            ));
        }
        let (body, tail) = bytes.split_at(bytes.len() - 8);
        let stored = u64::from_le_bytes(tail.try_into().unwrap_or_default());
        if fnv1a(body) != stored {
            return Err(DemError::Checkpoint(
                "checksum mismatch: the file is truncated or corrupted".into(),
            ));
        }
        let mut r = R { b: body, at: 8 };
        let version = r.u32()?;
        if !(1..=FORMAT_VERSION).contains(&version) {
            return Err(DemError::Checkpoint(format!(
                "format version {version}; this build reads versions 1 to {FORMAT_VERSION}"
            )));
        }
        let hash = r.u64()?;
        if hash != config_hash(&config) {
            return Err(DemError::Checkpoint(
                "written with another engine configuration (dt, materials, damping, ...): resume with the run's own config.toml".into(),
            ));
        }
        let step = r.u64()?;
        let time = r.f64()?;
        let rng = r.u64()?;
        let n = r.count("grain")?;
        let mut grains = Grains::default();
        for _ in 0..n {
            let id = r.u64()?;
            let axes = r.v3()?;
            let material = r.u64()? as usize;
            let position = r.v3()?;
            let orientation = r.q()?;
            let velocity = r.v3()?;
            let angular_momentum_world = r.v3()?;
            let angular_velocity = r.v3()?;
            let mass = r.f64()?;
            let inertia = r.v3()?;
            let flags = r.u32()?;
            let acceleration = r.v3()?;
            let torque = r.v3()?;
            let mut b = RigidBody::new(
                position,
                DQuat::IDENTITY,
                mass,
                inertia,
                BodyFlags {
                    rotation: flags & 1 != 0,
                    gravity: flags & 2 != 0,
                },
            );
            b.orientation = orientation; // bit-exact, no renormalisation
            b.velocity = velocity;
            b.angular_momentum_world = angular_momentum_world;
            b.angular_velocity = angular_velocity;
            b.acceleration = acceleration;
            b.torque = torque;
            grains.push(id, axes, material, b);
        }
        let nw = r.count("wall")?;
        let mut walls = Vec::with_capacity(nw);
        for _ in 0..nw {
            let (p, nrm, m) = (r.v3()?, r.v3()?, r.u64()? as usize);
            let plane =
                Plane::new(p, nrm).map_err(|e| DemError::Checkpoint(format!("wall: {e}")))?;
            walls.push(Wall { plane, material: m });
        }
        let nb = r.count("body")?;
        let mut bodies = Vec::with_capacity(nb);
        for _ in 0..nb {
            bodies.push(KinematicBody {
                semi_axes: r.v3()?,
                position: r.v3()?,
                orientation: r.q()?,
                velocity: r.v3()?,
                material: r.u64()? as usize,
            });
        }
        let skin = r.f64()?;
        let builds = r.u64()?;
        let np = r.count("pair")?;
        let mut pairs = Vec::with_capacity(np);
        for _ in 0..np {
            pairs.push((r.u32()?, r.u32()?));
        }
        let nr = r.count("reference")?;
        let mut reference = Vec::with_capacity(nr);
        for _ in 0..nr {
            reference.push(r.v3()?);
        }
        let built_radii = if version >= 2 {
            let nr = r.count("bounding radius")?;
            let mut radii = Vec::with_capacity(nr);
            for _ in 0..nr {
                radii.push(r.f64()?);
            }
            Some(radii)
        } else {
            None
        };
        // (Older writers put no pair to sleep: their histories hold no sleep.)
        let travel = if version >= 3 { r.f64()? } else { 0.0 };
        if !(travel.is_finite() && travel >= 0.0) {
            return Err(DemError::Checkpoint(format!(
                "corrupt: pair travel {travel} m (must be finite and ≥ 0)"
            )));
        }
        let nh = r.count("history")?;
        let mut pair_hist = Vec::with_capacity(nh);
        for _ in 0..nh {
            pair_hist.push(r.hist()?);
        }
        if version < 3 {
            // Without the travel a sleep cannot be measured against: every pair is awake.
            crate::pair_sleep::wake_all(&mut pair_hist);
        }
        let ne = r.count("history")?;
        let mut ext_hist = Vec::with_capacity(ne);
        for _ in 0..ne {
            ext_hist.push(r.hist()?);
        }
        let mut e = [0.0; 7];
        for x in &mut e {
            *x = r.f64()?;
        }
        let mut s = [0u64; 4];
        for x in &mut s {
            *x = r.u64()?;
        }
        let max_it = r.u32()?;
        if r.at != body.len() {
            return Err(DemError::Checkpoint(format!(
                "{} unexpected trailing bytes",
                body.len() - r.at
            )));
        }
        let mut sim = Simulation::assemble(config, grains, walls, bodies, 0)?;
        sim.step = step;
        sim.time = time;
        sim.rng.state = rng;
        sim.restore_contacts(
            VerletList::restore(skin, pairs, reference, builds),
            pair_hist,
            ext_hist,
            built_radii,
            travel,
        )?;
        sim.energy = EnergyLedger::from_array(e);
        sim.stats = crate::SolverStats {
            solves: s[0],
            separated: s[1],
            not_converged: s[2],
            iterations: s[3],
            max_iterations: max_it,
        };
        Ok(sim)
    }

    /// Reads a checkpoint file (see [`Simulation::from_checkpoint`]).
    pub fn read_checkpoint(config: EngineConfig, path: &std::path::Path) -> Result<Self, DemError> {
        let bytes = std::fs::read(path)
            .map_err(|e| DemError::Checkpoint(format!("cannot read {}: {e}", path.display())))?;
        Self::from_checkpoint(config, &bytes)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::rng::Rng;
    use crate::{BedSpec, Gradation, lattice_bed, open_box};

    fn config() -> EngineConfig {
        crate::config::test_config(2e-6, 5e7)
    }

    /// A version-1 file (no bounding radii) of a run whose grains never grew resumes to the
    /// same grains as the current format: the grains' radii are the ones its list was built
    /// for. Versions 1 and 2 have no pair travel, so they resume with every pair awake: the
    /// same forces and grains, other solver statistics; the current format resumes to the
    /// same checkpoint.
    #[test]
    fn a_version_1_or_2_checkpoint_still_resumes_to_the_same_grains() {
        let side = 0.02;
        let spec = BedSpec {
            count: 60,
            min: DVec3::ZERO,
            max: DVec3::new(side, side, 1.0),
            gradation: Gradation {
                semi_axis: vec![2.0e-3, 1.5e-3],
                fraction: vec![0.5, 0.5],
                ratio_b: 0.8,
                ratio_c: 0.6,
            },
            material: 0,
            density: 2650.0,
            jitter: 0.5,
        };
        let grains = lattice_bed(&spec, &mut Rng::new(3)).unwrap();
        let walls = open_box(DVec3::ZERO, DVec3::new(side, side, 1.0), 0).unwrap();
        let mut a = Simulation::new(config(), grains, walls, vec![], 3).unwrap();
        // Thrown at each other and at the walls, so that contacts cross the resume.
        let mut rng = Rng::new(5);
        for b in &mut a.grains_mut().body {
            b.velocity = DVec3::new(rng.range(-1.0, 1.0), rng.range(-1.0, 1.0), -1.0);
        }
        for _ in 0..4000 {
            a.step().unwrap();
        }
        assert!(
            a.sleeping_pairs() > 0,
            "no sleeping pair crosses the resume"
        );
        let (v1, v2, v3) = (
            a.checkpoint_bytes_of_version(1),
            a.checkpoint_bytes_of_version(2),
            a.checkpoint_bytes(),
        );
        assert_eq!(u32::from_le_bytes(v1[8..12].try_into().unwrap()), 1);
        assert_eq!(v2.len() - v1.len(), 8 * (1 + 60), "one count and 60 radii");
        assert_eq!(v3.len() - v2.len(), 8, "the travel");
        let mut resumed: Vec<Simulation> = [&v1, &v2, &v3]
            .iter()
            .map(|b| Simulation::from_checkpoint(config(), b).unwrap())
            .collect();
        assert_eq!(resumed[0].sleeping_pairs(), 0);
        assert_eq!(resumed[1].sleeping_pairs(), 0);
        for _ in 0..1000 {
            a.step().unwrap();
            resumed.iter_mut().for_each(|s| s.step().unwrap());
        }
        assert!(!a.contacts().is_empty(), "no contacts across the resume");
        for s in &resumed[..2] {
            assert_eq!(s.grains(), a.grains());
            assert_eq!(s.energy, a.energy);
        }
        assert!(resumed[2].checkpoint_bytes() == a.checkpoint_bytes());
        // Written between a change and the next step: one grain moved, another grown. The
        // resumed run must count the drift the original's next step counts.
        let g = a.grains_mut();
        g.body[0].position.x += 1e-5;
        g.semi_axes[1] += DVec3::splat(1e-5);
        let mut b = Simulation::from_checkpoint(config(), &a.checkpoint_bytes()).unwrap();
        for _ in 0..200 {
            a.step().unwrap();
            b.step().unwrap();
        }
        assert!(b.checkpoint_bytes() == a.checkpoint_bytes());
    }
}
