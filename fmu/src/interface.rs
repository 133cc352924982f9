//! The GpDmp FMU's interface — the `config.h` of this model: the sizes, the [`Var`]
//! of every variable, the parameters, inputs and outputs with their start values, the
//! shipped resources, and the integer codes of the `policy`, `gp.treatment`,
//! `gp.amplitude_sharing` and `gp.noise_sharing` parameters. The variable table ([`crate::variables`]) and Algorithm 1
//! ([`crate::learner`]) both build on it and not on each other.

use gpdmp_core::demonstration::DEFAULT_TRIM_SPEED;
use gpdmp_core::dmp::DmpSettings;
use gpdmp_core::gp::{AmplitudeSharing, AmplitudeTreatment, GpSettings, NoiseSharing};
use gpdmp_core::policy::RequestPolicy;
use serde::{Deserialize, Serialize};
use thiserror::Error;

/// Number of candidate contexts the FMU can rank (`candidate[1..32]`).
pub const MAX_CANDIDATES: usize = 32;
/// Joints of the arm (`q_meas[1..7]`, `q_ref[1..7]`).
pub const N_JOINTS: usize = 7;

/// Every variable of the interface; indices are 0-based, names 1-based.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Var {
    UTrig,
    NSamples,
    TrimSpeed,
    Duration,
    DmpNBasis,
    DmpAlphaY,
    DmpBetaY,
    DmpAlphaZ,
    GpOptimize,
    GpTreatment,
    GpAmplitudeSharing,
    GpNoiseSharing,
    /// `gp.length_scale[i + 1]`
    GpLengthScale(usize),
    GpSignalStd,
    GpNoiseStd,
    GpLinearWeight,
    LibraryPath,
    RobotDescription,
    Policy,
    Seed,
    CandidatesN,
    /// `candidate[k + 1].x/.y/.z` for axis 0, 1, 2.
    Candidate(usize, usize),
    /// `goal.x/.y/.z` for axis 0, 1, 2.
    GoalPosition(usize),
    /// `goal.qw/.qx/.qy/.qz` for 0..4.
    GoalOrientation(usize),
    /// `q_meas[i + 1]`
    QMeas(usize),
    Execute,
    Teach,
    /// `q_ref[i + 1]`
    QRef(usize),
    /// `x_ref.x/.y/.z` for axis 0, 1, 2.
    XRefPosition(usize),
    /// `x_ref.qw/.qx/.qy/.qz` for 0..4.
    XRefOrientation(usize),
    Uncertainty,
    Confident,
    RequestDemo,
    Executing,
    Phase,
    NDemos,
    /// `candidate_u[k + 1]`
    CandidateU(usize),
    NextRequest,
    AllConfident,
    IkResidual,
    /// Code of the latest [`crate::event::Event`].
    Event,
    EventCount,
    LibrarySaved,
}

/// File name of the arm's URDF inside the FMU's `resources/`.
pub const URDF_RESOURCE: &str = "lwr.urdf";
/// The link whose pose is the hand.
pub const TIP_LINK: &str = "tool";
/// The parameters of docs/design.md §3, with the start values of modelDescription.xml.
/// The importer sets them; a step only reads them.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Parameters {
    pub u_trig: f64,
    pub n_samples: usize,
    /// `demo.trim_speed`: idle head and tail of a recording, as a fraction of its peak
    /// speed ([`gpdmp_core::demonstration::moving_span`]). A saved state without it predates
    /// trimming.
    #[serde(default)]
    pub trim_speed: f64,
    pub duration: f64,
    pub dmp: DmpSettings,
    pub gp: GpSettings,
    pub library_path: String,
    pub robot_description: String,
    /// Written as its code ([`policy_code`]) in a serialised state.
    #[serde(with = "policy_as_code")]
    pub policy: RequestPolicy,
    pub seed: i32,
    pub candidates_n: usize,
    pub candidates: [[f64; 3]; MAX_CANDIDATES],
}

impl Default for Parameters {
    /// `u_trig` = 0.09 m and N = 100 as in the paper (Sec. 4); the DMP and GP
    /// settings are the core's defaults.
    fn default() -> Self {
        Self {
            u_trig: 0.09,
            n_samples: 100,
            trim_speed: DEFAULT_TRIM_SPEED,
            duration: 3.0,
            dmp: DmpSettings::default(),
            gp: GpSettings::default(),
            library_path: String::new(),
            robot_description: String::new(),
            policy: RequestPolicy::MostUncertain,
            seed: 0,
            candidates_n: 0,
            candidates: [[0.0; 3]; MAX_CANDIDATES],
        }
    }
}

/// The inputs, with their start values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Inputs {
    pub goal_position: [f64; 3],
    /// `w, x, y, z`
    pub goal_orientation: [f64; 4],
    pub q_meas: [f64; N_JOINTS],
    pub execute: bool,
    pub teach: bool,
}

impl Default for Inputs {
    fn default() -> Self {
        Self {
            goal_position: [0.5, 0.0, 0.5],
            goal_orientation: [1.0, 0.0, 0.0, 0.0],
            q_meas: [0.0; N_JOINTS],
            execute: false,
            teach: false,
        }
    }
}

/// The outputs; before initialisation all zero.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Outputs {
    /// Code of the latest [`crate::event::Event`], [`crate::event::NO_EVENT`] before the first.
    pub event: i32,
    /// Events so far.
    pub event_count: i32,
    pub q_ref: [f64; N_JOINTS],
    pub x_ref_position: [f64; 3],
    pub x_ref_orientation: [f64; 4],
    pub uncertainty: f64,
    pub confident: bool,
    pub request_demo: bool,
    pub executing: bool,
    pub phase: f64,
    pub n_demos: i32,
    pub candidate_u: Vec<f64>,
    pub next_request: i32,
    pub all_confident: bool,
    pub ik_residual: f64,
    /// Every demonstration in memory is in `library_path` (or there is none to save to).
    pub library_saved: bool,
}

/// An integer that names no request policy.
#[derive(Debug, Error, PartialEq, Eq)]
#[error(
    "unknown request policy {0}: expected 1 (most uncertain), 2 (uniform random) or 3 (greatest expected reduction)"
)]
pub struct UnknownPolicy(pub i32);

/// The `policy` parameter's code of a request policy.
pub fn policy_code(policy: RequestPolicy) -> i32 {
    match policy {
        RequestPolicy::MostUncertain => 1,
        RequestPolicy::UniformRandom => 2,
        RequestPolicy::GreatestExpectedReduction => 3,
    }
}

/// The request policy of a `policy` code.
pub fn policy_from_code(code: i32) -> Result<RequestPolicy, UnknownPolicy> {
    match code {
        1 => Ok(RequestPolicy::MostUncertain),
        2 => Ok(RequestPolicy::UniformRandom),
        3 => Ok(RequestPolicy::GreatestExpectedReduction),
        other => Err(UnknownPolicy(other)),
    }
}

/// The `gp.treatment` parameter's code: 1 maximum likelihood, 2 marginalised.
pub fn treatment_code(treatment: AmplitudeTreatment) -> i32 {
    match treatment {
        AmplitudeTreatment::MaximumLikelihood => 1,
        AmplitudeTreatment::Marginalised => 2,
    }
}

/// The treatment of a `gp.treatment` code, `None` for an unknown code.
pub fn treatment_from_code(code: i32) -> Option<AmplitudeTreatment> {
    match code {
        1 => Some(AmplitudeTreatment::MaximumLikelihood),
        2 => Some(AmplitudeTreatment::Marginalised),
        _ => None,
    }
}

/// The `gp.amplitude_sharing` parameter's code: 1 per step and axis, 2 per step.
pub fn sharing_code(sharing: AmplitudeSharing) -> i32 {
    match sharing {
        AmplitudeSharing::PerAxis => 1,
        AmplitudeSharing::PerStep => 2,
    }
}

/// The sharing of a `gp.amplitude_sharing` code, `None` for an unknown code.
pub fn sharing_from_code(code: i32) -> Option<AmplitudeSharing> {
    match code {
        1 => Some(AmplitudeSharing::PerAxis),
        2 => Some(AmplitudeSharing::PerStep),
        _ => None,
    }
}

/// The `gp.noise_sharing` parameter's code: 1 per step and axis, 2 per step tied to
/// the amplitudes, 3 per step shaped as a bridge along the path.
pub fn noise_sharing_code(noise: NoiseSharing) -> i32 {
    match noise {
        NoiseSharing::PerOutput => 1,
        NoiseSharing::PerStep => 2,
        NoiseSharing::Bridge => 3,
    }
}

/// The noise sharing of a `gp.noise_sharing` code, `None` for an unknown code.
pub fn noise_sharing_from_code(code: i32) -> Option<NoiseSharing> {
    match code {
        1 => Some(NoiseSharing::PerOutput),
        2 => Some(NoiseSharing::PerStep),
        3 => Some(NoiseSharing::Bridge),
        _ => None,
    }
}

/// [`Parameters::policy`] as its code in a serialised state, the number the
/// Integer parameter reads.
mod policy_as_code {
    use gpdmp_core::policy::RequestPolicy;
    use serde::de::Error;
    use serde::{Deserialize, Deserializer, Serializer};

    pub fn serialize<S: Serializer>(policy: &RequestPolicy, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_i32(super::policy_code(*policy))
    }

    pub fn deserialize<'de, D: Deserializer<'de>>(d: D) -> Result<RequestPolicy, D::Error> {
        super::policy_from_code(i32::deserialize(d)?).map_err(D::Error::custom)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn policy_codes_round_trip_and_unknown_codes_are_refused() {
        for p in [
            RequestPolicy::MostUncertain,
            RequestPolicy::UniformRandom,
            RequestPolicy::GreatestExpectedReduction,
        ] {
            assert_eq!(policy_from_code(policy_code(p)), Ok(p));
        }
        assert_eq!(policy_from_code(0), Err(UnknownPolicy(0)));
        assert_eq!(policy_from_code(4), Err(UnknownPolicy(4)));
    }

    #[test]
    fn treatment_codes_round_trip_and_unknown_codes_are_refused() {
        for t in [
            AmplitudeTreatment::MaximumLikelihood,
            AmplitudeTreatment::Marginalised,
        ] {
            assert_eq!(treatment_from_code(treatment_code(t)), Some(t));
        }
        assert_eq!(treatment_from_code(0), None);
        assert_eq!(treatment_from_code(3), None);
    }

    #[test]
    fn sharing_codes_round_trip_and_unknown_codes_are_refused() {
        for g in [AmplitudeSharing::PerAxis, AmplitudeSharing::PerStep] {
            assert_eq!(sharing_from_code(sharing_code(g)), Some(g));
        }
        assert_eq!(sharing_from_code(0), None);
        assert_eq!(sharing_from_code(3), None);
    }

    #[test]
    fn noise_sharing_codes_round_trip_and_unknown_codes_are_refused() {
        for g in [
            NoiseSharing::PerOutput,
            NoiseSharing::PerStep,
            NoiseSharing::Bridge,
        ] {
            assert_eq!(noise_sharing_from_code(noise_sharing_code(g)), Some(g));
        }
        assert_eq!(noise_sharing_from_code(0), None);
        assert_eq!(noise_sharing_from_code(4), None);
    }

    #[test]
    fn a_serialised_policy_is_its_code() {
        let p = Parameters {
            policy: RequestPolicy::GreatestExpectedReduction,
            ..Parameters::default()
        };
        let json = serde_json::to_value(&p).unwrap();
        assert_eq!(json["policy"], 3);
        let mut bad = json;
        bad["policy"] = 9.into();
        let err = serde_json::from_value::<Parameters>(bad).unwrap_err();
        assert!(
            err.to_string().contains("unknown request policy 9"),
            "{err}"
        );
    }
}
