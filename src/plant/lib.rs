//! The CSI-fed PMSM drive plant of docs/design.md §2–3: diode rectifier (constant or 6-pulse) and
//! H-bridge, DC link, current-source inverter (averaged, or switched with space-vector
//! modulation), output filter, long cable (series or one π section), surface PMSM and pump
//! load with breakaway (a stick/slip regime), and the sensors of the measured outputs (gain
//! error and offset, noise, ADC). The averaged CSI is integrated with an exponential RK4 scheme that propagates the
//! linear filter/cable network exactly, the switched CSI with classic RK4 pieces cut at every
//! switching-segment boundary and rectifier kink; both resolve the stick/slip and diode events
//! inside their steps.
//!
//! Owns: the plant physics ([`Plant`], [`PlantParams`], [`PlantInputs`], [`PlantOutputs`],
//! [`CableModel`], [`PlantError`]), the parameter [`ranges`] and their validation.
//! Must not touch: FMI (value references, model descriptions, the C boundary — that is
//! `fmi2` and `models`), the controller, and any file outside `src/plant/`. Nothing here
//! logs; stepping allocates only when the internal step length changes (the network's
//! matrix exponentials are computed then and kept).
//!
//! Internally everything is in the stationary αβ frame (amplitude-invariant Clarke);
//! three-phase outputs are phase values obtained by the inverse Clarke transform.

#![forbid(unsafe_code)]

mod model;
mod network;
mod params;
mod sensors;
mod state;
mod switching;
#[cfg(test)]
mod tests;

pub use model::{Plant, PlantInputs, PlantOutputs};
pub use params::{CableModel, H_MAX_LIMIT, H_MAX_MIN, InverterModel, PlantError, PlantParams, RectifierModel, ranges};
