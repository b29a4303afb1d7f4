//! Every fault set of the thesis that the allocator can hold, its motors
//! failing one after another 1 s apart while hovering, the controller flying
//! on what the detector finds from noisy sensors (docs/detection.md;
//! [`multirotor_model::detect_flight::sweep`], which `detector_node sweep`
//! prints as JSON):
//!
//!     cargo run --release -p multirotor_model --example detect_sweep -- [SEEDS]
//!
//! Prints, per frame, how many runs ended with the detected set equal to the
//! true one, how many had an event that left no trace (counted apart), the
//! false alarms, and the distribution of the first detection delay.

use multirotor_model::detect_flight::sweep;
use multirotor_model::FrameKind;

fn main() {
    let seeds: u64 = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(1);
    println!("| frame | fault sets held | runs | detected = true | silent event (apart) | wrong, with a trace | false alarms | lost also when told the truth | first delay p50 / p95 / max (ms) |");
    println!("|---|---|---|---|---|---|---|---|---|");
    for kind in [FrameKind::Quad, FrameKind::Hexa, FrameKind::Octo] {
        let t = sweep(kind, seeds, 1);
        let q = |p: f64| t.delay_quantile(p).unwrap_or(f64::NAN);
        println!(
            "| {kind} | {} | {} | {} | {} | {} | {} | {} | {:.0} / {:.0} / {:.0} |",
            t.fault_sets,
            t.runs,
            t.detected_equals_true,
            t.silent,
            t.wrong,
            t.false_alarms,
            t.lost_also_with_truth,
            q(0.5),
            q(0.95),
            q(1.0)
        );
        if !t.wrong_sets.is_empty() {
            eprintln!("{kind}: wrong at the end: {}", t.wrong_sets.join(" "));
        }
    }
}
