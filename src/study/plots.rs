//! Figures of a study as SVG and PNG: a title, an optional strip of the controller's mode
//! intervals (one labelled row per run), and panels stacked on one time axis each, with
//! lines, filled envelopes, faint mode bands behind the data, and the legend in its own
//! row above each panel (never over the data).
//!
//! Owns: layout (sized in points for one or two paper columns), decimation (min/max per
//! bucket, so peaks survive), clipping, tick labels, and drawing with plotters (SVG
//! backend, and the bitmap backend encoded to PNG with the embedded font of [`font`]).
//! Must not compute anything about the drive: it draws what it is given.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_bitmap::BitMapBackend;

use super::font::{self, FAMILY, Fonted, SIZE_PER_EM};

/// Pixels (and SVG user units) per point: 300 dpi.
pub const PX_PER_PT: f64 = 300.0 / 72.0;

/// Paper widths [pt].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Width {
    /// One column of a two-column paper: 3.5 in.
    OneColumn,
    /// The full text width of a two-column paper: 7.16 in.
    TwoColumns,
}

impl Width {
    /// The width in points.
    pub fn points(self) -> f64 {
        match self {
            Width::OneColumn => 252.0,
            Width::TwoColumns => 516.0,
        }
    }
    /// Height of a panel's chart (axes and ticks included) [pt].
    fn chart_height(self) -> f64 {
        match self {
            Width::OneColumn => 92.0,
            Width::TwoColumns => 100.0,
        }
    }
}

/// Font sizes [pt]: every text is at least 8 pt at the figure's paper width.
const TEXT_PT: f64 = 8.0;
const TITLE_PT: f64 = 9.0;

/// One line.
#[derive(Clone, Debug)]
pub struct Line {
    /// Legend label.
    pub label: String,
    /// Time [s].
    pub t: Vec<f64>,
    /// Values.
    pub y: Vec<f64>,
    /// Colour.
    pub color: RGBColor,
    /// Width [pt].
    pub width: f64,
    /// Dashed.
    pub dashed: bool,
}

/// A filled band between `lo` and `hi`.
#[derive(Clone, Debug)]
pub struct Envelope {
    /// Legend label.
    pub label: String,
    /// Time [s].
    pub t: Vec<f64>,
    /// Lower bound.
    pub lo: Vec<f64>,
    /// Upper bound.
    pub hi: Vec<f64>,
    /// Colour (drawn translucent).
    pub color: RGBColor,
}

/// A time interval, e.g. one controller mode.
#[derive(Clone, Debug, PartialEq)]
pub struct Band {
    /// Start [s].
    pub t0: f64,
    /// End [s].
    pub t1: f64,
    /// Label written into the band where it fits.
    pub label: String,
    /// Shorter label, written where `label` does not fit.
    pub short: String,
    /// Fill colour.
    pub color: RGBColor,
}

/// One panel.
#[derive(Clone, Debug, Default)]
pub struct Panel {
    /// Title (what is shown).
    pub title: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// Time window [s].
    pub x: (f64, f64),
    /// Fixed y range (else from the data in the window).
    pub y: Option<(f64, f64)>,
    /// Envelopes (drawn first).
    pub envelopes: Vec<Envelope>,
    /// Lines, drawn in order (the last on top).
    pub lines: Vec<Line>,
    /// Bands drawn faintly behind the data.
    pub shade: Vec<Band>,
}

impl Panel {
    /// A panel titled `title` with the y-axis label `y_label` over the window `x`, shaded
    /// with `shade`, no data yet.
    pub fn new(title: impl Into<String>, y_label: &str, x: (f64, f64), shade: &[Band]) -> Panel {
        Panel { title: title.into(), y_label: y_label.into(), x, shade: shade.to_vec(), ..Default::default() }
    }
}

/// One figure.
#[derive(Clone, Debug, Default)]
pub struct Figure {
    /// Title (what is shown).
    pub title: String,
    /// Mode strip: per run its name and its mode intervals (empty: no strip).
    pub strip: Vec<(String, Vec<Band>)>,
    /// Time window of the strip [s].
    pub strip_x: (f64, f64),
    /// Panels, top to bottom.
    pub panels: Vec<Panel>,
}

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
        let mut nan = None;
        for i in start..end {
            if y[i].is_nan() {
                nan = Some(i);
                continue;
            }
            if y[i] < y[lo] || y[lo].is_nan() {
                lo = i;
            }
            if y[i] > y[hi] || y[hi].is_nan() {
                hi = i;
            }
        }
        let (a, b) = if lo <= hi { (lo, hi) } else { (hi, lo) };
        out.push((t[a], y[a]));
        if b != a {
            out.push((t[b], y[b]));
        }
        if let Some(i) = nan {
            out.push((t[i], f64::NAN));
        }
    }
    out
}

/// Pieces of a polyline inside `lo..=hi` (NaN and leaving the range break it; the
/// crossings are interpolated onto the edge).
pub fn clip(points: &[(f64, f64)], lo: f64, hi: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    let inside = |y: f64| y >= lo && y <= hi;
    let edge = |a: (f64, f64), b: (f64, f64)| {
        let e = if b.1 > hi || a.1 > hi { hi } else { lo };
        let f = if b.1 == a.1 { 0.0 } else { (e - a.1) / (b.1 - a.1) };
        (a.0 + f.clamp(0.0, 1.0) * (b.0 - a.0), e)
    };
    for (i, &p) in points.iter().enumerate() {
        let prev = i.checked_sub(1).map(|j| points[j]);
        if p.1.is_nan() {
            if cur.len() > 1 {
                out.push(std::mem::take(&mut cur));
            }
            cur.clear();
            continue;
        }
        match (prev, inside(p.1)) {
            (Some(q), true) if !q.1.is_nan() && !inside(q.1) => cur.push(edge(q, p)),
            (Some(q), false) if !q.1.is_nan() && inside(q.1) => {
                cur.push(edge(q, p));
                out.push(std::mem::take(&mut cur));
            }
            _ => {}
        }
        if inside(p.1) {
            cur.push(p);
        }
    }
    if cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// Drop points closer than `min_px` to the last kept one (the bitmap backend draws a
/// zero-length thick segment as a line across the whole image).
pub fn thin(points: &[(f64, f64)], scale: (f64, f64), min_px: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::with_capacity(points.len());
    for &p in points {
        match out.last() {
            Some(&q) if ((p.0 - q.0) * scale.0).hypot((p.1 - q.1) * scale.1) < min_px => {}
            _ => out.push(p),
        }
    }
    out
}

/// Dashes of `on` px separated by `off` px along a polyline, measured in pixels
/// (`scale` = px per unit of x and of y).
pub fn dash(points: &[(f64, f64)], scale: (f64, f64), on: f64, off: f64) -> Vec<Vec<(f64, f64)>> {
    let mut out = Vec::new();
    let mut cur: Vec<(f64, f64)> = points.first().map(|&p| vec![p]).unwrap_or_default();
    let (mut drawing, mut left) = (true, on);
    for w in points.windows(2) {
        let (a, b) = (w[0], w[1]);
        let len = (((b.0 - a.0) * scale.0).powi(2) + ((b.1 - a.1) * scale.1).powi(2)).sqrt();
        let mut at = 0.0;
        while len - at > left {
            at += left;
            let f = at / len;
            let p = (a.0 + f * (b.0 - a.0), a.1 + f * (b.1 - a.1));
            if drawing {
                cur.push(p);
                out.push(std::mem::take(&mut cur));
            } else {
                cur = vec![p];
            }
            drawing = !drawing;
            left = if drawing { on } else { off };
        }
        left -= len - at;
        if drawing {
            cur.push(b);
        }
    }
    if drawing && cur.len() > 1 {
        out.push(cur);
    }
    out
}

/// The y range of a panel: its data in the window, padded; a constant signal gets a
/// range around its value, no data gets −1..1.
pub fn y_range(p: &Panel) -> (f64, f64) {
    if let Some(r) = p.y {
        return r;
    }
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    let mut see = |t: &[f64], y: &[f64]| {
        for (&t, &v) in t.iter().zip(y) {
            if t >= p.x.0 && t <= p.x.1 && v.is_finite() {
                lo = lo.min(v);
                hi = hi.max(v);
            }
        }
    };
    for l in &p.lines {
        see(&l.t, &l.y);
    }
    for e in &p.envelopes {
        see(&e.t, &e.lo);
        see(&e.t, &e.hi);
    }
    pad_range(lo, hi)
}

/// `lo..hi` padded by 6 %; a degenerate range is widened around its value.
pub fn pad_range(lo: f64, hi: f64) -> (f64, f64) {
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span <= 1e-12 * lo.abs().max(hi.abs()).max(1e-300) || span == 0.0 {
        let pad = (lo.abs() * 0.1).max(1.0);
        return (lo - pad, hi + pad);
    }
    (lo - 0.06 * span, hi + 0.06 * span)
}

/// A tick label: as many decimals as the tick spacing needs; scientific notation for a
/// range or values below 1e-3; exactly `0` at zero.
pub fn tick_label(v: f64, span: f64) -> String {
    let step = span / 5.0;
    if v.abs() <= step * 1e-6 {
        return "0".into();
    }
    if span < 1e-3 || (v.abs() < 1e-3 && span < 1e-2) || v.abs() >= 1e6 {
        return format!("{v:.1e}");
    }
    // the decimals of the spacing, more where the tick itself needs them (2.5 on a 1-step)
    let mut decimals = (-(step.log10().floor()) as i32).clamp(0, 6) as usize;
    while decimals < 8 {
        let p = 10f64.powi(decimals as i32);
        if ((v * p).round() / p - v).abs() <= step * 1e-6 {
            break;
        }
        decimals += 1;
    }
    format!("{v:.decimals$}")
}

/// Legend rows: each row the entries (label, colour, dashed, filled) that fit `width`.
fn legend_rows(p: &Panel, width: f64, s: f64) -> Vec<Vec<(String, RGBColor, bool, bool)>> {
    let mut entries: Vec<(String, RGBColor, bool, bool)> =
        p.envelopes.iter().map(|e| (e.label.clone(), e.color, false, true)).collect();
    entries.extend(p.lines.iter().map(|l| (l.label.clone(), l.color, l.dashed, false)));
    pack_rows(entries, width, |e| entry_width(&e.0, s))
}

/// `entries` in rows of at most `width` (each entry `entry_width` wide; an entry wider than
/// `width` gets a row of its own), in order.
pub(crate) fn pack_rows<T>(entries: Vec<T>, width: f64, entry_width: impl Fn(&T) -> f64) -> Vec<Vec<T>> {
    let mut rows: Vec<Vec<T>> = vec![Vec::new()];
    let mut x = 0.0;
    for e in entries {
        let w = entry_width(&e);
        if x > 0.0 && x + w > width {
            rows.push(Vec::new());
            x = 0.0;
        }
        x += w;
        rows.last_mut().expect("one row").push(e);
    }
    rows.retain(|r| !r.is_empty());
    rows
}

/// `text` broken at spaces into lines no wider than `width` [pt] at `pt` points.
pub fn wrap_lines(text: &str, width: f64, pt: f64) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut cur = String::new();
    for word in text.split(' ') {
        let cand = if cur.is_empty() { word.to_string() } else { format!("{cur} {word}") };
        if !cur.is_empty() && font::measure(&cand, pt * SIZE_PER_EM).0 > width {
            lines.push(std::mem::replace(&mut cur, word.to_string()));
        } else {
            cur = cand;
        }
    }
    if !cur.is_empty() || lines.is_empty() {
        lines.push(cur);
    }
    lines
}

fn entry_width(label: &str, s: f64) -> f64 {
    (14.0 + 3.0 + 8.0) * s + font::measure(label, TEXT_PT * SIZE_PER_EM * s).0
}

const ROW_PT: f64 = 11.0;
const STRIP_ROW_PT: f64 = 11.0;
const X_AXIS_PT: f64 = 24.0;

/// Width of the y-label area [pt] for a figure: tick labels and the axis title, or the
/// widest run name of the strip.
fn y_area_pt(fig: &Figure) -> f64 {
    let names = fig.strip.iter().map(|(n, _)| font::measure(n, TEXT_PT * SIZE_PER_EM).0 + 6.0).fold(0.0, f64::max);
    names.clamp(44.0, 90.0)
}

/// The figure's height [pt] at `width`.
pub fn height_pt(fig: &Figure, width: Width) -> f64 {
    let plot_w = width.points() - y_area_pt(fig) - 14.0;
    let mut h = 4.0 + TITLE_PT * 1.35 * wrap_lines(&fig.title, width.points() - 8.0, TITLE_PT).len() as f64 + 3.0;
    if !fig.strip.is_empty() {
        h += STRIP_ROW_PT * fig.strip.len() as f64 + 6.0;
    }
    for p in &fig.panels {
        let title = wrap_lines(&p.title, plot_w, TEXT_PT).len();
        h += ROW_PT * (title + legend_rows(p, plot_w, 1.0).len()) as f64 + width.chart_height() + 4.0;
    }
    h + 4.0
}

type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

pub(crate) fn text_style(pt: f64, s: f64, color: RGBColor) -> TextStyle<'static> {
    let mut t = TextStyle::from((FAMILY, pt * SIZE_PER_EM * s));
    t.color = color.to_backend_color();
    t
}

pub(crate) fn px(v: f64, s: f64) -> i32 {
    (v * s).round() as i32
}

fn draw_figure<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    fig: &Figure,
    width: Width,
    s: f64,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (w_px, _) = root.dim_in_pixel();
    let ya = y_area_pt(fig);
    let left = 4.0 + ya;
    let plot_w = width.points() - ya - 14.0;
    let mut y = 4.0;
    for line in wrap_lines(&fig.title, width.points() - 8.0, TITLE_PT) {
        root.draw(&Text::new(line, (px(4.0, s), px(y, s)), text_style(TITLE_PT, s, BLACK)))?;
        y += TITLE_PT * 1.35;
    }
    y += 3.0;
    let dark = RGBColor(60, 60, 60);
    if !fig.strip.is_empty() {
        let (t0, t1) = fig.strip_x;
        let x_of = |t: f64| left + (t - t0) / (t1 - t0) * plot_w;
        for (name, bands) in &fig.strip {
            let y0 = y + 1.0;
            let h = STRIP_ROW_PT - 2.0;
            let ts = text_style(TEXT_PT, s, dark).pos(Pos::new(HPos::Right, VPos::Center));
            root.draw(&Text::new(name.clone(), (px(left - 4.0, s), px(y0 + h / 2.0, s)), ts))?;
            for b in bands {
                let (a, c) = (x_of(b.t0.max(t0)), x_of(b.t1.min(t1)));
                if c <= a {
                    continue;
                }
                root.draw(&Rectangle::new([(px(a, s), px(y0, s)), (px(c, s), px(y0 + h, s))], b.color.filled()))?;
                let fits = |l: &str| font::measure(l, TEXT_PT * SIZE_PER_EM).0 + 3.0 < c - a;
                let label = [&b.label, &b.short].into_iter().find(|l| fits(l));
                if let Some(label) = label {
                    let ts = text_style(TEXT_PT, s, BLACK).pos(Pos::new(HPos::Center, VPos::Center));
                    root.draw(&Text::new(label.clone(), (px((a + c) / 2.0, s), px(y0 + h / 2.0, s)), ts))?;
                }
            }
            y += STRIP_ROW_PT;
        }
        y += 6.0;
    }
    for p in &fig.panels {
        let rows = legend_rows(p, plot_w, 1.0);
        for line in wrap_lines(&p.title, plot_w, TEXT_PT) {
            root.draw(&Text::new(line, (px(left, s), px(y, s)), text_style(TEXT_PT, s, BLACK)))?;
            y += ROW_PT;
        }
        for row in &rows {
            let mut x = left;
            for (label, color, dashed, filled) in row {
                let cy = y + ROW_PT / 2.0 - 1.0;
                if *filled {
                    root.draw(&Rectangle::new(
                        [(px(x, s), px(cy - 3.0, s)), (px(x + 14.0, s), px(cy + 3.0, s))],
                        color.mix(0.35).filled(),
                    ))?;
                } else if *dashed {
                    for k in 0..3 {
                        let a = x + k as f64 * 5.0;
                        root.draw(&PathElement::new(
                            [(px(a, s), px(cy, s)), (px(a + 3.0, s), px(cy, s))],
                            color.stroke_width(px(1.2, s) as u32),
                        ))?;
                    }
                } else {
                    root.draw(&PathElement::new(
                        [(px(x, s), px(cy, s)), (px(x + 14.0, s), px(cy, s))],
                        color.stroke_width(px(1.2, s) as u32),
                    ))?;
                }
                let ts = text_style(TEXT_PT, s, dark).pos(Pos::new(HPos::Left, VPos::Center));
                root.draw(&Text::new(label.clone(), (px(x + 17.0, s), px(cy, s)), ts))?;
                x += entry_width(label, 1.0);
            }
            y += ROW_PT;
        }
        let top = px(y, s);
        let bottom = px(y + width.chart_height(), s);
        let area = root.clone().shrink((0, top), (w_px, (bottom - top).max(1) as u32));
        draw_panel(&area, p, ya, s)?;
        y += width.chart_height() + 4.0;
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(area: &DrawingArea<DB, Shift>, p: &Panel, y_area: f64, s: f64) -> DrawResult<DB> {
    let (lo, hi) = y_range(p);
    let (x0, x1) = (p.x.0, p.x.1.max(p.x.0 + 1e-9));
    let mut chart = ChartBuilder::on(area)
        .margin_left(px(4.0, s) as u32)
        .margin_right(px(10.0, s) as u32)
        .x_label_area_size(px(X_AXIS_PT, s) as u32)
        .y_label_area_size(px(y_area, s) as u32)
        .build_cartesian_2d(x0..x1, lo..hi)?;
    let grid = RGBColor(215, 215, 215);
    let (xs, ys) = (x1 - x0, hi - lo);
    chart
        .configure_mesh()
        .x_desc("t [s]")
        .y_desc(p.y_label.as_str())
        .label_style(text_style(TEXT_PT, s, BLACK))
        .axis_desc_style(text_style(TEXT_PT, s, BLACK))
        .bold_line_style(grid.stroke_width(px(0.4, s).max(1) as u32))
        .light_line_style(TRANSPARENT)
        .axis_style(RGBColor(90, 90, 90).stroke_width(px(0.6, s).max(1) as u32))
        .set_all_tick_mark_size(px(2.0, s) as u32)
        .x_labels(6)
        .y_labels(5)
        .x_label_formatter(&|v| tick_label(*v, xs))
        .y_label_formatter(&|v| tick_label(*v, ys))
        .draw()?;
    for b in &p.shade {
        let (a, c) = (b.t0.max(x0), b.t1.min(x1));
        if c > a {
            chart.draw_series(std::iter::once(Rectangle::new([(a, lo), (c, hi)], b.color.mix(0.35).filled())))?;
        }
    }
    let buckets = ((area.dim_in_pixel().0 as f64) / 1.5) as usize;
    let window = |t: &[f64], y: &[f64]| -> (Vec<f64>, Vec<f64>) {
        t.iter().zip(y).filter(|(t, _)| **t >= x0 && **t <= x1).map(|(a, b)| (*a, *b)).unzip()
    };
    for e in &p.envelopes {
        let (t, l) = window(&e.t, &e.lo);
        let (_, h) = window(&e.t, &e.hi);
        let per = t.len().div_ceil(buckets.max(1)).max(1);
        let mut upper = Vec::new();
        let mut lower = Vec::new();
        for k in (0..t.len()).step_by(per) {
            let end = (k + per).min(t.len());
            let mx = h[k..end].iter().copied().filter(|v| v.is_finite()).fold(f64::NEG_INFINITY, f64::max);
            let mn = l[k..end].iter().copied().filter(|v| v.is_finite()).fold(f64::INFINITY, f64::min);
            if mx.is_finite() && mn.is_finite() {
                upper.push((t[k], mx.clamp(lo, hi)));
                lower.push((t[end - 1], mn.clamp(lo, hi)));
            }
        }
        lower.reverse();
        upper.extend(lower);
        if upper.len() > 2 {
            chart.draw_series(std::iter::once(Polygon::new(upper, e.color.mix(0.35).filled())))?;
        }
    }
    let (pw, ph) = chart.plotting_area().dim_in_pixel();
    let scale = (f64::from(pw) / (x1 - x0), f64::from(ph) / (hi - lo));
    for l in &p.lines {
        let (t, y) = window(&l.t, &l.y);
        let pts = decimate(&t, &y, buckets);
        let style = l.color.stroke_width(px(l.width, s).max(1) as u32);
        for piece in clip(&pts, lo, hi) {
            let piece = thin(&piece, scale, 0.75);
            if piece.len() < 2 {
                continue;
            }
            if l.dashed {
                for d in dash(&piece, scale, 3.0 * s, 2.0 * s) {
                    chart.draw_series(LineSeries::new(d, style))?;
                }
            } else {
                chart.draw_series(LineSeries::new(piece, style))?;
            }
        }
    }
    Ok(())
}

/// Write `fig` at `width` as `<stem>.svg` and `<stem>.png` (300 dpi) into `dir`; returns
/// both paths.
pub fn write(dir: &Path, stem: &str, fig: &Figure, width: Width) -> Result<Vec<std::path::PathBuf>, String> {
    let s = PX_PER_PT;
    let (w_pt, h_pt) = (width.points(), height_pt(fig, width));
    let (w, h) = ((w_pt * s).round() as u32, (h_pt * s).round() as u32);
    let svg_path = dir.join(format!("{stem}.svg"));
    let png_path = dir.join(format!("{stem}.png"));
    let e = |p: &Path| {
        let p = p.display().to_string();
        move |e: String| format!("{p}: drawing the figure failed: {e}")
    };
    let mut svg = String::new();
    {
        let root = Fonted { inner: SVGBackend::with_string(&mut svg, (w, h)), raster: false }.into_drawing_area();
        draw_figure(&root, fig, width, s).map_err(|x| e(&svg_path)(x.to_string()))?;
        root.present().map_err(|x| e(&svg_path)(x.to_string()))?;
    }
    // the document's size in inches, so it prints at the column width
    let svg = svg.replacen(
        &format!("width=\"{w}\" height=\"{h}\""),
        &format!("width=\"{:.3}in\" height=\"{:.3}in\"", w_pt / 72.0, h_pt / 72.0),
        1,
    );
    std::fs::write(&svg_path, svg).map_err(|x| format!("{}: {x}", svg_path.display()))?;
    let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
    {
        let root = Fonted { inner: BitMapBackend::with_buffer(&mut buf, (w, h)), raster: true }.into_drawing_area();
        draw_figure(&root, fig, width, s).map_err(|x| e(&png_path)(x.to_string()))?;
        root.present().map_err(|x| e(&png_path)(x.to_string()))?;
    }
    let png = encode_png(&buf, w, h).map_err(|x| format!("{}: {x}", png_path.display()))?;
    std::fs::write(&png_path, png).map_err(|x| format!("{}: {x}", png_path.display()))?;
    Ok(vec![svg_path, png_path])
}

/// RGB8 pixels as a PNG with its physical size (300 dpi) recorded.
pub(crate) fn encode_png(rgb: &[u8], w: u32, h: u32) -> Result<Vec<u8>, png::EncodingError> {
    let mut out = Vec::new();
    {
        let mut enc = png::Encoder::new(&mut out, w, h);
        enc.set_color(png::ColorType::Rgb);
        enc.set_depth(png::BitDepth::Eight);
        let ppm = (PX_PER_PT * 72.0 / 0.0254).round() as u32;
        enc.set_pixel_dims(Some(png::PixelDimensions { xppu: ppm, yppu: ppm, unit: png::Unit::Meter }));
        let mut wr = enc.write_header()?;
        wr.write_image_data(rgb)?;
        wr.finish()?;
    }
    Ok(out)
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

    #[test]
    fn clipping_breaks_a_line_where_it_leaves_the_range_and_lands_on_the_edge() {
        let pts = [(0.0, 0.0), (1.0, 2.0), (2.0, 0.0), (3.0, f64::NAN), (4.0, 0.5), (5.0, 0.2)];
        let pieces = clip(&pts, -1.0, 1.0);
        assert_eq!(pieces.len(), 3, "{pieces:?}");
        assert_eq!(pieces[0], vec![(0.0, 0.0), (0.5, 1.0)]);
        assert_eq!(pieces[1], vec![(1.5, 1.0), (2.0, 0.0)]);
        assert_eq!(pieces[2], vec![(4.0, 0.5), (5.0, 0.2)]);
    }

    #[test]
    fn dashes_alternate_on_and_off_along_the_line_even_where_it_is_vertical() {
        let d = dash(&[(0.0, 0.0), (0.0, 10.0)], (1.0, 1.0), 3.0, 2.0);
        assert_eq!(d.len(), 2, "{d:?}");
        assert_eq!(d[0], vec![(0.0, 0.0), (0.0, 3.0)]);
        assert_eq!(d[1], vec![(0.0, 5.0), (0.0, 8.0)]);
    }

    #[test]
    fn a_constant_or_empty_signal_gets_a_readable_range() {
        assert_eq!(pad_range(0.0, 0.0), (-1.0, 1.0));
        assert_eq!(pad_range(300.0, 300.0), (270.0, 330.0));
        assert_eq!(pad_range(f64::INFINITY, f64::NEG_INFINITY), (-1.0, 1.0));
    }

    #[test]
    fn tick_labels_have_the_decimals_their_spacing_needs() {
        assert_eq!(tick_label(0.0, 2.0), "0");
        assert_eq!(tick_label(2.5, 5.0), "2.5");
        assert_eq!(tick_label(300.0, 400.0), "300");
        assert_eq!(tick_label(2e-5, 1e-4), "2.0e-5");
        assert_eq!(tick_label(0.02, 0.1), "0.02");
        assert_eq!(tick_label(0.025, 0.1), "0.025");
    }
}
