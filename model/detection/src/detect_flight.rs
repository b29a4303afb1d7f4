//! A hover flight in which the controller side is not told the fault set:
//! the plant obeys the true failures, the allocator (Theorems 4–6) and the
//! stabilizer (Theorems 7, 8) are re-designed for the set the
//! [`crate::detect::Detector`] reports, from noisy [`multirotor_sim::sensors`]
//! measurements only. No DDS; `detector_node` runs the same detector.
//!
//! Partial faults ([`EffectivenessDrop`] in [`Extras::drops`]) and stuck
//! motors ([`StuckMotor`] in [`Extras::stuck`]) are the plant's
//! `Plant::set_partial_faults` from their time on (a degraded motor's
//! columns of `S_rot`, `S_tra` (3.40)–(3.41) scaled by η; a stuck one at its
//! speed through the motor lag, whatever it is commanded); the detector sees
//! the commands. The controller side is told what the detector declares in
//! one place, `declared_partial`: η̂ < 1 as degraded, a declared stuck
//! speed as stuck, and designs on them with [`partial::allocate`]
//! (`Frame::with_effectiveness`, the allocator's general method; a stuck
//! motor's wrench moved to the right-hand side) and
//! [`partial::controller_dynamics`].

use crate::detect::{Detector, DetectorConfig, Event};
use multirotor_control::feedback::FeedbackLaw;
use multirotor_sim::integrate::Plant;
use multirotor_sim::scenario::{stabilizer_for, StabilizerConfig};
use multirotor_sim::sensors::{plant_imu, EstimatorNoise, ImuSpec, Sensors};
use multirotor_thesis::allocation::{Allocator, FlightState};
use multirotor_thesis::dynamics::{Dynamics, State, Wrench};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::FrameKind;
use multirotor_thesis::frame::{Frame, MotorVector};
use multirotor_thesis::partial::{self, PartialFaults};

/// One motor failing (or coming back) at a time.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MotorEvent {
    pub t: f64,
    /// 1-based motor number.
    pub motor: u8,
    /// true: it fails; false: it turns again.
    pub fails: bool,
}

/// A motor of the plant dropping to `effectiveness` of its thrust and
/// moment at `t` (a partial fault: its columns of `S_rot`, `S_tra`
/// (3.40)–(3.41) scaled; 1 is healthy again, 0 is like a failure that still
/// turns). Unknown to the detector.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EffectivenessDrop {
    pub t: f64,
    /// 1-based motor number.
    pub motor: u8,
    /// In [0, 1].
    pub effectiveness: f64,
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
    /// Largest altitude below the start (3 m) after the first true event (m).
    pub max_altitude_loss: f64,
    /// Declarations that did not match a true change (false alarms).
    pub false_alarms: usize,
    /// True failures that left no trace: the motor's loss was below what the
    /// detector can see ([`Detector::visibility`] < 1, e.g. commanded near
    /// u_min), and returns while commanded at u_min (module docs of [`crate::detect`]);
    /// and effectiveness drops below what the partial fits can see.
    pub silent_events: usize,
    /// The plant's true effectiveness per motor at the end (1 healthy; a
    /// failed motor's is its factor, the fault set stops it).
    pub true_effectiveness: MotorVector,
    /// The detector's estimate η̂, its confidence and which motors it could
    /// observe, at the end ([`Detector::effectiveness`]).
    pub effectiveness: MotorVector,
    pub effectiveness_confidence: MotorVector,
    pub observable: Vec<bool>,
}

struct Control {
    law: Option<FeedbackLaw>,
    u_ff: MotorVector,
}

/// The controller side (allocator, stabilizer) for the fault set `faults`
/// and the partial faults `partial` it is told (declared, or the truth for
/// the oracle): the thesis's design, or with partial faults
/// [`partial::allocate`] (degraded columns scaled by
/// `Frame::with_effectiveness`, the general method; a stuck motor's wrench
/// on the right-hand side) and [`partial::controller_dynamics`].
fn control_for(
    frame: &Frame,
    faults: FaultSet,
    partial: &PartialFaults,
    fs: &FlightState,
    last: MotorVector,
) -> Control {
    let allocation = if partial.is_empty() {
        Allocator::new(frame.clone(), faults).and_then(|a| a.solve(fs))
    } else {
        partial::allocate(frame, faults, partial, fs, None)
    };
    let Ok(allocation) = allocation else {
        return Control {
            law: None,
            u_ff: last,
        };
    };
    let u_ff = allocation.u.unwrap_or(last);
    let law = partial::controller_dynamics(frame, faults, partial)
        .ok()
        .filter(|_| allocation.is_feasible())
        .and_then(|d| stabilizer_for(&d, &allocation, &StabilizerConfig::default()).ok());
    Control { law, u_ff }
}

/// The plant's partial faults: `eta` (< 1) and `stuck` (rpm) of the motors
/// not in `truth`.
fn true_partial(
    frame: &Frame,
    truth: &FaultSet,
    eta: &MotorVector,
    stuck: &[Option<f64>],
) -> Result<PartialFaults, ModelError> {
    let mut degraded = Vec::new();
    let mut stuck_rpm = Vec::new();
    for j in (0..frame.motors()).filter(|&j| !truth.is_failed(j)) {
        let m = j as u32 + 1;
        if let Some(rpm) = stuck.get(j).copied().flatten() {
            stuck_rpm.push((m, rpm));
        } else if eta[j] < 1.0 {
            degraded.push((m, eta[j]));
        }
    }
    PartialFaults::new(frame, truth, &degraded, &stuck_rpm)
}

/// What else happens in a detection flight, unknown to the detector: body
/// wrench pulses on the `disturbance` path and a commanded flight state.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Extras {
    /// (start, duration, wrench) of each pulse.
    pub pulses: Vec<(f64, f64, Wrench)>,
    /// From this time on, this flight state instead of hover (a manoeuvre).
    pub manoeuvre: Option<(f64, FlightState)>,
    /// Partial faults of the plant.
    pub drops: Vec<EffectivenessDrop>,
    /// Motors of the plant that ignore their command from a time on.
    pub stuck: Vec<StuckMotor>,
}

/// A motor of the plant turning at `rpm` from `t` on whatever it is
/// commanded (its ESC stuck; the motor's lag still applies). Unknown to the
/// detector, which sees the commands.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct StuckMotor {
    pub t: f64,
    /// 1-based motor number.
    pub motor: u8,
    pub rpm: f64,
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
    fly_extras(
        frame,
        events,
        cfg,
        h,
        duration,
        seed,
        oracle,
        &Extras::default(),
    )
}

/// [`fly_with`] with [`Extras`].
#[allow(clippy::too_many_arguments)]
pub fn fly_extras(
    frame: &Frame,
    events: &[MotorEvent],
    cfg: DetectorConfig,
    h: f64,
    duration: f64,
    seed: u64,
    oracle: bool,
    extras: &Extras,
) -> Result<DetectionRun, ModelError> {
    fly_observed(
        frame,
        events,
        cfg,
        h,
        duration,
        seed,
        oracle,
        extras,
        &mut |_, _, _, _| {},
    )
}

/// [`fly_extras`], calling `observe` after every detector update with the
/// plant, the detector, what it found and the IMU sample (diagnosis).
#[doc(hidden)]
#[allow(clippy::too_many_arguments)]
pub fn fly_observed(
    frame: &Frame,
    events: &[MotorEvent],
    cfg: DetectorConfig,
    h: f64,
    duration: f64,
    seed: u64,
    oracle: bool,
    extras: &Extras,
    observe: &mut dyn FnMut(
        &Plant,
        &Detector,
        &crate::detect::Detection,
        &multirotor_sim::sensors::ImuSample,
    ),
) -> Result<DetectionRun, ModelError> {
    let kind = frame.kind();
    let mut fs = FlightState::hover();
    let imu = ImuSpec::bmi088();
    let mut true_eta = MotorVector::repeat(1.0);
    let mut true_stuck = vec![None; frame.motors()];
    let mut ctl = control_for(
        frame,
        FaultSet::none(kind),
        &PartialFaults::none(),
        &fs,
        MotorVector::zeros(),
    );
    let mut drops = extras.drops.clone();
    drops.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut drops = drops.into_iter().peekable();
    let mut stucks = extras.stuck.clone();
    stucks.sort_by(|a, b| a.t.total_cmp(&b.t));
    let mut stucks = stucks.into_iter().peekable();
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
    let mut max_altitude_loss: f64 = 0.0;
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
                let known = true_partial(frame, &truth, &true_eta, &true_stuck)?;
                ctl = control_for(frame, truth, &known, &fs, ctl.u_ff);
            }
        }
        let mut partial_changed = false;
        while let Some(d) = drops.next_if(|d| d.t <= t) {
            let j = usize::from(d.motor).wrapping_sub(1);
            if j >= frame.motors() || !(d.effectiveness > 0.0 && d.effectiveness <= 1.0) {
                return Err(ModelError::InvalidParameter {
                    name: "effectiveness drop".into(),
                    reason: format!(
                        "motor {} of {}, effectiveness {} (need (0, 1]; 0 is a MotorEvent failure)",
                        d.motor,
                        frame.motors(),
                        d.effectiveness
                    ),
                });
            }
            // seen by the partial fits, above partial_threshold
            let seen = detector.visibility(j) * cfg.threshold / cfg.partial_threshold;
            if seen * (true_eta[j] - d.effectiveness).abs() < 1.0 {
                silent_events += 1;
            }
            true_eta[j] = d.effectiveness;
            partial_changed = true;
        }
        while let Some(st) = stucks.next_if(|st| st.t <= t) {
            let j = usize::from(st.motor).wrapping_sub(1);
            if let Some(s) = true_stuck.get_mut(j) {
                *s = Some(st.rpm);
            }
            partial_changed = true;
        }
        if partial_changed {
            // the plant's truth (validated there: motor, η, speed)
            let known = true_partial(frame, &truth, &true_eta, &true_stuck)?;
            plant.set_partial_faults(known.clone())?;
            started = true;
            if oracle {
                ctl = control_for(frame, truth, &known, &fs, ctl.u_ff);
            }
        }
        if let Some((tm, m)) = extras.manoeuvre {
            if (t - tm).abs() < 0.5 * h {
                fs = m;
                let (set, known) = if oracle {
                    (truth, true_partial(frame, &truth, &true_eta, &true_stuck)?)
                } else {
                    (detector.detected(), detector.declared_partial())
                };
                ctl = control_for(frame, set, &known, &fs, ctl.u_ff);
            }
        }
        let mut w = Wrench::default();
        for (t0, d, pw) in &extras.pulses {
            if t >= *t0 && t < t0 + d {
                w = *pw;
            }
        }
        plant.set_wrench(w)?;
        plant.step(h, &u_cmd)?;
        let s = *plant.state_vector();
        if started {
            max_tilt = max_tilt.max(s[1].abs()).max(s[2].abs());
            max_altitude_loss = max_altitude_loss.max(3.0 - s[8]);
        }
        // the IMU from the plant's own chart (exact also near θ = ±π/2)
        let sample = sensors.imu(&plant_imu(&plant));
        let estimate = sensors.estimate(&s, &sample.gyro);
        let d = detector.update(&sample, &estimate, &u_cmd)?;
        observe(&plant, &detector, &d, &sample);
        if let Some(ev) = d.event {
            declared.push((plant.time(), ev));
            let m = ev.motor() as usize - 1;
            let right = match ev {
                Event::Failed(_) => truth.is_failed(m) || true_eta[m] < cfg.failed_threshold,
                Event::Restored(_) => !truth.is_failed(m) && true_eta[m] >= cfg.degraded_threshold,
                Event::Degraded { .. } => !truth.is_failed(m) && true_eta[m] < 1.0,
                Event::Stuck { .. } => !truth.is_failed(m) && true_stuck[m].is_some(),
            };
            if !right {
                false_alarms += 1;
            }
            if !oracle {
                let known = detector.declared_partial();
                ctl = control_for(frame, d.detected, &known, &fs, ctl.u_ff);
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
        max_altitude_loss,
        false_alarms,
        silent_events,
        true_effectiveness: true_eta,
        effectiveness: detector.effectiveness(),
        effectiveness_confidence: detector.effectiveness_confidence(),
        observable: detector.observable(),
    })
}

/// What [`sweep`] counted over the held thesis fault sets of one frame.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct SweepTally {
    pub fault_sets: usize,
    pub runs: usize,
    /// The detected set equals the true one at the end.
    pub detected_equals_true: usize,
    /// Not equal, but an event left no trace (counted apart).
    pub silent: usize,
    /// Not equal with every event traced, or the detected run failed alone.
    pub wrong: usize,
    pub wrong_sets: Vec<String>,
    pub false_alarms: usize,
    /// The sequence is not flyable even with the truth told at once.
    pub lost_also_with_truth: usize,
    /// First-detection delays (ms), sorted.
    pub first_delays_ms: Vec<f64>,
}

impl SweepTally {
    /// The `p` quantile of the first-detection delays (ms), None without any.
    pub fn delay_quantile(&self, p: f64) -> Option<f64> {
        let d = &self.first_delays_ms;
        d.get(((d.len().max(1) - 1) as f64 * p) as usize).copied()
    }
}

/// Every thesis fault set of `kind` the allocator can hold (every `every`-th),
/// its motors failing one after another 1 s apart from 0.5 s in hover, the
/// controller on what the detector finds, `seeds` seeded runs each.
pub fn sweep(kind: FrameKind, seeds: u64, every: usize) -> SweepTally {
    let frame = Frame::physical(kind);
    let cfg = DetectorConfig::default();
    let mut tally = SweepTally::default();
    let held = FaultSet::all_in_thesis(kind)
        .into_iter()
        .filter(|fs| !fs.is_empty())
        .filter(|fs| {
            Allocator::new(frame.clone(), *fs)
                .and_then(|a| a.solve(&FlightState::hover()))
                .is_ok_and(|a| a.is_feasible())
        })
        .step_by(every.max(1));
    for fs in held {
        tally.fault_sets += 1;
        let events: Vec<MotorEvent> = fs
            .failed_motors()
            .iter()
            .enumerate()
            .map(|(i, &m)| MotorEvent {
                t: 0.5 + i as f64,
                motor: m,
                fails: true,
            })
            .collect();
        let duration = 1.0 + events.len() as f64;
        for seed in 0..seeds {
            tally.runs += 1;
            match fly_with(&frame, &events, cfg, 1e-3, duration, seed, false) {
                Ok(run) => {
                    tally.false_alarms += run.false_alarms;
                    if let Some((t, _)) = run.declared.first() {
                        tally.first_delays_ms.push((t - 0.5) * 1e3);
                    }
                    if run.detected == run.truth {
                        tally.detected_equals_true += 1;
                    } else if run.silent_events > 0 {
                        tally.silent += 1;
                    } else {
                        tally.wrong += 1;
                        tally.wrong_sets.push(fs.label());
                    }
                }
                Err(_) if fly_with(&frame, &events, cfg, 1e-3, duration, seed, true).is_err() => {
                    tally.lost_also_with_truth += 1
                }
                Err(_) => {
                    tally.wrong += 1;
                    tally.wrong_sets.push(fs.label());
                }
            }
        }
    }
    tally.first_delays_ms.sort_by(f64::total_cmp);
    tally
}

#[cfg(test)]
mod tests {
    use super::*;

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

    /// The documented pulses: 0.3 N m for 20 ms about each body axis in turn,
    /// every second, and a 0.1 rad pitch manoeuvre (docs/detection.md).
    pub fn pulses_and_a_pitch(duration: f64) -> Extras {
        let mut pulses = Vec::new();
        let mut t = 1.0;
        let mut k = 0;
        while t < duration {
            let mut torque = [0.0; 3];
            torque[k % 3] = if k % 2 == 0 { 0.3 } else { -0.3 };
            pulses.push((
                t,
                0.02,
                Wrench {
                    force: [0.0; 3],
                    torque,
                },
            ));
            t += 1.0;
            k += 1;
        }
        Extras {
            pulses,
            manoeuvre: Some((
                duration / 2.0,
                FlightState {
                    theta: 0.1,
                    ..FlightState::hover()
                },
            )),
            drops: Vec::new(),
            stuck: Vec::new(),
        }
    }

    #[test]
    fn no_alarm_from_pulses_and_a_pitch_manoeuvre() {
        for kind in [FrameKind::Hexa, FrameKind::Octo] {
            let frame = Frame::physical(kind);
            let run = fly_extras(
                &frame,
                &[],
                DetectorConfig::default(),
                1e-3,
                10.0,
                3,
                false,
                &pulses_and_a_pitch(10.0),
            )
            .unwrap();
            assert!(run.declared.is_empty(), "{kind}: {run:?}");
        }
    }

    fn one_after_another(motors: &[u8]) -> Vec<MotorEvent> {
        motors
            .iter()
            .enumerate()
            .map(|(i, &motor)| MotorEvent {
                t: 0.5 + i as f64,
                motor,
                fails: true,
            })
            .collect()
    }

    /// Octo {1, 5} then 7 at u = 62e6 (seed 2, once wrong in the sweep): two
    /// sample into the loss of 7 the pair (6, 8) beside it, at 14e6 each,
    /// reached min_fraction first and was declared at 5 ms; a single loss
    /// still building up in the window now holds the pairs back.
    #[test]
    fn a_single_loss_building_up_is_not_taken_for_the_pair_beside_it() {
        let frame = Frame::physical(FrameKind::Octo);
        let ev = one_after_another(&[1, 5, 7]);
        let run = fly(&frame, &ev, DetectorConfig::default(), 1e-3, 4.0, 2).unwrap();
        let events: Vec<Event> = run.declared.iter().map(|&(_, e)| e).collect();
        assert_eq!(
            events,
            [Event::Failed(1), Event::Failed(5), Event::Failed(7)],
            "{run:?}"
        );
        assert_eq!(run.detected, run.truth);
    }

    /// Octo {3, 4, 5} tumbles (|Ω| ≈ 70 rad/s, falling) when the saturated
    /// motor 8 fails (seeds 0–2, once wrong in the sweep): its hub moves at
    /// ~25 m/s and its rotor drag is of the order of its thrust, so its loss
    /// fits motor 8 only with the rotor drag in the signature (before: a
    /// pair (1, 6) and three more false declarations).
    #[test]
    fn a_tumbling_octo_loses_a_saturated_motor_and_it_is_named() {
        let frame = Frame::physical(FrameKind::Octo);
        let ev = one_after_another(&[3, 4, 5, 8]);
        for seed in 0..3 {
            let run = fly(&frame, &ev, DetectorConfig::default(), 1e-3, 5.0, seed).unwrap();
            assert_eq!(run.detected, run.truth, "seed {seed}: {run:?}");
            assert_eq!(run.false_alarms, 0, "seed {seed}: {run:?}");
            let (t, e) = run.declared[3];
            assert_eq!(e, Event::Failed(8));
            assert!(t - 3.5 < 0.05, "seed {seed}: declared after {} s", t - 3.5);
        }
    }

    /// `motor` of a `kind` drops to `eta` at t = 2 s from hover: declared
    /// degraded within 300 ms, its estimate within ±0.05 of `eta` by 1 s
    /// after, the tilt < 0.1 rad, no other motor declared.
    fn a_partial_loss_is_declared_and_estimated(kind: FrameKind, motor: u8, eta: f64, seed: u64) {
        let frame = Frame::physical(kind);
        let extras = Extras {
            drops: vec![EffectivenessDrop {
                t: 2.0,
                motor,
                effectiveness: eta,
            }],
            ..Extras::default()
        };
        let cfg = DetectorConfig::default();
        let run = fly_extras(&frame, &[], cfg, 1e-3, 3.0, seed, false, &extras).unwrap();
        let j = motor as usize - 1;
        println!(
            "{kind} motor {motor} to {eta} (seed {seed}): declared {:?}; estimate {:.3}, \
             confidence {:.2}, max tilt {:.4} rad, observable {:?}",
            run.declared
                .iter()
                .map(|(t, e)| (format!("{:.0} ms", (t - 2.0) * 1e3), *e))
                .collect::<Vec<_>>(),
            run.effectiveness[j],
            run.effectiveness_confidence[j],
            run.max_tilt,
            run.observable,
        );
        let (t, first) = *run.declared.first().expect("declared");
        assert!(
            matches!(first, Event::Degraded { motor: m, .. } if m == motor),
            "{run:?}"
        );
        assert!(t - 2.0 < 0.3, "declared after {} s", t - 2.0);
        assert!(
            run.declared.iter().all(|(_, e)| e.motor() == motor),
            "{run:?}"
        );
        assert_eq!(run.false_alarms, 0, "{run:?}");
        assert!(run.detected.is_empty(), "{run:?}");
        assert!((run.effectiveness[j] - eta).abs() <= 0.05, "{run:?}");
        assert!(run.observable[j]);
        for k in (0..frame.motors()).filter(|&k| k != j) {
            assert!((run.effectiveness[k] - 1.0).abs() <= 0.05, "{run:?}");
        }
        assert!(run.max_tilt < 0.1, "{run:?}");
    }

    #[test]
    fn hexa_motor_3_at_60_percent_is_declared_degraded_and_estimated() {
        a_partial_loss_is_declared_and_estimated(FrameKind::Hexa, 3, 0.6, 1);
    }

    #[test]
    fn octo_motor_5_at_60_percent_is_declared_degraded_and_estimated() {
        a_partial_loss_is_declared_and_estimated(FrameKind::Octo, 5, 0.6, 1);
    }

    #[test]
    fn a_healthy_noisy_hover_raises_no_alarm() {
        let frame = Frame::physical(FrameKind::Octo);
        let run = fly(&frame, &[], DetectorConfig::default(), 1e-3, 3.0, 9).unwrap();
        assert!(run.declared.is_empty(), "{run:?}");
    }

    /// Every motor of the hexa and the octo dropping to η at 2 s (seed =
    /// motor number): η from 0.8 to 0.4 declared degraded within 300 ms,
    /// estimated within ±0.05, nothing else declared, tilt < 0.1 rad; η ≤ 0.2
    /// declared failed (at most ~10 ms; the controller then stops using it).
    #[test]
    fn every_motor_losing_20_to_60_percent_is_declared_and_estimated() {
        for kind in [FrameKind::Hexa, FrameKind::Octo] {
            let frame = Frame::physical(kind);
            for eta in [0.8, 0.7, 0.6, 0.5, 0.4, 0.2] {
                let (mut worst_delay, mut worst_error, mut worst_tilt) = (0.0f64, 0.0f64, 0.0f64);
                for motor in 1..=frame.motors() as u8 {
                    let ex = Extras {
                        drops: vec![drop(2.0, motor, eta)],
                        ..Extras::default()
                    };
                    let cfg = DetectorConfig::default();
                    let run =
                        fly_extras(&frame, &[], cfg, 1e-3, 2.5, motor.into(), false, &ex).unwrap();
                    let j = motor as usize - 1;
                    let [(t, e)] = run.declared[..] else {
                        panic!("{kind} motor {motor} at {eta}: {run:?}");
                    };
                    worst_delay = worst_delay.max(t - 2.0);
                    worst_tilt = worst_tilt.max(run.max_tilt);
                    if eta < cfg.failed_threshold + 0.1 {
                        assert_eq!(e, Event::Failed(motor), "{run:?}");
                        continue;
                    }
                    assert!(
                        matches!(e, Event::Degraded { motor: m, .. } if m == motor),
                        "{run:?}"
                    );
                    worst_error = worst_error.max((run.effectiveness[j] - eta).abs());
                    assert!(run.max_tilt < 0.1, "{run:?}");
                }
                let what = if eta < DetectorConfig::default().failed_threshold + 0.1 {
                    "failed".to_string()
                } else {
                    format!("degraded, estimate within ±{worst_error:.3},")
                };
                println!(
                    "{kind} η = {eta}: declared {what} after at most {:.0} ms, \
                     tilt at most {worst_tilt:.3} rad",
                    worst_delay * 1e3
                );
                assert!(worst_delay < 0.3 && worst_error <= 0.05);
            }
        }
    }

    /// Every hexa motor stuck at 5,130 rpm (hover ≈ 4,243 rpm + 21 %) from
    /// 2 s (seed = motor number; motor 2 is the brief's case): declared
    /// stuck within 300 ms at that speed within 3 %, nothing else declared,
    /// tilt < 0.1 rad (the controller then allocates around it).
    #[test]
    fn a_motor_stuck_above_its_command_is_declared_stuck() {
        let frame = Frame::physical(FrameKind::Hexa);
        let (mut worst_delay, mut worst_error, mut worst_tilt) = (0.0f64, 0.0f64, 0.0f64);
        for motor in 1..=6 {
            let ex = Extras {
                stuck: vec![StuckMotor {
                    t: 2.0,
                    motor,
                    rpm: 5130.0,
                }],
                ..Extras::default()
            };
            let cfg = DetectorConfig::default();
            let run = fly_extras(&frame, &[], cfg, 1e-3, 2.5, motor.into(), false, &ex).unwrap();
            let [(t, Event::Stuck { motor: m, rpm })] = run.declared[..] else {
                panic!("motor {motor}: {run:?}");
            };
            assert_eq!(m, motor, "{run:?}");
            worst_delay = worst_delay.max(t - 2.0);
            worst_error = worst_error.max((rpm / 5130.0 - 1.0).abs());
            worst_tilt = worst_tilt.max(run.max_tilt);
        }
        println!(
            "hexa motors stuck at 5130 rpm: declared after at most {:.0} ms, speed within \
             {:.1} %, tilt at most {worst_tilt:.3} rad",
            worst_delay * 1e3,
            worst_error * 1e2
        );
        assert!(worst_delay < 0.3 && worst_error < 0.03 && worst_tilt < 0.1);
    }

    /// A partial loss on top of a failure: motor 1 fails at 0.5 s, then
    /// hexa motor 3 / octo motor 5 drops to 0.6 at 1.5 s: failed, then
    /// degraded within 300 ms with η̂ within ±0.05, nothing else, tilt
    /// < 0.1 rad. The allocation told of it may park motors at u = 0: they
    /// are reported not observable.
    #[test]
    fn a_partial_loss_after_a_failure_is_declared_and_estimated() {
        for (kind, motor) in [(FrameKind::Hexa, 3u8), (FrameKind::Octo, 5)] {
            let frame = Frame::physical(kind);
            let ev = [MotorEvent {
                t: 0.5,
                motor: 1,
                fails: true,
            }];
            let ex = Extras {
                drops: vec![drop(1.5, motor, 0.6)],
                ..Extras::default()
            };
            let cfg = DetectorConfig::default();
            let run = fly_extras(&frame, &ev, cfg, 1e-3, 2.5, 9, false, &ex).unwrap();
            let j = motor as usize - 1;
            println!(
                "{kind} {{1}} then motor {motor} to 0.6: declared {:?}; estimate {:.3}, \
                 observable {:?}, tilt {:.3} rad",
                run.declared, run.effectiveness[j], run.observable, run.max_tilt
            );
            let [(_, Event::Failed(1)), (t, Event::Degraded { motor: m, .. })] = run.declared[..]
            else {
                panic!("{run:?}");
            };
            assert_eq!(m, motor);
            assert!(t - 1.5 < 0.3, "{run:?}");
            assert_eq!(run.false_alarms, 0);
            assert!((run.effectiveness[j] - 0.6).abs() <= 0.05, "{run:?}");
            assert!(run.max_tilt < 0.1, "{run:?}");
        }
    }

    fn drop(t: f64, motor: u8, effectiveness: f64) -> EffectivenessDrop {
        EffectivenessDrop {
            t,
            motor,
            effectiveness,
        }
    }

    /// The partial-fault twin of `no_alarm_from_pulses_and_a_pitch_manoeuvre`:
    /// nothing declared, every motor observable, every estimate within ±0.05
    /// of 1 (seeds 0–2).
    #[test]
    fn pulses_and_a_pitch_leave_every_estimate_at_1() {
        for kind in [FrameKind::Hexa, FrameKind::Octo] {
            let frame = Frame::physical(kind);
            for seed in 0..3 {
                let cfg = DetectorConfig::default();
                let ex = pulses_and_a_pitch(10.0);
                let run = fly_extras(&frame, &[], cfg, 1e-3, 10.0, seed, false, &ex).unwrap();
                let n = frame.motors();
                println!(
                    "{kind} seed {seed}: declared {:?}; estimates {:.3?}, confidence {:.2?}",
                    run.declared,
                    &run.effectiveness.as_slice()[..n],
                    &run.effectiveness_confidence.as_slice()[..n],
                );
                assert!(run.declared.is_empty(), "{kind} seed {seed}: {run:?}");
                assert!(run.observable.iter().all(|&o| o), "{run:?}");
                for j in 0..n {
                    assert!((run.effectiveness[j] - 1.0).abs() <= 0.05, "{run:?}");
                    assert!(run.effectiveness_confidence[j] > 0.5, "{run:?}");
                }
            }
        }
    }

    /// A partial fault while the pulses and the manoeuvre go on: still
    /// declared, and only it (hexa motor 3 to 0.6 at 2.5 s, between pulses).
    #[test]
    fn a_partial_loss_is_found_among_pulses_and_a_pitch() {
        let frame = Frame::physical(FrameKind::Hexa);
        let mut ex = pulses_and_a_pitch(6.0);
        ex.drops = vec![drop(2.5, 3, 0.6)];
        let run = fly_extras(
            &frame,
            &[],
            DetectorConfig::default(),
            1e-3,
            6.0,
            4,
            false,
            &ex,
        )
        .unwrap();
        println!(
            "among pulses: declared {:?}; estimate {:.3}",
            run.declared, run.effectiveness[2]
        );
        assert_eq!(run.false_alarms, 0, "{run:?}");
        let (t, e) = *run.declared.first().expect("declared");
        assert!(matches!(e, Event::Degraded { motor: 3, .. }), "{run:?}");
        assert!(t - 2.5 < 0.3, "{run:?}");
        assert!((run.effectiveness[2] - 0.6).abs() <= 0.05, "{run:?}");
        assert!(run.max_tilt < 0.15, "{run:?}");
    }

    /// Two steps: octo motor 2 to 0.8 at 1 s, then to 0.5 at 2 s, then
    /// back to 1 at 3 s: each declared (the second as a refinement from the
    /// first estimate, the last as a return), estimates within ±0.05.
    #[test]
    fn a_second_drop_refines_the_estimate_and_a_recovery_restores_it() {
        let frame = Frame::physical(FrameKind::Octo);
        let ex = Extras {
            drops: vec![drop(1.0, 2, 0.8), drop(2.0, 2, 0.5), drop(3.0, 2, 1.0)],
            ..Extras::default()
        };
        let mut at = Vec::new();
        let mut k = 0usize;
        let run = fly_observed(
            &frame,
            &[],
            DetectorConfig::default(),
            1e-3,
            4.0,
            5,
            false,
            &ex,
            &mut |_, d, _, _| {
                // the plant's own clock restarts where a drop rebuilds it
                k += 1;
                if k == 1900 || k == 2900 {
                    at.push(d.effectiveness()[1]);
                }
            },
        )
        .unwrap();
        println!(
            "two steps and back: declared {:?}; estimate at 1.9 s, 2.9 s: {at:.3?}",
            run.declared
        );
        assert_eq!(run.false_alarms, 0, "{run:?}");
        let events: Vec<Event> = run.declared.iter().map(|&(_, e)| e).collect();
        assert!(
            matches!(
                events[..],
                [
                    Event::Degraded { motor: 2, .. },
                    Event::Degraded { motor: 2, .. },
                    Event::Restored(2)
                ]
            ),
            "{run:?}"
        );
        for (&(t, _), t0) in run.declared.iter().zip([1.0, 2.0, 3.0]) {
            assert!(t - t0 < 0.3, "{run:?}");
        }
        assert_eq!(at.len(), 2);
        assert!(
            (at[0] - 0.8).abs() <= 0.05 && (at[1] - 0.5).abs() <= 0.05,
            "{at:?}"
        );
        assert!((run.effectiveness[1] - 1.0).abs() <= 0.05, "{run:?}");
    }

    /// A degraded motor that then stops is declared failed (hexa motor 5 to
    /// 0.6 at 1 s, failing at 2 s), and the set is held.
    #[test]
    fn a_degraded_motor_that_stops_is_declared_failed() {
        let frame = Frame::physical(FrameKind::Hexa);
        let ex = Extras {
            drops: vec![drop(1.0, 5, 0.6)],
            ..Extras::default()
        };
        let ev = [MotorEvent {
            t: 2.0,
            motor: 5,
            fails: true,
        }];
        let run = fly_extras(
            &frame,
            &ev,
            DetectorConfig::default(),
            1e-3,
            3.0,
            6,
            false,
            &ex,
        )
        .unwrap();
        println!("degraded then failed: declared {:?}", run.declared);
        let events: Vec<Event> = run.declared.iter().map(|&(_, e)| e).collect();
        assert!(
            matches!(
                events[..],
                [Event::Degraded { motor: 5, .. }, Event::Failed(5)]
            ),
            "{run:?}"
        );
        assert!(run.declared[1].0 - 2.0 < 0.05, "{run:?}");
        assert_eq!(run.detected, run.truth);
        assert_eq!(run.effectiveness[4], 0.0);
        assert!(run.max_tilt < 0.1, "{run:?}");
    }

    /// Hexa motor 1 fails; hover then holds motor 4 near u = 0. Its drop to
    /// 0.6 leaves no trace: not observable, not estimated (held at 1,
    /// confidence 0), counted silent, nothing declared for it.
    #[test]
    fn a_motor_near_zero_input_is_not_observable_and_not_estimated() {
        let frame = Frame::physical(FrameKind::Hexa);
        let ev = [MotorEvent {
            t: 0.5,
            motor: 1,
            fails: true,
        }];
        let ex = Extras {
            drops: vec![drop(1.5, 4, 0.6)],
            ..Extras::default()
        };
        let run = fly_extras(
            &frame,
            &ev,
            DetectorConfig::default(),
            1e-3,
            2.5,
            7,
            false,
            &ex,
        )
        .unwrap();
        println!(
            "motor 4 near u = 0: declared {:?}; observable {:?}, estimate {:.3}, confidence {:.2}",
            run.declared, run.observable, run.effectiveness[3], run.effectiveness_confidence[3]
        );
        let events: Vec<Event> = run.declared.iter().map(|&(_, e)| e).collect();
        assert_eq!(events, [Event::Failed(1)], "{run:?}");
        assert_eq!(run.observable, [false, true, true, false, true, true]);
        assert_eq!(run.effectiveness[3], 1.0);
        assert_eq!(run.effectiveness_confidence[3], 0.0);
        assert_eq!(run.silent_events, 1, "{run:?}");
    }
}
