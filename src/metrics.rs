//! Startup figures of DESIGN.md §5 computed from sampled signals.
//!
//! Owns only pure functions of arrays (time, true speed, true currents, angles) and the
//! timeline; it knows nothing of how the arrays were produced (direct simulation, FMU
//! co-simulation or a CSV) and must not depend on the plant or the controller.

use serde::Serialize;

/// Threshold of the convergence time `t_conv` (deg) (DESIGN §5).
pub const T_CONV_TOL_DEG: f64 = 2.0;

/// The timeline the figures refer to.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Timeline {
    /// First terminal switch `t_terminal2` (s).
    pub t_terminal2: f64,
    /// Second terminal switch `t_terminal3` (s).
    pub t_terminal3: f64,
    /// End of the run (s).
    pub stop: f64,
    /// Speed reference `n_ref` (rpm).
    pub n_ref: f64,
    /// Length of the final window for `di_osc` and `angle_err` (s) ([4.5, 5.0] s in §5).
    pub window: f64,
}

impl Timeline {
    /// The "paper" scenario of DESIGN §5: switches at 3.0 and 3.5 s, stop 5 s, 300 rpm.
    pub fn paper() -> Timeline {
        Timeline { t_terminal2: 3.0, t_terminal3: 3.5, stop: 5.0, n_ref: 300.0, window: 0.5 }
    }
}

/// The startup figures of DESIGN §5, all from the plant's true quantities.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StartupMetrics {
    /// Max |n − n_ref| over [t_terminal2, t_terminal3) (rpm) — T1→T2 disturbance.
    pub dn_t12: f64,
    /// Max |n − n_ref| over [t_terminal3, stop] (rpm) — the paper's 11 rpm.
    pub dn_t23: f64,
    /// Max |n − n_ref| over [t_terminal2, stop] (rpm) — comparison with the baseline.
    pub dn_switch: f64,
    /// Larger peak-to-peak of true i_q and i_d over [stop − window, stop] (A) — 0.09 A.
    pub di_osc: f64,
    /// Time after t_terminal3 until |wrap(theta_ctrl − theta_e)| stays below 2° (s);
    /// `None` if it never does.
    pub t_conv: Option<f64>,
    /// Mean |wrap(theta_ctrl − theta_e)| over [stop − window, stop] (deg).
    pub angle_err_deg: f64,
}

/// Wraps an angle to [−π, π).
pub use crate::math::wrap;

/// Indices whose time lies in `[t0, t1)` (or `[t0, t1]` when `closed`).
fn window(time: &[f64], t0: f64, t1: f64, closed: bool) -> impl Iterator<Item = usize> + '_ {
    time.iter().enumerate().filter(move |(_, t)| **t >= t0 && (**t < t1 || (closed && **t <= t1))).map(|(i, _)| i)
}

/// Max |x − x_ref| over the window (0 when the window is empty).
pub fn max_abs_dev(time: &[f64], x: &[f64], x_ref: f64, t0: f64, t1: f64, closed: bool) -> f64 {
    window(time, t0, t1, closed).fold(0.0, |m, i| m.max((x[i] - x_ref).abs()))
}

/// Peak-to-peak of x over [t0, t1] (0 when the window is empty).
pub fn peak_to_peak(time: &[f64], x: &[f64], t0: f64, t1: f64) -> f64 {
    let (lo, hi) =
        window(time, t0, t1, true).fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), i| (lo.min(x[i]), hi.max(x[i])));
    if hi >= lo { hi - lo } else { 0.0 }
}

/// Time after `t0` until `|err|` stays below `tol` up to the end of the record: `Some(0)`
/// if it never reaches `tol` from `t0` on, `None` if it is still above at the last sample.
pub fn settling_time(time: &[f64], err: &[f64], t0: f64, tol: f64) -> Option<f64> {
    let idx: Vec<usize> = window(time, t0, f64::INFINITY, true).collect();
    let last_bad = idx.iter().rposition(|&i| err[i].abs() >= tol || err[i].is_nan());
    match last_bad {
        None => Some(0.0),
        Some(p) if p + 1 == idx.len() => None,
        Some(p) => Some(time[idx[p + 1]] - t0),
    }
}

/// All DESIGN §5 figures. Arrays: `time` (s), true `speed` (rpm), true `i_d`, `i_q` (A),
/// `theta_ctrl` and true `theta_e` (rad), same length.
pub fn startup_metrics(
    time: &[f64],
    speed: &[f64],
    i_d: &[f64],
    i_q: &[f64],
    theta_ctrl: &[f64],
    theta_e: &[f64],
    tl: &Timeline,
) -> StartupMetrics {
    let n = time.len();
    assert!(
        [speed.len(), i_d.len(), i_q.len(), theta_ctrl.len(), theta_e.len()].iter().all(|&l| l == n),
        "startup_metrics: all arrays must have the length of `time`"
    );
    let err: Vec<f64> = theta_ctrl.iter().zip(theta_e).map(|(c, e)| wrap(c - e)).collect();
    let t_osc = tl.stop - tl.window;
    let (mut sum, mut cnt) = (0.0, 0usize);
    for i in window(time, t_osc, tl.stop, true) {
        sum += err[i].abs();
        cnt += 1;
    }
    StartupMetrics {
        dn_t12: max_abs_dev(time, speed, tl.n_ref, tl.t_terminal2, tl.t_terminal3, false),
        dn_t23: max_abs_dev(time, speed, tl.n_ref, tl.t_terminal3, tl.stop, true),
        dn_switch: max_abs_dev(time, speed, tl.n_ref, tl.t_terminal2, tl.stop, true),
        di_osc: peak_to_peak(time, i_q, t_osc, tl.stop).max(peak_to_peak(time, i_d, t_osc, tl.stop)),
        t_conv: settling_time(time, &err, tl.t_terminal3, T_CONV_TOL_DEG.to_radians()),
        angle_err_deg: if cnt > 0 { (sum / cnt as f64).to_degrees() } else { f64::NAN },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(dt: f64, t_end: f64) -> Vec<f64> {
        (0..=((t_end / dt).round() as usize)).map(|k| k as f64 * dt).collect()
    }

    #[test]
    fn speed_deviations_use_their_windows() {
        let t = grid(1e-3, 5.0);
        // +4 rpm bump in [3.2, 3.3), −7 rpm in [4.0, 4.1), 20 rpm before t2 (ignored).
        let n: Vec<f64> = t
            .iter()
            .map(|&t| {
                300.0
                    + if (3.2..3.3).contains(&t) { 4.0 } else { 0.0 }
                    + if (4.0..4.1).contains(&t) { -7.0 } else { 0.0 }
                    + if t < 2.9 { 20.0 } else { 0.0 }
            })
            .collect();
        let z = vec![0.0; t.len()];
        let m = startup_metrics(&t, &n, &z, &z, &z, &z, &Timeline::paper());
        assert!((m.dn_t12 - 4.0).abs() < 1e-12);
        assert!((m.dn_t23 - 7.0).abs() < 1e-12);
        assert!((m.dn_switch - 7.0).abs() < 1e-12);
    }

    #[test]
    fn current_oscillation_is_larger_peak_to_peak_of_id_and_iq() {
        let t = grid(1e-4, 5.0);
        let iq: Vec<f64> = t.iter().map(|&t| 2.0 + 0.01 * (100.0 * t).sin()).collect();
        // A large i_d excursion before the window does not count.
        let id: Vec<f64> = t.iter().map(|&t| if t < 4.4 { 5.0 } else { 0.03 * (50.0 * t).cos() }).collect();
        let z = vec![0.0; t.len()];
        let n = vec![300.0; t.len()];
        let m = startup_metrics(&t, &n, &id, &iq, &z, &z, &Timeline::paper());
        assert!((m.di_osc - 0.06).abs() < 1e-4, "{}", m.di_osc);
    }

    #[test]
    fn convergence_time_and_angle_error_wrap_differences() {
        let t = grid(1e-4, 5.0);
        // Error 10° decaying to 0.5° by t = 3.8 s; angles around the ±π seam.
        let err_deg = |t: f64| if t < 3.8 { 10.0 } else { 0.5 };
        let th_e: Vec<f64> = t.iter().map(|&t| wrap(3.1 + 200.0 * t)).collect();
        let th_c: Vec<f64> = t.iter().zip(&th_e).map(|(&t, &e)| wrap(e + f64::to_radians(err_deg(t)))).collect();
        let n = vec![300.0; t.len()];
        let z = vec![0.0; t.len()];
        let m = startup_metrics(&t, &n, &z, &z, &th_c, &th_e, &Timeline::paper());
        assert!((m.t_conv.unwrap() - 0.3).abs() < 2e-4, "{:?}", m.t_conv);
        assert!((m.angle_err_deg - 0.5).abs() < 1e-6, "{}", m.angle_err_deg);
    }

    #[test]
    fn convergence_time_is_none_when_error_never_settles() {
        let t = grid(1e-3, 5.0);
        let e: Vec<f64> = t.iter().map(|&t| if t > 4.99 { 0.1 } else { 0.0 }).collect();
        assert_eq!(settling_time(&t, &e, 3.5, 2f64.to_radians()), None);
        let e = vec![0.0; t.len()];
        assert_eq!(settling_time(&t, &e, 3.5, 2f64.to_radians()), Some(0.0));
    }
}
