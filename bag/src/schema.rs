//! What rosbag2 stores beside the bytes: the type hash (`RIHS01_…`) of a
//! message type and the offered QoS profiles, in rosbag2's YAML.

use std::time::Duration;

use multirotor_msgs::{type_info, TypeInfo};
use ros2_client::{
    qos::{Durability, History, Liveliness, Reliability},
    QosProfile,
};
use sha2::{Digest, Sha256};

use crate::BagError;

// ---------------------------------------------------------------- type hash

/// `type_description_interfaces/msg/FieldType` ids.
mod field_type {
    pub const NESTED_TYPE: u8 = 1;
    pub const INT8: u8 = 2;
    pub const UINT8: u8 = 3;
    pub const INT16: u8 = 4;
    pub const UINT16: u8 = 5;
    pub const INT32: u8 = 6;
    pub const UINT32: u8 = 7;
    pub const INT64: u8 = 8;
    pub const UINT64: u8 = 9;
    pub const FLOAT: u8 = 10;
    pub const DOUBLE: u8 = 11;
    pub const CHAR: u8 = 13;
    pub const WCHAR: u8 = 14;
    pub const BOOLEAN: u8 = 15;
    pub const BYTE: u8 = 16;
    pub const STRING: u8 = 17;
    pub const WSTRING: u8 = 18;
    pub const BOUNDED_STRING: u8 = 21;
    pub const BOUNDED_WSTRING: u8 = 22;
    pub const ARRAY: u8 = 48;
    pub const BOUNDED_SEQUENCE: u8 = 96;
    pub const UNBOUNDED_SEQUENCE: u8 = 144;
}

/// One field of a type description.
#[derive(Debug, Clone, PartialEq, Eq)]
struct FieldDesc {
    name: String,
    type_id: u8,
    capacity: u64,
    string_capacity: u64,
    nested_type_name: String,
}

fn parse_u64(s: &str, what: &str) -> Result<u64, BagError> {
    s.parse()
        .map_err(|_| BagError::Schema(format!("bad {what} `{s}`")))
}

/// `pkg/Name` → `pkg/msg/Name`.
fn canonical(nested: &str) -> String {
    match nested.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, name] => format!("{pkg}/msg/{name}"),
        _ => nested.to_string(),
    }
}

fn field_desc(name: &str, ros_type: &str) -> Result<FieldDesc, BagError> {
    use field_type::*;
    // array suffix
    let (base, offset, capacity) = match ros_type.find('[') {
        Some(i) => {
            let inner = ros_type[i + 1..]
                .strip_suffix(']')
                .ok_or_else(|| BagError::Schema(format!("bad array type `{ros_type}`")))?;
            let base = &ros_type[..i];
            if inner.is_empty() {
                (base, UNBOUNDED_SEQUENCE, 0)
            } else if let Some(n) = inner.strip_prefix("<=") {
                (base, BOUNDED_SEQUENCE, parse_u64(n, "sequence bound")?)
            } else {
                (base, ARRAY, parse_u64(inner, "array size")?)
            }
        }
        None => (ros_type, 0, 0),
    };
    let (base, string_capacity) = match base.split_once("<=") {
        Some((b, n)) => (b, Some(parse_u64(n, "string bound")?)),
        None => (base, None),
    };
    let mut nested = String::new();
    let id = match (base, string_capacity) {
        ("string", Some(_)) => BOUNDED_STRING,
        ("wstring", Some(_)) => BOUNDED_WSTRING,
        ("string", None) => STRING,
        ("wstring", None) => WSTRING,
        ("bool", _) => BOOLEAN,
        ("byte", _) => BYTE,
        ("char", _) => CHAR,
        ("wchar", _) => WCHAR,
        ("float32", _) => FLOAT,
        ("float64", _) => DOUBLE,
        ("int8", _) => INT8,
        ("uint8", _) => UINT8,
        ("int16", _) => INT16,
        ("uint16", _) => UINT16,
        ("int32", _) => INT32,
        ("uint32", _) => UINT32,
        ("int64", _) => INT64,
        ("uint64", _) => UINT64,
        (b, None) if b.contains('/') => {
            nested = canonical(b);
            NESTED_TYPE
        }
        (b, _) => return Err(BagError::Schema(format!("unknown field type `{b}`"))),
    };
    Ok(FieldDesc {
        name: name.to_string(),
        type_id: id + offset,
        capacity,
        string_capacity: string_capacity.unwrap_or(0),
        nested_type_name: nested,
    })
}

fn fields_of(info: &TypeInfo) -> Result<Vec<FieldDesc>, BagError> {
    if info.fields.is_empty() {
        // rosidl gives an empty message one placeholder member
        return Ok(vec![FieldDesc {
            name: "structure_needs_at_least_one_member".into(),
            type_id: field_type::UINT8,
            capacity: 0,
            string_capacity: 0,
            nested_type_name: String::new(),
        }]);
    }
    info.fields
        .iter()
        .map(|f| field_desc(f.name, f.ros_type))
        .collect()
}

fn json_str(s: &str) -> String {
    // ASCII identifiers only in practice; escape what JSON needs anyway.
    let mut out = String::from("\"");
    for c in s.chars() {
        match c {
            '"' => out.push_str("\\\""),
            '\\' => out.push_str("\\\\"),
            c if (c as u32) < 0x20 || (c as u32) > 0x7e => {
                out.push_str(&format!("\\u{:04x}", c as u32))
            }
            c => out.push(c),
        }
    }
    out.push('"');
    out
}

fn json_type(type_name: &str, fields: &[FieldDesc]) -> String {
    let fields: Vec<String> = fields
        .iter()
        .map(|f| {
            format!(
                "{{\"name\": {}, \"type\": {{\"type_id\": {}, \"capacity\": {}, \"string_capacity\": {}, \"nested_type_name\": {}}}}}",
                json_str(&f.name),
                f.type_id,
                f.capacity,
                f.string_capacity,
                json_str(&f.nested_type_name)
            )
        })
        .collect();
    format!(
        "{{\"type_name\": {}, \"fields\": [{}]}}",
        json_str(type_name),
        fields.join(", ")
    )
}

/// The JSON that rosidl hashes for `type_name` (`pkg/msg/Name`): the type
/// description and every type it references (sorted by name), without
/// default values, as `json.dumps(separators=(', ', ': '))` writes it.
pub fn hashable_type_description(type_name: &str) -> Result<String, BagError> {
    let info = type_info(type_name).ok_or_else(|| BagError::UnknownType(type_name.into()))?;
    let own = fields_of(info)?;
    let mut referenced = std::collections::BTreeMap::new();
    let mut todo: Vec<String> = own
        .iter()
        .filter(|f| !f.nested_type_name.is_empty())
        .map(|f| f.nested_type_name.clone())
        .collect();
    while let Some(name) = todo.pop() {
        if referenced.contains_key(&name) {
            continue;
        }
        let i = type_info(&name).ok_or_else(|| BagError::UnknownType(name.clone()))?;
        let fields = fields_of(i)?;
        todo.extend(
            fields
                .iter()
                .filter(|f| !f.nested_type_name.is_empty())
                .map(|f| f.nested_type_name.clone()),
        );
        referenced.insert(name, fields);
    }
    let refs: Vec<String> = referenced.iter().map(|(n, f)| json_type(n, f)).collect();
    Ok(format!(
        "{{\"type_description\": {}, \"referenced_type_descriptions\": [{}]}}",
        json_type(info.type_name, &own),
        refs.join(", ")
    ))
}

/// The type hash `RIHS01_<sha256 hex>` of a message type, as rosidl
/// computes it (REP 2011) and rosbag2 stores it in `topic_type_hash`.
pub fn type_hash(type_name: &str) -> Result<String, BagError> {
    let json = hashable_type_description(type_name)?;
    let digest = Sha256::digest(json.as_bytes());
    let hex: String = digest.iter().map(|b| format!("{b:02x}")).collect();
    Ok(format!("RIHS01_{hex}"))
}

// ---------------------------------------------------------------- QoS

/// `RMW_DURATION_INFINITE` as rosbag2 writes it.
const INFINITE_SEC: u64 = 9_223_372_036;
const INFINITE_NSEC: u64 = 854_775_807;

fn yaml_duration(out: &mut String, key: &str, d: Option<Duration>) {
    let (sec, nsec) = match d {
        Some(d) => (d.as_secs(), u64::from(d.subsec_nanos())),
        None => (INFINITE_SEC, INFINITE_NSEC),
    };
    out.push_str(&format!("  {key}:\n    sec: {sec}\n    nsec: {nsec}\n"));
}

/// One offered QoS profile as rosbag2 stores it. `history` is `None` when
/// it is not known (discovery does not carry it: rosbag2 then writes
/// `history: unknown`, `depth: 0`); an unset duration is infinite.
#[derive(Debug, Clone, PartialEq)]
pub struct OfferedQos {
    pub history: Option<History>,
    pub reliable: bool,
    pub transient_local: bool,
    pub deadline: Option<Duration>,
    pub lifespan: Option<Duration>,
    pub manual_by_topic: bool,
    pub liveliness_lease: Option<Duration>,
}

impl From<&QosProfile> for OfferedQos {
    fn from(p: &QosProfile) -> Self {
        OfferedQos {
            history: Some(p.history),
            reliable: matches!(p.reliability, Reliability::Reliable { .. }),
            transient_local: p.durability == Durability::TransientLocal,
            deadline: p.deadline,
            lifespan: p.lifespan,
            manual_by_topic: p.liveliness == Liveliness::ManualByTopic,
            liveliness_lease: p.liveliness_lease,
        }
    }
}

impl From<QosProfile> for OfferedQos {
    fn from(p: QosProfile) -> Self {
        OfferedQos::from(&p)
    }
}

fn finite(d: rustdds::Duration) -> Option<Duration> {
    (d != rustdds::Duration::INFINITE && d.to_nanoseconds() > 0).then(|| d.to_std())
}

impl OfferedQos {
    /// What a discovered DDS writer offers (history unknown, as in rosbag2).
    pub fn from_discovered(w: &rustdds::discovery::DiscoveredWriterData) -> Self {
        use rustdds::policy;
        let p = &w.publication_topic_data;
        let (manual_by_topic, lease) = match p.liveliness {
            Some(policy::Liveliness::Automatic { lease_duration }) => {
                (false, finite(lease_duration))
            }
            Some(policy::Liveliness::ManualByParticipant { lease_duration }) => {
                (false, finite(lease_duration))
            }
            Some(policy::Liveliness::ManualByTopic { lease_duration }) => {
                (true, finite(lease_duration))
            }
            None => (false, None),
        };
        OfferedQos {
            history: None,
            reliable: matches!(p.reliability, Some(policy::Reliability::Reliable { .. })),
            transient_local: matches!(
                p.durability,
                Some(policy::Durability::TransientLocal)
                    | Some(policy::Durability::Transient)
                    | Some(policy::Durability::Persistent)
            ),
            deadline: p.deadline.and_then(|d| finite(d.0)),
            lifespan: p.lifespan.and_then(|l| finite(l.duration)),
            manual_by_topic,
            liveliness_lease: lease,
        }
    }
}

/// The offered QoS profiles in rosbag2's YAML (metadata version 9, as
/// `rosbag2_storage::serialize_rclcpp_qos_vector` writes them): a sequence
/// of maps with history, depth, reliability, durability, deadline, lifespan,
/// liveliness, liveliness_lease_duration, avoid_ros_namespace_conventions.
/// An unset duration is written as `RMW_DURATION_INFINITE`.
pub fn qos_profiles_yaml(profiles: &[OfferedQos]) -> String {
    if profiles.is_empty() {
        return "[]".into();
    }
    let mut out = String::new();
    for (i, p) in profiles.iter().enumerate() {
        if i > 0 {
            out.push('\n');
        }
        let (history, depth) = match p.history {
            Some(History::KeepLast { depth }) => ("keep_last", depth),
            Some(History::KeepAll) => ("keep_all", 0),
            None => ("unknown", 0),
        };
        out.push_str(&format!("- history: {history}\n  depth: {depth}\n"));
        let reliability = if p.reliable {
            "reliable"
        } else {
            "best_effort"
        };
        let durability = if p.transient_local {
            "transient_local"
        } else {
            "volatile"
        };
        out.push_str(&format!(
            "  reliability: {reliability}\n  durability: {durability}\n"
        ));
        yaml_duration(&mut out, "deadline", p.deadline);
        yaml_duration(&mut out, "lifespan", p.lifespan);
        let liveliness = if p.manual_by_topic {
            "manual_by_topic"
        } else {
            "automatic"
        };
        out.push_str(&format!("  liveliness: {liveliness}\n"));
        yaml_duration(&mut out, "liveliness_lease_duration", p.liveliness_lease);
        out.push_str("  avoid_ros_namespace_conventions: false");
    }
    out
}

/// Parse rosbag2's `offered_qos_profiles` YAML (version 9 strings, or the
/// integers of older versions). Unknown or missing entries keep the
/// defaults of [`multirotor_ros::qos::default`].
pub fn parse_qos_profiles(yaml: &str) -> Result<Vec<QosProfile>, BagError> {
    use yaml_rust2::{Yaml, YamlLoader};
    if yaml.trim().is_empty() {
        return Ok(Vec::new());
    }
    let docs = YamlLoader::load_from_str(yaml)
        .map_err(|e| BagError::Schema(format!("offered_qos_profiles is not YAML: {e}")))?;
    let Some(Yaml::Array(items)) = docs.into_iter().next() else {
        return Ok(Vec::new());
    };
    let word = |y: &Yaml| -> Option<String> {
        match y {
            Yaml::String(s) => Some(s.clone()),
            Yaml::Integer(i) => Some(i.to_string()),
            _ => None,
        }
    };
    let duration = |y: &Yaml| -> Option<Duration> {
        let sec = y["sec"].as_i64()?;
        let nsec = y["nsec"].as_i64()?;
        if sec == INFINITE_SEC as i64 && nsec == INFINITE_NSEC as i64 || sec < 0 || nsec < 0 {
            return None;
        }
        if sec == 0 && nsec == 0 {
            return None;
        }
        Some(Duration::new(sec as u64, nsec as u32))
    };
    let mut out = Vec::new();
    for item in &items {
        let mut p = multirotor_ros::qos::default();
        let depth = item["depth"].as_i64().unwrap_or(10).max(0) as usize;
        match word(&item["history"]).as_deref() {
            Some("keep_all") | Some("2") => p.history = History::KeepAll,
            _ => {
                p.history = History::KeepLast {
                    depth: if depth == 0 { 10 } else { depth },
                }
            }
        }
        if let Some("best_effort") | Some("2") = word(&item["reliability"]).as_deref() {
            p.reliability = Reliability::BestEffort;
        }
        if let Some("transient_local") | Some("1") = word(&item["durability"]).as_deref() {
            p.durability = Durability::TransientLocal;
        }
        p.deadline = duration(&item["deadline"]);
        p.lifespan = duration(&item["lifespan"]);
        p.liveliness_lease = duration(&item["liveliness_lease_duration"]);
        if let Some("manual_by_topic") | Some("3") = word(&item["liveliness"]).as_deref() {
            p.liveliness = Liveliness::ManualByTopic;
        }
        out.push(p);
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_msgs::{msg, RosMessage};

    #[test]
    fn field_types() {
        let f = field_desc("a", "uint8[]").unwrap();
        assert_eq!(f.type_id, 3 + 144);
        let f = field_desc("a", "float64[36]").unwrap();
        assert_eq!((f.type_id, f.capacity), (11 + 48, 36));
        let f = field_desc("a", "geometry_msgs/Point[<=3]").unwrap();
        assert_eq!((f.type_id, f.capacity), (1 + 96, 3));
        assert_eq!(f.nested_type_name, "geometry_msgs/msg/Point");
        let f = field_desc("s", "string<=8").unwrap();
        assert_eq!((f.type_id, f.string_capacity), (21, 8));
        assert!(field_desc("x", "float128").is_err());
    }

    #[test]
    fn fault_set_hash_matches_rosidl() {
        // The reference hash from install/share/multirotor_msgs/msg/FaultSet.json
        // (rosidl_generator_type_description); the Python test checks them all.
        assert_eq!(
            type_hash(msg::FaultSet::TYPE_NAME).unwrap(),
            "RIHS01_7ffdd1365d479321decac23c9e8e2dceb249dd787b24d8233ff6214d215f41b6"
        );
    }

    #[test]
    fn every_type_hashes() {
        for t in multirotor_msgs::ALL_TYPES {
            let h = type_hash(t.type_name).unwrap();
            assert!(h.starts_with("RIHS01_") && h.len() == 7 + 64, "{h}");
        }
    }

    #[test]
    fn qos_yaml_round_trip() {
        let profiles = vec![
            OfferedQos::from(multirotor_ros::qos::default()),
            OfferedQos::from(multirotor_ros::qos::latched()),
        ];
        let y = qos_profiles_yaml(&profiles);
        assert!(y.starts_with("- history: keep_last\n  depth: 10\n  reliability: reliable\n  durability: volatile\n  deadline:\n    sec: 9223372036\n    nsec: 854775807\n"));
        assert!(y.contains("durability: transient_local"));
        let back = parse_qos_profiles(&y).unwrap();
        assert_eq!(back.len(), 2);
        assert_eq!(back[0].durability, Durability::Volatile);
        assert_eq!(back[1].durability, Durability::TransientLocal);
        assert_eq!(back[1].history, History::KeepLast { depth: 1 });
        assert!(matches!(back[0].reliability, Reliability::Reliable { .. }));
        let unknown = OfferedQos {
            history: None,
            ..profiles[0].clone()
        };
        assert!(qos_profiles_yaml(&[unknown]).starts_with("- history: unknown\n  depth: 0\n"));
        // older integer form
        let old = "- history: 3\n  depth: 0\n  reliability: 2\n  durability: 2\n";
        let p = parse_qos_profiles(old).unwrap();
        assert_eq!(p[0].reliability, Reliability::BestEffort);
        assert_eq!(p[0].durability, Durability::Volatile);
    }
}
