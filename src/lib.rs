//! csifoc — sensorless field-oriented control of CSI-fed PMSM submersible pumps, exported as
//! FMI 2.0 Co-Simulation FMUs. This crate is the tool around the FMUs; the FMUs themselves
//! are built from the workspace crates it re-exports, and from nothing else.
//!
//! Layers (each knows only what is below it; every one is its own crate under `src/`):
//! - [`plant`] (`src/plant`) and [`controller`] (`src/controller`): the physics and the
//!   control law, free of FMI; [`math`] (`src/math`): the angle wrap and the elementary functions both use.
//! - [`fmi2`] (`src/fmi2`): the generic FMI 2.0 Co-Simulation export layer, knowing nothing
//!   of motors; its `abi` module holds the exported C entry points.
//! - [`models`] (`src/models/plant`, `src/models/controller`): one crate per FMU that
//!   declares its variables once and maps them onto the plant or the controller.
//!   `fmus/*` are the two cdylibs, each built from its model crate and `fmi2` alone.
//! - [`fmi2_import`] (`src/fmi2-import`): the importer side of the C ABI (libloading),
//!   used by the master and the tests.
//!
//! Modules of this crate (the tool, never inside an FMU): [`sim`] and [`metrics`] (a direct
//! non-FMI closed loop and the startup figures of docs/design.md §5), [`master`] (the FMI
//! co-simulation master and scenarios), [`packager`] (FMU archives), [`study`] (the main
//! job: runs, figures, tables) and [`bench`].

#![forbid(unsafe_code)]

pub use csifoc_controller as controller;
pub use csifoc_fmi2 as fmi2;
pub use csifoc_fmi2_import as fmi2_import;
pub use csifoc_math as math;
pub use csifoc_plant as plant;

/// The two FMUs' variable tables (`src/models/plant`, `src/models/controller`).
pub mod models {
    pub use csifoc_model_controller as controller;
    pub use csifoc_model_plant as plant;
}

pub mod bench;
mod csv_rows;
pub mod master;
pub mod metrics;
pub mod packager;
pub mod shipped;
pub mod sim;
pub mod study;
