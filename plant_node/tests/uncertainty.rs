//! `plant_node sweep --uncertainty` through the command line, on a tiny map
//! (three hexa fault sets × 3 draws, 4 s flights): the same rows for a seed
//! whatever the thread count and the shards, another seed other draws, the
//! worst draw's replay line flying its figure again through `simulate`, and
//! a bad key of the YAML file refused by name.

use std::path::Path;
use std::process::{Command, Output};

use serde_json::Value;

fn plant(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .current_dir(dir)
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

const RANGES: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/../docs/uncertainty.yaml");

fn map(dir: &Path, seed: &str, threads: &str, out: &str, extra: &[&str]) -> String {
    let mut a = vec![
        "sweep",
        "--uncertainty",
        RANGES,
        "--draws",
        "3",
        "--seed",
        seed,
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--failed",
        "1,2",
        "--failed",
        "2,4,6",
        "--duration",
        "4",
        "--stats-from",
        "2",
        "--threads",
        threads,
        "-o",
        out,
    ];
    a.extend(extra);
    ok(plant(dir, &a));
    std::fs::read_to_string(dir.join(out)).unwrap()
}

fn rows(text: &str) -> Vec<csv::StringRecord> {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    r.records().map(|x| x.unwrap()).collect()
}

fn column(text: &str, name: &str) -> usize {
    let mut r = csv::Reader::from_reader(text.as_bytes());
    r.headers().unwrap().iter().position(|c| c == name).unwrap()
}

#[test]
fn the_map_is_the_same_for_a_seed_and_its_worst_draw_flies_again() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    let one = map(dir, "5", "1", "one.csv", &[]);
    let two = map(dir, "5", "2", "two.csv", &[]);
    assert_eq!(one, two, "the thread count changes nothing");
    // 3 sets × 3 draws and a header
    assert_eq!(one.lines().count(), 10, "{one}");
    map(dir, "5", "2", "a.csv", &["--shard", "0/2"]);
    map(dir, "5", "2", "b.csv", &["--shard", "1/2"]);
    ok(plant(
        dir,
        &["sweep", "merge", "a.csv", "b.csv", "-o", "merged.csv"],
    ));
    let merged = std::fs::read_to_string(dir.join("merged.csv")).unwrap();
    assert_eq!(merged, one, "the joined shards are the whole map");
    let other = map(dir, "6", "2", "other.csv", &[]);
    assert_ne!(other, one, "another seed draws other plants");

    // the adjacent pair {1,2} lands in the certain-model map (no tilt
    // margin; a drawn plant may have a sliver of it and then lands): none of
    // its draws holds; hexa {1} keeps its margin in every draw
    let sets_text = std::fs::read_to_string(dir.join("one.sets.csv")).unwrap();
    let sets = rows(&sets_text);
    let (fs, class, wm, held, rp, worst) = (
        column(&sets_text, "fault_set"),
        column(&sets_text, "class"),
        column(&sets_text, "with_margin"),
        column(&sets_text, "held"),
        column(&sets_text, "replay"),
        column(&sets_text, "worst_position_error_max"),
    );
    assert_eq!(sets.len(), 3);
    let pair = sets.iter().find(|r| &r[fs] == "{1,2}").unwrap();
    assert_eq!((&pair[class], &pair[held]), ("land", "0"), "{sets_text}");
    let hexa1 = sets.iter().find(|r| &r[fs] == "{1}").unwrap();
    assert_eq!(&hexa1[wm], "3");
    let line = &hexa1[rp];
    assert!(
        line.starts_with("plant_node simulate --frame hexa --failed 1 "),
        "{line}"
    );
    let figure: f64 = hexa1[worst].parse().unwrap();

    // the replay line through simulate: the same figure
    let args: Vec<&str> = line.split_whitespace().skip(1).collect();
    let out = ok(plant(dir, &args));
    let v: Value = serde_json::from_str(&out).unwrap();
    let again = v["position_error_max"].as_f64().unwrap();
    assert_eq!(again, figure, "{line}");

    // the summary names the map's verdict per set
    let s: Value =
        serde_json::from_str(&std::fs::read_to_string(dir.join("one.json")).unwrap()).unwrap();
    assert_eq!(s["frames"][0]["frame"], "hexa");
    assert_eq!(s["frames"][0]["draws"], 9);
    assert_eq!(s["seed"], 5);
}

#[test]
fn a_bad_key_of_the_ranges_is_refused_by_name() {
    let tmp = tempfile::tempdir().unwrap();
    let dir = tmp.path();
    std::fs::write(
        dir.join("bad.yaml"),
        "mass_scale: [0.9, 1.1]\nwind_sped: [0, 5]\n",
    )
    .unwrap();
    let out = plant(
        dir,
        &[
            "sweep",
            "--uncertainty",
            "bad.yaml",
            "--draws",
            "2",
            "--frame",
            "hexa",
        ],
    );
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("wind_sped") && err.contains("bad.yaml"),
        "{err}"
    );
    // and --draws without a file
    let out = plant(dir, &["sweep", "--draws", "2", "--frame", "quad"]);
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("--uncertainty"));
}
