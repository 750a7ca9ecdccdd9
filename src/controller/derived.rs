//! What the controller derives from its parameters (docs/design.md §4): the PLL gains and
//! filter coefficients of each stage ([`Derived`]), the measurement estimator's gains
//! ([`estimator_gains`]), and what the zero-current calibration of a start set from the noise
//! it measured ([`Tuning`]).
//!
//! Owns: these constants and how they are computed. Must not touch: the controller's state
//! and sequencer (the controller decides when to derive them again), FMI.

use super::estimator::{EstimatorGains, EstimatorModel};
use super::observer::EmfObserver;
use super::pll::Pll;
use super::{ControllerError, ControllerParams, calibrate::Calibrated, math};
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// Samples from a sample instant to the middle of the interval in which the command
/// computed there is applied (one cycle of computation delay, then half a cycle).
const ESTIMATOR_LEAD: f64 = 1.5;

/// Seconds per minute over one revolution in radians: rpm = rad/s · 60/(2π).
const RPM_PER_RAD_S: f64 = 60.0 / (2.0 * PI);

/// Constants derived once from the parameters.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub(super) struct Derived {
    pub(super) obs_a: f64,
    pub(super) pll_kp: f64,
    pub(super) pll_ki: f64,
    pub(super) speed_a: f64,
    /// PLL gains and speed-filter coefficient once sensorless.
    pub(super) pll_kp_run: f64,
    pub(super) pll_ki_run: f64,
    pub(super) speed_a_run: f64,
    /// The same once sensorless with sensors that the calibration found noisy.
    pub(super) pll_kp_noisy: f64,
    pub(super) pll_ki_noisy: f64,
    pub(super) speed_a_noisy: f64,
    /// Coefficient of the low-pass on the EMF across the align vector.
    pub(super) align_a: f64,
    /// Coefficient of the low-pass on the PLL speed the I-f stabilizer uses.
    pub(super) stab_a: f64,
    /// rpm (mechanical) per rad/s (electrical).
    pub(super) rpm_per_rad: f64,
    /// I-f final electrical speed (rad/s).
    pub(super) omega_if: f64,
    /// I-f electrical acceleration (rad/s²).
    pub(super) accel_if: f64,
    /// Models and gains of the measurement estimator, when it is on (behind a pointer:
    /// they are read only with the estimator on, and keep the controller's state small).
    pub(super) est: Option<Box<EstimatorGains>>,
}

impl Derived {
    pub(super) fn new(p: &ControllerParams) -> Result<Derived, ControllerError> {
        let (pll_kp, pll_ki) = Pll::gains(p.pll_bandwidth, p.pll_damping);
        let (pll_kp_run, pll_ki_run) = Pll::gains(p.pll_bandwidth_sensorless, p.pll_damping);
        let (pll_kp_noisy, pll_ki_noisy) = Pll::gains(p.pll_bandwidth_noisy, p.pll_damping);
        let rpm_per_rad = RPM_PER_RAD_S / p.pole_pairs as f64;
        // with noise_tuning the calibration decides on the estimator (Controller::finish_calibration)
        let est = if p.estimator && !p.noise_tuning {
            Some(Box::new(estimator_gains(p, p.est_sigma_i, p.est_sigma_v).map_err(|message| ControllerError {
                parameter: "estimator",
                message: format!("{message}, or set estimator = false"),
            })?))
        } else {
            None
        };
        Ok(Derived {
            obs_a: EmfObserver::coefficient(p.observer_bandwidth, p.ts),
            pll_kp,
            pll_ki,
            speed_a: 1.0 - math::exp(-p.speed_filter_bandwidth * p.ts),
            pll_kp_run,
            pll_ki_run,
            speed_a_run: 1.0 - math::exp(-p.speed_filter_bandwidth_sensorless * p.ts),
            pll_kp_noisy,
            pll_ki_noisy,
            speed_a_noisy: 1.0 - math::exp(-p.speed_filter_bandwidth_noisy * p.ts),
            align_a: 1.0 - math::exp(-p.align_damping_bandwidth * p.ts),
            stab_a: 1.0 - math::exp(-p.if_damping_bandwidth * p.ts),
            rpm_per_rad,
            omega_if: p.if_speed / rpm_per_rad,
            accel_if: p.ramp_rate / rpm_per_rad,
            est,
        })
    }
}

/// The measurement estimator's gains for sensor noise `sigma_i` (A) and `sigma_v` (V) and
/// the process noise of the parameters; `Err` says what to change.
pub(super) fn estimator_gains(p: &ControllerParams, sigma_i: f64, sigma_v: f64) -> Result<EstimatorGains, String> {
    let model = EstimatorModel {
        ts: p.ts,
        c_filter: p.c_filter,
        r: p.r_est,
        l: p.l_est,
        l_dc: p.l_dc_est,
        r_dc: p.r_dc_est,
        f_grid: p.f_grid_est,
        sigma_i,
        sigma_v,
        q_iw: p.est_q_iw,
        q_e: p.est_q_e,
        q_dc: p.est_q_dc,
        lead: ESTIMATOR_LEAD,
    };
    EstimatorGains::new(&model).map_err(|e| {
        format!(
            "{e}: the estimator's gains do not settle for sensor noise {sigma_i} A / {sigma_v} V; make est_q_iw, \
             est_q_e and est_q_dc larger against it"
        )
    })
}

/// What the zero-current calibration of this start set (`noise_tuning`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub(super) struct Tuning {
    /// Offsets and noise found (zero offsets while none is accepted).
    pub(super) cal: Calibrated,
    /// The sensors were found noisy: narrow sensorless bandwidths.
    pub(super) noisy: bool,
    /// The estimator's gains chosen from the measured noise (noisy sensors only).
    pub(super) est: Option<Box<EstimatorGains>>,
}
