//! `cargo xtask quality`: the motion-quality table over every combination of settings.

use anyhow::{bail, Result};
use std::path::Path;

pub fn run(root: &Path) -> Result<()> {
    let _ = root;
    bail!("cargo xtask quality is not implemented yet")
}
