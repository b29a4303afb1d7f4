//! The figures of a run, the table (best run of each configuration, the
//! spread, the ratio one process / three processes) and the JSON.

use serde_json::{json, Value};

use crate::config::{BenchArgs, Config};
use crate::stats::Percentiles;
use multirotor_procs::nodes::NODES;

/// The targets, in every run (docs/transport.md): 5× real time at 1 kHz,
/// and state→command p99 ≤ 250 µs.
const TARGET_STEPS_PER_S: f64 = 5_000.0;
const TARGET_P99_US: f64 = 250.0;

/// CPU of one process over the window (1.0 = one core).
#[derive(Debug, Clone)]
pub struct ProcCpu {
    pub name: String,
    pub total: f64,
    pub threads: Vec<(String, f64)>,
    /// The CPUs it was allowed on (`Cpus_allowed_list`), at the window's end.
    pub cpus_allowed: Option<String>,
}

/// What the recorder did over the window.
#[derive(Debug, Clone)]
pub struct RecorderFigures {
    pub in_window: u64,
    pub per_s: f64,
    /// received, written, dropped, sequence gaps over the whole run.
    pub counts: Option<[u64; 4]>,
}

/// One run of one configuration.
#[derive(Debug, Clone)]
pub struct RunResult {
    pub config: Config,
    pub domain: u16,
    pub steps: i64,
    pub wall: f64,
    pub steps_per_s: f64,
    pub latency: Option<Percentiles>,
    pub step: Option<Percentiles>,
    pub unpaired: usize,
    pub recorder: Option<RecorderFigures>,
    pub cpu: Vec<ProcCpu>,
    /// The 1-minute load average just before the run started its processes.
    pub load_before: Option<f64>,
    /// Run under SROS2 security (`--secure`).
    pub secured: bool,
}

impl RunResult {
    pub fn cpu_of(&self, name: &str) -> Option<f64> {
        self.cpu.iter().find(|c| c.name == name).map(|c| c.total)
    }

    /// CPU of the three nodes together (one process or three).
    pub fn nodes_cpu(&self) -> Option<f64> {
        match self.config {
            Config::OneProcess => self.cpu_of("nodes"),
            Config::Separate => NODES.iter().map(|n| self.cpu_of(n)).sum(),
        }
    }

    pub fn to_json(&self) -> Value {
        let pct = |p: &Option<Percentiles>| {
            p.map(|p| json!({"p50_us": p.p50, "p99_us": p.p99, "max_us": p.max, "samples": p.n}))
        };
        json!({
            "config": self.config.key(),
            "secured": self.secured,
            "domain_id": self.domain,
            "load_before": self.load_before,
            "steps": self.steps,
            "wall_seconds": self.wall,
            "steps_per_s": self.steps_per_s,
            "state_to_command": pct(&self.latency),
            "control_step": pct(&self.step),
            "steps_without_command": self.unpaired,
            "recorder": self.recorder.as_ref().map(|r| json!({
                "messages_in_window": r.in_window,
                "messages_per_s": r.per_s,
                "received": r.counts.map(|c| c[0]),
                "written": r.counts.map(|c| c[1]),
                "dropped": r.counts.map(|c| c[2]),
                "sequence_gaps": r.counts.map(|c| c[3]),
            })),
            "cpu": self.cpu.iter().map(|c| json!({
                "process": c.name,
                "cores": c.total,
                "cpus_allowed": c.cpus_allowed,
                "threads": c.threads.iter().map(|(n, f)| json!({"name": n, "cores": f})).collect::<Vec<_>>(),
            })).collect::<Vec<_>>(),
            "nodes_cpu_cores": self.nodes_cpu(),
        })
    }
}

/// Best run (most steps/s) of a configuration and the spread of a figure.
pub struct Summary<'a> {
    pub runs: Vec<&'a RunResult>,
}

impl<'a> Summary<'a> {
    fn best(&self) -> Option<&'a RunResult> {
        self.runs
            .iter()
            .copied()
            .max_by(|a, b| a.steps_per_s.total_cmp(&b.steps_per_s))
    }
    fn spread(&self, f: &dyn Fn(&RunResult) -> Option<f64>) -> Option<(f64, f64)> {
        let v: Vec<f64> = self.runs.iter().filter_map(|r| f(r)).collect();
        if v.is_empty() {
            return None;
        }
        Some((
            v.iter().copied().fold(f64::INFINITY, f64::min),
            v.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ))
    }
}

pub type Figure = (
    &'static str,
    Box<dyn Fn(&RunResult) -> Option<f64>>,
    &'static str,
);

fn figures() -> Vec<Figure> {
    let pct = |name,
               f: fn(&RunResult) -> Option<Percentiles>,
               g: fn(Percentiles) -> f64|
     -> Figure { (name, Box::new(move |r: &RunResult| f(r).map(g)), "us") };
    let cpu = |name: &'static str, process: &'static str| -> Figure {
        (
            name,
            Box::new(move |r: &RunResult| r.cpu_of(process)),
            "cores",
        )
    };
    vec![
        (
            "control steps/s",
            Box::new(|r: &RunResult| Some(r.steps_per_s)),
            "n",
        ),
        pct("state→command p50 (µs)", |r| r.latency, |p| p.p50),
        pct("state→command p99 (µs)", |r| r.latency, |p| p.p99),
        pct("state→command max (µs)", |r| r.latency, |p| p.max),
        pct("control step p50 (µs)", |r| r.step, |p| p.p50),
        pct("control step p99 (µs)", |r| r.step, |p| p.p99),
        pct("control step max (µs)", |r| r.step, |p| p.max),
        (
            "recorder messages/s",
            Box::new(|r: &RunResult| r.recorder.as_ref().map(|x| x.per_s)),
            "n",
        ),
        cpu("CPU plant_node (cores)", "plant_node"),
        cpu("CPU allocator_node (cores)", "allocator_node"),
        cpu("CPU stabilizer_node (cores)", "stabilizer_node"),
        (
            "CPU three nodes (cores)",
            Box::new(|r: &RunResult| r.nodes_cpu()),
            "cores",
        ),
        cpu("CPU bag record (cores)", "bag"),
        cpu("CPU observer (cores)", "observer"),
    ]
}

fn fmt(x: f64, unit: &str) -> String {
    match unit {
        "cores" => format!("{x:.2}"),
        "us" => format!("{x:.0}"),
        _ => format!("{x:.0}"),
    }
}

/// The table: best run of each configuration, [min–max] over the runs, and
/// the ratio one process / three processes of the best runs.
pub fn table(a: &BenchArgs, all: &[RunResult]) -> String {
    let unsecured: Vec<RunResult> = all.iter().filter(|r| !r.secured).cloned().collect();
    let results = &unsecured[..];
    let by = |c: Config| Summary {
        runs: results.iter().filter(|r| r.config == c).collect(),
    };
    let (sep, one) = (by(Config::Separate), by(Config::OneProcess));
    let cell = |s: &Summary, f: &dyn Fn(&RunResult) -> Option<f64>, unit: &str| -> String {
        match (s.best().and_then(f), s.spread(f)) {
            (Some(v), Some((lo, hi))) if s.runs.len() > 1 => {
                format!("{} [{}–{}]", fmt(v, unit), fmt(lo, unit), fmt(hi, unit))
            }
            (Some(v), _) => fmt(v, unit),
            _ => "–".to_string(),
        }
    };
    let mut out = format!(
        "loop_bench: {} lockstep, {} control steps measured after {} warm-up steps, recorder {}, \
         {} run(s) per configuration (best run by steps/s, [min–max] over runs)\n",
        a.frame.name(),
        a.steps,
        a.warmup,
        if a.no_record { "off" } else { "on" },
        a.repeat
    );
    out += &format!(
        "{:30} | {:>24} | {:>24} | {:>9}\n",
        "", "(a) three processes", "(b) one process", "(b)/(a)"
    );
    out += &format!("{}\n", "-".repeat(30 + 3 + 24 + 3 + 24 + 3 + 9));
    for (name, f, unit) in figures() {
        let (a_best, b_best) = (sep.best().and_then(&f), one.best().and_then(&f));
        if a_best.is_none() && b_best.is_none() {
            continue;
        }
        let ratio = match (a_best, b_best) {
            (Some(x), Some(y)) if x != 0.0 => format!("{:.2}", y / x),
            _ => "–".to_string(),
        };
        out += &format!(
            "{:30} | {:>24} | {:>24} | {:>9}\n",
            name,
            cell(&sep, &f, unit),
            cell(&one, &f, unit),
            ratio
        );
    }
    for (label, s) in [("(a)", &sep), ("(b)", &one)] {
        if let Some(b) = s.best() {
            if let Some(r) = &b.recorder {
                if let Some([rec, wr, dr, gaps]) = r.counts {
                    out += &format!(
                        "{label} recorder over the whole run: received {rec}, written {wr}, dropped {dr}, sequence gaps {gaps}\n"
                    );
                }
            }
            if b.unpaired > 0 {
                out += &format!(
                    "{label} {} steps without a motor_command seen\n",
                    b.unpaired
                );
            }
            if b.config == Config::OneProcess {
                if let Some(c) = b.cpu.iter().find(|c| c.name == "nodes") {
                    let threads: Vec<String> = c
                        .threads
                        .iter()
                        .filter(|(_, f)| *f >= 0.005)
                        .map(|(n, f)| format!("{n} {f:.2}"))
                        .collect();
                    out += &format!(
                        "(b) threads of the one process (cores): {}\n",
                        threads.join(", ")
                    );
                }
            }
        }
    }
    // secured against unsecured, best run of each
    for (c, s) in secured_ratios(all) {
        out += &format!(
            "secured {}: {} steps/s [{}] against unsecured {} steps/s: ratio {}\n",
            c.label(),
            fmt_opt(s.secured_best, "steps/s"),
            s.secured_spread.map_or("–".into(), |(lo, hi)| format!(
                "{}–{}",
                fmt(lo, ""),
                fmt(hi, "")
            )),
            fmt_opt(s.unsecured_best, "steps/s"),
            s.ratio().map_or("–".into(), |r| format!("{r:.2}")),
        );
    }
    // every run against the targets, in the order run
    for r in all {
        let p99 = r.latency.map(|p| p.p99);
        let meets = r.steps_per_s >= TARGET_STEPS_PER_S && p99.is_some_and(|p| p <= TARGET_P99_US);
        out += &format!(
            "{}{} run, load {} before: {:.0} steps/s (≥ {TARGET_STEPS_PER_S:.0}), state→command p99 {} µs (≤ {TARGET_P99_US:.0}): {}\n",
            if r.secured { "secured " } else { "" },
            r.config.label(),
            r.load_before.map_or("–".to_string(), |l| format!("{l:.2}")),
            r.steps_per_s,
            p99.map(|p| format!("{p:.0}")).unwrap_or("–".into()),
            if meets { "meets" } else { "MISSES" },
        );
    }
    out
}

/// Best secured and unsecured steps/s of one configuration.
pub struct SecuredRatio {
    pub secured_best: Option<f64>,
    pub secured_spread: Option<(f64, f64)>,
    pub unsecured_best: Option<f64>,
}

impl SecuredRatio {
    /// Secured over unsecured, best runs.
    pub fn ratio(&self) -> Option<f64> {
        match (self.secured_best, self.unsecured_best) {
            (Some(s), Some(u)) if u > 0.0 => Some(s / u),
            _ => None,
        }
    }
}

/// For each configuration with a secured run: its best secured and
/// unsecured steps/s.
pub fn secured_ratios(results: &[RunResult]) -> Vec<(Config, SecuredRatio)> {
    let pick = |c: Config, secured: bool| -> Vec<f64> {
        results
            .iter()
            .filter(|r| r.config == c && r.secured == secured)
            .map(|r| r.steps_per_s)
            .collect()
    };
    let max = |v: &[f64]| v.iter().copied().reduce(f64::max);
    let min = |v: &[f64]| v.iter().copied().reduce(f64::min);
    [Config::Separate, Config::OneProcess]
        .into_iter()
        .filter_map(|c| {
            let s = pick(c, true);
            if s.is_empty() {
                return None;
            }
            let u = pick(c, false);
            Some((
                c,
                SecuredRatio {
                    secured_best: max(&s),
                    secured_spread: min(&s).zip(max(&s)),
                    unsecured_best: max(&u),
                },
            ))
        })
        .collect()
}

fn fmt_opt(v: Option<f64>, unit: &str) -> String {
    v.map_or("–".into(), |v| fmt(v, unit))
}

pub fn to_json(a: &BenchArgs, all: &[RunResult]) -> Value {
    let unsecured: Vec<RunResult> = all.iter().filter(|r| !r.secured).cloned().collect();
    let results = &unsecured[..];
    let best = |c: Config| {
        results
            .iter()
            .filter(|r| r.config == c)
            .max_by(|x, y| x.steps_per_s.total_cmp(&y.steps_per_s))
    };
    let ratio = match (best(Config::Separate), best(Config::OneProcess)) {
        (Some(x), Some(y)) => {
            let mut m = serde_json::Map::new();
            for (name, f, _) in figures() {
                if let (Some(p), Some(q)) = (f(x), f(y)) {
                    if p != 0.0 {
                        m.insert(name.to_string(), json!(q / p));
                    }
                }
            }
            Some(Value::Object(m))
        }
        _ => None,
    };
    json!({
        "frame": a.frame.name(),
        "steps": a.steps,
        "warmup": a.warmup,
        "repeat": a.repeat,
        "recorder": !a.no_record,
        "workers_one_process": a.workers,
        "recorder_priority": a.recorder_priority.name(),
        "recorder_writer_priority": a.recorder_writer_priority.name(),
        "observer_priority": a.observer_priority.name(),
        "targets": {"steps_per_s": TARGET_STEPS_PER_S, "state_to_command_p99_us": TARGET_P99_US},
        "runs": all.iter().map(RunResult::to_json).collect::<Vec<_>>(),
        "secured": secured_ratios(all).into_iter().map(|(c, s)| (c.key().to_string(), json!({
            "steps_per_s": s.secured_best,
            "unsecured_steps_per_s": s.unsecured_best,
            "ratio": s.ratio(),
        }))).collect::<serde_json::Map<_, _>>(),
        "best": {
            "separate": best(Config::Separate).map(RunResult::to_json),
            "one_process": best(Config::OneProcess).map(RunResult::to_json),
        },
        "ratio_one_process_over_separate": ratio,
    })
}

#[cfg(test)]
mod secured_tests {
    use super::*;

    fn run(config: Config, secured: bool, steps_per_s: f64) -> RunResult {
        RunResult {
            config,
            domain: 0,
            steps: 1000,
            wall: 1.0,
            steps_per_s,
            latency: None,
            step: None,
            unpaired: 0,
            recorder: None,
            cpu: Vec::new(),
            load_before: None,
            secured,
        }
    }

    #[test]
    fn secured_runs_are_compared_with_the_best_unsecured_and_kept_out_of_the_main_table() {
        let runs = [
            run(Config::Separate, false, 1000.0),
            run(Config::Separate, true, 450.0),
            run(Config::Separate, false, 1200.0),
            run(Config::Separate, true, 600.0),
            run(Config::OneProcess, false, 2000.0),
        ];
        let r = secured_ratios(&runs);
        assert_eq!(r.len(), 1, "no secured one-process run");
        let (c, s) = &r[0];
        assert_eq!(*c, Config::Separate);
        assert_eq!(
            (s.secured_best, s.unsecured_best),
            (Some(600.0), Some(1200.0))
        );
        assert_eq!(s.secured_spread, Some((450.0, 600.0)));
        assert_eq!(s.ratio(), Some(0.5));
        let j = to_json(&crate::config::BenchArgs::parse_for_test(), &runs);
        assert_eq!(j["best"]["separate"]["steps_per_s"], 1200.0);
        assert_eq!(j["secured"]["separate"]["ratio"], 0.5);
        assert_eq!(j["runs"].as_array().map(Vec::len), Some(5));
    }
}
