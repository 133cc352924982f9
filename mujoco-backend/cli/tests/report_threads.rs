//! `gpdmp report` computes the same with one worker thread as with several: a reduced
//! report (E3 with its render, and the other conditions: E1, E2 and E3 each at two task
//! sizes and with the second teacher style, so jobs of every kind run side by side) run
//! with `--threads 1` and `--threads 3` gives the same data.json apart from the run's
//! wall time and command line; `--param` and `--teacher-bow` reach the runs. Needs
//! `target/fmu/GpDmp.fmu` (the packaging step).

use std::path::{Path, PathBuf};
use std::process::Command;

use serde_json::Value;

/// Runs the reduced report into `out` with `threads` workers; returns its data.json
/// without the fields that describe the run itself.
fn report(out: &Path, threads: usize) -> Value {
    let status = Command::new(env!("CARGO_BIN_EXE_gpdmp"))
        .args(["report", "--only", "coverage,conditions", "--seed", "1"])
        .args(["--runs", "1", "--max-requests", "2", "--seeds", "1"])
        .args(["--initial", "1", "--goals", "1"])
        .args(["--threads", &threads.to_string()])
        .arg("--out")
        .arg(out)
        .status()
        .expect("gpdmp runs");
    assert!(
        status.success(),
        "gpdmp report --threads {threads}: {status}"
    );
    let folders: Vec<PathBuf> = std::fs::read_dir(out)
        .unwrap()
        .map(|entry| entry.unwrap().path())
        .collect();
    assert_eq!(folders.len(), 1, "one report folder in {}", out.display());
    assert!(folders[0].join("render_free.png").is_file());
    let text = std::fs::read_to_string(folders[0].join("data.json")).unwrap();
    let mut data: Value = serde_json::from_str(&text).unwrap();
    let fields = data.as_object_mut().expect("data.json is an object");
    for run_field in ["elapsed_s", "command"] {
        assert!(
            fields.remove(run_field).is_some(),
            "{run_field} in data.json"
        );
    }
    data
}

#[test]
fn one_thread_and_three_threads_write_the_same_data() {
    let (one, three) = (tempfile::tempdir().unwrap(), tempfile::tempdir().unwrap());
    let serial = report(one.path(), 1);
    let parallel = report(three.path(), 3);
    let conditions = serial["conditions"].as_array().expect("conditions");
    assert_eq!(conditions.len(), 3);
    assert!(
        conditions
            .iter()
            .all(|c| c["calibration"].as_array().is_some_and(|p| !p.is_empty())),
        "every condition has calibration pairs"
    );
    assert_eq!(serial["seed_outcomes"].as_array().map(Vec::len), Some(1));
    assert_eq!(serial["renders"].as_array().map(Vec::len), Some(1));
    assert!(
        serial == parallel,
        "data.json differs between 1 and 3 threads"
    );
}

/// `--param` reaches the learner of every run and `--teacher-bow` the teacher, both
/// are listed in data.json, and a value the FMU refuses stops the report before it
/// writes anything.
#[test]
fn learner_parameters_and_the_teacher_bow_reach_the_runs() {
    let out = tempfile::tempdir().unwrap();
    let gpdmp = |param: &str| {
        Command::new(env!("CARGO_BIN_EXE_gpdmp"))
            .args([
                "report", "--only", "coverage", "--seed", "1", "--seeds", "1",
            ])
            .args([
                "--initial",
                "2",
                "--goals",
                "1",
                "--no-renders",
                "--threads",
                "1",
            ])
            .args(["--teacher-bow", "0", "--param", param])
            .arg("--out")
            .arg(out.path())
            .output()
            .expect("gpdmp runs")
    };
    let refused = gpdmp("gp.noise_std=-1");
    assert!(!refused.status.success());
    let stderr = String::from_utf8_lossy(&refused.stderr);
    assert!(stderr.contains("--param"), "{stderr}");
    assert_eq!(std::fs::read_dir(out.path()).unwrap().count(), 0);

    let run = gpdmp("gp.noise_std=0.0123");
    assert!(
        run.status.success(),
        "{}",
        String::from_utf8_lossy(&run.stderr)
    );
    let folder = std::fs::read_dir(out.path())
        .unwrap()
        .next()
        .unwrap()
        .unwrap()
        .path();
    let read = |path: PathBuf| -> Value {
        serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
    };
    let library = read(folder.join("libraries/library-E3-most_uncertain-seed1-run0.json"));
    assert_eq!(library["gp"]["initial"]["noise_std"], 0.0123);
    let data = read(folder.join("data.json"));
    let setting = |name: &str| {
        data["settings"]
            .as_array()
            .unwrap()
            .iter()
            .find(|s| s["name"] == name)
            .map(|s| s["value"].clone())
    };
    assert_eq!(
        setting("learner parameters set by --param"),
        Some("gp.noise_std=0.0123".into())
    );
    assert_eq!(setting("first teacher style's bow (m)"), Some("0".into()));
}
