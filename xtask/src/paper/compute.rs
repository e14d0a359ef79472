//! The numbers behind Table 2 and the figures: stand-in clips, distance matrices and the
//! minimum k of every reading, computed once per (motion, metric, rate).

use anyhow::{Context, Result};
use rayon::prelude::*;
use reseq_artifacts::{Connectivity, Distances, GlobalDof, Method, Metric, Motion, StVariant};
use reseq_graph::GraphSettings;
use serde::Serialize;
use std::path::Path;

/// One of the paper's three motions and the CMU clip(s) standing in for it.
pub struct StandIn {
    /// Key used in row names and in expected.toml (`hiphop`, `walk`, `run`).
    pub key: &'static str,
    /// The paper's name of the motion.
    pub paper_name: &'static str,
    /// Files under `cmu/bvh`; several are joined with `reseq_mocap::concat`.
    pub files: &'static [&'static str],
    /// Global degrees of freedom as the paper's Table 2 sets them for this motion.
    pub global: GlobalDof,
}

/// Subject 09's runs, one frame set: a single run is only 129-166 frames (two to three
/// strides), against the paper's 405-frame run (see paper/README.md).
pub const RUN_CLIPS: [&str; 9] = [
    "09_01.bvh",
    "09_02.bvh",
    "09_03.bvh",
    "09_04.bvh",
    "09_05.bvh",
    "09_06.bvh",
    "09_07.bvh",
    "09_08.bvh",
    "09_11.bvh",
];

pub const STAND_INS: [StandIn; 3] = [
    StandIn {
        key: "hiphop",
        paper_name: "Hip-Hop",
        files: &["05_20.bvh"],
        global: GlobalDof::Include,
    },
    StandIn { key: "walk", paper_name: "Walk", files: &["16_15.bvh"], global: GlobalDof::Exclude },
    StandIn { key: "run", paper_name: "Run", files: &RUN_CLIPS, global: GlobalDof::Exclude },
];

/// The rows of the paper's Table 2 in its order (its k values are in paper/expected.toml).
pub const PAPER_ROWS: [(&str, Method, Metric); 12] = [
    ("hiphop", Method::Isomap, Metric::L2),
    ("hiphop", Method::StIsomap, Metric::L2),
    ("hiphop", Method::Isomap, Metric::Lee),
    ("hiphop", Method::StIsomap, Metric::Lee),
    ("walk", Method::Isomap, Metric::L2),
    ("walk", Method::StIsomap, Metric::L2),
    ("walk", Method::Isomap, Metric::Lee),
    ("walk", Method::StIsomap, Metric::Lee),
    ("run", Method::Isomap, Metric::L2),
    ("run", Method::StIsomap, Metric::L2),
    ("run", Method::Isomap, Metric::Lee),
    ("run", Method::StIsomap, Metric::Lee),
];

/// The two frame rates of the experiment: `every` = 1 (120 Hz) and 4 (30 Hz).
pub const RATES: [(usize, &str); 2] = [(1, "120hz"), (4, "30hz")];

pub fn metric_name(m: Metric) -> &'static str {
    match m {
        Metric::L2 => "l2",
        Metric::Lee => "lee",
    }
}

pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::Isomap => "isomap",
        Method::StIsomap => "st_isomap",
    }
}

pub fn global_name(g: GlobalDof) -> &'static str {
    match g {
        GlobalDof::Include => "included",
        GlobalDof::Exclude => "excluded",
    }
}

pub fn stand_in(key: &str) -> Option<&'static StandIn> {
    STAND_INS.iter().find(|s| s.key == key)
}

/// Reads a stand-in at `every` (1: 120 Hz, 4: 30 Hz), joining several clips into one frame set.
pub fn load(bvh_dir: &Path, s: &StandIn, every: usize) -> Result<Motion> {
    let opts = reseq_mocap::ReadOptions { every, ..Default::default() };
    let mut motions = Vec::with_capacity(s.files.len());
    for f in s.files {
        let path = bvh_dir.join(f);
        motions.push(
            reseq_mocap::read_bvh_file(&path, &opts)
                .with_context(|| format!("reading {}", path.display()))?,
        );
    }
    if motions.len() == 1 {
        if let Some(m) = motions.pop() {
            return Ok(m);
        }
    }
    Ok(reseq_mocap::concat(motions)?)
}

/// The distance matrix of `motion` with `global` and `metric` (default velocity weight and
/// joint profiles, as the CLI uses them).
pub fn distances(motion: &Motion, global: GlobalDof, metric: Metric) -> Result<Distances> {
    let ts = reseq_tangent::TangentSettings { global };
    let tangent = reseq_tangent::linearise(motion, &ts)?;
    Ok(reseq_metric::distances(motion, &tangent, &reseq_metric::MetricSettings::new(metric))?)
}

/// Graph settings of a reading: Isomap, or ST-Isomap with `variant` (all else default).
pub fn graph_settings(method: Method, variant: StVariant) -> GraphSettings {
    GraphSettings { method, variant, ..Default::default() }
}

/// The minimum k of every reading of one distance matrix.
#[derive(Debug, Clone, Copy, Serialize, PartialEq, Eq)]
pub struct MinKs {
    pub isomap_union: usize,
    pub isomap_strong: usize,
    pub jenkins_union: usize,
    pub jenkins_strong: usize,
    pub reweight_union: usize,
    pub reweight_strong: usize,
}

impl MinKs {
    pub fn compute(d: &Distances) -> Result<MinKs> {
        let mk = |method, variant, c| -> Result<usize> {
            Ok(reseq_graph::min_k(d, &graph_settings(method, variant), c)?)
        };
        let (u, s) = (Connectivity::Union, Connectivity::Strong);
        let (iso, jen, rew) = (
            (Method::Isomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Reweight),
        );
        Ok(MinKs {
            isomap_union: mk(iso.0, iso.1, u)?,
            isomap_strong: mk(iso.0, iso.1, s)?,
            jenkins_union: mk(jen.0, jen.1, u)?,
            jenkins_strong: mk(jen.0, jen.1, s)?,
            reweight_union: mk(rew.0, rew.1, u)?,
            reweight_strong: mk(rew.0, rew.1, s)?,
        })
    }

    /// The headline value of a Table 2 row: union connectivity, Isomap or reweight.
    pub fn headline(&self, method: Method) -> usize {
        match method {
            Method::Isomap => self.isomap_union,
            Method::StIsomap => self.reweight_union,
        }
    }
}

/// One (motion, metric, rate) cell of the experiment.
#[derive(Debug, Clone, Serialize)]
pub struct Cell {
    pub motion: &'static str,
    pub metric: &'static str,
    pub rate: &'static str,
    pub every: usize,
    pub frames: usize,
    pub clips: usize,
    pub lead_in_dropped: Vec<usize>,
    pub tvwin: usize,
    pub min_k: MinKs,
}

/// Frames and clip boundaries of one stand-in at one rate.
pub struct Loaded {
    pub key: &'static str,
    pub every: usize,
    pub motion: Motion,
}

pub fn load_all(bvh_dir: &Path) -> Result<Vec<Loaded>> {
    let mut out = Vec::new();
    for s in &STAND_INS {
        for (every, _) in RATES {
            out.push(Loaded { key: s.key, every, motion: load(bvh_dir, s, every)? });
        }
    }
    Ok(out)
}

/// Every cell, in the fixed order stand-in x rate x metric. Cells run in parallel; each is
/// computed by the same code whatever the thread count, so the numbers are deterministic.
pub fn all_cells(loaded: &[Loaded]) -> Result<Vec<(Cell, Distances)>> {
    let jobs: Vec<(&Loaded, Metric)> =
        loaded.iter().flat_map(|l| [Metric::L2, Metric::Lee].map(|m| (l, m))).collect();
    jobs.par_iter()
        .map(|&(l, metric)| {
            let s = stand_in(l.key).context("unknown stand-in")?;
            let d = distances(&l.motion, s.global, metric)?;
            let min_k = MinKs::compute(&d)
                .with_context(|| format!("minimum k of {} {}", l.key, metric_name(metric)))?;
            let rate = RATES.iter().find(|r| r.0 == l.every).map_or("?", |r| r.1);
            let tvwin = reseq_artifacts::tvwin::default_tvwin(d.frame_time);
            let cell = Cell {
                motion: l.key,
                metric: metric_name(metric),
                rate,
                every: l.every,
                frames: l.motion.frames,
                clips: l.motion.clip_starts.len(),
                lead_in_dropped: l.motion.lead_in_dropped.clone(),
                tvwin,
                min_k,
            };
            Ok((cell, d))
        })
        .collect()
}
