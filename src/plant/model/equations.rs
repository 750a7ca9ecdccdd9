//! The state equations of the averaged CSI-fed drive (docs/design.md §3): the coefficients
//! derived from the parameters ([`Coeffs`]), the drive the inputs give ([`Drive`]), the
//! stick/slip and diode regimes ([`Regime`]), where each cable model's network states sit in
//! the state vector ([`Layout`]: [`Series`], [`Pi`]), the explicit forcing and the full
//! derivative, and the 6-pulse rectifier's envelope.
//!
//! Owns: these equations and their coefficients. Must not touch: how they are integrated
//! (`stepper.rs`, `switched.rs`), the network matrix (`network.rs`), the state's packing
//! (`state.rs`), FMI.

use super::*;

/// Coefficients derived from the parameters, computed once per [`Plant::step`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Coeffs {
    /// v_rect = 1.35 V_grid (constant rectifier).
    pub(super) v_rect: f64,
    /// The 6-pulse rectifier: its peak √2 V_grid and the grid's angular frequency 2π f_grid.
    pub(super) six_pulse: bool,
    pub(super) v_peak: f64,
    pub(super) omega_grid: f64,
    pub(super) r_dc: f64,
    pub(super) inv_l_dc: f64,
    /// 1/C_o (series cable) or 1/(C_o + C_c/2) (π cable: sending-end half lumped with C_o).
    pub(super) inv_c_node: f64,
    /// 1/L of the motor branch the back-EMF drives: 1/(L_c + L_s) (series) or 1/L_s (π).
    pub(super) inv_l_motor: f64,
    /// P (pole pairs) and 1.5 P, so T_e = 1.5 P (ψ_α i_β − ψ_β i_α).
    pub(super) p: f64,
    pub(super) k_t: f64,
    pub(super) psi_f: f64,
    /// 1/ψ_f²
    pub(super) inv_psi_f2: f64,
    pub(super) inv_j: f64,
    pub(super) b: f64,
    pub(super) k_pump: f64,
    pub(super) t_break: f64,
}

impl Coeffs {
    pub(super) fn new(p: &PlantParams) -> Coeffs {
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
pub(super) struct Drive {
    /// Applied modulation m_αβ (common mode removed, |m| ≤ 1).
    pub(super) m_alpha: f64,
    pub(super) m_beta: f64,
    /// duty_dc · v_rect (V), at the time the drive is evaluated at ([`Stepper::at`]).
    pub(super) u_dc: f64,
    /// duty_dc, clamped to [−1, 1].
    pub(super) duty: f64,
    /// load_torque (N·m).
    pub(super) load_torque: f64,
}

/// Stick/slip regime of the rotor, held through a piece of integration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Motion {
    /// ω_m = 0 and held: |T_e − load_torque| ≤ T_break.
    Stuck,
    /// Turning (or breaking away) in the direction `sign` (±1), which T_break opposes.
    Slipping { sign: f64 },
}

/// State of the DC-link diodes, held through a piece of integration.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) enum Diodes {
    /// i_dc ≥ 0 flows: L_dc di_dc/dt = duty_dc v_rect − v_inv − R_dc i_dc.
    Conducting,
    /// i_dc = 0 and held: the drive duty_dc v_rect − v_inv is ≤ 0.
    Blocking,
}

#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Regime {
    pub(super) motion: Motion,
    pub(super) diodes: Diodes,
}

/// Where the network states of one cable model sit in the state vector (compile-time, so
/// the integrator's indexing is free): per axis the block z = (v, i_s[, v_m, i_m]) of
/// `network.rs`, and the motor current (α, β).
pub(super) trait Layout<const M: usize> {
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
pub(super) struct Series;
impl Layout<2> for Series {
    const ALPHA: [usize; 2] = [V_A, IS_A];
    const BETA: [usize; 2] = [V_B, IS_B];
    const I_MOTOR: (usize, usize) = (IS_A, IS_B);
    const FORCED: [usize; 2] = [0, 1];
    const PATTERN: [[bool; 2]; 2] = [[false, true], [true, true]];
}

/// π cable: z = (v, i_s, v_m, i_m); the motor current is i_m.
pub(super) struct Pi;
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
pub(super) fn v_inv(d: &Drive, x: &[f64]) -> f64 {
    POWER_FACTOR * (d.m_alpha * x[V_A] + d.m_beta * x[V_B])
}

/// T_e = 1.5 P ψ_f i_q = 1.5 P (ψ_α i_m,β − ψ_β i_m,α).
#[inline(always)]
pub(super) fn torque<const M: usize, L: Layout<M>>(c: &Coeffs, x: &[f64]) -> f64 {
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
pub(super) fn forcing_into<const N: usize, const M: usize, L: Layout<M>>(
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
pub(super) fn derivative<const N: usize, const M: usize, L: Layout<M>>(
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
pub(super) fn six_pulse_voltage(c: &Coeffs, tau: f64) -> f64 {
    let x = c.omega_grid * tau + FRAC_PI_6;
    let window = x - floor_non_negative(x * (3.0 / PI)) * FRAC_PI_3;
    c.v_peak * cos_window(window - FRAC_PI_6)
}

/// ⌊y⌋ for 0 ≤ y < 2⁵² by arithmetic alone (the library floor is a function call on the
/// baseline x86-64 target, which has no rounding instruction): adding and subtracting 2⁵²
/// rounds y to the nearest integer, one less when that rounded up.
#[inline(always)]
pub(super) fn floor_non_negative(y: f64) -> f64 {
    const TWO_52: f64 = 4_503_599_627_370_496.0;
    let r = (y + TWO_52) - TWO_52;
    // r − 1 when r > y, without a branch (which would be taken at random)
    r - f64::from(u8::from(r > y))
}

/// cos ψ for |ψ| ≤ π/6 (a little beyond is harmless): Σ (−ψ²)ᵏ/(2k)! for k ≤ 5, whose first
/// omitted term ψ¹²/12! is below 1e-12 there.
#[inline(always)]
pub(super) fn cos_window(psi: f64) -> f64 {
    // Horner in ψ²: 1 − ψ²/2! + ψ⁴/4! − ψ⁶/6! + ψ⁸/8! − ψ¹⁰/10!
    const C: [f64; 6] = [1.0, -1.0 / 2.0, 1.0 / 24.0, -1.0 / 720.0, 1.0 / 40_320.0, -1.0 / 3_628_800.0];
    let z = psi * psi;
    C[0] + z * (C[1] + z * (C[2] + z * (C[3] + z * (C[4] + z * C[5]))))
}
