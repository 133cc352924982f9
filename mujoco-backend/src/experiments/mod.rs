//! The paper's experiments (Sec. 4) and the analyses beyond it, producing the
//! records of [`crate::report::data`].

pub mod protocol;
