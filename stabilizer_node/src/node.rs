//! The DDS loop of `stabilizer_node`: [`Stabilizer`] between `allocation`
//! and `state` in, `motor_command` and `stabilizer/status` out.

use std::process::ExitCode;

use futures::StreamExt;

use multirotor_ros::{
    runtime::secs, topics, BoxError, DroppedWatch, NodeBuilder, RosArgs, Shutdown, StatusLog,
};

use crate::params::StabilizerParams;
use crate::stabilizer::Stabilizer;

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime (several
/// nodes can share one process, as in `loop_bench`).
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("stabilizer_node")
        .args(ros)
        .build::<StabilizerParams>()?;
    let p = params.get();
    let mut stab = Stabilizer::new(p.clone());
    let command = node.advertise(topics::MOTOR_COMMAND)?;
    let status = node.advertise(topics::STABILIZER_STATUS)?;
    let mut allocations = node.subscribe(topics::ALLOCATION)?;
    let mut states = node.subscribe(topics::STATE)?;
    // position hold (crate::position): goals and the land service
    let mut goals = node.subscribe(topics::GOAL_POSE)?;
    let land = node.trigger_server(topics::LAND_SERVICE)?;
    // one request stream for the node's life (a new one per select would
    // register with the reader again on every state)
    let mut land_requests = land.receive_request_stream();
    let mut errors = StatusLog::new();
    let mut tick = tokio::time::interval(secs(p.status_period));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut watch = DroppedWatch::new();
    log::info!(
        "stabilizer {}: waiting for an allocation on {} and states on {}",
        if p.active {
            "active"
        } else {
            "inactive (feed-forward only)"
        },
        allocations.topic(),
        states.topic()
    );
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            Some(m) = states.recv() => {
                if let Some((cmd, saturation_changed)) = stab.on_state(&m) {
                    command.publish_or_report(cmd, &mut errors);
                    if saturation_changed {
                        status.publish_or_report(stab.status(), &mut errors);
                    }
                }
            }
            Some(g) = goals.recv() => {
                // a refused goal is noted (rejected_*), which publishes the status below
                if stab.on_goal(&g) {
                    status.publish_or_report(stab.status(), &mut errors);
                }
            }
            Some(request) = land_requests.next() => {
                match request {
                    Ok((id, _)) => {
                        let (success, message) = stab.on_land();
                        let response = multirotor_ros::service::TriggerResponse { success, message };
                        if let Err(e) = land.async_send_response(id, response).await {
                            errors.report(log::Level::Warn, format!("cannot answer land: {e:?}"));
                        }
                        status.publish_or_report(stab.status(), &mut errors);
                    }
                    Err(e) => {
                        errors.report(log::Level::Warn, format!("land: a bad request: {e:?}"));
                    }
                }
            }
            Some(m) = allocations.recv() => {
                match stab.on_allocation(&m) {
                    Ok(true) => {
                        status.publish_or_report(stab.status(), &mut errors);
                    }
                    Ok(false) => {}
                    Err(e) => {
                        let text = format!("ignoring an allocation: {e}; keeping the last good one");
                        stab.reject("allocation", e, text);
                    }
                }
            }
            Some(np) = params.changed() => {
                if np.status_period != stab.params().status_period {
                    tick = tokio::time::interval(secs(np.status_period));
                }
                stab.on_params(np);
                status.publish_or_report(stab.status(), &mut errors);
            }
            _ = tick.tick() => {
                status.publish_or_report(stab.status(), &mut errors);
            }
            _ = watch.tick() => {
                // malformed messages are dropped inside the subscriptions
                let counts = [
                    ("allocation", allocations.dropped()),
                    ("state", states.dropped()),
                    ("goal_pose", goals.dropped()),
                ];
                if let Some(d) = watch.check(&counts) {
                    stab.set_dropped(d.total, d.text());
                }
            }
        }
        if stab.take_note_changed() {
            status.publish_or_report(stab.status(), &mut errors);
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("stabilizer_node", run(ros))
}
