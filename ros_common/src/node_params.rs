//! The parameters several nodes declare, declared here once: `frame`, the
//! motor limits `u_min`, `u_max` (rpm²) and `drag` (the physical model's
//! rotor and body drag, docs/physics.md), and how a model error becomes a
//! parameter error.

use multirotor_model::{frame::DEFAULT_U_MAX, Frame, FrameKind, ModelError, RotorDrag};

use crate::params::{ParamError, ParamSpec, ParamValues};

/// `frame` (read-only): quad, hexa or octo.
pub fn frame_spec() -> ParamSpec {
    ParamSpec::string("frame", "hexa")
        .read_only()
        .description("quad, hexa or octo (Tables 5.1-5.3)")
}

/// `u_min` and `u_max` (rpm²), the limits every motor input stays within.
/// They must be the same on every node (the plant flies them, the allocator
/// and the stabilizer respect them).
pub fn motor_limit_specs() -> [ParamSpec; 2] {
    [
        ParamSpec::double("u_min", 0.0)
            .description("smallest motor input (rpm^2); the same on every node"),
        ParamSpec::double("u_max", DEFAULT_U_MAX)
            .description("largest motor input (rpm^2); the same on every node"),
    ]
}

/// `drag` (read-only, default true): rotor and body drag (docs/physics.md);
/// false = the thesis's drag-free model. The same on every node (the plant
/// flies it, the allocator's ψ̇* and the stabilizer's spinning operating point
/// depend on it).
pub fn drag_spec() -> ParamSpec {
    ParamSpec::bool("drag", true)
        .read_only()
        .description("rotor and body drag (docs/physics.md); false = the thesis's drag-free model; the same on every node")
}

/// The drag model the `drag` parameter selects.
pub fn drag(v: &ParamValues) -> Result<Option<RotorDrag>, ParamError> {
    Ok(v.bool("drag")?.then(RotorDrag::thesis_scaled))
}

/// `u_min`, `u_max`, validated (finite, `u_min < u_max`).
pub fn motor_limits(v: &ParamValues) -> Result<(f64, f64), ParamError> {
    let (u_min, u_max) = (v.f64("u_min")?, v.f64("u_max")?);
    Frame::thesis(FrameKind::Quad)
        .with_limits(u_min, u_max)
        .map_err(|e| model_error("u_min/u_max", e))?;
    Ok((u_min, u_max))
}

/// The thesis's frame `frame` with the limits `u_min`, `u_max` and the drag
/// `drag` selects.
pub fn frame_with_limits(v: &ParamValues) -> Result<Frame, ParamError> {
    let kind: FrameKind = v.parse("frame")?;
    let (u_min, u_max) = motor_limits(v)?;
    Frame::thesis(kind)
        .with_limits(u_min, u_max)
        .map_err(|e| model_error("u_min/u_max", e))?
        .with_drag(drag(v)?)
        .map_err(|e| model_error("drag", e))
}

/// A model error as a parameter error: an invalid parameter keeps the name
/// the model gives it, anything else is said of `name`.
pub fn model_error(name: &str, e: ModelError) -> ParamError {
    match e {
        ModelError::InvalidParameter { name, reason } => ParamError::Invalid { name, reason },
        other => ParamError::invalid(name, other.to_string()),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParameterValue, Parameters};

    #[derive(Clone)]
    struct Limits;
    impl Parameters for Limits {
        fn declare() -> Vec<ParamSpec> {
            let mut v = vec![frame_spec(), drag_spec()];
            v.extend(motor_limit_specs());
            v
        }
        fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
            frame_with_limits(v).map(|_| Limits)
        }
    }

    #[test]
    fn limits_are_validated() {
        let mut v = ParamValues::defaults::<Limits>();
        let f = frame_with_limits(&v).unwrap();
        assert_eq!((f.params().u_min, f.params().u_max), (0.0, DEFAULT_U_MAX));
        v.0.insert("u_min".into(), ParameterValue::Double(2e8));
        assert!(matches!(
            motor_limits(&v),
            Err(ParamError::Invalid { ref name, .. }) if name == "u_min/u_max"
        ));
        v.0.insert("u_min".into(), ParameterValue::Double(0.0));
        v.0.insert("frame".into(), ParameterValue::String("tri".into()));
        assert!(frame_with_limits(&v).is_err());
    }
}
