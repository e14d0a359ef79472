//! `reseq render` and `reseq plot`: previews and figures of a clip or a run.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct RenderArgs {
    /// A BVH clip or a run folder.
    pub input: PathBuf,
}

#[derive(Args, Debug)]
pub struct PlotArgs {
    /// A run folder written by `reseq run`.
    pub run: PathBuf,
}

pub fn render(a: &RenderArgs) -> Result<()> {
    bail!("reseq render is not implemented yet ({})", a.input.display())
}

pub fn plot(a: &PlotArgs) -> Result<()> {
    bail!("reseq plot is not implemented yet ({})", a.run.display())
}
