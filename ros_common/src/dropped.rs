//! Reporting malformed messages. A [`Subscription`](crate::Subscription)
//! drops what does not deserialize and counts it; a node looks at the counts
//! a few times a second ([`DroppedWatch::tick`]) and says so in its status
//! when the total grew ([`DroppedWatch::check`]).

use std::time::Duration;

/// How often the counts are looked at.
pub const WATCH_PERIOD: Duration = Duration::from_millis(200);

/// Watches the dropped-message counts of a node's subscriptions.
pub struct DroppedWatch {
    tick: tokio::time::Interval,
    total: u64,
}

/// The counts, when their total grew since the last report.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Dropped {
    /// Malformed messages dropped so far, over every subscription.
    pub total: u64,
    /// Per subscription: `fault_set 1, flight_state 2, clock 0`.
    pub counts: String,
}

impl Dropped {
    /// `dropped N malformed message(s) so far (fault_set 1, ...)`.
    pub fn text(&self) -> String {
        format!(
            "dropped {} malformed message(s) so far ({})",
            self.total, self.counts
        )
    }
}

impl DroppedWatch {
    /// A watch looking every [`WATCH_PERIOD`] (needs a tokio runtime).
    pub fn new() -> DroppedWatch {
        DroppedWatch {
            tick: tokio::time::interval(WATCH_PERIOD),
            total: 0,
        }
    }

    /// The next time to look (cancel-safe, for `tokio::select!`).
    pub async fn tick(&mut self) {
        self.tick.tick().await;
    }

    /// The counts `(name, dropped so far)` of the subscriptions, if their
    /// total grew since the last call that returned some.
    pub fn check(&mut self, counts: &[(&str, u64)]) -> Option<Dropped> {
        let total: u64 = counts.iter().map(|(_, n)| n).sum();
        if total <= self.total {
            return None;
        }
        self.total = total;
        Some(Dropped {
            total,
            counts: counts
                .iter()
                .map(|(name, n)| format!("{name} {n}"))
                .collect::<Vec<_>>()
                .join(", "),
        })
    }
}

impl Default for DroppedWatch {
    fn default() -> Self {
        Self::new()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[tokio::test]
    async fn reports_only_when_the_total_grows() {
        let mut w = DroppedWatch::new();
        assert_eq!(w.check(&[("a", 0), ("b", 0)]), None);
        let d = w.check(&[("a", 1), ("b", 2)]).unwrap();
        assert_eq!(d.total, 3);
        assert_eq!(d.text(), "dropped 3 malformed message(s) so far (a 1, b 2)");
        assert_eq!(w.check(&[("a", 1), ("b", 2)]), None);
        assert_eq!(w.check(&[("a", 2), ("b", 2)]).map(|d| d.total), Some(4));
    }
}
