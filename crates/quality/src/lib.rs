//! Motion-quality figures (METHOD section 9): numbers for "looks smoother".
//!
//! Every figure is computed on the output as a clip in its own right, from its own
//! frame-to-frame differences, so the same function scores a re-sequence, its source clip, or
//! another tool's BVH. A re-sequence is one clip; when a library of several clips is scored
//! as its own baseline, its clip boundaries are respected like the reference's (no step,
//! teleport or pace is taken across a concatenation).
//!
//! Definitions fixed here (METHOD leaves them open):
//! - **Facing** is the root's local +Z axis, rotated into the world and projected on the floor
//!   (X, Z; Y up). Measured on the cgspeed walk 16_15 (Daz release): the cosine between that
//!   direction and the direction of travel over 12-frame windows is 0.98-1.00 along the whole
//!   clip, and likewise on 16_15_imusim and fixtures/walk.bvh, while local +X gives -0.15..0.22.
//!   A step whose facing projects to (almost) nothing (root pitched 90 degrees) adds 0.
//! - **Feet** are the ankle joints, found by naming profile, the first whose two names both
//!   exist: Daz `lFoot`/`rFoot`, MotionBuilder `LeftFoot`/`RightFoot`, 3dsMax
//!   `LeftAnkle`/`RightAnkle`, CMU ASF `lfoot`/`rfoot` (checked against the skeletons in
//!   ../shared/mocap/cmu/bvh). There is no guessing fallback (the lowest End Sites are often the
//!   toe and heel of ONE foot): with no profile and no names given, foot skate is null with the
//!   reason in [`Quality::foot_skate_note`].
//! - **Contact**: a foot is in contact during step `t -> t+1` (inside one clip) when its height
//!   is within `foot_height` of the floor at both `t` and `t+1`. Default `foot_height = 0.05 H`.
//!   The **floor** under a frame is the lowest foot height (both feet) within 1 s of it in its
//!   clip: capture floors are not level (see [`reseq_artifacts::floor`]). An output frame that plays a
//!   source frame stands on that source frame's floor, so a copied section has exactly the
//!   source's contacts; frames of unknown origin stand on their own.
//! - **Rotating joints** (coverage, tempo): the joints with a rotation channel, the root
//!   excluded (its rotation is the global orientation), that the reference moves at all (more
//!   than 1e-6 rad from its first frame); still finger and toe joints would only dilute a
//!   mean angle.
//! - **Copied segments** need the source frames. To score the source itself as a baseline,
//!   pass source frames `0..n`: its segments are then its clips (a segment also breaks where
//!   the source frames step onto the first frame of a reference clip), and its jumps and
//!   backward steps are 0.
//! - **Coverage**: see the `coverage` module (window, stride, threshold and its measurement).
//! - The **verdict** ([`verdict`]) compares a re-sequence's figures with its source's under
//!   limits defined once, in the `verdict` module.

// Naming profiles and Table 1 weights, shared by the metric stage and the quality figures.
use reseq_artifacts::floor;
use reseq_artifacts::kinematics::motion_pose;
use reseq_artifacts::profiles;
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{Motion, Payload, Skeleton};
use serde::Serialize;

mod coverage;
mod verdict;
pub use coverage::{COVERAGE_THRESHOLD, COVERAGE_WINDOW_SECONDS};
pub use verdict::*;

/// Settings of the quality figures; `Default` is every automatic choice.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QualitySettings {
    /// Window of a backward step, in source frames. None: `floor(0.15 s / dt)`, at least 1
    /// (the graph stage's default, with its 1e-9 rounding allowance).
    pub tvwin: Option<usize>,
    /// Contact threshold above the floor (the lowest foot height within 1 s), file units.
    /// None: `0.05 H`.
    pub foot_height: Option<f64>,
    /// The two foot joints (left, right). None: found by naming profile.
    pub feet: Option<[String; 2]>,
}

/// The figures of one clip. Speeds are in body heights `H` per second.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Quality {
    /// Output frames.
    pub frames: usize,
    /// Output steps that are not `i -> i+1` in the source (None: source frames unknown).
    pub jumps: Option<usize>,
    /// Output steps `i -> j` with `i - tvwin <= j < i` (also counted as jumps).
    pub backward_steps: Option<usize>,
    /// Mean over output steps of the Lee distance between consecutive frames, divided by the
    /// median of the same quantity over the reference clip.
    pub discontinuity_mean: f64,
    /// Largest such normalised step.
    pub discontinuity_max: f64,
    /// Mean over output steps of the floor-plane root speed against the facing direction.
    pub root_sliding: f64,
    /// Mean horizontal speed of the feet while in contact (None: see `foot_skate_note`).
    pub foot_skate: Option<f64>,
    /// Why foot skate is None.
    pub foot_skate_note: Option<String>,
    /// The backward-step window used, in frames.
    pub tvwin: usize,
    /// The foot joints used (None when none were found).
    pub feet: Option<[String; 2]>,
    /// The contact threshold used, file units above the floor.
    pub foot_height: f64,
    /// The naming profile that gave the Lee weights.
    pub profile: String,
    /// The reference's median frame-to-frame Lee distance (the discontinuity's unit).
    pub reference_median: f64,
    /// Mean length, seconds, of the copied segments: the maximal runs of consecutive source
    /// frames (a run breaks wherever `source_frames[t+1] != source_frames[t] + 1`, and where
    /// `source_frames[t+1]` starts a clip of the reference), each run's frame count times the
    /// output's frame time. None: source frames unknown. The source itself is scored with
    /// source frames `0..n`, so its segments are its clips (one segment for one clip).
    pub segment_mean_seconds: Option<f64>,
    /// 10th percentile of the same lengths, seconds, by nearest rank: the `ceil(0.1 N)`-th
    /// smallest of the N lengths.
    pub segment_p10_seconds: Option<f64>,
    /// Fraction (0..1) of the reference's 0.25 s windows (never across a reference clip
    /// boundary) whose distance to some output window is at most `coverage_threshold`; a
    /// window distance is the mean over frames (stride 1/30 s) and over the rotating non-root
    /// joints (those the reference moves) of the rotation angle `2 acos(|q1 . q2|)` between
    /// corresponding frames.
    pub coverage: f64,
    /// The coverage threshold used, radians of mean per-joint rotation angle.
    pub coverage_threshold: f64,
    /// Change of facing (root local +Z on the floor), degrees in [0, 180], between the mean
    /// facing of the first 0.5 s and of the last 0.5 s of the output (means of unit vectors;
    /// first and last quarter for clips shorter than 1 s; 0 when a mean vanishes). A
    /// re-sequence compares with its source's own drift.
    pub heading_drift_degrees: f64,
    /// Fraction (0..1) of all output frames whose smoothed floor-plane root velocity (central
    /// difference over +-0.1 s, clamped at the ends) points against the facing (dot < 0)
    /// while its speed exceeds 0.05 H per second.
    pub backward_root_fraction: f64,
    /// Mean per-frame pose change of the output over the reference's; a step's pose change is
    /// the mean over the rotating non-root joints (those the reference moves) of the rotation
    /// angle between consecutive frames. With source frames known, the reference's is its step
    /// at each played frame (so 1 means played at the source's speed, whichever part was
    /// chosen); otherwise its mean within its clips. Playing every second frame gives 2. Both
    /// 0 (nothing rotates): 1.
    pub tempo: f64,
    /// Output steps whose root moves (3-D distance) more than twice the reference's largest
    /// within-clip root step and more than 0.01 H: visible jumps of the whole body.
    pub root_teleports: usize,
    /// The reference's own figures at the frames the output plays (None: source frames
    /// unknown, the output scored against itself, or no step copied).
    pub played_source: Option<PlayedSource>,
}

/// The source's own per-frame figures where a re-sequence plays it, computed by the same
/// functions as the output's on the *played motion*: the source frames the output plays, in
/// its order, cut into clips at every jump (each copied run a clip of its own, each frame on
/// its source frame's floor). Copied steps count as often as played; jumps count nothing. A
/// verbatim section (no jump) is its own played motion, so its figures equal these exactly. A
/// figure of the output over this baseline is what the re-sequencing added (its jumps, blends
/// and corrections), whichever part of the clip was chosen: a request with no length that
/// plays the livelier half of a dance is compared with that half, not with the whole clip.
/// For a lengthened output that plays its source evenly it tends to the whole clip's figure.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlayedSource {
    /// Mean normalised step of the played motion (velocities inside each copied run).
    pub discontinuity_mean: f64,
    /// Mean contact-foot speed of the played motion, H per second (None: no foot joints, or
    /// no foot in contact over a copied step).
    pub foot_skate: Option<f64>,
    /// Fraction of the played motion's frames whose root moves against the facing (smoothed
    /// inside each copied run).
    pub backward_root_fraction: f64,
    /// Heading drift, degrees, of the source's facing as the output plays it: turned by the
    /// source's own turn over each copied step and by nothing over a jump (the turning of the
    /// played material alone; a verbatim copy of a section has that section's drift).
    pub heading_drift_degrees: f64,
}

#[derive(Debug, thiserror::Error, PartialEq)]
pub enum QualityError {
    #[error("tvwin must be at least 1 frame")]
    ZeroTvwin,
    #[error("foot height must be a finite number >= 0, not {0}")]
    FootHeight(f64),
    #[error("the {what} clip is not a consistent motion: {problem}")]
    InvalidMotion { what: &'static str, problem: String },
    #[error("the {what} clip has {frames} frame(s); the quality figures need at least 2")]
    TooShort { what: &'static str, frames: usize },
    #[error(
        "the reference clip does not move (its median frame-to-frame distance is 0), so the \
         discontinuity has no unit"
    )]
    StillReference,
    #[error(
        "no joint of the reference clip rotates (its mean frame-to-frame joint rotation is 0), \
         so the tempo has no unit"
    )]
    StillJoints,
    #[error("the output and reference skeletons differ ({0})")]
    SkeletonMismatch(String),
    #[error("{given} source frame numbers were given for {frames} output frames")]
    SourceFrames { given: usize, frames: usize },
    #[error("foot joint `{name}` is not in the skeleton (joints: {joints})")]
    FootMissing { name: String, joints: String },
    #[error("the two feet must be different joints, got `{0}` twice")]
    SameFoot(String),
    #[error(
        "the skeleton matches none of the joint naming profiles ({profiles}) for the Lee \
         weights; joints: {joints}"
    )]
    NoProfile { profiles: String, joints: String },
}

const CONTACT_FRACTION_OF_H: f64 = 0.05;
/// Heading drift compares the mean facing of this many seconds at each end.
const HEADING_SECONDS: f64 = 0.5;
/// Backward root: central difference over this many seconds each side.
const SMOOTHING_SECONDS: f64 = 0.1;
/// Backward root: frames slower than this (H per second) are standing, never backward.
const MOVING_FRACTION_OF_H: f64 = 0.05;
/// A teleport is a root step larger than this many times the reference's largest ...
const TELEPORT_FACTOR: f64 = 2.0;
/// ... and larger than this fraction of H.
const TELEPORT_FLOOR_FRACTION_OF_H: f64 = 0.01;
/// A joint whose rotation never moves further than this from its first frame does not
/// rotate (radians).
const STILL_JOINT_RADIANS: f64 = 1e-6;
/// Copied segments: the percentile reported.
const SEGMENT_PERCENTILE: f64 = 0.1;

fn joint_names(skeleton: &Skeleton) -> String {
    skeleton.joints.iter().map(|j| j.name.as_str()).collect::<Vec<_>>().join(", ")
}

/// The weighted joints `(index, weight)` of the first profile whose eight names all exist.
fn lee_joints(skeleton: &Skeleton) -> Result<(String, Vec<(usize, f64)>), QualityError> {
    if let Some((profile, found)) = profiles::find(skeleton) {
        // The root is never weighted: its rotation is the global orientation.
        let joints =
            found.into_iter().zip(profiles::TABLE1_WEIGHTS).filter(|&(k, _)| k != 0).collect();
        return Ok((profile.name.to_owned(), joints));
    }
    Err(QualityError::NoProfile { profiles: profiles::names(), joints: joint_names(skeleton) })
}

fn feet(
    skeleton: &Skeleton,
    given: Option<&[String; 2]>,
) -> Result<Option<[usize; 2]>, QualityError> {
    if let Some([l, r]) = given {
        if l == r {
            return Err(QualityError::SameFoot(l.clone()));
        }
        let find = |name: &String| {
            skeleton.joint_index(name).ok_or_else(|| QualityError::FootMissing {
                name: name.clone(),
                joints: joint_names(skeleton),
            })
        };
        return Ok(Some([find(l)?, find(r)?]));
    }
    Ok(profiles::PROFILES.iter().find_map(|p| {
        let [l, r] = p.feet;
        Some([skeleton.joint_index(l)?, skeleton.joint_index(r)?])
    }))
}

/// A Motion that validates has consistent shapes, unit rotations and finite values
/// (`Motion::validate`), which is all the figures need.
fn check(motion: &Motion, what: &'static str) -> Result<(), QualityError> {
    motion.validate().map_err(|problem| QualityError::InvalidMotion { what, problem })
}

fn sub3(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

fn sq3(a: [f64; 3], b: [f64; 3]) -> f64 {
    let d = sub3(a, b);
    d[0] * d[0] + d[1] * d[1] + d[2] * d[2]
}

/// The Lee distance (METHOD section 3, global degrees of freedom included, `nu_w = 1`)
/// between frames `t` and `t+1` of every step inside the ranges `[start, end)`, in order.
/// Velocities are forward differences inside the range, the backward one at its last frame.
fn step_distances(motion: &Motion, joints: &[(usize, f64)], ranges: &[(usize, usize)]) -> Vec<f64> {
    frame_steps(motion, joints, ranges).into_iter().flatten().collect()
}

/// [`step_distances`] indexed by frame: entry `t` is the step `t -> t+1` when both frames lie
/// in one range of at least 2 frames, None otherwise.
fn frame_steps(
    motion: &Motion,
    joints: &[(usize, f64)],
    ranges: &[(usize, usize)],
) -> Vec<Option<f64>> {
    let h = motion.height;
    let r = |f: usize| {
        let p = motion.root_positions[f];
        [p[0] / h, p[1] / h, p[2] / h]
    };
    let q = |f: usize, k: usize| -> Quat { motion.rotation(f, k) };
    let mut out = vec![None; motion.frames];
    for &(s, e) in ranges {
        if e < s + 2 {
            continue;
        }
        // (from, to) of each frame's finite difference.
        let pair = |i: usize| if i + 1 < e { (i, i + 1) } else { (i - 1, i) };
        let root_vel = |i: usize| {
            let (a, b) = pair(i);
            sub3(r(b), r(a))
        };
        let ang_vel = |i: usize, k: usize| {
            let (a, b) = pair(i);
            quat::log(quat::fold(quat::relative(q(a, k), q(b, k))))
        };
        for (t, slot) in out.iter_mut().enumerate().take(e - 1).skip(s) {
            let mut pose = sq3(r(t), r(t + 1));
            let mut vel = sq3(root_vel(t), root_vel(t + 1));
            for &(k, w) in joints {
                // |log(fold(q_j^-1 q_i))| = arccos(|q_i . q_j|).
                let angle = quat::dot(q(t, k), q(t + 1, k)).abs().clamp(0.0, 1.0).acos();
                pose += w * angle * angle;
                vel += w * sq3(ang_vel(t, k), ang_vel(t + 1, k));
            }
            *slot = Some(pose + vel);
        }
    }
    out
}

pub(crate) fn clip_ranges(motion: &Motion) -> Vec<(usize, usize)> {
    reseq_artifacts::clips::ranges(&motion.clip_starts, motion.frames)
}

fn median(mut values: Vec<f64>) -> f64 {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    match n {
        0 => 0.0,
        _ if n % 2 == 1 => values[n / 2],
        _ => 0.5 * (values[n / 2 - 1] + values[n / 2]),
    }
}

fn mean(values: &[f64]) -> f64 {
    values.iter().sum::<f64>() / values.len() as f64
}

/// The floor-plane facing of frame `t`: the root's local +Z in the world, projected on X-Z and
/// normalised; None when the projection (almost) vanishes.
fn facing(motion: &Motion, t: usize) -> Option<[f64; 2]> {
    let z = quat::rotate(motion.rotation(t, 0), [0.0, 0.0, 1.0]);
    let len = z[0].hypot(z[2]);
    (len > 1e-6).then(|| [z[0] / len, z[2] / len])
}

fn root_sliding(motion: &Motion) -> f64 {
    let dt = motion.frame_time;
    let speeds: Vec<f64> = (0..motion.frames - 1)
        .map(|t| {
            let d = sub3(motion.root_positions[t + 1], motion.root_positions[t]);
            facing(motion, t).map_or(0.0, |f| (-(d[0] * f[0] + d[2] * f[1])).max(0.0) / dt)
        })
        .collect();
    mean(&speeds) / motion.height
}

/// Per frame, the two feet's positions (left, right; Y up) and the floor under the frame.
type FeetOnFloor = (Vec<[[f64; 3]; 2]>, Vec<f64>);

/// The two feet's positions (left, right) at every frame, Y up.
fn foot_positions(motion: &Motion, feet: [usize; 2]) -> Vec<[[f64; 3]; 2]> {
    (0..motion.frames)
        .map(|f| {
            let p = motion_pose(motion, f);
            [p.joints[feet[0]], p.joints[feet[1]]]
        })
        .collect()
}

/// Per frame, the floor its feet are measured from ([`reseq_artifacts::floor`]: the lowest foot
/// within 1 s in its clip; capture floors are not level).
fn local_floors(
    positions: &[[[f64; 3]; 2]],
    ranges: &[(usize, usize)],
    frame_time: f64,
) -> Vec<f64> {
    let lowest: Vec<f64> = positions.iter().map(|p| p[0][1].min(p[1][1])).collect();
    floor::local_floors(&lowest, ranges, floor::half_window(frame_time))
}

/// Per step `t -> t+1` (entry `t`) and per foot, the foot's horizontal speed in file units per
/// second when it is in contact at both frames (within `threshold` of that frame's floor),
/// None otherwise and for the last frame of each range (no step leaves a clip).
fn contact_speeds(
    positions: &[[[f64; 3]; 2]],
    floors: &[f64],
    ranges: &[(usize, usize)],
    threshold: f64,
    dt: f64,
) -> Vec<[Option<f64>; 2]> {
    let contact = |t: usize, k: usize| positions[t][k][1] <= floors[t] + threshold;
    let mut out = vec![[None; 2]; positions.len()];
    for &(s, e) in ranges {
        for t in s..e.saturating_sub(1) {
            out[t] = [0, 1].map(|k| {
                let (a, b) = (positions[t][k], positions[t + 1][k]);
                (contact(t, k) && contact(t + 1, k)).then(|| (b[0] - a[0]).hypot(b[2] - a[2]) / dt)
            });
        }
    }
    out
}

/// Mean of the contact speeds in H per second; None when no foot is ever in contact over a
/// whole step.
fn skate_of(speeds: &[[Option<f64>; 2]], height: f64) -> Option<f64> {
    let v: Vec<f64> = speeds.iter().flatten().flatten().copied().collect();
    (!v.is_empty()).then(|| mean(&v) / height)
}

/// The joints whose rotation counts as pose, for coverage and tempo: every joint with a
/// rotation channel except a root (a joint without a parent, whose rotation is the global
/// orientation), and only those whose rotation changes somewhere in the reference (by more
/// than 1e-6 rad from its first frame). Joints the reference never moves (the 26 finger and
/// toe joints of the cgspeed skeleton, out of 42) would only dilute the mean angle, making a
/// fixed threshold mean different things on different skeletons.
fn rotating_joints(reference: &Motion) -> Vec<usize> {
    let rotates = |j: &reseq_artifacts::Joint| j.channels.iter().any(|c| c.is_rotation());
    let moves = |k: usize| {
        let first = reference.rotation(0, k);
        (1..reference.frames).any(|t| {
            2.0 * quat::dot(first, reference.rotation(t, k)).abs().min(1.0).acos()
                > STILL_JOINT_RADIANS
        })
    };
    reference
        .skeleton
        .joints
        .iter()
        .enumerate()
        .filter(|&(k, j)| j.parent.is_some() && rotates(j) && moves(k))
        .map(|(k, _)| k)
        .collect()
}

/// Mean over `joints` of the rotation angle `2 acos(|q1 . q2|)` between frame `f` of `a` and
/// frame `g` of `b`, radians (0 with no joints).
fn pose_angle(a: &Motion, f: usize, b: &Motion, g: usize, joints: &[usize]) -> f64 {
    if joints.is_empty() {
        return 0.0;
    }
    let total: f64 = joints
        .iter()
        .map(|&k| 2.0 * quat::dot(a.rotation(f, k), b.rotation(g, k)).abs().min(1.0).acos())
        .sum();
    total / joints.len() as f64
}

/// The mean over `frames` of the reference's pose step from each frame to the next in its clip
/// (from the one before, at a clip's last frame).
fn played_pace(reference: &Motion, joints: &[usize], frames: &[usize]) -> f64 {
    let ranges = clip_ranges(reference);
    let step = |f: usize| {
        let end = ranges.iter().find(|&&(s, e)| s <= f && f < e).map_or(reference.frames, |r| r.1);
        let start = ranges.iter().find(|&&(s, e)| s <= f && f < e).map_or(0, |r| r.0);
        if f + 1 < end {
            pose_angle(reference, f, reference, f + 1, joints)
        } else if f > start {
            pose_angle(reference, f - 1, reference, f, joints)
        } else {
            0.0
        }
    };
    mean(&frames.iter().map(|&f| step(f)).collect::<Vec<_>>())
}

/// Segment lengths in frames: maximal runs of consecutive source frames, broken also where
/// a run would step onto the first frame of a reference clip.
fn segments(source_frames: &[usize], clip_starts: &[usize]) -> Vec<usize> {
    let mut runs = Vec::new();
    let mut len = 0usize;
    for (t, &f) in source_frames.iter().enumerate() {
        let continues =
            t > 0 && source_frames[t - 1].checked_add(1) == Some(f) && !clip_starts.contains(&f);
        if !continues && len > 0 {
            runs.push(len);
            len = 0;
        }
        len += 1;
    }
    if len > 0 {
        runs.push(len);
    }
    runs
}

/// The nearest-rank percentile `p` (0..=1] of `values`: the `ceil(p N)`-th smallest.
fn nearest_rank(mut values: Vec<f64>, p: f64) -> Option<f64> {
    values.sort_by(f64::total_cmp);
    let n = values.len();
    let rank = ((p * n as f64).ceil() as usize).clamp(1, n.max(1));
    values.get(rank - 1).copied()
}

/// Heading drift, degrees in [0, 180] (see [`Quality::heading_drift_degrees`]).
fn heading_drift(motion: &Motion) -> f64 {
    let facings: Vec<Option<[f64; 2]>> = (0..motion.frames).map(|t| facing(motion, t)).collect();
    drift_of(&facings, motion.frame_time)
}

/// The heading drift (see [`Quality::heading_drift_degrees`]) of per-frame facings at frame
/// time `dt`.
fn drift_of(facings: &[Option<[f64; 2]>], dt: f64) -> f64 {
    let n = facings.len();
    let k = if n as f64 * dt < 1.0 {
        (n / 4).max(1)
    } else {
        ((HEADING_SECONDS / dt).round() as usize).clamp(1, n)
    };
    let mean_facing = |range: std::ops::Range<usize>| {
        facings[range].iter().flatten().fold([0.0, 0.0], |s, f| [s[0] + f[0], s[1] + f[1]])
    };
    let a = mean_facing(0..k);
    let b = mean_facing(n - k..n);
    if a[0].hypot(a[1]) < 1e-9 || b[0].hypot(b[1]) < 1e-9 {
        return 0.0;
    }
    let cross = a[0] * b[1] - a[1] * b[0];
    let dot = a[0] * b[0] + a[1] * b[1];
    cross.abs().atan2(dot).to_degrees()
}

/// The facings of the source as the output plays it: the source's facing at the first frame,
/// turned by the source's own turn over each copied step (`copied(t)`: output step `t -> t+1`
/// plays source step `s[t] -> s[t] + 1`) and by nothing over a jump, so that its drift is the
/// turning of the played material alone. None where the source's facing vanishes.
fn played_facings(
    reference: &Motion,
    s: &[usize],
    copied: impl Fn(usize) -> bool,
) -> Vec<Option<[f64; 2]>> {
    let angle = |f: usize| facing(reference, f).map(|v| v[1].atan2(v[0]));
    let mut theta = angle(s[0]).unwrap_or(0.0);
    let mut out = vec![angle(s[0]).map(|_| [theta.cos(), theta.sin()])];
    for t in 1..s.len() {
        if copied(t - 1) {
            if let (Some(a), Some(b)) = (angle(s[t - 1]), angle(s[t])) {
                let d = b - a;
                theta += d.sin().atan2(d.cos());
            }
        }
        out.push(angle(s[t]).map(|_| [theta.cos(), theta.sin()]));
    }
    out
}

/// Backward root fraction (see [`Quality::backward_root_fraction`]).
fn backward_root_fraction(motion: &Motion) -> f64 {
    let backward = backward_root_frames(motion).into_iter().filter(|&b| b).count();
    backward as f64 / motion.frames as f64
}

/// Per frame, whether its root moves against the facing (see
/// [`Quality::backward_root_fraction`]); the smoothing window stays inside the frame's clip, and
/// a frame alone in its clip has no velocity (never backward).
fn backward_root_frames(motion: &Motion) -> Vec<bool> {
    let dt = motion.frame_time;
    let k = ((SMOOTHING_SECONDS / dt).round() as usize).max(1);
    let min_speed = MOVING_FRACTION_OF_H * motion.height;
    let mut out = vec![false; motion.frames];
    for (s, e) in clip_ranges(motion) {
        for (t, slot) in out.iter_mut().enumerate().take(e).skip(s) {
            let (lo, hi) = (t.saturating_sub(k).max(s), (t + k).min(e - 1));
            if hi == lo {
                continue;
            }
            let d = sub3(motion.root_positions[hi], motion.root_positions[lo]);
            let time = (hi - lo) as f64 * dt;
            let speed = d[0].hypot(d[2]) / time;
            *slot = speed > min_speed
                && facing(motion, t).is_some_and(|f| d[0] * f[0] + d[2] * f[1] < 0.0);
        }
    }
    out
}

/// Mean pose change per step over the steps inside `ranges`.
fn mean_pose_step(motion: &Motion, joints: &[usize], ranges: &[(usize, usize)]) -> f64 {
    let steps: Vec<f64> = ranges
        .iter()
        .flat_map(|&(s, e)| {
            (s..e.saturating_sub(1)).map(|t| pose_angle(motion, t, motion, t + 1, joints))
        })
        .collect();
    if steps.is_empty() {
        0.0
    } else {
        mean(&steps)
    }
}

/// Root teleports (see [`Quality::root_teleports`]).
fn root_teleports(output: &Motion, reference: &Motion) -> usize {
    let step = |m: &Motion, t: usize| sq3(m.root_positions[t], m.root_positions[t + 1]).sqrt();
    let largest = clip_ranges(reference)
        .iter()
        .flat_map(|&(s, e)| (s..e.saturating_sub(1)).map(|t| step(reference, t)))
        .fold(0.0, f64::max);
    let limit = (TELEPORT_FACTOR * largest).max(TELEPORT_FLOOR_FRACTION_OF_H * reference.height);
    clip_ranges(output)
        .iter()
        .flat_map(|&(s, e)| s..e.saturating_sub(1))
        .filter(|&t| step(output, t) > limit)
        .count()
}

/// The quality figures of `output` (METHOD section 9).
///
/// `source_frames`, when known, gives each output frame's source frame number (a path's
/// frames) and enables jumps and backward steps. `reference` is the clip whose median
/// frame-to-frame Lee distance is the discontinuity's unit: the source clip when scoring a
/// re-sequence, `output` itself when scoring a file alone. Both must share one skeleton.
pub fn quality(
    output: &Motion,
    source_frames: Option<&[usize]>,
    reference: &Motion,
    settings: &QualitySettings,
) -> Result<Quality, QualityError> {
    if settings.tvwin == Some(0) {
        return Err(QualityError::ZeroTvwin);
    }
    if let Some(h) = settings.foot_height {
        if !(h.is_finite() && h >= 0.0) {
            return Err(QualityError::FootHeight(h));
        }
    }
    check(output, "output")?;
    check(reference, "reference")?;
    if output.frames < 2 {
        return Err(QualityError::TooShort { what: "output", frames: output.frames });
    }
    let names = |s: &Skeleton| s.joints.iter().map(|j| j.name.clone()).collect::<Vec<_>>();
    if names(&output.skeleton) != names(&reference.skeleton) {
        return Err(QualityError::SkeletonMismatch(format!(
            "{} joints against {}, or different names",
            output.joint_count(),
            reference.joint_count()
        )));
    }
    if let Some(s) = source_frames {
        if s.len() != output.frames {
            return Err(QualityError::SourceFrames { given: s.len(), frames: output.frames });
        }
    }
    // Every figure below takes Y as up: a Z-up clip is scored through its Y-up view.
    // A clip scored against itself stays one motion (the checks below compare pointers).
    let same = std::ptr::eq(output, reference);
    let output_view = output.y_up();
    let reference_view = (!same).then(|| reference.y_up());
    let output: &Motion = &output_view;
    let reference: &Motion = reference_view.as_deref().unwrap_or(output);
    let feet_found = feet(&output.skeleton, settings.feet.as_ref())?;
    let (profile, joints) = lee_joints(&output.skeleton)?;

    let tvwin =
        settings.tvwin.unwrap_or_else(|| reseq_artifacts::tvwin::default_tvwin(output.frame_time));
    let (jumps, backward_steps) = match source_frames {
        Some(s) => {
            let jumps = s.windows(2).filter(|w| Some(w[1]) != w[0].checked_add(1)).count();
            let back =
                s.windows(2).filter(|w| w[1] < w[0] && w[1] >= w[0].saturating_sub(tvwin)).count();
            (Some(jumps), Some(back))
        }
        None => (None, None),
    };

    let reference_frame_steps = frame_steps(reference, &joints, &clip_ranges(reference));
    let reference_steps: Vec<f64> = reference_frame_steps.iter().flatten().copied().collect();
    if reference_steps.is_empty() {
        return Err(QualityError::TooShort { what: "reference", frames: reference.frames });
    }
    let unit = median(reference_steps);
    if unit <= 0.0 {
        return Err(QualityError::StillReference);
    }
    // A clip scored against itself has its steps already.
    let output_steps = if same {
        reference_frame_steps.iter().flatten().copied().collect()
    } else {
        step_distances(output, &joints, &clip_ranges(output))
    };
    let steps: Vec<f64> = output_steps.iter().map(|d| d / unit).collect();
    let discontinuity_max = steps.iter().copied().fold(0.0, f64::max);

    let foot_height = settings.foot_height.unwrap_or(CONTACT_FRACTION_OF_H * output.height);
    // Source frames that all lie in the reference: the output plays them.
    let played_frames = source_frames.filter(|s| !same && s.iter().all(|&f| f < reference.frames));
    // The feet's positions and floors, the reference's first: an output frame that plays a
    // source frame is measured from that frame's floor, so that a copied section has exactly
    // the source's contacts there (its own lowest foot, when it misses the clip's lowest
    // frame, would be higher and take lift-off for contact).
    let reference_feet = feet_found.filter(|_| same || played_frames.is_some()).map(|f| {
        let positions = foot_positions(reference, f);
        let floors = local_floors(&positions, &clip_ranges(reference), reference.frame_time);
        (positions, floors)
    });
    // A clip scored against itself has its feet already.
    let own_feet = feet_found.filter(|_| !same).map(|f| {
        let positions = foot_positions(output, f);
        let floors = match (played_frames, &reference_feet) {
            (Some(s), Some((_, reference_floors))) => {
                s.iter().map(|&f| reference_floors[f]).collect()
            }
            // Frames of unknown origin stand on their own floor.
            _ => local_floors(&positions, &clip_ranges(output), output.frame_time),
        };
        (positions, floors)
    });
    let output_feet = if same { reference_feet.as_ref() } else { own_feet.as_ref() };
    let (foot_skate, foot_skate_note) = match output_feet {
        None => (
            None,
            Some(format!(
                "no foot joints found (looked for {}); name them to score foot skate",
                profiles::PROFILES.iter().map(|p| p.feet.join("/")).collect::<Vec<_>>().join(", ")
            )),
        ),
        Some((positions, floors)) => {
            let speeds = contact_speeds(
                positions,
                floors,
                &clip_ranges(output),
                foot_height,
                output.frame_time,
            );
            match skate_of(&speeds, output.height) {
                Some(v) => (Some(v), None),
                None => (None, Some("no foot stays in contact over a whole step".to_owned())),
            }
        }
    };
    let feet = feet_found.map(|f| f.map(|k| output.skeleton.joints[k].name.clone()));

    let rotating = rotating_joints(reference);
    let reference_pace = match source_frames {
        // The source's own pace at the frames the output plays: tempo then measures speed
        // (skipped or stretched frames), not which part of the clip was chosen (a lengthened
        // start-walk-stop clip loops its walk, which moves more than its standing).
        Some(s) if output.frames > 1 && s.iter().all(|&f| f < reference.frames) => {
            played_pace(reference, &rotating, &s[..s.len() - 1])
        }
        _ => mean_pose_step(reference, &rotating, &clip_ranges(reference)),
    };
    let output_pace = mean_pose_step(output, &rotating, &clip_ranges(output));
    let tempo = if reference_pace > 0.0 {
        output_pace / reference_pace
    } else if output_pace == 0.0 {
        1.0
    } else {
        return Err(QualityError::StillJoints);
    };
    let lengths = source_frames.map(|s| {
        segments(s, &reference.clip_starts)
            .into_iter()
            .map(|l| l as f64 * output.frame_time)
            .collect::<Vec<f64>>()
    });
    let played_source = played_frames.and_then(|s| {
        let copied = |t: usize| {
            reference_frame_steps[s[t]].is_some() && s[t].checked_add(1) == Some(s[t + 1])
        };
        played_source(reference, s, &copied, &joints, unit, reference_feet.as_ref(), foot_height)
    });
    let segment_mean_seconds = lengths.as_deref().map(mean);
    let segment_p10_seconds = lengths.and_then(|l| nearest_rank(l, SEGMENT_PERCENTILE));

    Ok(Quality {
        frames: output.frames,
        jumps,
        backward_steps,
        discontinuity_mean: mean(&steps),
        discontinuity_max,
        root_sliding: root_sliding(output),
        foot_skate,
        foot_skate_note,
        tvwin,
        feet,
        foot_height,
        profile,
        reference_median: unit,
        segment_mean_seconds,
        segment_p10_seconds,
        // A clip scored against itself (a source's own baseline) covers every window of
        // itself at distance 0: the all-windows search would only confirm it.
        coverage: if std::ptr::eq(output, reference) {
            1.0
        } else {
            coverage::coverage(output, reference, &rotating)
        },
        coverage_threshold: COVERAGE_THRESHOLD,
        heading_drift_degrees: heading_drift(output),
        backward_root_fraction: backward_root_fraction(output),
        tempo,
        root_teleports: root_teleports(output, reference),
        played_source,
    })
}

/// The reference's frames `s` as one motion whose clips are the copied runs: a clip breaks
/// after every output step `t` that is not `copied(t)`. Scored by the same functions as the
/// output, it is what the output would be had every jump been a cut.
fn played_motion(reference: &Motion, s: &[usize], copied: &dyn Fn(usize) -> bool) -> Motion {
    let j = reference.joint_count();
    let c = reference.skeleton.channel_count();
    let gather = |width: usize, f: usize| f * width..(f + 1) * width;
    Motion {
        sources: reference.sources.clone(),
        skeleton: reference.skeleton.clone(),
        frame_time: reference.frame_time,
        frames: s.len(),
        channels: s
            .iter()
            .flat_map(|&f| reference.channels[gather(c, f)].iter().copied())
            .collect(),
        value_text: reseq_artifacts::ValueText {
            exponents: reference.value_text.exponents,
            computed_rows: Vec::new(),
        },
        rotations: s
            .iter()
            .flat_map(|&f| reference.rotations[gather(j, f)].iter().copied())
            .collect(),
        root_positions: s.iter().map(|&f| reference.root_positions[f]).collect(),
        height: reference.height,
        clip_starts: std::iter::once(0)
            .chain((0..s.len() - 1).filter(|&t| !copied(t)).map(|t| t + 1))
            .collect(),
        source_frames: s
            .iter()
            .map(|&f| reference.source_frames.get(f).copied().unwrap_or(f))
            .collect(),
        lead_in_dropped: Vec::new(),
        every: reference.every,
        up: reference.up,
        up_given: reference.up_given,
    }
}

/// [`PlayedSource`] of an output that plays the reference's frames `s`, its step `t -> t+1`
/// copying the source's step `s[t] -> s[t] + 1` where `copied(t)`: the output's own figures
/// computed on [`played_motion`] (each reference frame measured from its own floor, from
/// `reference_feet`). A verbatim section (no jump) is its played motion, so its figures equal
/// these. None when no step is copied.
fn played_source(
    reference: &Motion,
    s: &[usize],
    copied: &dyn Fn(usize) -> bool,
    joints: &[(usize, f64)],
    unit: f64,
    reference_feet: Option<&FeetOnFloor>,
    foot_height: f64,
) -> Option<PlayedSource> {
    if !(0..s.len() - 1).any(copied) {
        return None;
    }
    let played = played_motion(reference, s, copied);
    let ranges = clip_ranges(&played);
    let disc: Vec<f64> =
        step_distances(&played, joints, &ranges).iter().map(|d| d / unit).collect();
    let foot_skate = reference_feet.and_then(|(positions, floors)| {
        let positions: Vec<[[f64; 3]; 2]> = s.iter().map(|&f| positions[f]).collect();
        let floors: Vec<f64> = s.iter().map(|&f| floors[f]).collect();
        let speeds = contact_speeds(&positions, &floors, &ranges, foot_height, played.frame_time);
        skate_of(&speeds, played.height)
    });
    let heading_drift_degrees =
        drift_of(&played_facings(reference, s, copied), reference.frame_time);
    Some(PlayedSource {
        heading_drift_degrees,
        discontinuity_mean: mean(&disc),
        foot_skate,
        backward_root_fraction: backward_root_fraction(&played),
    })
}

#[cfg(test)]
mod tests;
