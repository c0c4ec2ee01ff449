//! The fuzz targets: every parser of the stack and the check of every wire
//! message, each with its seeds (real files of the project and of the
//! datasets, and small ones made here).

use mfnav_world::OccupancyGrid;
use std::path::{Path, PathBuf};

/// Where seeds come from.
#[derive(Debug, Clone)]
pub struct Sources {
    /// The `deploy/` folder.
    pub deploy: PathBuf,
    /// The Radish logs, when present (for bag, CARMEN and relations seeds).
    pub radish: Option<PathBuf>,
}

/// One fuzz target.
pub struct Target {
    /// Its name (for `--only` and the table).
    pub name: &'static str,
    /// What it feeds the input to.
    pub what: &'static str,
    /// The seeds.
    pub seeds: fn(&Sources) -> Vec<Vec<u8>>,
    /// Runs one input; must never panic, whatever the bytes.
    pub run: fn(&[u8]),
}

/// Every target.
pub fn all() -> Vec<Target> {
    vec![
        Target {
            name: "pgm",
            what: "map image (PGM P5/P2 here; PNG, BMP, ... by the image crate) + thresholding",
            seeds: pgm_seeds,
            run: run_pgm,
        },
        Target {
            name: "map-yaml",
            what: "map_server YAML",
            seeds: map_yaml_seeds,
            run: run_map_yaml,
        },
        Target {
            name: "waypoints-yaml",
            what: "waypoint file (YAML), checked on a map",
            seeds: waypoint_yaml_seeds,
            run: |b| run_waypoints(b, "w.yaml"),
        },
        Target {
            name: "waypoints-csv",
            what: "waypoint file (CSV), checked on a map",
            seeds: waypoint_csv_seeds,
            run: |b| run_waypoints(b, "w.csv"),
        },
        Target {
            name: "descriptor",
            what: "deploy descriptor TOML, validated, ordered, command lines",
            seeds: descriptor_seeds,
            run: run_descriptor,
        },
        Target {
            name: "stack-config",
            what: "stack configuration TOML, then every process's parameters",
            seeds: stack_seeds,
            run: run_stack,
        },
        Target {
            name: "bag",
            what: "ROS 1 bag container and messages",
            seeds: bag_seeds,
            run: run_bag,
        },
        Target {
            name: "carmen",
            what: "CARMEN log, lenient and strict",
            seeds: carmen_seeds,
            run: run_carmen,
        },
        Target {
            name: "relations",
            what: "Freiburg relations file",
            seeds: relations_seeds,
            run: run_relations,
        },
        Target {
            name: "mcap",
            what: "MCAP recording, as the replay reads it",
            seeds: mcap_seeds,
            run: run_mcap,
        },
        Target {
            name: "messages",
            what: "validate() of every wire message, and the consumers of a valid one",
            seeds: message_seeds,
            run: run_messages,
        },
    ]
}

fn file(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_default()
}

fn gunzip(p: &Path) -> Vec<u8> {
    let mut out = Vec::new();
    let f = std::fs::File::open(p);
    if let Ok(f) = f {
        let _ = std::io::Read::read_to_end(&mut flate2::read::MultiGzDecoder::new(f), &mut out);
    }
    out
}

/// The first `n` lines of `text`.
fn head(text: &[u8], n: usize) -> Vec<u8> {
    let mut out = Vec::new();
    for line in text.split(|&b| b == b'\n').take(n) {
        out.extend_from_slice(line);
        out.push(b'\n');
    }
    out
}

const MAP_YAML: &str = "image: f.pgm\nresolution: 0.05\norigin: [-1.0, -1.0, 0.0]\nnegate: 0\noccupied_thresh: 0.65\nfree_thresh: 0.196\n";

/// A small 40 x 30 map image: free inside, walls around.
fn small_pgm(binary: bool) -> Vec<u8> {
    let (w, h) = (40, 30);
    let px = |c: usize, r: usize| {
        if c == 0 || r == 0 || c == w - 1 || r == h - 1 {
            0u8
        } else {
            254
        }
    };
    if binary {
        let mut out = format!("P5\n# fuzz seed\n{w} {h}\n255\n").into_bytes();
        for r in 0..h {
            for c in 0..w {
                out.push(px(c, r));
            }
        }
        out
    } else {
        let mut out = format!("P2\n{w} {h}\n255\n");
        for r in 0..h {
            let row: Vec<String> = (0..w).map(|c| px(c, r).to_string()).collect();
            out.push_str(&row.join(" "));
            out.push('\n');
        }
        out.into_bytes()
    }
}

/// The small map the waypoint targets check against.
fn small_map() -> &'static OccupancyGrid {
    static MAP: std::sync::OnceLock<OccupancyGrid> = std::sync::OnceLock::new();
    MAP.get_or_init(|| {
        mfnav_world::map_from_parts(MAP_YAML, Path::new("f.yaml"), &small_pgm(true))
            .expect("the seed map loads")
    })
}

fn pgm_seeds(s: &Sources) -> Vec<Vec<u8>> {
    vec![
        small_pgm(true),
        small_pgm(false),
        file(&s.deploy.join("worlds/test-loop/map.pgm")),
        small_png(),
    ]
}

/// The binary seed map as an RGB PNG (the other decoder path).
fn small_png() -> Vec<u8> {
    let grey = image::load_from_memory(&small_pgm(true)).expect("the seed PGM decodes");
    let mut out = std::io::Cursor::new(Vec::new());
    image::DynamicImage::ImageRgb8(grey.into_rgb8())
        .write_to(&mut out, image::ImageFormat::Png)
        .expect("PNG encoding in memory");
    out.into_inner()
}

fn run_pgm(b: &[u8]) {
    if let Ok(g) = mfnav_world::map_from_parts(MAP_YAML, Path::new("f.yaml"), b) {
        // A loaded map must be usable: ray casts and the distance field.
        let _ = g.raycast(mfnav_geom::Point2::new(0.0, 0.0), 0.3, 5.0);
        if g.width * g.height <= 1 << 16 {
            let _ = g.distance_field();
        }
    }
}

fn map_yaml_seeds(s: &Sources) -> Vec<Vec<u8>> {
    let mut v = vec![MAP_YAML.as_bytes().to_vec()];
    for w in ["fmt-course", "test-loop"] {
        v.push(file(&s.deploy.join(format!("worlds/{w}/map.yaml"))));
    }
    v
}

fn run_map_yaml(b: &[u8]) {
    let text = String::from_utf8_lossy(b);
    let _ = mfnav_world::map_from_parts(&text, Path::new("f.yaml"), &small_pgm(true));
}

fn waypoint_yaml_seeds(s: &Sources) -> Vec<Vec<u8>> {
    let mut v = vec![b"frame: map\nswitch_radius: 0.25\nwaypoints:\n  - {x: 0.2, y: 0.3}\n  - {x: 0.5, y: 0.2, d: 0.3}\n  - {x: 0.1, y: 0.1, d: [0.2, 0.3]}\n".to_vec()];
    for w in ["fmt-course", "test-loop"] {
        v.push(file(&s.deploy.join(format!("worlds/{w}/waypoints.yaml"))));
    }
    v
}

fn waypoint_csv_seeds(_: &Sources) -> Vec<Vec<u8>> {
    vec![b"# x, y, d, d2\n0.2, 0.3\n0.5, 0.2, 0.3\n0.1, 0.1, 0.2, 0.3\n".to_vec()]
}

fn run_waypoints(b: &[u8], name: &str) {
    let text = String::from_utf8_lossy(b);
    if let Ok(list) = mfnav_world::parse_waypoints(&text, Path::new(name), Some(small_map())) {
        let _ = mfnav_world::duplicate_waypoints(&list);
        let _ = mfnav_world::waypoints_yaml_string(&list);
    }
}

fn descriptor_seeds(s: &Sources) -> Vec<Vec<u8>> {
    [
        "fmt-course.toml",
        "fmt-course-realtime.toml",
        "external-driver.toml",
    ]
    .iter()
    .map(|d| file(&s.deploy.join(d)))
    .collect()
}

fn run_descriptor(b: &[u8]) {
    let text = String::from_utf8_lossy(b);
    let Ok(d) = mfnav_config::parse_toml::<mfnav_deploy::Descriptor>(&text, "d.toml") else {
        return;
    };
    let here = Path::new(".");
    let problems = mfnav_deploy::validate(&d, here, here);
    let _ = mfnav_deploy::start_order(&d);
    if problems.is_empty() {
        for p in &d.processes {
            let _ = mfnav_deploy::command_line(&d, p, here, here);
        }
    }
}

fn stack_seeds(s: &Sources) -> Vec<Vec<u8>> {
    let full = toml_of(&mfnav_trial::StackConfig::default());
    vec![file(&s.deploy.join("config/stack.toml")), full.into_bytes()]
}

fn toml_of<T: serde::Serialize>(v: &T) -> String {
    // Through JSON: the TOML writer is not a dependency of this crate.
    let json = serde_json::to_value(v).expect("serialises");
    let mut out = String::new();
    json_to_toml(&json, "", &mut out);
    out
}

/// A flat `[a.b]` rendering of a JSON object of tables and scalars.
fn json_to_toml(v: &serde_json::Value, prefix: &str, out: &mut String) {
    let Some(map) = v.as_object() else {
        return;
    };
    for (k, v) in map {
        if !v.is_object() {
            out.push_str(&format!("{k} = {}\n", scalar(v)));
        }
    }
    for (k, v) in map {
        if v.is_object() {
            let name = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.push_str(&format!("[{name}]\n"));
            json_to_toml(v, &name, out);
        }
    }
}

fn scalar(v: &serde_json::Value) -> String {
    match v {
        serde_json::Value::Array(a) => {
            format!("[{}]", a.iter().map(scalar).collect::<Vec<_>>().join(", "))
        }
        serde_json::Value::Null => "0".into(),
        other => other.to_string(),
    }
}

fn run_stack(b: &[u8]) {
    let text = String::from_utf8_lossy(b);
    let Ok(c) = mfnav_config::parse_toml::<mfnav_trial::StackConfig>(&text, "s.toml") else {
        return;
    };
    let map = small_map().clone();
    let _ = mfnav_planner::Navigator::new(c.planner.clone());
    let _ = mfnav_sim::Simulation::new(c.sim.clone(), map.clone(), mfnav_geom::Pose2::default(), 1);
    let wps = mfnav_world::WaypointList {
        frame: "map".into(),
        switch_radius: 0.25,
        waypoints: vec![],
    };
    let _ = mfnav_estimation::Estimator::new(
        c.estimator,
        Some(map),
        wps,
        mfnav_geom::Pose2::default(),
        mfnav_estimation::INITIAL_COV,
        1,
    );
}

fn bag_seeds(s: &Sources) -> Vec<Vec<u8>> {
    use mfnav_logs::bag::{Bag, Compression, writer::write_bag};
    let mut msgs: Vec<(u32, u64, Vec<u8>)> = Vec::new();
    let mut conns: Vec<(String, String)> = Vec::new();
    if let Some(r) = &s.radish
        && let Ok(bag) = Bag::open(r.join("mit-csail.bag"))
    {
        let mut per_conn = std::collections::BTreeMap::new();
        for m in bag.messages().flatten() {
            let n = per_conn.entry(m.conn).or_insert(0);
            if *n < 3 {
                *n += 1;
                let c = bag.connection(m.conn).expect("known connection");
                let id = match conns.iter().position(|x| x.0 == c.topic) {
                    Some(i) => i,
                    None => {
                        conns.push((c.topic.clone(), c.msg_type.clone()));
                        conns.len() - 1
                    }
                };
                msgs.push((id as u32, m.time_ns, m.data.to_vec()));
            }
            if per_conn.len() >= 3 && per_conn.values().all(|&n| n >= 3) {
                break;
            }
        }
    }
    if conns.is_empty() {
        conns.push(("/scan".into(), "sensor_msgs/LaserScan".into()));
        msgs.push((0, 1_000_000_000, vec![0; 64]));
    }
    let c: Vec<(&str, &str)> = conns
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    vec![
        write_bag(&c, &msgs, Compression::None, 3),
        write_bag(&c, &msgs, Compression::Lz4, 4),
        write_bag(&c, &msgs, Compression::Bz2, 100),
    ]
}

fn run_bag(b: &[u8]) {
    if let Ok(bag) = mfnav_logs::bag::Bag::from_bytes("f.bag", b.to_vec()) {
        let _ = mfnav_logs::bag_log::bag_to_log(&bag, &Default::default());
    }
}

fn carmen_seeds(s: &Sources) -> Vec<Vec<u8>> {
    let mut v = vec![b"# CARMEN\nODOM 1 2 0.5 0.1 0 0 5.25 host 5.3\nFLASER 3 1.0 2.0 81.91 1 2 0.5 1 2 0.5 5.3 host 5.4\nPARAM x y\n".to_vec()];
    if let Some(r) = &s.radish {
        v.push(head(&file(&r.join("mit-csail.clf")), 12));
        v.push(head(&gunzip(&r.join("intel-corrected.log.gz")), 12));
    }
    v
}

fn run_carmen(b: &[u8]) {
    use mfnav_logs::carmen::{CarmenParams, read_carmen_from};
    let _ = read_carmen_from(b, "f.log", CarmenParams::default());
    let strict = CarmenParams {
        strict: true,
        ..CarmenParams::default()
    };
    let _ = read_carmen_from(b, "f.log", strict);
}

fn relations_seeds(s: &Sources) -> Vec<Vec<u8>> {
    let mut v = vec![b"# t1 t2 x y z roll pitch yaw\n1.5 2.5 0.1 0.2 0 0 0 0.05\n".to_vec()];
    if let Some(r) = &s.radish {
        v.push(head(&file(&r.join("mit-csail.relations")), 40));
    }
    v
}

fn run_relations(b: &[u8]) {
    let text = String::from_utf8_lossy(b);
    if let Ok(rel) = mfnav_logs::relations::parse_relations(&text, "f.relations") {
        let traj = [
            (0u64, mfnav_geom::Pose2::default()),
            (u64::MAX / 2, mfnav_geom::Pose2::new(1.0, 0.0, 0.0)),
        ];
        let _ = mfnav_logs::relations::evaluate_relations(&traj, &rel, &Default::default());
    }
}

fn mcap_seeds(_: &Sources) -> Vec<Vec<u8>> {
    vec![crate::seeds::small_recording()]
}

fn run_mcap(b: &[u8]) {
    let _ = mfnav_recorder::check_recording(b);
}

fn message_seeds(_: &Sources) -> Vec<Vec<u8>> {
    crate::seeds::messages()
}

/// The input's first byte picks the message type; the rest are its bytes
/// (cut or zero-padded to its size).
fn run_messages(b: &[u8]) {
    use ipc_types::{Message, Topic, with_message_type};
    let Some((&pick, rest)) = b.split_first() else {
        return;
    };
    let topic = Topic::ALL[pick as usize % Topic::ALL.len()];
    with_message_type!(topic, M => {
        let mut bytes = rest.to_vec();
        bytes.resize(std::mem::size_of::<M>(), 0);
        if let Some(m) = <M as Message>::from_bytes(&bytes)
            && m.validate().is_ok()
        {
            crate::seeds::consume(&m);
        }
    });
}
