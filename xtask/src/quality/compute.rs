//! The runs behind the quality table: the clips, the settings of every combination, and the
//! pipeline run in-process through the stage crates.
//!
//! The expensive stages (tangent, distances, graph, geodesics, embedding) run once per
//! (clip, method, metric, global); the cheap ones (sequence, post-processing, BVH text,
//! re-parse, quality) run for every playback x post-processing x start/end pair on top.

use super::aggregate::Figures;
use anyhow::{Context, Result};
use rayon::prelude::*;
use reseq_artifacts::{Embedding, GlobalDof, Graph, Method, Metric, Motion, StVariant};
use reseq_postprocess::{Blend, PostSettings, RootMode};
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
pub const PLAYBACKS: [Playback; 2] = [Playback::Paper, Playback::Forward];
/// false: no post-processing; true: reintegrate + inertialize.
pub const POSTS: [bool; 2] = [false, true];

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

pub fn post_settings() -> PostSettings {
    PostSettings { root: RootMode::Reintegrate, blend: Blend::Inertialize, ..Default::default() }
}

/// The start, end and requested length of pair `p` on a clip of `n` frames (n >= 2).
pub fn pair_frames(n: usize, p: (f64, f64)) -> (usize, usize, usize) {
    let at = |f: f64| ((f * n as f64).floor() as usize).min(n - 1);
    let (s, e) = (at(p.0), at(p.1));
    (s, e, (FRAMES_NUM * s.abs_diff(e)).div_ceil(FRAMES_DEN).max(1))
}

pub struct LoadedClip {
    pub spec: &'static ClipSpec,
    pub motion: Motion,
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
            Ok(LoadedClip { spec, motion })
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

/// The source clip scored against itself, as `reseq run` reports it (`source_quality`).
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
}

pub fn baseline(c: &LoadedClip) -> Result<Baseline> {
    let q = reseq_quality::quality(&c.motion, None, &c.motion, &Default::default())
        .with_context(|| format!("quality of the source {}", c.spec.label))?;
    Ok(Baseline {
        clip: c.spec.key,
        frames: q.frames,
        discontinuity_mean: q.discontinuity_mean,
        discontinuity_max: q.discontinuity_max,
        root_sliding: q.root_sliding,
        foot_skate: q.foot_skate,
        reference_median: q.reference_median,
        tvwin: q.tvwin,
    })
}

/// Every run of every combination, in parallel over (clip, metric, global); the result is in
/// the fixed order clip x metric x global x method x playback x post x pair, whatever the
/// thread count.
pub fn all_runs(clips: &[LoadedClip]) -> (Vec<Prep>, Vec<Record>) {
    let jobs: Vec<(&LoadedClip, Metric, GlobalDof)> = clips
        .iter()
        .flat_map(|c| METRICS.iter().flat_map(move |&m| GLOBALS.iter().map(move |&g| (c, m, g))))
        .collect();
    let done: Vec<Vec<(Prep, Vec<Record>)>> =
        jobs.par_iter().map(|&(c, metric, global)| group(c, metric, global)).collect();
    let mut preps = Vec::new();
    let mut records = Vec::new();
    for (p, r) in done.into_iter().flatten() {
        preps.push(p);
        records.extend(r);
    }
    (preps, records)
}

/// Both methods on one distance matrix.
fn group(c: &LoadedClip, metric: Metric, global: GlobalDof) -> Vec<(Prep, Vec<Record>)> {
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
                |d| -> Result<(Graph, Embedding)> {
                    let gs = reseq_graph::GraphSettings {
                        method,
                        variant: StVariant::Jenkins,
                        ..Default::default()
                    };
                    let graph = reseq_graph::build(d, &gs).context("graph")?;
                    let geo = reseq_geodesic::all_pairs(&graph).context("geodesic")?;
                    let emb = reseq_mds::embed(&geo, &reseq_mds::MdsSettings::default())
                        .context("mds")?;
                    Ok((graph, emb))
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
                    prep.k = Some(g.k);
                    prep.min_k = Some(g.min_k);
                    prep.dims = Some(e.dims);
                    prep.forward_tvwin = Some(reseq_sequence::forward_tvwin(g));
                }
                Err(e) => prep.error = Some(format!("{e:#}")),
            }
            let mut records = Vec::new();
            for playback in PLAYBACKS {
                for post in POSTS {
                    for (pair, &p) in PAIRS.iter().enumerate() {
                        let (start, end, min_frames) = pair_frames(c.motion.frames, p);
                        let mut r = Record {
                            clip: c.spec.key,
                            method: prep.method,
                            metric: prep.metric,
                            global: prep.global,
                            playback: playback.name(),
                            post: post_name(post),
                            pair,
                            start,
                            end,
                            min_frames,
                            path_digest: None,
                            figures: None,
                            error: None,
                        };
                        let seq = SequenceSettings {
                            start,
                            end,
                            min_frames: Some(min_frames),
                            via: vec![],
                            playback,
                            jump_cost: 0.0,
                        };
                        match &built {
                            Err(e) => r.error = Some(format!("{e:#}")),
                            Ok((g, e)) => match one_run(&c.motion, g, e, &seq, post) {
                                Ok((digest, f)) => {
                                    r.path_digest = Some(digest);
                                    r.figures = Some(f);
                                }
                                Err(e) => r.error = Some(format!("{e:#}")),
                            },
                        }
                        records.push(r);
                    }
                }
            }
            (prep, records)
        })
        .collect()
}

/// Sequence, post-process, write and re-read the BVH, and score it as `reseq run` does
/// (crates/cli/src/stages.rs `score_output`).
fn one_run(
    motion: &Motion,
    g: &Graph,
    e: &Embedding,
    seq: &SequenceSettings,
    post: bool,
) -> Result<(String, Figures)> {
    let path = reseq_sequence::resequence(g, e, seq).context("sequence")?;
    let bvh = if post {
        let out = reseq_postprocess::postprocess(motion, &path, &post_settings())
            .context("postprocess")?;
        let all: Vec<usize> = (0..out.frames).collect();
        reseq_mocap::write_bvh(&out, &all).context("write-bvh")?
    } else {
        reseq_mocap::write_bvh(motion, &path.frames).context("write-bvh")?
    };
    let keep =
        reseq_mocap::ReadOptions { lead_in: reseq_mocap::LeadIn::Keep, ..Default::default() };
    let written =
        reseq_mocap::parse_bvh(bvh.as_bytes(), "resequenced.bvh", &keep).context("re-read")?;
    let q = reseq_quality::quality(&written, Some(&path.frames), motion, &Default::default())
        .context("quality")?;
    let bytes: Vec<u8> = path.frames.iter().flat_map(|f| (*f as u64).to_le_bytes()).collect();
    let digest = blake3::hash(&bytes).to_hex()[..16].to_string();
    Ok((
        digest,
        Figures {
            frames: q.frames,
            jumps: q.jumps.unwrap_or(0),
            backward_steps: q.backward_steps.unwrap_or(0),
            discontinuity_mean: q.discontinuity_mean,
            discontinuity_max: q.discontinuity_max,
            root_sliding: q.root_sliding,
            foot_skate: q.foot_skate,
        },
    ))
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
}
