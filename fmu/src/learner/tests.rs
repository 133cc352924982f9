//! Algorithm 1 through the FMI glue: teaching, requests, movements, bounds and states.

use super::algorithm::quaternion_components;
use super::*;
use crate::interface::{Inputs, N_JOINTS};
use gpdmp_core::demonstration::Demonstration;
use gpdmp_core::gp::GpSettings;
use gpdmp_core::refit::INLINE_REFIT_MAX_DEMOS;
use nalgebra::{Isometry3, UnitQuaternion, Vector3};

const Q_HOME: [f64; N_JOINTS] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
const Q_REACH: [f64; N_JOINTS] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];
const H: f64 = 0.01;

fn initialised() -> (Learner, f64) {
    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
    let mut learner = Learner::instantiate(Some(&resources)).unwrap();
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    learner.exit_initialization(&mut Notes::default()).unwrap();
    (learner, 0.0)
}

/// Every joint of `q` within one step's speed cap of `previous` (step `k`).
fn assert_capped(previous: &[f64; N_JOINTS], q: &[f64; N_JOINTS], k: usize) {
    for j in 0..N_JOINTS {
        assert!(
            (q[j] - previous[j]).abs() <= MAX_JOINT_SPEED * H + 1e-12,
            "step {k}: joint {j} jumped {} rad",
            q[j] - previous[j]
        );
    }
}

/// An initialised learner whose library is the file at `path`.
fn initialised_on(path: &Path) -> Learner {
    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
    let mut learner = Learner::instantiate(Some(&resources)).unwrap();
    learner
        .set_string(Var::LibraryPath, path.to_str().unwrap())
        .unwrap();
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    learner.exit_initialization(&mut Notes::default()).unwrap();
    learner
}

/// `n` straight reaches of 100 samples, their goals `spacing` (x, -y) apart.
fn straight_reaches(n: usize, spacing: (f64, f64)) -> Library {
    let mut library = Library::new(100, GpSettings::default()).unwrap();
    let start = Vector3::new(0.3, 0.0, 0.4);
    for k in 0..n {
        let goal = Vector3::new(0.35 + spacing.0 * k as f64, 0.2 - spacing.1 * k as f64, 0.2);
        let positions = (0..100)
            .map(|i| start + (goal - start) * (i as f64 / 99.0))
            .collect();
        library
            .push(Demonstration::from_resampled(positions, UnitQuaternion::identity()).unwrap())
            .unwrap();
    }
    library
}

fn step(learner: &mut Learner, time: &mut f64) -> Notes {
    let mut notes = Notes::default();
    learner.do_step(*time, H, &mut notes).unwrap();
    *time += H;
    notes
}

fn teach(learner: &mut Learner, time: &mut f64, to: &[f64; N_JOINTS]) -> Notes {
    learner.set_boolean(Var::Teach, true).unwrap();
    for k in 0..=100 {
        let s = k as f64 / 100.0;
        for j in 0..N_JOINTS {
            learner
                .set_real(Var::QMeas(j), Q_HOME[j] + (to[j] - Q_HOME[j]) * s)
                .unwrap();
        }
        step(learner, time);
    }
    learner.set_boolean(Var::Teach, false).unwrap();
    step(learner, time)
}

#[test]
fn falling_teach_edge_adds_the_recorded_hand_trajectory() {
    let (mut learner, mut time) = initialised();
    let notes = teach(&mut learner, &mut time, &Q_REACH);
    assert_eq!(learner.get_integer(Var::NDemos), 1);
    assert!(
        notes
            .events
            .iter()
            .any(|e| e.contains("demonstration 1 added")),
        "{notes:?}"
    );
    let session = learner.session.as_ref().unwrap();
    let context = session.gp.demonstrations()[0].context();
    let reached = session.arm.forward(&Q_REACH).translation.vector;
    assert!(
        (context - reached).norm() < 1e-12,
        "the context is the FK of the last q_meas"
    );
}

#[test]
fn a_recording_that_does_not_move_is_rejected_with_a_warning() {
    let (mut learner, mut time) = initialised();
    let notes = teach(&mut learner, &mut time, &Q_HOME);
    assert_eq!(learner.get_integer(Var::NDemos), 0);
    assert_eq!(
        learner.get_integer(Var::Event),
        Event::DemonstrationNotMoving.code()
    );
    assert_eq!(learner.get_integer(Var::EventCount), 1);
    assert!(
        notes.warnings.iter().any(|w| w.contains("rejected")),
        "{notes:?}"
    );
}

#[test]
fn execute_without_confidence_requests_and_holds_the_arm() {
    let (mut learner, mut time) = initialised();
    let held = learner.state.outputs.q_ref;
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, &mut time);
    assert!(learner.get_boolean(Var::RequestDemo));
    assert!(!learner.get_boolean(Var::Executing));
    assert_eq!(learner.state.outputs.q_ref, held);
    teach(&mut learner, &mut time, &Q_REACH);
    assert!(
        !learner.get_boolean(Var::RequestDemo),
        "a new demonstration answers the request"
    );
}

#[test]
fn execute_while_teaching_is_ignored_with_a_warning() {
    let (mut learner, mut time) = initialised();
    learner.set_boolean(Var::Teach, true).unwrap();
    step(&mut learner, &mut time);
    learner.set_boolean(Var::Execute, true).unwrap();
    let notes = step(&mut learner, &mut time);
    assert!(
        notes
            .warnings
            .iter()
            .any(|w| w.contains("ignored while teach")),
        "{notes:?}"
    );
    assert!(!learner.get_boolean(Var::RequestDemo) && !learner.get_boolean(Var::Executing));
}

#[test]
fn invalid_values_are_refused_and_not_stored() {
    let (mut learner, _) = initialised();
    assert!(learner.set_real(Var::GoalPosition(0), f64::NAN).is_err());
    assert!(learner.set_real(Var::GoalPosition(1), 11.0).is_err());
    assert!(learner.set_real(Var::QMeas(2), f64::INFINITY).is_err());
    assert!(learner.set_real(Var::Duration, 0.0).is_err());
    assert!(learner.set_integer(Var::Policy, 0).is_err());
    assert!(learner.set_integer(Var::GpTreatment, 3).is_err());
    assert_eq!(
        learner.get_integer(Var::GpTreatment),
        treatment_code(Parameters::default().gp.treatment)
    );
    assert!(learner.set_integer(Var::GpAmplitudeSharing, 0).is_err());
    assert_eq!(
        learner.get_integer(Var::GpAmplitudeSharing),
        sharing_code(Parameters::default().gp.sharing)
    );
    assert!(learner.set_integer(Var::GpNoiseSharing, 4).is_err());
    assert_eq!(
        learner.get_integer(Var::GpNoiseSharing),
        noise_sharing_code(Parameters::default().gp.noise)
    );
    for w in [-0.1, f64::NAN, 101.0] {
        assert!(learner.set_real(Var::GpLinearWeight, w).is_err(), "{w}");
    }
    assert_eq!(
        learner.get_real(Var::GpLinearWeight),
        Parameters::default().gp.linear_weight
    );
    assert!(learner.set_integer(Var::CandidatesN, -1).is_err());
    assert_eq!(
        learner.get_real(Var::GoalPosition(0)),
        Inputs::default().goal_position[0]
    );
    assert_eq!(
        learner.get_real(Var::Duration),
        Parameters::default().duration
    );
}

#[test]
fn outputs_in_initialization_mode_are_those_of_the_exit() {
    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
    let mut learner = Learner::instantiate(Some(&resources)).unwrap();
    learner.set_integer(Var::CandidatesN, 2).unwrap();
    learner.set_real(Var::Candidate(1, 0), 0.4).unwrap();
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    let mut notes = Notes::default();
    learner.update_initial_outputs(&mut notes).unwrap();
    let during = learner.state.outputs.clone();
    assert_eq!(during.q_ref, Q_HOME);
    let q = during.x_ref_orientation;
    let norm = q.iter().map(|c| c * c).sum::<f64>().sqrt();
    assert!((norm - 1.0).abs() < 1e-12, "unit quaternion, got {q:?}");
    assert!(during.uncertainty > 0.09 && !during.confident);
    assert!(during.candidate_u[..2].iter().all(|u| *u > 0.09));
    assert!(during.next_request == 1 || during.next_request == 2);
    learner.exit_initialization(&mut notes).unwrap();
    assert_eq!(learner.state.outputs, during);
}

#[test]
fn all_confident_is_false_without_candidates() {
    let (mut learner, mut time) = initialised();
    learner.set_real(Var::UTrig, 100.0).unwrap();
    step(&mut learner, &mut time);
    assert!(learner.get_boolean(Var::Confident));
    assert!(!learner.get_boolean(Var::AllConfident));
    learner.set_integer(Var::CandidatesN, 1).unwrap();
    step(&mut learner, &mut time);
    assert!(learner.get_boolean(Var::AllConfident));
}

/// Teaches the linear joint move of [`teach`] (it ends while the hand still moves),
/// sets the goal to the demonstration's end and the arm back to `Q_HOME`.
fn taught_and_aimed() -> (Learner, Isometry3<f64>) {
    let (mut learner, mut time) = initialised();
    teach(&mut learner, &mut time, &Q_REACH);
    learner.set_real(Var::UTrig, 10.0).unwrap();
    let arm = Arc::clone(&learner.session.as_ref().unwrap().arm);
    let goal = arm.forward(&Q_REACH);
    let position: [f64; 3] = goal.translation.vector.into();
    let orientation = quaternion_components(&goal.rotation);
    for (a, x) in position.iter().enumerate() {
        learner.set_real(Var::GoalPosition(a), *x).unwrap();
    }
    for (c, q) in orientation.iter().enumerate() {
        learner.set_real(Var::GoalOrientation(c), *q).unwrap();
    }
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    (learner, goal)
}

#[test]
fn a_movement_ends_at_duration_on_the_goal_whatever_the_step_and_clock() {
    let (taught, goal) = taught_and_aimed();
    let duration = taught.settings.parameters.duration;
    for h in [0.001, 0.002, 0.005, 0.01, 0.02, 0.05] {
        for accumulated in [false, true] {
            let mut learner = taught.clone();
            let t0 = 7.3;
            let mut t = t0;
            let mut k = 0;
            let mut notes = Notes::default();
            learner.set_boolean(Var::Execute, true).unwrap();
            loop {
                let time = if accumulated { t } else { t0 + k as f64 * h };
                learner.do_step(time, h, &mut notes).unwrap();
                (t, k) = (t + h, k + 1);
                if !learner.get_boolean(Var::Executing) {
                    break;
                }
                let q = learner.state.outputs.q_ref;
                for (j, q) in q.iter().enumerate() {
                    learner.set_real(Var::QMeas(j), *q).unwrap();
                }
                assert!(k < 10_000, "the movement never ends");
            }
            assert_eq!(
                k,
                (duration / h).round() as usize,
                "h = {h}, accumulated = {accumulated}: steps of the movement"
            );
            let x_ref = Vector3::from(learner.state.outputs.x_ref_position);
            let error = (x_ref - goal.translation.vector).norm();
            assert!(
                error < 5e-5,
                "h = {h}, accumulated = {accumulated}: final x_ref {error} m from the goal"
            );
        }
    }
}

#[test]
fn a_refused_command_completes_the_step_and_raises_an_event() {
    let (mut learner, _) = taught_and_aimed();
    learner.set_real(Var::GoalPosition(0), 3.0).unwrap();
    let mut notes = Notes::default();
    learner.set_boolean(Var::Execute, true).unwrap();
    learner.do_step(5.0, H, &mut notes).unwrap();
    assert_eq!(
        learner.get_integer(Var::Event),
        Event::GoalOutOfReach.code()
    );
    assert_eq!(learner.get_integer(Var::EventCount), 1);
    assert!(!learner.get_boolean(Var::Executing));
    assert!(
        notes.warnings.iter().any(|w| w.contains("out of reach")),
        "{notes:?}"
    );
    learner.set_boolean(Var::Execute, false).unwrap();
    for c in 0..4 {
        learner.set_real(Var::GoalOrientation(c), 0.0).unwrap();
    }
    learner.do_step(5.0 + H, H, &mut notes).unwrap();
    learner.set_boolean(Var::Execute, true).unwrap();
    learner.do_step(5.0 + 2.0 * H, H, &mut notes).unwrap();
    assert_eq!(
        learner.get_integer(Var::Event),
        Event::InvalidGoalOrientation.code()
    );
    assert_eq!(learner.get_integer(Var::EventCount), 2);
}

/// Teaches one reach with N samples and executes it at its own goal; returns the
/// distance (m) between x_ref and the goal when the movement has ended.
fn end_error(n_samples: usize) -> f64 {
    let resources = Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm");
    let mut learner = Learner::instantiate(Some(&resources)).unwrap();
    learner
        .set_integer(Var::NSamples, n_samples as i32)
        .unwrap();
    learner.set_real(Var::UTrig, 10.0).unwrap();
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    learner.exit_initialization(&mut Notes::default()).unwrap();
    let mut time = 0.0;
    teach(&mut learner, &mut time, &Q_REACH);
    let goal = learner.session.as_ref().unwrap().arm.forward(&Q_REACH);
    for (a, x) in goal.translation.vector.iter().enumerate() {
        learner.set_real(Var::GoalPosition(a), *x).unwrap();
    }
    let q = goal.rotation;
    for (c, v) in [q.w, q.i, q.j, q.k].iter().enumerate() {
        learner.set_real(Var::GoalOrientation(c), *v).unwrap();
    }
    for (j, q) in Q_HOME.iter().enumerate() {
        learner.set_real(Var::QMeas(j), *q).unwrap();
    }
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, &mut time);
    assert!(
        learner.state.outputs.executing,
        "N = {n_samples}: the movement started"
    );
    for _ in 0..1000 {
        if !learner.state.outputs.executing {
            break;
        }
        step(&mut learner, &mut time);
    }
    assert!(
        !learner.state.outputs.executing,
        "N = {n_samples}: the movement ended"
    );
    (Vector3::from(learner.state.outputs.x_ref_position) - goal.translation.vector).norm()
}

#[test]
fn from_the_minimum_n_samples_a_movement_ends_on_its_goal() {
    for n in [limits::MIN_N_SAMPLES, 10, 100] {
        let error = end_error(n);
        assert!(
            error < 0.05e-3,
            "N = {n}: {:.4} mm from the goal",
            error * 1e3
        );
    }
    let (mut learner, _) = initialised();
    learner.reset().unwrap();
    let below = limits::MIN_N_SAMPLES as i32 - 1;
    assert!(learner.set_integer(Var::NSamples, below).is_err());
    assert_eq!(
        learner.get_integer(Var::NSamples),
        Parameters::default().n_samples as i32
    );
}

#[test]
fn q_meas_beyond_the_limits_is_refused_and_q_ref_keeps_its_speed_bound() {
    let (mut learner, mut time) = initialised();
    let limits = learner.session.as_ref().unwrap().arm.limits().to_vec();
    // A demonstration that passes 0.5 rad beyond joint 1's upper limit is rejected.
    let mut beyond = Q_REACH;
    beyond[1] = limits[1].1 + 0.5;
    teach(&mut learner, &mut time, &beyond);
    assert_eq!(learner.get_integer(Var::NDemos), 0);
    assert_eq!(learner.state.outputs.event, Event::JointsOutOfLimits.code());
    // Execute from beyond a limit is refused with the arm held.
    teach(&mut learner, &mut time, &Q_REACH);
    learner.set_real(Var::UTrig, 10.0).unwrap();
    learner.set_real(Var::QMeas(1), limits[1].1 + 0.5).unwrap();
    let count = learner.state.outputs.event_count;
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, &mut time);
    assert!(!learner.state.outputs.executing);
    assert_eq!(learner.state.outputs.event, Event::JointsOutOfLimits.code());
    assert_eq!(learner.state.outputs.event_count, count + 1);
    // Just inside the tolerance the movement starts, and q_ref never moves faster
    // than the bound, whatever q_meas does meanwhile.
    learner.set_boolean(Var::Execute, false).unwrap();
    step(&mut learner, &mut time);
    learner
        .set_real(
            Var::QMeas(1),
            limits[1].1 + 0.5 * limits::JOINT_LIMIT_TOLERANCE,
        )
        .unwrap();
    let arm = learner.state.inputs.q_meas;
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, &mut time);
    assert!(learner.state.outputs.executing);
    let mut previous = learner.state.outputs.q_ref;
    assert_capped(&arm, &previous, 0);
    for k in 1..100 {
        learner
            .set_real(Var::QMeas(k % 7), if k % 2 == 0 { 2.0 } else { -2.0 })
            .unwrap();
        step(&mut learner, &mut time);
        let q = learner.state.outputs.q_ref;
        assert_capped(&previous, &q, k);
        previous = q;
        if k >= 2 {
            assert!(
                q[1] <= limits[1].1 + 1e-12,
                "step {k}: q_ref is brought inside the limits at the capped speed"
            );
        }
    }
    assert!(learner.set_real(Var::QMeas(0), 1e300).is_err());
}

#[test]
fn a_movement_starts_from_the_measured_posture_and_every_step_is_capped() {
    let (mut learner, _) = taught_and_aimed();
    let mut time = 5.0;
    // Held at the end of the demonstration (Q_REACH) while the arm was moved back to
    // Q_HOME by someone else: the movement starts where the arm is, not from the stale
    // reference, so the arm is never commanded back first.
    let arm = learner.state.inputs.q_meas;
    assert!((learner.state.outputs.q_ref[0] - arm[0]).abs() > 0.5);
    learner.set_boolean(Var::Execute, true).unwrap();
    step(&mut learner, &mut time);
    assert!(learner.state.outputs.executing, "the movement started");
    let mut previous = learner.state.outputs.q_ref;
    assert_capped(&arm, &previous, 0);
    for k in 1..200 {
        step(&mut learner, &mut time);
        let q = learner.state.outputs.q_ref;
        assert_capped(&previous, &q, k);
        previous = q;
    }
}

#[test]
fn a_crafted_state_is_refused_before_anything_is_allocated() {
    let (mut learner, mut time) = initialised();
    teach(&mut learner, &mut time, &Q_REACH);
    let bytes = learner.to_bytes().unwrap();
    let mut state: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
    let mut library: serde_json::Value = serde_json::from_slice(
        &serde_json::from_value::<Vec<u8>>(state["session"]["library"].clone()).unwrap(),
    )
    .unwrap();
    library["demonstrations"] = serde_json::json!([]);
    library["n_samples"] = serde_json::json!(2_000_000_000_000_000_000u64);
    state["session"]["library"] =
        serde_json::to_value(serde_json::to_vec(&library).unwrap()).unwrap();
    let Err(err) = learner.restore(&serde_json::to_vec(&state).unwrap()) else {
        panic!("the crafted state was accepted");
    };
    assert!(err.to_string().contains("n_samples"), "{err:?}");
    let crafted: [(&str, serde_json::Value); 4] = [
        (
            "/parameters/n_samples",
            serde_json::json!(1_000_000_000_000u64),
        ),
        ("/parameters/dmp/n_basis", serde_json::json!(1_000_000_000)),
        ("/outputs/candidate_u", serde_json::json!([])),
        ("/parameters/duration", serde_json::json!(1e-300)),
    ];
    for (pointer, value) in crafted {
        let mut state: serde_json::Value = serde_json::from_slice(&bytes).unwrap();
        *state.pointer_mut(pointer).unwrap() = value;
        let Err(err) = learner.restore(&serde_json::to_vec(&state).unwrap()) else {
            panic!("{pointer}: the crafted state was accepted");
        };
        assert!(err.to_string().contains("invalid"), "{pointer}: {err:?}");
    }
}

#[test]
fn demonstrations_of_another_writer_are_adopted_a_bounded_number_per_step() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("library.json");
    let mut learner = initialised_on(&path);
    // Another writer saves 20 demonstrations after this instance loaded the library.
    straight_reaches(20, (0.01, 0.02)).save(&path).unwrap();
    let mut time = 0.0;
    teach(&mut learner, &mut time, &Q_REACH);
    let mut previous = learner.get_integer(Var::NDemos);
    assert_eq!(previous, 1);
    for _ in 0..10_000 {
        step(&mut learner, &mut time);
        let n = learner.get_integer(Var::NDemos);
        assert!(
            n - previous <= ADOPTIONS_PER_STEP as i32,
            "{} adopted in one step",
            n - previous
        );
        previous = n;
        if n == 21 {
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    panic!("only {previous} of 21 demonstrations in the GPs");
}

#[test]
fn a_state_taken_during_a_background_refit_carries_its_result() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("library.json");
    straight_reaches(INLINE_REFIT_MAX_DEMOS + 5, (0.006, 0.008))
        .save(&path)
        .unwrap();
    let mut learner = initialised_on(&path);
    let mut time = 0.0;
    teach(&mut learner, &mut time, &Q_REACH);
    let session = learner.session.as_ref().unwrap();
    assert!(
        session.refit.is_some(),
        "above the inline bound the re-fit runs on the worker"
    );
    let before = session.gp.kernel();
    let restored = learner.restore(&learner.to_bytes().unwrap()).unwrap();
    let refitted = restored.session.as_ref().unwrap().gp.kernel();
    assert_ne!(
        refitted, before,
        "the state carries the re-fitted hyperparameters"
    );
    for _ in 0..10_000 {
        step(&mut learner, &mut time);
        if learner.session.as_ref().unwrap().refit.is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(1));
    }
    let session = learner.session.as_ref().unwrap();
    assert_eq!(
        session.gp.kernel(),
        refitted,
        "the instance swapped the same result in"
    );
    let goal = [Vector3::new(0.5, 0.0, 0.3)];
    let (a, b) = (
        session.gp.uncertainties(&goal)[0],
        restored.session.as_ref().unwrap().gp.uncertainties(&goal)[0],
    );
    assert!((a - b).abs() < 1e-9, "{a} vs {b}");
}

#[test]
fn serialized_state_restores_the_library_and_the_outputs() {
    let (mut learner, mut time) = initialised();
    teach(&mut learner, &mut time, &Q_REACH);
    let bytes = learner.to_bytes().unwrap();
    let restored = learner.restore(&bytes).unwrap();
    assert_eq!(restored.state.outputs, learner.state.outputs);
    assert_eq!(restored.session.as_ref().unwrap().gp.n_demos(), 1);
    assert!(learner.restore(b"{\"not\": \"a state\"}").is_err());
}
