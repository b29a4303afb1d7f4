//! Detecting and isolating failed motors from the flight itself (beyond the
//! thesis, whose controller is told the fault set): a model-based residual on
//! what a flight controller measures (the gyro and accelerometer of
//! [`multirotor_sim::sensors`]) against what the commanded motor inputs should produce
//! by the thesis's model, and the columns of `S_rot`, `S_tra` (3.40)–(3.41)
//! to tell which motor's loss explains it.
//!
//! Every sample (period h) the detector
//! 1. runs the motors' first-order lag on the commands in effect (the plant's
//!    motor model, `docs/physics.md`), with the motors it believes failed at 0:
//!    the predicted inputs `û`;
//! 2. predicts the body angular acceleration `Î⁻¹(S_rot (η̂ ∘ û) + τ_drag − Ω × ÎΩ)`
//!    (Euler's equations behind (3.44), Ω from the gyro) and the specific force
//!    along body E3 `(k_F Σ η̂_j û_j + f_drag,3)/m` (3.45), η̂ the believed
//!    effectiveness per motor (1 until a partial fault is declared; see
//!    "Partial faults" below);
//! 3. forms the residual over a window of N samples: the measured mean angular
//!    acceleration `(Ω_k − Ω_{k−N})/(N h)` and mean specific force, less the
//!    predicted means; each component is weighted by its noise (the gyro's
//!    white noise differenced, the accelerometer's averaged) plus a model floor;
//! 4. when the weighted residual exceeds the threshold, fits it by each
//!    motor's signature: the loss of motor j changes the residual by
//!    `−a_j c_j`, `c_j` the window mean of what the motor contributes,
//!    `(Î⁻¹ (S_rot,j u_j + r_j × H_j), (k_F u_j + H_j,3)/m)` with `u_j` its
//!    predicted input and `H_j` its rotor's drag ([`multirotor_thesis::aero`]), and `a_j`
//!    the fraction lost (1 = stopped); a motor believed failed that turns
//!    again gives `+a_j c_j` with its command. The best single motor with
//!    `a_j` in `[min_fraction, max_fraction]` that leaves at most
//!    `max_unexplained` of the residual is the candidate; if none, pairs of
//!    motors are fitted the same way (both failing at once) — unless, within
//!    the first N samples above the threshold, a single motor explains the
//!    residual as well with `a_j` in `(0, min_fraction)`: a loss still
//!    building up in the window;
//! 5. declares a candidate that stayed the best for `confirm` consecutive
//!    samples, adds it to (or removes it from) the detected set and restarts
//!    the window.
//!
//! Why the rotor drag is in the signature: the prediction (step 2) has the
//! drag of every rotor believed turning, `H_j = −ω_j K (v_b + Ω × r_j)`
//! (RotorPy's model, Folk, Paulos, Kumar, arXiv:2306.04485, 2023), so a
//! motor's loss also takes away its `H_j`. At hover it is nil; in a tumble
//! its hub moves at `|Ω × r_j|` (25 m/s at 70 rad/s on the octo's arm) and
//! `H_j` is of the order of the thrust. With the thrust column alone the
//! loss of the saturated motor 8 of a tumbling octo {3, 4, 5} fitted no
//! single motor (the best, 7, left 70 % unexplained) and a pair (1, 6) was
//! declared instead.
//!
//! Why pairs wait for a single loss that is building up: a loss at sample k
//! of the window shows as `(N − k)/N` of its full signature, so a motor's
//! fitted fraction grows from 0 to 1 over the first N samples. Two small
//! neighbours whose sum points the same way can reach `min_fraction` first:
//! octo {1, 5} then motor 7 at u = 62e6 rpm², the pair (6, 8) at 14e6 each
//! fitted with 11 % unexplained two samples in and was declared at 5 ms,
//! while 7's fraction was still 0.4. Holding the pairs while a single motor
//! explains the direction costs a true pair at most N samples, and only
//! where one motor's loss looks like the pair's.
//!
//! What leaves no trace cannot be found: a motor that fails while its
//! predicted input is 0 (c_j = 0; e.g. the motor hover holds at u = 0), a
//! motor that comes back while commanded 0, and two motors whose signatures
//! sum to the same wrench as another pair's (opposite motors of opposite spin
//! failing at the same instant: a pure thrust loss). The last is reported as
//! ambiguous and not declared (docs/detection.md).
//!
//! # Partial faults (loss of effectiveness)
//!
//! A motor that gives η ∈ (0, 1) of its thrust and rotor moment — a damaged
//! propeller, a weak ESC — scales its columns of `S_rot` and `S_tra`
//! (3.40)–(3.41) by η (the plant's [`Dynamics::with_truth`]); its rotor
//! still turns at √u, so its drag stays. The detector keeps a belief η̂_j
//! per motor (1 healthy, 0 declared failed) and predicts with it (step 2).
//! A change of motor j from η̂_j to η changes the residual by `−a ĉ_j` with
//! `ĉ_j` the window mean of its believed thrust and moment,
//! `(Î⁻¹ S_rot,j, k_F/m) η̂_j û_j` (no drag), and `a = 1 − η/η̂_j`: the
//! fraction of what the belief predicts that is lost. So
//!
//! - **estimate** `η = η̂_j (1 − ā)`, ā the least-squares fraction
//!   `ĉ_j·r/|ĉ_j|²` (weighted as the residual is) averaged over the
//!   confirming streak;
//! - **when**: above `partial_threshold` (4, half the failures' 8: a 20 %
//!   loss at hover is `0.2 |ĉ_j|_w` ≈ 7.7 for the physical hexa, a 10 % one
//!   ≈ 3.8 is not seen), the best single motor believed turning and
//!   observable whose fraction lies in `[min_partial_fraction, max_fraction]`
//!   (0.1–1.5; or `≤ −0.1` for a degraded motor that gives more than
//!   believed) with at most `max_unexplained` left, the same motor for
//!   `confirm_partial` (40) samples, counted only once the residual has been
//!   above `partial_threshold` for a whole window (the fraction no longer
//!   building up as a step in the window does). What keeps false alarms at 0:
//!   in the noisy hover the weighted residual stays above 4 for at most one
//!   sample, the documented 0.3 N m / 20 ms pulses for at most 23; a pulse
//!   is pure torque and fits a motor, which always takes thrust as well,
//!   badly; and 40 + N samples is longer than either. The price: a partial
//!   fault is declared ~50 ms after it happens (complete failures still
//!   ~8 ms, by the unchanged path above);
//! - **what is declared**: the estimate below `failed_threshold` (0.15):
//!   [`Event::Failed`]; below `degraded_threshold` (0.85):
//!   [`Event::Degraded`] (again at each refinement); at or above it, η̂ is
//!   set silently, or [`Event::Restored`] for a motor that was degraded.
//!   η̂_j takes the estimate and the window restarts; a later change (or a
//!   first estimate that was off by more than `min_partial_fraction` of it,
//!   visibly above `partial_threshold`) is a second, smaller step from the
//!   new belief;
//! - **failure or degradation**: a full-range fit (fraction ≥ min_fraction)
//!   confirmed by the failures' path while its fraction still grows (by
//!   more than 0.15 over the `confirm` samples, as a step within the window
//!   does) is a complete failure, declared at once as before; one that has
//!   settled at a fraction leaving η̂ ≥ failed_threshold is handed to the
//!   partial streak instead. A step to η ≲ 0.3 is therefore declared
//!   *failed* (its fraction is still growing through 0.5 when confirmed;
//!   measured, seed = motor number: η ≤ 0.2 for every hexa and octo motor,
//!   η = 0.3 for 4 of 6 hexa and 5 of 8 octo motors), and a
//!   failed motor is commanded 0 by the controller, so it is not estimated
//!   again;
//! - **confidence** ([`Detector::effectiveness_confidence`]):
//!   `(1 − e_j)(1 − min(1, b_j/0.5))`, `e_j` the unexplained share of the
//!   fit that set η̂_j, `b_j = max(η̂_j min_partial_fraction,
//!   partial_threshold/|c_j|_w)` the largest change of η_j the detector could
//!   be missing now (`c_j` its nominal signature at its predicted input). A
//!   score, not a probability: 0.78 for every healthy hexa motor at hover,
//!   0.80 for a declared 0.6;
//! - **observable** ([`Detector::observable`]): a motor whose predicted input
//!   (its command if believed failed) is below [`OBSERVABLE_SHARE`] (10 %) of
//!   u_max leaves no trace: it is not fitted, its η̂ is held and its
//!   confidence is 0 (hexa with motor 1 failed holds motor 4 near u = 0).
//!
//! What a partial fit cannot tell apart: a weaker motor from a centre-of-mass
//! offset or a constant disturbance torque plus a thrust deficit that
//! happen to lie along that motor's column (3.40)–(3.41) — only the
//! direction of `ĉ_j` in the 4-d residual is seen, and a persistent
//! disturbance along it is taken for the motor; a loss smaller than
//! `max(min_partial_fraction, partial_threshold/|c_j|_w)` (≈ 10–15 % at
//! hover); a motor at u ≈ 0; and, as for failures, which of two motors
//! whose columns sum alike lost effectiveness together (only single-motor
//! partial changes are fitted). The partial signature has no rotor drag:
//! far from hover, where the drag is large and depends on η only through
//! the rotor speed, the partial fit is not checked.
//!
//! # Stuck motors
//!
//! A motor whose ESC ignores its command and holds a speed gives its
//! columns (3.40)–(3.41) times an input `u_s` that is not the predicted
//! `û_j`. The residual is then `g_j (u_s − û_j)`, `g_j` the motor's
//! believed thrust and moment per unit input (weighted): the same
//! direction as a partial loss, with the offset `δ_j = g_j·r/|g_j|²` in
//! place of a fraction. A loss of effectiveness only ever gives less than
//! predicted, so a stuck motor is declared only when it gives *more*:
//! `δ_j ≥ min_partial_fraction · max(ū_j, 0.1 u_max)`, at most
//! `max_unexplained` left, the same motor for `confirm_partial` samples
//! once the window lies wholly after the onset, and until the motor's lag
//! has settled (one window's mean `ū_j + δ_j` within 1 % of the one
//! before). The speed declared ([`Event::Stuck`]) is where the lag is
//! going, `ȳ₁ + (ȳ₁ − ȳ₀) ρ/(1 − ρ)`, `ȳ₀`, `ȳ₁` those two window means
//! and `ρ = e^{−N h/τ}`; from then on the prediction holds the motor there.
//! A motor stuck *below* its command is indistinguishable from a loss of
//! effectiveness while the command is steady and is declared degraded.

use multirotor_sim::sensors::{ImuSample, ImuSpec};
use multirotor_thesis::dynamics::{Dynamics, StateVector};
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::{Frame, MotorVector, MAX_MOTORS};
use multirotor_thesis::partial::PartialFaults;
use nalgebra::{Matrix2, Vector2, Vector3, Vector4};
use std::collections::VecDeque;

/// A confirmed fit whose fraction grew by more than this over its streak
/// is a loss still building up in the window, not a settled one.
const SETTLED_RISE: f64 = 0.15;
/// A motor whose predicted input is below this share of u_max is not
/// observable: its loss (or return) leaves no trace above the noise.
pub const OBSERVABLE_SHARE: f64 = 0.1;
/// A stuck motor's input has settled when one window's mean is within this
/// share of the one before.
const STUCK_SETTLED: f64 = 0.01;
/// The change of η a motor could hide at which its confidence is 0.
const CONFIDENCE_SPAN: f64 = 0.5;

/// Thresholds and window of the detector, validated by [`DetectorConfig::validate`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectorConfig {
    /// Samples in the residual window, N ≥ 2.
    pub window: usize,
    /// Weighted residual norm above which a fault is suspected.
    pub threshold: f64,
    /// Consecutive samples a candidate must stay the best before it is declared.
    pub confirm: usize,
    /// Smallest fitted fraction of a motor's effect that counts as lost (or back).
    pub min_fraction: f64,
    /// Largest plausible fitted fraction: a motor cannot lose much more than it gave.
    pub max_fraction: f64,
    /// Largest share of the residual norm a candidate may leave unexplained.
    pub max_unexplained: f64,
    /// Model floor added to the angular-acceleration noise (rad/s²).
    pub floor_angular: f64,
    /// Model floor added to the specific-force noise (m/s²).
    pub floor_force: f64,
    /// A motor whose estimated effectiveness η̂ is below this is declared
    /// degraded ([`Event::Degraded`]); at or above it, it counts as healthy.
    pub degraded_threshold: f64,
    /// A settled estimate below this is a complete failure ([`Event::Failed`]).
    pub failed_threshold: f64,
    /// Smallest fitted fraction of a motor's believed contribution that
    /// counts as a partial change (below `min_fraction`, the complete failures').
    pub min_partial_fraction: f64,
    /// Consecutive samples a partial fit must stay the best, once the window
    /// lies wholly after the onset, before it is declared (or refines η̂).
    pub confirm_partial: usize,
    /// Weighted residual norm above which partial fits are made (at most
    /// `threshold`; the long `confirm_partial` keeps noise and short
    /// disturbances out).
    pub partial_threshold: f64,
}

impl Default for DetectorConfig {
    fn default() -> Self {
        DetectorConfig {
            window: 10,
            threshold: 8.0,
            confirm: 4,
            min_fraction: 0.5,
            max_fraction: 1.5,
            max_unexplained: 0.4,
            floor_angular: 0.5,
            floor_force: 0.15,
            degraded_threshold: 0.85,
            failed_threshold: 0.15,
            min_partial_fraction: 0.1,
            confirm_partial: 40,
            partial_threshold: 4.0,
        }
    }
}

impl DetectorConfig {
    pub fn validate(&self) -> Result<(), ModelError> {
        let bad = |name: &str, reason: String| {
            Err(ModelError::InvalidParameter {
                name: name.into(),
                reason,
            })
        };
        if self.window < 2 || self.window > 10_000 {
            return bad(
                "window",
                format!("must be 2..=10000 samples, got {}", self.window),
            );
        }
        if self.confirm < 1 || self.confirm > 10_000 {
            return bad(
                "confirm",
                format!("must be 1..=10000 samples, got {}", self.confirm),
            );
        }
        if self.confirm_partial < 1 || self.confirm_partial > 10_000 {
            return bad(
                "confirm_partial",
                format!("must be 1..=10000 samples, got {}", self.confirm_partial),
            );
        }
        for (name, v) in [
            ("threshold", self.threshold),
            ("min_fraction", self.min_fraction),
            ("floor_angular", self.floor_angular),
            ("floor_force", self.floor_force),
        ] {
            if !(v.is_finite() && v > 0.0) {
                return bad(name, format!("must be positive and finite, got {v}"));
            }
        }
        if !(self.max_fraction.is_finite() && self.max_fraction > self.min_fraction) {
            return bad(
                "max_fraction",
                format!(
                    "must be finite and above min_fraction, got {}",
                    self.max_fraction
                ),
            );
        }
        if !(self.max_unexplained > 0.0 && self.max_unexplained < 1.0) {
            return bad(
                "max_unexplained",
                format!("must be in (0, 1), got {}", self.max_unexplained),
            );
        }
        if !(self.failed_threshold > 0.0 && self.failed_threshold < 1.0) {
            return bad(
                "failed_threshold",
                format!("must be in (0, 1), got {}", self.failed_threshold),
            );
        }
        if !(self.degraded_threshold > self.failed_threshold && self.degraded_threshold < 1.0) {
            return bad(
                "degraded_threshold",
                format!(
                    "must be in (failed_threshold, 1), got {}",
                    self.degraded_threshold
                ),
            );
        }
        if !(self.partial_threshold > 0.0 && self.partial_threshold <= self.threshold) {
            return bad(
                "partial_threshold",
                format!("must be in (0, threshold], got {}", self.partial_threshold),
            );
        }
        if !(self.min_partial_fraction > 0.0 && self.min_partial_fraction < self.min_fraction) {
            return bad(
                "min_partial_fraction",
                format!(
                    "must be in (0, min_fraction), got {}",
                    self.min_partial_fraction
                ),
            );
        }
        Ok(())
    }
}

/// A change of the detected set, or of a motor's estimated effectiveness.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Event {
    /// Motor (1-based) found failed.
    Failed(u8),
    /// Motor (1-based) found turning again, or a degraded one back at or
    /// above `degraded_threshold` (its estimate is 1 again).
    Restored(u8),
    /// Motor (1-based) found giving `effectiveness` ∈ [failed_threshold,
    /// degraded_threshold) of its thrust and moment: a first estimate, or a
    /// refinement of an earlier one.
    Degraded { motor: u8, effectiveness: f64 },
    /// Motor (1-based) found turning at `rpm` whatever it is commanded: it
    /// gives more than its command can (module docs, "Stuck motors").
    Stuck { motor: u8, rpm: f64 },
}

impl Event {
    /// The 1-based motor the event names.
    pub fn motor(&self) -> u8 {
        match *self {
            Event::Failed(m) | Event::Restored(m) => m,
            Event::Degraded { motor, .. } | Event::Stuck { motor, .. } => motor,
        }
    }
}

/// One motor (or pair) that could explain the residual.
#[derive(Debug, Clone, PartialEq)]
pub struct Candidate {
    /// 1-based motor numbers.
    pub motors: Vec<u8>,
    /// Fitted fraction lost (or regained) per motor.
    pub fractions: Vec<f64>,
    /// Share of the residual norm left unexplained, in [0, 1].
    pub unexplained: f64,
}

/// What one [`Detector::update`] found.
#[derive(Debug, Clone, PartialEq)]
pub struct Detection {
    /// Weighted residual (dimensionless): angular accelerations about body
    /// E1, E2, E3 and the specific force along E3.
    pub residual: [f64; 4],
    /// Its norm.
    pub residual_norm: f64,
    /// The best candidates, best first (empty below the threshold).
    pub candidates: Vec<Candidate>,
    /// 1 − the best candidate's unexplained share, 0 when none.
    pub confidence: f64,
    /// No single motor fits and two pairs fit equally well.
    pub ambiguous: bool,
    /// The detected fault set after this sample.
    pub detected: FaultSet,
    /// The change declared at this sample, if any.
    pub event: Option<Event>,
    /// The best single-motor partial fit (fraction in [min_partial_fraction,
    /// min_fraction) of the motor's believed contribution, or a negative one
    /// for a degraded motor giving more than believed), when the residual is
    /// above the threshold.
    pub partial: Option<Candidate>,
}

#[derive(Debug, Clone, Copy)]
struct Entry {
    gyro: Vector3<f64>,
    accel_z: f64,
    alpha_pred: Vector3<f64>,
    force_pred: f64,
    u: MotorVector,
    /// What each motor contributes to (angular acceleration, specific force
    /// along E3) at this sample: its column of `S_rot`, `S_tra` (3.40)–(3.41)
    /// times its input and its rotor's drag (`Î⁻¹`, `1/m` applied); the
    /// predicted input for a motor believed turning, the command for one
    /// believed failed.
    contrib: [Vector4<f64>; MAX_MOTORS],
    /// The thrust and moment part alone, scaled by the believed
    /// effectiveness: what a partial loss scales (the rotor still turns at
    /// √u, its drag stays); zero for a motor believed failed.
    motor_contrib: [Vector4<f64>; MAX_MOTORS],
}

/// A stuck-motor fit that has stayed the best (module docs, "Stuck motors").
#[derive(Debug, Clone)]
struct StuckStreak {
    motor: usize,
    count: usize,
    /// The input the motor gives, `ū_j + δ_j`, over the last 2N samples.
    inputs: VecDeque<f64>,
}

/// A partial fit that has stayed the best (module docs, "Partial faults").
#[derive(Debug, Clone, Copy)]
struct PartialStreak {
    motor: usize,
    count: usize,
    sum_fraction: f64,
    sum_unexplained: f64,
}

/// The detector (module docs).
#[derive(Debug, Clone)]
pub struct Detector {
    cfg: DetectorConfig,
    /// The healthy vehicle's model: signatures and predictions.
    healthy: Dynamics,
    detected: FaultSet,
    h: f64,
    u_model: MotorVector,
    window: VecDeque<Entry>,
    /// The candidate that stayed the best, for how many samples, and its
    /// fitted fractions (first motor) over the last `confirm` samples.
    streak: Option<(Vec<u8>, usize, VecDeque<f64>)>,
    partial_streak: Option<PartialStreak>,
    stuck_streak: Option<StuckStreak>,
    /// The input (rpm²) a motor declared stuck gives, whatever its command.
    stuck: [Option<f64>; MAX_MOTORS],
    /// Consecutive samples with the residual above the threshold.
    above: usize,
    /// Consecutive samples with the residual above `partial_threshold`.
    above_partial: usize,
    /// The believed effectiveness η̂ per motor: 1 healthy, 0 declared failed.
    eta: MotorVector,
    /// The unexplained share of the fit that last set η̂ (0: never fitted).
    eta_unexplained: MotorVector,
    /// The last clamped command (what a failed motor's return would show).
    cmd: MotorVector,
    /// The IMU's per-sample white noise (gyro rad/s, accel m/s²).
    noise: (f64, f64),
}

impl Detector {
    /// A detector for `frame` with an IMU of `imu`'s noise sampled every `h` s,
    /// starting from the motor inputs `u0`.
    pub fn new(
        frame: Frame,
        cfg: DetectorConfig,
        imu: &ImuSpec,
        h: f64,
        u0: MotorVector,
    ) -> Result<Self, ModelError> {
        cfg.validate()?;
        if !(h.is_finite() && h > 0.0) {
            return Err(ModelError::InvalidParameter {
                name: "sample period".into(),
                reason: format!("must be a positive finite time, got {h}"),
            });
        }
        let kind = frame.kind();
        let mut eta = MotorVector::zeros();
        for j in 0..frame.motors() {
            eta[j] = 1.0;
        }
        Ok(Detector {
            cfg,
            healthy: Dynamics::new(frame, FaultSet::none(kind))?,
            detected: FaultSet::none(kind),
            h,
            u_model: u0,
            window: VecDeque::with_capacity(cfg.window + 1),
            streak: None,
            partial_streak: None,
            stuck_streak: None,
            stuck: [None; MAX_MOTORS],
            above: 0,
            above_partial: 0,
            eta,
            eta_unexplained: MotorVector::zeros(),
            cmd: u0,
            noise: (
                imu.gyro_noise_density / h.sqrt(),
                imu.accel_noise_density / h.sqrt(),
            ),
        })
    }

    pub fn detected(&self) -> FaultSet {
        self.detected
    }

    /// Diagnosis: the last sample's predicted angular acceleration, specific
    /// force along E3 and predicted inputs (mid-period).
    #[doc(hidden)]
    pub fn last_prediction(&self) -> Option<(Vector3<f64>, f64, MotorVector)> {
        self.window
            .back()
            .map(|e| (e.alpha_pred, e.force_pred, e.u))
    }

    /// Diagnosis: the residual weights.
    #[doc(hidden)]
    pub fn residual_weights(&self) -> Vector4<f64> {
        self.weights()
    }

    /// Process one sample: the IMU, the state estimate (for the drag's
    /// airspeed) and the motor command in effect during the period that led to it.
    pub fn update(
        &mut self,
        imu: &ImuSample,
        estimate: &StateVector,
        u_cmd: &MotorVector,
    ) -> Result<Detection, ModelError> {
        for v in imu.gyro.iter().chain(&imu.accel).chain(estimate.iter()) {
            multirotor_thesis::error::finite("detector input", *v)?;
        }
        let frame = self.healthy.frame().clone();
        let p = frame.params();
        let n = frame.motors();
        // 1. the motors' lag on the commands in effect
        let mut target = MotorVector::zeros();
        let mut cmd = MotorVector::zeros();
        for j in 0..n {
            let c = if u_cmd[j].is_finite() {
                u_cmd[j]
            } else {
                p.u_min
            };
            cmd[j] = c.clamp(p.u_min, p.u_max);
            if !self.detected.is_failed(j) {
                target[j] = self.stuck[j].unwrap_or(cmd[j]);
            }
        }
        self.cmd = cmd;
        let tau = p.motor_time_constant;
        let u_start = self.u_model;
        self.u_model = if tau > 0.0 {
            target + (u_start - target) * (-self.h / tau).exp()
        } else {
            target
        };
        let u_mid = if tau > 0.0 {
            target + (u_start - target) * (-0.5 * self.h / tau).exp()
        } else {
            target
        };
        // 2. the prediction at this sample
        let omega = Vector3::from(imu.gyro);
        let inertia = frame.inertia();
        let mut s = *estimate;
        // the drag sees the estimated airspeed and the gyro's rates
        let rates = multirotor_thesis::kinematics::body_rate_matrix(s[1], s[2])
            .try_inverse()
            .map(|inv| inv * omega);
        if let Some(r) = rates.filter(|r| r.iter().all(|v| v.is_finite())) {
            s[3] = r[0];
            s[4] = r[1];
            s[5] = r[2];
        }
        let aero = self.healthy.aero_wrench(&s, &u_mid).unwrap_or_default();
        // each motor's part: thrust and moment, and its rotor's drag, which
        // at high body rates (hubs moving at |Ω × r_i|) is of the order of the thrust
        let (v_b, omega_s) = self.healthy.body_airspeed_and_rates(&s);
        let rotor_mid = self.healthy.rotor_rad_s(&u_mid);
        let rotor_cmd = self.healthy.rotor_rad_s(&cmd);
        // what the motors give as believed: η̂_j u_j (a failed motor's η̂ is 0
        // and its predicted input 0 too)
        let u_eff = u_mid.component_mul(&self.eta);
        let mut contrib = [Vector4::zeros(); MAX_MOTORS];
        let mut motor_contrib = [Vector4::zeros(); MAX_MOTORS];
        for (j, c) in contrib.iter_mut().enumerate().take(n) {
            let failed = self.detected.is_failed(j);
            let (uj, wj) = if failed {
                (cmd[j], rotor_cmd[j])
            } else {
                (u_eff[j], rotor_mid[j])
            };
            let col = self.healthy.s_rot().column(j);
            let mut torque = Vector3::new(col[0], col[1], col[2]) * uj;
            let mut force = self.healthy.thrust_row()[j] * uj;
            if !failed {
                let a = torque.component_div(&inertia);
                motor_contrib[j] = Vector4::new(a[0], a[1], a[2], force / p.mass);
            }
            if let Some(d) = self.healthy.drag() {
                let r = d.rotor_wrench(j, &v_b, &omega_s, wj);
                torque += r.torque;
                force += r.force[2];
            }
            let a = torque.component_div(&inertia);
            *c = Vector4::new(a[0], a[1], a[2], force / p.mass);
        }
        let tau_b = self.healthy.s_rot() * u_eff + aero.torque;
        let gyro_term = omega.cross(&inertia.component_mul(&omega));
        let alpha_pred = (tau_b - gyro_term).component_div(&inertia);
        let force_pred = (self.healthy.thrust_row().dot(&u_eff) + aero.force[2]) / p.mass;
        if self.window.len() > self.cfg.window {
            self.window.pop_front();
        }
        self.window.push_back(Entry {
            gyro: omega,
            accel_z: imu.accel[2],
            alpha_pred,
            force_pred,
            u: u_mid,
            contrib,
            motor_contrib,
        });
        let mut out = Detection {
            residual: [0.0; 4],
            residual_norm: 0.0,
            candidates: Vec::new(),
            confidence: 0.0,
            ambiguous: false,
            detected: self.detected,
            event: None,
            partial: None,
        };
        if self.window.len() <= self.cfg.window {
            return Ok(out);
        }
        // 3. the windowed residual (the first entry only gives Ω_{k−N})
        let nw = self.cfg.window as f64;
        let first = self.window[0];
        let last = self.window[self.cfg.window];
        let recent = || self.window.iter().skip(1);
        let alpha_meas = (last.gyro - first.gyro) / (nw * self.h);
        let alpha_mean = recent().map(|e| e.alpha_pred).sum::<Vector3<f64>>() / nw;
        let force_meas = recent().map(|e| e.accel_z).sum::<f64>() / nw;
        let force_mean = recent().map(|e| e.force_pred).sum::<f64>() / nw;
        let raw = Vector4::new(
            alpha_meas[0] - alpha_mean[0],
            alpha_meas[1] - alpha_mean[1],
            alpha_meas[2] - alpha_mean[2],
            force_meas - force_mean,
        );
        let w = self.weights();
        let r = raw.component_mul(&w);
        out.residual = r.into();
        out.residual_norm = r.norm();
        if out.residual_norm < self.cfg.partial_threshold {
            self.streak = None;
            self.partial_streak = None;
            self.stuck_streak = None;
            self.above = 0;
            self.above_partial = 0;
            return Ok(out);
        }
        self.above_partial += 1;
        // 4b. the best partial change of a single motor (module docs, "Partial faults")
        let partial = self.partial_fit(&r, out.residual_norm, &w);
        out.partial = partial.clone();
        // 4c. a motor giving more than its command can: stuck
        if self.stuck_step(&r, out.residual_norm, &w, &mut out)? {
            return Ok(out);
        }
        if out.residual_norm < self.cfg.threshold {
            self.streak = None;
            self.above = 0;
            self.partial_step(partial.as_ref(), &mut out)?;
            return Ok(out);
        }
        self.above += 1;
        // 4. which motors explain it
        let signature = |j: usize| -> Vector4<f64> {
            let c = self
                .window
                .iter()
                .skip(1)
                .map(|e| e.contrib[j])
                .sum::<Vector4<f64>>()
                / nw;
            // a loss lowers what the motor gave; a return adds what it is commanded
            let s = if self.detected.is_failed(j) { c } else { -c };
            s.component_mul(&w)
        };
        let sigs: Vec<Vector4<f64>> = (0..n).map(signature).collect();
        let rn = out.residual_norm;
        let mut cands = Vec::new();
        // a single motor whose loss explains the residual but not yet by
        // min_fraction: a step within the window that is still building up
        let mut building = false;
        for (j, sj) in sigs.iter().enumerate() {
            let ss = sj.norm_squared();
            if ss < 1e-12 * rn * rn {
                continue; // no trace: the motor gave (or is asked for) nothing
            }
            let a = sj.dot(&r) / ss;
            let e = (r - sj * a).norm() / rn;
            if a > 0.0 && a < self.cfg.min_fraction && e <= self.cfg.max_unexplained {
                building = true;
            }
            if !(self.cfg.min_fraction..=self.cfg.max_fraction).contains(&a) {
                continue;
            }
            cands.push(Candidate {
                motors: vec![j as u8 + 1],
                fractions: vec![a],
                unexplained: e,
            });
        }
        let single_ok = cands
            .iter()
            .any(|c| c.unexplained <= self.cfg.max_unexplained);
        // pairs only when no single motor explains the residual, nor one whose
        // loss is still building up within the first window after the onset
        let settling = building && self.above < self.cfg.window;
        if !single_ok && !settling {
            // pairs fail at once; a pair is never a return
            let healthy: Vec<usize> = (0..n).filter(|&j| !self.detected.is_failed(j)).collect();
            for (x, &j) in healthy.iter().enumerate() {
                for &k in &healthy[x + 1..] {
                    let (a, b) = (sigs[j], sigs[k]);
                    let m = Matrix2::new(a.dot(&a), a.dot(&b), a.dot(&b), b.dot(&b));
                    let Some(inv) = m.try_inverse() else { continue };
                    let f = inv * Vector2::new(a.dot(&r), b.dot(&r));
                    let range = self.cfg.min_fraction..=self.cfg.max_fraction;
                    if !(range.contains(&f[0]) && range.contains(&f[1])) {
                        continue;
                    }
                    let e = (r - a * f[0] - b * f[1]).norm() / rn;
                    cands.push(Candidate {
                        motors: vec![j as u8 + 1, k as u8 + 1],
                        fractions: vec![f[0], f[1]],
                        unexplained: e,
                    });
                }
            }
        }
        cands.sort_by(|a, b| a.unexplained.total_cmp(&b.unexplained));
        cands.truncate(4);
        let best = cands
            .first()
            .filter(|c| c.unexplained <= self.cfg.max_unexplained)
            .cloned();
        if let (Some(b), Some(second)) = (&best, cands.get(1)) {
            out.ambiguous = b.motors.len() > 1
                && second.unexplained <= self.cfg.max_unexplained
                && second.unexplained - b.unexplained < 0.05;
        }
        out.confidence = best.as_ref().map_or(0.0, |b| 1.0 - b.unexplained);
        out.candidates = cands;
        // a partial change of one motor that explains the residual better
        // than the pair found is not taken for the pair
        let pair_beaten = matches!(
            (&best, &partial),
            (Some(b), Some(q)) if b.motors.len() > 1 && q.unexplained < b.unexplained
        );
        // 5. confirm
        let Some(best) = best.filter(|_| !out.ambiguous && !pair_beaten) else {
            self.streak = None;
            self.partial_step(partial.as_ref(), &mut out)?;
            return Ok(out);
        };
        let fraction = best.fractions[0];
        let (count, mut recent_fractions) = match self.streak.take() {
            Some((m, c, f)) if m == best.motors => (c + 1, f),
            _ => (1, VecDeque::with_capacity(self.cfg.confirm + 1)),
        };
        recent_fractions.push_back(fraction);
        if recent_fractions.len() > self.cfg.confirm {
            recent_fractions.pop_front();
        }
        let rise = fraction - recent_fractions.front().copied().unwrap_or(fraction);
        self.streak = Some((best.motors.clone(), count, recent_fractions));
        // the same single motor's partial fit goes on counting meanwhile
        let same_motor = |q: &&Candidate| best.motors.len() == 1 && q.motors == best.motors;
        let partial_same = partial.as_ref().filter(same_motor);
        if count < self.cfg.confirm {
            match partial_same {
                Some(q) => self.partial_step(Some(q), &mut out)?,
                None => self.partial_streak = None,
            }
            return Ok(out);
        }
        {
            let j = best.motors[0] as usize - 1;
            // a single loss whose fit has settled (no longer growing as a
            // loss within the window does) and leaves an effectiveness above
            // failed_threshold is a degradation: estimated over the partial
            // streak, not declared failed
            let estimate = self.eta[j] * (1.0 - fraction);
            let settled = rise <= SETTLED_RISE
                && best.motors.len() == 1
                && !self.detected.is_failed(j)
                && partial_same.is_some();
            if settled && estimate >= self.cfg.failed_threshold {
                self.partial_step(partial_same, &mut out)?;
                return Ok(out);
            }
            let mut list: Vec<u32> = self
                .detected
                .failed_motors()
                .iter()
                .map(|&m| u32::from(m))
                .collect();
            if self.detected.is_failed(j) {
                list.retain(|&m| m as usize != j + 1);
                out.event = Some(Event::Restored(j as u8 + 1));
                // it turns from where the command leaves it
                self.u_model[j] = 0.0;
                self.eta[j] = 1.0;
                self.eta_unexplained[j] = best.unexplained;
            } else {
                list.extend(best.motors.iter().map(|&m| u32::from(m)));
                out.event = Some(Event::Failed(j as u8 + 1));
                for &m in &best.motors {
                    self.u_model[m as usize - 1] = 0.0;
                    self.eta[m as usize - 1] = 0.0;
                    self.eta_unexplained[m as usize - 1] = best.unexplained;
                }
            }
            self.detected = FaultSet::from_list(frame.kind(), &list)?;
            out.detected = self.detected;
            self.restart();
        }
        Ok(out)
    }

    /// After a declaration: a new window on the new belief.
    fn restart(&mut self) {
        self.window.clear();
        self.streak = None;
        self.partial_streak = None;
        self.stuck_streak = None;
        self.above = 0;
        self.above_partial = 0;
    }

    /// Steps 4c and 5c (module docs, "Stuck motors"): the best single motor
    /// believed turning, healthy and not stuck, whose input offset `δ_j`
    /// (the residual fitted by its believed thrust-and-moment column per unit
    /// input `g_j`, `δ_j = g_j·r/|g_j|²`) leaves at most `max_unexplained`
    /// and is positive by at least `min_partial_fraction` of
    /// `max(ū_j, OBSERVABLE_SHARE u_max)`: more than its command can give,
    /// which no loss of effectiveness does. The same motor for
    /// `confirm_partial` samples once the window lies wholly after the
    /// onset is declared stuck at the mean `ū_j + δ_j`. True if declared.
    fn stuck_step(
        &mut self,
        r: &Vector4<f64>,
        rn: f64,
        w: &Vector4<f64>,
        out: &mut Detection,
    ) -> Result<bool, ModelError> {
        let frame = self.healthy.frame();
        let p = frame.params();
        let inertia = frame.inertia();
        let nw = self.cfg.window as f64;
        let mut best: Option<(usize, f64, f64)> = None;
        for j in 0..frame.motors() {
            if self.detected.is_failed(j)
                || self.stuck[j].is_some()
                || self.eta[j] < self.cfg.degraded_threshold
            {
                continue;
            }
            let col = frame.s_rot().column(j);
            let g = Vector4::new(
                col[0] / inertia[0],
                col[1] / inertia[1],
                col[2] / inertia[2],
                frame.s_tra()[(2, j)] / p.mass,
            ) * self.eta[j];
            let g = g.component_mul(w);
            let gg = g.norm_squared();
            if gg < 1e-300 {
                continue;
            }
            let delta = g.dot(r) / gg;
            let e = (r - g * delta).norm() / rn;
            let u_mean = self.window.iter().skip(1).map(|x| x.u[j]).sum::<f64>() / nw;
            let least = self.cfg.min_partial_fraction * u_mean.max(OBSERVABLE_SHARE * p.u_max);
            if e > self.cfg.max_unexplained || delta < least {
                continue;
            }
            if best.is_none_or(|(_, _, be)| e < be) {
                best = Some((j, u_mean + delta, e));
            }
        }
        let Some((j, input, _)) = best.filter(|_| self.above_partial >= self.cfg.window) else {
            self.stuck_streak = None;
            return Ok(false);
        };
        let n = self.cfg.window;
        let mut st = match self.stuck_streak.take() {
            Some(s) if s.motor == j => StuckStreak {
                count: s.count + 1,
                ..s
            },
            _ => StuckStreak {
                motor: j,
                count: 1,
                inputs: VecDeque::with_capacity(2 * n + 1),
            },
        };
        st.inputs.push_back(input);
        if st.inputs.len() > 2 * n {
            st.inputs.pop_front();
        }
        // the motor follows its lag to where it is stuck: declared once the
        // last window's mean input is within 1 % of the one before
        let last = st.inputs.iter().skip(n).sum::<f64>() / n as f64;
        let before = st.inputs.iter().take(n).sum::<f64>() / n as f64;
        let settled = st.inputs.len() == 2 * n && (last - before).abs() <= STUCK_SETTLED * last;
        let count = st.count;
        self.stuck_streak = Some(st);
        if count < self.cfg.confirm_partial || !settled {
            return Ok(false);
        }
        // where the lag is going: window means of u_s + (u_0 − u_s) e^{−t/τ}
        // are ρ = e^{−N h/τ} apart in their distance to u_s
        let tau = p.motor_time_constant;
        let u_stuck = if tau > 0.0 {
            let rho = (-(n as f64) * self.h / tau).exp();
            last + (last - before) * rho / (1.0 - rho)
        } else {
            last
        }
        .clamp(p.u_min, p.u_max);
        self.stuck[j] = Some(u_stuck);
        self.u_model[j] = last.clamp(p.u_min, p.u_max);
        out.event = Some(Event::Stuck {
            motor: j as u8 + 1,
            rpm: u_stuck.max(0.0).sqrt(),
        });
        self.restart();
        Ok(true)
    }

    /// Per motor, the input (rpm²) it was declared stuck at, if any.
    pub fn stuck(&self) -> [Option<f64>; MAX_MOTORS] {
        self.stuck
    }

    /// What the detector has declared beyond its fault set, as the
    /// controller takes it (and `detected_fault_set` carries it): every motor
    /// believed turning with η̂ < 1 degraded, every motor declared stuck at
    /// its speed. A set [`PartialFaults::new`] refuses (it cannot, from a
    /// valid detector) is taken as none.
    pub fn declared_partial(&self) -> PartialFaults {
        let frame = self.healthy.frame();
        let detected = self.detected();
        let eta = self.effectiveness();
        let mut degraded = Vec::new();
        let mut stuck_rpm = Vec::new();
        for j in (0..frame.motors()).filter(|&j| !detected.is_failed(j)) {
            let m = j as u32 + 1;
            if let Some(u) = self.stuck[j] {
                stuck_rpm.push((m, u.max(0.0).sqrt()));
            } else if eta[j] > 0.0 && eta[j] < 1.0 {
                degraded.push((m, eta[j]));
            }
        }
        PartialFaults::new(frame, &detected, &degraded, &stuck_rpm)
            .unwrap_or_else(|_| PartialFaults::none())
    }

    /// Step 5b on this sample's partial fit, or its absence.
    fn partial_step(
        &mut self,
        q: Option<&Candidate>,
        out: &mut Detection,
    ) -> Result<(), ModelError> {
        match q {
            Some(q) => self.confirm_partial(q, out),
            None => {
                self.partial_streak = None;
                Ok(())
            }
        }
    }

    /// The believed effectiveness η̂ per motor (module docs, "Partial
    /// faults"): 1 healthy, the declared estimate for a degraded motor, 0
    /// for one declared failed and for absent motors. An unobservable
    /// motor's ([`Detector::observable`]) is its last estimate, held.
    pub fn effectiveness(&self) -> MotorVector {
        self.eta
    }

    /// How far η̂ is to be trusted, in [0, 1] per motor (module docs):
    /// `(1 − e_j)(1 − min(1, b_j / 0.5))`, `e_j` the unexplained share of the
    /// fit that last set η̂_j (0 if none), `b_j` the largest change of η_j
    /// the detector could be missing now, `max(η̂_j min_partial_fraction,
    /// partial_threshold / |c_j|_w)` with `|c_j|_w` the weighted norm of the motor's
    /// nominal signature at its predicted input (its command if believed
    /// failed). 0 for an unobservable or absent motor. A heuristic score,
    /// not a probability.
    pub fn effectiveness_confidence(&self) -> MotorVector {
        let mut c = MotorVector::zeros();
        for j in 0..self.healthy.frame().motors() {
            if !self.is_observable(j) {
                continue;
            }
            let size = self.signature_norm(j, self.input_seen(j));
            let unseen = if size > 0.0 {
                (self.eta[j] * self.cfg.min_partial_fraction).max(self.cfg.partial_threshold / size)
            } else {
                f64::INFINITY
            };
            c[j] = (1.0 - self.eta_unexplained[j]) * (1.0 - (unseen / CONFIDENCE_SPAN).min(1.0));
        }
        c
    }

    /// Per motor (0-based, the frame's motors): does its loss (or return)
    /// leave a trace, i.e. is its predicted input (its command if believed
    /// failed) at least [`OBSERVABLE_SHARE`] of u_max? An unobservable
    /// motor is not estimated: its η̂ is held and its confidence is 0.
    pub fn observable(&self) -> Vec<bool> {
        (0..self.healthy.frame().motors())
            .map(|j| self.is_observable(j))
            .collect()
    }

    fn input_seen(&self, j: usize) -> f64 {
        if self.detected.is_failed(j) {
            self.cmd[j]
        } else {
            self.u_model[j]
        }
    }

    fn is_observable(&self, j: usize) -> bool {
        j < self.healthy.frame().motors()
            && self.input_seen(j) >= OBSERVABLE_SHARE * self.healthy.frame().params().u_max
    }

    /// The weighted norm of motor `j`'s nominal thrust-and-moment signature
    /// (its columns of (3.40)–(3.41), `Î⁻¹`, `1/m`) at input `u`.
    fn signature_norm(&self, j: usize, u: f64) -> f64 {
        let frame = self.healthy.frame();
        let inertia = frame.inertia();
        let col = frame.s_rot().column(j);
        let c = Vector4::new(
            col[0] / inertia[0],
            col[1] / inertia[1],
            col[2] / inertia[2],
            frame.s_tra()[(2, j)] / frame.params().mass,
        ) * u;
        c.component_mul(&self.weights()).norm()
    }

    /// Step 4b: the best single-motor partial fit of the residual `r`
    /// (weighted, norm `rn`): `−a_j ĉ_j` with `ĉ_j` the window mean of the
    /// motor's believed thrust and moment (`motor_contrib`), `a_j` in
    /// `[min_partial_fraction, min_fraction)` (a partial loss), or `a_j ≤
    /// −min_partial_fraction` for a degraded motor (it gives more than
    /// believed), leaving at most `max_unexplained`. Observable motors
    /// believed turning only.
    fn partial_fit(&self, r: &Vector4<f64>, rn: f64, w: &Vector4<f64>) -> Option<Candidate> {
        let nw = self.cfg.window as f64;
        let mut best: Option<Candidate> = None;
        for j in 0..self.healthy.frame().motors() {
            if self.detected.is_failed(j) || !self.is_observable(j) {
                continue;
            }
            let c = self
                .window
                .iter()
                .skip(1)
                .map(|e| e.motor_contrib[j])
                .sum::<Vector4<f64>>()
                / nw;
            let s = (-c).component_mul(w);
            let ss = s.norm_squared();
            if ss < 1e-12 * rn * rn {
                continue;
            }
            let a = s.dot(r) / ss;
            let e = (r - s * a).norm() / rn;
            let loss = (self.cfg.min_partial_fraction..=self.cfg.max_fraction).contains(&a);
            let gain = self.eta[j] < 1.0
                && (-self.cfg.max_fraction..=-self.cfg.min_partial_fraction).contains(&a);
            if !(loss || gain) || e > self.cfg.max_unexplained {
                continue;
            }
            if best.as_ref().is_none_or(|b| e < b.unexplained) {
                best = Some(Candidate {
                    motors: vec![j as u8 + 1],
                    fractions: vec![a],
                    unexplained: e,
                });
            }
        }
        best
    }

    /// Step 5b: a partial fit `q` confirmed once the window lies wholly
    /// after the onset (`above ≥ window`, the fraction no longer building
    /// up) and it stayed the best for `confirm_partial` samples; the
    /// estimate is `η̂_j (1 − ā)`, ā the mean fraction over the streak.
    fn confirm_partial(&mut self, q: &Candidate, out: &mut Detection) -> Result<(), ModelError> {
        if self.above_partial < self.cfg.window {
            self.partial_streak = None;
            return Ok(());
        }
        let j = q.motors[0] as usize - 1;
        let (a, e) = (q.fractions[0], q.unexplained);
        let st = match self.partial_streak {
            Some(s) if s.motor == j => PartialStreak {
                count: s.count + 1,
                sum_fraction: s.sum_fraction + a,
                sum_unexplained: s.sum_unexplained + e,
                ..s
            },
            _ => PartialStreak {
                motor: j,
                count: 1,
                sum_fraction: a,
                sum_unexplained: e,
            },
        };
        self.partial_streak = Some(st);
        if st.count < self.cfg.confirm_partial {
            return Ok(());
        }
        let k = st.count as f64;
        let estimate = (self.eta[j] * (1.0 - st.sum_fraction / k)).clamp(0.0, 1.0);
        self.declare_effectiveness(j, estimate, st.sum_unexplained / k, out)
    }

    /// Take `estimate` as motor `j`'s effectiveness: below failed_threshold
    /// it is failed; below degraded_threshold degraded (declared, also when
    /// refined); at or above it healthy again (declared back if it had been
    /// degraded, else a silent refinement). The window restarts.
    fn declare_effectiveness(
        &mut self,
        j: usize,
        estimate: f64,
        unexplained: f64,
        out: &mut Detection,
    ) -> Result<(), ModelError> {
        let motor = j as u8 + 1;
        let was_degraded = self.eta[j] < self.cfg.degraded_threshold;
        if estimate < self.cfg.failed_threshold {
            let mut list: Vec<u32> = self
                .detected
                .failed_motors()
                .iter()
                .map(|&m| u32::from(m))
                .collect();
            list.push(u32::from(motor));
            self.detected = FaultSet::from_list(self.healthy.frame().kind(), &list)?;
            self.u_model[j] = 0.0;
            self.eta[j] = 0.0;
            out.event = Some(Event::Failed(motor));
        } else {
            self.eta[j] = estimate;
            if estimate < self.cfg.degraded_threshold {
                out.event = Some(Event::Degraded {
                    motor,
                    effectiveness: estimate,
                });
            } else if was_degraded {
                out.event = Some(Event::Restored(motor));
            }
        }
        self.eta_unexplained[j] = unexplained;
        out.detected = self.detected;
        self.restart();
        Ok(())
    }

    /// How visible the loss of motor `j` (0-based) would be now: the weighted
    /// norm of its signature at the predicted input, over the threshold; below
    /// 1 its loss leaves no trace the detector can see.
    pub fn visibility(&self, j: usize) -> f64 {
        let frame = self.healthy.frame();
        if j >= frame.motors() {
            return 0.0;
        }
        let inertia = frame.inertia();
        let col = frame.s_rot().column(j);
        let c = Vector4::new(
            col[0] / inertia[0],
            col[1] / inertia[1],
            col[2] / inertia[2],
            frame.s_tra()[(2, j)] / frame.params().mass,
        ) * self.u_model[j];
        c.component_mul(&self.weights()).norm() / self.cfg.threshold
    }

    /// Per-component weights 1/σ: the gyro's white noise differenced over the
    /// window, the accelerometer's averaged over it, each with its model floor.
    fn weights(&self) -> Vector4<f64> {
        let (sg, sa) = self.noise;
        let nw = self.cfg.window as f64;
        let s_alpha = (2.0f64).sqrt() * sg / (nw * self.h);
        let s_force = sa / nw.sqrt();
        let wa = 1.0 / (s_alpha.hypot(self.cfg.floor_angular));
        let wf = 1.0 / (s_force.hypot(self.cfg.floor_force));
        Vector4::new(wa, wa, wa, wf)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn field_of(cfg: DetectorConfig) -> Option<String> {
        match cfg.validate() {
            Err(ModelError::InvalidParameter { name, .. }) => Some(name),
            _ => None,
        }
    }

    #[test]
    fn the_partial_fault_settings_are_validated_by_name() {
        let d = DetectorConfig::default();
        assert_eq!(field_of(d), None);
        let cases = [
            (
                DetectorConfig {
                    degraded_threshold: 1.0,
                    ..d
                },
                "degraded_threshold",
            ),
            (
                DetectorConfig {
                    degraded_threshold: 0.1,
                    ..d
                },
                "degraded_threshold",
            ),
            (
                DetectorConfig {
                    failed_threshold: 0.0,
                    ..d
                },
                "failed_threshold",
            ),
            (
                DetectorConfig {
                    failed_threshold: f64::NAN,
                    ..d
                },
                "failed_threshold",
            ),
            (
                DetectorConfig {
                    min_partial_fraction: 0.0,
                    ..d
                },
                "min_partial_fraction",
            ),
            (
                DetectorConfig {
                    min_partial_fraction: 0.5,
                    ..d
                },
                "min_partial_fraction",
            ),
            (
                DetectorConfig {
                    confirm_partial: 0,
                    ..d
                },
                "confirm_partial",
            ),
            (
                DetectorConfig {
                    partial_threshold: 9.0,
                    ..d
                },
                "partial_threshold",
            ),
            (
                DetectorConfig {
                    partial_threshold: -1.0,
                    ..d
                },
                "partial_threshold",
            ),
        ];
        for (cfg, name) in cases {
            assert_eq!(field_of(cfg).as_deref(), Some(name), "{cfg:?}");
        }
    }

    #[test]
    fn a_new_detector_believes_every_motor_whole_and_observes_them_at_hover() {
        let frame = Frame::physical(multirotor_thesis::frame::FrameKind::Hexa);
        let mut hover = MotorVector::zeros();
        for j in 0..6 {
            hover[j] = frame.hover_u();
        }
        let det = Detector::new(
            frame,
            DetectorConfig::default(),
            &ImuSpec::bmi088(),
            1e-3,
            hover,
        )
        .unwrap();
        assert_eq!(&det.effectiveness().as_slice()[..6], &[1.0; 6]);
        assert_eq!(det.effectiveness().as_slice()[6..].iter().sum::<f64>(), 0.0);
        assert_eq!(det.observable(), vec![true; 6]);
        let c = det.effectiveness_confidence();
        assert!(c.iter().take(6).all(|&c| c > 0.5 && c < 1.0), "{c:?}");
        let idle = Detector::new(
            Frame::physical(multirotor_thesis::frame::FrameKind::Hexa),
            DetectorConfig::default(),
            &ImuSpec::bmi088(),
            1e-3,
            MotorVector::zeros(),
        )
        .unwrap();
        assert_eq!(idle.observable(), vec![false; 6]);
        assert_eq!(idle.effectiveness_confidence(), MotorVector::zeros());
    }
}
