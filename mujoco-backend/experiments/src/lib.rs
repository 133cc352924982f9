//! gpdmp-experiments: the paper's experiments (Sec. 4) and the analyses beyond it,
//! behind the [`protocol::ClosedLoop`] seam, and the report written from their records
//! ([`report::data`]). Nothing here links MuJoCo: the closed loop is whatever implements
//! `ClosedLoop` (the MuJoCo session in the `gpdmp` command, a synthetic learner in the
//! tests).

#![forbid(unsafe_code)]

pub mod goal_region;
pub mod predictions;
pub mod protocol;
pub mod report;
pub mod stats;
