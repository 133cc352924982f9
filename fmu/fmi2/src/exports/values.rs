//! `fmi2Get*` and `fmi2Set*` of every value type (FMI 2.0 §2.1.7), and the
//! derivative functions this layer does not support.

#![allow(non_snake_case)]

use super::*;

/// `fmi2Get*`: checks the C arrays, reads the values of `vr` with `fetch` and copies
/// them into `value`.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
unsafe fn get_values<M: Model, C>(
    function: &str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut C,
    fetch: impl FnOnce(&mut Instance<M>, &[u32]) -> Result<Vec<C>, fmi2Status>,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(function, c, |instance| {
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
unsafe fn set_values<M: Model, C>(
    function: &str,
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const C,
    store: impl FnOnce(&mut Instance<M>, &[u32], &[C]) -> fmi2Status,
) -> fmi2Status {
    unsafe {
        with_instance::<M>(function, c, |instance| {
            let (Some(vrs), Some(values)) = (slice(vr, nvr), slice(value, nvr)) else {
                return null_argument(instance, function, "vr or value");
            };
            store(instance, vrs, values)
        })
    }
}

/// `fmi2Get<Type>` and `fmi2Set<Type>` for a value type whose C values the model
/// reads and writes directly: `read` converts a model value to C, `write` sets one C
/// value (FMI 2.0 §2.1.7).
macro_rules! get_set {
    ($($get:ident, $set:ident, $get_name:literal, $set_name:literal: $c:ty, $value_type:ident, $read:expr, $write:expr;)*) => {$(
        /// # Safety
        /// `c` is a live instance; `vr` and `value` point to `nvr` elements.
        pub unsafe fn $get<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *mut $c,
        ) -> fmi2Status {
            const F: &str = $get_name;
            unsafe {
                get_values::<M, _>(F, c, vr, nvr, value, |instance, vrs| {
                    instance.get(F, ValueType::$value_type, vrs, $read)
                })
            }
        }

        /// # Safety
        /// `c` is a live instance; `vr` and `value` point to `nvr` elements.
        pub unsafe fn $set<M: Model>(
            c: fmi2Component,
            vr: *const fmi2ValueReference,
            nvr: usize,
            value: *const $c,
        ) -> fmi2Status {
            const F: &str = $set_name;
            unsafe {
                set_values::<M, _>(F, c, vr, nvr, value, |instance, vrs, values| {
                    instance.set(F, ValueType::$value_type, vrs, values, $write)
                })
            }
        }
    )*};
}

get_set! {
    get_real, set_real, "fmi2GetReal", "fmi2SetReal": fmi2Real, Real, M::get_real, M::set_real;
    get_integer, set_integer, "fmi2GetInteger", "fmi2SetInteger": fmi2Integer, Integer,
        M::get_integer, M::set_integer;
    get_boolean, set_boolean, "fmi2GetBoolean", "fmi2SetBoolean": fmi2Boolean, Boolean,
        |model: &M, id| if model.get_boolean(id) { fmi2True } else { fmi2False },
        |model: &mut M, id, v| model.set_boolean(id, v != fmi2False);
}

/// The strings stay valid until the next `fmi2GetString` on this instance.
///
/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements.
pub unsafe fn get_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *mut fmi2String,
) -> fmi2Status {
    unsafe {
        get_values::<M, _>("fmi2GetString", c, vr, nvr, value, |instance, vrs| {
            let strings = instance.get_strings(vrs)?;
            Ok(strings.iter().map(|s| s.as_ptr()).collect())
        })
    }
}

/// # Safety
/// `c` is a live instance; `vr` and `value` point to `nvr` elements, each a valid string.
pub unsafe fn set_string<M: Model>(
    c: fmi2Component,
    vr: *const fmi2ValueReference,
    nvr: usize,
    value: *const fmi2String,
) -> fmi2Status {
    const F: &str = "fmi2SetString";
    unsafe {
        set_values::<M, _>(F, c, vr, nvr, value, |instance, vrs, pointers| {
            let Some(strings) = strings(pointers) else {
                return null_argument(instance, F, "a string value");
            };
            instance.set(F, ValueType::String, vrs, &strings, M::set_string)
        })
    }
}

/// Not supported: the FMU declares no directional derivatives.
///
/// # Safety
/// `c` is a live instance.
pub unsafe fn get_directional_derivative<M: Model>(
    c: fmi2Component,
    _vUnknown_ref: *const fmi2ValueReference,
    _nUnknown: usize,
    _vKnown_ref: *const fmi2ValueReference,
    _nKnown: usize,
    _dvKnown: *const fmi2Real,
    _dvUnknown: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        refuse_always::<M>(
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
pub unsafe fn set_real_input_derivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *const fmi2Real,
) -> fmi2Status {
    unsafe {
        refuse_always::<M>(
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
pub unsafe fn get_real_output_derivatives<M: Model>(
    c: fmi2Component,
    _vr: *const fmi2ValueReference,
    _nvr: usize,
    _order: *const fmi2Integer,
    _value: *mut fmi2Real,
) -> fmi2Status {
    unsafe {
        refuse_always::<M>(
            "fmi2GetRealOutputDerivatives",
            c,
            "not supported (maxOutputDerivativeOrder is 0)",
        )
    }
}
