//! Raw DDS readers and writers: the serialized bytes go to and from the bag
//! untouched (no decode/encode round trip), as rosbag2 does with its
//! generic subscriptions.

use multirotor_msgs::type_info;
use ros2_client::{MessageTypeName, QosProfile};
use rustdds::{
    bytes::Bytes,
    no_key::{self, DataWriter, SimpleDataReader},
    DomainParticipant, QosPolicies, RepresentationIdentifier, TopicKind,
};

use crate::BagError;

/// One serialized message: the 4-byte encapsulation header, then the CDR body.
#[derive(Debug, Clone)]
pub struct RawSample {
    pub bytes: Vec<u8>,
}

/// The adapter that hands RustDDS's payload over as bytes.
pub struct RawAdapter;

/// Its decoder.
#[derive(Clone)]
pub struct RawDecoder;

impl<'de> no_key::Decode<'de, RawSample> for RawDecoder {
    type Error = std::io::Error;
    fn decode_bytes(
        self,
        input: &'de [u8],
        encoding: RepresentationIdentifier,
    ) -> Result<RawSample, Self::Error> {
        let mut bytes = Vec::with_capacity(input.len() + 4);
        bytes.extend_from_slice(&encoding.to_bytes());
        bytes.extend_from_slice(&[0, 0]);
        bytes.extend_from_slice(input);
        Ok(RawSample { bytes })
    }
}

const ENCODINGS: [RepresentationIdentifier; 2] = [
    RepresentationIdentifier::CDR_LE,
    RepresentationIdentifier::CDR_BE,
];

impl no_key::DeserializerAdapter<RawSample> for RawAdapter {
    type Error = std::io::Error;
    type Decoded = RawSample;
    fn supported_encodings() -> &'static [RepresentationIdentifier] {
        &ENCODINGS
    }
    fn transform_decoded(decoded: RawSample) -> RawSample {
        decoded
    }
}

impl no_key::DefaultDecoder<RawSample> for RawAdapter {
    type Decoder = RawDecoder;
    const DECODER: RawDecoder = RawDecoder;
}

impl no_key::SerializerAdapter<RawSample> for RawAdapter {
    type Error = std::io::Error;
    fn output_encoding() -> RepresentationIdentifier {
        RepresentationIdentifier::CDR_LE
    }
    fn to_bytes(value: &RawSample) -> Result<Bytes, Self::Error> {
        match value.bytes.get(..4) {
            Some([0, 1, _, _]) => Ok(Bytes::copy_from_slice(&value.bytes[4..])),
            _ => Err(std::io::Error::new(
                std::io::ErrorKind::InvalidData,
                "not CDR little-endian (the header is not 00 01 ..)",
            )),
        }
    }
}

/// A raw reader.
pub type RawReader = SimpleDataReader<RawSample, RawAdapter>;
/// A raw writer.
pub type RawWriter = DataWriter<RawSample, RawAdapter>;

/// `pkg/msg/Name` → `pkg::msg::dds_::Name_`.
pub fn dds_type_name(type_name: &str) -> Result<String, BagError> {
    match type_name.split('/').collect::<Vec<_>>().as_slice() {
        [pkg, "msg", name] => Ok(MessageTypeName::new(pkg, name).dds_msg_type()),
        _ => Err(BagError::UnknownType(type_name.into())),
    }
}

/// `pkg::msg::dds_::Name_` → `pkg/msg/Name`.
pub fn ros_type_name(dds: &str) -> Option<String> {
    let (pkg, rest) = dds.split_once("::msg::dds_::")?;
    let name = rest.strip_suffix('_')?;
    Some(format!("{pkg}/msg/{name}"))
}

/// `/state` → `rt/state`.
pub fn dds_topic_name(topic: &str) -> String {
    format!("rt{}", crate::reader::absolute(topic))
}

/// `rt/state` → `/state` (None for non-ROS topics).
pub fn ros_topic_name(dds: &str) -> Option<String> {
    dds.strip_prefix("rt/").map(|t| format!("/{t}"))
}

fn topic(
    dp: &DomainParticipant,
    name: &str,
    type_name: &str,
    qos: &QosPolicies,
) -> Result<rustdds::Topic, BagError> {
    if type_info(type_name).is_none() {
        return Err(BagError::UnknownType(type_name.into()));
    }
    dp.create_topic(
        dds_topic_name(name),
        dds_type_name(type_name)?,
        qos,
        TopicKind::NoKey,
    )
    .map_err(|e| BagError::Dds(format!("topic {name}: {e}")))
}

/// A raw reader of `name` (`/state`) of type `type_name`.
pub fn reader(
    dp: &DomainParticipant,
    sub: &rustdds::Subscriber,
    name: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<RawReader, BagError> {
    let q: QosPolicies = qos.into();
    let t = topic(dp, name, type_name, &q)?;
    sub.create_simple_datareader_no_key::<RawSample, RawAdapter>(&t, Some(q))
        .map_err(|e| BagError::Dds(format!("reader on {name}: {e}")))
}

/// A raw writer of `name` of type `type_name`.
pub fn writer(
    dp: &DomainParticipant,
    publisher: &rustdds::Publisher,
    name: &str,
    type_name: &str,
    qos: &QosProfile,
) -> Result<RawWriter, BagError> {
    let q: QosPolicies = qos.into();
    let t = topic(dp, name, type_name, &q)?;
    publisher
        .create_datawriter_no_key::<RawSample, RawAdapter>(&t, Some(q))
        .map_err(|e| BagError::Dds(format!("writer on {name}: {e}")))
}

/// The header stamp (ns) of a serialized message, where its type has one:
/// a leading `std_msgs/Header` (stamp first), `rosgraph_msgs/Clock`, or the
/// first element of a `tf2_msgs/TFMessage` (a transform) or a
/// `visualization_msgs/MarkerArray` (a marker), each of which starts with a
/// header.
pub fn stamp_ns(type_name: &str, bytes: &[u8]) -> Option<u64> {
    let info = type_info(type_name)?;
    let first = info.fields.first()?;
    let offset = match (type_name, first.ros_type) {
        (_, "std_msgs/Header") | (_, "builtin_interfaces/Time") => 4,
        ("tf2_msgs/msg/TFMessage" | "visualization_msgs/msg/MarkerArray", _) => {
            let n = u32::from_le_bytes(bytes.get(4..8)?.try_into().ok()?);
            if n == 0 {
                return None;
            }
            8
        }
        _ => return None,
    };
    if bytes.get(..2)? != [0, 1] {
        return None;
    }
    let sec = i32::from_le_bytes(bytes.get(offset..offset + 4)?.try_into().ok()?);
    let nsec = u32::from_le_bytes(bytes.get(offset + 4..offset + 8)?.try_into().ok()?);
    if sec < 0 {
        return None;
    }
    Some(sec as u64 * 1_000_000_000 + u64::from(nsec))
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_msgs::{msg, rosgraph_msgs, to_cdr_bytes, RosMessage};

    #[test]
    fn names() {
        assert_eq!(
            dds_type_name("multirotor_msgs/msg/FaultSet").unwrap(),
            "multirotor_msgs::msg::dds_::FaultSet_"
        );
        assert_eq!(
            ros_type_name("multirotor_msgs::msg::dds_::FaultSet_").as_deref(),
            Some("multirotor_msgs/msg/FaultSet")
        );
        assert_eq!(dds_topic_name("state"), "rt/state");
        assert_eq!(
            ros_topic_name("rt/stabilizer/status").as_deref(),
            Some("/stabilizer/status")
        );
    }

    #[test]
    fn stamps() {
        let mut s = msg::MultirotorState::default();
        s.header.stamp.sec = 3;
        s.header.stamp.nanosec = 5;
        let b = to_cdr_bytes(&s).unwrap();
        assert_eq!(
            stamp_ns(msg::MultirotorState::TYPE_NAME, &b),
            Some(3_000_000_005)
        );
        let mut c = rosgraph_msgs::Clock::default();
        c.clock.sec = 2;
        let b = to_cdr_bytes(&c).unwrap();
        assert_eq!(
            stamp_ns(rosgraph_msgs::Clock::TYPE_NAME, &b),
            Some(2_000_000_000)
        );
        let b = to_cdr_bytes(&msg::FaultSet::default()).unwrap();
        assert_eq!(stamp_ns(msg::FaultSet::TYPE_NAME, &b), None);
        // a marker array: its first marker's stamp (none when empty)
        let frame = multirotor_model::Frame::thesis(multirotor_model::FrameKind::Hexa);
        let faults = multirotor_model::FaultSet::none(multirotor_model::FrameKind::Hexa);
        let m = multirotor_ros::convert::markers_msg(1.25, &frame, &[], &faults);
        let b = to_cdr_bytes(&m).unwrap();
        assert_eq!(stamp_ns(&m_type(&m), &b), Some(1_250_000_000));
        let empty = multirotor_msgs::visualization_msgs::MarkerArray::default();
        let b = to_cdr_bytes(&empty).unwrap();
        assert_eq!(stamp_ns(&m_type(&empty), &b), None);
        let tf = multirotor_ros::convert::tf_msg(0.5, &Default::default());
        let b = to_cdr_bytes(&tf).unwrap();
        assert_eq!(stamp_ns(&m_type(&tf), &b), Some(500_000_000));
    }

    fn m_type<M: RosMessage>(_: &M) -> String {
        M::TYPE_NAME.to_string()
    }
}
