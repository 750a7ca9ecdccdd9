//! The layout shared by both study figures: a laid-out figure ([`Fig`], sizes in points)
//! with what its plot holds ([`Body`]), the rows of title, caption and legend above the
//! chart, the counts caption and the size of plot and y-axis area.
//!
//! Owns: the figure's rows and areas. Must not touch: what a histogram or a scatter puts in
//! them (`histogram`, `scatter`) nor the drawing (`draw`); it uses `style`, `inputs`,
//! `ticks` and `bins`.

use plotters::style::RGBColor;

use super::bins::Bins;
use super::inputs::Limit;
use super::style::{CHART_PT, MARGIN_LEFT_PT, MARGIN_RIGHT_PT, ROW_PT, TEXT_PT, TITLE_PT, TOP_PT, X_AXIS_PT, text_w};
use super::ticks::Axis;
use crate::plots::{Width, pack_rows, wrap_lines};

/// A legend entry's mark.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Mark {
    Fill(RGBColor),
    Dash(RGBColor),
    Dot(RGBColor),
    Cross(RGBColor),
}

/// What the plot holds.
#[derive(Clone, Debug)]
pub(super) enum Body {
    Histogram { bins: Option<Bins>, limits: Vec<(f64, RGBColor)> },
    Scatter { passed: Vec<(f64, f64)>, failed: Vec<(f64, f64)>, limits: Vec<(f64, RGBColor)> },
}

/// The label of a vertical limit line above the plot.
#[derive(Clone, Debug)]
pub(super) struct LimitLabel {
    /// Left edge [pt].
    pub(super) left: f64,
    pub(super) text: String,
    pub(super) color: RGBColor,
    /// Where its line is [pt from the figure's left].
    pub(super) at: f64,
}

/// A laid-out figure, sizes in points.
#[derive(Clone, Debug)]
pub(super) struct Fig {
    pub(super) height: f64,
    pub(super) title: Vec<String>,
    pub(super) caption: Vec<String>,
    pub(super) legend: Vec<Vec<(String, Mark)>>,
    /// Labels of vertical limit lines, in rows (the first nearest the plot).
    pub(super) limit_labels: Vec<Vec<LimitLabel>>,
    /// Top of the chart [pt].
    pub(super) chart_top: f64,
    /// Width of the y-axis area (tick labels and title) [pt].
    pub(super) y_area: f64,
    pub(super) x: Axis,
    pub(super) y: Axis,
    pub(super) x_label: Vec<String>,
    pub(super) y_label: Vec<String>,
    /// Drawn in the middle of an empty plot.
    pub(super) note: Option<String>,
    pub(super) body: Body,
}

impl Fig {
    pub(super) fn width() -> f64 {
        Width::OneColumn.points()
    }
    pub(super) fn plot_left(&self) -> f64 {
        MARGIN_LEFT_PT + self.y_area
    }
    pub(super) fn plot_w(&self) -> f64 {
        Self::width() - self.plot_left() - MARGIN_RIGHT_PT
    }
}

/// Height of the plot itself with `x_lines` lines of x-axis title [pt].
pub(super) fn plot_h(x_lines: usize) -> f64 {
    CHART_PT - X_AXIS_PT - TOP_PT - ROW_PT * (x_lines.max(1) - 1) as f64
}

/// Width of the y-axis area for these tick labels and title lines [pt].
pub(super) fn y_area(ticks: &[(f64, String)], title_lines: usize) -> f64 {
    let widest = ticks.iter().map(|t| text_w(&t.1, TEXT_PT)).fold(0.0, f64::max);
    (widest + 8.0 + ROW_PT * title_lines as f64).max(30.0)
}

/// Legend rows: the entries that fit `width` [pt] each.
pub(super) fn legend_rows(entries: Vec<(String, Mark)>, width: f64) -> Vec<Vec<(String, Mark)>> {
    pack_rows(entries, width, |e| entry_width(&e.0))
}

pub(super) fn entry_width(label: &str) -> f64 {
    14.0 + 3.0 + 8.0 + text_w(label, TEXT_PT)
}

/// "1000 runs, 30 failed, 5 n/a (no value, not binned)" for a histogram, "1000 runs, 30
/// failed, 12 runs without a value (not drawn)" for a scatter.
pub(super) fn counts_caption(runs: usize, failed: usize, missing: usize, histogram: bool) -> String {
    let runs_s = if runs == 1 { "1 run".to_string() } else { format!("{runs} runs") };
    let missing_s = match (missing, histogram) {
        (0, _) => "all with a value".to_string(),
        (n, true) => format!("{n} n/a (no value, not binned)"),
        (1, false) => "1 run without a value (not drawn)".to_string(),
        (n, false) => format!("{n} runs without a value (not drawn)"),
    };
    format!("{runs_s}, {failed} failed, {missing_s}")
}

pub(super) fn check_limits(limits: &[Limit]) -> Result<(), String> {
    match limits.iter().find(|l| !l.value.is_finite()) {
        Some(l) => Err(format!("the limit \"{}\" is not a finite value ({})", l.label, l.value)),
        None => Ok(()),
    }
}

/// Lay out the title, the caption and the legend from the top; returns their height.
pub(super) fn head(title: &str, caption: &str, legend: &[Vec<(String, Mark)>]) -> (Vec<String>, Vec<String>, f64) {
    let w = Fig::width();
    let title = wrap_lines(title, w - 8.0, TITLE_PT);
    let caption = wrap_lines(caption, w - 8.0, TEXT_PT);
    let h = 4.0 + TITLE_PT * 1.35 * title.len() as f64 + 2.0 + ROW_PT * (caption.len() + legend.len()) as f64;
    (title, caption, h)
}
