//! The project's topics: name, message type and QoS, in one place.
//!
//! Names are relative, so a node namespace (`-r __ns:=/uav1`) moves them
//! all; `-r fault_set:=/other` remaps one.

use std::marker::PhantomData;

use multirotor_msgs::{
    geometry_msgs::{PoseStamped, Vector3Stamped, Wrench},
    msg::{
        Allocation, DetectorStatus, FaultSet, FlightState, MotorSpeeds, MultirotorState,
        StabilizerStatus,
    },
    rosgraph_msgs::Clock,
    sensor_msgs::Imu,
    std_msgs::String as StringMsg,
    tf2_msgs::TFMessage,
    visualization_msgs::MarkerArray,
    RosMessage,
};
use ros2_client::QosProfile;

use crate::qos;

/// A topic: its default name, its message type `M`, and whether it is
/// latched (the last message reaches late joiners).
pub struct TopicSpec<M> {
    /// The default (relative) name.
    pub name: &'static str,
    /// Latched: published transient-local, and read so that late joiners
    /// still get the last message (see [`crate::RosNode::subscribe`]).
    pub latched: bool,
    _type: PhantomData<fn() -> M>,
}

// Manual impls: a derive would require `M: Clone`.
impl<M> Clone for TopicSpec<M> {
    fn clone(&self) -> Self {
        *self
    }
}
impl<M> Copy for TopicSpec<M> {}

impl<M> std::fmt::Debug for TopicSpec<M> {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("TopicSpec")
            .field("name", &self.name)
            .field("latched", &self.latched)
            .finish()
    }
}

impl<M: RosMessage> TopicSpec<M> {
    /// A volatile topic (QoS [`qos::default()`]).
    pub const fn volatile(name: &'static str) -> Self {
        TopicSpec {
            name,
            latched: false,
            _type: PhantomData,
        }
    }

    /// A latched topic (publishers use [`qos::latched()`]).
    pub const fn latched(name: &'static str) -> Self {
        TopicSpec {
            name,
            latched: true,
            _type: PhantomData,
        }
    }

    /// The same topic under another name.
    pub const fn renamed(self, name: &'static str) -> Self {
        TopicSpec { name, ..self }
    }

    /// The QoS a publisher of this topic uses.
    pub fn publisher_qos(&self) -> QosProfile {
        if self.latched {
            qos::latched()
        } else {
            qos::default()
        }
    }

    /// The ROS type name, e.g. `multirotor_msgs/msg/FaultSet`.
    pub fn type_name(&self) -> &'static str {
        M::TYPE_NAME
    }
}

/// Motors that have failed (user → plant, allocator). Latched.
pub const FAULT_SET: TopicSpec<FaultSet> = TopicSpec::latched("fault_set");
/// The commanded flight state (user → allocator). Latched.
pub const FLIGHT_STATE: TopicSpec<FlightState> = TopicSpec::latched("flight_state");
/// The feed-forward allocation (allocator → stabilizer). Latched.
pub const ALLOCATION: TopicSpec<Allocation> = TopicSpec::latched("allocation");
/// Commanded motor speeds (stabilizer → plant).
pub const MOTOR_COMMAND: TopicSpec<MotorSpeeds> = TopicSpec::volatile("motor_command");
/// The plant's state (plant → stabilizer).
pub const STATE: TopicSpec<MultirotorState> = TopicSpec::volatile("state");
/// The stabilizer's status (stabilizer → anyone).
pub const STABILIZER_STATUS: TopicSpec<StabilizerStatus> = TopicSpec::volatile("stabilizer/status");
/// External force and torque in the body frame (user → plant).
pub const DISTURBANCE: TopicSpec<Wrench> = TopicSpec::volatile("disturbance");
/// The wind (m/s, world frame) the plant flies in from its arrival, in place
/// of its `wind` parameter (user → plant). Latched: a plant started later
/// still gets the last wind.
pub const WIND: TopicSpec<Vector3Stamped> = TopicSpec::latched("wind");
/// Simulated time (plant → all). Absolute: `use_sim_time` nodes, RViz and
/// Foxglove read `/clock` whatever the plant's namespace (`-r __ns:=/uav1`).
pub const CLOCK: TopicSpec<Clock> = TopicSpec::volatile("/clock");
/// Transforms for RViz and Foxglove (plant →). Absolute, as `/clock`; the
/// vehicle's frame ids carry its namespace instead
/// ([`crate::convert::frame_prefix`]: `uav1/base_link`).
pub const TF: TopicSpec<TFMessage> = TopicSpec::volatile("/tf");
/// The fixed rotor frames `base_link → rotor_N` (plant →), latched as
/// tf2's static broadcaster does; absolute like `/tf`.
pub const TF_STATIC: TopicSpec<TFMessage> = TopicSpec::latched("/tf_static");
/// The vehicle as URDF, a link per rotor (plant →), latched as
/// robot_state_publisher publishes it; the vehicle file inside it
/// ([`crate::convert::vehicle_file_of_urdf`]).
pub const ROBOT_DESCRIPTION: TopicSpec<StringMsg> = TopicSpec::latched("robot_description");
/// The vehicle pose (plant →).
pub const POSE: TopicSpec<PoseStamped> = TopicSpec::volatile("pose");
/// Visualization markers (plant →).
pub const MARKERS: TopicSpec<MarkerArray> = TopicSpec::volatile("markers");
/// Where to go (→ stabilizer): frame `world`, z > 0 the altitude, z = 0 keeps it (docs/position.md).
pub const GOAL_POSE: TopicSpec<PoseStamped> = TopicSpec::volatile("goal_pose");
/// The stabilizer's service that lands where the vehicle is (`std_srvs/srv/Trigger`).
pub const LAND_SERVICE: &str = "land";
/// Gyro and accelerometer (plant → detector), with `sensor_noise`.
pub const IMU: TopicSpec<Imu> = TopicSpec::volatile("imu");
/// The exact state with the true rpm (plant → tests and bags), with `sensor_noise`.
pub const STATE_TRUTH: TopicSpec<MultirotorState> = TopicSpec::volatile("state_truth");
/// Each motor's measured speed (rpm) as its ESC reports it (plant →), with
/// `esc_telemetry`: the true speed, 0 for a failed motor.
pub const ESC_TELEMETRY: TopicSpec<MotorSpeeds> = TopicSpec::volatile("esc_telemetry");
/// The motors the detector found failed (detector → allocator, stabilizer
/// when remapped `-r fault_set:=detected_fault_set`). Latched.
pub const DETECTED_FAULT_SET: TopicSpec<FaultSet> = TopicSpec::latched("detected_fault_set");
/// The detector's residual, candidates and detected set (detector → anyone).
pub const DETECTOR_STATUS: TopicSpec<DetectorStatus> = TopicSpec::volatile("detector/status");

/// A topic of the node set as data: name, ROS type name, latched.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct TopicInfo {
    /// The default (relative) name.
    pub name: &'static str,
    /// `pkg/msg/Name`.
    pub type_name: &'static str,
    /// Published transient-local (see [`TopicSpec::latched`]).
    pub latched: bool,
}

impl<M: RosMessage> From<TopicSpec<M>> for TopicInfo {
    fn from(s: TopicSpec<M>) -> TopicInfo {
        TopicInfo {
            name: s.name,
            type_name: M::TYPE_NAME,
            latched: s.latched,
        }
    }
}

/// Every topic of the node set above (for tools that take a topic name
/// from the user: `multirotor_launch pub/echo`).
pub fn node_set() -> [TopicInfo; 21] {
    [
        FAULT_SET.into(),
        FLIGHT_STATE.into(),
        ALLOCATION.into(),
        MOTOR_COMMAND.into(),
        STATE.into(),
        STABILIZER_STATUS.into(),
        DISTURBANCE.into(),
        WIND.into(),
        CLOCK.into(),
        TF.into(),
        TF_STATIC.into(),
        ROBOT_DESCRIPTION.into(),
        POSE.into(),
        MARKERS.into(),
        GOAL_POSE.into(),
        IMU.into(),
        STATE_TRUTH.into(),
        ESC_TELEMETRY.into(),
        DETECTED_FAULT_SET.into(),
        DETECTOR_STATUS.into(),
        TopicSpec::<MultirotorState>::volatile("state_gated").into(),
    ]
}

/// The node-set topic called `name` (`state`, `/state`, `stabilizer/status`).
pub fn lookup(name: &str) -> Option<TopicInfo> {
    let relative = name.trim_start_matches('/');
    node_set()
        .into_iter()
        .find(|t| t.name.trim_start_matches('/') == relative)
}
