//! The waypoint feedback ON/OFF comparison on a real log (dead-reckoning mode).

use anyhow::bail;
use mfnav_estimation::{EstimatorParams, INITIAL_COV, Mode};

use crate::report::*;
use crate::source::RawLog;
use crate::truth::CorrectedPose;
use crate::waypoints::{
    PlacedWaypoint, WaypointError, WaypointGenParams, courses, generate_waypoints,
    run_with_waypoints,
};

/// Runs the feedback ON/OFF comparison in dead-reckoning mode: waypoints
/// along the corrected path, cut into courses of `per_course`; every course
/// is replayed with `seeds` seeds per setting. Row `k` of the result is the
/// `k`-th waypoint of a course, over all courses and seeds.
pub fn feedback_comparison(
    raw: &RawLog,
    corrected: &[CorrectedPose],
    map: &mfnav_world::OccupancyGrid,
    base: &EstimatorParams,
    gen_params: &WaypointGenParams,
    per_course: usize,
    seeds: usize,
) -> anyhow::Result<FeedbackComparison> {
    let placed = generate_waypoints(map, corrected, gen_params);
    feedback_comparison_of(
        raw,
        corrected,
        placed,
        base,
        per_course,
        gen_params.spacing,
        seeds,
    )
}

/// [`feedback_comparison`] on waypoints already placed (by
/// [`generate_waypoints`]); each course starts `lead` metres of path before
/// its first waypoint (see [`courses`]).
pub fn feedback_comparison_of(
    raw: &RawLog,
    corrected: &[CorrectedPose],
    placed: Vec<PlacedWaypoint>,
    base: &EstimatorParams,
    per_course: usize,
    lead: f64,
    seeds: usize,
) -> anyhow::Result<FeedbackComparison> {
    let courses = courses(&placed, corrected, per_course, lead);
    if courses.is_empty() {
        bail!(
            "{} waypoints found along the corrected path: not one course of {per_course}",
            placed.len()
        );
    }
    let n = per_course;
    let mut per: [Vec<Vec<WaypointError>>; 2] = [vec![Vec::new(); n], vec![Vec::new(); n]];
    let mut fb_applied = 0.0;
    // Per ON run: (implausible walls, heading applied, heading rejected,
    // crossing walls, too uncertain to feed back).
    let mut gates = (0.0, 0.0, 0.0, 0.0, 0.0);
    let mut cpu = (0.0, 0usize);
    let mut measurements = 0.0;
    // (sum, smallest) of the learnt heading-noise factor over the ON runs.
    let mut noise_scale = (0.0, f64::INFINITY);
    let mut no_measurement = [0.0; mfnav_estimation::NoMeasurement::ALL.len()];
    let runs = courses.len() * seeds;
    for (k, feedback) in [false, true].into_iter().enumerate() {
        let params = EstimatorParams {
            mode: Mode::DeadReckoning,
            feedback,
            ..base.clone()
        };
        for (start, course) in &courses {
            for seed in 1..=seeds as u64 {
                let run = run_with_waypoints(
                    raw,
                    corrected,
                    *start,
                    course,
                    &params,
                    None,
                    INITIAL_COV,
                    seed,
                )?;
                for (i, e) in run.errors.iter().enumerate() {
                    if let Some(e) = e {
                        per[k][i].push(*e);
                    }
                }
                if feedback {
                    fb_applied += run.replay.feedback_applied as f64 / runs as f64;
                    let c = &run.replay.counters;
                    let implausible =
                        c.no_measurement[mfnav_estimation::NoMeasurement::Implausible.index()];
                    gates.0 += implausible as f64 / runs as f64;
                    gates.1 += c.heading_applied as f64 / runs as f64;
                    gates.2 += c.heading_rejected as f64 / runs as f64;
                    gates.3 += c.no_measurement[mfnav_estimation::NoMeasurement::WrongWall.index()]
                        as f64
                        / runs as f64;
                    gates.4 += c.feedback_too_uncertain as f64 / runs as f64;
                    measurements += c.measurements as f64 / runs as f64;
                    noise_scale.0 += run.heading_noise_scale / runs as f64;
                    noise_scale.1 = noise_scale.1.min(run.heading_noise_scale);
                    for (sum, n) in no_measurement.iter_mut().zip(c.no_measurement) {
                        *sum += n as f64 / runs as f64;
                    }
                    cpu.0 += run.replay.cpu_s;
                    cpu.1 += run.replay.scans;
                }
            }
        }
    }
    let rows: Vec<WaypointRow> = (0..n)
        .map(|i| {
            let f = |k: usize, g: fn(&WaypointError) -> f64| {
                mean_std(&per[k][i].iter().map(g).collect::<Vec<_>>())
            };
            WaypointRow {
                number: i + 1,
                off_pose: f(0, |e| e.pose),
                on_pose: f(1, |e| e.pose),
                off_waypoint: f(0, |e| e.waypoint),
                on_waypoint: f(1, |e| e.waypoint),
            }
        })
        .collect();
    let avg = |g: fn(&WaypointRow) -> (f64, f64)| {
        let n = rows.len() as f64;
        (
            rows.iter().map(|r| g(r).0).sum::<f64>() / n,
            rows.iter().map(|r| g(r).1).sum::<f64>() / n,
        )
    };
    Ok(FeedbackComparison {
        courses: courses.len(),
        seeds,
        off_pose_avg: avg(|r| r.off_pose),
        on_pose_avg: avg(|r| r.on_pose),
        off_waypoint_avg: avg(|r| r.off_waypoint),
        on_waypoint_avg: avg(|r| r.on_waypoint),
        waypoints: placed,
        rows,
        feedback_applied: fb_applied,
        implausible_rejected: gates.0,
        wrong_wall_rejected: gates.3,
        too_uncertain: gates.4,
        measurements,
        no_measurement: mfnav_estimation::NoMeasurement::ALL
            .iter()
            .zip(no_measurement)
            .filter(|(_, n)| *n > 0.0)
            .map(|(reason, n)| (format!("{reason:?}"), n))
            .collect(),
        heading_applied: gates.1,
        heading_rejected: gates.2,
        heading_noise_scale: noise_scale,
        on_cpu_ms_per_scan: 1e3 * cpu.0 / cpu.1.max(1) as f64,
    })
}
