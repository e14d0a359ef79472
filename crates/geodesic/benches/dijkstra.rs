//! Criterion benches of the geodesic stage, and a priority-queue study for its Dijkstra.
//!
//! `stage/*`: the public entry points on the synthetic graph of `synthetic` (all pairs at
//! n = 3000, 100 landmarks at n = 20000). `queue/<variant>/<n>`: one single-source Dijkstra
//! from node 0 with each queue, on both synthetic graphs and on `RESEQ_BENCH_GRAPH` when
//! set. `binary_lazy` is a copy of the stage's `dijkstra` before issue 12 (std `BinaryHeap`,
//! stale entries skipped on pop), `packed_decrease_key` of the stage's queue now; the others
//! must give the same distances bit for bit, which the setup asserts before anything is timed.
//!
//! `paired` (only when the filter is `paired`, it takes minutes): the stage's
//! `all_pairs_f32` against `baseline::all_pairs_f32` (the implementation before the packed
//! queue), alternated round by round in one process so that load from other work on the
//! machine hits both alike; medians of each and the median of the per-round ratios. On the
//! synthetic graph of 12,000 nodes and, when `RESEQ_BENCH_GRAPH` names a graph.art (for
//! example the one `reseq run` writes), on that graph too. Both must give the same bits.
//!
//! Run: `cargo bench -p reseq-geodesic --bench dijkstra -- --warm-up-time 1 --measurement-time 5`
//! and `RESEQ_BENCH_GRAPH=DIR/graph.art cargo bench -p reseq-geodesic --bench dijkstra -- paired`

use criterion::{black_box, criterion_group, criterion_main, BenchmarkId, Criterion};
use radix_heap::RadixHeapMap;
use reseq_artifacts::Graph;
use std::cmp::{Ordering, Reverse};
use std::collections::BinaryHeap;

mod synthetic;

/// A single-source shortest-path routine with its reusable queue state.
trait Queue {
    const NAME: &'static str;
    fn new(n: usize) -> Self;
    /// Distances from `src` into `dist` (length n, filled with infinity).
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]);
}

// ---- (a) the stage's queue: std BinaryHeap, lazy deletion -------------------------------

#[derive(Clone, Copy)]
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

struct BinaryLazy(BinaryHeap<Entry>);

impl Queue for BinaryLazy {
    const NAME: &'static str = "binary_lazy";
    fn new(_: usize) -> Self {
        BinaryLazy(BinaryHeap::new())
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        let heap = &mut self.0;
        heap.clear();
        dist[src] = 0.0;
        heap.push(Entry { dist: 0.0, node: src as u32 });
        while let Some(Entry { dist: d, node }) = heap.pop() {
            let a = node as usize;
            if d > dist[a] {
                continue;
            }
            for (b, w) in g.edges(a) {
                let nd = d + w;
                if nd < dist[b] {
                    dist[b] = nd;
                    heap.push(Entry { dist: nd, node: b as u32 });
                }
            }
        }
    }
}

// ---- (b) D-ary heap with decrease-key over node positions -------------------------------

const ABSENT: u32 = u32::MAX;

/// An implicit D-ary min-heap of `(distance, node)`, each node at most once, `pos[node]` its
/// slot (or `ABSENT`), so an improved distance moves the node up instead of adding an entry.
struct DaryHeap<const D: usize> {
    heap: Vec<(f64, u32)>,
    pos: Vec<u32>,
}

fn less(x: (f64, u32), y: (f64, u32)) -> bool {
    x.0 < y.0 || (x.0 == y.0 && x.1 < y.1)
}

impl<const D: usize> DaryHeap<D> {
    fn sift_up(&mut self, mut i: usize) {
        let item = self.heap[i];
        while i > 0 {
            let p = (i - 1) / D;
            if !less(item, self.heap[p]) {
                break;
            }
            self.heap[i] = self.heap[p];
            self.pos[self.heap[i].1 as usize] = i as u32;
            i = p;
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    fn sift_down(&mut self, mut i: usize) {
        let item = self.heap[i];
        let len = self.heap.len();
        loop {
            let first = D * i + 1;
            if first >= len {
                break;
            }
            let mut m = first;
            for c in first + 1..(first + D).min(len) {
                if less(self.heap[c], self.heap[m]) {
                    m = c;
                }
            }
            if !less(self.heap[m], item) {
                break;
            }
            self.heap[i] = self.heap[m];
            self.pos[self.heap[i].1 as usize] = i as u32;
            i = m;
        }
        self.heap[i] = item;
        self.pos[item.1 as usize] = i as u32;
    }

    fn pop(&mut self) -> Option<(f64, u32)> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        if !self.heap.is_empty() {
            self.heap[0] = last;
            self.sift_down(0);
        }
        self.pos[top.1 as usize] = ABSENT;
        Some(top)
    }

    /// Insert `node`, or lower its key if it is already queued.
    fn push_or_decrease(&mut self, node: u32, d: f64) {
        let at = self.pos[node as usize];
        if at == ABSENT {
            self.heap.push((d, node));
            self.sift_up(self.heap.len() - 1);
        } else {
            self.heap[at as usize].0 = d;
            self.sift_up(at as usize);
        }
    }
}

impl<const D: usize> Queue for DaryHeap<D> {
    const NAME: &'static str = if D == 2 { "binary_decrease_key" } else { "4ary_decrease_key" };
    fn new(n: usize) -> Self {
        DaryHeap { heap: Vec::new(), pos: vec![ABSENT; n] }
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        // Every popped node is reset to ABSENT, so `pos` is all ABSENT again after a run.
        self.heap.clear();
        dist[src] = 0.0;
        self.push_or_decrease(src as u32, 0.0);
        while let Some((d, a)) = self.pop() {
            // A settled node b has dist[b] <= d <= d + w, so it is never queued again.
            for (b, w) in g.edges(a as usize) {
                let nd = d + w;
                if nd < dist[b] {
                    dist[b] = nd;
                    self.push_or_decrease(b as u32, nd);
                }
            }
        }
    }
}

// ---- (c) radix heap (monotone queue), lazy deletion --------------------------------------

/// `radix-heap` keyed on the bits of the distance: for finite non-negative f64 the bit
/// pattern orders like the value, and Dijkstra's keys are monotone (d + w >= d), which is
/// all a radix heap needs. `Reverse` makes its max-heap a min-heap.
struct RadixLazy(RadixHeapMap<Reverse<u64>, u32>);

impl Queue for RadixLazy {
    const NAME: &'static str = "radix_lazy";
    fn new(_: usize) -> Self {
        RadixLazy(RadixHeapMap::new())
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        let heap = &mut self.0;
        heap.clear();
        dist[src] = 0.0;
        heap.push(Reverse(0.0f64.to_bits()), src as u32);
        while let Some((Reverse(bits), node)) = heap.pop() {
            let (d, a) = (f64::from_bits(bits), node as usize);
            if d > dist[a] {
                continue;
            }
            for (b, w) in g.edges(a) {
                let nd = d + w;
                if nd < dist[b] {
                    dist[b] = nd;
                    heap.push(Reverse(nd.to_bits()), b as u32);
                }
            }
        }
    }
}

// ---- (d) pairing heap in an arena, lazy deletion -----------------------------------------

const NIL: u32 = u32::MAX;

#[derive(Clone, Copy)]
struct PairNode {
    key: (f64, u32),
    child: u32,
    sibling: u32,
}

/// A pairing min-heap whose nodes live in one Vec (cleared per source): push is a meld with
/// the root, pop the standard two-pass pairing of the root's children.
struct PairingLazy {
    nodes: Vec<PairNode>,
    root: u32,
    scratch: Vec<u32>,
}

impl PairingLazy {
    fn meld(&mut self, a: u32, b: u32) -> u32 {
        let (a, b) = if less(self.nodes[b as usize].key, self.nodes[a as usize].key) {
            (b, a)
        } else {
            (a, b)
        };
        self.nodes[b as usize].sibling = self.nodes[a as usize].child;
        self.nodes[a as usize].child = b;
        a
    }

    fn push(&mut self, key: (f64, u32)) {
        let i = self.nodes.len() as u32;
        self.nodes.push(PairNode { key, child: NIL, sibling: NIL });
        self.root = if self.root == NIL { i } else { self.meld(self.root, i) };
    }

    fn pop(&mut self) -> Option<(f64, u32)> {
        if self.root == NIL {
            return None;
        }
        let top = self.nodes[self.root as usize];
        // First pass: meld the children in pairs, left to right.
        self.scratch.clear();
        let mut c = top.child;
        while c != NIL {
            let next = self.nodes[c as usize].sibling;
            self.nodes[c as usize].sibling = NIL;
            if next == NIL {
                self.scratch.push(c);
                break;
            }
            let after = self.nodes[next as usize].sibling;
            self.nodes[next as usize].sibling = NIL;
            let m = self.meld(c, next);
            self.scratch.push(m);
            c = after;
        }
        // Second pass: meld the pairs right to left.
        let mut root = NIL;
        while let Some(h) = self.scratch.pop() {
            root = if root == NIL { h } else { self.meld(h, root) };
        }
        self.root = root;
        Some(top.key)
    }
}

impl Queue for PairingLazy {
    const NAME: &'static str = "pairing_lazy";
    fn new(_: usize) -> Self {
        PairingLazy { nodes: Vec::new(), root: NIL, scratch: Vec::new() }
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        self.nodes.clear();
        self.root = NIL;
        dist[src] = 0.0;
        self.push((0.0, src as u32));
        while let Some((d, node)) = self.pop() {
            let a = node as usize;
            if d > dist[a] {
                continue;
            }
            for (b, w) in g.edges(a) {
                let nd = d + w;
                if nd < dist[b] {
                    dist[b] = nd;
                    self.push((nd, b as u32));
                }
            }
        }
    }
}

// ---- (e) packed u64 entries: the stage's queue since this change -------------------------

/// `(top 32 bits of the f64 distance) << 32 | node`: see `entry` in the stage.
fn packed(d: f64, node: u32) -> Reverse<u64> {
    Reverse((d.to_bits() >> 32) << 32 | u64::from(node))
}

struct PackedLazy(BinaryHeap<Reverse<u64>>);

impl Queue for PackedLazy {
    const NAME: &'static str = "packed_lazy";
    fn new(_: usize) -> Self {
        PackedLazy(BinaryHeap::new())
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        let heap = &mut self.0;
        heap.clear();
        dist[src] = 0.0;
        heap.push(packed(0.0, src as u32));
        while let Some(Reverse(key)) = heap.pop() {
            let a = key as u32 as usize;
            let d = dist[a];
            if d.to_bits() >> 32 != key >> 32 {
                continue;
            }
            let (lo, hi) = (g.row_offsets[a], g.row_offsets[a + 1]);
            for (&b, &w) in g.neighbours[lo..hi].iter().zip(&g.weights[lo..hi]) {
                let nd = d + w;
                if nd < dist[b as usize] {
                    dist[b as usize] = nd;
                    heap.push(packed(nd, b));
                }
            }
        }
    }
}

/// The same queue, relaxation without a branch on the comparison: every candidate is written
/// to a buffer and the count advanced by the comparison's outcome, then the buffer pushed.
struct PackedBranchless(BinaryHeap<Reverse<u64>>, Vec<u64>);

impl Queue for PackedBranchless {
    const NAME: &'static str = "packed_branchless";
    fn new(_: usize) -> Self {
        PackedBranchless(BinaryHeap::new(), Vec::new())
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        let (heap, buf) = (&mut self.0, &mut self.1);
        heap.clear();
        dist[src] = 0.0;
        heap.push(packed(0.0, src as u32));
        while let Some(Reverse(key)) = heap.pop() {
            let a = key as u32 as usize;
            let d = dist[a];
            if d.to_bits() >> 32 != key >> 32 {
                continue;
            }
            let (lo, hi) = (g.row_offsets[a], g.row_offsets[a + 1]);
            buf.clear();
            buf.resize(hi - lo, 0);
            let mut len = 0;
            for (&b, &w) in g.neighbours[lo..hi].iter().zip(&g.weights[lo..hi]) {
                let nd = d + w;
                let old = dist[b as usize];
                let better = nd < old;
                dist[b as usize] = if better { nd } else { old };
                buf[len] = packed(nd, b).0;
                len += better as usize;
            }
            for &k in &buf[..len] {
                heap.push(Reverse(k));
            }
        }
    }
}

/// A hand-written 4-ary min-heap of packed u64 entries, lazy deletion.
struct Packed4(Vec<u64>);

impl Packed4 {
    fn push(&mut self, k: u64) {
        let h = &mut self.0;
        let mut i = h.len();
        h.push(k);
        while i > 0 {
            let p = (i - 1) / 4;
            if h[p] <= k {
                break;
            }
            h[i] = h[p];
            i = p;
        }
        h[i] = k;
    }
    fn pop(&mut self) -> Option<u64> {
        let h = &mut self.0;
        let top = *h.first()?;
        let last = h.pop()?;
        let len = h.len();
        if len > 0 {
            let mut i = 0;
            loop {
                let c = 4 * i + 1;
                if c >= len {
                    break;
                }
                let mut m = c;
                for j in c + 1..(c + 4).min(len) {
                    if h[j] < h[m] {
                        m = j;
                    }
                }
                if h[m] >= last {
                    break;
                }
                h[i] = h[m];
                i = m;
            }
            h[i] = last;
        }
        Some(top)
    }
}

impl Queue for Packed4 {
    const NAME: &'static str = "packed_4ary";
    fn new(_: usize) -> Self {
        Packed4(Vec::new())
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        self.0.clear();
        dist[src] = 0.0;
        self.push(packed(0.0, src as u32).0);
        while let Some(key) = self.pop() {
            let a = key as u32 as usize;
            let d = dist[a];
            if d.to_bits() >> 32 != key >> 32 {
                continue;
            }
            let (lo, hi) = (g.row_offsets[a], g.row_offsets[a + 1]);
            for (&b, &w) in g.neighbours[lo..hi].iter().zip(&g.weights[lo..hi]) {
                let nd = d + w;
                if nd < dist[b as usize] {
                    dist[b as usize] = nd;
                    self.push(packed(nd, b).0);
                }
            }
        }
    }
}

/// A binary min-heap of packed u64 entries with decrease-key over node positions: each node
/// queued at most once, so no stale pops.
struct PackedDecrease {
    heap: Vec<u64>,
    pos: Vec<u32>,
}

impl PackedDecrease {
    fn sift_up(&mut self, mut i: usize, k: u64) {
        while i > 0 {
            let p = (i - 1) / 2;
            let up = self.heap[p];
            if up <= k {
                break;
            }
            self.heap[i] = up;
            self.pos[up as u32 as usize] = i as u32;
            i = p;
        }
        self.heap[i] = k;
        self.pos[k as u32 as usize] = i as u32;
    }
    fn pop(&mut self) -> Option<u64> {
        let top = *self.heap.first()?;
        let last = self.heap.pop()?;
        self.pos[top as u32 as usize] = ABSENT;
        let len = self.heap.len();
        if len > 0 {
            // Down to the bottom along the smaller children, then up (as std's BinaryHeap).
            let mut i = 0;
            let mut c = 1;
            while c + 1 < len {
                c += (self.heap[c + 1] < self.heap[c]) as usize;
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

impl Queue for PackedDecrease {
    const NAME: &'static str = "packed_decrease_key";
    fn new(n: usize) -> Self {
        PackedDecrease { heap: Vec::new(), pos: vec![ABSENT; n] }
    }
    fn run(&mut self, g: &Graph, src: usize, dist: &mut [f64]) {
        // Every popped node is reset to ABSENT, so `pos` is all ABSENT again after a run.
        self.heap.clear();
        dist[src] = 0.0;
        self.heap.push(0);
        self.sift_up(0, packed(0.0, src as u32).0);
        while let Some(key) = self.pop() {
            let a = key as u32 as usize;
            let d = dist[a];
            let (lo, hi) = (g.row_offsets[a], g.row_offsets[a + 1]);
            for (&b, &w) in g.neighbours[lo..hi].iter().zip(&g.weights[lo..hi]) {
                let nd = d + w;
                if nd < dist[b as usize] {
                    dist[b as usize] = nd;
                    let k = packed(nd, b).0;
                    let at = self.pos[b as usize];
                    if at == ABSENT {
                        self.heap.push(k);
                        self.sift_up(self.heap.len() - 1, k);
                    } else {
                        self.sift_up(at as usize, k);
                    }
                }
            }
        }
    }
}

// ---- harness -----------------------------------------------------------------------------

fn distances<Q: Queue>(q: &mut Q, g: &Graph, src: usize) -> Vec<f64> {
    let mut dist = vec![f64::INFINITY; g.nodes()];
    q.run(g, src, &mut dist);
    dist
}

/// A variant that does not reproduce the stage's distances bit for bit must not be timed.
fn assert_same<Q: Queue>(g: &Graph) {
    let n = g.nodes();
    let (mut reference, mut q) = (BinaryLazy::new(n), Q::new(n));
    for src in [0, n / 3, n - 1] {
        let want = distances(&mut reference, g, src);
        let got = distances(&mut q, g, src);
        assert!(want.iter().all(|d| d.is_finite()), "the bench graph is disconnected");
        let same = want.iter().zip(&got).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "{} differs from binary_lazy from source {src} at n = {n}", Q::NAME);
    }
}

fn bench_queue<Q: Queue>(c: &mut Criterion, g: &Graph) {
    assert_same::<Q>(g);
    let n = g.nodes();
    let mut q = Q::new(n);
    let mut dist = vec![f64::INFINITY; n];
    c.bench_with_input(BenchmarkId::new(format!("queue/{}", Q::NAME), n), g, |bench, g| {
        bench.iter(|| {
            dist.fill(f64::INFINITY);
            q.run(g, 0, &mut dist);
            black_box(dist[n - 1])
        })
    });
}

/// `packed_decrease_key` over rows whose weights are stored in f32 (summed in f64): the
/// distances must be the bits of `binary_lazy` on the graph with its weights so rounded.
fn bench_f32_weights(c: &mut Criterion, g: &Graph) {
    let n = g.nodes();
    let weights: Vec<f32> = g.weights.iter().map(|&w| w as f32).collect();
    let mut rounded = g.clone();
    rounded.weights = weights.iter().map(|&w| f64::from(w)).collect();
    let run = |q: &mut PackedDecrease, src: usize, dist: &mut [f64]| {
        q.heap.clear();
        dist[src] = 0.0;
        q.heap.push(0);
        q.sift_up(0, packed(0.0, src as u32).0);
        while let Some(key) = q.pop() {
            let a = key as u32 as usize;
            let d = dist[a];
            let (lo, hi) = (g.row_offsets[a], g.row_offsets[a + 1]);
            for (&b, &w) in g.neighbours[lo..hi].iter().zip(&weights[lo..hi]) {
                let nd = d + f64::from(w);
                if nd < dist[b as usize] {
                    dist[b as usize] = nd;
                    let k = packed(nd, b).0;
                    let at = q.pos[b as usize];
                    if at == ABSENT {
                        q.heap.push(k);
                        q.sift_up(q.heap.len() - 1, k);
                    } else {
                        q.sift_up(at as usize, k);
                    }
                }
            }
        }
    };
    let mut q = PackedDecrease::new(n);
    let mut dist = vec![f64::INFINITY; n];
    for src in [0, n / 3, n - 1] {
        let want = distances(&mut BinaryLazy::new(n), &rounded, src);
        dist.fill(f64::INFINITY);
        run(&mut q, src, &mut dist);
        let same = want.iter().zip(&dist).all(|(a, b)| a.to_bits() == b.to_bits());
        assert!(same, "f32 weights differ from binary_lazy on the rounded graph at n = {n}");
    }
    c.bench_function(&format!("queue/packed_decrease_key_f32_weights/{n}"), |b| {
        b.iter(|| {
            dist.fill(f64::INFINITY);
            run(&mut q, 0, &mut dist);
            black_box(dist[n - 1])
        })
    });
}

/// `packed_decrease_key` on the graph renumbered in breadth-first order from node 0 (each
/// row's neighbours sorted), from the renumbered node 0: the distances are those of the
/// original graph, permuted.
fn bench_bfs_order(c: &mut Criterion, g: &Graph) {
    let n = g.nodes();
    let mut order = Vec::with_capacity(n);
    let mut new_of = vec![u32::MAX; n];
    for start in 0..n {
        if new_of[start] != u32::MAX {
            continue;
        }
        new_of[start] = order.len() as u32;
        order.push(start);
        let mut head = order.len() - 1;
        while head < order.len() {
            let a = order[head];
            head += 1;
            for (b, _) in g.edges(a) {
                if new_of[b] == u32::MAX {
                    new_of[b] = order.len() as u32;
                    order.push(b);
                }
            }
        }
    }
    let mut p = g.clone();
    let (mut offsets, mut targets, mut weights) = (vec![0], Vec::new(), Vec::new());
    for &old in &order {
        let mut row: Vec<(u32, f64)> = g.edges(old).map(|(b, w)| (new_of[b], w)).collect();
        row.sort_by_key(|e| e.0);
        targets.extend(row.iter().map(|e| e.0));
        weights.extend(row.iter().map(|e| e.1));
        offsets.push(targets.len());
    }
    (p.row_offsets, p.neighbours, p.weights) = (offsets, targets, weights);
    let mut q = PackedDecrease::new(n);
    let want = distances(&mut BinaryLazy::new(n), g, 0);
    let got = distances(&mut q, &p, new_of[0] as usize);
    let same = (0..n).all(|v| want[v].to_bits() == got[new_of[v] as usize].to_bits());
    assert!(same, "the renumbered graph gives other distances at n = {n}");
    let mut dist = vec![f64::INFINITY; n];
    let src = new_of[0] as usize;
    c.bench_function(&format!("queue/packed_decrease_key_bfs_order/{n}"), |b| {
        b.iter(|| {
            dist.fill(f64::INFINITY);
            q.run(&p, src, &mut dist);
            black_box(dist[n - 1])
        })
    });
}

/// Alternates baseline (a Dijkstra from every node, `all_pairs_f32_every_row`) and new (the
/// stage's `all_pairs_f32`, through separators) `rounds` times on `g`, printing the medians.
fn paired(name: &str, g: &Graph, rounds: usize) {
    use std::time::Instant;
    let (mut old, mut new, mut ratio) = (Vec::new(), Vec::new(), Vec::new());
    for round in 0..rounds {
        let t = Instant::now();
        let a = reseq_geodesic::all_pairs_f32_every_row(g).expect("baseline");
        let ta = t.elapsed().as_secs_f64();
        drop(a);
        let t = Instant::now();
        let b = reseq_geodesic::all_pairs_f32(g).expect("new");
        let tb = t.elapsed().as_secs_f64();
        if round == 0 {
            // Checked outside the timing, once: rerun the baseline. Both are within 2^-24
            // (+1e-12) relative of the f64 matrix, so within one f32 step of each other.
            let a = reseq_geodesic::all_pairs_f32_every_row(g).expect("baseline");
            assert_eq!(a.values.len(), b.values.len());
            let mut differ = 0usize;
            for (&x, &y) in a.values.iter().zip(&b.values) {
                let step = f64::from(x.max(y)) * 2f64.powi(-23);
                assert!(f64::from((x - y).abs()) <= step, "{name}: {x} and {y}");
                differ += usize::from(x.to_bits() != y.to_bits());
            }
            eprintln!(
                "paired {name}: {differ} of {} entries differ by one f32 step",
                a.values.len()
            );
        }
        drop(b);
        eprintln!("paired {name} round {round}: baseline {ta:.3} s, new {tb:.3} s");
        old.push(ta);
        new.push(tb);
        ratio.push(tb / ta);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let n = g.nodes();
    eprintln!(
        "paired {name} ({n} nodes, {} undirected edges, {rounds} rounds): baseline median {:.3} s, \
         new median {:.3} s, median ratio new/baseline {:.3}",
        g.neighbours.len() / 2,
        median(&mut old),
        median(&mut new),
        median(&mut ratio)
    );
}

fn benches(c: &mut Criterion) {
    if std::env::args().skip(1).any(|a| a == "paired") {
        let rounds = 5;
        if let Some(path) = std::env::var_os("RESEQ_BENCH_GRAPH") {
            let (_, g, _) = reseq_artifacts::read::<Graph>(std::path::Path::new(&path))
                .expect("RESEQ_BENCH_GRAPH names a readable graph.art");
            paired("library", &g, rounds);
        }
        paired("synthetic", &synthetic::bench_graph(12000), rounds);
        return;
    }
    let small = synthetic::bench_graph(3000);
    let large = synthetic::bench_graph(20000);
    for g in [&small, &large] {
        let edges = g.neighbours.len() / 2;
        eprintln!("bench graph: {} nodes, {edges} undirected edges", g.nodes());
    }

    {
        let mut stage = c.benchmark_group("stage");
        stage.sample_size(10);
        stage.bench_function("all_pairs/3000", |b| {
            b.iter(|| reseq_geodesic::all_pairs(black_box(&small)).map(|g| g.values.len()))
        });
        stage.bench_function("landmarks100/20000", |b| {
            b.iter(|| {
                reseq_geodesic::landmarks(
                    black_box(&large),
                    100,
                    reseq_geodesic::LandmarkChoice::MaxMin,
                )
                .map(|g| g.values.len())
            })
        });
        stage.finish();
    }

    let library = std::env::var_os("RESEQ_BENCH_GRAPH").map(|path| {
        let (_, g, _) = reseq_artifacts::read::<Graph>(std::path::Path::new(&path))
            .expect("RESEQ_BENCH_GRAPH names a readable graph.art");
        g
    });
    for g in [&small, &large].into_iter().chain(library.as_ref()) {
        bench_queue::<BinaryLazy>(c, g);
        bench_queue::<DaryHeap<2>>(c, g);
        bench_queue::<DaryHeap<4>>(c, g);
        bench_queue::<RadixLazy>(c, g);
        bench_queue::<PairingLazy>(c, g);
        bench_queue::<PackedLazy>(c, g);
        bench_queue::<PackedBranchless>(c, g);
        bench_queue::<Packed4>(c, g);
        bench_queue::<PackedDecrease>(c, g);
        bench_f32_weights(c, g);
        bench_bfs_order(c, g);
    }
}

criterion_group!(dijkstra, benches);
criterion_main!(dijkstra);
