//! SVG figures of a study: a grid of panels (quantities × runs), each with named series
//! and the controller's mode changes marked as vertical lines.
//!
//! Owns: layout, decimation (min/max per pixel column, so peaks survive) and drawing with
//! plotters' SVG backend. Must not compute anything about the drive.

use std::path::Path;

use plotters::prelude::*;

/// One line in a panel.
pub struct Series<'a> {
    /// Legend label.
    pub label: &'a str,
    /// Values (same length as the panel's time).
    pub y: &'a [f64],
}

/// One panel: time axis, series, marks.
pub struct Panel<'a> {
    /// Title above the panel.
    pub title: String,
    /// y-axis label.
    pub y_label: &'a str,
    /// Time [s].
    pub t: &'a [f64],
    /// Lines.
    pub series: Vec<Series<'a>>,
    /// Times of mode changes (vertical lines).
    pub marks: Vec<f64>,
}

const PALETTE: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(23, 190, 207),
];

/// Keep at most about `2 * buckets` points: the min and max of each bucket, in time order.
pub fn decimate(t: &[f64], y: &[f64], buckets: usize) -> Vec<(f64, f64)> {
    let n = t.len().min(y.len());
    if n <= 2 * buckets {
        return t.iter().zip(y).map(|(&a, &b)| (a, b)).collect();
    }
    let per = n.div_ceil(buckets);
    let mut out = Vec::with_capacity(2 * buckets + 1);
    for start in (0..n).step_by(per) {
        let end = (start + per).min(n);
        let (mut lo, mut hi) = (start, start);
        for i in start..end {
            if y[i] < y[lo] {
                lo = i;
            }
            if y[i] > y[hi] {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
    }
    out
}

fn range(panel: &Panel<'_>) -> (f64, f64, f64, f64) {
    let t0 = panel.t.first().copied().unwrap_or(0.0);
    let t1 = panel.t.last().copied().unwrap_or(1.0).max(t0 + 1e-9);
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for s in &panel.series {
        for &v in s.y.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.05).max(1e-6);
    (t0, t1, lo - pad, hi + pad)
}

/// Draw `panels` as a grid with `cols` columns into an SVG file.
pub fn draw(path: &Path, title: &str, panels: &[Panel<'_>], cols: usize) -> Result<(), String> {
    let cols = cols.max(1);
    let rows = panels.len().div_ceil(cols).max(1);
    let (w, h) = (560 * cols as u32, 300 * rows as u32 + 40);
    let root = SVGBackend::new(path, (w, h)).into_drawing_area();
    let e = |e: DrawingAreaErrorKind<std::io::Error>| format!("{}: {e}", path.display());
    root.fill(&WHITE).map_err(e)?;
    let root = root.titled(title, ("sans-serif", 22)).map_err(e)?;
    let areas = root.split_evenly((rows, cols));
    for (panel, area) in panels.iter().zip(areas) {
        let (t0, t1, lo, hi) = range(panel);
        let mut chart = ChartBuilder::on(&area)
            .caption(&panel.title, ("sans-serif", 15))
            .margin(8)
            .x_label_area_size(30)
            .y_label_area_size(55)
            .build_cartesian_2d(t0..t1, lo..hi)
            .map_err(e)?;
        chart
            .configure_mesh()
            .x_desc("t [s]")
            .y_desc(panel.y_label)
            .light_line_style(WHITE.mix(0.0))
            .draw()
            .map_err(e)?;
        for &m in &panel.marks {
            chart.draw_series(LineSeries::new([(m, lo), (m, hi)], BLACK.mix(0.25))).map_err(e)?;
        }
        for (i, s) in panel.series.iter().enumerate() {
            let color = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(decimate(panel.t, s.y, 1500), color.stroke_width(1)))
                .map_err(e)?
                .label(s.label)
                .legend(move |(x, y)| PathElement::new([(x, y), (x + 16, y)], color.stroke_width(2)));
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.8))
            .border_style(BLACK.mix(0.3))
            .label_font(("sans-serif", 12))
            .draw()
            .map_err(e)?;
    }
    root.present().map_err(e)?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn decimation_keeps_the_extremes_of_every_bucket() {
        let t: Vec<f64> = (0..10_000).map(|i| i as f64).collect();
        let mut y = vec![0.0; 10_000];
        y[1234] = 5.0;
        y[8765] = -3.0;
        let d = decimate(&t, &y, 100);
        assert!(d.len() <= 201);
        assert!(d.contains(&(1234.0, 5.0)) && d.contains(&(8765.0, -3.0)));
        assert!(d.windows(2).all(|w| w[0].0 <= w[1].0));
    }
}
