//! The C functions [`fmi2_cs::export_fmu!`] generates, called directly on a small
//! model: panics, GUID and type checks, status queries, null arrays, refusals and
//! FMU state (FMI 2.0 §2.1, §4.2).

mod support;

use std::ptr;

use fmi2_cs::exports::with_instance;
use fmi2_cs::ffi::*;
use fmi2_cs::instance::{Instance, Phase};
use fmi2_cs::model::Model;
use support::{Integrator, Var};

fmi2_cs::export_fmu!(Integrator);

fn instantiate(guid: &str, fmu_type: fmi2Type) -> fmi2Component {
    let location =
        std::ffi::CString::new(format!("file://{}/", env!("CARGO_MANIFEST_DIR"))).unwrap();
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
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
    assert!(!c.is_null());
    // SAFETY: `c` is a live instance from fmi2Instantiate.
    unsafe {
        let status = with_instance::<Integrator>("test", c, |_| panic!("boom"));
        assert_eq!(status, fmi2Fatal);
        assert_eq!((*c.cast::<Instance<Integrator>>()).phase(), Phase::Error);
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
    assert!(instantiate(&Integrator::guid(), fmi2ModelExchange).is_null());
}

#[test]
fn status_queries_answer_after_a_step_and_only_their_own_kinds() {
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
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
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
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
        let derivatives = fmi2SetRealInputDerivatives(c, ptr::null(), 0, ptr::null(), ptr::null());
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

/// Instantiates and initialises; panics unless every call is fmi2OK.
fn initialised() -> fmi2Component {
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
    assert!(!c.is_null());
    // SAFETY: `c` is a live instance.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
    }
    c
}

fn get_real(c: fmi2Component, var: Var) -> f64 {
    let mut value = f64::NAN;
    // SAFETY: `c` is a live instance; one value reference, one value.
    assert_eq!(
        unsafe { fmi2GetReal(c, &(var as u32), 1, &mut value) },
        fmi2OK
    );
    value
}

fn set_string(c: fmi2Component, var: Var, text: &std::ffi::CStr) -> fmi2Status {
    // SAFETY: `c` is a live instance; one value reference, one valid string.
    unsafe { fmi2SetString(c, &(var as u32), 1, &text.as_ptr()) }
}

#[test]
fn a_panic_in_the_model_step_is_fatal_and_reset_recovers() {
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
    assert_eq!(set_string(c, Var::Label, c"panic"), fmi2OK);
    // SAFETY: `c` is a live instance.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), fmi2Fatal);
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), fmi2Error, "error state");
        assert_eq!(fmi2Reset(c), fmi2OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn refused_values_keep_the_old_value_and_outputs_cannot_be_set() {
    let c = initialised();
    let u = Var::U as u32;
    // SAFETY: `c` is a live instance; arrays of one element.
    unsafe {
        assert_eq!(fmi2SetReal(c, &u, 1, &0.5), fmi2OK);
        assert_eq!(fmi2SetReal(c, &u, 1, &f64::NAN), fmi2Error);
        assert_eq!(get_real(c, Var::U), 0.5);
        assert_eq!(fmi2SetReal(c, &(Var::Y as u32), 1, &1.0), fmi2Error);
        assert_eq!(fmi2SetInteger(c, &(Var::Steps as u32), 1, &1), fmi2Error);
        assert_eq!(
            set_string(c, Var::Label, c"y"),
            fmi2Error,
            "fixed after init"
        );
        assert_eq!(
            fmi2SetReal(c, &(Var::Gain as u32), 1, &3.0),
            fmi2OK,
            "tunable"
        );
        assert_eq!(
            fmi2SetReal(c, &(Var::Label as u32), 1, &3.0),
            fmi2Error,
            "type"
        );
        assert_eq!(fmi2SetReal(c, &99, 1, &3.0), fmi2Error, "unknown");
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), fmi2OK);
        assert_eq!(get_real(c, Var::Y), 1.5);
        fmi2FreeInstance(c);
    }
}

#[test]
fn a_discarded_step_keeps_its_start_time_and_a_failed_initialisation_is_an_error() {
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
    assert_eq!(set_string(c, Var::Label, c"fail"), fmi2OK);
    // SAFETY: `c` is a live instance.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Error);
        assert_eq!((*c.cast::<Instance<Integrator>>()).phase(), Phase::Error);
        assert_eq!(fmi2Reset(c), fmi2OK);
    }
    assert_eq!(set_string(c, Var::Label, c"discard"), fmi2OK);
    let mut time = 0.0;
    // SAFETY: `c` is a live instance.
    unsafe {
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 0.25, 1), fmi2Discard);
        assert_eq!(
            fmi2GetRealStatus(c, fmi2LastSuccessfulTime, &mut time),
            fmi2OK
        );
        // fmi2Discard from fmi2DoStep: the step was not (fully) computed (FMI 2.0 §4.2.3).
        assert_eq!(time, 0.0, "a discarded step is not completed");
        fmi2FreeInstance(c);
    }
}

#[test]
fn fmu_state_round_trips_through_bytes_and_refuses_other_bytes() {
    let c = initialised();
    let u = Var::U as u32;
    let mut state: fmi2FMUstate = ptr::null_mut();
    let mut restored: fmi2FMUstate = ptr::null_mut();
    let mut size = 0;
    // SAFETY: `c` is a live instance; the state pointers are this FMU's.
    unsafe {
        assert_eq!(fmi2SetReal(c, &u, 1, &1.0), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.0, 1.0, 1), fmi2OK);
        assert_eq!(fmi2GetFMUstate(c, &mut state), fmi2OK);
        assert_eq!(fmi2SerializedFMUstateSize(c, state, &mut size), fmi2OK);
        let mut bytes = vec![0_i8; size];
        assert_eq!(
            fmi2SerializeFMUstate(c, state, bytes.as_mut_ptr(), size),
            fmi2OK
        );
        assert_eq!(
            bytes[..8].iter().map(|&b| b as u8).collect::<Vec<_>>(),
            b"TESTST01"
        );
        assert_eq!(fmi2DoStep(c, 1.0, 1.0, 1), fmi2OK);
        assert_eq!(get_real(c, Var::Y), 4.0);
        assert_eq!(
            fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut restored),
            fmi2OK
        );
        assert_eq!(fmi2SetFMUstate(c, restored), fmi2OK);
        assert_eq!(get_real(c, Var::Y), 2.0);
        assert_eq!(fmi2DoStep(c, 1.0, 1.0, 1), fmi2OK, "time restored too");
        bytes[0] ^= 1;
        let mut other: fmi2FMUstate = ptr::null_mut();
        assert_eq!(
            fmi2DeSerializeFMUstate(c, bytes.as_ptr(), size, &mut other),
            fmi2Error
        );
        assert!(other.is_null());
        assert_eq!(fmi2FreeFMUstate(c, &mut state), fmi2OK);
        assert_eq!(fmi2FreeFMUstate(c, &mut restored), fmi2OK);
        fmi2FreeInstance(c);
    }
}

#[test]
fn calls_in_the_wrong_state_are_refused_and_change_nothing() {
    let c = instantiate(&Integrator::guid(), fmi2CoSimulation);
    // SAFETY: `c` is a live instance.
    unsafe {
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), fmi2Error);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2Error);
        assert_eq!(fmi2Terminate(c), fmi2Error);
        assert_eq!(fmi2EnterInitializationMode(c), fmi2OK);
        assert_eq!(fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0), fmi2Error);
        assert_eq!(fmi2ExitInitializationMode(c), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.5, 0.1, 1), fmi2Error, "wrong time");
        assert_eq!(fmi2DoStep(c, 0.0, 0.1, 1), fmi2OK);
        assert_eq!(fmi2Terminate(c), fmi2OK);
        assert_eq!(fmi2DoStep(c, 0.1, 0.1, 1), fmi2Error);
        fmi2FreeInstance(c);
    }
}
