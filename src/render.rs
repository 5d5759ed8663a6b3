//! Rendering: strip-chart PNGs (plotters, bundled Noto Sans font) and CSV
//! tables. Rendering produces bytes; [`crate::output`] writes them.

use std::sync::Once;

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::engine::Trace;
use crate::program::Program;

/// One line (or set of marks) on a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// Abscissae.
    pub xs: Vec<f64>,
    /// Ordinates (non-finite values are skipped).
    pub ys: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
}

/// How a series is drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    Line,
    /// A line with a dot at every point.
    LineDots,
    /// Red crosses at the bottom of the panel: points with no valid value
    /// (unstable, diverged, overloaded); only the abscissae matter.
    Invalid,
}

impl Series {
    /// A plain line.
    pub fn line(label: impl Into<String>, xs: Vec<f64>, ys: Vec<f64>) -> Self {
        Series {
            label: label.into(),
            xs,
            ys,
            style: Style::Line,
        }
    }
}

/// One strip of the chart, with its own y axis.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Y-axis label with unit, e.g. "I2 output (V)".
    pub y_label: String,
    /// Lines drawn on it.
    pub series: Vec<Series>,
    /// Horizontal limit lines to draw dashed (e.g. ±100 V overload).
    pub limits: Vec<f64>,
}

/// A chart: panels stacked over one shared x axis.
#[derive(Debug, Clone)]
pub struct Chart {
    /// Title line.
    pub title: String,
    /// Second line (settings).
    pub subtitle: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// The strips, top to bottom.
    pub panels: Vec<Panel>,
}

/// Image size of rendered charts, pixels.
pub const WIDTH: u32 = 1200;
/// Height of one panel, pixels.
pub const PANEL_HEIGHT: u32 = 300;
/// Height of the title band, pixels.
pub const TITLE_HEIGHT: u32 = 80;

/// Height of a chart with `panels` strips.
pub fn chart_height(panels: usize) -> u32 {
    TITLE_HEIGHT + PANEL_HEIGHT * panels.max(1) as u32
}

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The bundled font is valid; registration cannot fail for it.
        let _ =
            plotters::style::register_font("sans-serif", FontStyle::Normal, notosans::REGULAR_TTF);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, notosans::BOLD_TTF);
    });
}

const COLORS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
];

/// Renders a chart to PNG bytes.
pub fn render_png(chart: &Chart) -> Result<Vec<u8>, String> {
    register_font();
    let (w, h) = (WIDTH, chart_height(chart.panels.len()));
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(chart, &mut buf, (w, h)).map_err(|e| format!("drawing failed: {e}"))?;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ColorType::Rgb8)
        .map_err(|e| format!("PNG encoding failed: {e}"))?;
    Ok(png)
}

use image::ImageEncoder;

fn draw(chart: &Chart, buf: &mut [u8], size: (u32, u32)) -> Result<(), Box<dyn std::error::Error>> {
    let root = BitMapBackend::with_buffer(buf, size).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(TITLE_HEIGHT);
    top.draw(&Text::new(
        chart.title.clone(),
        (20, 12),
        ("sans-serif", 26).into_font().style(FontStyle::Bold),
    ))?;
    top.draw(&Text::new(
        chart.subtitle.clone(),
        (20, 48),
        ("sans-serif", 18).into_font(),
    ))?;
    let panels = body.split_evenly((chart.panels.len().max(1), 1));
    let (x0, x1) = x_range(chart);
    for (k, (area, panel)) in panels.iter().zip(&chart.panels).enumerate() {
        let (y0, y1) = y_range(panel);
        let last = k + 1 == chart.panels.len();
        let mut cc = ChartBuilder::on(area)
            .margin_left(10)
            .margin_right(30)
            .margin_top(10)
            .margin_bottom(if last { 5 } else { 10 })
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        cc.configure_mesh()
            .x_desc(chart.x_label.as_str())
            .y_desc(panel.y_label.as_str())
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        for &lim in &panel.limits {
            if lim > y0 && lim < y1 {
                cc.draw_series(DashedLineSeries::new(
                    vec![(x0, lim), (x1, lim)],
                    8,
                    6,
                    RGBColor(160, 0, 0).stroke_width(1),
                ))?
                .label(format!("overload ±{:.0} V", lim.abs()))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(160, 0, 0)));
            }
        }
        for (i, s) in panel.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            if s.style == Style::Invalid {
                let red = RGBColor(200, 0, 0);
                let y = y0 + 0.04 * (y1 - y0);
                cc.draw_series(
                    s.xs.iter()
                        .map(|&x| Cross::new((x, y), 6, red.stroke_width(2))),
                )?
                .label(s.label.clone())
                .legend(move |(x, y)| Cross::new((x + 10, y), 6, red.stroke_width(2)));
                continue;
            }
            // One line per run of finite points: gaps (no reading) stay gaps.
            let mut first = true;
            for segment in segments(&s.xs, &s.ys) {
                let drawn = cc.draw_series(LineSeries::new(
                    segment.iter().copied(),
                    color.stroke_width(2),
                ))?;
                if first {
                    drawn.label(s.label.clone()).legend(move |(x, y)| {
                        PathElement::new(vec![(x, y), (x + 20, y)], color.stroke_width(2))
                    });
                    first = false;
                }
                if s.style == Style::LineDots {
                    cc.draw_series(segment.iter().map(|&p| Circle::new(p, 3, color.filled())))?;
                }
            }
        }
        cc.configure_series_labels()
            .background_style(WHITE.mix(0.85))
            .border_style(BLACK)
            .label_font(("sans-serif", 16))
            .position(SeriesLabelPosition::UpperRight)
            .draw()?;
    }
    root.present()?;
    Ok(())
}

/// Runs of consecutive points with finite ordinates.
fn segments(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&x, &y) in xs.iter().zip(ys) {
        if y.is_finite() {
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

fn x_range(chart: &Chart) -> (f64, f64) {
    let xs = chart
        .panels
        .iter()
        .flat_map(|p| p.series.iter().flat_map(|s| s.xs.iter().copied()));
    let (lo, hi) = min_max(xs);
    if hi > lo { (lo, hi) } else { (lo, lo + 1.0) }
}

fn y_range(panel: &Panel) -> (f64, f64) {
    let ys = panel
        .series
        .iter()
        .filter(|s| s.style != Style::Invalid)
        .flat_map(|s| s.ys.iter().copied().filter(|y| y.is_finite()));
    let (lo, hi) = min_max(ys);
    let (lo, hi) = if hi > lo {
        (lo, hi)
    } else {
        (lo - 1.0, hi + 1.0)
    };
    let pad = 0.08 * (hi - lo);
    let (mut lo, mut hi) = (lo - pad, hi + pad);
    // Show an overload line when the trace comes within 20 % of it.
    for &lim in &panel.limits {
        if lim > 0.0 && hi > 0.8 * lim && hi < 1.3 * lim {
            hi = 1.05 * lim;
        }
        if lim < 0.0 && lo < 0.8 * lim && lo > 1.3 * lim {
            lo = 1.05 * lim;
        }
    }
    (lo, hi)
}

fn min_max(it: impl Iterator<Item = f64>) -> (f64, f64) {
    it.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
        (lo.min(v), hi.max(v))
    })
}

/// A strip chart of a run's recorder trace: one panel per channel, machine
/// volts against macsecs, ±reference drawn where the trace comes near it.
pub fn trace_chart(program: &Program, trace: &Trace, subtitle: String) -> Chart {
    let panels = trace
        .channels
        .iter()
        .zip(&trace.values)
        .map(|(&c, ys)| {
            let name = &program.components[c].name;
            let label = match program.variable_at(c) {
                Some(v) => format!(
                    "{name} = {} V/{} × {}",
                    v.volts_per_unit,
                    unit_or(&v.unit),
                    v.name
                ),
                None => match program.meters.iter().find(|m| m.component == c) {
                    Some(m) => format!("{name}: integral-square meter {}", m.name),
                    None => format!("{name} ({})", program.components[c].kind),
                },
            };
            Panel {
                y_label: format!("{name} output (V)"),
                series: vec![Series::line(label, trace.times.clone(), ys.clone())],
                limits: vec![program.reference, -program.reference],
            }
        })
        .collect();
    Chart {
        title: program.title.clone(),
        subtitle,
        x_label: "machine time τ (macsecs)".into(),
        panels,
    }
}

fn unit_or(unit: &str) -> String {
    if unit.is_empty() {
        "unit".into()
    } else if unit.contains('/') {
        format!("({unit})")
    } else {
        unit.into()
    }
}

/// A CSV table: header row then one row per sample.
pub fn csv(header: &[String], columns: &[&[f64]]) -> String {
    let mut out = header.join(",");
    out.push('\n');
    let rows = columns.iter().map(|c| c.len()).max().unwrap_or(0);
    for r in 0..rows {
        let line: Vec<String> = columns
            .iter()
            .map(|c| c.get(r).map_or(String::new(), |v| format!("{v}")))
            .collect();
        out.push_str(&line.join(","));
        out.push('\n');
    }
    out
}

/// The recorder trace as CSV: `time_macsec` then one volts column per channel.
pub fn trace_csv(program: &Program, trace: &Trace) -> String {
    let mut header = vec!["time_macsec".to_string()];
    header.extend(
        trace
            .channels
            .iter()
            .map(|&c| format!("{}_V", program.components[c].name)),
    );
    let mut cols: Vec<&[f64]> = vec![&trace.times];
    cols.extend(trace.values.iter().map(|v| v.as_slice()));
    csv(&header, &cols)
}
