//! The two FMUs under test ([`Which`], [`Def`]): each opened once from its archive with its
//! variable table, checked against the tree's, and what the oracle asks of a variable
//! (settable, in range, of its type).
//!
//! Owns: loading the FMUs (`common::fmu_path`). Must not touch: instances or the state
//! table; it uses only `common`.

use csifoc::fmi2::{Causality, VarDecl, VarType};
use csifoc::fmi2_import::Functions;
use csifoc::master::Fmu;

use crate::common::{CONTROLLER_FMU, PLANT_FMU, fmu_path};

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Which {
    Plant = 0,
    Controller = 1,
}

pub(super) struct Def {
    pub(super) fmu: Fmu,
    pub(super) table: &'static [VarDecl],
    pub(super) by_type: [Vec<u32>; 3],
    pub(super) inputs: Vec<u32>,
    /// Value reference of the parameter the step cost divides by (h_max, Ts).
    pub(super) cost_vr: usize,
}

pub(super) fn type_index(t: VarType) -> usize {
    match t {
        VarType::Real => 0,
        VarType::Integer => 1,
        VarType::Boolean => 2,
    }
}

impl Def {
    pub(super) fn load(which: Which) -> Def {
        let (file, table, cost_var) = match which {
            Which::Plant => (PLANT_FMU, csifoc::models::plant::PlantVar::TABLE, "h_max"),
            Which::Controller => (CONTROLLER_FMU, csifoc::models::controller::ControllerVar::TABLE, "Ts"),
        };
        let path = fmu_path(file);
        let fmu = Fmu::open(&path).unwrap_or_else(|e| panic!("cannot open {}: {e}", path.display()));
        assert_eq!(
            fmu.md.variables.len(),
            table.len(),
            "{file}: the built FMU does not have the tree's variable table"
        );
        for v in &fmu.md.variables {
            assert_eq!(table[v.vr as usize].name, v.name, "{file}: value reference {} differs from the table", v.vr);
        }
        let mut by_type: [Vec<u32>; 3] = Default::default();
        for (i, d) in table.iter().enumerate() {
            by_type[type_index(d.ty)].push(i as u32);
        }
        let inputs = (0..table.len() as u32).filter(|&i| table[i as usize].causality == Causality::Input).collect();
        let cost_vr = fmu.vr(cost_var).unwrap_or_else(|e| panic!("{e}")) as usize;
        Def { fmu, table, by_type, inputs, cost_vr }
    }

    pub(super) fn f(&self) -> &Functions {
        self.fmu.library().functions()
    }
}

pub(super) fn settable(d: &VarDecl) -> bool {
    matches!(d.causality, Causality::Parameter | Causality::Input)
}

pub(super) fn in_range(d: &VarDecl, v: f64) -> bool {
    d.min.is_none_or(|m| v >= m) && d.max.is_none_or(|m| v <= m)
}

pub(super) fn fits_type(d: &VarDecl, v: f64) -> bool {
    match d.ty {
        VarType::Real => true,
        VarType::Integer => v.fract() == 0.0 && v >= f64::from(i32::MIN) && v <= f64::from(i32::MAX),
        VarType::Boolean => v == 0.0 || v == 1.0,
    }
}
