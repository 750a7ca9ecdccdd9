//! The drawing of a laid-out study figure ([`super::layout::Fig`]) with plotters: title,
//! caption, legend and limit labels in their rows, the chart with its exact ticks, the
//! bars, points and limit lines, and both files (SVG, and PNG at 300 dpi from the bitmap
//! backend with the embedded font of [`crate::font`]).
//!
//! Owns: [`render`] and the plotters calls. Must not touch: the layout (it draws the
//! [`Fig`] as laid out by `histogram` and `scatter`, deciding no size itself); it uses
//! `layout` (with the `bins` its histogram holds), `ticks` and `style`.

use std::path::{Path, PathBuf};

use plotters::coord::Shift;
use plotters::coord::ranged1d::{DefaultFormatting, KeyPointHint, Ranged};
use plotters::coord::types::RangedCoordf64;
use plotters::prelude::*;
use plotters::style::FontTransform;
use plotters::style::text_anchor::{HPos, Pos, VPos};
use plotters_bitmap::BitMapBackend;

use super::layout::{Body, Fig, LimitLabel, Mark, entry_width, plot_h};
use super::style::{
    AXIS, CHART_PT, DARK, FAILED, GRID, MARGIN_LEFT_PT, MARGIN_RIGHT_PT, MIN_BAR_PT, PASSED, PASSED_BAR, ROW_PT,
    TEXT_PT, TITLE_PT, TOP_PT, text_w,
};
use super::ticks::Axis;
use crate::font::Fonted;
use crate::plots::{PX_PER_PT, dash, encode_png, px, text_style, tick_label};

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
pub(super) fn render(dir: &Path, stem: &str, f: &Fig) -> Result<Vec<PathBuf>, String> {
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
