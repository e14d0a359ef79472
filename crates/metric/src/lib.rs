//! Pose distance matrices (METHOD section 3): L2 on the tangent-space frame vectors, and the
//! Lee et al. metric with the paper's Table 1 joint weights.
//!
//! Every entry of the matrix is computed by the same sequential code whatever the number of
//! threads (rows are independent, the upper triangle is computed and mirrored), so the output
//! is bit-identical between runs and thread counts.

// Naming profiles and Table 1 weights, shared by the metric stage and the quality figures.
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use rayon::prelude::*;
use reseq_artifacts::profiles;
use reseq_artifacts::{
    quat, ArtifactKind, Distances, GlobalDof, Header, InvalidSetting, Metric, Motion, Neighbours,
    Payload, Skeleton, Tangent,
};
use std::fmt;

/// The Lee metric's velocity weight `nu_w` when none is given.
pub const DEFAULT_VELOCITY_WEIGHT: f64 = 1.0;

/// How the distance matrix is computed (the header records every field, [`header`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct MetricSettings {
    pub metric: Metric,
    /// `nu_w`, the weight of the velocity term of the Lee metric (default 1; unused by L2).
    pub velocity_weight: f64,
    /// Which joints are hips, knees, shoulders and elbows; `None` uses the built-in naming
    /// profiles (unused by L2).
    pub joint_map: Option<JointMap>,
}

/// L2 on the linearised frame vectors, with the Lee metric's defaults for when it is chosen.
impl Default for MetricSettings {
    fn default() -> Self {
        MetricSettings::new(Metric::L2)
    }
}

impl MetricSettings {
    /// `metric` with the defaults: `nu_w = 1`, joints found through the naming profiles.
    pub fn new(metric: Metric) -> MetricSettings {
        MetricSettings { metric, velocity_weight: DEFAULT_VELOCITY_WEIGHT, joint_map: None }
    }

    /// Checks the settings themselves (the stage's entry points call it first).
    pub fn check(&self) -> Result<(), InvalidSetting> {
        reseq_artifacts::settings::non_negative("velocity_weight", self.velocity_weight)
    }
}

/// A user's naming of the eight weighted joints, left then right.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct JointMap {
    pub hips: [String; 2],
    pub knees: [String; 2],
    pub shoulders: [String; 2],
    pub elbows: [String; 2],
}

impl JointMap {
    /// `(role, name, weight)` for each of the eight joints, in table order.
    fn entries(&self) -> [(&'static str, &str, f64); 8] {
        let [h, k, s, e] = [&self.hips, &self.knees, &self.shoulders, &self.elbows];
        let w = profiles::TABLE1_WEIGHTS;
        [
            ("hip", h[0].as_str(), w[0]),
            ("hip", h[1].as_str(), w[1]),
            ("knee", k[0].as_str(), w[2]),
            ("knee", k[1].as_str(), w[3]),
            ("shoulder", s[0].as_str(), w[4]),
            ("shoulder", s[1].as_str(), w[5]),
            ("elbow", e[0].as_str(), w[6]),
            ("elbow", e[1].as_str(), w[7]),
        ]
    }
}

impl serde::Serialize for JointMap {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

/// Text that is not a joint map `hips=L,R knees=L,R shoulders=L,R elbows=L,R`.
#[derive(Debug, thiserror::Error)]
#[error(
    "a joint map is `hips=L,R knees=L,R shoulders=L,R elbows=L,R` (joint names, left then \
     right); {0}"
)]
pub struct ParseJointMapError(String);

/// `hips=L,R knees=L,R shoulders=L,R elbows=L,R`, the form a `JointMap` displays as (and the
/// header records).
impl std::str::FromStr for JointMap {
    type Err = ParseJointMapError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        let bad = |why: String| ParseJointMapError(why);
        let mut found: [Option<[String; 2]>; 4] = Default::default();
        let roles = ["hips", "knees", "shoulders", "elbows"];
        for part in text.split_whitespace() {
            let (role, names) =
                part.split_once('=').ok_or_else(|| bad(format!("`{part}` has no `=`")))?;
            let at = roles
                .iter()
                .position(|r| *r == role)
                .ok_or_else(|| bad(format!("unknown role `{role}`")))?;
            let (l, r) = names
                .split_once(',')
                .filter(|(l, r)| !l.is_empty() && !r.is_empty() && !r.contains(','))
                .ok_or_else(|| bad(format!("`{part}` must name two joints, `L,R`")))?;
            if found[at].replace([l.to_owned(), r.to_owned()]).is_some() {
                return Err(bad(format!("`{role}` is given twice")));
            }
        }
        let [hips, knees, shoulders, elbows] = found;
        let missing = |i: usize| bad(format!("`{}` is missing", roles[i]));
        Ok(JointMap {
            hips: hips.ok_or_else(|| missing(0))?,
            knees: knees.ok_or_else(|| missing(1))?,
            shoulders: shoulders.ok_or_else(|| missing(2))?,
            elbows: elbows.ok_or_else(|| missing(3))?,
        })
    }
}

impl fmt::Display for JointMap {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        let [h, k, s, e] = [&self.hips, &self.knees, &self.shoulders, &self.elbows];
        write!(
            f,
            "hips={},{} knees={},{} shoulders={},{} elbows={},{}",
            h[0], h[1], k[0], k[1], s[0], s[1], e[0], e[1]
        )
    }
}

/// The Lee metric's weight of each joint, and where the naming came from.
#[derive(Debug, Clone, PartialEq)]
pub struct JointWeights {
    /// The naming profile that matched, or `"user map"`.
    pub profile: String,
    /// One weight per skeleton joint, in skeleton order.
    pub weights: Vec<f64>,
}

/// Why a distance matrix could not be computed.
#[derive(Debug, thiserror::Error)]
pub enum MetricError {
    #[error("invalid setting: {0}")]
    Setting(#[from] InvalidSetting),
    #[error("the motion has no frames; there is nothing to compare")]
    NoFrames,
    #[error("inconsistent motion: {0}")]
    InvalidMotion(String),
    #[error("inconsistent tangent: {0}")]
    InvalidTangent(String),
    #[error(
        "the tangent has {tangent} frames but the motion has {motion}: they do not belong together"
    )]
    FrameMismatch { tangent: usize, motion: usize },
    #[error(
        "the tangent's frame vectors have {dim} values, but the motion's {joints} joints with \
         global dof {global} give {expected}: they do not belong together"
    )]
    DimMismatch { dim: usize, expected: usize, joints: usize, global: GlobalDof },
    #[error("tangent frame {frame} holds a value that is not finite")]
    NonFiniteTangent { frame: usize },
    #[error(
        "the skeleton matches none of the joint naming profiles ({profiles}) and no joint map \
         was given; give a map naming its hips, knees, shoulders and elbows. Its joints are: \
         {joints}"
    )]
    NoProfile { profiles: String, joints: String },
    #[error(
        "the joint map names {role} joint `{name}`, which the skeleton does not have; its \
         joints are: {joints}"
    )]
    MapJointMissing { role: &'static str, name: String, joints: String },
    #[error("the joint map names joint `{name}` twice")]
    MapDuplicate { name: String },
    #[error("the number of nearest neighbours per frame must be at least 1")]
    ZeroNeighbours,
    #[error("{0} frames is more than a neighbour list can number (4294967295)")]
    TooManyFrames(usize),
    #[error("distance between frames {i} and {j} is not finite (the input values are too large)")]
    NonFiniteDistance { i: usize, j: usize },
}

/// The artifact header for Distances made with `settings` (the CLI adds input digests).
pub fn header(settings: &MetricSettings) -> Header {
    Header::new(ArtifactKind::Distances, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
}

fn joint_names(skeleton: &Skeleton) -> String {
    skeleton.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
}

/// The Lee weight of every joint of `skeleton`: from `map` if given, else from the first
/// naming profile whose eight names all exist. The root's weight is 0 unless `map` names it.
pub fn joint_weights(
    skeleton: &Skeleton,
    map: Option<&JointMap>,
) -> Result<JointWeights, MetricError> {
    let mut weights = vec![0.0; skeleton.joints.len()];
    if let Some(map) = map {
        let mut seen: Vec<usize> = Vec::with_capacity(8);
        for (role, name, w) in map.entries() {
            let k = skeleton.joint_index(name).ok_or_else(|| MetricError::MapJointMissing {
                role,
                name: name.to_owned(),
                joints: joint_names(skeleton),
            })?;
            if seen.contains(&k) {
                return Err(MetricError::MapDuplicate { name: name.to_owned() });
            }
            seen.push(k);
            weights[k] = w;
        }
        return Ok(JointWeights { profile: "user map".to_owned(), weights });
    }
    if let Some((profile, found)) = profiles::find(skeleton) {
        for (k, w) in found.into_iter().zip(profiles::TABLE1_WEIGHTS) {
            // A profile never weights the root: its rotation is the global orientation.
            if k != 0 {
                weights[k] = w;
            }
        }
        return Ok(JointWeights { profile: profile.name.to_owned(), weights });
    }
    Err(MetricError::NoProfile { profiles: profiles::names(), joints: joint_names(skeleton) })
}

/// The pairwise distance matrix of the motion's frames, `frames x frames`, row major,
/// symmetric with an exactly zero diagonal.
///
/// Whether global degrees of freedom are included is taken from `tangent.global` (the single
/// source of truth for the whole pipeline) and recorded into the result.
pub fn distances(
    motion: &Motion,
    tangent: &Tangent,
    settings: &MetricSettings,
) -> Result<Distances, MetricError> {
    check_inputs(motion, tangent, settings)?;
    let n = motion.frames;
    let mut values = match settings.metric {
        Metric::L2 => l2(&tangent.values, n, tangent.dim),
        Metric::Lee => {
            let w = joint_weights(&motion.skeleton, settings.joint_map.as_ref())?;
            let lee = Lee::new(motion, tangent.global == GlobalDof::Include, &w.weights);
            let nu_w = settings.velocity_weight;
            let mut out = vec![0.0; n * n];
            out.par_chunks_mut(n).enumerate().for_each(|(i, out_row)| {
                for (j, v) in out_row.iter_mut().enumerate().skip(i + 1) {
                    *v = lee.pair(i, j, nu_w);
                }
            });
            out
        }
    };
    mirror(&mut values, n);
    if let Some(at) = values.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
        return Err(MetricError::NonFiniteDistance { i: at / n, j: at % n });
    }
    Ok(Distances {
        frames: n,
        values,
        metric: settings.metric,
        global: tangent.global,
        frame_time: motion.frame_time,
        clip_starts: motion.clip_starts.clone(),
    })
}

/// The artifact header for Neighbours made with `settings` and `k` neighbours per frame.
pub fn nearest_header(settings: &MetricSettings, k: usize) -> Header {
    Header::new(ArtifactKind::Neighbours, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
        .setting("neighbours", k)
}

/// The `k` nearest other frames of every frame (`k` is capped at `frames - 1`), without the
/// dense matrix: memory `O(frames x k)` beyond the inputs, so a library of any length fits.
///
/// Distances are computed directly (`sqrt(sum (a - b)^2)` for L2, the Lee sum for Lee), so
/// `D_ij` and `D_ji` are the same bits and a row's order is exact: frame `j` is listed before
/// `j'` when `(D_ij, j) < (D_ij', j')`. For L2 the candidates are first screened through
/// faer's GEMM (`|a|^2 + |b|^2 - 2 a.b`), keeping every frame whose screened value is within
/// twice a rounding bound of the k-th smallest, so the screen never drops a true neighbour.
pub fn nearest(
    motion: &Motion,
    tangent: &Tangent,
    settings: &MetricSettings,
    k: usize,
) -> Result<Neighbours, MetricError> {
    check_inputs(motion, tangent, settings)?;
    if k == 0 {
        return Err(MetricError::ZeroNeighbours);
    }
    let n = motion.frames;
    if n > u32::MAX as usize {
        return Err(MetricError::TooManyFrames(n));
    }
    let k = k.min(n - 1);
    let mut clip_start = vec![false; n];
    for &c in &motion.clip_starts {
        clip_start[c] = true;
    }
    let is_clip_end = |i: usize| i + 1 >= n || clip_start[i + 1];
    let (rows, successor): (Vec<Vec<(f64, u32)>>, Vec<f64>) = match settings.metric {
        // One frame: no neighbours (and a TopK of 0 would have no k-th key).
        _ if n == 1 => (vec![Vec::new()], vec![0.0]),
        Metric::L2 => {
            let c = Centred::new(&tangent.values, n, tangent.dim);
            let rows = c.nearest(k);
            let succ =
                (0..n).map(|i| if is_clip_end(i) { 0.0 } else { c.exact(i, i + 1) }).collect();
            (rows, succ)
        }
        Metric::Lee => {
            let w = joint_weights(&motion.skeleton, settings.joint_map.as_ref())?;
            let lee = Lee::new(motion, tangent.global == GlobalDof::Include, &w.weights);
            let nu_w = settings.velocity_weight;
            let rows = (0..n)
                .into_par_iter()
                .map(|i| {
                    let mut top = TopK::new(k, 0.0, |v| v);
                    for j in (0..n).filter(|&j| j != i) {
                        top.offer(lee.pair(i, j, nu_w), j as u32, |_, v| v);
                    }
                    // Values are exact: the kept set needs no re-ranking.
                    top.finish(|_, v| v)
                })
                .collect();
            let succ = (0..n)
                .map(|i| if is_clip_end(i) { 0.0 } else { lee.pair(i, i + 1, nu_w) })
                .collect();
            (rows, succ)
        }
    };
    let mut indices = Vec::with_capacity(n * k);
    let mut distances = Vec::with_capacity(n * k);
    for (i, row) in rows.iter().enumerate() {
        for &(d, j) in row {
            if !(d.is_finite() && d >= 0.0) {
                return Err(MetricError::NonFiniteDistance { i, j: j as usize });
            }
            indices.push(j);
            distances.push(d);
        }
    }
    if let Some(i) = successor.iter().position(|v| !v.is_finite()) {
        return Err(MetricError::NonFiniteDistance { i, j: i + 1 });
    }
    Ok(Neighbours {
        frames: n,
        k: if n == 1 { 0 } else { k },
        indices,
        distances,
        successor,
        metric: settings.metric,
        global: tangent.global,
        frame_time: motion.frame_time,
        clip_starts: motion.clip_starts.clone(),
    })
}

/// What both the dense and the sparse forms check before any work.
fn check_inputs(
    motion: &Motion,
    tangent: &Tangent,
    settings: &MetricSettings,
) -> Result<(), MetricError> {
    settings.check()?;
    motion.validate().map_err(MetricError::InvalidMotion)?;
    tangent.validate().map_err(MetricError::InvalidTangent)?;
    let n = motion.frames;
    if n == 0 {
        return Err(MetricError::NoFrames);
    }
    if tangent.frames != n {
        return Err(MetricError::FrameMismatch { tangent: tangent.frames, motion: n });
    }
    let m = motion.joint_count();
    let global = tangent.global;
    let expected = 3 * (m - 1) + if global == GlobalDof::Include { 6 } else { 0 };
    if tangent.dim != expected {
        return Err(MetricError::DimMismatch { dim: tangent.dim, expected, joints: m, global });
    }
    if settings.metric == Metric::L2 {
        if let Some(frame) = (0..n).find(|&i| tangent.row(i).iter().any(|v| !v.is_finite())) {
            return Err(MetricError::NonFiniteTangent { frame });
        }
    }
    Ok(())
}

/// The `k` smallest `(value, index)` keys offered, kept with a slack: every key within
/// `slack` of the current k-th smallest value stays, so that a re-ranking by exact values
/// (which differ from the offered ones by at most half the slack) cannot miss one.
///
/// The result does not depend on the order of the offers: a key is dropped (or refused) only
/// when k keys already offered are exactly nearer (their values are at least `slack` below
/// its own, or their exact values rank before its own); each index must be offered once.
struct TopK {
    k: usize,
    slack: f64,
    keys: Vec<(f64, u32)>,
    /// Nothing above this can be among the kept keys (infinite until k keys were seen).
    bound: f64,
    /// An exact value as an offered one (the screen's L2 is squared; see [`TopK::prune`]).
    offered_of: fn(f64) -> f64,
}

impl TopK {
    fn new(k: usize, slack: f64, offered_of: fn(f64) -> f64) -> TopK {
        let keys = Vec::with_capacity(Self::cap(k));
        TopK { k, slack, keys, bound: f64::INFINITY, offered_of }
    }

    /// Keys held at most: every row of a library is held at once (see `Centred::nearest`),
    /// so a row's share is kept near `2k` whatever the data.
    fn cap(k: usize) -> usize {
        2 * k + 16
    }

    /// `exact(index, value)` is the exact value of a key (see [`TopK::prune`]).
    fn offer(&mut self, value: f64, index: u32, exact: impl Fn(u32, f64) -> f64) {
        if value <= self.bound {
            self.keys.push((value, index));
            if self.keys.len() >= Self::cap(self.k) {
                self.prune(exact);
            }
        }
    }

    /// Drops every key above the k-th smallest value plus the slack. When more than half of
    /// the cap stays (many keys inside the slack: near-duplicate frames), the kept keys are
    /// ranked now, by `(exact value, index)` as [`TopK::finish`] ranks them, and only the
    /// first k kept, so that a row never holds more than the cap. They stay as offered values
    /// (`offered_of` the exact one, far inside the slack), so the rules above still hold.
    fn prune(&mut self, exact: impl Fn(u32, f64) -> f64) {
        if self.keys.len() < self.k {
            return;
        }
        let (_, kth, _) = self.keys.select_nth_unstable_by(self.k - 1, key_cmp);
        self.bound = kth.0 + self.slack;
        let bound = self.bound;
        self.keys.retain(|e| e.0 <= bound);
        if 2 * self.keys.len() > Self::cap(self.k) {
            for key in &mut self.keys {
                key.0 = exact(key.1, key.0);
            }
            self.keys.select_nth_unstable_by(self.k - 1, key_cmp);
            self.keys.truncate(self.k);
            for key in &mut self.keys {
                key.0 = (self.offered_of)(key.0);
            }
            let kth = self.keys.iter().map(|e| e.0).fold(f64::NEG_INFINITY, f64::max);
            self.bound = self.bound.min(kth + self.slack);
        }
    }

    /// Re-ranks the kept keys by `exact(index, offered value)` and returns the first k,
    /// sorted by `(exact value, index)`.
    fn finish(mut self, exact: impl Fn(u32, f64) -> f64) -> Vec<(f64, u32)> {
        self.prune(&exact);
        let mut out: Vec<(f64, u32)> = self.keys.iter().map(|&(v, j)| (exact(j, v), j)).collect();
        out.sort_unstable_by(key_cmp);
        out.truncate(self.k);
        out
    }
}

/// `(value, index)` by value, ties by lower index (values are finite or +inf here).
fn key_cmp(a: &(f64, u32), b: &(f64, u32)) -> std::cmp::Ordering {
    a.0.total_cmp(&b.0).then(a.1.cmp(&b.1))
}

/// Frame vectors centred on their mean (distances do not change; see [`l2`] for why).
struct Centred {
    n: usize,
    dim: usize,
    values: Vec<f64>,
    sq: Vec<f64>,
}

/// Columns per GEMM tile of the screen: 64 rows x 2048 columns is 1 MiB of products per
/// thread, whatever the library's length.
const COL_TILE: usize = 2048;

impl Centred {
    fn new(values: &[f64], n: usize, dim: usize) -> Centred {
        let mut mean = vec![0.0; dim];
        for row in values.chunks_exact(dim.max(1)).take(n) {
            for (m, v) in mean.iter_mut().zip(row) {
                *m += v;
            }
        }
        for m in &mut mean {
            *m /= n as f64;
        }
        // Each row centred, and its squared norm, on its own: in parallel, the same bits.
        let mut centred = vec![0.0; if dim == 0 { 0 } else { n * dim }];
        centred.par_chunks_mut(dim.max(1)).zip(values.par_chunks(dim.max(1))).for_each(
            |(out, row)| {
                for ((o, v), m) in out.iter_mut().zip(row).zip(&mean) {
                    *o = v - m;
                }
            },
        );
        let values = centred;
        let sq = (0..n)
            .into_par_iter()
            .map(|i| dot(&values[i * dim..(i + 1) * dim], &values[i * dim..(i + 1) * dim]))
            .collect();
        Centred { n, dim, values, sq }
    }

    fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.dim..(i + 1) * self.dim]
    }

    /// `|a - b|` summed directly: the same bits for `(i, j)` and `(j, i)`.
    fn exact(&self, i: usize, j: usize) -> f64 {
        lane_sum(self.row(i), self.row(j), |x, y| (x - y) * (x - y)).sqrt()
    }

    /// The k nearest of every row: a single-precision GEMM screen over fixed 64-row blocks
    /// and 2048-column tiles, then an exact double-precision re-ranking of the candidates the
    /// screen keeps.
    ///
    /// Each pair's product is made once, by the block of its lower frame (the upper triangle
    /// block-wise: half of the n x n products), and offered to both frames' rows with the
    /// same value. Blocks go in waves of [`WAVE`]: per column tile, the wave's products are
    /// made in parallel, then each block whose rows receive offers takes them (its own
    /// products, and the transposed products of the wave's blocks above it, which have its
    /// rows as columns), so no two tasks touch the same row. The waves, tiles and the order
    /// of every row's offers are fixed, so nothing depends on the threads; and the re-ranking
    /// makes the result independent of that order anyway (see [`TopK`]).
    ///
    /// The waves go from the last block up, so that a row's first offers are its own
    /// products from its own tile on, then those of the blocks above, nearest first: a
    /// frame's nearest are mostly its neighbours in time, so its bound tightens early and
    /// few later values pass the screen. (From the first block down, a row would first meet
    /// the library's first frames and offer many more keys: 1.3x this screen's time on
    /// issue 12's library, k = 64.)
    ///
    /// f32 halves the GEMM's time (twice the lanes per instruction); the screen's error grows
    /// to about `dim * 2^-24 * (|a|^2 + |b|^2)`, which only widens the slack: a few more
    /// candidates are ranked exactly, the result is the same.
    fn nearest(&self, k: usize) -> Vec<Vec<(f64, u32)>> {
        let (n, dim) = (self.n, self.dim);
        // The rows rounded to f32 (row-major, made in parallel; the GEMM packs its operands
        // whatever their layout), and their squared norms summed in f64: the screen's own
        // |a'|^2.
        let rounded: Vec<f32> = self.values.par_iter().map(|&v| v as f32).collect();
        let c = faer::MatRef::from_row_major_slice(&rounded, n, dim);
        let sq: Vec<f64> = rounded
            .par_chunks(dim.max(1))
            .map(|row| row.iter().map(|&x| f64::from(x).powi(2)).sum::<f64>())
            .collect();
        let sq = if dim == 0 { vec![0.0; n] } else { sq };
        let sq_max = self.sq.iter().copied().fold(0.0, f64::max);
        // Rounding the rows to f32 moves |a - b|^2 by at most about 4 u (|a|^2 + |b|^2), the
        // f32 products by 2 dim u |a| |b|, and the direct f64 sum is far tighter: gamma
        // bounds the screen's error over (|a|^2 + |b|^2), u = 2^-24; twice it covers both
        // sides of the re-ranking (see TopK). The bound is symmetric in the two frames, so a
        // value offered to the column's row is within that row's slack too.
        let gamma = 4.0 * (dim as f64 + 8.0) * f64::from(f32::EPSILON);
        let blocks = n.div_ceil(ROW_BLOCK);
        let span = |b: usize| (b * ROW_BLOCK, ROW_BLOCK.min(n - b * ROW_BLOCK));
        // Every row's keys are held to the end (each row receives offers from the first
        // block, in the last wave); TopK's cap keeps that O(n k).
        let mut screens: Vec<BlockScreen> = (0..blocks)
            .map(|b| {
                let (first, len) = span(b);
                let slack = |i: usize| 2.0 * gamma * (self.sq[i] + sq_max);
                let top = |i: usize| TopK::new(k, slack(i), |d| d * d);
                BlockScreen::new(first, (first..first + len).map(top))
            })
            .collect();
        let exact = |i: usize, j: u32| self.exact(i, j as usize);
        // The steps: per wave (from the last), its tiles from the wave's first frame on.
        // Columns are 64-aligned, so a tile holds whole blocks, and the wave's blocks all
        // lie in its first tile.
        let steps: Vec<(usize, usize)> = (0..blocks)
            .step_by(WAVE)
            .rev()
            .flat_map(|wave| (wave * ROW_BLOCK..n).step_by(COL_TILE).map(move |col| (wave, col)))
            .collect();
        let wave_end = |wave: usize| (wave + WAVE).min(blocks);
        let tile_end = |col: usize| (col + COL_TILE).min(n);
        // The products of each of the wave's blocks with the tile's columns.
        let products = |grams: &mut [Mat<f32>], (wave, col): (usize, usize)| {
            grams.par_iter_mut().zip(wave..wave_end(wave)).for_each(|(gram, b)| {
                let (first, len) = span(b);
                // Columns before the block's first frame are the lower triangle: the blocks
                // above make those products.
                let from = first.max(col);
                let cols = tile_end(col) - from;
                matmul(
                    gram.as_mut().submatrix_mut(0, from - col, len, cols),
                    Accum::Replace,
                    c.as_ref().subrows(first, len),
                    c.as_ref().subrows(from, cols).transpose(),
                    1.0f32,
                    Par::Seq,
                );
            });
        };
        // Each block whose rows receive the products' offers takes them: the wave's blocks
        // their own, the blocks whose rows are the tile's columns (from the wave's first
        // block on: the pairs with the blocks above it are theirs, in later waves) the
        // transposed products of the wave's blocks above them.
        let offers = |screens: &mut [BlockScreen], grams: &[Mat<f32>], (wave, col)| {
            let wave_end = wave_end(wave);
            let tile = col / ROW_BLOCK..tile_end(col).div_ceil(ROW_BLOCK);
            let (own, below) = screens[wave..tile.end].split_at_mut(wave_end - wave);
            let below_first = tile.start.max(wave_end);
            let below = &mut below[below_first - wave_end..];
            own.par_iter_mut()
                .zip(wave..wave_end)
                .chain(below.par_iter_mut().zip(below_first..tile.end))
                .for_each(|(screen, d)| {
                    if d < wave_end {
                        screen.own(&grams[d - wave], col..tile_end(col), &sq, exact);
                    }
                    if tile.contains(&d) {
                        for b in (wave..d.min(wave_end)).rev() {
                            screen.transposed(&grams[b - wave], span(b), col, &sq, exact);
                        }
                    }
                });
        };
        // A step's offers are taken while the next step's products are made, so that the
        // threads mix the GEMM with the screen rather than wait for each other between the
        // two (on two threads, issue 12's library: 0.258 s against 0.273 s).
        let gram = || Mat::<f32>::zeros(ROW_BLOCK.min(n), COL_TILE.min(n));
        let mut cur: Vec<Mat<f32>> = (0..WAVE.min(blocks)).map(|_| gram()).collect();
        let mut next: Vec<Mat<f32>> = (0..WAVE.min(blocks)).map(|_| gram()).collect();
        products(&mut cur, steps[0]);
        for (s, &(wave, col)) in steps.iter().enumerate() {
            rayon::join(
                || {
                    if let Some(&(w, c)) = steps.get(s + 1) {
                        products(&mut next[..wave_end(w) - w], (w, c));
                    }
                },
                || offers(&mut screens, &cur[..wave_end(wave) - wave], (wave, col)),
            );
            std::mem::swap(&mut cur, &mut next);
        }
        screens.par_iter_mut().flat_map_iter(|s| s.finish(exact)).collect()
    }
}

/// Row blocks per wave of [`Centred::nearest`]: fixed, so the offers do not depend on the
/// threads; 8 blocks of products with a tile (4 MiB in f32, twice: the step's and the next's)
/// keep two to eight threads busy.
const WAVE: usize = 8;

/// The rows of one block of the screen (frames `first..`), with their bounds copied out for
/// the branch-free test.
struct BlockScreen {
    first: usize,
    tops: Vec<TopK>,
    bounds: Vec<f64>,
    hits: Vec<usize>,
}

impl BlockScreen {
    fn new(first: usize, tops: impl Iterator<Item = TopK>) -> BlockScreen {
        let tops: Vec<TopK> = tops.collect();
        let bounds = tops.iter().map(|t| t.bound).collect();
        BlockScreen { first, bounds, hits: Vec::with_capacity(tops.len()), tops }
    }

    fn offer(&mut self, r: usize, value: f64, j: usize, exact: impl Fn(usize, u32) -> f64) {
        let i = self.first + r;
        self.tops[r].offer(value, j as u32, |j, _| exact(i, j));
        self.bounds[r] = self.tops[r].bound;
    }

    /// This block's own products with the tile `cols` (`gram`'s column `t` is frame
    /// `cols.start + t`), from the block's first frame on.
    fn own(
        &mut self,
        gram: &Mat<f32>,
        cols: std::ops::Range<usize>,
        sq: &[f64],
        exact: impl Fn(usize, u32) -> f64,
    ) {
        let (first, len) = (self.first, self.tops.len());
        let rows_sq = &sq[first..first + len];
        let skip = first.saturating_sub(cols.start);
        for (t, &sq_j) in sq[cols.clone()].iter().enumerate().skip(skip) {
            let j = cols.start + t;
            let products = &gram.col_as_slice(t)[..len];
            // Values and the bound test in lanes of 8 without a branch (fixed-size chunks, so
            // they vectorise); almost every lane fails, and only a lane that passes is offered.
            let lanes = products
                .chunks_exact(8)
                .zip(rows_sq.chunks_exact(8))
                .zip(self.bounds.chunks_exact(8))
                .enumerate();
            self.hits.clear();
            for (c, ((g, si), b)) in lanes {
                let mut any = false;
                for l in 0..8 {
                    any |= si[l] + sq_j - 2.0 * f64::from(g[l]) <= b[l];
                }
                if any {
                    self.hits.extend(c * 8..c * 8 + 8);
                }
            }
            self.hits.extend(len - len % 8..len);
            for h in 0..self.hits.len() {
                let r = self.hits[h];
                let value = rows_sq[r] + sq_j - 2.0 * f64::from(products[r]);
                if value <= self.bounds[r] && first + r != j {
                    self.offer(r, value, j, &exact);
                }
            }
        }
    }

    /// The products of the block `(from, len)` above this one with the tile at column `col`,
    /// transposed: `gram`'s column for this block's frame `j` holds `j`'s products with the
    /// rows `from..from + len`, offered to `j`'s row with the value the row side computes.
    fn transposed(
        &mut self,
        gram: &Mat<f32>,
        (from, len): (usize, usize),
        col: usize,
        sq: &[f64],
        exact: impl Fn(usize, u32) -> f64,
    ) {
        let rows_sq = &sq[from..from + len];
        for r in 0..self.tops.len() {
            let j = self.first + r;
            let sq_j = sq[j];
            let products = &gram.col_as_slice(j - col)[..len];
            let bound = self.bounds[r];
            let any = products
                .iter()
                .zip(rows_sq)
                .fold(false, |any, (&g, &si)| any | (si + sq_j - 2.0 * f64::from(g) <= bound));
            if !any {
                continue;
            }
            for (i, (&g, &si)) in products.iter().zip(rows_sq).enumerate() {
                let value = si + sq_j - 2.0 * f64::from(g);
                if value <= self.bounds[r] {
                    self.offer(r, value, from + i, &exact);
                }
            }
        }
    }

    /// The block's rows, re-ranked exactly; its keys are freed.
    fn finish(&mut self, exact: impl Fn(usize, u32) -> f64) -> Vec<Vec<(f64, u32)>> {
        let first = self.first;
        std::mem::take(&mut self.tops)
            .into_iter()
            .enumerate()
            .map(|(r, top)| top.finish(|j, _| exact(first + r, j)))
            .collect()
    }
}

/// Copies the strict upper triangle into the lower one: exact symmetry by construction. The
/// diagonal is never written and stays exactly 0.
fn mirror(values: &mut [f64], n: usize) {
    for i in 1..n {
        for j in 0..i {
            values[i * n + j] = values[j * n + i];
        }
    }
}

/// Dot product with a fixed summation order (four lanes, then the tail), so that the same
/// inputs always give the same bits.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    lane_sum(a, b, |x, y| x * y)
}

/// `sum f(a_i, b_i)` in a fixed order (four lanes, then the tail).
fn lane_sum(a: &[f64], b: &[f64], f: impl Fn(f64, f64) -> f64) -> f64 {
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ta, tb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        for l in 0..4 {
            acc[l] += f(x[l], y[l]);
        }
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ta.iter().zip(tb) {
        s += f(*x, *y);
    }
    s
}

/// An upper bound of the bytes the metric stage allocates for `n` frames of `dim` values on
/// `threads` worker threads: the whole matrix (`k` = None) or each frame's `k` nearest, the
/// centred rows and their matrix copy (at least 48 values a frame, which also covers the Lee
/// metric's per-frame rotations), and per thread the block of products and the matrix
/// product's scratch; for the nearest, every row's screened keys (all are held at once, see
/// `Centred::nearest`) and a wave's products with a column tile instead of the block's. The
/// CLI checks it against `--max-memory` before the stage starts.
pub fn peak_bytes(n: usize, dim: usize, k: Option<usize>, threads: usize) -> u128 {
    use reseq_artifacts::memory::{gemm_scratch_bytes, matrix_bytes};
    let threads = threads.max(1) as u128;
    let rows = 2 * matrix_bytes(n, dim.max(48));
    match k {
        None => {
            let per_thread = matrix_bytes(ROW_BLOCK, n) + gemm_scratch_bytes(ROW_BLOCK, n, dim);
            matrix_bytes(n, n) + rows + threads * per_thread
        }
        Some(k) => {
            let k = k.min(n.saturating_sub(1));
            // Every row's keys are held at once (16 bytes a key, at most TopK's cap), with its
            // TopK, bound, norms, hit index and list, twice as the lists are collected (136
            // bytes); then its listed neighbours (12 bytes each) while the lists are copied
            // out.
            let cap = TopK::cap(k) as u128;
            let lists = n as u128 * (cap * 16 + 136 + k as u128 * 12);
            // Two waves' f32 products with a tile (a step's and the next's), shared by the
            // threads; per thread a block's re-ranked keys beside the ones they come from.
            let tile = COL_TILE.min(n);
            let grams = 2 * WAVE as u128 * ROW_BLOCK as u128 * tile as u128 * 4;
            let per_thread =
                gemm_scratch_bytes(ROW_BLOCK, tile, dim) + ROW_BLOCK as u128 * cap * 16;
            lists + rows + grams + threads * per_thread
        }
    }
}

/// Rows per parallel task of the Gram product: fixed, so the bits do not depend on threads.
const ROW_BLOCK: usize = 64;

/// Strict upper triangle of the Euclidean distances between the rows of `values`
/// (`n x dim`), through the Gram matrix: `|a - b|^2 = |a|^2 + |b|^2 - 2 a.b`, clamped at 0.
///
/// The rows are first centred on their mean (distances do not change) because the Gram form
/// loses the digits of `|a|^2` that the distance needs, and `nu` drifts far from 0 in long
/// clips. Near-identical rows still get only about `sqrt(eps) * spread` absolute accuracy.
///
/// The products `a.b` come from faer's GEMM, one fixed block of 64 rows against the rows
/// from the block's first onwards (the upper triangle and a sliver), each block a sequential
/// GEMM, deterministic because the block partition is fixed. At library scale the stage is
/// bound by the n x n memory traffic (the mirror copy, the scan, the artifact encoding), not
/// by these products: see bench/README.md.
fn l2(values: &[f64], n: usize, dim: usize) -> Vec<f64> {
    let centred = Centred::new(values, n, dim);
    let sq = &centred.sq;
    // Column-major n x dim, as faer stores it.
    let c = Mat::from_fn(n, dim, |i, k| centred.values[i * dim + k]);

    let mut out = vec![0.0; n * n];
    out.par_chunks_mut(ROW_BLOCK * n).enumerate().for_each(|(block, rows)| {
        let first = block * ROW_BLOCK;
        let len = ROW_BLOCK.min(n - first);
        let cols = n - first;
        let mut gram = Mat::<f64>::zeros(len, cols);
        matmul(
            gram.as_mut(),
            Accum::Replace,
            c.as_ref().subrows(first, len),
            c.as_ref().subrows(first, cols).transpose(),
            1.0,
            Par::Seq,
        );
        for r in 0..len {
            let i = first + r;
            let out_row = &mut rows[r * n..(r + 1) * n];
            for j in i + 1..n {
                let d2 = sq[i] + sq[j] - 2.0 * gram[(r, j - first)];
                out_row[j] = d2.max(0.0).sqrt();
            }
        }
    });
    out
}

/// `[start, end)` of each clip (`clip_starts` is validated by `Motion::validate`).
fn clip_ranges(clip_starts: &[usize], n: usize) -> Vec<(usize, usize)> {
    reseq_artifacts::clips::ranges(clip_starts, n)
}

/// The neighbour a frame's finite difference is taken against, inside its clip: `(from, to)`
/// for the forward difference, the backward one at a clip's last frame, `None` for a clip of
/// one frame (its velocity is 0).
fn difference_pairs(clip_starts: &[usize], n: usize) -> Vec<Option<(usize, usize)>> {
    let mut pairs = vec![None; n];
    for (s, e) in clip_ranges(clip_starts, n) {
        for (i, p) in pairs.iter_mut().enumerate().take(e).skip(s) {
            *p = if i + 1 < e {
                Some((i, i + 1))
            } else if i > s {
                Some((i - 1, i))
            } else {
                None
            };
        }
    }
    pairs
}

fn sq3(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// The Lee metric's per-frame data: only the joints with a nonzero weight are gathered
/// (eight with Table 1), frame-major, so each pair reads a few contiguous values.
struct Lee {
    joints: Vec<f64>,
    q: Vec<[f64; 4]>,
    ang: Vec<[f64; 3]>,
    r: Vec<[f64; 3]>,
    rv: Vec<[f64; 3]>,
}

impl Lee {
    fn new(motion: &Motion, include_global: bool, weights: &[f64]) -> Lee {
        let n = motion.frames;
        let chosen: Vec<(usize, f64)> =
            weights.iter().copied().enumerate().filter(|&(_, w)| w != 0.0).collect();
        let nj = chosen.len();
        let pairs = difference_pairs(&motion.clip_starts, n);

        let mut q = Vec::with_capacity(n * nj);
        let mut ang = Vec::with_capacity(n * nj);
        for (i, pair) in pairs.iter().enumerate() {
            for &(k, _) in &chosen {
                q.push(motion.rotation(i, k));
                ang.push(match *pair {
                    Some((a, b)) => quat::log(quat::fold(quat::relative(
                        motion.rotation(a, k),
                        motion.rotation(b, k),
                    ))),
                    None => [0.0; 3],
                });
            }
        }
        let h = motion.height;
        let (r, rv): (Vec<[f64; 3]>, Vec<[f64; 3]>) = if include_global {
            let r: Vec<[f64; 3]> =
                motion.root_positions.iter().map(|p| [p[0] / h, p[1] / h, p[2] / h]).collect();
            let rv = pairs
                .iter()
                .map(|pair| match *pair {
                    Some((a, b)) => [r[b][0] - r[a][0], r[b][1] - r[a][1], r[b][2] - r[a][2]],
                    None => [0.0; 3],
                })
                .collect();
            (r, rv)
        } else {
            (vec![[0.0; 3]; n], vec![[0.0; 3]; n])
        };
        Lee { joints: chosen.into_iter().map(|(_, w)| w).collect(), q, ang, r, rv }
    }

    /// The Lee distance of frames `i` and `j`: the same bits for `(i, j)` and `(j, i)`.
    fn pair(&self, i: usize, j: usize, nu_w: f64) -> f64 {
        let nj = self.joints.len();
        let qi = &self.q[i * nj..(i + 1) * nj];
        let wi = &self.ang[i * nj..(i + 1) * nj];
        let qj = &self.q[j * nj..(j + 1) * nj];
        let wj = &self.ang[j * nj..(j + 1) * nj];
        let mut pose = sq3(self.r[i], self.r[j]);
        let mut vel = sq3(self.rv[i], self.rv[j]);
        for (a, &w) in self.joints.iter().enumerate() {
            // |log(fold(q_j^-1 q_i))| = arccos(|q_i . q_j|), the half angle between them.
            let angle = quat::dot(qi[a], qj[a]).abs().clamp(0.0, 1.0).acos();
            pose += w * angle * angle;
            vel += w * sq3(wi[a], wj[a]);
        }
        pose + nu_w * vel
    }
}

#[cfg(test)]
mod tests;
