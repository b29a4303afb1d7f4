//! `plant_node sweep` through the command line, on a small share of the map
//! (the quad's 11 fault sets from two disturbances): shards that join into
//! exactly the unsharded sweep, a merge that refuses what is not one sweep,
//! the summary's verdicts, the map PNG, and a spin pattern on the command line.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn sweep(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .current_dir(dir)
        .arg("sweep")
        .args(args)
        .output()
        .expect("run plant_node")
}

fn ok(out: Output) -> String {
    assert!(
        out.status.success(),
        "{}\n{}",
        String::from_utf8_lossy(&out.stdout),
        String::from_utf8_lossy(&out.stderr)
    );
    String::from_utf8_lossy(&out.stdout).into_owned()
}

fn json(dir: &Path, file: &str) -> Value {
    let text = std::fs::read_to_string(dir.join(file)).expect("summary written");
    serde_json::from_str(&text).expect("JSON")
}

const QUAD: [&str; 6] = [
    "--frame",
    "quad",
    "--disturbance",
    "pitch+1deg",
    "--disturbance",
    "torque-impulse",
];

#[test]
fn shards_merge_into_the_whole_sweep_and_the_map_says_what_each_fault_set_does() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let mut whole: Vec<&str> = QUAD.to_vec();
    whole.extend(["-o", "all.csv"]);
    let table = ok(sweep(dir, &whole));
    for (i, name) in [(0, "a.csv"), (1, "b.csv")] {
        let shard = format!("{i}/2");
        let mut a: Vec<&str> = QUAD.to_vec();
        a.extend(["--shard", &shard, "-o", name, "--no-baseline", "--no-png"]);
        ok(sweep(dir, &a));
    }
    ok(sweep(dir, &["merge", "a.csv", "b.csv", "-o", "merged.csv"]));
    let all = std::fs::read_to_string(dir.join("all.csv")).unwrap();
    let merged = std::fs::read_to_string(dir.join("merged.csv")).unwrap();
    // 11 fault sets × 2 disturbances, a header line
    assert_eq!(all.lines().count(), 23, "{all}");
    assert_eq!(merged, all, "the joined shards are the unsharded sweep");
    let a = std::fs::read_to_string(dir.join("a.csv")).unwrap();
    assert_eq!(a.lines().count(), 12);

    // the verdicts of docs/physics.md for the quad, and every flight did
    // what its verdict says
    let s = json(dir, "all.json");
    let quad = &s["frames"][0];
    assert_eq!(quad["frame"], "quad");
    assert_eq!(quad["fault_sets"], 11);
    for (class, n) in [("hold", 1), ("spin", 6), ("land", 0), ("infeasible", 4)] {
        assert_eq!(quad["sets_by_class"][class], n, "{class}: {quad}");
    }
    assert_eq!(quad["sets_as_expected"], 11, "{quad}");
    assert_eq!(quad["flights_by_outcome"]["held_spinning"], 12);
    assert_eq!(quad["flights_by_outcome"]["crashed"], 8);
    // the speed figures come with their single-threaded reference
    let r = s["speed"]["simulate_reference"]["ratio"].as_f64().unwrap();
    assert!(r.is_finite() && r > 0.0, "{s}");
    assert!(table.contains("sweep / simulate"), "{table}");
    // the merged summary says the same about the fault sets
    let m = json(dir, "merged.json");
    assert_eq!(m["frames"], s["frames"]);
    let png = std::fs::read(dir.join("merged.png")).unwrap();
    assert_eq!(&png[..8], b"\x89PNG\r\n\x1a\n");

    // a merge that is not one whole sweep is refused, saying why
    let missing = sweep(dir, &["merge", "a.csv", "-o", "x.csv"]);
    assert!(!missing.status.success());
    assert!(
        String::from_utf8_lossy(&missing.stderr).contains("11 of 22 flights are missing"),
        "{}",
        String::from_utf8_lossy(&missing.stderr)
    );
    let twice = sweep(dir, &["merge", "a.csv", "a.csv", "-o", "x.csv"]);
    assert!(String::from_utf8_lossy(&twice.stderr).contains("a shard given twice"));
    ok(sweep(
        dir,
        &["merge", "a.csv", "-o", "part.csv", "--partial", "--no-png"],
    ));
}

#[test]
fn bad_arguments_are_refused_with_the_reason() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    for (args, why) in [
        (vec!["--shard", "2/2"], "0 ≤ I < N"),
        (vec!["--frame", "hexa-ppnn"], "letters"),
        (
            vec!["--failed", "1", "--frame", "quad", "--frame", "hexa"],
            "exactly one --frame",
        ),
        (
            vec!["--frame", "quad", "--failed", "5"],
            "motor 5 does not exist",
        ),
        (vec!["--disturbance", "gust"], "unknown disturbance"),
        (vec!["--step", "0"], "must be positive"),
    ] {
        let out = sweep(dir, &args);
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(err.contains(why), "{args:?}: {err}");
    }
    assert!(
        std::fs::read_dir(dir).unwrap().next().is_none(),
        "nothing written"
    );
}

/// `--effectiveness-grid` (docs/partial_faults.md): the quad's held sets
/// with each remaining motor at η = 0.25, 0.5, 0.75, every flight as the
/// tolerance bounds say (the intact quad keeps yaw above m g / (4 k_F u_max)
/// = 0.228, so all three of its η keep type I); a grid too fine is refused
/// with the count.
#[test]
fn an_effectiveness_grid_flies_as_the_tolerance_bounds_say() {
    let dir = tempfile::tempdir().unwrap();
    let out = ok(sweep(
        dir.path(),
        &[
            "--frame",
            "quad",
            "--effectiveness-grid",
            "0.25",
            "-o",
            "grid.csv",
            "--json",
        ],
    ));
    let v: Value = serde_json::from_str(out.trim()).unwrap();
    let flights = v["flights"].as_u64().unwrap();
    assert_eq!(flights, 3 * v["cells"].as_u64().unwrap());
    assert!(flights >= 30, "{v}");
    assert_eq!(v["as_the_bounds_say"], v["flights"], "{v}");
    let csv = std::fs::read_to_string(dir.path().join("grid.csv")).unwrap();
    let intact: Vec<&str> = csv
        .lines()
        .filter(|l| l.starts_with("quad,\"{}\""))
        .collect();
    assert_eq!(intact.len(), 12, "{csv}");
    assert!(
        intact.iter().all(|l| l.contains(",type_i,held,I,true")),
        "{intact:?}"
    );
    let refused = sweep(
        dir.path(),
        &["--frame", "quad", "--effectiveness-grid", "0.0001"],
    );
    assert!(!refused.status.success());
    assert!(String::from_utf8_lossy(&refused.stderr).contains("more than 20000"));
}
