//! The phases of the FMI 3.0 Co-Simulation state machine this FMU implements and the state
//! table (FMI 3.0 §4.2 "Co-Simulation", state machine of the calling sequence): which
//! function may be called in which phase. docs/fmi3.md states the rule.
//!
//! The rule is the 2.0 layer's: a call is accepted exactly in the phases where the standard
//! allows it; a call the FMU refuses before it changes anything returns fmi3Error and changes
//! nothing, phase included; a failed computation (initialization, a step, a caught panic)
//! returns fmi3Error and enters [`Phase::Error`]; fmi3Discard of fmi3DoStep (the work bound)
//! computes nothing and stays in [`Phase::StepMode`]. These FMUs declare
//! `hasEventMode = false`, so exitInitializationMode goes straight to Step Mode and there is
//! no Event Mode, Configuration Mode or Intermediate Update Mode.
//!
//! Owns: [`Phase`], [`Call`] and the masks. Must not touch: the instance (`mod.rs` applies
//! the check).

use serde::{Deserialize, Serialize};

/// The phases of an instance (the standard's Co-Simulation states that these FMUs enter).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum Phase {
    /// After fmi3InstantiateCoSimulation / fmi3Reset.
    Instantiated,
    /// Between fmi3EnterInitializationMode and fmi3ExitInitializationMode.
    InitializationMode,
    /// Ready for fmi3DoStep (also after a step discarded by the work bound).
    StepMode,
    /// After fmi3Terminate.
    Terminated,
    /// After a failed computation (fmi3Error of initialization or a step, a panic).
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
            Phase::InitializationMode => "Initialization Mode",
            Phase::StepMode => "Step Mode",
            Phase::Terminated => "Terminated",
            Phase::Error => "Error",
        }
    }
}

const INSTANTIATED: u8 = 1 << 0;
const INIT: u8 = 1 << 1;
const STEP: u8 = 1 << 2;
const TERMINATED: u8 = 1 << 3;
const ERROR: u8 = 1 << 4;
const ANY: u8 = INSTANTIATED | INIT | STEP | TERMINATED | ERROR;

/// Every instance function this FMU implements, with the states it may be called in.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Call {
    /// fmi3SetDebugLogging
    SetDebugLogging,
    /// fmi3EnterInitializationMode
    EnterInitializationMode,
    /// fmi3ExitInitializationMode
    ExitInitializationMode,
    /// fmi3Terminate
    Terminate,
    /// fmi3Reset
    Reset,
    /// fmi3Get{Float64,Int32,Boolean,...}
    Get,
    /// fmi3Set{Float64,Int32,Boolean,...}
    Set,
    /// fmi3{Get,Set,Free}FMUState, fmi3SerializeFMUState..., fmi3DeserializeFMUState
    State,
    /// fmi3DoStep
    DoStep,
}

impl Call {
    pub(super) fn allowed(self) -> u8 {
        match self {
            Call::SetDebugLogging | Call::Reset | Call::State => ANY,
            Call::EnterInitializationMode => INSTANTIATED,
            Call::ExitInitializationMode => INIT,
            Call::Terminate => STEP,
            Call::Get => INIT | STEP | TERMINATED | ERROR,
            Call::Set => INSTANTIATED | INIT | STEP,
            Call::DoStep => STEP,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn masks_follow_the_fmi3_cosimulation_state_machine() {
        assert_eq!(Call::DoStep.allowed(), STEP);
        assert_eq!(Call::ExitInitializationMode.allowed(), INIT);
        assert_eq!(Call::EnterInitializationMode.allowed(), INSTANTIATED);
        assert_eq!(Call::Get.allowed() & INSTANTIATED, 0);
        assert_ne!(Call::Set.allowed() & INSTANTIATED, 0);
        assert_eq!(Call::Set.allowed() & TERMINATED, 0);
        assert_eq!(Call::Terminate.allowed() & INIT, 0);
        assert_eq!(Call::State.allowed(), ANY);
    }
}
