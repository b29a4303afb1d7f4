//! The parameters several nodes declare, declared here once: `frame`, the
//! motor limits `u_min`, `u_max` (rpm²) and `drag` (the physical model's
//! rotor and body drag, docs/physics.md), and how a model error becomes a
//! parameter error.

use multirotor_model::{
    frame::{DEFAULT_U_MAX, PHYSICAL_MOTOR_TIME_CONSTANT},
    Frame, FrameKind, ModelError, RotorDrag,
};

use crate::params::{ParamError, ParamSpec, ParamValues};

/// `frame` (read-only): quad, hexa or octo.
pub fn frame_spec() -> ParamSpec {
    ParamSpec::string("frame", "hexa")
        .read_only()
        .description("quad, hexa or octo (Tables 5.1-5.3)")
}

/// `vehicle` (read-only, default empty): a vehicle file (docs/vehicle.md) or
/// a built-in name (`quad`, `hexa`, `octo`, `hexa-ppnnpn`); empty = the
/// thesis's frame `frame`. Give `frame` or `vehicle`, not both.
pub fn vehicle_spec() -> ParamSpec {
    ParamSpec::string("vehicle", "")
        .read_only()
        .description("a vehicle file (docs/vehicle.md) or a built-in name; empty = the frame parameter; the same vehicle on every node")
}

/// The vehicle the `vehicle` parameter names, with `u_min`, `u_max` and
/// `drag` applied: the file's limits stand unless the parameters are set
/// to other values than their defaults (then those, the same on every
/// node); `drag:=false` takes the drag off. None when `vehicle` is empty.
/// `frame` set too (to anything but its default) is refused.
pub fn vehicle_frame(v: &ParamValues) -> Result<Option<Frame>, ParamError> {
    let name = v.str("vehicle")?.trim().to_string();
    if name.is_empty() {
        return Ok(None);
    }
    if v.str("frame").map(|f| f != "hexa").unwrap_or(false) {
        return Err(ParamError::invalid(
            "vehicle",
            "give frame or vehicle, not both (a vehicle file has its own layout)",
        ));
    }
    let mut frame =
        multirotor_model::vehicle::load(&name).map_err(|e| model_error("vehicle", e))?;
    let (u_min, u_max) = (v.f64("u_min")?, v.f64("u_max")?);
    let p = *frame.params();
    let u_min = if u_min == 0.0 { p.u_min } else { u_min };
    let u_max = if u_max == DEFAULT_U_MAX {
        p.u_max
    } else {
        u_max
    };
    frame = frame
        .with_limits(u_min, u_max)
        .map_err(|e| model_error("u_min/u_max", e))?;
    if !v.bool("drag")? {
        frame = frame.with_drag(None).map_err(|e| model_error("drag", e))?;
    }
    Ok(Some(frame))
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
/// Or the vehicle of `vehicle` ([`vehicle_frame`]) when it is given.
pub fn frame_with_limits(v: &ParamValues) -> Result<Frame, ParamError> {
    if v.0.contains_key("vehicle") {
        if let Some(f) = vehicle_frame(v)? {
            return Ok(f);
        }
    }
    let kind: FrameKind = v.parse("frame")?;
    let (u_min, u_max) = motor_limits(v)?;
    Frame::thesis(kind)
        .with_limits(u_min, u_max)
        .map_err(|e| model_error("u_min/u_max", e))?
        .with_drag(drag(v)?)
        .map_err(|e| model_error("drag", e))
}

/// [`frame_with_limits`] with the motor lag of the `motor_time_constant`
/// parameter (a node that flies the motors: plant, detector): a vehicle
/// file's own lag stands unless the parameter is set to another value than
/// its default ([`PHYSICAL_MOTOR_TIME_CONSTANT`]).
pub fn frame_with_limits_and_lag(v: &ParamValues) -> Result<Frame, ParamError> {
    let frame = frame_with_limits(v)?;
    let tau = v.f64("motor_time_constant")?;
    if frame.is_described() && tau == PHYSICAL_MOTOR_TIME_CONSTANT {
        return Ok(frame);
    }
    frame
        .with_motor_time_constant(tau)
        .map_err(|e| model_error("motor_time_constant", e))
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
