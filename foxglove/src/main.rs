//! `multirotor_foxglove`: the Foxglove WebSocket bridge node. See the crate docs.

use std::process::ExitCode;

const USAGE: &str = "usage: multirotor_foxglove [--ros-args -p port:=8765 -p address:=127.0.0.1 \
-p unix_socket:=PATH -p max_rate:=0.0 -p sim_time:=true -p backlog:=4096]\n\
A Foxglove WebSocket bridge for the multirotor's nodes (docs/foxglove.md); opens DDS: run it inside scripts/netns here.";

fn main() -> ExitCode {
    let (own, ros) = match multirotor_ros::runtime::split_args(multirotor_foxglove::bridge::NODE) {
        Ok(x) => x,
        Err(code) => return code,
    };
    match own.get(1).map(String::as_str) {
        None => multirotor_foxglove::bridge::main(ros),
        Some("-h" | "--help") => {
            println!("{USAGE}");
            ExitCode::SUCCESS
        }
        Some(other) => {
            eprintln!("multirotor_foxglove: unknown argument `{other}`\n{USAGE}");
            ExitCode::from(2)
        }
    }
}
