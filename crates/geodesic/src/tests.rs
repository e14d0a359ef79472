#![allow(clippy::unwrap_used)]

use super::*;
use proptest::prelude::*;
use reseq_artifacts::Method;

/// A valid Graph over nodes 0..n (frames `frames`) from undirected edges `(a, b, w)`.
fn graph_with_frames(frames: Vec<usize>, edges: &[(usize, usize, f64)]) -> Graph {
    let n = frames.len();
    let mut rows: Vec<Vec<(u32, f64)>> = vec![Vec::new(); n];
    for &(a, b, w) in edges {
        rows[a].push((b as u32, w));
        rows[b].push((a as u32, w));
    }
    let mut row_offsets = vec![0];
    let (mut neighbours, mut weights) = (Vec::new(), Vec::new());
    for row in &mut rows {
        row.sort_by_key(|e| e.0);
        for &(b, w) in row.iter() {
            neighbours.push(b);
            weights.push(w);
        }
        row_offsets.push(neighbours.len());
    }
    let total_frames = frames.last().map_or(0, |&f| f + 1);
    let g = Graph {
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
        frame_time: 1.0 / 120.0,
        clip_starts: if total_frames > 0 { vec![0] } else { vec![] },
    };
    g.validate().unwrap();
    g
}

fn graph(n: usize, edges: &[(usize, usize, f64)]) -> Graph {
    graph_with_frames((0..n).collect(), edges)
}

fn floyd_warshall(n: usize, edges: &[(usize, usize, f64)]) -> Vec<f64> {
    let mut d = vec![f64::INFINITY; n * n];
    for i in 0..n {
        d[i * n + i] = 0.0;
    }
    for &(a, b, w) in edges {
        d[a * n + b] = d[a * n + b].min(w);
        d[b * n + a] = d[b * n + a].min(w);
    }
    for m in 0..n {
        for i in 0..n {
            for j in 0..n {
                let via = d[i * n + m] + d[m * n + j];
                if via < d[i * n + j] {
                    d[i * n + j] = via;
                }
            }
        }
    }
    d
}

fn check_shape(g: &Geodesics) {
    g.validate().unwrap();
    let n = g.nodes();
    for i in 0..n {
        assert_eq!(g.get(i, i).to_bits(), 0.0f64.to_bits(), "diagonal at {i}");
        for j in 0..n {
            assert_eq!(g.get(i, j).to_bits(), g.get(j, i).to_bits(), "asymmetric at {i},{j}");
        }
    }
}

#[test]
fn a_chain_sums_its_weights() {
    let w = [1.5, 0.25, 2.0, 0.125];
    let edges: Vec<_> = (0..4).map(|i| (i, i + 1, w[i])).collect();
    let g = all_pairs(&graph(5, &edges)).unwrap();
    check_shape(&g);
    for i in 0..5 {
        for j in i..5 {
            let want: f64 = w[i..j].iter().sum();
            assert_eq!(g.get(i, j), want, "{i} -> {j}");
        }
    }
    assert_eq!(g.get(4, 0), 3.875);
}

#[test]
fn zero_weight_edges_are_edges() {
    // 0 =0= 1 -3- 2 =0= 3: the zero edges connect, and carry no length.
    let g = all_pairs(&graph(4, &[(0, 1, 0.0), (1, 2, 3.0), (2, 3, 0.0)])).unwrap();
    check_shape(&g);
    assert_eq!(
        g.values,
        vec![
            0.0, 0.0, 3.0, 3.0, //
            0.0, 0.0, 3.0, 3.0, //
            3.0, 3.0, 0.0, 0.0, //
            3.0, 3.0, 0.0, 0.0,
        ]
    );
}

#[test]
fn shortcuts_beat_direct_edges() {
    // 0-2 directly costs 5, through 1 costs 3.
    let g = all_pairs(&graph(3, &[(0, 1, 1.0), (1, 2, 2.0), (0, 2, 5.0)])).unwrap();
    assert_eq!(g.get(0, 2), 3.0);
    assert_eq!(g.get(2, 0), 3.0);
}

#[test]
fn disconnected_is_an_error() {
    let g = graph_with_frames(vec![2, 5, 7, 9], &[(0, 1, 1.0), (2, 3, 1.0)]);
    let e = all_pairs(&g).unwrap_err();
    assert!(
        matches!(e, GeodesicError::Disconnected { from: 0, to: 2, from_frame: 2, to_frame: 7 }),
        "{e:?}"
    );
    assert!(e.to_string().contains("disconnected"));
    // A lone node with no edges among others.
    assert!(matches!(all_pairs(&graph(2, &[])), Err(GeodesicError::Disconnected { .. })));
}

#[test]
fn frames_map_is_carried_and_small_cases() {
    let g = all_pairs(&graph_with_frames(vec![3, 8], &[(0, 1, 2.5)])).unwrap();
    assert_eq!(g.frames, vec![3, 8]);
    assert_eq!(g.values, vec![0.0, 2.5, 2.5, 0.0]);
    let one = all_pairs(&graph(1, &[])).unwrap();
    assert_eq!(one.values, vec![0.0]);
    assert!(matches!(all_pairs(&graph(0, &[])), Err(GeodesicError::Empty)));
}

#[test]
fn malformed_graphs_are_rejected() {
    // An edge stored in one row only.
    let mut g = graph(3, &[(0, 1, 1.0), (1, 2, 1.0)]);
    g.weights[0] = 2.0; // row 0: (1, 2.0) but row 1 says (0, 1.0)
    assert!(matches!(all_pairs(&g), Err(GeodesicError::InvalidGraph(_))));
    let mut g = graph(3, &[(0, 1, 1.0), (1, 2, 1.0)]);
    g.neighbours[0] = 2; // row 0 now points at 2, which does not point back
    assert!(matches!(all_pairs(&g), Err(GeodesicError::InvalidGraph(_))));
    let mut g = graph(3, &[(0, 1, 1.0), (1, 2, 1.0)]);
    g.weights[1] = f64::NAN;
    assert!(matches!(all_pairs(&g), Err(GeodesicError::InvalidGraph(_))));
    let mut g = graph(3, &[(0, 1, 1.0), (1, 2, 1.0)]);
    g.row_offsets[1] = 7;
    assert!(matches!(all_pairs(&g), Err(GeodesicError::InvalidGraph(_))));
}

#[test]
fn header_records_the_algorithm() {
    let h = header(&GeodesicSettings::default());
    assert_eq!(h.kind, ArtifactKind::Geodesics);
    assert_eq!(h.settings["algorithm"], "dijkstra-binary-heap");
    assert_eq!(h.settings["landmarks"], "default");
    assert_eq!(h.settings["landmark_choice"], "even");
    let s = GeodesicSettings { landmarks: Some(500), landmark_choice: LandmarkChoice::MaxMin };
    let h = header(&s);
    assert_eq!(h.settings["landmarks"], "500");
    assert_eq!(h.settings["landmark_choice"], "max-min");
}

/// A connected random graph: a random spanning tree plus extra edges.
fn random_graph(
    max_n: usize,
    integer: bool,
) -> impl Strategy<Value = (usize, Vec<(usize, usize, f64)>)> {
    (1..=max_n).prop_flat_map(move |n| {
        (
            prop::collection::vec((0usize..1000, 0u32..8, 0.0f64..10.0), n),
            prop::collection::vec((0..n, 0..n, 0u32..8, 0.0f64..10.0), 0..2 * n),
        )
            .prop_map(move |(tree, extra)| {
                let w = |i: u32, f: f64| if integer { i as f64 } else { f };
                let mut edges = Vec::new();
                let mut seen = std::collections::BTreeSet::new();
                for (i, &(p, wi, wf)) in tree.iter().enumerate().skip(1) {
                    let parent = p % i;
                    seen.insert((parent, i));
                    edges.push((parent, i, w(wi, wf)));
                }
                for (a, b, wi, wf) in extra {
                    let (a, b) = (a.min(b), a.max(b));
                    if a != b && seen.insert((a, b)) {
                        edges.push((a, b, w(wi, wf)));
                    }
                }
                (n, edges)
            })
    })
}

proptest! {
    #[test]
    fn equals_floyd_warshall_on_integer_weights((n, edges) in random_graph(14, true)) {
        // Integer weights (zeros included) sum exactly, so the answers must agree bit for bit.
        let g = all_pairs(&graph(n, &edges)).unwrap();
        check_shape(&g);
        prop_assert_eq!(g.values, floyd_warshall(n, &edges));
    }

    #[test]
    fn close_to_floyd_warshall_on_real_weights((n, edges) in random_graph(14, false)) {
        let g = all_pairs(&graph(n, &edges)).unwrap();
        check_shape(&g);
        for (a, b) in g.values.iter().zip(floyd_warshall(n, &edges)) {
            prop_assert!((a - b).abs() <= 1e-12 * b.max(1.0), "{} vs {}", a, b);
        }
    }
}

#[test]
fn one_thread_and_two_threads_give_identical_bits() {
    // A ring with pseudo-random chords and irrational-ish weights.
    let n = 400;
    let mut edges: Vec<(usize, usize, f64)> = (0..n)
        .map(|i| (i.min((i + 1) % n), i.max((i + 1) % n), 1.0 + (i as f64).sin().abs()))
        .collect();
    let mut x: u64 = 7;
    let mut seen: std::collections::BTreeSet<(usize, usize)> =
        edges.iter().map(|e| (e.0, e.1)).collect();
    for _ in 0..3 * n {
        x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        let (a, b) = ((x >> 33) as usize % n, (x >> 13) as usize % n);
        let (a, b) = (a.min(b), a.max(b));
        if a != b && seen.insert((a, b)) {
            edges.push((a, b, ((x >> 40) as f64 / 1e6).sqrt()));
        }
    }
    let g = graph(n, &edges);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| all_pairs(&g).unwrap())
    };
    let (one, two) = (run(1), run(2));
    check_shape(&one);
    let bits = |v: &Geodesics| v.values.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&one), bits(&two));
    // The same for the f32 storage through separators (4-node cells: many hubs, rows
    // borrowed across both threads' chunks).
    let cells = separators::Partition { nodes_per_cell: 4, max_hub_share: 1 };
    let run_f32 = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| all_pairs_f32_with(&g, cells).unwrap())
    };
    assert_eq!(run_f32(1), run_f32(2));
}

// ---------- landmarks ----------

fn chain(n: usize) -> Graph {
    let edges: Vec<_> = (0..n - 1).map(|i| (i, i + 1, 1.0)).collect();
    graph(n, &edges)
}

#[test]
fn landmarks_are_chosen_max_min() {
    // A chain 0-1-...-9 of unit edges. Farthest from node 0: 9. Farthest from {9}: 0.
    // Farthest from {9, 0}: nodes 4 and 5 are both 4 away, the lower wins. Then nodes 2, 6
    // and 7 are 2 away from the set, and 2 wins.
    let g = chain(10);
    let geo = landmarks(&g, 4, LandmarkChoice::MaxMin).unwrap();
    assert_eq!(geo.sources, Some(vec![9, 0, 4, 2]));
    assert_eq!(geo.values.len(), 4 * 10);
    geo.validate().unwrap();
    for (i, &s) in [9usize, 0, 4, 2].iter().enumerate() {
        for b in 0..10 {
            assert_eq!(geo.get(i, b), (s as f64 - b as f64).abs());
        }
    }
}

#[test]
fn landmarks_are_chosen_evenly_in_frame_order() {
    // Nodes floor(i 10 / 4): 0, 2, 5, 7; all ten when every node is a landmark.
    let g = chain(10);
    let geo = landmarks(&g, 4, LandmarkChoice::Even).unwrap();
    assert_eq!(geo.sources, Some(vec![0, 2, 5, 7]));
    geo.validate().unwrap();
    for (i, &s) in [0usize, 2, 5, 7].iter().enumerate() {
        for b in 0..10 {
            assert_eq!(geo.get(i, b), (s as f64 - b as f64).abs());
        }
    }
    let all = landmarks(&g, 10, LandmarkChoice::Even).unwrap();
    assert_eq!(all.sources, Some((0..10).collect()));
    assert_eq!(landmarks(&g, 1, LandmarkChoice::Even).unwrap().sources, Some(vec![0]));
    // A disconnected graph is reported from node 0, as by all_pairs.
    let split = graph(4, &[(0, 1, 1.0), (2, 3, 1.0)]);
    let (a, b) = (all_pairs(&split).unwrap_err(), landmarks(&split, 2, LandmarkChoice::Even));
    assert_eq!(b.unwrap_err().to_string(), a.to_string());
    assert_eq!(GeodesicSettings::default().landmark_choice, LandmarkChoice::Even);
}

#[test]
fn landmark_rows_are_the_all_pairs_rows() {
    let mut r = 12345u64;
    let mut edges = Vec::new();
    let n = 60;
    for a in 0..n {
        for _ in 0..3 {
            r = r.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            let b = (r >> 33) as usize % n;
            let w = ((r >> 11) % 1000) as f64 / 100.0;
            if a != b {
                edges.push((a.min(b), a.max(b), w));
            }
        }
        if a + 1 < n {
            edges.push((a, a + 1, 5.0));
        }
    }
    edges.sort_by_key(|x| (x.0, x.1));
    edges.dedup_by(|x, y| x.0 == y.0 && x.1 == y.1);
    let g = graph(n, &edges);
    let full = all_pairs(&g).unwrap();
    let even = landmarks(&g, 15, LandmarkChoice::Even).unwrap();
    let geo = landmarks(&g, 15, LandmarkChoice::MaxMin).unwrap();
    for (i, &s) in even.sources.clone().unwrap().iter().enumerate() {
        assert_eq!(s, i * n / 15);
        for b in 0..n {
            let (x, y) = (even.get(i, b), full.get(s, b));
            assert!((x - y).abs() <= 1e-12 * y.max(1.0), "row {s} col {b}: {x} vs {y}");
        }
    }
    let sources = geo.sources.clone().unwrap();
    for (i, &s) in sources.iter().enumerate() {
        for b in 0..n {
            let (x, y) = (geo.get(i, b), full.get(s, b));
            assert!((x - y).abs() <= 1e-12 * y.max(1.0), "row {s} col {b}: {x} vs {y}");
        }
    }
    // The landmark block is exactly symmetric.
    for i in 0..15 {
        for j in 0..15 {
            assert_eq!(geo.get(i, sources[j]).to_bits(), geo.get(j, sources[i]).to_bits());
        }
    }
    // Every landmark is the farthest node from the ones before it.
    for (i, &s) in sources.iter().enumerate().skip(1) {
        let near = |b: usize| (0..i).map(|j| full.get(sources[j], b)).fold(f64::INFINITY, f64::min);
        let best = (0..n).map(near).fold(0.0, f64::max);
        assert_eq!(near(s), best, "landmark {i}");
    }
    // Deterministic, and the same bits on one thread.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    assert_eq!(pool.install(|| landmarks(&g, 15, LandmarkChoice::MaxMin).unwrap()), geo);
    assert_eq!(pool.install(|| landmarks(&g, 15, LandmarkChoice::Even).unwrap()), even);
    for i in 0..15 {
        for j in 0..15 {
            let s = even.sources.as_ref().unwrap();
            assert_eq!(even.get(i, s[j]).to_bits(), even.get(j, s[i]).to_bits());
        }
    }
}

#[test]
fn all_nodes_as_landmarks_and_bad_counts() {
    let g = chain(5);
    let geo = landmarks(&g, 5, LandmarkChoice::MaxMin).unwrap();
    let mut s = geo.sources.clone().unwrap();
    s.sort_unstable();
    assert_eq!(s, vec![0, 1, 2, 3, 4]);
    // Duplicate frames: every node 0 away from the first landmark; sources stay distinct.
    let zero = graph(3, &[(0, 1, 0.0), (1, 2, 0.0)]);
    assert_eq!(landmarks(&zero, 3, LandmarkChoice::MaxMin).unwrap().sources, Some(vec![0, 1, 2]));
    for choice in [LandmarkChoice::Even, LandmarkChoice::MaxMin] {
        let out_of_range =
            |l| matches!(landmarks(&g, l, choice), Err(GeodesicError::LandmarksOutOfRange { .. }));
        assert!(out_of_range(0) && out_of_range(6));
        let split = graph(4, &[(0, 1, 1.0), (2, 3, 1.0)]);
        assert!(matches!(landmarks(&split, 2, choice), Err(GeodesicError::Disconnected { .. })));
    }
    let s = GeodesicSettings { landmarks: Some(3), ..Default::default() };
    assert_eq!(geodesics(&g, &s).unwrap().sources.map(|s| s.len()), Some(3));
    assert_eq!(header(&s).settings["landmarks"], "3");
    assert_eq!(header(&GeodesicSettings::default()).settings["landmarks"], "default");
}

// ---------- f32 storage ----------

#[path = "../benches/synthetic/mod.rs"]
mod synthetic;

/// Known answer on a mocap-shaped graph (a noisy closed curve's union kNN graph, 1500
/// nodes, 24 strips of the symmetrisation, an odd count): the tuned stage gives the bits of
/// the plain reference Dijkstra (binary heap, serial min symmetrisation) kept with the
/// benches; the f32 storage by a Dijkstra from every node is exactly that matrix rounded to
/// f32, and the one through separators (8 cells here) is within its bound of it.
#[test]
fn f32_storage_is_the_f64_matrix_rounded_on_a_synthetic_graph() {
    let g = synthetic::bench_graph(1500);
    let reference = synthetic::all_pairs(&g);
    let full = all_pairs(&g).unwrap();
    check_shape(&full);
    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
    assert_eq!(bits(&full.values), bits(&reference));
    let every = all_pairs_f32_every_row(&g).unwrap();
    assert_eq!(every.frames, full.frames);
    assert_f32_is_rounded(&every.values, &full.values);
    let csr = Csr::new(&g);
    let hubs = separators::hubs(
        &csr,
        &reference[..1500],
        &mut Queue::new(1500),
        separators::Partition::DEFAULT,
    );
    let hubs = hubs.expect("a curve's kNN graph has small separators");
    assert!(hubs.hubs.len() * 10 < 1500, "{} hubs", hubs.hubs.len());
    let compact = all_pairs_f32(&g).unwrap();
    assert_eq!(compact.frames, full.frames);
    assert_f32_is_close(&compact.values, &full.values);
}

/// From 64 even landmarks on, on a graph with small separators, the rows come from hubs'
/// rows (170 hubs here: at most half the landmarks): each within 1e-12 of the all-pairs row (the order of a path's additions is all that
/// differs), the same bits on one thread, the landmark block exactly symmetric.
#[test]
fn landmark_rows_through_hubs_are_the_all_pairs_rows() {
    let g = synthetic::bench_graph(3200);
    let n = g.nodes();
    let full = all_pairs(&g).unwrap();
    let csr = Csr::new(&g);
    let sources: Vec<usize> = (0..352).map(|i| i * n / 352).collect();
    let rows = hub_landmark_rows(&csr, &full.values[..n], &sources, &mut Queue::new(n))
        .expect("a curve's kNN graph has small separators");
    let geo = landmarks(&g, 352, LandmarkChoice::Even).unwrap();
    assert_eq!(geo.sources.as_deref(), Some(&sources[..]));
    for (i, &s) in sources.iter().enumerate() {
        for b in 0..n {
            let (x, y) = (rows[i * n + b], full.get(s, b));
            assert!((x - y).abs() <= 1e-12 * y.max(1.0), "row {s} col {b}: {x} vs {y}");
            // Off the landmark block, the stage's rows are these.
            if !sources.contains(&b) {
                assert_eq!(geo.get(i, b).to_bits(), x.to_bits());
            }
        }
    }
    for i in 0..352 {
        for j in 0..352 {
            assert_eq!(geo.get(i, sources[j]).to_bits(), geo.get(j, sources[i]).to_bits());
        }
    }
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    assert_eq!(pool.install(|| landmarks(&g, 352, LandmarkChoice::Even).unwrap()), geo);
}

/// The same on random graphs of every small size (strip counts 1 and 2, partial strips),
/// through separators of 3-node cells.
#[test]
fn f32_storage_is_the_f64_matrix_rounded_on_random_graphs() {
    for (n, seed) in [(1, 1), (2, 2), (63, 3), (64, 4), (65, 5), (130, 6), (200, 7)] {
        let mut x: u64 = seed;
        let mut next = || {
            x = x.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
            x >> 11
        };
        let mut edges: Vec<(usize, usize, f64)> =
            (1..n).map(|i| ((next() as usize) % i, i, (next() % 1000) as f64 / 7.0)).collect();
        for _ in 0..2 * n {
            let (a, b) = ((next() as usize) % n, (next() as usize) % n);
            if a < b && !edges.iter().any(|e| (e.0, e.1) == (a, b)) {
                edges.push((a, b, (next() % 100_000) as f64 / 3.0e3));
            }
        }
        let g = graph(n, &edges);
        let full = all_pairs(&g).unwrap();
        check_shape(&full);
        assert_f32_is_rounded(&all_pairs_f32_every_row(&g).unwrap().values, &full.values);
        assert_f32_is_close(&all_pairs_f32_with(&g, SMALL_CELLS).unwrap().values, &full.values);
    }
}

/// Cells of 3 nodes and no limit on the hubs: the separator path on any graph of 4 or more.
const SMALL_CELLS: separators::Partition =
    separators::Partition { nodes_per_cell: 3, max_hub_share: 1 };

fn assert_f32_is_rounded(compact: &[f32], full: &[f64]) {
    assert_eq!(compact.len(), full.len());
    let n = (full.len() as f64).sqrt() as usize;
    for (i, (&c, &f)) in compact.iter().zip(full).enumerate() {
        assert_eq!(c.to_bits(), (f as f32).to_bits(), "entry {i}");
        assert!((c as f64 - f).abs() <= f * 2f64.powi(-24), "entry {i}: {c} vs {f}");
        assert_eq!(c, compact[(i % n) * n + i / n], "entry {i} is not symmetric");
    }
}

/// `all_pairs_f32`'s bound: within `2^-24 + 1e-12` relative of the f64 matrix (the f32
/// rounding and the other order of the f64 path sum), exactly symmetric, zero diagonal.
fn assert_f32_is_close(compact: &[f32], full: &[f64]) {
    assert_eq!(compact.len(), full.len());
    let n = (full.len() as f64).sqrt() as usize;
    for (i, (&c, &f)) in compact.iter().zip(full).enumerate() {
        assert!((c as f64 - f).abs() <= f * (2f64.powi(-24) + 1e-12), "entry {i}: {c} vs {f}");
        assert_eq!(
            c.to_bits(),
            compact[(i % n) * n + i / n].to_bits(),
            "entry {i} is not symmetric"
        );
        if i % n == i / n {
            assert_eq!(c.to_bits(), 0.0f32.to_bits(), "diagonal entry {i}");
        }
    }
}

/// Where every node would be a hub (a complete graph: each node has a neighbour in every
/// other cell), the stage falls back to a Dijkstra from every node, with its exact bits.
#[test]
fn a_graph_without_small_separators_falls_back_to_every_row() {
    let n = 400;
    let mut edges = Vec::new();
    for a in 0..n {
        for b in a + 1..n {
            edges.push((a, b, 1.0 + ((a * 7 + b * 13) % 17) as f64 / 16.0));
        }
    }
    let g = graph(n, &edges);
    let csr = Csr::new(&g);
    let mut row0 = vec![f64::INFINITY; n];
    let mut queue = Queue::new(n);
    dijkstra(&csr, 0, &mut row0, &mut queue);
    assert!(separators::hubs(&csr, &row0, &mut queue, separators::Partition::DEFAULT).is_none());
    assert_eq!(all_pairs_f32(&g).unwrap(), all_pairs_f32_every_row(&g).unwrap());
}

#[test]
fn f32_storage_reports_the_same_disconnected_pair() {
    let g = graph(5, &[(0, 1, 1.0), (2, 3, 1.0), (3, 4, 2.0)]);
    let (a, b) = (all_pairs(&g).unwrap_err(), all_pairs_f32(&g).unwrap_err());
    assert_eq!(a.to_string(), b.to_string());
    assert!(matches!(b, GeodesicError::Disconnected { from: 0, to: 2, .. }), "{b}");
    let c = all_pairs_f32_every_row(&g).unwrap_err();
    assert_eq!(a.to_string(), c.to_string());
    let d = all_pairs_f32_with(&g, SMALL_CELLS).unwrap_err();
    assert_eq!(a.to_string(), d.to_string());
}

// ---------- the packed queue ----------

/// Node 1 is popped before node 2 (the same 2^-20 bucket, lower index) although node 2 is
/// nearer and improves it by an edge of 2^-40: node 1 must be queued and relaxed again, so
/// that node 3 behind it gets the improved distance. Every sum here is exact.
#[test]
fn a_node_improved_within_its_bucket_is_relaxed_again() {
    let (eps, tiny) = (2f64.powi(-30), 2f64.powi(-40));
    let g = graph(4, &[(0, 1, 1.0 + eps), (0, 2, 1.0), (1, 2, tiny), (1, 3, 5.0)]);
    assert_eq!(entry(1.0 + eps, 0) >> 32, entry(1.0, 0) >> 32, "not one bucket");
    let geo = all_pairs(&g).unwrap();
    check_shape(&geo);
    assert_eq!(geo.get(0, 1), 1.0 + tiny);
    assert_eq!(geo.get(0, 3), 6.0 + tiny);
    assert_eq!(geo.get(2, 3), 5.0 + tiny);
    assert_eq!(all_pairs_f32(&g).unwrap().values[3], (6.0 + tiny) as f32);
}

/// Weights of very different scales (many improvements inside one bucket) and exact ties.
fn scaled_random_graph() -> impl Strategy<Value = (usize, Vec<(usize, usize, f64)>)> {
    random_graph(40, false).prop_flat_map(|(n, edges)| {
        let m = edges.len();
        (Just(n), Just(edges), prop::collection::vec(prop_oneof![Just(0i32), -45i32..0], m))
            .prop_map(|(n, edges, scale)| {
                let edges = edges
                    .into_iter()
                    .zip(scale)
                    .map(|((a, b, w), s)| (a, b, (w * 2f64.powi(s)).max(0.0)))
                    .collect();
                (n, edges)
            })
    })
}

proptest! {
    /// The stage's Dijkstra (packed queue, label-correcting within a bucket) gives the bits of
    /// the plain binary-heap reference, and all_pairs_f32 those bits rounded.
    #[test]
    fn packed_queue_gives_the_reference_bits((n, edges) in scaled_random_graph()) {
        let g = graph(n, &edges);
        let reference = synthetic::all_pairs(&g);
        let full = all_pairs(&g).unwrap();
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        prop_assert_eq!(bits(&full.values), bits(&reference));
        assert_f32_is_rounded(&all_pairs_f32_every_row(&g).unwrap().values, &reference);
        let old = baseline::all_pairs_f32(&g).unwrap();
        prop_assert_eq!(&all_pairs_f32_every_row(&g).unwrap(), &old);
        assert_f32_is_close(&all_pairs_f32_with(&g, SMALL_CELLS).unwrap().values, &reference);
    }

    /// Through separators of 3-node cells on random graphs (integer weights: many equal
    /// paths, ties between hubs), against Floyd-Warshall.
    #[test]
    fn separators_give_the_shortest_paths((n, edges) in random_graph(60, true)) {
        let g = graph(n, &edges);
        let fw = floyd_warshall(n, &edges);
        if fw.iter().all(|d| d.is_finite()) {
            assert_f32_is_close(&all_pairs_f32_with(&g, SMALL_CELLS).unwrap().values, &fw);
            assert_f32_is_close(&all_pairs_f32(&g).unwrap().values, &fw);
        } else {
            let a = all_pairs(&g).unwrap_err().to_string();
            prop_assert_eq!(all_pairs_f32_with(&g, SMALL_CELLS).unwrap_err().to_string(), a);
        }
    }
}
