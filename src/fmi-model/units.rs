//! The SI units (and their display units) an FMU may use, with the base-unit exponents
//! that `UnitDefinitions` in modelDescription.xml needs.
//!
//! Owns: the unit registry. Must not know any particular model; a model that uses a unit
//! missing here fails the modelDescription generation with a message naming it.

/// Exponents of the SI base units (and rad) plus factor, as the `BaseUnit` of FMI 2.0 and 3.0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct BaseUnit {
    /// kilogram
    pub kg: i32,
    /// metre
    pub m: i32,
    /// second
    pub s: i32,
    /// ampere
    pub a: i32,
    /// radian
    pub rad: i32,
    /// factor so that value_in_base = factor * value + offset
    pub factor: f64,
}

/// A display unit of a unit (FMI 2.0 and 3.0: value_in_display_unit = factor * value_in_unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DisplayUnit {
    /// Name, e.g. `deg`.
    pub name: &'static str,
    /// value_in_display_unit = factor * value_in_unit
    pub factor: f64,
}

/// One unit definition.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Unit {
    /// Name as used in variables' `unit` attribute.
    pub name: &'static str,
    /// Base-unit expression.
    pub base: BaseUnit,
    /// Display units offered for it.
    pub display: &'static [DisplayUnit],
}

const fn base(kg: i32, m: i32, s: i32, a: i32, rad: i32, factor: f64) -> BaseUnit {
    BaseUnit { kg, m, s, a, rad, factor }
}

/// rad/s per rpm.
pub const RPM_IN_RAD_PER_S: f64 = std::f64::consts::PI / 30.0;
/// degrees per rad.
pub const DEG_PER_RAD: f64 = 180.0 / std::f64::consts::PI;
/// rpm per rad/s.
pub const RPM_PER_RAD_PER_S: f64 = 30.0 / std::f64::consts::PI;

/// Every unit an FMU of this project may use.
pub const UNITS: &[Unit] = &[
    Unit { name: "A", base: base(0, 0, 0, 1, 0, 1.0), display: &[] },
    Unit { name: "V", base: base(1, 2, -3, -1, 0, 1.0), display: &[] },
    Unit { name: "Ohm", base: base(1, 2, -3, -2, 0, 1.0), display: &[] },
    Unit { name: "H", base: base(1, 2, -2, -2, 0, 1.0), display: &[DisplayUnit { name: "mH", factor: 1e3 }] },
    Unit { name: "F", base: base(-1, -2, 4, 2, 0, 1.0), display: &[DisplayUnit { name: "uF", factor: 1e6 }] },
    Unit { name: "Wb", base: base(1, 2, -2, -1, 0, 1.0), display: &[] },
    Unit { name: "s", base: base(0, 0, 1, 0, 0, 1.0), display: &[DisplayUnit { name: "ms", factor: 1e3 }] },
    Unit { name: "Hz", base: base(0, 0, -1, 0, 0, 1.0), display: &[] },
    Unit { name: "rad", base: base(0, 0, 0, 0, 1, 1.0), display: &[DisplayUnit { name: "deg", factor: DEG_PER_RAD }] },
    Unit {
        name: "rad/s",
        base: base(0, 0, -1, 0, 1, 1.0),
        display: &[DisplayUnit { name: "rpm", factor: RPM_PER_RAD_PER_S }],
    },
    Unit { name: "rpm", base: base(0, 0, -1, 0, 1, RPM_IN_RAD_PER_S), display: &[] },
    Unit { name: "rpm/s", base: base(0, 0, -2, 0, 1, RPM_IN_RAD_PER_S), display: &[] },
    Unit { name: "N.m", base: base(1, 2, -2, 0, 0, 1.0), display: &[] },
    Unit { name: "kg.m2", base: base(1, 2, 0, 0, 0, 1.0), display: &[] },
    Unit { name: "N.m.s/rad", base: base(1, 2, -1, 0, -1, 1.0), display: &[] },
    Unit { name: "N.m.s2/rad2", base: base(1, 2, 0, 0, -2, 1.0), display: &[] },
    Unit { name: "1/s", base: base(0, 0, -1, 0, 0, 1.0), display: &[] },
    Unit { name: "A/s", base: base(0, 0, -1, 1, 0, 1.0), display: &[] },
    Unit { name: "1/A", base: base(0, 0, 0, -1, 0, 1.0), display: &[] },
    Unit { name: "1/(A.s)", base: base(0, 0, -1, -1, 0, 1.0), display: &[] },
    Unit { name: "A/rpm", base: base(0, 0, 1, 1, -1, 1.0 / RPM_IN_RAD_PER_S), display: &[] },
    Unit { name: "A/(rpm.s)", base: base(0, 0, 0, 1, -1, 1.0 / RPM_IN_RAD_PER_S), display: &[] },
    Unit { name: "V/A", base: base(1, 2, -3, -2, 0, 1.0), display: &[] },
    Unit { name: "V/(A.s)", base: base(1, 2, -4, -2, 0, 1.0), display: &[] },
    Unit { name: "A/V", base: base(-1, -2, 3, 2, 0, 1.0), display: &[] },
];

/// Look a unit up by name.
pub fn find(name: &str) -> Option<&'static Unit> {
    UNITS.iter().find(|u| u.name == name)
}
