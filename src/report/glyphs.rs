//! PNG text with every glyph where the font puts it.
//!
//! plotters 0.3.7's `ab_glyph` text path draws each glyph's bitmap at the pen position without
//! its left side bearing (the outline's `px_bounds().min.x`), so letters sit unevenly: narrow
//! glyphs lean on their left neighbours and wide ones leave gaps. [`GlyphBackend`] wraps the
//! bitmap backend and draws text itself: the same layout box (advance widths and kerning, so
//! anchors, label sizes and the figure layout do not change), the same vertical placement, but
//! each glyph rasterised at its own pixel bounds from a sub-pixel pen position. Everything else
//! is the bitmap backend's. The SVG backend writes text as text and needs none of this.

use std::sync::OnceLock;

use ab_glyph::{point, Font, FontRef, ScaleFont};
use plotters::backend::BitMapBackend;
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};

/// The shipped face, parsed once (the same bytes plotters registers, see `figures::register_font`).
fn face(ttf: &'static [u8]) -> Option<&'static FontRef<'static>> {
    static FACE: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FACE.get_or_init(|| FontRef::try_from_slice(ttf).ok()).as_ref()
}

/// A bitmap backend whose text is drawn with correct glyph placement (see the module doc).
pub struct GlyphBackend<'a> {
    inner: BitMapBackend<'a>,
    font: &'static FontRef<'static>,
}

impl<'a> GlyphBackend<'a> {
    /// Wraps `inner`, drawing text with the TrueType face `ttf`; `None` if it does not parse.
    pub fn new(inner: BitMapBackend<'a>, ttf: &'static [u8]) -> Option<Self> {
        Some(GlyphBackend { inner, font: face(ttf)? })
    }
}

type Res<E> = Result<(), DrawingErrorKind<E>>;

impl<'a> DrawingBackend for GlyphBackend<'a> {
    type ErrorType = <BitMapBackend<'a> as DrawingBackend>::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }
    fn ensure_prepared(&mut self) -> Res<Self::ErrorType> {
        self.inner.ensure_prepared()
    }
    fn present(&mut self) -> Res<Self::ErrorType> {
        self.inner.present()
    }
    fn draw_pixel(&mut self, point: BackendCoord, color: BackendColor) -> Res<Self::ErrorType> {
        self.inner.draw_pixel(point, color)
    }
    fn draw_line<S: BackendStyle>(&mut self, from: BackendCoord, to: BackendCoord, style: &S) -> Res<Self::ErrorType> {
        self.inner.draw_line(from, to, style)
    }
    fn draw_rect<S: BackendStyle>(
        &mut self,
        upper_left: BackendCoord,
        bottom_right: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Res<Self::ErrorType> {
        self.inner.draw_rect(upper_left, bottom_right, style, fill)
    }
    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Res<Self::ErrorType> {
        self.inner.draw_path(path, style)
    }
    fn draw_circle<S: BackendStyle>(
        &mut self,
        center: BackendCoord,
        radius: u32,
        style: &S,
        fill: bool,
    ) -> Res<Self::ErrorType> {
        self.inner.draw_circle(center, radius, style, fill)
    }
    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Res<Self::ErrorType> {
        self.inner.fill_polygon(vert, style)
    }
    fn blit_bitmap(&mut self, pos: BackendCoord, size: (u32, u32), src: &[u8]) -> Res<Self::ErrorType> {
        self.inner.blit_bitmap(pos, size, src)
    }

    /// As plotters' default `draw_text` (anchor, layout box, rotation, clipping), with the glyph
    /// placement of the module doc.
    fn draw_text<T: BackendTextStyle>(&mut self, text: &str, style: &T, pos: BackendCoord) -> Res<Self::ErrorType> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let ((min_x, min_y), (max_x, max_y)) =
            style.layout_box(text).map_err(|e| DrawingErrorKind::FontError(Box::new(e)))?;
        let (width, height) = (max_x - min_x, max_y - min_y);
        let dx = match style.anchor().h_pos {
            HPos::Left => 0,
            HPos::Right => -width,
            HPos::Center => -width / 2,
        };
        let dy = match style.anchor().v_pos {
            VPos::Top => 0,
            VPos::Center => -height / 2,
            VPos::Bottom => -height,
        };
        let trans = style.transform();
        let (w, h) = self.get_size();
        let size = style.size() as f32;
        let font = self.font.as_scaled(size);
        let mut pen = 0.0f32;
        let mut prev = None;
        let mut pixels = Vec::new();
        for c in text.chars() {
            let id = font.glyph_id(c);
            if let Some(p) = prev {
                pen += font.kern(p, id);
            }
            prev = Some(id);
            if let Some(outline) = font.outline_glyph(id.with_scale_and_position(font.scale(), point(pen, 0.0))) {
                let b = outline.px_bounds();
                // Vertical placement as plotters' (its glyph origin is at half the size).
                let (x0, y0) = (b.min.x as i32, (size / 2.0 + b.min.y) as i32);
                outline.draw(|x, y, cov| pixels.push((x0 + x as i32, y0 + y as i32, cov)));
            }
            pen += font.h_advance(id);
        }
        for (x, y, cov) in pixels {
            let (x, y) = trans.transform(x + dx - min_x, y + dy - min_y);
            let (x, y) = (pos.0 + x, pos.1 + y);
            if x >= 0 && x < w as i32 && y >= 0 && y < h as i32 {
                self.inner.draw_pixel((x, y), color.mix(f64::from(cov)))?;
            }
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::report::figures::{register_font, FONT, FONT_TTF};
    use plotters::prelude::*;

    /// Leftmost inked column of `text` drawn at x = 20 (size 60), with or without the wrapper.
    fn leftmost_ink(text: &str, fixed: bool) -> i32 {
        register_font().unwrap();
        let (w, h) = (400u32, 120u32);
        let mut rgb = vec![255u8; 3 * (w * h) as usize];
        {
            let style = (FONT, 60).into_font().color(&BLACK);
            let backend = BitMapBackend::with_buffer(&mut rgb, (w, h));
            if fixed {
                let root = GlyphBackend::new(backend, FONT_TTF).unwrap().into_drawing_area();
                root.draw(&Text::new(text, (20, 20), style)).unwrap();
                root.present().unwrap();
            } else {
                let root = backend.into_drawing_area();
                root.draw(&Text::new(text, (20, 20), style)).unwrap();
                root.present().unwrap();
            }
        }
        (0..w as usize).find(|&x| (0..h as usize).any(|y| rgb[3 * (y * w as usize + x)] < 255)).unwrap() as i32
    }

    #[test]
    fn glyphs_start_at_their_left_side_bearing() {
        // The font's own metric (hmtx) is the reference: ink starts at pen + left side bearing.
        let font = FontRef::try_from_slice(FONT_TTF).unwrap();
        let scaled = font.as_scaled(60.0);
        for c in ['H', 'W', 'i', 'o'] {
            let lsb = scaled.h_side_bearing(scaled.glyph_id(c));
            let got = leftmost_ink(&c.to_string(), true);
            assert!((got - (20 + lsb.floor() as i32)).abs() <= 1, "{c}: ink at {got}, lsb {lsb}");
        }
        // plotters' own path drops the bearing (why the wrapper exists): 'H' starts ~5 px early.
        let lsb_h = scaled.h_side_bearing(scaled.glyph_id('H'));
        assert!(lsb_h > 4.0);
        assert!(leftmost_ink("H", false) < 20 + lsb_h as i32 - 2, "plotters now places glyphs itself");
    }
}
