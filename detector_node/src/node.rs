//! The DDS loop of `detector_node`: [`DetectorState`] between `state`,
//! `imu`, `motor_command` in and `detected_fault_set`, `detector/status` out.

use std::process::ExitCode;

use multirotor_ros::{
    runtime::secs, topics, BoxError, DroppedWatch, NodeBuilder, RosArgs, Shutdown, StatusLog,
};

use crate::detector::{input_types, DetectorState};
use crate::params::DetectorParams;

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime.
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("detector_node")
        .args(ros)
        .build::<DetectorParams>()?;
    let p = params.get();
    let mut st = DetectorState::new(p.clone())?;
    let detected = node.advertise(topics::DETECTED_FAULT_SET)?;
    let status = node.advertise(topics::DETECTOR_STATUS)?;
    let mut states = node.subscribe(topics::STATE)?;
    let mut imu = node.subscribe(topics::IMU)?;
    let mut commands = node.subscribe(topics::MOTOR_COMMAND)?;
    let mut errors = StatusLog::new();
    // the empty set first, so that a remapped allocator starts from it
    detected.publish_or_report(st.detected(), &mut errors);
    let mut tick = tokio::time::interval(secs(p.status_period));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut watch = DroppedWatch::new();
    log::info!(
        "{} detector: reading {} on {}, {} on {}, {} on {}",
        p.frame.name(),
        input_types()[0],
        states.topic(),
        input_types()[1],
        imu.topic(),
        input_types()[2],
        commands.topic()
    );
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            Some(m) = commands.recv() => {
                st.on_command(&m);
            }
            Some(m) = states.recv() => {
                if let Some(f) = st.on_state(&m) {
                    detected.publish_or_report(f, &mut errors);
                    status.publish_or_report(st.status(), &mut errors);
                }
            }
            Some(m) = imu.recv() => {
                if let Some(f) = st.on_imu(&m) {
                    detected.publish_or_report(f, &mut errors);
                    status.publish_or_report(st.status(), &mut errors);
                }
            }
            _ = tick.tick() => {
                status.publish_or_report(st.status(), &mut errors);
            }
            _ = watch.tick() => {
                let counts = [
                    ("state", states.dropped()),
                    ("imu", imu.dropped()),
                    ("motor_command", commands.dropped()),
                ];
                if let Some(d) = watch.check(&counts) {
                    st.set_dropped(d.total, d.text());
                    status.publish_or_report(st.status(), &mut errors);
                }
            }
            Some(np) = params.changed() => {
                if np.status_period != st.params().status_period {
                    tick = tokio::time::interval(secs(np.status_period));
                    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
                }
                // the status period alone: the detector goes on (a soak
                // raises the rate mid-flight, scripts/soak_detect.sh)
                if st.params().differs_only_in_status_period(&np) {
                    st.set_status_period(np.status_period);
                    continue;
                }
                // a new window or threshold starts a new detector with what it found
                let found = st.detected_set();
                match DetectorState::new(np) {
                    Ok(next) if found.is_empty() => st = next,
                    Ok(_) => log::warn!(
                        "new detector parameters apply after a restart: {} is detected",
                        found.label()
                    ),
                    Err(e) => log::warn!("refusing the new parameters: {e}"),
                }
            }
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("detector_node", run(ros))
}
