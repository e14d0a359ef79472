//! Criterion bench of classical MDS on the all-pairs geodesics of the synthetic n = 3000
//! graph (the geodesic bench's graph), embedded in 4 dimensions.
//!
//! At n = 3000 (above the 2000-node limit of the full decomposition) `embed` takes the
//! block subspace-iteration path, falling back to the full decomposition only if that does
//! not converge. `mds/full_evd/3000` times that full decomposition alone (the same faer call
//! with `Par::Seq` on the same doubly centred matrix), so the two can be compared: an
//! `embed` well below it took the subspace path.
//!
//! Run: `cargo bench -p reseq-mds --bench embed`

use criterion::{black_box, criterion_group, criterion_main, Criterion};
use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
use faer::{Mat, Par};
use reseq_artifacts::Geodesics;
use reseq_mds::{Dims, MdsSettings};

// The graph generator and a plain all-pairs Dijkstra, shared with the geodesic bench by path
// so that reseq-mds does not depend on another stage crate.
#[path = "../../geodesic/benches/synthetic/mod.rs"]
mod synthetic;

/// `B = -1/2 J G2 J` of a dense symmetric `n x n` geodesic matrix.
fn double_centred(g: &[f64], n: usize) -> Mat<f64> {
    let means: Vec<f64> = (0..n)
        .map(|a| g[a * n..(a + 1) * n].iter().map(|v| v * v).sum::<f64>() / n as f64)
        .collect();
    let grand = means.iter().sum::<f64>() / n as f64;
    Mat::from_fn(n, n, |i, j| {
        let v = g[i * n + j];
        -0.5 * ((v * v + grand) - (means[i] + means[j]))
    })
}

/// The full symmetric eigendecomposition, as the stage's full path runs it.
fn full_evd(b: &Mat<f64>) -> f64 {
    let n = b.nrows();
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    let ok = self_adjoint_evd(
        b.as_ref(),
        s.as_mut(),
        Some(u.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    assert!(ok.is_ok(), "the full decomposition failed");
    s.column_vector()[n - 1]
}

fn benches(c: &mut Criterion) {
    let g = synthetic::bench_graph(3000);
    let n = g.nodes();
    let values = synthetic::all_pairs(&g);
    let b = double_centred(&values, n);
    let geodesics = Geodesics { frames: g.frames.clone(), values, sources: None };
    let settings = MdsSettings { dims: Dims::Fixed(4) };
    let e = reseq_mds::embed(&geodesics, &settings).map_err(|e| e.to_string());
    if let Ok(e) = &e {
        eprintln!("eigenvalues: {:?}", e.eigenvalues);
    }
    assert!(e.is_ok(), "embed failed: {e:?}");

    let mut group = c.benchmark_group("mds");
    group.sample_size(10);
    group.bench_function("embed4/3000", |bench| {
        bench.iter(|| reseq_mds::embed(black_box(&geodesics), &settings).map(|e| e.coords.len()))
    });
    group.bench_function("full_evd/3000", |bench| bench.iter(|| full_evd(black_box(&b))));
    group.finish();
}

criterion_group!(embed, benches);
criterion_main!(embed);
