//! Generates the Rust message types from the `.msg` files.
//!
//! Sources: `msg/*.msg` (package `multirotor_msgs`, Rust module `msg`) and the
//! vendored standard definitions `deps/<package>/msg/*.msg` (Rust module
//! `<package>`). The output, `$OUT_DIR/generated.rs`, is included by
//! `src/lib.rs`.

#[path = "codegen/parser.rs"]
mod parser;

use std::{
    collections::{BTreeMap, BTreeSet},
    fmt::Write as _,
    fs,
    path::{Path, PathBuf},
};

use parser::{ArrayKind, BaseType, Field, FieldType, MsgSpec};

/// Our own package.
const OWN_PACKAGE: &str = "multirotor_msgs";
/// The Rust module holding our own package's types.
const OWN_MODULE: &str = "msg";

const RUST_KEYWORDS: &[&str] = &[
    "as", "async", "await", "box", "break", "const", "continue", "crate", "dyn", "else", "enum",
    "extern", "false", "fn", "for", "gen", "if", "impl", "in", "let", "loop", "match", "mod",
    "move", "mut", "priv", "pub", "ref", "return", "self", "Self", "static", "struct", "super",
    "trait", "true", "try", "type", "typeof", "unsafe", "use", "where", "while", "yield",
    "abstract", "become", "do", "final", "macro", "override", "unsized", "virtual",
];

fn main() {
    if let Err(e) = run() {
        // A build script reports errors by failing; the message names the file.
        eprintln!("error generating message types: {e}");
        std::process::exit(1);
    }
}

fn run() -> Result<(), String> {
    let manifest = PathBuf::from(std::env::var("CARGO_MANIFEST_DIR").map_err(|e| e.to_string())?);
    let out_dir = PathBuf::from(std::env::var("OUT_DIR").map_err(|e| e.to_string())?);
    println!("cargo:rerun-if-changed=build.rs");
    println!("cargo:rerun-if-changed=codegen");
    println!("cargo:rerun-if-changed=msg");
    println!("cargo:rerun-if-changed=deps");

    // (package, name) -> spec, in a stable order.
    let mut specs: BTreeMap<(String, String), MsgSpec> = BTreeMap::new();
    load_dir(&manifest.join("msg"), OWN_PACKAGE, &mut specs)?;
    let deps = manifest.join("deps");
    for entry in read_dir_sorted(&deps)? {
        if entry.is_dir() {
            let pkg = file_name(&entry)?;
            load_dir(&entry.join("msg"), &pkg, &mut specs)?;
        }
    }

    // Every nested type must be defined.
    for spec in specs.values() {
        for f in &spec.fields {
            if let BaseType::Msg { package, name } = &f.ty.base {
                if !specs.contains_key(&(package.clone(), name.clone())) {
                    return Err(format!(
                        "{}: field `{}` uses `{package}/{name}`, which has no .msg file \
                         (vendor it under msgs/deps/{package}/msg/{name}.msg)",
                        spec.type_name(),
                        f.name
                    ));
                }
            }
            if matches!(f.ty.base, BaseType::WString(_)) {
                return Err(format!(
                    "{}: field `{}`: wstring is not supported",
                    spec.type_name(),
                    f.name
                ));
            }
        }
    }

    let code = generate(&specs)?;
    fs::write(out_dir.join("generated.rs"), code).map_err(|e| e.to_string())?;
    Ok(())
}

fn read_dir_sorted(dir: &Path) -> Result<Vec<PathBuf>, String> {
    let mut v: Vec<PathBuf> = fs::read_dir(dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .map(|e| e.map(|e| e.path()).map_err(|e| e.to_string()))
        .collect::<Result<_, _>>()?;
    v.sort();
    Ok(v)
}

fn file_name(p: &Path) -> Result<String, String> {
    p.file_name()
        .and_then(|n| n.to_str())
        .map(str::to_string)
        .ok_or_else(|| format!("bad file name {}", p.display()))
}

fn load_dir(
    dir: &Path,
    package: &str,
    specs: &mut BTreeMap<(String, String), MsgSpec>,
) -> Result<(), String> {
    for path in read_dir_sorted(dir)? {
        if path.extension().and_then(|e| e.to_str()) != Some("msg") {
            continue;
        }
        let name = path
            .file_stem()
            .and_then(|n| n.to_str())
            .ok_or_else(|| format!("bad file name {}", path.display()))?
            .to_string();
        let text = fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let spec = parser::parse(package, &name, &text)?;
        specs.insert((package.to_string(), name), spec);
    }
    Ok(())
}

fn module_of(package: &str) -> &str {
    if package == OWN_PACKAGE {
        OWN_MODULE
    } else {
        package
    }
}

fn rust_field_name(name: &str) -> String {
    if RUST_KEYWORDS.contains(&name) {
        format!("{name}_")
    } else {
        name.to_string()
    }
}

fn rust_base_type(b: &BaseType) -> String {
    match b {
        BaseType::Bool => "bool".into(),
        BaseType::Byte | BaseType::Char | BaseType::Uint8 => "u8".into(),
        BaseType::Float32 => "f32".into(),
        BaseType::Float64 => "f64".into(),
        BaseType::Int8 => "i8".into(),
        BaseType::Int16 => "i16".into(),
        BaseType::Uint16 => "u16".into(),
        BaseType::Int32 => "i32".into(),
        BaseType::Uint32 => "u32".into(),
        BaseType::Int64 => "i64".into(),
        BaseType::Uint64 => "u64".into(),
        BaseType::String(_) | BaseType::WString(_) => "::std::string::String".into(),
        BaseType::Msg { package, name } => format!("crate::{}::{name}", module_of(package)),
    }
}

fn rust_type(t: &FieldType) -> String {
    let b = rust_base_type(&t.base);
    match t.array {
        ArrayKind::Single => b,
        ArrayKind::Unbounded | ArrayKind::Bounded(_) => format!("::std::vec::Vec<{b}>"),
        ArrayKind::Fixed(n) => format!("[{b}; {n}]"),
    }
}

/// A Rust literal of type `b` for the `.msg` value text `v`.
fn literal(b: &BaseType, v: &str) -> Result<String, String> {
    let v = v.trim();
    let bad = || format!("bad {b} value `{v}`");
    Ok(match b {
        BaseType::Bool => match v {
            "true" | "True" | "1" => "true".into(),
            "false" | "False" | "0" => "false".into(),
            _ => return Err(bad()),
        },
        BaseType::Float32 | BaseType::Float64 => {
            let x: f64 = v.parse().map_err(|_| bad())?;
            let (t, sfx) = if *b == BaseType::Float32 {
                ("f32", "f32")
            } else {
                ("f64", "f64")
            };
            if x.is_nan() {
                format!("{t}::NAN")
            } else if x.is_infinite() {
                format!("{}{t}::INFINITY", if x < 0.0 { "-" } else { "" })
            } else {
                format!("{x:?}{sfx}")
            }
        }
        BaseType::String(_) | BaseType::WString(_) => {
            format!("{:?}", parser::unquote(v))
        }
        BaseType::Msg { .. } => return Err(bad()),
        _ => {
            let (min, max): (i128, i128) = match b {
                BaseType::Byte | BaseType::Char | BaseType::Uint8 => (0, u8::MAX.into()),
                BaseType::Int8 => (i8::MIN.into(), i8::MAX.into()),
                BaseType::Int16 => (i16::MIN.into(), i16::MAX.into()),
                BaseType::Uint16 => (0, u16::MAX.into()),
                BaseType::Int32 => (i32::MIN.into(), i32::MAX.into()),
                BaseType::Uint32 => (0, u32::MAX.into()),
                BaseType::Int64 => (i64::MIN.into(), i64::MAX.into()),
                _ => (0, u64::MAX.into()),
            };
            let x: i128 = if let Some(h) = v.strip_prefix("0x") {
                i128::from_str_radix(h, 16).map_err(|_| bad())?
            } else {
                v.parse().map_err(|_| bad())?
            };
            if x < min || x > max {
                return Err(format!("{b} value `{v}` out of range"));
            }
            x.to_string()
        }
    })
}

/// The Rust expression for a field's default (`.msg` default or zero).
fn default_expr(f: &Field) -> Result<Option<String>, String> {
    let Some(text) = &f.default else {
        return Ok(match f.ty.array {
            ArrayKind::Fixed(n) if n > 32 => {
                Some("::core::array::from_fn(|_| ::core::default::Default::default())".into())
            }
            _ => None,
        });
    };
    let lit = |v: &str| {
        let l = literal(&f.ty.base, v)?;
        Ok::<_, String>(match f.ty.base {
            BaseType::String(_) | BaseType::WString(_) => {
                format!("::std::string::String::from({l})")
            }
            _ => l,
        })
    };
    Ok(Some(match f.ty.array {
        ArrayKind::Single => lit(text)?,
        _ => {
            let inner = text
                .trim()
                .strip_prefix('[')
                .and_then(|s| s.strip_suffix(']'))
                .ok_or_else(|| format!("array default of `{}` must be `[...]`", f.name))?;
            let items: Vec<String> = inner
                .split(',')
                .map(str::trim)
                .filter(|s| !s.is_empty())
                .map(lit)
                .collect::<Result<_, _>>()?;
            match f.ty.array {
                ArrayKind::Fixed(n) => {
                    if items.len() != n {
                        return Err(format!(
                            "default of `{}` has {} values, needs {n}",
                            f.name,
                            items.len()
                        ));
                    }
                    format!("[{}]", items.join(", "))
                }
                _ => format!("::std::vec![{}]", items.join(", ")),
            }
        }
    }))
}

fn doc_attr(out: &mut String, indent: &str, lines: &[String]) {
    for l in lines {
        let _ = writeln!(out, "{indent}#[doc = {:?}]", format!(" {l}"));
    }
}

/// The ros2msg "complete message definition", as rosbag2 writes it.
fn full_definition(
    specs: &BTreeMap<(String, String), MsgSpec>,
    root: &MsgSpec,
) -> Result<String, String> {
    fn rec(
        specs: &BTreeMap<(String, String), MsgSpec>,
        spec: &MsgSpec,
        seen: &mut BTreeSet<String>,
        depth: usize,
    ) -> Result<String, String> {
        if depth > 64 {
            return Err(format!("{}: nesting too deep", spec.type_name()));
        }
        let mut s = spec.text.clone();
        for dep in spec.dependencies() {
            if seen.insert(dep.clone()) {
                let (pkg, name) = dep.split_once('/').ok_or("bad dependency")?;
                let d = specs
                    .get(&(pkg.to_string(), name.to_string()))
                    .ok_or_else(|| format!("missing {dep}"))?;
                s.push('\n');
                s.push_str(&"=".repeat(80));
                s.push_str("\nMSG: ");
                s.push_str(&dep);
                s.push('\n');
                s.push_str(&rec(specs, d, seen, depth + 1)?);
            }
        }
        Ok(s)
    }
    rec(specs, root, &mut BTreeSet::new(), 0)
}

fn generate(specs: &BTreeMap<(String, String), MsgSpec>) -> Result<String, String> {
    let mut out = String::new();
    out.push_str("// @generated by msgs/build.rs from the .msg files. Do not edit.\n\n");

    let mut by_module: BTreeMap<&str, Vec<&MsgSpec>> = BTreeMap::new();
    for spec in specs.values() {
        by_module
            .entry(module_of(&spec.package))
            .or_default()
            .push(spec);
    }

    for (module, list) in &by_module {
        let package = &list[0].package;
        let _ = writeln!(
            out,
            "#[doc = {:?}]",
            format!(" Message types of the ROS 2 package `{package}`.")
        );
        let _ = writeln!(
            out,
            "#[allow(rustdoc::bare_urls, rustdoc::broken_intra_doc_links, rustdoc::invalid_html_tags)]"
        );
        let _ = writeln!(out, "pub mod {module} {{");
        for spec in list {
            generate_type(&mut out, specs, spec)?;
        }
        out.push_str("}\n\n");
    }

    out.push_str("/// Every message type of this crate, for look-up by name.\n");
    out.push_str("pub static ALL_TYPES: &[crate::TypeInfo] = &[\n");
    for spec in specs.values() {
        let _ = writeln!(
            out,
            "    crate::TypeInfo::of::<crate::{}::{}>(),",
            module_of(&spec.package),
            spec.name
        );
    }
    out.push_str("];\n\n");

    out.push_str("/// Call `visitor` with the Rust type named `type_name` (`pkg/msg/Name`);\n");
    out.push_str("/// `None` for a name this crate does not have. See [`crate::visit_type`].\n");
    out.push_str("fn visit_canonical<V: crate::TypeVisitor>(type_name: &str, visitor: V) -> Option<V::Output> {\n");
    out.push_str("    match type_name {\n");
    for spec in specs.values() {
        let _ = writeln!(
            out,
            "        {:?} => Some(visitor.visit::<crate::{}::{}>()),",
            spec.type_name(),
            module_of(&spec.package),
            spec.name
        );
    }
    out.push_str("        _ => None,\n    }\n}\n");
    Ok(out)
}

fn generate_type(
    out: &mut String,
    specs: &BTreeMap<(String, String), MsgSpec>,
    spec: &MsgSpec,
) -> Result<(), String> {
    let ctx = |e: String| format!("{}: {e}", spec.type_name());
    let name = &spec.name;
    let mut fields = spec.fields.clone();
    if fields.is_empty() {
        // As rosidl does: an empty struct still carries one byte on the wire.
        fields.push(Field {
            name: "structure_needs_at_least_one_member".into(),
            ty: FieldType {
                base: BaseType::Uint8,
                array: ArrayKind::Single,
            },
            default: None,
            doc: vec!["Placeholder that ROS adds to messages without fields.".into()],
        });
    }

    let mut defaults = Vec::new();
    for f in &fields {
        defaults.push(default_expr(f).map_err(ctx)?);
    }
    let derive_default = defaults.iter().all(Option::is_none);

    // The struct.
    let mut doc: Vec<String> = spec.doc.clone();
    if !doc.is_empty() {
        doc.push(String::new());
    }
    doc.push(format!("ROS 2 type `{}`.", spec.type_name()));
    doc_attr(out, "    ", &doc);
    let _ = writeln!(
        out,
        "    #[derive(Debug, Clone, PartialEq, ::serde::Serialize, ::serde::Deserialize{})]",
        if derive_default { ", Default" } else { "" }
    );
    let _ = writeln!(out, "    pub struct {name} {{");
    for f in &fields {
        let mut d = f.doc.clone();
        d.push(format!("`{}`", f.ty));
        if let Some(v) = &f.default {
            d.push(format!("Default: `{v}`."));
        }
        doc_attr(out, "        ", &d);
        let rname = rust_field_name(&f.name);
        if rname != f.name {
            let _ = writeln!(out, "        #[serde(rename = {:?})]", f.name);
        }
        if let ArrayKind::Fixed(_) = f.ty.array {
            let _ = writeln!(out, "        #[serde(with = \"crate::fixed_array\")]");
        }
        let _ = writeln!(out, "        pub {rname}: {},", rust_type(&f.ty));
    }
    out.push_str("    }\n\n");

    if !derive_default {
        let _ = writeln!(out, "    impl ::core::default::Default for {name} {{");
        out.push_str("        fn default() -> Self {\n            Self {\n");
        for (f, d) in fields.iter().zip(&defaults) {
            let e = d
                .clone()
                .unwrap_or_else(|| "::core::default::Default::default()".into());
            let _ = writeln!(out, "                {}: {e},", rust_field_name(&f.name));
        }
        out.push_str("            }\n        }\n    }\n\n");
    }

    if !spec.constants.is_empty() {
        let _ = writeln!(out, "    impl {name} {{");
        for c in &spec.constants {
            doc_attr(out, "        ", &c.doc);
            let ty = match c.ty {
                BaseType::String(_) | BaseType::WString(_) => "&'static str".to_string(),
                _ => rust_base_type(&c.ty),
            };
            let lit = literal(&c.ty, &c.value).map_err(ctx)?;
            let _ = writeln!(out, "        pub const {}: {ty} = {lit};", c.name);
        }
        out.push_str("    }\n\n");
    }

    let full = full_definition(specs, spec)?;
    let _ = writeln!(out, "    impl crate::RosMessage for {name} {{");
    let _ = writeln!(
        out,
        "        const PACKAGE: &'static str = {:?};",
        spec.package
    );
    let _ = writeln!(out, "        const NAME: &'static str = {name:?};");
    let _ = writeln!(
        out,
        "        const TYPE_NAME: &'static str = {:?};",
        spec.type_name()
    );
    let _ = writeln!(
        out,
        "        const DEFINITION: &'static str = {:?};",
        spec.text
    );
    let _ = writeln!(
        out,
        "        const FULL_DEFINITION: &'static str = {full:?};"
    );
    out.push_str("        const FIELDS: &'static [crate::FieldInfo] = &[\n");
    for f in &spec.fields {
        let _ = writeln!(
            out,
            "            crate::FieldInfo {{ name: {:?}, ros_type: {:?} }},",
            f.name,
            f.ty.to_string()
        );
    }
    out.push_str("        ];\n    }\n\n");
    Ok(())
}
