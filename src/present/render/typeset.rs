//! Text on the charts, set as the font means it: each glyph drawn at the
//! pen plus its left side bearing, the pen advanced by the glyph's advance
//! and the font's kerning. Plotters' own `ab_glyph` text path draws every
//! glyph's ink from the pen, dropping the bearing, so letters bunch and
//! gape ("tim e", "(m acsecs)", "(1960)gust"); [`Typeset`] wraps a backend
//! and draws all text itself (titles, legends, ticks, axis labels, rotated
//! too), with the bundled Noto Sans.

use std::sync::OnceLock;

use ab_glyph::{Font, FontRef, GlyphId, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{
    BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind,
    FontStyle,
};

/// Noto Sans regular and bold, parsed once.
fn fonts() -> &'static (FontRef<'static>, FontRef<'static>) {
    static FONTS: OnceLock<(FontRef<'static>, FontRef<'static>)> = OnceLock::new();
    FONTS.get_or_init(|| {
        // The bundled fonts are valid TrueType files.
        let parse = |bytes| FontRef::try_from_slice(bytes).expect("bundled Noto Sans parses");
        (parse(notosans::REGULAR_TTF), parse(notosans::BOLD_TTF))
    })
}

/// The face for a style: bold, or regular for every other style.
fn face(style: FontStyle) -> &'static FontRef<'static> {
    let (regular, bold) = fonts();
    match style {
        FontStyle::Bold => bold,
        _ => regular,
    }
}

/// A line of text laid out: its box and each pixel's coverage in it.
#[derive(Debug, Clone, PartialEq)]
pub struct Layout {
    /// Advance width (pen travel), pixels.
    pub width: f32,
    /// Line height (ascent − descent), pixels.
    pub height: f32,
    /// Covered pixels `(x, y, coverage)` relative to the box's top left,
    /// baseline at the ascent.
    pub pixels: Vec<(i32, i32, f32)>,
}

/// Each glyph of `text` with its pen position, and the pen's end: the
/// advances plus the font's kerning.
fn pen_positions<F: Font, S: ScaleFont<F>>(font: &S, text: &str) -> (Vec<(GlyphId, f32)>, f32) {
    let mut pen = 0.0f32;
    let mut prev: Option<GlyphId> = None;
    let mut placed = Vec::with_capacity(text.len());
    for c in text.chars() {
        let id = font.glyph_id(c);
        if let Some(p) = prev {
            pen += font.kern(p, id);
        }
        prev = Some(id);
        placed.push((id, pen));
        pen += font.h_advance(id);
    }
    (placed, pen)
}

/// The advance width of `text` in `style` at `size` pixels, without
/// rasterising it (for fitting legends and labels).
pub fn width(text: &str, style: FontStyle, size: f64) -> f32 {
    let font = face(style).as_scaled(PxScale::from(size as f32));
    pen_positions(&font, text).1
}

/// Lays out `text` in `style` at `size` pixels (the font's ascent −
/// descent, as plotters sizes fonts).
pub fn layout(text: &str, style: FontStyle, size: f64) -> Layout {
    let font = face(style).as_scaled(PxScale::from(size as f32));
    let ascent = font.ascent();
    let (placed, width) = pen_positions(&font, text);
    let mut pixels = Vec::new();
    for (id, pen) in placed {
        let glyph = id.with_scale_and_position(font.scale(), point(pen, ascent));
        if let Some(outline) = font.outline_glyph(glyph) {
            let bounds = outline.px_bounds();
            let (x0, y0) = (bounds.min.x as i32, bounds.min.y as i32);
            outline.draw(|x, y, cover| {
                if cover > 0.0 {
                    pixels.push((x0 + x as i32, y0 + y as i32, cover.min(1.0)));
                }
            });
        }
    }
    Layout {
        width,
        height: font.height(),
        pixels,
    }
}

/// A drawing backend whose text is set by [`layout`]; everything else is
/// the wrapped backend's.
pub struct Typeset<B>(pub B);

impl<B: DrawingBackend> DrawingBackend for Typeset<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.0.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.present()
    }

    fn draw_pixel(
        &mut self,
        point: BackendCoord,
        color: BackendColor,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_pixel(point, color)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_rect(upper_left, bottom_right, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_path(path, style)
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.draw_circle(center, radius, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.fill_polygon(vert, style)
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        (w, h): (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        self.0.blit_bitmap(pos, (w, h), src)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let set = layout(text, style.style(), style.size());
        let (w, h) = (set.width.round() as i32, set.height.round() as i32);
        let anchor = style.anchor();
        let dx = match anchor.h_pos {
            HPos::Left => 0,
            HPos::Right => -w,
            HPos::Center => -w / 2,
        };
        let dy = match anchor.v_pos {
            VPos::Top => 0,
            VPos::Center => -h / 2,
            VPos::Bottom => -h,
        };
        let turn = style.transform();
        let (width, height) = self.get_size();
        for (x, y, cover) in set.pixels {
            let (x, y) = turn.transform(x + dx, y + dy);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && y >= 0 && (x as u32) < width && (y as u32) < height {
                self.0.draw_pixel(
                    (x, y),
                    BackendColor {
                        alpha: color.alpha * f64::from(cover),
                        rgb: color.rgb,
                    },
                )?;
            }
        }
        Ok(())
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<B::ErrorType>> {
        let set = layout(text, style.style(), style.size());
        Ok((set.width.ceil() as u32, set.height.ceil() as u32))
    }
}
