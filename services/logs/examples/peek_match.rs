use mfnav_logs::bag_log::{BagReadOptions, read_bag};
use mfnav_logs::relations::{RelationParams, load_relations, pose_at};
fn main() {
    let d = "/work/shared/datasets/radish/";
    let log = read_bag(format!("{d}intel.bag"), &BagReadOptions::default()).unwrap();
    let rel = load_relations(format!("{d}intel.relations")).unwrap();
    let traj: Vec<_> = log.odom.iter().map(|o| (o.stamp_ns, o.pose)).collect();
    let p = RelationParams::default();
    let (t0, t1) = (traj[0].0, traj[traj.len() - 1].0);
    println!(
        "odom {t0}..{t1}; scans {}..{}",
        log.scans[0].stamp_ns,
        log.scans[log.scans.len() - 1].stamp_ns
    );
    let mut n = 0;
    for r in &rel {
        for t in [r.stamp1_ns, r.stamp2_ns] {
            if pose_at(&traj, t, &p).is_none() {
                n += 1;
                let i = traj.partition_point(|x| x.0 < t);
                if n < 15 {
                    println!(
                        "t {t} i {i} prev {:?} next {:?}",
                        traj.get(i.wrapping_sub(1)).map(|x| t as i64 - x.0 as i64),
                        traj.get(i).map(|x| x.0 as i64 - t as i64)
                    );
                }
            }
        }
    }
    let gaps = traj
        .windows(2)
        .filter(|w| w[1].0 - w[0].0 > 1_000_000_000)
        .count();
    println!("missing {n}, odom gaps > 1 s: {gaps}");
}
