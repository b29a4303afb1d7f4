//! The three nodes' own code, compiled into this crate from their `node.rs`
//! (the node crates are binaries, so their parameter types and message
//! handlers are not reachable from a library). Only the DDS-free parts are
//! used: `Parameters::declare`/`from_values`, the plant's `Sim`, the
//! allocator's `AllocatorState` and the `Stabilizer` — the very functions
//! the running nodes apply to every message and parameter they receive.

#[allow(dead_code, unused_imports)]
#[path = "../../plant_node/src/node.rs"]
pub mod plant;

#[allow(dead_code, unused_imports)]
#[path = "../../allocator_node/src/node.rs"]
pub mod allocator;

#[allow(dead_code, unused_imports)]
#[path = "../../stabilizer_node/src/node.rs"]
pub mod stabilizer;
