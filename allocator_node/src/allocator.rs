//! The allocator without DDS: the inputs (fault set, flight state, clock),
//! the last good allocation message, and the last refused input.

use log::Level;
use multirotor_model::{partial, Allocator, FaultSet, FlightState, Frame, PartialFaults};
use multirotor_msgs::msg;
use multirotor_ros::{
    convert::{self, Rejection},
    BoxError,
};

/// The allocator's state, without DDS: the inputs, the last good
/// allocation message and the note on the last rejected input.
pub struct AllocatorState {
    frame: Frame,
    faults: FaultSet,
    /// The partial faults the last fault set carried (docs/partial_faults.md).
    partial: PartialFaults,
    flight_state: FlightState,
    /// Simulated time of the last clock received (s).
    pub time: f64,
    /// The last good allocation, as solved.
    solved: msg::Allocation,
    /// The last input refused since the last one taken, if any.
    rejection: Option<Rejection>,
    /// `solved` with the rejection in its `rejected_*` fields and appended
    /// to its message: what is published.
    last: msg::Allocation,
}

impl AllocatorState {
    /// Hover with no fault.
    pub fn new(frame: Frame) -> Result<Self, BoxError> {
        let faults = FaultSet::none(frame.kind());
        let flight_state = FlightState::hover();
        let a = Allocator::new(frame.clone(), faults)?.solve(&flight_state)?;
        let solved = convert::allocation_msg(0.0, &a);
        Ok(AllocatorState {
            last: solved.clone(),
            solved,
            rejection: None,
            frame,
            faults,
            partial: PartialFaults::none(),
            flight_state,
            time: 0.0,
        })
    }

    /// The last good allocation; `rejected_input`, `rejected_reason` and
    /// `rejected_stamp` say which input was refused last, why and when (empty
    /// once an input is taken), and its `message` ends with the same
    /// (`rejected ...: reason; keeping ...`).
    pub fn allocation(&self) -> &msg::Allocation {
        &self.last
    }

    /// Say why an input was refused, on `/rosout` and in the next allocation:
    /// `input` (e.g. `flight_state {theta: 1.4, ...}`), `reason`, and the
    /// sentence `text` for people.
    pub fn reject(&mut self, input: String, reason: String, text: String) {
        log::warn!("{text}");
        self.rejection = Some(Rejection {
            input,
            reason,
            time: self.time,
            text,
        });
        self.compose();
    }

    fn compose(&mut self) {
        self.last = self.solved.clone();
        if let Some(r) = &self.rejection {
            self.last.message = if self.last.message.is_empty() {
                r.text.clone()
            } else {
                format!("{} | {}", self.last.message, r.text)
            };
            (
                self.last.rejected_input,
                self.last.rejected_reason,
                self.last.rejected_stamp,
            ) = r.fields();
        }
    }

    /// Solve for new inputs; on an error keep everything as it was. A
    /// flight state (a command) whose allocation is infeasible while the
    /// fault set can still hover is refused; a fault set (a fact) is always
    /// taken, infeasible or not.
    fn solve(
        &mut self,
        faults: FaultSet,
        partial: PartialFaults,
        fs: FlightState,
        command: bool,
    ) -> Result<(), String> {
        let a = partial::allocate(&self.frame, faults, &partial, &fs, None)
            .map_err(|e| e.to_string())?;
        if command && !a.is_feasible() {
            let can_hover =
                partial::allocate(&self.frame, faults, &partial, &FlightState::hover(), None)
                    .is_ok_and(|h| h.is_feasible());
            if can_hover {
                return Err(format!(
                    "the remaining motors {:?} cannot realize it within [u_min, u_max] ({})",
                    faults
                        .remaining_motors()
                        .iter()
                        .map(|j| j + 1)
                        .collect::<Vec<_>>(),
                    a.message
                ));
            }
        }
        self.faults = faults;
        self.partial = partial;
        self.flight_state = fs;
        self.solved = convert::allocation_msg(self.time, &a);
        self.rejection = None;
        self.compose();
        let m = &self.last;
        let level = if a.is_feasible() {
            Level::Info
        } else {
            Level::Warn
        };
        log::log!(
            level,
            "allocation for {} with failed motors {}{}: type {}, rpm {:?}, ψ̈ = {:.4} rad/s², cond {:.3e}{}",
            self.frame.name(),
            faults.label(),
            if self.partial.is_empty() {
                String::new()
            } else {
                format!(" ({})", self.partial.label())
            },
            convert::fault_type_label(m.fault_type),
            m.rpm.iter().map(|w| (w * 1e4).round() / 1e4).collect::<Vec<_>>(),
            m.psi_ddot,
            m.condition_number,
            if m.message.is_empty() {
                String::new()
            } else {
                format!(" ({})", m.message)
            }
        );
        Ok(())
    }

    /// A new fault set; true if it was taken. Refused (and noted): unknown
    /// or repeated motors, more failures than the frame is treated with.
    pub fn on_fault_set(&mut self, m: &msg::FaultSet) -> bool {
        let r = convert::faults_from_msg(&self.frame, m)
            .map_err(|e| e.to_string())
            .and_then(|(f, p)| self.solve(f, p, self.flight_state, false));
        match r {
            Ok(()) => true,
            Err(e) => {
                let input = format!("fault_set {:?}", m.failed_motors);
                let text = format!(
                    "rejected {input}: {e}; keeping failed motors {}",
                    self.faults.label()
                );
                self.reject(input, e, text);
                false
            }
        }
    }

    /// A new flight state; true if it was taken. Refused (and noted): NaN/∞,
    /// θ or φ at ±π/2, |c| > 100 m/s², or not realizable by the remaining
    /// motors within their limits.
    pub fn on_flight_state(&mut self, m: &msg::FlightState) -> bool {
        let r = convert::flight_state_from_msg(m)
            .map_err(|e| e.to_string())
            .and_then(|fs| self.solve(self.faults, self.partial.clone(), fs, true));
        match r {
            Ok(()) => true,
            Err(e) => {
                let fs = self.flight_state;
                let input = format!(
                    "flight_state {{theta: {}, phi: {}, psi_ddot: {}, theta_ddot: {}, phi_ddot: {}, c: {}}}",
                    m.theta, m.phi, m.psi_ddot, m.theta_ddot, m.phi_ddot, m.c,
                );
                let text = format!(
                    "rejected {input}: {e}; keeping {{theta: {}, phi: {}, psi_ddot: {}, theta_ddot: {}, phi_ddot: {}, c: {}}}",
                    fs.theta, fs.phi, fs.psi_ddot, fs.theta_ddot, fs.phi_ddot, fs.c
                );
                self.reject(input, e, text);
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::FrameKind;
    use multirotor_msgs::builtin_interfaces::Time;

    #[test]
    fn faults_flight_states_and_bad_input() {
        let mut st = AllocatorState::new(Frame::thesis(FrameKind::Hexa)).unwrap();
        assert_eq!(st.allocation().fault_type, msg::Allocation::NONE);
        assert!(st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![1],
            ..Default::default()
        }));
        let a = st.allocation().clone();
        assert_eq!(a.fault_type, msg::Allocation::TYPE_I);
        for j in [1, 2, 4, 5] {
            assert!((a.rpm[j] - 5233.8205).abs() < 1e-3, "{:?}", a.rpm);
        }
        // ω4 is zero to rounding (u4 ~ 1e-8 rpm²)
        assert_eq!(a.rpm[0], 0.0);
        assert!(a.rpm[3].abs() < 1e-3, "{:?}", a.rpm);
        // bad input keeps the last good allocation
        assert!(!st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![9],
            ..Default::default()
        }));
        assert!(!st.on_flight_state(&msg::FlightState {
            theta: f64::NAN,
            ..Default::default()
        }));
        assert!(!st.on_flight_state(&msg::FlightState {
            theta: std::f64::consts::FRAC_PI_2,
            ..Default::default()
        }));
        let kept = st.allocation();
        assert_eq!((&kept.rpm, &kept.failed_motors), (&a.rpm, &a.failed_motors));
        assert!(
            kept.rejected_input.starts_with("flight_state {theta: 1.57"),
            "{}",
            kept.rejected_input
        );
        assert!(kept.rejected_reason.contains("π/2"), "{kept:?}");
        // the text for people says the same
        assert!(
            kept.message.contains("rejected flight_state"),
            "{}",
            kept.message
        );
        // repeated motors, unknown motors, φ at π/2, huge c, a tilt the
        // motors cannot hold: refused, each with its reason
        for (failed, why) in [(vec![2, 2], "more than once"), (vec![0], "does not exist")] {
            assert!(!st.on_fault_set(&msg::FaultSet {
                failed_motors: failed.clone(),
                ..Default::default()
            }));
            assert_eq!(
                st.allocation().rejected_input,
                format!("fault_set {failed:?}")
            );
            assert!(
                st.allocation().rejected_reason.contains(why),
                "{failed:?}: {}",
                st.allocation().rejected_reason
            );
            assert_eq!(st.allocation().failed_motors, vec![1]);
        }
        for (fs, why) in [
            (
                msg::FlightState {
                    phi: -std::f64::consts::FRAC_PI_2,
                    ..Default::default()
                },
                "sideways",
            ),
            (
                msg::FlightState {
                    c: 150.0,
                    ..Default::default()
                },
                "beyond 100",
            ),
            (
                msg::FlightState {
                    theta: 1.4,
                    ..Default::default()
                },
                "cannot realize",
            ),
            (
                msg::FlightState {
                    c: f64::INFINITY,
                    ..Default::default()
                },
                "finite",
            ),
        ] {
            assert!(!st.on_flight_state(&fs), "{fs:?}");
            assert!(
                st.allocation().rejected_reason.contains(why),
                "{fs:?}: {}",
                st.allocation().rejected_reason
            );
            assert!(st.allocation().rejected_input.starts_with("flight_state {"));
            assert_eq!(st.allocation().rpm, a.rpm);
        }
        assert!(st.on_flight_state(&msg::FlightState {
            theta: 0.0873,
            ..Default::default()
        }));
        assert_eq!(st.allocation().flight_state.theta, 0.0873);
        assert_eq!(st.allocation().failed_motors, vec![1]);
        // an accepted input clears the note
        assert!(
            !st.allocation().message.contains("rejected"),
            "{}",
            st.allocation().message
        );
        assert_eq!(st.allocation().rejected_input, "");
        assert_eq!(st.allocation().rejected_reason, "");
        assert_eq!(st.allocation().rejected_stamp, Time::default());
        // a fault set (a fact) is taken even when it leaves nothing realizable
        assert!(st.on_fault_set(&msg::FaultSet {
            failed_motors: vec![1, 2, 3],
            ..Default::default()
        }));
        assert_eq!(st.allocation().fault_type, msg::Allocation::INFEASIBLE);
        assert!(!st.allocation().message.is_empty());
        assert!(st.allocation().condition_number.is_finite());
        assert!(st.allocation().u.iter().all(|u| u.is_finite()));
        // beyond the thesis's n ≤ 3, up to every motor: still a fact
        for failed in [vec![1, 2, 3, 4], vec![1, 2, 3, 4, 5, 6]] {
            assert!(st.on_fault_set(&msg::FaultSet {
                failed_motors: failed.clone(),
                ..Default::default()
            }));
            assert_eq!(st.allocation().failed_motors, failed);
            assert_eq!(st.allocation().fault_type, msg::Allocation::INFEASIBLE);
            assert!(!st.allocation().message.is_empty());
        }
    }
}
