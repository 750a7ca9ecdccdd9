//! SSP 1.0 system packages (System Structure and Parameterization, Modelica Association):
//! a scenario written as one `.ssp` archive that a partner's tool loads instead of wiring
//! the FMUs by hand ([`write`]), and any SSP 1.0 system of FMI 2.0 Co-Simulation FMUs read
//! back into a scenario that the master runs ([`read`]). docs/exchange.md says what each
//! importer reads of a package.
//!
//! Owns: the package's layout and XML, both ways. Must not touch: the stepping
//! (`crate::cosim`) nor the scenario's rules (`crate::scenario` checks what [`read`] makes,
//! as it checks a file).

pub mod read;
pub mod write;

pub use read::{SspImportError, SspOptions, SspSystem};
pub use write::{CSIFOC_ANNOTATION, CSIFOC_NAMESPACE, DEFAULT_SET, SspError, ssp_package};
