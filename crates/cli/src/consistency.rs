//! Artifacts of one run: every artifact a command reads together is checked against the
//! digests its neighbours' headers record (each header names the artifacts it was made
//! from). A file swapped in from another run is refused (exit 2) with both names, instead
//! of being drawn or resequenced as if it belonged.

use anyhow::{bail, Result};
use reseq_artifacts::{ArtifactKind, Digest, Header};
use std::path::{Path, PathBuf};

/// One artifact a command reads: its file, header and digest.
pub struct Seen {
    pub path: PathBuf,
    pub header: Header,
    pub digest: Digest,
}

impl Seen {
    pub fn new(path: &Path, header: &Header, digest: Digest) -> Seen {
        Seen { path: path.to_path_buf(), header: header.clone(), digest }
    }

    /// Whether other artifacts may be made from this one: a motion made by the postprocess
    /// stage (output.art) is an output, never the motion another artifact was made from (a
    /// parsed motion records no inputs).
    fn is_a_source(&self) -> bool {
        self.header.kind != ArtifactKind::Motion || self.header.inputs.is_empty()
    }
}

/// Refuses a set of artifacts in which one names, as its input of some kind, a digest other
/// than the one the artifact of that kind in the set has.
pub fn check(seen: &[Seen]) -> Result<()> {
    for a in seen {
        for b in seen {
            if std::ptr::eq(a, b) || !b.is_a_source() {
                continue;
            }
            let named: Vec<&str> = a
                .header
                .inputs
                .iter()
                .filter(|i| i.kind == b.header.kind)
                .map(|i| i.digest.as_str())
                .collect();
            let digest = b.digest.to_string();
            if !named.is_empty() && !named.contains(&digest.as_str()) {
                let short = |d: &str| d.chars().take(16).collect::<String>();
                bail!(
                    "{} and {} come from different runs: {} was made from the {} {}..., but {} \
                     is {}...; give the files of one run (or run again)",
                    a.path.display(),
                    b.path.display(),
                    a.path.display(),
                    b.header.kind,
                    short(named[0]),
                    b.path.display(),
                    short(&digest)
                );
            }
        }
    }
    Ok(())
}

/// The artifacts a loaded run folder was read from (render and plot), checked against each
/// other.
pub fn check_run(run: &reseq_render::RunDir) -> Result<()> {
    let seen: Vec<Seen> = run.read.iter().map(|(path, h, d)| Seen::new(path, h, *d)).collect();
    check(&seen)
}
