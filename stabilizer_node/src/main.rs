//! `stabilizer_node`: linearizes around the operating point of each new
//! allocation, checks controllability and applies the state feedback
//! `δu = −K δX` within the motor limits (Theorems 7, 8). See
//! [`stabilizer_node::cli`].

fn main() -> std::process::ExitCode {
    stabilizer_node::cli::main()
}
