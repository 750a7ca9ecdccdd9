//! Identification of the lumped resistance `R = R_s + R_c` of motor and cable at standstill.
//!
//! During the align stage the rotor stands still and carries a constant current, so the
//! surface voltage is the resistive drop alone: `v_c = R i_s` (no back-EMF, `di/dt = 0`).
//! Over the last `r_ident_window` seconds of align (after the current ramp and the
//! rotor's settling) the estimate is the least-squares fit over the αβ samples,
//!
//! `R = Σ (v_α i_α + v_β i_β) / Σ (i_α² + i_β²)`,
//!
//! which averages the sensor noise: with independent noise of standard deviation σ_v on
//! each voltage and σ_i on each current (αβ components σ·√(2/3) in the amplitude-invariant
//! transform), N samples and the align current |i|, the random error is about
//! `σ_v √(2/3) / (|i| √N)` and the current noise biases the estimate low by the factor
//! `|i|² / (|i|² + 4σ_i²/3)`; ADC quantization below the noise adds to σ. With the
//! defaults (|i| = 7 A, N = 2000 samples of 0.2 s) and 0.5 % noise on 50 A / 1000 V full
//! scales that is about 0.05 Ω random and 0.1 % bias on 13.9 Ω.
//!
//! Owns: the accumulators and the acceptance test. Must not touch: the sequencer (the
//! controller decides when to feed and when to finish), the measurements' Clarke
//! transform.

use serde::{Deserialize, Serialize};

use super::transforms::Cplx;

/// Running sums of the least-squares fit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct ResistanceFit {
    /// Σ v·i (W).
    sum_vi: f64,
    /// Σ |i|² (A²).
    sum_ii: f64,
    /// Samples taken.
    samples: u32,
}

/// The outcome of [`ResistanceFit::finish`].
#[derive(Clone, Debug, PartialEq)]
pub enum Identified {
    /// The estimate (Ω) from this many samples, accepted.
    Accepted { r: f64, samples: u32 },
    /// No usable estimate; why, for the log (the controller keeps `R_est`).
    Rejected(String),
}

impl ResistanceFit {
    /// Add one sample of the surface current and voltage (αβ).
    pub fn add(&mut self, i: Cplx, v: Cplx) {
        self.sum_vi += v.re * i.re + v.im * i.im;
        self.sum_ii += i.norm_sqr();
        self.samples += 1;
    }

    /// The estimate, accepted when the mean current is at least `i_min` and the result
    /// lies within [`R_est / ratio_max`, `R_est · ratio_max`].
    pub fn finish(&self, r_est: f64, ratio_max: f64, i_min: f64) -> Identified {
        if self.samples == 0 {
            return Identified::Rejected("no sample in the identification window".into());
        }
        let i_rms = (self.sum_ii / f64::from(self.samples)).sqrt();
        if i_rms < i_min || i_rms.is_nan() {
            return Identified::Rejected(format!(
                "the align current was {i_rms:.3} A, below {i_min:.3} A (half of i_start): too small to identify R"
            ));
        }
        let r = self.sum_vi / self.sum_ii;
        let (lo, hi) = (r_est / ratio_max, r_est * ratio_max);
        if !(r.is_finite() && r >= lo && r <= hi) {
            return Identified::Rejected(format!(
                "R = {r:.4} Ohm is outside [{lo:.4}, {hi:.4}] Ohm (R_est = {r_est} Ohm, r_ident_ratio_max = \
                 {ratio_max}): check the wiring and R_est"
            ));
        }
        Identified::Accepted { r, samples: self.samples }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_purely_resistive_sample_set_gives_its_resistance() {
        let mut f = ResistanceFit::default();
        for k in 0..100 {
            let i = Cplx::new(7.0, 0.01 * f64::from(k));
            f.add(i, i.scale(15.3));
        }
        match f.finish(13.92, 3.0, 3.5) {
            Identified::Accepted { r, samples } => {
                assert!((r - 15.3).abs() < 1e-12, "{r}");
                assert_eq!(samples, 100);
            }
            other => panic!("{other:?}"),
        }
    }

    #[test]
    fn too_small_a_current_or_an_implausible_value_is_rejected_with_the_reason() {
        let mut f = ResistanceFit::default();
        f.add(Cplx::new(1.0, 0.0), Cplx::new(14.0, 0.0));
        assert!(matches!(f.finish(13.92, 3.0, 3.5), Identified::Rejected(ref w) if w.contains("below")));
        let mut f = ResistanceFit::default();
        f.add(Cplx::new(7.0, 0.0), Cplx::new(7.0 * 100.0, 0.0));
        assert!(matches!(f.finish(13.92, 3.0, 3.5), Identified::Rejected(ref w) if w.contains("outside")));
        assert!(matches!(ResistanceFit::default().finish(13.92, 3.0, 3.5), Identified::Rejected(_)));
    }
}
