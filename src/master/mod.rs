//! A generic FMI 2.0 Co-Simulation master: opens any FMI 2.0 CS FMU ([`fmu`]), and runs
//! connected FMUs at a fixed communication step.
//!
//! Owns: importer-side logic (archives, modelDescription reading, connections, stepping,
//! recording) and the scenario format with its checks against the modelDescriptions
//! ([`scenario`]). Must not know our models' equations; it drives FMUs only through FMI.

pub mod cosim;
pub mod fmu;
pub mod scenario;
pub mod study_table;
pub mod unpack;

pub use fmu::{Fmu, FmuError, ModelDescription};
