//! The plant's parameters (`ros2 param` names), validated.

use multirotor_model::{
    frame::PHYSICAL_MOTOR_TIME_CONSTANT, wind::Turbulence, Frame, Ground, Mismatch, ModelError,
    State,
};
use multirotor_ros::{
    node_params::{
        drag_spec, frame_spec, frame_with_limits_and_lag, model_error, motor_limit_specs,
        vehicle_spec,
    },
    ParamError, ParamSpec, ParamValues, Parameters,
};

/// How simulated time advances.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Mode {
    /// Paced to the wall clock, zero-order hold on the last command.
    Realtime,
    /// One control period per `motor_command` received.
    Lockstep,
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "realtime" => Ok(Mode::Realtime),
            "lockstep" => Ok(Mode::Lockstep),
            other => Err(format!(
                "unknown mode `{other}` (expected realtime or lockstep)"
            )),
        }
    }
}

/// The plant's parameters.
#[derive(Debug, Clone)]
pub struct PlantParams {
    /// The frame with its limits and motor lag.
    pub frame: Frame,
    pub mode: Mode,
    /// RK4 step (s); the control period is split into whole steps.
    pub step: f64,
    /// Control period (s): one `state` per period.
    pub control_period: f64,
    /// Initial state (at rest).
    pub initial: State,
    /// Seconds of simulated time each disturbance acts (0 = until the next).
    pub disturbance_duration: f64,
    /// The published `state` is this late (s, whole control periods): its
    /// content is the state that long ago, its stamp now (an estimator's lag).
    pub state_delay: f64,
    /// Simulated seconds between `tf`/`pose`/`markers`.
    pub viz_period: f64,
    /// Simulated seconds between `/clock` messages (0 = with every `state`).
    pub clock_period: f64,
    /// Wall seconds before a lockstep state is published again.
    pub lockstep_timeout: f64,
    /// Simulated seconds without a good command before the realtime plant
    /// falls back to the allocation's feed-forward.
    pub command_timeout: f64,
    /// Realtime: hold the initial state (simulated time at 0) until the first
    /// good `motor_command`, instead of flying the feed-forward open loop
    /// until a controller is there (docs/interfaces.md, "Start").
    pub wait_for_command: bool,
    /// The ground at z = 0; None = free space, as in the thesis.
    pub ground: Option<Ground>,
    /// A failed motor spins down with this time constant (s, hover speed to
    /// half of it; docs/partial_faults.md); 0 = it stops at once, as in the thesis.
    pub failed_motor_time_constant: f64,
    /// Constant wind (m/s, world), acting through the drag.
    pub wind: [f64; 3],
    /// Seed of Dryden turbulence about the wind; None = steady.
    pub turbulence_seed: Option<u64>,
    /// Its intensity (W20 = 15, 30, 45 kt); None = W20 the wind's speed.
    pub turbulence: Option<Turbulence>,
    /// Measured outputs (docs/detection.md): `state` carries a noisy estimate
    /// and the commanded speeds, `imu` the noisy IMU, `state_truth` the exact
    /// state; the seed of their noise. None = the exact state on `state`.
    pub sensor_noise: Option<u64>,
    /// Publish `esc_telemetry` (each motor's measured speed) every control
    /// period (docs/detection.md, "ESC telemetry").
    pub esc_telemetry: bool,
    /// How the plant's truth differs from the frame the other nodes assume
    /// (docs/disturbance.md); the default is none.
    pub mismatch: Mismatch,
}

/// Default `command_timeout` (s of simulated time): 100 control periods, long
/// enough not to trip on a late command, short enough that the vehicle has
/// not gone far on a stale one.
pub const DEFAULT_COMMAND_TIMEOUT: f64 = 0.1;

/// Default `clock_period` (s of simulated time): `/clock` at 100 Hz of
/// simulated time. Every reader of `/clock` costs a DDS delivery per message
/// (six in the three-node loop with a recorder before our ros2-client patch
/// opened the spinner's only for `use_sim_time` nodes), which at every 1 ms
/// control period was a large share of the loop's transport
/// (docs/transport.md). A `use_sim_time`
/// node's clock then advances in 10 ms steps; `0` publishes it with every
/// `state` again.
pub const DEFAULT_CLOCK_PERIOD: f64 = 0.01;

fn non_negative(v: &ParamValues, name: &str) -> Result<f64, ParamError> {
    let x = v.f64(name)?;
    if x.is_finite() && x >= 0.0 {
        Ok(x)
    } else {
        Err(ParamError::invalid(name, format!("must be ≥ 0, got {x}")))
    }
}

fn positive(v: &ParamValues, name: &str) -> Result<f64, ParamError> {
    let x = v.f64(name)?;
    if !(x.is_finite() && x > 0.0) {
        return Err(ParamError::invalid(
            name,
            format!("must be a positive number, got {x}"),
        ));
    }
    Ok(x)
}

fn triple(v: &ParamValues, name: &str) -> Result<[f64; 3], ParamError> {
    let a = v.f64_array(name)?;
    match a.as_slice() {
        [x, y, z] if a.iter().all(|c| c.is_finite()) => Ok([*x, *y, *z]),
        _ => Err(ParamError::invalid(
            name,
            format!("needs three finite numbers, got {a:?}"),
        )),
    }
}

fn model_err(name: &str, e: ModelError) -> ParamError {
    model_error(name, e)
}

impl Parameters for PlantParams {
    fn declare() -> Vec<ParamSpec> {
        let [u_min, u_max] = motor_limit_specs();
        vec![
            frame_spec(),
            vehicle_spec(),
            ParamSpec::string("mode", "realtime")
                .read_only()
                .description("realtime (paced to the wall clock) or lockstep (one control period per motor_command)"),
            ParamSpec::double("step", 2.5e-4)
                .read_only()
                .description("RK4 step (s)"),
            ParamSpec::double("control_period", 1e-3)
                .read_only()
                .description("control period (s): state is published once per period"),
            ParamSpec::double_array("initial_position", vec![0.0, 0.0, 3.0])
                .read_only()
                .description("r(0) (m), inertial frame, e3 up"),
            ParamSpec::double_array("initial_attitude", vec![0.0, 0.0, 0.0])
                .read_only()
                .description("(psi, theta, phi)(0) (rad)"),
            u_min.read_only(),
            u_max.read_only(),
            ParamSpec::double("motor_time_constant", PHYSICAL_MOTOR_TIME_CONSTANT)
                .read_only()
                .description("first-order motor lag (s), default 0.03 (docs/physics.md); 0 = instantaneous, as in the thesis"),
            drag_spec(),
            ParamSpec::double("failed_motor_time_constant", 0.0)
                .read_only()
                .description("a failed motor spins down, slowed by its drag, reaching half its hover speed after this time (s); 0.15 is the thesis's rotors (docs/partial_faults.md); 0 = it stops at once, as in the thesis"),
            ParamSpec::bool("ground", true)
                .read_only()
                .description("the ground at z = 0 (unilateral contact with friction, touchdown reported); false = free space, as in the thesis"),
            ParamSpec::double_array("wind", vec![0.0, 0.0, 0.0])
                .read_only()
                .description("constant wind (m/s, world x, y, z); acts through the drag"),
            ParamSpec::integer("turbulence_seed", -1)
                .read_only()
                .description("seed of Dryden turbulence about the wind; -1 = steady wind"),
            ParamSpec::string("turbulence", "")
                .read_only()
                .description("Dryden intensity of MIL-HDBK-1797's low-altitude model: light, moderate or severe (W20 = 15, 30, 45 kt); empty = W20 the wind's speed; seed turbulence_seed, 0 if that is -1"),
            ParamSpec::bool("sensor_noise", false)
                .read_only()
                .description("publish what a flight controller measures: a noisy estimate and the commanded speeds on state, a BMI088-like imu, the exact state on state_truth (docs/detection.md)"),
            ParamSpec::bool("esc_telemetry", false)
                .read_only()
                .description("publish esc_telemetry: each motor's speed (rpm) as its ESC measures it, every control period; a failed motor reads 0 (docs/detection.md)"),
            ParamSpec::integer("sensor_seed", 0)
                .read_only()
                .description("seed of the sensor noise (≥ 0): the same seed gives the same noise"),
            ParamSpec::double("state_delay", 0.0)
                .read_only()
                .description("the published state is this late (s, whole control periods, ≤ 1 s): the state (with sensor_noise the estimate) that long ago, stamped now; imu and state_truth are not delayed (docs/disturbance.md)"),
            ParamSpec::double("mass_scale", 1.0)
                .read_only()
                .description("model error: the plant's mass is this times the frame's the other nodes assume (docs/disturbance.md)"),
            ParamSpec::double_array("inertia_scale", vec![1.0; 3])
                .read_only()
                .description("model error: the plant's I11, I22, I33 are these times the frame's"),
            ParamSpec::double_array("thrust_scale", vec![])
                .read_only()
                .description("model error: each motor's thrust and moment are this times the model's (one per motor; empty = all 1)"),
            ParamSpec::double("moment_scale", 1.0)
                .read_only()
                .description("model error: every motor's k_M is this times the frame's"),
            ParamSpec::double_array("cog_offset", vec![0.0; 3])
                .read_only()
                .description("model error: the centre of mass from the geometric centre (m, body frame)"),
            ParamSpec::double("drag_scale", 1.0)
                .read_only()
                .description("model error: every drag coefficient is this times the frame's"),
            ParamSpec::double("disturbance_duration", 0.0)
                .description("simulated seconds each disturbance message acts (0 = until the next message)"),
            ParamSpec::double("viz_period", 0.02)
                .description("simulated seconds between tf, pose and markers"),
            ParamSpec::double("clock_period", DEFAULT_CLOCK_PERIOD)
                .description("simulated seconds between /clock messages (0 = with every state)"),
            ParamSpec::double("lockstep_timeout", 1.0)
                .description("wall seconds without a command before lockstep republishes the state"),
            ParamSpec::double("command_timeout", DEFAULT_COMMAND_TIMEOUT)
                .description("realtime: simulated seconds without a good motor_command before the plant flies the allocation's feed-forward"),
            ParamSpec::bool("wait_for_command", true)
                .read_only()
                .description("realtime: hold the initial state, simulated time at 0, until the first motor_command (state.waiting_for_command); false = fly the allocation's feed-forward from the start"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let mode: Mode = v.parse("mode")?;
        let step = positive(v, "step")?;
        let control_period = positive(v, "control_period")?;
        if control_period < step {
            return Err(ParamError::invalid(
                "control_period",
                format!("must be at least one step ({step} s), got {control_period}"),
            ));
        }
        if control_period / step > 1.0e5 {
            return Err(ParamError::invalid(
                "step",
                format!(
                    "more than 100000 RK4 steps per control period ({control_period} s / {step} s)"
                ),
            ));
        }
        let frame = frame_with_limits_and_lag(v)?;
        let ground = v.bool("ground")?.then(Ground::default);
        let wind = triple(v, "wind")?;
        let seed = v.i64("turbulence_seed")?;
        let turbulence_seed = match seed {
            -1 => None,
            s if s >= 0 => Some(s as u64),
            s => {
                return Err(ParamError::invalid(
                    "turbulence_seed",
                    format!("must be ≥ 0 or -1 (steady wind), got {s}"),
                ))
            }
        };
        let initial = State::at_rest(
            triple(v, "initial_attitude")?,
            triple(v, "initial_position")?,
        );
        // any finite angles: the plant takes θ at or beyond ±π/2 in its
        // quaternion chart (docs/model.md)
        if let Some(x) = initial.x.iter().find(|a| !a.is_finite()) {
            return Err(ParamError::invalid(
                "initial_attitude",
                format!("angles must be finite, got {x}"),
            ));
        }
        if ground.is_some() && initial.r[2] < 0.0 {
            return Err(ParamError::invalid(
                "initial_position",
                format!(
                    "z = {} m is below the ground (z = 0); give z ≥ 0 or ground:=false",
                    initial.r[2]
                ),
            ));
        }
        let disturbance_duration = v.f64("disturbance_duration")?;
        if !(disturbance_duration.is_finite() && disturbance_duration >= 0.0) {
            return Err(ParamError::invalid(
                "disturbance_duration",
                format!("must be ≥ 0, got {disturbance_duration}"),
            ));
        }
        let sensor_seed = v.i64("sensor_seed")?;
        let sensor_seed = u64::try_from(sensor_seed).map_err(|_| {
            ParamError::invalid("sensor_seed", format!("must be ≥ 0, got {sensor_seed}"))
        })?;
        let sensor_noise = v.bool("sensor_noise")?.then_some(sensor_seed);
        let turbulence = match v.str("turbulence")? {
            "" => None,
            t => Some(
                t.parse::<Turbulence>()
                    .map_err(|e| model_err("turbulence", e))?,
            ),
        };
        let state_delay = non_negative(v, "state_delay")?;
        if state_delay > 1.0 {
            return Err(ParamError::invalid(
                "state_delay",
                format!("must be at most 1 s, got {state_delay}"),
            ));
        }
        let mismatch = Mismatch {
            mass_scale: v.f64("mass_scale")?,
            inertia_scale: triple(v, "inertia_scale")?,
            thrust_scale: v.f64_array("thrust_scale")?,
            moment_scale: v.f64("moment_scale")?,
            cog_offset: triple(v, "cog_offset")?,
            drag_scale: v.f64("drag_scale")?,
        };
        mismatch
            .validate(&frame)
            .map_err(|e| model_err("mass_scale", e))?;
        Ok(PlantParams {
            turbulence,
            state_delay,
            mismatch,
            sensor_noise,
            esc_telemetry: v.bool("esc_telemetry")?,
            frame,
            mode,
            step,
            control_period,
            initial,
            disturbance_duration,
            viz_period: positive(v, "viz_period")?,
            clock_period: non_negative(v, "clock_period")?,
            lockstep_timeout: positive(v, "lockstep_timeout")?,
            command_timeout: positive(v, "command_timeout")?,
            wait_for_command: v.bool("wait_for_command")?,
            ground,
            failed_motor_time_constant: non_negative(v, "failed_motor_time_constant")?,
            wind,
            turbulence_seed,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bad_parameters_are_refused() {
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "command_timeout".into(),
            multirotor_ros::ParameterValue::Double(0.0),
        );
        assert!(PlantParams::from_values(&v).is_err());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "mode".into(),
            multirotor_ros::ParameterValue::String("fast".into()),
        );
        assert!(PlantParams::from_values(&v).is_err());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "initial_attitude".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![0.0, f64::NAN, 0.0]),
        );
        assert!(PlantParams::from_values(&v).is_err());
        // θ = π/2 is an attitude like any other (the quaternion chart)
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "initial_attitude".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![
                0.0,
                std::f64::consts::FRAC_PI_2,
                0.0,
            ]),
        );
        assert!(PlantParams::from_values(&v).is_ok());
        // below the ground: refused with the ground, taken without
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "initial_position".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![0.0, 0.0, -1.0]),
        );
        let e = PlantParams::from_values(&v).unwrap_err().to_string();
        assert!(
            e.contains("initial_position") && e.contains("below the ground"),
            "{e}"
        );
        v.0.insert(
            "ground".into(),
            multirotor_ros::ParameterValue::Boolean(false),
        );
        assert!(PlantParams::from_values(&v).is_ok());
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "initial_position".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![0.0, 0.0, 1000.0]),
        );
        assert_eq!(
            PlantParams::from_values(&v).unwrap().initial.r,
            [0.0, 0.0, 1000.0]
        );
        let mut v = ParamValues::defaults::<PlantParams>();
        v.0.insert(
            "control_period".into(),
            multirotor_ros::ParameterValue::Double(1e-5),
        );
        assert!(PlantParams::from_values(&v).is_err());
    }
}
