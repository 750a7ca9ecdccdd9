//! Discrete PI regulator with clamping anti-windup (speed PI and DC-link PI of docs/design.md §4).
//!
//! Owns only its integrator state; gains, limits and the sample period are passed in on
//! every call so the block stays a pure state machine (serializable, no parameters kept).

use serde::{Deserialize, Serialize};

/// PI regulator `u = kp·e + x`, `x[k+1] = x[k] + ki·Ts·e` with the output limited to
/// `[lo, hi]` and the integrator frozen while the output is saturated in the direction
/// of the error (conditional integration), then clamped to the limits.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pi {
    /// Integrator state, in output units.
    pub integ: f64,
}

impl Pi {
    /// Whether the integrator is finite.
    pub fn is_finite(&self) -> bool {
        self.integ.is_finite()
    }

    /// One update with error `e`; returns the limited output.
    /// Limits that are NaN or crossed (`lo > hi`, e.g. from a non-finite feed-forward)
    /// give NaN and leave the integrator alone: the caller's output check turns that into
    /// a fault instead of a panic in `f64::clamp`.
    pub fn update(&mut self, e: f64, kp: f64, ki: f64, ts: f64, lo: f64, hi: f64) -> f64 {
        if lo.is_nan() || hi.is_nan() || lo > hi {
            return f64::NAN;
        }
        let p = kp * e;
        let trial = self.integ + ki * ts * e;
        let u = p + trial;
        // Conditional integration: keep the old integrator when integrating would push
        // the output further into saturation.
        let winding = (u > hi && e > 0.0) || (u < lo && e < 0.0);
        if !winding {
            self.integ = trial;
        }
        self.integ = self.integ.clamp(lo, hi);
        (p + self.integ).clamp(lo, hi)
    }

    /// Presets the integrator so that the output for error `e` equals `u` (bumpless
    /// transfer), within `[lo, hi]`.
    pub fn preset(&mut self, u: f64, e: f64, kp: f64, lo: f64, hi: f64) {
        self.integ = if lo <= hi { (u - kp * e).clamp(lo, hi) } else { f64::NAN };
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn integrator_does_not_wind_up_under_sustained_saturation() {
        let mut pi = Pi::default();
        for _ in 0..100_000 {
            let u = pi.update(10.0, 0.1, 50.0, 1e-4, -2.0, 2.0);
            assert!(u <= 2.0);
        }
        assert!(pi.integ <= 2.0);
        // Error reverses: the output leaves saturation at once instead of after unwinding.
        let u = pi.update(-1.0, 0.1, 50.0, 1e-4, -2.0, 2.0);
        assert!(u < 2.0, "output {u} still saturated after the error reversed");
    }

    #[test]
    fn pi_removes_steady_state_error_of_first_order_plant() {
        // y' = −y + u, set point 1: the integral action must bring y to 1.
        let (mut pi, mut y, ts) = (Pi::default(), 0.0, 1e-3);
        for _ in 0..20_000 {
            let u = pi.update(1.0 - y, 2.0, 5.0, ts, -10.0, 10.0);
            y += ts * (-y + u);
        }
        assert!((y - 1.0).abs() < 1e-6);
    }

    #[test]
    fn preset_gives_bumpless_output() {
        let mut pi = Pi::default();
        pi.preset(1.5, 0.2, 0.5, -5.0, 5.0);
        let u = pi.update(0.2, 0.5, 0.0, 1e-4, -5.0, 5.0);
        assert!((u - 1.5).abs() < 1e-12);
    }
}
