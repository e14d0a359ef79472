//! Motion-graph playback (METHOD section 7, "Transitions worth taking" and "Planning a
//! requested length"): the default of `reseq run`.
//!
//! 1. **Features.** Per frame, every joint's (and End Site's) position relative to the root's floor point, in
//!    the root's heading frame (yaw about world Y removed), over the rest height `H`; and the
//!    same joints' velocity in that frame (the next frame's positions in this frame's heading
//!    frame, minus this frame's), times `VELOCITY_TIME` so both halves are lengths. The pose-
//!    and-velocity distance of two frames is the squared Euclidean distance of their features.
//! 2. **Window distance** `D_w(i, j)`: the mean of that distance over frame pairs
//!    `(i + t, j + t)`, `|t| <= w` (`w = WINDOW_SECONDS`), sampled every `stride` frames, where
//!    both frames are inside their clips.
//! 3. **Candidates** come from the manifold: each node's non-trivial graph neighbours (stage 4)
//!    and its nearest nodes in the embedding (stage 6; up to `EMBEDDING_CANDIDATES`, for up to
//!    `EMBEDDING_SCAN_LIMIT` nodes). From each candidate `(i, j)` the partner `j` slides to the
//!    local minimum of `D_w(i, .)`; the pair is a transition `i -> j + 1` when `D_w` is a local
//!    minimum in both `i` and `j`, `|i - j| > tvwin`, and `sqrt(D_w(i, j) / step)` is at most
//!    `threshold`, `step` being the median of the clip's own `D_w(i, i + 1)`. Its cost is that
//!    ratio plus `penalty` (units of the source's step), perturbed per seed.
//! 4. **Dwell.** After a transition the path plays at least `dwell` seconds before the next
//!    one: a transition's arc lands at `j + 1` and continues to the first decision frame at or
//!    after `j + 1 + dwell` (or to a `via` frame on the way). It also plays a dwell from the
//!    start before its first transition, and from its last landing to the end. An end that no
//!    landing a dwell before it can reach (an end near its clip's start) allows a last segment
//!    of three quarters, half, a quarter of the dwell; then the end moves later by at most a
//!    quarter dwell, to a quarter dwell after a landing; then any length, in that order, and
//!    the path's notes say so; only then is the dwell itself shortened.
//! 5. **Pruning.** The decision frames (transition sources, start, end, via) and the arcs between
//!    them form a directed graph; it is pruned to its largest strongly connected component, so
//!    that playback never reaches a dead end. A start that cannot reach it, or an end it cannot
//!    reach, moves to the nearest frame that can, and the path's notes say so.
//! 6. **Planning.** Without a length, the cheapest path (ties: fewer frames); when the end is
//!    the start or after it in the same clip and no via frame is asked, that is the clip's own
//!    playback (it costs nothing, every transition at least a positive penalty), and steps
//!    3 to 5 are skipped. With a length `N`,
//!    dynamic programming over (stage, decision frame, frames so far) finds the cheapest path
//!    whose length is within 2% of `N` (ties: nearer `N`, then shorter).
//! 7. **Variety.** The cheapest path of a long request repeats the cheapest loop. From
//!    `COVER_FROM` times the clip's length, the frame of the component farthest from every
//!    played frame (in frames, within its clip; a clip not played at all first) becomes a `via`
//!    frame and the request is planned again, while that frame is at least
//!    `COVER_GAP_SECONDS` from the played ones and the new path costs at most `COVER_BUDGET`
//!    times the path's mean transition more, up to `MAX_COVER_VIAS` frames. The path's notes
//!    name them.

use crate::{SequenceError, SequenceSettings};
use faer::linalg::matmul::matmul;
#[cfg(target_arch = "x86_64")]
use faer::traits::pulp::{cast, x86::V3};
use faer::{Accum, Mat, Par};
use reseq_artifacts::kinematics::motion_pose;
use reseq_artifacts::{clips, quat};
use reseq_artifacts::{Embedding, Graph, Motion, Path};
use std::collections::BTreeSet;

/// Half-width of the window over which transitions are compared, seconds (Kovar et al. use
/// windows of about a fifth of a second).
pub const WINDOW_SECONDS: f64 = 0.1;
/// Velocities are multiplied by this time so that they are lengths like the positions.
pub const VELOCITY_TIME: f64 = 0.1;
/// Velocities are central differences over this many seconds each side.
const VELOCITY_SPAN: f64 = 0.025;
/// Frames inside a window are sampled about this often (seconds).
const SAMPLE_SECONDS: f64 = 1.0 / 60.0;
/// A transition's partner may be shifted by up to this many frames from the local minimum
/// (see `transitions`).
const STRETCH: usize = 2;
/// Up to this many frames every pair of frames is scanned for candidates (quadratic).
const SCAN_LIMIT: usize = 20_000;
/// Rows of the scan's Gram products per block.
const SCAN_BLOCK: usize = 64;
/// Best single-frame local minima proposed per frame by that scan.
const SCAN_CANDIDATES: usize = 8;
/// Above `SCAN_LIMIT`, nearest nodes in the embedding proposed per node.
const EMBEDDING_CANDIDATES: usize = 24;
/// A requested length is met within this fraction.
pub const LENGTH_TOLERANCE: f64 = 0.02;
/// The dynamic programme refuses to hold more states than this.
const MAX_STATES: u128 = 100_000_000;

/// The motion-graph defaults, chosen on the clips in ../shared (walks 16_15 and 02_01, the jog
/// 16_36, the run 09_01, the dances 05_20 and 60_01, the library 07_01 + 07_02, the 3dsMax
/// clip 131_01_max; three start/end pairs each, no length and 2x, 5x, 20x): a threshold of 4
/// source steps left 09_01, 02_01 and 131_01_max without a single transition and the dances
/// with a component of a few frames; 12 (raised per clip when needed, see `MIN_SPAN`) gives
/// every request. A penalty of 2 keeps mean segments at 0.7-7 s; 4 changed two of 84
/// requests, one better and one worse. The figures per request are the test matrix of
/// crates/cli/tests/default_run.rs.
pub const DEFAULT_THRESHOLD: f64 = 12.0;
pub const DEFAULT_PENALTY: f64 = 2.0;
pub const DEFAULT_DWELL_SECONDS: f64 = 0.4;

/// Per-frame pose-and-velocity features.
struct Features {
    dim: usize,
    values: Vec<f64>,
}

impl Features {
    fn row(&self, f: usize) -> &[f64] {
        &self.values[f * self.dim..(f + 1) * self.dim]
    }

    /// The pose-and-velocity distances of the frame pairs `pairs` into `out`. Each is one
    /// sequential sum over the features, in feature order, so every value is the same bits
    /// as summing that pair alone, whichever path computes it. That chain of additions is
    /// what bounds the time (each waits on the one before), so the pairs go through
    /// together, up to [`PASS`] at a time: their chains are independent and overlap.
    fn distances(&self, pairs: &[(usize, usize)], out: &mut [f64]) {
        #[cfg(target_arch = "x86_64")]
        if let Some(v3) = V3::try_new() {
            return v3.vectorize(DistancesV3 { v3, features: self, pairs, out });
        }
        self.distances_with(&Scalar, pairs, out);
    }

    /// [`Features::distances`] through one implementation of the passes.
    #[inline(always)]
    fn distances_with<P: Pass>(&self, pass: &P, pairs: &[(usize, usize)], out: &mut [f64]) {
        for (p, o) in pairs.chunks(PASS).zip(out.chunks_mut(PASS)) {
            // Groups of four, the last padded with copies of the last pair (not kept).
            let rows = |g: usize| -> Rows<'_> {
                let pair = |k: usize| p[(4 * g + k).min(p.len() - 1)];
                (
                    std::array::from_fn(|k| self.row(pair(k).0)),
                    std::array::from_fn(|k| self.row(pair(k).1)),
                )
            };
            let sums = if p.len() <= 4 {
                [pass.one(rows(0)), [0.0; 4]]
            } else {
                pass.two(rows(0), rows(1))
            };
            for (o, v) in o.iter_mut().zip(sums.as_flattened()) {
                *o = *v;
            }
        }
    }
}

/// Frame pairs per pass of [`Features::distances`]: two groups of four, the chains of a
/// group in one vector. Two groups keep the adder about busy while each chain waits on its
/// previous addition; four (on the 2-core Zen 2 measured) were no faster, their 32 rows
/// not fitting in the registers.
const PASS: usize = 8;

/// One group of four frame pairs: the rows of their first frames and of their second.
type Rows<'a> = ([&'a [f64]; 4], [&'a [f64]; 4]);

/// Per group of four frame pairs, the sums over the features of `(a - b)^2` (rows all `dim`
/// long), each in feature order.
trait Pass {
    fn one(&self, g: Rows) -> [f64; 4];
    fn two(&self, g0: Rows, g1: Rows) -> [[f64; 4]; 2];
}

/// Four scalar chains per group, interleaved feature by feature.
struct Scalar;

impl Pass for Scalar {
    #[inline(always)]
    fn one(&self, (a, b): Rows) -> [f64; 4] {
        let [a0, a1, a2, a3] = a;
        let [b0, b1, b2, b3] = b;
        let mut acc = [0.0; 4];
        // Zipped so that no index is checked inside the loop.
        let rows =
            a0.iter().zip(b0).zip(a1.iter().zip(b1)).zip(a2.iter().zip(b2).zip(a3.iter().zip(b3)));
        for (((x0, y0), (x1, y1)), ((x2, y2), (x3, y3))) in rows {
            let d = [x0 - y0, x1 - y1, x2 - y2, x3 - y3];
            for k in 0..4 {
                acc[k] += d[k] * d[k];
            }
        }
        acc
    }

    #[inline(always)]
    fn two(&self, g0: Rows, g1: Rows) -> [[f64; 4]; 2] {
        [self.one(g0), self.one(g1)]
    }
}

/// A group's eight rows four features at a time (zipped, so that no index is checked inside
/// the loop), and the features after the last multiple of four.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn quads<'a>((a, b): Rows<'a>) -> impl Iterator<Item = [&'a [f64; 4]; 8]> + 'a {
    let [a0, a1, a2, a3, b0, b1, b2, b3] =
        [a[0], a[1], a[2], a[3], b[0], b[1], b[2], b[3]].map(|r| r.as_chunks::<4>().0);
    let side = |r0: &'a [[f64; 4]], r1: &'a [[f64; 4]], r2: &'a [[f64; 4]], r3| {
        r0.iter().zip(r1).zip(r2.iter().zip(r3))
    };
    side(a0, a1, a2, a3)
        .zip(side(b0, b1, b2, b3))
        .map(|(((x0, x1), (x2, x3)), ((y0, y1), (y2, y3)))| [x0, x1, x2, x3, y0, y1, y2, y3])
}

/// AVX2: four consecutive features of each of the group's eight rows, their squared
/// differences transposed so that lane `k` holds pair `k`'s four terms, added one after
/// another (feature order, no fused multiply-add); then the features after the last
/// multiple of four, one at a time. Each lane is the scalar chain of its pair.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn quad(v: V3, acc: std::arch::x86_64::__m256d, q: [&[f64; 4]; 8]) -> std::arch::x86_64::__m256d {
    let v = v.avx;
    let sq: [std::arch::x86_64::__m256d; 4] = std::array::from_fn(|k| {
        let d = v._mm256_sub_pd(cast(*q[k]), cast(*q[4 + k]));
        v._mm256_mul_pd(d, d)
    });
    let lo01 = v._mm256_unpacklo_pd(sq[0], sq[1]);
    let hi01 = v._mm256_unpackhi_pd(sq[0], sq[1]);
    let lo23 = v._mm256_unpacklo_pd(sq[2], sq[3]);
    let hi23 = v._mm256_unpackhi_pd(sq[2], sq[3]);
    // Feature 4q + m of the four pairs, m = 0..4.
    let terms = [
        v._mm256_permute2f128_pd::<0x20>(lo01, lo23),
        v._mm256_permute2f128_pd::<0x20>(hi01, hi23),
        v._mm256_permute2f128_pd::<0x31>(lo01, lo23),
        v._mm256_permute2f128_pd::<0x31>(hi01, hi23),
    ];
    let mut acc = acc;
    for t in terms {
        acc = v._mm256_add_pd(acc, t);
    }
    acc
}

/// The features after the last multiple of four of one group, one at a time.
#[cfg(target_arch = "x86_64")]
#[inline(always)]
fn tail(v: V3, acc: std::arch::x86_64::__m256d, (a, b): Rows) -> [f64; 4] {
    let mut acc = acc;
    for f in a[0].len() / 4 * 4..a[0].len() {
        let t: [f64; 4] = std::array::from_fn(|k| {
            let d = a[k][f] - b[k][f];
            d * d
        });
        acc = v.avx._mm256_add_pd(acc, cast(t));
    }
    cast(acc)
}

#[cfg(target_arch = "x86_64")]
impl Pass for V3 {
    #[inline(always)]
    fn one(&self, g: Rows) -> [f64; 4] {
        let mut acc = cast([0.0f64; 4]);
        for q in quads(g) {
            acc = quad(*self, acc, q);
        }
        tail(*self, acc, g)
    }

    #[inline(always)]
    fn two(&self, g0: Rows, g1: Rows) -> [[f64; 4]; 2] {
        let (mut acc0, mut acc1) = (cast([0.0f64; 4]), cast([0.0f64; 4]));
        for (q0, q1) in quads(g0).zip(quads(g1)) {
            acc0 = quad(*self, acc0, q0);
            acc1 = quad(*self, acc1, q1);
        }
        [tail(*self, acc0, g0), tail(*self, acc1, g1)]
    }
}

/// [`Features::distances`] compiled for AVX2 (a struct: a closure's body would not be
/// inlined into the function compiled for AVX2).
#[cfg(target_arch = "x86_64")]
struct DistancesV3<'a> {
    v3: V3,
    features: &'a Features,
    pairs: &'a [(usize, usize)],
    out: &'a mut [f64],
}

#[cfg(target_arch = "x86_64")]
impl faer::traits::pulp::NullaryFnOnce for DistancesV3<'_> {
    type Output = ();
    #[inline(always)]
    fn call(self) {
        let DistancesV3 { v3, features, pairs, out } = self;
        features.distances_with(&v3, pairs, out);
    }
}

fn clip_start(clip_starts: &[usize], f: usize) -> usize {
    clips::bounds(clip_starts, usize::MAX, f).0
}

fn clip_end(clip_starts: &[usize], total: usize, f: usize) -> usize {
    clips::bounds(clip_starts, total, f).1
}

fn features(motion: &Motion) -> Features {
    // Heights and headings below take Y as up: a Z-up clip is read through its Y-up view.
    let view = motion.y_up();
    let motion: &Motion = &view;
    let n = motion.frames;
    let h = if motion.height > 0.0 { motion.height } else { 1.0 };
    use rayon::prelude::*;
    // Joints and End Sites: a leaf's End Site is what shows its rotation (a hand, a foot).
    // Every frame's pose and row are its own: made in parallel, the same values.
    let poses: Vec<Vec<[f64; 3]>> = (0..n)
        .into_par_iter()
        .map(|f| {
            let p = motion_pose(motion, f);
            p.joints.into_iter().chain(p.end_sites.into_iter().flatten()).collect()
        })
        .collect();
    let joints = poses.first().map_or(0, Vec::len);
    let dim = 6 * joints;
    let mut values = vec![0.0; n * dim];
    let h_frames = ((VELOCITY_SPAN / motion.frame_time).round() as usize).max(1);
    values.par_chunks_mut(dim.max(1)).enumerate().for_each(|(f, row)| {
        let yaw = quat::yaw(motion.rotation(f, 0));
        let unturn = quat::from_axis_angle([0.0, 1.0, 0.0], -yaw);
        let root = motion.root_positions[f];
        let local = |p: [f64; 3]| {
            let v = quat::rotate(unturn, [p[0] - root[0], p[1], p[2] - root[2]]);
            [v[0] / h, v[1] / h, v[2] / h]
        };
        let (start, end) =
            (clip_start(&motion.clip_starts, f), clip_end(&motion.clip_starts, n, f));
        // A central difference over +-h frames (one-sided at a clip's ends): a one-frame
        // difference of 120 Hz capture is mostly marker jitter.
        let (a, b) = ((f.saturating_sub(h_frames)).max(start), (f + h_frames).min(end - 1));
        for k in 0..joints {
            let p = local(poses[f][k]);
            let v0 = local(poses[a][k]);
            let v1 = local(poses[b][k]);
            let scale =
                if b > a { VELOCITY_TIME / ((b - a) as f64 * motion.frame_time) } else { 0.0 };
            for c in 0..3 {
                row[6 * k + c] = p[c];
                row[6 * k + 3 + c] = (v1[c] - v0[c]) * scale;
            }
        }
    });
    Features { dim, values }
}

/// The window's half-width in frames (`WINDOW_SECONDS`, at least one frame).
fn window_half(frame_time: f64) -> usize {
    ((WINDOW_SECONDS / frame_time) + 1e-9).floor().max(1.0) as usize
}

/// Frames between the window's samples (`SAMPLE_SECONDS`, at least one).
fn window_stride(frame_time: f64) -> usize {
    ((SAMPLE_SECONDS / frame_time).round() as usize).max(1)
}

/// Frames of the transition search done one after another, sharing one [`PairCache`].
const SEARCH_CHUNK: usize = 32;
/// A [`PairCache`] holding this many diagonals is emptied (it only saves work).
const CACHE_DIAGONALS: usize = 4096;

/// Pose distances already computed, for the pairs `(a, a + delta)` with `a` in
/// `[lo, lo + len)`, by diagonal `delta` (NaN: not yet). All pairs of one window lie on one
/// diagonal, and the window of `(i + stride, j + stride)` shares all but one pair with that
/// of `(i, j)`: the frames of a [`SEARCH_CHUNK`] slide along the same diagonals.
struct PairCache {
    lo: usize,
    len: usize,
    diagonals: FxHashMap<isize, Vec<f64>>,
}

// The search's maps of frames and diagonals are hashed once or more per window distance:
// FxHash rather than the standard SipHash, which guards against keys chosen by an adversary
// (these are frame numbers). Nothing is iterated in hash order, so the hasher does not
// change any result.
use rustc_hash::FxHashMap;

impl PairCache {
    /// A cache for the windows of frames `first..first + frames` and of their neighbours.
    fn for_frames(first: usize, frames: usize, half: usize) -> Self {
        let lo = first.saturating_sub(half + 1);
        PairCache { lo, len: first + frames + half + 2 - lo, diagonals: Default::default() }
    }

    /// Bytes one cache for `frames` frames of a clip of `total` holds at most (there are
    /// fewer than `2 * total` diagonals).
    fn bytes(frames: usize, half: usize, total: usize) -> u128 {
        let diagonals = CACHE_DIAGONALS.min(2 * total) as u128;
        diagonals * ((frames + 2 * half + 2) as u128 * 8 + 64)
    }
}

/// A clip's frames, `[start, end)`.
type Clip = (usize, usize);

/// Window distances of frame pairs.
struct Windows<'a> {
    features: &'a Features,
    clip_starts: &'a [usize],
    total: usize,
    half: usize,
    stride: usize,
}

impl Windows<'_> {
    /// The window's frame pairs inside both clips (`ci` is `i`'s clip, `[start, end)`, `cj`
    /// is `j`'s): `(i + t, j + t)` for the sampled `t` (every `stride` from `-half` to
    /// `half`) where both frames are inside their clips, as the first pair and how many
    /// follow it `stride` apart (the clips' bounds cut the window to one contiguous run of
    /// samples), and the number of samples in a whole window.
    fn pairs(&self, i: usize, ci: Clip, j: usize, cj: Clip) -> (usize, usize, usize, usize) {
        let (half, stride) = (self.half as isize, self.stride as isize);
        let (i, j) = (i as isize, j as isize);
        let slots = 2 * half / stride + 1;
        // The offsets inside both clips, and the samples `-half + k stride` among them.
        let lo = (-half).max(ci.0 as isize - i).max(cj.0 as isize - j);
        let hi = half.min(ci.1 as isize - 1 - i).min(cj.1 as isize - 1 - j);
        let first = (lo + half + stride - 1).div_euclid(stride);
        let count = if hi < lo { 0 } else { (hi + half).div_euclid(stride) + 1 - first };
        if count <= 0 {
            return (0, 0, 0, slots as usize);
        }
        let t = first * stride - half;
        ((i + t) as usize, (j + t) as usize, count as usize, slots as usize)
    }

    /// `D_w(i, j)`: the mean feature distance over the window's frame pairs inside both clips
    /// (infinite when fewer than half of them are).
    fn distance(&self, i: usize, j: usize) -> f64 {
        self.distance_or_above(i, j, f64::INFINITY, None)
    }

    /// `D_w(i, j)`, or, as soon as the pairs summed so far already make it at least `bound`,
    /// that partial mean (then also at least `bound`: the terms are not negative, and
    /// rounding is monotone, so the full sum is no smaller). The pairs are summed one after
    /// another in window order, the bound checked every four, whichever of them come from
    /// `cache`: the value is the same bits with or without it. Pose distances in `cache` are
    /// taken from it, and those computed are put in it (with those that filled idle lanes).
    fn distance_or_above(
        &self,
        i: usize,
        j: usize,
        bound: f64,
        cache: Option<&mut PairCache>,
    ) -> f64 {
        let clip = |f: usize| clips::bounds(self.clip_starts, self.total, f);
        self.distance_in(i, clip(i), j, clip(j), bound, cache)
    }

    /// [`Windows::distance_or_above`] with the clips of `i` and `j` given (`[start, end)`),
    /// so that the search looks each up once rather than per window.
    fn distance_in(
        &self,
        i: usize,
        ci: Clip,
        j: usize,
        cj: Clip,
        bound: f64,
        cache: Option<&mut PairCache>,
    ) -> f64 {
        let (a, b, count, slots) = self.pairs(i, ci, j, cj);
        // At least half the window inside both clips: a window cut to a frame or two near a
        // clip's end says nothing about how the motion goes on.
        if 2 * count <= slots {
            return f64::INFINITY;
        }
        let (s, f) = (self.stride, self.features);
        let at = |m: usize| (a + m * s, b + m * s);
        // This window's diagonal in the cache, and where its first pair is there.
        let mut diagonal = cache.map(|c| {
            if c.diagonals.len() >= CACHE_DIAGONALS {
                c.diagonals.clear();
            }
            let len = c.len;
            let row =
                c.diagonals.entry(b as isize - a as isize).or_insert_with(|| vec![f64::NAN; len]);
            (c.lo, row)
        });
        let mut sum = 0.0;
        // Up to a pass of pairs at a time: those not in the cache computed together, then
        // summed in window order.
        for start in (0..count).step_by(PASS) {
            let end = (start + PASS).min(count);
            let mut d = [f64::NAN; PASS];
            if let Some((lo, row)) = diagonal.as_mut() {
                for (m, v) in (start..end).zip(&mut d) {
                    let x = at(m).0;
                    if x >= *lo && x - *lo < row.len() {
                        *v = row[x - *lo];
                    }
                }
            }
            let mut missing = [(0, 0); PASS];
            let mut slot = [0; PASS];
            let mut k = 0;
            for (m, v) in (start..end).zip(&d) {
                if v.is_nan() {
                    missing[k] = at(m);
                    slot[k] = m - start;
                    k += 1;
                }
            }
            let window = k;
            if let Some((lo, row)) = diagonal.as_ref().filter(|_| k > 0) {
                // The lanes a group would leave idle take the pairs after the window's last on
                // its diagonal, which the next frames' windows along it need: at no cost, the
                // time being the chains' length, not their number.
                let (last, delta) = (at(count - 1).0, b as isize - a as isize);
                for x in (last + 1..=last + 3).filter(|&x| x >= *lo) {
                    let y = (x as isize + delta) as usize;
                    if k % 4 == 0 || x.max(y) >= self.total || x - *lo >= row.len() {
                        break;
                    }
                    if row[x - *lo].is_nan() {
                        missing[k] = (x, y);
                        k += 1;
                    }
                }
            }
            if k > 0 {
                let mut computed = [0.0; PASS];
                f.distances(&missing[..k], &mut computed[..k]);
                for (n, (&(x, _), &v)) in missing[..k].iter().zip(&computed).enumerate() {
                    if n < window {
                        d[slot[n]] = v;
                    }
                    if let Some((lo, row)) = diagonal.as_mut() {
                        if x >= *lo && x - *lo < row.len() {
                            row[x - *lo] = v;
                        }
                    }
                }
            }
            for (group, m) in d[..end - start].chunks(4).zip((start..).step_by(4)) {
                for v in group {
                    sum += v;
                }
                let m = m + group.len();
                if m < count && sum / count as f64 >= bound {
                    return sum / count as f64;
                }
            }
        }
        sum / count as f64
    }
}

/// One transition `from -> to` (`to = j + 1`) with its cost.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Transition {
    from: usize,
    to: usize,
    /// `sqrt(D_w / step)`: the window distance in source steps.
    ratio: f64,
    cost: f64,
}

/// A deterministic number in [0, 1) for a seed and a transition (splitmix64).
fn jitter(seed: u64, from: usize, to: usize) -> f64 {
    let mut z = seed
        .wrapping_mul(0x9E37_79B9_7F4A_7C15)
        .wrapping_add((from as u64).wrapping_mul(0xBF58_476D_1CE4_E5B9))
        .wrapping_add((to as u64).wrapping_mul(0x94D0_49BB_1331_11EB));
    z = (z ^ (z >> 30)).wrapping_mul(0xBF58_476D_1CE4_E5B9);
    z = (z ^ (z >> 27)).wrapping_mul(0x94D0_49BB_1331_11EB);
    z ^= z >> 31;
    (z >> 11) as f64 / (1u64 << 53) as f64
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    match v.len() {
        0 => 0.0,
        n if n % 2 == 1 => v[n / 2],
        n => 0.5 * (v[n / 2 - 1] + v[n / 2]),
    }
}

/// Candidate partners of each frame (sorted, unique), from the manifold and the poses:
/// every graph node's non-trivial graph neighbours; and, for up to `SCAN_LIMIT` frames, the
/// `SCAN_CANDIDATES` best local minima over `j` of the single-frame pose distance (positions
/// only, in their leading principal axes and single precision: it only proposes; see
/// [`scan_coordinates`]), or above that many frames the
/// `EMBEDDING_CANDIDATES` nearest nodes in the embedding.
fn candidates(
    g: &Graph,
    e: &Embedding,
    feats: &Features,
    n: usize,
    tvwin: usize,
) -> Vec<Vec<usize>> {
    use rayon::prelude::*;
    let mut out: Vec<BTreeSet<usize>> = vec![BTreeSet::new(); n];
    for a in 0..g.nodes() {
        let fa = g.frames[a];
        out[fa].extend(g.edges(a).map(|(b, _)| g.frames[b]).filter(|&fb| fb.abs_diff(fa) > tvwin));
    }
    let extra: Vec<Vec<usize>> = if n <= SCAN_LIMIT {
        let (c, sq) = scan_coordinates(feats, n);
        scan(&c, &sq, tvwin)
    } else {
        (0..g.nodes())
            .into_par_iter()
            .map(|a| {
                let fa = g.frames[a];
                let pa = e.point(a);
                let mut near: Vec<(f64, usize)> = (0..g.nodes())
                    .filter(|&b| g.frames[b].abs_diff(fa) > tvwin)
                    .map(|b| {
                        let d: f64 =
                            pa.iter().zip(e.point(b)).map(|(x, y)| (x - y) * (x - y)).sum();
                        (d, g.frames[b])
                    })
                    .collect();
                near.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                near.into_iter().take(EMBEDDING_CANDIDATES).map(|(_, f)| f).collect()
            })
            .collect()
    };
    if n <= SCAN_LIMIT {
        for (i, js) in extra.into_iter().enumerate() {
            out[i].extend(js);
        }
    } else {
        for (a, js) in extra.into_iter().enumerate() {
            out[g.frames[a]].extend(js);
        }
    }
    out.into_iter().map(|s| s.into_iter().collect()).collect()
}

/// The scan's coordinates leave out at most this fraction of the positions' total variance.
const SCAN_RESIDUAL: f64 = 1e-4;
/// Frames per task of the covariance and the projection (fixed: the bits do not depend on
/// the threads).
const PROJECTION_BLOCK: usize = 1024;

/// The coordinates the scan compares frames in, one row per frame, and their squared norms:
/// the joints' positions (the first half of each feature row), centred, in their leading
/// principal axes, as few as leave out at most `SCAN_RESIDUAL` of the total variance
/// (rounded up to a multiple of 8, the f32 lanes of a register).
///
/// A skeleton's positions have far fewer independent directions than coordinates (57 points
/// and 171 coordinates on CMU's, 99.99% of the variance of issue 12's 17 clips in about 42 axes),
/// and the scan's products cost in proportion to the coordinates: 48 instead of 171 there.
/// Distances lose at most the left-out variance's part; the scan only proposes (each
/// partner then slides to the exact window minimum), and of that library's 103,054
/// transitions 103,014 were the same. Axes of a full (f64) decomposition of the 171 x 171
/// covariance; if it fails, the centred positions themselves.
fn scan_coordinates(feats: &Features, n: usize) -> (Mat<f32>, Vec<f32>) {
    use faer::dyn_stack::{MemBuffer, MemStack};
    use faer::linalg::evd::{self_adjoint_evd, self_adjoint_evd_scratch, ComputeEigenvectors};
    use rayon::prelude::*;
    let joints = feats.dim / 6;
    let d3 = 3 * joints;
    let blocks: Vec<(usize, usize)> =
        (0..n).step_by(PROJECTION_BLOCK).map(|f| (f, PROJECTION_BLOCK.min(n - f))).collect();
    // One column per frame (each frame's coordinates contiguous), read from the features
    // once (they are 6 times larger); then centred per coordinate on the mean (per block,
    // the blocks in order): distances unchanged, the scan's f32 products then lose less.
    let mut values = vec![0.0f64; d3 * n];
    values.par_chunks_mut(d3.max(1)).enumerate().for_each(|(f, column)| {
        let row = feats.row(f);
        for (k, c) in column.iter_mut().enumerate() {
            *c = row[6 * (k / 3) + k % 3];
        }
    });
    let sums: Vec<Vec<f64>> = blocks
        .par_iter()
        .map(|&(first, len)| {
            let mut sum = vec![0.0f64; d3];
            for column in values[first * d3..(first + len) * d3].chunks_exact(d3.max(1)) {
                for (s, x) in sum.iter_mut().zip(column) {
                    *s += x;
                }
            }
            sum
        })
        .collect();
    let mut mean = vec![0.0f64; d3];
    for sum in &sums {
        for (m, s) in mean.iter_mut().zip(sum) {
            *m += s;
        }
    }
    for m in &mut mean {
        *m /= n.max(1) as f64;
    }
    values.par_chunks_mut(d3.max(1)).for_each(|column| {
        for (c, m) in column.iter_mut().zip(&mean) {
            *c -= m;
        }
    });
    let centred = faer::MatRef::from_column_major_slice(&values, d3, n);
    let partial: Vec<Mat<f64>> = blocks
        .par_iter()
        .map(|&(first, len)| {
            let frames = centred.subcols(first, len);
            let mut cov = Mat::<f64>::zeros(d3, d3);
            matmul(cov.as_mut(), Accum::Replace, frames, frames.transpose(), 1.0f64, Par::Seq);
            cov
        })
        .collect();
    let mut cov = Mat::<f64>::zeros(d3, d3);
    for p in &partial {
        cov += p;
    }
    let mut variances = faer::diag::Diag::<f64>::zeros(d3);
    let mut axes = Mat::<f64>::zeros(d3, d3);
    let mut mem = MemBuffer::new(self_adjoint_evd_scratch::<f64>(
        d3,
        ComputeEigenvectors::Yes,
        Par::Seq,
        Default::default(),
    ));
    let decomposed = self_adjoint_evd(
        cov.as_ref(),
        variances.as_mut(),
        Some(axes.as_mut()),
        Par::Seq,
        MemStack::new(&mut mem),
        Default::default(),
    );
    // faer sorts eigenvalues in nondecreasing order: the leading axes are the last columns.
    let variances: Vec<f64> = variances.column_vector().iter().rev().map(|&v| v.max(0.0)).collect();
    let basis = match decomposed {
        Ok(()) if variances.iter().all(|v| v.is_finite()) => {
            let m = (leading_axes(&variances, SCAN_RESIDUAL).next_multiple_of(8)).min(d3);
            Mat::<f64>::from_fn(d3, m, |k, p| axes[(k, d3 - 1 - p)])
        }
        _ => Mat::<f64>::identity(d3, d3),
    };
    let m = basis.ncols();
    // The scan's rows: f32 coordinates, the squared norm of each as the scan rounds them.
    let projected: Vec<Mat<f64>> = blocks
        .par_iter()
        .map(|&(first, len)| {
            let mut out = Mat::<f64>::zeros(len, m);
            let frames = centred.subcols(first, len).transpose();
            matmul(out.as_mut(), Accum::Replace, frames, basis.as_ref(), 1.0f64, Par::Seq);
            out
        })
        .collect();
    let c = Mat::<f32>::from_fn(n, m, |f, p| {
        projected[f / PROJECTION_BLOCK][(f % PROJECTION_BLOCK, p)] as f32
    });
    let sq: Vec<f32> = (0..n).map(|f| (0..m).map(|p| c[(f, p)] * c[(f, p)]).sum()).collect();
    (c, sq)
}

/// The fewest leading values (sorted, largest first, non-negative) whose remainder is at
/// most `residual` of their sum (one when the sum is 0: every frame is the same).
fn leading_axes(values: &[f64], residual: f64) -> usize {
    let total: f64 = values.iter().sum();
    let mut left = total;
    for (m, v) in values.iter().enumerate() {
        if left <= residual * total {
            return m.max(1);
        }
        left -= v;
    }
    values.len()
}

/// Block rows of the scan whose products are made at once (then every block's rows are
/// walked over those columns).
const SCAN_WAVE: usize = 8;

/// The scan's minima of every frame (see [`RowMinima`]) from the centred positions `c` (one
/// row per frame) and their squared norms `sq`.
///
/// The products are symmetric bit for bit: each is one dot product of two rows, summed in
/// the same order whichever of the two is the left operand (a product of two numbers is the
/// same either way round), so only those of each block of rows with the frames from the
/// block on are made (half of all), by faer's GEMM; the columns below a block come from the
/// blocks above it. Blocks are made a wave of `SCAN_WAVE` at a time, in parallel; then each
/// block's rows walk on over the wave's columns, in parallel over blocks and in column
/// order within each row, so the result is the same for any number of threads.
///
/// A block's products are stored one column per frame after its first (the products of
/// that frame with the block's rows), so a block below reads each of its rows' products with
/// the block's frames as one contiguous run; its own columns are transposed a tile of
/// `SCAN_BLOCK` at a time so that each row walks along contiguous values too.
fn scan(c: &Mat<f32>, sq: &[f32], tvwin: usize) -> Vec<Vec<usize>> {
    use rayon::prelude::*;
    let n = sq.len();
    let blocks = n.div_ceil(SCAN_BLOCK);
    let span = |b: usize| (b * SCAN_BLOCK, SCAN_BLOCK.min(n - b * SCAN_BLOCK));
    let mut scans: Vec<Vec<RowMinima>> = (0..blocks)
        .map(|b| {
            let (first, len) = span(b);
            (first..first + len).map(|i| RowMinima::new(i, sq[i], tvwin)).collect()
        })
        .collect();
    let mut out: Vec<Vec<Vec<usize>>> = vec![Vec::new(); blocks];
    // Per block of a wave the products of its rows with frames first..n (column-major: column
    // j - first holds frame j's products with the block's rows), in buffers made once (each
    // product overwrites what is there).
    let mut grams: Vec<Mat<f32>> =
        (0..SCAN_WAVE.min(blocks)).map(|_| Mat::<f32>::zeros(SCAN_BLOCK.min(n), n)).collect();
    for wave in (0..blocks).step_by(SCAN_WAVE) {
        let wave_end = (wave + SCAN_WAVE).min(blocks);
        grams.par_iter_mut().zip(wave..wave_end).for_each(|(gram, b)| {
            let (first, len) = span(b);
            matmul(
                gram.as_mut().submatrix_mut(0, 0, len, n - first),
                Accum::Replace,
                c.as_ref().subrows(first, len),
                c.as_ref().subrows(first, n - first).transpose(),
                1.0f32,
                Par::Seq,
            );
        });
        let upper = &grams[..wave_end - wave];
        let done: Vec<Option<Vec<Vec<usize>>>> = scans
            .par_iter_mut()
            .enumerate()
            .skip(wave)
            .map(|(b, rows)| {
                let (first, len) = span(b);
                // The wave's blocks above this one: their rows are this block's columns, and
                // column `first - k_first + r` of their products is row r's run over them.
                for k in wave..wave_end.min(b) {
                    let (k_first, k_len) = span(k);
                    let g = &upper[k - wave];
                    for (r, row) in rows.iter_mut().enumerate() {
                        let products = &g.col_as_slice(first - k_first + r)[..k_len];
                        row.columns(k_first, &sq[k_first..k_first + k_len], products);
                    }
                }
                if b >= wave_end {
                    return None;
                }
                // This block's own products: every column from its first frame on, a tile
                // of columns at a time transposed into rows (row r's run at r * SCAN_BLOCK).
                let g = &upper[b - wave];
                let mut tile = vec![0.0f32; SCAN_BLOCK * len];
                for tile_first in (first..n).step_by(SCAN_BLOCK) {
                    let width = SCAN_BLOCK.min(n - tile_first);
                    for jj in 0..width {
                        let products = &g.col_as_slice(tile_first - first + jj)[..len];
                        for (r, &p) in products.iter().enumerate() {
                            tile[r * SCAN_BLOCK + jj] = p;
                        }
                    }
                    for (r, row) in rows.iter_mut().enumerate() {
                        let run = &tile[r * SCAN_BLOCK..r * SCAN_BLOCK + width];
                        row.columns(tile_first, &sq[tile_first..tile_first + width], run);
                    }
                }
                Some(std::mem::take(rows).into_iter().map(|row| row.finish(n)).collect())
            })
            .collect();
        for (b, d) in done.into_iter().enumerate() {
            if let Some(d) = d {
                out[wave + b] = d;
            }
        }
    }
    out.into_iter().flatten().collect()
}

/// `f32::total_cmp`'s order as integers (what `total_cmp` compares), so that many values
/// can be compared with a bound at once.
fn total_key(x: f32) -> i32 {
    let b = x.to_bits() as i32;
    b ^ ((((b >> 31) as u32) >> 1) as i32)
}

/// For each row `r` of a block of the scan (frame `first + r`, its products with every frame
/// in `gram`'s row `r`), the frames `j` (`|j - i| > tvwin`) where the distance
/// `|x_i|^2 + |x_j|^2 - 2 x_i.x_j` has a local minimum over `j`, the `SCAN_CANDIDATES`
/// smallest (ties: the lower frame): [`RowMinima`] over every column of `gram`.
#[cfg(test)]
fn scan_block(
    gram: &Mat<f32>,
    sq_rows: &[f32],
    sq: &[f32],
    first: usize,
    tvwin: usize,
) -> Vec<Vec<usize>> {
    let n = sq.len();
    let row_of = |r: usize| -> Vec<f32> { (0..n).map(|j| gram[(r, j)]).collect() };
    (0..sq_rows.len())
        .map(|r| {
            let mut row = RowMinima::new(first + r, sq_rows[r], tvwin);
            let products = row_of(r);
            // In runs of uneven lengths, as the scan's blocks and tiles cut them.
            let mut j = 0;
            for run in [1, SCAN_BLOCK, 7].into_iter().cycle() {
                if j >= n {
                    break;
                }
                let end = (j + run).min(n);
                row.columns(j, &sq[j..end], &products[j..end]);
                j = end;
            }
            row.finish(n)
        })
        .collect()
}

/// The scan of one frame `i`'s row over the columns `j = 0..n` in order, given in runs of
/// at most `SCAN_BLOCK` (from a block's own products or, for columns below the block, from
/// that column's block's products: the same bits, see [`scan`]): the row's last two
/// distances and its best minima so far. Each run's distances are first compared with the
/// worst kept minimum all at once, and only a run with one below it looked at further.
struct RowMinima {
    i: usize,
    sq_i: f32,
    tvwin: usize,
    /// The next column expected.
    next: usize,
    best: Vec<(f32, usize)>,
    /// The key of the worst kept minimum once the list is full (else above any key).
    worst: i32,
    /// The distances at `next - 2` and `next - 1` (infinite before the first column, so
    /// that frame 0 is a minimum on its left).
    before: f32,
    prev: f32,
}

impl RowMinima {
    fn new(i: usize, sq_i: f32, tvwin: usize) -> Self {
        RowMinima {
            i,
            sq_i,
            tvwin,
            next: 0,
            best: Vec::with_capacity(SCAN_CANDIDATES + 1),
            worst: i32::MAX,
            before: f32::INFINITY,
            prev: f32::INFINITY,
        }
    }

    /// Columns `first..first + sq.len()` (the next ones): `sq = |x_j|^2` and the products
    /// `x_i.x_j`. Frames `first - 1 ..` up to the run's second last are decided (each once
    /// the distance after it is known).
    fn columns(&mut self, first: usize, sq: &[f32], products: &[f32]) {
        debug_assert_eq!(first, self.next);
        let m = products.len();
        debug_assert!(m <= SCAN_BLOCK && sq.len() == m);
        if m == 0 {
            return;
        }
        // The run's distances after the two before it: e[t + 1] is frame first - 1 + t.
        let mut e = [0.0f32; SCAN_BLOCK + 2];
        e[0] = self.before;
        e[1] = self.prev;
        for ((o, &s), &p) in e[2..m + 2].iter_mut().zip(sq).zip(products) {
            *o = self.sq_i + s - 2.0 * p;
        }
        // Frame first - 1 (none before the first column) and the run's frames but its last.
        let from = usize::from(first == 0);
        let worst = self.worst;
        let any = e[from + 1..m + 1].iter().fold(false, |any, &v| any | (total_key(v) < worst));
        if any {
            for t in from..m {
                self.offer(first + t - 1, e[t + 1], e[t], e[t + 2]);
            }
        }
        // The run's last two distances (with one column, e[1] is the previous `prev`).
        (self.before, self.prev) = (e[m], e[m + 1]);
        self.next = first + m;
    }

    /// Frame `f` at distance `v` between distances `left` and `right` (infinite where there
    /// is none): kept when it is a local minimum among the best, outside the time window.
    fn offer(&mut self, f: usize, v: f32, left: f32, right: f32) {
        if total_key(v) >= self.worst || f.abs_diff(self.i) <= self.tvwin {
            return;
        }
        if !(v <= left && v <= right) {
            return;
        }
        // After every kept entry of the same distance: those have lower frames.
        let at = self.best.partition_point(|x| x.0.total_cmp(&v).is_le());
        self.best.insert(at, (v, f));
        self.best.truncate(SCAN_CANDIDATES);
        if self.best.len() == SCAN_CANDIDATES {
            self.worst = total_key(self.best[SCAN_CANDIDATES - 1].0);
        }
    }

    /// The row's minima, once all `n` columns have come: the last frame decided too.
    fn finish(mut self, n: usize) -> Vec<usize> {
        debug_assert_eq!(self.next, n);
        if n > 0 {
            self.offer(n - 1, self.prev, self.before, f32::INFINITY);
        }
        self.best.into_iter().map(|(_, j)| j).collect()
    }
}

/// The transitions of the clip (step 3 of the module docs), sorted by (from, to).
fn transitions(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
    tvwin: usize,
    cap: f64,
) -> Vec<Transition> {
    let n = motion.frames;
    let feats = features(motion);
    let (half, stride) = (window_half(motion.frame_time), window_stride(motion.frame_time));
    let w = Windows { features: &feats, clip_starts: &motion.clip_starts, total: n, half, stride };
    use rayon::prelude::*;
    // Each frame's step is its own (the median sorts them): made in parallel, the same list.
    let steps: Vec<f64> = (0..n.saturating_sub(1))
        .into_par_iter()
        .filter(|&f| clip_end(&motion.clip_starts, n, f) > f + 1)
        .map(|f| w.distance(f, f + 1))
        .filter(|d| d.is_finite())
        .collect();
    let step = median(steps).max(1e-12);
    let limit = cap * cap * step;
    // Per frame i, its transitions (sorted by partner). Frames in chunks, each chunk's one
    // after another with one cache of pose distances; the values do not depend on what the
    // cache holds, so the result is the same for any number of threads.
    let frame = |i: usize, partners: &[usize], cache: &mut PairCache| -> Vec<Transition> {
        let clip = |f: usize| clips::bounds(&motion.clip_starts, n, f);
        let inside = |f: usize, (start, end): Clip| f >= start && f < end;
        let ci = clip(i);
        // D_w(i, .) once per partner: the slides of nearby candidates cross the same
        // frames (about half the evaluations on the 11,717-frame library were repeats),
        // and the shifted pairs below are mostly frames a slide has crossed.
        let mut seen: FxHashMap<usize, f64> = FxHashMap::default();
        let mut d_i = |j: usize, cj: Clip, cache: &mut PairCache| {
            *seen
                .entry(j)
                .or_insert_with(|| w.distance_in(i, ci, j, cj, f64::INFINITY, Some(cache)))
        };
        let mut found: BTreeSet<usize> = BTreeSet::new();
        for &j0 in partners {
            // Slide j to the local minimum of D_w(i, .) inside its clip.
            let cj = clip(j0);
            let mut j = j0;
            let mut dj = d_i(j, cj, cache);
            loop {
                let mut moved = false;
                for cand in [j.wrapping_sub(1), j + 1] {
                    if inside(cand, cj) && cand.abs_diff(i) > tvwin {
                        let dc = d_i(cand, cj, cache);
                        if dc < dj {
                            j = cand;
                            dj = dc;
                            moved = true;
                            break;
                        }
                    }
                }
                if !moved {
                    break;
                }
            }
            if dj > limit || found.contains(&j) {
                continue;
            }
            // A local minimum in i too: only whether D_w(c, j) reaches dj matters, so
            // each sum stops once it does.
            let local_min_i = [i.wrapping_sub(1), i + 1]
                .iter()
                .filter(|&&c| inside(c, ci))
                .all(|&c| w.distance_in(c, ci, j, cj, dj, Some(&mut *cache)) >= dj);
            if local_min_i {
                found.insert(j);
            }
        }
        // Each local minimum, and the same pair with the partner shifted by up to
        // `STRETCH` frames: a cyclic clip's loops all last about one cycle, so without
        // these some lengths could only be met with many short segments; a shifted
        // landing skips or repeats a few hundredths of a second, is costed by its own
        // window distance, and is taken only when the length needs it.
        // With each its clip (that of the minimum it was shifted from).
        let shifted: BTreeSet<(usize, Clip)> = found
            .iter()
            .flat_map(|&j| {
                let cj = clip(j);
                (-(STRETCH as isize)..=STRETCH as isize)
                    .filter_map(move |d| j.checked_add_signed(d))
                    .filter(move |&j2| inside(j2, cj))
                    .map(move |j2| (j2, cj))
            })
            .collect();
        shifted
            .into_iter()
            .filter_map(|(j, cj)| {
                let minimum = found.contains(&j);
                let to = j + 1;
                // The landing stays inside j's clip.
                if to >= cj.1 {
                    return None;
                }
                if i.abs_diff(j) <= tvwin || (to < i && to + tvwin >= i) || to == i + 1 {
                    return None;
                }
                let ratio = (d_i(j, cj, cache) / step).sqrt();
                if !(ratio.is_finite() && (minimum || ratio * ratio * step <= limit)) {
                    return None;
                }
                let mut cost = ratio + s.penalty;
                if s.seed != 0 {
                    cost *= 1.0 + 0.5 * jitter(s.seed, i, to);
                }
                Some(Transition { from: i, to, ratio, cost })
            })
            .collect()
    };
    let partners = candidates(g, e, &feats, n, tvwin);
    let per_chunk: Vec<Vec<Transition>> = partners
        .par_chunks(SEARCH_CHUNK)
        .enumerate()
        .map(|(c, chunk)| {
            let first = c * SEARCH_CHUNK;
            let mut cache = PairCache::for_frames(first, chunk.len(), half);
            (first..).zip(chunk).flat_map(|(i, ps)| frame(i, ps, &mut cache)).collect()
        })
        .collect();
    per_chunk.into_iter().flatten().collect()
}

/// An arc between decision frames.
#[derive(Debug, Clone, Copy)]
struct Arc {
    from: usize,
    to: usize,
    /// Frames the arc adds (the frames after `from` up to and including `to`'s frame).
    len: usize,
    cost: f64,
    /// The landing frame of a transition (None: plain playback).
    landing: Option<usize>,
}

/// The decision graph: events (frames where a choice is made or a request is anchored) and
/// arcs between them. With a request, the last event is a virtual copy of the start frame
/// from which the path begins: its arcs play at least the dwell before the first transition.
struct Decisions {
    frames: Vec<usize>,
    /// Events that are frames of the clip (sorted); a virtual start follows them.
    real: usize,
    arcs: Vec<Arc>,
    out: Vec<Vec<usize>>,
}

/// The anchors of a request.
struct Request<'a> {
    start: usize,
    end: usize,
    via: &'a [usize],
}

fn decisions(
    motion: &Motion,
    trans: &[Transition],
    req: Option<&Request>,
    dwell: usize,
    last_hold: usize,
) -> Decisions {
    let n = motion.frames;
    let mut frames: Vec<usize> = trans.iter().map(|t| t.from).collect();
    let mut vias: BTreeSet<usize> = BTreeSet::new();
    if let Some(r) = req {
        frames.extend([r.start, r.end]);
        frames.extend(r.via.iter().copied());
        vias.extend(r.via.iter().copied());
    }
    frames.sort_unstable();
    frames.dedup();
    let real = frames.len();
    let index = |frames: &[usize], f: usize| frames[..real].binary_search(&f).ok();
    let same_clip = |a: usize, b: usize| {
        clip_start(&motion.clip_starts, a) == clip_start(&motion.clip_starts, b)
    };
    let mut arcs = Vec::new();
    // Playback to the next event of the same clip.
    for x in 0..real.saturating_sub(1) {
        let (f, next) = (frames[x], frames[x + 1]);
        if same_clip(f, next) {
            arcs.push(Arc { from: x, to: x + 1, len: next - f, cost: 0.0, landing: None });
        }
    }
    // The events an arc that reaches frame `b` may stop at while playing on from it: via
    // frames (and with `end_from = Some(m)`, the end when it is at or after `b + m`) before
    // `b + dwell`, then the first event at or after `b + dwell`, all inside b's clip; each
    // given to `stop` in that order.
    // The events that are via frames, and the end's (sorted indices into `frames`).
    let via_events: Vec<usize> = vias.iter().filter_map(|&f| index(&frames, f)).collect();
    let end_event = req.and_then(|r| index(&frames, r.end));
    let stops =
        |frames: &[usize], b: usize, end_from: Option<usize>, stop: &mut dyn FnMut(usize)| {
            let end = clip_end(&motion.clip_starts, n, b);
            let limit = (b + dwell).min(end);
            let (lo, hi) = (
                frames[..real].partition_point(|&f| f < b),
                frames[..real].partition_point(|&f| f < limit),
            );
            // The via events in [lo, hi) and the end's (once, if it is one of them too), in
            // order: what a scan of every event in the range for these would give.
            let from = via_events.partition_point(|&y| y < lo);
            let end_here = end_event
                .filter(|&y| end_from.is_some_and(|m| frames[y] >= b + m) && (lo..hi).contains(&y));
            let mut end_left = end_here;
            for &y in via_events[from..].iter().take_while(|&&y| y < hi) {
                if let Some(e) = end_left.filter(|&e| e <= y) {
                    if e < y {
                        stop(e);
                    }
                    end_left = None;
                }
                stop(y);
            }
            if let Some(e) = end_left {
                stop(e);
            }
            let first = frames[..real].partition_point(|&f| f < b + dwell);
            if first < real && frames[first] < end {
                stop(first);
            }
        };
    // Transitions: land, dwell, then stop at the next event. The last copied segment is at
    // least `last_hold` frames long (the end is no stop before `landing + last_hold`); with
    // `last_hold` the dwell, a dwell long like the others.
    for t in trans {
        let Some(x) = index(&frames, t.from) else { continue };
        stops(&frames, t.to, Some(last_hold), &mut |y| {
            let len = 1 + frames[y] - t.to;
            arcs.push(Arc { from: x, to: y, len, cost: t.cost, landing: Some(t.to) });
        });
    }
    // The virtual start: the first segment plays a dwell before any transition (or stops at
    // the end on the way: a request that needs no transition).
    if let Some(r) = req {
        let v = frames.len();
        let mut starts = Vec::new();
        stops(&frames, r.start, Some(0), &mut |y| starts.push(y));
        frames.push(r.start);
        for y in starts {
            if frames[y] == r.start {
                continue;
            }
            arcs.push(Arc { from: v, to: y, len: frames[y] - r.start, cost: 0.0, landing: None });
        }
    }
    let mut out = vec![Vec::new(); frames.len()];
    for (a, arc) in arcs.iter().enumerate() {
        out[arc.from].push(a);
    }
    Decisions { frames, real, arcs, out }
}

/// The largest strongly connected component of the decision graph (ties: the one holding the
/// lowest frame), as a membership mask.
fn largest_scc(d: &Decisions) -> Vec<bool> {
    let mut pg = petgraph::graph::DiGraph::<(), ()>::with_capacity(d.frames.len(), d.arcs.len());
    for _ in 0..d.frames.len() {
        pg.add_node(());
    }
    for arc in &d.arcs {
        pg.add_edge((arc.from as u32).into(), (arc.to as u32).into(), ());
    }
    let mut best: Option<Vec<usize>> = None;
    for mut comp in petgraph::algo::tarjan_scc(&pg)
        .into_iter()
        .map(|c| c.into_iter().map(|v| v.index()).collect::<Vec<_>>())
    {
        comp.sort_unstable();
        let better = match &best {
            None => true,
            Some(b) => comp.len() > b.len() || (comp.len() == b.len() && comp[0] < b[0]),
        };
        if better {
            best = Some(comp);
        }
    }
    let mut mask = vec![false; d.frames.len()];
    for v in best.unwrap_or_default() {
        mask[v] = true;
    }
    mask
}

/// Whether frame `f` can start a path into the component (`as_start`: playing forward from it
/// for at least the dwell reaches a component event of its clip), or end one (a component
/// event or landing of its clip comes at or before it).
fn playable(
    motion: &Motion,
    d: &Decisions,
    scc: &[bool],
    f: usize,
    as_start: bool,
    dwell: usize,
) -> bool {
    let (cs, ce) =
        (clip_start(&motion.clip_starts, f), clip_end(&motion.clip_starts, motion.frames, f));
    if as_start {
        // Playing forward from f for at least the dwell reaches a component event in its clip.
        d.frames.iter().enumerate().any(|(x, &g)| scc[x] && g >= f + dwell && g < ce)
    } else {
        // f is reached by playing forward from a component event or landing in its clip.
        d.frames.iter().enumerate().any(|(x, &g)| scc[x] && g <= f && g >= cs)
            || d.arcs.iter().any(|a| scc[a.from] && a.landing.is_some_and(|l| l <= f && l >= cs))
    }
}

/// The nearest playable frame to `f` (ties: the lower).
fn nearest_playable(
    motion: &Motion,
    d: &Decisions,
    scc: &[bool],
    f: usize,
    as_start: bool,
    dwell: usize,
) -> Option<usize> {
    let n = motion.frames;
    (0..n.max(1)).find_map(|delta| {
        [f.checked_sub(delta), f.checked_add(delta).filter(|&x| x < n)]
            .into_iter()
            .flatten()
            .find(|&x| playable(motion, d, scc, x, as_start, dwell))
    })
}

/// How far the threshold may be raised (a factor of the setting) so that the playable
/// component spans `MIN_SPAN` of the frames.
const MAX_RAISE: f64 = 2.5;
/// How far the threshold may be raised while a request cannot be met otherwise.
const MAX_RAISE_FOR_REQUEST: f64 = 5.0;
/// The threshold is raised in steps of this factor.
const RAISE_STEP: f64 = 1.25;
/// At most this many raises of the threshold at one dwell (1.25^8 > MAX_RAISE_FOR_REQUEST):
/// the factor bounds are relative to the setting, so at `--threshold 0` only this count ends
/// the raising (0 * 1.25 is 0 for ever).
const MAX_RAISES: usize = 8;
/// Requests at least this many times the clip's length visit the component's unplayed parts
/// (module docs, step 7).
const COVER_FROM: f64 = 2.0;
/// An unplayed stretch is visited when a frame of it is this far from every played frame,
/// seconds (the coverage figure's window).
const COVER_GAP_SECONDS: f64 = 0.25;
/// A visit may cost at most this many of the path's mean transition more.
const COVER_BUDGET: f64 = 1.0;
/// At most this many frames are visited for variety.
const MAX_COVER_VIAS: usize = 3;
/// The fraction of the frames the playable component should span (a dance that never
/// repeats a pose exactly needs a looser threshold than a walk).
const MIN_SPAN: f64 = 0.7;

/// Frames of the clip that the component's playback passes through: per clip, from its
/// earliest event or landing to its latest event.
fn span(motion: &Motion, d: &Decisions, scc: &[bool]) -> usize {
    component_ranges(motion, d, scc).iter().map(|&(a, b)| b + 1 - a).sum()
}

/// Per clip (in clip order) the frames `[first, last]` the component's playback passes
/// through: from its earliest event or landing to its latest event.
fn component_ranges(motion: &Motion, d: &Decisions, scc: &[bool]) -> Vec<(usize, usize)> {
    let mut lo: std::collections::BTreeMap<usize, (usize, usize)> = Default::default();
    let mut add = |f: usize, is_event: bool| {
        let c = clip_start(&motion.clip_starts, f);
        let e = lo.entry(c).or_insert((usize::MAX, 0));
        e.0 = e.0.min(f);
        if is_event {
            e.1 = e.1.max(f);
        }
    };
    for (&f, _) in d.frames[..d.real].iter().zip(scc).filter(|(_, &alive)| alive) {
        add(f, true);
    }
    for arc in &d.arcs {
        if let (true, Some(l)) = (scc[arc.from] && scc[arc.to], arc.landing) {
            add(l, false);
        }
    }
    lo.values().filter(|&&(a, b)| b >= a).copied().collect()
}

/// The component frame farthest from every played frame, with that distance in frames
/// (`usize::MAX` for a clip not played at all): per clip, frames `[first, last - dwell]` of
/// its component range, so that the frame can be both reached and left.
fn farthest_unplayed(
    motion: &Motion,
    ranges: &[(usize, usize)],
    played: &BTreeSet<usize>,
    dwell: usize,
) -> Option<(usize, usize)> {
    let mut best: Option<(usize, usize)> = None;
    for &(first, last) in ranges {
        let Some(last) = last.checked_sub(dwell).filter(|&l| l >= first) else { continue };
        let (cs, ce) = (
            clip_start(&motion.clip_starts, first),
            clip_end(&motion.clip_starts, motion.frames, first),
        );
        for f in first..=last {
            let before = played.range(cs..=f).next_back().map(|&p| f - p);
            let after = played.range(f..ce).next().map(|&p| p - f);
            let gap = match (before, after) {
                (None, None) => usize::MAX,
                (b, a) => b.unwrap_or(usize::MAX).min(a.unwrap_or(usize::MAX)),
            };
            if best.is_none_or(|(_, g)| gap > g) {
                best = Some((f, gap));
            }
        }
    }
    best
}

/// The motion-graph path (module docs). `s.min_frames` is the requested length.
pub fn plan(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
) -> Result<Path, SequenceError> {
    plan_within(g, e, motion, s, u128::MAX)
}

/// Bytes per state of the exact-length plan (step 6): its cost (f32) and the arc and stage
/// that reached it (u64).
const BYTES_PER_STATE: u128 = 12;

/// Bytes the planner holds besides the exact-length tables, an upper bound: the features and
/// poses of every frame, the candidate sets from the graph's edges and the scan, the
/// transitions, decision frames and arcs made from them, the cheapest-path tables, the scan's
/// per-thread rows and the transition search's per-thread caches. The exact-length tables
/// depend on the decision frames, which only the planner finds: [`plan_within`] checks them
/// against what is left of a budget.
pub fn peak_bytes(motion: &Motion, g: &Graph, threads: usize) -> u128 {
    let n = motion.frames as u128;
    let joints = &motion.skeleton.joints;
    let points = (joints.len() + joints.iter().filter(|j| j.end_site.is_some()).count()) as u128;
    // Features (6 values per point) and the poses they come from (3 per point, a Vec each).
    let features = n * (6 * points * 8 + 3 * points * 8 + 24);
    // Per candidate pair: a set entry, a transition, an arc and a decision frame at most.
    let per_frame =
        if motion.frames <= SCAN_LIMIT { SCAN_CANDIDATES } else { EMBEDDING_CANDIDATES };
    let pairs = g.neighbours.len() as u128 + n * per_frame as u128;
    let candidates = n * 48 + pairs * (32 + 32 + 48 + 16);
    let threads = threads.max(1) as u128;
    let scan = if motion.frames <= SCAN_LIMIT {
        // Positions, centred copy and the matrix of them (f32), |x|^2; a wave of row blocks'
        // products with the frames after them, and per frame its scan's state (its last two
        // distances, the worst key and a list of minima).
        let per_row = std::mem::size_of::<RowMinima>() + (SCAN_CANDIDATES + 1) * 16;
        n * (3 * 3 * points * 4 + 4 + per_row as u128)
            + SCAN_WAVE as u128 * SCAN_BLOCK as u128 * n * 4
    } else {
        threads * n * 16
    };
    // Per thread the transition search's cache of pose distances.
    let search =
        threads * PairCache::bytes(SEARCH_CHUNK, window_half(motion.frame_time), motion.frames);
    // The cheapest-path search over (stage, decision frame): best and predecessor per
    // state and the heap, for the request's via frames and the variety frames.
    let stages = 2 + MAX_COVER_VIAS as u128;
    let cheapest = stages * n * (16 + 16 + 32);
    features + candidates + scan + search + cheapest
}

/// [`plan`] with a memory budget for the exact-length tables: a request whose tables would
/// need more than `max_table_bytes` is refused before they are allocated.
pub fn plan_within(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
    max_table_bytes: u128,
) -> Result<Path, SequenceError> {
    plan_using(g, e, motion, s, max_table_bytes, transitions)
}

/// The signature of [`transitions`] (and of the baseline's copy).
type TransitionSearch =
    fn(&Graph, &Embedding, &Motion, &SequenceSettings, usize, f64) -> Vec<Transition>;

/// [`plan_within`] with the transition search given.
fn plan_using(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
    max_table_bytes: u128,
    transitions: TransitionSearch,
) -> Result<Path, SequenceError> {
    crate::check_inputs(g, e)?;
    if motion.frames != g.total_frames {
        return Err(SequenceError::MotionFrames { motion: motion.frames, graph: g.total_frames });
    }
    s.check()?;
    let n = motion.frames;
    // The request's frames must be frames of the embedded graph (with --keep-largest, of
    // the kept component), as in the other modes.
    crate::node_of(g, "start", s.start)?;
    crate::node_of(g, "end", s.end)?;
    for &v in &s.via {
        crate::node_of(g, "via", v)?;
    }
    if let Some(frames) = plain_playback(motion, s) {
        return Ok(Path {
            frames,
            waypoints: vec![s.start, s.end],
            cost: 0.0,
            jumps: 0,
            total_frames: n,
            notes: Vec::new(),
        });
    }
    search_and_route(g, e, motion, s, max_table_bytes, transitions)
}

/// The frames of a request that the source's own playback meets at no cost, which no path
/// with a transition can match: no length and no via frames asked, and the end the start or
/// after it in the same clip, with a positive penalty (every transition then costs at least
/// the penalty: `ratio + penalty`, scaled up by the jitter, and the ratio is not negative).
/// The cheapest path of the search is then always that playback (every request of this kind
/// can be met by it), so the transitions of the whole clip or library are not searched for.
fn plain_playback(motion: &Motion, s: &SequenceSettings) -> Option<Vec<usize>> {
    if s.min_frames.is_some() || !s.via.is_empty() {
        return None;
    }
    let same_clip =
        clip_start(&motion.clip_starts, s.start) == clip_start(&motion.clip_starts, s.end);
    let playable = s.start == s.end || (s.penalty > 0.0 && s.start < s.end && same_clip);
    playable.then(|| (s.start..=s.end).collect())
}

/// [`plan_using`] after its checks: the transitions, the threshold and dwell settled, the
/// route, the variety visits.
fn search_and_route(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
    max_table_bytes: u128,
    transitions: TransitionSearch,
) -> Result<Path, SequenceError> {
    let n = motion.frames;
    let tvwin = crate::forward_tvwin(g);
    // At least one frame is played between two transitions: `--dwell 0` (no dwell asked)
    // is one frame, as any dwell under half a frame is; a zero-frame segment is no segment.
    let dwell_frames = ((s.dwell / motion.frame_time).round() as usize).max(1);
    let all = transitions(g, e, motion, s, tvwin, s.threshold * MAX_RAISE_FOR_REQUEST);
    let mut notes = Vec::new();

    // The threshold: the setting, raised step by step until the largest strongly connected
    // component spans MIN_SPAN of the frames (up to MAX_RAISE times the setting). The
    // component is found without the request's anchors, so that it does not depend on it.
    let component_of = |threshold: f64, dwell: usize| {
        let trans: Vec<Transition> = all.iter().copied().filter(|t| t.ratio <= threshold).collect();
        let base = decisions(motion, &trans, None, dwell, dwell);
        let scc = largest_scc(&base);
        (trans, base, scc)
    };
    let mut span_threshold = s.threshold;
    // The component the threshold was settled with: the first attempt's (same threshold and
    // dwell), so it is not made again.
    let mut settled = None;
    let mut raises = 0;
    while span_threshold * RAISE_STEP <= s.threshold * MAX_RAISE + 1e-9 && raises < MAX_RAISES {
        raises += 1;
        let component = component_of(span_threshold, dwell_frames);
        if span(motion, &component.1, &component.2) as f64 >= MIN_SPAN * n as f64 {
            settled = Some(component);
            break;
        }
        span_threshold *= RAISE_STEP;
    }
    let settled = std::cell::RefCell::new(settled);
    // One attempt at a threshold and a dwell: the request as asked first; only when it cannot
    // be met are its frames moved into the component (a frame there can always be left and
    // reached again).
    // `extra` are variety frames (step 7), already playable, visited after the request's own.
    let attempt = |threshold: f64,
                   dwell: usize,
                   last_hold: usize,
                   end: usize,
                   extra: &[usize]|
     -> Result<_, SequenceError> {
        let reuse = threshold == span_threshold && dwell == dwell_frames;
        let (trans, base, scc) = reuse
            .then(|| settled.borrow_mut().take())
            .flatten()
            .unwrap_or_else(|| component_of(threshold, dwell));
        // Without any cycle of transitions the request can still be plain playback.
        let no_cycle = !scc.iter().any(|&x| x);
        let keep: BTreeSet<usize> =
            (0..base.real).filter(|&x| scc[x]).map(|x| base.frames[x]).collect();
        let trans: Vec<Transition> = trans.into_iter().filter(|t| keep.contains(&t.from)).collect();
        let route_for = |start: usize, end: usize, via: &[usize]| {
            let req = Request { start, end, via };
            let d = decisions(motion, &trans, Some(&req), dwell, last_hold);
            let arcs = route(&d, &req, s.min_frames, max_table_bytes)?;
            Ok::<_, SequenceError>(arcs.map(|arcs| (d, arcs)))
        };
        let asked: Vec<usize> = s.via.iter().chain(extra).copied().collect();
        if let Some((d, arcs)) = route_for(s.start, end, &asked)? {
            return Ok(Some((d, arcs, s.start, end, asked, Vec::new(), base, scc)));
        }
        if no_cycle {
            return Ok(None);
        }
        let mut moves = Vec::new();
        let mut place = |what: &'static str, f: usize, as_start: bool| -> Option<usize> {
            if playable(motion, &base, &scc, f, as_start, dwell) {
                return Some(f);
            }
            let moved = nearest_playable(motion, &base, &scc, f, as_start, dwell)?;
            moves.push(format!(
                "{what} frame {f} is outside the playable component (playback from it never \
                 returns, or never reaches it); moved to frame {moved}"
            ));
            Some(moved)
        };
        let (Some(start), Some(end)) = (place("start", s.start, true), place("end", end, false))
        else {
            return Ok(None);
        };
        let mut via = Vec::new();
        for &v in &s.via {
            // A via frame is both reached and left.
            match place("via", v, false).and_then(|a| place("via", a, true)) {
                Some(a) => via.push(a),
                None => return Ok(None),
            }
        }
        via.extend(extra);
        if moves.is_empty() {
            return Ok(None);
        }
        Ok(route_for(start, end, &via)?
            .map(|(d, arcs)| (d, arcs, start, end, via, moves, base, scc)))
    };
    // The dwell: the setting; then the last segment may be shorter (an end close to a clip's
    // start, which no landing a whole dwell before it can reach), three quarters, half, a
    // quarter of the dwell; then the end moved later by at most a quarter dwell so that the
    // last segment plays that long after a landing before it; then any length: a cut a few
    // frames before the end is the most visible of all, so it is the last resort; then the
    // dwell halved, down to none. At each level the threshold is raised (up to
    // MAX_RAISE_FOR_REQUEST times the setting) before the next: a looser transition is less
    // visible than a cut every few frames. A level is (dwell, last hold, end).
    let quarter = dwell_frames / 4;
    let mut levels: Vec<(usize, usize, usize)> =
        [4, 3, 2, 1].iter().map(|&q| (dwell_frames, dwell_frames * q / 4, s.end)).collect();
    levels.extend(moved_ends(motion, &all, s.end, quarter).map(|e| (dwell_frames, quarter, e)));
    levels.push((dwell_frames, 0, s.end));
    levels.dedup();
    let mut dw = dwell_frames;
    while dw > 0 {
        dw /= 2;
        levels.push((dw, 0, s.end));
    }
    let mut result = None;
    'levels: for (dwell, last_hold, end) in levels {
        let mut threshold = span_threshold;
        for raise in 0..=MAX_RAISES {
            if let Some(found) = attempt(threshold, dwell, last_hold, end, &[])? {
                result = Some((found, threshold, dwell, last_hold, end));
                break 'levels;
            }
            if threshold * RAISE_STEP > s.threshold * MAX_RAISE_FOR_REQUEST + 1e-9
                || raise == MAX_RAISES
            {
                break;
            }
            threshold *= RAISE_STEP;
        }
    }
    let Some((mut found, threshold, dwell, last_hold, asked_end)) = result else {
        let threshold = s.threshold * MAX_RAISE_FOR_REQUEST;
        let (_, _, scc) = component_of(threshold, 0);
        return Err(if !scc.iter().any(|&x| x) {
            SequenceError::NoTransitions { threshold }
        } else {
            match s.min_frames {
                None => SequenceError::ForwardUnreachable { from: s.start, to: s.end },
                Some(wanted) => {
                    SequenceError::LengthUnreachable { wanted, from: s.start, to: s.end }
                }
            }
        });
    };
    // Variety (step 7): visit the component's farthest unplayed frame while it is worth it.
    let cover = s.min_frames.is_some_and(|w| w as f64 >= COVER_FROM * n as f64);
    let gap_frames = (COVER_GAP_SECONDS / motion.frame_time).round() as usize;
    // What a visit may add: COVER_BUDGET of the path's own mean transition, so that a path of
    // near-perfect transitions is not traded for one bad one.
    let budget = |d: &Decisions, arcs: &[usize]| {
        let costs: Vec<f64> = arcs
            .iter()
            .map(|&a| d.arcs[a])
            .filter(|a| a.landing.is_some())
            .map(|a| a.cost)
            .collect();
        COVER_BUDGET * costs.iter().sum::<f64>() / costs.len().max(1) as f64
    };
    let mut extra = Vec::new();
    while cover && extra.len() < MAX_COVER_VIAS {
        let (d, arcs, start, .., base, scc) = &found;
        let (frames, cost) = path_frames(d, arcs, *start);
        let played: BTreeSet<usize> = frames.into_iter().collect();
        let ranges = component_ranges(motion, base, scc);
        let Some((f, gap)) = farthest_unplayed(motion, &ranges, &played, dwell) else { break };
        if gap < gap_frames.max(1) {
            break;
        }
        extra.push(f);
        // A visit that cannot be planned (or would exceed the state limit) is skipped.
        match attempt(threshold, dwell, last_hold, asked_end, &extra) {
            Ok(Some(next)) if path_frames(&next.0, &next.1, next.2).1 <= cost + budget(d, arcs) => {
                found = next;
            }
            _ => {
                extra.pop();
                break;
            }
        }
    }
    let (d, arcs_of_path, start, end, via, moves, base, scc) = found;
    if asked_end != s.end {
        notes.push(format!(
            "end frame {} moved to {asked_end} so that the last copied segment plays at least \
             {quarter} frames after its transition (none the request can take lands that long \
             before frame {})",
            s.end, s.end
        ));
    }
    notes.extend(moves);
    if !extra.is_empty() {
        notes.push(format!(
            "the path also visits frame(s) {} so that a long output plays more of the source",
            extra.iter().map(usize::to_string).collect::<Vec<_>>().join(", ")
        ));
    }
    let component = span(motion, &base, &scc);
    if threshold > s.threshold {
        notes.push(format!(
            "threshold raised from {} to {threshold:.3} source steps (the playable component \
             spans {:.0}% of the frames)",
            s.threshold,
            100.0 * component as f64 / n as f64
        ));
    }
    if dwell < dwell_frames {
        notes.push(format!(
            "dwell between transitions shortened from {dwell_frames} to {dwell} frames to meet \
             the request"
        ));
    }
    let (frames, cost) = path_frames(&d, &arcs_of_path, start);
    // The last copied run: the frames after the path's last jump.
    let last_run = 1 + frames
        .windows(2)
        .rev()
        .take_while(|w| w[0] + 1 == w[1] && motion.clip_starts.binary_search(&w[1]).is_err())
        .count();
    if last_run < frames.len() && last_run <= dwell && last_hold < dwell && asked_end == s.end {
        notes.push(format!(
            "the last copied segment plays {last_run} frames, less than the dwell ({dwell} \
             frames): no transition the request can take lands a dwell before the end frame \
             {end}"
        ));
    }
    let mut waypoints = vec![start];
    waypoints.extend(&via);
    waypoints.push(end);
    Ok(Path {
        jumps: crate::count_jumps(&frames, &motion.clip_starts),
        frames,
        waypoints,
        cost,
        total_frames: n,
        notes,
    })
}

/// Ends for a request whose end no landing precedes by `hold` frames: each landing `l` of a
/// transition at or before `end` in its clip, but fewer than `hold` frames before it, gives the
/// end `l + hold` (inside the clip, at most `hold` frames after `end`); the nearest three, in
/// order.
fn moved_ends(
    motion: &Motion,
    trans: &[Transition],
    end: usize,
    hold: usize,
) -> impl Iterator<Item = usize> {
    let (first, last) = clips::bounds(&motion.clip_starts, motion.frames, end);
    let ends: BTreeSet<usize> = trans
        .iter()
        .map(|t| t.to)
        .filter(|&l| l >= first && l <= end && l + hold > end && l + hold < last)
        .map(|l| l + hold)
        .collect();
    ends.into_iter().take(3)
}

/// The frames a path of `arcs` over `d` plays from `start`, and its cost.
fn path_frames(d: &Decisions, arcs: &[usize], start: usize) -> (Vec<usize>, f64) {
    let mut frames = vec![start];
    let mut cost = 0.0;
    for &a in arcs {
        let arc = d.arcs[a];
        let from_f = d.frames[arc.from];
        let to_f = d.frames[arc.to];
        match arc.landing {
            None => frames.extend(from_f + 1..=to_f),
            Some(l) => frames.extend(l..=to_f),
        }
        cost += arc.cost;
    }
    (frames, cost)
}

/// The arcs of the best path for the request over `d` (None: no such path).
fn route(
    d: &Decisions,
    req: &Request,
    wanted: Option<usize>,
    max_table_bytes: u128,
) -> Result<Option<Vec<usize>>, SequenceError> {
    let index = |f: usize| d.frames[..d.real].binary_search(&f).ok();
    let (Some(x_end), true) = (index(req.end), d.frames.len() > d.real) else {
        return Err(SequenceError::BadGraph("a request anchor is not a decision frame".into()));
    };
    let x0 = d.frames.len() - 1;
    let via_x: Vec<usize> = req.via.iter().filter_map(|&f| index(f)).collect();
    let stages = via_x.len() + 1;
    // The stage after arriving at event x in stage k.
    let advance = |k: usize, x: usize| if k < via_x.len() && via_x[k] == x { k + 1 } else { k };
    let target = (stages - 1, x_end);
    match wanted {
        None if req.start == req.end && via_x.is_empty() => Ok(Some(Vec::new())),
        None => Ok(cheapest(d, stages, (0, x0), target, &advance)),
        Some(wanted) => {
            let lo = ((wanted as f64) * (1.0 - LENGTH_TOLERANCE)).ceil().max(1.0) as usize;
            let hi = (((wanted as f64) * (1.0 + LENGTH_TOLERANCE)).floor() as usize).max(lo);
            let states = stages as u128 * d.frames.len() as u128 * (hi as u128 + 1);
            if states > MAX_STATES {
                return Err(SequenceError::TooManyStates { wanted, events: d.frames.len() });
            }
            let need = states * BYTES_PER_STATE;
            if need > max_table_bytes {
                return Err(SequenceError::PlanMemory {
                    wanted,
                    events: d.frames.len(),
                    need,
                    budget: max_table_bytes,
                });
            }
            Ok(exact_length(d, stages, (0, x0), target, &advance, wanted, lo, hi))
        }
    }
}

/// Cheapest path (ties: fewer frames, then lower event) by Dijkstra over (stage, event).
fn cheapest(
    d: &Decisions,
    stages: usize,
    from: (usize, usize),
    to: (usize, usize),
    advance: &dyn Fn(usize, usize) -> usize,
) -> Option<Vec<usize>> {
    use std::cmp::Reverse;
    use std::collections::BinaryHeap;
    let m = d.frames.len();
    let id = |k: usize, x: usize| k * m + x;
    let mut best = vec![(f64::INFINITY, usize::MAX); stages * m];
    // Per state the arc that reached it and the state it came from.
    let mut pred = vec![(usize::MAX, usize::MAX); stages * m];
    let mut heap = BinaryHeap::new();
    #[derive(PartialEq)]
    struct Key(f64, usize, usize);
    impl Eq for Key {}
    impl PartialOrd for Key {
        fn partial_cmp(&self, o: &Self) -> Option<std::cmp::Ordering> {
            Some(self.cmp(o))
        }
    }
    impl Ord for Key {
        fn cmp(&self, o: &Self) -> std::cmp::Ordering {
            self.0.total_cmp(&o.0).then(self.1.cmp(&o.1)).then(self.2.cmp(&o.2))
        }
    }
    best[id(from.0, from.1)] = (0.0, 1);
    heap.push(Reverse(Key(0.0, 1, id(from.0, from.1))));
    while let Some(Reverse(Key(c, len, u))) = heap.pop() {
        if (c, len) != best[u] {
            continue;
        }
        if u == id(to.0, to.1) {
            break;
        }
        let (k, x) = (u / m, u % m);
        for &a in &d.out[x] {
            let arc = d.arcs[a];
            let v = id(advance(k, arc.to), arc.to);
            let cand = (c + arc.cost, len + arc.len);
            if cand.0 < best[v].0 || (cand.0 == best[v].0 && cand.1 < best[v].1) {
                best[v] = cand;
                pred[v] = (a, u);
                heap.push(Reverse(Key(cand.0, cand.1, v)));
            }
        }
    }
    let goal = id(to.0, to.1);
    if best[goal].0.is_infinite() {
        return None;
    }
    let mut arcs = Vec::new();
    let mut at = goal;
    while at != id(from.0, from.1) {
        let (a, prev) = pred[at];
        arcs.push(a);
        at = prev;
    }
    arcs.reverse();
    Some(arcs)
}

/// Cheapest path of `lo..=hi` frames (ties: nearer `wanted`, then shorter), by dynamic
/// programming over the number of frames.
#[allow(clippy::too_many_arguments)]
fn exact_length(
    d: &Decisions,
    stages: usize,
    from: (usize, usize),
    to: (usize, usize),
    advance: &dyn Fn(usize, usize) -> usize,
    wanted: usize,
    lo: usize,
    hi: usize,
) -> Option<Vec<usize>> {
    let m = d.frames.len();
    let layer = stages * m;
    let id = |len: usize, k: usize, x: usize| len * layer + k * m + x;
    let mut cost = vec![f32::INFINITY; (hi + 1) * layer];
    // Per state the arc that reached it (low 32 bits) and the stage it came from.
    let mut pred = vec![u64::MAX; (hi + 1) * layer];
    cost[id(1, from.0, from.1)] = 0.0;
    for len in 1..=hi {
        for k in 0..stages {
            for x in 0..m {
                let c = cost[id(len, k, x)];
                if !c.is_finite() {
                    continue;
                }
                for &a in &d.out[x] {
                    let arc = d.arcs[a];
                    let l2 = len + arc.len;
                    if l2 > hi {
                        continue;
                    }
                    let v = id(l2, advance(k, arc.to), arc.to);
                    let c2 = c + arc.cost as f32;
                    if c2 < cost[v] {
                        cost[v] = c2;
                        pred[v] = a as u64 | (k as u64) << 32;
                    }
                }
            }
        }
    }
    let mut best: Option<(f32, usize, usize)> = None;
    for len in lo..=hi {
        let c = cost[id(len, to.0, to.1)];
        if !c.is_finite() {
            continue;
        }
        let key = (c, len.abs_diff(wanted), len);
        if best.is_none_or(|b| key.0 < b.0 || (key.0 == b.0 && (key.1, key.2) < (b.1, b.2))) {
            best = Some(key);
        }
    }
    let (_, _, mut len) = best?;
    let (mut k, mut x) = to;
    let mut arcs = Vec::new();
    while (len, k, x) != (1, from.0, from.1) {
        let p = pred[id(len, k, x)];
        let a = (p & u64::from(u32::MAX)) as usize;
        let arc = d.arcs[a];
        arcs.push(a);
        len -= arc.len;
        k = (p >> 32) as usize;
        x = arc.from;
    }
    arcs.reverse();
    Some(arcs)
}

#[cfg(any(test, feature = "bench-baseline"))]
#[path = "motion_graph_baseline.rs"]
mod baseline;

/// The planner with its transition search as before issue 12's changes, for
/// `benches/planner.rs` to time against [`plan`] in the same run. Not part of the API.
#[cfg(feature = "bench-baseline")]
#[doc(hidden)]
pub fn plan_baseline(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
) -> Result<Path, SequenceError> {
    plan_using(g, e, motion, s, u128::MAX, baseline::transitions)
}

#[cfg(test)]
#[path = "motion_graph_tests.rs"]
mod tests;
