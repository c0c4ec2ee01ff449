//! mfnav's own JSON renderings, for the topics without a Foxglove schema
//! (counts respected, unused capacity left out), and JSON schemas inferred
//! from them.

use ipc_types::{GnssFix, NavStatus, Odometry, Pose2D, VelocityCommand, WaypointStates};
use serde_json::{Value, json};

fn pose2(p: &Pose2D) -> Value {
    json!({"x": p.x, "y": p.y, "yaw": p.yaw})
}

/// `mfnav.Odometry`.
pub fn odometry(m: &Odometry) -> Value {
    json!({"seq": m.header.seq, "stamp_ns": m.header.stamp_ns, "pose": pose2(&m.pose),
           "linear": m.linear, "angular": m.angular,
           "pose_covariance": m.pose_covariance, "twist_covariance": m.twist_covariance})
}

/// `mfnav.GnssFix`.
pub fn gnss(m: &GnssFix) -> Value {
    json!({"seq": m.header.seq, "stamp_ns": m.header.stamp_ns, "x": m.x, "y": m.y,
           "covariance": m.covariance, "fix_quality": m.fix_quality, "satellites": m.satellites})
}

/// `mfnav.WaypointStates`: every waypoint's nominal and corrected position,
/// covariance, constraint and status (to plot, beside the drawn scene).
pub fn waypoint_states(m: &WaypointStates) -> Value {
    let wps: Vec<Value> = m
        .valid()
        .iter()
        .map(|w| {
            json!({"nominal_x": w.nominal_x, "nominal_y": w.nominal_y,
                   "corrected_x": w.corrected_x, "corrected_y": w.corrected_y,
                   "covariance": w.covariance, "d_x": w.d_x, "d_y": w.d_y,
                   "constraint": w.constraint, "status": w.status})
        })
        .collect();
    json!({"seq": m.header.seq, "stamp_ns": m.header.stamp_ns, "pose_seq": m.pose_seq,
           "active_index": m.active_index, "count": m.count,
           "switch_radius": m.switch_radius, "waypoints": wps})
}

/// `mfnav.VelocityCommand`.
pub fn velocity_command(m: &VelocityCommand) -> Value {
    json!({"seq": m.header.seq, "stamp_ns": m.header.stamp_ns, "linear": m.linear,
           "angular": m.angular, "pose_seq": m.pose_seq, "scan_seq": m.scan_seq})
}

/// `mfnav.NavStatus`.
pub fn nav_status(m: &NavStatus) -> Value {
    json!({"seq": m.header.seq, "stamp_ns": m.header.stamp_ns, "state": m.state,
           "active_waypoint": m.active_waypoint, "distance_to_waypoint": m.distance_to_waypoint,
           "pose_seq": m.pose_seq, "local_minima": m.local_minima, "stale_stops": m.stale_stops})
}

/// A JSON Schema (draft 2020-12 subset) describing the shape of `v`.
pub fn infer_schema(v: &Value) -> Value {
    match v {
        Value::Null => json!({}),
        Value::Bool(_) => json!({"type": "boolean"}),
        Value::Number(n) if n.is_f64() => json!({"type": "number"}),
        Value::Number(_) => json!({"type": "integer"}),
        Value::String(_) => json!({"type": "string"}),
        Value::Array(items) => match items.first() {
            Some(first) => json!({"type": "array", "items": infer_schema(first)}),
            None => json!({"type": "array", "items": {"type": "number"}}),
        },
        Value::Object(map) => {
            let props: serde_json::Map<String, Value> = map
                .iter()
                .map(|(k, v)| (k.clone(), infer_schema(v)))
                .collect();
            json!({"type": "object", "properties": props})
        }
    }
}

/// A titled JSON schema (bytes), inferred from a sample value.
pub fn schema_of(title: &str, sample: &Value) -> Vec<u8> {
    let mut s = infer_schema(sample);
    s["title"] = json!(title);
    s["$schema"] = json!("https://json-schema.org/draft/2020-12/schema");
    serde_json::to_vec(&s).expect("schemas serialise")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inferred_schemas_describe_nested_arrays() {
        let s = infer_schema(&json!({"a": [{"x": 1.0, "n": 2}], "b": "s"}));
        assert_eq!(
            s["properties"]["a"]["items"]["properties"]["x"]["type"],
            "number"
        );
        assert_eq!(
            s["properties"]["a"]["items"]["properties"]["n"]["type"],
            "integer"
        );
        assert_eq!(s["properties"]["b"]["type"], "string");
    }
}
