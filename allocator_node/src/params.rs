//! The allocator's parameters (`ros2 param` names), validated.

use multirotor_model::Frame;
use multirotor_ros::{
    node_params::{drag_spec, frame_spec, frame_with_limits, motor_limit_specs, vehicle_spec},
    ParamError, ParamSpec, ParamValues, Parameters,
};

/// The allocator's parameters.
#[derive(Debug, Clone)]
pub struct AllocatorParams {
    /// The frame, with the motor limits the allocation respects.
    pub frame: Frame,
    /// Republish rate (Hz); 0 = only on change.
    pub rate: f64,
}

impl Parameters for AllocatorParams {
    fn declare() -> Vec<ParamSpec> {
        let [u_min, u_max] = motor_limit_specs();
        vec![
            frame_spec(),
            vehicle_spec(),
            drag_spec(),
            u_min.read_only(),
            u_max.read_only(),
            ParamSpec::double("rate", 2.0)
                .description("republish the allocation at this rate (Hz); 0 = only on change"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let frame = frame_with_limits(v)?;
        let rate = v.f64("rate")?;
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(ParamError::invalid(
                "rate",
                format!("must be ≥ 0 Hz, got {rate}"),
            ));
        }
        Ok(AllocatorParams { frame, rate })
    }
}
