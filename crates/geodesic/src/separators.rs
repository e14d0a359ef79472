//! All pairs through small separators ("hubs"): a Dijkstra from every node, but most of them
//! stop at the edge of their own small region and borrow the rest of their row from the
//! full rows of the hubs around it.
//!
//! The graph is cut into Voronoi cells around max-min centres; a node with a neighbour in a
//! cell of higher index is a hub, so every edge between two cells has a hub at one end and
//! the hubs separate the cells. Each hub gets a full `f64` row. Every other node `s` runs a
//! Dijkstra that does not expand hubs: it settles its cell and stops at the hubs `h` around
//! it, with `a_h` the shortest distance to `h` over paths whose inner nodes are not hubs.
//! Then, for every `t`,
//!
//! `d(s, t) = min(a_t, min_h a_h + d(h, t))`,
//!
//! because a shortest path from `s` either has no hub before `t` (its length is at least
//! `a_t`) or has a first hub `h`, before which it is hub-free (at least `a_h`) and after which
//! it is a path from `h` (at least `d(h, t)`); and every term is the length of a real path.
//! A hub `h` is dropped when another one, `h'`, has `a_h' + d(h', h) <= a_h`: by the triangle
//! inequality `h'` then gives every `t` as short a path.
//!
//! Two levels: the hubs of cells [`COARSENING`] times larger get a Dijkstra over the whole
//! graph; the hubs of the fine cells get their full rows the same way as any other node,
//! from the coarse hubs' rows. On the 11,717-node library graph of issue 12: 37 coarse and
//! 471 fine hubs (59 fine cells of 200 nodes); a non-hub explores 325 nodes and keeps 15 of
//! the 23 hubs it reaches, so its row costs 15 vectorised passes of `min(x, a + y)` instead
//! of a Dijkstra over the whole graph, and only over the targets after it, the pair's lower
//! node computing each pair. The two levels took 0.88 of one level's time there.
//!
//! The sums are real `f64` path sums, but added in another order than Dijkstra's own
//! left-to-right sum along the path (`a_h` from `s`, then `d(h, t)` from `h`), so an entry
//! can differ from [`super::all_pairs`]'s by a few units in the last place of the `f64`
//! (about 1e-15 relative) before it is rounded to `f32`.

use super::{dijkstra, search, Csr, Queue, ABSENT};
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

/// The coarse cells are this many times the fine ones: only the coarse cells' hubs get a
/// Dijkstra over the whole graph, the fine cells' hubs borrow from them as any other node does.
const COARSENING: usize = 8;

/// Targets per block of the row assembly: the block of the row being built stays in L1
/// while every kept hub's row streams past it.
const ASSEMBLY_BLOCK: usize = 2048;

/// The graph's hubs: `hubs[i]` is a node, `slot[node]` its index in `hubs` or `ABSENT`. The
/// first `coarse` are the hubs of the coarse cells (full Dijkstra rows), the others those of
/// the fine cells only (rows borrowed from the coarse hubs').
pub(super) struct Hubs {
    pub hubs: Vec<u32>,
    pub slot: Vec<u32>,
    pub coarse: usize,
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
        cell[centre] = c;
        search(g, centre, &mut nearest, queue, |_| true, |b, _| cell[b as usize] = c);
        centre = super::farthest(&nearest);
        if nearest[centre] == 0.0 {
            break;
        }
    }
    cell
}

/// Whether each node is a hub of `cells` Voronoi cells: it has a neighbour in a higher cell,
/// so every edge between two cells has a hub at one end. None for fewer than two cells.
fn separator(g: &Csr, row0: &[f64], cells: usize, queue: &mut Queue) -> Option<Vec<bool>> {
    if cells < 2 {
        return None;
    }
    let cell = voronoi(g, row0, cells, queue);
    let hub = (0..g.nodes())
        .map(|a| {
            let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
            g.targets[lo..hi].iter().any(|&b| cell[b as usize] > cell[a])
        })
        .collect();
    Some(hub)
}

/// The hubs of the fine and coarse cells, or `None` when there would be too many to pay off
/// (see [`Partition::max_hub_share`]).
pub(super) fn hubs(g: &Csr, row0: &[f64], queue: &mut Queue, p: Partition) -> Option<Hubs> {
    let n = g.nodes();
    let per_cell = p.nodes_per_cell.max(1);
    let fine = separator(g, row0, n.div_ceil(per_cell), queue)?;
    // Without two coarse cells, every hub is a coarse one.
    let coarse = separator(g, row0, n.div_ceil(per_cell.saturating_mul(COARSENING)), queue)
        .unwrap_or_else(|| fine.clone());
    let mut slot = vec![ABSENT; n];
    let mut hubs = Vec::new();
    for (a, _) in coarse.iter().enumerate().filter(|(_, &c)| c) {
        slot[a] = hubs.len() as u32;
        hubs.push(a as u32);
    }
    let coarse_count = hubs.len();
    for a in 0..n {
        if fine[a] && slot[a] == ABSENT {
            slot[a] = hubs.len() as u32;
            hubs.push(a as u32);
        }
    }
    (hubs.len() * p.max_hub_share <= n).then_some(Hubs { hubs, slot, coarse: coarse_count })
}

/// One node's search: its local distances, the nodes touched, the hubs reached and kept.
pub(super) struct Search {
    queue: Queue,
    local: Vec<f64>,
    touched: Vec<u32>,
    reached: Vec<(f64, u32)>,
    kept: Vec<(f64, usize)>,
}

impl Search {
    pub fn new(n: usize) -> Search {
        Search {
            queue: Queue::new(n),
            local: vec![f64::INFINITY; n],
            touched: Vec::new(),
            reached: Vec::new(),
            kept: Vec::new(),
        }
    }
}

/// A non-hub's scratch: its search and its `f64` row.
pub(super) struct Scratch {
    search: Search,
    row: Vec<f64>,
}

impl Scratch {
    pub fn new(n: usize) -> Scratch {
        Scratch { search: Search::new(n), row: vec![0.0; n] }
    }
}

/// The full `f64` rows of the hubs, `hubs.len() x n`: a Dijkstra over the whole graph from
/// each coarse hub, then each fine hub's borrowed from those (all targets: other rows borrow
/// from it), in parallel.
pub(super) fn hub_rows(g: &Csr, hubs: &Hubs) -> Vec<f64> {
    let n = g.nodes();
    let mut rows = vec![f64::INFINITY; hubs.hubs.len() * n];
    let (coarse, fine) = rows.split_at_mut(hubs.coarse * n);
    coarse
        .par_chunks_mut(n)
        .zip(&hubs.hubs)
        .for_each_init(|| Queue::new(n), |queue, (row, &h)| dijkstra(g, h as usize, row, queue));
    let coarse: &[f64] = coarse;
    fine.par_chunks_mut(n).zip(&hubs.hubs[hubs.coarse..]).for_each_init(
        || Search::new(n),
        |search, (row, &h)| {
            borrow(g, &hubs.slot, hubs.coarse as u32, coarse, h as usize, 0, row, search);
        },
    );
    rows
}

/// Row `src` (not a hub) into `out` as `f32`, from `src` on (the entries before it come from
/// the rows of the targets, each pair's lower node computing it, through the
/// symmetrisation's `min`; they are left infinite).
pub(super) fn row(
    g: &Csr,
    hubs: &Hubs,
    rows: &[f64],
    src: usize,
    out: &mut [f32],
    s: &mut Scratch,
) {
    let limit = hubs.hubs.len() as u32;
    borrow(g, &hubs.slot, limit, rows, src, src, &mut s.row, &mut s.search);
    out[..src].fill(f32::INFINITY);
    for (o, &v) in out[src..].iter_mut().zip(&s.row[src..]) {
        *o = v as f32;
    }
}

/// The whole `f64` row of `src` (a hub's is its row in `rows`), for the landmark rows.
pub(super) fn full_row(
    g: &Csr,
    hubs: &Hubs,
    rows: &[f64],
    src: usize,
    out: &mut [f64],
    search: &mut Search,
) {
    let n = g.nodes();
    match hubs.slot[src] {
        ABSENT => borrow(g, &hubs.slot, hubs.hubs.len() as u32, rows, src, 0, out, search),
        k => out.copy_from_slice(&rows[k as usize * n..(k as usize + 1) * n]),
    }
}

/// `row[from..]` of the distances from `src`: a Dijkstra that does not expand the hubs with
/// a slot below `limit` (whose rows `rows` holds, slot by slot), then the minimum over the
/// undominated hubs it reached of `a_h + rows[h]` (the module's note).
#[allow(clippy::too_many_arguments)]
fn borrow(
    g: &Csr,
    slot: &[u32],
    limit: u32,
    rows: &[f64],
    src: usize,
    from: usize,
    row: &mut [f64],
    s: &mut Search,
) {
    let n = g.nodes();
    let Search { queue, local, touched, reached, kept } = s;
    let stops = |a: usize| slot[a] < limit;
    touched.clear();
    touched.push(src as u32);
    search(
        g,
        src,
        local,
        queue,
        |a| !stops(a),
        |b, before| {
            if before == f64::INFINITY {
                touched.push(b);
            }
        },
    );
    // The hubs reached, nearest first (the final distances: a hub can be popped, improved
    // within its queue bucket, and popped again).
    reached.clear();
    reached.extend(touched.iter().filter(|&&t| stops(t as usize)).map(|&t| (local[t as usize], t)));
    reached.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
    kept.clear();
    for &(a, h) in reached.iter() {
        let dominated = kept.iter().any(|&(b, k)| b + rows[k * n + h as usize] <= a);
        if !dominated {
            kept.push((a, slot[h as usize] as usize));
        }
    }
    row[from..].copy_from_slice(&local[from..]);
    for block in (from..n).step_by(ASSEMBLY_BLOCK) {
        let end = (block + ASSEMBLY_BLOCK).min(n);
        let best = &mut row[block..end];
        for &(a, k) in kept.iter() {
            let hub = &rows[k * n + block..k * n + end];
            for (b, &d) in best.iter_mut().zip(hub) {
                let v = a + d;
                *b = if v < *b { v } else { *b };
            }
        }
    }
    for &t in touched.iter() {
        local[t as usize] = f64::INFINITY;
    }
}
