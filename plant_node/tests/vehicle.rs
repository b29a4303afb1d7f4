//! Vehicles beyond the thesis's frames (docs/vehicle.md): imported from a
//! Gazebo model and PX4 parameters, flown through `simulate`, and the
//! coaxial X8 and Y6 in `vehicles/`.

use serde_json::Value;
use std::path::{Path, PathBuf};
use std::process::Command;

fn root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn run(args: &[&str]) -> Result<Value, String> {
    let out = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .args(args)
        .arg("--json")
        .current_dir(root())
        .output()
        .expect("run plant_node");
    if !out.status.success() {
        return Err(String::from_utf8_lossy(&out.stderr).into_owned());
    }
    Ok(serde_json::from_slice(&out.stdout).expect("JSON"))
}

fn import(model: &str, out: &Path) -> Value {
    run(&["vehicle", "import", model, "-o", out.to_str().unwrap()]).expect("import")
}

const X500: &str = "plant_node/tests/data/models/x500/model.sdf";

#[test]
fn the_x500_imports_with_its_figures_and_its_single_failures_are_infeasible() {
    let dir = tempfile::tempdir().unwrap();
    let file = dir.path().join("x500.yaml");
    let v = import(X500, &file);
    // base 2.0 kg + four 0.016 kg rotor links, merged from model://x500_base
    assert!((v["mass"].as_f64().unwrap() - 2.064).abs() < 1e-12, "{v}");
    // hover at √(m g / (4 k_f)) = 769.4 rad/s = 7,347 rpm, 0.59 of u_max
    let hover = v["hover_rad_s"].as_f64().unwrap();
    let want = (2.064f64 * 9.80665 / (4.0 * 8.54858e-6)).sqrt();
    assert!((hover - want).abs() < 1e-9 * want, "{hover} vs {want}");
    assert!((v["hover_fraction_of_u_max"].as_f64().unwrap() - 0.592).abs() < 1e-3);
    assert!((v["thrust_to_weight"].as_f64().unwrap() - 1.69).abs() < 5e-3);
    let f = file.to_str().unwrap();
    // it hovers held where it is
    let s = run(&[
        "simulate",
        "--vehicle",
        f,
        "--stabilize",
        "--duration",
        "3",
        "--dtheta0",
        "0.01745",
    ])
    .unwrap();
    assert!(s["final"]["tilt"].as_f64().unwrap() < 0.01, "{s}");
    // a positive yaw acceleration speeds up the cw (N) rotors 3 and 4
    let a = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .current_dir(root())
        .args([
            "simulate",
            "--vehicle",
            f,
            "--psi-ddot",
            "1",
            "--duration",
            "0.001",
            "--json",
        ])
        .output()
        .unwrap();
    assert!(a.status.success());
    let rpm: Vec<f64> = serde_json::from_slice::<Value>(&a.stdout).unwrap()["final"]["rpm"]
        .as_array()
        .unwrap()
        .iter()
        .map(|x| x.as_f64().unwrap())
        .collect();
    assert!(
        rpm[2] > rpm[0] + 100.0 && rpm[3] > rpm[1] + 100.0,
        "{rpm:?}"
    );
    // each single failure: infeasible, with the reason, and it falls
    for m in ["1", "2", "3", "4"] {
        let s = run(&[
            "simulate",
            "--vehicle",
            f,
            "--failed",
            m,
            "--stabilize",
            "--duration",
            "3",
        ])
        .unwrap();
        assert_eq!(s["fault_type"], "infeasible", "{m}: {s}");
        let why = s["allocation_message"].as_str().unwrap_or("");
        assert!(why.contains("thrust-to-weight ratio is 1.69"), "{m}: {why}");
        assert!(s["touchdown"].is_object(), "{m}: it falls: {s}");
    }
}

#[test]
fn a_stronger_x500_flies_a_single_failure_spinning() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join(X500)).unwrap();
    let models = dir.path().join("models");
    std::fs::create_dir_all(models.join("x500")).unwrap();
    std::fs::create_dir_all(models.join("x500_base")).unwrap();
    std::fs::copy(
        root().join("plant_node/tests/data/models/x500_base/model.sdf"),
        models.join("x500_base/model.sdf"),
    )
    .unwrap();
    let sdf = models.join("x500/model.sdf");
    std::fs::write(
        &sdf,
        text.replace("<maxRotVelocity>1000.0", "<maxRotVelocity>1250.0"),
    )
    .unwrap();
    let file = dir.path().join("x500_1250.yaml");
    import(sdf.to_str().unwrap(), &file);
    let s = run(&[
        "simulate",
        "--vehicle",
        file.to_str().unwrap(),
        "--failed",
        "1",
        "--stabilize",
        "--duration",
        "10",
        "--dtheta0",
        "0.01745",
    ])
    .unwrap();
    assert_eq!(s["fault_type"], "II", "{s}");
    assert!(
        s["psi_dot_equilibrium"].as_f64().unwrap() > 10.0,
        "a steady spin: {s}"
    );
    assert!(s["position_error"].as_f64().unwrap() < 0.05, "{s}");
    assert!(s["final"]["tilt"].as_f64().unwrap() < 0.01, "{s}");
}

#[test]
fn a_px4_airframe_imports_with_frd_converted_and_needs_mass_inertia_rpm() {
    let af = "plant_node/tests/data/px4/init.d/airframes/4001_test_x500";
    let e = run(&["vehicle", "import", af]).unwrap_err();
    assert!(e.contains("--mass"), "{e}");
    let v = run(&[
        "vehicle",
        "import",
        af,
        "--mass",
        "2.064",
        "--inertia",
        "0.0238,0.0239,0.0440",
        "--max-rpm",
        "9549.3",
    ])
    .unwrap();
    // CT from the sourced rc.mc_defaults: k_f = CT / rpm_max²
    assert!(
        (v["k_f"].as_f64().unwrap() - 8.5486 / (9549.3f64 * 9549.3)).abs() < 1e-18,
        "{v}"
    );
    // FRD (PY = +0.174 is right) becomes y = −0.174; KM > 0 (CCW) is P;
    // motor 1 front right like the SDF's: the same S_rot to rounding
    let sdf = run(&["vehicle", "import", X500]).unwrap();
    let (a, b) = (&v["s_rot"], &sdf["s_rot"]);
    for i in 0..2 {
        for j in 0..4 {
            let (x, y) = (a[i][j].as_f64().unwrap(), b[i][j].as_f64().unwrap());
            assert!(
                (x - y).abs() < 2e-3 * y.abs().max(1e-9),
                "row {i} motor {}: {x} vs {y}",
                j + 1
            );
        }
    }
    assert_eq!(v["spin_pattern"], "PPNN");
}

#[test]
fn the_coaxial_x8_and_the_y6_hold_every_single_failure() {
    for (file, n) in [("vehicles/x8_coax.yaml", 8), ("vehicles/y6.yaml", 6)] {
        for m in 1..=n {
            let s = run(&[
                "simulate",
                "--vehicle",
                file,
                "--failed",
                &m.to_string(),
                "--stabilize",
                "--duration",
                "10",
                "--dtheta0",
                "0.01745",
                "--step",
                "0.001",
            ])
            .unwrap();
            assert_ne!(s["fault_type"], "infeasible", "{file} {{{m}}}: {s}");
            assert!(
                s["final"]["tilt"].as_f64().unwrap() < 0.01,
                "{file} {{{m}}}: {s}"
            );
            assert!(
                s["position_error"].as_f64().unwrap() < 0.1,
                "{file} {{{m}}}: {s}"
            );
        }
    }
}

#[test]
fn vehicle_and_frame_flags_conflict_and_bad_files_name_the_key() {
    let e = run(&[
        "simulate",
        "--vehicle",
        "vehicles/y6.yaml",
        "--frame",
        "quad",
    ])
    .unwrap_err();
    assert!(e.contains("not both"), "{e}");
    let e = run(&[
        "simulate",
        "--vehicle",
        "vehicles/y6.yaml",
        "--spin-pattern",
        "PPPNNN",
    ])
    .unwrap_err();
    assert!(e.contains("spin pattern"), "{e}");
    let e = run(&["simulate", "--vehicle", "vehicles/y6.yaml", "--failed", "7"]).unwrap_err();
    assert!(e.contains("motor 7"), "{e}");
    let dir = tempfile::tempdir().unwrap();
    let bad = dir.path().join("bad.yaml");
    let text = std::fs::read_to_string(root().join("vehicles/y6.yaml")).unwrap();
    std::fs::write(&bad, text.replace("mass:", "weight:")).unwrap();
    let e = run(&["simulate", "--vehicle", bad.to_str().unwrap()]).unwrap_err();
    assert!(e.contains("weight"), "{e}");
    // the built-ins are vehicles too, and the old --frame-file is --vehicle
    let h = run(&["vehicle", "show", "hexa-ppnnpn"]).unwrap();
    assert_eq!(h["spin_pattern"], "PPNNPN");
    let shown = Command::new(env!("CARGO_BIN_EXE_plant_node"))
        .args(["vehicle", "show", "hexa"])
        .output()
        .unwrap();
    let hexa_file = dir.path().join("hexa.yaml");
    std::fs::write(&hexa_file, &shown.stdout).unwrap();
    let a = run(&[
        "simulate",
        "--frame-file",
        hexa_file.to_str().unwrap(),
        "--failed",
        "1",
        "--stabilize",
        "--duration",
        "2",
        "--dtheta0",
        "0.01",
    ])
    .unwrap();
    let b = run(&[
        "simulate",
        "--frame",
        "hexa",
        "--failed",
        "1",
        "--stabilize",
        "--duration",
        "2",
        "--dtheta0",
        "0.01",
    ])
    .unwrap();
    // the same vehicle written out flies as the built-in, by the general method
    let (ta, tb) = (
        a["final"]["tilt"].as_f64().unwrap(),
        b["final"]["tilt"].as_f64().unwrap(),
    );
    assert!(ta < 0.01 && tb < 0.01, "{ta} {tb}");
}
