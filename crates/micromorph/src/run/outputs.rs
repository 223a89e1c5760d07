//! The open output files of the scenario stage: stress.csv, energy.csv, the scenario log and the
//! ParaView collections; reopened and truncated to the checkpoint when a run resumes.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use anyhow::Context;
use micromorph_dem::{
    ENERGY_CSV_HEADER, Simulation,
    vtk::{Pvd, contacts_vtu, particles_vtu},
};
use micromorph_homogenize::{DomainSpec, Sample, csv_header, csv_row};

use crate::config::Scenario;

/// Open output files of the scenario stage.
pub(super) struct Outputs {
    pub(super) dir: PathBuf,
    pub(super) stress: BufWriter<File>,
    pub(super) energy: BufWriter<File>,
    pub(super) log: BufWriter<File>,
    pub(super) particles: Pvd,
    pub(super) contacts: Pvd,
}

fn scenario_log_name(s: Scenario) -> &'static str {
    match s {
        Scenario::Pile => "pile.csv",
        Scenario::Cavity => "cavity.csv",
    }
}

fn scenario_log_header(s: Scenario) -> &'static str {
    match s {
        Scenario::Pile => "time,tip_height,tip_depth,force_x,force_y,force_z,contacts_on_pile",
        Scenario::Cavity => "time,mass_centre_z,cluster_mass_centre_z,contacts,kinetic",
    }
}

/// Keeps the header and the rows with time ≤ `until` (s) of a CSV file (a resumed run drops
/// what the interrupted run wrote after its checkpoint).
fn truncate_csv(path: &Path, until: f64) -> anyhow::Result<()> {
    let text =
        std::fs::read_to_string(path).with_context(|| format!("cannot read {}", path.display()))?;
    let mut out = String::new();
    for (i, line) in text.lines().enumerate() {
        let t: f64 = line
            .split(',')
            .next()
            .and_then(|x| x.parse().ok())
            .unwrap_or(f64::NEG_INFINITY);
        if i == 0 || t <= until {
            out.push_str(line);
            out.push('\n');
        }
    }
    std::fs::write(path, out)?;
    Ok(())
}

impl Outputs {
    pub(super) fn create(
        dir: &Path,
        scenario: Scenario,
        domain: &DomainSpec,
    ) -> anyhow::Result<Self> {
        let open = |name: &str, header: &str| -> anyhow::Result<BufWriter<File>> {
            let path = dir.join(name);
            let mut f = BufWriter::new(
                File::create(&path).with_context(|| format!("cannot create {}", path.display()))?,
            );
            writeln!(f, "{header}")?;
            Ok(f)
        };
        Ok(Outputs {
            dir: dir.to_path_buf(),
            stress: open("stress.csv", &csv_header(std::slice::from_ref(domain)))?,
            energy: open("energy.csv", ENERGY_CSV_HEADER)?,
            log: open(scenario_log_name(scenario), scenario_log_header(scenario))?,
            particles: Pvd::new(&dir.join("particles.pvd")),
            contacts: Pvd::new(&dir.join("contacts.pvd")),
        })
    }

    pub(super) fn reopen(
        dir: &Path,
        scenario: Scenario,
        until_stress: f64,
        until_energy: f64,
        particles: Vec<(f64, String)>,
        contacts: Vec<(f64, String)>,
    ) -> anyhow::Result<Self> {
        let append = |name: &str, until: f64| -> anyhow::Result<BufWriter<File>> {
            let path = dir.join(name);
            truncate_csv(&path, until)?;
            Ok(BufWriter::new(
                File::options()
                    .append(true)
                    .open(&path)
                    .with_context(|| format!("cannot open {}", path.display()))?,
            ))
        };
        Ok(Outputs {
            dir: dir.to_path_buf(),
            stress: append("stress.csv", until_stress)?,
            energy: append("energy.csv", until_energy)?,
            log: append(scenario_log_name(scenario), until_energy)?,
            particles: Pvd::with_entries(&dir.join("particles.pvd"), particles),
            contacts: Pvd::with_entries(&dir.join("contacts.pvd"), contacts),
        })
    }

    pub(super) fn samples(&mut self, samples: &[Sample]) -> anyhow::Result<()> {
        for s in samples {
            writeln!(self.stress, "{}", csv_row(s))?;
        }
        Ok(())
    }

    pub(super) fn snapshot(&mut self, sim: &Simulation, index: usize) -> anyhow::Result<()> {
        self.particles
            .add(sim.time, "particles", index, &particles_vtu(sim))?;
        self.contacts
            .add(sim.time, "contacts", index, &contacts_vtu(sim))?;
        Ok(())
    }

    pub(super) fn flush(&mut self) -> anyhow::Result<()> {
        self.stress.flush()?;
        self.energy.flush()?;
        self.log.flush()?;
        Ok(())
    }
}
