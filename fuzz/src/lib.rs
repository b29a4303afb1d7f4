//! Seeded, structure-aware fuzzing of everything the multirotor takes from
//! outside: messages from DDS and bags, the node binaries' command lines,
//! ROS arguments, params files and parameter values. No DDS is opened.
//!
//! Each target ([`Target`]) builds an input from a seeded [`rng::Rng`]
//! (input `i` of a run seeded `s` can be rebuilt alone), runs it under
//! [`std::panic::catch_unwind`] and counts it as accepted (`Ok`), refused
//! (`Err`, with a reason), or a failure: a panic, a single allocation above
//! [`ALLOCATION_LIMIT`] (a decoder trusting a length field), or a property
//! the target checks (e.g. both decode paths agreeing).
//!
//! Targets ([`TARGETS`]):
//! - `msgs`: CDR decoding of every message type the nodes, the launcher and
//!   the bag tools decode, through the nodes' own path (RustDDS's
//!   `SerializedPayload` + `CDRDeserializerAdapter`, what ros2-client's
//!   subscriptions use) and the bag tools' ([`multirotor_msgs::from_cdr_bytes`],
//!   the recorder's [`multirotor_bag::dds::stamp_ns`]); decoded messages go
//!   through the `convert::*_from_msg` functions and the nodes' own message
//!   handlers ([`nodes`]).
//! - `cli`: the clap parsers of `plant_node simulate`, `allocator_node solve`
//!   and `stabilizer_node gain` (with the ROS-argument split the binaries do
//!   first); a share of the parsed commands is run.
//! - `params`: `--ros-args` (`-p`, `-r`, `--params-file` with generated YAML,
//!   `--log-level`), resolved as `NodeBuilder::build` does against each
//!   node's `Parameters`, then the node's state built from the result; and
//!   random parameter values against `Parameters::from_values`.
//! - `bag`: the lenient MCAP reader on mutated bags, then the typed decode
//!   of what it found (not in `all` yet, see [`bag`]).

pub mod alloc;
pub mod bag;
pub mod cli;
pub mod msgs;
pub mod mutate;
pub mod nodes;
pub mod params;
pub mod rng;

use std::{
    cell::RefCell,
    panic::{self, AssertUnwindSafe},
    sync::{
        atomic::{AtomicBool, Ordering},
        Mutex,
    },
    time::{Duration, Instant},
};

use rng::Rng;

/// Names of the targets, in the order `--target all` runs them.
pub const TARGETS: [&str; 3] = ["msgs", "cli", "params"];

/// Targets that run only when named: `bag` still finds oversized
/// allocations in the `mcap` crate's record parser (see [`bag`]).
pub const KNOWN_FAILING: [&str; 1] = ["bag"];

/// A single allocation above this (bytes) is a failure: no valid input of
/// ours needs it, so it means a length field was trusted.
pub const ALLOCATION_LIMIT: usize = 64 << 20;

/// One fuzz target.
pub trait Target {
    /// What one input is.
    type Input;
    /// The target's name (`msgs`, `cli`, ...).
    fn name(&self) -> &'static str;
    /// Build an input.
    fn generate(&mut self, rng: &mut Rng) -> Self::Input;
    /// Run it: `Ok` if accepted, `Err(reason)` if refused cleanly,
    /// `Err` starting with [`FAILURE`] if a property does not hold.
    fn execute(&mut self, input: &Self::Input) -> Result<(), String>;
    /// The input as text that reproduces it (hex bytes, argument vector).
    fn describe(&self, input: &Self::Input) -> String;
}

/// Prefix of an `Err` that is a failure, not a clean refusal.
pub const FAILURE: &str = "FAILURE: ";

/// A failing input.
#[derive(Debug, Clone)]
pub struct Finding {
    /// Index of the input in the run (with the seed, rebuilds it).
    pub index: u64,
    /// What went wrong: the panic message and place, or the property.
    pub what: String,
    /// The input.
    pub input: String,
}

/// What a target's run saw.
#[derive(Debug, Clone, Default)]
pub struct Report {
    pub target: String,
    pub seed: u64,
    pub inputs: u64,
    pub ok: u64,
    pub err: u64,
    pub panics: u64,
    pub failures: u64,
    pub seconds: f64,
    /// Largest single allocation over the run (0 if not measured).
    pub largest_allocation: usize,
    /// The slowest input (s) and its index.
    pub slowest: (f64, u64),
    /// The first few failing inputs.
    pub findings: Vec<Finding>,
    /// A few distinct refusal reasons, to see what the inputs reach.
    pub sample_errors: Vec<String>,
}

impl Report {
    /// Inputs per second.
    pub fn rate(&self) -> f64 {
        if self.seconds > 0.0 {
            self.inputs as f64 / self.seconds
        } else {
            0.0
        }
    }

    /// No panic and no failure.
    pub fn passed(&self) -> bool {
        self.panics == 0 && self.failures == 0
    }

    /// One line: counts and speed.
    pub fn line(&self) -> String {
        format!(
            "{:7} {:>9} inputs  ok {:>9}  err {:>9}  panics {}  failures {}  {:>9.0} inputs/s  {:.1} s  largest alloc {}  slowest input {:.3} s (#{})",
            self.target,
            self.inputs,
            self.ok,
            self.err,
            self.panics,
            self.failures,
            self.rate(),
            self.seconds,
            if self.largest_allocation > 0 { format!("{} B", self.largest_allocation) } else { "not measured".into() },
            self.slowest.0,
            self.slowest.1
        )
    }
}

/// An input running longer than this (s) is a hang: the watchdog prints
/// how to rebuild it and ends the process with exit code 1.
pub const HANG_SECONDS: u64 = 20;

/// What the running input is, for the watchdog: (target, seed, index, start).
static RUNNING: Mutex<Option<(String, u64, u64, Instant)>> = Mutex::new(None);
static WATCHDOG: AtomicBool = AtomicBool::new(false);

fn start_watchdog() {
    if WATCHDOG.swap(true, Ordering::SeqCst) {
        return;
    }
    std::thread::spawn(|| loop {
        std::thread::sleep(Duration::from_secs(1));
        let running = RUNNING.lock().map(|r| r.clone()).unwrap_or(None);
        if let Some((target, seed, index, since)) = running {
            if since.elapsed() > Duration::from_secs(HANG_SECONDS) {
                eprintln!(
                    "fuzz: HANG: {target} input #{index} has run for more than {HANG_SECONDS} s \
                     (reproduce: fuzz --target {target} --seed {seed} --index {index})"
                );
                std::process::exit(1);
            }
        }
    });
}

thread_local! {
    static LAST_PANIC: RefCell<Option<String>> = const { RefCell::new(None) };
}

/// Run `n` inputs of `target`, inputs `first..first + n` of a run seeded
/// `seed`. Panics are caught and reported, not printed by the default hook.
pub fn run<T: Target>(target: &mut T, seed: u64, first: u64, n: u64) -> Report {
    let measured = alloc::installed();
    start_watchdog();
    let previous = panic::take_hook();
    panic::set_hook(Box::new(|info| {
        let msg = info
            .payload()
            .downcast_ref::<&str>()
            .map(|s| s.to_string())
            .or_else(|| info.payload().downcast_ref::<String>().cloned())
            .unwrap_or_else(|| "(non-string panic payload)".into());
        let place = info
            .location()
            .map(|l| format!(" at {}:{}", l.file(), l.line()))
            .unwrap_or_default();
        LAST_PANIC.with(|p| *p.borrow_mut() = Some(format!("panic: {msg}{place}")));
    }));
    let mut r = Report {
        target: target.name().to_string(),
        seed,
        ..Report::default()
    };
    let start = Instant::now();
    for index in first..first + n {
        let mut rng = Rng::for_input(seed, target.name(), index);
        let input = target.generate(&mut rng);
        alloc::reset();
        let t0 = Instant::now();
        if let Ok(mut running) = RUNNING.lock() {
            *running = Some((r.target.clone(), seed, index, t0));
        }
        let outcome = panic::catch_unwind(AssertUnwindSafe(|| target.execute(&input)));
        if let Ok(mut running) = RUNNING.lock() {
            *running = None;
        }
        let dt = t0.elapsed().as_secs_f64();
        let largest = alloc::largest();
        if measured {
            r.largest_allocation = r.largest_allocation.max(largest);
        }
        if dt > r.slowest.0 {
            r.slowest = (dt, index);
        }
        r.inputs += 1;
        let finding = |what: String, r: &mut Report| {
            // the first few of each kind (panic, failure)
            let panic = what.starts_with("panic");
            let same = r
                .findings
                .iter()
                .filter(|f| f.what.starts_with("panic") == panic)
                .count();
            if same < 5 {
                r.findings.push(Finding {
                    index,
                    what,
                    input: target.describe(&input),
                });
            }
        };
        match outcome {
            Ok(Ok(())) => r.ok += 1,
            Ok(Err(e)) if e.starts_with(FAILURE) => {
                r.failures += 1;
                finding(e, &mut r);
            }
            Ok(Err(e)) => {
                r.err += 1;
                if r.sample_errors.len() < 8 {
                    let short: String = e.chars().take(160).collect();
                    let head: String = short.chars().take(24).collect();
                    if !r.sample_errors.iter().any(|s| s.starts_with(&head)) {
                        r.sample_errors.push(short);
                    }
                }
            }
            Err(_) => {
                r.panics += 1;
                let what = LAST_PANIC
                    .with(|p| p.borrow_mut().take())
                    .unwrap_or_else(|| "panic".into());
                finding(what, &mut r);
            }
        }
        if measured && largest > ALLOCATION_LIMIT {
            r.failures += 1;
            finding(
                format!(
                    "{FAILURE}a single allocation of {largest} bytes (limit {ALLOCATION_LIMIT})"
                ),
                &mut r,
            );
        }
    }
    r.seconds = start.elapsed().as_secs_f64();
    panic::set_hook(previous);
    r
}

/// The input `index` of the named target in a run seeded `seed`, as text
/// (without running it: for an input that hangs).
pub fn show_named(name: &str, seed: u64, index: u64) -> Result<String, String> {
    fn show<T: Target>(t: &mut T, seed: u64, index: u64) -> String {
        let mut rng = Rng::for_input(seed, t.name(), index);
        let input = t.generate(&mut rng);
        t.describe(&input)
    }
    Ok(match name {
        "msgs" => show(&mut msgs::MsgsTarget::new(), seed, index),
        "cli" => show(&mut cli::CliTarget::new(), seed, index),
        "params" => show(&mut params::ParamsTarget::new(), seed, index),
        "bag" => show(&mut bag::BagTarget::new(), seed, index),
        other => return Err(format!("unknown target `{other}`")),
    })
}

/// Run the named target (one of [`TARGETS`]).
pub fn run_named(name: &str, seed: u64, first: u64, n: u64) -> Result<Report, String> {
    Ok(match name {
        "msgs" => run(&mut msgs::MsgsTarget::new(), seed, first, n),
        "cli" => run(&mut cli::CliTarget::new(), seed, first, n),
        "params" => run(&mut params::ParamsTarget::new(), seed, first, n),
        "bag" => run(&mut bag::BagTarget::new(), seed, first, n),
        other => {
            return Err(format!(
                "unknown target `{other}` (expected all or one of {})",
                TARGETS.join(", ")
            ))
        }
    })
}
