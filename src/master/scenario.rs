//! Scenario files (TOML): which FMUs, parameter overrides, time grid, timed input changes,
//! and the variants to run side by side.
//!
//! Owns: the file format ([`Scenario`]), its checks and their messages ([`ScenarioError`],
//! each with the file and line, or the command-line option, it comes from), command-line
//! overrides ([`Scenario::set_override`]) and the translation into a
//! [`CoSimConfig`](crate::cosim::CoSimConfig). Must not know model equations nor any
//! particular FMU: every variable name is checked against the modelDescriptions of the FMUs
//! the scenario names ([`Scenario::check`]). How its modules split this: see
//! [Modules](#modules).
//!
//! A scenario is checked twice, both times before anything runs:
//!
//! 1. [`Scenario::parse`] / [`Scenario::load`]: the TOML itself: syntax, unknown keys,
//!    types, the time grid, ramps, that `name` and every variant name are plain folder
//!    names, and that every instance named exists in `[fmus]`.
//! 2. [`Scenario::check`] (or [`Scenario::check_fmus`], which reads the modelDescriptions
//!    from the archives): every variable exists in its instance's FMU (else the message
//!    suggests the closest name), may be set where it is set (start values: parameters and
//!    inputs; events: only inputs and tunable parameters, so an output or a fixed parameter
//!    in an event is refused before the run), and its value has the variable's type and is
//!    within its declared range.
//!
//! # Keys
//!
//! | key | type | default | meaning |
//! |---|---|---|---|
//! | `name` | string, **required** | — | output folder `target/run/<name>/`: a plain folder name (letters, digits, `-`, `_`, `.`; not starting with `.`) |
//! | `description` | string | `""` | what the scenario shows (`csifoc scenarios` lists it) |
//! | `start_time` | float, s | `0.0` | time of the first communication point, passed to `fmi2SetupExperiment`; all other times are absolute, not relative to it |
//! | `stop_time` | float, s, **required** | — | end of the run, after `start_time` |
//! | `step` | float, s | `1e-4` | communication step (> 0) |
//! | `output_interval` | float, s | `1e-3` | interval of the `trace.csv` rows, a whole multiple (≥ 1) of `step` |
//! | `record_after` | string | the first instance of `[fmus]` | instance after whose step each trace row is read, so a sampled controller's outputs pair with the plant state of the same instant (no row at `stop_time` itself then); not with `algorithm = "jacobi"`, whose rows are read before the steps |
//! | `algorithm` | string | `"gauss-seidel"` | `"gauss-seidel"`: instances step in the order of `[fmus]`, each after its inputs were set from the outputs its predecessors produced in the same step; `"jacobi"`: every connected output is read before any instance steps (as OSP libcosim, ecos and fmpy's `simulate_ssp` step) |
//! | `[fmus]` | table, **required** | — | `instance = "File.fmu"`, at least one, in stepping order (Gauss–Seidel); relative file names are in the FMU folder (`target/fmu/`, or `--fmu-dir`) |
//! | `[[connections]]` | array of tables | every output to the input of the same name in another instance | explicit wiring instead (`connections = []`: none): `from` (`"instance.output"`), `to` (`"instance.input"`), both **required**, of the same type; each input at most once; for Reals optionally `factor` and `offset`: `to = factor · from + offset` (the SSP linear transformation) |
//! | `[parameters.<instance>]` | table | none | `variable = value`: start values set before initialization, for parameters (fixed or tunable) and inputs |
//! | `[[events]]` | array of tables | none | timed sets of inputs and tunable parameters, see below |
//! | `[variants.<name>]` | table | none | an extra run beside the main one (`method`): `"instance.variable" = value` start values over `[parameters]`; `<name>` is a plain folder name (it names `trace-<name>.csv`), not `method` |
//! | `[metrics]` | table | none | the docs/design.md §5 startup figures: `n_ref` (float, rpm, **required**), `until` (float, s, default `stop_time`: the end of the startup window) |
//! | `[study]` | table | none | a Monte Carlo study of the main run: runs, seed, distributions, pass criteria ([`study_table`], docs/studies.md); `csifoc run` ignores it |
//!
//! An event is `time` (float, s, **required**, within the run), `set` (`"instance.variable"`,
//! **required**) and `value` (number or boolean, **required**), applied at the first
//! communication point at or after `time`; or a ramp, with all of `until` (float, s, after
//! `time`, within the run), `from` (float) and `every` (float, s, > 0): linear from `from`
//! at `time` to `value` at `until`, one set every `every` seconds (Real variables only).
//!
//! Values: a Real takes a number, an Integer a whole number, a Boolean `true` or `false`;
//! each must lie within the variable's `min`/`max`. `csifoc run --set instance.variable=value`
//! (repeatable) sets a start value in every run (the main one and every variant), checked
//! the same way.
//!
//! ```toml
//! name = "speed-steps"
//! description = "after the startup, 300 -> 600 -> 450 rpm with a load-torque step"
//! stop_time = 12.0          # s
//! step = 1e-4               # communication step, s
//! output_interval = 1e-3    # trace.csv row interval, s
//!
//! [fmus]                    # instance name = FMU file (relative: target/fmu/), in stepping order
//! controller = "CsiFocController.fmu"
//! plant = "CsiPmsmPlant.fmu"
//!
//! [parameters.plant]        # start values set before initialization
//! k_pump = 0.0165
//!
//! [[events]]                # timed input changes
//! time = 6.0
//! set = "controller.speed_ref"
//! value = 600
//!
//! [[events]]                # a ramp: from `from` at `time` to `value` at `until`,
//! time = 6.0                # one set every `every` seconds (a tunable parameter or
//! until = 12.0              # an input)
//! set = "plant.R_c"
//! from = 11.76
//! value = 15.288
//! every = 0.01
//!
//! [variants.baseline]       # extra runs beside the main one ("method"), with overrides
//! "controller.transition" = 1
//!
//! [metrics]                 # docs/design.md §5 startup figures over [0, until]
//! n_ref = 300
//! until = 5.0
//! ```
//!
//! # Modules
//!
//! This module only declares its modules and re-exports their public items; none of them
//! uses it. Each may use only the modules before it in this list (so there is no cycle; a
//! module "uses" another also when it calls a `Scenario` method defined there). Beside
//! them, each may use `crate::cosim` and `crate::fmu`; the unit tests (`tests`) use the
//! re-exports.
//!
//! 1. `value`: [`ScalarValue`]; uses none.
//! 2. `error`: [`Location`], [`ScenarioError`], [`closest_name`]; uses none.
//! 3. `source`: the line of every key of the TOML source; uses `error`.
//! 4. [`study_table`]: the `[study]` table's types, what a distribution accepts and one draw
//!    of it; uses `value`.
//! 5. `format`: [`Scenario`], [`Event`], [`MetricsSpec`] as written, their key locations and
//!    located errors; uses `value`, `error`, `source`, `study_table`.
//! 6. `variable_check`: one variable and value against a modelDescription; uses `format`,
//!    `error`, `value`.
//! 7. `run_config`: the FMU files, run names and each run's `CoSimConfig`; uses `format`,
//!    `value`.
//! 8. `study_check`: the `[study]` table's checks ([`Scenario::study`]); uses `format`,
//!    `variable_check`, `study_table`, `error`, `value`.
//! 9. `parse`: [`Scenario::parse`], [`Scenario::load`], [`Scenario::set_override`]; uses
//!    `format`, `source`, `study_check`, `error`, `value`.
//! 10. `model_check`: [`Scenario::check`] and the modelDescriptions; uses `format`,
//!     `variable_check`, `run_config`, `study_check`, `error`, `value`.
//! 11. `study_draws`: [`Scenario::study_draws`], [`Scenario::study_run`]; uses `format`,
//!     `model_check`, `study_check`, `variable_check`, `study_table`, `error`, `value`.

mod error;
mod format;
mod model_check;
mod parse;
mod run_config;
mod source;
mod study_check;
mod study_draws;
pub mod study_table;
mod value;
mod variable_check;

pub use error::{Location, ScenarioError, closest_name};
pub use format::{ConnectionSpec, Event, MetricsSpec, Scenario};
pub use value::ScalarValue;

#[cfg(test)]
mod tests;
