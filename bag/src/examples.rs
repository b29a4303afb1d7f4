//! The example bags of `bags/`, written offline from the closed-loop model
//! ([`multirotor_model::scenario::run`]) with the same message conversions
//! the nodes use ([`multirotor_ros::convert`]) on the same topics, QoS and
//! types as the live system. Log and publish times are the simulated time.

use std::path::{Path, PathBuf};

use multirotor_model::{
    scenario::{self, Sample, Scenario, StabilizerConfig},
    Dynamics, FaultSet, FeedbackLaw, FlightState, Frame, FrameKind,
};
use multirotor_msgs::RosMessage;
use multirotor_ros::{convert, topics, TopicSpec};

use crate::{sim_ns, writer::ChannelId, BagError, BagWriter, WriterOptions};

/// One example bag.
#[derive(Debug, Clone)]
pub struct Example {
    /// File name in `bags/`.
    pub file: &'static str,
    /// What it shows (for `bags/README.md`).
    pub shows: &'static str,
    pub scenario: Scenario,
}

/// Publishing rates of the offline bags (Hz).
#[derive(Debug, Clone, Copy)]
pub struct Rates {
    pub state: f64,
    pub markers: f64,
    pub status: f64,
}

impl Default for Rates {
    fn default() -> Self {
        Rates {
            state: 200.0,
            markers: 50.0,
            status: 10.0,
        }
    }
}

fn faults(kind: FrameKind, motors: &[u32]) -> Result<FaultSet, BagError> {
    Ok(FaultSet::new(kind, motors)?)
}

/// The examples of `bags/README.md`.
pub fn all() -> Result<Vec<Example>, BagError> {
    let quad = Frame::thesis(FrameKind::Quad);
    let hexa = Frame::thesis(FrameKind::Hexa);
    let octo = Frame::thesis(FrameKind::Octo);
    let ch5 = |frame: &Frame,
               failed: &[u32],
               fs: FlightState,
               duration: f64|
     -> Result<Scenario, BagError> {
        let mut s = Scenario::new(frame.clone(), faults(frame.kind(), failed)?);
        s.flight_state = fs;
        s.duration = duration;
        Ok(s)
    };
    let mut out = vec![
        Example {
            file: "ch5_b_quad_yaw.mcap",
            shows: "§5 (b): quad, no fault, ψ̈ = 2 rad/s², feed-forward alone: ω1 = ω3 = 4359.3992, ω2 = ω4 = 5134.0279 rpm; ψ̇ grows linearly, θ = φ = 0, altitude held",
            scenario: ch5(&quad, &[], FlightState { psi_ddot: 2.0, ..FlightState::hover() }, 2.0)?,
        },
        Example {
            file: "ch5_c_quad_pitch.mcap",
            shows: "§5 (c): quad, no fault, θ = π/6 held, all motors 5117.6279 rpm; constant altitude while accelerating horizontally",
            scenario: ch5(&quad, &[], FlightState { theta: std::f64::consts::FRAC_PI_6, ..FlightState::hover() }, 2.0)?,
        },
        Example {
            file: "ch5_C_quad_motor2_typeII.mcap",
            shows: "§5 (C): quad, motor 2 failed (type II): ω1 = ω3 = 6735.1766, ω4 = 0 rpm; yaw not controlled, ψ̈ = −12.3371 rad/s², roll/pitch/altitude held",
            scenario: ch5(&quad, &[2], FlightState::hover(), 2.0)?,
        },
        Example {
            file: "ch5_B_octo_2_5_8_pitch.mcap",
            shows: "§5 (B): octo, motors 2, 5, 8 failed, θ = 0.0872665 rad (5°) held by the Q rule of (5.2)",
            scenario: ch5(&octo, &[2, 5, 8], FlightState { theta: 0.0872665, ..FlightState::hover() }, 2.0)?,
        },
        Example {
            file: "ch5_E_octo_1_3_4_6_8.mcap",
            shows: "§5 (E): octo, motors 1, 3, 4, 6, 8 failed, hover on the three remaining motors",
            scenario: ch5(&octo, &[1, 3, 4, 6, 8], FlightState::hover(), 2.0)?,
        },
    ];
    let mut hexa1 = Scenario::new(hexa.clone(), faults(FrameKind::Hexa, &[1])?);
    // The thesis's chapter 6 start (δψ0 = 0.1°), plus δθ0 = 1°, δφ0 = −1°
    // so that the feedback has something to do.
    hexa1.initial_offset = [0.1f64.to_radians(), 1f64.to_radians(), -1f64.to_radians()];
    hexa1.duration = 3.0;
    hexa1.stabilizer = Some(StabilizerConfig::default());
    out.push(Example {
        file: "ch6_hexa_motor1_stabilized.mcap",
        shows: "§6: hexa, motor 1 failed, hover allocation ω2,3,5,6 = 5233.8205, ω4 = 0 rpm; started off the operating point (δψ0 = 0.1°, δθ0 = 1°, δφ0 = −1°), state feedback within 0 ≤ u ≤ u_max (default StabilizerConfig) brings θ, φ back and holds altitude",
        scenario: hexa1,
    });
    let mut fall = Scenario::new(quad.clone(), faults(FrameKind::Quad, &[1, 2])?);
    fall.fail_at = Some(0.5);
    fall.duration = 2.0;
    fall.stabilizer = Some(StabilizerConfig::default());
    out.push(Example {
        file: "infeasible_quad_1_2_falls.mcap",
        shows: "quad, motors 1 and 2 fail at t = 0.5 s: no flight state exists (allocation INFEASIBLE, stabilizer inactive); the vehicle tumbles and falls onto the ground (z = 0), impact speed in the state",
        scenario: fall,
    });
    // beyond the thesis: the physical model (drag, 30 ms motor lag)
    let mut spin = Scenario::new(
        Frame::physical(FrameKind::Quad),
        faults(FrameKind::Quad, &[2])?,
    );
    spin.initial_offset = [0.0, 0.02, 0.0];
    spin.duration = 5.0;
    spin.stabilizer = Some(StabilizerConfig::default());
    out.push(Example {
        file: "quad_motor2_spin_equilibrium.mcap",
        shows: "physical model (rotor drag, 30 ms motor lag, docs/physics.md): quad, motor 2 failed, stabilized from a 0.02 rad pitch; the type II spin settles at ψ̇* = −7.933 rad/s (allocation psi_dot_equilibrium) with time constant 0.64 s, the stabilizer linearized at that spin takes the tilt back",
        scenario: spin,
    });
    Ok(out)
}

struct Channels {
    state: ChannelId,
    motor_command: ChannelId,
    allocation: ChannelId,
    fault_set: ChannelId,
    flight_state: ChannelId,
    status: ChannelId,
    clock: ChannelId,
    tf: ChannelId,
    pose: ChannelId,
    markers: ChannelId,
}

fn add<M: RosMessage, W: std::io::Write + std::io::Seek>(
    w: &mut BagWriter<W>,
    spec: TopicSpec<M>,
) -> Result<ChannelId, BagError> {
    // relative names are recorded as the root namespace resolves them;
    // `/clock` and `/tf` are absolute already
    w.add_typed_topic::<M>(
        &crate::reader::absolute(spec.name),
        &[spec.publisher_qos().into()],
    )
}

/// What a written example holds.
#[derive(Debug, Clone)]
pub struct Written {
    pub path: PathBuf,
    pub messages: u64,
    pub bytes: u64,
    /// Why the run stopped early (e.g. the tumbling vehicle reached θ = ±π/2).
    pub stopped: Option<String>,
}

/// Write one scenario as a bag.
pub fn write_scenario(
    sc: &Scenario,
    path: &Path,
    rates: Rates,
    options: &WriterOptions,
) -> Result<Written, BagError> {
    let mut w = BagWriter::create(path, options)?;
    let ch = Channels {
        state: add(&mut w, topics::STATE)?,
        motor_command: add(&mut w, topics::MOTOR_COMMAND)?,
        allocation: add(&mut w, topics::ALLOCATION)?,
        fault_set: add(&mut w, topics::FAULT_SET)?,
        flight_state: add(&mut w, topics::FLIGHT_STATE)?,
        status: add(&mut w, topics::STABILIZER_STATUS)?,
        clock: add(&mut w, topics::CLOCK)?,
        tf: add(&mut w, topics::TF)?,
        pose: add(&mut w, topics::POSE)?,
        markers: add(&mut w, topics::MARKERS)?,
    };
    // the vehicle, latched at t = 0 as the plant publishes it
    let description = add(&mut w, topics::ROBOT_DESCRIPTION)?;
    let tf_static = add(&mut w, topics::TF_STATIC)?;
    let vehicle_file = match sc.frame.source() {
        Some(text) => text.to_string(),
        None => multirotor_model::VehicleSpec::of_frame(&sc.frame).to_yaml(),
    };
    w.write(
        description,
        0,
        0,
        &multirotor_msgs::std_msgs::String {
            data: convert::robot_description(&sc.frame, "", &vehicle_file),
        },
    )?;
    w.write(tf_static, 0, 0, &convert::rotor_static_tf(&sc.frame, ""))?;
    let kind = sc.frame.kind();
    let every = |hz: f64| ((1.0 / hz / sc.step).round() as usize).max(1);
    let (n_state, n_markers, n_status) = (
        every(rates.state),
        every(rates.markers),
        every(rates.status),
    );
    let mut n = 0usize;
    let mut last_active: Option<bool> = None;
    let mut law: Option<Result<FeedbackLaw, String>> = None;
    let mut error: Option<BagError> = None;
    let result = scenario::run(sc, |s: &Sample| {
        if error.is_some() {
            return;
        }
        if let Err(e) = observe(
            sc,
            kind,
            &ch,
            &mut w,
            s,
            n,
            (n_state, n_markers, n_status),
            &mut last_active,
            &mut law,
        ) {
            error = Some(e);
        }
        n += 1;
    });
    if let Some(e) = error {
        return Err(e);
    }
    let stopped = result.err().map(|e| e.to_string());
    let summary = w.finish()?;
    let bytes = std::fs::metadata(path)
        .map_err(|e| BagError::io(path, e))?
        .len();
    Ok(Written {
        path: path.to_path_buf(),
        messages: summary.message_count,
        bytes,
        stopped,
    })
}

#[allow(clippy::too_many_arguments)]
fn observe<W: std::io::Write + std::io::Seek>(
    sc: &Scenario,
    kind: FrameKind,
    ch: &Channels,
    w: &mut BagWriter<W>,
    s: &Sample,
    n: usize,
    (n_state, n_markers, n_status): (usize, usize, usize),
    last_active: &mut Option<bool>,
    law: &mut Option<Result<FeedbackLaw, String>>,
) -> Result<(), BagError> {
    let t = s.t;
    let ns = sim_ns(t);
    let changed = *last_active != Some(s.fault_active);
    let first = last_active.is_none();
    *last_active = Some(s.fault_active);
    let current_faults = if s.fault_active {
        sc.fault_set
    } else {
        FaultSet::none(kind)
    };
    if first {
        w.write(
            ch.flight_state,
            ns,
            ns,
            &convert::flight_state_msg(&sc.flight_state),
        )?;
    }
    if changed && (s.fault_active && !sc.fault_set.is_empty() || first && sc.fail_at.is_none()) {
        w.write(
            ch.fault_set,
            ns,
            ns,
            &convert::fault_set_msg(&current_faults),
        )?;
    }
    if changed {
        w.write(
            ch.allocation,
            ns,
            ns,
            &convert::allocation_msg(t, s.allocation),
        )?;
        if let Some(cfg) = &sc.stabilizer {
            *law = Some(if s.allocation.is_feasible() {
                Dynamics::new(sc.frame.clone(), current_faults)
                    .and_then(|d| scenario::stabilizer_for(&d, s.allocation, cfg))
                    .map_err(|e| e.to_string())
            } else {
                Err(format!("no stabilizer: {}", s.allocation.message))
            });
        }
    }
    if let Some(l) = law.as_ref() {
        if changed || n.is_multiple_of(n_status) {
            let m = match l {
                Ok(l) => {
                    convert::stabilizer_status_msg(t, true, &l.gain, s.saturated, "stabilizing")
                }
                Err(e) => convert::stabilizer_failure_msg(t, true, None, e),
            };
            w.write(ch.status, ns, ns, &m)?;
        }
    }
    if n.is_multiple_of(n_state) {
        let state = s.plant.state();
        let rpm = s.plant.motor_rpm();
        w.write(ch.clock, ns, ns, &convert::clock_msg(t))?;
        let mut m = convert::state_msg(t, &state, &rpm);
        m.on_ground = s.plant.on_ground();
        m.impact_speed = s.plant.last_touchdown().map_or(0.0, |t| t.impact_speed);
        convert::plant_attitude(&mut m, s.plant);
        w.write(ch.state, ns, ns, &m)?;
        w.write(
            ch.motor_command,
            ns,
            ns,
            &convert::motor_speeds_msg(t, kind, s.command),
        )?;
        w.write(ch.tf, ns, ns, &convert::tf_msg(t, &state))?;
        w.write(ch.pose, ns, ns, &convert::pose_msg(t, &state))?;
        if n.is_multiple_of(n_markers) {
            w.write(
                ch.markers,
                ns,
                ns,
                &convert::markers_msg(t, &sc.frame, &rpm, &current_faults),
            )?;
        }
    }
    Ok(())
}

/// Write every example into `dir`; returns what was written.
pub fn make_all(dir: &Path, rates: Rates) -> Result<Vec<(Example, Written)>, BagError> {
    let mut out = Vec::new();
    for ex in all()? {
        let path = dir.join(ex.file);
        let written = write_scenario(&ex.scenario, &path, rates, &WriterOptions::default())?;
        out.push((ex, written));
    }
    Ok(out)
}
