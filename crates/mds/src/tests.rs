#![allow(clippy::unwrap_used)]

use super::*;

/// A deterministic sequence in [0, 1) for test data.
struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
}

fn geodesics_from_points(points: &[Vec<f64>]) -> Geodesics {
    let n = points.len();
    let mut values = vec![0.0; n * n];
    for a in 0..n {
        for b in 0..n {
            values[a * n + b] = euclid(&points[a], &points[b]);
        }
    }
    Geodesics { frames: (0..n).collect(), values, sources: None }
}

fn euclid(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| (x - y) * (x - y)).sum::<f64>().sqrt()
}

/// Largest difference between the embedding's pairwise distances and `g`.
fn distance_error(e: &Embedding, g: &Geodesics) -> f64 {
    let n = e.nodes();
    let mut worst = 0.0f64;
    for a in 0..n {
        for b in 0..n {
            worst = worst.max((euclid(e.point(a), e.point(b)) - g.get(a, b)).abs());
        }
    }
    worst
}

fn fixed(d: usize) -> MdsSettings {
    MdsSettings { dims: Dims::Fixed(d) }
}

fn line_points(n: usize, seed: u64) -> Vec<Vec<f64>> {
    let mut r = Lcg(seed);
    (0..n).map(|_| vec![10.0 * r.next() - 3.0]).collect()
}

#[test]
fn line_is_recovered_up_to_a_rigid_motion() {
    // n = 40 takes the full decomposition, n = 450 the subspace iteration.
    for n in [40, 450] {
        let pts = line_points(n, 7);
        let g = geodesics_from_points(&pts);
        let e = embed(&g, &fixed(1)).unwrap();
        assert_eq!(e.dims, 1);
        assert_eq!(e.frames, g.frames);
        assert!(distance_error(&e, &g) < 1e-9, "n = {n}: {}", distance_error(&e, &g));
        assert!(e.residual_variance[0] < 1e-12, "{:?}", e.residual_variance);
        // l_1 = sum of squared deviations from the mean (the scatter of the points).
        let mean = pts.iter().map(|p| p[0]).sum::<f64>() / n as f64;
        let scatter: f64 = pts.iter().map(|p| (p[0] - mean).powi(2)).sum();
        assert!((e.eigenvalues[0] - scatter).abs() < 1e-9 * scatter);
        assert_eq!(e.eigenvalues.len(), 10);
        // The coordinate is the centred position, up to the sign the convention fixes.
        let s = if e.coords[0] * (pts[0][0] - mean) > 0.0 { 1.0 } else { -1.0 };
        for (a, p) in pts.iter().enumerate() {
            assert!((e.coords[a] - s * (p[0] - mean)).abs() < 1e-9);
        }
        // A flat curve: every R(d) is ~0, the elbow is 1.
        let auto = embed(&g, &MdsSettings::default()).unwrap();
        assert_eq!(auto.elbow, 1);
        assert_eq!(auto.dims, 1);
    }
}

#[test]
fn zero_eigenvalues_are_reported_and_their_coordinates_are_zero() {
    let g = geodesics_from_points(&line_points(60, 3));
    let e = embed(&g, &fixed(4)).unwrap();
    assert_eq!(e.dims, 4);
    let l1 = e.eigenvalues[0];
    assert!(l1 > 1.0);
    for &l in &e.eigenvalues[1..] {
        assert!(l.abs() <= 1e-9 * l1, "{l}");
    }
    for a in 0..e.nodes() {
        assert_eq!(&e.point(a)[1..], &[0.0, 0.0, 0.0]);
        assert!(e.point(a)[0] != 0.0);
    }
    // The extra zero dimensions do not change any distance.
    assert!(distance_error(&e, &g) < 1e-9);
}

#[test]
fn plane_has_zero_residual_variance_at_two_dims() {
    let mut r = Lcg(11);
    // An anisotropic cloud so that l_1 and l_2 are well apart.
    let pts: Vec<Vec<f64>> = (0..80).map(|_| vec![8.0 * r.next(), 3.0 * r.next()]).collect();
    let g = geodesics_from_points(&pts);
    let e = embed(&g, &MdsSettings::default()).unwrap();
    let rv = &e.residual_variance;
    assert_eq!(rv.len(), 10);
    assert!(rv[0] > 1e-3, "{rv:?}");
    assert!(rv[1] < 1e-12, "{rv:?}");
    assert_eq!(e.elbow, 2);
    assert_eq!(e.dims, 2);
    assert!(distance_error(&e, &g) < 1e-9);
    // l_1, l_2 are the eigenvalues of the scatter matrix of the centred points.
    let n = pts.len() as f64;
    let mx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let my = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let sxx: f64 = pts.iter().map(|p| (p[0] - mx).powi(2)).sum();
    let syy: f64 = pts.iter().map(|p| (p[1] - my).powi(2)).sum();
    let sxy: f64 = pts.iter().map(|p| (p[0] - mx) * (p[1] - my)).sum();
    let half_tr = 0.5 * (sxx + syy);
    let disc = (0.25 * (sxx - syy).powi(2) + sxy * sxy).sqrt();
    assert!((e.eigenvalues[0] - (half_tr + disc)).abs() < 1e-9 * half_tr);
    assert!((e.eigenvalues[1] - (half_tr - disc)).abs() < 1e-9 * half_tr);
    assert!(e.eigenvalues[2].abs() < 1e-9 * half_tr);
}

#[test]
fn circle_in_3d_is_exact_in_two_dims() {
    // A circle of radius 2 in a tilted plane, G = chord (3-D Euclidean) distances.
    let n = 36;
    let (u, v) = ([1.0, 0.0, 1.0], [0.0, 1.0, 0.0]);
    let s = std::f64::consts::FRAC_1_SQRT_2;
    let pts: Vec<Vec<f64>> = (0..n)
        .map(|i| {
            let t = 2.0 * std::f64::consts::PI * i as f64 / n as f64;
            let (c, sn) = (2.0 * t.cos(), 2.0 * t.sin());
            (0..3).map(|k| 5.0 + c * u[k] * s + sn * v[k]).collect()
        })
        .collect();
    let g = geodesics_from_points(&pts);
    let e = embed(&g, &fixed(2)).unwrap();
    assert!(e.residual_variance[1] < 1e-12, "{:?}", e.residual_variance);
    assert!(e.residual_variance[0] > 0.1);
    assert!(distance_error(&e, &g) < 1e-9);
    // Equally spaced points on a circle of radius r: l_1 = l_2 = n r^2 / 2, the rest 0.
    let l = n as f64 * 4.0 / 2.0;
    assert!((e.eigenvalues[0] - l).abs() < 1e-9 * l && (e.eigenvalues[1] - l).abs() < 1e-9 * l);
    assert!(e.eigenvalues[2].abs() < 1e-9 * l);
    // Every point is at distance 2 from the centre (the origin of the embedding).
    for a in 0..n {
        assert!((euclid(e.point(a), &[0.0, 0.0]) - 2.0).abs() < 1e-9);
    }
}

#[test]
fn sign_convention() {
    let mut v =
        Mat::from_fn(3, 3, |i, j| [[0.5, -0.2, -0.1], [-0.5, 0.9, 0.3], [0.1, 0.0, -0.3]][i][j]);
    fix_signs(&mut v);
    // Column 0: a tie between rows 0 and 1; row 0 is positive, so unchanged.
    assert_eq!([v[(0, 0)], v[(1, 0)], v[(2, 0)]], [0.5, -0.5, 0.1]);
    // Column 1: row 1 largest, positive already.
    assert_eq!([v[(0, 1)], v[(1, 1)], v[(2, 1)]], [-0.2, 0.9, 0.0]);
    // Column 2: a tie between rows 1 (+0.3) and 2 (-0.3): row 1 wins and is positive.
    assert_eq!([v[(0, 2)], v[(1, 2)], v[(2, 2)]], [-0.1, 0.3, -0.3]);
    let mut w = Mat::from_fn(2, 1, |i, _| [-0.5, 0.5][i]);
    fix_signs(&mut w);
    assert_eq!([w[(0, 0)], w[(1, 0)]], [0.5, -0.5]);

    // On a real embedding: every coordinate column's largest-magnitude entry is positive.
    let mut r = Lcg(5);
    let pts: Vec<Vec<f64>> = (0..50).map(|_| (0..3).map(|_| r.next()).collect()).collect();
    let e = embed(&geodesics_from_points(&pts), &fixed(3)).unwrap();
    for d in 0..3 {
        let col: Vec<f64> = (0..50).map(|a| e.point(a)[d]).collect();
        let big = col.iter().copied().fold(0.0, |m: f64, x| if x.abs() > m.abs() { x } else { m });
        assert!(big > 0.0, "column {d}");
    }
}

#[test]
fn two_points_and_one_point() {
    let g = Geodesics { frames: vec![4, 9], values: vec![0.0, 3.0, 3.0, 0.0], sources: None };
    let e = embed(&g, &MdsSettings::default()).unwrap();
    assert_eq!(e.frames, vec![4, 9]);
    assert_eq!(e.eigenvalues.len(), 2);
    assert!((e.eigenvalues[0] - 4.5).abs() < 1e-12 && e.eigenvalues[1].abs() < 1e-12);
    assert_eq!(e.dims, 1);
    // u = (1, -1)/sqrt 2: a tie in magnitude, the lower index is positive.
    assert!((e.coords[0] - 1.5).abs() < 1e-12 && (e.coords[1] + 1.5).abs() < 1e-12);
    assert!(e.residual_variance.iter().all(|&r| r < 1e-12));
    assert_eq!(e.elbow, 1);

    let one = Geodesics { frames: vec![7], values: vec![0.0], sources: None };
    let e = embed(&one, &MdsSettings::default()).unwrap();
    assert_eq!(
        (e.dims, e.coords, e.eigenvalues, e.residual_variance, e.elbow),
        (1, vec![0.0], vec![0.0], vec![0.0], 1)
    );
    assert!(matches!(embed(&one, &fixed(2)), Err(MdsError::TooFewNodes { dims: 2, nodes: 1 })));
}

#[test]
fn all_equal_distances_give_zero_residual_variance() {
    let g = Geodesics { frames: vec![0, 1, 2], values: vec![0.0; 9], sources: None };
    let e = embed(&g, &MdsSettings::default()).unwrap();
    assert_eq!(e.residual_variance, vec![0.0; 3]);
    assert_eq!(e.coords, vec![0.0; 3]);
    assert_eq!(e.elbow, 1);
}

#[test]
fn setting_errors() {
    let g = geodesics_from_points(&line_points(12, 1));
    assert!(matches!(embed(&g, &fixed(0)), Err(MdsError::DimsOutOfRange(0))));
    assert!(matches!(embed(&g, &fixed(11)), Err(MdsError::DimsOutOfRange(11))));
    assert!(embed(&g, &fixed(10)).is_ok());
    let small = geodesics_from_points(&line_points(3, 1));
    assert!(matches!(embed(&small, &fixed(4)), Err(MdsError::TooFewNodes { dims: 4, nodes: 3 })));
    let empty = Geodesics { frames: vec![], values: vec![], sources: None };
    assert!(matches!(embed(&empty, &MdsSettings::default()), Err(MdsError::Empty)));
    let mut asym = small.clone();
    asym.values[1] += 1.0;
    let err = embed(&asym, &MdsSettings::default()).unwrap_err();
    assert!(matches!(err, MdsError::NotSymmetric { a: 0, b: 1, .. }), "{err}");
    let mut diag = small.clone();
    diag.values[4] = 1.0;
    assert!(matches!(embed(&diag, &fixed(1)), Err(MdsError::NonzeroDiagonal { a: 1, .. })));
    let mut nan = small;
    nan.values[2] = f64::NAN;
    nan.values[6] = f64::NAN;
    assert!(matches!(embed(&nan, &fixed(1)), Err(MdsError::BadValue { a: 0, b: 2, .. })));
    assert!(DimsOutOfRange_message_mentions_range());
}

#[allow(non_snake_case)]
fn DimsOutOfRange_message_mentions_range() -> bool {
    MdsError::DimsOutOfRange(11).to_string().contains("from 1 to 10")
}

#[test]
fn header_records_dims() {
    let h = header(&fixed(3));
    assert_eq!(h.kind, ArtifactKind::Embedding);
    assert_eq!(h.settings.get("dims").map(String::as_str), Some("3"));
    let h = header(&MdsSettings::default());
    assert_eq!(h.settings.get("dims").map(String::as_str), Some("auto"));
    assert_eq!(h.producer, "reseq-mds");
}

#[test]
fn elbow_of_hand_made_curves() {
    // A sharp knee at 3.
    assert_eq!(elbow(&[0.9, 0.5, 0.1, 0.09, 0.08, 0.07, 0.06, 0.05, 0.04, 0.03]), 3);
    // A knee at 2.
    assert_eq!(elbow(&[0.6, 0.05, 0.04, 0.04, 0.03, 0.03, 0.02, 0.02, 0.01, 0.01]), 2);
    // Two points equally far below the line (1, 1) -- (10, 0.1): the smaller d wins.
    let line = |d: usize| 1.0 - 0.1 * (d - 1) as f64;
    let mut tie: Vec<f64> = (1..=10).map(line).collect();
    tie[2] = line(3) - 0.3;
    tie[4] = line(5) - 0.3;
    assert_eq!(elbow(&tie), 3);
    tie[4] = line(5) - 0.31;
    assert_eq!(elbow(&tie), 5);
    // A straight line: every point is on it, so d = 1.
    let straight: Vec<f64> = (1..=10).map(line).collect();
    assert_eq!(elbow(&straight), 1);
    // Flat curves.
    assert_eq!(elbow(&[0.5; 10]), 1);
    assert_eq!(elbow(&[0.5, 0.2, 0.5 - 0.5e-6, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5, 0.5 - 0.9e-6]), 1);
    // Rising curve: R(1) < R(10) counts as flat.
    assert_eq!(elbow(&[0.1, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.0, 0.2]), 1);
    // Shorter curves (n < 10): the line ends at the last d.
    assert_eq!(elbow(&[0.8, 0.1, 0.05, 0.0]), 2);
    assert_eq!(elbow(&[0.8, 0.0]), 1);
    assert_eq!(elbow(&[0.3]), 1);
}

#[test]
fn residual_variance_matches_a_direct_computation() {
    let mut r = Lcg(99);
    let n = 40;
    // Non-Euclidean "geodesics": L1 distances of 4-D points.
    let pts: Vec<Vec<f64>> = (0..n).map(|_| (0..4).map(|_| r.next()).collect()).collect();
    let mut values = vec![0.0; n * n];
    for a in 0..n {
        for b in 0..n {
            values[a * n + b] = pts[a].iter().zip(&pts[b]).map(|(x, y)| (x - y).abs()).sum();
        }
    }
    let g = Geodesics { frames: (0..n).collect(), values, sources: None };
    let m = 10;
    let y: Vec<f64> = (0..n * m).map(|_| r.next() - 0.5).collect();
    let rv = residual_variance(&g, &y, m);
    for d in 1..=m {
        let xs: Vec<f64> = g.values.clone();
        let ys: Vec<f64> = (0..n * n)
            .map(|k| euclid(&y[(k / n) * m..(k / n) * m + d], &y[(k % n) * m..(k % n) * m + d]))
            .collect();
        let mx = xs.iter().sum::<f64>() / xs.len() as f64;
        let my = ys.iter().sum::<f64>() / ys.len() as f64;
        let sxy: f64 = xs.iter().zip(&ys).map(|(x, y)| (x - mx) * (y - my)).sum();
        let sxx: f64 = xs.iter().map(|x| (x - mx).powi(2)).sum();
        let syy: f64 = ys.iter().map(|y| (y - my).powi(2)).sum();
        let expect = 1.0 - sxy * sxy / (sxx * syy);
        assert!((rv[d - 1] - expect).abs() < 1e-12, "d = {d}: {} vs {expect}", rv[d - 1]);
    }
}

/// Geodesics of a noisy swiss roll over a k-NN graph: an Isomap-like matrix whose B has
/// negative eigenvalues.
fn swiss_roll_geodesics(n: usize, k: usize) -> Geodesics {
    let mut r = Lcg(2024);
    let pts: Vec<[f64; 3]> = (0..n)
        .map(|_| {
            let t = 1.5 * std::f64::consts::PI * (1.0 + 2.0 * r.next());
            let h = 21.0 * r.next();
            let noise = 0.3;
            [t * t.cos() + noise * r.next(), h + noise * r.next(), t * t.sin() + noise * r.next()]
        })
        .collect();
    let d = |a: usize, b: usize| euclid(&pts[a], &pts[b]);
    // Union-symmetrised k-NN graph, dense adjacency.
    let mut w = vec![f64::INFINITY; n * n];
    for a in 0..n {
        let mut order: Vec<usize> = (0..n).filter(|&b| b != a).collect();
        order.sort_by(|&x, &y| d(a, x).total_cmp(&d(a, y)).then(x.cmp(&y)));
        for &b in &order[..k] {
            w[a * n + b] = d(a, b);
            w[b * n + a] = d(a, b);
        }
    }
    // Dense Dijkstra from every node.
    let mut values = vec![0.0; n * n];
    for s in 0..n {
        let mut dist = vec![f64::INFINITY; n];
        let mut done = vec![false; n];
        dist[s] = 0.0;
        for _ in 0..n {
            let u =
                (0..n).filter(|&u| !done[u]).min_by(|&a, &b| dist[a].total_cmp(&dist[b])).unwrap();
            done[u] = true;
            for v in 0..n {
                let c = dist[u] + w[u * n + v];
                if c < dist[v] {
                    dist[v] = c;
                }
            }
        }
        assert!(dist.iter().all(|x| x.is_finite()), "k-NN graph is disconnected");
        values[s * n..(s + 1) * n].copy_from_slice(&dist);
    }
    for a in 0..n {
        for b in 0..a {
            let m = values[a * n + b].min(values[b * n + a]);
            values[a * n + b] = m;
            values[b * n + a] = m;
        }
    }
    Geodesics { frames: (0..n).collect(), values, sources: None }
}

type Solver = fn(MatRef<'_, f64>, usize) -> Result<(Vec<f64>, Mat<f64>), MdsError>;

fn assert_pairs_agree(b: MatRef<'_, f64>, vector_tol: f64) {
    assert_solver_agrees(subspace_top, b, vector_tol);
    assert_solver_agrees(krylov_top, b, vector_tol);
}

fn assert_solver_agrees(solver: Solver, b: MatRef<'_, f64>, vector_tol: f64) {
    let (vf, mut uf) = full_top(b, 10).unwrap();
    let (vs, mut us) = solver(b, 10).unwrap();
    fix_signs(&mut uf);
    fix_signs(&mut us);
    let l1 = vf[0];
    for k in 0..10 {
        assert!((vf[k] - vs[k]).abs() <= 1e-8 * l1, "eigenvalue {k}: {} vs {}", vf[k], vs[k]);
        let diff = (0..b.nrows()).map(|i| (uf[(i, k)] - us[(i, k)]).abs()).fold(0.0, f64::max);
        assert!(diff < vector_tol, "eigenvector {k} differs by {diff}");
    }
}

#[test]
fn subspace_iteration_agrees_with_the_full_decomposition() {
    let g = swiss_roll_geodesics(600, 8);
    let b = double_centered(&g);
    let (all, _) = symmetric_eigen(b.as_ref()).unwrap();
    let n = all.len();
    // The test matrix is Isomap-like: it has negative eigenvalues, and its top 11 are apart
    // enough for the eigenvectors to be well defined.
    assert!(all[0] < -1e-3 * all[n - 1], "lowest {} vs top {}", all[0], all[n - 1]);
    for k in 0..10 {
        let gap = all[n - 1 - k] - all[n - 2 - k];
        assert!(gap > 1e-4 * all[n - 1], "gap {k}: {gap}");
    }
    assert_pairs_agree(b.as_ref(), 1e-6);
}

#[test]
fn subspace_iteration_finds_the_top_algebraic_eigenvalues_past_large_negative_ones() {
    // B = Q diag(l) Q' with 30 negative eigenvalues larger in magnitude than l_3..l_10:
    // unshifted subspace iteration with 20 columns would lock onto the negative ones.
    let n = 450;
    let mut r = Lcg(77);
    let q = orthonormal_basis(Mat::from_fn(n, n, |_, _| r.next() - 0.5).as_ref());
    let mut l: Vec<f64> = (0..n).map(|i| 0.01 * (i as f64 / n as f64)).collect();
    let top = [100.0, 60.0, 30.0, 20.0, 15.0, 12.0, 10.0, 9.0, 8.0, 7.0];
    l[..10].copy_from_slice(&top);
    for (i, v) in l[10..40].iter_mut().enumerate() {
        *v = -40.0 - i as f64;
    }
    let b = Mat::from_fn(n, n, |i, j| (0..n).map(|k| q[(i, k)] * l[k] * q[(j, k)]).sum::<f64>());
    let b = Mat::from_fn(n, n, |i, j| 0.5 * (b[(i, j)] + b[(j, i)]));
    let (vals, vecs) = subspace_top(b.as_ref(), 10).unwrap();
    for k in 0..10 {
        assert!((vals[k] - top[k]).abs() < 1e-8 * 100.0, "{k}: {}", vals[k]);
        // The vector is +-q_k.
        let dot: f64 = (0..n).map(|i| vecs[(i, k)] * q[(i, k)]).sum();
        assert!((dot.abs() - 1.0).abs() < 1e-9, "{k}: {dot}");
    }
    assert_pairs_agree(b.as_ref(), 1e-8);
}

/// A clustered spectrum (60 eigenvalues 0.001 apart) stalls subspace iteration, the last
/// resort of the Krylov route above 1200 columns: its rate l_21 / l_10 is 0.989, so after
/// 500 iterations the residuals are far above 1e-10 l_1, and it says so (issue 13). Block
/// Lanczos, whose basis here reaches all 60 columns, is exact on the same matrix.
#[test]
fn subspace_iteration_that_stalls_says_how_far_it_got() {
    let n = 60;
    let b = Mat::from_fn(n, n, |i, j| if i == j { 1.0 - 0.001 * i as f64 } else { 0.0 });
    let e = subspace_top(b.as_ref(), 10).unwrap_err();
    let m = e.to_string();
    match e {
        MdsError::NotConverged { n: 60, pairs: 10, iterations: 500, residual, tolerance } => {
            assert!(residual > 1e3 * tolerance, "{m}")
        }
        other => panic!("{other:?}"),
    }
    assert!(
        m.starts_with(
            "subspace iteration on the 60 x 60 MDS matrix did not converge in 500 iterations: \
             the worst residual of the top 10 eigenpairs is "
        ),
        "{m}"
    );
    assert!(m.ends_with(" x l_1, the tolerance is 1e-10 x l_1"), "{m}");
    let (vals, _) = krylov_top(b.as_ref(), 10).unwrap();
    assert!((vals[9] - 0.991).abs() < 1e-12, "{vals:?}");
}

#[test]
fn subspace_path_embedding_is_exact_on_a_plane_and_deterministic_across_threads() {
    let mut r = Lcg(123);
    let pts: Vec<Vec<f64>> = (0..520).map(|_| vec![6.0 * r.next(), 2.0 * r.next(), 0.0]).collect();
    let g = geodesics_from_points(&pts);
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| embed(&g, &MdsSettings::default()).unwrap())
    };
    let e1 = run(1);
    let e3 = run(3);
    assert_eq!(e1, e3);
    assert_eq!(e1.dims, 2);
    assert!(e1.residual_variance[1] < 1e-12);
    assert!(distance_error(&e1, &g) < 1e-9);
}

/// Regression: geodesic distances near 1e160 are finite, but their squares overflow, and the
/// eigensolver failed on the infinite B with "NoConvergence". Now the check names the cause.
#[test]
fn distances_whose_squares_overflow_are_a_clear_error() {
    let mut g = geodesics_from_points(&line_points(12, 1));
    for v in &mut g.values {
        *v *= 1e160;
    }
    let e = embed(&g, &MdsSettings::default()).unwrap_err();
    assert!(matches!(e, MdsError::TooLarge { nodes: 12, .. }), "{e}");
    assert!(e.to_string().contains("too large"), "{e}");
    // 1e140 squares and sums fine, and the line is still recovered in one dimension.
    let mut g = geodesics_from_points(&line_points(12, 1));
    for v in &mut g.values {
        *v *= 1e140;
    }
    assert_eq!(embed(&g, &MdsSettings::default()).unwrap().elbow, 1);
}

// ---------- Landmark MDS ----------

/// The rows of `sources` of a full geodesic matrix, as a landmark artifact.
fn landmark_rows(g: &Geodesics, sources: &[usize]) -> Geodesics {
    let n = g.nodes();
    let values =
        sources.iter().flat_map(|&s| g.values[s * n..(s + 1) * n].iter().copied()).collect();
    Geodesics { frames: g.frames.clone(), values, sources: Some(sources.to_vec()) }
}

#[test]
fn landmark_mds_with_every_node_is_classical_mds() {
    let g = swiss_roll_geodesics(300, 8);
    // All nodes as landmarks, in a scrambled order.
    let sources: Vec<usize> = (0..300).map(|i| (i * 7 + 3) % 300).collect();
    let s = MdsSettings { dims: Dims::Fixed(4) };
    let full = embed(&g, &s).unwrap();
    let lm = embed(&landmark_rows(&g, &sources), &s).unwrap();
    let l1 = full.eigenvalues[0];
    for (a, b) in full.eigenvalues.iter().zip(&lm.eigenvalues) {
        assert!((a - b).abs() <= 1e-9 * l1, "eigenvalue {a} vs {b}");
    }
    let scale = l1.sqrt();
    for p in 0..4 {
        // Up to sign (the sign rule is the same, so the sign should agree too).
        let same = (0..300).map(|a| (full.point(a)[p] - lm.point(a)[p]).abs()).fold(0.0, f64::max);
        let flip = (0..300).map(|a| (full.point(a)[p] + lm.point(a)[p]).abs()).fold(0.0, f64::max);
        assert!(same.min(flip) <= 1e-7 * scale, "coordinate {p}: {same} / {flip}");
        assert!(same <= 1e-7 * scale, "coordinate {p} has the other sign");
    }
    for (a, b) in full.residual_variance.iter().zip(&lm.residual_variance) {
        assert!((a - b).abs() < 1e-9, "R {a} vs {b}");
    }
    assert_eq!(full.elbow, lm.elbow);
}

#[test]
fn landmark_mds_recovers_a_line() {
    // Points on a line at uneven positions: geodesics |x_a - x_b|. Ten landmarks place every
    // point at its position (up to a shift and the sign), and R(1) = 0.
    let mut r = Lcg(5);
    let xs: Vec<f64> = (0..200).map(|_| 10.0 * r.next()).collect();
    let pts: Vec<Vec<f64>> = xs.iter().map(|&x| vec![x]).collect();
    let g = geodesics_from_points(&pts);
    let sources: Vec<usize> = (0..10).map(|i| i * 19 + 1).collect();
    let e = embed(&landmark_rows(&g, &sources), &MdsSettings { dims: Dims::Auto }).unwrap();
    assert_eq!(e.elbow, 1);
    assert_eq!(e.dims, 1);
    assert!(e.residual_variance[0] < 1e-12, "R(1) = {}", e.residual_variance[0]);
    // y_a - y_b = +-(x_a - x_b) for every pair, including the non-landmarks.
    let sign = (e.point(1)[0] - e.point(0)[0]) / (xs[1] - xs[0]);
    assert!((sign.abs() - 1.0).abs() < 1e-9, "scale {sign}");
    for a in 0..200 {
        let expect = sign * (xs[a] - xs[0]);
        let got = e.point(a)[0] - e.point(0)[0];
        assert!((got - expect).abs() < 1e-9, "point {a}: {got} vs {expect}");
    }
    assert_eq!(e.frames, g.frames);
    assert_eq!(e.coords.len(), 200);
}

#[test]
fn landmark_mds_on_a_swiss_roll_matches_full_residual_variance() {
    let g = swiss_roll_geodesics(500, 8);
    let s = MdsSettings { dims: Dims::Fixed(2) };
    let full = embed(&g, &s).unwrap();
    // Landmarks: every 5th node (the max-min choice lives in the geodesic crate).
    let sources: Vec<usize> = (0..100).map(|i| i * 5).collect();
    let lm = embed(&landmark_rows(&g, &sources), &s).unwrap();
    // The roll is noisy (R(2) is about 0.11 for full MDS): the landmark curve must track it.
    assert!(full.residual_variance[1] < full.residual_variance[0], "{:?}", full.residual_variance);
    // The stage reports R on the landmark block; scored against all n^2 geodesics, the
    // landmark embedding of every node explains them about as well as full MDS does.
    let over_all = residual_variance(&g, &lm.coords, 2);
    assert!(
        (full.residual_variance[1] - over_all[1]).abs() < 0.02,
        "R(2): full {} landmarks {}",
        full.residual_variance[1],
        over_all[1]
    );
    // And the curve on the landmark block (what the stage reports) tracks the full one.
    for d in 0..10 {
        let (a, b) = (full.residual_variance[d], lm.residual_variance[d]);
        assert!((a - b).abs() < 0.02, "R({}): full {a} landmark block {b}", d + 1);
    }
    // Deterministic, and the same bits on one thread.
    let pool = rayon::ThreadPoolBuilder::new().num_threads(1).build().unwrap();
    let again = pool.install(|| embed(&landmark_rows(&g, &sources), &s).unwrap());
    assert_eq!(again, lm);
}

#[test]
fn bad_landmark_rows_are_errors() {
    let g = geodesics_from_points(&[vec![0.0], vec![1.0], vec![3.0]]);
    let s = MdsSettings { dims: Dims::Fixed(3) };
    let lm = landmark_rows(&g, &[0, 2]);
    assert!(matches!(embed(&lm, &s), Err(MdsError::TooFewLandmarks { dims: 3, landmarks: 2 })));
    let mut bad = lm.clone();
    bad.values[1] = f64::NAN;
    assert!(matches!(embed(&bad, &MdsSettings::default()), Err(MdsError::BadValue { .. })));
    // The first bad entry in row-major order is the one named.
    let mut bad = lm.clone();
    bad.values[3] = -1.0; // landmark row 1, node 0
    bad.values[5] = f64::INFINITY; // row 1, node 2
    assert!(matches!(
        embed(&bad, &MdsSettings::default()),
        Err(MdsError::BadValue { a: 1, b: 0, value }) if value == -1.0
    ));
    bad.values[2] = f64::INFINITY; // row 0, node 2
    assert!(matches!(
        embed(&bad, &MdsSettings::default()),
        Err(MdsError::BadValue { a: 0, b: 2, .. })
    ));
    let mut bad = lm.clone();
    bad.values[0] = 1.0; // landmark 0 at distance 1 of itself
    assert!(matches!(embed(&bad, &MdsSettings::default()), Err(MdsError::NonzeroDiagonal { .. })));
    let mut bad = lm.clone();
    bad.values.pop();
    assert!(matches!(embed(&bad, &MdsSettings::default()), Err(MdsError::Shape { .. })));
    let one = embed(&landmark_rows(&g, &[1]), &MdsSettings::default()).unwrap();
    assert_eq!(one.coords, vec![0.0; 3]);
}

/// `||B u - l u||` of the worst of the pairs, over `l_1`.
fn worst_residual(b: MatRef<'_, f64>, vals: &[f64], vecs: &Mat<f64>) -> f64 {
    let n = b.nrows();
    let mut worst = 0.0f64;
    for (k, &l) in vals.iter().enumerate() {
        let r2: f64 = (0..n)
            .map(|i| {
                let bu: f64 = (0..n).map(|j| b[(i, j)] * vecs[(j, k)]).sum();
                (bu - l * vecs[(i, k)]).powi(2)
            })
            .sum();
        worst = worst.max(r2.sqrt());
    }
    worst / vals[0]
}

/// `Q diag(l) Q'` for a pseudo-random orthonormal `Q`.
fn with_spectrum(l: &[f64], seed: u64) -> Mat<f64> {
    let n = l.len();
    let mut r = Lcg(seed);
    let q = orthonormal_basis(Mat::from_fn(n, n, |_, _| r.next() - 0.5).as_ref());
    let b = Mat::from_fn(n, n, |i, j| (0..n).map(|k| q[(i, k)] * l[k] * q[(j, k)]).sum::<f64>());
    Mat::from_fn(n, n, |i, j| 0.5 * (b[(i, j)] + b[(j, i)]))
}

#[test]
fn block_lanczos_converges_on_a_tight_cluster() {
    // Ten eigenvalues within 1e-6 of each other, the kind of clustered top that made plain
    // subspace iteration stall on a real clip: block Lanczos (blocks of 20) resolves it.
    let n = 400;
    let mut l: Vec<f64> = (0..n).map(|i| 0.5 * (i as f64 / n as f64) - 0.2).collect();
    for (k, v) in l[..10].iter_mut().enumerate() {
        *v = 5.0 - 1e-7 * k as f64;
    }
    l[10] = 4.0;
    let b = with_spectrum(&l, 91);
    let (vals, vecs) = krylov_top(b.as_ref(), 10).unwrap();
    for (k, v) in vals.iter().enumerate() {
        assert!((v - l[k]).abs() < 1e-9 * 5.0, "{k}: {v} vs {}", l[k]);
    }
    assert!(worst_residual(b.as_ref(), &vals, &vecs) <= 1e-9);
    // Orthonormal vectors.
    for a in 0..10 {
        for c in 0..10 {
            let dot: f64 = (0..n).map(|i| vecs[(i, a)] * vecs[(i, c)]).sum();
            let want = if a == c { 1.0 } else { 0.0 };
            assert!((dot - want).abs() < 1e-10, "({a}, {c}): {dot}");
        }
    }
}

#[test]
fn block_lanczos_on_a_rank_two_matrix_and_past_the_whole_space() {
    // Rank 2: the Krylov space is invariant after one block; the eigenvalues past the second
    // are 0 and must come out as 0 with orthonormal vectors, not as noise.
    let n = 300;
    let mut l = vec![0.0; n];
    l[0] = 9.0;
    l[1] = 4.0;
    let b = with_spectrum(&l, 5);
    let (vals, vecs) = krylov_top(b.as_ref(), 10).unwrap();
    assert!((vals[0] - 9.0).abs() < 1e-10 && (vals[1] - 4.0).abs() < 1e-10, "{vals:?}");
    assert!(vals[2..].iter().all(|v| v.abs() < 1e-10), "{vals:?}");
    assert!(worst_residual(b.as_ref(), &vals, &vecs) <= 1e-9);
    // A matrix smaller than two blocks: the basis covers the whole space and is exact.
    let l: Vec<f64> = (0..25).map(|i| 25.0 - i as f64).collect();
    let b = with_spectrum(&l, 6);
    let (vals, _) = krylov_top(b.as_ref(), 10).unwrap();
    for (k, v) in vals.iter().enumerate() {
        assert!((v - l[k]).abs() < 1e-10, "{k}: {v}");
    }
}

#[test]
fn the_krylov_path_of_embed_is_deterministic_across_threads() {
    // Above the full-decomposition size, so embed takes block Lanczos. Arc lengths on a
    // circle with jittered angles: a non-Euclidean metric (B has a long spectrum of both
    // signs), cheap to build at this size.
    let n = FULL_DECOMPOSITION_MAX_NODES + 50;
    let mut r = Lcg(8);
    let angles: Vec<f64> =
        (0..n).map(|i| std::f64::consts::TAU * (i as f64 + 0.4 * r.next()) / n as f64).collect();
    let values = (0..n * n)
        .map(|e| {
            let d = (angles[e / n] - angles[e % n]).abs();
            3.0 * d.min(std::f64::consts::TAU - d)
        })
        .collect();
    let g = Geodesics { frames: (0..n).collect(), values, sources: None };
    let run = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| embed(&g, &MdsSettings::default()).unwrap())
    };
    let e1 = run(1);
    assert_eq!(e1, run(2));
    // And the same embedding as the full decomposition, to rounding.
    let b = double_centered(&g);
    let (full, _) = full_top(b.as_ref(), 10).unwrap();
    for (k, (a, f)) in e1.eigenvalues.iter().zip(&full).enumerate() {
        assert!((a - f).abs() <= 1e-9 * full[0], "{k}: {a} vs {f}");
    }
}

// ---------- f32 storage, implicit centring ----------

fn to_f32(g: &Geodesics) -> Vec<f32> {
    g.values.iter().map(|&v| v as f32).collect()
}

/// Compares the f32 route with the f64 route on the same geodesics: eigenvalues within
/// `COMPACT_TOLERANCE` of `l_1` (the bound a Ritz residual gives), R(1..10) within 1e-5, and
/// the first `dims` coordinates within `coord_tol` of the largest.
fn assert_compact_agrees(g: &Geodesics, dims: usize, coord_tol: f64) {
    let dense = embed(g, &fixed(dims)).unwrap();
    let compact = embed_f32(g.frames.clone(), to_f32(g), &fixed(dims)).unwrap();
    assert_eq!(compact.frames, dense.frames);
    assert_eq!(compact.dims, dims);
    let l1 = dense.eigenvalues[0];
    assert_eq!(compact.eigenvalues.len(), dense.eigenvalues.len());
    for (p, (a, b)) in compact.eigenvalues.iter().zip(&dense.eigenvalues).enumerate() {
        assert!((a - b).abs() <= 2.0 * COMPACT_TOLERANCE * l1, "l_{}: {a} vs {b}", p + 1);
    }
    for (d, (a, b)) in compact.residual_variance.iter().zip(&dense.residual_variance).enumerate() {
        assert!((a - b).abs() <= 1e-5, "R({}): {a} vs {b}", d + 1);
    }
    let scale = dense.coords.iter().fold(0.0f64, |m, c| m.max(c.abs()));
    for (i, (a, b)) in compact.coords.iter().zip(&dense.coords).enumerate() {
        assert!((a - b).abs() <= coord_tol * scale, "coordinate {i}: {a} vs {b}");
    }
}

/// Known answer: points in 3-D. B is the Gram matrix of the centred points, so its top
/// three eigenvalues are those of `Yc' Yc` and the rest are zero; R(3) is 0.
#[test]
fn f32_route_recovers_points_in_space() {
    let mut r = Lcg(77);
    let n = 300;
    let pts: Vec<Vec<f64>> =
        (0..n).map(|_| vec![4.0 * r.next(), 2.0 * r.next(), 0.5 * r.next()]).collect();
    let g = geodesics_from_points(&pts);
    let e = embed_f32(g.frames.clone(), to_f32(&g), &fixed(3)).unwrap();
    // Eigenvalues of the 3 x 3 scatter matrix of the centred points.
    let mean: Vec<f64> = (0..3).map(|d| pts.iter().map(|p| p[d]).sum::<f64>() / n as f64).collect();
    let scatter = Mat::from_fn(3, 3, |i, j| {
        pts.iter().map(|p| (p[i] - mean[i]) * (p[j] - mean[j])).sum::<f64>()
    });
    let (asc, _) = symmetric_eigen(scatter.as_ref()).unwrap();
    let l1 = asc[2];
    for p in 0..3 {
        let expect = asc[2 - p];
        assert!((e.eigenvalues[p] - expect).abs() <= 1e-5 * l1, "l_{}", p + 1);
    }
    for &l in &e.eigenvalues[3..] {
        assert!(l.abs() <= 1e-5 * l1, "a zero eigenvalue came out as {l}");
    }
    assert!(e.residual_variance[2] < 1e-9, "R(3) = {}", e.residual_variance[2]);
    assert!(distance_error(&e, &g) < 1e-4, "{}", distance_error(&e, &g));
}

#[test]
fn f32_route_agrees_with_the_f64_route_on_a_swiss_roll() {
    // 400 nodes: Lanczos on a graph whose B has large negative eigenvalues.
    assert_compact_agrees(&swiss_roll_geodesics(400, 8), 4, 1e-4);
}

#[path = "../../geodesic/benches/synthetic/mod.rs"]
mod synthetic;

/// The bench's mocap-shaped graph (a noisy closed curve, eigenvalues in near-equal pairs)
/// at 2500 nodes, where the f64 route also runs block Lanczos.
#[test]
fn f32_route_agrees_with_the_f64_route_on_a_curve_graph() {
    let graph = synthetic::bench_graph(2500);
    let values = synthetic::all_pairs(&graph);
    let g = Geodesics { frames: graph.frames.clone(), values, sources: None };
    assert_compact_agrees(&g, 4, 1e-3);
}

#[test]
fn f32_route_rejects_what_the_f64_route_rejects() {
    let g = geodesics_from_points(&line_points(5, 3));
    let bad = |edit: &dyn Fn(&mut Vec<f32>)| {
        let mut v = to_f32(&g);
        edit(&mut v);
        let w: Vec<f64> = v.iter().map(|&x| x as f64).collect();
        let dense = Geodesics { frames: g.frames.clone(), values: w, sources: None };
        let a = embed(&dense, &fixed(2)).unwrap_err().to_string();
        let b = embed_f32(g.frames.clone(), v, &fixed(2)).unwrap_err().to_string();
        assert_eq!(a, b);
        b
    };
    assert!(bad(&|v| v[7] = f32::NAN).contains("not a finite"));
    assert!(bad(&|v| v[6] = 1.0).contains("nonzero diagonal"));
    assert!(bad(&|v| v[3] += 1.0).contains("not symmetric"));
    assert!(bad(&|v| v.pop().map_or((), |_| ())).contains("values, expected"));
    let e = embed_f32(g.frames.clone(), to_f32(&g), &fixed(11)).unwrap_err();
    assert!(matches!(e, MdsError::DimsOutOfRange(11)), "{e}");
    let e = embed_f32(vec![0], vec![0.0], &MdsSettings::default()).unwrap();
    assert_eq!(
        e,
        embed(
            &Geodesics { frames: vec![0], values: vec![0.0], sources: None },
            &MdsSettings::default()
        )
        .unwrap()
    );
}

#[test]
fn f32_route_is_deterministic_across_threads() {
    let g = swiss_roll_geodesics(300, 8);
    let run = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| embed_f32(g.frames.clone(), to_f32(&g), &fixed(4)).unwrap())
    };
    assert_eq!(run(1), run(2));
}

/// The words of each error a user can meet (issue 13: every message read by a test).
#[test]
fn each_error_reads_as_it_should() {
    let msg = |g: &Geodesics, s: &MdsSettings| embed(g, s).unwrap_err().to_string();
    let small = geodesics_from_points(&[vec![0.0], vec![1.0], vec![3.0]]);
    assert_eq!(
        msg(&small, &fixed(4)),
        "cannot embed in 4 dimensions: the geodesic matrix has only 3 node(s)"
    );
    let lm = landmark_rows(&small, &[0, 2]);
    assert_eq!(msg(&lm, &fixed(3)), "cannot embed in 3 dimensions from only 2 landmark(s)");
    let empty = Geodesics { frames: vec![], values: vec![], sources: None };
    assert_eq!(msg(&empty, &MdsSettings::default()), "the geodesic matrix has no nodes");
    let mut short = small.clone();
    short.values.pop();
    assert_eq!(msg(&short, &fixed(1)), "the geodesic matrix has 8 values, expected 3 x 3");
    let mut nan = small.clone();
    nan.values[2] = f64::NAN;
    nan.values[6] = f64::NAN;
    assert_eq!(
        msg(&nan, &fixed(1)),
        "geodesic distance G[0][2] = NaN is not a finite non-negative number"
    );
    let mut diag = small.clone();
    diag.values[4] = 1.0;
    assert_eq!(msg(&diag, &fixed(1)), "the geodesic matrix has a nonzero diagonal: G[1][1] = 1");
    let mut asym = small.clone();
    asym.values[1] += 1.0;
    assert_eq!(
        msg(&asym, &fixed(1)),
        "the geodesic matrix is not symmetric: G[0][1] = 2 but G[1][0] = 1"
    );
    let mut huge = small;
    for v in &mut huge.values {
        *v *= 1e160;
    }
    let e = msg(&huge, &fixed(1));
    assert!(e.starts_with("geodesic distances up to 3e160 are too large for MDS, which squares and sums them over 3 nodes (the squares would overflow); the distances must stay below "), "{e}");
    assert!(e.ends_with(": scale the input distances down"), "{e}");
}
