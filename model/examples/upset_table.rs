//! The upset-recovery table of docs/recovery.md: each fault set, from 50 m,
//! from a grid of attitudes and body rates, flown 8 s with the default
//! stabilizer and recovery in the physical model.
//!
//! `cargo run --release -p multirotor_model --example upset_table [-- --quick]`

use multirotor_model::{recovery::fly_upset, FaultSet, Frame, FrameKind, RecoveryConfig};
use std::f64::consts::{FRAC_PI_2, PI};

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    // --no-recovery: Theorem 8's linear law alone, for comparison
    let rc = (!std::env::args().any(|a| a == "--no-recovery")).then(RecoveryConfig::default);
    let cases: &[(FrameKind, &[u32])] = &[
        (FrameKind::Hexa, &[]),
        (FrameKind::Hexa, &[1]),
        (FrameKind::Octo, &[]),
        (FrameKind::Octo, &[2, 5, 8]),
        (FrameKind::Quad, &[]),
        (FrameKind::Quad, &[2]),
    ];
    let d80 = 80f64.to_radians();
    let attitudes: Vec<(&str, [f64; 3])> = vec![
        ("upside down (φ = π)", [0.0, 0.0, PI]),
        ("upside down (θ = π)", [0.7, PI, 0.0]),
        ("on the side (φ = π/2)", [0.0, 0.0, FRAC_PI_2]),
        ("on the side (θ = π/2)", [0.0, FRAC_PI_2, 0.0]),
        ("80° pitch", [0.0, d80, 0.0]),
        ("80° roll", [0.0, 0.0, -d80]),
        ("135° roll", [0.0, 0.0, 0.75 * PI]),
        ("θ 0.8, φ 2.0", [1.0, 0.8, 2.0]),
        ("θ −1.2, φ −2.5", [-2.0, -1.2, -2.5]),
        ("45° pitch", [0.0, 0.25 * PI, 0.0]),
    ];
    let rates: Vec<[f64; 3]> = if quick {
        vec![[0.0; 3], [6.0, 0.0, 0.0]]
    } else {
        vec![
            [0.0; 3],
            [6.0, 0.0, 0.0],
            [0.0, -6.0, 0.0],
            [3.464, 3.464, 3.464],
            [0.0, 0.0, 6.0],
            [-4.0, 4.0, -2.0],
        ]
    };
    println!("| frame | failed | upsets | back to tilt < 0.05 rad within 8 s | slowest (s) | altitude loss mean / max (m) | recovery law time max (s) | max yaw rate (rad/s) | not recovered |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for (kind, failed) in cases {
        let frame = Frame::physical(*kind);
        let faults = FaultSet::new(*kind, failed).unwrap();
        let (mut n, mut ok, mut slowest, mut loss_sum, mut loss_max, mut rec_max, mut yaw_max) =
            (0, 0, 0.0f64, 0.0, 0.0f64, 0.0f64, 0.0f64);
        let mut missed = Vec::new();
        for (name, x0) in &attitudes {
            for w in &rates {
                let o = fly_upset(rc, &frame, faults, *x0, *w, 50.0, 8.0, 1e-3, 0.05).unwrap();
                n += 1;
                loss_sum += o.altitude_loss;
                loss_max = loss_max.max(o.altitude_loss);
                rec_max = rec_max.max(o.recovery_time);
                yaw_max = yaw_max.max(o.max_yaw_rate);
                match o.level_at {
                    Some(t) if !o.touched_ground => {
                        ok += 1;
                        slowest = slowest.max(t);
                    }
                    _ => missed.push(format!(
                        "{name}, Ω {w:?} (tilt {:.2} at 8 s{})",
                        o.final_tilt,
                        if o.touched_ground { ", ground" } else { "" }
                    )),
                }
            }
        }
        println!(
            "| {} | {:?} | {n} | {ok} | {slowest:.2} | {:.1} / {loss_max:.1} | {rec_max:.2} | {yaw_max:.1} | {} |",
            kind,
            failed,
            loss_sum / n as f64,
            if missed.is_empty() { "—".to_string() } else { missed.join("; ") }
        );
    }
}
