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

#[cfg(test)]
mod tests {
    use super::*;

    /// A resumed run must see the sampler state bit for bit: the domain box comes from the
    /// pads and σ's central difference from ξ, so a float that reads back one ulp off changes
    /// stress rows at round-off (serde_json's default float parser is not correctly rounded).
    #[test]
    fn sampler_state_survives_the_json_text_bit_for_bit() {
        // Values of the kind a run stores (ξ and pads of a few mm, times), drawn so that
        // their last digits are arbitrary.
        let mut rng = micromorph_dem::rng::Rng::new(5);
        let mut next = || rng.range(-0.01, 0.01);
        let xi: Vec<Vec<DVec3>> = (0..4)
            .map(|_| {
                (0..500)
                    .map(|_| DVec3::new(next(), next(), next()))
                    .collect()
            })
            .collect();
        let state = SamplerState {
            tracks: vec![
                Some((
                    vec![3, 7, 11],
                    DVec3::new(next(), next(), next()),
                    DVec3::new(next(), next(), next()),
                )),
                None,
            ],
            previous: Some((0.04 + 1e-3 * next(), xi)),
            count: 81,
        };
        let text = serde_json::to_string_pretty(&sampler_state_json(&state)).unwrap();
        let back = sampler_state_from_json(&serde_json::from_str(&text).unwrap()).unwrap();
        let bits = |s: &SamplerState| -> Vec<u64> {
            let (t, xi) = s.previous.as_ref().unwrap();
            let (_, lo, hi) = s.tracks[0].as_ref().unwrap();
            std::iter::once(*t)
                .chain(xi.iter().flatten().flat_map(|v| v.to_array()))
                .chain(lo.to_array())
                .chain(hi.to_array())
                .map(f64::to_bits)
                .collect()
        };
        let (a, b) = (bits(&state), bits(&back));
        let off = a.iter().zip(&b).filter(|(p, q)| p != q).count();
        assert_eq!(
            off,
            0,
            "{off} of {} floats changed through the JSON text",
            a.len()
        );
        assert_eq!(back, state);
    }
}
