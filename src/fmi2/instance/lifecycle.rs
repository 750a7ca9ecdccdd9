//! The life-cycle calls: fmi2SetDebugLogging, fmi2SetupExperiment, fmi2Enter/
//! ExitInitializationMode, fmi2Terminate, fmi2Reset, fmi2FreeInstance, and the functions of
//! capabilities not offered.
//!
//! Owns: the phase transitions of these calls. Must not touch: values (`values.rs`), the
//! step (`step.rs`), FMU states (`snapshot.rs`).

use super::{Call, Instance, Phase, Res, Snapshot, Status};
use crate::model::{LogCategory, Model, StepLog};
use crate::text::{self, num};
use crate::vars::Values;

impl<M: Model> Instance<M> {
    // ---------------------------------------------------------------- life cycle

    /// `fmi2SetDebugLogging`.
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Status {
        self.trace(|| {
            format!(
                "fmi2SetDebugLogging(loggingOn={}, nCategories={}, categories={})",
                text::boolean(logging_on),
                categories.len(),
                text::strings(categories)
            )
        });
        Self::finish((|| {
            self.enter(Call::SetDebugLogging, "fmi2SetDebugLogging")?;
            let mut selected = Vec::with_capacity(categories.len());
            for name in categories {
                match LogCategory::ALL.iter().find(|c| c.name() == *name) {
                    Some(c) => selected.push(*c),
                    None => {
                        let known: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
                        return self.fail(&format!(
                            "fmi2SetDebugLogging: unknown log category \"{name}\"; this FMU declares {}",
                            text::strings(&known)
                        ));
                    }
                }
            }
            if selected.is_empty() {
                selected.extend(LogCategory::ALL);
            }
            for c in selected {
                self.categories[c.index()] = logging_on;
            }
            Ok(Status::Ok)
        })())
    }

    /// `fmi2SetupExperiment`.
    pub fn setup_experiment(&mut self, tolerance: Option<f64>, start_time: f64, stop_time: Option<f64>) -> Status {
        self.trace(|| {
            let tol = match tolerance {
                Some(t) => format!("toleranceDefined=fmi2True, tolerance={}", num(t)),
                None => "toleranceDefined=fmi2False".into(),
            };
            let stop = match stop_time {
                Some(t) => format!("stopTimeDefined=fmi2True, stopTime={}", num(t)),
                None => "stopTimeDefined=fmi2False".into(),
            };
            format!("fmi2SetupExperiment({tol}, startTime={}, {stop})", num(start_time))
        });
        Self::finish((|| {
            self.enter(Call::SetupExperiment, "fmi2SetupExperiment")?;
            if !start_time.is_finite() {
                return self
                    .fail(&format!("fmi2SetupExperiment: startTime = {} is not a finite number", num(start_time)));
            }
            if let Some(stop) = stop_time
                && !(stop.is_finite() && stop >= start_time)
            {
                return self.fail(&format!(
                    "fmi2SetupExperiment: stopTime = {} must be finite and not before startTime = {}",
                    num(stop),
                    num(start_time)
                ));
            }
            self.core.start_time = start_time;
            self.core.time = start_time;
            self.core.stop_time = stop_time;
            Ok(Status::Ok)
        })())
    }

    /// `fmi2EnterInitializationMode`.
    pub fn enter_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2EnterInitializationMode()".into());
        Self::finish((|| {
            self.enter(Call::EnterInitializationMode, "fmi2EnterInitializationMode")?;
            self.core.phase = Phase::InitializationMode;
            self.outputs_current = false;
            Ok(Status::Ok)
        })())
    }

    /// Build the model from the current values (initial outputs).
    pub(super) fn build_model(&self, function: &str) -> Res<(M, StepLog)> {
        let mut log = StepLog::default();
        match M::initialize(&self.core.values, self.core.start_time, &mut log) {
            Ok(model) => Ok((model, log)),
            Err(why) => self.fail(&format!("{function}: {why}")),
        }
    }

    /// `fmi2ExitInitializationMode`.
    pub fn exit_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi2ExitInitializationMode()".into());
        Self::finish((|| {
            self.enter(Call::ExitInitializationMode, "fmi2ExitInitializationMode")?;
            match self.build_model("fmi2ExitInitializationMode") {
                Ok((model, log)) => {
                    model.write_outputs(&mut self.core.values);
                    self.core.model = Some(model);
                    self.core.time = self.core.start_time;
                    self.core.phase = Phase::StepComplete;
                    Ok(self.flush(log))
                }
                Err(s) => {
                    self.core.phase = Phase::Error;
                    Err(s)
                }
            }
        })())
    }

    /// `fmi2Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.trace(|| "fmi2Terminate()".into());
        Self::finish((|| {
            self.enter(Call::Terminate, "fmi2Terminate")?;
            self.core.phase = Phase::Terminated;
            Ok(Status::Ok)
        })())
    }

    /// `fmi2Reset`: back to the state right after fmi2Instantiate, start values restored.
    pub fn reset(&mut self) -> Status {
        self.trace(|| "fmi2Reset()".into());
        Self::finish((|| {
            self.enter(Call::Reset, "fmi2Reset")?;
            self.core = Snapshot {
                phase: Phase::Instantiated,
                values: Values::from_table(M::variables()),
                model: None,
                time: 0.0,
                start_time: 0.0,
                stop_time: None,
            };
            self.outputs_current = false;
            Ok(Status::Ok)
        })())
    }

    /// Log the `fmi2FreeInstance` call (the C ABI frees the memory).
    pub fn free(&self) {
        self.trace(|| "fmi2FreeInstance()".into());
    }

    /// Functions of capabilities this FMU declares as not offered.
    pub fn unsupported(&mut self, call: Call, function: &str, why: &str) -> Status {
        self.trace(|| format!("{function}(...)"));
        Self::finish((|| {
            self.enter(call, function)?;
            self.fail(&format!("{function}: not supported: {why}"))
        })())
    }
}
