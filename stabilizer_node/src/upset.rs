//! The stabilizer's side of upset recovery ([`multirotor_model::recovery`],
//! docs/recovery.md): the attitude a state message describes, in either of
//! the plant's charts, and the log lines of the mode changes.

use multirotor_model::{
    dynamics::StateVector,
    recovery::{Transition, Upset},
    ModelError,
};
use multirotor_msgs::msg;
use multirotor_ros::convert;

/// The simulated time, the 12-state and the attitude for recovery of a state
/// message. In the Euler chart everything comes from the Euler fields; in
/// the quaternion chart (`attitude_chart`, or Euler fields at θ = ±π/2
/// (3.19)) the attitude is the message's `orientation` and `body_rates`, and
/// the 12-state its finite Euler view. Refuses what is not finite.
pub fn state_of(m: &msg::MultirotorState) -> Result<(f64, StateVector, Upset), ModelError> {
    let quaternion = || {
        let q = &m.orientation;
        let w = &m.body_rates;
        Upset::new(
            [q.w, q.x, q.y, q.z],
            [w.x, w.y, w.z],
            m.psi,
            m.position.z,
            m.velocity.z,
        )
    };
    match convert::state_from_msg(m) {
        Ok((t, s)) => {
            let upset = if m.attitude_chart == msg::MultirotorState::ATTITUDE_CHART_QUATERNION {
                quaternion().unwrap_or_else(|| Upset::of_euler(&s))
            } else {
                Upset::of_euler(&s)
            };
            Ok((t, s, upset))
        }
        Err(e @ ModelError::SingularAttitude { .. }) => {
            // θ at ±π/2: the Euler fields are the plant's finite view and the
            // quaternion is the attitude
            let upset = quaternion().ok_or(e)?;
            let s = StateVector::from([
                m.psi,
                m.theta,
                m.phi,
                m.psi_dot,
                m.theta_dot,
                m.phi_dot,
                m.position.x,
                m.position.y,
                m.position.z,
                m.velocity.x,
                m.velocity.y,
                m.velocity.z,
            ]);
            if s.iter().any(|v| !v.is_finite()) {
                return Err(ModelError::NotFinite {
                    what: "state",
                    value: f64::NAN,
                });
            }
            Ok((m.header.stamp.as_secs_f64(), s, upset))
        }
        Err(e) => Err(e),
    }
}

/// Log a change of mode on /rosout: entry as a warning with the reason, exit as info.
pub fn log_transition(t: f64, change: &Transition, what: &str) {
    match change {
        Transition::Entered(why) => log::warn!(
            "t = {t:.3} s: upset recovery engaged ({what}): {why}; the nonlinear reduced-attitude \
             law points the thrust axis up first, yaw given up"
        ),
        Transition::Exited { duration } => log::info!(
            "t = {t:.3} s: upset recovery done after {duration:.3} s ({what}): back inside the linear \
             law's region, handing back to Theorem 8's K (heading held where it is)"
        ),
    }
}
