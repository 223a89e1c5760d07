//! The scenario configuration file (TOML): its schema, `--set key.path=value` overrides, and
//! validation whose every message names the key path, the value and what is allowed.
//!
//! The schema is the set of structs below; every key is documented with its unit. Unknown keys
//! are refused. `configs/*.toml` are the presets; `micromorph check CONFIG` validates one.

use anyhow::{Context, bail};
use glam::{DVec2, DVec3};
use micromorph_contact::{Law, Material};
use micromorph_dem::{EngineConfig, Gradation};
use micromorph_geometry::SolverOptions;
use micromorph_homogenize::{ContactRule, Faces, MicroAcceleration, Options, Xi};
use serde::{Deserialize, Serialize};

/// A whole run: bed, deposition, then one scenario stage (pile or cavity).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Config {
    /// Seed of the bed generator (sizes, orientations, jitter); recorded in `run.json`.
    pub seed: u64,
    /// Worker threads (0 = one per core). Results do not depend on it.
    #[serde(default)]
    pub threads: usize,
    /// Grain material (paper Table 1).
    pub material: MaterialConfig,
    /// Grain sizes.
    pub gradation: GradationConfig,
    /// The open-top box.
    pub container: ContainerConfig,
    /// Bed generation.
    pub bed: BedConfig,
    /// Deposition stage.
    pub deposit: DepositConfig,
    /// Scenario stage after deposition.
    pub drive: DriveConfig,
    /// Pile penetration (exactly one of `pile` and `cavity`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pile: Option<PileConfig>,
    /// Cavity expansion.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub cavity: Option<CavityConfig>,
    /// The averaging domain.
    pub domain: DomainConfig,
    /// Engine numerics.
    #[serde(default)]
    pub engine: EngineNumerics,
    /// Output cadence.
    #[serde(default)]
    pub output: OutputConfig,
}

/// Grain material, SI units.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MaterialConfig {
    /// Young's modulus (Pa).
    pub young: f64,
    /// Poisson's ratio.
    pub poisson: f64,
    /// Density (kg/m³).
    pub density: f64,
    /// Grain–grain friction coefficient.
    pub friction: f64,
    /// Grain–wall and grain–pile friction coefficient.
    pub wall_friction: f64,
}

/// Sieve classes of the major semi-axis `a`; `b = ratio_b·a`, `c = ratio_c·a`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct GradationConfig {
    /// Major semi-axes of the classes (m).
    pub semi_axis: Vec<f64>,
    /// Number fraction of each class (normalised).
    pub fraction: Vec<f64>,
    /// b/a.
    pub ratio_b: f64,
    /// c/a.
    pub ratio_c: f64,
}

/// An open-top box centred on the z axis with its floor at z = 0.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContainerConfig {
    /// Inner width along x and y (m).
    pub width: [f64; 2],
    /// Height of the side walls (m); the generation lattice fills up to it at most.
    pub height: f64,
}

/// Bed generation.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BedConfig {
    /// Number of grains.
    pub count: usize,
    /// Random offset in the lattice cell, as a fraction of the free room (0–1).
    #[serde(default = "defaults::jitter")]
    pub jitter: f64,
    /// Downward start speed of every grain (m/s): a tall lattice lands sooner.
    #[serde(default)]
    pub start_speed: f64,
    /// Reuse a deposited bed of the same material, sizes, container, count, seed and
    /// deposition settings from the bed cache.
    #[serde(default = "defaults::yes")]
    pub cache: bool,
}

/// Deposition under gravity until the bed is at rest.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DepositConfig {
    /// Time step (s).
    pub dt: f64,
    /// Normal contact damping ratio ζ.
    pub damping_ratio: f64,
    /// Background viscous damping α (1/s).
    #[serde(default)]
    pub background_damping: f64,
    /// Spin damping (1/s) switched on after 1.2 × the free-fall time of the lattice's top grain,
    /// when the grains have landed: every grain's angular momentum decays at this rate. The
    /// contact law has no rolling resistance, so without it a grain rolling in a cage of
    /// neighbours keeps rolling and the bed never comes to rest (0 = off). The rest state is a
    /// static equilibrium, so it does not depend on this value.
    #[serde(default)]
    pub spin_damping: f64,
    /// Longest deposition (s); a bed not at rest by then is used with a warning in run.json.
    pub max_time: f64,
    /// At rest: the kinetic energy of every grain below this (J) …
    pub max_kinetic: f64,
    /// … and the unbalanced-force ratio below this.
    pub unbalanced: f64,
}

/// The scenario stage.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DriveConfig {
    /// Time step (s).
    pub dt: f64,
    /// Normal contact damping ratio ζ.
    pub damping_ratio: f64,
    /// Background viscous damping α (1/s); the paper's quasi-static pile uses 2/Δt.
    pub background_damping: f64,
    /// Duration (s).
    pub duration: f64,
}

/// Pile penetration: a prolate ellipsoid with a vertical long axis on the container axis.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PileConfig {
    /// Equatorial semi-axis (m).
    pub radius: f64,
    /// Vertical semi-axis (m).
    pub half_length: f64,
    /// Downward speed (m/s).
    pub speed: f64,
    /// Tip height above the bed surface at the start (m).
    #[serde(default)]
    pub gap: f64,
}

/// Cavity expansion: grains near a point on the container axis launched radially outward.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CavityConfig {
    /// Depth of the cluster centre below the bed surface (m).
    pub depth: f64,
    /// Grains with centres within this distance are launched (m).
    pub radius: f64,
    /// Launch speed (m/s).
    pub speed: f64,
}

/// The averaging domain, placed by the scenario: for the pile on its axis with its top
/// `top_below_surface` under the bed surface; for the cavity centred on the cluster.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DomainConfig {
    /// Size along x, y, z (m).
    pub size: [f64; 3],
    /// RVE counts along x, y, z.
    pub rves: [usize; 3],
    /// Pile only: depth of the top face below the bed surface (m).
    #[serde(default)]
    pub top_below_surface: f64,
    /// Follow the grains that started inside (default: false for the pile, true for the cavity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tracked: Option<bool>,
    /// Homogenization switches (docs/homogenization.md).
    #[serde(default = "defaults::faces")]
    pub faces: String,
    /// `particle-mean` | `box-centre` | `mass-centroid`.
    #[serde(default = "defaults::xi")]
    pub xi: String,
    /// `geometric` | `mass-centroid`.
    #[serde(default = "defaults::centre")]
    pub centre: String,
    /// `central-difference` | `particle-acceleration`.
    #[serde(default = "defaults::a_xi")]
    pub a_xi: String,
    /// `both-points-inside` | `contact-point`.
    #[serde(default = "defaults::contacts")]
    pub contacts: String,
    /// Include wall and pile contacts.
    #[serde(default)]
    pub boundary_contacts: bool,
}

/// Engine numerics with defaults.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EngineNumerics {
    /// Verlet skin as a fraction of the smallest major semi-axis of the gradation.
    #[serde(default = "defaults::skin")]
    pub skin_ratio: f64,
    /// Watchdog: stop when an overlap exceeds this fraction of the minor semi-axis.
    #[serde(default = "defaults::max_overlap")]
    pub max_overlap_ratio: f64,
    /// Reorder grains by cell every this many Verlet rebuilds (0 = never).
    #[serde(default = "defaults::reorder")]
    pub reorder_every: u64,
    /// Angle tolerance of the common-normal contact solve (rad): the solve stops when its
    /// Newton step turns the normal by less. Default 1e-6 rad ([`SolverOptions::dem`]): depths
    /// exact to 3e-12 of the minor semi-axis and a settled ellipsoid bed 16–19 % faster
    /// than at the kernel's own 1e-10 rad, which remains available (docs/accuracy.md, "The
    /// tolerance of a DEM run").
    #[serde(default = "defaults::contact_angle_tolerance")]
    pub contact_angle_tolerance: f64,
    /// Run even when Δt exceeds the stability bound of the guard.
    #[serde(default)]
    pub allow_unstable_dt: bool,
}

impl Default for EngineNumerics {
    fn default() -> Self {
        EngineNumerics {
            skin_ratio: defaults::skin(),
            max_overlap_ratio: defaults::max_overlap(),
            reorder_every: defaults::reorder(),
            contact_angle_tolerance: defaults::contact_angle_tolerance(),
            allow_unstable_dt: false,
        }
    }
}

/// What is written, how often (in steps of the scenario stage).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct OutputConfig {
    /// A stress.csv / energy.csv row every this many steps.
    #[serde(default = "defaults::sample_every")]
    pub sample_every: u64,
    /// A VTU snapshot every this many steps (0 = first and last only).
    #[serde(default)]
    pub snapshot_every: u64,
    /// A checkpoint every this many steps (0 = none; one is always written on an instability
    /// or Ctrl-C). Must be a multiple of `sample_every`.
    #[serde(default)]
    pub checkpoint_every: u64,
    /// A progress line every this many steps when stderr is not a terminal.
    #[serde(default = "defaults::log_every")]
    pub log_every: u64,
}

impl Default for OutputConfig {
    fn default() -> Self {
        OutputConfig {
            sample_every: defaults::sample_every(),
            snapshot_every: 0,
            checkpoint_every: 0,
            log_every: defaults::log_every(),
        }
    }
}

/// Default values of optional keys (also used by `micromorph homogenize`'s domain files).
pub(crate) mod defaults {
    pub fn jitter() -> f64 {
        0.5
    }
    pub fn yes() -> bool {
        true
    }
    pub fn faces() -> String {
        "boundary".into()
    }
    pub fn xi() -> String {
        "particle-mean".into()
    }
    pub fn centre() -> String {
        "geometric".into()
    }
    pub fn a_xi() -> String {
        "central-difference".into()
    }
    pub fn contacts() -> String {
        "both-points-inside".into()
    }
    pub fn skin() -> f64 {
        0.1
    }
    pub fn max_overlap() -> f64 {
        0.2
    }
    pub fn reorder() -> u64 {
        10
    }
    pub fn contact_angle_tolerance() -> f64 {
        super::SolverOptions::DEM_ANGLE_TOLERANCE
    }
    pub fn sample_every() -> u64 {
        100
    }
    pub fn log_every() -> u64 {
        5000
    }
}

/// Which scenario a config runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Scenario {
    /// Pile penetration.
    Pile,
    /// Cavity expansion.
    Cavity,
}

/// The choice among named values: the error names the key, the value and every allowed name.
pub fn choice<T: Copy>(key: &str, value: &str, allowed: &[(&str, T)]) -> anyhow::Result<T> {
    allowed
        .iter()
        .find(|(name, _)| *name == value)
        .map(|(_, v)| *v)
        .with_context(|| {
            let names: Vec<&str> = allowed.iter().map(|(n, _)| *n).collect();
            format!(
                "{key} = \"{value}\" is not allowed (allowed: {})",
                names.join(", ")
            )
        })
}

/// Homogenization switches by name, shared by the run config and `micromorph homogenize`.
pub struct Switches<'a> {
    /// `boundary` | `all` | `neighbours`.
    pub faces: &'a str,
    /// `particle-mean` | `box-centre` | `mass-centroid`.
    pub xi: &'a str,
    /// `geometric` | `mass-centroid`.
    pub centre: &'a str,
    /// `central-difference` | `particle-acceleration`.
    pub a_xi: &'a str,
    /// `both-points-inside` | `contact-point`.
    pub contacts: &'a str,
    /// Include wall and body contacts.
    pub boundary_contacts: bool,
}

impl Switches<'_> {
    /// The library's options and `a^ξ` source; errors name `<path>.<key>`.
    pub fn resolve(&self, path: &str) -> anyhow::Result<(Options, MicroAcceleration)> {
        let key = |k: &str| format!("{path}.{k}");
        let options = Options {
            faces: choice(
                &key("faces"),
                self.faces,
                &[
                    ("boundary", Faces::Boundary),
                    ("all", Faces::All),
                    ("neighbours", Faces::Neighbours),
                ],
            )?,
            xi: choice(
                &key("xi"),
                self.xi,
                &[
                    ("particle-mean", Xi::ParticleMean),
                    ("box-centre", Xi::BoxCentre),
                    ("mass-centroid", Xi::MassCentroid),
                ],
            )?,
            mass_centroid_centre: choice(
                &key("centre"),
                self.centre,
                &[("geometric", false), ("mass-centroid", true)],
            )?,
            contacts: choice(
                &key("contacts"),
                self.contacts,
                &[
                    ("both-points-inside", ContactRule::BothPointsInside),
                    ("contact-point", ContactRule::ContactPoint),
                ],
            )?,
            boundary_contacts: self.boundary_contacts,
        };
        let a_xi = choice(
            &key("a_xi"),
            self.a_xi,
            &[
                ("central-difference", MicroAcceleration::CentralDifference),
                (
                    "particle-acceleration",
                    MicroAcceleration::ParticleAcceleration,
                ),
            ],
        )?;
        Ok((options, a_xi))
    }
}

/// Sets `key.path = value` in a TOML table; `value` is read as TOML (`0.5`, `[1, 2]`, `true`)
/// and otherwise taken as a string.
pub fn apply_override(table: &mut toml::Table, assignment: &str) -> anyhow::Result<()> {
    let Some((path, value)) = assignment.split_once('=') else {
        bail!("--set {assignment}: expected key.path=value");
    };
    let path = path.trim();
    let value = value.trim();
    let parsed: toml::Value = toml::from_str::<toml::Table>(&format!("v = {value}"))
        .ok()
        .and_then(|mut t| t.remove("v"))
        .unwrap_or_else(|| toml::Value::String(value.to_string()));
    let keys: Vec<&str> = path.split('.').collect();
    if keys.iter().any(|k| k.is_empty()) {
        bail!("--set {assignment}: empty key in \"{path}\"");
    }
    let mut t = table;
    for (i, k) in keys[..keys.len() - 1].iter().enumerate() {
        let entry = t
            .entry(k.to_string())
            .or_insert_with(|| toml::Value::Table(toml::Table::new()));
        t = match entry {
            toml::Value::Table(inner) => inner,
            _ => bail!(
                "--set {assignment}: {} is a value, not a table",
                keys[..=i].join(".")
            ),
        };
    }
    t.insert(keys[keys.len() - 1].to_string(), parsed);
    Ok(())
}

impl Config {
    /// Parses a config text with overrides; type errors and unknown keys name the key path.
    pub fn parse(text: &str, overrides: &[String]) -> anyhow::Result<Self> {
        let mut table: toml::Table = toml::from_str(text).context("invalid TOML")?;
        for o in overrides {
            apply_override(&mut table, o)?;
        }
        let config: Config =
            serde_path_to_error::deserialize(toml::Value::Table(table)).map_err(|e| {
                let path = e.path().to_string();
                anyhow::anyhow!("config key `{path}`: {}", e.into_inner())
            })?;
        config.validate()?;
        Ok(config)
    }

    /// Reads and validates a config file.
    pub fn read(path: &std::path::Path, overrides: &[String]) -> anyhow::Result<Self> {
        let text = std::fs::read_to_string(path)
            .with_context(|| format!("cannot read {}", path.display()))?;
        Self::parse(&text, overrides).with_context(|| format!("{}", path.display()))
    }

    /// The config as TOML, every default written out.
    pub fn to_toml(&self) -> String {
        toml::to_string(self).expect("the config serialises")
    }

    /// The scenario (validated: exactly one of `pile`, `cavity`).
    pub fn scenario(&self) -> Scenario {
        if self.pile.is_some() {
            Scenario::Pile
        } else {
            Scenario::Cavity
        }
    }

    /// The grain gradation.
    pub fn gradation(&self) -> Gradation {
        let g = &self.gradation;
        Gradation {
            semi_axis: g.semi_axis.clone(),
            fraction: g.fraction.clone(),
            ratio_b: g.ratio_b,
            ratio_c: g.ratio_c,
        }
    }

    /// Container corners `(min, max)` (m).
    pub fn container(&self) -> (DVec3, DVec3) {
        let [wx, wy] = self.container.width;
        (
            DVec3::new(-0.5 * wx, -0.5 * wy, 0.0),
            DVec3::new(0.5 * wx, 0.5 * wy, self.container.height),
        )
    }

    /// Verlet skin (m).
    pub fn skin(&self) -> f64 {
        let amin = self
            .gradation
            .semi_axis
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        self.engine.skin_ratio * amin
    }

    fn engine_config(&self, dt: f64, damping_ratio: f64, background_damping: f64) -> EngineConfig {
        let m = &self.material;
        EngineConfig {
            dt,
            gravity: DVec3::new(0.0, 0.0, -9.81),
            law: Law::HertzMindlin,
            materials: vec![
                Material::new(m.young, m.poisson, m.density).expect("validated material"),
            ],
            friction: m.friction,
            wall_friction: m.wall_friction,
            pair_friction: vec![],
            damping_ratio,
            background_damping,
            skin: self.skin(),
            solver: SolverOptions {
                angle_tolerance: self.engine.contact_angle_tolerance,
                ..SolverOptions::dem()
            },
            max_overlap_ratio: self.engine.max_overlap_ratio,
            reorder_every: self.engine.reorder_every,
        }
    }

    /// Engine settings of the deposition stage.
    pub fn deposit_engine(&self) -> EngineConfig {
        let d = &self.deposit;
        self.engine_config(d.dt, d.damping_ratio, d.background_damping)
    }

    /// Engine settings of the scenario stage.
    pub fn drive_engine(&self) -> EngineConfig {
        let d = &self.drive;
        self.engine_config(d.dt, d.damping_ratio, d.background_damping)
    }

    /// Steps of the scenario stage.
    pub fn drive_steps(&self) -> u64 {
        (self.drive.duration / self.drive.dt).round() as u64
    }

    /// Tracked domain? (explicit, else the scenario's default.)
    pub fn tracked(&self) -> bool {
        self.domain
            .tracked
            .unwrap_or(self.scenario() == Scenario::Cavity)
    }

    /// Mean grain volume of the gradation (m³).
    pub fn mean_grain_volume(&self) -> f64 {
        let g = &self.gradation;
        let total: f64 = g.fraction.iter().sum();
        let mean_a3: f64 = g
            .semi_axis
            .iter()
            .zip(&g.fraction)
            .map(|(a, f)| a.powi(3) * f / total)
            .sum();
        4.0 / 3.0 * std::f64::consts::PI * mean_a3 * g.ratio_b * g.ratio_c
    }

    /// Expected depth of the deposited bed (m), at a solid fraction of 0.6 (loose ellipsoids):
    /// used by `check` before a bed exists.
    pub fn expected_bed_depth(&self) -> f64 {
        let [wx, wy] = self.container.width;
        self.bed.count as f64 * self.mean_grain_volume() / (0.6 * wx * wy)
    }

    /// Validates every value; the message names the key path, the value and what is allowed.
    pub fn validate(&self) -> anyhow::Result<()> {
        let positive = |key: &str, v: f64, unit: &str| -> anyhow::Result<()> {
            if !(v > 0.0 && v.is_finite()) {
                bail!("{key} = {v}{unit}: must be finite and > 0");
            }
            Ok(())
        };
        let non_negative = |key: &str, v: f64, unit: &str| -> anyhow::Result<()> {
            if !(v >= 0.0 && v.is_finite()) {
                bail!("{key} = {v}{unit}: must be finite and ≥ 0");
            }
            Ok(())
        };
        let m = &self.material;
        Material::new(m.young, m.poisson, m.density)
            .map_err(|e| anyhow::anyhow!("material.{e}"))?;
        non_negative("material.friction", m.friction, "")?;
        non_negative("material.wall_friction", m.wall_friction, "")?;
        self.gradation()
            .validate()
            .map_err(|e| anyhow::anyhow!("{e}"))?;
        for (k, w) in self.container.width.iter().enumerate() {
            positive(&format!("container.width[{k}]"), *w, " m")?;
        }
        positive("container.height", self.container.height, " m")?;
        if self.bed.count == 0 {
            bail!("bed.count = 0: at least one grain is needed");
        }
        if !(0.0..=1.0).contains(&self.bed.jitter) {
            bail!("bed.jitter = {}: must lie in [0, 1]", self.bed.jitter);
        }
        non_negative("bed.start_speed", self.bed.start_speed, " m/s")?;
        let amax = self.gradation().max_semi_axis();
        let spacing = 2.1 * amax;
        let (lo, hi) = self.container();
        let dims = ((hi - lo) / spacing).floor();
        let capacity = (dims.x * dims.y * dims.z) as usize;
        if self.bed.count > capacity {
            bail!(
                "bed.count = {}: the container ({} × {} × {} m) holds at most {capacity} grains on the generation lattice (spacing {spacing:e} m = 2.1 × the largest semi-axis); widen container.width, raise container.height or lower bed.count",
                self.bed.count,
                self.container.width[0],
                self.container.width[1],
                self.container.height
            );
        }
        for (name, dt, zeta, alpha) in [
            (
                "deposit",
                self.deposit.dt,
                self.deposit.damping_ratio,
                self.deposit.background_damping,
            ),
            (
                "drive",
                self.drive.dt,
                self.drive.damping_ratio,
                self.drive.background_damping,
            ),
        ] {
            positive(&format!("{name}.dt"), dt, " s")?;
            if !(0.0..1.0).contains(&zeta) {
                bail!("{name}.damping_ratio = {zeta}: must lie in [0, 1)");
            }
            if !(alpha >= 0.0 && alpha * dt <= 2.0 + 1e-12) {
                bail!(
                    "{name}.background_damping = {alpha} 1/s: must lie in [0, 2/dt] = [0, {}] (2/dt removes all velocity memory)",
                    2.0 / dt
                );
            }
        }
        positive("deposit.max_time", self.deposit.max_time, " s")?;
        let sd = self.deposit.spin_damping;
        if !(sd >= 0.0 && sd * self.deposit.dt <= 2.0) {
            bail!(
                "deposit.spin_damping = {sd} 1/s: must lie in [0, 2/dt] = [0, {}]",
                2.0 / self.deposit.dt
            );
        }
        positive("deposit.max_kinetic", self.deposit.max_kinetic, " J")?;
        positive("deposit.unbalanced", self.deposit.unbalanced, "")?;
        positive("drive.duration", self.drive.duration, " s")?;
        match (&self.pile, &self.cavity) {
            (Some(_), Some(_)) => bail!("[pile] and [cavity]: give exactly one scenario, not both"),
            (None, None) => bail!("no scenario: give a [pile] or a [cavity] table"),
            (Some(p), None) => {
                positive("pile.radius", p.radius, " m")?;
                positive("pile.half_length", p.half_length, " m")?;
                positive("pile.speed", p.speed, " m/s")?;
                non_negative("pile.gap", p.gap, " m")?;
                if p.half_length < p.radius {
                    bail!(
                        "pile.half_length = {} m: must be ≥ pile.radius = {} m (a prolate pile, long axis vertical)",
                        p.half_length,
                        p.radius
                    );
                }
                for (k, w) in self.container.width.iter().enumerate() {
                    if 2.0 * p.radius >= *w {
                        bail!(
                            "pile.radius = {} m: the pile is as wide as container.width[{k}] = {w} m",
                            p.radius
                        );
                    }
                }
            }
            (None, Some(c)) => {
                positive("cavity.depth", c.depth, " m")?;
                positive("cavity.radius", c.radius, " m")?;
                positive("cavity.speed", c.speed, " m/s")?;
                let depth = self.expected_bed_depth();
                if c.depth >= depth {
                    bail!(
                        "cavity.depth = {} m: the cluster centre would lie below the floor of a bed about {depth:.4} m deep",
                        c.depth
                    );
                }
            }
        }
        let d = &self.domain;
        for k in 0..3 {
            positive(&format!("domain.size[{k}]"), d.size[k], " m")?;
            if d.rves[k] == 0 {
                bail!("domain.rves[{k}] = 0: every RVE count must be at least 1");
            }
        }
        non_negative("domain.top_below_surface", d.top_below_surface, " m")?;
        self.domain_switches().resolve("domain")?;
        for k in 0..2 {
            if d.size[k] > self.container.width[k] {
                bail!(
                    "domain.size[{k}] = {} m: the domain is wider than container.width[{k}] = {} m",
                    d.size[k],
                    self.container.width[k]
                );
            }
        }
        let depth = self.expected_bed_depth();
        let bottom = match self.scenario() {
            Scenario::Pile => d.top_below_surface + d.size[2],
            Scenario::Cavity => self.cavity.as_ref().map_or(0.0, |c| c.depth) + 0.5 * d.size[2],
        };
        if bottom >= depth {
            bail!(
                "domain.size[2] = {} m: the domain reaches {bottom:.4} m below the surface, through the floor of a bed about {depth:.4} m deep (bed.count = {})",
                d.size[2],
                self.bed.count
            );
        }
        let o = &self.output;
        if o.sample_every == 0 {
            bail!("output.sample_every = 0: must be ≥ 1 step");
        }
        if !o.checkpoint_every.is_multiple_of(o.sample_every) {
            bail!(
                "output.checkpoint_every = {}: must be a multiple of output.sample_every = {}",
                o.checkpoint_every,
                o.sample_every
            );
        }
        if o.log_every == 0 {
            bail!("output.log_every = 0: must be ≥ 1 step");
        }
        positive("engine.skin_ratio", self.engine.skin_ratio, "")?;
        let tol = self.engine.contact_angle_tolerance;
        if !(tol > 0.0 && tol <= 1e-2) {
            bail!(
                "engine.contact_angle_tolerance = {tol:e} rad: must lie in (0, 1e-2] rad (the range of the accuracy study, docs/accuracy.md)"
            );
        }
        if !(self.engine.max_overlap_ratio > 0.0 && self.engine.max_overlap_ratio <= 1.0) {
            bail!(
                "engine.max_overlap_ratio = {}: must lie in (0, 1]",
                self.engine.max_overlap_ratio
            );
        }
        Ok(())
    }

    /// The domain's switches by name.
    pub fn domain_switches(&self) -> Switches<'_> {
        let d = &self.domain;
        Switches {
            faces: &d.faces,
            xi: &d.xi,
            centre: &d.centre,
            a_xi: &d.a_xi,
            contacts: &d.contacts,
            boundary_contacts: d.boundary_contacts,
        }
    }

    /// Pile axis position (the container axis).
    pub fn pile_axis(&self) -> DVec2 {
        DVec2::ZERO
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn preset(name: &str) -> String {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("../../configs")
            .join(name);
        std::fs::read_to_string(path).unwrap()
    }

    fn err(text: &str, overrides: &[&str]) -> String {
        let o: Vec<String> = overrides.iter().map(|s| s.to_string()).collect();
        format!("{:#}", Config::parse(text, &o).unwrap_err())
    }

    #[test]
    fn presets_parse_and_round_trip() {
        for name in [
            "pile.toml",
            "pile-quick.toml",
            "cavity.toml",
            "cavity-quick.toml",
        ] {
            let c = Config::parse(&preset(name), &[]).unwrap_or_else(|e| panic!("{name}: {e:#}"));
            let again = Config::parse(&c.to_toml(), &[]).unwrap();
            assert_eq!(c, again, "{name}");
        }
    }

    #[test]
    fn unknown_key_is_named_with_its_path() {
        let text = preset("pile-quick.toml").replace("poisson", "poison");
        let e = err(&text, &[]);
        assert!(e.contains("material") && e.contains("poison"), "{e}");
    }

    #[test]
    fn wrong_type_is_named_with_its_path() {
        let e = err(&preset("pile-quick.toml"), &["material.young=\"stiff\""]);
        assert!(e.contains("material.young"), "{e}");
    }

    #[test]
    fn negative_size_is_named() {
        let e = err(
            &preset("pile-quick.toml"),
            &["container.width=[-0.03, 0.03]"],
        );
        assert!(e.contains("container.width[0] = -0.03"), "{e}");
    }

    #[test]
    fn too_many_grains_is_named() {
        let e = err(&preset("pile-quick.toml"), &["bed.count=1000000"]);
        assert!(
            e.contains("bed.count = 1000000") && e.contains("holds at most"),
            "{e}"
        );
    }

    #[test]
    fn domain_outside_the_container_is_named() {
        let e = err(
            &preset("pile-quick.toml"),
            &["domain.size=[0.5, 0.02, 0.03]"],
        );
        assert!(e.contains("domain.size[0] = 0.5"), "{e}");
        let e = err(
            &preset("pile-quick.toml"),
            &["domain.size=[0.02, 0.02, 0.5]"],
        );
        assert!(
            e.contains("domain.size[2] = 0.5") && e.contains("floor"),
            "{e}"
        );
    }

    #[test]
    fn contact_tolerance_outside_the_studied_range_is_named() {
        for bad in ["0", "-1e-6", "0.5", "nan"] {
            let e = err(
                &preset("pile-quick.toml"),
                &[&format!("engine.contact_angle_tolerance={bad}")],
            );
            assert!(
                e.contains("engine.contact_angle_tolerance") && e.contains("(0, 1e-2] rad"),
                "{bad}: {e}"
            );
        }
        // The default is the DEM one; the kernel's own tolerance can be asked for.
        let c = Config::parse(&preset("pile-quick.toml"), &[]).unwrap();
        assert_eq!(c.drive_engine().solver.angle_tolerance, 1e-6);
        let c = Config::parse(
            &preset("pile-quick.toml"),
            &["engine.contact_angle_tolerance=1e-10".into()],
        )
        .unwrap();
        assert_eq!(c.drive_engine().solver.angle_tolerance, 1e-10);
        assert_eq!(c.deposit_engine().solver.angle_tolerance, 1e-10);
    }

    #[test]
    fn bad_switch_lists_the_allowed_values() {
        let e = err(&preset("cavity-quick.toml"), &["domain.faces=sideways"]);
        assert!(
            e.contains("domain.faces = \"sideways\"") && e.contains("neighbours"),
            "{e}"
        );
    }

    #[test]
    fn overrides_reach_nested_keys_and_both_scenarios_are_refused() {
        let c = Config::parse(&preset("pile-quick.toml"), &["pile.speed=0.5".into()]).unwrap();
        assert_eq!(c.pile.unwrap().speed, 0.5);
        let e = err(
            &preset("pile-quick.toml"),
            &["cavity.depth=0.01", "cavity.radius=0.005", "cavity.speed=1"],
        );
        assert!(e.contains("exactly one"), "{e}");
        let e = err(&preset("pile-quick.toml"), &["pile.speed"]);
        assert!(e.contains("key.path=value"), "{e}");
    }
}
