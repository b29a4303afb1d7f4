//! Before the first allocation: joining a flight, wait for the latched
//! inputs.

use std::time::Duration;

use log::Level;
use multirotor_msgs::{builtin_interfaces::Time, msg, rosgraph_msgs::Clock};
use multirotor_ros::{RosNode, Shutdown, Subscription};

use crate::allocator::AllocatorState;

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
pub async fn wait_for_latched_inputs(
    node: &RosNode,
    st: &mut AllocatorState,
    faults: &mut Subscription<msg::FaultSet>,
    flight: &mut Subscription<msg::FlightState>,
    clock: &mut Subscription<Clock>,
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
