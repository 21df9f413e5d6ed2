//! The sweep figure: collision probability with its 95 % interval against the first
//! numeric axis, one line per value of the other axes and variants (a legend names
//! them), as a paper draws it. With zero collisions the interval's upper end is what
//! shows (at n runs about 3.7 / n, the rule of three), which is the honest picture of
//! "no collision seen".
//!
//! A sweep without a numeric axis draws its groups side by side, one x position each.

use plotters::prelude::*;
use serde_json::Value;

use super::report::{group_name, Group, SweepReport};

/// Width of the figure (px).
pub const WIDTH: u32 = 1000;
/// Height of the figure (px).
pub const HEIGHT: u32 = 640;
/// The y-axis description.
pub const P_LABEL: &str = "collision probability (95 % Clopper-Pearson interval)";

const FONT: &str = "sans-serif";
const PALETTE: [RGBColor; 8] = [
    RGBColor(0x1f, 0x77, 0xb4),
    RGBColor(0xff, 0x7f, 0x0e),
    RGBColor(0x2c, 0xa0, 0x2c),
    RGBColor(0x94, 0x67, 0xbd),
    RGBColor(0x8c, 0x56, 0x4b),
    RGBColor(0xe3, 0x77, 0xc2),
    RGBColor(0x7f, 0x7f, 0x7f),
    RGBColor(0x17, 0xbe, 0xcf),
];

/// The first axis (in the groups' key order) whose every value is a number.
fn numeric_axis(groups: &[Group]) -> Option<String> {
    let first = groups.first()?;
    first
        .params
        .keys()
        .find(|k| {
            groups
                .iter()
                .all(|g| g.params.get(k).is_some_and(Value::is_number))
        })
        .cloned()
}

/// Lines: (name, points (x, p, lo, hi)) in the groups' order.
type Series = Vec<(String, Vec<(f64, f64, f64, f64)>)>;

fn series(report: &SweepReport, axis: Option<&str>) -> Series {
    let mut out: Series = Vec::new();
    for (i, g) in report.groups.iter().enumerate() {
        let (Some(p), Some([lo, hi])) = (g.p_collision, g.ci95) else {
            continue;
        };
        let (name, x) = match axis {
            Some(axis) => {
                let mut rest = g.clone();
                let x = rest
                    .params
                    .remove(axis)
                    .and_then(|v| v.as_f64())
                    .unwrap_or(0.0);
                (group_name(&rest), x)
            }
            None => (group_name(g), i as f64),
        };
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, points)) => points.push((x, p, lo, hi)),
            None => out.push((name, vec![(x, p, lo, hi)])),
        }
    }
    for (_, points) in &mut out {
        points.sort_by(|a, b| a.0.total_cmp(&b.0));
    }
    out
}

/// The figure as SVG text.
pub fn render_svg(report: &SweepReport) -> Result<String, String> {
    let axis = numeric_axis(&report.groups);
    let lines = series(report, axis.as_deref());
    let xs: Vec<f64> = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.0))
        .collect();
    let (x0, x1) = match (
        xs.iter().copied().reduce(f64::min),
        xs.iter().copied().reduce(f64::max),
    ) {
        (Some(a), Some(b)) if b > a => (a - 0.05 * (b - a), b + 0.05 * (b - a)),
        (Some(a), _) => (a - 1.0, a + 1.0),
        _ => (0.0, 1.0),
    };
    let y1 = lines
        .iter()
        .flat_map(|(_, p)| p.iter().map(|q| q.3))
        .fold(0.0_f64, f64::max)
        .max(0.01)
        * 1.1;
    let mut svg = String::new();
    {
        let root = SVGBackend::with_string(&mut svg, (WIDTH, HEIGHT)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| e.to_string())?;
        let title = format!("{} runs, {} groups", report.runs, report.groups.len());
        let mut chart = ChartBuilder::on(&root)
            .caption(title, (FONT, 22))
            .margin(20)
            .x_label_area_size(50)
            .y_label_area_size(80)
            .build_cartesian_2d(x0..x1, 0.0..y1.min(1.05))
            .map_err(|e| e.to_string())?;
        let x_label = axis.clone().unwrap_or_else(|| "group".to_string());
        chart
            .configure_mesh()
            .x_desc(x_label)
            .y_desc(P_LABEL)
            .label_style((FONT, 14))
            .draw()
            .map_err(|e| e.to_string())?;
        for (i, (name, points)) in lines.iter().enumerate() {
            let colour = PALETTE[i % PALETTE.len()];
            chart
                .draw_series(LineSeries::new(
                    points.iter().map(|q| (q.0, q.1)),
                    colour.stroke_width(2),
                ))
                .map_err(|e| e.to_string())?
                .label(name.clone())
                .legend(move |(x, y)| {
                    PathElement::new(vec![(x, y), (x + 20, y)], colour.stroke_width(2))
                });
            chart
                .draw_series(
                    points
                        .iter()
                        .map(|q| ErrorBar::new_vertical(q.0, q.2, q.1, q.3, colour.filled(), 8)),
                )
                .map_err(|e| e.to_string())?;
        }
        chart
            .configure_series_labels()
            .background_style(WHITE.mix(0.9))
            .border_style(BLACK)
            .label_font((FONT, 14))
            .position(SeriesLabelPosition::UpperLeft)
            .draw()
            .map_err(|e| e.to_string())?;
        root.present().map_err(|e| e.to_string())?;
    }
    Ok(svg)
}
