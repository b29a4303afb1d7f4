//! `stabilizer_node gain --json`: the chapter 6 gain and its poles.

use serde_json::Value;
use std::process::Command;

fn gain(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_stabilizer_node"))
        .arg("gain")
        .args(args)
        .arg("--json")
        .output()
        .expect("run stabilizer_node");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[test]
fn chapter_6_gain_places_minus_300_and_minus_150() {
    // the thesis's model: no drag (drag adds its rate damping to f_ẋ and so to K)
    let v = gain(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--poles=-300,-150",
        "--no-drag",
    ]);
    assert_eq!(v["controllable"], true);
    assert_eq!(v["rank"], 6);
    let k = v["gain"].as_array().unwrap();
    assert_eq!(k.len(), 5);
    assert_eq!(k[0].as_array().unwrap().len(), 6);
    // (6.18) with the θ, θ̇ columns negated: first row 1e11 × (0.8273, 0.0336, −0.0591, 0.0083, 0.0003, −0.0006)
    let row0: Vec<f64> = k[0]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap() / 1e11)
        .collect();
    for (g, w) in row0
        .iter()
        .zip([0.8273, 0.0336, -0.0591, 0.0083, 0.0003, -0.0006])
    {
        assert!((g - w).abs() <= 0.00005 + 1e-9, "{row0:?}");
    }
    let mut re: Vec<f64> = v["poles"]
        .as_array()
        .unwrap()
        .iter()
        .map(|p| p[0].as_f64().unwrap())
        .collect();
    re.sort_by(f64::total_cmp);
    for (g, w) in re
        .iter()
        .zip([-300.0, -300.0, -300.0, -150.0, -150.0, -150.0])
    {
        assert!((g - w).abs() < 1e-6 * 300.0, "{re:?}");
    }
    let b = gain(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--poles",
        "-300,-150",
        "--altitude-hold",
    ]);
    assert_eq!(b["rank"], 8);
}

#[test]
fn bad_poles_are_refused() {
    let out = Command::new(env!("CARGO_BIN_EXE_stabilizer_node"))
        .args(["gain", "--frame", "hexa", "--poles=1,2", "--json"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("poles"));
}
