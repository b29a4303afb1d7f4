//! Fixed-step RK4 over all 12 states together, with the motors as a
//! zero-order hold and an optional first-order motor lag, and the ground.
//!
//! The ground (beyond the thesis, which flies in free space) is the plane
//! r3 = 0 of the inertial frame, e3 up: a unilateral contact. A step that
//! would take the vehicle below it ends on it instead: the vertical speed at
//! the crossing is the impact speed (no bounce), the vertical velocity is
//! zeroed. While resting, the vehicle stays at r3 = 0 with its tilt held by the
//! legs (no tipping-over model), horizontal motion and yaw are braked by
//! Coulomb friction `μ N` (N the normal force, the weight less the thrust's
//! vertical part), and it is released as soon as the free vertical
//! acceleration is positive (thrust exceeds weight).
//!
//! The attitude is integrated in the thesis's Euler-angle chart wherever it is
//! regular and in a unit quaternion within a margin of θ = ±π/2
//! ([`crate::chart`]); `state` is then the chart's Euler view.
//!
//! (The thesis integrated rotation and translation in two MATLAB ode45 runs and
//! interpolated between them; one step over all 12 states needs no interpolation.)

use crate::chart::{self, AttitudeChart, BodyVector};
use multirotor_thesis::dynamics::{check_theta, Dynamics, MotorOutput, State, StateVector, Wrench};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::{MotorVector, MAX_MOTORS};
use multirotor_thesis::partial::PartialFaults;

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

/// The ground plane r3 = 0 and its friction.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Ground {
    /// Coulomb friction coefficient μ between the legs and the ground.
    pub friction: f64,
}

impl Default for Ground {
    /// μ = 0.5 (rubber-tipped legs on grass or concrete are 0.4–0.8).
    fn default() -> Self {
        Ground { friction: 0.5 }
    }
}

/// A touchdown: when, how fast, at what tilt.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Touchdown {
    /// Simulated time of the crossing (s).
    pub time: f64,
    /// Vertical speed at the crossing (m/s, ≥ 0).
    pub impact_speed: f64,
    /// Horizontal speed at the crossing (m/s).
    pub horizontal_speed: f64,
    /// Tilt of body E3 from the vertical, acos(cos θ cos φ) (rad).
    pub tilt: f64,
}

/// Every state is finite (any angles: the chart takes care of θ = ±π/2).
fn finite_state(state: &State) -> Result<(), ModelError> {
    for (i, v) in state.to_vector().iter().enumerate() {
        multirotor_thesis::error::finite(multirotor_thesis::dynamics::STATE_NAMES[i], *v)?;
    }
    Ok(())
}

/// Height (m) a vehicle must have risen after a lift-off for its next contact
/// to count as a new touchdown (contact chatter at thrust ≈ weight does not).
pub const HOP_HEIGHT: f64 = 0.01;

/// The simulated vehicle: dynamics, state, the motors' actual inputs and time.
#[derive(Debug, Clone)]
pub struct Plant {
    dynamics: Dynamics,
    state: StateVector,
    /// What the motors actually produce now (rpm²), after faults, limits and lag.
    motor_u: MotorVector,
    wrench: Wrench,
    time: f64,
    /// None: free space, as in the thesis.
    ground: Option<Ground>,
    on_ground: bool,
    /// Highest r3 since the last lift-off (m).
    hop: f64,
    last_touchdown: Option<Touchdown>,
    touchdowns: u32,
    /// The mean wind (m/s, inertial) and its turbulence, if any.
    mean_wind: [f64; 3],
    turbulence: Option<crate::wind::Dryden>,
    /// Discrete gusts on top of the wind ([`crate::wind::Gust`]).
    gusts: Vec<crate::wind::Gust>,
    /// The chart the attitude is integrated in ([`crate::chart`]).
    chart: AttitudeChart,
    /// The quaternion chart's state (valid when `chart` is `Quaternion`).
    body: BodyVector,
    /// Leave the Euler chart near θ = ±π/2 (false: refuse the step there, the
    /// thesis's chart alone).
    switching: bool,
    /// The true fault set: the dynamics' own, less the motors still spinning down.
    fault_set: FaultSet,
    /// Partial faults of the truth ([`multirotor_thesis::partial`]).
    partial: PartialFaults,
    /// How a failed motor spins down ([`Plant::with_failed_motor_time_constant`]; 0: it stops at once).
    failed_motor_time_constant: f64,
    /// Failed motors still turning down (bit j = motor j+1): their columns are in the dynamics.
    spinning_down: u16,
    /// The last (θ, cos θ) taken ([`Plant::cos_theta`]): a step's end is the next one's start.
    cos_memo: (f64, f64),
    /// The motors at the end of the last lagged Euler step and their output
    /// (the next step's start); cleared when the dynamics are rebuilt.
    end_output: Option<(MotorVector, MotorOutput)>,
    /// `(h, τ, e^(−h/2τ), e^(−h/τ))` of the last lagged step.
    lag_memo: (f64, f64, f64, f64),
}

/// Every component the same bits.
fn bitwise_eq(a: &MotorVector, b: &MotorVector) -> bool {
    a.iter()
        .zip(b.iter())
        .all(|(x, y)| x.to_bits() == y.to_bits())
}

/// The time (s) an unpowered rotor of the thesis's vehicles takes from its
/// hover speed to half of it (docs/partial_faults.md): `τ = I_r / (k_M ω_h)`
/// with the rotor's inertia `I_r` and its drag moment `k_M ω²` (the same
/// coefficient as the reaction moment of (3.32)–(3.38), in SI units).
pub const PHYSICAL_FAILED_MOTOR_TIME_CONSTANT: f64 = 0.15;

impl Plant {
    /// A plant at `state`, motors at `motor_u` (clamped, failed ones zero).
    ///
    /// Any finite angles are taken: a state whose θ is outside (−π/2, π/2) or
    /// within the margin of ±π/2 is the same rotation and body rates in the
    /// chart that describes it ([`crate::chart`]).
    pub fn new(dynamics: Dynamics, state: State, motor_u: MotorVector) -> Result<Self, ModelError> {
        finite_state(&state)?;
        let motor_u = dynamics.motor_inputs(&motor_u);
        let mut plant = Plant {
            state: state.to_vector(),
            motor_u,
            wrench: Wrench::default(),
            time: 0.0,
            ground: None,
            on_ground: false,
            hop: f64::INFINITY,
            last_touchdown: None,
            touchdowns: 0,
            mean_wind: [0.0; 3],
            turbulence: None,
            gusts: Vec::new(),
            chart: AttitudeChart::Euler,
            body: BodyVector::zeros(),
            switching: true,
            fault_set: *dynamics.fault_set(),
            partial: PartialFaults::none(),
            failed_motor_time_constant: 0.0,
            spinning_down: 0,
            cos_memo: (0.0, 1.0),
            end_output: None,
            lag_memo: (0.0, 0.0, 1.0, 1.0),
            dynamics,
        };
        plant.place(state.to_vector());
        Ok(plant)
    }

    /// A plant at attitude `q` (unit quaternion `[w, x, y, z]`, body → inertial,
    /// normalized here) with body rates `omega` (rad/s), position `r` and
    /// velocity `rdot`, in the chart that describes it.
    pub fn from_body(
        dynamics: Dynamics,
        q: [f64; 4],
        omega: [f64; 3],
        r: [f64; 3],
        rdot: [f64; 3],
        motor_u: MotorVector,
    ) -> Result<Self, ModelError> {
        let mut b = BodyVector::zeros();
        let n = (q[0] * q[0] + q[1] * q[1] + q[2] * q[2] + q[3] * q[3]).sqrt();
        if !(n.is_finite() && n > 1e-6) {
            return Err(ModelError::InvalidParameter {
                name: "attitude quaternion".into(),
                reason: format!("must be finite and non-zero, got {q:?}"),
            });
        }
        for k in 0..4 {
            b[k] = q[k] / n;
        }
        for k in 0..3 {
            b[4 + k] = omega[k];
            b[7 + k] = r[k];
            b[10 + k] = rdot[k];
        }
        let s = chart::body_to_euler(&b, (0.0, 0.0));
        let mut plant = Plant::new(dynamics, State::from_vector(&s), motor_u)?;
        // the exact rates (the Euler view clamps cos θ)
        plant.place_body(b);
        Ok(plant)
    }

    /// Refuse to leave the Euler chart (the thesis's alone: a step that
    /// reaches θ = ±π/2 is refused), or allow it (the default).
    pub fn with_chart_switching(mut self, on: bool) -> Self {
        self.switching = on;
        self
    }

    /// The chart the attitude is integrated in now.
    pub fn attitude_chart(&self) -> AttitudeChart {
        self.chart
    }

    /// The attitude as a unit quaternion `[w, x, y, z]` (body → inertial), `w ≥ 0`, exact in either chart.
    pub fn orientation(&self) -> [f64; 4] {
        let q = match self.chart {
            AttitudeChart::Euler => multirotor_thesis::kinematics::attitude_quaternion(&[
                self.state[0],
                self.state[1],
                self.state[2],
            ]),
            AttitudeChart::Quaternion => [self.body[0], self.body[1], self.body[2], self.body[3]],
        };
        if q[0] < 0.0 {
            [-q[0], -q[1], -q[2], -q[3]]
        } else {
            q
        }
    }

    /// The body rates `Ω = (p, q, r)` (rad/s), exact in either chart.
    pub fn body_rates(&self) -> [f64; 3] {
        match self.chart {
            AttitudeChart::Euler => multirotor_thesis::kinematics::body_rates(
                &[self.state[0], self.state[1], self.state[2]],
                &[self.state[3], self.state[4], self.state[5]],
            ),
            AttitudeChart::Quaternion => [self.body[4], self.body[5], self.body[6]],
        }
    }

    /// The rotation B (body → inertial) now.
    pub fn rotation(&self) -> nalgebra::Matrix3<f64> {
        match self.chart {
            AttitudeChart::Euler => multirotor_thesis::kinematics::b_matrix(
                &nalgebra::Vector3::new(self.state[0], self.state[1], self.state[2]),
            ),
            AttitudeChart::Quaternion => chart::rotation(&self.orientation()),
        }
    }

    /// `B₃₃`, the cosine of the tilt of body E3 from the vertical: the same
    /// value as `rotation()[(2, 2)]`, for two cosines (one of them usually
    /// remembered from the step).
    pub fn vertical_cos(&self) -> f64 {
        match self.chart {
            AttitudeChart::Euler => {
                let theta = self.state[1];
                let ct = if self.cos_memo.0.to_bits() == theta.to_bits() {
                    self.cos_memo.1
                } else {
                    theta.cos()
                };
                ct * self.state[2].cos()
            }
            AttitudeChart::Quaternion => {
                let (x, y) = (self.body[1], self.body[2]);
                1.0 - 2.0 * (x * x + y * y)
            }
        }
    }

    /// What the upset-recovery law sees of the plant ([`multirotor_control::recovery::Upset`]):
    /// the exact rotation and body rates in either chart, ψ of the Euler
    /// view, the altitude and its rate.
    pub fn upset(&self) -> multirotor_control::recovery::Upset {
        let s = self.state_vector();
        let (rotation, body_rates) = match self.chart {
            AttitudeChart::Euler => multirotor_thesis::kinematics::rotation_and_body_rates(
                &[s[0], s[1], s[2]],
                &[s[3], s[4], s[5]],
            ),
            AttitudeChart::Quaternion => (self.rotation(), self.body_rates()),
        };
        multirotor_control::recovery::Upset {
            rotation,
            body_rates: nalgebra::Vector3::from(body_rates),
            psi: s[0],
            r3: s[8],
            r3dot: s[11],
        }
    }

    /// Put the vehicle at a 12-state in whichever chart describes it: the
    /// Euler chart when θ is in (−π/2, π/2) with |cos θ| ≥ the margin (or
    /// switching is off), else the quaternion of the same rotation and body rates.
    fn place(&mut self, s: StateVector) {
        let regular = s[1].abs() < std::f64::consts::FRAC_PI_2 && s[1].cos() >= chart::COS_ENTER;
        if regular || !self.switching {
            self.chart = AttitudeChart::Euler;
            self.state = s;
        } else {
            self.place_body(chart::euler_to_body(&s));
        }
    }

    /// Put the vehicle at a quaternion-chart state (its Euler view in `state`),
    /// back in the Euler chart if it is regular beyond the exit margin.
    fn place_body(&mut self, b: BodyVector) {
        let view = chart::body_to_euler(&b, (self.state[0], self.state[2]));
        if view[1].cos() > chart::COS_EXIT {
            self.chart = AttitudeChart::Euler;
        } else {
            self.chart = AttitudeChart::Quaternion;
            self.body = b;
        }
        self.state = view;
    }

    /// With the ground at r3 = 0 (None: free space, as in the thesis). A
    /// start below the ground is refused.
    pub fn with_ground(mut self, ground: Option<Ground>) -> Result<Self, ModelError> {
        if let Some(g) = &ground {
            if !(g.friction.is_finite() && g.friction >= 0.0) {
                return Err(ModelError::InvalidParameter {
                    name: "ground friction".into(),
                    reason: format!("must be finite and ≥ 0, got {}", g.friction),
                });
            }
            if self.state[8] < 0.0 {
                return Err(ModelError::InvalidParameter {
                    name: "initial position".into(),
                    reason: format!("r3 = {} m is below the ground (r3 = 0)", self.state[8]),
                });
            }
        }
        self.ground = ground;
        self.on_ground = false;
        Ok(self)
    }
    pub fn ground(&self) -> Option<Ground> {
        self.ground
    }
    /// Resting on the ground now.
    pub fn on_ground(&self) -> bool {
        self.on_ground
    }
    /// The last touchdown, if any.
    pub fn last_touchdown(&self) -> Option<Touchdown> {
        self.last_touchdown
    }
    /// How many touchdowns so far (a change means a new one).
    pub fn touchdowns(&self) -> u32 {
        self.touchdowns
    }
    /// Set a constant wind (m/s, inertial): drag acts on the velocity relative to it.
    pub fn set_wind(&mut self, wind: [f64; 3]) -> Result<(), ModelError> {
        self.dynamics.set_wind(wind)?;
        self.mean_wind = wind;
        self.turbulence = None;
        Ok(())
    }
    /// A mean wind with seeded Dryden turbulence at the vehicle's altitude
    /// ([`crate::wind::Dryden`]); a new gust is drawn every step.
    pub fn set_turbulent_wind(&mut self, mean: [f64; 3], seed: u64) -> Result<(), ModelError> {
        self.set_turbulent_wind_of(mean, None, seed)
    }
    /// [`Plant::set_turbulent_wind`] of an intensity (None: W20 = the mean wind's speed).
    pub fn set_turbulent_wind_of(
        &mut self,
        mean: [f64; 3],
        intensity: Option<crate::wind::Turbulence>,
        seed: u64,
    ) -> Result<(), ModelError> {
        let d = crate::wind::Dryden::with_intensity(mean, self.state[8], intensity, seed)?;
        self.dynamics.set_wind(mean)?;
        self.mean_wind = mean;
        self.turbulence = Some(d);
        Ok(())
    }
    /// Add a discrete gust (validated) on top of the wind.
    pub fn add_gust(&mut self, g: crate::wind::Gust) -> Result<(), ModelError> {
        g.validate()?;
        self.gusts.push(g);
        Ok(())
    }
    /// The air's velocity now (m/s, inertial): mean wind plus the current gust.
    pub fn wind(&self) -> [f64; 3] {
        self.dynamics.wind()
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
            multirotor_thesis::error::finite("disturbance", *v)?;
        }
        self.wrench = wrench;
        Ok(())
    }

    /// Fail motors (or restore them with an empty set): failed motors stop
    /// at once, or spin down ([`Plant::with_failed_motor_time_constant`]).
    /// Partial faults of a motor that now fails are dropped.
    pub fn set_fault_set(&mut self, fault_set: FaultSet) -> Result<(), ModelError> {
        fault_set.check_frame(self.dynamics.frame().kind())?;
        let newly = fault_set.mask() & !self.fault_set.mask();
        // motors that keep turning down: newly failed while turning, or still turning down
        let mut spinning = 0u16;
        if self.failed_motor_time_constant > 0.0 {
            for j in 0..self.dynamics.frame().motors() {
                let bit = 1u16 << j;
                if fault_set.mask() & bit != 0
                    && (newly & bit != 0 || self.spinning_down & bit != 0)
                    && self.motor_u[j] > 0.0
                {
                    spinning |= bit;
                }
            }
        }
        let partial = self.partial_without(&fault_set)?;
        self.fault_set = fault_set;
        self.spinning_down = spinning;
        self.partial = partial;
        self.rebuild()?;
        let mut u = fault_set.apply(&self.motor_u);
        for j in 0..MAX_MOTORS {
            if spinning & (1 << j) != 0 {
                u[j] = self.motor_u[j];
            }
        }
        self.motor_u = u;
        Ok(())
    }

    /// Partial faults of the truth ([`multirotor_thesis::partial`], validated
    /// against the frame and the fault set): a degraded motor gives η of its
    /// thrust and moment from now on, a stuck one its speed whatever it is
    /// commanded (through the motor lag). Replaces any earlier ones.
    pub fn set_partial_faults(&mut self, partial: PartialFaults) -> Result<(), ModelError> {
        self.partial = partial;
        self.rebuild()
    }

    /// The true fault set (the dynamics' own less the motors spinning down).
    pub fn fault_set(&self) -> FaultSet {
        self.fault_set
    }
    /// The true partial faults.
    pub fn partial_faults(&self) -> &PartialFaults {
        &self.partial
    }

    /// Failed motors spin down instead of stopping at once: an unpowered
    /// rotor slowed by its drag moment, `I_r ω̇ = −k_M ω²`, so
    /// `ω(t) = ω0 / (1 + t ω0 / (τ ω_h))` with τ the time from the intact
    /// frame's hover speed ω_h to half of it
    /// ([`PHYSICAL_FAILED_MOTOR_TIME_CONSTANT`]); 0 (the default) stops them
    /// at once, as the thesis.
    pub fn with_failed_motor_time_constant(mut self, tau: f64) -> Result<Self, ModelError> {
        if !(tau.is_finite() && (0.0..=60.0).contains(&tau)) {
            return Err(ModelError::InvalidParameter {
                name: "failed_motor_time_constant".into(),
                reason: format!("must be within [0, 60] s, got {tau}"),
            });
        }
        self.failed_motor_time_constant = tau;
        Ok(self)
    }

    fn partial_without(&self, fault_set: &FaultSet) -> Result<PartialFaults, ModelError> {
        let frame = self.dynamics.frame();
        let keep = |m: u8| !fault_set.is_failed(m as usize - 1);
        let d: Vec<(u32, f64)> = self
            .partial
            .degraded()
            .iter()
            .filter(|x| keep(x.0))
            .map(|&(m, e)| (m as u32, e))
            .collect();
        let st: Vec<(u32, f64)> = self
            .partial
            .stuck()
            .iter()
            .filter(|x| keep(x.0))
            .map(|&(m, r)| (m as u32, r))
            .collect();
        PartialFaults::new(frame, fault_set, &d, &st)
    }

    /// The dynamics of the true fault set (less the motors spinning down),
    /// the truth's factors, the partial faults and the wind.
    fn rebuild(&mut self) -> Result<(), ModelError> {
        let wind = self.dynamics.wind();
        let (motor_scale, cog) = self.dynamics.truth();
        let columns = FaultSet::from_mask(
            self.fault_set.kind(),
            self.fault_set.mask() & !self.spinning_down,
        )?;
        let mut d = Dynamics::new(self.dynamics.frame().clone(), columns)?
            .with_truth(motor_scale, cog)
            .with_partial_faults(&self.partial);
        d.set_wind(wind)?;
        self.dynamics = d;
        self.end_output = None;
        Ok(())
    }

    /// Replace the state (e.g. a reset), validated.
    pub fn set_state(&mut self, state: State) -> Result<(), ModelError> {
        finite_state(&state)?;
        if self.ground.is_some() && state.r[2] < 0.0 {
            return Err(ModelError::InvalidParameter {
                name: "state".into(),
                reason: format!("r3 = {} m is below the ground (r3 = 0)", state.r[2]),
            });
        }
        self.place(state.to_vector());
        self.on_ground = false;
        self.hop = f64::INFINITY;
        Ok(())
    }

    /// Advance by `h` seconds holding the command `u_cmd` (rpm²). The command is
    /// clamped to `[u_min, u_max]`, failed motors give nothing, and with a motor
    /// time constant τ > 0 the motors follow `u̇ = (u_cmd − u)/τ` exactly within the step.
    ///
    /// Within the margin of θ = ±π/2, and where one step would turn ψ, φ by
    /// more than [`chart::MAX_EULER_TURN`], the step is taken in the quaternion
    /// chart ([`crate::chart`]); with chart switching off a state with θ at
    /// ±π/2 (3.19) is refused. A non-finite result is refused.
    pub fn step(&mut self, h: f64, u_cmd: &MotorVector) -> Result<(), ModelError> {
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "step".into(),
                reason: format!("must be a positive finite time, got {h}"),
            });
        }
        if !self.switching {
            check_theta(self.state[1])?;
        }
        if self.turbulence.is_some() || !self.gusts.is_empty() {
            let mut w = self.mean_wind;
            if let Some(t) = &mut self.turbulence {
                let g = t.step(h);
                for i in 0..3 {
                    w[i] += g[i];
                }
            }
            for gust in &self.gusts {
                let g = gust.at(self.time);
                for i in 0..3 {
                    w[i] += g[i];
                }
            }
            self.dynamics.set_wind(w)?;
        }
        let prev = self.state;
        let target = self.dynamics.motor_inputs(u_cmd);
        let tau = self.dynamics.frame().params().motor_time_constant;
        let u0 = self.motor_u;
        let spinning = self.spinning_down;
        // a failed motor spinning down: u = ω² with ω = ω0 / (1 + t ω0 / (τ_f ω_h))
        let rate = if spinning != 0 {
            1.0 / (self.failed_motor_time_constant * self.dynamics.frame().hover_u().sqrt())
        } else {
            0.0
        };
        // the lag's decay over half and the whole step, remembered for (h, τ)
        if tau > 0.0
            && (self.lag_memo.0.to_bits(), self.lag_memo.1.to_bits())
                != (h.to_bits(), tau.to_bits())
        {
            self.lag_memo = (h, tau, (-0.5 * h / tau).exp(), (-h / tau).exp());
        }
        let (_, _, decay_half, decay_full) = self.lag_memo;
        let motor_at = |c: f64| {
            let mut u = if tau > 0.0 {
                let decay = if c == 0.5 {
                    decay_half
                } else if c == 1.0 {
                    decay_full
                } else {
                    (-c * h / tau).exp()
                };
                target + (u0 - target) * decay
            } else {
                target
            };
            if spinning != 0 {
                for j in 0..MAX_MOTORS {
                    if spinning & (1 << j) != 0 {
                        let w0 = u0[j].max(0.0).sqrt();
                        let w = w0 / (1.0 + c * h * w0 * rate);
                        u[j] = w * w;
                    }
                }
            }
            u
        };
        let tau = if spinning != 0 {
            tau.max(f64::MIN_POSITIVE)
        } else {
            tau
        };
        // the motors at the end of the step
        let u_end = motor_at(1.0);
        let turn_ok = |cos_theta: f64, omega: [f64; 3], fraction: f64| {
            chart::euler_turn_within(
                cos_theta,
                nalgebra::Vector3::from(omega).norm(),
                h,
                fraction,
            )
        };
        let cos_prev = self.cos_theta(prev[1]);
        if self.switching && self.chart == AttitudeChart::Euler && {
            // |Ω| = |E(η) ẋ| ≤ |ψ̇| + |θ̇| + |φ̇| (the columns of E are unit
            // vectors, (2.15)): the exact rates only when that bound is too large
            let bound = prev[3].abs() + prev[4].abs() + prev[5].abs();
            cos_prev < chart::COS_ENTER
                || (!chart::euler_turn_within(cos_prev, bound, h, 1.0)
                    && !turn_ok(cos_prev, self.body_rates(), 1.0))
        } {
            self.body = chart::euler_to_body(&prev);
            self.chart = AttitudeChart::Quaternion;
        }
        let d = &self.dynamics;
        let w = self.wrench;
        let mut end_output = None;
        let mut next = match self.chart {
            AttitudeChart::Euler => {
                // the motors' output once for each input the stages hold
                let next = if tau > 0.0 {
                    // the motors at this step's start are the last step's end
                    let start = match &self.end_output {
                        Some((u, m)) if bitwise_eq(u, &u0) => *m,
                        _ => d.motor_output(&u0),
                    };
                    let half = d.motor_output(&motor_at(0.5));
                    let end = d.motor_output(&u_end);
                    end_output = Some((u_end, end));
                    rk4_step(&prev, h, |c, s| {
                        let m = if c == 0.0 {
                            &start
                        } else if c < 1.0 {
                            &half
                        } else {
                            &end
                        };
                        d.rhs_of(s, m, &w)
                    })
                } else {
                    let m = d.motor_output(&target);
                    rk4_step(&prev, h, |_, s| d.rhs_of(s, &m, &w))
                };
                // θ may not cross ±π/2 within a step (3.19): past it the
                // Euler angles no longer describe the attitude
                let cos_next = self.cos_theta(next[1]);
                let crossed = next[1].abs() >= std::f64::consts::FRAC_PI_2
                    || cos_next < multirotor_thesis::dynamics::MIN_COS_THETA;
                if crossed && self.switching {
                    // take the step again in the quaternion chart
                    self.body = chart::euler_to_body(&prev);
                    self.chart = AttitudeChart::Quaternion;
                    self.quaternion_step(h, &motor_at, &prev)?
                } else {
                    if next.iter().any(|v| !v.is_finite()) {
                        return Err(ModelError::NotFinite {
                            what: "state after step",
                            value: f64::NAN,
                        });
                    }
                    if next[1].abs() >= std::f64::consts::FRAC_PI_2 {
                        return Err(ModelError::SingularAttitude { theta: next[1] });
                    }
                    // check_theta(next[1]) with the cosine just taken
                    if cos_next.abs() < multirotor_thesis::dynamics::MIN_COS_THETA {
                        return Err(ModelError::SingularAttitude { theta: next[1] });
                    }
                    next
                }
            }
            AttitudeChart::Quaternion => self.quaternion_step(h, &motor_at, &prev)?,
        };
        self.motor_u = u_end;
        self.end_output = end_output;
        if let Some(g) = self.ground {
            self.contact(g, &prev, &mut next, h);
            if self.chart == AttitudeChart::Quaternion {
                if self.on_ground {
                    // the legs hold the tilt: the contact's Euler state is the truth
                    self.body = chart::euler_to_body(&next);
                } else {
                    for k in 0..6 {
                        self.body[7 + k] = next[6 + k];
                    }
                }
            }
        }
        self.state = next;
        if self.chart == AttitudeChart::Quaternion
            && self.cos_theta(next[1]) > chart::COS_EXIT
            && turn_ok(
                self.cos_theta(next[1]),
                [self.body[4], self.body[5], self.body[6]],
                0.5,
            )
        {
            // regular again: back to the thesis's chart (exact rates there)
            self.chart = AttitudeChart::Euler;
        }
        self.time += h;
        Ok(())
    }

    /// `cos θ`, remembered for the last θ asked (a step's end state is the
    /// next step's start: one cosine a step instead of three).
    #[inline]
    fn cos_theta(&mut self, theta: f64) -> f64 {
        if self.cos_memo.0.to_bits() != theta.to_bits() {
            self.cos_memo = (theta, theta.cos());
        }
        self.cos_memo.1
    }

    /// One RK4 step of the quaternion chart from `self.body`; returns the
    /// Euler view (ψ, φ on the branch nearest `prev`'s).
    fn quaternion_step(
        &mut self,
        h: f64,
        motor_at: &impl Fn(f64) -> MotorVector,
        prev: &StateVector,
    ) -> Result<StateVector, ModelError> {
        let b = chart::rk4_body(&self.dynamics, &self.body, h, motor_at, &self.wrench);
        if b.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NotFinite {
                what: "state after step",
                value: f64::NAN,
            });
        }
        self.body = b;
        Ok(chart::body_to_euler(&b, (prev[0], prev[2])))
    }

    /// The ground contact after a free step from `prev` to `next` (module docs).
    fn contact(&mut self, g: Ground, prev: &StateVector, next: &mut StateVector, h: f64) {
        if !self.on_ground {
            self.hop = self.hop.max(next[8]);
            if next[8] >= 0.0 {
                // in the air: nothing to do (and no fifth right-hand side)
                return;
            }
        }
        // free vertical acceleration at the new state with the motors as they are now
        let a = self.dynamics.rhs(next, &self.motor_u, &self.wrench);
        if self.on_ground {
            if a[11] > 0.0 && next[8] >= 0.0 {
                // thrust exceeds weight: released
                self.on_ground = false;
                self.hop = next[8].max(0.0);
                next[8] = next[8].max(0.0);
                return;
            }
            self.rest(g, prev, next, h, a[11]);
            return;
        }
        // crossing: interpolate the speed at r3 = 0
        let f = if prev[8] > next[8] {
            (prev[8] / (prev[8] - next[8])).clamp(0.0, 1.0)
        } else {
            1.0
        };
        let vz = prev[11] + f * (next[11] - prev[11]);
        let vx = prev[9] + f * (next[9] - prev[9]);
        let vy = prev[10] + f * (next[10] - prev[10]);
        let td = Touchdown {
            time: self.time + f * h,
            impact_speed: (-vz).max(0.0),
            horizontal_speed: vx.hypot(vy),
            tilt: (next[1].cos() * next[2].cos()).clamp(-1.0, 1.0).acos(),
        };
        if self.hop > HOP_HEIGHT || self.last_touchdown.is_none() {
            self.last_touchdown = Some(td);
            self.touchdowns += 1;
        }
        self.on_ground = true;
        self.rest(g, prev, next, h, a[11].min(0.0));
    }

    /// Resting: r3 = 0, no vertical speed, tilt held, friction on the rest.
    fn rest(&self, g: Ground, prev: &StateVector, next: &mut StateVector, h: f64, a_z: f64) {
        next[8] = 0.0;
        next[11] = 0.0;
        // the legs hold the tilt
        next[1] = prev[1];
        next[2] = prev[2];
        next[4] = 0.0;
        next[5] = 0.0;
        // Coulomb friction μ N with N = m (−a_z)
        let brake = g.friction * (-a_z).max(0.0) * h;
        let (vx, vy) = (next[9], next[10]);
        let v = vx.hypot(vy);
        if v <= brake {
            next[9] = 0.0;
            next[10] = 0.0;
        } else {
            next[9] -= brake * vx / v;
            next[10] -= brake * vy / v;
        }
        // yaw: friction torque μ N ℓ about the vertical
        let p = self.dynamics.frame().params();
        let yaw_brake = brake * p.mass * p.arm / p.inertia[2];
        if next[3].abs() <= yaw_brake {
            next[3] = 0.0;
        } else {
            next[3] -= yaw_brake * next[3].signum();
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_thesis::frame::{Frame, FrameKind};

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
        assert!(
            (z - (3.0 - 0.5 * multirotor_thesis::frame::G)).abs() < 1e-9,
            "{z}"
        );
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
            State::at_rest([0.0, f64::NAN, 0.0], [0.0; 3]),
            MotorVector::zeros()
        )
        .is_err());
        // θ = π/2 is a rotation like any other: taken in the quaternion chart
        let side = Plant::new(
            p.dynamics().clone(),
            State::at_rest([0.0, std::f64::consts::FRAC_PI_2, 0.0], [0.0; 3]),
            MotorVector::zeros(),
        )
        .unwrap();
        assert_eq!(side.attitude_chart(), AttitudeChart::Quaternion);
        // the thesis's chart alone refuses to step from it
        let mut thesis_only = side.with_chart_switching(false);
        assert!(matches!(
            thesis_only.step(1e-3, &MotorVector::zeros()),
            Err(ModelError::SingularAttitude { .. })
        ));
    }
}
