//! QoS profiles.
//!
//! ros2-client's own `DEFAULT_SUBSCRIPTION_QOS` is best-effort, keep-last 1,
//! which silently drops messages and differs from rclpy; never use it. These
//! profiles match what rclpy uses, so endpoints on both sides match:
//!
//! | profile | reliability | durability | history |
//! |---|---|---|---|
//! | [`default()`] | reliable | volatile | keep-last 10 (rclpy's default) |
//! | [`latched()`] | reliable | transient-local | keep-last 1 |
//!
//! A transient-local writer serves a volatile reader (offered ≥ requested),
//! so latched publishers stay compatible with rclpy's default subscriptions;
//! a transient-local *reader* would not match rclpy's default (volatile)
//! publishers, which is why [`crate::RosNode::subscribe`] reads a latched
//! topic through two readers (see there).

use ros2_client::{
    qos::{Durability, History, Reliability, WhenFull},
    QosProfile,
};

/// Depth of [`default()`], as rclpy's default profile.
pub const DEFAULT_DEPTH: usize = 10;

/// Reliable, volatile, keep-last 10: rclpy's default.
pub fn default() -> QosProfile {
    QosProfile::publisher_default()
        .reliability(Reliability::Reliable {
            when_full: WhenFull::DEFAULT,
        })
        .durability(Durability::Volatile)
        .history(History::KeepLast {
            depth: DEFAULT_DEPTH,
        })
}

/// Reliable, transient-local, keep-last 1: the last message stays available
/// to readers that join later (and ask for transient-local).
pub fn latched() -> QosProfile {
    default()
        .durability(Durability::TransientLocal)
        .history(History::KeepLast { depth: 1 })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn profiles() {
        let d = default();
        assert!(matches!(d.reliability, Reliability::Reliable { .. }));
        assert_eq!(d.durability, Durability::Volatile);
        assert_eq!(d.history, History::KeepLast { depth: 10 });
        let l = latched();
        assert!(matches!(l.reliability, Reliability::Reliable { .. }));
        assert_eq!(l.durability, Durability::TransientLocal);
        assert_eq!(l.history, History::KeepLast { depth: 1 });
    }
}
