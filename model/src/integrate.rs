//! Fixed-step RK4 over all 12 states together, with the motors as a
//! zero-order hold and an optional first-order motor lag.
//!
//! (The thesis integrated rotation and translation in two MATLAB ode45 runs and
//! interpolated between them; one step over all 12 states needs no interpolation.)

use crate::dynamics::{check_theta, Dynamics, State, StateVector, Wrench};
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::frame::MotorVector;

/// One classical RK4 step of `ṡ = f(t, s)` from `s` over `h`, with `c` the
/// stage's fraction of the step (0, ½, ½, 1).
#[inline]
pub fn rk4_step<F>(s: &StateVector, h: f64, mut f: F) -> StateVector
where
    F: FnMut(f64, &StateVector) -> StateVector,
{
    let k1 = f(0.0, s);
    let k2 = f(0.5, &(s + k1 * (0.5 * h)));
    let k3 = f(0.5, &(s + k2 * (0.5 * h)));
    let k4 = f(1.0, &(s + k3 * h));
    s + (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0)
}

/// The simulated vehicle: dynamics, state, the motors' actual inputs and time.
#[derive(Debug, Clone)]
pub struct Plant {
    dynamics: Dynamics,
    state: StateVector,
    /// What the motors actually produce now (rpm²), after faults, limits and lag.
    motor_u: MotorVector,
    wrench: Wrench,
    time: f64,
}

impl Plant {
    /// A plant at `state`, motors at `motor_u` (clamped, failed ones zero).
    pub fn new(dynamics: Dynamics, state: State, motor_u: MotorVector) -> Result<Self, ModelError> {
        state.validate()?;
        let motor_u = dynamics.motor_inputs(&motor_u);
        Ok(Plant {
            dynamics,
            state: state.to_vector(),
            motor_u,
            wrench: Wrench::default(),
            time: 0.0,
        })
    }

    pub fn dynamics(&self) -> &Dynamics {
        &self.dynamics
    }
    pub fn state(&self) -> State {
        State::from_vector(&self.state)
    }
    pub fn state_vector(&self) -> &StateVector {
        &self.state
    }
    pub fn time(&self) -> f64 {
        self.time
    }
    /// The inputs the motors actually turn at now (rpm²).
    pub fn motor_u(&self) -> &MotorVector {
        &self.motor_u
    }
    /// Motor speeds ω = √u (rpm), failed motors 0.
    pub fn motor_rpm(&self) -> Vec<f64> {
        (0..self.dynamics.motors())
            .map(|j| self.motor_u[j].max(0.0).sqrt())
            .collect()
    }
    pub fn wrench(&self) -> &Wrench {
        &self.wrench
    }

    /// Set the external body-frame wrench (held until changed).
    pub fn set_wrench(&mut self, wrench: Wrench) -> Result<(), ModelError> {
        for v in wrench.force.iter().chain(wrench.torque.iter()) {
            crate::error::finite("disturbance", *v)?;
        }
        self.wrench = wrench;
        Ok(())
    }

    /// Fail motors (or restore them with an empty set): failed motors stop at once.
    pub fn set_fault_set(&mut self, fault_set: FaultSet) -> Result<(), ModelError> {
        self.dynamics = Dynamics::new(self.dynamics.frame().clone(), fault_set)?;
        self.motor_u = fault_set.apply(&self.motor_u);
        Ok(())
    }

    /// Replace the state (e.g. a reset), validated.
    pub fn set_state(&mut self, state: State) -> Result<(), ModelError> {
        state.validate()?;
        self.state = state.to_vector();
        Ok(())
    }

    /// Advance by `h` seconds holding the command `u_cmd` (rpm²). The command is
    /// clamped to `[u_min, u_max]`, failed motors give nothing, and with a motor
    /// time constant τ > 0 the motors follow `u̇ = (u_cmd − u)/τ` exactly within the step.
    ///
    /// Refuses to step from a state with θ at ±π/2 (3.19) or a non-finite state.
    pub fn step(&mut self, h: f64, u_cmd: &MotorVector) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "step".into(),
                reason: format!("must be a positive finite time, got {h}"),
            });
        }
        check_theta(self.state[1])?;
        let target = self.dynamics.motor_inputs(u_cmd);
        let tau = self.dynamics.frame().params().motor_time_constant;
        let d = &self.dynamics;
        let w = self.wrench;
        let next = if tau > 0.0 {
            let u0 = self.motor_u;
            let motor_at = |c: f64| target + (u0 - target) * (-c * h / tau).exp();
            let (u_half, u_end) = (motor_at(0.5), motor_at(1.0));
            let s = rk4_step(&self.state, h, |c, s| {
                let u = if c == 0.0 {
                    u0
                } else if c < 1.0 {
                    u_half
                } else {
                    u_end
                };
                d.rhs(s, &u, &w)
            });
            self.motor_u = u_end;
            s
        } else {
            self.motor_u = target;
            rk4_step(&self.state, h, |_, s| d.rhs(s, &target, &w))
        };
        if next.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NotFinite {
                what: "state after step",
                value: f64::NAN,
            });
        }
        // θ may not cross ±π/2 within a step either (3.19): past it the
        // Euler angles no longer describe the attitude
        if next[1].abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(ModelError::SingularAttitude { theta: next[1] });
        }
        check_theta(next[1])?;
        self.state = next;
        self.time += h;
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::{Frame, FrameKind};

    fn tumbling(h: f64, t_end: f64) -> (f64, f64, f64) {
        let mut p = Frame::thesis(FrameKind::Octo).params().to_owned();
        p.g = 0.0;
        let frame = Frame::with_params(FrameKind::Octo, p).unwrap();
        let d = Dynamics::new(frame, FaultSet::none(FrameKind::Octo)).unwrap();
        // spin about the body's third axis with a small wobble, |θ| stays far from π/2
        let s0 = State {
            x: [0.1, 0.05, -0.08],
            xdot: [6.0, 0.4, -0.3],
            r: [0.0, 0.0, 0.0],
            rdot: [0.0; 3],
        };
        let mut plant = Plant::new(d.clone(), s0, MotorVector::zeros()).unwrap();
        let e0 = d.rotational_energy(plant.state_vector());
        let h0 = d.angular_momentum(plant.state_vector());
        let mut max_theta: f64 = 0.0;
        let n = (t_end / h).round() as usize;
        for _ in 0..n {
            plant.step(h, &MotorVector::zeros()).unwrap();
            max_theta = max_theta.max(plant.state_vector()[1].abs());
        }
        let e = d.rotational_energy(plant.state_vector());
        let hm = d.angular_momentum(plant.state_vector());
        ((e - e0).abs() / e0, (hm - h0).norm() / h0.norm(), max_theta)
    }

    #[test]
    fn torque_free_tumbling_conserves_energy_and_angular_momentum() {
        let (de, dh, max_theta) = tumbling(1e-4, 10.0);
        assert!(max_theta < 0.5, "θ went to {max_theta}");
        assert!(de < 1e-9, "energy drift {de}");
        assert!(dh < 1e-9, "angular momentum drift {dh}");
        // and the drift is real integration error: a coarse step shows it
        let (de_coarse, _, _) = tumbling(2e-2, 10.0);
        assert!(de_coarse > de);
    }

    #[test]
    fn free_fall_is_exact_and_motor_lag_follows_exponential() {
        let frame = Frame::thesis(FrameKind::Quad)
            .with_motor_time_constant(0.05)
            .unwrap();
        let d = Dynamics::new(frame, FaultSet::none(FrameKind::Quad)).unwrap();
        let mut p = Plant::new(
            d,
            State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
            MotorVector::zeros(),
        )
        .unwrap();
        let cmd = MotorVector::from_fn(|j, _| if j < 4 { 1.0e7 } else { 0.0 });
        for _ in 0..50 {
            p.step(1e-3, &cmd).unwrap();
        }
        let expected = 1.0e7 * (1.0 - (-1.0f64).exp());
        assert!((p.motor_u()[0] - expected).abs() < 1e-6 * expected);

        let d = Dynamics::new(
            Frame::thesis(FrameKind::Quad),
            FaultSet::none(FrameKind::Quad),
        )
        .unwrap();
        let mut p = Plant::new(
            d,
            State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
            MotorVector::zeros(),
        )
        .unwrap();
        for _ in 0..1000 {
            p.step(1e-3, &MotorVector::zeros()).unwrap();
        }
        let z = p.state().r[2];
        assert!((z - (3.0 - 0.5 * crate::frame::G)).abs() < 1e-9, "{z}");
    }

    #[test]
    fn bad_steps_are_refused_without_losing_state() {
        let d = Dynamics::new(
            Frame::thesis(FrameKind::Quad),
            FaultSet::none(FrameKind::Quad),
        )
        .unwrap();
        let mut p = Plant::new(
            d,
            State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
            MotorVector::zeros(),
        )
        .unwrap();
        let before = p.state();
        assert!(p.step(f64::NAN, &MotorVector::zeros()).is_err());
        assert!(p.step(-1.0, &MotorVector::zeros()).is_err());
        assert_eq!(p.state(), before);
        assert!(Plant::new(
            p.dynamics().clone(),
            State::at_rest([0.0, std::f64::consts::FRAC_PI_2, 0.0], [0.0; 3]),
            MotorVector::zeros()
        )
        .is_err());
    }
}
