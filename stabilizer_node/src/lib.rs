//! The ROS 2 node `stabilizer_node`: around the operating point of each new
//! allocation it linearizes the plant ((6.1)–(6.7): F, G), checks
//! controllability (Theorem 7), designs K (pole placement or LQR), and on
//! every plant state commands `u = u_op + δu`, `δu = −K δX` kept within the
//! motor limits (Theorem 8, [`multirotor_model::FeedbackLaw::command`]).
//!
//! | topic | type | |
//! |---|---|---|
//! | `allocation` | `multirotor_msgs/Allocation` | subscribed (latched): a new frame, fault set or flight state recomputes F, G, K |
//! | `state` | `multirotor_msgs/MultirotorState` | subscribed: each one is answered by one `motor_command` with the same stamp |
//! | `motor_command` | `multirotor_msgs/MotorSpeeds` | published: rpm, length 2p |
//! | `stabilizer/status` | `multirotor_msgs/StabilizerStatus` | on every new allocation, parameter change and change of `saturated`, and every `status_period` s |
//!
//! The allocation is solved again here from the frame, fault set and
//! flight state the message carries (the allocation is deterministic; the
//! model's operating point needs the solved system), with this node's
//! `u_min`/`u_max`; a mismatch with the message's `u` is logged.
//!
//! Altitude reference (with `altitude_hold`): the altitude r3(t0) of the
//! first state after the current flight state took effect, then
//! `r3_ref = r3(t0) + ½ c (t − t0)²`, `ṙ3_ref = c (t − t0)`. A new fault set
//! with the same flight state keeps the reference (as `plant_node simulate`).
//!
//! Without a law (`active` false: the feed-forward alone, as chapter 5; an
//! infeasible allocation; an uncontrollable operating point; bad gain
//! parameters) the command is the allocation's feed-forward, or the last
//! good one when the allocation has none, and the status says why.
//! Before the first allocation no command is sent.
//!
//! The crate: [`params`] (the validated parameters), [`stabilizer`] (the
//! stabilizer, no DDS) with [`tilt`] (which tilt directions are within
//! reach) and [`upset`] (the attitude for upset recovery), [`node`] (the DDS loop), [`cli`] (the command line of the
//! `stabilizer_node` binary). [`node::run`] runs on the caller's tokio
//! runtime, so that one process can run several nodes (`loop_bench`).

pub mod cli;
pub mod node;
pub mod params;
pub mod position;
pub mod stabilizer;
pub mod tilt;
pub mod upset;

pub use params::{default_poles, StabilizerParams};
pub use stabilizer::Stabilizer;
pub use tilt::TiltVerdict;
