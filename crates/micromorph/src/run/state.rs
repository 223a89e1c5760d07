//! The sampler state beside a checkpoint, as JSON.

use anyhow::Context;
use glam::DVec3;
use micromorph_homogenize::SamplerState;
use serde_json::{Value, json};

pub(super) fn v3(v: DVec3) -> Value {
    json!(v.to_array())
}

pub(super) fn sampler_state_json(s: &SamplerState) -> Value {
    json!({
        "count": s.count,
        "previous": s.previous.as_ref().map(|(t, xi)| json!({
            "time": t,
            "xi": xi.iter().map(|d| d.iter().map(|x| v3(*x)).collect::<Vec<_>>()).collect::<Vec<_>>(),
        })),
        "tracks": s.tracks.iter().map(|t| t.as_ref().map(|(ids, lo, hi)| json!({
            "ids": ids, "pad_lo": v3(*lo), "pad_hi": v3(*hi)
        }))).collect::<Vec<_>>(),
    })
}

pub(super) fn read_v3(v: &Value) -> anyhow::Result<DVec3> {
    let a: [f64; 3] = serde_json::from_value(v.clone()).context("expected [x, y, z]")?;
    Ok(DVec3::from_array(a))
}

pub(super) fn sampler_state_from_json(v: &Value) -> anyhow::Result<SamplerState> {
    let previous = match &v["previous"] {
        Value::Null => None,
        p => {
            let t = p["time"].as_f64().context("previous.time")?;
            let xi = p["xi"]
                .as_array()
                .context("previous.xi")?
                .iter()
                .map(|d| {
                    d.as_array()
                        .context("previous.xi[]")?
                        .iter()
                        .map(read_v3)
                        .collect::<anyhow::Result<Vec<_>>>()
                })
                .collect::<anyhow::Result<Vec<_>>>()?;
            Some((t, xi))
        }
    };
    let tracks = v["tracks"]
        .as_array()
        .context("tracks")?
        .iter()
        .map(|t| match t {
            Value::Null => Ok(None),
            t => Ok(Some((
                serde_json::from_value(t["ids"].clone()).context("tracks.ids")?,
                read_v3(&t["pad_lo"])?,
                read_v3(&t["pad_hi"])?,
            ))),
        })
        .collect::<anyhow::Result<Vec<_>>>()?;
    Ok(SamplerState {
        tracks,
        previous,
        count: v["count"].as_u64().context("count")? as usize,
    })
}
