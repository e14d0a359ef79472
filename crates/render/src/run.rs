//! A `reseq run` folder, loaded for previews, plots and the report.

use crate::preview::{jumps_of, Sequence};
use crate::RenderError;
use reseq_artifacts::{self as artifacts, Embedding, Graph, Motion, Path as ReseqPath, Payload};
use std::path::{Path, PathBuf};

/// What a run folder holds. motion.art and path.art are required; the rest is optional so a
/// partial folder can still be previewed.
#[derive(Debug, Clone)]
pub struct RunDir {
    pub dir: PathBuf,
    pub motion: Motion,
    /// Post-processed output (output.art), when the run wrote one: shown as the result.
    pub output: Option<Motion>,
    pub path: ReseqPath,
    pub graph: Option<Graph>,
    pub embedding: Option<Embedding>,
    /// The text of report.json.
    pub report_json: Option<String>,
}

fn optional<P: Payload>(dir: &Path, name: &str) -> Result<Option<P>, RenderError> {
    let file = dir.join(name);
    if !file.is_file() {
        return Ok(None);
    }
    Ok(Some(artifacts::read::<P>(&file)?.1))
}

impl RunDir {
    /// True when `dir` looks like a run folder (it holds motion.art).
    pub fn is_run_dir(dir: &Path) -> bool {
        dir.join("motion.art").is_file()
    }

    pub fn load(dir: &Path) -> Result<RunDir, RenderError> {
        if !dir.is_dir() {
            return Err(RenderError::Read {
                path: dir.display().to_string(),
                error: std::io::Error::new(std::io::ErrorKind::NotFound, "not a folder"),
            });
        }
        let motion = artifacts::read::<Motion>(&dir.join("motion.art"))?.1;
        let path = artifacts::read::<ReseqPath>(&dir.join("path.art"))?.1;
        if path.total_frames != motion.frames {
            return Err(RenderError::Inconsistent(format!(
                "path.art indexes {} frames but motion.art has {}",
                path.total_frames, motion.frames
            )));
        }
        let report = dir.join("report.json");
        let report_json =
            if report.is_file() {
                Some(std::fs::read_to_string(&report).map_err(|error| RenderError::Read {
                    path: report.display().to_string(),
                    error,
                })?)
            } else {
                None
            };
        Ok(RunDir {
            dir: dir.to_path_buf(),
            output: optional(dir, "output.art")?,
            graph: optional(dir, "graph.art")?,
            embedding: optional(dir, "embedding.art")?,
            motion,
            path,
            report_json,
        })
    }

    /// The source motion, every frame in order.
    pub fn source(&self) -> Sequence<'_> {
        Sequence::clip("source", &self.motion)
    }

    /// The result: output.art if present, else the motion along the path. Jumps come from
    /// the path (for output.art too, when it has one frame per path step).
    pub fn result(&self) -> Sequence<'_> {
        match &self.output {
            Some(out) => Sequence {
                title: "result (post-processed)".into(),
                motion: out,
                frames: (0..out.frames).collect(),
                jumps: if out.frames == self.path.frames.len() {
                    jumps_of(&self.path.frames)
                } else {
                    vec![false; out.frames]
                },
            },
            None => Sequence::path("result", &self.motion, &self.path.frames),
        }
    }
}
