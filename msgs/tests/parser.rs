//! Tests of the `.msg` parser that `build.rs` uses.

#[path = "../codegen/parser.rs"]
mod parser;

use parser::{parse, ArrayKind, BaseType, FieldType};

#[test]
fn types() {
    let t = |s: &str| FieldType::parse(s, "my_pkg").unwrap();
    assert_eq!(t("float64").base, BaseType::Float64);
    assert_eq!(t("uint8[]").array, ArrayKind::Unbounded);
    assert_eq!(t("float64[36]").array, ArrayKind::Fixed(36));
    assert_eq!(t("int32[<=5]").array, ArrayKind::Bounded(5));
    assert_eq!(t("string<=10").base, BaseType::String(Some(10)));
    assert_eq!(
        t("Pose").base,
        BaseType::Msg {
            package: "my_pkg".into(),
            name: "Pose".into()
        }
    );
    assert_eq!(
        t("std_msgs/msg/Header").base,
        BaseType::Msg {
            package: "std_msgs".into(),
            name: "Header".into()
        }
    );
    assert_eq!(
        t("geometry_msgs/Point[]").to_string(),
        "geometry_msgs/Point[]"
    );
    assert!(FieldType::parse("float65", "p").is_err());
    assert!(FieldType::parse("uint8[x]", "p").is_err());
}

#[test]
fn lines() {
    let text = "# Header comment\n\
                # second line\n\
                \n\
                int32 A=1 # trailing\n\
                string S=\"x # not a comment\"\n\
                # about x\n\
                float64 x 1.5   # one and a half\n\
                float64[3] v [1, 2, 3]\n\
                Other o\n\
                string  name\n";
    let m = parse("p", "M", text).unwrap();
    assert_eq!(m.doc, vec!["Header comment", "second line"]);
    assert_eq!(m.constants.len(), 2);
    assert_eq!(m.constants[0].name, "A");
    assert_eq!(m.constants[0].value, "1");
    assert_eq!(m.constants[0].doc, vec!["trailing"]);
    assert_eq!(m.constants[1].value, "x # not a comment");
    let names: Vec<&str> = m.fields.iter().map(|f| f.name.as_str()).collect();
    assert_eq!(names, ["x", "v", "o", "name"]);
    assert_eq!(m.fields[0].default.as_deref(), Some("1.5"));
    assert_eq!(m.fields[0].doc, vec!["about x", "one and a half"]);
    assert_eq!(m.fields[1].default.as_deref(), Some("[1, 2, 3]"));
    assert_eq!(m.fields[2].ty.to_string(), "p/Other");
    assert_eq!(
        m.dependencies().into_iter().collect::<Vec<_>>(),
        vec!["p/Other".to_string()]
    );
    assert_eq!(m.type_name(), "p/msg/M");
}

#[test]
fn errors_name_the_line() {
    let e = parse("p", "M", "float64 x\nfloat64\n").unwrap_err();
    assert!(e.contains("p/msg/M.msg:2"), "{e}");
    assert!(parse("p", "M", "float64 x\nfloat64 x\n")
        .unwrap_err()
        .contains("duplicate"));
    assert!(parse("p", "M", "Other o 3\n").is_err());
    assert!(parse("p", "M", "float64 x-1\n").is_err());
}

#[test]
fn parses_every_vendored_and_own_file() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let mut n = 0;
    let mut dirs = vec![("multirotor_msgs".to_string(), root.join("msg"))];
    for e in std::fs::read_dir(root.join("deps")).unwrap() {
        let e = e.unwrap().path();
        if !e.is_dir() {
            continue;
        }
        dirs.push((
            e.file_name().unwrap().to_str().unwrap().to_string(),
            e.join("msg"),
        ));
    }
    for (pkg, dir) in dirs {
        for f in std::fs::read_dir(&dir).unwrap() {
            let f = f.unwrap().path();
            let name = f.file_stem().unwrap().to_str().unwrap().to_string();
            let text = std::fs::read_to_string(&f).unwrap();
            parse(&pkg, &name, &text).unwrap();
            n += 1;
        }
    }
    assert!(n >= 27, "{n}");
}
