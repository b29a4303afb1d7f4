//! Raw (already serialized) DDS readers and writers.
