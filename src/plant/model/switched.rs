//! The switched CSI's integration (`inverter_model = 1`, docs/design.md §3.3, §3.8): each
//! communication step is cut at the boundaries of the space-vector segments (`switching.rs`)
//! and, with the 6-pulse rectifier, at the kinks of its envelope; each span between two cuts
//! is integrated with the switching vector s held in ceil(length / h_sw) equal classic RK4
//! pieces.
//!
//! A piece in the common regimes — diodes conducting, the rotor turning or stuck — runs the RK4
//! kernel [`rk4_lanes`]: the same equations as [`derivative`] with s and the regime folded into
//! its coefficients, the zero vector's inverter terms and a stuck rotor's mechanics left out,
//! the network product on its nonzero pattern, every state in pairs (α, β). A piece that starts
//! with the diodes blocking, or ends across an event, is (re)done by [`Stepper::rk4_span`], the
//! event-locating RK4 of the averaged plant.
//!
//! Within a window between two kinks the rectifier voltage is the cosine of one phase,
//! v_rect(τ) = √2 V_grid cos(ω_grid τ − j π/3) for the window j, so each piece evaluates it
//! without the remainder, and the RK4 stages sample a smooth function.
//!
//! Owns: [`integrate_switched`], the kernel. Must not touch: the averaged path, the sequence
//! (`switching.rs`), FMI.

use super::*;

/// The state of the switched CSI in the form its RK4 kernel works on, all in pairs: the
/// network block of both axes, the flux (α, β) and (i_dc, ω_m); θ_e, which nothing depends
/// on, is integrated from the stages' ω_m and kept beside it.
#[derive(Clone, Copy, Debug)]
struct Lanes<const M: usize> {
    z: [Pair; M],
    psi: Pair,
    /// (i_dc, ω_m)
    dw: Pair,
}

#[inline(always)]
fn pair_axpy(x: Pair, a: f64, k: Pair) -> Pair {
    [x[0] + a * k[0], x[1] + a * k[1]]
}

impl<const M: usize> Lanes<M> {
    #[inline(always)]
    fn load<const N: usize, L: Layout<M>>(x: &[f64; N]) -> Lanes<M> {
        Lanes { z: gather_pairs::<N, M, L>(x), psi: [x[PSI_A], x[PSI_B]], dw: [x[I_DC], x[W_M]] }
    }

    #[inline(always)]
    fn store<const N: usize, L: Layout<M>>(&self, x: &mut [f64; N]) {
        scatter_pairs::<N, M, L>(x, &self.z);
        (x[PSI_A], x[PSI_B]) = (self.psi[0], self.psi[1]);
        (x[I_DC], x[W_M]) = (self.dw[0], self.dw[1]);
    }

    /// self + a·k
    #[inline(always)]
    fn axpy(&self, a: f64, k: &Lanes<M>) -> Lanes<M> {
        let mut y = *self;
        for (yz, kz) in y.z.iter_mut().zip(&k.z) {
            *yz = pair_axpy(*yz, a, *kz);
        }
        y.psi = pair_axpy(y.psi, a, k.psi);
        y.dw = pair_axpy(y.dw, a, k.dw);
        y
    }

    /// T_e = 1.5 P (ψ_α i_m,β − ψ_β i_m,α).
    #[inline(always)]
    fn torque<L: Layout<M>>(&self, c: &Coeffs) -> f64 {
        let i_m = self.z[L::FORCED[1]];
        c.k_t * (self.psi[0] * i_m[1] - self.psi[1] * i_m[0])
    }
}

/// The switching vector's terms of [`derivative`] for the RK4 kernel, per vector (the zero
/// vector first, then I_0 … I_5; computed with the derived data).
#[derive(Clone, Copy, Debug, Default)]
pub(in crate::model) struct VectorCoeffs {
    /// 1.5 s / L_dc, so that v_inv / L_dc = s_dc · v.
    s_dc: Pair,
    /// s / C_node, so that i_w / C_node = s_node i_dc.
    s_node: Pair,
}

impl VectorCoeffs {
    /// For the zero vector and the six active vectors, in the order of [`Dwell::vectors`].
    pub(in crate::model) fn all(c: &Coeffs) -> [VectorCoeffs; VECTORS] {
        let s_dc = POWER_FACTOR * c.inv_l_dc;
        let mut v = [VectorCoeffs::default(); VECTORS];
        for (vk, s) in v.iter_mut().zip((0..VECTORS).map(switch_vector)) {
            *vk = VectorCoeffs { s_dc: [s_dc * s.0, s_dc * s.1], s_node: [s.0 * c.inv_c_node, s.1 * c.inv_c_node] };
        }
        v
    }
}

/// The other terms of [`derivative`] for the RK4 kernel, for one communication step.
#[derive(Clone, Copy, Debug)]
struct StepCoeffs {
    /// R_dc / L_dc.
    r_l: f64,
    /// P and P / L_motor (the back-EMF term of the motor branch is (P / L_motor) ω_m (ψ_β, −ψ_α)).
    p: f64,
    p_l: f64,
    /// 1.5 P / J, k_pump / J, B / J, and (T_break sign + load_torque) / J for sign = 1, −1.
    kt_j: f64,
    kp_j: f64,
    b_j: f64,
    tl_j: Pair,
    /// u_dc / L_dc = u_l cos(ω_grid τ − j π/3) in the rectifier's window j, or u_l.
    u_l: f64,
}

impl StepCoeffs {
    fn new(c: &Coeffs, d: &Drive) -> StepCoeffs {
        StepCoeffs {
            r_l: c.r_dc * c.inv_l_dc,
            p: c.p,
            p_l: c.p * c.inv_l_motor,
            kt_j: c.k_t * c.inv_j,
            kp_j: c.k_pump * c.inv_j,
            b_j: c.b * c.inv_j,
            tl_j: [(c.t_break + d.load_torque) * c.inv_j, (d.load_torque - c.t_break) * c.inv_j],
            u_l: if c.six_pulse { d.duty * c.v_peak * c.inv_l_dc } else { d.u_dc * c.inv_l_dc },
        }
    }
}

/// [`derivative`] on [`Lanes`] with the diodes conducting, for u_dc / L_dc = `u_l` and the
/// load term `tl_j` of the rotation's direction: the zero vector (`ACTIVE` false) leaves out the
/// inverter's terms, a stuck rotor (`SLIP` false) the mechanics; the network product runs on
/// its nonzero pattern.
#[inline(always)]
fn lanes_derivative<const M: usize, L: Layout<M>, const ACTIVE: bool, const SLIP: bool>(
    k: &StepCoeffs,
    v: &VectorCoeffs,
    tl_j: f64,
    a: &Block,
    u_l: f64,
    x: &Lanes<M>,
) -> Lanes<M> {
    let motor = L::FORCED[1];
    let mut dz = [[0.0; 2]; M];
    for (i, dzi) in dz.iter_mut().enumerate() {
        for (j, (&aij, zj)) in a[i].iter().zip(&x.z).enumerate() {
            if L::PATTERN[i][j] {
                *dzi = pair_axpy(*dzi, aij, *zj);
            }
        }
    }
    let [i_dc, omega_m] = x.dw;
    // L_dc di_dc/dt = u_dc − v_inv − R_dc i_dc; C_node dv/dt = s i_dc − i_s
    let mut di_dc = u_l - k.r_l * i_dc;
    if ACTIVE {
        di_dc -= v.s_dc[0] * x.z[0][0] + v.s_dc[1] * x.z[0][1];
        dz[0] = pair_axpy(dz[0], i_dc, v.s_node);
    }
    // −e / L_motor on the motor branch, e = P ω_m (−ψ_β, ψ_α)
    let w = k.p_l * omega_m;
    dz[motor] = [dz[motor][0] + w * x.psi[1], dz[motor][1] - w * x.psi[0]];
    let d_omega = if SLIP {
        // J dω_m/dt = T_e − k_pump ω_m|ω_m| − B ω_m − T_break sign − load_torque
        let t_e = k.kt_j * (x.psi[0] * x.z[motor][1] - x.psi[1] * x.z[motor][0]);
        t_e - (k.kp_j * omega_m.abs() + k.b_j) * omega_m - tl_j
    } else {
        0.0
    };
    let omega_e = k.p * omega_m;
    Lanes { z: dz, psi: [-omega_e * x.psi[1], omega_e * x.psi[0]], dw: [di_dc, d_omega] }
}

/// One classic RK4 piece on [`Lanes`] with u_dc / L_dc at the stage times (start, middle,
/// end), diodes conducting; returns the state and the increment of θ_e.
#[inline(always)]
fn rk4_lanes<const M: usize, L: Layout<M>, const ACTIVE: bool, const SLIP: bool>(
    k: &StepCoeffs,
    v: &VectorCoeffs,
    tl_j: f64,
    a: &Block,
    x: &Lanes<M>,
    dt: f64,
    (u0, um, u1): (f64, f64, f64),
) -> (Lanes<M>, f64) {
    let half = 0.5 * dt;
    let f = |u: f64, s: &Lanes<M>| lanes_derivative::<M, L, ACTIVE, SLIP>(k, v, tl_j, a, u, s);
    // k1 + 2 k2 + 2 k3 + k4 accumulated stage by stage (so that only one stage is live), and
    // the same sum of the stages' ω_m for θ_e
    let k1 = f(u0, x);
    let mut sum = k1;
    let x2 = x.axpy(half, &k1);
    let k2 = f(um, &x2);
    sum = sum.axpy(2.0, &k2);
    let x3 = x.axpy(half, &k2);
    let k3 = f(um, &x3);
    sum = sum.axpy(2.0, &k3);
    let x4 = x.axpy(dt, &k3);
    let k4 = f(u1, &x4);
    sum = sum.axpy(1.0, &k4);
    let sixth = dt * (1.0 / 6.0);
    // dθ_e/dt = P ω_m at the stages
    let d_theta = sixth * k.p * (((x.dw[1] + 2.0 * x2.dw[1]) + 2.0 * x3.dw[1]) + x4.dw[1]);
    // x + dt/6 (k1 + 2 k2 + 2 k3 + k4)
    (x.axpy(sixth, &sum), d_theta)
}

/// The integrated state between pieces: [`Lanes`] and θ_e.
#[derive(Clone, Copy, Debug)]
struct Carry<const M: usize> {
    lanes: Lanes<M>,
    theta: f64,
}

impl<const M: usize> Carry<M> {
    #[inline(always)]
    fn load<const N: usize, L: Layout<M>>(x: &[f64; N]) -> Carry<M> {
        Carry { lanes: Lanes::load::<N, L>(x), theta: x[THETA] }
    }

    #[inline(always)]
    fn store<const N: usize, L: Layout<M>>(&self, x: &mut [f64; N]) {
        self.lanes.store::<N, L>(x);
        x[THETA] = self.theta;
    }
}

/// The rectifier window j (between two kinks of the envelope) the integration is in:
/// v_rect(τ) = √2 V_grid cos(ω_grid τ − j π/3) until τ = (j π/3 + π/6) / ω_grid.
#[derive(Clone, Copy, Debug)]
struct Window {
    j: f64,
    /// j π/3
    offset: f64,
    /// where it ends (s)
    end: f64,
}

impl Window {
    /// The window of elapsed time τ ≥ 0.
    fn of(c: &Coeffs, tau: f64) -> Window {
        Window::number(c, floor_non_negative((c.omega_grid * tau + FRAC_PI_6) * (3.0 / PI)))
    }

    fn number(c: &Coeffs, j: f64) -> Window {
        let offset = j * FRAC_PI_3;
        Window { j, offset, end: (offset + FRAC_PI_6) / c.omega_grid }
    }

    fn next(&self, c: &Coeffs) -> Window {
        Window::number(c, self.j + 1.0)
    }
}

impl<const M: usize, L: Layout<M>> Stepper<'_, M, L> {
    /// u_dc / L_dc at elapsed time τ in window `w` (the 6-pulse rectifier), or the constant one.
    #[inline(always)]
    fn u_l_in(&self, k: &StepCoeffs, w: &Window, tau: f64) -> f64 {
        if self.c.six_pulse { k.u_l * cos_window(self.c.omega_grid * tau - w.offset) } else { k.u_l }
    }

    /// One piece [τ, τ + len] of a span with the switching vector of `self.d` (terms `v`) and
    /// u_dc / L_dc `u_l` at its start, middle and end: the RK4 kernel in the common regimes when
    /// no event falls inside, else [`Stepper::rk4_span`] from the same state.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the piece's data: state, times, coefficients, drive, event count
    fn switched_piece<const N: usize>(
        &self,
        x: &mut Carry<M>,
        (tau, len): (f64, f64),
        k: &StepCoeffs,
        (vector, v): (usize, &VectorCoeffs),
        u_l: (f64, f64, f64),
    ) {
        let active = vector != 0;
        let c = self.c;
        let start = x.lanes;
        let [i_dc, omega_m] = start.dw;
        // the regime at the start ([`Stepper::decide`])
        let motion = if c.t_break == 0.0 || omega_m > 0.0 {
            Motion::Slipping { sign: 1.0 }
        } else if omega_m < 0.0 {
            Motion::Slipping { sign: -1.0 }
        } else {
            let net = start.torque::<L>(c) - self.d.load_torque;
            if net.abs() <= c.t_break { Motion::Stuck } else { Motion::Slipping { sign: net.signum() } }
        };
        if i_dc > 0.0 {
            let (y, d_theta) = match (motion, active) {
                (Motion::Slipping { sign }, true) => {
                    let tl_j = if sign > 0.0 { k.tl_j[0] } else { k.tl_j[1] };
                    rk4_lanes::<M, L, true, true>(k, v, tl_j, self.a, &start, len, u_l)
                }
                (Motion::Slipping { sign }, false) => {
                    let tl_j = if sign > 0.0 { k.tl_j[0] } else { k.tl_j[1] };
                    rk4_lanes::<M, L, false, true>(k, v, tl_j, self.a, &start, len, u_l)
                }
                (Motion::Stuck, true) => rk4_lanes::<M, L, true, false>(k, v, 0.0, self.a, &start, len, u_l),
                (Motion::Stuck, false) => rk4_lanes::<M, L, false, false>(k, v, 0.0, self.a, &start, len, u_l),
            };
            // across an event ([`Stepper::crossed`])?
            let crossed = y.dw[0] < 0.0
                || match motion {
                    Motion::Slipping { sign } => c.t_break > 0.0 && sign * y.dw[1] < 0.0,
                    Motion::Stuck => (y.torque::<L>(c) - self.d.load_torque).abs() > c.t_break,
                };
            if !crossed {
                // [`Stepper::settle`]: a zero crossing of ω_m ends exactly at rest
                x.lanes = y;
                if let Motion::Slipping { sign } = motion
                    && c.t_break > 0.0
                    && sign * y.dw[1] <= 0.0
                {
                    x.lanes.dw[1] = 0.0;
                }
                x.theta += d_theta;
                return;
            }
        }
        // diodes blocking (or i_dc at 0), or an event inside: the event-locating RK4
        self.event_piece::<N>(x, (tau, len), vector);
    }

    /// [`Stepper::rk4_span`] over one piece with the switching vector of index `vector`.
    #[inline(never)]
    fn event_piece<const N: usize>(&self, x: &mut Carry<M>, (tau, len): (f64, f64), vector: usize) {
        let (m_alpha, m_beta) = switch_vector(vector);
        let st = Stepper::<M, L> {
            c: self.c,
            d: Drive { m_alpha, m_beta, ..self.d },
            layout: std::marker::PhantomData,
            a: self.a,
            event_step: self.event_step,
        };
        let mut v = [0.0; N];
        x.store::<N, L>(&mut v);
        st.rk4_span(&mut v, tau, len, &mut 0);
        *x = Carry::load::<N, L>(&v);
    }
}

/// ceil(len / piece) equal pieces of a span longer than `piece`, and their length.
fn pieces(len: f64, piece: f64) -> (u64, f64) {
    let n = substeps(len, piece);
    (n, len / n as f64)
}

impl<const M: usize, L: Layout<M>> Stepper<'_, M, L> {
    /// The span [from, to] of one segment (switching vector of index `vector`) in one
    /// rectifier window, in ceil(length / `piece`) equal pieces (mostly one), u_dc / L_dc `u` at
    /// its start; returns u_dc / L_dc at its end.
    #[inline(always)]
    #[allow(clippy::too_many_arguments)] // the span's data: state, times, vector, drive, observer
    fn span<const N: usize>(
        &self,
        carry: &mut Carry<M>,
        (from, to, piece): (f64, f64, f64),
        vector: usize,
        (k, window, vectors): (&StepCoeffs, &Window, &[VectorCoeffs; VECTORS]),
        mut u: f64,
        on_piece: &mut impl FnMut(f64, f64, (f64, f64)),
    ) -> f64 {
        let (len, v) = (to - from, (vector, &vectors[vector]));
        if len <= piece {
            on_piece(from, len, switch_vector(vector));
            let (u_mid, u_end) = (self.u_l_in(k, window, from + 0.5 * len), self.u_l_in(k, window, to));
            self.switched_piece::<N>(carry, (from, len), k, v, (u, u_mid, u_end));
            return u_end;
        }
        let (n, dt) = pieces(len, piece);
        for i in 0..n {
            let at = from + i as f64 * dt;
            let end = if i + 1 == n { to } else { from + (i + 1) as f64 * dt };
            on_piece(at, dt, switch_vector(vector));
            let (u_mid, u_end) = (self.u_l_in(k, window, at + 0.5 * dt), self.u_l_in(k, window, end));
            self.switched_piece::<N>(carry, (at, dt), k, v, (u, u_mid, u_end));
            u = u_end;
        }
        u
    }
}

impl<const M: usize> Carry<M> {
    /// Keep |ψ| = ψ_f, by one Newton step of ψ_f / |ψ| from 1 (|ψ| is within 1e-10 of ψ_f,
    /// so its error is 1e-20); once per period.
    #[inline(always)]
    fn renormalize(&mut self, c: &Coeffs) {
        let psi = &mut self.lanes.psi;
        let scale = 1.5 - 0.5 * ((psi[0] * psi[0] + psi[1] * psi[1]) * c.inv_psi_f2);
        *psi = [psi[0] * scale, psi[1] * scale];
    }
}

/// The switched CSI over one communication step [τ₀, τ₀ + h] (module doc of `switching.rs`
/// for the sequence): the step is cut at every segment boundary and, with the 6-pulse
/// rectifier, at every kink of its envelope; a period that starts inside the step latches its
/// dwell fractions from the reference `m` (the inputs held over this step), and each span
/// between two cuts is integrated with the switching vector s held (i_w = s i_dc, v_inv =
/// 1.5 s·v) in ceil(length/`piece`) equal classic RK4 pieces, cut at events. Times within
/// `slack` count as the same ([`boundary_slack`]). `on_piece(τ, length, s)` sees every piece
/// (tests check that none crosses a boundary). Returns the switching vector of the last
/// segment the step integrated.
#[allow(clippy::too_many_arguments)] // the step's data: stepper, state, latch, reference, times, observer
pub(super) fn integrate_switched<const N: usize, const M: usize, L: Layout<M>>(
    st: &Stepper<'_, M, L>,
    vectors: &[VectorCoeffs; VECTORS],
    x: &mut [f64; N],
    sw: &mut Switching,
    m: (f64, f64),
    (tau0, h): (f64, f64),
    (t_sw, slack): (f64, f64),
    piece: f64,
    mut on_piece: impl FnMut(f64, f64, (f64, f64)),
) -> (f64, f64) {
    let c = st.c;
    let tau_end = tau0 + h;
    let mut tau = tau0;
    let mut last = (st.d.m_alpha, st.d.m_beta);
    let mut carry = Carry::load::<N, L>(x);
    let mut window = if c.six_pulse { Window::of(c, tau) } else { Window { j: 0.0, offset: 0.0, end: f64::INFINITY } };
    let k = StepCoeffs::new(c, &st.d);
    // u_dc / L_dc at the start of the next piece
    let mut u = st.u_l_in(&k, &window, tau);
    while tau_end - tau > slack {
        let start = sw.period as f64 * t_sw;
        // A period ends: latch the next one from the inputs held now.
        if !sw.latched || tau >= start + t_sw - slack {
            sw.period = if sw.latched { sw.period + 1 } else { ((tau + slack) / t_sw).floor() as u64 };
            sw.dwell = Dwell::of(m.0, m.1);
            sw.latched = true;
            continue;
        }
        let (ends, segment_vectors) = (sw.dwell.boundaries(), sw.dwell.vectors());
        let period_end = start + t_sw;
        if period_end <= tau_end + slack && window.end >= period_end - slack {
            // The common case: the step covers the rest of the period, in one rectifier window.
            for j in 0..SEGMENTS {
                let to = if j == SEGMENTS - 1 { period_end } else { start + ends[j] * t_sw };
                if to <= tau + slack {
                    continue; // before τ, or empty
                }
                let vector = segment_vectors[j];
                u = st.span::<N>(&mut carry, (tau, to, piece), vector, (&k, &window, vectors), u, &mut on_piece);
                (tau, last) = (to, switch_vector(vector));
            }
            tau = period_end;
            carry.renormalize(c);
            continue;
        }
        // Else the segments up to the step's end, cut at the rectifier's kinks.
        for j in 0..SEGMENTS {
            let seg_end = if j == SEGMENTS - 1 { period_end } else { start + ends[j] * t_sw };
            if seg_end <= tau + slack {
                continue; // before τ, or empty
            }
            if tau_end - tau <= slack {
                break;
            }
            let stop = if seg_end < tau_end - slack { seg_end } else { tau_end };
            let vector = segment_vectors[j];
            while stop - tau > slack {
                if window.end <= tau + slack {
                    window = window.next(c);
                    continue;
                }
                let to = if window.end < stop - slack { window.end } else { stop };
                u = st.span::<N>(&mut carry, (tau, to, piece), vector, (&k, &window, vectors), u, &mut on_piece);
                tau = to;
            }
            (tau, last) = (stop, switch_vector(vector));
        }
        if tau >= period_end - slack {
            carry.renormalize(c); // once per period
        }
    }
    carry.store::<N, L>(x);
    last
}
