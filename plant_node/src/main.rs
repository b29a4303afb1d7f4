//! `plant_node`: integrates the Euler-angle state equations (Theorems 1, 2)
//! with failed motors producing nothing. See [`plant_node::cli`].

fn main() -> std::process::ExitCode {
    plant_node::cli::main()
}
