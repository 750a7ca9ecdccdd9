//! csifoc — sensorless field-oriented control of CSI-fed PMSM submersible pumps, exported as
//! FMI 2.0 Co-Simulation FMUs.
//!
//! Layers (each knows only what is below it):
//! - [`plant`] and [`controller`]: the physics and the control law, free of FMI.
//! - [`sim`] and [`metrics`]: a direct (non-FMI) closed loop and the startup figures of
//!   DESIGN.md §5, used for tuning, tests and benchmarks.
//! - `fmi2`: the generic FMI 2.0 Co-Simulation export layer, knowing nothing of motors.
//! - `models`: the bindings that declare each FMU's variables once and map them onto the
//!   plant and the controller.
//! - `packager`: builds the FMU archives.

pub mod angle;
pub mod bench;
pub mod controller;
pub mod fmi2;
pub mod master;
pub mod metrics;
pub mod models;
pub mod packager;
pub mod plant;
pub mod sim;
pub mod study;
