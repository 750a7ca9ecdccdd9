//! fmi2Get*/fmi2Set*: value references, types, causality, ranges, the tunable parameters'
//! retuning, the initialization-mode outputs (computed once per set of parameters, kept
//! until a set or a restored state changes them).
//!
//! Owns: [`SetRule`], the value checks and their messages. Must not touch: the phase (only
//! read), the step, FMU states.

use super::{Call, Instance, Phase, Res, Status};
use crate::model::{LogCategory, Model};
use crate::text::{self, num};
use crate::vars::{Causality, VarDecl, VarType, Variability};

/// What `fmi2Set*` checks of one variable, in a few words: the hot path reads only this
/// and falls back to the declaration (and its messages) when a check fails.
#[derive(Clone, Copy, Debug)]
pub(super) struct SetRule {
    /// In which calls a value may be stored: bit [`SetRule::bit`]`(ty, after_init)` is set
    /// when the variable is of type `ty`, a parameter or an input, and (after
    /// initialization) not a fixed parameter.
    admitted: u8,
    /// A tunable parameter: a value set after initialization goes to the model with the
    /// others ([`Model::retune`]).
    tunable: bool,
    /// `min`, or the most negative finite number: `lo <= value` holds for no −∞ and no NaN.
    lo: f64,
    /// `max`, or the largest finite number: `value <= hi` holds for no +∞ and no NaN.
    hi: f64,
}

impl SetRule {
    pub(super) fn of(d: &VarDecl) -> SetRule {
        let fixed = d.causality == Causality::Parameter && d.variability != Variability::Tunable;
        let mut admitted = 0;
        if d.is_settable() {
            admitted |= Self::bit(d.ty, false);
            if !fixed {
                admitted |= Self::bit(d.ty, true);
            }
        }
        SetRule {
            admitted,
            tunable: d.causality == Causality::Parameter && d.variability == Variability::Tunable,
            // a NaN bound stays NaN (it admits nothing, as the declaration's check)
            lo: d.min.map_or(f64::MIN, |m| if m < f64::MIN { f64::MIN } else { m }),
            hi: d.max.map_or(f64::MAX, |m| if m > f64::MAX { f64::MAX } else { m }),
        }
    }

    /// The bit of a set of type `ty` before (`after_init` false) or after initialization.
    #[inline]
    fn bit(ty: VarType, after_init: bool) -> u8 {
        1 << (2 * ty as u8 + u8::from(after_init))
    }

    /// Whether `value` of type `ty` may be stored now (`after_init`: in StepComplete);
    /// the same verdict as [`Instance::check_settable`] with the type check of `lookup`:
    /// the range's finite ends refuse ±∞ and NaN, as `is_finite` does.
    #[inline]
    fn admits(&self, ty: VarType, value: f64, after_init: bool) -> bool {
        self.admitted & Self::bit(ty, after_init) != 0 && value >= self.lo && value <= self.hi
    }
}

/// The value stored for `value` set as type `ty` (a Boolean is 0 or 1).
#[inline]
fn stored(ty: VarType, value: f64) -> f64 {
    if ty == VarType::Boolean && value != 0.0 { 1.0 } else { value }
}

/// Arrays the importer passes (value references, values, category names) may hold at
/// most this many elements per variable of the model (at least per log category): a
/// longer array is refused before it is read, so a wrong length neither makes the FMU
/// read far beyond the importer's array nor allocate in proportion to it.
pub const MAX_ARRAY_PER_VARIABLE: usize = 16;

impl<M: Model> Instance<M> {
    // ---------------------------------------------------------------- values

    /// The declaration behind `vr`, which must be of type `ty`. The check is inline; the
    /// message is made only on the error path ([`Instance::bad_reference`]).
    #[inline]
    fn lookup(&self, function: &str, vr: u32, ty: VarType) -> Res<&'static VarDecl> {
        match M::variables().get(vr as usize) {
            Some(decl) if decl.ty == ty => Ok(decl),
            found => Err(self.bad_reference(function, vr, ty, found)),
        }
    }

    #[cold]
    #[inline(never)]
    fn bad_reference(&self, function: &str, vr: u32, ty: VarType, found: Option<&VarDecl>) -> Status {
        let Some(decl) = found else {
            let table = M::variables();
            self.error(&format!(
                "{function}: unknown value reference {vr}; {} has value references 0..={}",
                M::info().model_identifier,
                table.len().saturating_sub(1)
            ));
            return Status::Error;
        };
        self.error(&format!(
            "{function}: value reference {vr} is `{}`, a {} variable, not {}",
            decl.name,
            decl.ty.name(),
            ty.name()
        ));
        Status::Error
    }

    /// In initialization mode, outputs are computed from the current parameters — once:
    /// they stay current until a set, a restored state or a reset clears
    /// `outputs_current`.
    #[cold]
    #[inline(never)]
    fn initial_outputs(&mut self, function: &str) -> Res {
        let (model, _log) = self.build_model(function)?;
        model.write_outputs(&mut self.core.values);
        self.outputs_current = true;
        Ok(())
    }

    /// Refuse an array argument longer than [`MAX_ARRAY_PER_VARIABLE`] elements per
    /// variable before it is read (the ABI calls this before it looks at the array).
    #[inline]
    pub fn check_array_len(&self, function: &str, what: &str, n: usize) -> Status {
        let limit = MAX_ARRAY_PER_VARIABLE * M::variables().len().max(LogCategory::ALL.len());
        if n > limit { self.array_too_long(function, what, n, limit) } else { Status::Ok }
    }

    #[cold]
    #[inline(never)]
    fn array_too_long(&self, function: &str, what: &str, n: usize, limit: usize) -> Status {
        self.bad_argument(
            function,
            &format!(
                "{what} = {n} is more than this FMU accepts in one call ({limit}: {MAX_ARRAY_PER_VARIABLE} per \
                 variable); the arrays were not read"
            ),
        )
    }

    /// `fmi2Get{Real,Integer,Boolean}`: every value reference is checked before any value
    /// is handed to `write(index, value)` (the ABI converts and stores it), so a refused
    /// call writes nothing; nothing is allocated in proportion to `vrs.len()`.
    pub fn get(&mut self, ty: VarType, vrs: &[u32], mut write: impl FnMut(usize, f64)) -> Status {
        let function = get_name(ty);
        self.trace(|| format!("{function}(vr={}, nvr={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(Call::Get, function)?;
            if self.core.phase == Phase::InitializationMode {
                // outputs are computed from the parameters only when one is asked for
                let mut any_computed = false;
                for &vr in vrs {
                    any_computed |= !self.lookup(function, vr, ty)?.is_settable();
                }
                if any_computed && !self.outputs_current {
                    self.initial_outputs(function)?;
                }
            } else {
                for &vr in vrs {
                    self.lookup(function, vr, ty)?;
                }
            }
            for (i, &vr) in vrs.iter().enumerate() {
                write(i, self.core.values.get(vr as usize));
            }
            Ok(Status::Ok)
        })())
    }

    /// Whether `value` may be stored in `decl` now; inline, the messages are made only
    /// on the error path ([`Instance::refuse_set`]).
    #[inline]
    fn check_settable(&self, function: &str, vr: u32, decl: &VarDecl, value: f64) -> Res {
        let fixed_after_init = self.core.phase == Phase::StepComplete
            && decl.causality == Causality::Parameter
            && decl.variability != Variability::Tunable;
        let ok = decl.is_settable()
            && !fixed_after_init
            && value.is_finite()
            && decl.min.is_none_or(|min| value >= min)
            && decl.max.is_none_or(|max| value <= max);
        if ok { Ok(()) } else { self.refuse_set(function, vr, decl, value) }
    }

    #[cold]
    #[inline(never)]
    fn refuse_set(&self, function: &str, vr: u32, decl: &VarDecl, value: f64) -> Res {
        let state = self.core.phase;
        if !decl.is_settable() {
            let what = if decl.causality == Causality::Output { "an output" } else { "a local variable" };
            return self.fail(&format!("{function}: `{}` is {what}, computed by the FMU; it cannot be set", decl.name));
        }
        if state == Phase::StepComplete
            && decl.causality == Causality::Parameter
            && decl.variability != Variability::Tunable
        {
            return self.fail(&format!(
                "{function}: `{}` is a fixed parameter; set it before fmi2ExitInitializationMode (after \
                 fmi2Instantiate or fmi2Reset)",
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

    /// `fmi2Set{Real,Integer,Boolean}` with `value(i)` the i-th value as f64 (the ABI
    /// converts): all values are checked before any is stored, so a refused call changes
    /// nothing; nothing is allocated in proportion to `vrs.len()`.
    pub fn set(&mut self, ty: VarType, vrs: &[u32], value: impl Fn(usize) -> f64) -> Status {
        let function = set_name(ty);
        self.trace(|| {
            let values: Vec<f64> = (0..vrs.len()).map(&value).collect();
            let shown = if ty == VarType::Real { text::nums(&values) } else { text::ints(&values) };
            format!("{function}(vr={}, nvr={}, value={shown})", text::ints(vrs), vrs.len())
        });
        Self::finish((|| {
            let call = if ty == VarType::Real { Call::SetReal } else { Call::SetOther };
            self.enter(call, function)?;
            // whatever this set stores, the initialization-mode outputs are computed anew
            self.outputs_current = false;
            let after_init = self.core.phase == Phase::StepComplete;
            let rules = &self.rules;
            // one pass: every value admitted, and whether any is a tunable parameter
            let (mut admitted, mut tunable) = (true, false);
            for (i, &vr) in vrs.iter().enumerate() {
                match rules.get(vr as usize) {
                    Some(r) => {
                        admitted &= r.admits(ty, value(i), after_init);
                        tunable |= r.tunable;
                    }
                    None => admitted = false,
                }
            }
            if !admitted {
                // the declarations say which value was refused and why
                for (i, &vr) in vrs.iter().enumerate() {
                    let value = value(i);
                    let decl = self.lookup(function, vr, ty)?;
                    if let Err(s) = self.check_settable(function, vr, decl, value) {
                        if !value.is_finite() && decl.causality == Causality::Input {
                            self.invalid_input(decl.name, value);
                        }
                        return Err(s);
                    }
                }
            }
            // a tunable parameter that changes during the run goes to the model (one that is
            // set to the value it has, as importers do at every step, needs nothing)
            let retune = after_init
                && tunable
                && vrs.iter().enumerate().any(|(i, &vr)| {
                    rules.get(vr as usize).is_some_and(|r| r.tunable)
                        && self.core.values.get(vr as usize).to_bits() != stored(ty, value(i)).to_bits()
                });
            if retune {
                return self.set_tunable(function, ty, vrs, &value);
            }
            for (i, &vr) in vrs.iter().enumerate() {
                self.core.values.set(vr as usize, stored(ty, value(i)));
            }
            Ok(Status::Ok)
        })())
    }

    /// The store of a set that retunes a parameter during the run: the model takes the new
    /// values with all the others ([`Model::retune`]), or refuses them, and a refused set
    /// restores every value it touched (nothing changes).
    #[cold]
    fn set_tunable(&mut self, function: &str, ty: VarType, vrs: &[u32], value: &impl Fn(usize) -> f64) -> Res<Status> {
        // the old values, to restore on a refusal: on the stack for any usual set
        let mut stack = [0.0f64; 32];
        let mut heap = Vec::new();
        let before: &mut [f64] = if vrs.len() <= stack.len() {
            &mut stack[..vrs.len()]
        } else {
            heap.resize(vrs.len(), 0.0);
            &mut heap
        };
        for (i, &vr) in vrs.iter().enumerate() {
            before[i] = self.core.values.get(vr as usize);
            self.core.values.set(vr as usize, stored(ty, value(i)));
        }
        let verdict = match self.core.model.as_mut() {
            Some(model) => model.retune(&self.core.values),
            None => Ok(()),
        };
        match verdict {
            Ok(()) => Ok(Status::Ok),
            Err(why) => {
                // in reverse: a value reference given twice gets back what it had first
                for (&vr, &old) in vrs.iter().zip(before.iter()).rev() {
                    self.core.values.set(vr as usize, old);
                }
                self.fail(&format!("{function}: {why}; the values were refused and the parameters keep theirs"))
            }
        }
    }

    fn invalid_input(&mut self, name: &str, value: f64) {
        if let Some(model) = self.core.model.as_mut()
            && let Some(line) = model.on_invalid_input(name, value)
        {
            model.write_outputs(&mut self.core.values);
            self.log(LogCategory::Events, Status::Ok, &line);
        }
    }

    /// `fmi2GetString`/`fmi2SetString`: these FMUs have no String variables, so any value
    /// reference is refused (an empty call succeeds).
    pub fn strings(&mut self, set: bool, vrs: &[u32]) -> Status {
        let function = if set { "fmi2SetString" } else { "fmi2GetString" };
        self.trace(|| format!("{function}(vr={}, nvr={})", text::ints(vrs), vrs.len()));
        Self::finish((|| {
            self.enter(if set { Call::SetOther } else { Call::Get }, function)?;
            if let Some(&vr) = vrs.first() {
                let table = M::variables();
                return match table.get(vr as usize) {
                    Some(d) => self.fail(&format!(
                        "{function}: value reference {vr} is `{}`, a {} variable, not String",
                        d.name,
                        d.ty.name()
                    )),
                    None => self.fail(&format!("{function}: unknown value reference {vr}")),
                };
            }
            Ok(Status::Ok)
        })())
    }
}

fn get_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi2GetReal",
        VarType::Integer => "fmi2GetInteger",
        VarType::Boolean => "fmi2GetBoolean",
    }
}

fn set_name(ty: VarType) -> &'static str {
    match ty {
        VarType::Real => "fmi2SetReal",
        VarType::Integer => "fmi2SetInteger",
        VarType::Boolean => "fmi2SetBoolean",
    }
}

pub(super) use csifoc_fmi_model::vars::{check_range, fits_type};
