//! The runs behind the quality table: the clips, the settings of every combination, and the
//! pipeline run in-process through the stage crates.
//!
//! The expensive stages (tangent, distances, graph, geodesics, embedding) run once per
//! (clip, method, metric, global); the cheap ones (sequence, post-processing, BVH text,
//! re-parse, quality) run for every playback x post-processing x start/end pair on top.
//! The CLI's default combination (and paper mode with the same method, metric and global)
//! also runs at [`LONG_FACTOR`] times the clip's length.

use super::aggregate::Figures;
use anyhow::{Context, Result};
use rayon::prelude::*;
use reseq_artifacts::{Embedding, GlobalDof, Graph, Method, Metric, Motion, StVariant};
use reseq_cli::{chain, Loaded, RunSettings};
use reseq_postprocess::PostSettings;
use reseq_sequence::{Playback, SequenceSettings};
use serde::Serialize;
use std::path::Path;

#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kind {
    /// Walks and runs: the paper's "cyclic linear" motion.
    Cyclic,
    /// Dances: the paper's "free-form" motion.
    FreeForm,
}

pub struct ClipSpec {
    pub key: &'static str,
    pub label: &'static str,
    /// Files under `cmu/bvh`; several form a library through `reseq_mocap::concat`.
    pub files: &'static [&'static str],
    pub kind: Kind,
}

pub const CLIPS: [ClipSpec; 5] = [
    ClipSpec { key: "walk", label: "walk 16_15", files: &["16_15.bvh"], kind: Kind::Cyclic },
    ClipSpec { key: "run", label: "run 16_36", files: &["16_36.bvh"], kind: Kind::Cyclic },
    ClipSpec {
        key: "dance-05_20",
        label: "dance 05_20",
        files: &["05_20.bvh"],
        kind: Kind::FreeForm,
    },
    ClipSpec {
        key: "dance-05_14",
        label: "dance 05_14",
        files: &["05_14.bvh"],
        kind: Kind::FreeForm,
    },
    ClipSpec {
        key: "library",
        label: "library 16_15 + 16_36",
        files: &["16_15.bvh", "16_36.bvh"],
        kind: Kind::Cyclic,
    },
];

/// Start and end frames as fractions of the clip's frame count: forward, forward to near the
/// end, and backward (which forward playback can only do through transitions).
pub const PAIRS: [(f64, f64); 3] = [(0.05, 0.8), (0.2, 0.95), (0.5, 0.1)];

/// Requested output length over the start-to-end distance (so that paper mode adds keyframes).
pub const FRAMES_NUM: usize = 3;
pub const FRAMES_DEN: usize = 2;

pub const METHODS: [Method; 2] = [Method::Isomap, Method::StIsomap];
pub const METRICS: [Metric; 2] = [Metric::L2, Metric::Lee];
pub const GLOBALS: [GlobalDof; 2] = [GlobalDof::Include, GlobalDof::Exclude];
pub const PLAYBACKS: [Playback; 3] = [Playback::Paper, Playback::Forward, Playback::MotionGraph];
/// false: no post-processing; true: reintegrate + inertialize.
pub const POSTS: [bool; 2] = [false, true];

/// The post-processing settings run with `playback`: both, except motion-graph playback, which
/// runs only with post-processing (its default). Its planning is most of the harness's time,
/// and without post-processing it would be `--root source --blend none`, an option nobody
/// needs to choose between.
pub fn posts_of(playback: Playback) -> &'static [bool] {
    match playback {
        Playback::MotionGraph => &[true],
        _ => &POSTS,
    }
}

/// `reseq run`'s settings for `playback` and nothing else given, from the CLI's own flag
/// definitions (so the harness runs what the binary runs).
pub fn cli_settings(playback: Playback) -> RunSettings {
    let flags =
        ["clip.bvh", "--start", "0", "--end", "0", "-o", "out", "--playback", playback.name()];
    match chain::settings_from_flags(&flags) {
        Ok((settings, _)) => settings,
        Err(e) => panic!("`reseq run {}` does not parse: {e:#}", flags.join(" ")),
    }
}

/// The method, metric and global DOF of `reseq run` without options.
pub fn default_combination() -> (Method, Metric, GlobalDof) {
    let s = cli_settings(Playback::default());
    (s.graph.method, s.metric.metric, s.tangent.global)
}
/// The default command (motion-graph playback with post-processing) and `--paper` (paper
/// playback, none), as (playback, post).
pub const VERSUS: [(Playback, bool); 2] = [(Playback::MotionGraph, true), (Playback::Paper, false)];
/// The long runs of [`VERSUS`] ask for this many times the clip's frame count (lengthening
/// is what the default is for).
pub const LONG_FACTOR: usize = 5;

pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::Isomap => "isomap",
        Method::StIsomap => "st-isomap",
    }
}

pub fn metric_name(m: Metric) -> &'static str {
    match m {
        Metric::L2 => "l2",
        Metric::Lee => "lee",
    }
}

pub fn global_name(g: GlobalDof) -> &'static str {
    match g {
        GlobalDof::Include => "in",
        GlobalDof::Exclude => "out",
    }
}

pub fn post_name(post: bool) -> &'static str {
    if post {
        "reintegrate+inertialize"
    } else {
        "none"
    }
}

/// `reseq run`'s default post-processing (re-integrated root, inertialized jumps, heading
/// matching and foot locking).
pub fn post_settings() -> PostSettings {
    cli_settings(Playback::default()).post
}

/// The CLI's post-processing for a playback (foot locking is off on paper paths).
pub fn post_settings_for(playback: Playback) -> PostSettings {
    cli_settings(playback).post
}

/// The start, end and requested length of pair `p` on a clip of `n` frames (n >= 2).
pub fn pair_frames(n: usize, p: (f64, f64)) -> (usize, usize, usize) {
    let at = |f: f64| ((f * n as f64).floor() as usize).min(n - 1);
    let (s, e) = (at(p.0), at(p.1));
    (s, e, (FRAMES_NUM * s.abs_diff(e)).div_ceil(FRAMES_DEN).max(1))
}

pub struct LoadedClip {
    pub spec: &'static ClipSpec,
    /// The clip(s) with the header `reseq parse` would give them (the chain's input).
    pub loaded: Loaded<Motion>,
    pub motion: Motion,
    /// The source scored against itself with source frames `0..n` (`source_quality` of
    /// report.json), the verdict's baseline.
    pub source: reseq_quality::Quality,
}

pub fn load(bvh_dir: &Path) -> Result<Vec<LoadedClip>> {
    CLIPS
        .iter()
        .map(|spec| {
            let opts = reseq_mocap::ReadOptions::default();
            let mut motions = Vec::new();
            for f in spec.files {
                let path = bvh_dir.join(f);
                motions.push(
                    reseq_mocap::read_bvh_file(&path, &opts)
                        .with_context(|| format!("reading {}", path.display()))?,
                );
            }
            let motion = if motions.len() == 1 {
                motions.pop().context("no clip")?
            } else {
                reseq_mocap::concat(motions)
                    .with_context(|| format!("joining {} into a library", spec.files.join(" + ")))?
            };
            let source = chain::baseline(&motion)
                .map_err(|e| anyhow::anyhow!("quality of the source {}: {e}", spec.label))?;
            let loaded = Loaded::new(reseq_mocap::header(&opts), motion.clone())?;
            Ok(LoadedClip { spec, loaded, motion, source })
        })
        .collect()
}

/// What the expensive stages chose for one (clip, method, metric, global).
#[derive(Debug, Clone, Serialize)]
pub struct Prep {
    pub clip: &'static str,
    pub method: &'static str,
    pub metric: &'static str,
    pub global: &'static str,
    /// The k used, its minimum, the dimensions (elbow) and the forward tvwin; or the error.
    pub k: Option<usize>,
    pub min_k: Option<usize>,
    pub dims: Option<usize>,
    pub forward_tvwin: Option<usize>,
    pub error: Option<String>,
}

/// One run: a combination on one start/end pair.
#[derive(Debug, Clone, Serialize)]
pub struct Record {
    pub clip: &'static str,
    pub method: &'static str,
    pub metric: &'static str,
    pub global: &'static str,
    pub playback: &'static str,
    pub post: &'static str,
    pub pair: usize,
    pub start: usize,
    pub end: usize,
    pub min_frames: usize,
    /// First 16 hex digits of the blake3 of the path's frame list (to tell equal paths).
    pub path_digest: Option<String>,
    pub figures: Option<Figures>,
    pub error: Option<String>,
}

impl Record {
    pub fn outcome(&self) -> std::result::Result<&Figures, &str> {
        match (&self.figures, &self.error) {
            (Some(f), _) => Ok(f),
            (None, e) => Err(e.as_deref().unwrap_or("no figures")),
        }
    }
}

/// The source clip scored against itself with source frames `0..n`, as `reseq run` reports
/// it (`source_quality`).
#[derive(Debug, Clone, Serialize)]
pub struct Baseline {
    pub clip: &'static str,
    pub frames: usize,
    pub discontinuity_mean: f64,
    pub discontinuity_max: f64,
    pub root_sliding: f64,
    pub foot_skate: Option<f64>,
    pub reference_median: f64,
    pub tvwin: usize,
    pub segment_mean_seconds: Option<f64>,
    pub segment_p10_seconds: Option<f64>,
    pub coverage: f64,
    pub heading_drift_degrees: f64,
    pub backward_root_fraction: f64,
    pub tempo: f64,
    pub root_teleports: usize,
}

pub fn baseline(c: &LoadedClip) -> Baseline {
    let q = &c.source;
    Baseline {
        clip: c.spec.key,
        frames: q.frames,
        discontinuity_mean: q.discontinuity_mean,
        discontinuity_max: q.discontinuity_max,
        root_sliding: q.root_sliding,
        foot_skate: q.foot_skate,
        reference_median: q.reference_median,
        tvwin: q.tvwin,
        segment_mean_seconds: q.segment_mean_seconds,
        segment_p10_seconds: q.segment_p10_seconds,
        coverage: q.coverage,
        heading_drift_degrees: q.heading_drift_degrees,
        backward_root_fraction: q.backward_root_fraction,
        tempo: q.tempo,
        root_teleports: q.root_teleports,
    }
}

/// Every run, in parallel over (clip, metric, global); the result is in the fixed order clip x
/// metric x global x method x playback x post x pair, whatever the thread count. Returns the
/// preparations, the runs of every combination, and the long runs ([`VERSUS`] at
/// [`LONG_FACTOR`] times the clip's length, clip x mode x pair).
pub fn all_runs(clips: &[LoadedClip]) -> (Vec<Prep>, Vec<Record>, Vec<Record>) {
    let jobs: Vec<(&LoadedClip, Metric, GlobalDof)> = clips
        .iter()
        .flat_map(|c| METRICS.iter().flat_map(move |&m| GLOBALS.iter().map(move |&g| (c, m, g))))
        .collect();
    let done: Vec<Vec<Group>> =
        jobs.par_iter().map(|&(c, metric, global)| group(c, metric, global)).collect();
    let mut preps = Vec::new();
    let mut records = Vec::new();
    let mut long = Vec::new();
    for g in done.into_iter().flatten() {
        preps.push(g.prep);
        records.extend(g.records);
        long.extend(g.long);
    }
    (preps, records, long)
}

/// The runs on one (clip, method, metric, global).
struct Group {
    prep: Prep,
    records: Vec<Record>,
    /// Empty unless this is the default (method, metric, global).
    long: Vec<Record>,
}

/// Both methods on one distance matrix.
fn group(c: &LoadedClip, metric: Metric, global: GlobalDof) -> Vec<Group> {
    let distances = (|| -> Result<_> {
        let tangent =
            reseq_tangent::linearise(&c.motion, &reseq_tangent::TangentSettings { global })?;
        Ok(reseq_metric::distances(
            &c.motion,
            &tangent,
            &reseq_metric::MetricSettings::new(metric),
        )?)
    })();
    METHODS
        .iter()
        .map(|&method| {
            let built = distances.as_ref().map_err(|e| anyhow::anyhow!("metric: {e:#}")).and_then(
                |d| -> Result<(Loaded<Graph>, Loaded<Embedding>)> {
                    let gs = reseq_graph::GraphSettings {
                        method,
                        variant: StVariant::Jenkins,
                        ..Default::default()
                    };
                    let graph = reseq_graph::build(d, &gs).context("graph")?;
                    let geo = reseq_geodesic::all_pairs(&graph).context("geodesic")?;
                    let mds = reseq_mds::MdsSettings::default();
                    let emb = reseq_mds::embed(&geo, &mds).context("mds")?;
                    Ok((
                        Loaded::new(reseq_graph::header(&gs), graph)?,
                        Loaded::new(reseq_mds::header(&mds), emb)?,
                    ))
                },
            );
            let mut prep = Prep {
                clip: c.spec.key,
                method: method_name(method),
                metric: metric_name(metric),
                global: global_name(global),
                k: None,
                min_k: None,
                dims: None,
                forward_tvwin: None,
                error: None,
            };
            match &built {
                Ok((g, e)) => {
                    prep.k = Some(g.payload.k);
                    prep.min_k = Some(g.payload.min_k);
                    prep.dims = Some(e.payload.dims);
                    prep.forward_tvwin = Some(reseq_sequence::forward_tvwin(&g.payload));
                }
                Err(e) => prep.error = Some(format!("{e:#}")),
            }
            let built = built.as_ref().map_err(|e| format!("{e:#}"));
            let mut records = Vec::new();
            for playback in PLAYBACKS {
                for &post in posts_of(playback) {
                    for (pair, &p) in PAIRS.iter().enumerate() {
                        let (start, end, min_frames) = pair_frames(c.motion.frames, p);
                        let run = Run { playback, post, pair, start, end, min_frames };
                        records.push(record(c, &prep, &built, &run));
                    }
                }
            }
            let mut long = Vec::new();
            if (method, metric, global) == default_combination() {
                for (playback, post) in VERSUS {
                    for (pair, &p) in PAIRS.iter().enumerate() {
                        let (start, end, _) = pair_frames(c.motion.frames, p);
                        let min_frames = LONG_FACTOR * c.motion.frames;
                        let run = Run { playback, post, pair, start, end, min_frames };
                        long.push(record(c, &prep, &built, &run));
                    }
                }
            }
            Group { prep, records, long }
        })
        .collect()
}

/// What one run asks for.
struct Run {
    playback: Playback,
    post: bool,
    pair: usize,
    start: usize,
    end: usize,
    min_frames: usize,
}

/// One run on a prepared (clip, method, metric, global), its failure included.
fn record(
    c: &LoadedClip,
    prep: &Prep,
    built: &std::result::Result<&(Loaded<Graph>, Loaded<Embedding>), String>,
    run: &Run,
) -> Record {
    let mut r = Record {
        clip: c.spec.key,
        method: prep.method,
        metric: prep.metric,
        global: prep.global,
        playback: run.playback.name(),
        post: post_name(run.post),
        pair: run.pair,
        start: run.start,
        end: run.end,
        min_frames: run.min_frames,
        path_digest: None,
        figures: None,
        error: None,
    };
    let seq = SequenceSettings {
        start: run.start,
        end: run.end,
        min_frames: Some(run.min_frames),
        ..cli_settings(run.playback).sequence
    };
    match built {
        Err(e) => r.error = Some(e.clone()),
        Ok((g, e)) => match one_run(c, g, e, &seq, run.post) {
            Ok((digest, f)) => {
                r.path_digest = Some(digest);
                r.figures = Some(f);
            }
            Err(e) => r.error = Some(format!("{e:#}")),
        },
    }
    r
}

/// Sequence, post-process, write and re-read the BVH, and score it: `reseq run`'s own chain
/// from the embedding on ([`chain::tail`], [`chain::score`]).
fn one_run(
    c: &LoadedClip,
    g: &Loaded<Graph>,
    e: &Loaded<Embedding>,
    seq: &SequenceSettings,
    post: bool,
) -> Result<(String, Figures)> {
    let post = if post { post_settings_for(seq.playback) } else { PostSettings::default() };
    let memory = reseq_cli::args::MemoryOpts::default();
    let tail = chain::tail(&c.loaded, g, e, seq, &post, 0, &memory, &mut Vec::new())?;
    let path = &tail.path.payload;
    let q =
        chain::score(&tail.bvh, &c.motion, path).map_err(|e| anyhow::anyhow!("quality: {e}"))?;
    let bytes: Vec<u8> = path.frames.iter().flat_map(|f| (*f as u64).to_le_bytes()).collect();
    let digest = blake3::hash(&bytes).to_hex()[..16].to_string();
    Ok((digest, figures(&q, &c.source)))
}

/// The table's figures of a run scored as `q`, with the verdict against its source's `source`
/// (as crates/cli/src/stages.rs: the ratio of the frame counts decides whether coverage counts).
fn figures(q: &reseq_quality::Quality, source: &reseq_quality::Quality) -> Figures {
    let checks = reseq_quality::verdict(q, source, q.frames as f64 / source.frames as f64);
    Figures {
        frames: q.frames,
        jumps: q.jumps.unwrap_or(0),
        backward_steps: q.backward_steps.unwrap_or(0),
        discontinuity_mean: q.discontinuity_mean,
        discontinuity_max: q.discontinuity_max,
        root_sliding: q.root_sliding,
        foot_skate: q.foot_skate,
        segment_mean_seconds: q.segment_mean_seconds,
        segment_p10_seconds: q.segment_p10_seconds,
        coverage: q.coverage,
        heading_drift_degrees: q.heading_drift_degrees,
        backward_root_fraction: q.backward_root_fraction,
        tempo: q.tempo,
        root_teleports: q.root_teleports,
        checks_passed: checks.iter().filter(|c| c.pass == Some(true)).count(),
        checks_decided: checks.iter().filter(|c| c.pass.is_some()).count(),
        checks_failed: checks.iter().filter(|c| c.pass == Some(false)).map(|c| c.figure).collect(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn pairs_are_inside_the_clip_and_ask_for_more_frames_than_the_distance() {
        // 467 frames (the walk after its lead-in): 23 -> 373, 93 -> 443, 233 -> 46.
        assert_eq!(pair_frames(467, PAIRS[0]), (23, 373, 525));
        assert_eq!(pair_frames(467, PAIRS[1]), (93, 443, 525));
        assert_eq!(pair_frames(467, PAIRS[2]), (233, 46, 281));
        // A tiny clip stays in range.
        let (s, e, m) = pair_frames(2, (0.5, 0.99));
        assert!(s < 2 && e < 2 && m >= 1);
    }

    #[test]
    fn the_default_and_paper_mode_are_among_the_combinations() {
        // The default-vs-paper section reads their pair-length rows from the main runs.
        for (playback, post) in VERSUS {
            assert!(PLAYBACKS.contains(&playback) && posts_of(playback).contains(&post));
        }
        let (method, metric, global) = default_combination();
        assert!(METHODS.contains(&method));
        assert!(METRICS.contains(&metric));
        assert!(GLOBALS.contains(&global));
        // The harness's post-processing is the CLI's default, foot locking and heading included.
        let p = post_settings();
        assert!(p.heading == reseq_postprocess::Heading::MatchSource && p.foot_lock && !p.is_off());
        // As `reseq run`, foot locking is off on paper paths only.
        for playback in PLAYBACKS {
            let q = post_settings_for(playback);
            assert_eq!(q.foot_lock, playback != Playback::Paper);
            assert_eq!(PostSettings { foot_lock: true, ..q }, p);
        }
    }
}
