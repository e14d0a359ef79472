//! The planner's transition search as it was before the window distances were computed four
//! frame pairs at a time (issue 12), kept verbatim as the baseline that the tests compare the
//! new code with bit for bit and that `benches/planner.rs` times it against. (Its scan is in
//! the positions themselves; the new one in their leading principal axes gives the same
//! candidates on the tests' clip, not on every library.)

use super::{
    clip_end, clip_start, features, median, Features, Transition, EMBEDDING_CANDIDATES,
    SAMPLE_SECONDS, SCAN_CANDIDATES, SCAN_LIMIT, STRETCH, WINDOW_SECONDS,
};
use super::{jitter, Windows};
use crate::SequenceSettings;
use faer::linalg::matmul::matmul;
use faer::{Accum, Mat, Par};
use reseq_artifacts::{Embedding, Graph, Motion};
use std::collections::BTreeSet;

/// Rows of the scan's Gram products per block, as then.
const SCAN_BLOCK: usize = 64;

/// The pose-and-velocity distance of frames `a` and `b`, one sequential sum.
fn pose_distance(f: &Features, a: usize, b: usize) -> f64 {
    f.row(a).iter().zip(f.row(b)).map(|(x, y)| (x - y) * (x - y)).sum()
}

/// `D_w(i, j)` as [`Windows::distance`] computed it: one frame pair at a time.
pub(super) fn distance(w: &Windows, i: usize, j: usize) -> f64 {
    let (si, ei) = (clip_start(w.clip_starts, i), clip_end(w.clip_starts, w.total, i));
    let (sj, ej) = (clip_start(w.clip_starts, j), clip_end(w.clip_starts, w.total, j));
    let (mut sum, mut count, mut slots) = (0.0, 0usize, 0usize);
    let half = w.half as isize;
    let mut t = -half;
    while t <= half {
        let (a, b) = (i as isize + t, j as isize + t);
        if a >= si as isize && a < ei as isize && b >= sj as isize && b < ej as isize {
            sum += pose_distance(w.features, a as usize, b as usize);
            count += 1;
        }
        slots += 1;
        t += w.stride as isize;
    }
    // At least half the window inside both clips: a window cut to a frame or two near a
    // clip's end says nothing about how the motion goes on.
    if 2 * count <= slots {
        f64::INFINITY
    } else {
        sum / count as f64
    }
}

/// Candidate partners of each frame (sorted, unique), from the manifold and the poses:
/// every graph node's non-trivial graph neighbours; and, for up to `SCAN_LIMIT` frames, the
/// `SCAN_CANDIDATES` best local minima over `j` of the single-frame pose distance (positions
/// only, in single precision: it only proposes), or above that many frames the
/// `EMBEDDING_CANDIDATES` nearest nodes in the embedding.
pub(super) fn candidates(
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
        let joints = feats.dim / 6;
        let pos: Vec<f32> = (0..n)
            .flat_map(|f| {
                let r = feats.row(f);
                (0..joints).flat_map(move |k| (0..3).map(move |c| r[6 * k + c] as f32))
            })
            .collect();
        let d3 = 3 * joints;
        // Centred per coordinate (distances unchanged, the single-precision Gram products
        // then lose less), |x|^2 per frame, and the products by faer's GEMM in row blocks.
        let mut centred = pos.clone();
        for k in 0..d3 {
            let m = (0..n).map(|f| f64::from(pos[f * d3 + k])).sum::<f64>() / n as f64;
            for f in 0..n {
                centred[f * d3 + k] = (f64::from(pos[f * d3 + k]) - m) as f32;
            }
        }
        let sq: Vec<f32> =
            (0..n).map(|f| centred[f * d3..(f + 1) * d3].iter().map(|x| x * x).sum()).collect();
        let c = Mat::from_fn(n, d3, |f, k| centred[f * d3 + k]);
        (0..n.div_ceil(SCAN_BLOCK))
            .into_par_iter()
            .flat_map_iter(|block| {
                let first = block * SCAN_BLOCK;
                let len = SCAN_BLOCK.min(n - first);
                let mut gram = Mat::<f32>::zeros(len, n);
                matmul(
                    gram.as_mut(),
                    Accum::Replace,
                    c.as_ref().subrows(first, len),
                    c.as_ref().transpose(),
                    1.0f32,
                    Par::Seq,
                );
                let (sq, tvwin) = (&sq, tvwin);
                (0..len).map(move |r| {
                    let i = first + r;
                    let d = |j: usize| sq[i] + sq[j] - 2.0 * gram[(r, j)];
                    let mut minima: Vec<(f32, usize)> = (0..n)
                        .filter(|&j| j.abs_diff(i) > tvwin)
                        .filter(|&j| {
                            (j == 0 || d(j) <= d(j - 1)) && (j + 1 == n || d(j) <= d(j + 1))
                        })
                        .map(|j| (d(j), j))
                        .collect();
                    minima.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
                    minima.into_iter().take(SCAN_CANDIDATES).map(|(_, j)| j).collect::<Vec<_>>()
                })
            })
            .collect()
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

/// The transitions of the clip (step 3 of the module docs), sorted by (from, to).
pub(super) fn transitions(
    g: &Graph,
    e: &Embedding,
    motion: &Motion,
    s: &SequenceSettings,
    tvwin: usize,
    cap: f64,
) -> Vec<Transition> {
    let n = motion.frames;
    let feats = features(motion);
    let half = ((WINDOW_SECONDS / motion.frame_time) + 1e-9).floor().max(1.0) as usize;
    let stride = ((SAMPLE_SECONDS / motion.frame_time).round() as usize).max(1);
    let w = Windows { features: &feats, clip_starts: &motion.clip_starts, total: n, half, stride };
    let steps: Vec<f64> = (0..n.saturating_sub(1))
        .filter(|&f| clip_end(&motion.clip_starts, n, f) > f + 1)
        .map(|f| distance(&w, f, f + 1))
        .filter(|d| d.is_finite())
        .collect();
    let step = median(steps).max(1e-12);
    let limit = cap * cap * step;
    let in_clip = |a: usize, b: usize| {
        clip_start(&motion.clip_starts, a) == clip_start(&motion.clip_starts, b)
    };

    use rayon::prelude::*;
    let per_frame: Vec<Vec<(usize, usize)>> = candidates(g, e, &feats, n, tvwin)
        .into_par_iter()
        .enumerate()
        .map(|(i, partners)| {
            let mut mine: Vec<(usize, usize)> = Vec::new();
            // D_w(i, .) once per partner: the slides of nearby candidates cross the same
            // frames (about half the evaluations on the 11,717-frame library were repeats).
            let mut seen: std::collections::HashMap<usize, f64> = std::collections::HashMap::new();
            let mut d_i = |j: usize| *seen.entry(j).or_insert_with(|| distance(&w, i, j));
            for j0 in partners {
                // Slide j to the local minimum of D_w(i, .) inside its clip.
                let mut j = j0;
                let mut dj = d_i(j);
                loop {
                    let mut moved = false;
                    for cand in [j.wrapping_sub(1), j + 1] {
                        if cand < n && in_clip(cand, j) && cand.abs_diff(i) > tvwin {
                            let dc = d_i(cand);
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
                if dj > limit || mine.contains(&(i, j)) {
                    continue;
                }
                // A local minimum in i too.
                let local_min_i = [i.wrapping_sub(1), i + 1]
                    .iter()
                    .filter(|&&c| c < n && in_clip(c, i))
                    .all(|&c| distance(&w, c, j) >= dj);
                if local_min_i {
                    mine.push((i, j));
                }
            }
            mine
        })
        .collect();
    let found: BTreeSet<(usize, usize)> = per_frame.into_iter().flatten().collect();
    // Each local minimum, and the same pair with the partner shifted by up to `STRETCH`
    // frames: a cyclic clip's loops all last about one cycle, so without these some lengths
    // could only be met with many short segments; a shifted landing skips or repeats a few
    // hundredths of a second, is costed by its own window distance, and is taken only when
    // the length needs it.
    let shifted: BTreeSet<(usize, usize)> = found
        .iter()
        .flat_map(|&(i, j)| {
            (-(STRETCH as isize)..=STRETCH as isize)
                .filter_map(move |d| j.checked_add_signed(d))
                .filter(move |&j2| j2 < n && in_clip(j2, j))
                .map(move |j2| (i, j2))
        })
        .collect();
    let shifted: Vec<(usize, usize)> = shifted.into_iter().collect();
    shifted
        .into_par_iter()
        .filter_map(|(i, j)| {
            let minimum = found.contains(&(i, j));
            let to = j + 1;
            // The landing stays inside j's clip.
            if to >= clip_end(&motion.clip_starts, n, j) {
                return None;
            }
            if i.abs_diff(j) <= tvwin || (to < i && to + tvwin >= i) || to == i + 1 {
                return None;
            }
            let ratio = (distance(&w, i, j) / step).sqrt();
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
}
