//! The scatter family: the layout of a [`Scatter`] of one varied parameter against one
//! metric (passed runs as dots, failed ones as crosses, the pass limits as dashed
//! horizontal lines in the legend; a logarithmic x axis for a log-uniform parameter).
//!
//! Owns: [`scatter_figure`]. Must not touch: the drawing (`draw`) nor the histogram; it
//! uses `layout`, `ticks`, `style` and `inputs`.

use super::inputs::Scatter;
use super::layout::{Body, Fig, Mark, check_limits, counts_caption, head, legend_rows, plot_h, y_area};
use super::style::{CHART_PT, FAILED, LIMIT_COLORS, MARGIN_LEFT_PT, MARGIN_RIGHT_PT, NO_VALUE_NOTE, PASSED, TEXT_PT};
use super::ticks::{Axis, linear_ticks, log_ticks};
use crate::plots::{pad_range, wrap_lines};

pub(super) fn scatter_figure(s: &Scatter) -> Result<Fig, String> {
    if s.x.len() != s.y.len() || s.x.len() != s.failed.len() {
        return Err(format!(
            "scatter \"{}\": {} x, {} y and {} pass/fail flags",
            s.title,
            s.x.len(),
            s.y.len(),
            s.failed.len()
        ));
    }
    check_limits(&s.y_limits)?;
    let drawable_x = |x: f64| x.is_finite() && (!s.log_x || x > 0.0);
    let missing = s.y.iter().filter(|v| !v.is_finite()).count();
    let bad_x = s.x.iter().zip(s.y).filter(|(x, y)| y.is_finite() && !drawable_x(**x)).count();
    let n_failed = s.failed.iter().filter(|f| **f).count();
    let mut caption = counts_caption(s.x.len(), n_failed, missing, false);
    if bad_x > 0 {
        let what = if s.log_x { "x not positive" } else { "x not finite" };
        caption.push_str(&format!(", {bad_x} with {what} (not drawn)"));
    }
    let cx = |x: f64| if s.log_x { x.log10() } else { x };
    let (mut passed, mut failed) = (Vec::new(), Vec::new());
    for ((&x, &y), &f) in s.x.iter().zip(s.y).zip(s.failed) {
        if y.is_finite() && drawable_x(x) {
            if f { failed.push((cx(x), y)) } else { passed.push((cx(x), y)) }
        }
    }
    let mut entries = vec![("passed".to_string(), Mark::Dot(PASSED)), ("failed".to_string(), Mark::Cross(FAILED))];
    for (i, l) in s.y_limits.iter().enumerate() {
        entries.push((l.label.clone(), Mark::Dash(LIMIT_COLORS[i % LIMIT_COLORS.len()])));
    }
    let legend = legend_rows(entries, Fig::width() - 8.0);
    let (title, caption, head_h) = head(&s.title, &caption, &legend);
    // x: every drawable parameter value (also of the runs without a metric)
    let xs: Vec<f64> = s.x.iter().copied().filter(|&x| drawable_x(x)).map(cx).collect();
    let (xmin, xmax) = xs.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| (a.min(x), b.max(x)));
    let (x_lo, x_hi) = if !s.log_x {
        pad_range(xmin, xmax)
    } else if !xmin.is_finite() {
        (-1.0, 1.0)
    } else if xmax - xmin < 1e-9 {
        (xmin - 0.1, xmax + 0.1)
    } else {
        (xmin - 0.04 * (xmax - xmin), xmax + 0.04 * (xmax - xmin))
    };
    let ys = passed.iter().chain(&failed).map(|p| p.1).chain(s.y_limits.iter().map(|l| l.value));
    let (ymin, ymax) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), y| (a.min(y), b.max(y)));
    let (y_lo, y_hi) = pad_range(ymin, ymax);
    let x_label = wrap_lines(&s.x_label, Fig::width() - 60.0, TEXT_PT);
    let ph = plot_h(x_label.len());
    let y_label = wrap_lines(&s.y_label, ph, TEXT_PT);
    let y_ticks = linear_ticks(y_lo, y_hi, ph, false, 0.0);
    let ya = y_area(&y_ticks, y_label.len());
    let plot_w = Fig::width() - MARGIN_LEFT_PT - ya - MARGIN_RIGHT_PT;
    let x_ticks = if s.log_x { log_ticks(x_lo, x_hi, plot_w) } else { linear_ticks(x_lo, x_hi, plot_w, true, 0.0) };
    let note = (passed.is_empty() && failed.is_empty()).then(|| NO_VALUE_NOTE.to_string());
    let limits = s.y_limits.iter().enumerate().map(|(i, l)| (l.value, LIMIT_COLORS[i % LIMIT_COLORS.len()])).collect();
    Ok(Fig {
        height: head_h + CHART_PT + 4.0,
        title,
        caption,
        legend,
        limit_labels: Vec::new(),
        chart_top: head_h,
        y_area: ya,
        x: Axis { lo: x_lo, hi: x_hi, ticks: x_ticks },
        y: Axis { lo: y_lo, hi: y_hi, ticks: y_ticks },
        x_label,
        y_label,
        note,
        body: Body::Scatter { passed, failed, limits },
    })
}
