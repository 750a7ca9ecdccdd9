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
//! Owns: [`Plant`], [`PlantInputs`], [`PlantOutputs`], the regimes and the derivative
//! functions. Must not touch: FMI (the model bindings call [`Plant::try_step`] and
//! [`Plant::outputs`]), the controller, parameter validation rules (in `params.rs`).

use super::network::{Block, EtdCoeffs, network_matrix, network_size};
use super::params::{CableModel, InverterModel, PlantError, PlantParams, RectifierModel};
use super::sensors::{Calibration, Channel, SampleKey, measure};
use super::state::{I_DC, IM_A, IM_B, IS_A, IS_B, PSI_A, PSI_B, PlantState, THETA, V_A, V_B, VM_A, VM_B, W_M};
use super::switching::{Dwell, SEGMENTS, Switching, VECTORS, switch_vector};
use serde::{Deserialize, Serialize};
use std::f64::consts::{FRAC_PI_3, FRAC_PI_6, PI, SQRT_2, TAU};
use switched::{VectorCoeffs, integrate_switched};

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

/// Coefficients derived from the parameters, computed once per [`Plant::step`].
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    /// v_rect = 1.35 V_grid (constant rectifier).
    v_rect: f64,
    /// The 6-pulse rectifier: its peak √2 V_grid and the grid's angular frequency 2π f_grid.
    six_pulse: bool,
    v_peak: f64,
    omega_grid: f64,
    r_dc: f64,
    inv_l_dc: f64,
    /// 1/C_o (series cable) or 1/(C_o + C_c/2) (π cable: sending-end half lumped with C_o).
    inv_c_node: f64,
    /// 1/L of the motor branch the back-EMF drives: 1/(L_c + L_s) (series) or 1/L_s (π).
    inv_l_motor: f64,
    /// P (pole pairs) and 1.5 P, so T_e = 1.5 P (ψ_α i_β − ψ_β i_α).
    p: f64,
    k_t: f64,
    psi_f: f64,
    /// 1/ψ_f²
    inv_psi_f2: f64,
    inv_j: f64,
    b: f64,
    k_pump: f64,
    t_break: f64,
}

impl Coeffs {
    fn new(p: &PlantParams) -> Coeffs {
        let pole_pairs = f64::from(p.pole_pairs);
        let (c_node, l_motor) = match p.cable_model {
            CableModel::Series => (p.c_o, p.l_c + p.l_s),
            CableModel::Pi => (p.c_o + 0.5 * p.c_c, p.l_s), // C_c/2 at each end
        };
        Coeffs {
            v_rect: RECTIFIER_GAIN * p.v_grid,
            six_pulse: p.rectifier_model == RectifierModel::SixPulse,
            v_peak: SQRT_2 * p.v_grid,
            omega_grid: TAU * p.f_grid,
            r_dc: p.r_dc,
            inv_l_dc: 1.0 / p.l_dc,
            inv_c_node: 1.0 / c_node,
            inv_l_motor: 1.0 / l_motor,
            p: pole_pairs,
            k_t: POWER_FACTOR * pole_pairs,
            psi_f: p.psi_f,
            inv_psi_f2: 1.0 / (p.psi_f * p.psi_f),
            inv_j: 1.0 / p.j,
            b: p.b,
            k_pump: p.k_pump,
            t_break: p.t_break,
        }
    }
}

/// The inputs as they act during a communication step.
#[derive(Clone, Copy, Debug)]
struct Drive {
    /// Applied modulation m_αβ (common mode removed, |m| ≤ 1).
    m_alpha: f64,
    m_beta: f64,
    /// duty_dc · v_rect (V), at the time the drive is evaluated at ([`Stepper::at`]).
    u_dc: f64,
    /// duty_dc, clamped to [−1, 1].
    duty: f64,
    /// load_torque (N·m).
    load_torque: f64,
}

/// Stick/slip regime of the rotor, held through a piece of integration.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Motion {
    /// ω_m = 0 and held: |T_e − load_torque| ≤ T_break.
    Stuck,
    /// Turning (or breaking away) in the direction `sign` (±1), which T_break opposes.
    Slipping { sign: f64 },
}

/// State of the DC-link diodes, held through a piece of integration.
#[derive(Clone, Copy, Debug, PartialEq)]
enum Diodes {
    /// i_dc ≥ 0 flows: L_dc di_dc/dt = duty_dc v_rect − v_inv − R_dc i_dc.
    Conducting,
    /// i_dc = 0 and held: the drive duty_dc v_rect − v_inv is ≤ 0.
    Blocking,
}

#[derive(Clone, Copy, Debug, PartialEq)]
struct Regime {
    motion: Motion,
    diodes: Diodes,
}

/// Where the network states of one cable model sit in the state vector (compile-time, so
/// the integrator's indexing is free): per axis the block z = (v, i_s[, v_m, i_m]) of
/// `network.rs`, and the motor current (α, β).
trait Layout<const M: usize> {
    /// Network block of the α axis.
    const ALPHA: [usize; M];
    /// Network block of the β axis.
    const BETA: [usize; M];
    /// The motor current (α, β), which the back-EMF drives and the torque comes from.
    const I_MOTOR: (usize, usize);
    /// Positions in the block that the forcing reaches: the filter node (i_w) and the
    /// motor branch (e).
    const FORCED: [usize; 2];
    /// The entries of the network matrix that may be nonzero ([`network_matrix`]).
    const PATTERN: [[bool; M]; M];
}

/// Series cable: z = (v, i_s); the motor current is i_s.
struct Series;
impl Layout<2> for Series {
    const ALPHA: [usize; 2] = [V_A, IS_A];
    const BETA: [usize; 2] = [V_B, IS_B];
    const I_MOTOR: (usize, usize) = (IS_A, IS_B);
    const FORCED: [usize; 2] = [0, 1];
    const PATTERN: [[bool; 2]; 2] = [[false, true], [true, true]];
}

/// π cable: z = (v, i_s, v_m, i_m); the motor current is i_m.
struct Pi;
impl Layout<4> for Pi {
    const ALPHA: [usize; 4] = [V_A, IS_A, VM_A, IM_A];
    const BETA: [usize; 4] = [V_B, IS_B, VM_B, IM_B];
    const I_MOTOR: (usize, usize) = (IM_A, IM_B);
    const FORCED: [usize; 2] = [0, 3];
    const PATTERN: [[bool; 4]; 4] = [
        [false, true, false, false],
        [true, true, true, false],
        [false, true, false, true],
        [false, false, true, true],
    ];
}

/// v_inv = 1.5 (m_α v_α + m_β v_β).
#[inline(always)]
fn v_inv(d: &Drive, x: &[f64]) -> f64 {
    POWER_FACTOR * (d.m_alpha * x[V_A] + d.m_beta * x[V_B])
}

/// T_e = 1.5 P ψ_f i_q = 1.5 P (ψ_α i_m,β − ψ_β i_m,α).
#[inline(always)]
fn torque<const M: usize, L: Layout<M>>(c: &Coeffs, x: &[f64]) -> f64 {
    c.k_t * (x[PSI_A] * x[L::I_MOTOR.1] - x[PSI_B] * x[L::I_MOTOR.0])
}

/// The explicit (nonlinear) part of the state derivative: everything but the network's
/// linear terms `A z` (which `network.rs` holds).
#[inline(always)]
fn forcing<const N: usize, const M: usize, L: Layout<M>>(c: &Coeffs, d: &Drive, r: Regime, x: &[f64; N]) -> [f64; N] {
    let mut f = [0.0; N];
    forcing_into::<N, M, L>(c, d, r, x, &mut f);
    f
}

/// [`forcing`] into `f`, whose entries outside the forced ones must be 0.
#[inline(always)]
fn forcing_into<const N: usize, const M: usize, L: Layout<M>>(
    c: &Coeffs,
    d: &Drive,
    r: Regime,
    x: &[f64; N],
    f: &mut [f64; N],
) {
    // DC link: L_dc di_dc/dt = duty_dc v_rect − v_inv − R_dc i_dc; CSI: i_w = m_αβ i_dc.
    if r.diodes == Diodes::Conducting {
        let i_dc = x[I_DC];
        f[I_DC] = (d.u_dc - v_inv(d, x) - c.r_dc * i_dc) * c.inv_l_dc;
        // C_node dv/dt = i_w − i_s (the −i_s is in A)
        f[V_A] = d.m_alpha * i_dc * c.inv_c_node;
        f[V_B] = d.m_beta * i_dc * c.inv_c_node;
    } else {
        (f[I_DC], f[V_A], f[V_B]) = (0.0, 0.0, 0.0);
    }
    let omega_m = x[W_M];
    // ω_e = P ω_m; e_αβ = ω_e ψ_f (−sin θ_e, cos θ_e) = ω_e (−ψ_β, ψ_α) = dψ/dt
    let omega_e = c.p * omega_m;
    let e_alpha = -omega_e * x[PSI_B];
    let e_beta = omega_e * x[PSI_A];
    // L_motor di_m/dt = … − e (the rest is in A)
    f[L::I_MOTOR.0] = -e_alpha * c.inv_l_motor;
    f[L::I_MOTOR.1] = -e_beta * c.inv_l_motor;
    // J dω_m/dt = T_e − T_load − B ω_m, T_load = k_pump ω_m|ω_m| + T_break sign + load_torque
    if let Motion::Slipping { sign } = r.motion {
        let t_load = c.k_pump * omega_m * omega_m.abs() + c.t_break * sign + d.load_torque;
        f[W_M] = (torque::<M, L>(c, x) - t_load - c.b * omega_m) * c.inv_j;
    } else {
        f[W_M] = 0.0;
    }
    // dψ/dt = ω_e (−ψ_β, ψ_α); dθ_e/dt = ω_e
    f[PSI_A] = e_alpha;
    f[PSI_B] = e_beta;
    f[THETA] = omega_e;
}

/// The full state derivative: forcing plus the network's A z on both axes.
#[inline(always)]
fn derivative<const N: usize, const M: usize, L: Layout<M>>(
    c: &Coeffs,
    d: &Drive,
    r: Regime,
    a: &Block,
    x: &[f64; N],
) -> [f64; N] {
    let mut f = forcing::<N, M, L>(c, d, r, x);
    // both axes at once (each lane in the order of `mat_vec`)
    let az = mat_vec_pairs(a, &gather_pairs::<N, M, L>(x));
    for (k, azk) in az.iter().enumerate() {
        f[L::ALPHA[k]] += azk[0];
        f[L::BETA[k]] += azk[1];
    }
    f
}

/// The states outside the filter/cable network (both cable models): integrated by the
/// classic RK4 stages of [`etd_rk4`], the network's by its exponential.
const SLOW: [usize; 5] = [I_DC, W_M, PSI_A, PSI_B, THETA];

/// x + a·k on the [`SLOW`] states (the network's are set by the caller).
#[inline(always)]
fn slow_axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut y = *x;
    for i in SLOW {
        y[i] += a * k[i];
    }
    y
}

/// x + a·k, element-wise.
#[inline(always)]
fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
    let mut y = *x;
    for (yi, ki) in y.iter_mut().zip(k) {
        *yi += a * ki;
    }
    y
}

/// One classic RK4 step of size dt (the event pieces and the switched CSI's segments);
/// `f(τ, x)` is the derivative at the stage time offset τ (0, dt/2, dt/2, dt).
#[inline(always)]
fn rk4<const N: usize>(x: &[f64; N], dt: f64, f: impl Fn(f64, &[f64; N]) -> [f64; N]) -> [f64; N] {
    let half = 0.5 * dt;
    let k1 = f(0.0, x);
    let k2 = f(half, &axpy(x, half, &k1));
    let k3 = f(half, &axpy(x, half, &k2));
    let k4 = f(dt, &axpy(x, dt, &k3));
    let sixth = dt / 6.0;
    let mut y = *x;
    for i in 0..N {
        // x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
        y[i] += sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    y
}

/// One network quantity on both axes (α, β): the two axes share every matrix, so each
/// product is computed for both at once (two lanes of one vector register).
type Pair = [f64; 2];

/// The network block z of both axes.
#[inline(always)]
fn gather_pairs<const N: usize, const M: usize, L: Layout<M>>(x: &[f64; N]) -> [Pair; M] {
    let mut z = [[0.0; 2]; M];
    for (k, zk) in z.iter_mut().enumerate() {
        *zk = [x[L::ALPHA[k]], x[L::BETA[k]]];
    }
    z
}

/// Write the network block z of both axes into the state vector.
#[inline(always)]
fn scatter_pairs<const N: usize, const M: usize, L: Layout<M>>(y: &mut [f64; N], z: &[Pair; M]) {
    for (k, zk) in z.iter().enumerate() {
        (y[L::ALPHA[k]], y[L::BETA[k]]) = (zk[0], zk[1]);
    }
}

/// z ↦ A z on the top-left M×M block, both axes.
#[inline(always)]
fn mat_vec_pairs<const M: usize>(a: &Block, z: &[Pair; M]) -> [Pair; M] {
    let mut y = [[0.0; 2]; M];
    for (i, yi) in y.iter_mut().enumerate() {
        for (j, zj) in z.iter().enumerate() {
            yi[0] += a[i][j] * zj[0];
            yi[1] += a[i][j] * zj[1];
        }
    }
    y
}

/// A n for a forcing n (both axes) that is zero outside the block positions
/// [`Layout::FORCED`].
#[inline(always)]
fn forced_pairs<const N: usize, const M: usize, L: Layout<M>>(a: &Block, n: &[f64; N]) -> [Pair; M] {
    let mut y = [[0.0; 2]; M];
    for k in L::FORCED {
        let nk = [n[L::ALPHA[k]], n[L::BETA[k]]];
        for (i, yi) in y.iter_mut().enumerate() {
            yi[0] += a[i][k] * nk[0];
            yi[1] += a[i][k] * nk[1];
        }
    }
    y
}

/// u + v, element-wise, both axes.
#[inline(always)]
fn add_pairs<const M: usize>(u: &[Pair; M], v: &[Pair; M]) -> [Pair; M] {
    let mut y = *u;
    for (yk, vk) in y.iter_mut().zip(v) {
        yk[0] += vk[0];
        yk[1] += vk[1];
    }
    y
}

/// One exponential RK4 step (Krogstad's ETDRK4-B, coefficients `e` for this step length
/// `dt`): classic RK4 for the states outside the network ([`SLOW`]), and for the network
/// block z of both axes: a = E½ z + Q n(x), b = a + h φ₂(hA/2) (n(a) − n(x)),
/// c = E z + h φ₁(hA) n(x) + 2h φ₂(hA) (n(b) − n(x)),
/// z⁺ = E z + F₁ n(x) + F₂ (n(a) + n(b)) + F₃ n(c). (Its stages keep their order for the
/// fast lightly damped cable mode better than Cox–Matthews' b = E½ z + Q n(a),
/// c = E½ a + Q (2 n(b) − n(x)); both reduce to classic RK4 for A = 0.) The drive is evaluated at the stage
/// times: `d` at the step's start (n(x)), `d_half` at its middle (n(a), n(b)), `d_end` at its
/// end (n(c)).
#[inline(always)]
#[allow(clippy::too_many_arguments)] // the step's data: state, length, coefficients, drives, regime
fn etd_rk4<const N: usize, const M: usize, L: Layout<M>>(
    x: &[f64; N],
    dt: f64,
    e: &EtdCoeffs,
    c: &Coeffs,
    d: &Drive,
    d_half: &Drive,
    d_end: &Drive,
    r: Regime,
) -> [f64; N] {
    let f = |d: &Drive, s: &[f64; N], out: &mut [f64; N]| forcing_into::<N, M, L>(c, d, r, s, out);
    let half = 0.5 * dt;
    let (mut n_x, mut n_a, mut n_b, mut n_c) = ([0.0; N], [0.0; N], [0.0; N], [0.0; N]);
    f(d, x, &mut n_x);
    let z = gather_pairs::<N, M, L>(x);
    // a = E½ z + Q n(x)
    let mut a = slow_axpy(x, half, &n_x);
    let e_half_z = mat_vec_pairs(&e.e_half, &z);
    let z_a = add_pairs(&e_half_z, &forced_pairs::<N, M, L>(&e.q, &n_x));
    scatter_pairs::<N, M, L>(&mut a, &z_a);
    f(d_half, &a, &mut n_a);
    // b = E½ z + Q n(x) + h φ₂(hA/2) (n(a) − n(x))   (Krogstad)
    let mut b = slow_axpy(x, half, &n_a);
    let (mut n_ax, mut n_bx, mut n_ab) = ([0.0; N], [0.0; N], [0.0; N]);
    for k in L::FORCED {
        for i in [L::ALPHA[k], L::BETA[k]] {
            n_ax[i] = n_a[i] - n_x[i];
        }
    }
    scatter_pairs::<N, M, L>(&mut b, &add_pairs(&z_a, &forced_pairs::<N, M, L>(&e.r2, &n_ax)));
    f(d_half, &b, &mut n_b);
    // c = E z + h φ₁(hA) n(x) + 2h φ₂(hA) (n(b) − n(x))   (Krogstad)
    let mut cc = slow_axpy(x, dt, &n_b);
    for k in L::FORCED {
        for i in [L::ALPHA[k], L::BETA[k]] {
            n_bx[i] = n_b[i] - n_x[i];
            n_ab[i] = n_a[i] + n_b[i];
        }
    }
    let ez = mat_vec_pairs(&e.e, &z);
    let c_net =
        add_pairs(&add_pairs(&ez, &forced_pairs::<N, M, L>(&e.p1, &n_x)), &forced_pairs::<N, M, L>(&e.p2, &n_bx));
    scatter_pairs::<N, M, L>(&mut cc, &c_net);
    f(d_end, &cc, &mut n_c);
    let sixth = dt / 6.0;
    let mut y = *x;
    for i in SLOW {
        // x + dt/6 (n(x) + 2 n(a) + 2 n(b) + n(c))
        y[i] += sixth * (n_x[i] + 2.0 * (n_a[i] + n_b[i]) + n_c[i]);
    }
    // z⁺ = E z + F₁ n(x) + F₂ (n(a) + n(b)) + F₃ n(c)
    let ez_f1 = add_pairs(&ez, &forced_pairs::<N, M, L>(&e.f1, &n_x));
    let with_f2 = add_pairs(&ez_f1, &forced_pairs::<N, M, L>(&e.f2, &n_ab));
    scatter_pairs::<N, M, L>(&mut y, &add_pairs(&with_f2, &forced_pairs::<N, M, L>(&e.f3, &n_c)));
    y
}

/// [`Plant::internal_steps`] with the step bounds `bound` (averaged) and `switched` of
/// `params`.
fn steps_of(params: &PlantParams, bound: f64, switched: f64, h: f64) -> u64 {
    match params.inverter_model {
        InverterModel::Averaged => substeps(h, bound),
        InverterModel::Switched => {
            let boundaries = (SEGMENTS as u64).saturating_mul(substeps(h, params.t_sw) + 1);
            // the 6-pulse rectifier's kinks, 6 per grid period
            let kinks = match params.rectifier_model {
                RectifierModel::Constant => 0,
                RectifierModel::SixPulse => substeps(h * (6.0 * params.f_grid), 1.0) + 1,
            };
            substeps(h, switched).saturating_add(boundaries).saturating_add(kinks)
        }
    }
}

impl PlantParams {
    /// [`Plant::internal_steps`] of a plant with these parameters (for a parameter set not
    /// yet applied, such as a new `R_c`).
    pub fn internal_steps(&self, h: f64) -> u64 {
        steps_of(self, self.internal_step_bound(), self.switched_step_bound(), h)
    }
}

/// Everything one communication step's integration needs.
struct Stepper<'a, const M: usize, L: Layout<M>> {
    c: &'a Coeffs,
    d: Drive,
    layout: std::marker::PhantomData<L>,
    a: &'a Block,
    /// Longest classic-RK4 piece inside an internal step with an event (s).
    event_step: f64,
}

/// 6-pulse rectifier: v_rect(τ) = √2 V_grid cos(mod(2π f_grid τ + π/6, π/3) − π/6), the
/// envelope of the six line-to-line voltages (peak at τ = 0, mean 1.35 V_grid).
///
/// It is evaluated at every stage of every piece, so it is kept cheap: the modulo is
/// x − ⌊x·3/π⌋·π/3 (τ ≥ 0, [`floor_non_negative`]) instead of the exact remainder, which
/// loops over the quotient's bits; and the cosine of the window phase ψ ∈ [−π/6, π/6] is
/// its Taylor polynomial to ψ¹⁰ ([`cos_window`]). The result differs from the exact
/// remainder and cosine by less than 1e-12 (relative: the polynomial's own error) over the
/// first second, and later by the rounding of the phase 2π f_grid τ itself (1e-11 over
/// 100 s, 1e-8 after a day).
#[inline(always)]
fn six_pulse_voltage(c: &Coeffs, tau: f64) -> f64 {
    let x = c.omega_grid * tau + FRAC_PI_6;
    let window = x - floor_non_negative(x * (3.0 / PI)) * FRAC_PI_3;
    c.v_peak * cos_window(window - FRAC_PI_6)
}

/// ⌊y⌋ for 0 ≤ y < 2⁵² by arithmetic alone (the library floor is a function call on the
/// baseline x86-64 target, which has no rounding instruction): adding and subtracting 2⁵²
/// rounds y to the nearest integer, one less when that rounded up.
#[inline(always)]
fn floor_non_negative(y: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let r = (y + TWO_52) - TWO_52;
    // r − 1 when r > y, without a branch (which would be taken at random)
    r - f64::from(u8::from(r > y))
}

/// cos ψ for |ψ| ≤ π/6 (a little beyond is harmless): Σ (−ψ²)ᵏ/(2k)! for k ≤ 5, whose first
/// omitted term ψ¹²/12! is below 1e-12 there.
#[inline(always)]
fn cos_window(psi: f64) -> f64 {
    // Horner in ψ²: 1 − ψ²/2! + ψ⁴/4! − ψ⁶/6! + ψ⁸/8! − ψ¹⁰/10!
    const C: [f64; 6] = [1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];
    let z = psi * psi;
    C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5]))))
}

impl<const M: usize, L: Layout<M>> Stepper<'_, M, L> {
    /// The drive at elapsed time τ: u_dc = duty_dc · v_rect(τ) with the 6-pulse rectifier,
    /// the step's constant drive otherwise.
    #[inline(always)]
    fn at(&self, tau: f64) -> Drive {
        if self.c.six_pulse { Drive { u_dc: self.d.duty * six_pulse_voltage(self.c, tau), ..self.d } } else { self.d }
    }

    /// The regime at the start of a piece at elapsed time τ, from the state (which it may
    /// settle: a non-positive i_dc is set to 0). Stuck while ω_m = 0 and |T_e − load_torque| ≤
    /// T_break, else slipping in the direction of the motion (or of the net torque when
    /// breaking away); conducting while i_dc > 0 or the drive duty v_rect − v_inv is positive.
    fn decide<const N: usize>(&self, x: &mut [f64; N], tau: f64) -> Regime {
        let (c, d) = (self.c, &self.at(tau));
        let omega_m = x[W_M];
        let motion = if c.t_break == 0.0 || omega_m > 0.0 {
            Motion::Slipping { sign: 1.0 } // without stiction the sign does not enter
        } else if omega_m < 0.0 {
            Motion::Slipping { sign: -1.0 }
        } else {
            // Breakaway: stuck while |T_e − load_torque| ≤ T_break.
            let net = torque::<M, L>(c, x) - d.load_torque;
            if net.abs() <= c.t_break { Motion::Stuck } else { Motion::Slipping { sign: net.signum() } }
        };
        if x[I_DC] <= 0.0 {
            x[I_DC] = 0.0; // diodes: i_dc ≥ 0
        }
        let diodes = if x[I_DC] > 0.0 || d.u_dc - v_inv(d, x) > 0.0 { Diodes::Conducting } else { Diodes::Blocking };
        Regime { motion, diodes }
    }

    /// Whether the piece from a state in regime `r` ended at `y`, at elapsed time τ, across
    /// an event.
    fn crossed<const N: usize>(&self, r: Regime, y: &[f64; N], tau: f64) -> bool {
        let (c, d) = (self.c, &self.at(tau));
        let motion = match r.motion {
            // ω_m passed through zero (a zero crossing only matters with stiction)
            Motion::Slipping { sign } => c.t_break > 0.0 && sign * y[W_M] < 0.0,
            // the stuck rotor's net torque passed T_break
            Motion::Stuck => (torque::<M, L>(c, y) - d.load_torque).abs() > c.t_break,
        };
        let diodes = match r.diodes {
            Diodes::Conducting => y[I_DC] < 0.0,
            Diodes::Blocking => d.u_dc - v_inv(d, y) > 0.0,
        };
        motion || diodes
    }

    /// Close a piece that ended at an event or a step boundary: a zero crossing of ω_m (with
    /// stiction) leaves the rotor exactly at rest, and i_dc never goes below 0.
    fn settle<const N: usize>(&self, r: Regime, mut y: [f64; N]) -> [f64; N] {
        if let Motion::Slipping { sign } = r.motion
            && self.c.t_break > 0.0
            && sign * y[W_M] <= 0.0
        {
            y[W_M] = 0.0;
        }
        if y[I_DC] < 0.0 {
            y[I_DC] = 0.0; // diodes: i_dc ≥ 0
        }
        y
    }

    /// One classic RK4 piece of length `len` from elapsed time τ in regime `r`.
    fn rk4_piece<const N: usize>(&self, x: &[f64; N], tau: f64, r: Regime, len: f64) -> [f64; N] {
        if self.c.six_pulse {
            rk4(x, len, |offset, s| derivative::<N, M, L>(self.c, &self.at(tau + offset), r, self.a, s))
        } else {
            rk4(x, len, |_, s| derivative::<N, M, L>(self.c, &self.d, r, self.a, s))
        }
    }

    /// Classic RK4 over [τ, τ + len] in one piece, cut at the events inside it (each located
    /// by bisection on the piece's length to machine precision); `events` counts the events
    /// of the enclosing internal step or segment.
    fn rk4_span<const N: usize>(&self, x: &mut [f64; N], tau: f64, len: f64, events: &mut usize) {
        let (mut left, mut tau) = (len, tau);
        while left > 0.0 {
            let r = self.decide(x, tau);
            let y = self.rk4_piece(x, tau, r, left);
            if *events >= MAX_EVENTS_PER_STEP || !self.crossed(r, &y, tau + left) {
                *x = self.settle(r, y);
                break;
            }
            // Locate the event: the shortest piece that ends across it.
            let (mut lo, mut hi, mut y_hi) = (0.0, left, y);
            for _ in 0..MAX_BISECTIONS {
                let mid = 0.5 * (lo + hi);
                if mid <= lo || mid >= hi {
                    break;
                }
                let y_mid = self.rk4_piece(x, tau, r, mid);
                if self.crossed(r, &y_mid, tau + mid) {
                    (hi, y_hi) = (mid, y_mid);
                } else {
                    lo = mid;
                }
            }
            *x = self.settle(r, y_hi);
            left -= hi;
            tau += hi;
            *events += 1;
        }
    }

    /// One internal step of length `dt` from elapsed time τ: ETDRK4 when no event falls
    /// inside, else classic RK4 in pieces of at most `event_step`, each cut at its events.
    fn internal_step<const N: usize>(&self, x: &mut [f64; N], tau: f64, dt: f64, e: &EtdCoeffs) {
        let mut x0 = *x;
        let r = self.decide(&mut x0, tau);
        let (d, d_half, d_end) = (self.at(tau), self.at(tau + 0.5 * dt), self.at(tau + dt));
        let y = etd_rk4::<N, M, L>(&x0, dt, e, self.c, &d, &d_half, &d_end, r);
        if !self.crossed(r, &y, tau + dt) {
            *x = self.settle(r, y);
            return;
        }
        let pieces = substeps(dt, self.event_step);
        let piece = dt / pieces as f64;
        let mut events = 0;
        for k in 0..pieces {
            self.rk4_span(x, tau + k as f64 * piece, piece, &mut events);
        }
    }
}

/// What the integration derives from the parameters alone — the coefficients, the network
/// matrix, the event piece length and the exponential-integrator coefficients of the last
/// internal step lengths used — so it is not part of the plant's state (not serialized,
/// ignored by `==`, rebuilt on first use).
#[derive(Clone, Debug, Default)]
struct Derived(Option<Box<DerivedData>>);

#[derive(Clone, Debug)]
struct DerivedData {
    c: Coeffs,
    a: Block,
    event_step: f64,
    /// [`PlantParams::internal_step_bound`].
    step_bound: f64,
    /// [`PlantParams::switched_step_bound`].
    switched_step: f64,
    etd: [Option<(u64, EtdCoeffs)>; 2],
    next: usize,
    /// The switched CSI's kernel terms of each switching vector.
    vectors: [VectorCoeffs; VECTORS],
}

impl PartialEq for Derived {
    fn eq(&self, _: &Derived) -> bool {
        true // derived from the parameters, not state
    }
}

impl Derived {
    /// The derived data (computed on first use).
    fn data(&mut self, params: &PlantParams) -> &mut DerivedData {
        self.0.get_or_insert_with(|| {
            let c = Coeffs::new(params);
            Box::new(DerivedData {
                vectors: VectorCoeffs::all(&c),
                c,
                a: network_matrix(params),
                event_step: params.event_step(),
                step_bound: params.internal_step_bound(),
                switched_step: params.switched_step_bound(),
                etd: [None, None],
                next: 0,
            })
        })
    }

    /// The derived data, with the ETD coefficients for internal steps of length `dt`
    /// (computed on a miss) as the second element.
    fn get(&mut self, params: &PlantParams, dt: f64) -> (&DerivedData, usize) {
        self.data(params);
        let Some(data) = self.0.as_deref_mut() else { unreachable!("Derived::data fills it") };
        let key = dt.to_bits();
        let slot = match data.etd.iter().position(|e| e.is_some_and(|(k, _)| k == key)) {
            Some(slot) => slot,
            None => {
                let e = EtdCoeffs::new(&data.a, network_size(params.cable_model), dt);
                let slot = data.next;
                data.etd[slot] = Some((key, e));
                data.next = (slot + 1) % data.etd.len();
                slot
            }
        };
        (data, slot)
    }
}

impl DerivedData {
    fn etd(&self, slot: usize) -> &EtdCoeffs {
        match &self.etd[slot] {
            Some((_, e)) => e,
            None => unreachable!("Derived::get fills the slot it returns"),
        }
    }
}

/// Keep |ψ| = ψ_f (the rotation is integrated to 5th order; this removes the drift), after
/// every internal step or piece, so the trajectory does not depend on how the importer groups
/// them into communication steps.
#[inline(always)]
fn renormalize_flux<const N: usize>(c: &Coeffs, x: &mut [f64; N]) {
    let scale = c.psi_f / (x[PSI_A] * x[PSI_A] + x[PSI_B] * x[PSI_B]).sqrt();
    x[PSI_A] *= scale;
    x[PSI_B] *= scale;
}

/// Run `n` internal steps of length `dt` on the state vector `x`, from elapsed time τ₀.
fn integrate<const N: usize, const M: usize, L: Layout<M>>(
    st: &Stepper<'_, M, L>,
    x: &mut [f64; N],
    tau0: f64,
    n: u64,
    dt: f64,
    e: &EtdCoeffs,
) {
    for k in 0..n {
        st.internal_step(x, tau0 + k as f64 * dt, dt, e);
        renormalize_flux(st.c, x);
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

    /// Outputs from the state only (no direct feedthrough from the inputs), the measurements
    /// i_a … v_c, i_dc through the sensors, y = ADC((1 + g)·x + o + σ·n) per channel: the
    /// channel's `gain_error_*` g and `offset_*` o, noise of standard deviation `noise_i`,
    /// `noise_v` (sample [`Plant::sample`] of each channel), then the `adc_bits` ADC over
    /// ±`i_fs`, ±`v_fs` (`sensors.rs`). The true quantities (theta_e, speed, torque, i_d,
    /// i_q), v_dc and m_limited are exact.
    pub fn outputs(&self) -> PlantOutputs {
        let o = self.ideal_outputs();
        let p = &self.params;
        if p.ideal_sensors() {
            return o; // what the sensors give then, bit for bit
        }
        let (key, bits) = (SampleKey::new(p.noise_seed, self.state.sample), p.adc_bits);
        let cal = |gain_error, offset| Calibration { gain_error, offset };
        // y = ADC((1 + g)·x + o + σ·n)
        let current =
            |x: f64, ch: Channel, cal: Calibration| measure(x, cal, p.noise_i, || key.gaussian(ch), p.i_fs, bits);
        let voltage =
            |x: f64, ch: Channel, cal: Calibration| measure(x, cal, p.noise_v, || key.gaussian(ch), p.v_fs, bits);
        PlantOutputs {
            i_a: current(o.i_a, Channel::IA, cal(p.gain_error_i_a, p.offset_i_a)),
            i_b: current(o.i_b, Channel::IB, cal(p.gain_error_i_b, p.offset_i_b)),
            i_c: current(o.i_c, Channel::IC, cal(p.gain_error_i_c, p.offset_i_c)),
            v_a: voltage(o.v_a, Channel::VA, cal(p.gain_error_v_a, p.offset_v_a)),
            v_b: voltage(o.v_b, Channel::VB, cal(p.gain_error_v_b, p.offset_v_b)),
            v_c: voltage(o.v_c, Channel::VC, cal(p.gain_error_v_c, p.offset_v_c)),
            i_dc: current(o.i_dc, Channel::IDc, cal(p.gain_error_i_dc, p.offset_i_dc)),
            ..o
        }
    }

    /// The measurement sample the outputs carry: the number of steps taken since
    /// [`Plant::new`] (the initial outputs carry sample 0).
    pub fn sample(&self) -> u64 {
        self.state.sample
    }

    /// The outputs without the sensors (no noise, no quantization): the state's values.
    pub fn ideal_outputs(&self) -> PlantOutputs {
        let s = &self.state;
        let p = &self.params;
        // Motor current: i_s for the series cable, i_m behind the motor-end C_c/2 for π.
        let (i_m_alpha, i_m_beta) = match p.cable_model {
            CableModel::Series => (s.i_s_alpha, s.i_s_beta),
            CableModel::Pi => (s.i_m_alpha, s.i_m_beta),
        };
        // Park with ψ/ψ_f = (cos θ_e, sin θ_e): i_d = i_α cos + i_β sin, i_q = −i_α sin + i_β cos.
        let i_d = (i_m_alpha * s.psi_alpha + i_m_beta * s.psi_beta) / p.psi_f;
        let i_q = (i_m_beta * s.psi_alpha - i_m_alpha * s.psi_beta) / p.psi_f;
        let (i_a, i_b, i_c) = inverse_clarke(s.i_s_alpha, s.i_s_beta);
        let (v_a, v_b, v_c) = inverse_clarke(s.v_alpha, s.v_beta);
        PlantOutputs {
            i_a,
            i_b,
            i_c,
            v_a,
            v_b,
            v_c,
            i_dc: s.i_dc,
            theta_e: wrap_angle(s.theta_e),
            // n = ω_m · 60/(2π)
            speed: s.omega_m * SECONDS_PER_MINUTE / TAU,
            // T_e = 1.5 P ψ_f i_q
            torque: POWER_FACTOR * f64::from(p.pole_pairs) * p.psi_f * i_q,
            i_d,
            i_q,
            // v_inv = 1.5 (m_α v_α + m_β v_β)
            v_dc: POWER_FACTOR * (s.m_alpha * s.v_alpha + s.m_beta * s.v_beta),
            m_limited: s.m_limited,
        }
    }

    /// Whether |m_αβ| had to be limited to 1 during the last step (as
    /// [`PlantOutputs::m_limited`], without computing the outputs).
    pub fn m_limited(&self) -> bool {
        self.state.m_limited
    }

    /// Whether every state variable is finite (a step can only lose that by overflow).
    pub fn state_is_finite(&self) -> bool {
        let s = &self.state;
        [
            s.i_dc,
            s.v_alpha,
            s.v_beta,
            s.i_s_alpha,
            s.i_s_beta,
            s.v_m_alpha,
            s.v_m_beta,
            s.i_m_alpha,
            s.i_m_beta,
            s.omega_m,
            s.psi_alpha,
            s.psi_beta,
            s.theta_e,
        ]
        .iter()
        .all(|x| x.is_finite())
    }

    /// Count of steps in which the modulation had to be limited since [`Plant::new`].
    pub fn limit_count(&self) -> u64 {
        self.limit_count
    }
}

/// Inverse Clarke: x_a = x_α, x_b = −x_α/2 + √3/2 x_β, x_c = −x_α/2 − √3/2 x_β.
fn inverse_clarke(x_alpha: f64, x_beta: f64) -> (f64, f64, f64) {
    let half_alpha = 0.5 * x_alpha;
    let k_beta = 0.5 * SQRT_3 * x_beta;
    (x_alpha, -half_alpha + k_beta, -half_alpha - k_beta)
}

#[cfg(test)]
mod layout_tests {
    use super::super::state::{N_PI, N_SERIES};
    use super::*;

    /// Every state is integrated exactly once per stage: by the classic RK4 part ([`SLOW`])
    /// or by the network exponential of one axis.
    fn partition<const M: usize, L: Layout<M>>(n: usize) {
        let mut seen = vec![0; n];
        for i in SLOW.iter().chain(&L::ALPHA).chain(&L::BETA) {
            seen[*i] += 1;
        }
        assert!(seen.iter().all(|&c| c == 1), "{seen:?}");
    }

    #[test]
    fn slow_and_network_states_partition_the_state_vector_of_both_cables() {
        partition::<2, Series>(N_SERIES);
        partition::<4, Pi>(N_PI);
    }
}
