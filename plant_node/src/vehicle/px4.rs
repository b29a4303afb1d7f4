//! A vehicle from a PX4 airframe file (its `param set-default` lines,
//! following `. ${R}…` sourcing where the sourced file exists) or a
//! QGroundControl `.params` export (docs/vehicle.md).
//!
//! PX4's control-allocation geometry: `CA_ROTOR_COUNT`,
//! `CA_ROTORn_PX/PY/PZ` (m, FRD: x forward, y right, z down → the thesis's
//! body frame (x, −y, −z)), `CA_ROTORn_AX/AY/AZ` (thrust axis, FRD, default
//! (0, 0, −1): up), `CA_ROTORn_KM` (moment ratio; KM > 0 is a CCW rotor → P;
//! k_m = |KM| · k_f), `CA_ROTORn_CT` (thrust at full normalized command, N;
//! default 6.5). Mass, inertia and the largest rotor speed are not PX4
//! parameters: they are required (`--mass`, `--inertia`, `--max-rpm`), and
//! k_f = CT / max_rpm², u_max = max_rpm².

use std::collections::BTreeMap;
use std::path::Path;

use multirotor_model::vehicle::{DragSpec, RotorSpec, VehicleSpec};
use multirotor_model::ModelError;

fn bad(key: impl Into<String>, reason: impl Into<String>) -> ModelError {
    ModelError::InvalidParameter {
        name: key.into(),
        reason: reason.into(),
    }
}

/// What PX4 does not say and the importer needs.
#[derive(Debug, Clone, Copy)]
pub struct Px4Extra {
    pub mass: Option<f64>,
    pub inertia: Option<[f64; 3]>,
    pub max_rpm: Option<f64>,
}

/// Does the text look like PX4 parameters (an airframe or a .params file)?
pub fn looks_like(text: &str) -> bool {
    text.contains("CA_ROTOR")
}

fn collect(path: &Path, out: &mut BTreeMap<String, f64>, depth: usize) -> Result<(), ModelError> {
    if depth > 8 {
        return Err(bad("airframe", "sourcing nests more than 8 deep"));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad("airframe", format!("{}: {e}", path.display())))?;
    for line in text.lines() {
        let line = line.trim();
        if line.starts_with('#') || line.is_empty() {
            continue;
        }
        // `. ${R}etc/init.d/rc.mc_defaults`: follow when the file is beside this one's tree
        if let Some(src) = line.strip_prefix(". ") {
            let rel = src
                .trim()
                .trim_start_matches("${R}")
                .trim_start_matches("etc/");
            if let Some(found) = path
                .ancestors()
                .skip(1)
                .map(|a| a.join(rel))
                .find(|p| p.is_file())
            {
                collect(&found, out, depth + 1)?;
            }
            continue;
        }
        let words: Vec<&str> = line.split_whitespace().collect();
        // `param set-default NAME VALUE`, `param set NAME VALUE`, or a .params row `1 1 NAME VALUE TYPE`
        let pair = match words.as_slice() {
            ["param", "set-default" | "set", name, value, ..] => Some((*name, *value)),
            [_, _, name, value, ..] if name.starts_with("CA_") => Some((*name, *value)),
            _ => None,
        };
        if let Some((name, value)) = pair {
            if name.starts_with("CA_ROTOR") {
                let v: f64 = value
                    .parse()
                    .ok()
                    .filter(|v: &f64| v.is_finite())
                    .ok_or_else(|| bad(name, format!("'{value}' is not a finite number")))?;
                out.insert(name.to_string(), v);
            }
        }
    }
    Ok(())
}

/// Read a PX4 airframe or .params file into a vehicle description.
pub fn import(path: &Path, extra: Px4Extra) -> Result<VehicleSpec, ModelError> {
    let mut p = BTreeMap::new();
    collect(path, &mut p, 0)?;
    let count = p
        .get("CA_ROTOR_COUNT")
        .copied()
        .ok_or_else(|| bad("CA_ROTOR_COUNT", "missing"))?;
    if !(count >= 2.0 && count <= multirotor_model::MAX_MOTORS as f64 && count.fract() == 0.0) {
        return Err(bad(
            "CA_ROTOR_COUNT",
            format!("must be 2..={}, got {count}", multirotor_model::MAX_MOTORS),
        ));
    }
    let mass = extra
        .mass
        .ok_or_else(|| bad("--mass", "PX4's parameters have no mass: give --mass KG"))?;
    let inertia = extra.inertia.ok_or_else(|| {
        bad(
            "--inertia",
            "PX4's parameters have no inertia: give --inertia IXX,IYY,IZZ (kg m²)",
        )
    })?;
    let max_rpm = extra.max_rpm.ok_or_else(|| {
        bad(
            "--max-rpm",
            "PX4's parameters have no rotor speed: give --max-rpm RPM (the speed at full command)",
        )
    })?;
    if !(max_rpm.is_finite() && max_rpm > 0.0) {
        return Err(bad("--max-rpm", format!("must be positive, got {max_rpm}")));
    }
    let mut rotors = Vec::new();
    for n in 0..count as usize {
        let get = |k: &str, default: Option<f64>| {
            let key = format!("CA_ROTOR{n}_{k}");
            p.get(&key)
                .copied()
                .or(default)
                .ok_or_else(|| bad(key, "missing"))
        };
        let (px, py, pz) = (get("PX", None)?, get("PY", None)?, get("PZ", Some(0.0))?);
        let (ax, ay, az) = (
            get("AX", Some(0.0))?,
            get("AY", Some(0.0))?,
            get("AZ", Some(-1.0))?,
        );
        let km = get("KM", Some(0.05))?;
        let ct = get("CT", Some(6.5))?;
        if ct <= 0.0 {
            return Err(bad(
                format!("CA_ROTOR{n}_CT"),
                format!("must be positive, got {ct}"),
            ));
        }
        let k_f = ct / (max_rpm * max_rpm);
        // FRD → the thesis's body frame (E1 forward, E2 left, E3 up)
        rotors.push(RotorSpec {
            position: [px, -py, -pz].map(|v| v + 0.0),
            axis: [ax, -ay, -az].map(|v| v + 0.0),
            p: km > 0.0,
            k_f,
            k_m: km.abs() * k_f,
            u_min: 0.0,
            u_max: max_rpm * max_rpm,
        });
    }
    let name = path
        .file_name()
        .map(|n| n.to_string_lossy().trim_end_matches(".params").to_string())
        .unwrap_or_else(|| "px4_vehicle".into());
    let spec = VehicleSpec {
        name,
        mass,
        inertia,
        g: multirotor_model::frame::G,
        rotors,
        motor_time_constant: None,
        drag: DragSpec::Scaled,
        comments: vec![format!(
            "imported from the PX4 parameters {} by plant_node vehicle import (docs/vehicle.md); mass, inertia and max rpm from the command line",
            path.display()
        )],
    };
    spec.frame()?;
    Ok(spec)
}
