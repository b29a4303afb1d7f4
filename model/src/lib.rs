//! The mathematics of a multirotor that loses motors in flight, after the
//! doctoral thesis of K. Isogai, *State-variable modelling of multirotors and
//! its application to flight states and motor failures* (マルチロータの状態変数
//! モデリングと飛行状態、モータ故障への応用), Shonan Institute of Technology,
//! March 2020, chapters 2–6 (equation numbers are the thesis's; docs/model.md
//! gives them in our words), and what we built on it. Knows nothing of ROS or
//! DDS.
//!
//! One crate for its users: it re-exports four layered crates at the paths
//! they had when they were one (docs/layout.md), each depending only on
//! the ones to its left, so that no circle is possible between them:
//!
//! ```text
//! multirotor_thesis ← multirotor_control ← multirotor_sim ← multirotor_detection
//! ```
//!
//! - `multirotor_thesis` (model/thesis): the thesis's model — [`frame`]
//!   (+ [`vehicle`], any rotor layout from a vehicle file), [`kinematics`],
//!   [`fault`], [`dynamics`] (Theorems 1, 2; + [`aero`], drag beyond the
//!   thesis), [`allocation`] (Theorems 4, 5, 6; + [`tilt_margin`], its
//!   operating points with margin), [`sensitivity`] (Theorem 3),
//!   [`linearize`] and [`gain`] (Theorems 7, 8), [`error`];
//! - `multirotor_control` (model/control): the laws — [`feedback`] (Theorem 8
//!   within the motor limits), [`position`] (the position loop beyond the
//!   thesis), [`rejection`] (its disturbance observer), [`recovery`] (upset
//!   recovery; here with the sim's `fly_upset`);
//! - `multirotor_sim` (model/sim): the harness — [`integrate`] (+ [`chart`],
//!   the attitude through θ = ±π/2), [`wind`], [`disturbance`] (wrenches in
//!   time), [`mismatch`] (a plant that differs from the model), [`sensors`],
//!   [`scenario`], which wires them into one closed loop, [`sweep`], which
//!   flies every fault set of a frame through it, and [`uncertainty`] (on
//!   plants drawn from ranges of model error and wind);
//! - `multirotor_detection` (model/detection): [`detect`], [`detect_flight`]:
//!   finding failed motors from the flight.

pub use multirotor_thesis::{
    aero, allocation, dynamics, error, fault, frame, gain, kinematics, linearize, partial,
    sensitivity, tilt_margin, vehicle,
};

pub use multirotor_control::{feedback, landing, position, rejection, spin_down};

/// Upset recovery: the law (`multirotor_control::recovery`) and upsets flown
/// through the simulation (`multirotor_sim::upset`), at one path.
pub mod recovery {
    pub use multirotor_control::recovery::*;
    pub use multirotor_sim::upset::*;
}

pub use multirotor_sim::{
    chart, disturbance, integrate, mismatch, scenario, sensors, sweep, tolerance, uncertainty, wind,
};

pub use multirotor_detection::{detect, detect_flight};

pub use multirotor_control::{
    DisturbanceObserver, FeedbackLaw, Mission, PositionLoop, PositionParams, Recovery,
    RecoveryConfig, RecoveryLaw, Reference, RejectionParams, Saturation, TiltDirection, Upset,
};
pub use multirotor_sim::{
    AttitudeChart, Ground, Mismatch, Plant, Report, Scenario, StabilizerConfig, Touchdown,
};
pub use multirotor_thesis::{
    Allocation, Allocator, Dynamics, FaultSet, FaultType, FlightState, Frame, FrameKind,
    FrameParams, Gain, GainDesign, Linearization, LqrWeights, Method, ModelError, MotorVector,
    OperatingPoint, PartialFaults, PolePair, Poles, Rotor, RotorDrag, RowSet, SpinPattern, State,
    StateVector, VehicleSpec, Wrench, MAX_MOTORS,
};
