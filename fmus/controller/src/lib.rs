//! The CsiFocController FMU binary: the generic FMI 2.0 entry points bound to the controller model.
// The library name must equal the FMU's modelIdentifier.
#![allow(non_snake_case)]

csifoc_fmi2::export_fmi2!(csifoc_model_controller::ControllerModel);
