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
    let Some(motion) = read(clip) else { return };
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
                let out = run_stages(&motion, s);
                let frames = &out.path.frames;
                assert_eq!(frames.first(), Some(&start), "{clip} {s:?}");
                assert_eq!(frames.last(), Some(&end), "{clip} {s:?}");
                assert!(frames.len() >= min_frames, "{clip} {s:?}: {} frames", frames.len());
                assert_eq!(out.graph.components, 1);
                assert!(out.graph.k >= out.graph.min_k);
                assert!((1..=10).contains(&out.embedding.elbow));
                assert_section_10(&out.bvh, frames.len());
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
    let Some(motion) = read("16_15.bvh") else { return };
    let s = RunSettings {
        method: Method::StIsomap,
        metric: Metric::Lee,
        global: GlobalDof::Exclude,
        start: 0,
        end: 400,
        min_frames: None,
    };
    let a = run_stages(&motion, s);
    let b = run_stages(&motion, s);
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
