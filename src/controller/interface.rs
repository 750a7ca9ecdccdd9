//! The controller's interface (docs/design.md §4): its operating [`Mode`] and [`FaultCode`],
//! the measurements it reads ([`ControllerInputs`]), the commands and diagnostics it writes
//! ([`ControllerOutputs`]) and the [`ControllerEvent`]s a step reports.
//!
//! Owns: these types, their integer codes, names and texts, and the finiteness checks of the
//! outputs. Must not touch: the control law and its state ([`Controller`](crate::Controller)),
//! the parameters, FMI (the FMU binding maps these types onto its variables).

use serde::{Deserialize, Serialize};
use std::fmt;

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
    /// range ([`MAX_CURRENT`](crate::MAX_CURRENT), [`MAX_VOLTAGE`](crate::MAX_VOLTAGE),
    /// [`MAX_SPEED_REF`](crate::MAX_SPEED_REF)).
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
    pub(super) fn zero_non_finite(&mut self) {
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
