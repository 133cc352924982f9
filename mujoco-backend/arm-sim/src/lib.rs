//! The simulated 7-DoF arm, one source for every program that steps it: the host's
//! own MuJoCo loop and the MujocoArm FMU load the same generated MJCF (`models/`)
//! through [`sim::ArmSim`] with the same physics settings, so the same servo
//! references give the same joint positions.
//!
//! Modules: [`sim`] (MuJoCo model and state, servos, contacts), [`pose`] (hand
//! poses and MuJoCo's conventions) and [`scene_scale`] (the task at another size).

#![deny(unsafe_code)]

pub mod pose;
pub mod scene_scale;
pub mod sim;
