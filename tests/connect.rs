//! `--connect` against scikit-learn: the geodesics of a library that k = 4 disconnects,
//! from tests/fixtures/sklearn_connect.json (written once by tests/sklearn_connect.py).
#![allow(clippy::unwrap_used)]

use reseq_artifacts::{Distances, GlobalDof, Method, Metric};

#[test]
fn connect_matches_scikit_learn_geodesics() {
    let text = include_str!("fixtures/sklearn_connect.json");
    let fixture: serde_json::Value = serde_json::from_str(text).unwrap();
    let points: Vec<Vec<f64>> = serde_json::from_value(fixture["points"].clone()).unwrap();
    let expected: Vec<Vec<f64>> = serde_json::from_value(fixture["geodesics"].clone()).unwrap();
    let k = fixture["n_neighbors"].as_u64().unwrap() as usize;
    let n = points.len();
    let euclid = |a: &[f64], b: &[f64]| -> f64 {
        a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
    };
    let values = (0..n * n).map(|e| euclid(&points[e / n], &points[e % n])).collect();
    let d = Distances {
        frames: n,
        values,
        metric: Metric::L2,
        global: GlobalDof::Exclude,
        frame_time: 1.0 / 120.0,
        clip_starts: vec![0],
    };
    let s = reseq_graph::GraphSettings {
        method: Method::Isomap,
        k: reseq_graph::KChoice::Fixed(k),
        ..Default::default()
    };
    // Without --connect the library is refused, and the message offers --connect.
    let e = reseq_graph::build(&d, &s).unwrap_err().to_string();
    assert!(e.contains("3 connected components") && e.contains("--connect"), "{e}");
    let g =
        reseq_graph::build(&d, &reseq_graph::GraphSettings { connect: true, ..s.clone() }).unwrap();
    assert_eq!((g.nodes(), g.components), (n, 3));
    let geo = reseq_geodesic::all_pairs(&g).unwrap();
    assert_eq!(expected.len(), n);
    for (a, row) in expected.iter().enumerate() {
        for (b, &theirs) in row.iter().enumerate() {
            let ours = geo.get(a, b);
            assert!(
                (ours - theirs).abs() <= 1e-12 * theirs.max(1.0),
                "{a} {b}: {ours} vs {theirs}"
            );
        }
    }
    // Joining and dropping components are two answers to one question.
    let both = reseq_graph::GraphSettings { connect: true, keep_largest: true, ..s };
    assert!(reseq_graph::build(&d, &both).unwrap_err().to_string().contains("exclude each other"));
}
