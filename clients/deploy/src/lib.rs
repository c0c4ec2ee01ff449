//! Deploy descriptors (`deploy/*.toml`) and their validation: what `mfnav
//! up` starts. A library of its own so that the descriptor format is tested
//! (and fuzzed) without the launcher.
//!
//! A descriptor names the stack's namespace and clock mode, the world (for
//! the report), and the processes with their binaries, arguments, config,
//! CPU pinning, restart policy and the topics they publish and subscribe.
//! [`validate`] is pure: it checks the graph (every subscribed topic has a
//! publisher or is marked external), that binaries and files exist, and the
//! values; unknown keys are already rejected when parsing.

#![forbid(unsafe_code)]

use ipc_types::Topic;
use serde::Deserialize;
use std::collections::BTreeSet;
use std::path::{Path, PathBuf};

/// Clock modes of a stack.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, clap::ValueEnum)]
#[serde(rename_all = "kebab-case")]
pub enum ClockMode {
    /// Deterministic, as fast as possible: the driver waits for each answer.
    Lockstep,
    /// Paced by the wall clock.
    Realtime,
}

impl ClockMode {
    /// The name used in arguments.
    pub fn as_str(self) -> &'static str {
        match self {
            ClockMode::Lockstep => "lockstep",
            ClockMode::Realtime => "realtime",
        }
    }
}

/// When a process that exited is started again.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum RestartPolicy {
    /// Never: its exit ends the run.
    #[default]
    Never,
    /// After a failure (non-zero exit or a signal), up to `max_restarts` times.
    OnFailure,
}

/// Restart settings of a process.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Restart {
    /// The policy.
    pub policy: RestartPolicy,
    /// Restarts allowed before the launcher gives up on the process.
    pub max_restarts: u32,
    /// Wait before the first restart, milliseconds; doubles each time.
    pub backoff_ms: u64,
}

impl Default for Restart {
    fn default() -> Self {
        Self {
            policy: RestartPolicy::Never,
            max_restarts: 3,
            backoff_ms: 200,
        }
    }
}

/// One process of the stack.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ProcessSpec {
    /// A short unique name (used in logs).
    pub name: String,
    /// Executable: a bare name is looked up next to `mfnav`, then on `PATH`.
    pub binary: String,
    /// Arguments. `{map}`, `{waypoints}`, `{start}`, `{seed}`, `{feedback}`,
    /// `{mode}` and `{namespace}` are replaced by the launcher.
    #[serde(default)]
    pub args: Vec<String>,
    /// Config file passed as `--config`, relative to the descriptor.
    #[serde(default)]
    pub config: Option<PathBuf>,
    /// CPUs the process may run on (empty: any).
    #[serde(default)]
    pub cpus: Vec<usize>,
    /// Restart policy.
    #[serde(default)]
    pub restart: Restart,
    /// Topics it publishes.
    #[serde(default)]
    pub publishes: Vec<String>,
    /// Topics it subscribes.
    #[serde(default)]
    pub subscribes: Vec<String>,
    /// When this process exits, the run is over and its exit code is the
    /// run's outcome (the simulator or log replay driver).
    #[serde(default)]
    pub ends_run: bool,
    /// How the process wakes for each of its inputs, e.g.
    /// `wake = { scan = "predictive" }` (passed as `--wake scan=predictive`;
    /// strategies: event, predictive, adaptive, busy). Inputs not named wait
    /// on their events.
    #[serde(default)]
    pub wake: std::collections::BTreeMap<String, String>,
}

/// The world files, for argument substitution and the report.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct WorldSpec {
    /// map_server YAML, relative to the descriptor.
    pub map: PathBuf,
    /// Waypoint file, relative to the descriptor.
    pub waypoints: PathBuf,
    /// Start pose `[x, y, yaw]`.
    pub start: [f64; 3],
}

/// A deploy descriptor.
#[derive(Debug, Clone, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Descriptor {
    /// Namespace of all services.
    #[serde(default = "default_namespace")]
    pub namespace: String,
    /// Clock mode.
    pub clock: ClockMode,
    /// Mutual feedback on or off (substituted as `{feedback}`).
    #[serde(default = "default_true")]
    pub feedback: bool,
    /// Seed (substituted as `{seed}`).
    #[serde(default = "default_seed")]
    pub seed: u64,
    /// Topics published by a process outside the descriptor (a third-party driver).
    #[serde(default)]
    pub external: Vec<String>,
    /// The world.
    pub world: Option<WorldSpec>,
    /// The processes.
    #[serde(rename = "process")]
    pub processes: Vec<ProcessSpec>,
}

fn default_namespace() -> String {
    ipc_types::DEFAULT_NAMESPACE.to_string()
}
fn default_true() -> bool {
    true
}
fn default_seed() -> u64 {
    1
}

/// A descriptor could not be read.
#[derive(Debug, thiserror::Error)]
pub enum DescriptorError {
    /// Not readable, malformed TOML, unknown key or bad value (the message
    /// names the file, and the line and key where there is one).
    #[error(transparent)]
    File(#[from] mfnav_config::ConfigError),
    /// Parsed but invalid.
    #[error("{path} is not a valid descriptor:\n  {}", problems.join("\n  "))]
    Invalid {
        /// The file.
        path: String,
        /// Every problem found.
        problems: Vec<String>,
    },
}

/// Parses a descriptor file.
pub fn load(path: &Path) -> Result<Descriptor, DescriptorError> {
    Ok(mfnav_config::load_toml(path)?)
}

/// Where binaries are looked up.
pub fn resolve_binary(binary: &str, bin_dir: &Path) -> Option<PathBuf> {
    let p = Path::new(binary);
    if p.components().count() > 1 {
        return p.is_file().then(|| p.to_path_buf());
    }
    let beside = bin_dir.join(binary);
    if beside.is_file() {
        return Some(beside);
    }
    std::env::var_os("PATH").and_then(|paths| {
        std::env::split_paths(&paths)
            .map(|d| d.join(binary))
            .find(|c| c.is_file())
    })
}

/// Where the processes' programs come from: binaries in a folder (or on
/// `PATH`), and optionally a multi-call program that runs the built-in
/// processes itself (an installed `mfnav` holds the stack's processes, so
/// that one installed binary is a whole stack).
#[derive(Debug, Clone, Copy)]
pub struct Programs<'a> {
    /// Folder searched first for a process's binary.
    pub bin_dir: &'a Path,
    /// The multi-call program, used for a built-in process whose binary is
    /// not in `bin_dir`.
    pub multi_call: Option<MultiCall<'a>>,
}

/// A program that runs other processes: `exe subcommand NAME ARGS...`.
#[derive(Debug, Clone, Copy)]
pub struct MultiCall<'a> {
    /// The program.
    pub exe: &'a Path,
    /// Its subcommand that runs a process.
    pub subcommand: &'a str,
    /// The binary names it can run.
    pub processes: &'a [&'a str],
}

impl Programs<'_> {
    /// The command line prefix that runs `binary`: its path in `bin_dir`,
    /// else the multi-call program for a built-in, else its path on `PATH`;
    /// `None` when it is nowhere.
    pub fn resolve(&self, binary: &str) -> Option<Vec<String>> {
        let beside = self.bin_dir.join(binary);
        if Path::new(binary).components().count() == 1 && beside.is_file() {
            return Some(vec![beside.display().to_string()]);
        }
        if let Some(m) = self.multi_call
            && m.processes.contains(&binary)
        {
            return Some(vec![
                m.exe.display().to_string(),
                m.subcommand.to_string(),
                binary.to_string(),
            ]);
        }
        resolve_binary(binary, self.bin_dir).map(|b| vec![b.display().to_string()])
    }
}

/// True when `path` has an execute bit set.
fn is_executable(path: &Path) -> bool {
    use std::os::unix::fs::PermissionsExt;
    std::fs::metadata(path).is_ok_and(|m| m.permissions().mode() & 0o111 != 0)
}

/// `arg` with the launcher's placeholders replaced.
fn substitute(arg: &str, d: &Descriptor, base: &Path) -> String {
    let mut s = arg.to_string();
    if let Some(w) = &d.world {
        s = s
            .replace("{map}", &base.join(&w.map).display().to_string())
            .replace(
                "{waypoints}",
                &base.join(&w.waypoints).display().to_string(),
            )
            .replace(
                "{start}",
                &format!("{},{},{}", w.start[0], w.start[1], w.start[2]),
            );
    }
    s.replace("{seed}", &d.seed.to_string())
        .replace("{feedback}", if d.feedback { "on" } else { "off" })
        .replace("{mode}", d.clock.as_str())
        .replace("{namespace}", &d.namespace)
}

/// The command line of process `p` (binary first): namespace, config, then
/// its arguments with the placeholders replaced. A value that starts with
/// `-` (a negative start pose) is joined to its option (`--start=-1,2,0`)
/// so that no argument parser takes it for an option. Call after
/// [`validate`].
pub fn command_line(d: &Descriptor, p: &ProcessSpec, base: &Path, bin_dir: &Path) -> Vec<String> {
    let programs = Programs {
        bin_dir,
        multi_call: None,
    };
    command_line_with(d, p, base, &programs)
}

/// [`command_line`] with the programs of `programs`.
pub fn command_line_with(
    d: &Descriptor,
    p: &ProcessSpec,
    base: &Path,
    programs: &Programs<'_>,
) -> Vec<String> {
    let mut command = programs
        .resolve(&p.binary)
        .unwrap_or_else(|| vec![p.binary.clone()]);
    command.extend(["--namespace".into(), d.namespace.clone()]);
    if let Some(c) = &p.config {
        command.push("--config".into());
        command.push(base.join(c).display().to_string());
    }
    for (input, wake) in &p.wake {
        command.push("--wake".into());
        command.push(format!("{input}={wake}"));
    }
    for a in &p.args {
        let a = substitute(a, d, base);
        let negative_value =
            a.starts_with('-') && a[1..].starts_with(|c: char| c.is_ascii_digit() || c == '.');
        match command.last_mut() {
            Some(option) if negative_value && option.starts_with("--") && !option.contains('=') => {
                *option = format!("{option}={a}");
            }
            _ => command.push(a),
        }
    }
    command
}

/// Checks a parsed descriptor; returns every problem found (empty: valid).
/// `base` is the descriptor's folder, `bin_dir` where binaries are looked up.
pub fn validate(d: &Descriptor, base: &Path, bin_dir: &Path) -> Vec<String> {
    let programs = Programs {
        bin_dir,
        multi_call: None,
    };
    validate_with(d, base, &programs)
}

/// [`validate`] with the programs of `programs`.
pub fn validate_with(d: &Descriptor, base: &Path, programs: &Programs<'_>) -> Vec<String> {
    let bin_dir = programs.bin_dir;
    let mut problems = Vec::new();
    if let Err(e) = ipc_types::validate_namespace(&d.namespace) {
        problems.push(format!("namespace: {e}"));
    }
    if d.processes.is_empty() {
        problems.push("no [[process]] entries".to_string());
    }
    let check_topic = |where_: &str, t: &str, problems: &mut Vec<String>| {
        if Topic::parse(t).is_none() {
            problems.push(format!(
                "{where_}: unknown topic {t:?} (topics: {})",
                Topic::ALL.map(|t| t.as_str()).join(", ")
            ));
        }
    };
    for t in &d.external {
        check_topic("external", t, &mut problems);
    }
    let mut names = BTreeSet::new();
    let mut published: BTreeSet<&str> = d.external.iter().map(String::as_str).collect();
    for p in &d.processes {
        if !names.insert(p.name.as_str()) {
            problems.push(format!("process {:?} is defined twice", p.name));
        }
        for t in &p.publishes {
            check_topic(&format!("process {:?} publishes", p.name), t, &mut problems);
            published.insert(t);
        }
        match programs.resolve(&p.binary) {
            None => problems.push(format!(
                "process {:?}: binary {:?} not found in {} or on PATH (build it with `cargo build --release --bins`)",
                p.name,
                p.binary,
                bin_dir.display()
            )),
            Some(b) if !is_executable(Path::new(&b[0])) => problems.push(format!(
                "process {:?}: {} is not executable (no execute permission)",
                p.name,
                b[0]
            )),
            Some(_) => {}
        }
        if let Some(c) = &p.config
            && !base.join(c).is_file()
        {
            problems.push(format!(
                "process {:?}: config {} does not exist",
                p.name,
                base.join(c).display()
            ));
        }
        if p.restart.policy == RestartPolicy::OnFailure && p.ends_run {
            problems.push(format!(
                "process {:?}: a process that ends the run cannot be restarted",
                p.name
            ));
        }
        for (input, wake) in &p.wake {
            if let Err(e) = wake.parse::<mfnav_plumbing::Wake>() {
                problems.push(format!("process {:?}: wake.{input}: {e}", p.name));
            }
            if !p.subscribes.iter().any(|t| t == input) {
                problems.push(format!(
                    "process {:?}: wake.{input}: not one of the topics it subscribes ({})",
                    p.name,
                    p.subscribes.join(", ")
                ));
            }
        }
        let allowed = mfnav_plumbing::allowed_cpus();
        for c in &p.cpus {
            if !allowed.contains(c) {
                problems.push(format!(
                    "process {:?}: cpu {c} is not available (this machine lets the launcher use cpus {allowed:?})",
                    p.name
                ));
            }
        }
        for a in &p.args {
            for placeholder in placeholders(a) {
                if !KNOWN_PLACEHOLDERS.contains(&placeholder.as_str()) {
                    problems.push(format!(
                        "process {:?}: unknown placeholder {{{placeholder}}} in {a:?}",
                        p.name
                    ));
                }
                if matches!(placeholder.as_str(), "map" | "waypoints" | "start")
                    && d.world.is_none()
                {
                    problems.push(format!(
                        "process {:?} uses {{{placeholder}}} but there is no [world]",
                        p.name
                    ));
                }
            }
        }
    }
    for p in &d.processes {
        for t in &p.subscribes {
            check_topic(
                &format!("process {:?} subscribes", p.name),
                t,
                &mut problems,
            );
            if !published.contains(t.as_str()) {
                problems.push(format!(
                    "process {:?} subscribes {t:?}, which no process publishes (mark it `external` if a third-party driver does)",
                    p.name
                ));
            }
        }
    }
    if d.processes.iter().filter(|p| p.ends_run).count() > 1 {
        problems.push("more than one process has ends_run = true".to_string());
    }
    if let Some(w) = &d.world {
        for (what, f) in [("map", &w.map), ("waypoints", &w.waypoints)] {
            if !base.join(f).is_file() {
                problems.push(format!(
                    "world {what}: {} does not exist",
                    base.join(f).display()
                ));
            }
        }
        if !w.start.iter().all(|v| v.is_finite()) {
            problems.push("world start: not finite".to_string());
        }
    }
    problems
}

/// Placeholders the launcher substitutes in arguments.
pub const KNOWN_PLACEHOLDERS: [&str; 7] = [
    "map",
    "waypoints",
    "start",
    "seed",
    "feedback",
    "mode",
    "namespace",
];

fn placeholders(arg: &str) -> Vec<String> {
    let mut out = Vec::new();
    let mut rest = arg;
    while let Some(i) = rest.find('{') {
        let Some(j) = rest[i..].find('}') else { break };
        out.push(rest[i + 1..i + j].to_string());
        rest = &rest[i + j + 1..];
    }
    out
}

/// Start order: a process starts after every process that subscribes one of
/// its topics (so no sample is published before its consumers listen);
/// the subscriptions of the process that ends the run (the driver, whose
/// first tick starts the clock and which waits for its own consumers) do
/// not count, which breaks the driver -> estimator -> navigator -> driver
/// loop; any other cycle is broken in descriptor order.
pub fn start_order(d: &Descriptor) -> Vec<usize> {
    let n = d.processes.len();
    // must_wait[i] = processes that must start before i.
    let must_wait: Vec<Vec<usize>> = (0..n)
        .map(|i| {
            (0..n)
                .filter(|&j| {
                    j != i
                        && !d.processes[j].ends_run
                        && d.processes[i]
                            .publishes
                            .iter()
                            .any(|t| d.processes[j].subscribes.contains(t))
                })
                .collect()
        })
        .collect();
    let mut started = vec![false; n];
    let mut order = Vec::with_capacity(n);
    while order.len() < n {
        let ready = (0..n).find(|&i| !started[i] && must_wait[i].iter().all(|&j| started[j]));
        // In a cycle nobody is ready: take the first not started.
        let next = ready.unwrap_or_else(|| (0..n).find(|&i| !started[i]).expect("one is left"));
        started[next] = true;
        order.push(next);
    }
    order
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Writes `text` as `t.toml` in a fresh folder and loads it.
    fn parse(text: &str, _: &Path) -> Result<Descriptor, DescriptorError> {
        let dir = std::env::temp_dir().join(format!(
            "mfnav-descriptor-test-{}-{:?}",
            std::process::id(),
            std::thread::current().id()
        ));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("t.toml");
        std::fs::write(&path, text).unwrap();
        load(&path)
    }

    fn sample() -> &'static str {
        r#"
namespace = "x"
clock = "lockstep"
[[process]]
name = "driver"
binary = "sh"
publishes = ["scan", "odom"]
subscribes = ["cmd_vel"]
ends_run = true
[[process]]
name = "estimator"
binary = "sh"
publishes = ["pose", "waypoints"]
subscribes = ["scan", "odom"]
[[process]]
name = "navigator"
binary = "sh"
publishes = ["cmd_vel"]
subscribes = ["pose", "waypoints"]
"#
    }

    #[test]
    fn a_good_descriptor_validates_and_orders_consumers_first() {
        let d = parse(sample(), Path::new("t.toml")).unwrap();
        assert_eq!(
            validate(&d, Path::new("."), Path::new("/nonexistent")),
            Vec::<String>::new()
        );
        let order: Vec<&str> = start_order(&d)
            .iter()
            .map(|&i| d.processes[i].name.as_str())
            .collect();
        // Consumers first, the driver last.
        assert_eq!(order, ["navigator", "estimator", "driver"]);
    }

    #[test]
    fn wake_choices_become_flags_and_bad_ones_are_reported() {
        let text = sample().replace(
            "subscribes = [\"scan\", \"odom\"]",
            "subscribes = [\"scan\", \"odom\"]\nwake = { scan = \"predictive\" }",
        );
        let d = parse(&text, Path::new("t.toml")).unwrap();
        assert!(validate(&d, Path::new("."), Path::new("/nonexistent")).is_empty());
        let est = d.processes.iter().find(|p| p.name == "estimator").unwrap();
        let cmd = command_line(&d, est, Path::new("."), Path::new("/nonexistent"));
        let at = cmd
            .iter()
            .position(|a| a == "--wake")
            .expect("--wake passed");
        assert_eq!(cmd[at + 1], "scan=predictive");

        let text = sample().replace(
            "subscribes = [\"scan\", \"odom\"]",
            "subscribes = [\"scan\", \"odom\"]\nwake = { scan = \"spin\", pose = \"busy\" }",
        );
        let d = parse(&text, Path::new("t.toml")).unwrap();
        let problems = validate(&d, Path::new("."), Path::new("/nonexistent"));
        assert!(
            problems
                .iter()
                .any(|p| p.contains("wake.scan") && p.contains("\"spin\"")),
            "{problems:?}"
        );
        assert!(
            problems
                .iter()
                .any(|p| p.contains("wake.pose") && p.contains("not one of the topics")),
            "{problems:?}"
        );
    }

    #[test]
    fn a_subscription_without_publisher_is_reported_unless_external() {
        let text = sample().replace(r#"publishes = ["scan", "odom"]"#, r#"publishes = ["odom"]"#);
        let d = parse(&text, Path::new("t.toml")).unwrap();
        let problems = validate(&d, Path::new("."), Path::new("/nonexistent"));
        assert!(
            problems.iter().any(|p| p.contains("subscribes \"scan\"")),
            "{problems:?}"
        );
        let text = format!("external = [\"scan\"]\n{text}");
        let d = parse(&text, Path::new("t.toml")).unwrap();
        assert!(validate(&d, Path::new("."), Path::new("/nonexistent")).is_empty());
    }

    #[test]
    fn unknown_keys_missing_binaries_and_bad_topics_are_errors() {
        let text = sample().replace("clock = \"lockstep\"", "clock = \"lockstep\"\ncolour = 1");
        let err = parse(&text, Path::new("t.toml")).unwrap_err().to_string();
        assert!(err.contains("t.toml") && err.contains("colour"), "{err}");
        let text = sample().replacen("binary = \"sh\"", "binary = \"no-such-binary-xyz\"", 1);
        let d = parse(&text, Path::new("t.toml")).unwrap();
        let problems = validate(&d, Path::new("."), Path::new("/nonexistent"));
        assert!(
            problems.iter().any(|p| p.contains("no-such-binary-xyz")),
            "{problems:?}"
        );
        let text = sample().replace("\"cmd_vel\"]\nends_run", "\"cmd_vell\"]\nends_run");
        let d = parse(&text, Path::new("t.toml")).unwrap();
        let problems = validate(&d, Path::new("."), Path::new("/nonexistent"));
        assert!(
            problems
                .iter()
                .any(|p| p.contains("unknown topic \"cmd_vell\"")),
            "{problems:?}"
        );
    }
}
