//! The navigator process; see [`mfnav_navigator`].

#![forbid(unsafe_code)]

fn main() -> anyhow::Result<std::process::ExitCode> {
    mfnav_navigator::run_from(std::env::args_os())
}
