//! `mfnav up`: start a whole stack from a deploy descriptor, supervise it,
//! report the run.

mod managed;
mod monitor;
mod report;
pub mod shipped;
mod supervisor;

pub use supervisor::{BUILTIN_PROCESSES, RUN_PROCESS, UpArgs, run, run_builtin};
