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

/// The allocator's state, without DDS: the inputs and the last good
/// allocation message.
pub struct AllocatorState {
    frame: Frame,
    faults: FaultSet,
    flight_state: FlightState,
    /// Simulated time of the last clock received (s).
    pub time: f64,
    last: msg::Allocation,
}

impl AllocatorState {
    /// Hover with no fault.
    pub fn new(frame: Frame) -> Result<Self, BoxError> {
        let faults = FaultSet::none(frame.kind());
        let flight_state = FlightState::hover();
        let a = Allocator::new(frame.clone(), faults)?.solve(&flight_state)?;
        Ok(AllocatorState {
            last: convert::allocation_msg(0.0, &a),
            frame,
            faults,
            flight_state,
            time: 0.0,
        })
    }

    /// The last good allocation.
    pub fn allocation(&self) -> &msg::Allocation {
        &self.last
    }

    /// Solve for new inputs; on an error keep everything as it was.
    fn solve(&mut self, faults: FaultSet, fs: FlightState) -> Result<(), String> {
        let a = Allocator::new(self.frame.clone(), faults)
            .and_then(|al| al.solve(&fs))
            .map_err(|e| e.to_string())?;
        self.faults = faults;
        self.flight_state = fs;
        self.last = convert::allocation_msg(self.time, &a);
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

    /// A new fault set; true if it was taken.
    pub fn on_fault_set(&mut self, m: &msg::FaultSet) -> bool {
        let r = convert::fault_set_from_msg(self.frame.kind(), m)
            .map_err(|e| e.to_string())
            .and_then(|f| self.solve(f, self.flight_state));
        match r {
            Ok(()) => true,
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

    /// A new flight state; true if it was taken.
    pub fn on_flight_state(&mut self, m: &msg::FlightState) -> bool {
        let r = convert::flight_state_from_msg(m)
            .map_err(|e| e.to_string())
            .and_then(|fs| self.solve(self.faults, fs));
        match r {
            Ok(()) => true,
            Err(e) => {
                log::warn!(
                    "ignoring flight_state {m:?}: {e}; keeping {:?}",
                    self.flight_state
                );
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
    publish(st.allocation());
    let period = |rate: f64| secs(if rate > 0.0 { 1.0 / rate } else { 3600.0 });
    let mut tick = tokio::time::interval(period(p.rate));
    tick.tick().await;
    let mut rate = p.rate;
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            _ = tick.tick() => if rate > 0.0 { publish(st.allocation()) },
            Some(m) = faults.recv() => if st.on_fault_set(&m) { publish(st.allocation()) },
            Some(m) = flight.recv() => if st.on_flight_state(&m) { publish(st.allocation()) },
            Some(c) = clock.recv() => st.time = Time::as_secs_f64(&c.clock),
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
        assert_eq!(st.allocation(), &a);
        assert!(st.on_flight_state(&msg::FlightState {
            theta: 0.0873,
            ..Default::default()
        }));
        assert_eq!(st.allocation().flight_state.theta, 0.0873);
        assert_eq!(st.allocation().failed_motors, vec![1]);
    }
}
