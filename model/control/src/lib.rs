//! The control laws we built on the thesis's model (`multirotor_thesis`):
//! Theorem 8's state feedback flown on the nonlinear plant within the motor
//! limits, and what goes beyond the thesis around it. No simulation here: a
//! law sees the vehicle only through a state vector or an [`Upset`].
//!
//! The second layer of four (docs/layout.md):
//!
//! ```text
//! multirotor_thesis ← multirotor_control ← multirotor_sim ← multirotor_detection
//! ```
//!
//! - [`feedback`]: `u = u_op − K δX` of Theorem 8 (the gain of
//!   `multirotor_thesis::gain`) within `[u_min, u_max]`, thrust, pitch and
//!   roll kept before yaw;
//! - [`position`]: the position loop around it (docs/position.md);
//! - [`rejection`]: its disturbance observer (docs/disturbance.md);
//! - [`recovery`]: the upset-recovery law outside the region where
//!   Theorem 8's linear law is trusted (docs/recovery.md); flying an upset
//!   through the simulation is `multirotor_sim::upset`.
//!
//! Within the layer, one way: position and recovery use feedback; rejection
//! uses position and feedback.

pub mod feedback;
pub mod landing;
pub mod position;
pub mod recovery;
pub mod rejection;
pub mod spin_down;

pub use feedback::{FeedbackLaw, Reference, Saturation, TiltDirection};
pub use position::{Mission, PositionLoop, PositionParams};
pub use recovery::{Recovery, RecoveryConfig, RecoveryLaw, Upset};
pub use rejection::{DisturbanceObserver, RejectionParams};
