//! Plant parameters of DESIGN.md §3: the parameter table with its defaults, the cable-model
//! selector and the validation that refuses unphysical values with an actionable message.
//!
//! Owns: [`PlantParams`], [`CableModel`], [`PlantError`], [`H_MAX_LIMIT`].
//! Must not touch: FMI (value references, start values, causality) — the model bindings map
//! FMU variables onto these fields; the state and the integrator live in `model.rs`.

use serde::{Deserialize, Serialize};
use std::fmt;

/// Largest accepted `h_max` (s): coarser internal steps cannot resolve the cable dynamics.
pub const H_MAX_LIMIT: f64 = 1e-3;

/// Classic RK4 is stable for real eigenvalues down to −2.785/h (and imaginary ones up to
/// 2√2/h); `h_max` times the fastest-mode estimate must stay below this.
const RK4_STABILITY_LIMIT: f64 = 2.78;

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

/// Parameters of the CSI-fed PMSM drive (DESIGN.md §3 table; SI units, names in the doc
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
    /// `f_grid` (Hz): grid frequency (not used by the averaged model; kept for a switched mode).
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
    /// `h_max` (s): largest internal integration step.
    pub h_max: f64,
}

impl Default for PlantParams {
    /// The defaults of the DESIGN.md §3 table.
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
            h_max: 5e-6,
        }
    }
}

/// Why a parameter set was refused; the message names the FMU parameter and says what to do.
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
    /// `h_max` is too large for RK4 to stay stable on the fastest filter/cable mode (the π
    /// cable's motor-end `C_c/2` resonates at > 10 kHz with the defaults).
    StepUnstable {
        /// The refused `h_max` (s).
        value: f64,
        /// Largest stable `h_max` (s) for these parameters (estimate).
        limit: f64,
        /// Fastest mode estimate (rad/s).
        rate: f64,
    },
    /// A `cable_model` integer code other than 0 or 1 (for callers mapping integer codes
    /// with [`CableModel::from_code`]).
    UnknownCableModel {
        /// The refused code.
        code: i32,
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
        "h_max" => ("s", "the largest internal step", "set h_max to 5e-6 s (the default) or smaller"),
        _ => ("", "the parameter", "check the parameter table in DESIGN.md §3"),
    }
}

impl fmt::Display for PlantError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match *self {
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
                 to resolve the filter and cable dynamics; set h_max to 5e-6 s (the \
                 default) or smaller"
            ),
            PlantError::StepUnstable { value, limit, rate } => write!(
                f,
                "h_max = {value} s: too coarse for the fastest filter/cable mode (about \
                 {rate:.3e} rad/s with these parameters), the integration would diverge; \
                 set h_max to at most {limit:.2e} s (5e-6 s by default)"
            ),
            PlantError::UnknownCableModel { code } => write!(
                f,
                "cable_model = {code}: unknown cable model; set cable_model to 0 (series \
                 R-L cable) or 1 (one pi section)"
            ),
        }
    }
}

impl std::error::Error for PlantError {}

impl PlantParams {
    /// Real parameters with their FMU names, in table order.
    fn reals(&self) -> [(&'static str, f64); 17] {
        [
            ("R_s", self.r_s),
            ("L_s", self.l_s),
            ("R_c", self.r_c),
            ("L_c", self.l_c),
            ("C_c", self.c_c),
            ("V_grid", self.v_grid),
            ("f_grid", self.f_grid),
            ("L_dc", self.l_dc),
            ("C_o", self.c_o),
            ("psi_f", self.psi_f),
            ("J", self.j),
            ("B", self.b),
            ("k_pump", self.k_pump),
            ("T_break", self.t_break),
            ("R_dc", self.r_dc),
            ("theta0", self.theta0),
            ("h_max", self.h_max),
        ]
    }

    /// Check the parameter set; the first violation found is returned.
    ///
    /// Refuses: any non-finite value; `R_s`, `R_c`, `R_dc`, `B`, `k_pump`, `T_break` < 0;
    /// `L_s`, `L_c`, `L_dc`, `C_o`, `psi_f`, `J`, `V_grid`, `f_grid`, `h_max` ≤ 0; `C_c` < 0
    /// (≤ 0 with `cable_model = 1`); `pole_pairs` = 0; `h_max` > [`H_MAX_LIMIT`].
    pub fn validate(&self) -> Result<(), PlantError> {
        for (name, value) in self.reals() {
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
        let rate = self.fastest_rate();
        if self.h_max * rate > RK4_STABILITY_LIMIT {
            return Err(PlantError::StepUnstable { value: self.h_max, limit: RK4_STABILITY_LIMIT / rate, rate });
        }
        Ok(())
    }

    /// Estimate (rad/s) of the largest eigenvalue magnitude of the electrical network (the
    /// mechanics are orders of magnitude slower): the larger of a Gershgorin bound on the
    /// LC resonances, ω² ≤ max over capacitor nodes of (Σ 1/L of the branches at the node,
    /// counting each twice when they join two capacitors)/C, and the R/L decay rates. The
    /// DC link acts on the filter node as an inductance L_dc/(1.5 |m|²) with |m| ≤ 1.
    fn fastest_rate(&self) -> f64 {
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
}
