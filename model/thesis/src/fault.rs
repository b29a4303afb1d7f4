//! Fault sets: motors that have completely failed and stopped
//! (Definitions 7, 8, (4.23)–(4.25)).
//!
//! A failed motor's column is deleted from `S_rot`, `S_tra` and `Q`; the plant
//! gives it zero thrust and moment whatever it is commanded.
//!
//! A fault set of valid motor numbers is a fact, up to every motor of the
//! frame: the thesis treats n ≤ 2p − 2 ([`FaultSet::within_thesis`]), but a
//! vehicle can lose more, and then the allocation says it is infeasible and why.
//! Only motor numbers the frame does not have, and (from outside,
//! [`FaultSet::from_list`]) a motor listed twice, are refused.

use serde::{Deserialize, Serialize};

use crate::error::ModelError;
use crate::frame::{FrameKind, Mat3xN, MotorVector, MAX_MOTORS};

/// A validated set of failed motors of one frame. Cannot hold motor 0 or a
/// motor the frame does not have.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(try_from = "FaultSetRepr", into = "FaultSetRepr")]
pub struct FaultSet {
    kind: FrameKind,
    /// Bit i set = motor i+1 failed.
    mask: u16,
}

#[derive(Serialize, Deserialize)]
struct FaultSetRepr {
    frame: FrameKind,
    failed_motors: Vec<u32>,
}

impl TryFrom<FaultSetRepr> for FaultSet {
    type Error = ModelError;
    fn try_from(r: FaultSetRepr) -> Result<Self, ModelError> {
        FaultSet::new(r.frame, &r.failed_motors)
    }
}
impl From<FaultSet> for FaultSetRepr {
    fn from(f: FaultSet) -> Self {
        FaultSetRepr {
            frame: f.kind,
            failed_motors: f.failed_motors().iter().map(|&m| m as u32).collect(),
        }
    }
}

impl FaultSet {
    /// No failed motor.
    pub fn none(kind: FrameKind) -> Self {
        FaultSet { kind, mask: 0 }
    }

    /// From 1-based motor numbers. Duplicates are one failure; motor 0 or a
    /// number above 2p is an error.
    pub fn new(kind: FrameKind, failed_motors: &[u32]) -> Result<Self, ModelError> {
        let mut mask = 0u16;
        for &m in failed_motors {
            if m == 0 || m as usize > kind.motors() {
                return Err(ModelError::UnknownMotor {
                    motor: m,
                    frame: kind.name(),
                    motors: kind.motors(),
                });
            }
            mask |= 1 << (m - 1);
        }
        Ok(FaultSet { kind, mask })
    }

    /// From a list given from outside (a message, a command line): like
    /// [`FaultSet::new`], but a motor listed twice is refused too (it is a
    /// typo, not a fact). Any number of failures up to every motor is taken.
    pub fn from_list(kind: FrameKind, failed_motors: &[u32]) -> Result<Self, ModelError> {
        let f = Self::new(kind, failed_motors)?;
        if f.count() != failed_motors.len() {
            let mut twice: Vec<u32> = failed_motors
                .iter()
                .copied()
                .filter(|m| failed_motors.iter().filter(|&&x| x == *m).count() > 1)
                .collect();
            twice.sort_unstable();
            twice.dedup();
            let list: Vec<String> = twice.iter().map(|m| m.to_string()).collect();
            return Err(ModelError::InvalidParameter {
                name: "failed_motors".into(),
                reason: format!(
                    "motor {} listed more than once in {:?}",
                    list.join(", "),
                    failed_motors
                ),
            });
        }
        Ok(f)
    }

    /// Every fault set of the frame, from none to every motor failed (2^2p).
    pub fn all(kind: FrameKind) -> Vec<FaultSet> {
        let n = kind.motors();
        let mut sets: Vec<FaultSet> = (0..(1u32 << n))
            .map(|m| FaultSet {
                kind,
                mask: m as u16,
            })
            .collect();
        sets.sort_by_key(|f| (f.count(), f.failed_motors()));
        sets
    }

    /// From a bit mask (bit i = motor i+1), used to enumerate fault sets.
    pub fn from_mask(kind: FrameKind, mask: u16) -> Result<Self, ModelError> {
        let allowed = ((1u32 << kind.motors()) - 1) as u16;
        if mask & !allowed != 0 {
            return Err(ModelError::UnknownMotor {
                motor: (16 - (mask & !allowed).leading_zeros()),
                frame: kind.name(),
                motors: kind.motors(),
            });
        }
        Ok(FaultSet { kind, mask })
    }

    /// Every fault set the thesis allows for the frame (n ≤ 2p − 2; hexa n ≤ 3),
    /// including the empty one, in order of n then index.
    pub fn all_in_thesis(kind: FrameKind) -> Vec<FaultSet> {
        let n = kind.motors();
        let mut sets: Vec<FaultSet> = (0..(1u32 << n))
            .map(|m| FaultSet {
                kind,
                mask: m as u16,
            })
            .filter(|f| f.count() <= kind.max_failures_in_thesis())
            .collect();
        sets.sort_by_key(|f| (f.count(), f.failed_motors()));
        sets
    }

    pub fn kind(&self) -> FrameKind {
        self.kind
    }
    pub fn mask(&self) -> u16 {
        self.mask
    }
    /// Number of failures n.
    pub fn count(&self) -> usize {
        self.mask.count_ones() as usize
    }
    pub fn is_empty(&self) -> bool {
        self.mask == 0
    }
    /// Is motor `j` (0-based) failed?
    pub fn is_failed(&self, j: usize) -> bool {
        j < MAX_MOTORS && self.mask & (1 << j) != 0
    }
    /// Failed motors, 1-based, ascending (i1 < i2 < … < in).
    pub fn failed_motors(&self) -> Vec<u8> {
        (0..self.kind.motors())
            .filter(|&j| self.is_failed(j))
            .map(|j| j as u8 + 1)
            .collect()
    }
    /// Remaining motors, 0-based, ascending: the entries of `u_{2p−n}^{i1…in}` (4.23).
    pub fn remaining_motors(&self) -> Vec<usize> {
        (0..self.kind.motors())
            .filter(|&j| !self.is_failed(j))
            .collect()
    }
    /// Is this within what the thesis treats (n ≤ 2p − 2, hexa n ≤ 3)?
    pub fn within_thesis(&self) -> bool {
        self.count() <= self.kind.max_failures_in_thesis()
    }

    /// `S^{i1…in}`: the matrix with the failed columns zeroed (the column
    /// deletion of (4.24)–(4.25), kept in place so indices stay 1-based motor numbers).
    pub fn delete_columns(&self, s: &Mat3xN) -> Mat3xN {
        let mut out = *s;
        for j in 0..MAX_MOTORS {
            if self.is_failed(j) || j >= self.kind.motors() {
                out.column_mut(j).fill(0.0);
            }
        }
        out
    }

    /// What the motors produce: failed ones give nothing whatever they are commanded.
    pub fn apply(&self, u: &MotorVector) -> MotorVector {
        let mut out = *u;
        for j in 0..MAX_MOTORS {
            if self.is_failed(j) || j >= self.kind.motors() {
                out[j] = 0.0;
            }
        }
        out
    }

    /// Refuse a fault set meant for another frame.
    pub fn check_frame(&self, kind: FrameKind) -> Result<(), ModelError> {
        if self.kind != kind {
            return Err(ModelError::InvalidParameter {
                name: "fault_set".into(),
                reason: format!("fault set is for a {}, the frame is a {}", self.kind, kind),
            });
        }
        Ok(())
    }

    /// Human-readable label such as `{1,3}` or `{}`.
    pub fn label(&self) -> String {
        let list: Vec<String> = self.failed_motors().iter().map(|m| m.to_string()).collect();
        format!("{{{}}}", list.join(","))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn validation_and_remaining_motors() {
        let f = FaultSet::new(FrameKind::Hexa, &[1, 3, 5, 3]).unwrap();
        assert_eq!(f.count(), 3);
        assert_eq!(f.failed_motors(), vec![1, 3, 5]);
        assert_eq!(f.remaining_motors(), vec![1, 3, 5]);
        assert!(matches!(
            FaultSet::new(FrameKind::Quad, &[5]),
            Err(ModelError::UnknownMotor { motor: 5, .. })
        ));
        assert!(FaultSet::new(FrameKind::Quad, &[0]).is_err());
        assert!(FaultSet::from_mask(FrameKind::Quad, 0b1_0000).is_err());
    }

    #[test]
    fn a_list_from_outside_refuses_duplicates_and_takes_every_motor() {
        assert!(matches!(
            FaultSet::from_list(FrameKind::Hexa, &[2, 2]),
            Err(ModelError::InvalidParameter { ref reason, .. }) if reason.contains("motor 2 listed more than once")
        ));
        let all = FaultSet::from_list(FrameKind::Hexa, &[1, 2, 3, 4, 5, 6]).unwrap();
        assert_eq!(all.count(), 6);
        assert!(all.remaining_motors().is_empty());
        assert!(!all.within_thesis());
        assert!(FaultSet::from_list(FrameKind::Quad, &[5]).is_err());
        assert_eq!(FaultSet::all(FrameKind::Quad).len(), 16);
        assert_eq!(FaultSet::all(FrameKind::Octo).len(), 256);
    }

    #[test]
    fn thesis_fault_set_counts() {
        // quad: C(4,0..2) = 1+4+6; hexa: C(6,0..3) = 1+6+15+20; octo: C(8,0..6) = 256-8-1
        assert_eq!(FaultSet::all_in_thesis(FrameKind::Quad).len(), 11);
        assert_eq!(FaultSet::all_in_thesis(FrameKind::Hexa).len(), 42);
        assert_eq!(FaultSet::all_in_thesis(FrameKind::Octo).len(), 247);
    }

    #[test]
    fn serde_round_trip_validates() {
        let f = FaultSet::new(FrameKind::Octo, &[2, 5, 8]).unwrap();
        let s = serde_json::to_string(&f).unwrap();
        assert_eq!(serde_json::from_str::<FaultSet>(&s).unwrap(), f);
        assert!(
            serde_json::from_str::<FaultSet>(r#"{"frame":"quad","failed_motors":[9]}"#).is_err()
        );
    }
}
