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
//! `f = Bᵀ (r̈ + g e3)` (3.45) in body axes. [`ideal_imu`] computes them from
//! the Euler state; a simulated flight should use [`plant_imu`], which takes
//! them from the plant in whichever chart it integrates ([`crate::chart`]):
//! within the margin of θ = ±π/2 the plant's Euler view has its rates clamped
//! (cos θ ≥ 0.1 in ψ̇, φ̇), so `E(η) ẋ` of the view is not the body rate there
//! (e.g. 49.7 rad/s read for a true 64.8 in a tumbling octo), which a
//! detector reads as an unexplained torque.

use crate::wind::Normal;
use multirotor_thesis::dynamics::StateVector;
use multirotor_thesis::error::ModelError;
use multirotor_thesis::kinematics::{b_matrix, body_rate_matrix};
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

/// Exact IMU values of a simulated plant in either attitude chart: the body
/// rates `Ω` the plant integrates and the specific force
/// `f = Bᵀ (r̈ + g e3) = (S_tra u + f_d + f_drag)/m` (3.45) of the quaternion
/// chart's right-hand side ([`crate::chart::body_rhs`], the same forces as
/// [`multirotor_thesis::dynamics::Dynamics::rhs`]) at the plant's quaternion, body rates
/// and motor inputs. Equal to [`ideal_imu`] of the Euler state wherever
/// `|cos θ| ≥` [`crate::chart::COS_ENTER`], to rounding (a test); exact
/// also within the margin of θ = ±π/2, where [`ideal_imu`] of the plant's
/// Euler view is not (module docs).
pub fn plant_imu(plant: &crate::integrate::Plant) -> ImuSample {
    let s = plant.state_vector();
    let q = plant.orientation();
    let omega = plant.body_rates();
    let mut b = crate::chart::BodyVector::zeros();
    for k in 0..4 {
        b[k] = q[k];
    }
    for k in 0..3 {
        b[4 + k] = omega[k];
    }
    for k in 0..6 {
        b[7 + k] = s[6 + k];
    }
    let d = plant.dynamics();
    let f = crate::chart::body_rhs(d, &b, plant.motor_u(), plant.wrench());
    let g = d.frame().params().g;
    let accel = crate::chart::rotation(&q).transpose() * Vector3::new(f[10], f[11], f[12] + g);
    ImuSample {
        gyro: omega,
        accel: accel.into(),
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
    use crate::integrate::Plant;
    use multirotor_thesis::dynamics::{Dynamics, State, Wrench};
    use multirotor_thesis::fault::FaultSet;
    use multirotor_thesis::frame::{Frame, FrameKind, MotorVector};

    fn octo_plant() -> Plant {
        let frame = Frame::physical(FrameKind::Octo);
        let faults = FaultSet::new(FrameKind::Octo, &[3]).unwrap();
        let mut u = MotorVector::zeros();
        for j in 0..8 {
            u[j] = 3.0e7 + 1.0e6 * j as f64;
        }
        let s = StateVector::from([
            0.3, 0.4, -0.2, 1.5, -2.0, 4.0, 0.0, 0.0, 3.0, 1.0, -0.5, 0.3,
        ]);
        let mut plant = Plant::new(
            Dynamics::new(frame, faults).unwrap(),
            State::from_vector(&s),
            u,
        )
        .unwrap();
        plant
            .set_wrench(Wrench {
                force: [0.2, 0.0, -0.1],
                torque: [0.0, 0.05, 0.0],
            })
            .unwrap();
        plant
    }

    #[test]
    fn plant_imu_is_ideal_imu_where_regular_and_the_body_rates_near_theta_pi_2() {
        let regular = octo_plant();
        let s = *regular.state_vector();
        let sdot = regular
            .dynamics()
            .rhs(&s, regular.motor_u(), regular.wrench());
        let a = plant_imu(&regular);
        let b = ideal_imu(&s, &sdot, regular.dynamics().frame().params().g);
        for k in 0..3 {
            assert!((a.gyro[k] - b.gyro[k]).abs() < 1e-9, "{a:?} {b:?}");
            assert!((a.accel[k] - b.accel[k]).abs() < 1e-9, "{a:?} {b:?}");
        }
        // within the margin the view's rates are clamped; the IMU is not:
        // pitched 88° (cos θ = 0.035), tumbling at 60 rad/s about body E2
        let d = regular.dynamics().clone();
        let h = (0.5 * 88f64.to_radians()).sin_cos();
        let near = Plant::from_body(
            d,
            [h.1, 0.0, h.0, 0.0],
            [5.0, 60.0, 5.0],
            [0.0, 0.0, 3.0],
            [1.0, -0.5, 0.3],
            *regular.motor_u(),
        )
        .unwrap();
        assert_eq!(
            near.attitude_chart(),
            crate::chart::AttitudeChart::Quaternion
        );
        let imu = plant_imu(&near);
        assert_eq!(imu.gyro, [5.0, 60.0, 5.0]);
        let v = *near.state_vector();
        let vdot = near.dynamics().rhs(&v, near.motor_u(), near.wrench());
        let view = ideal_imu(&v, &vdot, near.dynamics().frame().params().g);
        let off = (Vector3::from(view.gyro) - Vector3::from(imu.gyro)).norm();
        assert!(off > 0.1, "the view's gyro is off by only {off}");
    }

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
