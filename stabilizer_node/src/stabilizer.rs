//! The stabilizer without DDS: allocation in, status and commands out.

use log::Level;
use multirotor_model::{
    landing::{LandingGuidance, LandingGuidanceParams},
    linearize::{controllability_rank, controlled_states, linearize},
    partial,
    scenario::{cannot_hold, landing_law, landing_reference, stabilizer_for, Landing},
    Allocation, DisturbanceObserver, Dynamics, FaultSet, FeedbackLaw, FlightState, Frame,
    FrameKind, ModelError, MotorVector, OperatingPoint, PartialFaults, Recovery, RecoveryConfig,
    RecoveryLaw, Reference as LawReference, RowSet,
};
use multirotor_msgs::msg;
use multirotor_ros::{
    convert::{self, Rejection},
    StatusLog,
};

use crate::params::StabilizerParams;
use crate::position::PositionHold;
use crate::tilt::TiltVerdict;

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
    /// No operating point holds every tilt direction ([`cannot_hold`]).
    cannot_hold: bool,
    /// The law cannot hold its operating point and lands (`land_when_cannot_hold`).
    landing: bool,
    /// Upset recovery for the law (with the `recovery` parameter).
    recovery: Option<Recovery>,
    /// The disturbance observer of the law (with `integral`, altitude hold
    /// and a law that holds; docs/disturbance.md).
    observer: Option<DisturbanceObserver>,
    /// The landing's horizontal guidance (a law that cannot hold, landing;
    /// docs/partial_faults.md).
    guidance: Option<LandingGuidance>,
}

/// The altitude reference of the current flight state.
#[derive(Debug, Clone, Copy)]
struct Reference {
    r3_0: f64,
    t0: f64,
    c: f64,
    /// Descending to land (the law cannot hold).
    landing: bool,
}

/// The stabilizer without DDS: allocation in, status and commands out.
pub struct Stabilizer {
    params: StabilizerParams,
    current: Option<Current>,
    /// The partial faults the current allocation assumed (docs/partial_faults.md):
    /// the law is designed for them.
    partial: PartialFaults,
    /// The last good feed-forward and its frame.
    u_ff: Option<(FrameKind, MotorVector)>,
    reference: Option<Reference>,
    reference_pending: bool,
    saturated: bool,
    /// On the ground after the cannot-hold landing, the motors at u_min.
    landed: bool,
    /// Simulated time of the last state (s).
    time: f64,
    /// The last input refused (kept in the status until the next one).
    rejection: Option<Rejection>,
    /// `rejection` changed since the last status.
    note_changed: bool,
    /// Malformed messages dropped so far by the node's subscriptions.
    dropped: u64,
    log: StatusLog,
    /// Position hold, goals and landing (crate::position).
    pub(crate) position: PositionHold,
    /// The position hold's landing when the last command was made (a change resets the observer).
    mission_landing: bool,
    /// The last command computed and the state time it answered
    /// (`command_period`: held until that much later).
    held: Option<(f64, msg::MotorSpeeds)>,
}

impl Stabilizer {
    pub fn new(params: StabilizerParams) -> Self {
        let mut position = PositionHold::new(params.position_hold, params.position);
        position.set_rejection(params.rejection);
        Stabilizer {
            position,
            mission_landing: false,
            held: None,
            params,
            current: None,
            partial: PartialFaults::none(),
            u_ff: None,
            reference: None,
            reference_pending: false,
            saturated: false,
            landed: false,
            time: 0.0,
            rejection: None,
            note_changed: false,
            dropped: 0,
            log: StatusLog::new(),
        }
    }

    /// The frame the law is designed for: the node's own described vehicle
    /// (its `vehicle` parameter, limits and drag already applied), else the
    /// thesis's frame of the allocation with the node's limits and drag.
    fn frame(&self, kind: FrameKind) -> Result<Frame, ModelError> {
        if let Some(v) = &self.params.vehicle {
            if v.kind() == kind {
                return Ok(v.clone());
            }
        }
        Frame::thesis(kind)
            .with_limits(self.params.u_min, self.params.u_max)?
            .with_drag(self.params.drag)
    }

    /// What the law is designed on: the frame with the current allocation's
    /// partial faults ([`partial::controller_dynamics`]).
    fn dynamics(&self, kind: FrameKind, faults: FaultSet) -> Result<Dynamics, ModelError> {
        partial::controller_dynamics(&self.frame(kind)?, faults, &self.partial)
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
        let d = self.dynamics(kind, faults).map_err(|e| NoLaw {
            rank: None,
            reason: e.to_string(),
        })?;
        let law = stabilizer_for(&d, a, &self.params.config).map_err(|e| NoLaw {
            rank: match &e {
                ModelError::Uncontrollable { rank, .. } => Some(*rank),
                _ => None,
            },
            reason: e.to_string(),
        })?;
        // cannot hold: land with the slow tilt poles (docs/physics.md)
        if self.params.land && cannot_hold(&law) {
            if let Some(l) = landing_law(&d, a, &self.params.config, &Landing::default()) {
                return Ok(l);
            }
        }
        Ok(law)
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
            .dynamics(kind, faults)
            .and_then(|d| linearize(&d, &op))
            .map(|lin| controllability_rank(&lin, &states))
            .ok();
        (rank, states.len())
    }

    /// A new allocation message. `Ok(true)`: it changed the operating point
    /// and the law was designed again (publish the status); `Ok(false)`:
    /// the same as the current one (the allocator republishes).
    pub fn on_allocation(&mut self, m: &msg::Allocation) -> Result<bool, String> {
        let (kind, faults, fs, partial_inputs) =
            convert::allocation_inputs_from_msg(m, self.params.vehicle.as_ref())
                .map_err(|e| format!("bad allocation: {e}"))?;
        let frame = self.frame(kind).map_err(|e| e.to_string())?;
        let partial = partial_inputs
            .validate(&frame, &faults)
            .map_err(|e| format!("bad allocation: {e}"))?;
        if let Some(c) = &self.current {
            if c.kind == kind
                && c.faults == faults
                && c.flight_state == fs
                && c.allocation.partial == partial
            {
                return Ok(false);
            }
        }
        let a = partial::allocate(&frame, faults, &partial, &fs, None)
            .map_err(|e| format!("cannot solve the allocation again: {e}"))?;
        self.partial = partial;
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
        let cannot = law.as_ref().is_ok_and(cannot_hold);
        let landing = self.params.land && cannot;
        self.position_on_law(kind, faults, &law, landing, &fs);
        if landing || self.reference.is_some_and(|r| r.landing) {
            // a new reference: descending from where the vehicle is, or
            // (a law that holds again) holding where it is
            self.reference_pending = true;
        }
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
        let recovery = self.recovery_for(kind, faults, &law);
        let observer = self.observer_for(kind, faults, &law, cannot);
        let guidance = Self::guidance_for(&law, landing);
        self.current = Some(Current {
            guidance,
            kind,
            faults,
            flight_state: fs,
            allocation: a,
            law,
            tilt,
            cannot_hold: cannot,
            landing,
            recovery,
            observer,
        });
        self.landed = false;
        self.held = None;
        Ok(true)
    }

    /// The parameters in use.
    pub fn params(&self) -> &StabilizerParams {
        &self.params
    }

    /// New parameters: design K again.
    pub fn on_params(&mut self, p: StabilizerParams) {
        self.held = None;
        self.position.set_params(p.position_hold, p.position);
        self.position.set_rejection(p.rejection);
        self.params = p;
        if let Some(c) = &self.current {
            let law = self.design(c.kind, c.faults, &c.allocation);
            let tilt = self.tilt_of(&law);
            let (kind, faults, fs, landing) = (c.kind, c.faults, c.flight_state, c.landing);
            self.position_on_law(kind, faults, &law, landing, &fs);
            log::info!(
                "parameters changed: {}",
                self.summary_of(&law, tilt.as_ref())
            );
            let recovery = self.recovery_for(kind, faults, &law);
            let cannot = law.as_ref().is_ok_and(cannot_hold);
            let observer = self.observer_for(kind, faults, &law, cannot);
            let guidance = Self::guidance_for(&law, landing && cannot);
            if let Some(c) = self.current.as_mut() {
                c.guidance = guidance;
                c.cannot_hold = cannot;
                c.observer = observer;
                c.law = law;
                c.tilt = tilt;
                c.recovery = recovery;
            }
        }
    }

    /// Hook: the position loop for a new law (crate::position).
    fn position_on_law(
        &mut self,
        kind: FrameKind,
        faults: FaultSet,
        law: &Result<FeedbackLaw, NoLaw>,
        cannot_hold: bool,
        fs: &FlightState,
    ) {
        let d = self.dynamics(kind, faults).ok();
        let active_law = law.as_ref().ok().filter(|_| self.params.active);
        self.position.on_law(
            d.as_ref(),
            active_law,
            cannot_hold,
            self.params.config.altitude_hold,
            fs,
        );
    }

    /// Upset recovery backing up a law (docs/recovery.md), carrying on a
    /// recovery in progress; None without a law or with `recovery` off.
    fn recovery_for(
        &self,
        kind: FrameKind,
        faults: FaultSet,
        law: &Result<FeedbackLaw, NoLaw>,
    ) -> Option<Recovery> {
        if !self.params.recovery {
            return None;
        }
        let l = law.as_ref().ok()?;
        let d = self.dynamics(kind, faults).ok()?;
        let mut r = Recovery::new(RecoveryLaw::new(&d, l, RecoveryConfig::default()));
        if let Some(prev) = self.current.as_ref().and_then(|c| c.recovery.as_ref()) {
            r.resume(prev);
        }
        Some(r)
    }

    /// A fresh disturbance observer for a law (docs/disturbance.md): with
    /// `integral`, altitude hold and a law that can hold its operating point.
    fn observer_for(
        &self,
        kind: FrameKind,
        faults: FaultSet,
        law: &Result<FeedbackLaw, NoLaw>,
        cannot: bool,
    ) -> Option<DisturbanceObserver> {
        let r = self.params.rejection?;
        if !(law.is_ok() && self.params.config.altitude_hold && !cannot) {
            return None;
        }
        let d = self.dynamics(kind, faults).ok()?;
        Some(DisturbanceObserver::new(r, d))
    }

    /// The landing's horizontal guidance for a law that lands.
    fn guidance_for(law: &Result<FeedbackLaw, NoLaw>, landing: bool) -> Option<LandingGuidance> {
        let l = law.as_ref().ok().filter(|_| landing)?;
        Some(LandingGuidance::for_law(
            l,
            multirotor_model::frame::G,
            LandingGuidanceParams::default(),
        ))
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
                let design = self.params.config.design.label();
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
                    "controllable (rank {}), K {rows}×{cols} by {design}, closed-loop poles [{}]{}{}{}{}",
                    l.gain.rank,
                    poles.join(", "),
                    if l.yaw_controlled() { "" } else { ", yaw not fed back" },
                    tilt.map(TiltVerdict::text).unwrap_or_default(),
                    if self.params.land && cannot_hold(l) {
                        "; cannot hold: landing where it is (0.3 m/s, slow tilt poles), motors off on the ground"
                    } else {
                        ""
                    },
                    if self.params.active {
                        ""
                    } else {
                        "; inactive: commanding the feed-forward alone"
                    }
                ) + &self.position.text()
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

    /// The malformed messages the node's subscriptions dropped so far
    /// ([`multirotor_ros::DroppedWatch`]); a new count is noted as a refusal.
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
            (m.rejected_input, m.rejected_reason, m.rejected_stamp) = r.fields();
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
        let recovering = c.recovery.as_ref().filter(|r| r.recovering());
        let text = format!(
            "{} failed {} (type {}): {}{}",
            c.allocation.vehicle,
            c.faults.label(),
            c.allocation.fault_type.label(),
            self.summary_of(&c.law, c.tilt.as_ref()),
            recovering
                .map(|r| format!("; upset recovery flying: {}", r.reason()))
                .unwrap_or_default()
        );
        let mut m = match (&c.law, &c.tilt) {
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
                if let Some(r) = recovering {
                    m.recovering = true;
                    m.recovery_reason = r.reason().to_string();
                }
                m
            }
            (Err(e), _) => convert::stabilizer_failure_msg(self.time, active, e.rank, &text),
        };
        // the operating point the gain is designed at (the allocation's) and its tilt margin
        m.operating_point = convert::operating_point_code(&c.allocation);
        m.tilt_margin = c.allocation.tilt_margin;
        m.cannot_hold = c.cannot_hold;
        m.landing = c.landing && !self.landed;
        m.landed = self.landed;
        // the land service's descent and touchdown (crate::position)
        self.position.fill_status(&mut m);
        if m.landed {
            m.landing = false;
        }
        m
    }

    /// The command answering a state (same stamp), and whether `saturated`
    /// or `landed` changed (publish the status); None when there is nothing
    /// to command yet or the state is bad.
    pub fn on_state(&mut self, m: &msg::MultirotorState) -> Option<(msg::MotorSpeeds, bool)> {
        let (t, s, upset) = match crate::upset::state_of(m) {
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
            self.position.restart();
        }
        self.time = t;
        // command_period: the held command answers the states in between
        if let Some((t0, cmd)) = &self.held {
            if t >= *t0 && t < t0 + self.params.command_period - 1e-9 {
                let mut cmd = cmd.clone();
                cmd.header.stamp = m.header.stamp.clone();
                return Some((cmd, false));
            }
        }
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
                landing: c.landing,
            });
            self.reference_pending = false;
        }
        let r = self.reference.unwrap_or(Reference {
            r3_0: s[8],
            t0: t,
            c: 0.0,
            landing: false,
        });
        let tau = t - r.t0;
        let (r3_ref, r3dot_ref) = if r.landing {
            landing_reference(&Landing::default(), r.t0, r.r3_0, t)
        } else {
            (r.r3_0 + 0.5 * r.c * tau * tau, r.c * tau)
        };
        let active = self.params.active;
        let mut mode_changed = false;
        // the disturbance observer takes the state (docs/disturbance.md)
        let mut observer = self.current.as_mut().and_then(|c| c.observer.as_mut());
        if let Some(o) = observer.as_deref_mut() {
            o.observe(t, &s);
        }
        // hook: position hold (crate::position) gives the law its reference
        let position = self.position.reference(t, &s, m.on_ground, observer);
        let mission_landing = self.position.landing();
        let landing_changed = mission_landing != self.mission_landing;
        self.mission_landing = mission_landing;
        let c = self.current.as_mut()?;
        let landed = active
            && c.law.is_ok()
            && ((r.landing && m.on_ground) || matches!(position, Some((_, true))));
        let (u, saturated) = match (&mut c.law, active) {
            // landed: the remaining motors at u_min (off with u_min = 0)
            (Ok(_), true) if landed => {
                let mut u = MotorVector::zeros();
                for j in c.faults.remaining_motors() {
                    u[j] = self.params.u_min;
                }
                (u, false)
            }
            (Ok(law), true) => {
                let recovered = c.recovery.as_mut().and_then(|rec| {
                    let (cmd, change) = rec.command(t, &upset, law, r3_ref, r3dot_ref);
                    if let Some(change) = change {
                        let what = format!("{} failed {}", c.allocation.vehicle, c.faults.label());
                        crate::upset::log_transition(t, &change, &what);
                        mode_changed = true;
                    }
                    cmd
                });
                let recovering = recovered.is_some();
                let observer = c.observer.as_mut().filter(|_| !recovering && !m.on_ground);
                let cmd = match (recovered, observer) {
                    (Some(cmd), _) => cmd,
                    (None, Some(o)) => {
                        let r = match &position {
                            Some((reference, false)) => *reference,
                            _ => LawReference::altitude(r3_ref, r3dot_ref),
                        };
                        let cmd = law.command_to(&s, &o.compensate(law, &s, r));
                        o.sent(&s, &cmd.u);
                        cmd
                    }
                    (None, None) => match (&position, &c.guidance) {
                        (Some((reference, false)), _) => law.command_to(&s, reference),
                        // landing: the horizontal velocity too
                        (_, Some(g)) if r.landing => law.command_to(
                            &s,
                            &g.reference(
                                &s,
                                s[8].max(0.0) / Landing::default().speed,
                                LawReference::altitude(r3_ref, r3dot_ref),
                            ),
                        ),
                        _ => law.command(&s, r3_ref, r3dot_ref),
                    },
                };
                // a change of mode: the observer starts again
                if recovering || m.on_ground || landing_changed {
                    if let Some(o) = c.observer.as_mut() {
                        o.reset();
                    }
                }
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
        let changed = saturated != self.saturated || mode_changed || landed != self.landed;
        self.saturated = saturated;
        self.landed = landed;
        let mut cmd = convert::motor_speeds_msg(t, c.kind, &u);
        cmd.header.stamp = m.header.stamp.clone();
        if self.params.command_period > 0.0 {
            self.held = Some((t, cmd.clone()));
        }
        Some((cmd, changed))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::{Allocator, State};
    use multirotor_ros::{ParamValues, Parameters};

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
    fn the_stabilizer_takes_the_vehicle_by_name_with_the_allocation() {
        let y6 =
            std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../vehicles/y6.yaml"))
                .unwrap();
        let vehicle = multirotor_model::vehicle::from_text(&y6).unwrap();
        let alloc = |f: &Frame, failed: &[u32]| {
            let a = Allocator::new(f.clone(), FaultSet::new(f.kind(), failed).unwrap())
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            convert::allocation_msg(0.0, &a)
        };
        let m = alloc(&vehicle, &[2]);
        assert_eq!(m.frame, "y6");
        assert_eq!(m.operating_point, msg::Allocation::OPERATING_POINT_GENERAL);
        // without a vehicle parameter: refused with the reason, nothing designed
        let mut plain = Stabilizer::new(defaults());
        let e = plain.on_allocation(&m).unwrap_err();
        assert!(e.contains("'y6'") && e.contains("vehicle parameter"), "{e}");
        // with it: designed for its own file
        let mut p = defaults();
        p.vehicle = Some(vehicle.clone());
        let mut s = Stabilizer::new(p);
        assert_eq!(s.on_allocation(&m), Ok(true));
        // and an allocation for another vehicle or a thesis frame is refused
        let e = s
            .on_allocation(&allocation(FrameKind::Hexa, &[1]))
            .unwrap_err();
        assert!(e.contains("this node flies the vehicle 'y6'"), "{e}");
        let x8 = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../vehicles/x8_coax.yaml"
        ))
        .unwrap();
        let other = alloc(&multirotor_model::vehicle::from_text(&x8).unwrap(), &[]);
        let e = s.on_allocation(&other).unwrap_err();
        assert!(e.contains("'x8_coax'") && e.contains("'y6'"), "{e}");
    }

    #[test]
    fn a_command_period_holds_the_command_between_periods() {
        let mut p = defaults();
        p.command_period = 0.004;
        let mut s = Stabilizer::new(p);
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        let at = |t: f64, theta: f64| {
            convert::state_msg(t, &State::at_rest([0.0, theta, 0.0], [0.0, 0.0, 3.0]), &[])
        };
        let (first, _) = s.on_state(&at(0.0, 0.0)).unwrap();
        // 1, 2, 3 ms later the same command, stamped with each state
        for k in 1..4 {
            let st = at(k as f64 * 1e-3, 0.01);
            let (held, _) = s.on_state(&st).unwrap();
            assert_eq!(held.rpm, first.rpm);
            assert_eq!(held.header.stamp, st.header.stamp);
        }
        // 4 ms: a new one, for the tilted state
        let (next, _) = s.on_state(&at(0.004, 0.01)).unwrap();
        assert_ne!(next.rpm, first.rpm);
        let mut v = ParamValues::defaults::<StabilizerParams>();
        v.0.insert(
            "command_period".into(),
            multirotor_ros::ParameterValue::Double(-1.0),
        );
        let e = StabilizerParams::from_values(&v).unwrap_err().to_string();
        assert!(e.contains("command_period"), "{e}");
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
    fn a_vehicle_that_cannot_hold_lands_and_stops_its_motors_on_the_ground() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Hexa, &[1, 2]))
            .unwrap();
        assert!(
            s.status().message.contains("cannot hold: landing"),
            "{}",
            s.status().message
        );
        let air = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        let (cmd, _) = s.on_state(&air).unwrap();
        assert!(cmd.rpm[2] > 1000.0, "{:?}", cmd.rpm);
        // one second later at 3 m the reference is 0.3 m lower: less thrust
        let later = convert::state_msg(1.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        let (lower, _) = s.on_state(&later).unwrap();
        assert!(
            lower.rpm[2] < cmd.rpm[2],
            "{:?} vs {:?}",
            lower.rpm,
            cmd.rpm
        );
        let mut ground = convert::state_msg(12.0, &State::at_rest([0.0; 3], [0.0; 3]), &[]);
        ground.on_ground = true;
        let (off, _) = s.on_state(&ground).unwrap();
        assert!(off.rpm.iter().all(|&w| w == 0.0), "{:?}", off.rpm);
        // a vehicle that can hold does not land
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        assert!(!s.status().message.contains("landing"));
        let (on, _) = s.on_state(&ground).unwrap();
        assert!(on.rpm[1] > 1000.0);
        // and with land_when_cannot_hold false the pair keeps trying
        let mut p = defaults();
        p.land = false;
        let mut s = Stabilizer::new(p);
        s.on_allocation(&allocation(FrameKind::Hexa, &[1, 2]))
            .unwrap();
        assert!(!s.status().message.contains("landing"));
    }

    /// The typed fields of issue 9: the operating point the gain is
    /// designed at and its tilt margin; cannot_hold, landing and landed.
    #[test]
    fn the_status_says_the_operating_point_and_the_landing() {
        let physical = |kind, failed: &[u32]| {
            let a = Allocator::new(Frame::physical(kind), FaultSet::new(kind, failed).unwrap())
                .unwrap()
                .solve(&FlightState::hover())
                .unwrap();
            convert::allocation_msg(0.0, &a)
        };
        let mut s = Stabilizer::new(defaults());
        // octo {1,3,5}: infeasible at the thesis's point, flown at the static
        // point with the largest tilt margin (spinning)
        let m = physical(FrameKind::Octo, &[1, 3, 5]);
        assert_eq!(
            m.operating_point,
            msg::Allocation::OPERATING_POINT_TILT_MARGIN
        );
        s.on_allocation(&m).unwrap();
        let st = s.status();
        assert!(st.controllable, "{}", st.message);
        assert_eq!(
            st.operating_point,
            msg::Allocation::OPERATING_POINT_TILT_MARGIN
        );
        assert!((st.tilt_margin - m.tilt_margin).abs() < 1e-6 && st.tilt_margin > 100.0);
        assert!(!st.cannot_hold && !st.landing && !st.landed);
        // hexa {1}: the thesis's point, with a margin
        s.on_allocation(&physical(FrameKind::Hexa, &[1])).unwrap();
        let st = s.status();
        assert_eq!(st.operating_point, msg::Allocation::OPERATING_POINT_THESIS);
        assert!(st.tilt_margin > 100.0 && !st.cannot_hold);
        // hexa {1,2}: margin 0 at every static point: cannot hold, lands
        s.on_allocation(&physical(FrameKind::Hexa, &[1, 2]))
            .unwrap();
        let st = s.status();
        assert_eq!(st.tilt_margin, 0.0);
        assert!(st.cannot_hold && st.landing && !st.landed, "{st:?}");
        let air = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 3.0]), &[]);
        let (_, changed) = s.on_state(&air).unwrap();
        assert!(!changed && !s.status().landed);
        let mut ground = convert::state_msg(11.0, &State::at_rest([0.0; 3], [0.0; 3]), &[]);
        ground.on_ground = true;
        let (off, changed) = s.on_state(&ground).unwrap();
        assert!(changed, "landing is news for the status");
        assert!(off.rpm.iter().all(|&w| w == 0.0), "{:?}", off.rpm);
        let st = s.status();
        assert!(st.cannot_hold && st.landed && !st.landing, "{st:?}");
        // without the landing it says it cannot hold, and does not land
        let mut p = defaults();
        p.land = false;
        let mut s = Stabilizer::new(p);
        s.on_allocation(&physical(FrameKind::Hexa, &[1, 2]))
            .unwrap();
        let (_, _) = s.on_state(&ground).unwrap();
        let st = s.status();
        assert!(st.cannot_hold && !st.landing && !st.landed, "{st:?}");
    }

    #[test]
    fn an_upset_engages_recovery_in_the_status_and_a_level_state_hands_back() {
        let mut s = Stabilizer::new(defaults());
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        let level = convert::state_msg(0.0, &State::at_rest([0.0; 3], [0.0, 0.0, 50.0]), &[]);
        let (_, changed) = s.on_state(&level).unwrap();
        assert!(!changed && !s.status().recovering);
        // upside down
        let flipped = convert::state_msg(
            0.1,
            &State::at_rest([0.0, 0.0, std::f64::consts::PI], [0.0, 0.0, 50.0]),
            &[],
        );
        let (cmd, changed) = s.on_state(&flipped).unwrap();
        assert!(changed);
        let st = s.status();
        assert!(st.recovering, "{st:?}");
        assert!(
            st.recovery_reason.contains("tilt"),
            "{}",
            st.recovery_reason
        );
        assert!(
            st.message.contains("upset recovery flying"),
            "{}",
            st.message
        );
        assert!(
            cmd.rpm.iter().all(|w| w.is_finite() && *w >= 0.0),
            "{:?}",
            cmd.rpm
        );
        // at θ = π/2 exactly the Euler fields are refused by (3.19) but the
        // quaternion of the plant's chart is flown
        let mut side = convert::state_msg(
            0.2,
            &State::at_rest([0.0, std::f64::consts::FRAC_PI_2, 0.0], [0.0, 0.0, 50.0]),
            &[],
        );
        side.attitude_chart = msg::MultirotorState::ATTITUDE_CHART_QUATERNION;
        assert!(s.on_state(&side).is_some());
        assert!(s.status().recovering);
        // a new allocation mid-recovery carries on recovering
        s.on_allocation(&allocation(FrameKind::Hexa, &[])).unwrap();
        assert!(s.status().recovering);
        // level and still: handed back
        let level =
            convert::state_msg(0.3, &State::at_rest([0.4, 0.0, 0.0], [0.0, 0.0, 50.0]), &[]);
        let (_, changed) = s.on_state(&level).unwrap();
        assert!(changed);
        let st = s.status();
        assert!(!st.recovering && st.recovery_reason.is_empty(), "{st:?}");
        // with recovery off the linear law flies whatever the attitude
        let mut p = defaults();
        p.recovery = false;
        let mut s = Stabilizer::new(p);
        s.on_allocation(&allocation(FrameKind::Hexa, &[1])).unwrap();
        s.on_state(&flipped).unwrap();
        assert!(!s.status().recovering);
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
}
