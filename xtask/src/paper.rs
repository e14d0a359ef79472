//! `cargo xtask paper`: reproduce the paper's tables and figures on the stand-in clips.

use anyhow::{bail, Result};
use std::path::Path;

pub fn run(root: &Path) -> Result<()> {
    let _ = root;
    bail!("cargo xtask paper is not implemented yet")
}
