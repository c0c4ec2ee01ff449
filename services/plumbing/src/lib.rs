//! Shared process plumbing: one place where every mfnav process meets iceoryx2.
//!
//! - [`Stack::open`] creates the process's iceoryx2 node in a namespace and
//!   first removes the stale resources of dead nodes (a stack restarted after
//!   `kill -9` comes up cleanly).
//! - [`Stack::publisher`] / [`Stack::subscriber`] open a typed
//!   publish-subscribe service *together with* its paired event service of
//!   the same name: [`Publisher::publish_with`] sends and then notifies, and a
//!   [`Subscriber`] owns the listener that wakes its process.
//! - [`WaitLoop`] waits on an iceoryx2 `WaitSet` (epoll on Linux) with an
//!   optional deadline per input and optional timers, and calls back on new
//!   samples and on missed deadlines. SIGINT/SIGTERM end the loop (also when
//!   another thread of the process took the signal, see [`signals`]); the
//!   ports are then dropped and the process exits 0 with its shared memory
//!   released.
//! - [`bridge`] converts between wire messages and the pure `mfnav-geom` types
//!   the algorithms use, losslessly.
//!
//! Inputs wait on their events by default. [`WaitLoop::subscriber`] can
//! instead predict a periodic input's next sample and poll for it in a short
//! window, poll briefly after each sample of a bursty one, or busy-poll
//! (see [`Wake`]); [`Subscriber::spin_receive`] is the benchmark's floor.

// Unsafe code is allowed only where an item says so, with its reason.
#![deny(unsafe_code)]

pub mod bridge;
mod error;
pub mod gaps;
pub mod lockstep;
mod ports;
pub mod process;
pub mod signals;
mod throttle;
mod timerfd;
mod wait;
pub mod wake;

pub use error::PlumbingError;
pub use lockstep::{Answer, AnswerWait};
pub use ports::{
    Drained, Publisher, Received, ServiceInfo, Stack, Subscriber, list_services, service_infos,
};
pub use process::{ChildProcess, SpawnOptions, allowed_cpus, describe_exit, pin_to};
pub use signals::with_termination_signals_blocked;
pub use throttle::Throttle;
pub use timerfd::monotonic_ns;
pub use wait::{Control, LoopEvent, LoopExit, WaitLoop};
pub use wake::Wake;

pub use ipc_types;

/// Environment variable naming an iceoryx2 configuration file (TOML) that
/// every process of a stack loads instead of iceoryx2's own search
/// (`config/iceoryx2.toml`, the user's, `/etc`). Its `global.root-path` and
/// `global.prefix` give a stack an iceoryx2 root of its own: two stacks (or
/// the two ends of a bridge test) on one host then share no shared memory.
pub const ICEORYX2_CONFIG_ENV: &str = "MFNAV_ICEORYX2_CONFIG";

/// Writes an iceoryx2 configuration for a root of its own, `<dir>/<name>/`
/// with a prefix of its own (shared-memory objects are named by it), and
/// returns the file's path, for [`ICEORYX2_CONFIG_ENV`]. Keep `dir` short:
/// iceoryx2 names Unix sockets under the root, and a socket's path has at
/// most 107 bytes.
pub fn write_own_iceoryx2_root(
    dir: &std::path::Path,
    name: &str,
) -> std::io::Result<std::path::PathBuf> {
    let root = dir.join(name);
    std::fs::create_dir_all(&root)?;
    let config = dir.join(format!("{name}.iceoryx2.toml"));
    let prefix = format!("mf{}{name}_", std::process::id());
    std::fs::write(
        &config,
        format!(
            "[global]\nroot-path = \"{}/\"\nprefix = \"{prefix}\"\n",
            root.display()
        ),
    )?;
    Ok(config)
}

/// Loads the iceoryx2 configuration named by [`ICEORYX2_CONFIG_ENV`], once
/// per process and before anything reads iceoryx2's global configuration
/// (every port and listing of the plumbing calls it first). Without the
/// variable iceoryx2 keeps its own search.
fn load_iceoryx2_config() -> Result<(), PlumbingError> {
    static LOADED: std::sync::OnceLock<Result<(), String>> = std::sync::OnceLock::new();
    let loaded = LOADED.get_or_init(|| {
        let Some(path) = std::env::var_os(ICEORYX2_CONFIG_ENV) else {
            return Ok(());
        };
        let shown = std::path::Path::new(&path).display().to_string();
        use iceoryx2::prelude::{FilePath, SemanticString as _};
        let file = FilePath::new(path.as_encoded_bytes())
            .map_err(|e| format!("{ICEORYX2_CONFIG_ENV}={shown}: not a usable path ({e:?})"))?;
        iceoryx2::config::Config::setup_global_config_from_file(&file)
            .map(|_| ())
            .map_err(|e| format!("{ICEORYX2_CONFIG_ENV}={shown}: cannot load it as an iceoryx2 configuration ({e:?})"))
    });
    loaded.clone().map_err(PlumbingError::Config)
}

/// iceoryx2 logs its own notices (e.g. that no iceoryx2 config file exists,
/// which is expected: the defaults are used) at warning level on every node;
/// keep only its errors unless `IOX2_LOG_LEVEL` asks for more.
pub fn quiet_iceoryx2() {
    iceoryx2::prelude::set_log_level_from_env_or(iceoryx2::prelude::LogLevel::Error);
}

/// Lets a write to a closed pipe end the process quietly, as it ends `cat`
/// or `grep` (`mfnav types --json | head -1`). Rust starts programs with
/// SIGPIPE ignored, so every write then fails and `println!` panics with
/// "Broken pipe". Call first thing in `main` of a command whose output is
/// meant for pipes. A process holding iceoryx2 resources that dies this way
/// leaves a dead node, which the next process's dead-node cleanup removes.
#[allow(unsafe_code)]
pub fn default_sigpipe() {
    // SAFETY: restores the default disposition of one signal, at start-up
    // before any thread exists; no handler is installed, no memory is shared.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// Sets up `tracing` for a process: human-readable lines on stderr, level
/// from `RUST_LOG` (default `info`), coloured only on a terminal.
pub fn init_logging() {
    init_logging_at("info");
}

/// [`init_logging`] with another default level.
pub fn init_logging_at(default_level: &str) {
    quiet_iceoryx2();
    let filter = tracing_subscriber::EnvFilter::try_from_default_env()
        .unwrap_or_else(|_| tracing_subscriber::EnvFilter::new(default_level));
    let _ = tracing_subscriber::fmt()
        .with_env_filter(filter)
        .with_writer(std::io::stderr)
        .with_ansi(use_colour())
        .try_init();
}

/// Colour on stderr: only when it is a terminal and `NO_COLOR` is unset or
/// empty (<https://no-color.org>), so redirected logs stay plain text.
pub fn use_colour() -> bool {
    use std::io::IsTerminal;
    std::io::stderr().is_terminal() && std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
}
