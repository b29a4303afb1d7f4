//! The simulation harness: the plant integrated in time, what acts on it
//! beyond the model, the closed loop of the thesis's model
//! (`multirotor_thesis`) and our laws (`multirotor_control`), and the sweeps
//! that fly every fault set through it.
//!
//! The third layer of four (docs/layout.md):
//!
//! ```text
//! multirotor_thesis ← multirotor_control ← multirotor_sim ← multirotor_detection
//! ```
//!
//! - [`integrate`]: the plant, Theorem 1's state equations (RK4) with motor
//!   lag and the ground, in the Euler chart or, through θ = ±π/2, [`chart`]'s
//!   quaternion chart of the same dynamics;
//! - what acts on it: [`wind`] (mean wind, Dryden turbulence, gusts, through
//!   the drag of `multirotor_thesis::aero`), [`disturbance`] (wrenches in
//!   time), [`mismatch`] (a plant that differs from the model the laws use);
//! - [`sensors`]: the IMU and the estimator's noise;
//! - [`scenario`]: one closed loop — allocation (Theorems 4–6), Theorem 8's
//!   stabilizer and the control layer's laws on the plant;
//! - [`upset`]: upsets flown through it (the harness half of the recovery
//!   law of `multirotor_control::recovery`);
//! - [`sweep`]: every fault set of a frame through it (docs/sweep.md), and
//!   [`uncertainty`]: on plants drawn from ranges of model error and wind
//!   (docs/uncertainty.md).
//!
//! Within the layer, one way: integrate uses chart and wind; sensors uses
//! chart, integrate and wind; scenario uses integrate, wind, disturbance and
//! mismatch; upset and sweep use scenario; uncertainty uses sweep.

pub mod chart;
pub mod disturbance;
pub mod integrate;
pub mod mismatch;
pub mod scenario;
pub mod sensors;
pub mod sweep;
pub mod tolerance;
pub mod uncertainty;
pub mod upset;
pub mod wind;

pub use chart::AttitudeChart;
pub use integrate::{Ground, Plant, Touchdown};
pub use mismatch::Mismatch;
pub use scenario::{Report, Scenario, StabilizerConfig};
