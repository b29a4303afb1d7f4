//! Typed node parameters, visible to `ros2 param` / rclpy parameter clients.
//!
//! A node describes its parameters with a type implementing [`Parameters`]:
//! the declarations ([`ParamSpec`]: name, default, description) and a
//! function that reads and validates the whole set from [`ParamValues`],
//! naming the parameter in any error. The same function checks the start-up
//! values (defaults, `--params-file`, `-p`) and every later change through the
//! parameter services, so a bad `ros2 param set` is refused with the reason.
//! Accepted changes reach the node through [`Params::changed`].
//!
//! ```
//! use multirotor_ros::params::{ParamError, ParamSpec, ParamValues, Parameters};
//!
//! #[derive(Clone, Debug, PartialEq)]
//! struct Gains { rate: f64, poles: Vec<f64> }
//!
//! impl Parameters for Gains {
//!     fn declare() -> Vec<ParamSpec> {
//!         vec![
//!             ParamSpec::double("rate", 100.0).description("loop rate, Hz"),
//!             ParamSpec::double_array("poles", vec![-300.0, -150.0]),
//!         ]
//!     }
//!     fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
//!         let rate = v.f64("rate")?;
//!         if !(rate > 0.0) {
//!             return Err(ParamError::invalid("rate", "must be positive"));
//!         }
//!         Ok(Gains { rate, poles: v.f64_array("poles")? })
//!     }
//! }
//! let g = Gains::from_values(&ParamValues::defaults::<Gains>()).unwrap();
//! assert_eq!(g.rate, 100.0);
//! ```

use std::{
    collections::BTreeMap,
    path::{Path, PathBuf},
    str::FromStr,
    sync::{Arc, Mutex},
};

pub use ros2_client::ParameterValue;
use tokio::sync::watch;
use yaml_rust2::{Yaml, YamlLoader};

/// A bad parameter; every variant names the parameter.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ParamError {
    /// [`Parameters::from_values`] asked for a parameter that is not declared.
    #[error("parameter `{0}` is not declared")]
    Missing(String),
    /// The value has the wrong type.
    #[error(
        "parameter `{name}`: expected {expected}, got {found}{}",
        source_suffix(origin)
    )]
    WrongType {
        /// The parameter.
        name: String,
        /// The declared type.
        expected: &'static str,
        /// The type given.
        found: &'static str,
        /// Where the value came from (`-p`, a params file), if known.
        origin: Option<String>,
    },
    /// The value has the right type but is not acceptable.
    #[error("parameter `{name}`: {reason}")]
    Invalid {
        /// The parameter.
        name: String,
        /// Why not.
        reason: String,
    },
    /// The parameter cannot change while the node runs.
    #[error("parameter `{0}` is read-only while the node runs; restart the node to change it")]
    ReadOnly(String),
    /// A params file could not be read or parsed.
    #[error("params file {}: {reason}", path.display())]
    File {
        /// The file.
        path: PathBuf,
        /// What is wrong.
        reason: String,
    },
}

fn source_suffix(origin: &Option<String>) -> String {
    origin
        .as_ref()
        .map(|o| format!(" (from {o})"))
        .unwrap_or_default()
}

impl ParamError {
    /// A value of the right type that is not acceptable.
    pub fn invalid(name: &str, reason: impl Into<String>) -> ParamError {
        ParamError::Invalid {
            name: name.to_string(),
            reason: reason.into(),
        }
    }
}

/// The type of a parameter value, as ROS names it.
pub fn type_name(v: &ParameterValue) -> &'static str {
    match v {
        ParameterValue::NotSet => "no value",
        ParameterValue::Boolean(_) => "bool",
        ParameterValue::Integer(_) => "integer",
        ParameterValue::Double(_) => "double",
        ParameterValue::String(_) => "string",
        ParameterValue::ByteArray(_) => "byte array",
        ParameterValue::BooleanArray(_) => "bool array",
        ParameterValue::IntegerArray(_) => "integer array",
        ParameterValue::DoubleArray(_) => "double array",
        ParameterValue::StringArray(_) => "string array",
    }
}

/// The declaration of one parameter.
#[derive(Debug, Clone, PartialEq)]
pub struct ParamSpec {
    /// The name (`.` separates namespaces, as in ROS).
    pub name: String,
    /// The default value; its type is the parameter's type.
    pub default: ParameterValue,
    /// What it means (shown in `--help`-like listings and in errors).
    pub description: String,
    /// Refuse changes while the node runs.
    pub read_only: bool,
}

impl ParamSpec {
    /// A parameter with the given default.
    pub fn new(name: &str, default: ParameterValue) -> ParamSpec {
        ParamSpec {
            name: name.to_string(),
            default,
            description: String::new(),
            read_only: false,
        }
    }
    /// A bool parameter.
    pub fn bool(name: &str, default: bool) -> ParamSpec {
        Self::new(name, ParameterValue::Boolean(default))
    }
    /// An integer parameter.
    pub fn integer(name: &str, default: i64) -> ParamSpec {
        Self::new(name, ParameterValue::Integer(default))
    }
    /// A double parameter.
    pub fn double(name: &str, default: f64) -> ParamSpec {
        Self::new(name, ParameterValue::Double(default))
    }
    /// A string parameter.
    pub fn string(name: &str, default: &str) -> ParamSpec {
        Self::new(name, ParameterValue::String(default.to_string()))
    }
    /// A double-array parameter.
    pub fn double_array(name: &str, default: Vec<f64>) -> ParamSpec {
        Self::new(name, ParameterValue::DoubleArray(default))
    }
    /// An integer-array parameter.
    pub fn integer_array(name: &str, default: Vec<i64>) -> ParamSpec {
        Self::new(name, ParameterValue::IntegerArray(default))
    }
    /// A string-array parameter.
    pub fn string_array(name: &str, default: Vec<String>) -> ParamSpec {
        Self::new(name, ParameterValue::StringArray(default))
    }
    /// Set the description.
    pub fn description(mut self, d: &str) -> ParamSpec {
        self.description = d.to_string();
        self
    }
    /// Make it read-only while the node runs.
    pub fn read_only(mut self) -> ParamSpec {
        self.read_only = true;
        self
    }
}

/// A node's typed parameter set.
pub trait Parameters: Clone + Send + Sync + 'static {
    /// The declarations.
    fn declare() -> Vec<ParamSpec>;
    /// Read and validate the set; an error names the parameter.
    fn from_values(values: &ParamValues) -> Result<Self, ParamError>;
}

/// No parameters.
impl Parameters for () {
    fn declare() -> Vec<ParamSpec> {
        Vec::new()
    }
    fn from_values(_: &ParamValues) -> Result<(), ParamError> {
        Ok(())
    }
}

/// Parameter values by name, with typed getters whose errors name the
/// parameter.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct ParamValues(pub BTreeMap<String, ParameterValue>);

impl ParamValues {
    /// The declared defaults of `P`.
    pub fn defaults<P: Parameters>() -> ParamValues {
        ParamValues(
            P::declare()
                .into_iter()
                .map(|s| (s.name, s.default))
                .collect(),
        )
    }

    /// The raw value.
    pub fn get(&self, name: &str) -> Result<&ParameterValue, ParamError> {
        self.0
            .get(name)
            .ok_or_else(|| ParamError::Missing(name.to_string()))
    }

    fn wrong(name: &str, expected: &'static str, v: &ParameterValue) -> ParamError {
        ParamError::WrongType {
            name: name.to_string(),
            expected,
            found: type_name(v),
            origin: None,
        }
    }

    /// A double (an integer value is accepted too).
    pub fn f64(&self, name: &str) -> Result<f64, ParamError> {
        match self.get(name)? {
            ParameterValue::Double(x) => Ok(*x),
            ParameterValue::Integer(i) => Ok(*i as f64),
            v => Err(Self::wrong(name, "double", v)),
        }
    }

    /// An integer.
    pub fn i64(&self, name: &str) -> Result<i64, ParamError> {
        match self.get(name)? {
            ParameterValue::Integer(i) => Ok(*i),
            v => Err(Self::wrong(name, "integer", v)),
        }
    }

    /// A bool.
    pub fn bool(&self, name: &str) -> Result<bool, ParamError> {
        match self.get(name)? {
            ParameterValue::Boolean(b) => Ok(*b),
            v => Err(Self::wrong(name, "bool", v)),
        }
    }

    /// A string.
    pub fn str(&self, name: &str) -> Result<&str, ParamError> {
        match self.get(name)? {
            ParameterValue::String(s) => Ok(s),
            v => Err(Self::wrong(name, "string", v)),
        }
    }

    /// A double array (an integer array is accepted too).
    pub fn f64_array(&self, name: &str) -> Result<Vec<f64>, ParamError> {
        match self.get(name)? {
            ParameterValue::DoubleArray(x) => Ok(x.clone()),
            ParameterValue::IntegerArray(x) => Ok(x.iter().map(|&i| i as f64).collect()),
            v => Err(Self::wrong(name, "double array", v)),
        }
    }

    /// An integer array.
    pub fn i64_array(&self, name: &str) -> Result<Vec<i64>, ParamError> {
        match self.get(name)? {
            ParameterValue::IntegerArray(x) => Ok(x.clone()),
            v => Err(Self::wrong(name, "integer array", v)),
        }
    }

    /// A string array.
    pub fn string_array(&self, name: &str) -> Result<Vec<String>, ParamError> {
        match self.get(name)? {
            ParameterValue::StringArray(x) => Ok(x.clone()),
            v => Err(Self::wrong(name, "string array", v)),
        }
    }

    /// A string parsed with `FromStr` (e.g. an enum such as the frame); the
    /// parse error becomes the reason.
    pub fn parse<T>(&self, name: &str) -> Result<T, ParamError>
    where
        T: FromStr,
        T::Err: std::fmt::Display,
    {
        self.str(name)?
            .parse()
            .map_err(|e: T::Err| ParamError::invalid(name, e.to_string()))
    }
}

/// A parameter value from the command line or a params file, typed as YAML
/// reads it, before it meets its declaration.
#[derive(Debug, Clone, PartialEq)]
pub enum ParamInput {
    /// `true` / `false`
    Bool(bool),
    /// `3`
    Integer(i64),
    /// `3.0`, `1e-3`
    Double(f64),
    /// anything else, or quoted
    String(String),
    /// `[true, false]`
    BoolArray(Vec<bool>),
    /// `[1, 2]`
    IntegerArray(Vec<i64>),
    /// `[1.0, 2]` (a mix of integers and doubles is doubles)
    DoubleArray(Vec<f64>),
    /// `[a, b]`
    StringArray(Vec<String>),
    /// `[]`: fits any array type
    EmptyArray,
}

impl ParamInput {
    /// Parse the value of `-p name:=value` as ROS does: as YAML.
    pub fn parse(text: &str) -> Result<ParamInput, String> {
        if text.trim().is_empty() {
            return Ok(ParamInput::String(String::new()));
        }
        let docs = YamlLoader::load_from_str(text).map_err(|e| e.to_string())?;
        match docs.first() {
            Some(y) => Self::from_yaml(y),
            None => Ok(ParamInput::String(String::new())),
        }
    }

    /// Convert a YAML node (a scalar or a list of scalars).
    pub fn from_yaml(y: &Yaml) -> Result<ParamInput, String> {
        Ok(match y {
            Yaml::Boolean(b) => ParamInput::Bool(*b),
            Yaml::Integer(i) => ParamInput::Integer(*i),
            Yaml::Real(r) => ParamInput::Double(
                r.parse()
                    .map_err(|_| format!("`{r}` is not a floating-point number"))?,
            ),
            Yaml::String(s) => ParamInput::String(s.clone()),
            Yaml::Array(items) => {
                if items.is_empty() {
                    return Ok(ParamInput::EmptyArray);
                }
                let scalars: Vec<ParamInput> = items
                    .iter()
                    .map(|i| match i {
                        Yaml::Array(_) | Yaml::Hash(_) => {
                            Err("nested lists and maps are not parameter values".to_string())
                        }
                        _ => Self::from_yaml(i),
                    })
                    .collect::<Result<_, _>>()?;
                let all = |f: fn(&ParamInput) -> bool| scalars.iter().all(f);
                if all(|s| matches!(s, ParamInput::Bool(_))) {
                    ParamInput::BoolArray(
                        scalars
                            .iter()
                            .filter_map(|s| match s {
                                ParamInput::Bool(b) => Some(*b),
                                _ => None,
                            })
                            .collect(),
                    )
                } else if all(|s| matches!(s, ParamInput::Integer(_))) {
                    ParamInput::IntegerArray(
                        scalars
                            .iter()
                            .filter_map(|s| match s {
                                ParamInput::Integer(i) => Some(*i),
                                _ => None,
                            })
                            .collect(),
                    )
                } else if all(|s| matches!(s, ParamInput::Integer(_) | ParamInput::Double(_))) {
                    ParamInput::DoubleArray(
                        scalars
                            .iter()
                            .filter_map(|s| match s {
                                ParamInput::Integer(i) => Some(*i as f64),
                                ParamInput::Double(x) => Some(*x),
                                _ => None,
                            })
                            .collect(),
                    )
                } else if all(|s| matches!(s, ParamInput::String(_))) {
                    ParamInput::StringArray(
                        scalars
                            .iter()
                            .filter_map(|s| match s {
                                ParamInput::String(x) => Some(x.clone()),
                                _ => None,
                            })
                            .collect(),
                    )
                } else {
                    return Err("a list must hold values of one type".into());
                }
            }
            Yaml::Hash(_) => return Err("a map is not a parameter value".into()),
            Yaml::Null => return Err("null is not a parameter value".into()),
            Yaml::Alias(_) | Yaml::BadValue => return Err("not a parameter value".into()),
        })
    }

    /// The ROS type name of what was given.
    pub fn type_name(&self) -> &'static str {
        match self {
            ParamInput::Bool(_) => "bool",
            ParamInput::Integer(_) => "integer",
            ParamInput::Double(_) => "double",
            ParamInput::String(_) => "string",
            ParamInput::BoolArray(_) => "bool array",
            ParamInput::IntegerArray(_) => "integer array",
            ParamInput::DoubleArray(_) => "double array",
            ParamInput::StringArray(_) => "string array",
            ParamInput::EmptyArray => "empty list",
        }
    }

    /// The value as the type of `declared`, widening integers to doubles
    /// where a double is declared; `None` if it does not fit.
    pub fn coerce_to(&self, declared: &ParameterValue) -> Option<ParameterValue> {
        use ParamInput as I;
        use ParameterValue as V;
        Some(match (self, declared) {
            (I::Bool(b), V::Boolean(_)) => V::Boolean(*b),
            (I::Integer(i), V::Integer(_)) => V::Integer(*i),
            (I::Integer(i), V::Double(_)) => V::Double(*i as f64),
            (I::Double(x), V::Double(_)) => V::Double(*x),
            (I::String(s), V::String(_)) => V::String(s.clone()),
            (I::BoolArray(a), V::BooleanArray(_)) => V::BooleanArray(a.clone()),
            (I::IntegerArray(a), V::IntegerArray(_)) => V::IntegerArray(a.clone()),
            (I::IntegerArray(a), V::DoubleArray(_)) => {
                V::DoubleArray(a.iter().map(|&i| i as f64).collect())
            }
            (I::IntegerArray(a), V::ByteArray(_)) => V::ByteArray(
                a.iter()
                    .map(|&i| u8::try_from(i).ok())
                    .collect::<Option<_>>()?,
            ),
            (I::DoubleArray(a), V::DoubleArray(_)) => V::DoubleArray(a.clone()),
            (I::StringArray(a), V::StringArray(_)) => V::StringArray(a.clone()),
            (I::EmptyArray, V::BooleanArray(_)) => V::BooleanArray(vec![]),
            (I::EmptyArray, V::IntegerArray(_)) => V::IntegerArray(vec![]),
            (I::EmptyArray, V::DoubleArray(_)) => V::DoubleArray(vec![]),
            (I::EmptyArray, V::StringArray(_)) => V::StringArray(vec![]),
            (I::EmptyArray, V::ByteArray(_)) => V::ByteArray(vec![]),
            _ => return None,
        })
    }
}

/// Whether the params-file node key `pattern` (`/**`, `/ns/node`, `node`,
/// `/**/node`, `/ns/*`) matches the fully qualified node name `fqn`.
pub fn node_key_matches(pattern: &str, fqn: &str) -> bool {
    fn m(p: &[&str], n: &[&str]) -> bool {
        match (p.first(), n.first()) {
            (None, None) => true,
            (Some(&"**"), _) => m(&p[1..], n) || (!n.is_empty() && m(p, &n[1..])),
            (Some(&"*"), Some(_)) => m(&p[1..], &n[1..]),
            (Some(a), Some(b)) if a == b => m(&p[1..], &n[1..]),
            _ => false,
        }
    }
    let tokens = |s: &str| -> Vec<String> {
        s.trim_start_matches('/')
            .split('/')
            .filter(|t| !t.is_empty())
            .map(str::to_string)
            .collect()
    };
    let p = tokens(pattern);
    let n = tokens(fqn);
    m(
        &p.iter().map(String::as_str).collect::<Vec<_>>(),
        &n.iter().map(String::as_str).collect::<Vec<_>>(),
    )
}

/// The parameters a ROS 2 params file gives the node `fqn`, in file order:
/// every `<node key>: {ros__parameters: {...}}` whose key matches (see
/// [`node_key_matches`]); nested maps become `a.b` names.
pub fn load_params_file(path: &Path, fqn: &str) -> Result<Vec<(String, ParamInput)>, ParamError> {
    let text = std::fs::read_to_string(path).map_err(|e| ParamError::File {
        path: path.to_path_buf(),
        reason: e.to_string(),
    })?;
    params_from_yaml_text(&text, fqn).map_err(|reason| ParamError::File {
        path: path.to_path_buf(),
        reason,
    })
}

/// [`load_params_file`] on text.
pub fn params_from_yaml_text(text: &str, fqn: &str) -> Result<Vec<(String, ParamInput)>, String> {
    let docs = YamlLoader::load_from_str(text).map_err(|e| e.to_string())?;
    let mut out = Vec::new();
    for doc in &docs {
        match doc {
            Yaml::Hash(_) => walk_nodes(doc, "", fqn, &mut out)?,
            Yaml::Null => {}
            _ => return Err("the top level must be a map of node names".into()),
        }
    }
    Ok(out)
}

fn key_str(k: &Yaml) -> Result<String, String> {
    match k {
        Yaml::String(s) => Ok(s.clone()),
        Yaml::Integer(i) => Ok(i.to_string()),
        Yaml::Boolean(b) => Ok(b.to_string()),
        Yaml::Real(r) => Ok(r.clone()),
        _ => Err("map keys must be names".into()),
    }
}

fn walk_nodes(
    y: &Yaml,
    path: &str,
    fqn: &str,
    out: &mut Vec<(String, ParamInput)>,
) -> Result<(), String> {
    let Yaml::Hash(h) = y else {
        return Err(format!("`{path}` must be a map"));
    };
    for (k, v) in h {
        let k = key_str(k)?;
        if k == "ros__parameters" {
            if node_key_matches(path, fqn) {
                walk_params(v, "", out)?;
            }
        } else {
            let sub = if path.is_empty() {
                k.clone()
            } else {
                format!(
                    "{}/{}",
                    path.trim_end_matches('/'),
                    k.trim_start_matches('/')
                )
            };
            walk_nodes(v, &sub, fqn, out)?;
        }
    }
    Ok(())
}

fn walk_params(y: &Yaml, prefix: &str, out: &mut Vec<(String, ParamInput)>) -> Result<(), String> {
    match y {
        Yaml::Hash(h) => {
            for (k, v) in h {
                let k = key_str(k)?;
                let name = if prefix.is_empty() {
                    k
                } else {
                    format!("{prefix}.{k}")
                };
                walk_params(v, &name, out)?;
            }
            Ok(())
        }
        Yaml::Null if prefix.is_empty() => Ok(()),
        _ => {
            let v = ParamInput::from_yaml(y).map_err(|e| format!("parameter `{prefix}`: {e}"))?;
            out.push((prefix.to_string(), v));
            Ok(())
        }
    }
}

/// Apply `inputs` (name, value, origin) to `values`, coercing to the declared
/// types. Returns the names that are not declared (ignored).
pub fn apply_inputs(
    values: &mut ParamValues,
    inputs: &[(String, ParamInput, String)],
) -> Result<Vec<String>, ParamError> {
    let mut unknown = Vec::new();
    for (name, input, origin) in inputs {
        let Some(declared) = values.0.get(name) else {
            if !unknown.contains(name) {
                unknown.push(name.clone());
            }
            continue;
        };
        let v = input
            .coerce_to(declared)
            .ok_or_else(|| ParamError::WrongType {
                name: name.clone(),
                expected: type_name(declared),
                found: input.type_name(),
                origin: Some(origin.clone()),
            })?;
        values.0.insert(name.clone(), v);
    }
    Ok(unknown)
}

/// A node's parameters while it runs: the current typed set, and a way to
/// wait for accepted changes.
pub struct Params<P> {
    rx: watch::Receiver<P>,
    values: Arc<Mutex<ParamValues>>,
}

impl<P: Parameters> Params<P> {
    pub(crate) fn new(rx: watch::Receiver<P>, values: Arc<Mutex<ParamValues>>) -> Self {
        Params { rx, values }
    }

    /// The current set.
    pub fn get(&self) -> P {
        self.rx.borrow().clone()
    }

    /// The current raw values.
    pub fn values(&self) -> ParamValues {
        match self.values.lock() {
            Ok(v) => v.clone(),
            Err(poisoned) => poisoned.into_inner().clone(),
        }
    }

    /// Wait for the next accepted change and return the new set; `None`
    /// once the node is gone. Cancel-safe (use it in `tokio::select!`).
    pub async fn changed(&mut self) -> Option<P> {
        self.rx.changed().await.ok()?;
        Some(self.rx.borrow_and_update().clone())
    }

    /// A receiver of its own (e.g. for another task).
    pub fn subscribe(&self) -> watch::Receiver<P> {
        self.rx.clone()
    }
}

impl<P: Parameters> Clone for Params<P> {
    fn clone(&self) -> Self {
        Params {
            rx: self.rx.clone(),
            values: Arc::clone(&self.values),
        }
    }
}

/// The shared state behind the validator and set action given to
/// ros2-client.
pub(crate) struct ParamState<P> {
    pub specs: Vec<ParamSpec>,
    pub values: Arc<Mutex<ParamValues>>,
    pub tx: watch::Sender<P>,
}

impl<P: Parameters> ParamState<P> {
    fn lock_values(&self) -> std::sync::MutexGuard<'_, ParamValues> {
        match self.values.lock() {
            Ok(v) => v,
            Err(poisoned) => poisoned.into_inner(),
        }
    }

    /// The set with `name` changed to `value`, validated.
    fn candidate(
        &self,
        name: &str,
        value: &ParameterValue,
    ) -> Result<(ParamValues, P), ParamError> {
        let Some(spec) = self.specs.iter().find(|s| s.name == name) else {
            return Err(ParamError::Missing(name.to_string()));
        };
        if matches!(value, ParameterValue::NotSet) {
            return Err(ParamError::invalid(
                name,
                "a declared parameter cannot be unset",
            ));
        }
        if std::mem::discriminant(value) != std::mem::discriminant(&spec.default) {
            return Err(ParamError::WrongType {
                name: name.to_string(),
                expected: type_name(&spec.default),
                found: type_name(value),
                origin: None,
            });
        }
        let mut values = self.lock_values().clone();
        let unchanged = values.0.get(name) == Some(value);
        if spec.read_only && !unchanged {
            return Err(ParamError::ReadOnly(name.to_string()));
        }
        values.0.insert(name.to_string(), value.clone());
        let p = P::from_values(&values)?;
        Ok((values, p))
    }

    /// ros2-client's validator: accept or refuse, with the reason.
    pub fn validate(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        self.candidate(name, value)
            .map(|_| ())
            .map_err(|e| e.to_string())
    }

    /// ros2-client's set action: store and notify.
    pub fn apply(&self, name: &str, value: &ParameterValue) -> Result<(), String> {
        let (values, p) = self.candidate(name, value).map_err(|e| e.to_string())?;
        let changed = {
            let mut cur = self.lock_values();
            let changed = *cur != values;
            *cur = values;
            changed
        };
        if changed {
            log::info!("parameter {name} = {}", display_value(value));
            self.tx.send_replace(p);
        }
        Ok(())
    }
}

/// A value as a user would type it.
pub fn display_value(v: &ParameterValue) -> String {
    fn list<T: std::fmt::Display>(v: &[T]) -> String {
        let items: Vec<String> = v.iter().map(ToString::to_string).collect();
        format!("[{}]", items.join(", "))
    }
    match v {
        ParameterValue::NotSet => "(not set)".into(),
        ParameterValue::Boolean(b) => b.to_string(),
        ParameterValue::Integer(i) => i.to_string(),
        ParameterValue::Double(x) => format!("{x:?}"),
        ParameterValue::String(s) => s.clone(),
        ParameterValue::ByteArray(a) => list(a),
        ParameterValue::BooleanArray(a) => list(a),
        ParameterValue::IntegerArray(a) => list(a),
        ParameterValue::DoubleArray(a) => {
            let items: Vec<String> = a.iter().map(|x| format!("{x:?}")).collect();
            format!("[{}]", items.join(", "))
        }
        ParameterValue::StringArray(a) => list(a),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Debug, PartialEq)]
    struct P {
        frame: String,
        rate: f64,
        poles: Vec<f64>,
    }

    impl Parameters for P {
        fn declare() -> Vec<ParamSpec> {
            vec![
                ParamSpec::string("frame", "hexa").read_only(),
                ParamSpec::double("rate", 100.0),
                ParamSpec::double_array("poles", vec![-300.0, -150.0]),
            ]
        }
        fn from_values(v: &ParamValues) -> Result<Self, ParamError> {
            let frame = v.str("frame")?.to_string();
            if !["quad", "hexa", "octo"].contains(&frame.as_str()) {
                return Err(ParamError::invalid("frame", "must be quad, hexa or octo"));
            }
            let rate = v.f64("rate")?;
            if rate <= 0.0 {
                return Err(ParamError::invalid("rate", "must be positive"));
            }
            let poles = v.f64_array("poles")?;
            if poles.len() != 2 || poles.iter().any(|p| *p >= 0.0) {
                return Err(ParamError::invalid("poles", "needs two negative values"));
            }
            Ok(P { frame, rate, poles })
        }
    }

    #[test]
    fn yaml_values() {
        assert_eq!(ParamInput::parse("3").unwrap(), ParamInput::Integer(3));
        assert_eq!(ParamInput::parse("-3.5").unwrap(), ParamInput::Double(-3.5));
        assert_eq!(ParamInput::parse("1e-3").unwrap(), ParamInput::Double(1e-3));
        assert_eq!(ParamInput::parse("true").unwrap(), ParamInput::Bool(true));
        assert_eq!(
            ParamInput::parse("hexa").unwrap(),
            ParamInput::String("hexa".into())
        );
        assert_eq!(
            ParamInput::parse("'42'").unwrap(),
            ParamInput::String("42".into())
        );
        assert_eq!(
            ParamInput::parse("[-300, -150]").unwrap(),
            ParamInput::IntegerArray(vec![-300, -150])
        );
        assert_eq!(
            ParamInput::parse("[-300.5, -150]").unwrap(),
            ParamInput::DoubleArray(vec![-300.5, -150.0])
        );
        assert_eq!(ParamInput::parse("[]").unwrap(), ParamInput::EmptyArray);
        assert!(ParamInput::parse("[1, a]").is_err());
        assert!(ParamInput::parse("{a: 1}").is_err());
    }

    #[test]
    fn coercion() {
        let d = ParameterValue::Double(0.0);
        assert_eq!(
            ParamInput::Integer(3).coerce_to(&d),
            Some(ParameterValue::Double(3.0))
        );
        assert_eq!(ParamInput::String("x".into()).coerce_to(&d), None);
        assert_eq!(
            ParamInput::Double(3.5).coerce_to(&ParameterValue::Integer(0)),
            None
        );
        assert_eq!(
            ParamInput::EmptyArray.coerce_to(&ParameterValue::DoubleArray(vec![1.0])),
            Some(ParameterValue::DoubleArray(vec![]))
        );
    }

    #[test]
    fn node_keys() {
        assert!(node_key_matches("/**", "/plant_node"));
        assert!(node_key_matches("/**", "/a/b/plant_node"));
        assert!(node_key_matches("plant_node", "/plant_node"));
        assert!(node_key_matches("/plant_node", "/plant_node"));
        assert!(!node_key_matches("/plant_node", "/uav1/plant_node"));
        assert!(node_key_matches("/uav1/plant_node", "/uav1/plant_node"));
        assert!(node_key_matches("/**/plant_node", "/uav1/plant_node"));
        assert!(node_key_matches("/uav1/*", "/uav1/plant_node"));
        assert!(!node_key_matches("/uav1/*", "/uav2/plant_node"));
        assert!(!node_key_matches("stabilizer_node", "/plant_node"));
    }

    #[test]
    fn params_file() {
        let text = r#"
/**:
  ros__parameters:
    frame: quad
    gains:
      k: 2
plant_node:
  ros__parameters:
    rate: 250
uav1:
  plant_node:
    ros__parameters:
      rate: 50.0
other_node:
  ros__parameters:
    rate: 1
"#;
        let p = params_from_yaml_text(text, "/plant_node").unwrap();
        assert_eq!(
            p,
            vec![
                ("frame".into(), ParamInput::String("quad".into())),
                ("gains.k".into(), ParamInput::Integer(2)),
                ("rate".into(), ParamInput::Integer(250)),
            ]
        );
        let p = params_from_yaml_text(text, "/uav1/plant_node").unwrap();
        assert_eq!(p.last().unwrap().1, ParamInput::Double(50.0));
        assert!(params_from_yaml_text("- 1\n- 2\n", "/x").is_err());
    }

    #[test]
    fn apply_and_validate() {
        let mut v = ParamValues::defaults::<P>();
        let unknown = apply_inputs(
            &mut v,
            &[
                ("rate".into(), ParamInput::Integer(50), "-p".into()),
                ("typo".into(), ParamInput::Integer(1), "-p".into()),
            ],
        )
        .unwrap();
        assert_eq!(unknown, vec!["typo".to_string()]);
        assert_eq!(v.f64("rate").unwrap(), 50.0);
        let e = apply_inputs(
            &mut v,
            &[(
                "rate".into(),
                ParamInput::String("fast".into()),
                "-p".into(),
            )],
        )
        .unwrap_err();
        assert_eq!(
            e.to_string(),
            "parameter `rate`: expected double, got string (from -p)"
        );
        let mut bad = v.clone();
        bad.0
            .insert("poles".into(), ParameterValue::DoubleArray(vec![1.0]));
        assert_eq!(
            P::from_values(&bad).unwrap_err().to_string(),
            "parameter `poles`: needs two negative values"
        );
    }

    #[test]
    fn runtime_changes() {
        let values = Arc::new(Mutex::new(ParamValues::defaults::<P>()));
        let p0 = P::from_values(&ParamValues::defaults::<P>()).unwrap();
        let (tx, rx) = watch::channel(p0);
        let state = ParamState::<P> {
            specs: P::declare(),
            values: Arc::clone(&values),
            tx,
        };
        let params = Params::new(rx, values);
        assert!(state
            .validate("rate", &ParameterValue::Double(-1.0))
            .is_err());
        assert_eq!(
            state
                .validate("rate", &ParameterValue::Integer(5))
                .unwrap_err(),
            "parameter `rate`: expected double, got integer"
        );
        assert!(state
            .validate("frame", &ParameterValue::String("quad".into()))
            .unwrap_err()
            .contains("read-only"));
        // Setting a read-only parameter to its current value is fine.
        assert!(state
            .validate("frame", &ParameterValue::String("hexa".into()))
            .is_ok());
        let rx2 = params.subscribe();
        state
            .apply("poles", &ParameterValue::DoubleArray(vec![-10.0, -20.0]))
            .unwrap();
        assert!(rx2.has_changed().unwrap());
        assert_eq!(params.get().poles, vec![-10.0, -20.0]);
        assert_eq!(
            params.values().f64_array("poles").unwrap(),
            vec![-10.0, -20.0]
        );
    }
}
