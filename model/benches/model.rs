//! Criterion benchmarks of the hot paths. Baselines in the same run: the
//! literal (3.21)–(3.22) right-hand side against the body-axis form the plant
//! uses, and the saturated (LP) feedback against the unsaturated one.

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use multirotor_model::dynamics::{State, Wrench};
use multirotor_model::gain::design;
use multirotor_model::linearize::{linearize, OperatingPoint};
use multirotor_model::scenario::{stabilizer_for, StabilizerConfig};
use multirotor_model::{
    Allocator, Dynamics, FaultSet, FlightState, Frame, FrameKind, GainDesign, Plant, Poles,
};
use nalgebra::Vector3;

fn hexa_motor1() -> (Frame, FaultSet) {
    (
        Frame::thesis(FrameKind::Hexa),
        FaultSet::new(FrameKind::Hexa, &[1]).unwrap(),
    )
}

fn benches(c: &mut Criterion) {
    let (frame, faults) = hexa_motor1();
    let dynamics = Dynamics::new(frame.clone(), faults).unwrap();
    let allocator = Allocator::new(frame.clone(), faults).unwrap();
    let allocation = allocator.solve(&FlightState::hover()).unwrap();
    let u = allocation.u.unwrap();
    let s = State {
        x: [0.01, 0.02, -0.01],
        xdot: [0.1, -0.2, 0.3],
        r: [0.0, 0.0, 3.0],
        rdot: [0.0; 3],
    }
    .to_vector();

    c.bench_function("rhs (body-axis form)", |b| {
        b.iter(|| dynamics.rhs(black_box(&s), black_box(&u), &Wrench::default()))
    });
    c.bench_function("rhs baseline: literal (3.21)-(3.22)", |b| {
        let x = Vector3::new(s[0], s[1], s[2]);
        let xd = Vector3::new(s[3], s[4], s[5]);
        b.iter(|| dynamics.euler_accel_thesis(black_box(&x), black_box(&xd), black_box(&u)))
    });

    let law = stabilizer_for(&dynamics, &allocation, &StabilizerConfig::default()).unwrap();
    let start = State::at_rest([0.0, 0.002, -0.001], [0.0, 0.0, 3.0]);
    c.bench_function("rk4 step, hexa motor 1 failed, stabilized", |b| {
        let mut plant = Plant::new(dynamics.clone(), start, u).unwrap();
        b.iter(|| {
            let cmd = law.command(plant.state_vector(), 3.0, 0.0);
            plant.step(2.5e-4, &cmd.u).unwrap();
            if plant.time() > 1.0 {
                plant.set_state(start).unwrap();
            }
        })
    });
    c.bench_function("rk4 step, open loop", |b| {
        let mut plant = Plant::new(dynamics.clone(), start, u).unwrap();
        b.iter(|| {
            plant.step(2.5e-4, black_box(&u)).unwrap();
            if plant.time() > 1.0 {
                plant.set_state(start).unwrap();
            }
        })
    });
    let saturating = State {
        x: [0.0, -0.3, 0.0],
        ..start
    }
    .to_vector();
    c.bench_function("feedback command, saturated (redistribution)", |b| {
        b.iter(|| law.command(black_box(&saturating), 3.0, 0.0))
    });

    c.bench_function("allocation solve, hexa motor 1 failed", |b| {
        b.iter(|| allocator.solve(black_box(&FlightState::hover())).unwrap())
    });
    let quad = Allocator::new(
        Frame::thesis(FrameKind::Quad),
        FaultSet::none(FrameKind::Quad),
    )
    .unwrap();
    c.bench_function("allocation solve, quad pitch", |b| {
        b.iter(|| {
            quad.solve(black_box(&FlightState {
                theta: std::f64::consts::FRAC_PI_6,
                ..Default::default()
            }))
            .unwrap()
        })
    });

    let op = OperatingPoint::from_allocation(&allocation).unwrap();
    let rows = allocation.rows.unwrap();
    c.bench_function("gain: linearize + controllability + pole placement", |b| {
        b.iter(|| {
            let lin = linearize(&dynamics, black_box(&op)).unwrap();
            design(&lin, rows, &GainDesign::Poles(Poles::thesis()), false).unwrap()
        })
    });
}

criterion_group! {
    name = model;
    config = Criterion::default().sample_size(30).measurement_time(std::time::Duration::from_secs(2)).warm_up_time(std::time::Duration::from_millis(500));
    targets = benches
}
criterion_main!(model);
