//! The plant's continuous state (docs/design.md §3) and its packing into the fixed-size arrays the
//! RK4 integrator works on.
//!
//! Owns: `PlantState` (private to the plant) and the array layouts of the two cable models.
//! Must not touch: the equations (in `model/equations.rs`), parameters, FMI.

use super::switching::Switching;
use serde::{Deserialize, Serialize};

/// Everything the plant remembers between steps, all in the stationary αβ frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct PlantState {
    /// i_dc (A): DC-link current (≥ 0, diodes).
    pub(super) i_dc: f64,
    /// v_α, v_β (V): filter capacitor (sending-end node) voltages.
    pub(super) v_alpha: f64,
    pub(super) v_beta: f64,
    /// i_s,α, i_s,β (A): line current in the cable's series branch.
    pub(super) i_s_alpha: f64,
    pub(super) i_s_beta: f64,
    /// v_m,α, v_m,β (V): motor-end cable capacitor voltage (π cable only, else 0).
    pub(super) v_m_alpha: f64,
    pub(super) v_m_beta: f64,
    /// i_m,α, i_m,β (A): motor current (π cable only; the series cable uses i_s).
    pub(super) i_m_alpha: f64,
    pub(super) i_m_beta: f64,
    /// ω_m (rad/s): mechanical speed; exactly 0 means stuck (breakaway logic).
    pub(super) omega_m: f64,
    /// ψ_α, ψ_β (Wb): rotor flux vector ψ_f (cos θ_e, sin θ_e).
    pub(super) psi_alpha: f64,
    pub(super) psi_beta: f64,
    /// θ_e (rad): electrical rotor angle, unwrapped.
    pub(super) theta_e: f64,
    /// m_α, m_β (–): modulation applied during the last step (after limiting); with the
    /// switched CSI the switching vector of the segment the last step ended in.
    pub(super) m_alpha: f64,
    pub(super) m_beta: f64,
    /// Whether |m_αβ| had to be limited during the last step.
    pub(super) m_limited: bool,
    /// Elapsed time since the experiment's start (s): the sum of the steps taken. The
    /// switching periods and the rectifier ripple are timed from it.
    pub(super) time: f64,
    /// Measurement sample counter: the number of steps taken (the noise of the outputs at a
    /// communication point is sample `sample`).
    pub(super) sample: u64,
    /// The switched CSI's latched switching period.
    pub(super) switching: Switching,
}

impl PlantState {
    /// At rest: no current, no voltage, no speed, rotor at `theta0` with flux `psi_f`.
    pub(super) fn at_rest(theta0: f64, psi_f: f64) -> PlantState {
        let (sin0, cos0) = csifoc_math::sin_cos(theta0);
        PlantState {
            i_dc: 0.0,
            v_alpha: 0.0,
            v_beta: 0.0,
            i_s_alpha: 0.0,
            i_s_beta: 0.0,
            v_m_alpha: 0.0,
            v_m_beta: 0.0,
            i_m_alpha: 0.0,
            i_m_beta: 0.0,
            omega_m: 0.0,
            psi_alpha: psi_f * cos0,
            psi_beta: psi_f * sin0,
            theta_e: theta0,
            m_alpha: 0.0,
            m_beta: 0.0,
            m_limited: false,
            time: 0.0,
            sample: 0,
            switching: Switching::NONE,
        }
    }
}

// Array layout shared by both cable models (indices into the integrated vector).
/// i_dc.
pub(super) const I_DC: usize = 0;
/// v_α, v_β (sending-end node).
pub(super) const V_A: usize = 1;
pub(super) const V_B: usize = 2;
/// i_s,α, i_s,β (series branch).
pub(super) const IS_A: usize = 3;
pub(super) const IS_B: usize = 4;
/// ω_m.
pub(super) const W_M: usize = 5;
/// ψ_α, ψ_β.
pub(super) const PSI_A: usize = 6;
pub(super) const PSI_B: usize = 7;
/// θ_e (unwrapped).
pub(super) const THETA: usize = 8;
/// Length of the series-cable vector.
pub(super) const N_SERIES: usize = 9;
// π cable only:
/// v_m,α, v_m,β (motor-end node).
pub(super) const VM_A: usize = 9;
pub(super) const VM_B: usize = 10;
/// i_m,α, i_m,β (motor current).
pub(super) const IM_A: usize = 11;
pub(super) const IM_B: usize = 12;
/// Length of the π-cable vector.
pub(super) const N_PI: usize = 13;

impl PlantState {
    /// The integrated quantities of the series-cable model.
    pub(super) fn series_vector(&self) -> [f64; N_SERIES] {
        let mut x = [0.0; N_SERIES];
        self.write_common(&mut x);
        x
    }

    /// The integrated quantities of the π-cable model.
    pub(super) fn pi_vector(&self) -> [f64; N_PI] {
        let mut x = [0.0; N_PI];
        self.write_common(&mut x);
        x[VM_A] = self.v_m_alpha;
        x[VM_B] = self.v_m_beta;
        x[IM_A] = self.i_m_alpha;
        x[IM_B] = self.i_m_beta;
        x
    }

    /// Take back the series-cable quantities.
    pub(super) fn load_series(&mut self, x: &[f64; N_SERIES]) {
        self.read_common(x);
    }

    /// Take back the π-cable quantities.
    pub(super) fn load_pi(&mut self, x: &[f64; N_PI]) {
        self.read_common(x);
        self.v_m_alpha = x[VM_A];
        self.v_m_beta = x[VM_B];
        self.i_m_alpha = x[IM_A];
        self.i_m_beta = x[IM_B];
    }

    fn write_common(&self, x: &mut [f64]) {
        x[I_DC] = self.i_dc;
        x[V_A] = self.v_alpha;
        x[V_B] = self.v_beta;
        x[IS_A] = self.i_s_alpha;
        x[IS_B] = self.i_s_beta;
        x[W_M] = self.omega_m;
        x[PSI_A] = self.psi_alpha;
        x[PSI_B] = self.psi_beta;
        x[THETA] = self.theta_e;
    }

    fn read_common(&mut self, x: &[f64]) {
        self.i_dc = x[I_DC];
        self.v_alpha = x[V_A];
        self.v_beta = x[V_B];
        self.i_s_alpha = x[IS_A];
        self.i_s_beta = x[IS_B];
        self.omega_m = x[W_M];
        self.psi_alpha = x[PSI_A];
        self.psi_beta = x[PSI_B];
        self.theta_e = x[THETA];
    }
}
