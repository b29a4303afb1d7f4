//! Messages a latched publisher announced and never delivered.
//!
//! A reliable, transient-local DDS reader knows which samples a writer's
//! HEARTBEATs announced. When the writer goes away (a `ros2 topic pub --once`
//! process ending) with some of them still not received, the vendored RustDDS
//! raises the DDS `SampleLost` status with the writer and the newest lost
//! sample (third_party/README.md). A [`Subscription`](crate::Subscription)
//! reads its readers' statuses every [`STATUS_PERIOD`] while it is polled,
//! when no reader has a sample waiting, and counts a loss
//! unless it has already delivered a message from that publisher as new as
//! the newest lost one (on a latched topic, a newer message supersedes an
//! older one). docs/transport.md says when this happens and what to do.

use std::time::Duration;

/// How often a subscription looks at its readers' statuses (their channel
/// holds a few dozen events: a match and an unmatch per short-lived writer).
pub const STATUS_PERIOD: Duration = Duration::from_millis(100);

/// Whether a `SampleLost` report of a publisher, whose newest lost sample is
/// `last_lost`, means a message missed: `delivered` is the sequence number of
/// the newest message the subscription delivered from that publisher, if any.
pub fn missed(delivered: Option<i64>, last_lost: i64) -> bool {
    delivered.is_none_or(|d| d < last_lost)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_loss_counts_unless_something_as_new_was_delivered() {
        // a one-shot publisher whose only message never came
        assert!(missed(None, 1));
        // the newest lost is newer than anything delivered
        assert!(missed(Some(2), 3));
        // the lost sample was older than one delivered (e.g. through the
        // subscription's other reader): superseded, nothing missed
        assert!(!missed(Some(3), 3));
        assert!(!missed(Some(5), 3));
    }
}
