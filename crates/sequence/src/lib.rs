//! Re-sequencing: shortest paths through the embedding from a start to an end frame.
//!
//! METHOD section 7, paper mode. Dijkstra over the stage-4 graph's edges, each edge costing
//! the Euclidean distance of its two nodes in the embedding (not the graph weight). The path
//! visits `start`, each `via` frame in order, then `end`; when it is shorter than
//! `min_frames`, keyframes are added as further waypoints (see [`resequence`]).

use reseq_artifacts::{ArtifactKind, Embedding, Graph, Header, Path};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct SequenceSettings {
    /// First frame of the path (a motion frame number).
    pub start: usize,
    /// Last frame of the path (a motion frame number).
    pub end: usize,
    /// The least number of frames the path must have; keyframes are added to reach it.
    pub min_frames: Option<usize>,
    /// Frames the path must visit, in order, between `start` and `end`.
    pub via: Vec<usize>,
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
    #[error("the path cost is not finite (embedding coordinates too large)")]
    InfiniteCost,
}

/// The artifact header for a path made with `settings`.
pub fn header(settings: &SequenceSettings) -> Header {
    let min_frames = match settings.min_frames {
        Some(m) => m.to_string(),
        None => "none".to_owned(),
    };
    let via: Vec<String> = settings.via.iter().map(|v| v.to_string()).collect();
    Header::new(ArtifactKind::Path, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .setting("start", settings.start)
        .setting("end", settings.end)
        .setting("min_frames", min_frames)
        .setting("via", via.join(","))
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
pub fn resequence(g: &Graph, e: &Embedding, s: &SequenceSettings) -> Result<Path, SequenceError> {
    check_inputs(g, e)?;
    let start = node_of(g, "start", s.start)?;
    let end = node_of(g, "end", s.end)?;
    let via = s.via.iter().map(|&f| node_of(g, "via", f)).collect::<Result<Vec<_>, _>>()?;

    let planner = Planner { g, e };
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
        while path_len(&legs) < wanted {
            let Some(k) = farthest(&is_waypoint, &nearest) else {
                return Err(SequenceError::TooLong { wanted, reached: path_len(&legs), nodes: n });
            };
            planner.add_waypoint(k, &mut is_waypoint, &mut nearest);
            // Insert k just before the end: the last leg (prev -> end) becomes prev -> k -> end.
            let prev = waypoints[waypoints.len() - 2];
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
    }
    if !cost.is_finite() {
        return Err(SequenceError::InfiniteCost);
    }
    let frames: Vec<usize> = nodes.iter().map(|&a| g.frames[a]).collect();
    Ok(Path {
        jumps: count_jumps(&frames, &g.clip_starts),
        waypoints: waypoints.iter().map(|&a| g.frames[a]).collect(),
        frames,
        cost,
        total_frames: g.total_frames,
    })
}

/// Frames of the concatenated legs (each leg holds both its ends).
fn path_len(legs: &[Vec<usize>]) -> usize {
    1 + legs.iter().map(|l| l.len() - 1).sum::<usize>()
}

/// Steps that are not normal playback `i -> i+1`. A step from the last frame of one clip to
/// the first of the next (several clips as one frame set) is a jump too: it is not playback.
fn count_jumps(frames: &[usize], clip_starts: &[usize]) -> usize {
    frames
        .windows(2)
        .filter(|w| w[1] != w[0] + 1 || clip_starts.binary_search(&w[1]).is_ok())
        .count()
}

fn check_inputs(g: &Graph, e: &Embedding) -> Result<(), SequenceError> {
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
fn node_of(g: &Graph, what: &'static str, frame: usize) -> Result<usize, SequenceError> {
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

/// The node with the largest distance to its nearest waypoint (ties: the lowest index).
fn farthest(is_waypoint: &[bool], nearest: &[f64]) -> Option<usize> {
    let mut best: Option<usize> = None;
    for (a, &d) in nearest.iter().enumerate() {
        if !is_waypoint[a] && best.is_none_or(|b| d > nearest[b]) {
            best = Some(a);
        }
    }
    best
}

struct Planner<'a> {
    g: &'a Graph,
    e: &'a Embedding,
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
    fn add_waypoint(&self, w: usize, is_waypoint: &mut [bool], nearest: &mut [f64]) {
        is_waypoint[w] = true;
        let pw = self.e.point(w);
        for (a, d) in nearest.iter_mut().enumerate() {
            *d = d.min(distance(self.e.point(a), pw));
        }
    }

    /// The least-cost node path `from ..= to` (Dijkstra, edge cost = embedding distance).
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
            for (v, _) in self.g.edges(u) {
                if done[v] {
                    continue;
                }
                let c = cost + distance(pu, self.e.point(v));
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
            return Err(SequenceError::Unreachable {
                from: self.g.frames[from],
                to: self.g.frames[to],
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
