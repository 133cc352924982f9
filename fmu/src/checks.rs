//! The core's bounds ([`gpdmp_core::limits`]) applied to the FMU's parameters, inputs
//! and outputs as a whole: a setter checks the values it would leave, and a restored
//! state (FMI 2.0 §2.1.8) is checked before it is used.

use gpdmp_core::limits::{
    LimitError, MAX_DEMONSTRATIONS, MAX_DMP_GAIN, MAX_DURATION, MAX_JOINT_ANGLE, MAX_N_BASIS,
    MAX_N_SAMPLES, MAX_PHASE_DECAY, MIN_DURATION, MIN_N_SAMPLES, check_coordinates, check_path,
    check_positive, check_range, check_real,
};

use crate::interface::{Inputs, MAX_CANDIDATES, Outputs, Parameters};

/// Every parameter within its documented bounds (the module table).
pub fn check_parameters(p: &Parameters) -> Result<(), LimitError> {
    check_positive("u_trig", p.u_trig, f64::MAX)?;
    check_range("n_samples", p.n_samples, MIN_N_SAMPLES, MAX_N_SAMPLES)?;
    // Above half the peak speed the "idle" ends would be the movement itself.
    check_real("demo.trim_speed", p.trim_speed, 0.0, 0.5)?;
    check_real("duration", p.duration, MIN_DURATION, MAX_DURATION)?;
    check_range("dmp.n_basis", p.dmp.n_basis, 1, MAX_N_BASIS)?;
    check_positive("dmp.alpha_y", p.dmp.alpha_y, MAX_DMP_GAIN)?;
    check_positive("dmp.beta_y", p.dmp.beta_y, MAX_DMP_GAIN)?;
    check_positive("dmp.alpha_z", p.dmp.alpha_z, MAX_PHASE_DECAY)?;
    p.gp.check_bounds()?;
    check_path("library_path", &p.library_path)?;
    check_path("robot_description", &p.robot_description)?;
    check_range("candidates.n", p.candidates_n, 0, MAX_CANDIDATES)?;
    check_coordinates("candidate", p.candidates.as_flattened())
}

/// Every input finite and within its bounds. The goal quaternion's norm is checked
/// where it is used (a zero quaternion is a refused command, not a bad state).
pub fn check_inputs(i: &Inputs) -> Result<(), LimitError> {
    check_coordinates("goal", &i.goal_position)?;
    for c in i.goal_orientation {
        check_real("goal orientation component", c, -f64::MAX, f64::MAX)?;
    }
    for q in i.q_meas {
        check_real("q_meas", q, -MAX_JOINT_ANGLE, MAX_JOINT_ANGLE)?;
    }
    Ok(())
}

/// Every output finite, with one `candidate_u` per candidate slot.
pub fn check_outputs(o: &Outputs) -> Result<(), LimitError> {
    check_range(
        "the number of candidate_u values",
        o.candidate_u.len(),
        MAX_CANDIDATES,
        MAX_CANDIDATES,
    )?;
    let reals = o
        .q_ref
        .iter()
        .chain(&o.x_ref_position)
        .chain(&o.x_ref_orientation)
        .chain(&o.candidate_u)
        .chain([&o.uncertainty, &o.phase, &o.ik_residual]);
    for v in reals {
        check_real("output", *v, -f64::MAX, f64::MAX)?;
    }
    check_range(
        "n_demos",
        usize::try_from(o.n_demos).unwrap_or(usize::MAX),
        0,
        MAX_DEMONSTRATIONS,
    )
}

#[cfg(test)]
mod tests {
    use super::*;
    use gpdmp_core::dmp::DmpSettings;
    use gpdmp_core::gp::{GpSettings, Hyperparameters};
    use gpdmp_core::limits::MAX_PATH_BYTES;

    #[test]
    fn the_defaults_pass_and_each_bound_is_enforced() {
        let p = Parameters::default();
        assert_eq!(check_parameters(&p), Ok(()));
        assert_eq!(check_inputs(&Inputs::default()), Ok(()));
        let o = Outputs {
            candidate_u: vec![0.0; MAX_CANDIDATES],
            ..Outputs::default()
        };
        assert_eq!(check_outputs(&o), Ok(()));
        let bad: Vec<(&str, Parameters)> = vec![
            (
                "n_samples",
                Parameters {
                    n_samples: 1_000_000_000_000,
                    ..p.clone()
                },
            ),
            (
                "duration",
                Parameters {
                    duration: 1e-300,
                    ..p.clone()
                },
            ),
            (
                "duration",
                Parameters {
                    duration: 1e300,
                    ..p.clone()
                },
            ),
            (
                "u_trig",
                Parameters {
                    u_trig: f64::NAN,
                    ..p.clone()
                },
            ),
            (
                "dmp.n_basis",
                Parameters {
                    dmp: DmpSettings {
                        n_basis: 1_000_000_000,
                        ..p.dmp
                    },
                    ..p.clone()
                },
            ),
            (
                "dmp.alpha_z",
                Parameters {
                    dmp: DmpSettings {
                        alpha_z: 1e300,
                        ..p.dmp
                    },
                    ..p.clone()
                },
            ),
            (
                "candidates.n",
                Parameters {
                    candidates_n: MAX_CANDIDATES + 1,
                    ..p.clone()
                },
            ),
            (
                "candidate",
                Parameters {
                    candidates: [[1e300; 3]; MAX_CANDIDATES],
                    ..p.clone()
                },
            ),
            (
                "library_path",
                Parameters {
                    library_path: "x".repeat(MAX_PATH_BYTES + 1),
                    ..p.clone()
                },
            ),
            (
                "gp.linear_weight",
                Parameters {
                    gp: GpSettings {
                        linear_weight: 1e9,
                        ..p.gp
                    },
                    ..p.clone()
                },
            ),
            // Each within its own bounds, but a noise ratio no stored kernel may hold.
            (
                "gp.noise_std / gp.signal_std",
                Parameters {
                    gp: GpSettings {
                        initial: Hyperparameters {
                            signal_std: 1e-6,
                            ..p.gp.initial
                        },
                        ..p.gp
                    },
                    ..p.clone()
                },
            ),
        ];
        for (what, parameters) in bad {
            let err = check_parameters(&parameters).unwrap_err();
            assert!(err.to_string().starts_with(what), "{what}: {err}");
        }
        let goal = Inputs {
            goal_position: [0.5, f64::INFINITY, 0.0],
            ..Inputs::default()
        };
        assert!(check_inputs(&goal).is_err());
        let q = Inputs {
            q_meas: [1e300; 7],
            ..Inputs::default()
        };
        assert!(check_inputs(&q).is_err());
        assert!(
            check_outputs(&Outputs::default()).is_err(),
            "candidate_u = []"
        );
        let nan = Outputs {
            uncertainty: f64::NAN,
            ..o
        };
        assert!(check_outputs(&nan).is_err());
    }
}
