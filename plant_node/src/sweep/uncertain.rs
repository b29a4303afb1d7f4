//! `plant_node sweep --uncertainty FILE --draws N --seed S`: the robustness
//! map ([`multirotor_model::uncertainty`], docs/uncertainty.md). Every fault
//! set flown on N drawn plants, in parallel; one CSV row per draw (with its
//! `replay` line), one row per fault set in `<csv>.sets.csv` (the share held
//! among the draws that keep margin, the worst draw's replay), a JSON
//! summary and a printed table. Sharded and merged as the map of
//! docs/sweep.md.

use std::path::{Path, PathBuf};

use multirotor_model::sweep::Class;
use multirotor_model::uncertainty::{
    self, DrawOutcome, DrawRow, SetSummary, Uncertainty, UncertaintyConfig, ROBUST_SHARE,
};
use multirotor_model::ModelError;
use serde_json::{json, Value};

use super::{bad, beside, file_error, files, fly_all, machine, parse_shard, Flown, SweepArgs};

/// The per-set CSV beside the draws' CSV: `map.csv` → `map.sets.csv`.
pub fn sets_path(csv: &Path) -> PathBuf {
    csv.with_extension("sets.csv")
}

/// Flags of the sweep that the replay lines need and the model does not
/// know: the stabilizer's design when not the default, `--no-drag`, the
/// frame's motor lag when it is not drawn.
fn extra_flags(a: &SweepArgs, u: &Uncertainty) -> String {
    let list = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x}"))
            .collect::<Vec<_>>()
            .join(",")
    };
    let mut f = Vec::new();
    let g = &a.gain;
    let default_poles = multirotor_model::Poles::default_poles().attitude_list();
    if g.poles != default_poles {
        f.push(format!("--poles {}", list(&g.poles)));
    }
    let p = multirotor_model::gain::DEFAULT_ALTITUDE_POLES;
    if g.altitude_poles != [p.0, p.1] {
        f.push(format!("--altitude-poles {}", list(&g.altitude_poles)));
    }
    if !g.lqr_q.is_empty() {
        f.push(format!("--lqr-q {} --lqr-r {}", list(&g.lqr_q), g.lqr_r));
    }
    if a.no_drag {
        f.push("--no-drag".into());
    }
    if let (Some(tau), None) = (a.motor_time_constant, u.motor_time_constant) {
        f.push(format!("--motor-time-constant {tau}"));
    }
    f.join(" ")
}

/// The map's configuration from the command line.
pub fn config(a: &SweepArgs, file: &Path) -> Result<UncertaintyConfig, ModelError> {
    let text = std::fs::read_to_string(file).map_err(|e| file_error(file, e))?;
    let u = Uncertainty::from_yaml(&text).map_err(|e| match e {
        ModelError::InvalidParameter { name, reason } => ModelError::InvalidParameter {
            name: format!("{}: {name}", file.display()),
            reason,
        },
        other => other,
    })?;
    let mut cfg = UncertaintyConfig::new(u, a.seed.unwrap_or(0));
    cfg.sweep = super::SweepConfig {
        position_hold: true,
        ..a.config()?
    };
    cfg.stats_from = a.stats_from.unwrap_or(0.5 * cfg.sweep.duration);
    if !(cfg.stats_from.is_finite() && cfg.stats_from >= 0.0 && cfg.stats_from < cfg.sweep.duration)
    {
        return Err(bad(
            "stats-from",
            format!(
                "must be in [0, the duration {}) s, got {}",
                cfg.sweep.duration, cfg.stats_from
            ),
        ));
    }
    cfg.hold_radius = a.hold_radius;
    if !(cfg.hold_radius.is_finite() && cfg.hold_radius > 0.0) {
        return Err(bad(
            "hold-radius",
            format!("must be positive, got {}", cfg.hold_radius),
        ));
    }
    cfg.disturbances = a.disturbances()?;
    cfg.extra_flags = extra_flags(a, &cfg.uncertainty);
    Ok(cfg)
}

/// Fly the map (this shard of it), write the files; the summary.
pub fn run(a: &SweepArgs, file: &Path) -> Result<Value, ModelError> {
    let cfg = config(a, file)?;
    let draws = a.draws.unwrap_or(60);
    if draws == 0 {
        return Err(bad("draws", "must be at least 1".into()));
    }
    let frames = a.frames()?;
    let all = uncertainty::flights(&frames, draws);
    let total = all.len();
    let (shard_i, shard_n) = match &a.shard {
        Some(s) => parse_shard(s)?,
        None => (0, 1),
    };
    let mine: Vec<_> = all
        .into_iter()
        .filter(|f| f.index % shard_n == shard_i)
        .collect();
    let threads = a.threads()?;
    let load_before = multirotor_ros::sched::load_average();
    let Flown { rows, wall, cpu }: Flown<DrawRow> =
        fly_all(&mine, threads, "robustness map", "draws", |f| {
            uncertainty::fly(f, total, &cfg)
        })?;
    let steps: usize = rows.iter().map(|r| r.steps).sum();
    let mut summary = write(&a.output, &a.summary, &rows)?;
    summary["shard"] = json!(format!("{shard_i}/{shard_n}"));
    summary["flights_in_sweep"] = json!(total);
    summary["uncertainty"] = json!(file.display().to_string());
    summary["draws"] = json!(draws);
    summary["seed"] = json!(cfg.seed);
    summary["config"] = json!({
        "duration": cfg.sweep.duration, "step": cfg.sweep.step, "altitude": cfg.sweep.altitude,
        "stats_from": cfg.stats_from, "hold_radius": cfg.hold_radius,
        "integral": cfg.sweep.integral,
        "disturbances": cfg.disturbances.iter().map(|d| d.name()).collect::<Vec<_>>(),
    });
    summary["speed"] = json!({
        "threads": threads,
        "wall_s": wall,
        "cpu_s": cpu,
        "cores_used": cpu.map(|c| c / wall.max(1e-9)),
        "steps": steps,
        "steps_per_s": steps as f64 / wall.max(1e-9),
        "machine": machine(),
        "load_average_before": load_before,
        "load_average_after": multirotor_ros::sched::load_average(),
    });
    let path = beside(&a.output, &a.summary, "json");
    files::write_json(&path, &summary)?;
    summary["summary"] = json!(path.display().to_string());
    Ok(summary)
}

/// Write the draws' CSV, the per-set CSV and the JSON summary (without the
/// run's own fields); the summary.
pub fn write(csv: &Path, summary: &Option<PathBuf>, rows: &[DrawRow]) -> Result<Value, ModelError> {
    files::write_rows(csv, rows)?;
    let sets = uncertainty::summarize_sets(rows);
    let sets_csv = sets_path(csv);
    files::write_rows(&sets_csv, &sets)?;
    let mut v = summary_json(rows, &sets);
    v["csv"] = json!(csv.display().to_string());
    v["sets"] = json!(sets_csv.display().to_string());
    let path = beside(csv, summary, "json");
    files::write_json(&path, &v)?;
    Ok(v)
}

/// Join the shards of a map.
pub fn merge(m: &super::MergeArgs) -> Result<Value, ModelError> {
    let rows: Vec<DrawRow> = files::merge(&m.inputs, m.partial)?;
    let mut v = write(&m.output, &m.summary, &rows)?;
    v["merged_from"] = json!(m
        .inputs
        .iter()
        .map(|p| p.display().to_string())
        .collect::<Vec<_>>());
    v["flights_in_sweep"] = json!(rows.first().map_or(0, |r| r.flights));
    let path = beside(&m.output, &m.summary, "json");
    files::write_json(&path, &v)?;
    v["summary"] = json!(path.display().to_string());
    Ok(v)
}

/// Is a class held in the certain-model map (docs/sweep.md)?
fn held_class(c: Class) -> bool {
    matches!(c, Class::Hold | Class::Spin)
}

/// The summary: per frame, the draws by outcome, the held sets of the
/// certain-model map and how many of them hold ≥ 95 % of their draws that
/// keep margin, and every one that does not, with its worst draw.
pub fn summary_json(rows: &[DrawRow], sets: &[SetSummary]) -> Value {
    let mut frames: Vec<String> = Vec::new();
    for s in sets {
        if !frames.contains(&s.frame) {
            frames.push(s.frame.clone());
        }
    }
    let frames: Vec<Value> = frames
        .iter()
        .map(|frame| {
            let mine: Vec<&SetSummary> = sets.iter().filter(|s| &s.frame == frame).collect();
            let draws: Vec<&DrawRow> = rows.iter().filter(|r| &r.frame == frame).collect();
            let outcomes: serde_json::Map<String, Value> = DrawOutcome::ALL
                .iter()
                .map(|&o| {
                    (
                        o.name().to_string(),
                        json!(draws.iter().filter(|r| r.outcome == o).count()),
                    )
                })
                .collect();
            let held: Vec<&&SetSummary> = mine.iter().filter(|s| held_class(s.class)).collect();
            let robust = held
                .iter()
                .filter(|s| s.share.is_some_and(|x| x >= ROBUST_SHARE))
                .count();
            let no_draw = held.iter().filter(|s| s.share.is_none()).count();
            let below: Vec<Value> = held
                .iter()
                .filter(|s| s.share.is_some_and(|x| x < ROBUST_SHARE))
                .map(|s| {
                    json!({
                        "fault_set": s.fault_set, "class": s.class.name(),
                        "share": s.share, "held": s.held, "with_margin": s.with_margin,
                        "draws": s.draws, "outcomes": s.outcomes,
                        "worst_draw": s.worst_draw, "worst_outcome": s.worst_outcome,
                        "worst_position_error_max": s.worst_position_error_max,
                        "replay": s.replay,
                    })
                })
                .collect();
            json!({
                "frame": frame,
                "fault_sets": mine.len(),
                "draws": draws.len(),
                "draws_by_outcome": outcomes,
                "draws_with_margin": draws.iter().filter(|r| r.kept()).count(),
                "held_in_certain_map": held.len(),
                "robust": robust,
                "no_draw_with_margin": no_draw,
                "below": below,
            })
        })
        .collect();
    json!({"flights": rows.len(), "robust_share": ROBUST_SHARE, "frames": frames})
}

/// The printed summary.
pub fn table(v: &Value) -> String {
    let mut out = String::new();
    out.push_str(&format!(
        "| frame | fault sets | held in the certain-model map | held in ≥ {:.0} % of their draws with margin | below | no draw with margin | draws | with margin | held |\n",
        100.0 * ROBUST_SHARE
    ));
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    let frames = v["frames"].as_array().cloned().unwrap_or_default();
    for f in &frames {
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            f["frame"].as_str().unwrap_or(""),
            f["fault_sets"],
            f["held_in_certain_map"],
            f["robust"],
            f["below"].as_array().map_or(0, |b| b.len()),
            f["no_draw_with_margin"],
            f["draws"],
            f["draws_with_margin"],
            f["draws_by_outcome"]["held"],
        ));
    }
    for f in &frames {
        for b in f["below"].as_array().into_iter().flatten() {
            out.push_str(&format!(
                "below {:.0} %: {} {} ({}): {} of {} draws with margin held ({}); worst draw {}: {}, {:.3} m\n  {}\n",
                100.0 * ROBUST_SHARE,
                f["frame"].as_str().unwrap_or(""),
                b["fault_set"].as_str().unwrap_or(""),
                b["class"].as_str().unwrap_or(""),
                b["held"],
                b["with_margin"],
                b["outcomes"].as_str().unwrap_or(""),
                b["worst_draw"],
                b["worst_outcome"].as_str().unwrap_or(""),
                b["worst_position_error_max"].as_f64().unwrap_or(f64::NAN),
                b["replay"].as_str().unwrap_or(""),
            ));
        }
    }
    let s = &v["speed"];
    if s.is_object() {
        out.push_str(&format!(
            "\n{} draws, {} steps in {:.2} s on {} threads ({:.2} cores used: {:.2} s of CPU; load average {} before, {} after)\n",
            v["flights"],
            s["steps"],
            s["wall_s"].as_f64().unwrap_or(0.0),
            s["threads"],
            s["cores_used"].as_f64().unwrap_or(f64::NAN),
            s["cpu_s"].as_f64().unwrap_or(f64::NAN),
            s["load_average_before"],
            s["load_average_after"],
        ));
    }
    out.push_str(&format!(
        "wrote {}, {}, {}\n",
        v["csv"].as_str().unwrap_or(""),
        v["sets"].as_str().unwrap_or(""),
        v["summary"].as_str().unwrap_or(""),
    ));
    out
}
