//! A tiny node showing the `multirotor_ros` API.
//!
//! Subscribes `fault_set` (multirotor_msgs/msg/FaultSet), and for every
//! fault set received publishes on `fault_set/count` (std_msgs/msg/UInt32,
//! latched) the number received so far plus the parameter `offset`
//! (integer, default 0, changeable with `ros2 param set`).
//!
//! ```text
//! scripts/netns cargo run -p multirotor_ros --example echo_fault_set -- \
//!     --ros-args -p offset:=100 -r __ns:=/demo
//! ```

use std::process::ExitCode;

use multirotor_msgs::std_msgs::UInt32;
use multirotor_ros::{
    qos, topics, NodeBuilder, ParamError, ParamSpec, ParamValues, Parameters, RosArgs, RosError,
    Shutdown,
};

#[derive(Clone, Debug)]
struct EchoParams {
    offset: u32,
}

impl Parameters for EchoParams {
    fn declare() -> Vec<ParamSpec> {
        vec![ParamSpec::integer("offset", 0).description("added to the published count")]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let offset = v.i64("offset")?;
        let offset = u32::try_from(offset)
            .map_err(|_| ParamError::invalid("offset", "must be between 0 and 4294967295"))?;
        Ok(EchoParams { offset })
    }
}

async fn run() -> Result<(), RosError> {
    let (_own_args, ros_args) = RosArgs::from_env()?;
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("echo_fault_set")
        .args(ros_args)
        .build::<EchoParams>()?;
    let mut faults = node.subscribe(topics::FAULT_SET)?;
    let counts = node.publisher::<UInt32>("fault_set/count", qos::latched())?;
    log::info!(
        "listening on {}, counting on {} (offset {})",
        faults.topic(),
        counts.topic(),
        params.get().offset
    );

    let mut received: u32 = 0;
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            Some(fault_set) = faults.recv() => {
                received = received.wrapping_add(1);
                let data = received.wrapping_add(params.get().offset);
                log::info!("fault set {:?} (#{received}), publishing {data}", fault_set.failed_motors);
                counts.publish(UInt32 { data })?;
            }
            Some(p) = params.changed() => log::info!("offset is now {}", p.offset),
        }
    }
    node.shutdown().await;
    Ok(())
}

#[tokio::main]
async fn main() -> ExitCode {
    match run().await {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("echo_fault_set: {e}");
            ExitCode::FAILURE
        }
    }
}
