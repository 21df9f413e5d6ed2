//! The seed paper's figure of a run, as SVG: four stacked panels over a shared time axis.
//!
//! 1. gap d_i(t) (m) of every follower, with the collision threshold d = 0 dashed and every
//!    collision episode marked by a red dashed vertical line and a red ring at the
//!    offending gap;
//! 2. speed v_i(t) (m/s) of every vehicle;
//! 3. acceleration a_i(t) (m/s^2) of every vehicle;
//! 4. emergency-braking flag xi_E of every follower, 0 or 1, drawn as steps over the tick
//!    it was applied ([t ts, (t + 1) ts)) and lifted by [`EMERGENCY_OFFSET`] per follower
//!    so that overlapping flags stay visible.
//!
//! States are drawn at the time they hold, (tick + 1) ts (the record of tick t holds the
//! state after its update). Each vehicle keeps one colour in every panel ([`vehicle_rgb`]:
//! the leader near-black, the followers the non-red colours of the usual ten-colour
//! palette, red being reserved for collisions); a legend row under the title names them.
//! The title gives the run id, controller, tau, communication period, loss, seed, and
//! how many ticks the log holds. Where the safety shield lowered some follower's input,
//! every panel is shaded ([`SHIELD_RGB`]) over those ticks, and the legend row says so.
//!
//! Structure of the SVG (what tests rely on): one `<polyline>` per vehicle per panel in
//! which it appears, plus one per vehicle for its legend swatch, each with the vehicle's
//! colour as `stroke`; the axis descriptions are `<text>` elements ([`PANEL_LABELS`],
//! [`TIME_LABEL`]). Text needs no font files: SVG text is rendered by the viewer.

use std::path::Path;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::text_anchor::{HPos, Pos, VPos};

use platoon_shared::config::ScenarioConfig;
use platoon_shared::runlog::RunLog;

use super::ReportError;
use platoon_shared::metrics::{sampling_time, EpisodeTracker};

/// Width of the figure (px).
pub const WIDTH: u32 = 1200;
/// Height of the figure (px).
pub const HEIGHT: u32 = 1400;
/// The y-axis descriptions, top panel first.
pub const PANEL_LABELS: [&str; 4] = [
    "gap d_i [m]",
    "speed v_i [m/s]",
    "acceleration a_i [m/s^2]",
    "emergency flag xi_E [-]",
];
/// The x-axis description (bottom panel).
pub const TIME_LABEL: &str = "time t [s]";
/// Vertical lift of follower i's emergency flag: (i - 1) times this.
pub const EMERGENCY_OFFSET: f64 = 0.03;

const FONT: &str = "sans-serif";
const TITLE_H: u32 = 78;
const LEGEND_ROW_H: u32 = 28;
const LEGEND_PER_ROW: usize = 10;
const COLLISION_RGB: RGBColor = RGBColor(0xE0, 0x00, 0x00);
/// The shade of the ticks in which the safety shield lowered some follower's input.
pub const SHIELD_RGB: RGBColor = RGBColor(0xFF, 0xE0, 0xA0);

/// The colour of vehicle `i` (0 = leader), the same in every panel.
pub fn vehicle_rgb(i: usize) -> (u8, u8, u8) {
    const PALETTE: [(u8, u8, u8); 10] = [
        (0x22, 0x22, 0x22), // leader
        (0x1F, 0x77, 0xB4),
        (0xFF, 0x7F, 0x0E),
        (0x2C, 0xA0, 0x2C),
        (0x94, 0x67, 0xBD),
        (0x8C, 0x56, 0x4B),
        (0xE3, 0x77, 0xC2),
        (0x7F, 0x7F, 0x7F),
        (0xBC, 0xBD, 0x22),
        (0x17, 0xBE, 0xCF),
    ];
    if let Some(c) = PALETTE.get(i) {
        return *c;
    }
    // Beyond ten vehicles: hues spread by the golden angle, never pure red.
    let hue = (30.0 + 137.508 * (i - PALETTE.len()) as f64) % 330.0 + 15.0;
    let c = HSLColor(hue / 360.0, 0.65, 0.42).to_backend_color().rgb;
    (c.0, c.1, c.2)
}

/// `vehicle_rgb(i)` as the SVG `stroke` value plotters writes (`#RRGGBB`, upper case).
pub fn vehicle_stroke(i: usize) -> String {
    let (r, g, b) = vehicle_rgb(i);
    format!("#{r:02X}{g:02X}{b:02X}")
}

fn colour(i: usize) -> RGBColor {
    let (r, g, b) = vehicle_rgb(i);
    RGBColor(r, g, b)
}

/// The title lines of the figure.
fn title_lines(log: &RunLog, cfg: &ScenarioConfig) -> (String, String) {
    let h = &log.header;
    let ts = sampling_time(log, cfg);
    let p = ((cfg.comm_period / ts).round() as u64).max(1);
    let first = format!(
        "Platoon run {} ({}): controller {}",
        h.run_id,
        h.source,
        cfg.controller.name()
    );
    let mut second = format!(
        "tau = {} s  |  comm period t_c = {} s (P = {} ticks)  |  loss p = {}  |  seed {}  |  {} vehicles  |  N = {}  |  ts = {} s  |  {} of {} ticks",
        cfg.tau, cfg.comm_period, p, cfg.loss, h.seed, h.vehicles, cfg.horizon, ts,
        log.ticks.len(), h.ticks_planned
    );
    if log.truncated {
        second.push_str("  |  TRUNCATED LOG");
    }
    (first, second)
}

/// A panel: its lines (vehicle, points) and its y range.
struct Panel {
    label: &'static str,
    lines: Vec<(usize, Vec<(f64, f64)>)>,
    y: (f64, f64),
    emergency: bool,
}

fn data_range(lines: &[(usize, Vec<(f64, f64)>)], include_zero: bool) -> (f64, f64) {
    let mut lo = f64::INFINITY;
    let mut hi = f64::NEG_INFINITY;
    for (_, pts) in lines {
        for &(_, y) in pts {
            lo = lo.min(y);
            hi = hi.max(y);
        }
    }
    if include_zero {
        lo = lo.min(0.0);
        hi = hi.max(0.0);
    }
    if !lo.is_finite() || !hi.is_finite() {
        return (-1.0, 1.0);
    }
    let span = hi - lo;
    if span < 1e-9 {
        return (lo - 1.0, hi + 1.0);
    }
    (lo - 0.06 * span, hi + 0.06 * span)
}

fn build_panels(log: &RunLog, ts: f64) -> [Panel; 4] {
    let n = log.header.vehicles as usize;
    let finite = |pts: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
        pts.into_iter()
            .filter(|(x, y)| x.is_finite() && y.is_finite())
            .collect()
    };
    let series = |i: usize, f: &dyn Fn(&platoon_shared::runlog::VehicleTick) -> Option<f64>| {
        finite(
            log.ticks
                .iter()
                .filter_map(|r| {
                    let v = r.vehicles.get(i)?;
                    Some(((r.tick as f64 + 1.0) * ts, f(v)?))
                })
                .collect(),
        )
    };
    let gap: Vec<_> = (1..n).map(|i| (i, series(i, &|v| v.gap))).collect();
    let speed: Vec<_> = (0..n).map(|i| (i, series(i, &|v| Some(v.speed)))).collect();
    let accel: Vec<_> = (0..n).map(|i| (i, series(i, &|v| Some(v.accel)))).collect();
    let emergency: Vec<_> = (1..n)
        .map(|i| {
            let lift = EMERGENCY_OFFSET * (i - 1) as f64;
            let mut pts = Vec::with_capacity(2 * log.ticks.len());
            for r in &log.ticks {
                if let Some(v) = r.vehicles.get(i) {
                    let y = f64::from(u8::from(v.mode)) + lift;
                    pts.push((r.tick as f64 * ts, y));
                    pts.push(((r.tick as f64 + 1.0) * ts, y));
                }
            }
            (i, finite(pts))
        })
        .collect();
    let followers = n.saturating_sub(1) as f64;
    [
        Panel {
            label: PANEL_LABELS[0],
            y: data_range(&gap, true),
            lines: gap,
            emergency: false,
        },
        Panel {
            label: PANEL_LABELS[1],
            y: data_range(&speed, true),
            lines: speed,
            emergency: false,
        },
        Panel {
            label: PANEL_LABELS[2],
            y: data_range(&accel, true),
            lines: accel,
            emergency: false,
        },
        Panel {
            label: PANEL_LABELS[3],
            y: (
                -0.1,
                1.0 + EMERGENCY_OFFSET * (followers - 1.0).max(0.0) + 0.12,
            ),
            lines: emergency,
            emergency: true,
        },
    ]
}

/// What drawing on backend `DB` gives.
pub type DrawResult<DB> = Result<(), DrawingAreaErrorKind<<DB as DrawingBackend>::ErrorType>>;

/// What is drawn over (collisions) and under (the shield) the lines.
struct Overlays {
    /// Collision markers: (time, gap, follower).
    marks: Vec<(f64, f64, u32)>,
    /// Time spans in which the shield lowered some follower's input.
    shield: Vec<(f64, f64)>,
}

/// The spans of consecutive ticks in which some follower's shield acted.
fn shield_spans(log: &RunLog, ts: f64) -> Vec<(f64, f64)> {
    let mut spans: Vec<(f64, f64)> = Vec::new();
    for r in &log.ticks {
        if !r.vehicles.iter().any(|v| v.shield.is_some_and(|s| s.acted)) {
            continue;
        }
        let (t0, t1) = (r.tick as f64 * ts, (r.tick as f64 + 1.0) * ts);
        match spans.last_mut() {
            Some(last) if (last.1 - t0).abs() < 1e-9 * ts.max(1.0) => last.1 = t1,
            _ => spans.push((t0, t1)),
        }
    }
    spans
}

fn draw_panel<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    panel: &Panel,
    x_max: f64,
    bottom: bool,
    overlays: &Overlays,
) -> DrawResult<DB> {
    let marks = &overlays.marks;
    let mut chart = ChartBuilder::on(area)
        .margin_left(12)
        .margin_right(30)
        .margin_top(14)
        .margin_bottom(4)
        .x_label_area_size(if bottom { 62 } else { 30 })
        .y_label_area_size(84)
        .build_cartesian_2d(0f64..x_max, panel.y.0..panel.y.1)?;

    let flag_labels = |y: &f64| {
        if (y - y.round()).abs() < 1e-9 && (0.0..=1.0).contains(&y.round()) {
            format!("{:.0}", y.round())
        } else {
            String::new()
        }
    };
    let plain = |y: &f64| {
        let r = (y * 1e6).round() / 1e6;
        format!("{r}")
    };
    let mut mesh = chart.configure_mesh();
    mesh.y_desc(panel.label)
        .label_style((FONT, 19))
        .axis_desc_style((FONT, 22))
        .bold_line_style(RGBColor(0xD0, 0xD0, 0xD0))
        .light_line_style(RGBColor(0xF0, 0xF0, 0xF0))
        .x_labels(13)
        .x_label_formatter(&plain)
        .y_labels(if panel.emergency { 12 } else { 8 });
    if panel.emergency {
        mesh.y_label_formatter(&flag_labels);
    } else {
        mesh.y_label_formatter(&plain);
    }
    if bottom {
        mesh.x_desc(TIME_LABEL);
    }
    mesh.draw()?;

    let (y_lo, y_hi) = panel.y;
    chart.draw_series(
        overlays
            .shield
            .iter()
            .map(|&(t0, t1)| Rectangle::new([(t0, y_lo), (t1, y_hi)], SHIELD_RGB.filled())),
    )?;
    if panel.label == PANEL_LABELS[0] && y_lo < 0.0 && y_hi > 0.0 {
        chart.draw_series(DashedLineSeries::new(
            vec![(0.0, 0.0), (x_max, 0.0)],
            6,
            5,
            RGBColor(0x90, 0x90, 0x90).stroke_width(1),
        ))?;
        chart.draw_series(std::iter::once(Text::new(
            "d = 0 (collision)",
            (x_max * 0.005, 0.0),
            (FONT, 16)
                .into_font()
                .color(&RGBColor(0x70, 0x70, 0x70))
                .pos(Pos::new(HPos::Left, VPos::Bottom)),
        )))?;
    }
    for (i, pts) in &panel.lines {
        let width = if *i == 0 { 3 } else { 2 };
        chart.draw_series(LineSeries::new(
            pts.iter().copied(),
            colour(*i).stroke_width(width),
        ))?;
    }
    // Collision markers on top of the lines, in the gap panel only.
    if panel.label == PANEL_LABELS[0] {
        for (k, &(t, gap, follower)) in marks.iter().enumerate() {
            chart.draw_series(DashedLineSeries::new(
                vec![(t, y_lo), (t, y_hi)],
                8,
                4,
                COLLISION_RGB.stroke_width(2),
            ))?;
            chart.draw_series(std::iter::once(Circle::new(
                (t, gap),
                7,
                COLLISION_RGB.stroke_width(3),
            )))?;
            if marks.len() <= 12 {
                // Stagger the labels so neighbouring collisions stay readable.
                let frac = 0.97 - 0.075 * (k % 6) as f64;
                chart.draw_series(std::iter::once(Text::new(
                    format!("collision f{follower}"),
                    (t + 0.004 * x_max, y_lo + frac * (y_hi - y_lo)),
                    (FONT, 17)
                        .into_font()
                        .style(FontStyle::Bold)
                        .color(&COLLISION_RGB)
                        .pos(Pos::new(HPos::Left, VPos::Top)),
                )))?;
            }
        }
    }
    Ok(())
}

fn draw<DB: DrawingBackend>(
    root: &DrawingArea<DB, Shift>,
    log: &RunLog,
    cfg: &ScenarioConfig,
) -> DrawResult<DB> {
    root.fill(&WHITE)?;
    let ts = sampling_time(log, cfg);
    let n = log.header.vehicles as usize;
    let spans = shield_spans(log, ts);
    let rows = n.div_ceil(LEGEND_PER_ROW).max(1) as u32;
    // The shield's shade gets a legend row of its own.
    let legend_rows = rows + u32::from(!spans.is_empty());
    let head_h = TITLE_H + legend_rows * LEGEND_ROW_H + 6;
    let (head, body) = root.split_vertically(head_h);

    let (first, second) = title_lines(log, cfg);
    head.draw(&Text::new(
        first,
        (24, 14),
        (FONT, 30).into_font().style(FontStyle::Bold),
    ))?;
    head.draw(&Text::new(second, (24, 52), (FONT, 19)))?;

    // Legend: one swatch per vehicle, ten per row.
    let legend_font =
        || TextStyle::from((FONT, 20).into_font()).pos(Pos::new(HPos::Left, VPos::Center));
    head.draw(&Text::new(
        "vehicle:",
        (24, (TITLE_H + 12) as i32),
        legend_font(),
    ))?;
    let mut x = 0;
    for i in 0..n {
        let (row, col) = ((i / LEGEND_PER_ROW) as i32, i % LEGEND_PER_ROW);
        if col == 0 {
            x = 130;
        }
        let y = (TITLE_H + 12) as i32 + row * LEGEND_ROW_H as i32;
        let width = if i == 0 { 4 } else { 3 };
        head.draw(&PathElement::new(
            vec![(x, y), (x + 26, y)],
            colour(i).stroke_width(width),
        ))?;
        let label = if i == 0 {
            "0 leader".to_string()
        } else {
            format!("{i}")
        };
        head.draw(&Text::new(label, (x + 32, y), legend_font()))?;
        x += if i == 0 { 150 } else { 90 };
    }

    let panels = build_panels(log, ts);
    let x_max = (log.ticks.last().map_or(0.0, |r| (r.tick as f64 + 1.0) * ts)).max(ts);
    let x_max = if x_max.is_finite() && x_max > 0.0 {
        x_max
    } else {
        1.0
    };
    let marks = {
        // Episodes from the gaps, as in the metrics, marked at their first gap.
        let mut episodes = EpisodeTracker::new(n);
        let mut m = Vec::new();
        for r in &log.ticks {
            for c in episodes.observe_record(r) {
                let gap = r.vehicles[c.follower as usize].gap.unwrap_or(0.0);
                m.push(((r.tick as f64 + 1.0) * ts, gap, c.follower));
            }
        }
        m
    };
    let overlays = Overlays {
        marks,
        shield: spans,
    };
    if !overlays.shield.is_empty() {
        let y = (TITLE_H + 12 + rows * LEGEND_ROW_H) as i32;
        let x = 130;
        head.draw(&Rectangle::new(
            [(x, y - 9), (x + 26, y + 9)],
            SHIELD_RGB.filled(),
        ))?;
        head.draw(&Text::new("shield acted", (x + 32, y), legend_font()))?;
    }

    let body_h = HEIGHT.saturating_sub(head_h);
    let extra_bottom = 32;
    let h = (body_h.saturating_sub(extra_bottom) / 4) as i32;
    let mut rest = body;
    for (k, panel) in panels.iter().enumerate() {
        let bottom = k == panels.len() - 1;
        let area = if bottom {
            rest.clone()
        } else {
            let (a, b) = rest.split_vertically(h);
            rest = b;
            a
        };
        draw_panel(&area, panel, x_max, bottom, &overlays)?;
    }
    Ok(())
}

/// A figure plotters can draw on any backend: the paper's figure of a run
/// ([`PaperFigure`]) and the comparison figure (`compare`). SVG text, SVG and PNG files
/// are made from it in one place ([`svg_text`], [`write_file`]).
pub trait Figure {
    /// Width and height (px).
    fn size(&self) -> (u32, u32);
    /// Draws the figure on `root`.
    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB>;
}

/// The seed paper's four-panel figure of one run.
pub struct PaperFigure<'a> {
    /// The run's log.
    pub log: &'a RunLog,
    /// Its scenario.
    pub config: &'a ScenarioConfig,
}

impl Figure for PaperFigure<'_> {
    fn size(&self) -> (u32, u32) {
        (WIDTH, HEIGHT)
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> DrawResult<DB> {
        draw(root, self.log, self.config)
    }
}

/// The kind of figure file a path asks for, by its extension.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum FigureFormat {
    /// `.svg`: text rendered by the viewer.
    Svg,
    /// `.png`: a bitmap, text in the shipped DejaVu Sans.
    Png,
}

impl FigureFormat {
    /// The format of `path` (`.svg` or `.png`, any case); `None` for anything else.
    pub fn of(path: &Path) -> Option<Self> {
        let ext = path.extension()?.to_str()?.to_ascii_lowercase();
        match ext.as_str() {
            "svg" => Some(FigureFormat::Svg),
            "png" => Some(FigureFormat::Png),
            _ => None,
        }
    }

    /// The format of `path`, or the one-line reason it has none.
    pub fn of_file(path: &Path) -> Result<Self, String> {
        Self::of(path).ok_or_else(|| format!("{}: a figure is .svg or .png", path.display()))
    }
}

/// The fonts a PNG's text is drawn with, compiled in so that no machine needs them.
static FONT_REGULAR: &[u8] = include_bytes!("../../assets/DejaVuSans.ttf");
static FONT_BOLD: &[u8] = include_bytes!("../../assets/DejaVuSans-Bold.ttf");

/// Registers the shipped fonts as `sans-serif` for the bitmap backend (once).
fn register_fonts() -> Result<(), ReportError> {
    static REGISTERED: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    let ok = *REGISTERED.get_or_init(|| {
        let font = |style, bytes| plotters::style::register_font(FONT, style, bytes).is_ok();
        font(FontStyle::Normal, FONT_REGULAR) && font(FontStyle::Bold, FONT_BOLD)
    });
    ok.then_some(())
        .ok_or_else(|| ReportError::Plot("the shipped font does not load".into()))
}

/// `figure` as SVG text.
pub fn svg_text(figure: &impl Figure) -> Result<String, ReportError> {
    let plot = |e: &dyn std::fmt::Display| ReportError::Plot(e.to_string());
    let mut buf = String::new();
    {
        let root = SVGBackend::with_string(&mut buf, figure.size()).into_drawing_area();
        figure.draw_on(&root).map_err(|e| plot(&e))?;
        root.present().map_err(|e| plot(&e))?;
    }
    Ok(buf)
}

/// Writes `figure` to `path`, as SVG or PNG by its extension (see [`FigureFormat`];
/// anything else is an error before drawing).
pub fn write_file(figure: &impl Figure, path: &Path) -> Result<(), ReportError> {
    let written = |source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    };
    match FigureFormat::of_file(path).map_err(ReportError::Plot)? {
        FigureFormat::Svg => std::fs::write(path, svg_text(figure)?).map_err(written),
        FigureFormat::Png => {
            register_fonts()?;
            let root = BitMapBackend::new(path, figure.size()).into_drawing_area();
            figure
                .draw_on(&root)
                .map_err(|e| ReportError::Plot(e.to_string()))?;
            root.present()
                .map_err(|e| written(std::io::Error::other(e.to_string())))
        }
    }
}

/// The figure of `log` (whose header's config is `cfg`) as SVG text.
pub fn render_svg(log: &RunLog, cfg: &ScenarioConfig) -> Result<String, ReportError> {
    svg_text(&PaperFigure { log, config: cfg })
}

/// Writes the figure of `log` (whose header's config is `cfg`) to `path`, SVG or PNG by
/// its extension.
pub fn write_figure(log: &RunLog, cfg: &ScenarioConfig, path: &Path) -> Result<(), ReportError> {
    write_file(&PaperFigure { log, config: cfg }, path)
}

/// Writes the figure of `log` (whose header's config is `cfg`) to the SVG file `path`.
pub fn write_svg(log: &RunLog, cfg: &ScenarioConfig, path: &Path) -> Result<(), ReportError> {
    let svg = render_svg(log, cfg)?;
    std::fs::write(path, svg).map_err(|source| ReportError::Write {
        path: path.to_path_buf(),
        source,
    })
}
