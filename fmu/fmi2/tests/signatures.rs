//! Every function [`fmi2_cs::export_fmu!`] exports has exactly the standard's C
//! signature: each is coerced to the function-pointer type `fmi-sys` generates from
//! the standard headers (`fmi2FunctionTypes.h`), which fails to compile on any
//! mismatch of an argument or return type. The macro expands the same way for every
//! model, so the test model here stands for GpDmp and the arm.

mod support;

use fmi_sys::fmi2 as std_fmi2;

mod ours {
    fmi2_cs::export_fmu!(crate::support::Integrator);
}

macro_rules! check_signatures {
    ($($name:ident => $ty:ident),* $(,)?) => {
        #[test]
        fn exported_functions_have_the_standard_signatures() {
            $(
                let pointer: std_fmi2::$ty = Some(ours::$name);
                assert!(pointer.is_some(), stringify!($name));
            )*
        }
    };
}

check_signatures! {
    fmi2GetTypesPlatform => fmi2GetTypesPlatformTYPE,
    fmi2GetVersion => fmi2GetVersionTYPE,
    fmi2SetDebugLogging => fmi2SetDebugLoggingTYPE,
    fmi2FreeInstance => fmi2FreeInstanceTYPE,
    fmi2SetupExperiment => fmi2SetupExperimentTYPE,
    fmi2EnterInitializationMode => fmi2EnterInitializationModeTYPE,
    fmi2ExitInitializationMode => fmi2ExitInitializationModeTYPE,
    fmi2Terminate => fmi2TerminateTYPE,
    fmi2Reset => fmi2ResetTYPE,
    fmi2GetReal => fmi2GetRealTYPE,
    fmi2GetInteger => fmi2GetIntegerTYPE,
    fmi2GetBoolean => fmi2GetBooleanTYPE,
    fmi2GetString => fmi2GetStringTYPE,
    fmi2SetReal => fmi2SetRealTYPE,
    fmi2SetInteger => fmi2SetIntegerTYPE,
    fmi2SetBoolean => fmi2SetBooleanTYPE,
    fmi2SetString => fmi2SetStringTYPE,
    fmi2GetFMUstate => fmi2GetFMUstateTYPE,
    fmi2SetFMUstate => fmi2SetFMUstateTYPE,
    fmi2FreeFMUstate => fmi2FreeFMUstateTYPE,
    fmi2SerializedFMUstateSize => fmi2SerializedFMUstateSizeTYPE,
    fmi2SerializeFMUstate => fmi2SerializeFMUstateTYPE,
    fmi2DeSerializeFMUstate => fmi2DeSerializeFMUstateTYPE,
    fmi2GetDirectionalDerivative => fmi2GetDirectionalDerivativeTYPE,
    fmi2SetRealInputDerivatives => fmi2SetRealInputDerivativesTYPE,
    fmi2GetRealOutputDerivatives => fmi2GetRealOutputDerivativesTYPE,
    fmi2DoStep => fmi2DoStepTYPE,
    fmi2CancelStep => fmi2CancelStepTYPE,
    fmi2GetStatus => fmi2GetStatusTYPE,
    fmi2GetRealStatus => fmi2GetRealStatusTYPE,
    fmi2GetIntegerStatus => fmi2GetIntegerStatusTYPE,
    fmi2GetBooleanStatus => fmi2GetBooleanStatusTYPE,
    fmi2GetStringStatus => fmi2GetStringStatusTYPE,
}

/// `fmi2Instantiate` takes `*const fmi2CallbackFunctions`, a struct each crate
/// declares itself: its other types are checked here against `fmi-sys`, the struct's
/// layout in the next test.
#[test]
fn instantiate_has_the_standard_signature() {
    use std_fmi2::{fmi2Boolean, fmi2Component, fmi2String, fmi2Type};
    type Instantiate = unsafe extern "C" fn(
        fmi2String,
        fmi2Type,
        fmi2String,
        fmi2String,
        *const fmi2_cs::ffi::fmi2CallbackFunctions,
        fmi2Boolean,
        fmi2Boolean,
    ) -> fmi2Component;
    let pointer: Option<Instantiate> = Some(ours::fmi2Instantiate);
    assert!(pointer.is_some());
}

#[test]
fn callback_struct_has_the_standard_layout() {
    use fmi2_cs::ffi::fmi2CallbackFunctions as Ours;
    use std::mem::{align_of, offset_of, size_of};
    use std_fmi2::fmi2CallbackFunctions as Std;
    assert_eq!(size_of::<Ours>(), size_of::<Std>());
    assert_eq!(align_of::<Ours>(), align_of::<Std>());
    assert_eq!(offset_of!(Ours, logger), offset_of!(Std, logger));
    assert_eq!(
        offset_of!(Ours, allocateMemory),
        offset_of!(Std, allocateMemory)
    );
    assert_eq!(offset_of!(Ours, freeMemory), offset_of!(Std, freeMemory));
    assert_eq!(
        offset_of!(Ours, componentEnvironment),
        offset_of!(Std, componentEnvironment)
    );
    assert_eq!(
        offset_of!(Ours, stepFinished),
        offset_of!(Std, stepFinished)
    );
}

/// The callback types are the standard's: the identity between them only compiles
/// if they are the same type.
#[test]
fn callback_types_are_the_standard_ones() {
    use fmi2_cs::ffi;
    let logger: fn(ffi::fmi2CallbackLogger) -> std_fmi2::fmi2CallbackLogger = |f| f;
    let allocate: fn(ffi::fmi2CallbackAllocateMemory) -> std_fmi2::fmi2CallbackAllocateMemory =
        |f| f;
    let free: fn(ffi::fmi2CallbackFreeMemory) -> std_fmi2::fmi2CallbackFreeMemory = |f| f;
    let finished: fn(ffi::fmi2StepFinished) -> std_fmi2::fmi2StepFinished = |f| f;
    assert!(
        logger(None).is_none()
            && allocate(None).is_none()
            && free(None).is_none()
            && finished(None).is_none()
    );
    assert_eq!(ffi::fmi2CoSimulation, std_fmi2::fmi2Type_fmi2CoSimulation);
    assert_eq!(ffi::fmi2Error, std_fmi2::fmi2Status_fmi2Error);
    assert_eq!(ffi::fmi2Discard, std_fmi2::fmi2Status_fmi2Discard);
    assert_eq!(
        ffi::fmi2LastSuccessfulTime,
        std_fmi2::fmi2StatusKind_fmi2LastSuccessfulTime
    );
    assert_eq!(ffi::fmi2Terminated, std_fmi2::fmi2StatusKind_fmi2Terminated);
}
