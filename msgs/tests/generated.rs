//! Tests of the generated types: field lists against hand-written
//! expectations (so a parser bug shows), constants, defaults, and the
//! rosbag2 schema text.

use multirotor_msgs::{
    geometry_msgs::{Pose, Quaternion},
    msg::{Allocation, FaultSet, FlightState, MotorSpeeds, MultirotorState, StabilizerStatus},
    std_msgs::Header,
    type_info,
    visualization_msgs::Marker,
    RosMessage, ALL_TYPES,
};

fn fields<M: RosMessage>() -> Vec<(&'static str, &'static str)> {
    M::FIELDS.iter().map(|f| (f.name, f.ros_type)).collect()
}

#[test]
fn our_field_lists() {
    assert_eq!(
        fields::<FaultSet>(),
        [
            ("failed_motors", "uint8[]"),
            ("degraded_motors", "uint8[]"),
            ("effectiveness", "float64[]"),
            ("stuck_motors", "uint8[]"),
            ("stuck_rpm", "float64[]"),
        ]
    );
    assert_eq!(
        fields::<FlightState>(),
        [
            ("theta", "float64"),
            ("phi", "float64"),
            ("psi_ddot", "float64"),
            ("theta_ddot", "float64"),
            ("phi_ddot", "float64"),
            ("c", "float64"),
        ]
    );
    assert_eq!(
        fields::<MotorSpeeds>(),
        [("header", "std_msgs/Header"), ("rpm", "float64[]")]
    );
    assert_eq!(
        fields::<MultirotorState>(),
        [
            ("header", "std_msgs/Header"),
            ("psi", "float64"),
            ("theta", "float64"),
            ("phi", "float64"),
            ("psi_dot", "float64"),
            ("theta_dot", "float64"),
            ("phi_dot", "float64"),
            ("position", "geometry_msgs/Point"),
            ("velocity", "geometry_msgs/Vector3"),
            ("rpm", "float64[]"),
            ("orientation", "geometry_msgs/Quaternion"),
            ("body_rates", "geometry_msgs/Vector3"),
            ("on_ground", "bool"),
            ("impact_speed", "float64"),
            ("attitude_chart", "uint8"),
            ("waiting_for_command", "bool"),
        ]
    );
    assert_eq!(
        fields::<Allocation>(),
        [
            ("header", "std_msgs/Header"),
            ("frame", "string"),
            ("failed_motors", "uint8[]"),
            ("fault_type", "uint8"),
            ("flight_state", "multirotor_msgs/FlightState"),
            ("rpm", "float64[]"),
            ("u", "float64[]"),
            ("psi_ddot", "float64"),
            ("condition_number", "float64"),
            ("message", "string"),
            ("psi_dot_equilibrium", "float64"),
            ("operating_point", "uint8"),
            ("rejected_input", "string"),
            ("rejected_reason", "string"),
            ("rejected_stamp", "builtin_interfaces/Time"),
            ("tilt_margin", "float64"),
            ("degraded_motors", "uint8[]"),
            ("effectiveness", "float64[]"),
            ("stuck_motors", "uint8[]"),
            ("stuck_rpm", "float64[]"),
        ]
    );
    assert_eq!(
        fields::<StabilizerStatus>(),
        [
            ("header", "std_msgs/Header"),
            ("active", "bool"),
            ("controllable", "bool"),
            ("controllability_rank", "uint8"),
            ("gain", "float64[]"),
            ("gain_rows", "uint32"),
            ("gain_cols", "uint32"),
            ("closed_loop_poles_real", "float64[]"),
            ("closed_loop_poles_imag", "float64[]"),
            ("saturated", "bool"),
            ("message", "string"),
            ("tilt_out_of_reach", "uint8"),
            ("robustly_stabilizable", "bool"),
            ("tilt_through_spin", "bool"),
            ("dropped_messages", "uint32"),
            ("rejected_input", "string"),
            ("rejected_reason", "string"),
            ("rejected_stamp", "builtin_interfaces/Time"),
            ("operating_point", "uint8"),
            ("tilt_margin", "float64"),
            ("cannot_hold", "bool"),
            ("landing", "bool"),
            ("landed", "bool"),
            ("position_hold", "bool"),
            ("hold_position", "geometry_msgs/Point"),
            ("distance_to_go", "float64"),
            ("setpoint_position", "geometry_msgs/Point"),
            ("setpoint_velocity", "geometry_msgs/Vector3"),
            ("yaw_from_goal", "bool"),
            ("yaw_setpoint", "float64"),
            ("recovering", "bool"),
            ("recovery_reason", "string"),
        ]
    );
}

#[test]
fn constants_and_defaults() {
    assert_eq!(
        (
            Allocation::NONE,
            Allocation::TYPE_I,
            Allocation::TYPE_II,
            Allocation::INFEASIBLE
        ),
        (0u8, 1u8, 2u8, 3u8)
    );
    assert_eq!(
        (
            Allocation::OPERATING_POINT_THESIS,
            Allocation::OPERATING_POINT_MARGIN,
            Allocation::OPERATING_POINT_TILT_MARGIN
        ),
        (0u8, 1u8, 2u8)
    );
    assert_eq!(
        (
            StabilizerStatus::TILT_THETA_POSITIVE,
            StabilizerStatus::TILT_THETA_NEGATIVE,
            StabilizerStatus::TILT_PHI_POSITIVE,
            StabilizerStatus::TILT_PHI_NEGATIVE
        ),
        (1u8, 2u8, 4u8, 8u8)
    );
    assert_eq!(
        (
            MultirotorState::ATTITUDE_CHART_EULER,
            MultirotorState::ATTITUDE_CHART_QUATERNION
        ),
        (0u8, 1u8)
    );
    // `float64 w 1` in Quaternion.msg.
    assert_eq!(
        Quaternion::default(),
        Quaternion {
            x: 0.0,
            y: 0.0,
            z: 0.0,
            w: 1.0
        }
    );
    assert_eq!(Pose::default().orientation.w, 1.0);
    assert_eq!(Marker::DELETEALL, 3i32);
    // A keyword field: `int32 type` is `type_`.
    let m = Marker {
        type_: Marker::SPHERE,
        ..Default::default()
    };
    assert_eq!(m.type_, 2);
    assert!(Marker::FIELDS.iter().any(|f| f.name == "type"));
}

#[test]
fn names_and_definitions() {
    assert_eq!(FaultSet::TYPE_NAME, "multirotor_msgs/msg/FaultSet");
    assert_eq!(Header::TYPE_NAME, "std_msgs/msg/Header");
    assert_eq!(FaultSet::definition(), include_str!("../msg/FaultSet.msg"));
    assert_eq!(FaultSet::full_definition(), FaultSet::definition());
    assert!(type_info("multirotor_msgs/FaultSet").is_some());
    assert!(type_info("tf2_msgs/msg/TFMessage").is_some());
    assert!(type_info("nope/msg/Nope").is_none());
    assert!(ALL_TYPES.len() >= 27);
}

#[test]
fn full_definition_as_rosbag2_writes_it() {
    let sep = format!("\n{}\n", "=".repeat(80));
    let expected = [
        include_str!("../msg/MotorSpeeds.msg"),
        &format!("{sep}MSG: std_msgs/Header\n"),
        include_str!("../deps/std_msgs/msg/Header.msg"),
        &format!("{sep}MSG: builtin_interfaces/Time\n"),
        include_str!("../deps/builtin_interfaces/msg/Time.msg"),
    ]
    .concat();
    assert_eq!(MotorSpeeds::full_definition(), expected);

    // Each dependency once, depth first, in sorted order.
    let full = MultirotorState::full_definition();
    let order: Vec<&str> = full
        .lines()
        .filter_map(|l| l.strip_prefix("MSG: "))
        .collect();
    assert_eq!(
        order,
        [
            "geometry_msgs/Point",
            "geometry_msgs/Quaternion",
            "geometry_msgs/Vector3",
            "std_msgs/Header",
            "builtin_interfaces/Time"
        ]
    );
    let marker = Marker::full_definition();
    assert_eq!(marker.matches("MSG: std_msgs/Header\n").count(), 1);
    assert!(marker.contains("MSG: visualization_msgs/UVCoordinate\n"));
    assert!(marker.contains("MSG: sensor_msgs/CompressedImage\n"));
}
