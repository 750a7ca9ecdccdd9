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
//! The tool (never inside an FMU), one crate per role:
//! - [`master`] (`src/master`, crate `csifoc-master`): open and unpack FMUs, co-simulate,
//!   scenarios (with their `[study]` table) and the shipped scenarios ([`shipped`]).
//! - [`packager`] (`src/packager`, crate `csifoc-packager`): build the FMUs, write archives.
//! - [`study`] (`src/study`, crate `csifoc-study`): the main job — runs, [`metrics`] (the
//!   startup figures of docs/design.md §5), figures, report, Monte Carlo.
//! - this package (`csifoc`): the CLI binary (`src/main.rs`), [`sim`] (a direct non-FMI
//!   closed loop of the plant and the controller, for the tests) and [`bench`].
//!
//! This library is a facade: it re-exports every crate of the workspace under one name
//! (`csifoc::master`, `csifoc::study`, ...) for the CLI, the bench and the integration tests;
//! what each crate compiles is in its own Cargo.toml (`cargo tree -e normal -p <crate>`).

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

pub use csifoc_master as master;
pub use csifoc_master::shipped;
pub use csifoc_packager as packager;
pub use csifoc_study as study;
pub use csifoc_study::metrics;

pub mod bench;
pub mod sim;
