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
//!
//! Modules, each using only those before it (none uses this module, which declares them,
//! re-exports the inputs and writes the files): `style` (sizes, colours, text widths),
//! `inputs` ([`Histogram`], [`Scatter`], [`Limit`]), `ticks` (axes), `bins` (the
//! histogram's bins), `layout` (the rows and areas both figures share), `histogram` and
//! `scatter` (one figure family each), `draw` (plotters, both files).

use std::path::{Path, PathBuf};

mod bins;
mod draw;
mod histogram;
mod inputs;
mod layout;
mod scatter;
mod style;
#[cfg(test)]
mod tests;
mod ticks;

use draw::render;
use histogram::histogram_figure;
pub use inputs::{Histogram, Limit, Scatter};
use scatter::scatter_figure;
pub use style::NO_VALUE_NOTE;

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
