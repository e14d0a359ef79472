#![allow(clippy::unwrap_used)]

use super::*;
use reseq_artifacts::Method;
use std::collections::BTreeSet;

/// A graph over `frames` (node a = frames[a]) with the given undirected edges between nodes.
fn graph(frames: Vec<usize>, total_frames: usize, edges: &[(usize, usize, f64)]) -> Graph {
    let n = frames.len();
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for &(a, b, w) in edges {
        rows[a].push((b as u32, w));
        rows[b].push((a as u32, w));
    }
    let mut row_offsets = vec![0];
    let (mut neighbours, mut weights) = (Vec::new(), Vec::new());
    for r in &mut rows {
        r.sort_by_key(|e| e.0);
        neighbours.extend(r.iter().map(|e| e.0));
        weights.extend(r.iter().map(|e| e.1));
        row_offsets.push(neighbours.len());
    }
    Graph {
        frames,
        row_offsets,
        neighbours,
        weights,
        method: Method::Isomap,
        variant: None,
        k: 1,
        min_k: 1,
        components: 1,
        total_frames,
        tvwin: 0,
        frame_time: 1.0 / 30.0,
        clip_starts: vec![0],
    }
}

fn embedding(frames: Vec<usize>, dims: usize, coords: Vec<f64>) -> Embedding {
    Embedding {
        frames,
        dims,
        coords,
        eigenvalues: vec![1.0],
        residual_variance: vec![0.0],
        elbow: 1,
    }
}

/// A time chain 0 - 1 - ... - (n-1) with the 1-D embedding x = frame.
fn chain(n: usize) -> (Graph, Embedding) {
    let edges: Vec<_> = (1..n).map(|i| (i - 1, i, 1.0)).collect();
    let g = graph((0..n).collect(), n, &edges);
    let e = embedding((0..n).collect(), 1, (0..n).map(|i| i as f64).collect());
    (g, e)
}

fn settings(start: usize, end: usize) -> SequenceSettings {
    SequenceSettings { start, end, playback: Playback::Paper, ..Default::default() }
}

#[test]
fn chain_path_is_the_frames_in_between() {
    let (g, e) = chain(10);
    let p = resequence(&g, &e, &settings(2, 7)).unwrap();
    assert_eq!(p.frames, (2..=7).collect::<Vec<_>>());
    assert_eq!(p.waypoints, vec![2, 7]);
    assert_eq!(p.cost, 5.0);
    assert_eq!(p.jumps, 0);
    assert_eq!(p.total_frames, 10);

    // Backwards: every step is a jump.
    let p = resequence(&g, &e, &settings(7, 2)).unwrap();
    assert_eq!(p.frames, vec![7, 6, 5, 4, 3, 2]);
    assert_eq!(p.jumps, 5);
}

#[test]
fn edges_cost_their_embedding_distance_not_the_graph_weight() {
    // Two routes 0 -> 1 -> 3 and 0 -> 2 -> 3; the graph weights favour the one through 2,
    // the embedding the one through 1.
    let g = graph((0..4).collect(), 4, &[(0, 1, 100.0), (1, 3, 100.0), (0, 2, 1.0), (2, 3, 1.0)]);
    let e = embedding((0..4).collect(), 2, vec![0.0, 0.0, 1.0, 0.0, 1.0, 5.0, 2.0, 0.0]);
    let p = resequence(&g, &e, &settings(0, 3)).unwrap();
    assert_eq!(p.frames, vec![0, 1, 3]);
    assert_eq!(p.cost, 2.0);
}

#[test]
fn equal_costs_go_through_the_lower_predecessor() {
    // A symmetric diamond: 0 -> 1 -> 3 and 0 -> 2 -> 3 cost the same.
    let g = graph((0..4).collect(), 4, &[(0, 1, 1.0), (0, 2, 1.0), (1, 3, 1.0), (2, 3, 1.0)]);
    let e = embedding((0..4).collect(), 2, vec![0.0, 0.0, 1.0, 1.0, 1.0, -1.0, 2.0, 0.0]);
    assert_eq!(resequence(&g, &e, &settings(0, 3)).unwrap().frames, vec![0, 1, 3]);
    assert_eq!(resequence(&g, &e, &settings(3, 0)).unwrap().frames, vec![3, 1, 0]);

    // Here node 3 is first reached from node 2 (settled at cost 1), later with exactly the
    // same total cost from node 1 (settled at cost 2): the lower predecessor, 1, must win.
    // 1-D positions: 0 at 0, 2 and 4 at 1, 1 at 2, 3 at 3.
    let g = graph(
        (0..5).collect(),
        5,
        &[(0, 2, 1.0), (2, 3, 1.0), (0, 4, 1.0), (4, 1, 1.0), (1, 3, 1.0)],
    );
    let e = embedding((0..5).collect(), 1, vec![0.0, 2.0, 1.0, 3.0, 1.0]);
    let p = resequence(&g, &e, &settings(0, 3)).unwrap();
    assert_eq!(p.frames, vec![0, 4, 1, 3]);
    assert_eq!(p.cost, 3.0);
}

#[test]
fn via_waypoints_are_visited_in_order() {
    let (g, e) = chain(10);
    let s = SequenceSettings {
        start: 2,
        end: 5,
        min_frames: None,
        via: vec![8],
        playback: Playback::Paper,
        ..Default::default()
    };
    let p = resequence(&g, &e, &s).unwrap();
    assert_eq!(p.frames, vec![2, 3, 4, 5, 6, 7, 8, 7, 6, 5]);
    assert_eq!(p.waypoints, vec![2, 8, 5]);
    assert_eq!(p.cost, 9.0);
    assert_eq!(p.jumps, 3);
    // A waypoint equal to its neighbour adds nothing.
    let s = SequenceSettings {
        start: 2,
        end: 4,
        min_frames: None,
        via: vec![2, 4],
        playback: Playback::Paper,
        ..Default::default()
    };
    assert_eq!(resequence(&g, &e, &s).unwrap().frames, vec![2, 3, 4]);
}

#[test]
fn min_frames_adds_farthest_keyframes_before_the_end() {
    let (g, e) = chain(20);
    // Already long enough: unchanged.
    let s = SequenceSettings {
        start: 5,
        end: 8,
        min_frames: Some(4),
        via: vec![],
        playback: Playback::Paper,
        ..Default::default()
    };
    assert_eq!(resequence(&g, &e, &s).unwrap().frames, vec![5, 6, 7, 8]);

    // 4 frames < 10: the node farthest from {5, 8} is 19 (distance 11).
    let s = SequenceSettings { min_frames: Some(10), ..s };
    let p = resequence(&g, &e, &s).unwrap();
    let expect: Vec<usize> = (5..=19).chain((8..=18).rev()).collect();
    assert_eq!(p.frames, expect);
    assert_eq!(p.waypoints, vec![5, 19, 8]);
    assert_eq!((p.frames[0], *p.frames.last().unwrap()), (5, 8));

    // 26 frames < 30: next the farthest from {5, 8, 19}: 0, 13 and 14 are all 5 away, the
    // lowest (0) wins.
    let s = SequenceSettings { min_frames: Some(30), ..s };
    let p = resequence(&g, &e, &s).unwrap();
    let expect: Vec<usize> = (5..=19).chain((0..=18).rev()).chain(1..=8).collect();
    assert_eq!(p.frames, expect);
    assert_eq!(p.waypoints, vec![5, 19, 0, 8]);
    assert_eq!(p.frames.len(), 42);
    assert_eq!(p.cost, 41.0);
}

#[test]
fn an_unreachable_length_is_an_error() {
    let (g, e) = chain(4);
    let s = SequenceSettings {
        start: 0,
        end: 3,
        min_frames: Some(100),
        via: vec![],
        playback: Playback::Paper,
        ..Default::default()
    };
    let err = resequence(&g, &e, &s).unwrap_err();
    assert!(matches!(err, SequenceError::TooLong { wanted: 100, nodes: 4, .. }), "{err}");
}

#[test]
fn start_equal_to_end_is_one_frame() {
    let (g, e) = chain(6);
    let p = resequence(&g, &e, &settings(3, 3)).unwrap();
    assert_eq!(p.frames, vec![3]);
    assert_eq!(p.cost, 0.0);
    assert_eq!(p.jumps, 0);
}

#[test]
fn frames_outside_the_graph_are_errors() {
    // Frames 3 and 4 were dropped with a small component.
    let mut g =
        graph(vec![0, 1, 2, 5, 6], 8, &[(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 4, 1.0)]);
    g.components = 2;
    let e = embedding(vec![0, 1, 2, 5, 6], 1, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    let p = resequence(&g, &e, &settings(1, 6)).unwrap();
    assert_eq!(p.frames, vec![1, 2, 5, 6]);
    assert_eq!(p.jumps, 1);
    assert_eq!(p.total_frames, 8);

    let err = resequence(&g, &e, &settings(3, 6)).unwrap_err();
    assert!(err.to_string().contains("frame 3 is not in the kept component"), "{err}");
    let err = resequence(&g, &e, &settings(0, 9)).unwrap_err();
    assert!(matches!(err, SequenceError::OutOfRange { what: "end", frame: 9, last: 7 }));
    assert!(err.to_string().contains("0 to 7"), "{err}");
    let s = SequenceSettings {
        start: 0,
        end: 6,
        min_frames: None,
        via: vec![4],
        playback: Playback::Paper,
        ..Default::default()
    };
    let err = resequence(&g, &e, &s).unwrap_err();
    assert!(err.to_string().starts_with("via frame 4 is not in the kept component"), "{err}");
}

#[test]
fn graph_and_embedding_must_cover_the_same_nodes() {
    let (g, _) = chain(3);
    let e = embedding(vec![0, 1, 5], 1, vec![0.0, 1.0, 2.0]);
    let err = resequence(&g, &e, &settings(0, 1)).unwrap_err();
    assert!(matches!(err, SequenceError::NodeSets { node: 2, graph: 2, embedding: 5 }), "{err}");
    let e = embedding(vec![0, 1], 1, vec![0.0, 1.0]);
    let err = resequence(&g, &e, &settings(0, 1)).unwrap_err();
    assert!(matches!(err, SequenceError::NodeCount { graph: 3, embedding: 2 }), "{err}");
}

#[test]
fn disconnected_waypoints_are_an_error() {
    let g = graph((0..4).collect(), 4, &[(0, 1, 1.0), (2, 3, 1.0)]);
    let e = embedding((0..4).collect(), 1, vec![0.0, 1.0, 2.0, 3.0]);
    let err = resequence(&g, &e, &settings(0, 3)).unwrap_err();
    assert!(matches!(err, SequenceError::Unreachable { from: 0, to: 3 }), "{err}");
}

#[test]
fn jumps_count_steps_that_are_not_playback() {
    assert_eq!(count_jumps(&[3, 4, 5, 6], &[0]), 0);
    assert_eq!(count_jumps(&[3, 4, 9, 10, 2, 2], &[0]), 3);
    // 4 -> 5 crosses into the second clip (which starts at 5): not playback.
    assert_eq!(count_jumps(&[3, 4, 5, 9], &[0, 5]), 2);
    assert_eq!(count_jumps(&[7], &[0]), 0);
}

#[test]
fn header_records_every_setting() {
    let s = SequenceSettings {
        start: 10,
        end: 200,
        min_frames: Some(240),
        via: vec![50, 70],
        playback: Playback::Paper,
        ..Default::default()
    };
    let h = header(&s);
    assert_eq!(h.kind, ArtifactKind::Path);
    assert_eq!(h.producer, "reseq-sequence");
    let get = |k: &str| h.settings.get(k).unwrap().as_str();
    assert_eq!(
        (get("start"), get("end"), get("min_frames"), get("via")),
        ("10", "200", "240", "50,70")
    );
    let h = header(&settings(1, 2));
    assert_eq!(h.settings.get("min_frames").unwrap(), "default");
    assert_eq!(h.settings.get("via").unwrap(), "");
    assert_eq!(h.settings.get("playback").unwrap(), "paper");
    assert_eq!(h.settings.get("seed").unwrap(), "0");
    assert_eq!(h.settings.len(), 10, "every field: {:?}", h.settings);
}

// ---------- forward mode ----------

fn forward(start: usize, end: usize) -> SequenceSettings {
    SequenceSettings { start, end, playback: Playback::Forward, ..Default::default() }
}

/// True when the step a -> b is an arc of the forward graph: playback inside a clip, or a
/// transition to the frame after a non-trivial neighbour of `a` that is not a local reversal.
fn forward_step_ok(g: &Graph, a: usize, b: usize, tvwin: usize) -> bool {
    let same_clip = |f: usize| g.clip_starts.binary_search(&(f + 1)).is_err();
    if b == a + 1 && same_clip(a) {
        return true;
    }
    let na = g.node_of_frame(a).unwrap();
    let transition = b >= 1
        && same_clip(b - 1)
        && g.edges(na).any(|(j, _)| g.frames[j] == b - 1)
        && (b - 1).abs_diff(a) > tvwin;
    let reversal = b < a && b + tvwin >= a;
    transition && !reversal
}

/// Frames of a periodic "walk": 2-D circle of period 10 frames, slowly drifting in a third
/// coordinate, with the time chain and edges to the same phase one period on (`f`, `f+10`).
fn cycles(n: usize, drift: f64) -> (Graph, Embedding) {
    let mut edges: Vec<_> = (1..n).map(|i| (i - 1, i, 1.0)).collect();
    edges.extend((10..n).map(|i| (i - 10, i, 1.0)));
    let g = graph((0..n).collect(), n, &edges);
    let coords = (0..n)
        .flat_map(|f| {
            let a = std::f64::consts::TAU * f as f64 / 10.0;
            [a.cos(), a.sin(), drift * f as f64]
        })
        .collect();
    (g, embedding((0..n).collect(), 3, coords))
}

#[test]
fn forward_tvwin_is_the_st_isomap_default_for_isomap_graphs() {
    let (mut g, _) = chain(5);
    assert_eq!(forward_tvwin(&g), 4); // floor(0.15 * 30)
    g.frame_time = 1.0 / 20.0;
    assert_eq!(forward_tvwin(&g), 3); // 0.15 / 0.05 is 2.9999999999999996 in floating point
    g.frame_time = 1.0;
    assert_eq!(forward_tvwin(&g), 1);
    g.tvwin = 7;
    assert_eq!(forward_tvwin(&g), 7);
}

#[test]
fn forward_on_a_chain_is_the_source_order_and_cannot_go_back() {
    let (g, e) = chain(10);
    let p = resequence(&g, &e, &forward(2, 7)).unwrap();
    assert_eq!(p.frames, (2..=7).collect::<Vec<_>>());
    assert_eq!((p.jumps, p.cost), (0, 5.0));
    // Paper mode walks the chain backwards; forward mode has no edge for it.
    assert_eq!(resequence(&g, &e, &settings(7, 2)).unwrap().frames, vec![7, 6, 5, 4, 3, 2]);
    let err = resequence(&g, &e, &forward(7, 2)).unwrap_err();
    assert!(matches!(err, SequenceError::ForwardUnreachable { from: 7, to: 2 }), "{err}");
    assert!(err.to_string().contains("no forward path from frame 7 to frame 2"), "{err}");
}

#[test]
fn forward_never_steps_backwards_except_through_a_transition() {
    let (g, e) = cycles(60, 0.002);
    let tvwin = forward_tvwin(&g);
    let mut seen_backward_jump = false;
    for (start, end, min_frames) in [(3, 57, None), (45, 12, None), (5, 50, Some(120))] {
        let s = SequenceSettings { min_frames, ..forward(start, end) };
        let p = resequence(&g, &e, &s).unwrap();
        assert_eq!((p.frames[0], *p.frames.last().unwrap()), (start, end));
        if let Some(m) = min_frames {
            assert!(p.frames.len() >= m, "{} < {m}", p.frames.len());
        }
        for w in p.frames.windows(2) {
            assert!(forward_step_ok(&g, w[0], w[1], tvwin), "step {} -> {}", w[0], w[1]);
            // Never a local reversal (METHOD section 9's backward step).
            assert!(!(w[1] < w[0] && w[1] + tvwin >= w[0]), "backward step {w:?}");
            seen_backward_jump |= w[1] < w[0];
        }
        // Paper mode on the same request does play backwards somewhere (45 -> 12 at least).
        let paper =
            resequence(&g, &e, &SequenceSettings { min_frames, ..settings(start, end) }).unwrap();
        if start > end {
            assert!(paper.frames.windows(2).any(|w| w[1] < w[0] && w[1] + tvwin >= w[0]));
        }
    }
    // 45 -> 12 can only go back through transitions to an earlier cycle.
    assert!(seen_backward_jump);
}

#[test]
fn forward_transitions_land_after_the_neighbour() {
    // From 0 to 39 on the cycles, jumping one period on (i -> i+11) is far cheaper than
    // playing: with no jump cost the path makes the three jumps 39 = 3 * 11 + 6 allows, each
    // to the frame after the neighbour one period on, and plays the other 6 steps (where the
    // jumps fall is a tie of equal costs).
    let (g, e) = cycles(40, 0.01);
    let p = resequence(&g, &e, &forward(0, 39)).unwrap();
    assert_eq!((p.frames.len(), p.jumps), (10, 3), "{:?}", p.frames);
    assert!(p.frames.windows(2).all(|w| w[1] == w[0] + 1 || w[1] == w[0] + 11), "{:?}", p.frames);
}

#[test]
fn jump_cost_trades_jumps_against_length() {
    let (g, e) = cycles(40, 0.01);
    let mut last: Option<(usize, usize)> = None;
    for jump_cost in [0.0, 0.01, 0.05, 0.2, 0.5, 1.0, 2.0, 5.0, 100.0] {
        let s = SequenceSettings { jump_cost, ..forward(0, 39) };
        let p = resequence(&g, &e, &s).unwrap();
        if let Some((jumps, len)) = last {
            assert!(p.jumps <= jumps, "jump cost {jump_cost}: {} jumps after {jumps}", p.jumps);
            assert!(p.frames.len() >= len, "jump cost {jump_cost}: shorter path");
        }
        // The recorded cost is the embedding length plus the jump costs.
        let length: f64 = p.frames.windows(2).map(|w| distance(e.point(w[0]), e.point(w[1]))).sum();
        assert!((p.cost - length - jump_cost * p.jumps as f64).abs() < 1e-9);
        last = Some((p.jumps, p.frames.len()));
    }
    // At the far end the path is the plain playback.
    let s = SequenceSettings { jump_cost: 100.0, ..forward(0, 39) };
    assert_eq!(resequence(&g, &e, &s).unwrap().frames, (0..40).collect::<Vec<_>>());
    // Somewhere in between the number of jumps really changes.
    let jumps: BTreeSet<usize> = [0.0, 0.5, 100.0]
        .into_iter()
        .map(|jump_cost| resequence(&g, &e, &SequenceSettings { jump_cost, ..forward(0, 39) }))
        .map(|p| p.unwrap().jumps)
        .collect();
    assert!(jumps.len() >= 2, "{jumps:?}");
}

#[test]
fn forward_never_plays_across_a_clip_boundary() {
    // Two clips of 10 frames (0..10, 10..20), each a chain, and one cross edge 4 - 14. 1-D
    // embedding: the phase within the clip.
    let mut edges: Vec<_> = (1..20).filter(|&i| i != 10).map(|i| (i - 1, i, 1.0)).collect();
    edges.push((4, 14, 1.0));
    let mut g = graph((0..20).collect(), 20, &edges);
    g.clip_starts = vec![0, 10];
    let e = embedding((0..20).collect(), 1, (0..20).map(|f| (f % 10) as f64).collect());
    let p = resequence(&g, &e, &forward(0, 19)).unwrap();
    assert_eq!(p.frames, vec![0, 1, 2, 3, 4, 15, 16, 17, 18, 19]);
    assert_eq!((p.jumps, p.cost), (1, 9.0));
    // And back from the second clip to the first: 14 -> 5 (after neighbour 4).
    let p = resequence(&g, &e, &forward(12, 8)).unwrap();
    assert_eq!(p.frames, vec![12, 13, 14, 5, 6, 7, 8]);
    // 9 -> 10 is not playback, and nothing else enters frame 10 (a clip's first frame).
    let err = resequence(&g, &e, &forward(9, 10)).unwrap_err();
    assert!(matches!(err, SequenceError::ForwardUnreachable { from: 9, to: 10 }), "{err}");
}

#[test]
fn forward_keyframes_stay_reachable_or_fail_clearly() {
    let (g, e) = chain(10);
    // Forward on a chain cannot add frames: every reachable node is already on the path.
    let s = SequenceSettings { min_frames: Some(8), ..forward(2, 5) };
    let err = resequence(&g, &e, &s).unwrap_err();
    assert!(matches!(err, SequenceError::ForwardTooLong { wanted: 8, reached: 4 }), "{err}");
    let s = SequenceSettings { min_frames: Some(4), ..forward(2, 5) };
    assert_eq!(resequence(&g, &e, &s).unwrap().frames, vec![2, 3, 4, 5]);
}

#[test]
fn bad_jump_costs_are_refused_and_settings_recorded() {
    let (g, e) = chain(4);
    for jump_cost in [-1.0, f64::NAN, f64::INFINITY] {
        let s = SequenceSettings { jump_cost, ..forward(0, 3) };
        assert!(matches!(
            resequence(&g, &e, &s),
            Err(SequenceError::Setting(InvalidSetting { key: "jump_cost", .. }))
        ));
    }
    let h = header(&SequenceSettings { jump_cost: 0.25, ..forward(0, 3) });
    assert_eq!(h.settings.get("playback").unwrap(), "forward");
    assert_eq!(h.settings.get("jump_cost").unwrap(), "0.25");
    let h = header(&settings(0, 3));
    assert_eq!(h.settings.get("playback").unwrap(), "paper");
    assert_eq!(h.settings.get("jump_cost").unwrap(), "0.0");
}

/// The words of each error of the paper and forward modes (issue 13: every message read by a
/// test).
#[test]
fn each_error_reads_as_it_should() {
    let msg = |g: &Graph, e: &Embedding, s: &SequenceSettings| {
        resequence(g, e, s).unwrap_err().to_string()
    };
    let (g, e) = chain(3);
    assert_eq!(
        msg(&g, &embedding(vec![0, 1], 1, vec![0.0, 1.0]), &settings(0, 1)),
        "the graph has 3 nodes but the embedding has 2"
    );
    assert_eq!(
        msg(&g, &embedding(vec![0, 1, 5], 1, vec![0.0, 1.0, 2.0]), &settings(0, 1)),
        "the graph and the embedding cover different frames (first difference at node 2: graph \
         frame 2, embedding frame 5)"
    );
    assert_eq!(
        msg(&g, &embedding(vec![0, 1, 2], 2, vec![0.0, 1.0, 2.0]), &settings(0, 1)),
        "the embedding has 3 coordinates, expected 3 nodes x 2 dims"
    );
    assert_eq!(
        msg(&g, &e, &settings(0, 9)),
        "end frame 9 is out of range: the motion has frames 0 to 2"
    );
    let mut kept =
        graph(vec![0, 1, 2, 5, 6], 8, &[(0, 1, 1.0), (1, 2, 1.0), (2, 3, 1.0), (3, 4, 1.0)]);
    kept.components = 2;
    let ke = embedding(vec![0, 1, 2, 5, 6], 1, vec![0.0, 1.0, 2.0, 3.0, 4.0]);
    assert_eq!(
        msg(&kept, &ke, &settings(3, 6)),
        "start frame 3 is not in the kept component: the graph dropped components and kept 5 \
         of 8 frames"
    );
    let apart = graph((0..4).collect(), 4, &[(0, 1, 1.0), (2, 3, 1.0)]);
    let ae = embedding((0..4).collect(), 1, vec![0.0, 1.0, 2.0, 3.0]);
    assert_eq!(
        msg(&apart, &ae, &settings(0, 3)),
        "no path from frame 0 to frame 3: they are in different components"
    );
    let (g4, e4) = chain(4);
    let long = SequenceSettings { min_frames: Some(100), ..settings(0, 3) };
    assert_eq!(
        msg(&g4, &e4, &long),
        "cannot reach 100 frames: with every one of the 4 nodes as a waypoint the path has 4 \
         frames"
    );
    let bad = SequenceSettings { jump_cost: -1.0, ..forward(0, 3) };
    assert_eq!(
        msg(&g4, &e4, &bad),
        "invalid setting: jump_cost must be a finite number >= 0, not -1"
    );
    let mg = SequenceSettings { playback: Playback::MotionGraph, ..settings(0, 3) };
    assert_eq!(
        msg(&g4, &e4, &mg),
        "motion-graph playback needs the motion artifact (motion.art) as well"
    );
    let (g10, e10) = chain(10);
    let e = msg(&g10, &e10, &forward(7, 2));
    assert!(e.starts_with("no forward path from frame 7 to frame 2: playing forward (frame i to i+1, or a transition to the frame after a non-trivial neighbour) never reaches it; the first frame of a clip is only reachable as the start (try --playback paper, another end frame, or a larger k)"), "{e}");
    let s = SequenceSettings { min_frames: Some(8), ..forward(2, 5) };
    assert_eq!(
        msg(&g10, &e10, &s),
        "cannot reach 8 frames playing forward: with every frame that the path can reach and \
         leave as a waypoint it has 4 frames"
    );

    // Graphs built in memory (a library caller's) that no decoded artifact can be: a frame
    // list out of order, so that a frame of the motion has no node, and broken row offsets.
    let mut shuffled = graph(vec![0, 2, 1], 3, &[(0, 1, 1.0), (1, 2, 1.0)]);
    shuffled.frames = vec![0, 2, 1];
    let se = embedding(vec![0, 2, 1], 1, vec![0.0, 1.0, 2.0]);
    assert_eq!(msg(&shuffled, &se, &settings(1, 0)), "start frame 1 is not a node of the graph");
    let (mut broken, be) = chain(3);
    broken.row_offsets.pop();
    assert_eq!(
        msg(&broken, &be, &settings(0, 2)),
        "the graph is malformed: row offsets or neighbours are inconsistent"
    );
    // Two clips with two cross edges: 0 -> 15 must take the transition 4 -> 15 and 15 -> 7
    // the transition 16 -> 7, each leg at a finite cost of about 1e308, the path at twice it.
    let mut edges: Vec<_> = (1..20).filter(|&i| i != 10).map(|i| (i - 1, i, 1.0)).collect();
    edges.extend([(4, 14, 1.0), (6, 16, 1.0)]);
    let mut clips = graph((0..20).collect(), 20, &edges);
    clips.clip_starts = vec![0, 10];
    let ce = embedding((0..20).collect(), 1, (0..20).map(|f| (f % 10) as f64).collect());
    let pricey = SequenceSettings { jump_cost: 1e308, via: vec![15], ..forward(0, 7) };
    assert_eq!(
        msg(&clips, &ce, &pricey),
        "the path cost is not finite: its transitions at a jump cost of 1e308 each add up past \
         the largest floating-point number; give a smaller --jump-cost"
    );
    let one_leg = SequenceSettings { jump_cost: 1e308, ..forward(0, 15) };
    assert!(resequence(&clips, &ce, &one_leg).is_ok(), "one transition stays finite");
}
