//! Text on a tiny-skia pixmap, rasterised from the shipped DejaVu Sans with ab_glyph, so
//! previews never depend on the machine's fonts.

use ab_glyph::{Font, FontRef, PxScale, ScaleFont};
use std::sync::OnceLock;
use tiny_skia::Pixmap;

pub(crate) static DEJAVU: &[u8] = include_bytes!("../../../paper/fonts/DejaVuSans.ttf");

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(DEJAVU).ok()).as_ref()
}

/// Width in pixels of `text` at `size` pixels.
pub(crate) fn width(text: &str, size: f32) -> f32 {
    let Some(font) = font() else { return 0.0 };
    let scaled = font.as_scaled(PxScale::from(size));
    let mut w = 0.0;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            w += scaled.kern(p, id);
        }
        w += scaled.h_advance(id);
        prev = Some(id);
    }
    w
}

/// Draws `text` with its top-left corner at (x, y), in an opaque colour, blending coverage
/// over what is there (the pixmaps here are opaque, so premultiplied = straight RGB).
pub(crate) fn draw(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, size: f32, rgb: [u8; 3]) {
    let Some(font) = font() else { return };
    let scale = PxScale::from(size);
    let scaled = font.as_scaled(scale);
    let baseline = y + scaled.ascent();
    let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
    let data = pixmap.data_mut();
    let mut caret = x;
    let mut prev = None;
    for c in text.chars() {
        let id = scaled.glyph_id(c);
        if let Some(p) = prev {
            caret += scaled.kern(p, id);
        }
        let glyph = id.with_scale_and_position(scale, ab_glyph::point(caret, baseline));
        caret += scaled.h_advance(id);
        prev = Some(id);
        let Some(outline) = font.outline_glyph(glyph) else { continue };
        let bounds = outline.px_bounds();
        outline.draw(|gx, gy, coverage| {
            let px = bounds.min.x as i64 + i64::from(gx);
            let py = bounds.min.y as i64 + i64::from(gy);
            if px < 0 || py < 0 || px >= w || py >= h {
                return;
            }
            let a = coverage.clamp(0.0, 1.0);
            let at = ((py * w + px) * 4) as usize;
            if let Some(pixel) = data.get_mut(at..at + 3) {
                for (dst, src) in pixel.iter_mut().zip(rgb) {
                    let v = f32::from(*dst) * (1.0 - a) + f32::from(src) * a;
                    *dst = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        });
    }
}
