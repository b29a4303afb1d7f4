//! The stabilizer's parameters (`ros2 param` names), validated.

use multirotor_model::{
    Frame, FrameKind, GainDesign, LqrWeights, PolePair, Poles, Saturation, StabilizerConfig,
};
use multirotor_ros::{ParamError, ParamSpec, ParamValues, Parameters};

/// The stabilizer's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct StabilizerParams {
    /// Design, altitude hold, saturation handling, one-sided yaw.
    pub config: StabilizerConfig,
    /// false: feed-forward only (chapter 5).
    pub active: bool,
    pub u_min: f64,
    pub u_max: f64,
    /// Wall seconds between periodic status messages.
    pub status_period: f64,
}

/// The default `poles`: yaw −4, −2; pitch −20, −10; roll −20, −10
/// ([`Poles::default_poles`]).
pub fn default_poles() -> Vec<f64> {
    let p = Poles::default_poles();
    vec![p.yaw.0, p.yaw.1, p.pitch.0, p.pitch.1, p.roll.0, p.roll.1]
}

fn invalid(name: &str, e: impl std::fmt::Display) -> ParamError {
    ParamError::invalid(name, e.to_string())
}

impl Parameters for StabilizerParams {
    fn declare() -> Vec<ParamSpec> {
        let alt = multirotor_model::gain::DEFAULT_ALTITUDE_POLES;
        vec![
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
            ParamSpec::double("u_min", 0.0)
                .description("smallest motor input (rpm^2), as the plant's"),
            ParamSpec::double("u_max", multirotor_model::frame::DEFAULT_U_MAX)
                .description("largest motor input (rpm^2), as the plant's"),
            ParamSpec::double("status_period", 1.0)
                .description("wall seconds between periodic stabilizer/status messages"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let alt = v.f64_array("altitude_poles")?;
        let altitude = match alt.as_slice() {
            [a, b] => PolePair(*a, *b),
            _ => {
                return Err(ParamError::invalid(
                    "altitude_poles",
                    format!("needs 2 values, got {}", alt.len()),
                ))
            }
        };
        let poles =
            Poles::parse(&v.f64_array("poles")?, altitude).map_err(|e| invalid("poles", e))?;
        let design = match v.str("design")? {
            "poles" => GainDesign::Poles(poles),
            "lqr" => {
                let q = v.f64_array("lqr_q")?;
                let q: [f64; 8] = q.as_slice().try_into().map_err(|_| {
                    ParamError::invalid("lqr_q", format!("needs 8 values, got {}", q.len()))
                })?;
                let w = LqrWeights {
                    q,
                    r: v.f64("lqr_r")?,
                };
                w.validate().map_err(|e| invalid("lqr_q/lqr_r", e))?;
                GainDesign::Lqr(w)
            }
            other => {
                return Err(ParamError::invalid(
                    "design",
                    format!("unknown design `{other}` (expected poles or lqr)"),
                ))
            }
        };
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
        let (u_min, u_max) = (v.f64("u_min")?, v.f64("u_max")?);
        Frame::thesis(FrameKind::Quad)
            .with_limits(u_min, u_max)
            .map_err(|e| invalid("u_min/u_max", e))?;
        let status_period = v.f64("status_period")?;
        if !(status_period.is_finite() && status_period > 0.0) {
            return Err(ParamError::invalid(
                "status_period",
                format!("must be positive, got {status_period}"),
            ));
        }
        Ok(StabilizerParams {
            config: StabilizerConfig {
                design,
                altitude_hold: v.bool("altitude_hold")?,
                saturation,
                hold_one_sided_yaw: v.bool("hold_one_sided_yaw")?,
            },
            active: v.bool("active")?,
            u_min,
            u_max,
            status_period,
        })
    }
}
