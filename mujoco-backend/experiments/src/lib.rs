//! The paper's experiments (Sec. 4) and the analyses beyond it, producing the
//! records of [`crate::report::data`].

pub mod cli;
pub mod mujoco_loop;
pub mod predictions;
pub mod protocol;
