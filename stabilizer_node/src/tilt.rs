//! Which tilt directions the law can take back within the motor limits.

use multirotor_model::{FeedbackLaw, TiltDirection};
use multirotor_msgs::msg;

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
    pub fn text(&self) -> String {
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

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_model::{
        scenario::stabilizer_for, Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind,
        StabilizerConfig,
    };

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
