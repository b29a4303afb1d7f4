//! The 12-state equations of motion: Theorem 1 (rotation, (3.20)–(3.22)) and
//! Theorem 2 (translation, (3.27)–(3.29)), with failed motors removed
//! ((4.31)–(4.32)) and motor inputs clamped to `[u_min, u_max]`; with the
//! frame's drag model ([`crate::aero`], beyond the thesis) the rotor and body
//! drag of the velocity relative to the air (a constant wind) are added.
//!
//! State order: `(ψ, θ, φ, ψ̇, θ̇, φ̇, r1, r2, r3, ṙ1, ṙ2, ṙ3)`.

use nalgebra::{Matrix3, SVector, Vector3};
use serde::{Deserialize, Serialize};

use crate::aero::{AeroWrench, DragModel, RPM_TO_RAD_S};
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::frame::{Frame, Mat3xN, MotorVector, MAX_MOTORS};
use crate::kinematics::{b_dot, b_matrix, body_rate_matrix, omega_xdot, omega_xdot_dot};

/// The 12 states `(x, ẋ, r, ṙ)`.
pub type StateVector = SVector<f64, 12>;

/// Smallest |cos θ| accepted: below it det(B Î Bᵀ ω_ẋ) (3.25) is treated as zero.
pub const MIN_COS_THETA: f64 = 1e-6;

/// A readable view of the 12 states.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct State {
    /// `x = (ψ, θ, φ)` (rad).
    pub x: [f64; 3],
    /// `ẋ` (rad/s).
    pub xdot: [f64; 3],
    /// `r` (m), inertial, e3 up.
    pub r: [f64; 3],
    /// `ṙ` (m/s).
    pub rdot: [f64; 3],
}

impl State {
    /// At rest at `r` with attitude `x`.
    pub fn at_rest(x: [f64; 3], r: [f64; 3]) -> Self {
        State {
            x,
            xdot: [0.0; 3],
            r,
            rdot: [0.0; 3],
        }
    }
    pub fn to_vector(&self) -> StateVector {
        let mut v = StateVector::zeros();
        for i in 0..3 {
            v[i] = self.x[i];
            v[3 + i] = self.xdot[i];
            v[6 + i] = self.r[i];
            v[9 + i] = self.rdot[i];
        }
        v
    }
    pub fn from_vector(v: &StateVector) -> Self {
        State {
            x: [v[0], v[1], v[2]],
            xdot: [v[3], v[4], v[5]],
            r: [v[6], v[7], v[8]],
            rdot: [v[9], v[10], v[11]],
        }
    }
    /// Reject NaN/∞ and θ at ±π/2 (3.19).
    pub fn validate(&self) -> Result<(), ModelError> {
        for (i, v) in self.to_vector().iter().enumerate() {
            crate::error::finite(STATE_NAMES[i], *v)?;
        }
        check_theta(self.x[1])
    }
}

/// Names of the 12 states, for messages.
pub const STATE_NAMES: [&str; 12] = [
    "psi",
    "theta",
    "phi",
    "psi_dot",
    "theta_dot",
    "phi_dot",
    "r1",
    "r2",
    "r3",
    "r1_dot",
    "r2_dot",
    "r3_dot",
];

/// θ = ±π/2 makes det(B Î Bᵀ ω_ẋ) = −I11 I22 I33 cos θ vanish (3.19): reject it.
pub fn check_theta(theta: f64) -> Result<(), ModelError> {
    if !theta.is_finite() {
        return Err(ModelError::NotFinite {
            what: "theta",
            value: theta,
        });
    }
    if theta.cos().abs() < MIN_COS_THETA {
        return Err(ModelError::SingularAttitude { theta });
    }
    Ok(())
}

/// An external force and torque in the body frame (a gust), added to the model.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
pub struct Wrench {
    /// Force (N), body frame.
    pub force: [f64; 3],
    /// Torque (Nm), body frame.
    pub torque: [f64; 3],
}

/// `Z(η) = (B Î Bᵀ ω_ẋ)⁻¹ B`, (3.21), computed literally. Independent of ψ.
pub fn z_matrix_thesis(inertia: &Vector3<f64>, x: &Vector3<f64>) -> Option<Matrix3<f64>> {
    let b = b_matrix(x);
    let i_hat = Matrix3::from_diagonal(inertia);
    let m = b * i_hat * b.transpose() * omega_xdot(x[0], x[1]);
    m.try_inverse().map(|inv| inv * b)
}

/// `Z(η)` in its reduced form `Z = E(η)⁻¹ Î⁻¹` with `E = Bᵀ ω_ẋ` (same value as (3.21)).
pub fn z_matrix(inertia: &Vector3<f64>, theta: f64, phi: f64) -> Option<Matrix3<f64>> {
    body_rate_matrix(theta, phi)
        .try_inverse()
        .map(|e_inv| e_inv * Matrix3::from_diagonal(&inertia.map(|i| 1.0 / i)))
}

/// `Y(η, ẋ) = −(B Î Bᵀ ω_ẋ)⁻¹ (Ḃ Î Bᵀ ω_ẋ + B Î Bᵀ ω̇_ẋ) ẋ`, (3.22), computed literally.
pub fn y_vector_thesis(
    inertia: &Vector3<f64>,
    x: &Vector3<f64>,
    xdot: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let b = b_matrix(x);
    let bd = b_dot(x, xdot);
    let i_hat = Matrix3::from_diagonal(inertia);
    let w = omega_xdot(x[0], x[1]);
    let wd = omega_xdot_dot(x[0], x[1], xdot[0], xdot[1]);
    let m = b * i_hat * b.transpose() * w;
    let inv = m.try_inverse()?;
    Some(-inv * (bd * i_hat * b.transpose() * w + b * i_hat * b.transpose() * wd) * xdot)
}

/// The equivalent form of Y: with `Ω = Bᵀ ω_ẋ ẋ`,
/// `Y = −ω_ẋ⁻¹ (B Î⁻¹ (Ω × ÎΩ) + ω̇_ẋ ẋ)` (Euler's equations in body axes).
pub fn y_vector_euler(
    inertia: &Vector3<f64>,
    x: &Vector3<f64>,
    xdot: &Vector3<f64>,
) -> Option<Vector3<f64>> {
    let b = b_matrix(x);
    let w = omega_xdot(x[0], x[1]);
    let wd = omega_xdot_dot(x[0], x[1], xdot[0], xdot[1]);
    let omega = b.transpose() * w * xdot;
    let i_omega = inertia.component_mul(&omega);
    let gyro = omega.cross(&i_omega).component_div(inertia);
    w.try_inverse().map(|wi| -wi * (b * gyro + wd * xdot))
}

/// What the motor inputs give the body whatever the state
/// ([`Dynamics::motor_output`]): `S_rot u` (N m), the E3 row of `S_tra u`
/// and its E1, E2 rows for tilted rotors (N), and the rotor speeds ω_i (rad/s)
/// for the drag (zero without it).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorOutput {
    torque: Vector3<f64>,
    thrust: f64,
    lateral: (f64, f64),
    rotor_rad_s: [f64; MAX_MOTORS],
}

impl MotorOutput {
    /// `S_rot u` (N m, body frame).
    pub fn torque(&self) -> Vector3<f64> {
        self.torque
    }
    /// The motors' body force `S_tra u` (N): the E1, E2 rows of tilted
    /// rotors (zero when every axis is E3) and the E3 row.
    pub fn force(&self) -> Vector3<f64> {
        Vector3::new(self.lateral.0, self.lateral.1, self.thrust)
    }
    /// The rotor speeds ω_i (rad/s) the drag takes; zero without drag.
    pub fn rotor_rad_s(&self) -> &[f64; MAX_MOTORS] {
        &self.rotor_rad_s
    }
}

/// The dynamics of one frame under one fault set, with everything the
/// right-hand side needs precomputed.
#[derive(Debug, Clone, PartialEq)]
pub struct Dynamics {
    frame: Frame,
    fault_set: FaultSet,
    /// `S_rot^{i1…in}`: failed columns deleted (zeroed), (4.24).
    s_rot: Mat3xN,
    /// k_F per motor, zero for failed ones: the E3 row of `S_tra^{i1…in}`, (4.25).
    thrust_row: MotorVector,
    /// The E1, E2 rows of `S_tra` (failed columns zero) for a described
    /// vehicle with tilted rotors; None when every axis is body E3 (the thesis).
    lateral_rows: Option<(MotorVector, MotorVector)>,
    inertia: Vector3<f64>,
    inv_inertia: Vector3<f64>,
    inv_mass: f64,
    g: f64,
    /// Rotor and body drag; None = the thesis's drag-free model.
    drag: Option<DragModel>,
    /// Wind (m/s, inertial): the air moves at `w`, drag acts on `ṙ − w`.
    wind: Vector3<f64>,
    /// Per-motor factors on thrust and moment, already in `s_rot` and
    /// `thrust_row` (1: the frame's; `multirotor_sim::mismatch`).
    motor_scale: MotorVector,
    /// The centre of mass from the geometric centre (m, body frame; 0: the frame's).
    cog_offset: Vector3<f64>,
    /// Partial faults of the plant ([`Dynamics::with_partial_faults`]): the
    /// effectiveness, already in `s_rot` and `thrust_row` like `motor_scale`,
    /// and the stuck motors' inputs (bit j of `stuck_mask`: motor j+1 stuck at `stuck_u[j]`).
    effectiveness: MotorVector,
    stuck_u: MotorVector,
    stuck_mask: u16,
    /// Whether each slot is a motor that works (not failed, not absent), for
    /// [`Dynamics::motor_inputs`].
    working: [bool; MAX_MOTORS],
    /// `cog_offset` is not zero.
    cog_off: bool,
}

impl Dynamics {
    pub fn new(frame: Frame, fault_set: FaultSet) -> Result<Self, ModelError> {
        fault_set.check_frame(frame.kind())?;
        let s_rot = fault_set.delete_columns(frame.s_rot());
        let thrust_row = fault_set
            .delete_columns(frame.s_tra())
            .row(2)
            .transpose()
            .into_owned();
        let lateral_rows = frame.has_tilted_rotors().then(|| {
            let s = fault_set.delete_columns(frame.s_tra());
            (s.row(0).transpose(), s.row(1).transpose())
        });
        let inertia = frame.inertia();
        let drag = frame.params().drag.map(|coefficients| DragModel {
            coefficients,
            hubs: frame
                .motor_geometry()
                .iter()
                .map(|m| Vector3::from(m.position))
                .collect(),
        });
        let mut working = [false; MAX_MOTORS];
        for (j, w) in working.iter_mut().enumerate().take(frame.motors()) {
            *w = !fault_set.is_failed(j);
        }
        Ok(Dynamics {
            cog_off: false,
            working,
            drag,
            wind: Vector3::zeros(),
            motor_scale: MotorVector::repeat(1.0),
            cog_offset: Vector3::zeros(),
            effectiveness: MotorVector::repeat(1.0),
            stuck_u: MotorVector::zeros(),
            stuck_mask: 0,
            inv_inertia: inertia.map(|i| 1.0 / i),
            inertia,
            inv_mass: 1.0 / frame.params().mass,
            g: frame.params().g,
            s_rot,
            thrust_row,
            lateral_rows,
            fault_set,
            frame,
        })
    }

    pub fn frame(&self) -> &Frame {
        &self.frame
    }

    /// Scale motor j's columns of `S_rot` and `S_tra` (the thrust row and a
    /// tilted rotor's lateral rows) by `k[j]`.
    fn scale_columns(&mut self, k: &MotorVector) {
        for j in 0..MAX_MOTORS {
            for r in 0..3 {
                self.s_rot[(r, j)] *= k[j];
            }
            self.thrust_row[j] *= k[j];
            if let Some((x, y)) = &mut self.lateral_rows {
                x[j] *= k[j];
                y[j] *= k[j];
            }
        }
    }

    /// A plant that differs from its frame (`multirotor_sim::mismatch`): motor j
    /// gives `motor_scale[j]` times its thrust and moment (columns of
    /// `S_rot`, `S_tra` scaled), and the centre of mass sits at `cog_offset`
    /// (m, body frame) from the geometric centre, so the body forces add the
    /// torque `−d × f_b`. Replaces any earlier ones.
    pub fn with_truth(mut self, motor_scale: MotorVector, cog_offset: [f64; 3]) -> Self {
        self.scale_columns(&motor_scale.component_div(&self.motor_scale));
        self.motor_scale = motor_scale;
        self.cog_offset = Vector3::from(cog_offset);
        self.cog_off = self.cog_offset != Vector3::zeros();
        self
    }

    /// A plant with partial faults ([`crate::partial`]): motor j gives
    /// `effectiveness` η_j of its thrust and moment (on top of any
    /// [`Dynamics::with_truth`] factor: they multiply), and a stuck motor
    /// produces its stuck speed whatever it is commanded. Replaces any earlier
    /// ones. The partial faults are validated against this dynamics' frame
    /// and fault set by [`crate::partial::PartialFaults::new`].
    pub fn with_partial_faults(mut self, partial: &crate::partial::PartialFaults) -> Self {
        let eta = partial.effectiveness();
        self.scale_columns(&eta.component_div(&self.effectiveness));
        self.effectiveness = eta;
        self.stuck_mask = 0;
        self.stuck_u = MotorVector::zeros();
        for j in 0..self.frame.motors() {
            if let Some(u) = partial.stuck_u(j) {
                self.stuck_mask |= 1 << j;
                self.stuck_u[j] = u;
            }
        }
        self
    }

    /// The effectiveness per motor of [`Dynamics::with_partial_faults`] (1 = healthy).
    pub fn effectiveness(&self) -> &MotorVector {
        &self.effectiveness
    }

    /// The per-motor thrust factors and the centre-of-mass offset of [`Dynamics::with_truth`].
    pub fn truth(&self) -> (MotorVector, [f64; 3]) {
        (self.motor_scale, self.cog_offset.into())
    }

    /// The torque `−d × f_b` (body frame) of body forces `f_b` acting at the
    /// geometric centre when the centre of mass is at `d` ([`Dynamics::with_truth`]).
    #[inline]
    pub fn cog_torque(&self, f_b: &Vector3<f64>) -> Vector3<f64> {
        -self.cog_offset.cross(f_b)
    }
    pub fn fault_set(&self) -> &FaultSet {
        &self.fault_set
    }
    /// `S_rot` with the failed columns deleted.
    pub fn s_rot(&self) -> &Mat3xN {
        &self.s_rot
    }
    /// The E3 row of `S_tra` with the failed columns deleted.
    pub fn thrust_row(&self) -> &MotorVector {
        &self.thrust_row
    }

    /// The drag model, if any.
    pub fn drag(&self) -> Option<&DragModel> {
        self.drag.as_ref()
    }
    /// The wind (m/s, inertial).
    pub fn wind(&self) -> [f64; 3] {
        self.wind.into()
    }
    /// Set a constant wind (m/s, inertial), validated.
    pub fn set_wind(&mut self, wind: [f64; 3]) -> Result<(), ModelError> {
        for v in wind {
            crate::error::finite("wind", v)?;
        }
        self.wind = Vector3::from(wind);
        Ok(())
    }

    /// Rotor speeds ω_i = √u_i in rad/s (0 for u ≤ 0), the drag model's input.
    #[inline]
    pub fn rotor_rad_s(&self, u: &MotorVector) -> [f64; MAX_MOTORS] {
        let mut w = [0.0; MAX_MOTORS];
        for (j, wj) in w.iter_mut().enumerate().take(self.frame.motors()) {
            if u[j] > 0.0 {
                *wj = u[j].sqrt() * RPM_TO_RAD_S;
            }
        }
        w
    }

    /// The body airspeed `v_b = Bᵀ (ṙ − w)` and body rates `Ω = E(η) ẋ` of a state.
    pub fn body_airspeed_and_rates(&self, s: &StateVector) -> (Vector3<f64>, Vector3<f64>) {
        let x = Vector3::new(s[0], s[1], s[2]);
        let v = Vector3::new(s[9], s[10], s[11]) - self.wind;
        let omega = body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]);
        (b_matrix(&x).transpose() * v, omega)
    }

    /// The aerodynamic wrench (body frame) at a state for motor inputs u; None without drag.
    pub fn aero_wrench(&self, s: &StateVector, u: &MotorVector) -> Option<AeroWrench> {
        let d = self.drag.as_ref()?;
        let (v_b, omega) = self.body_airspeed_and_rates(s);
        Some(d.wrench(&v_b, &omega, &self.rotor_rad_s(u)))
    }

    /// What the motors produce for a command: clamped to `[u_min, u_max]`,
    /// failed and absent motors zero, stuck ones at their speed ([`Dynamics::with_partial_faults`]).
    pub fn motor_inputs(&self, u_cmd: &MotorVector) -> MotorVector {
        // NaN commands map to u_min rather than propagating (f64::max takes
        // the number); failed and absent slots have [0, 0]
        let p = self.frame.params();
        let mut u = MotorVector::zeros();
        for j in 0..self.motors() {
            if self.working[j] {
                u[j] = u_cmd[j].max(p.u_min).min(p.u_max);
            }
        }
        if self.stuck_mask != 0 {
            for j in 0..self.frame.motors() {
                if self.stuck_mask & (1 << j) != 0 && !self.fault_set.is_failed(j) {
                    u[j] = self.stuck_u[j];
                }
            }
        }
        u
    }

    /// What motor inputs `u` (already passed through [`Dynamics::motor_inputs`])
    /// give whatever the state: `S_rot u`, the rows of `S_tra u`, and the rotor
    /// speeds the drag needs. An RK4 step holds `u` over its stages, so the
    /// plant computes this once a step, not four times ([`Dynamics::rhs_of`]).
    #[inline]
    pub fn motor_output(&self, u: &MotorVector) -> MotorOutput {
        // S_rot u over the vehicle's motors (the slots beyond are zero), in
        // the column order of the product
        let mut torque = Vector3::zeros();
        for j in 0..self.motors() {
            for r in 0..3 {
                torque[r] += self.s_rot[(r, j)] * u[j];
            }
        }
        MotorOutput {
            torque,
            thrust: self.thrust_row.dot(u),
            lateral: match &self.lateral_rows {
                None => (0.0, 0.0),
                Some((x, y)) => (x.dot(u), y.dot(u)),
            },
            rotor_rad_s: if self.drag.is_some() {
                self.rotor_rad_s(u)
            } else {
                [0.0; MAX_MOTORS]
            },
        }
    }

    /// The right-hand side of (3.44)–(3.45) / (4.31)–(4.32) for motor inputs `u`
    /// (already passed through [`Dynamics::motor_inputs`]) and a body-frame wrench:
    /// `d/dt (x, ẋ) = (ẋ, Y(η, ẋ) + Z(η)(S_rot u + τ_d))`,
    /// `d/dt (r, ṙ) = (ṙ, −g e3 + B(x)(S_tra u + f_d)/m)`.
    ///
    /// Evaluated in body axes (`Z = E⁻¹Î⁻¹`, Y by Euler's equations), which equals
    /// the literal (3.21)–(3.22) to rounding (see the tests).
    #[inline]
    pub fn rhs(&self, s: &StateVector, u: &MotorVector, wrench: &Wrench) -> StateVector {
        self.rhs_of(s, &self.motor_output(u), wrench)
    }

    /// [`Dynamics::rhs`] for the [`MotorOutput`] of the inputs, bit for bit
    /// the same: the form an integrator uses when the inputs are held.
    #[inline]
    pub fn rhs_of(&self, s: &StateVector, motors: &MotorOutput, wrench: &Wrench) -> StateVector {
        // libm's sincos shares the argument reduction of sin and cos
        let (sp, cp) = libm::sincos(s[0]);
        let (st, ct) = libm::sincos(s[1]);
        let (sf, cf) = libm::sincos(s[2]);
        let (pd, td, fd) = (s[3], s[4], s[5]);
        // Ω = E(η) ẋ, (2.15), (3.9)
        let p = -st * pd + fd;
        let q = ct * sf * pd + cf * td;
        let r = ct * cf * pd - sf * td;
        let b00 = cp * ct;
        let b01 = cp * st * sf - sp * cf;
        let b02 = cp * st * cf + sp * sf;
        let b10 = sp * ct;
        let b11 = sp * st * sf + cp * cf;
        let b12 = sp * st * cf - cp * sf;
        let b20 = -st;
        let b21 = ct * sf;
        let b22 = ct * cf;
        // rotor and body drag of the velocity relative to the air (beyond the thesis)
        let aero = match &self.drag {
            None => AeroWrench::default(),
            Some(d) => {
                let (vx, vy, vz) = (
                    s[9] - self.wind[0],
                    s[10] - self.wind[1],
                    s[11] - self.wind[2],
                );
                // v_b = Bᵀ v
                let v_b = Vector3::new(
                    b00 * vx + b10 * vy + b20 * vz,
                    b01 * vx + b11 * vy + b21 * vz,
                    b02 * vx + b12 * vy + b22 * vz,
                );
                d.wrench(&v_b, &Vector3::new(p, q, r), &motors.rotor_rad_s)
            }
        };
        // body torque S_rot u + τ_d (+ drag)
        let tau = motors.torque;
        let thrust = motors.thrust;
        let (lx, ly) = motors.lateral;
        let (fx, fy, fz) = (
            wrench.force[0] + aero.force[0] + lx,
            wrench.force[1] + aero.force[1] + ly,
            wrench.force[2] + thrust + aero.force[2],
        );
        // a centre of mass off the geometric centre (model error): −d × f_b
        let cog = if !self.cog_off {
            Vector3::zeros()
        } else {
            self.cog_torque(&Vector3::new(fx, fy, fz))
        };
        let tx = tau[0] + wrench.torque[0] + aero.torque[0] + cog[0];
        let ty = tau[1] + wrench.torque[1] + aero.torque[1] + cog[1];
        let tz = tau[2] + wrench.torque[2] + aero.torque[2] + cog[2];
        let (i1, i2, i3) = (self.inertia[0], self.inertia[1], self.inertia[2]);
        // Euler: Î Ω̇ = τ − Ω × ÎΩ
        let pdot = (tx - (q * i3 * r - r * i2 * q)) * self.inv_inertia[0];
        let qdot = (ty - (r * i1 * p - p * i3 * r)) * self.inv_inertia[1];
        let rdot = (tz - (p * i2 * q - q * i1 * p)) * self.inv_inertia[2];
        // v = Ω̇ − Ė ẋ
        let v1 = pdot + ct * td * pd;
        let v2 = qdot - ((-st * sf * td + ct * cf * fd) * pd - sf * fd * td);
        let v3 = rdot - ((-st * cf * td - ct * sf * fd) * pd - cf * fd * td);
        // ẍ = E⁻¹ v
        let psi_dd = (sf * v2 + cf * v3) / ct;
        let theta_dd = cf * v2 - sf * v3;
        let phi_dd = v1 + st * psi_dd;
        // translation: r̈ = −g e3 + B (S_tra u + f_d) / m
        let im = self.inv_mass;
        StateVector::from([
            pd,
            td,
            fd,
            psi_dd,
            theta_dd,
            phi_dd,
            s[9],
            s[10],
            s[11],
            (b00 * fx + b01 * fy + b02 * fz) * im,
            (b10 * fx + b11 * fy + b12 * fz) * im,
            (b20 * fx + b21 * fy + b22 * fz) * im - self.g,
        ])
    }

    /// The steady yaw rate ψ̇* at attitude (θ, φ) with inputs u and θ̇ = φ̇ = 0:
    /// the root of ψ̈(ψ̇) = 0 in the full right-hand side, where the yaw torque of
    /// the motors balances the drag. 0 without drag or when ψ̈(0) = 0; None
    /// when the drag cannot balance it (no yaw damping, or no root within
    /// 1000 rad/s).
    pub fn steady_yaw_rate(&self, theta: f64, phi: f64, u: &MotorVector) -> Option<f64> {
        let psi_ddot = |r: f64| {
            let s = State {
                x: [0.0, theta, phi],
                xdot: [r, 0.0, 0.0],
                r: [0.0; 3],
                rdot: [0.0; 3],
            }
            .to_vector();
            self.rhs(&s, u, &Wrench::default())[3]
        };
        let a0 = psi_ddot(0.0);
        if a0 == 0.0 {
            return Some(0.0);
        }
        self.drag.as_ref()?;
        // secant / Newton on ψ̈(ψ̇): affine for a spin about body E3 (drag linear
        // in the hub speeds), so this converges in one or two steps
        let mut r: f64 = 0.0;
        let mut a = a0;
        for _ in 0..50 {
            let h = 1e-3 * (1.0 + r.abs());
            let slope = (psi_ddot(r + h) - psi_ddot(r - h)) / (2.0 * h);
            if slope.is_nan() || slope >= 0.0 {
                return None;
            }
            let next = r - a / slope;
            if !next.is_finite() || next.abs() > 1000.0 {
                return None;
            }
            r = next;
            a = psi_ddot(r);
            if a.abs() <= 1e-12 * a0.abs() {
                break;
            }
        }
        (a.abs() <= 1e-8 * a0.abs()).then_some(r)
    }

    /// The rotational right-hand side written literally with (3.21)–(3.22):
    /// `ẍ = Y(η, ẋ) + Z(η) S_rot u`. Slower; used to check [`Dynamics::rhs`].
    pub fn euler_accel_thesis(
        &self,
        x: &Vector3<f64>,
        xdot: &Vector3<f64>,
        u: &MotorVector,
    ) -> Option<Vector3<f64>> {
        let z = z_matrix_thesis(&self.inertia, x)?;
        let y = y_vector_thesis(&self.inertia, x, xdot)?;
        Some(y + z * (self.s_rot * u))
    }

    /// Kinetic energy of rotation `½ Ωᵀ Î Ω`.
    pub fn rotational_energy(&self, s: &StateVector) -> f64 {
        let omega = body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]);
        0.5 * omega.dot(&self.inertia.component_mul(&omega))
    }

    /// Inertial angular momentum `h = B Î Ω`, (2.19).
    pub fn angular_momentum(&self, s: &StateVector) -> Vector3<f64> {
        let x = Vector3::new(s[0], s[1], s[2]);
        let omega = body_rate_matrix(s[1], s[2]) * Vector3::new(s[3], s[4], s[5]);
        b_matrix(&x) * self.inertia.component_mul(&omega)
    }

    /// Number of motor slots used by the frame.
    pub fn motors(&self) -> usize {
        self.frame.motors().min(MAX_MOTORS)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameKind;

    fn hexa() -> Dynamics {
        Dynamics::new(
            Frame::thesis(FrameKind::Hexa),
            FaultSet::none(FrameKind::Hexa),
        )
        .unwrap()
    }

    #[test]
    fn z_and_y_do_not_depend_on_psi() {
        let i = Frame::thesis(FrameKind::Octo).inertia();
        let xd = Vector3::new(0.4, -1.3, 0.8);
        let z0 = z_matrix_thesis(&i, &Vector3::new(0.0, 0.3, -0.6)).unwrap();
        let y0 = y_vector_thesis(&i, &Vector3::new(0.0, 0.3, -0.6), &xd).unwrap();
        for psi in [0.5, -2.0, 3.1, 10.0] {
            let x = Vector3::new(psi, 0.3, -0.6);
            assert!((z_matrix_thesis(&i, &x).unwrap() - z0).norm() < 1e-10 * z0.norm());
            assert!((y_vector_thesis(&i, &x, &xd).unwrap() - y0).norm() < 1e-12 * y0.norm());
        }
        // the reduced form equals the literal one
        assert!((z_matrix(&i, 0.3, -0.6).unwrap() - z0).norm() < 1e-12 * z0.norm());
    }

    #[test]
    fn the_two_forms_of_y_agree() {
        let i = Frame::thesis(FrameKind::Quad).inertia();
        for (x, xd) in [
            (Vector3::new(0.2, 0.4, -0.3), Vector3::new(1.0, -2.0, 0.5)),
            (Vector3::new(-1.0, -1.2, 2.0), Vector3::new(-3.0, 0.7, 4.0)),
            (Vector3::new(0.0, 0.0, 0.0), Vector3::new(0.1, 0.2, 0.3)),
        ] {
            let a = y_vector_thesis(&i, &x, &xd).unwrap();
            let b = y_vector_euler(&i, &x, &xd).unwrap();
            assert!((a - b).norm() <= 1e-13 * a.norm().max(1.0), "{a} vs {b}");
        }
    }

    #[test]
    fn fast_rhs_equals_the_literal_theorem_1() {
        let d = hexa();
        let mut u = MotorVector::zeros();
        for j in 0..6 {
            u[j] = 2.0e7 + 1.0e6 * j as f64;
        }
        let s = State {
            x: [0.7, -0.5, 0.9],
            xdot: [1.5, -0.7, 2.2],
            r: [0.0; 3],
            rdot: [0.0; 3],
        }
        .to_vector();
        let f = d.rhs(&s, &u, &Wrench::default());
        let lit = d
            .euler_accel_thesis(
                &Vector3::new(0.7, -0.5, 0.9),
                &Vector3::new(1.5, -0.7, 2.2),
                &u,
            )
            .unwrap();
        for k in 0..3 {
            assert!(
                (f[3 + k] - lit[k]).abs() < 1e-11 * lit.norm(),
                "{k}: {} vs {}",
                f[3 + k],
                lit[k]
            );
        }
    }

    #[test]
    fn hover_is_an_equilibrium_and_failed_motors_produce_nothing() {
        let d = hexa();
        let u = MotorVector::from_fn(|j, _| if j < 6 { d.frame().hover_u() } else { 0.0 });
        let s = State::at_rest([0.3, 0.0, 0.0], [0.0, 0.0, 3.0]).to_vector();
        let f = d.rhs(&s, &d.motor_inputs(&u), &Wrench::default());
        assert!(f.norm() < 1e-12, "{f}");
        let failed = Dynamics::new(
            Frame::thesis(FrameKind::Hexa),
            FaultSet::new(FrameKind::Hexa, &[1]).unwrap(),
        )
        .unwrap();
        let ui = failed.motor_inputs(&u);
        assert_eq!(ui[0], 0.0);
        let f = failed.rhs(&s, &ui, &Wrench::default());
        assert!(f[11] < -1.0, "lost a sixth of the thrust: {}", f[11]);
    }

    #[test]
    fn inputs_are_clamped_to_the_motor_limits() {
        let d = hexa();
        let mut u = MotorVector::zeros();
        u[0] = -5.0;
        u[1] = 2.0e8;
        u[2] = f64::NAN;
        let ui = d.motor_inputs(&u);
        assert_eq!(ui[0], 0.0);
        assert_eq!(ui[1], 1.0e8);
        assert!(ui[2].is_finite());
    }

    #[test]
    fn singular_pitch_rejected() {
        assert!(matches!(
            check_theta(std::f64::consts::FRAC_PI_2),
            Err(ModelError::SingularAttitude { .. })
        ));
        assert!(check_theta(1.5).is_ok());
        assert!(State::at_rest([0.0, f64::NAN, 0.0], [0.0; 3])
            .validate()
            .is_err());
    }
}
