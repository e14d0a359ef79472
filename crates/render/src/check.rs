//! Reading back what was written: the CLI reports it, and tests check it.

use crate::RenderError;

/// The shape of a GIF: its screen size and, per frame, the delay in 1/100 s.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct GifInfo {
    pub width: u32,
    pub height: u32,
    pub delays: Vec<u16>,
}

fn bad(what: &'static str, e: impl std::fmt::Display) -> RenderError {
    RenderError::Decode { what, message: e.to_string() }
}

/// Decodes every frame of `bytes`.
pub fn gif_info(bytes: &[u8]) -> Result<GifInfo, RenderError> {
    let mut opts = gif::DecodeOptions::new();
    opts.set_color_output(gif::ColorOutput::Indexed);
    let mut d = opts.read_info(bytes).map_err(|e| bad("GIF", e))?;
    let (width, height) = (u32::from(d.width()), u32::from(d.height()));
    let mut delays = Vec::new();
    while let Some(frame) = d.read_next_frame().map_err(|e| bad("GIF", e))? {
        delays.push(frame.delay);
    }
    Ok(GifInfo { width, height, delays })
}

/// Decodes a PNG and returns its size.
pub fn png_size(bytes: &[u8]) -> Result<(u32, u32), RenderError> {
    let pm = tiny_skia::Pixmap::decode_png(bytes).map_err(|e| bad("PNG", e))?;
    Ok((pm.width(), pm.height()))
}
