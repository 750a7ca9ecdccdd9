//! [`export_fmi3!`](crate::export_fmi3): the 75 `extern "C"` symbols of fmi3Functions.h in
//! one model's cdylib — FMI 3.0 requires an FMU to export every function of the header, even
//! those of interface types and capabilities it does not offer — each forwarding to the
//! generic function of this module's parent (those not offered to `abi::unsupported`, which
//! returns `fmi3Error` with a log line saying why, or NULL for the other interface types'
//! instantiation functions).
//!
//! Owns: the symbol names and C signatures. Must not touch: anything but the forwarding.

/// The names of the functions [`export_fmi3!`](crate::export_fmi3) exports, sorted: what the
/// packager checks every FMI 3.0 binary against.
pub const FMI3_EXPORTS: [&str; 75] = [
    "fmi3ActivateModelPartition",
    "fmi3CompletedIntegratorStep",
    "fmi3DeserializeFMUState",
    "fmi3DoStep",
    "fmi3EnterConfigurationMode",
    "fmi3EnterContinuousTimeMode",
    "fmi3EnterEventMode",
    "fmi3EnterInitializationMode",
    "fmi3EnterStepMode",
    "fmi3EvaluateDiscreteStates",
    "fmi3ExitConfigurationMode",
    "fmi3ExitInitializationMode",
    "fmi3FreeFMUState",
    "fmi3FreeInstance",
    "fmi3GetAdjointDerivative",
    "fmi3GetBinary",
    "fmi3GetBoolean",
    "fmi3GetClock",
    "fmi3GetContinuousStateDerivatives",
    "fmi3GetContinuousStates",
    "fmi3GetDirectionalDerivative",
    "fmi3GetEventIndicators",
    "fmi3GetFMUState",
    "fmi3GetFloat32",
    "fmi3GetFloat64",
    "fmi3GetInt16",
    "fmi3GetInt32",
    "fmi3GetInt64",
    "fmi3GetInt8",
    "fmi3GetIntervalDecimal",
    "fmi3GetIntervalFraction",
    "fmi3GetNominalsOfContinuousStates",
    "fmi3GetNumberOfContinuousStates",
    "fmi3GetNumberOfEventIndicators",
    "fmi3GetNumberOfVariableDependencies",
    "fmi3GetOutputDerivatives",
    "fmi3GetShiftDecimal",
    "fmi3GetShiftFraction",
    "fmi3GetString",
    "fmi3GetUInt16",
    "fmi3GetUInt32",
    "fmi3GetUInt64",
    "fmi3GetUInt8",
    "fmi3GetVariableDependencies",
    "fmi3GetVersion",
    "fmi3InstantiateCoSimulation",
    "fmi3InstantiateModelExchange",
    "fmi3InstantiateScheduledExecution",
    "fmi3Reset",
    "fmi3SerializeFMUState",
    "fmi3SerializedFMUStateSize",
    "fmi3SetBinary",
    "fmi3SetBoolean",
    "fmi3SetClock",
    "fmi3SetContinuousStates",
    "fmi3SetDebugLogging",
    "fmi3SetFMUState",
    "fmi3SetFloat32",
    "fmi3SetFloat64",
    "fmi3SetInt16",
    "fmi3SetInt32",
    "fmi3SetInt64",
    "fmi3SetInt8",
    "fmi3SetIntervalDecimal",
    "fmi3SetIntervalFraction",
    "fmi3SetShiftDecimal",
    "fmi3SetShiftFraction",
    "fmi3SetString",
    "fmi3SetTime",
    "fmi3SetUInt16",
    "fmi3SetUInt32",
    "fmi3SetUInt64",
    "fmi3SetUInt8",
    "fmi3Terminate",
    "fmi3UpdateDiscreteStates",
];

/// Export the FMI 3.0 Co-Simulation entry points of one model from a cdylib crate:
/// `csifoc_fmi3::export_fmi3!(csifoc_model_plant::PlantModel);`
#[macro_export]
macro_rules! export_fmi3 {
    ($model:ty) => {
        mod fmi3_exports {
            #![allow(
                non_snake_case,
                unused_imports,
                unused_variables,
                unsafe_code,
                clippy::missing_safety_doc,
                clippy::too_many_arguments
            )]
            use super::*;
            use std::ffi::c_char;
            use $crate::abi::{
                self, Fmi3Binary, Fmi3Boolean, Fmi3Byte, Fmi3Clock, Fmi3Enum, Fmi3FmuState, Fmi3Instance,
                Fmi3InstanceEnvironment, Fmi3LogMessageCallback, Fmi3Status, Fmi3String, Fmi3UnusedCallback,
                Fmi3ValueReference,
            };
            type M = $model;

            // All functions below forward their arguments unchanged to the generic
            // implementation in csifoc_fmi3::abi, whose contract is the FMI 3.0 standard that
            // the importer follows; each catches panics before returning.

            #[unsafe(no_mangle)]
            pub extern "C" fn fmi3GetVersion() -> *const c_char {
                abi::VERSION.as_ptr()
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetDebugLogging(
                c: Fmi3Instance,
                on: Fmi3Boolean,
                n: usize,
                cats: *const Fmi3String,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::set_debug_logging::<M>(c, on, n, cats) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateModelExchange(
                name: Fmi3String,
                token: Fmi3String,
                res: Fmi3String,
                visible: Fmi3Boolean,
                logging: Fmi3Boolean,
                env: Fmi3InstanceEnvironment,
                log: Option<Fmi3LogMessageCallback>,
            ) -> Fmi3Instance {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::instantiate_model_exchange::<M>(env, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateCoSimulation(
                name: Fmi3String,
                token: Fmi3String,
                res: Fmi3String,
                visible: Fmi3Boolean,
                logging: Fmi3Boolean,
                event_mode: Fmi3Boolean,
                early: Fmi3Boolean,
                required: *const Fmi3ValueReference,
                n_required: usize,
                env: Fmi3InstanceEnvironment,
                log: Option<Fmi3LogMessageCallback>,
                update: Fmi3UnusedCallback,
            ) -> Fmi3Instance {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe {
                    abi::instantiate_co_simulation::<M>(
                        name, token, res, visible, logging, event_mode, early, required, n_required, env, log, update,
                    )
                }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3InstantiateScheduledExecution(
                name: Fmi3String,
                token: Fmi3String,
                res: Fmi3String,
                visible: Fmi3Boolean,
                logging: Fmi3Boolean,
                env: Fmi3InstanceEnvironment,
                log: Option<Fmi3LogMessageCallback>,
                clock_update: Fmi3UnusedCallback,
                lock: Fmi3UnusedCallback,
                unlock: Fmi3UnusedCallback,
            ) -> Fmi3Instance {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::instantiate_scheduled_execution::<M>(env, log) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeInstance(c: Fmi3Instance) {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::free_instance::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterInitializationMode(
                c: Fmi3Instance,
                td: Fmi3Boolean,
                tol: f64,
                t0: f64,
                sd: Fmi3Boolean,
                t1: f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::enter_initialization_mode::<M>(c, td, tol, t0, sd, t1) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitInitializationMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::exit_initialization_mode::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterEventMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3EnterEventMode", abi::why::EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Terminate(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::terminate::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3Reset(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::reset::<M>(c) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut f32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Float32", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFloat64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut f64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::get_float64::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt8(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut i8,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Int8", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt8(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut u8,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "UInt8", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt16(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut i16,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Int16", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt16(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut u16,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "UInt16", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut i32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::get_int32::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut u32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "UInt32", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetInt64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut i64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Int64", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetUInt64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut u64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "UInt64", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBoolean(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut Fmi3Boolean,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::get_boolean::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetString(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut Fmi3String,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "String", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetBinary(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                sizes: *mut usize,
                v: *mut Fmi3Binary,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Binary", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetClock(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *mut Fmi3Clock,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, false, "Clock", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const f32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Float32", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFloat64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const f64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::set_float64::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt8(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const i8,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Int8", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt8(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const u8,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "UInt8", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt16(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const i16,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Int16", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt16(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const u16,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "UInt16", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const i32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::set_int32::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt32(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const u32,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "UInt32", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetInt64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const i64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Int64", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetUInt64(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const u64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "UInt64", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBoolean(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const Fmi3Boolean,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::set_boolean::<M>(c, vr, n, v, nv) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetString(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const Fmi3String,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "String", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetBinary(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                sizes: *const usize,
                v: *const Fmi3Binary,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Binary", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetClock(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                v: *const Fmi3Clock,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::other_type::<M>(c, true, "Clock", vr, n) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfVariableDependencies(
                c: Fmi3Instance,
                vr: Fmi3ValueReference,
                n: *mut usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetNumberOfVariableDependencies", abi::why::DEPENDENCIES) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetVariableDependencies(
                c: Fmi3Instance,
                dependent: Fmi3ValueReference,
                element_dependent: *mut usize,
                independents: *mut Fmi3ValueReference,
                element_independents: *mut usize,
                kinds: *mut Fmi3Enum,
                n: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetVariableDependencies", abi::why::DEPENDENCIES) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetFMUState(c: Fmi3Instance, s: *mut Fmi3FmuState) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::get_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetFMUState(c: Fmi3Instance, s: Fmi3FmuState) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::set_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3FreeFMUState(c: Fmi3Instance, s: *mut Fmi3FmuState) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::free_fmu_state::<M>(c, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializedFMUStateSize(
                c: Fmi3Instance,
                s: Fmi3FmuState,
                size: *mut usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::serialized_fmu_state_size::<M>(c, s, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SerializeFMUState(
                c: Fmi3Instance,
                s: Fmi3FmuState,
                b: *mut Fmi3Byte,
                size: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::serialize_fmu_state::<M>(c, s, b, size) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DeserializeFMUState(
                c: Fmi3Instance,
                b: *const Fmi3Byte,
                size: usize,
                s: *mut Fmi3FmuState,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::deserialize_fmu_state::<M>(c, b, size, s) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetDirectionalDerivative(
                c: Fmi3Instance,
                unknowns: *const Fmi3ValueReference,
                n_unknowns: usize,
                knowns: *const Fmi3ValueReference,
                n_knowns: usize,
                seed: *const f64,
                n_seed: usize,
                sensitivity: *mut f64,
                n_sensitivity: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetDirectionalDerivative", abi::why::DERIVATIVES) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetAdjointDerivative(
                c: Fmi3Instance,
                unknowns: *const Fmi3ValueReference,
                n_unknowns: usize,
                knowns: *const Fmi3ValueReference,
                n_knowns: usize,
                seed: *const f64,
                n_seed: usize,
                sensitivity: *mut f64,
                n_sensitivity: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetAdjointDerivative", abi::why::DERIVATIVES) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3EnterConfigurationMode", abi::why::CONFIGURATION) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ExitConfigurationMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3ExitConfigurationMode", abi::why::CONFIGURATION) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalDecimal(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                intervals: *mut f64,
                qualifiers: *mut Fmi3Enum,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetIntervalDecimal", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetIntervalFraction(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                counters: *mut u64,
                resolutions: *mut u64,
                qualifiers: *mut Fmi3Enum,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetIntervalFraction", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftDecimal(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                shifts: *mut f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetShiftDecimal", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetShiftFraction(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                counters: *mut u64,
                resolutions: *mut u64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetShiftFraction", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalDecimal(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                intervals: *const f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetIntervalDecimal", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetIntervalFraction(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                counters: *const u64,
                resolutions: *const u64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetIntervalFraction", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftDecimal(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                shifts: *const f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetShiftDecimal", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetShiftFraction(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                counters: *const u64,
                resolutions: *const u64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetShiftFraction", abi::why::CLOCKS) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EvaluateDiscreteStates(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3EvaluateDiscreteStates", abi::why::EVALUATE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3UpdateDiscreteStates(
                c: Fmi3Instance,
                needs_update: *mut Fmi3Boolean,
                terminate: *mut Fmi3Boolean,
                nominals_changed: *mut Fmi3Boolean,
                values_changed: *mut Fmi3Boolean,
                next_defined: *mut Fmi3Boolean,
                next: *mut f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3UpdateDiscreteStates", abi::why::EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterContinuousTimeMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3EnterContinuousTimeMode", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3CompletedIntegratorStep(
                c: Fmi3Instance,
                no_prior: Fmi3Boolean,
                enter_event_mode: *mut Fmi3Boolean,
                terminate: *mut Fmi3Boolean,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3CompletedIntegratorStep", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetTime(c: Fmi3Instance, t: f64) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetTime", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3SetContinuousStates(c: Fmi3Instance, x: *const f64, n: usize) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3SetContinuousStates", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStateDerivatives(
                c: Fmi3Instance,
                x: *mut f64,
                n: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetContinuousStateDerivatives", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetEventIndicators(c: Fmi3Instance, x: *mut f64, n: usize) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetEventIndicators", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetContinuousStates(c: Fmi3Instance, x: *mut f64, n: usize) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetContinuousStates", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNominalsOfContinuousStates(
                c: Fmi3Instance,
                x: *mut f64,
                n: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetNominalsOfContinuousStates", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfEventIndicators(c: Fmi3Instance, n: *mut usize) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetNumberOfEventIndicators", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetNumberOfContinuousStates(c: Fmi3Instance, n: *mut usize) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetNumberOfContinuousStates", abi::why::MODEL_EXCHANGE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3EnterStepMode(c: Fmi3Instance) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3EnterStepMode", abi::why::EVENT_MODE) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3GetOutputDerivatives(
                c: Fmi3Instance,
                vr: *const Fmi3ValueReference,
                n: usize,
                orders: *const i32,
                v: *mut f64,
                nv: usize,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3GetOutputDerivatives", abi::why::OUTPUT_DERIVATIVES) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3DoStep(
                c: Fmi3Instance,
                t: f64,
                h: f64,
                no_prior: Fmi3Boolean,
                event: *mut Fmi3Boolean,
                terminate: *mut Fmi3Boolean,
                early: *mut Fmi3Boolean,
                last: *mut f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::do_step::<M>(c, t, h, no_prior, event, terminate, early, last) }
            }
            #[unsafe(no_mangle)]
            pub unsafe extern "C" fn fmi3ActivateModelPartition(
                c: Fmi3Instance,
                clock: Fmi3ValueReference,
                t: f64,
            ) -> Fmi3Status {
                // SAFETY: forwarded unchanged; the contract is the FMI 3.0 standard the importer follows.
                unsafe { abi::unsupported::<M>(c, "fmi3ActivateModelPartition", abi::why::SCHEDULED_EXECUTION) }
            }
        }
    };
}
