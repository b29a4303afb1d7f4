//! The ROS 2 node `stabilizer_node`: around the operating point of each new
//! allocation it linearizes the plant ((6.1)–(6.7): F, G), checks
//! controllability (Theorem 7), designs K (pole placement or LQR), and on
//! every plant state commands `u = u_op + δu`, `δu = −K δX` kept within the
//! motor limits (Theorem 8, [`multirotor_model::FeedbackLaw::command`]).
//!
//! | topic | type | |
//! |---|---|---|
//! | `allocation` | `multirotor_msgs/Allocation` | subscribed (latched): a new frame, fault set or flight state recomputes F, G, K |
//! | `state` | `multirotor_msgs/MultirotorState` | subscribed: each one is answered by one `motor_command` with the same stamp |
//! | `motor_command` | `multirotor_msgs/MotorSpeeds` | published: rpm, length 2p |
//! | `stabilizer/status` | `multirotor_msgs/StabilizerStatus` | on every new allocation, parameter change and change of `saturated`, and every `status_period` s |
//!
//! The allocation is solved again here from the frame, fault set and
//! flight state the message carries (the allocation is deterministic; the
//! model's operating point needs the solved system), with this node's
//! `u_min`/`u_max`; a mismatch with the message's `u` is logged.
//!
//! Altitude reference (with `altitude_hold`): the altitude r3(t0) of the
//! first state after the current flight state took effect, then
//! `r3_ref = r3(t0) + ½ c (t − t0)²`, `ṙ3_ref = c (t − t0)`. A new fault set
//! with the same flight state keeps the reference (as `plant_node simulate`).
//!
//! Without a law (`active` false: the feed-forward alone, as chapter 5; an
//! infeasible allocation; an uncontrollable operating point; bad gain
//! parameters) the command is the allocation's feed-forward, or the last
//! good one when the allocation has none, and the status says why.
//! Before the first allocation no command is sent.

use std::{process::ExitCode, time::Duration};

use log::Level;
use multirotor_model::{
    linearize::{controllability_rank, controlled_states, linearize},
    scenario::stabilizer_for,
    Allocation, Allocator, Dynamics, FaultSet, FeedbackLaw, FlightState, Frame, FrameKind,
    GainDesign, LqrWeights, ModelError, MotorVector, OperatingPoint, PolePair, Poles, RowSet,
    Saturation, StabilizerConfig, TiltDirection,
};
use multirotor_msgs::msg;
use multirotor_ros::{
    convert, topics, NodeBuilder, ParamError, ParamSpec, ParamValues, Parameters, RosArgs,
    Shutdown, StatusLog,
};

type BoxError = Box<dyn std::error::Error + Send + Sync>;

/// A duration of `x` seconds kept within 1 µs ..= 10⁶ s, so that a huge or
/// tiny parameter value cannot make `Duration` or `interval` panic.
fn secs(x: f64) -> Duration {
    Duration::try_from_secs_f64(x.clamp(1e-6, 1e6)).unwrap_or(Duration::from_secs(1))
}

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

/// Why there is no law: the rank when known, and the reason.
#[derive(Debug, Clone)]
struct NoLaw {
    rank: Option<usize>,
    reason: String,
}

struct Current {
    kind: FrameKind,
    faults: FaultSet,
    flight_state: FlightState,
    allocation: Allocation,
    law: Result<FeedbackLaw, NoLaw>,
    /// Which tilt directions the law can take back (with a law only).
    tilt: Option<TiltVerdict>,
}

/// The verdict on the tilt directions at the operating point
/// ([`FeedbackLaw::unreachable_tilt_directions`], four small LPs, solved
/// once per law): Theorem 7 holds, but a tilt acceleration the limits leave
/// out of reach is taken back only if the vehicle spins (type II), else never.
#[derive(Debug, Clone, PartialEq)]
pub struct TiltVerdict {
    /// The directions out of reach within `[u_min, u_max]`.
    pub out_of_reach: Vec<TiltDirection>,
    /// The remaining motors at `u_min` at the operating point (1-based).
    pub at_min: Vec<usize>,
    /// ψ̈ at the operating point (rad/s²).
    pub spin: f64,
}

impl TiltVerdict {
    /// The verdict on `law` with the lower limit `u_min`.
    pub fn of(law: &FeedbackLaw, u_min: f64) -> TiltVerdict {
        TiltVerdict {
            out_of_reach: law.unreachable_tilt_directions(),
            at_min: law
                .gain
                .remaining
                .iter()
                .filter(|&&j| law.op.u[j] - u_min <= 1e-9 * law.op.u.amax().max(1.0))
                .map(|j| j + 1)
                .collect(),
            spin: law.yaw_acceleration_at_operating_point(),
        }
    }

    /// Every tilt direction can be taken back within the limits.
    pub fn robustly_stabilizable(&self) -> bool {
        self.out_of_reach.is_empty()
    }

    /// The directions out of reach are taken back only through the yaw spin.
    pub fn through_spin(&self) -> bool {
        !self.out_of_reach.is_empty() && self.spin.abs() > 1e-6
    }

    /// A tilt one way can never be taken back: the vehicle drifts.
    pub fn drifts(&self) -> bool {
        !self.out_of_reach.is_empty() && !self.through_spin()
    }

    /// `StabilizerStatus.tilt_out_of_reach`: the `TILT_*` bits.
    pub fn bits(&self) -> u8 {
        self.out_of_reach
            .iter()
            .map(|d| match d {
                TiltDirection::ThetaPositive => msg::StabilizerStatus::TILT_THETA_POSITIVE,
                TiltDirection::ThetaNegative => msg::StabilizerStatus::TILT_THETA_NEGATIVE,
                TiltDirection::PhiPositive => msg::StabilizerStatus::TILT_PHI_POSITIVE,
                TiltDirection::PhiNegative => msg::StabilizerStatus::TILT_PHI_NEGATIVE,
            })
            .fold(0, |b, d| b | d)
    }

    /// What the status message says (empty when every tilt is reachable).
    fn text(&self) -> String {
        if self.out_of_reach.is_empty() {
            return String::new();
        }
        let out: Vec<&str> = self.out_of_reach.iter().map(|d| d.label()).collect();
        format!(
            "; tilt {} out of reach within the motor limits (motors {:?} at u_min at the operating point): {}",
            out.join(", "),
            self.at_min,
            if self.through_spin() {
                format!("taken back only through the yaw spin (ψ̈ = {:.3} rad/s²)", self.spin)
            } else {
                "a tilt that way cannot be taken back, the vehicle drifts (not robustly stabilizable)"
                    .to_string()
            }
        )
    }
}

/// A refused input: what, why, when (simulated time), and the sentence for
/// people.
#[derive(Debug, Clone)]
struct Rejection {
    input: String,
    reason: String,
    time: f64,
    text: String,
}

/// The altitude reference of the current flight state.
#[derive(Debug, Clone, Copy)]
struct Reference {
    r3_0: f64,
    t0: f64,
    c: f64,
}

/// The stabilizer without DDS: allocation in, status and commands out.
pub struct Stabilizer {
    params: StabilizerParams,
    current: Option<Current>,
    /// The last good feed-forward and its frame.
    u_ff: Option<(FrameKind, MotorVector)>,
    reference: Option<Reference>,
    reference_pending: bool,
    saturated: bool,
    /// Simulated time of the last state (s).
    time: f64,
    /// The last input refused (kept in the status until the next one).
    rejection: Option<Rejection>,
    /// `rejection` changed since the last status.
    note_changed: bool,
    /// Malformed messages dropped so far by the node's subscriptions.
    dropped: u64,
    log: StatusLog,
}

impl Stabilizer {
    pub fn new(params: StabilizerParams) -> Self {
        Stabilizer {
            params,
            current: None,
            u_ff: None,
            reference: None,
            reference_pending: false,
            saturated: false,
            time: 0.0,
            rejection: None,
            note_changed: false,
            dropped: 0,
            log: StatusLog::new(),
        }
    }

    fn frame(&self, kind: FrameKind) -> Result<Frame, ModelError> {
        Frame::thesis(kind).with_limits(self.params.u_min, self.params.u_max)
    }

    fn design(
        &self,
        kind: FrameKind,
        faults: FaultSet,
        a: &Allocation,
    ) -> Result<FeedbackLaw, NoLaw> {
        if !a.is_feasible() {
            let (rank, required) = self.rank_without_operating_point(kind, faults, a);
            let remaining: Vec<usize> = faults.remaining_motors().iter().map(|j| j + 1).collect();
            let why = format!(
                "no operating point: the allocation is infeasible ({})",
                a.message
            );
            let reason = match rank {
                Some(r) if r < required => format!(
                    "uncontrollable: the remaining motors {remaining:?} give controllability rank {r} < {required} \
                     (Theorem 7) at the commanded attitude; {why}"
                ),
                Some(r) => format!("controllable (rank {r} of {required}) but {why}"),
                None => why,
            };
            return Err(NoLaw { rank, reason });
        }
        let frame = self.frame(kind).map_err(|e| NoLaw {
            rank: None,
            reason: e.to_string(),
        })?;
        let d = Dynamics::new(frame, faults).map_err(|e| NoLaw {
            rank: None,
            reason: e.to_string(),
        })?;
        stabilizer_for(&d, a, &self.params.config).map_err(|e| NoLaw {
            rank: match &e {
                ModelError::Uncontrollable { rank, .. } => Some(*rank),
                _ => None,
            },
            reason: e.to_string(),
        })
    }

    /// Theorem 7's rank (and the rank required) of the linearization at the
    /// commanded attitude, level rates and u = 0, over the states the
    /// allocation's rows would control (every state when it could not even
    /// classify the fault set): when the allocation is infeasible there is
    /// no operating point, but G and the kinematic part of F still say
    /// whether the remaining motors could move every state.
    fn rank_without_operating_point(
        &self,
        kind: FrameKind,
        faults: FaultSet,
        a: &Allocation,
    ) -> (Option<usize>, usize) {
        // the rows the allocator classified (type I or II) if it got that
        // far, else every state
        let rows = a.rows.unwrap_or(RowSet::All);
        let states = controlled_states(rows, self.params.config.altitude_hold);
        let op = OperatingPoint {
            x: [0.0, a.flight_state.theta, a.flight_state.phi],
            xdot: [0.0; 3],
            u: MotorVector::zeros(),
        };
        let rank = self
            .frame(kind)
            .and_then(|f| Dynamics::new(f, faults))
            .and_then(|d| linearize(&d, &op))
            .map(|lin| controllability_rank(&lin, &states))
            .ok();
        (rank, states.len())
    }

    /// A new allocation message. `Ok(true)`: it changed the operating point
    /// and the law was designed again (publish the status); `Ok(false)`:
    /// the same as the current one (the allocator republishes).
    pub fn on_allocation(&mut self, m: &msg::Allocation) -> Result<bool, String> {
        let (kind, faults, fs) =
            convert::allocation_inputs_from_msg(m).map_err(|e| format!("bad allocation: {e}"))?;
        if let Some(c) = &self.current {
            if c.kind == kind && c.faults == faults && c.flight_state == fs {
                return Ok(false);
            }
        }
        let frame = self.frame(kind).map_err(|e| e.to_string())?;
        let a = Allocator::new(frame, faults)
            .and_then(|al| al.solve(&fs))
            .map_err(|e| format!("cannot solve the allocation again: {e}"))?;
        if a.is_feasible() && m.u.len() == kind.motors() {
            let ours = a.u_vec();
            let scale = ours.iter().fold(1.0f64, |s, u| s.max(u.abs()));
            if ours
                .iter()
                .zip(&m.u)
                .any(|(x, y)| (x - y).abs() > 1e-6 * scale)
            {
                log::warn!(
                    "the allocation solved here {ours:?} differs from the allocator's {:?}: \
                     are u_min/u_max the same on both nodes?",
                    m.u
                );
            }
        }
        let flight_changed = self
            .current
            .as_ref()
            .is_none_or(|c| c.flight_state != fs || c.kind != kind);
        if flight_changed {
            self.reference_pending = true;
        }
        if let Some(u) = a.u {
            self.u_ff = Some((kind, u));
        } else if self.u_ff.is_some_and(|(k, _)| k != kind) {
            self.u_ff = None;
        }
        let law = self.design(kind, faults, &a);
        let tilt = self.tilt_of(&law);
        match &law {
            Ok(_) => {
                let summary = self.summary_of(&law, tilt.as_ref());
                // a tilt that cannot be taken back is worth a warning
                let level = if tilt.as_ref().is_some_and(TiltVerdict::drifts) {
                    Level::Warn
                } else {
                    Level::Info
                };
                log::log!(
                    level,
                    "new operating point ({} {}, type {}): {summary}",
                    kind,
                    faults.label(),
                    a.fault_type.label(),
                )
            }
            Err(e) => log::warn!(
                "new operating point ({} {}, type {}): no stabilizer: {}; commanding the feed-forward",
                kind,
                faults.label(),
                a.fault_type.label(),
                e.reason
            ),
        }
        self.current = Some(Current {
            kind,
            faults,
            flight_state: fs,
            allocation: a,
            law,
            tilt,
        });
        Ok(true)
    }

    /// New parameters: design K again.
    pub fn on_params(&mut self, p: StabilizerParams) {
        self.params = p;
        if let Some(c) = &self.current {
            let law = self.design(c.kind, c.faults, &c.allocation);
            let tilt = self.tilt_of(&law);
            log::info!(
                "parameters changed: {}",
                self.summary_of(&law, tilt.as_ref())
            );
            if let Some(c) = self.current.as_mut() {
                c.law = law;
                c.tilt = tilt;
            }
        }
    }

    fn tilt_of(&self, law: &Result<FeedbackLaw, NoLaw>) -> Option<TiltVerdict> {
        law.as_ref()
            .ok()
            .map(|l| TiltVerdict::of(l, self.params.u_min))
    }

    fn summary_of(&self, law: &Result<FeedbackLaw, NoLaw>, tilt: Option<&TiltVerdict>) -> String {
        match law {
            Ok(l) => {
                let (rows, cols, _) = l.gain.reduced();
                let design = match self.params.config.design {
                    GainDesign::Poles(_) => "pole placement",
                    GainDesign::Lqr(_) => "LQR",
                };
                let poles: Vec<String> = l
                    .gain
                    .poles
                    .iter()
                    .map(|p| {
                        if p.im.abs() < 1e-9 {
                            format!("{:.3}", p.re)
                        } else {
                            format!("{:.3}{:+.3}i", p.re, p.im)
                        }
                    })
                    .collect();
                format!(
                    "controllable (rank {}), K {rows}×{cols} by {design}, closed-loop poles [{}]{}{}{}",
                    l.gain.rank,
                    poles.join(", "),
                    if l.yaw_controlled() { "" } else { ", yaw not fed back" },
                    tilt.map(TiltVerdict::text).unwrap_or_default(),
                    if self.params.active {
                        ""
                    } else {
                        "; inactive: commanding the feed-forward alone"
                    }
                )
            }
            Err(e) => format!("not stabilized: {}", e.reason),
        }
    }

    /// Note a refused input (`input`, `reason`, and the sentence `text` for
    /// people): logged (rate-limited) and kept in the status (the
    /// `rejected_*` fields, and `| last rejected at t = ... s: text` in the
    /// message) until the next one. A flood of the same refusal publishes
    /// the status once.
    pub fn reject(&mut self, input: &str, reason: String, text: String) {
        self.log.report(Level::Warn, text.clone());
        if self.rejection.as_ref().is_none_or(|r| r.text != text) {
            self.note_changed = true;
        }
        self.rejection = Some(Rejection {
            input: input.to_string(),
            reason,
            time: self.time,
            text,
        });
    }

    /// The malformed messages the node's subscriptions dropped so far; a new
    /// count is noted as a refusal.
    pub fn set_dropped(&mut self, n: u64, text: String) {
        if n > self.dropped {
            self.dropped = n;
            self.reject(
                "malformed messages",
                format!("dropped {n} malformed message(s) so far: they do not deserialize"),
                text,
            );
        }
    }

    /// Whether a refusal was noted since the last call (publish the status).
    pub fn take_note_changed(&mut self) -> bool {
        std::mem::take(&mut self.note_changed)
    }

    /// The status now.
    pub fn status(&self) -> msg::StabilizerStatus {
        let mut m = self.status_without_note();
        m.dropped_messages = u32::try_from(self.dropped).unwrap_or(u32::MAX);
        if let Some(r) = &self.rejection {
            m.message = format!(
                "{} | last rejected at t = {:.3} s: {}",
                m.message, r.time, r.text
            );
            m.rejected_input = r.input.clone();
            m.rejected_reason = r.reason.clone();
            m.rejected_stamp = convert::stamp(r.time);
        }
        m
    }

    fn status_without_note(&self) -> msg::StabilizerStatus {
        let active = self.params.active;
        let Some(c) = &self.current else {
            return convert::stabilizer_failure_msg(
                self.time,
                active,
                None,
                "waiting for an allocation",
            );
        };
        let text = format!(
            "{} failed {} (type {}): {}",
            c.kind,
            c.faults.label(),
            c.allocation.fault_type.label(),
            self.summary_of(&c.law, c.tilt.as_ref())
        );
        match (&c.law, &c.tilt) {
            (Ok(l), tilt) => {
                let mut m = convert::stabilizer_status_msg(
                    self.time,
                    active,
                    &l.gain,
                    self.saturated,
                    &text,
                );
                if let Some(t) = tilt {
                    m.tilt_out_of_reach = t.bits();
                    m.robustly_stabilizable = t.robustly_stabilizable();
                    m.tilt_through_spin = t.through_spin();
                }
                m
            }
            (Err(e), _) => convert::stabilizer_failure_msg(self.time, active, e.rank, &text),
        }
    }

    /// The command answering a state (same stamp), and whether `saturated`
    /// changed; None when there is nothing to command yet or the state is bad.
    pub fn on_state(&mut self, m: &msg::MultirotorState) -> Option<(msg::MotorSpeeds, bool)> {
        let (t, s) = match convert::state_from_msg(m) {
            Ok(x) => x,
            Err(e) => {
                self.reject(
                    "state",
                    e.to_string(),
                    format!("ignoring a bad state: {e}; keeping the last command"),
                );
                return None;
            }
        };
        if t < self.time {
            log::info!(
                "simulated time went back from {:.4} s to {t:.4} s (the plant started again?): \
                 new altitude reference",
                self.time
            );
            self.reference_pending = true;
        }
        self.time = t;
        let Some(c) = &self.current else {
            self.log
                .report(Level::Info, "waiting for an allocation before commanding");
            return None;
        };
        if self.reference_pending || self.reference.is_none() {
            self.reference = Some(Reference {
                r3_0: s[8],
                t0: t,
                c: c.flight_state.c,
            });
            self.reference_pending = false;
        }
        let r = self.reference.unwrap_or(Reference {
            r3_0: s[8],
            t0: t,
            c: 0.0,
        });
        let tau = t - r.t0;
        let r3_ref = r.r3_0 + 0.5 * r.c * tau * tau;
        let r3dot_ref = r.c * tau;
        let (u, saturated) = match (&c.law, self.params.active) {
            (Ok(law), true) => {
                let cmd = law.command(&s, r3_ref, r3dot_ref);
                (cmd.u, cmd.saturated)
            }
            _ => match self.u_ff {
                Some((k, u)) if k == c.kind => (u, false),
                _ => {
                    self.log.report(
                        Level::Warn,
                        "no feed-forward to command yet (infeasible allocation)",
                    );
                    return None;
                }
            },
        };
        self.log.report(Level::Debug, "commanding");
        let changed = saturated != self.saturated;
        self.saturated = saturated;
        let mut cmd = convert::motor_speeds_msg(t, c.kind, &u);
        cmd.header.stamp = m.header.stamp.clone();
        Some((cmd, changed))
    }
}

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime (several
/// nodes can share one process, as in `loop_bench`).
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("stabilizer_node")
        .args(ros)
        .build::<StabilizerParams>()?;
    let p = params.get();
    let mut stab = Stabilizer::new(p.clone());
    let command = node.advertise(topics::MOTOR_COMMAND)?;
    let status = node.advertise(topics::STABILIZER_STATUS)?;
    let mut allocations = node.subscribe(topics::ALLOCATION)?;
    let mut states = node.subscribe(topics::STATE)?;
    let mut errors = StatusLog::new();
    let mut tick = tokio::time::interval(secs(p.status_period));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
    let mut watch = tokio::time::interval(Duration::from_millis(200));
    log::info!(
        "stabilizer {}: waiting for an allocation on {} and states on {}",
        if p.active {
            "active"
        } else {
            "inactive (feed-forward only)"
        },
        allocations.topic(),
        states.topic()
    );
    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping");
                break;
            }
            Some(m) = states.recv() => {
                if let Some((cmd, saturation_changed)) = stab.on_state(&m) {
                    if let Err(e) = command.publish(cmd) {
                        errors.report(Level::Warn, e.to_string());
                    }
                    if saturation_changed {
                        if let Err(e) = status.publish(stab.status()) {
                            errors.report(Level::Warn, e.to_string());
                        }
                    }
                }
            }
            Some(m) = allocations.recv() => {
                match stab.on_allocation(&m) {
                    Ok(true) => {
                        if let Err(e) = status.publish(stab.status()) {
                            errors.report(Level::Warn, e.to_string());
                        }
                    }
                    Ok(false) => {}
                    Err(e) => {
                        let text = format!("ignoring an allocation: {e}; keeping the last good one");
                        stab.reject("allocation", e, text);
                    }
                }
            }
            Some(np) = params.changed() => {
                if np.status_period != stab.params.status_period {
                    tick = tokio::time::interval(secs(np.status_period));
                }
                stab.on_params(np);
                if let Err(e) = status.publish(stab.status()) {
                    errors.report(Level::Warn, e.to_string());
                }
            }
            _ = tick.tick() => {
                if let Err(e) = status.publish(stab.status()) {
                    errors.report(Level::Warn, e.to_string());
                }
            }
            _ = watch.tick() => {
                // malformed messages are dropped inside the subscriptions
                let n = allocations.dropped() + states.dropped();
                stab.set_dropped(n, format!(
                    "dropped {n} malformed message(s) so far (allocation {}, state {})",
                    allocations.dropped(),
                    states.dropped()
                ));
            }
        }
        if stab.take_note_changed() {
            if let Err(e) = status.publish(stab.status()) {
                errors.report(Level::Warn, e.to_string());
            }
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("stabilizer_node", run(ros))
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::State;

    fn defaults() -> StabilizerParams {
        StabilizerParams::from_values(&ParamValues::defaults::<StabilizerParams>()).unwrap()
    }

    fn allocation(kind: FrameKind, failed: &[u32]) -> msg::Allocation {
        let a = Allocator::new(Frame::thesis(kind), FaultSet::new(kind, failed).unwrap())
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        convert::allocation_msg(0.0, &a)
    }

    #[test]
    fn designs_on_new_allocations_and_answers_states() {
        let mut s = Stabilizer::new(defaults());
        let st = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        assert!(s.on_state(&st).is_none(), "no allocation yet");
        assert!(!s.status().controllable);
        assert_eq!(s.on_allocation(&allocation(FrameKind::Hexa, &[])), Ok(true));
        assert_eq!(
            s.on_allocation(&allocation(FrameKind::Hexa, &[])),
            Ok(false)
        );
        let status = s.status();
        assert!(status.controllable, "{}", status.message);
        assert_eq!(status.gain_rows, 6);
        let (cmd, _) = s.on_state(&st).unwrap();
        assert_eq!(cmd.rpm.len(), 6);
        assert_eq!(cmd.header.stamp, st.header.stamp);
        assert_eq!(
            s.on_allocation(&allocation(FrameKind::Hexa, &[1])),
            Ok(true)
        );
        let status = s.status();
        assert_eq!(status.gain_rows, 5);
        let (cmd, _) = s.on_state(&st).unwrap();
        assert_eq!(cmd.rpm[0], 0.0);
        assert!(s
            .on_allocation(&msg::Allocation {
                frame: "tri".into(),
                ..Default::default()
            })
            .is_err());
        let mut bad = st.clone();
        bad.theta = f64::NAN;
        assert!(s.on_state(&bad).is_none());
    }

    #[test]
    fn new_poles_show_in_the_status() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Hexa, &[])).unwrap();
        let mut v = ParamValues::defaults::<StabilizerParams>();
        v.0.insert(
            "poles".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![-30.0, -15.0]),
        );
        s.on_params(StabilizerParams::from_values(&v).unwrap());
        let st = s.status();
        assert!(
            st.closed_loop_poles_real
                .iter()
                .any(|p| (p + 30.0).abs() < 1e-6),
            "{st:?}"
        );
        assert!(st
            .closed_loop_poles_real
            .iter()
            .any(|p| (p + 15.0).abs() < 1e-6));
        v.0.insert(
            "poles".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![1.0, -15.0]),
        );
        assert!(StabilizerParams::from_values(&v).is_err());
    }

    #[test]
    fn inactive_commands_the_feed_forward() {
        let mut p = defaults();
        p.active = false;
        let mut s = Stabilizer::new(p);
        let m = allocation(FrameKind::Quad, &[2]);
        s.on_allocation(&m).unwrap();
        let st = convert::state_msg(0.0, &State::at_rest([0.0, 0.1, 0.0], [0.0, 0.0, 3.0]), &[]);
        let (cmd, _) = s.on_state(&st).unwrap();
        for (a, b) in cmd.rpm.iter().zip(&m.rpm) {
            assert!((a - b).abs() < 1e-9);
        }
    }

    #[test]
    fn infeasible_allocations_say_whether_the_motors_could_control() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Quad, &[])).unwrap();
        let st = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        let (hover, _) = s.on_state(&st).unwrap();
        // quad {1,2}: motors 3 and 4 alone cannot move every state
        s.on_allocation(&allocation(FrameKind::Quad, &[1, 2]))
            .unwrap();
        let status = s.status();
        assert!(!status.controllable);
        assert!(
            status.controllability_rank > 0 && status.controllability_rank < 8,
            "{status:?}"
        );
        assert!(
            status.message.contains("uncontrollable"),
            "{}",
            status.message
        );
        // ... and the command stays the last good feed-forward
        let (cmd, _) = s.on_state(&st).unwrap();
        let ff = allocation(FrameKind::Quad, &[]);
        for (a, b) in cmd.rpm.iter().zip(&ff.rpm) {
            assert!((a - b).abs() < 1e-6, "{:?} vs {:?}", cmd.rpm, ff.rpm);
        }
        // at rest on the operating point the feedback was zero as well
        assert_eq!(cmd.rpm, hover.rpm);
        // hexa {1,2,3}: type II rows (roll, pitch, altitude and their rates) are
        // controllable, but no input is within the limits
        s.on_allocation(&allocation(FrameKind::Hexa, &[1, 2, 3]))
            .unwrap();
        let status = s.status();
        assert!(!status.controllable);
        assert_eq!(status.controllability_rank, 6);
        assert!(
            status.message.contains("controllable (rank 6 of 6) but"),
            "{}",
            status.message
        );
    }

    #[test]
    fn refused_inputs_are_noted_in_the_status() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        let _ = s.take_note_changed();
        let mut st = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        st.theta = f64::NAN;
        assert!(s.on_state(&st).is_none());
        assert!(s.take_note_changed());
        let status = s.status();
        assert_eq!(status.rejected_input, "state");
        assert!(
            status.rejected_reason.contains("finite"),
            "{}",
            status.rejected_reason
        );
        assert!(
            status.message.contains("ignoring a bad state"),
            "{}",
            status.message
        );
        // the same refusal again does not ask for another status
        assert!(s.on_state(&st).is_none());
        assert!(!s.take_note_changed());
        let mut bad = allocation(FrameKind::Hexa, &[1]);
        bad.failed_motors = vec![1, 1];
        assert!(s.on_allocation(&bad).is_err());
        // malformed messages: counted in the status, noted once per new count
        s.set_dropped(2, "dropped 2".into());
        assert!(s.take_note_changed());
        s.set_dropped(2, "dropped 2".into());
        assert!(!s.take_note_changed());
        let status = s.status();
        assert_eq!(status.dropped_messages, 2);
        assert_eq!(status.rejected_input, "malformed messages");
    }

    #[test]
    fn a_tilt_out_of_reach_is_said() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Hexa, &[1, 2]))
            .unwrap();
        let st = s.status();
        assert!(st.controllable);
        assert!(!st.robustly_stabilizable && !st.tilt_through_spin, "{st:?}");
        assert_ne!(st.tilt_out_of_reach, 0);
        assert!(
            st.message.contains("motors [4, 5] at u_min"),
            "{}",
            st.message
        );
        assert!(
            st.message.contains("cannot be taken back"),
            "{}",
            st.message
        );
        s.on_allocation(&allocation(FrameKind::Quad, &[2])).unwrap();
        let st = s.status();
        assert!(!st.robustly_stabilizable && st.tilt_through_spin, "{st:?}");
        assert_ne!(st.tilt_out_of_reach, 0);
        assert!(
            st.message.contains("taken back only through the yaw spin"),
            "{}",
            st.message
        );
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        let st = s.status();
        assert!(st.robustly_stabilizable && !st.tilt_through_spin);
        assert_eq!(st.tilt_out_of_reach, 0);
        assert!(!st.message.contains("out of reach"));
        // no law: nothing is robustly stabilizable
        s.on_allocation(&allocation(FrameKind::Hexa, &[1, 2, 3]))
            .unwrap();
        assert!(!s.status().robustly_stabilizable);
    }

    /// The bits name the directions the model finds out of reach.
    #[test]
    fn tilt_bits_follow_the_directions() {
        let law = |kind, failed: &[u32]| {
            let a = Allocator::new(Frame::thesis(kind), FaultSet::new(kind, failed).unwrap())
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            let d =
                Dynamics::new(Frame::thesis(kind), FaultSet::new(kind, failed).unwrap()).unwrap();
            stabilizer_for(&d, &a, &StabilizerConfig::default()).unwrap()
        };
        for (kind, failed) in [(FrameKind::Hexa, &[1u32, 2][..]), (FrameKind::Quad, &[2])] {
            let l = law(kind, failed);
            let v = TiltVerdict::of(&l, 0.0);
            let dirs = l.unreachable_tilt_directions();
            assert!(!dirs.is_empty());
            for (d, bit) in [
                (
                    TiltDirection::ThetaPositive,
                    msg::StabilizerStatus::TILT_THETA_POSITIVE,
                ),
                (
                    TiltDirection::ThetaNegative,
                    msg::StabilizerStatus::TILT_THETA_NEGATIVE,
                ),
                (
                    TiltDirection::PhiPositive,
                    msg::StabilizerStatus::TILT_PHI_POSITIVE,
                ),
                (
                    TiltDirection::PhiNegative,
                    msg::StabilizerStatus::TILT_PHI_NEGATIVE,
                ),
            ] {
                assert_eq!(
                    v.bits() & bit != 0,
                    dirs.contains(&d),
                    "{kind:?} {failed:?} {d:?}"
                );
            }
        }
    }
}
