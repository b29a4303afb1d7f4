//! The ROS 2 node `plant_node`: integrates the 12-state equations of motion
//! (Theorems 1, 2; RK4 over all states, [`multirotor_model::Plant`]) with
//! failed motors producing nothing, and publishes what it flies.
//!
//! | topic | type | |
//! |---|---|---|
//! | `state` | `multirotor_msgs/MultirotorState` | published every control period (stamp = simulated time) |
//! | `/clock` | `rosgraph_msgs/Clock` | every `clock_period` of simulated time (default 0.01 s; 0 = with every `state`); absolute, whatever the namespace |
//! | `/tf` | `TFMessage` | every `viz_period` of simulated time; absolute, `world → NS/base_link` (the namespace prefixes the vehicle's frame ids: `-r __ns:=/uav1` gives `uav1/base_link`; `world` is shared) |
//! | `pose`, `markers` | `PoseStamped`, `MarkerArray` | every `viz_period` of simulated time (markers in `NS/base_link`) |
//! | `imu`, `state_truth` | `sensor_msgs/Imu`, `multirotor_msgs/MultirotorState` | with `sensor_noise`: every control period, the noisy IMU and the exact state (`state` then carries the estimate and the commanded speeds) |
//! | `esc_telemetry` | `multirotor_msgs/MotorSpeeds` | with `esc_telemetry`: every control period, each motor's measured speed (a failed motor 0) |
//! | `motor_command` | `multirotor_msgs/MotorSpeeds` | subscribed: rpm, length 2p |
//! | `fault_set` | `multirotor_msgs/FaultSet` | subscribed (latched): failed motors stop at once, `[]` restores |
//! | `allocation` | `multirotor_msgs/Allocation` | subscribed (latched): the feed-forward flown when commands stop (realtime) |
//! | `disturbance` | `geometry_msgs/Wrench` | subscribed: body-frame force (N) and torque (Nm) |
//! | `wind` | `geometry_msgs/Vector3Stamped` | subscribed (latched): the mean wind (m/s, world frame) from its arrival, in place of the `wind` parameter; non-finite, above 30 m/s or in another frame refused (logged), the last good one kept |
//!
//! **Modes** (`mode` parameter):
//! - `realtime` (default): simulated time follows the wall clock; every
//!   `control_period` the plant advances one period (in RK4 steps of `step`)
//!   holding the last good command (zero-order hold) and publishes `state`;
//!   a tick that comes late catches up the periods missed, each with its
//!   own `state`.
//!   **Command watchdog**: if no good `motor_command` arrives for
//!   `command_timeout` simulated seconds (the stabilizer died or hangs), the
//!   plant logs a warning (it reaches `/rosout`) and flies the feed-forward
//!   `u` of the last allocation for its own fault set (not `INFEASIBLE`;
//!   failed motors 0), as chapter 5 does. With no such allocation it keeps
//!   the last command and says so. While it waits it follows new
//!   allocations and fault sets; the first good command after that is
//!   followed again (logged). Before the first command it is in the same
//!   state, starting from the hover allocation of the intact frame.
//! - `lockstep`: the plant publishes `state` and waits; a `motor_command`
//!   whose header stamp equals that state's stamp (the stabilizer copies it)
//!   advances it by one control period, after which it publishes the next
//!   state. Commands with another stamp are stale and ignored. If no command
//!   comes within `lockstep_timeout` (wall seconds) the state is published
//!   again, so a stabilizer that joins late picks the loop up. There is no
//!   command watchdog here: without commands simulated time stands still.
//!
//! **Disturbance**: a wrench acts from the control step after it arrives.
//! With `disturbance_duration` = 0 (default) it is held until the next
//! message; with `disturbance_duration` = d > 0 every message acts for d
//! seconds of simulated time (resolved to the RK4 step) and then stops. An
//! impulse is therefore either a torque followed by a zero wrench
//! (`"{torque: {x: 2.0}}"`, then `"{}"`), or, reproducibly,
//! `-p disturbance_duration:=0.02` and one message.
//!
//! Before the first command the motors turn at the hover allocation of the
//! intact frame (Theorem 5, `FlightState::hover()`), so the vehicle hovers
//! from t = 0. Bad input (wrong length, NaN or negative rpm, unknown motor,
//! NaN wrench) is logged and ignored; the last good value stays. If the
//! integration itself fails (θ reaching ±π/2 (3.19), a non-finite state) the
//! plant stops advancing, says why, and keeps publishing its last good state.
//!
//! The crate: [`params`] (the validated parameters), [`sim`] (the
//! simulation, no DDS), [`node`] (the DDS loop), [`cli`] (the command line
//! of the `plant_node` binary, `main.rs`), [`sweep`] (`plant_node sweep`,
//! the fault-tolerance map, docs/sweep.md). Several nodes can share one
//! process ([`node::run`] runs on the caller's tokio runtime, as in
//! `loop_bench`).

pub mod cli;
pub mod node;
pub mod params;
pub mod sensing;
pub mod sim;
pub mod sweep;
pub mod vehicle;

pub use params::{Mode, PlantParams, DEFAULT_COMMAND_TIMEOUT};
pub use sim::{CommandSource, Sim, WallClock};
