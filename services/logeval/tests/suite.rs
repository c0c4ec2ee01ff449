//! The localisation suite at CI size: the three shortest buildings of the
//! ten, one seed,
//! with the estimator's defaults, held to the suite's targets (the full
//! suite is `mfnav eval-suite`, figures in the README).

mod common;

use common::buildings;
use mfnav_logeval::suite::{SuiteArgs, markdown, run_suite};

#[test]
fn a_simulated_drive_through_a_building_holds_with_the_defaults() {
    let args = SuiteArgs {
        radish: None,
        buildings: Some(buildings()),
        radish_seeds: mfnav_logeval::args::parse_seeds("1").unwrap(),
        building_seeds: mfnav_logeval::args::parse_seeds("2").unwrap(),
        feedback_seeds: 1,
        only: vec!["seattle".into(), "orebro".into(), "freiburg-101".into()],
        config: None,
        markdown: None,
        json: None,
    };
    let r = run_suite(&args).unwrap();
    assert_eq!(r.buildings.len(), 3, "{r:?}");
    eprintln!("{}", markdown(&r));
    for row in &r.buildings {
        let b = &row.building;
        // The suite's targets: worst-seed mean <= 0.10 m, max < 1 m, and the
        // odometry alone far worse (so the drive tests something).
        assert!(
            row.worst <= 0.10,
            "{b}: mean position error {:.3} m",
            row.worst
        );
        assert!(row.max < 1.0, "{b}: max position error {:.2} m", row.max);
        assert!(
            row.odometry > 5.0 * row.worst,
            "{b}: odometry alone {:.2} m",
            row.odometry
        );
        assert_eq!(
            row.lost_updates, 0,
            "{b}: a false LOST on a localised drive"
        );
        // The waypoint feedback in dead reckoning beats dead reckoning alone
        // in every building (the building criterion; here Freiburg
        // 101 15.57 -> 14.40 m, Orebro 8.30 -> 2.27 m, Seattle 1.99 ->
        // 0.37 m), and where corridors give straight walls (Seattle,
        // Orebro) it must win clearly.
        let f = row.feedback.as_ref().expect("feedback figures");
        let (off, on) = (f.off_pose_avg.0, f.on_pose_avg.0);
        eprintln!("{b}: feedback OFF {off:.2} m, ON {on:.2} m");
        assert!(on < off, "{b}: feedback ON {on:.2} m vs OFF {off:.2} m");
        if b == "seattle" || b == "orebro" {
            assert!(
                on < 0.75 * off,
                "{b}: feedback ON {on:.2} m vs OFF {off:.2} m"
            );
        }
    }
}
