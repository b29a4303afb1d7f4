//! Position hold, goals and landing in the stabilizer node
//! ([`multirotor_model::position`], docs/position.md): the mission (where to
//! hold, the move to a goal, landing, landed) and the position loop of the
//! current law, kept beside [`crate::stabilizer::Stabilizer`] with small hooks
//! there.

use multirotor_model::{
    position::{yaw_of_quaternion, Mission, PositionLoop, PositionParams},
    DisturbanceObserver, Dynamics, FeedbackLaw, FlightState, Reference, RejectionParams,
    StateVector,
};
use multirotor_msgs::{geometry_msgs, msg};

/// The frame id a goal must carry.
pub const WORLD_FRAME: &str = "world";

/// Position hold of one stabilizer.
#[derive(Debug, Clone)]
pub struct PositionHold {
    enabled: bool,
    params: PositionParams,
    /// Created at the first state (hold where the vehicle is).
    mission: Option<Mission>,
    /// The loop of the current law, or why there is none.
    position_loop: Result<PositionLoop, String>,
    /// The last state's time and position.
    last: Option<(f64, [f64; 3])>,
    /// The position loop flew the last command.
    flying: bool,
    /// The operating point's yaw `ψ_op` where the law feeds yaw back (a
    /// goal's yaw is flown), None where yaw is given up or held.
    yaw_op: Option<f64>,
    /// The last state's yaw (rad).
    psi: f64,
    /// Disturbance rejection's tilt limit (docs/disturbance.md); None: the fixed `max_tilt`.
    rejection: Option<RejectionParams>,
}

impl PositionHold {
    pub fn new(enabled: bool, params: PositionParams) -> Self {
        PositionHold {
            enabled,
            params,
            mission: None,
            position_loop: Err("waiting for a law".into()),
            last: None,
            flying: false,
            yaw_op: None,
            psi: 0.0,
            rejection: None,
        }
    }

    /// Disturbance rejection on (its tilt limit from the next law) or off.
    pub fn set_rejection(&mut self, rejection: Option<RejectionParams>) {
        self.rejection = rejection;
    }

    /// The mission is descending to land.
    pub fn landing(&self) -> bool {
        self.mission.as_ref().is_some_and(Mission::landing)
    }

    /// New parameters (the mission is kept; its limits change with the next goal).
    pub fn set_params(&mut self, enabled: bool, params: PositionParams) {
        self.enabled = enabled;
        self.params = params;
        if let Some(m) = &self.mission {
            let hold = m.hold_position();
            let t = self.last.map_or(0.0, |(t, _)| t);
            let mut fresh = Mission::new(params, hold, t);
            if m.landed() || m.landing() {
                // a landing goes on with the new parameters from where it is
                if let Some((t, p)) = self.last {
                    fresh = Mission::new(params, p, t);
                    fresh.land(t, p);
                }
            }
            self.mission = Some(fresh);
        }
    }

    /// The law changed: the loop for it, or why position is not held
    /// (`cannot_hold`: it lands with its slow tilt poles instead).
    pub fn on_law(
        &mut self,
        dynamics: Option<&Dynamics>,
        law: Option<&FeedbackLaw>,
        cannot_hold: bool,
        altitude_hold: bool,
        flight_state: &FlightState,
    ) {
        self.yaw_op = law.filter(|l| l.yaw_controlled()).map(|l| l.op.x[0]);
        self.position_loop = match (dynamics, law) {
            _ if !altitude_hold => Err("position hold needs altitude_hold".into()),
            _ if cannot_hold => {
                Err("cannot hold the operating point: landing, no position hold".into())
            }
            _ if flight_state.c != 0.0 => Err(format!(
                "position hold needs a hover (c = 0), got c = {}",
                flight_state.c
            )),
            (Some(d), Some(l)) => PositionLoop::for_law(d, l, self.params, self.rejection.as_ref())
                .map_err(|e| e.to_string()),
            _ => Err("no law".into()),
        };
    }

    /// Simulated time went back (the plant started again): hold where the next state is.
    pub fn restart(&mut self) {
        self.mission = None;
    }

    /// The law's reference for a state, and whether the motors are to be
    /// off (landed); None when position is not held (the caller keeps its
    /// attitude-and-altitude reference). With a disturbance `observer` its
    /// estimate is taken off ([`DisturbanceObserver::position_reference`]).
    pub fn reference(
        &mut self,
        t: f64,
        s: &StateVector,
        on_ground: bool,
        observer: Option<&mut DisturbanceObserver>,
    ) -> Option<(Reference, bool)> {
        let p = [s[6], s[7], s[8]];
        self.last = Some((t, p));
        self.psi = s[0];
        self.flying = false;
        if !self.enabled {
            return None;
        }
        let params = self.params;
        let m = self
            .mission
            .get_or_insert_with(|| Mission::new(params, p, t));
        m.update(on_ground);
        let pl = self.position_loop.as_ref().ok()?;
        self.flying = true;
        let sp = m.setpoint(t);
        let mut reference = match observer {
            Some(o) => o.position_reference(pl, t, s, &sp, on_ground),
            None => pl.reference(s, &sp, on_ground),
        };
        if let (Some(psi_op), Some((psi, psi_dot))) = (self.yaw_op, m.yaw_setpoint(t)) {
            reference.psi = multirotor_model::linearize::wrap_angle(psi - psi_op);
            reference.psi_dot = psi_dot;
        }
        Some((reference, m.landed()))
    }

    /// A `goal_pose`: frame `world`, finite, z > 0 the altitude, z = 0 keeps
    /// it. Its orientation's yaw is flown where the law feeds yaw back; where
    /// yaw is given up (type II) or held (one-sided authority) it is ignored
    /// and the answer says so; a zero quaternion gives no yaw. Ok(None): the
    /// goal being flown again (within 1 mm and 1 mrad), nothing changed.
    /// Err: the reason, nothing changed.
    pub fn on_goal(&mut self, g: &geometry_msgs::PoseStamped) -> Result<Option<String>, String> {
        if !self.enabled {
            return Err("position_hold is false".into());
        }
        if g.header.frame_id != WORLD_FRAME {
            return Err(format!(
                "frame_id `{}`: goals are in `{WORLD_FRAME}`",
                g.header.frame_id
            ));
        }
        let limits = match &self.position_loop {
            Ok(pl) => pl.move_limits(),
            Err(e) => return Err(format!("no position hold: {e}")),
        };
        let (Some((t, p)), Some(m)) = (self.last, self.mission.as_mut()) else {
            return Err("no state yet".into());
        };
        let goal = [g.pose.position.x, g.pose.position.y, g.pose.position.z];
        let q = &g.pose.orientation;
        let yaw = yaw_of_quaternion(q.x, q.y, q.z, q.w);
        let moved = m.goal(t, p, goal, &limits)?;
        let (turned, yaw_text) = match (yaw, self.yaw_op) {
            (Some(y), Some(_)) => (m.set_yaw(t, self.psi, y), format!(", yaw {y:.3} rad")),
            (Some(_), None) => (
                false,
                ", its orientation ignored (yaw is given up or held at this operating point)"
                    .to_string(),
            ),
            (None, _) => (false, String::new()),
        };
        if !moved && !turned {
            return Ok(None);
        }
        let h = m.hold_position();
        Ok(Some(format!(
            "goal ({:.2}, {:.2}, {:.2}) m{yaw_text} accepted, {:.2} m to go",
            h[0],
            h[1],
            h[2],
            m.distance_to_go(p)
        )))
    }

    /// The `land` service: land where the vehicle is.
    pub fn on_land(&mut self) -> Result<String, String> {
        if !self.enabled {
            return Err("position_hold is false: nothing to land with".into());
        }
        if let Err(e) = &self.position_loop {
            return Err(format!("no position hold: {e}"));
        }
        let (Some((t, p)), Some(m)) = (self.last, self.mission.as_mut()) else {
            return Err("no state yet".into());
        };
        if m.landed() {
            return Ok("already landed".into());
        }
        m.land(t, p);
        Ok(format!(
            "landing at ({:.2}, {:.2}) from {:.2} m at {} m/s",
            p[0], p[1], p[2], self.params.landing_speed
        ))
    }

    /// Fill the status fields of position hold (schema revision 2).
    pub fn fill_status(&self, m: &mut msg::StabilizerStatus) {
        m.position_hold = self.enabled && self.position_loop.is_ok();
        if let (Some(mission), true) = (&self.mission, m.position_hold) {
            let h = mission.hold_position();
            m.hold_position = geometry_msgs::Point {
                x: h[0],
                y: h[1],
                z: h[2],
            };
            if let Some((t, p)) = self.last {
                m.distance_to_go = mission.distance_to_go(p);
                let sp = mission.setpoint(t);
                m.setpoint_position = geometry_msgs::Point {
                    x: sp.p[0],
                    y: sp.p[1],
                    z: sp.p[2],
                };
                m.setpoint_velocity = geometry_msgs::Vector3 {
                    x: sp.v[0],
                    y: sp.v[1],
                    z: sp.v[2],
                };
                if let (Some(_), Some((psi, _))) = (self.yaw_op, mission.yaw_setpoint(t)) {
                    m.yaw_from_goal = true;
                    m.yaw_setpoint = psi;
                }
            }
            if !m.yaw_from_goal {
                m.yaw_setpoint = self.yaw_op.unwrap_or(self.psi);
            }
            m.landing |= mission.landing();
            m.landed |= mission.landed();
        }
    }

    /// A sentence for the status message.
    pub fn text(&self) -> String {
        if !self.enabled {
            return String::new();
        }
        match (&self.position_loop, &self.mission) {
            (Err(e), _) => format!("; position not held: {e}"),
            (Ok(_), None) => "; position hold: waiting for a state".into(),
            (Ok(_), Some(m)) => {
                let h = m.hold_position();
                let what = if m.landed() {
                    "landed at"
                } else if m.landing() {
                    "landing at"
                } else {
                    "holding"
                };
                format!(
                    "; position hold: {what} ({:.2}, {:.2}, {:.2}) m",
                    h[0], h[1], h[2]
                )
            }
        }
    }

    /// The position loop flew the last command.
    pub fn flying(&self) -> bool {
        self.flying
    }
}

use crate::stabilizer::Stabilizer;

impl Stabilizer {
    /// A `goal_pose`; a refused one is noted in the status (`rejected_*`).
    /// Ok(true): accepted (publish the status).
    pub fn on_goal(&mut self, g: &geometry_msgs::PoseStamped) -> bool {
        match self.position.on_goal(g) {
            Ok(Some(text)) => {
                log::info!("{text}");
                true
            }
            // the goal being flown, again: nothing changed, nothing to say
            Ok(None) => false,
            Err(e) => {
                let text = format!("refusing a goal_pose: {e}; holding where it was");
                self.reject("goal_pose", e, text);
                false
            }
        }
    }

    /// The `land` service: (success, message).
    pub fn on_land(&mut self) -> (bool, String) {
        match self.position.on_land() {
            Ok(text) => {
                log::info!("{text}");
                (true, text)
            }
            Err(e) => {
                let text = format!("refusing to land: {e}");
                self.reject("land", e.clone(), text);
                (false, e)
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::{Allocator, FaultSet, Frame, FrameKind, State};
    use multirotor_ros::{convert, ParamValues, Parameters};

    use crate::params::StabilizerParams;

    fn stabilizer(kind: FrameKind, failed: &[u32]) -> Stabilizer {
        let p =
            StabilizerParams::from_values(&ParamValues::defaults::<StabilizerParams>()).unwrap();
        let mut s = Stabilizer::new(p);
        let a = Allocator::new(Frame::thesis(kind), FaultSet::new(kind, failed).unwrap())
            .unwrap()
            .solve(&FlightState::hover())
            .unwrap();
        s.on_allocation(&convert::allocation_msg(0.0, &a)).unwrap();
        s
    }

    fn goal(frame: &str, x: f64, y: f64, z: f64) -> geometry_msgs::PoseStamped {
        let mut g = geometry_msgs::PoseStamped::default();
        g.header.frame_id = frame.into();
        g.pose.position = geometry_msgs::Point { x, y, z };
        g
    }

    fn at(t: f64, r: [f64; 3], on_ground: bool) -> msg::MultirotorState {
        let mut m = convert::state_msg(t, &State::at_rest([0.0; 3], r), &[]);
        m.on_ground = on_ground;
        m
    }

    #[test]
    fn goals_land_and_take_off_show_in_the_status() {
        let mut s = stabilizer(FrameKind::Hexa, &[1]);
        let (hover, _) = s.on_state(&at(0.0, [0.0, 0.0, 3.0], false)).unwrap();
        let st = s.status();
        assert!(st.position_hold, "{}", st.message);
        assert_eq!((st.hold_position.z, st.distance_to_go), (3.0, 0.0));
        // refused: another frame, not finite, too far; nothing changes
        for (g, why) in [
            (goal("map", 2.0, -1.0, 4.0), "frame_id"),
            (goal("world", f64::NAN, -1.0, 4.0), "finite"),
            (goal("world", 500.0, 0.0, 4.0), "max_goal_distance"),
        ] {
            assert!(!s.on_goal(&g));
            let st = s.status();
            assert_eq!(st.rejected_input, "goal_pose");
            assert!(st.rejected_reason.contains(why), "{}", st.rejected_reason);
            assert_eq!(st.hold_position.x, 0.0);
        }
        // z = 0 keeps the altitude
        assert!(s.on_goal(&goal("world", 2.0, -1.0, 0.0)));
        let st = s.status();
        assert_eq!(
            (st.hold_position.x, st.hold_position.y, st.hold_position.z),
            (2.0, -1.0, 3.0)
        );
        assert!((st.distance_to_go - 5f64.sqrt()).abs() < 1e-9);
        // a second later the move has begun: the command tilts towards +x
        let (moving, _) = s.on_state(&at(1.0, [0.0, 0.0, 3.0], false)).unwrap();
        assert_ne!(moving.rpm, hover.rpm);
        // land: descending, then landed on the ground with the motors off
        assert!(s.on_land().0);
        assert!(s.status().landing && !s.status().landed);
        let (off, _) = s.on_state(&at(20.0, [0.0, 0.0, 0.0], true)).unwrap();
        assert!(off.rpm.iter().all(|&w| w == 0.0), "{:?}", off.rpm);
        let st = s.status();
        assert!(st.landed && !st.landing, "{st:?}");
        assert!(st.message.contains("landed at"), "{}", st.message);
        // z = 0 on the ground is refused; z > 0 takes off
        assert!(!s.on_goal(&goal("world", 0.0, 0.0, 0.0)));
        assert!(s.on_goal(&goal("world", 0.0, 0.0, 2.0)));
        let (up, _) = s.on_state(&at(21.0, [0.0, 0.0, 0.0], true)).unwrap();
        assert!(up.rpm[1] > 1000.0, "{:?}", up.rpm);
        assert!(!s.status().landed);
    }

    #[test]
    fn a_vehicle_that_cannot_hold_is_not_position_held_and_position_hold_can_be_off() {
        let mut s = stabilizer(FrameKind::Hexa, &[1, 2]);
        s.on_state(&at(0.0, [0.0, 0.0, 3.0], false)).unwrap();
        let st = s.status();
        assert!(!st.position_hold);
        assert!(
            st.message.contains("position not held: cannot hold"),
            "{}",
            st.message
        );
        assert!(!s.on_goal(&goal("world", 1.0, 0.0, 3.0)));
        let mut v = ParamValues::defaults::<StabilizerParams>();
        v.0.insert(
            "position_hold".into(),
            multirotor_ros::ParameterValue::Boolean(false),
        );
        let mut s = stabilizer(FrameKind::Hexa, &[1]);
        s.on_params(StabilizerParams::from_values(&v).unwrap());
        s.on_state(&at(0.0, [0.0, 0.0, 3.0], false)).unwrap();
        assert!(!s.status().position_hold);
        v.0.insert(
            "position_poles".into(),
            multirotor_ros::ParameterValue::DoubleArray(vec![0.5, -1.0]),
        );
        let e = StabilizerParams::from_values(&v).unwrap_err().to_string();
        assert!(e.contains("position_poles"), "{e}");
    }
}
