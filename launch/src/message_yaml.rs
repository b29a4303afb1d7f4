//! Messages from YAML and to YAML, as `ros2 topic pub` and `ros2 topic echo`
//! write and read them, for any type of `multirotor_msgs` (ours and the
//! standard ones it carries), driven by each type's field list
//! ([`multirotor_msgs::FieldInfo`]).
//!
//! The YAML is a mapping from field names to values (rosidl_runtime_py's
//! `set_message_fields`, which `tests/topic_pub.py` also follows): fields
//! left out keep their defaults; an empty text or `{}` is the default
//! message; nested messages are mappings, arrays are lists; an integer goes
//! into a float field, a float into an integer field does not; integers are
//! range-checked; `.nan`, `.inf` and `-.inf` are floats; a
//! `builtin_interfaces/Time` field takes `now` and a `std_msgs/Header` field
//! `auto` (stamp now, empty frame). Every error names the field's path.
//!
//! Values are built as a [`serde_value::Value`] tree (which, unlike JSON,
//! holds NaN) and deserialized into the message type.

use std::collections::BTreeMap;

use multirotor_msgs::{type_info, visit_type, RosMessage, TypeVisitor};
use serde_value::Value;
use yaml_rust2::{Yaml, YamlLoader};

/// A YAML text that does not make a message of the type.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{0}")]
pub struct YamlError(pub String);

type Result<T> = std::result::Result<T, YamlError>;

fn err<T>(msg: String) -> Result<T> {
    Err(YamlError(msg))
}

struct DefaultValue;

impl TypeVisitor for DefaultValue {
    type Output = Result<Value>;
    fn visit<M: RosMessage>(self) -> Result<Value> {
        serde_value::to_value(M::default()).map_err(|e| YamlError(e.to_string()))
    }
}

/// The default message of `type_name` as a value tree.
fn default_value(type_name: &str) -> Result<Value> {
    visit_type(type_name, DefaultValue)
        .unwrap_or_else(|| err(format!("unknown message type {type_name}")))
}

/// `M` from the YAML text (the default message for an empty text).
pub fn message<M: RosMessage>(yaml: &str) -> Result<M> {
    let value = message_value(M::TYPE_NAME, yaml)?;
    value
        .deserialize_into::<M>()
        .map_err(|e| YamlError(format!("{}: {e}", M::TYPE_NAME)))
}

/// The value tree of a `type_name` message given by the YAML text.
pub fn message_value(type_name: &str, yaml: &str) -> Result<Value> {
    let docs = YamlLoader::load_from_str(yaml)
        .map_err(|e| YamlError(format!("the YAML does not parse: {e}")))?;
    let given = match docs.into_iter().next() {
        None | Some(Yaml::Null) => return default_value(type_name),
        Some(y) => y,
    };
    build(type_name, &given, "")
}

/// The message `type_name` with the fields of `given` (a mapping) set.
fn build(type_name: &str, given: &Yaml, path: &str) -> Result<Value> {
    let info = type_info(type_name)
        .ok_or_else(|| YamlError(format!("unknown message type {type_name}")))?;
    let mut value = match default_value(type_name)? {
        Value::Map(m) => m,
        other => return err(format!("{type_name}: not a message ({other:?})")),
    };
    let fields = match given {
        Yaml::Hash(h) => h,
        Yaml::Null => return Ok(Value::Map(value)),
        other => {
            return err(format!(
                "{}: a mapping of fields expected for {type_name}, got {}",
                at(path),
                show(other)
            ))
        }
    };
    for (key, v) in fields {
        let Yaml::String(name) = key else {
            return err(format!(
                "{}: field names are strings, got {}",
                at(path),
                show(key)
            ));
        };
        let Some(field) = info.fields.iter().find(|f| f.name == name.as_str()) else {
            let known: Vec<&str> = info.fields.iter().map(|f| f.name).collect();
            return err(format!(
                "{type_name} has no field `{name}`{} (it has: {})",
                if path.is_empty() {
                    String::new()
                } else {
                    format!(" (at {path})")
                },
                known.join(", ")
            ));
        };
        let sub = join(path, name);
        value.insert(
            Value::String(name.clone()),
            field_value(field.ros_type, v, &sub)?,
        );
    }
    Ok(Value::Map(value))
}

fn join(path: &str, name: &str) -> String {
    if path.is_empty() {
        name.to_string()
    } else {
        format!("{path}.{name}")
    }
}

fn at(path: &str) -> &str {
    if path.is_empty() {
        "the message"
    } else {
        path
    }
}

fn show(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) | Yaml::String(s) => format!("{s:?}"),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Array(_) => "a list".into(),
        Yaml::Hash(_) => "a mapping".into(),
        Yaml::Null => "null".into(),
        _ => "an unsupported YAML value".into(),
    }
}

/// `T[N]` → (T, Some(N), fixed), `T[]` → (T, None, _), `T[<=N]` → bounded.
fn array_of(ros_type: &str) -> Option<(&str, Option<usize>, bool)> {
    let open = ros_type.rfind('[')?;
    let inner = ros_type.get(open + 1..ros_type.len().checked_sub(1)?)?;
    let elem = &ros_type[..open];
    if inner.is_empty() {
        Some((elem, None, false))
    } else if let Some(n) = inner.strip_prefix("<=") {
        Some((elem, n.parse().ok(), false))
    } else {
        Some((elem, inner.parse().ok(), true))
    }
}

fn now() -> (i64, u64) {
    let d = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .unwrap_or_default();
    (d.as_secs() as i64, u64::from(d.subsec_nanos()))
}

fn time_now() -> Value {
    let (sec, nanosec) = now();
    let mut m = BTreeMap::new();
    m.insert(Value::String("sec".into()), Value::I64(sec));
    m.insert(Value::String("nanosec".into()), Value::U64(nanosec));
    Value::Map(m)
}

/// One field's value of type `ros_type` from `y`.
fn field_value(ros_type: &str, y: &Yaml, path: &str) -> Result<Value> {
    if let Some((elem, n, fixed)) = array_of(ros_type) {
        let items = match y {
            Yaml::Array(a) => a,
            other => {
                return err(format!(
                    "{path}: a list expected ({ros_type}), got {}",
                    show(other)
                ))
            }
        };
        match n {
            Some(n) if fixed && items.len() != n => {
                return err(format!(
                    "{path}: {n} elements expected ({ros_type}), got {}",
                    items.len()
                ))
            }
            Some(n) if !fixed && items.len() > n => {
                return err(format!(
                    "{path}: at most {n} elements ({ros_type}), got {}",
                    items.len()
                ))
            }
            _ => {}
        }
        let values = items
            .iter()
            .enumerate()
            .map(|(i, item)| field_value(elem, item, &format!("{path}[{i}]")))
            .collect::<Result<Vec<_>>>()?;
        return Ok(Value::Seq(values));
    }
    if ros_type == "builtin_interfaces/Time" && matches!(y, Yaml::String(s) if s == "now") {
        return Ok(time_now());
    }
    if ros_type == "std_msgs/Header" && matches!(y, Yaml::String(s) if s == "auto") {
        let mut m = BTreeMap::new();
        m.insert(Value::String("stamp".into()), time_now());
        m.insert(
            Value::String("frame_id".into()),
            Value::String(String::new()),
        );
        return Ok(Value::Map(m));
    }
    if ros_type.contains('/') {
        return build(ros_type, y, path);
    }
    primitive(ros_type, y, path)
}

fn float_of(y: &Yaml) -> Option<f64> {
    let text = match y {
        Yaml::Integer(i) => return Some(*i as f64),
        Yaml::Real(s) | Yaml::String(s) => s.trim(),
        _ => return None,
    };
    match text.to_ascii_lowercase().as_str() {
        ".nan" | "nan" => Some(f64::NAN),
        ".inf" | "+.inf" | "inf" | "+inf" => Some(f64::INFINITY),
        "-.inf" | "-inf" => Some(f64::NEG_INFINITY),
        t => t.parse().ok(),
    }
}

fn int_of(y: &Yaml) -> Option<i128> {
    match y {
        Yaml::Integer(i) => Some(i128::from(*i)),
        Yaml::String(s) => s.trim().parse().ok(),
        _ => None,
    }
}

fn primitive(ros_type: &str, y: &Yaml, path: &str) -> Result<Value> {
    let bounds: Option<(i128, i128)> = match ros_type {
        "int8" => Some((i8::MIN.into(), i8::MAX.into())),
        "uint8" | "byte" | "char" => Some((0, u8::MAX.into())),
        "int16" => Some((i16::MIN.into(), i16::MAX.into())),
        "uint16" => Some((0, u16::MAX.into())),
        "int32" => Some((i32::MIN.into(), i32::MAX.into())),
        "uint32" => Some((0, u32::MAX.into())),
        "int64" => Some((i64::MIN.into(), i64::MAX.into())),
        "uint64" => Some((0, u64::MAX.into())),
        _ => None,
    };
    if let Some((lo, hi)) = bounds {
        let Some(i) = int_of(y) else {
            return err(format!(
                "{path}: an integer expected ({ros_type}), got {}",
                show(y)
            ));
        };
        if i < lo || i > hi {
            return err(format!(
                "{path}: {i} is out of range for {ros_type} ({lo} to {hi})"
            ));
        }
        return Ok(if lo < 0 {
            Value::I64(i as i64)
        } else {
            Value::U64(i as u64)
        });
    }
    match ros_type {
        "float32" | "float64" => float_of(y).map(Value::F64).ok_or_else(|| {
            YamlError(format!(
                "{path}: a number expected ({ros_type}), got {}",
                show(y)
            ))
        }),
        "bool" => match y {
            Yaml::Boolean(b) => Ok(Value::Bool(*b)),
            other => err(format!(
                "{path}: true or false expected, got {}",
                show(other)
            )),
        },
        t if t == "string" || t.starts_with("string<=") => {
            let s = match y {
                Yaml::String(s) | Yaml::Real(s) => s.clone(),
                Yaml::Integer(i) => i.to_string(),
                Yaml::Boolean(b) => b.to_string(),
                other => return err(format!("{path}: a string expected, got {}", show(other))),
            };
            if let Some(n) = t
                .strip_prefix("string<=")
                .and_then(|n| n.parse::<usize>().ok())
            {
                if s.len() > n {
                    return err(format!("{path}: at most {n} bytes ({t}), got {}", s.len()));
                }
            }
            Ok(Value::String(s))
        }
        other => err(format!("{path}: the field type {other} is not supported")),
    }
}

/// The message as YAML, the way `ros2 topic echo` prints it (fields in
/// declaration order, nested messages indented, lists as `- ` items; NaN
/// and infinities as `.nan`, `.inf`, `-.inf`).
pub fn to_yaml<M: RosMessage>(msg: &M) -> Result<String> {
    let value = serde_value::to_value(msg).map_err(|e| YamlError(e.to_string()))?;
    let mut out = String::new();
    write_message(M::TYPE_NAME, &value, 0, &mut out)?;
    Ok(out)
}

fn write_message(type_name: &str, v: &Value, indent: usize, out: &mut String) -> Result<()> {
    let info = type_info(type_name)
        .ok_or_else(|| YamlError(format!("unknown message type {type_name}")))?;
    let Value::Map(map) = v else {
        return err(format!("{type_name}: not a message"));
    };
    let pad = " ".repeat(indent);
    for f in info.fields {
        let Some(fv) = map.get(&Value::String(f.name.to_string())) else {
            continue;
        };
        write_field(f.name, f.ros_type, fv, &pad, indent, out)?;
    }
    Ok(())
}

fn write_field(
    name: &str,
    ros_type: &str,
    v: &Value,
    pad: &str,
    indent: usize,
    out: &mut String,
) -> Result<()> {
    if let Some((elem, _, _)) = array_of(ros_type) {
        let Value::Seq(items) = v else {
            return err(format!("{name}: not a list"));
        };
        if items.is_empty() {
            out.push_str(&format!("{pad}{name}: []\n"));
            return Ok(());
        }
        out.push_str(&format!("{pad}{name}:\n"));
        for item in items {
            if elem.contains('/') {
                let mut inner = String::new();
                write_message(elem, item, indent + 2, &mut inner)?;
                // the first line of the item after "- "
                let inner = inner.trim_start_matches(' ');
                out.push_str(&format!("{pad}- {inner}"));
            } else {
                out.push_str(&format!("{pad}- {}\n", scalar(item)));
            }
        }
        return Ok(());
    }
    if ros_type.contains('/') {
        out.push_str(&format!("{pad}{name}:\n"));
        return write_message(ros_type, v, indent + 2, out);
    }
    out.push_str(&format!("{pad}{name}: {}\n", scalar(v)));
    Ok(())
}

fn float_text(x: f64) -> String {
    if x.is_nan() {
        ".nan".into()
    } else if x == f64::INFINITY {
        ".inf".into()
    } else if x == f64::NEG_INFINITY {
        "-.inf".into()
    } else if x == x.trunc() && x.abs() < 1e15 {
        format!("{x:.1}")
    } else {
        format!("{x}")
    }
}

fn scalar(v: &Value) -> String {
    match v {
        Value::Bool(b) => b.to_string(),
        Value::U8(x) => x.to_string(),
        Value::U16(x) => x.to_string(),
        Value::U32(x) => x.to_string(),
        Value::U64(x) => x.to_string(),
        Value::I8(x) => x.to_string(),
        Value::I16(x) => x.to_string(),
        Value::I32(x) => x.to_string(),
        Value::I64(x) => x.to_string(),
        Value::F32(x) => float_text(f64::from(*x)),
        Value::F64(x) => float_text(*x),
        Value::Char(c) => c.to_string(),
        Value::String(s) => {
            let plain = !s.is_empty()
                && s.chars()
                    .all(|c| c.is_alphanumeric() || "_-./ ".contains(c))
                && !s.starts_with(' ')
                && !s.ends_with(' ')
                && float_of(&Yaml::String(s.clone())).is_none()
                && !["true", "false", "null", "yes", "no", "~"].contains(&s.as_str());
            if plain {
                s.clone()
            } else {
                format!("'{}'", s.replace('\'', "''"))
            }
        }
        other => format!("{other:?}"),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_msgs::{
        geometry_msgs::{PoseStamped, Vector3Stamped},
        msg::{FaultSet, FlightState, MotorSpeeds},
        visualization_msgs::MarkerArray,
    };

    #[test]
    fn fields_left_out_keep_their_defaults_and_numbers_convert() {
        let m: FaultSet =
            message("{failed_motors: [1, 3], degraded_motors: [2], effectiveness: [0.6]}")
                .expect("a fault set");
        assert_eq!(m.failed_motors, vec![1, 3]);
        assert_eq!(m.degraded_motors, vec![2]);
        assert_eq!(m.effectiveness, vec![0.6]);
        assert!(m.stuck_motors.is_empty());
        // an integer into a float64 field; a string YAML 1.1 does not read as a number
        let f: FlightState = message("{theta: 1, phi: '1e-3'}").expect("a flight state");
        assert_eq!((f.theta, f.phi, f.c), (1.0, 1e-3, 0.0));
        assert_eq!(
            message::<FlightState>("").expect("default"),
            FlightState::default()
        );
        assert_eq!(
            message::<FlightState>("{}").expect("default"),
            FlightState::default()
        );
    }

    #[test]
    fn nested_messages_now_auto_and_non_finite_floats() {
        let p: PoseStamped =
            message("{header: {frame_id: map, stamp: now}, pose: {position: {x: 3, z: -2.5}}}")
                .expect("a pose");
        assert_eq!(p.header.frame_id, "map");
        assert!(p.header.stamp.sec > 1_700_000_000, "{:?}", p.header.stamp);
        assert_eq!(
            (p.pose.position.x, p.pose.position.y, p.pose.position.z),
            (3.0, 0.0, -2.5)
        );
        assert_eq!(p.pose.orientation.w, 1.0, "the .msg default of w is kept");
        let w: Vector3Stamped =
            message("{header: auto, vector: {x: .nan, y: -.inf}}").expect("wind");
        assert!(w.vector.x.is_nan() && w.vector.y == f64::NEG_INFINITY);
        assert!(w.header.stamp.sec > 1_700_000_000);
    }

    #[test]
    fn errors_name_the_field() {
        let e = message::<FaultSet>("{failed_motor: [1]}").expect_err("no such field");
        assert!(
            e.0.contains("no field `failed_motor`") && e.0.contains("failed_motors"),
            "{e}"
        );
        let e = message::<FaultSet>("{failed_motors: [300]}").expect_err("out of range");
        assert!(
            e.0.contains("failed_motors[0]: 300 is out of range for uint8"),
            "{e}"
        );
        let e = message::<FaultSet>("{failed_motors: [1.5]}").expect_err("a float");
        assert!(e.0.contains("an integer expected"), "{e}");
        let e = message::<PoseStamped>("{pose: {position: {q: 1}}}").expect_err("nested");
        assert!(e.0.contains("at pose.position"), "{e}");
        let e = message::<MotorSpeeds>("{rpm: 5}").expect_err("not a list");
        assert!(e.0.contains("rpm: a list expected"), "{e}");
        let e = message::<FlightState>("{theta: [").expect_err("bad YAML");
        assert!(e.0.contains("does not parse"), "{e}");
    }

    #[test]
    fn yaml_out_reads_back_in() {
        let m = FaultSet {
            failed_motors: vec![1, 2],
            degraded_motors: vec![3],
            effectiveness: vec![0.25],
            ..Default::default()
        };
        let text = to_yaml(&m).expect("yaml");
        assert!(text.contains("failed_motors:\n- 1\n- 2\n"), "{text}");
        assert!(text.contains("stuck_motors: []\n"), "{text}");
        assert_eq!(message::<FaultSet>(&text).expect("read back"), m);
        let w: Vector3Stamped =
            message("{header: {frame_id: 'a b'}, vector: {x: .nan, z: 2}}").expect("wind");
        let text = to_yaml(&w).expect("yaml");
        assert!(
            text.contains("  x: .nan\n") && text.contains("  frame_id: a b\n"),
            "{text}"
        );
        let back: Vector3Stamped = message(&text).expect("read back");
        assert!(back.vector.x.is_nan() && back.vector.z == 2.0 && back.header.frame_id == "a b");
        // lists of messages
        let a = MarkerArray {
            markers: vec![Default::default(), Default::default()],
        };
        let back: MarkerArray = message(&to_yaml(&a).expect("yaml")).expect("read back");
        assert_eq!(back, a);
    }
}
