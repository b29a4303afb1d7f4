//! Trace of a landing that cannot hold (docs/partial_faults.md): hexa {1,2}
//! from 10 m, printed every 0.1 s for a second after the fault, then every
//! 2 s: tilt angles and rates, velocity, the motors; first the landing
//! guidance's split of the tilt plane ([`multirotor_model::landing`]).
//!
//! `cargo run --release -p multirotor_model --example landing_trace -- [fail_at] [tau] [dtheta0] [dphi0] [telemetry 0/1] [horizontal 0/1]`
use multirotor_model::scenario::{run, Scenario, StabilizerConfig};
use multirotor_model::{FaultSet, Frame, FrameKind};

fn main() {
    let a: Vec<f64> = std::env::args()
        .skip(1)
        .map(|x| x.parse().expect("a number"))
        .collect();
    let get = |i: usize, d: f64| a.get(i).copied().unwrap_or(d);
    let kind = FrameKind::Hexa;
    let mut sc = Scenario::new(
        Frame::physical(kind),
        FaultSet::new(kind, &[1, 2]).expect("valid"),
    );
    let fail_at = get(0, 0.0);
    if fail_at > 0.0 {
        sc.fail_at = Some(fail_at);
    }
    sc.failed_motor_time_constant = get(1, 0.0);
    sc.initial_offset = [0.0, get(2, 0.0), get(3, 0.0)];
    sc.esc_telemetry = get(4, 0.0) != 0.0;
    if let Some(l) = sc.landing.as_mut() {
        l.horizontal = get(5, 1.0) != 0.0;
    }
    sc.stabilizer = Some(StabilizerConfig::default());
    sc.position = Some(Default::default());
    sc.initial_position = [0.0, 0.0, 10.0];
    sc.duration = 40.0;
    sc.step = 5e-4;
    {
        use multirotor_model::scenario::{landing_law, stabilizer_for, Landing};
        let f = Frame::physical(kind);
        let faults = FaultSet::new(kind, &[1, 2]).expect("valid");
        let a = multirotor_model::Allocator::new(f.clone(), faults)
            .expect("allocator")
            .solve(&multirotor_model::FlightState::hover())
            .expect("solved");
        let d = multirotor_model::Dynamics::new(f.clone(), faults).expect("dynamics");
        let _ = stabilizer_for(&d, &a, &StabilizerConfig::default());
        if let Some(l) = landing_law(&d, &a, &StabilizerConfig::default(), &Landing::default()) {
            let g = multirotor_model::landing::LandingGuidance::for_law(
                &l,
                9.80665,
                Default::default(),
            );
            println!(
                "guidance {g:?}; op u {:?}",
                l.op.u.iter().map(|u| u.round()).collect::<Vec<_>>()
            );
            println!("unreachable {:?}", l.unreachable_tilt_directions());
        }
    }
    let mut next = 0.0;
    let r = run(&sc, |smp| {
        if smp.t + 1e-9 >= next {
            let s = smp.plant.state_vector();
            let rpm: Vec<String> = smp.plant.motor_rpm().iter().map(|w| format!("{w:.0}")).collect();
            println!(
                "t {:5.2} θ {:+.4} φ {:+.4} θ̇ {:+.4} φ̇ {:+.4} v ({:+.2}, {:+.2}, {:+.2}) z {:.2} rpm {}",
                smp.t, s[1], s[2], s[4], s[5], s[9], s[10], s[11], s[8], rpm.join(" ")
            );
            next += if smp.t < fail_at + 1.0 { 0.1 } else { 2.0 };
        }
    })
    .expect("a flight");
    println!("touchdown {:?}", r.touchdown);
}
