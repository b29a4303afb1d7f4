//! `loop_bench one-process`: the three nodes as tasks of one tokio runtime.

use std::process::ExitCode;

use multirotor_model::FrameKind;
use multirotor_procs::nodes::{NodeConfig, NODES};
use multirotor_ros::RosArgs;

/// The three nodes as tasks of one tokio runtime, until SIGINT/SIGTERM.
pub fn one_process(frame: FrameKind, workers: usize) -> ExitCode {
    let rt = match multirotor_ros::runtime::runtime("loop_bench one-process", workers) {
        Ok(rt) => rt,
        Err(code) => return code,
    };
    let config = NodeConfig::lockstep(frame);
    let ros = |node: &str| {
        let mut v = vec![node.to_string()];
        v.extend(config.ros_args(node));
        RosArgs::split(v).map(|(_, r)| r)
    };
    let (p, al, st) = match (ros(NODES[0]), ros(NODES[1]), ros(NODES[2])) {
        (Ok(p), Ok(a), Ok(s)) => (p, a, s),
        _ => {
            eprintln!("loop_bench one-process: bad ROS arguments");
            return ExitCode::FAILURE;
        }
    };
    let outcomes = rt.block_on(async move {
        let plant = tokio::spawn(plant_node::node::run(p));
        let allocator = tokio::spawn(allocator_node::node::run(al));
        let stabilizer = tokio::spawn(stabilizer_node::node::run(st));
        let (x, y, z) = tokio::join!(plant, allocator, stabilizer);
        [x, y, z].map(|r| match r {
            Ok(Ok(())) => Ok(()),
            Ok(Err(e)) => Err(e.to_string()),
            Err(e) => Err(format!("task: {e}")),
        })
    });
    let mut code = ExitCode::SUCCESS;
    for (name, o) in NODES.iter().zip(outcomes) {
        if let Err(e) = o {
            eprintln!("loop_bench one-process: {name}: {e}");
            code = ExitCode::FAILURE;
        }
    }
    code
}
