//! The paper's experiment in-process (Demura & Komoriya, section 4): many
//! complete [`mfnav_trial::Trial`]s per feedback mode, spread over OS
//! threads, aggregated like the paper's Tables 3 and 4 and drawn like its
//! Figure 8.
//!
//! - [`run_experiment`] runs `trials` trials in each mode of an
//!   [`ExperimentSpec`]. Trial `i` gets the seed [`trial_seed`]`(seed, i)` in
//!   both modes, so ON and OFF see the same systematic odometry errors (a
//!   paired comparison). Results are kept in trial order, so the report does
//!   not depend on the number of threads; only `wall_time_s` varies between
//!   runs ([`to_json`] can leave it out).
//! - [`aggregate_mode`] turns trial results into a [`ModeReport`]: finished
//!   count, failures by reason, per waypoint (1-based) mean and sample
//!   standard deviation of the self-position and waypoint errors over the
//!   trials that reached it, and the average row (the mean of the
//!   per-waypoint values).
//! - [`render_table`] / [`render_markdown`] lay the report out like Tables 3
//!   and 4, with the paper's figures ([`PaperFigures`]) beside them when the
//!   course has ten waypoints; nothing else about the course is special.
//! - [`plot_figure8`], [`plot_map`] and [`plot_report`] draw the figures (SVG or PNG).
//! - [`ExperimentArgs`] and [`run_cli`] are the `mfnav experiment` command
//!   (a command line flattens the arguments into its subcommand); the
//!   example `experiment` runs it standalone.
//!
//! The paper's average-row sigma is not the mean of its per-waypoint sigmas
//! but the spread of the per-waypoint means (see [`PAPER_AVERAGE_NOTE`]); the
//! reports carry both (`*_std_m` and `*_std_across_waypoints_m`).

#![forbid(unsafe_code)]
#![warn(missing_docs)]

mod cli;
mod paper;
mod plot;
mod run;
mod stats;
mod table;

pub use cli::{
    CliError, ExperimentArgs, FeedbackArg, LocalizationArg, parse_start, run_cli, spec_from_args,
};
pub use paper::{
    PAPER_AVERAGE_NOTE, PAPER_WAYPOINT_COUNT, PaperFigures, PaperMode, PaperWaypoint, TABLE3_OFF,
    TABLE3_ON, TABLE4_OFF, TABLE4_ON,
};
pub use plot::{PlotError, check_figure_path, figure_path, plot_figure8, plot_map, plot_report};
pub use run::{
    ExperimentError, ExperimentReport, ExperimentSpec, Runs, run_experiment, to_json, trial_seed,
};
pub use stats::{
    ABORTED, ModeReport, WaypointStats, aggregate_mode, failure_name, mean, mode_label,
    population_std, sample_std,
};
pub use table::{render_markdown, render_table};
