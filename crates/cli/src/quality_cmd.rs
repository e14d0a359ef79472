//! `reseq quality`: the motion-quality figures of any BVH file.

use anyhow::{bail, Result};
use clap::Args;
use std::path::PathBuf;

#[derive(Args, Debug)]
pub struct QualityArgs {
    /// The BVH file to score.
    pub clip: PathBuf,
}

pub fn run(a: &QualityArgs) -> Result<()> {
    bail!("reseq quality is not implemented yet ({})", a.clip.display())
}
