//! The mathematics of a multirotor that loses motors in flight, after the
//! doctoral thesis of K. Isogai, *State-variable modelling of multirotors and
//! its application to flight states and motor failures* (マルチロータの状態変数
//! モデリングと飛行状態、モータ故障への応用), Shonan Institute of Technology,
//! March 2020, chapters 2–6 (equation numbers are the thesis's; docs/model.md
//! gives them in our words): Euler-angle state
//! equations (Theorems 1, 2), feed-forward allocation for a flight state and a
//! fault set (Theorems 4, 5, 6), the sensitivity of the attitude to the motor
//! inputs (Theorem 3), and the linearization and state-feedback gain that
//! stabilize an operating point (Theorems 7, 8).
//!
//! Knows nothing of ROS or DDS. One file per concept:
//! [`frame`] (+ [`vehicle`], any rotor layout from a vehicle file), [`kinematics`], [`chart`] (the attitude through θ = ±π/2), [`dynamics`] (+ [`aero`], drag beyond the thesis), [`fault`], [`allocation`],
//! [`linearize`], [`gain`], [`feedback`] (+ [`tilt_margin`], [`position`] the position loop beyond the thesis, [`rejection`] its disturbance observer), [`integrate`] (+ [`mismatch`], a plant that differs from the model), [`sensitivity`],
//! [`scenario`], which wires them into one closed loop ([`disturbance`]: wrenches
//! in time), [`sweep`], which flies every fault set of a frame through it
//! ([`uncertainty`]: on plants drawn from ranges of model error and wind), and
//! [`sensors`], [`detect`], [`detect_flight`]: measuring the flight and finding
//! failed motors from it.

pub mod aero;
pub mod allocation;
pub mod chart;
pub mod detect;
pub mod detect_flight;
pub mod disturbance;
pub mod dynamics;
pub mod error;
pub mod fault;
pub mod feedback;
pub mod frame;
pub mod gain;
pub mod integrate;
pub mod kinematics;
pub mod linearize;
pub mod mismatch;
pub mod position;
pub mod recovery;
pub mod rejection;
pub mod scenario;
pub mod sensitivity;
pub mod sensors;
pub mod sweep;
pub mod tilt_margin;
pub mod uncertainty;
pub mod upset;
pub mod vehicle;
pub mod wind;

pub use aero::RotorDrag;
pub use allocation::{Allocation, Allocator, FaultType, FlightState, Method, RowSet};
pub use chart::AttitudeChart;
pub use dynamics::{Dynamics, State, StateVector, Wrench};
pub use error::ModelError;
pub use fault::FaultSet;
pub use feedback::{FeedbackLaw, Reference, Saturation, TiltDirection};
pub use frame::{Frame, FrameKind, FrameParams, MotorVector, Rotor, SpinPattern, MAX_MOTORS};
pub use gain::{Gain, GainDesign, LqrWeights, PolePair, Poles};
pub use integrate::{Ground, Plant, Touchdown};
pub use linearize::{Linearization, OperatingPoint};
pub use mismatch::Mismatch;
pub use position::{Mission, PositionLoop, PositionParams};
pub use recovery::{Recovery, RecoveryConfig, RecoveryLaw, Upset};
pub use rejection::{DisturbanceObserver, RejectionParams};
pub use scenario::{Report, Scenario, StabilizerConfig};
pub use vehicle::VehicleSpec;
