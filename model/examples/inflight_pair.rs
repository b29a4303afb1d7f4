//! Hexa {1,2} struck in flight while hovering (docs/physics.md, "An adjacent
//! pair that fails in flight"): the angular impulse about the line 3–6 that
//! motors 4 and 5 give while they spin down, the largest tilt rate, and the
//! touchdown, as the model is and with the variants that could soften it:
//! motors 4 and 5 forced to u_min at once, a faster motor lag, the new law
//! arriving late (as over DDS), and the failed motors spinning down with the
//! same lag instead of stopping at once.
//!
//! `cargo run --release -p multirotor_model --example inflight_pair`
use multirotor_model::scenario::{
    landing_law, landing_reference, stabilizer_for, Landing, StabilizerConfig,
};
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind, MotorVector, Plant, State,
};

/// `failed_spin_down`: the failed motors keep spinning down with the motor lag
/// instead of stopping at once (their drive lost, the rotor decelerates);
/// `force_min`: motors 4, 5 commanded to u_min for the first `force_min` s.
/// `late`: the hover law keeps commanding for `late` s after the fault (the
/// allocation's trip over DDS).
fn fly(failed_spin_down: bool, force_min: f64, tau: f64, late: f64) -> String {
    let kind = FrameKind::Hexa;
    let frame = Frame::physical(kind).with_motor_time_constant(tau).unwrap();
    let none = FaultSet::none(kind);
    let pair = FaultSet::new(kind, &[1, 2]).unwrap();
    let cfg = StabilizerConfig::default();
    let hover = Allocator::new(frame.clone(), none)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    let d0 = Dynamics::new(frame.clone(), none).unwrap();
    let law0 = stabilizer_for(&d0, &hover, &cfg).unwrap();
    let a = Allocator::new(frame.clone(), pair)
        .unwrap()
        .solve(&FlightState::hover())
        .unwrap();
    let d = Dynamics::new(frame.clone(), pair).unwrap();
    let law = landing_law(&d, &a, &cfg, &Landing::default()).unwrap();
    let mut plant = Plant::new(
        d0,
        State::at_rest([0.0; 3], [0.0, 0.0, 3.0]),
        hover.u.unwrap(),
    )
    .unwrap()
    .with_ground(Some(Default::default()))
    .unwrap();
    let h = 1e-3;
    let t_fail = 0.5;
    let mut max_rate: f64 = 0.0;
    let mut impulse = 0.0;
    let mut failed = false;
    for n in 0..13_000 {
        let t = n as f64 * h;
        if !failed && t >= t_fail {
            failed = true;
            if !failed_spin_down {
                plant.set_fault_set(pair).unwrap();
            }
        }
        let s = *plant.state_vector();
        let mut u = if !failed || t < t_fail + late {
            law0.command(&s, 3.0, 0.0).u
        } else if plant.on_ground() {
            MotorVector::zeros()
        } else {
            let (r, rd) = landing_reference(&Landing::default(), t_fail, 3.0, t);
            law.command(&s, r, rd).u
        };
        if failed && failed_spin_down {
            // no drive: whatever is commanded, the failed rotors only spin down
            u[0] = 0.0;
            u[1] = 0.0;
        }
        if failed && t - t_fail < force_min && t >= t_fail + late {
            u[3] = 0.0;
            u[4] = 0.0;
        }
        if failed {
            // the torque about the line 3-6 from the rotors beside the gap (and the
            // failed ones while they spin down), N m, as the plant's motors are now
            let m = plant.motor_u();
            let p = frame.params();
            let arm = 3f64.sqrt() / 2.0 * p.arm * p.k_f;
            impulse += arm * ((m[3] + m[4]) - (m[0] + m[1])) * h;
            max_rate = max_rate.max((s[4] * s[4] + s[5] * s[5]).sqrt());
        }
        plant.step(h, &u).unwrap();
    }
    let td = plant.last_touchdown();
    format!(
        "impulse about 3-6 {:.4} N m s, largest tilt rate {:.2} rad/s, touchdown {}",
        impulse.min(1e9),
        max_rate,
        td.map_or("none".into(), |t| format!(
            "{:.2} m/s, tilt {:.2} rad at t = {:.2} s",
            t.impact_speed, t.tilt, t.time
        ))
    )
}

fn main() {
    let i11 = Frame::physical(FrameKind::Hexa).params().inertia[0];
    println!("I11 = {i11} kg m²");
    println!(
        "as the model is (failed motors stop at once, 30 ms lag): {}",
        fly(false, 0.0, 0.03, 0.0)
    );
    println!(
        "  + motors 4, 5 forced to u_min for the first 0.2 s:     {}",
        fly(false, 0.2, 0.03, 0.0)
    );
    println!(
        "  the new law 10 ms late (DDS):                          {}",
        fly(false, 0.0, 0.03, 0.01)
    );
    println!(
        "  the new law 20 ms late (DDS):                          {}",
        fly(false, 0.0, 0.03, 0.02)
    );
    println!(
        "  motor lag 12.5 ms:                                     {}",
        fly(false, 0.0, 0.0125, 0.0)
    );
    println!(
        "  motor lag 5 ms:                                        {}",
        fly(false, 0.0, 0.005, 0.0)
    );
    println!(
        "failed motors spin down with the same 30 ms lag:         {}",
        fly(true, 0.0, 0.03, 0.0)
    );
    println!(
        "  and the new law 20 ms late (DDS):                      {}",
        fly(true, 0.0, 0.03, 0.02)
    );
    println!(
        "instantaneous motors (the thesis's):                     {}",
        fly(false, 0.0, 0.0, 0.0)
    );
}
