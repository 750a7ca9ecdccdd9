//! What a study figure is given: a [`Histogram`] of one metric, a [`Scatter`] of one
//! parameter against one metric, and their pass [`Limit`]s.
//!
//! Owns: these input types, as the study fills them. Must not touch: any other module of
//! the figures (the layout reads these, never the reverse) nor judge a run.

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
