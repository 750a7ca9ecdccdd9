//! The averaged CSI-fed PMSM drive of DESIGN.md §3: inputs, outputs, the state equations of
//! both cable models and the fixed-step RK4 integration with diode and breakaway logic.
//!
//! Owns: [`Plant`], [`PlantInputs`], [`PlantOutputs`] and the derivative functions.
//! Must not touch: FMI (the model bindings call [`Plant::step`] and [`Plant::outputs`]),
//! the controller, parameter validation rules (in `params.rs`).

use super::params::{CableModel, PlantError, PlantParams};
use super::state::{
    I_DC, IM_A, IM_B, IS_A, IS_B, N_PI, N_SERIES, PSI_A, PSI_B, PlantState, THETA, V_A, V_B, VM_A, VM_B, W_M,
};
use serde::{Deserialize, Serialize};
use std::f64::consts::TAU;

/// Ideal 6-pulse diode rectifier: v_rect = 1.35 V_grid (3√2/π of the line rms voltage).
const RECTIFIER_GAIN: f64 = 1.35;
/// Amplitude-invariant αβ power factor: p = 1.5 (v_α i_α + v_β i_β).
const POWER_FACTOR: f64 = 1.5;
/// √3, for the Clarke transform.
const SQRT_3: f64 = 1.732_050_807_568_877_2;
/// Seconds per minute, for rpm.
const SECONDS_PER_MINUTE: f64 = 60.0;
/// Relative slack when counting internal steps, so that h = k·h_max computed in floating
/// point (e.g. 1e-4 / 1e-6 = 100.00000000000001) gives k steps, not k + 1. An internal step
/// may therefore exceed h_max by at most this fraction.
const SUBSTEP_SLACK: f64 = 1e-9;

pub(super) use csifoc_angle::wrap as wrap_angle;

/// Number of equal internal steps for a step h: n = ceil(h / h_max) (at least 1), with
/// h / h_max reduced by [`SUBSTEP_SLACK`] so rounding cannot add a step.
pub(super) fn substeps(h: f64, h_max: f64) -> u64 {
    ((h / h_max) * (1.0 - SUBSTEP_SLACK)).ceil().max(1.0) as u64
}

/// Inputs held constant over one [`Plant::step`] (zero-order hold).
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

/// Surface measurements, then true quantities for verification (DESIGN.md §3 outputs).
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

/// Coefficients derived from the parameters, computed once per [`Plant::step`].
#[derive(Clone, Copy, Debug)]
struct Coeffs {
    /// v_rect = 1.35 V_grid.
    v_rect: f64,
    r_dc: f64,
    inv_l_dc: f64,
    /// 1/C_o (series cable) or 1/(C_o + C_c/2) (π cable: sending-end half lumped with C_o).
    inv_c_node: f64,
    /// Series cable: 1/(L_c + L_s) and R_c + R_s.
    inv_l_loop: f64,
    r_loop: f64,
    /// π cable: 1/L_c, R_c, 2/C_c, 1/L_s, R_s.
    inv_l_c: f64,
    r_c: f64,
    inv_c_m: f64,
    inv_l_s: f64,
    r_s: f64,
    /// P (pole pairs) and 1.5 P, so T_e = 1.5 P (ψ_α i_β − ψ_β i_α).
    p: f64,
    k_t: f64,
    psi_f: f64,
    inv_j: f64,
    b: f64,
    k_pump: f64,
    t_break: f64,
}

impl Coeffs {
    fn new(p: &PlantParams) -> Coeffs {
        let pole_pairs = f64::from(p.pole_pairs);
        let half_c_c = 0.5 * p.c_c; // π section: C_c/2 at each end
        let c_node = match p.cable_model {
            CableModel::Series => p.c_o,
            CableModel::Pi => p.c_o + half_c_c,
        };
        let inv_c_m = if half_c_c > 0.0 { 1.0 / half_c_c } else { 0.0 };
        Coeffs {
            v_rect: RECTIFIER_GAIN * p.v_grid,
            r_dc: p.r_dc,
            inv_l_dc: 1.0 / p.l_dc,
            inv_c_node: 1.0 / c_node,
            inv_l_loop: 1.0 / (p.l_c + p.l_s),
            r_loop: p.r_c + p.r_s,
            inv_l_c: 1.0 / p.l_c,
            r_c: p.r_c,
            inv_c_m,
            inv_l_s: 1.0 / p.l_s,
            r_s: p.r_s,
            p: pole_pairs,
            k_t: POWER_FACTOR * pole_pairs,
            psi_f: p.psi_f,
            inv_j: 1.0 / p.j,
            b: p.b,
            k_pump: p.k_pump,
            t_break: p.t_break,
        }
    }
}

/// What drives one internal step: the held inputs and the breakaway decision.
#[derive(Clone, Copy, Debug)]
struct Drive {
    /// Applied modulation m_αβ (common mode removed, |m| ≤ 1).
    m_alpha: f64,
    m_beta: f64,
    /// duty_dc · v_rect (V).
    u_dc: f64,
    /// load_torque (N·m).
    load_torque: f64,
    /// false while the rotor is stuck (ω_m = 0 and |T_e − load_torque| ≤ T_break).
    free: bool,
    /// sign(ω_m) to use in T_load while ω_m = 0 during breakaway: sign(T_e − load_torque),
    /// so that T_break opposes the net drive torque.
    break_sign: f64,
}

/// DC link and CSI, shared by both cables. Returns (di_dc/dt, i_w,α, i_w,β).
#[inline(always)]
fn dc_link(c: &Coeffs, d: &Drive, i_dc: f64, v_alpha: f64, v_beta: f64) -> (f64, f64, f64) {
    let i_dc_on = i_dc.max(0.0); // diodes: no reverse DC current
    // v_inv = 1.5 (m_α v_α + m_β v_β)
    let v_inv = POWER_FACTOR * (d.m_alpha * v_alpha + d.m_beta * v_beta);
    // L_dc di_dc/dt = duty_dc v_rect − v_inv − R_dc i_dc
    let mut di_dc = (d.u_dc - v_inv - c.r_dc * i_dc_on) * c.inv_l_dc;
    if i_dc <= 0.0 && di_dc <= 0.0 {
        di_dc = 0.0; // diodes block: i_dc held at 0
    }
    // i_w = m_αβ i_dc
    (di_dc, d.m_alpha * i_dc_on, d.m_beta * i_dc_on)
}

/// Mechanics: dω_m/dt from J dω_m/dt = T_e − T_load − B ω_m (0 while stuck).
#[inline(always)]
fn mechanics(c: &Coeffs, d: &Drive, omega_m: f64, t_e: f64) -> f64 {
    if !d.free {
        return 0.0;
    }
    let sign = if omega_m > 0.0 {
        1.0
    } else if omega_m < 0.0 {
        -1.0
    } else {
        d.break_sign
    };
    // T_load = k_pump ω_m|ω_m| + T_break sign(ω_m) + load_torque
    let t_load = c.k_pump * omega_m * omega_m.abs() + c.t_break * sign + d.load_torque;
    (t_e - t_load - c.b * omega_m) * c.inv_j
}

/// State derivative, series cable: (L_c + L_s) di_s/dt = v − (R_c + R_s) i_s − e.
#[inline(always)]
fn deriv_series(c: &Coeffs, d: &Drive, x: &[f64; N_SERIES]) -> [f64; N_SERIES] {
    let (v_alpha, v_beta) = (x[V_A], x[V_B]);
    let (i_s_alpha, i_s_beta) = (x[IS_A], x[IS_B]);
    let (psi_alpha, psi_beta) = (x[PSI_A], x[PSI_B]);
    let omega_m = x[W_M];
    let (di_dc, i_w_alpha, i_w_beta) = dc_link(c, d, x[I_DC], v_alpha, v_beta);
    // ω_e = P ω_m; e_αβ = ω_e ψ_f (−sin θ_e, cos θ_e) = ω_e (−ψ_β, ψ_α) = dψ/dt
    let omega_e = c.p * omega_m;
    let e_alpha = -omega_e * psi_beta;
    let e_beta = omega_e * psi_alpha;
    // T_e = 1.5 P ψ_f i_q = 1.5 P (ψ_α i_β − ψ_β i_α)
    let t_e = c.k_t * (psi_alpha * i_s_beta - psi_beta * i_s_alpha);
    let mut dx = [0.0; N_SERIES];
    dx[I_DC] = di_dc;
    // C_o dv/dt = i_w − i_s
    dx[V_A] = (i_w_alpha - i_s_alpha) * c.inv_c_node;
    dx[V_B] = (i_w_beta - i_s_beta) * c.inv_c_node;
    // (L_c + L_s) di_s/dt = v − (R_c + R_s) i_s − e
    dx[IS_A] = (v_alpha - c.r_loop * i_s_alpha - e_alpha) * c.inv_l_loop;
    dx[IS_B] = (v_beta - c.r_loop * i_s_beta - e_beta) * c.inv_l_loop;
    dx[W_M] = mechanics(c, d, omega_m, t_e);
    // dψ/dt = ω_e (−ψ_β, ψ_α); dθ_e/dt = ω_e
    dx[PSI_A] = e_alpha;
    dx[PSI_B] = e_beta;
    dx[THETA] = omega_e;
    dx
}

/// State derivative, π cable (C_c/2 at each end of the series R_c, L_c).
#[inline(always)]
fn deriv_pi(c: &Coeffs, d: &Drive, x: &[f64; N_PI]) -> [f64; N_PI] {
    let (v_alpha, v_beta) = (x[V_A], x[V_B]);
    let (i_s_alpha, i_s_beta) = (x[IS_A], x[IS_B]);
    let (v_m_alpha, v_m_beta) = (x[VM_A], x[VM_B]);
    let (i_m_alpha, i_m_beta) = (x[IM_A], x[IM_B]);
    let (psi_alpha, psi_beta) = (x[PSI_A], x[PSI_B]);
    let omega_m = x[W_M];
    let (di_dc, i_w_alpha, i_w_beta) = dc_link(c, d, x[I_DC], v_alpha, v_beta);
    // ω_e = P ω_m; e_αβ = ω_e (−ψ_β, ψ_α) = dψ/dt
    let omega_e = c.p * omega_m;
    let e_alpha = -omega_e * psi_beta;
    let e_beta = omega_e * psi_alpha;
    // T_e = 1.5 P (ψ_α i_m,β − ψ_β i_m,α), from the motor current
    let t_e = c.k_t * (psi_alpha * i_m_beta - psi_beta * i_m_alpha);
    let mut dx = [0.0; N_PI];
    dx[I_DC] = di_dc;
    // (C_o + C_c/2) dv/dt = i_w − i_s
    dx[V_A] = (i_w_alpha - i_s_alpha) * c.inv_c_node;
    dx[V_B] = (i_w_beta - i_s_beta) * c.inv_c_node;
    // L_c di_s/dt = v − R_c i_s − v_m
    dx[IS_A] = (v_alpha - c.r_c * i_s_alpha - v_m_alpha) * c.inv_l_c;
    dx[IS_B] = (v_beta - c.r_c * i_s_beta - v_m_beta) * c.inv_l_c;
    // (C_c/2) dv_m/dt = i_s − i_m
    dx[VM_A] = (i_s_alpha - i_m_alpha) * c.inv_c_m;
    dx[VM_B] = (i_s_beta - i_m_beta) * c.inv_c_m;
    // L_s di_m/dt = v_m − R_s i_m − e
    dx[IM_A] = (v_m_alpha - c.r_s * i_m_alpha - e_alpha) * c.inv_l_s;
    dx[IM_B] = (v_m_beta - c.r_s * i_m_beta - e_beta) * c.inv_l_s;
    dx[W_M] = mechanics(c, d, omega_m, t_e);
    // dψ/dt = ω_e (−ψ_β, ψ_α); dθ_e/dt = ω_e
    dx[PSI_A] = e_alpha;
    dx[PSI_B] = e_beta;
    dx[THETA] = omega_e;
    dx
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

/// One classic RK4 step of size dt.
#[inline(always)]
fn rk4<const N: usize>(x: &[f64; N], dt: f64, f: impl Fn(&[f64; N]) -> [f64; N]) -> [f64; N] {
    let half = 0.5 * dt;
    let k1 = f(x);
    let k2 = f(&axpy(x, half, &k1));
    let k3 = f(&axpy(x, half, &k2));
    let k4 = f(&axpy(x, dt, &k3));
    let sixth = dt / 6.0;
    let mut y = *x;
    for i in 0..N {
        // x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
        y[i] += sixth * (k1[i] + 2.0 * (k2[i] + k3[i]) + k4[i]);
    }
    y
}

/// `n` internal steps of size `dt`, deciding stuck/free at the start of each from the state.
/// `im` are the indices of the motor current (α, β) in `x`.
#[inline(always)]
fn integrate<const N: usize>(
    x: &mut [f64; N],
    n: u64,
    dt: f64,
    c: &Coeffs,
    drive: &Drive,
    im: (usize, usize),
    deriv: impl Fn(&Coeffs, &Drive, &[f64; N]) -> [f64; N],
) {
    for _ in 0..n {
        let omega_start = x[W_M];
        let mut d = *drive;
        if omega_start == 0.0 {
            // Breakaway: stuck while |T_e − load_torque| ≤ T_break.
            let t_e = c.k_t * (x[PSI_A] * x[im.1] - x[PSI_B] * x[im.0]);
            let net = t_e - d.load_torque;
            d.free = net.abs() > c.t_break;
            d.break_sign = if net > 0.0 { 1.0 } else { -1.0 };
        }
        let mut y = rk4(x, dt, |s| deriv(c, &d, s));
        if c.t_break > 0.0 && omega_start * y[W_M] < 0.0 {
            y[W_M] = 0.0; // speed reversal within the step: the rotor sticks
        }
        if y[I_DC] < 0.0 {
            y[I_DC] = 0.0; // diodes: i_dc ≥ 0
        }
        if d.free {
            // Keep |ψ| = ψ_f.
            let scale = c.psi_f / (y[PSI_A] * y[PSI_A] + y[PSI_B] * y[PSI_B]).sqrt();
            y[PSI_A] *= scale;
            y[PSI_B] *= scale;
        }
        *x = y;
    }
}

/// The CSI-fed PMSM drive with its parameters and state.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Plant {
    params: PlantParams,
    /// Visible to the plant's tests.
    pub(super) state: PlantState,
    limit_count: u64,
}

impl Plant {
    /// A plant at rest (all currents and voltages 0, speed 0, angle `theta0`), after
    /// validating the parameters.
    pub fn new(params: PlantParams) -> Result<Plant, PlantError> {
        params.validate()?;
        let state = PlantState::at_rest(params.theta0, params.psi_f);
        Ok(Plant { params, state, limit_count: 0 })
    }

    /// The parameters the plant was built with.
    pub fn params(&self) -> &PlantParams {
        &self.params
    }

    /// Advance by `h` > 0 with the inputs held over the step (zero-order hold), in
    /// n = ceil(h / h_max) equal internal RK4 steps (h/h_max is taken with a relative slack
    /// of 1e-9 so that exact multiples are not split into one step more). Any h works
    /// (1e-7 .. 1 s); h ≤ 0 or non-finite leaves the plant unchanged.
    pub fn step(&mut self, inputs: &PlantInputs, h: f64) {
        debug_assert!(h.is_finite(), "step size must be finite");
        debug_assert!(
            inputs.m_a.is_finite()
                && inputs.m_b.is_finite()
                && inputs.m_c.is_finite()
                && inputs.duty_dc.is_finite()
                && inputs.load_torque.is_finite(),
            "plant inputs must be finite: {inputs:?}"
        );
        if !(h.is_finite() && h > 0.0) {
            return; // nothing to advance (and never loop forever on h = ∞)
        }
        // Remove the common mode: m_x −= (m_a + m_b + m_c)/3.
        let m_0 = (inputs.m_a + inputs.m_b + inputs.m_c) / 3.0;
        let (m_a, m_b, m_c) = (inputs.m_a - m_0, inputs.m_b - m_0, inputs.m_c - m_0);
        // Clarke: x_α = (2x_a − x_b − x_c)/3, x_β = (x_b − x_c)/√3.
        let mut m_alpha = (2.0 * m_a - m_b - m_c) / 3.0;
        let mut m_beta = (m_b - m_c) / SQRT_3;
        // Limit |m_αβ| ≤ 1.
        let m_abs = (m_alpha * m_alpha + m_beta * m_beta).sqrt();
        let limited = m_abs > 1.0;
        if limited {
            m_alpha /= m_abs;
            m_beta /= m_abs;
            self.limit_count += 1;
        }
        let c = Coeffs::new(&self.params);
        let drive = Drive {
            m_alpha,
            m_beta,
            u_dc: inputs.duty_dc.clamp(-1.0, 1.0) * c.v_rect,
            load_torque: inputs.load_torque,
            free: true,
            break_sign: 0.0,
        };
        let n = substeps(h, self.params.h_max);
        let dt = h / n as f64;
        match self.params.cable_model {
            CableModel::Series => {
                let mut x = self.state.series_vector();
                integrate(&mut x, n, dt, &c, &drive, (IS_A, IS_B), deriv_series);
                self.state.load_series(&x);
            }
            CableModel::Pi => {
                let mut x = self.state.pi_vector();
                integrate(&mut x, n, dt, &c, &drive, (IM_A, IM_B), deriv_pi);
                self.state.load_pi(&x);
            }
        }
        self.state.m_alpha = m_alpha;
        self.state.m_beta = m_beta;
        self.state.m_limited = limited;
    }

    /// Outputs from the state only (no direct feedthrough from the inputs).
    pub fn outputs(&self) -> PlantOutputs {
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
