//! The bins of a study histogram: a round width, edges on its multiples, one bin per whole
//! number for a mode, and a far tail counted in one overflow bar.
//!
//! Owns: [`Bins`] and [`bins`]. Must not touch: the layout or the drawing of the histogram
//! (`histogram`, `draw`); it uses only `ticks` (round numbers).

use super::ticks::nice;
use crate::metrics::percentile;
use crate::plots::pad_range;

/// Equal-width bins: the first edge, the width and the count of every bin.
#[derive(Clone, Debug, PartialEq)]
pub(super) struct Bins {
    pub(super) start: f64,
    pub(super) width: f64,
    /// Whole-number values (a mode, a count): one bin per whole number, centred on it.
    pub(super) discrete: bool,
    /// Per bin: (passed, failed).
    pub(super) counts: Vec<(usize, usize)>,
    /// The values beyond the bins' end — a far tail (see [`bins`]) — as (passed, failed),
    /// drawn as one bar right of the bins.
    pub(super) overflow: (usize, usize),
}

impl Bins {
    pub(super) fn end(&self) -> f64 {
        self.start + self.width * self.counts.len() as f64
    }
    fn index(&self, v: f64) -> usize {
        (((v - self.start) / self.width).floor().max(0.0) as usize).min(self.counts.len() - 1)
    }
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
pub(super) fn bins(values: &[f64], failed: &[bool], limits: &[f64]) -> Option<Bins> {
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
