//! fmi3Get*/fmi3Set*: value references, array lengths (`nValues`), types, causality, ranges,
//! the tunable parameters' retuning, the Initialization-Mode outputs (computed once per set
//! of parameters), and the getters and setters of the types these FMUs have no variables of.
//!
//! Owns: the value checks of the 3.0 calls and their messages (the range and type checks
//! themselves are the shared ones of `csifoc_fmi_model::vars`). Must not touch: the phase
//! (only read), the step, FMU states.

use super::{Call, Instance, Phase, Res, Status};
use crate::type_name;
use csifoc_fmi_model::text::{self, num};
use csifoc_fmi_model::vars::check_range;
use csifoc_fmi_model::{Causality, LogCategory, Model, VarDecl, VarType, Variability};

/// Arrays the importer passes (value references, values, category names) may hold at most
/// this many elements per variable of the model (at least per log category): a longer array
/// is refused before it is read (the 2.0 layer's bound).
pub const MAX_ARRAY_PER_VARIABLE: usize = 16;

/// The value stored for `value` set as type `ty` (a Boolean is 0 or 1).
fn stored(ty: VarType, value: f64) -> f64 {
    if ty == VarType::Boolean && value != 0.0 { 1.0 } else { value }
}

fn get_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi3GetFloat64",
        VarType::Integer => "fmi3GetInt32",
        VarType::Boolean => "fmi3GetBoolean",
    }
}

fn set_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi3SetFloat64",
        VarType::Integer => "fmi3SetInt32",
        VarType::Boolean => "fmi3SetBoolean",
    }
}

impl<M: Model> Instance<M> {
    /// Refuse an array argument longer than [`MAX_ARRAY_PER_VARIABLE`] elements per
    /// variable before it is read (the ABI calls this before it looks at the array).
    pub fn check_array_len(&self, function: &str, what: &str, n: usize) -> Status {
        let limit = MAX_ARRAY_PER_VARIABLE * M::variables().len().max(LogCategory::ALL.len());
        if n > limit {
            self.bad_argument(
                function,
                &format!(
                    "{what} = {n} is more than this FMU accepts in one call ({limit}: {MAX_ARRAY_PER_VARIABLE} per \
                     variable); the arrays were not read"
                ),
            )
        } else {
            Status::Ok
        }
    }

    /// Refuse `nValues` that is not the number of scalar values the value references name
    /// (every variable of these FMUs is a scalar: one value per value reference).
    pub fn check_n_values(&self, function: &str, n_vrs: usize, n_values: usize) -> Status {
        if n_values == n_vrs {
            Status::Ok
        } else {
            self.bad_argument(
                function,
                &format!(
                    "nValues = {n_values} but the {n_vrs} value references name {n_vrs} scalar values (every \
                     variable of this FMU is a scalar); pass nValues = nValueReferences"
                ),
            )
        }
    }

    /// The declaration behind `vr`, which must be of type `ty`.
    fn lookup(&self, function: &str, vr: u32, ty: VarType) -> Res<&'static VarDecl> {
        let table = M::variables();
        match table.get(vr as usize) {
            Some(decl) if decl.ty == ty => Ok(decl),
            Some(decl) => self.fail(&format!(
                "{function}: value reference {vr} is `{}`, of type {}, not {}; use fmi3Get{}/fmi3Set{}",
                decl.name,
                type_name(decl.ty),
                type_name(ty),
                type_name(decl.ty),
                type_name(decl.ty)
            )),
            None => self.fail(&format!(
                "{function}: unknown value reference {vr}; {} has value references 0..={}",
                M::info().model_identifier,
                table.len().saturating_sub(1)
            )),
        }
    }

    /// `fmi3Get{Float64,Int32,Boolean}`: every value reference is checked before any value
    /// is handed to `write(index, value)`, so a refused call writes nothing.
    pub fn get(&mut self, ty: VarType, vrs: &[u32], mut write: impl FnMut(usize, f64)) -> Status {
        let function = get_name(ty);
        self.trace(|| format!("{function}(valueReferences={}, nValueReferences={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(Call::Get, function)?;
            let time_vr = crate::description::time_value_reference(M::variables());
            let mut any_computed = false;
            for &vr in vrs {
                if ty == VarType::Real && vr == time_vr {
                    continue; // the independent variable
                }
                any_computed |= !self.lookup(function, vr, ty)?.is_settable();
            }
            if self.core.phase == Phase::InitializationMode && any_computed && !self.outputs_current {
                // outputs are computed from the parameters only when one is asked for
                let (model, _log) = self.build_model(function)?;
                model.write_outputs(&mut self.core.values);
                self.outputs_current = true;
            }
            for (i, &vr) in vrs.iter().enumerate() {
                write(i, if vr == time_vr { self.core.time } else { self.core.values.get(vr as usize) });
            }
            Ok(Status::Ok)
        })())
    }

    /// Whether `value` may be stored in `decl` now; the message says why not.
    fn check_settable(&self, function: &str, vr: u32, decl: &VarDecl, value: f64) -> Res {
        if !decl.is_settable() {
            let what = if decl.causality == Causality::Output { "an output" } else { "a local variable" };
            return self.fail(&format!("{function}: `{}` is {what}, computed by the FMU; it cannot be set", decl.name));
        }
        if self.core.phase == Phase::StepMode
            && decl.causality == Causality::Parameter
            && decl.variability != Variability::Tunable
        {
            return self.fail(&format!(
                "{function}: `{}` is a fixed parameter; set it before fmi3ExitInitializationMode (after \
                 instantiation or fmi3Reset)",
                decl.name
            ));
        }
        if !value.is_finite() {
            return self.fail(&format!(
                "{function}: `{}` = {} is not a finite number; the value was refused and `{}` keeps {}",
                decl.name,
                num(value),
                decl.name,
                num(self.core.values.get(vr as usize))
            ));
        }
        if let Err(why) = check_range(decl, value) {
            return self.fail(&format!(
                "{function}: {why}; the value was refused and `{}` keeps {}",
                decl.name,
                num(self.core.values.get(vr as usize))
            ));
        }
        Ok(())
    }

    /// `fmi3Set{Float64,Int32,Boolean}` with `value(i)` the i-th value as f64 (the ABI
    /// converts): all values are checked before any is stored, so a refused call changes
    /// nothing; a tunable parameter changed in Step Mode goes to the model
    /// ([`Model::retune`]), which may refuse it (then nothing changes either).
    pub fn set(&mut self, ty: VarType, vrs: &[u32], value: impl Fn(usize) -> f64) -> Status {
        let function = set_name(ty);
        self.trace(|| {
            let values: Vec<f64> = (0..vrs.len()).map(&value).collect();
            let shown = if ty == VarType::Real { text::nums(&values) } else { text::ints(&values) };
            format!("{function}(valueReferences={}, nValueReferences={}, values={shown})", text::ints(vrs), vrs.len())
        });
        Self::finish((|| {
            self.enter(Call::Set, function)?;
            self.outputs_current = false;
            for (i, &vr) in vrs.iter().enumerate() {
                let v = value(i);
                let decl = self.lookup(function, vr, ty)?;
                if let Err(s) = self.check_settable(function, vr, decl, v) {
                    if !v.is_finite() && decl.causality == Causality::Input {
                        self.invalid_input(decl.name, v);
                    }
                    return Err(s);
                }
            }
            let table = M::variables();
            let retune = self.core.phase == Phase::StepMode
                && vrs.iter().enumerate().any(|(i, &vr)| {
                    table[vr as usize].variability == Variability::Tunable
                        && self.core.values.get(vr as usize).to_bits() != stored(ty, value(i)).to_bits()
                });
            let before: Vec<f64> =
                if retune { vrs.iter().map(|&vr| self.core.values.get(vr as usize)).collect() } else { Vec::new() };
            for (i, &vr) in vrs.iter().enumerate() {
                self.core.values.set(vr as usize, stored(ty, value(i)));
            }
            if retune
                && let Some(model) = self.core.model.as_mut()
                && let Err(why) = model.retune(&self.core.values)
            {
                // in reverse: a value reference given twice gets back what it had first
                for (&vr, &old) in vrs.iter().zip(before.iter()).rev() {
                    self.core.values.set(vr as usize, old);
                }
                return self
                    .fail(&format!("{function}: {why}; the values were refused and the parameters keep theirs"));
            }
            Ok(Status::Ok)
        })())
    }

    fn invalid_input(&mut self, name: &str, value: f64) {
        if let Some(model) = self.core.model.as_mut()
            && let Some(line) = model.on_invalid_input(name, value)
        {
            model.write_outputs(&mut self.core.values);
            self.log(LogCategory::Events, Status::Ok, &line);
        }
    }

    /// The getters and setters of the types these FMUs have no variables of (Float32,
    /// Int8…UInt64 but Int32, String, Binary, Clock): an empty call succeeds, any value
    /// reference is refused with the type it has.
    pub fn other_type(&mut self, set: bool, type_name_3: &str, vrs: &[u32]) -> Status {
        let function = format!("fmi3{}{type_name_3}", if set { "Set" } else { "Get" });
        self.trace(|| format!("{function}(valueReferences={}, nValueReferences={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(if set { Call::Set } else { Call::Get }, &function)?;
            if let Some(&vr) = vrs.first() {
                return match M::variables().get(vr as usize) {
                    Some(d) => self.fail(&format!(
                        "{function}: value reference {vr} is `{}`, of type {}, not {type_name_3} ({} has no \
                         {type_name_3} variables); use fmi3{}{}",
                        d.name,
                        type_name(d.ty),
                        M::info().model_identifier,
                        if set { "Set" } else { "Get" },
                        type_name(d.ty)
                    )),
                    None => self.fail(&format!("{function}: unknown value reference {vr}")),
                };
            }
            Ok(Status::Ok)
        })())
    }
}
