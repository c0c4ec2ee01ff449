//! The estimator process; see [`mfnav_estimator`].

#![forbid(unsafe_code)]

fn main() -> anyhow::Result<std::process::ExitCode> {
    mfnav_estimator::run_from(std::env::args_os())
}
