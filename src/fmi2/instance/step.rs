//! fmi2DoStep (its argument checks and the work bound) and the fmi2Get*Status functions.
//!
//! Owns: the step's checks and the communication-point tolerance. Must not touch: values
//! other than through the model, FMU states.

use super::{Call, Instance, Phase, Status};
use crate::model::{LogCategory, MAX_STEP_COST, Model, StepLog};
use crate::text::{self, num};

impl<M: Model> Instance<M> {
    // ---------------------------------------------------------------- stepping

    /// `fmi2DoStep`.
    pub fn do_step(&mut self, t: f64, h: f64, no_set_prior: bool) -> Status {
        self.trace(|| {
            format!(
                "fmi2DoStep(currentCommunicationPoint={}, communicationStepSize={}, \
                 noSetFMUStatePriorToCurrentPoint={})",
                num(t),
                num(h),
                text::boolean(no_set_prior)
            )
        });
        Self::finish((|| {
            self.enter(Call::DoStep, "fmi2DoStep")?;
            if !(h.is_finite() && h > 0.0) {
                return self.fail(&format!("fmi2DoStep: communicationStepSize = {} must be a positive number", num(h)));
            }
            let now = self.core.time;
            if !t.is_finite() || (t - now).abs() > communication_point_tolerance(now, h) {
                return self.fail(&format!(
                    "fmi2DoStep: currentCommunicationPoint = {} does not continue from the last communication \
                     point {} (steps must be contiguous; use fmi2SetFMUstate to go back)",
                    num(t),
                    num(now)
                ));
            }
            if let Some(stop) = self.core.stop_time
                && t + h > stop + 1e-9 * stop.abs().max(1.0)
            {
                return self.fail(&format!(
                    "fmi2DoStep: the step to {} goes beyond stopTime = {} given in fmi2SetupExperiment",
                    num(t + h),
                    num(stop)
                ));
            }
            let Some(model) = self.core.model.as_ref() else {
                return self.fail("fmi2DoStep: internal error: no model in state StepComplete");
            };
            // The work bound (DoStep may not run for ever): refused before anything changes.
            let cost = model.step_cost(h, &self.core.values);
            if cost.is_nan() || cost > MAX_STEP_COST {
                let retry = if cost.is_finite() && cost > 0.0 {
                    // three significant digits, rounded down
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
                        "fmi2DoStep: communicationStepSize = {} s would take {} internal steps of {}, more than the \
                         bound of {} per fmi2DoStep call; nothing was computed and the instance is unchanged at t = {}: \
                         retry with a smaller communicationStepSize{retry}",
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
                return self.fail("fmi2DoStep: internal error: no model in state StepComplete");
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
                    self.fail(&format!("fmi2DoStep at t = {}: {why}", num(t)))
                }
            }
        })())
    }

    /// `fmi2GetRealStatus(fmi2LastSuccessfulTime)`.
    pub fn last_successful_time(&mut self) -> Result<f64, Status> {
        self.trace(|| "fmi2GetRealStatus(fmi2LastSuccessfulTime)".into());
        self.enter(Call::GetStatus, "fmi2GetRealStatus")?;
        Ok(self.core.time)
    }

    /// `fmi2GetBooleanStatus(fmi2Terminated)`: these models never ask to terminate.
    pub fn terminated_status(&mut self) -> Result<bool, Status> {
        self.trace(|| "fmi2GetBooleanStatus(fmi2Terminated)".into());
        self.enter(Call::GetStatus, "fmi2GetBooleanStatus")?;
        Ok(false)
    }

    /// Status kinds that are not defined for a function (fmi2Discard, per the standard).
    pub fn status_not_available(&mut self, function: &str, kind: i32) -> Status {
        self.trace(|| format!("{function}(kind={kind})"));
        Self::finish((|| {
            self.enter(Call::GetStatus, function)?;
            self.log(
                LogCategory::Warning,
                Status::Discard,
                &format!("{function}: status kind {kind} is not available (no asynchronous steps in this FMU)"),
            );
            Ok(Status::Discard)
        })())
    }
}

/// How far `currentCommunicationPoint` may be from the end of the last step (`now`): the
/// rounding of a master's clock (1e-9 relative, at least 1e-9 s), but never half a step or
/// more, so a step can neither skip time nor start before the last one ended.
pub fn communication_point_tolerance(now: f64, h: f64) -> f64 {
    (1e-9 * now.abs().max(1.0)).min(0.5 * h)
}
