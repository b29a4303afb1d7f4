//! The ROS 2 node. (To be written: see issue "The three nodes over DDS".)

use std::process::ExitCode;

pub fn main(_ros: multirotor_ros::RosArgs) -> ExitCode {
    eprintln!("the node itself is not written yet; the one-shot subcommands work (see --help)");
    ExitCode::FAILURE
}
