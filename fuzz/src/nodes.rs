//! The three nodes' own code (their library crates). Only
//! the DDS-free parts are used: `Parameters::declare`/`from_values`, the
//! plant's `Sim`, the allocator's `AllocatorState` and the `Stabilizer` —
//! the very functions the running nodes apply to every message and
//! parameter they receive.

pub use allocator_node as allocator;
pub use plant_node as plant;
pub use stabilizer_node as stabilizer;
