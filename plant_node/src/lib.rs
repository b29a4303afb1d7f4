//! The `plant_node` ROS 2 node as a library: [`node::run`] runs it on the
//! caller's tokio runtime, so that one process can run several nodes
//! (`loop_bench`); the `plant_node` binary is `main.rs` around it.

pub mod node;
