//! `plant_node simulate --json`: the chapter 6 run through the command line.

use serde_json::Value;
use std::process::Command;

fn simulate(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .arg("simulate")
        .args(args)
        .arg("--json")
        .output()
        .expect("run plant_node");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON")
}

#[test]
fn chapter_6_unconstrained_converges_in_a_tenth_of_a_second() {
    let v = simulate(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--dpsi0",
        "0.00174533",
        "--stabilize",
        "--poles=-300,-150",
        "--no-altitude-hold",
        "--u-min=-1e12",
        "--u-max=1e12",
        "--duration",
        "0.1",
        "--step",
        "1e-5",
    ]);
    let f = &v["final"];
    assert!(f["psi"].as_f64().unwrap().abs() < 1e-6, "{v}");
    assert_eq!(v["saturated_steps"], 0);
    assert_eq!(v["steps"], 10000);
    assert_eq!(f["rpm"].as_array().unwrap().len(), 6);
}

#[test]
fn default_scenario_holds_hover_after_motor_1_fails() {
    let v = simulate(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--fail-at",
        "0.5",
        "--duration",
        "3",
        "--stabilize",
    ]);
    assert_eq!(v["fault_type"], "I");
    assert!(v["max_attitude_deviation"].as_f64().unwrap() < 0.05, "{v}");
    assert!(v["max_altitude_deviation"].as_f64().unwrap() < 0.2, "{v}");
    let p = v["final"]["position"].as_array().unwrap();
    assert!((p[2].as_f64().unwrap() - 3.0).abs() < 0.2);
}

#[test]
fn feed_forward_alone_loses_an_unstabilized_disturbance() {
    // chapter 5: without --stabilize a 1° pitch offset is never corrected
    let v = simulate(&["--frame", "quad", "--dtheta0", "0.01745", "--duration", "1"]);
    assert!(v["final"]["theta"].as_f64().unwrap() > 0.017, "{v}");
}
