//! The ROS 2 node `plant_node`: integrates the 12-state equations of motion
//! (Theorems 1, 2; RK4 over all states, [`multirotor_model::Plant`]) with
//! failed motors producing nothing, and publishes what it flies.
//!
//! | topic | type | |
//! |---|---|---|
//! | `state` | `multirotor_msgs/MultirotorState` | published every control period (stamp = simulated time) |
//! | `clock` | `rosgraph_msgs/Clock` | with every `state` |
//! | `tf`, `pose`, `markers` | `TFMessage`, `PoseStamped`, `MarkerArray` | every `viz_period` of simulated time |
//! | `motor_command` | `multirotor_msgs/MotorSpeeds` | subscribed: rpm, length 2p |
//! | `fault_set` | `multirotor_msgs/FaultSet` | subscribed (latched): failed motors stop at once, `[]` restores |
//! | `allocation` | `multirotor_msgs/Allocation` | subscribed (latched): the feed-forward flown when commands stop (realtime) |
//! | `disturbance` | `geometry_msgs/Wrench` | subscribed: body-frame force (N) and torque (Nm) |
//!
//! **Modes** (`mode` parameter):
//! - `realtime` (default): simulated time follows the wall clock; every
//!   `control_period` the plant advances one period (in RK4 steps of `step`)
//!   holding the last good command (zero-order hold) and publishes `state`.
//!   **Command watchdog**: if no good `motor_command` arrives for
//!   `command_timeout` simulated seconds (the stabilizer died or hangs), the
//!   plant logs a warning (it reaches `/rosout`) and flies the feed-forward
//!   `u` of the last allocation for its own fault set (not `INFEASIBLE`;
//!   failed motors 0), as chapter 5 does. With no such allocation it keeps
//!   the last command and says so. While it waits it follows new
//!   allocations and fault sets; the first good command after that is
//!   followed again (logged). Before the first command it is in the same
//!   state, starting from the hover allocation of the intact frame.
//! - `lockstep`: the plant publishes `state` and waits; a `motor_command`
//!   whose header stamp equals that state's stamp (the stabilizer copies it)
//!   advances it by one control period, after which it publishes the next
//!   state. Commands with another stamp are stale and ignored. If no command
//!   comes within `lockstep_timeout` (wall seconds) the state is published
//!   again, so a stabilizer that joins late picks the loop up. There is no
//!   command watchdog here: without commands simulated time stands still.
//!
//! **Disturbance**: a wrench acts from the control step after it arrives.
//! With `disturbance_duration` = 0 (default) it is held until the next
//! message; with `disturbance_duration` = d > 0 every message acts for d
//! seconds of simulated time (resolved to the RK4 step) and then stops. An
//! impulse is therefore either a torque followed by a zero wrench
//! (`"{torque: {x: 2.0}}"`, then `"{}"`), or, reproducibly,
//! `-p disturbance_duration:=0.02` and one message.
//!
//! Before the first command the motors turn at the hover allocation of the
//! intact frame (Theorem 5, `FlightState::hover()`), so the vehicle hovers
//! from t = 0. Bad input (wrong length, NaN or negative rpm, unknown motor,
//! NaN wrench) is logged and ignored; the last good value stays. If the
//! integration itself fails (θ reaching ±π/2 (3.19), a non-finite state) the
//! plant stops advancing, says why, and keeps publishing its last good state.

use std::{
    process::ExitCode,
    time::{Duration, Instant},
};

use futures::FutureExt;
use log::Level;
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind, ModelError, MotorVector, Plant,
    State, Wrench,
};
use multirotor_msgs::{builtin_interfaces::Time, geometry_msgs, msg};
use multirotor_ros::{
    convert, topics, NodeBuilder, ParamError, ParamSpec, ParamValues, Parameters, Publisher,
    RosArgs, RosError, RosNode, Shutdown, StatusLog,
};

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A duration of `x` seconds kept within 1 µs ..= 10⁶ s, so that a huge or
/// tiny parameter value cannot make `Duration` or `interval` panic.
fn secs(x: f64) -> Duration {
    Duration::try_from_secs_f64(x.clamp(1e-6, 1e6)).unwrap_or(Duration::from_secs(1))
}

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Paced to the wall clock, zero-order hold on the last command.
    Realtime,
    /// One control period per `motor_command` received.
    Lockstep,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "realtime" => Ok(Mode::Realtime),
            "lockstep" => Ok(Mode::Lockstep),
            other => Err(format!(
                "unknown mode `{other}` (expected realtime or lockstep)"
            )),
        }
    }
}

/// The plant's parameters.
#[derive(Debug, Clone)]
pub struct PlantParams {
    /// The frame with its limits and motor lag.
    pub frame: Frame,
    pub mode: Mode,
    /// RK4 step (s); the control period is split into whole steps.
    pub step: f64,
    /// Control period (s): one `state` per period.
    pub control_period: f64,
    /// Initial state (at rest).
    pub initial: State,
    /// Seconds of simulated time each disturbance acts (0 = until the next).
    pub disturbance_duration: f64,
    /// Simulated seconds between `tf`/`pose`/`markers`.
    pub viz_period: f64,
    /// Wall seconds before a lockstep state is published again.
    pub lockstep_timeout: f64,
    /// Simulated seconds without a good command before the realtime plant
    /// falls back to the allocation's feed-forward.
    pub command_timeout: f64,
}

/// Default `command_timeout` (s of simulated time): 100 control periods, long
/// enough not to trip on a late command, short enough that the vehicle has
/// not gone far on a stale one.
pub const DEFAULT_COMMAND_TIMEOUT: f64 = 0.1;

fn positive(v: &ParamValues, name: &str) -> Result<f64, ParamError> {
    let x = v.f64(name)?;
    if !(x.is_finite() && x > 0.0) {
        return Err(ParamError::invalid(
            name,
            format!("must be a positive number, got {x}"),
        ));
    }
    Ok(x)
}

fn triple(v: &ParamValues, name: &str) -> Result<[f64; 3], ParamError> {
    let a = v.f64_array(name)?;
    match a.as_slice() {
        [x, y, z] if a.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(ParamError::invalid(
            name,
            format!("needs three finite numbers, got {a:?}"),
        )),
    }
}

fn model_err(name: &str, e: ModelError) -> ParamError {
    ParamError::invalid(name, e.to_string())
}

impl Parameters for PlantParams {
    fn declare() -> Vec<ParamSpec> {
        vec![
            ParamSpec::string("frame", "hexa")
                .read_only()
                .description("quad, hexa or octo (Tables 5.1-5.3)"),
            ParamSpec::string("mode", "realtime")
                .read_only()
                .description("realtime (paced to the wall clock) or lockstep (one control period per motor_command)"),
            ParamSpec::double("step", 2.5e-4)
                .read_only()
                .description("RK4 step (s)"),
            ParamSpec::double("control_period", 1e-3)
                .read_only()
                .description("control period (s): state is published once per period"),
            ParamSpec::double_array("initial_position", vec![0.0, 0.0, 3.0])
                .read_only()
                .description("r(0) (m), inertial frame, e3 up"),
            ParamSpec::double_array("initial_attitude", vec![0.0, 0.0, 0.0])
                .read_only()
                .description("(psi, theta, phi)(0) (rad)"),
            ParamSpec::double("u_min", 0.0)
                .read_only()
                .description("smallest motor input (rpm^2)"),
            ParamSpec::double("u_max", multirotor_model::frame::DEFAULT_U_MAX)
                .read_only()
                .description("largest motor input (rpm^2)"),
            ParamSpec::double("motor_time_constant", 0.0)
                .read_only()
                .description("first-order motor lag (s), 0 = instantaneous"),
            ParamSpec::double("disturbance_duration", 0.0)
                .description("simulated seconds each disturbance message acts (0 = until the next message)"),
            ParamSpec::double("viz_period", 0.02)
                .description("simulated seconds between tf, pose and markers"),
            ParamSpec::double("lockstep_timeout", 1.0)
                .description("wall seconds without a command before lockstep republishes the state"),
            ParamSpec::double("command_timeout", DEFAULT_COMMAND_TIMEOUT)
                .description("realtime: simulated seconds without a good motor_command before the plant flies the allocation's feed-forward"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let kind: FrameKind = v.parse("frame")?;
        let mode: Mode = v.parse("mode")?;
        let step = positive(v, "step")?;
        let control_period = positive(v, "control_period")?;
        if control_period < step {
            return Err(ParamError::invalid(
                "control_period",
                format!("must be at least one step ({step} s), got {control_period}"),
            ));
        }
        if control_period / step > 1.0e5 {
            return Err(ParamError::invalid(
                "step",
                format!(
                    "more than 100000 RK4 steps per control period ({control_period} s / {step} s)"
                ),
            ));
        }
        let frame = Frame::thesis(kind)
            .with_limits(v.f64("u_min")?, v.f64("u_max")?)
            .map_err(|e| model_err("u_min/u_max", e))?
            .with_motor_time_constant(v.f64("motor_time_constant")?)
            .map_err(|e| model_err("motor_time_constant", e))?;
        let initial = State::at_rest(
            triple(v, "initial_attitude")?,
            triple(v, "initial_position")?,
        );
        initial
            .validate()
            .map_err(|e| model_err("initial_attitude", e))?;
        let disturbance_duration = v.f64("disturbance_duration")?;
        if !(disturbance_duration.is_finite() && disturbance_duration >= 0.0) {
            return Err(ParamError::invalid(
                "disturbance_duration",
                format!("must be ≥ 0, got {disturbance_duration}"),
            ));
        }
        Ok(PlantParams {
            frame,
            mode,
            step,
            control_period,
            initial,
            disturbance_duration,
            viz_period: positive(v, "viz_period")?,
            lockstep_timeout: positive(v, "lockstep_timeout")?,
            command_timeout: positive(v, "command_timeout")?,
        })
    }
}

/// The feed-forward of an allocation message, validated for this frame.
#[derive(Debug, Clone)]
struct FeedForward {
    faults: FaultSet,
    /// `INFEASIBLE` allocations are kept (they say there is nothing to fly).
    feasible: bool,
    /// u (rpm²), failed motors 0.
    u: MotorVector,
    fault_type: u8,
    flight_state: FlightState,
    message: String,
}

/// Where the command the plant holds comes from (realtime).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum CommandSource {
    /// Good `motor_command`s arrive within `command_timeout`.
    MotorCommand,
    /// No command (yet, or for `command_timeout`): the feed-forward of the
    /// allocation for the plant's fault set.
    FeedForward,
    /// No command and no feasible allocation for the plant's fault set: the
    /// last command, held.
    LastCommand,
}

/// The simulation behind the node: the model plant, the held command and
/// the disturbance, with no DDS in it.
pub struct Sim {
    plant: Plant,
    frame: Frame,
    faults: FaultSet,
    /// The last good command (rpm²), held between commands.
    command: MotorVector,
    /// RK4 steps per control period and their length.
    substeps: usize,
    h: f64,
    /// Simulated time at which the current disturbance stops, if it does.
    wrench_until: Option<f64>,
    /// Why the integration stopped, if it did.
    halted: Option<String>,
    disturbance_duration: f64,
    /// Control periods done.
    periods: u64,
    period: f64,
    log: StatusLog,
    /// Whether the command watchdog runs (realtime mode).
    watchdog: bool,
    command_timeout: f64,
    /// Simulated time of the last good command, if any came.
    last_command_at: Option<f64>,
    source: CommandSource,
    /// The last allocation received, and the last one usable for the
    /// plant's fault set (same failed motors when it arrived or since).
    latest_allocation: Option<FeedForward>,
    feed_forward: Option<FeedForward>,
}

impl Sim {
    /// A plant at `p.initial` with the motors at the hover allocation of
    /// the intact frame.
    pub fn new(p: &PlantParams) -> Result<Sim, ModelError> {
        let kind = p.frame.kind();
        let faults = FaultSet::none(kind);
        let hover = Allocator::new(p.frame.clone(), faults)?.solve(&FlightState::hover())?;
        let u0 = hover.u.unwrap_or_else(|| {
            MotorVector::from_fn(|j, _| {
                if j < kind.motors() {
                    p.frame.hover_u()
                } else {
                    0.0
                }
            })
        });
        let plant = Plant::new(Dynamics::new(p.frame.clone(), faults)?, p.initial, u0)?;
        let substeps = ((p.control_period / p.step).round() as usize).max(1);
        Ok(Sim {
            plant,
            frame: p.frame.clone(),
            faults,
            command: u0,
            substeps,
            h: p.control_period / substeps as f64,
            wrench_until: None,
            halted: None,
            disturbance_duration: p.disturbance_duration,
            periods: 0,
            period: p.control_period,
            log: StatusLog::new(),
            watchdog: p.mode == Mode::Realtime,
            command_timeout: p.command_timeout,
            last_command_at: None,
            source: CommandSource::FeedForward,
            latest_allocation: None,
            feed_forward: None,
        })
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// Simulated time (s): whole control periods done × the period, so that
    /// stamps do not drift with the sum of RK4 steps.
    pub fn time(&self) -> f64 {
        self.periods as f64 * self.period
    }

    /// Where the held command comes from now.
    #[cfg(test)]
    pub fn command_source(&self) -> CommandSource {
        self.source
    }

    /// The command held now (rpm²).
    #[cfg(test)]
    pub fn command(&self) -> &MotorVector {
        &self.command
    }

    /// Take a motor command; false (and logged) if it is bad.
    pub fn set_command(&mut self, m: &msg::MotorSpeeds) -> bool {
        let allow_negative = self.frame.params().u_min < 0.0;
        match convert::u_from_motor_speeds(self.frame.kind(), m, allow_negative) {
            Ok(u) => {
                self.command = u;
                if self.watchdog && self.source != CommandSource::MotorCommand {
                    let t = self.time();
                    match self.last_command_at {
                        Some(last) => log::info!(
                            "t = {t:.4} s: motor_command again after {:.4} s without: following it",
                            t - last
                        ),
                        None => log::info!("t = {t:.4} s: first motor_command: following it"),
                    }
                    self.source = CommandSource::MotorCommand;
                }
                self.last_command_at = Some(self.time());
                self.log.report(Level::Debug, "motor command ok");
                true
            }
            Err(e) => {
                self.log.report(
                    Level::Warn,
                    format!("ignoring motor_command: {e}; keeping the last good command"),
                );
                false
            }
        }
    }

    /// Take an allocation: kept for the command watchdog; flown at once when
    /// no command is being followed and it is for the plant's fault set.
    /// False (and logged) if it is bad or for another frame.
    pub fn set_allocation(&mut self, m: &msg::Allocation) -> bool {
        let kind = self.frame.kind();
        let parsed = convert::allocation_inputs_from_msg(m).and_then(|(k, faults, fs)| {
            if k != kind {
                return Err(ModelError::InvalidParameter {
                    name: "allocation".into(),
                    reason: format!("it is for a {k}, this plant is a {kind}"),
                });
            }
            let feasible = m.fault_type != msg::Allocation::INFEASIBLE;
            let u = if feasible {
                if m.u.len() != kind.motors() {
                    return Err(ModelError::WrongLength {
                        what: "allocation u",
                        got: m.u.len(),
                        expected: kind.motors(),
                        frame: kind.name(),
                    });
                }
                if let Some(x) = m.u.iter().find(|x| !x.is_finite()) {
                    return Err(ModelError::NotFinite {
                        what: "allocation u (rpm²)",
                        value: *x,
                    });
                }
                faults.apply(&MotorVector::from_fn(|j, _| {
                    m.u.get(j).copied().unwrap_or(0.0)
                }))
            } else {
                MotorVector::zeros()
            };
            Ok(FeedForward {
                faults,
                feasible,
                u,
                fault_type: m.fault_type,
                flight_state: fs,
                message: m.message.clone(),
            })
        });
        match parsed {
            Ok(ff) => {
                self.log.report(Level::Debug, "allocation ok");
                self.latest_allocation = Some(ff);
                self.match_allocation();
                true
            }
            Err(e) => {
                self.log.report(
                    Level::Warn,
                    format!("ignoring an allocation: {e}; keeping the last good one"),
                );
                false
            }
        }
    }

    /// Update the feed-forward for the plant's fault set from the latest
    /// allocation, and fly it if no command is being followed.
    fn match_allocation(&mut self) {
        let before = self.feed_forward.as_ref().map(|f| (f.faults, f.u));
        match &self.latest_allocation {
            Some(a) if a.faults == self.faults => self.feed_forward = Some(a.clone()),
            _ => {
                if self
                    .feed_forward
                    .as_ref()
                    .is_some_and(|f| f.faults != self.faults)
                {
                    self.feed_forward = None;
                }
            }
        }
        let after = self.feed_forward.as_ref().map(|f| (f.faults, f.u));
        if self.watchdog && self.source != CommandSource::MotorCommand && before != after {
            let why = if self.last_command_at.is_none() {
                "no motor_command yet"
            } else {
                "still no motor_command"
            };
            self.fall_back(Level::Info, why);
        }
    }

    /// The command watchdog, once per control period in realtime: after
    /// `command_timeout` without a good command, fall back.
    pub fn check_commands(&mut self) {
        if !self.watchdog || self.source != CommandSource::MotorCommand {
            return;
        }
        let last = self.last_command_at.unwrap_or(0.0);
        if self.time() - last >= self.command_timeout - 1e-9 {
            let why = format!(
                "no motor_command since t = {last:.4} s (command_timeout {} s)",
                self.command_timeout
            );
            self.fall_back(Level::Warn, &why);
        }
    }

    /// Hold the feed-forward for the plant's fault set, or else the last command.
    fn fall_back(&mut self, level: Level, why: &str) {
        let t = self.time();
        let kind = self.frame.kind();
        match self.feed_forward.as_ref().filter(|f| f.feasible) {
            Some(f) => {
                self.command = self.faults.apply(&f.u);
                self.source = CommandSource::FeedForward;
                let rpm: Vec<f64> = convert::rpm_from_u(kind, &self.command)
                    .iter()
                    .map(|w| (w * 10.0).round() / 10.0)
                    .collect();
                log::log!(
                    level,
                    "t = {t:.4} s: {why}: falling back to the feed-forward of the allocation \
                     for failed motors {} (type {}, flight state θ = {}, φ = {}, c = {}): rpm {rpm:?}",
                    f.faults.label(),
                    convert::fault_type_label(f.fault_type),
                    f.flight_state.theta,
                    f.flight_state.phi,
                    f.flight_state.c,
                );
            }
            None => {
                self.source = CommandSource::LastCommand;
                let rpm: Vec<f64> = convert::rpm_from_u(kind, &self.command)
                    .iter()
                    .map(|w| (w * 10.0).round() / 10.0)
                    .collect();
                let reason = match &self.feed_forward {
                    Some(f) => format!("the allocation for them is infeasible ({})", f.message),
                    None => "no allocation for them yet".to_string(),
                };
                log::log!(
                    level,
                    "t = {t:.4} s: {why}, failed motors {}: {reason}: keeping the last command, rpm {rpm:?}",
                    self.faults.label(),
                );
            }
        }
    }

    pub fn set_command_timeout(&mut self, timeout: f64) {
        self.command_timeout = timeout;
    }

    /// Take a fault set: failed motors stop at once, `[]` restores.
    pub fn set_faults(&mut self, m: &msg::FaultSet) -> bool {
        let result = convert::fault_set_from_msg(self.frame.kind(), m)
            .and_then(|f| self.plant.set_fault_set(f).map(|()| f));
        match result {
            Ok(f) => {
                self.faults = f;
                log::info!(
                    "t = {:.4} s: fault set {} (failed motors stop at once)",
                    self.time(),
                    f.label()
                );
                self.match_allocation();
                true
            }
            Err(e) => {
                log::warn!(
                    "ignoring fault_set {:?}: {e}; keeping {}",
                    m.failed_motors,
                    self.faults.label()
                );
                false
            }
        }
    }

    /// Take a body-frame disturbance.
    pub fn set_wrench(&mut self, m: &geometry_msgs::Wrench) -> bool {
        let w = match convert::wrench_from_msg(m) {
            Ok(w) => w,
            Err(e) => {
                log::warn!("ignoring disturbance: {e}");
                return false;
            }
        };
        if let Err(e) = self.plant.set_wrench(w) {
            log::warn!("ignoring disturbance: {e}");
            return false;
        }
        self.wrench_until = (self.disturbance_duration > 0.0 && w != Wrench::default())
            .then(|| self.plant.time() + self.disturbance_duration);
        log::info!(
            "t = {:.4} s: disturbance force {:?} N, torque {:?} Nm (body frame){}",
            self.time(),
            w.force,
            w.torque,
            match self.wrench_until {
                Some(_) => format!(" for {} s", self.disturbance_duration),
                None => " until the next message".to_string(),
            }
        );
        true
    }

    pub fn set_disturbance_duration(&mut self, d: f64) {
        self.disturbance_duration = d;
    }

    /// Why the integration stopped, if it did (the last good state stays).
    pub fn halted(&self) -> Option<&str> {
        self.halted.as_deref()
    }

    /// Advance one control period holding the command. False if halted.
    pub fn advance(&mut self) -> bool {
        if self.halted.is_some() {
            return false;
        }
        for _ in 0..self.substeps {
            if let Some(end) = self.wrench_until {
                // stop the disturbance at the first step boundary at or past its end
                if self.plant.time() >= end - 1e-9 * self.h {
                    self.wrench_until = None;
                    // a zero wrench is always accepted
                    let _ = self.plant.set_wrench(Wrench::default());
                    log::info!("t = {:.4} s: disturbance ended", self.plant.time());
                }
            }
            if let Err(e) = self.plant.step(self.h, &self.command) {
                let why = format!(
                    "integration stopped at t = {:.4} s: {e}; publishing the last good state",
                    self.plant.time()
                );
                log::error!("{why}");
                self.halted = Some(why);
                return false;
            }
        }
        self.periods += 1;
        true
    }

    /// The state message at the current time.
    pub fn state_msg(&self) -> msg::MultirotorState {
        convert::state_msg(self.time(), &self.plant.state(), &self.plant.motor_rpm())
    }
}

struct Outputs {
    state: Publisher<msg::MultirotorState>,
    clock: Publisher<multirotor_msgs::rosgraph_msgs::Clock>,
    tf: Publisher<multirotor_msgs::tf2_msgs::TFMessage>,
    pose: Publisher<geometry_msgs::PoseStamped>,
    markers: Publisher<multirotor_msgs::visualization_msgs::MarkerArray>,
    next_viz: f64,
    viz_period: f64,
    errors: StatusLog,
}

impl Outputs {
    fn new(node: &mut RosNode, viz_period: f64) -> Result<Outputs, RosError> {
        Ok(Outputs {
            state: node.advertise(topics::STATE)?,
            clock: node.advertise(topics::CLOCK)?,
            tf: node.advertise(topics::TF)?,
            pose: node.advertise(topics::POSE)?,
            markers: node.advertise(topics::MARKERS)?,
            next_viz: 0.0,
            viz_period,
            errors: StatusLog::new(),
        })
    }

    fn check(&mut self, r: Result<(), RosError>) {
        match r {
            Ok(()) => {}
            Err(e) => {
                self.errors.report(Level::Warn, e.to_string());
            }
        }
    }

    /// Publish `state` and `clock`, and the visualization when due (or
    /// `force_viz`). Returns the stamp of the published state.
    fn publish(&mut self, sim: &Sim, force_viz: bool) -> Time {
        let t = sim.time();
        let m = sim.state_msg();
        let stamp = m.header.stamp.clone();
        let r = self.state.publish(m);
        self.check(r);
        let r = self.clock.publish(convert::clock_msg(t));
        self.check(r);
        if force_viz || t >= self.next_viz - 1e-12 {
            self.next_viz = t + self.viz_period;
            let st = sim.plant.state();
            let r = self.tf.publish(convert::tf_msg(t, &st));
            self.check(r);
            let r = self.pose.publish(convert::pose_msg(t, &st));
            self.check(r);
            let r = self.markers.publish(convert::markers_msg(
                t,
                &sim.frame,
                &sim.plant.motor_rpm(),
                &sim.faults,
            ));
            self.check(r);
        }
        stamp
    }
}

/// Most control periods done in one wall tick before the plant gives up
/// catching up (and lets simulated time slip behind the wall clock).
const MAX_CATCH_UP: u32 = 50;

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime (several
/// nodes can share one process, as in `loop_bench`).
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("plant_node")
        .args(ros)
        .build::<PlantParams>()?;
    let p = params.get();
    let mut sim = Sim::new(&p)?;
    let mut out = Outputs::new(&mut node, p.viz_period)?;
    let mut commands = node.subscribe(topics::MOTOR_COMMAND)?;
    let mut faults = node.subscribe(topics::FAULT_SET)?;
    let mut disturbances = node.subscribe(topics::DISTURBANCE)?;
    let mut allocations = node.subscribe(topics::ALLOCATION)?;
    log::info!(
        "{} plant, {:?} mode, RK4 step {} s × {} per control period of {} s, starting at r = {:?} m, \
         attitude {:?} rad, motors at the hover allocation ({:.1} rpm)",
        p.frame.name(),
        p.mode,
        sim.h,
        sim.substeps,
        p.control_period,
        p.initial.r,
        p.initial.x,
        sim.plant().motor_rpm().first().copied().unwrap_or(0.0),
    );

    let mut last_stamp = out.publish(&sim, true);
    let mut lockstep_timeout = secs(p.lockstep_timeout);
    let mut deadline = tokio::time::Instant::now() + lockstep_timeout;
    let mut tick = tokio::time::interval(secs(p.control_period));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    // wall-clock origin of simulated time (moved when the plant falls behind)
    let mut origin = Instant::now();
    let mut origin_t = 0.0;
    let mut lag = StatusLog::new();
    let realtime = p.mode == Mode::Realtime;

    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping at t = {:.4} s", sim.time());
                break;
            }
            _ = tick.tick(), if realtime => {
                // commands already here count before the watchdog looks
                // (the plant may have been kept off the CPU for a while)
                while let Some(Some(m)) = commands.recv().now_or_never() {
                    sim.set_command(&m);
                }
                let target = origin_t + origin.elapsed().as_secs_f64();
                let mut n = 0;
                while sim.time() + 0.5 * p.control_period <= target && n < MAX_CATCH_UP {
                    if !sim.advance() {
                        break;
                    }
                    n += 1;
                }
                sim.check_commands();
                if n == MAX_CATCH_UP {
                    lag.report(Level::Warn, "falling behind the wall clock; simulated time slips");
                    origin = Instant::now();
                    origin_t = sim.time();
                }
                // halted: the last good state goes on being published, so
                // that everyone sees where it stopped
                if n > 0 || sim.halted().is_some() {
                    last_stamp = out.publish(&sim, false);
                }
            }
            _ = tokio::time::sleep_until(deadline), if !realtime => {
                // nobody answered: publish the same state again
                log::debug!("no motor_command for {lockstep_timeout:?}; publishing the state again");
                last_stamp = out.publish(&sim, false);
                deadline = tokio::time::Instant::now() + lockstep_timeout;
            }
            Some(m) = commands.recv() => {
                if realtime {
                    sim.set_command(&m);
                } else if m.header.stamp == last_stamp {
                    if sim.set_command(&m) && sim.advance() {
                        last_stamp = out.publish(&sim, false);
                    }
                    deadline = tokio::time::Instant::now() + lockstep_timeout;
                } else {
                    log::debug!(
                        "lockstep: ignoring a motor_command stamped {:.4} s, the state is at {:.4} s",
                        m.header.stamp.as_secs_f64(),
                        last_stamp.as_secs_f64()
                    );
                }
            }
            Some(f) = faults.recv() => {
                if sim.set_faults(&f) {
                    // show the stopped motors at once (same stamp)
                    last_stamp = out.publish(&sim, true);
                }
            }
            Some(w) = disturbances.recv() => {
                sim.set_wrench(&w);
            }
            Some(a) = allocations.recv() => {
                sim.set_allocation(&a);
            }
            Some(np) = params.changed() => {
                sim.set_disturbance_duration(np.disturbance_duration);
                out.viz_period = np.viz_period;
                lockstep_timeout = secs(np.lockstep_timeout);
                sim.set_command_timeout(np.command_timeout);
            }
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("plant_node", run(ros))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn params(mode: &str) -> PlantParams {
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "mode".into(),
            multirotor_ros::ParameterValue::String(mode.into()),
        );
        PlantParams::from_values(&v).unwrap()
    }

    #[test]
    fn hovers_from_rest_and_refuses_bad_input() {
        let p = params("lockstep");
        let mut sim = Sim::new(&p).unwrap();
        for _ in 0..500 {
            assert!(sim.advance());
        }
        let s = sim.plant().state();
        assert!((s.r[2] - 3.0).abs() < 1e-9, "{s:?}");
        assert!((sim.time() - 0.5).abs() < 1e-12);
        assert!(!sim.set_command(&msg::MotorSpeeds {
            rpm: vec![1.0; 4],
            ..Default::default()
        }));
        assert!(!sim.set_command(&msg::MotorSpeeds {
            rpm: vec![f64::NAN; 6],
            ..Default::default()
        }));
        assert!(!sim.set_faults(&msg::FaultSet {
            failed_motors: vec![7]
        }));
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![1]
        }));
        assert_eq!(sim.plant().motor_rpm()[0], 0.0);
        assert_eq!(sim.state_msg().rpm[0], 0.0);
    }

    #[test]
    fn a_halted_integration_keeps_the_last_good_state() {
        let p = params("lockstep");
        let mut sim = Sim::new(&p).unwrap();
        // a pitch torque no motor can answer: θ runs into π/2 (3.19)
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(0.0, 50.0, 0.0),
            ..Default::default()
        }));
        let mut steps = 0;
        while sim.advance() {
            steps += 1;
            assert!(steps < 10_000, "never halted");
        }
        let why = sim.halted().unwrap().to_string();
        assert!(why.contains("integration stopped"), "{why}");
        let last = sim.state_msg();
        assert!(!sim.advance());
        assert_eq!(sim.state_msg(), last);
        assert!(
            last.theta.is_finite() && last.theta.abs() < std::f64::consts::FRAC_PI_2,
            "{last:?}"
        );
    }

    #[test]
    fn disturbance_for_a_duration() {
        let mut p = params("lockstep");
        p.disturbance_duration = 0.01;
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(1.0, 0.0, 0.0),
            ..Default::default()
        }));
        for _ in 0..10 {
            sim.advance();
        }
        // φ̇ = τ t / I11 after 10 ms
        let phidot = sim.plant().state().xdot[2];
        let expected = 1.0 * 0.01 / p.frame.params().inertia[0];
        assert!(
            (phidot - expected).abs() < 0.02 * expected,
            "{phidot} vs {expected}"
        );
        for _ in 0..10 {
            sim.advance();
        }
        assert_eq!(sim.plant().wrench(), &Wrench::default());
    }

    /// The allocation message for `failed` at hover (as allocator_node sends).
    fn allocation(p: &PlantParams, failed: &[u32]) -> msg::Allocation {
        let f = FaultSet::new(p.frame.kind(), failed).unwrap();
        let a = Allocator::new(p.frame.clone(), f)
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        convert::allocation_msg(0.0, &a)
    }

    fn command_msg(p: &PlantParams, rpm: f64) -> msg::MotorSpeeds {
        msg::MotorSpeeds {
            rpm: vec![rpm; p.frame.kind().motors()],
            ..Default::default()
        }
    }

    #[test]
    fn watchdog_falls_back_to_the_feed_forward_and_follows_commands_again() {
        let p = params("realtime");
        assert_eq!(p.command_timeout, DEFAULT_COMMAND_TIMEOUT);
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![1]
        }));
        let a1 = allocation(&p, &[1]);
        assert!(sim.set_allocation(&a1));
        // before the first command the plant flies that feed-forward
        assert_eq!(sim.command_source(), CommandSource::FeedForward);
        assert!(sim.set_command(&command_msg(&p, 5000.0)));
        assert_eq!(sim.command_source(), CommandSource::MotorCommand);
        // 99 periods (0.099 s) without a command: still holding it
        for _ in 0..99 {
            assert!(sim.advance());
            sim.check_commands();
        }
        assert_eq!(sim.command_source(), CommandSource::MotorCommand);
        assert_eq!(sim.command()[1], 5000.0 * 5000.0);
        // the 100th: command_timeout reached
        assert!(sim.advance());
        sim.check_commands();
        assert_eq!(sim.command_source(), CommandSource::FeedForward);
        for j in 0..6 {
            let expected = if j == 0 { 0.0 } else { a1.u[j] };
            assert_eq!(sim.command()[j], expected, "motor {}", j + 1);
        }
        assert!(sim.command()[1] > 2.7e7, "{:?}", sim.command());
        // a command again: followed at once
        assert!(sim.set_command(&command_msg(&p, 4000.0)));
        assert_eq!(sim.command_source(), CommandSource::MotorCommand);
        assert_eq!(sim.command()[2], 4000.0 * 4000.0);
        // a bad command does not reset the watchdog
        for _ in 0..50 {
            sim.advance();
            sim.check_commands();
        }
        assert!(!sim.set_command(&command_msg(&p, f64::NAN)));
        for _ in 0..50 {
            sim.advance();
            sim.check_commands();
        }
        assert_eq!(sim.command_source(), CommandSource::FeedForward);
    }

    #[test]
    fn watchdog_without_a_matching_allocation_keeps_the_last_command() {
        let p = params("realtime");
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_allocation(&allocation(&p, &[])));
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![2]
        }));
        assert!(sim.set_command(&command_msg(&p, 5100.0)));
        for _ in 0..100 {
            sim.advance();
            sim.check_commands();
        }
        // the allocation is for {} and the plant has {2}
        assert_eq!(sim.command_source(), CommandSource::LastCommand);
        assert_eq!(sim.command()[0], 5100.0 * 5100.0);
        // the allocator's answer for {2} comes: flown at once
        let a2 = allocation(&p, &[2]);
        assert!(sim.set_allocation(&a2));
        assert_eq!(sim.command_source(), CommandSource::FeedForward);
        assert_eq!(sim.command()[0], a2.u[0]);
        assert_eq!(sim.command()[1], 0.0);
        // a fault set it does not cover: the last command again
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![1, 2, 3]
        }));
        assert_eq!(sim.command_source(), CommandSource::LastCommand);
        // and an infeasible allocation for it is not flown
        let a123 = allocation(&p, &[1, 2, 3]);
        assert_eq!(a123.fault_type, msg::Allocation::INFEASIBLE);
        let held = *sim.command();
        assert!(sim.set_allocation(&a123));
        assert_eq!(sim.command_source(), CommandSource::LastCommand);
        assert_eq!(sim.command(), &held);
    }

    #[test]
    fn allocations_for_another_frame_or_malformed_are_refused() {
        let p = params("realtime");
        let mut sim = Sim::new(&p).unwrap();
        let quad = PlantParams {
            frame: Frame::thesis(FrameKind::Quad),
            ..p.clone()
        };
        assert!(!sim.set_allocation(&allocation(&quad, &[])));
        let mut bad = allocation(&p, &[]);
        bad.u.pop();
        assert!(!sim.set_allocation(&bad));
        let mut bad = allocation(&p, &[]);
        bad.u[3] = f64::INFINITY;
        assert!(!sim.set_allocation(&bad));
        let mut bad = allocation(&p, &[]);
        bad.failed_motors = vec![9];
        assert!(!sim.set_allocation(&bad));
        // the intact hover command is still what it holds
        assert!((sim.command()[0] - p.frame.hover_u()).abs() < 1e-6 * p.frame.hover_u());
    }

    #[test]
    fn lockstep_has_no_watchdog() {
        let p = params("lockstep");
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_command(&command_msg(&p, 5000.0)));
        assert!(sim.set_allocation(&allocation(&p, &[])));
        for _ in 0..200 {
            sim.advance();
            sim.check_commands();
        }
        assert_eq!(sim.command()[0], 5000.0 * 5000.0);
    }

    #[test]
    fn bad_parameters_are_refused() {
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "command_timeout".into(),
            multirotor_ros::ParameterValue::Double(0.0),
        );
        assert!(PlantParams::from_values(&v).is_err());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "mode".into(),
            multirotor_ros::ParameterValue::String("fast".into()),
        );
        assert!(PlantParams::from_values(&v).is_err());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "initial_attitude".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![
                0.0,
                std::f64::consts::FRAC_PI_2,
                0.0,
            ]),
        );
        assert!(PlantParams::from_values(&v).is_err());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "control_period".into(),
            multirotor_ros::ParameterValue::Double(1e-5),
        );
        assert!(PlantParams::from_values(&v).is_err());
    }
}
