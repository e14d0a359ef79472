//! Shortest paths over a neighbourhood graph (METHOD section 5, and the landmark geodesics
//! of section 6).
//!
//! Dijkstra from every node (or from `L` landmarks) over the graph's CSR rows with a binary
//! heap of packed `u64` entries and decrease-key, sources in parallel. Each source's row is
//! computed serially into its own slice of the output, so the result does not depend on the
//! number of threads; nor, to the bit, on the queue (see `dijkstra`). The `f32` all-pairs
//! route of `reseq run` ([`all_pairs_f32`]) runs a full Dijkstra only from the hubs of small
//! separators and assembles every other row from theirs (`separators.rs`).
//!
//! Landmarks ([`LandmarkChoice`]): evenly spaced in frame order (the default; rows in
//! parallel), or de Silva & Tenenbaum's max-min choice: the first landmark is the node
//! farthest from node 0 (a node on the rim of the data, rather than the arbitrary first
//! frame), each next one the node farthest from every landmark chosen so far (ties: the
//! lowest index), which needs each landmark's row before the next can be chosen, so it runs
//! one Dijkstra after another. The output is `L x n`, `O(nL)` memory instead of `O(n^2)`.

mod separators;

use rayon::prelude::*;
use reseq_artifacts::{ArtifactKind, Geodesics, Graph, Header, Payload};

/// The geodesic stage's settings: all pairs (the default) or `L` landmark rows, and how the
/// landmarks are chosen.
#[derive(Debug, Clone, Default, PartialEq, Eq, serde::Serialize)]
pub struct GeodesicSettings {
    /// `Some(L)`: only the geodesics from `L` landmarks (`L x n`), for Landmark MDS.
    pub landmarks: Option<usize>,
    /// Which nodes are the landmarks (unused for all pairs).
    pub landmark_choice: LandmarkChoice,
}

/// How Landmark Isomap's `L` landmarks are chosen among the `n` nodes.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, serde::Serialize)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum LandmarkChoice {
    /// Node `floor(i n / L)` for `i = 0..L`: evenly spaced in frame order, so every stretch of
    /// motion is sampled in proportion to its length, as full Isomap weighs every frame
    /// alike. With 500 landmarks its embedding's R(4) was within 1.1e-4 of full Isomap's on
    /// three libraries (11,717, 13,471 and 807 frames), max-min's 1.5e-3 to 3.6e-3 away
    /// (bench/README.md). No landmark depends on another's row, so the rows run in parallel.
    #[default]
    Even,
    /// de Silva & Tenenbaum's max-min: the node farthest from node 0, then repeatedly the node
    /// farthest from every landmark chosen so far (ties: the lowest index). It covers the rim
    /// of the data, which over-weights rare poses against full Isomap.
    MaxMin,
}

impl GeodesicSettings {
    /// Checks the settings themselves (the node count is checked by [`landmarks`]).
    pub fn check(&self) -> Result<(), reseq_artifacts::InvalidSetting> {
        match self.landmarks {
            Some(l) => reseq_artifacts::settings::at_least_one("landmarks", l),
            None => Ok(()),
        }
    }
}

/// The header of a geodesics artifact: the settings and the algorithm.
pub fn header(settings: &GeodesicSettings) -> Header {
    Header::new(ArtifactKind::Geodesics, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
        .setting("algorithm", "dijkstra-binary-heap")
        .setting("symmetrise", "min")
}

/// The stage: all pairs, or the landmark rows when `settings.landmarks` is set.
pub fn geodesics(g: &Graph, settings: &GeodesicSettings) -> Result<Geodesics, GeodesicError> {
    match settings.landmarks {
        None => all_pairs(g),
        Some(l) => landmarks(g, l, settings.landmark_choice),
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
/// result, the landmark search's rows (from 64 even landmarks on, hubs' `f64` rows up to
/// half as many), and per thread Dijkstra's scratch, counted as 64
/// bytes per node: the queue holds each node at most once (8 bytes) with a 4-byte slot per
/// node, and `all_pairs_f32` adds two `f64` rows (16), 28 bytes in all (the 64 date from a
/// lazy-deletion heap and are kept as a margin). `all_pairs_f32`'s `f32` result is half of
/// the `n x n` `f64` matrix counted here, and its hubs' `f64` rows at most a quarter (at
/// most `n / 8` hubs). The CLI checks it against `--max-memory` before the stage starts; the
/// graph itself is loaded.
pub fn peak_bytes(n: usize, landmarks: Option<usize>, threads: usize) -> u128 {
    use reseq_artifacts::memory::matrix_bytes;
    let heap = threads.max(1) as u128 * n as u128 * 4 * 16;
    match landmarks {
        None => matrix_bytes(n, n) + heap,
        Some(l) => {
            let rows = matrix_bytes(l.min(n), n);
            rows + rows / LANDMARKS_PER_HUB as u128 + matrix_bytes(3, n) + heap
        }
    }
}

/// Shortest-path distances between all pairs of nodes of `g`: dense, zero diagonal, exactly
/// symmetric (`G_ij = min(G_ij, G_ji)`), indexed by node, with `g.frames` as its frame map.
pub fn all_pairs(g: &Graph) -> Result<Geodesics, GeodesicError> {
    check(g)?;
    let csr = Csr::new(g);
    let n = csr.nodes();
    let mut values = square(n, 0.0f64)?;
    // Each row is its own Dijkstra's output (filled with infinity first, in parallel, which
    // also faults the pages in on both cores).
    let unreachable = values
        .par_chunks_mut(n)
        .enumerate()
        .map_init(
            || Queue::new(n),
            |queue, (src, row)| {
                row.fill(f64::INFINITY);
                dijkstra(&csr, src, row, queue);
                row.iter().position(|v| v.is_infinite()).map(|to| (src, to))
            },
        )
        .flatten()
        .min();
    disconnected(g, unreachable)?;
    // Two runs can differ in the last bit (different summation orders along equal paths).
    symmetrise_min(&mut values, n);
    Ok(Geodesics { frames: g.frames.clone(), values, sources: None })
}

/// All-pairs geodesics stored in `f32`, for `reseq run` on large graphs (half the memory of
/// [`all_pairs`], and no artifact): `n x n`, row major, zero diagonal, exactly symmetric.
#[derive(Debug, Clone, PartialEq)]
pub struct CompactGeodesics {
    /// Node -> motion frame, as in the graph.
    pub frames: Vec<usize>,
    pub values: Vec<f32>,
}

/// [`all_pairs`] stored in `f32`, within a relative `2^-24 + 1e-14` of it: a full Dijkstra
/// from the hubs of small separators only, every other row assembled from theirs
/// (`separators`), which on the 11,717-node library graph is a fraction of the time of a
/// Dijkstra from every node ([`all_pairs_f32_every_row`], used when the graph has no small
/// separators).
///
/// Each entry is an `f64` path sum that can differ from [`all_pairs`]'s in the last few bits
/// (added in another order along the same shortest path, at most about `1e-15` relative on
/// these graphs), rounded to the nearest `f32` (`2^-24` relative). The result is made exactly
/// symmetric by the `min` of each pair. The bits do not depend on the thread count: every
/// row is computed by one thread from the hub rows, which are finished first.
pub fn all_pairs_f32(g: &Graph) -> Result<CompactGeodesics, GeodesicError> {
    all_pairs_f32_with(g, separators::Partition::DEFAULT)
}

fn all_pairs_f32_with(
    g: &Graph,
    partition: separators::Partition,
) -> Result<CompactGeodesics, GeodesicError> {
    check(g)?;
    let csr = Csr::new(g);
    let n = csr.nodes();
    // Row 0 decides connectivity (the first unreachable pair in row-major order is in it when
    // there is one) and where the first Voronoi centre goes.
    let mut queue = Queue::new(n);
    let mut row0 = vec![f64::INFINITY; n];
    dijkstra(&csr, 0, &mut row0, &mut queue);
    disconnected(g, row0.iter().position(|v| v.is_infinite()).map(|to| (0, to)))?;
    let Some(hubs) = separators::hubs(&csr, &row0, &mut queue, partition) else {
        return every_row_f32(g, &csr);
    };
    drop(row0);
    let rows = separators::hub_rows(&csr, &hubs);
    let mut values = square(n, 0.0f32)?;
    values.par_chunks_mut(n).enumerate().for_each_init(
        || separators::Scratch::new(n),
        |scratch, (src, out)| match hubs.slot[src] {
            ABSENT => separators::row(&csr, &hubs, &rows, src, out, scratch),
            k => {
                let full = &rows[k as usize * n..(k as usize + 1) * n];
                for (o, &d) in out.iter_mut().zip(full) {
                    *o = d as f32;
                }
            }
        },
    );
    drop(rows);
    symmetrise_min(&mut values, n);
    Ok(CompactGeodesics { frames: g.frames.clone(), values })
}

/// [`all_pairs`] stored in `f32` by a Dijkstra from every node: every entry is exactly
/// `all_pairs(g).values[i] as f32`.
///
/// Dijkstra runs in `f64` (weights and sums as in [`all_pairs`], the same bits), and each
/// finished row is rounded to the nearest `f32`. Rounding is monotone, so it commutes with
/// the `min` of the symmetrisation: the result is the `f64` matrix rounded entry by entry,
/// within a relative `2^-24` (6.0e-8) of it. [`all_pairs_f32`] uses it on graphs without
/// small separators; public (doc-hidden) for the bench's same-run ratio and the tests.
#[doc(hidden)]
pub fn all_pairs_f32_every_row(g: &Graph) -> Result<CompactGeodesics, GeodesicError> {
    check(g)?;
    every_row_f32(g, &Csr::new(g))
}

fn every_row_f32(g: &Graph, csr: &Csr) -> Result<CompactGeodesics, GeodesicError> {
    let n = csr.nodes();
    let mut values = square(n, 0.0f32)?;
    let unreachable = values
        .par_chunks_mut(n)
        .enumerate()
        .map_init(
            || (Queue::new(n), vec![0.0f64; n]),
            |(queue, dist), (src, row)| {
                dist.fill(f64::INFINITY);
                dijkstra(csr, src, dist, queue);
                for (out, &d) in row.iter_mut().zip(dist.iter()) {
                    *out = d as f32;
                }
                dist.iter().position(|v| v.is_infinite()).map(|to| (src, to))
            },
        )
        .flatten()
        .min();
    disconnected(g, unreachable)?;
    symmetrise_min(&mut values, n);
    Ok(CompactGeodesics { frames: g.frames.clone(), values })
}

/// An `n x n` buffer of `zero` (zeroed pages come from the allocator untouched, so the rows'
/// own tasks fault them in, in parallel).
fn square<T: Clone>(n: usize, zero: T) -> Result<Vec<T>, GeodesicError> {
    let size = n
        .checked_mul(n)
        .ok_or_else(|| GeodesicError::InvalidGraph(format!("{n} nodes is too many")))?;
    Ok(vec![zero; size])
}

/// The error for the first unreachable pair in row-major order (the minimum over rows, so
/// the same pair whatever the threads).
fn disconnected(g: &Graph, first: Option<(usize, usize)>) -> Result<(), GeodesicError> {
    match first {
        None => Ok(()),
        Some((from, to)) => Err(GeodesicError::Disconnected {
            from,
            to,
            from_frame: g.frames[from],
            to_frame: g.frames[to],
        }),
    }
}

/// Rows per strip of the symmetrisation (its tiles are `TILE x TILE`).
const TILE: usize = 64;

/// Sets `G_ij = G_ji = min(G_ij, G_ji)` in `TILE x TILE` tiles, so the transposed entries are
/// read from cache (a row-by-row pass reads one cache line per value, which made it cost as
/// much as all the Dijkstra runs on a 3000-node graph, bench/micro.md), and in parallel: the
/// rows are cut into strips, and the tile pairs `(a, b)`, `(b, a)` of two strips are visited
/// in the rounds of a round-robin tournament, in which every strip meets every other once and
/// the pairs of a round are disjoint (safe parallel writes, no locks). `min` does not depend
/// on the order, so neither do the bits.
fn symmetrise_min<T: Copy + PartialOrd + Send + Sync>(values: &mut [T], n: usize) {
    if n < 2 {
        return;
    }
    let mut slots: Vec<Option<&mut [T]>> = values.chunks_mut(TILE * n).map(Some).collect();
    let strips = slots.len();
    slots.par_iter_mut().enumerate().for_each(|(s, strip)| {
        if let Some(strip) = strip {
            let r0 = s * TILE;
            let rows = strip.len() / n;
            for i in 0..rows {
                for j in i + 1..rows {
                    let (a, b) = (i * n + r0 + j, j * n + r0 + i);
                    let m = pick_min(strip[a], strip[b]);
                    strip[a] = m;
                    strip[b] = m;
                }
            }
        }
    });
    // The circle method: `even` seats, the last fixed, the others rotating.
    let even = strips + strips % 2;
    for round in 0..even - 1 {
        let mut pairs = Vec::with_capacity(even / 2);
        for k in 0..even / 2 {
            let (x, y) = if k == 0 {
                (even - 1, round)
            } else {
                ((round + k) % (even - 1), (round + even - 1 - k) % (even - 1))
            };
            let (lo, hi) = (x.min(y), x.max(y));
            if hi < strips {
                if let (Some(a), Some(b)) = (slots[lo].take(), slots[hi].take()) {
                    pairs.push((lo, a, hi, b));
                }
            }
        }
        pairs.par_iter_mut().for_each(|(lo, a, hi, b)| {
            let (ra, rb) = (a.len() / n, b.len() / n);
            let (ca, cb) = (*lo * TILE, *hi * TILE);
            for i in 0..ra {
                for j in 0..rb {
                    // G[ca + i][cb + j] and G[cb + j][ca + i].
                    let (x, y) = (i * n + cb + j, j * n + ca + i);
                    let m = pick_min(a[x], b[y]);
                    a[x] = m;
                    b[y] = m;
                }
            }
        });
        for (lo, a, hi, b) in pairs {
            slots[lo] = Some(a);
            slots[hi] = Some(b);
        }
    }
}

fn pick_min<T: PartialOrd>(a: T, b: T) -> T {
    if b < a {
        b
    } else {
        a
    }
}

/// Geodesics from `count` landmarks chosen by `choice`: row `i` holds the distances from node
/// `sources[i]` to every node (`count x n`), with `sources` in the order they were chosen.
///
/// The landmark block is made exactly symmetric, `G[i][s_j] = G[j][s_i] = min of the two`,
/// which is what Landmark MDS needs of it; the other entries are Dijkstra's values.
pub fn landmarks(
    g: &Graph,
    count: usize,
    choice: LandmarkChoice,
) -> Result<Geodesics, GeodesicError> {
    check(g)?;
    let csr = Csr::new(g);
    let n = csr.nodes();
    if count == 0 || count > n {
        return Err(GeodesicError::LandmarksOutOfRange { landmarks: count, nodes: n });
    }
    let size = n
        .checked_mul(count)
        .ok_or_else(|| GeodesicError::InvalidGraph(format!("{count} x {n} is too many")))?;
    let (mut values, sources) = match choice {
        LandmarkChoice::Even => even_landmarks(g, &csr, count, size)?,
        LandmarkChoice::MaxMin => max_min_landmarks(g, &csr, count, size)?,
    };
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

/// The first unreachable node of `row` (Dijkstra's from `from`), as the stage's error.
fn unreachable_in(g: &Graph, from: usize, row: &[f64]) -> Option<GeodesicError> {
    row.iter().position(|v| v.is_infinite()).map(|to| GeodesicError::Disconnected {
        from,
        to,
        from_frame: g.frames[from],
        to_frame: g.frames[to],
    })
}

/// From this many evenly chosen landmarks on, their rows come from hubs' rows (see
/// [`separators`]) when the graph has small separators: a Dijkstra from each coarse hub, and
/// per landmark (and per fine hub) a search of its own cell and a few passes of
/// `min(x, a + y)` over hubs' rows, instead of a Dijkstra over the whole graph per landmark.
/// Each entry is then a real `f64` path sum added in another order than Dijkstra's (the
/// module notes of [`separators`]: about 1e-15 relative).
const HUB_LANDMARKS_MIN: usize = 64;
/// Fine cells of the landmarks' hubs. All pairs want small cells (each row's local search is
/// repeated `n` times); a few hundred landmarks do not repay the fine hubs' rows of small
/// cells. 500 landmarks, the geodesic rows with 200, 400, 800 and 1600 nodes per cell:
/// 161, 121, 88 and 117 ms on issue 12's 11,717-node library (about 16 cells), 356, 335,
/// 128 and 129 ms on the 13,471-node Daz library (one run each, 2 cores); with 16 cells 85
/// and 121-126 ms, against 181 and 219-237 ms of one Dijkstra per landmark (two runs).
const LANDMARK_CELLS: usize = 16;
const DEFAULT_PARTITION: separators::Partition = separators::Partition::DEFAULT;
/// ... and while there are at least this many landmarks per hub: the hubs' `f64` rows are
/// then at most half the landmarks' own, the memory [`peak_bytes`] allows for them (a 200k
/// -frame library's many hubs would not fit beside 500 landmark rows).
const LANDMARKS_PER_HUB: usize = 2;

/// [`LandmarkChoice::Even`]: nodes `floor(i n / count)`, distinct since `count <= n`, the
/// first node 0 (so a disconnected graph is reported from node 0, as by the other routes).
fn even_landmarks(
    g: &Graph,
    csr: &Csr,
    count: usize,
    size: usize,
) -> Result<(Vec<f64>, Vec<usize>), GeodesicError> {
    let n = csr.nodes();
    let sources: Vec<usize> = (0..count).map(|i| i * n / count).collect();
    if count >= HUB_LANDMARKS_MIN {
        // Row 0 decides connectivity (the error every route reports) and the first centre.
        let mut queue = Queue::new(n);
        let mut row0 = vec![f64::INFINITY; n];
        dijkstra(csr, 0, &mut row0, &mut queue);
        disconnected(g, row0.iter().position(|v| v.is_infinite()).map(|to| (0, to)))?;
        if let Some(values) = hub_landmark_rows(csr, &row0, &sources, &mut queue) {
            return Ok((values, sources));
        }
    }
    // Zeroed pages come from the allocator untouched: each row's task fills its own.
    let mut values = vec![0.0; size];
    let first_unreachable = values
        .par_chunks_mut(n)
        .zip(&sources)
        .map_init(
            || Queue::new(n),
            |queue, (row, &src)| {
                row.fill(f64::INFINITY);
                dijkstra(csr, src, row, queue);
                row.iter().position(|v| v.is_infinite()).map(|to| (src, to))
            },
        )
        .flatten()
        .min();
    disconnected(g, first_unreachable)?;
    Ok((values, sources))
}

/// The rows of `sources` from hubs' rows (`row0`: node 0's row of the connected graph), or
/// `None` when the graph has no small separators or too many hubs for their rows to fit.
fn hub_landmark_rows(
    csr: &Csr,
    row0: &[f64],
    sources: &[usize],
    queue: &mut Queue,
) -> Option<Vec<f64>> {
    let n = csr.nodes();
    let partition = separators::Partition {
        nodes_per_cell: n.div_ceil(LANDMARK_CELLS).max(DEFAULT_PARTITION.nodes_per_cell),
        ..DEFAULT_PARTITION
    };
    let hubs = separators::hubs(csr, row0, queue, partition)
        .filter(|h| h.hubs.len() * LANDMARKS_PER_HUB <= sources.len())?;
    let rows = separators::hub_rows(csr, &hubs);
    // Every entry is written by its row's task (zeroed pages are not touched before).
    let mut values = vec![0.0; sources.len() * n];
    values.par_chunks_mut(n).zip(sources).for_each_init(
        || separators::Search::new(n),
        |search, (row, &src)| separators::full_row(csr, &hubs, &rows, src, row, search),
    );
    Some(values)
}

/// [`LandmarkChoice::MaxMin`]: one Dijkstra after another, each next landmark the node
/// farthest from those chosen.
fn max_min_landmarks(
    g: &Graph,
    csr: &Csr,
    count: usize,
    size: usize,
) -> Result<(Vec<f64>, Vec<usize>), GeodesicError> {
    let n = csr.nodes();
    let mut queue = Queue::new(n);
    // From node 0 only to find the first landmark: the farthest node (lowest index on ties).
    let mut row0 = vec![f64::INFINITY; n];
    dijkstra(csr, 0, &mut row0, &mut queue);
    if let Some(e) = unreachable_in(g, 0, &row0) {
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
        dijkstra(csr, src, row, &mut queue);
        if let Some(e) = unreachable_in(g, src, row) {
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
    Ok((values, sources))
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

/// The graph's rows for Dijkstra: targets and weights in two arrays (12 bytes an edge, where
/// `(u32, f64)` pairs take 16 with their padding). Weights stay `f64`: stored as `f32` they
/// were no faster on the library graph (bench/micro.md) and would change the bits.
struct Csr {
    offsets: Vec<usize>,
    targets: Vec<u32>,
    weights: Vec<f64>,
}

impl Csr {
    fn new(g: &Graph) -> Csr {
        Csr {
            offsets: g.row_offsets.clone(),
            targets: g.neighbours.clone(),
            weights: g.weights.clone(),
        }
    }
    fn nodes(&self) -> usize {
        self.offsets.len() - 1
    }
}

/// A queue entry in one `u64`: the top 32 bits of the distance's `f64` bits (sign, exponent
/// and 20 mantissa bits: the distance rounded down to a relative `2^-20`), then the node.
/// Finite non-negative `f64` bits order as the numbers do, so entries order by rounded
/// distance, ties by node, in one integer comparison (half the size of a `(u64, u32)` pair).
fn entry(d: f64, node: u32) -> u64 {
    (d.to_bits() >> 32) << 32 | u64::from(node)
}

/// Where a node not in the queue is: `Queue::pos` of every node popped or never pushed.
const ABSENT: u32 = u32::MAX;

/// Dijkstra's queue: a binary min-heap of [`entry`] values with decrease-key, each node in
/// it at most once (`pos[node]` its slot), so nothing is popped stale. On the 11,717-node
/// library graph this is 0.55 of the time of `std`'s `BinaryHeap` of `(f64 bits, node)`
/// pairs with lazy deletion (bench/micro.md), which popped 1.8 entries per node.
struct Queue {
    heap: Vec<u64>,
    pos: Vec<u32>,
}

impl Queue {
    fn new(n: usize) -> Queue {
        Queue { heap: Vec::new(), pos: vec![ABSENT; n] }
    }

    /// Moves `key` up from slot `i` to where it belongs, and writes it there.
    fn sift_up(&mut self, mut i: usize, key: u64) {
        while i > 0 {
            let p = (i - 1) / 2;
            let up = self.heap[p];
            if up <= key {
                break;
            }
            self.heap[i] = up;
            self.pos[up as u32 as usize] = i as u32;
            i = p;
        }
        self.heap[i] = key;
        self.pos[key as u32 as usize] = i as u32;
    }

    /// Queues `node` at `key`, or lowers its key if it is queued.
    fn push_or_decrease(&mut self, node: u32, key: u64) {
        let at = self.pos[node as usize];
        if at == ABSENT {
            self.heap.push(key);
            self.sift_up(self.heap.len() - 1, key);
        } else {
            self.sift_up(at as usize, key);
        }
    }

    fn pop(&mut self) -> Option<u64> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        self.pos[top as u32 as usize] = ABSENT;
        let len = self.heap.len();
        if len > 0 {
            // The hole goes down to the bottom along the smaller children, and the last entry
            // up from there (as `std`'s `BinaryHeap::pop`: it usually belongs near the bottom).
            let (mut i, mut c) = (0, 1);
            while c + 1 < len {
                c += usize::from(self.heap[c + 1] < self.heap[c]);
                let v = self.heap[c];
                self.heap[i] = v;
                self.pos[v as u32 as usize] = i as u32;
                i = c;
                c = 2 * i + 1;
            }
            if c + 1 == len {
                let v = self.heap[c];
                self.heap[i] = v;
                self.pos[v as u32 as usize] = i as u32;
                i = c;
            }
            self.sift_up(i, last);
        }
        Some(top)
    }
}

/// Single-source shortest paths from `src` into `dist` (length n, filled with infinity).
///
/// The queue orders by distance rounded to `2^-20` (see [`entry`]), so within one such
/// bucket a node can be popped before a nearer one that then improves it: it is queued and
/// relaxed again, as in any label-correcting method. The result does not depend on that
/// order. Every `dist[v]` is the left-to-right `f64` sum along some path, and at the end no
/// edge improves any node; `x -> x + w` is monotone in `f64`, so by induction along any path
/// `dist[v]` is at most that path's sum: `dist[v]` is the least `f64` path sum, the same
/// bits as an exact-order Dijkstra (the reference kept in the tests and the bench).
fn dijkstra(g: &Csr, src: usize, dist: &mut [f64], queue: &mut Queue) {
    search(g, src, dist, queue, |_| true, |_, _| {});
}

/// The one Dijkstra loop of the crate: from `src` over `dist`, whose values are upper bounds
/// (a node is entered only when brought strictly nearer: infinity for a plain search, the
/// distance to the nearest centre so far for a Voronoi cell), expanding only the nodes
/// `expands` accepts, and telling `improved(b, before)` of each improvement. What
/// [`dijkstra`] says of the bits holds for each variant.
fn search(
    g: &Csr,
    src: usize,
    dist: &mut [f64],
    queue: &mut Queue,
    expands: impl Fn(usize) -> bool,
    mut improved: impl FnMut(u32, f64),
) {
    // Every popped node is reset to ABSENT, so `pos` is all ABSENT again after a run.
    queue.heap.clear();
    dist[src] = 0.0;
    queue.push_or_decrease(src as u32, entry(0.0, src as u32));
    while let Some(key) = queue.pop() {
        let a = key as u32 as usize;
        if !expands(a) {
            continue;
        }
        let d = dist[a];
        let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
        for (&b, &w) in g.targets[lo..hi].iter().zip(&g.weights[lo..hi]) {
            // Strict improvement only; a zero-weight edge reaches b at the same distance.
            let nd = d + w;
            let before = dist[b as usize];
            if nd < before {
                dist[b as usize] = nd;
                improved(b, before);
                queue.push_or_decrease(b, entry(nd, b));
            }
        }
    }
}

/// The implementation before the packed queue and split rows, kept for the bench's ratio
/// and the tests' bit-for-bit comparison; not part of the API.
#[doc(hidden)]
pub mod baseline {
    use super::*;
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;

    /// Each edge's target and weight side by side.
    struct Csr {
        offsets: Vec<usize>,
        edges: Vec<(u32, f64)>,
    }

    type Entry = Reverse<(u64, u32)>;

    fn dijkstra(g: &Csr, src: usize, dist: &mut [f64], heap: &mut BinaryHeap<Entry>) {
        heap.clear();
        dist[src] = 0.0;
        heap.push(Reverse((0.0f64.to_bits(), src as u32)));
        while let Some(Reverse((bits, node))) = heap.pop() {
            let a = node as usize;
            let d = f64::from_bits(bits);
            if d > dist[a] {
                continue;
            }
            let (lo, hi) = (g.offsets[a], g.offsets[a + 1]);
            for &(b, w) in &g.edges[lo..hi] {
                let nd = d + w;
                if nd < dist[b as usize] {
                    dist[b as usize] = nd;
                    heap.push(Reverse((nd.to_bits(), b)));
                }
            }
        }
    }

    /// `all_pairs_f32` as it was: binary heap of `(f64 bits, node)`, `(u32, f64)` rows.
    pub fn all_pairs_f32(g: &Graph) -> Result<CompactGeodesics, GeodesicError> {
        check(g)?;
        let csr = Csr {
            offsets: g.row_offsets.clone(),
            edges: g.neighbours.iter().copied().zip(g.weights.iter().copied()).collect(),
        };
        let n = csr.offsets.len() - 1;
        let mut values = square(n, 0.0f32)?;
        let unreachable = values
            .par_chunks_mut(n)
            .enumerate()
            .map_init(
                || (BinaryHeap::new(), vec![0.0f64; n]),
                |(heap, dist), (src, row)| {
                    dist.fill(f64::INFINITY);
                    dijkstra(&csr, src, dist, heap);
                    for (out, &d) in row.iter_mut().zip(dist.iter()) {
                        *out = d as f32;
                    }
                    dist.iter().position(|v| v.is_infinite()).map(|to| (src, to))
                },
            )
            .flatten()
            .min();
        disconnected(g, unreachable)?;
        symmetrise_min(&mut values, n);
        Ok(CompactGeodesics { frames: g.frames.clone(), values })
    }
}

#[cfg(test)]
mod tests;
