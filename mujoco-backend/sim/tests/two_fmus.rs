//! The host's two-FMU loop (GpDmp.fmu and MujocoArm.fmu through the `fmi` importer)
//! reaches a goal 3 cm from a demonstration taught through the arm within 1 mm, without
//! contact, and ends within 1 mm of the fmpy master's loop (tests/loop/two_fmus.py).
//! Build both FMUs first with `package-fmu`.

use std::path::PathBuf;
use std::process::Command;

use gpdmp_sim::artefacts::{self, ARM_FMU, GPDMP_FMU};
use gpdmp_sim::two_fmus::run_scenario;
use nalgebra::Vector3;

fn root() -> PathBuf {
    artefacts::workspace_dir().unwrap()
}

fn fmu(name: &str) -> PathBuf {
    artefacts::packaged_fmu(name).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn the_host_loop_through_the_arm_fmu_matches_the_fmpy_master() {
    let outcome = run_scenario(&fmu(GPDMP_FMU), &fmu(ARM_FMU)).unwrap();
    assert_eq!(outcome.n_demos, 1);
    assert!(outcome.executed);
    assert!(outcome.error < 1e-3, "{outcome:?}");
    assert!(!outcome.contact, "{outcome:?}");

    let python = root().join(".venv/bin/python");
    let output = Command::new(&python)
        .arg(root().join("tests/loop/two_fmus.py"))
        .output()
        .unwrap_or_else(|e| panic!("cannot run {}: {e}", python.display()));
    assert!(
        output.status.success(),
        "{}",
        String::from_utf8_lossy(&output.stderr)
    );
    let fmpy: serde_json::Value = serde_json::from_slice(&output.stdout).unwrap();
    let hand: Vec<f64> = serde_json::from_value(fmpy["hand"].clone()).unwrap();
    let difference = (Vector3::from(outcome.hand) - Vector3::from_column_slice(&hand)).norm();
    assert!(difference < 1e-3, "host {:?}, fmpy {hand:?}", outcome.hand);
}
