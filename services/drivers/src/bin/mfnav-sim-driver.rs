//! The sim driver process; see [`mfnav_drivers::sim_driver`].

#![forbid(unsafe_code)]

fn main() -> anyhow::Result<std::process::ExitCode> {
    mfnav_drivers::sim_driver::run_from(std::env::args_os())
}
