//! The drawing as one value: groups of primitives (lines, polygons,
//! circles, text) in user units, emitted as SVG text and rendered to PNG
//! through plotters' bitmap backend with the charts' typesetting and
//! bundled Noto Sans — so both views are of one scene.

use std::fmt::Write as _;

use plotters::prelude::*;
use plotters::style::FontStyle;
use plotters_backend::DrawingBackend;
use plotters_backend::text_anchor::{HPos, Pos, VPos};

use crate::present::render::{RenderError, register_font, typeset};

/// A colour, RGB.
pub type Rgb = (u8, u8, u8);

/// Black ink.
pub const INK: Rgb = (0, 0, 0);

/// Where a text's anchor point is along its line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Anchor {
    /// The text starts there.
    Start,
    /// The text is centred there.
    Middle,
    /// The text ends there.
    End,
}

/// One primitive of the drawing.
#[derive(Debug, Clone, PartialEq)]
pub enum Prim {
    /// An open polyline.
    Line {
        /// Its corners.
        points: Vec<(f64, f64)>,
        /// Stroke width.
        width: f64,
        /// Colour.
        color: Rgb,
    },
    /// A closed polygon, outlined (and filled white, so it hides nothing
    /// but what it covers).
    Polygon {
        /// Its corners.
        points: Vec<(f64, f64)>,
        /// Stroke width.
        width: f64,
    },
    /// A circle, outlined (filled white) or filled with its colour.
    Circle {
        /// Centre.
        center: (f64, f64),
        /// Radius.
        radius: f64,
        /// Filled with the ink rather than white.
        filled: bool,
        /// Colour.
        color: Rgb,
    },
    /// One line of text, vertically centred on its anchor.
    Text {
        /// The anchor point.
        at: (f64, f64),
        /// The text.
        text: String,
        /// Size in pixels (the font's ascent − descent, as the charts
        /// size text).
        size: f64,
        /// Where the anchor is along the line.
        anchor: Anchor,
        /// Bold face.
        bold: bool,
        /// Colour.
        color: Rgb,
        /// What it says, for readers of the SVG (`name`, `setting`,
        /// `gain`, `title`…).
        class: &'static str,
    },
    /// A jack: the point a wire ends on (a small dot).
    Jack {
        /// Where.
        at: (f64, f64),
        /// The jack's name (`in1`, `ic`, `out`).
        name: String,
    },
}

/// A group of primitives with what it stands for (SVG `class` and
/// `data-*` attributes).
#[derive(Debug, Clone, PartialEq)]
pub struct Group {
    /// `component`, `wire`, `meter`, `terminal`, `junctions`, `heading`.
    pub class: &'static str,
    /// `data-NAME` attributes, in order.
    pub data: Vec<(&'static str, String)>,
    /// What is drawn.
    pub prims: Vec<Prim>,
}

/// The whole drawing.
#[derive(Debug, Clone, PartialEq)]
pub struct Scene {
    /// Width, user units.
    pub width: f64,
    /// Height, user units.
    pub height: f64,
    /// The groups, drawn in order.
    pub groups: Vec<Group>,
}

/// The width of a text at `size` (for laying labels out).
pub fn text_width(text: &str, size: f64, bold: bool) -> f64 {
    let style = if bold {
        FontStyle::Bold
    } else {
        FontStyle::Normal
    };
    f64::from(typeset::width(text, style, size))
}

/// Noto Sans's line height (ascent − descent) per em: a text `size`
/// pixels high is `size / EM_HEIGHT` in SVG's `font-size`.
const EM_HEIGHT: f64 = (1069.0 + 293.0) / 1000.0;

/// Scale of the PNG over the scene's units.
pub const PNG_SCALE: f64 = 2.0;

fn hex((r, g, b): Rgb) -> String {
    format!("#{r:02x}{g:02x}{b:02x}")
}

/// XML's five escapes.
fn escape(text: &str) -> String {
    text.replace('&', "&amp;")
        .replace('<', "&lt;")
        .replace('>', "&gt;")
        .replace('"', "&quot;")
        .replace('\'', "&apos;")
}

fn points(p: &[(f64, f64)]) -> String {
    p.iter()
        .map(|(x, y)| format!("{} {}", num(*x), num(*y)))
        .collect::<Vec<_>>()
        .join(" ")
}

/// A coordinate (not a quantity a reader reads) rounded to hundredths of
/// a unit, in Rust's shortest form.
fn num(v: f64) -> String {
    let r = (v * 100.0).round() / 100.0;
    format!("{}", r + 0.0)
}

impl Scene {
    /// The scene as an SVG document.
    pub fn svg(&self) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            r#"<svg xmlns="http://www.w3.org/2000/svg" width="{w}" height="{h}" viewBox="0 0 {w} {h}" font-family="Noto Sans, DejaVu Sans, sans-serif">"#,
            w = num(self.width),
            h = num(self.height)
        );
        let _ = writeln!(s, r#"<rect width="100%" height="100%" fill="white"/>"#);
        for g in &self.groups {
            let mut attrs = format!(r#"class="{}""#, g.class);
            for (k, v) in &g.data {
                let _ = write!(attrs, r#" data-{k}="{}""#, escape(v));
            }
            let _ = writeln!(s, "<g {attrs}>");
            for p in &g.prims {
                s.push_str(&svg_prim(p, g.class));
                s.push('\n');
            }
            let _ = writeln!(s, "</g>");
        }
        s.push_str("</svg>\n");
        s
    }

    /// The scene as PNG bytes, [`PNG_SCALE`] pixels per unit.
    pub fn png(&self) -> Result<Vec<u8>, RenderError> {
        register_font();
        let w = (self.width * PNG_SCALE).ceil().max(1.0) as u32;
        let h = (self.height * PNG_SCALE).ceil().max(1.0) as u32;
        let mut buf = vec![255u8; (w as usize) * (h as usize) * 3];
        {
            let mut backend = typeset::Typeset(BitMapBackend::with_buffer(&mut buf, (w, h)));
            for g in &self.groups {
                for p in &g.prims {
                    draw_prim(&mut backend, p, g.class)
                        .map_err(|e| RenderError::Draw(format!("{e:?}")))?;
                }
            }
            backend
                .present()
                .map_err(|e| RenderError::Draw(format!("{e:?}")))?;
        }
        let mut png = Vec::new();
        image::ImageEncoder::write_image(
            image::codecs::png::PngEncoder::new(&mut png),
            &buf,
            w,
            h,
            image::ColorType::Rgb8,
        )
        .map_err(RenderError::Encode)?;
        Ok(png)
    }
}

/// The radius of a jack's dot.
const JACK_RADIUS: f64 = 1.6;

fn svg_prim(p: &Prim, class: &str) -> String {
    match p {
        Prim::Line {
            points: pts,
            width,
            color,
        } => {
            let d: Vec<String> = pts
                .iter()
                .enumerate()
                .map(|(k, (x, y))| {
                    format!("{}{} {}", if k == 0 { 'M' } else { 'L' }, num(*x), num(*y))
                })
                .collect();
            format!(
                r#"<path d="{}" fill="none" stroke="{}" stroke-width="{}" stroke-linejoin="round"/>"#,
                d.join(" "),
                hex(*color),
                num(*width)
            )
        }
        Prim::Polygon { points: pts, width } => format!(
            r#"<polygon points="{}" fill="white" stroke="black" stroke-width="{}" stroke-linejoin="round"/>"#,
            points(pts),
            num(*width)
        ),
        Prim::Circle {
            center,
            radius,
            filled,
            color,
        } => {
            let fill = if *filled { hex(*color) } else { "white".into() };
            let class = if class == "junctions" {
                r#" class="junction""#
            } else {
                ""
            };
            format!(
                r#"<circle{class} cx="{}" cy="{}" r="{}" fill="{fill}" stroke="{}" stroke-width="1.2"/>"#,
                num(center.0),
                num(center.1),
                num(*radius),
                hex(*color)
            )
        }
        Prim::Text {
            at,
            text,
            size,
            anchor,
            bold,
            color,
            class,
        } => {
            let anchor = match anchor {
                Anchor::Start => "start",
                Anchor::Middle => "middle",
                Anchor::End => "end",
            };
            let weight = if *bold { r#" font-weight="bold""# } else { "" };
            format!(
                r#"<text class="{class}" x="{}" y="{}" font-size="{}" text-anchor="{anchor}" dominant-baseline="central" fill="{}"{weight}>{}</text>"#,
                num(at.0),
                num(at.1),
                num(size / EM_HEIGHT),
                hex(*color),
                escape(text)
            )
        }
        Prim::Jack { at, name } => format!(
            r#"<circle class="jack" data-jack="{}" cx="{}" cy="{}" r="{JACK_RADIUS}" fill="black"/>"#,
            escape(name),
            num(at.0),
            num(at.1)
        ),
    }
}

fn px((x, y): (f64, f64)) -> (i32, i32) {
    (
        (x * PNG_SCALE).round() as i32,
        (y * PNG_SCALE).round() as i32,
    )
}

fn style(color: Rgb, width: f64, filled: bool) -> ShapeStyle {
    let c = RGBColor(color.0, color.1, color.2);
    let s = ShapeStyle::from(&c).stroke_width((width * PNG_SCALE).round().max(1.0) as u32);
    if filled { s.filled() } else { s }
}

type Backend<'a> = typeset::Typeset<BitMapBackend<'a>>;
type Drawn<'a> =
    Result<(), plotters_backend::DrawingErrorKind<<Backend<'a> as DrawingBackend>::ErrorType>>;

/// A thick polyline as the bitmap backend draws one: each segment a filled
/// quadrilateral (plotters' own wide lines leave gaps at corners), with
/// round joins.
fn thick<'a>(b: &mut Backend<'a>, pts: &[(f64, f64)], width: f64, color: Rgb) -> Drawn<'a> {
    let w = width * PNG_SCALE;
    let ink = style(color, 1.0, true);
    if w <= 1.5 {
        return b.draw_path(pts.iter().map(|&p| px(p)), &style(color, width, false));
    }
    for seg in pts.windows(2) {
        let (a, c) = (
            (seg[0].0 * PNG_SCALE, seg[0].1 * PNG_SCALE),
            (seg[1].0 * PNG_SCALE, seg[1].1 * PNG_SCALE),
        );
        let (dx, dy) = (c.0 - a.0, c.1 - a.1);
        let len = (dx * dx + dy * dy).sqrt();
        if len < 1e-9 {
            continue;
        }
        let (nx, ny) = (-dy / len * w / 2.0, dx / len * w / 2.0);
        let quad = [
            (a.0 + nx, a.1 + ny),
            (c.0 + nx, c.1 + ny),
            (c.0 - nx, c.1 - ny),
            (a.0 - nx, a.1 - ny),
        ];
        b.fill_polygon(
            quad.iter()
                .map(|&(x, y)| (x.round() as i32, y.round() as i32)),
            &ink,
        )?;
    }
    for &p in pts {
        b.draw_circle(px(p), (w / 2.0).round().max(1.0) as u32, &ink, true)?;
    }
    Ok(())
}

fn draw_prim<'a>(b: &mut Backend<'a>, p: &Prim, class: &str) -> Drawn<'a> {
    match p {
        Prim::Line {
            points: pts,
            width,
            color,
        } => thick(b, pts, *width, *color),
        Prim::Polygon { points: pts, width } => {
            b.fill_polygon(
                pts.iter().map(|&q| px(q)),
                &style((255, 255, 255), 1.0, true),
            )?;
            let mut closed = pts.clone();
            if let Some(&first) = pts.first() {
                closed.push(first);
            }
            thick(b, &closed, *width, INK)
        }
        Prim::Circle {
            center,
            radius,
            filled,
            color,
        } => {
            let r = (radius * PNG_SCALE).round().max(1.0) as u32;
            if *filled {
                b.draw_circle(px(*center), r, &style(*color, 1.0, true), true)
            } else {
                b.draw_circle(px(*center), r, &style((255, 255, 255), 1.0, true), true)?;
                let width = if class == "junctions" { 1.0 } else { 1.2 };
                for k in 0..(width * PNG_SCALE).round().max(1.0) as u32 {
                    b.draw_circle(
                        px(*center),
                        r.saturating_sub(k),
                        &style(*color, 1.0, false),
                        false,
                    )?;
                }
                Ok(())
            }
        }
        Prim::Text {
            at,
            text,
            size,
            anchor,
            bold,
            color,
            ..
        } => {
            let face = if *bold {
                FontStyle::Bold
            } else {
                FontStyle::Normal
            };
            let h = match anchor {
                Anchor::Start => HPos::Left,
                Anchor::Middle => HPos::Center,
                Anchor::End => HPos::Right,
            };
            let font = ("sans-serif", size * PNG_SCALE, face).into_font();
            let ink = RGBColor(color.0, color.1, color.2);
            let ts = TextStyle::from(font)
                .pos(Pos::new(h, VPos::Center))
                .color(&ink);
            b.draw_text(text, &ts, px(*at))
        }
        Prim::Jack { at, .. } => {
            let r = (JACK_RADIUS * PNG_SCALE).round() as u32;
            b.draw_circle(px(*at), r, &style(INK, 1.0, true), true)
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn svg_escapes_text_and_draws_every_primitive() {
        let scene = Scene {
            width: 100.0,
            height: 50.0,
            groups: vec![Group {
                class: "component",
                data: vec![("name", "A<B".into())],
                prims: vec![
                    Prim::Line {
                        points: vec![(0.0, 0.0), (10.0, 0.0)],
                        width: 1.0,
                        color: INK,
                    },
                    Prim::Text {
                        at: (5.0, 5.0),
                        text: "x & y".into(),
                        size: 10.0,
                        anchor: Anchor::Middle,
                        bold: false,
                        color: INK,
                        class: "name",
                    },
                ],
            }],
        };
        let svg = scene.svg();
        assert!(svg.contains(r#"data-name="A&lt;B""#), "{svg}");
        assert!(svg.contains(">x &amp; y</text>"), "{svg}");
        assert!(svg.contains(r#"<path d="M0 0 L10 0""#), "{svg}");
        let png = scene.png().expect("renders");
        assert_eq!(&png[1..4], b"PNG");
    }
}
