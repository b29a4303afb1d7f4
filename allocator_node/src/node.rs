//! The ROS 2 node `allocator_node`: the feed-forward motor inputs for the
//! commanded flight state and the current fault set (Theorems 4, 5, 6,
//! [`multirotor_model::Allocator`]).
//!
//! | topic | type | |
//! |---|---|---|
//! | `flight_state` | `multirotor_msgs/FlightState` | subscribed (latched) |
//! | `fault_set` | `multirotor_msgs/FaultSet` | subscribed (latched) |
//! | `clock` | `rosgraph_msgs/Clock` | subscribed: stamps allocations with simulated time |
//! | `allocation` | `multirotor_msgs/Allocation` | published latched on every change and every 1/`rate` s |
//!
//! It starts from hover (Table 4.1 (ii)) and the empty fault set, so an
//! allocation is on `allocation` from the start. A flight state with NaN
//! or θ at ±π/2 (3.19), or a fault set naming a motor the frame does not
//! have, is logged and ignored: the last good inputs and allocation stay.
//! An infeasible fault set is not an error: its allocation says
//! `INFEASIBLE` and why.

use std::{process::ExitCode, time::Duration};

use log::Level;
use multirotor_model::{Allocator, FaultSet, FlightState, Frame, FrameKind};
use multirotor_msgs::{builtin_interfaces::Time, msg};
use multirotor_ros::{
    convert, topics, NodeBuilder, ParamError, ParamSpec, ParamValues, Parameters, RosArgs,
    Shutdown, StatusLog,
};

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A duration of `x` seconds kept within 1 µs ..= 10⁶ s, so that a huge or
/// tiny parameter value cannot make `Duration` or `interval` panic.
fn secs(x: f64) -> Duration {
    Duration::try_from_secs_f64(x.clamp(1e-6, 1e6)).unwrap_or(Duration::from_secs(1))
}

/// The allocator's parameters.
#[derive(Debug, Clone)]
pub struct AllocatorParams {
    /// The frame, with the motor limits the allocation respects.
    pub frame: Frame,
    /// Republish rate (Hz); 0 = only on change.
    pub rate: f64,
}

impl Parameters for AllocatorParams {
    fn declare() -> Vec<ParamSpec> {
        vec![
            ParamSpec::string("frame", "hexa")
                .read_only()
                .description("quad, hexa or octo (Tables 5.1-5.3)"),
            ParamSpec::double("u_min", 0.0)
                .read_only()
                .description("smallest motor input (rpm^2)"),
            ParamSpec::double("u_max", multirotor_model::frame::DEFAULT_U_MAX)
                .read_only()
                .description("largest motor input (rpm^2)"),
            ParamSpec::double("rate", 2.0)
                .description("republish the allocation at this rate (Hz); 0 = only on change"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let kind: FrameKind = v.parse("frame")?;
        let frame = Frame::thesis(kind)
            .with_limits(v.f64("u_min")?, v.f64("u_max")?)
            .map_err(|e| ParamError::invalid("u_min/u_max", e.to_string()))?;
        let rate = v.f64("rate")?;
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(ParamError::invalid(
                "rate",
                format!("must be ≥ 0 Hz, got {rate}"),
            ));
        }
        Ok(AllocatorParams { frame, rate })
    }
}

/// The allocator's state, without DDS: the inputs, the last good
/// allocation message and the note on the last rejected input.
pub struct AllocatorState {
    frame: Frame,
    faults: FaultSet,
    flight_state: FlightState,
    /// Simulated time of the last clock received (s).
    pub time: f64,
    /// The last good allocation, as solved.
    solved: msg::Allocation,
    /// The last input refused since the last one taken, if any.
    rejection: Option<Rejection>,
    /// `solved` with the rejection in its `rejected_*` fields and appended
    /// to its message: what is published.
    last: msg::Allocation,
}

/// A refused input: what it was, why it was refused, when (simulated time),
/// and the sentence said about it (`/rosout`, the allocation's message).
#[derive(Debug, Clone)]
struct Rejection {
    input: String,
    reason: String,
    time: f64,
    text: String,
}

impl AllocatorState {
    /// Hover with no fault.
    pub fn new(frame: Frame) -> Result<Self, BoxError> {
        let faults = FaultSet::none(frame.kind());
        let flight_state = FlightState::hover();
        let a = Allocator::new(frame.clone(), faults)?.solve(&flight_state)?;
        let solved = convert::allocation_msg(0.0, &a);
        Ok(AllocatorState {
            last: solved.clone(),
            solved,
            rejection: None,
            frame,
            faults,
            flight_state,
            time: 0.0,
        })
    }

    /// The last good allocation; `rejected_input`, `rejected_reason` and
    /// `rejected_stamp` say which input was refused last, why and when (empty
    /// once an input is taken), and its `message` ends with the same
    /// (`rejected ...: reason; keeping ...`).
    pub fn allocation(&self) -> &msg::Allocation {
        &self.last
    }

    /// Say why an input was refused, on `/rosout` and in the next allocation:
    /// `input` (e.g. `flight_state {theta: 1.4, ...}`), `reason`, and the
    /// sentence `text` for people.
    pub fn reject(&mut self, input: String, reason: String, text: String) {
        log::warn!("{text}");
        self.rejection = Some(Rejection {
            input,
            reason,
            time: self.time,
            text,
        });
        self.compose();
    }

    fn compose(&mut self) {
        self.last = self.solved.clone();
        if let Some(r) = &self.rejection {
            self.last.message = if self.last.message.is_empty() {
                r.text.clone()
            } else {
                format!("{} | {}", self.last.message, r.text)
            };
            self.last.rejected_input = r.input.clone();
            self.last.rejected_reason = r.reason.clone();
            self.last.rejected_stamp = convert::stamp(r.time);
        }
    }

    /// Solve for new inputs; on an error keep everything as it was. A
    /// flight state (a command) whose allocation is infeasible while the
    /// fault set can still hover is refused; a fault set (a fact) is always
    /// taken, infeasible or not.
    fn solve(&mut self, faults: FaultSet, fs: FlightState, command: bool) -> Result<(), String> {
        let allocator = Allocator::new(self.frame.clone(), faults).map_err(|e| e.to_string())?;
        let a = allocator.solve(&fs).map_err(|e| e.to_string())?;
        if command && !a.is_feasible() {
            let can_hover = allocator
                .solve(&FlightState::hover())
                .is_ok_and(|h| h.is_feasible());
            if can_hover {
                return Err(format!(
                    "the remaining motors {:?} cannot realize it within [u_min, u_max] ({})",
                    faults
                        .remaining_motors()
                        .iter()
                        .map(|j| j + 1)
                        .collect::<Vec<_>>(),
                    a.message
                ));
            }
        }
        self.faults = faults;
        self.flight_state = fs;
        self.solved = convert::allocation_msg(self.time, &a);
        self.rejection = None;
        self.compose();
        let m = &self.last;
        let level = if a.is_feasible() {
            Level::Info
        } else {
            Level::Warn
        };
        log::log!(
            level,
            "allocation for {} with failed motors {}: type {}, rpm {:?}, ψ̈ = {:.4} rad/s², cond {:.3e}{}",
            self.frame.name(),
            faults.label(),
            convert::fault_type_label(m.fault_type),
            m.rpm.iter().map(|w| (w * 1e4).round() / 1e4).collect::<Vec<_>>(),
            m.psi_ddot,
            m.condition_number,
            if m.message.is_empty() {
                String::new()
            } else {
                format!(" ({})", m.message)
            }
        );
        Ok(())
    }

    /// A new fault set; true if it was taken. Refused (and noted): unknown
    /// or repeated motors, more failures than the frame is treated with.
    pub fn on_fault_set(&mut self, m: &msg::FaultSet) -> bool {
        let r = convert::fault_set_from_msg(self.frame.kind(), m)
            .map_err(|e| e.to_string())
            .and_then(|f| self.solve(f, self.flight_state, false));
        match r {
            Ok(()) => true,
            Err(e) => {
                let input = format!("fault_set {:?}", m.failed_motors);
                let text = format!(
                    "rejected {input}: {e}; keeping failed motors {}",
                    self.faults.label()
                );
                self.reject(input, e, text);
                false
            }
        }
    }

    /// A new flight state; true if it was taken. Refused (and noted): NaN/∞,
    /// θ or φ at ±π/2, |c| > 100 m/s², or not realizable by the remaining
    /// motors within their limits.
    pub fn on_flight_state(&mut self, m: &msg::FlightState) -> bool {
        let r = convert::flight_state_from_msg(m)
            .map_err(|e| e.to_string())
            .and_then(|fs| self.solve(self.faults, fs, true));
        match r {
            Ok(()) => true,
            Err(e) => {
                let fs = self.flight_state;
                let input = format!(
                    "flight_state {{theta: {}, phi: {}, psi_ddot: {}, theta_ddot: {}, phi_ddot: {}, c: {}}}",
                    m.theta, m.phi, m.psi_ddot, m.theta_ddot, m.phi_ddot, m.c,
                );
                let text = format!(
                    "rejected {input}: {e}; keeping {{theta: {}, phi: {}, psi_ddot: {}, theta_ddot: {}, phi_ddot: {}, c: {}}}",
                    fs.theta, fs.phi, fs.psi_ddot, fs.theta_ddot, fs.phi_ddot, fs.c
                );
                self.reject(input, e, text);
                false
            }
        }
    }
}

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime (several
/// nodes can share one process, as in `loop_bench`).
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("allocator_node")
        .args(ros)
        .build::<AllocatorParams>()?;
    let p = params.get();
    let mut st = AllocatorState::new(p.frame.clone())?;
    let allocation = node.advertise(topics::ALLOCATION)?;
    let mut faults = node.subscribe(topics::FAULT_SET)?;
    let mut flight = node.subscribe(topics::FLIGHT_STATE)?;
    let mut clock = node.subscribe(topics::CLOCK)?;
    let mut errors = StatusLog::new();
    let mut publish = |m: &msg::Allocation| {
        if let Err(e) = allocation.publish(m.clone()) {
            errors.report(Level::Warn, e.to_string());
        }
    };
    log::info!(
        "{} allocator: hover, no failed motor; republishing every {}",
        p.frame.name(),
        if p.rate > 0.0 {
            format!("{} s", 1.0 / p.rate)
        } else {
            "change only".into()
        }
    );
    if !wait_for_latched_inputs(
        &node,
        &mut st,
        &mut faults,
        &mut flight,
        &mut clock,
        &mut shutdown,
    )
    .await
    {
        node.shutdown().await;
        return Ok(());
    }
    publish(st.allocation());
    let period = |rate: f64| secs(if rate > 0.0 { 1.0 / rate } else { 3600.0 });
    let mut tick = tokio::time::interval(period(p.rate));
    tick.tick().await;
    let mut rate = p.rate;
    // malformed messages are dropped inside the subscriptions: look at the
    // counts a few times a second and say so in the allocation
    let mut watch = tokio::time::interval(Duration::from_millis(200));
    let mut malformed = 0u64;
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            _ = tick.tick() => if rate > 0.0 { publish(st.allocation()) },
            // taken or refused, the allocation goes out: new, or the last
            // good one saying why the input was refused
            Some(m) = faults.recv() => {
                st.on_fault_set(&m);
                publish(st.allocation());
            }
            Some(m) = flight.recv() => {
                st.on_flight_state(&m);
                publish(st.allocation());
            }
            Some(c) = clock.recv() => st.time = Time::as_secs_f64(&c.clock),
            _ = watch.tick() => {
                let n = faults.dropped() + flight.dropped() + clock.dropped();
                if n > malformed {
                    malformed = n;
                    let counts = format!(
                        "fault_set {}, flight_state {}, clock {}",
                        faults.dropped(),
                        flight.dropped(),
                        clock.dropped()
                    );
                    st.reject(
                        format!("malformed messages ({counts})"),
                        format!("dropped {n} malformed message(s) so far: they do not deserialize"),
                        format!(
                            "dropped {n} malformed message(s) so far ({counts}); keeping the last good inputs"
                        ),
                    );
                    publish(st.allocation());
                }
            }
            Some(np) = params.changed() => {
                rate = np.rate;
                tick = tokio::time::interval(period(rate));
                tick.tick().await;
            }
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Wall time a new allocator listens before its first allocation (to hear
/// the plant's `clock` and so know whether a flight is on).
const CLOCK_GRACE: Duration = Duration::from_millis(500);
/// Wall time a new allocator joining a flight gives discovery to find the
/// transient-local `fault_set`/`flight_state` publishers.
const DISCOVERY_GRACE: Duration = Duration::from_millis(1500);
/// Longest a new allocator joining a flight waits for the last messages of
/// those publishers (a Fast DDS writer's history may reach a RustDDS reader
/// only with its next heartbeat, 3 s later).
const STARTUP_WAIT: Duration = Duration::from_secs(4);
/// Simulated time (s) on `clock` from which the allocator is joining a flight.
const IN_FLIGHT: f64 = 1.0;

/// Before the first allocation. A new allocator starts from hover with no
/// fault; were it to publish that at once when it was restarted in flight,
/// the stabilizer would fly it until the latched inputs arrive. So it
/// listens for `CLOCK_GRACE`; when the plant's clock is past `IN_FLIGHT`
/// (a flight is on) it goes on listening until it has heard `fault_set` and
/// `flight_state`, each for as long as it has a transient-local publisher
/// (or discovery may still find one: `DISCOVERY_GRACE`), at most
/// `STARTUP_WAIT` in all. False on SIGINT/SIGTERM.
async fn wait_for_latched_inputs(
    node: &multirotor_ros::RosNode,
    st: &mut AllocatorState,
    faults: &mut multirotor_ros::Subscription<msg::FaultSet>,
    flight: &mut multirotor_ros::Subscription<msg::FlightState>,
    clock: &mut multirotor_ros::Subscription<multirotor_msgs::rosgraph_msgs::Clock>,
    shutdown: &mut Shutdown,
) -> bool {
    let start = tokio::time::Instant::now();
    let (mut heard_faults, mut heard_flight) = (false, false);
    let mut poll = tokio::time::interval(Duration::from_millis(20));
    let mut said = false;
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping before the first allocation");
                return false;
            }
            Some(m) = faults.recv() => heard_faults |= st.on_fault_set(&m),
            Some(m) = flight.recv() => heard_flight |= st.on_flight_state(&m),
            Some(c) = clock.recv() => st.time = Time::as_secs_f64(&c.clock),
            _ = poll.tick() => {}
        }
        let waited = start.elapsed();
        if waited < CLOCK_GRACE {
            continue;
        }
        let publishers = (
            node.matched_latched_publishers(faults),
            node.matched_latched_publishers(flight),
        );
        let discovering = waited < DISCOVERY_GRACE;
        let missing: Vec<&str> = [
            (
                !heard_faults && (discovering || publishers.0 > 0),
                "fault_set",
            ),
            (
                !heard_flight && (discovering || publishers.1 > 0),
                "flight_state",
            ),
        ]
        .into_iter()
        .filter_map(|(m, name)| m.then_some(name))
        .collect();
        let done = st.time < IN_FLIGHT || missing.is_empty();
        if done || waited >= STARTUP_WAIT {
            let level = if done { Level::Info } else { Level::Warn };
            log::log!(
                level,
                "t = {:.4} s: first allocation after {:.2} s{} (heard fault_set: {heard_faults}, \
                 flight_state: {heard_flight}; transient-local publishers: {}, {})",
                st.time,
                waited.as_secs_f64(),
                if done {
                    String::new()
                } else {
                    format!(", still without {}", missing.join(" and "))
                },
                publishers.0,
                publishers.1,
            );
            return true;
        }
        if !said {
            said = true;
            log::info!(
                "t = {:.4} s: joining a flight: waiting (at most {:?}) for the latched {} \
                 before the first allocation",
                st.time,
                STARTUP_WAIT,
                missing.join(" and ")
            );
        }
    }
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("allocator_node", run(ros))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn faults_flight_states_and_bad_input() {
        let mut st = AllocatorState::new(Frame::thesis(FrameKind::Hexa)).unwrap();
        assert_eq!(st.allocation().fault_type, msg::Allocation::NONE);
        assert!(st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![1]
        }));
        let a = st.allocation().clone();
        assert_eq!(a.fault_type, msg::Allocation::TYPE_I);
        for j in [1, 2, 4, 5] {
            assert!((a.rpm[j] - 5233.8205).abs() < 1e-3, "{:?}", a.rpm);
        }
        // ω4 is zero to rounding (u4 ~ 1e-8 rpm²)
        assert_eq!(a.rpm[0], 0.0);
        assert!(a.rpm[3].abs() < 1e-3, "{:?}", a.rpm);
        // bad input keeps the last good allocation
        assert!(!st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![9]
        }));
        assert!(!st.on_flight_state(&msg::FlightState {
            theta: f64::NAN,
            ..Default::default()
        }));
        assert!(!st.on_flight_state(&msg::FlightState {
            theta: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        }));
        let kept = st.allocation();
        assert_eq!((&kept.rpm, &kept.failed_motors), (&a.rpm, &a.failed_motors));
        assert!(
            kept.rejected_input.starts_with("flight_state {theta: 1.57"),
            "{}",
            kept.rejected_input
        );
        assert!(kept.rejected_reason.contains("π/2"), "{kept:?}");
        // the text for people says the same
        assert!(
            kept.message.contains("rejected flight_state"),
            "{}",
            kept.message
        );
        // repeated motors, too many failures, φ at π/2, huge c, a tilt the
        // motors cannot hold: refused, each with its reason
        for (failed, why) in [
            (vec![2, 2], "more than once"),
            (vec![1, 2, 3, 4], "at most 3"),
            (vec![0], "does not exist"),
        ] {
            assert!(!st.on_fault_set(&msg::FaultSet {
                failed_motors: failed.clone()
            }));
            assert_eq!(
                st.allocation().rejected_input,
                format!("fault_set {failed:?}")
            );
            assert!(
                st.allocation().rejected_reason.contains(why),
                "{failed:?}: {}",
                st.allocation().rejected_reason
            );
            assert_eq!(st.allocation().failed_motors, vec![1]);
        }
        for (fs, why) in [
            (
                msg::FlightState {
                    phi: -std::f64::consts::FRAC_PI_2,
                    ..Default::default()
                },
                "sideways",
            ),
            (
                msg::FlightState {
                    c: 150.0,
                    ..Default::default()
                },
                "beyond 100",
            ),
            (
                msg::FlightState {
                    theta: 1.4,
                    ..Default::default()
                },
                "cannot realize",
            ),
            (
                msg::FlightState {
                    c: f64::INFINITY,
                    ..Default::default()
                },
                "finite",
            ),
        ] {
            assert!(!st.on_flight_state(&fs), "{fs:?}");
            assert!(
                st.allocation().rejected_reason.contains(why),
                "{fs:?}: {}",
                st.allocation().rejected_reason
            );
            assert!(st.allocation().rejected_input.starts_with("flight_state {"));
            assert_eq!(st.allocation().rpm, a.rpm);
        }
        assert!(st.on_flight_state(&msg::FlightState {
            theta: 0.0873,
            ..Default::default()
        }));
        assert_eq!(st.allocation().flight_state.theta, 0.0873);
        assert_eq!(st.allocation().failed_motors, vec![1]);
        // an accepted input clears the note
        assert!(
            !st.allocation().message.contains("rejected"),
            "{}",
            st.allocation().message
        );
        assert_eq!(st.allocation().rejected_input, "");
        assert_eq!(st.allocation().rejected_reason, "");
        assert_eq!(st.allocation().rejected_stamp, Time::default());
        // a fault set (a fact) is taken even when it leaves nothing realizable
        assert!(st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![1, 2, 3]
        }));
        assert_eq!(st.allocation().fault_type, msg::Allocation::INFEASIBLE);
        assert!(!st.allocation().message.is_empty());
        assert!(st.allocation().condition_number.is_finite());
        assert!(st.allocation().u.iter().all(|u| u.is_finite()));
    }
}
