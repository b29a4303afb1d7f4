//! A hover flight in which the controller side is not told the fault set:
//! the plant obeys the true failures, the allocator (Theorems 4–6) and the
//! stabilizer (Theorems 7, 8) are re-designed for the set the
//! [`crate::detect::Detector`] reports, from noisy [`crate::sensors`]
//! measurements only. No DDS; `detector_node` runs the same detector.

use crate::allocation::{Allocator, FlightState};
use crate::detect::{Detector, DetectorConfig, Event};
use crate::dynamics::{Dynamics, State};
use crate::error::ModelError;
use crate::fault::FaultSet;
use crate::feedback::FeedbackLaw;
use crate::frame::{Frame, MotorVector};
use crate::integrate::Plant;
use crate::scenario::{stabilizer_for, StabilizerConfig};
use crate::sensors::{ideal_imu, EstimatorNoise, ImuSpec, Sensors};

/// One motor failing (or coming back) at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorEvent {
    pub t: f64,
    /// 1-based motor number.
    pub motor: u8,
    /// true: it fails; false: it turns again.
    pub fails: bool,
}

/// What a detection flight did.
#[derive(Debug, Clone, PartialEq)]
pub struct DetectionRun {
    /// Each declared change with the time it was declared.
    pub declared: Vec<(f64, Event)>,
    /// The true and the detected set at the end.
    pub truth: FaultSet,
    pub detected: FaultSet,
    /// Largest tilt |θ|, |φ| after the first true event (rad).
    pub max_tilt: f64,
    /// Declarations that did not match a true change (false alarms).
    pub false_alarms: usize,
    /// True failures that left no trace: the motor's loss was below what the
    /// detector can see ([`Detector::visibility`] < 1, e.g. commanded near
    /// u_min), and returns while commanded at u_min (module docs of [`crate::detect`]).
    pub silent_events: usize,
}

struct Control {
    law: Option<FeedbackLaw>,
    u_ff: MotorVector,
}

fn control_for(frame: &Frame, faults: FaultSet, last: MotorVector) -> Control {
    let Ok(allocation) =
        Allocator::new(frame.clone(), faults).and_then(|a| a.solve(&FlightState::hover()))
    else {
        return Control {
            law: None,
            u_ff: last,
        };
    };
    let u_ff = allocation.u.unwrap_or(last);
    let law = Dynamics::new(frame.clone(), faults)
        .ok()
        .filter(|_| allocation.is_feasible())
        .and_then(|d| stabilizer_for(&d, &allocation, &StabilizerConfig::default()).ok());
    Control { law, u_ff }
}

/// Hover at 3 m for `duration` s with step `h`, the `events` applied to the
/// plant, noise seeded by `seed`; the controller uses what the detector finds.
pub fn fly(
    frame: &Frame,
    events: &[MotorEvent],
    cfg: DetectorConfig,
    h: f64,
    duration: f64,
    seed: u64,
) -> Result<DetectionRun, ModelError> {
    fly_with(frame, events, cfg, h, duration, seed, false)
}

/// [`fly`], or with `oracle` the controller told the true set at once (the
/// thesis's setting, for comparison; the detector still runs).
pub fn fly_with(
    frame: &Frame,
    events: &[MotorEvent],
    cfg: DetectorConfig,
    h: f64,
    duration: f64,
    seed: u64,
    oracle: bool,
) -> Result<DetectionRun, ModelError> {
    let kind = frame.kind();
    let imu = ImuSpec::bmi088();
    let mut ctl = control_for(frame, FaultSet::none(kind), MotorVector::zeros());
    let mut plant = Plant::new(
        Dynamics::new(frame.clone(), FaultSet::none(kind))?,
        State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
        ctl.u_ff,
    )?;
    let mut sensors = Sensors::new(imu, EstimatorNoise::default(), h, seed)?;
    let mut detector = Detector::new(frame.clone(), cfg, &imu, h, ctl.u_ff)?;
    let mut truth = FaultSet::none(kind);
    let mut pending: Vec<MotorEvent> = events.to_vec();
    pending.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut pending = pending.into_iter().peekable();
    let mut u_cmd = ctl.u_ff;
    let mut declared = Vec::new();
    let mut max_tilt: f64 = 0.0;
    let mut started = false;
    let mut false_alarms = 0;
    let mut silent_events = 0;
    let p = frame.params();
    let silent_below = p.u_min + 1e-3 * (p.u_max - p.u_min);
    let steps = (duration / h).round() as usize;
    for n in 0..steps {
        let t = n as f64 * h;
        while let Some(e) = pending.next_if(|e| e.t <= t) {
            let mut list: Vec<u32> = truth.failed_motors().iter().map(|&m| m.into()).collect();
            if e.fails {
                list.push(e.motor.into());
            } else {
                list.retain(|&m| m != u32::from(e.motor));
            }
            list.sort_unstable();
            list.dedup();
            let j = e.motor as usize - 1;
            let silent = if e.fails {
                detector.visibility(j) < 1.0
            } else {
                u_cmd[j] <= silent_below
            };
            if silent {
                silent_events += 1;
            }
            truth = FaultSet::from_list(kind, &list)?;
            plant.set_fault_set(truth)?;
            started = true;
            if oracle {
                ctl = control_for(frame, truth, ctl.u_ff);
            }
        }
        plant.step(h, &u_cmd)?;
        let s = *plant.state_vector();
        if started {
            max_tilt = max_tilt.max(s[1].abs()).max(s[2].abs());
        }
        let sdot = plant.dynamics().rhs(&s, plant.motor_u(), plant.wrench());
        let sample = sensors.imu(&ideal_imu(&s, &sdot, frame.params().g));
        let estimate = sensors.estimate(&s, &sample.gyro);
        let d = detector.update(&sample, &estimate, &u_cmd)?;
        if let Some(ev) = d.event {
            declared.push((plant.time(), ev));
            let m = match ev {
                Event::Failed(m) | Event::Restored(m) => m as usize - 1,
            };
            let right = matches!(ev, Event::Failed(_)) == truth.is_failed(m);
            if !right {
                false_alarms += 1;
            }
            if !oracle {
                ctl = control_for(frame, d.detected, ctl.u_ff);
            }
        }
        u_cmd = match &ctl.law {
            Some(law) => law.command(&estimate, 3.0, 0.0).u,
            None => ctl.u_ff,
        };
    }
    Ok(DetectionRun {
        declared,
        truth,
        detected: detector.detected(),
        max_tilt,
        false_alarms,
        silent_events,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::frame::FrameKind;

    #[test]
    fn hexa_motor_1_is_found_within_50_ms_and_held() {
        let frame = Frame::physical(FrameKind::Hexa);
        let ev = [MotorEvent {
            t: 0.5,
            motor: 1,
            fails: true,
        }];
        let run = fly(&frame, &ev, DetectorConfig::default(), 1e-3, 2.0, 1).unwrap();
        assert_eq!(run.detected, run.truth, "{run:?}");
        assert_eq!(run.false_alarms, 0, "{run:?}");
        let (t, e) = run.declared[0];
        assert_eq!(e, Event::Failed(1));
        assert!(t - 0.5 < 0.05, "declared after {} s", t - 0.5);
        assert!(run.max_tilt < 0.1, "{run:?}");
    }

    #[test]
    fn a_healthy_noisy_hover_raises_no_alarm() {
        let frame = Frame::physical(FrameKind::Octo);
        let run = fly(&frame, &[], DetectorConfig::default(), 1e-3, 3.0, 9).unwrap();
        assert!(run.declared.is_empty(), "{run:?}");
    }
}
