//! What the plant publishes with `sensor_noise`: what a flight controller
//! measures instead of the truth (docs/detection.md). `state` carries a noisy
//! estimate ([`multirotor_model::sensors`]: a typical estimator's noise) and
//! the *commanded* motor speeds, `imu` the BMI088-like gyro and accelerometer,
//! and `state_truth` the exact state with the true speeds. Seeded. With a
//! `state_delay` the estimate on `state` is the one of that long ago (stamped
//! now), its commanded speeds those of now; `imu` and `state_truth` are
//! never delayed.

use multirotor_model::sensors::{plant_imu, EstimatorNoise, ImuSpec, Sensors};
use multirotor_model::{ModelError, State};
use multirotor_msgs::{geometry_msgs::Vector3, msg, sensor_msgs::Imu, std_msgs::Header};
use multirotor_ros::convert;

use crate::sim::{DelayLine, Sim};

/// The seeded sensors of one plant.
#[derive(Debug, Clone)]
pub struct Sensing {
    sensors: Sensors,
    /// Diagonal variances of the published covariances: attitude, gyro, accel.
    variances: (f64, f64, f64),
    /// The estimates of the last `state_delay` control periods.
    delayed: DelayLine,
}

fn diagonal(v: f64) -> [f64; 9] {
    let mut c = [0.0; 9];
    (c[0], c[4], c[8]) = (v, v, v);
    c
}

impl Sensing {
    /// Sensors sampled once per control period `h`; the estimate published
    /// `delay_periods` control periods late.
    pub fn new(h: f64, seed: u64, delay_periods: usize) -> Result<Self, ModelError> {
        let est = EstimatorNoise::default();
        let sensors = Sensors::new(ImuSpec::bmi088(), est, h, seed)?;
        let (g, a) = sensors.white_sigma();
        Ok(Sensing {
            sensors,
            variances: (est.attitude * est.attitude, g * g, a * a),
            delayed: DelayLine::new(delay_periods),
        })
    }

    /// The measured `state` (the estimate `state_delay` ago, stamped now)
    /// and the `imu` of the plant now (body frame id `frame_id`, e.g.
    /// `uav1/base_link`).
    pub fn measure(&mut self, sim: &Sim, frame_id: &str) -> (msg::MultirotorState, Imu) {
        let plant = sim.plant();
        let s = *plant.state_vector();
        // from the plant's own chart: exact also near θ = ±π/2
        let imu = self.sensors.imu(&plant_imu(plant));
        let estimate = self.sensors.estimate(&s, &imu.gyro);
        let t = sim.time();
        let commanded: Vec<f64> = (0..sim.frame().motors())
            .map(|j| sim.command()[j].max(0.0).sqrt())
            .collect();
        let mut state = convert::state_msg(t, &State::from_vector(&estimate), &commanded);
        // a contact switch in the legs is not an estimate
        state.on_ground = plant.on_ground();
        state.impact_speed = plant.last_touchdown().map_or(0.0, |td| td.impact_speed);
        self.delayed.push(state.clone());
        let mut state = self.delayed.output(state);
        // the commanded speeds are not an estimate: those held now, which
        // the detector pairs with this period's imu sample
        // (detector_node/src/detector.rs)
        state.rpm = commanded;
        let (va, vg, vf) = self.variances;
        let v = |x: [f64; 3]| Vector3::new(x[0], x[1], x[2]);
        let imu = Imu {
            header: Header::new(state.header.stamp.clone(), frame_id),
            orientation: state.orientation.clone(),
            orientation_covariance: diagonal(va),
            angular_velocity: v(imu.gyro),
            angular_velocity_covariance: diagonal(vg),
            linear_acceleration: v(imu.accel),
            linear_acceleration_covariance: diagonal(vf),
        };
        (state, imu)
    }
}
