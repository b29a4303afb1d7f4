//! The map as one PNG: a panel per frame, a column per fault set (in the
//! sweep's order: by number of failures, then motors), a row per
//! disturbance, each cell coloured by the flight's outcome. Drawn with
//! plotters and the embedded DejaVu font, as `bag plot` draws.

use std::path::Path;
use std::sync::Once;

use multirotor_model::sweep::{Class, Disturbance, Outcome, Row};
use multirotor_model::ModelError;
use plotters::prelude::*;

use super::file_error;

fn register_font() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // the embedded font is valid; if registration failed anyway the map
        // comes out without text rather than not at all
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
    });
}

/// The colour of a cell and the legend's entries.
const INFEASIBLE: RGBColor = RGBColor(150, 150, 150);
const MISSING: RGBColor = RGBColor(255, 255, 255);

fn colour(o: Outcome) -> RGBColor {
    match o {
        Outcome::Held => RGBColor(44, 160, 44),
        Outcome::HeldSpinning => RGBColor(31, 119, 180),
        Outcome::Landed => RGBColor(255, 187, 51),
        Outcome::Landing => RGBColor(255, 226, 153),
        Outcome::Crashed => RGBColor(214, 39, 40),
        Outcome::Lost => RGBColor(148, 103, 189),
    }
}

fn cell_colour(r: &Row) -> RGBColor {
    if r.class == Class::Infeasible && r.outcome == Outcome::Crashed {
        INFEASIBLE
    } else {
        colour(r.outcome)
    }
}

const WIDTH: u32 = 1500;
const LEFT: i32 = 130;
const RIGHT: i32 = 20;
const ROW_H: i32 = 16;
const TITLE_H: i32 = 26;
const LABELS_H: i32 = 40;
const GAP: i32 = 16;

/// One frame's panel: its fault sets (labels, failure counts) and the
/// disturbances flown, with the rows.
struct Panel<'a> {
    frame: &'a str,
    sets: Vec<&'a str>,
    disturbances: Vec<Disturbance>,
    rows: Vec<&'a Row>,
}

fn panels(rows: &[Row]) -> Vec<Panel<'_>> {
    let mut out: Vec<Panel> = Vec::new();
    for r in rows {
        let p = match out.iter_mut().position(|p| p.frame == r.frame) {
            Some(i) => &mut out[i],
            None => {
                out.push(Panel {
                    frame: &r.frame,
                    sets: Vec::new(),
                    disturbances: Vec::new(),
                    rows: Vec::new(),
                });
                out.last_mut().expect("just pushed")
            }
        };
        if !p.sets.contains(&r.failed.as_str()) {
            p.sets.push(&r.failed);
        }
        if !p.disturbances.contains(&r.disturbance) {
            p.disturbances.push(r.disturbance);
        }
        p.rows.push(r);
    }
    for p in &mut out {
        p.disturbances
            .sort_by_key(|d| Disturbance::every().position(|x| x == *d));
    }
    out
}

fn panel_height(p: &Panel) -> i32 {
    TITLE_H + ROW_H * p.disturbances.len() as i32 + LABELS_H + GAP
}

/// Draw the map of `rows` into `path`.
pub fn draw(path: &Path, rows: &[Row]) -> Result<(), ModelError> {
    register_font();
    let err = |e: DrawingAreaErrorKind<_>| file_error(path, e);
    let panels = panels(rows);
    let legend_h = 60;
    let height = 40 + panels.iter().map(panel_height).sum::<i32>() + legend_h;
    let root = BitMapBackend::new(path, (WIDTH, height.max(100) as u32)).into_drawing_area();
    root.fill(&WHITE).map_err(err)?;
    let title = ("sans-serif", 22).into_font();
    let text = ("sans-serif", 14).into_font();
    let small = ("sans-serif", 11).into_font();
    root.draw(&Text::new(
        format!(
            "Fault-tolerance map: {} flights, fault sets × disturbance, coloured by outcome",
            rows.len()
        ),
        (LEFT, 10),
        title.clone(),
    ))
    .map_err(err)?;
    let mut y = 40;
    for p in &panels {
        let n = p.sets.len().max(1) as f64;
        // column i spans [col(i), col(i + 1)): the panel fills the width
        let span = f64::from(WIDTH as i32 - LEFT - RIGHT);
        let col = |i: usize| LEFT + (i as f64 * span / n).round() as i32;
        let cell_w = (span / n) as i32;
        let held = p
            .sets
            .iter()
            .filter(|s| p.rows.iter().filter(|r| r.failed == **s).all(|r| r.held))
            .count();
        root.draw(&Text::new(
            format!(
                "{}: {} fault sets, {} held from every disturbance",
                p.frame,
                p.sets.len(),
                held
            ),
            (LEFT, y + 4),
            text.clone(),
        ))
        .map_err(err)?;
        let top = y + TITLE_H;
        for (k, d) in p.disturbances.iter().enumerate() {
            let yk = top + k as i32 * ROW_H;
            root.draw(&Text::new(d.name(), (8, yk + 2), small.clone()))
                .map_err(err)?;
            for (i, set) in p.sets.iter().enumerate() {
                let (x, x_next) = (col(i), col(i + 1));
                let c = p
                    .rows
                    .iter()
                    .find(|r| r.failed == *set && r.disturbance == *d)
                    .map_or(MISSING, |r| cell_colour(r));
                root.draw(&Rectangle::new(
                    [(x, yk), (x_next.max(x + 2) - 1, yk + ROW_H - 2)],
                    c.filled(),
                ))
                .map_err(err)?;
            }
        }
        // under the cells: the failure count n of each group of columns,
        // and the fault sets themselves where there is room
        let bottom = top + ROW_H * p.disturbances.len() as i32;
        let mut start = 0;
        while start < p.sets.len() {
            let count = |s: &str| s.split_whitespace().count();
            let nf = count(p.sets[start]);
            let end = (start..p.sets.len())
                .find(|&i| count(p.sets[i]) != nf)
                .unwrap_or(p.sets.len());
            let (x0, x1) = (col(start), col(end));
            root.draw(&PathElement::new(
                vec![(x0, bottom + 2), (x0, bottom + 8)],
                BLACK.stroke_width(1),
            ))
            .map_err(err)?;
            let label = if x1 - x0 > 40 {
                format!("n = {nf}")
            } else {
                format!("{nf}")
            };
            root.draw(&Text::new(
                label,
                ((x0 + x1) / 2 - 12, bottom + 6),
                small.clone(),
            ))
            .map_err(err)?;
            if cell_w >= 24 {
                for i in start..end {
                    let s = p.sets[i].replace(' ', ",");
                    let s = if s.is_empty() { "–".to_string() } else { s };
                    root.draw(&Text::new(
                        s,
                        (col(i) + 1, bottom + 22),
                        ("sans-serif", 9).into_font(),
                    ))
                    .map_err(err)?;
                }
            }
            start = end;
        }
        y += panel_height(p);
    }
    // the legend
    let mut x = LEFT;
    let entries: Vec<(String, RGBColor)> = Outcome::ALL
        .iter()
        .map(|&o| (o.name().replace('_', " "), colour(o)))
        .chain([("infeasible (falls)".to_string(), INFEASIBLE)])
        .collect();
    for (name, c) in entries {
        root.draw(&Rectangle::new([(x, y), (x + 18, y + 14)], c.filled()))
            .map_err(err)?;
        root.draw(&Text::new(name.clone(), (x + 24, y), text.clone()))
            .map_err(err)?;
        x += 34 + 9 * name.chars().count() as i32;
    }
    root.present().map_err(err)?;
    Ok(())
}
