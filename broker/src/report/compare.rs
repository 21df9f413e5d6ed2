//! Figures of chosen quantities, for one run or several laid side by side
//! (`platoon report A.log B.log --plot gaps,ttc --svg cmp.svg`).
//!
//! Comparing controllers means looking at two runs of the same platoon at once, so every
//! panel overlays the runs: with several runs each run has one colour (all its vehicles
//! in it, the leader thicker) and the legend names the runs; with one run each vehicle
//! has its colour of the paper's figure. The runs must have the same number of vehicles.
//!
//! Panels ([`PanelKind`]), stacked over a shared time axis (the string-stability panel
//! has the follower index as its axis instead):
//! gaps, speeds, accelerations, inputs, time to collision (where closing in; clipped at
//! [`TTC_CAP`] s), spacing error e = gap - (tau v + d_s), and string stability: each
//! follower's spacing-error norm sqrt(ts sum e^2), so an error that grows down the string
//! shows as a rising line.

use std::convert::Infallible;

use plotters::coord::Shift;
use plotters::prelude::*;

use platoon_shared::config::ScenarioConfig;
use platoon_shared::metrics::{sampling_time, FollowerMetrics};
use platoon_shared::runlog::RunLog;

use super::csv::{visit_rows, Row};
use super::figure::{self, vehicle_rgb, DrawResult, Figure};
use super::{Report, ReportError};

/// Width of a comparison figure (px).
pub const WIDTH: u32 = 1200;
/// Height of one panel (px).
pub const PANEL_H: u32 = 300;
/// Time-to-collision values above this (s) are drawn at it.
pub const TTC_CAP: f64 = 20.0;

const FONT: &str = "sans-serif";
const HEAD_H: u32 = 96;

/// A panel of the figure.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum PanelKind {
    /// Follower gaps (m).
    Gaps,
    /// Speeds (m/s).
    Speeds,
    /// Accelerations (m/s^2).
    Accels,
    /// Applied inputs (m/s^2).
    Inputs,
    /// Time to collision while closing in (s).
    Ttc,
    /// Spacing error gap - (tau v + d_s) (m).
    SpacingError,
    /// Spacing-error norm per follower.
    StringStability,
    /// All of the above.
    All,
}

impl PanelKind {
    /// Every panel, in drawing order.
    pub const EVERY: [PanelKind; 7] = [
        PanelKind::Gaps,
        PanelKind::Speeds,
        PanelKind::Accels,
        PanelKind::Inputs,
        PanelKind::Ttc,
        PanelKind::SpacingError,
        PanelKind::StringStability,
    ];

    /// The y-axis description.
    pub fn label(self) -> &'static str {
        match self {
            PanelKind::Gaps => "gap d_i [m]",
            PanelKind::Speeds => "speed v_i [m/s]",
            PanelKind::Accels => "acceleration a_i [m/s^2]",
            PanelKind::Inputs => "input u_i [m/s^2]",
            PanelKind::Ttc => "time to collision [s], <= 20",
            PanelKind::SpacingError => "spacing error e_i [m]",
            PanelKind::StringStability => "||e_i||_2 [m s^0.5]",
            PanelKind::All => "",
        }
    }

    /// `kinds` with `All` expanded and repeats dropped, in drawing order; every panel
    /// when `kinds` is empty.
    pub fn resolve(kinds: &[PanelKind]) -> Vec<PanelKind> {
        let all = kinds.is_empty() || kinds.contains(&PanelKind::All);
        PanelKind::EVERY
            .into_iter()
            .filter(|k| all || kinds.contains(k))
            .collect()
    }
}

/// One run of a comparison: its legend name, log and scenario.
pub struct Run<'a> {
    /// The legend's name of the run.
    pub name: String,
    /// The log.
    pub log: &'a RunLog,
    /// Its scenario.
    pub config: &'a ScenarioConfig,
    /// Its followers' metrics (the string-stability panel draws their spacing-error norm).
    pub followers: &'a [FollowerMetrics],
}

impl<'a> Run<'a> {
    /// The run of `report`, named `name`.
    pub fn of(name: String, report: &'a Report) -> Self {
        Run {
            name,
            log: &report.log,
            config: &report.config,
            followers: &report.metrics.followers,
        }
    }
}

/// A line: (run, vehicle, points).
pub type Line = (usize, usize, Vec<(f64, f64)>);

/// The value a time-series panel of `kind` draws for a row of the run's table (the CSV
/// rows: one definition of gap, spacing error and TTC for both).
fn value(kind: PanelKind, row: &Row) -> Option<f64> {
    match kind {
        PanelKind::Gaps => row.gap,
        PanelKind::Speeds => Some(row.speed),
        PanelKind::Accels => Some(row.accel),
        PanelKind::Inputs => row.input,
        PanelKind::Ttc => row.ttc.map(|t| t.min(TTC_CAP)),
        PanelKind::SpacingError => row.spacing_error,
        PanelKind::StringStability | PanelKind::All => None,
    }
}

/// The lines of a time-series panel, each vehicle's in turn.
fn series(runs: &[Run<'_>], kind: PanelKind) -> Vec<Line> {
    let first = usize::from(matches!(
        kind,
        PanelKind::Gaps | PanelKind::Ttc | PanelKind::SpacingError
    ));
    let mut lines = Vec::new();
    for (r, run) in runs.iter().enumerate() {
        let n = run.log.header.vehicles as usize;
        // A quantity undefined at some ticks (TTC while not closing in) is drawn as
        // separate segments, never bridged across the gap.
        let mut segments: Vec<Vec<Vec<(f64, f64)>>> = vec![vec![Vec::new()]; n];
        let Ok(()) = visit_rows(
            run.log,
            run.config,
            false,
            |row| -> Result<(), Infallible> {
                let Some(vehicle) = segments
                    .get_mut(row.vehicle)
                    .filter(|_| row.vehicle >= first)
                else {
                    return Ok(());
                };
                let point = value(kind, &row).filter(|y| y.is_finite() && row.time_s.is_finite());
                match (point, vehicle.last_mut()) {
                    (Some(y), Some(open)) => open.push((row.time_s, y)),
                    (None, Some(open)) if !open.is_empty() => vehicle.push(Vec::new()),
                    _ => {}
                }
                Ok(())
            },
        );
        for (i, vehicle) in segments.into_iter().enumerate() {
            lines.extend(
                vehicle
                    .into_iter()
                    .filter(|s| !s.is_empty())
                    .map(|s| (r, i, s)),
            );
        }
    }
    lines
}

/// Each run's spacing-error norm per follower, as its metrics give it:
/// (run, 0, [(follower, norm)]).
pub fn string_norms(runs: &[Run<'_>]) -> Vec<Line> {
    runs.iter()
        .enumerate()
        .map(|(r, run)| {
            let pts = run
                .followers
                .iter()
                .filter_map(|f| {
                    let norm = f.spacing_error_l2.filter(|n| n.is_finite())?;
                    Some((f64::from(f.follower), norm))
                })
                .collect();
            (r, 0, pts)
        })
        .collect()
}

fn range(lines: &[Line], include_zero: bool) -> (f64, f64) {
    let ys = lines.iter().flat_map(|l| l.2.iter().map(|p| p.1));
    let (lo, hi) = ys.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), y| {
        (lo.min(y), hi.max(y))
    });
    let (lo, hi) = if include_zero {
        (lo.min(0.0), hi.max(0.0))
    } else {
        (lo, hi)
    };
    if !(lo.is_finite() && hi.is_finite()) {
        return (-1.0, 1.0);
    }
    let pad = ((hi - lo) * 0.06).max(0.5);
    (lo - pad, hi + pad)
}

/// The colour of vehicle `vehicle` of run `run` among `runs` runs.
fn colour(runs: usize, run: usize, vehicle: usize) -> RGBColor {
    let (r, g, b) = if runs == 1 {
        vehicle_rgb(vehicle)
    } else {
        vehicle_rgb(run + 1)
    };
    RGBColor(r, g, b)
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    kind: PanelKind,
    runs: &[Run<'_>],
    x_max: f64,
) -> DrawResult<DB> {
    let strings = kind == PanelKind::StringStability;
    let lines = if strings {
        string_norms(runs)
    } else {
        series(runs, kind)
    };
    let (y_lo, y_hi) = range(&lines, true);
    let n = runs.first().map_or(1, |r| r.log.header.vehicles as usize);
    let x = if strings {
        0.5..(n as f64 - 0.5).max(1.5)
    } else {
        0.0..x_max
    };
    let mut chart = ChartBuilder::on(area)
        .margin_left(12)
        .margin_right(30)
        .margin_top(14)
        .x_label_area_size(52)
        .y_label_area_size(84)
        .build_cartesian_2d(x, y_lo..y_hi)?;
    let plain = |v: &f64| format!("{}", (v * 1e6).round() / 1e6);
    let follower = |v: &f64| {
        let r = v.round();
        if (v - r).abs() < 1e-9 && r >= 1.0 {
            format!("{r:.0}")
        } else {
            String::new()
        }
    };
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(kind.label())
        .x_desc(if strings { "follower i" } else { "time t [s]" })
        .label_style((FONT, 18))
        .axis_desc_style((FONT, 20))
        .bold_line_style(RGBColor(0xD0, 0xD0, 0xD0))
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0))
        .y_label_formatter(&plain);
    if strings {
        mesh.x_labels(n.max(2)).x_label_formatter(&follower);
    } else {
        mesh.x_labels(13).x_label_formatter(&plain);
    }
    mesh.draw()?;
    for (r, i, pts) in &lines {
        let c = colour(runs.len(), *r, *i);
        let width = if *i == 0 && !strings { 3 } else { 2 };
        chart.draw_series(LineSeries::new(pts.iter().copied(), c.stroke_width(width)))?;
        if strings {
            chart.draw_series(pts.iter().map(|&p| Circle::new(p, 5, c.filled())))?;
        }
    }
    Ok(())
}

/// Draws the panels `kinds` of `runs` on `root`.
pub fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    runs: &[Run<'_>],
    kinds: &[PanelKind],
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let (head, body) = root.split_vertically(HEAD_H);
    let title = match runs {
        [one] => format!("Run {}", one.log.header.run_id),
        _ => format!("{} runs compared", runs.len()),
    };
    head.draw(&Text::new(
        title,
        (24, 12),
        (FONT, 28).into_font().style(FontStyle::Bold),
    ))?;
    let legend =
        TextStyle::from((FONT, 19).into_font()).pos(plotters::style::text_anchor::Pos::new(
            plotters::style::text_anchor::HPos::Left,
            plotters::style::text_anchor::VPos::Center,
        ));
    let mut x = 24;
    for (r, run) in runs.iter().enumerate() {
        let y = 66;
        let label = if runs.len() == 1 {
            format!("{} (one colour per vehicle)", run.name)
        } else {
            format!("{} ({})", run.name, run.config.controller.name())
        };
        head.draw(&PathElement::new(
            vec![(x, y), (x + 26, y)],
            colour(runs.len(), r, 1).stroke_width(4),
        ))?;
        head.draw(&Text::new(label.clone(), (x + 32, y), legend.clone()))?;
        x += 60 + 10 * label.len() as i32;
    }
    let x_max = runs
        .iter()
        .filter_map(|run| {
            let ts = sampling_time(run.log, run.config);
            run.log.ticks.last().map(|r| (r.tick as f64 + 1.0) * ts)
        })
        .fold(0.0, f64::max);
    let x_max = if x_max.is_finite() && x_max > 0.0 {
        x_max
    } else {
        1.0
    };
    let areas = body.split_evenly((kinds.len().max(1), 1));
    for (area, &kind) in areas.iter().zip(kinds) {
        draw_panel(area, kind, runs, x_max)?;
    }
    Ok(())
}

/// The height of a figure of `panels` panels.
pub fn height(panels: usize) -> u32 {
    HEAD_H + PANEL_H * panels.max(1) as u32
}

/// Checks that `runs` can share a figure: the same number of vehicles.
pub fn check_runs(runs: &[Run<'_>]) -> Result<(), String> {
    let Some(first) = runs.first() else {
        return Err("no run to draw".into());
    };
    let n = first.log.header.vehicles;
    match runs.iter().find(|r| r.log.header.vehicles != n) {
        Some(other) => Err(format!(
            "{} has {} vehicles, {} has {n}: runs compared must have as many",
            other.name, other.log.header.vehicles, first.name
        )),
        None => Ok(()),
    }
}

/// The figure of `kinds` for `runs`.
pub struct Comparison<'a> {
    /// The runs, drawn in this order.
    pub runs: &'a [Run<'a>],
    /// The panels, top first.
    pub kinds: &'a [PanelKind],
}

impl Figure for Comparison<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, height(self.kinds.len()))
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw(root, self.runs, self.kinds)
    }
}

/// Writes the figure of `kinds` for `runs` to `path`, SVG or PNG by its extension.
pub fn write(
    runs: &[Run<'_>],
    kinds: &[PanelKind],
    path: &std::path::Path,
) -> Result<(), ReportError> {
    check_runs(runs).map_err(ReportError::Inconsistent)?;
    figure::write_file(&Comparison { runs, kinds }, path)
}
