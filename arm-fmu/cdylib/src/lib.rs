//! The binary of MujocoArm.fmu: the shared FMI 2.0 layer's 34 C functions for
//! [`mujoco_arm::Arm`].

#![forbid(unsafe_code)]

fmi2_cs::export_fmu!(mujoco_arm::Arm);
