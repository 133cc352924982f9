//! The FMI 2.0 Co-Simulation C API exported from the cdylib (FMI 2.0 §2.1, §4.2).
//!
//! Each function converts the C arguments, then calls the safe [`Instance`] inside
//! `catch_unwind`, so that no panic ever unwinds into the importer (DESIGN.md §5).
//! The checks that several functions share live in one helper each; the functions
//! whose C signatures differ only by the value type are written once, as macros.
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

/// A call this FMU always refuses with `fmi2Error` and `message`.
///
/// # Safety
/// `c` is null or a live instance.
unsafe fn refuse_always(function: &str, c: fmi2Component, message: &str) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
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

/// `fmi2Get*`: checks the C arrays, reads the values of `vr` with `fetch` and copies
/// them into `value`.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
unsafe fn get_values<C>(
    function: &str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut C,
    fetch: impl FnOnce(&mut Exported, &[u32]) -> Result<Vec<C>, fmi2Status>,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
            let Some(vrs) = slice(vr, nvr) else {
                return null_argument(instance, function, "vr");
            };
            if nvr > 0 && value.is_null() {
                return null_argument(instance, function, "value");
            }
            match fetch(instance, vrs) {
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

/// `fmi2Set*`: checks the C arrays, then hands the value references and values to
/// `store`.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
unsafe fn set_values<C>(
    function: &str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const C,
    store: impl FnOnce(&mut Exported, &[u32], &[C]) -> fmi2Status,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
            let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else {
                return null_argument(instance, function, "vr or value");
            };
            store(instance, vrs, values)
        })
    }
}

/// Exports `fmi2Get<Type>` and `fmi2Set<Type>` for a value type whose C values the
/// model reads and writes directly: `read` converts a model value to C, `write`
/// sets one C value (FMI 2.0 §2.1.7).
macro_rules! export_get_set {
    ($($get:ident, $set:ident: $c:ty, $value_type:ident, $read:expr, $write:expr;)*) => {$(
        /// # Safety
        /// `c` is a live instance; `vr` and `value` point to `nvr` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $get(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *mut $c,
        ) -> fmi2Status {
            const F: &str = stringify!($get);
            unsafe {
                get_values(F, c, vr, nvr, value, |instance, vrs| {
                    instance.get(F, ValueType::$value_type, vrs, $read)
                })
            }
        }

        /// # Safety
        /// `c` is a live instance; `vr` and `value` point to `nvr` elements.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $set(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *const $c,
        ) -> fmi2Status {
            const F: &str = stringify!($set);
            unsafe {
                set_values(F, c, vr, nvr, value, |instance, vrs, values| {
                    instance.set(F, ValueType::$value_type, vrs, values, $write)
                })
            }
        }
    )*};
}

export_get_set! {
    fmi2GetReal, fmi2SetReal: fmi2Real, Real, Learner::get_real, Learner::set_real;
    fmi2GetInteger, fmi2SetInteger: fmi2Integer, Integer, Learner::get_integer, Learner::set_integer;
    fmi2GetBoolean, fmi2SetBoolean: fmi2Boolean, Boolean,
        |model, id| if model.get_boolean(id) { fmi2True } else { fmi2False },
        |model, id, v| model.set_boolean(id, v != fmi2False);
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
    unsafe {
        get_values("fmi2GetString", c, vr, nvr, value, |instance, vrs| {
            let strings = instance.get_strings(vrs)?;
            Ok(strings.iter().map(|s| s.as_ptr()).collect())
        })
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
        set_values(F, c, vr, nvr, value, |instance, vrs, pointers| {
            let Some(strings) = strings(pointers) else {
                return null_argument(instance, F, "a string value");
            };
            instance.set(F, ValueType::String, vrs, &strings, Learner::set_string)
        })
    }
}

/// Runs `body` on the instance and the `fmi2FMUstate` that `FMUstate` points to; a
/// null `FMUstate` is refused.
///
/// # Safety
/// `c` is a live instance; `FMUstate` is null or valid.
unsafe fn with_state_slot(
    function: &str,
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
    body: impl FnOnce(&mut Exported, &mut fmi2FMUstate) -> fmi2Status,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| match FMUstate.as_mut() {
            Some(slot) => body(instance, slot),
            None => null_argument(instance, function, "FMUstate"),
        })
    }
}

/// Stores a state into a new `fmi2FMUstate`, or over the one `slot` holds; a
/// refusal is passed on.
///
/// # Safety
/// `slot` is null or a state allocated by this FMU.
unsafe fn store_state(slot: &mut fmi2FMUstate, state: Result<State, fmi2Status>) -> fmi2Status {
    let state = match state {
        Ok(state) => state,
        Err(status) => return status,
    };
    // SAFETY: by the caller's contract a non-null slot holds a `State` of this FMU.
    match unsafe { slot.cast::<State>().as_mut() } {
        Some(existing) => *existing = state,
        None => *slot = Box::into_raw(Box::new(state)).cast(),
    }
    fmi2OK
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
    unsafe {
        with_state_slot("fmi2GetFMUstate", c, FMUstate, |instance, slot| {
            store_state(slot, instance.get_state())
        })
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
    unsafe {
        with_state_slot("fmi2FreeFMUstate", c, FMUstate, |_, slot| {
            if !slot.is_null() {
                // SAFETY: allocated by Box::into_raw in `store_state`.
                drop(Box::from_raw(slot.cast::<State>()));
                *slot = ptr::null_mut();
            }
            fmi2OK
        })
    }
}

/// The bytes of the state behind `FMUstate`, after the checks that
/// `fmi2SerializedFMUstateSize` and `fmi2SerializeFMUstate` share: the call's
/// state, then the pointer arguments, which `pointers` names if `FMUstate` is null
/// or `output_null` is true.
///
/// # Safety
/// `FMUstate` is null or a state from this FMU.
unsafe fn serialize_state(
    instance: &Exported,
    function: &str,
    FMUstate: fmi2FMUstate,
    output_null: bool,
    pointers: &str,
) -> Result<Vec<u8>, fmi2Status> {
    instance.check_state_call(function)?;
    match unsafe { FMUstate.cast::<State>().as_ref() } {
        Some(state) if !output_null => instance.serialize(function, state),
        _ => Err(null_argument(instance, function, pointers)),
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
            match serialize_state(instance, F, FMUstate, size.is_null(), "FMUstate or size") {
                Ok(bytes) => {
                    *size = bytes.len();
                    fmi2OK
                }
                Err(status) => status,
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
            let bytes = match serialize_state(instance, F, FMUstate, false, "FMUstate") {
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
            store_state(&mut *FMUstate, instance.deserialize(bytes))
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
    unsafe {
        refuse_always(
            "fmi2GetDirectionalDerivative",
            c,
            "not supported (providesDirectionalDerivative is false)",
        )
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
    unsafe {
        refuse_always(
            "fmi2SetRealInputDerivatives",
            c,
            "not supported (canInterpolateInputs is false)",
        )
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
    unsafe {
        refuse_always(
            "fmi2GetRealOutputDerivatives",
            c,
            "not supported (maxOutputDerivativeOrder is 0)",
        )
    }
}

/// Steps are synchronous, so there is never a step to cancel.
///
/// # Safety
/// `c` is a live instance.
#[unsafe(no_mangle)]
pub unsafe extern "C" fn fmi2CancelStep(c: fmi2Component) -> fmi2Status {
    unsafe {
        refuse_always(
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
unsafe fn get_status<T>(
    function: &str,
    c: fmi2Component,
    value: *mut T,
    answer: impl FnOnce(&Exported) -> Result<T, String>,
) -> fmi2Status {
    unsafe {
        with_instance(function, c, |instance| {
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
                Err(message) => instance.refuse(function, fmi2Discard, &message),
            }
        })
    }
}

/// Why a status kind of a pending asynchronous step has no value here.
fn never_pending(kind: fmi2StatusKind) -> String {
    format!("status kind {kind} is not available: steps are never pending")
}

/// Exports `fmi2Get<Type>Status`, with `answer` run on the instance and the status
/// kind `s`.
macro_rules! export_get_status {
    ($($(#[$doc:meta])* $name:ident: $c:ty, |$instance:pat_param, $s:ident| $answer:expr;)*) => {$(
        $(#[$doc])*
        ///
        /// # Safety
        /// `c` is a live instance; `value` valid.
        #[unsafe(no_mangle)]
        pub unsafe extern "C" fn $name(
            c: fmi2Component,
            $s: fmi2StatusKind,
            value: *mut $c,
        ) -> fmi2Status {
            unsafe { get_status(stringify!($name), c, value, |$instance| $answer) }
        }
    )*};
}

export_get_status! {
    /// `fmi2DoStepStatus` only exists while an asynchronous step is pending: never here.
    fmi2GetStatus: fmi2Status, |_, s| Err(never_pending(s));
    /// `fmi2LastSuccessfulTime`: the time reached by the last step.
    fmi2GetRealStatus: fmi2Real, |instance, s| if s == fmi2LastSuccessfulTime {
        Ok(instance.time())
    } else {
        Err(format!("status kind {s} is not a Real status"))
    };
    /// No Integer status kind exists in FMI 2.0.
    fmi2GetIntegerStatus: fmi2Integer, |_, s| Err(format!("status kind {s} is not an Integer status"));
    /// `fmi2Terminated`: this slave never asks the master to stop.
    fmi2GetBooleanStatus: fmi2Boolean, |_, s| if s == fmi2Terminated {
        Ok(fmi2False)
    } else {
        Err(format!("status kind {s} is not a Boolean status"))
    };
    /// `fmi2PendingStatus` only exists while an asynchronous step is pending: never here.
    fmi2GetStringStatus: fmi2String, |_, s| Err(never_pending(s));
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
    fn status_queries_answer_after_a_step_and_only_their_own_kinds() {
        let c = instantiate(&Learner::guid(), fmi2CoSimulation);
        assert!(!c.is_null());
        let (mut real, mut boolean, mut integer) = (-1.0, 7, 7);
        let (mut status, mut string) = (fmi2Fatal, ptr::null());
        // SAFETY: `c` is a live instance; every value pointer is valid or null.
        unsafe {
            let time = fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut real);
            assert_eq!(time, fmi2Error, "no step yet");
            assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.5, 0, 0.0), fmi2OK);
            assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
            assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
            assert_eq!(fmi2DoStep(c, 0.5, 0.25, 1), fmi2OK);
            assert_eq!(
                fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut real),
                fmi2OK
            );
            assert_eq!(real, 0.75);
            assert_eq!(
                fmi2GetBooleanStatus(c, fmi2Terminated, &mut boolean),
                fmi2OK
            );
            assert_eq!(boolean, fmi2False);
            for kind in [fmi2DoStepStatus, fmi2PendingStatus, fmi2Terminated] {
                assert_eq!(fmi2GetRealStatus(c, kind, &mut real), fmi2Discard);
            }
            assert_eq!(
                fmi2GetBooleanStatus(c, fmi2DoStepStatus, &mut boolean),
                fmi2Discard
            );
            assert_eq!(
                fmi2GetIntegerStatus(c, fmi2DoStepStatus, &mut integer),
                fmi2Discard
            );
            assert_eq!(fmi2GetStatus(c, fmi2DoStepStatus, &mut status), fmi2Discard);
            assert_eq!(
                fmi2GetStringStatus(c, fmi2PendingStatus, &mut string),
                fmi2Discard
            );
            assert_eq!((integer, status, string), (7, fmi2Fatal, ptr::null()));
            let null_value = fmi2GetRealStatus(c, fmi2LastSuccessfulTime, ptr::null_mut());
            assert_eq!(null_value, fmi2Error);
            fmi2FreeInstance(c);
        }
    }

    #[test]
    fn null_arrays_and_unsupported_calls_are_refused() {
        let c = instantiate(&Learner::guid(), fmi2CoSimulation);
        assert!(!c.is_null());
        let vr = [0];
        let mut real = 0.0;
        // SAFETY: `c` is a live instance; the arrays are valid or null as each call says.
        unsafe {
            assert_eq!(fmi2GetReal(c, ptr::null(), 1, &mut real), fmi2Error);
            assert_eq!(fmi2GetReal(c, vr.as_ptr(), 1, ptr::null_mut()), fmi2Error);
            assert_eq!(
                fmi2GetReal(c, ptr::null(), 0, ptr::null_mut()),
                fmi2Error,
                "no get before initialization mode"
            );
            assert_eq!(fmi2SetReal(c, vr.as_ptr(), 1, ptr::null()), fmi2Error);
            assert_eq!(fmi2SetReal(c, ptr::null(), 0, ptr::null()), fmi2OK);
            let no_string = [ptr::null()];
            assert_eq!(
                fmi2SetString(c, vr.as_ptr(), 1, no_string.as_ptr()),
                fmi2Error
            );
            assert_eq!(fmi2SetDebugLogging(c, 1, 1, no_string.as_ptr()), fmi2Error);
            assert_eq!(fmi2GetFMUstate(c, ptr::null_mut()), fmi2Error);
            let mut state: fmi2FMUstate = ptr::null_mut();
            assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2OK, "freeing no state");
            assert_eq!(fmi2CancelStep(c), fmi2Error);
            let derivatives =
                fmi2SetRealInputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null());
            assert_eq!(derivatives, fmi2Error);
            fmi2FreeInstance(c);
        }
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
