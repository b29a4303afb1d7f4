//! Errors of the model: values, never panics.

use thiserror::Error;

/// Everything the model can refuse, with a reason a user can act on.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ModelError {
    /// det(B Î Bᵀ ω_ẋ) = −I11 I22 I33 cos θ vanishes (3.19), (3.25).
    #[error("pitch θ = {theta} rad is at or too near ±π/2, where det(B Î Bᵀ ω_ẋ) = −I11·I22·I33·cos θ = 0 (3.19): the Euler-angle equations are singular")]
    SingularAttitude { theta: f64 },
    /// A number that must be finite is NaN or infinite.
    #[error("{what} must be a finite number, got {value}")]
    NotFinite { what: &'static str, value: f64 },
    /// A motor number outside 1..=2p.
    #[error("motor {motor} does not exist on a {frame} (motors are numbered 1..={motors})")]
    UnknownMotor {
        motor: u32,
        frame: &'static str,
        motors: usize,
    },
    /// A vector of the wrong length.
    #[error("{what} has {got} entries, the {frame} has {expected} motors")]
    WrongLength {
        what: &'static str,
        got: usize,
        expected: usize,
        frame: &'static str,
    },
    /// A parameter out of its physical range.
    #[error("invalid parameter {name}: {reason}")]
    InvalidParameter { name: String, reason: String },
    /// The operating point cannot be stabilized with the requested structure.
    #[error("operating point not controllable: rank {rank} < {required} ({reason})")]
    Uncontrollable {
        rank: usize,
        required: usize,
        reason: String,
    },
    /// A linear system that has no unique solution.
    #[error("singular system: {0}")]
    Singular(String),
    /// The fault set leaves no flight state to allocate.
    #[error("infeasible: {0}")]
    Infeasible(String),
}

/// Reject non-finite numbers with their name (every layer checks its inputs
/// with it).
pub fn finite(what: &'static str, value: f64) -> Result<f64, ModelError> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(ModelError::NotFinite { what, value })
    }
}
