//! The averaged CSI-fed PMSM drive of docs/design.md §3: inputs, outputs, the state equations of
//! both cable models, the stick/slip and diode regimes, and their integration.
//!
//! Integration: each communication step h is cut into n = ceil(h/h_int) equal internal steps,
//! h_int = [`PlantParams::internal_step_bound`] (h_max, or 3/2 of a period of the fastest
//! filter/cable mode when that is shorter).
//! An internal step is one exponential Runge–Kutta step (ETDRK4, `network.rs`): the linear
//! filter/cable network of each αβ axis is propagated exactly, the rest (DC link and CSI,
//! back-EMF, torque, mechanics, flux rotation) explicitly, with the regimes held: the
//! friction sign is that of the motion at the step's start, and the diodes conduct or block
//! through the step. When the step ends across an event — ω_m crossing zero, a stuck rotor's
//! |T_e − load_torque| passing T_break, i_dc reaching 0, a blocked DC link's drive turning
//! positive — it is redone with classic RK4 in short pieces; the piece with the event is cut
//! at the event (bisection on its length to machine precision), the event's variable is set
//! exactly (ω_m = 0, i_dc = 0) and the regime is decided again there.
//!
//! Switched CSI (`inverter_model = 1`, sequence in `switching.rs`, integration in
//! `model/switched.rs`): the segment boundaries of the space-vector sequence and, with the
//! 6-pulse rectifier, the kinks of its envelope are integration events. Each span between
//! them, with its switching vector s held (i_w = s i_dc, v_inv = 1.5 s·v: the averaged
//! equations with m_αβ replaced by s), is cut into ceil(length/h_sw) equal classic RK4 pieces,
//! h_sw = [`PlantParams::switched_step_bound`], each cut at its events as above. Segment
//! lengths vary continuously, which rules out the exponential integrator's cached
//! coefficients; classic RK4 at 2.5 inverse fastest-mode rates stays stable and, because the
//! filter capacitors take the current pulses, within 1e-3 of range of much finer pieces
//! (tests).
//!
//! The 6-pulse rectifier makes the forcing time dependent: u_dc = duty_dc v_rect(τ) is
//! evaluated at each stage time (ETDRK4: start, middle, end of an internal step; RK4: its
//! stages) and at the times the diode regime is decided or tested. τ is the time since the
//! experiment's start, kept in the state (the sum of the steps).
//!
//! Owns: [`Plant`], [`PlantInputs`], [`PlantOutputs`], the modulation, the stepping and the
//! check of the initial outputs here; in the submodules (one namespace: each does
//! `use super::*`, and this module glob-imports what they share) `equations.rs` (the
//! coefficients, drive, regimes, cable layouts and derivative functions), `stepper.rs` (the
//! ETDRK4 internal step and the event-locating RK4), `switched.rs` (the switched CSI's
//! segments), `derived.rs` (what the integration derives from the parameters, and the step
//! counts) and `outputs.rs` (the outputs and the state queries). Must not touch: FMI (the model
//! bindings call [`Plant::try_step`] and [`Plant::outputs`]), the controller, parameter
//! validation rules (in `params.rs`).

use super::network::{Block, EtdCoeffs, network_matrix, network_size};
use super::params::{CableModel, InverterModel, PlantError, PlantParams, RectifierModel};
use super::sensors::{Calibration, Channel, SampleKey, measure};
use super::state::{I_DC, IM_A, IM_B, IS_A, IS_B, PSI_A, PSI_B, PlantState, THETA, V_A, V_B, VM_A, VM_B, W_M};
use super::switching::{Dwell, SEGMENTS, Switching, VECTORS, switch_vector};
use derived::*;
use equations::*;
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI, SQRT_2, TAU};
use stepper::*;
use switched::{VectorCoeffs, integrate_switched};

mod derived;
mod equations;
mod outputs;
mod stepper;
mod switched;

/// Ideal 6-pulse diode rectifier: v_rect = 1.35 V_grid (3√2/π of the line rms voltage).
const RECTIFIER_GAIN: f64 = 1.35;
/// Amplitude-invariant αβ power factor: p = 1.5 (v_α i_α + v_β i_β).
const POWER_FACTOR: f64 = 1.5;
/// √3, for the Clarke transform.
const SQRT_3: f64 = 1.732_050_807_568_877_2;
/// Seconds per minute, for rpm.
const SECONDS_PER_MINUTE: f64 = 60.0;
/// Events handled within one internal step before the rest of it is taken without further
/// event location (a guard against chattering; real runs see one or two).
const MAX_EVENTS_PER_STEP: usize = 64;
/// Bisection halvings when locating an event: enough to reach the resolution of the piece's
/// length (2⁻⁶⁴ of it).
const MAX_BISECTIONS: usize = 64;

/// Fraction of T_sw within which a time counts as a switching-segment boundary: a step that
/// ends that close to a boundary ends on it, a period ending that close to a step's start has
/// ended, and a shorter segment is skipped (communication points computed in floating point
/// rarely hit n·T_sw exactly). The plant's elapsed time τ, a sum of its steps, drifts from the
/// importer's communication points by up to n·ulp(τ)/2 after n steps, more than this after
/// about 2 s of 100 µs steps; [`boundary_slack`] adds that bound.
const BOUNDARY_SLACK: f64 = 1e-9;

/// The boundary slack (s) of a step of the switched CSI ending at elapsed time `tau_end`
/// after `steps` steps: [`BOUNDARY_SLACK`] T_sw plus the bound on the drift of τ, steps·τ·ε
/// (twice the worst case). Without it, once the drift exceeds the slack a step ending on a
/// period boundary would end a few picoseconds past it, and the next period would latch the
/// inputs of the step before its own.
pub(super) fn boundary_slack(t_sw: f64, tau_end: f64, steps: u64) -> f64 {
    BOUNDARY_SLACK * t_sw + steps as f64 * tau_end.abs() * f64::EPSILON
}

/// Relative slack when counting internal steps, so that h = k·h_max computed in floating
/// point (e.g. 1e-4 / 1e-6 = 100.00000000000001) gives k steps, not k + 1. An internal step
/// may therefore exceed h_max by at most this fraction.
const SUBSTEP_SLACK: f64 = 1e-9;

pub(super) use csifoc_math::wrap as wrap_angle;

/// Number of equal internal steps for a step h: n = ceil(h / h_max) (at least 1), with
/// h / h_max reduced by [`SUBSTEP_SLACK`] so rounding cannot add a step.
pub(super) fn substeps(h: f64, h_max: f64) -> u64 {
    ((h / h_max) * (1.0 - SUBSTEP_SLACK)).ceil().max(1.0) as u64
}

/// Inputs held constant over one [`Plant::step`] (zero-order hold).
///
/// Every value must be finite ([`Plant::try_step`] refuses others). `m_a`, `m_b`, `m_c` may
/// have any magnitude: the plant removes their common mode and limits |m_αβ| to 1 without
/// overflow; `duty_dc` is clamped to [−1, 1].
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct PlantInputs {
    /// `m_a` (–): phase-a modulation index of the CSI.
    pub m_a: f64,
    /// `m_b` (–): phase-b modulation index of the CSI.
    pub m_b: f64,
    /// `m_c` (–): phase-c modulation index of the CSI.
    pub m_c: f64,
    /// `duty_dc` (–): H-bridge duty, clamped to [−1, 1].
    pub duty_dc: f64,
    /// `load_torque` (N·m): extra load torque on top of the pump characteristic.
    pub load_torque: f64,
}

/// Surface measurements, then true quantities for verification (docs/design.md §3 outputs).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct PlantOutputs {
    /// `i_a` (A): phase-a line current into the cable.
    pub i_a: f64,
    /// `i_b` (A): phase-b line current into the cable.
    pub i_b: f64,
    /// `i_c` (A): phase-c line current into the cable.
    pub i_c: f64,
    /// `v_a` (V): phase-a filter capacitor voltage.
    pub v_a: f64,
    /// `v_b` (V): phase-b filter capacitor voltage.
    pub v_b: f64,
    /// `v_c` (V): phase-c filter capacitor voltage.
    pub v_c: f64,
    /// `i_dc` (A): DC-link current.
    pub i_dc: f64,
    /// `theta_e` (rad): true electrical rotor angle, wrapped to [−π, π).
    pub theta_e: f64,
    /// `speed` (rpm): true mechanical speed.
    pub speed: f64,
    /// `torque` (N·m): electromagnetic torque T_e.
    pub torque: f64,
    /// `i_d` (A): true motor current, rotor d axis.
    pub i_d: f64,
    /// `i_q` (A): true motor current, rotor q axis.
    pub i_q: f64,
    /// `v_dc` (V): CSI DC-side voltage v_inv.
    pub v_dc: f64,
    /// |m_αβ| had to be limited to 1 during the last step.
    pub m_limited: bool,
}

impl PlantInputs {
    /// The inputs with their FMU names.
    fn named(&self) -> [(&'static str, f64); 5] {
        [
            ("m_a", self.m_a),
            ("m_b", self.m_b),
            ("m_c", self.m_c),
            ("duty_dc", self.duty_dc),
            ("load_torque", self.load_torque),
        ]
    }

    /// Refuse a NaN or infinite input, naming it.
    pub fn validate(&self) -> Result<(), PlantError> {
        match self.named().into_iter().find(|(_, v)| !v.is_finite()) {
            Some((name, value)) => Err(PlantError::InputNotFinite { name, value }),
            None => Ok(()),
        }
    }
}

/// Modulation applied by the averaged CSI: the common mode of m_abc removed, Clarke to
/// m_αβ, and |m_αβ| limited to 1. Returns (m_α, m_β, limited).
///
/// The phases are first scaled by the largest magnitude when it exceeds 1 (m = s·m′), so
/// that neither the sums nor the squares can overflow for any finite input.
pub(super) fn modulation(m_a: f64, m_b: f64, m_c: f64) -> (f64, f64, bool) {
    let largest = m_a.abs().max(m_b.abs()).max(m_c.abs());
    let s = if largest > 1.0 { largest } else { 1.0 };
    let (m_a, m_b, m_c) = if largest > 1.0 { (m_a / s, m_b / s, m_c / s) } else { (m_a, m_b, m_c) };
    // Remove the common mode: m_x −= (m_a + m_b + m_c)/3.
    let m_0 = (m_a + m_b + m_c) / 3.0;
    let (m_a, m_b, m_c) = (m_a - m_0, m_b - m_0, m_c - m_0);
    // Clarke: x_α = (2x_a − x_b − x_c)/3, x_β = (x_b − x_c)/√3.
    let m_alpha = (2.0 * m_a - m_b - m_c) / 3.0;
    let m_beta = (m_b - m_c) / SQRT_3;
    // Limit |m_αβ| = s |m′_αβ| ≤ 1.
    let m_abs = (m_alpha * m_alpha + m_beta * m_beta).sqrt();
    if m_abs > 1.0 / s { (m_alpha / m_abs, m_beta / m_abs, true) } else { (s * m_alpha, s * m_beta, false) }
}

/// [`modulation`] for the switched CSI, where it only sets the dwell fractions: the divisions
/// by constants are multiplications, and the square root is taken only when the reference is
/// limited (the same reference to rounding).
pub(super) fn switched_modulation(m_a: f64, m_b: f64, m_c: f64) -> (f64, f64, bool) {
    const THIRD: f64 = 1.0 / 3.0;
    const INV_SQRT_3: f64 = 1.0 / SQRT_3;
    if m_a.abs().max(m_b.abs()).max(m_c.abs()) > 1.0 {
        return modulation(m_a, m_b, m_c); // scaled first, so that nothing overflows
    }
    // Clarke of m_abc without its common mode: x_α = (2x_a − x_b − x_c)/3, x_β = (x_b − x_c)/√3
    let m_alpha = (2.0 * m_a - m_b - m_c) * THIRD;
    let m_beta = (m_b - m_c) * INV_SQRT_3;
    let m_square = m_alpha * m_alpha + m_beta * m_beta;
    if m_square > 1.0 {
        let m_abs = m_square.sqrt();
        (m_alpha / m_abs, m_beta / m_abs, true)
    } else {
        (m_alpha, m_beta, false)
    }
}

/// The CSI-fed PMSM drive with its parameters and state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    params: PlantParams,
    /// Visible to the plant's tests.
    pub(super) state: PlantState,
    limit_count: u64,
    #[serde(skip)]
    derived: Derived,
}

/// The outputs and the parameters their initial values are computed from.
const INITIAL_DEPENDENCIES: [(&str, &[&str]); 4] = [
    ("theta_e", &["theta0"]),
    ("torque", &["pole_pairs", "psi_f", "theta0"]),
    ("i_d", &["psi_f", "theta0"]),
    ("i_q", &["psi_f", "theta0"]),
];

/// Refuse initial outputs that are not all finite, naming them and their parameters.
pub(super) fn check_initial_outputs(o: &PlantOutputs) -> Result<(), PlantError> {
    let named = [
        ("i_a", o.i_a),
        ("i_b", o.i_b),
        ("i_c", o.i_c),
        ("v_a", o.v_a),
        ("v_b", o.v_b),
        ("v_c", o.v_c),
        ("i_dc", o.i_dc),
        ("theta_e", o.theta_e),
        ("speed", o.speed),
        ("torque", o.torque),
        ("i_d", o.i_d),
        ("i_q", o.i_q),
        ("v_dc", o.v_dc),
    ];
    let outputs: Vec<&'static str> = named.iter().filter(|(_, v)| !v.is_finite()).map(|(n, _)| *n).collect();
    if outputs.is_empty() {
        return Ok(());
    }
    let mut parameters: Vec<&'static str> = Vec::new();
    for out in &outputs {
        let deps = INITIAL_DEPENDENCIES.iter().find(|(n, _)| n == out).map_or(&["theta0", "psi_f"][..], |(_, d)| *d);
        for p in deps {
            if !parameters.contains(p) {
                parameters.push(p);
            }
        }
    }
    Err(PlantError::InitialOutputsNotFinite { outputs, parameters })
}

impl Plant {
    /// A plant at rest (all currents and voltages 0, speed 0, angle `theta0`), after
    /// validating the parameters and checking that the initial outputs are finite.
    pub fn new(params: PlantParams) -> Result<Plant, PlantError> {
        params.validate()?;
        let state = PlantState::at_rest(params.theta0, params.psi_f);
        let plant = Plant { params, state, limit_count: 0, derived: Derived::default() };
        check_initial_outputs(&plant.outputs())?;
        Ok(plant)
    }

    /// The parameters the plant was built with (and the tunable `R_c`, `T_break` as last set).
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Change the breakaway torque `T_break` (N·m) from the next step on — a pump freeing
    /// itself or seizing. The state is kept; stick or slip is decided again at the next step's
    /// start with the new value, so a rotor held at standstill breaks away there when
    /// |T_e − load_torque| exceeds it. Refused, leaving the plant unchanged, when the
    /// parameter set with it would be.
    pub fn set_breakaway_torque(&mut self, t_break: f64) -> Result<(), PlantError> {
        if t_break == self.params.t_break {
            return Ok(());
        }
        let params = PlantParams { t_break, ..self.params.clone() };
        params.validate()?;
        self.params = params;
        // only the mechanics' coefficient changes: the network and its exponentials stay
        if let Some(data) = self.derived.0.as_deref_mut() {
            data.c.t_break = t_break;
        }
        Ok(())
    }

    /// Change the cable resistance `R_c` (Ω) from the next step on — a cable warming up in
    /// the well. The state is kept; the network coefficients are derived again. Refused,
    /// leaving the plant unchanged, when the parameter set with it would be.
    pub fn set_cable_resistance(&mut self, r_c: f64) -> Result<(), PlantError> {
        if r_c == self.params.r_c {
            return Ok(());
        }
        let params = PlantParams { r_c, ..self.params.clone() };
        params.validate()?;
        self.params = params;
        self.derived = Derived::default();
        Ok(())
    }

    /// [`Plant::try_step`], for callers whose inputs are known to be finite: a refused
    /// (non-finite) input leaves the plant unchanged.
    pub fn step(&mut self, inputs: &PlantInputs, h: f64) {
        // The only refusal is a non-finite input, which leaves the plant as it was.
        let _ = self.try_step(inputs, h);
    }

    /// Internal steps of a step `h`: n = ceil(h / h_int) (at least 1), h_int =
    /// [`PlantParams::internal_step_bound`], h/h_int taken with a relative slack of 1e-9 so
    /// that exact multiples are not split into one step more. A step with an event adds a
    /// bounded number of short pieces.
    ///
    /// With the switched CSI: ceil(h / [`PlantParams::switched_step_bound`]) RK4 pieces plus
    /// one per segment boundary, 7 per switching period the step touches, and with the 6-pulse
    /// rectifier one per kink of its envelope, 6 per grid period the step touches.
    pub fn internal_steps(&self, h: f64) -> u64 {
        match &self.derived.0 {
            Some(data) => steps_of(&self.params, data.step_bound, data.switched_step, h),
            None => self.params.internal_steps(h),
        }
    }

    /// Advance by `h` > 0 with the inputs held over the step (zero-order hold).
    ///
    /// The step is cut into n = [`Plant::internal_steps`]`(h)` equal internal steps, each an
    /// exponential RK4 step, or shorter RK4 pieces around an event (module doc), so the
    /// internal step never exceeds h_max. Any h works (1e-7 .. 1 s); h ≤ 0 or
    /// non-finite leaves the plant unchanged. A non-finite input is refused, naming it, and
    /// leaves the plant unchanged.
    pub fn try_step(&mut self, inputs: &PlantInputs, h: f64) -> Result<(), PlantError> {
        inputs.validate()?;
        if !(h.is_finite() && h > 0.0) {
            return Ok(()); // nothing to advance (and never loop forever on h = ∞)
        }
        match self.params.inverter_model {
            InverterModel::Averaged => self.step_averaged(inputs, h),
            InverterModel::Switched => self.step_switched(inputs, h, |_, _, _| {}),
        }
        self.state.time += h;
        self.state.sample += 1;
        Ok(())
    }

    /// The step's drive: the limited modulation (and whether it was limited, counted), the
    /// clamped duty and u_dc = duty_dc · 1.35 V_grid (the 6-pulse rectifier replaces u_dc at
    /// each stage time, [`Stepper::at`]).
    fn drive(&mut self, inputs: &PlantInputs, c: &Coeffs) -> (Drive, bool) {
        let (m_alpha, m_beta, limited) = modulation(inputs.m_a, inputs.m_b, inputs.m_c);
        let duty = inputs.duty_dc.clamp(-1.0, 1.0);
        let d = Drive { m_alpha, m_beta, u_dc: duty * c.v_rect, duty, load_torque: inputs.load_torque };
        (d, limited)
    }

    /// The averaged CSI: n equal exponential-RK4 internal steps (module doc).
    #[inline(never)] // like the switched CSI's: each path compiles best on its own
    fn step_averaged(&mut self, inputs: &PlantInputs, h: f64) {
        let n = substeps(h, self.derived.data(&self.params).step_bound);
        let dt = h / n as f64;
        let c = self.derived.data(&self.params).c;
        let (d, limited) = self.drive(inputs, &c);
        if limited {
            self.limit_count += 1;
        }
        let (data, slot) = self.derived.get(&self.params, dt);
        let (c, a, e) = (&data.c, &data.a, data.etd(slot));
        let event_step = data.event_step;
        let tau0 = self.state.time;
        match self.params.cable_model {
            CableModel::Series => {
                let st = Stepper::<2, Series> { c, d, layout: std::marker::PhantomData, a, event_step };
                let mut x = self.state.series_vector();
                integrate(&st, &mut x, tau0, n, dt, e);
                self.state.load_series(&x);
            }
            CableModel::Pi => {
                let st = Stepper::<4, Pi> { c, d, layout: std::marker::PhantomData, a, event_step };
                let mut x = self.state.pi_vector();
                integrate(&st, &mut x, tau0, n, dt, e);
                self.state.load_pi(&x);
            }
        }
        self.state.m_alpha = d.m_alpha;
        self.state.m_beta = d.m_beta;
        self.state.m_limited = limited;
    }

    /// The switched CSI: [`integrate_switched`] on the state vector of the cable model;
    /// `on_piece` sees every RK4 piece (start, length, switching vector).
    #[inline(never)] // its own function: inlined into the averaged path's caller it compiles worse
    fn step_switched(&mut self, inputs: &PlantInputs, h: f64, on_piece: impl FnMut(f64, f64, (f64, f64))) {
        let (m_alpha, m_beta, limited) = switched_modulation(inputs.m_a, inputs.m_b, inputs.m_c);
        if limited {
            self.limit_count += 1;
        }
        let data = self.derived.data(&self.params);
        let (c, a, event_step, piece) = (&data.c, &data.a, data.event_step, data.switched_step);
        let vectors = &data.vectors;
        let duty = inputs.duty_dc.clamp(-1.0, 1.0);
        // The vector the previous step ended on, until a segment is integrated.
        let (s_alpha, s_beta) = (self.state.m_alpha, self.state.m_beta);
        let d =
            Drive { m_alpha: s_alpha, m_beta: s_beta, u_dc: duty * c.v_rect, duty, load_torque: inputs.load_torque };
        let state = &mut self.state;
        let span = (state.time, h);
        let (t_sw, mut sw) = (self.params.t_sw, state.switching);
        let slack = boundary_slack(t_sw, state.time + h, state.sample + 1);
        let sw = &mut sw;
        let m = (m_alpha, m_beta);
        let s = match self.params.cable_model {
            CableModel::Series => {
                let st = Stepper::<2, Series> { c, d, layout: std::marker::PhantomData, a, event_step };
                let mut x = state.series_vector();
                let s = integrate_switched(&st, vectors, &mut x, sw, m, span, (t_sw, slack), piece, on_piece);
                state.load_series(&x);
                s
            }
            CableModel::Pi => {
                let st = Stepper::<4, Pi> { c, d, layout: std::marker::PhantomData, a, event_step };
                let mut x = state.pi_vector();
                let s = integrate_switched(&st, vectors, &mut x, sw, m, span, (t_sw, slack), piece, on_piece);
                state.load_pi(&x);
                s
            }
        };
        state.switching = *sw;
        (state.m_alpha, state.m_beta) = s;
        state.m_limited = limited;
    }

    /// The rectifier voltage v_rect (V) at elapsed time τ (for the tests).
    #[cfg(test)]
    pub(super) fn rectifier_voltage(&self, tau: f64) -> f64 {
        let c = Coeffs::new(&self.params);
        if c.six_pulse { six_pulse_voltage(&c, tau) } else { c.v_rect }
    }

    /// [`Plant::try_step`] of the switched CSI with finite inputs, returning every RK4
    /// piece (start, length, switching vector), for the tests.
    #[cfg(test)]
    pub(super) fn step_switched_pieces(&mut self, inputs: &PlantInputs, h: f64) -> Vec<(f64, f64, (f64, f64))> {
        let mut pieces = Vec::new();
        self.step_switched(inputs, h, |tau, len, s| pieces.push((tau, len, s)));
        self.state.time += h;
        self.state.sample += 1;
        pieces
    }
}
