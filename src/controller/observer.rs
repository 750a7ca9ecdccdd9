//! Back-EMF observer on the surface quantities (docs/design.md §4): the lumped voltage model
//! `e = v_c − R_est i_s − L_est di_s/dt` evaluated over each sample interval, followed by
//! a low-pass filter in the frame rotating at the estimated electrical speed (so the
//! filter has no phase lag at the fundamental).
//!
//! Owns only its own state (previous samples, the estimate); it does not touch the PLL,
//! the control frame or the modulation. Both axes are updated from values of the same
//! instants (complex arithmetic, docs/design.md §7), never α first then β.

use super::transforms::Cplx;
use serde::{Deserialize, Serialize};

/// Model constants of the observer.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ObserverModel {
    /// Lumped resistance `R_est = R_s + R_c` (Ω).
    pub r: f64,
    /// Lumped inductance `L_est = L_s + L_c` (H).
    pub l: f64,
    /// Sample period (s).
    pub ts: f64,
    /// Filter coefficient, see [`EmfObserver::coefficient`].
    pub a: f64,
}

/// Back-EMF observer state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct EmfObserver {
    /// Line current `i_s,αβ` of the previous sample (A).
    i_prev: Cplx,
    /// Capacitor voltage `v_c,αβ` of the previous sample (V).
    v_prev: Cplx,
    /// Back-EMF estimate `ê_αβ` at the last sample (V).
    e_hat: Cplx,
    /// False until one sample has been seen (the voltage model needs two).
    primed: bool,
}

impl EmfObserver {
    /// Whether every state value is finite.
    pub fn is_finite(&self) -> bool {
        self.i_prev.is_finite() && self.v_prev.is_finite() && self.e_hat.is_finite()
    }

    /// Filter coefficient `a = 1 − e^{−ω_o Ts}` for observer bandwidth `omega_o` (rad/s).
    pub fn coefficient(omega_o: f64, ts: f64) -> f64 {
        1.0 - csifoc_math::exp(-omega_o * ts)
    }

    /// Last estimate `ê_αβ` (V).
    pub fn e_hat(&self) -> Cplx {
        self.e_hat
    }

    /// One update with the samples `i` = `i_s,αβ`, `v` = `v_c,αβ` of this instant and the
    /// estimated electrical speed `omega_e` (rad/s). Returns `ê_αβ`.
    pub fn update(&mut self, i: Cplx, v: Cplx, omega_e: f64, m: &ObserverModel) -> Cplx {
        self.update_turned(i, v, Cplx::expj(0.5 * omega_e * m.ts), m)
    }

    /// [`EmfObserver::update`] with the half-sample rotation `half` = e^{jω_e T_s/2} given
    /// (the controller has it already, for the estimator).
    pub fn update_turned(&mut self, i: Cplx, v: Cplx, half: Cplx, m: &ObserverModel) -> Cplx {
        if !self.primed {
            self.i_prev = i;
            self.v_prev = v;
            self.primed = true;
            return self.e_hat;
        }
        // docs/design.md §3/§4: e = v_c − (R_s+R_c) i_s − (L_s+L_c) di_s/dt, trapezoidal over
        // [k−1, k] (second-order accurate at the mid-point k − ½).
        let e_mid =
            (v + self.v_prev).scale(0.5) - (i + self.i_prev).scale(0.5 * m.r) - (i - self.i_prev).scale(m.l / m.ts);
        self.i_prev = i;
        self.v_prev = v;
        // Mid-point value advanced half a sample to instant k along the rotation e^{jωt}.
        let e_meas = e_mid * half;
        // Synchronous-frame first-order low-pass: prediction by rotation, then correction.
        let pred = self.e_hat * (half * half);
        self.e_hat = pred + (e_meas - pred).scale(m.a);
        self.e_hat
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Synthetic series R–L circuit with a rotating EMF, integrated finely between samples.
    #[test]
    fn observer_converges_on_synthetic_rl_emf_circuit() {
        let (r, l, psi, omega) = (13.92, 14.26e-3, 0.7, 188.5);
        let (ts, sub) = (1e-4, 100);
        let dt = ts / sub as f64;
        let mut obs = EmfObserver::default();
        let model = ObserverModel { r, l, ts, a: EmfObserver::coefficient(1000.0, ts) };
        let (mut i, mut t) = (Cplx::ZERO, 0.0);
        // Drive voltage: EMF plus the drop of a 7 A current leading the EMF by 60°.
        let v_of = |t: f64| {
            let e = Cplx::expj(omega * t).mul_j().scale(omega * psi);
            let i_ref = Cplx::expj(omega * t + 1.0).scale(7.0);
            e + i_ref.scale(r) + i_ref.mul_j().scale(omega * l)
        };
        let mut worst = 0.0f64;
        for k in 0..5000 {
            let v = v_of(t);
            let e_hat = obs.update(i, v, omega, &model);
            let e_true = Cplx::expj(omega * t).mul_j().scale(omega * psi);
            if k > 2000 {
                let ang = (e_hat * e_true.conj()).arg().abs();
                let mag = (e_hat.norm() / e_true.norm() - 1.0).abs();
                worst = worst.max(ang.to_degrees()).max(100.0 * mag);
            }
            for _ in 0..sub {
                let e = Cplx::expj(omega * t).mul_j().scale(omega * psi);
                i += (v_of(t) - i.scale(r) - e).scale(dt / l);
                t += dt;
            }
        }
        assert!(worst < 0.1, "angle (deg) or magnitude (%) error {worst}");
    }

    #[test]
    fn observer_output_is_zero_without_excitation() {
        let mut obs = EmfObserver::default();
        for _ in 0..10 {
            let e = obs.update(Cplx::ZERO, Cplx::ZERO, 0.0, &ObserverModel { r: 1.0, l: 1e-3, ts: 1e-4, a: 0.1 });
            assert_eq!(e, Cplx::ZERO);
        }
    }
}
