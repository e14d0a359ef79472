//! The payload of each artifact kind. Matrices are dense and row major.
//!
//! Frame numbering: every payload numbers frames 0..n of the [`Motion`] it descends from
//! (after the lead-in is dropped and `--every` applied). A [`Graph`] that kept only the
//! largest component has fewer nodes; its `frames` maps node index -> motion frame, and every
//! later payload (Geodesics, Embedding) is indexed by node and carries the same map.

use crate::{ArtifactKind, GlobalDof, Method, Metric, Payload, StVariant};
use serde::{Deserialize, Serialize};

/// One BVH channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum Channel {
    Xposition,
    Yposition,
    Zposition,
    Xrotation,
    Yrotation,
    Zrotation,
}

impl Channel {
    /// The canonical BVH spelling.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Xposition => "Xposition",
            Channel::Yposition => "Yposition",
            Channel::Zposition => "Zposition",
            Channel::Xrotation => "Xrotation",
            Channel::Yrotation => "Yrotation",
            Channel::Zrotation => "Zrotation",
        }
    }

    pub fn is_rotation(self) -> bool {
        matches!(self, Channel::Xrotation | Channel::Yrotation | Channel::Zrotation)
    }

    /// 0 for X, 1 for Y, 2 for Z.
    pub fn axis(self) -> usize {
        match self {
            Channel::Xposition | Channel::Xrotation => 0,
            Channel::Yposition | Channel::Yrotation => 1,
            Channel::Zposition | Channel::Zrotation => 2,
        }
    }
}

/// One joint of the hierarchy, in file order (a parent always precedes its children).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Joint {
    pub name: String,
    pub parent: Option<usize>,
    pub offset: [f64; 3],
    pub channels: Vec<Channel>,
    /// Offset of the End Site, for a leaf joint.
    pub end_site: Option<[f64; 3]>,
}

#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Skeleton {
    pub joints: Vec<Joint>,
}

impl Skeleton {
    /// Total number of channels of one motion row.
    pub fn channel_count(&self) -> usize {
        self.joints.iter().map(|j| j.channels.len()).sum()
    }

    /// Index of the first channel of each joint in a motion row.
    pub fn channel_offsets(&self) -> Vec<usize> {
        let mut offsets = Vec::with_capacity(self.joints.len());
        let mut at = 0;
        for j in &self.joints {
            offsets.push(at);
            at += j.channels.len();
        }
        offsets
    }

    pub fn joint_index(&self, name: &str) -> Option<usize> {
        self.joints.iter().position(|j| j.name == name)
    }

    fn validate(&self) -> Result<(), String> {
        if self.joints.is_empty() {
            return Err("skeleton has no joints".into());
        }
        for (i, j) in self.joints.iter().enumerate() {
            match j.parent {
                None if i != 0 => return Err(format!("joint {i} ({}) has no parent", j.name)),
                Some(p) if p >= i => {
                    return Err(format!("joint {i} ({}) has parent {p} after it", j.name))
                }
                _ => {}
            }
            // Forward kinematics of every reader (render, quality, postprocess) uses these.
            if let Some(v) = j.offset.iter().find(|v| !v.is_finite()) {
                return Err(format!("joint {i} ({}): offset {v} is not finite", j.name));
            }
            if let Some(v) = j.end_site.iter().flatten().find(|v| !v.is_finite()) {
                return Err(format!("joint {i} ({}): End Site offset {v} is not finite", j.name));
            }
            if let Some((k, c)) =
                j.channels.iter().enumerate().find(|(k, c)| j.channels[..*k].contains(c))
            {
                return Err(format!(
                    "joint {i} ({}): channel {k} ({}) is listed twice",
                    j.name,
                    c.name()
                ));
            }
        }
        Ok(())
    }
}

/// A parsed clip (or several clips of one skeleton taken as one frame set).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Motion {
    /// File name(s) the motion was read from, for messages and reports.
    pub sources: Vec<String>,
    pub skeleton: Skeleton,
    /// Seconds per kept frame (after any override and `every`).
    pub frame_time: f64,
    /// Number of frames kept.
    pub frames: usize,
    /// Raw channel values, `frames x skeleton.channel_count()`, exactly as in the source text.
    pub channels: Vec<f64>,
    /// How the channel values may be written back as text (see [`ValueText`]).
    pub value_text: ValueText,
    /// Per frame and joint the joint's local rotation, `frames x joints`, sign continuous.
    pub rotations: Vec<[f64; 4]>,
    /// The root translation of each frame in file units.
    pub root_positions: Vec<[f64; 3]>,
    /// Rest-pose height H of the skeleton (METHOD section 1), file units.
    pub height: f64,
    /// First frame of each clip (frame 0 always); the time chain never crosses a boundary.
    pub clip_starts: Vec<usize>,
    /// Per kept frame, its frame number in its source file (before lead-in and `every`).
    pub source_frames: Vec<usize>,
    /// Frames dropped at the start as lead-in, per clip.
    pub lead_in_dropped: Vec<usize>,
    /// Keep every N-th frame.
    pub every: usize,
    /// The file's vertical axis ([`crate::Up`]); read figures through [`Motion::y_up`].
    pub up: crate::Up,
    /// True when `up` was given (`--up`), false when detected from the rest pose.
    pub up_given: bool,
}

/// What the BVH writer needs to know about a Motion's numbers to print each as briefly as it
/// may: exponent notation only where a source used it, and which rows are exact copies (kept
/// bit for bit) and which were computed (printed to f32 precision).
#[derive(Debug, Clone, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct ValueText {
    /// Some number of a source text was written with an exponent (`5.63061e-18`).
    pub exponents: bool,
    /// Per frame, true when its channel row was computed (by post-processing) rather than
    /// copied from a source text; empty when every row is a copy.
    pub computed_rows: Vec<bool>,
}

impl ValueText {
    /// Whether the row of `frame` was computed rather than copied.
    pub fn is_computed(&self, frame: usize) -> bool {
        self.computed_rows.get(frame).copied().unwrap_or(false)
    }
}

impl Motion {
    pub fn joint_count(&self) -> usize {
        self.skeleton.joints.len()
    }

    /// The rotation of joint `joint` at frame `frame`.
    pub fn rotation(&self, frame: usize, joint: usize) -> [f64; 4] {
        self.rotations[frame * self.joint_count() + joint]
    }

    /// The raw channel row of a frame.
    pub fn channel_row(&self, frame: usize) -> &[f64] {
        let c = self.skeleton.channel_count();
        &self.channels[frame * c..(frame + 1) * c]
    }
}

fn check_len(what: &str, len: usize, expected: usize) -> Result<(), String> {
    if len == expected {
        Ok(())
    } else {
        Err(format!("{what} has {len} values, expected {expected}"))
    }
}

fn check_frames_map(frames: &[usize], n: usize) -> Result<(), String> {
    check_len("node-to-frame map", frames.len(), n)?;
    if frames.windows(2).any(|w| w[0] >= w[1]) {
        return Err("node-to-frame map is not strictly increasing".into());
    }
    Ok(())
}

fn check_clips(clip_starts: &[usize], n: usize) -> Result<(), String> {
    if clip_starts.first() != Some(&0) && n > 0 {
        return Err("clip starts must begin with frame 0".into());
    }
    if clip_starts.windows(2).any(|w| w[0] >= w[1]) || clip_starts.iter().any(|&s| s >= n.max(1)) {
        return Err("clip starts are not increasing frame numbers inside the motion".into());
    }
    Ok(())
}

impl Payload for Motion {
    const KIND: ArtifactKind = ArtifactKind::Motion;
    fn validate(&self) -> Result<(), String> {
        self.skeleton.validate()?;
        let m = self.skeleton.joints.len();
        check_len(
            "channel matrix",
            self.channels.len(),
            self.frames * self.skeleton.channel_count(),
        )?;
        check_len("rotation matrix", self.rotations.len(), self.frames * m)?;
        check_len("root positions", self.root_positions.len(), self.frames)?;
        check_len("source frame map", self.source_frames.len(), self.frames)?;
        if !self.value_text.computed_rows.is_empty() {
            check_len("computed-row map", self.value_text.computed_rows.len(), self.frames)?;
        }
        check_clips(&self.clip_starts, self.frames)?;
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return Err(format!("frame time {} is not a positive number", self.frame_time));
        }
        if !(self.height.is_finite() && self.height > 0.0) {
            return Err(format!("rest height {} is not a positive number", self.height));
        }
        if self.every == 0 {
            return Err("every must be at least 1".into());
        }
        // Values: every stage that reads a Motion relies on these, so they are checked once,
        // here, rather than by each stage.
        for (idx, q) in self.rotations.iter().enumerate() {
            let norm2 = crate::quat::dot(*q, *q);
            if !(norm2.is_finite() && (norm2 - 1.0).abs() <= UNIT_TOLERANCE) {
                let (frame, joint) = (idx / m, idx % m);
                return Err(format!(
                    "frame {frame}, joint {joint} ({}): rotation {q:?} is not a unit quaternion \
                     (norm {})",
                    self.skeleton.joints[joint].name,
                    norm2.sqrt()
                ));
            }
        }
        if let Some(frame) =
            self.root_positions.iter().position(|p| p.iter().any(|v| !v.is_finite()))
        {
            return Err(format!(
                "frame {frame}: root position {:?} is not finite",
                self.root_positions[frame]
            ));
        }
        if let Some(at) = self.channels.iter().position(|v| !v.is_finite()) {
            let c = self.skeleton.channel_count().max(1);
            return Err(format!("frame {}: channel {} is not finite", at / c, at % c));
        }
        Ok(())
    }
}

/// How far from 1 the squared norm of a stored rotation may be (rounding of composed
/// rotations stays far below it).
const UNIT_TOLERANCE: f64 = 1e-6;

/// Lee-Shin linearised frame vectors (METHOD section 2), `frames x dim`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Tangent {
    pub frames: usize,
    pub dim: usize,
    pub values: Vec<f64>,
    pub global: GlobalDof,
}

impl Tangent {
    pub fn row(&self, frame: usize) -> &[f64] {
        &self.values[frame * self.dim..(frame + 1) * self.dim]
    }
}

impl Payload for Tangent {
    const KIND: ArtifactKind = ArtifactKind::Tangent;
    fn validate(&self) -> Result<(), String> {
        check_len("frame vectors", self.values.len(), self.frames * self.dim)
    }
}

/// The pairwise pose distance matrix (METHOD section 3), `frames x frames`, symmetric.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Distances {
    pub frames: usize,
    pub values: Vec<f64>,
    pub metric: Metric,
    pub global: GlobalDof,
    /// Carried from the motion: the graph stage needs both (tvwin, the time chain).
    pub frame_time: f64,
    pub clip_starts: Vec<usize>,
}

impl Distances {
    pub fn get(&self, i: usize, j: usize) -> f64 {
        self.values[i * self.frames + j]
    }
    pub fn row(&self, i: usize) -> &[f64] {
        &self.values[i * self.frames..(i + 1) * self.frames]
    }
}

impl Payload for Distances {
    const KIND: ArtifactKind = ArtifactKind::Distances;
    fn validate(&self) -> Result<(), String> {
        check_len("distance matrix", self.values.len(), self.frames.saturating_mul(self.frames))?;
        check_clips(&self.clip_starts, self.frames)?;
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return Err(format!("frame time {} is not a positive number", self.frame_time));
        }
        if let Some(v) = self.values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(format!("distance {v} is not a finite non-negative number"));
        }
        Ok(())
    }
}

/// The `k` nearest other frames of every frame under the pose metric (METHOD section 3): the
/// part of the distance matrix a neighbourhood graph reads, for libraries whose dense
/// `frames x frames` matrix would not fit in memory.
///
/// Row `i` holds `k` frames `j != i` sorted by `(D_ij, j)`: no frame outside the row is
/// nearer, and a tie at the row's last distance is broken by the lower index. `successor[i]`
/// is `D(i, i + 1)` when frame `i + 1` is in the same clip, and 0 at a clip's last frame: the
/// graph's temporal (ATN) edges need it even when `i + 1` is not among the nearest.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Neighbours {
    pub frames: usize,
    /// Neighbours kept per frame: at least 1 and less than `frames` (0 for a single frame).
    pub k: usize,
    /// `frames x k` frame numbers, row major.
    pub indices: Vec<u32>,
    /// `frames x k` distances, matching `indices`.
    pub distances: Vec<f64>,
    pub successor: Vec<f64>,
    pub metric: Metric,
    pub global: GlobalDof,
    pub frame_time: f64,
    pub clip_starts: Vec<usize>,
}

impl Neighbours {
    /// The neighbour frames of frame `i`, nearest first.
    pub fn row(&self, i: usize) -> &[u32] {
        &self.indices[i * self.k..(i + 1) * self.k]
    }
    /// The distances of [`Neighbours::row`].
    pub fn row_distances(&self, i: usize) -> &[f64] {
        &self.distances[i * self.k..(i + 1) * self.k]
    }
}

impl Payload for Neighbours {
    const KIND: ArtifactKind = ArtifactKind::Neighbours;
    fn validate(&self) -> Result<(), String> {
        let n = self.frames;
        if n > u32::MAX as usize {
            return Err(format!("{n} frames is more than a neighbour list can number"));
        }
        let expected_k = |k: usize| if n <= 1 { k == 0 } else { k >= 1 && k < n };
        if !expected_k(self.k) {
            return Err(format!(
                "{} neighbours per frame is impossible for {n} frames (1 to {})",
                self.k,
                n.saturating_sub(1)
            ));
        }
        let cells = n.saturating_mul(self.k);
        check_len("neighbour indices", self.indices.len(), cells)?;
        check_len("neighbour distances", self.distances.len(), cells)?;
        check_len("successor distances", self.successor.len(), n)?;
        check_clips(&self.clip_starts, n)?;
        if !(self.frame_time.is_finite() && self.frame_time > 0.0) {
            return Err(format!("frame time {} is not a positive number", self.frame_time));
        }
        if let Some(v) = self.successor.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(format!("successor distance {v} is not a finite non-negative number"));
        }
        let mut seen = Vec::with_capacity(self.k);
        for i in 0..n {
            let (row, dist) = (self.row(i), self.row_distances(i));
            for (a, (&j, &d)) in row.iter().zip(dist).enumerate() {
                if j as usize >= n || j as usize == i {
                    return Err(format!("frame {i}: neighbour {j} is not another frame"));
                }
                if !(d.is_finite() && d >= 0.0) {
                    return Err(format!("frame {i}: distance {d} is not finite non-negative"));
                }
                if a > 0 {
                    let (pj, pd) = (row[a - 1], dist[a - 1]);
                    if pd > d || (pd == d && pj >= j) {
                        return Err(format!(
                            "frame {i}: neighbours are not sorted by distance, then index"
                        ));
                    }
                }
            }
            // Sorted by (distance, index) with distinct keys already rules out a repeat at
            // equal distances; a repeat at different distances is caught here.
            seen.clear();
            seen.extend_from_slice(row);
            seen.sort_unstable();
            if seen.windows(2).any(|w| w[0] == w[1]) {
                return Err(format!("frame {i}: a neighbour is listed twice"));
            }
        }
        Ok(())
    }
}

/// The undirected neighbourhood graph in compressed sparse rows (METHOD section 4).
///
/// Node `a` is motion frame `frames[a]`. Row `a` lists its neighbours in increasing node
/// order, each undirected edge stored in both rows with the same weight.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Graph {
    pub frames: Vec<usize>,
    pub row_offsets: Vec<usize>,
    pub neighbours: Vec<u32>,
    pub weights: Vec<f64>,
    pub method: Method,
    pub variant: Option<StVariant>,
    /// The k the graph was built with.
    pub k: usize,
    /// The smallest k that gives one component for this method and metric (on all frames).
    pub min_k: usize,
    /// Components of the graph over all frames, before any was dropped.
    pub components: usize,
    /// Number of motion frames before any component was dropped.
    pub total_frames: usize,
    /// Temporal window (frames) used for trivial neighbours; 0 for Isomap.
    pub tvwin: usize,
    pub frame_time: f64,
    pub clip_starts: Vec<usize>,
}

impl Graph {
    pub fn nodes(&self) -> usize {
        self.frames.len()
    }
    /// Neighbours of node `a` with their edge weights.
    pub fn edges(&self, a: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let r = self.row_offsets[a]..self.row_offsets[a + 1];
        self.neighbours[r.clone()].iter().map(|&b| b as usize).zip(self.weights[r].iter().copied())
    }
    /// Node index of a motion frame, if the frame was kept.
    pub fn node_of_frame(&self, frame: usize) -> Option<usize> {
        self.frames.binary_search(&frame).ok()
    }
}

impl Payload for Graph {
    const KIND: ArtifactKind = ArtifactKind::Graph;
    fn validate(&self) -> Result<(), String> {
        let n = self.frames.len();
        check_frames_map(&self.frames, n)?;
        if self.frames.last().is_some_and(|&f| f >= self.total_frames) {
            return Err("node-to-frame map points past the motion".into());
        }
        check_len("row offsets", self.row_offsets.len(), n + 1)?;
        if self.row_offsets.first() != Some(&0)
            || self.row_offsets.windows(2).any(|w| w[0] > w[1])
            || self.row_offsets.last() != Some(&self.neighbours.len())
        {
            return Err("row offsets are not a valid CSR index".into());
        }
        check_len("edge weights", self.weights.len(), self.neighbours.len())?;
        if self.neighbours.iter().any(|&b| b as usize >= n) {
            return Err("an edge points to a node that does not exist".into());
        }
        if let Some(w) = self.weights.iter().find(|w| !(w.is_finite() && **w >= 0.0)) {
            return Err(format!("edge weight {w} is not a finite non-negative number"));
        }
        check_clips(&self.clip_starts, self.total_frames)?;
        Ok(())
    }
}

/// Shortest-path distances over the graph (METHOD section 5), `nodes x nodes`, symmetric;
/// or, for Landmark MDS (METHOD section 6), only the rows of `L` landmark nodes, `L x nodes`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Geodesics {
    pub frames: Vec<usize>,
    pub values: Vec<f64>,
    /// `None`: all pairs, row `a` is node `a`. `Some(s)`: row `i` holds the distances from
    /// node `s[i]` (distinct nodes, in the order the landmarks were chosen) to every node.
    pub sources: Option<Vec<usize>>,
}

impl Geodesics {
    pub fn nodes(&self) -> usize {
        self.frames.len()
    }
    /// Rows stored: the nodes, or the landmarks.
    pub fn rows(&self) -> usize {
        self.sources.as_ref().map_or(self.frames.len(), Vec::len)
    }
    /// The distance from the node of row `row` to node `b`.
    pub fn get(&self, row: usize, b: usize) -> f64 {
        self.values[row * self.frames.len() + b]
    }
}

impl Payload for Geodesics {
    const KIND: ArtifactKind = ArtifactKind::Geodesics;
    fn validate(&self) -> Result<(), String> {
        let n = self.frames.len();
        check_frames_map(&self.frames, n)?;
        if let Some(s) = &self.sources {
            if s.is_empty() || s.len() > n {
                return Err(format!("{} landmark rows for {n} nodes", s.len()));
            }
            let mut seen = vec![false; n];
            for &a in s {
                match seen.get_mut(a) {
                    None => return Err(format!("landmark node {a} does not exist")),
                    Some(true) => return Err(format!("landmark node {a} is listed twice")),
                    Some(x) => *x = true,
                }
            }
        }
        check_len("geodesic matrix", self.values.len(), self.rows().saturating_mul(n))?;
        if let Some(v) = self.values.iter().find(|v| !(v.is_finite() && **v >= 0.0)) {
            return Err(format!("geodesic distance {v} is not a finite non-negative number"));
        }
        Ok(())
    }
}

/// The classical-MDS embedding (METHOD section 6), `nodes x dims`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Embedding {
    pub frames: Vec<usize>,
    pub dims: usize,
    pub coords: Vec<f64>,
    /// The top eigenvalues of B (up to 10), largest first; zeros are reported as computed.
    pub eigenvalues: Vec<f64>,
    /// Residual variance R(d) for d = 1..=residual_variance.len().
    pub residual_variance: Vec<f64>,
    /// The elbow of the residual-variance curve.
    pub elbow: usize,
}

impl Embedding {
    pub fn nodes(&self) -> usize {
        self.frames.len()
    }
    pub fn point(&self, a: usize) -> &[f64] {
        &self.coords[a * self.dims..(a + 1) * self.dims]
    }
}

impl Payload for Embedding {
    const KIND: ArtifactKind = ArtifactKind::Embedding;
    fn validate(&self) -> Result<(), String> {
        let n = self.frames.len();
        check_frames_map(&self.frames, n)?;
        check_len("embedding", self.coords.len(), n.saturating_mul(self.dims))?;
        if self.dims == 0 {
            return Err("embedding has zero dimensions".into());
        }
        if let Some(v) = self.coords.iter().find(|v| !v.is_finite()) {
            return Err(format!("coordinate {v} is not finite"));
        }
        Ok(())
    }
}

/// A re-sequenced path (METHOD section 7): motion frame numbers in playback order.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Path {
    pub frames: Vec<usize>,
    /// The waypoints visited in order (start, any keyframes, end).
    pub waypoints: Vec<usize>,
    /// Sum of embedding-distance edge costs along the path.
    pub cost: f64,
    /// Output steps that are not `i -> i+1` in the source.
    pub jumps: usize,
    /// Number of motion frames the path indexes into.
    pub total_frames: usize,
    /// What the planner changed in the request (a start or end frame moved into the
    /// playable component), in words for the report.
    pub notes: Vec<String>,
}

impl Payload for Path {
    const KIND: ArtifactKind = ArtifactKind::Path;
    fn validate(&self) -> Result<(), String> {
        if self.frames.is_empty() {
            return Err("path has no frames".into());
        }
        if let Some(f) = self.frames.iter().find(|&&f| f >= self.total_frames) {
            return Err(format!(
                "path frame {f} is past the motion's {} frames",
                self.total_frames
            ));
        }
        if !self.cost.is_finite() {
            return Err("path cost is not finite".into());
        }
        Ok(())
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    /// Four frames on a line at 0, 1, 3, 6, two nearest each.
    fn lists() -> Neighbours {
        Neighbours {
            frames: 4,
            k: 2,
            indices: vec![1, 2, 0, 2, 1, 0, 2, 1],
            distances: vec![1.0, 3.0, 1.0, 2.0, 2.0, 3.0, 3.0, 5.0],
            successor: vec![1.0, 2.0, 3.0, 0.0],
            metric: Metric::L2,
            global: GlobalDof::Exclude,
            frame_time: 0.01,
            clip_starts: vec![0],
        }
    }

    #[test]
    fn neighbour_lists_are_validated() {
        lists().validate().unwrap();
        assert_eq!(lists().row(2), &[1, 0]);
        assert_eq!(lists().row_distances(3), &[3.0, 5.0]);
        type Spoil = fn(&mut Neighbours);
        let bad: [(&str, Spoil); 9] = [
            ("not another frame", |n| n.indices[0] = 0),
            ("not another frame", |n| n.indices[0] = 9),
            ("not sorted", |n| n.distances.swap(0, 1)),
            ("not sorted", |n| n.distances[4] = 4.0),
            ("listed twice", |n| n.indices[1] = 1),
            ("neighbours per frame", |n| n.k = 4),
            ("neighbour distances", |n| {
                n.distances.pop();
            }),
            ("successor distance", |n| n.successor[1] = f64::NAN),
            ("not finite", |n| n.distances[7] = f64::INFINITY),
        ];
        for (want, spoil) in bad {
            let mut n = lists();
            spoil(&mut n);
            let e = n.validate().unwrap_err();
            assert!(e.contains(want), "{e} should say {want}");
        }
        // Equal distances are sorted by index: frame 1 has 0 and 2 at distance 1 and 2 here,
        // so make them tie and check both orders.
        let mut n = lists();
        n.distances[3] = 1.0;
        n.validate().unwrap();
        n.indices.swap(2, 3);
        assert!(n.validate().unwrap_err().contains("not sorted"));
    }
}
