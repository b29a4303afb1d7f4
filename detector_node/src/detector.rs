//! The node's state between the subscriptions and its two topics, without
//! DDS: the last command and estimate, the model's [`Detector`] fed one IMU
//! sample at a time, and the messages it answers with.
//!
//! **Which command a sample is judged against.** The plant publishes `imu`
//! and `state` together, with one stamp; with `sensor_noise` the state
//! carries the *commanded* speeds the plant held over the period the sample
//! ends (plant_node/src/sensing.rs). Each IMU sample is paired with the
//! state of its stamp, whichever of the two arrives first, and judged
//! against that state's commanded speeds and estimate. The last
//! `motor_command` received, which was used before, is the plant's command
//! only while the loop keeps time: when the machine stalls, the plant
//! catches up several periods on the command it holds while the answers to
//! those states are still on their way, and the detector's own queues may
//! deliver samples ahead of the commands or after them. A stall of about
//! 100 ms in a CI run made that a residual a degraded motor fitted
//! (docs/detection.md, "Realtime soak"). A sample whose state does not come
//! (a newer state came, or [`PENDING`] samples wait) falls back to the last
//! `motor_command` and the last estimate, as before.

use std::collections::VecDeque;

use multirotor_model::detect::{Detection, Detector, Event};
use multirotor_model::sensors::{ImuSample, ImuSpec};
use multirotor_model::{FaultSet, ModelError, MotorVector, StateVector};
use multirotor_msgs::{
    builtin_interfaces::Time, msg, sensor_msgs::Imu, std_msgs::Header, RosMessage,
};
use multirotor_ros::convert::{faults_msg, state_from_msg};

use crate::params::DetectorParams;

/// IMU samples kept waiting for the state of their stamp, and recent
/// states kept for samples still to come: 64 control periods (64 ms at
/// 1 kHz), longer than the stalls seen.
pub const PENDING: usize = 64;

/// A state as the detector keeps it: its stamp, the estimate, and the
/// commanded inputs u = rpm² it carries (none when they do not fit the frame).
type StampedState = (Time, StateVector, Option<MotorVector>);

/// What the node knows.
#[derive(Debug, Clone)]
pub struct DetectorState {
    params: DetectorParams,
    detector: Detector,
    /// The last `motor_command` (u = rpm²), none before the first: starts
    /// the detector and is the fallback for a sample without its state.
    command: Option<MotorVector>,
    /// The last good estimate.
    estimate: Option<StateVector>,
    /// The last [`PENDING`] good states, oldest first.
    states: VecDeque<StampedState>,
    /// IMU samples waiting for the state of their stamp, oldest first.
    pending: VecDeque<(Time, ImuSample)>,
    last: Option<Detection>,
    last_event: Option<(Event, Time)>,
    stamp: Time,
    dropped: u32,
    message: String,
}

/// Motor speeds `rpm` (of a `MotorSpeeds` or a state) as motor inputs
/// u = rpm², validated for the frame.
fn inputs(rpm: &[f64], motors: usize) -> Result<MotorVector, String> {
    if rpm.len() != motors {
        return Err(format!("{} speeds for {motors} motors", rpm.len()));
    }
    let mut u = MotorVector::zeros();
    for (j, r) in rpm.iter().enumerate() {
        if !r.is_finite() {
            return Err(format!("motor {} speed is not finite", j + 1));
        }
        u[j] = r * r;
    }
    Ok(u)
}

impl DetectorState {
    pub fn new(params: DetectorParams) -> Result<Self, ModelError> {
        let detector = Detector::new(
            params.frame.clone(),
            params.config,
            &ImuSpec::bmi088(),
            params.sample_period,
            MotorVector::zeros(),
        )?;
        Ok(DetectorState {
            params,
            detector,
            command: None,
            estimate: None,
            states: VecDeque::with_capacity(PENDING + 1),
            pending: VecDeque::with_capacity(PENDING + 1),
            last: None,
            last_event: None,
            stamp: Time::default(),
            dropped: 0,
            message: "waiting for motor_command, state and imu".into(),
        })
    }

    pub fn params(&self) -> &DetectorParams {
        &self.params
    }

    /// A new status period; the detection goes on as it was.
    pub fn set_status_period(&mut self, status_period: f64) {
        self.params.status_period = status_period;
    }

    /// The detected set as a message, with the motors found degraded (their
    /// estimated effectiveness) or stuck (their speed).
    pub fn detected(&self) -> msg::FaultSet {
        faults_msg(&self.detector.detected(), &self.detector.declared_partial())
    }

    pub fn detected_set(&self) -> FaultSet {
        self.detector.detected()
    }

    /// A command: the one in effect from now on. Refused (and said so) when
    /// it does not fit the frame; the last good one stays.
    pub fn on_command(&mut self, m: &msg::MotorSpeeds) {
        match inputs(&m.rpm, self.params.frame.motors()) {
            Ok(u) => {
                // the first command: the motors were at it already (hover)
                if self.command.is_none() {
                    self.detector = Detector::new(
                        self.params.frame.clone(),
                        self.params.config,
                        &ImuSpec::bmi088(),
                        self.params.sample_period,
                        u,
                    )
                    .unwrap_or_else(|_| self.detector.clone());
                }
                self.command = Some(u);
            }
            Err(e) => self.refuse("motor_command", e),
        }
    }

    /// A state estimate, with the commanded speeds it carries; the samples
    /// waiting for it are judged. The new detected set when it changed.
    pub fn on_state(&mut self, m: &msg::MultirotorState) -> Option<msg::FaultSet> {
        match state_from_msg(m) {
            Ok((_, s)) => {
                self.estimate = Some(s);
                let u = inputs(&m.rpm, self.params.frame.motors()).ok();
                self.states.push_back((m.header.stamp.clone(), s, u));
                if self.states.len() > PENDING {
                    self.states.pop_front();
                }
                self.drain()
            }
            Err(e) => {
                self.refuse("state", e.to_string());
                None
            }
        }
    }

    /// An IMU sample: judged once the state of its stamp is here (at once
    /// when it is already). The new detected set when it changed.
    pub fn on_imu(&mut self, m: &Imu) -> Option<msg::FaultSet> {
        let v = |x: &multirotor_msgs::geometry_msgs::Vector3| [x.x, x.y, x.z];
        let sample = ImuSample {
            gyro: v(&m.angular_velocity),
            accel: v(&m.linear_acceleration),
        };
        self.pending.push_back((m.header.stamp.clone(), sample));
        self.drain()
    }

    /// Judge the waiting samples in order: each with the state of its stamp;
    /// without it, once a newer state has come or [`PENDING`] samples wait,
    /// with the last command and estimate. The last change of the detected
    /// set, if any.
    fn drain(&mut self) -> Option<msg::FaultSet> {
        let mut changed = None;
        while let Some((t, _)) = self.pending.front() {
            let paired = self.states.iter().rev().find(|(ts, _, _)| ts == t);
            let (s, u) = match paired {
                Some((_, s, u)) => (Some(*s), u.or(self.command)),
                None => {
                    let newer = self
                        .states
                        .back()
                        .is_some_and(|(ts, _, _)| ts.to_nanos() > t.to_nanos());
                    if !newer && self.pending.len() <= PENDING {
                        break;
                    }
                    (self.estimate, self.command)
                }
            };
            let Some((t, sample)) = self.pending.pop_front() else {
                break;
            };
            if let Some(f) = self.judge(t, &sample, s, u) {
                changed = Some(f);
            }
        }
        changed
    }

    /// One detector step on the sample stamped `t` with estimate `s` and
    /// inputs `u`; none before the first command (the detector starts from it).
    fn judge(
        &mut self,
        t: Time,
        sample: &ImuSample,
        s: Option<StateVector>,
        u: Option<MotorVector>,
    ) -> Option<msg::FaultSet> {
        let (Some(u), Some(s), Some(_)) = (u, s, self.command) else {
            return None;
        };
        match self.detector.update(sample, &s, &u) {
            Ok(d) => {
                self.stamp = t.clone();
                let changed = d.event.map(|e| {
                    self.last_event = Some((e, t));
                    self.message = match e {
                        Event::Failed(j) => format!("motor {j} failed"),
                        Event::Restored(j) => {
                            format!("motor {j} turns again (or is healthy again)")
                        }
                        Event::Degraded {
                            motor,
                            effectiveness,
                        } => format!("motor {motor} degraded: effectiveness {effectiveness:.3}"),
                        Event::Stuck { motor, rpm } => {
                            format!("motor {motor} stuck at {rpm:.0} rpm")
                        }
                    };
                    log::warn!(
                        "{}: detected {}",
                        self.message,
                        self.detector.detected().label()
                    );
                });
                if changed.is_none() && self.last.is_none() {
                    self.message = "watching".into();
                }
                self.last = Some(d);
                changed.map(|_| self.detected())
            }
            Err(e) => {
                self.refuse("imu", e.to_string());
                None
            }
        }
    }

    fn refuse(&mut self, what: &str, why: String) {
        self.message = format!("ignoring a {what} message: {why}; keeping the last good state");
        log::warn!("{}", self.message);
    }

    /// Malformed messages dropped so far on the subscriptions.
    pub fn set_dropped(&mut self, total: u64, text: String) {
        self.dropped = u32::try_from(total).unwrap_or(u32::MAX);
        self.message = text;
    }

    /// The status message.
    pub fn status(&self) -> msg::DetectorStatus {
        let mut st = msg::DetectorStatus {
            header: Header::new(self.stamp.clone(), ""),
            threshold: self.params.config.threshold,
            detected_motors: self.detector.detected().failed_motors(),
            dropped_messages: self.dropped,
            message: self.message.clone(),
            ..Default::default()
        };
        let n = self.params.frame.motors();
        let eta = self.detector.effectiveness();
        let conf = self.detector.effectiveness_confidence();
        st.effectiveness = (0..n).map(|j| eta[j]).collect();
        st.effectiveness_confidence = (0..n).map(|j| conf[j]).collect();
        st.effectiveness_observable = self.detector.observable();
        if let Some(d) = &self.last {
            st.residual = d.residual.to_vec();
            st.residual_norm = d.residual_norm;
            st.confidence = d.confidence;
            st.ambiguous = d.ambiguous;
            for c in &d.candidates {
                st.candidate_sizes.push(c.motors.len() as u8);
                st.candidate_motors.extend(&c.motors);
                st.candidate_unexplained.push(c.unexplained);
            }
        }
        if let Some((e, t)) = &self.last_event {
            // a partial fault is a fault: failed = true (the message says which kind)
            (st.last_event_motor, st.last_event_failed) = match *e {
                Event::Failed(j) => (j, true),
                Event::Restored(j) => (j, false),
                Event::Degraded { motor, .. } | Event::Stuck { motor, .. } => (motor, true),
            };
            (st.last_event_kind, st.last_event_value) = match *e {
                Event::Failed(_) => (msg::DetectorStatus::EVENT_FAILED, 0.0),
                Event::Restored(_) => (msg::DetectorStatus::EVENT_RESTORED, 0.0),
                Event::Degraded { effectiveness, .. } => {
                    (msg::DetectorStatus::EVENT_DEGRADED, effectiveness)
                }
                Event::Stuck { rpm, .. } => (msg::DetectorStatus::EVENT_STUCK, rpm),
            };
            st.last_event_stamp = t.clone();
        }
        st
    }
}

/// The type names the node speaks, for its log line.
pub fn input_types() -> [&'static str; 3] {
    [
        msg::MultirotorState::TYPE_NAME,
        Imu::TYPE_NAME,
        msg::MotorSpeeds::TYPE_NAME,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::sensors::ideal_imu;
    use multirotor_model::{Allocator, Dynamics, FlightState, Frame, FrameKind, Plant, State};
    use multirotor_msgs::geometry_msgs::Vector3;
    use multirotor_ros::convert::state_msg;

    fn params() -> DetectorParams {
        DetectorParams {
            frame: Frame::physical(FrameKind::Hexa),
            config: Default::default(),
            sample_period: 1e-3,
            status_period: 0.05,
        }
    }

    /// The healthy hexa hovering at 3 m on its allocation u.
    fn hover_plant() -> (Plant, MotorVector) {
        let frame = Frame::physical(FrameKind::Hexa);
        let kind = frame.kind();
        let a = Allocator::new(frame.clone(), FaultSet::none(kind))
            .and_then(|a| a.solve(&FlightState::hover()))
            .unwrap();
        let u = a.u.unwrap();
        let plant = Plant::new(
            Dynamics::new(frame, FaultSet::none(kind)).unwrap(),
            State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
            u,
        )
        .unwrap();
        (plant, u)
    }

    /// One period of `plant` on `u`: its exact `state` carrying the
    /// commanded speeds of `u`, and its exact `imu`, both stamped now.
    fn step_messages(plant: &mut Plant, u: &MotorVector) -> (msg::MultirotorState, Imu) {
        plant.step(1e-3, u).unwrap();
        let s = *plant.state_vector();
        let sdot = plant.dynamics().rhs(&s, plant.motor_u(), plant.wrench());
        let imu = ideal_imu(&s, &sdot, plant.dynamics().frame().params().g);
        let m = Imu {
            header: Header::new(Time::from_secs_f64(plant.time()), "base_link"),
            angular_velocity: Vector3::new(imu.gyro[0], imu.gyro[1], imu.gyro[2]),
            linear_acceleration: Vector3::new(imu.accel[0], imu.accel[1], imu.accel[2]),
            ..Default::default()
        };
        (state_msg(plant.time(), &plant.state(), &speeds(u).rpm), m)
    }

    /// The exact `state` and `imu` messages of `n` periods of hover on the
    /// healthy hexa allocation, held throughout; and that u.
    fn hover_messages(n: usize) -> (Vec<(msg::MultirotorState, Imu)>, MotorVector) {
        let (mut plant, u) = hover_plant();
        ((0..n).map(|_| step_messages(&mut plant, &u)).collect(), u)
    }

    fn speeds(u: &MotorVector) -> msg::MotorSpeeds {
        msg::MotorSpeeds {
            header: Header::default(),
            rpm: (0..6).map(|j| u[j].sqrt()).collect(),
        }
    }

    /// A stall as in a CI run: the plant holds the hover command while
    /// `motor_command` already says motor 3 was sent 1/0.6 of it (answers
    /// read before the samples, or never applied), and 40 samples come
    /// before their states. Paired with their states' commanded speeds the
    /// samples show nothing, in either order. The control: the same 40
    /// samples without their states (judged against the last
    /// `motor_command`, as before the pairing) give a declaration.
    #[test]
    fn samples_are_judged_against_the_commanded_speeds_of_their_state() {
        let (msgs, u) = hover_messages(300);
        let mut sent = u;
        sent[2] = u[2] / 0.6;
        let fly = |with_states: bool| {
            let mut st = DetectorState::new(params()).unwrap();
            st.on_command(&speeds(&u));
            // every change of the detected set, and the first event
            let mut changes = Vec::new();
            let mut first = None;
            for (k, (state, imu)) in msgs.iter().enumerate() {
                if k == 100 {
                    st.on_command(&speeds(&sent));
                }
                let stalled = (100..140).contains(&k);
                if stalled {
                    changes.extend(st.on_imu(imu));
                    if with_states {
                        changes.extend(st.on_state(state));
                    }
                } else {
                    changes.extend(st.on_state(state));
                    changes.extend(st.on_imu(imu));
                }
                first = first.or(st.last_event.as_ref().map(|(e, _)| *e));
            }
            (changes, first, st)
        };
        let (changes, first, st) = fly(true);
        assert!(
            changes.is_empty() && first.is_none(),
            "{changes:?} {first:?}"
        );
        assert!(st.detected_set().is_empty());
        assert!(
            st.pending.is_empty(),
            "{} samples left waiting",
            st.pending.len()
        );
        let (changes, first, _) = fly(false);
        assert!(!changes.is_empty(), "the control declared nothing");
        assert!(
            matches!(
                first,
                Some(Event::Failed(3) | Event::Degraded { motor: 3, .. })
            ),
            "{first:?}"
        );
    }

    /// Samples whose state never comes are judged once a newer state has
    /// come, and at most [`PENDING`] wait.
    #[test]
    fn samples_without_their_state_wait_at_most_until_a_newer_one() {
        let (msgs, u) = hover_messages(200);
        let mut st = DetectorState::new(params()).unwrap();
        st.on_command(&speeds(&u));
        st.on_state(&msgs[0].0);
        for (_, imu) in &msgs[1..=PENDING] {
            st.on_imu(imu);
        }
        assert_eq!(st.pending.len(), PENDING);
        st.on_imu(&msgs[PENDING + 1].1);
        assert_eq!(
            st.pending.len(),
            PENDING,
            "the oldest judged without its state"
        );
        st.on_state(&msgs[PENDING + 1].0);
        assert!(st.pending.is_empty(), "{} left", st.pending.len());
        assert!(st.last.is_some());
    }

    /// Hover on the healthy allocation with motor 1 stopped at 0.2 s: the
    /// detector, fed exact messages, names it; a command of the wrong length
    /// is refused and the detection goes on.
    #[test]
    fn finds_motor_1_from_messages_and_refuses_bad_ones() {
        let (mut plant, u) = hover_plant();
        let kind = plant.dynamics().frame().kind();
        let mut st = DetectorState::new(params()).unwrap();
        st.on_command(&speeds(&u));
        st.on_command(&msg::MotorSpeeds {
            header: Header::default(),
            rpm: vec![1.0; 4],
        });
        assert!(st.status().message.contains("4 speeds for 6 motors"));
        let mut found = None;
        for n in 0..400 {
            if n == 200 {
                plant
                    .set_fault_set(FaultSet::new(kind, &[1]).unwrap())
                    .unwrap();
            }
            let (state, imu) = step_messages(&mut plant, &u);
            st.on_state(&state);
            if let Some(f) = st.on_imu(&imu) {
                found = Some((n, f));
                break;
            }
        }
        let (n, f) = found.expect("motor 1 not found");
        assert_eq!(f.failed_motors, vec![1]);
        assert!((200..250).contains(&n), "found at step {n}");
        let status = st.status();
        assert_eq!(status.detected_motors, vec![1]);
        assert!(status.last_event_failed && status.last_event_motor == 1);
    }
}
