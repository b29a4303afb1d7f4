//! How much loss of effectiveness a vehicle tolerates (beyond the thesis;
//! docs/partial_faults.md): for a fault set the map holds and one more motor
//! j degraded to η_j, the smallest η_j at which the vehicle still holds,
//! in each class: keeping yaw (type I, a static operating point) and at all
//! (type II: yaw given up, spinning at ψ̇* where the drag balances it, or
//! static when nothing turns it).
//!
//! "Holds" is the verdict the map flies by ([`crate::sweep::verdict`]): the
//! allocation with the known partial fault ([`multirotor_thesis::partial::allocate`],
//! the operating-point LP of [`multirotor_thesis::tilt_margin`] where the
//! thesis's rule does not apply) is realizable within the motor limits and
//! its law neither lands (a tilt direction out of reach, nothing spinning)
//! nor fails to be designed. With η_j known, the degraded motor's column of
//! `S_rot`, `S_tra` (3.32)–(3.41) is scaled, so the question is whether the
//! remaining motors can hold the flight state when motor j gives at most
//! `η_j u_max` of input's worth: the set of such η_j is an interval up to 1
//! (what holds at η holds with more), found by bisection.
//!
//! Each entry is confirmed by two flights (the map's [`crate::sweep::fly`],
//! the partial fault known from the start): just above the bound the flight
//! holds in its class; just below it does not (a type I bound: the flight
//! is not held with yaw; a bound of holding at all: not held).

use serde::{Deserialize, Serialize};

use crate::sweep::{fly, verdict, Class, Disturbance, Flight, Outcome, SweepConfig};
use multirotor_thesis::allocation::FaultType;
use multirotor_thesis::error::ModelError;
use multirotor_thesis::fault::FaultSet;
use multirotor_thesis::frame::Frame;
use multirotor_thesis::partial::PartialFaults;

/// How a fault set with one motor degraded is flown.
#[derive(Debug, Clone, Copy, PartialEq, Eq, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Level {
    /// Not held: lands, falls, or no law.
    NotHeld,
    /// Held with yaw given up (type II, spinning or static).
    Held,
    /// Held keeping yaw (type I).
    TypeI,
}

/// One row of the tolerance table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Entry {
    pub frame: String,
    pub fault_set: String,
    /// The degraded motor (1-based).
    pub motor: u8,
    /// Smallest η keeping type I (0: held with the motor failed too); None:
    /// not even at η = 1.
    pub type_i: Option<f64>,
    /// Smallest η that holds at all; None: not even at η = 1.
    pub held: Option<f64>,
    /// The confirming flights: (η, what the bound says, what the flight did, agrees).
    pub flights: Vec<Check>,
}

/// A confirming flight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Check {
    pub effectiveness: f64,
    /// The level the bound predicts at this η.
    pub expected: Level,
    pub outcome: Outcome,
    pub fault_type: String,
    pub agrees: bool,
}

fn flight(
    frame: &Frame,
    fault_set: FaultSet,
    motor: usize,
    eta: f64,
) -> Result<Flight, ModelError> {
    let (f, partial) = if eta <= 0.0 {
        let mut m: Vec<u32> = fault_set
            .failed_motors()
            .iter()
            .map(|&x| x as u32)
            .collect();
        m.push(motor as u32 + 1);
        (FaultSet::new(fault_set.kind(), &m)?, PartialFaults::none())
    } else if eta >= 1.0 {
        (fault_set, PartialFaults::none())
    } else {
        let p = PartialFaults::new(frame, &fault_set, &[(motor as u32 + 1, eta)], &[])?;
        (fault_set, p)
    };
    Ok(Flight {
        index: 0,
        frame: frame.clone(),
        fault_set: f,
        disturbance: Disturbance::PitchUp,
        partial,
    })
}

/// The level at effectiveness `eta` of motor `motor` (0-based) with
/// `fault_set` failed: 0 is the motor failed too, 1 is intact.
pub fn level(
    frame: &Frame,
    fault_set: FaultSet,
    motor: usize,
    eta: f64,
    cfg: &SweepConfig,
) -> Result<Level, ModelError> {
    let f = flight(frame, fault_set, motor, eta)?;
    let (fault_type, class, _, _) = verdict(&f, cfg);
    Ok(match class {
        Class::Hold | Class::Spin if fault_type == FaultType::TypeI => Level::TypeI,
        Class::Hold | Class::Spin => Level::Held,
        _ => Level::NotHeld,
    })
}

/// The smallest η in [0, 1] at which the level is at least `at_least`, to
/// `resolution` (bisection; 0 when held with the motor failed, None when not
/// even intact).
pub fn smallest_effectiveness(
    frame: &Frame,
    fault_set: FaultSet,
    motor: usize,
    at_least: Level,
    resolution: f64,
    cfg: &SweepConfig,
) -> Result<Option<f64>, ModelError> {
    let ok = |eta: f64| -> Result<bool, ModelError> {
        Ok(level(frame, fault_set, motor, eta, cfg)? >= at_least)
    };
    if ok(0.0)? {
        return Ok(Some(0.0));
    }
    if !ok(1.0)? {
        return Ok(None);
    }
    let (mut lo, mut hi) = (0.0, 1.0);
    while hi - lo > resolution {
        let mid = 0.5 * (lo + hi);
        if ok(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(Some(hi))
}

/// Fly at `eta` and compare with what the bounds say.
fn check(
    frame: &Frame,
    fault_set: FaultSet,
    motor: usize,
    eta: f64,
    expected: Level,
    cfg: &SweepConfig,
) -> Result<Check, ModelError> {
    let f = flight(frame, fault_set, motor, eta)?;
    let row = fly(&f, 1, cfg);
    let got = match row.outcome {
        o if o.is_held() && row.fault_type == FaultType::TypeI.label() => Level::TypeI,
        o if o.is_held() => Level::Held,
        _ => Level::NotHeld,
    };
    Ok(Check {
        effectiveness: eta,
        expected,
        outcome: row.outcome,
        fault_type: row.fault_type,
        agrees: got == expected,
    })
}

/// The entry for one fault set and degraded motor (0-based), confirmed by
/// flights `margin` above and below each bound that is inside (0, 1).
pub fn entry(
    frame: &Frame,
    fault_set: FaultSet,
    motor: usize,
    resolution: f64,
    margin: f64,
    cfg: &SweepConfig,
) -> Result<Entry, ModelError> {
    let type_i = smallest_effectiveness(frame, fault_set, motor, Level::TypeI, resolution, cfg)?;
    let held = smallest_effectiveness(frame, fault_set, motor, Level::Held, resolution, cfg)?;
    let expected_at = |eta: f64| {
        if type_i.is_some_and(|b| eta >= b) {
            Level::TypeI
        } else if held.is_some_and(|b| eta >= b) {
            Level::Held
        } else {
            Level::NotHeld
        }
    };
    let mut flights = Vec::new();
    for b in [type_i, held].into_iter().flatten() {
        if b > 0.0
            && b < 1.0
            && !flights
                .iter()
                .any(|c: &Check| (c.effectiveness - b - margin).abs() < 1e-12)
        {
            // below a bound within `margin` of 0: the motor failed (η = 0)
            let below = if b > margin { b - margin } else { 0.0 };
            for eta in [(b + margin).min(0.999), below] {
                flights.push(check(frame, fault_set, motor, eta, expected_at(eta), cfg)?);
            }
        }
    }
    Ok(Entry {
        frame: frame.label(),
        fault_set: fault_set.label(),
        motor: motor as u8 + 1,
        type_i,
        held,
        flights,
    })
}

/// The fault sets of the thesis's range ([`FaultSet::all_in_thesis`]) or
/// `sets` that the map holds (its verdict Hold or Spin): the tolerance
/// table's and the effectiveness grid's rows.
pub fn held_sets(frame: &Frame, sets: Option<Vec<FaultSet>>, cfg: &SweepConfig) -> Vec<FaultSet> {
    sets.unwrap_or_else(|| FaultSet::all_in_thesis(frame.kind()))
        .into_iter()
        .filter(|&f| {
            let fl = Flight {
                index: 0,
                frame: frame.clone(),
                fault_set: f,
                disturbance: Disturbance::PitchUp,
                partial: PartialFaults::none(),
            };
            matches!(verdict(&fl, cfg).1, Class::Hold | Class::Spin)
        })
        .collect()
}
