//! The thesis's model of a multirotor that loses motors in flight, after the
//! doctoral thesis of K. Isogai, *State-variable modelling of multirotors and
//! its application to flight states and motor failures* (マルチロータの状態変数
//! モデリングと飛行状態、モータ故障への応用), Shonan Institute of Technology,
//! March 2020, chapters 2–6 (equation numbers are the thesis's; docs/model.md
//! gives them in our words). Knows nothing of ROS or DDS.
//!
//! The bottom layer of four (docs/layout.md); nothing here depends on
//! the others:
//!
//! ```text
//! multirotor_thesis ← multirotor_control ← multirotor_sim ← multirotor_detection
//! ```
//!
//! One file per concept:
//!
//! - [`frame`], [`vehicle`] (any rotor layout from a vehicle file),
//!   [`kinematics`] (B(x), ω_ẋ, E(η) of chapter 2), [`fault`] (the fault set);
//! - [`dynamics`]: the Euler-angle state equations (Theorems 1, 2);
//! - [`allocation`]: feed-forward allocation for a flight state and a fault
//!   set (Theorems 4, 5, 6);
//! - [`sensitivity`]: the attitude's sensitivity to the motor inputs (Theorem 3);
//! - [`linearize`], [`gain`]: the linearization at an operating point and the
//!   state-feedback gain that stabilizes it (Theorems 7, 8);
//! - [`error`]: what the model refuses, as values.
//!
//! Beyond the thesis but part of the same model, because the thesis's own
//! equations use them here:
//!
//! - [`aero`]: rotor and body drag, a physical term of the right-hand side of
//!   [`dynamics`] (and so of the linearization and the allocation's spin); a
//!   frame without drag is the thesis's model exactly;
//! - [`partial`]: partial faults (a motor that loses effectiveness, one
//!   stuck at a speed) as the allocation and the linearization take them;
//! - [`tilt_margin`]: the static operating points of a flight state and their
//!   tilt margin, the LP [`allocation::Allocator::solve`] runs when the
//!   thesis's point leaves a tilt direction out of reach (docs/physics.md).
//!
//! Within the layer, one way: frame uses aero; fault, vehicle use frame;
//! dynamics uses fault, frame, kinematics, aero; allocation uses dynamics and
//! tilt_margin; partial uses allocation and dynamics; linearize uses allocation; gain uses linearize; sensitivity
//! uses dynamics.

pub mod aero;
pub mod allocation;
pub mod dynamics;
pub mod error;
pub mod fault;
pub mod frame;
pub mod gain;
pub mod kinematics;
pub mod linearize;
pub mod partial;
pub mod sensitivity;
pub mod tilt_margin;
pub mod vehicle;

pub use aero::RotorDrag;
pub use allocation::{Allocation, Allocator, FaultType, FlightState, Method, RowSet};
pub use dynamics::{Dynamics, State, StateVector, Wrench};
pub use error::ModelError;
pub use fault::FaultSet;
pub use frame::{Frame, FrameKind, FrameParams, MotorVector, Rotor, SpinPattern, MAX_MOTORS};
pub use gain::{Gain, GainDesign, LqrWeights, PolePair, Poles};
pub use linearize::{Linearization, OperatingPoint};
pub use partial::PartialFaults;
pub use tilt_margin::TiltDirection;
pub use vehicle::VehicleSpec;
