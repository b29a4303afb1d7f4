//! A vehicle from a Gazebo SDF model with `gz::sim::systems::MulticopterMotorModel`
//! plugins, as PX4's Gazebo models describe their motors (docs/vehicle.md).
//!
//! - mass and inertia: the base link's plus the rotor links' (every link of
//!   the model), combined about their common centre of mass with the
//!   parallel-axis theorem; the principal moments are kept and products of
//!   inertia above 1 % of the largest moment refused;
//! - rotor position: the rotor link's pose (model frame, x forward, y left,
//!   z up: the thesis's body frame) from the combined centre of mass; thrust
//!   axis: the rotor joint's axis, rotated by the rotor link's pose;
//! - `turningDirection` ccw → P, cw → N; `motorNumber` n → motor n + 1;
//! - `motorConstant` (N/(rad/s)²) → k_f = motorConstant · (π/30)² N/rpm²;
//!   `momentConstant` (m) → k_m = momentConstant · k_f;
//!   `maxRotVelocity` (rad/s) → u_max = (maxRotVelocity · 30/π)² rpm²;
//! - `timeConstantUp`/`Down` → the mean of the two (the model has one lag);
//! - `rotorDragCoefficient` (N per m/s per rad/s, the plugin's in-plane
//!   drag −ω · c · v⊥) → k_d (the same quantity, kg/rad); k_z in today's
//!   ratio to k_d (RotorPy's Hummingbird, 2.32/1.19); body drag by the
//!   scaling rule (the plugin has none);
//! - `<include merge='true'>` of `model://NAME` resolves through
//!   `GZ_SIM_RESOURCE_PATH` and the folder tree the file stands in.

use std::path::{Path, PathBuf};

use multirotor_model::aero::{HUMMINGBIRD_K_D, HUMMINGBIRD_K_Z, RPM_TO_RAD_S};
use multirotor_model::vehicle::{DragSpec, RotorSpec, VehicleSpec};
use multirotor_model::{ModelError, RotorDrag};
use nalgebra::{Matrix3, Rotation3, Vector3};

fn bad(key: impl Into<String>, reason: impl Into<String>) -> ModelError {
    ModelError::InvalidParameter {
        name: key.into(),
        reason: reason.into(),
    }
}

/// A pose `x y z roll pitch yaw`.
#[derive(Debug, Clone, Copy)]
struct Pose {
    p: Vector3<f64>,
    r: Rotation3<f64>,
}

impl Pose {
    fn identity() -> Self {
        Pose {
            p: Vector3::zeros(),
            r: Rotation3::identity(),
        }
    }
    fn parse(text: Option<&str>, key: &str) -> Result<Self, ModelError> {
        let Some(text) = text else {
            return Ok(Self::identity());
        };
        let v: Vec<f64> = text
            .split_whitespace()
            .map(|t| t.parse::<f64>())
            .collect::<Result<_, _>>()
            .map_err(|_| bad(key, format!("'{text}' is not six numbers")))?;
        if v.len() != 6 || v.iter().any(|x| !x.is_finite()) {
            return Err(bad(key, format!("'{text}' is not six finite numbers")));
        }
        Ok(Pose {
            p: Vector3::new(v[0], v[1], v[2]),
            r: Rotation3::from_euler_angles(v[3], v[4], v[5]),
        })
    }
    fn then(&self, inner: &Pose) -> Pose {
        Pose {
            p: self.p + self.r * inner.p,
            r: self.r * inner.r,
        }
    }
}

#[derive(Debug, Clone)]
struct Link {
    name: String,
    pose: Pose,
    mass: f64,
    /// Inertia about the link's centre of mass, in the model frame.
    inertia: Matrix3<f64>,
    com: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct Joint {
    child: String,
    axis: Vector3<f64>,
}

#[derive(Debug, Clone)]
struct Motor {
    link: String,
    joint: String,
    ccw: bool,
    number: u32,
    motor_constant: f64,
    moment_constant: f64,
    max_rot_velocity: f64,
    tau: Option<f64>,
    drag: Option<f64>,
}

#[derive(Default)]
struct Model {
    links: Vec<Link>,
    joints: Vec<(String, Joint)>,
    motors: Vec<Motor>,
    name: String,
}

fn child_text<'a>(n: roxmltree::Node<'a, 'a>, tag: &str) -> Option<&'a str> {
    n.children()
        .find(|c| c.has_tag_name(tag))
        .and_then(|c| c.text())
        .map(str::trim)
}

fn num(n: roxmltree::Node, tag: &str, key: &str) -> Result<Option<f64>, ModelError> {
    match child_text(n, tag) {
        None => Ok(None),
        Some(t) => t
            .parse::<f64>()
            .ok()
            .filter(|v| v.is_finite())
            .map(Some)
            .ok_or_else(|| {
                bad(
                    format!("{key}.{tag}"),
                    format!("'{t}' is not a finite number"),
                )
            }),
    }
}

/// Resolve `model://NAME` from the including file's folder tree, then
/// `GZ_SIM_RESOURCE_PATH`.
fn resolve(uri: &str, from: &Path) -> Result<PathBuf, ModelError> {
    let name = uri
        .strip_prefix("model://")
        .unwrap_or(uri)
        .trim_end_matches('/');
    let mut roots: Vec<PathBuf> = from.ancestors().skip(1).map(Path::to_path_buf).collect();
    if let Ok(p) = std::env::var("GZ_SIM_RESOURCE_PATH") {
        roots.extend(std::env::split_paths(&p));
    }
    for root in &roots {
        for candidate in [root.join(name).join("model.sdf"), root.join(name)] {
            if candidate.is_file() {
                return Ok(candidate);
            }
        }
    }
    Err(bad(
        "include",
        format!(
            "{uri}: no {name}/model.sdf beside {} or in GZ_SIM_RESOURCE_PATH",
            from.display()
        ),
    ))
}

fn read_model(path: &Path, offset: &Pose, out: &mut Model, depth: usize) -> Result<(), ModelError> {
    if depth > 8 {
        return Err(bad("include", "includes nest more than 8 deep"));
    }
    let text = std::fs::read_to_string(path)
        .map_err(|e| bad("sdf", format!("{}: {e}", path.display())))?;
    let doc = roxmltree::Document::parse(&text)
        .map_err(|e| bad("sdf", format!("{}: not XML: {e}", path.display())))?;
    let model = doc
        .descendants()
        .find(|n| n.has_tag_name("model"))
        .ok_or_else(|| bad("sdf", format!("{}: no <model>", path.display())))?;
    if out.name.is_empty() {
        out.name = model.attribute("name").unwrap_or("vehicle").to_string();
    }
    for n in model.children().filter(|n| n.is_element()) {
        match n.tag_name().name() {
            "include" => {
                let uri = child_text(n, "uri").ok_or_else(|| bad("include", "no <uri>"))?;
                let pose = offset.then(&Pose::parse(child_text(n, "pose"), "include.pose")?);
                read_model(&resolve(uri, path)?, &pose, out, depth + 1)?;
            }
            "link" => {
                let name = n.attribute("name").unwrap_or("").to_string();
                let key = format!("link '{name}'");
                let pose =
                    offset.then(&Pose::parse(child_text(n, "pose"), &format!("{key}.pose"))?);
                let (mut mass, mut inertia, mut com) = (0.0, Matrix3::zeros(), pose.p);
                if let Some(i) = n.children().find(|c| c.has_tag_name("inertial")) {
                    mass = num(i, "mass", &key)?.unwrap_or(0.0);
                    let ip = pose.then(&Pose::parse(
                        child_text(i, "pose"),
                        &format!("{key}.inertial.pose"),
                    )?);
                    com = ip.p;
                    if let Some(t) = i.children().find(|c| c.has_tag_name("inertia")) {
                        let g = |tag: &str| {
                            num(t, tag, &format!("{key}.inertia")).map(|v| v.unwrap_or(0.0))
                        };
                        let local = Matrix3::new(
                            g("ixx")?,
                            g("ixy")?,
                            g("ixz")?,
                            g("ixy")?,
                            g("iyy")?,
                            g("iyz")?,
                            g("ixz")?,
                            g("iyz")?,
                            g("izz")?,
                        );
                        let r = ip.r.matrix();
                        inertia = r * local * r.transpose();
                    }
                }
                if !(mass.is_finite() && mass >= 0.0) {
                    return Err(bad(
                        format!("{key}.mass"),
                        format!("must be ≥ 0, got {mass}"),
                    ));
                }
                out.links.push(Link {
                    name,
                    pose,
                    mass,
                    inertia,
                    com,
                });
            }
            "joint" => {
                let name = n.attribute("name").unwrap_or("").to_string();
                let child = child_text(n, "child").unwrap_or("").to_string();
                let axis = n
                    .children()
                    .find(|c| c.has_tag_name("axis"))
                    .and_then(|a| child_text(a, "xyz"))
                    .map(|t| {
                        let v: Vec<f64> = t
                            .split_whitespace()
                            .filter_map(|x| x.parse().ok())
                            .collect();
                        if v.len() == 3 {
                            Ok(Vector3::new(v[0], v[1], v[2]))
                        } else {
                            Err(bad(
                                format!("joint '{name}'.axis.xyz"),
                                format!("'{t}' is not three numbers"),
                            ))
                        }
                    })
                    .transpose()?
                    .unwrap_or_else(|| Vector3::new(0.0, 0.0, 1.0));
                out.joints.push((name, Joint { child, axis }));
            }
            "plugin" => {
                let fname = n.attribute("filename").unwrap_or("");
                let pname = n.attribute("name").unwrap_or("");
                if !(pname.contains("MulticopterMotorModel")
                    || fname.contains("multicopter-motor-model")
                    || fname.contains("multicopter_motor_model"))
                {
                    continue;
                }
                let key = format!("MulticopterMotorModel {}", out.motors.len());
                let need = |tag: &str| {
                    num(n, tag, &key)?.ok_or_else(|| bad(format!("{key}.{tag}"), "missing"))
                };
                let ccw = match child_text(n, "turningDirection") {
                    Some("ccw") => true,
                    Some("cw") => false,
                    other => {
                        return Err(bad(
                            format!("{key}.turningDirection"),
                            format!("must be ccw or cw, got {other:?}"),
                        ))
                    }
                };
                let up = num(n, "timeConstantUp", &key)?;
                let down = num(n, "timeConstantDown", &key)?;
                let number = need("motorNumber")?;
                if number < 0.0 || number.fract() != 0.0 {
                    return Err(bad(
                        format!("{key}.motorNumber"),
                        format!("must be a whole number ≥ 0, got {number}"),
                    ));
                }
                out.motors.push(Motor {
                    link: child_text(n, "linkName").unwrap_or("").to_string(),
                    joint: child_text(n, "jointName").unwrap_or("").to_string(),
                    ccw,
                    number: number as u32,
                    motor_constant: need("motorConstant")?,
                    moment_constant: need("momentConstant")?,
                    max_rot_velocity: need("maxRotVelocity")?,
                    tau: match (up, down) {
                        (Some(u), Some(d)) => Some(0.5 * (u + d)),
                        (Some(t), None) | (None, Some(t)) => Some(t),
                        (None, None) => None,
                    },
                    drag: num(n, "rotorDragCoefficient", &key)?,
                });
            }
            _ => {}
        }
    }
    Ok(())
}

/// Read an SDF model file into a vehicle description.
pub fn import(path: &Path) -> Result<VehicleSpec, ModelError> {
    let mut m = Model::default();
    read_model(path, &Pose::identity(), &mut m, 0)?;
    if m.motors.is_empty() {
        return Err(bad(
            "sdf",
            format!("{}: no MulticopterMotorModel plugin", path.display()),
        ));
    }
    let mass: f64 = m.links.iter().map(|l| l.mass).sum();
    if mass <= 0.0 {
        return Err(bad("sdf", "the links have no mass"));
    }
    let com = m.links.iter().map(|l| l.com * l.mass).sum::<Vector3<f64>>() / mass;
    let mut inertia = Matrix3::zeros();
    for l in &m.links {
        let d = l.com - com;
        inertia += l.inertia + l.mass * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
    }
    let largest = inertia.diagonal().amax();
    for (i, j) in [(0, 1), (0, 2), (1, 2)] {
        if inertia[(i, j)].abs() > 0.01 * largest {
            return Err(bad(
                "inertia",
                format!("the model's product of inertia I{}{} = {:.3e} kg m² is above 1 % of its largest moment: principal axes are not the body axes", i + 1, j + 1, inertia[(i, j)]),
            ));
        }
    }
    m.motors.sort_by_key(|mo| mo.number);
    for (k, mo) in m.motors.iter().enumerate() {
        if mo.number as usize != k {
            return Err(bad(
                "motorNumber",
                format!(
                    "motor numbers must be 0..{} without gaps or repeats, got {:?}",
                    m.motors.len() - 1,
                    m.motors.iter().map(|x| x.number).collect::<Vec<_>>()
                ),
            ));
        }
    }
    let mut rotors = Vec::new();
    let mut taus = Vec::new();
    let mut drags = Vec::new();
    for mo in &m.motors {
        let link = m.links.iter().find(|l| l.name == mo.link).ok_or_else(|| {
            bad(
                format!("motor {}.linkName", mo.number),
                format!("no link '{}'", mo.link),
            )
        })?;
        let axis = match m.joints.iter().find(|(n, _)| *n == mo.joint) {
            Some((_, j)) if j.child == mo.link || j.child.is_empty() => link.pose.r * j.axis,
            Some((_, j)) => {
                return Err(bad(
                    format!("motor {}.jointName", mo.number),
                    format!(
                        "joint '{}' moves '{}', not the rotor link '{}'",
                        mo.joint, j.child, mo.link
                    ),
                ))
            }
            None => link.pose.r * Vector3::new(0.0, 0.0, 1.0),
        };
        let k_f = mo.motor_constant * RPM_TO_RAD_S * RPM_TO_RAD_S;
        let rel = link.pose.p - com;
        let rpm_max = mo.max_rot_velocity / RPM_TO_RAD_S;
        rotors.push(RotorSpec {
            position: [rel.x, rel.y, rel.z].map(|v| (v * 1e12).round() / 1e12),
            axis: [axis.x, axis.y, axis.z].map(|v| (v * 1e12).round() / 1e12),
            p: mo.ccw,
            k_f,
            k_m: mo.moment_constant * k_f,
            u_min: 0.0,
            u_max: rpm_max * rpm_max,
        });
        taus.extend(mo.tau);
        drags.extend(mo.drag);
    }
    let drag = if drags.is_empty() {
        DragSpec::Scaled
    } else {
        let k_d = drags.iter().sum::<f64>() / drags.len() as f64;
        let arm = rotors
            .iter()
            .map(|r| r.position[0].hypot(r.position[1]))
            .fold(0.0, f64::max);
        let scaled = RotorDrag::scaled(rotors[0].k_f, arm);
        DragSpec::Given(RotorDrag {
            k_d,
            k_z: k_d * HUMMINGBIRD_K_Z / HUMMINGBIRD_K_D,
            c_d: scaled.c_d,
        })
    };
    let spec = VehicleSpec {
        name: m.name,
        mass,
        inertia: [inertia[(0, 0)], inertia[(1, 1)], inertia[(2, 2)]],
        g: multirotor_model::frame::G,
        rotors,
        motor_time_constant: (!taus.is_empty())
            .then(|| taus.iter().sum::<f64>() / taus.len() as f64),
        drag,
        comments: vec![
            format!(
                "imported from the Gazebo model {} by plant_node vehicle import (docs/vehicle.md)",
                path.display()
            ),
            format!(
                "mass: {} links; centre of mass at {:?} m in the model frame",
                m.links.len(),
                [com.x, com.y, com.z]
            ),
        ],
    };
    spec.frame()?;
    Ok(spec)
}
