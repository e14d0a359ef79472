//! A `reseq run` folder, loaded for previews, plots and the report.

use crate::preview::{jumps_of, Sequence};
use crate::RenderError;
use reseq_artifacts::{
    self as artifacts, Digest, Embedding, Graph, Header, Motion, Path as ReseqPath, Payload,
};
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
    /// Each artifact read (motion, path, and those of output, graph and embedding that exist):
    /// its file, header and digest, for checking that they come from one run.
    pub read: Vec<(PathBuf, Header, Digest)>,
}

/// The payload of artifact `name` in `dir` (None when there is no such file); its header and
/// digest are added to `read`.
fn optional<P: Payload>(
    dir: &Path,
    name: &str,
    read: &mut Vec<(PathBuf, Header, Digest)>,
) -> Result<Option<P>, RenderError> {
    let file = dir.join(name);
    if !file.is_file() {
        return Ok(None);
    }
    let (header, payload, digest) = artifacts::read::<P>(&file)?;
    read.push((file, header, digest));
    Ok(Some(payload))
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
        let mut read = Vec::new();
        let file = dir.join("motion.art");
        let (header, motion, digest) = artifacts::read::<Motion>(&file)?;
        read.push((file, header, digest));
        let file = dir.join("path.art");
        let (header, path, digest) = artifacts::read::<ReseqPath>(&file)?;
        read.push((file, header, digest));
        if path.total_frames != motion.frames {
            return Err(RenderError::Inconsistent(format!(
                "path.art indexes {} frames but motion.art has {}",
                path.total_frames, motion.frames
            )));
        }
        let report = dir.join("report.json");
        let report_json = if report.is_file() {
            // Through the bounded reader, like every input, at the artifact limit.
            let bytes = artifacts::input::read_limited(&report, artifacts::MAX_ARTIFACT_BYTES)
                .map_err(|e| RenderError::Read {
                    path: report.display().to_string(),
                    error: std::io::Error::other(e.to_string()),
                })?;
            Some(String::from_utf8(bytes).map_err(|_| RenderError::Read {
                path: report.display().to_string(),
                error: std::io::Error::new(std::io::ErrorKind::InvalidData, "not UTF-8"),
            })?)
        } else {
            None
        };
        Ok(RunDir {
            dir: dir.to_path_buf(),
            output: optional(dir, "output.art", &mut read)?,
            graph: optional(dir, "graph.art", &mut read)?,
            embedding: optional(dir, "embedding.art", &mut read)?,
            motion,
            path,
            report_json,
            read,
        })
    }

    /// The folder's payloads, borrowed (what [`crate::report_html_of`] reads).
    pub fn parts(&self) -> RunParts<'_> {
        RunParts {
            motion: &self.motion,
            output: self.output.as_ref(),
            path: &self.path,
            graph: self.graph.as_ref(),
            embedding: self.embedding.as_ref(),
            report_json: self.report_json.as_deref(),
        }
    }

    /// The source motion, every frame in order.
    pub fn source(&self) -> Sequence<'_> {
        self.parts().source()
    }

    /// The result: output.art if present, else the motion along the path (see
    /// [`RunParts::result`]).
    pub fn result(&self) -> Sequence<'_> {
        self.parts().result()
    }
}

/// What a run folder holds, borrowed: from a [`RunDir`], or from a caller that has the
/// payloads in memory (`reseq run`, which would otherwise read back, hash and check every
/// artifact it has just written only to draw the report).
#[derive(Debug, Clone, Copy)]
pub struct RunParts<'a> {
    pub motion: &'a Motion,
    pub output: Option<&'a Motion>,
    pub path: &'a ReseqPath,
    pub graph: Option<&'a Graph>,
    pub embedding: Option<&'a Embedding>,
    /// The text of report.json.
    pub report_json: Option<&'a str>,
}

impl<'a> RunParts<'a> {
    /// The source motion, every frame in order.
    pub fn source(&self) -> Sequence<'a> {
        Sequence::clip("source", self.motion)
    }

    /// The result: output.art if present, else the motion along the path.
    ///
    /// output.art's frames are its own (0..n), not source frames: when it has one frame per
    /// path step, its labels and jumps come from the path; otherwise nothing says which
    /// source frame a picture shows (no "src" label, no jumps) rather than something wrong.
    pub fn result(&self) -> Sequence<'a> {
        match self.output {
            Some(out) => {
                let aligned = out.frames == self.path.frames.len();
                Sequence {
                    title: "result (post-processed)".into(),
                    motion: out,
                    frames: (0..out.frames).collect(),
                    source_frames: aligned.then(|| self.path.frames.clone()),
                    jumps: if aligned {
                        jumps_of(&self.path.frames)
                    } else {
                        vec![false; out.frames]
                    },
                }
            }
            None => Sequence::path("result", self.motion, &self.path.frames),
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::testutil::write_run;

    /// Source frames 0..40; the path jumps 2 -> 30 and 32 -> 5.
    const PATH: [usize; 8] = [0, 1, 2, 30, 31, 32, 5, 6];

    #[test]
    fn post_processed_result_labels_show_path_frames() {
        let tmp = tempfile::tempdir().unwrap();
        write_run(tmp.path(), 40, &PATH, Some(PATH.len()), None);
        let run = RunDir::load(tmp.path()).unwrap();
        let r = run.result();
        // The poses drawn are output.art's own frames; the labels name the source frames.
        assert_eq!(r.frames, (0..PATH.len()).collect::<Vec<_>>());
        assert_eq!(r.source_frames.as_deref(), Some(&PATH[..]));
        assert_eq!(r.counter(0, true), "frame 0/8 \u{b7} src 0");
        assert_eq!(r.counter(3, true), "frame 3/8 \u{b7} src 30");
        assert_eq!(r.counter(7, false), "frame 7 \u{b7} src 6");
        assert_eq!(r.jumps, vec![false, false, false, true, false, false, true, false]);
        // The whole result renders (labels and frames are consistent).
        let opts = crate::SheetOptions { cell_width: 64, cell_height: 64, count: 2, columns: 2 };
        crate::contact_sheet_png(&[run.source(), r], &opts).unwrap();
    }

    #[test]
    fn post_processed_jump_labels_name_the_paths_source_frames() {
        let tmp = tempfile::tempdir().unwrap();
        write_run(tmp.path(), 40, &PATH, Some(PATH.len()), None);
        let run = RunDir::load(tmp.path()).unwrap();
        let r = run.result();
        assert_eq!(r.jump_label(3), "jump 2 \u{2192} 30");
        assert_eq!(r.jump_label(6), "jump 32 \u{2192} 5");
        // The same labels as the un-post-processed result of the same path.
        let plain = Sequence::path("result", &run.motion, &run.path.frames);
        for i in 0..PATH.len() {
            assert_eq!(r.jump_label(i), plain.jump_label(i), "step {i}");
            assert_eq!(r.counter(i, true), plain.counter(i, true), "step {i}");
        }
    }

    #[test]
    fn post_processed_result_of_another_length_names_no_source_frame() {
        let tmp = tempfile::tempdir().unwrap();
        write_run(tmp.path(), 40, &PATH, Some(12), None);
        let run = RunDir::load(tmp.path()).unwrap();
        let r = run.result();
        assert_eq!(r.frames.len(), 12);
        assert_eq!(r.source_frames, None);
        assert_eq!(r.counter(3, true), "frame 3/12");
        assert_eq!(r.counter(11, false), "frame 11");
        assert!(r.jumps.iter().all(|&j| !j));
        assert_eq!(r.jump_label(3), "jump");
        let opts = crate::PreviewOptions {
            panel_width: 64,
            panel_height: 64,
            ..crate::PreviewOptions::default()
        };
        crate::preview_gif(&[r], &opts).unwrap();
    }

    #[test]
    fn result_without_output_is_the_motion_along_the_path() {
        let tmp = tempfile::tempdir().unwrap();
        write_run(tmp.path(), 40, &PATH, None, None);
        let run = RunDir::load(tmp.path()).unwrap();
        let r = run.result();
        assert_eq!(r.frames, PATH);
        assert_eq!(r.source_frames.as_deref(), Some(&PATH[..]));
        assert_eq!(r.counter(3, true), "frame 3/8 \u{b7} src 30");
        assert_eq!(r.jump_label(3), "jump 2 \u{2192} 30");
        let s = run.source();
        assert_eq!(s.counter(39, true), "frame 39/40 \u{b7} src 39");
    }
}
