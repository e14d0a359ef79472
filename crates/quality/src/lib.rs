//! Motion-quality figures (METHOD section 9): numbers for "looks smoother".
//!
//! Every figure is computed on the output as a clip in its own right, from its own
//! frame-to-frame differences, so the same function scores a re-sequence, its source clip, or
//! another tool's BVH. The output is always taken as ONE clip (a re-sequence is one); the
//! reference's clip boundaries are respected (no step is taken across a concatenation).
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
//! - **Contact**: a foot is in contact during step `t -> t+1` when its height is within
//!   `foot_height` of the lowest foot height of the clip (both feet, all frames) at both `t` and
//!   `t+1`. Default `foot_height = 0.05 H`.

// Naming profiles and Table 1 weights, shared by the metric stage and the quality figures.
use reseq_artifacts::kinematics::motion_pose;
use reseq_artifacts::profiles;
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{Motion, Payload, Skeleton};
use serde::Serialize;

/// Settings of the quality figures; `Default` is every automatic choice.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct QualitySettings {
    /// Window of a backward step, in source frames. None: `floor(0.15 s / dt)`, at least 1
    /// (the graph stage's default, with its 1e-9 rounding allowance).
    pub tvwin: Option<usize>,
    /// Contact threshold above the clip's lowest foot height, file units. None: `0.05 H`.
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
    /// The contact threshold used, file units above the lowest foot height.
    pub foot_height: f64,
    /// The naming profile that gave the Lee weights.
    pub profile: String,
    /// The reference's median frame-to-frame Lee distance (the discontinuity's unit).
    pub reference_median: f64,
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
    let h = motion.height;
    let r = |f: usize| {
        let p = motion.root_positions[f];
        [p[0] / h, p[1] / h, p[2] / h]
    };
    let q = |f: usize, k: usize| -> Quat { motion.rotation(f, k) };
    let mut out = Vec::new();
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
        for t in s..e - 1 {
            let mut pose = sq3(r(t), r(t + 1));
            let mut vel = sq3(root_vel(t), root_vel(t + 1));
            for &(k, w) in joints {
                // |log(fold(q_j^-1 q_i))| = arccos(|q_i . q_j|).
                let angle = quat::dot(q(t, k), q(t + 1, k)).abs().clamp(0.0, 1.0).acos();
                pose += w * angle * angle;
                vel += w * sq3(ang_vel(t, k), ang_vel(t + 1, k));
            }
            out.push(pose + vel);
        }
    }
    out
}

fn clip_ranges(motion: &Motion) -> Vec<(usize, usize)> {
    let n = motion.frames;
    let starts = &motion.clip_starts;
    let ends = starts.iter().skip(1).copied().chain(std::iter::once(n));
    starts.iter().copied().zip(ends).collect()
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

/// Mean horizontal speed of the feet in contact, in H per second; None when no foot is ever
/// in contact over a whole step.
fn foot_skate(motion: &Motion, feet: [usize; 2], threshold: f64) -> Option<f64> {
    let positions: Vec<[[f64; 3]; 2]> = (0..motion.frames)
        .map(|f| {
            let p = motion_pose(motion, f);
            [p.joints[feet[0]], p.joints[feet[1]]]
        })
        .collect();
    let lowest = positions.iter().flatten().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let contact = |p: [f64; 3]| p[1] <= lowest + threshold;
    let mut speeds = Vec::new();
    for w in positions.windows(2) {
        for (&a, &b) in w[0].iter().zip(&w[1]) {
            if contact(a) && contact(b) {
                speeds.push((b[0] - a[0]).hypot(b[2] - a[2]) / motion.frame_time);
            }
        }
    }
    (!speeds.is_empty()).then(|| mean(&speeds) / motion.height)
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
    let feet_found = feet(&output.skeleton, settings.feet.as_ref())?;
    let (profile, joints) = lee_joints(&output.skeleton)?;

    let tvwin = settings
        .tvwin
        .unwrap_or_else(|| ((0.15 / output.frame_time + 1e-9).floor() as usize).max(1));
    let (jumps, backward_steps) = match source_frames {
        Some(s) => {
            let jumps = s.windows(2).filter(|w| Some(w[1]) != w[0].checked_add(1)).count();
            let back =
                s.windows(2).filter(|w| w[1] < w[0] && w[1] >= w[0].saturating_sub(tvwin)).count();
            (Some(jumps), Some(back))
        }
        None => (None, None),
    };

    let reference_steps = step_distances(reference, &joints, &clip_ranges(reference));
    if reference_steps.is_empty() {
        return Err(QualityError::TooShort { what: "reference", frames: reference.frames });
    }
    let unit = median(reference_steps);
    if unit <= 0.0 {
        return Err(QualityError::StillReference);
    }
    let steps: Vec<f64> =
        step_distances(output, &joints, &[(0, output.frames)]).iter().map(|d| d / unit).collect();
    let discontinuity_max = steps.iter().copied().fold(0.0, f64::max);

    let foot_height = settings.foot_height.unwrap_or(CONTACT_FRACTION_OF_H * output.height);
    let (foot_skate, foot_skate_note) = match feet_found {
        None => (
            None,
            Some(format!(
                "no foot joints found (looked for {}); name them to score foot skate",
                profiles::PROFILES.iter().map(|p| p.feet.join("/")).collect::<Vec<_>>().join(", ")
            )),
        ),
        Some(f) => match foot_skate(output, f, foot_height) {
            Some(v) => (Some(v), None),
            None => (None, Some("no foot stays in contact over a whole step".to_owned())),
        },
    };
    let feet = feet_found.map(|f| f.map(|k| output.skeleton.joints[k].name.clone()));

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
    })
}

#[cfg(test)]
mod tests;
