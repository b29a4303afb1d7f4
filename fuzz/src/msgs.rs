//! Target `msgs`: CDR decoding of every message type the nodes, the
//! launcher and the bag tools decode, then what the nodes do with it.
//!
//! Every input is one serialized message (encapsulation header + CDR body)
//! of one type: a valid encoding of a typical or randomly filled message,
//! mutated ([`crate::mutate::mutate_cdr`]: bit flips, truncation, junk,
//! length fields set to 0xFFFFFFFF and other corner cases, NaN/∞ doubles,
//! other representation ids), or plain random bytes. It is decoded
//!
//! 1. as the nodes' subscriptions do (ros2-client's `Subscription<M>` is
//!    RustDDS's `SimpleDataReaderCdr<M>`): `SerializedPayload::from_bytes`,
//!    the representation id checked against
//!    `CDRDeserializerAdapter::<M>::supported_encodings()`, then
//!    `CDRDeserializerAdapter::<M>::from_bytes`;
//! 2. as the bag tools do: [`multirotor_msgs::from_cdr_bytes`] (play, plot,
//!    the typed bag reader), and [`multirotor_bag::dds::stamp_ns`] (the
//!    recorder reads the stamp of every raw message);
//!
//! and checked: for plain CDR both decoders agree, and a decoded message
//! encodes and decodes to itself. A decoded message then goes through the
//! conversions and the message handlers of the nodes that subscribe to it.

use multirotor_bag::dds::stamp_ns;
use multirotor_model::{Allocator, FaultSet, FlightState, Frame, FrameKind, State};
use multirotor_msgs::{
    from_cdr_bytes, geometry_msgs, msg, rosgraph_msgs, sensor_msgs, std_msgs, tf2_msgs,
    to_cdr_bytes, visualization_msgs, RosMessage,
};
use multirotor_ros::{convert, ParamValues, Parameters};
use rustdds::{
    bytes::Bytes,
    no_key::{DefaultDecoder, DeserializerAdapter},
    CDRDeserializerAdapter, SerializedPayload,
};

use crate::{
    mutate::{hex, mutate_cdr},
    nodes,
    rng::Rng,
    Target, FAILURE,
};

/// Decode as a node's subscription does (RustDDS `SimpleDataReaderCdr<M>`).
pub fn node_decode<M: RosMessage>(bytes: &[u8]) -> Result<M, String> {
    let payload = SerializedPayload::from_bytes(&Bytes::copy_from_slice(bytes))
        .map_err(|e| format!("payload: {e}"))?;
    let rep = payload.representation_identifier;
    if !<CDRDeserializerAdapter<M> as DeserializerAdapter<M>>::supported_encodings().contains(&rep)
    {
        return Err(format!("unsupported representation {rep:?}"));
    }
    <CDRDeserializerAdapter<M> as DeserializerAdapter<M>>::from_bytes_with(
        &payload.value,
        rep,
        <CDRDeserializerAdapter<M> as DefaultDecoder<M>>::DECODER,
    )
    .map_err(|e| format!("decode: {e}"))
}

/// One message type: its name, valid encodings to mutate, a generator of
/// randomly filled messages, and the check.
struct MsgType {
    name: &'static str,
    seeds: Vec<Vec<u8>>,
    random: fn(&mut Rng) -> Vec<u8>,
    check: fn(&mut Nodes, &[u8]) -> Result<(), String>,
}

fn enc<M: RosMessage>(m: &M) -> Vec<u8> {
    // encoding our own types cannot fail: fixed layout, no maps
    to_cdr_bytes(m).unwrap_or_default()
}

/// Both decode paths, their agreement and the round trip; then `consume`.
fn check<M: RosMessage>(
    nodes: &mut Nodes,
    bytes: &[u8],
    consume: fn(&mut Nodes, &M) -> Result<(), String>,
) -> Result<(), String> {
    let via_node = node_decode::<M>(bytes);
    let via_bag = from_cdr_bytes::<M>(bytes);
    // the recorder stamps every raw message it receives
    let _ = stamp_ns(M::TYPE_NAME, bytes);
    let plain_cdr = bytes.len() >= 4 && bytes[0] == 0 && bytes[1] <= 1;
    if plain_cdr {
        match (&via_node, &via_bag) {
            (Ok(a), Ok(b)) if enc(a) != enc(b) => {
                return Err(format!(
                    "{FAILURE}{}: the node and bag decoders disagree",
                    M::TYPE_NAME
                ))
            }
            (Ok(_), Err(e)) => {
                return Err(format!(
                    "{FAILURE}{}: the node decoder accepts, the bag decoder refuses ({e})",
                    M::TYPE_NAME
                ))
            }
            (Err(e), Ok(_)) => {
                return Err(format!(
                    "{FAILURE}{}: the bag decoder accepts, the node decoder refuses ({e})",
                    M::TYPE_NAME
                ))
            }
            _ => {}
        }
    }
    let m = via_node?;
    let again = enc(&m);
    match from_cdr_bytes::<M>(&again) {
        Ok(m2) if enc(&m2) == again => {}
        _ => {
            return Err(format!(
                "{FAILURE}{}: a decoded message does not survive encode + decode",
                M::TYPE_NAME
            ))
        }
    }
    consume(nodes, &m)
}

/// Node state the handlers run on: built once (a hexa at hover, default
/// parameters), cloned or rebuilt per input where a handler changes it.
pub struct Nodes {
    allocator_frame: Frame,
    plant_params: nodes::plant::PlantParams,
    stabilizer_params: nodes::stabilizer::StabilizerParams,
    /// A stabilizer with a law for the hover allocation (for `state`).
    ready: nodes::stabilizer::Stabilizer,
    hover_allocation: msg::Allocation,
    /// Inputs seen, to run the costly handlers on a share of them.
    count: u64,
}

impl Nodes {
    fn new() -> Nodes {
        let plant_params = nodes::plant::PlantParams::from_values(&ParamValues::defaults::<
            nodes::plant::PlantParams,
        >())
        .expect("the plant's default parameters are valid");
        let stabilizer_params =
            nodes::stabilizer::StabilizerParams::from_values(&ParamValues::defaults::<
                nodes::stabilizer::StabilizerParams,
            >())
            .expect("the stabilizer's default parameters are valid");
        let allocator = nodes::allocator::AllocatorState::new(Frame::thesis(FrameKind::Hexa))
            .expect("the hexa hovers");
        let hover_allocation = allocator.allocation().clone();
        let mut ready = nodes::stabilizer::Stabilizer::new(stabilizer_params.clone());
        ready
            .on_allocation(&hover_allocation)
            .expect("the stabilizer takes the hover allocation");
        Nodes {
            allocator_frame: Frame::thesis(FrameKind::Hexa),
            plant_params,
            stabilizer_params,
            ready,
            hover_allocation,
            count: 0,
        }
    }

    fn plant(&self) -> Result<nodes::plant::Sim, String> {
        nodes::plant::Sim::new(&self.plant_params).map_err(|e| e.to_string())
    }

    fn allocator(&self) -> Result<nodes::allocator::AllocatorState, String> {
        nodes::allocator::AllocatorState::new(self.allocator_frame.clone())
            .map_err(|e| e.to_string())
    }

    /// True on one input in `n`.
    fn share(&self, n: u64) -> bool {
        self.count.is_multiple_of(n)
    }
}

fn refused(ok: bool, what: &str) -> Result<(), String> {
    if ok {
        Ok(())
    } else {
        Err(format!("{what} refused"))
    }
}

fn use_fault_set(n: &mut Nodes, m: &msg::FaultSet) -> Result<(), String> {
    for kind in FrameKind::ALL {
        let _ = convert::fault_set_from_msg(kind, m);
    }
    // the plant stops the motors, the allocator solves again
    let mut sim = n.plant()?;
    let taken = sim.set_faults(m);
    sim.advance();
    let _ = sim.state_msg();
    let mut alloc = n.allocator()?;
    let solved = alloc.on_fault_set(m);
    if n.share(4) && solved {
        // and the stabilizer designs a law for the new allocation
        let mut s = nodes::stabilizer::Stabilizer::new(n.stabilizer_params.clone());
        let _ = s.on_allocation(alloc.allocation());
        let _ = s.status();
    }
    refused(taken && solved, "fault set")
}

fn use_flight_state(n: &mut Nodes, m: &msg::FlightState) -> Result<(), String> {
    let fs = convert::flight_state_from_msg(m).map_err(|e| e.to_string())?;
    let mut alloc = n.allocator()?;
    let taken = alloc.on_flight_state(m);
    let _ = convert::flight_state_msg(&fs);
    refused(taken, "flight state")
}

fn use_motor_speeds(n: &mut Nodes, m: &msg::MotorSpeeds) -> Result<(), String> {
    for kind in FrameKind::ALL {
        let _ = convert::u_from_motor_speeds(kind, m, false);
        let _ = convert::u_from_motor_speeds(kind, m, true);
    }
    let mut sim = n.plant()?;
    let taken = sim.set_command(m);
    for _ in 0..3 {
        sim.advance();
    }
    let _ = sim.state_msg();
    refused(taken, "motor command")
}

fn use_state(n: &mut Nodes, m: &msg::MultirotorState) -> Result<(), String> {
    let r = convert::state_from_msg(m);
    // the stabilizer answers every state with a command
    let answered = n.ready.on_state(m);
    let _ = n.ready.status();
    if answered.is_none() {
        // a refused state must not leave the shared stabilizer worse off
        n.ready = nodes::stabilizer::Stabilizer::new(n.stabilizer_params.clone());
        let _ = n.ready.on_allocation(&n.hover_allocation);
    }
    r.map(|_| ()).map_err(|e| e.to_string())
}

fn use_allocation(n: &mut Nodes, m: &msg::Allocation) -> Result<(), String> {
    let r = convert::allocation_inputs_from_msg(m, None);
    let _ = convert::fault_type_label(m.fault_type);
    if r.is_ok() || n.share(8) {
        let mut s = nodes::stabilizer::Stabilizer::new(n.stabilizer_params.clone());
        let _ = s.on_allocation(m);
        let _ = s.status();
        let st = msg::MultirotorState {
            rpm: m.rpm.clone(),
            ..Default::default()
        };
        let _ = s.on_state(&st);
    }
    r.map(|_| ()).map_err(|e| e.to_string())
}

fn use_status(_: &mut Nodes, m: &msg::StabilizerStatus) -> Result<(), String> {
    // the launcher reads these fields; nothing else consumes the status
    let _ = (m.controllable, m.gain_rows, m.message.len());
    Ok(())
}

fn use_wrench(n: &mut Nodes, m: &geometry_msgs::Wrench) -> Result<(), String> {
    let r = convert::wrench_from_msg(m);
    let mut sim = n.plant()?;
    let taken = sim.set_wrench(m);
    sim.advance();
    let _ = sim.state_msg();
    r.map(|_| ()).map_err(|e| e.to_string())?;
    refused(taken, "wrench")
}

fn use_clock(_: &mut Nodes, m: &rosgraph_msgs::Clock) -> Result<(), String> {
    // the allocator stamps allocations with it
    let t = m.clock.as_secs_f64();
    let _ = convert::stamp(t);
    Ok(())
}

fn use_nothing<M>(_: &mut Nodes, _: &M) -> Result<(), String> {
    Ok(())
}

fn seeds_of<M: RosMessage>(msgs: Vec<M>) -> Vec<Vec<u8>> {
    let mut out: Vec<Vec<u8>> = msgs.iter().map(enc).collect();
    out.push(enc(&M::default()));
    // the same in big-endian CDR, which decoders must accept too
    let be: Vec<Vec<u8>> = msgs
        .iter()
        .filter_map(|m| {
            let body = rustdds::serialization::to_vec::<M, byteorder::BigEndian>(m).ok()?;
            let mut v = vec![0, 0, 0, 0];
            v.extend(body);
            Some(v)
        })
        .collect();
    out.extend(be);
    out
}

fn random_floats(rng: &mut Rng, n: usize) -> Vec<f64> {
    (0..n).map(|_| rng.f64()).collect()
}

fn random_len(rng: &mut Rng) -> usize {
    if rng.chance(0.7) {
        *rng.pick(&[4, 6, 8])
    } else {
        rng.below(40)
    }
}

fn random_header(rng: &mut Rng) -> std_msgs::Header {
    std_msgs::Header {
        stamp: multirotor_msgs::builtin_interfaces::Time {
            sec: rng.next_u64() as i32,
            nanosec: rng.u32(),
        },
        frame_id: rng.string(),
    }
}

fn random_flight_state(rng: &mut Rng) -> msg::FlightState {
    let mut f = || if rng.chance(0.5) { 0.0 } else { rng.f64() };
    msg::FlightState {
        theta: f(),
        phi: f(),
        psi_ddot: f(),
        theta_ddot: f(),
        phi_ddot: f(),
        c: f(),
    }
}

fn random_motors(rng: &mut Rng) -> Vec<u8> {
    let n = if rng.chance(0.9) {
        rng.below(5)
    } else {
        rng.below(300)
    };
    (0..n)
        .map(|_| {
            if rng.chance(0.8) {
                rng.below(10) as u8
            } else {
                rng.next_u64() as u8
            }
        })
        .collect()
}

fn typical_states() -> Vec<State> {
    vec![
        State::default(),
        State {
            x: [0.3, -0.2, 0.1],
            xdot: [1.0, -2.0, 0.5],
            r: [1.0, 2.0, 3.0],
            rdot: [0.1, 0.0, -0.3],
        },
    ]
}

fn typical_allocations() -> Vec<msg::Allocation> {
    let mut out = Vec::new();
    for kind in FrameKind::ALL {
        for failed in [&[][..], &[1][..], &[1, 2][..], &[2, 5, 8][..]] {
            let Ok(faults) = FaultSet::new(kind, failed) else {
                continue;
            };
            let Ok(a) = Allocator::new(Frame::thesis(kind), faults) else {
                continue;
            };
            for fs in [
                FlightState::hover(),
                FlightState {
                    theta: 0.1,
                    psi_ddot: 0.5,
                    ..FlightState::hover()
                },
            ] {
                if let Ok(sol) = a.solve(&fs) {
                    out.push(convert::allocation_msg(0.25, &sol));
                }
            }
        }
    }
    out
}

fn types() -> Vec<MsgType> {
    let hexa = Frame::thesis(FrameKind::Hexa);
    let hover_u = multirotor_model::MotorVector::from_element(hexa.hover_u());
    vec![
        MsgType {
            name: "FaultSet",
            seeds: seeds_of(vec![
                msg::FaultSet {
                    failed_motors: vec![1],
                    ..Default::default()
                },
                msg::FaultSet {
                    failed_motors: vec![1, 3],
                    ..Default::default()
                },
                msg::FaultSet {
                    failed_motors: vec![2, 5, 8],
                    ..Default::default()
                },
                msg::FaultSet {
                    failed_motors: vec![1],
                    degraded_motors: vec![3],
                    effectiveness: vec![0.6],
                    stuck_motors: vec![2],
                    stuck_rpm: vec![5130.0],
                },
            ]),
            random: |rng| {
                let degraded_motors = random_motors(rng);
                let stuck_motors = random_motors(rng);
                let (a, b) = (random_len(rng), random_len(rng));
                enc(&msg::FaultSet {
                    failed_motors: random_motors(rng),
                    effectiveness: random_floats(rng, a.min(degraded_motors.len() + 1)),
                    degraded_motors,
                    stuck_rpm: random_floats(rng, b.min(stuck_motors.len() + 1)),
                    stuck_motors,
                })
            },
            check: |n, b| check::<msg::FaultSet>(n, b, use_fault_set),
        },
        MsgType {
            name: "FlightState",
            seeds: seeds_of(vec![
                convert::flight_state_msg(&FlightState::hover()),
                msg::FlightState {
                    theta: 0.1,
                    phi: -0.1,
                    psi_ddot: 0.5,
                    theta_ddot: 0.0,
                    phi_ddot: 0.0,
                    c: 0.2,
                },
            ]),
            random: |rng| enc(&random_flight_state(rng)),
            check: |n, b| check::<msg::FlightState>(n, b, use_flight_state),
        },
        MsgType {
            name: "MotorSpeeds",
            seeds: seeds_of(
                FrameKind::ALL
                    .iter()
                    .map(|&k| convert::motor_speeds_msg(0.5, k, &hover_u))
                    .collect(),
            ),
            random: |rng| {
                let n = random_len(rng);
                enc(&msg::MotorSpeeds {
                    header: random_header(rng),
                    rpm: if rng.chance(0.5) {
                        (0..n).map(|_| 3000.0 + rng.unit() * 2000.0).collect()
                    } else {
                        random_floats(rng, n)
                    },
                })
            },
            check: |n, b| check::<msg::MotorSpeeds>(n, b, use_motor_speeds),
        },
        MsgType {
            name: "MultirotorState",
            seeds: seeds_of(
                typical_states()
                    .iter()
                    .map(|s| convert::state_msg(1.5, s, &[4000.0; 6]))
                    .collect(),
            ),
            random: |rng| {
                let mut f = || {
                    if rng.chance(0.6) {
                        (rng.unit() - 0.5) * 0.2
                    } else {
                        rng.f64()
                    }
                };
                let mut m = msg::MultirotorState {
                    psi: f(),
                    theta: f(),
                    phi: f(),
                    psi_dot: f(),
                    theta_dot: f(),
                    phi_dot: f(),
                    position: geometry_msgs::Point::new(f(), f(), f()),
                    velocity: geometry_msgs::Vector3::new(f(), f(), f()),
                    ..Default::default()
                };
                m.header = random_header(rng);
                let n = random_len(rng);
                m.rpm = random_floats(rng, n);
                enc(&m)
            },
            check: |n, b| check::<msg::MultirotorState>(n, b, use_state),
        },
        MsgType {
            name: "Allocation",
            seeds: seeds_of(typical_allocations()),
            random: |rng| {
                let n = random_len(rng);
                let frame = if rng.chance(0.8) {
                    rng.pick(&["quad", "hexa", "octo"]).to_string()
                } else {
                    rng.string()
                };
                enc(&msg::Allocation {
                    header: random_header(rng),
                    frame,
                    failed_motors: random_motors(rng),
                    fault_type: rng.below(6) as u8,
                    flight_state: random_flight_state(rng),
                    rpm: random_floats(rng, n),
                    u: random_floats(rng, n),
                    psi_ddot: rng.f64(),
                    condition_number: rng.f64(),
                    message: rng.string(),
                    psi_dot_equilibrium: rng.f64(),
                    operating_point: rng.below(4) as u8,
                    rejected_input: rng.string(),
                    rejected_reason: rng.string(),
                    rejected_stamp: random_header(rng).stamp,
                    tilt_margin: rng.f64(),
                    degraded_motors: random_motors(rng),
                    effectiveness: {
                        let k = rng.below(3);
                        random_floats(rng, k)
                    },
                    stuck_motors: random_motors(rng),
                    stuck_rpm: {
                        let k = rng.below(3);
                        random_floats(rng, k)
                    },
                })
            },
            check: |n, b| check::<msg::Allocation>(n, b, use_allocation),
        },
        MsgType {
            name: "StabilizerStatus",
            seeds: seeds_of(vec![msg::StabilizerStatus {
                active: true,
                controllable: true,
                controllability_rank: 8,
                gain: vec![0.5; 48],
                gain_rows: 6,
                gain_cols: 8,
                closed_loop_poles_real: vec![-10.0; 8],
                closed_loop_poles_imag: vec![0.0; 8],
                message: "ok".into(),
                ..Default::default()
            }]),
            random: |rng| {
                let n = rng.below(64);
                enc(&msg::StabilizerStatus {
                    header: random_header(rng),
                    active: rng.chance(0.5),
                    controllable: rng.chance(0.5),
                    controllability_rank: rng.next_u64() as u8,
                    gain: random_floats(rng, n),
                    gain_rows: rng.u32(),
                    gain_cols: rng.u32(),
                    closed_loop_poles_real: random_floats(rng, n / 4),
                    closed_loop_poles_imag: random_floats(rng, n / 4),
                    saturated: rng.chance(0.5),
                    message: rng.string(),
                    tilt_out_of_reach: rng.next_u64() as u8,
                    robustly_stabilizable: rng.chance(0.5),
                    tilt_through_spin: rng.chance(0.5),
                    dropped_messages: rng.u32(),
                    rejected_input: rng.string(),
                    rejected_reason: rng.string(),
                    rejected_stamp: random_header(rng).stamp,
                    operating_point: rng.below(4) as u8,
                    tilt_margin: rng.f64(),
                    cannot_hold: rng.chance(0.5),
                    landing: rng.chance(0.5),
                    landed: rng.chance(0.5),
                    position_hold: rng.chance(0.5),
                    hold_position: geometry_msgs::Point::new(rng.f64(), rng.f64(), rng.f64()),
                    distance_to_go: rng.f64(),
                    setpoint_position: geometry_msgs::Point::new(rng.f64(), rng.f64(), rng.f64()),
                    setpoint_velocity: geometry_msgs::Vector3::new(rng.f64(), rng.f64(), rng.f64()),
                    yaw_from_goal: rng.chance(0.5),
                    yaw_setpoint: rng.f64(),
                    recovering: rng.chance(0.5),
                    recovery_reason: rng.string(),
                })
            },
            check: |n, b| check::<msg::StabilizerStatus>(n, b, use_status),
        },
        MsgType {
            name: "Wrench",
            seeds: seeds_of(vec![geometry_msgs::Wrench {
                force: geometry_msgs::Vector3::new(0.0, 0.0, 1.0),
                torque: geometry_msgs::Vector3::new(2.0, 0.0, 0.0),
            }]),
            random: |rng| {
                enc(&geometry_msgs::Wrench {
                    force: geometry_msgs::Vector3::new(rng.f64(), rng.f64(), rng.f64()),
                    torque: geometry_msgs::Vector3::new(rng.f64(), rng.f64(), rng.f64()),
                })
            },
            check: |n, b| check::<geometry_msgs::Wrench>(n, b, use_wrench),
        },
        MsgType {
            name: "Clock",
            seeds: seeds_of(vec![convert::clock_msg(12.5)]),
            random: |rng| {
                enc(&rosgraph_msgs::Clock {
                    clock: multirotor_msgs::builtin_interfaces::Time {
                        sec: rng.next_u64() as i32,
                        nanosec: rng.u32(),
                    },
                })
            },
            check: |n, b| check::<rosgraph_msgs::Clock>(n, b, use_clock),
        },
        // recorded and played by the bag tools (raw), stamped by the recorder
        MsgType {
            name: "TFMessage",
            seeds: seeds_of(vec![convert::tf_msg(1.0, &typical_states()[1])]),
            random: |rng| {
                let mut m = convert::tf_msg(rng.f64(), &typical_states()[1]);
                for _ in 0..rng.below(4) {
                    m.transforms.push(Default::default());
                }
                enc(&m)
            },
            check: |n, b| check::<tf2_msgs::TFMessage>(n, b, use_nothing),
        },
        MsgType {
            name: "PoseStamped",
            seeds: seeds_of(vec![convert::pose_msg(1.0, &typical_states()[1])]),
            random: |rng| enc(&convert::pose_msg(rng.f64(), &typical_states()[1])),
            check: |n, b| check::<geometry_msgs::PoseStamped>(n, b, use_nothing),
        },
        MsgType {
            name: "MarkerArray",
            seeds: seeds_of(vec![convert::markers_msg(
                1.0,
                &Frame::thesis(FrameKind::Hexa),
                &[4000.0; 6],
                &FaultSet::none(FrameKind::Hexa),
            )]),
            random: |rng| {
                let kind = *rng.pick(&FrameKind::ALL);
                let frame = Frame::thesis(kind);
                let rpm = random_floats(rng, kind.motors());
                enc(&convert::markers_msg(
                    rng.f64(),
                    &frame,
                    &rpm,
                    &FaultSet::none(kind),
                ))
            },
            check: |n, b| check::<visualization_msgs::MarkerArray>(n, b, use_nothing),
        },
        MsgType {
            name: "String",
            seeds: seeds_of(vec![std_msgs::String {
                data: "hello".into(),
            }]),
            random: |rng| enc(&std_msgs::String { data: rng.string() }),
            check: |n, b| check::<std_msgs::String>(n, b, use_nothing),
        },
        MsgType {
            name: "CompressedImage",
            seeds: seeds_of(vec![sensor_msgs::CompressedImage {
                format: "png".into(),
                data: vec![1, 2, 3, 4, 5],
                ..Default::default()
            }]),
            random: |rng| {
                let n = rng.below(64);
                enc(&sensor_msgs::CompressedImage {
                    header: random_header(rng),
                    format: rng.string(),
                    data: rng.bytes(n),
                })
            },
            check: |n, b| check::<sensor_msgs::CompressedImage>(n, b, use_nothing),
        },
    ]
}

/// One `msgs` input: a message type and the bytes to decode as it.
pub struct MsgInput {
    type_index: usize,
    bytes: Vec<u8>,
}

/// The `msgs` target.
pub struct MsgsTarget {
    types: Vec<MsgType>,
    nodes: Nodes,
}

impl MsgsTarget {
    pub fn new() -> MsgsTarget {
        MsgsTarget {
            types: types(),
            nodes: Nodes::new(),
        }
    }

    /// The message types covered.
    pub fn type_names(&self) -> Vec<&'static str> {
        self.types.iter().map(|t| t.name).collect()
    }
}

impl Default for MsgsTarget {
    fn default() -> Self {
        Self::new()
    }
}

impl Target for MsgsTarget {
    type Input = MsgInput;

    fn name(&self) -> &'static str {
        "msgs"
    }

    fn generate(&mut self, rng: &mut Rng) -> MsgInput {
        let type_index = rng.below(self.types.len());
        let t = &self.types[type_index];
        let bytes = match rng.below(10) {
            // a randomly filled valid message, as is
            0 | 1 => (t.random)(rng),
            // plain random bytes, behind a plausible header or not
            2 => {
                let n = rng.below(200);
                let mut b = rng.bytes(n);
                if b.len() >= 2 && rng.chance(0.7) {
                    b[0] = 0;
                    b[1] = rng.below(2) as u8;
                }
                b
            }
            // a mutated valid encoding
            _ => {
                let mut b = if rng.chance(0.5) {
                    rng.pick(&t.seeds).clone()
                } else {
                    (t.random)(rng)
                };
                let other = rng.pick(&t.seeds).clone();
                mutate_cdr(rng, &mut b, &other);
                b
            }
        };
        MsgInput { type_index, bytes }
    }

    fn execute(&mut self, input: &MsgInput) -> Result<(), String> {
        self.nodes.count += 1;
        (self.types[input.type_index].check)(&mut self.nodes, &input.bytes)
    }

    fn describe(&self, input: &MsgInput) -> String {
        format!(
            "{} bytes {}",
            self.types[input.type_index].name,
            hex(&input.bytes)
        )
    }
}
