//! What a node's ROS arguments make of it, without DDS: its name and
//! namespace (`-r __node:=`, `-r __ns:=`) and its typed parameters
//! (defaults, then `--params-file`s in order, then `-p` in order, coerced to
//! the declared types, then [`Parameters::from_values`]). [`NodeBuilder::build`]
//! does exactly this before it opens DDS, and the fuzzer calls it as is.
//!
//! [`NodeBuilder::build`]: crate::NodeBuilder::build

use ros2_client::NodeName;

use crate::{
    args::RosArgs,
    error::RosError,
    params::{self, ParamValues, Parameters},
};

/// A node resolved from its ROS arguments.
#[derive(Debug, Clone)]
pub struct Resolved<P> {
    /// The node name (after `-r __node:=`).
    pub name: String,
    /// The namespace (after `-r __ns:=`), `/` by default.
    pub namespace: String,
    /// `/namespace/name`.
    pub fqn: String,
    /// Every declared parameter's value.
    pub values: ParamValues,
    /// The typed, validated parameters.
    pub params: P,
    /// `use_sim_time`, if it was given.
    pub use_sim_time: Option<bool>,
    /// Parameters given that the node does not declare (ignored; the node
    /// says so once its logger runs).
    pub unknown: Vec<String>,
}

/// Resolve the node normally called `default_name` from `args`.
pub fn resolve<P: Parameters>(args: &RosArgs, default_name: &str) -> Result<Resolved<P>, RosError> {
    let name = args.node_name(default_name)?;
    let namespace = args.namespace(default_name)?;
    let fqn = if namespace == "/" {
        format!("/{name}")
    } else {
        format!("{namespace}/{name}")
    };
    NodeName::new(&namespace, &name).map_err(|e| RosError::Node {
        name: fqn.clone(),
        reason: e.to_string(),
    })?;

    // defaults, then files in order, then -p in order
    let mut values = ParamValues::defaults::<P>();
    let mut inputs = Vec::new();
    for file in &args.params_files {
        for (n, v) in params::load_params_file(file, &fqn)? {
            inputs.push((n, v, format!("params file {}", file.display())));
        }
    }
    for o in args.params.iter().filter(|o| {
        o.node
            .as_deref()
            .is_none_or(|n| n == name || n == default_name)
    }) {
        inputs.push((o.name.clone(), o.value.clone(), "-p".to_string()));
    }
    let mut use_sim_time = None;
    let mut unknown = Vec::new();
    for n in params::apply_inputs(&mut values, &inputs)? {
        if n != "use_sim_time" {
            unknown.push(n);
            continue;
        }
        let last = inputs.iter().rev().find(|(m, _, _)| *m == n);
        match last.map(|(_, v, _)| v) {
            Some(params::ParamInput::Bool(b)) => use_sim_time = Some(*b),
            Some(v) => {
                return Err(params::ParamError::WrongType {
                    name: n,
                    expected: "bool",
                    found: v.type_name(),
                    origin: None,
                }
                .into())
            }
            None => {}
        }
    }
    let params = P::from_values(&values)?;
    Ok(Resolved {
        name,
        namespace,
        fqn,
        values,
        params,
        use_sim_time,
        unknown,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{ParamError, ParamSpec, ParameterValue};

    #[derive(Debug, Clone, PartialEq)]
    struct Rate(f64);
    impl Parameters for Rate {
        fn declare() -> Vec<ParamSpec> {
            vec![ParamSpec::double("rate", 2.0)]
        }
        fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
            let r = v.f64("rate")?;
            if r < 0.0 {
                return Err(ParamError::invalid("rate", "must be ≥ 0"));
            }
            Ok(Rate(r))
        }
    }

    fn args(v: &[&str]) -> RosArgs {
        RosArgs::split(
            std::iter::once("x")
                .chain(v.iter().copied())
                .map(String::from),
        )
        .unwrap()
        .1
    }

    #[test]
    fn names_and_parameters() {
        let r = resolve::<Rate>(
            &args(&[
                "--ros-args",
                "-r",
                "__ns:=/uav",
                "-r",
                "__node:=a1",
                "-p",
                "rate:=5.0",
                "-p",
                "other_node:rate:=7.0",
                "-p",
                "colour:=red",
                "-p",
                "use_sim_time:=true",
            ]),
            "allocator_node",
        )
        .unwrap();
        assert_eq!(
            (r.name.as_str(), r.namespace.as_str(), r.fqn.as_str()),
            ("a1", "/uav", "/uav/a1")
        );
        assert_eq!(r.params, Rate(5.0));
        assert_eq!(r.values.0.get("rate"), Some(&ParameterValue::Double(5.0)));
        assert_eq!(r.unknown, ["colour"]);
        assert_eq!(r.use_sim_time, Some(true));
        assert!(resolve::<Rate>(&args(&["--ros-args", "-p", "rate:=-1.0"]), "n").is_err());
        assert!(resolve::<Rate>(&args(&["--ros-args", "-p", "use_sim_time:=3"]), "n").is_err());
        assert!(resolve::<Rate>(&args(&["--ros-args", "-r", "__node:=bad name"]), "n").is_err());
    }
}
