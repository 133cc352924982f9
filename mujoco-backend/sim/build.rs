//! The tests link MuJoCo: embed its library directory as their rpath.

fn main() {
    mujoco_rpath::embed(mujoco_rpath::Targets::All);
}
