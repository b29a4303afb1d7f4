//! What every multirotor node does with ros2-client, in one place.
//!
//! - [`convert`]: model ↔ message conversions (pure, no DDS; also used by
//!   the bag tools).
//! - [`env`](mod@env): `ROS_DOMAIN_ID` and `ROS_AUTOMATIC_DISCOVERY_RANGE` → the DDS
//!   participant (ros2-client's `Context::new()` always uses domain 0).
//! - [`args`]: `--ros-args -p name:=value --params-file F -r __ns:=/ns
//!   -r __node:=name -r from:=to --log-level L`.
//! - [`node_params`]: `frame`, `u_min`, `u_max`, declared once for every node.
//! - [`params`]: typed parameter sets, served to `ros2 param` / rclpy, with
//!   validation and change notification.
//! - [`resolve`]: a node's name, namespace and parameters from its ROS
//!   arguments, without DDS (what [`NodeBuilder::build`] does first).
//! - [`qos`], [`topics`]: the QoS profiles and the project's topics.
//! - [`logging`]: `log::info!` & co. to stderr and `/rosout`.
//! - [`shutdown`]: SIGINT / SIGTERM.
//! - [`runtime`]: what every `main` does (arguments, the tokio runtime,
//!   exit codes), and [`runtime::secs`] for durations from parameters.
//! - [`dropped`]: reporting the malformed messages the subscriptions drop.
//! - [`RosNode`]: the node, with publishers, subscriptions (async streams),
//!   waiting for matches, and clean shutdown.
//!
//! ```no_run
//! use multirotor_ros::{topics, NodeBuilder, RosArgs, RosError, Shutdown};
//!
//! # async fn run() -> Result<(), RosError> {
//! let (_own_args, ros_args) = RosArgs::from_env()?;
//! let mut shutdown = Shutdown::new()?;
//! let (mut node, _params) = NodeBuilder::new("my_node").args(ros_args).build::<()>()?;
//! let mut faults = node.subscribe(topics::FAULT_SET)?;
//! let echo = node.advertise(topics::FAULT_SET.renamed("fault_set_echo"))?;
//! loop {
//!     tokio::select! {
//!         _ = shutdown.recv() => break,
//!         Some(f) = faults.recv() => echo.publish(f)?,
//!     }
//! }
//! node.shutdown().await;
//! # Ok(()) }
//! ```
//!
//! Notes on ros2-client 0.12.1 that shaped this crate:
//! - Its default subscription QoS is best-effort keep-last 1; [`qos`] has
//!   rclpy's profiles instead.
//! - Parameter descriptions cannot be published (`describe_parameters`
//!   answers with a placeholder text); [`params::ParamSpec::description`]
//!   is for our own listings and errors.
//! - Its `use_sim_time` clock reads `/clock` as `builtin_interfaces/Time`;
//!   the bytes equal `rosgraph_msgs/Clock`, and RustDDS matches by topic name
//!   only, so a RustDDS `/clock` publisher drives it, but an rclpy one does
//!   not (Fast DDS refuses the type-name mismatch). Our vendored copy
//!   (third_party/README.md) opens that reader only while `use_sim_time` is
//!   true; upstream opens it in every node.

pub mod args;
pub mod convert;
pub mod dropped;
pub mod env;
mod error;
pub mod logging;
pub mod lost;
mod node;
pub mod node_params;
pub mod params;
pub mod qos;
pub mod resolve;
pub mod runtime;
pub mod sched;
pub mod security;
pub mod service;
pub mod shutdown;
pub mod topics;

pub use args::RosArgs;
pub use dropped::DroppedWatch;
pub use env::RosEnv;
pub use error::{BoxError, Result, RosError};
pub use logging::StatusLog;
pub use node::{NodeBuilder, Publisher, RosNode, Subscription};
pub use params::{ParamError, ParamSpec, ParamValues, Parameters, Params};
pub use ros2_client::{MessageInfo, ParameterValue, QosProfile};
pub use shutdown::{Shutdown, Signal};
pub use topics::TopicSpec;
