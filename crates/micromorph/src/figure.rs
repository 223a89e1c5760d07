//! `figure.png`: the paper's Figs. 5/6 from a `stress.csv` — two panels, mean stress and
//! octahedral shear stress against time, for the six measures (i) s, (ii) σ, (iii) σ without
//! ρω, (iv) σ without ρω and ρℓ, (v) the couple stress normalised by |ξ| (−|p^c| and τ^c
//! plotted), (vi) σ^Ω. Tension positive, so compression plots negative. Drawn with plotters
//! and a bundled font (DejaVu Sans), so no system fonts are needed.

use std::collections::HashMap;
use std::path::Path;

use anyhow::{Context, bail};
use plotters::prelude::*;
use plotters::style::FontStyle;

const FONT: &[u8] = include_bytes!("../assets/DejaVuSans.ttf");

/// The curves: label, CSV measure name, sign applied to the `.mean` column.
const CURVES: [(&str, &str, f64); 6] = [
    ("(i) s", "s", 1.0),
    ("(ii) σ", "sigma", 1.0),
    ("(iii) σ without ρω", "sigma_no_inertia", 1.0),
    (
        "(iv) σ without ρω, ρℓ",
        "sigma_no_inertia_no_body_couple",
        1.0,
    ),
    ("(v) m / |ξ|  (−|p^c|, τ^c)", "m_normalised", -1.0),
    ("(vi) σ^Ω", "sigma_omega", 1.0),
];

const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 23, 23),
];

fn register_font() {
    static ONCE: std::sync::Once = std::sync::Once::new();
    ONCE.call_once(|| {
        // The bytes are bundled and valid; a failure would only lose the text.
        let _ = plotters::style::register_font("sans-serif", FontStyle::Normal, FONT);
    });
}

/// A time series per curve and panel: `(time, value)` with empty cells skipped.
pub struct Series {
    /// `[curve][point]` of the mean-stress panel (Pa).
    pub mean: Vec<Vec<(f64, f64)>>,
    /// `[curve][point]` of the octahedral-shear panel (Pa).
    pub oct: Vec<Vec<(f64, f64)>>,
}

/// A CSV written by a run (stress.csv, energy.csv, pile.csv, …) as named columns; empty or
/// unreadable cells are NaN.
pub fn read_columns(csv: &Path) -> anyhow::Result<HashMap<String, Vec<f64>>> {
    let text =
        std::fs::read_to_string(csv).with_context(|| format!("cannot read {}", csv.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .with_context(|| format!("{}: empty file", csv.display()))?
        .split(',')
        .collect();
    let mut cols: Vec<Vec<f64>> = vec![Vec::new(); header.len()];
    for line in lines {
        let mut cells = line.split(',');
        for col in &mut cols {
            col.push(
                cells
                    .next()
                    .and_then(|c| c.parse().ok())
                    .unwrap_or(f64::NAN),
            );
        }
    }
    Ok(header.into_iter().map(String::from).zip(cols).collect())
}

/// Reads the six curves of `domain` from a stress.csv.
pub fn read_series(csv: &Path, domain: &str) -> anyhow::Result<Series> {
    let cols = read_columns(csv)?;
    let col = |name: String| {
        cols.get(&name)
            .with_context(|| format!("{}: no column {name}", csv.display()))
    };
    let time = col("time".into())?;
    let mut s = Series {
        mean: Vec::new(),
        oct: Vec::new(),
    };
    for (_, m, sign) in CURVES {
        let points = |v: &[f64], sign: f64| {
            time.iter()
                .zip(v)
                .filter(|(t, y)| t.is_finite() && y.is_finite())
                .map(|(t, y)| (*t, sign * y))
                .collect()
        };
        s.mean
            .push(points(col(format!("{domain}.{m}.mean"))?, sign));
        s.oct.push(points(col(format!("{domain}.{m}.oct"))?, 1.0));
    }
    Ok(s)
}

/// Axis ranges: all of the time, and the values between the 0.5 % and 99.5 % quantiles (a
/// launch or impact spike of a few samples would otherwise flatten the rest); `true` when that
/// cut off any point.
fn range(curves: &[Vec<(f64, f64)>]) -> (f64, f64, f64, f64, bool) {
    let mut ys: Vec<f64> = curves.iter().flatten().map(|p| p.1).collect();
    if ys.is_empty() {
        return (0.0, 1.0, -1.0, 1.0, false);
    }
    ys.sort_by(f64::total_cmp);
    let (t0, t1) = curves
        .iter()
        .flatten()
        .fold((f64::MAX, f64::MIN), |(a, b), p| (a.min(p.0), b.max(p.0)));
    let t1 = if t1 > t0 { t1 } else { t0 + 1e-6 };
    let q = |f: f64| ys[((ys.len() - 1) as f64 * f).round() as usize];
    let (lo, hi) = (q(0.005), q(0.995));
    let clipped = lo > ys[0] || hi < ys[ys.len() - 1];
    let pad = 0.08 * (hi - lo).max(1e-9);
    (t0, t1, lo - pad, hi + pad, clipped)
}

/// Draws `figure.png` from `csv` for `domain` with a title.
pub fn draw(csv: &Path, domain: &str, title: &str, png: &Path) -> anyhow::Result<()> {
    register_font();
    let s = read_series(csv, domain)?;
    if s.mean.iter().all(Vec::is_empty) {
        bail!("{}: no samples to plot", csv.display());
    }
    let root = BitMapBackend::new(png, (1400, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 26))?;
    let panels = root.split_evenly((1, 2));
    for (panel, (curves, label, legend_at)) in panels.iter().zip([
        (&s.mean, "mean stress (Pa)", SeriesLabelPosition::LowerLeft),
        (
            &s.oct,
            "octahedral shear stress (Pa)",
            SeriesLabelPosition::UpperRight,
        ),
    ]) {
        let (t0, t1, y0, y1, clipped) = range(curves);
        let label = if clipped {
            format!("{label}, clipped to 0.5–99.5 % of the samples")
        } else {
            label.to_string()
        };
        let mut chart = ChartBuilder::on(panel)
            .margin(14)
            .x_label_area_size(44)
            .y_label_area_size(86)
            .build_cartesian_2d(t0..t1, y0..y1)?;
        chart
            .configure_mesh()
            .x_desc("time (s)")
            .y_desc(label.as_str())
            .label_style(("sans-serif", 15))
            .axis_desc_style(("sans-serif", 17))
            .y_label_formatter(&|v| format!("{v:.3e}"))
            .draw()?;
        for (k, c) in curves.iter().enumerate() {
            let colour = COLOURS[k];
            chart
                .draw_series(LineSeries::new(c.iter().copied(), colour.stroke_width(2)))?
                .label(CURVES[k].0)
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 22, y)], colour.stroke_width(3))
                });
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 14))
            .position(legend_at)
            .draw()?;
    }
    root.present()
        .with_context(|| format!("cannot write {}", png.display()))?;
    Ok(())
}

/// One labelled series of a cost-against-error plot: `(cost, error)` points.
pub struct CostError<'a> {
    /// Legend entry.
    pub label: &'a str,
    /// `(x, y)` points, both positive (log axes).
    pub points: Vec<(f64, f64)>,
}

/// A log–log scatter of cost against error (docs/accuracy.md's plots): each series as joined
/// markers, non-positive values dropped with a note in the axis label.
pub fn cost_error_plot(
    png: &Path,
    title: &str,
    x_desc: &str,
    y_desc: &str,
    series: &[CostError],
) -> anyhow::Result<()> {
    register_font();
    let mut dropped = 0;
    let kept: Vec<Vec<(f64, f64)>> = series
        .iter()
        .map(|s| {
            let v: Vec<(f64, f64)> = s
                .points
                .iter()
                .copied()
                .filter(|&(x, y)| x > 0.0 && y > 0.0 && x.is_finite() && y.is_finite())
                .collect();
            dropped += s.points.len() - v.len();
            v
        })
        .collect();
    let all: Vec<(f64, f64)> = kept.iter().flatten().copied().collect();
    if all.is_empty() {
        bail!("{title}: nothing to plot");
    }
    let bounds = |f: fn(&(f64, f64)) -> f64| {
        let lo = all.iter().map(f).fold(f64::INFINITY, f64::min);
        let hi = all.iter().map(f).fold(0.0f64, f64::max);
        // Half a decade of margin on each side (and a decade when all values are equal).
        let (lo, hi) = (lo / 10f64.sqrt(), hi * 10f64.sqrt());
        if hi / lo < 10.0 {
            (lo / 3.0, hi * 3.0)
        } else {
            (lo, hi)
        }
    };
    let ((x0, x1), (y0, y1)) = (bounds(|p| p.0), bounds(|p| p.1));
    let root = BitMapBackend::new(png, (900, 620)).into_drawing_area();
    root.fill(&WHITE)?;
    let root = root.titled(title, ("sans-serif", 22))?;
    let y_label = if dropped > 0 {
        format!("{y_desc} ({dropped} zero value(s) not shown)")
    } else {
        y_desc.to_string()
    };
    let mut chart = ChartBuilder::on(&root)
        .margin(16)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
    chart
        .configure_mesh()
        .x_desc(x_desc)
        .y_desc(y_label.as_str())
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .x_label_formatter(&|v| format!("{v:.0e}"))
        .y_label_formatter(&|v| format!("{v:.0e}"))
        .draw()?;
    for (k, (s, points)) in series.iter().zip(&kept).enumerate() {
        let colour = COLOURS[k % COLOURS.len()];
        chart.draw_series(LineSeries::new(
            points.iter().copied(),
            colour.stroke_width(2),
        ))?;
        chart
            .draw_series(points.iter().map(|&p| Circle::new(p, 5, colour.filled())))?
            .label(s.label)
            .legend(move |(x, y)| Circle::new((x + 10, y), 5, colour.filled()));
    }
    chart
        .configure_series_labels()
        .background_style(WHITE.mix(0.85))
        .border_style(BLACK)
        .label_font(("sans-serif", 15))
        .position(SeriesLabelPosition::LowerRight)
        .draw()?;
    root.present()
        .with_context(|| format!("cannot write {}", png.display()))?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn png_size(path: &Path) -> (u32, u32) {
        let bytes = std::fs::read(path).unwrap();
        assert_eq!(&bytes[..8], b"\x89PNG\r\n\x1a\n", "not a PNG");
        // IHDR: width and height, big-endian, right after the chunk header.
        let be = |k: usize| u32::from_be_bytes(bytes[k..k + 4].try_into().unwrap());
        (be(16), be(20))
    }

    #[test]
    fn cost_error_plot_writes_a_png_and_refuses_an_empty_plot() {
        let dir = std::env::temp_dir().join(format!("micromorph-plot-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let png = dir.join("plot.png");
        let series = [
            CostError {
                label: "a",
                points: vec![(100.0, 1e-9), (200.0, 1e-15), (0.0, 1.0)],
            },
            CostError {
                label: "b",
                points: vec![(5000.0, 5e-4)],
            },
        ];
        cost_error_plot(&png, "t", "x", "y", &series).unwrap();
        assert_eq!(png_size(&png), (900, 620));
        // Only non-positive values: nothing to draw on log axes, and the error says so.
        let empty = [CostError {
            label: "c",
            points: vec![(0.0, 1.0), (1.0, -2.0)],
        }];
        let err = cost_error_plot(&png, "nothing", "x", "y", &empty).unwrap_err();
        assert!(err.to_string().contains("nothing to plot"), "{err}");
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
