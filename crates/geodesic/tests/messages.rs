//! The words of each geodesic-stage error (issue 13: every user-facing message read by a
//! test), through the public API.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{Graph, Method};
use reseq_geodesic::{all_pairs, landmarks, LandmarkChoice};

/// A graph of `n` nodes (frames 0..n) with the undirected `edges` of weight 1.
fn graph(n: usize, edges: &[(u32, u32)], components: usize) -> Graph {
    let mut rows: Vec<Vec<u32>> = vec![Vec::new(); n];
    for &(a, b) in edges {
        rows[a as usize].push(b);
        rows[b as usize].push(a);
    }
    let mut row_offsets = vec![0];
    let mut neighbours = Vec::new();
    for r in &mut rows {
        r.sort_unstable();
        neighbours.extend(r.iter().copied());
        row_offsets.push(neighbours.len());
    }
    Graph {
        frames: (0..n).collect(),
        row_offsets,
        weights: vec![1.0; neighbours.len()],
        neighbours,
        method: Method::Isomap,
        variant: None,
        k: 1,
        min_k: 1,
        components,
        total_frames: n,
        tvwin: 1,
        frame_time: 0.1,
        clip_starts: vec![0],
    }
}

#[test]
fn each_error_reads_as_it_should() {
    let apart = graph(4, &[(0, 1), (2, 3)], 2);
    let e = all_pairs(&apart).unwrap_err().to_string();
    assert_eq!(
        e,
        "the graph is disconnected: node 2 (frame 2) cannot be reached from node 0 (frame 0); \
         rebuild the graph with a larger --k or with --keep-largest"
    );
    let empty = graph(0, &[], 0);
    assert_eq!(all_pairs(&empty).unwrap_err().to_string(), "the graph has no nodes");
    let mut torn = graph(3, &[(0, 1), (1, 2)], 1);
    torn.row_offsets.pop();
    let e = all_pairs(&torn).unwrap_err().to_string();
    assert!(e.starts_with("invalid graph: "), "{e}");
    let chain = graph(3, &[(0, 1), (1, 2)], 1);
    let e = landmarks(&chain, 4, LandmarkChoice::Even).unwrap_err().to_string();
    assert_eq!(e, "--landmarks 4 is out of range: it must be from 1 to the 3 nodes");
}
