//! `report.json`: what a run did, in one file a person or a script can read.

use crate::stages::RunSettings;
use reseq_artifacts::{Embedding, Graph, Motion, Path};
use serde::Serialize;

/// Every file `reseq run` writes into its output folder (with neighbour lists,
/// [`NEIGHBOURS_FILE`] instead of distances.art).
pub const OUTPUT_FILES: [&str; 10] = [
    "motion.art",
    "tangent.art",
    "distances.art",
    "graph.art",
    "geodesics.art",
    "embedding.art",
    "path.art",
    "resequenced.bvh",
    "report.json",
    "report.html",
];

/// The version of report.json's layout: raised whenever a key is removed or renamed or its
/// meaning changes (keys only added keep it). README's "report.json" section documents it.
pub const SCHEMA_VERSION: u32 = 2;

/// What `reseq run` writes instead of distances.art when it keeps neighbour lists.
pub const NEIGHBOURS_FILE: &str = "neighbours.art";

/// The post-processed motion that `reseq run` writes as well when a post-process is on.
pub const POSTPROCESS_FILE: &str = "output.art";

#[derive(Serialize)]
pub struct StageTime {
    pub stage: &'static str,
    pub seconds: f64,
}

/// report.json's `settings`: every setting of the run, with the keys and values its artifact
/// headers record (the stage crates' settings types, serialized), and whether a post-process
/// was on.
#[derive(Serialize)]
pub struct Settings {
    #[serde(flatten)]
    pub run: RunSettings,
    /// True when a post-process was on: output.art was written and resequenced.bvh is made
    /// from it.
    pub post_processed: bool,
}

#[derive(Serialize)]
pub struct Report {
    /// [`SCHEMA_VERSION`]: a script checks it before reading the rest.
    pub schema_version: u32,
    /// The reseq version that wrote the file.
    pub tool_version: &'static str,
    pub settings: Settings,
    /// Frames in the motion after the lead-in was dropped (the numbering of every frame here).
    pub frames: usize,
    /// Frames dropped at the start of each clip as lead-in.
    pub lead_in_dropped: Vec<usize>,
    pub frame_time: f64,
    /// The clip's vertical axis, `y` or `z`, and whether `--up` gave it (else detected).
    pub up: String,
    pub up_given: bool,
    /// Said when the clip is Z up or `--up` was given (null otherwise).
    pub up_note: Option<String>,
    /// The k the graph was built with, and the smallest k that connects it (0: none up to
    /// the neighbours kept, when the metric stage kept lists).
    pub k: usize,
    pub min_k: usize,
    /// Connected components of the graph over all frames (1 unless --keep-largest was used).
    pub components: usize,
    /// Frames kept when only the largest component was kept (all frames otherwise).
    pub kept_frames: usize,
    pub tvwin: usize,
    pub eigenvalues: Vec<f64>,
    /// Residual variance R(d) for d = 1, 2, ...
    pub residual_variance: Vec<f64>,
    pub elbow: usize,
    pub dims: usize,
    /// Motion frame numbers of the output, in playback order.
    pub path: Vec<usize>,
    pub path_length: usize,
    pub path_cost: f64,
    pub waypoints: Vec<usize>,
    /// What the planner changed in the request (a start or end moved into the playable
    /// component of the motion graph).
    pub path_notes: Vec<String>,
    /// Output steps that are not the next source frame.
    pub jumps: usize,
    /// Forward playback: the temporal window (frames) that made neighbours trivial (the
    /// graph's tvwin, or for Isomap the ST-Isomap default floor(0.15 s / frame time)).
    pub forward_tvwin: Option<usize>,
    /// Motion-quality figures (METHOD section 9) of the written BVH, scored against the source.
    pub quality: Option<reseq_quality::Quality>,
    /// The same figures of the source clip itself: the baseline the output compares with.
    pub source_quality: Option<reseq_quality::Quality>,
    /// Why the figures are missing, when they are.
    pub quality_note: Option<String>,
    /// The output's figures checked against the source's (`reseq_quality::verdict`): figure,
    /// value, source value, limit and pass (null: a value is missing or the rule does not
    /// apply). Null when the figures are.
    pub verdict: Option<Vec<reseq_quality::Check>>,
    pub stage_seconds: Vec<StageTime>,
}

impl Report {
    pub fn new(
        settings: RunSettings,
        motion: &Motion,
        graph: &Graph,
        embedding: &Embedding,
        path: &Path,
        forward_tvwin: Option<usize>,
        stage_seconds: Vec<StageTime>,
    ) -> Report {
        let post_processed = !settings.post.is_off();
        Report {
            schema_version: SCHEMA_VERSION,
            tool_version: env!("CARGO_PKG_VERSION"),
            settings: Settings { run: settings, post_processed },
            frames: motion.frames,
            lead_in_dropped: motion.lead_in_dropped.clone(),
            frame_time: motion.frame_time,
            up: motion.up.name().to_owned(),
            up_given: motion.up_given,
            up_note: motion.up_note(),
            k: graph.k,
            min_k: graph.min_k,
            components: graph.components,
            kept_frames: graph.nodes(),
            tvwin: graph.tvwin,
            eigenvalues: embedding.eigenvalues.clone(),
            residual_variance: embedding.residual_variance.clone(),
            elbow: embedding.elbow,
            dims: embedding.dims,
            path: path.frames.clone(),
            path_length: path.frames.len(),
            path_cost: path.cost,
            waypoints: path.waypoints.clone(),
            path_notes: path.notes.clone(),
            jumps: path.jumps,
            forward_tvwin,
            quality: None,
            source_quality: None,
            quality_note: None,
            verdict: None,
            stage_seconds,
        }
    }
}
