//! The sweep's files: the CSV of rows (written, read back, merged), the JSON
//! summary, and the printed table.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use multirotor_model::sweep::{summarize, Class, Outcome, Row};
use multirotor_model::uncertainty::DrawRow;
use multirotor_model::ModelError;
use serde::{de::DeserializeOwned, Serialize};
use serde_json::{json, Value};

use super::file_error;

/// A row of a sweep's CSV: where it is in the whole sweep.
pub trait Indexed: Serialize + DeserializeOwned {
    /// Index in the whole sweep.
    fn flight(&self) -> usize;
    /// The whole sweep's number of flights.
    fn flights(&self) -> usize;
}

impl Indexed for Row {
    fn flight(&self) -> usize {
        self.flight
    }
    fn flights(&self) -> usize {
        self.flights
    }
}

impl Indexed for DrawRow {
    fn flight(&self) -> usize {
        self.flight
    }
    fn flights(&self) -> usize {
        self.flights
    }
}

/// Is this CSV a robustness map's (`sweep --uncertainty`: a `replay` column)?
pub fn is_uncertainty_csv(path: &Path) -> Result<bool, ModelError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| file_error(path, e))?;
    let h = r.headers().map_err(|e| file_error(path, e))?;
    Ok(h.iter().any(|c| c == "replay"))
}

/// Write the rows as CSV with a header line.
pub fn write_rows<R: Serialize>(path: &Path, rows: &[R]) -> Result<(), ModelError> {
    let mut w = csv::Writer::from_path(path).map_err(|e| file_error(path, e))?;
    for r in rows {
        w.serialize(r).map_err(|e| file_error(path, e))?;
    }
    w.flush().map_err(|e| file_error(path, e))
}

/// Read the rows of a sweep CSV (the header names the columns; a row that
/// does not parse is an error naming its line).
pub fn read_rows<R: DeserializeOwned>(path: &Path) -> Result<Vec<R>, ModelError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| file_error(path, e))?;
    r.deserialize()
        .map(|row| row.map_err(|e| file_error(path, e)))
        .collect()
}

/// Join the shards' rows: one sweep (the same `flights` total everywhere),
/// each flight once, in the sweep's order; missing flights are an error
/// unless `partial`.
pub fn merge<R: Indexed>(inputs: &[PathBuf], partial: bool) -> Result<Vec<R>, ModelError> {
    let mut by_index: BTreeMap<usize, (R, &Path)> = BTreeMap::new();
    let mut total: Option<(usize, &Path)> = None;
    for path in inputs {
        for row in read_rows::<R>(path)? {
            match total {
                None => total = Some((row.flights(), path)),
                Some((n, first)) if n != row.flights() => {
                    return Err(file_error(
                        path,
                        format!(
                            "flight {} belongs to a sweep of {} flights, {} to one of {n}: not shards of one sweep",
                            row.flight(),
                            row.flights(),
                            first.display()
                        ),
                    ))
                }
                Some(_) => {}
            }
            if row.flight() >= row.flights() {
                return Err(file_error(
                    path,
                    format!("flight {} of a sweep of {}", row.flight(), row.flights()),
                ));
            }
            if let Some((_, other)) = by_index.get(&row.flight()) {
                return Err(file_error(
                    path,
                    format!(
                        "flight {} is also in {} (a shard given twice?)",
                        row.flight(),
                        other.display()
                    ),
                ));
            }
            by_index.insert(row.flight(), (row, path));
        }
    }
    let n = total.map_or(0, |(n, _)| n);
    let missing = n - by_index.len();
    if missing > 0 && !partial {
        let first: Vec<String> = (0..n)
            .filter(|i| !by_index.contains_key(i))
            .take(5)
            .map(|i| i.to_string())
            .collect();
        return Err(ModelError::InvalidParameter {
            name: "merge".into(),
            reason: format!(
                "{missing} of {n} flights are missing (first: {}): a shard not given? (--partial writes what there is)",
                first.join(", ")
            ),
        });
    }
    Ok(by_index.into_values().map(|(r, _)| r).collect())
}

/// The JSON summary of rows: per frame, fault sets by class, flights by
/// outcome, what did not end as expected; NaN-free.
pub fn summary_json(rows: &[Row]) -> Value {
    let frames: Vec<Value> = summarize(rows)
        .into_iter()
        .map(|s| {
            let classes: serde_json::Map<String, Value> = Class::ALL
                .iter()
                .map(|&c| (c.name().to_string(), json!(s.class_count(c))))
                .collect();
            let outcomes: serde_json::Map<String, Value> = Outcome::ALL
                .iter()
                .map(|&o| (o.name().to_string(), json!(s.outcome_count(o))))
                .collect();
            json!({
                "frame": s.frame,
                "fault_sets": s.fault_sets,
                "flights": s.flights,
                "sets_by_class": classes,
                "flights_by_outcome": outcomes,
                "sets_as_expected": s.sets_as_expected,
                "sets_held_from_every_disturbance": s.sets_held,
                "sets_position_held_from_every_disturbance": s.sets_position_held,
                "unexpected": s.unexpected,
            })
        })
        .collect();
    json!({"flights": rows.len(), "frames": frames})
}

pub fn write_json(path: &Path, v: &Value) -> Result<(), ModelError> {
    let text = serde_json::to_string_pretty(v).map_err(|e| file_error(path, e))?;
    std::fs::write(path, text + "\n").map_err(|e| file_error(path, e))
}

fn count(v: &Value, key: &str, name: &str) -> u64 {
    v[key][name].as_u64().unwrap_or(0)
}

/// The printed summary: per frame, the fault sets by how they are flown and
/// whether every flight did so; the flights by outcome; the speed.
pub fn table(v: &Value) -> String {
    let mut out = String::new();
    let frames = v["frames"].as_array().cloned().unwrap_or_default();
    out.push_str(
        "| frame | fault sets | held | held spinning | lands | infeasible | no law | as expected from every disturbance | position held |\n",
    );
    out.push_str("|---|---|---|---|---|---|---|---|---|\n");
    for f in &frames {
        let c = |n: &str| count(f, "sets_by_class", n);
        out.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} |\n",
            f["frame"].as_str().unwrap_or(""),
            f["fault_sets"],
            c("hold"),
            c("spin"),
            c("land"),
            c("infeasible"),
            c("no_law"),
            f["sets_as_expected"],
            f["sets_position_held_from_every_disturbance"],
        ));
    }
    out.push_str("\n| frame | flights |");
    for o in Outcome::ALL {
        out.push_str(&format!(" {} |", o.name()));
    }
    out.push_str("\n|---|---|");
    for _ in Outcome::ALL {
        out.push_str("---|");
    }
    out.push('\n');
    for f in &frames {
        out.push_str(&format!(
            "| {} | {} |",
            f["frame"].as_str().unwrap_or(""),
            f["flights"]
        ));
        for o in Outcome::ALL {
            out.push_str(&format!(" {} |", count(f, "flights_by_outcome", o.name())));
        }
        out.push('\n');
    }
    for f in &frames {
        for u in f["unexpected"].as_array().into_iter().flatten() {
            out.push_str(&format!(
                "not as expected: {} {}\n",
                f["frame"].as_str().unwrap_or(""),
                u.as_str().unwrap_or("")
            ));
        }
    }
    let s = &v["speed"];
    if s.is_object() {
        out.push_str(&format!(
            "\n{} flights, {} steps in {:.2} s on {} threads ({:.2} cores used: {:.2} s of CPU): {:.0} steps/s (load average {} before, {} after)\n",
            v["flights"],
            s["steps"],
            s["wall_s"].as_f64().unwrap_or(0.0),
            s["threads"],
            s["cores_used"].as_f64().unwrap_or(f64::NAN),
            s["cpu_s"].as_f64().unwrap_or(f64::NAN),
            s["steps_per_s"].as_f64().unwrap_or(0.0),
            s["load_average_before"],
            s["load_average_after"],
        ));
        let r = &s["simulate_reference"];
        if r.is_object() {
            out.push_str(&format!(
                "single-threaded `{}` (faster of before and after the sweep): {:.0} steps/s; sweep / simulate = {:.2}\n",
                r["command"].as_str().unwrap_or(""),
                r["steps_per_s"].as_f64().unwrap_or(0.0),
                r["ratio"].as_f64().unwrap_or(0.0),
            ));
            let q = &s["sample_reference"];
            out.push_str(&format!(
                "single-threaded, every 20th of the sweep's own flights ({}, faster of before and after): {:.0} steps/s; sweep / sample = {:.2}\n",
                q["flights"],
                q["steps_per_s"].as_f64().unwrap_or(0.0),
                q["ratio"].as_f64().unwrap_or(0.0),
            ));
        }
        out.push_str(&format!(
            "machine: {} cpus, {}\n",
            s["machine"]["cpus"],
            s["machine"]["cpu_model"].as_str().unwrap_or("")
        ));
    }
    out.push_str(&format!(
        "wrote {}, {}{}\n",
        v["csv"].as_str().unwrap_or(""),
        v["summary"].as_str().unwrap_or(""),
        v["png"]
            .as_str()
            .map(|p| format!(", {p}"))
            .unwrap_or_default()
    ));
    out
}
