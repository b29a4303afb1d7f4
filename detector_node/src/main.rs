//! `detector_node`: finds failed motors from the flight itself. See [`detector_node::cli`].

fn main() -> std::process::ExitCode {
    detector_node::cli::main()
}
