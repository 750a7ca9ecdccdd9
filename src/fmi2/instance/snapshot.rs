//! What an FMU state holds ([`Snapshot`]), fmi2GetFMUstate/fmi2SetFMUstate on the
//! instance's side, the serialized form's checks (everything a decoded state must satisfy
//! before it may replace anything).
//!
//! Owns: [`Snapshot`], `check_snapshot`. Must not touch: the state handles and their owners
//! (`abi/states.rs`), the byte format (`state.rs`).

use serde::{Deserialize, Serialize};

use super::values::{check_range, fits_type};
use super::{Call, Instance, Phase, Status};
use crate::model::{Model, StepLog};
use crate::state;
use crate::text::num;
use crate::vars::Values;

/// The part of an instance that `fmi2GetFMUstate` saves and `fmi2SetFMUstate` restores.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(bound = "")]
pub struct Snapshot<M: Model> {
    pub(super) phase: Phase,
    pub(super) values: Values,
    pub(super) model: Option<M>,
    pub(super) time: f64,
    pub(super) start_time: f64,
    pub(super) stop_time: Option<f64>,
}

impl<M: Model> Instance<M> {
    // ---------------------------------------------------------------- FMU state

    /// `fmi2GetFMUstate`: a copy of everything that determines the continuation.
    pub fn get_state(&mut self) -> Result<Snapshot<M>, Status> {
        self.trace(|| "fmi2GetFMUstate()".into());
        self.enter(Call::State, "fmi2GetFMUstate")?;
        Ok(self.core.clone())
    }

    /// `fmi2SetFMUstate`.
    pub fn set_state(&mut self, snapshot: &Snapshot<M>) -> Status {
        self.trace(|| "fmi2SetFMUstate()".into());
        Self::finish((|| {
            self.enter(Call::State, "fmi2SetFMUstate")?;
            self.core = snapshot.clone();
            self.outputs_current = false;
            Ok(Status::Ok)
        })())
    }

    /// Log the start of a state call that needs no further checks (free, size).
    pub fn state_call(&mut self, function: &str) -> Status {
        self.trace(|| format!("{function}()"));
        Self::finish(self.enter(Call::State, function).map(|_| Status::Ok))
    }

    /// `fmi2SerializeFMUstate` (the bytes; the ABI copies them out).
    pub fn serialize(&self, snapshot: &Snapshot<M>) -> Result<Vec<u8>, Status> {
        state::encode(&self.guid, snapshot).or_else(|why| self.fail(&format!("fmi2SerializeFMUstate: {why}")))
    }

    /// `fmi2DeSerializeFMUstate`: refuses bytes that are corrupt, truncated, of another
    /// format version or of another FMU.
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot<M>, Status> {
        self.trace(|| format!("fmi2DeSerializeFMUstate(size={})", bytes.len()));
        self.enter(Call::State, "fmi2DeSerializeFMUstate")?;
        let snapshot: Snapshot<M> =
            state::decode(&self.guid, bytes).or_else(|why| self.fail(&format!("fmi2DeSerializeFMUstate: {why}")))?;
        if let Err(why) = check_snapshot(&snapshot) {
            return self.fail(&format!(
                "fmi2DeSerializeFMUstate: the serialized state is inconsistent ({why}); it is corrupt or was \
                 edited, and was refused (nothing was replaced)"
            ));
        }
        Ok(snapshot)
    }
}

/// Check a decoded snapshot as strictly as the calls that make one: the FSM state with or
/// without a model, the times, every value against its table entry (parameters and
/// inputs finite and in range, as `fmi2Set*` enforces; computed values finite except after
/// a failed computation), the parameters through [`Model::initialize`] and the model
/// through [`Model::validate`].
fn check_snapshot<M: Model>(s: &Snapshot<M>) -> Result<(), String> {
    let table = M::variables();
    if s.values.len() != table.len() {
        return Err(format!("it holds {} values but this FMU has {} variables", s.values.len(), table.len()));
    }
    let has_model = matches!(s.phase, Phase::StepComplete | Phase::Terminated);
    let no_model = matches!(s.phase, Phase::Instantiated | Phase::InitializationMode);
    if (has_model && s.model.is_none()) || (no_model && s.model.is_some()) {
        return Err(format!("state {} {} a model", s.phase.name(), if s.model.is_some() { "with" } else { "without" }));
    }
    if !(s.start_time.is_finite() && s.time.is_finite() && s.time >= s.start_time) {
        return Err(format!("time {} before the start time {} or not finite", num(s.time), num(s.start_time)));
    }
    if let Some(stop) = s.stop_time
        && !(stop.is_finite() && stop >= s.start_time)
    {
        return Err(format!("stop time {} before the start time {}", num(stop), num(s.start_time)));
    }
    for (i, decl) in table.iter().enumerate() {
        let v = s.values.get(i);
        if decl.is_settable() {
            if !v.is_finite() {
                return Err(format!("`{}` = {} is not a finite number", decl.name, num(v)));
            }
            check_range(decl, v)?;
        } else if s.phase != Phase::Error && !v.is_finite() {
            return Err(format!("`{}` = {} is not a finite number", decl.name, num(v)));
        }
        if v.is_finite() && !fits_type(decl, v) {
            return Err(format!("`{}` = {} is not a {} value", decl.name, num(v), decl.ty.name()));
        }
    }
    if let Some(model) = &s.model
        && s.phase != Phase::Error
    {
        M::initialize(&s.values, s.start_time, &mut StepLog::default())?;
        model.validate(&s.values)?;
    }
    Ok(())
}
