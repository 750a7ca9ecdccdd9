//! The plant's outputs (docs/design.md §3 outputs): the surface measurements through the
//! sensors, the true quantities for verification, and the queries on the state.
//!
//! Owns: [`Plant::outputs`], [`Plant::ideal_outputs`] and the state queries. Must not touch:
//! the integration, the sensor models themselves (`sensors.rs`), the parameters, FMI.

use super::*;

impl Plant {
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
