//! The runs: for each configuration, start the recorder and the nodes,
//! measure, stop them, read the recorder's figures.

use std::{path::Path, time::Duration};

use multirotor_msgs::msg;
use multirotor_procs::{
    nodes::{NodeConfig, NODES},
    spawn_on, stop,
};
use multirotor_ros::{qos, sched, topics, BoxError, NodeBuilder, RosArgs, RosEnv};
use ros2_client::qos::History;
use serde_json::Value;

use crate::config::{BenchArgs, Config};
use crate::measure::measure;
use crate::placement::Placement;
use crate::report::{table, to_json, RecorderFigures, RunResult};

/// Wait until the 1-minute load average is at most `--idle-load` (the
/// targets are stated for an idle machine; a run raises it to ~1.5, which
/// takes about 100 s to decay below 0.3), at most `--idle-wait` seconds; the
/// run reports the load it started at either way.
async fn wait_for_idle(a: &BenchArgs) {
    if a.idle_load <= 0.0 {
        return;
    }
    let started = std::time::Instant::now();
    let mut said = false;
    while let Some(l) = multirotor_ros::sched::load_average() {
        if l <= a.idle_load || started.elapsed().as_secs_f64() >= a.idle_wait {
            break;
        }
        if !said {
            eprintln!(
                "loop_bench:   waiting for the load average ({l:.2}) to fall to {} (at most {} s)",
                a.idle_load, a.idle_wait
            );
            said = true;
        }
        tokio::time::sleep(Duration::from_secs(2)).await;
    }
}

/// One run: start the recorder and the nodes, measure, stop them.
/// The SROS2 variables of a secured run (`Enforce`, the keystore).
fn security_vars(keystore: &Path) -> [(&'static str, String); 3] {
    [
        ("ROS_SECURITY_ENABLE", "true".to_string()),
        ("ROS_SECURITY_STRATEGY", "Enforce".to_string()),
        (
            "ROS_SECURITY_KEYSTORE",
            keystore.to_string_lossy().to_string(),
        ),
    ]
}

/// One run: start the recorder and the nodes, measure, stop them; secured
/// when `keystore` is given.
async fn run_once(
    a: &BenchArgs,
    placement: Placement,
    (config, keystore): (Config, Option<&Path>),
    domain: u16,
    bin_dir: &Path,
    log_dir: &Path,
) -> Result<RunResult, BoxError> {
    let load_before = multirotor_ros::sched::load_average();
    let log_dir = multirotor_procs::log_dir(Some(log_dir), "loop_bench")?;
    let secure: Vec<(&str, String)> = keystore
        .map(|k| security_vars(k).to_vec())
        .unwrap_or_default();
    let vars = secure.clone();
    let process_env = RosEnv::from_vars(move |k| {
        vars.iter()
            .find(|(name, _)| *name == k)
            .map(|(_, v)| v.clone())
            .or_else(|| std::env::var(k).ok())
    })?;
    let env = RosEnv {
        domain_id: domain,
        ..process_env
    }
    .enclave("/loop_bench");
    // the observer's participant starts its threads on a thread of its own
    // at the observer's CPU priority, which they inherit (multirotor_ros::sched)
    // at most one poll per --observer-poll-interval: the plant and the
    // stabilizer, which pay for every wake-up of the observer's thread they
    // cause, are what is measured (docs/transport.md, section 5)
    let priority = a.observer_priority;
    let poll = multirotor_ros::env::poll_interval_ms(
        "--observer-poll-interval",
        a.observer_poll_interval,
    )?;
    let (mut node, _) = std::thread::spawn(move || {
        if let Err(e) = sched::set_this_thread(priority) {
            eprintln!("loop_bench: cannot set the observer's CPU priority {priority}: {e}");
        }
        NodeBuilder::new("loop_bench_observer")
            .args(RosArgs::default())
            .context(env.context_polled(poll)?)
            .without_logger()
            .build::<()>()
    })
    .join()
    .map_err(|_| "the observer's set-up thread panicked")??;
    // a deep reader history: the observer must not lose samples when it lags
    let deep = qos::default().history(History::KeepLast { depth: 4096 });
    let mut states = node.subscription::<msg::MultirotorState>(topics::STATE.name, deep.clone())?;
    let mut commands = node.subscription::<msg::MotorSpeeds>(topics::MOTOR_COMMAND.name, deep)?;

    let bag_path = log_dir.join("bag.mcap");
    let stats_path = log_dir.join("record_stats.json");
    let _ = std::fs::remove_file(&bag_path);
    let _ = std::fs::remove_file(&stats_path);
    let mut env = vec![("ROS_DOMAIN_ID", domain.to_string())];
    env.extend(secure);
    let mut recorder = Vec::new();
    let mut nodes = Vec::new();
    let started = (|| -> Result<(), BoxError> {
        if !a.no_record {
            let args = [
                "record".to_string(),
                "-o".to_string(),
                bag_path.to_string_lossy().to_string(),
                "--stats".to_string(),
                stats_path.to_string_lossy().to_string(),
                "--cpu-priority".to_string(),
                a.recorder_priority.to_string(),
                "--writer-priority".to_string(),
                a.recorder_writer_priority.to_string(),
                "--poll-interval".to_string(),
                a.recorder_poll_interval.to_string(),
            ];
            recorder.push(spawn_on(
                &bin_dir.join("bag"),
                "bag",
                &args,
                &env,
                &log_dir,
                placement.for_process("bag"),
            )?);
        }
        match config {
            Config::Separate => {
                let c = NodeConfig::lockstep(a.frame);
                for n in NODES {
                    nodes.push(spawn_on(
                        &bin_dir.join(n),
                        n,
                        &c.ros_args(n),
                        &env,
                        &log_dir,
                        placement.for_process(n),
                    )?);
                }
            }
            Config::OneProcess => {
                let args = [
                    "one-process".to_string(),
                    "--frame".to_string(),
                    a.frame.name().to_string(),
                    "--workers".to_string(),
                    a.workers.to_string(),
                ];
                let exe = std::env::current_exe()?;
                nodes.push(spawn_on(
                    &exe,
                    "nodes",
                    &args,
                    &env,
                    &log_dir,
                    placement.loop_cpus(),
                )?);
            }
        }
        Ok(())
    })();
    let measured = match started {
        Ok(()) => {
            measure(
                a,
                (config, domain),
                &mut states,
                &mut commands,
                &mut nodes,
                &recorder,
            )
            .await
        }
        Err(e) => Err(e),
    };
    stop(&mut nodes, Duration::from_secs(5)).await;
    stop(&mut recorder, Duration::from_secs(20)).await;
    node.shutdown().await;
    let (mut result, window_ns) = measured?;
    result.load_before = load_before;
    result.secured = keystore.is_some();
    if !recorder.is_empty() {
        let counts = recorder_stats(&stats_path);
        let bytes = std::fs::read(&bag_path)
            .map_err(|e| format!("cannot read the bag {}: {e}", bag_path.display()))?;
        let bag = multirotor_bag::reader::read_lenient(&bytes)?;
        let (from, to) = window_ns;
        let in_window = bag
            .messages
            .iter()
            .filter(|m| (from..=to).contains(&(m.log_time as i64)))
            .count() as u64;
        result.recorder = Some(RecorderFigures {
            in_window,
            per_s: in_window as f64 / ((to - from) as f64 / 1e9).max(1e-9),
            counts,
        });
        if !a.keep_bags {
            let _ = std::fs::remove_file(&bag_path);
        }
    }
    Ok(result)
}

/// The recorder's own counts over the whole run, from the JSON `bag record
/// --stats` writes when it stops: received, written, dropped (received but
/// not written), sequence gaps (lost).
fn recorder_stats(path: &Path) -> Option<[u64; 4]> {
    let text = std::fs::read_to_string(path).ok()?;
    let v: Value = serde_json::from_str(&text).ok()?;
    let n = |key: &str| v.get(key)?.as_u64();
    let (received, written, lost) = (n("received")?, n("written")?, n("lost")?);
    Some([received, written, received.saturating_sub(written), lost])
}

pub async fn bench(a: BenchArgs, placement: Placement) -> Result<(), BoxError> {
    if a.repeat == 0 || a.repeat > 50 {
        return Err("--repeat must be 1..=50".into());
    }
    if a.steps == 0 || a.steps > 10_000_000 {
        return Err("--steps must be 1..=10000000".into());
    }
    if a.workers == 0 || a.workers > 64 {
        return Err("--workers must be 1..=64".into());
    }
    multirotor_ros::env::poll_interval_ms("--recorder-poll-interval", a.recorder_poll_interval)?;
    multirotor_ros::env::poll_interval_ms("--observer-poll-interval", a.observer_poll_interval)?;
    let mut needed: Vec<&str> = NODES.to_vec();
    if !a.no_record {
        needed.push("bag");
    }
    if a.secure {
        needed.push("multirotor_launch");
    }
    let bin_dir = multirotor_procs::bin_dir(
        &needed,
        "cargo build --release -p plant_node -p allocator_node -p stabilizer_node \
         -p multirotor_bag -p loop_bench, or scripts/bench_loop.sh",
    )?;
    let log_root = multirotor_procs::log_dir(a.log_dir.as_deref(), "loop_bench")?;
    let configs: Vec<Config> = match a.only {
        Some(c) => vec![c],
        None => vec![Config::Separate, Config::OneProcess],
    };
    // each secured run right after its unsecured one
    let schedule: Vec<(Config, bool)> = (0..a.repeat)
        .flat_map(|_| configs.iter().copied())
        .flat_map(|c| {
            let secured: &[bool] = if a.secure { &[false, true] } else { &[false] };
            secured.iter().map(move |&s| (c, s))
        })
        .collect();
    let total = schedule.len();
    let keystore = if a.secure {
        let dir = log_root.join("keystore");
        let made = std::process::Command::new(bin_dir.join("multirotor_launch"))
            .args(["security", "create-keystore"])
            .arg(&dir)
            .output()?;
        if !made.status.success() {
            return Err(format!(
                "cannot make the keystore {}: {}",
                dir.display(),
                String::from_utf8_lossy(&made.stderr)
            )
            .into());
        }
        Some(dir)
    } else {
        None
    };
    if usize::from(a.domain_base) + total > 232 {
        return Err("--domain-base + runs must stay within ROS_DOMAIN_ID 232".into());
    }
    let mut results = Vec::new();
    for (i, &(config, secured)) in schedule.iter().enumerate() {
        let domain = a.domain_base + i as u16;
        let dir = log_root.join(format!(
            "run{}_{}{}",
            i + 1,
            config.key(),
            if secured { "_secured" } else { "" }
        ));
        eprintln!(
            "loop_bench: run {}/{total}: {}{} (ROS_DOMAIN_ID {domain}, logs in {})",
            i + 1,
            if secured { "secured " } else { "" },
            config.label(),
            dir.display()
        );
        wait_for_idle(&a).await;
        let ks = keystore.as_deref().filter(|_| secured);
        let r = run_once(&a, placement, (config, ks), domain, &bin_dir, &dir).await?;
        eprintln!(
            "loop_bench:   {} steps in {:.2} s: {:.0} steps/s, state→command p50 {} µs, p99 {} µs",
            r.steps,
            r.wall,
            r.steps_per_s,
            r.latency
                .map(|p| format!("{:.0}", p.p50))
                .unwrap_or("–".into()),
            r.latency
                .map(|p| format!("{:.0}", p.p99))
                .unwrap_or("–".into()),
        );
        results.push(r);
    }
    let mut t = table(&a, &results);
    t += &format!("CPU placement: {placement}\n");
    let mut j = to_json(&a, &results);
    j["cpu_placement"] = placement.to_json();
    if a.pingpong > 0 {
        let domain = a.domain_base + total as u16;
        eprintln!(
            "loop_bench: ping-pong ceiling, {} round trips (ROS_DOMAIN_ID {domain})",
            a.pingpong
        );
        wait_for_idle(&a).await;
        let pp = crate::pingpong::measure(
            &std::env::current_exe()?,
            domain,
            a.pingpong / 10,
            a.pingpong,
            &log_root,
            placement.loop_cpus(),
        )
        .await?;
        let best = |c: Config| {
            results
                .iter()
                .filter(|r| r.config == c && !r.secured)
                .map(|r| r.steps_per_s)
                .fold(None, |m: Option<f64>, x| Some(m.map_or(x, |m| m.max(x))))
        };
        let ratio = |c| best(c).map(|s| s / pp.round_trips_per_s);
        t += &format!(
            "ping-pong ceiling (plain RustDDS, {} B, two processes): {:.0} round trips/s, p50 {} µs, \
             p99 {} µs; loop steps/s / round trips/s: (a) {} (b) {}\n",
            pp.bytes,
            pp.round_trips_per_s,
            pp.rtt.map_or("–".into(), |p| format!("{:.0}", p.p50)),
            pp.rtt.map_or("–".into(), |p| format!("{:.0}", p.p99)),
            ratio(Config::Separate).map_or("–".into(), |r| format!("{r:.2}")),
            ratio(Config::OneProcess).map_or("–".into(), |r| format!("{r:.2}")),
        );
        let mut pj = pp.to_json();
        pj["loop_ratio"] = serde_json::json!({
            "separate": ratio(Config::Separate),
            "one_process": ratio(Config::OneProcess),
        });
        j["pingpong"] = pj;
    }
    if a.json {
        eprint!("{t}");
        println!("{j}");
    } else {
        print!("{t}");
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn recorder_stats_from_the_json() {
        let path =
            std::env::temp_dir().join(format!("loop_bench_stats_{}.json", std::process::id()));
        std::fs::write(
            &path,
            r#"{"received": 61234, "lost": 0, "duplicates": 1, "before_match": 2, "written": 61230,
               "topics": {"/state": {"received": 20000, "lost": 0, "written": 20000}}, "output": "x.mcap"}"#,
        )
        .unwrap();
        assert_eq!(recorder_stats(&path), Some([61234, 61230, 4, 0]));
        std::fs::write(&path, "{}").unwrap();
        assert_eq!(recorder_stats(&path), None);
        let _ = std::fs::remove_file(&path);
        assert_eq!(recorder_stats(&path), None);
    }
}
