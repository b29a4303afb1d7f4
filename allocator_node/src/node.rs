//! The DDS loop of `allocator_node`: [`AllocatorState`] between the
//! subscriptions and the latched `allocation`.

use std::process::ExitCode;

use multirotor_msgs::builtin_interfaces::Time;
use multirotor_ros::{
    runtime::secs, topics, BoxError, DroppedWatch, NodeBuilder, RosArgs, Shutdown, StatusLog,
};

use crate::allocator::AllocatorState;
use crate::params::AllocatorParams;
use crate::startup::wait_for_latched_inputs;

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
    let mut publish = |st: &AllocatorState| {
        allocation.publish_or_report(st.allocation().clone(), &mut errors);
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
    publish(&st);
    let period = |rate: f64| secs(if rate > 0.0 { 1.0 / rate } else { 3600.0 });
    let mut tick = tokio::time::interval(period(p.rate));
    tick.tick().await;
    let mut rate = p.rate;
    // malformed messages are dropped inside the subscriptions: look at the
    // counts a few times a second and say so in the allocation
    let mut watch = DroppedWatch::new();
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            _ = tick.tick() => if rate > 0.0 { publish(&st) },
            // taken or refused, the allocation goes out: new, or the last
            // good one saying why the input was refused
            Some(m) = faults.recv() => {
                st.on_fault_set(&m);
                publish(&st);
            }
            Some(m) = flight.recv() => {
                st.on_flight_state(&m);
                publish(&st);
            }
            Some(c) = clock.recv() => st.time = Time::as_secs_f64(&c.clock),
            _ = watch.tick() => {
                let counts = [
                    ("fault_set", faults.dropped()),
                    ("flight_state", flight.dropped()),
                    ("clock", clock.dropped()),
                ];
                if let Some(d) = watch.check(&counts) {
                    st.reject(
                        format!("malformed messages ({})", d.counts),
                        format!("dropped {} malformed message(s) so far: they do not deserialize", d.total),
                        format!("{}; keeping the last good inputs", d.text()),
                    );
                    publish(&st);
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

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("allocator_node", run(ros))
}
