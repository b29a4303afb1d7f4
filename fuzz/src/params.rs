//! Target `params`: ROS arguments, params files and parameter values,
//! against the three nodes' own [`Parameters`] types.
//!
//! An input is a node (plant, allocator, stabilizer) and either
//! - a `--ros-args` vector (`-p` with the node's real parameter names and
//!   hostile values, node-scoped `-p node:name:=v`, `-r` remaps of `__node`,
//!   `__ns` and topics, `--log-level`, `--params-file` with a generated
//!   YAML file — the node's parameters under `/**`, `node`, `/ns/node` keys
//!   with hostile values, then often mangled as text), resolved by the
//!   function `NodeBuilder::build` calls ([`multirotor_ros::resolve`]: node
//!   name, namespace, files then `-p`, coercion to the declared types,
//!   `Parameters::from_values`), then,
//!   when accepted, the node's state built from the parameters and run one
//!   step, and the node's topics resolved with the remaps; or
//! - a run-time change: the defaults with 1–3 parameters set to random
//!   values of any type (what `ros2 param set` may send), through
//!   `from_values`.

use std::path::PathBuf;

use multirotor_model::FlightState;
use multirotor_ros::{topics, ParamValues, ParameterValue, Parameters, RosArgs};

use crate::{mutate::mutate_text, nodes, rng::Rng, Target};

/// Which node.
#[derive(Debug, Clone, Copy)]
enum Node {
    Plant,
    Allocator,
    Stabilizer,
}

const NODES: [Node; 3] = [Node::Plant, Node::Allocator, Node::Stabilizer];

impl Node {
    fn name(self) -> &'static str {
        match self {
            Node::Plant => "plant_node",
            Node::Allocator => "allocator_node",
            Node::Stabilizer => "stabilizer_node",
        }
    }

    fn declared(self) -> ParamValues {
        match self {
            Node::Plant => ParamValues::defaults::<nodes::plant::PlantParams>(),
            Node::Allocator => ParamValues::defaults::<nodes::allocator::AllocatorParams>(),
            Node::Stabilizer => ParamValues::defaults::<nodes::stabilizer::StabilizerParams>(),
        }
    }
}

/// One `params` input.
#[derive(Debug, Clone)]
pub enum ParamsInput {
    /// `node --ros-args ...`, with the params file's text if one is given.
    Args {
        node: usize,
        args: Vec<String>,
        file: Option<String>,
    },
    /// A run-time change of some parameters.
    Set {
        node: usize,
        values: Vec<(String, ParameterValue)>,
    },
}

/// The `params` target.
pub struct ParamsTarget {
    file: PathBuf,
    /// Declared names and default values, per node.
    declared: Vec<ParamValues>,
    count: u64,
}

impl ParamsTarget {
    pub fn new() -> ParamsTarget {
        ParamsTarget {
            file: std::env::temp_dir().join(format!(
                "multirotor_fuzz_params_{}.yaml",
                std::process::id()
            )),
            declared: NODES.iter().map(|n| n.declared()).collect(),
            count: 0,
        }
    }
}

impl Default for ParamsTarget {
    fn default() -> Self {
        Self::new()
    }
}

/// A value in `-p` syntax (YAML), often of the wrong type or hostile.
fn yaml_value(rng: &mut Rng, default: Option<&ParameterValue>) -> String {
    let num = |rng: &mut Rng| -> String {
        match rng.below(3) {
            0 => format!("{:?}", rng.f64()),
            1 => format!("{}", rng.next_u64() as i64 >> rng.below(64)),
            _ => format!("{}", (rng.unit() - 0.5) * 100.0),
        }
    };
    if rng.chance(0.6) {
        if let Some(d) = default {
            return match d {
                ParameterValue::Boolean(_) => {
                    rng.pick(&["true", "false", "True", "yes", "1"]).to_string()
                }
                ParameterValue::Integer(_) | ParameterValue::Double(_) => num(rng),
                ParameterValue::String(s) => {
                    let choices = [
                        s.clone(),
                        "quad".into(),
                        "octo".into(),
                        "lockstep".into(),
                        "lqr".into(),
                        "clamp".into(),
                        rng.string(),
                    ];
                    rng.pick(&choices).clone()
                }
                _ => {
                    let n = *rng.pick(&[0, 1, 2, 3, 6, 8, 9]);
                    format!(
                        "[{}]",
                        (0..n).map(|_| num(rng)).collect::<Vec<_>>().join(", ")
                    )
                }
            };
        }
    }
    match rng.below(6) {
        0 => num(rng),
        1 => rng.string(),
        2 => "[]".into(),
        3 => "[1, a]".into(),
        4 => "{x: 1}".into(),
        _ => format!("[{}, {}]", num(rng), num(rng)),
    }
}

/// A random value of any parameter type.
fn any_value(rng: &mut Rng) -> ParameterValue {
    let n = rng.below(10);
    match rng.below(8) {
        0 => ParameterValue::Boolean(rng.chance(0.5)),
        1 => ParameterValue::Integer(rng.next_u64() as i64 >> rng.below(64)),
        2 | 3 => ParameterValue::Double(rng.f64()),
        4 => ParameterValue::String(if rng.chance(0.5) {
            rng.pick(&[
                "quad",
                "hexa",
                "octo",
                "realtime",
                "lockstep",
                "poles",
                "lqr",
                "clamp",
                "prioritized",
            ])
            .to_string()
        } else {
            rng.string()
        }),
        5 => ParameterValue::DoubleArray((0..n).map(|_| rng.f64()).collect()),
        6 => ParameterValue::IntegerArray((0..n).map(|_| rng.next_u64() as i64).collect()),
        _ => ParameterValue::StringArray((0..n).map(|_| rng.string()).collect()),
    }
}

/// A ROS 2 params file giving some of `declared` under a random node key.
fn params_yaml(rng: &mut Rng, node: &str, declared: &ParamValues) -> String {
    let odd = rng.string();
    let key = rng
        .pick(&[
            "/**".to_string(),
            node.to_string(),
            format!("/{node}"),
            format!("/ns/{node}"),
            "/**/x".to_string(),
            "/*".to_string(),
            odd,
        ])
        .clone();
    let names: Vec<&String> = declared.0.keys().collect();
    let mut text = format!("{key}:\n  ros__parameters:\n");
    for _ in 0..rng.below(5) {
        let name = if rng.chance(0.9) && !names.is_empty() {
            (*rng.pick(&names)).clone()
        } else {
            rng.string()
        };
        let v = yaml_value(rng, declared.0.get(&name));
        text.push_str(&format!("    {name}: {v}\n"));
    }
    if rng.chance(0.2) {
        text.push_str("    nested:\n      deeper: 1\n");
    }
    if rng.chance(0.4) {
        text = mutate_text(rng, &text);
    }
    text
}

/// The node's name, namespace and parameters from its ROS arguments, by
/// the very function `NodeBuilder::build` calls
/// ([`multirotor_ros::resolve::resolve`]).
fn resolve<P: Parameters>(
    args: &RosArgs,
    default_name: &str,
) -> Result<(String, String, P), String> {
    let r = multirotor_ros::resolve::resolve::<P>(args, default_name).map_err(|e| e.to_string())?;
    let _ = args.log_level_for(&r.name);
    Ok((r.name, r.namespace, r.params))
}

/// Resolve the node's topics as its publishers and subscriptions do.
fn resolve_topics(args: &RosArgs, ns: &str, name: &str, original: &str) -> Result<(), String> {
    for topic in [
        topics::STATE.name,
        topics::FAULT_SET.name,
        topics::ALLOCATION.name,
        topics::MOTOR_COMMAND.name,
        topics::STABILIZER_STATUS.name,
        topics::CLOCK.name,
        topics::DISTURBANCE.name,
        topics::WIND.name,
    ] {
        let full = args
            .resolve_topic(topic, ns, name, original)
            .map_err(|e| e.to_string())?;
        ros2_client::Name::parse(&full).map_err(|e| format!("topic {full}: {e}"))?;
    }
    Ok(())
}

/// Build the node's state from accepted parameters and run it one step.
fn start(node: Node, args: &RosArgs) -> Result<(), String> {
    let original = node.name();
    let (name, ns) = match node {
        Node::Plant => {
            let (name, ns, p) = resolve::<nodes::plant::PlantParams>(args, original)?;
            let mut sim = nodes::plant::Sim::new(&p).map_err(|e| e.to_string())?;
            // one control period (from_values bounds its RK4 steps)
            sim.advance();
            let _ = sim.state_msg();
            (name, ns)
        }
        Node::Allocator => {
            let (name, ns, p) = resolve::<nodes::allocator::AllocatorParams>(args, original)?;
            let mut a =
                nodes::allocator::AllocatorState::new(p.frame).map_err(|e| e.to_string())?;
            let _ = a.on_flight_state(&multirotor_ros::convert::flight_state_msg(
                &FlightState::hover(),
            ));
            (name, ns)
        }
        Node::Stabilizer => {
            let (name, ns, p) = resolve::<nodes::stabilizer::StabilizerParams>(args, original)?;
            let mut s = nodes::stabilizer::Stabilizer::new(p.clone());
            let a = nodes::allocator::AllocatorState::new(multirotor_model::Frame::thesis(
                multirotor_model::FrameKind::Hexa,
            ))
            .map_err(|e| e.to_string())?;
            let _ = s.on_allocation(a.allocation());
            s.on_params(p);
            let _ = s.status();
            (name, ns)
        }
    };
    resolve_topics(args, &ns, &name, original)
}

fn from_values(node: Node, values: &ParamValues) -> Result<(), String> {
    match node {
        Node::Plant => nodes::plant::PlantParams::from_values(values).map(|_| ()),
        Node::Allocator => nodes::allocator::AllocatorParams::from_values(values).map(|_| ()),
        Node::Stabilizer => nodes::stabilizer::StabilizerParams::from_values(values).map(|_| ()),
    }
    .map_err(|e| e.to_string())
}

impl Target for ParamsTarget {
    type Input = ParamsInput;

    fn name(&self) -> &'static str {
        "params"
    }

    fn generate(&mut self, rng: &mut Rng) -> ParamsInput {
        let node = rng.below(NODES.len());
        let declared = &self.declared[node];
        let names: Vec<&String> = declared.0.keys().collect();
        if rng.chance(0.3) {
            let values = (0..rng.range(1, 3))
                .map(|_| {
                    let name = (*rng.pick(&names)).clone();
                    let v = if rng.chance(0.5) {
                        // the declared type, a hostile value
                        match declared.0.get(&name) {
                            Some(ParameterValue::Double(_)) => ParameterValue::Double(rng.f64()),
                            Some(ParameterValue::DoubleArray(d)) => {
                                let n = if rng.chance(0.5) {
                                    d.len()
                                } else {
                                    rng.below(10)
                                };
                                ParameterValue::DoubleArray((0..n).map(|_| rng.f64()).collect())
                            }
                            _ => any_value(rng),
                        }
                    } else {
                        any_value(rng)
                    };
                    (name, v)
                })
                .collect();
            return ParamsInput::Set { node, values };
        }
        let node_name = NODES[node].name();
        let mut args = vec![node_name.to_string(), "--ros-args".to_string()];
        let mut file = None;
        for _ in 0..rng.range(1, 6) {
            match rng.below(10) {
                0..=3 => {
                    let name = if rng.chance(0.9) {
                        (*rng.pick(&names)).clone()
                    } else {
                        if rng.chance(0.5) {
                            "use_sim_time".to_string()
                        } else {
                            rng.string()
                        }
                    };
                    let v = yaml_value(rng, declared.0.get(&name));
                    args.push(rng.pick(&["-p", "--param"]).to_string());
                    args.push(match rng.below(8) {
                        0 => format!("{node_name}:{name}:={v}"),
                        1 => format!("other:{name}:={v}"),
                        2 => format!("{name}={v}"),
                        _ => format!("{name}:={v}"),
                    });
                }
                4 => {
                    args.push("--params-file".into());
                    args.push(if rng.chance(0.9) {
                        self.file.display().to_string()
                    } else {
                        rng.string()
                    });
                    file = Some(params_yaml(rng, node_name, declared));
                }
                5 | 6 => {
                    args.push(rng.pick(&["-r", "--remap"]).to_string());
                    let from = rng
                        .pick(&[
                            "__node",
                            "__ns",
                            "__name",
                            "state",
                            "/fault_set",
                            "~/x",
                            "motor_command",
                            "clock",
                        ])
                        .to_string();
                    let to = if rng.chance(0.5) {
                        rng.pick(&["x", "/ns", "/a/b", "renamed", "state_gated", "~/y", "/"])
                            .to_string()
                    } else {
                        rng.string()
                    };
                    args.push(if rng.chance(0.2) {
                        format!("{node_name}:{from}:={to}")
                    } else {
                        format!("{from}:={to}")
                    });
                }
                7 => {
                    args.push("--log-level".into());
                    args.push(
                        rng.pick(&[
                            "debug",
                            "INFO",
                            "warn",
                            "fatal",
                            "plant_node:=error",
                            "x:=y",
                            "",
                        ])
                        .to_string(),
                    );
                }
                8 => args.push(
                    rng.pick(&[
                        "--enable-rosout-logs",
                        "--disable-stdout-logs",
                        "--",
                        "-e",
                        "--bogus",
                    ])
                    .to_string(),
                ),
                _ => args.push(rng.string()),
            }
        }
        ParamsInput::Args { node, args, file }
    }

    fn execute(&mut self, input: &ParamsInput) -> Result<(), String> {
        self.count += 1;
        match input {
            ParamsInput::Set { node, values } => {
                let mut v = self.declared[*node].clone();
                for (name, value) in values {
                    v.0.insert(name.clone(), value.clone());
                }
                from_values(NODES[*node], &v)
            }
            ParamsInput::Args { node, args, file } => {
                if let Some(text) = file {
                    std::fs::write(&self.file, text)
                        .map_err(|e| format!("cannot write {}: {e}", self.file.display()))?;
                }
                let (_, ros) = RosArgs::split(args.iter().cloned()).map_err(|e| e.to_string())?;
                start(NODES[*node], &ros)
            }
        }
    }

    fn describe(&self, input: &ParamsInput) -> String {
        match input {
            ParamsInput::Set { node, values } => {
                format!("{}: set {values:?}", NODES[*node].name())
            }
            ParamsInput::Args { args, file, .. } => {
                let mut s = format!("{args:?}");
                if let Some(t) = file {
                    s.push_str(&format!(" with {} = {t:?}", self.file.display()));
                }
                s
            }
        }
    }
}

impl Drop for ParamsTarget {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.file);
    }
}
