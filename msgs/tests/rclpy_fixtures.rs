//! The Rust encoding against rclpy's (Fast CDR), from bytes recorded by
//! `fixtures/gen_rclpy_cdr.py`: each fixture decodes to the value the script
//! built, and re-encodes to the same length and the same bytes, padding
//! aside (Fast CDR leaves alignment padding uninitialized).

use std::collections::HashMap;

use multirotor_msgs::{
    builtin_interfaces::Time,
    from_cdr_bytes,
    geometry_msgs::{Point, Quaternion, TransformStamped, Vector3, Wrench},
    msg::{
        Allocation, DetectorStatus, FaultSet, FlightState, MotorSpeeds, MultirotorState,
        StabilizerStatus,
    },
    rosgraph_msgs::Clock,
    sensor_msgs::Imu,
    std_msgs::Header,
    tf2_msgs::TFMessage,
    to_cdr_bytes,
    visualization_msgs::Marker,
    RosMessage,
};

fn fixtures() -> HashMap<String, Vec<u8>> {
    include_str!("fixtures/rclpy_cdr.txt")
        .lines()
        .filter_map(|l| l.split_once(' '))
        .map(|(t, hex)| {
            let bytes = (0..hex.len())
                .step_by(2)
                .map(|i| u8::from_str_radix(&hex[i..i + 2], 16).unwrap())
                .collect();
            (t.to_string(), bytes)
        })
        .collect()
}

fn header() -> Header {
    Header::new(
        Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        "base_link",
    )
}

fn check<M: RosMessage>(f: &HashMap<String, Vec<u8>>, expected: M, padding_free: bool) {
    let rclpy = &f[M::TYPE_NAME];
    let decoded: M = from_cdr_bytes(rclpy).unwrap();
    assert_eq!(decoded, expected, "{}", M::TYPE_NAME);
    let ours = to_cdr_bytes(&expected).unwrap();
    assert_eq!(ours.len(), rclpy.len(), "{}", M::TYPE_NAME);
    if padding_free {
        assert_eq!(&ours, rclpy, "{}", M::TYPE_NAME);
    }
}

#[test]
fn rust_and_rclpy_agree() {
    let f = fixtures();
    check(
        &f,
        FaultSet {
            failed_motors: vec![1, 4],
            degraded_motors: vec![2, 5],
            effectiveness: vec![0.6, 0.75],
            stuck_motors: vec![3],
            stuck_rpm: vec![5130.0],
        },
        false,
    );
    check(
        &f,
        FlightState {
            theta: 0.0873,
            phi: -0.05,
            psi_ddot: 1.0,
            theta_ddot: 2.0,
            phi_ddot: 3.0,
            c: -0.5,
        },
        true,
    );
    check(
        &f,
        MotorSpeeds {
            header: header(),
            rpm: vec![5000.0, 0.0, 5100.5],
        },
        false,
    );
    check(
        &f,
        MultirotorState {
            header: header(),
            psi: 0.1,
            theta: 0.2,
            phi: 0.3,
            psi_dot: -1.0,
            theta_dot: -2.0,
            phi_dot: -3.0,
            position: Point::new(0.0, 1.0, 3.0),
            velocity: Vector3::new(0.5, -0.5, 0.0),
            rpm: vec![1.0, 2.0],
            orientation: Quaternion {
                x: 0.1,
                y: -0.2,
                z: 0.3,
                w: 0.9,
            },
            body_rates: Vector3::new(0.25, -0.5, 1.5),
            on_ground: true,
            impact_speed: 1.75,
            attitude_chart: MultirotorState::ATTITUDE_CHART_QUATERNION,
            waiting_for_command: true,
        },
        false,
    );
    check(
        &f,
        Allocation {
            header: header(),
            frame: "hexa".into(),
            failed_motors: vec![1],
            fault_type: Allocation::TYPE_II,
            flight_state: FlightState {
                theta: 0.1,
                ..Default::default()
            },
            rpm: vec![0.0, 1.0],
            u: vec![0.0, 1.0],
            psi_ddot: 12.5,
            condition_number: 3.25,
            message: "realizable fallback".into(),
            psi_dot_equilibrium: -2.5,
            operating_point: Allocation::OPERATING_POINT_MARGIN,
            rejected_input: "flight_state {theta: 1.4}".into(),
            rejected_reason: "cannot realize it".into(),
            rejected_stamp: Time {
                sec: 3,
                nanosec: 250_000_000,
            },
            tilt_margin: 0.75,
            degraded_motors: vec![3],
            effectiveness: vec![0.5],
            stuck_motors: vec![2],
            stuck_rpm: vec![4000.0],
        },
        false,
    );
    check(
        &f,
        StabilizerStatus {
            header: header(),
            active: true,
            controllable: true,
            controllability_rank: 6,
            gain: vec![1.0, 2.0, 3.0],
            gain_rows: 1,
            gain_cols: 3,
            closed_loop_poles_real: vec![-300.0],
            closed_loop_poles_imag: vec![0.0],
            saturated: false,
            message: "ok".into(),
            tilt_out_of_reach: StabilizerStatus::TILT_THETA_NEGATIVE
                | StabilizerStatus::TILT_PHI_POSITIVE,
            robustly_stabilizable: false,
            tilt_through_spin: true,
            dropped_messages: 7,
            rejected_input: "state".into(),
            rejected_reason: "theta must be a finite number".into(),
            rejected_stamp: Time { sec: 1, nanosec: 5 },
            operating_point: Allocation::OPERATING_POINT_TILT_MARGIN,
            tilt_margin: 1.5,
            cannot_hold: true,
            landing: true,
            landed: false,
            position_hold: true,
            hold_position: Point::new(2.0, -1.0, 4.0),
            distance_to_go: 0.125,
            setpoint_position: Point::new(1.5, -0.75, 3.5),
            setpoint_velocity: Vector3::new(0.5, -0.25, 0.125),
            yaw_from_goal: true,
            yaw_setpoint: 0.5,
            recovering: true,
            recovery_reason: "tilt 2.10 rad beyond 1.00".into(),
        },
        false,
    );
    check(
        &f,
        Wrench {
            force: Vector3::new(1.0, 2.0, 3.0),
            torque: Vector3::new(-1.0, -2.0, -3.0),
        },
        true,
    );
    check(
        &f,
        DetectorStatus {
            header: header(),
            residual: vec![1.5, -2.0, 0.25, 9.0],
            residual_norm: 9.35,
            threshold: 8.0,
            candidate_motors: vec![1, 2, 5],
            candidate_sizes: vec![1, 2],
            candidate_unexplained: vec![0.125, 0.5],
            confidence: 0.875,
            ambiguous: false,
            detected_motors: vec![1],
            last_event_motor: 1,
            last_event_failed: true,
            last_event_stamp: Time {
                sec: 2,
                nanosec: 8_000_000,
            },
            dropped_messages: 3,
            message: "motor 1 failed".into(),
            effectiveness: vec![0.0, 0.625],
            effectiveness_confidence: vec![1.0, 0.5],
            effectiveness_observable: vec![true, false],
            last_event_kind: DetectorStatus::EVENT_DEGRADED,
            last_event_value: 0.625,
        },
        false,
    );
    let mut cov = [0.0; 9];
    cov[0] = -1.0;
    let diag = |v: f64| {
        let mut c = [0.0; 9];
        (c[0], c[4], c[8]) = (v, v, v);
        c
    };
    check(
        &f,
        Imu {
            header: header(),
            orientation: Quaternion::default(),
            orientation_covariance: cov,
            angular_velocity: Vector3::new(0.01, -0.02, 0.5),
            angular_velocity_covariance: diag(1e-4),
            linear_acceleration: Vector3::new(0.1, 0.0, 9.8),
            linear_acceleration_covariance: diag(3e-3),
        },
        false,
    );
    check(
        &f,
        Clock {
            clock: Time {
                sec: 12,
                nanosec: 500,
            },
        },
        true,
    );
    check(
        &f,
        TFMessage {
            transforms: vec![TransformStamped {
                header: header(),
                child_frame_id: "body".into(),
                ..Default::default()
            }],
        },
        false,
    );
    check(
        &f,
        Marker {
            header: header(),
            ns: "uav".into(),
            id: 3,
            type_: Marker::SPHERE,
            action: Marker::ADD,
            text: "hello".into(),
            ..Default::default()
        },
        false,
    );
}
