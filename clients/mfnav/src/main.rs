//! `mfnav`: the command line of the mfnav navigation stack.
//!
//! - `mfnav types [--json]`: the wire layout of every message (the contract
//!   other-language clients are tested against).
//! - `mfnav echo TOPIC`: print a topic's samples, typed, as text or JSON lines.
//! - `mfnav hz TOPIC`: a topic's rate (iceoryx2 0.10's `iox2` has no rate command).
//! - `mfnav up [DESCRIPTOR]`: start a whole stack and supervise it.
//! - `mfnav experiment`: the paper's experiment, in-process, many trials.
//! - `mfnav bench`: latency of the transports and of the pipeline.
//! - `mfnav record` / `mfnav replay`: MCAP recordings of the topics.
//! - `mfnav view`: a live Foxglove view (WebSocket) of a running stack.
//! - `mfnav bridge`: chosen topics between the stack and Zenoh (other hosts).
//! - `mfnav map build` / `mfnav eval-log`: real robot logs.
//! - `mfnav faults`: the fault campaign.

#![forbid(unsafe_code)]

mod course_gen;
mod echo;
mod faults;
mod launch;
mod list;

use clap::{Parser, Subcommand};

#[derive(Parser)]
#[command(name = "mfnav", version, about = "The mfnav navigation stack")]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Print the layout of every message type.
    Types {
        /// Machine-readable JSON (name, type name, size, alignment, fields).
        #[arg(long)]
        json: bool,
    },
    /// Print the samples of a topic as they arrive.
    Echo(echo::EchoArgs),
    /// Print a topic's rate.
    Hz(echo::HzArgs),
    /// List the services of a namespace: type, publishers, subscribers, rate.
    List(list::ListArgs),
    /// Describe one service: type, ports, buffers, rate.
    Info(list::InfoArgs),
    /// Start a whole stack from a deploy descriptor and supervise it.
    Up(launch::UpArgs),
    /// Reproduce the paper's experiment in-process: many trials, feedback on and off.
    Experiment(mfnav_experiment::ExperimentArgs),
    /// Latency benchmark: transports between two processes, and the pipeline.
    Bench(mfnav_bench::BenchArgs),
    /// Record the stack's topics into an MCAP file.
    Record(mfnav_recorder::RecordArgs),
    /// Play an MCAP recording back into the topics.
    Replay(mfnav_recorder::ReplayArgs),
    /// Serve a live view of a stack to Foxglove (WebSocket protocol).
    View(mfnav_view::ViewArgs),
    /// Forward chosen topics between this host's stack and Zenoh (operator
    /// stations, processes on other computers).
    Bridge(mfnav_bridge::BridgeArgs),
    /// Write a generated corridor world (the paper's course, the test loop).
    CourseGen(course_gen::CourseGenArgs),
    /// Maps from robot logs.
    Map {
        #[command(subcommand)]
        command: MapCommand,
    },
    /// Localisation accuracy on a real robot log against its ground-truth relations.
    EvalLog(mfnav_logeval::EvalLogArgs),
    /// The localisation suite: Radish logs and simulated replays of ten buildings, at the defaults.
    EvalSuite(mfnav_logeval::SuiteArgs),
    /// The fault campaign: the stack's processes under faults, scored.
    Faults(faults::FaultsArgs),
}

#[derive(Subcommand)]
enum MapCommand {
    /// Build an occupancy grid (map_server format) from a log with known poses.
    Build(mfnav_logeval::MapBuildArgs),
}

fn main() -> anyhow::Result<std::process::ExitCode> {
    // `mfnav run-process NAME ARGS...`: one of the stack's processes, for
    // `mfnav up` where its binary is not installed beside this one. Before
    // clap: the arguments are the process's own.
    let mut argv = std::env::args_os();
    if argv.nth(1).is_some_and(|a| a == launch::RUN_PROCESS) {
        let Some(name) = argv.next() else {
            anyhow::bail!(
                "mfnav {}: which process? ({})",
                launch::RUN_PROCESS,
                launch::BUILTIN_PROCESSES.join(", ")
            );
        };
        return launch::run_builtin(&name.to_string_lossy(), argv.collect());
    }
    // SIGPIPE as other Unix tools for mfnav's own commands (not for the
    // processes above, which handle a closed pipe as their binaries do).
    mfnav_plumbing::default_sigpipe();
    let cli = Cli::parse();
    let default_level = match &cli.command {
        Command::Up(a) if a.quiet() => "warn",
        _ => "info",
    };
    mfnav_plumbing::init_logging_at(default_level);
    match cli.command {
        Command::Types { json } => {
            if json {
                println!("{}", ipc_types::layout::describe_all_json());
            } else {
                for t in ipc_types::layout::describe_all() {
                    println!(
                        "{:<18} {:<28} {:>7} bytes, align {}{}",
                        t.name,
                        t.type_name,
                        t.size,
                        t.align,
                        t.topic.map(|s| format!(", topic {s}")).unwrap_or_default()
                    );
                    for f in &t.fields {
                        let count = if f.count > 1 {
                            format!("[{}]", f.count)
                        } else {
                            String::new()
                        };
                        println!(
                            "    {:>7}  {}: {}{}",
                            f.offset, f.name, f.element_type, count
                        );
                    }
                }
            }
            Ok(std::process::ExitCode::SUCCESS)
        }
        Command::Echo(args) => echo::run(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Hz(args) => echo::run_hz(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::List(args) => list::run_list(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Info(args) => list::run_info(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Up(args) => launch::run(args),
        Command::Experiment(args) => {
            mfnav_experiment::run_cli(&args, &mut std::io::stdout().lock())?;
            Ok(std::process::ExitCode::SUCCESS)
        }
        Command::Bench(args) => mfnav_bench::run(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Record(args) => {
            mfnav_recorder::record(args).map(|()| std::process::ExitCode::SUCCESS)
        }
        Command::Replay(args) => {
            mfnav_recorder::replay(args).map(|()| std::process::ExitCode::SUCCESS)
        }
        Command::View(args) => mfnav_view::view(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Bridge(args) => {
            mfnav_bridge::bridge(args).map(|()| std::process::ExitCode::SUCCESS)
        }
        Command::CourseGen(args) => course_gen::run(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::Map {
            command: MapCommand::Build(args),
        } => mfnav_logeval::map_build(args).map(|()| std::process::ExitCode::SUCCESS),
        Command::EvalLog(args) => {
            mfnav_logeval::eval_log(args).map(|()| std::process::ExitCode::SUCCESS)
        }
        Command::EvalSuite(args) => {
            mfnav_logeval::eval_suite(args).map(|()| std::process::ExitCode::SUCCESS)
        }
        Command::Faults(args) => faults::run(args),
    }
}
