//! The life-cycle calls (fmi3SetDebugLogging, fmi3EnterInitializationMode /
//! fmi3ExitInitializationMode, fmi3Terminate, fmi3Reset, fmi3FreeInstance), fmi3DoStep with
//! its outputs and the work bound, and the functions of capabilities these FMUs do not offer.
//!
//! Owns: the phase transitions of these calls and the step's checks. Must not touch: values
//! (`values.rs`), FMU states (`snapshot.rs`).

use super::{Call, Instance, Phase, Res, Snapshot, Status};
use crate::boolean_text;
use csifoc_fmi_model::text::{self, num};
use csifoc_fmi_model::{LogCategory, MAX_STEP_COST, Model, StepLog};

/// What fmi3DoStep reports besides its status.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct StepOutcome {
    /// `eventHandlingNeeded` (always false: no Event Mode).
    pub event_handling_needed: bool,
    /// `terminateSimulation` (always false: these models never ask to stop).
    pub terminate_simulation: bool,
    /// `earlyReturn` (always false: these FMUs never return early).
    pub early_return: bool,
    /// `lastSuccessfulTime`: the end of the step when it was computed, else the time the
    /// instance is at (unchanged).
    pub last_successful_time: f64,
}

/// How far `currentCommunicationPoint` may be from the end of the last step (`now`): the
/// rounding of a master's clock (1e-9 relative, at least 1e-9 s), never half a step or more
/// (the 2.0 layer's rule).
pub fn communication_point_tolerance(now: f64, h: f64) -> f64 {
    (1e-9 * now.abs().max(1.0)).min(0.5 * h)
}

impl<M: Model> Instance<M> {
    /// `fmi3SetDebugLogging` (no categories: all of them).
    pub fn set_debug_logging(&mut self, logging_on: bool, categories: &[&str]) -> Status {
        self.trace(|| {
            format!(
                "fmi3SetDebugLogging(loggingOn={}, nCategories={}, categories={})",
                boolean_text(logging_on),
                categories.len(),
                text::strings(categories)
            )
        });
        Self::finish((|| {
            self.enter(Call::SetDebugLogging, "fmi3SetDebugLogging")?;
            let mut selected = Vec::with_capacity(categories.len());
            for name in categories {
                match LogCategory::ALL.iter().find(|c| c.name() == *name) {
                    Some(c) => selected.push(*c),
                    None => {
                        let known: Vec<&str> = LogCategory::ALL.iter().map(|c| c.name()).collect();
                        return self.fail(&format!(
                            "fmi3SetDebugLogging: unknown log category \"{name}\"; this FMU declares {}",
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

    /// `fmi3EnterInitializationMode` (it carries 2.0's fmi2SetupExperiment arguments).
    pub fn enter_initialization_mode(
        &mut self,
        tolerance: Option<f64>,
        start_time: f64,
        stop_time: Option<f64>,
    ) -> Status {
        self.trace(|| {
            let tol = match tolerance {
                Some(t) => format!("toleranceDefined=fmi3True, tolerance={}", num(t)),
                None => "toleranceDefined=fmi3False".into(),
            };
            let stop = match stop_time {
                Some(t) => format!("stopTimeDefined=fmi3True, stopTime={}", num(t)),
                None => "stopTimeDefined=fmi3False".into(),
            };
            format!("fmi3EnterInitializationMode({tol}, startTime={}, {stop})", num(start_time))
        });
        Self::finish((|| {
            self.enter(Call::EnterInitializationMode, "fmi3EnterInitializationMode")?;
            if !start_time.is_finite() {
                return self.fail(&format!(
                    "fmi3EnterInitializationMode: startTime = {} is not a finite number",
                    num(start_time)
                ));
            }
            if let Some(stop) = stop_time
                && !(stop.is_finite() && stop >= start_time)
            {
                return self.fail(&format!(
                    "fmi3EnterInitializationMode: stopTime = {} must be finite and not before startTime = {}",
                    num(stop),
                    num(start_time)
                ));
            }
            self.core.start_time = start_time;
            self.core.time = start_time;
            self.core.stop_time = stop_time;
            self.core.phase = Phase::InitializationMode;
            self.outputs_current = false;
            Ok(Status::Ok)
        })())
    }

    /// `fmi3ExitInitializationMode`: the model is built; Step Mode (no Event Mode).
    pub fn exit_initialization_mode(&mut self) -> Status {
        self.trace(|| "fmi3ExitInitializationMode()".into());
        Self::finish((|| {
            self.enter(Call::ExitInitializationMode, "fmi3ExitInitializationMode")?;
            match self.build_model("fmi3ExitInitializationMode") {
                Ok((model, log)) => {
                    model.write_outputs(&mut self.core.values);
                    self.core.model = Some(model);
                    self.core.time = self.core.start_time;
                    self.core.phase = Phase::StepMode;
                    Ok(self.flush(log))
                }
                Err(s) => {
                    self.core.phase = Phase::Error;
                    Err(s)
                }
            }
        })())
    }

    /// `fmi3Terminate`.
    pub fn terminate(&mut self) -> Status {
        self.trace(|| "fmi3Terminate()".into());
        Self::finish((|| {
            self.enter(Call::Terminate, "fmi3Terminate")?;
            self.core.phase = Phase::Terminated;
            Ok(Status::Ok)
        })())
    }

    /// `fmi3Reset`: back to the state right after instantiation, start values restored.
    pub fn reset(&mut self) -> Status {
        self.trace(|| "fmi3Reset()".into());
        Self::finish((|| {
            self.enter(Call::Reset, "fmi3Reset")?;
            self.core = Snapshot::fresh();
            self.outputs_current = false;
            Ok(Status::Ok)
        })())
    }

    /// Log the `fmi3FreeInstance` call (the C ABI frees the memory).
    pub fn free(&self) {
        self.trace(|| "fmi3FreeInstance()".into());
    }

    /// A function of a capability these FMUs do not offer: fmi3Error with a log line saying
    /// which declaration rules it out; nothing changes.
    pub fn unsupported(&mut self, function: &str, why: &str) -> Status {
        self.trace(|| format!("{function}(...)"));
        self.error(&format!("{function}: not supported by {}: {why}", M::info().model_identifier));
        Status::Error
    }

    /// `fmi3DoStep`: the status and, unless the call was refused before anything was
    /// looked at, its outputs.
    pub fn do_step(&mut self, t: f64, h: f64, no_set_prior: bool) -> (Status, StepOutcome) {
        self.trace(|| {
            format!(
                "fmi3DoStep(currentCommunicationPoint={}, communicationStepSize={}, \
                 noSetFMUStatePriorToCurrentPoint={})",
                num(t),
                num(h),
                boolean_text(no_set_prior)
            )
        });
        let status = Self::finish(self.step(t, h));
        let outcome = StepOutcome {
            event_handling_needed: false,
            terminate_simulation: false,
            early_return: false,
            last_successful_time: self.core.time,
        };
        (status, outcome)
    }

    fn step(&mut self, t: f64, h: f64) -> Res<Status> {
        self.enter(Call::DoStep, "fmi3DoStep")?;
        if !(h.is_finite() && h > 0.0) {
            return self.fail(&format!("fmi3DoStep: communicationStepSize = {} must be a positive number", num(h)));
        }
        let now = self.core.time;
        if !t.is_finite() || (t - now).abs() > communication_point_tolerance(now, h) {
            return self.fail(&format!(
                "fmi3DoStep: currentCommunicationPoint = {} does not continue from the last communication point {} \
                 (steps must be contiguous; use fmi3SetFMUState to go back)",
                num(t),
                num(now)
            ));
        }
        if let Some(stop) = self.core.stop_time
            && t + h > stop + 1e-9 * stop.abs().max(1.0)
        {
            return self.fail(&format!(
                "fmi3DoStep: the step to {} goes beyond stopTime = {} given in fmi3EnterInitializationMode",
                num(t + h),
                num(stop)
            ));
        }
        let Some(model) = self.core.model.as_ref() else {
            return self.fail("fmi3DoStep: internal error: no model in Step Mode");
        };
        // the work bound (DoStep may not run for ever): refused before anything changes
        let cost = model.step_cost(h, &self.core.values);
        if cost.is_nan() || cost > MAX_STEP_COST {
            let retry = if cost.is_finite() && cost > 0.0 {
                let most = h * MAX_STEP_COST / cost;
                let unit = 10f64.powi(most.log10().floor() as i32 - 2);
                format!(" (at most about {} s here)", num((most / unit).floor() * unit))
            } else {
                String::new()
            };
            self.log(
                LogCategory::Warning,
                Status::Discard,
                &format!(
                    "fmi3DoStep: communicationStepSize = {} s would take {} internal steps of {}, more than the bound \
                     of {} per fmi3DoStep call; nothing was computed and the instance is unchanged at t = {} \
                     (lastSuccessfulTime): retry with a smaller communicationStepSize{retry}",
                    num(h),
                    num(cost),
                    M::info().model_identifier,
                    num(MAX_STEP_COST),
                    num(now)
                ),
            );
            return Ok(Status::Discard);
        }
        let mut log = StepLog::default();
        let Some(model) = self.core.model.as_mut() else {
            return self.fail("fmi3DoStep: internal error: no model in Step Mode");
        };
        match model.do_step(t, h, &self.core.values, &mut log) {
            Ok(()) => {
                model.write_outputs(&mut self.core.values);
                self.core.time = t + h;
                Ok(self.flush(log))
            }
            Err(why) => {
                self.flush(log);
                self.core.phase = Phase::Error;
                self.fail(&format!("fmi3DoStep at t = {}: {why}", num(t)))
            }
        }
    }
}
