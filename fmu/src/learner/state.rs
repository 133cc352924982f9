//! What an FMU state holds (FMI 2.0 §2.1.8): the [`State`] the steps change, and the
//! serialised form of a whole instance, [`Snapshot`], written and read by serde. The
//! GPs are saved as a library file with the kernel in use and the movement as its
//! plan; both are rebuilt when a state is restored, after [`Snapshot::validate`].

use gpdmp_core::library::Library;
use gpdmp_core::limits::{self, LimitError, MAX_COORDINATE};
use nalgebra::Quaternion;
use serde::{Deserialize, Serialize};

use super::algorithm::SETTLE_TIME;
use super::count;
use crate::checks;
use crate::interface::{Inputs, MAX_CANDIDATES, N_JOINTS, Outputs, Parameters};

/// What the steps change (as MuJoCo's `mjData`), apart from the session and the
/// running movement, which a [`Snapshot`] holds in the forms they are rebuilt from.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct State {
    pub(super) inputs: Inputs,
    pub(super) outputs: Outputs,
    pub(super) last_execute: bool,
    pub(super) last_teach: bool,
    /// The goal, candidates or library changed since the outputs were computed.
    pub(super) stale: bool,
    /// The candidates, library or policy changed since `next_request` was chosen.
    pub(super) request_stale: bool,
    /// A parameter the session is built from (URDF, library, GP settings) changed
    /// since it was built.
    pub(super) session_stale: bool,
    /// Something was set in Initialization Mode since the outputs were computed.
    pub(super) initial_stale: bool,
    /// The hand while `teach` is high.
    pub(super) recording: Option<Recording>,
}

impl State {
    /// The state of a new instance: outputs zero with every `candidate_u` slot, nothing
    /// to save, everything to compute.
    pub(super) fn instantiated() -> State {
        State {
            inputs: Inputs::default(),
            outputs: Outputs {
                candidate_u: vec![0.0; MAX_CANDIDATES],
                library_saved: true,
                ..Outputs::default()
            },
            last_execute: false,
            last_teach: false,
            stale: true,
            request_stale: true,
            session_stale: true,
            initial_stale: true,
            recording: None,
        }
    }
}

/// The hand recorded while `teach` is high.
#[derive(Clone, Debug, Default, Serialize, Deserialize)]
pub(super) struct Recording {
    pub(super) times: Vec<f64>,
    pub(super) positions: Vec<[f64; 3]>,
    /// `w, x, y, z` of the last sample.
    pub(super) final_orientation: [f64; 4],
    /// A `q_meas` beyond the joint limits (or too long a recording) was seen: the
    /// demonstration will be refused.
    pub(super) out_of_limits: bool,
}

/// What determines a movement; the rollout is rebuilt from it when a serialized
/// state is restored. Orientations are `w, x, y, z`.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub(super) struct MovementPlan {
    pub(super) start: [f64; 3],
    pub(super) goal: [f64; 3],
    pub(super) duration: f64,
    pub(super) start_orientation: [f64; 4],
    pub(super) goal_orientation: [f64; 4],
    /// The null-space target of the IK: `q_meas` at the rising edge of `execute`.
    pub(super) rest: [f64; N_JOINTS],
    /// The communication point of the step that saw the rising edge.
    pub(super) start_time: f64,
    /// Time since the rising edge at the end of the last step.
    pub(super) elapsed: f64,
}

/// A serialised instance: the parameters, the [`State`], the GPs as a library file and
/// the movement as its plan. Generic so that one definition serialises borrowed parts
/// and deserialises owned ones; `flatten` writes the state's fields at the top level
/// of the JSON object, between the parameters and the session, where the format has
/// always had them (a state saved by an earlier build loads unchanged).
#[derive(Serialize, Deserialize)]
pub(super) struct Snapshot<P, S> {
    pub(super) parameters: P,
    #[serde(flatten)]
    pub(super) state: S,
    /// `None` before initialisation.
    pub(super) session: Option<SessionSnapshot>,
    pub(super) movement: Option<MovementPlan>,
}

impl Snapshot<Parameters, State> {
    /// The bounds of [`gpdmp_core::limits`] on every part of a state, and the consistency
    /// between its parts: the library's N is the parameters', `n_demos` its size, the
    /// recording's arrays of one length, the movement's numbers finite.
    pub(super) fn validate(&self, library: Option<&Library>) -> Result<(), LimitError> {
        let invalid = |what: &'static str, problem: String| LimitError::Invalid { what, problem };
        checks::check_parameters(&self.parameters)?;
        checks::check_inputs(&self.state.inputs)?;
        checks::check_outputs(&self.state.outputs)?;
        if let Some(library) = library {
            if library.n_samples() != self.parameters.n_samples {
                return Err(invalid(
                    "library",
                    format!(
                        "holds demonstrations of {} samples, n_samples is {}",
                        library.n_samples(),
                        self.parameters.n_samples
                    ),
                ));
            }
            if library.demonstrations().len() != count(self.state.outputs.n_demos) {
                return Err(invalid(
                    "n_demos",
                    format!(
                        "is {}, the library holds {}",
                        self.state.outputs.n_demos,
                        library.demonstrations().len()
                    ),
                ));
            }
        }
        if let Some(r) = &self.state.recording {
            limits::check_range("recording", r.times.len(), 0, limits::MAX_RECORDING_SAMPLES)?;
            if r.positions.len() != r.times.len() {
                return Err(invalid(
                    "recording",
                    format!(
                        "{} positions for {} times",
                        r.positions.len(),
                        r.times.len()
                    ),
                ));
            }
            let numbers = r
                .times
                .iter()
                .chain(r.positions.as_flattened())
                .chain(&r.final_orientation);
            for v in numbers {
                limits::check_real("recording", *v, -f64::MAX, f64::MAX)?;
            }
        }
        if let Some(m) = &self.movement {
            limits::check_real(
                "movement duration",
                m.duration,
                limits::MIN_DURATION,
                limits::MAX_DURATION,
            )?;
            limits::check_real(
                "movement elapsed",
                m.elapsed,
                0.0,
                limits::MAX_DURATION + SETTLE_TIME,
            )?;
            let positions = m.start.iter().chain(&m.goal);
            for v in positions {
                limits::check_real("movement position", *v, -MAX_COORDINATE, MAX_COORDINATE)?;
            }
            for v in m.rest {
                limits::check_real(
                    "movement rest posture",
                    v,
                    -limits::MAX_JOINT_ANGLE,
                    limits::MAX_JOINT_ANGLE,
                )?;
            }
            for q in [m.start_orientation, m.goal_orientation] {
                let norm = Quaternion::new(q[0], q[1], q[2], q[3]).norm();
                limits::check_real("movement orientation norm", norm, 1.0 - 1e-6, 1.0 + 1e-6)?;
            }
        }
        Ok(())
    }
}

#[derive(Serialize, Deserialize)]
pub(super) struct SessionSnapshot {
    /// The library file format, which carries the kernel in use.
    pub(super) library: Vec<u8>,
    /// The policy's random stream: seed and position.
    pub(super) rng_seed: [u8; 32],
    pub(super) rng_word_pos: u128,
}
