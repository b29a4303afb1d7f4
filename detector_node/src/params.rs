//! The detector's parameters (`ros2 param` names), validated.

use multirotor_model::{detect::DetectorConfig, frame::PHYSICAL_MOTOR_TIME_CONSTANT, Frame};
use multirotor_ros::{
    node_params::{
        drag_spec, frame_spec, frame_with_limits_and_lag, model_error, motor_limit_specs,
        vehicle_spec,
    },
    ParamError, ParamSpec, ParamValues, Parameters,
};

/// The detector's parameters.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectorParams {
    /// The frame the model predicts with (limits, drag, motor lag: the plant's).
    pub frame: Frame,
    /// Thresholds and window.
    pub config: DetectorConfig,
    /// The plant's control period (s): one `imu` sample per period.
    pub sample_period: f64,
    /// Wall seconds between periodic `detector/status` messages.
    pub status_period: f64,
}

fn count(v: &ParamValues, name: &str) -> Result<usize, ParamError> {
    let n = v.i64(name)?;
    usize::try_from(n)
        .map_err(|_| ParamError::invalid(name, format!("must be a count ≥ 0, got {n}")))
}

fn positive(v: &ParamValues, name: &str) -> Result<f64, ParamError> {
    let x = v.f64(name)?;
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(ParamError::invalid(
            name,
            format!("must be positive, got {x}"),
        ))
    }
}

impl DetectorParams {
    /// Whether `other` is these parameters with another `status_period` only
    /// (or the same): the detection itself is unchanged.
    pub fn differs_only_in_status_period(&self, other: &DetectorParams) -> bool {
        let same = DetectorParams {
            status_period: other.status_period,
            ..self.clone()
        };
        same == *other
    }
}

impl Parameters for DetectorParams {
    fn declare() -> Vec<ParamSpec> {
        let d = DetectorConfig::default();
        let [u_min, u_max] = motor_limit_specs();
        vec![
            frame_spec(),
            vehicle_spec(),
            u_min.read_only(),
            u_max.read_only(),
            drag_spec(),
            ParamSpec::double("motor_time_constant", PHYSICAL_MOTOR_TIME_CONSTANT)
                .read_only()
                .description(
                    "the plant's motor lag (s), which the prediction runs on the commands",
                ),
            ParamSpec::double("sample_period", 1e-3)
                .read_only()
                .description("the plant's control period (s): one imu sample per period"),
            ParamSpec::integer("window", d.window as i64)
                .description("samples in the residual window (gyro difference over it)"),
            ParamSpec::double("threshold", d.threshold)
                .description("weighted residual norm above which a failure is suspected"),
            ParamSpec::integer("confirm", d.confirm as i64).description(
                "consecutive samples a candidate must stay the best before it is declared",
            ),
            ParamSpec::double("min_fraction", d.min_fraction)
                .description("smallest fitted fraction of a motor's effect that counts as lost"),
            ParamSpec::double("max_fraction", d.max_fraction)
                .description("largest plausible fitted fraction"),
            ParamSpec::double("max_unexplained", d.max_unexplained)
                .description("largest share of the residual a candidate may leave unexplained"),
            ParamSpec::double("status_period", 0.05)
                .description("wall seconds between periodic detector/status messages"),
        ]
    }

    fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
        let frame = frame_with_limits_and_lag(v)?;
        let config = DetectorConfig {
            window: count(v, "window")?,
            threshold: v.f64("threshold")?,
            confirm: count(v, "confirm")?,
            min_fraction: v.f64("min_fraction")?,
            max_fraction: v.f64("max_fraction")?,
            max_unexplained: v.f64("max_unexplained")?,
            ..DetectorConfig::default()
        };
        config.validate().map_err(|e| model_error("window", e))?;
        Ok(DetectorParams {
            frame,
            config,
            sample_period: positive(v, "sample_period")?,
            status_period: positive(v, "status_period")?,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::FrameKind;

    /// Another status period keeps the detection; another threshold does not.
    #[test]
    fn only_the_status_period_keeps_the_detector() {
        let p = DetectorParams {
            frame: Frame::physical(FrameKind::Hexa),
            config: DetectorConfig::default(),
            sample_period: 1e-3,
            status_period: 0.05,
        };
        let faster = DetectorParams {
            status_period: 0.001,
            ..p.clone()
        };
        assert!(p.differs_only_in_status_period(&p));
        assert!(p.differs_only_in_status_period(&faster));
        let mut stricter = faster.clone();
        stricter.config.threshold += 1.0;
        assert!(!p.differs_only_in_status_period(&stricter));
    }
}
