//! `micromorph contact`: batch contact geometry from JSON.
//!
//! Input: `{"cases": [{"id": str, "kind": "ellipsoid_ellipsoid" | "ellipsoid_plane",
//! "body1": {"center": [3], "semi_axes": [3], "quat_wxyz": [4]}, "body2": {...} |
//! "plane": {"point": [3], "normal": [3]}}]}`. Other top-level keys are ignored. Semi-axes (m) lie
//! along body x, y, z; the quaternion rotates body to world and is normalised; a plane's normal
//! points into the free side (the solid is `(x − point)·normal ≤ 0`).
//!
//! Output: `{"results": [{"id", "overlap": bool, "depth": m (signed, > 0 overlap), "normal": [3]
//! (from body 1 to body 2, into the wall for planes), "point": [3] (midpoint of the surface
//! points), "iterations": int, "status": str, "effective_radius": m}]}` in input order. Gaps are
//! resolved exactly (no early rejection). A case with a bad field gets `{"id", "error": msg}`
//! naming the field; the others are still answered. Only an unreadable or unparsable file is an
//! error of the whole command.

use std::path::Path;

use anyhow::Context;
use glam::{DQuat, DVec3};
use micromorph_geometry::{
    ContactGeometry, Ellipsoid, Plane, SolverOptions, ellipsoid_ellipsoid, ellipsoid_plane,
};
use serde_json::{Map, Value, json};

/// Counts for the summary line.
pub struct Summary {
    /// Cases read.
    pub total: usize,
    /// Cases answered with an error entry.
    pub errors: usize,
}

/// Reads `cases`, writes `out`.
pub fn run(cases: &Path, out: &Path) -> anyhow::Result<Summary> {
    let text = std::fs::read_to_string(cases)
        .with_context(|| format!("cannot read cases file {}", cases.display()))?;
    let input: Value = serde_json::from_str(&text)
        .with_context(|| format!("{} is not valid JSON", cases.display()))?;
    let list = input
        .get("cases")
        .and_then(Value::as_array)
        .with_context(|| {
            format!(
                "{}: top-level key \"cases\" (an array) is missing",
                cases.display()
            )
        })?;
    let mut errors = 0;
    let results: Vec<Value> = list
        .iter()
        .enumerate()
        .map(|(i, case)| match answer(case) {
            Ok(v) => v,
            Err(msg) => {
                errors += 1;
                json!({ "id": case_id(case, i), "error": msg })
            }
        })
        .collect();
    let doc = json!({ "results": results });
    std::fs::write(out, serde_json::to_string_pretty(&doc)? + "\n")
        .with_context(|| format!("cannot write {}", out.display()))?;
    Ok(Summary {
        total: list.len(),
        errors,
    })
}

fn case_id(case: &Value, index: usize) -> Value {
    match case.get("id") {
        Some(Value::String(s)) => Value::String(s.clone()),
        Some(other) => other.clone(),
        None => Value::String(format!("#{index}")),
    }
}

fn answer(case: &Value) -> Result<Value, String> {
    let obj = case.as_object().ok_or("case is not an object")?;
    let id = match obj.get("id") {
        Some(Value::String(s)) => s.clone(),
        Some(v) => return Err(format!("id: expected a string, got {v}")),
        None => return Err("id: missing".into()),
    };
    let kind = obj
        .get("kind")
        .and_then(Value::as_str)
        .ok_or("kind: missing or not a string (allowed: ellipsoid_ellipsoid, ellipsoid_plane)")?;
    let body1 = body(obj, "body1")?;
    let c = match kind {
        "ellipsoid_ellipsoid" => {
            let body2 = body(obj, "body2")?;
            ellipsoid_ellipsoid(&body1, &body2, None, &SolverOptions::exact_gap())
        }
        "ellipsoid_plane" => ellipsoid_plane(&body1, &plane(obj)?),
        other => {
            return Err(format!(
                "kind: \"{other}\" is not allowed (allowed: ellipsoid_ellipsoid, ellipsoid_plane)"
            ));
        }
    };
    Ok(result(&id, &c))
}

fn result(id: &str, c: &ContactGeometry) -> Value {
    json!({
        "id": id,
        "overlap": c.overlaps(),
        "depth": c.depth,
        "normal": c.normal.to_array(),
        "point": c.point.to_array(),
        "iterations": c.iterations,
        "status": c.status.as_str(),
        "effective_radius": c.effective_radius,
    })
}

fn numbers<const N: usize>(
    obj: &Map<String, Value>,
    path: &str,
    key: &str,
) -> Result<[f64; N], String> {
    let v = obj
        .get(key)
        .ok_or_else(|| format!("{path}.{key}: missing"))?;
    let arr = v
        .as_array()
        .filter(|a| a.len() == N)
        .ok_or_else(|| format!("{path}.{key}: expected an array of {N} numbers, got {v}"))?;
    let mut out = [0.0; N];
    for (i, x) in arr.iter().enumerate() {
        let f = x
            .as_f64()
            .ok_or_else(|| format!("{path}.{key}[{i}]: expected a number, got {x}"))?;
        if !f.is_finite() {
            return Err(format!("{path}.{key}[{i}]: {f} is not finite"));
        }
        out[i] = f;
    }
    Ok(out)
}

fn object<'a>(obj: &'a Map<String, Value>, key: &str) -> Result<&'a Map<String, Value>, String> {
    obj.get(key)
        .ok_or_else(|| format!("{key}: missing"))?
        .as_object()
        .ok_or_else(|| format!("{key}: expected an object"))
}

fn body(case: &Map<String, Value>, key: &str) -> Result<Ellipsoid, String> {
    let b = object(case, key)?;
    let center = numbers::<3>(b, key, "center")?;
    let axes = numbers::<3>(b, key, "semi_axes")?;
    let q = numbers::<4>(b, key, "quat_wxyz")?;
    for (i, a) in axes.iter().enumerate() {
        if *a <= 0.0 {
            return Err(format!(
                "{key}.semi_axes[{i}]: {a} m is not allowed: semi-axes must be positive"
            ));
        }
    }
    Ellipsoid::new(
        DVec3::from_array(center),
        DQuat::from_xyzw(q[1], q[2], q[3], q[0]), // file order w, x, y, z; glam's x, y, z, w
        DVec3::from_array(axes),
    )
    .map_err(|e| format!("{key}.{e}"))
}

fn plane(case: &Map<String, Value>) -> Result<Plane, String> {
    let p = object(case, "plane")?;
    let point = numbers::<3>(p, "plane", "point")?;
    let normal = numbers::<3>(p, "plane", "normal")?;
    Plane::new(DVec3::from_array(point), DVec3::from_array(normal))
        .map_err(|e| format!("plane.{e}"))
}
