//! Partial faults (beyond the thesis, which treats complete failures only;
//! docs/partial_faults.md): a motor that gives a fraction η of its thrust and
//! rotor moment (loss of effectiveness: a chipped or loose propeller, a weak
//! ESC), and a motor stuck at a speed whatever it is commanded (lock in place).
//!
//! What they do to the thesis's model:
//!
//! - a *degraded* motor j scales column j of `S_rot` and `S_tra`
//!   (3.32)–(3.41) by η_j ([`Frame::with_effectiveness`]). Its input `u_j`
//!   still runs from `u_min` to `u_max`; what it gives runs to `η_j u_max`.
//!   With η_j known, the allocation and the linearization are the thesis's
//!   on the scaled columns; the frame is no longer symmetric, so the
//!   allocator's general method chooses among the inputs, not Q (5.1)–(5.2);
//! - a *stuck* motor gives the constant `S_rot,j u_s`, `S_tra,j u_s`: for the
//!   allocation it is a failed motor whose constant wrench is moved to the
//!   right-hand side of (4.40)–(4.41) (the flight state less what the stuck
//!   motor already gives, [`allocate`]); for the stabilizer it is a motor
//!   at `u_s` in the operating point that the gain cannot move (its column
//!   of the linearization's G is not used, [`Linearization::remaining`]).
//!
//! A complete failure (η = 0, or stuck at 0 rpm) is the fault set's
//! ([`FaultSet`]), as in the thesis; a motor is failed, degraded or stuck,
//! one at a time.
//!
//! [`Linearization::remaining`]: crate::linearize::Linearization::remaining

use serde::{Deserialize, Serialize};

use crate::allocation::{Allocation, Allocator, FaultType, FlightState};
use crate::dynamics::Dynamics;
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::frame::{Frame, MotorVector, MAX_MOTORS};

/// Known partial faults of one vehicle, validated against its frame and
/// fault set by [`PartialFaults::new`]; empty = the thesis's world.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct PartialFaults {
    /// (motor, 1-based; effectiveness η in (0, 1)), ascending by motor.
    degraded: Vec<(u8, f64)>,
    /// (motor, 1-based; speed in rpm), ascending by motor.
    stuck: Vec<(u8, f64)>,
}

impl PartialFaults {
    /// No partial fault.
    pub fn none() -> Self {
        Self::default()
    }

    /// From (motor, η) and (motor, rpm) lists given from outside (a message,
    /// a command line). Refused, with the reason: a motor the frame does not
    /// have; a motor listed twice or in two kinds (failed, degraded, stuck);
    /// η outside (0, 1) (0 is a failure: `failed_motors`; 1 is no fault);
    /// a speed that is not finite, is 0 (a failure) or whose square is outside
    /// `[u_min, u_max]`.
    pub fn new(
        frame: &Frame,
        fault_set: &FaultSet,
        degraded: &[(u32, f64)],
        stuck: &[(u32, f64)],
    ) -> Result<Self, ModelError> {
        fault_set.check_frame(frame.kind())?;
        let n = frame.motors();
        let p = frame.params();
        let bad = |name: &str, reason: String| ModelError::InvalidParameter {
            name: name.into(),
            reason,
        };
        let mut seen = [None::<&'static str>; MAX_MOTORS];
        for j in fault_set.failed_motors() {
            seen[j as usize - 1] = Some("failed");
        }
        let mut check = |name: &'static str, kind: &'static str, m: u32| {
            if m == 0 || m as usize > n {
                return Err(ModelError::UnknownMotor {
                    motor: m,
                    frame: frame.name(),
                    motors: n,
                });
            }
            if let Some(other) = seen[m as usize - 1] {
                return Err(bad(
                    name,
                    if other == kind {
                        format!("motor {m} listed more than once")
                    } else {
                        format!("motor {m} is already {other}: a motor is failed, degraded or stuck, one at a time")
                    },
                ));
            }
            seen[m as usize - 1] = Some(kind);
            Ok(())
        };
        let mut out = PartialFaults::default();
        for &(m, eta) in degraded {
            check("degraded_motors", "degraded", m)?;
            if !(eta.is_finite() && eta > 0.0 && eta < 1.0) {
                return Err(bad(
                    "effectiveness",
                    format!("motor {m}: must be in (0, 1), got {eta} (0 is a failure: name it in failed_motors; 1 is no fault)"),
                ));
            }
            out.degraded.push((m as u8, eta));
        }
        for &(m, rpm) in stuck {
            check("stuck_motors", "stuck", m)?;
            let u = rpm * rpm;
            if !(rpm.is_finite() && rpm > 0.0) || u < p.u_min || u > p.u_max {
                return Err(bad(
                    "stuck_rpm",
                    format!(
                        "motor {m}: must be a positive speed whose square is within [u_min, u_max] = [{:e}, {:e}] rpm², got {rpm} rpm (0 rpm is a failure: name it in failed_motors)",
                        p.u_min, p.u_max
                    ),
                ));
            }
            out.stuck.push((m as u8, rpm));
        }
        out.degraded.sort_by_key(|d| d.0);
        out.stuck.sort_by_key(|d| d.0);
        Ok(out)
    }

    pub fn is_empty(&self) -> bool {
        self.degraded.is_empty() && self.stuck.is_empty()
    }
    /// (motor, η), ascending.
    pub fn degraded(&self) -> &[(u8, f64)] {
        &self.degraded
    }
    /// (motor, rpm), ascending.
    pub fn stuck(&self) -> &[(u8, f64)] {
        &self.stuck
    }
    /// η per motor (0-based index; 1 for every motor not degraded).
    pub fn effectiveness(&self) -> MotorVector {
        let mut e = MotorVector::repeat(1.0);
        for &(m, eta) in &self.degraded {
            e[m as usize - 1] = eta;
        }
        e
    }
    /// Is motor `j` (0-based) stuck? Its input (rpm²) if so.
    pub fn stuck_u(&self, j: usize) -> Option<f64> {
        self.stuck
            .iter()
            .find(|s| s.0 as usize == j + 1)
            .map(|s| s.1 * s.1)
    }
    /// The fault set with the stuck motors added: the motors the allocation
    /// and the gain cannot move.
    pub fn immovable(&self, fault_set: &FaultSet) -> Result<FaultSet, ModelError> {
        let mut motors: Vec<u32> = fault_set
            .failed_motors()
            .iter()
            .map(|&m| m as u32)
            .collect();
        motors.extend(self.stuck.iter().map(|s| s.0 as u32));
        FaultSet::new(fault_set.kind(), &motors)
    }
    /// A label such as `degraded 3:0.6, stuck 2:5130 rpm`, or empty.
    pub fn label(&self) -> String {
        let mut parts = Vec::new();
        if !self.degraded.is_empty() {
            let l: Vec<String> = self
                .degraded
                .iter()
                .map(|(m, e)| format!("{m}:{e}"))
                .collect();
            parts.push(format!("degraded {}", l.join(",")));
        }
        if !self.stuck.is_empty() {
            let l: Vec<String> = self.stuck.iter().map(|(m, r)| format!("{m}:{r}")).collect();
            parts.push(format!("stuck {} rpm", l.join(",")));
        }
        parts.join(", ")
    }
}

/// Parse `3:0.6,5:0.8` (motor:value pairs) as given on a command line.
pub fn parse_pairs(name: &str, text: &str) -> Result<Vec<(u32, f64)>, ModelError> {
    let bad = |reason: String| ModelError::InvalidParameter {
        name: name.into(),
        reason,
    };
    text.split(',')
        .filter(|s| !s.trim().is_empty())
        .map(|item| {
            let (m, v) = item
                .split_once(':')
                .ok_or_else(|| bad(format!("'{item}' is not MOTOR:VALUE")))?;
            let m: u32 = m
                .trim()
                .parse()
                .map_err(|_| bad(format!("'{m}' in '{item}' is not a motor number")))?;
            let v: f64 = v
                .trim()
                .parse()
                .map_err(|_| bad(format!("'{v}' in '{item}' is not a number")))?;
            Ok((m, v))
        })
        .collect()
}

/// What the controller assumes of a vehicle with known partial faults: the
/// frame's dynamics with the degraded columns scaled and the failed ones
/// deleted; a stuck motor's column is kept and it gives its speed whatever
/// it is commanded (`S_j u_s` at the operating point, where the
/// linearization is taken; the observers predict with it too).
pub fn controller_dynamics(
    frame: &Frame,
    fault_set: FaultSet,
    partial: &PartialFaults,
) -> Result<Dynamics, ModelError> {
    let f = if partial.degraded.is_empty() {
        frame.clone()
    } else {
        frame.with_effectiveness(&partial.effectiveness())?
    };
    let stuck_only = PartialFaults {
        degraded: Vec::new(),
        stuck: partial.stuck.clone(),
    };
    Ok(Dynamics::new(f, fault_set)?.with_partial_faults(&stuck_only))
}

/// Allocation (Theorems 4–6) for a flight state with known partial faults:
/// the degraded columns scaled ([`Frame::with_effectiveness`]) and each stuck
/// motor's constant contribution to the physical rows of (4.40)–(4.41)
/// taken off the right-hand side, the remaining motors solved for what is
/// left, the stuck ones set to their speed. Type I / II / infeasible is
/// decided on what is left. `tilt_margin_search` as
/// [`Allocator::with_tilt_margin_search`] (None: the allocator's default).
pub fn allocate(
    frame: &Frame,
    fault_set: FaultSet,
    partial: &PartialFaults,
    fs: &FlightState,
    tilt_margin_search: Option<bool>,
) -> Result<Allocation, ModelError> {
    let scaled = if partial.degraded.is_empty() {
        frame.clone()
    } else {
        frame.with_effectiveness(&partial.effectiveness())?
    };
    let with_search = |a: Allocator| match tilt_margin_search {
        Some(on) => a.with_tilt_margin_search(on),
        None => a,
    };
    if partial.stuck.is_empty() {
        let mut a = with_search(Allocator::new(scaled, fault_set)?).solve(fs)?;
        a.partial = partial.clone();
        return Ok(a);
    }
    fs.validate()?;
    // what the stuck motors give the physical rows at this attitude
    let full = Allocator::new(scaled.clone(), fault_set)?;
    let (phys, _) = full.physical_rows(fs)?;
    let mut given = [0.0; 4];
    for (r, g) in given.iter_mut().enumerate() {
        for j in 0..frame.motors() {
            if let Some(u) = partial.stuck_u(j) {
                *g += phys[(r, j)] * u;
            }
        }
    }
    let rest = FlightState {
        psi_ddot: fs.psi_ddot - given[0],
        theta_ddot: fs.theta_ddot - given[1],
        phi_ddot: fs.phi_ddot - given[2],
        c: fs.c - given[3],
        ..*fs
    };
    let movable = partial.immovable(&fault_set)?;
    let mut a = with_search(Allocator::new(scaled.clone(), movable)?).solve(&rest)?;
    a.fault_set = fault_set;
    a.flight_state = *fs;
    a.partial = partial.clone();
    a.psi_ddot += given[0];
    let stuck_list = partial.label();
    if let Some(u) = &mut a.u {
        for j in 0..frame.motors() {
            if let Some(us) = partial.stuck_u(j) {
                u[j] = us;
            }
        }
        if a.fault_type != FaultType::TypeI {
            // the spin where the drag balances the yaw torque of every motor, the stuck ones included
            if scaled.params().drag.is_some() {
                let d = Dynamics::new(scaled, fault_set)?;
                a.psi_dot_equilibrium = d.steady_yaw_rate(fs.theta, fs.phi, u);
            }
        }
    }
    a.message = if a.message.is_empty() {
        format!("{stuck_list}: the remaining motors hold what the stuck ones do not give")
    } else {
        format!("{}; {stuck_list}", a.message)
    };
    Ok(a)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameKind;

    fn hexa() -> Frame {
        Frame::physical(FrameKind::Hexa)
    }

    #[test]
    fn invalid_combinations_are_refused_with_the_reason() {
        let f = hexa();
        let one = FaultSet::new(FrameKind::Hexa, &[1]).unwrap();
        let err = |d: &[(u32, f64)], s: &[(u32, f64)]| {
            PartialFaults::new(&f, &one, d, s).unwrap_err().to_string()
        };
        assert!(err(&[(1, 0.5)], &[]).contains("already failed"));
        assert!(err(&[(2, 0.5)], &[(2, 4000.0)]).contains("already degraded"));
        assert!(err(&[(2, 0.5), (2, 0.6)], &[]).contains("more than once"));
        assert!(err(&[(7, 0.5)], &[]).contains("does not exist"));
        assert!(err(&[(2, 0.0)], &[]).contains("failed_motors"));
        assert!(err(&[(2, 1.0)], &[]).contains("no fault"));
        assert!(err(&[(2, f64::NAN)], &[]).contains("(0, 1)"));
        assert!(err(&[], &[(3, 0.0)]).contains("failure"));
        assert!(err(&[], &[(3, 1.0e5)]).contains("u_min, u_max"));
        let ok = PartialFaults::new(&f, &one, &[(5, 0.8), (3, 0.6)], &[(2, 4000.0)]).unwrap();
        assert_eq!(ok.degraded(), &[(3, 0.6), (5, 0.8)]);
        assert_eq!(ok.effectiveness()[2], 0.6);
        assert_eq!(ok.stuck_u(1), Some(16.0e6));
        assert_eq!(ok.label(), "degraded 3:0.6,5:0.8, stuck 2:4000 rpm");
        assert!(parse_pairs("degraded", "3:0.6,x").is_err());
        assert_eq!(
            parse_pairs("degraded", "3:0.6, 5:0.8").unwrap(),
            vec![(3, 0.6), (5, 0.8)]
        );
    }

    /// What a degraded motor gives at the allocation is what the healthy
    /// one would: η_j u_j = u_j(healthy) is one solution of the scaled rows,
    /// and every solution holds the same wrench.
    #[test]
    fn a_known_degraded_motor_is_asked_for_more_and_the_wrench_is_the_same() {
        let f = hexa();
        let none = FaultSet::none(FrameKind::Hexa);
        let fs = FlightState::hover();
        let healthy = Allocator::new(f.clone(), none).unwrap().solve(&fs).unwrap();
        let partial = PartialFaults::new(&f, &none, &[(3, 0.6)], &[]).unwrap();
        let a = allocate(&f, none, &partial, &fs, None).unwrap();
        assert_eq!(a.fault_type, FaultType::TypeI);
        assert_eq!(a.method, Some(crate::allocation::Method::General));
        let u = a.u.unwrap();
        let truth = Dynamics::new(
            f.with_effectiveness(&partial.effectiveness()).unwrap(),
            none,
        )
        .unwrap();
        let w = truth.motor_output(&truth.motor_inputs(&u));
        let w0 = Dynamics::new(f.clone(), none)
            .unwrap()
            .motor_output(&healthy.u.unwrap());
        assert!((w.torque() - w0.torque()).norm() < 1e-9 * w0.force().norm());
        assert!((w.force() - w0.force()).norm() < 1e-9 * w0.force().norm());
        // the weak motor is asked for more than its healthy share, none beyond u_max
        assert!(u[2] > healthy.u.unwrap()[2]);
        assert!(u.iter().all(|&x| x <= f.params().u_max));
        assert_eq!(a.partial, partial);
    }

    /// A stuck motor is a constant: the others make up the rest of the
    /// flight state, the stuck one stays at its speed.
    #[test]
    fn a_stuck_motor_is_held_constant_and_the_rest_make_up_the_wrench() {
        let f = hexa();
        let none = FaultSet::none(FrameKind::Hexa);
        let fs = FlightState::hover();
        let hover_rpm = f.hover_u().sqrt();
        let partial = PartialFaults::new(&f, &none, &[], &[(2, 1.2 * hover_rpm)]).unwrap();
        let a = allocate(&f, none, &partial, &fs, None).unwrap();
        assert!(a.is_feasible(), "{}", a.message);
        let u = a.u.unwrap();
        assert!((u[1] - 1.44 * f.hover_u()).abs() < 1e-6 * f.hover_u());
        let d = Dynamics::new(f.clone(), none).unwrap();
        let w = d.motor_output(&u);
        let weight = f.params().mass * f.params().g;
        assert!(w.torque().norm() < 1e-9 * weight, "{:?}", w.torque());
        assert!((w.force()[2] - weight).abs() < 1e-9 * weight);
        assert_eq!(a.fault_set, none);
        assert!(a.message.contains("stuck 2:"));
    }
}
