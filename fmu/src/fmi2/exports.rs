//! The FMI 2.0 Co-Simulation C API exported from the cdylib (FMI 2.0 §2.1, §4.2).
//!
//! Each function converts the C arguments, then calls the safe [`Instance`] inside
//! `catch_unwind`, so that no panic ever unwinds into the importer (DESIGN.md §5).
//! This file and `logger.rs` hold all the unsafe code of the crate.

#![allow(non_snake_case)]

use std::any::Any;
use std::ffi::{CStr, c_char};
use std::panic::{AssertUnwindSafe, catch_unwind};
use std::ptr;

use super::ffi::*;
use super::instance::{Instance, SavedState};
use super::logger::Logger;
use super::model::{LogCategory, Model, ValueType};
use super::resource::resource_path;
use crate::learner::Learner;

/// The model this cdylib exports.
type Exported = Instance<Learner>;
type State = SavedState<Learner>;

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
/// `c` is null or a pointer returned by [`fmi2Instantiate`] and not yet freed.
unsafe fn with_instance(
    function: &str,
    c: fmi2Component,
    body: impl FnOnce(&mut Exported) -> fmi2Status,
) -> fmi2Status {
    let instance = c.cast::<Exported>();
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
                unsafe { &mut *instance }.poison(function, &message)
            }));
            fmi2Fatal
        }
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

fn null_argument(instance: &Exported, function: &str, what: &str) -> fmi2Status {
    instance.refuse(
        function,
        fmi2Error,
        &format!("{what} is NULL or not valid UTF-8"),
    )
}

/// # Safety
/// A valid `fmi2GetTypesPlatform` call (FMI 2.0 §2.1.4).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetTypesPlatform() -> *const c_char {
    c"default".as_ptr()
}

/// # Safety
/// A valid `fmi2GetVersion` call (FMI 2.0 §2.1.4).
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetVersion() -> *const c_char {
    c"2.0".as_ptr()
}

/// Creates an instance; NULL (with a log line) for a wrong GUID or fmuType, an
/// unusable resource location, or a failed model.
///
/// # Safety
/// Arguments as FMI 2.0 §2.1.5 prescribes: valid strings, `functions` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Instantiate(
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
        let expected = Learner::guid();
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
        match Exported::new(logger, resources.as_deref()) {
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
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeInstance(c: fmi2Component) {
    if !c.is_null() {
        // SAFETY: created by Box::into_raw in fmi2Instantiate and freed only here.
        let instance = unsafe { Box::from_raw(c.cast::<Exported>()) };
        let _ = catch_unwind(AssertUnwindSafe(move || drop(instance)));
    }
}

/// # Safety
/// `c` is a live instance; `categories` points to `nCategories` strings.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetDebugLogging(
    c: fmi2Component,
    loggingOn: fmi2Boolean,
    nCategories: usize,
    categories: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetDebugLogging";
    unsafe {
        with_instance(F, c, |instance| {
            let Some(pointers) = slice(categories, nCategories) else {
                return null_argument(instance, F, "categories");
            };
            let Some(names) = pointers
                .iter()
                .map(|&p| string(p))
                .collect::<Option<Vec<_>>>()
            else {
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
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetupExperiment(
    c: fmi2Component,
    _toleranceDefined: fmi2Boolean,
    _tolerance: fmi2Real,
    startTime: fmi2Real,
    _stopTimeDefined: fmi2Boolean,
    _stopTime: fmi2Real,
) -> fmi2Status {
    unsafe {
        with_instance("fmi2SetupExperiment", c, |instance| {
            instance.setup_experiment(startTime)
        })
    }
}

/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2EnterInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance(
            "fmi2EnterInitializationMode",
            c,
            Exported::enter_initialization_mode,
        )
    }
}

/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2ExitInitializationMode(c: fmi2Component) -> fmi2Status {
    unsafe {
        with_instance(
            "fmi2ExitInitializationMode",
            c,
            Exported::exit_initialization_mode,
        )
    }
}

/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Terminate(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance("fmi2Terminate", c, Exported::terminate) }
}

/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2Reset(c: fmi2Component) -> fmi2Status {
    unsafe { with_instance("fmi2Reset", c, Exported::reset) }
}

/// Reads values of one type into the C array `value`.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
unsafe fn get_values<C>(
    function: &'static str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut C,
    value_type: ValueType,
    read: impl Fn(&Learner, <Learner as Model>::Id) -> C,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
            let Some(vrs) = slice(vr, nvr) else {
                return null_argument(instance, function, "vr");
            };
            if nvr > 0 && value.is_null() {
                return null_argument(instance, function, "value");
            }
            match instance.get(function, value_type, vrs, read) {
                Ok(values) => {
                    for (i, v) in values.into_iter().enumerate() {
                        // SAFETY: `value` holds `nvr` elements by contract.
                        *value.add(i) = v;
                    }
                    fmi2OK
                }
                Err(status) => status,
            }
        })
    }
}

/// Writes values of one type from the C array `value`.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
unsafe fn set_values<C: Copy>(
    function: &'static str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const C,
    value_type: ValueType,
    write: impl Fn(&mut Learner, <Learner as Model>::Id, C) -> Result<(), super::model::Failure>,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
            let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else {
                return null_argument(instance, function, "vr or value");
            };
            instance.set(function, value_type, vrs, values, write)
        })
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        get_values(
            "fmi2GetReal",
            c,
            vr,
            nvr,
            value,
            ValueType::Real,
            Learner::get_real,
        )
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Integer,
) -> fmi2Status {
    unsafe {
        get_values(
            "fmi2GetInteger",
            c,
            vr,
            nvr,
            value,
            ValueType::Integer,
            Learner::get_integer,
        )
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    unsafe {
        get_values(
            "fmi2GetBoolean",
            c,
            vr,
            nvr,
            value,
            ValueType::Boolean,
            |model, id| {
                if model.get_boolean(id) {
                    fmi2True
                } else {
                    fmi2False
                }
            },
        )
    }
}

/// The strings stay valid until the next `fmi2GetString` on this instance.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetString";
    unsafe {
        with_instance(F, c, |instance| {
            let Some(vrs) = slice(vr, nvr) else {
                return null_argument(instance, F, "vr");
            };
            if nvr > 0 && value.is_null() {
                return null_argument(instance, F, "value");
            }
            match instance.get_strings(vrs) {
                Ok(strings) => {
                    for (i, s) in strings.iter().enumerate() {
                        // SAFETY: `value` holds `nvr` elements by contract.
                        *value.add(i) = s.as_ptr();
                    }
                    fmi2OK
                }
                Err(status) => status,
            }
        })
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetReal(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        set_values(
            "fmi2SetReal",
            c,
            vr,
            nvr,
            value,
            ValueType::Real,
            Learner::set_real,
        )
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetInteger(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Integer,
) -> fmi2Status {
    unsafe {
        set_values(
            "fmi2SetInteger",
            c,
            vr,
            nvr,
            value,
            ValueType::Integer,
            Learner::set_integer,
        )
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetBoolean(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2Boolean,
) -> fmi2Status {
    unsafe {
        set_values(
            "fmi2SetBoolean",
            c,
            vr,
            nvr,
            value,
            ValueType::Boolean,
            |model, id, v| model.set_boolean(id, v != fmi2False),
        )
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements, each a valid string.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetString(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetString";
    unsafe {
        with_instance(F, c, |instance| {
            let (Some(vrs), Some(pointers)) = (slice(vr, nvr), slice(value, nvr)) else {
                return null_argument(instance, F, "vr or value");
            };
            let Some(strings) = pointers
                .iter()
                .map(|&p| string(p))
                .collect::<Option<Vec<_>>>()
            else {
                return null_argument(instance, F, "a string value");
            };
            instance.set(F, ValueType::String, vrs, &strings, |model, id, v| {
                model.set_string(id, v)
            })
        })
    }
}

/// Saves the state into a new `fmi2FMUstate`, or over the one `*FMUstate` points to.
///
/// # Safety
/// `c` is a live instance; `FMUstate` is valid, `*FMUstate` null or from this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2GetFMUstate";
    unsafe {
        with_instance(F, c, |instance| {
            if FMUstate.is_null() {
                return null_argument(instance, F, "FMUstate");
            }
            match instance.get_state() {
                Ok(state) => {
                    store_state(FMUstate, state);
                    fmi2OK
                }
                Err(status) => status,
            }
        })
    }
}

/// # Safety
/// `target` is valid; `*target` is null or a state allocated by this FMU.
unsafe fn store_state(target: *mut fmi2FMUstate, state: State) {
    unsafe {
        let existing = (*target).cast::<State>();
        if existing.is_null() {
            *target = Box::into_raw(Box::new(state)).cast();
        } else {
            *existing = state;
        }
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` null or a state from this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetFMUstate(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    unsafe {
        with_instance(F, c, |instance| match FMUstate.cast::<State>().as_ref() {
            Some(state) => instance.set_state(state),
            None => null_argument(instance, F, "FMUstate"),
        })
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` valid, `*FMUstate` null or a state from this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2FreeFMUstate(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2FreeFMUstate";
    unsafe {
        with_instance(F, c, |instance| {
            if FMUstate.is_null() {
                return null_argument(instance, F, "FMUstate");
            }
            let state = (*FMUstate).cast::<State>();
            if !state.is_null() {
                // SAFETY: allocated by Box::into_raw in this file.
                drop(Box::from_raw(state));
                *FMUstate = ptr::null_mut();
            }
            fmi2OK
        })
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` a state from this FMU; `size` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializedFMUstateSize(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_state_call(F) {
                return status;
            }
            match (FMUstate.cast::<State>().as_ref(), size.is_null()) {
                (Some(state), false) => match instance.serialize(F, state) {
                    Ok(bytes) => {
                        *size = bytes.len();
                        fmi2OK
                    }
                    Err(status) => status,
                },
                _ => null_argument(instance, F, "FMUstate or size"),
            }
        })
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` a state from this FMU; `serializedState` holds `size` bytes.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SerializeFMUstate(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_state_call(F) {
                return status;
            }
            let Some(state) = FMUstate.cast::<State>().as_ref() else {
                return null_argument(instance, F, "FMUstate");
            };
            let bytes = match instance.serialize(F, state) {
                Ok(bytes) => bytes,
                Err(status) => return status,
            };
            if serializedState.is_null() || size < bytes.len() {
                return instance.refuse(
                    F,
                    fmi2Error,
                    &format!("buffer of {size} bytes, need {}", bytes.len()),
                );
            }
            ptr::copy_nonoverlapping(bytes.as_ptr(), serializedState.cast::<u8>(), bytes.len());
            fmi2OK
        })
    }
}

/// # Safety
/// `c` is a live instance; `serializedState` holds `size` bytes; `FMUstate` valid,
/// `*FMUstate` null or a state from this FMU.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DeSerializeFMUstate(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    unsafe {
        with_instance(F, c, |instance| {
            let (Some(bytes), false) = (
                slice(serializedState.cast::<u8>(), size),
                FMUstate.is_null(),
            ) else {
                return null_argument(instance, F, "serializedState or FMUstate");
            };
            match instance.deserialize(bytes) {
                Ok(state) => {
                    store_state(FMUstate, state);
                    fmi2OK
                }
                Err(status) => status,
            }
        })
    }
}

/// Not supported: the FMU declares no directional derivatives.
///
/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetDirectionalDerivative(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetDirectionalDerivative";
    unsafe {
        with_instance(F, c, |instance| {
            instance.refuse(
                F,
                fmi2Error,
                "not supported (providesDirectionalDerivative is false)",
            )
        })
    }
}

/// Not supported: the FMU does not interpolate inputs (`canInterpolateInputs` false).
///
/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2SetRealInputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2SetRealInputDerivatives";
    unsafe {
        with_instance(F, c, |instance| {
            instance.refuse(
                F,
                fmi2Error,
                "not supported (canInterpolateInputs is false)",
            )
        })
    }
}

/// Not supported: `maxOutputDerivativeOrder` is 0.
///
/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealOutputDerivatives(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealOutputDerivatives";
    unsafe {
        with_instance(F, c, |instance| {
            instance.refuse(
                F,
                fmi2Error,
                "not supported (maxOutputDerivativeOrder is 0)",
            )
        })
    }
}

/// Steps are synchronous, so there is never a step to cancel.
///
/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    const F: &str = "fmi2CancelStep";
    unsafe {
        with_instance(F, c, |instance| {
            instance.refuse(
                F,
                fmi2Error,
                "illegal call sequence: no asynchronous step is in progress",
            )
        })
    }
}

/// `fmi2DoStepStatus` only exists while an asynchronous step is pending: never here.
///
/// # Safety
/// `c` is a live instance; `value` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Status,
) -> fmi2Status {
    const F: &str = "fmi2GetStatus";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_status_query(F) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, F, "value");
            }
            instance.refuse(
                F,
                fmi2Discard,
                &format!("status kind {s} is not available: steps are never pending"),
            )
        })
    }
}

/// `fmi2LastSuccessfulTime`: the time reached by the last step.
///
/// # Safety
/// `c` is a live instance; `value` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetRealStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Real,
) -> fmi2Status {
    const F: &str = "fmi2GetRealStatus";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_status_query(F) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, F, "value");
            }
            if s != fmi2LastSuccessfulTime {
                return instance.refuse(
                    F,
                    fmi2Discard,
                    &format!("status kind {s} is not a Real status"),
                );
            }
            *value = instance.time();
            fmi2OK
        })
    }
}

/// No Integer status kind exists in FMI 2.0.
///
/// # Safety
/// `c` is a live instance; `value` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetIntegerStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Integer,
) -> fmi2Status {
    const F: &str = "fmi2GetIntegerStatus";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_status_query(F) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, F, "value");
            }
            instance.refuse(
                F,
                fmi2Discard,
                &format!("status kind {s} is not an Integer status"),
            )
        })
    }
}

/// `fmi2Terminated`: this slave never asks the master to stop.
///
/// # Safety
/// `c` is a live instance; `value` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetBooleanStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2Boolean,
) -> fmi2Status {
    const F: &str = "fmi2GetBooleanStatus";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_status_query(F) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, F, "value");
            }
            if s != fmi2Terminated {
                return instance.refuse(
                    F,
                    fmi2Discard,
                    &format!("status kind {s} is not a Boolean status"),
                );
            }
            *value = fmi2False;
            fmi2OK
        })
    }
}

/// `fmi2PendingStatus` only exists while an asynchronous step is pending: never here.
///
/// # Safety
/// `c` is a live instance; `value` valid.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2GetStringStatus(
    c: fmi2Component,
    s: fmi2StatusKind,
    value: *mut fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2GetStringStatus";
    unsafe {
        with_instance(F, c, |instance| {
            if let Err(status) = instance.check_status_query(F) {
                return status;
            }
            if value.is_null() {
                return null_argument(instance, F, "value");
            }
            instance.refuse(
                F,
                fmi2Discard,
                &format!("status kind {s} is not available: steps are never pending"),
            )
        })
    }
}

/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2DoStep(
    c: fmi2Component,
    currentCommunicationPoint: fmi2Real,
    communicationStepSize: fmi2Real,
    _noSetFMUStatePriorToCurrentPoint: fmi2Boolean,
) -> fmi2Status {
    unsafe {
        with_instance("fmi2DoStep", c, |instance| {
            instance.do_step(currentCommunicationPoint, communicationStepSize)
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fmi2::instance::Phase;

    fn instantiate(guid: &str, fmu_type: fmi2Type) -> fmi2Component {
        let resources = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
        let location = std::ffi::CString::new(format!("file://{}/", resources.display())).unwrap();
        let guid = std::ffi::CString::new(guid).unwrap();
        let callbacks = fmi2CallbackFunctions {
            logger: None,
            allocateMemory: None,
            freeMemory: None,
            stepFinished: None,
            componentEnvironment: ptr::null_mut(),
        };
        // SAFETY: valid strings and callbacks for the duration of the call.
        unsafe {
            fmi2Instantiate(
                c"test".as_ptr(),
                fmu_type,
                guid.as_ptr(),
                location.as_ptr(),
                &callbacks,
                0,
                0,
            )
        }
    }

    #[test]
    fn a_panic_inside_a_call_is_caught_and_poisons_the_instance() {
        let c = instantiate(&Learner::guid(), fmi2CoSimulation);
        assert!(!c.is_null());
        // SAFETY: `c` is a live instance from fmi2Instantiate.
        unsafe {
            let status = with_instance("test", c, |_| panic!("boom"));
            assert_eq!(status, fmi2Fatal);
            assert_eq!((*c.cast::<Exported>()).phase(), Phase::Error);
            assert_eq!(
                fmi2EnterInitializationMode(c),
                fmi2Error,
                "only reset or free remain"
            );
            assert_eq!(fmi2Reset(c), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            fmi2FreeInstance(c);
        }
    }

    #[test]
    fn instantiate_refuses_a_wrong_guid_or_model_exchange() {
        assert!(instantiate("{not-the-guid}", fmi2CoSimulation).is_null());
        assert!(instantiate(&Learner::guid(), fmi2ModelExchange).is_null());
    }

    #[test]
    fn null_instance_is_an_error_not_a_crash() {
        // SAFETY: null is explicitly allowed and refused.
        unsafe {
            assert_eq!(fmi2DoStep(ptr::null_mut(), 0.0, 0.01, 1), fmi2Error);
            fmi2FreeInstance(ptr::null_mut());
        }
    }
}
