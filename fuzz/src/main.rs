//! `fuzz`: run the fuzz targets of [`multirotor_fuzz`] and report.
//!
//! `cargo run --release -p multirotor_fuzz -- --inputs 1000000` runs a
//! million inputs split evenly over the targets; `--target msgs` runs one.
//! Exit code 0: no panic and no failure; 1: a failing input (printed with
//! how to rebuild it); 2: bad arguments.

use std::process::ExitCode;

use clap::Parser;
use multirotor_fuzz::{alloc::Counting, run_named, Report, TARGETS};

#[global_allocator]
static ALLOCATOR: Counting = Counting;

#[derive(Parser, Debug)]
#[command(
    name = "fuzz",
    about = "Fuzz message decoding, the node binaries' command lines, ROS arguments and parameters (no DDS)"
)]
struct Args {
    /// Inputs in total (split evenly over the targets with --target all).
    #[arg(long, default_value_t = 100_000)]
    inputs: u64,
    /// Seed of the run: the same seed gives the same inputs.
    #[arg(long, default_value_t = 1)]
    seed: u64,
    /// all (msgs, cli, params), or one of msgs, cli, params, bag.
    #[arg(long, default_value = "all")]
    target: String,
    /// Run only input INDEX (with --target and --seed: reproduce a finding).
    #[arg(long)]
    index: Option<u64>,
    /// Print the summary as JSON on stdout.
    #[arg(long)]
    json: bool,
    /// With --index: print the input instead of running it.
    #[arg(long, requires = "index")]
    show: bool,
}

fn json(r: &Report) -> serde_json::Value {
    serde_json::json!({
        "target": r.target,
        "seed": r.seed,
        "inputs": r.inputs,
        "ok": r.ok,
        "err": r.err,
        "panics": r.panics,
        "failures": r.failures,
        "seconds": r.seconds,
        "inputs_per_second": r.rate(),
        "largest_allocation": r.largest_allocation,
        "slowest_input_seconds": r.slowest.0,
        "slowest_input_index": r.slowest.1,
        "findings": r.findings.iter().map(|f| serde_json::json!({
            "index": f.index, "what": f.what, "input": f.input,
        })).collect::<Vec<_>>(),
    })
}

/// At most 600 characters of an input (the index rebuilds it whole).
fn shorten(s: &str) -> String {
    if s.chars().count() <= 600 {
        s.to_string()
    } else {
        format!(
            "{}... ({} characters)",
            s.chars().take(600).collect::<String>(),
            s.chars().count()
        )
    }
}

fn main() -> ExitCode {
    let args = Args::parse();
    let targets: Vec<&str> = if args.target == "all" {
        TARGETS.to_vec()
    } else {
        vec![args.target.as_str()]
    };
    if let (true, Some(i)) = (args.show, args.index) {
        for t in &targets {
            match multirotor_fuzz::show_named(t, args.seed, i) {
                Ok(s) => println!("{t} #{i}: {s}"),
                Err(e) => {
                    eprintln!("fuzz: {e}");
                    return ExitCode::from(2);
                }
            }
        }
        return ExitCode::SUCCESS;
    }
    let k = targets.len() as u64;
    let mut reports = Vec::new();
    for (j, t) in targets.iter().enumerate() {
        // the inputs split evenly, the first targets taking the remainder
        let (first, n) = match args.index {
            Some(i) => (i, 1),
            None => (0, args.inputs / k + u64::from((j as u64) < args.inputs % k)),
        };
        match run_named(t, args.seed, first, n) {
            Ok(r) => {
                if !args.json {
                    println!("{}", r.line());
                    for e in &r.sample_errors {
                        println!("        refused e.g.: {e}");
                    }
                }
                reports.push(r);
            }
            Err(e) => {
                eprintln!("fuzz: {e}");
                return ExitCode::from(2);
            }
        }
    }
    let total: u64 = reports.iter().map(|r| r.inputs).sum();
    let seconds: f64 = reports.iter().map(|r| r.seconds).sum();
    let passed = reports.iter().all(Report::passed);
    if args.json {
        println!(
            "{}",
            serde_json::json!({
                "seed": args.seed,
                "inputs": total,
                "seconds": seconds,
                "passed": passed,
                "targets": reports.iter().map(json).collect::<Vec<_>>(),
            })
        );
    } else {
        println!(
            "total   {total:>9} inputs in {seconds:.1} s, seed {}: {}",
            args.seed,
            if passed {
                "no panic, no failure"
            } else {
                "FAILED"
            }
        );
    }
    for r in &reports {
        for f in &r.findings {
            eprintln!(
                "fuzz: {} input #{} (reproduce: fuzz --target {} --seed {} --index {}): {}\n  input: {}",
                r.target,
                f.index,
                r.target,
                r.seed,
                f.index,
                f.what,
                shorten(&f.input)
            );
        }
    }
    if passed {
        ExitCode::SUCCESS
    } else {
        ExitCode::FAILURE
    }
}
