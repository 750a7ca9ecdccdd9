//! Plant parameters of docs/design.md §3: the parameter table with its defaults and accepted
//! ranges, the cable-model selector and the validation that refuses unphysical or
//! unworkable values with an actionable message.
//!
//! Owns: [`PlantParams`], [`CableModel`], [`PlantError`], [`ranges`], [`H_MAX_LIMIT`],
//! [`H_MAX_MIN`] and the step-size rules of the integrator (which `model.rs` relies on).
//! Must not touch: FMI (value references, start values, causality) — the model bindings map
//! FMU variables onto these fields (and declare [`ranges`] as their min/max); the state and
//! the integrator live in `model.rs`.

use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;
use std::fmt;

/// Accepted range (inclusive) of every real parameter and of `pole_pairs`: positive physical
/// values with bounds wide enough for any drive of this kind and narrow enough that every
/// accepted value is workable (no overflow in the outputs, bounded work per step). The FMU
/// declares them as min/max; [`PlantParams::validate`] checks them.
pub mod ranges {
    /// `R_s` (Ω).
    pub const R_S: (f64, f64) = (0.0, 1e3);
    /// `L_s` (H).
    pub const L_S: (f64, f64) = (1e-6, 10.0);
    /// `R_c` (Ω).
    pub const R_C: (f64, f64) = (0.0, 1e3);
    /// `L_c` (H).
    pub const L_C: (f64, f64) = (1e-6, 10.0);
    /// `C_c` (F) (> 0 with `cable_model = 1`).
    pub const C_C: (f64, f64) = (0.0, 1e-3);
    /// `pole_pairs` (–).
    pub const POLE_PAIRS: (f64, f64) = (1.0, 100.0);
    /// `V_grid` (V).
    pub const V_GRID: (f64, f64) = (1.0, 1e5);
    /// `f_grid` (Hz).
    pub const F_GRID: (f64, f64) = (1.0, 1e3);
    /// `L_dc` (H).
    pub const L_DC: (f64, f64) = (1e-6, 10.0);
    /// `C_o` (F).
    pub const C_O: (f64, f64) = (1e-9, 1.0);
    /// `psi_f` (Wb).
    pub const PSI_F: (f64, f64) = (1e-4, 100.0);
    /// `J` (kg·m²).
    pub const J: (f64, f64) = (1e-6, 1e4);
    /// `B` (N·m·s/rad).
    pub const B: (f64, f64) = (0.0, 1e3);
    /// `k_pump` (N·m·s²).
    pub const K_PUMP: (f64, f64) = (0.0, 1e3);
    /// `T_break` (N·m).
    pub const T_BREAK: (f64, f64) = (0.0, 1e5);
    /// `R_dc` (Ω).
    pub const R_DC: (f64, f64) = (0.0, 1e3);
    /// `theta0` (rad).
    pub const THETA0: (f64, f64) = (-1e3, 1e3);
    /// `h_max` (s): [`super::H_MAX_MIN`], [`super::H_MAX_LIMIT`].
    pub const H_MAX: (f64, f64) = (super::H_MAX_MIN, super::H_MAX_LIMIT);
    /// `inverter_model` (–): 0 averaged, 1 switched.
    pub const INVERTER_MODEL: (f64, f64) = (0.0, 1.0);
    /// `T_sw` (s): switching period of the switched CSI.
    pub const T_SW: (f64, f64) = (1e-5, 1e-2);
    /// `rectifier_model` (–): 0 constant, 1 six-pulse ripple.
    pub const RECTIFIER_MODEL: (f64, f64) = (0.0, 1.0);
    /// `noise_i` (A): standard deviation of the current measurement noise.
    pub const NOISE_I: (f64, f64) = (0.0, 1e3);
    /// `noise_v` (V): standard deviation of the voltage measurement noise.
    pub const NOISE_V: (f64, f64) = (0.0, 1e4);
    /// `adc_bits` (–): 0 ideal measurements, else the ADC resolution.
    pub const ADC_BITS: (f64, f64) = (0.0, 24.0);
    /// `i_fs` (A): full scale of the current ADC.
    pub const I_FS: (f64, f64) = (1e-3, 1e6);
    /// `v_fs` (V): full scale of the voltage ADC.
    pub const V_FS: (f64, f64) = (1e-3, 1e7);
    /// `noise_seed` (–): seed of the measurement noise.
    pub const NOISE_SEED: (f64, f64) = (0.0, 2_147_483_647.0);
    /// `gain_error_i_a`, `gain_error_i_b`, `gain_error_i_c`, `gain_error_v_a`, `gain_error_v_b`,
    /// `gain_error_v_c`, `gain_error_i_dc` (–): relative gain error of a sensor channel
    /// (0.02 = +2 %), up to ±50 %.
    pub const GAIN_ERROR: (f64, f64) = (-0.5, 0.5);
    /// `offset_i_a`, `offset_i_b`, `offset_i_c`, `offset_i_dc` (A): offset of a current sensor,
    /// up to twice the default `i_fs`.
    pub const OFFSET_I: (f64, f64) = (-100.0, 100.0);
    /// `offset_v_a`, `offset_v_b`, `offset_v_c` (V): offset of a voltage sensor, up to twice the
    /// default `v_fs`.
    pub const OFFSET_V: (f64, f64) = (-2000.0, 2000.0);
}

/// Largest accepted `h_max` (s): coarser internal steps cannot resolve the cable dynamics.
pub const H_MAX_LIMIT: f64 = 1e-3;

/// Smallest accepted `h_max` (s): bounds the work of a step to h/H_MAX_MIN internal steps
/// (10⁴ per 1 ms), so that every `fmi2DoStep` returns.
pub const H_MAX_MIN: f64 = 1e-7;

/// Classic RK4 is stable for real eigenvalues down to −2.785/h (and imaginary ones up to
/// 2√2/h); `h_max` times the rate of the explicitly integrated couplings must stay below this.
const RK4_STABILITY_LIMIT: f64 = 2.78;

/// The exponential integrator propagates the linear network exactly, but its explicit
/// stages (h/2 apart) still sample the fastest network mode through the couplings: an
/// internal step times its angular frequency stays below 3π. With Krogstad's stages the π
/// cable with the defaults (ω ≈ 8.8e4 rad/s) takes one step of 1e-4 s (ω h ≈ 8.8) within
/// 5.1e-6 of range of a 100× finer integration, as close as the series cable; the
/// Cox–Matthews stages it replaced were at 1.5e-5 there, over the 1e-5 contract.
const NETWORK_STEP_LIMIT: f64 = 1.5 * TAU; // 3π

/// Internal steps that contain an event (stick/slip, diode) are redone with classic RK4 in
/// pieces of at most this many inverse fastest-mode rates (one-step error ≈ 0.25⁵/120 ≈ 1e-5
/// of the fastest mode's amplitude).
const EVENT_STEP_RATE: f64 = 0.25;

/// Switched-mode RK4 pieces: at most this many inverse fastest-mode rates, below classic
/// RK4's stability limits (2.78 on the real axis, 2√2 on the imaginary one); the rate is a
/// Gershgorin bound (the π cable's true fastest mode is about 7.6e4 rad/s against the bound's
/// 8.8e4, so ω h ≈ 2.2). One 100 µs period is then 7 pieces with the series cable and 7 or
/// 8 with the π cable and the defaults; the open-loop error against 1 µs pieces is ≤ 2.6e-4
/// of range (π cable, torque: the cable's fast mode, which RK4 damps at this ω h).
const SWITCHED_STEP_RATE: f64 = 2.5;

/// Cable representation between the output filter and the motor (DESIGN `cable_model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum CableModel {
    /// `cable_model = 0`: series `R_c`, `L_c` only (the motor current is the line current).
    Series = 0,
    /// `cable_model = 1`: one π section, `C_c/2` at each end of the series `R_c`, `L_c`.
    Pi = 1,
}

impl CableModel {
    /// The model for the DESIGN integer code (0 series, 1 π), `None` for any other code.
    pub fn from_code(code: i32) -> Option<CableModel> {
        match code {
            0 => Some(CableModel::Series),
            1 => Some(CableModel::Pi),
            _ => None,
        }
    }

    /// The DESIGN integer code of this model (0 series, 1 π).
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// CSI representation (`inverter_model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum InverterModel {
    /// `inverter_model = 0`: averaged CSI, i_w = m_αβ i_dc.
    Averaged = 0,
    /// `inverter_model = 1`: switched CSI, space-vector modulation with period `T_sw`.
    Switched = 1,
}

impl InverterModel {
    /// The model for the integer code (0 averaged, 1 switched), `None` for any other code.
    pub fn from_code(code: i32) -> Option<InverterModel> {
        match code {
            0 => Some(InverterModel::Averaged),
            1 => Some(InverterModel::Switched),
            _ => None,
        }
    }

    /// The integer code of this model (0 averaged, 1 switched).
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// Rectifier representation (`rectifier_model`).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum RectifierModel {
    /// `rectifier_model = 0`: constant v_rect = 1.35 V_grid.
    Constant = 0,
    /// `rectifier_model = 1`: the 6-pulse envelope of the line-to-line voltages.
    SixPulse = 1,
}

impl RectifierModel {
    /// The model for the integer code (0 constant, 1 six-pulse), `None` for any other code.
    pub fn from_code(code: i32) -> Option<RectifierModel> {
        match code {
            0 => Some(RectifierModel::Constant),
            1 => Some(RectifierModel::SixPulse),
            _ => None,
        }
    }

    /// The integer code of this model (0 constant, 1 six-pulse).
    pub fn code(self) -> i32 {
        self as i32
    }
}

/// Parameters of the CSI-fed PMSM drive (docs/design.md §3 table; SI units, names in the doc
/// comments are the FMU parameter names).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantParams {
    /// `R_s` (Ω): stator phase resistance.
    pub r_s: f64,
    /// `L_s` (H): stator phase inductance (surface PMSM, L_d = L_q).
    pub l_s: f64,
    /// `R_c` (Ω): cable resistance per phase.
    pub r_c: f64,
    /// `L_c` (H): cable inductance per phase.
    pub l_c: f64,
    /// `C_c` (F): total cable capacitance per phase (used by `cable_model = 1` only).
    pub c_c: f64,
    /// `pole_pairs` (–): number of pole pairs P.
    pub pole_pairs: u32,
    /// `V_grid` (V): grid line-to-line rms voltage feeding the diode rectifier.
    pub v_grid: f64,
    /// `f_grid` (Hz): grid frequency (the 6-pulse rectifier's ripple is at 6 f_grid).
    pub f_grid: f64,
    /// `L_dc` (H): DC-link inductance.
    pub l_dc: f64,
    /// `C_o` (F): output filter capacitance per phase (Y equivalent).
    pub c_o: f64,
    /// `psi_f` (Wb): permanent-magnet flux linkage (peak, per phase).
    pub psi_f: f64,
    /// `J` (kg·m²): rotor inertia of motor and pump.
    pub j: f64,
    /// `B` (N·m·s/rad): viscous friction coefficient.
    pub b: f64,
    /// `k_pump` (N·m·s²): pump load coefficient, T = k_pump ω_m|ω_m|.
    pub k_pump: f64,
    /// `T_break` (N·m): breakaway (Coulomb) torque of the pump.
    pub t_break: f64,
    /// `R_dc` (Ω): DC-link resistance.
    pub r_dc: f64,
    /// `theta0` (rad): initial electrical rotor angle.
    pub theta0: f64,
    /// `cable_model` (–): cable representation (0 series, 1 π section).
    pub cable_model: CableModel,
    /// `h_max` (s): upper bound on the internal integration step. The plant takes
    /// ceil(h/h_int) equal exponential-RK4 steps per communication step h, with h_int =
    /// [`PlantParams::internal_step_bound`] (h_max, or less where the network's fastest mode
    /// needs it), and shorter pieces where an event (stick/slip, diode) falls inside one.
    pub h_max: f64,
    /// `inverter_model` (–): averaged (0) or switched (1) CSI.
    pub inverter_model: InverterModel,
    /// `T_sw` (s): switching period of the switched CSI (periods start at the experiment's
    /// start time).
    pub t_sw: f64,
    /// `rectifier_model` (–): constant (0) or 6-pulse (1) rectifier voltage.
    pub rectifier_model: RectifierModel,
    /// `noise_i` (A): standard deviation of the noise on i_a, i_b, i_c, i_dc.
    pub noise_i: f64,
    /// `noise_v` (V): standard deviation of the noise on v_a, v_b, v_c.
    pub noise_v: f64,
    /// `adc_bits` (–): resolution of the measurement ADC (0: ideal, no quantization).
    pub adc_bits: u32,
    /// `i_fs` (A): full scale of the current ADC, which covers [−i_fs, i_fs].
    pub i_fs: f64,
    /// `v_fs` (V): full scale of the voltage ADC, which covers [−v_fs, v_fs].
    pub v_fs: f64,
    /// `noise_seed` (–): seed of the measurement noise.
    pub noise_seed: u32,
    /// `gain_error_i_a` (–): relative gain error of the i_a sensor (0.02 = +2 %).
    pub gain_error_i_a: f64,
    /// `gain_error_i_b` (–): relative gain error of the i_b sensor.
    pub gain_error_i_b: f64,
    /// `gain_error_i_c` (–): relative gain error of the i_c sensor.
    pub gain_error_i_c: f64,
    /// `gain_error_v_a` (–): relative gain error of the v_a sensor.
    pub gain_error_v_a: f64,
    /// `gain_error_v_b` (–): relative gain error of the v_b sensor.
    pub gain_error_v_b: f64,
    /// `gain_error_v_c` (–): relative gain error of the v_c sensor.
    pub gain_error_v_c: f64,
    /// `gain_error_i_dc` (–): relative gain error of the i_dc sensor.
    pub gain_error_i_dc: f64,
    /// `offset_i_a` (A): offset of the i_a sensor.
    pub offset_i_a: f64,
    /// `offset_i_b` (A): offset of the i_b sensor.
    pub offset_i_b: f64,
    /// `offset_i_c` (A): offset of the i_c sensor.
    pub offset_i_c: f64,
    /// `offset_v_a` (V): offset of the v_a sensor.
    pub offset_v_a: f64,
    /// `offset_v_b` (V): offset of the v_b sensor.
    pub offset_v_b: f64,
    /// `offset_v_c` (V): offset of the v_c sensor.
    pub offset_v_c: f64,
    /// `offset_i_dc` (A): offset of the i_dc sensor.
    pub offset_i_dc: f64,
}

impl Default for PlantParams {
    /// The defaults of the docs/design.md §3 table.
    fn default() -> Self {
        PlantParams {
            r_s: 2.16,
            l_s: 4.56e-3,
            r_c: 11.76,
            l_c: 9.7e-3,
            c_c: 111e-9,
            pole_pairs: 6,
            v_grid: 480.0,
            f_grid: 60.0,
            l_dc: 10e-3,
            c_o: 50e-6,
            psi_f: 0.7,
            j: 0.08,
            b: 0.005,
            k_pump: 0.011,
            t_break: 2.2,
            r_dc: 0.1,
            theta0: 0.3,
            cable_model: CableModel::Series,
            h_max: 1e-4,
            inverter_model: InverterModel::Averaged,
            t_sw: 1e-4,
            rectifier_model: RectifierModel::Constant,
            noise_i: 0.0,
            noise_v: 0.0,
            adc_bits: 0,
            i_fs: 50.0,
            v_fs: 1000.0,
            noise_seed: 0,
            gain_error_i_a: 0.0,
            gain_error_i_b: 0.0,
            gain_error_i_c: 0.0,
            gain_error_v_a: 0.0,
            gain_error_v_b: 0.0,
            gain_error_v_c: 0.0,
            gain_error_i_dc: 0.0,
            offset_i_a: 0.0,
            offset_i_b: 0.0,
            offset_i_c: 0.0,
            offset_v_a: 0.0,
            offset_v_b: 0.0,
            offset_v_c: 0.0,
            offset_i_dc: 0.0,
        }
    }
}

/// Why a parameter set (or an input) was refused; the message names the FMU parameter and
/// says what to do.
#[derive(Clone, Debug, PartialEq)]
pub enum PlantError {
    /// A real parameter is NaN or infinite.
    NotFinite {
        /// FMU name of the parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
    },
    /// A parameter that must be ≥ 0 is negative.
    Negative {
        /// FMU name of the parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
    },
    /// A parameter that must be > 0 is zero or negative.
    NonPositive {
        /// FMU name of the parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
    },
    /// A parameter outside its accepted range [`ranges`].
    OutOfRange {
        /// FMU name of the parameter.
        name: &'static str,
        /// The refused value.
        value: f64,
        /// Smallest accepted value.
        min: f64,
        /// Largest accepted value.
        max: f64,
    },
    /// `pole_pairs` is 0.
    NoPolePairs,
    /// `C_c` ≤ 0 while `cable_model = 1` needs the cable capacitance.
    PiCableWithoutCapacitance {
        /// The refused `C_c` (F).
        value: f64,
    },
    /// `h_max` is larger than [`H_MAX_LIMIT`].
    StepTooCoarse {
        /// The refused `h_max` (s).
        value: f64,
    },
    /// `h_max` is too large for RK4 to stay stable on the explicitly integrated couplings
    /// (DC link on the filter node, electromechanical mode).
    StepUnstable {
        /// The refused `h_max` (s).
        value: f64,
        /// Largest stable `h_max` (s) for these parameters (estimate).
        limit: f64,
        /// Rate of the explicit couplings (rad/s).
        rate: f64,
    },
    /// The network is so fast that even [`H_MAX_MIN`] cannot resolve it.
    NetworkTooFast {
        /// Fastest mode estimate (rad/s).
        rate: f64,
    },
    /// A `cable_model` integer code other than 0 or 1 (for callers mapping integer codes
    /// with [`CableModel::from_code`]).
    UnknownCableModel {
        /// The refused code.
        code: i32,
    },
    /// An `inverter_model` integer code other than 0 or 1.
    UnknownInverterModel {
        /// The refused code.
        code: i32,
    },
    /// A `rectifier_model` integer code other than 0 or 1.
    UnknownRectifierModel {
        /// The refused code.
        code: i32,
    },
    /// An input is NaN or infinite.
    InputNotFinite {
        /// FMU name of the input.
        name: &'static str,
        /// The refused value.
        value: f64,
    },
    /// The outputs at initialization are not all finite.
    InitialOutputsNotFinite {
        /// FMU names of the non-finite outputs.
        outputs: Vec<&'static str>,
        /// FMU names of the parameters they are computed from.
        parameters: Vec<&'static str>,
    },
}

/// Unit and what-to-do hint of a real parameter, by FMU name.
fn describe(name: &str) -> (&'static str, &'static str, &'static str) {
    match name {
        "R_s" => {
            ("Ω", "the stator phase resistance", "set R_s to the motor's per-phase resistance (2.16 Ω by default)")
        }
        "L_s" => (
            "H",
            "the stator phase inductance",
            "set L_s to the motor's per-phase synchronous inductance (4.56e-3 H by default)",
        ),
        "R_c" => {
            ("Ω", "the cable resistance", "set R_c to the per-phase resistance of the whole cable (11.76 Ω by default)")
        }
        "L_c" => (
            "H",
            "the cable inductance",
            "set L_c to the per-phase inductance of the whole cable (9.7e-3 H by default)",
        ),
        "C_c" => (
            "F",
            "the cable capacitance",
            "set C_c to the per-phase capacitance of the whole cable (111e-9 F by default)",
        ),
        "pole_pairs" => {
            ("", "the number of pole pairs", "set pole_pairs to half the motor's pole count (6 by default)")
        }
        "V_grid" => ("V", "the grid line-to-line rms voltage", "set V_grid to the supply voltage (480 V by default)"),
        "f_grid" => ("Hz", "the grid frequency", "set f_grid to the supply frequency (60 Hz by default)"),
        "L_dc" => ("H", "the DC-link inductance", "set L_dc to the DC-link choke inductance (10e-3 H by default)"),
        "C_o" => (
            "F",
            "the output filter capacitance",
            "set C_o to the per-phase (Y-equivalent) filter capacitance (50e-6 F by default)",
        ),
        "psi_f" => {
            ("Wb", "the magnet flux linkage", "set psi_f to the motor's peak phase flux linkage (0.7 Wb by default)")
        }
        "J" => ("kg·m²", "the rotor inertia", "set J to the motor+pump inertia (0.08 kg·m² by default)"),
        "B" => (
            "N·m·s/rad",
            "the viscous friction coefficient",
            "set B to 0 for no viscous friction (0.005 N·m·s/rad by default)",
        ),
        "k_pump" => {
            ("N·m·s²", "the pump load coefficient", "set k_pump to 0 for no pump load (0.011 N·m·s² by default)")
        }
        "T_break" => ("N·m", "the breakaway torque", "set T_break to 0 for no stiction (2.2 N·m by default)"),
        "R_dc" => ("Ω", "the DC-link resistance", "set R_dc to 0 for an ideal DC link (0.1 Ω by default)"),
        "theta0" => (
            "rad",
            "the initial electrical rotor angle",
            "set theta0 to the rotor's electrical angle at t = 0 (0.3 rad by default)",
        ),
        "h_max" => ("s", "the largest internal step", "set h_max to 1e-4 s (the default) or smaller"),
        "T_sw" => {
            ("s", "the switching period of the switched CSI", "set T_sw to the modulator's period (1e-4 s by default)")
        }
        "noise_i" => {
            ("A", "the current noise standard deviation", "set noise_i to 0 for noise-free currents (the default)")
        }
        "noise_v" => {
            ("V", "the voltage noise standard deviation", "set noise_v to 0 for noise-free voltages (the default)")
        }
        "i_fs" => ("A", "the current ADC's full scale", "set i_fs to the current sensor's range (50 A by default)"),
        "v_fs" => ("V", "the voltage ADC's full scale", "set v_fs to the voltage sensor's range (1000 V by default)"),
        "adc_bits" => (
            "",
            "the ADC resolution",
            "set adc_bits to 0 for ideal measurements (the default) or to the ADC's bits (e.g. 12)",
        ),
        "gain_error_i_a" | "gain_error_i_b" | "gain_error_i_c" | "gain_error_v_a" | "gain_error_v_b"
        | "gain_error_v_c" | "gain_error_i_dc" => {
            ("", "the sensor's relative gain error", "set it to 0 for an exact gain (the default), e.g. 0.02 for +2 %")
        }
        "offset_i_a" | "offset_i_b" | "offset_i_c" | "offset_i_dc" => {
            ("A", "the current sensor's offset", "set it to 0 for no offset (the default)")
        }
        "offset_v_a" | "offset_v_b" | "offset_v_c" => {
            ("V", "the voltage sensor's offset", "set it to 0 for no offset (the default)")
        }
        _ => ("", "the parameter", "check the parameter table in docs/design.md §3"),
    }
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            PlantError::NotFinite { name, value } => {
                let (_, what, hint) = describe(name);
                write!(f, "{name} = {value}: {what} must be a finite number; {hint}")
            }
            PlantError::Negative { name, value } => {
                let (unit, what, hint) = describe(name);
                write!(f, "{name} = {value} {unit}: {what} must be >= 0; {hint}")
            }
            PlantError::NonPositive { name, value } => {
                let (unit, what, hint) = describe(name);
                write!(f, "{name} = {value} {unit}: {what} must be > 0; {hint}")
            }
            PlantError::OutOfRange { name, value, min, max } => {
                let (unit, what, hint) = describe(name);
                write!(f, "{name} = {value} {unit}: {what} must be within [{min:e}, {max:e}] {unit}; {hint}")
            }
            PlantError::NoPolePairs => write!(
                f,
                "pole_pairs = 0: the number of pole pairs must be >= 1; \
                 set pole_pairs to half the motor's pole count (6 by default)"
            ),
            PlantError::PiCableWithoutCapacitance { value } => write!(
                f,
                "C_c = {value} F with cable_model = 1: the pi-section cable needs a \
                 capacitance > 0; set C_c to the per-phase capacitance of the whole cable \
                 (111e-9 F by default) or use cable_model = 0 (series R-L cable)"
            ),
            PlantError::StepTooCoarse { value } => write!(
                f,
                "h_max = {value} s: the largest internal step must be <= {H_MAX_LIMIT} s \
                 to resolve the filter and cable dynamics; set h_max to 1e-4 s (the \
                 default) or smaller"
            ),
            PlantError::StepUnstable { value, limit, rate } => write!(
                f,
                "h_max = {value} s: too coarse for the DC-link and electromechanical couplings \
                 (about {rate:.3e} rad/s with these parameters), the integration would diverge; \
                 set h_max to at most {limit:.2e} s (1e-4 s by default)"
            ),
            PlantError::NetworkTooFast { rate } => write!(
                f,
                "C_c, C_o, L_c, L_s, R_c, R_s, L_dc: the filter/cable network's fastest mode \
                 (about {rate:.3e} rad/s) needs internal steps below the smallest h_max \
                 ({H_MAX_MIN} s); set larger capacitances and inductances (the defaults give \
                 about 8.8e4 rad/s with cable_model = 1)"
            ),
            PlantError::UnknownCableModel { code } => write!(
                f,
                "cable_model = {code}: unknown cable model; set cable_model to 0 (series \
                 R-L cable) or 1 (one pi section)"
            ),
            PlantError::UnknownInverterModel { code } => write!(
                f,
                "inverter_model = {code}: unknown inverter model; set inverter_model to 0 \
                 (averaged CSI) or 1 (switched CSI, space-vector modulation with period T_sw)"
            ),
            PlantError::UnknownRectifierModel { code } => write!(
                f,
                "rectifier_model = {code}: unknown rectifier model; set rectifier_model to 0 \
                 (constant 1.35 V_grid) or 1 (6-pulse ripple at 6 f_grid)"
            ),
            PlantError::InputNotFinite { name, value } => write!(
                f,
                "{name} = {value}: the input must be a finite number; the step was not taken, \
                 set {name} to a finite value"
            ),
            PlantError::InitialOutputsNotFinite { outputs, parameters } => write!(
                f,
                "{}: the initial outputs {} are not finite with these values; set them to values \
                 within the parameter table's ranges (docs/design.md §3)",
                parameters.join(", "),
                outputs.join(", ")
            ),
        }
    }
}

impl std::error::Error for PlantError {}

impl PlantParams {
    /// Real parameters with their FMU names and accepted ranges, in table order.
    fn reals(&self) -> [(&'static str, f64, (f64, f64)); 36] {
        [
            ("R_s", self.r_s, ranges::R_S),
            ("L_s", self.l_s, ranges::L_S),
            ("R_c", self.r_c, ranges::R_C),
            ("L_c", self.l_c, ranges::L_C),
            ("C_c", self.c_c, ranges::C_C),
            ("V_grid", self.v_grid, ranges::V_GRID),
            ("f_grid", self.f_grid, ranges::F_GRID),
            ("L_dc", self.l_dc, ranges::L_DC),
            ("C_o", self.c_o, ranges::C_O),
            ("psi_f", self.psi_f, ranges::PSI_F),
            ("J", self.j, ranges::J),
            ("B", self.b, ranges::B),
            ("k_pump", self.k_pump, ranges::K_PUMP),
            ("T_break", self.t_break, ranges::T_BREAK),
            ("R_dc", self.r_dc, ranges::R_DC),
            ("theta0", self.theta0, ranges::THETA0),
            ("h_max", self.h_max, ranges::H_MAX),
            ("T_sw", self.t_sw, ranges::T_SW),
            ("noise_i", self.noise_i, ranges::NOISE_I),
            ("noise_v", self.noise_v, ranges::NOISE_V),
            ("i_fs", self.i_fs, ranges::I_FS),
            ("v_fs", self.v_fs, ranges::V_FS),
            ("gain_error_i_a", self.gain_error_i_a, ranges::GAIN_ERROR),
            ("gain_error_i_b", self.gain_error_i_b, ranges::GAIN_ERROR),
            ("gain_error_i_c", self.gain_error_i_c, ranges::GAIN_ERROR),
            ("gain_error_v_a", self.gain_error_v_a, ranges::GAIN_ERROR),
            ("gain_error_v_b", self.gain_error_v_b, ranges::GAIN_ERROR),
            ("gain_error_v_c", self.gain_error_v_c, ranges::GAIN_ERROR),
            ("gain_error_i_dc", self.gain_error_i_dc, ranges::GAIN_ERROR),
            ("offset_i_a", self.offset_i_a, ranges::OFFSET_I),
            ("offset_i_b", self.offset_i_b, ranges::OFFSET_I),
            ("offset_i_c", self.offset_i_c, ranges::OFFSET_I),
            ("offset_v_a", self.offset_v_a, ranges::OFFSET_V),
            ("offset_v_b", self.offset_v_b, ranges::OFFSET_V),
            ("offset_v_c", self.offset_v_c, ranges::OFFSET_V),
            ("offset_i_dc", self.offset_i_dc, ranges::OFFSET_I),
        ]
    }

    /// Check the parameter set; the first violation found is returned.
    ///
    /// Refuses: any non-finite value; `R_s`, `R_c`, `R_dc`, `B`, `k_pump`, `T_break` < 0;
    /// `L_s`, `L_c`, `L_dc`, `C_o`, `psi_f`, `J`, `V_grid`, `f_grid`, `h_max` ≤ 0; `C_c` < 0
    /// (≤ 0 with `cable_model = 1`); `pole_pairs` = 0; any value outside [`ranges`];
    /// `h_max` > [`H_MAX_LIMIT`]; an `h_max` with which the explicit couplings would be
    /// unstable (at the internal step the plant takes); `T_sw`, `noise_i`, `noise_v`, `i_fs`,
    /// `v_fs`, `adc_bits`, the sensors' `gain_error_*` and `offset_*` outside [`ranges`]
    /// (`noise_i`, `noise_v` ≥ 0; `T_sw`, `i_fs`, `v_fs` > 0).
    pub fn validate(&self) -> Result<(), PlantError> {
        for (name, value, _) in self.reals() {
            if !value.is_finite() {
                return Err(PlantError::NotFinite { name, value });
            }
        }
        let non_negative = [
            ("R_s", self.r_s),
            ("R_c", self.r_c),
            ("R_dc", self.r_dc),
            ("B", self.b),
            ("k_pump", self.k_pump),
            ("T_break", self.t_break),
            ("noise_i", self.noise_i),
            ("noise_v", self.noise_v),
        ];
        for (name, value) in non_negative {
            if value < 0.0 {
                return Err(PlantError::Negative { name, value });
            }
        }
        let positive = [
            ("L_s", self.l_s),
            ("L_c", self.l_c),
            ("L_dc", self.l_dc),
            ("C_o", self.c_o),
            ("psi_f", self.psi_f),
            ("J", self.j),
            ("V_grid", self.v_grid),
            ("f_grid", self.f_grid),
            ("h_max", self.h_max),
            ("T_sw", self.t_sw),
            ("i_fs", self.i_fs),
            ("v_fs", self.v_fs),
        ];
        for (name, value) in positive {
            if value <= 0.0 {
                return Err(PlantError::NonPositive { name, value });
            }
        }
        match self.cable_model {
            CableModel::Pi if self.c_c <= 0.0 => {
                return Err(PlantError::PiCableWithoutCapacitance { value: self.c_c });
            }
            CableModel::Series if self.c_c < 0.0 => {
                return Err(PlantError::Negative { name: "C_c", value: self.c_c });
            }
            _ => {}
        }
        if self.pole_pairs == 0 {
            return Err(PlantError::NoPolePairs);
        }
        if self.h_max > H_MAX_LIMIT {
            return Err(PlantError::StepTooCoarse { value: self.h_max });
        }
        for (name, value, (min, max)) in self.reals() {
            if !(min..=max).contains(&value) {
                return Err(PlantError::OutOfRange { name, value, min, max });
            }
        }
        let pole_pairs = f64::from(self.pole_pairs);
        if !(ranges::POLE_PAIRS.0..=ranges::POLE_PAIRS.1).contains(&pole_pairs) {
            let (min, max) = ranges::POLE_PAIRS;
            return Err(PlantError::OutOfRange { name: "pole_pairs", value: pole_pairs, min, max });
        }
        let adc_bits = f64::from(self.adc_bits);
        if !(ranges::ADC_BITS.0..=ranges::ADC_BITS.1).contains(&adc_bits) {
            let (min, max) = ranges::ADC_BITS;
            return Err(PlantError::OutOfRange { name: "adc_bits", value: adc_bits, min, max });
        }
        let rate = self.fastest_rate();
        if H_MAX_MIN * rate > NETWORK_STEP_LIMIT {
            return Err(PlantError::NetworkTooFast { rate });
        }
        let explicit = self.explicit_rate();
        if self.internal_step_bound() * explicit > RK4_STABILITY_LIMIT {
            return Err(PlantError::StepUnstable {
                value: self.h_max,
                limit: RK4_STABILITY_LIMIT / explicit,
                rate: explicit,
            });
        }
        Ok(())
    }

    /// Whether every sensor is ideal: no gain error, offset or noise on any channel and no
    /// ADC, so that each measurement is its true value (`sensors.rs` leaves its bits alone).
    pub(super) fn ideal_sensors(&self) -> bool {
        let errors = [
            self.gain_error_i_a,
            self.gain_error_i_b,
            self.gain_error_i_c,
            self.gain_error_v_a,
            self.gain_error_v_b,
            self.gain_error_v_c,
            self.gain_error_i_dc,
            self.offset_i_a,
            self.offset_i_b,
            self.offset_i_c,
            self.offset_v_a,
            self.offset_v_b,
            self.offset_v_c,
            self.offset_i_dc,
        ];
        self.adc_bits == 0 && self.noise_i <= 0.0 && self.noise_v <= 0.0 && errors.iter().all(|&e| e == 0.0)
    }

    /// Longest internal step the plant takes (s): `h_max`, or 3/2 of a period of the fastest
    /// filter/cable mode ([`NETWORK_STEP_LIMIT`] over its rate) when that is shorter — the plant
    /// goes below `h_max` on its own where the network needs it (the π cable's motor-end
    /// `C_c/2` resonates at > 10 kHz with the defaults: 1.07e-4 s there).
    pub fn internal_step_bound(&self) -> f64 {
        self.h_max.min(NETWORK_STEP_LIMIT / self.fastest_rate())
    }

    /// Longest classic-RK4 piece (s) of the switched CSI's segments: the internal step bound,
    /// or [`SWITCHED_STEP_RATE`] over the fastest network rate when that is shorter.
    pub fn switched_step_bound(&self) -> f64 {
        self.internal_step_bound().min(SWITCHED_STEP_RATE / self.fastest_rate())
    }

    /// Longest classic-RK4 piece (s) for the internal steps that contain an event:
    /// [`EVENT_STEP_RATE`] over the fastest network rate.
    pub(super) fn event_step(&self) -> f64 {
        EVENT_STEP_RATE / self.fastest_rate()
    }

    /// Estimate (rad/s) of the largest eigenvalue magnitude of the electrical network (the
    /// mechanics are orders of magnitude slower): the larger of a Gershgorin bound on the
    /// LC resonances, ω² ≤ max over capacitor nodes of (Σ 1/L of the branches at the node,
    /// counting each twice when they join two capacitors)/C, and the R/L decay rates. The
    /// DC link acts on the filter node as an inductance L_dc/(1.5 |m|²) with |m| ≤ 1.
    pub(super) fn fastest_rate(&self) -> f64 {
        let y_dc = 1.5 / self.l_dc; // v_inv = 1.5 m·v, i_w = m i_dc
        let (omega2, decay) = match self.cable_model {
            CableModel::Series => {
                // C_o dv/dt = i_w − i_s with (L_c + L_s) to the back-EMF
                let l_loop = self.l_c + self.l_s;
                let omega2 = (1.0 / l_loop + y_dc) / self.c_o;
                (omega2, (self.r_c + self.r_s) / l_loop)
            }
            CableModel::Pi => {
                let half_c_c = 0.5 * self.c_c; // C_c/2 at each end
                // (C_o + C_c/2) node: L_c to the motor-end node, DC link
                let send = (2.0 / self.l_c + y_dc) / (self.c_o + half_c_c);
                // C_c/2 motor-end node: L_c to the sending node, L_s to the back-EMF
                let motor = (2.0 / self.l_c + 1.0 / self.l_s) / half_c_c;
                (send.max(motor), (self.r_c / self.l_c).max(self.r_s / self.l_s))
            }
        };
        omega2.sqrt().max(decay).max(self.r_dc / self.l_dc)
    }

    /// Rate (rad/s) of the couplings the integrator treats explicitly: the DC link on the
    /// filter node, ω² = 1.5/(L_dc C_node) (|m| ≤ 1), its R_dc/L_dc decay, and the
    /// electromechanical mode of the motor on its branch inductance,
    /// ω² = 1.5 P² ψ_f² / (J L_branch).
    fn explicit_rate(&self) -> f64 {
        let (c_node, l_branch) = match self.cable_model {
            CableModel::Series => (self.c_o, self.l_c + self.l_s),
            CableModel::Pi => (self.c_o + 0.5 * self.c_c, self.l_s),
        };
        let dc_link = (1.5 / (self.l_dc * c_node)).sqrt();
        let p = f64::from(self.pole_pairs);
        let electromechanical = (1.5 * p * p * self.psi_f * self.psi_f / (self.j * l_branch)).sqrt();
        dc_link.max(self.r_dc / self.l_dc).max(electromechanical)
    }
}
