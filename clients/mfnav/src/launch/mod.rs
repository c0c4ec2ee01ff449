//! `mfnav up`: start a whole stack from a deploy descriptor, supervise it,
//! report the run.

pub mod descriptor;
mod monitor;
mod supervisor;

pub use supervisor::{UpArgs, run};
