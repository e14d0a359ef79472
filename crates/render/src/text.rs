//! Text on a tiny-skia pixmap, rasterised from the shipped DejaVu Sans with ab_glyph, so
//! previews never depend on the machine's fonts.

use ab_glyph::{Font, FontRef, Glyph, PxScale, ScaleFont};
use std::cell::RefCell;
use std::collections::HashMap;
use std::rc::Rc;
use std::sync::OnceLock;
use tiny_skia::Pixmap;

pub(crate) static DEJAVU: &[u8] = include_bytes!("../../../paper/fonts/DejaVuSans.ttf");

fn font() -> Option<&'static FontRef<'static>> {
    static FONT: OnceLock<Option<FontRef<'static>>> = OnceLock::new();
    FONT.get_or_init(|| FontRef::try_from_slice(DEJAVU).ok()).as_ref()
}

/// A rasterised glyph: the pixel of its bounds' top-left corner and the coverage (clamped to
/// [0, 1]) of each pixel it touches, relative to that corner, in the rasteriser's order.
struct Coverage {
    origin: (i64, i64),
    pixels: Vec<(u32, u32, f32)>,
}

/// Glyphs rasterised on this thread, by glyph, size and position (the bits of each): a
/// preview draws the same titles and digits at the same places in every frame, and
/// rasterising is most of drawing text. The coverage is a function of exactly these, so a
/// cached glyph draws the same pixels. Emptied when it holds `GLYPH_CACHE` glyphs.
type GlyphKey = (u16, [u32; 4]);
/// Glyphs a thread's cache holds at most (a few hundred kB).
const GLYPH_CACHE: usize = 4096;

thread_local! {
    static GLYPHS: RefCell<HashMap<GlyphKey, Option<Rc<Coverage>>>> =
        RefCell::new(HashMap::new());
}

fn coverage(font: &FontRef<'static>, glyph: Glyph) -> Option<Rc<Coverage>> {
    let (scale, at) = (glyph.scale, glyph.position);
    let key = (glyph.id.0, [scale.x, scale.y, at.x, at.y].map(f32::to_bits));
    GLYPHS.with(|cache| {
        if let Some(found) = cache.borrow().get(&key) {
            return found.clone();
        }
        let made = font.outline_glyph(glyph).map(|outline| {
            let bounds = outline.px_bounds();
            let mut pixels = Vec::new();
            outline.draw(|gx, gy, c| pixels.push((gx, gy, c.clamp(0.0, 1.0))));
            Rc::new(Coverage { origin: (bounds.min.x as i64, bounds.min.y as i64), pixels })
        });
        let mut cache = cache.borrow_mut();
        if cache.len() >= GLYPH_CACHE {
            cache.clear();
        }
        cache.insert(key, made.clone());
        made
    })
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
        let Some(coverage) = coverage(font, glyph) else { continue };
        let (left, top) = coverage.origin;
        for &(gx, gy, a) in &coverage.pixels {
            let px = left + i64::from(gx);
            let py = top + i64::from(gy);
            if px < 0 || py < 0 || px >= w || py >= h {
                continue;
            }
            let at = ((py * w + px) * 4) as usize;
            if let Some(pixel) = data.get_mut(at..at + 3) {
                for (dst, src) in pixel.iter_mut().zip(rgb) {
                    let v = f32::from(*dst) * (1.0 - a) + f32::from(src) * a;
                    *dst = v.round().clamp(0.0, 255.0) as u8;
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;

    /// [`draw`] as it was before the glyph cache: every glyph rasterised where it is drawn.
    fn draw_uncached(pixmap: &mut Pixmap, text: &str, x: f32, y: f32, size: f32, rgb: [u8; 3]) {
        let font = font().unwrap();
        let scale = PxScale::from(size);
        let scaled = font.as_scaled(scale);
        let baseline = y + scaled.ascent();
        let (w, h) = (pixmap.width() as i64, pixmap.height() as i64);
        let data = pixmap.data_mut();
        let (mut caret, mut prev) = (x, None);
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
                for (dst, src) in data[at..at + 3].iter_mut().zip(rgb) {
                    let v = f32::from(*dst) * (1.0 - a) + f32::from(src) * a;
                    *dst = v.round().clamp(0.0, 255.0) as u8;
                }
            });
        }
    }

    #[test]
    fn cached_glyphs_draw_the_pixels_of_rasterising_them_again() {
        // Twice over (the second time from the cache), over text already there, at
        // fractional positions and partly outside the picture.
        let cases = [("frame 12 / 340", 3.3, 2.0, 13.0), ("Jump 1 -> 88", -4.6, 20.25, 17.0)];
        for round in 0..2 {
            let mut cached = Pixmap::new(120, 40).unwrap();
            cached.fill(tiny_skia::Color::WHITE);
            let mut plain = cached.clone();
            for (text, x, y, size) in cases {
                draw(&mut cached, text, x, y, size, [200, 40, 10]);
                draw_uncached(&mut plain, text, x, y, size, [200, 40, 10]);
            }
            assert!(cached.data() == plain.data(), "round {round}");
            assert!(cached.data().iter().any(|&v| v != 255), "nothing drawn");
        }
    }
}
