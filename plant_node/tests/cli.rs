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
        // the thesis's model: no drag, instantaneous motors
        "--no-drag",
        "--motor-time-constant",
        "0",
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
        // attitude and altitude only: position hold tilts to come back
        "--no-position-hold",
    ]);
    assert_eq!(v["fault_type"], "I");
    // physical model (drag, 30 ms motor lag): the lagging motors leave a yaw
    // rate the one-sided yaw cannot brake; the rotor drag stops it at about
    // 0.11 rad (0.47 without drag); pitch and roll are held exactly
    assert!(v["max_attitude_deviation"].as_f64().unwrap() < 0.2, "{v}");
    for k in ["theta", "phi"] {
        assert!(v["final"][k].as_f64().unwrap().abs() < 1e-6, "{v}");
    }
    assert!(v["max_altitude_deviation"].as_f64().unwrap() < 0.2, "{v}");
    let p = v["final"]["position"].as_array().unwrap();
    assert!((p[2].as_f64().unwrap() - 3.0).abs() < 0.2);
    assert_eq!(v["on_ground"], false);
    // with instantaneous motors the fault leaves no transient at all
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
        "--motor-time-constant",
        "0",
    ]);
    assert!(v["max_attitude_deviation"].as_f64().unwrap() < 1e-9, "{v}");
}

#[test]
fn quad_motor_2_spin_settles_at_psi_dot_equilibrium() {
    // issue 9's first case: the type II spin settles where drag balances it,
    // and the stabilizer linearized there takes a 0.02 rad pitch back
    let v = simulate(&[
        "--frame",
        "quad",
        "--failed",
        "2",
        "--stabilize",
        "--dtheta0",
        "0.02",
        "--duration",
        "30",
        "--step",
        "1e-3",
    ]);
    let star = v["psi_dot_equilibrium"].as_f64().unwrap();
    assert!((star + 7.9333).abs() < 1e-3, "{v}");
    let f = &v["final"];
    let psi_dot = f["psi_dot"].as_f64().unwrap();
    assert!((psi_dot - star).abs() < 0.02 * star.abs(), "{v}");
    for k in ["theta", "phi"] {
        assert!(f[k].as_f64().unwrap().abs() < 1e-3, "{v}");
    }
    // without drag the thesis's spin accelerates for ever: ψ̇ = ψ̈ t
    let v = simulate(&[
        "--frame",
        "quad",
        "--failed",
        "2",
        "--stabilize",
        "--duration",
        "10",
        "--step",
        "1e-3",
        "--no-drag",
        "--motor-time-constant",
        "0",
    ]);
    assert!(
        (v["final"]["psi_dot"].as_f64().unwrap() + 123.37).abs() < 0.1,
        "{v}"
    );
    assert_eq!(v["psi_dot_equilibrium"], 0.0);
}

#[test]
fn infeasible_and_beyond_the_thesis_fault_sets_end_on_the_ground() {
    for failed in ["1,2", "1,2,3,4"] {
        let v = simulate(&[
            "--frame",
            "quad",
            "--failed",
            failed,
            "--duration",
            "5",
            "--step",
            "1e-3",
        ]);
        assert_eq!(v["fault_type"], "infeasible", "{v}");
        assert_eq!(v["on_ground"], true, "{v}");
        let z = v["final"]["position"][2].as_f64().unwrap();
        assert_eq!(z, 0.0, "{v}");
        let impact = v["impact_speed"].as_f64().unwrap();
        assert!(impact > 7.0 && impact < 7.7, "{v}");
    }
    // a motor listed twice is refused, with the reason
    let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .args(["simulate", "--frame", "quad", "--failed", "2,2", "--json"])
        .output()
        .expect("run plant_node");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("more than once"));
}

#[test]
fn feed_forward_alone_loses_an_unstabilized_disturbance() {
    // chapter 5: without --stabilize a 1° pitch offset is never corrected
    let v = simulate(&["--frame", "quad", "--dtheta0", "0.01745", "--duration", "1"]);
    assert!(v["final"]["theta"].as_f64().unwrap() > 0.017, "{v}");
}

#[test]
fn position_hold_goal_and_landing_from_the_command_line() {
    // hexa {1}: back where it started after a tilt, position hold on by default
    let v = simulate(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--dtheta0",
        "0.01",
        "--duration",
        "20",
        "--step",
        "1e-3",
    ]);
    assert_eq!(v["position_hold"], true, "{v}");
    assert!(v["position_error"].as_f64().unwrap() < 0.01, "{v}");
    // the same with --no-position-hold drifts (issue 11: 0.44 m in 30 s)
    let v = simulate(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--dtheta0",
        "0.01",
        "--duration",
        "20",
        "--step",
        "1e-3",
        "--no-position-hold",
    ]);
    assert_eq!(v["position_hold"], false, "{v}");
    assert!(v["position_error"].is_null());
    let p = &v["final"]["position"];
    assert!(
        p[0].as_f64().unwrap().hypot(p[1].as_f64().unwrap()) > 0.05,
        "{v}"
    );
    // a goal, then land there
    let v = simulate(&[
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--duration",
        "36",
        "--step",
        "1e-3",
        "--goal=2,-1,4",
        "--goal-at",
        "1",
        "--land-at",
        "21",
    ]);
    assert_eq!(v["landed"], true, "{v}");
    assert_eq!(v["on_ground"], true, "{v}");
    assert!(v["impact_speed"].as_f64().unwrap() <= 0.5, "{v}");
    let p = &v["final"]["position"];
    assert!((p[0].as_f64().unwrap() - 2.0).abs() < 0.05, "{v}");
    assert!((p[1].as_f64().unwrap() + 1.0).abs() < 0.05, "{v}");
    assert!(v["position_error"].as_f64().unwrap() < 0.05, "{v}");
    // bad goals are refused with the parameter's name
    for (args, name) in [
        (vec!["--goal=1,2"], "goal"),
        (vec!["--goal=1,2,3", "--no-position-hold"], "goal"),
        (vec!["--position-poles=0.5,-1"], "position_poles"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
            .args([
                "simulate",
                "--frame",
                "hexa",
                "--failed",
                "1",
                "--stabilize",
            ])
            .args(&args)
            .output()
            .expect("run plant_node");
        assert!(!out.status.success(), "{args:?}");
        assert!(
            String::from_utf8_lossy(&out.stderr).contains(name),
            "{args:?}"
        );
    }
}

/// An upset offline: any angles, body rates and a start high up; the plant
/// flies through θ = ±π/2 in its quaternion chart and reports it.
#[test]
fn an_upset_from_any_angle_with_body_rates_keeps_flying() {
    let v = simulate(&[
        "--frame",
        "quad",
        "--initial-position",
        "1,-2,50",
        "--omega0",
        "0.5,4,-1",
        "--dtheta0",
        "2.5",
        "--dphi0=-4",
        "--duration",
        "1.5",
        "--step",
        "1e-3",
    ]);
    let f = &v["final"];
    for k in ["psi", "theta", "phi", "psi_dot", "theta_dot", "phi_dot"] {
        assert!(f[k].as_f64().unwrap().is_finite(), "{k}: {v}");
    }
    assert!(f["theta"].as_f64().unwrap().abs() <= std::f64::consts::FRAC_PI_2);
    let q: Vec<f64> = serde_json::from_value(f["orientation"].clone()).unwrap();
    assert!(
        (q.iter().map(|c| c * c).sum::<f64>() - 1.0).abs() < 1e-9,
        "{v}"
    );
    assert!(["euler", "quaternion"].contains(&f["attitude_chart"].as_str().unwrap()));
    // it started at 50 m and, tumbling on the feed-forward, went down
    let min = v["min_altitude"].as_f64().unwrap();
    assert!(min < 50.0 && min > 30.0, "{v}");
}

#[test]
fn bad_upset_arguments_are_refused() {
    for args in [
        &["--omega0", "1,2"][..],
        &["--initial-position", "0,0,-1"][..],
        &["--initial-position", "0,0,nan"][..],
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
            .arg("simulate")
            .args(args)
            .output()
            .unwrap();
        assert!(!out.status.success(), "{args:?}");
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(err.trim().lines().count(), 1, "{args:?}: {err}");
    }
}

/// `--stabilize` from upside down with body rates: the recovery law brings
/// it back; `--no-recovery` leaves Theorem 8's law alone.
#[test]
fn stabilize_recovers_from_upside_down_and_no_recovery_switches_it_off() {
    let args = [
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--initial-position",
        "0,0,50",
        "--dphi0",
        "3.0",
        "--omega0",
        "2,-3,1",
        "--stabilize",
        "--duration",
        "5",
        "--step",
        "1e-3",
    ];
    let v = simulate(&args);
    assert!(v["final"]["tilt"].as_f64().unwrap() < 0.05, "{v}");
    assert!(v["recovery_steps"].as_u64().unwrap() > 100, "{v}");
    assert!(v["min_altitude"].as_f64().unwrap() > 40.0, "{v}");
    let mut off = args.to_vec();
    off.push("--no-recovery");
    let v = simulate(&off);
    assert_eq!(v["recovery_steps"], 0);
    println!("without recovery: {}", v["final"]);
}

/// Wind, a gust, model error, delay and the statistics of issue 23 through
/// the command line (docs/disturbance.md): hexa {1} in 5 m/s with a gust,
/// a heavier plant with its centre of mass forward, 5 ms late states every
/// 4 ms, step 1 ms.
#[test]
fn wind_a_gust_and_model_error_through_the_command_line() {
    let base = [
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--duration",
        "12",
        "--step",
        "1e-3",
        "--wind",
        "5,0,0",
        "--gust",
        "6,2,0,2,0",
        "--mass-scale",
        "1.1",
        "--cog-offset",
        "0.01,0,0",
        "--state-delay",
        "0.005",
        "--command-period",
        "0.004",
        "--stats-from",
        "5",
    ];
    let v = simulate(&base);
    let (max, mean) = (
        v["position_error_max"].as_f64().unwrap(),
        v["position_error_mean"].as_f64().unwrap(),
    );
    assert_eq!(v["integral"], true);
    assert!(max < 0.3 && mean < max, "{v}");
    let mut without = base.to_vec();
    without.push("--no-integral");
    let v = simulate(&without);
    assert!(v["position_error"].as_f64().unwrap() > 5.0, "{v}");
    // refused with the reason
    for (flag, value, why) in [
        ("--thrust-scale", "1,1", "thrust_scale"),
        ("--gust", "1,0,1,1,1", "gust"),
        ("--mass-scale", "0", "mass_scale"),
    ] {
        let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
            .args(["simulate", "--stabilize", flag, value, "--json"])
            .output()
            .expect("run plant_node");
        assert!(!out.status.success());
        let text = String::from_utf8_lossy(&out.stdout).to_string()
            + &String::from_utf8_lossy(&out.stderr);
        assert!(text.contains(why), "{flag} {value}: {text}");
    }
}

/// Partial faults through the command line (docs/partial_faults.md): a hexa
/// motor at 60 % from t = 1 s, known to the controller, is held; with
/// `--detect` the detector declares it with its estimate.
#[test]
fn a_degraded_motor_is_flown_and_with_detect_declared() {
    let v = simulate(&[
        "--frame",
        "hexa",
        "--degraded",
        "3:0.6",
        "--degraded-at",
        "1",
        "--stabilize",
        "--duration",
        "3",
        "--step",
        "5e-4",
    ]);
    assert!(v["max_tilt"].as_f64().unwrap() < 0.05, "{v}");
    assert_eq!(v["partial_faults"]["degraded"][0]["motor"], 3);
    assert_eq!(v["allocation_assumed"], "degraded 3:0.6");
    // the weak motor turns faster: 1/√0.6 of the others'
    let rpm: Vec<f64> = v["final"]["rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        (rpm[2] / rpm[0] - 1.0 / 0.6f64.sqrt()).abs() < 0.01,
        "{rpm:?}"
    );
    let d = simulate(&[
        "--frame",
        "hexa",
        "--degraded",
        "3:0.6",
        "--degraded-at",
        "1",
        "--detect",
        "--duration",
        "2",
    ]);
    let declared = d["detection"]["declared"].as_array().unwrap();
    assert_eq!(declared.len(), 1, "{d}");
    assert_eq!(declared[0]["kind"], "degraded");
    assert_eq!(declared[0]["motor"], 3);
    let t = declared[0]["t"].as_f64().unwrap();
    assert!(t > 1.0 && t <= 1.3, "{d}");
    assert!((declared[0]["effectiveness"].as_f64().unwrap() - 0.6).abs() <= 0.05);
    assert!(d["max_tilt"].as_f64().unwrap() < 0.1);
    // and a bad one is refused with the reason
    let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .args([
            "simulate",
            "--frame",
            "hexa",
            "--failed",
            "3",
            "--degraded",
            "3:0.6",
        ])
        .output()
        .expect("run plant_node");
    assert!(!out.status.success());
    assert!(String::from_utf8_lossy(&out.stderr).contains("already failed"));
}
