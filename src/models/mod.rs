//! Model bindings: each FMU's variables declared once, mapped onto the plant or the
//! controller. The only place where FMI names meet physics.
//!
//! Owns: the variable tables and the [`Model`](crate::fmi2::Model) implementations. Must not
//! hold equations (those live in `plant` and `controller`) nor C-ABI code (in `fmi2::abi`).

pub mod controller;
pub mod plant;
