//! Services: `std_srvs/srv/Trigger` (the stabilizer's `land`), hand-written
//! because the message generator (msgs/build.rs) reads `.msg` files only.
//!
//! The service uses the "Enhanced" RPC-over-DDS mapping, as ros2-client's own
//! parameter services do; rclpy's Fast DDS clients speak it.

use ros2_client::{
    qos::{Durability, History, WhenFull},
    Name, QosProfile, Server, ServiceMapping, ServiceTypeName,
};
use serde::{Deserialize, Serialize};

use crate::{error::RosError, node::RosNode};

/// `std_srvs/srv/Trigger` request: empty (a ROS 2 empty structure carries one
/// byte on the wire, `structure_needs_at_least_one_member`).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerRequest {
    pub structure_needs_at_least_one_member: u8,
}
impl ros2_client::Message for TriggerRequest {}

/// `std_srvs/srv/Trigger` response.
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct TriggerResponse {
    pub success: bool,
    pub message: String,
}
impl ros2_client::Message for TriggerResponse {}

/// A `std_srvs/srv/Trigger` server.
pub type TriggerServer = Server<TriggerRequest, TriggerResponse>;

/// rclpy's default service QoS: reliable, volatile, keep last 10.
fn service_qos() -> QosProfile {
    QosProfile::publisher_default()
        .reliability_reliable(WhenFull::DEFAULT)
        .durability(Durability::Volatile)
        .history(History::KeepLast { depth: 10 })
}

/// A `std_srvs/srv/Trigger` client.
pub type TriggerClient = ros2_client::Client<TriggerRequest, TriggerResponse>;

impl RosNode {
    /// `name` resolved (relative names go under the namespace, remaps apply as
    /// for topics) and parsed; an error names it.
    fn service_name(&self, name: &str) -> Result<(String, Name), RosError> {
        let full = self.resolve_topic(name)?;
        let n = Name::parse(&full).map_err(|e| RosError::TopicName {
            name: full.clone(),
            reason: e.to_string(),
        })?;
        Ok((full, n))
    }

    /// A `std_srvs/srv/Trigger` server on `name` (relative names go under
    /// the namespace, remaps apply as for topics).
    pub fn trigger_server(&mut self, name: &str) -> Result<TriggerServer, RosError> {
        let (full, n) = self.service_name(name)?;
        self.ros2_node()
            .create_server::<TriggerRequest, TriggerResponse>(
                ServiceMapping::Enhanced,
                &n,
                &trigger_type(),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| create_error("service", full, e))
    }

    /// A `std_srvs/srv/Trigger` client of `name` (resolved as for
    /// [`RosNode::trigger_server`]).
    pub fn trigger_client(&mut self, name: &str) -> Result<TriggerClient, RosError> {
        let (full, n) = self.service_name(name)?;
        self.ros2_node()
            .create_client::<TriggerRequest, TriggerResponse>(
                ServiceMapping::Enhanced,
                &n,
                &trigger_type(),
                service_qos(),
                service_qos(),
            )
            .map_err(|e| create_error("service client", full, e))
    }
}

fn trigger_type() -> ServiceTypeName {
    ServiceTypeName::new("std_srvs", "Trigger")
}

fn create_error(what: &'static str, topic: String, e: impl std::fmt::Display) -> RosError {
    RosError::Create {
        what,
        topic,
        reason: e.to_string(),
    }
}
