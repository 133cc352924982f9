//! gpdmp-cli: the `gpdmp` command. The library part holds what its integration tests
//! drive as well: [`mujoco_loop`], the MuJoCo implementation of the experiments'
//! `ClosedLoop` seam, which joins the simulation (`gpdmp-sim`) and the experiments
//! (`gpdmp-experiments`, MuJoCo-free).

#![forbid(unsafe_code)]

pub mod demonstrable;
pub mod mujoco_loop;
