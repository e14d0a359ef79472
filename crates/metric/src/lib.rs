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
    quat, ArtifactKind, Distances, GlobalDof, Header, Metric, Motion, Payload, Skeleton, Tangent,
};
use std::fmt;

/// How the distance matrix is computed.
#[derive(Debug, Clone, PartialEq)]
pub struct MetricSettings {
    pub metric: Metric,
    /// `nu_w`, the weight of the velocity term of the Lee metric (default 1; unused by L2).
    pub velocity_weight: f64,
    /// Which joints are hips, knees, shoulders and elbows; `None` uses the built-in naming
    /// profiles (unused by L2).
    pub joint_map: Option<JointMap>,
}

impl MetricSettings {
    /// `metric` with the defaults: `nu_w = 1`, joints found through the naming profiles.
    pub fn new(metric: Metric) -> MetricSettings {
        MetricSettings { metric, velocity_weight: 1.0, joint_map: None }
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
    #[error("velocity weight {0} is not a finite non-negative number")]
    BadVelocityWeight(f64),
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
    #[error("distance between frames {i} and {j} is not finite (the input values are too large)")]
    NonFiniteDistance { i: usize, j: usize },
}

/// The artifact header for Distances made with `settings` (the CLI adds input digests).
pub fn header(settings: &MetricSettings) -> Header {
    let map = settings.joint_map.as_ref().map_or_else(|| "none".to_owned(), |m| m.to_string());
    Header::new(ArtifactKind::Distances, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .setting("metric", settings.metric)
        .setting("velocity_weight", settings.velocity_weight)
        .setting("joint_map", map)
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
    let nu_w = settings.velocity_weight;
    if !(nu_w.is_finite() && nu_w >= 0.0) {
        return Err(MetricError::BadVelocityWeight(nu_w));
    }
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

    let mut values = match settings.metric {
        Metric::L2 => {
            if let Some(frame) = (0..n).find(|&i| tangent.row(i).iter().any(|v| !v.is_finite())) {
                return Err(MetricError::NonFiniteTangent { frame });
            }
            l2(&tangent.values, n, tangent.dim)
        }
        Metric::Lee => {
            let w = joint_weights(&motion.skeleton, settings.joint_map.as_ref())?;
            lee(motion, global == GlobalDof::Include, &w.weights, nu_w)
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
        global,
        frame_time: motion.frame_time,
        clip_starts: motion.clip_starts.clone(),
    })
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
    let ca = a.chunks_exact(4);
    let cb = b.chunks_exact(4);
    let (ta, tb) = (ca.remainder(), cb.remainder());
    let mut acc = [0.0f64; 4];
    for (x, y) in ca.zip(cb) {
        acc[0] += x[0] * y[0];
        acc[1] += x[1] * y[1];
        acc[2] += x[2] * y[2];
        acc[3] += x[3] * y[3];
    }
    let mut s = (acc[0] + acc[1]) + (acc[2] + acc[3]);
    for (x, y) in ta.iter().zip(tb) {
        s += x * y;
    }
    s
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
    let mut mean = vec![0.0; dim];
    for row in values.chunks_exact(dim.max(1)).take(n) {
        for (m, v) in mean.iter_mut().zip(row) {
            *m += v;
        }
    }
    for m in &mut mean {
        *m /= n as f64;
    }
    let centred: Vec<f64> = values
        .chunks_exact(dim.max(1))
        .take(n)
        .flat_map(|row| row.iter().zip(&mean).map(|(v, m)| v - m))
        .collect();
    let row = |i: usize| &centred[i * dim..(i + 1) * dim];
    let sq: Vec<f64> = (0..n).map(|i| dot(row(i), row(i))).collect();
    // Column-major n x dim, as faer stores it.
    let c = Mat::from_fn(n, dim, |i, k| centred[i * dim + k]);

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

/// `[start, end)` of each clip; `clip_starts` is validated by `Motion::validate`.
fn clip_ranges(clip_starts: &[usize], n: usize) -> Vec<(usize, usize)> {
    let mut starts: Vec<usize> = clip_starts.to_vec();
    if starts.first() != Some(&0) {
        starts.insert(0, 0);
    }
    let ends = starts.iter().skip(1).copied().chain(std::iter::once(n));
    starts.iter().copied().zip(ends).collect()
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

/// Strict upper triangle of the Lee metric. Only the joints with a nonzero weight are
/// gathered (eight with Table 1), frame-major, so each pair reads a few contiguous values.
fn lee(motion: &Motion, include_global: bool, weights: &[f64], nu_w: f64) -> Vec<f64> {
    let n = motion.frames;
    let joints: Vec<(usize, f64)> =
        weights.iter().copied().enumerate().filter(|&(_, w)| w != 0.0).collect();
    let nj = joints.len();
    let pairs = difference_pairs(&motion.clip_starts, n);

    let mut q = Vec::with_capacity(n * nj);
    let mut ang = Vec::with_capacity(n * nj);
    for (i, pair) in pairs.iter().enumerate() {
        for &(k, _) in &joints {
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

    let mut out = vec![0.0; n * n];
    out.par_chunks_mut(n).enumerate().for_each(|(i, out_row)| {
        let qi = &q[i * nj..(i + 1) * nj];
        let wi = &ang[i * nj..(i + 1) * nj];
        for j in i + 1..n {
            let qj = &q[j * nj..(j + 1) * nj];
            let wj = &ang[j * nj..(j + 1) * nj];
            let mut pose = sq3(r[i], r[j]);
            let mut vel = sq3(rv[i], rv[j]);
            for (a, &(_, w)) in joints.iter().enumerate() {
                // |log(fold(q_j^-1 q_i))| = arccos(|q_i . q_j|), the half angle between them.
                let angle = quat::dot(qi[a], qj[a]).abs().clamp(0.0, 1.0).acos();
                pose += w * angle * angle;
                vel += w * sq3(wi[a], wj[a]);
            }
            out_row[j] = pose + nu_w * vel;
        }
    });
    out
}

#[cfg(test)]
mod tests;
