//! What a flight controller measures instead of the exact state (beyond the
//! thesis, which feeds the exact state back): a 3-axis gyroscope and
//! accelerometer with white noise and a random-walk bias, and a state estimate
//! with the position/velocity/attitude noise of a typical estimator.
//!
//! The IMU is the Bosch Sensortec BMI088 used on many flight controllers
//! (data sheet BST-BMI088-DS001, rev. 1.3, 2018, Table 1 and 2, typical values):
//! gyroscope rate noise density 0.014 °/s/√Hz, bias stability 2 °/h;
//! accelerometer noise density 175 µg/√Hz. The data sheet gives no bias
//! instability for the accelerometer; 0.04 mg/√s of bias random walk is an
//! assumption of the same order as the gyro's (docs/detection.md).
//!
//! Discretization at a sample period h, as RotorS's and Gazebo's IMU models do
//! [RS16]: white noise of standard deviation `N/√h` per sample for a noise
//! density N; the bias a random walk with steps of `σ_b √h`. Seeded: the same
//! seed gives the same noise.
//!
//! The measured quantities, from the model's state and its right-hand side:
//! gyro `Ω = E(η) ẋ` (2.15); accelerometer the specific force
//! `f = Bᵀ (r̈ + g e3)` (3.45) in body axes.

use crate::dynamics::StateVector;
use crate::error::ModelError;
use crate::kinematics::{b_matrix, body_rate_matrix};
use crate::wind::Normal;
use nalgebra::Vector3;

const DEG: f64 = std::f64::consts::PI / 180.0;
/// Standard gravity in the data sheet's g (m/s²).
const G0: f64 = 9.80665;

/// Noise figures of an inertial measurement unit.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ImuSpec {
    /// Gyroscope rate noise density (rad/s/√Hz).
    pub gyro_noise_density: f64,
    /// Gyroscope bias random walk (rad/s per √s).
    pub gyro_bias_walk: f64,
    /// Accelerometer noise density (m/s²/√Hz).
    pub accel_noise_density: f64,
    /// Accelerometer bias random walk (m/s² per √s).
    pub accel_bias_walk: f64,
}

impl ImuSpec {
    /// The BMI088 (module docs). Its bias stability of 2 °/h is taken as the
    /// random walk's growth over one hour: 2 °/h / √3600 s per √s.
    pub fn bmi088() -> Self {
        ImuSpec {
            gyro_noise_density: 0.014 * DEG,
            gyro_bias_walk: 2.0 * DEG / 3600.0 / 60.0,
            accel_noise_density: 175e-6 * G0,
            accel_bias_walk: 0.04e-3 * G0,
        }
    }
}

/// Noise of a typical state estimator's outputs (standard deviations per sample).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EstimatorNoise {
    /// Position (m).
    pub position: f64,
    /// Velocity (m/s).
    pub velocity: f64,
    /// Euler angles (rad).
    pub attitude: f64,
}

impl Default for EstimatorNoise {
    /// Of the order PX4's EKF2 reports with GNSS and an IMU: 2 cm position,
    /// 1 cm/s velocity, 0.1° attitude (docs/detection.md).
    fn default() -> Self {
        EstimatorNoise {
            position: 0.02,
            velocity: 0.01,
            attitude: 0.1 * DEG,
        }
    }
}

/// One IMU sample in body axes.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct ImuSample {
    /// Angular velocity (rad/s).
    pub gyro: [f64; 3],
    /// Specific force (m/s²); at rest level it reads +g along body E3.
    pub accel: [f64; 3],
}

/// Exact IMU values of a state `s` with right-hand side `sdot` (module docs).
pub fn ideal_imu(s: &StateVector, sdot: &StateVector, g: f64) -> ImuSample {
    let omega = body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]);
    let b = b_matrix(&Vector3::new(s[0], s[1], s[2]));
    let f = b.transpose() * Vector3::new(sdot[9], sdot[10], sdot[11] + g);
    ImuSample {
        gyro: omega.into(),
        accel: f.into(),
    }
}

/// A seeded noisy IMU and estimator.
#[derive(Debug, Clone)]
pub struct Sensors {
    imu: ImuSpec,
    estimator: EstimatorNoise,
    h: f64,
    noise: Normal,
    gyro_bias: [f64; 3],
    accel_bias: [f64; 3],
}

impl Sensors {
    /// Sensors sampled every `h` seconds.
    pub fn new(
        imu: ImuSpec,
        estimator: EstimatorNoise,
        h: f64,
        seed: u64,
    ) -> Result<Self, ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "sample period".into(),
                reason: format!("must be a positive finite time, got {h}"),
            });
        }
        Ok(Sensors {
            imu,
            estimator,
            h,
            noise: Normal::new(seed),
            gyro_bias: [0.0; 3],
            accel_bias: [0.0; 3],
        })
    }

    /// The per-sample standard deviations (gyro rad/s, accel m/s²).
    pub fn white_sigma(&self) -> (f64, f64) {
        let k = 1.0 / self.h.sqrt();
        (
            self.imu.gyro_noise_density * k,
            self.imu.accel_noise_density * k,
        )
    }

    /// A noisy sample of the exact one; advances the biases by one period.
    pub fn imu(&mut self, exact: &ImuSample) -> ImuSample {
        let (sg, sa) = self.white_sigma();
        let rh = self.h.sqrt();
        let mut out = *exact;
        for k in 0..3 {
            self.gyro_bias[k] += self.imu.gyro_bias_walk * rh * self.noise.sample();
            self.accel_bias[k] += self.imu.accel_bias_walk * rh * self.noise.sample();
            out.gyro[k] += self.gyro_bias[k] + sg * self.noise.sample();
            out.accel[k] += self.accel_bias[k] + sa * self.noise.sample();
        }
        out
    }

    /// A noisy estimate of the state: angles, position and velocity with the
    /// estimator's noise; the Euler rates from the noisy gyro through `E⁻¹`
    /// where regular (they are what an estimator derives from the gyro).
    pub fn estimate(&mut self, s: &StateVector, gyro: &[f64; 3]) -> StateVector {
        let mut e = *s;
        for k in 0..3 {
            e[k] += self.estimator.attitude * self.noise.sample();
            e[6 + k] += self.estimator.position * self.noise.sample();
            e[9 + k] += self.estimator.velocity * self.noise.sample();
        }
        if let Some(inv) = body_rate_matrix(e[1], e[2]).try_inverse() {
            let rates = inv * Vector3::from(*gyro);
            if rates.iter().all(|v| v.is_finite()) {
                e[3] = rates[0];
                e[4] = rates[1];
                e[5] = rates[2];
            }
        }
        e
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_level_vehicle_at_rest_reads_plus_g_and_no_rate() {
        let s = StateVector::zeros();
        let mut sdot = StateVector::zeros();
        sdot[11] = -G0; // free fall: the accelerometer reads 0
        let free = ideal_imu(&s, &sdot, G0);
        assert!(free.accel.iter().all(|a| a.abs() < 1e-12));
        sdot[11] = 0.0; // held
        let held = ideal_imu(&s, &sdot, G0);
        assert!((held.accel[2] - G0).abs() < 1e-12 && held.gyro == [0.0; 3]);
    }

    #[test]
    fn noise_has_the_data_sheet_density_and_is_seeded() {
        let h = 1e-3;
        let mut a = Sensors::new(ImuSpec::bmi088(), EstimatorNoise::default(), h, 7).unwrap();
        let mut b = Sensors::new(ImuSpec::bmi088(), EstimatorNoise::default(), h, 7).unwrap();
        let exact = ImuSample::default();
        let n = 20_000;
        let mut sum2 = 0.0;
        for _ in 0..n {
            let x = a.imu(&exact);
            assert_eq!(x, b.imu(&exact));
            sum2 += x.gyro[0] * x.gyro[0];
        }
        let sigma = (sum2 / n as f64).sqrt();
        let want = 0.014 * DEG / h.sqrt();
        // the bias walk adds < 1 % over 20 s; the estimate's spread ~1 %
        assert!((sigma / want - 1.0).abs() < 0.05, "{sigma} vs {want}");
    }
}
