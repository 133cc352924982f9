//! The FMU's variable table (docs/design.md §3), built from [`crate::interface`]: the
//! single source of truth for value references, types, causality, variability, start
//! values and units. The FMI layer dispatches on it, `packaging` writes
//! modelDescription.xml from it, and the GUID is a hash of it.

use crate::event::{Event, NO_EVENT};
use crate::interface::{
    Inputs, MAX_CANDIDATES, N_JOINTS, Parameters, Var, noise_sharing_code, policy_code,
    sharing_code, treatment_code,
};
use fmi2_cs::model::{ScalarVariable, Start, TableBuilder, ValueType, Variability, table_guid};

pub type Variable = ScalarVariable<Var>;

const AXES: [&str; 3] = ["x", "y", "z"];
const QUATERNION: [&str; 4] = ["qw", "qx", "qy", "qz"];

/// The variable table, start values from [`Parameters::default`] and the inputs'
/// rest values.
pub fn table() -> Vec<Variable> {
    use Start::{Boolean, Integer, Real};
    let p = Parameters::default();
    let mut t = TableBuilder::default();
    let (m, rad, s) = (Some("m"), Some("rad"), Some("s"));

    t.parameter(
        Var::UTrig,
        "u_trig",
        Variability::Tunable,
        Real(p.u_trig),
        m,
        "Uncertainty threshold u_trig (Algorithm 1, line 4); a metric tolerance: scale it with the task (0.09 m for reaches of about 0.45 m)",
    );
    t.parameter(
        Var::NSamples,
        "n_samples",
        Variability::Fixed,
        Integer(p.n_samples as i32),
        None,
        "Samples per trajectory N",
    );
    t.parameter(
        Var::TrimSpeed,
        "demo.trim_speed",
        Variability::Fixed,
        Real(p.trim_speed),
        None,
        "Before resampling, the head and tail of a recording slower than this fraction (0 to 0.5) of its peak hand speed are trimmed as idle (a pause before releasing teach); speeds are measured over 0.1 s, so neither the step size nor sensor noise decides it; 0 keeps the whole recording",
    );
    t.parameter(
        Var::Duration,
        "duration",
        Variability::Tunable,
        Real(p.duration),
        s,
        "Duration of a generated movement",
    );
    t.parameter(
        Var::DmpNBasis,
        "dmp.n_basis",
        Variability::Fixed,
        Integer(p.dmp.n_basis as i32),
        None,
        "DMP basis functions per axis (Eq. 6)",
    );
    t.parameter(
        Var::DmpAlphaY,
        "dmp.alpha_y",
        Variability::Fixed,
        Real(p.dmp.alpha_y),
        None,
        "DMP spring gain alpha_y (Eq. 6)",
    );
    t.parameter(
        Var::DmpBetaY,
        "dmp.beta_y",
        Variability::Fixed,
        Real(p.dmp.beta_y),
        None,
        "DMP damper gain beta_y (Eq. 6)",
    );
    t.parameter(
        Var::DmpAlphaZ,
        "dmp.alpha_z",
        Variability::Fixed,
        Real(p.dmp.alpha_z),
        None,
        "DMP phase decay alpha_z (Eq. 6)",
    );
    t.parameter(
        Var::GpOptimize,
        "gp.optimize",
        Variability::Fixed,
        Boolean(p.gp.optimize),
        None,
        "Fit the GP hyperparameters by maximum likelihood, or use the given ones",
    );
    t.parameter(
        Var::GpTreatment,
        "gp.treatment",
        Variability::Fixed,
        Integer(treatment_code(p.gp.treatment)),
        None,
        "With gp.optimize, how the per-step signal amplitudes enter the predictions: 1 maximum-likelihood plug-in, Gaussian (Eq. 3-4 literally); 2 marginalised under a weak inverse-gamma prior, Student-t reported as the Gaussian sigma of equal expected absolute error",
    );
    t.parameter(
        Var::GpAmplitudeSharing,
        "gp.amplitude_sharing",
        Variability::Fixed,
        Integer(sharing_code(p.gp.sharing)),
        None,
        "With gp.optimize, which outputs share a fitted signal amplitude: 1 each step and axis its own; 2 the three axes of a step share one (and with it the noise)",
    );
    t.parameter(
        Var::GpNoiseSharing,
        "gp.noise_sharing",
        Variability::Fixed,
        Integer(noise_sharing_code(p.gp.noise)),
        None,
        "With gp.optimize and amplitudes per axis, which outputs share an observation noise: 1 each step and axis its own (the noise-to-signal ratio times its amplitude); 2 the three axes of a step share one (the ratio times the root mean square of their amplitudes), as a teacher's variability is the same in every direction; 3 the three axes of a step share one shaped as a bridge along the path (the ratio times a third of the mean reach times 4s(1-s), s the share of the path covered, plus 2 % of that peak), not tied to the amplitudes; per step and axis above 100 demonstrations",
    );
    for (i, length_scale) in p.gp.initial.length_scales.iter().enumerate() {
        let name = format!("gp.length_scale[{}]", i + 1);
        let description = format!(
            "GP length scale of context axis {} (Eq. 1): fixed, or the prior median for demonstrations reaching 0.45 m, scaled with their mean reach",
            AXES[i]
        );
        t.parameter(
            Var::GpLengthScale(i),
            &name,
            Variability::Fixed,
            Real(*length_scale),
            m,
            &description,
        );
    }
    t.parameter(
        Var::GpSignalStd,
        "gp.signal_std",
        Variability::Fixed,
        Real(p.gp.initial.signal_std),
        m,
        "GP signal standard deviation (Eq. 1), initial or fixed",
    );
    t.parameter(
        Var::GpNoiseStd,
        "gp.noise_std",
        Variability::Fixed,
        Real(p.gp.initial.noise_std),
        m,
        "GP noise standard deviation (Eq. 2), initial or fixed",
    );
    t.parameter(Var::LibraryPath, "library_path", Variability::Fixed, Start::String(p.library_path.clone()), None, "Demonstration library file: loaded at initialisation, saved atomically after every new demonstration; empty keeps it in memory");
    t.parameter(
        Var::RobotDescription,
        "robot_description",
        Variability::Fixed,
        Start::String(p.robot_description.clone()),
        None,
        "URDF of the arm; empty means the arm shipped in resources/",
    );
    t.parameter(
        Var::Policy,
        "policy",
        Variability::Tunable,
        Integer(policy_code(p.policy)),
        None,
        "Request policy: 1 most uncertain, 2 uniform random, 3 greatest expected reduction",
    );
    t.parameter(
        Var::Seed,
        "seed",
        Variability::Tunable,
        Integer(p.seed),
        None,
        "Seed of the random request policy",
    );
    t.parameter(
        Var::CandidatesN,
        "candidates.n",
        Variability::Tunable,
        Integer(p.candidates_n as i32),
        None,
        "Number of candidate contexts in use (0 to 32)",
    );
    for k in 0..MAX_CANDIDATES {
        for (a, axis) in AXES.iter().enumerate() {
            let name = format!("candidate[{}].{axis}", k + 1);
            let description = format!("Candidate context {}, {axis} coordinate", k + 1);
            t.parameter(
                Var::Candidate(k, a),
                &name,
                Variability::Tunable,
                Real(p.candidates[k][a]),
                m,
                &description,
            );
        }
    }

    let goal = Inputs::default();
    for (a, axis) in AXES.iter().enumerate() {
        t.input(
            Var::GoalPosition(a),
            format!("goal.{axis}"),
            Real(goal.goal_position[a]),
            m,
            format!("Goal (the context): {axis} of the hand position"),
        );
    }
    for (i, component) in QUATERNION.iter().enumerate() {
        t.input(
            Var::GoalOrientation(i),
            format!("goal.{component}"),
            Real(goal.goal_orientation[i]),
            None,
            format!("Hand orientation at the goal, quaternion {component}"),
        );
    }
    for i in 0..N_JOINTS {
        t.input(
            Var::QMeas(i),
            format!("q_meas[{}]", i + 1),
            Real(goal.q_meas[i]),
            rad,
            format!("Measured position of joint {}", i + 1),
        );
    }
    t.input(
        Var::Execute,
        "execute",
        Boolean(goal.execute),
        None,
        "Rising edge: reach the goal if confident, else raise request_demo",
    );
    t.input(
        Var::Teach,
        "teach",
        Boolean(goal.teach),
        None,
        "While true the hand is recorded; the falling edge adds the demonstration",
    );

    for i in 0..N_JOINTS {
        t.output(
            Var::QRef(i),
            format!("q_ref[{}]", i + 1),
            ValueType::Real,
            rad,
            format!("Reference position of joint {}", i + 1),
        );
    }
    for (a, axis) in AXES.iter().enumerate() {
        t.output(
            Var::XRefPosition(a),
            format!("x_ref.{axis}"),
            ValueType::Real,
            m,
            format!("Cartesian hand reference, {axis}"),
        );
    }
    for (i, component) in QUATERNION.iter().enumerate() {
        t.output(
            Var::XRefOrientation(i),
            format!("x_ref.{component}"),
            ValueType::Real,
            None,
            format!("Hand orientation reference, quaternion {component}"),
        );
    }
    t.output(
        Var::Uncertainty,
        "uncertainty",
        ValueType::Real,
        m,
        "Uncertainty u of the current goal (Eq. 5)",
    );
    t.output(
        Var::Confident,
        "confident",
        ValueType::Boolean,
        None,
        "u < u_trig",
    );
    t.output(
        Var::RequestDemo,
        "request_demo",
        ValueType::Boolean,
        None,
        "The learner asks for a demonstration of the current goal",
    );
    t.output(
        Var::Executing,
        "executing",
        ValueType::Boolean,
        None,
        "A generated movement is running",
    );
    t.output(
        Var::Phase,
        "phase",
        ValueType::Real,
        None,
        "Phase of the running movement in [0, 1]",
    );
    t.output(
        Var::NDemos,
        "n_demos",
        ValueType::Integer,
        None,
        "Demonstrations in the library",
    );
    for k in 0..MAX_CANDIDATES {
        t.output(
            Var::CandidateU(k),
            format!("candidate_u[{}]", k + 1),
            ValueType::Real,
            m,
            format!("Uncertainty u of candidate {} (Eq. 5)", k + 1),
        );
    }
    t.output(
        Var::NextRequest,
        "next_request",
        ValueType::Integer,
        None,
        "Candidate (1-based) the policy asks to demonstrate next; 0 = none",
    );
    t.output(
        Var::AllConfident,
        "all_confident",
        ValueType::Boolean,
        None,
        "At least one candidate is set (candidates.n > 0) and every candidate is below u_trig; false with no candidates",
    );
    t.output(
        Var::IkResidual,
        "ik_residual",
        ValueType::Real,
        m,
        "Position error of the inverse-kinematics solution",
    );
    t.output(
        Var::Event,
        "event",
        ValueType::Integer,
        None,
        event_description(),
    );
    t.output(
        Var::EventCount,
        "event_count",
        ValueType::Integer,
        None,
        "Events so far: rises by one with every refused command or rejected demonstration",
    );
    t.output(
        Var::LibrarySaved,
        "library_saved",
        ValueType::Boolean,
        None,
        "Every demonstration in memory is saved in library_path (true when library_path is empty); false from a new demonstration until the save in the background has written it (reported at a later step), and after a failed save until the next successful one",
    );
    // Last, so that the value references of the variables before it stay as they were.
    t.parameter(
        Var::GpLinearWeight,
        "gp.linear_weight",
        Variability::Fixed,
        Real(p.gp.linear_weight),
        None,
        "Weight w of the GP kernel's term linear in the goal, w (a - s).(b - s) / R^2 with s the demonstrations' mean start and R their mean reach: the prior variance of a path's slope in its goal, relative to the squared exponential's; 0 is the squared exponential alone (Eq. 1)",
    );
    t.finish()
}

/// The `event` output's description: the code table of [`Event`].
fn event_description() -> String {
    let codes: Vec<String> = Event::ALL
        .iter()
        .map(|e| format!("{} {}", e.code(), e.name()))
        .collect();
    format!(
        "Code of the latest refused command or rejected demonstration ({NO_EVENT} = none yet): {}",
        codes.join(", ")
    )
}

/// The parameters a session is built from: the library, its GP settings and N.
const LIBRARY_KNOWNS: [Var; 12] = [
    Var::NSamples,
    Var::GpOptimize,
    Var::GpTreatment,
    Var::GpAmplitudeSharing,
    Var::GpNoiseSharing,
    Var::GpLengthScale(0),
    Var::GpLengthScale(1),
    Var::GpLengthScale(2),
    Var::GpSignalStd,
    Var::GpNoiseStd,
    Var::GpLinearWeight,
    Var::LibraryPath,
];

fn all_candidates() -> impl Iterator<Item = Var> {
    (0..MAX_CANDIDATES).flat_map(|k| (0..3).map(move |a| Var::Candidate(k, a)))
}

/// The inputs and `initial = exact` parameters an output's value at the end of
/// Initialization Mode depends on (FMI 2.0 §2.2.8, `InitialUnknowns`
/// `dependencies`). After initialisation no output depends directly on an input:
/// outputs change only in `fmi2DoStep`.
pub fn initial_dependencies(output: Var) -> Vec<Var> {
    let mut knowns = Vec::new();
    match output {
        // q_ref = q_meas
        Var::QRef(j) => knowns.push(Var::QMeas(j)),
        // x_ref = FK(q_meas) of the arm in robot_description
        Var::XRefPosition(_) | Var::XRefOrientation(_) => {
            knowns.extend((0..N_JOINTS).map(Var::QMeas));
            knowns.push(Var::RobotDescription);
        }
        Var::Uncertainty | Var::Confident => {
            knowns.extend((0..3).map(Var::GoalPosition));
            knowns.extend(LIBRARY_KNOWNS);
            if output == Var::Confident {
                knowns.push(Var::UTrig);
            }
        }
        Var::CandidateU(k) => {
            knowns.extend((0..3).map(|a| Var::Candidate(k, a)));
            knowns.push(Var::CandidatesN);
            knowns.extend(LIBRARY_KNOWNS);
        }
        Var::NextRequest | Var::AllConfident => {
            knowns.extend(all_candidates());
            knowns.extend([Var::CandidatesN, Var::UTrig]);
            knowns.extend(LIBRARY_KNOWNS);
            if output == Var::NextRequest {
                knowns.extend([Var::Policy, Var::Seed]);
            }
        }
        Var::NDemos => knowns.push(Var::LibraryPath),
        // request_demo, executing, phase, ik_residual, event, event_count start at zero.
        _ => {}
    }
    knowns
}

/// The GUID of the table (see [`table_guid`]).
pub fn guid(table: &[Variable]) -> String {
    table_guid("GpDmpActiveLearner", table)
}

#[cfg(test)]
mod tests {
    use super::*;
    use fmi2_cs::model::Causality;
    use std::collections::HashSet;

    #[test]
    fn value_references_are_indices_and_names_unique() {
        let table = table();
        let mut names = HashSet::new();
        for (i, v) in table.iter().enumerate() {
            assert_eq!(v.value_reference as usize, i);
            assert!(names.insert(v.name.clone()), "duplicate {}", v.name);
        }
        assert!(
            names.contains("candidate[32].z")
                && names.contains("candidate_u[32]")
                && names.contains("q_ref[7]")
        );
    }

    #[test]
    fn outputs_have_no_start_and_others_do() {
        for v in table() {
            let has_start = !matches!(v.start, Start::None(_));
            assert_eq!(has_start, v.causality != Causality::Output, "{}", v.name);
        }
    }

    #[test]
    fn guid_follows_the_interface() {
        let table = table();
        let guid = guid(&table);
        assert_eq!(guid.len(), 38);
        assert_eq!(guid, super::guid(&super::table()));
        let mut renamed = table.clone();
        renamed[0].name = "u_threshold".into();
        assert_ne!(guid, super::guid(&renamed));
        let mut restarted = table;
        restarted[0].start = Start::Real(0.1);
        assert_ne!(guid, super::guid(&restarted));
    }
}
