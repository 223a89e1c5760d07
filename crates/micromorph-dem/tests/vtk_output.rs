//! The ParaView output read back by a real reader: Python's `vtk` package (installed by
//! `.ci/run`). Without it the test is skipped with a message, unless
//! `MICROMORPH_REQUIRE_VTK=1` (CI sets it), when a missing reader is a failure.

use std::process::Command;

use glam::{DQuat, DVec3};
use micromorph_contact::{Law, Material};
use micromorph_dem::{EngineConfig, Grains, Simulation, Wall, vtk};
use micromorph_geometry::{Plane, SolverOptions};
use micromorph_integrator::{BodyFlags, RigidBody};

#[test]
fn vtu_files_read_back_with_the_right_counts_and_tensors() {
    let have_vtk = Command::new("python3")
        .args(["-c", "import vtk"])
        .status()
        .is_ok_and(|s| s.success());
    if !have_vtk {
        assert!(
            std::env::var("MICROMORPH_REQUIRE_VTK").is_err(),
            "MICROMORPH_REQUIRE_VTK is set but `python3 -c 'import vtk'` fails: install it (pip install vtk)"
        );
        eprintln!("skipped: Python's vtk package is not installed (pip install vtk)");
        return;
    }
    let config = EngineConfig {
        dt: 1e-6,
        gravity: DVec3::new(0.0, 0.0, -9.81),
        law: Law::HertzMindlin,
        materials: vec![Material::new(1e8, 0.25, 2650.0).unwrap()],
        friction: 0.5,
        wall_friction: 0.5,
        pair_friction: vec![],
        damping_ratio: 0.3,
        background_damping: 0.0,
        skin: 1e-4,
        solver: SolverOptions::default(),
        max_overlap_ratio: 0.3,
        reorder_every: 0,
    };
    let mut grains = Grains::default();
    let axes = DVec3::new(2e-3, 1.6e-3, 1.2e-3);
    let q = DQuat::from_rotation_z(0.7) * DQuat::from_rotation_x(0.3);
    for k in 0..3 {
        let x = DVec3::new(k as f64 * 3.9e-3, 0.0, 1.35e-3);
        grains.push(
            k,
            axes,
            0,
            RigidBody::new(x, q, 2e-5, DVec3::ONE * 1e-11, BodyFlags::default()),
        );
    }
    let floor = Wall {
        plane: Plane::new(DVec3::ZERO, DVec3::Z).unwrap(),
        material: 0,
    };
    let mut sim = Simulation::new(config, grains, vec![floor], vec![], 0).unwrap();
    // Step until the grains rest on the floor (contacts exist at the snapshot).
    for _ in 0..20_000 {
        sim.step().unwrap();
        if sim.step > 4000 && sim.contacts().len() >= 3 {
            break;
        }
    }
    assert!(!sim.contacts().is_empty());
    // Removed with its files when the test ends.
    let scratch = tempfile::tempdir().unwrap();
    let dir = scratch.path();
    let mut pvd = vtk::Pvd::new(&dir.join("particles.pvd"));
    let particles = pvd
        .add(sim.time, "particles", 0, &vtk::particles_vtu(&sim))
        .unwrap();
    let contacts = dir.join("contacts.vtu");
    std::fs::write(&contacts, vtk::contacts_vtu(&sim)).unwrap();
    // The expected shape tensor of grain 1, row-major R·diag(a, b, c).
    let r = glam::DMat3::from_quat(sim.grains().body[1].orientation);
    let m = glam::DMat3::from_cols(r.x_axis * axes.x, r.y_axis * axes.y, r.z_axis * axes.z);
    let want: Vec<String> = m
        .transpose()
        .to_cols_array()
        .iter()
        .map(|x| format!("{x:.17e}"))
        .collect();
    let script = format!(
        r#"
import vtk, sys
def read(path):
    r = vtk.vtkXMLUnstructuredGridReader(); r.SetFileName(path); r.Update(); return r.GetOutput()
g = read(r"{p}")
assert g.GetNumberOfPoints() == 3, g.GetNumberOfPoints()
t = g.GetPointData().GetArray("shape")
assert t.GetNumberOfComponents() == 9
want = [{want}]
got = [t.GetComponent(1, k) for k in range(9)]
assert all(abs(a - b) <= 1e-15 for a, b in zip(got, want)), (got, want)
assert g.GetPointData().GetArray("id").GetValue(2) == 2
c = read(r"{c}")
assert c.GetNumberOfCells() == {nc}, c.GetNumberOfCells()
assert c.GetCellData().GetArray("force").GetNumberOfTuples() == {nc}
p = vtk.vtkXMLGenericDataObjectReader()
print("ok", g.GetNumberOfPoints(), c.GetNumberOfCells())
"#,
        p = particles.display(),
        c = contacts.display(),
        want = want.join(", "),
        nc = sim.contacts().len()
    );
    let out = Command::new("python3")
        .arg("-c")
        .arg(&script)
        .output()
        .unwrap();
    assert!(
        out.status.success(),
        "vtk reader: {}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    let pvd_text = std::fs::read_to_string(dir.join("particles.pvd")).unwrap();
    assert!(pvd_text.contains("snapshots/particles_000000.vtu"));
}
