#![allow(clippy::unwrap_used)]

use super::*;
use crate::Playback;
use reseq_artifacts::euler::joint_rotation;
use reseq_artifacts::{Channel, Joint, Method, Skeleton};

use Channel::{Xposition, Xrotation, Yposition, Yrotation, Zposition, Zrotation};

/// Frames of one gait cycle of the synthetic clip (1 s at 30 Hz).
const PERIOD: usize = 30;
/// Four cycles, then a tail that never repeats (the leg raised far past its swing).
const CYCLES: usize = 4;
const TAIL: usize = 30;

fn skeleton() -> Skeleton {
    Skeleton {
        joints: vec![
            Joint {
                name: "hips".into(),
                parent: None,
                offset: [0.0; 3],
                channels: vec![Xposition, Yposition, Zposition, Yrotation, Xrotation, Zrotation],
                end_site: None,
            },
            Joint {
                name: "leg".into(),
                parent: Some(0),
                offset: [0.0, -10.0, 0.0],
                channels: vec![Zrotation, Xrotation, Yrotation],
                end_site: Some([0.0, -10.0, 0.0]),
            },
        ],
    }
}

/// A walk-like clip: the leg swings with a period of `PERIOD` frames while the root moves
/// forward; after `CYCLES` cycles the leg rises steadily (poses seen nowhere else).
fn clip() -> Motion {
    let n = PERIOD * CYCLES + TAIL;
    let skeleton = skeleton();
    let rows: Vec<[f64; 9]> = (0..n)
        .map(|f| {
            let t = f as f64;
            let leg = if f < PERIOD * CYCLES {
                40.0 * (std::f64::consts::TAU * t / PERIOD as f64).sin()
            } else {
                150.0 + 3.0 * (f - PERIOD * CYCLES) as f64
            };
            [0.0, 20.0, 0.5 * t, 0.0, 0.0, 0.0, 0.0, leg, 0.0]
        })
        .collect();
    let offsets = skeleton.channel_offsets();
    let mut rotations = Vec::new();
    for row in &rows {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = offsets[j];
            rotations.push(joint_rotation(&joint.channels, &row[at..at + joint.channels.len()]));
        }
    }
    Motion {
        sources: vec!["synthetic".into()],
        skeleton,
        frame_time: 1.0 / 30.0,
        frames: n,
        channels: rows.iter().flatten().copied().collect(),
        value_text: Default::default(),
        rotations,
        root_positions: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
        height: 20.0,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    }
}

/// The time chain over every frame, with the 1-D embedding x = frame (candidates then come
/// from the pose scan, not from the manifold).
fn chain(n: usize) -> (Graph, Embedding) {
    let mut row_offsets = vec![0];
    let (mut neighbours, mut weights) = (Vec::new(), Vec::new());
    for a in 0..n {
        for b in [a.wrapping_sub(1), a + 1] {
            if b < n {
                neighbours.push(b as u32);
                weights.push(1.0);
            }
        }
        row_offsets.push(neighbours.len());
    }
    let g = Graph {
        frames: (0..n).collect(),
        row_offsets,
        neighbours,
        weights,
        method: Method::Isomap,
        variant: None,
        k: 1,
        min_k: 1,
        components: 1,
        total_frames: n,
        tvwin: 0,
        frame_time: 1.0 / 30.0,
        clip_starts: vec![0],
    };
    let e = Embedding {
        frames: (0..n).collect(),
        dims: 1,
        coords: (0..n).map(|a| a as f64).collect(),
        eigenvalues: vec![1.0],
        residual_variance: vec![0.0],
        elbow: 1,
    };
    (g, e)
}

fn settings(start: usize, end: usize, min_frames: Option<usize>) -> SequenceSettings {
    SequenceSettings {
        start,
        end,
        min_frames,
        playback: Playback::MotionGraph,
        ..Default::default()
    }
}

/// The runs of consecutive frames of a path, as (first output index, length).
fn segments(frames: &[usize]) -> Vec<usize> {
    let mut out = vec![1];
    for w in frames.windows(2) {
        if w[1] == w[0] + 1 {
            *out.last_mut().unwrap() += 1;
        } else {
            out.push(1);
        }
    }
    out
}

#[test]
fn a_lengthened_cyclic_clip_plays_forward_through_same_phase_transitions() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let p = plan(&g, &e, &m, &settings(10, 100, Some(600))).unwrap();
    assert_eq!((p.frames[0], *p.frames.last().unwrap()), (10, 100));
    assert!(p.frames.len().abs_diff(600) <= 12, "{} frames", p.frames.len());
    assert!(p.jumps >= 1, "a 5x output needs transitions");
    let tvwin = crate::forward_tvwin(&g);
    for w in p.frames.windows(2).filter(|w| w[1] != w[0] + 1) {
        // Never a backward step, and the landing is the frame after a partner of nearly the
        // same phase (within 2 of the cycle's 30 frames: near the swing's turning points two
        // frames apart hold nearly the same pose).
        assert!(!(w[1] < w[0] && w[1] + tvwin >= w[0]), "backward step {w:?}");
        let phase = (w[0] + PERIOD - (w[1] - 1) % PERIOD) % PERIOD;
        assert!(phase <= 2 || phase >= PERIOD - 2, "transition {w:?} changes phase by {phase}");
        assert!(w[1] < PERIOD * CYCLES + 1, "the tail never repeats: {w:?}");
    }
    // Every copied segment lasts at least the dwell (0.4 s = 12 frames).
    let dwell = (DEFAULT_DWELL_SECONDS * 30.0).round() as usize;
    assert!(segments(&p.frames).iter().all(|&l| l >= dwell), "{:?}", segments(&p.frames));
    assert!(p.notes.is_empty(), "{:?}", p.notes);
    // Deterministic.
    assert_eq!(plan(&g, &e, &m, &settings(10, 100, Some(600))).unwrap(), p);
}

#[test]
fn an_end_before_the_start_is_reached_playing_forward() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let p = plan(&g, &e, &m, &settings(100, 20, None)).unwrap();
    assert_eq!((p.frames[0], *p.frames.last().unwrap()), (100, 20));
    assert!(p.jumps >= 1);
    assert!(p.frames.windows(2).all(|w| w[1] == w[0] + 1 || w[1].abs_diff(w[0]) > 4));
    // Any length, in either direction, within 2%.
    for wanted in [150, 300, 1500, 3000] {
        let p = plan(&g, &e, &m, &settings(100, 20, Some(wanted))).unwrap();
        let tolerance = (wanted as f64 * LENGTH_TOLERANCE).floor() as usize;
        assert!(p.frames.len().abs_diff(wanted) <= tolerance, "{wanted}: {}", p.frames.len());
    }
}

#[test]
fn an_end_just_after_its_clip_start_moves_a_few_frames_rather_than_end_on_a_cut() {
    // At 30 Hz the dwell is 12 frames and its quarter 3: an end 1 or 2 frames after the clip's
    // first frame can follow a landing by at most 2 frames. The end moves at most 3 frames
    // later so that the last copied segment plays 3 frames after its landing, and says so.
    let m = clip();
    let (g, e) = chain(m.frames);
    let quarter = (DEFAULT_DWELL_SECONDS * 30.0).round() as usize / 4;
    let mut moved = 0;
    for end in [1, 2] {
        let p = plan(&g, &e, &m, &settings(100, end, None)).unwrap();
        let last = *p.frames.last().unwrap();
        assert!(last >= end && last <= end + quarter, "end {end}: ends at {last}");
        assert!(*segments(&p.frames).last().unwrap() > quarter, "end {end}: {:?}", p.frames);
        if last != end {
            moved += 1;
            let note = format!("end frame {end} moved to {last} so that the last copied segment");
            assert!(p.notes.iter().any(|n| n.starts_with(&note)), "{:?}", p.notes);
            assert_eq!(p.waypoints.last(), Some(&last));
        }
    }
    assert!(moved > 0, "no end moved: the test does not reach the case");
}

#[test]
fn seeds_give_variations_deterministically() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let base = plan(&g, &e, &m, &settings(10, 100, Some(1200))).unwrap();
    let seeded =
        |seed| plan(&g, &e, &m, &SequenceSettings { seed, ..settings(10, 100, Some(1200)) });
    let a = seeded(7).unwrap();
    assert_eq!(a, seeded(7).unwrap());
    assert!([a.clone(), seeded(8).unwrap(), seeded(9).unwrap()]
        .iter()
        .any(|p| p.frames != base.frames));
}

#[test]
fn a_start_that_never_returns_is_moved_into_the_component_and_said() {
    let m = clip();
    let (g, e) = chain(m.frames);
    // From the tail, playback only reaches the end of the clip: with a strict threshold no
    // transition leaves it (its poses are over 100 degrees from any in the cycles).
    let start = PERIOD * CYCLES + 10;
    let strict = SequenceSettings { threshold: 2.0, ..settings(start, 40, None) };
    let p = plan(&g, &e, &m, &strict).unwrap();
    assert_ne!(p.frames[0], start, "{:?} {:?}", p.frames, p.notes);
    assert!(p.notes.iter().any(|n| n.contains(&format!("start frame {start}"))), "{:?}", p.notes);
    assert_eq!(*p.frames.last().unwrap(), 40);
}

#[test]
fn bad_settings_and_frames_are_errors() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let s = SequenceSettings { threshold: f64::NAN, ..settings(0, 10, None) };
    assert!(matches!(
        plan(&g, &e, &m, &s),
        Err(SequenceError::Setting(reseq_artifacts::InvalidSetting { key: "threshold", .. }))
    ));
    assert!(matches!(
        plan(&g, &e, &m, &settings(0, 999, None)),
        Err(SequenceError::OutOfRange { what: "end", .. })
    ));
    let mut short = m.clone();
    short.frames -= 1;
    assert!(matches!(
        plan(&g, &e, &short, &settings(0, 10, None)),
        Err(SequenceError::MotionFrames { .. })
    ));
    // The library entry point refuses motion-graph playback without the motion.
    assert!(matches!(
        crate::resequence(&g, &e, &settings(0, 10, None)),
        Err(SequenceError::NeedsMotion)
    ));
}

/// The words of the motion-graph planner's refusals of a request (issue 13: every message
/// read by a test): a length no path has, a plan too large to hold, a plan over the budget.
#[test]
fn requests_it_cannot_plan_read_as_they_should() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let msg = |s: &SequenceSettings, budget: u128| {
        plan_within(&g, &e, &m, s, budget).unwrap_err().to_string()
    };
    // Playing from 10 to 100 takes more than 2 frames whatever the transitions.
    assert_eq!(
        msg(&settings(10, 100, Some(2)), u128::MAX),
        "no path of 2 frames (within 2%) from frame 10 to frame 100 through the motion graph; \
         try another length, or a larger --threshold"
    );
    let e1 = msg(&settings(10, 100, Some(100_000_000)), u128::MAX);
    assert!(e1.starts_with("100000000 frames over "), "{e1}");
    assert!(e1.ends_with(" decision frames is too large a plan; ask for fewer frames"), "{e1}");
    let e2 = msg(&settings(10, 100, Some(600)), 1000);
    assert!(e2.starts_with("planning 600 frames over "), "{e2}");
    assert!(e2.contains(" decision frames needs about "), "{e2}");
    assert!(
        e2.ends_with(
            " bytes of tables, more than the 1000 bytes left of the memory budget: raise \
             --max-memory, or ask for fewer frames"
        ),
        "{e2}"
    );
    // The same request within an ample budget plans.
    assert!(plan_within(&g, &e, &m, &settings(10, 100, Some(600)), 1 << 30).is_ok());
}

/// The synthetic clip as three clips (windows cut at their bounds) and at 120 Hz (windows of
/// 13 samples two frames apart, so a sum stops early after whole groups of four pairs).
fn variants() -> Vec<Motion> {
    let one = clip();
    let mut three = clip();
    three.clip_starts = vec![0, 55, 100];
    let mut fast = clip();
    fast.frame_time = 1.0 / 120.0;
    let mut fast_three = three.clone();
    fast_three.frame_time = 1.0 / 120.0;
    vec![one, three, fast, fast_three]
}

fn windows_of(m: &Motion, feats: &Features) -> (usize, usize) {
    let (half, stride) = (window_half(m.frame_time), window_stride(m.frame_time));
    assert!(feats.dim > 0);
    (half, stride)
}

#[test]
fn window_distances_are_the_baselines_bit_for_bit() {
    for m in variants() {
        let feats = features(&m);
        let (half, stride) = windows_of(&m, &feats);
        let w = Windows {
            features: &feats,
            clip_starts: &m.clip_starts,
            total: m.frames,
            half,
            stride,
        };
        let (mut finite, mut stopped) = (0, 0);
        // A cache of every frame's pairs (filled as the windows go), and one of a few
        // frames' only (the others' pairs computed and not kept).
        let mut whole = PairCache::for_frames(0, m.frames, half);
        let mut part = PairCache::for_frames(40, 8, half);
        for i in 0..m.frames {
            for j in 0..m.frames {
                let old = baseline::distance(&w, i, j);
                let new = w.distance(i, j);
                assert_eq!(new.to_bits(), old.to_bits(), "D_w({i}, {j}) at {}", m.frame_time);
                finite += usize::from(old.is_finite());
                for cache in [&mut whole, &mut part] {
                    let cached = w.distance_or_above(i, j, f64::INFINITY, Some(cache));
                    assert_eq!(cached.to_bits(), old.to_bits(), "cached D_w({i}, {j})");
                }
                // Against a bound: at least the bound exactly when the full value is, and
                // below it only as the full value.
                for bound in [0.0, old * 0.5, old, old * 1.5, 1e-3] {
                    let early = w.distance_or_above(i, j, bound, Some(&mut whole));
                    assert_eq!(early >= bound, old >= bound, "({i}, {j}) against {bound}");
                    if early < bound || bound == old {
                        assert_eq!(early.to_bits(), old.to_bits(), "({i}, {j}) against {bound}");
                    }
                    stopped += usize::from(early.to_bits() != old.to_bits());
                }
            }
        }
        // Both kinds of window occur: cut to nothing by the clips' bounds, and whole.
        assert!(finite > 0 && finite < m.frames * m.frames, "{finite}");
        if stride > 1 {
            assert!(stopped > 0, "no sum stopped early at {}", m.frame_time);
        }
        // The whole clip's pairs were kept, on more than one diagonal.
        assert!(whole.diagonals.len() > 1 && part.diagonals.len() > 1);
    }
}

#[test]
fn candidates_and_transitions_are_the_baselines_bit_for_bit() {
    let key = |t: &Transition| (t.from, t.to, t.ratio.to_bits(), t.cost.to_bits());
    for m in variants() {
        let (g, e) = chain(m.frames);
        let tvwin = crate::forward_tvwin(&g);
        let feats = features(&m);
        // The scan proposes in the positions' leading principal axes, the baseline in the
        // positions: 8 of this clip's 9, the one left out too small (under 1e-4 of the
        // variance) to move a minimum here. The search after it is the same by design.
        assert_eq!((scan_coordinates(&feats, m.frames).0.ncols(), feats.dim / 2), (8, 9));
        assert_eq!(
            candidates(&g, &e, &feats, m.frames, tvwin),
            baseline::candidates(&g, &e, &feats, m.frames, tvwin)
        );
        let mut total = 0;
        for (seed, threshold) in [(0, DEFAULT_THRESHOLD), (5, DEFAULT_THRESHOLD), (0, 2.0)] {
            let s = SequenceSettings { seed, threshold, ..settings(10, 100, None) };
            let cap = threshold * MAX_RAISE_FOR_REQUEST;
            let new: Vec<_> = transitions(&g, &e, &m, &s, tvwin, cap).iter().map(key).collect();
            let old: Vec<_> =
                baseline::transitions(&g, &e, &m, &s, tvwin, cap).iter().map(key).collect();
            assert_eq!(new, old, "seed {seed}, threshold {threshold}, {}", m.frame_time);
            total += new.len();
        }
        assert!(total > 0, "no transitions to compare at {}", m.frame_time);
    }
}

/// The scan's minima of one row of distances `d` for frame `i` (a block of one row whose
/// products make exactly `d`: halving and doubling these small values is exact).
fn best_minima(d: &[f32], i: usize, tvwin: usize) -> Vec<usize> {
    let n = d.len();
    let gram = Mat::from_fn(1, n, |_, j| -d[j] / 2.0);
    scan_block(&gram, &[0.0], &vec![0.0; n], i, tvwin).remove(0)
}

#[test]
fn the_best_minima_are_the_smallest_local_minima_lowest_frame_first() {
    // Local minima (beyond tvwin = 1 of frame 0) at 3 (1.0), 5 (0.5), 8 (1.0), 10 (0.5),
    // 12 (0.25) and 14 (1.0, the last frame); a plateau at 17/18 counts both.
    let mut d = [4.0f32; 20];
    for (j, v) in [(3, 1.0), (5, 0.5), (8, 1.0), (10, 0.5), (12, 0.25), (14, 1.0)] {
        d[j] = v;
    }
    d[0] = 0.0; // within tvwin of frame 0
    let d = &d[..15];
    assert_eq!(best_minima(d, 0, 1), vec![12, 5, 10, 3, 8, 14]);
    // Against the filter-and-sort it replaces, on rows of few distinct values (plateaus and
    // ties everywhere).
    let reference = |d: &[f32], i: usize, tvwin: usize| {
        let n = d.len();
        let mut minima: Vec<(f32, usize)> = (0..n)
            .filter(|&j| j.abs_diff(i) > tvwin)
            .filter(|&j| (j == 0 || d[j] <= d[j - 1]) && (j + 1 == n || d[j] <= d[j + 1]))
            .map(|j| (d[j], j))
            .collect();
        minima.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
        minima.into_iter().take(SCAN_CANDIDATES).map(|(_, j)| j).collect::<Vec<_>>()
    };
    for seed in 0..50u64 {
        let row: Vec<f32> = (0..60).map(|j| (jitter(seed, j, 0) * 4.0).floor() as f32).collect();
        for (i, tvwin) in [(0, 0), (30, 3), (59, 10)] {
            assert_eq!(best_minima(&row, i, tvwin), reference(&row, i, tvwin), "seed {seed}");
        }
    }
    // A block of rows walked together, each row its own frame.
    let rows: Vec<Vec<f32>> = (0..5u64)
        .map(|r| (0..60).map(|j| (jitter(r + 100, j, 1) * 3.0).floor() as f32).collect())
        .collect();
    let gram = Mat::from_fn(5, 60, |r, j| -rows[r][j] / 2.0);
    let block = scan_block(&gram, &[0.0; 5], &[0.0; 60], 28, 2);
    for (r, got) in block.iter().enumerate() {
        assert_eq!(got, &reference(&rows[r], 28 + r, 2), "row {r}");
    }
    // More minima than SCAN_CANDIDATES: the smallest, ties to the lower frame.
    let many: Vec<f32> = (0..40).map(|j| if j % 2 == 1 { (j % 5) as f32 } else { 9.0 }).collect();
    let best = best_minima(&many, 0, 0);
    assert_eq!(best.len(), SCAN_CANDIDATES);
    assert_eq!(best, vec![5, 15, 25, 35, 1, 11, 21, 31]);
}

#[test]
fn the_plan_is_the_same_on_one_thread_and_two() {
    let m = clip();
    let (g, e) = chain(m.frames);
    let on = |threads: usize| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
            .install(|| plan(&g, &e, &m, &settings(10, 100, Some(600))).unwrap())
    };
    assert_eq!(on(1), on(2));
}

#[test]
fn the_half_scan_is_the_whole_scan_bit_for_bit_on_any_threads() {
    // 1300 frames: 21 row blocks in three waves, the last block short; coordinates on a
    // coarse grid, so that many distances tie.
    let (n, d3, tvwin) = (1300, 12, 5);
    let c = Mat::from_fn(n, d3, |f, k| {
        ((jitter(7, f / 3, k) * 8.0).floor() - 4.0) as f32 * 0.25 + (f % 97) as f32 * 1e-3
    });
    let sq: Vec<f32> =
        (0..n).map(|f| (0..d3).map(|k| c[(f, k)] * c[(f, k)]).sum::<f32>()).collect();
    // The whole scan as it was: per block of rows its products with every frame.
    let whole: Vec<Vec<usize>> = (0..n.div_ceil(SCAN_BLOCK))
        .flat_map(|b| {
            let (first, len) = (b * SCAN_BLOCK, SCAN_BLOCK.min(n - b * SCAN_BLOCK));
            let mut gram = Mat::<f32>::zeros(len, n);
            matmul(
                gram.as_mut(),
                Accum::Replace,
                c.as_ref().subrows(first, len),
                c.as_ref().transpose(),
                1.0f32,
                Par::Seq,
            );
            scan_block(&gram, &sq[first..first + len], &sq, first, tvwin)
        })
        .collect();
    assert_eq!(whole.len(), n);
    assert!(whole.iter().all(|m| m.len() == SCAN_CANDIDATES));
    for threads in [1, 3] {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        assert!(pool.install(|| scan(&c, &sq, tvwin)) == whole, "{threads} threads");
    }
}

#[test]
fn leading_axes_leave_out_at_most_the_residual() {
    assert_eq!(leading_axes(&[4.0, 3.0, 2.0, 1.0], 0.1), 3);
    assert_eq!(leading_axes(&[4.0, 3.0, 2.0, 1.0], 0.3), 2);
    assert_eq!(leading_axes(&[4.0, 3.0, 2.0, 1.0], 0.0), 4);
    assert_eq!(leading_axes(&[0.0, 0.0, 0.0], 1e-4), 1);
    assert_eq!(leading_axes(&[], 1e-4), 0);
}

/// Features whose `joints` positions of each frame are `pose(f)` (velocities set to junk,
/// which the scan must not read).
fn position_features(n: usize, joints: usize, pose: impl Fn(usize, usize) -> f64) -> Features {
    let dim = 6 * joints;
    let mut values = vec![0.0; n * dim];
    for f in 0..n {
        for k in 0..3 * joints {
            values[f * dim + 6 * (k / 3) + k % 3] = pose(f, k);
            values[f * dim + 6 * (k / 3) + 3 + k % 3] = 1e3 * jitter(3, f, k);
        }
    }
    Features { dim, values }
}

#[test]
fn scan_coordinates_keep_the_distances_of_positions_in_few_directions() {
    // 20 joints (60 coordinates) moving in a 3-dimensional subspace, offset far from the
    // origin: the scan keeps 8 axes (3 rounded up to the lanes) and the distances.
    let (n, joints) = (700, 20);
    let dirs: Vec<[f64; 3]> =
        (0..3 * joints).map(|k| std::array::from_fn(|a| jitter(11, k, a) - 0.5)).collect();
    let latent = |f: usize, a: usize| (f as f64 * 0.01 * (a + 1) as f64).sin() * (3 - a) as f64;
    let pose = |f: usize, k: usize| 40.0 + (0..3).map(|a| dirs[k][a] * latent(f, a)).sum::<f64>();
    let feats = position_features(n, joints, pose);
    let (c, sq) = scan_coordinates(&feats, n);
    assert_eq!((c.nrows(), c.ncols()), (n, 8));
    for (f, g) in [(0, 1), (5, 400), (699, 3), (123, 456)] {
        let exact: f64 = (0..3 * joints).map(|k| (pose(f, k) - pose(g, k)).powi(2)).sum();
        let scanned: f64 = (0..8).map(|p| f64::from(c[(f, p)] - c[(g, p)]).powi(2)).sum();
        assert!((scanned - exact).abs() <= 1e-4 * exact.max(1e-3), "{f} {g}: {scanned} {exact}");
        let norm: f32 = (0..8).map(|p| c[(f, p)] * c[(f, p)]).sum();
        assert_eq!(sq[f], norm);
    }
    // Positions in every direction keep every coordinate (9, not rounded up past it).
    let feats = position_features(300, 3, |f, k| jitter(5, f, k));
    let (c, _) = scan_coordinates(&feats, 300);
    assert_eq!(c.ncols(), 9);
}

/// Every pose distance, on the AVX2 path and on the fallback, is the plain sequential sum
/// over the features in feature order, bit for bit: features of many magnitudes (so that
/// another order of the additions gives other bits, checked), dims that are not multiples
/// of four, groups of one to four pairs, several passes, a pair repeated.
#[test]
fn pose_distances_are_the_sequential_sums_bit_for_bit() {
    let mut state = 0x2545_f491_4f6c_dd1du64;
    let mut next = move || {
        state =
            state.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1_442_695_040_888_963_407);
        state >> 11
    };
    let frames = 37;
    let mut reordered = 0;
    for dim in [1, 2, 3, 4, 5, 6, 7, 9, 13, 66, 342] {
        let values = (0..frames * dim)
            .map(|_| {
                let (x, scale) = (next(), next() % 24);
                (x as f64 / (1u64 << 53) as f64 - 0.5) * f64::powi(2.0, scale as i32 - 12)
            })
            .collect();
        let feats = Features { dim, values };
        let sequential = |a: usize, b: usize| {
            let mut acc = 0.0;
            for (x, y) in feats.row(a).iter().zip(feats.row(b)) {
                acc += (x - y) * (x - y);
            }
            acc
        };
        for len in [1, 2, 3, 4, 5, 6, 7, 8, 9, 12, 13, 16, 17, 30] {
            let mut pairs: Vec<(usize, usize)> = (0..len)
                .map(|_| ((next() % frames as u64) as usize, (next() % frames as u64) as usize))
                .collect();
            if len > 2 {
                pairs[len - 1] = pairs[0];
            }
            let want: Vec<u64> = pairs.iter().map(|&(a, b)| sequential(a, b).to_bits()).collect();
            let bits = |out: &[f64]| -> Vec<u64> { out.iter().map(|v| v.to_bits()).collect() };
            let mut out = vec![f64::NAN; len];
            feats.distances_with(&Scalar, &pairs, &mut out);
            assert_eq!(bits(&out), want, "fallback, dim {dim}, {len} pairs");
            #[cfg(target_arch = "x86_64")]
            if let Some(v3) = V3::try_new() {
                let mut out = vec![f64::NAN; len];
                feats.distances_with(&v3, &pairs, &mut out);
                assert_eq!(bits(&out), want, "AVX2, dim {dim}, {len} pairs");
            }
            let mut out = vec![f64::NAN; len];
            feats.distances(&pairs, &mut out);
            assert_eq!(bits(&out), want, "dispatched, dim {dim}, {len} pairs");
            for &(a, b) in &pairs {
                let mut acc = 0.0;
                for (x, y) in feats.row(a).iter().zip(feats.row(b)).rev() {
                    acc += (x - y) * (x - y);
                }
                reordered += usize::from(acc.to_bits() != sequential(a, b).to_bits());
            }
        }
    }
    assert!(reordered > 100, "the features do not tell one order of the sum from another");
}

/// The window's pairs from the clips' bounds are those of walking the window's samples one
/// by one and keeping the ones inside both clips: every pair of frames of three clips
/// (one of a single frame), for half-widths and strides that divide and that do not.
#[test]
fn window_pairs_are_the_samples_inside_both_clips() {
    let (clip_starts, total) = (vec![0, 17, 18, 40], 61);
    let feats = Features { dim: 1, values: vec![0.0; total] };
    let clip = |f: usize| clips::bounds(&clip_starts, total, f);
    for (half, stride) in [(1, 1), (3, 1), (4, 2), (12, 2), (5, 3), (6, 4), (2, 5)] {
        let w = Windows { features: &feats, clip_starts: &clip_starts, total, half, stride };
        for i in 0..total {
            for j in 0..total {
                let ((si, ei), (sj, ej)) = (clip(i), clip(j));
                let (mut first, mut count, mut slots) = ((0, 0), 0, 0);
                for t in (-(half as isize)..=half as isize).step_by(stride) {
                    let (a, b) = (i as isize + t, j as isize + t);
                    if (si as isize..ei as isize).contains(&a)
                        && (sj as isize..ej as isize).contains(&b)
                    {
                        if count == 0 {
                            first = (a as usize, b as usize);
                        }
                        count += 1;
                    }
                    slots += 1;
                }
                assert_eq!(
                    w.pairs(i, clip(i), j, clip(j)),
                    (first.0, first.1, count, slots),
                    "({i}, {j}), half {half}, stride {stride}"
                );
            }
        }
    }
}

/// [`decisions`] as it was before its stops were found without scanning every event in the
/// dwell (the reference for the test below).
fn decisions_reference(
    motion: &Motion,
    trans: &[Transition],
    req: Option<&Request>,
    dwell: usize,
    last_hold: usize,
) -> Vec<(usize, usize, usize, u64, Option<usize>)> {
    let n = motion.frames;
    let mut set: BTreeSet<usize> = trans.iter().map(|t| t.from).collect();
    let mut vias: BTreeSet<usize> = BTreeSet::new();
    if let Some(r) = req {
        set.insert(r.start);
        set.insert(r.end);
        set.extend(r.via.iter().copied());
        vias.extend(r.via.iter().copied());
    }
    let mut frames: Vec<usize> = set.into_iter().collect();
    let real = frames.len();
    let index = |frames: &[usize], f: usize| frames[..real].binary_search(&f).ok();
    let same_clip = |a: usize, b: usize| {
        clip_start(&motion.clip_starts, a) == clip_start(&motion.clip_starts, b)
    };
    let mut arcs = Vec::new();
    for x in 0..real.saturating_sub(1) {
        let (f, next) = (frames[x], frames[x + 1]);
        if same_clip(f, next) {
            arcs.push((x, x + 1, next - f, 0.0f64.to_bits(), None));
        }
    }
    let stops = |frames: &[usize], b: usize, end_from: Option<usize>| -> Vec<usize> {
        let end = clip_end(&motion.clip_starts, n, b);
        let limit = (b + dwell).min(end);
        let (lo, hi) = (
            frames[..real].partition_point(|&f| f < b),
            frames[..real].partition_point(|&f| f < limit),
        );
        let mut out: Vec<usize> = (lo..hi)
            .filter(|&y| {
                let f = frames[y];
                vias.contains(&f)
                    || (end_from.is_some_and(|m| f >= b + m) && req.is_some_and(|r| r.end == f))
            })
            .collect();
        let first = frames[..real].partition_point(|&f| f < b + dwell);
        if first < real && frames[first] < end {
            out.push(first);
        }
        out
    };
    for t in trans {
        let Some(x) = index(&frames, t.from) else { continue };
        for y in stops(&frames, t.to, Some(last_hold)) {
            arcs.push((x, y, 1 + frames[y] - t.to, t.cost.to_bits(), Some(t.to)));
        }
    }
    if let Some(r) = req {
        let v = frames.len();
        frames.push(r.start);
        for y in stops(&frames, r.start, Some(0)) {
            if frames[y] != r.start {
                arcs.push((v, y, frames[y] - r.start, 0.0f64.to_bits(), None));
            }
        }
    }
    arcs
}

#[test]
fn decision_arcs_are_the_scans_of_every_event_in_the_dwell() {
    let mut m = clip();
    m.clip_starts = vec![0, 55, 100];
    let n = m.frames;
    // Transitions from and to frames all over the clips, many landing near vias and the end.
    let trans: Vec<Transition> = (0..400)
        .map(|k| {
            let from = (jitter(1, k, 0) * n as f64) as usize;
            let to = (jitter(2, k, 0) * n as f64) as usize;
            Transition { from, to, ratio: 1.0, cost: 1.0 + jitter(3, k, 0) }
        })
        .collect();
    let via_sets: [&[usize]; 4] = [&[], &[30], &[30, 34, 60, 61, 99], &[12, 40]];
    let mut with_stops = 0;
    for via in via_sets {
        for (start, end) in [(10, 40), (40, 12), (60, 61), (99, 30)] {
            for dwell in [0, 3, 12] {
                for last_hold in [0, dwell / 2, dwell] {
                    let req = Request { start, end, via };
                    for req in [None, Some(&req)] {
                        let d = decisions(&m, &trans, req, dwell, last_hold);
                        let got: Vec<_> = d
                            .arcs
                            .iter()
                            .map(|a| (a.from, a.to, a.len, a.cost.to_bits(), a.landing))
                            .collect();
                        assert_eq!(
                            got,
                            decisions_reference(&m, &trans, req, dwell, last_hold),
                            "via {via:?} {start} -> {end} dwell {dwell} last {last_hold}"
                        );
                        with_stops += got.len();
                    }
                }
            }
        }
    }
    assert!(with_stops > 0);
}

#[test]
fn a_request_plain_playback_meets_is_the_searched_path_without_the_search() {
    for m in variants() {
        let (g, e) = chain(m.frames);
        let last = m.frames - 1;
        let clip_end = |f: usize| {
            let next = m.clip_starts.iter().find(|&&c| c > f);
            next.map_or(last, |&c| c - 1)
        };
        for (start, end) in [(10, 40), (0, clip_end(0)), (33, 34), (60, clip_end(60)), (7, 7)] {
            for (seed, penalty, threshold) in [(0, 2.0, 12.0), (5, 0.5, 1.0), (9, 2.0, 0.2)] {
                let s = SequenceSettings { seed, penalty, threshold, ..settings(start, end, None) };
                let planned = plan(&g, &e, &m, &s).unwrap();
                let searched = search_and_route(&g, &e, &m, &s, u128::MAX, transitions).unwrap();
                let what =
                    format!("{start}..{end} seed {seed} penalty {penalty}, {:?}", m.clip_starts);
                assert_eq!(planned.frames, (start..=end).collect::<Vec<_>>(), "{what}");
                assert_eq!(
                    (&planned.frames, &planned.waypoints, planned.cost, planned.jumps),
                    (&searched.frames, &searched.waypoints, searched.cost, searched.jumps),
                    "{what}"
                );
                // The search may say that it raised the threshold (for transitions the path
                // does not take); nothing else.
                assert!(planned.notes.is_empty(), "{what}");
                assert!(searched.notes.iter().all(|n| n.starts_with("threshold raised")), "{what}");
            }
        }
        // Not plain playback: these are searched (an end before the start, in another clip,
        // a length, no penalty).
        let plain = |s: &SequenceSettings| plain_playback(&m, s).is_some();
        assert!(!plain(&settings(40, 10, None)));
        assert!(!plain(&settings(10, 40, Some(31))));
        assert!(!plain(&SequenceSettings { penalty: 0.0, ..settings(10, 40, None) }));
        assert!(!plain(&SequenceSettings { via: vec![20], ..settings(10, 40, None) }));
        if m.clip_starts.len() > 1 {
            assert!(!plain(&settings(10, 60, None)));
        }
    }
}
