//! The style of the study figures: font sizes, the fixed heights and margins of a figure
//! [pt], the colours of passed and failed runs and of the limits, and text widths.
//!
//! Owns: these numbers (in the style of [`crate::plots`]) and [`text_w`]. Must not touch:
//! any other module of the figures (it is the first in their order, see [`super`]) nor
//! any data.

use plotters::style::RGBColor;

use crate::font::{self, SIZE_PER_EM};

/// Font sizes [pt] (as in [`crate::plots`]): every text at least 8 pt.
pub(super) const TEXT_PT: f64 = 8.0;
pub(super) const TITLE_PT: f64 = 9.0;
/// Height of a text row (caption, legend, limit labels) [pt].
pub(super) const ROW_PT: f64 = 11.0;
/// Height of the chart: plot, tick labels and one line of axis title [pt].
pub(super) const CHART_PT: f64 = 124.0;
/// Below the plot: tick marks, tick labels and one line of axis title [pt].
pub(super) const X_AXIS_PT: f64 = 24.0;
/// Above the plot inside the chart, so a tick label at the top edge is not clipped [pt].
pub(super) const TOP_PT: f64 = 5.0;
pub(super) const MARGIN_LEFT_PT: f64 = 4.0;
pub(super) const MARGIN_RIGHT_PT: f64 = 12.0;
/// The smallest drawn height of a non-empty bar (one outlier run among a thousand stays
/// visible) [pt].
pub(super) const MIN_BAR_PT: f64 = 1.2;

/// Passed runs (the first run colour of the study figures), as histogram bars (lighter)
/// and as scatter dots.
pub(super) const PASSED: RGBColor = RGBColor(31, 92, 180);
pub(super) const PASSED_BAR: RGBColor = RGBColor(128, 166, 218);
/// Failed runs.
pub(super) const FAILED: RGBColor = RGBColor(205, 35, 35);
/// Limits, in turn.
pub(super) const LIMIT_COLORS: [RGBColor; 3] = [RGBColor(40, 40, 40), RGBColor(150, 70, 170), RGBColor(40, 150, 60)];
pub(super) const DARK: RGBColor = RGBColor(60, 60, 60);
pub(super) const GRID: RGBColor = RGBColor(215, 215, 215);
pub(super) const AXIS: RGBColor = RGBColor(90, 90, 90);

/// The note drawn in the plot of a figure without any value.
pub const NO_VALUE_NOTE: &str = "no run has a value";

/// Width of `text` at `pt` points [pt].
pub(super) fn text_w(text: &str, pt: f64) -> f64 {
    font::measure(text, pt * SIZE_PER_EM).0
}
