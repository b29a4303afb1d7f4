//! The ROS 2 node `detector_node`: finds failed motors from what a flight
//! controller measures, never from the truth (docs/detection.md), with
//! [`multirotor_model::detect::Detector`].
//!
//! | topic | type | |
//! |---|---|---|
//! | `state` | `multirotor_msgs/MultirotorState` | subscribed: the estimate (attitude, velocity for the drag) |
//! | `imu` | `sensor_msgs/Imu` | subscribed: gyro and accelerometer, one sample per control period |
//! | `motor_command` | `multirotor_msgs/MotorSpeeds` | subscribed: the commanded speeds the prediction runs on |
//! | `detected_fault_set` | `multirotor_msgs/FaultSet` | published latched on every change (empty at start) |
//! | `detector/status` | `multirotor_msgs/DetectorStatus` | residual, candidates, confidence, every `status_period` and on each change |
//!
//! It never reads `state_truth` or `fault_set`. `multirotor_launch --detect`
//! starts it and remaps the allocator's and the stabilizer's `fault_set` to
//! `detected_fault_set`. A malformed or non-finite message is counted and
//! dropped; the detector keeps its state.
//!
//! The crate: [`params`], [`detector`] (the node's state, no DDS),
//! [`node`] (the DDS loop), [`cli`] (the binary's command line; `sweep`
//! runs the detection sweep offline).

pub mod cli;
pub mod detector;
pub mod node;
pub mod params;

pub use detector::DetectorState;
pub use params::DetectorParams;
