//! Startup figures of docs/design.md §5 and step-response figures, computed from sampled
//! signals, and the one table of every metric's definition, unit and window
//! ([`DEFINITIONS`]) that the printed table, `metrics.json`, the report and
//! `docs/metrics.md` take their words from.
//!
//! Owns only pure functions of arrays (time, true speed, true currents, angles) and the
//! timeline; it knows nothing of how the arrays were produced (direct simulation, FMU
//! co-simulation or a CSV) and must not depend on the plant or the controller.

use serde::Serialize;

/// Threshold of the convergence time `t_conv` (deg) (docs/design.md §5).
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
    /// The "paper" scenario of docs/design.md §5: switches at 3.0 and 3.5 s, stop 5 s, 300 rpm.
    pub fn paper() -> Timeline {
        Timeline { t_terminal2: 3.0, t_terminal3: 3.5, stop: 5.0, n_ref: 300.0, window: 0.5 }
    }
}

/// The startup figures of docs/design.md §5, all from the plant's true quantities.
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

/// What a metric means: its key (the field name in `metrics.json`), unit, window and
/// definition, in the words the table, `metrics.json`, the report and `docs/metrics.md`
/// use.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct MetricDef {
    /// Field name in `metrics.json`.
    pub key: &'static str,
    /// Unit.
    pub unit: &'static str,
    /// The time window it is taken over.
    pub window: &'static str,
    /// Exact definition.
    pub definition: &'static str,
}

/// Every metric this project computes: the startup figures ([`StartupMetrics`]) and the
/// step figures ([`StepMetrics`]).
pub const DEFINITIONS: [MetricDef; 11] = [
    MetricDef {
        key: "dn_t12",
        unit: "rpm",
        window: "[t_terminal2, t_terminal3)",
        definition: "Largest |n - n_ref| of the true rotor speed n: the disturbance of the switch from terminal 1 to terminal 2.",
    },
    MetricDef {
        key: "dn_t23",
        unit: "rpm",
        window: "[t_terminal3, until]",
        definition: "Largest |n - n_ref| of the true rotor speed after the switch to terminal 3 (the paper reports 11 rpm).",
    },
    MetricDef {
        key: "dn_switch",
        unit: "rpm",
        window: "[t_terminal2, until]",
        definition: "Largest |n - n_ref| of the true rotor speed from the first switch on: compares the method with the baseline, which switches once at t_terminal2.",
    },
    MetricDef {
        key: "di_osc",
        unit: "A",
        window: "[until - 0.5 s, until]",
        definition: "The larger of the peak-to-peak values of the true motor currents i_q and i_d: the current oscillation left at the end of the startup (the paper reports 0.09 A).",
    },
    MetricDef {
        key: "t_conv",
        unit: "s",
        window: "from t_terminal3 to the end of the record",
        definition: "Time after t_terminal3 from which |wrap(theta_ctrl - theta_e)| stays below 2 deg to the end of the record; \"never\" if it is above 2 deg at the last sample; n/a for a run that never enters terminal 3 (the baseline).",
    },
    MetricDef {
        key: "angle_err_deg",
        unit: "deg",
        window: "[until - 0.5 s, until]",
        definition: "Mean of |wrap(theta_ctrl - theta_e)|, the control frame's angle error against the true electrical angle.",
    },
    MetricDef {
        key: "rise_time",
        unit: "s",
        window: "from a speed-reference step to the next step or the end",
        definition: "Time from 10 % to 90 % of the step n_ref,before -> n_ref,after of the true speed n (first crossings after the step); n/a for a load step; \"never\" if 90 % is not reached.",
    },
    MetricDef {
        key: "overshoot_pct",
        unit: "%",
        window: "from a speed-reference step to the next step or the end",
        definition: "Largest excursion of n beyond n_ref,after in the direction of the step, in % of |n_ref,after - n_ref,before| (0 if n never passes n_ref,after); n/a for a load step.",
    },
    MetricDef {
        key: "settling_time",
        unit: "s",
        window: "from a step to the next step or the end",
        definition: "Time after the step from which |n - n_ref,after| stays within the band (2 % of the step size for a speed-reference step, 1 % of n_ref for a load step) to the end of the window; \"never\" if it is outside at the window's last sample.",
    },
    MetricDef {
        key: "dip_rpm",
        unit: "rpm",
        window: "from a load-torque step to the next step or the end",
        definition: "Largest |n - n_ref| after a load-torque step: how far the speed dips (or rises, for a load removed) before the speed loop recovers; n/a for a speed-reference step.",
    },
    MetricDef {
        key: "recovery_time",
        unit: "s",
        window: "from a load-torque step to the next step or the end",
        definition: "For a load-torque step, the settling time into the 1 % band around n_ref: when the speed has recovered; n/a for a speed-reference step.",
    },
];

/// The definition of the metric `key`.
pub fn definition(key: &str) -> Option<&'static MetricDef> {
    DEFINITIONS.iter().find(|d| d.key == key)
}

/// Band of the settling time after a speed-reference step, as a fraction of the step.
pub const SETTLE_BAND_STEP: f64 = 0.02;
/// Band of the recovery after a load step, as a fraction of n_ref.
pub const SETTLE_BAND_LOAD: f64 = 0.01;

/// What changed at a step.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum StepKind {
    /// The speed reference.
    SpeedRef,
    /// The load torque.
    LoadTorque,
}

/// One step after the startup: a speed-reference change or a load-torque change.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct Step {
    /// What changed.
    pub kind: StepKind,
    /// When [s].
    pub time: f64,
    /// The value before (rpm or N·m).
    pub from: f64,
    /// The value after.
    pub to: f64,
    /// The speed reference in force after the step [rpm].
    pub n_ref: f64,
    /// End of the window: the next step, or the end of the record [s].
    pub until: f64,
}

/// The figures of one [`Step`]; `None` where a figure does not apply (see [`DEFINITIONS`])
/// or, for times, where it is never reached.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StepMetrics {
    /// The step.
    pub step: Step,
    /// 10 → 90 % rise time [s] (speed-reference steps).
    pub rise_time: Option<f64>,
    /// Overshoot [% of the step] (speed-reference steps).
    pub overshoot_pct: Option<f64>,
    /// Settling (or recovery) time [s].
    pub settling_time: Option<f64>,
    /// Largest |n − n_ref| [rpm] (load steps).
    pub dip_rpm: Option<f64>,
    /// Recovery time [s] (load steps; the settling time).
    pub recovery_time: Option<f64>,
}

/// First time in `[t0, t1]` at which `pred(x)` holds.
fn first_time(time: &[f64], x: &[f64], t0: f64, t1: f64, pred: impl Fn(f64) -> bool) -> Option<f64> {
    window(time, t0, t1, true).find(|&i| pred(x[i])).map(|i| time[i])
}

/// Time after `t0` from which `|x − target| < band` holds to `t1`: `None` if it does not
/// at the last sample of the window.
fn settle_within(time: &[f64], x: &[f64], target: f64, band: f64, t0: f64, t1: f64) -> Option<f64> {
    let idx: Vec<usize> = window(time, t0, t1, true).collect();
    match idx.iter().rposition(|&i| (x[i] - target).abs() >= band || x[i].is_nan()) {
        None => Some(0.0),
        Some(p) if p + 1 == idx.len() => None,
        Some(p) => Some(time[idx[p + 1]] - t0),
    }
}

/// The figures of one step from the true speed `speed` [rpm] sampled at `time` [s].
pub fn step_metrics(time: &[f64], speed: &[f64], step: &Step) -> StepMetrics {
    let (t0, t1) = (step.time, step.until);
    match step.kind {
        StepKind::SpeedRef => {
            let (a, b) = (step.from, step.to);
            let d = b - a;
            let frac = |f: f64| a + f * d;
            let passed = |level: f64| move |n: f64| if d >= 0.0 { n >= level } else { n <= level };
            let t10 = first_time(time, speed, t0, t1, passed(frac(0.1)));
            let t90 = first_time(time, speed, t0, t1, passed(frac(0.9)));
            let rise = match (t10, t90) {
                (Some(x), Some(y)) => Some(y - x),
                _ => None,
            };
            let over = window(time, t0, t1, true).map(|i| (speed[i] - b) * d.signum()).fold(0.0, f64::max);
            let overshoot = (d != 0.0).then(|| over / d.abs() * 100.0);
            let settle = settle_within(time, speed, b, SETTLE_BAND_STEP * d.abs(), t0, t1);
            StepMetrics {
                step: *step,
                rise_time: rise,
                overshoot_pct: overshoot,
                settling_time: settle,
                dip_rpm: None,
                recovery_time: None,
            }
        }
        StepKind::LoadTorque => {
            let dip = max_abs_dev(time, speed, step.n_ref, t0, t1, true);
            let rec = settle_within(time, speed, step.n_ref, SETTLE_BAND_LOAD * step.n_ref.abs(), t0, t1);
            StepMetrics {
                step: *step,
                rise_time: None,
                overshoot_pct: None,
                settling_time: rec,
                dip_rpm: Some(dip),
                recovery_time: rec,
            }
        }
    }
}

/// Wraps an angle to [−π, π).
pub use csifoc_math::wrap;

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

/// All docs/design.md §5 figures. Arrays: `time` (s), true `speed` (rpm), true `i_d`, `i_q` (A),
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

/// Percentile `q` (0…100) of the ascending `sorted` values by linear interpolation between
/// closest ranks (numpy's default): rank `h = (n − 1)·q/100`, then
/// `sorted[⌊h⌋] + (h − ⌊h⌋)·(sorted[⌊h⌋ + 1] − sorted[⌊h⌋])`. `None` for an empty slice (there
/// is no percentile of nothing); never panics (`q` is clamped to 0…100). The one percentile
/// of the tool (the Monte Carlo summary's table and its histograms' bins use it).
pub fn percentile(sorted: &[f64], q: f64) -> Option<f64> {
    match sorted.len() {
        0 => None,
        1 => Some(sorted[0]),
        n => {
            let h = (n - 1) as f64 * q.clamp(0.0, 100.0) / 100.0;
            let (lo, f) = (h.floor() as usize, h - h.floor());
            Some(if lo + 1 >= n { sorted[n - 1] } else { sorted[lo] + f * (sorted[lo + 1] - sorted[lo]) })
        }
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

    fn step(kind: StepKind, from: f64, to: f64, n_ref: f64) -> Step {
        Step { kind, time: 1.0, from, to, n_ref, until: 3.0 }
    }

    #[test]
    fn a_first_order_speed_step_has_its_textbook_rise_time_and_no_overshoot() {
        // n = 300 + 300 (1 - exp(-(t-1)/tau)), tau = 0.1 s: rise 10..90 % = tau ln 9.
        let t = grid(1e-4, 3.0);
        let tau = 0.1;
        let n: Vec<f64> =
            t.iter().map(|&t| if t < 1.0 { 300.0 } else { 300.0 + 300.0 * (1.0 - (-(t - 1.0) / tau).exp()) }).collect();
        let m = step_metrics(&t, &n, &step(StepKind::SpeedRef, 300.0, 600.0, 600.0));
        assert!((m.rise_time.unwrap() - tau * 9f64.ln()).abs() < 2e-4, "{m:?}");
        assert_eq!(m.overshoot_pct, Some(0.0));
        // within 2 % of the step (6 rpm) after tau ln 50
        assert!((m.settling_time.unwrap() - tau * 50f64.ln()).abs() < 2e-4, "{m:?}");
        assert_eq!((m.dip_rpm, m.recovery_time), (None, None));
    }

    #[test]
    fn overshoot_is_in_percent_of_the_step_in_its_direction() {
        let t = grid(1e-3, 3.0);
        // down-step 600 -> 450 that undershoots to 435 (10 % of 150)
        let n: Vec<f64> = t
            .iter()
            .map(|&t| {
                if t < 1.0 {
                    600.0
                } else if t < 1.5 {
                    435.0
                } else {
                    450.0
                }
            })
            .collect();
        let m = step_metrics(&t, &n, &step(StepKind::SpeedRef, 600.0, 450.0, 450.0));
        assert!((m.overshoot_pct.unwrap() - 10.0).abs() < 1e-9, "{m:?}");
        assert!((m.settling_time.unwrap() - 0.5).abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn a_load_step_reports_the_dip_and_the_recovery_into_one_percent_of_n_ref() {
        let t = grid(1e-3, 3.0);
        let n: Vec<f64> = t.iter().map(|&t| if (1.0..1.2).contains(&t) { 580.0 } else { 599.0 }).collect();
        let m = step_metrics(&t, &n, &step(StepKind::LoadTorque, 0.0, 5.0, 600.0));
        assert!((m.dip_rpm.unwrap() - 20.0).abs() < 1e-9);
        assert!((m.recovery_time.unwrap() - 0.2).abs() < 1e-9, "{m:?}");
        assert_eq!((m.rise_time, m.overshoot_pct), (None, None));
    }

    #[test]
    fn a_step_that_never_settles_says_so() {
        let t = grid(1e-3, 3.0);
        let n = vec![300.0; t.len()];
        let m = step_metrics(&t, &n, &step(StepKind::SpeedRef, 300.0, 600.0, 600.0));
        assert_eq!((m.rise_time, m.settling_time), (None, None));
    }

    #[test]
    fn every_metric_has_a_definition_and_a_unit() {
        for key in ["dn_t12", "dn_t23", "dn_switch", "di_osc", "t_conv", "angle_err_deg"] {
            let d = definition(key).unwrap_or_else(|| panic!("{key} has no definition"));
            assert!(!d.unit.is_empty() && d.definition.len() > 20 && !d.window.is_empty());
        }
        for key in ["rise_time", "overshoot_pct", "settling_time", "dip_rpm", "recovery_time"] {
            assert!(definition(key).is_some(), "{key}");
        }
    }

    #[test]
    fn docs_metrics_md_states_every_definition_as_the_code_does() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../../docs/metrics.md");
        let doc = std::fs::read_to_string(path).expect("docs/metrics.md");
        for d in &DEFINITIONS {
            let row = format!(
                "| `{}` | {} | {} | {} |",
                d.key,
                d.unit,
                d.window.replace('|', "\\|"),
                d.definition.replace('|', "\\|")
            );
            assert!(doc.contains(&row), "docs/metrics.md lacks or differs from this row:\n{row}");
        }
    }

    #[test]
    fn convergence_time_is_none_when_error_never_settles() {
        let t = grid(1e-3, 5.0);
        let e: Vec<f64> = t.iter().map(|&t| if t > 4.99 { 0.1 } else { 0.0 }).collect();
        assert_eq!(settling_time(&t, &e, 3.5, 2f64.to_radians()), None);
        let e = vec![0.0; t.len()];
        assert_eq!(settling_time(&t, &e, 3.5, 2f64.to_radians()), Some(0.0));
    }

    #[test]
    fn percentiles_interpolate_between_ranks_like_numpy() {
        let v = [1.0, 2.0, 3.0, 4.0];
        assert_eq!(percentile(&v, 50.0), Some(2.5));
        assert_eq!(percentile(&v, 0.0), Some(1.0));
        assert_eq!(percentile(&v, 100.0), Some(4.0));
        assert!((percentile(&v, 95.0).unwrap() - 3.85).abs() < 1e-12);
        assert_eq!(percentile(&v, 25.0), Some(1.75));
        assert_eq!(percentile(&[7.0], 95.0), Some(7.0));
    }

    #[test]
    fn percentile_of_nothing_is_none_and_out_of_range_q_clamps() {
        assert_eq!(percentile(&[], 50.0), None);
        let v = [1.0, 2.0, 3.0];
        assert_eq!(percentile(&v, -10.0), Some(1.0));
        assert_eq!(percentile(&v, 250.0), Some(3.0));
    }
}
