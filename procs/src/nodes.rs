//! The ROS arguments the launcher and the loop benchmark give the three
//! nodes, built in one place so that both fly the same configuration.

use multirotor_model::FrameKind;

/// The three node binaries, in the order they are started.
pub const NODES: [&str; 3] = ["plant_node", "allocator_node", "stabilizer_node"];

/// Wall seconds without a command before a lockstep plant publishes its
/// state again (its `lockstep_timeout`): short, so that a command lost
/// while a node starts or redesigns stalls the loop for 50 ms at most.
pub const LOCKSTEP_TIMEOUT: f64 = 0.05;

/// How the three nodes are configured.
#[derive(Debug, Clone, PartialEq)]
pub struct NodeConfig {
    pub frame: FrameKind,
    /// A vehicle file (docs/vehicle.md) every node is given as `vehicle`
    /// instead of `frame`; its own motor lag stands.
    pub vehicle: Option<String>,
    /// Lockstep (one control period per command), else realtime.
    pub lockstep: bool,
    /// The stabilizer feeds back (false: the feed-forward alone, chapter 5).
    pub active: bool,
    /// The topic the stabilizer reads states from instead of `state`
    /// (the launcher relays them to hold the fault at a fixed step).
    pub stabilizer_state: Option<String>,
    /// The physical model (rotor and body drag, motor lag; docs/physics.md)
    /// on every node; false: the thesis's (no drag, instantaneous motors).
    pub drag: bool,
    /// The stabilizer holds the position too (docs/position.md); false:
    /// attitude and altitude only (`position_hold:=false`).
    pub position_hold: bool,
    /// The controller side is not told the fault set: the plant publishes
    /// measured outputs (`sensor_noise`), [`DETECTOR`] runs, and the
    /// allocator and stabilizer read `detected_fault_set` as their `fault_set`.
    pub detect: bool,
}

/// The detector, started beside [`NODES`] when [`NodeConfig::detect`].
pub const DETECTOR: &str = "detector_node";

impl NodeConfig {
    /// Lockstep, stabilizer active, states straight from the plant.
    pub fn lockstep(frame: FrameKind) -> NodeConfig {
        NodeConfig {
            frame,
            vehicle: None,
            lockstep: true,
            active: true,
            stabilizer_state: None,
            drag: true,
            position_hold: true,
            detect: false,
        }
    }

    /// `--ros-args ...` of `node` (one of [`NODES`]).
    pub fn ros_args(&self, node: &str) -> Vec<String> {
        let frame = match &self.vehicle {
            Some(path) => format!("vehicle:={path}"),
            None => format!("frame:={}", self.frame.name()),
        };
        let mut v: Vec<String> = vec!["--ros-args".into()];
        let mut param = |p: String| {
            v.push("-p".into());
            v.push(p);
        };
        let drag = format!("drag:={}", self.drag);
        let tau = if self.drag {
            multirotor_model::frame::PHYSICAL_MOTOR_TIME_CONSTANT
        } else {
            0.0
        };
        let detected = self.detect.then(|| {
            [
                "-r".to_string(),
                "fault_set:=detected_fault_set".to_string(),
            ]
        });
        match node {
            "plant_node" => {
                param(frame);
                let mode = if self.lockstep {
                    "lockstep"
                } else {
                    "realtime"
                };
                param(format!("mode:={mode}"));
                param(format!("lockstep_timeout:={LOCKSTEP_TIMEOUT}"));
                param(drag.clone());
                if self.vehicle.is_none() || !self.drag {
                    param(format!("motor_time_constant:={tau:?}"));
                }
                if self.detect {
                    param("sensor_noise:=true".into());
                }
            }
            "allocator_node" => {
                param(frame);
                param(drag);
                v.extend(detected.into_iter().flatten());
            }
            DETECTOR => {
                param(frame);
                param(drag);
                if self.vehicle.is_none() || !self.drag {
                    param(format!("motor_time_constant:={tau:?}"));
                }
            }
            "stabilizer_node" => {
                param(format!("active:={}", self.active));
                if self.vehicle.is_some() {
                    param(frame);
                }
                param(drag);
                if !self.position_hold {
                    param("position_hold:=false".into());
                }
                if let Some(topic) = &self.stabilizer_state {
                    v.push("-r".into());
                    v.push(format!("state:={topic}"));
                }
                v.extend(detected.into_iter().flatten());
            }
            _ => {}
        }
        v
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use multirotor_ros::RosArgs;

    fn parsed(c: &NodeConfig, node: &str) -> RosArgs {
        let argv = std::iter::once(node.to_string()).chain(c.ros_args(node));
        RosArgs::split(argv).unwrap().1
    }

    #[test]
    fn node_arguments() {
        let c = NodeConfig::lockstep(FrameKind::Quad);
        let p = c.ros_args("plant_node");
        assert!(p.contains(&"mode:=lockstep".to_string()));
        assert!(p.contains(&"frame:=quad".to_string()));
        assert!(p.contains(&"lockstep_timeout:=0.05".to_string()));
        assert!(p.contains(&"drag:=true".to_string()));
        assert!(p.contains(&"motor_time_constant:=0.03".to_string()));
        assert_eq!(parsed(&c, "plant_node").params.len(), 5);
        assert_eq!(parsed(&c, "allocator_node").params.len(), 2);
        assert_eq!(
            c.ros_args("stabilizer_node"),
            ["--ros-args", "-p", "active:=true", "-p", "drag:=true"]
        );
        // the thesis's model: no drag, instantaneous motors, on every node
        let thesis = NodeConfig {
            drag: false,
            ..c.clone()
        };
        let p = thesis.ros_args("plant_node");
        assert!(p.contains(&"drag:=false".to_string()));
        assert!(p.contains(&"motor_time_constant:=0.0".to_string()));
        for n in ["allocator_node", "stabilizer_node"] {
            assert!(thesis.ros_args(n).contains(&"drag:=false".to_string()));
        }
        let realtime = NodeConfig {
            lockstep: false,
            active: false,
            stabilizer_state: Some("state_gated".into()),
            ..c.clone()
        };
        assert!(realtime
            .ros_args("plant_node")
            .contains(&"mode:=realtime".to_string()));
        // a vehicle file: every node gets it instead of frame, its own lag stands
        let vehicle = NodeConfig {
            vehicle: Some("/v/y6.yaml".into()),
            ..c.clone()
        };
        for n in ["plant_node", "allocator_node", "stabilizer_node", DETECTOR] {
            let a = vehicle.ros_args(n);
            assert!(a.contains(&"vehicle:=/v/y6.yaml".to_string()), "{n}: {a:?}");
            assert!(
                !a.iter()
                    .any(|p| p.starts_with("frame:=") || p.starts_with("motor_time_constant")),
                "{n}: {a:?}"
            );
        }
        // detection: measured outputs, the controller side on detected_fault_set
        let detect = NodeConfig {
            detect: true,
            ..c.clone()
        };
        assert!(detect
            .ros_args("plant_node")
            .contains(&"sensor_noise:=true".to_string()));
        for n in ["allocator_node", "stabilizer_node"] {
            let r = parsed(&detect, n);
            let remaps: Vec<(&str, &str)> = r
                .remaps
                .iter()
                .map(|m| (m.from.as_str(), m.to.as_str()))
                .collect();
            assert!(
                remaps.contains(&("fault_set", "detected_fault_set")),
                "{n}: {remaps:?}"
            );
            assert!(!c.ros_args(n).contains(&"-r".to_string()), "{n}");
        }
        assert_eq!(parsed(&detect, DETECTOR).params.len(), 3);
        let s = parsed(&realtime, "stabilizer_node");
        assert_eq!(s.params.len(), 2);
        assert_eq!(
            realtime.ros_args("stabilizer_node")[5..],
            ["-r", "state:=state_gated"]
        );
        let attitude_only = NodeConfig {
            position_hold: false,
            ..NodeConfig::lockstep(FrameKind::Quad)
        };
        assert!(attitude_only
            .ros_args("stabilizer_node")
            .contains(&"position_hold:=false".to_string()));
    }
}
