//! Percentiles of latency samples.

/// p50, p99 and max of `samples` (nanoseconds) by the nearest-rank method,
/// in microseconds; None when there are none.
pub fn summary_us(samples: &[i64]) -> Option<Percentiles> {
    if samples.is_empty() {
        return None;
    }
    let mut s = samples.to_vec();
    s.sort_unstable();
    let rank = |p: f64| {
        let i = (p * s.len() as f64).ceil() as usize;
        s[i.clamp(1, s.len()) - 1] as f64 / 1e3
    };
    Some(Percentiles {
        p50: rank(0.50),
        p99: rank(0.99),
        max: s[s.len() - 1] as f64 / 1e3,
        n: s.len(),
    })
}

/// A latency distribution in microseconds.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Percentiles {
    pub p50: f64,
    pub p99: f64,
    pub max: f64,
    /// How many samples.
    pub n: usize,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nearest_rank() {
        assert_eq!(summary_us(&[]), None);
        let v: Vec<i64> = (1..=1000).rev().map(|i| i * 1000).collect();
        let p = summary_us(&v).unwrap();
        assert_eq!((p.p50, p.p99, p.max, p.n), (500.0, 990.0, 1000.0, 1000));
        let p = summary_us(&[7000]).unwrap();
        assert_eq!((p.p50, p.p99, p.max), (7.0, 7.0, 7.0));
    }
}
