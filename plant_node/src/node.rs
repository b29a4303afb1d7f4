//! The DDS loop of `plant_node`: the publishers and subscriptions around
//! [`Sim`], paced by the wall clock (realtime) or by the commands (lockstep).

use std::process::ExitCode;

use futures::FutureExt;
use multirotor_msgs::{builtin_interfaces::Time, geometry_msgs, msg, sensor_msgs::Imu};
use multirotor_ros::{
    convert, runtime::secs, topics, BoxError, NodeBuilder, Publisher, RosArgs, RosNode, Shutdown,
    StatusLog,
};

use crate::params::{Mode, PlantParams};
use crate::sensing::Sensing;
use crate::sim::{Sim, WallClock};

struct Outputs {
    state: Publisher<msg::MultirotorState>,
    clock: Publisher<multirotor_msgs::rosgraph_msgs::Clock>,
    tf: Publisher<multirotor_msgs::tf2_msgs::TFMessage>,
    pose: Publisher<geometry_msgs::PoseStamped>,
    markers: Publisher<multirotor_msgs::visualization_msgs::MarkerArray>,
    /// Latched, published once: the URDF and the fixed rotor frames.
    _robot_description: Publisher<multirotor_msgs::std_msgs::String>,
    _tf_static: Publisher<multirotor_msgs::tf2_msgs::TFMessage>,
    next_viz: f64,
    viz_period: f64,
    next_clock: f64,
    clock_period: f64,
    /// The namespace's prefix of the vehicle's tf frame ids (`uav1/`).
    frame_prefix: String,
    /// The body frame's id with that prefix (`uav1/base_link`), for `imu`
    /// and `esc_telemetry`.
    body_frame: String,
    errors: StatusLog,
    /// With `esc_telemetry`: each motor's measured speed.
    esc: Option<Publisher<multirotor_msgs::msg::MotorSpeeds>>,
    /// With `sensor_noise`: the sensors, `imu` and `state_truth`.
    sensing: Option<(
        Sensing,
        Publisher<Imu>,
        Publisher<multirotor_msgs::msg::MultirotorState>,
    )>,
}

impl Outputs {
    fn new(node: &mut RosNode, p: &PlantParams) -> Result<Outputs, BoxError> {
        let frame_prefix = convert::frame_prefix(node.namespace());
        // the vehicle as RViz and Foxglove draw it, latched (robot_state_publisher's way)
        let vehicle_file = match p.frame.source() {
            Some(text) => text.to_string(),
            None => multirotor_model::VehicleSpec::of_frame(&p.frame).to_yaml(),
        };
        let robot_description = node.advertise(topics::ROBOT_DESCRIPTION)?;
        robot_description.publish(multirotor_msgs::std_msgs::String {
            data: convert::robot_description(&p.frame, &frame_prefix, &vehicle_file),
        })?;
        let tf_static = node.advertise(topics::TF_STATIC)?;
        tf_static.publish(convert::rotor_static_tf(&p.frame, &frame_prefix))?;
        Ok(Outputs {
            _robot_description: robot_description,
            _tf_static: tf_static,
            state: node.advertise(topics::STATE)?,
            clock: node.advertise(topics::CLOCK)?,
            tf: node.advertise(topics::TF)?,
            pose: node.advertise(topics::POSE)?,
            markers: node.advertise(topics::MARKERS)?,
            next_viz: 0.0,
            viz_period: p.viz_period,
            next_clock: 0.0,
            clock_period: p.clock_period,
            body_frame: format!("{frame_prefix}{}", convert::BODY_FRAME),
            frame_prefix,
            errors: StatusLog::new(),
            esc: match p.esc_telemetry {
                true => Some(node.advertise(topics::ESC_TELEMETRY)?),
                false => None,
            },
            sensing: match p.sensor_noise {
                Some(seed) => Some((
                    Sensing::new(p.control_period, seed, Sim::delay_periods(p))?,
                    node.advertise(topics::IMU)?,
                    node.advertise(topics::STATE_TRUTH)?,
                )),
                None => None,
            },
        })
    }

    /// Publish `state`, and `clock` and the visualization when due (or
    /// `force_viz`). Returns the stamp of the published state.
    ///
    /// Tried and reverted (docs/transport.md, "CPU placement and /clock"):
    /// `/clock` and the visualization before `state` shortened the loop
    /// benchmark's tail, but in real time the quad type II test's residual
    /// tilt went over its limit in 2 of 7 runs (the `state` later in the tick,
    /// the command later; not proven), and `state_truth` before `state` made
    /// the detection soak's recorder lose samples in 2 of 2.
    fn publish(&mut self, sim: &Sim, force_viz: bool) -> Time {
        let t = sim.time();
        let errors = &mut self.errors;
        let stamp = match &mut self.sensing {
            Some((sensing, imu, truth)) => {
                // the estimate on `state` is the delayed one; the truth never is
                let (measured, sample) = sensing.measure(sim, &self.body_frame);
                let stamp = measured.header.stamp.clone();
                imu.publish_or_report(sample, errors);
                self.state.publish_or_report(measured, errors);
                truth.publish_or_report(sim.true_state_msg(), errors);
                stamp
            }
            None => {
                let m = sim.state_msg();
                let stamp = m.header.stamp.clone();
                self.state.publish_or_report(m, errors);
                stamp
            }
        };
        // /clock every clock_period of simulated time (the first at t = 0)
        if force_viz || t >= self.next_clock - 1e-12 {
            self.next_clock = t + self.clock_period;
            self.clock
                .publish_or_report(convert::clock_msg(t), &mut self.errors);
        }
        if force_viz || t >= self.next_viz - 1e-12 {
            self.next_viz = t + self.viz_period;
            let (plant, st) = (sim.plant(), sim.plant().state());
            let mut tf = convert::tf_msg(t, &st);
            convert::prefix_tf_frames(&mut tf, &self.frame_prefix);
            self.tf.publish_or_report(tf, &mut self.errors);
            self.pose
                .publish_or_report(convert::pose_msg(t, &st), &mut self.errors);
            let mut markers =
                convert::markers_msg(t, sim.frame(), &plant.motor_rpm(), sim.faults());
            convert::prefix_marker_frames(&mut markers, &self.frame_prefix);
            self.markers.publish_or_report(markers, &mut self.errors);
        }
        if let Some(esc) = &self.esc {
            // an ESC measures the speed its rotor turns at (the electrical
            // period): the true speed, whatever was commanded
            let m = multirotor_msgs::msg::MotorSpeeds {
                header: convert::header(t, &self.body_frame),
                rpm: sim.plant().motor_rpm(),
            };
            esc.publish_or_report(m, &mut self.errors);
        }
        stamp
    }
}

/// The node until SIGINT/SIGTERM, on the caller's tokio runtime (several
/// nodes can share one process, as in `loop_bench`).
pub async fn run(ros: RosArgs) -> Result<(), BoxError> {
    let mut shutdown = Shutdown::new()?;
    let (mut node, mut params) = NodeBuilder::new("plant_node")
        .args(ros)
        .build::<PlantParams>()?;
    let p = params.get();
    let mut sim = Sim::new(&p)?;
    let mut out = Outputs::new(&mut node, &p)?;
    let mut commands = node.subscribe(topics::MOTOR_COMMAND)?;
    let mut faults = node.subscribe(topics::FAULT_SET)?;
    let mut disturbances = node.subscribe(topics::DISTURBANCE)?;
    let mut winds = node.subscribe(topics::WIND)?;
    let mut allocations = node.subscribe(topics::ALLOCATION)?;
    log::info!(
        "{} plant, {:?} mode, RK4 step {} s × {} per control period of {} s, starting at r = {:?} m, \
         attitude {:?} rad, motors at the hover allocation ({:.1} rpm)",
        p.frame.name(),
        p.mode,
        sim.rk4_step(),
        sim.substeps(),
        p.control_period,
        p.initial.r,
        p.initial.x,
        sim.plant().motor_rpm().first().copied().unwrap_or(0.0),
    );

    let mut last_stamp = out.publish(&sim, true);
    let mut lockstep_timeout = secs(p.lockstep_timeout);
    let mut deadline = tokio::time::Instant::now() + lockstep_timeout;
    let mut tick = tokio::time::interval(secs(p.control_period));
    tick.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    // None while the plant waits for its first command (wait_for_command)
    let mut wall = (!sim.waiting_for_command()).then(WallClock::new);
    let realtime = p.mode == Mode::Realtime;
    if sim.waiting_for_command() {
        log::info!(
            "holding the initial state (simulated time 0, state.waiting_for_command) until the first \
             motor_command; a fault_set meanwhile is applied (wait_for_command:=false flies the \
             feed-forward from the start)"
        );
    }

    loop {
        tokio::select! {
            signal = shutdown.recv() => {
                log::info!("{signal:?}: stopping at t = {:.4} s", sim.time());
                break;
            }
            _ = tick.tick(), if realtime => {
                // commands already here count before the watchdog looks
                // (the plant may have been kept off the CPU for a while)
                while let Some(Some(m)) = commands.recv().now_or_never() {
                    if sim.set_command(&m) && wall.is_none() {
                        // the first command: simulated time follows the wall clock from here
                        wall = Some(WallClock::new());
                    }
                }
                let Some(wall) = wall.as_mut() else {
                    // waiting for the first command: the held state, every control period
                    last_stamp = out.publish(&sim, false);
                    continue;
                };
                // one state per control period, also for the periods a
                // late tick catches up
                let n = wall.catch_up(&mut sim, |sim| last_stamp = out.publish(sim, false));
                // halted: the last good state goes on being published, so
                // that everyone sees where it stopped
                if n == 0 && sim.halted().is_some() {
                    last_stamp = out.publish(&sim, false);
                }
            }
            _ = tokio::time::sleep_until(deadline), if !realtime => {
                // nobody answered: publish the same state again
                log::debug!("no motor_command for {lockstep_timeout:?}; publishing the state again");
                last_stamp = out.publish(&sim, false);
                deadline = tokio::time::Instant::now() + lockstep_timeout;
            }
            Some(m) = commands.recv() => {
                if realtime {
                    if sim.set_command(&m) && wall.is_none() {
                        wall = Some(WallClock::new());
                    }
                } else if m.header.stamp == last_stamp {
                    if sim.set_command(&m) && sim.advance() {
                        last_stamp = out.publish(&sim, false);
                    }
                    deadline = tokio::time::Instant::now() + lockstep_timeout;
                } else {
                    log::debug!(
                        "lockstep: ignoring a motor_command stamped {:.4} s, the state is at {:.4} s",
                        m.header.stamp.as_secs_f64(),
                        last_stamp.as_secs_f64()
                    );
                }
            }
            Some(f) = faults.recv() => {
                if sim.set_faults(&f) {
                    // show the stopped motors at once (same stamp)
                    last_stamp = out.publish(&sim, true);
                }
            }
            Some(w) = disturbances.recv() => {
                sim.set_wrench(&w);
            }
            Some(w) = winds.recv() => {
                sim.set_wind(&w);
            }
            Some(a) = allocations.recv() => {
                sim.set_allocation(&a);
            }
            Some(np) = params.changed() => {
                sim.set_disturbance_duration(np.disturbance_duration);
                out.viz_period = np.viz_period;
                out.clock_period = np.clock_period;
                lockstep_timeout = secs(np.lockstep_timeout);
                sim.set_command_timeout(np.command_timeout);
            }
        }
    }
    node.shutdown().await;
    Ok(())
}

/// Run the node until SIGINT/SIGTERM.
pub fn main(ros: RosArgs) -> ExitCode {
    multirotor_ros::runtime::run_node("plant_node", run(ros))
}
