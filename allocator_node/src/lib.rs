//! The ROS 2 node `allocator_node`: the feed-forward motor inputs for the
//! commanded flight state and the current fault set (Theorems 4, 5, 6,
//! [`multirotor_model::Allocator`]).
//!
//! | topic | type | |
//! |---|---|---|
//! | `flight_state` | `multirotor_msgs/FlightState` | subscribed (latched) |
//! | `fault_set` | `multirotor_msgs/FaultSet` | subscribed (latched) |
//! | `clock` | `rosgraph_msgs/Clock` | subscribed: stamps allocations with simulated time |
//! | `allocation` | `multirotor_msgs/Allocation` | published latched on every change and every 1/`rate` s |
//!
//! It starts from hover (Table 4.1 (ii)) and the empty fault set, so an
//! allocation is on `allocation` from the start. A flight state with NaN
//! or θ at ±π/2 (3.19), or a fault set naming a motor the frame does not
//! have, is logged and ignored: the last good inputs and allocation stay.
//! An infeasible fault set is not an error: its allocation says
//! `INFEASIBLE` and why.
//!
//! The crate: [`params`] (the validated parameters), [`allocator`] (the
//! allocator, no DDS), [`node`] (the DDS loop; [`startup`] before the first
//! allocation), [`cli`] (the command line of the `allocator_node` binary).
//! [`node::run`] runs on the caller's tokio runtime, so that one process can
//! run several nodes (`loop_bench`).

pub mod allocator;
pub mod cli;
pub mod node;
pub mod params;
pub mod startup;

pub use allocator::AllocatorState;
pub use params::AllocatorParams;
