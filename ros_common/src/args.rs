//! ROS 2 command-line arguments (`--ros-args ... [--]`) and name resolution.
//!
//! Understood inside `--ros-args`:
//! - `-p` / `--param [node:]name:=value` (value as YAML: `3`, `2.5`, `true`,
//!   `hexa`, `[-300, -150]`)
//! - `--params-file FILE` (ROS 2 YAML: `node: {ros__parameters: {...}}`,
//!   `/**:`, `/ns/node:` ...)
//! - `-r` / `--remap [node:]from:=to`, including `__ns:=/ns`, `__node:=name`
//!   (also `__name`), and topic remaps such as `fault_set:=/faults`
//! - `--log-level LEVEL` or `--log-level name:=LEVEL` (debug, info, warn,
//!   error, fatal)
//! - `--enable-rosout-logs` / `--disable-rosout-logs`,
//!   `--enable-stdout-logs` / `--disable-stdout-logs`,
//!   `--enable-external-lib-logs` / `--disable-external-lib-logs`
//! - `-e` / `--enclave /NAME` (the SROS2 enclave, [`crate::security`])
//!
//! Anything else inside `--ros-args` is an error; arguments outside it are
//! returned untouched for the node's own parser (e.g. clap).

use std::path::PathBuf;

use crate::params::ParamInput;

/// A bad ROS argument.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ArgsError {
    /// A flag without its value.
    #[error("ROS argument `{0}` needs a value")]
    MissingValue(String),
    /// `name:=value` expected.
    #[error("ROS argument `{flag} {arg}`: expected `name:=value`")]
    BadAssignment {
        /// The flag.
        flag: String,
        /// Its argument.
        arg: String,
    },
    /// A parameter value that is not valid YAML for a parameter.
    #[error("ROS argument `-p {name}:={value}`: {reason}")]
    BadParamValue {
        /// Parameter name.
        name: String,
        /// The text.
        value: String,
        /// Why.
        reason: String,
    },
    /// An unknown flag inside `--ros-args`.
    #[error("unknown ROS argument `{0}` (after --ros-args; end ROS arguments with --)")]
    Unknown(String),
    /// An unknown log level.
    #[error("unknown log level `{0}`: expected debug, info, warn, error or fatal")]
    BadLogLevel(String),
    /// A bad node name, namespace or topic name.
    #[error("bad {what} `{name}`: {reason}")]
    BadName {
        /// "node name", "namespace", "topic name".
        what: &'static str,
        /// The name.
        name: String,
        /// Why.
        reason: String,
    },
}

/// `-p [node:]name:=value`.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamOverride {
    /// Only for this node (`node:name:=value`), else for every node.
    pub node: Option<String>,
    /// The parameter.
    pub name: String,
    /// The value, as parsed.
    pub value: ParamInput,
}

/// `-r [node:]from:=to`.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Remap {
    /// Only for this node, else for every node.
    pub node: Option<String>,
    /// What to replace (`__ns`, `__node`, or a topic name).
    pub from: String,
    /// The replacement.
    pub to: String,
}

/// The ROS arguments of a process.
#[derive(Debug, Clone, PartialEq)]
pub struct RosArgs {
    /// `-p`, in order (later wins).
    pub params: Vec<ParamOverride>,
    /// `--params-file`, in order (applied before `-p`).
    pub params_files: Vec<PathBuf>,
    /// `-r`, in order (first match wins, as in ROS).
    pub remaps: Vec<Remap>,
    /// `--log-level LEVEL`.
    pub log_level: Option<log::LevelFilter>,
    /// `--log-level logger:=LEVEL`, in order.
    pub logger_levels: Vec<(String, log::LevelFilter)>,
    /// Log to `/rosout` (default true).
    pub rosout_logs: bool,
    /// Log to stderr (default true).
    pub stdout_logs: bool,
    /// Show RustDDS/ros2-client messages below warnings (default false).
    pub external_lib_logs: bool,
    /// `-e` / `--enclave /NAME`: the security enclave (crate::security).
    pub enclave: Option<String>,
}

impl Default for RosArgs {
    fn default() -> Self {
        RosArgs {
            params: Vec::new(),
            params_files: Vec::new(),
            remaps: Vec::new(),
            log_level: None,
            logger_levels: Vec::new(),
            rosout_logs: true,
            stdout_logs: true,
            external_lib_logs: false,
            enclave: None,
        }
    }
}

fn split_assignment(flag: &str, arg: &str) -> Result<(Option<String>, String, String), ArgsError> {
    let bad = || ArgsError::BadAssignment {
        flag: flag.to_string(),
        arg: arg.to_string(),
    };
    let (lhs, rhs) = arg.split_once(":=").ok_or_else(bad)?;
    let (node, name) = match lhs.split_once(':') {
        Some((node, name)) => (Some(node.to_string()), name),
        None => (None, lhs),
    };
    if name.is_empty() {
        return Err(bad());
    }
    Ok((node, name.to_string(), rhs.to_string()))
}

fn parse_level(s: &str) -> Result<log::LevelFilter, ArgsError> {
    Ok(match s.to_ascii_lowercase().as_str() {
        "debug" => log::LevelFilter::Debug,
        "info" => log::LevelFilter::Info,
        "warn" | "warning" => log::LevelFilter::Warn,
        "error" | "fatal" => log::LevelFilter::Error,
        "unset" => log::LevelFilter::Info,
        _ => return Err(ArgsError::BadLogLevel(s.to_string())),
    })
}

impl RosArgs {
    /// Split the process arguments (`std::env::args()`) into the node's own
    /// arguments (program name first) and the ROS arguments.
    pub fn from_env() -> Result<(Vec<String>, RosArgs), ArgsError> {
        Self::split(std::env::args())
    }

    /// Split `args` (program name first) into the other arguments and the
    /// ROS arguments.
    pub fn split(
        args: impl IntoIterator<Item = String>,
    ) -> Result<(Vec<String>, RosArgs), ArgsError> {
        let mut rest = Vec::new();
        let mut ros = RosArgs::default();
        let mut it = args.into_iter();
        let mut in_ros = false;
        while let Some(arg) = it.next() {
            if arg == "--ros-args" {
                in_ros = true;
                continue;
            }
            if !in_ros {
                rest.push(arg);
                continue;
            }
            let mut value = |flag: &str| it.next().ok_or(ArgsError::MissingValue(flag.into()));
            match arg.as_str() {
                "--" => in_ros = false,
                "-p" | "--param" => {
                    let a = value(&arg)?;
                    let (node, name, text) = split_assignment(&arg, &a)?;
                    let value =
                        ParamInput::parse(&text).map_err(|reason| ArgsError::BadParamValue {
                            name: name.clone(),
                            value: text.clone(),
                            reason,
                        })?;
                    ros.params.push(ParamOverride { node, name, value });
                }
                "--params-file" => ros.params_files.push(PathBuf::from(value(&arg)?)),
                "-r" | "--remap" => {
                    let a = value(&arg)?;
                    let (node, from, to) = split_assignment(&arg, &a)?;
                    ros.remaps.push(Remap { node, from, to });
                }
                "--log-level" => {
                    let a = value(&arg)?;
                    match a.split_once(":=") {
                        Some((logger, level)) => ros
                            .logger_levels
                            .push((logger.to_string(), parse_level(level)?)),
                        None => ros.log_level = Some(parse_level(&a)?),
                    }
                }
                "--enable-rosout-logs" => ros.rosout_logs = true,
                "--disable-rosout-logs" => ros.rosout_logs = false,
                "--enable-stdout-logs" => ros.stdout_logs = true,
                "--disable-stdout-logs" => ros.stdout_logs = false,
                "--enable-external-lib-logs" => ros.external_lib_logs = true,
                "--disable-external-lib-logs" => ros.external_lib_logs = false,
                "-e" | "--enclave" => ros.enclave = Some(value(&arg)?),
                "--log-config-file" | "--log-file-name" => {
                    // Accepted for compatibility with launch tools; no effect.
                    value(&arg)?;
                }
                _ => return Err(ArgsError::Unknown(arg)),
            }
        }
        Ok((rest, ros))
    }

    fn remaps_for<'a>(&'a self, node: &'a str) -> impl Iterator<Item = &'a Remap> + 'a {
        self.remaps
            .iter()
            .filter(move |r| r.node.as_deref().is_none_or(|n| n == node))
    }

    /// The node name: `__node` (or `__name`) if remapped, else `default`.
    pub fn node_name(&self, default: &str) -> Result<String, ArgsError> {
        let name = self
            .remaps_for(default)
            .find(|r| r.from == "__node" || r.from == "__name")
            .map(|r| r.to.clone())
            .unwrap_or_else(|| default.to_string());
        validate_token(&name).map_err(|reason| ArgsError::BadName {
            what: "node name",
            name: name.clone(),
            reason,
        })?;
        Ok(name)
    }

    /// The namespace (absolute, `/` by default) of the node `default_name`.
    pub fn namespace(&self, default_name: &str) -> Result<String, ArgsError> {
        let ns = self
            .remaps_for(default_name)
            .find(|r| r.from == "__ns")
            .map(|r| r.to.clone())
            .unwrap_or_else(|| "/".to_string());
        normalize_namespace(&ns).map_err(|reason| ArgsError::BadName {
            what: "namespace",
            name: ns,
            reason,
        })
    }

    /// The `--log-level` that applies to the node `name`.
    pub fn log_level_for(&self, name: &str) -> Option<log::LevelFilter> {
        self.logger_levels
            .iter()
            .rev()
            .find(|(logger, _)| logger == name)
            .map(|(_, level)| *level)
            .or(self.log_level)
    }

    /// The `-p` overrides that apply to the node `name`, in order.
    pub fn params_for<'a>(&'a self, name: &'a str) -> impl Iterator<Item = &'a ParamOverride> + 'a {
        self.params
            .iter()
            .filter(move |p| p.node.as_deref().is_none_or(|n| n == name))
    }

    /// The fully qualified topic name `topic` resolves to for a node `node`
    /// in namespace `ns`, after topic remapping.
    pub fn resolve_topic(
        &self,
        topic: &str,
        ns: &str,
        node: &str,
        original_node_name: &str,
    ) -> Result<String, ArgsError> {
        let bad = |name: &str, reason: String| ArgsError::BadName {
            what: "topic name",
            name: name.to_string(),
            reason,
        };
        let resolved = resolve_name(topic, ns, node).map_err(|r| bad(topic, r))?;
        for r in self.remaps_for(original_node_name) {
            if r.from.starts_with("__") {
                continue;
            }
            if resolve_name(&r.from, ns, node).ok().as_deref() == Some(resolved.as_str()) {
                return resolve_name(&r.to, ns, node).map_err(|reason| bad(&r.to, reason));
            }
        }
        Ok(resolved)
    }
}

/// Check one name token: letters, digits and `_`, not starting with a digit,
/// no `__`.
pub fn validate_token(t: &str) -> Result<(), String> {
    if t.is_empty() {
        return Err("empty".into());
    }
    if t.starts_with(|c: char| c.is_ascii_digit()) {
        return Err("must not start with a digit".into());
    }
    if let Some(c) = t
        .chars()
        .find(|c| !(c.is_ascii_alphanumeric() || *c == '_'))
    {
        return Err(format!("character `{c}` is not allowed"));
    }
    if t.contains("__") {
        return Err("must not contain `__`".into());
    }
    Ok(())
}

/// `uav1` or `/uav1/` → `/uav1`; `/` stays `/`.
pub fn normalize_namespace(ns: &str) -> Result<String, String> {
    let trimmed = ns.trim_matches('/');
    if trimmed.is_empty() {
        return Ok("/".into());
    }
    for t in trimmed.split('/') {
        validate_token(t)?;
    }
    Ok(format!("/{trimmed}"))
}

/// Resolve a ROS name to a fully qualified one: `/x` stays, `x` goes under
/// `ns`, `~/x` under `ns/node`.
pub fn resolve_name(name: &str, ns: &str, node: &str) -> Result<String, String> {
    let ns = ns.trim_end_matches('/');
    let full = if name == "~" {
        format!("{ns}/{node}")
    } else if let Some(rest) = name.strip_prefix("~/") {
        format!("{ns}/{node}/{rest}")
    } else if name.starts_with('/') {
        name.to_string()
    } else {
        format!("{ns}/{name}")
    };
    if full.ends_with('/') || full.contains("//") {
        return Err("must not end with `/` or contain `//`".into());
    }
    for t in full.trim_start_matches('/').split('/') {
        validate_token(t)?;
    }
    Ok(full)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn split(a: &[&str]) -> Result<(Vec<String>, RosArgs), ArgsError> {
        RosArgs::split(a.iter().map(|s| s.to_string()))
    }

    #[test]
    fn splits_ros_args_from_the_rest() {
        let (rest, ros) = split(&[
            "plant_node",
            "--verbose",
            "--ros-args",
            "-p",
            "frame:=octo",
            "--param",
            "poles:=[-300, -150]",
            "-r",
            "__ns:=/uav1",
            "--params-file",
            "p.yaml",
            "--",
            "--json",
        ])
        .unwrap();
        assert_eq!(rest, vec!["plant_node", "--verbose", "--json"]);
        assert_eq!(ros.params.len(), 2);
        assert_eq!(ros.params[0].name, "frame");
        assert_eq!(ros.params[0].value, ParamInput::String("octo".into()));
        assert_eq!(
            ros.params[1].value,
            ParamInput::IntegerArray(vec![-300, -150])
        );
        assert_eq!(ros.params_files, vec![PathBuf::from("p.yaml")]);
        assert_eq!(ros.namespace("plant_node").unwrap(), "/uav1");
        assert_eq!(ros.node_name("plant_node").unwrap(), "plant_node");
    }

    #[test]
    fn no_ros_args() {
        let (rest, ros) = split(&["n", "solve", "--theta=-0.1"]).unwrap();
        assert_eq!(rest, vec!["n", "solve", "--theta=-0.1"]);
        assert_eq!(ros, RosArgs::default());
    }

    #[test]
    fn errors_name_the_problem() {
        assert_eq!(
            split(&["n", "--ros-args", "-p"]).unwrap_err(),
            ArgsError::MissingValue("-p".into())
        );
        assert!(matches!(
            split(&["n", "--ros-args", "-p", "frame=octo"]).unwrap_err(),
            ArgsError::BadAssignment { .. }
        ));
        assert_eq!(
            split(&["n", "--ros-args", "--frob"]).unwrap_err(),
            ArgsError::Unknown("--frob".into())
        );
        assert!(split(&["n", "--ros-args", "--log-level", "loud"]).is_err());
        let (_, ros) = split(&["n", "--ros-args", "-r", "__ns:=/a b"]).unwrap();
        assert!(ros
            .namespace("n")
            .unwrap_err()
            .to_string()
            .contains("namespace"));
    }

    #[test]
    fn node_specific_rules() {
        let (_, ros) = split(&[
            "n",
            "--ros-args",
            "-r",
            "other:__node:=x",
            "-r",
            "plant_node:__node:=plant",
            "-p",
            "other:rate:=1",
            "-p",
            "rate:=2",
            "--log-level",
            "plant_node:=debug",
        ])
        .unwrap();
        assert_eq!(ros.node_name("plant_node").unwrap(), "plant");
        let p: Vec<_> = ros.params_for("plant_node").collect();
        assert_eq!(p.len(), 1);
        assert_eq!(p[0].value, ParamInput::Integer(2));
        assert_eq!(
            ros.log_level_for("plant_node"),
            Some(log::LevelFilter::Debug)
        );
        assert_eq!(ros.log_level_for("other"), None);
    }

    #[test]
    fn names() {
        assert_eq!(resolve_name("state", "/", "n").unwrap(), "/state");
        assert_eq!(resolve_name("state", "/uav1", "n").unwrap(), "/uav1/state");
        assert_eq!(
            resolve_name("stabilizer/status", "/uav1", "n").unwrap(),
            "/uav1/stabilizer/status"
        );
        assert_eq!(resolve_name("/clock", "/uav1", "n").unwrap(), "/clock");
        assert_eq!(resolve_name("~/x", "/uav1", "n").unwrap(), "/uav1/n/x");
        assert!(resolve_name("a//b", "/", "n").is_err());
        assert!(resolve_name("1a", "/", "n").is_err());
        assert_eq!(normalize_namespace("uav1/").unwrap(), "/uav1");
        assert_eq!(normalize_namespace("/").unwrap(), "/");
    }

    #[test]
    fn topic_remap() {
        let (_, ros) = split(&["n", "--ros-args", "-r", "fault_set:=/faults"]).unwrap();
        assert_eq!(
            ros.resolve_topic("fault_set", "/", "n", "n").unwrap(),
            "/faults"
        );
        assert_eq!(ros.resolve_topic("state", "/", "n", "n").unwrap(), "/state");
    }
}
