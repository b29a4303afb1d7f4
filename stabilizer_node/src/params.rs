//! The stabilizer's parameters (`ros2 param` names), validated.

use multirotor_model::{
    GainDesign, PolePair, Poles, PositionParams, RejectionParams, RotorDrag, Saturation,
    StabilizerConfig,
};
use multirotor_ros::{
    node_params::{
        drag, drag_spec, model_error, motor_limit_specs, motor_limits, vehicle_frame, vehicle_spec,
    },
    ParamError, ParamSpec, ParamValues, Parameters,
};

/// The stabilizer's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilizerParams {
    /// Design, altitude hold, saturation handling, one-sided yaw.
    pub config: StabilizerConfig,
    /// false: feed-forward only (chapter 5).
    pub active: bool,
    pub u_min: f64,
    pub u_max: f64,
    /// The drag the linearization includes (the plant's `drag`): with it a
    /// type II operating point spins at ψ̇* and is linearized there.
    pub drag: Option<RotorDrag>,
    /// The described vehicle of the `vehicle` parameter (docs/vehicle.md),
    /// with the limits and drag applied; None: the thesis's frame the
    /// allocation names (a built-in name given as `vehicle` is that too).
    pub vehicle: Option<multirotor_model::Frame>,
    /// Land where it is when the operating point cannot be held (a tilt out
    /// of reach, no spin: the hexa adjacent pairs).
    pub land: bool,
    /// Upset recovery outside the linear law's region (docs/recovery.md).
    pub recovery: bool,
    /// Wall seconds between periodic status messages.
    pub status_period: f64,
    /// Hold the position too (docs/position.md); false: attitude and altitude only.
    pub position_hold: bool,
    /// The position loop's poles and limits.
    pub position: PositionParams,
    /// Compute a new command at most every this many seconds of the states'
    /// time, answering the states in between with the command held (0: every state).
    pub command_period: f64,
    /// Disturbance rejection (docs/disturbance.md): the disturbance observer
    /// and the tilt limit from the margin; None: without integral action.
    pub rejection: Option<RejectionParams>,
}

/// The default `poles`: yaw −4, −2; pitch −20, −10; roll −20, −10
/// ([`Poles::default_poles`]).
pub fn default_poles() -> Vec<f64> {
    Poles::default_poles().attitude_list()
}

impl Parameters for StabilizerParams {
    fn declare() -> Vec<ParamSpec> {
        let alt = multirotor_model::gain::DEFAULT_ALTITUDE_POLES;
        let [u_min, u_max] = motor_limit_specs();
        vec![
            drag_spec(),
            vehicle_spec(),
            ParamSpec::bool("land_when_cannot_hold", true).description(
                "land where it is (0.3 m/s, motors off on the ground) when a tilt direction is out of reach and nothing spins",
            ),
            ParamSpec::bool("recovery", true).description(
                "upset recovery: beyond 0.6 rad of tilt or 4 rad/s across the thrust axis a nonlinear reduced-attitude law flies until back within 0.15 rad and 1 rad/s (docs/recovery.md)",
            ),
            ParamSpec::bool("active", true)
                .description("false: command the feed-forward alone (chapter 5)"),
            ParamSpec::string("design", "poles").description("poles (pole placement) or lqr"),
            ParamSpec::double_array("poles", default_poles()).description(
                "closed-loop poles: 2 values (every attitude axis) or 6 (yaw, pitch, roll pairs)",
            ),
            ParamSpec::double_array("altitude_poles", vec![alt.0, alt.1])
                .description("closed-loop poles of the altitude channel (2 values)"),
            ParamSpec::double_array("lqr_q", vec![10.0, 100.0, 100.0, 1.0, 1.0, 1.0, 10.0, 1.0])
                .description(
                    "LQR state weights (psi theta phi psi_dot theta_dot phi_dot r3 r3_dot)",
                ),
            ParamSpec::double("lqr_r", 100.0).description("LQR input weight on du/u_max"),
            ParamSpec::bool("altitude_hold", true)
                .description("also feed back altitude and vertical speed"),
            ParamSpec::string("saturation", "prioritized")
                .description("prioritized (thrust, pitch, roll before yaw) or clamp"),
            ParamSpec::bool("hold_one_sided_yaw", true).description(
                "hold yaw instead of feeding it back when it can be accelerated one way only",
            ),
            u_min,
            u_max,
            ParamSpec::bool("position_hold", true).description(
                "hold the position (goal_pose, land); false: attitude and altitude only",
            ),
            ParamSpec::double_array(
                "position_poles",
                vec![PositionParams::default().poles.0, PositionParams::default().poles.1],
            )
            .description("closed-loop poles of each horizontal axis of the position loop (2 values)"),
            ParamSpec::double("max_goal_distance", PositionParams::default().max_goal_distance)
                .description("farthest goal_pose accepted (m, horizontal, from where the vehicle is)"),
            ParamSpec::double("command_period", 0.0).description(
                "compute a new command at most every this many seconds of simulated time, answering the states in between with the held command (0: every state; docs/disturbance.md)",
            ),
            ParamSpec::bool("integral", true).description(
                "disturbance rejection: a disturbance observer on translation and tilt (integral action) and the tilt limit from the operating point's margin; false: the loop without integral action (docs/disturbance.md)",
            ),
            ParamSpec::double_array(
                "rejection_bandwidth",
                vec![
                    RejectionParams::default().translation_bandwidth,
                    RejectionParams::default().tilt_bandwidth,
                ],
            )
            .description("bandwidths (rad/s) of the disturbance observer: translation, tilt (2 values in (0, 20])"),
            ParamSpec::double("status_period", 1.0)
                .description("wall seconds between periodic stabilizer/status messages"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        // the poles are validated also for LQR (a later switch to poles works)
        let lqr = match v.str("design")? {
            "poles" => None,
            "lqr" => Some((v.f64_array("lqr_q")?, v.f64("lqr_r")?)),
            other => {
                return Err(ParamError::invalid(
                    "design",
                    format!("unknown design `{other}` (expected poles or lqr)"),
                ))
            }
        };
        let design = GainDesign::parse(
            &v.f64_array("poles")?,
            &v.f64_array("altitude_poles")?,
            lqr.as_ref().map(|(q, r)| (q.as_slice(), *r)),
        )
        .map_err(|e| model_error("poles", e))?;
        let saturation = match v.str("saturation")? {
            "prioritized" => Saturation::Prioritized,
            "clamp" => Saturation::Clamp,
            other => {
                return Err(ParamError::invalid(
                    "saturation",
                    format!("unknown `{other}` (expected prioritized or clamp)"),
                ))
            }
        };
        let (u_min, u_max) = motor_limits(v)?;
        let status_period = v.f64("status_period")?;
        if !(status_period.is_finite() && status_period > 0.0) {
            return Err(ParamError::invalid(
                "status_period",
                format!("must be positive, got {status_period}"),
            ));
        }
        let poles = match v.f64_array("position_poles")?.as_slice() {
            [a, b] => PolePair(*a, *b),
            other => {
                return Err(ParamError::invalid(
                    "position_poles",
                    format!("needs 2 values, got {}", other.len()),
                ))
            }
        };
        let position = PositionParams {
            poles,
            max_goal_distance: v.f64("max_goal_distance")?,
            ..PositionParams::default()
        };
        position
            .validate()
            .map_err(|e| model_error("position_poles", e))?;
        let rejection = match v.f64_array("rejection_bandwidth")?.as_slice() {
            [a, b] => RejectionParams {
                translation_bandwidth: *a,
                tilt_bandwidth: *b,
                ..RejectionParams::default()
            },
            other => {
                return Err(ParamError::invalid(
                    "rejection_bandwidth",
                    format!("needs 2 values, got {}", other.len()),
                ))
            }
        };
        rejection
            .validate()
            .map_err(|e| model_error("rejection_bandwidth", e))?;
        let command_period = v.f64("command_period")?;
        if !(command_period.is_finite() && (0.0..=1.0).contains(&command_period)) {
            return Err(ParamError::invalid(
                "command_period",
                format!("must be in [0, 1] s, got {command_period}"),
            ));
        }
        Ok(StabilizerParams {
            command_period,
            rejection: v.bool("integral")?.then_some(rejection),
            config: StabilizerConfig {
                design,
                altitude_hold: v.bool("altitude_hold")?,
                saturation,
                hold_one_sided_yaw: v.bool("hold_one_sided_yaw")?,
            },
            active: v.bool("active")?,
            u_min,
            u_max,
            drag: drag(v)?,
            vehicle: vehicle_frame(v)?.filter(|f| f.is_described()),
            land: v.bool("land_when_cannot_hold")?,
            recovery: v.bool("recovery")?,
            status_period,
            position_hold: v.bool("position_hold")?,
            position,
        })
    }
}
