//! Re-sequencing: shortest paths through the embedding from a start to an end frame.
//!
//! METHOD section 7, paper mode. Dijkstra over the stage-4 graph's edges, each edge costing
//! the Euclidean distance of its two nodes in the embedding (not the graph weight). The path
//! visits `start`, each `via` frame in order, then `end`; when it is shorter than
//! `min_frames`, keyframes are added as further waypoints (see [`resequence`]).
//!
//! Forward mode (METHOD section 7, beyond the paper): the same search over a directed graph
//! whose edges are normal playback `i -> i+1` (never across a clip boundary) and transitions
//! `i -> j+1` for every non-trivial graph neighbour `j` of `i`, so that the local motion never
//! plays backwards. A transition costs its embedding distance plus `jump_cost`.

pub mod motion_graph;

use reseq_artifacts::{ArtifactKind, Embedding, Graph, Header, InvalidSetting, Path};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// How the path may move through the frames (METHOD section 7).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Playback {
    /// The paper: any graph edge, in either direction (reproduction).
    Paper,
    /// Normal playback `i -> i+1` plus transitions `i -> j+1` to the frame after a
    /// non-trivial neighbour `j` of `i`.
    Forward,
    /// Forward playback through transitions worth taking (window-distance local minima below
    /// a threshold, a dwell between them, the largest strongly connected component), planned
    /// to a requested length: [`motion_graph::plan`]. The default.
    #[default]
    MotionGraph,
}

impl Playback {
    pub fn name(self) -> &'static str {
        match self {
            Playback::Paper => "paper",
            Playback::Forward => "forward",
            Playback::MotionGraph => "motion-graph",
        }
    }
}

/// Settings of the sequence stage (the header records every field, [`header`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct SequenceSettings {
    /// First frame of the path (a motion frame number).
    pub start: usize,
    /// Last frame of the path (a motion frame number).
    pub end: usize,
    /// The least number of frames the path must have; keyframes are added to reach it.
    pub min_frames: Option<usize>,
    /// Frames the path must visit, in order, between `start` and `end`.
    pub via: Vec<usize>,
    /// Paper (any graph edge) or forward playback.
    pub playback: Playback,
    /// Forward mode: extra cost of each transition, in embedding units, added to its
    /// embedding distance (finite, >= 0). Default 0: embedding distances have the units of
    /// the data, so no other constant would mean the same on every clip; with 0 the forward
    /// path is simply the shortest in the embedding, and raising it trades jumps for length.
    /// Unused in paper mode (recorded all the same).
    pub jump_cost: f64,
    /// Motion-graph mode: the largest window distance of a transition, in units of the
    /// source's median window step (the ratio of root-mean-square distances).
    pub threshold: f64,
    /// Motion-graph mode: the fixed cost of a transition on top of its distance ratio.
    pub penalty: f64,
    /// Motion-graph mode: the least playback between two transitions, seconds.
    pub dwell: f64,
    /// Motion-graph mode: 0 plans the cheapest path; any other seed scales each transition's
    /// cost by a deterministic factor in [1, 1.5) for a variation of the same request.
    pub seed: u64,
}

impl Default for SequenceSettings {
    fn default() -> Self {
        SequenceSettings {
            start: 0,
            end: 0,
            min_frames: None,
            via: Vec::new(),
            playback: Playback::default(),
            jump_cost: 0.0,
            threshold: motion_graph::DEFAULT_THRESHOLD,
            penalty: motion_graph::DEFAULT_PENALTY,
            dwell: motion_graph::DEFAULT_DWELL_SECONDS,
            seed: 0,
        }
    }
}

impl SequenceSettings {
    /// Checks the settings themselves (the stage's entry points call it first); frame
    /// numbers are checked against the graph by the stage.
    pub fn check(&self) -> Result<(), InvalidSetting> {
        use reseq_artifacts::settings::{at_least_one, non_negative};
        non_negative("jump_cost", self.jump_cost)?;
        non_negative("threshold", self.threshold)?;
        non_negative("penalty", self.penalty)?;
        non_negative("dwell", self.dwell)?;
        if let Some(frames) = self.min_frames {
            at_least_one("min_frames", frames)?;
        }
        Ok(())
    }
}

#[derive(Debug, thiserror::Error)]
pub enum SequenceError {
    #[error("the graph has {graph} nodes but the embedding has {embedding}")]
    NodeCount { graph: usize, embedding: usize },
    #[error(
        "the graph and the embedding cover different frames (first difference at node \
         {node}: graph frame {graph}, embedding frame {embedding})"
    )]
    NodeSets { node: usize, graph: usize, embedding: usize },
    #[error("the embedding has {found} coordinates, expected {nodes} nodes x {dims} dims")]
    EmbeddingShape { found: usize, nodes: usize, dims: usize },
    #[error("the motion has no frames")]
    NoFrames,
    #[error("{what} frame {frame} is out of range: the motion has frames 0 to {last}")]
    OutOfRange { what: &'static str, frame: usize, last: usize },
    #[error(
        "{what} frame {frame} is not in the kept component: the graph dropped components \
         and kept {kept} of {total} frames"
    )]
    NotKept { what: &'static str, frame: usize, kept: usize, total: usize },
    #[error("{what} frame {frame} is not a node of the graph")]
    NotInGraph { what: &'static str, frame: usize },
    #[error("the graph is malformed: {0}")]
    BadGraph(String),
    #[error("no path from frame {from} to frame {to}: they are in different components")]
    Unreachable { from: usize, to: usize },
    #[error(
        "cannot reach {wanted} frames: with every one of the {nodes} nodes as a waypoint the \
         path has {reached} frames"
    )]
    TooLong { wanted: usize, reached: usize, nodes: usize },
    /// Each leg's cost is finite (Dijkstra relaxes no infinite cost, and a step between
    /// embedding points is below 1.4e154), so only the jump costs of several legs add up past
    /// the largest `f64`.
    #[error(
        "the path cost is not finite: its transitions at a jump cost of {jump_cost:e} each add \
         up past the largest floating-point number; give a smaller --jump-cost"
    )]
    InfiniteCost { jump_cost: f64 },
    #[error("invalid setting: {0}")]
    Setting(#[from] InvalidSetting),
    #[error("the motion has {motion} frames but the graph indexes {graph}: they come from different runs")]
    MotionFrames { motion: usize, graph: usize },
    #[error(
        "motion-graph playback found no usable cycle of transitions (window distance at most \
         {threshold} source steps, with the dwell): raise --threshold, or use --playback forward"
    )]
    NoTransitions { threshold: f64 },
    #[error(
        "no path of {wanted} frames (within 2%) from frame {from} to frame {to} through the \
         motion graph; try another length, or a larger --threshold"
    )]
    LengthUnreachable { wanted: usize, from: usize, to: usize },
    #[error(
        "{wanted} frames over {events} decision frames is too large a plan; ask for fewer \
         frames"
    )]
    TooManyStates { wanted: usize, events: usize },
    #[error(
        "planning {wanted} frames over {events} decision frames needs about {need} bytes of \
         tables, more than the {budget} bytes left of the memory budget: raise --max-memory, \
         or ask for fewer frames"
    )]
    PlanMemory { wanted: usize, events: usize, need: u128, budget: u128 },
    #[error("motion-graph playback needs the motion artifact (motion.art) as well")]
    NeedsMotion,
    #[error(
        "no forward path from frame {from} to frame {to}: playing forward (frame i to i+1, or \
         a transition to the frame after a non-trivial neighbour) never reaches it; the first \
         frame of a clip is only reachable as the start (try --playback paper, another end \
         frame, or a larger k)"
    )]
    ForwardUnreachable { from: usize, to: usize },
    #[error(
        "cannot reach {wanted} frames playing forward: with every frame that the path can \
         reach and leave as a waypoint it has {reached} frames"
    )]
    ForwardTooLong { wanted: usize, reached: usize },
}

/// The artifact header for a path made with `settings`.
pub fn header(settings: &SequenceSettings) -> Header {
    Header::new(ArtifactKind::Path, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
}

/// The temporal window that decides which neighbours are trivial in forward mode: the graph's
/// own `tvwin` (ST-Isomap), or for an Isomap graph (whose `tvwin` is 0) the ST-Isomap default
/// `floor(0.15 s / dt)`, at least 1 (with the graph stage's 1e-9 rounding allowance).
pub fn forward_tvwin(g: &Graph) -> usize {
    if g.tvwin > 0 {
        return g.tvwin;
    }
    reseq_artifacts::tvwin::default_tvwin(g.frame_time)
}

/// The paper-mode path from `s.start` through `s.via` to `s.end` (METHOD section 7).
///
/// Keyframes (when the path has fewer than `min_frames` frames): the node farthest in the
/// embedding from every current waypoint (largest minimum distance; ties: the lowest node)
/// is inserted as a waypoint just before `end`, and the last leg is re-planned through it;
/// repeated until the path is long enough. Farthest-point keyframes spread the extra
/// waypoints over the whole embedding, so the lengthened motion tours the data rather than
/// dithering near the start. Every insertion adds a new node, so after at most `n` rounds
/// every node is a waypoint; if the path is still too short then, the request is an error.
/// (A new waypoint can shorten the path in frames, since legs are shortest in cost, not in
/// hops; the loop keeps going until the length is reached or the nodes run out.)
///
/// Forward mode plans over the directed graph of [`Playback::Forward`] (see [`forward_tvwin`]
/// for the trivial-neighbour window). Besides `|j - i| > tvwin`, a transition `i -> j+1` must
/// not land in `[i - tvwin, i)`: that step would be a backward step of METHOD section 9 (it
/// happens for `j = i - tvwin - 1`). Keyframes are chosen as in paper mode but only among
/// nodes that the previous waypoint reaches and that reach the end, since a forward path
/// cannot visit every node (a clip's first frame has no incoming edge). `Path::cost` is the
/// sum of the edge costs, jump costs included.
pub fn resequence(g: &Graph, e: &Embedding, s: &SequenceSettings) -> Result<Path, SequenceError> {
    s.check()?;
    if s.playback == Playback::MotionGraph {
        return Err(SequenceError::NeedsMotion);
    }
    check_inputs(g, e)?;
    let start = node_of(g, "start", s.start)?;
    let end = node_of(g, "end", s.end)?;
    let via = s.via.iter().map(|&f| node_of(g, "via", f)).collect::<Result<Vec<_>, _>>()?;

    let adjacency = match s.playback {
        Playback::Paper => paper_adjacency(g),
        Playback::Forward | Playback::MotionGraph => forward_adjacency(g, forward_tvwin(g)),
    };
    let forward = s.playback == Playback::Forward;
    let planner = Planner { g, e, adjacency: &adjacency, jump_cost: s.jump_cost, forward };
    let mut waypoints: Vec<usize> = std::iter::once(start).chain(via).chain([end]).collect();
    let mut legs = waypoints
        .windows(2)
        .map(|w| planner.shortest(w[0], w[1]))
        .collect::<Result<Vec<_>, _>>()?;

    if let Some(wanted) = s.min_frames {
        let n = g.nodes();
        // Distance from each node to its nearest waypoint; a waypoint itself is never chosen.
        let mut is_waypoint = vec![false; n];
        let mut nearest = vec![f64::INFINITY; n];
        for &w in &waypoints {
            planner.add_waypoint(w, &mut is_waypoint, &mut nearest);
        }
        // Forward mode: the nodes from which the end can be reached.
        let reaches_end = forward.then(|| planner.reachable(end, true));
        while path_len(&legs) < wanted {
            // Insert k just before the end: the last leg (prev -> end) becomes prev -> k -> end.
            let prev = waypoints[waypoints.len() - 2];
            let candidate: Vec<bool> = match &reaches_end {
                None => is_waypoint.iter().map(|w| !w).collect(),
                Some(to_end) => {
                    let from_prev = planner.reachable(prev, false);
                    (0..n).map(|a| !is_waypoint[a] && from_prev[a] && to_end[a]).collect()
                }
            };
            let Some(k) = farthest(&candidate, &nearest) else {
                let reached = path_len(&legs);
                return Err(if forward {
                    SequenceError::ForwardTooLong { wanted, reached }
                } else {
                    SequenceError::TooLong { wanted, reached, nodes: n }
                });
            };
            planner.add_waypoint(k, &mut is_waypoint, &mut nearest);
            let last = waypoints.len() - 1;
            waypoints.insert(last, k);
            legs.pop();
            legs.push(planner.shortest(prev, k)?);
            legs.push(planner.shortest(k, end)?);
        }
    }

    // Concatenate the legs without repeating the frame where two legs join.
    let mut nodes: Vec<usize> = vec![start];
    for leg in &legs {
        nodes.extend_from_slice(&leg[1..]);
    }
    let mut cost = 0.0;
    for w in nodes.windows(2) {
        cost += distance(e.point(w[0]), e.point(w[1]));
        if forward && !is_playback(g, w[0], w[1]) {
            cost += s.jump_cost;
        }
    }
    if !cost.is_finite() {
        return Err(SequenceError::InfiniteCost { jump_cost: s.jump_cost });
    }
    let frames: Vec<usize> = nodes.iter().map(|&a| g.frames[a]).collect();
    Ok(Path {
        jumps: count_jumps(&frames, &g.clip_starts),
        waypoints: waypoints.iter().map(|&a| g.frames[a]).collect(),
        frames,
        cost,
        total_frames: g.total_frames,
        notes: Vec::new(),
    })
}

/// Frames of the concatenated legs (each leg holds both its ends).
fn path_len(legs: &[Vec<usize>]) -> usize {
    1 + legs.iter().map(|l| l.len() - 1).sum::<usize>()
}

/// Steps that are not normal playback `i -> i+1`. A step from the last frame of one clip to
/// the first of the next (several clips as one frame set) is a jump too: it is not playback.
pub(crate) fn count_jumps(frames: &[usize], clip_starts: &[usize]) -> usize {
    frames
        .windows(2)
        .filter(|w| w[1] != w[0] + 1 || clip_starts.binary_search(&w[1]).is_ok())
        .count()
}

pub(crate) fn check_inputs(g: &Graph, e: &Embedding) -> Result<(), SequenceError> {
    let n = g.nodes();
    if e.nodes() != n {
        return Err(SequenceError::NodeCount { graph: n, embedding: e.nodes() });
    }
    if let Some(node) = (0..n).find(|&a| g.frames[a] != e.frames[a]) {
        return Err(SequenceError::NodeSets {
            node,
            graph: g.frames[node],
            embedding: e.frames[node],
        });
    }
    if e.dims == 0 || e.coords.len() != n.saturating_mul(e.dims) {
        return Err(SequenceError::EmbeddingShape {
            found: e.coords.len(),
            nodes: n,
            dims: e.dims,
        });
    }
    // The CSR invariants `Graph::edges` indexes by (checked on decode; re-checked here since
    // a Graph can also be built in memory).
    let csr_ok = g.row_offsets.len() == n + 1
        && g.row_offsets.first() == Some(&0)
        && g.row_offsets.windows(2).all(|w| w[0] <= w[1])
        && g.row_offsets.last() == Some(&g.neighbours.len())
        && g.weights.len() == g.neighbours.len()
        && g.neighbours.iter().all(|&b| (b as usize) < n);
    if !csr_ok {
        return Err(SequenceError::BadGraph("row offsets or neighbours are inconsistent".into()));
    }
    Ok(())
}

/// The node of a motion frame, or an error that says why the frame has none.
pub(crate) fn node_of(g: &Graph, what: &'static str, frame: usize) -> Result<usize, SequenceError> {
    if g.total_frames == 0 {
        return Err(SequenceError::NoFrames);
    }
    if frame >= g.total_frames {
        return Err(SequenceError::OutOfRange { what, frame, last: g.total_frames - 1 });
    }
    match g.node_of_frame(frame) {
        Some(a) => Ok(a),
        None if g.nodes() < g.total_frames => {
            Err(SequenceError::NotKept { what, frame, kept: g.nodes(), total: g.total_frames })
        }
        None => Err(SequenceError::NotInGraph { what, frame }),
    }
}

fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// True when node `b` holds the frame after node `a`'s in the same clip.
fn is_playback(g: &Graph, a: usize, b: usize) -> bool {
    let (fa, fb) = (g.frames[a], g.frames[b]);
    fb == fa + 1 && g.clip_starts.binary_search(&fb).is_err()
}

/// One directed edge of the search graph.
#[derive(Clone, Copy)]
struct Arc {
    to: usize,
    /// A forward-mode transition (pays the jump cost).
    transition: bool,
}

/// Paper mode: every graph edge, in the graph's own (increasing node) order.
fn paper_adjacency(g: &Graph) -> Vec<Vec<Arc>> {
    (0..g.nodes())
        .map(|a| g.edges(a).map(|(to, _)| Arc { to, transition: false }).collect())
        .collect()
}

/// Forward mode: `i -> i+1` inside a clip, and `i -> j+1` for each graph neighbour `j` of `i`
/// with `|j - i| > tvwin` whose next frame is in `j`'s clip and kept, unless `j+1` falls in
/// `[i - tvwin, i)` (a local reversal). Arcs are sorted by target node.
fn forward_adjacency(g: &Graph, tvwin: usize) -> Vec<Vec<Arc>> {
    let n = g.nodes();
    let next = |a: usize| -> Option<usize> {
        let f = g.frames[a] + 1;
        if f >= g.total_frames || g.clip_starts.binary_search(&f).is_ok() {
            return None;
        }
        g.node_of_frame(f)
    };
    (0..n)
        .map(|a| {
            let fi = g.frames[a];
            let mut arcs: Vec<Arc> = Vec::new();
            if let Some(b) = next(a) {
                arcs.push(Arc { to: b, transition: false });
            }
            for (j, _) in g.edges(a) {
                if g.frames[j].abs_diff(fi) <= tvwin {
                    continue;
                }
                let Some(b) = next(j) else { continue };
                let fb = g.frames[b];
                if fb < fi && fb + tvwin >= fi {
                    continue;
                }
                arcs.push(Arc { to: b, transition: true });
            }
            arcs.sort_by_key(|arc| arc.to);
            arcs.dedup_by_key(|arc| arc.to);
            arcs
        })
        .collect()
}

/// The node with the largest distance to its nearest waypoint among the candidates (ties:
/// the lowest index).
fn farthest(candidate: &[bool], nearest: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (a, &d) in nearest.iter().enumerate() {
        if candidate[a] && best.is_none_or(|b| d > nearest[b]) {
            best = Some(a);
        }
    }
    best
}

struct Planner<'a> {
    g: &'a Graph,
    e: &'a Embedding,
    adjacency: &'a [Vec<Arc>],
    jump_cost: f64,
    forward: bool,
}

/// A heap entry: the smallest cost pops first, ties by the lower node.
#[derive(PartialEq)]
struct Entry {
    cost: f64,
    node: usize,
}
impl Eq for Entry {}
impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.cost.total_cmp(&self.cost).then_with(|| other.node.cmp(&self.node))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl Planner<'_> {
    /// Nodes reachable from `from` along the arcs (`reverse`: the nodes that reach `from`).
    fn reachable(&self, from: usize, reverse: bool) -> Vec<bool> {
        let n = self.adjacency.len();
        let mut incoming: Vec<Vec<usize>> = Vec::new();
        if reverse {
            incoming = vec![Vec::new(); n];
            for (a, arcs) in self.adjacency.iter().enumerate() {
                for arc in arcs {
                    incoming[arc.to].push(a);
                }
            }
        }
        let mut seen = vec![false; n];
        seen[from] = true;
        let mut stack = vec![from];
        while let Some(u) = stack.pop() {
            let next: Vec<usize> = if reverse {
                incoming[u].clone()
            } else {
                self.adjacency[u].iter().map(|arc| arc.to).collect()
            };
            for v in next {
                if !seen[v] {
                    seen[v] = true;
                    stack.push(v);
                }
            }
        }
        seen
    }

    fn add_waypoint(&self, w: usize, is_waypoint: &mut [bool], nearest: &mut [f64]) {
        is_waypoint[w] = true;
        let pw = self.e.point(w);
        for (a, d) in nearest.iter_mut().enumerate() {
            *d = d.min(distance(self.e.point(a), pw));
        }
    }

    /// The least-cost node path `from ..= to` (Dijkstra, edge cost = embedding distance, plus
    /// the jump cost on a forward transition).
    /// On an exactly equal tentative cost the lower-indexed predecessor is kept, so among
    /// equal-cost paths the one through lower-indexed predecessors wins.
    fn shortest(&self, from: usize, to: usize) -> Result<Vec<usize>, SequenceError> {
        if from == to {
            return Ok(vec![from]);
        }
        let n = self.g.nodes();
        let mut dist = vec![f64::INFINITY; n];
        let mut pred = vec![usize::MAX; n];
        let mut done = vec![false; n];
        let mut heap = BinaryHeap::new();
        dist[from] = 0.0;
        heap.push(Entry { cost: 0.0, node: from });
        while let Some(Entry { cost, node: u }) = heap.pop() {
            if done[u] || cost > dist[u] {
                continue;
            }
            done[u] = true;
            if u == to {
                break;
            }
            let pu = self.e.point(u);
            for &Arc { to: v, transition } in &self.adjacency[u] {
                if done[v] {
                    continue;
                }
                let step = distance(pu, self.e.point(v));
                let c = if transition { cost + (step + self.jump_cost) } else { cost + step };
                if c < dist[v] {
                    dist[v] = c;
                    pred[v] = u;
                    heap.push(Entry { cost: c, node: v });
                } else if c == dist[v] && u < pred[v] {
                    pred[v] = u;
                }
            }
        }
        if !done[to] {
            let (from, to) = (self.g.frames[from], self.g.frames[to]);
            return Err(if self.forward {
                SequenceError::ForwardUnreachable { from, to }
            } else {
                SequenceError::Unreachable { from, to }
            });
        }
        let mut path = vec![to];
        let mut at = to;
        while at != from {
            at = pred[at];
            path.push(at);
        }
        path.reverse();
        Ok(path)
    }
}

#[cfg(test)]
mod tests;
