//! Client publishing: what a Foxglove client may send, and its decoding.
//!
//! A client (Foxglove's Publish panel, the 3D panel's publish-pose tool)
//! advertises a channel with a topic, an encoding and a schema name, then
//! sends messages on it. The bridge takes `goal_pose`
//! (`geometry_msgs/msg/PoseStamped`) and `fault_set`
//! (`multirotor_msgs/msg/FaultSet`), in `cdr` (the bytes on the wire: the
//! 4-byte encapsulation header, then the CDR body) or `json` (the message's
//! fields by their `.msg` names; fields left out keep their default, a field
//! the type does not have is refused). Anything else is refused with the
//! reason, and the bridge goes on.

use multirotor_msgs::{from_cdr_bytes, geometry_msgs::PoseStamped, msg::FaultSet, RosMessage};
use multirotor_ros::topics;
use serde_json::Value;

/// A topic a client may publish on.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Target {
    /// `goal_pose`: where the stabilizer goes.
    Goal,
    /// `fault_set`: the motors that have failed (plant, allocator).
    Faults,
}

/// What a client sent, decoded.
#[derive(Debug, Clone, PartialEq)]
pub enum Incoming {
    Goal(PoseStamped),
    Faults(FaultSet),
}

/// The encodings a client may publish in.
pub const ENCODINGS: [&str; 2] = ["cdr", "json"];

fn absolute(t: &str) -> String {
    multirotor_bag::reader::absolute(t)
}

impl Target {
    /// Every target.
    pub const ALL: [Target; 2] = [Target::Goal, Target::Faults];

    /// The topic's absolute name (`/goal_pose`).
    pub fn topic(self) -> String {
        absolute(match self {
            Target::Goal => topics::GOAL_POSE.name,
            Target::Faults => topics::FAULT_SET.name,
        })
    }

    /// The ROS type name.
    pub fn type_name(self) -> &'static str {
        match self {
            Target::Goal => PoseStamped::TYPE_NAME,
            Target::Faults => FaultSet::TYPE_NAME,
        }
    }

    /// The target of a client's channel, or why it is refused.
    pub fn of_channel(topic: &str, encoding: &str, schema_name: &str) -> Result<Target, String> {
        let name = absolute(topic);
        let Some(t) = Target::ALL.into_iter().find(|t| t.topic() == name) else {
            let allowed: Vec<String> = Target::ALL.iter().map(|t| t.topic()).collect();
            return Err(format!(
                "clients may publish on {} only, not on {topic}",
                allowed.join(" and ")
            ));
        };
        if !ENCODINGS.contains(&encoding) {
            return Err(format!(
                "{name}: encoding `{encoding}` is not supported (cdr or json)"
            ));
        }
        if !schema_name.is_empty() && canonical(schema_name) != t.type_name() {
            return Err(format!("{name} is {}, not {schema_name}", t.type_name()));
        }
        Ok(t)
    }

    /// Decode one message a client sent on this target in `encoding`.
    pub fn decode(self, encoding: &str, payload: &[u8]) -> Result<Incoming, String> {
        match self {
            Target::Goal => decode::<PoseStamped>(encoding, payload).map(Incoming::Goal),
            Target::Faults => decode::<FaultSet>(encoding, payload).map(Incoming::Faults),
        }
    }
}

/// `pkg/Name` → `pkg/msg/Name`.
fn canonical(name: &str) -> String {
    match name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, n] => format!("{pkg}/msg/{n}"),
        _ => name.to_string(),
    }
}

/// One message of type `M` in `encoding`.
pub fn decode<M: RosMessage>(encoding: &str, payload: &[u8]) -> Result<M, String> {
    match encoding {
        "cdr" => {
            from_cdr_bytes::<M>(payload).map_err(|e| format!("not a CDR {}: {e}", M::TYPE_NAME))
        }
        "json" => from_json::<M>(payload),
        other => Err(format!("encoding `{other}` is not supported (cdr or json)")),
    }
}

/// A JSON object of `M`'s fields over `M`'s defaults.
pub fn from_json<M: RosMessage>(payload: &[u8]) -> Result<M, String> {
    let patch: Value = serde_json::from_slice(payload).map_err(|e| format!("not JSON: {e}"))?;
    if !patch.is_object() {
        return Err(format!("a {} must be a JSON object", M::TYPE_NAME));
    }
    let mut base = serde_json::to_value(M::default())
        .map_err(|e| format!("cannot represent {}: {e}", M::TYPE_NAME))?;
    merge(&mut base, patch, "")?;
    serde_json::from_value::<M>(base).map_err(|e| format!("not a {}: {e}", M::TYPE_NAME))
}

/// `patch` over `base`: objects field by field (a field `base` does not
/// have is refused), anything else replaced whole.
fn merge(base: &mut Value, patch: Value, path: &str) -> Result<(), String> {
    match (base, patch) {
        (Value::Object(b), Value::Object(p)) => {
            for (k, v) in p {
                let here = if path.is_empty() {
                    k.clone()
                } else {
                    format!("{path}.{k}")
                };
                // what Foxglove's 3D panel sends for a ROS 1 header too:
                // `seq` (gone in ROS 2) and a time's `nsec` (`nanosec`)
                let k = if k == "nsec" && b.contains_key("nanosec") {
                    "nanosec".to_string()
                } else {
                    k
                };
                if k == "seq" && path.ends_with("header") && !b.contains_key("seq") {
                    continue;
                }
                match b.get_mut(&k) {
                    Some(slot) => merge(slot, v, &here)?,
                    None => return Err(format!("unknown field `{here}`")),
                }
            }
            Ok(())
        }
        (Value::Object(_), other) => Err(format!(
            "`{}` must be an object, got {other}",
            if path.is_empty() { "the message" } else { path }
        )),
        (slot, v) => {
            *slot = v;
            Ok(())
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_msgs::to_cdr_bytes;

    #[test]
    fn channels_are_taken_on_the_two_topics_only() {
        assert_eq!(
            Target::of_channel("goal_pose", "json", "geometry_msgs/msg/PoseStamped"),
            Ok(Target::Goal)
        );
        assert_eq!(
            Target::of_channel("/goal_pose", "cdr", "geometry_msgs/PoseStamped"),
            Ok(Target::Goal)
        );
        assert_eq!(
            Target::of_channel("/fault_set", "cdr", ""),
            Ok(Target::Faults)
        );
        let e = Target::of_channel("/motor_command", "cdr", "").unwrap_err();
        assert!(e.contains("/goal_pose and /fault_set"), "{e}");
        let e = Target::of_channel("goal_pose", "protobuf", "").unwrap_err();
        assert!(e.contains("protobuf"), "{e}");
        let e = Target::of_channel("fault_set", "json", "std_msgs/msg/String").unwrap_err();
        assert!(e.contains("multirotor_msgs/msg/FaultSet"), "{e}");
    }

    #[test]
    fn json_fills_in_defaults() {
        let m = Target::Goal
            .decode(
                "json",
                br#"{"header": {"frame_id": "world"}, "pose": {"position": {"x": 1.5, "y": -2, "z": 3}}}"#,
            )
            .unwrap();
        let Incoming::Goal(g) = m else {
            panic!("{m:?}")
        };
        assert_eq!(g.header.frame_id, "world");
        assert_eq!(
            (g.pose.position.x, g.pose.position.y, g.pose.position.z),
            (1.5, -2.0, 3.0)
        );
        // the default orientation (w = 1), not zeros
        assert_eq!(g.pose.orientation.w, 1.0);
        let f = Target::Faults
            .decode("json", br#"{"failed_motors": [1, 3]}"#)
            .unwrap();
        assert_eq!(
            f,
            Incoming::Faults(FaultSet {
                failed_motors: vec![1, 3],
                ..Default::default()
            })
        );
    }

    /// What Foxglove's 3D panel publishes with its pose tool: a ROS 1
    /// style header (`seq`, a stamp with `nsec`) in the display frame.
    #[test]
    fn the_3d_panel_s_goal_is_taken() {
        let m = Target::Goal
            .decode(
                "json",
                br#"{"header": {"seq": 0, "stamp": {"sec": 1766412000, "nsec": 250000000}, "frame_id": "world"},
                     "pose": {"position": {"x": 1.0, "y": 2.0, "z": 0.0},
                              "orientation": {"x": 0.0, "y": 0.0, "z": 0.38268343, "w": 0.92387953}}}"#,
            )
            .unwrap();
        let Incoming::Goal(g) = m else {
            panic!("{m:?}")
        };
        assert_eq!(g.header.stamp.sec, 1766412000);
        assert_eq!(g.header.stamp.nanosec, 250000000);
        assert_eq!((g.pose.position.x, g.pose.position.y), (1.0, 2.0));
        assert_eq!(g.pose.orientation.w, 0.92387953);
        // `seq` only where a header is
        let e = Target::Goal
            .decode("json", br#"{"pose": {"seq": 1}}"#)
            .unwrap_err();
        assert!(e.contains("unknown field `pose.seq`"), "{e}");
    }

    #[test]
    fn malformed_json_is_refused_with_the_reason() {
        let cases: [(&[u8], &str); 6] = [
            (b"{", "not JSON"),
            (b"[1, 2]", "JSON object"),
            (br#"{"failed": [1]}"#, "unknown field `failed`"),
            (
                br#"{"failed_motors": [1, 300]}"#,
                "not a multirotor_msgs/msg/FaultSet",
            ),
            (
                br#"{"failed_motors": "1,3"}"#,
                "not a multirotor_msgs/msg/FaultSet",
            ),
            (
                br#"{"failed_motors": {"a": 1}}"#,
                "not a multirotor_msgs/msg/FaultSet",
            ),
        ];
        for (payload, why) in cases {
            let e = Target::Faults.decode("json", payload).unwrap_err();
            assert!(e.contains(why), "{}: {e}", String::from_utf8_lossy(payload));
        }
        let e = Target::Goal
            .decode("json", br#"{"pose": {"position": 3}}"#)
            .unwrap_err();
        assert!(e.contains("`pose.position` must be an object"), "{e}");
        let e = Target::Goal
            .decode("json", br#"{"pose": {"position": {"x": "far"}}}"#)
            .unwrap_err();
        assert!(e.contains("not a geometry_msgs/msg/PoseStamped"), "{e}");
        let e = Target::Goal
            .decode("json", br#"{"pose": {"position": {"w": 1}}}"#)
            .unwrap_err();
        assert!(e.contains("pose.position.w"), "{e}");
    }

    #[test]
    fn cdr_round_trips_and_garbage_is_refused() {
        let mut g = PoseStamped::default();
        g.pose.position.x = 2.0;
        g.header.frame_id = "world".into();
        let bytes = to_cdr_bytes(&g).unwrap();
        assert_eq!(Target::Goal.decode("cdr", &bytes), Ok(Incoming::Goal(g)));
        assert!(Target::Goal
            .decode("cdr", &bytes[..bytes.len() - 5])
            .is_err());
        assert!(Target::Goal.decode("cdr", b"").is_err());
        assert!(Target::Faults
            .decode("cdr", &[0, 1, 0, 0, 0xff, 0xff, 0xff, 0xff])
            .is_err());
        assert!(Target::Goal.decode("yaml", &bytes).is_err());
    }
}
