//! The attitude through a tumble: the thesis's Euler-angle chart where it is
//! regular, a unit quaternion with body rates within a margin of θ = ±π/2.
//!
//! The thesis's state `(ψ, θ, φ, ψ̇, θ̇, φ̇)` is singular at θ = ±π/2, where
//! `det(B Î Bᵀ ω_ẋ) = −I11 I22 I33 cos θ` (3.24)–(3.25) vanishes and ψ̇, φ̇ grow
//! as 1/cos θ. The plant integrates Theorem 1 in that chart wherever
//! `|cos θ| ≥` [`COS_ENTER`]; below it, it continues with the attitude as a
//! unit quaternion `q` (body → inertial, Hamilton, `q̇ = ½ q ⊗ (0, Ω)`) and
//! the body rates `Ω = (p, q, r)` under Euler's equations
//! `Î Ω̇ = τ − Ω × ÎΩ` with the same body torque `τ = S_rot u + τ_d + τ_drag`
//! and force `S_tra u + f_d + f_drag` as [`Dynamics::rhs`]: the same
//! dynamics, written in a chart without the singularity. It comes back to
//! the Euler chart once `|cos θ| >` [`COS_EXIT`] (hysteresis, so that it does
//! not switch back and forth on the margin). A step that would turn ψ, φ by
//! more than [`MAX_EULER_TURN`] (`|Ω| h / cos θ`, fast tumbles nearing the
//! margin) is taken in the quaternion chart as well, where RK4 would no
//! longer resolve the Euler chart's own motion.
//!
//! While in the quaternion chart the Euler view of the state (what `state`
//! publishes) is: θ = −asin(B₃₁) ∈ [−π/2, π/2], φ and ψ from B with the branch
//! nearest the previous values (ψ and φ are not wrapped, docs/model.md);
//! at |cos θ| below 1e-9 (gimbal lock) φ is held and ψ takes the whole angle.
//! The Euler rates follow from the body rates, `ẋ = E(η)⁻¹ Ω`, with cos θ
//! **clamped to at least [`COS_ENTER`]** in ψ̇ and φ̇: exact wherever
//! `cos θ ≥ 0.1`, finite (at most about 10 |Ω|) everywhere. The quaternion
//! and the body rates themselves are always exact
//! ([`crate::integrate::Plant::orientation`], [`crate::integrate::Plant::body_rates`]).

use nalgebra::{Matrix3, SVector, Vector3};
use serde::{Deserialize, Serialize};

use multirotor_thesis::aero::AeroWrench;
use multirotor_thesis::dynamics::{Dynamics, MotorOutput, StateVector, Wrench};
use multirotor_thesis::frame::MotorVector;
use multirotor_thesis::kinematics::{b_matrix, body_rate_matrix};

/// The rotation of a quaternion is kinematics; the chart uses it throughout.
pub use multirotor_thesis::kinematics::rotation;

/// Below this |cos θ| the plant leaves the Euler chart for the quaternion
/// (θ within 5.7° of ±π/2, where 1/cos θ in ψ̇, φ̇ exceeds 10).
pub const COS_ENTER: f64 = 0.1;
/// Above this |cos θ| the plant returns to the Euler chart (θ more than 11.5°
/// from ±π/2).
pub const COS_EXIT: f64 = 0.2;

/// Largest turn `|Ω| h / cos θ` (rad) of one step the plant takes in the
/// Euler chart; a faster step is taken in the quaternion chart, and the plant
/// returns to the Euler chart only below half of it (hysteresis).
///
/// In the Euler chart ψ̇ and φ̇ grow as |Ω|/cos θ (3.24)–(3.25), so one RK4
/// step of h turns ψ and φ by about |Ω| h / cos θ; where that approaches 1
/// the step does not resolve the chart's own motion. In a tumbling octo
/// (|Ω| ≈ 66 rad/s, h = 1 ms) a step from cos θ = 0.105 (a turn of 0.63)
/// was off by 1.2 rad/s in Ω against 100 substeps, and by 0.03–0.3 rad/s at
/// turns of 0.36–0.59 (the error grows about as the turn's fifth power);
/// at 0.2 it is below 0.002 rad/s, under the gyro's per-sample noise. At
/// hover rates the bound is far away (|Ω| < 200 rad/s at h = 1 ms, level).
pub const MAX_EULER_TURN: f64 = 0.2;

/// Whether a step of `h` at body rates of norm `omega` and `cos_theta` stays
/// within [`MAX_EULER_TURN`] times `fraction`.
pub fn euler_turn_within(cos_theta: f64, omega: f64, h: f64, fraction: f64) -> bool {
    omega * h <= MAX_EULER_TURN * fraction * cos_theta
}

/// Which chart the plant integrates the attitude in (`MultirotorState.attitude_chart`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AttitudeChart {
    /// The thesis's Euler angles and their rates (Theorem 1).
    #[default]
    Euler,
    /// A unit quaternion and the body rates, within the margin of θ = ±π/2.
    Quaternion,
}

/// The 13 states of the quaternion chart: `q = (w, x, y, z)`, `Ω = (p, q, r)`,
/// `r`, `ṙ` (inertial, e3 up).
pub type BodyVector = SVector<f64, 13>;

/// The Euler state `(x, ẋ, r, ṙ)` in the quaternion chart's 13 states
/// (q from B(x) (2.6), Ω = E(η) ẋ (2.15)). Valid for any angles.
pub fn euler_to_body(s: &StateVector) -> BodyVector {
    let x = [s[0], s[1], s[2]];
    let q = multirotor_thesis::kinematics::attitude_quaternion(&x);
    let omega = body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]);
    let mut b = BodyVector::zeros();
    b.fixed_rows_mut::<4>(0).copy_from_slice(&q);
    b.fixed_rows_mut::<3>(4).copy_from(&omega);
    for k in 0..6 {
        b[7 + k] = s[6 + k];
    }
    b
}

/// The angle `a + 2πk` nearest `near`.
fn nearest_branch(a: f64, near: f64) -> f64 {
    a + std::f64::consts::TAU * ((near - a) / std::f64::consts::TAU).round()
}

/// The Euler view of the quaternion chart's state (module docs): angles from
/// B with ψ, φ on the branch nearest `near = (ψ, φ)`, rates `E⁻¹ Ω` with
/// cos θ clamped to ≥ [`COS_ENTER`] in ψ̇ and φ̇.
pub fn body_to_euler(b: &BodyVector, near: (f64, f64)) -> StateVector {
    let m = rotation(&[b[0], b[1], b[2], b[3]]);
    let st = (-m[(2, 0)]).clamp(-1.0, 1.0);
    let theta = st.asin();
    let ct = theta.cos();
    let (psi, phi) = if ct > 1e-9 {
        (m[(1, 0)].atan2(m[(0, 0)]), m[(2, 1)].atan2(m[(2, 2)]))
    } else if st > 0.0 {
        // gimbal lock at θ = +π/2: only φ − ψ is defined; hold φ
        let phi = near.1;
        (phi - m[(0, 1)].atan2(m[(0, 2)]), phi)
    } else {
        let phi = near.1;
        ((-m[(0, 1)]).atan2(-m[(0, 2)]) - phi, phi)
    };
    let psi = nearest_branch(psi, near.0);
    let phi = nearest_branch(phi, near.1);
    let rates = euler_rates(theta, phi, &[b[4], b[5], b[6]]);
    let mut s = StateVector::zeros();
    s[0] = psi;
    s[1] = theta;
    s[2] = phi;
    s[3] = rates[0];
    s[4] = rates[1];
    s[5] = rates[2];
    for k in 0..6 {
        s[6 + k] = b[7 + k];
    }
    s
}

/// `ẋ = E(η)⁻¹ Ω` (inverse of (2.15)) with cos θ clamped to at least
/// [`COS_ENTER`] in ψ̇ and φ̇: `ψ̇ = (sin φ q + cos φ r)/max(cos θ, 0.1)`,
/// `θ̇ = cos φ q − sin φ r`, `φ̇ = p + sin θ ψ̇`.
pub fn euler_rates(theta: f64, phi: f64, omega: &[f64; 3]) -> [f64; 3] {
    let (st, ct) = theta.sin_cos();
    let (sf, cf) = phi.sin_cos();
    let [p, q, r] = *omega;
    let psi_dot = (sf * q + cf * r) / ct.max(COS_ENTER);
    [psi_dot, cf * q - sf * r, p + st * psi_dot]
}

/// The right-hand side in the quaternion chart for motor inputs `u` (already
/// through [`Dynamics::motor_inputs`]) and a body wrench: the forces and
/// torques of [`Dynamics::rhs`] (motors, disturbance, rotor and body drag of
/// the velocity relative to the air), Euler's equations for Ω, `q̇ = ½ q ⊗ (0, Ω)`
/// and `r̈ = −g e3 + B (S_tra u + f_d + f_drag)/m` (3.29).
pub fn body_rhs(d: &Dynamics, s: &BodyVector, u: &MotorVector, wrench: &Wrench) -> BodyVector {
    body_rhs_of(d, s, &d.motor_output(u), wrench)
}

/// [`body_rhs`] for the [`MotorOutput`] of the inputs (what an RK4 step holds
/// over its stages, as [`Dynamics::rhs_of`] in the Euler chart): the same
/// motor torque and body force, the lateral thrust of tilted rotors included.
pub fn body_rhs_of(
    d: &Dynamics,
    s: &BodyVector,
    motors: &MotorOutput,
    wrench: &Wrench,
) -> BodyVector {
    let (w, x, y, z) = (s[0], s[1], s[2], s[3]);
    let omega = Vector3::new(s[4], s[5], s[6]);
    let b = rotation(&[w, x, y, z]);
    let aero = match d.drag() {
        None => AeroWrench::default(),
        Some(drag) => {
            let wind = Vector3::from(d.wind());
            let v_b = b.transpose() * (Vector3::new(s[10], s[11], s[12]) - wind);
            drag.wrench(&v_b, &omega, motors.rotor_rad_s())
        }
    };
    let force = motors.force() + Vector3::from(wrench.force) + aero.force;
    let tau = motors.torque() + Vector3::from(wrench.torque) + aero.torque + d.cog_torque(&force);
    let inertia = d.frame().inertia();
    let gyro = omega.cross(&inertia.component_mul(&omega));
    let omega_dot = (tau - gyro).component_div(&inertia);
    let p = d.frame().params();
    let acc = b * force / p.mass - Vector3::new(0.0, 0.0, p.g);
    let (op, oq, or) = (omega[0], omega[1], omega[2]);
    let mut f = BodyVector::zeros();
    // q̇ = ½ q ⊗ (0, Ω)
    f[0] = 0.5 * (-x * op - y * oq - z * or);
    f[1] = 0.5 * (w * op + y * or - z * oq);
    f[2] = 0.5 * (w * oq + z * op - x * or);
    f[3] = 0.5 * (w * or + x * oq - y * op);
    f[4] = omega_dot[0];
    f[5] = omega_dot[1];
    f[6] = omega_dot[2];
    f[7] = s[10];
    f[8] = s[11];
    f[9] = s[12];
    f[10] = acc[0];
    f[11] = acc[1];
    f[12] = acc[2];
    f
}

/// One classical RK4 step in the quaternion chart, the quaternion normalized
/// after the step; `u_at(c)` gives the motor inputs at the stage's fraction
/// of the step (0, ½, 1).
pub fn rk4_body(
    d: &Dynamics,
    s: &BodyVector,
    h: f64,
    u_at: impl Fn(f64) -> MotorVector,
    wrench: &Wrench,
) -> BodyVector {
    // the motors' output once for each input the stages hold
    let (start, half, end) = (
        d.motor_output(&u_at(0.0)),
        d.motor_output(&u_at(0.5)),
        d.motor_output(&u_at(1.0)),
    );
    let k1 = body_rhs_of(d, s, &start, wrench);
    let k2 = body_rhs_of(d, &(s + k1 * (0.5 * h)), &half, wrench);
    let k3 = body_rhs_of(d, &(s + k2 * (0.5 * h)), &half, wrench);
    let k4 = body_rhs_of(d, &(s + k3 * h), &end, wrench);
    let mut next = s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
    let n = next.fixed_rows::<4>(0).norm();
    if n > 0.0 {
        for k in 0..4 {
            next[k] /= n;
        }
    }
    next
}

/// The tilt of body E3 (the thrust axis) from the vertical e3 (rad) of a
/// rotation matrix: `acos(B₃₃)`.
pub fn tilt_of(b: &Matrix3<f64>) -> f64 {
    b[(2, 2)].clamp(-1.0, 1.0).acos()
}

/// The tilt of the thrust axis from the vertical of Euler angles `(ψ, θ, φ)`:
/// `acos(cos θ cos φ)`.
pub fn tilt_of_euler(x: &[f64; 3]) -> f64 {
    tilt_of(&b_matrix(&Vector3::from(*x)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::dynamics::State;
    use multirotor_thesis::fault::FaultSet;
    use multirotor_thesis::frame::{Frame, FrameKind};

    /// At a regular state the quaternion chart's right-hand side is the
    /// Euler chart's, drag on: Ω̇ = E ẍ + Ė ẋ, q̇ = ½ q ⊗ (0, Ω), r̈ the same.
    #[test]
    fn same_dynamics_in_both_charts_with_drag() {
        let frame = Frame::physical(FrameKind::Hexa);
        let mut d = Dynamics::new(frame, FaultSet::new(FrameKind::Hexa, &[2]).unwrap()).unwrap();
        d.set_wind([1.5, -2.0, 0.3]).unwrap();
        let s = State {
            x: [0.4, -0.7, 1.1],
            xdot: [1.3, -0.8, 2.1],
            r: [1.0, 2.0, 30.0],
            rdot: [3.0, -1.0, 0.5],
        }
        .to_vector();
        let u = MotorVector::from_fn(|j, _| if j < 6 { 2.0e7 + 3.0e6 * j as f64 } else { 0.0 });
        let u = d.motor_inputs(&u);
        let w = Wrench {
            force: [0.3, -0.2, 0.1],
            torque: [0.05, 0.02, -0.03],
        };
        assert_same_in_both_charts(&d, &s, &u, &w);
    }

    /// A tilted coaxial Y6 (vehicle file): the lateral thrust of its lower
    /// rotors is in the quaternion chart's right-hand side as in the Euler one.
    #[test]
    fn same_dynamics_in_both_charts_with_tilted_rotors() {
        let (sn, c) = (0.17365, 0.98481);
        let text = format!(
            "name: tilted_y6
mass: 2.3
inertia: [0.0265, 0.0262, 0.047]
k_f: 9.37e-8
k_m: 1.5e-9
u_max: 9.1e7
rotors:
  - {{position: [0.123, -0.213, 0.05], direction: P}}
  - {{position: [0.123, 0.213, 0.05], direction: N}}
  - {{position: [-0.246, 0.0, 0.05], direction: P}}
  - {{position: [0.123, -0.213, -0.05], axis: [{a}, {b}, {c}], direction: N}}
  - {{position: [0.123, 0.213, -0.05], axis: [{a}, {d}, {c}], direction: P}}
  - {{position: [-0.246, 0.0, -0.05], axis: [-{sn}, 0.0, {c}], direction: N}}
",
            a = 0.5 * sn,
            b = -0.866 * sn,
            d = 0.866 * sn,
        );
        let frame = multirotor_thesis::vehicle::from_text(&text).unwrap();
        assert!(frame.has_tilted_rotors());
        let kind = frame.kind();
        let mut d = Dynamics::new(frame, FaultSet::new(kind, &[1]).unwrap()).unwrap();
        d.set_wind([1.5, -2.0, 0.3]).unwrap();
        let s = State {
            x: [0.4, -0.7, 1.1],
            xdot: [1.3, -0.8, 2.1],
            r: [1.0, 2.0, 30.0],
            rdot: [3.0, -1.0, 0.5],
        }
        .to_vector();
        let u = MotorVector::from_fn(|j, _| if j < 6 { 5.0e7 + 3.0e6 * j as f64 } else { 0.0 });
        let u = d.motor_inputs(&u);
        // the lateral rows matter here: r̈ differs without them
        assert!(d.motor_output(&u).force().xy().norm() > 1e-3);
        assert_same_in_both_charts(&d, &s, &u, &Wrench::default());
    }

    /// The quaternion chart's right-hand side at the body state of a regular
    /// Euler state is the Euler chart's: Ω̇ = E ẍ + Ė ẋ, q̇ = ½ q ⊗ (0, Ω), r̈ the same.
    fn assert_same_in_both_charts(d: &Dynamics, s: &StateVector, u: &MotorVector, w: &Wrench) {
        let fe = d.rhs(s, u, w);
        let b = euler_to_body(s);
        let fb = body_rhs(d, &b, u, w);
        // Ω = E(η) ẋ; Ω̇ by a central difference of E along the Euler trajectory
        let h = 1e-6;
        let omega_at = |t: f64| {
            let th = s[1] + s[4] * t;
            let ph = s[2] + s[5] * t;
            body_rate_matrix(th, ph)
                * Vector3::new(s[3] + fe[3] * t, s[4] + fe[4] * t, s[5] + fe[5] * t)
        };
        let omega_dot = (omega_at(h) - omega_at(-h)) / (2.0 * h);
        for k in 0..3 {
            assert!(
                (omega_dot[k] - fb[4 + k]).abs() < 1e-6 * (1.0 + omega_dot.norm()),
                "{k}: {omega_dot} vs {fb}"
            );
            assert!(
                (fe[9 + k] - fb[10 + k]).abs() < 1e-12 * (1.0 + fe[9 + k].abs()),
                "{fe} vs {fb}"
            );
        }
        // q̇ is the derivative of q(B(x)) along ẋ
        let q_at = |t: f64| {
            multirotor_thesis::kinematics::attitude_quaternion(&[
                s[0] + s[3] * t,
                s[1] + s[4] * t,
                s[2] + s[5] * t,
            ])
        };
        let (qp, qm) = (q_at(h), q_at(-h));
        for k in 0..4 {
            assert!(((qp[k] - qm[k]) / (2.0 * h) - fb[k]).abs() < 1e-6, "{k}");
        }
    }

    #[test]
    fn euler_view_round_trips_where_regular_and_stays_finite_at_the_singularity() {
        let s = State {
            x: [2.5, 1.2, -0.4],
            xdot: [0.7, -1.1, 2.3],
            r: [0.0, 0.0, 10.0],
            rdot: [0.0; 3],
        }
        .to_vector();
        let back = body_to_euler(&euler_to_body(&s), (2.4, -0.3));
        assert!((back - s).norm() < 1e-12, "{back} vs {s}");
        // ψ and φ keep their branch
        let mut far = s;
        far[0] += 4.0 * std::f64::consts::PI;
        let back = body_to_euler(&euler_to_body(&far), (far[0], far[2]));
        assert!((back[0] - far[0]).abs() < 1e-12);
        // at θ = π/2 exactly: finite, the attitude is the same rotation
        for theta in [
            std::f64::consts::FRAC_PI_2,
            -std::f64::consts::FRAC_PI_2,
            std::f64::consts::FRAC_PI_2 - 1e-4,
        ] {
            let mut s = s;
            s[1] = theta;
            let b = euler_to_body(&s);
            let e = body_to_euler(&b, (s[0], s[2]));
            assert!(e.iter().all(|v| v.is_finite()), "{e}");
            let r1 = b_matrix(&Vector3::new(e[0], e[1], e[2]));
            let r0 = rotation(&[b[0], b[1], b[2], b[3]]);
            assert!((r1 - r0).norm() < 1e-9, "{theta}: {r1} vs {r0}");
            assert!(e[3].abs() <= 10.0 * 3.0 * 2.0 + 1e-9, "{e}");
        }
    }
}
