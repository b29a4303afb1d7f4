//! What the detection delay costs, for every single motor failure at hover:
//! the peak tilt and the altitude loss with the controller on what the
//! detector finds, against the same flight with the controller told the
//! failure at once (the oracle wiring), noise on, seed 0 (docs/detection.md):
//!
//!     cargo run --release -p multirotor_model --example detect_cost

use multirotor_model::detect::{DetectorConfig, Event};
use multirotor_model::detect_flight::{fly_with, MotorEvent};
use multirotor_model::{Frame, FrameKind};

fn main() {
    println!("| frame | motor | detected after (ms) | peak tilt detected / oracle (rad) | extra tilt (rad) | altitude loss detected / oracle (m) | extra loss (m) |");
    println!("|---|---|---|---|---|---|---|");
    for kind in [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo] {
        let frame = Frame::physical(kind);
        for m in 1..=frame.motors() as u8 {
            let ev = [MotorEvent {
                t: 0.5,
                motor: m,
                fails: true,
            }];
            let cfg = DetectorConfig::default();
            let fly = |oracle| fly_with(&frame, &ev, cfg, 1e-3, 3.0, 0, oracle);
            match (fly(false), fly(true)) {
                (Ok(d), Ok(o)) => {
                    let after = d
                        .declared
                        .iter()
                        .find(|(_, e)| *e == Event::Failed(m))
                        .map_or("—".to_string(), |(t, _)| {
                            format!("{:.0}", (t - 0.5) * 1e3)
                        });
                    println!(
                        "| {kind} | {m} | {after} | {:.4} / {:.4} | {:+.4} | {:.4} / {:.4} | {:+.4} |",
                        d.max_tilt,
                        o.max_tilt,
                        d.max_tilt - o.max_tilt,
                        d.max_altitude_loss,
                        o.max_altitude_loss,
                        d.max_altitude_loss - o.max_altitude_loss
                    );
                }
                (d, o) => println!("| {kind} | {m} | {:?} | {:?} | | | |", d.err(), o.err()),
            }
        }
    }
}
