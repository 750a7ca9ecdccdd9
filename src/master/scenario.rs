//! Scenario files (TOML): which FMUs, parameter overrides, time grid, timed input changes,
//! and the variants to run side by side. A bad file fails with the line and the key.
//!
//! Owns: the file format ([`Scenario`]) and its translation into a [`CoSimConfig`]. Must
//! not know model equations; parameter names are checked against the modelDescriptions
//! when the run starts.
//!
//! ```toml
//! name = "speed-steps"
//! description = "after the startup, 300 -> 600 -> 450 rpm with a load-torque step"
//! stop_time = 12.0          # s
//! step = 1e-4               # communication step, s
//! output_interval = 1e-3    # trace.csv row interval, s
//!
//! [fmus]                    # instance name = FMU file (relative: target/fmu/), in stepping order
//! controller = "CsiFocController.fmu"
//! plant = "CsiPmsmPlant.fmu"
//!
//! [parameters.plant]        # start values set before initialization
//! k_pump = 0.0165
//!
//! [[events]]                # timed input changes
//! time = 6.0
//! set = "controller.speed_ref"
//! value = 600
//!
//! [[events]]                # a ramp: from `from` at `time` to `value` at `until`,
//! time = 6.0                # one set every `every` seconds (a tunable parameter or
//! until = 36.0              # an input)
//! set = "plant.R_c"
//! from = 11.76
//! value = 15.288
//! every = 0.01
//!
//! [variants.baseline]       # extra runs beside the main one ("method"), with overrides
//! "controller.transition" = 1
//!
//! [metrics]                 # DESIGN.md §5 startup figures over [0, until]
//! n_ref = 300
//! until = 5.0
//! ```

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use serde::Deserialize;

use super::cosim::{CoSimConfig, TimedSet, Value, VarRef};

/// A TOML scalar.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum ScalarValue {
    /// true/false
    Bool(bool),
    /// an integer
    Int(i64),
    /// a float
    Float(f64),
}

impl ScalarValue {
    /// As f64.
    pub fn as_f64(&self) -> f64 {
        match *self {
            ScalarValue::Bool(b) => f64::from(u8::from(b)),
            ScalarValue::Int(i) => i as f64,
            ScalarValue::Float(x) => x,
        }
    }
}

/// One timed input change, or a ramp of them.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Event {
    /// When [s] (a ramp: when it starts).
    pub time: f64,
    /// `instance.variable`.
    pub set: String,
    /// New value (a ramp: the value at `until`).
    pub value: ScalarValue,
    /// A ramp: when it ends [s].
    #[serde(default)]
    pub until: Option<f64>,
    /// A ramp: the value at `time`.
    #[serde(default)]
    pub from: Option<f64>,
    /// A ramp: the interval between its sets [s].
    #[serde(default)]
    pub every: Option<f64>,
}

impl Event {
    /// The sets this event stands for: itself, or the ramp's sets at `time + k·every`
    /// (k = 0 … n, the last at `until` with `value`), linear from `from` to `value`.
    fn sets(&self) -> Vec<(f64, ScalarValue)> {
        let (Some(until), Some(from), Some(every)) = (self.until, self.from, self.every) else {
            return vec![(self.time, self.value.clone())];
        };
        let n = ((until - self.time) / every).round().max(1.0) as u64;
        let to = self.value.as_f64();
        (0..=n)
            .map(|k| {
                let f = k as f64 / n as f64;
                (self.time + f * (until - self.time), ScalarValue::Float(from + f * (to - from)))
            })
            .collect()
    }
}

fn default_step() -> f64 {
    1e-4
}
fn default_output() -> f64 {
    1e-3
}

/// A scenario file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Short name (output folder name).
    pub name: String,
    /// What the scenario shows.
    #[serde(default)]
    pub description: String,
    /// Start time [s].
    #[serde(default)]
    pub start_time: f64,
    /// Stop time [s].
    pub stop_time: f64,
    /// Communication step [s].
    #[serde(default = "default_step")]
    pub step: f64,
    /// trace.csv row interval [s].
    #[serde(default = "default_output")]
    pub output_interval: f64,
    /// Instance name → FMU file, in stepping order (Gauss–Seidel).
    pub fmus: toml::Table,
    /// Read trace rows after this instance stepped (default: the first instance).
    #[serde(default)]
    pub record_after: Option<String>,
    /// Instance name → parameter/start-value overrides.
    #[serde(default)]
    pub parameters: BTreeMap<String, BTreeMap<String, ScalarValue>>,
    /// Timed input changes.
    #[serde(default)]
    pub events: Vec<Event>,
    /// Extra variants: name → `instance.variable` = value overrides.
    #[serde(default)]
    pub variants: BTreeMap<String, BTreeMap<String, ScalarValue>>,
    /// The startup figures (DESIGN.md §5) to compute, if any.
    #[serde(default)]
    pub metrics: Option<MetricsSpec>,
}

/// Which startup figures a scenario reports.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MetricsSpec {
    /// Speed reference of the startup [rpm].
    pub n_ref: f64,
    /// End of the startup window [s] (default: stop_time); later speed steps are outside it.
    #[serde(default)]
    pub until: Option<f64>,
}

/// A scenario that cannot be used, with where and why.
#[derive(Debug)]
pub struct ScenarioError(pub String);

impl std::fmt::Display for ScenarioError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for ScenarioError {}

fn line_of(text: &str, needle: &str) -> usize {
    text.lines().position(|l| l.contains(needle)).map_or(0, |i| i + 1)
}

impl Scenario {
    /// Parse a scenario; `origin` names the file in messages.
    pub fn parse(text: &str, origin: &str) -> Result<Scenario, ScenarioError> {
        let s: Scenario = toml::from_str(text).map_err(|e| {
            let at = e.span().map(|sp| text[..sp.start.min(text.len())].matches('\n').count() + 1);
            match at {
                Some(line) => ScenarioError(format!("{origin}:{line}: {}", e.message())),
                None => ScenarioError(format!("{origin}: {}", e.message())),
            }
        })?;
        s.check(text, origin)?;
        Ok(s)
    }

    /// Read and parse a scenario file.
    pub fn load(path: &Path) -> Result<Scenario, ScenarioError> {
        let text = std::fs::read_to_string(path).map_err(|e| ScenarioError(format!("{}: {e}", path.display())))?;
        Self::parse(&text, &path.display().to_string())
    }

    fn check(&self, text: &str, origin: &str) -> Result<(), ScenarioError> {
        let err = |key: &str, msg: String| ScenarioError(format!("{origin}:{}: `{key}`: {msg}", line_of(text, key)));
        if !(self.step > 0.0 && self.step.is_finite()) {
            return Err(err("step", format!("{} must be a positive number of seconds", self.step)));
        }
        if self.stop_time.is_nan() || self.stop_time <= self.start_time {
            return Err(err("stop_time", format!("{} must be after start_time ({})", self.stop_time, self.start_time)));
        }
        let ratio = self.output_interval / self.step;
        if ratio.is_nan() || ratio < 1.0 || (ratio - ratio.round()).abs() >= 1e-6 {
            return Err(err(
                "output_interval",
                format!("{} must be a whole multiple (>= 1) of step = {}", self.output_interval, self.step),
            ));
        }
        if self.fmus.is_empty() {
            return Err(err("fmus", "name at least one FMU: instance = \"File.fmu\"".into()));
        }
        for (name, v) in &self.fmus {
            if !v.is_str() {
                return Err(err(name, "the FMU must be given as a file name string, e.g. \"CsiPmsmPlant.fmu\"".into()));
            }
        }
        let known = |inst: &str| self.fmus.contains_key(inst);
        for inst in self.parameters.keys() {
            if !known(inst) {
                return Err(err(&format!("parameters.{inst}"), format!("`{inst}` is not an instance in [fmus]")));
            }
        }
        if let Some(r) = &self.record_after
            && !known(r)
        {
            return Err(err("record_after", format!("`{r}` is not an instance in [fmus]")));
        }
        let check_ref = |key: &str, r: &str| -> Result<(), ScenarioError> {
            match VarRef::parse(r) {
                Some(v) if known(&v.instance) => Ok(()),
                Some(v) => Err(err(key, format!("`{}` is not an instance in [fmus]", v.instance))),
                None => Err(err(key, format!("`{r}` must be written instance.variable"))),
            }
        };
        for e in &self.events {
            check_ref(&e.set, &e.set)?;
            if e.time.is_nan() || e.time < self.start_time || e.time > self.stop_time {
                return Err(err(&e.set, format!("event time {} is outside the run", e.time)));
            }
            match (e.until, e.from, e.every) {
                (None, None, None) => {}
                (Some(until), Some(from), Some(every)) => {
                    if !(until > e.time && until <= self.stop_time) {
                        return Err(err(
                            &e.set,
                            format!("ramp: until = {until} must be after time = {} and within the run", e.time),
                        ));
                    }
                    if !(every > 0.0 && every <= until - e.time) {
                        return Err(err(&e.set, format!("ramp: every = {every} must be > 0 and at most until - time")));
                    }
                    if !from.is_finite() || matches!(e.value, ScalarValue::Bool(_)) {
                        return Err(err(&e.set, "ramp: from and value must be numbers".into()));
                    }
                }
                _ => {
                    return Err(err(
                        &e.set,
                        "a ramp needs all of until, from and every (or none for a single set)".into(),
                    ));
                }
            }
        }
        for (name, sets) in &self.variants {
            if name == "method" {
                return Err(err("variants.method", "`method` is the main run; name the variant differently".into()));
            }
            for k in sets.keys() {
                check_ref(k, k)?;
            }
        }
        Ok(())
    }

    /// The FMU file of each instance, in stepping order, resolved against `fmu_dir`.
    pub fn fmu_files(&self, fmu_dir: &Path) -> Vec<(String, PathBuf)> {
        self.fmus
            .iter()
            .map(|(k, v)| {
                let p = PathBuf::from(v.as_str().unwrap_or_default());
                (k.clone(), if p.is_absolute() { p } else { fmu_dir.join(p) })
            })
            .collect()
    }

    /// The names of the runs: "method" then every variant.
    pub fn run_names(&self) -> Vec<String> {
        std::iter::once("method".to_string()).chain(self.variants.keys().cloned()).collect()
    }

    /// The co-simulation configuration of one run (`variant` = None: the main run).
    pub fn config(
        &self,
        variant: Option<&str>,
        record: Vec<VarRef>,
        connections: Vec<(VarRef, VarRef)>,
    ) -> CoSimConfig {
        let mut start_values = Vec::new();
        for (inst, sets) in &self.parameters {
            for (var, v) in sets {
                start_values.push((VarRef { instance: inst.clone(), variable: var.clone() }, to_value(v)));
            }
        }
        if let Some(sets) = variant.and_then(|v| self.variants.get(v)) {
            for (k, v) in sets {
                let r = VarRef::parse(k).expect("checked");
                start_values.retain(|(x, _)| *x != r);
                start_values.push((r, to_value(v)));
            }
        }
        CoSimConfig {
            start_time: self.start_time,
            stop_time: self.stop_time,
            step: self.step,
            output_interval: self.step,
            start_values,
            connections,
            events: self
                .events
                .iter()
                .flat_map(|e| {
                    let target = VarRef::parse(&e.set).expect("checked");
                    e.sets().into_iter().map(move |(time, v)| TimedSet {
                        time,
                        target: target.clone(),
                        value: to_value(&v),
                    })
                })
                .collect(),
            record,
            record_after: self.record_after.clone().or_else(|| self.fmus.keys().next().cloned()),
            debug_log: false,
        }
    }
}

fn to_value(v: &ScalarValue) -> Value {
    match *v {
        ScalarValue::Bool(b) => Value::Boolean(b),
        ScalarValue::Int(i) => Value::Integer(i as i32),
        ScalarValue::Float(x) => Value::Real(x),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const OK: &str = r#"
name = "t"
stop_time = 1.0
[fmus]
controller = "CsiFocController.fmu"
plant = "CsiPmsmPlant.fmu"
[parameters.plant]
k_pump = 0.0165
[[events]]
time = 0.5
set = "controller.speed_ref"
value = 600
[variants.baseline]
"controller.transition" = 1
"#;

    #[test]
    fn a_valid_scenario_keeps_instance_order_and_variants() {
        let s = Scenario::parse(OK, "t.toml").unwrap();
        let names: Vec<_> = s.fmu_files(Path::new("/x")).into_iter().map(|(n, _)| n).collect();
        assert_eq!(names, ["controller", "plant"]);
        assert_eq!(s.run_names(), ["method", "baseline"]);
        let c = s.config(Some("baseline"), vec![], vec![]);
        assert_eq!(c.record_after.as_deref(), Some("controller"));
        assert!(c.start_values.iter().any(|(r, v)| r.variable == "transition" && *v == Value::Integer(1)));
    }

    #[test]
    fn an_unknown_key_fails_with_its_line_and_name() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\nstop_tme = 2.0");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().0;
        assert!(e.starts_with("t.toml:4:"), "{e}");
        assert!(e.contains("stop_tme"), "{e}");
    }

    #[test]
    fn a_wrong_type_fails_with_its_line() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = \"long\"");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().0;
        assert!(e.starts_with("t.toml:3:"), "{e}");
    }

    #[test]
    fn an_event_on_an_unknown_instance_fails_naming_the_key() {
        let bad = OK.replace("set = \"controller.speed_ref\"", "set = \"ctrl.speed_ref\"");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().0;
        assert!(e.contains("t.toml:11:") && e.contains("ctrl"), "{e}");
    }

    #[test]
    fn a_ramp_event_expands_into_linear_sets_every_interval_and_ends_at_its_value() {
        let ramp = OK.replace(
            "time = 0.5\nset = \"controller.speed_ref\"\nvalue = 600",
            "time = 0.5\nuntil = 0.9\nset = \"plant.R_c\"\nfrom = 10.0\nvalue = 14.0\nevery = 0.1",
        );
        let s = Scenario::parse(&ramp, "t.toml").unwrap();
        let sets: Vec<(f64, Value)> =
            s.config(None, vec![], vec![]).events.into_iter().map(|e| (e.time, e.value)).collect();
        assert_eq!(sets.len(), 5, "{sets:?}");
        for (k, (t, v)) in sets.iter().enumerate() {
            assert!((t - (0.5 + 0.1 * k as f64)).abs() < 1e-12, "{sets:?}");
            assert_eq!(*v, Value::Real(10.0 + k as f64));
        }
    }

    #[test]
    fn a_ramp_without_all_of_until_from_and_every_is_refused_naming_the_key() {
        let half = OK.replace("value = 600", "value = 600\nuntil = 0.9");
        let e = Scenario::parse(&half, "t.toml").unwrap_err().0;
        assert!(e.contains("until, from and every") && e.contains("speed_ref"), "{e}");
    }

    #[test]
    fn an_output_interval_not_a_multiple_of_the_step_is_refused() {
        let bad = OK.replace("stop_time = 1.0", "stop_time = 1.0\noutput_interval = 1.5e-4");
        let e = Scenario::parse(&bad, "t.toml").unwrap_err().0;
        assert!(e.contains("output_interval") && e.contains(":4:"), "{e}");
    }
}
