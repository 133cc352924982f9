//! Every way the URDF loader refuses a description, with the error that says why.

use gpdmp_core::kinematics::{Arm, KinematicsError, MAX_JOINTS};

/// A robot made of the given links and joints.
fn robot(links: &[&str], joints: &str) -> String {
    let links: String = links
        .iter()
        .map(|l| format!(r#"<link name="{l}"/>"#))
        .collect();
    format!(r#"<?xml version="1.0"?><robot name="r">{links}{joints}</robot>"#)
}

fn joint(name: &str, kind: &str, parent: &str, child: &str, extra: &str) -> String {
    format!(
        r#"<joint name="{name}" type="{kind}"><parent link="{parent}"/><child link="{child}"/>{extra}</joint>"#
    )
}

const LIMIT: &str = r#"<axis xyz="0 0 1"/><limit lower="-1" upper="1" effort="1" velocity="1"/>"#;

fn revolute(name: &str, parent: &str, child: &str) -> String {
    joint(name, "revolute", parent, child, LIMIT)
}

fn load(urdf: &str, tip: &str) -> KinematicsError {
    Arm::from_urdf_str(urdf, tip).expect_err("the URDF must be refused")
}

#[test]
fn a_valid_two_link_robot_loads() {
    let urdf = robot(&["a", "b"], &revolute("j", "a", "b"));
    assert_eq!(Arm::from_urdf_str(&urdf, "b").unwrap().n_joints(), 1);
}

#[test]
fn unreadable_file() {
    let error = Arm::from_urdf_file("/nonexistent/arm.urdf", "tool").unwrap_err();
    assert!(matches!(error, KinematicsError::File(_)), "{error:?}");
    assert!(error.to_string().contains("/nonexistent/arm.urdf"));
}

#[test]
fn malformed_xml_and_non_urdf_text() {
    assert!(matches!(
        load("<robot name='r'><link", "a"),
        KinematicsError::Parse(_)
    ));
    assert!(matches!(
        load("not xml at all", "a"),
        KinematicsError::Parse(_)
    ));
    // A joint without its required child element.
    let urdf = robot(
        &["a", "b"],
        r#"<joint name="j" type="revolute"><parent link="a"/></joint>"#,
    );
    assert!(matches!(load(&urdf, "b"), KinematicsError::Parse(_)));
}

#[test]
fn missing_tip_link() {
    let urdf = robot(&["a", "b"], &revolute("j", "a", "b"));
    let error = load(&urdf, "hand");
    assert!(
        matches!(&error, KinematicsError::MissingLink(l) if l == "hand"),
        "{error:?}"
    );
    assert!(error.to_string().contains("`hand`"));
}

#[test]
fn joint_to_an_undeclared_parent_link() {
    let urdf = robot(&["b"], &revolute("j", "ghost", "b"));
    assert!(matches!(load(&urdf, "b"), KinematicsError::MissingLink(l) if l == "ghost"));
}

#[test]
fn link_with_two_parents_is_not_a_tree() {
    let joints = revolute("j1", "a", "c") + &revolute("j2", "b", "c");
    let urdf = robot(&["a", "b", "c"], &joints);
    let error = load(&urdf, "c");
    assert!(
        matches!(&error, KinematicsError::SeveralParents { link, count: 2 } if link == "c"),
        "{error:?}"
    );
}

#[test]
fn cycle_of_joints() {
    let joints = revolute("j1", "a", "b") + &revolute("j2", "b", "c") + &revolute("j3", "c", "a");
    let urdf = robot(&["a", "b", "c"], &joints);
    assert!(matches!(load(&urdf, "c"), KinematicsError::Cycle(_)));
}

#[test]
fn unsupported_joint_types() {
    for kind in ["prismatic", "continuous", "floating", "planar"] {
        let urdf = robot(&["a", "b"], &joint("j", kind, "a", "b", LIMIT));
        let error = load(&urdf, "b");
        assert!(
            matches!(&error, KinematicsError::UnsupportedJoint { joint, kind: k } if joint == "j" && k == kind),
            "{kind}: {error:?}"
        );
    }
    let mimic = format!(r#"{LIMIT}<mimic joint="j0"/>"#);
    let joints = revolute("j0", "a", "b") + &joint("j", "revolute", "b", "c", &mimic);
    let urdf = robot(&["a", "b", "c"], &joints);
    assert!(matches!(
        load(&urdf, "c"),
        KinematicsError::UnsupportedJoint { .. }
    ));
}

#[test]
fn revolute_joint_without_a_usable_limit() {
    // URDF 1.0 without <limit>: reads as lower = upper = 0.
    let urdf = robot(
        &["a", "b"],
        &joint("j", "revolute", "a", "b", r#"<axis xyz="0 0 1"/>"#),
    );
    let error = load(&urdf, "b");
    assert!(
        matches!(&error, KinematicsError::MissingLimit { joint, .. } if joint == "j"),
        "{error:?}"
    );
    assert!(error.to_string().contains("<limit"));
    // URDF 1.2 without bounds: reads as infinite.
    let unbounded = robot(
        &["a", "b"],
        &joint(
            "j",
            "revolute",
            "a",
            "b",
            r#"<limit effort="1" velocity="1"/>"#,
        ),
    )
    .replace(r#"<robot name="r">"#, r#"<robot name="r" version="1.2">"#);
    assert!(matches!(
        load(&unbounded, "b"),
        KinematicsError::MissingLimit { .. }
    ));
    // An empty range.
    let empty = robot(
        &["a", "b"],
        &joint(
            "j",
            "revolute",
            "a",
            "b",
            r#"<limit lower="0.5" upper="0.5" effort="1" velocity="1"/>"#,
        ),
    );
    assert!(matches!(
        load(&empty, "b"),
        KinematicsError::MissingLimit { .. }
    ));
}

#[test]
fn zero_or_non_finite_axis_and_origin() {
    let zero_axis = joint(
        "j",
        "revolute",
        "a",
        "b",
        r#"<axis xyz="0 0 0"/><limit lower="-1" upper="1" effort="1" velocity="1"/>"#,
    );
    let error = load(&robot(&["a", "b"], &zero_axis), "b");
    assert!(
        matches!(error, KinematicsError::InvalidJoint { what: "axis", .. }),
        "{error:?}"
    );
    let nan_origin = joint(
        "j",
        "revolute",
        "a",
        "b",
        &format!(r#"<origin xyz="0 NaN 0"/>{LIMIT}"#),
    );
    let error = load(&robot(&["a", "b"], &nan_origin), "b");
    assert!(
        matches!(error, KinematicsError::InvalidJoint { what: "origin", .. }),
        "{error:?}"
    );
}

#[test]
fn chain_without_joints_or_with_too_many() {
    let urdf = robot(&["a", "b"], &joint("j", "fixed", "a", "b", ""));
    let error = load(&urdf, "b");
    assert!(
        matches!(error, KinematicsError::JointCount { count: 0, .. }),
        "{error:?}"
    );
    // The root itself as the tip.
    assert!(matches!(
        load(&urdf, "a"),
        KinematicsError::JointCount { count: 0, .. }
    ));

    let n = MAX_JOINTS + 1;
    let links: Vec<String> = (0..=n).map(|i| format!("l{i}")).collect();
    let joints: String = (0..n)
        .map(|i| revolute(&format!("j{i}"), &links[i], &links[i + 1]))
        .collect();
    let link_refs: Vec<&str> = links.iter().map(String::as_str).collect();
    let error = load(&robot(&link_refs, &joints), &links[n]);
    assert!(
        matches!(error, KinematicsError::JointCount { count, .. } if count == n),
        "{error:?}"
    );
    assert!(error.to_string().contains("1 to 7"));
}

#[test]
fn deeply_nested_xml_is_refused_before_the_parser_recurses() {
    // 15 000 nested elements (0.1 MB) overflowed urdf-rs's recursive parser's stack.
    let depth = 15_000;
    let nested = format!(
        "{}{}",
        "<link name=\"x\">".repeat(depth),
        "</link>".repeat(depth)
    );
    let urdf = robot(&["a", "b"], &format!("{}{nested}", revolute("j", "a", "b")));
    let error = load(&urdf, "b");
    assert!(matches!(error, KinematicsError::Limit(_)), "{error:?}");
    assert!(error.to_string().contains("deeper than"), "{error}");
}

#[test]
fn special_files_are_refused_without_blocking() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("arm.urdf");
    let made = std::process::Command::new("mkfifo").arg(&fifo).status();
    assert!(made.unwrap().success());
    for path in [fifo.as_path(), std::path::Path::new("/dev/zero")] {
        let error = Arm::from_urdf_file(path, "tool").unwrap_err();
        assert!(error.to_string().contains("not a regular file"), "{error}");
    }
}
