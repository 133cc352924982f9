//! The experiments' scenes (`models/scenes/*.xml`) and what is said about them outside
//! the MJCF: which goals a scripted session teaches and tries, and which of the table
//! scene's goals E2 trains on. The goal positions themselves live only in the MJCF (the
//! `goal:<name>` sites); these are names, so the simulation and the MuJoCo-free
//! experiments share one list.

use std::path::PathBuf;

/// The scenes shipped in `models/scenes/`.
pub const SCENES: [&str; 3] = ["assembly", "table", "free"];

/// The MJCF file of a shipped scene, or `None` for a name that is not one.
pub fn scene_file(name: &str) -> Option<PathBuf> {
    SCENES.contains(&name).then(|| {
        PathBuf::from(env!("CARGO_MANIFEST_DIR"))
            .join("scenes")
            .join(format!("{name}.xml"))
    })
}

/// A scripted session: goals the teacher demonstrates first, then goals the robot tries.
/// A goal is a scene goal's name or a position `[x,y,z]` (m, world frame).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Script {
    pub teach: &'static [&'static str],
    pub attempt: &'static [&'static str],
}

/// The table scene's training blocks (Sec. 4.2, Fig. 7): taught in E2 and in its script.
pub const TABLE_TRAINING: [&str; 5] = [
    "train_table_1",
    "train_table_2",
    "train_table_3",
    "train_pole_1",
    "train_pole_2",
];

/// The table scene's test block far from every training block: the one E2 expects to be
/// flagged uncertain.
pub const TABLE_FAR_TEST: &str = "test_far";

/// The default script of a scene: table teaches the training blocks and tries the test
/// blocks; assembly teaches five objects and tries the other five; any other scene (free,
/// or an MJCF path) teaches one position and tries a nearby and a far one.
pub fn script(scene: &str) -> Script {
    match scene {
        "table" => Script {
            teach: &TABLE_TRAINING,
            attempt: &["test_table_1", "test_table_2", "test_pole", TABLE_FAR_TEST],
        },
        "assembly" => Script {
            teach: &[
                "lower_plate",
                "ratchet",
                "screwdriver",
                "hex_keys",
                "upper_plate",
            ],
            attempt: &[
                "screw_left",
                "screw_middle",
                "screw_right",
                "wrench",
                "pliers",
            ],
        },
        _ => Script {
            teach: &["[0.40,0.35,0.30]"],
            attempt: &["[0.43,0.30,0.33]", "[0.35,-0.40,0.45]"],
        },
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_shipped_scene_has_its_file_and_the_table_script_names_its_sites() {
        for name in SCENES {
            let file = scene_file(name).unwrap();
            assert!(file.is_file(), "{}", file.display());
        }
        assert_eq!(scene_file("nowhere.xml"), None);
        let table = std::fs::read_to_string(scene_file("table").unwrap()).unwrap();
        let assembly = std::fs::read_to_string(scene_file("assembly").unwrap()).unwrap();
        for (text, name) in [(&table, "table"), (&assembly, "assembly")] {
            let s = script(name);
            for goal in s.teach.iter().chain(s.attempt) {
                assert!(
                    text.contains(&format!("\"goal:{goal}\"")),
                    "{name} has no goal site {goal}"
                );
            }
        }
    }
}
