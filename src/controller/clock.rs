//! The controller's own sample clock (docs/design.md §4): sample instants `t0 + k·Ts` with an
//! integer counter, so a master that accumulates `t` in floating point neither loses nor
//! doubles a sample.
//!
//! Owns only the counter; knows nothing of what is computed at a sample.

use serde::{Deserialize, Serialize};

/// Relative tolerance (in sample periods) when comparing sample instants with the
/// communication interval: absorbs the rounding of `t` accumulated by a master.
pub const CLOCK_TOLERANCE: f64 = 1e-6;

/// Sample clock with instants `t0 + k·Ts`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SampleClock {
    t0: f64,
    ts: f64,
    next_k: u64,
}

impl SampleClock {
    /// A clock whose first sample is at `t0`, period `ts` (> 0).
    pub fn new(t0: f64, ts: f64) -> SampleClock {
        SampleClock { t0, ts, next_k: 0 }
    }

    /// Instant of sample `k`.
    pub fn instant(&self, k: u64) -> f64 {
        self.t0 + k as f64 * self.ts
    }

    /// Whether the clock runs with period `ts` from a finite origin (a restored clock).
    pub fn is_consistent(&self, ts: f64) -> bool {
        self.ts == ts && self.t0.is_finite()
    }

    /// Index of the next sample to run.
    pub fn next_index(&self) -> u64 {
        self.next_k
    }

    /// Returns the next sample instant in `[t, t+h)` (within the tolerance) and advances
    /// past it, or `None` when no further sample falls in the interval. Sample instants
    /// before `t` that were never run (a master that jumped ahead) are skipped.
    pub fn next_in(&mut self, t: f64, h: f64) -> Option<f64> {
        let tol = CLOCK_TOLERANCE * self.ts;
        if self.instant(self.next_k) < t - tol {
            let k_min = ((t - tol - self.t0) / self.ts).ceil();
            if k_min.is_finite() && k_min > self.next_k as f64 {
                self.next_k = k_min as u64;
            }
            while self.instant(self.next_k) < t - tol {
                self.next_k += 1;
            }
        }
        let tk = self.instant(self.next_k);
        if tk < t + h - tol {
            self.next_k += 1;
            Some(tk)
        } else {
            None
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Steps a master with accumulated time over `[0, t_end)` and counts samples per step.
    fn count(ts: f64, h: f64, t_end: f64) -> (Vec<u32>, Vec<f64>, f64) {
        let mut clock = SampleClock::new(0.0, ts);
        let (mut t, mut per_step, mut all) = (0.0, Vec::new(), Vec::new());
        while t < t_end - 0.5 * h {
            let mut n = 0;
            while let Some(tk) = clock.next_in(t, h) {
                n += 1;
                all.push(tk);
            }
            per_step.push(n);
            t += h;
        }
        (per_step, all, t)
    }

    #[test]
    fn one_sample_per_step_when_step_equals_ts_over_five_seconds() {
        let (per_step, all, _) = count(1e-4, 1e-4, 5.0);
        assert_eq!(per_step.len(), 50_000);
        assert!(per_step.iter().all(|&n| n == 1));
        assert_eq!(all.len(), 50_000);
    }

    #[test]
    fn ten_samples_per_step_when_step_is_ten_ts() {
        let (per_step, all, _) = count(1e-4, 1e-3, 5.0);
        assert_eq!(per_step.len(), 5_000);
        assert!(per_step.iter().all(|&n| n == 10), "{:?}", &per_step[..20]);
        assert_eq!(all.len(), 50_000);
    }

    #[test]
    fn no_sample_lost_or_doubled_when_step_is_fraction_of_ts() {
        let ts = 1e-4;
        let (per_step, all, t_final) = count(ts, 0.3 * ts, 5.0);
        assert!(per_step.iter().all(|&n| n <= 1));
        // Every instant k·Ts < t_final was run exactly once, in order.
        let expected = (t_final / ts - CLOCK_TOLERANCE).ceil() as usize;
        assert!(expected >= 50_000);
        assert_eq!(all.len(), expected);
        for (k, tk) in all.iter().enumerate() {
            assert!((tk - k as f64 * ts).abs() < 1e-12);
        }
    }

    #[test]
    fn samples_before_a_jump_ahead_are_skipped() {
        let mut clock = SampleClock::new(0.0, 1e-4);
        assert_eq!(clock.next_in(0.0, 1e-4), Some(0.0));
        let tk = clock.next_in(0.05, 1e-4).unwrap();
        assert!((tk - 0.05).abs() < 1e-12);
        assert_eq!(clock.next_in(0.05, 1e-4), None);
    }
}
