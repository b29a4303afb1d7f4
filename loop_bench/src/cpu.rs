//! CPU time of processes and their threads from `/proc/PID/stat` and
//! `/proc/PID/task/TID/stat` (utime + stime, in clock ticks), and the CPUs a
//! process may run on (`Cpus_allowed_list` of `/proc/PID/status`).

use std::collections::BTreeMap;

/// Clock ticks per second of `/proc` times (`sysconf(_SC_CLK_TCK)`, 100 on Linux).
pub fn ticks_per_second() -> f64 {
    match nix::unistd::sysconf(nix::unistd::SysconfVar::CLK_TCK) {
        Ok(Some(t)) if t > 0 => t as f64,
        _ => 100.0,
    }
}

/// The command name and utime + stime (ticks) of one `stat` line, or None
/// if it does not parse. The name is in parentheses and may itself contain
/// spaces or parentheses, so the fields are counted from the last `)`.
pub fn parse_stat(line: &str) -> Option<(String, u64)> {
    let open = line.find('(')?;
    let close = line.rfind(')')?;
    let name = line.get(open + 1..close)?.to_string();
    // after ")": state(3) ppid(4) ... utime(14) stime(15)
    let fields: Vec<&str> = line.get(close + 1..)?.split_whitespace().collect();
    let utime: u64 = fields.get(11)?.parse().ok()?;
    let stime: u64 = fields.get(12)?.parse().ok()?;
    Some((name, utime + stime))
}

/// CPU ticks of one process: in total, and summed per thread name.
#[derive(Debug, Clone, Default)]
pub struct Sample {
    pub total: u64,
    pub threads: BTreeMap<String, u64>,
    /// Its main thread's `Cpus_allowed_list` (`0-1`, `0`, `1,3`).
    pub cpus_allowed: Option<String>,
}

/// The `Cpus_allowed_list` of a `/proc/PID/status` text.
pub fn parse_cpus_allowed(status: &str) -> Option<String> {
    status
        .lines()
        .find_map(|l| l.strip_prefix("Cpus_allowed_list:"))
        .map(|v| v.trim().to_string())
}

/// Read the process `pid` now; None if it is gone.
pub fn sample(pid: u32) -> Option<Sample> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let (_, total) = parse_stat(&stat)?;
    let mut threads = BTreeMap::new();
    if let Ok(dir) = std::fs::read_dir(format!("/proc/{pid}/task")) {
        for entry in dir.flatten() {
            let path = entry.path().join("stat");
            if let Some((name, t)) = std::fs::read_to_string(path)
                .ok()
                .as_deref()
                .and_then(parse_stat)
            {
                *threads.entry(name).or_insert(0) += t;
            }
        }
    }
    let cpus_allowed = std::fs::read_to_string(format!("/proc/{pid}/status"))
        .ok()
        .as_deref()
        .and_then(parse_cpus_allowed);
    Some(Sample {
        total,
        threads,
        cpus_allowed,
    })
}

/// CPU used between two samples, as a fraction of one core over `wall`
/// seconds: the process total and per thread name (largest first).
pub fn usage(start: &Sample, end: &Sample, wall: f64) -> (f64, Vec<(String, f64)>) {
    let tps = ticks_per_second();
    let frac = |ticks: u64| ticks as f64 / tps / wall.max(1e-9);
    let mut threads: Vec<(String, f64)> = end
        .threads
        .iter()
        .map(|(name, t)| {
            let before = start.threads.get(name).copied().unwrap_or(0);
            (name.clone(), frac(t.saturating_sub(before)))
        })
        .filter(|(_, f)| *f > 0.0)
        .collect();
    threads.sort_by(|a, b| b.1.total_cmp(&a.1));
    (frac(end.total.saturating_sub(start.total)), threads)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stat_lines() {
        let line = "4242 (tokio-runtime-w) S 1 4242 4242 0 -1 4194560 1203 0 0 0 157 43 0 0 20 0 9 0 1234 0 0";
        assert_eq!(parse_stat(line), Some(("tokio-runtime-w".to_string(), 200)));
        // a name with spaces and a parenthesis
        let line = "7 (spin a) b)) R 1 7 7 0 -1 0 0 0 0 0 5 6 0 0 20 0 1 0 1 0 0";
        assert_eq!(parse_stat(line), Some(("spin a) b)".to_string(), 11)));
        assert_eq!(parse_stat("7 (x) R 1 2"), None);
        assert_eq!(parse_stat(""), None);
    }

    #[test]
    fn cpus_allowed_of_a_status() {
        let status =
            "Name:\tplant_node\nCpus_allowed:\t1\nCpus_allowed_list:\t0\nMems_allowed:\t1\n";
        assert_eq!(parse_cpus_allowed(status), Some("0".to_string()));
        assert_eq!(parse_cpus_allowed("Name:\tx\n"), None);
        // our own process: whatever it is, it is there
        let own = std::fs::read_to_string("/proc/self/status").unwrap();
        assert!(parse_cpus_allowed(&own).is_some_and(|l| !l.is_empty()));
    }

    #[test]
    fn usage_per_thread() {
        let tps = ticks_per_second() as u64;
        let start = Sample {
            total: 10,
            threads: [("a".to_string(), 10)].into(),
            cpus_allowed: None,
        };
        let end = Sample {
            total: 10 + 2 * tps,
            threads: [("a".to_string(), 10 + tps), ("b".to_string(), tps)].into(),
            cpus_allowed: None,
        };
        let (total, threads) = usage(&start, &end, 4.0);
        assert!((total - 0.5).abs() < 1e-12);
        assert_eq!(threads.len(), 2);
        assert!((threads[0].1 - 0.25).abs() < 1e-12);
    }
}
