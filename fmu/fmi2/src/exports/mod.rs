//! The FMI 2.0 Co-Simulation C API (FMI 2.0 §2.1, §4.2), generic over the model.
//!
//! Each function here takes the standard's C arguments and the model type `M`;
//! [`export_fmu!`](crate::export_fmu) exports one `#[no_mangle]` function per
//! standard name that calls it, once per cdylib. Each converts the C arguments, then
//! calls the safe [`Instance`] inside `catch_unwind`, so that no panic ever unwinds
//! into the importer. The checks that several functions share live in one helper
//! each; the functions whose C signatures differ only by the value type are written
//! once, as macros. This module (with its children `values`, the getters and setters,
//! and `state`, the FMU-state functions) and `logger.rs` hold all the unsafe code of
//! an FMU.

#![allow(non_snake_case)]

use std::any::Any;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

use crate::ffi::*;
use crate::instance::{Instance, SavedState};
use crate::logger::Logger;
use crate::model::{LogCategory, Model, ValueType};
use crate::resource::resource_path;

mod state;
mod values;

pub use state::*;
pub use values::*;

fn panic_message(payload: &(dyn Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "unknown panic".to_owned())
}

/// Runs `body` on the instance behind `c`; a null instance is `fmi2Error`, a panic
/// poisons the instance and is `fmi2Fatal`.
///
/// # Safety
/// `c` is null or a pointer returned by `fmi2Instantiate` and not yet freed.
pub unsafe fn with_instance<M: Model>(
    function: &str,
    c: fmi2Component,
    body: impl FnOnce(&mut Instance<M>) -> fmi2Status,
) -> fmi2Status {
    let instance = c.cast::<Instance<M>>();
    if instance.is_null() {
        return fmi2Error;
    }
    // SAFETY: by the caller's contract `instance` points to a live instance, and the
    // importer does not call into one instance from two threads at once.
    match catch_unwind(AssertUnwindSafe(|| body(unsafe { &mut *instance }))) {
        Ok(status) => status,
        Err(payload) => {
            let message = panic_message(payload.as_ref());
            // The closure's borrow ended with the unwind.
            let _ = catch_unwind(AssertUnwindSafe(|| {
                unsafe { &mut *instance }.poison(function, &message);
            }));
            fmi2Fatal
        }
    }
}

/// A call this FMU always refuses with `fmi2Error` and `message`.
///
/// # Safety
/// `c` is null or a live instance.
unsafe fn refuse_always<M: Model>(function: &str, c: fmi2Component, message: &str) -> fmi2Status {
    unsafe {
        with_instance::<M>(function, c, |instance| {
            instance.refuse(function, fmi2Error, message)
        })
    }
}

/// A slice from a C array; `None` if the pointer is null while `n > 0`.
///
/// # Safety
/// `data` is null or points to `n` valid elements.
unsafe fn slice<'a, T>(data: *const T, n: usize) -> Option<&'a [T]> {
    if n == 0 {
        Some(&[])
    } else if data.is_null() {
        None
    } else {
        // SAFETY: non-null and, by the caller's contract, `n` elements long.
        Some(unsafe { std::slice::from_raw_parts(data, n) })
    }
}

/// # Safety
/// `s` is null or a NUL-terminated string.
unsafe fn string<'a>(s: fmi2String) -> Option<&'a str> {
    if s.is_null() {
        None
    } else {
        // SAFETY: non-null and NUL-terminated by the caller's contract.
        unsafe { CStr::from_ptr(s) }.to_str().ok()
    }
}

/// Every string of a C array of strings; `None` if one is NULL or not UTF-8.
///
/// # Safety
/// Each pointer is null or a NUL-terminated string.
unsafe fn strings<'a>(pointers: &[fmi2String]) -> Option<Vec<&'a str>> {
    // SAFETY: passed on from the caller's contract.
    pointers.iter().map(|&p| unsafe { string(p) }).collect()
}

fn null_argument<M: Model>(instance: &Instance<M>, function: &str, what: &str) -> fmi2Status {
    instance.refuse(
        function,
        fmi2Error,
        &format!("{what} is NULL or not valid UTF-8"),
    )
}

/// # Safety
/// A valid `fmi2GetTypesPlatform` call (FMI 2.0 §2.1.4).
pub unsafe fn get_types_platform<M: Model>() -> *const c_char {
    c"default".as_ptr()
}

/// # Safety
/// A valid `fmi2GetVersion` call (FMI 2.0 §2.1.4).
pub unsafe fn get_version<M: Model>() -> *const c_char {
    c"2.0".as_ptr()
}
/// Creates an instance; NULL (with a log line) for a wrong GUID or fmuType, an
/// unusable resource location, or a failed model.
///
/// # Safety
/// Arguments as FMI 2.0 §2.1.5 prescribes: valid strings, `functions` valid.
pub unsafe fn instantiate<M: Model>(
    instanceName: fmi2String,
    fmuType: fmi2Type,
    fmuGUID: fmi2String,
    fmuResourceLocation: fmi2String,
    functions: *const fmi2CallbackFunctions,
    _visible: fmi2Boolean,
    loggingOn: fmi2Boolean,
) -> fmi2Component {
    if functions.is_null() {
        return ptr::null_mut();
    }
    // SAFETY: checked non-null; the importer keeps it valid for the call.
    let functions = unsafe { *functions };
    // SAFETY: strings from the importer, NUL-terminated or null.
    let (name, guid, location) = unsafe {
        (
            string(instanceName),
            string(fmuGUID),
            string(fmuResourceLocation),
        )
    };
    let name_for_log = name.unwrap_or("");
    let fail = |message: String| {
        Logger::log_unfiltered(
            functions.logger,
            functions.componentEnvironment,
            name_for_log,
            fmi2Error,
            LogCategory::StatusError,
            &format!("fmi2Instantiate: {message}"),
        );
        ptr::null_mut()
    };
    let result = catch_unwind(AssertUnwindSafe(|| {
        let Some(name) = name.filter(|n| !n.is_empty()) else {
            return fail("instanceName is NULL or empty".to_owned());
        };
        if fmuType != fmi2CoSimulation {
            return fail(format!(
                "fmuType {fmuType} is not supported: this FMU is Co-Simulation only"
            ));
        }
        let expected = M::guid();
        if guid != Some(expected.as_str()) {
            return fail(format!(
                "GUID {guid:?} does not match this FMU's GUID {expected}"
            ));
        }
        let resources = match location.filter(|l| !l.is_empty()) {
            None => None,
            Some(location) => match resource_path(location) {
                Ok(path) if path.is_dir() => Some(path),
                Ok(path) => {
                    return fail(format!("resource folder {} does not exist", path.display()));
                }
                Err(error) => return fail(error.to_string()),
            },
        };
        let logger = Logger::new(
            functions.logger,
            functions.componentEnvironment,
            name,
            loggingOn != fmi2False,
        );
        match Instance::<M>::new(logger, resources.as_deref()) {
            Ok(instance) => Box::into_raw(Box::new(instance)).cast(),
            Err(failure) => fail(failure.message),
        }
    }));
    result.unwrap_or_else(|payload| {
        fail(format!(
            "internal error (panic): {}",
            panic_message(payload.as_ref())
        ))
    })
}

/// # Safety
/// `c` is null or a live instance; it must not be used afterwards.
pub unsafe fn free_instance<M: Model>(c: fmi2Component) {
    if !c.is_null() {
        // SAFETY: created by Box::into_raw in fmi2Instantiate and freed only here.
        let instance = unsafe { Box::from_raw(c.cast::<Instance<M>>()) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(instance)));
    }
}

/// # Safety
/// `c` is a live instance; `categories` points to `nCategories` strings.
pub unsafe fn set_debug_logging<M: Model>(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    unsafe {
        with_instance::<M>(F, c, |instance| {
            let Some(pointers) = slice(categories, nCategories) else {
                return null_argument(instance, F, "categories");
            };
            let Some(names) = strings(pointers) else {
                return null_argument(instance, F, "a category name");
            };
            let unknown = instance
                .logger_mut()
                .configure(loggingOn != fmi2False, &names);
            if unknown.is_empty() {
                fmi2OK
            } else {
                instance.refuse(
                    F,
                    fmi2Warning,
                    &format!("unknown log categories {unknown:?} ignored"),
                )
            }
        })
    }
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn setup_experiment<M: Model>(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance::<M>("fmi2SetupExperiment", c, |instance| {
            instance.setup_experiment(startTime)
        })
    }
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn enter_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<M>(
            "fmi2EnterInitializationMode",
            c,
            Instance::<M>::enter_initialization_mode,
        )
    }
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn exit_initialization_mode<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance::<M>(
            "fmi2ExitInitializationMode",
            c,
            Instance::<M>::exit_initialization_mode,
        )
    }
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn terminate<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>("fmi2Terminate", c, Instance::<M>::terminate) }
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn reset<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance::<M>("fmi2Reset", c, Instance::<M>::reset) }
}

/// Steps are synchronous, so there is never a step to cancel.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn cancel_step<M: Model>(c: fmi2Component) -> fmi2Status {
    unsafe {
        refuse_always::<M>(
            "fmi2CancelStep",
            c,
            "illegal call sequence: no asynchronous step is in progress",
        )
    }
}

/// `fmi2Get*Status` (FMI 2.0 §2.1.4 and §4.2.3): after the state and null checks,
/// `answer` gives the value of the status kind, or the message of an `fmi2Discard`.
///
/// # Safety
/// `c` is a live instance; `value` valid.
unsafe fn get_status<M: Model, T>(
    function: &str,
    c: fmi2Component,
    value: *mut T,
    answer: impl FnOnce(&Instance<M>) -> Result<T, StatusUnavailable>,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(function, c, |instance| {
            if let Err(status) = instance.check_status_query(function) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, function, "value");
            }
            match answer(instance) {
                Ok(status_value) => {
                    *value = status_value;
                    fmi2OK
                }
                Err(why) => instance.refuse(function, fmi2Discard, &why.to_string()),
            }
        })
    }
}

/// Why a status kind has no value here (the query answers `fmi2Discard`).
#[derive(Debug, thiserror::Error)]
enum StatusUnavailable {
    /// A status kind of a pending asynchronous step.
    #[error("status kind {0} is not available: steps are never pending")]
    NeverPending(fmi2StatusKind),
    /// A status kind of another type, or none; `of` is "a Real", "an Integer", ...
    #[error("status kind {kind} is not {of} status")]
    OtherType {
        kind: fmi2StatusKind,
        of: &'static str,
    },
}

/// `fmi2Get<Type>Status`, with `answer` run on the instance and the status kind `s`.
macro_rules! get_status_kind {
    ($($(#[$doc:meta])* $fn_name:ident, $name:literal: $c:ty, |$instance:pat_param, $s:ident| $answer:expr;)*) => {$(
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is a live instance; `value` valid.
        pub unsafe fn $fn_name<M: Model>(
            c: fmi2Component,
            $s: fmi2StatusKind,
            value: *mut $c,
        ) -> fmi2Status {
            unsafe { get_status::<M, _>($name, c, value, |$instance| $answer) }
        }
    )*};
}

get_status_kind! {
    /// `fmi2DoStepStatus` only exists while an asynchronous step is pending: never here.
    get_status_value, "fmi2GetStatus": fmi2Status, |_, s| Err(StatusUnavailable::NeverPending(s));
    /// `fmi2LastSuccessfulTime`: the time reached by the last step.
    get_real_status, "fmi2GetRealStatus": fmi2Real, |instance, s| if s == fmi2LastSuccessfulTime {
        Ok(instance.time())
    } else {
        Err(StatusUnavailable::OtherType { kind: s, of: "a Real" })
    };
    /// No Integer status kind exists in FMI 2.0.
    get_integer_status, "fmi2GetIntegerStatus": fmi2Integer,
        |_, s| Err(StatusUnavailable::OtherType { kind: s, of: "an Integer" });
    /// `fmi2Terminated`: this slave never asks the master to stop.
    get_boolean_status, "fmi2GetBooleanStatus": fmi2Boolean, |_, s| if s == fmi2Terminated {
        Ok(fmi2False)
    } else {
        Err(StatusUnavailable::OtherType { kind: s, of: "a Boolean" })
    };
    /// `fmi2PendingStatus` only exists while an asynchronous step is pending: never here.
    get_string_status, "fmi2GetStringStatus": fmi2String, |_, s| Err(StatusUnavailable::NeverPending(s));
}

/// # Safety
/// `c` is a live instance.
pub unsafe fn do_step<M: Model>(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with_instance::<M>("fmi2DoStep", c, |instance| {
            instance.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

/// Exports the 34 FMI 2.0 Co-Simulation functions (FMI 2.0 §2.1, §4.2) for one model
/// type, as unmangled `extern "C"` functions in the module where it is called. Call it
/// once per cdylib: the symbols' names are the standard's, so two calls collide.
///
/// ```ignore
/// fmi2_cs::export_fmu!(crate::learner::Learner);
/// ```
#[macro_export]
macro_rules! export_fmu {
    ($model:ty) => {
        $crate::export_fmu! { @each $model;
            fmi2GetTypesPlatform = get_types_platform() -> *const ::std::ffi::c_char;
            fmi2GetVersion = get_version() -> *const ::std::ffi::c_char;
            fmi2SetDebugLogging = set_debug_logging(
                c: $crate::ffi::fmi2Component, logging_on: $crate::ffi::fmi2Boolean,
                n_categories: usize, categories: *const $crate::ffi::fmi2String,
            ) -> $crate::ffi::fmi2Status;
            fmi2Instantiate = instantiate(
                instance_name: $crate::ffi::fmi2String, fmu_type: $crate::ffi::fmi2Type,
                fmu_guid: $crate::ffi::fmi2String, fmu_resource_location: $crate::ffi::fmi2String,
                functions: *const $crate::ffi::fmi2CallbackFunctions,
                visible: $crate::ffi::fmi2Boolean, logging_on: $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Component;
            fmi2FreeInstance = free_instance(c: $crate::ffi::fmi2Component);
            fmi2SetupExperiment = setup_experiment(
                c: $crate::ffi::fmi2Component, tolerance_defined: $crate::ffi::fmi2Boolean,
                tolerance: $crate::ffi::fmi2Real, start_time: $crate::ffi::fmi2Real,
                stop_time_defined: $crate::ffi::fmi2Boolean, stop_time: $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2EnterInitializationMode = enter_initialization_mode(
                c: $crate::ffi::fmi2Component,
            ) -> $crate::ffi::fmi2Status;
            fmi2ExitInitializationMode = exit_initialization_mode(
                c: $crate::ffi::fmi2Component,
            ) -> $crate::ffi::fmi2Status;
            fmi2Terminate = terminate(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status;
            fmi2Reset = reset(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status;
            fmi2GetReal = get_real(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetInteger = get_integer(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *mut $crate::ffi::fmi2Integer,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetBoolean = get_boolean(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *mut $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetString = get_string(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *mut $crate::ffi::fmi2String,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetReal = set_real(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *const $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetInteger = set_integer(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *const $crate::ffi::fmi2Integer,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetBoolean = set_boolean(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *const $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetString = set_string(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, value: *const $crate::ffi::fmi2String,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetFMUstate = get_fmu_state(
                c: $crate::ffi::fmi2Component, state: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetFMUstate = set_fmu_state(
                c: $crate::ffi::fmi2Component, state: $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status;
            fmi2FreeFMUstate = free_fmu_state(
                c: $crate::ffi::fmi2Component, state: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status;
            fmi2SerializedFMUstateSize = serialized_fmu_state_size(
                c: $crate::ffi::fmi2Component, state: $crate::ffi::fmi2FMUstate, size: *mut usize,
            ) -> $crate::ffi::fmi2Status;
            fmi2SerializeFMUstate = serialize_fmu_state(
                c: $crate::ffi::fmi2Component, state: $crate::ffi::fmi2FMUstate,
                serialized_state: *mut $crate::ffi::fmi2Byte, size: usize,
            ) -> $crate::ffi::fmi2Status;
            fmi2DeSerializeFMUstate = deserialize_fmu_state(
                c: $crate::ffi::fmi2Component, serialized_state: *const $crate::ffi::fmi2Byte,
                size: usize, state: *mut $crate::ffi::fmi2FMUstate,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetDirectionalDerivative = get_directional_derivative(
                c: $crate::ffi::fmi2Component, v_unknown_ref: *const $crate::ffi::fmi2ValueReference,
                n_unknown: usize, v_known_ref: *const $crate::ffi::fmi2ValueReference,
                n_known: usize, dv_known: *const $crate::ffi::fmi2Real,
                dv_unknown: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2SetRealInputDerivatives = set_real_input_derivatives(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, order: *const $crate::ffi::fmi2Integer,
                value: *const $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetRealOutputDerivatives = get_real_output_derivatives(
                c: $crate::ffi::fmi2Component, vr: *const $crate::ffi::fmi2ValueReference,
                nvr: usize, order: *const $crate::ffi::fmi2Integer,
                value: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2DoStep = do_step(
                c: $crate::ffi::fmi2Component, current_communication_point: $crate::ffi::fmi2Real,
                communication_step_size: $crate::ffi::fmi2Real,
                no_set_fmu_state_prior_to_current_point: $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Status;
            fmi2CancelStep = cancel_step(c: $crate::ffi::fmi2Component) -> $crate::ffi::fmi2Status;
            fmi2GetStatus = get_status_value(
                c: $crate::ffi::fmi2Component, kind: $crate::ffi::fmi2StatusKind,
                value: *mut $crate::ffi::fmi2Status,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetRealStatus = get_real_status(
                c: $crate::ffi::fmi2Component, kind: $crate::ffi::fmi2StatusKind,
                value: *mut $crate::ffi::fmi2Real,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetIntegerStatus = get_integer_status(
                c: $crate::ffi::fmi2Component, kind: $crate::ffi::fmi2StatusKind,
                value: *mut $crate::ffi::fmi2Integer,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetBooleanStatus = get_boolean_status(
                c: $crate::ffi::fmi2Component, kind: $crate::ffi::fmi2StatusKind,
                value: *mut $crate::ffi::fmi2Boolean,
            ) -> $crate::ffi::fmi2Status;
            fmi2GetStringStatus = get_string_status(
                c: $crate::ffi::fmi2Component, kind: $crate::ffi::fmi2StatusKind,
                value: *mut $crate::ffi::fmi2String,
            ) -> $crate::ffi::fmi2Status;
        }
    };
    (@each $model:ty; $($name:ident = $inner:ident($($arg:ident: $t:ty),* $(,)?) $(-> $ret:ty)?;)*) => {$(
        #[doc = concat!("`", stringify!($name), "` (FMI 2.0 §2.1, §4.2) for this FMU's model.")]
        ///
        /// # Safety
        /// The arguments are as the FMI 2.0 standard prescribes for this function.
        #[allow(non_snake_case)]
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name($($arg: $t),*) $(-> $ret)? {
            unsafe { $crate::exports::$inner::<$model>($($arg),*) }
        }
    )*};
}
