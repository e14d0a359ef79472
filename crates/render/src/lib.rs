//! Seeing the motion: stick-figure previews (GIF and contact sheet), plots of the embedding and
//! the residual-variance curve, and the self-contained HTML report of a `reseq run` folder.
//!
//! Everything here is deterministic: the same input gives the same bytes (fixed GIF palette,
//! no timestamps, the shipped DejaVu Sans font for all text).

mod check;
mod plots;
mod preview;
mod report;
mod run;
#[cfg(test)]
mod testutil;
mod text;

pub use check::{gif_info, png_size, GifInfo};
pub use plots::{embedding_plot, residual_variance_plot, Figure, SVG_MAX_ELEMENTS};
pub use preview::{contact_sheet_png, preview_gif, PreviewOptions, Sequence, SheetOptions};
pub use report::{report_html, report_html_of, write_report_html, REPORT_FILE};
pub use run::{RunDir, RunParts};

/// What went wrong while rendering; messages say what and where.
#[derive(Debug, thiserror::Error)]
pub enum RenderError {
    // Transparent: with `{0}` and `#[from]` the artifact's message was printed twice, once
    // as this error's text and again as its source (`reseq plot` on a folder without a run).
    #[error(transparent)]
    Artifact(#[from] reseq_artifacts::ArtifactError),
    #[error("cannot read {path}: {error}")]
    Read { path: String, error: std::io::Error },
    #[error("cannot write {path}: {error}")]
    Write { path: String, error: std::io::Error },
    #[error("invalid render setting: {0}")]
    Setting(String),
    #[error("nothing to draw: {0}")]
    Empty(String),
    #[error("the run folder is inconsistent: {0}")]
    Inconsistent(String),
    #[error("drawing failed: {0}")]
    Draw(String),
    #[error("encoding {what} failed: {message}")]
    Encode { what: &'static str, message: String },
    /// Bytes given to [`gif_info`] or [`png_size`] that do not decode as that format.
    #[error("the {what} does not decode: {message}")]
    Decode { what: &'static str, message: String },
}
