//! Classical MDS of all-pairs geodesics stored in `f32`, without a second `n x n` matrix
//! (`reseq run` on large graphs; the stage command's artifacts keep the `f64` route).
//!
//! `G` is the only `n x n` buffer and it is only read. `B` is never formed: with `S = G o G`
//! (squared in `f32`), `r` the row means of `S` (= the column means, `S` being symmetric)
//! and `g` their mean, `B = -1/2 J S J = -1/2 (S - r 1' - 1 r' + g 1 1')`, so
//! `B X = -1/2 (S X - r (1'X) - 1 (r'X) + g 1 (1'X))`: one pass over `G` per product, the
//! rank-one corrections in `f64`. `S X` squares `ROW_BLOCK x DEPTH` tiles of `G` into a
//! scratch tile (in cache; squaring `G` in place instead cost a read-write pass over the
//! whole matrix) and multiplies them by `X` rounded to `f32` (faer's `f32` GEMM), adding the
//! tiles' results in `f64`, so rounding grows with `DEPTH`, not with `n`. Block Lanczos (the
//! route of the `f64` stage) then needs [`COMPACT_TOLERANCE`] instead of `1e-10`: the
//! products are good to a few `f32` roundings of `||S||`, and a residual below that is
//! rounding, not convergence.
//!
//! One read pass ([`scan`]) checks the preconditions and takes the row sums of `G` and `S`;
//! the residual variance reads `G` itself, in one pass over the pairs.
//!
//! The element-wise kernels run inside [`simd`], so that the compiler vectorises them for
//! the widest instruction set the CPU has. The arithmetic is written out (fixed lanes,
//! fixed order, fused multiply-adds where they are written), so the vector width does not
//! change the bits of the checks and of the residual variance.

use super::*;
use faer::traits::pulp::Arch;
#[cfg(target_arch = "x86_64")]
use faer::traits::pulp::{cast, f64x4, x86::V3};

/// Ritz pairs are accepted when `||B u - l u|| <= COMPACT_TOLERANCE * l_1` (the `f64` route
/// uses `1e-10`, which `f32` products cannot resolve). An eigenvalue is then within
/// `COMPACT_TOLERANCE * l_1` of one of `B`'s (the residual bounds the error of a Ritz value).
pub const COMPACT_TOLERANCE: f64 = 1e-6;

/// Block columns beyond the wanted pairs for block Lanczos on this route. At 11,717 nodes
/// (a 17-clip library) blocks of 20, 30, 40 columns all converged after 4 products and 60
/// after 3; a product costs about a fixed pass over `G` plus 4% per column, so 20 is the
/// cheapest.
const COMPACT_OVERSAMPLING: usize = OVERSAMPLING;

/// Rows of `S` per parallel task of `S X`: fixed, so the bits do not depend on the threads.
/// A `ROW_BLOCK x DEPTH` tile is 256 KB, so faer's packed copy of it stays in L2 (tiles of
/// 256 rows took 10% longer per product; 64 rows, or a depth of 256, gained nothing more).
const ROW_BLOCK: usize = 128;
/// Columns of `S` per `f32` partial product, whose results are added in `f64`.
const DEPTH: usize = 512;
/// Rows per task of [`scan`], and the side of its symmetry tiles (the `f64` route's, so that
/// both report the same first mismatch).
const TILE: usize = 64;
/// Accumulators per row sum in [`scan`] (one sequential sum is bound by the add latency).
const SUM_LANES: usize = 16;

/// A kernel compiled for the best instruction set this CPU has: [`simd`] runs it through
/// faer's dispatch (AVX2 on most x86-64; the build's baseline is SSE2). Each kernel is a
/// struct rather than a closure because a closure's body is not inlined into the dispatched
/// function (so it stayed SSE2); `run` and what it calls are `#[inline(always)]`.
trait Kernel {
    type Output;
    fn run(self) -> Self::Output;
}

struct Dispatch<K>(K);

impl<K: Kernel> faer::traits::pulp::WithSimd for Dispatch<K> {
    type Output = K::Output;
    #[inline(always)]
    fn with_simd<S: faer::traits::pulp::Simd>(self, _: S) -> K::Output {
        self.0.run()
    }
}

fn simd<K: Kernel>(k: K) -> K::Output {
    Arch::new().dispatch(Dispatch(k))
}

/// Classical MDS of the `n x n` all-pairs geodesics `values` (row major, `f32`, zero diagonal,
/// exactly symmetric), `frames` the node -> frame map. The result has the layout of
/// [`embed`]'s: eigenvalues and residual variances for `min(10, n)` dimensions.
pub fn embed_f32(
    frames: Vec<usize>,
    values: Vec<f32>,
    s: &MdsSettings,
) -> Result<Embedding, MdsError> {
    let n = frames.len();
    check_dims(s, n)?;
    let sums = scan(&values, n)?;
    if n == 1 {
        return Ok(single_point(frames));
    }
    let row_means: Vec<f64> = sums.squares.iter().map(|v| v / n as f64).collect();
    let grand = row_means.iter().sum::<f64>() / n as f64;
    let mean = sums.values.iter().sum::<f64>() / (n as f64 * n as f64);
    let g = &values;
    let op = Operator {
        n,
        apply: Box::new(|x| centred_product(g, &row_means, grand, x)),
        tolerance: COMPACT_TOLERANCE,
        oversampling: COMPACT_OVERSAMPLING,
    };
    let m = MAX_DIMS.min(n);
    let (eigenvalues, mut vectors) = krylov_op(&op, m)?;
    fix_signs(&mut vectors);
    let all = coordinates(&eigenvalues, &vectors);
    let residual_variance = residual_variance_f32(&values, mean, &all, m);
    finish(frames, s, all, m, eigenvalues, residual_variance)
}

/// Row sums of `G` and of `S = G o G` (each square rounded to `f32`, as the products use it).
struct RowSums {
    values: Vec<f64>,
    squares: Vec<f64>,
}

/// What one task of [`scan`] found in its rows.
struct BlockScan {
    /// The first row (lowest index) with a bad value or a nonzero diagonal, and its error.
    value_error: Option<MdsError>,
    /// The first symmetry mismatch in tile order: `(a, b, G[a][b], G[b][a])`.
    mismatch: Option<(usize, usize, f32, f32)>,
    max: f32,
    sums: Vec<f64>,
    squares: Vec<f64>,
}

/// The preconditions of [`embed_f32`] (those of the `f64` route, reported in its order):
/// shape, finite non-negative values, a zero diagonal, exact symmetry, and squares that fit
/// in `f32` with room for the sums of a product; and the row sums, from the same single pass.
///
/// Tasks take `TILE` rows each and walk them tile by tile: every tile adds to its rows'
/// sums (lane `t` of a row takes the columns `b = t mod SUM_LANES`, in increasing `b`: the
/// bits do not depend on the walk), and a tile on or right of the diagonal is compared with
/// its transpose, which is read from the rows below (read only, so tasks can share them).
fn scan(values: &[f32], n: usize) -> Result<RowSums, MdsError> {
    if values.len() != n.saturating_mul(n) {
        return Err(MdsError::Shape { found: values.len(), nodes: n });
    }
    let blocks: Vec<BlockScan> =
        (0..n.div_ceil(TILE)).into_par_iter().map(|t| simd(ScanBlock { values, n, t })).collect();
    let mut sums = RowSums { values: Vec::with_capacity(n), squares: Vec::with_capacity(n) };
    let mut mismatch = None;
    let mut max = 0.0f32;
    for b in blocks {
        if let Some(e) = b.value_error {
            return Err(e);
        }
        mismatch = mismatch.or(b.mismatch);
        max = max.max(b.max);
        sums.values.extend(b.sums);
        sums.squares.extend(b.squares);
    }
    if let Some((a, b, ab, ba)) = mismatch {
        return Err(MdsError::NotSymmetric { a, b, ab: ab as f64, ba: ba as f64 });
    }
    let max = max as f64;
    let limit = (f32::MAX as f64 / (4.0 * n.max(DEPTH) as f64)).sqrt();
    if max >= limit {
        return Err(MdsError::TooLarge { max, nodes: n, limit });
    }
    Ok(sums)
}

/// [`scan`]'s work on the rows `t * TILE ..`.
struct ScanBlock<'a> {
    values: &'a [f32],
    n: usize,
    t: usize,
}

impl Kernel for ScanBlock<'_> {
    type Output = BlockScan;
    #[inline(always)]
    fn run(self) -> BlockScan {
        let ScanBlock { values, n, t } = self;
        scan_block(values, n, t)
    }
}

#[inline(always)]
fn scan_block(values: &[f32], n: usize, t: usize) -> BlockScan {
    let ta = t * TILE;
    let rows = TILE.min(n - ta);
    let mut sums = vec![[0.0f64; SUM_LANES]; rows];
    let mut squares = vec![[0.0f64; SUM_LANES]; rows];
    let mut max = [0.0f32; SUM_LANES];
    let mut least = vec![[0.0f32; SUM_LANES]; rows];
    let mut mismatch = None;
    // The transpose of the tile below the diagonal that mirrors the current one.
    let mut mirror = vec![0.0f32; TILE * TILE];
    for tb in (0..n).step_by(TILE) {
        let cols = TILE.min(n - tb);
        for i in 0..rows {
            let a = ta + i;
            let (chunks, tail) = values[a * n + tb..a * n + tb + cols].as_chunks::<SUM_LANES>();
            // Copies, so that the accumulators can live in registers over the tile row.
            let (mut s, mut q, mut lo, mut hi) = (sums[i], squares[i], least[i], max);
            // TILE is a multiple of SUM_LANES, so lane `l` of every chunk is column
            // `b = l mod SUM_LANES`. A NaN or an infinity makes the row's sum non-finite
            // (finite `f32` values cannot overflow an `f64` sum), so the values are checked
            // from the sums and the least value: no branch in the loop.
            for chunk in chunks {
                for l in 0..SUM_LANES {
                    let v = chunk[l];
                    hi[l] = if v > hi[l] { v } else { hi[l] };
                    lo[l] = if v < lo[l] { v } else { lo[l] };
                    s[l] += v as f64;
                    q[l] += (v * v) as f64;
                }
            }
            for (l, &v) in tail.iter().enumerate().take(SUM_LANES) {
                hi[l] = if v > hi[l] { v } else { hi[l] };
                lo[l] = if v < lo[l] { v } else { lo[l] };
                s[l] += v as f64;
                q[l] += (v * v) as f64;
            }
            (sums[i], squares[i], least[i], max) = (s, q, lo, hi);
        }
        if tb + cols <= ta || mismatch.is_some() {
            continue;
        }
        // Rows of the mirror tile are read whole (contiguous), and written transposed.
        for j in 0..cols {
            let src = &values[(tb + j) * n + ta..(tb + j) * n + ta + rows];
            for (i, &v) in src.iter().enumerate() {
                mirror[i * TILE + j] = v;
            }
        }
        for i in 0..rows {
            let a = ta + i;
            let lo = tb.max(a + 1);
            if lo >= tb + cols {
                continue;
            }
            let upper = &values[a * n + lo..a * n + tb + cols];
            let lower = &mirror[i * TILE + lo - tb..i * TILE + cols];
            let mut same = true;
            for (x, y) in upper.iter().zip(lower) {
                same &= x == y;
            }
            if !same {
                if let Some(k) = upper.iter().zip(lower).position(|(x, y)| x != y) {
                    mismatch = Some((a, lo + k, upper[k], lower[k]));
                }
                break;
            }
        }
    }
    let value_error = (0..rows).find_map(|i| {
        let a = ta + i;
        let row = &values[a * n..(a + 1) * n];
        let bad = !sums[i].iter().all(|s| s.is_finite()) || least[i].iter().any(|&v| v < 0.0);
        if bad {
            let b = row.iter().position(|v| !(v.is_finite() && *v >= 0.0)).unwrap_or(0);
            return Some(MdsError::BadValue { a, b, value: row[b] as f64 });
        }
        (row[a] != 0.0).then(|| MdsError::NonzeroDiagonal { a, value: row[a] as f64 })
    });
    let total = |l: &[f64; SUM_LANES]| l.iter().sum::<f64>();
    BlockScan {
        value_error,
        mismatch,
        max: max.iter().copied().fold(0.0f32, f32::max),
        sums: sums.iter().map(total).collect(),
        squares: squares.iter().map(total).collect(),
    }
}

/// `B X` from the geodesics `g` (`n x n`, `f32`), the row means of their squares and the
/// grand mean.
fn centred_product(g: &[f32], row_means: &[f64], grand: f64, x: MatRef<'_, f64>) -> Mat<f64> {
    let n = row_means.len();
    let p = x.ncols();
    let x32 = Mat::<f32>::from_fn(n, p, |i, j| x[(i, j)] as f32);
    let starts: Vec<usize> = (0..n).step_by(ROW_BLOCK).collect();
    let blocks: Vec<Mat<f64>> = starts
        .par_iter()
        .map(|&r0| {
            let rows = ROW_BLOCK.min(n - r0);
            let mut acc = Mat::<f64>::zeros(rows, p);
            let mut part = Mat::<f32>::zeros(rows, p);
            let mut tile = vec![0.0f32; rows * DEPTH];
            for k0 in (0..n).step_by(DEPTH) {
                let len = DEPTH.min(n - k0);
                // Column k of the tile is S[r0.., k0 + k], which `S` being symmetric is
                // row k0 + k of the storage from r0: contiguous.
                simd(SquareTile { g, n, r0, k0, len, tile: &mut tile });
                matmul(
                    part.as_mut(),
                    Accum::Replace,
                    MatRef::from_column_major_slice(&tile[..rows * len], rows, len),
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

/// Rows `k0 .. k0 + len` of `G`, entries `r0 .. r0 + rows`, squared into the columns of
/// `tile` (column major, `rows` = `tile.len() / DEPTH`).
struct SquareTile<'a> {
    g: &'a [f32],
    n: usize,
    r0: usize,
    k0: usize,
    len: usize,
    tile: &'a mut [f32],
}

impl Kernel for SquareTile<'_> {
    type Output = ();
    #[inline(always)]
    fn run(self) {
        let SquareTile { g, n, r0, k0, len, tile } = self;
        let rows = tile.len() / DEPTH;
        for (k, col) in tile.chunks_exact_mut(rows).take(len).enumerate() {
            let src = &g[(k0 + k) * n + r0..(k0 + k) * n + r0 + rows];
            for (s, &v) in col.iter_mut().zip(src) {
                *s = v * v;
            }
        }
    }
}

/// Accumulators per sum of the residual-variance pass: the inner loops run over this many
/// pairs at once with one accumulator each, so the compiler vectorises them.
const LANES: usize = 8;
/// Pairs per block of the residual-variance pass: a row's pairs are taken a block at a
/// time, each dimension in turn over the whole block (its distances and shifts in cache).
const PAIR_BLOCK: usize = 256;
/// Rows per task of the residual-variance pass. They share each block of coordinates, which
/// is then read from cache `ROW_GROUP` times rather than once per row from further out (the
/// coordinates, 10 x n f64, are 0.9 MB at 11,717 nodes).
const ROW_GROUP: usize = 8;
/// Sums per row of the residual-variance pass: `x, x^2`, then `y_d, y_d^2, x y_d` per `d`.
const WIDTH: usize = 2 + 3 * MAX_DIMS;

/// `R(d)` for `d = 1..=m` as [`residual_variance`] defines it (all `n^2` entries, diagonal
/// included), from the geodesics `g` and their mean, in one pass over the pairs `a < b`.
///
/// One pass needs shifted sums: `sum (x - K)^2 - (sum (x - K))^2 / N` loses nothing to
/// cancellation when `K` is near the mean. `K` is the mean of `G` for the geodesics and, for
/// each `d`, the mean of the embedding distances over a fixed sample of 64 rows.
///
/// The embedding distances are `f64` (roots of `f32`-rounded squares took 8% less time in
/// this pass, not enough to give up exact distances).
fn residual_variance_f32(g: &[f32], mean: f64, y: &[f64], m: usize) -> Vec<f64> {
    let n = y.len() / m;
    let count = (n * n) as f64;
    // Coordinates column major, so the pairs of a row are contiguous per dimension.
    let cols: Vec<Vec<f64>> = (0..m).map(|d| (0..n).map(|a| y[a * m + d]).collect()).collect();
    let dist = |a: usize, b: usize, d: usize| -> f64 {
        (0..=d).map(|e| (cols[e][a] - cols[e][b]).powi(2)).sum::<f64>().sqrt()
    };
    let kx = mean;
    let sample: Vec<usize> = (0..n).step_by(n.div_ceil(64)).collect();
    let mut ky = [0.0f64; MAX_DIMS];
    for (d, k) in ky.iter_mut().enumerate().take(m) {
        let total: f64 = sample.iter().map(|&a| (0..n).map(|b| dist(a, b, d)).sum::<f64>()).sum();
        *k = total / (sample.len() * n) as f64;
    }

    let groups: Vec<Vec<[f64; WIDTH]>> = (0..n.div_ceil(ROW_GROUP))
        .into_par_iter()
        .map(|t| simd(PairSums { g, cols: &cols, a0: t * ROW_GROUP, kx, ky: &ky }))
        .collect();
    let rows = groups.iter().flatten();
    // Off-diagonal pairs count twice; the n diagonal entries (x = y = 0) once each.
    let mut sums = [0.0f64; WIDTH];
    for r in rows {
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

/// Row `a`'s sums over `b > a` of `(x, x^2, y_d, y_d^2, x y_d)`, shifted by `kx` and `ky`.
struct PairSums<'a> {
    g: &'a [f32],
    cols: &'a [Vec<f64>],
    a0: usize,
    kx: f64,
    ky: &'a [f64; MAX_DIMS],
}

impl Kernel for PairSums<'_> {
    type Output = Vec<[f64; WIDTH]>;
    #[inline(always)]
    fn run(self) -> Vec<[f64; WIDTH]> {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = V3::try_new() {
            return v3.vectorize(PairSumsV3(v3, self));
        }
        let PairSums { g, cols, a0, kx, ky } = self;
        pair_sums(Scalar, g, cols, a0, kx, ky)
    }
}

/// [`PairSums`] with AVX2 (a struct: a closure's body would not be inlined into the
/// function compiled for AVX2).
#[cfg(target_arch = "x86_64")]
struct PairSumsV3<'a>(V3, PairSums<'a>);

#[cfg(target_arch = "x86_64")]
impl faer::traits::pulp::NullaryFnOnce for PairSumsV3<'_> {
    type Output = Vec<[f64; WIDTH]>;
    #[inline(always)]
    fn call(self) -> Vec<[f64; WIDTH]> {
        let PairSumsV3(v3, PairSums { g, cols, a0, kx, ky }) = self;
        pair_sums(v3, g, cols, a0, kx, ky)
    }
}

#[inline(always)]
fn pair_sums<D: DimensionSums>(
    dim: D,
    g: &[f32],
    cols: &[Vec<f64>],
    a0: usize,
    kx: f64,
    ky: &[f64; MAX_DIMS],
) -> Vec<[f64; WIDTH]> {
    let n = cols[0].len();
    let rows = ROW_GROUP.min(n - a0);
    let mut lanes = vec![[[0.0f64; LANES]; WIDTH]; rows];
    let mut dx = [0.0f64; PAIR_BLOCK];
    let mut sq = [0.0f64; PAIR_BLOCK];
    for b0 in (a0 + 1..n).step_by(PAIR_BLOCK) {
        let end = (b0 + PAIR_BLOCK).min(n);
        for (i, lane) in lanes.iter_mut().enumerate() {
            let a = a0 + i;
            let start = b0.max(a + 1);
            if start >= end {
                continue;
            }
            let len = end - start;
            let row = &g[a * n + start..a * n + end];
            let [l0, l1, rest @ ..] = lane;
            let (mut s, mut ss) = ([0.0f64; LANES], [0.0f64; LANES]);
            for (i, (d, &v)) in dx[..len].iter_mut().zip(row).enumerate() {
                *d = v as f64 - kx;
                s[i % LANES] += *d;
                ss[i % LANES] += *d * *d;
            }
            add_lanes(l0, &s);
            add_lanes(l1, &ss);
            sq[..len].fill(0.0);
            for ((col, &k), sums) in cols.iter().zip(ky).zip(rest.chunks_exact_mut(3)) {
                let [ly, lyy, lxy] = sums else { continue };
                let sums = dim.sums(col[a], &col[start..end], k, &dx[..len], &mut sq[..len]);
                add_lanes(ly, &sums[0]);
                add_lanes(lyy, &sums[1]);
                add_lanes(lxy, &sums[2]);
            }
        }
    }
    lanes
        .iter()
        .map(|lane| {
            let mut acc = [0.0f64; WIDTH];
            for (s, l) in acc.iter_mut().zip(lane) {
                *s = l.iter().sum();
            }
            acc
        })
        .collect()
}

#[inline(always)]
fn add_lanes(to: &mut [f64; LANES], from: &[f64; LANES]) {
    for (t, f) in to.iter_mut().zip(from) {
        *t += f;
    }
}

/// One dimension's step over a block of pairs `(a, b)`: `sq` (the squared distances in the
/// dimensions before) gains `(y_a - y_b)^2`, and the sums of `dy = |y_a - y_b| - k`, `dy^2`
/// and `dx dy` come back by lane (pair `i` of the block in lane `i mod LANES`). Both
/// implementations do the same operations on each lane in the same order, with the same
/// fused multiply-adds (the vector ones take the adds off the adder ports, 17% of the pass;
/// `f64::mul_add` is the hardware instruction wherever the CPU has one, and a correctly
/// rounded software fused multiply-add on the oldest x86 CPUs), so they give the same bits.
trait DimensionSums: Copy {
    fn sums(self, ya: f64, col: &[f64], k: f64, dx: &[f64], sq: &mut [f64]) -> [[f64; LANES]; 3];
}

/// One pair, lane `t`: what both implementations do.
#[inline(always)]
fn pair_step(ya: f64, c: f64, k: f64, x: f64, q: &mut f64, sums: &mut [[f64; LANES]; 3], t: usize) {
    let diff = ya - c;
    *q = diff.mul_add(diff, *q);
    let dy = q.sqrt() - k;
    sums[0][t] += dy;
    sums[1][t] = dy.mul_add(dy, sums[1][t]);
    sums[2][t] = x.mul_add(dy, sums[2][t]);
}

#[derive(Clone, Copy)]
struct Scalar;

impl DimensionSums for Scalar {
    #[inline(always)]
    fn sums(self, ya: f64, col: &[f64], k: f64, dx: &[f64], sq: &mut [f64]) -> [[f64; LANES]; 3] {
        let mut sums = [[0.0f64; LANES]; 3];
        for (i, ((&c, &x), q)) in col.iter().zip(dx).zip(sq.iter_mut()).enumerate() {
            pair_step(ya, c, k, x, q, &mut sums, i % LANES);
        }
        sums
    }
}

/// AVX2: four lanes per register, two registers per sum; the accumulators stay in
/// registers over the block.
#[cfg(target_arch = "x86_64")]
impl DimensionSums for V3 {
    #[inline(always)]
    fn sums(self, ya: f64, col: &[f64], k: f64, dx: &[f64], sq: &mut [f64]) -> [[f64; LANES]; 3] {
        let v = self;
        let (yv, kv) = (v.splat_f64x4(ya), v.splat_f64x4(k));
        let zero = v.splat_f64x4(0.0);
        let (mut s, mut ss, mut sx) = ([zero; 2], [zero; 2], [zero; 2]);
        let (cols, col_tail) = col.as_chunks::<LANES>();
        let (dxs, dx_tail) = dx.as_chunks::<LANES>();
        let (sqs, sq_tail) = sq.as_chunks_mut::<LANES>();
        for ((c, x), q) in cols.iter().zip(dxs).zip(sqs) {
            // Lanes 0..4, then 4..8 (whole-array casts, so that the loads and stores are
            // vector moves rather than lane inserts).
            let halves = c.as_chunks::<4>().0.iter().zip(x.as_chunks::<4>().0);
            let halves = halves.zip(q.as_chunks_mut::<4>().0);
            let sums = s.iter_mut().zip(ss.iter_mut()).zip(sx.iter_mut());
            for (((c, x), q), ((s, ss), sx)) in halves.zip(sums) {
                let diff = v.sub_f64x4(yv, cast(*c));
                let qv = v.mul_add_f64x4(diff, diff, cast(*q));
                *q = cast(qv);
                let y = v.sqrt_f64x4(qv);
                let dy = v.sub_f64x4(y, kv);
                *s = v.add_f64x4(*s, dy);
                *ss = v.mul_add_f64x4(dy, dy, *ss);
                *sx = v.mul_add_f64x4(cast(*x), dy, *sx);
            }
        }
        let acc = [s, ss, sx];
        let mut sums = [[0.0f64; LANES]; 3];
        for (s, a) in sums.iter_mut().zip(&acc) {
            for (h, &f64x4(l0, l1, l2, l3)) in a.iter().enumerate() {
                s[4 * h..4 * h + 4].copy_from_slice(&[l0, l1, l2, l3]);
            }
        }
        for (t, ((&c, &x), q)) in col_tail.iter().zip(dx_tail).zip(sq_tail.iter_mut()).enumerate() {
            pair_step(ya, c, k, x, q, &mut sums, t);
        }
        sums
    }
}

#[cfg(test)]
mod kernel_tests {
    use super::*;

    /// A fixed pseudo-random sequence in [-1, 1).
    fn values(seed: u64, len: usize) -> Vec<f64> {
        let mut s = seed;
        (0..len)
            .map(|_| {
                s = s.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
                (s >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            })
            .collect()
    }

    /// The AVX2 lanes and the scalar lanes give the same bits (what makes the result
    /// independent of the CPU's instruction set), on blocks of every remainder mod LANES.
    #[test]
    fn vector_and_scalar_pair_sums_agree_bit_for_bit() {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = V3::try_new() {
            for len in [0, 1, 3, 7, 8, 9, 15, 16, 17, 100, 255, PAIR_BLOCK] {
                let col = values(1 + len as u64, len);
                let dx = values(2 + len as u64, len);
                let sq0: Vec<f64> = values(3 + len as u64, len).iter().map(|v| v * v).collect();
                let (mut sq_s, mut sq_v) = (sq0.clone(), sq0);
                let a = Scalar.sums(0.25, &col, 0.5, &dx, &mut sq_s);
                let b = v3.sums(0.25, &col, 0.5, &dx, &mut sq_v);
                let bits = |s: &[[f64; LANES]; 3]| -> Vec<u64> {
                    s.iter().flatten().map(|v| v.to_bits()).collect()
                };
                assert_eq!(bits(&a), bits(&b), "sums, len {len}");
                let sq_bits = |s: &[f64]| -> Vec<u64> { s.iter().map(|v| v.to_bits()).collect() };
                assert_eq!(sq_bits(&sq_s), sq_bits(&sq_v), "squares, len {len}");
            }
        }
    }

    /// The scan reports what the sequential check would: the lowest row with a bad value
    /// (its first bad column) or a nonzero diagonal, then the first mismatch in tile order,
    /// across task boundaries (n spans several TILE-row tasks).
    #[test]
    fn scan_reports_the_first_problem_in_row_order() {
        let n = 3 * TILE + 20;
        let base: Vec<f32> = (0..n * n).map(|i| ((i / n) as f32 - (i % n) as f32).abs()).collect();
        let at = |a: usize, b: usize| a * n + b;
        let err = |edits: &[(usize, usize, f32)]| {
            let mut v = base.clone();
            for &(a, b, x) in edits {
                v[at(a, b)] = x;
            }
            scan(&v, n).err().map(|e| e.to_string())
        };
        assert!(scan(&base, n).is_ok());
        let bad =
            |a: usize, b: usize, value: f64| Some(MdsError::BadValue { a, b, value }.to_string());
        // A bad value in a later task beats a mismatch in an earlier one, and a symmetric
        // bad value (-1 on both sides) is found in its first row.
        assert_eq!(err(&[(1, 2, 7.0), (150, 3, -1.0)]), bad(150, 3, -1.0));
        assert_eq!(err(&[(150, 3, -1.0), (3, 150, -1.0)]), bad(3, 150, -1.0));
        assert_eq!(err(&[(130, 140, f32::INFINITY)]), bad(130, 140, f64::INFINITY));
        assert_eq!(
            err(&[(130, 140, f32::NAN), (130, 7, f32::NEG_INFINITY)]),
            bad(130, 7, f64::NEG_INFINITY)
        );
        // A nonzero diagonal in row 2 beats a bad value in row 100.
        assert_eq!(
            err(&[(2, 2, 1.0), (100, 4, -3.0)]),
            Some(MdsError::NonzeroDiagonal { a: 2, value: 1.0 }.to_string())
        );
        // -0.0 is a valid distance (it equals 0.0, as in the f64 route).
        assert!(err(&[(5, 9, -0.0), (9, 5, -0.0)]).is_none());
        // Mismatches: the first in tile order, even in a later tile of the same row block.
        let mismatch = |a: usize, b: usize, ab: f64, ba: f64| {
            Some(MdsError::NotSymmetric { a, b, ab, ba }.to_string())
        };
        assert_eq!(
            err(&[(65, 130, 1.0), (70, 71, 0.5)]),
            mismatch(70, 71, 0.5, 1.0),
            "tile (64, 64) comes before tile (64, 128)"
        );
        assert_eq!(err(&[(200, 10, 1.0)]), mismatch(10, 200, 190.0, 1.0));
    }
}
