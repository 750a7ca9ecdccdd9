//! DC-link current regulation on `duty_dc` (docs/design.md §4, §7).
//!
//! `m = i_w*/i_dc` makes the CSI a constant-power load on the DC link (a fast unstable
//! pole, docs/design.md §7). This block therefore (1) predicts `i_dc` at the instant the new
//! modulation takes effect (one-cycle computation delay), so `m` is formed from the
//! predicted current; (2) feeds forward the CSI DC-side voltage
//! `v_inv = 1.5 Re(m·conj(v_c))` (docs/design.md §3) computed from its own modulation and the
//! measured capacitor voltage, and the `R_dc` drop; (3) closes a PI on the remaining
//! current error. Owns only its PI integrator and the record of what is being applied; it
//! does not form `i_w*` or choose the reference.

use super::pi::Pi;
use super::transforms::Cplx;
use serde::{Deserialize, Serialize};

/// Factor of the CSI DC-side power balance `v_inv = 1.5 (m_α v_α + m_β v_β)` (docs/design.md §3).
const POWER_FACTOR: f64 = 1.5;

/// Model and gains of the DC-link loop.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DcLinkModel {
    /// Rectifier voltage estimate `v_rect` (V).
    pub v_rect: f64,
    /// DC-link inductance estimate (H).
    pub l_dc: f64,
    /// DC-link resistance estimate (Ω).
    pub r_dc: f64,
    /// Proportional gain (V/A).
    pub kp: f64,
    /// Integral gain (V/(A·s)).
    pub ki: f64,
    /// Sample period (s).
    pub ts: f64,
    /// One-cycle computation delay active (outputs of sample k applied from k+1).
    pub delay: bool,
}

impl DcLinkModel {
    /// Lead, in sample periods, from the sampling instant to the middle of the interval
    /// in which a newly computed output is applied.
    pub fn lead(&self) -> f64 {
        if self.delay { 1.5 } else { 0.5 }
    }
}

/// DC-link regulator state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DcLink {
    /// PI on the DC-link current error (V).
    pi: Pi,
    /// Modulation `m_αβ` applied during the interval that starts at this sample.
    m_applied: Cplx,
    /// Duty applied during the interval that starts at this sample.
    duty_applied: f64,
}

impl DcLink {
    /// Whether every state value is finite.
    pub fn is_finite(&self) -> bool {
        self.pi.is_finite() && self.m_applied.is_finite() && self.duty_applied.is_finite()
    }

    /// DC-link current (A) expected at the instant a new output takes effect: the
    /// measurement itself without delay, else one Euler step of
    /// `L_dc di_dc/dt = duty·v_rect − v_inv − R_dc i_dc` (docs/design.md §3) over the interval
    /// already committed, with `v_c` advanced half a sample along `e^{jωt}`.
    pub fn predict(&self, i_dc: f64, v: Cplx, omega: f64, p: &DcLinkModel) -> f64 {
        if !p.delay {
            return i_dc;
        }
        self.predict_rot(i_dc, v, Cplx::expj(0.5 * omega * p.ts), p)
    }

    /// [`DcLink::predict`] with `half = e^{j·0.5·ω·Ts}` given by the caller.
    pub fn predict_rot(&self, i_dc: f64, v: Cplx, half: Cplx, p: &DcLinkModel) -> f64 {
        if !p.delay {
            return i_dc;
        }
        let v_mid = v * half;
        let v_inv = POWER_FACTOR * self.m_applied.dot(v_mid);
        let di = (self.duty_applied * p.v_rect - v_inv - p.r_dc * i_dc) * p.ts / p.l_dc;
        (i_dc + di).max(0.0)
    }

    /// Duty for the new modulation `m` (αβ) with reference `i_ref` and predicted current
    /// `i_hat`; `v` is the measured `v_c,αβ` and `omega` its rotation speed (rad/s).
    /// Records `m` and the duty as the outputs that will be applied next.
    pub fn duty(&mut self, i_ref: f64, i_hat: f64, m: Cplx, v: Cplx, omega: f64, p: &DcLinkModel) -> f64 {
        self.duty_rot(i_ref, i_hat, m, v, Cplx::expj(p.lead() * omega * p.ts), 0.0, p)
    }

    /// [`DcLink::duty`] with `lead = e^{j·lead·ω·Ts}` (the rotation to the middle of the
    /// application interval, [`DcLinkModel::lead`]) given by the caller, and `d_ff` the
    /// estimated voltage disturbance of the DC link there (V, 0 without an estimate),
    /// which the duty cancels.
    #[allow(clippy::too_many_arguments)]
    pub fn duty_rot(
        &mut self,
        i_ref: f64,
        i_hat: f64,
        m: Cplx,
        v: Cplx,
        lead: Cplx,
        d_ff: f64,
        p: &DcLinkModel,
    ) -> f64 {
        // docs/design.md §3: v_inv = 1.5 Re(m·conj(v)) at the middle of the application interval.
        let v_mid = v * lead;
        let ff = POWER_FACTOR * m.dot(v_mid) + p.r_dc * i_hat - d_ff;
        let u = self.pi.update(i_ref - i_hat, p.kp, p.ki, p.ts, -p.v_rect - ff, p.v_rect - ff);
        let duty = ((ff + u) / p.v_rect).clamp(-1.0, 1.0);
        self.m_applied = m;
        self.duty_applied = duty;
        duty
    }

    /// Safe state: zero modulation, duty 0 and a cleared integrator.
    pub fn rest(&mut self) {
        self.pi = Pi::default();
        self.m_applied = Cplx::ZERO;
        self.duty_applied = 0.0;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Averaged DC link loaded by a CSI drawing constant power through `m = i_w*/i_dc`.
    fn run(delay: bool, steps: usize) -> (f64, f64) {
        let p = DcLinkModel { v_rect: 648.0, l_dc: 10e-3, r_dc: 0.1, kp: 20.0, ki: 2000.0, ts: 1e-4, delay };
        let mut dc = DcLink::default();
        let (mut i_dc, mut m_now, mut d_now) = (8.0, Cplx::ZERO, 0.0);
        let v = Cplx::new(200.0, 0.0);
        let i_w = Cplx::new(7.0, 1.0);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        for k in 0..steps {
            let i_hat = dc.predict(i_dc, v, 0.0, &p);
            let (m, _) = (i_w.scale(1.0 / i_hat)).limit(1.0);
            let d = dc.duty(8.5, i_hat, m, v, 0.0, &p);
            if !delay {
                m_now = m;
                d_now = d;
            }
            // Plant over one sample, fine Euler steps.
            for _ in 0..50 {
                let v_inv = 1.5 * m_now.dot(v);
                i_dc += (d_now * 648.0 - v_inv - 0.1 * i_dc) * (1e-4 / 50.0) / 10e-3;
                i_dc = i_dc.max(0.0);
            }
            if delay {
                m_now = m;
                d_now = d;
            }
            if k > steps / 2 {
                lo = lo.min(i_dc);
                hi = hi.max(i_dc);
            }
        }
        (lo, hi)
    }

    #[test]
    fn constant_power_load_is_regulated_with_delay_compensation() {
        let (lo, hi) = run(true, 4000);
        assert!((lo - 8.5).abs() < 1e-3 && (hi - 8.5).abs() < 1e-3, "i_dc in [{lo}, {hi}]");
    }

    #[test]
    fn constant_power_load_is_regulated_without_delay() {
        let (lo, hi) = run(false, 4000);
        assert!((lo - 8.5).abs() < 1e-3 && (hi - 8.5).abs() < 1e-3, "i_dc in [{lo}, {hi}]");
    }
}
