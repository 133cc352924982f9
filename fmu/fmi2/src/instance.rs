//! One FMU instance: the FMI 2.0 Co-Simulation state machine (FMI 2.0 §4.2.4) around
//! a [`Model`], in safe Rust. The C entry points in `exports` only convert pointers
//! and call the methods here.

use std::ffi::CString;
use std::path::Path;

use super::ffi::{fmi2Discard, fmi2Error, fmi2OK, fmi2Status, fmi2Warning};
use super::logger::{Logger, to_c_string};
use super::model::{
    Causality, Failure, LogCategory, Model, ModelError, Notes, ScalarVariable, Severity, ValueType,
    Variability,
};

/// The states of the FMI 2.0 Co-Simulation state machine that this synchronous
/// slave can be in. It never enters `stepInProgress`; a caught panic answers
/// `fmi2Fatal` but leaves the instance in `Error`, from which `fmi2Reset` recovers.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Phase {
    Instantiated,
    InitializationMode,
    StepComplete,
    StepFailed,
    StepCanceled,
    Terminated,
    Error,
}

impl Phase {
    const ALL: [Phase; 7] = [
        Phase::Instantiated,
        Phase::InitializationMode,
        Phase::StepComplete,
        Phase::StepFailed,
        Phase::StepCanceled,
        Phase::Terminated,
        Phase::Error,
    ];

    fn code(self) -> u8 {
        self as u8
    }
    fn from_code(code: u8) -> Option<Self> {
        Self::ALL.into_iter().find(|p| p.code() == code)
    }
}

/// A saved instance state (`fmi2FMUstate`): the phase, time and a copy of the model.
#[derive(Clone)]
pub struct SavedState<M> {
    phase: Phase,
    time: f64,
    model: M,
}

/// Where `fmi2Get*` reads values that are meaningful (the standard allows the other
/// listed states for debugging only).
const GET_PHASES: &[Phase] = &[
    Phase::InitializationMode,
    Phase::StepComplete,
    Phase::StepFailed,
    Phase::StepCanceled,
    Phase::Terminated,
    Phase::Error,
];
/// Where `fmi2Reset` and the FMU state calls are allowed: everywhere.
const STATE_PHASES: &[Phase] = &Phase::ALL;

/// An FMU instance: the model, the importer's logger and the FMI state machine.
pub struct Instance<M: Model> {
    model: M,
    logger: Logger,
    phase: Phase,
    time: f64,
    /// Strings handed out by the last `fmi2GetString`, kept alive until the next call.
    strings: Vec<CString>,
}

/// The `(status, message)` of a refused call.
type Refusal = (fmi2Status, String);

impl<M: Model> Instance<M> {
    /// Creates the model; the GUID and fmuType were checked by the caller.
    pub fn new(logger: Logger, resources: Option<&Path>) -> Result<Self, Failure> {
        Ok(Self {
            model: M::instantiate(resources)?,
            logger,
            phase: Phase::Instantiated,
            time: 0.0,
            strings: Vec::new(),
        })
    }

    pub fn phase(&self) -> Phase {
        self.phase
    }

    pub fn logger_mut(&mut self) -> &mut Logger {
        &mut self.logger
    }

    /// Logs a refused call and returns its status.
    pub fn refuse(&self, function: &str, status: fmi2Status, message: &str) -> fmi2Status {
        let category = if status == fmi2Warning {
            LogCategory::StatusWarning
        } else {
            LogCategory::StatusError
        };
        self.logger
            .log(status, category, &format!("{function}: {message}"));
        status
    }

    fn check_phase(&self, function: &str, allowed: &[Phase]) -> Result<(), fmi2Status> {
        if allowed.contains(&self.phase) {
            Ok(())
        } else {
            Err(self.refuse(
                function,
                fmi2Error,
                &format!(
                    "illegal call sequence: called in state {:?}, allowed in {allowed:?}",
                    self.phase
                ),
            ))
        }
    }

    /// Logs the notes of a model call. Warnings do not change the call's status (see
    /// [`Notes`]).
    fn report(&self, function: &str, notes: Notes) {
        for event in &notes.events {
            self.logger
                .log(fmi2OK, LogCategory::Events, &format!("{function}: {event}"));
        }
        for warning in &notes.warnings {
            self.logger.log(
                fmi2Warning,
                LogCategory::StatusWarning,
                &format!("{function}: {warning}"),
            );
        }
        for error in &notes.errors {
            self.logger.log(
                fmi2Error,
                LogCategory::StatusError,
                &format!("{function}: {error}"),
            );
        }
    }

    /// Logs a failed model call; an error moves the instance to the error state.
    fn fail(&mut self, function: &str, failure: &Failure, enter_error_state: bool) -> fmi2Status {
        let status = match failure.severity {
            Severity::Discard => fmi2Discard,
            Severity::Error => fmi2Error,
        };
        if status == fmi2Error && enter_error_state {
            self.phase = Phase::Error;
        }
        self.refuse(function, status, &failure.to_string())
    }

    pub fn setup_experiment(&mut self, start_time: f64) -> fmi2Status {
        const F: &str = "fmi2SetupExperiment";
        if let Err(status) = self.check_phase(F, &[Phase::Instantiated]) {
            return status;
        }
        if !start_time.is_finite() {
            return self.refuse(
                F,
                fmi2Error,
                &format!("startTime {start_time} is not finite"),
            );
        }
        self.time = start_time;
        fmi2OK
    }

    pub fn enter_initialization_mode(&mut self) -> fmi2Status {
        if let Err(status) = self.check_phase("fmi2EnterInitializationMode", &[Phase::Instantiated])
        {
            return status;
        }
        self.phase = Phase::InitializationMode;
        fmi2OK
    }

    pub fn exit_initialization_mode(&mut self) -> fmi2Status {
        const F: &str = "fmi2ExitInitializationMode";
        if let Err(status) = self.check_phase(F, &[Phase::InitializationMode]) {
            return status;
        }
        let mut notes = Notes::default();
        match self.model.exit_initialization(&mut notes) {
            Ok(()) => {
                self.phase = Phase::StepComplete;
                self.report(F, notes);
                fmi2OK
            }
            Err(failure) => {
                self.report(F, notes);
                self.fail(F, &failure, true)
            }
        }
    }

    pub fn do_step(&mut self, current_time: f64, step: f64) -> fmi2Status {
        const F: &str = "fmi2DoStep";
        if let Err(status) = self.check_phase(F, &[Phase::StepComplete]) {
            return status;
        }
        if !(step.is_finite() && step > 0.0) {
            return self.refuse(
                F,
                fmi2Error,
                &format!("communicationStepSize {step} must be finite and > 0"),
            );
        }
        let tolerance = 1e-9 * self.time.abs().max(1.0);
        if !current_time.is_finite() || (current_time - self.time).abs() > tolerance {
            return self.refuse(
                F,
                fmi2Error,
                &format!(
                    "currentCommunicationPoint {current_time} differs from the instance time {}",
                    self.time
                ),
            );
        }
        let mut notes = Notes::default();
        match self.model.do_step(self.time, step, &mut notes) {
            Ok(()) => {
                self.time = current_time + step;
                self.report(F, notes);
                fmi2OK
            }
            Err(failure) => {
                // The time stays at the step's start: fmi2Discard from fmi2DoStep means
                // the step was not (fully) computed (FMI 2.0 §4.2.3), and
                // fmi2LastSuccessfulTime says so.
                self.report(F, notes);
                self.fail(F, &failure, true)
            }
        }
    }

    pub fn terminate(&mut self) -> fmi2Status {
        const F: &str = "fmi2Terminate";
        if let Err(status) = self.check_phase(F, &[Phase::StepComplete, Phase::StepFailed]) {
            return status;
        }
        let mut notes = Notes::default();
        let terminated = self.model.terminate(&mut notes);
        self.report(F, notes);
        match terminated {
            Ok(()) => {
                self.phase = Phase::Terminated;
                fmi2OK
            }
            Err(failure) => self.fail(F, &failure, true),
        }
    }

    pub fn reset(&mut self) -> fmi2Status {
        const F: &str = "fmi2Reset";
        if let Err(status) = self.check_phase(F, STATE_PHASES) {
            return status;
        }
        match self.model.reset() {
            Ok(()) => {
                self.phase = Phase::Instantiated;
                self.time = 0.0;
                fmi2OK
            }
            Err(failure) => self.fail(F, &failure, true),
        }
    }

    /// Resolves a value reference of the expected type.
    fn variable(&self, vr: u32, value_type: ValueType) -> Result<&ScalarVariable<M::Id>, Refusal> {
        let variable = self
            .model
            .variables()
            .get(vr as usize)
            .ok_or_else(|| (fmi2Error, format!("unknown value reference {vr}")))?;
        if variable.value_type() != value_type {
            return Err((
                fmi2Error,
                format!(
                    "value reference {vr} ({}) is {:?}, not {value_type:?}",
                    variable.name,
                    variable.value_type()
                ),
            ));
        }
        Ok(variable)
    }

    /// May this variable be set now (FMI 2.0 §4.2.4, notes 1, 3 and 6 of the table)?
    fn settable(&self, variable: &ScalarVariable<M::Id>) -> bool {
        match (self.phase, variable.causality) {
            (_, Causality::Output) => false,
            (Phase::Instantiated | Phase::InitializationMode, _) => true,
            (Phase::StepComplete, Causality::Input) => true,
            (Phase::StepComplete, Causality::Parameter) => {
                variable.variability == Variability::Tunable
            }
            _ => false,
        }
    }

    /// `fmi2Get*`: reads every value reference, or refuses the whole call.
    pub fn get<T>(
        &mut self,
        function: &str,
        value_type: ValueType,
        vrs: &[u32],
        read: impl Fn(&M, M::Id) -> T,
    ) -> Result<Vec<T>, fmi2Status> {
        self.check_phase(function, GET_PHASES)?;
        if self.phase == Phase::InitializationMode {
            let mut notes = Notes::default();
            let updated = self.model.update_initial_outputs(&mut notes);
            self.report(function, notes);
            if let Err(failure) = updated {
                return Err(self.fail(function, &failure, false));
            }
        }
        let mut values = Vec::with_capacity(vrs.len());
        for &vr in vrs {
            match self.variable(vr, value_type) {
                Ok(variable) => values.push(read(&self.model, variable.id)),
                Err((status, message)) => return Err(self.refuse(function, status, &message)),
            }
        }
        Ok(values)
    }

    /// `fmi2GetString`: the returned pointers stay valid until the next call.
    pub fn get_strings(&mut self, vrs: &[u32]) -> Result<&[CString], fmi2Status> {
        let strings = self.get("fmi2GetString", ValueType::String, vrs, |model, id| {
            to_c_string(model.get_string(id))
        })?;
        self.strings = strings;
        Ok(&self.strings)
    }

    /// `fmi2Set*`: sets the values in order; a refused value leaves it (and the
    /// instance state) unchanged and stops the call.
    pub fn set<T: Copy>(
        &mut self,
        function: &str,
        value_type: ValueType,
        vrs: &[u32],
        values: &[T],
        write: impl Fn(&mut M, M::Id, T) -> Result<(), Failure>,
    ) -> fmi2Status {
        if let Err(status) = self.check_phase(
            function,
            &[
                Phase::Instantiated,
                Phase::InitializationMode,
                Phase::StepComplete,
            ],
        ) {
            return status;
        }
        for (&vr, &value) in vrs.iter().zip(values) {
            let id = match self.variable(vr, value_type) {
                Ok(variable) if self.settable(variable) => variable.id,
                Ok(variable) => {
                    let message = format!(
                        "{} ({:?}, {:?}) cannot be set in state {:?}",
                        variable.name, variable.causality, variable.variability, self.phase
                    );
                    return self.refuse(function, fmi2Error, &message);
                }
                Err((status, message)) => return self.refuse(function, status, &message),
            };
            if let Err(failure) = write(&mut self.model, id, value) {
                let name = self.model.variables()[vr as usize].name.clone();
                let failure = Failure {
                    severity: failure.severity,
                    error: VariableError {
                        name,
                        error: failure.error,
                    }
                    .into(),
                };
                return self.fail(function, &failure, false);
            }
        }
        fmi2OK
    }

    pub fn get_state(&self) -> Result<SavedState<M>, fmi2Status> {
        self.check_phase("fmi2GetFMUstate", STATE_PHASES)?;
        Ok(SavedState {
            phase: self.phase,
            time: self.time,
            model: self.model.clone(),
        })
    }

    pub fn set_state(&mut self, state: &SavedState<M>) -> fmi2Status {
        if let Err(status) = self.check_phase("fmi2SetFMUstate", STATE_PHASES) {
            return status;
        }
        self.model = state.model.clone();
        self.phase = state.phase;
        self.time = state.time;
        fmi2OK
    }

    pub fn check_state_call(&self, function: &str) -> Result<(), fmi2Status> {
        self.check_phase(function, STATE_PHASES)
    }

    /// `fmi2Get*Status` may be asked after a step (FMI 2.0 §4.2.4).
    pub fn check_status_query(&self, function: &str) -> Result<(), fmi2Status> {
        self.check_phase(
            function,
            &[Phase::StepComplete, Phase::StepFailed, Phase::StepCanceled],
        )
    }

    /// After a panic the model may be inconsistent: only reset or free remain useful.
    pub fn poison(&mut self, function: &str, message: &str) {
        self.phase = Phase::Error;
        self.refuse(
            function,
            super::ffi::fmi2Fatal,
            &format!("internal error (panic): {message}"),
        );
    }

    /// Serialised form: the model's magic, its GUID (a state only restores into the
    /// same interface), phase, time, model bytes.
    pub fn serialize(&self, function: &str, state: &SavedState<M>) -> Result<Vec<u8>, fmi2Status> {
        let model = state
            .model
            .to_bytes()
            .map_err(|failure| self.refuse(function, fmi2Error, &failure.to_string()))?;
        let guid = M::guid();
        let mut bytes =
            Vec::with_capacity(M::STATE_MAGIC.len() + 1 + guid.len() + 1 + 8 + model.len());
        bytes.extend_from_slice(&M::STATE_MAGIC);
        bytes.push(guid.len() as u8);
        bytes.extend_from_slice(guid.as_bytes());
        bytes.push(state.phase.code());
        bytes.extend_from_slice(&state.time.to_le_bytes());
        bytes.extend_from_slice(&model);
        Ok(bytes)
    }

    /// Parses bytes from [`Instance::serialize`] and rebuilds the model from them.
    pub fn deserialize(&self, bytes: &[u8]) -> Result<SavedState<M>, fmi2Status> {
        const F: &str = "fmi2DeSerializeFMUstate";
        self.check_phase(F, STATE_PHASES)?;
        let guid = M::guid();
        let header = M::STATE_MAGIC.len() + 1 + guid.len();
        let valid_header = bytes.len() >= header + 9
            && bytes.starts_with(&M::STATE_MAGIC)
            && bytes[M::STATE_MAGIC.len()] as usize == guid.len()
            && &bytes[M::STATE_MAGIC.len() + 1..header] == guid.as_bytes();
        if !valid_header {
            return Err(self.refuse(
                F,
                fmi2Error,
                "not a serialized state of this FMU (wrong header or GUID)",
            ));
        }
        let Some(phase) = Phase::from_code(bytes[header]) else {
            return Err(self.refuse(
                F,
                fmi2Error,
                "serialized state has an unknown instance phase",
            ));
        };
        let time = f64::from_le_bytes(bytes[header + 1..header + 9].try_into().expect("8 bytes"));
        let model = self
            .model
            .restore(&bytes[header + 9..])
            .map_err(|failure| self.refuse(F, fmi2Error, &failure.to_string()))?;
        Ok(SavedState { phase, time, model })
    }

    pub fn time(&self) -> f64 {
        self.time
    }
}

/// A setter's failure, named by the variable it was refused for.
#[derive(Debug, thiserror::Error)]
#[error("{name}: {error}")]
struct VariableError {
    name: String,
    #[source]
    error: ModelError,
}
