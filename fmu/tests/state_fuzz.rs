//! Fuzzes the two ways stored data enters an instance — a serialised FMU state
//! (`fmi2DeSerializeFMUstate`) and a library file — with structured mutations of real
//! ones: any number replaced by an extreme value, arrays emptied or cut, fields dropped,
//! bytes flipped. Every mutant must be refused with an error or, if accepted, give an
//! instance that steps through teaching and executing without a panic, a hang or an
//! abort, with finite outputs and a state that restores again. Bounded to run in
//! seconds; every case runs under a deadline ([`CASE_DEADLINE`]) on a thread of its
//! own, so a mutant that makes the learner hang fails the test instead of stalling CI.

use std::path::Path;
use std::sync::OnceLock;
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::Duration;

use fmi2_cs::model::{Failure, Model, Notes};
use gpdmp_core::library::Library;
use gpdmp_fmu::interface::{MAX_CANDIDATES, N_JOINTS, Var};
use gpdmp_fmu::learner::Learner;
use proptest::prelude::*;
use serde_json::Value;

const Q_HOME: [f64; N_JOINTS] = [0.0, 0.5, 0.0, -1.2, 0.0, 0.9, 0.0];
const Q_REACH: [f64; N_JOINTS] = [0.6, 0.9, 0.2, -0.8, 0.1, 0.7, 0.3];
const H: f64 = 0.01;
/// Longest a case may take: a case takes well under a second, in a debug build too.
const CASE_DEADLINE: Duration = Duration::from_secs(30);

/// Why a fuzz case failed.
#[derive(Debug, thiserror::Error)]
enum CaseFailure {
    #[error("the case did not finish within {0:?}: a hang")]
    Hang(Duration),
    #[error("the case panicked")]
    Panicked,
    #[error("{var:?} = {value}")]
    NonFiniteOutput { var: Var, value: f64 },
    #[error("the state does not serialise: {0}")]
    NotSerialised(#[source] Failure),
    #[error("its own state does not restore: {0}")]
    NotRestored(#[source] Failure),
}

/// Runs `case` on its own thread and waits at most `deadline` for it. A case past
/// its deadline is a failure (its thread is left to the end of the process); a case
/// that panicked is one too.
fn within<T: Send + 'static>(
    deadline: Duration,
    case: impl FnOnce() -> T + Send + 'static,
) -> Result<T, CaseFailure> {
    let (done, result) = channel();
    std::thread::spawn(move || {
        let _ = done.send(case());
    });
    match result.recv_timeout(deadline) {
        Ok(value) => Ok(value),
        Err(RecvTimeoutError::Timeout) => Err(CaseFailure::Hang(deadline)),
        Err(RecvTimeoutError::Disconnected) => Err(CaseFailure::Panicked),
    }
}

#[test]
fn the_watchdog_fails_a_case_that_hangs_and_passes_one_that_ends() {
    let hang = within(Duration::from_millis(50), || {
        std::thread::sleep(Duration::from_secs(3600));
    });
    assert!(matches!(hang, Err(CaseFailure::Hang(d)) if d == Duration::from_millis(50)));
    assert!(matches!(within(Duration::from_secs(5), || 7), Ok(7)));
    let panicked = within(Duration::from_secs(5), || panic!("on purpose"));
    assert!(matches!(panicked, Err::<(), _>(CaseFailure::Panicked)));
}

fn resources() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../models/arm")
}

fn step(learner: &mut Learner, time: &mut f64) {
    // A refused step is fine; a panic is not.
    let _ = learner.do_step(*time, H, &mut Notes::default());
    *time += H;
}

fn set_q(learner: &mut Learner, q: &[f64; N_JOINTS]) {
    for (j, v) in q.iter().enumerate() {
        let _ = learner.set_real(Var::QMeas(j), *v);
    }
}

/// Teaches one reach (20 samples) and steps once more.
fn teach(learner: &mut Learner, time: &mut f64) {
    let _ = learner.set_boolean(Var::Teach, true);
    for k in 0..=30 {
        let s = k as f64 / 30.0;
        let q: [f64; N_JOINTS] = std::array::from_fn(|j| Q_HOME[j] + (Q_REACH[j] - Q_HOME[j]) * s);
        set_q(learner, &q);
        step(learner, time);
    }
    let _ = learner.set_boolean(Var::Teach, false);
    step(learner, time);
}

/// The serialised state of an instance that learned one demonstration and is in the
/// middle of a movement, with candidates set.
fn seed_state() -> &'static Vec<u8> {
    static STATE: OnceLock<Vec<u8>> = OnceLock::new();
    STATE.get_or_init(|| {
        let mut learner = Learner::instantiate(Some(&resources())).unwrap();
        learner.set_integer(Var::NSamples, 20).unwrap();
        learner.set_real(Var::UTrig, 1.0).unwrap();
        learner.set_real(Var::Duration, 0.2).unwrap();
        learner.set_integer(Var::CandidatesN, 2).unwrap();
        learner.set_real(Var::Candidate(1, 1), 0.2).unwrap();
        set_q(&mut learner, &Q_HOME);
        learner.exit_initialization(&mut Notes::default()).unwrap();
        let mut time = 0.0;
        teach(&mut learner, &mut time);
        set_q(&mut learner, &Q_HOME);
        learner.set_boolean(Var::Execute, true).unwrap();
        for _ in 0..5 {
            step(&mut learner, &mut time);
        }
        learner.to_bytes().unwrap()
    })
}

/// Values a hostile payload puts into a number.
fn extreme() -> impl Strategy<Value = Value> {
    prop_oneof![
        Just(serde_json::json!(0)),
        Just(serde_json::json!(-1)),
        Just(serde_json::json!(1)),
        Just(serde_json::json!(2)),
        Just(serde_json::json!(1e-300)),
        Just(serde_json::json!(-1e300)),
        Just(serde_json::json!(1e300)),
        Just(serde_json::json!(1_000_000_000_000u64)),
        Just(serde_json::json!(2_000_000_000_000_000_000u64)),
        Just(serde_json::json!(u64::MAX)),
        Just(serde_json::json!(i64::MIN)),
        Just(serde_json::json!(1_000_000_000)),
        Just(Value::Null),
        Just(serde_json::json!([])),
        (-10.0..10.0f64).prop_map(|v| serde_json::json!(v)),
    ]
}

/// Every leaf and array of a JSON value, as JSON pointers.
fn pointers(value: &Value, here: String, out: &mut Vec<String>) {
    match value {
        Value::Object(map) => {
            for (k, v) in map {
                pointers(v, format!("{here}/{k}"), out);
            }
        }
        Value::Array(items) => {
            out.push(here.clone());
            // Large arrays (the positions): a few elements are enough.
            for (i, v) in items.iter().enumerate().take(3) {
                pointers(v, format!("{here}/{i}"), out);
            }
        }
        _ => out.push(here),
    }
}

#[derive(Debug, Clone)]
enum Mutation {
    Replace(prop::sample::Index, Value),
    Truncate(prop::sample::Index, usize),
    Remove(prop::sample::Index),
    FlipByte(prop::sample::Index, u8),
}

fn mutation() -> impl Strategy<Value = Mutation> {
    prop_oneof![
        6 => (any::<prop::sample::Index>(), extreme()).prop_map(|(i, v)| Mutation::Replace(i, v)),
        2 => (any::<prop::sample::Index>(), 0..3usize).prop_map(|(i, n)| Mutation::Truncate(i, n)),
        1 => any::<prop::sample::Index>().prop_map(Mutation::Remove),
        1 => (any::<prop::sample::Index>(), any::<u8>()).prop_map(|(i, b)| Mutation::FlipByte(i, b)),
    ]
}

/// Applies the mutations to a JSON document.
fn mutate(bytes: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut doc: Value = serde_json::from_slice(bytes).unwrap();
    let mut raw = None;
    for m in mutations {
        let mut all = Vec::new();
        pointers(&doc, String::new(), &mut all);
        match m {
            Mutation::Replace(i, v) => {
                if let Some(slot) = doc.pointer_mut(&all[i.index(all.len())]) {
                    *slot = v.clone();
                }
            }
            Mutation::Truncate(i, n) => {
                if let Some(Value::Array(a)) = doc.pointer_mut(&all[i.index(all.len())]) {
                    a.truncate(*n);
                }
            }
            Mutation::Remove(i) => {
                let p = &all[i.index(all.len())];
                if let Some((parent, key)) = p.rsplit_once('/')
                    && let Some(Value::Object(map)) = doc.pointer_mut(parent)
                {
                    map.remove(key);
                }
            }
            Mutation::FlipByte(i, b) => raw = Some((*i, *b)),
        }
    }
    let mut out = serde_json::to_vec(&doc).unwrap();
    if let Some((i, b)) = raw {
        let k = i.index(out.len());
        out[k] = b;
    }
    out
}

/// The library embedded in a state, mutated as a document of its own.
fn mutate_embedded_library(state: &[u8], mutations: &[Mutation]) -> Vec<u8> {
    let mut doc: Value = serde_json::from_slice(state).unwrap();
    let bytes: Vec<u8> = serde_json::from_value(doc["session"]["library"].clone()).unwrap();
    let mutated = mutate(&bytes, mutations);
    doc["session"]["library"] = serde_json::to_value(mutated).unwrap();
    serde_json::to_vec(&doc).unwrap()
}

fn finite_outputs(learner: &Learner) -> Result<(), CaseFailure> {
    let mut reals: Vec<(Var, f64)> = Vec::new();
    for j in 0..N_JOINTS {
        reals.push((Var::QRef(j), learner.get_real(Var::QRef(j))));
    }
    for a in 0..3 {
        reals.push((Var::XRefPosition(a), learner.get_real(Var::XRefPosition(a))));
    }
    for c in 0..4 {
        reals.push((
            Var::XRefOrientation(c),
            learner.get_real(Var::XRefOrientation(c)),
        ));
    }
    for k in 0..MAX_CANDIDATES {
        reals.push((Var::CandidateU(k), learner.get_real(Var::CandidateU(k))));
    }
    for v in [Var::Uncertainty, Var::Phase, Var::IkResidual] {
        reals.push((v, learner.get_real(v)));
    }
    match reals.iter().find(|(_, x)| !x.is_finite()) {
        Some(&(var, value)) => Err(CaseFailure::NonFiniteOutput { var, value }),
        None => Ok(()),
    }
}

/// An accepted state must step, teach and execute, keep its outputs finite and
/// serialise to a state that restores.
fn exercise(restored: &mut Learner) -> Result<(), CaseFailure> {
    let mut time = 0.0;
    for _ in 0..3 {
        step(restored, &mut time);
    }
    let _ = restored.set_boolean(Var::Execute, false);
    teach(restored, &mut time);
    let _ = restored.set_boolean(Var::Execute, true);
    for _ in 0..5 {
        step(restored, &mut time);
    }
    finite_outputs(restored)?;
    let again = restored.to_bytes().map_err(CaseFailure::NotSerialised)?;
    restored
        .restore(&again)
        .map(|_| ())
        .map_err(CaseFailure::NotRestored)
}

/// The case the fuzzer found (a stored library's linear weight replaced by 1e9): such a
/// setting gave kernels no library may hold, so a state that restored once could not
/// restore its own serialisation. Now the embedded library, and with it the state, is
/// refused; a weight within the bounds still restores and works.
#[test]
fn a_library_setting_whose_kernels_could_not_be_saved_is_refused() {
    let with_weight = |weight: f64| {
        let mut doc: Value = serde_json::from_slice(seed_state()).unwrap();
        let bytes: Vec<u8> = serde_json::from_value(doc["session"]["library"].clone()).unwrap();
        let mut library: Value = serde_json::from_slice(&bytes).unwrap();
        library["gp"]["linear_weight"] = Value::from(weight);
        doc["session"]["library"] =
            serde_json::to_value(serde_json::to_vec(&library).unwrap()).unwrap();
        serde_json::to_vec(&doc).unwrap()
    };
    match template().restore(&with_weight(1e9)) {
        Ok(_) => panic!("a library weight of 1e9 was accepted"),
        Err(err) => assert!(err.to_string().contains("gp.linear_weight"), "{err}"),
    }
    let Ok(mut restored) = template().restore(&with_weight(50.0)) else {
        panic!("a library weight of 50 was refused");
    };
    exercise(&mut restored).unwrap();
}

fn template() -> &'static Learner {
    static TEMPLATE: OnceLock<Learner> = OnceLock::new();
    TEMPLATE.get_or_init(|| Learner::instantiate(Some(&resources())).unwrap())
}

proptest! {
    // 256 cases each by default (seconds); GPDMP_FUZZ_CASES=N for a longer run.
    #![proptest_config(ProptestConfig {
        cases: std::env::var("GPDMP_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(256),
        failure_persistence: None,
        // A hanging case costs CASE_DEADLINE per shrinking step.
        max_shrink_time: 120_000,
        ..ProptestConfig::default()
    })]

    #[test]
    fn mutated_states_are_refused_or_work(
        mutations in prop::collection::vec(mutation(), 1..4),
        inside_library in any::<bool>(),
    ) {
        let state = seed_state();
        let bytes = if inside_library {
            mutate_embedded_library(state, &mutations)
        } else {
            mutate(state, &mutations)
        };
        let outcome = within(CASE_DEADLINE, move || match template().restore(&bytes) {
            Ok(mut restored) => exercise(&mut restored),
            Err(_) => Ok(()),
        });
        if let Err(failure) = outcome.and_then(|r| r) {
            return Err(TestCaseError::fail(failure.to_string()));
        }
    }

    /// A library that loads must also save: re-fitted with its own settings, it loads again.
    #[test]
    fn mutated_library_files_are_refused_or_load(mutations in prop::collection::vec(mutation(), 1..4)) {
        let mut doc: Value = serde_json::from_slice(seed_state()).unwrap();
        let library: Vec<u8> = serde_json::from_value(doc["session"]["library"].take()).unwrap();
        let bytes = mutate(&library, &mutations);
        let outcome = within(CASE_DEADLINE, move || {
            let Ok(mut gp) = Library::from_bytes(&bytes).and_then(|l| l.to_gp()) else {
                return Ok(());
            };
            if gp.n_demos() > 0 && gp.refit().is_err() {
                return Ok(());
            }
            Library::from_bytes(&Library::from_gp(&gp).to_bytes()).map(|_| ())
        });
        match outcome {
            Err(failure) => return Err(TestCaseError::fail(failure.to_string())),
            Ok(Err(reload)) => {
                return Err(TestCaseError::fail(format!("loaded, but its re-fit does not load again: {reload}")));
            }
            Ok(Ok(())) => {}
        }
    }
}
