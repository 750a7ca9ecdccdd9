//! Phase-locked loop on the estimated back-EMF (docs/design.md §4): gives `theta_est` and the
//! electrical speed estimate.
//!
//! Owns only the PLL state (angle, speed, integrator); takes `ê_αβ` from the observer and
//! touches nothing else.

use super::transforms::{Cplx, park, wrap};
use serde::{Deserialize, Serialize};

/// Type-2 PLL: phase detector `ε = atan2(−ê_d, ê_q)` (the angle of `ê` from the estimated
/// q axis, since `e = jωψ e^{jθ}` lies on +q of the rotor frame), PI loop filter giving
/// `ω̂`, integrator giving `θ̂`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Pll {
    /// Angle estimate for the current sample (rad), wrapped.
    theta: f64,
    /// Electrical speed estimate (rad/s).
    omega: f64,
    /// Loop-filter integrator (rad/s).
    integ: f64,
}

impl Pll {
    /// Whether every state value is finite.
    pub fn is_finite(&self) -> bool {
        self.theta.is_finite() && self.omega.is_finite() && self.integ.is_finite()
    }

    /// Proportional and integral gains for natural frequency `omega_n` (rad/s) and
    /// damping `zeta`: `kp = 2ζω_n`, `ki = ω_n²`.
    pub fn gains(omega_n: f64, zeta: f64) -> (f64, f64) {
        (2.0 * zeta * omega_n, omega_n * omega_n)
    }

    /// Estimated electrical angle (rad) used at the last sample.
    pub fn theta(&self) -> f64 {
        self.theta
    }

    /// Estimated electrical speed (rad/s) from the last update.
    pub fn omega(&self) -> f64 {
        self.omega
    }

    /// Forces the speed estimate and the loop integrator to zero (rotor known at rest).
    pub fn hold_speed(&mut self) {
        self.integ = 0.0;
        self.omega = 0.0;
    }

    /// One update. `theta_now` is the angle for this sample (predicted at the previous
    /// one); the detector compares `e_hat` with it, the loop filter updates `ω̂`, and the
    /// angle for the next sample is predicted as `θ̂ + ω̂·Ts`. The detector gain is scaled
    /// by `min(1, |ê|/e_floor)` so a vanishing EMF (standstill) does not drive the loop.
    /// Returns the angle used at this sample.
    pub fn update(&mut self, e_hat: Cplx, kp: f64, ki: f64, ts: f64, e_floor: f64) -> f64 {
        self.update_with(e_hat, e_hat.norm(), kp, ki, ts, e_floor).0
    }

    /// [`Pll::update`] with `mag = |e_hat|` computed by the caller (who needs it too);
    /// returns also `e^{jθ}` of the angle used at this sample, for the caller to rotate
    /// instead of recomputing its sine and cosine.
    pub fn update_with(&mut self, e_hat: Cplx, mag: f64, kp: f64, ki: f64, ts: f64, e_floor: f64) -> (f64, Cplx) {
        let theta_now = self.theta;
        let rot = Cplx::expj(theta_now);
        let e_dq = park(e_hat, rot);
        let eps = if mag > 0.0 { csifoc_math::atan2(-e_dq.re, e_dq.im) * (mag / e_floor).min(1.0) } else { 0.0 };
        self.integ += ki * ts * eps;
        self.omega = self.integ + kp * eps;
        self.theta = wrap(theta_now + self.omega * ts);
        (theta_now, rot)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::transforms::wrap;

    #[test]
    fn pll_locks_onto_synthetic_emf() {
        let (ts, omega, psi) = (1e-4, 188.5, 0.7);
        let (kp, ki) = Pll::gains(100.0, 1.0);
        let mut pll = Pll::default();
        let theta0 = 2.0;
        let mut worst = 0.0f64;
        for k in 0..20_000 {
            let theta = theta0 + omega * k as f64 * ts;
            let e = Cplx::expj(theta).mul_j().scale(omega * psi);
            let th_hat = pll.update(e, kp, ki, ts, 5.0);
            if k > 10_000 {
                worst = worst.max(wrap(th_hat - theta).abs());
                assert!((pll.omega() - omega).abs() < 1e-3 * omega);
            }
        }
        assert!(worst < 1e-3, "angle error {worst} rad after lock");
    }

    #[test]
    fn pll_ramp_error_is_acceleration_over_natural_frequency_squared() {
        let (ts, psi, alpha) = (1e-4, 0.7, 1256.6); // 200 rpm/s at 6 pole pairs
        let (kp, ki) = Pll::gains(100.0, 1.0);
        let mut pll = Pll::default();
        let (mut theta, mut omega) = (0.5f64, 20.0f64);
        let mut last_err = 0.0;
        for _ in 0..15_000 {
            let e = Cplx::expj(theta).mul_j().scale(omega * psi);
            last_err = wrap(pll.update(e, kp, ki, ts, 5.0) - theta);
            theta += omega * ts;
            omega += alpha * ts;
        }
        // A type-2 loop lags a frequency ramp by α/ω_n² (here 7.2°), the I-f ramp's case.
        let expected = -alpha / (100.0f64 * 100.0);
        assert!((last_err - expected).abs() < 2e-3, "ramp tracking error {last_err} rad");
    }
}
