//! Fixed-step Gauss–Seidel co-simulation of connected FMI 2.0 CS FMUs.
//!
//! At each communication point t, instances are stepped in the configured order; before an
//! instance steps, each of its connected inputs is set from the source's current output
//! (so an instance later in the order sees the outputs its predecessors produced for t —
//! the controller-first order of DESIGN.md §4). Timed input changes apply at the first
//! communication point at or after their time. A trace row for t is read after the
//! instance named `record_after` has stepped (default: before any steps), so that a
//! sampled controller's outputs pair with the plant state at the same sample instant
//! (then there is no row at the stop time itself, where nothing steps).
//!
//! Owns: [`CoSim`], [`Trace`], the start-value/connection/event plumbing. Must not know
//! any model: everything goes through variable names of the modelDescriptions.

use crate::fmi2::Status;
use csifoc_fmi2_import::Slave;

use super::fmu::{Fmu, FmuError, ScalarType};

/// A value to set on a variable.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Value {
    /// Real
    Real(f64),
    /// Integer
    Integer(i32),
    /// Boolean
    Boolean(bool),
}

impl Value {
    /// As f64 (Integer and Boolean exactly).
    pub fn as_f64(self) -> f64 {
        match self {
            Value::Real(x) => x,
            Value::Integer(i) => f64::from(i),
            Value::Boolean(b) => f64::from(u8::from(b)),
        }
    }
}

/// `instance.variable` reference.
#[derive(Clone, Debug, PartialEq, Eq, Hash)]
pub struct VarRef {
    /// Instance name.
    pub instance: String,
    /// Variable name.
    pub variable: String,
}

impl VarRef {
    /// Parse `instance.variable`.
    pub fn parse(s: &str) -> Option<VarRef> {
        let (i, v) = s.split_once('.')?;
        (!i.is_empty() && !v.is_empty()).then(|| VarRef { instance: i.into(), variable: v.into() })
    }
}

impl std::fmt::Display for VarRef {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}.{}", self.instance, self.variable)
    }
}

/// A timed change of a variable (an input, usually).
#[derive(Clone, Debug, PartialEq)]
pub struct TimedSet {
    /// When [s].
    pub time: f64,
    /// What.
    pub target: VarRef,
    /// To what.
    pub value: Value,
}

/// Everything a run needs besides the FMUs.
#[derive(Clone, Debug, PartialEq)]
pub struct CoSimConfig {
    /// Start time [s].
    pub start_time: f64,
    /// Stop time [s].
    pub stop_time: f64,
    /// Communication step [s].
    pub step: f64,
    /// Trace output interval [s] (a multiple of the step; rounded to one).
    pub output_interval: f64,
    /// Start values set after instantiation (parameters, input start values).
    pub start_values: Vec<(VarRef, Value)>,
    /// Connections output → input.
    pub connections: Vec<(VarRef, VarRef)>,
    /// Timed input changes.
    pub events: Vec<TimedSet>,
    /// Variables recorded in the trace.
    pub record: Vec<VarRef>,
    /// Read each trace row after this instance stepped (None: before any step).
    pub record_after: Option<String>,
    /// Turn on the FMUs' debug logging (events, calls) and echo to stderr.
    pub debug_log: bool,
}

/// Recorded values: one column per recorded variable, one row per output instant.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Column names (`instance.variable`), the first being `time`.
    pub names: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl Trace {
    /// A column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }

    /// Write as CSV.
    pub fn write_csv<W: std::io::Write>(&self, w: W) -> Result<(), csv::Error> {
        let mut out = csv::Writer::from_writer(w);
        out.write_record(&self.names)?;
        for r in &self.rows {
            out.write_record(r.iter().map(|x| format!("{x:?}")))?;
        }
        out.flush()?;
        Ok(())
    }
}

#[derive(Clone, Copy)]
struct Slot {
    inst: usize,
    vr: u32,
    ty: ScalarType,
}

/// Values of one type moved in one FMI call: from `vrs` of instance `inst` to `cols`.
struct Batch {
    inst: usize,
    ty: ScalarType,
    vrs: Vec<u32>,
    cols: Vec<usize>,
}

/// Group slots by (instance, type), remembering each slot's position.
fn batches(slots: impl IntoIterator<Item = (usize, Slot)>) -> Vec<Batch> {
    let mut out: Vec<Batch> = Vec::new();
    for (col, s) in slots {
        match out.iter_mut().find(|b| b.inst == s.inst && b.ty == s.ty) {
            Some(b) => {
                b.vrs.push(s.vr);
                b.cols.push(col);
            }
            None => out.push(Batch { inst: s.inst, ty: s.ty, vrs: vec![s.vr], cols: vec![col] }),
        }
    }
    out
}

/// The connections into one instance: read `from` batches into a buffer, write `to` batches.
struct Transfer {
    from: Vec<Batch>,
    to: Vec<Batch>,
    len: usize,
}

struct Member<'a> {
    name: String,
    fmu: &'a Fmu,
    slave: Slave,
}

/// A set of instantiated, connected FMUs.
pub struct CoSim<'a> {
    members: Vec<Member<'a>>,
    cfg: CoSimConfig,
}

fn call_err(m: &Member<'_>, call: &str, s: Status) -> FmuError {
    FmuError::Call { instance: m.name.clone(), call: call.into(), status: s.name().into(), log: m.slave.log().text() }
}

fn check(m: &Member<'_>, call: &str, s: Status) -> Result<(), FmuError> {
    if s <= Status::Warning { Ok(()) } else { Err(call_err(m, call, s)) }
}

impl<'a> CoSim<'a> {
    /// Instantiate `instances` (name, FMU) in stepping order and set the start values.
    pub fn new(instances: &[(&str, &'a Fmu)], cfg: CoSimConfig) -> Result<CoSim<'a>, FmuError> {
        if !(cfg.step > 0.0 && cfg.stop_time > cfg.start_time) {
            return Err(FmuError::Unsupported(
                Default::default(),
                format!(
                    "the communication step ({}) must be > 0 and the stop time ({}) after the start time ({})",
                    cfg.step, cfg.stop_time, cfg.start_time
                ),
            ));
        }
        let mut members = Vec::new();
        for (name, fmu) in instances {
            let slave = fmu.instantiate(name, cfg.debug_log, cfg.debug_log)?;
            members.push(Member { name: (*name).to_string(), fmu, slave });
        }
        Ok(CoSim { members, cfg })
    }

    fn slot(&self, r: &VarRef) -> Result<Slot, FmuError> {
        let inst = self.members.iter().position(|m| m.name == r.instance).ok_or_else(|| {
            FmuError::UnknownVariable(
                format!(
                    "the scenario (instances: {})",
                    self.members.iter().map(|m| m.name.as_str()).collect::<Vec<_>>().join(", ")
                ),
                r.to_string(),
            )
        })?;
        let v = self.members[inst].fmu.variable(&r.variable)?;
        Ok(Slot { inst, vr: v.vr, ty: v.ty })
    }

    fn set(&mut self, s: Slot, v: f64, what: &str) -> Result<(), FmuError> {
        let b = Batch { inst: s.inst, ty: s.ty, vrs: vec![s.vr], cols: vec![0] };
        self.write(&b, &[v], || what.to_string())
    }

    /// Write `buf[b.cols[j]]` to `b.vrs[j]` in one call.
    fn write(&mut self, b: &Batch, buf: &[f64], what: impl FnOnce() -> String) -> Result<(), FmuError> {
        let m = &mut self.members[b.inst];
        let st = match b.ty {
            ScalarType::Real => {
                let v: Vec<f64> = b.cols.iter().map(|&c| buf[c]).collect();
                m.slave.set_real(&b.vrs, &v)
            }
            ScalarType::Integer => {
                let v: Vec<i32> = b.cols.iter().map(|&c| buf[c] as i32).collect();
                m.slave.set_integer(&b.vrs, &v)
            }
            ScalarType::Boolean => {
                let v: Vec<bool> = b.cols.iter().map(|&c| buf[c] != 0.0).collect();
                m.slave.set_boolean(&b.vrs, &v)
            }
            ScalarType::String => Status::Error,
        };
        if st > Status::Warning {
            return Err(call_err(m, &what(), st));
        }
        Ok(())
    }

    /// Read `b.vrs` in one call into `buf[b.cols[j]]`.
    fn read(&mut self, b: &Batch, buf: &mut [f64], scratch: &mut Vec<f64>) -> Result<(), FmuError> {
        let m = &mut self.members[b.inst];
        let n = b.vrs.len();
        scratch.resize(n, 0.0);
        let st = match b.ty {
            ScalarType::Real => m.slave.get_real(&b.vrs, &mut scratch[..n]),
            ScalarType::Integer => {
                let mut x = vec![0; n];
                let st = m.slave.get_integer(&b.vrs, &mut x);
                scratch.iter_mut().zip(x).for_each(|(s, v)| *s = f64::from(v));
                st
            }
            ScalarType::Boolean => {
                let mut x = vec![false; n];
                let st = m.slave.get_boolean(&b.vrs, &mut x);
                scratch.iter_mut().zip(x).for_each(|(s, v)| *s = f64::from(u8::from(v)));
                st
            }
            ScalarType::String => Status::Error,
        };
        check(m, "fmi2Get", st)?;
        for (j, &c) in b.cols.iter().enumerate() {
            buf[c] = scratch[j];
        }
        Ok(())
    }

    /// Run from start to stop; `progress(t)` is called about every 1 % of the run.
    pub fn run(mut self, progress: &mut dyn FnMut(f64)) -> Result<Trace, FmuError> {
        let cfg = self.cfg.clone();
        // resolve every name first, so a typo fails before anything runs
        let starts: Vec<(Slot, f64, String)> = cfg
            .start_values
            .iter()
            .map(|(r, v)| Ok((self.slot(r)?, v.as_f64(), r.to_string())))
            .collect::<Result<_, FmuError>>()?;
        let mut transfers: Vec<Option<Transfer>> = (0..self.members.len()).map(|_| None).collect();
        for (i, slot) in transfers.iter_mut().enumerate() {
            let mut pairs = Vec::new();
            for (from, to) in &cfg.connections {
                let t = self.slot(to)?;
                if t.inst == i {
                    pairs.push((self.slot(from)?, t));
                }
            }
            if !pairs.is_empty() {
                let from = batches(pairs.iter().enumerate().map(|(c, p)| (c, p.0)));
                let to = batches(pairs.iter().enumerate().map(|(c, p)| (c, p.1)));
                *slot = Some(Transfer { from, to, len: pairs.len() });
            }
        }
        let mut events: Vec<(f64, Slot, f64, String)> = cfg
            .events
            .iter()
            .map(|e| {
                Ok((
                    e.time,
                    self.slot(&e.target)?,
                    e.value.as_f64(),
                    format!("fmi2Set of {} at t = {}", e.target, e.time),
                ))
            })
            .collect::<Result<_, FmuError>>()?;
        events.sort_by(|a, b| a.0.total_cmp(&b.0));
        let record: Vec<Slot> = cfg.record.iter().map(|r| self.slot(r)).collect::<Result<_, _>>()?;
        let record = batches(record.into_iter().enumerate().map(|(c, s)| (c + 1, s)));
        let record_after = match &cfg.record_after {
            None => None,
            Some(n) => Some(self.members.iter().position(|m| &m.name == n).ok_or_else(|| {
                FmuError::UnknownVariable("the scenario".into(), format!("record_after = {n} (not an instance)"))
            })?),
        };

        for (s, v, what) in &starts {
            self.set(*s, *v, &format!("start value {what}"))?;
        }
        for m in &mut self.members {
            let s = m.slave.setup_experiment(None, cfg.start_time, Some(cfg.stop_time));
            check(m, "fmi2SetupExperiment", s)?;
            let s = m.slave.enter_initialization_mode();
            check(m, "fmi2EnterInitializationMode", s)?;
        }
        for m in &mut self.members {
            let s = m.slave.exit_initialization_mode();
            check(m, "fmi2ExitInitializationMode", s)?;
        }

        let n_steps = ((cfg.stop_time - cfg.start_time) / cfg.step).round() as u64;
        let every = ((cfg.output_interval / cfg.step).round() as u64).max(1);
        let mut names = vec!["time".to_string()];
        names.extend(cfg.record.iter().map(|r| r.to_string()));
        let mut trace = Trace { names, rows: Vec::with_capacity((n_steps / every + 2) as usize) };
        let mut next_event = 0;
        let progress_every = (n_steps / 100).max(1);
        let mut row = vec![0.0; cfg.record.len() + 1];
        let (mut buf, mut scratch) = (Vec::new(), Vec::new());

        for k in 0..=n_steps {
            let t = cfg.start_time + k as f64 * cfg.step;
            let last = k == n_steps;
            while next_event < events.len() && events[next_event].0 <= t + 1e-9 * cfg.step {
                let (_, s, v, what) = events[next_event].clone();
                self.set(s, v, &what)?;
                next_event += 1;
            }
            // a row read after an instance stepped exists only for t < stop
            let recording = (k % every == 0 || last) && !(last && record_after.is_some());
            if recording && record_after.is_none() {
                self.read_row(t, &record, &mut row, &mut scratch)?;
                trace.rows.push(row.clone());
            }
            if last {
                break;
            }
            for (i, transfer) in transfers.iter().enumerate() {
                if let Some(tr) = transfer {
                    buf.resize(tr.len, 0.0);
                    for b in &tr.from {
                        self.read(b, &mut buf, &mut scratch)?;
                    }
                    for b in &tr.to {
                        self.write(b, &buf, || format!("fmi2Set of the connected inputs at t = {t}"))?;
                    }
                }
                let m = &mut self.members[i];
                let s = m.slave.do_step(t, cfg.step);
                if s > Status::Warning {
                    return Err(call_err(m, &format!("fmi2DoStep(t = {t}, h = {})", cfg.step), s));
                }
                if recording && record_after == Some(i) {
                    self.read_row(t, &record, &mut row, &mut scratch)?;
                    trace.rows.push(row.clone());
                }
            }
            if k % progress_every == 0 {
                progress(t);
            }
        }
        for m in &mut self.members {
            let s = m.slave.terminate();
            check(m, "fmi2Terminate", s)?;
        }
        Ok(trace)
    }

    fn read_row(&mut self, t: f64, record: &[Batch], row: &mut [f64], scratch: &mut Vec<f64>) -> Result<(), FmuError> {
        row[0] = t;
        for b in record {
            self.read(b, row, scratch)?;
        }
        Ok(())
    }
}
