//! `bag plot`: PNG figures of a run, like the thesis's: Tait–Bryan angles,
//! angular rates, position, velocity and motor speeds against the simulated
//! time (the `state` header stamps), with the fault time marked.
//!
//! Text uses DejaVu Sans embedded in the binary (`dejavu` crate, plotters'
//! `ab_glyph` backend), so no system font is needed.

use std::{
    io::IsTerminal,
    path::{Path, PathBuf},
    sync::Once,
};

use multirotor_msgs::msg::{Allocation, FaultSet, MultirotorState};
use plotters::prelude::*;

use crate::{read_bag, BagContents, BagError};

/// `bag plot` arguments.
#[derive(clap::Args, Debug, Clone)]
pub struct PlotArgs {
    pub file: PathBuf,
    /// Output directory for the PNG files.
    #[arg(short, long)]
    pub output: PathBuf,
    /// Image width and height (pixels).
    #[arg(long, default_value_t = 1200)]
    pub width: u32,
    #[arg(long, default_value_t = 700)]
    pub height: u32,
}

/// The series of a run, from its `state` messages.
#[derive(Debug, Clone, Default)]
pub struct Series {
    pub t: Vec<f64>,
    pub angles: [Vec<f64>; 3],
    pub rates: [Vec<f64>; 3],
    pub position: [Vec<f64>; 3],
    pub velocity: [Vec<f64>; 3],
    pub rpm: Vec<Vec<f64>>,
    /// Simulated time of the first fault, if any.
    pub fault_at: Option<f64>,
    pub failed: Vec<u8>,
}

/// Extract the series from a bag.
pub fn series(bag: &BagContents) -> Result<Series, BagError> {
    let states: Vec<(u64, MultirotorState)> = bag.decode("state")?;
    if states.is_empty() {
        return Err(BagError::Usage(
            "the bag has no `state` (multirotor_msgs/msg/MultirotorState) messages to plot".into(),
        ));
    }
    let mut s = Series::default();
    // as many motor lines as the vehicle has (every state carries its rpm)
    let motors = states.iter().map(|(_, m)| m.rpm.len()).max().unwrap_or(0);
    s.rpm = vec![Vec::with_capacity(states.len()); motors];
    for (_, m) in &states {
        s.t.push(m.header.stamp.as_secs_f64());
        for (i, v) in [m.psi, m.theta, m.phi].into_iter().enumerate() {
            s.angles[i].push(v);
        }
        for (i, v) in [m.psi_dot, m.theta_dot, m.phi_dot].into_iter().enumerate() {
            s.rates[i].push(v);
        }
        for (i, v) in [m.position.x, m.position.y, m.position.z]
            .into_iter()
            .enumerate()
        {
            s.position[i].push(v);
        }
        for (i, v) in [m.velocity.x, m.velocity.y, m.velocity.z]
            .into_iter()
            .enumerate()
        {
            s.velocity[i].push(v);
        }
        for (j, r) in s.rpm.iter_mut().enumerate() {
            r.push(m.rpm.get(j).copied().unwrap_or(0.0));
        }
    }
    // The fault time: the first allocation for a non-empty fault set (its
    // stamp is simulated time), else the first non-empty fault_set mapped
    // through the state received closest to it.
    let allocations: Vec<(u64, Allocation)> = bag.decode("allocation").unwrap_or_default();
    if let Some((_, a)) = allocations
        .iter()
        .find(|(_, a)| !a.failed_motors.is_empty())
    {
        s.fault_at = Some(a.header.stamp.as_secs_f64());
        s.failed = a.failed_motors.clone();
    } else {
        let faults: Vec<(u64, FaultSet)> = bag.decode("fault_set").unwrap_or_default();
        if let Some((lt, f)) = faults.iter().find(|(_, f)| !f.failed_motors.is_empty()) {
            let nearest = states
                .iter()
                .min_by_key(|(slt, _)| slt.abs_diff(*lt))
                .map(|(_, m)| m.header.stamp.as_secs_f64());
            s.fault_at = nearest;
            s.failed = f.failed_motors.clone();
        }
    }
    Ok(s)
}

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // The embedded font is valid; if registration failed anyway, the
        // charts would come out without text rather than not at all.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

fn bounds(data: &[&[f64]]) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for d in data {
        for &v in d.iter().filter(|v| v.is_finite()) {
            lo = lo.min(v);
            hi = hi.max(v);
        }
    }
    if !lo.is_finite() {
        return (-1.0, 1.0);
    }
    // a flat line still gets a readable axis
    let span = (hi - lo).max(1e-6 * hi.abs()).max(1e-3);
    (lo - 0.05 * span, hi + 0.05 * span)
}

const COLOURS: [RGBColor; 8] = [
    RGBColor(31, 119, 180),
    RGBColor(255, 127, 14),
    RGBColor(44, 160, 44),
    RGBColor(214, 39, 40),
    RGBColor(148, 103, 189),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(127, 127, 127),
];

fn plot_err<E: std::fmt::Display>(path: &Path) -> impl Fn(E) -> BagError + '_ {
    move |e| BagError::Plot(format!("{}: {e}", path.display()))
}

/// One figure: `lines` (label, values) against `t`, the fault marked.
#[allow(clippy::too_many_arguments)]
pub fn figure(
    path: &Path,
    size: (u32, u32),
    title: &str,
    y_label: &str,
    t: &[f64],
    lines: &[(String, &[f64])],
    fault_at: Option<f64>,
    fault_label: &str,
) -> Result<(), BagError> {
    register_font();
    let err = plot_err(path);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(&err)?;
    let (t0, t1) = match (t.first(), t.last()) {
        (Some(&a), Some(&b)) if b > a => (a, b),
        (Some(&a), _) => (a, a + 1.0),
        _ => (0.0, 1.0),
    };
    let data: Vec<&[f64]> = lines.iter().map(|(_, d)| *d).collect();
    let (lo, hi) = bounds(&data);
    let mut chart = ChartBuilder::on(&root)
        .caption(title, ("sans-serif", 26))
        .margin(15)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, lo..hi)
        .map_err(&err)?;
    let span = hi - lo;
    let decimals = (2.0 - span.log10().floor()).clamp(0.0, 6.0) as usize;
    let y_fmt = move |v: &f64| format!("{v:.decimals$}");
    chart
        .configure_mesh()
        .y_label_formatter(&y_fmt)
        .x_desc("t (s)")
        .y_desc(y_label)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .draw()
        .map_err(&err)?;
    for (i, (label, d)) in lines.iter().enumerate() {
        let c = COLOURS[i % COLOURS.len()];
        chart
            .draw_series(LineSeries::new(
                t.iter()
                    .copied()
                    .zip(d.iter().copied())
                    .filter(|(_, v)| v.is_finite()),
                c.stroke_width(2),
            ))
            .map_err(&err)?
            .label(label.clone())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], c.stroke_width(2)));
    }
    if let Some(tf) = fault_at.filter(|tf| *tf >= t0 && *tf <= t1) {
        let red = RGBColor(0, 0, 0);
        chart
            .draw_series(DashedLineSeries::new(
                vec![(tf, lo), (tf, hi)],
                8,
                5,
                red.stroke_width(2),
            ))
            .map_err(&err)?
            .label(fault_label.to_string())
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], red.stroke_width(2)));
    }
    chart
        .configure_series_labels()
        .label_font(("sans-serif", 16))
        .background_style(WHITE.mix(0.8))
        .border_style(BLACK)
        .position(SeriesLabelPosition::UpperRight)
        .draw()
        .map_err(&err)?;
    root.present().map_err(&err)?;
    Ok(())
}

/// File, title, unit, labelled lines.
type Figure<'a> = (
    &'static str,
    &'static str,
    &'static str,
    Vec<(String, &'a [f64])>,
);

/// Write the figures of `bag` into `dir`; returns the files written.
pub fn plot_bag(bag: &BagContents, dir: &Path, size: (u32, u32)) -> Result<Vec<PathBuf>, BagError> {
    let s = series(bag)?;
    std::fs::create_dir_all(dir).map_err(|e| BagError::io(dir, e))?;
    let fault_label = if s.failed.is_empty() {
        "fault".to_string()
    } else {
        format!(
            "motor{} {} failed",
            if s.failed.len() > 1 { "s" } else { "" },
            s.failed
                .iter()
                .map(|m| m.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        )
    };
    let names3 = |a: [&str; 3]| a.map(String::from);
    let figs: Vec<Figure> = vec![
        (
            "angles.png",
            "Tait–Bryan angles",
            "rad",
            names3(["ψ (yaw)", "θ (pitch)", "φ (roll)"])
                .into_iter()
                .zip(s.angles.iter().map(|v| v.as_slice()))
                .collect(),
        ),
        (
            "rates.png",
            "Angular rates",
            "rad/s",
            names3(["ψ̇", "θ̇", "φ̇"])
                .into_iter()
                .zip(s.rates.iter().map(|v| v.as_slice()))
                .collect(),
        ),
        (
            "position.png",
            "Position",
            "m",
            names3(["r1", "r2", "r3"])
                .into_iter()
                .zip(s.position.iter().map(|v| v.as_slice()))
                .collect(),
        ),
        (
            "velocity.png",
            "Velocity",
            "m/s",
            names3(["ṙ1", "ṙ2", "ṙ3"])
                .into_iter()
                .zip(s.velocity.iter().map(|v| v.as_slice()))
                .collect(),
        ),
        (
            "motors.png",
            "Motor speeds",
            "rpm",
            s.rpm
                .iter()
                .enumerate()
                .map(|(j, v)| (format!("ω{}", j + 1), v.as_slice()))
                .collect(),
        ),
    ];
    let progress = std::io::stderr()
        .is_terminal()
        .then(|| indicatif::ProgressBar::new(figs.len() as u64));
    let mut out = Vec::new();
    for (file, title, unit, lines) in &figs {
        let path = dir.join(file);
        figure(
            &path,
            size,
            title,
            unit,
            &s.t,
            lines,
            s.fault_at,
            &fault_label,
        )?;
        out.push(path);
        if let Some(p) = &progress {
            p.inc(1);
        }
    }
    if let Some(p) = progress {
        p.finish_and_clear();
    }
    // the vehicle the bag flew (the plant's latched robot_description carries its file)
    let descriptions: Vec<(u64, multirotor_msgs::std_msgs::String)> =
        bag.decode("robot_description").unwrap_or_default();
    if let Some(file) = descriptions
        .last()
        .and_then(|(_, d)| multirotor_ros::convert::vehicle_file_of_urdf(&d.data))
    {
        let path = dir.join("vehicle.yaml");
        std::fs::write(&path, file).map_err(|e| BagError::io(&path, e))?;
        out.push(path);
    }
    Ok(out)
}

/// Run `bag plot`.
pub fn run(a: PlotArgs) -> Result<(), BagError> {
    if a.width < 200 || a.height < 150 || a.width > 8000 || a.height > 8000 {
        return Err(BagError::Usage(
            "--width/--height must be within 200x150 and 8000x8000".into(),
        ));
    }
    let bag = read_bag(&a.file)?;
    for p in plot_bag(&bag, &a.output, (a.width, a.height))? {
        println!("{}", p.display());
    }
    Ok(())
}
