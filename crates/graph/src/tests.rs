#![allow(clippy::unwrap_used)]

use super::*;
use proptest::prelude::*;
use reseq_artifacts::InvalidSetting;

fn dist(n: usize, values: Vec<f64>, clip_starts: Vec<usize>) -> Distances {
    Distances {
        frames: n,
        values,
        metric: reseq_artifacts::Metric::L2,
        global: reseq_artifacts::GlobalDof::Exclude,
        frame_time: 1.0 / 120.0,
        clip_starts,
    }
}

/// Distances between points on a line.
fn line(xs: &[f64]) -> Distances {
    let n = xs.len();
    let values = (0..n * n).map(|e| (xs[e / n] - xs[e % n]).abs()).collect();
    dist(n, values, vec![0])
}

fn isomap(k: usize) -> GraphSettings {
    GraphSettings { k: KChoice::Fixed(k), ..GraphSettings::default() }
}

fn st(variant: StVariant, k: usize, tvwin: usize) -> GraphSettings {
    GraphSettings {
        method: Method::StIsomap,
        variant,
        k: KChoice::Fixed(k),
        tvwin: Some(tvwin),
        ..GraphSettings::default()
    }
}

/// The undirected edges `(a, b, w)` with `a < b`, after checking the CSR invariants.
fn edges(g: &Graph) -> Vec<(usize, usize, f64)> {
    g.validate().unwrap();
    let mut out = Vec::new();
    for a in 0..g.nodes() {
        let row: Vec<(usize, f64)> = g.edges(a).collect();
        assert!(row.windows(2).all(|w| w[0].0 < w[1].0), "row {a} not strictly sorted");
        for &(b, w) in &row {
            assert_ne!(a, b, "self loop");
            let back: Vec<f64> = g.edges(b).filter(|e| e.0 == a).map(|e| e.1).collect();
            assert_eq!(back, vec![w], "edge {a}-{b} not mirrored with the same weight");
            if a < b {
                out.push((a, b, w));
            }
        }
    }
    out
}

#[test]
fn knn_ties_go_to_the_lower_index_and_union_is_symmetric() {
    // All distances equal: every frame's nearest is the lowest other index.
    let n = 4;
    let values = (0..n * n).map(|e| if e / n == e % n { 0.0 } else { 1.0 }).collect();
    let g = build(&dist(n, values, vec![0]), &isomap(1)).unwrap();
    // 0 -> 1, 1 -> 0, 2 -> 0, 3 -> 0: a star, stored in both rows.
    assert_eq!(edges(&g), vec![(0, 1, 1.0), (0, 2, 1.0), (0, 3, 1.0)]);
    assert_eq!(g.edges(2).collect::<Vec<_>>(), vec![(0, 1.0)]);
}

#[test]
fn isomap_on_a_line() {
    let d = line(&[0.0, 1.0, 3.0, 6.0, 10.0]);
    let g = build(&d, &isomap(1)).unwrap();
    assert_eq!(edges(&g), vec![(0, 1, 1.0), (1, 2, 2.0), (2, 3, 3.0), (3, 4, 4.0)]);
    assert_eq!((g.k, g.min_k, g.components, g.total_frames), (1, 1, 1, 5));
    assert_eq!(g.frames, vec![0, 1, 2, 3, 4]);
    assert_eq!((g.tvwin, g.variant), (0, None));
    // k = 2: frame 2 (at 3) has 0 and 3 both at distance 3 and takes 0.
    let g = build(&d, &isomap(2)).unwrap();
    assert_eq!(
        edges(&g),
        vec![(0, 1, 1.0), (0, 2, 3.0), (1, 2, 2.0), (2, 3, 3.0), (2, 4, 7.0), (3, 4, 4.0)]
    );
}

/// Distances of 2-D points on a spiral, so that no two distances tie.
fn spiral(n: usize, clip_starts: Vec<usize>) -> Distances {
    let p: Vec<(f64, f64)> = (0..n)
        .map(|i| {
            let t = i as f64 * 2.3;
            (t.cos() * (1.0 + i as f64), t.sin() * (1.0 + i as f64))
        })
        .collect();
    let values =
        (0..n * n).map(|e| (p[e / n].0 - p[e % n].0).hypot(p[e / n].1 - p[e % n].1)).collect();
    dist(n, values, clip_starts)
}

#[test]
fn jenkins_k1_is_exactly_the_time_chain() {
    let d = spiral(10, vec![0]);
    let mut s = st(StVariant::Jenkins, 1, 2);
    s.c_atn = Some(2.0);
    let g = build(&d, &s).unwrap();
    let want: Vec<_> = (0..9).map(|i| (i, i + 1, d.get(i, i + 1) / 2.0)).collect();
    assert_eq!(edges(&g), want);
    assert_eq!((g.min_k, g.tvwin, g.variant), (1, 2, Some(StVariant::Jenkins)));

    // Three clips: the chain never crosses a boundary, so k = 1 leaves three components.
    let d = spiral(10, vec![0, 4, 7]);
    let s = st(StVariant::Jenkins, 1, 2);
    assert_eq!(component_count(&d, &s, 1, Connectivity::Union).unwrap(), 3);
    assert_eq!(component_count(&d, &s, 1, Connectivity::Strong).unwrap(), 3);
    let g = build(&d, &GraphSettings { keep_largest: true, ..s }).unwrap();
    assert_eq!(g.frames, vec![0, 1, 2, 3]);
    assert_eq!(edges(&g), (0..3).map(|i| (i, i + 1, d.get(i, i + 1))).collect::<Vec<_>>());
    assert_eq!((g.components, g.total_frames, g.clip_starts.clone()), (3, 10, vec![0, 4, 7]));
}

#[test]
fn kntn_triviality_hand_case() {
    // Row 0 in order of distance: 1, 5, 4, 6, 3, 7, 2. With tvwin = 1: 1 is within the
    // window of 0; 5 is chosen; 4 and 6 are within the window of 5; 3 and 7 are chosen;
    // 2 is within the window of 3. So KNTN(0, K) = [5, 3, 7] for every K >= 3.
    let n = 8;
    let mut values = vec![0.0; n * n];
    for i in 0..n {
        for j in 0..n {
            if i != j {
                values[i * n + j] = 10.0 + (i + j) as f64;
            }
        }
    }
    for (j, v) in [(1, 1.0), (5, 2.0), (4, 3.0), (6, 4.0), (3, 5.0), (7, 6.0), (2, 7.0)] {
        values[j] = v;
        values[j * n] = v;
    }
    let d = dist(n, values, vec![0]);
    let p = prepare(&d, &st(StVariant::Jenkins, 2, 1)).unwrap();
    let mut state = State::dense(&d, p);
    let mut row = Row::default();
    state.sh.ensure_kntn(0, &mut row, 2).unwrap();
    assert_eq!(row.kntn, vec![5, 3]);
    state.sh.ensure_kntn(0, &mut row, 10).unwrap();
    assert_eq!(row.kntn, vec![5, 3, 7]);
    // Jenkins k = 3 (K = 2): frame 0 chooses 5 and 3 with weight D / 10.
    let adj = state.directed(Kind::Jenkins, 3).unwrap();
    assert_eq!(adj[0], vec![(1, 1.0), (5, 0.2), (3, 0.5)]);
    // tvwin = 2: 1 and 2 are within the window; 5 is chosen; 4, 6, 3, 7 near 5; none left.
    let p = prepare(&d, &st(StVariant::Jenkins, 2, 2)).unwrap();
    let state = State::dense(&d, p);
    let mut row = Row::default();
    state.sh.ensure_kntn(0, &mut row, 5).unwrap();
    assert_eq!(row.kntn, vec![5]);
}

#[test]
fn reweight_hand_case() {
    // Points 0, 10, 20, 1, 11, 21 in one clip, tvwin = 1, c_atn = c_ctn = 10.
    let d = line(&[0.0, 10.0, 20.0, 1.0, 11.0, 21.0]);
    let s = st(StVariant::Reweight, 2, 1);
    // k = 1: KNTN(i, 1) pairs 0-3, 1-4, 2-5 get D / 10 = 0.1 and are everyone's nearest.
    assert_eq!(component_count(&d, &s, 1, Connectivity::Union).unwrap(), 3);
    // k = 2: KNTN(0) = [3, 5], KNTN(1) = [4], KNTN(2) = [5, 0], KNTN(3) = [0, 5],
    // KNTN(4) = [1], KNTN(5) = [2, 0]; D' on ATN pairs is D / 10. Hand-computed 2-NN of D'.
    let g = build(&d, &s).unwrap();
    assert_eq!(
        edges(&g),
        vec![
            (0, 1, 10.0 / 10.0),
            (0, 3, 1.0 / 10.0),
            (1, 2, 10.0 / 10.0),
            (1, 4, 1.0 / 10.0),
            (2, 5, 1.0 / 10.0),
            (3, 4, 10.0 / 10.0),
            (4, 5, 10.0 / 10.0),
        ]
    );
    assert_eq!((g.min_k, g.components), (2, 1));
    assert_eq!(min_k(&d, &s, Connectivity::Union).unwrap(), 2);
}

#[test]
fn strong_connectivity_hand_case() {
    // Isomap 1-NN of 0, 1, 2, 10: 0 <-> 1, 2 -> 1, 3 -> 2. Union: one component; strong:
    // {0, 1}, {2}, {3}. Frame 3 is nobody's neighbour until k = 3.
    let d = line(&[0.0, 1.0, 2.0, 10.0]);
    let s = isomap(1);
    assert_eq!(component_count(&d, &s, 1, Connectivity::Union).unwrap(), 1);
    assert_eq!(component_count(&d, &s, 1, Connectivity::Strong).unwrap(), 3);
    assert_eq!(component_count(&d, &s, 2, Connectivity::Strong).unwrap(), 2);
    assert_eq!(min_k(&d, &s, Connectivity::Union).unwrap(), 1);
    assert_eq!(min_k(&d, &s, Connectivity::Strong).unwrap(), 3);
}

#[test]
fn disconnected_is_an_error_naming_components_and_min_k() {
    // Clusters {0,1,2}, {100,101,102}, {200,201}: k = 1 gives 3 components, k = 2 joins the
    // last two (201's second nearest is 102), k = 3 joins all (2's third nearest is 100).
    let d = line(&[0.0, 1.0, 2.0, 100.0, 101.0, 102.0, 200.0, 201.0]);
    let e = build(&d, &isomap(1)).unwrap_err();
    assert!(matches!(e, GraphError::Disconnected { components: 3, k: 1, min_k: 3 }), "{e:?}");
    let msg = e.to_string();
    assert!(msg.contains("3 connected components") && msg.contains("--k 3"), "{msg}");
    assert!(msg.contains("--keep-largest"), "{msg}");
    let e = build(&d, &isomap(2)).unwrap_err();
    assert!(matches!(e, GraphError::Disconnected { components: 2, k: 2, min_k: 3 }), "{e:?}");
    let g = build(&d, &GraphSettings { k: KChoice::Auto, ..isomap(1) }).unwrap();
    assert_eq!((g.k, g.min_k, g.components), (3, 3, 1));
}

#[test]
fn keep_largest_keeps_the_right_frames_and_renumbers() {
    let d = line(&[0.0, 1.0, 2.0, 100.0, 101.0, 102.0, 200.0, 201.0]);
    let g = build(&d, &GraphSettings { keep_largest: true, ..isomap(2) }).unwrap();
    assert_eq!(g.frames, vec![3, 4, 5, 6, 7]);
    assert_eq!((g.components, g.total_frames, g.min_k, g.k), (2, 8, 3, 2));
    // 2-NN among 100, 101, 102, 200, 201 (nodes 0..5): 100 -> 101, 102; 101 -> 100, 102;
    // 102 -> 101, 100; 200 -> 201, 102; 201 -> 200, 102.
    assert_eq!(
        edges(&g),
        vec![(0, 1, 1.0), (0, 2, 2.0), (1, 2, 1.0), (2, 3, 98.0), (2, 4, 99.0), (3, 4, 1.0)]
    );
    assert_eq!(g.node_of_frame(6), Some(3));
    // Sizes 3, 3, 2 at k = 1: the tie goes to the component holding frame 0.
    let g = build(&d, &GraphSettings { keep_largest: true, ..isomap(1) }).unwrap();
    assert_eq!(g.frames, vec![0, 1, 2]);
    assert_eq!(edges(&g), vec![(0, 1, 1.0), (1, 2, 1.0)]);
}

#[test]
fn bad_k_and_settings_are_errors() {
    let d = line(&[0.0, 1.0, 2.0, 3.0, 4.0]);
    let e = build(&d, &isomap(5)).unwrap_err();
    assert_eq!(e.to_string(), "k = 5 must be less than the number of frames (5)");
    assert!(matches!(
        build(&d, &isomap(0)),
        Err(GraphError::Setting(InvalidSetting { key: "k", .. }))
    ));
    assert!(matches!(
        component_count(&d, &isomap(1), 7, Connectivity::Union),
        Err(GraphError::KTooLarge { k: 7, n: 5 })
    ));
    let s = GraphSettings { c_ctn: 0.0, ..isomap(1) };
    assert!(matches!(build(&d, &s), Err(GraphError::Setting(InvalidSetting { key: "c_ctn", .. }))));
    let s = GraphSettings { c_atn: Some(f64::NAN), ..isomap(1) };
    assert!(matches!(build(&d, &s), Err(GraphError::Setting(InvalidSetting { key: "c_atn", .. }))));
    assert!(matches!(
        build(&d, &st(StVariant::Jenkins, 1, 0)),
        Err(GraphError::Setting(InvalidSetting { key: "tvwin", .. }))
    ));
    let mut asym = d.clone();
    asym.values[1] = 1.5;
    assert!(matches!(build(&asym, &isomap(1)), Err(GraphError::InvalidDistances(_))));
    let mut nan = d.clone();
    nan.values[1] = f64::NAN;
    nan.values[5] = f64::NAN;
    assert!(matches!(build(&nan, &isomap(1)), Err(GraphError::InvalidDistances(_))));
}

#[test]
fn one_and_zero_frames() {
    let one = line(&[3.0]);
    assert_eq!(min_k(&one, &GraphSettings::default(), Connectivity::Union).unwrap(), 1);
    assert!(matches!(build(&one, &GraphSettings::default()), Err(GraphError::TooFewFrames(1))));
    let zero = dist(0, vec![], vec![]);
    assert!(matches!(build(&zero, &GraphSettings::default()), Err(GraphError::NoFrames)));
    assert!(matches!(
        min_k(&zero, &GraphSettings::default(), Connectivity::Union),
        Err(GraphError::NoFrames)
    ));
}

#[test]
fn duplicate_frames_give_zero_weight_edges_that_count() {
    let d = line(&[0.0, 0.0, 5.0, 5.0]);
    // k = 1: 0 <-> 1 and 2 <-> 3 with weight 0: two components (four if 0-edges were lost).
    assert_eq!(component_count(&d, &isomap(1), 1, Connectivity::Union).unwrap(), 2);
    let g = build(&d, &GraphSettings { keep_largest: true, ..isomap(1) }).unwrap();
    assert_eq!(edges(&g), vec![(0, 1, 0.0)]);
    // k = 2: 0 -> 1, 2; 1 -> 0, 2; 2 -> 3, 0; 3 -> 2, 0 (ties at 5 go to frame 0).
    let g = build(&d, &isomap(2)).unwrap();
    assert_eq!(edges(&g), vec![(0, 1, 0.0), (0, 2, 5.0), (0, 3, 5.0), (1, 2, 5.0), (2, 3, 0.0)]);
    assert_eq!(g.min_k, 2);
}

#[test]
fn auto_k_for_jenkins_is_the_isomap_minimum() {
    let d = line(&[0.0, 1.0, 2.0, 100.0, 101.0, 102.0, 200.0, 201.0]);
    let s = GraphSettings { k: KChoice::Auto, ..st(StVariant::Jenkins, 1, 1) };
    let g = build(&d, &s).unwrap();
    assert_eq!((g.k, g.min_k, g.components), (3, 1, 1));
    assert_eq!(min_k(&d, &s, Connectivity::Union).unwrap(), 1);
}

#[test]
fn default_tvwin_and_header() {
    assert_eq!(default_tvwin(1.0 / 120.0), 18);
    assert_eq!(default_tvwin(1.0 / 20.0), 3);
    assert_eq!(default_tvwin(1.0 / 30.0), 4);
    assert_eq!(default_tvwin(1.0), 1);
    let h = header(&GraphSettings::default());
    assert_eq!(h.kind, ArtifactKind::Graph);
    assert_eq!(h.settings["k"], "auto");
    assert_eq!(h.settings["c_atn"], "1.0");
    assert_eq!(h.settings["c_ctn"], "10.0");
    assert_eq!(h.settings["tvwin"], "default");
    assert_eq!(h.settings["keep_largest"], "false");
    assert_eq!(h.settings["connect"], "false");
    let h = header(&st(StVariant::Reweight, 4, 3));
    assert_eq!(h.settings["c_atn"], "10.0");
    assert_eq!(h.settings["k"], "4");
    assert_eq!(h.settings["tvwin"], "3");
    assert_eq!(h.settings["method"], "st-isomap");
    assert_eq!(h.settings["st_variant"], "reweight");
    assert_eq!(h.settings.len(), 8);
}

#[test]
fn neighbours_needed_covers_k_and_st_isomaps_windows() {
    let at_30_hz = 1.0 / 30.0; // tvwin 4: a window of 9 frames
    let fixed = |k| GraphSettings { k: KChoice::Fixed(k), ..GraphSettings::default() };
    assert_eq!(fixed(10).neighbours_needed(at_30_hz), 64, "at least 64");
    assert_eq!(fixed(100).neighbours_needed(at_30_hz), 100);
    let st = GraphSettings { method: Method::StIsomap, ..fixed(10) };
    assert_eq!(st.neighbours_needed(at_30_hz), 11 * 9);
    let given = GraphSettings { tvwin: Some(1), ..st.clone() };
    assert_eq!(given.neighbours_needed(at_30_hz), 64);
    let auto = GraphSettings { method: Method::StIsomap, ..GraphSettings::default() };
    assert_eq!(auto.neighbours_needed(at_30_hz), 9 * 9, "k auto guesses 8");
}

#[test]
fn reweight_connectivity_is_not_monotone_in_k() {
    // Found by a random search: strong components of reweight (c_atn = 5, tvwin = 1) by k
    // are 5, 1, 2, 1, 1, 1. This is why reweight's minimum k is a linear scan.
    #[rustfmt::skip]
    let values = vec![
        0.0, 2.0, 1.0, 7.0, 7.0, 7.0, 10.0,
        2.0, 0.0, 6.0, 4.0, 7.0, 1.0, 1.0,
        1.0, 6.0, 0.0, 13.0, 2.0, 4.0, 3.0,
        7.0, 4.0, 13.0, 0.0, 5.0, 17.0, 13.0,
        7.0, 7.0, 2.0, 5.0, 0.0, 3.0, 19.0,
        7.0, 1.0, 4.0, 17.0, 3.0, 0.0, 7.0,
        10.0, 1.0, 3.0, 13.0, 19.0, 7.0, 0.0,
    ];
    let d = dist(7, values, vec![0]);
    let s = GraphSettings { c_atn: Some(5.0), ..st(StVariant::Reweight, 1, 1) };
    let c = Connectivity::Strong;
    let fast: Vec<usize> = (1..7).map(|k| component_count(&d, &s, k, c).unwrap()).collect();
    let naive: Vec<usize> =
        (1..7).map(|k| naive_components(7, &naive_directed(&d, &s, k), c)).collect();
    assert_eq!(fast, naive);
    assert_eq!(fast, vec![5, 1, 2, 1, 1, 1]);
    assert_eq!(min_k(&d, &s, c).unwrap(), 2);
}

// ---- A naive reference: full sorts, a dense D', reachability closures. ----

fn naive_order(n: usize, m: &[f64], i: usize) -> Vec<usize> {
    let mut o: Vec<usize> = (0..n).filter(|&j| j != i).collect();
    o.sort_by(|&a, &b| m[i * n + a].partial_cmp(&m[i * n + b]).unwrap().then(a.cmp(&b)));
    o
}

fn naive_kntn(d: &Distances, tvwin: usize, i: usize, big_k: usize) -> Vec<usize> {
    let mut chosen: Vec<usize> = Vec::new();
    for j in naive_order(d.frames, &d.values, i) {
        if chosen.len() == big_k {
            break;
        }
        let trivial = i.abs_diff(j) <= tvwin || chosen.iter().any(|&c| c.abs_diff(j) <= tvwin);
        if !trivial {
            chosen.push(j);
        }
    }
    chosen
}

fn naive_atn(d: &Distances, i: usize, j: usize) -> bool {
    let (a, b) = (i.min(j), i.max(j));
    b == a + 1 && !d.clip_starts.contains(&b)
}

/// Directed edges `(i, j, w)` of the chosen-neighbour graph.
fn naive_directed(d: &Distances, s: &GraphSettings, k: usize) -> Vec<(usize, usize, f64)> {
    let n = d.frames;
    let tvwin = s.tvwin.unwrap();
    let (c_atn, c_ctn) = (s.effective_c_atn(), s.c_ctn);
    let mut out = Vec::new();
    match (s.method, s.variant) {
        (Method::Isomap, _) => {
            for i in 0..n {
                for &j in &naive_order(n, &d.values, i)[..k] {
                    out.push((i, j, d.get(i, j)));
                }
            }
        }
        (Method::StIsomap, StVariant::Jenkins) => {
            for i in 0..n {
                for j in 0..n {
                    if naive_atn(d, i, j) {
                        out.push((i, j, d.get(i, j) / c_atn));
                    }
                }
                for j in naive_kntn(d, tvwin, i, k - 1) {
                    out.push((i, j, d.get(i, j) / c_ctn));
                }
            }
        }
        (Method::StIsomap, StVariant::Reweight) => {
            let kntn: Vec<Vec<usize>> = (0..n).map(|i| naive_kntn(d, tvwin, i, k)).collect();
            let mut dp = d.values.clone();
            for i in 0..n {
                for j in 0..n {
                    if naive_atn(d, i, j) {
                        dp[i * n + j] = d.get(i, j) / c_atn;
                    } else if kntn[i].contains(&j) || kntn[j].contains(&i) {
                        dp[i * n + j] = d.get(i, j) / c_ctn;
                    }
                }
            }
            for i in 0..n {
                for &j in &naive_order(n, &dp, i)[..k] {
                    out.push((i, j, dp[i * n + j]));
                }
            }
        }
    }
    out
}

fn closure(n: usize, edges: &[(usize, usize, f64)], undirected: bool) -> Vec<Vec<bool>> {
    let mut r = vec![vec![false; n]; n];
    for (i, row) in r.iter_mut().enumerate() {
        row[i] = true;
    }
    for &(i, j, _) in edges {
        r[i][j] = true;
        if undirected {
            r[j][i] = true;
        }
    }
    for m in 0..n {
        for i in 0..n {
            for j in 0..n {
                if r[i][m] && r[m][j] {
                    r[i][j] = true;
                }
            }
        }
    }
    r
}

fn naive_components(n: usize, edges: &[(usize, usize, f64)], c: Connectivity) -> usize {
    let r = closure(n, edges, c == Connectivity::Union);
    // Count the frames that are the lowest of their (mutually reachable) class.
    (0..n).filter(|&i| (0..i).all(|j| !(r[i][j] && r[j][i]))).count()
}

/// Union-symmetrised undirected edges, larger weight winning.
fn naive_union(edges: &[(usize, usize, f64)]) -> Vec<(usize, usize, f64)> {
    let mut all: Vec<(usize, usize, f64)> =
        edges.iter().map(|&(i, j, w)| (i.min(j), i.max(j), w)).collect();
    all.sort_by(|a, b| (a.0, a.1).cmp(&(b.0, b.1)).then(a.2.total_cmp(&b.2)));
    let mut out: Vec<(usize, usize, f64)> = Vec::new();
    for e in all {
        match out.last_mut() {
            Some(l) if (l.0, l.1) == (e.0, e.1) => l.2 = e.2,
            _ => out.push(e),
        }
    }
    out
}

fn random_case() -> impl Strategy<Value = (Distances, usize, Option<f64>)> {
    (2usize..=9).prop_flat_map(|n| {
        (
            prop::collection::vec(0u8..6, n * n),
            prop::collection::vec(prop::bool::weighted(0.2), n),
            1usize..=3,
            prop::bool::ANY,
            prop::sample::select(vec![None, Some(1.0), Some(5.0)]),
        )
            .prop_map(move |(raw, starts, tvwin, ties, c_atn)| {
                let mut values = vec![0.0; n * n];
                for i in 0..n {
                    for j in i + 1..n {
                        // Small integers (many ties and zeros) or spread-out values.
                        let r = raw[i * n + j] as f64;
                        let v = if ties { r } else { r * 7.0 + (i * 13 + j * 5) as f64 * 0.01 };
                        values[i * n + j] = v;
                        values[j * n + i] = v;
                    }
                }
                let mut clip_starts = vec![0];
                clip_starts.extend((1..n).filter(|&i| starts[i]));
                (dist(n, values, clip_starts), tvwin, c_atn)
            })
    })
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(300))]

    #[test]
    fn min_k_and_graphs_match_a_brute_force_scan((d, tvwin, c_atn) in random_case()) {
        let n = d.frames;
        for (method, variant) in [
            (Method::Isomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Reweight),
        ] {
            let s = GraphSettings {
                method,
                variant,
                tvwin: Some(tvwin),
                c_atn,
                ..GraphSettings::default()
            };
            for c in [Connectivity::Union, Connectivity::Strong] {
                let mut brute = None;
                for k in 1..n {
                    let naive = naive_components(n, &naive_directed(&d, &s, k), c);
                    prop_assert_eq!(component_count(&d, &s, k, c).unwrap(), naive);
                    if naive == 1 && brute.is_none() {
                        brute = Some(k);
                    }
                }
                match (min_k(&d, &s, c), brute) {
                    (Ok(m), Some(b)) => prop_assert_eq!(m, b, "{:?} {:?} {:?}", method, variant, c),
                    (Err(GraphError::NeverConnected { .. }), None) => {}
                    (got, want) => prop_assert!(false, "min_k {:?}, brute force {:?}", got, want),
                }
            }
            for k in 1..n {
                let s = GraphSettings { k: KChoice::Fixed(k), keep_largest: true, ..s.clone() };
                let g = build(&d, &s).unwrap();
                let want = naive_union(&naive_directed(&d, &s, k));
                if g.components == 1 {
                    prop_assert_eq!(edges(&g), want);
                } else {
                    // The kept component's edges, renumbered.
                    let kept: Vec<(usize, usize, f64)> = want
                        .iter()
                        .filter(|e| g.frames.contains(&e.0))
                        .map(|&(a, b, w)| {
                            (g.node_of_frame(a).unwrap(), g.node_of_frame(b).unwrap(), w)
                        })
                        .collect();
                    prop_assert_eq!(edges(&g), kept);
                }
                prop_assert_eq!(
                    g.components,
                    naive_components(n, &naive_directed(&d, &s, k), Connectivity::Union)
                );
            }
        }
    }
}

/// Regression: a divisor so small that distance / divisor overflows gave a graph with an
/// infinite edge weight, which was written but failed `Payload::validate` when the next stage
/// read it. It is now an error of the graph stage naming the edge and the divisors.
#[test]
fn overflowing_divisor_is_an_error_not_an_unreadable_graph() {
    let d = line(&[0.0, 1.0, 2.5, 4.5, 7.0, 10.0]);
    for (variant, c_atn, c_ctn) in
        [(StVariant::Jenkins, Some(1e-320), 10.0), (StVariant::Jenkins, None, 1e-320)]
    {
        let s = GraphSettings { c_atn, c_ctn, ..st(variant, 2, 1) };
        let e = build(&d, &s).unwrap_err();
        assert!(matches!(e, GraphError::NonFiniteWeight { .. }), "{e}");
        assert!(e.to_string().contains("--c-atn"), "{e}");
    }
    // Small divisors that do not overflow still give a valid graph.
    let s = GraphSettings { c_atn: Some(1e-300), c_ctn: 1e-300, ..st(StVariant::Jenkins, 2, 1) };
    build(&d, &s).unwrap().validate().unwrap();
}

/// The metric stage's neighbour lists of `d`, `kept` per frame.
fn lists(d: &Distances, kept: usize) -> Neighbours {
    let n = d.frames;
    let (mut indices, mut distances) = (Vec::new(), Vec::new());
    for i in 0..n {
        for j in naive_order(n, &d.values, i).into_iter().take(kept) {
            indices.push(j as u32);
            distances.push(d.get(i, j));
        }
    }
    let clip_start = |f: usize| d.clip_starts.contains(&f);
    let successor = (0..n)
        .map(|i| if i + 1 < n && !clip_start(i + 1) { d.get(i, i + 1) } else { 0.0 })
        .collect();
    let nb = Neighbours {
        frames: n,
        k: kept,
        indices,
        distances,
        successor,
        metric: d.metric,
        global: d.global,
        frame_time: d.frame_time,
        clip_starts: d.clip_starts.clone(),
    };
    nb.validate().unwrap();
    nb
}

fn is_list_error(e: &GraphError) -> bool {
    matches!(
        e,
        GraphError::KOverNeighbours { .. }
            | GraphError::NeighboursExhausted { .. }
            | GraphError::NotConnectedWithinNeighbours { .. }
            | GraphError::DisconnectedWithinNeighbours { .. }
    )
}

proptest! {
    #![proptest_config(ProptestConfig::with_cases(200))]

    /// From neighbour lists, every graph is the dense one, or an error saying the lists are
    /// too short; with all n - 1 neighbours kept it is always the dense one, min k included.
    #[test]
    fn graphs_from_neighbour_lists_are_the_dense_graphs((d, tvwin, c_atn) in random_case()) {
        let n = d.frames;
        for (method, variant) in [
            (Method::Isomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Jenkins),
            (Method::StIsomap, StVariant::Reweight),
        ] {
            let mut ks: Vec<KChoice> = (1..n).map(KChoice::Fixed).collect();
            ks.push(KChoice::Auto);
            for k in ks {
                for keep_largest in [false, true] {
                    let s = GraphSettings {
                        method, variant, k, tvwin: Some(tvwin), c_atn, keep_largest,
                        ..GraphSettings::default()
                    };
                    let dense = build(&d, &s);
                    for kept in 1..n {
                        let sparse = build_from_neighbours(&lists(&d, kept), &s);
                        if let (Method::Isomap, KChoice::Fixed(k), Ok(_)) = (method, k, &dense) {
                            // Isomap at k reads only the k nearest: lists of k are enough.
                            prop_assert!(kept < k || sparse.is_ok(), "{:?}", sparse);
                        }
                        match (&dense, &sparse) {
                            (Ok(a), Ok(b)) => {
                                let mut b = b.clone();
                                if kept < n - 1 {
                                    // The minimum is searched only up to the lists' length.
                                    prop_assert!(b.min_k == a.min_k || b.min_k == 0);
                                    b.min_k = a.min_k;
                                }
                                prop_assert_eq!(a, &b, "{:?} {:?} {} kept {}", method, variant, k, kept);
                            }
                            (_, Err(e)) if kept < n - 1 && is_list_error(e) => {}
                            (Err(a), Err(b)) => prop_assert_eq!(a.to_string(), b.to_string()),
                            (a, b) => prop_assert!(false, "dense {:?}, lists of {} {:?}", a, kept, b),
                        }
                    }
                }
            }
        }
    }
}

#[test]
fn short_lists_are_errors_that_say_how_to_fix_them() {
    // Ten frames on a line, one clip: Isomap at k = 3 from lists of 2.
    let d = line(&(0..10).map(f64::from).collect::<Vec<_>>());
    let e = build_from_neighbours(&lists(&d, 2), &isomap(3)).unwrap_err();
    assert!(matches!(e, GraphError::KOverNeighbours { k: 3, kept: 2 }), "{e}");
    assert!(e.to_string().contains("--neighbours 3"), "{e}");
    // Jenkins with tvwin = 2: each frame's 4 nearest are all within its window.
    let e = build_from_neighbours(&lists(&d, 4), &st(StVariant::Jenkins, 3, 2)).unwrap_err();
    assert!(matches!(e, GraphError::NeighboursExhausted { frame: 0, kept: 4, .. }), "{e}");
    assert!(e.to_string().contains("--neighbours 8"), "{e}");
    // With enough: the dense graph.
    let s = st(StVariant::Jenkins, 3, 2);
    assert_eq!(build_from_neighbours(&lists(&d, 9), &s).unwrap(), build(&d, &s).unwrap());
    // Bad lists are refused as such.
    let mut nb = lists(&d, 2);
    nb.indices[0] = 0;
    let e = build_from_neighbours(&nb, &isomap(1)).unwrap_err();
    assert!(matches!(e, GraphError::InvalidNeighbours(_)), "{e}");
}

/// The words of each error a user can meet (issue 13: every message read by a test).
#[test]
fn each_error_reads_as_it_should() {
    let msg = |r: Result<Graph, GraphError>| r.unwrap_err().to_string();
    let zero = dist(0, vec![], vec![]);
    assert_eq!(msg(build(&zero, &isomap(1))), "the distance matrix has no frames");
    assert_eq!(
        msg(build(&line(&[3.0]), &isomap(1))),
        "a neighbourhood graph needs at least 2 frames, the distance matrix has 1"
    );
    let d = line(&[0.0, 1.0, 2.0, 3.0, 4.0]);
    assert_eq!(msg(build(&d, &isomap(0))), "invalid setting: k must be at least 1, not 0");
    let zero_k = component_count(&d, &isomap(1), 0, Connectivity::Union).unwrap_err();
    assert_eq!(zero_k.to_string(), "k must be at least 1");
    let s = GraphSettings { c_ctn: 0.0, ..isomap(1) };
    assert_eq!(
        msg(build(&d, &s)),
        "invalid setting: c_ctn must be a positive finite number, not 0"
    );
    assert_eq!(
        msg(build(&d, &st(StVariant::Jenkins, 1, 0))),
        "invalid setting: tvwin must be at least 1, not 0"
    );
    let mut asym = d.clone();
    asym.values[1] = 1.5;
    assert!(msg(build(&asym, &isomap(1))).starts_with("invalid distance matrix: "));
    let overflow = GraphSettings { c_ctn: 1e-320, ..st(StVariant::Jenkins, 2, 1) };
    let e = msg(build(&line(&[0.0, 1.0, 2.5, 4.5, 7.0, 10.0]), &overflow));
    assert!(e.starts_with("the edge between frames "), "{e}");
    assert!(e.contains("is not finite; use larger divisors (--c-atn, --c-ctn)"), "{e}");
    let both = GraphSettings { connect: true, keep_largest: true, ..isomap(1) };
    assert_eq!(
        msg(build(&d, &both)),
        "--connect and --keep-largest exclude each other: choose one"
    );

    // From neighbour lists.
    let ten = line(&(0..10).map(f64::from).collect::<Vec<_>>());
    assert_eq!(
        msg(build_from_neighbours(&lists(&ten, 2), &isomap(3))),
        "k = 3 needs more neighbours than the 2 the metric stage kept per frame: rerun it \
         keeping more (--neighbours 3 or more)"
    );
    assert_eq!(
        msg(build_from_neighbours(&lists(&ten, 4), &st(StVariant::Jenkins, 3, 2))),
        "frame 0's 4 nearest frames hold fewer than the 2 non-trivial neighbours ST-Isomap needs \
         at k = 3 (the rest are within tvwin = 2 frames of it or of a neighbour already chosen): \
         rerun the metric stage keeping more (--neighbours 8)"
    );
    let mut nb = lists(&ten, 2);
    nb.indices[0] = 0;
    assert!(msg(build_from_neighbours(&nb, &isomap(1))).starts_with("invalid neighbour lists: "));
    let connect = GraphSettings { connect: true, ..isomap(1) };
    assert_eq!(
        msg(build_from_neighbours(&lists(&line(&[0.0, 1.0, 100.0, 101.0]), 1), &connect)),
        "--connect needs the whole distance matrix (the shortest pair between two components \
         need not be in any frame's neighbour list): rerun the metric stage with --neighbours all"
    );
    // Three clusters that one neighbour per frame never joins.
    let apart = line(&[0.0, 1.0, 2.0, 100.0, 101.0, 102.0, 200.0, 201.0]);
    assert_eq!(
        msg(build_from_neighbours(&lists(&apart, 1), &isomap(1))),
        "the neighbourhood graph with k = 1 has 3 connected components, and no k up to the 1 \
         neighbours the metric stage kept per frame connects it: use --keep-largest to keep \
         only the largest component, or rerun the metric stage keeping more (--neighbours)"
    );
    let auto = GraphSettings { k: KChoice::Auto, ..isomap(1) };
    assert_eq!(
        msg(build_from_neighbours(&lists(&apart, 1), &auto)),
        "no k up to the 1 neighbours the metric stage kept per frame connects the graph: give \
         --k with --keep-largest, or rerun the metric stage keeping more (--neighbours)"
    );
    // Two clips of two frames, with a window (tvwin = 10) that makes every neighbour trivial.
    let two = dist(
        4,
        vec![0.0, 1.0, 9.0, 9.0, 1.0, 0.0, 9.0, 9.0, 9.0, 9.0, 0.0, 1.0, 9.0, 9.0, 1.0, 0.0],
        vec![0, 2],
    );
    let e = msg(build(&two, &st(StVariant::Jenkins, 1, 10)));
    assert!(
        e.starts_with("the neighbourhood graph with k = 1 has 2 connected components, "),
        "{e}"
    );
    assert!(e.ends_with("connected components, and no k below the number of frames (4) connects it (clips whose frames never become non-trivial neighbours stay apart): use --connect to join the components by their closest frames, or --keep-largest to keep only the largest component"), "{e}");
}
