//! The phases of the FMI 2.0 Co-Simulation state machine this FMU implements and the
//! state table (FMI 2.0.4 §4.2.4 "State Machine of Calling Sequence from Master to Slave"):
//! which function may be called in which phase. docs/robustness.md states the rule.
//!
//! The rule, in short: a call is accepted exactly in the phases where the standard's table
//! allows it. A call that succeeds makes the standard's transition. A call the FMU refuses
//! before it changes anything (illegal sequence, bad argument, refused value, a state of
//! another instance) returns fmi2Error and changes nothing, phase included. A failed
//! computation (initialization, a step, a caught panic) returns fmi2Error and enters
//! [`Phase::Error`]. fmi2Discard of fmi2DoStep (the work bound) computes nothing and
//! stays in [`Phase::StepComplete`]: the standard's stepFailed allows a subset of
//! stepComplete's calls (checked below), so the FMU has no separate stepFailed phase; no
//! asynchronous steps, so no stepInProgress or stepCanceled either.
//!
//! Owns: [`Phase`], [`Call`] and the masks. Must not touch: the instance (`mod.rs` applies
//! the check).

use serde::{Deserialize, Serialize};

/// The phases of an instance (the standard's Co-Simulation states that these FMUs enter).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After fmi2Instantiate / fmi2Reset.
    Instantiated,
    /// Between fmi2EnterInitializationMode and fmi2ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi2DoStep (also after a step discarded by the work bound).
    StepComplete,
    /// After fmi2Terminate.
    Terminated,
    /// After a failed computation (fmi2Error of initialization or a step, a panic).
    Error,
}

impl Phase {
    pub(super) fn bit(self) -> u8 {
        1 << (self as u8)
    }

    /// The phase's name, as in log lines.
    pub fn name(self) -> &'static str {
        match self {
            Phase::Instantiated => "Instantiated",
            Phase::InitializationMode => "InitializationMode",
            Phase::StepComplete => "StepComplete",
            Phase::Terminated => "Terminated",
            Phase::Error => "Error",
        }
    }
}

const INSTANTIATED: u8 = 1 << 0;
const INIT: u8 = 1 << 1;
const STEP_COMPLETE: u8 = 1 << 2;
const TERMINATED: u8 = 1 << 3;
const ERROR: u8 = 1 << 4;
const ANY: u8 = INSTANTIATED | INIT | STEP_COMPLETE | TERMINATED | ERROR;

/// Every instance function, with the states it may be called in (FMI 2.0 §4.2.4).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// fmi2SetDebugLogging
    SetDebugLogging,
    /// fmi2SetupExperiment
    SetupExperiment,
    /// fmi2EnterInitializationMode
    EnterInitializationMode,
    /// fmi2ExitInitializationMode
    ExitInitializationMode,
    /// fmi2Terminate
    Terminate,
    /// fmi2Reset
    Reset,
    /// fmi2Get{Real,Integer,Boolean,String}
    Get,
    /// fmi2SetReal
    SetReal,
    /// fmi2Set{Integer,Boolean,String}
    SetOther,
    /// fmi2{Get,Set,Free}FMUstate, fmi2Serialize..., fmi2DeSerializeFMUstate
    State,
    /// fmi2GetDirectionalDerivative
    DirectionalDerivative,
    /// fmi2SetRealInputDerivatives
    SetInputDerivatives,
    /// fmi2GetRealOutputDerivatives
    GetOutputDerivatives,
    /// fmi2DoStep
    DoStep,
    /// fmi2CancelStep
    CancelStep,
    /// fmi2Get*Status
    GetStatus,
}

impl Call {
    pub(super) fn allowed(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::Reset | Call::State => ANY,
            Call::SetupExperiment | Call::EnterInitializationMode => INSTANTIATED,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => STEP_COMPLETE,
            Call::Get | Call::DirectionalDerivative => INIT | STEP_COMPLETE | TERMINATED | ERROR,
            Call::SetReal | Call::SetOther | Call::SetInputDerivatives => INSTANTIATED | INIT | STEP_COMPLETE,
            Call::GetOutputDerivatives => STEP_COMPLETE | TERMINATED | ERROR,
            Call::DoStep => STEP_COMPLETE,
            Call::CancelStep => 0,
            Call::GetStatus => STEP_COMPLETE | TERMINATED,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_follow_the_fmi2_cosimulation_state_machine() {
        assert_eq!(Call::DoStep.allowed(), STEP_COMPLETE);
        assert_eq!(Call::ExitInitializationMode.allowed(), INIT);
        assert_eq!(Call::Get.allowed() & INSTANTIATED, 0);
        assert_ne!(Call::SetReal.allowed() & INSTANTIATED, 0);
        assert_eq!(Call::SetReal.allowed() & TERMINATED, 0);
        assert_eq!(Call::Terminate.allowed() & INIT, 0);
    }
}
