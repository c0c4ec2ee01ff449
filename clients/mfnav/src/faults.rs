//! `mfnav faults`: the fault campaign ([`mfnav_faults`]) as a command.

use anyhow::Context;
use std::path::PathBuf;
use std::process::ExitCode;

/// Marker lines of the README section `--markdown` replaces.
const BEGIN: &str = "<!-- mfnav-faults:begin -->";
const END: &str = "<!-- mfnav-faults:end -->";

/// Arguments of `mfnav faults`.
#[derive(clap::Args, Debug)]
pub struct FaultsArgs {
    /// Only the scenarios whose name contains one of these (comma-separated).
    #[arg(long, value_delimiter = ',')]
    only: Vec<String>,
    /// List the scenarios and exit.
    #[arg(long)]
    list: bool,
    /// Write the rows as JSON here.
    #[arg(long)]
    json: Option<PathBuf>,
    /// Write the table into this markdown file, between its
    /// `<!-- mfnav-faults:begin -->` / `end` markers (or as the whole file).
    #[arg(long)]
    markdown: Option<PathBuf>,
    /// The `deploy/` folder (default: the one of the source tree).
    #[arg(long)]
    deploy: Option<PathBuf>,
    /// Keep the scratch folder (descriptors, reports and the processes'
    /// logs of every scenario) and print where it is.
    #[arg(long)]
    keep: bool,
    /// Folder of the Radish logs (default: `../shared/datasets/radish` of the
    /// source tree); the log scenarios are skipped without it.
    #[arg(long)]
    radish: Option<PathBuf>,
}

/// Runs `mfnav faults`.
pub fn run(args: FaultsArgs) -> anyhow::Result<ExitCode> {
    if args.list {
        for n in mfnav_faults::scenario_names() {
            println!("{n}");
        }
        return Ok(ExitCode::SUCCESS);
    }
    // Outputs are checked before the scenarios run; `-` is stdout.
    mfnav_output::check_all([&args.json, &args.markdown])?;
    let tree = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../..");
    let bin_dir = std::env::current_exe()?
        .parent()
        .context("the executable's folder")?
        .to_path_buf();
    let radish = args
        .radish
        .clone()
        .unwrap_or_else(|| tree.join("../shared/datasets/radish"));
    let options = mfnav_faults::Options {
        bin_dir,
        deploy_dir: args.deploy.clone().unwrap_or_else(|| tree.join("deploy")),
        radish_dir: radish.is_dir().then_some(radish),
        work_dir: std::env::temp_dir().join(format!("mfnav-faults-{}", std::process::id())),
        only: args.only.clone(),
    };
    let work = options.work_dir.clone();
    let rows = mfnav_faults::run(options, |r| {
        eprintln!(
            "{:<28} {:<4} {:>6.1} s  {}",
            r.name,
            if r.pass { "ok" } else { "FAIL" },
            r.wall_s,
            r.observed
        );
    })?;
    if args.keep {
        eprintln!("scratch folder kept: {}", work.display());
    } else {
        std::fs::remove_dir_all(&work).ok();
    }
    let table = mfnav_faults::markdown(&rows);
    print!("{table}");
    if let Some(p) = &args.json {
        mfnav_output::Output::new(p).write(serde_json::to_string_pretty(&rows)? + "\n")?;
    }
    if let Some(p) = &args.markdown {
        let out = mfnav_output::Output::new(p);
        let existing = (!out.is_stdout())
            .then(|| std::fs::read_to_string(p).ok())
            .flatten();
        let text = existing
            .as_deref()
            .and_then(|e| mfnav_bench::report::splice_between(e, BEGIN, END, &table))
            .unwrap_or(table);
        out.write(text)?;
    }
    Ok(if rows.iter().all(|r| r.pass) {
        ExitCode::SUCCESS
    } else {
        ExitCode::from(1)
    })
}
