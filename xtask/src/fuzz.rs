//! `cargo xtask fuzz`: run each fuzz target for a fixed time.

use anyhow::{bail, Result};
use std::path::Path;

pub fn run(root: &Path, seconds: u64) -> Result<()> {
    let _ = (root, seconds);
    bail!("cargo xtask fuzz is not implemented yet")
}
