//! Rust types of the ROS 2 interface package `multirotor_msgs` and of the
//! standard messages it and the nodes use.
//!
//! The types are generated at build time from the `.msg` files, which are
//! the single source of truth: ours in `msgs/msg/*.msg` (module [`msg`]) and
//! the standard ones, vendored verbatim, in `msgs/deps/<pkg>/msg/*.msg`
//! (modules [`std_msgs`], [`geometry_msgs`], [`builtin_interfaces`], ...).
//!
//! Every type derives `serde` `Serialize`/`Deserialize` (field order = wire
//! order, as CDR needs), `Debug`, `Clone`, `PartialEq` and `Default`
//! (honouring `.msg` default values, e.g. `Quaternion::w = 1`), holds its
//! constants as associated consts (`msg::Allocation::TYPE_I`), and implements
//! [`RosMessage`] (type name, `.msg` text, rosbag2/MCAP schema text, field
//! list).
//!
//! [`to_cdr_bytes`] / [`from_cdr_bytes`] convert to and from the serialized
//! form on the wire and in MCAP files: the 4-byte encapsulation header
//! followed by the CDR body, with the same CDR encoder the DDS layer
//! (RustDDS) uses.
//!
//! ```
//! use multirotor_msgs::{msg::FaultSet, RosMessage, from_cdr_bytes, to_cdr_bytes};
//! let m = FaultSet { failed_motors: vec![1, 3], ..Default::default() };
//! let bytes = to_cdr_bytes(&m).unwrap();
//! assert_eq!(&bytes[..4], &[0, 1, 0, 0]);
//! assert_eq!(from_cdr_bytes::<FaultSet>(&bytes).unwrap(), m);
//! assert_eq!(FaultSet::TYPE_NAME, "multirotor_msgs/msg/FaultSet");
//! ```

mod cdr;
mod ext;
#[doc(hidden)]
pub mod fixed_array;

pub use cdr::{from_cdr_bytes, to_cdr_bytes, CdrError, CDR_LE_HEADER};

include!(concat!(env!("OUT_DIR"), "/generated.rs"));

/// A field of a message, as declared in its `.msg` file.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct FieldInfo {
    /// The field name as in the `.msg` file (a Rust keyword such as `type`
    /// is spelled `type_` in the struct).
    pub name: &'static str,
    /// The type, normalized: nested types carry their package
    /// (`geometry_msgs/Point`), arrays their suffix (`uint8[]`, `float64[3]`).
    pub ros_type: &'static str,
}

/// What every generated message type knows about itself.
pub trait RosMessage:
    serde::Serialize
    + serde::de::DeserializeOwned
    + std::fmt::Debug
    + Clone
    + PartialEq
    + Default
    + Send
    + Sync
    + 'static
{
    /// The ROS package, e.g. `multirotor_msgs`.
    const PACKAGE: &'static str;
    /// The type's own name, e.g. `FaultSet`.
    const NAME: &'static str;
    /// The full ROS 2 type name, e.g. `multirotor_msgs/msg/FaultSet`.
    const TYPE_NAME: &'static str;
    /// The `.msg` text, verbatim.
    const DEFINITION: &'static str;
    /// The complete definition in rosbag2's `ros2msg` encoding; see
    /// [`RosMessage::full_definition`].
    const FULL_DEFINITION: &'static str;
    /// The fields in declaration (= wire) order.
    const FIELDS: &'static [FieldInfo];

    /// The `.msg` text, verbatim.
    fn definition() -> &'static str {
        Self::DEFINITION
    }

    /// The schema text as rosbag2 writes it into MCAP files (encoding
    /// `ros2msg`): the type's own `.msg` text, then for each dependency
    /// (depth first, in sorted order, each once) a line of 80 `=`, a line
    /// `MSG: pkg/Type` and that type's text.
    fn full_definition() -> String {
        Self::FULL_DEFINITION.to_string()
    }
}

/// Name and schema of one message type, see [`ALL_TYPES`] and [`type_info`].
#[derive(Debug, Clone, Copy)]
pub struct TypeInfo {
    /// `pkg/msg/Name`.
    pub type_name: &'static str,
    /// The `.msg` text.
    pub definition: &'static str,
    /// The `ros2msg` schema text (see [`RosMessage::full_definition`]).
    pub full_definition: &'static str,
    /// The fields in declaration order.
    pub fields: &'static [FieldInfo],
}

impl TypeInfo {
    /// The entry for `M`.
    pub const fn of<M: RosMessage>() -> TypeInfo {
        TypeInfo {
            type_name: M::TYPE_NAME,
            definition: M::DEFINITION,
            full_definition: M::FULL_DEFINITION,
            fields: M::FIELDS,
        }
    }
}

/// `pkg/msg/Name` for `pkg/msg/Name` or `pkg/Name`.
fn canonical_type_name(type_name: &str) -> String {
    match type_name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, name] => format!("{pkg}/msg/{name}"),
        _ => type_name.to_string(),
    }
}

/// Look a type up by name: `pkg/msg/Name` or `pkg/Name`.
pub fn type_info(type_name: &str) -> Option<&'static TypeInfo> {
    let canonical = canonical_type_name(type_name);
    ALL_TYPES.iter().find(|t| t.type_name == canonical)
}

/// Code generic over the message type, called with a type chosen at run
/// time by [`visit_type`] (e.g. a command line's `pkg/msg/Name`).
pub trait TypeVisitor {
    /// What [`TypeVisitor::visit`] returns.
    type Output;
    /// Run with the message type `M`.
    fn visit<M: RosMessage>(self) -> Self::Output;
}

/// Call `visitor` with the type named `type_name` (`pkg/msg/Name` or
/// `pkg/Name`); `None` when this crate has no such type.
///
/// ```
/// use multirotor_msgs::{visit_type, RosMessage, TypeVisitor};
/// struct Name;
/// impl TypeVisitor for Name {
///     type Output = &'static str;
///     fn visit<M: RosMessage>(self) -> &'static str { M::NAME }
/// }
/// assert_eq!(visit_type("multirotor_msgs/FaultSet", Name), Some("FaultSet"));
/// assert_eq!(visit_type("multirotor_msgs/msg/Nope", Name), None);
/// ```
pub fn visit_type<V: TypeVisitor>(type_name: &str, visitor: V) -> Option<V::Output> {
    visit_canonical(&canonical_type_name(type_name), visitor)
}
