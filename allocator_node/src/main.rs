//! `allocator_node`: the remaining-motor speed vector for the commanded flight
//! state and the current fault set (Theorems 4, 5, 6). See [`allocator_node::cli`].

fn main() -> std::process::ExitCode {
    allocator_node::cli::main()
}
