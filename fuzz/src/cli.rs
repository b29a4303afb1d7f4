//! Target `cli`: the command lines of the three node binaries.
//!
//! The parsers are the binaries' own: each node crate's public
//! `cli::Cli` (`allocator_node solve`, `stabilizer_node gain`,
//! `plant_node simulate`, with the shared argument groups of
//! `multirotor_cli`), so what is fuzzed is what ships. An input is an
//! argument vector built from the parsers' own flags (read from clap),
//! values that are often hostile (NaN, ∞, huge, negative, empty, unicode,
//! lists of the wrong length, a `--frame-file` with mangled JSON) and
//! random tokens, sometimes with a `--ros-args` part. It goes through what
//! `main` does: [`multirotor_ros::RosArgs::split`], then the node's `Cli::parse_args`;
//! a parsed `solve` and `gain` always run (`Command::run`, the calculator
//! without printing), `simulate` when it is short (at most 2,000 RK4 steps).

use std::path::PathBuf;

use multirotor_cli::Calculator;
use multirotor_ros::RosArgs;
use plant_node::cli::Command as PlantCommand;

use crate::{mutate::mutate_text, rng::Rng, Target};

/// A flag of a subcommand, as clap declares it.
#[derive(Debug, Clone)]
struct Flag {
    long: String,
    takes_value: bool,
    possible: Vec<String>,
}

/// A binary: name, subcommand, its flags.
struct Binary {
    name: &'static str,
    sub: &'static str,
    flags: Vec<Flag>,
}

fn flags_of(cmd: clap::Command, sub: &str) -> Vec<Flag> {
    let Some(s) = cmd.find_subcommand(sub) else {
        return Vec::new();
    };
    s.get_arguments()
        .filter_map(|a| {
            Some(Flag {
                long: a.get_long()?.to_string(),
                takes_value: a.get_action().takes_values(),
                possible: a
                    .get_possible_values()
                    .iter()
                    .map(|p| p.get_name().to_string())
                    .collect(),
            })
        })
        .collect()
}

/// One `cli` input: the argument vector and, if `--frame-file` is given,
/// the file's text.
#[derive(Debug, Clone)]
pub struct CliInput {
    binary: usize,
    args: Vec<String>,
    frame_file: Option<String>,
}

/// The `cli` target.
pub struct CliTarget {
    binaries: Vec<Binary>,
    frame_file: PathBuf,
    /// Valid frame files to mutate.
    frame_jsons: Vec<String>,
}

impl CliTarget {
    pub fn new() -> CliTarget {
        let frame_jsons = vec![
            r#"{"frame": "hexa", "mass": 2.0, "inertia": [0.02, 0.02, 0.04], "arm": 0.25, "k_f": 1e-7, "k_m": 2e-9, "u_max": 1e8}"#.to_string(),
            r#"{"frame": "quad", "mass": 1.2, "inertia": [0.01, 0.01, 0.02], "arm": 0.2, "k_f": 1.5e-7, "k_m": 3e-9, "u_max": 1e8, "u_min": 0, "motor_time_constant": 0.02}"#.to_string(),
            // vehicle files (YAML, docs/vehicle.md): the Y6 and a tilted coaxial quad
            include_str!("../../vehicles/y6.yaml").to_string(),
            "name: t\nmass: 1.5\ninertia: [0.01, 0.01, 0.02]\nk_f: 1e-7\nk_m: 2e-9\nu_max: 1e8\nrotors:\n  - {position: [0.2, 0, 0.03], axis: [0.1, 0, 1], direction: P}\n  - {position: [0.2, 0, -0.03], direction: N}\n  - {position: [-0.2, 0, 0], direction: P}\n  - {position: [0, 0.2, 0], direction: N}\ndrag: none\n".to_string(),
        ];
        CliTarget {
            binaries: vec![
                Binary {
                    name: "allocator_node",
                    sub: "solve",
                    flags: flags_of(allocator_node::cli::Cli::clap_command(), "solve"),
                },
                Binary {
                    name: "stabilizer_node",
                    sub: "gain",
                    flags: flags_of(stabilizer_node::cli::Cli::clap_command(), "gain"),
                },
                Binary {
                    name: "plant_node",
                    sub: "simulate",
                    flags: flags_of(plant_node::cli::Cli::clap_command(), "simulate"),
                },
            ],
            frame_file: std::env::temp_dir()
                .join(format!("multirotor_fuzz_frame_{}.json", std::process::id())),
            frame_jsons,
        }
    }

    /// Every flag the parsers declare, per binary (for the report).
    pub fn flag_count(&self) -> usize {
        self.binaries.iter().map(|b| b.flags.len()).sum()
    }

    fn value(&self, rng: &mut Rng, flag: &Flag) -> String {
        if !flag.possible.is_empty() && rng.chance(0.7) {
            return rng.pick(&flag.possible).clone();
        }
        let number = |rng: &mut Rng| -> String {
            match rng.below(4) {
                0 => format!("{}", (rng.unit() - 0.5) * 2.0),
                1 => format!("{}", rng.f64()),
                2 => format!("{}", rng.below(12)),
                _ => rng.string(),
            }
        };
        let list = |rng: &mut Rng, n: usize| -> String {
            (0..n).map(|_| number(rng)).collect::<Vec<_>>().join(",")
        };
        match flag.long.as_str() {
            "frame" => match rng.below(4) {
                0 => "quad".into(),
                1 => "hexa".into(),
                2 => "OCTO ".into(),
                _ => rng.string(),
            },
            "failed" => {
                let n = rng.below(5);
                (0..n)
                    .map(|_| {
                        if rng.chance(0.8) {
                            rng.below(10).to_string()
                        } else {
                            rng.string()
                        }
                    })
                    .collect::<Vec<_>>()
                    .join(",")
            }
            "poles" => {
                let n = *rng.pick(&[2, 6, 6, 1, 3, 7, 0]);
                if rng.chance(0.6) {
                    (0..n)
                        .map(|_| format!("{}", -(rng.unit() * 40.0)))
                        .collect::<Vec<_>>()
                        .join(",")
                } else {
                    list(rng, n)
                }
            }
            "altitude-poles" => {
                let n = *rng.pick(&[2, 2, 1, 3]);
                list(rng, n)
            }
            "lqr-q" => {
                let n = *rng.pick(&[8, 8, 7, 9, 0]);
                list(rng, n)
            }
            "duration" => {
                if rng.chance(0.7) {
                    format!("{}", rng.unit() * 0.05)
                } else {
                    number(rng)
                }
            }
            "step" => {
                if rng.chance(0.7) {
                    format!("{}", 1e-4 * (1.0 + rng.unit() * 10.0))
                } else {
                    number(rng)
                }
            }
            _ => number(rng),
        }
    }
}

impl Default for CliTarget {
    fn default() -> Self {
        Self::new()
    }
}

/// ROS-argument tokens that may follow `--ros-args`.
const ROS_TOKENS: [&str; 12] = [
    "-p",
    "--param",
    "-r",
    "--remap",
    "--params-file",
    "--log-level",
    "--",
    "-e",
    "--enable-rosout-logs",
    "--disable-stdout-logs",
    "frame:=quad",
    "__node:=x",
];

impl Target for CliTarget {
    type Input = CliInput;

    fn name(&self) -> &'static str {
        "cli"
    }

    fn generate(&mut self, rng: &mut Rng) -> CliInput {
        let binary = rng.below(self.binaries.len());
        let b = &self.binaries[binary];
        let mut args = vec![b.name.to_string()];
        let mut frame_file = None;
        if rng.chance(0.92) {
            args.push(if rng.chance(0.97) {
                b.sub.to_string()
            } else {
                rng.string()
            });
        }
        for _ in 0..rng.below(9) {
            match rng.below(12) {
                0 => args.push(rng.string()),
                1 => args.push(format!("--{}", rng.string())),
                2 if rng.chance(0.3) => {
                    args.push("--ros-args".into());
                    for _ in 0..rng.below(4) {
                        args.push(if rng.chance(0.6) {
                            rng.pick(&ROS_TOKENS).to_string()
                        } else {
                            rng.string()
                        });
                    }
                }
                _ => {
                    let flag = rng.pick(&b.flags).clone();
                    if flag.long == "vehicle" {
                        let base = rng.pick(&self.frame_jsons).clone();
                        frame_file = Some(if rng.chance(0.8) {
                            mutate_text(rng, &base)
                        } else {
                            base
                        });
                        args.push(
                            if rng.chance(0.5) {
                                "--vehicle"
                            } else {
                                "--frame-file"
                            }
                            .into(),
                        );
                        args.push(if rng.chance(0.9) {
                            self.frame_file.display().to_string()
                        } else {
                            rng.string()
                        });
                        continue;
                    }
                    let v = flag.takes_value.then(|| self.value(rng, &flag));
                    match (v, rng.below(6)) {
                        (Some(v), 0) => args.push(format!("--{}={v}", flag.long)),
                        (Some(v), _) => {
                            args.push(format!("--{}", flag.long));
                            if rng.chance(0.97) {
                                args.push(v);
                            }
                        }
                        (None, _) => args.push(format!("--{}", flag.long)),
                    }
                }
            }
        }
        CliInput {
            binary,
            args,
            frame_file,
        }
    }

    fn execute(&mut self, input: &CliInput) -> Result<(), String> {
        if let Some(text) = &input.frame_file {
            std::fs::write(&self.frame_file, text)
                .map_err(|e| format!("cannot write {}: {e}", self.frame_file.display()))?;
        }
        let (own, ros) = RosArgs::split(input.args.iter().cloned()).map_err(|e| e.to_string())?;
        let name = self.binaries[input.binary].name;
        let _ = ros.node_name(name);
        let _ = ros.namespace(name);
        let result = match input.binary {
            0 => match allocator_node::cli::Cli::parse_args(own)
                .map_err(|e| e.to_string())?
                .command
            {
                Some(c) => c.run(),
                None => return Ok(()),
            },
            1 => match stabilizer_node::cli::Cli::parse_args(own)
                .map_err(|e| e.to_string())?
                .command
            {
                Some(c) => c.run(),
                None => return Ok(()),
            },
            _ => match plant_node::cli::Cli::parse_args(own)
                .map_err(|e| e.to_string())?
                .command
            {
                Some(c) => {
                    let PlantCommand::Simulate { sim, .. } = &c else {
                        // only `simulate` is fuzzed (a sweep writes files)
                        return Ok(());
                    };
                    let steps = sim.duration / sim.step;
                    if steps.is_finite() && steps > 2000.0 {
                        // parsed; too long to run in a fuzz loop
                        return Ok(());
                    }
                    c.run()
                }
                None => return Ok(()),
            },
        };
        result.map(|_| ()).map_err(|e| e.to_string())
    }

    fn describe(&self, input: &CliInput) -> String {
        let mut s = format!("{:?}", input.args);
        if let Some(t) = &input.frame_file {
            s.push_str(&format!(" with {} = {t:?}", self.frame_file.display()));
        }
        s
    }
}

impl Drop for CliTarget {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.frame_file);
    }
}
