//! gpdmp-sim: the simulated world around `GpDmp.fmu`: a MuJoCo 7-DoF arm in the
//! experiments' scenes and a simulated human teacher, coupled with the FMU in closed loop
//! (the arm is controlled only through FMI 2.0 Co-Simulation), as in Sec. 4 of Maeda et al., "Active Incremental Learning of Robot Movement Primitives"
//! (CoRL 2017).
//!
//! A run, as the experiments use it:
//! ```text
//! let mut s = Session::new(&scene::scene_path("assembly"), fmu, SessionConfig::default())?;
//! let goal = scene::goal(s.goals(), "ratchet").unwrap().clone();
//! let taught = s.teach(&goal)?;          // the teacher demonstrates through the servos
//! s.return_to_start()?;                  // every movement starts from the start posture
//! let tried = s.attempt(&other_goal)?;   // u vs u_trig; executed and measured, or requested
//! s.learner().set_candidates(&contexts)?; s.evaluate(&goal)?; // candidate_u, next_request
//! ```
//!
//! Modules, one job each: [`sim`] (MuJoCo model and state, servos, contacts), [`scene`]
//! (goal sites and obstacles of a scene), [`ik`] (site IK on MuJoCo's Jacobian),
//! [`teacher`] (the simulated human), [`fmu`] (FMI import, typed access by name),
//! [`learner`] (the FMU's ports), [`session`] (the co-simulation loop), [`metrics`]
//! (final error, contacts, distance from the intended path), [`rehearsal`] (demonstrations
//! without the FMU), [`render`] (offscreen pictures), [`two_fmus`] (the loop with the arm
//! as an FMU too), [`artefacts`] (where the packaged FMUs are), [`path`] and [`pose`]
//! (data).

// The MuJoCo FFI of the renderer's user geoms is the only unsafe code (`render`).
#![deny(unsafe_code)]

pub use gpdmp_arm_sim::{pose, sim};

pub mod artefacts;
pub mod fmu;
pub mod ik;
pub mod learner;
pub mod metrics;
pub mod path;
pub mod rehearsal;
#[allow(unsafe_code)]
pub mod render;
pub mod scene;
pub mod session;
pub mod teacher;
pub mod two_fmus;
