//! `reseq render` and `reseq plot`: previews and figures of a clip or a run.
//!
//! The drawing is in the reseq-render crate; this file only reads inputs and writes files.

use crate::OutputError;
use anyhow::{bail, Context, Result};
use clap::Args;
use reseq_render::{self as render, PreviewOptions, RunDir, Sequence, SheetOptions};
use std::path::{Path, PathBuf};

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A BVH clip or a run folder written by `reseq run`.
    pub input: PathBuf,
    /// Write the animated stick-figure preview (GIF) here [default for a run folder:
    /// <run>/preview.gif].
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
    /// Also write a contact sheet: a PNG grid of evenly spaced frames.
    #[arg(long)]
    pub sheet: Option<PathBuf>,
    /// Run folder only: the source clip and the result side by side.
    #[arg(long)]
    pub compare: bool,
    /// Width of one panel in pixels.
    #[arg(long, default_value_t = PreviewOptions::default().panel_width)]
    pub width: u32,
    /// Height of one panel in pixels.
    #[arg(long, default_value_t = PreviewOptions::default().panel_height)]
    pub height: u32,
    /// Play at no more than this many frames per second (frames are skipped).
    #[arg(long, default_value_t = PreviewOptions::default().max_fps)]
    pub fps: f64,
    /// At most this many GIF frames (longer motions are sampled more sparsely).
    #[arg(long, default_value_t = PreviewOptions::default().max_frames)]
    pub max_frames: usize,
    /// Frames in the contact sheet.
    #[arg(long, default_value_t = SheetOptions::default().count)]
    pub sheet_frames: usize,
    /// A clip's vertical axis [default: detected from the rest pose]; a run folder's is the
    /// one its motion.art records.
    #[arg(long, value_enum)]
    pub up: Option<reseq_artifacts::Up>,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A run folder written by `reseq run`.
    pub run: PathBuf,
    /// Folder for embedding.svg/png and residual_variance.svg/png [default: the run folder].
    #[arg(short = 'o', long = "out")]
    pub out: Option<PathBuf>,
}

fn write(path: &Path, bytes: &[u8]) -> Result<()> {
    crate::safe_io::write_file(path, bytes)
}

pub fn render(a: &RenderArgs) -> Result<()> {
    let preview = PreviewOptions {
        panel_width: a.width,
        panel_height: a.height,
        max_fps: a.fps,
        max_frames: a.max_frames,
    };
    let sheet = SheetOptions { count: a.sheet_frames, ..SheetOptions::default() };
    if crate::stdin::is_stdin(&a.input) {
        bail!(
            "render reads a clip or a run folder by its name, not from standard input (`-`): \
             save the clip to a file and give its name"
        );
    }
    let is_run = a.input.is_dir();
    if a.up.is_some() && is_run {
        bail!(
            "--up applies to a clip; {} is a run folder, whose motion.art records its up axis",
            a.input.display()
        );
    }
    if a.compare && !is_run {
        bail!("--compare needs a run folder (source and result); {} is a clip", a.input.display());
    }
    let out = match (&a.out, &a.sheet) {
        (Some(o), _) => Some(o.clone()),
        (None, None) if is_run => Some(a.input.join("preview.gif")),
        (None, None) => bail!("give -o FILE.gif and/or --sheet FILE.png for a clip"),
        (None, Some(_)) => None,
    };

    // Keep the loaded data alive while the panels borrow it.
    let run;
    let clip;
    let panels: Vec<Sequence> = if is_run {
        run = RunDir::load(&a.input).with_context(|| format!("reading {}", a.input.display()))?;
        // After the loader's own checks (frame counts), which say more when they fail.
        crate::consistency::check_run(&run)?;
        if a.compare {
            vec![run.source(), run.result()]
        } else {
            vec![run.result()]
        }
    } else {
        let opts = reseq_mocap::ReadOptions { up: a.up, ..reseq_mocap::ReadOptions::default() };
        clip = reseq_mocap::read_bvh_file(&a.input, &opts)?;
        let name = a
            .input
            .file_name()
            .map_or_else(|| a.input.display().to_string(), |n| n.to_string_lossy().into_owned());
        vec![Sequence::clip(name, &clip)]
    };

    // Both images are made (and so every setting checked) before either is written: a bad
    // sheet setting must not leave a new preview behind.
    let gif = out.as_ref().map(|_| render::preview_gif(&panels, &preview)).transpose()?;
    let png = a.sheet.as_ref().map(|_| render::contact_sheet_png(&panels, &sheet)).transpose()?;
    if let (Some(out), Some(gif)) = (out, gif) {
        write(&out, &gif)?;
        let info = render::gif_info(&gif)?;
        say!(
            "wrote {} ({}x{}, {} frames)",
            out.display(),
            info.width,
            info.height,
            info.delays.len()
        );
    }
    if let (Some(path), Some(png)) = (&a.sheet, png) {
        write(path, &png)?;
        let (w, h) = render::png_size(&png)?;
        say!("wrote {} ({w}x{h})", path.display());
    }
    Ok(())
}

pub fn plot(a: &PlotArgs) -> Result<()> {
    let run = RunDir::load(&a.run).with_context(|| format!("reading {}", a.run.display()))?;
    crate::consistency::check_run(&run)?;
    let (Some(graph), Some(embedding)) = (&run.graph, &run.embedding) else {
        bail!("{} has no graph.art or no embedding.art to plot", a.run.display());
    };
    let dir = crate::safe_io::output_dir(a.out.as_ref().unwrap_or(&a.run))?;
    std::fs::create_dir_all(&dir)
        .map_err(|e| OutputError(format!("cannot create {}: {e}", dir.display())))?;
    let figures = [
        ("embedding", render::embedding_plot(graph, embedding, &run.path)?),
        ("residual_variance", render::residual_variance_plot(embedding)?),
    ];
    for (name, f) in figures {
        let svg = dir.join(format!("{name}.svg"));
        let png = dir.join(format!("{name}.png"));
        write(&png, &f.png)?;
        match &f.svg {
            Some(text) => {
                write(&svg, text.as_bytes())?;
                say!("wrote {} and {}", svg.display(), png.display());
            }
            None => {
                // An SVG left from an earlier plot into this folder would show another run.
                if std::fs::symlink_metadata(&svg).is_ok_and(|m| m.is_file()) {
                    std::fs::remove_file(&svg).map_err(|e| {
                        OutputError(format!("cannot remove the stale {}: {e}", svg.display()))
                    })?;
                }
                say!(
                    "wrote {} ({} drawn elements: SVG only up to {})",
                    png.display(),
                    f.elements,
                    render::SVG_MAX_ELEMENTS
                );
            }
        }
    }
    Ok(())
}
