//! `micromorph homogenize` end to end on a lattice with a closed-form answer.

use std::path::Path;
use std::process::Command;

use serde_json::{Value, json};

const R: f64 = 1e-3;
const F: f64 = 2.0;

/// A scratch directory, removed with its files when the test ends.
fn dir(tag: &str) -> tempfile::TempDir {
    tempfile::Builder::new()
        .prefix(&format!("mm-homog-{tag}-"))
        .tempdir()
        .unwrap()
}

/// A 6³ simple cubic lattice of spheres (spacing 2R), force F on every contact.
fn snapshot(time: f64) -> Value {
    let n = 6;
    let id = |i: usize, j: usize, k: usize| i + n * (j + n * k);
    let mut particles = Vec::new();
    let mut contacts = Vec::new();
    for k in 0..n {
        for j in 0..n {
            for i in 0..n {
                let x = [i as f64 * 2.0 * R, j as f64 * 2.0 * R, k as f64 * 2.0 * R];
                particles.push(json!({"id": id(i, j, k), "position": x, "mass": 1e-5}));
                for (axis, nb) in [(0, (i + 1, j, k)), (1, (i, j + 1, k)), (2, (i, j, k + 1))] {
                    if nb.0 < n && nb.1 < n && nb.2 < n {
                        let mut pt = x;
                        pt[axis] += R;
                        let mut f = [0.0; 3];
                        f[axis] = -F;
                        contacts.push(
                            json!({"p": id(i, j, k), "q": id(nb.0, nb.1, nb.2), "point": pt,
                                             "point_p": pt, "point_q": pt, "force": f}),
                        );
                    }
                }
            }
        }
    }
    json!({"time": time, "gravity": [0.0, 0.0, -9.81], "particles": particles, "contacts": contacts})
}

fn run(d: &Path, snaps: &Value, domain: &str) -> (std::process::Output, Value) {
    std::fs::write(d.join("snap.json"), snaps.to_string()).unwrap();
    std::fs::write(d.join("domain.toml"), domain).unwrap();
    let out = Command::new(env!("CARGO_BIN_EXE_micromorph"))
        .arg("homogenize")
        .arg("--snapshot")
        .arg(d.join("snap.json"))
        .arg("--domain")
        .arg(d.join("domain.toml"))
        .arg("--out")
        .arg(d.join("out.json"))
        .arg("--csv")
        .arg(d.join("stress.csv"))
        .output()
        .unwrap();
    let v = std::fs::read_to_string(d.join("out.json"))
        .ok()
        .map(|s| serde_json::from_str(&s).unwrap())
        .unwrap_or(Value::Null);
    (out, v)
}

const DOMAIN: &str = r#"
[[domain]]
name = "box"
min = [0.0025, 0.0025, 0.0025]
max = [0.0085, 0.0085, 0.0085]
rves = [1, 3, 1]
xi = "box-centre"
"#;

#[test]
fn a_static_lattice_gives_the_closed_form_and_the_documented_availability() {
    let scratch = dir("ok");
    let d = scratch.path();
    let snaps = json!([snapshot(0.0), snapshot(1e-3), snapshot(2e-3)]);
    let (out, v) = run(d, &snaps, DOMAIN);
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let samples = v["samples"].as_array().unwrap();
    assert_eq!(samples.len(), 3);
    let sp = -F / (4.0 * R * R);
    for (i, s) in samples.iter().enumerate() {
        let dom = &s["domains"][0];
        assert_eq!(dom["name"], "box");
        let m = &dom["measures"];
        assert!((m["s"]["mean"].as_f64().unwrap() - sp).abs() < 1e-9 * sp.abs());
        // F1 with 1 × 3 × 1 RVEs: σ = diag(σ', σ'/3, σ').
        let t: Vec<f64> = m["sigma_no_inertia"]["tensor"]
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_f64().unwrap())
            .collect();
        assert!((t[0] - sp).abs() < 1e-9 * sp.abs() && (t[4] - sp / 3.0).abs() < 1e-9 * sp.abs());
        assert_eq!(m["m"]["tensor"].as_array().unwrap().len(), 27);
        let has_sigma = m.get("sigma").is_some();
        assert_eq!(has_sigma, i == 1, "sample {i}");
        if i != 1 {
            assert!(
                dom["unavailable"]["sigma"]
                    .as_str()
                    .unwrap()
                    .contains("central difference")
            );
        } else {
            // Static: a^ξ = 0, σ = σ without inertia.
            assert_eq!(m["sigma"]["mean"], m["sigma_no_inertia"]["mean"]);
        }
    }
    let csv = std::fs::read_to_string(d.join("stress.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert_eq!(lines.len(), 4);
    let header: Vec<&str> = lines[0].split(',').collect();
    assert!(
        header.contains(&"box.s.mean")
            && header.contains(&"box.m.txyz")
            && header.contains(&"box.contacts")
    );
    for row in &lines[1..] {
        assert_eq!(row.split(',').count(), header.len());
    }
    let col = header.iter().position(|h| *h == "box.sigma.mean").unwrap();
    assert_eq!(lines[1].split(',').nth(col), Some(""));
    assert!(!lines[2].split(',').nth(col).unwrap().is_empty());
}

#[test]
fn bad_domain_files_and_snapshots_name_the_key() {
    let scratch = dir("bad");
    let d = scratch.path();
    let snaps = json!(snapshot(0.0));
    for (domain, expect) in [
        (format!("{DOMAIN}\nfaec = \"all\"\n"), "faec"),
        (
            DOMAIN.replace("box-centre", "centroid"),
            "allowed: particle-mean, box-centre, mass-centroid",
        ),
        (
            DOMAIN.replace("rves = [1, 3, 1]", "rves = [1, 0, 1]"),
            "rves[1]",
        ),
        (
            DOMAIN.replace("max = [0.0085", "max = [0.0015"),
            "max > min",
        ),
    ] {
        let (out, _) = run(d, &snaps, &domain);
        assert!(!out.status.success());
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(expect), "expected {expect:?} in: {err}");
    }
    let mut bad = snapshot(0.0);
    bad["contacts"][0]["q"] = json!(123_456);
    let (out, _) = run(d, &bad, DOMAIN);
    assert!(String::from_utf8_lossy(&out.stderr).contains("123456"));
    let mut bad = snapshot(0.0);
    bad["particles"][0]["positon"] = json!([0.0, 0.0, 0.0]);
    let (out, _) = run(d, &bad, DOMAIN);
    assert!(String::from_utf8_lossy(&out.stderr).contains("positon"));
}
