//! Zero-current calibration at the start of align (docs/design.md §4.3): before any current flows
//! the seven measurements (`i_a`, `i_b`, `i_c`, `v_a`, `v_b`, `v_c`, `i_dc`) read only their
//! sensors' offsets and noise, so over `t_calibrate` the controller takes
//!
//! `offset_k = mean(y_k)`,  `σ_k = √(mean(y_k²) − mean(y_k)²)`
//!
//! per channel. The offsets are subtracted from every later sample of this start; the
//! largest current and voltage σ choose the measurement estimator and the sensorless
//! bandwidths (`noise_tuning`).
//!
//! Owns: the accumulators and the plausibility test. Must not touch: the sequencer (the
//! controller decides when to feed and when to finish), the control law.

use serde::{Deserialize, Serialize};

/// Channels, in the order of [`Sample`]: three phase currents, three voltages, `i_dc`.
pub const CHANNELS: usize = 7;

/// One sample of the seven measurements, in the order `i_a i_b i_c v_a v_b v_c i_dc`.
pub type Sample = [f64; CHANNELS];

/// Whether channel `k` of a [`Sample`] is a current (else a voltage).
pub const fn is_current(k: usize) -> bool {
    k < 3 || k == 6
}

/// Running sums of the calibration.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibration {
    sum: Sample,
    sum_sq: Sample,
    samples: u32,
}

/// What the calibration found.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Calibrated {
    /// Offset of each channel, subtracted from every later sample (A or V).
    pub offsets: Sample,
    /// Largest noise (standard deviation) of the current channels (A).
    pub sigma_i: f64,
    /// Largest noise of the voltage channels (V).
    pub sigma_v: f64,
}

impl Calibrated {
    /// The sensor noise the estimator is tuned for: the measured noise, floored at the
    /// thresholds (`noise_threshold_i` A, `noise_threshold_v` V) that turn it on.
    pub fn estimator_sigmas(&self, floor_i: f64, floor_v: f64) -> (f64, f64) {
        (self.sigma_i.max(floor_i), self.sigma_v.max(floor_v))
    }
}

/// The outcome of [`Calibration::finish`].
#[derive(Clone, Debug, PartialEq)]
pub enum CalibrationResult {
    /// Offsets and noise from this many samples, accepted.
    Accepted { cal: Calibrated, samples: u32 },
    /// Not usable (a current flowed or the rotor turned); why, for the log.
    Rejected(String),
}

impl Calibration {
    /// Whether every sum is finite.
    pub fn is_finite(&self) -> bool {
        self.sum.iter().chain(&self.sum_sq).all(|x| x.is_finite())
    }

    /// Adds one sample.
    pub fn add(&mut self, y: &Sample) {
        for (k, &x) in y.iter().enumerate() {
            self.sum[k] += x;
            self.sum_sq[k] += x * x;
        }
        self.samples += 1;
    }

    /// Offsets and noise, accepted when no current channel's offset or noise exceeds
    /// `i_limit` and no voltage channel's exceeds `v_limit` (larger values mean a
    /// current flowed or a turning rotor's EMF was read, not a sensor error).
    pub fn finish(&self, i_limit: f64, v_limit: f64) -> CalibrationResult {
        if self.samples == 0 {
            return CalibrationResult::Rejected("no sample in the calibration window".into());
        }
        let n = f64::from(self.samples);
        let mut cal = Calibrated::default();
        for (k, name) in NAMES.iter().enumerate() {
            let mean = self.sum[k] / n;
            // σ² = mean(y²) − mean(y)², never below 0 in floating point
            let sigma = (self.sum_sq[k] / n - mean * mean).max(0.0).sqrt();
            let (limit, unit) = if is_current(k) { (i_limit, "A") } else { (v_limit, "V") };
            if !(mean.abs() <= limit && sigma <= limit) {
                return CalibrationResult::Rejected(format!(
                    "channel {name} reads mean {mean:.4} {unit}, noise {sigma:.4} {unit} at zero current (limit {limit:.3} \
                     {unit}): a current flowed or the rotor turned; offsets stay 0"
                ));
            }
            cal.offsets[k] = mean;
            if is_current(k) {
                cal.sigma_i = cal.sigma_i.max(sigma);
            } else {
                cal.sigma_v = cal.sigma_v.max(sigma);
            }
        }
        CalibrationResult::Accepted { cal, samples: self.samples }
    }
}

/// Channel names, in the order of [`Sample`].
pub const NAMES: [&str; CHANNELS] = ["i_a", "i_b", "i_c", "v_a", "v_b", "v_c", "i_dc"];

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn offsets_and_noise_are_the_mean_and_standard_deviation_of_each_channel() {
        let mut c = Calibration::default();
        for k in 0..1000 {
            let s = if k % 2 == 0 { 1.0 } else { -1.0 };
            c.add(&[0.1 + 0.02 * s, -0.2, 0.0, 5.0 + 2.0 * s, 0.0, -3.0, 0.3]);
        }
        let CalibrationResult::Accepted { cal, samples } = c.finish(1.0, 10.0) else { panic!() };
        assert_eq!(samples, 1000);
        let want = [0.1, -0.2, 0.0, 5.0, 0.0, -3.0, 0.3];
        for (k, (got, want)) in cal.offsets.iter().zip(want).enumerate() {
            assert!((got - want).abs() < 1e-12, "{k}: {got}");
        }
        assert!((cal.sigma_i - 0.02).abs() < 1e-9, "{}", cal.sigma_i);
        assert!((cal.sigma_v - 2.0).abs() < 1e-9, "{}", cal.sigma_v);
    }

    #[test]
    fn a_current_or_a_turning_rotor_in_the_window_is_refused() {
        let mut c = Calibration::default();
        c.add(&[2.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let CalibrationResult::Rejected(why) = c.finish(1.0, 10.0) else { panic!() };
        assert!(why.contains("i_a"), "{why}");
        assert!(matches!(Calibration::default().finish(1.0, 1.0), CalibrationResult::Rejected(_)));
    }
}
