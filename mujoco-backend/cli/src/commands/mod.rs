//! One module per subcommand: its arguments and its body.

pub mod bench;
pub mod goals;
pub mod render;
pub mod report;
pub mod session;
pub mod two_fmus;
