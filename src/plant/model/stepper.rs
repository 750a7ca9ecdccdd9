//! The integration of one communication step (module doc of `model.rs`): the one-step
//! formulas — classic RK4 and the exponential RK4 (ETDRK4-B) on the network block of both
//! axes — and the [`Stepper`], which takes the internal steps, decides the regime at the start
//! of each and, across an event, redoes the step in classic RK4 pieces cut at the event.
//!
//! Owns: the formulas and the helpers on the network block's pairs ([`Pair`]), [`Stepper`],
//! [`integrate`] and the flux renormalization. Must not touch: the equations (`equations.rs`),
//! the switched CSI's segments (`switched.rs`), the derived data's cache (`derived.rs`), FMI.

use super::*;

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
pub(super) fn axpy<const N: usize>(x: &[f64; N], a: f64, k: &[f64; N]) -> [f64; N] {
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
pub(super) type Pair = [f64; 2];

/// The network block z of both axes.
#[inline(always)]
pub(super) fn gather_pairs<const N: usize, const M: usize, L: Layout<M>>(x: &[f64; N]) -> [Pair; M] {
    let mut z = [[0.0; 2]; M];
    for (k, zk) in z.iter_mut().enumerate() {
        *zk = [x[L::ALPHA[k]], x[L::BETA[k]]];
    }
    z
}

/// Write the network block z of both axes into the state vector.
#[inline(always)]
pub(super) fn scatter_pairs<const N: usize, const M: usize, L: Layout<M>>(y: &mut [f64; N], z: &[Pair; M]) {
    for (k, zk) in z.iter().enumerate() {
        (y[L::ALPHA[k]], y[L::BETA[k]]) = (zk[0], zk[1]);
    }
}

/// z ↦ A z on the top-left M×M block, both axes.
#[inline(always)]
pub(super) fn mat_vec_pairs<const M: usize>(a: &Block, z: &[Pair; M]) -> [Pair; M] {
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

/// Everything one communication step's integration needs.
pub(super) struct Stepper<'a, const M: usize, L: Layout<M>> {
    pub(super) c: &'a Coeffs,
    pub(super) d: Drive,
    pub(super) layout: std::marker::PhantomData<L>,
    pub(super) a: &'a Block,
    /// Longest classic-RK4 piece inside an internal step with an event (s).
    pub(super) event_step: f64,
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
    pub(super) fn rk4_span<const N: usize>(&self, x: &mut [f64; N], tau: f64, len: f64, events: &mut usize) {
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
pub(super) fn integrate<const N: usize, const M: usize, L: Layout<M>>(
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

#[cfg(test)]
mod layout_tests {
    use super::*;
    use crate::state::{N_PI, N_SERIES};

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
