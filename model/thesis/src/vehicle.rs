//! Vehicle descriptions (beyond the thesis): any rotor layout, from a YAML
//! vehicle file, as a [`Frame`] of kind [`FrameKind::Custom`].
//!
//! Theorems 1 and 2 need of each rotor only its position, thrust axis, spin
//! direction, k_F and k_M; the allocation, linearization and gain work on
//! the `S_rot`, `S_tra` they give ([`Frame::from_rotors`]). The file format,
//! every key with its unit, is docs/vehicle.md:
//!
//! ```yaml
//! name: my_hexa
//! mass: 2.0                          # kg
//! inertia: [0.0297, 0.0293, 0.0483]  # kg m², principal
//! rotors:                            # motor 1 first
//!   - position: [0.365, 0.0, 0.0]    # m, body frame (E1 forward, E3 up)
//!     axis: [0, 0, 1]                # optional
//!     direction: P                   # P turns as the thesis's motor 1
//!     k_f: 1.79e-7                   # N/rpm²
//!     k_m: 4.38e-9                   # N m/rpm²
//!     u_max: 1.0e8                   # rpm²
//! motor_time_constant: 0.03          # s, optional
//! drag: {k_d: 2.666e-4, k_z: 5.197e-4, c_d: [0.023, 0.023, 0.046]}   # optional
//! ```
//!
//! Without `drag` the coefficients follow the scaling rule of
//! [`RotorDrag::scaled`] (k_d, k_z ∝ k_F^{3/4}, body drag ∝ the largest hub
//! distance squared); `drag: none` is the thesis's drag-free model. The
//! thesis's frames are built-in vehicles ([`builtin`]): `quad`, `hexa`,
//! `octo`, `hexa-ppnnpn`, with their printed matrices.

use yaml_rust2::{Yaml, YamlLoader};

use crate::aero::RotorDrag;
use crate::error::ModelError;
use crate::frame::{
    parse_frame_name, Frame, FrameKind, FrameParams, Rotor, G, MAX_MOTORS,
    PHYSICAL_MOTOR_TIME_CONSTANT,
};

/// One rotor as a vehicle file gives it.
#[derive(Debug, Clone, PartialEq)]
pub struct RotorSpec {
    /// Hub position (m, body frame: E1 forward, E3 up) from the centre of mass.
    pub position: [f64; 3],
    /// Thrust direction (body frame), normalized when the frame is built.
    pub axis: [f64; 3],
    /// P: turns as the thesis's motor 1 (counter-clockwise seen from above).
    pub p: bool,
    /// Thrust coefficient (N/rpm²).
    pub k_f: f64,
    /// Moment coefficient (N m/rpm²).
    pub k_m: f64,
    /// Smallest input (rpm²).
    pub u_min: f64,
    /// Largest input (rpm²).
    pub u_max: f64,
}

/// A vehicle file's content.
#[derive(Debug, Clone, PartialEq)]
pub struct VehicleSpec {
    pub name: String,
    /// kg.
    pub mass: f64,
    /// Principal moments I11, I22, I33 (kg m²).
    pub inertia: [f64; 3],
    /// m/s²; default [`G`].
    pub g: f64,
    pub rotors: Vec<RotorSpec>,
    /// s; None = the physical default ([`PHYSICAL_MOTOR_TIME_CONSTANT`]).
    pub motor_time_constant: Option<f64>,
    /// The drag coefficients: `Scaled` = the scaling rule, `Off` = none.
    pub drag: DragSpec,
    /// Comment lines written at the top of the file (where it came from).
    pub comments: Vec<String>,
}

/// The drag of a vehicle file.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum DragSpec {
    /// From [`RotorDrag::scaled`] on the rotors' k_F and the largest hub distance.
    Scaled,
    /// None: the thesis's drag-free model.
    Off,
    /// As given.
    Given(RotorDrag),
}

fn bad(key: impl Into<String>, reason: impl Into<String>) -> ModelError {
    ModelError::InvalidParameter {
        name: key.into(),
        reason: reason.into(),
    }
}

fn number(y: &Yaml, key: &str) -> Result<f64, ModelError> {
    match y {
        Yaml::Real(s) => s
            .parse::<f64>()
            .map_err(|_| bad(key, format!("'{s}' is not a number"))),
        Yaml::Integer(i) => Ok(*i as f64),
        other => Err(bad(key, format!("must be a number, got {}", show(other)))),
    }
}

fn vec3(y: &Yaml, key: &str) -> Result<[f64; 3], ModelError> {
    match y {
        Yaml::Array(items) if items.len() == 3 => Ok([
            number(&items[0], &format!("{key}[0]"))?,
            number(&items[1], &format!("{key}[1]"))?,
            number(&items[2], &format!("{key}[2]"))?,
        ]),
        other => Err(bad(
            key,
            format!("must be a list of three numbers, got {}", show(other)),
        )),
    }
}

fn show(y: &Yaml) -> String {
    match y {
        Yaml::Real(s) | Yaml::String(s) => format!("'{s}'"),
        Yaml::Integer(i) => i.to_string(),
        Yaml::Boolean(b) => b.to_string(),
        Yaml::Array(a) => format!("a list of {}", a.len()),
        Yaml::Hash(_) => "a map".into(),
        Yaml::Null => "nothing".into(),
        _ => "an unreadable value".into(),
    }
}

/// The keys of a map, refusing any not in `known` (a typo is named, not ignored).
fn map<'a>(y: &'a Yaml, key: &str, known: &[&str]) -> Result<Vec<(&'a str, &'a Yaml)>, ModelError> {
    let Yaml::Hash(h) = y else {
        return Err(bad(key, format!("must be a map, got {}", show(y))));
    };
    let mut out = Vec::new();
    for (k, v) in h {
        let Yaml::String(k) = k else {
            return Err(bad(key, format!("a key must be a name, got {}", show(k))));
        };
        if !known.contains(&k.as_str()) {
            let at = if key.is_empty() {
                k.clone()
            } else {
                format!("{key}.{k}")
            };
            return Err(bad(
                at,
                format!("unknown key (known: {})", known.join(", ")),
            ));
        }
        out.push((k.as_str(), v));
    }
    Ok(out)
}

fn get<'a>(m: &[(&str, &'a Yaml)], k: &str) -> Option<&'a Yaml> {
    m.iter().find(|(key, _)| *key == k).map(|(_, v)| *v)
}

const TOP_KEYS: &[&str] = &[
    "name",
    "mass",
    "inertia",
    "g",
    "rotors",
    "motor_time_constant",
    "time_constant_up",
    "time_constant_down",
    "drag",
    "k_f",
    "k_m",
    "u_min",
    "u_max",
];
const ROTOR_KEYS: &[&str] = &[
    "position",
    "axis",
    "direction",
    "k_f",
    "k_m",
    "u_min",
    "u_max",
];

impl VehicleSpec {
    /// Read a vehicle file (YAML), naming the key of any error.
    pub fn from_yaml(text: &str) -> Result<Self, ModelError> {
        let docs = YamlLoader::load_from_str(text)
            .map_err(|e| bad("vehicle file", format!("not YAML: {e}")))?;
        let Some(doc) = docs.first() else {
            return Err(bad("vehicle file", "is empty"));
        };
        let top = map(doc, "", TOP_KEYS)?;
        let required = |k: &str| {
            get(&top, k).ok_or_else(|| bad(k, "missing (docs/vehicle.md lists every key)"))
        };
        let name = match required("name")? {
            Yaml::String(s) if !s.trim().is_empty() => s.trim().to_string(),
            Yaml::Integer(i) => i.to_string(),
            other => return Err(bad("name", format!("must be a name, got {}", show(other)))),
        };
        let mass = number(required("mass")?, "mass")?;
        let inertia = match required("inertia")? {
            Yaml::Array(rows)
                if rows.len() == 3 && rows.iter().all(|r| matches!(r, Yaml::Array(_))) =>
            {
                // a full 3 × 3 matrix: only a diagonal one is taken
                let mut m = [[0.0; 3]; 3];
                for (i, row) in rows.iter().enumerate() {
                    m[i] = vec3(row, &format!("inertia[{i}]"))?;
                }
                for (i, row) in m.iter().enumerate() {
                    for (j, &v) in row.iter().enumerate() {
                        if i != j
                            && v.abs() > 1e-12 * (m[0][0].abs() + m[1][1].abs() + m[2][2].abs())
                        {
                            return Err(bad(
                                format!("inertia[{i}][{j}]"),
                                format!("products of inertia ({v}) are not modelled: the Euler-angle equations (3.21)-(3.22) take principal axes; give the principal moments"),
                            ));
                        }
                    }
                }
                [m[0][0], m[1][1], m[2][2]]
            }
            y => vec3(y, "inertia")?,
        };
        let g = match get(&top, "g") {
            Some(y) => number(y, "g")?,
            None => G,
        };
        let default_num = |k: &str| get(&top, k).map(|y| number(y, k)).transpose();
        let (d_kf, d_km, d_umin, d_umax) = (
            default_num("k_f")?,
            default_num("k_m")?,
            default_num("u_min")?,
            default_num("u_max")?,
        );
        let Yaml::Array(list) = required("rotors")? else {
            return Err(bad(
                "rotors",
                "must be a list, one entry a motor (motor 1 first)",
            ));
        };
        if !(2..=MAX_MOTORS).contains(&list.len()) {
            return Err(bad(
                "rotors",
                format!("a vehicle has 2 to {MAX_MOTORS} rotors, got {}", list.len()),
            ));
        }
        let mut rotors = Vec::with_capacity(list.len());
        for (j, r) in list.iter().enumerate() {
            let at = format!("rotors[{j}]");
            let m = map(r, &at, ROTOR_KEYS)?;
            let key = |k: &str| format!("{at}.{k}");
            let num_or = |k: &str, default: Option<f64>| -> Result<f64, ModelError> {
                match (get(&m, k), default) {
                    (Some(y), _) => number(y, &key(k)),
                    (None, Some(d)) => Ok(d),
                    (None, None) => Err(bad(key(k), "missing (or give it once at the top level)")),
                }
            };
            let position = match get(&m, "position") {
                Some(y) => vec3(y, &key("position"))?,
                None => return Err(bad(key("position"), "missing")),
            };
            let axis = match get(&m, "axis") {
                Some(y) => vec3(y, &key("axis"))?,
                None => [0.0, 0.0, 1.0],
            };
            let p = match get(&m, "direction") {
                Some(Yaml::String(s)) => match s.trim().to_ascii_uppercase().as_str() {
                    "P" | "CCW" => true,
                    "N" | "CW" => false,
                    other => {
                        return Err(bad(
                            key("direction"),
                            format!(
                                "'{other}' is neither P (as the thesis's motor 1, ccw) nor N (cw)"
                            ),
                        ))
                    }
                },
                Some(other) => {
                    return Err(bad(
                        key("direction"),
                        format!("must be P or N, got {}", show(other)),
                    ))
                }
                None => return Err(bad(key("direction"), "missing (P or N)")),
            };
            rotors.push(RotorSpec {
                position,
                axis,
                p,
                k_f: num_or("k_f", d_kf)?,
                k_m: num_or("k_m", d_km)?,
                u_min: num_or("u_min", Some(d_umin.unwrap_or(0.0)))?,
                u_max: num_or("u_max", d_umax)?,
            });
        }
        let tau = |k: &str| get(&top, k).map(|y| number(y, k)).transpose();
        let motor_time_constant = match (
            tau("motor_time_constant")?,
            tau("time_constant_up")?,
            tau("time_constant_down")?,
        ) {
            (Some(t), None, None) => Some(t),
            (None, None, None) => None,
            (None, Some(up), Some(down)) => Some(0.5 * (up + down)),
            (None, Some(t), None) | (None, None, Some(t)) => Some(t),
            (Some(_), _, _) => {
                return Err(bad(
                    "motor_time_constant",
                    "give motor_time_constant or time_constant_up/_down, not both",
                ))
            }
        };
        let drag = match get(&top, "drag") {
            None => DragSpec::Scaled,
            Some(Yaml::String(s)) if s.trim() == "none" || s.trim() == "off" => DragSpec::Off,
            Some(Yaml::Boolean(false)) => DragSpec::Off,
            Some(y) => {
                let m = map(y, "drag", &["k_d", "k_z", "c_d"])?;
                let need = |k: &str| {
                    get(&m, k)
                        .ok_or_else(|| bad(format!("drag.{k}"), "missing"))
                        .and_then(|y| number(y, &format!("drag.{k}")))
                };
                DragSpec::Given(RotorDrag {
                    k_d: need("k_d")?,
                    k_z: need("k_z")?,
                    c_d: match get(&m, "c_d") {
                        Some(y) => vec3(y, "drag.c_d")?,
                        None => [0.0; 3],
                    },
                })
            }
        };
        let spec = VehicleSpec {
            name,
            mass,
            inertia,
            g,
            rotors,
            motor_time_constant,
            drag,
            comments: Vec::new(),
        };
        spec.frame()?;
        Ok(spec)
    }

    /// The frame of this vehicle, validated: one k_F, k_M and pair of
    /// limits for every rotor (a rotor that differs is refused, naming it),
    /// the physical model (drag by [`DragSpec`], the motor lag).
    pub fn frame(&self) -> Result<Frame, ModelError> {
        let first = self
            .rotors
            .first()
            .ok_or_else(|| bad("rotors", "a vehicle needs rotors"))?;
        for (j, r) in self.rotors.iter().enumerate().skip(1) {
            for (k, v, v0) in [
                ("k_f", r.k_f, first.k_f),
                ("k_m", r.k_m, first.k_m),
                ("u_min", r.u_min, first.u_min),
                ("u_max", r.u_max, first.u_max),
            ] {
                if (v - v0).abs() > 1e-12 * v0.abs().max(v.abs()) {
                    return Err(bad(
                        format!("rotors[{j}].{k}"),
                        format!("{v} differs from rotor 1's {v0}: every rotor of a vehicle shares k_f, k_m and the limits (docs/vehicle.md)"),
                    ));
                }
            }
        }
        let rotors: Vec<Rotor> = self
            .rotors
            .iter()
            .map(|r| Rotor {
                position: r.position,
                axis: r.axis,
                p: r.p,
            })
            .collect();
        let arm = rotors
            .iter()
            .map(|r| r.position[0].hypot(r.position[1]))
            .fold(0.0, f64::max);
        let params = FrameParams {
            mass: self.mass,
            inertia: self.inertia,
            arm,
            k_f: first.k_f,
            k_m: first.k_m,
            g: self.g,
            u_min: first.u_min,
            u_max: first.u_max,
            motor_time_constant: self
                .motor_time_constant
                .unwrap_or(PHYSICAL_MOTOR_TIME_CONSTANT),
            drag: match self.drag {
                DragSpec::Off => None,
                DragSpec::Given(d) => Some(d),
                DragSpec::Scaled => Some(RotorDrag::scaled(first.k_f, arm)),
            },
            spin_pattern: None,
        };
        Frame::from_rotors(&self.name, params, &rotors)
    }

    /// The vehicle file text (what [`VehicleSpec::from_yaml`] reads back).
    pub fn to_yaml(&self) -> String {
        let mut s = String::new();
        for c in &self.comments {
            s.push_str(&format!("# {c}\n"));
        }
        let v3 = |v: &[f64; 3]| format!("[{}, {}, {}]", v[0], v[1], v[2]);
        s.push_str(&format!("name: {}\n", yaml_string(&self.name)));
        s.push_str(&format!("mass: {}                  # kg\n", self.mass));
        s.push_str(&format!(
            "inertia: {}   # kg m², principal\n",
            v3(&self.inertia)
        ));
        if self.g != G {
            s.push_str(&format!("g: {}\n", self.g));
        }
        s.push_str("rotors:                     # motor 1 first\n");
        for r in &self.rotors {
            s.push_str(&format!(
                "  - position: {}   # m, body frame (E1 forward, E3 up)\n",
                v3(&r.position)
            ));
            if r.axis != [0.0, 0.0, 1.0] {
                s.push_str(&format!("    axis: {}\n", v3(&r.axis)));
            }
            s.push_str(&format!("    direction: {}\n", if r.p { "P" } else { "N" }));
            s.push_str(&format!("    k_f: {:e}      # N/rpm²\n", r.k_f));
            s.push_str(&format!("    k_m: {:e}      # N m/rpm²\n", r.k_m));
            if r.u_min != 0.0 {
                s.push_str(&format!("    u_min: {:e}\n", r.u_min));
            }
            s.push_str(&format!("    u_max: {:e}    # rpm²\n", r.u_max));
        }
        if let Some(t) = self.motor_time_constant {
            s.push_str(&format!("motor_time_constant: {t}   # s\n"));
        }
        match self.drag {
            DragSpec::Scaled => {}
            DragSpec::Off => s.push_str("drag: none\n"),
            DragSpec::Given(d) => s.push_str(&format!(
                "drag: {{k_d: {:e}, k_z: {:e}, c_d: {}}}\n",
                d.k_d,
                d.k_z,
                v3(&d.c_d)
            )),
        }
        s
    }

    /// The description of a frame (a built-in one written out as a file to start from).
    pub fn of_frame(frame: &Frame) -> Self {
        let p = frame.params();
        VehicleSpec {
            name: frame.label(),
            mass: p.mass,
            inertia: p.inertia,
            g: p.g,
            rotors: frame
                .rotors()
                .iter()
                .map(|r| RotorSpec {
                    position: r.position.map(|v| if v.abs() < 1e-15 { 0.0 } else { v }),
                    axis: r.axis,
                    p: r.p,
                    k_f: p.k_f,
                    k_m: p.k_m,
                    u_min: p.u_min,
                    u_max: p.u_max,
                })
                .collect(),
            motor_time_constant: Some(p.motor_time_constant),
            drag: match p.drag {
                None => DragSpec::Off,
                Some(d) => DragSpec::Given(d),
            },
            comments: vec![format!(
                "vehicle file of '{}' (docs/vehicle.md)",
                frame.label()
            )],
        }
    }
}

fn yaml_string(s: &str) -> String {
    if s.chars()
        .all(|c| c.is_ascii_alphanumeric() || "_-.".contains(c))
        && !s.is_empty()
    {
        s.to_string()
    } else {
        format!("\"{}\"", s.replace('\\', "\\\\").replace('"', "\\\""))
    }
}

/// The built-in vehicles: the thesis's frames in the physical model
/// (`quad`, `hexa`, `octo`, and with a spin pattern such as `hexa-ppnnpn`),
/// with their printed matrices; None for another name.
pub fn builtin(name: &str) -> Option<Result<Frame, ModelError>> {
    let kind_part = name.trim().split('-').next().unwrap_or("");
    if kind_part.parse::<FrameKind>().is_err() {
        return None;
    }
    Some(
        parse_frame_name(name)
            .and_then(|(kind, pattern)| Frame::physical(kind).with_spin_pattern(pattern)),
    )
}

/// A vehicle by name or file: a built-in name ([`builtin`]), else a file —
/// a vehicle file (YAML) or, read as before, a JSON frame file of the
/// thesis's frames (`{"frame": "hexa", "mass": ..}`) — kept with its text.
pub fn load(spec: &str) -> Result<Frame, ModelError> {
    if let Some(f) = builtin(spec) {
        return f;
    }
    let text = std::fs::read_to_string(spec).map_err(|e| {
        bad(
            "vehicle",
            format!("{spec}: {e} (and not a built-in: quad, hexa, octo, hexa-ppnnpn)"),
        )
    })?;
    from_text(&text).map_err(|e| match e {
        ModelError::InvalidParameter { name, reason } => bad(format!("{spec}: {name}"), reason),
        other => other,
    })
}

/// A vehicle from a file's text: JSON (a frame file) or YAML (a vehicle file).
pub fn from_text(text: &str) -> Result<Frame, ModelError> {
    if text.trim_start().starts_with('{') {
        return Frame::from_json(text);
    }
    Ok(VehicleSpec::from_yaml(text)?
        .frame()?
        .with_source(text.to_string()))
}

#[cfg(test)]
mod tests {
    use super::*;

    const HEXA: &str = "name: my_hexa
mass: 2.0
inertia: [0.0297, 0.0293, 0.0483]
k_f: 1.79e-7
k_m: 4.38e-9
u_max: 1.0e8
rotors:
  - {position: [0.365, 0.0, 0.0], direction: P}
  - {position: [0.1825, 0.3161, 0.0], direction: N}
  - {position: [-0.1825, 0.3161, 0.0], direction: P}
  - {position: [-0.365, 0.0, 0.0], direction: N}
  - {position: [-0.1825, -0.3161, 0.0], direction: P}
  - {position: [0.1825, -0.3161, 0.0], direction: N}
";

    #[test]
    fn a_vehicle_file_reads_and_round_trips() {
        let v = VehicleSpec::from_yaml(HEXA).unwrap();
        assert_eq!(v.rotors.len(), 6);
        let f = v.frame().unwrap();
        assert_eq!(f.kind(), FrameKind::Custom(6));
        assert_eq!(f.label(), "my_hexa");
        assert!(f.params().drag.is_some());
        let again = VehicleSpec::from_yaml(&v.to_yaml()).unwrap();
        assert_eq!(again.frame().unwrap().s_rot(), f.s_rot());
    }

    #[test]
    fn errors_name_the_key() {
        for (text, key) in [
            (HEXA.replace("mass: 2.0", "mass: -2.0"), "mass"),
            (HEXA.replace("mass: 2.0", "mas: 2.0"), "mas"),
            (
                HEXA.replacen("direction: P}", "direction: X}", 1),
                "rotors[0].direction",
            ),
            (
                HEXA.replacen("position: [0.365, 0.0, 0.0]", "position: [0.365, 0.0]", 1),
                "rotors[0].position",
            ),
            (
                HEXA.replacen("direction: N}", "direction: N, k_f: 2e-7}", 1),
                "rotors[1].k_f",
            ),
            (
                HEXA.replacen("[-0.365, 0.0, 0.0]", "[0.365, 0.0, 0.0]", 1),
                "rotors[3].position",
            ),
            (HEXA.replace("u_max: 1.0e8\n", ""), "rotors[0].u_max"),
        ] {
            match VehicleSpec::from_yaml(&text) {
                Err(ModelError::InvalidParameter { name, .. }) => assert_eq!(name, key, "{text}"),
                other => panic!("{key}: {other:?}"),
            }
        }
    }

    #[test]
    fn builtins_keep_the_printed_matrices() {
        for (name, kind) in [
            ("quad", FrameKind::Quad),
            ("hexa", FrameKind::Hexa),
            ("octo", FrameKind::Octo),
        ] {
            let f = builtin(name).unwrap().unwrap();
            assert_eq!(f.kind(), kind);
            assert_eq!(f.s_rot(), Frame::physical(kind).s_rot());
        }
        assert_eq!(
            builtin("hexa-ppnnpn").unwrap().unwrap().label(),
            "hexa-ppnnpn"
        );
        assert!(builtin("x500.yaml").is_none());
    }
}
