//! gpdmp-cli: the `gpdmp` command. The library part holds what its integration tests
//! drive as well: [`mujoco_loop`], the MuJoCo implementation of the experiments'
//! `ClosedLoop` seam, which joins the simulation (`gpdmp-sim`) and the experiments
//! (`gpdmp-experiments`, MuJoCo-free), and [`schedule`], how the report runs its jobs.

#![forbid(unsafe_code)]

pub mod demonstrable;
pub mod mujoco_loop;
pub mod schedule;
