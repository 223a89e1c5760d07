//! `micromorph contact` end to end: closed-form answers, per-case errors, bad files.

use std::path::PathBuf;
use std::process::Command;

use serde_json::{Value, json};

fn run(input: &Value) -> (bool, Value) {
    // Removed when it goes out of scope, after the output is read.
    let dir = tempfile::tempdir().unwrap();
    let (inp, out) = (dir.path().join("in.json"), dir.path().join("out.json"));
    std::fs::write(&inp, input.to_string()).unwrap();
    let status = Command::new(env!("CARGO_BIN_EXE_micromorph"))
        .args(["contact", "--cases"])
        .arg(&inp)
        .arg("--out")
        .arg(&out)
        .status()
        .unwrap();
    let v = std::fs::read_to_string(&out)
        .map(|s| serde_json::from_str(&s).unwrap())
        .unwrap_or(Value::Null);
    (status.success(), v)
}

fn body(c: [f64; 3], a: [f64; 3], q: [f64; 4]) -> Value {
    json!({"center": c, "semi_axes": a, "quat_wxyz": q})
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap()
}

#[test]
fn answers_match_closed_forms_and_errors_name_the_field() {
    let id = [1.0, 0.0, 0.0, 0.0];
    let input = json!({
        "note": "other top-level keys are ignored",
        "cases": [
            {"id": "spheres", "kind": "ellipsoid_ellipsoid",
             "body1": body([0.0, 0.0, 0.0], [1e-3, 1e-3, 1e-3], id),
             "body2": body([0.0, 1.99e-3, 0.0], [1e-3, 1e-3, 1e-3], id)},
            // Aligned grains along z, quaternion off unit by round-off: gap of 5 µm along z.
            {"id": "gap", "kind": "ellipsoid_ellipsoid",
             "body1": body([0.0, 0.0, 0.0], [2e-3, 1.6e-3, 1.2e-3], [1.0 + 1e-12, 0.0, 0.0, 0.0]),
             "body2": body([0.0, 0.0, 2.405e-3], [2e-3, 1.6e-3, 1.2e-3], id)},
            // Ellipsoid with long axis along z after a 90° turn about y, on a tilted wall.
            {"id": "plane", "kind": "ellipsoid_plane",
             "body1": body([0.0, 0.0, 1.9e-3], [2e-3, 1.6e-3, 1.2e-3],
                           [std::f64::consts::FRAC_1_SQRT_2, 0.0, std::f64::consts::FRAC_1_SQRT_2, 0.0]),
             "plane": {"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 2.0]}},
            {"id": "bad-axis", "kind": "ellipsoid_ellipsoid",
             "body1": body([0.0; 3], [1e-3, -1e-3, 1e-3], id), "body2": body([0.0; 3], [1e-3; 3], id)},
            {"id": "bad-quat", "kind": "ellipsoid_plane",
             "body1": body([0.0; 3], [1e-3; 3], [0.0; 4]),
             "plane": {"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 1.0]}},
            {"id": "bad-normal", "kind": "ellipsoid_plane",
             "body1": body([0.0; 3], [1e-3; 3], id),
             "plane": {"point": [0.0, 0.0, 0.0], "normal": [0.0, 0.0, 0.0]}},
            {"id": "missing", "kind": "ellipsoid_ellipsoid", "body1": body([0.0; 3], [1e-3; 3], id)},
            {"id": "bad-kind", "kind": "box", "body1": body([0.0; 3], [1e-3; 3], id)},
        ]
    });
    let (ok, out) = run(&input);
    assert!(ok);
    let r = out["results"].as_array().unwrap();
    assert_eq!(r.len(), 8);
    assert_eq!(r[0]["id"], "spheres");
    assert_eq!(r[0]["overlap"], true);
    assert!((f(&r[0]["depth"]) - 1e-5).abs() < 1e-17);
    assert!((f(&r[0]["normal"][1]) - 1.0).abs() < 1e-15);
    assert!((f(&r[0]["point"][1]) - 0.995e-3).abs() < 1e-17);
    assert_eq!(r[0]["status"], "closed_form");
    // Exact gap, resolved (not just rejected): −5 µm along +z.
    assert_eq!(r[1]["overlap"], false);
    assert!(
        (f(&r[1]["depth"]) + 5e-6).abs() < 1e-15,
        "{}",
        r[1]["depth"]
    );
    assert!((f(&r[1]["normal"][2]) - 1.0).abs() < 1e-12);
    assert_eq!(r[1]["status"], "converged");
    // Long axis 2 mm vertical, centre 1.9 mm above the floor: 0.1 mm deep, normal into the wall.
    assert!((f(&r[2]["depth"]) - 1e-4).abs() < 1e-15);
    assert!((f(&r[2]["normal"][2]) + 1.0).abs() < 1e-15);
    assert!((f(&r[2]["point"][2]) + 0.5e-4).abs() < 1e-15);
    for (i, field) in [
        (3, "body1.semi_axes[1]"),
        (4, "quat_wxyz"),
        (5, "normal"),
        (6, "body2"),
        (7, "kind"),
    ] {
        let msg = r[i]["error"]
            .as_str()
            .unwrap_or_else(|| panic!("case {i} has no error: {}", r[i]));
        assert!(msg.contains(field), "case {i}: {msg}");
        assert!(r[i].get("depth").is_none());
    }
}

#[test]
fn unreadable_input_fails_the_command() {
    let missing = PathBuf::from("/nonexistent/cases.json");
    let status = Command::new(env!("CARGO_BIN_EXE_micromorph"))
        .args(["contact", "--cases"])
        .arg(&missing)
        .args(["--out", "/tmp/never-written.json"])
        // The message, never a backtrace, whatever the user's environment asks of anyhow.
        .env("RUST_BACKTRACE", "1")
        .output()
        .unwrap();
    assert_eq!(status.status.code(), Some(1));
    let stderr = String::from_utf8_lossy(&status.stderr);
    assert!(stderr.contains("cannot read cases file"), "{stderr}");
    assert!(!stderr.contains("backtrace"), "{stderr}");
    // Not JSON, and JSON without "cases": also whole-command errors.
    let (ok, _) = run(&json!({"no_cases": []}));
    assert!(!ok);
}

#[test]
fn shipped_example_runs() {
    let example = concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../examples/contact-cases.json"
    );
    let input: Value = serde_json::from_str(&std::fs::read_to_string(example).unwrap()).unwrap();
    let (ok, out) = run(&input);
    assert!(ok);
    let r = out["results"].as_array().unwrap();
    assert_eq!(r.len(), input["cases"].as_array().unwrap().len());
    assert!(
        r.last().unwrap()["error"]
            .as_str()
            .unwrap()
            .contains("semi_axes[1]")
    );
    assert!(
        r[..r.len() - 1]
            .iter()
            .all(|c| c["depth"].as_f64().unwrap().is_finite())
    );
}
