//! Controller parameters (docs/design.md §4): the paper's timeline and the estimates of the
//! plant, plus every gain, limit and threshold of the controller, with their validation.
//!
//! Owns the parameter set and its checks only; the FMI binding exposes each field as an
//! FMU parameter of the same name. Angles are in rad, speeds in rpm (mechanical) where
//! the field says so, everything else SI.

use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_2, PI, TAU};
use std::fmt;

/// Startup transition of docs/design.md §4 (FMU integer parameter `transition`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Transition {
    /// 0: the paper's method — compensator, terminal 2, terminal 3 with P&O correction.
    Smooth = 0,
    /// 1: baseline — straight from terminal 1 to closed-loop sensorless control at
    /// `t_terminal2`, without compensator or correction.
    Direct = 1,
}

impl Transition {
    /// From the FMU integer value (0 or 1).
    pub fn from_i32(v: i32) -> Option<Transition> {
        match v {
            0 => Some(Transition::Smooth),
            1 => Some(Transition::Direct),
            _ => None,
        }
    }
}

/// A rejected parameter set: which FMU parameter and what to fix.
#[derive(Clone, Debug, PartialEq)]
pub struct ControllerError {
    /// FMU parameter name (= field name of [`ControllerParams`]).
    pub parameter: &'static str,
    /// What is wrong and what to fix.
    pub message: String,
}

impl fmt::Display for ControllerError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "parameter `{}`: {}", self.parameter, self.message)
    }
}

impl std::error::Error for ControllerError {}

/// The allowed range of one numeric parameter (inclusive), with its FMU name and unit.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ParamRange {
    /// FMU parameter name.
    pub name: &'static str,
    /// Smallest accepted value.
    pub min: f64,
    /// Largest accepted value.
    pub max: f64,
    /// Unit as in the FMU (`""` for dimensionless).
    pub unit: &'static str,
}

/// Number of numeric parameters (all but `transition`, `computation_delay`, `identify_r`
/// and `estimator`).
pub const NUMERIC_PARAMETERS: usize = 89;

/// The range of every numeric parameter, in FMU order: every value inside it is
/// workable on its own (finite results for inputs within their declared ranges); the
/// cross-checks of [`ControllerParams::validate`] come on top. The FMU declares the same
/// bounds as `min`/`max` (a test of the FMU binding checks they agree), so `fmi2SetReal`
/// refuses values outside at once.
pub const RANGES: [ParamRange; NUMERIC_PARAMETERS] = [
    ParamRange { name: "Ts", min: 1e-6, max: 1e-2, unit: "s" },
    ParamRange { name: "pole_pairs", min: 1.0, max: 100.0, unit: "" },
    ParamRange { name: "R_est", min: 0.0, max: 1e4, unit: "Ohm" },
    ParamRange { name: "L_est", min: 1e-6, max: 10.0, unit: "H" },
    ParamRange { name: "psi_f_est", min: 1e-3, max: 100.0, unit: "Wb" },
    ParamRange { name: "C_filter", min: 0.0, max: 0.1, unit: "F" },
    ParamRange { name: "v_rect_est", min: 1.0, max: 1e5, unit: "V" },
    ParamRange { name: "L_dc_est", min: 1e-6, max: 10.0, unit: "H" },
    ParamRange { name: "R_dc_est", min: 0.0, max: 1e3, unit: "Ohm" },
    ParamRange { name: "i_start", min: 1e-3, max: 1e4, unit: "A" },
    ParamRange { name: "t_align", min: 1e-6, max: 1e4, unit: "s" },
    ParamRange { name: "t_align_ramp", min: 1e-6, max: 1e4, unit: "s" },
    ParamRange { name: "theta_align", min: -TAU, max: TAU, unit: "rad" },
    ParamRange { name: "ramp_rate", min: 1e-3, max: 1e6, unit: "rpm/s" },
    ParamRange { name: "if_speed", min: 1.0, max: 1e5, unit: "rpm" },
    ParamRange { name: "t_compensate", min: 0.0, max: 1e6, unit: "s" },
    ParamRange { name: "t_terminal2", min: 0.0, max: 1e6, unit: "s" },
    ParamRange { name: "t_terminal3", min: 0.0, max: 1e6, unit: "s" },
    ParamRange { name: "observer_bandwidth", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "pll_bandwidth", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "pll_damping", min: 0.01, max: 100.0, unit: "" },
    ParamRange { name: "pll_e_floor", min: 1e-6, max: 1e5, unit: "V" },
    ParamRange { name: "speed_filter_bandwidth", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "current_kp", min: 0.0, max: 100.0, unit: "A/A" },
    ParamRange { name: "current_ki", min: 0.0, max: 1e6, unit: "1/s" },
    ParamRange { name: "dc_kp", min: 0.0, max: 1e4, unit: "V/A" },
    ParamRange { name: "dc_ki", min: 0.0, max: 1e8, unit: "V/(A.s)" },
    ParamRange { name: "m_target", min: 0.01, max: 1.0, unit: "" },
    ParamRange { name: "i_dc_min", min: 1e-3, max: 1e4, unit: "A" },
    ParamRange { name: "i_dc_ramp_down", min: 1e-3, max: 1e7, unit: "A/s" },
    ParamRange { name: "i_dc_off", min: 0.0, max: 1e4, unit: "A" },
    ParamRange { name: "speed_kp", min: 0.0, max: 1e3, unit: "A/rpm" },
    ParamRange { name: "speed_ki", min: 0.0, max: 1e5, unit: "A/(rpm.s)" },
    ParamRange { name: "iq_max", min: 1e-3, max: 1e4, unit: "A" },
    ParamRange { name: "cos_min", min: 0.01, max: 1.0, unit: "" },
    ParamRange { name: "speed_ref_min", min: 1e-3, max: 1e5, unit: "rpm" },
    ParamRange { name: "speed_ref_max", min: 1e-3, max: 1e5, unit: "rpm" },
    ParamRange { name: "speed_ref_rate", min: 1e-3, max: 1e7, unit: "rpm/s" },
    ParamRange { name: "comp_gain", min: 1e-3, max: 1e6, unit: "1/s" },
    ParamRange { name: "comp_tol", min: 1e-12, max: PI, unit: "rad" },
    ParamRange { name: "e_min_switch", min: 0.0, max: 1e5, unit: "V" },
    ParamRange { name: "po_step", min: 1e-6, max: PI, unit: "rad" },
    ParamRange { name: "po_step_min", min: 1e-6, max: PI, unit: "rad" },
    ParamRange { name: "po_step_max", min: 1e-6, max: PI, unit: "rad" },
    ParamRange { name: "po_grow", min: 1.0, max: 10.0, unit: "" },
    ParamRange { name: "po_shrink", min: 0.01, max: 0.99, unit: "" },
    ParamRange { name: "po_cycles", min: 1.0, max: 1e6, unit: "" },
    ParamRange { name: "po_settle_cycles", min: 0.0, max: 1e6, unit: "" },
    ParamRange { name: "po_slew", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "po_tol", min: 0.0, max: PI, unit: "rad" },
    ParamRange { name: "po_probe_rounds", min: 1.0, max: 1000.0, unit: "" },
    ParamRange { name: "po_timeout", min: 1e-3, max: 1e6, unit: "s" },
    ParamRange { name: "i_max", min: 1e-3, max: 1e5, unit: "A" },
    ParamRange { name: "los_speed_error", min: 1e-3, max: 1e5, unit: "rpm" },
    ParamRange { name: "los_emf_ratio_min", min: 0.0, max: 100.0, unit: "" },
    ParamRange { name: "los_emf_ratio_max", min: 1e-3, max: 1e3, unit: "" },
    ParamRange { name: "los_time", min: 1e-6, max: 1e6, unit: "s" },
    ParamRange { name: "los_min_speed", min: 0.0, max: 1e5, unit: "rpm" },
    ParamRange { name: "r_ident_window", min: 1e-4, max: 1e4, unit: "s" },
    ParamRange { name: "r_ident_ratio_max", min: 1.0, max: 1e3, unit: "" },
    ParamRange { name: "est_sigma_i", min: 1e-6, max: 1e3, unit: "A" },
    ParamRange { name: "est_sigma_v", min: 1e-6, max: 1e4, unit: "V" },
    ParamRange { name: "est_q_iw", min: 1e-9, max: 1e3, unit: "A" },
    ParamRange { name: "est_q_e", min: 1e-9, max: 1e4, unit: "V" },
    ParamRange { name: "est_q_dc", min: 1e-9, max: 1e4, unit: "V" },
    ParamRange { name: "f_grid_est", min: 1.0, max: 1e4, unit: "Hz" },
    ParamRange { name: "pll_bandwidth_sensorless", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "speed_filter_bandwidth_sensorless", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "align_first_offset", min: -PI, max: PI, unit: "rad" },
    ParamRange { name: "t_align_first", min: 0.0, max: 1e4, unit: "s" },
    ParamRange { name: "t_align_slew", min: 0.0, max: 1e4, unit: "s" },
    ParamRange { name: "align_first_current", min: 0.01, max: 1.0, unit: "" },
    ParamRange { name: "align_damping", min: 0.0, max: 100.0, unit: "A/V" },
    ParamRange { name: "align_damping_bandwidth", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "align_park_emf", min: 0.0, max: 1e5, unit: "V" },
    ParamRange { name: "t_align_extend", min: 0.0, max: 1e4, unit: "s" },
    ParamRange { name: "if_damping", min: 0.0, max: 10.0, unit: "s" },
    ParamRange { name: "if_damping_speed", min: 1e-3, max: 1e5, unit: "rpm" },
    ParamRange { name: "if_damping_bandwidth", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "terminal2_speed_kp", min: 0.0, max: 1e3, unit: "A/rpm" },
    ParamRange { name: "po_accept", min: 1e-6, max: FRAC_PI_2, unit: "rad" },
    ParamRange { name: "po_guide", min: 0.0, max: FRAC_PI_2, unit: "rad" },
    ParamRange { name: "restart_attempts", min: 0.0, max: 100.0, unit: "" },
    ParamRange { name: "restart_delay", min: 0.0, max: 1e4, unit: "s" },
    ParamRange { name: "t_calibrate", min: 0.0, max: 1e4, unit: "s" },
    ParamRange { name: "noise_threshold_i", min: 0.0, max: 1e3, unit: "A" },
    ParamRange { name: "noise_threshold_v", min: 0.0, max: 1e4, unit: "V" },
    ParamRange { name: "pll_bandwidth_noisy", min: 1e-3, max: 1e6, unit: "rad/s" },
    ParamRange { name: "speed_filter_bandwidth_noisy", min: 1e-3, max: 1e6, unit: "rad/s" },
];

/// All parameters of the controller. Field name = FMU parameter name.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerParams {
    // --- Sampling and plant estimates -------------------------------------------------
    /// Control period `Ts` (s) (FMU name `Ts`).
    pub ts: f64,
    /// Motor pole pairs `P` (–).
    pub pole_pairs: u32,
    /// Lumped resistance `R_est = R_s + R_c` (Ω) of motor and cable.
    pub r_est: f64,
    /// Lumped inductance `L_est = L_s + L_c` (H) of motor and cable.
    pub l_est: f64,
    /// PM flux linkage estimate `ψ_f` (Wb).
    pub psi_f_est: f64,
    /// Output filter capacitance (Y-equivalent per phase) `C_filter` (F).
    pub c_filter: f64,
    /// Rectifier voltage estimate `v_rect = 1.35 V_grid` (V) (DC-link feed-forward).
    pub v_rect_est: f64,
    /// DC-link inductance estimate `L_dc` (H) (delay compensation).
    pub l_dc_est: f64,
    /// DC-link resistance estimate `R_dc` (Ω) (feed-forward).
    pub r_dc_est: f64,

    // --- Startup timeline (docs/design.md §4; times from the rising edge of `enable`) ---------
    /// Start current: align current and I-f q-axis current `i_start` (A).
    pub i_start: f64,
    /// End of the align stage `t_align` (s).
    pub t_align: f64,
    /// Duration of the align current ramp from 0 to `i_start` (s) (≤ `t_align`).
    pub t_align_ramp: f64,
    /// Electrical angle of the align current vector `θ_align` (rad); the virtual frame
    /// starts at `θ_align − π/2` (90° behind the parked rotor).
    pub theta_align: f64,
    /// I-f speed ramp rate (rpm/s).
    pub ramp_rate: f64,
    /// I-f final speed (rpm).
    pub if_speed: f64,
    /// Start of the compensator (still terminal 1) `t_compensate` (s).
    pub t_compensate: f64,
    /// Switch to terminal 2 `t_terminal2` (s) (baseline: to closed-loop sensorless).
    pub t_terminal2: f64,
    /// Switch to terminal 3 `t_terminal3` (s).
    pub t_terminal3: f64,
    /// Startup transition: 0 smooth (the method), 1 direct (baseline).
    pub transition: Transition,
    /// One-cycle computation delay: true = the outputs computed at sample k are applied
    /// from sample k+1 (as on the DSP); false for masters that already add a delay.
    pub computation_delay: bool,

    // --- Estimators --------------------------------------------------------------------
    /// Back-EMF observer bandwidth: corner of its synchronous-frame low-pass (rad/s).
    pub observer_bandwidth: f64,
    /// PLL natural frequency `ω_n` (rad/s).
    pub pll_bandwidth: f64,
    /// PLL damping ratio `ζ` (–).
    pub pll_damping: f64,
    /// EMF magnitude below which the PLL phase-detector gain is reduced in proportion (V).
    pub pll_e_floor: f64,
    /// Corner of the low-pass on the PLL speed giving `speed_est` (rad/s).
    pub speed_filter_bandwidth: f64,

    // --- Current loop and DC link --------------------------------------------------------
    /// Current-loop proportional gain (control frame) (A/A).
    pub current_kp: f64,
    /// Current-loop integral gain (control frame) (1/s).
    pub current_ki: f64,
    /// DC-link PI proportional gain (V/A).
    pub dc_kp: f64,
    /// DC-link PI integral gain (V/(A·s)).
    pub dc_ki: f64,
    /// Target modulation depth: `i_dc_ref = |i_w*|/m_target` (–), in (0, 1].
    pub m_target: f64,
    /// Floor of the DC-link current reference `i_dc_min` (A).
    pub i_dc_min: f64,
    /// Ramp-down rate of the DC-link current reference on stop and fault (A/s).
    pub i_dc_ramp_down: f64,
    /// DC-link current below which the stopped drive sets `duty_dc = 0` (A).
    pub i_dc_off: f64,

    // --- Speed loop ----------------------------------------------------------------------
    /// Speed PI proportional gain (A/rpm) (torque-current per rpm of error).
    pub speed_kp: f64,
    /// Speed PI integral gain (A/(rpm·s)).
    pub speed_ki: f64,
    /// Limit of the torque current and of `iq_ref` (A).
    pub iq_max: f64,
    /// Floor of `cos(theta_comp)` in the torque-command division `iq* = i_T*/cos(theta_comp)` (–).
    pub cos_min: f64,
    /// Lowest accepted speed reference (rpm) (sensorless needs EMF; stop with `enable`).
    pub speed_ref_min: f64,
    /// Highest accepted speed reference (rpm).
    pub speed_ref_max: f64,
    /// Rate limit of the speed reference in closed loop (rpm/s).
    pub speed_ref_rate: f64,

    // --- Compensator and terminal guards ------------------------------------------------
    /// Compensator integral gain: `dθ_comp/dt = k·wrap(θ* − θ_est − θ_comp)` (1/s).
    pub comp_gain: f64,
    /// Compensator converged when `|θ* − θ_est − θ_comp|` is below this (rad)
    /// (terminal-2 guard).
    pub comp_tol: f64,
    /// Least estimated EMF magnitude for a terminal switch (V) (guard).
    pub e_min_switch: f64,

    // --- Perturb and observe (terminal 3) -----------------------------------------------
    /// First P&O step on `theta_comp` (rad).
    pub po_step: f64,
    /// Smallest P&O step and probe half-width (rad).
    pub po_step_min: f64,
    /// Largest P&O step (rad).
    pub po_step_max: f64,
    /// Step growth factor while `u_q'` improves (before the first reversal) (–), > 1.
    pub po_grow: f64,
    /// Step factor on a reversal (–), in (0, 1).
    pub po_shrink: f64,
    /// Samples averaged per P&O observation of `u_q'` (–).
    pub po_cycles: u32,
    /// Samples waited after each move before averaging (speed loop settling) (–).
    pub po_settle_cycles: u32,
    /// Slew rate of `theta_comp` toward the P&O target (rad/s).
    pub po_slew: f64,
    /// Probe converged when the parabola vertex moves less than this (rad).
    pub po_tol: f64,
    /// Largest number of symmetric probe rounds (–).
    pub po_probe_rounds: u32,
    /// Time after `t_terminal3` after which the P&O stops at its best point (s).
    pub po_timeout: f64,

    // --- Protection ------------------------------------------------------------------------
    /// Over-current threshold on every measured phase current and on `i_dc` (A).
    pub i_max: f64,
    /// Loss of synchronism: largest |speed_est − commanded speed| (rpm).
    pub los_speed_error: f64,
    /// Loss of synchronism: least `|ê|/(ψ_f_est·|ω̂_e|)` (–).
    pub los_emf_ratio_min: f64,
    /// Loss of synchronism: largest `|ê|/(ψ_f_est·|ω̂_e|)` (–).
    pub los_emf_ratio_max: f64,
    /// Loss of synchronism: how long a violation must last (s).
    pub los_time: f64,
    /// Loss-of-synchronism checks run only above this commanded speed (rpm).
    pub los_min_speed: f64,

    // --- Resistance identification (`rident`) -------------------------------------------
    /// Identify `R = R_s + R_c` at standstill during align and use it instead of `R_est`.
    pub identify_r: bool,
    /// The last part of the align stage over which `R` is fitted (s).
    pub r_ident_window: f64,
    /// An identified `R` is used only within [`R_est / r_ident_ratio_max`,
    /// `R_est · r_ident_ratio_max`] (–).
    pub r_ident_ratio_max: f64,

    // --- Measurement estimator (`estimator`) ---------------------------------------------
    /// Put the Kalman filter of the surface quantities in front of the control law.
    pub estimator: bool,
    /// Noise (standard deviation) of each current sensor, phase and DC link (A).
    pub est_sigma_i: f64,
    /// Noise (standard deviation) of each voltage sensor (V).
    pub est_sigma_v: f64,
    /// Model error of the inverter current per sample (A).
    pub est_q_iw: f64,
    /// Change of the back-EMF per sample beyond its rotation (V).
    pub est_q_e: f64,
    /// Change of the DC-link voltage disturbance per sample (V).
    pub est_q_dc: f64,
    /// Grid frequency, for the rectifier ripple's harmonics (Hz).
    pub f_grid_est: f64,

    // --- Tracking once sensorless -----------------------------------------------------------
    /// PLL natural frequency in mode `Sensorless` (rad/s); `pll_bandwidth` before.
    pub pll_bandwidth_sensorless: f64,
    /// Speed-filter corner in mode `Sensorless` (rad/s); `speed_filter_bandwidth` before.
    pub speed_filter_bandwidth_sensorless: f64,

    // --- Robust startup: alignment, I-f stabilizer, restart, calibration ------------------
    /// Two-step alignment: angle of the first align vector from `theta_align` (rad); 0 aligns in one step (the paper).
    pub align_first_offset: f64,
    /// End of the first align vector (s, from enable); then the vector turns to `theta_align`.
    pub t_align_first: f64,
    /// Time over which the align vector turns from the first angle to `theta_align` (s).
    pub t_align_slew: f64,
    /// Two-step alignment: the align current until the vector has turned, as a fraction of
    /// `i_start` (–); then it ramps on to `i_start`.
    pub align_first_current: f64,
    /// Active damping of the rotor's swing in align: d current per volt of EMF across the align vector (A/V).
    pub align_damping: f64,
    /// Low-pass corner of the EMF across the align vector (damping and park check) (rad/s).
    pub align_damping_bandwidth: f64,
    /// Park check: the rotor is parked when the filtered EMF across the align vector is below this (V).
    pub align_park_emf: f64,
    /// Longest extension of align while the rotor is not parked (s); the rest of the timeline moves with it.
    pub t_align_extend: f64,
    /// I-f stabilizer: the virtual angle is moved by -if_damping (w_est - w*) (s); 0 is the paper's plain I-f.
    pub if_damping: f64,
    /// Commanded I-f speed from which the stabilizer acts fully; it fades in from half of it (rpm).
    pub if_damping_speed: f64,
    /// Low-pass corner of the PLL speed the I-f stabilizer uses (rad/s).
    pub if_damping_bandwidth: f64,
    /// Terminal 2's speed feedback: `iq* = i_start + terminal2_speed_kp (n* − n̂)/cos θ_comp`
    /// (A/rpm); 0 is the paper's fixed `iq* = i_start`.
    pub terminal2_speed_kp: f64,
    /// Terminal 3 accepts its search's end only where `|u_d'| ≤ ψ_f_est sin(po_accept)`;
    /// elsewhere it searches again from there (rad).
    pub po_accept: f64,
    /// Terminal 3's climb follows the slope `u_d'` while it says the angle is more than
    /// this far off (rad); 0 is the paper's plain climb on `u_q'`.
    pub po_guide: f64,
    /// Automatic restarts after a startup fault (loss of synchronism or over-current) before the fault stays latched.
    pub restart_attempts: u32,
    /// Time in the safe state before an automatic restart (s).
    pub restart_delay: f64,
    /// Zero-current calibration at the start of align: sensor offsets and noise (s); 0: none.
    pub t_calibrate: f64,
    /// Noise tuning: a current-sensor noise above this turns the estimator on (A).
    pub noise_threshold_i: f64,
    /// Noise tuning: a voltage-sensor noise above this turns the estimator on (V).
    pub noise_threshold_v: f64,
    /// Noise tuning: PLL natural frequency once sensorless with noisy sensors (rad/s).
    pub pll_bandwidth_noisy: f64,
    /// Noise tuning: speed-filter corner once sensorless with noisy sensors (rad/s).
    pub speed_filter_bandwidth_noisy: f64,
    /// Measure the sensors' noise in the zero-current calibration and choose `estimator`,
    /// `est_sigma_i`, `est_sigma_v` and the sensorless bandwidths from it (they are then
    /// ignored); false uses them as set.
    pub noise_tuning: bool,
}

impl Default for ControllerParams {
    fn default() -> ControllerParams {
        ControllerParams {
            ts: 1e-4,
            pole_pairs: 6,
            r_est: 13.92,
            l_est: 14.26e-3,
            psi_f_est: 0.7,
            c_filter: 50e-6,
            v_rect_est: 648.0,
            l_dc_est: 10e-3,
            r_dc_est: 0.1,
            i_start: 7.0,
            t_align: 0.5,
            t_align_ramp: 0.2,
            theta_align: 0.0,
            ramp_rate: 200.0,
            if_speed: 300.0,
            t_compensate: 2.5,
            t_terminal2: 3.0,
            t_terminal3: 3.5,
            transition: Transition::Smooth,
            computation_delay: true,
            observer_bandwidth: 1000.0,
            pll_bandwidth: 100.0,
            pll_damping: 1.0,
            pll_e_floor: 5.0,
            speed_filter_bandwidth: 100.0,
            current_kp: 0.0,
            current_ki: 100.0,
            dc_kp: 20.0,
            dc_ki: 2000.0,
            m_target: 0.85,
            i_dc_min: 1.0,
            i_dc_ramp_down: 100.0,
            i_dc_off: 0.05,
            speed_kp: 0.08,
            speed_ki: 1.0,
            iq_max: 10.0,
            cos_min: 0.05,
            speed_ref_min: 100.0,
            speed_ref_max: 900.0,
            speed_ref_rate: 200.0,
            comp_gain: 20.0,
            comp_tol: 1f64.to_radians(),
            e_min_switch: 20.0,
            po_step: 4f64.to_radians(),
            po_step_min: 1f64.to_radians(),
            po_step_max: 24f64.to_radians(),
            po_grow: 2.0,
            po_shrink: 0.5,
            po_cycles: 50,
            po_settle_cycles: 50,
            po_slew: 20.0,
            po_tol: 0.2f64.to_radians(),
            po_probe_rounds: 8,
            po_timeout: 1.0,
            i_max: 15.0,
            los_speed_error: 150.0,
            los_emf_ratio_min: 0.5,
            los_emf_ratio_max: 2.0,
            los_time: 0.2,
            los_min_speed: 100.0,
            identify_r: true,
            r_ident_window: 0.1,
            r_ident_ratio_max: 3.0,
            estimator: false,
            est_sigma_i: 0.25,
            est_sigma_v: 5.0,
            est_q_iw: 0.03,
            est_q_e: 0.002,
            est_q_dc: 0.003,
            f_grid_est: 60.0,
            pll_bandwidth_sensorless: 100.0,
            speed_filter_bandwidth_sensorless: 100.0,
            align_first_offset: FRAC_PI_2,
            t_align_first: 0.15,
            t_align_slew: 0.15,
            align_first_current: 0.5,
            align_damping: 0.3,
            align_damping_bandwidth: 200.0,
            align_park_emf: 3.0,
            t_align_extend: 0.5,
            if_damping: 0.03,
            if_damping_speed: 150.0,
            if_damping_bandwidth: 1000.0,
            terminal2_speed_kp: 0.03,
            po_accept: 5f64.to_radians(),
            po_guide: 10f64.to_radians(),
            restart_attempts: 3,
            restart_delay: 1.0,
            t_calibrate: 0.02,
            noise_threshold_i: 0.05,
            noise_threshold_v: 1.0,
            pll_bandwidth_noisy: 15.0,
            speed_filter_bandwidth_noisy: 30.0,
            noise_tuning: true,
        }
    }
}

/// Checks `v` is finite and `> 0`.
fn positive(name: &'static str, v: f64, what: &str) -> Result<(), ControllerError> {
    if v.is_finite() && v > 0.0 {
        Ok(())
    } else {
        Err(ControllerError { parameter: name, message: format!("{what} must be a finite number > 0; got {v}") })
    }
}

/// Checks `v` is finite and `≥ 0`.
fn non_negative(name: &'static str, v: f64, what: &str) -> Result<(), ControllerError> {
    if v.is_finite() && v >= 0.0 {
        Ok(())
    } else {
        Err(ControllerError { parameter: name, message: format!("{what} must be a finite number ≥ 0; got {v}") })
    }
}

/// A number for an error message: plain digits for ordinary magnitudes, else scientific
/// (`5e-324`, not 324 digits).
fn num(v: f64) -> String {
    if v == 0.0 || !v.is_finite() || (1e-5..1e16).contains(&v.abs()) { format!("{v}") } else { format!("{v:e}") }
}

/// Builds an error for `name`.
fn bad(name: &'static str, message: String) -> Result<(), ControllerError> {
    Err(ControllerError { parameter: name, message })
}

/// The parameters a user may retune during a run (the FMU declares them
/// `variability="tunable"`; [`crate::Controller::retune`] takes them from the next sample):
/// the loop gains and bandwidths, the current and speed limits, and the P&O step limits.
/// Everything else fixes the timeline, the models or the derived estimator, and stays.
pub const TUNABLE: [&str; 22] = [
    "observer_bandwidth",
    "pll_bandwidth",
    "pll_damping",
    "pll_bandwidth_sensorless",
    "speed_filter_bandwidth",
    "speed_filter_bandwidth_sensorless",
    "pll_bandwidth_noisy",
    "speed_filter_bandwidth_noisy",
    "current_kp",
    "current_ki",
    "dc_kp",
    "dc_ki",
    "speed_kp",
    "speed_ki",
    "iq_max",
    "i_max",
    "speed_ref_min",
    "speed_ref_max",
    "speed_ref_rate",
    "po_step",
    "po_step_min",
    "po_step_max",
];

impl ControllerParams {
    /// Checks `new` as a retuning of `self` during a run: it must be valid as a whole
    /// ([`ControllerParams::validate`]: ranges and cross-checks) and differ only in the
    /// [`TUNABLE`] parameters.
    pub fn check_retune(&self, new: &ControllerParams) -> Result<(), ControllerError> {
        new.validate()?;
        for ((name, a), (_, b)) in self.numeric().into_iter().zip(new.numeric()) {
            if a.to_bits() != b.to_bits() && !TUNABLE.contains(&name) {
                return bad(
                    name,
                    format!("is fixed during a run (it was {}, asked {}); set it before the start", num(a), num(b)),
                );
            }
        }
        for (name, differs) in [
            ("transition", self.transition != new.transition),
            ("computation_delay", self.computation_delay != new.computation_delay),
            ("identify_r", self.identify_r != new.identify_r),
            ("estimator", self.estimator != new.estimator),
            ("noise_tuning", self.noise_tuning != new.noise_tuning),
        ] {
            if differs {
                return bad(name, "is fixed during a run; set it before the start".into());
            }
        }
        Ok(())
    }

    /// Every numeric parameter with its FMU name, in the order of [`RANGES`].
    pub fn numeric(&self) -> [(&'static str, f64); NUMERIC_PARAMETERS] {
        [
            ("Ts", self.ts),
            ("pole_pairs", f64::from(self.pole_pairs)),
            ("R_est", self.r_est),
            ("L_est", self.l_est),
            ("psi_f_est", self.psi_f_est),
            ("C_filter", self.c_filter),
            ("v_rect_est", self.v_rect_est),
            ("L_dc_est", self.l_dc_est),
            ("R_dc_est", self.r_dc_est),
            ("i_start", self.i_start),
            ("t_align", self.t_align),
            ("t_align_ramp", self.t_align_ramp),
            ("theta_align", self.theta_align),
            ("ramp_rate", self.ramp_rate),
            ("if_speed", self.if_speed),
            ("t_compensate", self.t_compensate),
            ("t_terminal2", self.t_terminal2),
            ("t_terminal3", self.t_terminal3),
            ("observer_bandwidth", self.observer_bandwidth),
            ("pll_bandwidth", self.pll_bandwidth),
            ("pll_damping", self.pll_damping),
            ("pll_e_floor", self.pll_e_floor),
            ("speed_filter_bandwidth", self.speed_filter_bandwidth),
            ("current_kp", self.current_kp),
            ("current_ki", self.current_ki),
            ("dc_kp", self.dc_kp),
            ("dc_ki", self.dc_ki),
            ("m_target", self.m_target),
            ("i_dc_min", self.i_dc_min),
            ("i_dc_ramp_down", self.i_dc_ramp_down),
            ("i_dc_off", self.i_dc_off),
            ("speed_kp", self.speed_kp),
            ("speed_ki", self.speed_ki),
            ("iq_max", self.iq_max),
            ("cos_min", self.cos_min),
            ("speed_ref_min", self.speed_ref_min),
            ("speed_ref_max", self.speed_ref_max),
            ("speed_ref_rate", self.speed_ref_rate),
            ("comp_gain", self.comp_gain),
            ("comp_tol", self.comp_tol),
            ("e_min_switch", self.e_min_switch),
            ("po_step", self.po_step),
            ("po_step_min", self.po_step_min),
            ("po_step_max", self.po_step_max),
            ("po_grow", self.po_grow),
            ("po_shrink", self.po_shrink),
            ("po_cycles", f64::from(self.po_cycles)),
            ("po_settle_cycles", f64::from(self.po_settle_cycles)),
            ("po_slew", self.po_slew),
            ("po_tol", self.po_tol),
            ("po_probe_rounds", f64::from(self.po_probe_rounds)),
            ("po_timeout", self.po_timeout),
            ("i_max", self.i_max),
            ("los_speed_error", self.los_speed_error),
            ("los_emf_ratio_min", self.los_emf_ratio_min),
            ("los_emf_ratio_max", self.los_emf_ratio_max),
            ("los_time", self.los_time),
            ("los_min_speed", self.los_min_speed),
            ("r_ident_window", self.r_ident_window),
            ("r_ident_ratio_max", self.r_ident_ratio_max),
            ("est_sigma_i", self.est_sigma_i),
            ("est_sigma_v", self.est_sigma_v),
            ("est_q_iw", self.est_q_iw),
            ("est_q_e", self.est_q_e),
            ("est_q_dc", self.est_q_dc),
            ("f_grid_est", self.f_grid_est),
            ("pll_bandwidth_sensorless", self.pll_bandwidth_sensorless),
            ("speed_filter_bandwidth_sensorless", self.speed_filter_bandwidth_sensorless),
            ("align_first_offset", self.align_first_offset),
            ("t_align_first", self.t_align_first),
            ("t_align_slew", self.t_align_slew),
            ("align_first_current", self.align_first_current),
            ("align_damping", self.align_damping),
            ("align_damping_bandwidth", self.align_damping_bandwidth),
            ("align_park_emf", self.align_park_emf),
            ("t_align_extend", self.t_align_extend),
            ("if_damping", self.if_damping),
            ("if_damping_speed", self.if_damping_speed),
            ("if_damping_bandwidth", self.if_damping_bandwidth),
            ("terminal2_speed_kp", self.terminal2_speed_kp),
            ("po_accept", self.po_accept),
            ("po_guide", self.po_guide),
            ("restart_attempts", f64::from(self.restart_attempts)),
            ("restart_delay", self.restart_delay),
            ("t_calibrate", self.t_calibrate),
            ("noise_threshold_i", self.noise_threshold_i),
            ("noise_threshold_v", self.noise_threshold_v),
            ("pll_bandwidth_noisy", self.pll_bandwidth_noisy),
            ("speed_filter_bandwidth_noisy", self.speed_filter_bandwidth_noisy),
        ]
    }

    /// Checks every parameter: first each against its range ([`RANGES`]), then the
    /// cross-checks between them. The error names the FMU parameter and says what to fix.
    pub fn validate(&self) -> Result<(), ControllerError> {
        let p = self;
        for ((name, v), r) in p.numeric().into_iter().zip(RANGES) {
            debug_assert_eq!(name, r.name);
            if !(v.is_finite() && v >= r.min && v <= r.max) {
                let unit = if r.unit.is_empty() { String::new() } else { format!(" {}", r.unit) };
                return bad(r.name, format!("must be in [{}, {}]{unit}; got {}", num(r.min), num(r.max), num(v)));
            }
        }
        positive("Ts", p.ts, "the control period (s)")?;
        if p.pole_pairs == 0 {
            return bad("pole_pairs", "the number of pole pairs must be ≥ 1; got 0".into());
        }
        non_negative("R_est", p.r_est, "the lumped resistance R_s + R_c (Ω)")?;
        positive("L_est", p.l_est, "the lumped inductance L_s + L_c (H)")?;
        positive("psi_f_est", p.psi_f_est, "the PM flux estimate (Wb)")?;
        non_negative("C_filter", p.c_filter, "the filter capacitance (F)")?;
        positive("v_rect_est", p.v_rect_est, "the rectifier voltage estimate (V)")?;
        positive("L_dc_est", p.l_dc_est, "the DC-link inductance estimate (H)")?;
        non_negative("R_dc_est", p.r_dc_est, "the DC-link resistance estimate (Ω)")?;
        positive("i_start", p.i_start, "the start current (A)")?;
        if p.i_start >= p.i_max {
            return bad(
                "i_start",
                format!(
                    "the start current ({} A) must be below the over-current threshold i_max ({} A)",
                    p.i_start, p.i_max
                ),
            );
        }
        positive("t_align", p.t_align, "the align time (s)")?;
        positive("t_align_ramp", p.t_align_ramp, "the align current ramp time (s)")?;
        // Align (docs/design.md §4.6): calibration, current ramp and the turn of the two-step vector
        // end before the resistance fit's window.
        // (a tolerance of 1e-9 t_align for sums of decimal times)
        let slack = 1e-9 * p.t_align;
        let ramp_end = p.t_calibrate + p.t_align_ramp;
        if ramp_end > p.t_align + slack {
            return bad(
                "t_align_ramp",
                format!("t_calibrate + t_align_ramp must not exceed t_align ({} s); got {ramp_end} s", p.t_align),
            );
        }
        let two_step = p.align_first_offset != 0.0;
        let turn_end = if two_step { p.t_align_first + p.t_align_slew } else { 0.0 };
        if turn_end > p.t_align + slack {
            return bad(
                "t_align_slew",
                format!("t_align_first + t_align_slew must not exceed t_align ({} s); got {turn_end} s", p.t_align),
            );
        }
        // the current reaches i_start at the end of its (second) ramp
        let steady_from = if two_step {
            let f = p.align_first_current;
            (p.t_calibrate + f * p.t_align_ramp).max(turn_end) + (1.0 - f) * p.t_align_ramp
        } else {
            ramp_end
        };
        if p.identify_r && p.r_ident_window > p.t_align - steady_from + slack {
            return bad(
                "r_ident_window",
                format!(
                    "must fit in the constant-current part of align, from the end of the current ramp and of the \
                     two-step turn ({steady_from} s) to t_align ({} s); got {} s (or set identify_r = false)",
                    p.t_align, p.r_ident_window
                ),
            );
        }
        if !p.theta_align.is_finite() {
            return bad("theta_align", format!("must be a finite angle (rad); got {}", p.theta_align));
        }
        positive("ramp_rate", p.ramp_rate, "the I-f ramp rate (rpm/s)")?;
        positive("if_speed", p.if_speed, "the I-f speed (rpm)")?;
        non_negative("t_compensate", p.t_compensate, "the compensator start time (s)")?;
        non_negative("t_terminal2", p.t_terminal2, "the terminal-2 time (s)")?;
        non_negative("t_terminal3", p.t_terminal3, "the terminal-3 time (s)")?;
        let t_ramp_end = p.t_align + p.if_speed / p.ramp_rate;
        if p.transition == Transition::Smooth && p.t_compensate < t_ramp_end {
            return bad(
                "t_compensate",
                format!(
                    "must not come before the end of the I-f ramp (t_align + if_speed/ramp_rate = {t_ramp_end} s); got {} s",
                    p.t_compensate
                ),
            );
        }
        if p.t_terminal2 < p.t_compensate.max(t_ramp_end) && p.transition == Transition::Smooth {
            return bad(
                "t_terminal2",
                format!("must not come before t_compensate ({} s); got {} s", p.t_compensate, p.t_terminal2),
            );
        }
        if p.t_terminal2 < t_ramp_end {
            return bad(
                "t_terminal2",
                format!("must not come before the end of the I-f ramp ({t_ramp_end} s); got {} s", p.t_terminal2),
            );
        }
        if p.t_terminal3 < p.t_terminal2 {
            return bad(
                "t_terminal3",
                format!("must not come before t_terminal2 ({} s); got {} s", p.t_terminal2, p.t_terminal3),
            );
        }
        let nyquist = std::f64::consts::PI / p.ts;
        for (name, v, what) in [
            ("observer_bandwidth", p.observer_bandwidth, "the observer bandwidth (rad/s)"),
            ("pll_bandwidth", p.pll_bandwidth, "the PLL natural frequency (rad/s)"),
            ("speed_filter_bandwidth", p.speed_filter_bandwidth, "the speed filter corner (rad/s)"),
        ] {
            positive(name, v, what)?;
            if v >= 0.5 * nyquist {
                return bad(
                    name,
                    format!(
                        "{what} must be below half the Nyquist rate π/(2·Ts) = {:.0} rad/s; got {v}",
                        0.5 * nyquist
                    ),
                );
            }
        }
        positive("pll_damping", p.pll_damping, "the PLL damping ratio")?;
        positive("pll_e_floor", p.pll_e_floor, "the PLL EMF floor (V)")?;
        non_negative("current_kp", p.current_kp, "the current-loop proportional gain")?;
        non_negative("current_ki", p.current_ki, "the current-loop integral gain (1/s)")?;
        non_negative("dc_kp", p.dc_kp, "the DC-link proportional gain (V/A)")?;
        non_negative("dc_ki", p.dc_ki, "the DC-link integral gain (V/(A·s))")?;
        if p.dc_kp * p.ts / p.l_dc_est >= 1.0 {
            return bad(
                "dc_kp",
                format!(
                    "dc_kp·Ts/l_dc_est must be < 1 (faster than dead-beat is unstable); got {}",
                    p.dc_kp * p.ts / p.l_dc_est
                ),
            );
        }
        if !(p.m_target.is_finite() && p.m_target > 0.0 && p.m_target <= 1.0) {
            return bad("m_target", format!("the target modulation depth must be in (0, 1]; got {}", p.m_target));
        }
        positive("i_dc_min", p.i_dc_min, "the DC-link current floor (A)")?;
        positive("i_dc_ramp_down", p.i_dc_ramp_down, "the DC-link ramp-down rate (A/s)")?;
        non_negative("i_dc_off", p.i_dc_off, "the DC-link off threshold (A)")?;
        non_negative("speed_kp", p.speed_kp, "the speed proportional gain (A/rpm)")?;
        non_negative("speed_ki", p.speed_ki, "the speed integral gain (A/(rpm·s))")?;
        positive("iq_max", p.iq_max, "the current reference limit (A)")?;
        if !(p.cos_min.is_finite() && p.cos_min > 0.0 && p.cos_min <= 1.0) {
            return bad("cos_min", format!("must be in (0, 1]; got {}", p.cos_min));
        }
        positive("speed_ref_min", p.speed_ref_min, "the lowest speed reference (rpm)")?;
        positive("speed_ref_max", p.speed_ref_max, "the highest speed reference (rpm)")?;
        if p.speed_ref_max < p.speed_ref_min {
            return bad(
                "speed_ref_max",
                format!("must be ≥ speed_ref_min ({} rpm); got {}", p.speed_ref_min, p.speed_ref_max),
            );
        }
        positive("speed_ref_rate", p.speed_ref_rate, "the speed reference rate (rpm/s)")?;
        positive("comp_gain", p.comp_gain, "the compensator gain (1/s)")?;
        if p.comp_gain * p.ts >= 1.0 {
            return bad("comp_gain", format!("comp_gain·Ts must be < 1; got {}", p.comp_gain * p.ts));
        }
        positive("comp_tol", p.comp_tol, "the compensator tolerance (rad)")?;
        non_negative("e_min_switch", p.e_min_switch, "the least EMF for a switch (V)")?;
        positive("po_step_min", p.po_step_min, "the smallest P&O step (rad)")?;
        if !(p.po_step.is_finite() && p.po_step >= p.po_step_min && p.po_step <= p.po_step_max) {
            return bad(
                "po_step",
                format!(
                    "must lie in [po_step_min, po_step_max] = [{}, {}] rad; got {}",
                    p.po_step_min, p.po_step_max, p.po_step
                ),
            );
        }
        if !(p.po_grow.is_finite() && p.po_grow >= 1.0) {
            return bad("po_grow", format!("must be ≥ 1; got {}", p.po_grow));
        }
        if !(p.po_shrink.is_finite() && p.po_shrink > 0.0 && p.po_shrink < 1.0) {
            return bad("po_shrink", format!("must be in (0, 1); got {}", p.po_shrink));
        }
        if p.po_cycles == 0 {
            return bad("po_cycles", "must be ≥ 1 sample per observation; got 0".into());
        }
        positive("po_slew", p.po_slew, "the theta_comp slew rate (rad/s)")?;
        non_negative("po_tol", p.po_tol, "the P&O tolerance (rad)")?;
        if p.po_probe_rounds == 0 {
            return bad("po_probe_rounds", "must be ≥ 1; got 0".into());
        }
        positive("po_timeout", p.po_timeout, "the P&O timeout (s)")?;
        positive("i_max", p.i_max, "the over-current threshold (A)")?;
        positive("los_speed_error", p.los_speed_error, "the loss-of-sync speed error (rpm)")?;
        non_negative("los_emf_ratio_min", p.los_emf_ratio_min, "the least EMF ratio")?;
        if !(p.los_emf_ratio_max.is_finite() && p.los_emf_ratio_max > p.los_emf_ratio_min) {
            return bad(
                "los_emf_ratio_max",
                format!(
                    "must be finite and > los_emf_ratio_min ({}); got {}",
                    p.los_emf_ratio_min, p.los_emf_ratio_max
                ),
            );
        }
        positive("los_time", p.los_time, "the loss-of-sync time (s)")?;
        non_negative("los_min_speed", p.los_min_speed, "the loss-of-sync minimum speed (rpm)")?;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn defaults_are_valid() {
        ControllerParams::default().validate().unwrap();
    }

    #[test]
    fn invalid_parameter_is_named_in_error() {
        let p = ControllerParams { po_step: 1.0, ..ControllerParams::default() };
        let e = p.validate().unwrap_err();
        assert_eq!(e.parameter, "po_step");
        let p = ControllerParams { ts: f64::NAN, ..ControllerParams::default() };
        assert_eq!(p.validate().unwrap_err().parameter, "Ts");
        let p = ControllerParams { t_terminal3: 2.9, ..ControllerParams::default() };
        let e = p.validate().unwrap_err();
        assert_eq!(e.parameter, "t_terminal3");
        assert!(e.to_string().contains("t_terminal2"));
    }
}
