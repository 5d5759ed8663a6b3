//! What a two-gain map ([`crate::study::map`]) shows: its text (the grid,
//! how many points are valid and why the others are not, the least), its
//! CSV (one row per point) and its contour chart: the objective's contours
//! at multiples of its least value (marching squares,
//! [`crate::present::contour`]), the points that are not valid filled by
//! cause (unstable, overloaded, diverged, not settled, refused: each its
//! colour and mark, with a legend), and the least starred.

use plotters::prelude::*;
use plotters::style::FontStyle;

use crate::present::contour::contour;
use crate::present::outcome::key;
use crate::present::render::typeset::Typeset;
use crate::present::render::{RenderError, clip, register_font, tick_label};
use crate::present::{Quantity, exact, finite, labelled, show, table};
use crate::study::map::{Map, MapLeast};
use crate::study::{Objective, Status};

/// The chart's size, pixels.
const SIZE: (u32, u32) = (1200, 900);
/// Height of the title band, pixels.
const TITLE: u32 = 90;
/// Width of the legend column, pixels.
const LEGEND: u32 = 330;

/// Multiples of the least value the contours are drawn at (those below the
/// largest valid value).
pub const LEVELS: [f64; 12] = [
    1.02, 1.05, 1.1, 1.2, 1.5, 2.0, 3.0, 5.0, 10.0, 20.0, 50.0, 100.0,
];

/// The causes a point is not valid for, in the legend's order: status, its
/// word, fill and mark colour.
const CAUSES: [(Status, &str, RGBColor, RGBColor); 5] = [
    (
        Status::Unstable,
        "unstable",
        RGBColor(248, 196, 196),
        RGBColor(190, 30, 30),
    ),
    (
        Status::Overloaded,
        "overloaded",
        RGBColor(255, 222, 170),
        RGBColor(200, 110, 0),
    ),
    (
        Status::Diverged,
        "diverged",
        RGBColor(214, 192, 235),
        RGBColor(110, 50, 160),
    ),
    (
        Status::NotSettled,
        "not settled",
        RGBColor(220, 220, 220),
        RGBColor(90, 90, 90),
    ),
    (
        Status::Refused,
        "refused",
        RGBColor(175, 175, 175),
        RGBColor(40, 40, 40),
    ),
];

/// The cause a point's status is shown under (`None` for a valid point).
fn cause(status: Status) -> Option<usize> {
    let s = match status {
        Status::Settled | Status::FullLength | Status::ReadAsPlanned => return None,
        s => s,
    };
    CAUSES.iter().position(|c| c.0 == s)
}

/// The map's CSV: one row per point, x then y, its status and the
/// objective (empty where the point is not valid).
pub fn csv(map: &Map, objective: &Objective) -> String {
    let head = vec![
        map.x.name.clone(),
        map.y.name.clone(),
        "status".to_string(),
        format!("{}_V2macsec", objective.name()),
    ];
    let rows = map.evals.iter().enumerate().map(|(k, e)| {
        let nx = map.x.values.len();
        vec![
            exact(map.x.values[k % nx]),
            exact(map.y.values[k / nx]),
            key(e.outcome.status).to_string(),
            e.value(objective)
                .and_then(finite)
                .map_or(String::new(), exact),
        ]
    });
    table::write(std::iter::once(head).chain(rows))
}

/// The least as a line: `least R = 12.3 at K1 = 0.3, K3 = 300`, flagged
/// when it lies on the grid's edge.
pub fn least_line(map: &Map, objective: &Objective, least: Option<&MapLeast>) -> String {
    match least {
        Some(l) => format!(
            "least     {} = {} at {} = {}, {} = {}{}",
            objective.name(),
            show(l.objective, Quantity::Reading),
            map.x.name,
            exact(l.x),
            map.y.name,
            exact(l.y),
            if l.on_edge {
                " (on the grid's edge: the minimum may lie outside it)"
            } else {
                ""
            }
        ),
        None => format!(
            "least     none: no point of the map has a valid {}",
            objective.name()
        ),
    }
}

/// How many points are valid, and how many are not for each cause:
/// `135 valid, 47 unstable, 43 overloaded`.
pub fn counts(map: &Map) -> String {
    let valid = map.evals.iter().filter(|e| e.outcome.valid()).count();
    let mut counts = vec![format!("{valid} valid")];
    for (k, (_, word, _, _)) in CAUSES.iter().enumerate() {
        let n = map
            .evals
            .iter()
            .filter(|e| cause(e.outcome.status) == Some(k))
            .count();
        if n > 0 {
            counts.push(format!("{n} {word}"));
        }
    }
    counts.join(", ")
}

/// The map's text: its grid, the count of each outcome, the least.
pub fn text(map: &Map, objective: &Objective) -> String {
    let (nx, ny) = (map.x.values.len(), map.y.values.len());
    format!(
        "map       {} × {}: {nx} × {ny} points, {}\nobjective {}\n{}\n",
        map.x.name,
        map.y.name,
        counts(map),
        objective.definition(),
        least_line(map, objective, map.least(objective).as_ref())
    )
}

/// What the chart's axes are called: each name with its unit.
pub struct Labels {
    /// The chart's title.
    pub title: String,
    /// Its second line (the sheet, the values fixed).
    pub subtitle: String,
    /// The x axis's unit (may be empty).
    pub x_unit: String,
    /// The y axis's unit.
    pub y_unit: String,
    /// A point to mark with a hollow diamond, with its legend text (the
    /// paper's optimum), if any.
    pub mark: Option<(String, f64, f64)>,
}

/// The contour levels of values whose least is `least` and largest
/// `most`: [`LEVELS`] times the least while below the largest (ten even
/// steps between them where the least is not positive).
pub fn levels(least: f64, most: f64) -> Vec<f64> {
    if least > 0.0 {
        LEVELS
            .iter()
            .map(|m| m * least)
            .filter(|v| *v < most)
            .collect()
    } else {
        (1..10)
            .map(|k| least + (most - least) * f64::from(k) / 10.0)
            .collect()
    }
}

/// The colour of contour `k` of `n`: dark blue near the least to orange far
/// from it.
fn level_colour(k: usize, n: usize) -> RGBColor {
    let t = if n > 1 {
        k as f64 / (n - 1) as f64
    } else {
        0.0
    };
    let mix = |a: u8, b: u8| (f64::from(a) + t * (f64::from(b) - f64::from(a))).round() as u8;
    RGBColor(mix(20, 235), mix(60, 130), mix(160, 20))
}

type Root<'a> = DrawingArea<Typeset<BitMapBackend<'a>>, plotters::coord::Shift>;
type DrawResult = Result<(), Box<dyn std::error::Error>>;

/// A legend entry: its text and how its swatch is drawn.
enum Swatch {
    /// A contour line in its colour.
    Line(RGBColor),
    /// An invalid point's fill and mark.
    Cell(usize),
    /// The least's star.
    Star,
    /// The marked point's diamond.
    Diamond,
}

/// The contour chart of a map as PNG bytes.
pub fn chart(map: &Map, objective: &Objective, labels: &Labels) -> Result<Vec<u8>, RenderError> {
    register_font();
    let (w, h) = SIZE;
    let mut buf = vec![255u8; (w * h * 3) as usize];
    draw(map, objective, labels, &mut buf).map_err(|e| RenderError::Draw(e.to_string()))?;
    let mut png = Vec::new();
    use image::ImageEncoder as _;
    image::codecs::png::PngEncoder::new(&mut png)
        .write_image(&buf, w, h, image::ColorType::Rgb8)
        .map_err(RenderError::Encode)?;
    Ok(png)
}

/// Half the distance to each neighbour of `values[i]` (a cell's extent).
fn half_steps(values: &[f64], i: usize) -> (f64, f64) {
    let step = |a: usize, b: usize| (values[b] - values[a]) / 2.0;
    let n = values.len();
    let low = if i > 0 {
        step(i - 1, i)
    } else {
        step(0, 1.min(n - 1))
    };
    let high = if i + 1 < n { step(i, i + 1) } else { low };
    (low, high)
}

/// Draws the whole chart into `buf`.
fn draw(map: &Map, objective: &Objective, labels: &Labels, buf: &mut [u8]) -> DrawResult {
    let root = Typeset(BitMapBackend::with_buffer(buf, SIZE)).into_drawing_area();
    root.fill(&WHITE)?;
    let (top, body) = root.split_vertically(TITLE);
    top.draw(&Text::new(
        clip(&labels.title),
        (20, 8),
        ("sans-serif", 26).into_font().style(FontStyle::Bold),
    ))?;
    top.draw(&Text::new(
        clip(&labels.subtitle),
        (20, 44),
        ("sans-serif", 18).into_font(),
    ))?;
    let (plot, legend) = body.split_horizontally(SIZE.0 - LEGEND);
    let (xs, ys) = (&map.x.values, &map.y.values);
    let pad = |v: &[f64]| {
        let (lo, hi) = (half_steps(v, 0).0, half_steps(v, v.len() - 1).1);
        (v[0] - lo, v[v.len() - 1] + hi)
    };
    let ((x0, x1), (y0, y1)) = (pad(xs), pad(ys));
    let mut cc = ChartBuilder::on(&plot)
        .margin(15)
        .x_label_area_size(60)
        .y_label_area_size(100)
        .build_cartesian_2d(x0..x1, y0..y1)?;
    let x_label = labelled(&map.x.name, &labels.x_unit);
    let y_label = labelled(&map.y.name, &labels.y_unit);
    cc.configure_mesh()
        .x_desc(clip(&x_label))
        .y_desc(clip(&y_label))
        .label_style(("sans-serif", 16))
        .axis_desc_style(("sans-serif", 18))
        .light_line_style(RGBColor(240, 240, 240))
        .x_label_formatter(&|v| tick_label(*v, x1 - x0))
        .y_label_formatter(&|v| tick_label(*v, y1 - y0))
        .draw()?;
    let mut entries = draw_cells(&root, &mut cc, map)?;
    let least = map.least(objective);
    if let Some(l) = &least {
        entries.extend(draw_contours(&mut cc, map, objective, l.objective)?);
        star(&root, cc.backend_coord(&(l.x, l.y)))?;
        entries.insert(
            0,
            (
                format!(
                    "least {} = {} at {} = {}, {} = {}{}",
                    objective.name(),
                    show(l.objective, Quantity::Figure),
                    map.x.name,
                    show(l.x, Quantity::Figure),
                    map.y.name,
                    show(l.y, Quantity::Figure),
                    if l.on_edge { " (grid's edge)" } else { "" }
                ),
                Swatch::Star,
            ),
        );
    }
    if let Some((text, mx, my)) = &labels.mark {
        diamond(&root, cc.backend_coord(&(*mx, *my)))?;
        entries.insert(least.is_some().into(), (text.clone(), Swatch::Diamond));
    }
    draw_legend(&legend, &entries)?;
    root.present()?;
    Ok(())
}

type Cartesian<'a, 'b> = ChartContext<
    'a,
    Typeset<BitMapBackend<'b>>,
    Cartesian2d<plotters::coord::types::RangedCoordf64, plotters::coord::types::RangedCoordf64>,
>;

/// Draws the contours of the objective at [`levels`] above its least
/// value `least`; returns their legend entries.
fn draw_contours(
    cc: &mut Cartesian,
    map: &Map,
    objective: &Objective,
    least: f64,
) -> Result<Vec<(String, Swatch)>, Box<dyn std::error::Error>> {
    let values = map.objectives(objective);
    let most = values.iter().flatten().copied().fold(least, f64::max);
    let levels = levels(least, most);
    let mut entries = Vec::new();
    for (k, level) in levels.iter().enumerate() {
        let colour = level_colour(k, levels.len());
        let pieces = contour(&map.x.values, &map.y.values, &values, *level);
        cc.draw_series(
            pieces
                .iter()
                .map(|(p, q)| PathElement::new(vec![*p, *q], colour.stroke_width(2))),
        )?;
        let what = if least > 0.0 {
            format!(
                "{} × least = {}",
                exact(LEVELS[k]),
                show(*level, Quantity::Figure)
            )
        } else {
            show(*level, Quantity::Figure)
        };
        entries.push((
            format!("{} = {what}", objective.name()),
            Swatch::Line(colour),
        ));
    }
    Ok(entries)
}

/// Fills each invalid point's cell in its cause's colour with its mark, and
/// dots the valid points; returns the legend entries of the causes present.
fn draw_cells(
    root: &Root,
    cc: &mut Cartesian,
    map: &Map,
) -> Result<Vec<(String, Swatch)>, Box<dyn std::error::Error>> {
    let (xs, ys) = (&map.x.values, &map.y.values);
    let mut counts = [0usize; CAUSES.len()];
    for (k, e) in map.evals.iter().enumerate() {
        let (i, j) = (k % xs.len(), k / xs.len());
        let at = cc.backend_coord(&(xs[i], ys[j]));
        let Some(c) = cause(e.outcome.status) else {
            root.draw(&Circle::new(at, 2, RGBColor(120, 120, 120).filled()))?;
            continue;
        };
        counts[c] += 1;
        let ((xl, xh), (yl, yh)) = (half_steps(xs, i), half_steps(ys, j));
        cc.draw_series(std::iter::once(Rectangle::new(
            [(xs[i] - xl, ys[j] - yl), (xs[i] + xh, ys[j] + yh)],
            CAUSES[c].2.filled(),
        )))?;
        mark(root, at, c)?;
    }
    Ok(CAUSES
        .iter()
        .enumerate()
        .filter(|(c, _)| counts[*c] > 0)
        .map(|(c, (_, word, _, _))| {
            let n = counts[c];
            (
                format!("{word} ({n} point{})", if n == 1 { "" } else { "s" }),
                Swatch::Cell(c),
            )
        })
        .collect())
}

/// Draws cause `c`'s mark centred on pixel `at`: a cross (unstable), a
/// square (overloaded), a triangle (diverged), a circle (not settled), a
/// diamond (refused), as the 1-D sweep marks them.
fn mark(root: &Root, (x, y): (i32, i32), c: usize) -> DrawResult {
    let ink = CAUSES[c].3;
    let s = ink.stroke_width(2);
    match CAUSES[c].0 {
        Status::Unstable => root.draw(&Cross::new((x, y), 4, s))?,
        Status::Overloaded => root.draw(&Rectangle::new([(x - 4, y - 4), (x + 4, y + 4)], s))?,
        Status::Diverged => root.draw(&TriangleMarker::new((x, y), 5, ink.filled()))?,
        Status::NotSettled => root.draw(&Circle::new((x, y), 4, s))?,
        _ => root.draw(&Polygon::new(
            vec![(x, y - 5), (x + 5, y), (x, y + 5), (x - 5, y)],
            ink.filled(),
        ))?,
    }
    Ok(())
}

/// Draws the least's star centred on pixel `(x, y)`.
fn star(root: &Root, (x, y): (i32, i32)) -> DrawResult {
    let wide = BLACK.stroke_width(3);
    root.draw(&Cross::new((x, y), 8, wide))?;
    root.draw(&PathElement::new(vec![(x - 11, y), (x + 11, y)], wide))?;
    root.draw(&PathElement::new(vec![(x, y - 11), (x, y + 11)], wide))?;
    Ok(())
}

/// Draws a hollow diamond centred on pixel `(x, y)`.
fn diamond(root: &Root, (x, y): (i32, i32)) -> DrawResult {
    root.draw(&PathElement::new(
        vec![(x, y - 9), (x + 9, y), (x, y + 9), (x - 9, y), (x, y - 9)],
        RGBColor(0, 130, 60).stroke_width(3),
    ))?;
    Ok(())
}

/// Draws the legend column: each entry's swatch and its text, wrapped at
/// commas to fit.
fn draw_legend(area: &Root, entries: &[(String, Swatch)]) -> DrawResult {
    let mut y = 30;
    let style = ("sans-serif", 15).into_font();
    for (text, swatch) in entries {
        let (sx, sy) = (16, y + 9);
        match swatch {
            Swatch::Line(c) => {
                area.draw(&PathElement::new(
                    vec![(sx - 10, sy), (sx + 12, sy)],
                    c.stroke_width(3),
                ))?;
            }
            Swatch::Cell(c) => {
                area.draw(&Rectangle::new(
                    [(sx - 10, sy - 9), (sx + 12, sy + 9)],
                    CAUSES[*c].2.filled(),
                ))?;
                mark(area, (sx + 1, sy), *c)?;
            }
            Swatch::Star => star(area, (sx + 1, sy))?,
            Swatch::Diamond => diamond(area, (sx + 1, sy))?,
        }
        for line in wrap(text, 34) {
            area.draw(&Text::new(line, (40, y), style.clone()))?;
            y += 20;
        }
        y += 8;
    }
    Ok(())
}

/// `text` in lines of at most about `width` characters, broken after a
/// comma or a space.
fn wrap(text: &str, width: usize) -> Vec<String> {
    let mut lines: Vec<String> = Vec::new();
    let mut line = String::new();
    for word in text.split_inclusive(' ') {
        if !line.is_empty() && line.chars().count() + word.chars().count() > width {
            lines.push(line.trim_end().to_string());
            line.clear();
        }
        line.push_str(word);
    }
    if !line.trim().is_empty() {
        lines.push(line.trim_end().to_string());
    }
    lines
}
