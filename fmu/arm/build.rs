//! The tests link MuJoCo through the shared simulation: embed its library directory as
//! their rpath, so they run without `LD_LIBRARY_PATH`.

fn main() {
    mujoco_rpath::embed(mujoco_rpath::Targets::Tests);
}
