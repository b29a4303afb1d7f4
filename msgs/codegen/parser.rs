//! A parser for ROS 2 `.msg` files.
//!
//! Used by `build.rs` to generate the Rust types, and compiled into the
//! crate's tests (`tests/parser.rs`) so that the parser itself is tested.
//! It covers the `.msg` grammar of the ROS 2 interface specification:
//! primitive and nested types (`pkg/Type`, or `Type` for the same package),
//! unbounded (`T[]`), bounded (`T[<=N]`) and fixed (`T[N]`) arrays, bounded
//! strings (`string<=N`), constants (`TYPE NAME=VALUE`), default values
//! (`TYPE name VALUE`) and `#` comments.

#![allow(dead_code)]

use std::fmt;

/// The element type of a field or constant.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum BaseType {
    Bool,
    Byte,
    Char,
    Float32,
    Float64,
    Int8,
    Uint8,
    Int16,
    Uint16,
    Int32,
    Uint32,
    Int64,
    Uint64,
    /// `string` or `string<=N`.
    String(Option<usize>),
    /// `wstring` or `wstring<=N`.
    WString(Option<usize>),
    /// A nested message, with its package resolved.
    Msg {
        package: String,
        name: String,
    },
}

impl BaseType {
    /// Parse a type token without array suffix; `package` resolves a nested
    /// type written without a package.
    pub fn parse(token: &str, package: &str) -> Result<BaseType, String> {
        let prim = match token {
            "bool" => Some(BaseType::Bool),
            "byte" => Some(BaseType::Byte),
            "char" => Some(BaseType::Char),
            "float32" => Some(BaseType::Float32),
            "float64" => Some(BaseType::Float64),
            "int8" => Some(BaseType::Int8),
            "uint8" => Some(BaseType::Uint8),
            "int16" => Some(BaseType::Int16),
            "uint16" => Some(BaseType::Uint16),
            "int32" => Some(BaseType::Int32),
            "uint32" => Some(BaseType::Uint32),
            "int64" => Some(BaseType::Int64),
            "uint64" => Some(BaseType::Uint64),
            "string" => Some(BaseType::String(None)),
            "wstring" => Some(BaseType::WString(None)),
            _ => None,
        };
        if let Some(p) = prim {
            return Ok(p);
        }
        for (prefix, wide) in [("string<=", false), ("wstring<=", true)] {
            if let Some(n) = token.strip_prefix(prefix) {
                let n: usize = n
                    .parse()
                    .map_err(|_| format!("bad string bound in type `{token}`"))?;
                return Ok(if wide {
                    BaseType::WString(Some(n))
                } else {
                    BaseType::String(Some(n))
                });
            }
        }
        let (pkg, name) = match token.split_once('/') {
            Some((pkg, name)) => (pkg, name),
            None => (package, token),
        };
        // ROS 2 also allows `pkg/msg/Type`.
        let name = name.strip_prefix("msg/").unwrap_or(name);
        if !is_identifier(pkg) || !is_identifier(name) || name.contains('/') {
            return Err(format!("bad type `{token}`"));
        }
        if !name.starts_with(|c: char| c.is_ascii_uppercase()) {
            return Err(format!(
                "unknown type `{token}` (a message type starts with an upper-case letter)"
            ));
        }
        Ok(BaseType::Msg {
            package: pkg.to_string(),
            name: name.to_string(),
        })
    }

    /// Whether this is a primitive (not a nested message).
    pub fn is_primitive(&self) -> bool {
        !matches!(self, BaseType::Msg { .. })
    }
}

impl fmt::Display for BaseType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            BaseType::Bool => f.write_str("bool"),
            BaseType::Byte => f.write_str("byte"),
            BaseType::Char => f.write_str("char"),
            BaseType::Float32 => f.write_str("float32"),
            BaseType::Float64 => f.write_str("float64"),
            BaseType::Int8 => f.write_str("int8"),
            BaseType::Uint8 => f.write_str("uint8"),
            BaseType::Int16 => f.write_str("int16"),
            BaseType::Uint16 => f.write_str("uint16"),
            BaseType::Int32 => f.write_str("int32"),
            BaseType::Uint32 => f.write_str("uint32"),
            BaseType::Int64 => f.write_str("int64"),
            BaseType::Uint64 => f.write_str("uint64"),
            BaseType::String(None) => f.write_str("string"),
            BaseType::String(Some(n)) => write!(f, "string<={n}"),
            BaseType::WString(None) => f.write_str("wstring"),
            BaseType::WString(Some(n)) => write!(f, "wstring<={n}"),
            BaseType::Msg { package, name } => write!(f, "{package}/{name}"),
        }
    }
}

/// Array-ness of a field.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ArrayKind {
    /// A single value.
    Single,
    /// `T[]`
    Unbounded,
    /// `T[<=N]`
    Bounded(usize),
    /// `T[N]`
    Fixed(usize),
}

/// The full type of a field.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct FieldType {
    pub base: BaseType,
    pub array: ArrayKind,
}

impl FieldType {
    /// Parse a type token such as `uint8[]`, `float64[3]`, `Pose` or
    /// `std_msgs/Header`.
    pub fn parse(token: &str, package: &str) -> Result<FieldType, String> {
        let (base, array) = match token.find('[') {
            None => (token, ArrayKind::Single),
            Some(i) => {
                let inner = token[i + 1..]
                    .strip_suffix(']')
                    .ok_or_else(|| format!("bad array type `{token}`"))?;
                let array = if inner.is_empty() {
                    ArrayKind::Unbounded
                } else if let Some(n) = inner.strip_prefix("<=") {
                    ArrayKind::Bounded(
                        n.parse()
                            .map_err(|_| format!("bad array bound in `{token}`"))?,
                    )
                } else {
                    ArrayKind::Fixed(
                        inner
                            .parse()
                            .map_err(|_| format!("bad array size in `{token}`"))?,
                    )
                };
                (&token[..i], array)
            }
        };
        Ok(FieldType {
            base: BaseType::parse(base, package)?,
            array,
        })
    }
}

impl fmt::Display for FieldType {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.base)?;
        match self.array {
            ArrayKind::Single => Ok(()),
            ArrayKind::Unbounded => f.write_str("[]"),
            ArrayKind::Bounded(n) => write!(f, "[<={n}]"),
            ArrayKind::Fixed(n) => write!(f, "[{n}]"),
        }
    }
}

/// One field of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Field {
    pub name: String,
    pub ty: FieldType,
    /// The default value as written, if any.
    pub default: Option<String>,
    /// Comment lines just above the field and a trailing comment.
    pub doc: Vec<String>,
}

/// One constant of a message.
#[derive(Debug, Clone, PartialEq)]
pub struct Constant {
    pub name: String,
    pub ty: BaseType,
    /// The value as written (quotes removed for strings).
    pub value: String,
    pub doc: Vec<String>,
}

/// A parsed `.msg` file.
#[derive(Debug, Clone, PartialEq)]
pub struct MsgSpec {
    pub package: String,
    pub name: String,
    pub fields: Vec<Field>,
    pub constants: Vec<Constant>,
    /// The comment block at the top of the file.
    pub doc: Vec<String>,
    /// The file text, verbatim.
    pub text: String,
}

impl MsgSpec {
    /// `pkg/msg/Name`.
    pub fn type_name(&self) -> String {
        format!("{}/msg/{}", self.package, self.name)
    }

    /// The nested message types this one refers to, as `pkg/Name`, sorted
    /// and without repetition (the order rosbag2 uses).
    pub fn dependencies(&self) -> std::collections::BTreeSet<String> {
        self.fields
            .iter()
            .filter_map(|f| match &f.ty.base {
                BaseType::Msg { package, name } => Some(format!("{package}/{name}")),
                _ => None,
            })
            .collect()
    }
}

/// Whether `s` is a ROS identifier (letters, digits, `_`, not starting with a
/// digit).
pub fn is_identifier(s: &str) -> bool {
    !s.is_empty()
        && !s.starts_with(|c: char| c.is_ascii_digit())
        && s.chars().all(|c| c.is_ascii_alphanumeric() || c == '_')
}

/// Split `s` into the value part and an optional `#` comment, leaving `#`
/// inside quotes alone.
fn split_comment(s: &str) -> (&str, Option<&str>) {
    let mut quote: Option<char> = None;
    let mut escaped = false;
    for (i, c) in s.char_indices() {
        if escaped {
            escaped = false;
            continue;
        }
        match (quote, c) {
            (Some(_), '\\') => escaped = true,
            (Some(q), c) if c == q => quote = None,
            (None, '"') | (None, '\'') => quote = Some(c),
            (None, '#') => return (&s[..i], Some(s[i + 1..].trim())),
            _ => {}
        }
    }
    (s, None)
}

/// Remove one level of matching quotes, if present.
pub fn unquote(s: &str) -> &str {
    let s = s.trim();
    for q in ['"', '\''] {
        if s.len() >= 2 && s.starts_with(q) && s.ends_with(q) {
            return &s[1..s.len() - 1];
        }
    }
    s
}

/// Parse the text of `package/msg/name.msg`.
pub fn parse(package: &str, name: &str, text: &str) -> Result<MsgSpec, String> {
    let mut spec = MsgSpec {
        package: package.to_string(),
        name: name.to_string(),
        fields: Vec::new(),
        constants: Vec::new(),
        doc: Vec::new(),
        text: text.to_string(),
    };
    let mut pending_doc: Vec<String> = Vec::new();
    let mut in_header = true;
    for (lineno, raw) in text.lines().enumerate() {
        let err = |m: String| format!("{package}/msg/{name}.msg:{}: {m}", lineno + 1);
        let line = raw.trim();
        if let Some(comment) = line.strip_prefix('#') {
            pending_doc.push(comment.trim().to_string());
            continue;
        }
        if in_header {
            // The comment block the file starts with documents the message.
            spec.doc.append(&mut pending_doc);
            in_header = false;
        }
        if line.is_empty() {
            pending_doc.clear();
            continue;
        }
        let (ty_token, rest) = match line.split_once(char::is_whitespace) {
            Some((t, r)) => (t, r.trim_start()),
            None => return Err(err(format!("expected `TYPE NAME`, got `{line}`"))),
        };
        let name_len = rest
            .find(|c: char| !(c.is_ascii_alphanumeric() || c == '_'))
            .unwrap_or(rest.len());
        let item_name = &rest[..name_len];
        if !is_identifier(item_name) {
            return Err(err(format!("bad name in `{line}`")));
        }
        let after = rest[name_len..].trim_start();
        let mut doc = std::mem::take(&mut pending_doc);
        if let Some(value) = after.strip_prefix('=') {
            let ty = BaseType::parse(ty_token, package).map_err(&err)?;
            if !ty.is_primitive() {
                return Err(err(format!("constant `{item_name}` must be primitive")));
            }
            if ty_token.contains('[') {
                return Err(err(format!("constant `{item_name}` cannot be an array")));
            }
            let (value, comment) = split_comment(value);
            if let Some(c) = comment {
                doc.push(c.to_string());
            }
            let value = value.trim();
            let value = match ty {
                BaseType::String(_) | BaseType::WString(_) => unquote(value).to_string(),
                _ => value.to_string(),
            };
            if value.is_empty() {
                return Err(err(format!("constant `{item_name}` has no value")));
            }
            spec.constants.push(Constant {
                name: item_name.to_string(),
                ty,
                value,
                doc,
            });
        } else {
            let ty = FieldType::parse(ty_token, package).map_err(&err)?;
            if let Some(next) = rest[name_len..].chars().next() {
                if !(next.is_whitespace() || next == '#') {
                    return Err(err(format!("bad field name in `{line}`")));
                }
            }
            let (value, comment) = split_comment(after);
            if let Some(c) = comment {
                doc.push(c.to_string());
            }
            let value = value.trim();
            let default = if value.is_empty() {
                None
            } else {
                if !ty.base.is_primitive() {
                    return Err(err(format!(
                        "field `{item_name}` of a message type cannot have a default"
                    )));
                }
                Some(value.to_string())
            };
            if spec.fields.iter().any(|f| f.name == item_name) {
                return Err(err(format!("duplicate field `{item_name}`")));
            }
            spec.fields.push(Field {
                name: item_name.to_string(),
                ty,
                default,
                doc,
            });
        }
    }
    Ok(spec)
}
