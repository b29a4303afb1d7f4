//! The flight: the launcher's DDS participant follows the nodes, fails the
//! motors at `--fail-at`, and in lockstep holds the fault step back until
//! every node has taken the fault (see the crate docs).

use std::{
    path::{Path, PathBuf},
    time::{Duration, Instant},
};

use multirotor_model::{FaultSet, PartialFaults};
use multirotor_msgs::msg;
use multirotor_procs::Child;
use multirotor_ros::{convert, qos, topics, BoxError, Publisher, RosNode, Shutdown, Subscription};

use crate::Args;

/// How `error` ends when SIGINT/SIGTERM stopped the flight.
pub const STOPPED_EARLY: &str = ": stopped early";

/// The topic the stabilizer reads states from in lockstep.
pub const GATED_STATE: &str = "state_gated";

/// What the run saw.
#[derive(Default)]
pub struct Track {
    pub t0: Option<f64>,
    pub states: usize,
    pub r3_0: f64,
    pub max_tilt_before: f64,
    pub max_tilt_after: f64,
    pub max_alt_err: f64,
    pub last: Option<msg::MultirotorState>,
}

impl Track {
    fn observe(&mut self, m: &msg::MultirotorState, failed: bool) {
        let t = m.header.stamp.as_secs_f64();
        let t0 = *self.t0.get_or_insert_with(|| {
            self.r3_0 = m.position.z;
            t
        });
        if t < t0 {
            return;
        }
        self.states += 1;
        let tilt = m.theta.abs().max(m.phi.abs());
        if failed {
            self.max_tilt_after = self.max_tilt_after.max(tilt);
        } else {
            self.max_tilt_before = self.max_tilt_before.max(tilt);
        }
        self.max_alt_err = self.max_alt_err.max((m.position.z - self.r3_0).abs());
        self.last = Some(m.clone());
    }
}

/// Waiting, in lockstep, for the fault to have reached every node.
struct Gate {
    held: msg::MultirotorState,
    plant: bool,
    allocator: bool,
    stabilizer: bool,
    deadline: Instant,
}

impl Gate {
    /// The held state, once the fault reached every node (or 10 s passed).
    fn release(&self) -> Option<msg::MultirotorState> {
        let timed_out = Instant::now() > self.deadline;
        let reached = self.plant && self.allocator && self.stabilizer;
        if !(reached || timed_out) {
            return None;
        }
        if timed_out {
            log::warn!(
                "the fault did not reach every node within 10 s (plant {}, allocator {}, stabilizer {}); going on",
                self.plant,
                self.allocator,
                self.stabilizer
            );
        }
        Some(self.held.clone())
    }
}

/// What the flight saw, for the summary.
#[derive(Default)]
pub struct Flight {
    pub track: Track,
    /// With `--detect`: the same figures on the plant's exact `state_truth`
    /// (`state` is then the noisy estimate); the summary judges on these.
    pub truth: Option<Track>,
    /// The last allocation.
    pub allocation: Option<msg::Allocation>,
    pub last_status: Option<msg::StabilizerStatus>,
    /// With `--detect`: the detector's last status, and the simulated times
    /// (from the start) of the fault's publication and of each detected change.
    pub detection: Option<msg::DetectorStatus>,
    pub fault_t: Option<f64>,
    /// (t, motor, failed, kind, value) of each declared change
    /// (`DetectorStatus.last_event_*`).
    pub detected_at: Vec<(f64, u8, bool, u8, f64)>,
    /// Why the flight ended early, if it did.
    pub error: Option<String>,
    ready: bool,
    failed: bool,
    gate: Option<Gate>,
    last_state_at: Option<Instant>,
    recorder_gone: bool,
    log_dir: PathBuf,
}

/// The launcher's publishers and subscriptions.
pub struct Topics {
    fault_set: Publisher<msg::FaultSet>,
    gated: Publisher<msg::MultirotorState>,
    states: Subscription<msg::MultirotorState>,
    allocations: Subscription<msg::Allocation>,
    statuses: Subscription<msg::StabilizerStatus>,
    detections: Subscription<msg::DetectorStatus>,
    /// With `--detect`: the exact state.
    truth: Option<Subscription<msg::MultirotorState>>,
}

impl Topics {
    /// `detect`: also follow `state_truth` (published with `sensor_noise`).
    pub fn new(node: &mut RosNode, detect: bool) -> Result<Topics, BoxError> {
        Ok(Topics {
            truth: if detect {
                Some(node.subscribe(topics::STATE_TRUTH)?)
            } else {
                None
            },
            fault_set: node.advertise(topics::FAULT_SET)?,
            gated: node.publisher(GATED_STATE, qos::default())?,
            states: node.subscribe(topics::STATE)?,
            allocations: node.subscribe(topics::ALLOCATION)?,
            statuses: node.subscribe(topics::STABILIZER_STATUS)?,
            detections: node.subscribe(topics::DETECTOR_STATUS)?,
        })
    }
}

/// Whether the flight goes on.
enum Next {
    Continue,
    Done,
}

impl Flight {
    /// Fly until `--duration`, a node exits, nothing moves for too long, or
    /// SIGINT/SIGTERM (then `error` says why).
    pub async fn fly(
        args: &Args,
        faults: &FaultSet,
        partial: &PartialFaults,
        io: &mut Topics,
        children: &mut [Child],
        shutdown: &mut Shutdown,
        log_dir: &Path,
    ) -> Result<Flight, BoxError> {
        let mut f = Flight {
            truth: args.detect.then(Track::default),
            last_state_at: Some(Instant::now()),
            log_dir: log_dir.to_path_buf(),
            ..Flight::default()
        };
        let mut check = tokio::time::interval(Duration::from_millis(100));
        loop {
            // release a held state once the fault has reached every node
            if let Some(held) = f.gate.as_ref().and_then(Gate::release) {
                f.gate = None;
                io.gated.publish(held)?;
            }
            let next = tokio::select! {
                signal = shutdown.recv() => f.stop(format!("{signal:?}{STOPPED_EARLY}")),
                (i, status) = multirotor_procs::first_exit(children) => {
                    f.child_exited(&children[i], status)
                }
                _ = check.tick() => f.check_progress(children),
                Some(a) = io.allocations.recv() => f.on_allocation(a, faults),
                Some(s) = io.statuses.recv() => f.on_status(s, faults),
                Some(d) = io.detections.recv() => f.on_detection(d),
                Some(m) = recv_or_pending(io.truth.as_mut()) => f.on_truth(m),
                Some(m) = io.states.recv() => f.on_state(m, args, (faults, partial), io)?,
            };
            if let Next::Done = next {
                return Ok(f);
            }
        }
    }

    /// An exact state: tracked from the first estimate tracked on, with its
    /// time origin.
    fn on_truth(&mut self, m: msg::MultirotorState) -> Next {
        if let (Some(truth), Some(t0)) = (self.truth.as_mut(), self.track.t0) {
            if m.header.stamp.as_secs_f64() >= t0 {
                truth.observe(&m, self.failed);
            }
        }
        Next::Continue
    }

    fn stop(&mut self, why: String) -> Next {
        self.error = Some(why);
        Next::Done
    }

    fn child_exited(
        &mut self,
        c: &Child,
        status: std::io::Result<std::process::ExitStatus>,
    ) -> Next {
        let status = status.map_or_else(|e| e.to_string(), |s| s.to_string());
        if c.name() == "bag" {
            if !self.recorder_gone {
                self.recorder_gone = true;
                log::warn!(
                    "bag record exited ({status}); flying on without recording:\n{}",
                    c.tail(10)
                );
            }
            return Next::Continue;
        }
        self.stop(format!(
            "{} exited early ({status}); its log:\n{}",
            c.name(),
            c.tail(20)
        ))
    }

    /// Stop when nothing has moved for too long, saying what is missing and
    /// which node, if any, has logged nothing since it started (a node that
    /// hangs before its first line; its pid for `gdb -p`).
    fn check_progress(&mut self, children: &[Child]) -> Next {
        let since = self.last_state_at.map(|t| t.elapsed()).unwrap_or_default();
        if since > Duration::from_secs(if self.ready { 10 } else { 30 }) {
            let silent: Vec<String> = children
                .iter()
                .filter(|c| c.name() != "bag" && c.silent())
                .map(Child::label)
                .collect();
            let silent = if silent.is_empty() {
                String::new()
            } else {
                format!("; {} logged nothing since started", silent.join(", "))
            };
            return self.stop(format!(
                "no progress for {:.0} s ({}{silent}); logs in {}",
                since.as_secs_f64(),
                if self.ready {
                    "no state"
                } else {
                    "the stabilizer has no law yet"
                },
                self.log_dir.display()
            ));
        }
        Next::Continue
    }

    fn on_detection(&mut self, d: msg::DetectorStatus) -> Next {
        if d.last_event_motor != 0 {
            let t = d.last_event_stamp.as_secs_f64() - self.track.t0.unwrap_or(0.0);
            let ev = (
                t,
                d.last_event_motor,
                d.last_event_failed,
                d.last_event_kind,
                d.last_event_value,
            );
            if !self
                .detected_at
                .iter()
                .any(|e| (e.0 - t).abs() < 1e-9 && e.1 == ev.1 && e.3 == ev.3)
            {
                self.detected_at.push(ev);
            }
        }
        self.detection = Some(d);
        Next::Continue
    }

    fn on_allocation(&mut self, a: msg::Allocation, faults: &FaultSet) -> Next {
        if let Some(g) = self.gate.as_mut() {
            if a.failed_motors == faults.failed_motors() {
                g.allocator = true;
            }
        }
        self.allocation = Some(a);
        Next::Continue
    }

    fn on_status(&mut self, s: msg::StabilizerStatus, faults: &FaultSet) -> Next {
        if !self.ready && s.controllable {
            self.ready = true;
            self.last_state_at = Some(Instant::now());
            log::info!("stabilizer ready: {}", s.message);
        }
        if let Some(g) = self.gate.as_mut() {
            let remaining = faults.remaining_motors().len() as u32;
            if g.allocator && (s.gain_rows == remaining || !s.controllable) {
                g.stabilizer = true;
            }
        }
        self.last_status = Some(s);
        Next::Continue
    }

    fn on_state(
        &mut self,
        m: msg::MultirotorState,
        args: &Args,
        (faults, partial): (&FaultSet, &PartialFaults),
        io: &Topics,
    ) -> Result<Next, BoxError> {
        if !self.ready {
            return Ok(Next::Continue);
        }
        self.last_state_at = Some(Instant::now());
        let t = m.header.stamp.as_secs_f64();
        let t0 = self.track.t0.unwrap_or(t);
        if let Some(g) = self.gate.as_mut() {
            let stopped = faults
                .failed_motors()
                .iter()
                .all(|&j| m.rpm.get(usize::from(j) - 1).is_some_and(|w| *w == 0.0));
            if m.header.stamp == g.held.header.stamp && stopped {
                g.plant = true;
                g.held = m;
            }
            return Ok(Next::Continue);
        }
        self.track.observe(&m, self.failed);
        if t - t0 >= args.duration - 1e-9 {
            return Ok(Next::Done);
        }
        let lockstep = args.is_lockstep();
        if !self.failed && t - t0 >= args.fail_at - 1e-9 {
            self.failed = true;
            self.fault_t = Some(t - t0);
            io.fault_set.publish(convert::faults_msg(faults, partial))?;
            log::info!("t = {:.4} s: failing motors {}", t - t0, faults.label());
            // with --detect nothing acknowledges the fault on the controller
            // side (it is not told) and the state's rpm are the commanded
            // ones: the fault strikes when the plant receives it
            if lockstep && !args.detect {
                self.gate = Some(Gate {
                    held: m,
                    plant: false,
                    allocator: false,
                    stabilizer: false,
                    deadline: Instant::now() + Duration::from_secs(10),
                });
                return Ok(Next::Continue);
            }
        }
        if lockstep {
            io.gated.publish(m)?;
        }
        Ok(Next::Continue)
    }
}

/// The next message of an optional subscription; never, without one.
async fn recv_or_pending<M: multirotor_msgs::RosMessage>(
    sub: Option<&mut Subscription<M>>,
) -> Option<M> {
    match sub {
        Some(s) => s.recv().await,
        None => std::future::pending().await,
    }
}
