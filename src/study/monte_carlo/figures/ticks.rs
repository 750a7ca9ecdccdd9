//! The axes of the study figures: round numbers ([`nice`]), the range and ticks of an axis
//! ([`Axis`]), linear and logarithmic ticks whose labels keep apart.
//!
//! Owns: the choice of ticks and their labels. Must not touch: the layout of a figure
//! (`layout`) nor the drawing (`draw`); it uses only `style`.

use super::style::{TEXT_PT, text_w};
use crate::plots::tick_label;

/// `m * 10^e`, exact where it can be (`nice(6.0, -1)` is 0.6, not 0.6000000000000001).
pub(super) fn nice(m: f64, e: i32) -> f64 {
    if e < 0 { m / 10f64.powi(-e) } else { m * 10f64.powi(e) }
}

/// An axis: its range and ticks in drawing coordinates (log10 of the value on a
/// logarithmic axis) with their labels.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Axis {
    pub(super) lo: f64,
    pub(super) hi: f64,
    pub(super) ticks: Vec<(f64, String)>,
}

/// Whether labels at `ticks` (drawing coordinates) on an axis of `len` pt over `lo..hi`
/// keep apart: along x by their widths and 5 pt, along y by 16 pt.
pub(super) fn labels_fit(ticks: &[(f64, String)], lo: f64, hi: f64, len: f64, along_x: bool) -> bool {
    let pos = |v: f64| (v - lo) / (hi - lo) * len;
    ticks.windows(2).all(|w| {
        let gap = pos(w[1].0) - pos(w[0].0);
        if along_x { gap >= (text_w(&w[0].1, TEXT_PT) + text_w(&w[1].1, TEXT_PT)) / 2.0 + 5.0 } else { gap >= 16.0 }
    })
}

/// Round ticks (1, 2 or 5 times a power of ten apart, no finer than `min_step`) inside
/// `lo..hi`: the densest set of at most 8 whose labels fit an axis of `len` pt.
pub(super) fn linear_ticks(lo: f64, hi: f64, len: f64, along_x: bool, min_step: f64) -> Vec<(f64, String)> {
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
pub(super) fn log_label(v: f64) -> String {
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
pub(super) fn log_ticks(lo: f64, hi: f64, len: f64) -> Vec<(f64, String)> {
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
