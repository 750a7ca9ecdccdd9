//! Direct closed-loop simulation of plant and controller without FMI (docs/design.md §4
//! co-simulation order), for tuning, tests and benchmarks.
//!
//! Owns the master loop, the optional measurement noise and the recorded [`LoopTrace`]. It
//! must not reach into the plant's or the controller's internals: it uses only their
//! public step/outputs API, exactly as an FMI master would.
//!
//! Order at each communication point `t` (Gauss–Seidel, controller first): read the
//! plant outputs → controller inputs (+ noise), `controller.do_step(t, h)`, controller
//! outputs → plant inputs, `plant.step(h)`. The row recorded at `t` holds the plant
//! outputs at `t` and the controller outputs after its step at `t`, so `theta_ctrl` and
//! `theta_e` refer to the same instant.

use crate::controller::{Controller, ControllerError, ControllerEvent, ControllerInputs, ControllerParams};
use crate::master::csv_rows::{CsvRows, NumberForm};
use crate::metrics::{StartupMetrics, Timeline, startup_metrics};
use crate::plant::{Plant, PlantError, PlantInputs, PlantParams};
use rand::SeedableRng;
use rand::rngs::StdRng;
use rand_distr::{Distribution, StandardNormal};
use std::fmt;
use std::io::{self, Write};

/// Gaussian measurement noise: each measured signal gets `rel_std` times its nominal
/// scale as standard deviation, drawn from a seeded generator (deterministic).
#[derive(Clone, Debug, PartialEq)]
pub struct NoiseConfig {
    /// Relative standard deviation (e.g. 0.005 = 0.5 %).
    pub rel_std: f64,
    /// Nominal scale of the phase currents `i_a`, `i_b`, `i_c` (A).
    pub current_scale: f64,
    /// Nominal scale of the capacitor voltages `v_a`, `v_b`, `v_c` (V).
    pub voltage_scale: f64,
    /// Nominal scale of `i_dc` (A).
    pub dc_current_scale: f64,
    /// Seed of the generator.
    pub seed: u64,
}

impl Default for NoiseConfig {
    /// 0.5 % of 7 A (start current), 300 V (peak phase voltage near rated speed) and 10 A.
    fn default() -> NoiseConfig {
        NoiseConfig { rel_std: 0.005, current_scale: 7.0, voltage_scale: 300.0, dc_current_scale: 10.0, seed: 1 }
    }
}

/// A piecewise-constant schedule: the value of the last `(time, value)` with `time ≤ t`,
/// `default` before the first one.
fn schedule<T: Copy>(points: &[(f64, T)], t: f64, default: T) -> T {
    points.iter().rev().find(|(tp, _)| *tp <= t).map_or(default, |(_, v)| *v)
}

/// What to simulate.
#[derive(Clone, Debug, PartialEq)]
pub struct SimConfig {
    /// Plant parameters.
    pub plant: PlantParams,
    /// Controller parameters.
    pub controller: ControllerParams,
    /// End time (s) (default 5).
    pub stop_time: f64,
    /// Communication step `h` (s) (default 1e-4).
    pub comm_step: f64,
    /// Interval between recorded rows (s) (rounded to a multiple of `comm_step`).
    pub output_interval: f64,
    /// Measurement noise on currents and voltages, `None` for exact measurements.
    pub noise: Option<NoiseConfig>,
    /// Extra load torque steps `(time (s), N·m)`; 0 before the first.
    pub load_torque: Vec<(f64, f64)>,
    /// Speed reference steps `(time (s), rpm)`; 300 rpm before the first.
    pub speed_ref: Vec<(f64, f64)>,
    /// Enable steps `(time (s), on)`; true before the first.
    pub enable: Vec<(f64, bool)>,
    /// A drift of the cable resistance: `(t0, t1, R_c at t1)`, linear from the plant's
    /// `R_c` at `t0`, set before every step in between (a cable warming up).
    pub r_c_ramp: Option<(f64, f64, f64)>,
    /// Breakaway torque steps `(time (s), N·m)` of the tunable `T_break`; the plant's
    /// value before the first (a rotor held, then freed).
    pub t_break: Vec<(f64, f64)>,
}

impl Default for SimConfig {
    /// The "paper" scenario of docs/design.md §5 (defaults, 5 s, communication step 100 µs).
    fn default() -> SimConfig {
        SimConfig {
            plant: PlantParams::default(),
            controller: ControllerParams::default(),
            stop_time: 5.0,
            comm_step: 1e-4,
            output_interval: 1e-4,
            noise: None,
            load_torque: Vec::new(),
            speed_ref: Vec::new(),
            enable: Vec::new(),
            r_c_ramp: None,
            t_break: Vec::new(),
        }
    }
}

/// Default speed reference of the schedule (rpm) (docs/design.md §4 `speed_ref` start value).
pub const DEFAULT_SPEED_REF: f64 = 300.0;

/// Why a simulation could not run.
#[derive(Clone, Debug, PartialEq)]
pub enum SimError {
    /// The plant refused its parameters.
    Plant(PlantError),
    /// The controller refused its parameters.
    Controller(ControllerError),
    /// The simulation settings are unusable (message says which and why).
    Config(String),
}

impl fmt::Display for SimError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            SimError::Plant(e) => write!(f, "plant: {e:?}"),
            SimError::Controller(e) => write!(f, "controller: {e}"),
            SimError::Config(m) => write!(f, "simulation settings: {m}"),
        }
    }
}

impl std::error::Error for SimError {}

/// Recorded signals, one row per output instant, plus the controller's events.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct LoopTrace {
    /// Time (s).
    pub time: Vec<f64>,
    /// True mechanical speed (rpm).
    pub speed: Vec<f64>,
    /// True electrical angle (rad).
    pub theta_e: Vec<f64>,
    /// Line current phase a (A) (true, before noise).
    pub i_a: Vec<f64>,
    /// Line current phase b (A).
    pub i_b: Vec<f64>,
    /// Line current phase c (A).
    pub i_c: Vec<f64>,
    /// Capacitor voltage phase a (V) (true, before noise).
    pub v_a: Vec<f64>,
    /// Capacitor voltage phase b (V).
    pub v_b: Vec<f64>,
    /// Capacitor voltage phase c (V).
    pub v_c: Vec<f64>,
    /// True motor d current (A).
    pub i_d: Vec<f64>,
    /// True motor q current (A).
    pub i_q: Vec<f64>,
    /// DC-link current (A).
    pub i_dc: Vec<f64>,
    /// Electromagnetic torque (N·m).
    pub torque: Vec<f64>,
    /// CSI DC-side voltage (V).
    pub v_dc: Vec<f64>,
    /// Controller control-frame angle (rad).
    pub theta_ctrl: Vec<f64>,
    /// Controller PLL angle (rad).
    pub theta_est: Vec<f64>,
    /// Controller virtual-frame angle (rad).
    pub theta_virtual: Vec<f64>,
    /// Controller compensation angle (rad).
    pub theta_comp: Vec<f64>,
    /// Controller speed estimate (rpm).
    pub speed_est: Vec<f64>,
    /// Measured d current in the control frame (A).
    pub id_ctrl: Vec<f64>,
    /// Measured q current in the control frame (A).
    pub iq_ctrl: Vec<f64>,
    /// q current reference (A).
    pub iq_ref: Vec<f64>,
    /// DC-link current reference (A).
    pub i_dc_ref: Vec<f64>,
    /// DC-link duty (–).
    pub duty_dc: Vec<f64>,
    /// Controller mode (as number).
    pub mode: Vec<f64>,
    /// Controller fault code (as number).
    pub fault: Vec<f64>,
    /// Events of the run, in order.
    pub events: Vec<ControllerEvent>,
}

impl LoopTrace {
    /// Column names and data, in CSV order.
    pub fn columns(&self) -> Vec<(&'static str, &[f64])> {
        vec![
            ("time", &self.time),
            ("speed", &self.speed),
            ("theta_e", &self.theta_e),
            ("i_a", &self.i_a),
            ("i_b", &self.i_b),
            ("i_c", &self.i_c),
            ("v_a", &self.v_a),
            ("v_b", &self.v_b),
            ("v_c", &self.v_c),
            ("i_d", &self.i_d),
            ("i_q", &self.i_q),
            ("i_dc", &self.i_dc),
            ("torque", &self.torque),
            ("v_dc", &self.v_dc),
            ("theta_ctrl", &self.theta_ctrl),
            ("theta_est", &self.theta_est),
            ("theta_virtual", &self.theta_virtual),
            ("theta_comp", &self.theta_comp),
            ("speed_est", &self.speed_est),
            ("id_ctrl", &self.id_ctrl),
            ("iq_ctrl", &self.iq_ctrl),
            ("iq_ref", &self.iq_ref),
            ("i_dc_ref", &self.i_dc_ref),
            ("duty_dc", &self.duty_dc),
            ("mode", &self.mode),
            ("fault", &self.fault),
        ]
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.time.len()
    }

    /// True when no row was recorded.
    pub fn is_empty(&self) -> bool {
        self.time.is_empty()
    }

    /// Writes the columns as CSV with a header line, every value in Rust's `{}` form.
    pub fn write_csv<W: Write>(&self, w: W) -> io::Result<()> {
        let cols = self.columns();
        let mut out = CsvRows::new(w, cols.iter().map(|(n, _)| *n), NumberForm::Display)?;
        for r in 0..self.len() {
            out.row(cols.iter().map(|(_, c)| c[r]))?;
        }
        out.finish()
    }

    /// The docs/design.md §5 figures of this trace.
    pub fn metrics(&self, tl: &Timeline) -> StartupMetrics {
        startup_metrics(&self.time, &self.speed, &self.i_d, &self.i_q, &self.theta_ctrl, &self.theta_e, tl)
    }

    /// The modes visited, in order, each with the time it was entered (from the events).
    pub fn mode_sequence(&self) -> Vec<(f64, crate::controller::Mode)> {
        self.events
            .iter()
            .filter_map(|e| match e {
                ControllerEvent::ModeChange { time, to, .. } => Some((*time, *to)),
                _ => None,
            })
            .collect()
    }
}

/// Runs the closed loop of `cfg` and records it.
pub fn simulate(cfg: &SimConfig) -> Result<LoopTrace, SimError> {
    let h = cfg.comm_step;
    if !(h.is_finite() && h > 0.0) {
        return Err(SimError::Config(format!("comm_step must be > 0; got {h}")));
    }
    if !(cfg.stop_time.is_finite() && cfg.stop_time > 0.0) {
        return Err(SimError::Config(format!("stop_time must be > 0; got {}", cfg.stop_time)));
    }
    if !(cfg.output_interval.is_finite() && cfg.output_interval > 0.0) {
        return Err(SimError::Config(format!("output_interval must be > 0; got {}", cfg.output_interval)));
    }
    let mut plant = Plant::new(cfg.plant.clone()).map_err(SimError::Plant)?;
    let mut ctrl = Controller::new(cfg.controller.clone(), 0.0).map_err(SimError::Controller)?;
    let n_steps = (cfg.stop_time / h).round() as usize;
    let stride = ((cfg.output_interval / h).round() as usize).max(1);
    let mut rng = StdRng::seed_from_u64(cfg.noise.as_ref().map_or(0, |n| n.seed));
    let mut gauss = |scale: f64| -> f64 {
        let z: f64 = StandardNormal.sample(&mut rng);
        z * scale
    };
    let mut tr = LoopTrace::default();
    let mut events = Vec::new();
    let r_c0 = cfg.plant.r_c;
    for k in 0..n_steps {
        let t = k as f64 * h;
        if let Some((t0, t1, r_c1)) = cfg.r_c_ramp
            && t >= t0
        {
            let f = ((t - t0) / (t1 - t0)).clamp(0.0, 1.0);
            plant.set_cable_resistance(r_c0 + f * (r_c1 - r_c0)).map_err(SimError::Plant)?;
        }
        if let Some(&(_, t_break)) = cfg.t_break.iter().find(|(at, _)| (t - at).abs() < 0.5 * h) {
            plant.set_breakaway_torque(t_break).map_err(SimError::Plant)?;
        }
        let po = plant.outputs();
        let mut inp = ControllerInputs {
            i_a: po.i_a,
            i_b: po.i_b,
            i_c: po.i_c,
            v_a: po.v_a,
            v_b: po.v_b,
            v_c: po.v_c,
            i_dc: po.i_dc,
            speed_ref: schedule(&cfg.speed_ref, t, DEFAULT_SPEED_REF),
            enable: schedule(&cfg.enable, t, true),
        };
        if let Some(nc) = &cfg.noise {
            let (si, sv, sd) =
                (nc.rel_std * nc.current_scale, nc.rel_std * nc.voltage_scale, nc.rel_std * nc.dc_current_scale);
            inp.i_a += gauss(si);
            inp.i_b += gauss(si);
            inp.i_c += gauss(si);
            inp.v_a += gauss(sv);
            inp.v_b += gauss(sv);
            inp.v_c += gauss(sv);
            inp.i_dc += gauss(sd);
        }
        ctrl.do_step(t, h, &inp, &mut events);
        let co = ctrl.outputs();
        if k % stride == 0 {
            tr.time.push(t);
            tr.speed.push(po.speed);
            tr.theta_e.push(po.theta_e);
            tr.i_a.push(po.i_a);
            tr.i_b.push(po.i_b);
            tr.i_c.push(po.i_c);
            tr.v_a.push(po.v_a);
            tr.v_b.push(po.v_b);
            tr.v_c.push(po.v_c);
            tr.i_d.push(po.i_d);
            tr.i_q.push(po.i_q);
            tr.i_dc.push(po.i_dc);
            tr.torque.push(po.torque);
            tr.v_dc.push(po.v_dc);
            tr.theta_ctrl.push(co.theta_ctrl);
            tr.theta_est.push(co.theta_est);
            tr.theta_virtual.push(co.theta_virtual);
            tr.theta_comp.push(co.theta_comp);
            tr.speed_est.push(co.speed_est);
            tr.id_ctrl.push(co.id_ctrl);
            tr.iq_ctrl.push(co.iq_ctrl);
            tr.iq_ref.push(co.iq_ref);
            tr.i_dc_ref.push(co.i_dc_ref);
            tr.duty_dc.push(co.duty_dc);
            tr.mode.push(co.mode as i32 as f64);
            tr.fault.push(co.fault as i32 as f64);
        }
        let pi = PlantInputs {
            m_a: co.m_a,
            m_b: co.m_b,
            m_c: co.m_c,
            duty_dc: co.duty_dc,
            load_torque: schedule(&cfg.load_torque, t, 0.0),
        };
        plant.step(&pi, h);
    }
    tr.events = events;
    Ok(tr)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn schedule_holds_last_value() {
        let s = [(1.0, 5.0), (2.0, 7.0)];
        assert_eq!(schedule(&s, 0.5, 3.0), 3.0);
        assert_eq!(schedule(&s, 1.0, 3.0), 5.0);
        assert_eq!(schedule(&s, 9.0, 3.0), 7.0);
    }

    #[test]
    fn noisy_runs_are_deterministic() {
        let cfg = SimConfig { stop_time: 0.05, noise: Some(NoiseConfig::default()), ..SimConfig::default() };
        let a = simulate(&cfg).unwrap();
        let b = simulate(&cfg).unwrap();
        assert_eq!(a, b);
        assert_eq!(a.len(), 500);
    }

    #[test]
    fn csv_has_header_and_one_line_per_row() {
        let cfg = SimConfig { stop_time: 0.01, output_interval: 1e-3, ..SimConfig::default() };
        let tr = simulate(&cfg).unwrap();
        let mut buf = Vec::new();
        tr.write_csv(&mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let lines: Vec<&str> = text.lines().collect();
        assert_eq!(lines.len(), 1 + tr.len());
        assert!(lines[0].starts_with("time,speed,theta_e"));
        assert_eq!(tr.len(), 10);
    }

    #[test]
    fn csv_values_are_in_display_form_one_line_each() {
        // every column holds the same values; the text is what `{}` prints, comma-separated,
        // `\n`-terminated, nothing quoted
        let vals = [0.0, -0.0, 1e-7, -2.5, 1e21, f64::NAN, f64::INFINITY, f64::NEG_INFINITY, 0.1 + 0.2];
        let mut tr = LoopTrace::default();
        let n_cols = tr.columns().len();
        for c in [
            &mut tr.time,
            &mut tr.speed,
            &mut tr.theta_e,
            &mut tr.i_a,
            &mut tr.i_b,
            &mut tr.i_c,
            &mut tr.v_a,
            &mut tr.v_b,
            &mut tr.v_c,
            &mut tr.i_d,
            &mut tr.i_q,
            &mut tr.i_dc,
            &mut tr.torque,
            &mut tr.v_dc,
            &mut tr.theta_ctrl,
            &mut tr.theta_est,
            &mut tr.theta_virtual,
            &mut tr.theta_comp,
            &mut tr.speed_est,
            &mut tr.id_ctrl,
            &mut tr.iq_ctrl,
            &mut tr.iq_ref,
            &mut tr.i_dc_ref,
            &mut tr.duty_dc,
            &mut tr.mode,
            &mut tr.fault,
        ] {
            c.extend(vals);
        }
        let mut buf = Vec::new();
        tr.write_csv(&mut buf).unwrap();
        let mut want = tr.columns().iter().map(|(n, _)| *n).collect::<Vec<_>>().join(",") + "\n";
        for text in
            ["0", "-0", "0.0000001", "-2.5", "1000000000000000000000", "NaN", "inf", "-inf", "0.30000000000000004"]
        {
            want += &vec![text; n_cols].join(",");
            want += "\n";
        }
        assert_eq!(String::from_utf8(buf).unwrap(), want);
    }
}
