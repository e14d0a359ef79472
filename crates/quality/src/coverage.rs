//! Coverage (METHOD section 9, GANimator / GenMM's coverage): which of the reference's short
//! windows some window of the output reproduces.
//!
//! - A window is `W = round(0.25 s / dt)` consecutive frames, `dt` the REFERENCE's frame time
//!   (30 frames at 120 Hz), at least 1 and at most the output's length and the reference's
//!   longest clip. Reference windows start at every frame and never straddle a boundary of the
//!   reference's clips; output windows start at every frame (the output is one clip).
//! - Two frames are `mean over the rotating joints of 2 acos(|q1 . q2|)` apart (radians):
//!   every joint with a rotation channel that moves somewhere in the reference, except the
//!   root, whose rotation is the global orientation (a walk turned to face another way is the
//!   same motion).
//! - Two windows are the mean of their frame distances at offsets `0, s, 2s, .. < W`, with
//!   the temporal stride `s = max(1, round((1/30 s) / dt))` (4 at 120 Hz, so 8 of the 30 frames;
//!   poses change little in 1/30 s).
//! - A reference window is covered when its distance to SOME output window is at most
//!   [`COVERAGE_THRESHOLD`]; coverage is the covered fraction.
//!
//! The search is all windows against all windows. Along each diagonal (output start minus
//! reference start fixed) the window distances are differences of strided prefix sums of the
//! frame distances, so every frame pair is evaluated once; diagonals run in parallel, in blocks
//! of reference windows, and a block whose windows are all covered already is skipped (the
//! result does not depend on the order: covering is a pure predicate of each window pair).
//! Frame distances are evaluated in f32 with a polynomial arccosine (error below 7e-5 rad per
//! joint), in a layout the compiler vectorises.

use rayon::prelude::*;
use reseq_artifacts::Motion;
use std::sync::atomic::{AtomicBool, Ordering};

/// The coverage threshold: mean per-joint rotation angle, radians (0.1 rad = 5.7 degrees).
///
/// Chosen on the cgspeed walk 16_15 (lead-in dropped: 467 frames at 120 Hz; 16 of its 42
/// rotating joints move; gait cycle 141 frames = 1.18 s), measured by the test
/// `coverage_threshold_separates_half_a_gait_cycle_on_16_15` (min / median / max over its
/// windows of the distance to the window so many frames later):
/// - half a cycle on (70 frames, the other leg leading): 0.200 / 0.219 / 0.243, so a copy
///   shifted by half a period is never counted (a factor 2 of margin);
/// - a whole cycle on (141 frames, the same step again): 0.034 / 0.043 / 0.059, so the walk's
///   cycles cover each other, as a repeated step should;
/// - 10 frames on (1/12 s): 0.059 / 0.074 / 0.095, counted; 20 frames on: 0.105 / 0.133 /
///   0.160, not: the tolerance in time is about a third of the 0.25 s window;
/// - the window itself: 0 up to f32 rounding (below 1e-3), so a clip scored against itself
///   covers exactly 1.0.
///
/// Without dropping the joints that never move (see `rotating_joints`) every figure above
/// would be 16/42 as large and the threshold would mean something else on each skeleton.
pub const COVERAGE_THRESHOLD: f64 = 0.1;

/// Coverage window length, seconds.
pub const COVERAGE_WINDOW_SECONDS: f64 = 0.25;

/// Temporal stride inside a window, seconds.
const STRIDE_SECONDS: f64 = 1.0 / 30.0;

/// Reference windows per block of a diagonal (the unit of work and of skipping).
const BLOCK: usize = 256;

/// Consecutive diagonals per parallel task.
const DIAGONALS: usize = 32;

/// Joints per group of the packed layout.
const LANES: usize = 8;

/// The window length and stride, in frames, of coverage against `reference`.
pub(crate) fn window(reference: &Motion, output_frames: usize) -> (usize, usize) {
    let dt = reference.frame_time;
    let longest = crate::clip_ranges(reference).iter().map(|&(s, e)| e - s).max().unwrap_or(0);
    let w = ((COVERAGE_WINDOW_SECONDS / dt).round() as usize).min(longest.min(output_frames));
    let s = ((STRIDE_SECONDS / dt).round() as usize).max(1);
    (w.max(1), s)
}

/// Each frame's rotations of `joints`, in groups of [`LANES`] joints laid out as
/// `[w x LANES, x x LANES, y x LANES, z x LANES]`, padded with identities (which add 0),
/// in f32.
fn pack(motion: &Motion, joints: &[usize]) -> Vec<f32> {
    let groups = joints.len().div_ceil(LANES);
    let mut out = Vec::with_capacity(motion.frames * groups * 4 * LANES);
    for f in 0..motion.frames {
        for g in 0..groups {
            for c in 0..4 {
                for l in 0..LANES {
                    let v = match joints.get(g * LANES + l) {
                        Some(&k) => motion.rotation(f, k)[c],
                        None => reseq_artifacts::quat::IDENTITY[c],
                    };
                    // Components below 1e-12 are 0: a product of two would be subnormal in
                    // f32, which is 0 to this precision and very slow.
                    out.push(if v.abs() < 1e-12 { 0.0 } else { v as f32 });
                }
            }
        }
    }
    out
}

/// Abramowitz & Stegun 4.4.45: `acos(x) = sqrt(1 - x) (a0 + a1 x + a2 x^2 + a3 x^3)` on
/// [0, 1], |error| <= 6.7e-5 rad (5.4e-5 measured in f32 on a 1e-6 grid): 0.07% of the
/// threshold, and exactly 0 at 1.
const ACOS: [f64; 4] = [1.570_728_8, -0.212_114_4, 0.074_261_0, -0.018_729_3];

/// `acos(x)` for `x` in [0, 1], in f32.
#[inline(always)]
pub(crate) fn acos01(x: f32) -> f32 {
    let p = ((ACOS[3] as f32 * x + ACOS[2] as f32) * x + ACOS[1] as f32) * x + ACOS[0] as f32;
    (1.0 - x).sqrt() * p
}

/// Sum over the joints of `acos(|q1 . q2|)` (half the rotation angle) of two packed frames.
#[inline]
fn pair(r: &[f32], o: &[f32]) -> f32 {
    let mut acc = [0.0f32; LANES];
    for (rg, og) in r.chunks_exact(4 * LANES).zip(o.chunks_exact(4 * LANES)) {
        for l in 0..LANES {
            let d = rg[l] * og[l]
                + rg[LANES + l] * og[LANES + l]
                + rg[2 * LANES + l] * og[2 * LANES + l]
                + rg[3 * LANES + l] * og[3 * LANES + l];
            acc[l] += acos01(d.abs().min(1.0));
        }
    }
    acc.iter().sum()
}

/// The fraction of the reference's windows within [`COVERAGE_THRESHOLD`] of some output
/// window. `joints` are the rotating non-root joints (shared by both skeletons).
pub(crate) fn coverage(output: &Motion, reference: &Motion, joints: &[usize]) -> f64 {
    let (w, s) = window(reference, output.frames);
    let n_r = reference.frames;
    let n_o = output.frames;
    let mut valid = vec![false; n_r];
    for (start, end) in crate::clip_ranges(reference) {
        if end - start >= w {
            valid[start..=end - w].iter_mut().for_each(|v| *v = true);
        }
    }
    let total = valid.iter().filter(|&&v| v).count();
    if total == 0 {
        return 0.0;
    }
    if joints.is_empty() {
        // Nothing rotates: every window is 0 from every other.
        return 1.0;
    }
    let m = (w - 1) / s + 1;
    let last = (m - 1) * s;
    // Covered when sum over the m frames of (sum over joints of acos) <= threshold * J * m / 2.
    let limit = COVERAGE_THRESHOLD * joints.len() as f64 * m as f64 / 2.0;
    let stride = joints.len().div_ceil(LANES) * 4 * LANES;
    let r = pack(reference, joints);
    let o = pack(output, joints);
    let covered: Vec<AtomicBool> = (0..n_r).map(|_| AtomicBool::new(false)).collect();

    // Diagonal delta = output start - reference start, from -(n_r - w) to n_o - w. Work is
    // tiled: a task takes DIAGONALS consecutive diagonals and walks the reference in blocks,
    // so the frames one tile reads (BLOCK + w reference rows, BLOCK + w + DIAGONALS output
    // rows) stay in cache.
    let lowest = -((n_r - w) as isize);
    let count = (n_r - w) + (n_o - w) + 1;
    let last_start = n_r - w;
    let block = |prefix: &mut Vec<f64>, b0: usize, b1: usize, delta: isize| {
        let open = (b0..b1).any(|a| valid[a] && !covered[a].load(Ordering::Relaxed));
        if !open {
            return;
        }
        // Frame distances d[i] for i in b0 .. b1 - 1 + last, as strided prefix sums.
        prefix.clear();
        for j in 0..b1 - b0 + last {
            let i = b0 + j;
            let oi = (i as isize + delta) as usize;
            let d = pair(&r[i * stride..(i + 1) * stride], &o[oi * stride..(oi + 1) * stride]);
            let before = if j >= s { prefix[j - s] } else { 0.0 };
            prefix.push(before + f64::from(d));
        }
        for a in b0..b1 {
            if !valid[a] || covered[a].load(Ordering::Relaxed) {
                continue;
            }
            let j = a - b0;
            let sum = prefix[j + last] - if j >= s { prefix[j - s] } else { 0.0 };
            if sum <= limit {
                covered[a].store(true, Ordering::Relaxed);
            }
        }
    };
    (0..count.div_ceil(DIAGONALS)).into_par_iter().for_each_init(
        Vec::<f64>::new,
        |prefix, task| {
            let diagonals = task * DIAGONALS..((task + 1) * DIAGONALS).min(count);
            for b0 in (0..=last_start).step_by(BLOCK) {
                let b1 = (b0 + BLOCK).min(last_start + 1);
                for index in diagonals.clone() {
                    let delta = lowest + index as isize;
                    // Reference starts a with 0 <= a + delta <= n_o - w, inside this block.
                    let lo = ((-delta).max(0) as usize).max(b0);
                    let hi = ((n_o - w) as isize - delta).min(b1 as isize - 1);
                    if hi >= lo as isize {
                        block(prefix, lo, hi as usize + 1, delta);
                    }
                }
            }
        },
    );
    let hit = covered.iter().zip(&valid).filter(|(c, &v)| v && c.load(Ordering::Relaxed)).count();
    hit as f64 / total as f64
}

/// The distance (mean per-joint rotation angle, radians) between the reference window at `a`
/// and the output window at `b`, computed directly in f64: the definition the fast search
/// implements, for tests and measurements.
#[cfg(test)]
pub(crate) fn window_distance(
    output: &Motion,
    b: usize,
    reference: &Motion,
    a: usize,
    joints: &[usize],
) -> f64 {
    let (w, s) = window(reference, output.frames);
    let offsets: Vec<usize> = (0..w).step_by(s).collect();
    let mut total = 0.0;
    for &k in &offsets {
        for &j in joints {
            let c =
                reseq_artifacts::quat::dot(reference.rotation(a + k, j), output.rotation(b + k, j));
            total += 2.0 * c.abs().min(1.0).acos();
        }
    }
    total / (offsets.len() * joints.len()) as f64
}
