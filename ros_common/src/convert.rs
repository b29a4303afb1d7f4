//! Conversions between the model (`multirotor_model`) and the messages
//! (`multirotor_msgs`), used by the three nodes and by the bag tools.
//!
//! Everything here is pure: no DDS, no clock, no I/O. Times are the
//! *simulated* time in seconds (the plant's `t`, which starts at 0) and go
//! into header stamps as `builtin_interfaces/Time` (so a bag written offline
//! and one recorded live carry the same stamps).
//!
//! Direction conventions:
//! - model → message never fails (`*_msg` / `to_*`);
//! - message → model validates at the edge and returns a [`ModelError`] that
//!   names what is wrong (unknown motor, wrong length, NaN, θ at ±π/2), so
//!   that a node can log it and keep its last good value.
//!
//! Frames: the inertial frame is [`WORLD_FRAME`] (`world`, e3 up), the body
//! frame [`BODY_FRAME`] (`base_link`). The attitude quaternion is the rotation
//! `B = R_ψ R_θ R_φ` of (2.6) (body → world, Tait–Bryan yaw–pitch–roll), i.e.
//! [`Quaternion::from_euler_zyx`]`(ψ, θ, φ)`.

use multirotor_model::{
    allocation::signed_sqrt, kinematics, Allocation, FaultSet, FaultType, FlightState, Frame,
    FrameKind, Gain, Method, ModelError, MotorVector, PartialFaults, Plant, State, StateVector,
    Wrench, MAX_MOTORS,
};
use multirotor_msgs::{
    builtin_interfaces::{Duration, Time},
    geometry_msgs::{
        Point, Pose, PoseStamped, Quaternion, Transform, TransformStamped, Vector3,
        Wrench as WrenchMsg,
    },
    msg,
    rosgraph_msgs::Clock,
    std_msgs::{ColorRGBA, Header},
    tf2_msgs::TFMessage,
    visualization_msgs::{Marker, MarkerArray},
};

/// The inertial frame id (e3 up).
pub const WORLD_FRAME: &str = "world";
/// The body frame id.
pub const BODY_FRAME: &str = "base_link";

/// The prefix of the vehicle's frame ids for a node in `namespace`: `/uav1`
/// → `uav1/`, `/a/b` → `a/b/`, `/` → none. `/tf` is one topic for every
/// vehicle (it is absolute), so each vehicle's frames are told apart by it,
/// as multi-robot ROS 2 set-ups do (`uav1/base_link`); the inertial
/// [`WORLD_FRAME`] is shared and never prefixed.
pub fn frame_prefix(namespace: &str) -> String {
    let ns = namespace.trim_matches('/');
    if ns.is_empty() {
        String::new()
    } else {
        format!("{ns}/")
    }
}

/// `frame` with `prefix` ([`frame_prefix`]), except the shared [`WORLD_FRAME`].
pub fn prefixed_frame(prefix: &str, frame: &str) -> String {
    if prefix.is_empty() || frame == WORLD_FRAME || frame.starts_with(prefix) {
        frame.to_string()
    } else {
        format!("{prefix}{frame}")
    }
}

/// Prefix the vehicle's frame ids of a `tf` message ([`prefixed_frame`]).
pub fn prefix_tf_frames(m: &mut TFMessage, prefix: &str) {
    for t in &mut m.transforms {
        t.header.frame_id = prefixed_frame(prefix, &t.header.frame_id);
        t.child_frame_id = prefixed_frame(prefix, &t.child_frame_id);
    }
}

/// Prefix the frame ids of `markers` ([`prefixed_frame`]).
pub fn prefix_marker_frames(m: &mut MarkerArray, prefix: &str) {
    for marker in &mut m.markers {
        marker.header.frame_id = prefixed_frame(prefix, &marker.header.frame_id);
    }
}

/// The stamp of simulated time `t` (s).
pub fn stamp(t: f64) -> Time {
    if t.is_finite() {
        Time::from_secs_f64(t)
    } else {
        Time::default()
    }
}

/// A header at simulated time `t` in `frame_id`.
pub fn header(t: f64, frame_id: &str) -> Header {
    Header::new(stamp(t), frame_id)
}

/// `rosgraph_msgs/Clock` at simulated time `t`.
pub fn clock_msg(t: f64) -> Clock {
    Clock { clock: stamp(t) }
}

/// The attitude quaternion of `B = R_ψ R_θ R_φ` (2.6), body → world.
pub fn attitude_quaternion(x: &[f64; 3]) -> Quaternion {
    let [w, qx, qy, qz] = kinematics::attitude_quaternion(x);
    Quaternion {
        x: qx,
        y: qy,
        z: qz,
        w,
    }
}

// ---------------------------------------------------------------- state

/// `MultirotorState` from a model state at simulated time `t`, with the
/// speeds the motors actually turn at (`rpm`, length 2p, failed = 0).
/// Header: stamp `t`, frame `world`.
pub fn state_msg(t: f64, state: &State, rpm: &[f64]) -> msg::MultirotorState {
    msg::MultirotorState {
        header: header(t, WORLD_FRAME),
        psi: state.x[0],
        theta: state.x[1],
        phi: state.x[2],
        psi_dot: state.xdot[0],
        theta_dot: state.xdot[1],
        phi_dot: state.xdot[2],
        position: Point::new(state.r[0], state.r[1], state.r[2]),
        velocity: Vector3::new(state.rdot[0], state.rdot[1], state.rdot[2]),
        rpm: rpm.to_vec(),
        orientation: attitude_quaternion(&state.x),
        body_rates: {
            let [p, q, r] = kinematics::body_rates(&state.x, &state.xdot);
            Vector3::new(p, q, r)
        },
        // in the air, no touchdown: `plant_state_msg` fills the ground contact
        on_ground: false,
        impact_speed: 0.0,
        // the thesis's chart; a plant in its quaternion chart says so
        attitude_chart: msg::MultirotorState::ATTITUDE_CHART_EULER,
        // the plant's node says when it holds its initial state for a first command
        waiting_for_command: false,
    }
}

/// [`state_msg`] of a plant at its own time, with its ground contact: on
/// the ground now, and the vertical speed of the last touchdown (0 before any).
pub fn plant_state_msg(plant: &Plant) -> msg::MultirotorState {
    let mut m = state_msg(plant.time(), &plant.state(), &plant.motor_rpm());
    m.on_ground = plant.on_ground();
    m.impact_speed = plant.last_touchdown().map_or(0.0, |t| t.impact_speed);
    plant_attitude(&mut m, plant);
    m
}

/// The plant's exact attitude in a state message: the quaternion and body
/// rates of its chart (in the quaternion chart the Euler rates are the
/// chart's finite view, docs/model.md) and which chart it integrates in.
pub fn plant_attitude(m: &mut msg::MultirotorState, plant: &Plant) {
    // in the Euler chart `state_msg` computed both from the exact Euler state
    if plant.attitude_chart() == multirotor_model::AttitudeChart::Quaternion {
        let [w, x, y, z] = plant.orientation();
        m.orientation = Quaternion { x, y, z, w };
        let [p, q, r] = plant.body_rates();
        m.body_rates = Vector3::new(p, q, r);
        m.attitude_chart = msg::MultirotorState::ATTITUDE_CHART_QUATERNION;
    } else {
        m.attitude_chart = msg::MultirotorState::ATTITUDE_CHART_EULER;
    }
}

/// The simulated time (s, from the header stamp) and the 12-state vector
/// `(ψ, θ, φ, ψ̇, θ̇, φ̇, r1, r2, r3, ṙ1, ṙ2, ṙ3)` of a `MultirotorState`.
/// Refuses NaN/∞ and θ at ±π/2 (3.19).
pub fn state_from_msg(m: &msg::MultirotorState) -> Result<(f64, StateVector), ModelError> {
    let state = State {
        x: [m.psi, m.theta, m.phi],
        xdot: [m.psi_dot, m.theta_dot, m.phi_dot],
        r: [m.position.x, m.position.y, m.position.z],
        rdot: [m.velocity.x, m.velocity.y, m.velocity.z],
    };
    state.validate()?;
    Ok((m.header.stamp.as_secs_f64(), state.to_vector()))
}

/// `PoseStamped` of the body in `world` at simulated time `t`.
pub fn pose_msg(t: f64, state: &State) -> PoseStamped {
    PoseStamped {
        header: header(t, WORLD_FRAME),
        pose: Pose {
            position: Point::new(state.r[0], state.r[1], state.r[2]),
            orientation: attitude_quaternion(&state.x),
        },
    }
}

/// The transform `world → base_link` at simulated time `t`.
pub fn tf_msg(t: f64, state: &State) -> TFMessage {
    TFMessage {
        transforms: vec![TransformStamped {
            header: header(t, WORLD_FRAME),
            child_frame_id: BODY_FRAME.to_string(),
            transform: Transform {
                translation: Vector3::new(state.r[0], state.r[1], state.r[2]),
                rotation: attitude_quaternion(&state.x),
            },
        }],
    }
}

/// The rotation taking body E3 to the unit `axis`, as roll, pitch (URDF's
/// fixed-axis `rpy` with yaw 0): `Ry(pitch) Rx(roll) e3 = axis`.
fn axis_rpy(axis: [f64; 3]) -> (f64, f64) {
    let roll = -axis[1].clamp(-1.0, 1.0).asin();
    let pitch = axis[0].atan2(axis[2]);
    (roll, pitch)
}

fn rpy_quaternion(roll: f64, pitch: f64) -> Quaternion {
    // q = q_y(pitch) ⊗ q_x(roll)
    let (sr, cr) = (0.5 * roll).sin_cos();
    let (sp, cp) = (0.5 * pitch).sin_cos();
    Quaternion {
        w: cp * cr,
        x: cp * sr,
        y: sp * cr,
        z: -sp * sr,
    }
}

/// The element of the URDF that carries the vehicle file (YAML, docs/vehicle.md).
const VEHICLE_TAG: &str = "multirotor_vehicle";

fn xml_escape(s: &str) -> String {
    s.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
}

/// The vehicle as URDF for `robot_description`: `base_link` (a small box),
/// a link `rotor_N` per motor (a disc, blue for P, green for N, as the
/// markers colour them) on a fixed joint at its position and axis, frame
/// ids with the namespace `prefix` ([`frame_prefix`]). The vehicle file
/// (the one read, or the built-in written out) rides along in a
/// `<multirotor_vehicle>` element, which URDF readers ignore and bags keep.
pub fn robot_description(frame: &Frame, prefix: &str, vehicle_file: &str) -> String {
    let rotors = frame.rotors();
    let arm = frame.params().arm;
    let radius =
        (0.5 * ROTOR_DIAMETER).min(arm * (std::f64::consts::PI / rotors.len() as f64).sin());
    let body = format!("{prefix}{BODY_FRAME}");
    let mut s = format!(
        "<?xml version=\"1.0\"?>\n<robot name=\"{}\">\n  <material name=\"p\"><color rgba=\"0.2 0.4 1.0 0.8\"/></material>\n  <material name=\"n\"><color rgba=\"0.2 0.8 0.3 0.8\"/></material>\n  <link name=\"{body}\">\n    <visual><geometry><box size=\"{:.3} {:.3} 0.05\"/></geometry></visual>\n  </link>\n",
        xml_escape(&frame.label()),
        0.4 * arm,
        0.4 * arm
    );
    for (i, r) in rotors.iter().enumerate() {
        let (roll, pitch) = axis_rpy(r.axis);
        let n = i + 1;
        s.push_str(&format!(
            "  <link name=\"{prefix}rotor_{n}\">\n    <visual><geometry><cylinder radius=\"{radius:.4}\" length=\"0.01\"/></geometry><material name=\"{}\"/></visual>\n  </link>\n  <joint name=\"{prefix}rotor_{n}_joint\" type=\"fixed\">\n    <parent link=\"{body}\"/>\n    <child link=\"{prefix}rotor_{n}\"/>\n    <origin xyz=\"{} {} {}\" rpy=\"{roll} {pitch} 0\"/>\n  </joint>\n",
            if r.p { "p" } else { "n" },
            r.position[0],
            r.position[1],
            r.position[2]
        ));
    }
    s.push_str(&format!(
        "  <{VEHICLE_TAG}>{}</{VEHICLE_TAG}>\n</robot>\n",
        xml_escape(vehicle_file)
    ));
    s
}

/// The vehicle file a [`robot_description`] carries, if any.
pub fn vehicle_file_of_urdf(urdf: &str) -> Option<String> {
    let open = format!("<{VEHICLE_TAG}>");
    let close = format!("</{VEHICLE_TAG}>");
    let start = urdf.find(&open)? + open.len();
    let end = urdf[start..].find(&close)? + start;
    Some(
        urdf[start..end]
            .replace("&lt;", "<")
            .replace("&gt;", ">")
            .replace("&quot;", "\"")
            .replace("&amp;", "&"),
    )
}

/// The fixed transforms `base_link → rotor_N` of every rotor for `/tf_static`.
pub fn rotor_static_tf(frame: &Frame, prefix: &str) -> TFMessage {
    TFMessage {
        transforms: frame
            .rotors()
            .iter()
            .enumerate()
            .map(|(i, r)| {
                let (roll, pitch) = axis_rpy(r.axis);
                TransformStamped {
                    header: header(0.0, &format!("{prefix}{BODY_FRAME}")),
                    child_frame_id: format!("{prefix}rotor_{}", i + 1),
                    transform: Transform {
                        translation: Vector3::new(r.position[0], r.position[1], r.position[2]),
                        rotation: rpy_quaternion(roll, pitch),
                    },
                }
            })
            .collect(),
    }
}

/// Marker namespace of the arms.
pub const MARKER_NS_ARMS: &str = "arms";
/// Marker namespace of the rotors (id = motor number).
pub const MARKER_NS_ROTORS: &str = "rotors";
/// Rotor disc diameter drawn (m).
const ROTOR_DIAMETER: f64 = 0.25;

fn rgba(r: f32, g: f32, b: f32, a: f32) -> ColorRGBA {
    ColorRGBA { r, g, b, a }
}

/// The colour of a rotor turning at `rpm` out of `rpm_max`: blue at rest,
/// green at half speed, orange-red at the limit; pure red when failed.
pub fn rotor_colour(rpm: f64, rpm_max: f64, failed: bool) -> ColorRGBA {
    if failed {
        return rgba(1.0, 0.0, 0.0, 1.0);
    }
    let f = if rpm_max > 0.0 && rpm.is_finite() {
        (rpm.abs() / rpm_max).clamp(0.0, 1.0) as f32
    } else {
        0.0
    };
    if f < 0.5 {
        let s = f * 2.0;
        rgba(0.1, 0.3 + 0.6 * s, 1.0 - 0.8 * s, 0.9)
    } else {
        let s = (f - 0.5) * 2.0;
        rgba(0.1 + 0.9 * s, 0.9 - 0.5 * s, 0.2 - 0.2 * s, 0.9)
    }
}

/// Markers in `base_link` at simulated time `t`: one `LINE_LIST` of the arms
/// (centre to each motor of [`Frame::motor_geometry`]) and one `CYLINDER`
/// per rotor (id = motor number) coloured by its speed out of `√u_max`
/// ([`rotor_colour`]), failed rotors red. `rpm` has one entry per motor
/// (missing entries count as 0).
pub fn markers_msg(t: f64, frame: &Frame, rpm: &[f64], faults: &FaultSet) -> MarkerArray {
    let h = header(t, BODY_FRAME);
    let geometry = frame.motor_geometry();
    let rpm_max = frame.params().u_max.max(0.0).sqrt();
    let mut markers = Vec::with_capacity(geometry.len() + 1);
    let mut arms = Marker {
        header: h.clone(),
        ns: MARKER_NS_ARMS.into(),
        id: 0,
        type_: Marker::LINE_LIST,
        action: Marker::ADD,
        scale: Vector3::new(0.02, 0.0, 0.0),
        color: rgba(0.6, 0.6, 0.6, 1.0),
        frame_locked: true,
        ..Marker::default()
    };
    for m in &geometry {
        arms.points.push(Point::new(0.0, 0.0, 0.0));
        arms.points
            .push(Point::new(m.position[0], m.position[1], m.position[2]));
    }
    markers.push(arms);
    for m in &geometry {
        let j = m.number - 1;
        let speed = rpm.get(j).copied().unwrap_or(0.0);
        markers.push(Marker {
            header: h.clone(),
            ns: MARKER_NS_ROTORS.into(),
            id: m.number as i32,
            type_: Marker::CYLINDER,
            action: Marker::ADD,
            pose: Pose {
                position: Point::new(m.position[0], m.position[1], m.position[2] + 0.02),
                orientation: Quaternion::default(),
            },
            scale: Vector3::new(ROTOR_DIAMETER, ROTOR_DIAMETER, 0.01),
            color: rotor_colour(speed, rpm_max, faults.is_failed(j)),
            lifetime: Duration::default(),
            frame_locked: true,
            ..Marker::default()
        });
    }
    MarkerArray { markers }
}

// ---------------------------------------------------------------- faults

/// The message of a fault set (motors 1-based, ascending).
pub fn fault_set_msg(f: &FaultSet) -> msg::FaultSet {
    msg::FaultSet {
        failed_motors: f.failed_motors(),
        ..Default::default()
    }
}

/// The message of a fault set with its partial faults (docs/partial_faults.md).
pub fn faults_msg(f: &FaultSet, p: &PartialFaults) -> msg::FaultSet {
    msg::FaultSet {
        failed_motors: f.failed_motors(),
        degraded_motors: p.degraded().iter().map(|d| d.0).collect(),
        effectiveness: p.degraded().iter().map(|d| d.1).collect(),
        stuck_motors: p.stuck().iter().map(|d| d.0).collect(),
        stuck_rpm: p.stuck().iter().map(|d| d.1).collect(),
    }
}

/// Partial faults as two parallel lists of a message: (motor, value) pairs,
/// refused when the lengths differ.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct PartialInputs {
    pub degraded: Vec<(u32, f64)>,
    pub stuck: Vec<(u32, f64)>,
}

impl PartialInputs {
    fn of(
        degraded_motors: &[u8],
        effectiveness: &[f64],
        stuck_motors: &[u8],
        stuck_rpm: &[f64],
    ) -> Result<Self, ModelError> {
        let zip = |mn: &str, m: &[u8], vn: &str, v: &[f64]| {
            if m.len() != v.len() {
                return Err(ModelError::InvalidParameter {
                    name: vn.into(),
                    reason: format!(
                        "{mn} has {} entries and {vn} {}: give one {vn} per motor in {mn}",
                        m.len(),
                        v.len()
                    ),
                });
            }
            Ok(m.iter().zip(v).map(|(&a, &b)| (u32::from(a), b)).collect())
        };
        Ok(PartialInputs {
            degraded: zip(
                "degraded_motors",
                degraded_motors,
                "effectiveness",
                effectiveness,
            )?,
            stuck: zip("stuck_motors", stuck_motors, "stuck_rpm", stuck_rpm)?,
        })
    }

    /// Validated against a frame and its fault set ([`PartialFaults::new`]).
    pub fn validate(&self, frame: &Frame, f: &FaultSet) -> Result<PartialFaults, ModelError> {
        PartialFaults::new(frame, f, &self.degraded, &self.stuck)
    }
}

/// The fault set and partial faults of a `FaultSet` message for `frame`,
/// validated together: failed motors as [`fault_set_from_msg`]; a degraded
/// or stuck motor the frame lacks, a motor in two kinds or twice, an
/// effectiveness outside (0, 1), a stuck speed outside the limits or lists
/// of different lengths are refused with the reason.
pub fn faults_from_msg(
    frame: &Frame,
    m: &msg::FaultSet,
) -> Result<(FaultSet, PartialFaults), ModelError> {
    let f = fault_set_from_msg(frame.kind(), m)?;
    let p = PartialInputs::of(
        &m.degraded_motors,
        &m.effectiveness,
        &m.stuck_motors,
        &m.stuck_rpm,
    )?
    .validate(frame, &f)?;
    Ok((f, p))
}

/// A validated fault set of a `kind` frame: a fact, taken up to every motor
/// failed (the allocation then says whether anything can hold the vehicle).
/// Refused: a motor 0 or above 2p ([`ModelError::UnknownMotor`]) and a motor
/// listed twice ([`FaultSet::from_list`]). Empty = no fault.
pub fn fault_set_from_msg(kind: FrameKind, m: &msg::FaultSet) -> Result<FaultSet, ModelError> {
    let motors: Vec<u32> = m.failed_motors.iter().map(|&x| u32::from(x)).collect();
    FaultSet::from_list(kind, &motors)
}

// ---------------------------------------------------------------- flight state

/// The message of a flight state (Table 4.1).
pub fn flight_state_msg(fs: &FlightState) -> msg::FlightState {
    msg::FlightState {
        theta: fs.theta,
        phi: fs.phi,
        psi_ddot: fs.psi_ddot,
        theta_ddot: fs.theta_ddot,
        phi_ddot: fs.phi_ddot,
        c: fs.c,
    }
}

/// The largest |c| a flight state may command (m/s²): ten g, far beyond
/// what any frame here can produce, so that a typo is refused outright.
pub const MAX_VERTICAL_ACCELERATION: f64 = 100.0;

/// A validated flight state. Refused: NaN/∞, θ at or beyond ±π/2 (3.19),
/// φ at or beyond ±π/2 (the thrust would point sideways or down), and
/// |c| > [`MAX_VERTICAL_ACCELERATION`]. Whether the remaining motors can
/// realize it is the allocator's question.
pub fn flight_state_from_msg(m: &msg::FlightState) -> Result<FlightState, ModelError> {
    let fs = FlightState {
        theta: m.theta,
        phi: m.phi,
        psi_ddot: m.psi_ddot,
        theta_ddot: m.theta_ddot,
        phi_ddot: m.phi_ddot,
        c: m.c,
    };
    fs.validate()?;
    let half_pi = std::f64::consts::FRAC_PI_2;
    if fs.theta.abs() >= half_pi {
        return Err(ModelError::SingularAttitude { theta: fs.theta });
    }
    if fs.phi.abs() >= half_pi {
        return Err(ModelError::InvalidParameter {
            name: "phi".into(),
            reason: format!(
                "φ = {} rad is at or beyond ±π/2: the thrust would point sideways or down",
                fs.phi
            ),
        });
    }
    if fs.c.abs() > MAX_VERTICAL_ACCELERATION {
        return Err(ModelError::InvalidParameter {
            name: "c".into(),
            reason: format!(
                "|c| = {} m/s² is beyond {MAX_VERTICAL_ACCELERATION} m/s²",
                fs.c.abs()
            ),
        });
    }
    Ok(fs)
}

// ---------------------------------------------------------------- disturbance

/// A body-frame wrench (N, Nm) from `geometry_msgs/Wrench`; NaN/∞ refused.
pub fn wrench_from_msg(m: &WrenchMsg) -> Result<Wrench, ModelError> {
    let v = [
        ("disturbance force x", m.force.x),
        ("disturbance force y", m.force.y),
        ("disturbance force z", m.force.z),
        ("disturbance torque x", m.torque.x),
        ("disturbance torque y", m.torque.y),
        ("disturbance torque z", m.torque.z),
    ];
    for (what, value) in v {
        if !value.is_finite() {
            return Err(ModelError::NotFinite { what, value });
        }
    }
    Ok(Wrench {
        force: [m.force.x, m.force.y, m.force.z],
        torque: [m.torque.x, m.torque.y, m.torque.z],
    })
}

/// The message of a body-frame wrench.
pub fn wrench_msg(w: &Wrench) -> WrenchMsg {
    WrenchMsg {
        force: Vector3::new(w.force[0], w.force[1], w.force[2]),
        torque: Vector3::new(w.torque[0], w.torque[1], w.torque[2]),
    }
}

// ---------------------------------------------------------------- motor speeds

/// Motor speeds ω = √u (rpm) of the first `kind.motors()` inputs; a negative
/// input (only with `u_min < 0`) becomes −√|u|, as [`Allocation::rpm`] does.
pub fn rpm_from_u(kind: FrameKind, u: &MotorVector) -> Vec<f64> {
    (0..kind.motors()).map(|j| signed_sqrt(u[j])).collect()
}

/// `MotorSpeeds` at simulated time `t` for the inputs `u` (rpm²).
pub fn motor_speeds_msg(t: f64, kind: FrameKind, u: &MotorVector) -> msg::MotorSpeeds {
    msg::MotorSpeeds {
        header: header(t, BODY_FRAME),
        rpm: rpm_from_u(kind, u),
    }
}

/// Inputs u = ω² (rpm²) from speeds ω (rpm), validated: the length must be
/// 2p ([`ModelError::WrongLength`]), every entry finite, and negative speeds
/// are refused unless `allow_negative` (then −ω means u = −ω², the convention
/// of [`rpm_from_u`], for runs with `u_min < 0`).
pub fn u_from_rpm(
    kind: FrameKind,
    rpm: &[f64],
    allow_negative: bool,
) -> Result<MotorVector, ModelError> {
    if rpm.len() != kind.motors() {
        return Err(ModelError::WrongLength {
            what: "motor speeds (rpm)",
            got: rpm.len(),
            expected: kind.motors(),
            frame: kind.name(),
        });
    }
    let mut u = MotorVector::zeros();
    for (j, &w) in rpm.iter().enumerate().take(MAX_MOTORS) {
        if !w.is_finite() {
            return Err(ModelError::NotFinite {
                what: "motor speed (rpm)",
                value: w,
            });
        }
        if w < 0.0 && !allow_negative {
            return Err(ModelError::InvalidParameter {
                name: format!("rpm of motor {}", j + 1),
                reason: format!("a motor speed cannot be negative, got {w}"),
            });
        }
        u[j] = w * w.abs();
    }
    Ok(u)
}

/// [`u_from_rpm`] of a `MotorSpeeds` message.
pub fn u_from_motor_speeds(
    kind: FrameKind,
    m: &msg::MotorSpeeds,
    allow_negative: bool,
) -> Result<MotorVector, ModelError> {
    u_from_rpm(kind, &m.rpm, allow_negative)
}

// ---------------------------------------------------------------- allocation

/// The `fault_type` constant of an allocation: `NONE` for type I with no
/// failed motor, else `TYPE_I`, `TYPE_II` (Table 4.2) or `INFEASIBLE`.
pub fn fault_type_code(a: &Allocation) -> u8 {
    match a.fault_type {
        FaultType::TypeI if a.fault_set.is_empty() => msg::Allocation::NONE,
        FaultType::TypeI => msg::Allocation::TYPE_I,
        FaultType::TypeII => msg::Allocation::TYPE_II,
        FaultType::Infeasible => msg::Allocation::INFEASIBLE,
    }
}

/// A readable name of a `fault_type` constant.
pub fn fault_type_label(code: u8) -> &'static str {
    match code {
        msg::Allocation::NONE => "none",
        msg::Allocation::TYPE_I => "I",
        msg::Allocation::TYPE_II => "II",
        msg::Allocation::INFEASIBLE => "infeasible",
        _ => "unknown",
    }
}

/// The message of an allocation (Theorems 4–6) at simulated time `t`: frame,
/// failed motors, fault type, the flight state solved, feed-forward `rpm`
/// and `u` (length 2p, failed 0, zeros when infeasible), resulting ψ̈,
/// condition number (∞ when there is no system) and message.
pub fn allocation_msg(t: f64, a: &Allocation) -> msg::Allocation {
    msg::Allocation {
        header: header(t, BODY_FRAME),
        frame: a.vehicle.clone(),
        failed_motors: a.fault_set.failed_motors(),
        fault_type: fault_type_code(a),
        flight_state: flight_state_msg(&a.flight_state),
        rpm: a.rpm(),
        u: a.u_vec(),
        psi_ddot: a.psi_ddot,
        // 0 when there is no system (infeasible): no ∞ on the wire
        condition_number: Some(a.condition_number())
            .filter(|c| c.is_finite())
            .unwrap_or(0.0),
        message: a.message.clone(),
        // the steady spin with drag (0 when yaw is held, without drag, or none)
        psi_dot_equilibrium: a.psi_dot_equilibrium_or_zero(),
        operating_point: operating_point_code(a),
        // finite: 0 when a tilt direction is out of reach or infeasible
        tilt_margin: a.tilt_margin,
        degraded_motors: a.partial.degraded().iter().map(|d| d.0).collect(),
        effectiveness: a.partial.degraded().iter().map(|d| d.1).collect(),
        stuck_motors: a.partial.stuck().iter().map(|d| d.0).collect(),
        stuck_rpm: a.partial.stuck().iter().map(|d| d.1).collect(),
        ..msg::Allocation::default()
    }
}

/// The `operating_point` constant of an allocation: `OPERATING_POINT_MARGIN`
/// when the largest-margin null-space fallback gave `u`,
/// `OPERATING_POINT_TILT_MARGIN` when the static point with the largest tilt
/// margin did (docs/physics.md), else `OPERATING_POINT_THESIS` (the thesis's
/// Q rule, (5.1), or nothing feasible).
pub fn operating_point_code(a: &Allocation) -> u8 {
    match a.method {
        Some(Method::LargestMargin) => msg::Allocation::OPERATING_POINT_MARGIN,
        Some(Method::TiltMargin) => msg::Allocation::OPERATING_POINT_TILT_MARGIN,
        Some(Method::General) => msg::Allocation::OPERATING_POINT_GENERAL,
        Some(Method::ThesisQ) | None => msg::Allocation::OPERATING_POINT_THESIS,
    }
}

/// What an `Allocation` message was solved from: frame, fault set and flight
/// state, validated. The model's allocation is deterministic, so solving
/// these again gives the allocation the message carries (this is how the
/// stabilizer rebuilds it).
///
/// `vehicle` is the node's own described vehicle (its `vehicle` parameter),
/// None when it flies the thesis's frames: an allocation for a thesis frame
/// is taken only without one, an allocation for a described vehicle only
/// when it names the node's own (docs/vehicle.md).
pub fn allocation_inputs_from_msg(
    m: &msg::Allocation,
    vehicle: Option<&Frame>,
) -> Result<(FrameKind, FaultSet, FlightState, PartialInputs), ModelError> {
    let kind = match (m.frame.parse::<FrameKind>(), vehicle) {
        (Ok(kind), None) => kind,
        (Ok(kind), Some(v)) => {
            return Err(ModelError::InvalidParameter {
                name: "allocation".into(),
                reason: format!(
                    "it is for a {kind}, this node flies the vehicle '{}'",
                    v.wire_name()
                ),
            })
        }
        (Err(_), Some(v)) if v.wire_name() == m.frame => v.kind(),
        (Err(_), Some(v)) => {
            return Err(ModelError::InvalidParameter {
                name: "allocation".into(),
                reason: format!(
                    "it is for the vehicle '{}', this node flies '{}'",
                    m.frame,
                    v.wire_name()
                ),
            })
        }
        (Err(e), None) => {
            return Err(ModelError::InvalidParameter {
                name: "allocation".into(),
                reason: format!(
                    "it is for '{}', not one of the thesis's frames ({e}); give this node the vehicle's file as its vehicle parameter",
                    m.frame
                ),
            })
        }
    };
    let faults = fault_set_from_msg(
        kind,
        &msg::FaultSet {
            failed_motors: m.failed_motors.clone(),
            ..Default::default()
        },
    )?;
    let fs = flight_state_from_msg(&m.flight_state)?;
    let partial = PartialInputs::of(
        &m.degraded_motors,
        &m.effectiveness,
        &m.stuck_motors,
        &m.stuck_rpm,
    )?;
    Ok((kind, faults, fs, partial))
}

// ---------------------------------------------------------------- refusals

/// A refused input, as `Allocation` and `StabilizerStatus` carry it: what it
/// was (`input`, e.g. `flight_state {theta: 1.4, ...}`), why (`reason`),
/// when (`time`, simulated s), and the sentence said about it to people
/// (`text`: `/rosout` and the status `message`).
#[derive(Debug, Clone, PartialEq)]
pub struct Rejection {
    pub input: String,
    pub reason: String,
    pub time: f64,
    pub text: String,
}

impl Rejection {
    /// The `rejected_input`, `rejected_reason` and `rejected_stamp` fields.
    pub fn fields(&self) -> (String, String, Time) {
        (self.input.clone(), self.reason.clone(), stamp(self.time))
    }
}

// ---------------------------------------------------------------- stabilizer

/// `StabilizerStatus` of a designed gain (Theorem 7) at simulated time `t`:
/// controllable, the rank, K restricted to the remaining motors and the
/// loop's states ([`Gain::reduced`], row-major), the closed-loop poles of
/// `F − G K`, whether the last command saturated, and a message.
pub fn stabilizer_status_msg(
    t: f64,
    active: bool,
    gain: &Gain,
    saturated: bool,
    message: &str,
) -> msg::StabilizerStatus {
    let (rows, cols, k) = gain.reduced();
    msg::StabilizerStatus {
        header: header(t, BODY_FRAME),
        active,
        controllable: true,
        controllability_rank: u8::try_from(gain.rank).unwrap_or(u8::MAX),
        gain: k,
        gain_rows: rows as u32,
        gain_cols: cols as u32,
        closed_loop_poles_real: gain.poles.iter().map(|p| p.re).collect(),
        closed_loop_poles_imag: gain.poles.iter().map(|p| p.im).collect(),
        saturated,
        message: message.to_string(),
        ..msg::StabilizerStatus::default()
    }
}

/// `StabilizerStatus` when no gain could be designed (uncontrollable,
/// infeasible allocation, bad parameters): `controllable` false, the rank if
/// known, no gain, no poles, and why.
pub fn stabilizer_failure_msg(
    t: f64,
    active: bool,
    rank: Option<usize>,
    message: &str,
) -> msg::StabilizerStatus {
    msg::StabilizerStatus {
        header: header(t, BODY_FRAME),
        active,
        controllable: false,
        controllability_rank: rank.map_or(0, |r| u8::try_from(r).unwrap_or(u8::MAX)),
        message: message.to_string(),
        ..msg::StabilizerStatus::default()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::{kinematics::b_matrix, scenario, Allocator, Dynamics, StabilizerConfig};

    fn rotate(q: &Quaternion, v: [f64; 3]) -> [f64; 3] {
        // v' = q v q*
        let (w, x, y, z) = (q.w, q.x, q.y, q.z);
        let r = [
            [
                1.0 - 2.0 * (y * y + z * z),
                2.0 * (x * y - w * z),
                2.0 * (x * z + w * y),
            ],
            [
                2.0 * (x * y + w * z),
                1.0 - 2.0 * (x * x + z * z),
                2.0 * (y * z - w * x),
            ],
            [
                2.0 * (x * z - w * y),
                2.0 * (y * z + w * x),
                1.0 - 2.0 * (x * x + y * y),
            ],
        ];
        [0, 1, 2].map(|i| (0..3).map(|k| r[i][k] * v[k]).sum())
    }

    #[test]
    fn quaternion_is_b_of_2_6() {
        let x = [0.7, -0.3, 0.2];
        let q = attitude_quaternion(&x);
        let b = b_matrix(&nalgebra::Vector3::from(x));
        for e in [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0]] {
            let r = rotate(&q, e);
            for i in 0..3 {
                let bv: f64 = (0..3).map(|k| b[(i, k)] * e[k]).sum();
                assert!((r[i] - bv).abs() < 1e-12, "{r:?} vs B e");
            }
        }
    }

    #[test]
    fn state_round_trip_and_validation() {
        let st = State {
            x: [0.1, 0.2, -0.3],
            xdot: [1.0, 2.0, 3.0],
            r: [4.0, 5.0, 6.0],
            rdot: [7.0, 8.0, 9.0],
        };
        let m = state_msg(1.25, &st, &[1.0, 2.0, 3.0, 4.0]);
        assert_eq!(m.header.frame_id, "world");
        // the quaternion and body rates of the same Euler state: Ω = E(η) ẋ (2.15)
        assert_eq!(m.orientation, attitude_quaternion(&st.x));
        let e = multirotor_model::kinematics::body_rate_matrix(st.x[1], st.x[2]);
        let omega = e * nalgebra::Vector3::from(st.xdot);
        for (got, want) in [m.body_rates.x, m.body_rates.y, m.body_rates.z]
            .iter()
            .zip(omega.iter())
        {
            assert!(
                (got - want).abs() < 1e-12,
                "{:?} vs {omega:?}",
                m.body_rates
            );
        }
        assert!(!m.on_ground && m.impact_speed == 0.0);
        assert_eq!(m.header.stamp.sec, 1);
        assert_eq!(m.header.stamp.nanosec, 250_000_000);
        let (t, v) = state_from_msg(&m).unwrap();
        assert_eq!(t, 1.25);
        assert_eq!(v, st.to_vector());
        let mut bad = m.clone();
        bad.theta = std::f64::consts::FRAC_PI_2;
        assert!(matches!(
            state_from_msg(&bad),
            Err(ModelError::SingularAttitude { .. })
        ));
        bad.theta = f64::NAN;
        assert!(state_from_msg(&bad).is_err());
        let tf = tf_msg(1.25, &st);
        assert_eq!(tf.transforms[0].child_frame_id, "base_link");
        assert_eq!(tf.transforms[0].header.frame_id, "world");
        assert_eq!(pose_msg(0.0, &st).pose.position.z, 6.0);
        assert_eq!(clock_msg(2.5).clock.sec, 2);
    }

    #[test]
    fn frame_ids_carry_the_namespace_world_is_shared() {
        assert_eq!(frame_prefix("/"), "");
        assert_eq!(frame_prefix(""), "");
        assert_eq!(frame_prefix("/uav1"), "uav1/");
        assert_eq!(frame_prefix("/fleet/uav2/"), "fleet/uav2/");
        let st = State::at_rest([0.0; 3], [1.0, 2.0, 3.0]);
        let mut tf = tf_msg(0.5, &st);
        prefix_tf_frames(&mut tf, &frame_prefix("/uav1"));
        assert_eq!(tf.transforms[0].header.frame_id, "world");
        assert_eq!(tf.transforms[0].child_frame_id, "uav1/base_link");
        // idempotent, and nothing changes without a namespace
        prefix_tf_frames(&mut tf, "uav1/");
        assert_eq!(tf.transforms[0].child_frame_id, "uav1/base_link");
        let mut plain = tf_msg(0.5, &st);
        prefix_tf_frames(&mut plain, &frame_prefix("/"));
        assert_eq!(plain.transforms[0].child_frame_id, "base_link");
        let frame = Frame::thesis(FrameKind::Hexa);
        let f = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let mut m = markers_msg(0.5, &frame, &[0.0; 6], &f);
        prefix_marker_frames(&mut m, "uav1/");
        assert!(m
            .markers
            .iter()
            .all(|x| x.header.frame_id == "uav1/base_link"));
    }

    #[test]
    fn robot_description_has_a_link_per_rotor_and_carries_the_vehicle_file() {
        let frame = multirotor_model::vehicle::load("hexa").unwrap();
        let file = "name: a & <b>\nmass: 2.0\n";
        let urdf = robot_description(&frame, "uav1/", file);
        assert_eq!(urdf.matches("<link name=\"uav1/rotor_").count(), 6);
        assert!(urdf.contains("<link name=\"uav1/base_link\">"));
        assert_eq!(vehicle_file_of_urdf(&urdf).as_deref(), Some(file));
        let tf = rotor_static_tf(&frame, "uav1/");
        assert_eq!(tf.transforms.len(), 6);
        // motor 1 of the thesis's hexa is on −E1
        assert!((tf.transforms[0].transform.translation.x + 0.365).abs() < 1e-12);
        // a tilted axis: the rotor frame's z is the axis
        for axis in [
            [0.0, 0.0, 1.0],
            [0.3, 0.0, 0.954],
            [0.0, -0.2, 0.98],
            [0.1, 0.2, 0.97],
        ] {
            let n: f64 = axis[0] * axis[0] + axis[1] * axis[1] + axis[2] * axis[2];
            let a = [axis[0] / n.sqrt(), axis[1] / n.sqrt(), axis[2] / n.sqrt()];
            let (roll, pitch) = axis_rpy(a);
            let z = rotate(&rpy_quaternion(roll, pitch), [0.0, 0.0, 1.0]);
            for k in 0..3 {
                assert!((z[k] - a[k]).abs() < 1e-12, "{a:?} -> {z:?}");
            }
        }
    }

    #[test]
    fn motor_speeds() {
        let u = u_from_rpm(FrameKind::Quad, &[1.0, 2.0, 3.0, 4.0], false).unwrap();
        assert_eq!(u[3], 16.0);
        assert_eq!(u[4], 0.0);
        assert!(matches!(
            u_from_rpm(FrameKind::Hexa, &[1.0; 4], false),
            Err(ModelError::WrongLength {
                got: 4,
                expected: 6,
                ..
            })
        ));
        assert!(u_from_rpm(FrameKind::Quad, &[1.0, f64::NAN, 1.0, 1.0], false).is_err());
        assert!(u_from_rpm(FrameKind::Quad, &[1.0, -1.0, 1.0, 1.0], false).is_err());
        let u = u_from_rpm(FrameKind::Quad, &[1.0, -2.0, 1.0, 1.0], true).unwrap();
        assert_eq!(u[1], -4.0);
        assert_eq!(rpm_from_u(FrameKind::Quad, &u), vec![1.0, -2.0, 1.0, 1.0]);
        let m = motor_speeds_msg(0.5, FrameKind::Quad, &u);
        assert_eq!(m.rpm.len(), 4);
    }

    #[test]
    fn faults_and_flight_state() {
        let hexa = |failed: Vec<u8>| {
            fault_set_from_msg(
                FrameKind::Hexa,
                &msg::FaultSet {
                    failed_motors: failed,
                    ..Default::default()
                },
            )
        };
        let f = hexa(vec![4, 1]).unwrap();
        assert_eq!(fault_set_msg(&f).failed_motors, vec![1, 4]);
        let e = hexa(vec![1, 1, 4]).unwrap_err().to_string();
        assert!(e.contains("motor 1 listed more than once"), "{e}");
        assert!(hexa(vec![1, 2, 3]).is_ok());
        // a fact beyond the thesis's n ≤ 3, up to every motor
        assert_eq!(hexa(vec![1, 2, 3, 4]).unwrap().count(), 4);
        assert_eq!(hexa(vec![1, 2, 3, 4, 5, 6]).unwrap().count(), 6);
        assert!(hexa(vec![0]).is_err());
        for (phi, c, ok) in [
            (1.5, 0.0, true),
            (1.571, 0.0, false),
            (-2.0, 0.0, false),
            (0.0, 99.0, true),
            (0.0, -101.0, false),
        ] {
            let m = msg::FlightState {
                phi,
                c,
                ..Default::default()
            };
            assert_eq!(flight_state_from_msg(&m).is_ok(), ok, "{m:?}");
        }
        // no system at all (quad {1,2}): condition number 0, nothing infinite
        let a = multirotor_model::Allocator::new(
            Frame::thesis(FrameKind::Quad),
            FaultSet::new(FrameKind::Quad, &[1, 2]).unwrap(),
        )
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
        assert!(a.condition_number().is_infinite());
        let m = allocation_msg(0.0, &a);
        assert_eq!(m.fault_type, msg::Allocation::INFEASIBLE);
        assert_eq!(m.condition_number, 0.0);
        assert!(m.u.iter().chain(&m.rpm).all(|x| x.is_finite()));
        // θ beyond π/2 is refused too, not only where cos θ vanishes
        assert!(flight_state_from_msg(&msg::FlightState {
            theta: 3.0,
            ..Default::default()
        })
        .is_err());
        assert!(matches!(
            fault_set_from_msg(
                FrameKind::Quad,
                &msg::FaultSet {
                    failed_motors: vec![5],
                    ..Default::default()
                }
            ),
            Err(ModelError::UnknownMotor { motor: 5, .. })
        ));
        let fs = FlightState {
            theta: 0.0873,
            ..FlightState::hover()
        };
        assert_eq!(flight_state_from_msg(&flight_state_msg(&fs)).unwrap(), fs);
        let bad = msg::FlightState {
            theta: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        };
        assert!(flight_state_from_msg(&bad).is_err());
        let w = wrench_from_msg(&WrenchMsg {
            torque: Vector3::new(0.1, 0.0, 0.0),
            ..Default::default()
        })
        .unwrap();
        assert_eq!(w.torque[0], 0.1);
        assert_eq!(wrench_msg(&w).torque.x, 0.1);
        assert!(wrench_from_msg(&WrenchMsg {
            force: Vector3::new(f64::INFINITY, 0.0, 0.0),
            ..Default::default()
        })
        .is_err());
    }

    #[test]
    fn allocation_and_status() {
        let frame = Frame::thesis(FrameKind::Hexa);
        let none = Allocator::new(frame.clone(), FaultSet::none(FrameKind::Hexa))
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        assert_eq!(allocation_msg(0.0, &none).fault_type, msg::Allocation::NONE);
        let faults = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let a = Allocator::new(frame.clone(), faults)
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        let m = allocation_msg(0.5, &a);
        assert_eq!(m.fault_type, msg::Allocation::TYPE_I);
        assert_eq!(m.frame, "hexa");
        assert_eq!(m.failed_motors, vec![1]);
        assert_eq!(m.rpm.len(), 6);
        assert_eq!(m.u.len(), 6);
        assert_eq!(m.rpm[0], 0.0);
        assert!((m.rpm[1] - 5233.8205).abs() < 1e-3, "{:?}", m.rpm);
        assert!(m.condition_number.is_finite());
        let (kind, f2, fs, partial) = allocation_inputs_from_msg(&m, None).unwrap();
        assert_eq!(
            (kind, f2, fs),
            (FrameKind::Hexa, faults, FlightState::hover())
        );
        assert_eq!(partial, PartialInputs::default());

        let quad = Allocator::new(
            Frame::thesis(FrameKind::Quad),
            FaultSet::new(FrameKind::Quad, &[2]).unwrap(),
        )
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
        assert_eq!(
            allocation_msg(0.0, &quad).fault_type,
            msg::Allocation::TYPE_II
        );

        let d = Dynamics::new(frame, faults).unwrap();
        let law = scenario::stabilizer_for(&d, &a, &StabilizerConfig::default()).unwrap();
        let s = stabilizer_status_msg(0.5, true, &law.gain, false, "ok");
        assert!(s.controllable);
        assert_eq!(s.gain_rows, 5);
        assert_eq!(s.gain.len() as u32, s.gain_rows * s.gain_cols);
        assert_eq!(
            s.closed_loop_poles_real.len(),
            s.closed_loop_poles_imag.len()
        );
        let f = stabilizer_failure_msg(0.0, true, Some(4), "uncontrollable");
        assert!(!f.controllable);
        assert_eq!(f.controllability_rank, 4);
    }

    /// The octo's single failures: one of them needs the largest-margin
    /// operating point (the Q rule gives u < 0), the others are the thesis's.
    #[test]
    fn operating_point_kind() {
        let mut kinds = Vec::new();
        for f in FaultSet::all_in_thesis(FrameKind::Octo)
            .into_iter()
            .filter(|f| f.failed_motors().len() == 1)
        {
            let a = Allocator::new(Frame::thesis(FrameKind::Octo), f)
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            let m = allocation_msg(0.0, &a);
            let margin = a.method == Some(Method::LargestMargin);
            assert_eq!(
                m.operating_point == msg::Allocation::OPERATING_POINT_MARGIN,
                margin,
                "{}",
                f.label()
            );
            assert_eq!(m.psi_dot_equilibrium, 0.0);
            assert!(m.rejected_input.is_empty() && m.rejected_reason.is_empty());
            kinds.push(m.operating_point);
        }
        assert_eq!(kinds.len(), 8);
        let margin = kinds
            .iter()
            .filter(|&&k| k == msg::Allocation::OPERATING_POINT_MARGIN)
            .count();
        assert_eq!(margin, 1, "{kinds:?}");
    }

    #[test]
    fn markers() {
        let frame = Frame::thesis(FrameKind::Hexa);
        let faults = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let m = markers_msg(
            0.0,
            &frame,
            &[0.0, 5000.0, 5000.0, 0.0, 5000.0, 5000.0],
            &faults,
        );
        assert_eq!(m.markers.len(), 7);
        assert_eq!(m.markers[0].points.len(), 12);
        assert_eq!(m.markers[1].id, 1);
        assert_eq!(m.markers[1].color.r, 1.0);
        assert_eq!(m.markers[1].color.g, 0.0);
        assert_eq!(m.markers[1].header.frame_id, "base_link");
        assert_ne!(m.markers[2].color.g, 0.0);
    }

    #[test]
    fn partial_faults_cross_the_wire_and_bad_ones_are_refused() {
        let hexa = Frame::physical(FrameKind::Hexa);
        let f = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let p = PartialFaults::new(&hexa, &f, &[(3, 0.6)], &[(2, 5130.0)]).unwrap();
        let m = faults_msg(&f, &p);
        assert_eq!(m.degraded_motors, vec![3]);
        assert_eq!(m.stuck_rpm, vec![5130.0]);
        assert_eq!(faults_from_msg(&hexa, &m).unwrap(), (f, p.clone()));
        let a =
            multirotor_model::partial::allocate(&hexa, f, &p, &FlightState::hover(), None).unwrap();
        let am = allocation_msg(0.0, &a);
        assert_eq!(
            (am.degraded_motors.clone(), am.effectiveness.clone()),
            (vec![3], vec![0.6])
        );
        let (_, _, _, back) = allocation_inputs_from_msg(&am, None).unwrap();
        assert_eq!(back.validate(&hexa, &f).unwrap(), p);
        let refused = |m: msg::FaultSet| faults_from_msg(&hexa, &m).unwrap_err().to_string();
        let mut bad = m.clone();
        bad.effectiveness.push(0.5);
        assert!(refused(bad).contains("give one effectiveness per motor"));
        let mut bad = m.clone();
        bad.degraded_motors = vec![1];
        assert!(refused(bad).contains("already failed"));
        let mut bad = m.clone();
        bad.effectiveness = vec![1.5];
        assert!(refused(bad).contains("(0, 1)"));
        let mut bad = m;
        bad.stuck_motors = vec![9];
        assert!(refused(bad).contains("does not exist"));
    }
}
