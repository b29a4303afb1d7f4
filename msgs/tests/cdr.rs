//! CDR round trips and byte layout (the encoder RustDDS uses).

use multirotor_msgs::{
    builtin_interfaces::Time,
    from_cdr_bytes,
    geometry_msgs::{Point, Quaternion, Vector3},
    msg::{Allocation, FaultSet, FlightState, MotorSpeeds, MultirotorState, StabilizerStatus},
    std_msgs::Header,
    to_cdr_bytes, CdrError, RosMessage,
};

fn header() -> Header {
    Header::new(
        Time {
            sec: 1_700_000_000,
            nanosec: 123_456_789,
        },
        "base_link",
    )
}

fn round_trip<M: RosMessage>(m: M) {
    let bytes = to_cdr_bytes(&m).unwrap();
    assert_eq!(&bytes[..4], &[0x00, 0x01, 0x00, 0x00], "{}", M::TYPE_NAME);
    let back: M = from_cdr_bytes(&bytes).unwrap();
    assert_eq!(back, m, "{}", M::TYPE_NAME);
}

#[test]
fn every_message_of_ours_round_trips() {
    round_trip(FaultSet {
        failed_motors: vec![1, 4],
        ..Default::default()
    });
    round_trip(FaultSet::default());
    round_trip(FlightState {
        theta: 0.0873,
        phi: -0.05,
        psi_ddot: 1.0,
        theta_ddot: 2.0,
        phi_ddot: 3.0,
        c: -0.5,
    });
    round_trip(MotorSpeeds {
        header: header(),
        rpm: vec![5000.0, 0.0, 5100.5, 4999.25, 5000.0, 5000.0],
    });
    round_trip(MultirotorState {
        header: header(),
        psi: 0.1,
        theta: 0.2,
        phi: 0.3,
        psi_dot: -1.0,
        theta_dot: -2.0,
        phi_dot: -3.0,
        position: Point::new(0.0, 1.0, 3.0),
        velocity: Vector3::new(0.5, -0.5, 0.0),
        rpm: vec![1.0; 8],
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
    });
    round_trip(Allocation {
        header: header(),
        frame: "hexa".into(),
        failed_motors: vec![1],
        fault_type: Allocation::TYPE_II,
        flight_state: FlightState {
            theta: 0.1,
            ..Default::default()
        },
        rpm: vec![0.0, 1.0, 2.0, 3.0, 4.0, 5.0],
        u: vec![0.0, 1.0, 4.0, 9.0, 16.0, 25.0],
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
        degraded_motors: vec![3, 5],
        effectiveness: vec![0.5, 0.875],
        stuck_motors: vec![2],
        stuck_rpm: vec![4000.0],
    });
    round_trip(StabilizerStatus {
        header: header(),
        active: true,
        controllable: true,
        controllability_rank: 6,
        gain: (0..36).map(f64::from).collect(),
        gain_rows: 6,
        gain_cols: 6,
        closed_loop_poles_real: vec![-300.0, -150.0],
        closed_loop_poles_imag: vec![0.0, 0.0],
        saturated: false,
        message: String::new(),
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
    });
}

#[test]
fn byte_layout_is_plain_little_endian_cdr() {
    let b = to_cdr_bytes(&FaultSet {
        failed_motors: vec![1, 3],
        ..Default::default()
    })
    .unwrap();
    // failed_motors, padding to 4, then the four empty partial-fault lists
    assert_eq!(
        b,
        [0, 1, 0, 0, 2, 0, 0, 0, 1, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0]
    );

    // 8-byte alignment of doubles counts from the start of the body.
    let b = to_cdr_bytes(&MotorSpeeds {
        header: Header::new(Time { sec: 1, nanosec: 2 }, "ab"),
        rpm: vec![1.0],
    })
    .unwrap();
    let body: &[u8] = &[
        1, 0, 0, 0, // sec
        2, 0, 0, 0, // nanosec
        3, 0, 0, 0, b'a', b'b', 0, // frame_id, with its NUL
        0, // padding to 4
        1, 0, 0, 0, // rpm length
        0, 0, 0, 0, // padding to 8
        0, 0, 0, 0, 0, 0, 0xf0, 0x3f, // 1.0
    ];
    assert_eq!(&b[4..], body);
}

#[test]
fn decoding_errors() {
    assert!(matches!(
        from_cdr_bytes::<FaultSet>(&[0, 1]),
        Err(CdrError::TooShort(2))
    ));
    assert!(matches!(
        from_cdr_bytes::<FaultSet>(&[0, 7, 0, 0, 0, 0, 0, 0]),
        Err(CdrError::UnsupportedEncapsulation([0, 7]))
    ));
    // Length 5 but only 1 element present.
    assert!(matches!(
        from_cdr_bytes::<FaultSet>(&[0, 1, 0, 0, 5, 0, 0, 0, 1]),
        Err(CdrError::Decode(_))
    ));
    // Big-endian input is accepted too.
    let be = [
        0, 0, 0, 0, 0, 0, 0, 2, 1, 3, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0, 0,
    ];
    assert_eq!(
        from_cdr_bytes::<FaultSet>(&be).unwrap().failed_motors,
        vec![1, 3]
    );
}

#[test]
fn time_helpers() {
    let t = Time::from_nanos(-1);
    assert_eq!((t.sec, t.nanosec), (-1, 999_999_999));
    assert_eq!(t.to_nanos(), -1);
    assert_eq!(Time::from_secs_f64(1.5).to_nanos(), 1_500_000_000);
    assert!((Time::from_nanos(2_250_000_000).as_secs_f64() - 2.25).abs() < 1e-12);
}

#[test]
fn fixed_arrays_have_no_length_prefix() {
    // As the generated code does for `T[N]` (any N; serde's own stop at 32).
    #[derive(Debug, PartialEq, serde::Serialize, serde::Deserialize)]
    struct Cov {
        #[serde(with = "multirotor_msgs::fixed_array")]
        c: [f64; 36],
        tail: u8,
    }
    let m = Cov {
        c: std::array::from_fn(|i| i as f64),
        tail: 7,
    };
    let b = to_cdr_bytes(&m).unwrap();
    assert_eq!(b.len(), 4 + 36 * 8 + 1);
    assert_eq!(from_cdr_bytes::<Cov>(&b).unwrap(), m);
}
