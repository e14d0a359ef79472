//! Classical MDS: top eigenpairs with fixed signs, residual variance and its elbow.
//!
//! METHOD section 6. From the geodesic matrix `G` the stage forms
//! `B = -1/2 J G2 J` (double centering of the squared distances), takes the top eigenpairs of
//! `B` (largest algebraic eigenvalues, not largest magnitude: an Isomap `B` has large negative
//! ones), fixes the eigenvector signs, and places frame `a` at `(u_1[a] sqrt(l_1), ...)`.
//! The residual variance `R(d)` for `d = 1..=min(10, n)` and its elbow choose the dimension
//! when the user asks for `auto`.
//!
//! Eigenpairs: up to [`FULL_DECOMPOSITION_MAX_NODES`] nodes a full dense decomposition is
//! used; above that, block Lanczos with explicit Rayleigh-Ritz (see [`krylov_top`]), then
//! block subspace iteration from its best vectors if the Krylov basis grows too large,
//! because a full decomposition is O(n^3) (about 170 s at n = 10000). Block Lanczos took 0.55 s
//! of CPU where subspace iteration took 2.0 s on a 3019-node library graph, and 30 s where it
//! took 119 s at 13471 nodes (bench/README.md).
//!
//! Determinism: every faer call runs with `Par::Seq`; the one large product `B X` is split
//! into fixed row blocks that rayon computes independently, and row sums of the residual
//! variance are combined in row order, so the bits do not depend on the thread count.

use faer::dyn_stack::{MemBuffer, MemStack};
use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
use faer::linalg::householder::{
    apply_block_householder_sequence_on_the_left_in_place_scratch,
    apply_block_householder_sequence_on_the_left_in_place_with_conj,
};
use faer::linalg::matmul::matmul;
use faer::linalg::qr::no_pivoting::factor::{
    qr_in_place, qr_in_place_scratch, recommended_block_size,
};
use faer::{Accum, Conj, Mat, MatRef, Par};
use rayon::prelude::*;
use reseq_artifacts::{ArtifactKind, Embedding, Geodesics, Header};
use std::fmt;

/// The largest dimension the stage embeds in, and the length of the residual-variance curve.
pub const MAX_DIMS: usize = 10;

/// Up to this many nodes the eigenpairs come from a full decomposition (about a second at
/// 2000 on two cores; it always converges, which subspace iteration on a real clip's
/// clustered spectrum did not: 16_15 at n = 467 stalled at a residual of 1e-8 l_1).
const FULL_DECOMPOSITION_MAX_NODES: usize = 2000;
/// Above the full-decomposition size, a subspace iteration that does not converge falls back
/// to the full decomposition up to this many nodes (seconds to a minute), and fails beyond.
const FALLBACK_MAX_NODES: usize = 6000;

/// Nodes placed per task by Landmark MDS (their coordinates stay in cache while every
/// landmark's row goes by).
const PLACEMENT_NODES: usize = 256;

/// An eigenvalue at or below this fraction of `l_1` counts as zero (METHOD section 6).
const ZERO_EIGENVALUE: f64 = 1e-9;

/// Extra block columns beyond the wanted pairs, for block Lanczos and subspace iteration
/// (they speed convergence: the subspace rate is `l_{p+1} / l_10` rather than `l_11 / l_10`).
const OVERSAMPLING: usize = 10;
/// Subspace iteration stops when every wanted Ritz pair has `||B u - l u|| <= TOL * l_1`.
const TOLERANCE: f64 = 1e-10;
const MAX_ITERATIONS: usize = 500;
/// Columns of `B` per parallel task in `B X`: fixed, so the result does not depend on threads.
const COLUMN_BLOCK: usize = 128;
/// Seed of the deterministic start block.
const SEED: u64 = 0x5eed_1505_a11e_d0c5;

/// How many dimensions to embed in.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dims {
    /// Exactly this many, from 1 to 10 (and at most the number of nodes).
    Fixed(usize),
    /// The elbow of the residual-variance curve.
    #[default]
    Auto,
}

/// `--dims` text that is neither `auto` nor a number from 1 to [`MAX_DIMS`].
#[derive(Debug, thiserror::Error)]
#[error("`{0}` is not `auto` or a number of dimensions from 1 to {MAX_DIMS}")]
pub struct ParseDimsError(String);

impl std::str::FromStr for Dims {
    type Err = ParseDimsError;
    fn from_str(text: &str) -> Result<Self, Self::Err> {
        match text {
            "auto" => Ok(Dims::Auto),
            n => match n.parse::<usize>() {
                Ok(d) if (1..=MAX_DIMS).contains(&d) => Ok(Dims::Fixed(d)),
                _ => Err(ParseDimsError(n.to_owned())),
            },
        }
    }
}

impl serde::Serialize for Dims {
    fn serialize<S: serde::Serializer>(&self, s: S) -> Result<S::Ok, S::Error> {
        s.collect_str(self)
    }
}

impl fmt::Display for Dims {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Dims::Fixed(d) => write!(f, "{d}"),
            Dims::Auto => f.write_str("auto"),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, serde::Serialize)]
pub struct MdsSettings {
    pub dims: Dims,
}

#[derive(Debug, thiserror::Error)]
pub enum MdsError {
    #[error("dims {0} is out of range: it must be from 1 to {MAX_DIMS}")]
    DimsOutOfRange(usize),
    #[error("cannot embed in {dims} dimensions: the geodesic matrix has only {nodes} node(s)")]
    TooFewNodes { dims: usize, nodes: usize },
    #[error("cannot embed in {dims} dimensions from only {landmarks} landmark(s)")]
    TooFewLandmarks { dims: usize, landmarks: usize },
    #[error("the geodesic matrix has no nodes")]
    Empty,
    #[error("the geodesic matrix has {found} values, expected {nodes} x {nodes}")]
    Shape { found: usize, nodes: usize },
    #[error("geodesic distance G[{a}][{b}] = {value} is not a finite non-negative number")]
    BadValue { a: usize, b: usize, value: f64 },
    #[error(
        "geodesic distances up to {max:e} are too large for MDS, which squares and sums them \
         over {nodes} nodes (the squares would overflow); the distances must stay below \
         {limit:e}: scale the input distances down"
    )]
    TooLarge { max: f64, nodes: usize, limit: f64 },
    #[error("the geodesic matrix has a nonzero diagonal: G[{a}][{a}] = {value}")]
    NonzeroDiagonal { a: usize, value: f64 },
    #[error("the geodesic matrix is not symmetric: G[{a}][{b}] = {ab} but G[{b}][{a}] = {ba}")]
    NotSymmetric { a: usize, b: usize, ab: f64, ba: f64 },
    #[error("the eigendecomposition of the {n} x {n} MDS matrix failed: {message}")]
    Eigen { n: usize, message: String },
    #[error(
        "subspace iteration on the {n} x {n} MDS matrix did not converge in {iterations} \
         iterations: the worst residual of the top {pairs} eigenpairs is {residual:.3e} x l_1, \
         the tolerance is {tolerance:.0e} x l_1"
    )]
    NotConverged { n: usize, pairs: usize, iterations: usize, residual: f64, tolerance: f64 },
}

/// The artifact header for an embedding made with `settings`.
pub fn header(settings: &MdsSettings) -> Header {
    Header::new(ArtifactKind::Embedding, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .setting("dims", settings.dims)
}

/// Classical MDS of the geodesic matrix (METHOD section 6).
///
/// The embedding has the chosen number of dimensions (fixed, or the elbow for `auto`); the
/// eigenvalues and the residual-variance curve always cover `min(10, n)` dimensions.
pub fn embed(g: &Geodesics, s: &MdsSettings) -> Result<Embedding, MdsError> {
    let n = g.nodes();
    check_dims(s, n)?;
    if let Some(sources) = &g.sources {
        return landmark_embed(g, sources, s);
    }
    check_geodesics(g)?;
    if n == 1 {
        return Ok(single_point(g.frames.clone()));
    }

    let m = MAX_DIMS.min(n);
    let (eigenvalues, mut vectors) = {
        let b = double_centered(g);
        if n <= FULL_DECOMPOSITION_MAX_NODES {
            full_top(b.as_ref(), m)?
        } else {
            match krylov_top(b.as_ref(), m) {
                Err(MdsError::NotConverged { .. }) if n <= FALLBACK_MAX_NODES => {
                    full_top(b.as_ref(), m)?
                }
                other => other?,
            }
        }
        // `b` (n x n) is dropped here, before the residual variance needs memory of its own.
    };
    fix_signs(&mut vectors);
    let all = coordinates(&eigenvalues, &vectors);
    let residual_variance = residual_variance(g, &all, m);
    finish(g.frames.clone(), s, all, m, eigenvalues, residual_variance)
}

/// The dimension setting against the node count (landmark counts are checked later).
fn check_dims(s: &MdsSettings, n: usize) -> Result<(), MdsError> {
    if let Dims::Fixed(d) = s.dims {
        if !(1..=MAX_DIMS).contains(&d) {
            return Err(MdsError::DimsOutOfRange(d));
        }
    }
    if n == 0 {
        return Err(MdsError::Empty);
    }
    if let Dims::Fixed(d) = s.dims {
        if d > n {
            return Err(MdsError::TooFewNodes { dims: d, nodes: n });
        }
    }
    Ok(())
}

/// One point: it sits at the origin; B = [0], so its one eigenvalue is 0, and G has no
/// variance, so R(1) = 0 by the rule in `residual_variance`.
fn single_point(frames: Vec<usize>) -> Embedding {
    Embedding {
        frames,
        dims: 1,
        coords: vec![0.0],
        eigenvalues: vec![0.0],
        residual_variance: vec![0.0],
        elbow: 1,
    }
}

/// All `m` coordinates `u_p[a] sqrt(l_p)`, row major (the residual variance needs every d);
/// an eigenvalue that counts as zero gives a zero coordinate.
fn coordinates(eigenvalues: &[f64], vectors: &Mat<f64>) -> Vec<f64> {
    let m = eigenvalues.len();
    let l1 = eigenvalues[0];
    let scales: Vec<f64> = eigenvalues
        .iter()
        .map(|&l| if l > 0.0 && l > ZERO_EIGENVALUE * l1 { l.sqrt() } else { 0.0 })
        .collect();
    let mut all = vec![0.0; vectors.nrows() * m];
    for (a, row) in all.chunks_exact_mut(m).enumerate() {
        for (p, y) in row.iter_mut().enumerate() {
            *y = vectors[(a, p)] * scales[p];
        }
    }
    all
}

/// The embedding in the chosen number of dimensions (fixed, or the elbow).
fn finish(
    frames: Vec<usize>,
    s: &MdsSettings,
    all: Vec<f64>,
    m: usize,
    eigenvalues: Vec<f64>,
    residual_variance: Vec<f64>,
) -> Result<Embedding, MdsError> {
    let elbow = elbow(&residual_variance);
    let dims = match s.dims {
        Dims::Fixed(d) => d,
        Dims::Auto => elbow,
    };
    let coords = all.chunks_exact(m).flat_map(|row| row[..dims].iter().copied()).collect();
    Ok(Embedding { frames, dims, coords, eigenvalues, residual_variance, elbow })
}

/// Landmark MDS (de Silva & Tenenbaum; METHOD section 6) from the `L x n` landmark rows.
///
/// `Delta` (L x L) holds the squared geodesics among the landmarks, `B_L = -1/2 J Delta J`
/// and `(l_p, v_p)` its top eigenpairs (a full decomposition: `L` is small). Each node `a`,
/// with squared distances `delta_a` to the landmarks, goes to
/// `y_a[p] = -1/2 v_p' (delta_a - mu) / sqrt(l_p)`, `mu` the column means of `Delta`; a
/// landmark lands exactly where classical MDS of the landmarks puts it. Signs are fixed on
/// the coordinates of all nodes (largest-magnitude entry positive, ties the lowest node), so
/// with `L = n` the result is classical MDS. The eigenvalues reported are those of `B_L`, and
/// the residual variance is computed on the landmark block (the only geodesics there are):
/// the `L x L` geodesics against the embedding distances among the landmarks.
fn landmark_embed(
    g: &Geodesics,
    sources: &[usize],
    s: &MdsSettings,
) -> Result<Embedding, MdsError> {
    let n = g.nodes();
    let l = sources.len();
    if let Dims::Fixed(d) = s.dims {
        if d > l {
            return Err(MdsError::TooFewLandmarks { dims: d, landmarks: l });
        }
    }
    let block = check_landmarks(g, sources)?;
    let m = MAX_DIMS.min(l);
    let (eigenvalues, vectors) = if l == 1 {
        (vec![0.0], Mat::<f64>::zeros(1, 1))
    } else {
        let b = double_centered(&block);
        full_top(b.as_ref(), m)?
    };
    let l1 = eigenvalues[0];
    // Rows of L#: v_p / sqrt(l_p), zero for an eigenvalue that counts as zero.
    let inv: Vec<f64> = eigenvalues
        .iter()
        .map(|&e| if e > 0.0 && e > ZERO_EIGENVALUE * l1 { 1.0 / e.sqrt() } else { 0.0 })
        .collect();
    let mu: Vec<f64> = (0..l)
        .map(|i| block.values[i * l..(i + 1) * l].iter().map(|v| v * v).sum::<f64>() / l as f64)
        .collect();
    // y_a[p]: the sum over landmarks i, in order, of v_p[i] (delta_a[i] - mu_i), for a block
    // of nodes at a time, landmark by landmark (so each landmark's row is read along, not
    // down its columns; every sum still adds its terms in the order of i).
    let mut all = vec![0.0; n * m];
    let v: Vec<f64> =
        (0..l).flat_map(|i| (0..m).map(move |p| (i, p))).map(|ip| vectors[ip]).collect();
    all.par_chunks_mut(m * PLACEMENT_NODES).enumerate().for_each(|(block, y)| {
        let first = block * PLACEMENT_NODES;
        for i in 0..l {
            let row = &g.values[i * n + first..i * n + first + y.len() / m];
            let vi = &v[i * m..(i + 1) * m];
            for (&d, ya) in row.iter().zip(y.chunks_exact_mut(m)) {
                let centred = d * d - mu[i];
                for (yp, &vp) in ya.iter_mut().zip(vi) {
                    *yp += vp * centred;
                }
            }
        }
        for ya in y.chunks_exact_mut(m) {
            for (yp, &ip) in ya.iter_mut().zip(&inv) {
                *yp = -0.5 * *yp * ip;
            }
        }
    });
    // Sign convention on all nodes' coordinates.
    for p in 0..m {
        let mut best = 0;
        for a in 1..n {
            if all[a * m + p].abs() > all[best * m + p].abs() {
                best = a;
            }
        }
        if all[best * m + p] < 0.0 {
            for a in 0..n {
                all[a * m + p] = -all[a * m + p];
            }
        }
    }
    let landmark_coords: Vec<f64> =
        sources.iter().flat_map(|&a| all[a * m..(a + 1) * m].iter().copied()).collect();
    let residual_variance = residual_variance(&block, &landmark_coords, m);
    let elbow = elbow(&residual_variance);
    let dims = match s.dims {
        Dims::Fixed(d) => d,
        Dims::Auto => elbow,
    };
    let coords = all.chunks_exact(m).flat_map(|row| row[..dims].iter().copied()).collect();
    Ok(Embedding { frames: g.frames.clone(), dims, coords, eigenvalues, residual_variance, elbow })
}

/// Landmark rows' preconditions: shape, finite non-negative values, each landmark at
/// distance 0 of itself; returns the `L x L` landmark block (checked like a full matrix:
/// zero diagonal, exact symmetry, no overflow).
fn check_landmarks(g: &Geodesics, sources: &[usize]) -> Result<Geodesics, MdsError> {
    let n = g.nodes();
    let l = sources.len();
    if g.values.len() != l.saturating_mul(n) {
        return Err(MdsError::Shape { found: g.values.len(), nodes: n });
    }
    // Per landmark row in parallel: whether every entry is finite and non-negative, and the
    // largest; the first bad entry in row-major order is then the one a scan finds.
    let good = |v: &f64| (0.0..f64::INFINITY).contains(v);
    let rows: Vec<(bool, f64)> = g
        .values
        .par_chunks(n.max(1))
        .map(|row| (row.iter().all(good), row.iter().copied().fold(0.0f64, f64::max)))
        .collect();
    if let Some(i) = rows.iter().position(|&(ok, _)| !ok) {
        let row = &g.values[i * n..(i + 1) * n];
        if let Some((b, &value)) = row.iter().enumerate().find(|(_, v)| !good(v)) {
            return Err(MdsError::BadValue { a: i, b, value });
        }
    }
    if let Some(&a) = sources.iter().find(|&&a| a >= n) {
        return Err(MdsError::Shape { found: a, nodes: n });
    }
    let mut values = Vec::with_capacity(l * l);
    for i in 0..l {
        values.extend(sources.iter().map(|&b| g.values[i * n + b]));
    }
    let block = Geodesics { frames: sources.to_vec(), values, sources: None };
    check_geodesics(&block)?;
    // Every node's squared distances enter the placement too: bound them like the block.
    // The largest entry (finite and non-negative by now: any order gives it).
    let max = rows.iter().map(|r| r.1).fold(0.0f64, f64::max);
    let limit = (f64::MAX / (4.0 * n.max(l) as f64)).sqrt();
    if max >= limit {
        return Err(MdsError::TooLarge { max, nodes: n, limit });
    }
    Ok(block)
}

/// The preconditions B relies on: the shape, finite non-negative values, a zero diagonal and
/// exact symmetry (the geodesic stage makes `G` exactly symmetric; B's formula assumes it).
fn check_geodesics(g: &Geodesics) -> Result<(), MdsError> {
    let n = g.nodes();
    if g.values.len() != n.saturating_mul(n) {
        return Err(MdsError::Shape { found: g.values.len(), nodes: n });
    }
    let mut max = 0.0f64;
    for a in 0..n {
        let row = &g.values[a * n..(a + 1) * n];
        for (b, &v) in row.iter().enumerate() {
            if !(v.is_finite() && v >= 0.0) {
                return Err(MdsError::BadValue { a, b, value: v });
            }
            max = max.max(v);
        }
        if row[a] != 0.0 {
            return Err(MdsError::NonzeroDiagonal { a, value: row[a] });
        }
    }
    // Symmetry in square tiles, so the transposed entries are read from cache; the first
    // mismatch in tile order is reported (a fixed order, so the message is deterministic).
    const TILE: usize = 64;
    for ta in (0..n).step_by(TILE) {
        for tb in (ta..n).step_by(TILE) {
            for a in ta..(ta + TILE).min(n) {
                for b in tb.max(a + 1)..(tb + TILE).min(n) {
                    let (ab, ba) = (g.values[a * n + b], g.values[b * n + a]);
                    if ab != ba {
                        return Err(MdsError::NotSymmetric { a, b, ab, ba });
                    }
                }
            }
        }
    }
    // B sums n squares per row (and its eigenvalues reach n max^2): finite values whose
    // squares overflow gave an infinite B, and the eigensolver then failed with a bare
    // "NoConvergence" that did not say why. A factor 4 leaves room for the sums in B.
    let limit = (f64::MAX / (4.0 * n as f64)).sqrt();
    if max >= limit {
        return Err(MdsError::TooLarge { max, nodes: n, limit });
    }
    Ok(())
}

/// `B = -1/2 J G2 J`, written straight into one n x n buffer:
/// `B_ij = -1/2 (G_ij^2 - r_i - r_j + g)` with `r` the row means of `G2` (equal to the column
/// means, `G` being symmetric) and `g` their mean. The sum `r_i + r_j` is formed before it is
/// subtracted so that `B_ij` and `B_ji` are the same bits.
fn double_centered(g: &Geodesics) -> Mat<f64> {
    let n = g.nodes();
    let row_means: Vec<f64> = (0..n)
        .into_par_iter()
        .map(|a| g.values[a * n..(a + 1) * n].iter().map(|v| v * v).sum::<f64>() / n as f64)
        .collect();
    let grand = row_means.iter().sum::<f64>() / n as f64;
    Mat::from_fn(n, n, |i, j| {
        let v = g.values[i * n + j];
        -0.5 * ((v * v + grand) - (row_means[i] + row_means[j]))
    })
}

/// The top `m` eigenpairs of the symmetric `b` (largest algebraic first) from a full
/// decomposition; the vectors are the columns of the n x m result.
fn full_top(b: MatRef<'_, f64>, m: usize) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    let n = b.nrows();
    let (values, vectors) = symmetric_eigen(b)?;
    // faer sorts eigenvalues in nondecreasing order.
    let top: Vec<usize> = (0..m.min(n)).map(|k| n - 1 - k).collect();
    let vals = top.iter().map(|&k| values[k]).collect();
    let vecs = Mat::from_fn(n, top.len(), |i, p| vectors[(i, top[p])]);
    Ok((vals, vecs))
}

/// Full eigendecomposition (ascending), sequential so that it is bit-reproducible.
fn symmetric_eigen(a: MatRef<'_, f64>) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    let n = a.nrows();
    let par = Par::Seq;
    let mut s = faer::diag::Diag::<f64>::zeros(n);
    let mut u = Mat::<f64>::zeros(n, n);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        n,
        ComputeEigenvectors::Yes,
        par,
        Default::default(),
    ));
    self_adjoint_evd(
        a,
        s.as_mut(),
        Some(u.as_mut()),
        par,
        MemStack::new(&mut mem),
        Default::default(),
    )
    .map_err(|e| MdsError::Eigen { n, message: format!("{e:?}") })?;
    let values: Vec<f64> = s.column_vector().iter().copied().collect();
    if values.iter().any(|v| !v.is_finite()) {
        return Err(MdsError::Eigen { n, message: "non-finite eigenvalue".into() });
    }
    Ok((values, u))
}

/// An upper bound of the bytes the mds stage allocates for `n` nodes (`landmarks`: the rows
/// of a landmark Geodesics artifact) on `threads` worker threads, the loaded geodesics
/// included: the matrix and `B`; for a full decomposition (n <= 2000) the eigenvectors and
/// faer's scratch, above that the Krylov basis, its products and the projected problem;
/// the coordinates; and the matrix products' scratch on every thread. The CLI checks it
/// against `--max-memory` before the stage starts.
pub fn peak_bytes(n: usize, landmarks: Option<usize>, threads: usize) -> u128 {
    use reseq_artifacts::memory::{gemm_scratch_bytes, matrix_bytes};
    let threads = threads.max(1) as u128;
    let evd = |m: usize| {
        let scratch = self_adjoint_evd_scratch::<f64>(
            m,
            ComputeEigenvectors::Yes,
            Par::Seq,
            Default::default(),
        );
        3 * matrix_bytes(m, m) + scratch.size_bytes() as u128 + gemm_scratch_bytes(m, m, m)
    };
    let coords = 2 * matrix_bytes(n, MAX_DIMS);
    match landmarks {
        Some(l) => {
            let l = l.min(n);
            matrix_bytes(l, n) + evd(l) + coords + threads * gemm_scratch_bytes(l, l, l)
        }
        None if n <= FULL_DECOMPOSITION_MAX_NODES => {
            2 * matrix_bytes(n, n) + evd(n) + coords + threads * gemm_scratch_bytes(n, n, n)
        }
        None => {
            let cols = KRYLOV_MAX_COLUMNS.min(n);
            2 * matrix_bytes(n, n)
                + 3 * matrix_bytes(n, cols)
                + evd(cols)
                + coords
                + threads * gemm_scratch_bytes(n, cols, n)
        }
    }
}

/// Largest Krylov basis block Lanczos builds (columns) before it hands its best vectors to
/// subspace iteration.
const KRYLOV_MAX_COLUMNS: usize = 1200;

/// The top `m` eigenpairs of the symmetric `b` by block Lanczos: a Krylov basis
/// `[X, B X, B^2 X, ...]` grown one block of `p = m + 10` columns at a time, each new block
/// orthogonalised against the whole basis (twice, classical Gram-Schmidt, then a Householder
/// QR), with an explicit Rayleigh-Ritz on `Q' B Q` after every block. `B Q` is kept, so each
/// Ritz pair's residual `||B u - l u||` is computed, not estimated; the test is the one of
/// [`subspace_top`] (`<= 1e-10 l_1` for the `m` wanted pairs).
///
/// Why: subspace iteration multiplies by all of `B` (memory-bound) once per iteration and
/// its rate is `l_{p+1} / l_m`; a Krylov space of the same number of products converges
/// with Chebyshev-like polynomials instead of powers, and a clustered spectrum, where
/// subspace iteration stalled, is what block Lanczos handles. It finds the largest
/// algebraic eigenvalues directly (no shift is needed past large negative ones). If the
/// basis reaches [`KRYLOV_MAX_COLUMNS`] unconverged, subspace iteration continues from its
/// best vectors.
fn krylov_top(b: MatRef<'_, f64>, m: usize) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    krylov_op(&Operator::dense(b), m)
}

/// A symmetric `n x n` operator given by its products `X -> B X`, and the residual tolerance
/// (relative to `l_1`) its products are accurate enough to reach.
/// `X -> B X`.
type Product<'a> = Box<dyn Fn(MatRef<'_, f64>) -> Mat<f64> + Sync + 'a>;

struct Operator<'a> {
    n: usize,
    apply: Product<'a>,
    tolerance: f64,
    /// Block columns beyond the wanted pairs ([`OVERSAMPLING`] for a dense `B`).
    oversampling: usize,
}

impl<'a> Operator<'a> {
    /// A dense `B` held in memory, to [`TOLERANCE`].
    fn dense(b: MatRef<'a, f64>) -> Operator<'a> {
        Operator {
            n: b.nrows(),
            apply: Box::new(move |x| mul_symmetric(b, x)),
            tolerance: TOLERANCE,
            oversampling: OVERSAMPLING,
        }
    }
}

/// [`krylov_top`] on any operator.
fn krylov_op(op: &Operator<'_>, m: usize) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    let n = op.n;
    let m = m.min(n);
    let p = (m + op.oversampling).min(n);
    let max_cols = KRYLOV_MAX_COLUMNS.min(n);
    let mut basis: Vec<Mat<f64>> = Vec::new();
    let mut products: Vec<Mat<f64>> = Vec::new();
    // H = Q' B Q, grown by blocks (cols x cols, column major).
    let mut h = Mat::<f64>::zeros(0, 0);
    let mut next = start_block(n, p);
    let mut best: Option<(Vec<f64>, Mat<f64>)> = None;
    loop {
        let cols: usize = basis.iter().map(|q| q.ncols()).sum();
        let width = p.min(max_cols - cols);
        if width == 0 {
            break;
        }
        let mut block = next.subcols(0, width).to_owned();
        for _ in 0..2 {
            for q in &basis {
                let mut c = Mat::<f64>::zeros(q.ncols(), width);
                matmul(c.as_mut(), Accum::Replace, q.transpose(), block.as_ref(), 1.0, Par::Seq);
                matmul(block.as_mut(), Accum::Add, q.as_ref(), c.as_ref(), -1.0, Par::Seq);
            }
            block = orthonormal_basis(block.as_ref());
        }
        let w = (op.apply)(block.as_ref());
        // The new column block of H (and, by symmetry, its row block).
        let new_cols = cols + width;
        let mut grown = Mat::<f64>::zeros(new_cols, new_cols);
        grown.as_mut().submatrix_mut(0, 0, cols, cols).copy_from(h.as_ref());
        let mut at = 0;
        for q in basis.iter().chain(std::iter::once(&block)) {
            let mut c = Mat::<f64>::zeros(q.ncols(), width);
            matmul(c.as_mut(), Accum::Replace, q.transpose(), w.as_ref(), 1.0, Par::Seq);
            for i in 0..q.ncols() {
                for j in 0..width {
                    grown[(at + i, cols + j)] = c[(i, j)];
                    grown[(cols + j, at + i)] = c[(i, j)];
                }
            }
            at += q.ncols();
        }
        // The diagonal block is symmetric up to rounding: make both triangles agree.
        for i in 0..width {
            for j in 0..i {
                let v = 0.5 * (grown[(cols + i, cols + j)] + grown[(cols + j, cols + i)]);
                grown[(cols + i, cols + j)] = v;
                grown[(cols + j, cols + i)] = v;
            }
        }
        h = grown;
        basis.push(block);
        products.push(w);

        // Rayleigh-Ritz: the top m Ritz pairs and their explicit residuals.
        let (asc, v_asc) = symmetric_eigen(h.as_ref())?;
        let keep = p.min(new_cols);
        let theta: Vec<f64> = asc.iter().rev().take(keep).copied().collect();
        let y = Mat::from_fn(new_cols, keep, |i, k| v_asc[(i, new_cols - 1 - k)]);
        let mut u = Mat::<f64>::zeros(n, keep);
        let mut bu = Mat::<f64>::zeros(n, keep);
        let mut at = 0;
        for (q, w) in basis.iter().zip(&products) {
            let c = q.ncols();
            let yq = y.as_ref().subrows(at, c);
            matmul(u.as_mut(), Accum::Add, q.as_ref(), yq, 1.0, Par::Seq);
            matmul(bu.as_mut(), Accum::Add, w.as_ref(), yq, 1.0, Par::Seq);
            at += c;
        }
        let scale = if theta[0] > 0.0 {
            theta[0]
        } else {
            theta.iter().map(|t| t.abs()).fold(0.0, f64::max)
        };
        let wanted = m.min(keep);
        let worst = (0..wanted)
            .map(|k| {
                let r2: f64 = (0..n).map(|i| (bu[(i, k)] - theta[k] * u[(i, k)]).powi(2)).sum();
                r2.sqrt()
            })
            .fold(0.0, f64::max);
        // A basis of all n columns is exact: its Ritz pairs are the eigenpairs.
        if wanted == m && (worst <= op.tolerance * scale || new_cols == n) {
            let vecs = Mat::from_fn(n, m, |i, k| u[(i, k)]);
            return Ok((theta[..m].to_vec(), vecs));
        }
        best = Some((theta, u));
        // The next block: B times the newest block, orthogonalised at the top of the loop.
        next = products.last().map(|w| w.to_owned()).unwrap_or_else(|| start_block(n, p));
    }
    // Unconverged at the largest basis: subspace iteration from the best Ritz vectors.
    let start = best.map(|(_, u)| u);
    subspace_op(op, m, start)
}

/// The top `m` eigenpairs of the symmetric `b` by block subspace iteration.
///
/// Simultaneous iteration `X <- orth((B + s I) X)` with a Rayleigh-Ritz step on the small
/// `X' B X` every iteration; block size `p = min(n, m + 10)`, a fixed pseudo-random start.
/// Plain subspace iteration finds the eigenvalues of largest MAGNITUDE, and an Isomap `B`
/// has large negative ones, so the iteration runs on `B + s I`: `s` starts at 0 and is raised
/// to half the magnitude of the most negative Ritz value seen so far. Ritz values never lie
/// below the smallest eigenvalue, so `s <= |l_min| / 2`: enough to push every negative
/// eigenvalue that the block has found below the wanted positive ones in magnitude, and no
/// larger than needed (a shift as big as a norm bound would make the convergence ratio
/// `(l_{p+1} + s) / (l_m + s)` close to 1). A negative eigenvalue that dominates in magnitude
/// is exactly one that the block does find, so the shift adapts to the ones that matter.
///
/// Converged when every wanted Ritz pair has `||B u - l u|| <= 1e-10 l_1`; otherwise, after
/// 500 iterations, an error that reports the residual reached.
#[cfg(test)]
fn subspace_top(b: MatRef<'_, f64>, m: usize) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    subspace_op(&Operator::dense(b), m, None)
}

/// [`subspace_top`] on any operator, from the columns of `start` (the pseudo-random block when
/// `None` or when it is not `n x p`).
fn subspace_op(
    op: &Operator<'_>,
    m: usize,
    start: Option<Mat<f64>>,
) -> Result<(Vec<f64>, Mat<f64>), MdsError> {
    let n = op.n;
    let m = m.min(n);
    let p = (m + op.oversampling).min(n);
    let start = match start {
        Some(x) if x.nrows() == n && x.ncols() == p => x,
        _ => start_block(n, p),
    };
    let mut x = orthonormal_basis(start.as_ref());
    let mut shift = 0.0f64;
    let mut worst = f64::INFINITY;
    for _ in 0..MAX_ITERATIONS {
        let w = (op.apply)(x.as_ref()); // B X
        let mut h = Mat::<f64>::zeros(p, p);
        matmul(h.as_mut(), Accum::Replace, x.transpose(), w.as_ref(), 1.0, Par::Seq);
        // X' B X is symmetric up to rounding; the eigensolver reads one triangle, so make
        // both agree exactly.
        let h = Mat::from_fn(p, p, |i, j| 0.5 * (h[(i, j)] + h[(j, i)]));
        let (asc, v_asc) = symmetric_eigen(h.as_ref())?;
        // Ritz values largest first, with their vectors.
        let theta: Vec<f64> = asc.iter().rev().copied().collect();
        let v = Mat::from_fn(p, p, |i, k| v_asc[(i, p - 1 - k)]);
        let mut u = Mat::<f64>::zeros(n, p);
        matmul(u.as_mut(), Accum::Replace, x.as_ref(), v.as_ref(), 1.0, Par::Seq);
        let mut bu = Mat::<f64>::zeros(n, p);
        matmul(bu.as_mut(), Accum::Replace, w.as_ref(), v.as_ref(), 1.0, Par::Seq);

        let scale = if theta[0] > 0.0 {
            theta[0]
        } else {
            theta.iter().map(|t| t.abs()).fold(0.0, f64::max)
        };
        worst = (0..m)
            .map(|k| {
                let r2: f64 = (0..n).map(|i| (bu[(i, k)] - theta[k] * u[(i, k)]).powi(2)).sum();
                r2.sqrt()
            })
            .fold(0.0, f64::max);
        if worst <= op.tolerance * scale {
            let vecs = Mat::from_fn(n, m, |i, k| u[(i, k)]);
            return Ok((theta[..m].to_vec(), vecs));
        }
        if scale > 0.0 {
            worst /= scale;
        }
        if let Some(&lowest) = theta.last() {
            shift = shift.max(-lowest / 2.0);
        }
        // (B + s I) U spans the same space as (B + s I) X.
        let y = Mat::from_fn(n, p, |i, k| bu[(i, k)] + shift * u[(i, k)]);
        x = orthonormal_basis(y.as_ref());
    }
    Err(MdsError::NotConverged {
        n,
        pairs: m,
        iterations: MAX_ITERATIONS,
        residual: worst,
        tolerance: op.tolerance,
    })
}

/// `B X` for a symmetric `B`, in fixed blocks computed in parallel: block `r` of
/// `(B X)' = X' B` is `X'` times column block `r` of `B`, which is contiguous in faer's
/// column-major storage and read as it lies (multiplying by the transposed column block, a
/// row-major view, made faer repack all of `B` on every iteration: a third of the stage's
/// time at n = 3000).
fn mul_symmetric(b: MatRef<'_, f64>, x: MatRef<'_, f64>) -> Mat<f64> {
    let n = b.nrows();
    let p = x.ncols();
    let xt = x.transpose().to_owned();
    let starts: Vec<usize> = (0..n).step_by(COLUMN_BLOCK).collect();
    let blocks: Vec<Mat<f64>> = starts
        .par_iter()
        .map(|&c0| {
            let len = COLUMN_BLOCK.min(n - c0);
            let mut out = Mat::<f64>::zeros(p, len);
            matmul(out.as_mut(), Accum::Replace, xt.as_ref(), b.subcols(c0, len), 1.0, Par::Seq);
            out
        })
        .collect();
    let mut w = Mat::<f64>::zeros(n, p);
    for (blk, &c0) in blocks.iter().zip(&starts) {
        w.as_mut().submatrix_mut(c0, 0, blk.ncols(), p).copy_from(blk.transpose());
    }
    w
}

/// An orthonormal basis of the columns of `y` (the thin Q of its Householder QR). Householder
/// QR stays orthonormal when `y` is rank deficient (a low-rank `B` and no shift).
fn orthonormal_basis(y: MatRef<'_, f64>) -> Mat<f64> {
    let (rows, cols) = y.shape();
    let par = Par::Seq;
    let mut qr = y.to_owned();
    let block = recommended_block_size::<f64>(rows, cols);
    let mut coeff = Mat::<f64>::zeros(block, cols);
    let mut mem =
        MemBuffer::new(qr_in_place_scratch::<f64>(rows, cols, block, par, Default::default()));
    qr_in_place(qr.as_mut(), coeff.as_mut(), par, MemStack::new(&mut mem), Default::default());
    // The Householder vectors: unit lower trapezoid of the factored matrix.
    for j in 0..cols {
        for i in 0..j.min(rows) {
            qr[(i, j)] = 0.0;
        }
        if j < rows {
            qr[(j, j)] = 1.0;
        }
    }
    let mut q = Mat::<f64>::identity(rows, cols);
    let mut mem = MemBuffer::new(apply_block_householder_sequence_on_the_left_in_place_scratch::<
        f64,
    >(rows, block, cols));
    apply_block_householder_sequence_on_the_left_in_place_with_conj(
        qr.as_ref(),
        coeff.as_ref(),
        Conj::No,
        q.as_mut(),
        par,
        MemStack::new(&mut mem),
    );
    q
}

/// A fixed pseudo-random n x p block, entries uniform in [-1, 1), from splitmix64.
fn start_block(n: usize, p: usize) -> Mat<f64> {
    let mut state = SEED;
    let mut values = Vec::with_capacity(n * p);
    for _ in 0..n * p {
        state = state.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = state;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        values.push((z >> 11) as f64 * (1.0 / (1u64 << 53) as f64) * 2.0 - 1.0);
    }
    // Column by column, so the values do not depend on how from_fn walks the matrix.
    Mat::from_fn(n, p, |i, j| values[j * n + i])
}

/// Each column's largest-magnitude entry becomes positive (ties: the lowest index).
fn fix_signs(v: &mut Mat<f64>) {
    for j in 0..v.ncols() {
        let mut best = 0;
        for i in 1..v.nrows() {
            if v[(i, j)].abs() > v[(best, j)].abs() {
                best = i;
            }
        }
        if v.nrows() > 0 && v[(best, j)] < 0.0 {
            for i in 0..v.nrows() {
                v[(i, j)] = -v[(i, j)];
            }
        }
    }
}

/// `R(d) = 1 - rho^2` for `d = 1..=m`, `rho` the Pearson correlation of all `n^2` entries of
/// `G` and of the d-dim embedding's distance matrix (diagonal included, as `Isomap.m`).
///
/// `y` holds all `m` coordinates of each node, row major. Two passes over the pairs `a <= b`
/// (an off-diagonal pair stands for two entries): the means, then the centred sums, which
/// avoids the cancellation of the one-pass formula when `rho` is close to 1. Rows run in
/// parallel; their partial sums are added in row order.
///
/// Conventions where `rho` is undefined: if `G` has no variance (all entries equal), `R = 0`
/// (nothing to explain); if `G` varies but the embedding's distances do not (all its
/// coordinates zero), `R = 1`. Rounding can push `rho^2` a hair past 1: `R` is clamped to
/// `[0, 1]`.
fn residual_variance(g: &Geodesics, y: &[f64], m: usize) -> Vec<f64> {
    let n = g.nodes();
    let count = (n * n) as f64;
    // Visits the pairs (a, b >= a) of row a with their weight and the distances for every d.
    let visit_row = |a: usize, f: &mut dyn FnMut(f64, f64, &[f64])| {
        let ya = &y[a * m..(a + 1) * m];
        let mut dist = [0.0f64; MAX_DIMS];
        for b in a..n {
            let yb = &y[b * m..(b + 1) * m];
            let mut s = 0.0;
            for d in 0..m {
                let diff = ya[d] - yb[d];
                s += diff * diff;
                dist[d] = s.sqrt();
            }
            let w = if a == b { 1.0 } else { 2.0 };
            f(w, g.values[a * n + b], &dist[..m]);
        }
    };

    // Pass 1: sums of x = G and of y_d.
    let rows: Vec<[f64; MAX_DIMS + 1]> = (0..n)
        .into_par_iter()
        .map(|a| {
            let mut acc = [0.0; MAX_DIMS + 1];
            visit_row(a, &mut |w, x, dist| {
                acc[0] += w * x;
                for (s, d) in acc[1..].iter_mut().zip(dist) {
                    *s += w * d;
                }
            });
            acc
        })
        .collect();
    let mut means = [0.0; MAX_DIMS + 1];
    for r in &rows {
        for (s, v) in means.iter_mut().zip(r) {
            *s += v;
        }
    }
    for s in &mut means {
        *s /= count;
    }

    // Pass 2: centred sums: sxx, then syy_d and sxy_d.
    let rows: Vec<[f64; 2 * MAX_DIMS + 1]> = (0..n)
        .into_par_iter()
        .map(|a| {
            let mut acc = [0.0; 2 * MAX_DIMS + 1];
            visit_row(a, &mut |w, x, dist| {
                let dx = x - means[0];
                acc[0] += w * dx * dx;
                for (d, &yd) in dist.iter().enumerate() {
                    let dy = yd - means[1 + d];
                    acc[1 + d] += w * dy * dy;
                    acc[1 + MAX_DIMS + d] += w * dx * dy;
                }
            });
            acc
        })
        .collect();
    let mut sums = [0.0; 2 * MAX_DIMS + 1];
    for r in &rows {
        for (s, v) in sums.iter_mut().zip(r) {
            *s += v;
        }
    }
    let sxx = sums[0];
    (0..m)
        .map(|d| {
            let (syy, sxy) = (sums[1 + d], sums[1 + MAX_DIMS + d]);
            if sxx <= 0.0 {
                0.0
            } else if syy <= 0.0 {
                1.0
            } else {
                let rho2 = (sxy * sxy) / (sxx * syy);
                (1.0 - rho2).clamp(0.0, 1.0)
            }
        })
        .collect()
}

/// The elbow of the residual-variance curve `r[d - 1] = R(d)`: the `d` farthest below the
/// straight line through the first and last points (ties: the smaller `d`); a flat curve
/// (`R(1) - R(last) < 1e-6`) gives 1.
///
/// The vertical distance is used: it is the perpendicular distance times a constant, so it
/// picks the same `d`. The line passes through both end points, whose distance is therefore
/// 0 by definition (not by rounding). Distances within 1e-12 of each other are ties
/// (R lies in [0, 1], so that is rounding of the line evaluation, not a real difference).
fn elbow(r: &[f64]) -> usize {
    let len = r.len();
    if len < 3 {
        return 1;
    }
    let (first, last) = (r[0], r[len - 1]);
    if first - last < 1e-6 {
        return 1;
    }
    let slope = (last - first) / (len - 1) as f64;
    let mut best = (1, 0.0);
    for (i, &v) in r.iter().enumerate().take(len - 1).skip(1) {
        let below = (first + slope * i as f64) - v;
        if below > best.1 + 1e-12 {
            best = (i + 1, below);
        }
    }
    best.0
}

mod compact;
pub use compact::{embed_f32, COMPACT_TOLERANCE};

#[cfg(test)]
mod tests;
