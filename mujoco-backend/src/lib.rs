//! (to be written)

pub mod experiments;
pub mod report;
