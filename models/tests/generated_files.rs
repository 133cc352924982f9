//! The committed `models/arm/*` files are exactly what the generator writes now, so the
//! URDF, the MJCF and the parameter table cannot drift apart.

use std::path::Path;

#[test]
fn committed_files_equal_the_generator_output() {
    let models_dir = Path::new(env!("CARGO_MANIFEST_DIR"));
    for file in gpdmp_models::generated_files() {
        let path = models_dir.join(&file.path);
        let committed = std::fs::read_to_string(&path)
            .unwrap_or_else(|e| panic!("cannot read {}: {e}", path.display()));
        assert!(
            committed == file.text,
            "{} is stale: run `cargo run -p gpdmp-models --bin generate-models`",
            path.display()
        );
    }
}

#[test]
fn generated_notice_is_a_valid_xml_comment() {
    assert!(!gpdmp_models::GENERATED_NOTICE.contains("--"));
    for file in gpdmp_models::generated_files() {
        assert!(file.text.contains(gpdmp_models::GENERATED_NOTICE));
    }
}
