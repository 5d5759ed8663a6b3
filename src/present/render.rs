//! Rendering: strip-chart PNGs (plotters, bundled Noto Sans font) and CSV
//! tables. Rendering produces bytes; [`crate::output`] writes them.
//!
//! [`render_png`] takes any chart: non-finite values are gaps, a panel with
//! no finite value is drawn empty and says so, axes are kept finite and
//! within ±[`AXIS_LIMIT`] (plotters' tick search never ends on an infinite
//! or NaN range), every string drawn is cut to [`MAX_TEXT_CHARS`] and at
//! most [`MAX_PANELS`] panels are drawn.

use crate::present::provenance::Provenance;
use std::sync::Once;

use plotters::coord::ranged1d::ValueFormatter;
use plotters::prelude::*;
use plotters::style::FontStyle;

pub mod typeset;

use typeset::Typeset;

use crate::machine::engine::Trace;
use crate::machine::program::{Program, TimeScale};
use crate::machine::setup::Compiled;

/// One line (or set of marks) on a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: not in the legend).
    pub label: String,
    /// Abscissae.
    pub xs: Vec<f64>,
    /// Ordinates (non-finite values are skipped).
    pub ys: Vec<f64>,
    /// How it is drawn.
    pub style: Style,
}

/// A mark's shape.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Marker {
    /// ×
    Cross,
    /// A filled triangle.
    Triangle,
    /// A hollow square.
    Square,
    /// A hollow circle.
    Circle,
    /// A hollow diamond.
    Diamond,
    /// A filled star (an asterisk of eight strokes).
    Star,
}

/// How a series is drawn. Lines take the palette's colours in order; marks
/// name their colour: `Some(k)` the `k`-th line's, `None` black.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Style {
    /// A line through the points.
    Line,
    /// A line with a dot at every point.
    LineDots,
    /// Marks along the bottom of the panel at points with no valid value
    /// (unstable, diverged, overloaded, not settled); only the abscissae
    /// matter.
    Flagged(Marker, Option<usize>),
    /// Marks at the points (kept at the panel's edge if outside it).
    Points(Marker, Option<usize>),
    /// A dashed level across the panel at the first ordinate (a
    /// baseline to read others against), in the given colour.
    Level(Option<usize>),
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
#[derive(Debug, Clone, Default)]
pub struct Panel {
    /// Y-axis label with unit, e.g. "I2 output (V)".
    pub y_label: String,
    /// Lines drawn on it.
    pub series: Vec<Series>,
    /// Horizontal limit lines to draw dashed (e.g. ±100 V overload).
    pub limits: Vec<f64>,
    /// A logarithmic y axis (values ≤ 0 are gaps).
    pub log_y: bool,
    /// A fixed y range `(low, high)`; lines beyond it are cut at its edges.
    /// `None`: the range of the data.
    pub y_range: Option<(f64, f64)>,
}

/// How prominent a chart's banner is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Severity {
    /// All is well (green).
    Ok,
    /// Readings not to be trusted (orange).
    Warning,
    /// The run failed (red).
    Failure,
}

/// A chart: panels stacked over one shared x axis.
#[derive(Debug, Clone, Default)]
pub struct Chart {
    /// Title line.
    pub title: String,
    /// Second line (settings).
    pub subtitle: String,
    /// X-axis label with unit.
    pub x_label: String,
    /// The strips, top to bottom.
    pub panels: Vec<Panel>,
    /// A status line drawn boxed in its severity's colour under the title.
    pub banner: Option<(String, Severity)>,
    /// A logarithmic x axis (values ≤ 0 are gaps).
    pub log_x: bool,
}

/// Image size of rendered charts, pixels.
pub const WIDTH: u32 = 1200;
/// Height of one panel, pixels.
pub const PANEL_HEIGHT: u32 = 300;
/// Height of the title band (title, subtitle, banner), pixels.
pub const TITLE_HEIGHT: u32 = 116;
/// Width of the legend column right of every panel, pixels: the legend
/// never covers a trace.
pub const LEGEND_WIDTH: u32 = 300;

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
/// What an empty panel with a logarithmic y axis says.
pub const NO_POSITIVE_DATA: &str = "no positive data for a log axis";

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

/// A tick label on a linear axis spanning `span`: as many decimals as the
/// span needs, exponent form for huge or finely resolved values, and never
/// a negative zero ("-0", "-0.0" read "0").
pub fn tick_label(v: f64, span: f64) -> String {
    if !v.is_finite() {
        return String::new();
    }
    let span = if span.is_finite() && span > 0.0 {
        span
    } else {
        1.0
    };
    let text = if v.abs() >= 1e6 || span < 1e-4 * v.abs().max(1e-300) || span < 1e-4 {
        let digits = ((v.abs().max(span) / span).log10().floor() as i64 + 2).clamp(2, 12);
        crate::present::sig(v, digits as usize)
    } else {
        let decimals = (-(span / 10.0).log10().floor()).clamp(0.0, 12.0) as usize;
        format!("{v:.decimals$}")
    };
    unsigned_zero(text)
}

/// A tick label on a logarithmic axis: two significant digits, trailing
/// zeros dropped (0.01, 0.2, 5, 1e-5).
pub fn log_tick_label(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return String::new();
    }
    let text = crate::present::sig(v, 2);
    let (mantissa, exponent) = match text.split_once('e') {
        Some((m, e)) => (m.to_string(), format!("e{e}")),
        None => (text, String::new()),
    };
    let mantissa = if mantissa.contains('.') {
        mantissa
            .trim_end_matches('0')
            .trim_end_matches('.')
            .to_string()
    } else {
        mantissa
    };
    format!("{mantissa}{exponent}")
}

/// Whether a tick at `v` on a logarithmic axis from `lo` to `hi` is
/// labelled: over more than two decades only the powers of ten, else the
/// 1, 2 and 5 of each decade, so labels never crowd (plotters puts a tick
/// at every digit of a short axis).
pub fn labels_log_tick(v: f64, lo: f64, hi: f64) -> bool {
    if !(v > 0.0 && v.is_finite()) {
        return false;
    }
    let mantissa = v / 10f64.powf(v.log10().floor());
    // 9.9999… is the next power of ten, rounded below it.
    let mantissa = if mantissa > 9.9999 { 1.0 } else { mantissa };
    let near = |m: f64| (mantissa - m).abs() < 1e-4 * m;
    if (hi / lo).log10() > 2.0 {
        near(1.0)
    } else {
        near(1.0) || near(2.0) || near(5.0)
    }
}

/// "0" for a text that shows only zeros after a minus sign.
fn unsigned_zero(text: String) -> String {
    match text.strip_prefix('-') {
        Some(rest) if rest.chars().all(|c| c == '0' || c == '.') => "0".into(),
        _ => text,
    }
}

static FONT: Once = Once::new();

/// Registers the bundled font with plotters, whose text styles look it up
/// (the glyphs themselves are set by [`typeset`]).
pub(crate) fn register_font() {
    FONT.call_once(|| {
        // The bundled font is valid; registration cannot fail for it.
        let _ =
            plotters::style::register_font("sans-serif", FontStyle::Normal, notosans::REGULAR_TTF);
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, notosans::BOLD_TTF);
    });
}

/// The line colours, in order (the "tab10" palette).
const COLORS: [RGBColor; 10] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(148, 103, 189),
    RGBColor(255, 127, 14),
    RGBColor(23, 190, 207),
    RGBColor(140, 86, 75),
    RGBColor(227, 119, 194),
    RGBColor(188, 189, 34),
    RGBColor(127, 127, 127),
];

/// The `k`-th line's colour: the palette, then the palette darker on each
/// round past it, so no two of the first thirty lines share a colour.
fn palette(k: usize) -> RGBColor {
    let RGBColor(r, g, b) = COLORS[k % COLORS.len()];
    let shade = 0.6f64.powi((k / COLORS.len()).min(2) as i32);
    let dim = |c: u8| (f64::from(c) * shade).round() as u8;
    RGBColor(dim(r), dim(g), dim(b))
}

/// The colour of the `k`-th line (`None`: black).
/// Least distance in pixels between two marks of invalid points drawn
/// along a panel's bottom (a mark is about this wide).
const MARK_SPACING: i32 = 12;

/// Least distance in pixels (across plus up) between two dots on a line.
const DOT_SPACING: i32 = 8;

fn ink(k: Option<usize>) -> RGBColor {
    k.map_or(BLACK, palette)
}

/// Why a chart could not be made into PNG bytes.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    /// plotters refused to draw it (its message).
    #[error("drawing failed: {0}")]
    Draw(String),
    /// The PNG encoder refused the bitmap.
    #[error("PNG encoding failed: {0}")]
    Encode(image::ImageError),
}

/// Renders a chart to PNG bytes.
pub fn render_png(chart: &Chart) -> Result<Vec<u8>, RenderError> {
    render_sized(chart, chart_height(chart.panels.len()))
}

/// Height of an X–Y plot (a one-panel chart drawn nearly square:
/// [`PORTRAIT_HEIGHT`] − [`TITLE_HEIGHT`] against [`WIDTH`] −
/// [`LEGEND_WIDTH`]), pixels.
pub const PORTRAIT_HEIGHT: u32 = TITLE_HEIGHT + 800;

/// A chart drawn [`PORTRAIT_HEIGHT`] high: an X–Y plot, whose two axes
/// want about the same length.
pub fn render_portrait_png(chart: &Chart) -> Result<Vec<u8>, RenderError> {
    render_sized(chart, PORTRAIT_HEIGHT)
}

/// A chart `h` pixels high, [`WIDTH`] wide, as PNG bytes.
fn render_sized(chart: &Chart, h: u32) -> Result<Vec<u8>, RenderError> {
    register_font();
    let w = WIDTH;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(chart, &mut buf, (w, h)).map_err(|e| RenderError::Draw(e.to_string()))?;
    let mut png = Vec::new();
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ColorType::Rgb8)
        .map_err(RenderError::Encode)?;
    Ok(png)
}

use image::ImageEncoder;

/// The backend charts are drawn on: a bitmap, its text set by [`typeset`].
type Backend<'a> = Typeset<BitMapBackend<'a>>;
type Root<'a> = DrawingArea<Backend<'a>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

fn draw(chart: &Chart, buf: &mut [u8], size: (u32, u32)) -> DrawResult {
    let root = Typeset(BitMapBackend::with_buffer(buf, size)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(TITLE_HEIGHT);
    draw_heading(&top, chart)?;
    let empty = Panel::default();
    let mut drawn: Vec<&Panel> = chart.panels.iter().take(MAX_PANELS).collect();
    if drawn.is_empty() {
        drawn.push(&empty);
    }
    let areas = body.split_evenly((drawn.len(), 1));
    let x = x_range(&drawn, chart.log_x);
    let x_label = clip(&chart.x_label);
    for (k, (area, panel)) in areas.iter().zip(&drawn).enumerate() {
        let last = k + 1 == drawn.len();
        draw_panel_area(&root, area, panel, (x, &x_label, chart.log_x), last)?;
    }
    root.present()?;
    Ok(())
}

/// Draws a chart's title, its subtitle (saying how many panels were left
/// out) and its banner, if any.
fn draw_heading(top: &Root, chart: &Chart) -> DrawResult {
    top.draw(&Text::new(
        clip(&chart.title),
        (20, 8),
        ("sans-serif", 26).into_font().style(FontStyle::Bold),
    ))?;
    let subtitle = if chart.panels.len() > MAX_PANELS {
        format!(
            "{} (first {MAX_PANELS} of {} panels drawn)",
            clip(&chart.subtitle),
            chart.panels.len()
        )
    } else {
        clip(&chart.subtitle)
    };
    top.draw(&Text::new(
        subtitle,
        (20, 42),
        ("sans-serif", 18).into_font(),
    ))?;
    if let Some((text, severity)) = &chart.banner {
        let (fill, fg) = match severity {
            Severity::Ok => (RGBColor(225, 245, 225), RGBColor(0, 110, 0)),
            Severity::Warning => (RGBColor(255, 236, 200), RGBColor(170, 80, 0)),
            Severity::Failure => (RGBColor(200, 0, 0), WHITE),
        };
        top.draw(&Rectangle::new(
            [(16, 72), (WIDTH as i32 - 16, 108)],
            fill.filled(),
        ))?;
        top.draw(&Text::new(
            clip(text),
            (26, 76),
            ("sans-serif", 22)
                .into_font()
                .style(FontStyle::Bold)
                .color(&fg),
        ))?;
    }
    Ok(())
}

/// Draws one panel and its legend in `area` on the shared x axis (its range,
/// label and whether it is logarithmic); `last` is the bottom panel.
fn draw_panel_area(
    root: &Root,
    area: &Root,
    panel: &Panel,
    (x, x_label, log_x): ((f64, f64), &str, bool),
    last: bool,
) -> DrawResult {
    let (plot_area, legend_area) = area.split_horizontally(WIDTH - LEGEND_WIDTH);
    let y_axis = y_axis(panel);
    let (y0, y1) = y_axis.unwrap_or(if panel.log_y { (1.0, 10.0) } else { (0.0, 1.0) });
    let mut builder = ChartBuilder::on(&plot_area);
    builder
        .margin_left(10)
        .margin_right(10)
        .margin_top(10)
        .margin_bottom(if last { 5 } else { 10 })
        .x_label_area_size(50)
        .y_label_area_size(Y_LABEL_AREA);
    let view = View {
        x,
        y: (y0, y1),
        x_label,
        empty: y_axis.is_none(),
        log_x,
    };
    let (x0, x1) = view.x;
    let entries = match (view.log_x, panel.log_y) {
        (false, false) => {
            let mut cc = builder.build_cartesian_2d(x0..x1, y0..y1)?;
            draw_panel(root, &mut cc, panel, &view)?
        }
        (true, false) => {
            let mut cc = builder.build_cartesian_2d((x0..x1).log_scale(), y0..y1)?;
            draw_panel(root, &mut cc, panel, &view)?
        }
        (false, true) => {
            let mut cc = builder.build_cartesian_2d(x0..x1, (y0..y1).log_scale())?;
            draw_panel(root, &mut cc, panel, &view)?
        }
        (true, true) => {
            let mut cc = builder.build_cartesian_2d((x0..x1).log_scale(), (y0..y1).log_scale())?;
            draw_panel(root, &mut cc, panel, &view)?
        }
    };
    draw_legend(root, &legend_area, &entries)
}

/// What one panel's axes show.
struct View<'a> {
    x: (f64, f64),
    y: (f64, f64),
    x_label: &'a str,
    empty: bool,
    log_x: bool,
}

impl View<'_> {
    /// Whether `v` is strictly inside the y range.
    fn inside(&self, v: f64) -> bool {
        v > self.y.0 && v < self.y.1
    }
}

/// How a legend entry's swatch is drawn.
#[derive(Clone, Copy)]
enum Swatch {
    Line(RGBColor),
    Dashed(RGBColor),
    Mark(Marker, RGBColor),
}

/// Draws a panel's axes and series; returns its legend entries.
fn draw_panel<X, Y>(
    root: &Root,
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    panel: &Panel,
    view: &View,
) -> Result<Vec<(String, Swatch)>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    draw_mesh(cc, panel, view)?;
    draw_panel_labels(root, cc, panel, view)?;
    let mut entries = draw_limits(cc, panel, view)?;
    let mut line_index = 0;
    for s in &panel.series {
        let label = clip(&s.label);
        let swatch = match s.style {
            Style::Flagged(marker, colour) => draw_flagged(root, cc, s, (marker, colour), view)?,
            Style::Points(marker, colour) => draw_points(root, cc, s, (marker, colour), view)?,
            Style::Level(colour) => draw_level(cc, s, ink(colour), view)?,
            Style::Line | Style::LineDots => {
                let color = palette(line_index);
                line_index += 1;
                draw_line(cc, s, color, panel.log_y, view)?
            }
        };
        if let Some(swatch) = swatch.filter(|_| !label.is_empty()) {
            entries.push((label, swatch));
        }
    }
    Ok(entries)
}

/// Draws a panel's grid, tick labels and x-axis description.
fn draw_mesh<X, Y>(
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    panel: &Panel,
    view: &View,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x0, x1) = view.x;
    let (y0, y1) = view.y;
    let log_label = |v: f64, (lo, hi): (f64, f64)| {
        if labels_log_tick(v, lo, hi) {
            log_tick_label(v)
        } else {
            String::new()
        }
    };
    let log_x = |v: &f64| log_label(*v, view.x);
    let lin_x = |v: &f64| tick_label(*v, x1 - x0);
    let log_y = |v: &f64| log_label(*v, view.y);
    let lin_y = |v: &f64| tick_label(*v, y1 - y0);
    let mut mesh = cc.configure_mesh();
    mesh.x_desc(view.x_label)
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(235, 235, 235));
    if view.log_x {
        mesh.x_label_formatter(&log_x);
    } else {
        mesh.x_label_formatter(&lin_x);
    }
    if panel.log_y {
        mesh.y_label_formatter(&log_y);
    } else {
        mesh.y_label_formatter(&lin_y);
    }
    mesh.draw()?;
    Ok(())
}

/// Draws a panel's y-axis label and, on a panel with nothing to show, the
/// note that says so.
fn draw_panel_labels<X, Y>(
    root: &Root,
    cc: &ChartContext<Backend, Cartesian2d<X, Y>>,
    panel: &Panel,
    view: &View,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (xs_px, ys_px) = cc.plotting_area().get_pixel_range();
    draw_y_label(
        root,
        &clip(&panel.y_label),
        xs_px.start - Y_LABEL_AREA,
        &ys_px,
    )?;
    if view.empty {
        root.draw(&Text::new(
            if panel.log_y {
                NO_POSITIVE_DATA
            } else {
                NO_DATA
            },
            (
                xs_px.start + (0.38 * f64::from(xs_px.end - xs_px.start)) as i32,
                (ys_px.start + ys_px.end) / 2,
            ),
            ("sans-serif", 22).into_font(),
        ))?;
    }
    Ok(())
}

/// Draws a panel's overload limits that fall inside its y range, dashed;
/// returns their legend entries, one per distinct label.
fn draw_limits<X, Y>(
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    panel: &Panel,
    view: &View,
) -> Result<Vec<(String, Swatch)>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x0, x1) = view.x;
    let mut entries: Vec<(String, Swatch)> = Vec::new();
    for &lim in &panel.limits {
        if view.inside(lim) {
            cc.draw_series(DashedLineSeries::new(
                vec![(x0, lim), (x1, lim)],
                8,
                6,
                RGBColor(160, 0, 0).stroke_width(1),
            ))?;
            let label = clip(&format!("overload ±{} V", crate::present::exact(lim.abs())));
            if !entries.iter().any(|(l, _)| *l == label) {
                entries.push((label, Swatch::Dashed(RGBColor(160, 0, 0))));
            }
        }
    }
    Ok(entries)
}

/// Draws a flagged series: a mark at each abscissa in range, in a row along
/// the panel's foot chosen by its colour; returns its swatch if any was drawn.
fn draw_flagged<X, Y>(
    root: &Root,
    cc: &ChartContext<Backend, Cartesian2d<X, Y>>,
    s: &Series,
    (marker, colour): (Marker, Option<usize>),
    view: &View,
) -> Result<Option<Swatch>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x0, x1) = view.x;
    let color = ink(colour);
    let (_, ys_px) = cc.plotting_area().get_pixel_range();
    let row = colour.map_or(0, |k| k as i32 % 4);
    let py = ys_px.end - 10 - 13 * row;
    let mut any = false;
    // Marks closer than their own width are thinned, so a dense
    // sweep's marks stay marks instead of merging into a bar.
    let mut last: Option<i32> = None;
    for &x in
        s.xs.iter()
            .filter(|x| x.is_finite() && **x >= x0 && **x <= x1)
    {
        let (px, _) = cc.plotting_area().map_coordinate(&(x, view.y.0));
        if last.is_some_and(|l| (px - l).abs() < MARK_SPACING) {
            continue;
        }
        last = Some(px);
        mark(root, (px, py), marker, color)?;
        any = true;
    }
    Ok(any.then_some(Swatch::Mark(marker, color)))
}

/// Draws a series as marks at its points, its ordinates clamped into the
/// y range; returns its swatch if any was drawn.
fn draw_points<X, Y>(
    root: &Root,
    cc: &ChartContext<Backend, Cartesian2d<X, Y>>,
    s: &Series,
    (marker, colour): (Marker, Option<usize>),
    view: &View,
) -> Result<Option<Swatch>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let ((x0, x1), (y0, y1)) = (view.x, view.y);
    let color = ink(colour);
    let mut any = false;
    for (&x, &y) in s.xs.iter().zip(&s.ys) {
        if !(x.is_finite() && y.is_finite() && x >= x0 && x <= x1) {
            continue;
        }
        let at = cc.plotting_area().map_coordinate(&(x, within(y, y0, y1)));
        mark(root, at, marker, color)?;
        any = true;
    }
    Ok(any.then_some(Swatch::Mark(marker, color)))
}

/// Draws a series' first ordinate as a dashed level across the panel if it
/// is inside the y range; returns its swatch if drawn.
fn draw_level<X, Y>(
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    s: &Series,
    color: RGBColor,
    view: &View,
) -> Result<Option<Swatch>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (x0, x1) = view.x;
    let Some(&y) = s.ys.first().filter(|y| view.inside(**y)) else {
        return Ok(None);
    };
    cc.draw_series(DashedLineSeries::new(
        vec![(x0, y), (x1, y)],
        8,
        6,
        color.stroke_width(1),
    ))?;
    Ok(Some(Swatch::Dashed(color)))
}

/// Draws a series as lines (with dots for [`Style::LineDots`]); returns its
/// swatch if any segment was drawn.
fn draw_line<X, Y>(
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    s: &Series,
    color: RGBColor,
    log_y: bool,
    view: &View,
) -> Result<Option<Swatch>, Box<dyn std::error::Error>>
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (y0, y1) = view.y;
    // One line per run of finite points: gaps (no reading) stay
    // gaps. Each is drawn piece by piece, cut at the panel's
    // edges: plotters joins the pieces of a thick polyline with
    // mitres that it does not cap on the inner side of a sharp
    // angle, so a zigzag (held noise) would throw spikes far
    // beyond the panel.
    let mut any = false;
    for segment in segments(&s.xs, &s.ys, view.x, view.y, view.log_x, log_y) {
        any = true;
        cc.draw_series(segment.windows(2).filter_map(|w| {
            cut(w[0], w[1], y0, y1)
                .map(|(a, b)| PathElement::new(vec![a, b], color.stroke_width(2)))
        }))?;
        if s.style == Style::LineDots {
            draw_dots(cc, &segment, color, view)?;
        }
    }
    Ok(any.then_some(Swatch::Line(color)))
}

/// Draws a dot on each point of a line segment inside the y range (or on its
/// edges), only where dots can be told apart.
fn draw_dots<X, Y>(
    cc: &mut ChartContext<Backend, Cartesian2d<X, Y>>,
    segment: &[(f64, f64)],
    color: RGBColor,
    view: &View,
) -> DrawResult
where
    X: Ranged<ValueType = f64> + ValueFormatter<f64>,
    Y: Ranged<ValueType = f64> + ValueFormatter<f64>,
{
    let (y0, y1) = view.y;
    let area = cc.plotting_area();
    let mut last: Option<(i32, i32)> = None;
    let mut dots = Vec::new();
    for &p in segment
        .iter()
        .filter(|p| view.inside(p.1) || p.1 == y0 || p.1 == y1)
    {
        let at = area.map_coordinate(&p);
        if last.is_some_and(|l| (at.0 - l.0).abs() + (at.1 - l.1).abs() < DOT_SPACING) {
            continue;
        }
        last = Some(at);
        dots.push(Circle::new(p, 3, color.filled()));
    }
    cc.draw_series(dots)?;
    Ok(())
}

/// Draws `marker` centred on pixel `at`, at its full size.
fn mark(root: &Root, at: (i32, i32), marker: Marker, color: RGBColor) -> DrawResult {
    mark_scaled(root, at, marker, color, 1.0)
}

/// Draws `marker` centred on pixel `at`, its size times `scale` (a small
/// legend's marks shrink with its type).
fn mark_scaled(
    root: &Root,
    at: (i32, i32),
    marker: Marker,
    color: RGBColor,
    scale: f64,
) -> DrawResult {
    let (x, y) = at;
    let r = |px: i32| ((f64::from(px) * scale).round() as i32).max(2);
    let s = color.stroke_width(2);
    match marker {
        Marker::Cross => root.draw(&Cross::new((x, y), r(6), s))?,
        Marker::Triangle => root.draw(&TriangleMarker::new((x, y), r(7), color.filled()))?,
        Marker::Square => root.draw(&Rectangle::new(
            [(x - r(5), y - r(5)), (x + r(5), y + r(5))],
            s,
        ))?,
        Marker::Circle => root.draw(&Circle::new((x, y), r(6), s))?,
        Marker::Diamond => root.draw(&Polygon::new(
            vec![(x, y - r(8)), (x + r(8), y), (x, y + r(8)), (x - r(8), y)],
            color.mix(0.7).filled(),
        ))?,
        Marker::Star => {
            let wide = color.stroke_width(if scale < 1.0 { 2 } else { 3 });
            root.draw(&Cross::new((x, y), r(8), wide))?;
            root.draw(&PathElement::new(
                vec![(x - r(10), y), (x + r(10), y)],
                wide,
            ))?;
            root.draw(&PathElement::new(
                vec![(x, y - r(10)), (x, y + r(10))],
                wide,
            ))?;
        }
    }
    Ok(())
}

/// Width of the band left of a panel for its tick labels and its y label,
/// pixels.
const Y_LABEL_AREA: i32 = 100;

/// A y label's type size and lines: one line at the largest size from 18
/// down to 14 pixels that fits along `length` pixels, else two lines at 14
/// down to 12, else two lines at 12, the second cut with "…".
pub fn y_label_lines(label: &str, length: i32) -> (f64, Vec<String>) {
    let length = length as f32;
    for size in [18.0, 16.0, 14.0] {
        if typeset::width(label, FontStyle::Normal, size) <= length {
            return (size, vec![label.to_string()]);
        }
    }
    for size in [14.0, 13.0, 12.0] {
        let lines = wrap_px(label, length, size);
        if lines.len() <= 2 {
            return (size, lines);
        }
    }
    let lines = wrap_px(label, length, 12.0);
    let rest = lines[1..].join(" ");
    (12.0, vec![lines[0].clone(), ellipsis(&rest, length, 12.0)])
}

/// Draws a panel's y label upright along its left edge (reading upwards),
/// centred on the panel's height, fitted by [`y_label_lines`]; `left` is
/// the label band's left edge.
fn draw_y_label(root: &Root, label: &str, left: i32, ys: &std::ops::Range<i32>) -> DrawResult {
    use plotters::style::text_anchor::{HPos, Pos, VPos};
    let (size, lines) = y_label_lines(label, ys.end - ys.start - 4);
    let line = line_height(size);
    let style = TextStyle::from(
        ("sans-serif", size)
            .into_font()
            .transform(FontTransform::Rotate270),
    )
    .pos(Pos::new(HPos::Center, VPos::Center));
    for (k, text) in lines.iter().enumerate() {
        root.draw(&Text::new(
            text.clone(),
            (
                left + 4 + line * k as i32 + line / 2,
                (ys.start + ys.end) / 2,
            ),
            style.clone(),
        ))?;
    }
    Ok(())
}

/// Legend type sizes and column counts tried in turn, largest first, until
/// every entry fits beside its panel.
const LEGEND_FITS: [(f64, usize); 7] = [
    (15.0, 1),
    (13.0, 1),
    (12.0, 1),
    (13.0, 2),
    (11.0, 2),
    (10.0, 2),
    (10.0, 3),
];

/// Width of a legend swatch and the gap after it, pixels.
const SWATCH: i32 = 30;

/// A legend laid out: type size, line and entry spacing, and each entry's
/// lines with its column and top.
#[derive(Debug, Clone, PartialEq)]
pub struct LegendLayout {
    /// Type size, pixels.
    pub size: f64,
    /// Columns used.
    pub columns: usize,
    /// Each entry: its wrapped lines, column and top offset, pixels.
    pub entries: Vec<(Vec<String>, usize, i32)>,
    /// Entries left out, only when not even the smallest type and the
    /// most columns with one line per entry hold them all (then the last
    /// line says how many).
    pub left_out: usize,
}

/// Line height of legend type of `size` pixels.
fn line_height(size: f64) -> i32 {
    (1.2 * size).round() as i32
}

/// Lays out a legend of `labels` in a box `width` × `height` pixels: the
/// largest type of [`LEGEND_FITS`] at which every label, wrapped to its
/// column, fits; failing that, the same with each label `SERIES: what`
/// shortened to `what` where `SERIES` has an entry of its own (its mark is
/// in the series' colour); then the smallest type with each label on one
/// line (cut with "…"), and, only beyond that, the last line counting the
/// labels left out. No label is dropped while one line each can hold it.
pub fn legend_layout(labels: &[&str], width: i32, height: i32) -> LegendLayout {
    let short = shortened(labels);
    let short: Vec<&str> = short.iter().map(String::as_str).collect();
    for labels in [labels, short.as_slice()] {
        if let Some(fit) = LEGEND_FITS
            .iter()
            .find_map(|&(size, cols)| legend_fit(labels, width, height, size, cols, false))
        {
            return fit;
        }
    }
    let (size, columns) = LEGEND_FITS[LEGEND_FITS.len() - 1];
    if let Some(fit) = legend_fit(&short, width, height, size, columns, true) {
        return fit;
    }
    // One line each: as many rows as the height holds, the last saying
    // how many are left out.
    let per_column = ((height + 3) / (line_height(size) + 3)).max(1) as usize;
    let shown = (per_column * columns).saturating_sub(1).min(labels.len());
    let mut fit = legend_layout_one_line(&short[..shown], width, height, size, columns);
    fit.left_out = labels.len() - shown;
    fit
}

/// Each label `SERIES: what` as `what` where `SERIES` is another label.
fn shortened(labels: &[&str]) -> Vec<String> {
    labels
        .iter()
        .map(|label| {
            labels
                .iter()
                .filter_map(|series| label.strip_prefix(series)?.strip_prefix(": "))
                .min_by_key(|rest| rest.len())
                .unwrap_or(label)
                .to_string()
        })
        .collect()
}

/// `labels` at `size` in at most `columns`, each wrapped to its column (or
/// cut to one line with `one_line`), filled down each column in turn;
/// `None` if they do not fit.
fn legend_fit(
    labels: &[&str],
    width: i32,
    height: i32,
    size: f64,
    columns: usize,
    one_line: bool,
) -> Option<LegendLayout> {
    let text_width = (width / columns as i32 - SWATCH - 6) as f32;
    let (line, gap) = (line_height(size), (size / 3.0).round() as i32);
    let mut entries = Vec::new();
    let (mut column, mut top) = (0, 0);
    for label in labels {
        let mut lines = wrap_px(label, text_width, size);
        if one_line && lines.len() > 1 {
            lines = vec![ellipsis(label, text_width, size)];
        }
        let tall = line * lines.len() as i32;
        if top > 0 && top + tall > height {
            column += 1;
            top = 0;
        }
        if column == columns || tall > height {
            return None;
        }
        entries.push((lines, column, top));
        top += tall + gap;
    }
    Some(LegendLayout {
        size,
        columns: (column + 1).min(columns),
        entries,
        left_out: 0,
    })
}

/// One line per label at `size` in `columns`, filled down each column.
fn legend_layout_one_line(
    labels: &[&str],
    width: i32,
    height: i32,
    size: f64,
    columns: usize,
) -> LegendLayout {
    let text_width = (width / columns as i32 - SWATCH - 6) as f32;
    let step = line_height(size) + 3;
    let per_column = ((height + 3) / step).max(1) as usize;
    LegendLayout {
        size,
        columns,
        entries: labels
            .iter()
            .enumerate()
            .map(|(k, label)| {
                (
                    vec![ellipsis(label, text_width, size)],
                    (k / per_column).min(columns - 1),
                    (k % per_column) as i32 * step,
                )
            })
            .collect(),
        left_out: 0,
    }
}

/// The legend in the column right of a panel: a swatch and the label per
/// entry, laid out by [`legend_layout`] so that every entry is shown.
fn draw_legend(root: &Root, area: &Root, entries: &[(String, Swatch)]) -> DrawResult {
    let (xs, ys) = area.get_pixel_range();
    let (x0, y0) = (xs.start + 4, ys.start + 14);
    let labels: Vec<&str> = entries.iter().map(|(l, _)| l.as_str()).collect();
    let fit = legend_layout(&labels, xs.end - x0, ys.end - 4 - y0);
    let font = ("sans-serif", fit.size).into_font();
    let column_width = (xs.end - x0) / fit.columns.max(1) as i32;
    let line = line_height(fit.size);
    for ((lines, column, top), (_, swatch)) in fit.entries.iter().zip(entries) {
        let (sx, y) = (x0 + *column as i32 * column_width, y0 + top);
        let sy = y + line / 2;
        match *swatch {
            Swatch::Line(c) => root.draw(&PathElement::new(
                vec![(sx, sy), (sx + 22, sy)],
                c.stroke_width(3),
            ))?,
            Swatch::Dashed(c) => {
                root.draw(&PathElement::new(vec![(sx, sy), (sx + 8, sy)], c))?;
                root.draw(&PathElement::new(vec![(sx + 14, sy), (sx + 22, sy)], c))?;
            }
            Swatch::Mark(m, c) => {
                mark_scaled(root, (sx + 11, sy), m, c, (fit.size / 15.0).min(1.0))?
            }
        }
        for (k, text) in lines.iter().enumerate() {
            root.draw(&Text::new(
                text.clone(),
                (sx + SWATCH, y + k as i32 * line),
                font.clone(),
            ))?;
        }
    }
    if fit.left_out > 0 {
        let (column, top) = fit
            .entries
            .last()
            .map_or((0, 0), |(_, c, t)| (*c, t + line + 3));
        root.draw(&Text::new(
            format!("… and {} more", fit.left_out),
            (x0 + column as i32 * column_width + SWATCH, y0 + top),
            font,
        ))?;
    }
    Ok(())
}

/// `text` in lines at most `width` pixels wide in type of `size`, broken
/// at spaces (a word wider than a line is broken between characters).
fn wrap_px(text: &str, width: f32, size: f64) -> Vec<String> {
    let fits = |t: &str| typeset::width(t, FontStyle::Normal, size) <= width;
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split(' ') {
        let joined = if line.is_empty() {
            word.to_string()
        } else {
            format!("{line} {word}")
        };
        if fits(&joined) {
            line = joined;
            continue;
        }
        if !line.is_empty() {
            lines.push(std::mem::take(&mut line));
        }
        // The word alone, broken where it is wider than a line.
        for c in word.chars() {
            line.push(c);
            if !fits(&line) && line.chars().count() > 1 {
                line.pop();
                lines.push(std::mem::take(&mut line));
                line.push(c);
            }
        }
    }
    if !line.is_empty() {
        lines.push(line);
    }
    lines
}

/// `text` cut to one line of `width` pixels in type of `size`, ending in
/// "…" if cut.
fn ellipsis(text: &str, width: f32, size: f64) -> String {
    let fits = |t: &str| typeset::width(t, FontStyle::Normal, size) <= width;
    if fits(text) {
        return text.to_string();
    }
    let mut cut: String = text.to_string();
    while !cut.is_empty() && !fits(&format!("{cut}…")) {
        cut.pop();
    }
    format!("{}…", cut.trim_end())
}

/// The piece `a`–`b` cut to `lo ≤ y ≤ hi` (`None` if wholly outside).
fn cut(a: (f64, f64), b: (f64, f64), lo: f64, hi: f64) -> Option<((f64, f64), (f64, f64))> {
    let at = |y: f64| {
        let t = if b.1 == a.1 {
            0.0
        } else {
            (y - a.1) / (b.1 - a.1)
        };
        (a.0 + t * (b.0 - a.0), y)
    };
    let (mut p, mut q) = (a, b);
    for bound in [lo, hi] {
        let below = |v: f64| if bound == lo { v < lo } else { v > hi };
        match (below(p.1), below(q.1)) {
            (true, true) => return None,
            (true, false) => p = at(bound),
            (false, true) => q = at(bound),
            (false, false) => {}
        }
    }
    Some((p, q))
}

/// A finite value as drawn: within ±[`AXIS_LIMIT`].
fn shown(v: f64) -> f64 {
    v.clamp(-AXIS_LIMIT, AXIS_LIMIT)
}

/// `v` clamped to `lo…hi`, whichever way round they are given; `v` itself
/// where a bound is not a number (never the panic of `f64::clamp`).
fn within(v: f64, lo: f64, hi: f64) -> f64 {
    let (lo, hi) = (lo.min(hi), lo.max(hi));
    if lo.is_nan() || hi.is_nan() {
        v
    } else {
        v.max(lo).min(hi)
    }
}

/// Runs of consecutive points with finite coordinates (positive on a
/// logarithmic axis), as drawn.
fn segments(
    xs: &[f64],
    ys: &[f64],
    x_range: (f64, f64),
    y_range: (f64, f64),
    log_x: bool,
    log_y: bool,
) -> Vec<Vec<(f64, f64)>> {
    let mut out: Vec<Vec<(f64, f64)>> = vec![Vec::new()];
    // Far beyond the panel is as good as at its edge, and keeps the cut
    // arithmetic finite.
    let far = |(lo, hi): (f64, f64), v: f64| {
        let w = (hi - lo).abs();
        within(v, lo.min(hi) - 10.0 * w, lo.max(hi) + 10.0 * w)
    };
    for (&x, &y) in xs.iter().zip(ys) {
        if x.is_finite() && y.is_finite() && (!log_x || x > 0.0) && (!log_y || y > 0.0) {
            let y = if log_y {
                within(y, y_range.0 / 10.0, y_range.1 * 10.0)
            } else {
                far(y_range, y)
            };
            let x = if log_x { x } else { far(x_range, x) };
            out.last_mut().expect("non-empty").push((x, y));
        } else if !out.last().expect("non-empty").is_empty() {
            out.push(Vec::new());
        }
    }
    out.retain(|s| !s.is_empty());
    out
}

/// The shared x axis: every finite abscissa drawn (of points with a finite
/// ordinate, and of flagged marks; positive ones on a logarithmic axis);
/// `0…1` (`1…10` logarithmic) if there are none.
fn x_range(panels: &[&Panel], log: bool) -> (f64, f64) {
    let xs = panels.iter().flat_map(|p| {
        p.series.iter().flat_map(|s| {
            s.xs.iter()
                .zip(s.ys.iter().chain(std::iter::repeat(&f64::NAN)))
                .filter(move |(_, y)| matches!(s.style, Style::Flagged(..)) || y.is_finite())
                .map(|(&x, _)| x)
                .filter(move |&x| !log || x > 0.0)
        })
    });
    if log {
        return match finite_range(xs) {
            Some((lo, hi)) if hi > lo * (1.0 + 1e-9) => log_span(lo, hi),
            Some((lo, _)) => (lo / 2.0, lo * 2.0),
            None => (1.0, 10.0),
        };
    }
    match finite_range(xs) {
        Some((lo, hi)) if hi - lo > 1e-12 * lo.abs().max(hi.abs()) => (lo, hi),
        Some((lo, _)) => (lo, lo + (1e-3 * lo.abs()).max(1.0)),
        None => (0.0, 1.0),
    }
}

/// Most decades a logarithmic axis spans: plotters' tick search over
/// hundreds of decades does not end in useful time, and no chart is read
/// over more.
pub const MAX_DECADES: f64 = 30.0;

/// A logarithmic axis `lo…hi` cut to its top [`MAX_DECADES`] (points
/// below are cut at the edge, as beyond a fixed range).
///
/// The ends are widened by a part in 10¹²: plotters places its first tick at
/// `10^⌈log₁₀ lo⌉`, and `log₁₀ 0.01` rounds to −1.9999999999999996, so a
/// range starting on a power of ten would lose that tick's label.
fn log_span(lo: f64, hi: f64) -> (f64, f64) {
    const WIDEN: f64 = 1e-12;
    (
        lo.max(hi / 10f64.powf(MAX_DECADES)) * (1.0 - WIDEN),
        hi * (1.0 + WIDEN),
    )
}

/// A panel's y axis as drawn: its fixed range if it has a valid one, else
/// its data's, padded (multiplicatively on a logarithmic axis); `None` if
/// it has no finite ordinate (positive, on a logarithmic axis).
pub fn y_axis(panel: &Panel) -> Option<(f64, f64)> {
    if let Some((lo, hi)) = panel.y_range
        && lo.is_finite()
        && hi.is_finite()
        && lo < hi
        && (!panel.log_y || lo > 0.0)
    {
        let (lo, hi) = (shown(lo), shown(hi));
        return Some(if panel.log_y {
            log_span(lo, hi)
        } else {
            (lo, hi)
        });
    }
    let ys = panel
        .series
        .iter()
        .filter(|s| !matches!(s.style, Style::Flagged(..)))
        .flat_map(|s| {
            s.xs.iter()
                .zip(&s.ys)
                .filter(|(x, _)| x.is_finite())
                .map(|(_, &y)| y)
        })
        .filter(|&y| !panel.log_y || y > 0.0);
    let (lo, hi) = finite_range(ys)?;
    if panel.log_y {
        return Some(log_span(lo / 1.5, hi * 1.5));
    }
    let (lo, hi) = if hi - lo > 1e-12 * lo.abs().max(hi.abs()) {
        (lo, hi)
    } else {
        let w = (1e-3 * lo.abs()).max(1.0);
        (lo - w, hi + w)
    };
    let pad = 0.08 * (hi - lo);
    let (mut lo, mut hi) = (lo - pad, hi + pad);
    // Show an overload line when the trace comes within 20 % of it, or
    // lies past it by less than 30 %: the range only ever widens.
    for &lim in &panel.limits {
        if lim > 0.0 && hi > 0.8 * lim && hi < 1.3 * lim {
            hi = hi.max(1.05 * lim);
            if lo > lim {
                lo = 0.95 * lim;
            }
        }
        if lim < 0.0 && lo < 0.8 * lim && lo > 1.3 * lim {
            lo = lo.min(1.05 * lim);
            if hi < lim {
                hi = 0.95 * lim;
            }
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

/// What a clipped strip's y label adds.
pub const CLIPPED: &str = ", clipped";

/// The y range of a strip whose trace leaves the machine's ±`reference`
/// by more than a fifth: the trace's range cut to ±1.2 `reference`, so the
/// overload lines and the trace inside them stay readable; `None` (the
/// trace's own range) otherwise.
pub fn machine_range(ys: &[f64], reference: f64) -> Option<(f64, f64)> {
    let (lo, hi) = finite_range(ys.iter().copied())?;
    let r = reference.abs();
    if r.is_nan() || r == 0.0 || (lo >= -1.2 * r && hi <= 1.2 * r) {
        return None;
    }
    let cap = 1.2 * r;
    let (lo, hi) = (lo.max(-cap), hi.min(cap));
    let lo = if lo > -r {
        lo.min(0.0) - 0.05 * r
    } else {
        -cap
    };
    let hi = if hi < r { hi.max(0.0) + 0.05 * r } else { cap };
    Some((lo, hi))
}

/// The x label of a strip chart in machine time.
pub const MACHINE_TIME: &str = "machine time τ (macsecs)";

/// Which time a strip chart's x axis shows (`run` and `transient`
/// `--time-axis`): machine time in macsecs (the default), the board's
/// problem time (its `problem_unit`, e.g. airsecs) or real seconds.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum TimeAxis {
    /// Macsecs, as the machine runs.
    #[default]
    Machine,
    /// The problem's time: `problem_per_macsec` units per macsec.
    Problem,
    /// Real seconds: `real_seconds_per_macsec` per macsec.
    Real,
}

impl TimeAxis {
    /// The names the command line takes, in the order of the variants.
    pub const NAMES: [&'static str; 3] = ["machine", "problem", "real"];

    /// The axis called `name` (one of [`TimeAxis::NAMES`]).
    pub fn from_name(name: &str) -> Option<Self> {
        match name {
            "machine" => Some(Self::Machine),
            "problem" => Some(Self::Problem),
            "real" => Some(Self::Real),
            _ => None,
        }
    }

    /// This axis for a board of time scale `time`: units per macsec and the
    /// label. Real time is refused for a board (and sheet) that declares
    /// no time scale, whose real seconds per macsec are not known.
    pub fn scale(self, time: &TimeScale) -> Result<AxisScale, AxisError> {
        match self {
            Self::Machine => Ok(AxisScale {
                per_macsec: 1.0,
                label: MACHINE_TIME.into(),
            }),
            Self::Problem => Ok(AxisScale {
                per_macsec: time.problem_per_macsec,
                label: crate::present::labelled("problem time", &time.problem_unit),
            }),
            Self::Real if !time.declared => Err(AxisError::NoTimeScale),
            Self::Real => Ok(AxisScale {
                per_macsec: time.real_seconds_per_macsec,
                label: "real time (s)".into(),
            }),
        }
    }
}

/// Why a time axis cannot be drawn for a board.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
pub enum AxisError {
    /// Real time asked for on a board (and sheet) without a time scale.
    #[error(
        "--time-axis real: the board declares no time scale, so its real seconds per macsec are not known; give it (or its sheet) time: (problem_per_macsec: …, problem_unit: …, real_seconds_per_macsec: …)"
    )]
    NoTimeScale,
}

/// A time axis for one board: how many of its units a macsec is, and its
/// label.
#[derive(Debug, Clone, PartialEq)]
pub struct AxisScale {
    /// Axis units per macsec.
    pub per_macsec: f64,
    /// The x label, with the unit.
    pub label: String,
}

impl AxisScale {
    /// A chart drawn against macsecs put on this axis: every abscissa
    /// times [`AxisScale::per_macsec`], and the label.
    pub fn applied(&self, mut chart: Chart) -> Chart {
        for series in chart.panels.iter_mut().flat_map(|p| p.series.iter_mut()) {
            for x in &mut series.xs {
                *x *= self.per_macsec;
            }
        }
        chart.x_label = self.label.clone();
        chart
    }
}

/// The shared x axis of a chart as drawn: every finite abscissa of its
/// drawn panels (see [`MAX_PANELS`]).
pub fn x_axis(chart: &Chart) -> (f64, f64) {
    let drawn: Vec<&Panel> = chart.panels.iter().take(MAX_PANELS).collect();
    x_range(&drawn, chart.log_x)
}

/// A strip chart of a run's recorder trace: one panel per channel, machine
/// volts against macsecs, ±reference drawn where the trace comes near it,
/// a trace far beyond the machine's range clipped by [`machine_range`].
pub fn trace_chart(program: &Compiled, trace: &Trace, subtitle: String) -> Chart {
    let panels = trace
        .channels
        .iter()
        .zip(&trace.values)
        .map(|(&c, ys)| {
            let name = &program.components[c].name;
            let label = match program.variable_at(c) {
                Some(v) => format!(
                    "{name} = {} {} × {}",
                    v.volts_per_unit,
                    crate::present::volts_per(&v.unit),
                    v.name
                ),
                None => match program.meters.iter().find(|m| m.component == c) {
                    Some(m) => format!("{name}: integral-square meter {}", m.name),
                    None => format!("{name} ({})", program.components[c].kind),
                },
            };
            let y_range = machine_range(ys, program.reference);
            Panel {
                y_label: format!(
                    "{name} output (V){}",
                    if y_range.is_some() { CLIPPED } else { "" }
                ),
                series: vec![Series::line(label, trace.times.clone(), ys.clone())],
                limits: vec![program.reference, -program.reference],
                y_range,
                ..Panel::default()
            }
        })
        .collect();
    Chart {
        title: program.setup.title.clone(),
        subtitle,
        x_label: MACHINE_TIME.into(),
        panels,
        ..Chart::default()
    }
}

/// A CSV table ([`crate::present::table`]): header row then one row per
/// sample, a column shorter than the others left empty below its end.
pub fn csv(header: &[String], columns: &[&[f64]]) -> String {
    let rows = columns.iter().map(|c| c.len()).max().unwrap_or(0);
    let samples = (0..rows).map(|r| {
        columns
            .iter()
            .map(|c| c.get(r).map_or(String::new(), |v| format!("{v}")))
            .collect::<Vec<_>>()
    });
    crate::present::table::write(std::iter::once(header.to_vec()).chain(samples))
}

/// The recorder trace as CSV: the run's provenance as `#` comment lines
/// (if given), then `time_macsec` and one volts column per channel.
pub fn trace_csv(program: &Program, trace: &Trace, provenance: Option<&Provenance>) -> String {
    let mut header = vec!["time_macsec".to_string()];
    header.extend(
        trace
            .channels
            .iter()
            .map(|&c| format!("{}_V", program.components[c].name)),
    );
    let mut cols: Vec<&[f64]> = vec![&trace.times];
    cols.extend(trace.values.iter().map(|v| v.as_slice()));
    provenance.map_or(String::new(), Provenance::comment_lines) + &csv(&header, &cols)
}
