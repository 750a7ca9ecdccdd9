//! Which figures a study draws and from which signals: speed with its reference, the
//! transition zoom, angle errors, phase currents (envelope and zoomed cycles), tracking
//! errors and the DC link, runs overlaid on shared axes, with the controller's mode
//! intervals as a labelled strip and faint bands. A figure or a panel whose signals the
//! scenario does not have is left out (a plant-only run draws what the plant gives).
//!
//! Owns: the choice of signals, their derived forms (unwrapped angle errors in degrees,
//! tracking errors, current envelope) and the windows. Must not draw (that is
//! [`super::plots`]) nor run anything.

use std::path::{Path, PathBuf};

use plotters::style::RGBColor;

use super::RunResult;
use super::plots::{Band, Envelope, Figure, Line, Panel, Width, write};
use crate::metrics::wrap;
use csifoc_master::cosim::Trace;

/// Colours of the runs: method, baseline, then further variants.
const RUN_COLORS: [RGBColor; 5] = [
    RGBColor(31, 92, 180),
    RGBColor(222, 110, 20),
    RGBColor(40, 150, 60),
    RGBColor(150, 70, 170),
    RGBColor(120, 120, 120),
];

/// The controller's `mode` output (its modelDescription): code, label, short label,
/// colour.
pub const MODES: [(i64, &str, &str, RGBColor); 7] = [
    (0, "stopped", "stop", RGBColor(225, 225, 225)),
    (1, "align", "al.", RGBColor(214, 200, 235)),
    (2, "I-f", "I-f", RGBColor(190, 215, 240)),
    (3, "compensate", "C", RGBColor(185, 230, 230)),
    (4, "terminal 2", "T2", RGBColor(245, 230, 170)),
    (5, "terminal 3", "T3", RGBColor(250, 205, 165)),
    (6, "sensorless", "SL", RGBColor(195, 230, 190)),
];

/// The mode code of the sensorless mode.
pub const SENSORLESS: i64 = 6;

fn mode_label(m: i64) -> (&'static str, &'static str, RGBColor) {
    MODES.iter().find(|x| x.0 == m).map_or(("fault/other", "?", RGBColor(240, 170, 170)), |x| (x.1, x.2, x.3))
}

/// The y range that holds every panel of `panels` (None for no panel): panels that share
/// one scale.
fn shared_y(panels: &[Panel]) -> Option<(f64, f64)> {
    panels
        .iter()
        .map(super::plots::y_range)
        .fold(None, |acc: Option<(f64, f64)>, (a, b)| Some(acc.map_or((a, b), |(x, y)| (x.min(a), y.max(b)))))
}

/// The mode intervals of a run from its `mode` signal.
pub fn mode_bands(t: &[f64], mode: &[f64], stop: f64) -> Vec<Band> {
    let mut out: Vec<Band> = Vec::new();
    let mut start = 0;
    for i in 1..=t.len() {
        if i == t.len() || mode[i] != mode[start] {
            let (label, short, color) = mode_label(mode[start] as i64);
            let t1 = if i == t.len() { stop } else { t[i] };
            out.push(Band { t0: t[start], t1, label: label.into(), short: short.into(), color });
            start = i;
        }
    }
    out
}

/// The instance prefix (`"controller"`) of the instance that outputs `var`.
fn owner(tr: &Trace, var: &str) -> Option<String> {
    let suffix = format!(".{var}");
    tr.names.iter().find(|n| n.ends_with(&suffix)).map(|n| n[..n.len() - suffix.len()].to_string())
}

/// The signals of one run the figures use, by short name; `None` where absent.
struct Run<'a> {
    r: &'a RunResult,
    t: Vec<f64>,
    color: RGBColor,
    ctrl: Option<String>,
    plant: Option<String>,
    bands: Vec<Band>,
    sensorless_at: Option<f64>,
}

impl Run<'_> {
    fn c(&self, var: &str) -> Option<Vec<f64>> {
        self.ctrl.as_ref().and_then(|c| self.r.trace.column(&format!("{c}.{var}")))
    }
    fn p(&self, var: &str) -> Option<Vec<f64>> {
        self.plant.as_ref().and_then(|p| self.r.trace.column(&format!("{p}.{var}")))
    }
    fn line(&self, label: &str, y: Vec<f64>, dashed: bool) -> Line {
        Line { label: label.into(), t: self.t.clone(), y, color: self.color, width: 0.9, dashed }
    }
    fn name(&self) -> &str {
        &self.r.name
    }
}

/// `a − b` unwrapped, in degrees, and shifted by whole turns so that its last finite value
/// lies in [−180°, 180°): an estimate that locks late (θ_est before the observer has
/// converged) then ends near its true error instead of a turn away from it.
pub fn angle_error_deg(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(a.len());
    let mut prev: Option<f64> = None;
    for (x, y) in a.iter().zip(b) {
        let w = wrap(x - y);
        let v = match prev {
            Some(p) if p.is_finite() => p + wrap(w - p),
            _ => w,
        };
        prev = Some(v);
        out.push(v);
    }
    let turns = out.iter().rev().find(|v| v.is_finite()).map_or(0.0, |&last| last - wrap(last));
    out.iter().map(|v| (v - turns).to_degrees()).collect()
}

fn diff(a: &[f64], b: &[f64]) -> Vec<f64> {
    a.iter().zip(b).map(|(x, y)| x - y).collect()
}

/// What the figures need besides the runs.
pub struct Context {
    /// Start and stop of the runs [s].
    pub span: (f64, f64),
    /// t_terminal2 of the method, when there is a controller [s].
    pub t_terminal2: Option<f64>,
    /// The speed reference the controller was given, per run (time, value) at every
    /// communication point.
    pub speed_ref: Vec<Option<(Vec<f64>, Vec<f64>)>>,
}

impl Context {
    /// The method's speed reference n_ref as a black dashed line, resampled at the times `t`.
    fn n_ref_line(&self, t: &[f64]) -> Option<Line> {
        let Some(Some((rt, rv))) = self.speed_ref.first() else { return None };
        Some(Line {
            label: "n_ref".into(),
            t: t.to_vec(),
            y: resample(rt, rv, t),
            color: RGBColor(0, 0, 0),
            width: 0.7,
            dashed: true,
        })
    }
}

/// The transition window: t_terminal2 − 0.2 s to the method's first sensorless instant
/// + 0.5 s.
pub fn transition_window(t_terminal2: f64, sensorless_at: Option<f64>, stop: f64) -> (f64, f64) {
    let end = sensorless_at.map_or(stop, |t| (t + 0.5).min(stop));
    ((t_terminal2 - 0.2).max(0.0), end.max(t_terminal2 + 0.1))
}

/// Last `cycles` electrical periods before `t_end` from the true electrical angle.
fn cycles_before(t: &[f64], theta: &[f64], t_end: f64, cycles: f64) -> Option<(f64, f64)> {
    let un = angle_error_deg(theta, &vec![0.0; theta.len()]);
    let end = t.iter().rposition(|&x| x <= t_end)?;
    let target = cycles * 360.0;
    let start = (0..end).rev().find(|&i| (un[end] - un[i]).abs() >= target)?;
    Some((t[start], t[end]))
}

/// Draw every figure at both widths into `out`; returns the files written.
pub fn write_all(results: &[RunResult], ctx: &Context, out: &Path) -> Result<Vec<PathBuf>, String> {
    let runs: Vec<Run<'_>> = results
        .iter()
        .enumerate()
        .map(|(i, r)| {
            let t = r.trace.column("time").unwrap_or_default();
            let ctrl = owner(&r.trace, "theta_ctrl").or_else(|| owner(&r.trace, "mode"));
            let plant = owner(&r.trace, "theta_e").or_else(|| owner(&r.trace, "speed"));
            let (mt, mode) = match ctrl.as_ref().and_then(|c| r.every_step.column(&format!("{c}.mode"))) {
                Some(m) => (r.every_step.column("time").unwrap_or_default(), Some(m)),
                None => (t.clone(), ctrl.as_ref().and_then(|c| r.trace.column(&format!("{c}.mode")))),
            };
            let bands = mode.as_ref().map_or_else(Vec::new, |m| mode_bands(&mt, m, ctx.span.1));
            let sensorless_at =
                mode.as_ref().and_then(|m| m.iter().position(|&x| x as i64 == SENSORLESS).map(|i| mt[i]));
            Run { r, t, color: RUN_COLORS[i.min(RUN_COLORS.len() - 1)], ctrl, plant, bands, sensorless_at }
        })
        .collect();
    let strip: Vec<(String, Vec<Band>)> =
        runs.iter().filter(|r| !r.bands.is_empty()).map(|r| (r.name().to_string(), r.bands.clone())).collect();
    let shade = runs.first().map(|r| r.bands.clone()).unwrap_or_default();
    let full = ctx.span;
    let many = runs.len() > 1;
    let label = |r: &Run<'_>, what: &str| if many { format!("{what}, {}", r.name()) } else { what.to_string() };
    let mut figs: Vec<(&str, Figure)> = Vec::new();
    let base = |title: &str| Figure { title: title.into(), strip: strip.clone(), strip_x: full, panels: Vec::new() };

    // speed
    let mut speed = Panel::new(
        "True rotor speed n (solid), estimate n_est (dashed), reference n_ref (black)",
        "n [rpm]",
        full,
        &shade,
    );
    let err_x = ctx.t_terminal2.map_or(full, |t2| ((t2 - 0.2).max(full.0), full.1));
    let mut err = Panel {
        title: if ctx.t_terminal2.is_some() {
            "Speed error n - n_ref from t_terminal2 - 0.2 s on (before it, I-f ramps at its own rate)".into()
        } else {
            "Speed error n - n_ref".into()
        },
        y_label: "[rpm]".into(),
        x: err_x,
        shade: shade.clone(),
        ..Default::default()
    };
    for (i, r) in runs.iter().enumerate().rev() {
        if let Some(n) = r.p("speed") {
            speed.lines.push(r.line(&label(r, "n"), n.clone(), false));
            if let Some((rt, rv)) = ctx.speed_ref.get(i).and_then(|x| x.as_ref()) {
                let nr = resample(rt, rv, &r.t);
                err.lines.push(r.line(&label(r, "n - n_ref"), diff(&n, &nr), false));
            }
        }
        if let Some(e) = r.c("speed_est") {
            speed.lines.push(r.line(&label(r, "n_est"), e, true));
        }
    }
    // one point per output row is enough for a step function
    if let Some(l) = ctx.n_ref_line(runs.first().map_or(&[][..], |r| &r.t)) {
        speed.lines.push(l);
    }
    let mut f = base(&match runs.len() {
        0 | 1 => "Speed".to_string(),
        2 => format!("Speed: {} and {} on shared axes", runs[0].name(), runs[1].name()),
        _ => "Speed: every run on shared axes".to_string(),
    });
    push_nonempty(&mut f, speed);
    push_nonempty(&mut f, err);
    figs.push(("speed", f));

    // angle errors
    let mut ctrl_err = Panel::new("Control-frame angle error theta_ctrl - theta_e (unwrapped)", "[deg]", full, &shade);
    let mut per_run: Vec<Panel> = Vec::new();
    for r in runs.iter().rev() {
        let (Some(te), Some(tc)) = (r.p("theta_e"), r.c("theta_ctrl")) else { continue };
        let ec = angle_error_deg(&tc, &te);
        ctrl_err.lines.push(Line { width: 1.1, ..r.line(&label(r, "theta_ctrl - theta_e"), ec.clone(), false) });
        let mut p = Panel::new(
            format!("{}: estimated and virtual angle errors, theta_comp; theta_ctrl - theta_e on top", r.name()),
            "[deg]",
            full,
            &r.bands,
        );
        let gray = |c: RGBColor, label: &str, y: Vec<f64>| Line {
            label: label.into(),
            t: r.t.clone(),
            y,
            color: c,
            width: 0.8,
            dashed: false,
        };
        if let Some(v) = r.c("theta_virtual") {
            // the virtual frame is only meaningful until the control leaves I-f (masked
            // before the error is formed, so that it ends within a half turn there)
            let mut v = v;
            let leave = r.bands.iter().find(|b| b.label != "stopped" && b.label != "align" && b.label != "I-f");
            if let Some(b) = leave {
                for (x, t) in v.iter_mut().zip(&r.t) {
                    if *t > b.t0 {
                        *x = f64::NAN;
                    }
                }
            }
            p.lines.push(gray(RGBColor(150, 150, 150), "theta_virtual - theta_e", angle_error_deg(&v, &te)));
        }
        if let Some(es) = r.c("theta_est") {
            p.lines.push(gray(RGBColor(40, 150, 60), "theta_est - theta_e", angle_error_deg(&es, &te)));
        }
        if let Some(c) = r.c("theta_comp") {
            p.lines.push(gray(RGBColor(150, 70, 170), "theta_comp", c.iter().map(|x| x.to_degrees()).collect()));
        }
        p.lines.push(Line { width: 1.1, ..r.line("theta_ctrl - theta_e", ec, false) });
        per_run.push(p);
    }
    per_run.reverse();
    // the per-run panels share one y scale
    let shared = shared_y(&per_run);
    let mut f = base("Angle errors against the true electrical angle theta_e, in degrees");
    push_nonempty(&mut f, ctrl_err);
    for mut p in per_run {
        p.y = shared;
        push_nonempty(&mut f, p);
    }
    figs.push(("angles", f));

    // transition zoom
    if let (Some(t2), Some(first)) = (ctx.t_terminal2, runs.first()) {
        let win = transition_window(t2, first.sensorless_at, full.1);
        let mut f = base(&format!(
            "Transition: t_terminal2 - 0.2 s to {} + 0.5 s",
            if first.sensorless_at.is_some() { "sensorless" } else { "the end" }
        ));
        f.strip_x = win;
        let mut sp = Panel::new("True speed n and reference n_ref", "n [rpm]", win, &shade);
        let mut ae = Panel::new("theta_ctrl - theta_e (unwrapped)", "[deg]", win, &shade);
        let mut iq = Panel::new("True motor current i_q", "i_q [A]", win, &shade);
        for r in runs.iter().rev() {
            if let Some(n) = r.p("speed") {
                sp.lines.push(r.line(&label(r, "n"), n, false));
            }
            if let (Some(te), Some(tc)) = (r.p("theta_e"), r.c("theta_ctrl")) {
                ae.lines.push(r.line(&label(r, "theta_ctrl - theta_e"), angle_error_deg(&tc, &te), false));
            }
            if let Some(q) = r.p("i_q") {
                iq.lines.push(r.line(&label(r, "i_q"), q, false));
            }
        }
        if let Some(l) = ctx.n_ref_line(&first.t) {
            sp.lines.push(l);
        }
        for p in [sp, ae, iq] {
            push_nonempty(&mut f, p);
        }
        figs.push(("transition", f));
    }

    // one zoom per step after the startup (the method's steps; every run overlaid)
    if let Some(first) = runs.first().filter(|r| !r.r.steps.is_empty()) {
        let mut f =
            Figure { title: "Steps after the startup: the speed around each step".into(), ..Default::default() };
        for m in &first.r.steps {
            let st = &m.step;
            let settle = m.settling_time.unwrap_or(st.until - st.time);
            let win = ((st.time - 0.2).max(full.0), (st.time + settle + 0.5).min(st.until).max(st.time + 0.1));
            let figs: Vec<String> = super::step_figures(m)
                .into_iter()
                .filter(|(_, f)| f.status != "n/a")
                .map(|(k, f)| {
                    let v = match f.status {
                        "value" => super::fmt_value(f.value.unwrap_or(f64::NAN), 3),
                        s => s.to_string(),
                    };
                    format!("{k} {v} {}", f.unit)
                })
                .collect();
            let what = match st.kind {
                crate::metrics::StepKind::SpeedRef => format!("speed_ref {} -> {} rpm", st.from, st.to),
                crate::metrics::StepKind::LoadTorque => format!("load_torque {} -> {} N.m", st.from, st.to),
            };
            let mut p = Panel::new(
                format!("{what} at {} s ({}): {}", st.time, first.name(), figs.join(", ")),
                "n [rpm]",
                win,
                &shade,
            );
            for r in runs.iter().rev() {
                if let Some(n) = r.p("speed") {
                    p.lines.push(r.line(&label(r, "n"), n, false));
                }
            }
            if let Some(l) = ctx.n_ref_line(&first.t) {
                p.lines.push(l);
            }
            push_nonempty(&mut f, p);
        }
        figs.push(("steps", f));
    }

    // currents: envelope over the run, zoomed cycles at the end
    let mut env =
        Panel::new("Phase currents into the cable: envelope of i_a, i_b, i_c (min/max per pixel)", "[A]", full, &shade);
    let mut zooms = Vec::new();
    for r in runs.iter() {
        let (Some(a), Some(b), Some(c)) = (r.p("i_a"), r.p("i_b"), r.p("i_c")) else { continue };
        let hi: Vec<f64> = (0..a.len()).map(|k| a[k].max(b[k]).max(c[k])).collect();
        let lo: Vec<f64> = (0..a.len()).map(|k| a[k].min(b[k]).min(c[k])).collect();
        env.envelopes.push(Envelope { label: label(r, "i_a,b,c"), t: r.t.clone(), lo, hi, color: r.color });
        let cycles = r.p("theta_e").and_then(|th| cycles_before(&r.t, &th, full.1, 3.0));
        let win = cycles.unwrap_or(((full.1 - 0.1).max(full.0), full.1));
        let mut z = Panel {
            title: match cycles {
                Some(_) => format!("{}: the last three electrical periods", r.name()),
                None => format!("{}: the last 0.1 s (less than three electrical periods in the run)", r.name()),
            },
            y_label: "[A]".into(),
            x: win,
            ..Default::default()
        };
        for (k, (lbl, y)) in [("i_a", a), ("i_b", b), ("i_c", c)].into_iter().enumerate() {
            let col = [RGBColor(31, 92, 180), RGBColor(200, 40, 40), RGBColor(40, 150, 60)][k];
            z.lines.push(Line { label: lbl.into(), t: r.t.clone(), y, color: col, width: 0.9, dashed: false });
        }
        zooms.push(z);
    }
    let shared = shared_y(&zooms);
    let mut f = base("Phase currents: envelope over the run, and zoomed cycles");
    push_nonempty(&mut f, env);
    for mut z in zooms {
        z.y = shared;
        push_nonempty(&mut f, z);
    }
    figs.push(("currents", f));

    // tracking errors and the DC link
    let mut tq = Panel::new("q-current tracking error iq_ctrl - iq_ref (control frame)", "[A]", full, &shade);
    let mut tdc = Panel::new("DC-link current tracking error i_dc - i_dc_ref", "[A]", full, &shade);
    let mut idc = Panel::new("DC-link current i_dc", "i_dc [A]", full, &shade);
    let mut vdc = Panel::new("DC-link voltage v_dc", "v_dc [V]", full, &shade);
    let mut dq = Panel::new("True motor currents i_d (dashed) and i_q (solid)", "[A]", full, &shade);
    for r in runs.iter().rev() {
        if let (Some(q), Some(qr)) = (r.c("iq_ctrl"), r.c("iq_ref")) {
            tq.lines.push(r.line(&label(r, "iq_ctrl - iq_ref"), diff(&q, &qr), false));
        }
        match (r.p("i_dc"), r.c("i_dc_ref")) {
            (Some(i), Some(ir)) => tdc.lines.push(r.line(&label(r, "i_dc - i_dc_ref"), diff(&i, &ir), false)),
            (Some(i), None) => idc.lines.push(r.line(&label(r, "i_dc"), i, false)),
            _ => {}
        }
        if let Some(v) = r.p("v_dc") {
            vdc.lines.push(r.line(&label(r, "v_dc"), v, false));
        }
        if let Some(q) = r.p("i_q") {
            dq.lines.push(r.line(&label(r, "i_q"), q, false));
        }
        if let Some(d) = r.p("i_d") {
            dq.lines.push(r.line(&label(r, "i_d"), d, true));
        }
    }
    let tracking = !(tq.lines.is_empty() && tdc.lines.is_empty());
    let mut f =
        base(if tracking { "Current tracking errors and the DC link" } else { "The DC link and the motor currents" });
    for p in [tq, tdc, idc, vdc, dq] {
        push_nonempty(&mut f, p);
    }
    figs.push(("tracking", f));

    let mut written = Vec::new();
    for (stem, fig) in figs.into_iter().filter(|(_, f)| !f.panels.is_empty()) {
        written.extend(write(out, stem, &fig, Width::TwoColumns)?);
        written.extend(write(out, &format!("{stem}-1col"), &fig, Width::OneColumn)?);
    }
    Ok(written)
}

/// Keep a panel that has something to draw; a constant line says so in its label.
fn push_nonempty(f: &mut Figure, mut p: Panel) {
    p.lines.retain(|l| l.y.iter().any(|v| v.is_finite()));
    if p.lines.is_empty() && p.envelopes.is_empty() {
        return;
    }
    for e in &mut p.envelopes {
        let mut fin = e.lo.iter().chain(&e.hi).copied().filter(|v| v.is_finite());
        let first = fin.next().unwrap_or(0.0);
        if fin.all(|v| v == first) {
            e.label = format!("{} (constant {})", e.label, super::plots::tick_label(first, first.abs().max(1.0)));
        }
    }
    for l in &mut p.lines {
        let mut fin = l.y.iter().copied().filter(|v| v.is_finite());
        let first = fin.next().unwrap_or(0.0);
        if fin.all(|v| v == first) {
            l.label = format!("{} (constant {})", l.label, super::plots::tick_label(first, first.abs().max(1.0)));
        }
    }
    f.panels.push(p);
}

/// A step function given at times `rt` (values `rv`, the last value before each time)
/// sampled at `t`.
fn resample(rt: &[f64], rv: &[f64], t: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(t.len());
    let mut j = 0;
    for &x in t {
        while j + 1 < rt.len() && rt[j + 1] <= x + 1e-12 {
            j += 1;
        }
        out.push(rv.get(j).copied().unwrap_or(f64::NAN));
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn angle_errors_are_unwrapped_across_the_seam() {
        // error grows linearly through ±180°: no jump in the unwrapped form
        let b: Vec<f64> = (0..100).map(|_| 0.0).collect();
        let a: Vec<f64> = (0..100).map(|k| wrap(k as f64 * 0.1)).collect();
        let e = angle_error_deg(&a, &b);
        for w in e.windows(2) {
            assert!((w[1] - w[0] - 0.1f64.to_degrees()).abs() < 1e-9, "{w:?}");
        }
        assert!(e[99] - e[0] > 500.0);
        // shifted by whole turns so that it ends within a half turn: 9.9 rad − 4π
        assert!((e[99] - (9.9 - 4.0 * std::f64::consts::PI).to_degrees()).abs() < 1e-9, "{}", e[99]);
    }

    #[test]
    fn an_estimate_that_locks_a_turn_away_ends_at_its_true_error() {
        // the estimate slips one turn behind while unlocked, then holds 3.5° ahead
        let b: Vec<f64> = vec![0.0; 60];
        let a: Vec<f64> = (0..60)
            .map(|k| if k < 40 { wrap(-(k as f64) * 2.0 * std::f64::consts::PI / 40.0) } else { 3.5f64.to_radians() })
            .collect();
        let e = angle_error_deg(&a, &b);
        assert!((e[59] - 3.5).abs() < 1e-9, "{}", e[59]);
        // while it slipped: −270° a turn up, continuous into the end
        assert!((e[30] - 90.0).abs() < 1e-9, "{}", e[30]);
    }

    #[test]
    fn mode_bands_cover_the_run_with_one_band_per_interval() {
        let t = [0.0, 1.0, 2.0, 3.0, 4.0];
        let m = [1.0, 1.0, 2.0, 6.0, 6.0];
        let b = mode_bands(&t, &m, 5.0);
        let got: Vec<(f64, f64, &str)> = b.iter().map(|b| (b.t0, b.t1, b.label.as_str())).collect();
        assert_eq!(got, [(0.0, 2.0, "align"), (2.0, 3.0, "I-f"), (3.0, 5.0, "sensorless")]);
    }

    #[test]
    fn the_transition_window_runs_from_before_terminal2_to_after_sensorless() {
        assert_eq!(transition_window(3.0, Some(3.9), 5.0), (2.8, 4.4));
        assert_eq!(transition_window(3.0, None, 5.0), (2.8, 5.0));
    }
}
