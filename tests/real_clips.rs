//! The whole pipeline on real CMU clips from `../shared/mocap`.
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{GlobalDof, Method, Metric};
use reseq_tests::{assert_section_10, run_stages, shared_mocap, RunSettings};

fn read(name: &str) -> Option<reseq_artifacts::Motion> {
    let dir = shared_mocap()?;
    let path = dir.join("cmu/bvh").join(name);
    Some(reseq_mocap::read_bvh_file(&path, &reseq_mocap::ReadOptions::default()).unwrap())
}

/// Every method x metric x global combination, checking what a user is promised: the output
/// starts and ends where asked, is at least as long as asked, copies source frames exactly,
/// and is BVH that the strictest reader accepts.
fn all_combinations(clip: &str, start: usize, end: usize, min_frames: usize) {
    let Some(dir) = shared_mocap() else { return };
    let clips = [dir.join("cmu/bvh").join(clip)];
    for method in [Method::Isomap, Method::StIsomap] {
        for metric in [Metric::L2, Metric::Lee] {
            for global in [GlobalDof::Include, GlobalDof::Exclude] {
                let s = RunSettings {
                    method,
                    metric,
                    global,
                    start,
                    end,
                    min_frames: Some(min_frames),
                };
                let out = run_stages(&clips, s);
                let (frames, motion) = (&out.path.frames, &out.motion);
                assert_eq!(frames.first(), Some(&start), "{clip} {s:?}");
                assert_eq!(frames.last(), Some(&end), "{clip} {s:?}");
                assert!(frames.len() >= min_frames, "{clip} {s:?}: {} frames", frames.len());
                assert_eq!(out.graph.components, 1);
                assert!(out.graph.k >= out.graph.min_k);
                assert!((1..=10).contains(&out.embedding.elbow));
                assert_section_10(&out.bvh, frames.len(), motion.value_text.exponents);
                // Read back: every output frame is its source frame, value for value.
                let back = reseq_mocap::parse_bvh(
                    out.bvh.as_bytes(),
                    "resequenced.bvh",
                    &reseq_mocap::ReadOptions {
                        lead_in: reseq_mocap::LeadIn::Keep,
                        ..Default::default()
                    },
                )
                .unwrap();
                assert_eq!(back.frames, frames.len());
                for (t, &f) in frames.iter().enumerate() {
                    assert_eq!(
                        back.channel_row(t),
                        motion.channel_row(f),
                        "{clip} {s:?} output frame {t}"
                    );
                }
            }
        }
    }
}

#[test]
fn walk_16_15_end_to_end_every_combination() {
    all_combinations("16_15.bvh", 0, 400, 420);
}

#[test]
fn dance_05_20_end_to_end_every_combination() {
    all_combinations("05_20.bvh", 100, 900, 300);
}

#[test]
fn pipeline_is_deterministic() {
    let Some(dir) = shared_mocap() else { return };
    let clips = [dir.join("cmu/bvh/16_15.bvh")];
    let s = RunSettings {
        method: Method::StIsomap,
        metric: Metric::Lee,
        global: GlobalDof::Exclude,
        start: 0,
        end: 400,
        min_frames: None,
    };
    let a = run_stages(&clips, s);
    let b = run_stages(&clips, s);
    assert_eq!(a.bvh, b.bvh);
    assert_eq!(a.embedding, b.embedding);
}

/// A library of real clips through neighbour lists: the graph is the dense route's, for
/// Isomap and ST-Isomap, with both metrics (Lee: the same bits; L2: the same edges, weights
/// within rounding of the Gram form), and its geodesics agree.
#[test]
fn library_neighbour_lists_give_the_dense_graphs() {
    let names = ["14_08.bvh", "16_15.bvh", "05_20.bvh", "16_36.bvh", "07_01.bvh", "60_01.bvh"];
    let mut clips = Vec::new();
    for name in names {
        let Some(m) = read(name) else { return };
        clips.push(m);
    }
    let library = reseq_mocap::concat(clips).unwrap();
    assert!(library.frames > 4000, "{} frames", library.frames);
    let t = reseq_tangent::linearise(
        &library,
        &reseq_tangent::TangentSettings { global: GlobalDof::Exclude },
    )
    .unwrap();
    for metric in [Metric::Lee, Metric::L2] {
        let ms = reseq_metric::MetricSettings::new(metric);
        let dense = reseq_metric::distances(&library, &t, &ms).unwrap();
        let lists = reseq_metric::nearest(&library, &t, &ms, 400).unwrap();
        for (method, k) in [(Method::Isomap, 10), (Method::StIsomap, 6)] {
            let s = reseq_graph::GraphSettings {
                method,
                k: reseq_graph::KChoice::Fixed(k),
                keep_largest: true,
                ..Default::default()
            };
            let a = reseq_graph::build(&dense, &s).unwrap();
            let mut b = reseq_graph::build_from_neighbours(&lists, &s).unwrap();
            assert_eq!(
                (&a.frames, &a.row_offsets, &a.neighbours),
                (&b.frames, &b.row_offsets, &b.neighbours),
                "{metric} {method}"
            );
            let worst = a
                .weights
                .iter()
                .zip(&b.weights)
                .map(|(x, y)| (x - y).abs() / x.abs().max(1e-12))
                .fold(0.0, f64::max);
            match metric {
                Metric::Lee => assert_eq!(a.weights, b.weights, "{method}"),
                Metric::L2 => assert!(worst < 1e-6, "{method}: weights differ by {worst:e}"),
            }
            // The minimum k is searched only up to the lists' length.
            assert!(b.min_k == a.min_k || (b.min_k == 0 && a.min_k > 400), "{metric} {method}");
            b.min_k = a.min_k;
            if metric == Metric::Lee {
                assert_eq!(a, b, "{method}");
            }
        }
    }
}

/// The f32 route `reseq run` takes above 5000 nodes, against the f64 route of the stage
/// commands on a real library graph (five walks and a dance, Isomap, L2, k = 10): the
/// geodesics through separators are within 2^-24 + 1e-12 relative of the f64 ones, those by
/// a Dijkstra from every node are the f64 ones rounded to f32 and the bits of the
/// implementation before the packed queue, and the embedding
/// has the f64 route's eigenvalues within 2e-6 l_1 and R(1..10) within 1e-4.
#[test]
fn f32_geodesics_and_implicit_mds_agree_with_the_f64_route_on_a_library() {
    let names = ["07_01.bvh", "07_02.bvh", "07_03.bvh", "07_04.bvh", "16_15.bvh", "05_20.bvh"];
    let mut clips = Vec::new();
    for name in names {
        let Some(m) = read(name) else { return };
        clips.push(m);
    }
    let library = reseq_mocap::concat(clips).unwrap();
    let t = reseq_tangent::linearise(
        &library,
        &reseq_tangent::TangentSettings { global: GlobalDof::Exclude },
    )
    .unwrap();
    let ms = reseq_metric::MetricSettings::new(Metric::L2);
    let lists = reseq_metric::nearest(&library, &t, &ms, 10).unwrap();
    let s = reseq_graph::GraphSettings {
        method: Method::Isomap,
        k: reseq_graph::KChoice::Fixed(10),
        keep_largest: true,
        ..Default::default()
    };
    let graph = reseq_graph::build_from_neighbours(&lists, &s).unwrap();
    assert!(graph.nodes() > 2000, "{} nodes", graph.nodes());
    let full = reseq_geodesic::all_pairs(&graph).unwrap();
    let every = reseq_geodesic::all_pairs_f32_every_row(&graph).unwrap();
    // The packed decrease-key queue gives the bits of the binary heap it replaced.
    let before = reseq_geodesic::baseline::all_pairs_f32(&graph).unwrap();
    assert!(
        every == before,
        "all_pairs_f32_every_row differs from the implementation before its queue"
    );
    for (i, (&c, &f)) in every.values.iter().zip(&full.values).enumerate() {
        assert_eq!(c, f as f32, "entry {i}");
        assert!((c as f64 - f).abs() <= f * 2f64.powi(-24), "entry {i}");
    }
    // Through separators (what run uses): within 2^-24 + 1e-12 relative of the f64 matrix.
    let compact = reseq_geodesic::all_pairs_f32(&graph).unwrap();
    assert_eq!(compact.frames, full.frames);
    for (i, (&c, &f)) in compact.values.iter().zip(&full.values).enumerate() {
        assert!((c as f64 - f).abs() <= f * (2f64.powi(-24) + 1e-12), "entry {i}: {c} vs {f}");
    }
    let mds = reseq_mds::MdsSettings { dims: reseq_mds::Dims::Fixed(4) };
    let dense = reseq_mds::embed(&full, &mds).unwrap();
    let implicit = reseq_mds::embed_f32(compact.frames, compact.values, &mds).unwrap();
    let l1 = dense.eigenvalues[0];
    for (a, b) in implicit.eigenvalues.iter().zip(&dense.eigenvalues) {
        assert!((a - b).abs() <= 2.0 * reseq_mds::COMPACT_TOLERANCE * l1, "{a} vs {b}");
    }
    for (d, (a, b)) in implicit.residual_variance.iter().zip(&dense.residual_variance).enumerate() {
        assert!((a - b).abs() <= 1e-4, "R({}): {a} vs {b}", d + 1);
    }
    assert_eq!(implicit.elbow, dense.elbow);
}
