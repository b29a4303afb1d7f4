//! How much loss of effectiveness each vehicle tolerates
//! (docs/partial_faults.md): for every fault set the map holds (none
//! included) and each remaining motor degraded, the smallest η that keeps
//! type I and that holds at all ([`multirotor_model::tolerance`]), each
//! bound confirmed by a flight 0.02 above and 0.02 below it.
//!
//! `cargo run --release -p multirotor_model --example tolerance_table -- [OUT.csv] [OUT.svg]`
//!
//! Prints a markdown table (every entry of the quad, hexa and PPNNPN hexa;
//! the octo's for no failure and single failures, its other sets counted)
//! and writes every entry to OUT.csv and the plot to OUT.svg when given.

use multirotor_model::sweep::SweepConfig;
use multirotor_model::tolerance::{entry, held_sets, Entry};
use multirotor_model::{FaultSet, Frame, FrameKind, SpinPattern};
use std::fmt::Write as _;

fn fmt(b: Option<f64>) -> String {
    match b {
        None => "—".into(),
        Some(0.0) => "0".into(),
        Some(v) => format!("{v:.3}"),
    }
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let cfg = SweepConfig::default();
    let ppnnpn: SpinPattern = "PPNNPN".parse().expect("a valid pattern");
    let frames = [
        Frame::physical(FrameKind::Quad),
        Frame::physical(FrameKind::Hexa),
        Frame::physical(FrameKind::Hexa)
            .with_spin_pattern(Some(ppnnpn))
            .expect("a hexa pattern"),
        Frame::physical(FrameKind::Octo),
    ];
    let threads = std::thread::available_parallelism().map_or(1, |n| n.get());
    let mut all: Vec<Entry> = Vec::new();
    for frame in &frames {
        let jobs: Vec<(FaultSet, usize)> = held_sets(frame, None, &cfg)
            .into_iter()
            .flat_map(|f| f.remaining_motors().into_iter().map(move |j| (f, j)))
            .collect();
        let mut entries: Vec<(usize, Entry)> = std::thread::scope(|s| {
            let handles: Vec<_> = (0..threads)
                .map(|t| {
                    let jobs = &jobs;
                    let cfg = &cfg;
                    s.spawn(move || {
                        jobs.iter()
                            .enumerate()
                            .filter(|(i, _)| i % threads == t)
                            .map(|(i, &(f, j))| {
                                (i, entry(frame, f, j, 1e-3, 0.02, cfg).expect("valid entry"))
                            })
                            .collect::<Vec<_>>()
                    })
                })
                .collect();
            handles
                .into_iter()
                .flat_map(|h| h.join().expect("a worker"))
                .collect()
        });
        entries.sort_by_key(|e| e.0);
        all.extend(entries.into_iter().map(|e| e.1));
    }
    println!("| vehicle | failed | degraded motor | smallest η, type I | smallest η, held | flights (η: outcome) |");
    println!("|---|---|---|---|---|---|");
    let mut others = (0usize, 0usize);
    for e in &all {
        if e.frame == "octo" && e.fault_set.matches(',').count() >= 1 {
            others.0 += 1;
            others.1 += e.flights.iter().filter(|c| c.agrees).count();
            continue;
        }
        let flights: Vec<String> = e
            .flights
            .iter()
            .map(|c| {
                format!(
                    "{:.3}: {} {}{}",
                    c.effectiveness,
                    c.outcome.name(),
                    c.fault_type,
                    if c.agrees { "" } else { " ✗" }
                )
            })
            .collect();
        println!(
            "| {} | {} | {} | {} | {} | {} |",
            e.frame,
            e.fault_set,
            e.motor,
            fmt(e.type_i),
            fmt(e.held),
            flights.join("; ")
        );
    }
    let flights: usize = all.iter().map(|e| e.flights.len()).sum();
    let agree: usize = all
        .iter()
        .map(|e| e.flights.iter().filter(|c| c.agrees).count())
        .sum();
    println!();
    println!(
        "{} entries ({} octo entries with two or more failures not listed, their flights {}/{} as the bounds say); confirming flights: {agree} of {flights} as the bounds say",
        all.len(),
        others.0,
        others.1,
        all.iter()
            .filter(|e| e.frame == "octo" && e.fault_set.matches(',').count() >= 1)
            .map(|e| e.flights.len())
            .sum::<usize>()
    );
    if let Some(path) = args.first() {
        let mut csv = String::from("vehicle,failed,motor,type_i,held,flights_agree,flights\n");
        for e in &all {
            let _ = writeln!(
                csv,
                "{},\"{}\",{},{},{},{},{}",
                e.frame,
                e.fault_set,
                e.motor,
                e.type_i.map_or(String::new(), |v| format!("{v:.4}")),
                e.held.map_or(String::new(), |v| format!("{v:.4}")),
                e.flights.iter().filter(|c| c.agrees).count(),
                e.flights.len()
            );
        }
        std::fs::write(path, csv).expect("write the csv");
    }
    if let Some(path) = args.get(1) {
        std::fs::write(path, svg(&all)).expect("write the svg");
    }
}

/// One panel per vehicle: for each fault set with ≤ 1 failure, a bar per
/// degraded motor from 0 to the smallest η that holds (dark) and to the
/// smallest η keeping type I (light).
fn svg(all: &[Entry]) -> String {
    let vehicles = ["quad", "hexa", "hexa-ppnnpn", "octo"];
    let (w, row_h, left) = (760.0, 14.0, 150.0);
    let mut y = 30.0;
    let mut body = String::new();
    for v in vehicles {
        let rows: Vec<&Entry> = all
            .iter()
            .filter(|e| e.frame == v && e.fault_set.matches(',').count() == 0)
            .collect();
        let _ = writeln!(
            body,
            r#"<text x="10" y="{}" font-weight="bold">{v}</text>"#,
            y
        );
        y += 6.0;
        for e in rows {
            y += row_h;
            let x = |eta: f64| left + eta * (w - left - 20.0);
            let _ = writeln!(
                body,
                r#"<text x="10" y="{}" font-size="10">{} motor {}</text>"#,
                y, e.fault_set, e.motor
            );
            let ti = e.type_i.unwrap_or(1.0);
            let he = e.held.unwrap_or(1.0);
            let _ = writeln!(
                body,
                "<rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"10\" fill=\"#9ecae1\"/><rect x=\"{}\" y=\"{}\" width=\"{}\" height=\"10\" fill=\"#3182bd\"/>",
                x(0.0),
                y - 9.0,
                x(ti) - x(0.0),
                x(0.0),
                y - 9.0,
                x(he) - x(0.0)
            );
        }
        y += 18.0;
    }
    let h = y + 30.0;
    let mut axis = String::new();
    for k in 0..=10 {
        let eta = k as f64 / 10.0;
        let x = left + eta * (w - left - 20.0);
        let _ = writeln!(
            axis,
            r##"<line x1="{x}" y1="20" x2="{x}" y2="{}" stroke="#ddd"/><text x="{}" y="{}" font-size="10">{eta:.1}</text>"##,
            h - 25.0,
            x - 8.0,
            h - 10.0
        );
    }
    format!(
        r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" font-family="sans-serif" font-size="12">
<text x="{left}" y="14">smallest effectiveness η of the degraded motor: dark = holds at all, light = keeps yaw (type I); full width = not even intact</text>
{axis}{body}</svg>
"#
    )
}
