//! The library file: round trips, refusals of every malformed field, and the save
//! path's atomicity, locking, merging and permissions.

use super::*;
use crate::gp::Hyperparameters;

fn demo(goal: Vector3<f64>, n: usize) -> Demonstration {
    let start = Vector3::new(0.3, 0.0, 0.4);
    let positions = (0..n)
        .map(|k| {
            let s = k as f64 / (n - 1) as f64;
            start
                + (goal - start) * s
                + Vector3::new(0.0, 0.0, 0.1 * (std::f64::consts::PI * s).sin())
        })
        .collect();
    let q = UnitQuaternion::from_euler_angles(0.1, -0.4, 1.2);
    Demonstration::from_resampled(positions, q).unwrap()
}

fn library() -> Library {
    let settings = GpSettings::default();
    let mut gp = TrajectoryGp::fit(
        &[
            demo(Vector3::new(0.6, 0.2, 0.1), 12),
            demo(Vector3::new(0.5, -0.3, 0.2), 12),
        ],
        settings,
    )
    .unwrap();
    gp.add(&demo(Vector3::new(0.7, 0.1, 0.3), 12)).unwrap();
    Library::from_gp(&gp)
}

#[test]
fn round_trip_through_a_file_reproduces_the_predictions() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    let lib = library();
    lib.save(&path).unwrap();
    let loaded = Library::load(&path).unwrap();
    assert_eq!(loaded.n_samples(), lib.n_samples());
    assert_eq!(loaded.gp_settings(), lib.gp_settings());
    assert_eq!(loaded.kernel(), lib.kernel());
    for (a, b) in loaded.demonstrations().iter().zip(lib.demonstrations()) {
        assert_eq!(a.positions(), b.positions());
        assert!(a.final_orientation().angle_to(&b.final_orientation()) < 1e-12);
    }
    let q = [Vector3::new(0.55, 0.0, 0.15)];
    let (pa, pb) = (
        lib.to_gp().unwrap().predict(&q),
        loaded.to_gp().unwrap().predict(&q),
    );
    assert_eq!(pa, pb);
    assert_eq!(Library::from_bytes(&lib.to_bytes()).unwrap(), loaded);
    // Only the library is left in the directory: no temporary files.
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn saving_replaces_an_existing_library() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    Library::new(12, GpSettings::default())
        .unwrap()
        .save(&path)
        .unwrap();
    let lib = library();
    lib.save(&path).unwrap();
    assert_eq!(Library::load(&path).unwrap().demonstrations().len(), 3);
    assert_eq!(fs::read_dir(dir.path()).unwrap().count(), 1);
}

#[test]
fn an_empty_library_builds_the_prior() {
    let settings = GpSettings {
        optimize: false,
        initial: Hyperparameters::default(),
        max_fit_steps: 100,
        ..GpSettings::default()
    };
    let lib = Library::from_bytes(&Library::new(20, settings).unwrap().to_bytes()).unwrap();
    let gp = lib.to_gp().unwrap();
    assert_eq!(gp.n_demos(), 0);
    assert_eq!(gp.n_samples(), 20);
}

#[test]
fn a_library_without_kernel_is_fitted() {
    let lib = library();
    let mut file: serde_json::Value = serde_json::from_slice(&lib.to_bytes()).unwrap();
    file["kernel"] = serde_json::Value::Null;
    let loaded = Library::from_bytes(&serde_json::to_vec(&file).unwrap()).unwrap();
    assert_eq!(loaded.kernel(), None);
    let refit = TrajectoryGp::fit(lib.demonstrations(), *lib.gp_settings()).unwrap();
    assert_eq!(loaded.to_gp().unwrap().kernel(), refit.kernel());
}

#[test]
fn a_library_written_before_the_linear_term_is_the_squared_exponential_alone() {
    let mut file: serde_json::Value = serde_json::from_slice(&library().to_bytes()).unwrap();
    let gp = file["gp"].as_object_mut().unwrap();
    assert!(gp.remove("linear_weight").is_some());
    let kernel = file["kernel"].as_object_mut().unwrap();
    assert!(kernel.remove("linear").is_some());
    let loaded = Library::from_bytes(&serde_json::to_vec(&file).unwrap()).unwrap();
    assert_eq!(loaded.gp_settings().linear_weight, 0.0);
    assert_eq!(loaded.kernel().unwrap().linear, None);
    // ... and writing it again leaves both fields out, so earlier versions read it.
    let text = String::from_utf8(loaded.to_bytes()).unwrap();
    assert!(!text.contains("linear"), "{text}");
}

#[test]
fn push_checks_the_sample_count() {
    let mut lib = Library::new(12, GpSettings::default()).unwrap();
    lib.push(demo(Vector3::new(0.6, 0.2, 0.1), 12)).unwrap();
    assert!(matches!(
        lib.push(demo(Vector3::new(0.6, 0.2, 0.1), 13)),
        Err(LibraryError::SampleCountMismatch {
            index: 1,
            found: 13,
            expected: 12
        })
    ));
}

/// Writes `bytes` as a library file, loads it, and checks that loading fails with
/// a message containing `expected`, leaving the file byte-identical.
fn assert_rejected(bytes: &[u8], expected: &str) {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("broken.json");
    fs::write(&path, bytes).unwrap();
    let err = Library::load(&path).expect_err("a corrupt library must not load");
    let message = err.to_string();
    assert!(message.contains(expected), "{message:?} lacks {expected:?}");
    assert!(
        message.contains("broken.json"),
        "{message:?} lacks the path"
    );
    assert_eq!(fs::read(&path).unwrap(), bytes);
}

fn edited(from: &str, to: &str) -> Vec<u8> {
    let text = String::from_utf8(library().to_bytes()).unwrap();
    assert!(text.contains(from), "test setup: {from:?} not in the file");
    text.replacen(from, to, 1).into_bytes()
}

#[test]
fn truncated_file_is_rejected_with_line_and_column() {
    let bytes = library().to_bytes();
    assert_rejected(&bytes[..bytes.len() / 2], "EOF while parsing");
    assert_rejected(&bytes[..bytes.len() / 2], "line");
    assert_rejected(b"", "EOF while parsing");
}

#[test]
fn garbled_file_is_rejected() {
    let mut bytes = library().to_bytes();
    let middle = bytes.len() / 2;
    bytes[middle..middle + 8].copy_from_slice(b"#%&*!@~^");
    assert_rejected(&bytes, "not valid library JSON");
    assert_rejected(b"\x00\xff\xfe binary", "not valid library JSON");
}

#[test]
fn wrong_format_or_version_is_rejected() {
    assert_rejected(
        &edited("\"version\": 1", "\"version\": 2"),
        "unsupported library version 2",
    );
    assert_rejected(
        &edited("\"gpdmp-library\"", "\"something-else\""),
        "not a gpdmp library",
    );
    assert_rejected(br#"{"version": 1}"#, "missing field `format`");
}

#[test]
fn inconsistent_lengths_are_rejected_with_the_location() {
    assert_rejected(
        &edited("\"n_samples\": 12", "\"n_samples\": 13"),
        "demonstrations[0].positions: 12 points",
    );
    assert_rejected(
        &edited("\"n_samples\": 12", "\"n_samples\": 1"),
        "n_samples is 1, outside [4, 10000]",
    );
    // A position with two coordinates.
    let text = String::from_utf8(library().to_bytes()).unwrap();
    let re = text.replacen("0.4\n", "0.4, 7.0\n", 1);
    assert_ne!(re, text);
    assert_rejected(re.as_bytes(), "line");
}

#[test]
fn non_finite_and_invalid_values_are_rejected() {
    assert_rejected(
        &edited("\"signal_std\": 0.1", "\"signal_std\": NaN"),
        "not valid library JSON",
    );
    assert_rejected(
        &edited("\"signal_std\": 0.1", "\"signal_std\": 1e999"),
        "not valid library JSON",
    );
    assert_rejected(
        &edited("\"signal_std\": 0.1", "\"signal_std\": null"),
        "not valid library JSON",
    );
    assert_rejected(
        &edited("\"signal_std\": 0.1", "\"signal_std\": -0.1"),
        "gp: invalid GP settings",
    );
    assert_rejected(
        &edited("\"noise_ratio\": ", "\"noise_ratio\": -"),
        "kernel:",
    );
    assert_rejected(
        &edited("\"linear_weight\": ", "\"linear_weight\": -"),
        "gp: invalid GP settings",
    );
    assert_rejected(&edited("\"reach\": ", "\"reach\": -"), "kernel:");
    // 0.2 becomes 2000.2, beyond MAX_LINEAR_WEIGHT.
    assert_rejected(&edited("\"weight\": ", "\"weight\": 200"), "kernel:");
    // Settings whose kernels could not be saved again: the fit would build a linear
    // term of weight 2000.2, and with `optimize` off the kernel's noise ratio would be
    // 0.005 / 1e-6 = 5000, both beyond what a stored kernel may hold.
    assert_rejected(
        &edited("\"linear_weight\": ", "\"linear_weight\": 200"),
        "gp: gp.linear_weight",
    );
    assert_rejected(
        &edited("\"signal_std\": 0.1", "\"signal_std\": 0.000001"),
        "gp: gp.noise_std / gp.signal_std",
    );
    assert_rejected(
        &edited("\"optimize\": true", "\"optimise\": true"),
        "unknown field `optimise`",
    );
    let text = String::from_utf8(library().to_bytes()).unwrap();
    let start = text.find("\"final_orientation\": [").unwrap() + "\"final_orientation\": [".len();
    let end = start + text[start..].find(']').unwrap();
    let not_unit = format!("{}1.0, 1.0, 0.0, 0.0{}", &text[..start], &text[end..]);
    assert_rejected(not_unit.as_bytes(), "demonstrations[0].final_orientation");
}

#[test]
fn a_demonstration_that_goes_nowhere_is_rejected() {
    let lib = Library {
        n_samples: 4,
        gp: GpSettings::default(),
        kernel: None,
        demonstrations: Vec::new(),
    };
    let mut text = String::from_utf8(lib.to_bytes()).unwrap();
    text = text.replace(
        "\"demonstrations\": []",
        "\"demonstrations\": [{\"final_orientation\": [1, 0, 0, 0], \"positions\": [[0, 0, 0], [0, 0, 0], [0, 0, 0], [0.001, 0, 0]]}]",
    );
    assert_rejected(text.as_bytes(), "demonstrations[0]: the hand moved only");
}

#[test]
fn missing_file_names_the_path() {
    let dir = tempfile::tempdir().unwrap();
    let err = Library::load(&dir.path().join("absent.json")).unwrap_err();
    assert!(err.to_string().contains("absent.json"));
}

fn mode(path: &Path) -> u32 {
    fs::metadata(path).unwrap().permissions().mode() & 0o7777
}

#[test]
fn a_symlinked_library_is_written_through_the_link() {
    let dir = tempfile::tempdir().unwrap();
    fs::create_dir(dir.path().join("real")).unwrap();
    let target = dir.path().join("real/skills.json");
    Library::new(12, GpSettings::default())
        .unwrap()
        .save(&target)
        .unwrap();
    let link = dir.path().join("link.json");
    std::os::unix::fs::symlink("real/skills.json", &link).unwrap();
    library().save(&link).unwrap();
    assert!(
        fs::symlink_metadata(&link)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert_eq!(Library::load(&target).unwrap().demonstrations().len(), 3);
    // A dangling link is created at its target.
    let dangling = dir.path().join("dangling.json");
    std::os::unix::fs::symlink("real/new.json", &dangling).unwrap();
    library().save(&dangling).unwrap();
    assert!(
        fs::symlink_metadata(&dangling)
            .unwrap()
            .file_type()
            .is_symlink()
    );
    assert!(dir.path().join("real/new.json").is_file());
}

#[test]
fn a_read_only_library_is_refused_and_left_as_it_was() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    Library::new(12, GpSettings::default())
        .unwrap()
        .save(&path)
        .unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o444)).unwrap();
    let before = fs::read(&path).unwrap();
    let err = library().save(&path).unwrap_err();
    assert!(matches!(err, LibraryError::ReadOnly { .. }), "{err}");
    assert!(err.to_string().contains("read-only"), "{err}");
    assert_eq!(fs::read(&path).unwrap(), before);
    assert_eq!(mode(&path), 0o444);
}

#[test]
fn replacing_a_library_keeps_its_mode() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    Library::new(12, GpSettings::default())
        .unwrap()
        .save(&path)
        .unwrap();
    fs::set_permissions(&path, fs::Permissions::from_mode(0o640)).unwrap();
    library().save(&path).unwrap();
    assert_eq!(mode(&path), 0o640);
}

#[test]
fn stale_temporaries_are_removed_at_load_and_others_kept() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    library().save(&path).unwrap();
    let stale = dir.path().join(".skills.json.tmp-4242-7");
    let unrelated = dir.path().join(".other.json.tmp-4242-7");
    fs::write(&stale, b"half a library").unwrap();
    fs::write(&unrelated, b"not ours").unwrap();
    Library::load(&path).unwrap();
    assert!(!stale.exists());
    assert!(unrelated.exists());
}

#[test]
fn two_writers_on_one_file_lose_nothing() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("skills.json");
    let base = library();
    base.save(&path).unwrap();
    let (mut a, mut b) = (base.clone(), base.clone());
    a.push(demo(Vector3::new(0.4, 0.4, 0.2), 12)).unwrap();
    b.push(demo(Vector3::new(0.4, -0.4, 0.3), 12)).unwrap();
    assert!(a.save(&path).unwrap().from_disk.is_empty());
    let saved = b.save(&path).unwrap();
    assert_eq!(saved.from_disk, vec![a.demonstrations()[3].clone()]);
    let on_disk = Library::load(&path).unwrap();
    assert_eq!(on_disk.demonstrations().len(), 5);
    assert_eq!(&on_disk.demonstrations()[..4], a.demonstrations());
    assert_eq!(on_disk.demonstrations()[4], b.demonstrations()[3]);
    // Saving again what is already there changes nothing.
    assert!(a.save(&path).unwrap().from_disk.len() == 1);
    assert_eq!(Library::load(&path).unwrap(), on_disk);
}

#[test]
fn special_and_oversized_files_are_refused() {
    let err = Library::load(Path::new("/dev/zero")).unwrap_err();
    assert!(err.to_string().contains("not a regular file"), "{err}");
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("huge.json");
    // Sparse: nothing is written, the size alone is over the bound.
    File::create(&path)
        .unwrap()
        .set_len(MAX_LIBRARY_BYTES + 1)
        .unwrap();
    let err = Library::load(&path).unwrap_err();
    assert!(err.to_string().contains("larger than"), "{err}");
}

#[test]
fn sizes_beyond_the_limits_are_refused_before_allocation() {
    for n in ["1000000000000", "2000000000000000000"] {
        let text = String::from_utf8(Library::new(12, GpSettings::default()).unwrap().to_bytes())
            .unwrap()
            .replace("\"n_samples\": 12", &format!("\"n_samples\": {n}"));
        let err = Library::from_bytes(text.as_bytes()).unwrap_err();
        assert!(err.to_string().contains("n_samples is"), "{err}");
    }
}

#[test]
fn saving_into_a_missing_directory_fails_and_leaves_no_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("no/such/dir/skills.json");
    assert!(matches!(
        library().save(&path),
        Err(LibraryError::Io { .. })
    ));
    assert!(!path.exists());
}
