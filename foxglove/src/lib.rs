//! `multirotor_foxglove`: watch and steer a live flight from Foxglove or
//! Lichtblick (docs/foxglove.md).
//!
//! A ROS 2 node (ros2-client, the project's [`multirotor_ros`] helpers) and
//! a Foxglove WebSocket server (the Foxglove SDK, crate `foxglove`):
//! - every topic of the node set (the recorder's list,
//!   [`multirotor_bag::record::system_topics`], `/tf_static`, and any other
//!   topic of a known type that the DDS discovery finds) is a channel with
//!   encoding `cdr` (the bytes as on the wire) and its `ros2msg` schema (the
//!   text the recorder writes into bags, [`multirotor_msgs::TypeInfo`]);
//! - the `time` capability follows `/clock`, and every message is logged at
//!   its simulated time ([`multirotor_bag::record::TimeBase`]);
//! - clients may publish `goal_pose` and `fault_set` in `cdr` or `json`
//!   ([`publish`]) and call the stabilizer's `land` as the service `/land`;
//! - both subprotocol names are accepted ([`shim`]).

pub mod bridge;
pub mod params;
pub mod publish;
pub mod shim;
