//! The FMU-state functions (FMI 2.0 §2.1.8): get, set, free, and the serialised
//! form's size, serialisation and deserialisation.

#![allow(non_snake_case)]

use super::*;

/// Runs `body` on the instance and the `fmi2FMUstate` that `FMUstate` points to; a
/// null `FMUstate` is refused.
///
/// # Safety
/// `c` is a live instance; `FMUstate` is null or valid.
unsafe fn with_state_slot<M: Model>(
    function: &str,
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
    body: impl FnOnce(&mut Instance<M>, &mut fmi2FMUstate) -> fmi2Status,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(function, c, |instance| match FMUstate.as_mut() {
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
unsafe fn store_state<M: Model>(
    slot: &mut fmi2FMUstate,
    state: Result<SavedState<M>, fmi2Status>,
) -> fmi2Status {
    let state = match state {
        Ok(state) => state,
        Err(status) => return status,
    };
    // SAFETY: by the caller's contract a non-null slot holds a `State` of this FMU.
    match unsafe { slot.cast::<SavedState<M>>().as_mut() } {
        Some(existing) => *existing = state,
        None => *slot = Box::into_raw(Box::new(state)).cast(),
    }
    fmi2OK
}

/// Saves the state into a new `fmi2FMUstate`, or over the one `*FMUstate` points to.
///
/// # Safety
/// `c` is a live instance; `FMUstate` is valid, `*FMUstate` null or from this FMU.
pub unsafe fn get_fmu_state<M: Model>(c: fmi2Component, FMUstate: *mut fmi2FMUstate) -> fmi2Status {
    unsafe {
        with_state_slot::<M>("fmi2GetFMUstate", c, FMUstate, |instance, slot| {
            store_state(slot, instance.get_state())
        })
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` null or a state from this FMU.
pub unsafe fn set_fmu_state<M: Model>(c: fmi2Component, FMUstate: fmi2FMUstate) -> fmi2Status {
    const F: &str = "fmi2SetFMUstate";
    unsafe {
        with_instance::<M>(F, c, |instance| {
            match FMUstate.cast::<SavedState<M>>().as_ref() {
                Some(state) => instance.set_state(state),
                None => null_argument(instance, F, "FMUstate"),
            }
        })
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` valid, `*FMUstate` null or a state from this FMU.
pub unsafe fn free_fmu_state<M: Model>(
    c: fmi2Component,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    unsafe {
        with_state_slot::<M>("fmi2FreeFMUstate", c, FMUstate, |_, slot| {
            if !slot.is_null() {
                // SAFETY: allocated by Box::into_raw in `store_state`.
                drop(Box::from_raw(slot.cast::<SavedState<M>>()));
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
unsafe fn serialize_state<M: Model>(
    instance: &Instance<M>,
    function: &str,
    FMUstate: fmi2FMUstate,
    output_null: bool,
    pointers: &str,
) -> Result<Vec<u8>, fmi2Status> {
    instance.check_state_call(function)?;
    match unsafe { FMUstate.cast::<SavedState<M>>().as_ref() } {
        Some(state) if !output_null => instance.serialize(function, state),
        _ => Err(null_argument(instance, function, pointers)),
    }
}

/// # Safety
/// `c` is a live instance; `FMUstate` a state from this FMU; `size` valid.
pub unsafe fn serialized_fmu_state_size<M: Model>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    size: *mut usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializedFMUstateSize";
    unsafe {
        with_instance::<M>(F, c, |instance| {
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
pub unsafe fn serialize_fmu_state<M: Model>(
    c: fmi2Component,
    FMUstate: fmi2FMUstate,
    serializedState: *mut fmi2Byte,
    size: usize,
) -> fmi2Status {
    const F: &str = "fmi2SerializeFMUstate";
    unsafe {
        with_instance::<M>(F, c, |instance| {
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
pub unsafe fn deserialize_fmu_state<M: Model>(
    c: fmi2Component,
    serializedState: *const fmi2Byte,
    size: usize,
    FMUstate: *mut fmi2FMUstate,
) -> fmi2Status {
    const F: &str = "fmi2DeSerializeFMUstate";
    unsafe {
        with_instance::<M>(F, c, |instance| {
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
