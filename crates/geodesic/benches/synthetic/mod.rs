//! A deterministic synthetic neighbourhood graph for the micro-benchmarks, shaped like the
//! graphs the pipeline builds from mocap: frames in time order along a long closed curve in
//! 10 dimensions (integer frequencies, so it closes like a gait cycle), thickened by
//! Gaussian noise so that the union-kNN graph is a tube a few nodes across rather than a
//! chain, with Euclidean edge weights.
//!
//! Shared by the geodesic and the MDS benches (the MDS bench includes this file by path, so
//! that reseq-mds need not depend on another stage crate, not even as a dev-dependency);
//! each bench uses a part of it.
#![allow(dead_code)]

use rayon::prelude::*;
use reseq_artifacts::{Graph, Method};
use std::cmp::Ordering;
use std::collections::BinaryHeap;

/// Dimension of the points.
pub const DIM: usize = 10;
/// Neighbours per node before the union.
pub const K: usize = 10;
/// Standard deviation of the noise in every coordinate.
const NOISE: f64 = 0.02;

/// xorshift64*: a tiny seeded generator, so the benches need no `rand`.
struct XorShift(u64);

impl XorShift {
    fn next_u64(&mut self) -> u64 {
        self.0 ^= self.0 >> 12;
        self.0 ^= self.0 << 25;
        self.0 ^= self.0 >> 27;
        self.0.wrapping_mul(0x2545_f491_4f6c_dd1d)
    }
    /// Uniform in (0, 1].
    fn uniform(&mut self) -> f64 {
        ((self.next_u64() >> 11) + 1) as f64 / (1u64 << 53) as f64
    }
    /// Standard normal (Box-Muller; the second value is dropped, simplicity over speed).
    fn normal(&mut self) -> f64 {
        let (u, v) = (self.uniform(), self.uniform());
        (-2.0 * u.ln()).sqrt() * (std::f64::consts::TAU * v).cos()
    }
}

/// `n` noisy points along the closed curve, row major `n x DIM`.
pub fn curve_points(n: usize, seed: u64) -> Vec<f64> {
    // Four pairs of coordinates turning at these frequencies and radii, and two more at
    // higher frequencies: no two windings come close, as in a clip that repeats one cycle.
    const FREQ: [f64; 4] = [1.0, 2.0, 3.0, 5.0];
    const RADIUS: [f64; 4] = [1.0, 0.5, 0.35, 0.25];
    let mut rng = XorShift(seed | 1);
    let mut x = Vec::with_capacity(n * DIM);
    for i in 0..n {
        let t = std::f64::consts::TAU * i as f64 / n as f64;
        for (f, r) in FREQ.iter().zip(RADIUS) {
            x.push(r * (f * t).cos());
            x.push(r * (f * t).sin());
        }
        x.push(0.15 * (11.0 * t).cos());
        x.push(0.15 * (13.0 * t).sin());
        for v in &mut x[i * DIM..] {
            *v += NOISE * rng.normal();
        }
    }
    x
}

/// Euclidean distance, exactly symmetric in its arguments ((a - b)^2 == (b - a)^2 in IEEE).
fn distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum::<f64>().sqrt()
}

/// The union-symmetrised kNN graph of `points` (brute force, O(n^2)), in the CSR layout of
/// the graph stage: sorted rows, every edge in both rows with the same weight.
pub fn knn_graph(points: &[f64], k: usize) -> Graph {
    let n = points.len() / DIM;
    let row = |i: usize| &points[i * DIM..(i + 1) * DIM];
    let nearest: Vec<Vec<u32>> = (0..n)
        .into_par_iter()
        .map(|i| {
            // The k nearest so far, ascending; a later j replaces only when strictly nearer,
            // so ties go to the lower index.
            let mut best: Vec<(f64, u32)> = Vec::with_capacity(k + 1);
            for j in (0..n).filter(|&j| j != i) {
                let d = distance(row(i), row(j));
                if best.len() == k && d >= best[k - 1].0 {
                    continue;
                }
                let at = best.partition_point(|e| e.0 <= d);
                best.insert(at, (d, j as u32));
                best.truncate(k);
            }
            best.into_iter().map(|e| e.1).collect()
        })
        .collect();
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
    for (i, near) in nearest.iter().enumerate() {
        for &j in near {
            rows[i].push(j);
            rows[j as usize].push(i as u32);
        }
    }
    let mut row_offsets = vec![0];
    let (mut neighbours, mut weights) = (Vec::new(), Vec::new());
    for (i, r) in rows.iter_mut().enumerate() {
        r.sort_unstable();
        r.dedup();
        for &j in r.iter() {
            neighbours.push(j);
            weights.push(distance(row(i), row(j as usize)));
        }
        row_offsets.push(neighbours.len());
    }
    Graph {
        frames: (0..n).collect(),
        row_offsets,
        neighbours,
        weights,
        method: Method::Isomap,
        variant: None,
        k,
        min_k: k,
        components: 1,
        total_frames: n,
        tvwin: 0,
        frame_time: 1.0 / 120.0,
        clip_starts: vec![0],
    }
}

/// The bench graph with `n` nodes.
pub fn bench_graph(n: usize) -> Graph {
    knn_graph(&curve_points(n, 0x5eed_0000 + n as u64), K)
}

#[derive(Clone, Copy)]
struct Entry(f64, u32);

impl Ord for Entry {
    fn cmp(&self, o: &Self) -> Ordering {
        o.0.total_cmp(&self.0).then_with(|| o.1.cmp(&self.1))
    }
}
impl PartialOrd for Entry {
    fn partial_cmp(&self, o: &Self) -> Option<Ordering> {
        Some(self.cmp(o))
    }
}
impl PartialEq for Entry {
    fn eq(&self, o: &Self) -> bool {
        self.cmp(o) == Ordering::Equal
    }
}
impl Eq for Entry {}

/// All-pairs geodesics of a connected graph (row-major n x n, symmetrised with min), the
/// input of the MDS bench; the same algorithm as reseq-geodesic's all-pairs.
pub fn all_pairs(g: &Graph) -> Vec<f64> {
    let n = g.nodes();
    let mut values = vec![f64::INFINITY; n * n];
    values.par_chunks_mut(n).enumerate().for_each(|(src, dist)| {
        let mut heap = BinaryHeap::new();
        dist[src] = 0.0;
        heap.push(Entry(0.0, src as u32));
        while let Some(Entry(d, a)) = heap.pop() {
            if d > dist[a as usize] {
                continue;
            }
            for (b, w) in g.edges(a as usize) {
                if d + w < dist[b] {
                    dist[b] = d + w;
                    heap.push(Entry(d + w, b as u32));
                }
            }
        }
    });
    assert!(values.iter().all(|v| v.is_finite()), "the bench graph is disconnected");
    for i in 0..n {
        for j in i + 1..n {
            let m = values[i * n + j].min(values[j * n + i]);
            values[i * n + j] = m;
            values[j * n + i] = m;
        }
    }
    values
}
