//! The allocator's parameters (`ros2 param` names), validated.

use multirotor_model::{Frame, FrameKind};
use multirotor_ros::{ParamError, ParamSpec, ParamValues, Parameters};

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
        vec![
            ParamSpec::string("frame", "hexa")
                .read_only()
                .description("quad, hexa or octo (Tables 5.1-5.3)"),
            ParamSpec::double("u_min", 0.0)
                .read_only()
                .description("smallest motor input (rpm^2)"),
            ParamSpec::double("u_max", multirotor_model::frame::DEFAULT_U_MAX)
                .read_only()
                .description("largest motor input (rpm^2)"),
            ParamSpec::double("rate", 2.0)
                .description("republish the allocation at this rate (Hz); 0 = only on change"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let kind: FrameKind = v.parse("frame")?;
        let frame = Frame::thesis(kind)
            .with_limits(v.f64("u_min")?, v.f64("u_max")?)
            .map_err(|e| ParamError::invalid("u_min/u_max", e.to_string()))?;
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
