//! The offline twin of the 10-minute realtime detection soak
//! (docs/detection.md, "Realtime soak"): a hexa hover at 3 m for 600 s, no
//! motor failing, the detector in the loop on noisy IMU samples (1 kHz), the
//! soak's pulses (0.3 N m for 20 ms about body E1, E2, E3 in turn,
//! alternating sign, one a second) and a 0.1 rad pitch manoeuvre for the last
//! 10 s; per seed, what was declared (nothing is right) and the healthy
//! motors' estimates at the end.
//!
//! `cargo run --release -p multirotor_model --example detect_soak_offline -- [SEEDS] [SECONDS]`
use multirotor_model::detect::DetectorConfig;
use multirotor_model::detect_flight::{fly_observed, Extras};
use multirotor_model::dynamics::Wrench;
use multirotor_model::{FlightState, Frame, FrameKind};

fn main() {
    let a: Vec<String> = std::env::args().skip(1).collect();
    let seeds: u64 = a.first().and_then(|s| s.parse().ok()).unwrap_or(3);
    let duration: f64 = a.get(1).and_then(|s| s.parse().ok()).unwrap_or(600.0);
    let frame = Frame::physical(FrameKind::Hexa);
    let mut pulses = Vec::new();
    let (mut t, mut k) = (1.0, 0);
    while t < duration - 10.0 {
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
    let extras = Extras {
        pulses,
        manoeuvre: Some((
            duration - 10.0,
            FlightState {
                theta: 0.1,
                ..FlightState::hover()
            },
        )),
        ..Extras::default()
    };
    let mut total = 0;
    for seed in 0..seeds {
        let mut max_residual: f64 = 0.0;
        let run = fly_observed(
            &frame,
            &[],
            DetectorConfig::default(),
            1e-3,
            duration,
            seed,
            false,
            &extras,
            &mut |_, _, d, _| max_residual = max_residual.max(d.residual_norm),
        )
        .expect("a flight");
        total += run.declared.len();
        let eta: Vec<String> = (0..6)
            .map(|j| format!("{:.3}", run.effectiveness[j]))
            .collect();
        println!(
            "seed {seed}: {duration} s, {} declared {:?}, false alarms {}, largest residual {max_residual:.2} (threshold 8), estimates [{}], largest tilt {:.3} rad",
            run.declared.len(),
            run.declared,
            run.false_alarms,
            eta.join(", "),
            run.max_tilt
        );
    }
    println!("declarations over {seeds} seeds: {total}");
}
