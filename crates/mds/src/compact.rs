//! Classical MDS of all-pairs geodesics stored in `f32`, without a second `n x n` matrix
//! (`reseq run` on large graphs; the stage command's artifacts keep the `f64` route).
//!
//! The geodesics are squared in place, `S = G o G` (the only `n x n` buffer), and `B` is
//! never formed: with `r` the row means of `S` (= the column means, `S` being symmetric) and
//! `g` their mean, `B = -1/2 J S J = -1/2 (S - r 1' - 1 r' + g 1 1')`, so
//! `B X = -1/2 (S X - r (1'X) - 1 (r'X) + g 1 (1'X))`: one pass over `S` per product, the
//! rank-one corrections in `f64`. `S X` multiplies the `f32` storage by `X` rounded to `f32`
//! in `ROW_BLOCK x DEPTH` tiles (faer's `f32` GEMM) and adds the tiles' results in `f64`, so
//! rounding grows with `DEPTH`, not with `n`. Block Lanczos (the route of the `f64` stage)
//! then needs [`COMPACT_TOLERANCE`] instead of `1e-10`: the products are good to a few
//! `f32` roundings of `||S||`, and a residual below that is rounding, not convergence.
//!
//! The residual variance reads `G` back as `sqrt(S)`: for a binary floating-point `x`
//! (round to nearest, no overflow or underflow) `sqrt(x * x) == x` exactly, so these are
//! the stored geodesics, in one pass over the pairs.

use super::*;

/// Ritz pairs are accepted when `||B u - l u|| <= COMPACT_TOLERANCE * l_1` (the `f64` route
/// uses `1e-10`, which `f32` products cannot resolve). An eigenvalue is then within
/// `COMPACT_TOLERANCE * l_1` of one of `B`'s (the residual bounds the error of a Ritz value).
pub const COMPACT_TOLERANCE: f64 = 1e-6;

/// Rows of `S` per parallel task of `S X`: fixed, so the bits do not depend on the threads.
const ROW_BLOCK: usize = 256;
/// Columns of `S` per `f32` partial product, whose results are added in `f64`.
const DEPTH: usize = 512;

/// Classical MDS of the `n x n` all-pairs geodesics `values` (row major, `f32`, zero diagonal,
/// exactly symmetric), `frames` the node -> frame map. The result has the layout of
/// [`embed`]'s: eigenvalues and residual variances for `min(10, n)` dimensions. `values` is
/// consumed (it becomes the squared distances).
pub fn embed_f32(
    frames: Vec<usize>,
    mut values: Vec<f32>,
    s: &MdsSettings,
) -> Result<Embedding, MdsError> {
    let n = frames.len();
    check_dims(s, n)?;
    check_f32(&values, n)?;
    if n == 1 {
        return Ok(single_point(frames));
    }
    values.par_iter_mut().for_each(|v| *v *= *v);
    let row_means: Vec<f64> = values
        .par_chunks(n)
        .map(|row| row.iter().map(|&v| v as f64).sum::<f64>() / n as f64)
        .collect();
    let grand = row_means.iter().sum::<f64>() / n as f64;
    let squares = &values;
    let op = Operator {
        n,
        apply: Box::new(|x| centred_product(squares, &row_means, grand, x)),
        tolerance: COMPACT_TOLERANCE,
    };
    let m = MAX_DIMS.min(n);
    let (eigenvalues, mut vectors) = krylov_op(&op, m)?;
    fix_signs(&mut vectors);
    let all = coordinates(&eigenvalues, &vectors);
    let residual_variance = residual_variance_squares(&values, &all, m);
    finish(frames, s, all, m, eigenvalues, residual_variance)
}

/// The preconditions of [`embed_f32`] (those of the `f64` route): shape, finite non-negative
/// values, a zero diagonal, exact symmetry, and squares that fit in `f32` with room for the
/// sums of a product.
fn check_f32(values: &[f32], n: usize) -> Result<(), MdsError> {
    if values.len() != n.saturating_mul(n) {
        return Err(MdsError::Shape { found: values.len(), nodes: n });
    }
    // Rows in parallel; the first bad row (lowest index) is reported.
    let bad = values
        .par_chunks(n)
        .enumerate()
        .filter_map(|(a, row)| {
            if let Some(b) = row.iter().position(|v| !(v.is_finite() && *v >= 0.0)) {
                return Some((a, MdsError::BadValue { a, b, value: row[b] as f64 }));
            }
            (row[a] != 0.0).then(|| (a, MdsError::NonzeroDiagonal { a, value: row[a] as f64 }))
        })
        .min_by_key(|(a, _)| *a);
    if let Some((_, e)) = bad {
        return Err(e);
    }
    // Symmetry in tiles (read only, so tile rows in parallel); the first mismatch in tile
    // order is reported.
    const TILE: usize = 64;
    let mismatch = (0..n.div_ceil(TILE))
        .into_par_iter()
        .filter_map(|t| {
            let ta = t * TILE;
            for tb in (ta..n).step_by(TILE) {
                for a in ta..(ta + TILE).min(n) {
                    for b in tb.max(a + 1)..(tb + TILE).min(n) {
                        let (ab, ba) = (values[a * n + b], values[b * n + a]);
                        if ab != ba {
                            return Some((a, b, ab, ba));
                        }
                    }
                }
            }
            None
        })
        .min_by_key(|m| (m.0, m.1));
    if let Some((a, b, ab, ba)) = mismatch {
        return Err(MdsError::NotSymmetric { a, b, ab: ab as f64, ba: ba as f64 });
    }
    let max = values.par_iter().copied().reduce(|| 0.0f32, f32::max) as f64;
    let limit = (f32::MAX as f64 / (4.0 * n.max(DEPTH) as f64)).sqrt();
    if max >= limit {
        return Err(MdsError::TooLarge { max, nodes: n, limit });
    }
    Ok(())
}

/// `B X` from the squared distances `s` (`n x n`, `f32`), their row means and grand mean.
fn centred_product(s: &[f32], row_means: &[f64], grand: f64, x: MatRef<'_, f64>) -> Mat<f64> {
    let n = row_means.len();
    let p = x.ncols();
    let x32 = Mat::<f32>::from_fn(n, p, |i, j| x[(i, j)] as f32);
    // `S` is symmetric, so its row-major storage read as column major is `S` itself.
    let smat = MatRef::from_column_major_slice(s, n, n);
    let starts: Vec<usize> = (0..n).step_by(ROW_BLOCK).collect();
    let blocks: Vec<Mat<f64>> = starts
        .par_iter()
        .map(|&r0| {
            let rows = ROW_BLOCK.min(n - r0);
            let mut acc = Mat::<f64>::zeros(rows, p);
            let mut part = Mat::<f32>::zeros(rows, p);
            for k0 in (0..n).step_by(DEPTH) {
                let len = DEPTH.min(n - k0);
                matmul(
                    part.as_mut(),
                    Accum::Replace,
                    smat.submatrix(r0, k0, rows, len),
                    x32.as_ref().subrows(k0, len),
                    1.0f32,
                    Par::Seq,
                );
                for j in 0..p {
                    for i in 0..rows {
                        acc[(i, j)] += part[(i, j)] as f64;
                    }
                }
            }
            acc
        })
        .collect();
    // 1'X and r'X, in f64.
    let t: Vec<f64> = (0..p).map(|j| (0..n).map(|i| x[(i, j)]).sum()).collect();
    let u: Vec<f64> = (0..p).map(|j| (0..n).map(|i| row_means[i] * x[(i, j)]).sum()).collect();
    let mut w = Mat::<f64>::zeros(n, p);
    for (blk, &r0) in blocks.iter().zip(&starts) {
        for j in 0..p {
            for i in 0..blk.nrows() {
                let a = r0 + i;
                w[(a, j)] = -0.5 * (blk[(i, j)] - row_means[a] * t[j] - u[j] + grand * t[j]);
            }
        }
    }
    w
}

/// Pairs per lane group of the residual-variance pass: the inner loops run over this many
/// pairs at once with one accumulator each, so the compiler vectorises them.
const LANES: usize = 64;

/// `R(d)` for `d = 1..=m` as [`residual_variance`] defines it (all `n^2` entries, diagonal
/// included), from the squared distances `s`, in one pass over the pairs `a < b`.
///
/// One pass needs shifted sums: `sum (x - K)^2 - (sum (x - K))^2 / N` loses nothing to
/// cancellation when `K` is near the mean. `K` is the exact mean of `G` for the geodesics
/// and, for each `d`, the mean of the embedding distances over a fixed sample of 64 rows.
fn residual_variance_squares(s: &[f32], y: &[f64], m: usize) -> Vec<f64> {
    let n = y.len() / m;
    let count = (n * n) as f64;
    // Coordinates column major, so the pairs of a row are contiguous per dimension.
    let cols: Vec<Vec<f64>> = (0..m).map(|d| (0..n).map(|a| y[a * m + d]).collect()).collect();
    let dist = |a: usize, b: usize, d: usize| -> f64 {
        (0..=d).map(|e| (cols[e][a] - cols[e][b]).powi(2)).sum::<f64>().sqrt()
    };
    let kx = s.par_iter().map(|&v| v.sqrt() as f64).sum::<f64>() / count;
    let sample: Vec<usize> = (0..n).step_by(n.div_ceil(64)).collect();
    let ky: Vec<f64> = (0..m)
        .map(|d| {
            let total: f64 =
                sample.iter().map(|&a| (0..n).map(|b| dist(a, b, d)).sum::<f64>()).sum();
            total / (sample.len() * n) as f64
        })
        .collect();

    // Per row a: sums over b > a of (x, x^2, y_d, y_d^2, x y_d), all shifted.
    let width = 2 + 3 * m;
    let rows: Vec<Vec<f64>> = (0..n)
        .into_par_iter()
        .map(|a| {
            let mut acc = vec![0.0f64; width];
            let row = &s[a * n..(a + 1) * n];
            let mut b0 = a + 1;
            let mut sq = [0.0f64; LANES];
            let mut dx = [0.0f64; LANES];
            let mut lane = vec![[0.0f64; LANES]; width];
            while b0 < n {
                let len = LANES.min(n - b0);
                for t in 0..len {
                    dx[t] = (row[b0 + t].sqrt() as f64) - kx;
                    sq[t] = 0.0;
                }
                for t in 0..len {
                    lane[0][t] += dx[t];
                    lane[1][t] += dx[t] * dx[t];
                }
                for d in 0..m {
                    let (ya, col) = (cols[d][a], &cols[d][b0..b0 + len]);
                    let kd = ky[d];
                    let [ly, lyy, lxy] = [2 + 3 * d, 3 + 3 * d, 4 + 3 * d];
                    for t in 0..len {
                        let diff = ya - col[t];
                        sq[t] += diff * diff;
                        let dy = sq[t].sqrt() - kd;
                        lane[ly][t] += dy;
                        lane[lyy][t] += dy * dy;
                        lane[lxy][t] += dx[t] * dy;
                    }
                }
                b0 += len;
            }
            for (a, l) in acc.iter_mut().zip(&lane) {
                *a = l.iter().sum();
            }
            acc
        })
        .collect();
    // Off-diagonal pairs count twice; the n diagonal entries (x = y = 0) once each.
    let mut sums = vec![0.0f64; width];
    for r in &rows {
        for (s, v) in sums.iter_mut().zip(r) {
            *s += 2.0 * v;
        }
    }
    let nd = n as f64;
    sums[0] += nd * -kx;
    sums[1] += nd * kx * kx;
    for d in 0..m {
        sums[2 + 3 * d] += nd * -ky[d];
        sums[3 + 3 * d] += nd * ky[d] * ky[d];
        sums[4 + 3 * d] += nd * kx * ky[d];
    }
    let sxx = sums[1] - sums[0] * sums[0] / count;
    (0..m)
        .map(|d| {
            let (sy, syy, sxy) = (sums[2 + 3 * d], sums[3 + 3 * d], sums[4 + 3 * d]);
            let syy = syy - sy * sy / count;
            let sxy = sxy - sums[0] * sy / count;
            if sxx <= 0.0 {
                0.0
            } else if syy <= 0.0 {
                1.0
            } else {
                (1.0 - (sxy * sxy) / (sxx * syy)).clamp(0.0, 1.0)
            }
        })
        .collect()
}
