//! The crate's own tests link MuJoCo: embed its library directory as their rpath (link
//! arguments of a library reach only its own targets, never its dependents' binaries).

fn main() {
    mujoco_rpath::embed(mujoco_rpath::Targets::All);
}
