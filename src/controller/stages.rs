//! The controller's mode bookkeeping and safe states (docs/design.md §4, §4.3, §4.7): mode
//! changes and guard notices, latching a fault and scheduling the automatic restart, the fresh
//! start, the end of the zero-current calibration and of the resistance identification, and
//! the safe outputs of a stopped or faulted drive.
//!
//! Owns: these `impl Controller` methods and the constants of the calibration, the
//! identification and the restarts. Must not touch: the sequencer's guards (`sequence.rs`),
//! the per-sample control law (`run` in `lib.rs`), the blocks' internals, FMI.

use super::calibrate::{Calibration, CalibrationResult};
use super::current::CurrentControl;
use super::dclink::DcLink;
use super::derived::{Tuning, estimator_gains};
use super::estimator::Applied;
use super::observer::EmfObserver;
use super::pi::Pi;
use super::pll::Pll;
use super::po::PerturbObserve;
use super::rident::{Identified, ResistanceFit};
use super::transforms::{Cplx, wrap};
use super::{Controller, ControllerEvent, FaultCode, Mode};
use std::f64::consts::{FRAC_PI_2, PI};

/// An align current below this fraction of `i_start` (rms over the identification
/// window) is too small to identify `R` from (–).
const R_IDENT_CURRENT_FRACTION: f64 = 0.5;

/// Largest offset or noise a calibration accepts, as a fraction of `i_start` for the
/// currents and of `R_est·i_start` for the voltages (–): more means a current flowed or a
/// turning rotor's EMF was read.
const CALIBRATION_LIMIT_FRACTION: f64 = 0.2;

/// How far each automatic restart turns the align angle on (rad): 120° electrical, so a
/// restart never aligns where the failed start did.
const RESTART_ALIGN_STEP: f64 = 2.0 * PI / 3.0;

impl Controller {
    // ---------------------------------------------------------------------------------
    // Mode bookkeeping and safe states
    // ---------------------------------------------------------------------------------

    /// Switches mode and logs why.
    pub(super) fn change_mode(&mut self, tk: f64, to: Mode, reason: String, ev: &mut Vec<ControllerEvent>) {
        if to != self.mode {
            ev.push(ControllerEvent::ModeChange { time: tk, from: self.mode, to, reason });
            self.mode = to;
            self.waiting = false;
            if matches!(to, Mode::Stopped | Mode::Fault) {
                // The safe state regulates i_dc down from scratch (no running integrator).
                self.dc.rest();
            }
        }
    }

    /// Emits a guard-waiting event once per wait (the text is made only then: a wait
    /// lasts many cycles, which must not allocate).
    pub(super) fn wait(&mut self, tk: f64, what: impl FnOnce() -> String, ev: &mut Vec<ControllerEvent>) {
        if !self.waiting {
            ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what: what() });
            self.waiting = true;
        }
    }

    /// Latches a fault; a loss of synchronism or an over-current with restarts left
    /// schedules an automatic restart `restart_delay` later (docs/design.md §4.7).
    pub(super) fn enter_fault(&mut self, tk: f64, code: FaultCode, detail: String, ev: &mut Vec<ControllerEvent>) {
        ev.push(ControllerEvent::Fault { time: tk, code, detail });
        let p = &self.params;
        let restartable = matches!(code, FaultCode::LossOfSync | FaultCode::OverCurrent);
        self.restart_at = (restartable && self.restarts < p.restart_attempts).then_some(tk + p.restart_delay);
        let reason = match self.restart_at {
            Some(t) => format!("fault: {}; automatic restart at t = {t:.4} s", code.describe()),
            None => format!("fault: {}", code.describe()),
        };
        self.change_mode(tk, Mode::Fault, reason, ev);
        self.fault = code;
    }

    /// Fresh start (a rising edge of `enable`, or an automatic restart): all estimator and
    /// regulator states reset; the align angle is `theta_align`, turned on by
    /// `RESTART_ALIGN_STEP` per automatic restart.
    pub(super) fn fresh_start(&mut self, tk: f64, why: String, ev: &mut Vec<ControllerEvent>) {
        let p = &self.params;
        self.t_start = tk;
        self.fault = FaultCode::None;
        self.restart_at = None;
        self.align_base = if self.restarts == 0 {
            p.theta_align
        } else {
            wrap(p.theta_align + f64::from(self.restarts) * RESTART_ALIGN_STEP)
        };
        self.align_e_d = 0.0;
        self.align_held = 0.0;
        self.align_vi = 0.0;
        self.align_ii = 0.0;
        self.calibration = Calibration::default();
        // an automatic restart keeps the calibration of the first start: the rotor may
        // still be turning (its EMF is no sensor offset)
        self.calibrating = p.t_calibrate > 0.0 && self.restarts == 0;
        self.est.restart();
        self.obs = EmfObserver::default();
        self.pll = Pll::default();
        self.omega_f = 0.0;
        self.omega_stab = 0.0;
        // docs/design.md §4 step 2: the virtual frame starts 90° behind the parked rotor.
        self.theta_v = wrap(self.align_base - FRAC_PI_2);
        self.omega_v = 0.0;
        self.theta_comp = 0.0;
        self.comp_err = 0.0;
        self.speed_pi = Pi::default();
        self.n_ref = 0.0;
        self.cur = CurrentControl::default();
        self.dc = DcLink::default();
        self.po = PerturbObserve::default();
        self.los_timer = 0.0;
        self.pending_m = Cplx::ZERO;
        self.pending_duty = 0.0;
        self.r_fit = ResistanceFit::default();
        self.r_identified = None;
        self.change_mode(tk, Mode::Align, why, ev);
    }

    /// The commands of this sample, for the measurement estimator (when it is on).
    #[inline]
    fn record_command(&mut self, a: Applied) {
        if est_gains!(self).is_some() {
            self.est.set_command(a);
        }
    }

    /// End of the zero-current calibration (calibrate): take the offsets, and with
    /// `noise_tuning` choose the estimator and the sensorless bandwidths from the noise.
    /// A refused calibration keeps what the last accepted one set.
    pub(super) fn finish_calibration(&mut self, tk: f64, ev: &mut Vec<ControllerEvent>) {
        self.calibrating = false;
        let p = &self.params;
        let (i_limit, v_limit) =
            (CALIBRATION_LIMIT_FRACTION * p.i_start, CALIBRATION_LIMIT_FRACTION * p.r_est * p.i_start);
        let detail = match self.calibration.finish(i_limit, v_limit) {
            CalibrationResult::Accepted { cal, samples } => {
                let o = cal.offsets;
                let mut detail = format!(
                    "{samples} samples: offsets i_a {:.4}, i_b {:.4}, i_c {:.4}, i_dc {:.4} A, v_a {:.3}, v_b {:.3}, v_c \
                     {:.3} V; noise {:.4} A, {:.3} V",
                    o[0], o[1], o[2], o[6], o[3], o[4], o[5], cal.sigma_i, cal.sigma_v
                );
                let mut tuning = Tuning { cal, noisy: false, est: None };
                if p.noise_tuning {
                    tuning.noisy = cal.sigma_i > p.noise_threshold_i || cal.sigma_v > p.noise_threshold_v;
                    if tuning.noisy {
                        let (si, sv) = cal.estimator_sigmas(p.noise_threshold_i, p.noise_threshold_v);
                        match estimator_gains(p, si, sv) {
                            Ok(g) => {
                                tuning.est = Some(Box::new(g));
                                detail += &format!(
                                    "; noisy sensors: estimator on with est_sigma_i {si:.4} A, est_sigma_v {sv:.3} V, \
                                     sensorless PLL {} rad/s and speed filter {} rad/s",
                                    p.pll_bandwidth_noisy, p.speed_filter_bandwidth_noisy
                                );
                            }
                            Err(e) => detail += &format!("; noisy sensors, but {e}: the estimator stays off"),
                        }
                    } else {
                        detail += "; quiet sensors: estimator off";
                    }
                }
                if tuning.est.is_some() {
                    // the estimator starts from this sample's measurements
                    self.est.restart();
                }
                self.tuning = tuning;
                detail
            }
            CalibrationResult::Rejected(why) => why,
        };
        ev.push(ControllerEvent::Calibration { time: tk, detail });
    }

    /// The lumped resistance the observer and `u_q'` use: identified, else `R_est`.
    pub(super) fn r_used(&self) -> f64 {
        self.r_identified.unwrap_or(self.params.r_est)
    }

    /// End of align: take the standstill fit of `R` (rident) if it is usable, and say so.
    pub(super) fn finish_identification(&mut self, tk: f64, ev: &mut Vec<ControllerEvent>) {
        let p = &self.params;
        if !p.identify_r {
            return;
        }
        let (r, detail) = match self.r_fit.finish(p.r_est, p.r_ident_ratio_max, R_IDENT_CURRENT_FRACTION * p.i_start) {
            Identified::Accepted { r, samples } => {
                (Some(r), format!("least squares over {samples} samples, R_est = {} Ohm", p.r_est))
            }
            Identified::Rejected(why) => (None, why),
        };
        self.r_identified = r;
        if let (Some(r), Some(g)) = (r, est_gains!(self)) {
            // the estimator's model follows the identified R (its gains stay)
            self.est.set_model(g.ac_model(r));
        }
        ev.push(ControllerEvent::Identification { time: tk, r, detail });
    }

    /// Safe outputs (stopped or faulted): zero modulation at once, DC-link current
    /// reference ramped down at `i_dc_ramp_down` and regulated; duty 0 once it is off.
    /// With an unusable `i_dc` measurement the duty is −1 (drives `i_dc` to zero).
    pub(super) fn safe_step(&mut self, i_dc: f64) {
        let p = &self.params;
        // Never ask for more than flows now, then ramp down.
        let start = if i_dc.is_finite() { self.i_dc_ref.min(i_dc) } else { self.i_dc_ref };
        self.i_dc_ref = (start - p.i_dc_ramp_down * p.ts).max(0.0);
        let duty = if !i_dc.is_finite() {
            self.dc.rest();
            -1.0
        } else if self.i_dc_ref <= 0.0 && i_dc <= p.i_dc_off {
            self.dc.rest();
            0.0
        } else {
            // Outputs of the safe state apply at once (no delay), with m = 0.
            let model = self.dc_model(false);
            // (no rotation at ω = 0: e^{j0} = 1 exactly)
            self.dc.duty_rot(self.i_dc_ref, i_dc, Cplx::ZERO, Cplx::ZERO, Cplx::new(1.0, 0.0), 0.0, &model)
        };
        self.record_command(Applied { m: Cplx::ZERO, duty });
        self.pending_m = Cplx::ZERO;
        self.pending_duty = 0.0;
        self.out.m_a = 0.0;
        self.out.m_b = 0.0;
        self.out.m_c = 0.0;
        self.out.duty_dc = duty;
        self.out.iq_ref = 0.0;
        self.out.i_dc_ref = self.i_dc_ref;
        self.out.mode = self.mode;
        self.out.fault = self.fault;
        self.out.restarts = self.restarts;
    }

    /// Overrides the outputs of a cycle that ended in a fault with the safe state.
    pub(super) fn safe_step_outputs_only(&mut self) {
        self.pending_m = Cplx::ZERO;
        self.pending_duty = 0.0;
        self.record_command(Applied::default());
        self.dc.rest();
        self.out.m_a = 0.0;
        self.out.m_b = 0.0;
        self.out.m_c = 0.0;
        self.out.duty_dc = 0.0;
        self.out.iq_ref = 0.0;
        self.out.mode = self.mode;
        self.out.fault = self.fault;
        self.out.restarts = self.restarts;
    }
}
