//! Fixed-step co-simulation of connected FMI 2.0 CS FMUs, Gauss–Seidel or Jacobi.
//!
//! At each communication point t, instances are stepped in the configured order; before an
//! instance steps, each of its connected inputs is set from the source's current output
//! (so an instance later in the order sees the outputs its predecessors produced for t —
//! the controller-first order of docs/design.md §4). With [`Algorithm::Jacobi`] every
//! connected output is read at t before any instance steps, so no instance sees another's
//! step to t + h. A connection may carry an SSP linear transformation ([`Connection`]).
//! Timed input changes apply at the first
//! communication point at or after their time; their targets must be inputs or tunable
//! parameters, which is checked with every name before the first step. A trace row for t
//! is read after the instance named `record_after` has stepped (default: before any
//! steps), so that a sampled controller's outputs pair with the plant state at the same
//! sample instant (then there is no row at the stop time itself, where nothing steps).
//!
//! Speed: every name is resolved and every buffer (the per-call value arrays, the
//! connection buffers, the trace, reserved for all its rows from the stop time and the
//! output interval) is made before the first step, so the loop itself allocates nothing
//! on the master side. The trace is one flat `Vec<f64>` with a row stride; variables
//! needed at every communication point (the startup metrics) are recorded separately with
//! [`CoSim::record_every_step`], read with the connections' calls where no set or step
//! comes between (`share_reads`).
//!
//! Owns: [`CoSim`], [`Trace`], the start-value/connection/event plumbing. Must not know
//! any model: everything goes through variable names of the modelDescriptions.

use crate::csv_rows::{CsvRows, NumberForm};
use csifoc_fmi2::Status;
use csifoc_fmi2_import::Fmu2Instance;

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

/// How the instances exchange values within a communication step.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Deserialize, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Algorithm {
    /// In stepping order, each instance's inputs set from its predecessors' outputs of the
    /// same step just before it steps (the controller-first order of docs/design.md §4).
    #[default]
    GaussSeidel,
    /// Every connected output read at t before any instance steps, then every instance
    /// stepped from t (as OSP libcosim, ecos and fmpy's `simulate_ssp` step).
    Jacobi,
}

/// A connection output → input, with the SSP linear transformation
/// `to = factor · from + offset` (identity: 1 and 0, applied as no operation, so the value
/// passes bit for bit).
#[derive(Clone, Debug, PartialEq)]
pub struct Connection {
    /// The output.
    pub from: VarRef,
    /// The input.
    pub to: VarRef,
    /// Factor (Real connections only).
    pub factor: f64,
    /// Offset (Real connections only).
    pub offset: f64,
}

impl Connection {
    /// `from` → `to` unchanged.
    pub fn direct(from: VarRef, to: VarRef) -> Connection {
        Connection { from, to, factor: 1.0, offset: 0.0 }
    }

    /// Whether the value passes unchanged.
    pub fn is_identity(&self) -> bool {
        self.factor == 1.0 && self.offset == 0.0
    }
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
    pub connections: Vec<Connection>,
    /// Gauss–Seidel (stepping order) or Jacobi.
    pub algorithm: Algorithm,
    /// Timed input changes.
    pub events: Vec<TimedSet>,
    /// Variables recorded in the trace.
    pub record: Vec<VarRef>,
    /// Read each trace row after this instance stepped (None: before any step).
    pub record_after: Option<String>,
    /// Turn on the FMUs' debug logging (events, calls) and echo to stderr.
    pub debug_log: bool,
}

/// Recorded values: one column per recorded variable, one row per output instant, stored
/// flat: row `i` is `data[i * stride .. (i + 1) * stride]` with `stride = names.len()`.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Trace {
    /// Column names (`instance.variable`), the first being `time`.
    pub names: Vec<String>,
    /// The values, row after row.
    data: Vec<f64>,
}

impl Trace {
    /// An empty trace with these columns, with room for `rows` rows.
    pub fn with_capacity(names: Vec<String>, rows: usize) -> Trace {
        let data = Vec::with_capacity(rows.saturating_mul(names.len()));
        Trace { names, data }
    }

    /// Values per row (the number of columns).
    pub fn stride(&self) -> usize {
        self.names.len()
    }

    /// Number of rows.
    pub fn len(&self) -> usize {
        self.data.len().checked_div(self.stride()).unwrap_or(0)
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        let n = self.stride();
        &self.data[i * n..(i + 1) * n]
    }

    /// The rows in order.
    pub fn rows(&self) -> impl ExactSizeIterator<Item = &[f64]> + '_ {
        self.data.chunks_exact(self.stride().max(1))
    }

    /// Append a row (`row.len()` must be the stride).
    pub fn push_row(&mut self, row: &[f64]) {
        assert_eq!(row.len(), self.stride(), "a trace row has one value per column");
        self.data.extend_from_slice(row);
    }

    /// Index of a column by name.
    pub fn column_index(&self, name: &str) -> Option<usize> {
        self.names.iter().position(|n| n == name)
    }

    /// A column by name.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.column_index(name)?;
        Some(self.data.iter().skip(i).step_by(self.stride()).copied().collect())
    }

    /// Write as CSV: a header with the names, then one line per row with every value in
    /// Rust's round-trip `{:?}` form.
    pub fn write_csv<W: std::io::Write>(&self, w: W) -> Result<(), csv::Error> {
        let mut out = CsvRows::new(w, &self.names, NumberForm::Debug)?;
        for r in self.rows() {
            out.row(r.iter().copied())?;
        }
        Ok(out.finish()?)
    }
}

/// What a run recorded: the trace at the output interval and, for the variables asked for
/// with [`CoSim::record_every_step`], a trace at every communication point.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Recorded {
    /// Every recorded variable at the output interval (what `trace.csv` holds).
    pub trace: Trace,
    /// `time` and the variables of [`CoSim::record_every_step`] at every communication
    /// point (same rows rule as `trace`, output interval = step); no rows when none was
    /// asked for.
    pub every_step: Trace,
}

#[derive(Clone, Copy)]
struct Slot {
    inst: usize,
    vr: u32,
    ty: ScalarType,
}

/// Values of one type moved in one FMI call: from `vrs` of instance `inst` to `cols`, with
/// the scratch buffers of the call made once, so a step allocates nothing. `vrs` may go on
/// past `cols`: those values are read for another batch ([`share_reads`]).
struct Batch {
    inst: usize,
    ty: ScalarType,
    vrs: Vec<u32>,
    cols: Vec<usize>,
    reals: Vec<f64>,
    ints: Vec<i32>,
    bools: Vec<bool>,
    /// Read by another batch's call ([`share_reads`]): that batch's index and where its
    /// values for this one begin.
    shared: Option<(usize, usize)>,
}

impl Batch {
    fn new(inst: usize, ty: ScalarType) -> Batch {
        Batch {
            inst,
            ty,
            vrs: Vec::new(),
            cols: Vec::new(),
            reals: Vec::new(),
            ints: Vec::new(),
            bools: Vec::new(),
            shared: None,
        }
    }

    fn one(s: Slot) -> Batch {
        let mut b = Batch::new(s.inst, s.ty);
        b.vrs.push(s.vr);
        b.cols.push(0);
        b.sized()
    }

    /// Size the scratch buffer of this batch's type.
    fn sized(mut self) -> Batch {
        self.size_scratch();
        self
    }

    fn size_scratch(&mut self) {
        let n = self.vrs.len();
        match self.ty {
            ScalarType::Real => self.reals = vec![0.0; n],
            ScalarType::Integer => self.ints = vec![0; n],
            ScalarType::Boolean => self.bools = vec![false; n],
            ScalarType::String => {}
        }
    }

    /// Copy the values `src` read for this batch ([`Batch::shared`]) into `buf[cols[j]]`.
    fn copy_shared(&self, src: &Batch, at: usize, buf: &mut [f64]) {
        let n = self.cols.len();
        match src.ty {
            ScalarType::Real => {
                for (v, &c) in src.reals[at..at + n].iter().zip(&self.cols) {
                    buf[c] = *v;
                }
            }
            ScalarType::Integer => {
                for (v, &c) in src.ints[at..at + n].iter().zip(&self.cols) {
                    buf[c] = f64::from(*v);
                }
            }
            ScalarType::Boolean => {
                for (v, &c) in src.bools[at..at + n].iter().zip(&self.cols) {
                    buf[c] = f64::from(u8::from(*v));
                }
            }
            ScalarType::String => {}
        }
    }
}

/// Read what the every-step recording `dense` (read after instance `after` stepped) and the
/// connections need of one instance with one FMI call where nothing sets or steps that
/// instance between the two reads, so both see the same values: a variable of another
/// instance with the connections into `after` (read just before it steps), and a variable of
/// `after` itself with the connections into each later instance (read after the recording).
fn share_reads(transfers: &mut [Option<Transfer>], dense: &mut Recorder, after: usize) {
    for (x, rb) in dense.batches.iter_mut().enumerate() {
        if rb.inst != after {
            let Some(tr) = transfers[after].as_mut() else { continue };
            if let Some((y, fb)) = tr.from.iter_mut().enumerate().find(|(_, f)| f.inst == rb.inst && f.ty == rb.ty) {
                rb.shared = Some((y, fb.vrs.len()));
                fb.vrs.extend_from_slice(&rb.vrs);
                fb.size_scratch();
            }
        } else {
            for tr in transfers[after + 1..].iter_mut().flatten() {
                if let Some(fb) = tr.from.iter_mut().find(|f| f.inst == after && f.ty == rb.ty) {
                    fb.shared = Some((x, rb.vrs.len()));
                    rb.vrs.extend_from_slice(&fb.vrs);
                }
            }
            rb.size_scratch();
        }
    }
}

/// Group slots by (instance, type), remembering each slot's position.
fn batches(slots: impl IntoIterator<Item = (usize, Slot)>) -> Vec<Batch> {
    let mut out: Vec<Batch> = Vec::new();
    for (col, s) in slots {
        let b = match out.iter().position(|b| b.inst == s.inst && b.ty == s.ty) {
            Some(i) => &mut out[i],
            None => {
                out.push(Batch::new(s.inst, s.ty));
                out.last_mut().expect("just pushed")
            }
        };
        b.vrs.push(s.vr);
        b.cols.push(col);
    }
    out.into_iter().map(Batch::sized).collect()
}

/// The connections into one instance: read `from` batches into `buf`, transform the
/// columns of `linear` (column, factor, offset), write `to` batches.
struct Transfer {
    from: Vec<Batch>,
    to: Vec<Batch>,
    buf: Vec<f64>,
    linear: Vec<(usize, f64, f64)>,
}

/// A timed set, resolved: when, the one-value batch, the value, the text for an error.
struct Event {
    time: f64,
    batch: Batch,
    value: [f64; 1],
    what: String,
}

struct Member<'a> {
    name: String,
    fmu: &'a Fmu,
    instance: Fmu2Instance,
}

/// A set of instantiated, connected FMUs.
pub struct CoSim<'a> {
    members: Vec<Member<'a>>,
    cfg: CoSimConfig,
    every_step: Vec<VarRef>,
}

fn call_err(m: &Member<'_>, call: &str, s: Status) -> FmuError {
    FmuError::Call {
        instance: m.name.clone(),
        call: call.into(),
        status: s.name().into(),
        log: m.instance.log().text(),
    }
}

fn check(m: &Member<'_>, call: &str, s: Status) -> Result<(), FmuError> {
    if s <= Status::Warning { Ok(()) } else { Err(call_err(m, call, s)) }
}

/// A recording: rows into `trace` every `every` steps (and at the last point without
/// `record_after`), read with `batches` into `row`.
struct Recorder {
    trace: Trace,
    batches: Vec<Batch>,
    row: Vec<f64>,
    every: u64,
    on: bool,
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
            let instance = fmu.instantiate(name, cfg.debug_log, cfg.debug_log)?;
            members.push(Member { name: (*name).to_string(), fmu, instance });
        }
        Ok(CoSim { members, cfg, every_step: Vec::new() })
    }

    /// Also record these variables at every communication point (for figures that need
    /// the full rate, e.g. the startup metrics), into [`Recorded::every_step`].
    pub fn record_every_step(mut self, vars: Vec<VarRef>) -> CoSim<'a> {
        self.every_step = vars;
        self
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

    /// Refuse a timed set of a variable that FMI 2.0 lets no master set after
    /// initialization (an output, a fixed parameter), before the run starts.
    fn settable_while_stepping(&self, r: &VarRef) -> Result<(), FmuError> {
        let slot = self.slot(r)?;
        let fmu = self.members[slot.inst].fmu;
        let v = fmu.variable(&r.variable)?;
        if v.settable_while_stepping() {
            return Ok(());
        }
        Err(FmuError::NotSettable {
            variable: r.to_string(),
            model: fmu.md.model_name.clone(),
            causality: v.causality.clone(),
            variability: v.variability.clone(),
        })
    }

    /// Write `buf[b.cols[j]]` to `b.vrs[j]` in one call.
    fn write(&mut self, b: &mut Batch, buf: &[f64], what: impl FnOnce() -> String) -> Result<(), FmuError> {
        let m = &mut self.members[b.inst];
        let st = match b.ty {
            ScalarType::Real => {
                for (v, &c) in b.reals.iter_mut().zip(&b.cols) {
                    *v = buf[c];
                }
                m.instance.set_real(&b.vrs, &b.reals)
            }
            ScalarType::Integer => {
                for (v, &c) in b.ints.iter_mut().zip(&b.cols) {
                    *v = buf[c] as i32;
                }
                m.instance.set_integer(&b.vrs, &b.ints)
            }
            ScalarType::Boolean => {
                for (v, &c) in b.bools.iter_mut().zip(&b.cols) {
                    *v = buf[c] != 0.0;
                }
                m.instance.set_boolean(&b.vrs, &b.bools)
            }
            ScalarType::String => Status::Error,
        };
        if st > Status::Warning {
            return Err(call_err(m, &what(), st));
        }
        Ok(())
    }

    /// Read `b.vrs` in one call into `buf[b.cols[j]]`.
    fn read(&mut self, b: &mut Batch, buf: &mut [f64]) -> Result<(), FmuError> {
        let m = &mut self.members[b.inst];
        let st = match b.ty {
            ScalarType::Real => {
                let st = m.instance.get_real(&b.vrs, &mut b.reals);
                for (v, &c) in b.reals.iter().zip(&b.cols) {
                    buf[c] = *v;
                }
                st
            }
            ScalarType::Integer => {
                let st = m.instance.get_integer(&b.vrs, &mut b.ints);
                for (v, &c) in b.ints.iter().zip(&b.cols) {
                    buf[c] = f64::from(*v);
                }
                st
            }
            ScalarType::Boolean => {
                let st = m.instance.get_boolean(&b.vrs, &mut b.bools);
                for (v, &c) in b.bools.iter().zip(&b.cols) {
                    buf[c] = f64::from(u8::from(*v));
                }
                st
            }
            ScalarType::String => Status::Error,
        };
        check(m, "fmi2Get", st)
    }

    fn recorder(&self, vars: &[VarRef], every: u64, rows: u64) -> Result<Recorder, FmuError> {
        let slots: Vec<Slot> = vars.iter().map(|r| self.slot(r)).collect::<Result<_, _>>()?;
        let mut names = vec!["time".to_string()];
        names.extend(vars.iter().map(|r| r.to_string()));
        let row = vec![0.0; names.len()];
        let rows = usize::try_from(rows).unwrap_or(usize::MAX);
        Ok(Recorder {
            trace: Trace::with_capacity(names, rows),
            batches: batches(slots.into_iter().enumerate().map(|(c, s)| (c + 1, s))),
            row,
            every,
            on: true,
        })
    }

    /// Run from start to stop; `progress(t)` is called about every 1 % of the run.
    pub fn run(self, progress: &mut dyn FnMut(f64)) -> Result<Trace, FmuError> {
        self.run_recording(progress).map(|r| r.trace)
    }

    /// [`CoSim::run`], returning also the every-step recording.
    pub fn run_recording(mut self, progress: &mut dyn FnMut(f64)) -> Result<Recorded, FmuError> {
        let cfg = self.cfg.clone();
        // resolve every name first, so a typo fails before anything runs
        let mut starts: Vec<(Batch, [f64; 1], String)> = cfg
            .start_values
            .iter()
            .map(|(r, v)| Ok((Batch::one(self.slot(r)?), [v.as_f64()], r.to_string())))
            .collect::<Result<_, FmuError>>()?;
        let mut transfers: Vec<Option<Transfer>> = (0..self.members.len()).map(|_| None).collect();
        for (i, slot) in transfers.iter_mut().enumerate() {
            let mut pairs = Vec::new();
            let mut linear = Vec::new();
            for c in &cfg.connections {
                let t = self.slot(&c.to)?;
                if t.inst == i {
                    if !c.is_identity() {
                        linear.push((pairs.len(), c.factor, c.offset));
                    }
                    pairs.push((self.slot(&c.from)?, t));
                }
            }
            if !pairs.is_empty() {
                let from = batches(pairs.iter().enumerate().map(|(c, p)| (c, p.0)));
                let to = batches(pairs.iter().enumerate().map(|(c, p)| (c, p.1)));
                *slot = Some(Transfer { from, to, buf: vec![0.0; pairs.len()], linear });
            }
        }
        let mut events: Vec<Event> = cfg
            .events
            .iter()
            .map(|e| {
                self.settable_while_stepping(&e.target)?;
                Ok(Event {
                    time: e.time,
                    batch: Batch::one(self.slot(&e.target)?),
                    value: [e.value.as_f64()],
                    what: format!("fmi2Set of {} at t = {}", e.target, e.time),
                })
            })
            .collect::<Result<_, FmuError>>()?;
        events.sort_by(|a, b| a.time.total_cmp(&b.time));
        let n_steps = ((cfg.stop_time - cfg.start_time) / cfg.step).round() as u64;
        let every = ((cfg.output_interval / cfg.step).round() as u64).max(1);
        let dense = std::mem::take(&mut self.every_step);
        let mut recorders = [
            self.recorder(&cfg.record, every, n_steps / every + 2)?,
            self.recorder(&dense, 1, if dense.is_empty() { 0 } else { n_steps + 1 })?,
        ];
        recorders[1].on = !dense.is_empty();
        let record_after = match &cfg.record_after {
            None => None,
            Some(n) => Some(self.members.iter().position(|m| &m.name == n).ok_or_else(|| {
                FmuError::UnknownVariable("the scenario".into(), format!("record_after = {n} (not an instance)"))
            })?),
        };
        // only Gauss–Seidel reads in the order the sharing assumes
        if let Some(after) = record_after
            && recorders[1].on
            && cfg.algorithm == Algorithm::GaussSeidel
        {
            share_reads(&mut transfers, &mut recorders[1], after);
        }

        for m in &mut self.members {
            let s = m.instance.setup_experiment(None, cfg.start_time, Some(cfg.stop_time));
            check(m, "fmi2SetupExperiment", s)?;
        }
        // the start values after fmi2SetupExperiment (FMI 2.0 allows them before as well, but
        // an FMU that sets its defaults there would lose them: 20-sim's do)
        for (b, v, what) in &mut starts {
            self.write(b, v, || format!("start value {what}"))?;
        }
        for m in &mut self.members {
            let s = m.instance.enter_initialization_mode();
            check(m, "fmi2EnterInitializationMode", s)?;
        }
        for m in &mut self.members {
            let s = m.instance.exit_initialization_mode();
            check(m, "fmi2ExitInitializationMode", s)?;
        }

        let mut next_event = 0;
        let progress_every = (n_steps / 100).max(1);

        for k in 0..=n_steps {
            let t = cfg.start_time + k as f64 * cfg.step;
            let last = k == n_steps;
            while let Some(e) = events.get_mut(next_event)
                && e.time <= t + 1e-9 * cfg.step
            {
                let what = &e.what;
                self.write(&mut e.batch, &e.value, || what.clone())?;
                next_event += 1;
            }
            // a row read after an instance stepped exists only for t < stop
            let due = |r: &Recorder| r.on && (k % r.every == 0 || last) && !(last && record_after.is_some());
            if record_after.is_none() {
                for r in &mut recorders {
                    if due(r) {
                        self.read_row(t, r, None)?;
                    }
                }
            }
            if last {
                break;
            }
            let jacobi = cfg.algorithm == Algorithm::Jacobi;
            if jacobi {
                // every connected output at t, before anything steps
                for tr in transfers.iter_mut().flatten() {
                    self.gather(tr, &recorders[1].batches)?;
                }
            }
            for (i, transfer) in transfers.iter_mut().enumerate() {
                if let Some(tr) = transfer {
                    if !jacobi {
                        self.gather(tr, &recorders[1].batches)?;
                    }
                    for b in &mut tr.to {
                        self.write(b, &tr.buf, || format!("fmi2Set of the connected inputs at t = {t}"))?;
                    }
                }
                let m = &mut self.members[i];
                let s = m.instance.do_step(t, cfg.step);
                if s > Status::Warning {
                    return Err(call_err(m, &format!("fmi2DoStep(t = {t}, h = {})", cfg.step), s));
                }
                if record_after == Some(i) {
                    for r in &mut recorders {
                        if due(r) {
                            self.read_row(t, r, transfer.as_ref())?;
                        }
                    }
                }
            }
            if k % progress_every == 0 {
                progress(t);
            }
        }
        for m in &mut self.members {
            let s = m.instance.terminate();
            check(m, "fmi2Terminate", s)?;
        }
        let [trace, every_step] = recorders.map(|r| r.trace);
        Ok(Recorded { trace, every_step })
    }

    /// Read the outputs of one transfer into its buffer (a batch that the every-step
    /// recording's call read already copied from `dense`, [`share_reads`]) and apply its
    /// transformations.
    fn gather(&mut self, tr: &mut Transfer, dense: &[Batch]) -> Result<(), FmuError> {
        for b in &mut tr.from {
            match b.shared {
                Some((x, at)) => b.copy_shared(&dense[x], at, &mut tr.buf),
                None => self.read(b, &mut tr.buf)?,
            }
        }
        for &(c, factor, offset) in &tr.linear {
            // SSP LinearTransformation
            tr.buf[c] = factor * tr.buf[c] + offset;
        }
        Ok(())
    }

    /// Read one row at `t` into the recorder's trace (no allocation: the trace was
    /// reserved for every row of the run); `into` holds the connections just read into the
    /// instance that stepped, whose calls read some of the row ([`share_reads`]).
    fn read_row(&mut self, t: f64, r: &mut Recorder, into: Option<&Transfer>) -> Result<(), FmuError> {
        r.row[0] = t;
        for b in &mut r.batches {
            match (b.shared, into) {
                (Some((y, at)), Some(tr)) => b.copy_shared(&tr.from[y], at, &mut r.row),
                _ => self.read(b, &mut r.row)?,
            }
        }
        r.trace.push_row(&r.row);
        Ok(())
    }
}

/// Connect every output of one instance to the identically named input of another (how
/// `csifoc run` wires a scenario's instances without `[[connections]]`, and the
/// connections of its SSP package).
pub fn connect_by_name(instances: &[(String, &Fmu)]) -> Vec<Connection> {
    let mut out = Vec::new();
    for (src, sf) in instances {
        for v in sf.md.variables.iter().filter(|v| v.causality == "output") {
            for (dst, df) in instances.iter().filter(|(d, _)| d != src) {
                if df.md.variables.iter().any(|w| w.causality == "input" && w.name == v.name) {
                    out.push(Connection::direct(
                        VarRef { instance: src.clone(), variable: v.name.clone() },
                        VarRef { instance: dst.clone(), variable: v.name.clone() },
                    ));
                }
            }
        }
    }
    out
}
