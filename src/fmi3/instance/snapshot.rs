//! What an FMU state holds ([`Snapshot`]), fmi3GetFMUState/fmi3SetFMUState on the
//! instance's side, and the checks a deserialized state must pass before it may replace
//! anything. The bytes are the shared versioned, checksummed format
//! (`csifoc_fmi_model::state`), keyed by the instantiation token.
//!
//! Owns: [`Snapshot`], `check_snapshot`. Must not touch: the state handles and their owners
//! (`abi/states.rs`), the byte format.

use serde::{Deserialize, Serialize};

use super::{Call, Instance, Phase, Status};
use csifoc_fmi_model::state;
use csifoc_fmi_model::text::num;
use csifoc_fmi_model::vars::{check_range, fits_type};
use csifoc_fmi_model::{Model, StepLog, Values};

/// The part of an instance that `fmi3GetFMUState` saves and `fmi3SetFMUState` restores.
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
    /// `fmi3GetFMUState`: a copy of everything that determines the continuation.
    pub fn get_state(&mut self) -> Result<Snapshot<M>, Status> {
        self.trace(|| "fmi3GetFMUState()".into());
        self.enter(Call::State, "fmi3GetFMUState")?;
        Ok(self.core.clone())
    }

    /// `fmi3SetFMUState`.
    pub fn set_state(&mut self, snapshot: &Snapshot<M>) -> Status {
        self.trace(|| "fmi3SetFMUState()".into());
        Self::finish((|| {
            self.enter(Call::State, "fmi3SetFMUState")?;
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

    /// `fmi3SerializeFMUState` (the bytes; the ABI copies them out).
    pub fn serialize(&self, snapshot: &Snapshot<M>) -> Result<Vec<u8>, Status> {
        state::encode(&self.token, snapshot).or_else(|why| self.fail(&format!("fmi3SerializeFMUState: {why}")))
    }

    /// `fmi3DeserializeFMUState`: refuses bytes that are corrupt, truncated, of another
    /// format version or of another FMU (an FMI 2.0 build of the same model included: its
    /// GUID is not this token).
    pub fn deserialize(&mut self, bytes: &[u8]) -> Result<Snapshot<M>, Status> {
        self.trace(|| format!("fmi3DeserializeFMUState(size={})", bytes.len()));
        self.enter(Call::State, "fmi3DeserializeFMUState")?;
        let snapshot: Snapshot<M> =
            state::decode(&self.token, bytes).or_else(|why| self.fail(&format!("fmi3DeserializeFMUState: {why}")))?;
        if let Err(why) = check_snapshot(&snapshot) {
            return self.fail(&format!(
                "fmi3DeserializeFMUState: the serialized state is inconsistent ({why}); it is corrupt or was \
                 edited, and was refused (nothing was replaced)"
            ));
        }
        Ok(snapshot)
    }
}

/// Check a decoded snapshot as strictly as the calls that make one (the 2.0 layer's rule):
/// the phase with or without a model, the times, every value against its declaration, the
/// parameters through [`Model::initialize`] and the model through [`Model::validate`].
fn check_snapshot<M: Model>(s: &Snapshot<M>) -> Result<(), String> {
    let table = M::variables();
    if s.values.len() != table.len() {
        return Err(format!("it holds {} values but this FMU has {} variables", s.values.len(), table.len()));
    }
    let has_model = matches!(s.phase, Phase::StepMode | Phase::Terminated);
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
            return Err(format!("`{}` = {} is not a {} value", decl.name, num(v), crate::type_name(decl.ty)));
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
