//! Measurement estimator: a steady-state Kalman filter of the drive's surface quantities
//! in front of the control law (parameter `estimator`).
//!
//! The surface sensors are noisy (issue 10: 0.25 A and 5 V of noise at 10 kHz), and
//! every block downstream — the back-EMF observer and PLL, the current loop, the
//! modulation `m = i_w*/i_dc`, the DC-link regulator — would pass that noise on to the
//! inverter current and so to the motor current. The plant between two samples is
//! however almost deterministic: the controller knows the modulation and the duty it
//! applied, and the models of docs/design.md §3. Two Kalman filters therefore predict the
//! measurements from those models and correct the prediction with the samples by their
//! steady-state gains, so what reaches the control law is the model's smooth estimate,
//! pulled to the sensors only as far as the model's uncertainty warrants:
//!
//! - **AC filter** (per αβ axis, the same real gains for both): states `v_c`, `i_s`,
//!   `e`, with the filter capacitor `C_filter dv_c/dt = i_w − i_s`, the lumped cable and
//!   motor `L_est di_s/dt = v_c − R i_s − e`, the back-EMF `e` rotating at the PLL's
//!   `ω̂_e` (a random walk in the rotor frame), and the inverter current
//!   `i_w = m_αβ i_dc` applied over the sample, discretized exactly (zero-order hold).
//!   Measurements `v_c` and `i_s`.
//! - **DC filter**: states `i_dc` and the voltage disturbance
//!   `d = d0 + Re(r6) + Re(r12)` of `L_dc di_dc/dt = duty v_rect − v_inv − R_dc i_dc + d`:
//!   `d0` a random walk (the mismatch of `v_rect_est`, `R_dc`, the CSI's DC-side voltage),
//!   `r6`, `r12` phasors rotating at 6 and 12 times `f_grid_est` (the 6-pulse rectifier's
//!   ripple harmonics). `v_inv = 1.5 Re(m conj(v̂_c))` from the AC filter's estimate.
//!   Measurement `i_dc`.
//!
//! The gains are the limits of the Riccati recursion for the model at `ω̂_e = 0`, computed
//! once from the parameters ([`EstimatorGains::new`]): the measurement noise from
//! `est_sigma_i`, `est_sigma_v` (per phase; `√(2/3)` of it on each αβ axis), the process
//! noise per sample from `est_q_iw` (inverter-current model error, A), `est_q_e` (back-EMF
//! change, V) and `est_q_dc` (DC-link disturbance change, V). The estimated disturbance
//! also serves the DC-link regulator as feed-forward, which cancels the rectifier ripple
//! in the true `i_dc`.
//!
//! Owns: the estimates and the record of the commands applied over the last and the
//! present sample interval. Must not touch: the control law (it only reads the estimates),
//! the over-current supervision and the resistance fit, which use the raw samples.

use super::transforms::Cplx;
use csifoc_math as math;
use nalgebra::{Matrix2, Matrix3, Matrix3x2, Matrix4, SMatrix, SVector};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Factor of the CSI DC-side power balance `v_inv = 1.5 (m_α v_α + m_β v_β)` (docs/design.md §3).
const POWER_FACTOR: f64 = 1.5;

/// Harmonics of the grid frequency in the 6-pulse rectifier's ripple that the DC filter
/// models (the next, 18, is below 0.7 % of the mean voltage and 0.06 A of `i_dc`).
const RIPPLE_HARMONICS: [f64; 2] = [6.0, 12.0];

/// Standard deviation of an αβ component of amplitude-invariant Clarke with independent
/// noise of standard deviation 1 on each phase: `√(4+1+1)/3 = √(2/3)`.
const CLARKE_NOISE: f64 = 0.816_496_580_927_726;

/// Process noise of a state the model describes well (line current, DC-link current),
/// as a share of the process noise that drives it (–).
const MODEL_ERROR_SHARE: f64 = 0.1;

/// Riccati equation: solved when a doubling moves no covariance entry by more than this
/// (relative to the largest).
const RICCATI_TOL: f64 = 1e-14;

/// Riccati equation: at most this many doublings (2⁶⁰ samples: a filter that has not
/// settled by then is not a filter).
const RICCATI_MAX_DOUBLINGS: usize = 60;

/// Number of DC filter states: `i_dc`, `d0`, and two per ripple harmonic.
const NDC: usize = 2 + 2 * RIPPLE_HARMONICS.len();

/// The model and noise figures the gains are computed from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EstimatorModel {
    /// Sample period (s).
    pub ts: f64,
    /// Filter capacitance `C_filter` (F).
    pub c_filter: f64,
    /// Lumped resistance of cable and motor (Ω).
    pub r: f64,
    /// Lumped inductance of cable and motor (H).
    pub l: f64,
    /// DC-link inductance (H).
    pub l_dc: f64,
    /// DC-link resistance (Ω).
    pub r_dc: f64,
    /// Grid frequency (Hz).
    pub f_grid: f64,
    /// Noise of each current sensor (A).
    pub sigma_i: f64,
    /// Noise of each voltage sensor (V).
    pub sigma_v: f64,
    /// Inverter-current model error per sample (A).
    pub q_iw: f64,
    /// Back-EMF change per sample (V).
    pub q_e: f64,
    /// DC-link disturbance change per sample (V).
    pub q_dc: f64,
    /// Samples from an instant to the middle of the interval its command is applied in.
    pub lead: f64,
}

/// Why the gains could not be computed.
#[derive(Clone, Debug, PartialEq)]
pub enum GainError {
    /// The Riccati recursion of this filter did not settle.
    NotConverged(&'static str),
}

impl std::fmt::Display for GainError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            GainError::NotConverged(which) => write!(f, "the {which} filter's Riccati recursion did not settle"),
        }
    }
}

/// The AC filter's discrete model for one lumped resistance.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct AcModel {
    /// Transition for `[v, i, e]` over one sample at `ω = 0` (row major).
    a: [[f64; 3]; 3],
    /// Input column for `i_w`.
    b: [f64; 3],
}

impl AcModel {
    /// Zero-order-hold model of `C dv/dt = i_w − i`, `L di/dt = v − R i − e`, `de/dt = 0`
    /// over `ts`, through the augmented exponential.
    fn new(c: f64, r: f64, l: f64, ts: f64) -> AcModel {
        #[rustfmt::skip]
        let aug = Matrix4::new(
            0.0,      -1.0 / c, 0.0,      1.0 / c,
            1.0 / l,  -r / l,   -1.0 / l, 0.0,
            0.0,      0.0,      0.0,      0.0,
            0.0,      0.0,      0.0,      0.0,
        ) * ts;
        let phi = math::expm::<4>(&aug.transpose().into(), 4, EXPM);
        AcModel {
            a: std::array::from_fn(|row| std::array::from_fn(|col| phi[row][col])),
            b: [phi[0][3], phi[1][3], phi[2][3]],
        }
    }

    fn is_finite(&self) -> bool {
        self.a.iter().flatten().chain(self.b.iter()).all(|x| x.is_finite())
    }
}

/// Discrete models and steady-state gains of both filters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct EstimatorGains {
    /// AC model at the nominal resistance `R_est`.
    ac: AcModel,
    /// `C_filter`, `L_est` and `Ts`, for the AC model at another resistance.
    c_l_ts: [f64; 3],
    /// AC gains: rows `v, i, e`, columns the innovations of `v`, `i`.
    ac_k: [[f64; 2]; 3],
    /// DC: `i_dc` decay over one sample `e^{−R_dc Ts/L_dc}`.
    dc_a: f64,
    /// DC: `i_dc` response to a constant voltage over one sample (A/V).
    dc_g: f64,
    /// DC: rotation of each ripple phasor over one sample.
    ripple_rot: [Cplx; RIPPLE_HARMONICS.len()],
    /// DC: rotation of each ripple phasor over half a sample (its mid-sample value).
    ripple_half: [Cplx; RIPPLE_HARMONICS.len()],
    /// DC: rotation of each ripple phasor from the sample instant to the middle of the
    /// interval a new command is applied in (`lead` samples).
    ripple_lead: [Cplx; RIPPLE_HARMONICS.len()],
    /// DC gains: `i_dc`, `d0`, then `re`, `im` of each ripple phasor.
    dc_k: [f64; NDC],
}

/// The commands applied over one sample interval.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Applied {
    /// Modulation `m_αβ`.
    pub m: Cplx,
    /// DC-link duty.
    pub duty: f64,
}

/// The estimates of one sample instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Estimates {
    /// Line current `i_s,αβ` (A).
    pub i: Cplx,
    /// Capacitor voltage `v_c,αβ` (V).
    pub v: Cplx,
    /// DC-link current (A).
    pub i_dc: f64,
}

/// Filter state.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct MeasurementEstimator {
    v: Cplx,
    i: Cplx,
    e: Cplx,
    i_dc: f64,
    d0: f64,
    ripple: [Cplx; RIPPLE_HARMONICS.len()],
    /// Commands applied over the interval that ended at this sample.
    last: Applied,
    /// Commands applied over the interval that starts at this sample.
    now: Applied,
    /// Commands computed at this sample, applied from the next one.
    pending: Applied,
    /// False until the first sample initialized the estimates.
    primed: bool,
    /// The AC model at the identified resistance, once there is one.
    ac: Option<AcModel>,
}

/// The estimator's recipe for [`math::expm`]: scale until 4·max|m_ij| (a bound of the
/// 1-norm) is at most 1/2, then 16 Taylor terms, each divided by k.
const EXPM: math::ExpmRecipe =
    math::ExpmRecipe { scale_by: math::ScaleBy::EntryBound, scaled_norm: 0.5, terms: 16, step: math::TermStep::Divide };

/// Steady-state gain `K` of the Kalman filter `x⁺ = A x + w`, `y = H x + n` with
/// `cov w = Q`, `cov n = R`: the a-priori covariance `P` solves the filter's discrete
/// algebraic Riccati equation, found by the structure-preserving doubling algorithm
/// (quadratic convergence: a filter whose slowest mode has a time constant of 10⁵ samples
/// takes about 20 doublings), then `K = P Hᵀ (H P Hᵀ + R)⁻¹`.
fn riccati<const N: usize, const M: usize>(
    a: &SMatrix<f64, N, N>,
    h: &SMatrix<f64, M, N>,
    q: &SMatrix<f64, N, N>,
    r: &SMatrix<f64, M, M>,
) -> Option<SMatrix<f64, N, M>> {
    // dual of the control DARE: A₀ = Aᵀ, G₀ = Hᵀ R⁻¹ H, H₀ = Q; Hₖ → P
    let mut ak = a.transpose();
    let mut gk = h.transpose() * r.try_inverse()? * h;
    let mut pk = *q;
    let id = SMatrix::<f64, N, N>::identity();
    for _ in 0..RICCATI_MAX_DOUBLINGS {
        let w = (id + gk * pk).try_inverse()?;
        let a_next = ak * w * ak;
        let g_next = gk + ak * w * gk * ak.transpose();
        let p_next = pk + ak.transpose() * pk * w * ak;
        let scale = p_next.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        let moved = (p_next - pk).iter().fold(0.0f64, |m, x| m.max(x.abs()));
        (ak, gk, pk) = (a_next, g_next, (p_next + p_next.transpose()) * 0.5);
        if !scale.is_finite() {
            return None;
        }
        if moved <= RICCATI_TOL * scale {
            let s = h * pk * h.transpose() + r;
            return Some(pk * h.transpose() * s.try_inverse()?);
        }
    }
    None
}

impl EstimatorGains {
    /// Discrete models and steady-state gains for `m`.
    pub fn new(m: &EstimatorModel) -> Result<EstimatorGains, GainError> {
        let ts = m.ts;
        // AC block, per axis: d/dt [v, i, e] = Ac [v, i, e] + b i_w (filter capacitor,
        // cable and motor, EMF held), zero-order hold over Ts.
        let ac = AcModel::new(m.c_filter, m.r, m.l, ts);
        let a3 = Matrix3::from_fn(|r, c| ac.a[r][c]);
        let h3 = nalgebra::Matrix2x3::new(1.0, 0.0, 0.0, 0.0, 1.0, 0.0);
        // process noise: the inverter-current error through the capacitor, a tenth of that
        // error on the line current (the L-R model's), the EMF's change
        let q_v = m.q_iw * ts / m.c_filter;
        let q_i = MODEL_ERROR_SHARE * m.q_iw;
        let q3 = Matrix3::from_diagonal(&nalgebra::Vector3::new(q_v * q_v, q_i * q_i, m.q_e * m.q_e));
        let (sv, si) = (CLARKE_NOISE * m.sigma_v, CLARKE_NOISE * m.sigma_i);
        let r2 = Matrix2::new(sv * sv, 0.0, 0.0, si * si);
        let k3: Matrix3x2<f64> = riccati(&a3, &h3, &q3, &r2).ok_or(GainError::NotConverged("AC"))?;

        // DC block: i_dc⁺ = a i_dc + g (u + d0 + Σ Re(r_h at mid-sample)), d0 and the
        // phasors' magnitudes random walks, the phasors rotating at h·f_grid.
        let dc_a = math::exp(-m.r_dc * ts / m.l_dc);
        let dc_g = if m.r_dc > 0.0 { (1.0 - dc_a) / m.r_dc } else { ts / m.l_dc };
        let mut ripple_rot = [Cplx::ZERO; RIPPLE_HARMONICS.len()];
        let mut ripple_half = [Cplx::ZERO; RIPPLE_HARMONICS.len()];
        let mut ripple_lead = [Cplx::ZERO; RIPPLE_HARMONICS.len()];
        for (j, h) in RIPPLE_HARMONICS.iter().enumerate() {
            let w = 2.0 * PI * h * m.f_grid;
            ripple_rot[j] = Cplx::expj(w * ts);
            ripple_half[j] = Cplx::expj(0.5 * w * ts);
            ripple_lead[j] = Cplx::expj(m.lead * w * ts);
        }
        let mut a = SMatrix::<f64, NDC, NDC>::zeros();
        a[(0, 0)] = dc_a;
        a[(0, 1)] = dc_g;
        a[(1, 1)] = 1.0;
        for j in 0..RIPPLE_HARMONICS.len() {
            let (c, s) = (2 + 2 * j, 3 + 2 * j);
            let (hr, hh) = (ripple_rot[j], ripple_half[j]);
            // Re(r·half) = r_re half_re − r_im half_im
            a[(0, c)] = dc_g * hh.re;
            a[(0, s)] = -dc_g * hh.im;
            // r⁺ = r·rot
            a[(c, c)] = hr.re;
            a[(c, s)] = -hr.im;
            a[(s, c)] = hr.im;
            a[(s, s)] = hr.re;
        }
        let mut h = SMatrix::<f64, 1, NDC>::zeros();
        h[(0, 0)] = 1.0;
        // process noise: the disturbance's steps, a tenth of one step's effect on i_dc
        // itself (the model's own error)
        let q_idc = MODEL_ERROR_SHARE * dc_g * m.q_dc;
        let mut qd = SVector::<f64, NDC>::repeat(m.q_dc * m.q_dc);
        qd[0] = q_idc * q_idc;
        let q = SMatrix::<f64, NDC, NDC>::from_diagonal(&qd);
        let r = SMatrix::<f64, 1, 1>::new(m.sigma_i * m.sigma_i);
        let kd = riccati(&a, &h, &q, &r).ok_or(GainError::NotConverged("DC"))?;

        Ok(EstimatorGains {
            ac,
            c_l_ts: [m.c_filter, m.l, ts],
            ac_k: [[k3[(0, 0)], k3[(0, 1)]], [k3[(1, 0)], k3[(1, 1)]], [k3[(2, 0)], k3[(2, 1)]]],
            dc_a,
            dc_g,
            ripple_rot,
            ripple_half,
            ripple_lead,
            dc_k: std::array::from_fn(|j| kd[(j, 0)]),
        })
    }
}

impl EstimatorGains {
    /// The AC model at the lumped resistance `r` (Ω) (the gains stay those of `R_est`).
    pub fn ac_model(&self, r: f64) -> AcModel {
        let [c, l, ts] = self.c_l_ts;
        AcModel::new(c, r, l, ts)
    }
}

impl MeasurementEstimator {
    /// Whether every state value is finite.
    pub fn is_finite(&self) -> bool {
        self.v.is_finite()
            && self.i.is_finite()
            && self.e.is_finite()
            && self.i_dc.is_finite()
            && self.d0.is_finite()
            && self.ripple.iter().all(|r| r.is_finite())
            && self.last.m.is_finite()
            && self.last.duty.is_finite()
            && self.now.m.is_finite()
            && self.now.duty.is_finite()
            && self.pending.m.is_finite()
            && self.pending.duty.is_finite()
            && self.ac.is_none_or(|m| m.is_finite())
    }

    /// The DC-link disturbance (V) expected in the middle of the interval a command
    /// computed now is applied in, for the regulator's feed-forward.
    pub fn disturbance_ahead(&self, g: &EstimatorGains) -> f64 {
        let mut d = self.d0;
        for (j, r) in self.ripple.iter().enumerate() {
            d += (*r * g.ripple_lead[j]).re;
        }
        d
    }

    /// DC-link current (A) predicted for the next sample instant from this one's
    /// estimate and the commands applied in between (the instant a new modulation takes
    /// effect, docs/design.md §7).
    pub fn predict_i_dc(&self, v_mid: Cplx, g: &EstimatorGains, v_rect: f64) -> f64 {
        self.dc_prediction(self.now, v_mid, g, v_rect)
    }

    /// The DC filter's model over one sample from this instant's estimate, with the
    /// commands `applied` over it and the capacitor voltage `v_mid` in its middle:
    /// `i_dc⁺ = a i_dc + g (duty v_rect − 1.5 Re(m conj v) + d)`, d at mid-sample.
    fn dc_prediction(&self, applied: Applied, v_mid: Cplx, g: &EstimatorGains, v_rect: f64) -> f64 {
        let u = applied.duty * v_rect - POWER_FACTOR * applied.m.dot(v_mid);
        let mut d = self.d0;
        for (j, r) in self.ripple.iter().enumerate() {
            d += (*r * g.ripple_half[j]).re;
        }
        (g.dc_a * self.i_dc + g.dc_g * (u + d)).max(0.0)
    }

    /// One sample: predicts the estimates from the last instant over the interval that
    /// just ended (with the commands applied over it and the rotation `half` =
    /// `e^{j·0.5·ω̂_e·Ts}` of the back-EMF), then corrects them with the samples `i`,
    /// `v` (αβ) and `i_dc`. The first call takes the samples as they are.
    pub fn update(&mut self, i: Cplx, v: Cplx, i_dc: f64, half: Cplx, v_rect: f64, g: &EstimatorGains) -> Estimates {
        if !self.primed {
            let (last, now, pending, ac) = (self.last, self.now, self.pending, self.ac);
            *self = MeasurementEstimator { v, i, i_dc, primed: true, last, now, pending, ac, ..Default::default() };
            return Estimates { i, v, i_dc };
        }
        // DC prediction over the interval that ended (DC filter model, module doc).
        let i_dc_prev = self.i_dc;
        let i_dc_pred = self.dc_prediction(self.last, self.v * half, g, v_rect);
        for (j, r) in self.ripple.iter_mut().enumerate() {
            *r = *r * g.ripple_rot[j];
        }
        // AC prediction (AC filter model): i_w over the interval from the mean i_dc, the
        // EMF at mid-interval for the coupling, rotated a whole sample.
        let i_w = self.last.m.scale(0.5 * (i_dc_prev + i_dc_pred));
        let e_mid = self.e * half;
        let ac = self.ac.as_ref().unwrap_or(&g.ac);
        let (a, b) = (&ac.a, &ac.b);
        let v_pred = self.v.scale(a[0][0]) + self.i.scale(a[0][1]) + e_mid.scale(a[0][2]) + i_w.scale(b[0]);
        let i_pred = self.v.scale(a[1][0]) + self.i.scale(a[1][1]) + e_mid.scale(a[1][2]) + i_w.scale(b[1]);
        let e_pred = e_mid * half;
        // Corrections by the steady-state gains.
        let (nv, ni) = (v - v_pred, i - i_pred);
        let k = &g.ac_k;
        self.v = v_pred + nv.scale(k[0][0]) + ni.scale(k[0][1]);
        self.i = i_pred + nv.scale(k[1][0]) + ni.scale(k[1][1]);
        self.e = e_pred + nv.scale(k[2][0]) + ni.scale(k[2][1]);
        let n_dc = i_dc - i_dc_pred;
        self.i_dc = (i_dc_pred + g.dc_k[0] * n_dc).max(0.0);
        self.d0 += g.dc_k[1] * n_dc;
        for (j, r) in self.ripple.iter_mut().enumerate() {
            *r += Cplx::new(g.dc_k[2 + 2 * j], g.dc_k[3 + 2 * j]).scale(n_dc);
        }
        Estimates { i: self.i, v: self.v, i_dc: self.i_dc }
    }

    /// A new sample instant: the commands computed at the last one now apply.
    pub fn next_sample(&mut self) {
        self.last = self.now;
        self.now = self.pending;
    }

    /// Records the commands computed at this sample, which apply over the interval that
    /// starts at the next one (one cycle of computation delay, module doc of the
    /// controller); a later call in the same sample replaces them.
    pub fn set_command(&mut self, next: Applied) {
        self.pending = next;
    }

    /// A fresh start: the next sample initializes the estimates again, with the model at
    /// `R_est` (the record of the commands stays, they were applied).
    pub fn restart(&mut self) {
        self.primed = false;
        self.ac = None;
    }

    /// From now on the AC model is `model` (the resistance identified at standstill).
    pub fn set_model(&mut self, model: AcModel) {
        self.ac = Some(model);
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng, rngs::StdRng};
    use rand_distr::StandardNormal;

    /// The drive's figures (controller defaults) with the noise of issue 10.
    fn model() -> EstimatorModel {
        EstimatorModel {
            ts: 1e-4,
            c_filter: 50e-6,
            r: 13.92,
            l: 14.26e-3,
            l_dc: 10e-3,
            r_dc: 0.1,
            f_grid: 60.0,
            sigma_i: 0.25,
            sigma_v: 5.0,
            q_iw: 0.03,
            q_e: 0.002,
            q_dc: 0.003,
            lead: 1.5,
        }
    }

    #[test]
    fn doubling_solves_the_filter_riccati_equation() {
        // a 2-state system, against the plain recursion run to its fixed point
        let a = SMatrix::<f64, 2, 2>::new(0.99, 0.01, -0.02, 0.97);
        let h = SMatrix::<f64, 1, 2>::new(1.0, 0.0);
        let q = SMatrix::<f64, 2, 2>::new(1e-4, 0.0, 0.0, 4e-6);
        let r = SMatrix::<f64, 1, 1>::new(0.04);
        let k = riccati(&a, &h, &q, &r).unwrap();
        let mut p = q;
        let mut k_plain = SMatrix::<f64, 2, 1>::zeros();
        for _ in 0..200_000 {
            let pp = a * p * a.transpose() + q;
            k_plain = pp * h.transpose() / (h * pp * h.transpose() + r)[(0, 0)];
            p = (SMatrix::<f64, 2, 2>::identity() - k_plain * h) * pp;
        }
        assert!((k - k_plain).abs().max() < 1e-12 * k.abs().max(), "{k} vs {k_plain}");
    }

    #[test]
    fn model_discretization_is_exact_for_the_lc_filter() {
        // C dv/dt = −i, L di/dt = v − R i: the energy-conserving case R = 0 keeps
        // v²C + i²L over many samples (ZOH of the exact exponential)
        let m = AcModel::new(50e-6, 0.0, 14.26e-3, 1e-4);
        let (mut v, mut i) = (100.0, 0.0);
        let w0 = 100.0f64.powi(2) * 50e-6;
        for _ in 0..10_000 {
            (v, i) = (m.a[0][0] * v + m.a[0][1] * i, m.a[1][0] * v + m.a[1][1] * i);
        }
        let w = v * v * 50e-6 + i * i * 14.26e-3;
        assert!((w / w0 - 1.0).abs() < 1e-9, "energy ratio {}", w / w0);
    }

    /// Runs the estimator on the filter models themselves in steady state — a modulation
    /// of constant magnitude turning with the EMF at 30 Hz, as in the drive at 300 rpm,
    /// and the duty that balances the DC link — with a 360 Hz ripple on the DC-link
    /// voltage and noise on the samples; returns the rms errors of the raw samples and of
    /// the estimates over the last half, for i_dc, v_α, i_α, and the peak-to-peak of the
    /// true i_dc there.
    fn track(noise: f64, ripple: f64) -> ([f64; 3], [f64; 3], f64) {
        let p = model();
        let g = EstimatorGains::new(&p).unwrap();
        let (ts, c, l, r) = (p.ts, p.c_filter, p.l, p.r);
        let mut rng = StdRng::seed_from_u64(7);
        let mut gauss = |s: f64| s * rng.sample::<f64, _>(StandardNormal);
        let (v_rect, omega) = (648.0, 188.5);
        // true state: i_dc, v, i, e (complex, e turning at omega)
        let (mut i_dc, mut v, mut i) = (8.0, Cplx::new(150.0, 0.0), Cplx::new(6.0, 1.0));
        let mut e = Cplx::new(0.0, 130.0);
        // the modulation at 0.8 that gives i_w ahead of e by a fixed angle, and the duty
        // that holds i_dc there (DC side 1.5 Re(m conj v), v from the steady state)
        let m0 = Cplx::new(0.8, 0.0) * Cplx::expj(1.2);
        let m_at = |k: usize| m0 * Cplx::expj(omega * (k as f64 + 0.5) * ts);
        let mut est = MeasurementEstimator::default();
        let half = Cplx::expj(0.5 * omega * ts);
        let (mut raw, mut fil, mut n) = ([0.0; 3], [0.0; 3], 0);
        let (mut lo, mut hi) = (f64::MAX, f64::MIN);
        let steps = 40_000;
        let fine = 20;
        for k in 0..steps {
            let t = k as f64 * ts;
            let y_i = i + Cplx::new(gauss(noise * p.sigma_i), gauss(noise * p.sigma_i)).scale(CLARKE_NOISE);
            let y_v = v + Cplx::new(gauss(noise * p.sigma_v), gauss(noise * p.sigma_v)).scale(CLARKE_NOISE);
            let y_dc = i_dc + gauss(noise * p.sigma_i);
            // the DC side's steady state for this interval's modulation, and a proportional
            // hold of i_dc at 8 A on the truth (the test is of the estimate, not of the
            // regulator)
            let ff = 1.5 * m_at(k + 1).dot(v * half * half * half) + p.r_dc * i_dc;
            let duty = (ff + 20.0 * (8.0 - i_dc)) / v_rect;
            est.next_sample();
            let x = est.update(y_i, y_v, y_dc, half, v_rect, &g);
            est.set_command(Applied { m: m_at(k + 1), duty });
            if k == 0 {
                // the command for [0, Ts) was the same rule one sample earlier
                est.next_sample();
                est.set_command(Applied { m: m_at(k + 1), duty });
                est.last = Applied { m: m_at(0), duty };
                est.now = Applied { m: m_at(1), duty };
            }
            if k > steps / 2 {
                for (acc, err) in raw.iter_mut().zip([y_dc - i_dc, (y_v - v).re, (y_i - i).re]) {
                    *acc += err * err;
                }
                for (acc, err) in fil.iter_mut().zip([x.i_dc - i_dc, (x.v - v).re, (x.i - i).re]) {
                    *acc += err * err;
                }
                n += 1;
                (lo, hi) = (lo.min(i_dc), hi.max(i_dc));
            }
            // the plant over one sample (fine Euler steps) under the command for [k, k+1)
            let (m_now, d_now) = (est.now.m, est.now.duty);
            for j in 0..fine {
                let tj = t + j as f64 * ts / fine as f64;
                let dt = ts / fine as f64;
                let vr = v_rect + ripple * (2.0 * PI * 360.0 * tj).cos();
                let di_dc = (d_now * vr - 1.5 * m_now.dot(v) - p.r_dc * i_dc) / p.l_dc;
                let dv = (m_now.scale(i_dc) - i).scale(1.0 / c);
                let di = (v - i.scale(r) - e).scale(1.0 / l);
                i_dc += di_dc * dt;
                v += dv.scale(dt);
                i += di.scale(dt);
                e = e * Cplx::expj(omega * dt);
            }
        }
        (raw.map(|s| (s / n as f64).sqrt()), fil.map(|s| (s / n as f64).sqrt()), hi - lo)
    }

    #[test]
    fn estimates_are_quieter_than_the_samples_by_an_order_of_magnitude() {
        let (raw, fil, _) = track(1.0, 0.0);
        for (name, r, f) in [("i_dc", raw[0], fil[0]), ("v_alpha", raw[1], fil[1]), ("i_alpha", raw[2], fil[2])] {
            assert!(f < 0.1 * r, "{name}: rms error {f:.4} of the estimate against {r:.4} of the samples");
        }
    }

    #[test]
    fn the_rectifier_ripple_is_tracked_without_noise() {
        // a 37 V ripple at 360 Hz (the 6-pulse bridge's 6th harmonic at 648 V) moves i_dc
        // by about 1.3 A peak to peak against this regulator; the estimate follows it
        // within a few mA
        let (_, fil, ripple) = track(0.0, 37.0);
        assert!(ripple > 1.0, "true i_dc ripple {ripple} A");
        assert!(fil[0] < 0.01, "i_dc rms error {} A", fil[0]);
        assert!(fil[1] < 0.05 && fil[2] < 0.01, "v {} V, i {} A", fil[1], fil[2]);
    }

    #[test]
    fn gains_are_the_same_bits_every_time() {
        let a = EstimatorGains::new(&model()).unwrap();
        let b = EstimatorGains::new(&model()).unwrap();
        assert_eq!(format!("{a:?}"), format!("{b:?}"));
    }
}
