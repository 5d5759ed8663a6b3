//! Rendering: strip-chart PNGs (plotters, bundled Noto Sans font) and CSV
//! tables. Rendering produces bytes; [`crate::output`] writes them.
//!
//! [`render_png`] takes any chart: non-finite values are gaps, a panel with
//! no finite value is drawn empty and says so, axes are kept finite and
//! within ±[`AXIS_LIMIT`] (plotters' tick search never ends on an infinite
//! or NaN range), every string drawn is cut to [`MAX_TEXT_CHARS`] and at
//! most [`MAX_PANELS`] panels are drawn.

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

/// Most panels drawn in one chart (the rest are left out, and the subtitle
/// says so), which bounds the image's memory.
pub const MAX_PANELS: usize = 16;
/// Longest string drawn, in characters; longer ones end in "…".
pub const MAX_TEXT_CHARS: usize = 200;
/// Largest magnitude an axis shows: values beyond are drawn at it, so axis
/// spans and tick arithmetic stay finite.
pub const AXIS_LIMIT: f64 = 1e300;
/// What an empty panel says.
pub const NO_DATA: &str = "no finite data to plot";

/// Height of a chart with `panels` strips (at most [`MAX_PANELS`] drawn).
pub fn chart_height(panels: usize) -> u32 {
    TITLE_HEIGHT + PANEL_HEIGHT * panels.clamp(1, MAX_PANELS) as u32
}

/// `text` cut to [`MAX_TEXT_CHARS`] characters, ending in "…" if cut.
pub fn clip(text: &str) -> String {
    if text.char_indices().nth(MAX_TEXT_CHARS).is_none() {
        return text.to_string();
    }
    let end = text
        .char_indices()
        .nth(MAX_TEXT_CHARS - 1)
        .map_or(text.len(), |(i, _)| i);
    format!("{}…", &text[..end])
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
        clip(&chart.title),
        (20, 12),
        ("sans-serif", 26).into_font().style(FontStyle::Bold),
    ))?;
    let empty = Panel {
        y_label: String::new(),
        series: Vec::new(),
        limits: Vec::new(),
    };
    let mut drawn: Vec<&Panel> = chart.panels.iter().take(MAX_PANELS).collect();
    let subtitle = if chart.panels.len() > MAX_PANELS {
        format!(
            "{} (first {MAX_PANELS} of {} panels drawn)",
            clip(&chart.subtitle),
            chart.panels.len()
        )
    } else {
        clip(&chart.subtitle)
    };
    if drawn.is_empty() {
        drawn.push(&empty);
    }
    top.draw(&Text::new(
        subtitle,
        (20, 48),
        ("sans-serif", 18).into_font(),
    ))?;
    let areas = body.split_evenly((drawn.len(), 1));
    let (x0, x1) = x_range(&drawn);
    let x_label = clip(&chart.x_label);
    for (k, (area, panel)) in areas.iter().zip(&drawn).enumerate() {
        let y_axis = y_range(panel);
        let (y0, y1) = y_axis.unwrap_or((0.0, 1.0));
        let last = k + 1 == drawn.len();
        let mut cc = ChartBuilder::on(area)
            .margin_left(10)
            .margin_right(30)
            .margin_top(10)
            .margin_bottom(if last { 5 } else { 10 })
            .x_label_area_size(50)
            .y_label_area_size(90)
            .build_cartesian_2d(x0..x1, y0..y1)?;
        cc.configure_mesh()
            .x_desc(x_label.as_str())
            .y_desc(clip(&panel.y_label))
            .label_style(("sans-serif", 16))
            .axis_desc_style(("sans-serif", 18))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        if y_axis.is_none() {
            cc.draw_series(std::iter::once(Text::new(
                NO_DATA,
                (x0 + 0.38 * (x1 - x0), 0.55),
                ("sans-serif", 22).into_font(),
            )))?;
        }
        for &lim in &panel.limits {
            if lim > y0 && lim < y1 {
                cc.draw_series(DashedLineSeries::new(
                    vec![(x0, lim), (x1, lim)],
                    8,
                    6,
                    RGBColor(160, 0, 0).stroke_width(1),
                ))?
                .label(clip(&format!("overload ±{:.0} V", lim.abs())))
                .legend(|(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], RGBColor(160, 0, 0)));
            }
        }
        for (i, s) in panel.series.iter().enumerate() {
            let color = COLORS[i % COLORS.len()];
            let label = clip(&s.label);
            if s.style == Style::Invalid {
                let red = RGBColor(200, 0, 0);
                let y = y0 + 0.04 * (y1 - y0);
                let marks: Vec<f64> = s.xs.iter().copied().filter(|x| x.is_finite()).collect();
                if marks.is_empty() {
                    continue;
                }
                cc.draw_series(
                    marks
                        .into_iter()
                        .map(|x| Cross::new((shown(x), y), 6, red.stroke_width(2))),
                )?
                .label(label)
                .legend(move |(x, y)| Cross::new((x + 10, y), 6, red.stroke_width(2)));
                continue;
            }
            // One line per run of finite points: gaps (no reading) stay gaps.
            // Each is drawn piece by piece: plotters joins the pieces of a
            // thick polyline with mitres that it does not cap on the inner
            // side of a sharp angle, so a zigzag (held noise) would throw
            // spikes far beyond the panel.
            let mut first = true;
            for segment in segments(&s.xs, &s.ys) {
                let drawn = cc.draw_series(
                    segment
                        .windows(2)
                        .map(|w| PathElement::new(vec![w[0], w[1]], color.stroke_width(2))),
                )?;
                if first {
                    drawn.label(label.clone()).legend(move |(x, y)| {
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

/// A finite value as drawn: within ±[`AXIS_LIMIT`].
fn shown(v: f64) -> f64 {
    v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
}

/// Runs of consecutive points with finite coordinates, as drawn.
fn segments(xs: &[f64], ys: &[f64]) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() {
            out.last_mut()
                .expect("non-empty")
                .push((shown(x), shown(y)));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// The shared x axis: every finite abscissa drawn (of points with a finite
/// ordinate, and of invalid marks); `0…1` if there are none.
fn x_range(panels: &[&Panel]) -> (f64, f64) {
    let xs = panels.iter().flat_map(|p| {
        p.series.iter().flat_map(|s| {
            s.xs.iter()
                .zip(s.ys.iter().chain(std::iter::repeat(&f64::NAN)))
                .filter(move |(_, y)| s.style == Style::Invalid || y.is_finite())
                .map(|(&x, _)| x)
        })
    });
    match finite_range(xs) {
        Some((lo, hi)) if hi - lo > 1e-12 * lo.abs().max(hi.abs()) => (lo, hi),
        Some((lo, _)) => (lo, lo + (1e-3 * lo.abs()).max(1.0)),
        None => (0.0, 1.0),
    }
}

/// A panel's y axis, padded; `None` if it has no finite ordinate.
fn y_range(panel: &Panel) -> Option<(f64, f64)> {
    let ys = panel
        .series
        .iter()
        .filter(|s| s.style != Style::Invalid)
        .flat_map(|s| {
            s.xs.iter()
                .zip(&s.ys)
                .filter(|(x, _)| x.is_finite())
                .map(|(_, &y)| y)
        });
    let (lo, hi) = finite_range(ys)?;
    let (lo, hi) = if hi - lo > 1e-12 * lo.abs().max(hi.abs()) {
        (lo, hi)
    } else {
        let w = (1e-3 * lo.abs()).max(1.0);
        (lo - w, hi + w)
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
    Some((lo, hi))
}

/// Smallest and largest finite value, each within ±[`AXIS_LIMIT`]; `None`
/// if no value is finite.
fn finite_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    values
        .filter(|v| v.is_finite())
        .map(shown)
        .fold(None, |acc, v| match acc {
            None => Some((v, v)),
            Some((lo, hi)) => Some((v.min(lo), v.max(hi))),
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
