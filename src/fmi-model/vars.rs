//! Variable declarations: the one table per model from which the modelDescription.xml,
//! the value-reference dispatch and the documentation are all generated.
//!
//! Owns: [`VarDecl`] and its const builders, the [`Values`] store indexed by value
//! reference, the `variables!` macro that turns one declaration into an index enum plus its
//! table, and the checks of one value against its declaration ([`check_range`],
//! [`fits_type`]) that both FMI layers apply. Must not know any particular model nor any FMI
//! version's C types (the names here are FMI 2.0's; `csifoc-fmi3` maps them to 3.0's).

use std::collections::BTreeSet;

use serde::{Deserialize, Serialize};

/// Base type of a variable (FMI 2.0 names; FMI 3.0: Float64, Int32, Boolean).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VarType {
    /// `fmi2Real` (double).
    Real,
    /// `fmi2Integer` (int).
    Integer,
    /// `fmi2Boolean` (int, 0 or 1).
    Boolean,
}

impl VarType {
    /// The element name in modelDescription.xml and in log messages.
    pub fn name(self) -> &'static str {
        match self {
            VarType::Real => "Real",
            VarType::Integer => "Integer",
            VarType::Boolean => "Boolean",
        }
    }
}

/// FMI 2.0 causality.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Causality {
    /// Set by the importer before initialization (fixed) or also during the run (tunable).
    Parameter,
    /// Set by the importer at every communication point.
    Input,
    /// Computed by the FMU.
    Output,
    /// Computed by the FMU, exposed for inspection only.
    Local,
}

impl Causality {
    /// Attribute value in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Causality::Parameter => "parameter",
            Causality::Input => "input",
            Causality::Output => "output",
            Causality::Local => "local",
        }
    }
}

/// FMI 2.0 variability.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Variability {
    /// Fixed after initialization.
    Fixed,
    /// Changeable between communication points (only with causality parameter).
    Tunable,
    /// Changes only at discrete instants.
    Discrete,
    /// Changes continuously.
    Continuous,
}

impl Variability {
    /// Attribute value in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Variability::Fixed => "fixed",
            Variability::Tunable => "tunable",
            Variability::Discrete => "discrete",
            Variability::Continuous => "continuous",
        }
    }
}

/// FMI 2.0 `initial` attribute.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Initial {
    /// The start value is the initial value.
    Exact,
    /// Computed by the FMU during initialization.
    Calculated,
}

impl Initial {
    /// Attribute value in modelDescription.xml.
    pub fn name(self) -> &'static str {
        match self {
            Initial::Exact => "exact",
            Initial::Calculated => "calculated",
        }
    }
}

/// One variable of an FMU, declared once in the model's table.
///
/// Integer and Boolean values are carried as `f64` inside the FMU (exact for every
/// `i32`); the type decides how they cross the C boundary and how they are written.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VarDecl {
    /// Variable name, as the importer sees it.
    pub name: &'static str,
    /// Base type.
    pub ty: VarType,
    /// Causality.
    pub causality: Causality,
    /// Variability.
    pub variability: Variability,
    /// Start value (required for parameters and inputs, absent for calculated outputs).
    pub start: Option<f64>,
    /// Smallest accepted value (inclusive).
    pub min: Option<f64>,
    /// Largest accepted value (inclusive).
    pub max: Option<f64>,
    /// Unit name, one of the units known to `units::UNITS`.
    pub unit: Option<&'static str>,
    /// Preferred display unit (e.g. `deg` for `rad`).
    pub display_unit: Option<&'static str>,
    /// One-line description.
    pub description: &'static str,
    /// For calculated outputs: the names of the parameters/inputs its initial value
    /// depends on. `None` means "depends on all of them" (always correct).
    pub initial_dependencies: Option<&'static [&'static str]>,
    /// For outputs: the inputs it depends on directly (feedthrough) within one
    /// communication point. Empty for outputs that only change by stepping.
    pub output_dependencies: &'static [&'static str],
}

impl VarDecl {
    const fn base(name: &'static str, ty: VarType, causality: Causality, variability: Variability) -> Self {
        VarDecl {
            name,
            ty,
            causality,
            variability,
            start: None,
            min: None,
            max: None,
            unit: None,
            display_unit: None,
            description: "",
            initial_dependencies: None,
            output_dependencies: &[],
        }
    }

    /// A fixed Real parameter with its default and unit (`""` for dimensionless).
    pub const fn real_parameter(name: &'static str, start: f64, unit: &'static str) -> Self {
        Self::base(name, VarType::Real, Causality::Parameter, Variability::Fixed).with_start(start).with_unit(unit)
    }

    /// A fixed Integer parameter with its default.
    pub const fn integer_parameter(name: &'static str, start: i32) -> Self {
        Self::base(name, VarType::Integer, Causality::Parameter, Variability::Fixed).with_start(start as f64)
    }

    /// A fixed Boolean parameter with its default.
    pub const fn boolean_parameter(name: &'static str, start: bool) -> Self {
        Self::base(name, VarType::Boolean, Causality::Parameter, Variability::Fixed).with_start(if start {
            1.0
        } else {
            0.0
        })
    }

    /// A continuous Real input with its start value and unit.
    pub const fn real_input(name: &'static str, start: f64, unit: &'static str) -> Self {
        Self::base(name, VarType::Real, Causality::Input, Variability::Continuous).with_start(start).with_unit(unit)
    }

    /// A discrete Boolean input with its start value.
    pub const fn boolean_input(name: &'static str, start: bool) -> Self {
        Self::base(name, VarType::Boolean, Causality::Input, Variability::Discrete).with_start(if start {
            1.0
        } else {
            0.0
        })
    }

    /// A continuous Real output.
    pub const fn real_output(name: &'static str, unit: &'static str) -> Self {
        Self::base(name, VarType::Real, Causality::Output, Variability::Continuous).with_unit(unit)
    }

    /// A discrete Real output (changes only at sample instants).
    pub const fn discrete_real_output(name: &'static str, unit: &'static str) -> Self {
        Self::base(name, VarType::Real, Causality::Output, Variability::Discrete).with_unit(unit)
    }

    /// A discrete Integer output.
    pub const fn integer_output(name: &'static str) -> Self {
        Self::base(name, VarType::Integer, Causality::Output, Variability::Discrete)
    }

    /// A discrete Boolean output.
    pub const fn boolean_output(name: &'static str) -> Self {
        Self::base(name, VarType::Boolean, Causality::Output, Variability::Discrete)
    }

    const fn with_start(mut self, start: f64) -> Self {
        self.start = Some(start);
        self
    }

    const fn with_unit(mut self, unit: &'static str) -> Self {
        if !unit.is_empty() {
            self.unit = Some(unit);
        }
        self
    }

    /// Make a parameter tunable (settable between communication points).
    pub const fn tunable(mut self) -> Self {
        self.variability = Variability::Tunable;
        self
    }

    /// Inclusive lower bound; values below it are refused with `fmi2Error`.
    pub const fn min(mut self, min: f64) -> Self {
        self.min = Some(min);
        self
    }

    /// Inclusive upper bound; values above it are refused with `fmi2Error`.
    pub const fn max(mut self, max: f64) -> Self {
        self.max = Some(max);
        self
    }

    /// Display unit (must be defined for the variable's unit).
    pub const fn display(mut self, display_unit: &'static str) -> Self {
        self.display_unit = Some(display_unit);
        self
    }

    /// One-line description.
    pub const fn describe(mut self, description: &'static str) -> Self {
        self.description = description;
        self
    }

    /// Names of the parameters/inputs the initial value of this output depends on.
    pub const fn initially_depends_on(mut self, names: &'static [&'static str]) -> Self {
        self.initial_dependencies = Some(names);
        self
    }

    /// The `initial` attribute, derived from causality (parameters and inputs have exact
    /// start values; inputs carry no `initial` attribute; outputs are calculated).
    pub fn initial(&self) -> Option<Initial> {
        match self.causality {
            Causality::Parameter => Some(Initial::Exact),
            Causality::Input => None,
            Causality::Output | Causality::Local => Some(Initial::Calculated),
        }
    }

    /// Whether the importer may set this variable at all.
    pub fn is_settable(&self) -> bool {
        matches!(self.causality, Causality::Parameter | Causality::Input)
    }
}

/// Current values of all variables of one instance, indexed by value reference.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Values(Vec<f64>);

impl Values {
    /// The start values of a table (0 for calculated variables until computed).
    pub fn from_table(table: &[VarDecl]) -> Self {
        Values(table.iter().map(|v| v.start.unwrap_or(0.0)).collect())
    }

    /// Value of a variable given its index (= value reference).
    pub fn get(&self, index: usize) -> f64 {
        self.0[index]
    }

    /// Set the value of a variable given its index (= value reference).
    pub fn set(&mut self, index: usize, value: f64) {
        self.0[index] = value;
    }

    /// Number of variables.
    pub fn len(&self) -> usize {
        self.0.len()
    }

    /// Whether the table was empty.
    pub fn is_empty(&self) -> bool {
        self.0.is_empty()
    }

    /// Real value of a variable.
    pub fn real<V: Into<usize>>(&self, var: V) -> f64 {
        self.0[var.into()]
    }

    /// Integer value of a variable.
    pub fn integer<V: Into<usize>>(&self, var: V) -> i32 {
        self.0[var.into()] as i32
    }

    /// Boolean value of a variable.
    pub fn boolean<V: Into<usize>>(&self, var: V) -> bool {
        self.0[var.into()] != 0.0
    }

    /// Write a Real value.
    pub fn set_real<V: Into<usize>>(&mut self, var: V, value: f64) {
        self.0[var.into()] = value;
    }

    /// Write an Integer value.
    pub fn set_integer<V: Into<usize>>(&mut self, var: V, value: i32) {
        self.0[var.into()] = f64::from(value);
    }

    /// Write a Boolean value.
    pub fn set_boolean<V: Into<usize>>(&mut self, var: V, value: bool) {
        self.0[var.into()] = if value { 1.0 } else { 0.0 };
    }
}

/// Declare a model's variables once: generates an index enum (discriminant = value
/// reference) and its `TABLE` of [`VarDecl`]s in the same order.
///
/// ```text
/// variables! {
///     /// Variables of the model.
///     pub enum MyVar {
///         R_s = real_parameter(2.16, "Ohm").min(0.0).describe("Stator resistance"),
///         speed = real_output("rpm").describe("Speed"),
///     }
/// }
/// ```
#[macro_export]
macro_rules! variables {
    (
        $(#[$meta:meta])*
        $vis:vis enum $name:ident {
            $( $var:ident = $ctor:ident ( $($arg:expr),* $(,)? ) $( . $method:ident ( $($marg:expr),* $(,)? ) )* ),+ $(,)?
        }
    ) => {
        $(#[$meta])*
        #[allow(non_camel_case_types)]
        #[derive(Clone, Copy, Debug, PartialEq, Eq)]
        #[repr(u32)]
        $vis enum $name { $($var),+ }

        impl $name {
            /// The variable table, in value-reference order.
            pub const TABLE: &'static [$crate::VarDecl] = &[
                $( $crate::VarDecl::$ctor(stringify!($var), $($arg),*) $( .$method($($marg),*) )* ),+
            ];
        }

        impl From<$name> for usize {
            fn from(v: $name) -> usize {
                v as usize
            }
        }
    };
}

fn unit_suffix(decl: &VarDecl) -> String {
    decl.unit.map(|u| format!(" {u}")).unwrap_or_default()
}

/// The declared range of a variable as text, e.g. `[1e-06, 0.01] s`.
pub fn range_text(decl: &VarDecl) -> String {
    let lo = decl.min.map_or("-inf".to_string(), crate::text::num);
    let hi = decl.max.map_or("inf".to_string(), crate::text::num);
    format!("[{lo}, {hi}]{}", unit_suffix(decl))
}

/// A finite value against the declared `min`/`max` of its variable; the message names the
/// variable, the value and the allowed range.
pub fn check_range(decl: &VarDecl, value: f64) -> Result<(), String> {
    use crate::text::num;
    if let Some(min) = decl.min
        && value < min
    {
        return Err(format!(
            "`{}` = {} is below its minimum {}{} (allowed range {})",
            decl.name,
            num(value),
            num(min),
            unit_suffix(decl),
            range_text(decl)
        ));
    }
    if let Some(max) = decl.max
        && value > max
    {
        return Err(format!(
            "`{}` = {} is above its maximum {}{} (allowed range {})",
            decl.name,
            num(value),
            num(max),
            unit_suffix(decl),
            range_text(decl)
        ));
    }
    Ok(())
}

/// Whether a value is one the variable's type can hold (Integer: an `i32`; Boolean: 0 or 1).
pub fn fits_type(decl: &VarDecl, value: f64) -> bool {
    match decl.ty {
        VarType::Real => true,
        VarType::Integer => value.fract() == 0.0 && value >= f64::from(i32::MIN) && value <= f64::from(i32::MAX),
        VarType::Boolean => value == 0.0 || value == 1.0,
    }
}

/// Check that a variable table is legal (FMI 2.0 and 3.0 alike) and consistent with the unit
/// registry; the message names the variable and what is wrong.
pub fn validate_table(table: &[VarDecl]) -> Result<(), String> {
    let mut names = BTreeSet::new();
    for (vr, v) in table.iter().enumerate() {
        let at = format!("variable `{}` (value reference {vr})", v.name);
        if !names.insert(v.name) {
            return Err(format!("{at}: the name is declared twice"));
        }
        if v.causality == Causality::Parameter && !matches!(v.variability, Variability::Fixed | Variability::Tunable) {
            return Err(format!("{at}: a parameter must be fixed or tunable"));
        }
        if v.causality != Causality::Parameter && matches!(v.variability, Variability::Fixed | Variability::Tunable) {
            return Err(format!("{at}: only parameters may be fixed or tunable"));
        }
        if v.ty != VarType::Real && v.variability == Variability::Continuous {
            return Err(format!("{at}: only Real variables may be continuous"));
        }
        if v.is_settable() != v.start.is_some() {
            return Err(format!("{at}: parameters and inputs need a start value, calculated variables must have none"));
        }
        if let Some(unit) = v.unit {
            let Some(u) = crate::units::find(unit) else {
                return Err(format!("{at}: unit `{unit}` is not in the unit registry (src/fmi-model/units.rs)"));
            };
            if let Some(d) = v.display_unit
                && !u.display.iter().any(|x| x.name == d)
            {
                return Err(format!("{at}: display unit `{d}` is not defined for unit `{unit}`"));
            }
        } else if v.display_unit.is_some() {
            return Err(format!("{at}: a display unit needs a unit"));
        }
        if v.ty != VarType::Real && v.unit.is_some() {
            return Err(format!("{at}: only Real variables carry units"));
        }
        if let (Some(lo), Some(hi)) = (v.min, v.max)
            && lo > hi
        {
            return Err(format!("{at}: min {lo} > max {hi}"));
        }
        if let Some(s) = v.start {
            if v.min.is_some_and(|lo| s < lo) || v.max.is_some_and(|hi| s > hi) {
                return Err(format!("{at}: start {s} is outside [min, max]"));
            }
            if v.ty == VarType::Integer && (s.fract() != 0.0 || s.abs() > f64::from(i32::MAX)) {
                return Err(format!("{at}: Integer start {s} is not an i32"));
            }
        }
        for dep in v.initial_dependencies.unwrap_or(&[]).iter().chain(v.output_dependencies) {
            match table.iter().find(|d| d.name == *dep) {
                Some(d) if d.is_settable() => {}
                Some(_) => return Err(format!("{at}: dependency `{dep}` is not a parameter or input")),
                None => return Err(format!("{at}: dependency `{dep}` is not a variable of this model")),
            }
        }
        if v.causality != Causality::Output && (v.initial_dependencies.is_some() || !v.output_dependencies.is_empty()) {
            return Err(format!("{at}: only outputs declare dependencies"));
        }
    }
    Ok(())
}
