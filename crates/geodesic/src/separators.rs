//! All pairs through small separators ("hubs"): a Dijkstra from every node, but most of them
//! stop at the edge of their own small region and borrow the rest of their row from the
//! full rows of the hubs around it.
//!
//! The graph is cut into Voronoi cells around max-min centres; a node with a neighbour in a
//! cell of higher index is a hub, so every edge between two cells has a hub at one end and
//! the hubs separate the cells. Each hub gets a full Dijkstra row (in `f64`). Every other
//! node `s` runs a Dijkstra that does not expand hubs: it settles its cell and stops at the
//! hubs `h` around it, with `a_h` the shortest distance to `h` over paths whose inner nodes
//! are not hubs. Then, for every `t`,
//!
//! `d(s, t) = min(a_t, min_h a_h + d(h, t))`,
//!
//! because a shortest path from `s` either has no hub before `t` (its length is at least
//! `a_t`) or has a first hub `h`, before which it is hub-free (at least `a_h`) and after which
//! it is a path from `h` (at least `d(h, t)`); and every term is the length of a real path.
//! A hub `h` is dropped when another one, `h'`, has `a_h' + d(h', h) <= a_h`: by the triangle
//! inequality `h'` then gives every `t` as short a path. On the 11,717-node library graph of
//! issue 12, 59 cells make 4% of the nodes hubs (471), a non-hub explores 325 nodes and keeps
//! 15 of the 23 hubs it reaches, so its row costs 15 vectorised passes of `min(x, a + y)`
//! instead of a Dijkstra over the whole graph; and only over the targets after it, the pair's
//! lower node computing each pair.
//!
//! The sums are real `f64` path sums, but added in another order than Dijkstra's own
//! left-to-right sum along the path (`a_h` from `s`, then `d(h, t)` from `h`), so an entry
//! can differ from [`super::all_pairs`]'s by a few units in the last place of the `f64`
//! (about 1e-15 relative) before it is rounded to `f32`.

use super::{dijkstra, entry, Csr, Queue, ABSENT};
use rayon::prelude::*;

/// How the graph is cut: nodes per Voronoi cell, and the most hubs worth having.
#[derive(Debug, Clone, Copy)]
pub(super) struct Partition {
    /// More nodes per cell make fewer hubs (fewer full Dijkstra rows) but longer local
    /// searches and more hubs' rows to borrow per node. On the 11,717-node library graph
    /// 100, 150, 200 and 300 took 0.85, 0.71, 0.71 and 0.73 s (one run each, in that order).
    pub nodes_per_cell: usize,
    /// At most `nodes / max_hub_share` hubs: beyond that the graph has no small separators
    /// (a dense or expander-like graph) and a Dijkstra from every node is as cheap; it also
    /// bounds the hubs' `f64` rows to `n^2` bytes, a quarter of [`super::peak_bytes`]'s
    /// `n x n` f64 matrix, which the `f32` result uses only half of.
    pub max_hub_share: usize,
}

impl Partition {
    pub const DEFAULT: Partition = Partition { nodes_per_cell: 200, max_hub_share: 8 };
}

/// Targets per block of the row assembly: the block of the row being built stays in L1
/// while every kept hub's row streams past it.
const ASSEMBLY_BLOCK: usize = 2048;

/// The graph's hubs: `hubs[i]` is a node, `slot[node]` its index in `hubs` or `ABSENT`.
pub(super) struct Hubs {
    pub hubs: Vec<u32>,
    pub slot: Vec<u32>,
}

/// The Voronoi cells of `cells` max-min centres (the first the node farthest from node 0,
/// `row0` its row; each next one the node farthest from every centre so far, the lowest
/// index on ties), grown one centre at a time by a Dijkstra that only enters nodes it brings
/// nearer. Returns each node's cell.
fn voronoi(g: &Csr, row0: &[f64], cells: usize, queue: &mut Queue) -> Vec<u32> {
    let n = g.nodes();
    let mut nearest = vec![f64::INFINITY; n];
    let mut cell = vec![0u32; n];
    let mut centre = super::farthest(row0);
    for c in 0..cells.min(n) as u32 {
        queue.heap.clear();
        nearest[centre] = 0.0;
        cell[centre] = c;
        queue.push_or_decrease(centre as u32, entry(0.0, centre as u32));
        while let Some(key) = queue.pop() {
            let a = key as u32 as usize;
            let d = nearest[a];
            let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
            for (&b, &w) in g.targets[lo..hi].iter().zip(&g.weights[lo..hi]) {
                let nd = d + w;
                if nd < nearest[b as usize] {
                    nearest[b as usize] = nd;
                    cell[b as usize] = c;
                    queue.push_or_decrease(b, entry(nd, b));
                }
            }
        }
        centre = super::farthest(&nearest);
        if nearest[centre] == 0.0 {
            break;
        }
    }
    cell
}

/// The hubs of the cells around the max-min centres, or `None` when there would be too many
/// to pay off (see [`Partition::max_hub_share`]).
pub(super) fn hubs(g: &Csr, row0: &[f64], queue: &mut Queue, p: Partition) -> Option<Hubs> {
    let n = g.nodes();
    let cells = n.div_ceil(p.nodes_per_cell.max(1));
    if cells < 2 {
        return None;
    }
    let cell = voronoi(g, row0, cells, queue);
    let mut slot = vec![ABSENT; n];
    let mut hubs = Vec::new();
    for a in 0..n {
        let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
        if g.targets[lo..hi].iter().any(|&b| cell[b as usize] > cell[a]) {
            slot[a] = hubs.len() as u32;
            hubs.push(a as u32);
        }
    }
    (hubs.len() * p.max_hub_share <= n).then_some(Hubs { hubs, slot })
}

/// A non-hub's scratch: its local distances, the hubs it reached, and the kept ones.
pub(super) struct Scratch {
    pub queue: Queue,
    local: Vec<f64>,
    row: Vec<f64>,
    touched: Vec<u32>,
    reached: Vec<(f64, u32)>,
    kept: Vec<(f64, usize)>,
}

impl Scratch {
    pub fn new(n: usize) -> Scratch {
        Scratch {
            queue: Queue::new(n),
            local: vec![f64::INFINITY; n],
            row: vec![0.0; n],
            touched: Vec::new(),
            reached: Vec::new(),
            kept: Vec::new(),
        }
    }
}

/// The full `f64` rows of the hubs, `hubs.len() x n`, one Dijkstra each, in parallel.
pub(super) fn hub_rows(g: &Csr, hubs: &Hubs) -> Vec<f64> {
    let n = g.nodes();
    let mut rows = vec![f64::INFINITY; hubs.hubs.len() * n];
    rows.par_chunks_mut(n)
        .zip(&hubs.hubs)
        .for_each_init(|| Queue::new(n), |queue, (row, &h)| dijkstra(g, h as usize, row, queue));
    rows
}

/// Row `src` (not a hub) into `out` as `f32`: the local Dijkstra that stops at hubs, then
/// the minimum over the kept hubs' rows.
pub(super) fn row(
    g: &Csr,
    hubs: &Hubs,
    rows: &[f64],
    src: usize,
    out: &mut [f32],
    s: &mut Scratch,
) {
    let n = g.nodes();
    let Scratch { queue, local, row, touched, reached, kept } = s;
    queue.heap.clear();
    local[src] = 0.0;
    queue.push_or_decrease(src as u32, entry(0.0, src as u32));
    touched.clear();
    touched.push(src as u32);
    while let Some(key) = queue.pop() {
        let a = key as u32 as usize;
        if hubs.slot[a] != ABSENT {
            continue;
        }
        let d = local[a];
        let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
        for (&b, &w) in g.targets[lo..hi].iter().zip(&g.weights[lo..hi]) {
            let nd = d + w;
            if nd < local[b as usize] {
                if local[b as usize] == f64::INFINITY {
                    touched.push(b);
                }
                local[b as usize] = nd;
                queue.push_or_decrease(b, entry(nd, b));
            }
        }
    }
    // The hubs reached, nearest first (the final distances: a hub can be popped, improved
    // within its queue bucket, and popped again).
    reached.clear();
    reached.extend(
        touched
            .iter()
            .filter(|&&t| hubs.slot[t as usize] != ABSENT)
            .map(|&t| (local[t as usize], t)),
    );
    reached.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    kept.clear();
    for &(a, h) in reached.iter() {
        let dominated = kept.iter().any(|&(b, k)| b + rows[k * n + h as usize] <= a);
        if !dominated {
            kept.push((a, hubs.slot[h as usize] as usize));
        }
    }
    // Only the targets from `src` on: the entries before it come from the rows of the
    // targets (each pair's lower node computes it), through the symmetrisation's `min`.
    row[src..].copy_from_slice(&local[src..]);
    for block in (src..n).step_by(ASSEMBLY_BLOCK) {
        let end = (block + ASSEMBLY_BLOCK).min(n);
        let best = &mut row[block..end];
        for &(a, k) in kept.iter() {
            let from = &rows[k * n + block..k * n + end];
            for (b, &d) in best.iter_mut().zip(from) {
                let v = a + d;
                *b = if v < *b { v } else { *b };
            }
        }
    }
    out[..src].fill(f32::INFINITY);
    for (o, &v) in out[src..].iter_mut().zip(&row[src..]) {
        *o = v as f32;
    }
    for &t in touched.iter() {
        local[t as usize] = f64::INFINITY;
    }
}
