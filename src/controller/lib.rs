//! The sensorless field-oriented controller of docs/design.md §4: I-f startup from standstill,
//! then the paper's three-terminal transition to back-EMF observer + PLL control.
//!
//! This module owns the control law and its sample clock. It knows nothing of FMI (the
//! FMU binding is built on the public API below) nor of the plant's internals: it sees
//! only the surface measurements of [`ControllerInputs`] and produces the CSI modulation
//! and DC-link duty of [`ControllerOutputs`].
//!
//! Blocks (one submodule each): [`transforms`] (Clarke/Park, docs/design.md §2), [`observer`]
//! (back-EMF on surface quantities with `R_est = R_s + R_c`, `L_est = L_s + L_c`),
//! [`pll`] (`theta_est`, speed), [`current`] (control-frame current loop with
//! filter-capacitor compensation `i_w* = i_s* + jω C_filter v_c`), [`dclink`] (PI on
//! `duty_dc` with CSI DC-side voltage feed-forward and one-cycle-delay compensation,
//! docs/design.md §7), [`pi`] (speed PI with anti-windup), [`po`] (perturb and observe on
//! `theta_comp`, design choices in its module doc), [`rident`] (the lumped resistance
//! identified at standstill over the end of align, which replaces `R_est` in the observer
//! and in `u_q'` from then on), [`estimator`] (with `estimator = true`: a steady-state
//! Kalman filter of the measurements, whose estimates the current loop, the modulation,
//! the DC-link regulator and the P&O's current use), [`clock`] (sample instants), and
//! [`params`] (every gain and limit). Once sensorless the PLL and the speed filter use
//! `pll_bandwidth_sensorless` and `speed_filter_bandwidth_sensorless`.
//!
//! Sequencer (docs/design.md §4; times from the rising edge of `enable`):
//! `Stopped → Align → If → Compensate → Terminal2 → Terminal3 → Sensorless`, or with
//! `transition = Direct`: `… → If → Sensorless` at `t_terminal2`. A terminal switch whose
//! precondition fails (compensator not converged, EMF below `e_min_switch`) waits and
//! emits [`ControllerEvent::GuardWaiting`] once. In terminal 3 the speed PI is closed
//! bumplessly (integrator preset to `i_start·cos(theta_comp)`, reference preset to the
//! estimated speed) with the torque command divided by `cos(theta_comp)` (docs/design.md §7),
//! and the P&O maximizes `u_q' = (v_q − R_est i_q)/ω̂_e − L_est i_d` in the control frame
//! (the `L_est i_d` cross-coupling term is zero in steady state since `i_d* = 0`; it
//! keeps the current loop's transients after each move out of the objective). Its final
//! symmetric probe locates the maximum through the objective's slope
//! `u_d' = (v_d − R_est i_d)/ω̂_e + L_est i_q ≈ ψ_f sin(theta_ctrl − theta_e)
//! = −∂u_q'/∂theta_comp`, which does not depend on `R` while `i_d = 0` (docs/design.md §7) and
//! is first order in the angle error (details in [`po`]). When the search has converged
//! the mode becomes `Sensorless` and `theta_comp` stays where it ended (the observer's
//! `R`-induced bias vanishes with `i_d = 0`, so it needs no further tracking).
//!
//! Safe states: `enable = false` gives a controlled stop (zero modulation, DC-link
//! current ramped down at `i_dc_ramp_down`, mode `Stopped`); `enable = true` again is a
//! fresh start with all estimator and regulator states reset. A fault (loss of
//! synchronism, over-current, non-finite input) gives the same safe outputs with mode
//! `Fault`; it stays latched (mode 7, `fault` code kept) until `enable` goes false and
//! then true again, which is a fresh start.
//!
//! Timing (docs/design.md §4): [`Controller::do_step`] runs every sample instant `t0 + k·Ts` in
//! `[t, t+h)`. The command computed from the measurements of sample k is always computed
//! for the interval in which the plant applies it, [t_{k+1}, t_{k+2}) (one cycle of
//! computation delay, as on the DSP): the modulation angle is advanced by 1.5 samples of
//! the control-frame rotation and the DC-link current is predicted one sample ahead.
//! `computation_delay` only decides when that command becomes an output: at sample k+1
//! (`true`, for Gauss–Seidel masters, where the plant steps right after the controller)
//! or at sample k (`false`, for Jacobi masters, which hand it to the plant one step later
//! themselves). Both arrangements therefore give the same trajectory, bit for bit.
//! Angle outputs are those used for the measurements of the last sample instant.

#![forbid(unsafe_code)]

pub mod calibrate;
pub mod clock;
pub mod current;
pub mod dclink;
pub mod estimator;
pub mod observer;
pub mod params;
pub mod pi;
pub mod pll;
pub mod po;
pub mod rident;
pub mod transforms;

pub use params::{ControllerError, ControllerParams, Transition};

use calibrate::{Calibrated, Calibration, CalibrationResult};
use clock::SampleClock;
use csifoc_math as math;
use current::{CurrentControl, CurrentGains};
use dclink::{DcLink, DcLinkModel};
use estimator::{Applied, EstimatorGains, EstimatorModel, MeasurementEstimator};
use observer::{EmfObserver, ObserverModel};
use pi::Pi;
use pll::Pll;
use po::{PerturbObserve, PoConfig, PoPhase};
use rident::{Identified, ResistanceFit};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI};
use std::fmt;
use transforms::{Cplx, clarke, inv_clarke, inv_park, park, wrap};

/// An align current below this fraction of `i_start` (rms over the identification
/// window) is too small to identify `R` from (–).
const R_IDENT_CURRENT_FRACTION: f64 = 0.5;

/// Samples from a sample instant to the middle of the interval in which the command
/// computed there is applied (one cycle of computation delay, then half a cycle).
const ESTIMATOR_LEAD: f64 = 1.5;

/// Smallest DC-link current used as divisor in `m = i_w*/i_dc` (A) (numerical guard only:
/// below it the modulation saturates at |m| = 1 anyway).
const I_DC_DIVISOR_MIN: f64 = 1e-9;

/// Largest offset or noise a calibration accepts, as a fraction of `i_start` for the
/// currents and of `R_est·i_start` for the voltages (–): more means a current flowed or a
/// turning rotor's EMF was read.
const CALIBRATION_LIMIT_FRACTION: f64 = 0.2;

/// Largest angle the I-f stabilizer moves the control angle by (rad).
const IF_DAMPING_MAX_ANGLE: f64 = 0.5;

/// How far each automatic restart turns the align angle on (rad): 120° electrical, so a
/// restart never aligns where the failed start did.
const RESTART_ALIGN_STEP: f64 = 2.0 * PI / 3.0;

/// How many times terminal 3 searches again when its search ended away from the optimum
/// (`po_accept`).
const PO_RETRIES_MAX: u32 = 2;

/// The first align step's park check uses this fraction of `align_park_emf` (docs/design.md §4.6):
/// far from the vector only part of the turning rotor's EMF lies across it.
const FIRST_PARK_FRACTION: f64 = 0.5;

/// Seconds per minute over one revolution in radians: rpm = rad/s · 60/(2π).
const RPM_PER_RAD_S: f64 = 60.0 / (2.0 * PI);

/// Largest magnitude of a measured current (`i_a`, `i_b`, `i_c`, `i_dc`) the controller
/// accepts (A); beyond it (or not finite) the input is invalid (fault 3). The FMU declares
/// it as the inputs' min/max.
pub const MAX_CURRENT: f64 = 1e4;
/// Largest magnitude of a measured voltage (`v_a`, `v_b`, `v_c`) accepted (V).
pub const MAX_VOLTAGE: f64 = 1e5;
/// Largest magnitude of the speed reference accepted (rpm) (it is then clamped to
/// [`ControllerParams::speed_ref_min`], `speed_ref_max`).
pub const MAX_SPEED_REF: f64 = 1e5;

/// Operating mode (FMU integer output `mode`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum Mode {
    /// 0: not running; zero modulation, DC-link current ramped down.
    Stopped = 0,
    /// 1: align — current ramped to `i_start` at `theta_align`, the rotor parks.
    Align = 1,
    /// 2: I-f — terminal 1, virtual frame with ramped speed, `iq* = i_start`.
    If = 2,
    /// 3: still terminal 1, compensator drives `theta_est + theta_comp → θ*`.
    Compensate = 3,
    /// 4: terminal 2 — control angle `theta_est + theta_comp`, `iq*` still fixed.
    Terminal2 = 4,
    /// 5: terminal 3 — speed PI closed, P&O correction of `theta_comp`.
    Terminal3 = 5,
    /// 6: sensorless FOC at `speed_ref`, correction converged.
    Sensorless = 6,
    /// 7: fault latched (see [`FaultCode`]); safe outputs.
    Fault = 7,
}

impl Mode {
    /// From the FMU integer value.
    pub fn from_i32(v: i32) -> Option<Mode> {
        Some(match v {
            0 => Mode::Stopped,
            1 => Mode::Align,
            2 => Mode::If,
            3 => Mode::Compensate,
            4 => Mode::Terminal2,
            5 => Mode::Terminal3,
            6 => Mode::Sensorless,
            7 => Mode::Fault,
            _ => return None,
        })
    }

    /// Short lower-case name as in docs/design.md §4.
    pub fn name(self) -> &'static str {
        match self {
            Mode::Stopped => "stopped",
            Mode::Align => "align",
            Mode::If => "if",
            Mode::Compensate => "compensate",
            Mode::Terminal2 => "terminal2",
            Mode::Terminal3 => "terminal3",
            Mode::Sensorless => "sensorless",
            Mode::Fault => "fault",
        }
    }
}

impl fmt::Display for Mode {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

/// Why the controller is in [`Mode::Fault`] (FMU integer output `fault`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[repr(i32)]
pub enum FaultCode {
    /// 0: no fault.
    None = 0,
    /// 1: loss of synchronism — speed estimate or EMF inconsistent with the command.
    LossOfSync = 1,
    /// 2: over-current — a measured phase current or `i_dc` above `i_max`.
    OverCurrent = 2,
    /// 3: invalid input — a measurement or `speed_ref` is NaN, infinite or outside its
    /// range ([`MAX_CURRENT`], [`MAX_VOLTAGE`], [`MAX_SPEED_REF`]).
    InvalidInput = 3,
    /// 4: a computed output was not finite (an overflow at the edge of the parameter and
    /// input ranges); the cycle's outputs were replaced by the safe state.
    NonFinite = 4,
}

impl FaultCode {
    /// All codes, in numeric order (for documentation generators).
    pub const ALL: [FaultCode; 5] =
        [FaultCode::None, FaultCode::LossOfSync, FaultCode::OverCurrent, FaultCode::InvalidInput, FaultCode::NonFinite];

    /// One-sentence description used to document the codes in the FMU.
    pub fn describe(self) -> &'static str {
        match self {
            FaultCode::None => "no fault",
            FaultCode::LossOfSync => {
                "loss of synchronism: |speed_est - commanded speed| > los_speed_error or \
                 |EMF|/(psi_f_est*omega_est) outside [los_emf_ratio_min, los_emf_ratio_max] \
                 for los_time, above los_min_speed"
            }
            FaultCode::OverCurrent => "over-current: a measured phase current or i_dc above i_max",
            FaultCode::InvalidInput => {
                "invalid input: a measurement or speed_ref is NaN, infinite or outside its range \
                 (currents |i| <= 1e4 A, voltages |v| <= 1e5 V, |speed_ref| <= 1e5 rpm)"
            }
            FaultCode::NonFinite => {
                "non-finite computation: an output computed at a sample was NaN or infinite (an overflow at the \
                 edge of the parameter and input ranges); the outputs of that sample were replaced by the safe state"
            }
        }
    }

    /// From the FMU integer value.
    pub fn from_i32(v: i32) -> Option<FaultCode> {
        FaultCode::ALL.iter().copied().find(|c| *c as i32 == v)
    }
}

/// Measurements and commands of one sample (docs/design.md §4 inputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ControllerInputs {
    /// Line current into the cable, phase a (A).
    pub i_a: f64,
    /// Line current into the cable, phase b (A).
    pub i_b: f64,
    /// Line current into the cable, phase c (A).
    pub i_c: f64,
    /// Filter-capacitor voltage, phase a (V).
    pub v_a: f64,
    /// Filter-capacitor voltage, phase b (V).
    pub v_b: f64,
    /// Filter-capacitor voltage, phase c (V).
    pub v_c: f64,
    /// DC-link current (A).
    pub i_dc: f64,
    /// Speed reference (rpm) (mechanical), used in closed loop; clamped to
    /// [`ControllerParams::speed_ref_min`, `speed_ref_max`].
    pub speed_ref: f64,
    /// Run command: rising edge starts, false stops (and unlatches a fault).
    pub enable: bool,
}

/// Outputs (docs/design.md §4), valid from the last sample instant.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerOutputs {
    /// CSI modulation, phase a (–).
    pub m_a: f64,
    /// CSI modulation, phase b (–).
    pub m_b: f64,
    /// CSI modulation, phase c (–).
    pub m_c: f64,
    /// DC-link chopper duty (–) in [−1, 1].
    pub duty_dc: f64,
    /// PLL angle estimate `theta_est` (rad), wrapped.
    pub theta_est: f64,
    /// Filtered speed estimate (rpm).
    pub speed_est: f64,
    /// Control-frame angle `theta_ctrl` (rad), wrapped.
    pub theta_ctrl: f64,
    /// Virtual (I-f) frame angle `θ*` (rad), wrapped.
    pub theta_virtual: f64,
    /// Compensation angle `theta_comp` (rad), wrapped.
    pub theta_comp: f64,
    /// Measured d current in the control frame (A).
    pub id_ctrl: f64,
    /// Measured q current in the control frame (A).
    pub iq_ctrl: f64,
    /// q current reference in the control frame (A).
    pub iq_ref: f64,
    /// DC-link current reference (A).
    pub i_dc_ref: f64,
    /// The resistance identified at standstill in this start (Ω), 0 while none is (align
    /// not over, identification off, or its result refused).
    pub r_identified: f64,
    /// Current-sensor noise measured in the calibration (A), 0 before.
    pub noise_i_measured: f64,
    /// Voltage-sensor noise measured in the calibration (V), 0 before.
    pub noise_v_measured: f64,
    /// Automatic restarts since `enable` went true.
    pub restarts: u32,
    /// Operating mode.
    pub mode: Mode,
    /// Fault code (`None` unless `mode` is `Fault`).
    pub fault: FaultCode,
}

impl ControllerOutputs {
    /// The Real outputs with their FMU names.
    fn reals(&self) -> [(&'static str, f64); 16] {
        [
            ("m_a", self.m_a),
            ("m_b", self.m_b),
            ("m_c", self.m_c),
            ("duty_dc", self.duty_dc),
            ("theta_est", self.theta_est),
            ("speed_est", self.speed_est),
            ("theta_ctrl", self.theta_ctrl),
            ("theta_virtual", self.theta_virtual),
            ("theta_comp", self.theta_comp),
            ("id_ctrl", self.id_ctrl),
            ("iq_ctrl", self.iq_ctrl),
            ("iq_ref", self.iq_ref),
            ("i_dc_ref", self.i_dc_ref),
            ("R_identified", self.r_identified),
            ("noise_i_measured", self.noise_i_measured),
            ("noise_v_measured", self.noise_v_measured),
        ]
    }

    /// The first output that is not finite, with its value.
    #[inline]
    pub fn first_non_finite(&self) -> Option<(&'static str, f64)> {
        // every cycle: one pass of multiply-adds (x·0 is NaN for a non-finite x), the names
        // only when one is found
        let probe = self.reals().iter().fold(0.0, |acc, (_, v)| acc + v * 0.0);
        if probe == 0.0 { None } else { self.reals().into_iter().find(|(_, v)| !v.is_finite()) }
    }

    /// Replaces every non-finite output by 0.
    fn zero_non_finite(&mut self) {
        for x in [
            &mut self.m_a,
            &mut self.m_b,
            &mut self.m_c,
            &mut self.duty_dc,
            &mut self.theta_est,
            &mut self.speed_est,
            &mut self.theta_ctrl,
            &mut self.theta_virtual,
            &mut self.theta_comp,
            &mut self.id_ctrl,
            &mut self.iq_ctrl,
            &mut self.iq_ref,
            &mut self.i_dc_ref,
            &mut self.r_identified,
            &mut self.noise_i_measured,
            &mut self.noise_v_measured,
        ] {
            if !x.is_finite() {
                *x = 0.0;
            }
        }
    }
}

impl Default for ControllerOutputs {
    fn default() -> ControllerOutputs {
        ControllerOutputs {
            m_a: 0.0,
            m_b: 0.0,
            m_c: 0.0,
            duty_dc: 0.0,
            theta_est: 0.0,
            speed_est: 0.0,
            theta_ctrl: 0.0,
            theta_virtual: 0.0,
            theta_comp: 0.0,
            id_ctrl: 0.0,
            iq_ctrl: 0.0,
            iq_ref: 0.0,
            i_dc_ref: 0.0,
            r_identified: 0.0,
            noise_i_measured: 0.0,
            noise_v_measured: 0.0,
            restarts: 0,
            mode: Mode::Stopped,
            fault: FaultCode::None,
        }
    }
}

/// Something worth a log line.
#[derive(Clone, Debug, PartialEq)]
pub enum ControllerEvent {
    /// The mode changed at sample instant `time` (s).
    ModeChange {
        /// Sample instant (s).
        time: f64,
        /// Previous mode.
        from: Mode,
        /// New mode.
        to: Mode,
        /// Why.
        reason: String,
    },
    /// A terminal switch is due but its precondition does not hold; emitted once per wait.
    GuardWaiting {
        /// Sample instant (s).
        time: f64,
        /// Mode that is being held.
        mode: Mode,
        /// What is missing.
        what: String,
    },
    /// The resistance identification of the align stage ended (`rident`).
    Identification {
        /// Sample instant (s).
        time: f64,
        /// The identified `R` (Ω) when it is used from now on, `None` when `R_est` stays.
        r: Option<f64>,
        /// The fit, or why it was not used.
        detail: String,
    },
    /// The zero-current calibration at the start of align ended.
    Calibration {
        /// Sample instant (s).
        time: f64,
        /// What was found and what it set, or why it was refused.
        detail: String,
    },
    /// An automatic restart after a fault.
    Restart {
        /// Sample instant (s).
        time: f64,
        /// This restart's number (1 for the first).
        attempt: u32,
        /// `restart_attempts`.
        of: u32,
        /// The fault it restarts after.
        after: FaultCode,
    },
    /// A fault was latched.
    Fault {
        /// Sample instant (s).
        time: f64,
        /// Fault code.
        code: FaultCode,
        /// Measured values behind it.
        detail: String,
    },
}

impl ControllerEvent {
    /// The same event with its time moved by `dt` (s): a caller that runs the controller
    /// on the time since a start time reports absolute times.
    pub fn shifted(mut self, dt: f64) -> ControllerEvent {
        match &mut self {
            ControllerEvent::ModeChange { time, .. }
            | ControllerEvent::GuardWaiting { time, .. }
            | ControllerEvent::Identification { time, .. }
            | ControllerEvent::Calibration { time, .. }
            | ControllerEvent::Restart { time, .. }
            | ControllerEvent::Fault { time, .. } => *time += dt,
        }
        self
    }
}

impl fmt::Display for ControllerEvent {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ControllerEvent::ModeChange { time, from, to, reason } => {
                write!(f, "t={time:.4} s: mode {from} -> {to} ({reason})")
            }
            ControllerEvent::GuardWaiting { time, mode, what } => {
                write!(f, "t={time:.4} s: holding {mode}: {what}")
            }
            ControllerEvent::Identification { time, r: Some(r), detail } => {
                write!(f, "t={time:.4} s: R identified at standstill: {r:.4} Ohm ({detail}), used from now on")
            }
            ControllerEvent::Identification { time, r: None, detail } => {
                write!(f, "t={time:.4} s: R not identified, R_est stays: {detail}")
            }
            ControllerEvent::Calibration { time, detail } => {
                write!(f, "t={time:.4} s: zero-current calibration: {detail}")
            }
            ControllerEvent::Restart { time, attempt, of, after } => {
                write!(
                    f,
                    "t={time:.4} s: automatic restart {attempt} of {of} after fault {} ({})",
                    *after as i32,
                    after.describe()
                )
            }
            ControllerEvent::Fault { time, code, detail } => {
                write!(f, "t={time:.4} s: FAULT {} ({code:?}): {detail}", *code as i32)
            }
        }
    }
}

/// Constants derived once from the parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
struct Derived {
    obs_a: f64,
    pll_kp: f64,
    pll_ki: f64,
    speed_a: f64,
    /// PLL gains and speed-filter coefficient once sensorless.
    pll_kp_run: f64,
    pll_ki_run: f64,
    speed_a_run: f64,
    /// The same once sensorless with sensors that the calibration found noisy.
    pll_kp_noisy: f64,
    pll_ki_noisy: f64,
    speed_a_noisy: f64,
    /// Coefficient of the low-pass on the EMF across the align vector.
    align_a: f64,
    /// Coefficient of the low-pass on the PLL speed the I-f stabilizer uses.
    stab_a: f64,
    /// rpm (mechanical) per rad/s (electrical).
    rpm_per_rad: f64,
    /// I-f final electrical speed (rad/s).
    omega_if: f64,
    /// I-f electrical acceleration (rad/s²).
    accel_if: f64,
    /// Models and gains of the measurement estimator, when it is on (behind a pointer:
    /// they are read only with the estimator on, and keep the controller's state small).
    est: Option<Box<EstimatorGains>>,
}

impl Derived {
    fn new(p: &ControllerParams) -> Result<Derived, ControllerError> {
        let (pll_kp, pll_ki) = Pll::gains(p.pll_bandwidth, p.pll_damping);
        let (pll_kp_run, pll_ki_run) = Pll::gains(p.pll_bandwidth_sensorless, p.pll_damping);
        let (pll_kp_noisy, pll_ki_noisy) = Pll::gains(p.pll_bandwidth_noisy, p.pll_damping);
        let rpm_per_rad = RPM_PER_RAD_S / p.pole_pairs as f64;
        // with noise_tuning the calibration decides on the estimator (Controller::finish_calibration)
        let est = if p.estimator && !p.noise_tuning {
            Some(Box::new(estimator_gains(p, p.est_sigma_i, p.est_sigma_v).map_err(|message| ControllerError {
                parameter: "estimator",
                message: format!("{message}, or set estimator = false"),
            })?))
        } else {
            None
        };
        Ok(Derived {
            obs_a: EmfObserver::coefficient(p.observer_bandwidth, p.ts),
            pll_kp,
            pll_ki,
            speed_a: 1.0 - math::exp(-p.speed_filter_bandwidth * p.ts),
            pll_kp_run,
            pll_ki_run,
            speed_a_run: 1.0 - math::exp(-p.speed_filter_bandwidth_sensorless * p.ts),
            pll_kp_noisy,
            pll_ki_noisy,
            speed_a_noisy: 1.0 - math::exp(-p.speed_filter_bandwidth_noisy * p.ts),
            align_a: 1.0 - math::exp(-p.align_damping_bandwidth * p.ts),
            stab_a: 1.0 - math::exp(-p.if_damping_bandwidth * p.ts),
            rpm_per_rad,
            omega_if: p.if_speed / rpm_per_rad,
            accel_if: p.ramp_rate / rpm_per_rad,
            est,
        })
    }
}

/// The measurement estimator's gains for sensor noise `sigma_i` (A) and `sigma_v` (V) and
/// the process noise of the parameters; `Err` says what to change.
fn estimator_gains(p: &ControllerParams, sigma_i: f64, sigma_v: f64) -> Result<EstimatorGains, String> {
    let model = EstimatorModel {
        ts: p.ts,
        c_filter: p.c_filter,
        r: p.r_est,
        l: p.l_est,
        l_dc: p.l_dc_est,
        r_dc: p.r_dc_est,
        f_grid: p.f_grid_est,
        sigma_i,
        sigma_v,
        q_iw: p.est_q_iw,
        q_e: p.est_q_e,
        q_dc: p.est_q_dc,
        lead: ESTIMATOR_LEAD,
    };
    EstimatorGains::new(&model).map_err(|e| {
        format!(
            "{e}: the estimator's gains do not settle for sensor noise {sigma_i} A / {sigma_v} V; make est_q_iw, \
             est_q_e and est_q_dc larger against it"
        )
    })
}

/// What the zero-current calibration of this start set (`noise_tuning`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
struct Tuning {
    /// Offsets and noise found (zero offsets while none is accepted).
    cal: Calibrated,
    /// The sensors were found noisy: narrow sensorless bandwidths.
    noisy: bool,
    /// The estimator's gains chosen from the measured noise (noisy sensors only).
    est: Option<Box<EstimatorGains>>,
}

/// `e^{j·theta_comp}` for the last `theta_comp` it was asked for: a cache, not state —
/// not serialized, and equal to any other (so two controllers in the same state compare
/// equal whatever they computed before).
#[derive(Clone, Copy, Debug, Default)]
struct RotCache {
    valid: bool,
    angle: f64,
    rot: Cplx,
}

impl PartialEq for RotCache {
    fn eq(&self, _: &RotCache) -> bool {
        true
    }
}

/// The controller: all state is serializable and cloneable (FMU get/set/serialize state).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Controller {
    params: ControllerParams,
    derived: Derived,
    clock: SampleClock,
    mode: Mode,
    fault: FaultCode,
    enable_prev: bool,
    /// Sample instant of the last rising edge of `enable` (s).
    t_start: f64,
    /// The Kalman filter of the measurements (used when `estimator` is on).
    est: MeasurementEstimator,
    obs: EmfObserver,
    pll: Pll,
    /// Filtered electrical speed estimate (rad/s).
    omega_f: f64,
    /// The PLL speed low-passed for the I-f stabilizer (rad/s).
    omega_stab: f64,
    /// Virtual frame angle θ* for the next sample (rad).
    theta_v: f64,
    /// Virtual frame speed ω* [rad/s electrical].
    omega_v: f64,
    /// Compensation angle (unwrapped, small) (rad).
    theta_comp: f64,
    /// Compensator residual `wrap(θ* − θ_est − θ_comp)` (rad).
    comp_err: f64,
    speed_pi: Pi,
    /// Rate-limited speed reference (rpm).
    n_ref: f64,
    cur: CurrentControl,
    dc: DcLink,
    po: PerturbObserve,
    /// How long a loss-of-sync condition has lasted (s).
    los_timer: f64,
    /// A guard-waiting event was emitted for the present mode.
    waiting: bool,
    i_dc_ref: f64,
    /// Modulation and duty computed at the last sample, output at the next (delay).
    pending_m: Cplx,
    pending_duty: f64,
    /// The standstill fit of `R` over the end of align.
    r_fit: ResistanceFit,
    /// `R` identified in this start (Ω), used instead of `R_est` once set.
    r_identified: Option<f64>,
    /// Align angle `theta_align` of this start (turned on by each automatic restart) (rad).
    align_base: f64,
    /// Low-passed EMF across the align vector: the d-axis voltage less `R i_d` (V).
    align_e_d: f64,
    /// Time the first align step has been held for a rotor still moving (s).
    align_held: f64,
    /// The same low-pass of `v·i` (W) and `|i|²` (A²) in align: the running fit of R.
    align_vi: f64,
    align_ii: f64,
    /// The zero-current calibration's sums, and what it set.
    calibration: Calibration,
    tuning: Tuning,
    /// Automatic restarts since `enable` went true.
    restarts: u32,
    /// Sample instant from which the pending automatic restart is due (s).
    restart_at: Option<f64>,
    /// The zero-current calibration of this start is under way.
    calibrating: bool,
    /// Searches started again in this terminal 3 (`po_accept`).
    po_retries: u32,
    out: ControllerOutputs,
    #[serde(skip)]
    comp_rot: RotCache,
}

/// The gains of the measurement estimator in use: chosen by the calibration
/// (`noise_tuning`), else those of the parameters (`estimator`), else none.
macro_rules! est_gains {
    ($self:ident) => {
        $self.tuning.est.as_deref().or($self.derived.est.as_deref())
    };
}

impl Controller {
    /// A stopped controller whose sample clock starts at `start_time` (s); the first
    /// sample with `enable = true` starts the drive.
    pub fn new(params: ControllerParams, start_time: f64) -> Result<Controller, ControllerError> {
        params.validate()?;
        if !start_time.is_finite() {
            return Err(ControllerError {
                parameter: "startTime",
                message: format!("the start time must be finite; got {start_time}"),
            });
        }
        Ok(Controller {
            derived: Derived::new(&params)?,
            clock: SampleClock::new(start_time, params.ts),
            mode: Mode::Stopped,
            fault: FaultCode::None,
            enable_prev: false,
            t_start: start_time,
            est: MeasurementEstimator::default(),
            obs: EmfObserver::default(),
            pll: Pll::default(),
            omega_f: 0.0,
            omega_stab: 0.0,
            theta_v: 0.0,
            omega_v: 0.0,
            theta_comp: 0.0,
            comp_err: 0.0,
            speed_pi: Pi::default(),
            n_ref: 0.0,
            cur: CurrentControl::default(),
            dc: DcLink::default(),
            po: PerturbObserve::default(),
            los_timer: 0.0,
            waiting: false,
            i_dc_ref: 0.0,
            pending_m: Cplx::ZERO,
            pending_duty: 0.0,
            r_fit: ResistanceFit::default(),
            r_identified: None,
            align_base: params.theta_align,
            align_e_d: 0.0,
            align_held: 0.0,
            align_vi: 0.0,
            align_ii: 0.0,
            calibration: Calibration::default(),
            tuning: Tuning::default(),
            restarts: 0,
            restart_at: None,
            calibrating: false,
            po_retries: 0,
            out: ControllerOutputs::default(),
            comp_rot: RotCache::default(),
            params,
        })
    }

    /// Checks a controller that did not come from [`Controller::new`] and stepping (one
    /// restored from serialized bytes) as strictly as `new` checks its parameters: the
    /// parameters themselves, the constants derived from them, the sample clock, and that
    /// every state and output is finite.
    pub fn validate(&self) -> Result<(), ControllerError> {
        self.params.validate()?;
        let state = |message: String| Err(ControllerError { parameter: "state", message });
        if self.derived != Derived::new(&self.params)? {
            return state("the constants derived from the parameters do not match the parameters".into());
        }
        if !self.clock.is_consistent(self.params.ts) {
            return state(format!("the sample clock does not run with Ts = {} s", self.params.ts));
        }
        let scalars = [
            ("t_start", self.t_start),
            ("omega_f", self.omega_f),
            ("omega_stab", self.omega_stab),
            ("theta_v", self.theta_v),
            ("omega_v", self.omega_v),
            ("theta_comp", self.theta_comp),
            ("comp_err", self.comp_err),
            ("n_ref", self.n_ref),
            ("los_timer", self.los_timer),
            ("i_dc_ref", self.i_dc_ref),
            ("pending_duty", self.pending_duty),
            ("pending_m", self.pending_m.re),
            ("pending_m", self.pending_m.im),
            ("align_base", self.align_base),
            ("align_e_d", self.align_e_d),
            ("align_held", self.align_held),
            ("align_vi", self.align_vi),
            ("align_ii", self.align_ii),
            ("restart_at", self.restart_at.unwrap_or(0.0)),
        ];
        if let Some((name, v)) = scalars.into_iter().find(|(_, v)| !v.is_finite()) {
            return state(format!("`{name}` = {v} is not finite"));
        }
        if let Some((name, v)) = self.out.first_non_finite() {
            return state(format!("output `{name}` = {v} is not finite"));
        }
        for (block, finite) in [
            ("measurement estimator", self.est.is_finite()),
            ("observer", self.obs.is_finite()),
            ("PLL", self.pll.is_finite()),
            ("speed PI", self.speed_pi.is_finite()),
            ("current loop", self.cur.is_finite()),
            ("DC-link loop", self.dc.is_finite()),
            ("perturb and observe", self.po.is_finite()),
            ("calibration", self.calibration.is_finite()),
        ] {
            if !finite {
                return state(format!("the {block} state is not finite"));
            }
        }
        if let Some(g) = &self.tuning.est {
            let p = &self.params;
            let (si, sv) = self.tuning.cal.estimator_sigmas(p.noise_threshold_i, p.noise_threshold_v);
            match estimator_gains(p, si, sv) {
                Ok(want) if want == **g => {}
                _ => return state("the estimator's gains do not match the measured noise".into()),
            }
        }
        Ok(())
    }

    /// `e^{j·theta_comp}`, computed again only when `theta_comp` changed (it is constant
    /// in most modes); bit for bit `Cplx::expj(theta_comp)`.
    fn comp_rot(&mut self) -> Cplx {
        let a = self.theta_comp;
        if !(self.comp_rot.valid && self.comp_rot.angle.to_bits() == a.to_bits()) {
            self.comp_rot = RotCache { valid: true, angle: a, rot: Cplx::expj(a) };
        }
        self.comp_rot.rot
    }

    /// The parameters in use.
    pub fn params(&self) -> &ControllerParams {
        &self.params
    }

    /// Retunes the controller during a run: `new` differs from the parameters in use only
    /// in [`params::TUNABLE`] ones ([`ControllerParams::check_retune`]) and applies from the
    /// next sample. The states carry on: the integrators keep their values, so a new
    /// proportional gain moves the output by its change times the present error. A refused
    /// retuning changes nothing.
    pub fn retune(&mut self, new: ControllerParams) -> Result<(), ControllerError> {
        if new == self.params {
            return Ok(());
        }
        self.params.check_retune(&new)?;
        self.derived = Derived::new(&new)?;
        self.params = new;
        Ok(())
    }

    /// Present mode.
    pub fn mode(&self) -> Mode {
        self.mode
    }

    /// Present fault code.
    pub fn fault(&self) -> FaultCode {
        self.fault
    }

    /// Instant of the next sample that has not run yet (s).
    pub fn next_sample_time(&self) -> f64 {
        self.clock.instant(self.clock.next_index())
    }

    /// Runs every control cycle whose sample instant `t0 + k·Ts` falls in `[t, t+h)`
    /// (integer counter, tolerance 1e-6·Ts), with `inputs` as the measurements; appends
    /// what happened to `events`.
    pub fn do_step(&mut self, t: f64, h: f64, inputs: &ControllerInputs, events: &mut Vec<ControllerEvent>) {
        if !(t.is_finite() && h.is_finite() && h >= 0.0) {
            return;
        }
        while let Some(tk) = self.clock.next_in(t, h) {
            self.sample(tk, inputs, events);
        }
    }

    /// Outputs of the last sample instant.
    pub fn outputs(&self) -> ControllerOutputs {
        self.out
    }

    // ---------------------------------------------------------------------------------
    // One control cycle
    // ---------------------------------------------------------------------------------

    /// One control cycle at sample instant `tk`, then the check of its own outputs: a
    /// non-finite output is a fault ([`FaultCode::NonFinite`]) with the safe outputs,
    /// never a result.
    fn sample(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        if est_gains!(self).is_some() {
            self.est.next_sample();
        }
        self.cycle(tk, inp, ev);
        if let Some((name, value)) = self.out.first_non_finite() {
            if self.mode != Mode::Fault {
                let detail = format!("output `{name}` = {value} is not finite; the safe state replaces this sample");
                self.enter_fault(tk, FaultCode::NonFinite, detail, ev);
            }
            self.dc.rest();
            if !self.i_dc_ref.is_finite() {
                self.i_dc_ref = 0.0;
            }
            self.safe_step(inp.i_dc);
            self.out.zero_non_finite();
        }
    }

    /// The control cycle proper.
    fn cycle(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        // Invalid input (docs/design.md §4 step 7): latch the fault, safe outputs.
        if let Some((name, value)) = first_invalid(inp) {
            if self.mode != Mode::Fault {
                let detail = format!("input `{name}` = {value} is not finite or outside its range");
                self.enter_fault(tk, FaultCode::InvalidInput, detail, ev);
            }
            self.enable_prev = inp.enable;
            self.safe_step(inp.i_dc);
            return;
        }
        // Enable handling: rising edge = fresh start, false = controlled stop.
        let rising = inp.enable && !self.enable_prev;
        self.enable_prev = inp.enable;
        match self.mode {
            Mode::Fault => {
                if rising {
                    self.restarts = 0;
                    self.fresh_start(tk, "enable false then true: fault cleared, fresh start".into(), ev);
                } else if !inp.enable {
                    self.restart_at = None;
                } else if self.restart_at.is_some_and(|t| tk + clock::CLOCK_TOLERANCE * self.params.ts >= t) {
                    // automatic restart (docs/design.md §4.7), aligning 120° further on
                    let after = self.fault;
                    self.restarts += 1;
                    let (attempt, of) = (self.restarts, self.params.restart_attempts);
                    ev.push(ControllerEvent::Restart { time: tk, attempt, of, after });
                    self.fresh_start(tk, format!("automatic restart {attempt} of {of}"), ev);
                }
            }
            Mode::Stopped => {
                if inp.enable {
                    self.restarts = 0;
                    self.fresh_start(tk, "enable true: fresh start".into(), ev);
                }
            }
            _ => {
                if !inp.enable {
                    self.change_mode(tk, Mode::Stopped, "enable went false: controlled stop".into(), ev);
                }
            }
        }
        // Over-current (docs/design.md §4 step 7): any phase current or i_dc above i_max.
        if self.mode != Mode::Fault {
            let peak = [inp.i_a, inp.i_b, inp.i_c, inp.i_dc].iter().fold(0.0f64, |m, x| m.max(x.abs()));
            if peak > self.params.i_max {
                let detail = format!(
                    "measured |i| = {peak:.3} A > i_max = {} A (i_a {:.3}, i_b {:.3}, i_c {:.3}, i_dc {:.3})",
                    self.params.i_max, inp.i_a, inp.i_b, inp.i_c, inp.i_dc
                );
                self.enter_fault(tk, FaultCode::OverCurrent, detail, ev);
            }
        }
        if matches!(self.mode, Mode::Stopped | Mode::Fault) {
            self.safe_step(inp.i_dc);
            return;
        }
        self.run(tk, inp, ev);
    }

    /// Control cycle of the running modes (Align … Sensorless).
    fn run(&mut self, tk: f64, inp: &ControllerInputs, ev: &mut Vec<ControllerEvent>) {
        let ts = self.params.ts;
        // Time since the start, nudged by the clock tolerance so an instant k·Ts that is
        // meant to equal a switch time (e.g. 3.0 s) is not lost to rounding.
        let tau = tk - self.t_start + clock::CLOCK_TOLERANCE * ts;
        // Zero-current calibration at the start of align (calibrate): the samples read
        // only the sensors' offsets and noise; from its end on the offsets are removed.
        let raw = [inp.i_a, inp.i_b, inp.i_c, inp.v_a, inp.v_b, inp.v_c, inp.i_dc];
        if self.mode == Mode::Align && self.calibrating {
            if tau < self.params.t_calibrate {
                // no current at all meanwhile, DC link included: the safe outputs
                self.calibration.add(&raw);
                self.safe_step(inp.i_dc);
                return;
            }
            self.finish_calibration(tk, ev);
        }
        let o = &self.tuning.cal.offsets;
        let y: [f64; calibrate::CHANNELS] = std::array::from_fn(|k| raw[k] - o[k]);
        // Clarke of the surface measurements (docs/design.md §2).
        let i_raw = clarke(y[0], y[1], y[2]);
        let v_raw = clarke(y[3], y[4], y[5]);
        let i_dc_raw = y[6];

        // Standstill resistance fit over the end of align (rident: v_c = R i_s), on the
        // samples themselves (it averages them).
        let p = &self.params;
        if self.mode == Mode::Align && p.identify_r && tau >= p.t_align - p.r_ident_window {
            self.r_fit.add(i_raw, v_raw);
        }

        // Measurement estimator (estimator): the control law sees its estimates.
        let (i, v, i_dc) = match est_gains!(self) {
            Some(g) => {
                let half_e = Cplx::expj(0.5 * self.pll.omega() * ts);
                let x = self.est.update(i_raw, v_raw, i_dc_raw, half_e, p.v_rect_est, g);
                (x.i, x.v, x.i_dc)
            }
            None => (i_raw, v_raw, i_dc_raw),
        };

        // Back-EMF observer (docs/design.md §4: e = v_c − R i_s − L_est di_s/dt, R identified or
        // R_est) and PLL, on the samples themselves: the observer filters in its own
        // synchronous frame, and the estimator's EMF turns with the PLL's own speed, a
        // loop its gains were not computed for (module doc of `estimator`).
        let obs_model = ObserverModel { r: self.r_used(), l: p.l_est, ts, a: self.derived.obs_a };
        let e_hat = self.obs.update(i_raw, v_raw, self.pll.omega(), &obs_model);
        let e_mag = e_hat.norm();
        // Tracking gains once sensorless: the narrower PLL and speed filter
        // (`pll_bandwidth_sensorless`, `speed_filter_bandwidth_sensorless`).
        let d = &self.derived;
        let (pll_kp, pll_ki, speed_a) = if self.mode == Mode::Sensorless {
            if self.tuning.noisy {
                (d.pll_kp_noisy, d.pll_ki_noisy, d.speed_a_noisy)
            } else {
                (d.pll_kp_run, d.pll_ki_run, d.speed_a_run)
            }
        } else {
            (d.pll_kp, d.pll_ki, d.speed_a)
        };
        let (theta_est, est_rot) = self.pll.update_with(e_hat, e_mag, pll_kp, pll_ki, ts, p.pll_e_floor);
        if self.mode == Mode::Align {
            // The align current holds the rotor: no speed to estimate (keeps the PLL from
            // drifting on the vanishing EMF at standstill).
            self.pll.hold_speed();
        }
        self.omega_f += speed_a * (self.pll.omega() - self.omega_f);
        let n_est = self.omega_f * self.derived.rpm_per_rad;

        // Sequencer (docs/design.md §4 steps 1–6).
        self.sequence(tk, tau, e_mag, n_est, ev);

        // Align vector (docs/design.md §4.6): two steps, first theta_align + align_first_offset,
        // then turned onto theta_align; the virtual frame's d axis 90° behind it.
        if self.mode == Mode::Align {
            self.theta_v = wrap(self.align_angle(tau) - FRAC_PI_2);
        }
        // Virtual frame (docs/design.md §4 step 2): θ* = ∫ω*, ω* ramped at ramp_rate to if_speed.
        let theta_star = self.theta_v;
        let omega_star = self.omega_v;
        if self.mode != Mode::Align {
            self.omega_v = (self.omega_v + self.derived.accel_if * ts).min(self.derived.omega_if);
        }
        self.theta_v = wrap(self.theta_v + omega_star * ts);

        // I-f stabilizer (docs/design.md §4.5): θ_if = θ* − if_damping·(ω̂_e − ω*), with the PLL's
        // own speed (the least lag), faded in from half of `if_damping_speed` to all of it
        // (the PLL locks on the EMF first); it damps the rotor's hunting about θ*.
        let p = &self.params;
        self.omega_stab += self.derived.stab_a * (self.pll.omega() - self.omega_stab);
        let theta_if = if matches!(self.mode, Mode::If | Mode::Compensate) && p.if_damping > 0.0 {
            let n_star = omega_star * self.derived.rpm_per_rad;
            let gate = (2.0 * n_star / p.if_damping_speed - 1.0).clamp(0.0, 1.0);
            let shift = -p.if_damping * (self.omega_stab - omega_star) * gate;
            theta_star + shift.clamp(-IF_DAMPING_MAX_ANGLE, IF_DAMPING_MAX_ANGLE)
        } else {
            theta_star
        };

        // Compensator (docs/design.md §4 step 3): dθ_comp/dt = k·wrap(θ* − θ_est − θ_comp), on the
        // virtual angle itself: the stabilizer's shift averages to zero, and its noise
        // stays out of θ_comp.
        if self.mode == Mode::Compensate {
            let err = wrap(theta_star - theta_est - self.theta_comp);
            self.theta_comp = wrap(self.theta_comp + self.params.comp_gain * ts * err);
            self.comp_err = wrap(theta_star - theta_est - self.theta_comp);
        }

        // Control angle and current reference per mode (docs/design.md §4 steps 1–6).
        let p = &self.params;
        let (theta_ctrl, omega_base, iq_fixed) = match self.mode {
            Mode::Align => (theta_star, 0.0, Some(p.i_start * self.align_level(tau))),
            Mode::If | Mode::Compensate => (theta_if, omega_star, Some(p.i_start)),
            Mode::Terminal2 => (theta_est + self.theta_comp, self.omega_f, Some(self.terminal2_iq(omega_star, n_est))),
            _ => (theta_est + self.theta_comp, self.omega_f, None),
        };
        // e^{j·theta_ctrl}: from the PLL's e^{j·theta_est} rotated by theta_comp where the
        // control frame is theta_est + theta_comp (no sine or cosine of its own)
        let rot = match self.mode {
            Mode::Align | Mode::If | Mode::Compensate => Cplx::expj(theta_ctrl),
            _ => est_rot * self.comp_rot(),
        };
        let i_dq = park(i, rot);
        let v_dq = park(v, rot);

        // Align damping (docs/design.md §4.6): the EMF across the align vector, e_d = v_d − R i_d
        // (low-passed), is the turning rotor's; a d current −align_damping·e_d brakes it.
        // R is the standstill fit R̂ = ⟨v·i⟩/⟨|i|²⟩ running over the same low-pass (the
        // swing's EMF lies across the current and averages out), so that an error of R_est
        // does not feed the damping current back on itself; damping acts from half of
        // the first step's current to the resistance fit's window.
        let mut id_ref = 0.0;
        if self.mode == Mode::Align {
            let (a, p) = (self.derived.align_a, &self.params);
            let (i_s, v_s) = (park(i_raw, rot), park(v_raw, rot));
            self.align_vi += a * (v_s.re * i_s.re + v_s.im * i_s.im - self.align_vi);
            self.align_ii += a * (i_s.norm_sqr() - self.align_ii);
            // the damping acts from half of the first step's current, with at most that
            let i_half = 0.5 * p.align_first_current.min(1.0) * p.i_start;
            let r_hat = if self.align_ii >= i_half * i_half {
                (self.align_vi / self.align_ii).clamp(p.r_est / p.r_ident_ratio_max, p.r_est * p.r_ident_ratio_max)
            } else {
                p.r_est
            };
            let e_d = v_s.re - r_hat * i_s.re;
            self.align_e_d += a * (e_d - self.align_e_d);
            // (not over the resistance fit's window, whose samples must be v_c = R i_s)
            let fitting = p.identify_r && tau >= p.t_align - p.r_ident_window;
            if p.align_damping > 0.0 && self.align_ii >= i_half * i_half && !fitting {
                id_ref = (-p.align_damping * self.align_e_d).clamp(-i_half, i_half);
            }
        }

        let mut theta_comp_rate = 0.0;
        let iq_ref = match iq_fixed {
            Some(iq) => iq,
            None => {
                if self.mode == Mode::Terminal3 {
                    // the sampled voltage and current, averaged by the search's own windows
                    // (the estimator's carry its averaged model's offset from the switched
                    // inverter, about 0.4° in the angle found, and sensor gain errors bias
                    // its blend of model and samples)
                    let (v_po, i_po) =
                        if est_gains!(self).is_some() { (park(v_raw, rot), park(i_raw, rot)) } else { (v_dq, i_dq) };
                    theta_comp_rate = self.po_cycle(v_po, i_po);
                }
                self.speed_cycle(inp.speed_ref, n_est)
            }
        };
        let omega_ctrl = omega_base + theta_comp_rate;

        // Current loop in the control frame (docs/design.md §4): i_w* = i_s* + jω C_filter v_c.
        let p = &self.params;
        let gains = CurrentGains { kp: p.current_kp, ki: p.current_ki, integ_max: p.i_max, c_filter: p.c_filter, ts };
        let i_ref = Cplx::new(id_ref, iq_ref);
        let i_w = self.cur.update(i_ref, i_dq, v_dq, omega_ctrl, &gains);

        // DC-link reference (docs/design.md §4): i_dc_ref = |i_w*|/m_target, floor i_dc_min.
        self.i_dc_ref = (i_w.norm() / p.m_target).max(p.i_dc_min);
        // Computed for application one cycle later in either arrangement (module doc);
        // `computation_delay` only shifts the output below.
        let model = self.dc_model(true);

        // Modulation (docs/design.md §4): m = i_w*/i_dc with i_dc predicted at application, |m| ≤ 1,
        // rotated to the middle of the interval in which it is applied.
        // One sine and cosine for the three rotations along omega_ctrl: half a sample (the
        // prediction of i_dc) and the lead of `model.lead()` samples (1.5 = three halves with
        // the delay, else 0.5) of the modulation and the feed-forward.
        let half = Cplx::expj(0.5 * omega_ctrl * ts);
        let lead = if model.delay { half * half * half } else { half };
        let (i_hat, d_ff) = match est_gains!(self) {
            // the estimator's own prediction, and its DC-link disturbance as feed-forward
            Some(g) => (self.est.predict_i_dc(v * half, g, p.v_rect_est), self.est.disturbance_ahead(g)),
            None => (self.dc.predict_rot(i_dc, v, half, &model), 0.0),
        };
        let (m_dq, limited) = i_w.scale(1.0 / i_hat.max(I_DC_DIVISOR_MIN)).limit(1.0);
        self.cur.set_limited(limited);
        let m_ab = inv_park(m_dq, rot * lead);

        // DC-link PI with v_inv feed-forward and delay compensation (docs/design.md §7).
        let duty = self.dc.duty_rot(self.i_dc_ref, i_hat, m_ab, v, lead, d_ff, &model);
        if est_gains!(self).is_some() {
            self.est.set_command(Applied { m: m_ab, duty });
        }

        let (m_out, duty_out) = if p.computation_delay {
            let prev = (self.pending_m, self.pending_duty);
            self.pending_m = m_ab;
            self.pending_duty = duty;
            prev
        } else {
            (m_ab, duty)
        };
        let (m_a, m_b, m_c) = inv_clarke(m_out);
        self.out = ControllerOutputs {
            m_a,
            m_b,
            m_c,
            duty_dc: duty_out,
            theta_est: wrap(theta_est),
            speed_est: n_est,
            theta_ctrl: wrap(theta_ctrl),
            theta_virtual: wrap(theta_star),
            theta_comp: wrap(self.theta_comp),
            id_ctrl: i_dq.re,
            iq_ctrl: i_dq.im,
            iq_ref,
            i_dc_ref: self.i_dc_ref,
            r_identified: self.r_identified.unwrap_or(0.0),
            noise_i_measured: self.tuning.cal.sigma_i,
            noise_v_measured: self.tuning.cal.sigma_v,
            restarts: self.restarts,
            mode: self.mode,
            fault: self.fault,
        };

        // Loss of synchronism (docs/design.md §4 step 7).
        self.check_sync(tk, e_mag, n_est, omega_star, ev);
    }

    /// Mode transitions of the startup sequence, with their guards.
    fn sequence(&mut self, tk: f64, tau: f64, e_mag: f64, n_est: f64, ev: &mut Vec<ControllerEvent>) {
        let p = &self.params;
        let (t_align, t_compensate, t_terminal2, t_terminal3) =
            (p.t_align, p.t_compensate, p.t_terminal2, p.t_terminal3);
        let (transition, e_min, comp_tol, i_start, cos_min, po_timeout) =
            (p.transition, p.e_min_switch, p.comp_tol, p.i_start, p.cos_min, p.po_timeout);
        let emf_ok = e_mag >= e_min;
        let emf_msg = move || format!("estimated EMF {e_mag:.1} V below e_min_switch {e_min} V");
        let (t_first, ts) = (p.t_align_first, p.ts);
        match self.mode {
            Mode::Align if p.align_first_offset != 0.0 && tau >= t_first && tau < t_first + ts => {
                // Park check of the first step (docs/design.md §4.6): the vector turns onto
                // theta_align only once the rotor has come to rest at the first vector (a
                // heavy rotor with a large breakaway torque is still on its way); the
                // timeline waits with it, up to t_align_extend. Only the EMF across the
                // vector is seen (the running R̂ absorbs the part along the current), and
                // far from the vector that is a fraction of it: half the threshold.
                let (e_d, e_park, extend_max) =
                    (self.align_e_d.abs(), FIRST_PARK_FRACTION * p.align_park_emf, p.t_align_extend);
                if e_d >= e_park && self.align_held < extend_max {
                    self.t_start += ts;
                    self.align_held += ts;
                    let what = move || {
                        format!(
                            "rotor not parked at the first align vector: EMF {e_d:.2} V >= align_park_emf {e_park} V"
                        )
                    };
                    self.wait(tk, what, ev);
                } else if self.waiting {
                    self.waiting = false;
                    let (held, how) = (self.align_held, if e_d < e_park { "parked" } else { "still moving" });
                    let what = format!(
                        "rotor {how} at the first align vector after {held:.4} s: the vector turns onto theta_align, \
                         timeline moved by {held:.4} s"
                    );
                    ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what });
                }
            }
            Mode::Align if tau >= t_align => {
                // Park check (docs/design.md §4.6): the rotor is at rest when the EMF across the
                // align vector has died away; align is held up to t_align_extend for it.
                let (e_d, e_park, extend_max) = (self.align_e_d.abs(), p.align_park_emf, p.t_align_extend);
                let over = tau - t_align;
                let parked = e_d < e_park;
                if !parked && over < extend_max {
                    let what = move || {
                        format!("rotor not parked: EMF across the align vector {e_d:.2} V >= align_park_emf {e_park} V")
                    };
                    self.wait(tk, what, ev);
                } else {
                    let why = if !self.waiting {
                        "t_align elapsed: I-f ramp starts".to_string()
                    } else {
                        // the rest of the timeline moves with the extension
                        let shift = tk - self.t_start - t_align;
                        self.t_start += shift;
                        if parked {
                            format!("rotor parked {shift:.4} s after t_align: I-f ramp starts, timeline moved by it")
                        } else {
                            format!(
                                "rotor still moving after t_align_extend {extend_max} s (EMF {e_d:.2} V): I-f ramp \
                                 starts anyway, timeline moved by {shift:.4} s"
                            )
                        }
                    };
                    self.finish_identification(tk, ev);
                    self.change_mode(tk, Mode::If, why, ev);
                }
            }
            Mode::If => match transition {
                Transition::Smooth if tau >= t_compensate => {
                    self.theta_comp = 0.0;
                    self.change_mode(tk, Mode::Compensate, "t_compensate reached".into(), ev);
                }
                Transition::Direct if tau >= t_terminal2 => {
                    if emf_ok {
                        self.enter_closed_loop(n_est, i_start, Transition::Direct);
                        let why = "t_terminal2 reached: direct switch to sensorless (baseline)".into();
                        self.change_mode(tk, Mode::Sensorless, why, ev);
                    } else {
                        self.wait(tk, emf_msg, ev);
                    }
                }
                _ => {}
            },
            Mode::Compensate if tau >= t_terminal2 => {
                let converged = self.comp_err.abs() < comp_tol;
                if converged && emf_ok {
                    let why = format!(
                        "t_terminal2 reached, compensator converged (residual {:.3} deg, theta_comp {:.2} deg)",
                        self.comp_err.to_degrees(),
                        self.theta_comp.to_degrees()
                    );
                    self.change_mode(tk, Mode::Terminal2, why, ev);
                } else {
                    let residual = self.comp_err.abs().to_degrees();
                    let what = move || {
                        if converged {
                            emf_msg()
                        } else {
                            format!(
                                "compensator not converged (|residual| {residual:.3} deg >= comp_tol {:.3} deg)",
                                comp_tol.to_degrees()
                            )
                        }
                    };
                    self.wait(tk, what, ev);
                }
            }
            Mode::Terminal2 if tau >= t_terminal3 => {
                if emf_ok {
                    // bumpless: the speed PI's torque current is terminal 2's last iq*
                    let i_t = self.out.iq_ref * math::cos(self.theta_comp).max(cos_min);
                    self.enter_closed_loop(n_est, i_t, Transition::Smooth);
                    let why = "t_terminal3 reached: speed loop closed, P&O on theta_comp starts".into();
                    self.change_mode(tk, Mode::Terminal3, why, ev);
                } else {
                    self.wait(tk, emf_msg, ev);
                }
            }
            Mode::Terminal3 => {
                // Acceptance (docs/design.md §4.5): at the optimum u_d' ≈ ψ_f sin(θ_ctrl − θ_e)
                // vanishes; a search that ended where it does not (noise misled its climb)
                // starts again from there, in the direction u_d' gives.
                let g = self.po.slope_at_centre();
                let off = g.abs() > p.psi_f_est * math::sin(p.po_accept);
                let retry = off && self.po_retries < PO_RETRIES_MAX && !self.waiting;
                if self.po.phase() == PoPhase::Done && retry && tau < t_terminal3 + po_timeout {
                    let deg = (g / p.psi_f_est).clamp(-1.0, 1.0).asin().to_degrees();
                    let at = self.theta_comp;
                    let cfg = self.po_config();
                    self.po.start(at, -g, &cfg);
                    self.po_retries += 1;
                    let what = format!(
                        "P&O ended at theta_comp {:.2} deg where u_d' puts the angle {deg:.1} deg off (po_accept {:.1} \
                         deg): searching again from there",
                        at.to_degrees(),
                        self.params.po_accept.to_degrees()
                    );
                    ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what });
                } else if self.po.phase() == PoPhase::Done {
                    if self.theta_comp == self.po.target() {
                        // `waiting` is set here only by the timeout notice below.
                        let how = if self.waiting { "P&O stopped at po_timeout" } else { "P&O converged" };
                        let why = format!(
                            "{how} after {} observations, theta_comp {:.2} deg",
                            self.po.observations(),
                            self.theta_comp.to_degrees()
                        );
                        self.change_mode(tk, Mode::Sensorless, why, ev);
                    }
                } else if tau >= t_terminal3 + po_timeout {
                    self.po.finish_at_best();
                    let best = self.po.target().to_degrees();
                    let what = move || {
                        format!(
                            "P&O not converged within po_timeout {po_timeout} s; stopping at its best point {best:.2} deg"
                        )
                    };
                    self.wait(tk, what, ev);
                }
            }
            _ => {}
        }
    }

    /// Presets for closing the speed loop: the reference starts at the estimated speed
    /// and the integrator gives torque current `i_t` (bumpless).
    fn enter_closed_loop(&mut self, n_est: f64, i_t: f64, how: Transition) {
        let p = &self.params;
        self.n_ref = n_est;
        self.speed_pi.preset(i_t, 0.0, p.speed_kp, -p.iq_max, p.iq_max);
        match how {
            Transition::Direct => self.theta_comp = 0.0,
            Transition::Smooth => {
                let cfg = self.po_config();
                self.po.start(self.theta_comp, -self.theta_comp, &cfg);
                self.po_retries = 0;
            }
        }
    }

    /// Terminal 2's current (docs/design.md §4.4): `iq* = i_start + terminal2_speed_kp (n* − n̂)/cos θ_comp`,
    /// the fixed start current plus a proportional speed feedback toward the virtual speed,
    /// divided by `cos θ_comp` like the speed PI's torque current.
    fn terminal2_iq(&self, omega_star: f64, n_est: f64) -> f64 {
        let p = &self.params;
        if p.terminal2_speed_kp == 0.0 {
            return p.i_start;
        }
        let n_star = omega_star * self.derived.rpm_per_rad;
        let cos_comp = math::cos(self.theta_comp).max(p.cos_min);
        (p.i_start + p.terminal2_speed_kp * (n_star - n_est) / cos_comp).clamp(-p.iq_max, p.iq_max)
    }

    /// Speed PI (docs/design.md §4, §7): torque current from the speed error, divided by
    /// `cos(theta_comp)` because the control frame leads the rotor by `theta_comp`.
    fn speed_cycle(&mut self, speed_ref: f64, n_est: f64) -> f64 {
        let cos_comp = self.comp_rot().re;
        let p = &self.params;
        let target = speed_ref.clamp(p.speed_ref_min, p.speed_ref_max);
        let dn = p.speed_ref_rate * p.ts;
        self.n_ref += (target - self.n_ref).clamp(-dn, dn);
        let i_t = self.speed_pi.update(self.n_ref - n_est, p.speed_kp, p.speed_ki, p.ts, -p.iq_max, p.iq_max);
        (i_t / cos_comp.max(p.cos_min)).clamp(-p.iq_max, p.iq_max)
    }

    /// P&O cycle of terminal 3 (docs/design.md §4 step 5): observes
    /// `u_q' = (v_q − R_est i_q)/ω̂_e` in the control frame and slews `theta_comp` toward
    /// the search target. Returns the rate of `theta_comp` (rad/s).
    fn po_cycle(&mut self, v_dq: Cplx, i_dq: Cplx) -> f64 {
        let p = &self.params;
        let cfg = self.po_config();
        let at_target = self.theta_comp == self.po.target();
        if self.omega_f.abs() > 0.0 {
            // docs/design.md §4 step 5: u_q' = (v_q − R_est i_q)/ω̂_e in the control frame, less
            // the cross-coupling drop L_est i_d (zero in steady state, as i_d* = 0; it
            // removes the current loop's transients from the objective). Its slope
            // −∂u_q'/∂theta_comp is u_d' = (v_d − R_est i_d)/ω̂_e + L_est i_q ≈ ψ_f sin Δ,
            // independent of R when i_d = 0 (docs/design.md §7), used by the final probe.
            let inv_w = 1.0 / self.omega_f;
            let r = self.r_used();
            let u_q = (v_dq.im - r * i_dq.im) * inv_w - p.l_est * i_dq.re;
            let u_d = (v_dq.re - r * i_dq.re) * inv_w + p.l_est * i_dq.im;
            self.po.sample(u_q, u_d, at_target, &cfg);
        }
        let max_move = p.po_slew * p.ts;
        let target = self.po.target();
        let old = self.theta_comp;
        if (target - old).abs() <= max_move {
            self.theta_comp = target;
        } else {
            self.theta_comp = old + (target - old).clamp(-max_move, max_move);
        }
        (self.theta_comp - old) / p.ts
    }

    /// P&O tuning from the parameters.
    fn po_config(&self) -> PoConfig {
        let p = &self.params;
        PoConfig {
            step: p.po_step,
            step_min: p.po_step_min,
            step_max: p.po_step_max,
            grow: p.po_grow,
            shrink: p.po_shrink,
            tol: p.po_tol,
            probe_rounds: p.po_probe_rounds,
            guide: p.po_guide,
            settle: p.po_settle_cycles,
            cycles: p.po_cycles,
            // the probe's observations span whole periods of the 2ω ripple that unequal
            // sensor gains leave in the control frame (negative sequence): at least one,
            // π/(|ω̂_e| Ts) samples
            probe_cycles: p.po_cycles.max(ripple_period_samples(self.omega_f, p.ts)),
            // Second difference of u_q' ≈ ψ_f cos(Δ) at the optimum for probes ±δ.
            curvature: 2.0 * p.psi_f_est * (1.0 - math::cos(p.po_step_min)),
            // Slope of u_d' ≈ ψ_f sin Δ over the probes ±δ.
            slope: p.psi_f_est * math::sin(p.po_step_min) / p.po_step_min,
        }
    }

    /// DC-link model and gains from the parameters.
    fn dc_model(&self, delay: bool) -> DcLinkModel {
        let p = &self.params;
        DcLinkModel {
            v_rect: p.v_rect_est,
            l_dc: p.l_dc_est,
            r_dc: p.r_dc_est,
            kp: p.dc_kp,
            ki: p.dc_ki,
            ts: p.ts,
            delay,
        }
    }

    /// Loss-of-synchronism supervision: speed estimate against the command, EMF
    /// magnitude against `ψ_f_est·ω̂_e`, both only above `los_min_speed`.
    fn check_sync(&mut self, tk: f64, e_mag: f64, n_est: f64, omega_star: f64, ev: &mut Vec<ControllerEvent>) {
        let p = &self.params;
        let n_cmd = match self.mode {
            Mode::If | Mode::Compensate | Mode::Terminal2 => omega_star * self.derived.rpm_per_rad,
            Mode::Terminal3 | Mode::Sensorless => self.n_ref,
            _ => 0.0,
        };
        if n_cmd < p.los_min_speed {
            self.los_timer = 0.0;
            return;
        }
        let speed_err = n_est - n_cmd;
        let e_expected = p.psi_f_est * self.omega_f.abs();
        let ratio = if e_expected > 0.0 { e_mag / e_expected } else { f64::INFINITY };
        let speed_bad = speed_err.abs() > p.los_speed_error;
        let emf_bad = ratio < p.los_emf_ratio_min || ratio > p.los_emf_ratio_max;
        if speed_bad || emf_bad {
            self.los_timer += p.ts;
        } else {
            self.los_timer = 0.0;
        }
        if self.los_timer >= p.los_time {
            let detail = format!(
                "for {:.3} s: speed_est {n_est:.1} rpm vs command {n_cmd:.1} rpm (limit ±{} rpm), \
                 EMF ratio {ratio:.2} (allowed [{}, {}])",
                self.los_timer, p.los_speed_error, p.los_emf_ratio_min, p.los_emf_ratio_max
            );
            self.enter_fault(tk, FaultCode::LossOfSync, detail, ev);
            self.safe_step_outputs_only();
        }
    }

    // ---------------------------------------------------------------------------------
    // Mode bookkeeping and safe states
    // ---------------------------------------------------------------------------------

    /// Switches mode and logs why.
    fn change_mode(&mut self, tk: f64, to: Mode, reason: String, ev: &mut Vec<ControllerEvent>) {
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
    fn wait(&mut self, tk: f64, what: impl FnOnce() -> String, ev: &mut Vec<ControllerEvent>) {
        if !self.waiting {
            ev.push(ControllerEvent::GuardWaiting { time: tk, mode: self.mode, what: what() });
            self.waiting = true;
        }
    }

    /// Latches a fault; a loss of synchronism or an over-current with restarts left
    /// schedules an automatic restart `restart_delay` later (docs/design.md §4.7).
    fn enter_fault(&mut self, tk: f64, code: FaultCode, detail: String, ev: &mut Vec<ControllerEvent>) {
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
    fn fresh_start(&mut self, tk: f64, why: String, ev: &mut Vec<ControllerEvent>) {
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

    /// The align vector's angle at `tau` (docs/design.md §4.6): `theta_align + align_first_offset`
    /// until `t_align_first`, then turned onto `theta_align` over `t_align_slew`
    /// (`align_base` is `theta_align` turned on by the restarts).
    fn align_angle(&self, tau: f64) -> f64 {
        let p = &self.params;
        let base = self.align_base;
        if p.align_first_offset == 0.0 || tau >= p.t_align_first + p.t_align_slew {
            base
        } else if tau < p.t_align_first {
            base + p.align_first_offset
        } else {
            base + p.align_first_offset * (1.0 - (tau - p.t_align_first) / p.t_align_slew)
        }
    }

    /// The align current at `tau` as a fraction of `i_start` (docs/design.md §4.6): it ramps at
    /// `i_start / t_align_ramp` after the calibration, in two steps to
    /// `align_first_current` until the vector has turned onto `theta_align` (a rotor far
    /// from the vector swings less), then on to 1.
    fn align_level(&self, tau: f64) -> f64 {
        let p = &self.params;
        let rise = |from: f64| ((tau - from) / p.t_align_ramp).max(0.0);
        if p.align_first_offset == 0.0 {
            return rise(p.t_calibrate).min(1.0);
        }
        let turn_end = p.t_align_first + p.t_align_slew;
        let first = rise(p.t_calibrate).min(p.align_first_current);
        if tau < turn_end { first } else { (first + rise(turn_end)).min(1.0) }
    }

    /// End of the zero-current calibration (calibrate): take the offsets, and with
    /// `noise_tuning` choose the estimator and the sensorless bandwidths from the noise.
    /// A refused calibration keeps what the last accepted one set.
    fn finish_calibration(&mut self, tk: f64, ev: &mut Vec<ControllerEvent>) {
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
    fn r_used(&self) -> f64 {
        self.r_identified.unwrap_or(self.params.r_est)
    }

    /// End of align: take the standstill fit of `R` (rident) if it is usable, and say so.
    fn finish_identification(&mut self, tk: f64, ev: &mut Vec<ControllerEvent>) {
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
    fn safe_step(&mut self, i_dc: f64) {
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
    fn safe_step_outputs_only(&mut self) {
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

/// Samples in one period π/|ω_e| of the ripple at twice the electrical frequency, rounded
/// (0 at standstill or beyond `u32`).
fn ripple_period_samples(omega_e: f64, ts: f64) -> u32 {
    let n = (PI / (omega_e.abs() * ts)).round();
    if n.is_finite() && n < f64::from(u32::MAX) { n as u32 } else { 0 }
}

/// The first input that is not finite or outside its range, with its value.
fn first_invalid(inp: &ControllerInputs) -> Option<(&'static str, f64)> {
    [
        ("i_a", inp.i_a, MAX_CURRENT),
        ("i_b", inp.i_b, MAX_CURRENT),
        ("i_c", inp.i_c, MAX_CURRENT),
        ("v_a", inp.v_a, MAX_VOLTAGE),
        ("v_b", inp.v_b, MAX_VOLTAGE),
        ("v_c", inp.v_c, MAX_VOLTAGE),
        ("i_dc", inp.i_dc, MAX_CURRENT),
        ("speed_ref", inp.speed_ref, MAX_SPEED_REF),
    ]
    .into_iter()
    .find(|(_, v, limit)| !v.is_finite() || v.abs() > *limit)
    .map(|(n, v, _)| (n, v))
}

#[cfg(test)]
mod tests;
