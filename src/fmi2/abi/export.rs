//! [`export_fmi2!`](crate::export_fmi2): the 34 `extern "C"` FMI 2.0 Co-Simulation symbols
//! of one model's cdylib, each forwarding to the generic function of this module's parent.
//!
//! Owns: the symbol names and C signatures. Must not touch: anything but the forwarding.

/// Export the FMI 2.0 Co-Simulation entry points of one model from a cdylib crate:
/// `csifoc_fmi2::export_fmi2!(csifoc_models::plant::PlantModel);`
#[macro_export]
macro_rules! export_fmi2 {
    ($model:ty) => {
        mod fmi2_exports {
            #![allow(non_snake_case, unused_imports, unsafe_code, clippy::missing_safety_doc)]
            use super::*;
            use std::ffi::{c_char, c_int};
            use $crate::abi::{
                self, Fmi2CallbackFunctions, Fmi2Component, Fmi2FmuState, Fmi2Status, Fmi2String, Fmi2ValueReference,
            };
            type M = $model;

            // All functions below forward their arguments unchanged to the generic
            // implementation in csifoc_fmi2::abi, whose contract is the FMI 2.0 standard that
            // the importer follows; each catches panics before returning.

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
                abi::TYPES_PLATFORM.as_ptr()
            }
            #[unsafe(no_mangle)]
            pub extern "C" fn fmi2GetVersion() -> *const c_char {
                abi::VERSION.as_ptr()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetDebugLogging(
                c: Fmi2Component,
                on: c_int,
                n: usize,
                cats: *const Fmi2String,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Instantiate(
                name: Fmi2String,
                ty: c_int,
                guid: Fmi2String,
                res: Fmi2String,
                f: *const Fmi2CallbackFunctions,
                visible: c_int,
                logging: c_int,
            ) -> Fmi2Component {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::instantiate::<M>(name, ty, guid, res, f, visible, logging) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeInstance(c: Fmi2Component) {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetupExperiment(
                c: Fmi2Component,
                td: c_int,
                tol: f64,
                t0: f64,
                sd: c_int,
                t1: f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::setup_experiment::<M>(c, td, tol, t0, sd, t1) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2EnterInitializationMode(c: Fmi2Component) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::enter_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2ExitInitializationMode(c: Fmi2Component) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::exit_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Terminate(c: Fmi2Component) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::terminate::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2Reset(c: Fmi2Component) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::reset::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut c_int,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut c_int,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *mut Fmi2String,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetReal(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_real::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetInteger(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const c_int,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_integer::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetBoolean(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const c_int,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_boolean::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetString(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                v: *const Fmi2String,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_string::<M>(c, vr, n, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetFMUstate(c: Fmi2Component, s: Fmi2FmuState) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2FreeFMUstate(c: Fmi2Component, s: *mut Fmi2FmuState) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
                c: Fmi2Component,
                s: Fmi2FmuState,
                size: *mut usize,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SerializeFMUstate(
                c: Fmi2Component,
                s: Fmi2FmuState,
                b: *mut c_char,
                size: usize,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::serialize_fmu_state::<M>(c, s, b, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
                c: Fmi2Component,
                b: *const c_char,
                size: usize,
                s: *mut Fmi2FmuState,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::deserialize_fmu_state::<M>(c, b, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
                c: Fmi2Component,
                u: *const Fmi2ValueReference,
                nu: usize,
                z: *const Fmi2ValueReference,
                nz: usize,
                dv: *const f64,
                dz: *mut f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_directional_derivative::<M>(c, u, nu, z, nz, dv, dz) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                order: *const c_int,
                v: *const f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::set_real_input_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
                c: Fmi2Component,
                vr: *const Fmi2ValueReference,
                n: usize,
                order: *const c_int,
                v: *mut f64,
            ) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_real_output_derivatives::<M>(c, vr, n, order, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2DoStep(c: Fmi2Component, t: f64, h: f64, no_prior: c_int) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::do_step::<M>(c, t, h, no_prior) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2CancelStep(c: Fmi2Component) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::cancel_step::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetRealStatus(c: Fmi2Component, k: c_int, v: *mut f64) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_real_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetIntegerStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_integer_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetBooleanStatus(c: Fmi2Component, k: c_int, v: *mut c_int) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_boolean_status::<M>(c, k, v) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi2GetStringStatus(c: Fmi2Component, k: c_int, v: *mut Fmi2String) -> Fmi2Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 2.0 standard the importer follows.
                unsafe { abi::get_string_status::<M>(c, k, v) }
            }
        }
    };
}
