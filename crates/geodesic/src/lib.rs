//! Shortest paths over a neighbourhood graph (METHOD section 5, and the landmark geodesics
//! of section 6).
//!
//! Dijkstra from every node (or from `L` landmarks) over the graph's CSR rows with a binary
//! heap, sources in parallel. Each source's row is computed serially into its own slice of
//! the output, so the result does not depend on the number of threads.
//!
//! Landmarks (de Silva & Tenenbaum's max-min choice): the first landmark is the node farthest
//! from node 0 (a node on the rim of the data, rather than the arbitrary first frame), each
//! next one the node farthest from every landmark chosen so far (ties: the lowest index).
//! The choice needs each landmark's row before the next can be chosen, so it runs one
//! Dijkstra after another; the output is `L x n`, `O(nL)` memory instead of `O(n^2)`.

use rayon::prelude::*;
use reseq_artifacts::{ArtifactKind, Geodesics, Graph, Header, Payload};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// The geodesic stage's one setting: all pairs (the default) or `L` landmark rows.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct GeodesicSettings {
    /// `Some(L)`: only the geodesics from `L` max-min landmarks (`L x n`), for Landmark MDS.
    pub landmarks: Option<usize>,
}

/// The header of a geodesics artifact, recording the algorithm. The landmark setting is
/// recorded only when set, so all-pairs headers (and digests) are what they always were.
pub fn header(settings: &GeodesicSettings) -> Header {
    let h = Header::new(ArtifactKind::Geodesics, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .setting("algorithm", "dijkstra-binary-heap")
        .setting("symmetrise", "min");
    match settings.landmarks {
        Some(l) => {
            h.setting("landmarks", l).setting("landmark_choice", "maxmin-from-farthest-of-0")
        }
        None => h,
    }
}

/// The stage: all pairs, or the landmark rows when `settings.landmarks` is set.
pub fn geodesics(g: &Graph, settings: &GeodesicSettings) -> Result<Geodesics, GeodesicError> {
    match settings.landmarks {
        None => all_pairs(g),
        Some(l) => landmarks(g, l),
    }
}

#[derive(Debug, thiserror::Error)]
pub enum GeodesicError {
    #[error("invalid graph: {0}")]
    InvalidGraph(String),
    #[error("the graph has no nodes")]
    Empty,
    #[error(
        "the graph is disconnected: node {to} (frame {to_frame}) cannot be reached from node \
         {from} (frame {from_frame}); rebuild the graph with a larger --k or with --keep-largest"
    )]
    Disconnected { from: usize, to: usize, from_frame: usize, to_frame: usize },
    #[error("--landmarks {landmarks} is out of range: it must be from 1 to the {nodes} nodes")]
    LandmarksOutOfRange { landmarks: usize, nodes: usize },
}

/// An upper bound of the bytes the geodesic stage allocates for `n` nodes (`landmarks`: L
/// sources, or None for all pairs) on `threads` worker threads: the `L x n` (or `n x n`)
/// result, the landmark search's rows, and per thread a Dijkstra heap (at most one entry
/// per edge; a node has fewer than n of them, counted as 4 per node, 16 bytes each). The
/// CLI checks it against `--max-memory` before the stage starts; the graph itself is loaded.
pub fn peak_bytes(n: usize, landmarks: Option<usize>, threads: usize) -> u128 {
    use reseq_artifacts::memory::matrix_bytes;
    let heap = threads.max(1) as u128 * n as u128 * 4 * 16;
    match landmarks {
        None => matrix_bytes(n, n) + heap,
        Some(l) => matrix_bytes(l.min(n), n) + matrix_bytes(3, n) + heap,
    }
}

/// Shortest-path distances between all pairs of nodes of `g`: dense, zero diagonal, exactly
/// symmetric (`G_ij = min(G_ij, G_ji)`), indexed by node, with `g.frames` as its frame map.
pub fn all_pairs(g: &Graph) -> Result<Geodesics, GeodesicError> {
    check(g)?;
    let n = g.nodes();
    let size = n
        .checked_mul(n)
        .ok_or_else(|| GeodesicError::InvalidGraph(format!("{n} nodes is too many")))?;
    let mut values = vec![f64::INFINITY; size];
    values.par_chunks_mut(n).enumerate().for_each_init(BinaryHeap::new, |heap, (src, row)| {
        dijkstra(g, src, row, heap);
    });
    // Serial scan, so the reported pair is the first in row-major order, whatever the threads.
    if let Some(e) = values.iter().position(|v| v.is_infinite()) {
        let (from, to) = (e / n, e % n);
        return Err(GeodesicError::Disconnected {
            from,
            to,
            from_frame: g.frames[from],
            to_frame: g.frames[to],
        });
    }
    // Two runs can differ in the last bit (different summation orders along equal paths).
    symmetrise_min(&mut values, n);
    Ok(Geodesics { frames: g.frames.clone(), values, sources: None })
}

/// Sets `G_ij = G_ji = min(G_ij, G_ji)`, in square tiles: a plain row-by-row pass reads the
/// transposed entry one cache line per value, which made this pass cost as much as all the
/// Dijkstra runs on a 3000-node graph (bench/micro.md).
fn symmetrise_min(values: &mut [f64], n: usize) {
    const TILE: usize = 64;
    for bi in (0..n).step_by(TILE) {
        for bj in (bi..n).step_by(TILE) {
            for i in bi..(bi + TILE).min(n) {
                for j in bj.max(i + 1)..(bj + TILE).min(n) {
                    let m = values[i * n + j].min(values[j * n + i]);
                    values[i * n + j] = m;
                    values[j * n + i] = m;
                }
            }
        }
    }
}

/// Geodesics from `count` max-min landmarks: row `i` holds the distances from node
/// `sources[i]` to every node (`count x n`), with `sources` in the order they were chosen.
///
/// The landmark block is made exactly symmetric, `G[i][s_j] = G[j][s_i] = min of the two`,
/// which is what Landmark MDS needs of it; the other entries are Dijkstra's values.
pub fn landmarks(g: &Graph, count: usize) -> Result<Geodesics, GeodesicError> {
    check(g)?;
    let n = g.nodes();
    if count == 0 || count > n {
        return Err(GeodesicError::LandmarksOutOfRange { landmarks: count, nodes: n });
    }
    let size = n
        .checked_mul(count)
        .ok_or_else(|| GeodesicError::InvalidGraph(format!("{count} x {n} is too many")))?;
    let mut heap = BinaryHeap::new();
    let disconnected = |from: usize, row: &[f64]| {
        row.iter().position(|v| v.is_infinite()).map(|to| GeodesicError::Disconnected {
            from,
            to,
            from_frame: g.frames[from],
            to_frame: g.frames[to],
        })
    };
    // From node 0 only to find the first landmark: the farthest node (lowest index on ties).
    let mut row0 = vec![f64::INFINITY; n];
    dijkstra(g, 0, &mut row0, &mut heap);
    if let Some(e) = disconnected(0, &row0) {
        return Err(e);
    }
    let mut next = farthest(&row0);
    drop(row0);

    let mut values = vec![f64::INFINITY; size];
    // Distance of every node to its nearest chosen landmark.
    let mut nearest = vec![f64::INFINITY; n];
    let mut sources = Vec::with_capacity(count);
    for i in 0..count {
        let src = next;
        let row = &mut values[i * n..(i + 1) * n];
        dijkstra(g, src, row, &mut heap);
        if let Some(e) = disconnected(src, row) {
            return Err(e);
        }
        for (m, &v) in nearest.iter_mut().zip(row.iter()) {
            *m = m.min(v);
        }
        sources.push(src);
        // Chosen landmarks are at distance 0 of the set; when every node is (all distances
        // 0, or count = n) take the lowest-index node not yet chosen, so sources stay distinct.
        next = farthest(&nearest);
        if nearest[next] == 0.0 {
            let mut chosen = vec![false; n];
            for &s in &sources {
                chosen[s] = true;
            }
            next = chosen.iter().position(|c| !c).unwrap_or(0);
        }
    }
    for i in 0..count {
        for j in i + 1..count {
            let (a, b) = (i * n + sources[j], j * n + sources[i]);
            let m = values[a].min(values[b]);
            values[a] = m;
            values[b] = m;
        }
    }
    Ok(Geodesics { frames: g.frames.clone(), values, sources: Some(sources) })
}

/// The index of the largest value, the lowest index on ties.
fn farthest(d: &[f64]) -> usize {
    let mut best = 0;
    for (i, &v) in d.iter().enumerate() {
        if v > d[best] {
            best = i;
        }
    }
    best
}

/// The artifact is untrusted: beyond `Payload::validate` (shapes, finite non-negative
/// weights), require what the graph stage promises and Dijkstra on an undirected graph
/// relies on: sorted rows and every edge mirrored with the same weight.
fn check(g: &Graph) -> Result<(), GeodesicError> {
    g.validate().map_err(GeodesicError::InvalidGraph)?;
    let n = g.nodes();
    if n == 0 {
        return Err(GeodesicError::Empty);
    }
    for a in 0..n {
        let row = &g.neighbours[g.row_offsets[a]..g.row_offsets[a + 1]];
        if row.windows(2).any(|w| w[0] >= w[1]) {
            return Err(GeodesicError::InvalidGraph(format!(
                "the neighbours of node {a} are not in increasing order"
            )));
        }
        for (b, w) in g.edges(a) {
            let back = &g.neighbours[g.row_offsets[b]..g.row_offsets[b + 1]];
            let mirrored = back
                .binary_search(&(a as u32))
                .is_ok_and(|p| g.weights[g.row_offsets[b] + p].to_bits() == w.to_bits());
            if !mirrored {
                return Err(GeodesicError::InvalidGraph(format!(
                    "edge {a} -> {b} (weight {w}) has no matching edge {b} -> {a} of the same weight"
                )));
            }
        }
    }
    Ok(())
}

/// A heap entry ordered so that `BinaryHeap` (a max-heap) pops the smallest distance first,
/// ties by lower node: a total order, so the pop sequence is fully determined.
#[derive(Debug, Clone, Copy)]
struct Entry {
    dist: f64,
    node: u32,
}

impl Ord for Entry {
    fn cmp(&self, other: &Self) -> Ordering {
        other.dist.total_cmp(&self.dist).then_with(|| other.node.cmp(&self.node))
    }
}

impl PartialOrd for Entry {
    fn partial_cmp(&self, other: &Self) -> Option<Ordering> {
        Some(self.cmp(other))
    }
}

impl PartialEq for Entry {
    fn eq(&self, other: &Self) -> bool {
        self.cmp(other) == Ordering::Equal
    }
}

impl Eq for Entry {}

/// Single-source shortest paths from `src` into `dist` (length n, filled with infinity).
fn dijkstra(g: &Graph, src: usize, dist: &mut [f64], heap: &mut BinaryHeap<Entry>) {
    heap.clear();
    dist[src] = 0.0;
    heap.push(Entry { dist: 0.0, node: src as u32 });
    while let Some(Entry { dist: d, node }) = heap.pop() {
        let a = node as usize;
        if d > dist[a] {
            continue; // a stale entry: `a` was settled at a smaller distance
        }
        for (b, w) in g.edges(a) {
            // Strict improvement only; a zero-weight edge reaches b at the same distance.
            let nd = d + w;
            if nd < dist[b] {
                dist[b] = nd;
                heap.push(Entry { dist: nd, node: b as u32 });
            }
        }
    }
}

#[cfg(test)]
mod tests;
