//! Current control in the control frame with filter-capacitor compensation (docs/design.md §4):
//! `i_w* = i_s* + PI(i_s* − i_s) + jω C_filter v_c`.
//!
//! Owns only the current-loop integrator; the modulation `m = i_w*/i_dc` and its limit are
//! formed by the caller, which reports back whether the limit was active (anti-windup).

use super::transforms::Cplx;
use serde::{Deserialize, Serialize};

/// Gains and constants of the current loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CurrentGains {
    /// Proportional gain (A/A).
    pub kp: f64,
    /// Integral gain (1/s).
    pub ki: f64,
    /// Integrator magnitude limit (A).
    pub integ_max: f64,
    /// Filter capacitance `C_filter` (F).
    pub c_filter: f64,
    /// Sample period (s).
    pub ts: f64,
}

/// Current-loop state in the control frame.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct CurrentControl {
    /// Integrator of the current error, control frame (A).
    integ: Cplx,
    /// True when the last modulation was limited to |m| = 1 (integrator frozen).
    limited: bool,
}

impl CurrentControl {
    /// Whether the integrator is finite.
    pub fn is_finite(&self) -> bool {
        self.integ.is_finite()
    }

    /// Inverter current reference `i_w*` (A) in the control frame from the line-current
    /// reference `i_ref` and measurement `i_meas`, the capacitor voltage `v_meas` (control
    /// frame) and the control-frame speed `omega` (rad/s).
    pub fn update(&mut self, i_ref: Cplx, i_meas: Cplx, v_meas: Cplx, omega: f64, g: &CurrentGains) -> Cplx {
        let err = i_ref - i_meas;
        if !self.limited {
            self.integ = (self.integ + err.scale(g.ki * g.ts)).limit(g.integ_max).0;
        }
        // docs/design.md §4: i_w* = i_s* + jω C_o v_c, plus the PI correction.
        i_ref + err.scale(g.kp) + self.integ + v_meas.mul_j().scale(omega * g.c_filter)
    }

    /// Reports whether the modulation computed from the last `i_w*` was limited.
    pub fn set_limited(&mut self, limited: bool) {
        self.limited = limited;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn capacitor_current_is_added_in_quadrature() {
        let mut cc = CurrentControl::default();
        let g = CurrentGains { kp: 0.0, ki: 0.0, integ_max: 1.0, c_filter: 50e-6, ts: 1e-4 };
        let i_w = cc.update(Cplx::new(0.0, 2.0), Cplx::new(0.0, 2.0), Cplx::new(0.0, 100.0), 200.0, &g);
        // jωC·(j100) = −ωC·100 = −1 A on d.
        assert!((i_w.re + 1.0).abs() < 1e-12 && (i_w.im - 2.0).abs() < 1e-12);
    }

    #[test]
    fn integrator_freezes_while_modulation_is_limited() {
        let mut cc = CurrentControl::default();
        let g = CurrentGains { kp: 0.0, ki: 100.0, integ_max: 5.0, c_filter: 0.0, ts: 1e-4 };
        cc.set_limited(true);
        let a = cc.update(Cplx::new(1.0, 0.0), Cplx::ZERO, Cplx::ZERO, 0.0, &g);
        let b = cc.update(Cplx::new(1.0, 0.0), Cplx::ZERO, Cplx::ZERO, 0.0, &g);
        assert_eq!(a, b);
        cc.set_limited(false);
        let c = cc.update(Cplx::new(1.0, 0.0), Cplx::ZERO, Cplx::ZERO, 0.0, &g);
        assert!(c.re > b.re);
    }
}
