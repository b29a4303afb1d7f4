//! The simulation behind the node, without DDS: the model plant
//! ([`multirotor_model::Plant`], RK4 over the 12 states of Theorems 1, 2),
//! the held command with its watchdog, and the disturbance.

use std::time::Instant;

use log::Level;
use multirotor_model::{
    wind::Turbulence, Allocator, FaultSet, FlightState, Frame, ModelError, MotorVector, Plant,
    Wrench,
};
use multirotor_msgs::{geometry_msgs, msg};
use multirotor_ros::{convert, StatusLog};

use crate::params::{Mode, PlantParams};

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
    /// Realtime with `wait_for_command`: no good command yet, the initial
    /// state is held (nothing is integrated, simulated time stays).
    waiting: bool,
    /// The last allocation received, and the last one usable for the
    /// plant's fault set (same failed motors when it arrived or since).
    latest_allocation: Option<FeedForward>,
    feed_forward: Option<FeedForward>,
    /// The true states of the last `state_delay` control periods.
    delayed: DelayLine,
    /// The turbulence about the mean wind, kept when a `wind` message moves
    /// the mean: (intensity, seed), None for a steady wind.
    turbulence: Option<(Option<Turbulence>, u64)>,
    /// The mean wind flown (m/s, world): the parameter's, then the last good `wind` message's.
    wind: [f64; 3],
}

/// The largest wind a `wind` message may ask for (m/s): storm force
/// (Beaufort 11 ends at 32.6 m/s); the drag model means nothing beyond.
pub const MAX_WIND: f64 = 30.0;

/// The states of the last `periods` control periods and the current one,
/// oldest first: what the plant publishes on `state` with a `state_delay`
/// (the true state, or with `sensor_noise` the estimate, [`crate::sensing`]).
#[derive(Debug, Clone, Default)]
pub struct DelayLine {
    periods: usize,
    states: std::collections::VecDeque<msg::MultirotorState>,
}

impl DelayLine {
    /// A delay of `periods` control periods (0: none, nothing is kept).
    pub fn new(periods: usize) -> Self {
        DelayLine {
            periods,
            states: std::collections::VecDeque::with_capacity(periods + 1),
        }
    }

    /// The delay in control periods.
    pub fn periods(&self) -> usize {
        self.periods
    }

    /// Take the state of a control period; one with the same stamp as the
    /// last taken replaces it (a state published again).
    pub fn push(&mut self, m: msg::MultirotorState) {
        if self.periods == 0 {
            return;
        }
        if self
            .states
            .back()
            .is_some_and(|b| b.header.stamp == m.header.stamp)
        {
            self.states.pop_back();
        }
        self.states.push_back(m);
        while self.states.len() > self.periods + 1 {
            self.states.pop_front();
        }
    }

    /// What to publish now: the state `periods` ago (before there is one,
    /// the oldest taken) stamped as `current`; `current` itself without a
    /// delay.
    pub fn output(&self, current: msg::MultirotorState) -> msg::MultirotorState {
        match self.states.front() {
            Some(old) if self.periods > 0 => {
                let mut m = old.clone();
                m.header.stamp = current.header.stamp;
                m
            }
            _ => current,
        }
    }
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
        // the plant's truth may differ from the frame the other nodes assume
        let mut plant = Plant::new(p.mismatch.truth_dynamics(&p.frame, faults)?, p.initial, u0)?
            .with_ground(p.ground)?
            .with_failed_motor_time_constant(p.failed_motor_time_constant)?;
        let turbulence = match (p.turbulence_seed, p.turbulence) {
            (None, None) => None,
            (seed, t) => Some((t, seed.unwrap_or(0))),
        };
        match turbulence {
            None => plant.set_wind(p.wind)?,
            Some((t, seed)) => plant.set_turbulent_wind_of(p.wind, t, seed)?,
        }
        let substeps = ((p.control_period / p.step).round() as usize).max(1);
        let mut sim = Sim {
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
            waiting: p.mode == Mode::Realtime && p.wait_for_command,
            latest_allocation: None,
            feed_forward: None,
            delayed: DelayLine::new(Self::delay_periods(p)),
            turbulence,
            wind: p.wind,
        };
        let first = sim.true_state_msg();
        sim.delayed.push(first);
        Ok(sim)
    }

    /// `state_delay` in whole control periods.
    pub fn delay_periods(p: &PlantParams) -> usize {
        (p.state_delay / p.control_period).round() as usize
    }

    pub fn plant(&self) -> &Plant {
        &self.plant
    }

    /// The frame flown.
    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// The plant's fault set.
    pub fn faults(&self) -> &FaultSet {
        &self.faults
    }

    /// The RK4 step (s): the control period split into whole steps.
    pub fn rk4_step(&self) -> f64 {
        self.h
    }

    /// RK4 steps per control period.
    pub fn substeps(&self) -> usize {
        self.substeps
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
    pub fn command(&self) -> &MotorVector {
        &self.command
    }

    /// Take a motor command; false (and logged) if it is bad.
    pub fn set_command(&mut self, m: &msg::MotorSpeeds) -> bool {
        let allow_negative = self.frame.params().u_min < 0.0;
        match convert::u_from_motor_speeds(self.frame.kind(), m, allow_negative) {
            Ok(u) => {
                self.command = u;
                if self.waiting {
                    self.waiting = false;
                    log::info!(
                        "first motor_command: the plant flies from t = {:.4} s (it held its initial state until now)",
                        self.time()
                    );
                }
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
        let own = self.frame.is_described().then_some(&self.frame);
        let parsed = convert::allocation_inputs_from_msg(m, own).and_then(|(k, faults, fs, _)| {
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

    /// Take a fault set: failed motors stop at once (or spin down with the
    /// `failed_motor_time_constant` parameter), `[]` restores; its partial
    /// faults (degraded, stuck motors) replace the earlier ones.
    pub fn set_faults(&mut self, m: &msg::FaultSet) -> bool {
        let result = convert::faults_from_msg(&self.frame, m).and_then(|(f, p)| {
            self.plant.set_fault_set(f)?;
            self.plant.set_partial_faults(p.clone())?;
            Ok((f, p))
        });
        match result {
            Ok((f, p)) => {
                self.faults = f;
                log::info!(
                    "t = {:.4} s: fault set {}{}{}",
                    self.time(),
                    f.label(),
                    if p.is_empty() { "" } else { ", " },
                    p.label()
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

    /// Take a `wind` message: the mean wind (m/s, world frame) from now on,
    /// in place of the `wind` parameter; the turbulence, if any, goes on
    /// about the new mean (its filters start again). Refused and logged, the
    /// last good wind kept, when a component is not finite, the speed is
    /// above [`MAX_WIND`], or the frame is not the world's (`world` or empty).
    pub fn set_wind(&mut self, m: &geometry_msgs::Vector3Stamped) -> bool {
        let w = [m.vector.x, m.vector.y, m.vector.z];
        let speed = (w[0] * w[0] + w[1] * w[1] + w[2] * w[2]).sqrt();
        let frame = m.header.frame_id.as_str();
        let why = if !w.iter().all(|c| c.is_finite()) {
            Some("a component is not finite".to_string())
        } else if speed > MAX_WIND {
            Some(format!(
                "{speed:.1} m/s is above the largest wind taken, {MAX_WIND} m/s (storm force)"
            ))
        } else if !(frame.is_empty() || frame == "world") {
            Some(format!(
                "frame `{frame}`: the wind is given in the world frame (`world` or empty)"
            ))
        } else {
            None
        };
        if let Some(why) = why {
            log::warn!(
                "t = {:.4} s: refusing wind {w:?}: {why}; keeping {:?} m/s",
                self.time(),
                self.wind
            );
            return false;
        }
        let done = match self.turbulence {
            None => self.plant.set_wind(w),
            Some((t, seed)) => self.plant.set_turbulent_wind_of(w, t, seed),
        };
        if let Err(e) = done {
            log::warn!("t = {:.4} s: refusing wind {w:?}: {e}", self.time());
            return false;
        }
        self.wind = w;
        log::info!(
            "t = {:.4} s: wind {w:?} m/s (world) from the wind topic, in place of the wind parameter{}",
            self.time(),
            if self.turbulence.is_some() {
                ", with the turbulence about it"
            } else {
                ""
            }
        );
        true
    }

    /// The mean wind flown now (m/s, world).
    pub fn wind(&self) -> [f64; 3] {
        self.wind
    }

    pub fn set_disturbance_duration(&mut self, d: f64) {
        self.disturbance_duration = d;
    }

    /// Realtime with `wait_for_command`: holding the initial state until
    /// the first good `motor_command` (`state.waiting_for_command`).
    pub fn waiting_for_command(&self) -> bool {
        self.waiting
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
                if disturbance_over(self.plant.time(), end, self.h) {
                    self.wrench_until = None;
                    // a zero wrench is always accepted
                    let _ = self.plant.set_wrench(Wrench::default());
                    log::info!("t = {:.4} s: disturbance ended", self.plant.time());
                }
            }
            let touchdowns = self.plant.touchdowns();
            if let Err(e) = self.plant.step(self.h, &self.command) {
                let why = format!(
                    "integration stopped at t = {:.4} s: {e}; publishing the last good state",
                    self.plant.time()
                );
                log::error!("{why}");
                self.halted = Some(why);
                return false;
            }
            if self.plant.touchdowns() != touchdowns {
                if let Some(td) = self.plant.last_touchdown() {
                    log::warn!(
                        "t = {:.4} s: touchdown on the ground at {:.3} m/s vertical, {:.3} m/s horizontal, tilt {:.4} rad",
                        td.time,
                        td.impact_speed,
                        td.horizontal_speed,
                        td.tilt
                    );
                }
            }
        }
        self.periods += 1;
        if self.delayed.periods() > 0 {
            let m = self.true_state_msg();
            self.delayed.push(m);
        }
        true
    }

    /// The state message the plant publishes without `sensor_noise`: the
    /// state `state_delay` ago (before it, the first state) stamped now;
    /// without a delay the state now.
    pub fn state_msg(&self) -> msg::MultirotorState {
        self.delayed.output(self.true_state_msg())
    }

    /// The state message at the current time.
    pub fn true_state_msg(&self) -> msg::MultirotorState {
        let mut m = convert::state_msg(self.time(), &self.plant.state(), &self.plant.motor_rpm());
        m.on_ground = self.plant.on_ground();
        m.impact_speed = self.plant.last_touchdown().map_or(0.0, |t| t.impact_speed);
        convert::plant_attitude(&mut m, &self.plant);
        m.waiting_for_command = self.waiting;
        m
    }
}

/// Most control periods done in one wall tick before the plant gives up
/// catching up (and lets simulated time slip behind the wall clock).
pub const MAX_CATCH_UP: u32 = 50;

/// Realtime pacing: simulated time follows the wall clock from where it
/// started (moved when the plant falls behind).
pub struct WallClock {
    origin: Instant,
    origin_t: f64,
    lag: StatusLog,
}

impl WallClock {
    /// Simulated time 0 is now.
    pub fn new() -> WallClock {
        WallClock {
            origin: Instant::now(),
            origin_t: 0.0,
            lag: StatusLog::new(),
        }
    }

    /// Advance `sim` by the control periods it is behind the wall clock (at
    /// most [`MAX_CATCH_UP`]; beyond, simulated time slips and that is
    /// said), calling `each` after every period (the node publishes its
    /// `state` there: one per control period, caught-up periods included),
    /// then run the command watchdog. Returns the periods done.
    pub fn catch_up(&mut self, sim: &mut Sim, mut each: impl FnMut(&Sim)) -> u32 {
        let target = self.origin_t + self.origin.elapsed().as_secs_f64();
        let mut n = 0;
        while sim.time() + 0.5 * sim.period <= target && n < MAX_CATCH_UP {
            if !sim.advance() {
                break;
            }
            each(sim);
            n += 1;
        }
        sim.check_commands();
        if n == MAX_CATCH_UP {
            self.lag.report(
                Level::Warn,
                "falling behind the wall clock; simulated time slips",
            );
            self.origin = Instant::now();
            self.origin_t = sim.time();
        }
        n
    }
}

impl Default for WallClock {
    fn default() -> Self {
        Self::new()
    }
}

/// Whether a timed disturbance ending at `end` is over at `time`, a sum of
/// steps `h`: the step boundary nearest its end ends it (the sum drifts off
/// the exact multiples; a tolerance much below h would end most pulses one
/// step late).
fn disturbance_over(time: f64, end: f64, h: f64) -> bool {
    time >= end - 0.5 * h
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::params::DEFAULT_COMMAND_TIMEOUT;
    use multirotor_model::FrameKind;
    use multirotor_ros::{ParamValues, Parameters};

    fn params(mode: &str) -> PlantParams {
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "mode".into(),
            multirotor_ros::ParameterValue::String(mode.into()),
        );
        PlantParams::from_values(&v).unwrap()
    }

    #[test]
    fn a_late_tick_catches_up_with_one_state_per_control_period() {
        let p = params("realtime");
        let mut sim = Sim::new(&p).unwrap();
        let mut wall = WallClock::new();
        // the tick comes 7.2 control periods late
        wall.origin -= std::time::Duration::from_secs_f64(7.2 * p.control_period);
        let mut seen = Vec::new();
        let n = wall.catch_up(&mut sim, |s| {
            seen.push(s.state_msg().header.stamp.as_secs_f64())
        });
        // periods whose middle has passed: 7 (up to 7.2 periods of wall time,
        // plus what the test itself took)
        assert!(n >= 7, "{n}");
        assert_eq!(seen.len() as u32, n, "one state per period caught up");
        for (k, t) in seen.iter().enumerate() {
            assert!(
                (t - (k + 1) as f64 * p.control_period).abs() < 1e-9,
                "{seen:?}"
            );
        }
    }

    /// A pulse of 20 ms lasts 80 steps of 0.25 ms (the default step), also
    /// late in a flight, where the summed time has drifted off the exact
    /// multiples (a tolerance of 1e-9 h gave 81 from about 100 s on).
    #[test]
    fn a_timed_disturbance_ends_on_the_step_nearest_its_end() {
        let h = 1e-3 / 4.0;
        let mut t = 0.0;
        for start in [1.0, 100.0, 256.0, 500.0] {
            while t < start - 0.5 * h {
                t += h;
            }
            let end = t + 0.02;
            let mut steps = 0;
            while !disturbance_over(t, end, h) {
                t += h;
                steps += 1;
            }
            assert_eq!(steps, 80, "from {start} s");
        }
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
            failed_motors: vec![7],
            ..Default::default()
        }));
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![1],
            ..Default::default()
        }));
        assert_eq!(sim.plant().motor_rpm()[0], 0.0);
        assert_eq!(sim.state_msg().rpm[0], 0.0);
    }

    #[test]
    fn a_tumble_through_theta_pi_2_keeps_flying_and_a_halt_keeps_the_last_good_state() {
        let p = params("lockstep");
        let mut sim = Sim::new(&p).unwrap();
        // a pitch torque no motor can answer: θ runs into π/2 (3.19), and on
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(0.0, 5.0, 0.0),
            ..Default::default()
        }));
        let mut charts = std::collections::BTreeSet::new();
        for _ in 0..600 {
            assert!(sim.advance(), "{:?}", sim.halted());
            let m = sim.state_msg();
            charts.insert(m.attitude_chart);
            for v in [m.psi, m.theta, m.phi, m.psi_dot, m.theta_dot, m.phi_dot] {
                assert!(v.is_finite(), "{m:?}");
            }
            let q = &m.orientation;
            let n = q.w * q.w + q.x * q.x + q.y * q.y + q.z * q.z;
            assert!((n - 1.0).abs() < 1e-9, "{m:?}");
        }
        assert!(
            charts.contains(&msg::MultirotorState::ATTITUDE_CHART_QUATERNION)
                && charts.contains(&msg::MultirotorState::ATTITUDE_CHART_EULER),
            "{charts:?}"
        );
        // a torque beyond any number: the integration stops, the last good state stays
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(0.0, 1e308, 1e308),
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
        assert!(last.theta.is_finite(), "{last:?}");
    }

    #[test]
    fn a_state_delay_publishes_the_state_that_long_ago_stamped_now() {
        let mut p = params("lockstep");
        p.state_delay = 0.005;
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(0.1, 0.0, 0.0),
            ..Default::default()
        }));
        let mut truth = Vec::new();
        for _ in 0..20 {
            sim.advance();
            truth.push(sim.true_state_msg());
        }
        let m = sim.state_msg();
        assert!((m.header.stamp.as_secs_f64() - 0.020).abs() < 1e-9);
        // 5 periods late: the state of t = 15 ms
        assert_eq!(m.phi_dot, truth[14].phi_dot);
        assert_ne!(m.phi_dot, truth[19].phi_dot);
    }

    /// With `sensor_noise` the delay is on the estimate published on
    /// `state`; `state_truth` (the true state now) is not delayed.
    #[test]
    fn with_sensor_noise_the_estimate_is_delayed_and_the_truth_is_not() {
        let mut p = params("lockstep");
        p.state_delay = 0.005;
        p.sensor_noise = Some(3);
        let mut sim = Sim::new(&p).unwrap();
        let mut sensing =
            crate::sensing::Sensing::new(p.control_period, 3, Sim::delay_periods(&p)).unwrap();
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(1.0, 0.0, 0.0),
            ..Default::default()
        }));
        let mut truth = Vec::new();
        let mut measured = Vec::new();
        for _ in 0..20 {
            sim.advance();
            truth.push(sim.true_state_msg());
            measured.push(sensing.measure(&sim, "base_link").0);
        }
        let m = measured.last().unwrap();
        assert!((m.header.stamp.as_secs_f64() - 0.020).abs() < 1e-9);
        // φ̇ grows by τ/I11 · 5 ms over the delay: the estimate is the one of
        // t = 15 ms (gyro noise well below the growth), the truth is now
        let growth = truth[19].phi_dot - truth[14].phi_dot;
        assert!(growth > 0.1, "{growth}");
        assert!(
            (m.phi_dot - truth[14].phi_dot).abs() < 0.1 * growth,
            "{} vs {} (now {})",
            m.phi_dot,
            truth[14].phi_dot,
            truth[19].phi_dot
        );
        // the first five estimates are the first one, restamped
        for (k, e) in measured.iter().enumerate().take(5) {
            assert_eq!(e.phi_dot, measured[0].phi_dot, "{k}");
            assert!((e.header.stamp.as_secs_f64() - 0.001 * (k + 1) as f64).abs() < 1e-9);
        }
        // without the delay the estimate follows the truth at once
        let mut sim = Sim::new(&params("lockstep")).unwrap();
        let mut sensing = crate::sensing::Sensing::new(p.control_period, 3, 0).unwrap();
        assert!(sim.set_wrench(&geometry_msgs::Wrench {
            torque: geometry_msgs::Vector3::new(1.0, 0.0, 0.0),
            ..Default::default()
        }));
        for _ in 0..20 {
            sim.advance();
        }
        let now = sensing.measure(&sim, "base_link").0;
        let t = sim.true_state_msg();
        assert!((now.phi_dot - t.phi_dot).abs() < 0.1 * growth);
    }

    #[test]
    fn a_wind_message_moves_the_wind_and_a_bad_one_keeps_the_last() {
        let mut sim = Sim::new(&params("lockstep")).unwrap();
        let msg = |x: f64, y: f64, z: f64, frame: &str| geometry_msgs::Vector3Stamped {
            header: multirotor_msgs::std_msgs::Header::new(Default::default(), frame),
            vector: geometry_msgs::Vector3::new(x, y, z),
        };
        assert!(sim.set_wind(&msg(4.0, 0.0, 0.0, "world")));
        assert_eq!(sim.wind(), [4.0, 0.0, 0.0]);
        assert_eq!(sim.plant().wind(), [4.0, 0.0, 0.0]);
        // the air moves the hovering vehicle downwind (no stabilizer here)
        for _ in 0..200 {
            sim.advance();
        }
        assert!(
            sim.plant().state().rdot[0] > 0.01,
            "{:?}",
            sim.plant().state()
        );
        for bad in [
            msg(f64::NAN, 0.0, 0.0, ""),
            msg(0.0, f64::INFINITY, 0.0, ""),
            msg(25.0, 20.0, 0.0, ""),
            msg(1.0, 0.0, 0.0, "base_link"),
        ] {
            assert!(!sim.set_wind(&bad), "{bad:?}");
            assert_eq!(sim.wind(), [4.0, 0.0, 0.0]);
            assert_eq!(sim.plant().wind(), [4.0, 0.0, 0.0]);
        }
        assert!(sim.set_wind(&msg(0.0, -3.0, 0.5, "")));
        assert_eq!(sim.plant().wind(), [0.0, -3.0, 0.5]);
        // with turbulence it goes on about the new mean
        let mut p = params("lockstep");
        p.turbulence_seed = Some(2);
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_wind(&msg(5.0, 0.0, 0.0, "world")));
        sim.advance();
        let w = sim.plant().wind();
        assert!(w[0] != 5.0 && (w[0] - 5.0).abs() < 3.0, "{w:?}");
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
            failed_motors: vec![1],
            ..Default::default()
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
    fn realtime_waits_for_the_first_command_with_the_fault_set_applied() {
        let p = params("realtime");
        assert!(p.wait_for_command);
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.waiting_for_command());
        let first = sim.state_msg();
        assert!(first.waiting_for_command);
        // a fault set meanwhile is applied: the state shows motor 1 stopped
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![1],
            ..Default::default()
        }));
        let m = sim.state_msg();
        assert!(
            m.waiting_for_command && m.rpm[0] == 0.0 && m.rpm[1] > 0.0,
            "{m:?}"
        );
        assert_eq!(
            (m.position, m.header.stamp),
            (first.position, first.header.stamp)
        );
        // a bad command does not end the wait, a good one does
        assert!(!sim.set_command(&command_msg(&p, f64::NAN)));
        assert!(sim.waiting_for_command());
        assert!(sim.set_command(&command_msg(&p, 4000.0)));
        assert!(!sim.waiting_for_command() && !sim.state_msg().waiting_for_command);
        // lockstep, and realtime with wait_for_command off, never wait
        assert!(!Sim::new(&params("lockstep")).unwrap().waiting_for_command());
        let mut off = params("realtime");
        off.wait_for_command = false;
        assert!(!Sim::new(&off).unwrap().waiting_for_command());
    }

    #[test]
    fn watchdog_without_a_matching_allocation_keeps_the_last_command() {
        let p = params("realtime");
        let mut sim = Sim::new(&p).unwrap();
        assert!(sim.set_allocation(&allocation(&p, &[])));
        assert!(sim.set_faults(&msg::FaultSet {
            failed_motors: vec![2],
            ..Default::default()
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
            failed_motors: vec![1, 2, 3],
            ..Default::default()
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
}
