//! Upsets flown through the closed loop: the harness half of the upset
//! recovery (docs/recovery.md). The law itself, [`multirotor_control::recovery`], sees the
//! vehicle only through an `Upset` (of a simulated plant:
//! [`crate::integrate::Plant::upset`]); [`fly_upset`] flies a whole upset
//! with [`crate::scenario::run`].

use serde::{Deserialize, Serialize};

use crate::chart::tilt_of;
use crate::scenario::{run, Scenario, StabilizerConfig};
use multirotor_control::recovery::RecoveryConfig;
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::Frame;

/// One upset flown from rest-in-the-air ([`fly_upset`]).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct UpsetOutcome {
    /// From this time (s) on the thrust axis stays within `level` of the
    /// vertical to the end of the run; None if it is not level at the end.
    pub level_at: Option<f64>,
    /// Tilt at the end (rad).
    pub final_tilt: f64,
    /// Start altitude less the lowest altitude (m).
    pub altitude_loss: f64,
    /// Altitude at the end less the start altitude (m).
    pub final_altitude_change: f64,
    /// Time flown by the recovery law (s).
    pub recovery_time: f64,
    /// It reached the ground.
    pub touched_ground: bool,
    /// Largest |r| (yaw body rate) seen (rad/s).
    pub max_yaw_rate: f64,
}

/// Fly the stabilized vehicle (default stabilizer and recovery, the physical
/// model: drag, motor lag, the ground) from `altitude` m, at the hover
/// operating point offset by the angles `x0 = (δψ, δθ, δφ)` (any angles),
/// with body rates `omega0`, for `duration` s in steps of `step` s; "level"
/// is a tilt below `level` rad. `recovery`: None flies Theorem 8's law alone.
#[allow(clippy::too_many_arguments)]
pub fn fly_upset(
    recovery: Option<RecoveryConfig>,
    frame: &Frame,
    faults: FaultSet,
    x0: [f64; 3],
    omega0: [f64; 3],
    altitude: f64,
    duration: f64,
    step: f64,
    level: f64,
) -> Result<UpsetOutcome, ModelError> {
    let mut sc = Scenario::new(frame.clone(), faults);
    sc.initial_offset = x0;
    sc.initial_body_rates = omega0;
    sc.initial_position = [0.0, 0.0, altitude];
    sc.duration = duration;
    sc.step = step;
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.recovery = recovery;
    let mut level_at = Some(0.0);
    let mut min_z = altitude;
    let mut last_tilt = 0.0;
    let mut last_z = altitude;
    let mut max_yaw: f64 = 0.0;
    let mut ground = false;
    let r = run(&sc, |smp| {
        let b = smp.plant.rotation();
        let tilt = tilt_of(&b);
        if tilt >= level {
            level_at = None;
        } else if level_at.is_none() {
            level_at = Some(smp.t);
        }
        let z = smp.plant.state_vector()[8];
        min_z = min_z.min(z);
        last_tilt = tilt;
        last_z = z;
        max_yaw = max_yaw.max(smp.plant.body_rates()[2].abs());
        ground |= smp.plant.on_ground() || smp.plant.last_touchdown().is_some();
    })?;
    Ok(UpsetOutcome {
        level_at,
        final_tilt: last_tilt,
        altitude_loss: altitude - min_z,
        final_altitude_change: last_z - altitude,
        recovery_time: r.recovery_steps as f64 * step,
        touched_ground: ground,
        max_yaw_rate: max_yaw,
    })
}
