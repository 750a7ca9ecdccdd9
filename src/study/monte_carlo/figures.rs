//! Figures of a Monte Carlo study as SVG and PNG at one paper column: a histogram of one
//! metric over the runs (the failed runs' share of each bin stacked in a second colour,
//! the pass limits as labelled vertical lines) and a scatter of one varied parameter
//! against one metric (failed runs as red crosses, the pass limits as dashed horizontal
//! lines). The title, a caption with the counts (runs, failed, without a value) and the
//! legend sit in their own rows above the chart, never over the data.
//!
//! Owns: the layout (in points, the style of [`crate::plots`]), the bins, the
//! ticks (linear or logarithmic) and the drawing with plotters (SVG backend, and the
//! bitmap backend encoded to PNG with the embedded font of [`crate::font`]).
//! Must not compute anything about the drive nor judge a run: it draws what it is given
//! (values, pass/fail flags and limits come from the study).

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_bitmap::BitMapBackend;

use crate::font::{self, Fonted, SIZE_PER_EM};
use crate::metrics::percentile;
use crate::plots::{PX_PER_PT, Width, dash, encode_png, pack_rows, pad_range, px, text_style, tick_label, wrap_lines};

/// A pass limit drawn on a figure (a vertical line on a histogram, a horizontal one on a
/// scatter).
#[derive(Clone, Debug, PartialEq)]
pub struct Limit {
    /// Where (in the unit of the metric).
    pub value: f64,
    /// What it says, e.g. "pass: <= 11 rpm".
    pub label: String,
}

/// A histogram of one metric over the runs.
#[derive(Clone, Debug)]
pub struct Histogram<'a> {
    /// Title, e.g. "dn_t23 over 1000 runs".
    pub title: String,
    /// x-axis label with unit, e.g. "dn_t23 [rpm]".
    pub x_label: String,
    /// One value per run; a non-finite one (n/a: the run has no value) is not binned.
    pub values: &'a [f64],
    /// One flag per run (as many as `values`): the run failed its criteria; its share of
    /// a bin is stacked in a second colour.
    pub failed: &'a [bool],
    /// Pass limits, drawn as labelled vertical lines (the x range includes them).
    pub limits: Vec<Limit>,
}

/// One varied parameter against one metric, failures marked.
#[derive(Clone, Debug)]
pub struct Scatter<'a> {
    /// Title.
    pub title: String,
    /// x-axis label with unit, e.g. "plant.R_c [Ohm]".
    pub x_label: String,
    /// y-axis label with unit, e.g. "dn_t23 [rpm]".
    pub y_label: String,
    /// The parameter, one per run.
    pub x: &'a [f64],
    /// The metric, one per run (as many as `x`); a non-finite one is not drawn and is
    /// counted in the caption.
    pub y: &'a [f64],
    /// One flag per run (as many as `x`): failed runs are drawn as red crosses, passed
    /// ones as small dots.
    pub failed: &'a [bool],
    /// The parameter was drawn log-uniformly: logarithmic x axis.
    pub log_x: bool,
    /// Pass limits on the metric, drawn as dashed horizontal lines.
    pub y_limits: Vec<Limit>,
}

/// Font sizes [pt] (as in [`crate::plots`]): every text at least 8 pt.
const TEXT_PT: f64 = 8.0;
const TITLE_PT: f64 = 9.0;
/// Height of a text row (caption, legend, limit labels) [pt].
const ROW_PT: f64 = 11.0;
/// Height of the chart: plot, tick labels and one line of axis title [pt].
const CHART_PT: f64 = 124.0;
/// Below the plot: tick marks, tick labels and one line of axis title [pt].
const X_AXIS_PT: f64 = 24.0;
/// Above the plot inside the chart, so a tick label at the top edge is not clipped [pt].
const TOP_PT: f64 = 5.0;
const MARGIN_LEFT_PT: f64 = 4.0;
const MARGIN_RIGHT_PT: f64 = 12.0;
/// The smallest drawn height of a non-empty bar (one outlier run among a thousand stays
/// visible) [pt].
const MIN_BAR_PT: f64 = 1.2;

/// Passed runs (the first run colour of the study figures), as histogram bars (lighter)
/// and as scatter dots.
const PASSED: RGBColor = RGBColor(31, 92, 180);
const PASSED_BAR: RGBColor = RGBColor(128, 166, 218);
/// Failed runs.
const FAILED: RGBColor = RGBColor(205, 35, 35);
/// Limits, in turn.
const LIMIT_COLORS: [RGBColor; 3] = [RGBColor(40, 40, 40), RGBColor(150, 70, 170), RGBColor(40, 150, 60)];
const DARK: RGBColor = RGBColor(60, 60, 60);
const GRID: RGBColor = RGBColor(215, 215, 215);
const AXIS: RGBColor = RGBColor(90, 90, 90);

/// The note drawn in the plot of a figure without any value.
pub const NO_VALUE_NOTE: &str = "no run has a value";

/// Write the histogram `h` at one paper column as `<stem>.svg` and `<stem>.png` (300
/// dpi) into `dir`; returns both paths (SVG first, as [`crate::plots::write`]).
pub fn write_histogram(dir: &Path, stem: &str, h: &Histogram) -> Result<Vec<PathBuf>, String> {
    let fig = histogram_figure(h)?;
    render(dir, stem, &fig)
}

/// Write the scatter `s` at one paper column as `<stem>.svg` and `<stem>.png` (300 dpi)
/// into `dir`; returns both paths (SVG first, as [`crate::plots::write`]).
pub fn write_scatter(dir: &Path, stem: &str, s: &Scatter) -> Result<Vec<PathBuf>, String> {
    let fig = scatter_figure(s)?;
    render(dir, stem, &fig)
}

/// Equal-width bins: the first edge, the width and the count of every bin.
#[derive(Clone, Debug, PartialEq)]
struct Bins {
    start: f64,
    width: f64,
    /// Whole-number values (a mode, a count): one bin per whole number, centred on it.
    discrete: bool,
    /// Per bin: (passed, failed).
    counts: Vec<(usize, usize)>,
    /// The values beyond the bins' end — a far tail (see [`bins`]) — as (passed, failed),
    /// drawn as one bar right of the bins.
    overflow: (usize, usize),
}

impl Bins {
    fn end(&self) -> f64 {
        self.start + self.width * self.counts.len() as f64
    }
    fn index(&self, v: f64) -> usize {
        (((v - self.start) / self.width).floor().max(0.0) as usize).min(self.counts.len() - 1)
    }
}

/// `m * 10^e`, exact where it can be (`nice(6.0, -1)` is 0.6, not 0.6000000000000001).
fn nice(m: f64, e: i32) -> f64 {
    if e < 0 { m / 10f64.powi(-e) } else { m * 10f64.powi(e) }
}

/// The number of bins for `sorted` (finite) values over `lo..hi`: Freedman–Diaconis
/// (sqrt(n) where the interquartile range is zero), clamped to 10..60.
fn bin_count(sorted: &[f64], lo: f64, hi: f64) -> usize {
    let n = sorted.len() as f64;
    let iqr = match (percentile(sorted, 75.0), percentile(sorted, 25.0)) {
        (Some(q3), Some(q1)) => q3 - q1,
        _ => f64::NAN, // no values: the sqrt(n) rule below
    };
    let fd = 2.0 * iqr / n.cbrt();
    let k = if fd > 0.0 && fd.is_finite() { ((hi - lo) / fd).ceil() } else { n.sqrt().ceil() };
    (k.clamp(10.0, 60.0)) as usize
}

/// Bins covering the finite `values` and the `limits` with a round width (1, 2, 2.5 or 5
/// times a power of ten) and edges on its multiples, 10 to 60 of them; all values equal:
/// 11 bins centred on the value; whole numbers only (a mode), spanning at most
/// [`MAX_DISCRETE`]: one bin per whole number, centred on it. A far tail — the largest
/// value more than [`TAIL_FACTOR`] times as far from the smallest as the 98th percentile
/// (or the largest limit) is — is left out of the bins and counted as the overflow, so a
/// few stalled runs at 300 rpm do not squeeze the other 990 into one bar. `None` without a
/// finite value.
fn bins(values: &[f64], failed: &[bool], limits: &[f64]) -> Option<Bins> {
    let mut sorted: Vec<f64> = values.iter().copied().filter(|v| v.is_finite()).collect();
    sorted.sort_by(f64::total_cmp);
    let p98 = percentile(&sorted, 98.0)?; // None: no finite value
    let lo = limits.iter().copied().fold(sorted[0], f64::min);
    let hi = limits.iter().copied().fold(sorted[sorted.len() - 1], f64::max);
    let discrete = sorted.iter().chain(limits).all(|v| v.fract() == 0.0) && hi - lo <= MAX_DISCRETE;
    let core = limits.iter().copied().fold(p98, f64::max);
    let tail = !discrete && core > lo && hi - lo > TAIL_FACTOR * (core - lo);
    let hi = if tail { core } else { hi };
    let (start, width, count) = if discrete {
        (lo - 0.5, 1.0, (hi - lo) as usize + 1)
    } else if hi - lo <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) {
        let (a, b) = pad_range(lo, hi);
        let w = round_width((b - a) / 11.0);
        (lo - 5.5 * w, w, 11)
    } else {
        let k = bin_count(&sorted, lo, hi);
        let raw = (hi - lo) / k as f64;
        let e = raw.log10().floor() as i32;
        let count_of = |w: f64| {
            let start = (lo / w).floor() * w;
            (start, ((hi - start) / w).ceil().max(1.0) as usize)
        };
        let mut best: Option<(usize, f64, f64, usize)> = None;
        for e in e - 1..=e + 1 {
            for m in [1.0, 2.0, 2.5, 5.0] {
                let w = nice(m, e);
                let (start, n) = count_of(w);
                if !(10..=60).contains(&n) {
                    continue;
                }
                // closest to k; on a tie the wider
                let d = n.abs_diff(k);
                if best.is_none_or(|b| d < b.0 || (d == b.0 && w > b.1)) {
                    best = Some((d, w, start, n));
                }
            }
        }
        match best {
            Some((_, w, start, n)) => (start, w, n),
            None => (lo, raw, k),
        }
    };
    let mut b = Bins { start, width, discrete, counts: vec![(0, 0); count], overflow: (0, 0) };
    let end = b.end();
    for (&v, &f) in values.iter().zip(failed) {
        if v.is_finite() {
            let i = b.index(v);
            let c = if tail && v >= end { &mut b.overflow } else { &mut b.counts[i] };
            if f {
                c.1 += 1;
            } else {
                c.0 += 1;
            }
        }
    }
    Some(b)
}

/// The widest span of whole-number values drawn one bin per number.
const MAX_DISCRETE: f64 = 40.0;

/// How much farther than the bulk (98th percentile) the largest value must be for the tail
/// to go into one overflow bar.
const TAIL_FACTOR: f64 = 4.0;

/// The smallest of 1, 2, 2.5, 5 times a power of ten not below `w`.
fn round_width(w: f64) -> f64 {
    let e = w.log10().floor() as i32;
    [1.0, 2.0, 2.5, 5.0, 10.0].into_iter().map(|m| nice(m, e)).find(|&c| c >= w * (1.0 - 1e-9)).unwrap_or(w)
}

/// Width of `text` at `pt` points [pt].
fn text_w(text: &str, pt: f64) -> f64 {
    font::measure(text, pt * SIZE_PER_EM).0
}

/// An axis: its range and ticks in drawing coordinates (log10 of the value on a
/// logarithmic axis) with their labels.
#[derive(Clone, Debug, PartialEq)]
struct Axis {
    lo: f64,
    hi: f64,
    ticks: Vec<(f64, String)>,
}

/// Whether labels at `ticks` (drawing coordinates) on an axis of `len` pt over `lo..hi`
/// keep apart: along x by their widths and 5 pt, along y by 16 pt.
fn labels_fit(ticks: &[(f64, String)], lo: f64, hi: f64, len: f64, along_x: bool) -> bool {
    let pos = |v: f64| (v - lo) / (hi - lo) * len;
    ticks.windows(2).all(|w| {
        let gap = pos(w[1].0) - pos(w[0].0);
        if along_x { gap >= (text_w(&w[0].1, TEXT_PT) + text_w(&w[1].1, TEXT_PT)) / 2.0 + 5.0 } else { gap >= 16.0 }
    })
}

/// Round ticks (1, 2 or 5 times a power of ten apart, no finer than `min_step`) inside
/// `lo..hi`: the densest set of at most 8 whose labels fit an axis of `len` pt.
fn linear_ticks(lo: f64, hi: f64, len: f64, along_x: bool, min_step: f64) -> Vec<(f64, String)> {
    let span = hi - lo;
    let e0 = (span / 20.0).log10().floor() as i32;
    let mut last = Vec::new();
    for e in e0..e0 + 5 {
        for m in [1.0, 2.0, 5.0] {
            let step = nice(m, e);
            if step < min_step * (1.0 - 1e-9) {
                continue;
            }
            let (k0, k1) = ((lo / step - 1e-9).ceil() as i64, (hi / step + 1e-9).floor() as i64);
            if k1 - k0 > 7 {
                continue;
            }
            let ticks: Vec<(f64, String)> = (k0..=k1)
                .map(|k| {
                    let v = if e < 0 { (k as f64 * m) / 10f64.powi(-e) } else { k as f64 * step };
                    (v, tick_label(v, 5.0 * step))
                })
                .collect();
            if ticks.len() >= 2 {
                if labels_fit(&ticks, lo, hi, len, along_x) {
                    return ticks;
                }
                last = ticks;
            }
        }
    }
    if last.is_empty() { vec![(lo, tick_label(lo, span)), (hi, tick_label(hi, span))] } else { last }
}

/// The label of a tick on a logarithmic axis: up to three significant digits.
fn log_label(v: f64) -> String {
    if !(1e-3..1e5).contains(&v) {
        let e = v.log10().floor() as i32;
        let m = (v / 10f64.powi(e) * 100.0).round() / 100.0;
        return format!("{m}e{e}");
    }
    let d = (2 - v.log10().floor() as i32).max(0) as usize;
    let s = format!("{v:.d$}");
    if s.contains('.') { s.trim_end_matches('0').trim_end_matches('.').to_string() } else { s }
}

/// Ticks of a logarithmic axis over `lo..hi` (log10 of the value): the densest of the
/// mantissa sets (1..9, 1-1.5-2-3-4-5-6-8, 1-2-3-5, 1-2-5, decades) with 3 to 8 ticks whose
/// labels fit; round linear ticks where the range is too narrow for any.
fn log_ticks(lo: f64, hi: f64, len: f64) -> Vec<(f64, String)> {
    let sets: [&[f64]; 5] = [
        &[1.0, 1.2, 1.5, 2.0, 2.5, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0, 9.0],
        &[1.0, 1.5, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0],
        &[1.0, 2.0, 3.0, 5.0],
        &[1.0, 2.0, 5.0],
        &[1.0],
    ];
    let (e0, e1) = (lo.floor() as i32, hi.ceil() as i32);
    let at = |v: f64| v.log10();
    let inside = |v: f64| at(v) >= lo - 1e-9 && at(v) <= hi + 1e-9;
    let mut candidates: Vec<Vec<(f64, String)>> = Vec::new();
    for set in sets {
        let mut t = Vec::new();
        for e in e0..=e1 {
            for &m in set {
                let v = nice(m, e);
                if inside(v) {
                    t.push((at(v), log_label(v)));
                }
            }
        }
        candidates.push(t);
    }
    // decades 2, 5, 10 apart for wide ranges
    for every in [2, 5, 10] {
        let t: Vec<(f64, String)> = (e0..=e1)
            .filter(|e| e.rem_euclid(every) == 0)
            .map(|e| nice(1.0, e))
            .filter(|&v| inside(v))
            .map(|v| (at(v), log_label(v)))
            .collect();
        candidates.push(t);
    }
    for min in [3, 2] {
        if let Some(t) = candidates.iter().find(|t| (min..=8).contains(&t.len()) && labels_fit(t, lo, hi, len, true)) {
            return t.clone();
        }
    }
    // too narrow: round values, placed logarithmically
    let (a, b) = (10f64.powf(lo), 10f64.powf(hi));
    let pos = |v: f64| (v.log10() - lo) / (hi - lo) * len;
    let mut lin = linear_ticks(a, b, len, true, 0.0);
    // the linear choice measured its labels on a linear axis: thin until they fit here
    while lin.len() > 2
        && !lin
            .windows(2)
            .all(|w| pos(w[1].0) - pos(w[0].0) >= (text_w(&w[0].1, TEXT_PT) + text_w(&w[1].1, TEXT_PT)) / 2.0 + 5.0)
    {
        lin = lin.into_iter().step_by(2).collect();
    }
    lin.into_iter().filter(|(v, _)| *v > 0.0).map(|(v, l)| (v.log10(), l)).collect()
}

/// A legend entry's mark.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Mark {
    Fill(RGBColor),
    Dash(RGBColor),
    Dot(RGBColor),
    Cross(RGBColor),
}

/// What the plot holds.
#[derive(Clone, Debug)]
enum Body {
    Histogram { bins: Option<Bins>, limits: Vec<(f64, RGBColor)> },
    Scatter { passed: Vec<(f64, f64)>, failed: Vec<(f64, f64)>, limits: Vec<(f64, RGBColor)> },
}

/// The label of a vertical limit line above the plot.
#[derive(Clone, Debug)]
struct LimitLabel {
    /// Left edge [pt].
    left: f64,
    text: String,
    color: RGBColor,
    /// Where its line is [pt from the figure's left].
    at: f64,
}

/// A laid-out figure, sizes in points.
#[derive(Clone, Debug)]
struct Fig {
    height: f64,
    title: Vec<String>,
    caption: Vec<String>,
    legend: Vec<Vec<(String, Mark)>>,
    /// Labels of vertical limit lines, in rows (the first nearest the plot).
    limit_labels: Vec<Vec<LimitLabel>>,
    /// Top of the chart [pt].
    chart_top: f64,
    /// Width of the y-axis area (tick labels and title) [pt].
    y_area: f64,
    x: Axis,
    y: Axis,
    x_label: Vec<String>,
    y_label: Vec<String>,
    /// Drawn in the middle of an empty plot.
    note: Option<String>,
    body: Body,
}

impl Fig {
    fn width() -> f64 {
        Width::OneColumn.points()
    }
    fn plot_left(&self) -> f64 {
        MARGIN_LEFT_PT + self.y_area
    }
    fn plot_w(&self) -> f64 {
        Self::width() - self.plot_left() - MARGIN_RIGHT_PT
    }
}

/// Height of the plot itself with `x_lines` lines of x-axis title [pt].
fn plot_h(x_lines: usize) -> f64 {
    CHART_PT - X_AXIS_PT - TOP_PT - ROW_PT * (x_lines.max(1) - 1) as f64
}

/// Width of the y-axis area for these tick labels and title lines [pt].
fn y_area(ticks: &[(f64, String)], title_lines: usize) -> f64 {
    let widest = ticks.iter().map(|t| text_w(&t.1, TEXT_PT)).fold(0.0, f64::max);
    (widest + 8.0 + ROW_PT * title_lines as f64).max(30.0)
}

/// Legend rows: the entries that fit `width` [pt] each.
fn legend_rows(entries: Vec<(String, Mark)>, width: f64) -> Vec<Vec<(String, Mark)>> {
    pack_rows(entries, width, |e| entry_width(&e.0))
}

fn entry_width(label: &str) -> f64 {
    14.0 + 3.0 + 8.0 + text_w(label, TEXT_PT)
}

/// "1000 runs, 30 failed, 5 n/a (no value, not binned)" for a histogram, "1000 runs, 30
/// failed, 12 runs without a value (not drawn)" for a scatter.
fn counts_caption(runs: usize, failed: usize, missing: usize, histogram: bool) -> String {
    let runs_s = if runs == 1 { "1 run".to_string() } else { format!("{runs} runs") };
    let missing_s = match (missing, histogram) {
        (0, _) => "all with a value".to_string(),
        (n, true) => format!("{n} n/a (no value, not binned)"),
        (1, false) => "1 run without a value (not drawn)".to_string(),
        (n, false) => format!("{n} runs without a value (not drawn)"),
    };
    format!("{runs_s}, {failed} failed, {missing_s}")
}

fn check_limits(limits: &[Limit]) -> Result<(), String> {
    match limits.iter().find(|l| !l.value.is_finite()) {
        Some(l) => Err(format!("the limit \"{}\" is not a finite value ({})", l.label, l.value)),
        None => Ok(()),
    }
}

/// Lay out the title, the caption and the legend from the top; returns their height.
fn head(title: &str, caption: &str, legend: &[Vec<(String, Mark)>]) -> (Vec<String>, Vec<String>, f64) {
    let w = Fig::width();
    let title = wrap_lines(title, w - 8.0, TITLE_PT);
    let caption = wrap_lines(caption, w - 8.0, TEXT_PT);
    let h = 4.0 + TITLE_PT * 1.35 * title.len() as f64 + 2.0 + ROW_PT * (caption.len() + legend.len()) as f64;
    (title, caption, h)
}

fn histogram_figure(h: &Histogram) -> Result<Fig, String> {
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

fn scatter_figure(s: &Scatter) -> Result<Fig, String> {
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

/// A linear coordinate whose grid lines and labels are exactly the given ticks
/// (plotters' `WithKeyPoints` has no mesh formatting for `f64`).
struct Ticked {
    inner: RangedCoordf64,
    keys: Vec<f64>,
}

impl Ranged for Ticked {
    type FormatOption = DefaultFormatting;
    type ValueType = f64;

    fn map(&self, v: &f64, limit: (i32, i32)) -> i32 {
        self.inner.map(v, limit)
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if hint.weight().allow_light_points() { Vec::new() } else { self.keys.clone() }
    }

    fn range(&self) -> std::ops::Range<f64> {
        self.inner.range()
    }
}

fn ticked(a: &Axis) -> Ticked {
    Ticked { inner: (a.lo..a.hi).into(), keys: a.ticks.iter().map(|t| t.0).collect() }
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

fn stroke(color: RGBColor, pt: f64, s: f64) -> ShapeStyle {
    color.stroke_width(px(pt, s).max(1) as u32)
}

/// A legend mark 14 pt wide from `x`, centred on `cy`.
fn draw_mark<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, mark: Mark, x: f64, cy: f64, s: f64) -> DrawResult<DB> {
    match mark {
        Mark::Fill(c) => root
            .draw(&Rectangle::new([(px(x + 2.0, s), px(cy - 3.5, s)), (px(x + 12.0, s), px(cy + 3.5, s))], c.filled())),
        Mark::Dash(c) => {
            for k in 0..3 {
                let a = x + k as f64 * 5.0;
                root.draw(&PathElement::new([(px(a, s), px(cy, s)), (px(a + 3.0, s), px(cy, s))], stroke(c, 1.0, s)))?;
            }
            Ok(())
        }
        Mark::Dot(c) => root.draw(&Circle::new((px(x + 7.0, s), px(cy, s)), px(1.3, s) as u32, c.filled())),
        Mark::Cross(c) => root.draw(&Cross::new((px(x + 7.0, s), px(cy, s)), px(2.2, s), stroke(c, 0.7, s))),
    }
}

fn draw_figure<DB: DrawingBackend>(root: &DrawingArea<DB, Shift>, f: &Fig, s: f64) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (w_px, _) = root.dim_in_pixel();
    let mut y = 4.0;
    for line in &f.title {
        root.draw(&Text::new(line.clone(), (px(4.0, s), px(y, s)), text_style(TITLE_PT, s, BLACK)))?;
        y += TITLE_PT * 1.35;
    }
    y += 2.0;
    for line in &f.caption {
        let ts = text_style(TEXT_PT, s, DARK).pos(Pos::new(HPos::Left, VPos::Center));
        root.draw(&Text::new(line.clone(), (px(4.0, s), px(y + ROW_PT / 2.0 - 1.0, s)), ts))?;
        y += ROW_PT;
    }
    for row in &f.legend {
        let mut x = 4.0;
        for (label, mark) in row {
            let cy = y + ROW_PT / 2.0 - 1.0;
            draw_mark(root, *mark, x, cy, s)?;
            let ts = text_style(TEXT_PT, s, DARK).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(label.clone(), (px(x + 17.0, s), px(cy, s)), ts))?;
            x += entry_width(label);
        }
        y += ROW_PT;
    }
    // limit labels: the row nearest the plot last
    for row in f.limit_labels.iter().rev() {
        for l in row {
            let ts = text_style(TEXT_PT, s, l.color).pos(Pos::new(HPos::Left, VPos::Center));
            root.draw(&Text::new(l.text.clone(), (px(l.left, s), px(y + ROW_PT / 2.0, s)), ts))?;
        }
        y += ROW_PT;
    }
    debug_assert!((y - f.chart_top).abs() < 1e-9);
    let top = px(f.chart_top, s);
    let bottom = px(f.chart_top + CHART_PT, s);
    let area = root.clone().shrink((0, top), (w_px, (bottom - top).max(1) as u32));
    draw_chart(&area, f, s)?;
    // a limit's line continues up to its label, unless it would cross a nearer label
    for (r, row) in f.limit_labels.iter().enumerate() {
        for l in row {
            // `x` within the text of `p`, widened by `pad` [pt]
            let over =
                |p: &LimitLabel, x: f64, pad: f64| x >= p.left - pad && x <= p.left + text_w(&p.text, TEXT_PT) + pad;
            let crosses = f.limit_labels[..r].iter().flatten().any(|p| over(p, l.at, 2.0));
            if !over(l, l.at, 0.0) || crosses {
                continue;
            }
            let (x, y0, y1) = (px(l.at, s), px(f.chart_top + TOP_PT, s), px(f.chart_top - 1.0 - ROW_PT * r as f64, s));
            let pts = [(f64::from(x), f64::from(y0)), (f64::from(x), f64::from(y1))];
            for d in dash(&pts, (1.0, 1.0), 3.0 * s, 2.0 * s) {
                let d: Vec<(i32, i32)> = d.iter().map(|p| (p.0.round() as i32, p.1.round() as i32)).collect();
                root.draw(&PathElement::new(d, stroke(l.color, 1.0, s)))?;
            }
        }
    }
    // axis titles, wrapped: x centred below the tick labels, y rotated left of them
    let plot_top = f.chart_top + TOP_PT;
    let plot_bottom = plot_top + plot_h(f.x_label.len());
    let cx = f.plot_left() + f.plot_w() / 2.0;
    for (i, line) in f.x_label.iter().enumerate() {
        let ts = text_style(TEXT_PT, s, BLACK).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(line.clone(), (px(cx, s), px(plot_bottom + 13.0 + ROW_PT * i as f64, s)), ts))?;
    }
    let cy = (plot_top + plot_bottom) / 2.0;
    for (i, line) in f.y_label.iter().enumerate() {
        let ts =
            text_style(TEXT_PT, s, BLACK).transform(FontTransform::Rotate270).pos(Pos::new(HPos::Center, VPos::Top));
        root.draw(&Text::new(line.clone(), (px(MARGIN_LEFT_PT + 1.0 + ROW_PT * i as f64, s), px(cy, s)), ts))?;
    }
    Ok(())
}

fn draw_chart<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, f: &Fig, s: f64) -> DrawResult<DB> {
    let (x0, x1, y0, y1) = (f.x.lo, f.x.hi, f.y.lo, f.y.hi);
    let x_area = CHART_PT - TOP_PT - plot_h(f.x_label.len());
    let mut chart = ChartBuilder::on(area)
        .margin_left(px(MARGIN_LEFT_PT, s) as u32)
        .margin_right(px(MARGIN_RIGHT_PT, s) as u32)
        .margin_top(px(TOP_PT, s) as u32)
        .x_label_area_size(px(x_area, s) as u32)
        .y_label_area_size(px(f.y_area, s) as u32)
        .build_cartesian_2d(ticked(&f.x), ticked(&f.y))?;
    let label = |ticks: &[(f64, String)], v: f64| {
        ticks.iter().find(|t| (t.0 - v).abs() <= 1e-9 * (1.0 + v.abs())).map_or_else(String::new, |t| t.1.clone())
    };
    chart
        .configure_mesh()
        .label_style(text_style(TEXT_PT, s, BLACK))
        .bold_line_style(GRID.stroke_width(px(0.4, s).max(1) as u32))
        .light_line_style(TRANSPARENT)
        .axis_style(AXIS.stroke_width(px(0.6, s).max(1) as u32))
        .set_all_tick_mark_size(px(2.0, s) as u32)
        .x_label_formatter(&|v| label(&f.x.ticks, *v))
        .y_label_formatter(&|v| label(&f.y.ticks, *v))
        .draw()?;
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let scale = (f64::from(pw) / (x1 - x0), f64::from(ph) / (y1 - y0));
    let dashed = |pts: [(f64, f64); 2]| dash(&pts, scale, 3.0 * s, 2.0 * s);
    match &f.body {
        Body::Histogram { bins, limits } => {
            if let Some(b) = bins {
                let min_h = MIN_BAR_PT * s / scale.1;
                let sep = WHITE.stroke_width(px(0.25, s).max(1) as u32);
                let n = b.counts.len();
                let bars =
                    b.counts.iter().copied().enumerate().chain((b.overflow != (0, 0)).then_some((n + 1, b.overflow)));
                for (i, (p, fl)) in bars {
                    let (a, c) = (b.start + b.width * i as f64, b.start + b.width * (i + 1) as f64);
                    let hp = if p > 0 { (p as f64).max(min_h) } else { 0.0 };
                    let hf = if fl > 0 { (fl as f64).max(min_h) } else { 0.0 };
                    for (lo, hi, color) in [(0.0, hp, PASSED_BAR), (hp, hp + hf, FAILED)] {
                        if hi > lo {
                            let r = [(a, lo), (c, hi.min(y1))];
                            chart.draw_series([Rectangle::new(r, color.filled()), Rectangle::new(r, sep)])?;
                        }
                    }
                }
                if b.overflow != (0, 0) {
                    // the overflow bar's label, right-aligned on it, over the empty gap bin
                    let (p, fl) = b.overflow;
                    let top = ((p as f64).max(min_h) * f64::from(u8::from(p > 0)))
                        + ((fl as f64).max(min_h) * f64::from(u8::from(fl > 0)));
                    let x = b.start + b.width * (n + 2) as f64;
                    let y = (top + 2.0 * s / scale.1).min(y1 - TEXT_PT * 1.2 * s / scale.1);
                    let ts = text_style(TEXT_PT, s, DARK).pos(Pos::new(HPos::Right, VPos::Bottom));
                    let text = format!("> {}", tick_label(b.end(), b.end() - b.start));
                    chart.draw_series([Text::new(text, (x, y), ts)])?;
                }
            }
            for &(v, color) in limits {
                for d in dashed([(v, y0), (v, y1)]) {
                    chart.draw_series(LineSeries::new(d, stroke(color, 1.0, s)))?;
                }
            }
        }
        Body::Scatter { passed, failed, limits } => {
            for &(v, color) in limits {
                for d in dashed([(x0, v), (x1, v)]) {
                    chart.draw_series(LineSeries::new(d, stroke(color, 1.0, s)))?;
                }
            }
            let r = px(1.0, s) as u32;
            chart.draw_series(passed.iter().map(|&p| Circle::new(p, r, PASSED.filled())))?;
            let st = stroke(FAILED, 0.7, s);
            chart.draw_series(failed.iter().map(|&p| Cross::new(p, px(2.2, s), st)))?;
        }
    }
    if let Some(note) = &f.note {
        // on a white box, so a limit line does not run through it
        let (w, h) = (text_w(note, TEXT_PT) + 6.0, TEXT_PT * 1.6);
        let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
        let (dx, dy) = (w / 2.0 * s / scale.0, h / 2.0 * s / scale.1);
        chart.draw_series([Rectangle::new([(cx - dx, cy - dy), (cx + dx, cy + dy)], WHITE.filled())])?;
        let ts = text_style(TEXT_PT, s, DARK).pos(Pos::new(HPos::Center, VPos::Center));
        chart.draw_series([Text::new(note.clone(), (cx, cy), ts)])?;
    }
    Ok(())
}

/// Draw `f` as `<stem>.svg` (sized in inches, so it prints at the column width) and
/// `<stem>.png` (300 dpi) into `dir`, as [`crate::plots::write`] does.
fn render(dir: &Path, stem: &str, f: &Fig) -> Result<Vec<PathBuf>, String> {
    let s = PX_PER_PT;
    let (w_pt, h_pt) = (Fig::width(), f.height);
    let (w, h) = ((w_pt * s).round() as u32, (h_pt * s).round() as u32);
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let e = |p: &Path, x: String| format!("{}: drawing the figure failed: {x}", p.display());
    let mut svg = String::new();
    {
        let root = Fonted { inner: SVGBackend::with_string(&mut svg, (w, h)), raster: false }.into_drawing_area();
        draw_figure(&root, f, s).map_err(|x| e(&svg_path, x.to_string()))?;
        root.present().map_err(|x| e(&svg_path, x.to_string()))?;
    }
    let svg = svg.replacen(
        &format!("width=\"{w}\" height=\"{h}\""),
        &format!("width=\"{:.3}in\" height=\"{:.3}in\"", w_pt / 72.0, h_pt / 72.0),
        1,
    );
    std::fs::write(&svg_path, svg).map_err(|x| format!("{}: {x}", svg_path.display()))?;
    let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
    {
        let root = Fonted { inner: BitMapBackend::with_buffer(&mut buf, (w, h)), raster: true }.into_drawing_area();
        draw_figure(&root, f, s).map_err(|x| e(&png_path, x.to_string()))?;
        root.present().map_err(|x| e(&png_path, x.to_string()))?;
    }
    let png = encode_png(&buf, w, h).map_err(|x| format!("{}: {x}", png_path.display()))?;
    std::fs::write(&png_path, png).map_err(|x| format!("{}: {x}", png_path.display()))?;
    Ok(vec![svg_path, png_path])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic uniform draw in 0..1 (splitmix64).
    fn uniform(state: &mut u64) -> f64 {
        *state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = *state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        ((z ^ (z >> 31)) >> 11) as f64 / (1u64 << 53) as f64
    }

    /// A skewed sample like a study's dn_t23: log-normal around 3 rpm, the first 30 runs
    /// failed (above 11 rpm, one at 300 rpm), the last 5 without a value.
    fn skewed() -> (Vec<f64>, Vec<bool>) {
        let mut st = 7;
        let mut values = Vec::new();
        let mut failed = Vec::new();
        for i in 0..1000 {
            let (u1, u2) = (uniform(&mut st).max(1e-12), uniform(&mut st));
            let z = (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
            let v = match i {
                0 => 300.0,
                1..30 => 11.5 + 40.0 * uniform(&mut st),
                995.. => f64::NAN,
                _ => (3.0 * (0.45 * z).exp()).min(10.9),
            };
            values.push(v);
            failed.push(i < 30 || i == 997);
        }
        (values, failed)
    }

    /// The histogram of [`skewed`] values, with the paper's 11 rpm limit.
    fn dn_t23_histogram<'a>(values: &'a [f64], failed: &'a [bool]) -> Histogram<'a> {
        Histogram {
            title: "dn_t23 over 1000 runs".into(),
            x_label: "dn_t23 [rpm]".into(),
            values,
            failed,
            limits: vec![limit(11.0, "pass: <= 11 rpm")],
        }
    }

    fn limit(value: f64, label: &str) -> Limit {
        Limit { value, label: label.into() }
    }

    /// The width and height of a PNG [px].
    fn png_size(path: &Path) -> (u32, u32) {
        let dec = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).expect("the PNG opens")));
        let reader = dec.read_info().expect("a valid PNG");
        let info = reader.info();
        (info.width, info.height)
    }

    /// Every text of an SVG (user units of 1/300 in) is at least 8 pt.
    fn assert_text_at_least_8_pt(svg: &str) {
        let sizes: Vec<f64> = svg
            .split("font-size=\"")
            .skip(1)
            .map(|rest| rest.split('"').next().and_then(|v| v.parse().ok()).expect("a size"))
            .collect();
        assert!(sizes.len() > 10, "{} texts", sizes.len());
        assert!(sizes.iter().all(|&px| px >= 8.0 * PX_PER_PT - 1e-6), "{sizes:?}");
    }

    fn one_column_px() -> u32 {
        (252.0 * PX_PER_PT).round() as u32
    }

    #[test]
    fn a_histogram_is_written_as_png_and_svg_with_the_limit_inside_its_range() {
        let (values, failed) = skewed();
        let h = dn_t23_histogram(&values, &failed);
        let dir = tempfile::tempdir().expect("a temp dir");
        let paths = write_histogram(dir.path(), "dn_t23", &h).expect("written");
        assert_eq!(paths, vec![dir.path().join("dn_t23.svg"), dir.path().join("dn_t23.png")]);
        let (w, ht) = png_size(&paths[1]);
        assert_eq!(w, one_column_px());
        assert!(ht > w / 2 && ht < w, "{w} x {ht}");
        let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
        assert!(svg.contains("width=\"3.500in\""), "sized to the column");
        for text in ["dn_t23 over 1000 runs", "dn_t23 [rpm]", "pass: &lt;= 11 rpm", "passed", "failed", "runs"] {
            assert!(svg.contains(text), "the SVG shows {text:?}");
        }
        assert!(svg.contains("1000 runs, 31 failed, 5 n/a (no value, not binned)"), "the counts");
        assert_text_at_least_8_pt(&svg);
        let fig = histogram_figure(&h).expect("laid out");
        assert!(fig.x.lo < 11.0 && 11.0 < fig.x.hi, "the limit is on the axis");
        let Body::Histogram { bins: Some(b), .. } = &fig.body else { panic!("bins") };
        assert!((10..=60).contains(&b.counts.len()), "{} bins", b.counts.len());
        assert!(b.end() < 300.0 && b.overflow.0 + b.overflow.1 >= 1, "the 300 rpm outlier in the overflow bar: {b:?}");
        let (p, f): (usize, usize) = b.counts.iter().chain([&b.overflow]).fold((0, 0), |a, c| (a.0 + c.0, a.1 + c.1));
        assert_eq!((p + f, f), (995, 30), "every finite value is binned, the n/a one is not");
        assert!(svg.contains(": last bar"), "the caption says how many are beyond the bins");
    }

    #[test]
    fn bins_have_a_round_width_and_cover_the_values_and_the_limits() {
        let values: Vec<f64> = (0..200).map(|i| 1.0 + i as f64 * 0.03).collect();
        let failed = vec![false; values.len()];
        let b = bins(&values, &failed, &[11.0]).expect("bins");
        assert!(b.start <= 1.0 && b.end() >= 11.0, "{b:?}");
        let m = b.width / 10f64.powf(b.width.log10().floor());
        assert!([1.0, 2.0, 2.5, 5.0].iter().any(|r| (m - r).abs() < 1e-9), "round width {}", b.width);
        assert!((b.start / b.width - (b.start / b.width).round()).abs() < 1e-9, "edges on multiples");
        assert_eq!(b.counts.iter().map(|c| c.0).sum::<usize>(), 200);
    }

    #[test]
    fn a_histogram_of_equal_values_or_of_one_value_still_writes_a_figure() {
        let dir = tempfile::tempdir().expect("a temp dir");
        for (stem, values) in [("equal", vec![2.0; 50]), ("one", vec![0.0])] {
            let failed = vec![false; values.len()];
            let h = Histogram {
                title: "dn_t23".into(),
                x_label: "dn_t23 [rpm]".into(),
                values: &values,
                failed: &failed,
                limits: Vec::new(),
            };
            let fig = histogram_figure(&h).expect("laid out");
            assert!(fig.x.lo.is_finite() && fig.x.hi > fig.x.lo && fig.x.ticks.len() >= 2, "{:?}", fig.x);
            assert!(fig.x.lo < values[0] && values[0] < fig.x.hi);
            let Body::Histogram { bins: Some(b), .. } = &fig.body else { panic!("bins") };
            assert_eq!(b.counts.iter().filter(|c| c.0 > 0).count(), 1, "one bar");
            let paths = write_histogram(dir.path(), stem, &h).expect("written");
            assert_eq!(png_size(&paths[1]).0, one_column_px());
        }
    }

    #[test]
    fn a_histogram_of_no_finite_value_still_writes_a_figure() {
        let values = [f64::NAN, f64::INFINITY, f64::NAN];
        let failed = [true, false, false];
        let h = Histogram {
            title: "t_conv over 3 runs".into(),
            x_label: "t_conv [s]".into(),
            values: &values,
            failed: &failed,
            limits: vec![limit(0.7, "pass: <= 0.7 s")],
        };
        let dir = tempfile::tempdir().expect("a temp dir");
        let paths = write_histogram(dir.path(), "t_conv", &h).expect("written");
        assert_eq!(png_size(&paths[1]).0, one_column_px());
        let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
        assert!(svg.contains(NO_VALUE_NOTE) && svg.contains("pass: &lt;= 0.7 s"));
        assert!(svg.contains("3 runs, 1 failed, 3 n/a"));
        assert!(!svg.contains("NaN") && !svg.contains("inf"), "no NaN axis");
        let empty = Histogram { values: &[], failed: &[], limits: Vec::new(), ..h };
        let paths = write_histogram(dir.path(), "empty", &empty).expect("written");
        assert!(std::fs::read_to_string(&paths[0]).expect("reads").contains(NO_VALUE_NOTE));
    }

    #[test]
    fn inputs_that_do_not_match_are_refused_with_the_reason() {
        let dir = tempfile::tempdir().expect("a temp dir");
        let h =
            Histogram { title: "t".into(), x_label: "x".into(), values: &[1.0, 2.0], failed: &[false], limits: vec![] };
        assert!(write_histogram(dir.path(), "h", &h).expect_err("refused").contains("2 values but 1"));
        let h = Histogram { failed: &[false, false], limits: vec![limit(f64::NAN, "pass")], ..h };
        assert!(write_histogram(dir.path(), "h", &h).expect_err("refused").contains("not a finite"));
        let s = Scatter {
            title: "t".into(),
            x_label: "x".into(),
            y_label: "y".into(),
            x: &[1.0],
            y: &[1.0, 2.0],
            failed: &[false],
            log_x: false,
            y_limits: vec![],
        };
        assert!(write_scatter(dir.path(), "s", &s).is_err());
        assert!(std::fs::read_dir(dir.path()).expect("lists").next().is_none(), "nothing written");
    }

    fn sample_scatter<'a>(x: &'a [f64], y: &'a [f64], failed: &'a [bool]) -> Scatter<'a> {
        Scatter {
            title: "dn_t23 against the plant's R_c".into(),
            x_label: "plant.R_c [Ohm]".into(),
            y_label: "dn_t23 [rpm]".into(),
            x,
            y,
            failed,
            log_x: true,
            y_limits: vec![limit(11.0, "pass: <= 11 rpm")],
        }
    }

    /// x log-uniform 0.5..2, y the skewed sample with 12 runs without a value.
    fn scatter_data() -> (Vec<f64>, Vec<f64>, Vec<bool>) {
        let (mut y, failed) = skewed();
        let mut st = 11;
        let x: Vec<f64> = (0..1000).map(|_| 0.5 * 4f64.powf(uniform(&mut st))).collect();
        for v in &mut y[983..] {
            *v = f64::NAN;
        }
        (x, y, failed)
    }

    #[test]
    fn a_scatter_counts_the_runs_without_a_value() {
        let (x, y, failed) = scatter_data();
        let s = sample_scatter(&x, &y, &failed);
        let dir = tempfile::tempdir().expect("a temp dir");
        let paths = write_scatter(dir.path(), "rc", &s).expect("written");
        assert_eq!(png_size(&paths[1]).0, one_column_px());
        let svg = std::fs::read_to_string(&paths[0]).expect("the SVG reads");
        assert!(svg.contains("1000 runs, 31 failed, 17 runs without a value (not drawn)"), "the counts");
        assert_text_at_least_8_pt(&svg);
        for text in ["plant.R_c [Ohm]", "dn_t23 [rpm]", "pass: &lt;= 11 rpm", "passed", "failed"] {
            assert!(svg.contains(text), "the SVG shows {text:?}");
        }
        let fig = scatter_figure(&s).expect("laid out");
        let Body::Scatter { passed, failed: crosses, .. } = &fig.body else { panic!("a scatter") };
        assert_eq!(passed.len() + crosses.len(), 983);
        assert_eq!(crosses.len(), 30);
        assert!(fig.y.lo < 11.0 && fig.y.hi > 300.0, "the limit and the outlier are on the axis");
    }

    #[test]
    fn a_logarithmic_axis_has_round_ticks_whose_labels_do_not_overlap() {
        let (lo, hi) = (0.5f64.log10() - 0.02, 2f64.log10() + 0.02);
        let t = log_ticks(lo, hi, 190.0);
        assert!(t.len() >= 3, "{t:?}");
        assert!(
            t.iter().any(|(_, l)| l == "1") && t.iter().any(|(_, l)| l == "0.5") && t.iter().any(|(_, l)| l == "2")
        );
        assert!(labels_fit(&t, lo, hi, 190.0, true));
        let wide = log_ticks(-6.0, 3.0, 190.0);
        assert!((3..=8).contains(&wide.len()) && labels_fit(&wide, -6.0, 3.0, 190.0, true), "{wide:?}");
        let narrow = log_ticks(1.01f64.log10(), 1.09f64.log10(), 190.0);
        assert!(narrow.len() >= 2 && narrow.iter().all(|(v, _)| v.is_finite()), "{narrow:?}");
        assert_eq!([log_label(0.6), log_label(1.5), log_label(100.0), log_label(2e-5)], ["0.6", "1.5", "100", "2e-5"]);
    }

    #[test]
    fn a_scatter_without_any_value_still_writes_a_figure() {
        let x = [1.0, 2.0];
        let y = [f64::NAN, f64::NAN];
        let s = Scatter { log_x: false, ..sample_scatter(&x, &y, &[false, true]) };
        let dir = tempfile::tempdir().expect("a temp dir");
        let paths = write_scatter(dir.path(), "none", &s).expect("written");
        let svg = std::fs::read_to_string(&paths[0]).expect("reads");
        assert!(svg.contains(NO_VALUE_NOTE) && svg.contains("2 runs without a value"));
        assert!(!svg.contains("NaN"));
    }

    #[test]
    fn the_same_input_gives_byte_identical_files() {
        let (values, failed) = skewed();
        let h = dn_t23_histogram(&values, &failed);
        let (x, y, sf) = scatter_data();
        let s = sample_scatter(&x, &y, &sf);
        let (a, b) = (tempfile::tempdir().expect("a temp dir"), tempfile::tempdir().expect("a temp dir"));
        let mut files = write_histogram(a.path(), "h", &h).expect("written");
        files.extend(write_scatter(a.path(), "s", &s).expect("written"));
        write_histogram(b.path(), "h", &h).expect("written");
        write_scatter(b.path(), "s", &s).expect("written");
        for f in files {
            let other = b.path().join(f.file_name().expect("a name"));
            assert_eq!(std::fs::read(&f).expect("reads"), std::fs::read(&other).expect("reads"), "{}", f.display());
        }
    }
}
