//! `plant_node sweep`: the fault-tolerance map. Every fault set of the
//! chosen frames (the thesis's 300 by default) is flown for a fixed time
//! from each standard disturbance ([`multirotor_model::sweep`]), in
//! parallel on all cores (rayon), one CSV row per flight, a JSON summary, a
//! printed table and one PNG (fault sets × outcome). `--shard I/N` flies
//! one deterministic share of the list; `plant_node sweep merge` joins the
//! shards' CSVs (docs/sweep.md).

mod files;
mod grid;
mod map;
mod uncertain;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::time::Instant;

use clap::{Args, Subcommand};
use multirotor_cli::{Calculator, GainArgs};
use multirotor_model::scenario::StabilizerConfig;
use multirotor_model::sweep::{self, Disturbance, Flight, FrameSets, Row, SweepConfig};
use multirotor_model::{FaultSet, Frame, ModelError};
use rayon::prelude::*;
use serde_json::{json, Value};

pub use files::{read_rows, write_rows};

/// `plant_node sweep [OPTIONS]` or `plant_node sweep merge …`.
#[derive(Debug, Clone, Args)]
#[command(args_conflicts_with_subcommands = true)]
pub struct SweepCommand {
    #[command(subcommand)]
    pub merge: Option<SweepSub>,
    #[command(flatten)]
    pub args: SweepArgs,
}

#[derive(Debug, Clone, Subcommand)]
pub enum SweepSub {
    /// Join the CSVs of a sweep's shards into one (and its summary and map).
    Merge(MergeArgs),
}

/// What to sweep and where to write it.
#[derive(Debug, Clone, Args)]
pub struct SweepArgs {
    /// Frames to sweep, repeatable: quad, hexa, octo, one with a spin
    /// pattern such as hexa-ppnnpn, or a vehicle file (`--vehicle FILE`,
    /// docs/vehicle.md) (default: quad, hexa, octo).
    #[arg(long = "frame", alias = "vehicle", value_name = "FRAME|FILE")]
    pub frames: Vec<String>,
    /// Every fault set with at most K failed motors (default: those the
    /// thesis treats, n ≤ 2p − 2, hexa n ≤ 3; a vehicle file n ≤ motors − 2).
    #[arg(long, value_name = "K")]
    pub max_failures: Option<usize>,
    /// A fault set to fly, repeatable, failed motors comma separated
    /// (`--failed 1,2 --failed 3`; `none` = intact); needs exactly one
    /// --frame. Default: every fault set of the thesis (n ≤ 2p − 2, hexa n ≤ 3).
    #[arg(long = "failed", value_name = "MOTORS")]
    pub failed: Vec<String>,
    /// Disturbances to fly from, repeatable (default: the standard six): pitch+1deg,
    /// pitch-1deg, roll+1deg, roll-1deg, torque-impulse, force-step; the upsets
    /// upside-down, on-side, pitch80-tumbling (from 50 m), or `upset` for all three.
    #[arg(long = "disturbance", value_name = "NAME")]
    pub disturbances: Vec<String>,
    /// Fly only share I of N (0 ≤ I < N): the flights whose index ≡ I mod N.
    #[arg(long, value_name = "I/N")]
    pub shard: Option<String>,
    /// Flight time (s).
    #[arg(long, default_value_t = 10.0)]
    pub duration: f64,
    /// Hold the position too, as `simulate --stabilize` does (docs/position.md);
    /// off by default: the map's "held" asks the attitude to settle within 1 mrad.
    #[arg(long)]
    pub position_hold: bool,
    /// No disturbance rejection: the loop without integral action (docs/disturbance.md).
    #[arg(long)]
    pub no_integral: bool,
    /// RK4 step and control period (s).
    #[arg(long, default_value_t = 1e-3)]
    pub step: f64,
    /// Start altitude (m).
    #[arg(long, default_value_t = 2.0)]
    pub altitude: f64,
    /// The thesis's drag-free model (docs/physics.md).
    #[arg(long)]
    pub no_drag: bool,
    /// Motor lag time constant (s); default 0.03, 0 = instantaneous.
    #[arg(long)]
    pub motor_time_constant: Option<f64>,
    #[command(flatten)]
    pub gain: GainArgs,
    /// Worker threads (default: every core).
    #[arg(long)]
    pub threads: Option<usize>,
    /// The CSV, one row per flight.
    #[arg(short, long, default_value = "sweep.csv")]
    pub output: PathBuf,
    /// The JSON summary (default: the CSV's path with .json).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// The map (default: the CSV's path with .png).
    #[arg(long)]
    pub png: Option<PathBuf>,
    /// Draw no map.
    #[arg(long)]
    pub no_png: bool,
    /// Skip the single-threaded reference runs (no speed ratio).
    #[arg(long)]
    pub no_baseline: bool,
    /// Print the JSON summary on stdout instead of the table.
    #[arg(long)]
    pub json: bool,
    /// Partial faults (docs/partial_faults.md): every held fault set with
    /// each remaining motor degraded to STEP, 2 STEP, … below 1, each flight
    /// against the tolerance bounds; at most 20,000 flights.
    #[arg(long, value_name = "STEP")]
    pub effectiveness_grid: Option<f64>,
    /// The robustness map: fly every fault set on `--draws` plants drawn from
    /// the ranges in this YAML file, with position hold (docs/uncertainty.md).
    #[arg(long, value_name = "FILE")]
    pub uncertainty: Option<PathBuf>,
    /// With --uncertainty: plants drawn per fault set (default 60).
    #[arg(long, value_name = "N")]
    pub draws: Option<usize>,
    /// With --uncertainty: the seed of the draws (default 0).
    #[arg(long, value_name = "S")]
    pub seed: Option<u64>,
    /// With --uncertainty: the position error counts from this time (s;
    /// default half the flight).
    #[arg(long, value_name = "T")]
    pub stats_from: Option<f64>,
    /// With --uncertainty: a draw holds when it stays within this distance
    /// (m, 3-D) of its start from --stats-from on.
    #[arg(long, default_value_t = multirotor_model::uncertainty::DEFAULT_HOLD_RADIUS)]
    pub hold_radius: f64,
}

/// `plant_node sweep merge A.csv B.csv … -o all.csv`.
#[derive(Debug, Clone, Args)]
pub struct MergeArgs {
    /// The shards' CSVs.
    #[arg(required = true)]
    pub inputs: Vec<PathBuf>,
    /// The merged CSV.
    #[arg(short, long)]
    pub output: PathBuf,
    /// The JSON summary (default: the CSV's path with .json).
    #[arg(long)]
    pub summary: Option<PathBuf>,
    /// The map (default: the CSV's path with .png).
    #[arg(long)]
    pub png: Option<PathBuf>,
    #[arg(long)]
    pub no_png: bool,
    /// Write what there is even if flights are missing (a shard not given).
    #[arg(long)]
    pub partial: bool,
    #[arg(long)]
    pub json: bool,
}

/// An error of the sweep: the model's, or a file's.
fn file_error(path: &Path, e: impl std::fmt::Display) -> ModelError {
    ModelError::InvalidParameter {
        name: path.display().to_string(),
        reason: e.to_string(),
    }
}

fn bad(name: &str, reason: String) -> ModelError {
    ModelError::InvalidParameter {
        name: name.into(),
        reason,
    }
}

/// `I/N` → (I, N).
fn parse_shard(s: &str) -> Result<(usize, usize), ModelError> {
    let parse = |x: &str| x.trim().parse::<usize>().ok();
    match s.split_once('/').map(|(i, n)| (parse(i), parse(n))) {
        Some((Some(i), Some(n))) if n > 0 && i < n => Ok((i, n)),
        _ => Err(bad(
            "shard",
            format!("'{s}': give I/N with 0 ≤ I < N, e.g. 0/4"),
        )),
    }
}

/// A `--failed` value: `1,2`, or `none` / empty for the intact vehicle.
fn parse_failed(frame: &Frame, s: &str) -> Result<FaultSet, ModelError> {
    let s = s.trim();
    if s.is_empty() || s.eq_ignore_ascii_case("none") {
        return Ok(FaultSet::none(frame.kind()));
    }
    let motors = s
        .split(',')
        .map(|m| {
            m.trim()
                .parse::<u32>()
                .map_err(|_| bad("failed", format!("'{s}': '{m}' is not a motor number")))
        })
        .collect::<Result<Vec<u32>, _>>()?;
    FaultSet::from_list(frame.kind(), &motors)
}

impl SweepArgs {
    /// `--threads`, default every core; at least 1.
    fn threads(&self) -> Result<usize, ModelError> {
        let threads = self
            .threads
            .unwrap_or_else(|| std::thread::available_parallelism().map_or(1, |n| n.get()));
        if threads == 0 {
            return Err(bad("threads", "must be at least 1".into()));
        }
        Ok(threads)
    }

    fn frames(&self) -> Result<Vec<FrameSets>, ModelError> {
        let names: Vec<String> = if self.frames.is_empty() {
            ["quad", "hexa", "octo"].map(String::from).to_vec()
        } else {
            self.frames.clone()
        };
        if !self.failed.is_empty() && names.len() != 1 {
            return Err(bad(
                "failed",
                format!(
                    "--failed lists are for one frame; give exactly one --frame (got {})",
                    names.len()
                ),
            ));
        }
        names
            .iter()
            .map(|name| {
                let mut f = multirotor_model::vehicle::load(name)?;
                if self.no_drag {
                    f = f.with_drag(None)?;
                }
                if let Some(tau) = self.motor_time_constant {
                    f = f.with_motor_time_constant(tau)?;
                }
                let sets = if let (true, Some(k)) = (self.failed.is_empty(), self.max_failures) {
                    Some(
                        FaultSet::all(f.kind())
                            .into_iter()
                            .filter(|s| s.count() <= k)
                            .collect(),
                    )
                } else if self.failed.is_empty() {
                    None
                } else {
                    Some(
                        self.failed
                            .iter()
                            .map(|s| parse_failed(&f, s))
                            .collect::<Result<Vec<_>, _>>()?,
                    )
                };
                Ok((f, sets))
            })
            .collect()
    }

    fn disturbances(&self) -> Result<Vec<Disturbance>, ModelError> {
        if self.disturbances.is_empty() {
            return Ok(Disturbance::ALL.to_vec());
        }
        let mut v = Vec::new();
        for d in &self.disturbances {
            if d.trim() == "upset" {
                v.extend(Disturbance::UPSET);
            } else {
                v.push(d.parse()?);
            }
        }
        Ok(v)
    }

    fn config(&self) -> Result<SweepConfig, ModelError> {
        for (name, v) in [
            ("duration", self.duration),
            ("step", self.step),
            ("altitude", self.altitude),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return Err(bad(name, format!("must be positive and finite, got {v}")));
            }
        }
        if self.duration / self.step > 1e8 {
            return Err(bad(
                "step",
                format!(
                    "{} s in steps of {} s is more than 1e8 steps a flight",
                    self.duration, self.step
                ),
            ));
        }
        Ok(SweepConfig {
            duration: self.duration,
            step: self.step,
            altitude: self.altitude,
            stabilizer: StabilizerConfig {
                design: self.gain.design()?,
                ..StabilizerConfig::default()
            },
            position_hold: self.position_hold,
            integral: !self.no_integral,
        })
    }
}

/// The machine and its load, for the speed figures.
fn machine() -> Value {
    let cpus = std::thread::available_parallelism().map_or(1, |n| n.get());
    let model = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split_once(':'))
                .map(|(_, m)| m.trim().to_string())
        })
        .unwrap_or_default();
    json!({"cpus": cpus, "cpu_model": model, "load_average": multirotor_ros::sched::load_average()})
}

/// CPU time (user + system) this process has used so far (s), from
/// /proc/self/stat in USER_HZ = 100 ticks (Linux), if known.
fn cpu_seconds() -> Option<f64> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    // the fields after the command name, which is in parentheses
    let rest = stat.rsplit_once(')')?.1;
    let f: Vec<&str> = rest.split_whitespace().collect();
    let utime: f64 = f.get(11)?.parse().ok()?;
    let stime: f64 = f.get(12)?.parse().ok()?;
    Some((utime + stime) / 100.0)
}

/// What [`fly_all`] flew: the rows in the list's order, and the wall and CPU
/// seconds the parallel part took (CPU over wall is how many cores the
/// workers had between them: the machine may be shared).
pub(crate) struct Flown<R> {
    pub rows: Vec<R>,
    pub wall: f64,
    pub cpu: Option<f64>,
}

/// Fly every item of `items` with `fly` on a pool of `threads` workers, the
/// rows in the items' order whatever the threads do, with a progress bar
/// (`what`, counted in `unit`) when stderr is a terminal. The scaffolding
/// the fault-set map and the robustness map share.
pub(crate) fn fly_all<T: Sync, R: Send>(
    items: &[T],
    threads: usize,
    what: &str,
    unit: &str,
    fly: impl Fn(&T) -> R + Sync,
) -> Result<Flown<R>, ModelError> {
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .map_err(|e| bad("threads", e.to_string()))?;
    let done = AtomicUsize::new(0);
    let bar = std::io::IsTerminal::is_terminal(&std::io::stderr()).then(|| {
        let b = indicatif::ProgressBar::new(items.len() as u64);
        b.set_style(
            indicatif::ProgressStyle::with_template(&format!(
                "{what} {{bar:40}} {{pos}}/{{len}} {unit}, {{eta}} left"
            ))
            .unwrap_or_else(|_| indicatif::ProgressStyle::default_bar()),
        );
        b
    });
    let cpu_before = cpu_seconds();
    let t = Instant::now();
    let rows: Vec<R> = pool.install(|| {
        items
            .par_iter()
            .map(|f| {
                let r = fly(f);
                let n = done.fetch_add(1, Ordering::Relaxed) + 1;
                if let Some(b) = &bar {
                    b.set_position(n as u64);
                }
                r
            })
            .collect()
    });
    let wall = t.elapsed().as_secs_f64();
    let cpu = cpu_before.zip(cpu_seconds()).map(|(a, b)| b - a);
    if let Some(b) = bar {
        b.finish_and_clear();
    }
    Ok(Flown { rows, wall, cpu })
}

/// The single-threaded reference: `plant_node simulate` itself (the same
/// closed loop, 1 kHz, hexa with motor 1 failed from a 1° pitch) for 60 s of
/// flight, best of three; steps/s.
fn simulate_reference(a: &SweepArgs) -> Result<(f64, String), ModelError> {
    let mut args: Vec<String> = [
        "plant_node",
        "simulate",
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--dtheta0",
        "0.017453292519943295",
        "--duration",
        "60",
    ]
    .map(String::from)
    .to_vec();
    args.push("--step".into());
    args.push(a.step.to_string());
    if a.no_drag {
        args.push("--no-drag".into());
    }
    if let Some(tau) = a.motor_time_constant {
        args.push("--motor-time-constant".into());
        args.push(tau.to_string());
    }
    let command = args[..].join(" ");
    let cli = crate::cli::Cli::parse_args(args).map_err(|e| bad("reference run", e.to_string()))?;
    let Some(c) = cli.command else {
        return Err(bad("reference run", "no subcommand".into()));
    };
    let mut best = 0.0f64;
    for _ in 0..3 {
        let t = Instant::now();
        let v = c.run()?;
        let secs = t.elapsed().as_secs_f64();
        let steps = v["steps"].as_f64().unwrap_or(0.0);
        best = best.max(steps / secs.max(1e-9));
    }
    Ok((best, command))
}

/// The sweep's own mix, single-threaded: every 20th of its flights (5 % of
/// the work, every frame and class in proportion), steps/s.
fn sample_reference(flights: &[Flight], total: usize, cfg: &SweepConfig) -> (f64, usize) {
    let t = Instant::now();
    let mut steps = 0usize;
    let mut n = 0;
    for f in flights.iter().skip(10.min(flights.len() / 2)).step_by(20) {
        steps += sweep::fly(f, total, cfg).steps;
        n += 1;
    }
    (steps as f64 / t.elapsed().as_secs_f64().max(1e-9), n)
}

/// Paths of the summary and map beside the CSV unless given.
fn beside(csv: &Path, given: &Option<PathBuf>, ext: &str) -> PathBuf {
    given.clone().unwrap_or_else(|| csv.with_extension(ext))
}

/// Run the sweep: fly, write the CSV, the JSON summary, the map; the summary.
pub fn run_sweep(a: &SweepArgs) -> Result<Value, ModelError> {
    if let Some(file) = &a.uncertainty {
        return uncertain::run(a, file);
    }
    if let Some(step) = a.effectiveness_grid {
        return grid::run(a, step);
    }
    for (flag, given) in [
        ("draws", a.draws.is_some()),
        ("seed", a.seed.is_some()),
        ("stats-from", a.stats_from.is_some()),
    ] {
        if given {
            return Err(bad(
                flag,
                format!("--{flag} is for the robustness map: give --uncertainty FILE"),
            ));
        }
    }
    let frames = a.frames()?;
    let disturbances = a.disturbances()?;
    let cfg = a.config()?;
    let all = sweep::flights(&frames, &disturbances);
    let total = all.len();
    let (shard_i, shard_n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let mine = sweep::shard(all, shard_i, shard_n)?;
    let threads = a.threads()?;
    let load_before = multirotor_ros::sched::load_average();
    // the single-threaded references, before the sweep and again after it
    // (the machine is shared: the faster of the two is the one core)
    let references = || -> Result<Option<(f64, String, f64, usize)>, ModelError> {
        if a.no_baseline {
            return Ok(None);
        }
        let (simulate, command) = simulate_reference(a)?;
        let (sample, n) = sample_reference(&mine, total, &cfg);
        Ok(Some((simulate, command, sample, n)))
    };
    let before = references()?;
    let Flown { rows, wall, cpu }: Flown<Row> = fly_all(&mine, threads, "sweep", "flights", |f| {
        sweep::fly(f, total, &cfg)
    })?;
    let steps: usize = rows.iter().map(|r| r.steps).sum();
    let rate = steps as f64 / wall.max(1e-9);
    let load_after = multirotor_ros::sched::load_average();
    let after = references()?;
    let reference = match (before, after) {
        (Some(b), Some(a)) => Some((b.0.max(a.0), b.1, b.2.max(a.2), b.3)),
        _ => None,
    };
    write_rows(&a.output, &rows)?;
    let png = (!a.no_png).then(|| beside(&a.output, &a.png, "png"));
    if let Some(p) = &png {
        map::draw(p, &rows)?;
    }
    let mut summary = files::summary_json(&rows);
    summary["csv"] = json!(a.output.display().to_string());
    summary["png"] = json!(png.as_ref().map(|p| p.display().to_string()));
    summary["shard"] = json!(format!("{shard_i}/{shard_n}"));
    summary["flights_in_sweep"] = json!(total);
    summary["config"] = json!({
        "duration": cfg.duration, "step": cfg.step, "altitude": cfg.altitude,
        "disturbances": disturbances.iter().map(|d| d.name()).collect::<Vec<_>>(),
        "drag": !a.no_drag,
        "motor_time_constant": frames.first().map(|(f, _)| f.params().motor_time_constant),
    });
    let mut speed = json!({
        "threads": threads,
        "wall_s": wall,
        "cpu_s": cpu,
        "cores_used": cpu.map(|c| c / wall.max(1e-9)),
        "steps": steps,
        "steps_per_s": rate,
        "machine": machine(),
        "load_average_before": load_before,
        "load_average_after": load_after,
    });
    if let Some((simulate, command, sample, n)) = reference {
        speed["simulate_reference"] = json!({
            "command": command,
            "steps_per_s": simulate,
            "ratio": rate / simulate,
        });
        speed["sample_reference"] = json!({
            "flights": n,
            "steps_per_s": sample,
            "ratio": rate / sample,
        });
    }
    summary["speed"] = speed;
    let path = beside(&a.output, &a.summary, "json");
    files::write_json(&path, &summary)?;
    summary["summary"] = json!(path.display().to_string());
    Ok(summary)
}

/// Join shards: read, check, sort, write the CSV, summary and map.
pub fn run_merge(m: &MergeArgs) -> Result<Value, ModelError> {
    if let Some(first) = m.inputs.first() {
        if files::is_uncertainty_csv(first)? {
            return uncertain::merge(m);
        }
    }
    let rows: Vec<Row> = files::merge(&m.inputs, m.partial)?;
    write_rows(&m.output, &rows)?;
    let png = (!m.no_png).then(|| beside(&m.output, &m.png, "png"));
    if let Some(p) = &png {
        map::draw(p, &rows)?;
    }
    let mut summary = files::summary_json(&rows);
    summary["csv"] = json!(m.output.display().to_string());
    summary["png"] = json!(png.as_ref().map(|p| p.display().to_string()));
    summary["merged_from"] = json!(m
        .inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>());
    summary["flights_in_sweep"] = json!(rows.first().map_or(0, |r| r.flights));
    let path = beside(&m.output, &m.summary, "json");
    files::write_json(&path, &summary)?;
    summary["summary"] = json!(path.display().to_string());
    Ok(summary)
}

impl SweepCommand {
    pub fn json(&self) -> bool {
        match &self.merge {
            Some(SweepSub::Merge(m)) => m.json,
            None => self.args.json,
        }
    }

    pub fn run(&self) -> Result<Value, ModelError> {
        match &self.merge {
            Some(SweepSub::Merge(m)) => run_merge(m),
            None => run_sweep(&self.args),
        }
    }

    /// Run and print: the table (or the JSON with --json); the exit code.
    pub fn report(&self) -> ExitCode {
        match self.run() {
            Ok(v) if self.json() => {
                println!("{v}");
                ExitCode::SUCCESS
            }
            Ok(v) if v.get("effectiveness_values").is_some() => {
                println!(
                    "effectiveness grid: {} flights ({} held sets × motors, {} values of η), {} as the tolerance bounds say; {}",
                    v["flights"], v["cells"], v["effectiveness_values"], v["as_the_bounds_say"], v["csv"]
                );
                ExitCode::SUCCESS
            }
            Ok(v) if v.get("robust_share").is_some() => {
                print!("{}", uncertain::table(&v));
                ExitCode::SUCCESS
            }
            Ok(v) => {
                print!("{}", files::table(&v));
                ExitCode::SUCCESS
            }
            Err(e) => {
                eprintln!("plant_node sweep: {e}");
                ExitCode::FAILURE
            }
        }
    }
}
