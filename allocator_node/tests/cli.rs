//! The thesis's printed allocations (chapter 5; the table in docs/model.md) through
//! `allocator_node solve --json`, to 1e-6 relative.

use serde_json::Value;
use std::process::Command;

fn solve(args: &[&str]) -> Value {
    let out = Command::new(env!("CARGO_BIN_EXE_allocator_node"))
        .arg("solve")
        .args(args)
        .arg("--json")
        .output()
        .expect("run allocator_node");
    assert!(
        out.status.success(),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    serde_json::from_slice(&out.stdout).expect("JSON on stdout")
}

fn rpm(v: &Value) -> Vec<f64> {
    v["rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect()
}

fn check(v: &Value, want: &[f64]) {
    let got = rpm(v);
    assert_eq!(got.len(), want.len(), "{v}");
    for (g, w) in got.iter().zip(want) {
        if *w == 0.0 {
            assert!(g.abs() < 1e-3, "{v}");
        } else {
            assert!((g - w).abs() / w < 1e-6, "got {g}, printed {w}: {v}");
        }
    }
}

#[test]
fn printed_cases() {
    let d = |x: f64| x.to_radians().to_string();
    check(&solve(&["--frame", "quad"]), &[4762.4891; 4]);
    check(
        &solve(&["--frame", "quad", "--psi-ddot", "2"]),
        &[4359.3992, 5134.0279, 4359.3992, 5134.0279],
    );
    check(
        &solve(&["--frame", "quad", "--theta", &d(30.0)]),
        &[5117.6279; 4],
    );
    check(
        &solve(&["--frame", "quad", "--phi", &d(20.0)]),
        &[4912.9359; 4],
    );
    check(&solve(&["--frame", "quad", "--c", "3"]), &[5442.4121; 4]);
    check(&solve(&["--frame", "quad", "--c=-0.1"]), &[4738.1449; 4]);
    check(&solve(&["--frame", "quad", "--c", "-0.1"]), &[4738.1449; 4]);
    check(
        &solve(&["--frame", "hexa", "--psi-ddot", "1"]),
        &[
            3570.2251, 4483.3457, 4483.3457, 4052.5853, 4052.5853, 4876.2003,
        ],
    );
    check(
        &solve(&["--frame", "hexa", "--theta", &d(1.0)]),
        &[4273.7220; 6],
    );
    check(
        &solve(&["--frame", "octo", "--theta", "0.01745"]),
        &[4896.1635; 8],
    );
    let a = solve(&["--frame", "hexa", "--failed", "3"]);
    assert_eq!(a["fault_type"], "I");
    check(
        &a,
        &[5233.820507, 5233.820507, 0.0, 5233.820507, 5233.820507, 0.0],
    );
    let c = solve(&["--frame", "quad", "--failed", "2"]);
    assert_eq!(c["fault_type"], "II");
    check(&c, &[6735.1766, 0.0, 6735.1766, 0.0]);
    assert!(
        (c["psi_ddot"].as_f64().unwrap() + 12.3371).abs() <= 0.5e-4,
        "{c}"
    );
    // with drag (the default) the spin settles at ψ̇* (docs/physics.md);
    // the thesis's drag-free model has none
    assert!(
        (c["psi_dot_equilibrium"].as_f64().unwrap() + 7.9333).abs() < 1e-3,
        "{c}"
    );
    let thesis = solve(&["--frame", "quad", "--failed", "2", "--no-drag"]);
    assert_eq!(thesis["psi_dot_equilibrium"], 0.0);
    assert_eq!(thesis["psi_ddot"], c["psi_ddot"]);
    let dd = solve(&[
        "--frame",
        "quad",
        "--failed",
        "1,3",
        "--phi-ddot",
        "17.4533",
    ]);
    assert_eq!(dd["case"], "D");
    check(&dd, &[0.0, 6535.6936, 0.0, 6928.9189]);
    assert!(
        (dd["psi_ddot"].as_f64().unwrap() - 12.3371).abs() <= 0.5e-4,
        "{dd}"
    );
    check(
        &solve(&["--frame", "hexa", "--failed", "1"]),
        &[0.0, 5233.8205, 5233.8205, 0.0, 5233.8205, 5233.8205],
    );
}

#[test]
fn bad_arguments_exit_nonzero_with_one_line() {
    for args in [
        vec!["--frame", "quad", "--failed", "5"],
        vec!["--frame", "tri"],
        vec!["--frame", "quad", "--theta", "NaN"],
        vec!["--frame", "quad", "--theta", "1.5707963267948966"],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_allocator_node"))
            .arg("solve")
            .args(&args)
            .arg("--json")
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?} should fail");
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!err.trim().is_empty(), "{args:?}: no reason given");
    }
}

#[test]
fn infeasible_is_reported_not_an_error() {
    let v = solve(&["--frame", "quad", "--failed", "1,2"]);
    assert_eq!(v["fault_type"], "infeasible");
    assert!(!v["message"].as_str().unwrap().is_empty());
    assert!(rpm(&v).iter().all(|w| *w == 0.0));
}
