//! csifoc-master — a generic FMI 2.0 Co-Simulation master: opens any FMI 2.0 CS FMU
//! ([`fmu`], archives unpacked by [`unpack`]), and runs connected FMUs at a fixed
//! communication step ([`cosim`]), as a scenario says ([`scenario`], with its `[study]`
//! table in [`scenario::study_table`]; the shipped ones in [`shipped`]), and writes a
//! scenario as an SSP 1.0 system package ([`ssp`]).
//!
//! Owns: importer-side logic (archives, modelDescription reading, connections, stepping,
//! recording) and the scenario format with its checks against the modelDescriptions.
//! Must not know our models' equations (it drives FMUs only through FMI), nor draw figures,
//! write reports or build FMUs (`csifoc-study`, `csifoc-packager`); it depends on neither.
//!
//! Module order (no cycles): [`unpack`] ← [`fmu`] ← [`cosim`] ← [`scenario`] ← [`shipped`];
//! [`scenario`] ← [`ssp`]. Inside [`scenario`] its modules have an order of their own (see
//! its "Modules"): the `[study]` table's types ([`scenario::study_table`]) sit below the
//! scenario that holds the table, and the study's checks and draws above both, so no two
//! import each other.

#![forbid(unsafe_code)]

pub mod cosim;
#[doc(hidden)]
pub mod csv_rows;
pub mod fmu;
pub mod scenario;
pub mod shipped;
pub mod ssp;
pub mod unpack;

pub use fmu::{Fmu, FmuError, ModelDescription};
pub use scenario::study_table;
