//! `plant_node vehicle`: import a vehicle from a Gazebo SDF model or PX4
//! parameters, and show any vehicle as a vehicle file (docs/vehicle.md).

pub mod px4;
pub mod sdf;

use std::path::Path;

use multirotor_model::vehicle::VehicleSpec;
use multirotor_model::ModelError;

/// Import a file, its format told from its content: SDF (XML with
/// `<sdf`/`<model`) or PX4 parameters (`CA_ROTOR…`).
pub fn import(path: &Path, extra: px4::Px4Extra) -> Result<VehicleSpec, ModelError> {
    let text = std::fs::read_to_string(path).map_err(|e| ModelError::InvalidParameter {
        name: "vehicle import".into(),
        reason: format!("{}: {e}", path.display()),
    })?;
    let head = text.trim_start();
    if head.starts_with('<') && (text.contains("<sdf") || text.contains("<model")) {
        sdf::import(path)
    } else if px4::looks_like(&text) {
        px4::import(path, extra)
    } else {
        Err(ModelError::InvalidParameter {
            name: "vehicle import".into(),
            reason: format!(
                "{}: neither a Gazebo SDF model nor PX4 parameters (CA_ROTOR…)",
                path.display()
            ),
        })
    }
}
