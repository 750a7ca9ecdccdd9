//! The CsiPmsmPlant FMI 3.0 FMU binary: the generic FMI 3.0 entry points bound to the plant model
//! (the same model and variable table as the FMI 2.0 binary of `fmus/plant`).
// The library is archived under the FMU's modelIdentifier, CsiPmsmPlant.
#![allow(non_snake_case)]

csifoc_fmi3::export_fmi3!(csifoc_model_plant::PlantModel);
