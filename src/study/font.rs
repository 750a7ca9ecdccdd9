//! Text for the figures: the embedded DejaVu Sans (`fonts/DejaVuSans.ttf`, Bitstream Vera
//! licence in `fonts/LICENSE-DejaVu.txt`), its metrics, and [`Fonted`], a plotters backend
//! wrapper that measures text with that font and, for bitmaps, rasterizes it.
//!
//! Owns: glyph layout and rasterization (ab_glyph), so the PNGs need no system font and
//! come out byte-identical on every machine, and the SVGs are laid out with the metrics of
//! the font they name; and thick bitmap lines drawn segment by segment with round joints.
//! Must not know what a figure shows.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont, point};
use plotters_backend::text_anchor::{HPos, VPos};
use plotters_backend::{BackendColor, BackendCoord, BackendStyle, BackendTextStyle, DrawingBackend, DrawingErrorKind};

/// The font file, embedded.
const DEJAVU_SANS: &[u8] = include_bytes!("fonts/DejaVuSans.ttf");

/// The SVG `font-family` of every text: the embedded font first.
pub const FAMILY: &str = "DejaVu Sans, Verdana, sans-serif";

fn font() -> FontRef<'static> {
    FontRef::try_from_slice(DEJAVU_SANS).expect("the embedded DejaVu Sans is a valid TrueType font")
}

/// plotters' font size is 1.24 em (its SVG backend writes `font-size = size / 1.24`).
pub const SIZE_PER_EM: f64 = 1.24;

/// The ab_glyph scale of plotters' font size `size` px (an em of `size / 1.24` px).
fn scale(f: &FontRef<'_>, size: f64) -> PxScale {
    let units = f.units_per_em().unwrap_or(2048.0);
    PxScale::from((size / SIZE_PER_EM) as f32 * f.height_unscaled() / units)
}

/// Width and height (px) of `text` at plotters' font size `size` px.
pub fn measure(text: &str, size: f64) -> (f64, f64) {
    let f = font();
    let sf = f.as_scaled(scale(&f, size));
    let mut w = 0.0f32;
    let mut prev = None;
    for c in text.chars() {
        let id = sf.glyph_id(c);
        if let Some(p) = prev {
            w += sf.kern(p, id);
        }
        w += sf.h_advance(id);
        prev = Some(id);
    }
    (f64::from(w), f64::from(sf.ascent() - sf.descent()))
}

/// A backend whose text is measured with the embedded font and, when `raster`, drawn
/// with it pixel by pixel (for bitmaps); otherwise the inner backend writes the text
/// (SVG `<text>`).
pub struct Fonted<B> {
    /// The wrapped backend.
    pub inner: B,
    /// Rasterize text here (bitmaps) instead of passing it on.
    pub raster: bool,
}

impl<B: DrawingBackend> Fonted<B> {
    fn raster_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<B::ErrorType>> {
        let color = style.color();
        if color.alpha == 0.0 {
            return Ok(());
        }
        let f = font();
        let sf = f.as_scaled(scale(&f, style.size()));
        let (w, h) = measure(text, style.size());
        let (w, h) = (w.round() as i32, h.round() as i32);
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
        let trans = style.transform();
        let (bw, bh) = self.inner.get_size();
        let mut x = 0.0f32;
        let mut prev = None;
        let mut result = Ok(());
        for c in text.chars() {
            let id = sf.glyph_id(c);
            if let Some(p) = prev {
                x += sf.kern(p, id);
            }
            let glyph = id.with_scale_and_position(sf.scale(), point(x, sf.ascent()));
            x += sf.h_advance(id);
            prev = Some(id);
            let Some(outline) = f.outline_glyph(glyph) else { continue };
            let b = outline.px_bounds();
            outline.draw(|gx, gy, cov| {
                if result.is_err() || cov <= 0.0 {
                    return;
                }
                let lx = b.min.x as i32 + gx as i32 + dx;
                let ly = b.min.y as i32 + gy as i32 + dy;
                let (tx, ty) = trans.transform(lx, ly);
                let (px, py) = (pos.0 + tx, pos.1 + ty);
                if px >= 0 && py >= 0 && (px as u32) < bw && (py as u32) < bh {
                    let c = BackendColor { alpha: color.alpha * f64::from(cov.min(1.0)), rgb: color.rgb };
                    result = self.inner.draw_pixel((px, py), c);
                }
            });
            if result.is_err() {
                break;
            }
        }
        result
    }
}

impl<B: DrawingBackend> DrawingBackend for Fonted<B> {
    type ErrorType = B::ErrorType;

    fn get_size(&self) -> (u32, u32) {
        self.inner.get_size()
    }

    fn ensure_prepared(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.ensure_prepared()
    }

    fn present(&mut self) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.present()
    }

    fn draw_pixel(&mut self, p: BackendCoord, c: BackendColor) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_pixel(p, c)
    }

    fn draw_line<S: BackendStyle>(
        &mut self,
        from: BackendCoord,
        to: BackendCoord,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_line(from, to, style)
    }

    fn draw_rect<S: BackendStyle>(
        &mut self,
        a: BackendCoord,
        b: BackendCoord,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_rect(a, b, style, fill)
    }

    fn draw_path<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        path: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        // plotters' bitmap path of a thick line joins segments with unlimited miters: a
        // spike in the data becomes a line across the whole image. Draw segments with round
        // joints instead.
        let w = style.stroke_width();
        if !self.raster || w <= 1 {
            return self.inner.draw_path(path, style);
        }
        let pts: Vec<BackendCoord> = path.into_iter().collect();
        for seg in pts.windows(2) {
            self.inner.draw_line(seg[0], seg[1], style)?;
        }
        for &p in pts.iter().skip(1).take(pts.len().saturating_sub(2)) {
            self.inner.draw_circle(p, w / 2, &style.color(), true)?;
        }
        Ok(())
    }

    fn draw_circle<S: BackendStyle>(
        &mut self,
        c: BackendCoord,
        r: u32,
        style: &S,
        fill: bool,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.draw_circle(c, r, style, fill)
    }

    fn fill_polygon<S: BackendStyle, I: IntoIterator<Item = BackendCoord>>(
        &mut self,
        vert: I,
        style: &S,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.fill_polygon(vert, style)
    }

    fn draw_text<S: BackendTextStyle>(
        &mut self,
        text: &str,
        style: &S,
        pos: BackendCoord,
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        if self.raster { self.raster_text(text, style, pos) } else { self.inner.draw_text(text, style, pos) }
    }

    fn estimate_text_size<S: BackendTextStyle>(
        &self,
        text: &str,
        style: &S,
    ) -> Result<(u32, u32), DrawingErrorKind<Self::ErrorType>> {
        let (w, h) = measure(text, style.size());
        Ok((w.ceil() as u32, h.ceil() as u32))
    }

    fn blit_bitmap(
        &mut self,
        pos: BackendCoord,
        size: (u32, u32),
        src: &[u8],
    ) -> Result<(), DrawingErrorKind<Self::ErrorType>> {
        self.inner.blit_bitmap(pos, size, src)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn text_width_grows_with_length_and_size() {
        let (w1, h1) = measure("speed", 8.0);
        let (w2, _) = measure("speed [rpm]", 8.0);
        let (w3, h3) = measure("speed", 16.0);
        assert!(w1 > 10.0 && w2 > w1, "{w1} {w2}");
        assert!((w3 / w1 - 2.0).abs() < 0.05 && (h3 / h1 - 2.0).abs() < 0.05);
    }
}
