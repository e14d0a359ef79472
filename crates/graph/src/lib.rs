//! Neighbourhood graphs (Isomap and ST-Isomap) and the minimum-k search (METHOD section 4).
//!
//! Everything is computed from one cached, lazily extended "sorted neighbour order" per row
//! (the other frames by increasing `D_ij`, ties by lower index), so that a minimum-k search,
//! which probes many k, never re-sorts a row.
//!
//! Conventions fixed here beyond METHOD.md:
//! - The distance matrix must be exactly symmetric (METHOD section 3); an asymmetric one is
//!   an error rather than a guess at which triangle to trust.
//! - `reweight`: a pair that is both temporal (ATN) and non-trivial (KNTN) neighbours takes the
//!   ATN division. With `tvwin >= 1` (enforced) this cannot happen, since an ATN pair is always
//!   within the temporal window and so is never a non-trivial candidate.
//! - Triviality compares frame numbers (`|j - i| <= tvwin`) as METHOD.md states, also across a
//!   clip boundary.
//! - The default `tvwin = floor(0.15 / dt)` is taken with a 1e-9 allowance, so that e.g.
//!   `dt = 1/20` gives 3 and not 2 (0.15 / 0.05 is 2.9999999999999996 in floating point).
//! - The minimum k of one frame is 1 (no neighbour is needed). When no k below n connects the
//!   graph (possible only for `jenkins` over several clips), `min_k` is an error and a
//!   `keep_largest` graph records `min_k = 0`.

use petgraph::graph::DiGraph;
use petgraph::unionfind::UnionFind;
use rayon::prelude::*;
use reseq_artifacts::tvwin::default_tvwin;
use reseq_artifacts::{
    ArtifactKind, Connectivity, Distances, Graph, Header, InvalidSetting, Method, Neighbours,
    Payload, StVariant,
};
use std::cmp::Ordering;
use std::collections::BTreeSet;
use std::fmt;

/// How k is chosen.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum KChoice {
    Fixed(usize),
    /// The minimum k that connects the graph (for `jenkins`: the minimum k of Isomap).
    Auto,
}

/// `--k` text that is neither `auto` nor a whole number >= 1.
#[derive(Debug, thiserror::Error)]
#[error("`{0}` is not `auto` or a whole number of neighbours >= 1")]
pub struct ParseKChoiceError(String);

impl std::str::FromStr for KChoice {
    type Err = ParseKChoiceError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "auto" => Ok(KChoice::Auto),
            n => match n.parse::<usize>() {
                Ok(k) if k >= 1 => Ok(KChoice::Fixed(k)),
                _ => Err(ParseKChoiceError(n.to_owned())),
            },
        }
    }
}

impl serde::Serialize for KChoice {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl fmt::Display for KChoice {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            KChoice::Fixed(k) => write!(f, "{k}"),
            KChoice::Auto => f.write_str("auto"),
        }
    }
}

/// ST-Isomap's divisor of non-trivial-neighbour distances when none is given.
pub const DEFAULT_C_CTN: f64 = 10.0;

/// Settings of the graph stage (the header records every field, [`header`]).
#[derive(Debug, Clone, PartialEq, serde::Serialize)]
pub struct GraphSettings {
    pub method: Method,
    /// Used only when `method` is `StIsomap`.
    #[serde(rename = "st_variant")]
    pub variant: StVariant,
    pub k: KChoice,
    /// Divisor of temporal-neighbour distances; `None`: 1 for `jenkins`, 10 for `reweight`.
    pub c_atn: Option<f64>,
    /// Divisor of non-trivial-neighbour distances ([`DEFAULT_C_CTN`]).
    pub c_ctn: f64,
    /// Temporal window in frames; `None`: `floor(0.15 s / dt)`, at least 1.
    pub tvwin: Option<usize>,
    /// Keep the largest component instead of failing on a disconnected graph.
    pub keep_largest: bool,
    /// Join the components of a disconnected graph instead (scikit-learn's Isomap): every
    /// pair of components by its shortest inter-component pair, an edge weighted by the pose
    /// distance. Needs the whole distance matrix.
    pub connect: bool,
}

impl Default for GraphSettings {
    fn default() -> Self {
        GraphSettings {
            method: Method::Isomap,
            variant: StVariant::Jenkins,
            k: KChoice::Auto,
            c_atn: None,
            c_ctn: DEFAULT_C_CTN,
            tvwin: None,
            keep_largest: false,
            connect: false,
        }
    }
}

impl GraphSettings {
    /// The `c_atn` actually used: the given one, else the variant's default.
    pub fn effective_c_atn(&self) -> f64 {
        self.c_atn.unwrap_or(match self.variant {
            StVariant::Jenkins => 1.0,
            StVariant::Reweight => 10.0,
        })
    }

    /// Checks the settings themselves (every entry point calls it first).
    pub fn check(&self) -> Result<(), InvalidSetting> {
        use reseq_artifacts::settings::{at_least_one, positive};
        if let Some(c_atn) = self.c_atn {
            positive("c_atn", c_atn)?;
        }
        positive("c_ctn", self.c_ctn)?;
        if let Some(tvwin) = self.tvwin {
            at_least_one("tvwin", tvwin)?;
        }
        if let KChoice::Fixed(k) = self.k {
            at_least_one("k", k)?;
        }
        Ok(())
    }

    /// How many nearest frames per frame the metric stage must keep for these settings at
    /// `frame_time` when it keeps lists: k (a guess of 8 when k is searched), for ST-Isomap
    /// k + 1 times its window of 2 tvwin + 1 frames (each chosen neighbour's window is
    /// skipped), and at least 64, so that a minimum-k search has room.
    pub fn neighbours_needed(&self, frame_time: f64) -> usize {
        let k = match self.k {
            KChoice::Fixed(k) => k,
            KChoice::Auto => 8,
        };
        let want = match self.method {
            Method::Isomap => k,
            Method::StIsomap => {
                let window = 2 * resolved_tvwin(self, frame_time) + 1;
                (k + 1).saturating_mul(window)
            }
        };
        want.max(64)
    }
}

/// The header of a graph artifact, with every setting (the effective `c_atn`; `tvwin` as
/// given, or `default`, the resolved value being in [`Graph::tvwin`]).
pub fn header(s: &GraphSettings) -> Header {
    let used = GraphSettings { c_atn: Some(s.effective_c_atn()), ..s.clone() };
    Header::new(ArtifactKind::Graph, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(&used)
}

#[derive(Debug, thiserror::Error)]
pub enum GraphError {
    #[error("the distance matrix has no frames")]
    NoFrames,
    #[error("a neighbourhood graph needs at least 2 frames, the distance matrix has {0}")]
    TooFewFrames(usize),
    #[error("k must be at least 1")]
    ZeroK,
    #[error("k = {k} must be less than the number of frames ({n})")]
    KTooLarge { k: usize, n: usize },
    #[error("invalid setting: {0}")]
    Setting(#[from] InvalidSetting),
    #[error(
        "the edge between frames {i} and {j} has weight {weight}: its distance {distance} \
         divided by c_atn = {c_atn} or c_ctn = {c_ctn} is not finite; use larger divisors \
         (--c-atn, --c-ctn)"
    )]
    NonFiniteWeight { i: usize, j: usize, weight: f64, distance: f64, c_atn: f64, c_ctn: f64 },
    #[error("invalid distance matrix: {0}")]
    InvalidDistances(String),
    #[error("invalid neighbour lists: {0}")]
    InvalidNeighbours(String),
    #[error(
        "k = {k} needs more neighbours than the {kept} the metric stage kept per frame: rerun \
         it keeping more (--neighbours {k} or more)"
    )]
    KOverNeighbours { k: usize, kept: usize },
    #[error(
        "frame {frame}'s {kept} nearest frames hold fewer than the {needed} non-trivial \
         neighbours ST-Isomap needs at k = {k} (the rest are within tvwin = {tvwin} frames of it \
         or of a neighbour already chosen): rerun the metric stage keeping more (--neighbours {more})"
    )]
    NeighboursExhausted {
        frame: usize,
        kept: usize,
        needed: usize,
        k: usize,
        tvwin: usize,
        more: usize,
    },
    #[error(
        "no k up to the {kept} neighbours the metric stage kept per frame connects the graph: \
         give --k with --keep-largest, or rerun the metric stage keeping more (--neighbours)"
    )]
    NotConnectedWithinNeighbours { kept: usize },
    #[error(
        "the neighbourhood graph with k = {k} has {components} connected components, and no k \
         up to the {kept} neighbours the metric stage kept per frame connects it: use \
         --keep-largest to keep only the largest component, or rerun the metric stage keeping \
         more (--neighbours)"
    )]
    DisconnectedWithinNeighbours { components: usize, k: usize, kept: usize },
    #[error(
        "the neighbourhood graph with k = {k} has {components} connected components; the \
         smallest k that connects it is {min_k}: use --k {min_k}, --connect to join the components \
         by their closest frames, or --keep-largest to keep only the largest component"
    )]
    Disconnected { components: usize, k: usize, min_k: usize },
    #[error(
        "the neighbourhood graph with k = {k} has {components} connected components, and no k \
         below the number of frames ({n}) connects it (clips whose frames never become \
         non-trivial neighbours stay apart): use --connect to join the components by their \
         closest frames, or --keep-largest to keep only the largest component"
    )]
    NeverConnected { components: usize, k: usize, n: usize },
    #[error("--connect and --keep-largest exclude each other: choose one")]
    ConnectAndKeepLargest,
    #[error(
        "--connect needs the whole distance matrix (the shortest pair between two components \
         need not be in any frame's neighbour list): rerun the metric stage with --neighbours all"
    )]
    ConnectNeedsMatrix,
}

/// Builds the neighbourhood graph of `d` (METHOD section 4).
pub fn build(d: &Distances, s: &GraphSettings) -> Result<Graph, GraphError> {
    let p = prepare(d, s)?;
    let meta = Meta { n: d.frames, frame_time: d.frame_time, clip_starts: &d.clip_starts };
    build_from(Source::Dense(&d.values), meta, p, s)
}

/// Builds the neighbourhood graph from the nearest-neighbour lists of the metric stage: the
/// same graph as [`build`] on the dense matrix, as long as the lists are long enough
/// (Isomap: `k` at most the neighbours kept; ST-Isomap: enough non-trivial neighbours among
/// them, an error otherwise). Auto k searches only up to the neighbours kept.
pub fn build_from_neighbours(nb: &Neighbours, s: &GraphSettings) -> Result<Graph, GraphError> {
    let p = prepare_settings(s, nb.frame_time)?;
    nb.validate().map_err(GraphError::InvalidNeighbours)?;
    check_frames(nb.frames)?;
    if let KChoice::Fixed(k) = s.k {
        if nb.frames >= 2 && k < nb.frames && k > nb.k {
            return Err(GraphError::KOverNeighbours { k, kept: nb.k });
        }
    }
    let meta = Meta { n: nb.frames, frame_time: nb.frame_time, clip_starts: &nb.clip_starts };
    build_from(Source::Sparse(nb), meta, p, s)
}

/// What a graph needs to know of its input besides the distances.
#[derive(Clone, Copy)]
struct Meta<'a> {
    n: usize,
    frame_time: f64,
    clip_starts: &'a [usize],
}

fn build_from(src: Source, meta: Meta, p: Params, s: &GraphSettings) -> Result<Graph, GraphError> {
    let n = meta.n;
    if n < 2 {
        return Err(GraphError::TooFewFrames(n));
    }
    if let KChoice::Fixed(k) = s.k {
        check_k(k, n)?;
    }
    // Lists of all n - 1 other frames are the whole matrix: the dense rules apply.
    let sparse_kept = match src {
        Source::Sparse(nb) if nb.k < n - 1 => Some(nb.k),
        _ => None,
    };
    let mut st = State::new(src, meta, p);
    let min_k = st.search_min_k(p.kind, Connectivity::Union)?;
    let k = match (s.k, p.kind) {
        (KChoice::Fixed(k), _) => Some(k),
        (KChoice::Auto, Kind::Jenkins) => st.search_min_k(Kind::Isomap, Connectivity::Union)?,
        (KChoice::Auto, _) => min_k,
    };
    // Isomap and reweight are complete graphs at k = n - 1, so only jenkins can miss here;
    // then auto falls back to the largest k and the component check below reports it. Lists
    // that are too short to find the minimum are an error instead: the largest k they allow
    // says nothing about the graph the user asked for.
    let k = match (k, sparse_kept) {
        (Some(k), _) => k,
        (None, None) => n - 1,
        (None, Some(kept)) => return Err(GraphError::NotConnectedWithinNeighbours { kept }),
    };
    let rows = undirected(n, &st.directed(p.kind, k)?);
    // A tiny divisor (c_atn or c_ctn near the smallest positive f64) turns a finite distance
    // into an infinite weight. Refuse it here: a Graph with such a weight fails
    // `Payload::validate`, so it would be written but never read back, and the error would
    // surface in the next stage, blaming the graph file rather than the setting.
    for (i, row) in rows.iter().enumerate() {
        if let Some(&(j, weight)) = row.iter().find(|e| !e.1.is_finite()) {
            let j = j as usize;
            return Err(GraphError::NonFiniteWeight {
                i,
                j,
                weight,
                distance: st.sh.dist(i, j),
                c_atn: p.c_atn,
                c_ctn: p.c_ctn,
            });
        }
    }
    let mut uf = UnionFind::<u32>::new(n);
    let mut components = n;
    for (i, row) in rows.iter().enumerate() {
        for &(j, _) in row {
            if uf.union(i as u32, j) {
                components -= 1;
            }
        }
    }
    let mut rows = rows;
    let frames: Vec<usize> = if components > 1 && s.connect {
        let dense = match st.sh.src {
            Source::Dense(d) => d,
            Source::Sparse(_) => return Err(GraphError::ConnectNeedsMatrix),
        };
        connect_components(&mut rows, dense, &uf.into_labeling());
        (0..n).collect()
    } else if components > 1 {
        if !s.keep_largest {
            return Err(match (min_k, sparse_kept) {
                (Some(min_k), _) => GraphError::Disconnected { components, k, min_k },
                (None, None) => GraphError::NeverConnected { components, k, n },
                (None, Some(kept)) => {
                    GraphError::DisconnectedWithinNeighbours { components, k, kept }
                }
            });
        }
        largest_component(&uf.into_labeling())
    } else {
        (0..n).collect()
    };
    // Renumber: node index of each kept frame (u32::MAX for dropped frames, never read,
    // because a component is closed under edges).
    let mut node = vec![u32::MAX; n];
    for (a, &f) in frames.iter().enumerate() {
        node[f] = a as u32;
    }
    let mut row_offsets = Vec::with_capacity(frames.len() + 1);
    let mut neighbours = Vec::new();
    let mut weights = Vec::new();
    row_offsets.push(0);
    for &f in &frames {
        for &(j, w) in &rows[f] {
            neighbours.push(node[j as usize]);
            weights.push(w);
        }
        row_offsets.push(neighbours.len());
    }
    let st_method = s.method == Method::StIsomap;
    Ok(Graph {
        frames,
        row_offsets,
        neighbours,
        weights,
        method: s.method,
        variant: st_method.then_some(s.variant),
        k,
        min_k: min_k.unwrap_or(0),
        components,
        total_frames: n,
        tvwin: if st_method { p.tvwin } else { 0 },
        frame_time: meta.frame_time,
        clip_starts: meta.clip_starts.to_vec(),
    })
}

/// Joins the components as scikit-learn's Isomap does (`sklearn.utils.graph.
/// _fix_connected_components`): components numbered by their lowest frame, and for every
/// pair of them, component `i` with each earlier `j`, one edge between the closest frames
/// `(a in i, b in j)` (ties: the first in the order of `a`, then `b`), weighted by their
/// distance in `d` (`n x n`). `rows` stay sorted by neighbour.
fn connect_components(rows: &mut [Vec<(u32, f64)>], d: &[f64], labels: &[u32]) {
    let n = rows.len();
    // Union-find labels are representatives; renumber by lowest frame.
    let mut number = std::collections::BTreeMap::new();
    let mut members: Vec<Vec<usize>> = Vec::new();
    for (a, &l) in labels.iter().enumerate() {
        let c = *number.entry(l).or_insert_with(|| {
            members.push(Vec::new());
            members.len() - 1
        });
        members[c].push(a);
    }
    let mut joins = Vec::new();
    for i in 0..members.len() {
        for j in 0..i {
            let mut best = (f64::INFINITY, 0, 0);
            for &a in &members[i] {
                for &b in &members[j] {
                    if d[a * n + b] < best.0 {
                        best = (d[a * n + b], a, b);
                    }
                }
            }
            joins.push(best);
        }
    }
    for (w, a, b) in joins {
        rows[a].push((b as u32, w));
        rows[b].push((a as u32, w));
    }
    for row in rows.iter_mut() {
        row.sort_by_key(|e| e.0);
    }
}

/// The smallest k whose graph is one component under `connectivity` (the k setting is
/// ignored). One frame needs no neighbour: its minimum k is 1.
pub fn min_k(
    d: &Distances,
    s: &GraphSettings,
    connectivity: Connectivity,
) -> Result<usize, GraphError> {
    let p = prepare(d, s)?;
    let n = d.frames;
    if n == 1 {
        return Ok(1);
    }
    let mut st = State::dense(d, p);
    match st.search_min_k(p.kind, connectivity)? {
        Some(k) => Ok(k),
        None => Err(GraphError::NeverConnected {
            components: st.count(p.kind, n - 1, connectivity)?,
            k: n - 1,
            n,
        }),
    }
}

/// The number of components of the graph with `k` under `connectivity` (the k setting and
/// `keep_largest` are ignored): weakly connected components of the union graph for `Union`,
/// strongly connected components of the directed chosen-neighbour graph for `Strong`.
pub fn component_count(
    d: &Distances,
    s: &GraphSettings,
    k: usize,
    connectivity: Connectivity,
) -> Result<usize, GraphError> {
    let p = prepare(d, s)?;
    check_k(k, d.frames)?;
    State::dense(d, p).count(p.kind, k, connectivity)
}

#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum Kind {
    Isomap,
    Jenkins,
    Reweight,
}

/// Settings resolved against the distances.
#[derive(Debug, Clone, Copy)]
struct Params {
    kind: Kind,
    tvwin: usize,
    c_atn: f64,
    c_ctn: f64,
}

fn check_k(k: usize, n: usize) -> Result<(), GraphError> {
    if k == 0 {
        return Err(GraphError::ZeroK);
    }
    if k >= n {
        return Err(GraphError::KTooLarge { k, n });
    }
    Ok(())
}

/// Validates the settings, then the distances, and resolves the defaults.
fn prepare(d: &Distances, s: &GraphSettings) -> Result<Params, GraphError> {
    let p = prepare_settings(s, d.frame_time)?;
    d.validate().map_err(GraphError::InvalidDistances)?;
    let n = d.frames;
    check_frames(n)?;
    for i in 0..n {
        for j in i + 1..n {
            let (a, b) = (d.values[i * n + j], d.values[j * n + i]);
            if a != b {
                return Err(GraphError::InvalidDistances(format!(
                    "not symmetric: D[{i}][{j}] = {a} but D[{j}][{i}] = {b}"
                )));
            }
        }
    }
    Ok(p)
}

fn check_frames(n: usize) -> Result<(), GraphError> {
    if n == 0 {
        return Err(GraphError::NoFrames);
    }
    if n > u32::MAX as usize {
        return Err(GraphError::InvalidDistances(format!("{n} frames is more than supported")));
    }
    Ok(())
}

/// Validates the settings and resolves the defaults against the frame time.
fn prepare_settings(s: &GraphSettings, frame_time: f64) -> Result<Params, GraphError> {
    s.check()?;
    let c_atn = s.effective_c_atn();
    if s.connect && s.keep_largest {
        return Err(GraphError::ConnectAndKeepLargest);
    }
    let kind = match (s.method, s.variant) {
        (Method::Isomap, _) => Kind::Isomap,
        (Method::StIsomap, StVariant::Jenkins) => Kind::Jenkins,
        (Method::StIsomap, StVariant::Reweight) => Kind::Reweight,
    };
    let tvwin = s.tvwin.unwrap_or_else(|| default_tvwin(frame_time));
    Ok(Params { kind, tvwin, c_atn, c_ctn: s.c_ctn })
}

/// The temporal window the settings give at `frame_time`: `tvwin`, or its default.
pub fn resolved_tvwin(s: &GraphSettings, frame_time: f64) -> usize {
    s.tvwin.unwrap_or_else(|| default_tvwin(frame_time))
}

/// Orders `(distance, index)` keys: by distance, ties by lower index. Distances are validated
/// finite, so this is a total order (and -0.0 ties with 0.0).
fn key_cmp(a: &(f64, u32), b: &(f64, u32)) -> Ordering {
    match a.0.partial_cmp(&b.0) {
        Some(Ordering::Less) => Ordering::Less,
        Some(Ordering::Greater) => Ordering::Greater,
        _ => a.1.cmp(&b.1),
    }
}

/// Where the distances come from: the dense matrix, or the metric stage's sorted
/// nearest-neighbour lists (whose every row is already the start of the sorted order).
#[derive(Clone, Copy)]
enum Source<'a> {
    Dense(&'a [f64]),
    Sparse(&'a Neighbours),
}

/// Read-only data shared by all rows.
struct Shared<'a> {
    n: usize,
    src: Source<'a>,
    tvwin: usize,
    clip_start: Vec<bool>,
}

/// Per-row caches: a sorted prefix of the other frames, and the greedy KNTN walk so far.
#[derive(Default)]
struct Row {
    order: Vec<u32>,
    /// Non-trivial neighbours in the order chosen; the first K are KNTN(i, K) for any K,
    /// because the greedy walk does not depend on K (which is also why jenkins
    /// connectivity is monotone in k).
    kntn: Vec<u32>,
    chosen: BTreeSet<u32>,
    walked: usize,
}

/// A row needed more of its sorted order than the neighbour lists hold.
#[derive(Debug, Clone, Copy)]
struct Short {
    frame: usize,
    needed: usize,
}

impl Shared<'_> {
    /// The distance of a pair the graph can ask for: any pair of the dense matrix; for the
    /// lists, a pair in either frame's list or two consecutive frames of a clip.
    fn dist(&self, i: usize, j: usize) -> f64 {
        match self.src {
            Source::Dense(d) => d[i * self.n + j],
            Source::Sparse(nb) => {
                let find = |a: usize, b: usize| {
                    let at = nb.row(a).iter().position(|&x| x as usize == b)?;
                    Some(nb.row_distances(a)[at])
                };
                find(i, j)
                    .or_else(|| find(j, i))
                    .or_else(|| (j == i + 1).then(|| nb.successor[i]))
                    .or_else(|| (i == j + 1).then(|| nb.successor[j]))
                    // Unreachable for lists that passed `validate`: every pair asked for is a
                    // listed neighbour or a time step; NaN would surface as a bad weight.
                    .unwrap_or(f64::NAN)
            }
        }
    }

    /// The number of other frames whose order is known.
    fn order_len(&self) -> usize {
        match self.src {
            Source::Dense(_) => self.n - 1,
            Source::Sparse(nb) => nb.k,
        }
    }

    /// Makes `row.order` hold at least `min(len, n - 1)` nearest other frames, sorted; with
    /// neighbour lists shorter than that, `Short`.
    fn ensure_order(&self, i: usize, row: &mut Row, len: usize) -> Result<(), Short> {
        let want = len.min(self.n - 1);
        if row.order.len() >= want {
            return Ok(());
        }
        let base = match self.src {
            Source::Sparse(nb) => {
                if want > nb.k {
                    return Err(Short { frame: i, needed: want });
                }
                row.order = nb.row(i).to_vec();
                return Ok(());
            }
            Source::Dense(d) => &d[i * self.n..(i + 1) * self.n],
        };
        // Grow geometrically so that walking a row costs O(n log n) in total.
        let new_len = want.max(row.order.len().saturating_mul(2)).max(16).min(self.n - 1);
        let mut cand: Vec<(f64, u32)> =
            base.iter().enumerate().filter(|&(j, _)| j != i).map(|(j, &v)| (v, j as u32)).collect();
        if new_len < cand.len() {
            cand.select_nth_unstable_by(new_len - 1, key_cmp);
            cand.truncate(new_len);
        }
        cand.sort_unstable_by(key_cmp);
        row.order = cand.into_iter().map(|(_, j)| j).collect();
        Ok(())
    }

    /// Extends the greedy non-trivial-neighbour walk of row `i` to `want` neighbours, or
    /// until the candidates run out (all `n - 1` frames: fine; the end of shorter neighbour
    /// lists: `Short`).
    fn ensure_kntn(&self, i: usize, row: &mut Row, want: usize) -> Result<(), Short> {
        while row.kntn.len() < want && row.walked < self.n - 1 {
            if row.walked >= row.order.len() {
                if row.walked >= self.order_len() {
                    return Err(Short { frame: i, needed: want });
                }
                self.ensure_order(i, row, row.walked + 1)?;
            }
            let j = row.order[row.walked];
            row.walked += 1;
            if !self.trivial(i, j as usize, &row.chosen) {
                row.kntn.push(j);
                row.chosen.insert(j);
            }
        }
        Ok(())
    }

    /// Trivial: within the temporal window of `i` or of a neighbour already chosen.
    fn trivial(&self, i: usize, j: usize, chosen: &BTreeSet<u32>) -> bool {
        if i.abs_diff(j) <= self.tvwin {
            return true;
        }
        let lo = j.saturating_sub(self.tvwin) as u32;
        let hi = j.saturating_add(self.tvwin).min(u32::MAX as usize) as u32;
        chosen.range(lo..=hi).next().is_some()
    }

    /// The adjacent temporal neighbours of `i` (never across a clip boundary).
    fn atn(&self, i: usize) -> impl Iterator<Item = usize> + '_ {
        let prev = (i > 0 && !self.clip_start[i]).then(|| i - 1);
        let next = (i + 1 < self.n && !self.clip_start[i + 1]).then_some(i + 1);
        prev.into_iter().chain(next)
    }

    fn is_atn(&self, i: usize, j: usize) -> bool {
        (j + 1 == i && !self.clip_start[i]) || (i + 1 == j && !self.clip_start[j])
    }
}

/// Directed chosen-neighbour lists with edge weights, one per row.
type Adj = Vec<Vec<(u32, f64)>>;

struct State<'a> {
    sh: Shared<'a>,
    p: Params,
    rows: Vec<Row>,
}

impl<'a> State<'a> {
    fn dense(d: &'a Distances, p: Params) -> State<'a> {
        let meta = Meta { n: d.frames, frame_time: d.frame_time, clip_starts: &d.clip_starts };
        State::new(Source::Dense(&d.values), meta, p)
    }

    fn new(src: Source<'a>, meta: Meta, p: Params) -> State<'a> {
        let n = meta.n;
        let mut clip_start = vec![false; n];
        for &c in meta.clip_starts {
            if let Some(b) = clip_start.get_mut(c) {
                *b = true;
            }
        }
        let sh = Shared { n, src, tvwin: p.tvwin, clip_start };
        let rows = (0..n).map(|_| Row::default()).collect();
        State { sh, p, rows }
    }

    /// The error for the first row (lowest frame) whose lists ran out.
    fn short_error(&self, k: usize, shorts: impl Iterator<Item = Short>) -> Option<GraphError> {
        let s = shorts.min_by_key(|s| s.frame)?;
        let kept = self.sh.order_len();
        Some(match self.p.kind {
            Kind::Isomap => GraphError::KOverNeighbours { k, kept },
            _ => GraphError::NeighboursExhausted {
                frame: s.frame,
                kept,
                needed: s.needed,
                k,
                tvwin: self.p.tvwin,
                more: kept.saturating_mul(2).min(self.sh.n - 1),
            },
        })
    }

    /// The directed chosen-neighbour graph of `kind` at `k` (`1 <= k < n`). For jenkins it
    /// holds the ATN edges both ways.
    fn directed(&mut self, kind: Kind, k: usize) -> Result<Adj, GraphError> {
        let sh = &self.sh;
        let (c_atn, c_ctn) = (self.p.c_atn, self.p.c_ctn);
        let lists: Vec<Result<Vec<(u32, f64)>, Short>> = match kind {
            Kind::Isomap => self
                .rows
                .par_iter_mut()
                .enumerate()
                .map(|(i, row)| {
                    sh.ensure_order(i, row, k)?;
                    Ok(row.order[..k].iter().map(|&j| (j, sh.dist(i, j as usize))).collect())
                })
                .collect(),
            Kind::Jenkins => {
                let big_k = k - 1;
                self.rows
                    .par_iter_mut()
                    .enumerate()
                    .map(|(i, row)| {
                        sh.ensure_kntn(i, row, big_k)?;
                        let atn = sh.atn(i).map(|j| (j as u32, sh.dist(i, j) / c_atn));
                        let m = big_k.min(row.kntn.len());
                        let kntn =
                            row.kntn[..m].iter().map(|&j| (j, sh.dist(i, j as usize) / c_ctn));
                        Ok(atn.chain(kntn).collect())
                    })
                    .collect()
            }
            Kind::Reweight => {
                let walked: Vec<Result<(), Short>> = self
                    .rows
                    .par_iter_mut()
                    .enumerate()
                    .map(|(i, row)| sh.ensure_kntn(i, row, k))
                    .collect();
                if let Some(e) = self.short_error(k, walked.into_iter().filter_map(Result::err)) {
                    return Err(e);
                }
                let sh = &self.sh;
                let mut incoming: Vec<Vec<u32>> = vec![Vec::new(); sh.n];
                for (i, row) in self.rows.iter().enumerate() {
                    for &j in &row.kntn[..k.min(row.kntn.len())] {
                        incoming[j as usize].push(i as u32);
                    }
                }
                self.rows
                    .par_iter_mut()
                    .zip(incoming.par_iter())
                    .enumerate()
                    .map(|(i, (row, inc))| {
                        // The reweighted entries of row i of D'; every other entry is D_ij,
                        // whose order among themselves is the cached order of row i.
                        let mut m: Vec<(u32, f64)> =
                            sh.atn(i).map(|j| (j as u32, sh.dist(i, j) / c_atn)).collect();
                        let own = &row.kntn[..k.min(row.kntn.len())];
                        for &j in own.iter().chain(inc) {
                            if !sh.is_atn(i, j as usize) {
                                m.push((j, sh.dist(i, j as usize) / c_ctn));
                            }
                        }
                        m.sort_unstable_by_key(|e| e.0);
                        m.dedup_by_key(|e| e.0);
                        // The k nearest plain entries are among the first k + |m| of the
                        // order; lists hold at least k + 1 (the walk above read past k), and
                        // whatever they hold beyond is enough when it has k plain entries.
                        let want = (k + m.len()).min(sh.order_len());
                        sh.ensure_order(i, row, want)?;
                        let mut cand: Vec<(f64, u32)> = m.iter().map(|&(j, w)| (w, j)).collect();
                        let plain: Vec<u32> = row
                            .order
                            .iter()
                            .filter(|&&j| m.binary_search_by_key(&j, |e| e.0).is_err())
                            .take(k)
                            .copied()
                            .collect();
                        if plain.len() < k && row.order.len() < sh.n - 1 {
                            return Err(Short { frame: i, needed: k + m.len() });
                        }
                        cand.extend(plain.iter().map(|&j| (sh.dist(i, j as usize), j)));
                        cand.sort_unstable_by(key_cmp);
                        cand.truncate(k);
                        Ok(cand.into_iter().map(|(w, j)| (j, w)).collect())
                    })
                    .collect()
            }
        };
        let shorts = lists.iter().filter_map(|r| r.as_ref().err().copied());
        if let Some(e) = self.short_error(k, shorts) {
            return Err(e);
        }
        Ok(lists.into_iter().filter_map(Result::ok).collect())
    }

    /// Components of the graph of `kind` at `k` under `connectivity`.
    fn count(
        &mut self,
        kind: Kind,
        k: usize,
        connectivity: Connectivity,
    ) -> Result<usize, GraphError> {
        let n = self.sh.n;
        let adj = self.directed(kind, k)?;
        Ok(match connectivity {
            Connectivity::Union => {
                let mut uf = UnionFind::<u32>::new(n);
                let mut components = n;
                for (i, list) in adj.iter().enumerate() {
                    for &(j, _) in list {
                        if uf.union(i as u32, j) {
                            components -= 1;
                        }
                    }
                }
                components
            }
            Connectivity::Strong => {
                let mut g =
                    DiGraph::<(), (), u32>::with_capacity(n, adj.iter().map(Vec::len).sum());
                for _ in 0..n {
                    g.add_node(());
                }
                for (i, list) in adj.iter().enumerate() {
                    for &(j, _) in list {
                        g.add_edge((i as u32).into(), j.into(), ());
                    }
                }
                petgraph::algo::kosaraju_scc(&g).len()
            }
        })
    }

    /// The smallest k in `1..n` with one component, `None` if there is none (`n >= 2`); with
    /// neighbour lists, the smallest up to the neighbours kept.
    ///
    /// Isomap and jenkins graphs at k are subgraphs of those at k + 1 (nested kNN prefixes,
    /// nested greedy KNTN prefixes, fixed ATN edges), under either connectivity, so a
    /// galloping then binary search is exact; galloping keeps the probed k, and so the
    /// sorted prefixes, small. Reweight is not monotone (the KNTN set, hence D', changes
    /// with k, and a pair among the k nearest at k can drop out at k + 1), so it is scanned
    /// upward from 1.
    fn search_min_k(
        &mut self,
        kind: Kind,
        connectivity: Connectivity,
    ) -> Result<Option<usize>, GraphError> {
        let n = self.sh.n;
        if n < 2 {
            return Ok(Some(1));
        }
        let max_k = match self.sh.src {
            Source::Dense(_) => n - 1,
            // Isomap can probe every k the lists hold; ST-Isomap needs lists longer than k
            // (the trivial neighbours are skipped), so a probe past them is an error that
            // ends the search rather than a disconnected graph.
            Source::Sparse(nb) => nb.k,
        };
        if kind == Kind::Reweight {
            for k in 1..=max_k {
                if self.count(kind, k, connectivity)? == 1 {
                    return Ok(Some(k));
                }
            }
            return Ok(None);
        }
        let mut lo = 0; // largest k known not to connect (0: none probed)
        let mut k = 1;
        let mut hi = loop {
            if self.count(kind, k, connectivity)? == 1 {
                break k;
            }
            lo = k;
            if k == max_k {
                return Ok(None);
            }
            k = k.saturating_mul(2).min(max_k);
        };
        while hi - lo > 1 {
            let mid = lo + (hi - lo) / 2;
            if self.count(kind, mid, connectivity)? == 1 {
                hi = mid;
            } else {
                lo = mid;
            }
        }
        Ok(Some(hi))
    }
}

/// Union-symmetrises a directed graph: rows sorted by neighbour, no duplicates, and where
/// a pair was chosen more than once (both directions, or as ATN and KNTN) the larger
/// weight wins.
fn undirected(n: usize, adj: &Adj) -> Vec<Vec<(u32, f64)>> {
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for (i, list) in adj.iter().enumerate() {
        for &(j, w) in list {
            rows[i].push((j, w));
            rows[j as usize].push((i as u32, w));
        }
    }
    for row in &mut rows {
        row.sort_unstable_by(|a, b| a.0.cmp(&b.0).then(a.1.total_cmp(&b.1)));
        // Keep the last (largest) weight of each neighbour.
        let mut out: Vec<(u32, f64)> = Vec::with_capacity(row.len());
        for &(j, w) in row.iter() {
            match out.last_mut() {
                Some(last) if last.0 == j => last.1 = w,
                _ => out.push((j, w)),
            }
        }
        *row = out;
    }
    rows
}

/// The frames of the largest component (ties: the one holding the lowest frame), ascending.
fn largest_component(labels: &[u32]) -> Vec<usize> {
    let n = labels.len();
    let mut size = vec![0usize; n];
    for &l in labels {
        size[l as usize] += 1;
    }
    let mut seen = vec![false; n];
    let mut best: Option<(usize, u32)> = None;
    // Labels are met in the order of their lowest frame; only a strictly larger size
    // replaces the best, so ties keep the component with the lowest frame.
    for &l in labels {
        if !std::mem::replace(&mut seen[l as usize], true)
            && best.is_none_or(|(s, _)| size[l as usize] > s)
        {
            best = Some((size[l as usize], l));
        }
    }
    match best {
        Some((_, b)) => (0..n).filter(|&i| labels[i] == b).collect(),
        None => Vec::new(),
    }
}

#[cfg(test)]
mod tests;
