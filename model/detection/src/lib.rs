//! Finding failed motors from the flight: the top layer, built on the
//! thesis's model (`multirotor_thesis`: the dynamics the detector predicts
//! with), the control laws (`multirotor_control`) and the simulation
//! (`multirotor_sim`: the IMU it reads, the closed loop it is tried in).
//! docs/detection.md.
//!
//! The fourth layer of four (docs/layout.md):
//!
//! ```text
//! multirotor_thesis ← multirotor_control ← multirotor_sim ← multirotor_detection
//! ```
//!
//! - [`detect`]: the detector, from measured accelerations against what the
//!   commanded motor inputs should produce;
//! - [`detect_flight`]: a simulated hover in which the controller side is not
//!   told the fault set: the allocator and the stabilizer are re-designed for
//!   the set the detector reports; and the sweep of it over fault sets.

pub mod detect;
pub mod detect_flight;
