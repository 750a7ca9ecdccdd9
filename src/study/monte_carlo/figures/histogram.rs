//! The histogram family: the layout of a [`Histogram`] of one metric over the runs (bins,
//! the failed runs' share, the pass limits as labelled vertical lines with their labels in
//! rows above the plot).
//!
//! Owns: [`histogram_figure`]. Must not touch: the drawing (`draw`) nor the scatter; it
//! uses `layout`, `bins`, `ticks`, `style` and `inputs`.

use super::bins::{Bins, bins};
use super::inputs::Histogram;
use super::layout::{Body, Fig, LimitLabel, Mark, check_limits, counts_caption, head, legend_rows, plot_h, y_area};
use super::style::{
    CHART_PT, FAILED, LIMIT_COLORS, MARGIN_LEFT_PT, MARGIN_RIGHT_PT, NO_VALUE_NOTE, PASSED_BAR, ROW_PT, TEXT_PT, text_w,
};
use super::ticks::{Axis, linear_ticks};
use crate::plots::{pad_range, tick_label, wrap_lines};

pub(super) fn histogram_figure(h: &Histogram) -> Result<Fig, String> {
    if h.values.len() != h.failed.len() {
        return Err(format!(
            "histogram \"{}\": {} values but {} pass/fail flags",
            h.title,
            h.values.len(),
            h.failed.len()
        ));
    }
    check_limits(&h.limits)?;
    let limit_values: Vec<f64> = h.limits.iter().map(|l| l.value).collect();
    let bins = bins(h.values, h.failed, &limit_values);
    let missing = h.values.iter().filter(|v| !v.is_finite()).count();
    let n_failed = h.failed.iter().filter(|f| **f).count();
    let mut caption = counts_caption(h.values.len(), n_failed, missing, true);
    if let Some(b) = bins.as_ref().filter(|b| b.overflow != (0, 0)) {
        let n = b.overflow.0 + b.overflow.1;
        caption += &format!("; {n} over {}: last bar", tick_label(b.end(), b.end() - b.start));
    }
    let legend = legend_rows(
        vec![("passed".to_string(), Mark::Fill(PASSED_BAR)), ("failed".to_string(), Mark::Fill(FAILED))],
        Fig::width() - 8.0,
    );
    let (title, caption, head_h) = head(&h.title, &caption, &legend);
    // x: the bins, else the limits, padded
    let (x_lo, x_hi) = match &bins {
        Some(b) if b.discrete => (b.start - 0.5, b.end() + 0.5),
        Some(b) => {
            let pad = 0.03 * (b.end() - b.start);
            // room for the overflow bar: a gap of one bin, then the bar
            let extra = if b.overflow != (0, 0) { 2.0 * b.width } else { 0.0 };
            (b.start - pad, b.end() + extra + pad)
        }
        None => pad_range(
            limit_values.iter().copied().fold(f64::INFINITY, f64::min),
            limit_values.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
    };
    let top_count = bins.as_ref().map_or(0, |b| b.counts.iter().map(|c| c.0 + c.1).max().unwrap_or(0));
    let y_hi = (top_count as f64 * 1.1).max(1.0);
    let x_label = wrap_lines(&h.x_label, Fig::width() - 60.0, TEXT_PT);
    let ph = plot_h(x_label.len());
    let y_ticks = linear_ticks(0.0, y_hi, ph, false, 1.0);
    let y_label = vec!["runs".to_string()];
    let ya = y_area(&y_ticks, y_label.len());
    let plot_left = MARGIN_LEFT_PT + ya;
    let plot_w = Fig::width() - plot_left - MARGIN_RIGHT_PT;
    let whole = bins.as_ref().is_some_and(|b| b.discrete);
    // ticks only under the bins: the overflow bar has its own label
    let tick_hi = bins.as_ref().filter(|b| b.overflow != (0, 0)).map_or(x_hi, Bins::end);
    let tick_len = plot_w * (tick_hi - x_lo) / (x_hi - x_lo);
    let x_ticks = linear_ticks(x_lo, tick_hi, tick_len, true, if whole { 1.0 } else { 0.0 });
    // the limits' labels above the plot, centred on their lines where they fit, in as
    // many rows as keep them apart
    let mut order: Vec<usize> = (0..h.limits.len()).collect();
    order.sort_by(|&a, &b| h.limits[a].value.total_cmp(&h.limits[b].value));
    let mut label_rows: Vec<Vec<LimitLabel>> = Vec::new();
    for i in order {
        let l = &h.limits[i];
        let color = LIMIT_COLORS[i % LIMIT_COLORS.len()];
        let w = text_w(&l.label, TEXT_PT);
        let at = plot_left + (l.value - x_lo) / (x_hi - x_lo) * plot_w;
        let left = (at - w / 2.0).min(Fig::width() - 3.0 - w).max(3.0);
        let label = LimitLabel { left, text: l.label.clone(), color, at };
        let row =
            label_rows.iter().position(|r| r.last().is_none_or(|p| p.left + text_w(&p.text, TEXT_PT) + 4.0 <= left));
        match row {
            Some(r) => label_rows[r].push(label),
            None => label_rows.push(vec![label]),
        }
    }
    let chart_top = head_h + ROW_PT * label_rows.len() as f64;
    let note = bins.is_none().then(|| NO_VALUE_NOTE.to_string());
    let limits = h.limits.iter().enumerate().map(|(i, l)| (l.value, LIMIT_COLORS[i % LIMIT_COLORS.len()])).collect();
    Ok(Fig {
        height: chart_top + CHART_PT + 4.0,
        title,
        caption,
        legend,
        limit_labels: label_rows,
        chart_top,
        y_area: ya,
        x: Axis { lo: x_lo, hi: x_hi, ticks: x_ticks },
        y: Axis { lo: 0.0, hi: y_hi, ticks: y_ticks },
        x_label,
        y_label,
        note,
        body: Body::Histogram { bins, limits },
    })
}
