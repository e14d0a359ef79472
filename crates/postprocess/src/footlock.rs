//! Footskate cleanup (METHOD section 8; Kovar, Schreiner & Gleicher 2002): on output frames
//! whose source frame has a foot in contact, that foot is held where it was planted by a
//! two-bone IK on its leg, and let go smoothly.
//!
//! - **Feet** are found by naming profile ([`PROFILES`]): the first profile whose two foot
//!   names both exist. The leg is the foot, its parent (knee / shin) and that joint's parent
//!   (hip / thigh); the three must rotate with one channel per axis (so that a computed
//!   rotation can be written) and the two legs must not share a joint. No profile: nothing
//!   is done.
//! - **Contact** of a foot at output frame `t` is read from the SOURCE frame `frames[t]`: the
//!   foot is within [`CONTACT_HEIGHT`] `H` of the floor under that frame (the lowest foot
//!   within 1 s in its clip, [`reseq_artifacts::floor`]: the quality figure's rule) and its horizontal speed there (central difference
//!   inside the frame's clip, one-sided at a clip's ends) is below [`CONTACT_SPEED`] `H`/s.
//!   The height test alone would also plant a foot that is still low but already sliding
//!   through heel strike or toe-off; holding those would drag the leg. A **contact run** is
//!   a maximal run of output frames in contact.
//! - **Target**: during a run the foot's floor-plane position (X, Z) is held at its output
//!   position on the run's first frame; its height is the current frame's. The ankle rises
//!   and falls a little inside a contact (heel roll, the root's bounce), and that height is
//!   right in the output already (re-integration keeps source heights); skate is horizontal.
//!   The held point is on a leash: when the foot would be more than [`LEASH`] `H` from it
//!   (a long contact in which the source's own ankle travels, e.g. rolling onto the toes),
//!   the point is pulled along to that distance, so a correction stays small and the foot
//!   then moves no faster than the source moves it.
//! - **IK** (`two_bone`): the knee turns about its hinge (estimated from the source, see
//!   `hinge`) until the hip-to-foot distance is the target's (clamped to `REACH` of the
//!   longest the hinge allows, softly within `SOFT` of it), then the whole leg turns about
//!   the hip onto the target
//!   direction, twisted about it so that the knee keeps its side of the hip-foot line (the
//!   pole: the current knee). The foot's local rotation is set so that its world
//!   orientation is unchanged.
//! - **Release**: the correction starts at zero (the target is where the foot was on the
//!   run's first frame), so it fades in by itself. After the run's last frame the last
//!   correction (per leg joint the local offset `q_ik * q^-1`) is slerped to the identity
//!   over [`RELEASE_SECONDS`] with a smoothstep weight, so there is no pop. A run that
//!   starts while a release is under way keeps releasing, and the IK corrects from there.
//!
//! Frames where nothing moves a foot (no contact, no release under way, or a horizontal
//! correction below `1e-9 H`) are left as they were: a frame copied from the source stays
//! copied.

use super::{scale, sub, Pose};
use reseq_artifacts::euler::rotation_order;
use reseq_artifacts::floor;
use reseq_artifacts::kinematics;
use reseq_artifacts::profiles::PROFILES;
use reseq_artifacts::quat::{self, Quat};
use reseq_artifacts::{Motion, Skeleton};

/// A foot is low enough for contact within this many `H` of the floor under the frame (the
/// quality figure's threshold).
pub const CONTACT_HEIGHT: f64 = 0.05;
/// A foot is still enough for contact below this horizontal speed, `H` per second. Measured
/// on default runs of 131_01_max, 16_15, 60_01 and 05_20: at 0.1 or 0.15 too few frames are
/// held (131_01_max keeps 1.23-1.26x its source's foot skate; 1.14x at 0.25), at 0.4 the
/// corrections reach 0.3 rad at the hip and the discontinuity of 16_15 grows sixfold.
pub const CONTACT_SPEED: f64 = 0.25;
/// The largest turn (radians) a locking correction may give one leg joint in one frame; an IK
/// solution beyond it is a flip of the leg (seen as 173-180 degree hip twists with the paper's
/// paths, whose jumps land anywhere), and the foot is re-held where it is instead.
const MAX_CORRECTION: f64 = 0.2;
/// The time over which a correction is let go after a contact run.
pub const RELEASE_SECONDS: f64 = 0.1;
/// The farthest a held foot is kept from where the motion would put it, `H` (about 3.5 cm on
/// a 1.75 m skeleton): beyond that the held point follows the foot. It bounds a correction
/// (hip corrections at most 0.14 rad on the clips above, 0.32 rad without it) at almost no
/// cost in foot skate.
pub const LEASH: f64 = 0.02;
/// The farthest the IK stretches a leg, as a fraction of the longest its knee allows.
pub const REACH: f64 = 0.999;
/// The IK is soft this fraction of the longest reach short of `REACH` (`two_bone`).
pub const SOFT: f64 = 0.01;

/// One leg: joint indices of hip (thigh), knee (shin) and foot (ankle).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub(crate) struct Leg {
    pub hip: usize,
    pub knee: usize,
    pub foot: usize,
}

impl Leg {
    fn joints(&self) -> [usize; 3] {
        [self.hip, self.knee, self.foot]
    }
}

/// The two legs (left, right) by naming profile, or None (see the module docs).
pub(crate) fn legs(skeleton: &Skeleton) -> Option<[Leg; 2]> {
    let feet = PROFILES.iter().find_map(|p| {
        let [l, r] = p.feet;
        Some([skeleton.joint_index(l)?, skeleton.joint_index(r)?])
    })?;
    let leg = |foot: usize| {
        let knee = skeleton.joints[foot].parent?;
        let hip = skeleton.joints[knee].parent?;
        Some(Leg { hip, knee, foot })
    };
    let legs = [leg(feet[0])?, leg(feet[1])?];
    let writable =
        legs.iter().flat_map(|l| l.joints()).all(|j| rotation_order(&skeleton.joints[j]).is_some());
    let [a, b] = legs.map(|l| l.joints());
    let disjoint = a.iter().all(|j| !b.contains(j));
    (writable && disjoint).then_some(legs)
}

fn dot3(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[1] * b[2] - a[2] * b[1], a[2] * b[0] - a[0] * b[2], a[0] * b[1] - a[1] * b[0]]
}

fn unit(v: [f64; 3]) -> Option<[f64; 3]> {
    let n = quat::norm3(v);
    (n > 1e-12).then(|| [v[0] / n, v[1] / n, v[2] / n])
}

fn add_scaled(a: [f64; 3], b: [f64; 3], s: f64) -> [f64; 3] {
    [a[0] + b[0] * s, a[1] + b[1] * s, a[2] + b[2] * s]
}

/// `v` without its component along the unit `axis`.
fn perpendicular(v: [f64; 3], axis: [f64; 3]) -> [f64; 3] {
    add_scaled(v, axis, -dot3(v, axis))
}

/// The world rotation of joint `j`: the product of the local rotations from the root down.
fn world_rotation(skeleton: &Skeleton, rot: &[Quat], j: usize) -> Quat {
    let mut q = rot[j];
    let mut at = skeleton.joints[j].parent;
    while let Some(p) = at {
        q = quat::mul(rot[p], q);
        at = skeleton.joints[p].parent;
    }
    q
}

/// The shortest rotation taking the unit vector `a` onto the unit vector `b`.
fn arc(a: [f64; 3], b: [f64; 3]) -> Quat {
    let c = dot3(a, b);
    if c < -1.0 + 1e-12 {
        // Opposite: a half turn about any axis perpendicular to `a`.
        let pick = if a[0].abs() < 0.9 { [1.0, 0.0, 0.0] } else { [0.0, 1.0, 0.0] };
        let axis = unit(cross(a, pick)).unwrap_or([0.0, 0.0, 1.0]);
        return [0.0, axis[0], axis[1], axis[2]];
    }
    let x = cross(a, b);
    quat::normalize([1.0 + c, x[0], x[1], x[2]])
}

/// The world position of joint `j` for `pose`.
fn position(skeleton: &Skeleton, pose: &Pose, j: usize) -> [f64; 3] {
    kinematics::pose(skeleton, &pose.rot, pose.pos).joints[j]
}

/// The knee's hinge: the axis, in the thigh's frame (the knee's parent), about which the
/// source turns the knee, signed so that the source's bends are positive turns. It is the
/// principal axis of the knee's local rotation vectors over the source frames (a knee turns
/// almost only about one axis), so a straight knee, which has no bend plane, still bends
/// the way the source bends it. None when the source never turns the knee.
pub(crate) fn hinge(source: &Motion, leg: Leg) -> Option<[f64; 3]> {
    let mut m = [[0.0; 3]; 3];
    let mut sum = [0.0; 3];
    for f in 0..source.frames {
        let r = super::rotvec(source.rotation(f, leg.knee));
        for (row, &ri) in m.iter_mut().zip(&r) {
            for (x, &rj) in row.iter_mut().zip(&r) {
                *x += ri * rj;
            }
        }
        sum = add_scaled(sum, r, 1.0);
    }
    let trace = m[0][0] + m[1][1] + m[2][2];
    if trace.is_nan() || trace <= 1e-12 * source.frames as f64 {
        return None;
    }
    // Power iteration from the largest diagonal's column.
    let k = (0..3).max_by(|&a, &b| m[a][a].total_cmp(&m[b][b])).unwrap_or(0);
    let mut axis = unit([m[0][k], m[1][k], m[2][k]])?;
    for _ in 0..200 {
        let next = [0, 1, 2].map(|i| dot3(m[i], axis));
        axis = unit(next)?;
    }
    Some(if dot3(axis, sum) < 0.0 { scale(axis, -1.0) } else { axis })
}

/// Two-bone IK: new local rotations `[hip, knee, foot]` of `leg` that put the foot joint at
/// `target` (or as near as the leg reaches), keeping the knee's bend plane and the foot's
/// world orientation.
///
/// 1. The knee turns about its hinge (`hinge`, in the thigh's frame; None: the normal of the
///    current bend plane, or for a straight leg the axis that bends the knee towards where
///    the foot points) until the hip-to-foot distance is the target's. Of the two knee
///    angles at that distance, the one bent the positive way (the source's) is taken. The
///    distance is clamped to `REACH` of the longest the hinge allows (or the current
///    distance if that is more, so that a straight leg is not bent by the clamp alone), and
///    from below likewise; within `SOFT` of that clamp it is soft (see the code): near full
///    extension the knee angle goes as the square root of the distance missing, so a hard
///    IK there snaps the knee by several degrees a frame for a millimetre of target. A
///    target is reached exactly when it and the foot as it is are both nearer the hip than
///    `REACH - SOFT` of the longest reach.
/// 2. The leg turns about the hip along the shortest arc onto the target direction, then
///    about that direction so that the knee's offset from the hip-foot line points where it
///    did (the pole: the current knee). That twist fades out as the knee straightens (its
///    offset from 10% to 2% of the thigh), where the pole is undefined.
/// 3. The foot's local rotation undoes the change of its parent's world rotation.
pub(crate) fn two_bone(
    skeleton: &Skeleton,
    pose: &Pose,
    leg: Leg,
    hinge: Option<[f64; 3]>,
    target: [f64; 3],
) -> [Quat; 3] {
    let rot = &pose.rot;
    let unchanged = [rot[leg.hip], rot[leg.knee], rot[leg.foot]];
    let fk = kinematics::pose(skeleton, rot, pose.pos);
    let (a, b, c) = (fk.joints[leg.hip], fk.joints[leg.knee], fk.joints[leg.foot]);
    let parent_world = match skeleton.joints[leg.hip].parent {
        Some(p) => world_rotation(skeleton, rot, p),
        None => quat::IDENTITY,
    };
    let hip_world = quat::mul(parent_world, rot[leg.hip]);
    let knee_world = quat::mul(hip_world, rot[leg.knee]);
    let foot_world = quat::mul(knee_world, rot[leg.foot]);

    let (thigh, shin) = (sub(b, a), sub(c, b));
    let (l1, l2) = (quat::norm3(thigh), quat::norm3(shin));
    let (Some(u), Some(v), Some(aim), Some(along)) =
        (unit(thigh), unit(shin), unit(sub(target, a)), unit(sub(c, a)))
    else {
        return unchanged;
    };

    // 1. The knee.
    let axis =
        hinge.map(|h| quat::rotate(hip_world, h)).or_else(|| unit(cross(u, v))).or_else(|| {
            let foot = &skeleton.joints[leg.foot];
            let child = skeleton.joints.iter().position(|j| j.parent == Some(leg.foot));
            let toe = child.map(|k| skeleton.joints[k].offset).or(foot.end_site)?;
            let forward = unit(perpendicular(quat::rotate(foot_world, toe), u))?;
            unit(cross(forward, u))
        });
    let knee_turn = match axis {
        Some(n) => {
            // |thigh + R(n, x) shin|^2 = l1^2 + l2^2 + 2 (s + p cos x + q sin x) (Rodrigues).
            let (ne, nv) = (dot3(n, thigh), dot3(n, shin));
            let p = dot3(thigh, shin) - ne * nv;
            let q = dot3(thigh, cross(n, shin));
            let s = ne * nv;
            let amp = p.hypot(q);
            let (far, near) =
                (l1 * l1 + l2 * l2 + 2.0 * (s + amp), l1 * l1 + l2 * l2 + 2.0 * (s - amp));
            let (far, near) = (far.max(0.0).sqrt(), near.max(0.0).sqrt());
            // Soft near full extension, where the knee angle goes as the square root of the
            // distance missing: the distance is mapped by `soft` (the identity up to `SOFT`
            // of the reach short of `REACH`, then an exponential approach to it, value and
            // slope continuous), applied to the change from the current distance so that a
            // target where the foot is asks for no change. A leg already straighter than
            // the clamp is not bent to it (that would pop).
            let now = quat::norm3(sub(c, a));
            let (top, width) = (REACH * far, SOFT * far);
            let soft = |x: f64| {
                let knee = top - width;
                if x <= knee {
                    x
                } else {
                    top - width * (-(x - knee) / width).exp()
                }
            };
            let wanted = quat::norm3(sub(target, a));
            let d = (now + soft(wanted) - soft(now))
                .min(top.max(now))
                .max((near + (1.0 - REACH) * far).min(now));
            if amp > 1e-12 * l1 * l2 {
                let k = ((d * d - l1 * l1 - l2 * l2) / 2.0 - s) / amp;
                let straight = q.atan2(p);
                quat::from_axis_angle(n, straight + k.clamp(-1.0, 1.0).acos())
            } else {
                quat::IDENTITY
            }
        }
        None => quat::IDENTITY,
    };
    let c1 = add_scaled(b, quat::rotate(knee_turn, shin), 1.0);

    // 2. The whole leg about the hip.
    let Some(reached) = unit(sub(c1, a)) else { return unchanged };
    let swing = arc(reached, aim);
    let knee_now = perpendicular(quat::rotate(swing, sub(b, a)), aim);
    let bend = perpendicular(thigh, along);
    let pole = perpendicular(bend, aim);
    let fade = {
        let x = ((quat::norm3(bend) / l1 - 0.02) / 0.08).clamp(0.0, 1.0);
        x * x * (3.0 - 2.0 * x)
    };
    let twist = if fade > 0.0 && quat::norm3(knee_now) > 1e-9 * l1 && quat::norm3(pole) > 1e-9 * l1
    {
        let angle = dot3(aim, cross(knee_now, pole)).atan2(dot3(knee_now, pole));
        quat::from_axis_angle(aim, fade * angle)
    } else {
        quat::IDENTITY
    };
    let turn = quat::mul(twist, swing);

    // 3. The new local rotations, the foot's keeping its world orientation.
    let hip_world2 = quat::mul(turn, hip_world);
    let knee_world2 = quat::mul(turn, quat::mul(knee_turn, knee_world));
    [
        quat::mul(quat::conj(parent_world), hip_world2),
        quat::mul(quat::conj(hip_world2), knee_world2),
        quat::mul(quat::conj(knee_world2), foot_world),
    ]
}

/// Per output frame and foot, whether the source frame has that foot in contact: low (within
/// `CONTACT_HEIGHT` of the floor under the frame, [`reseq_artifacts::floor`]: the quality
/// figure's rule) and still (slower than `CONTACT_SPEED`).
fn contacts(source: &Motion, frames: &[usize], legs: &[Leg; 2]) -> Vec<[bool; 2]> {
    let feet: Vec<[[f64; 3]; 2]> = (0..source.frames)
        .map(|f| {
            let p = kinematics::motion_pose(source, f);
            legs.map(|l| p.joints[l.foot])
        })
        .collect();
    let lowest: Vec<f64> = feet.iter().map(|p| p[0][1].min(p[1][1])).collect();
    let ranges = reseq_artifacts::clips::ranges(&source.clip_starts, source.frames);
    let floors = floor::local_floors(&lowest, &ranges, floor::half_window(source.frame_time));
    let fast = CONTACT_SPEED * source.height;
    let clip = |f: usize| reseq_artifacts::clips::bounds(&source.clip_starts, source.frames, f);
    let in_contact = |f: usize, i: usize| {
        let (start, end) = clip(f);
        let (a, b) = (f.saturating_sub(1).max(start), (f + 1).min(end - 1));
        let speed = if b > a {
            let d = sub(feet[b][i], feet[a][i]);
            d[0].hypot(d[2]) / ((b - a) as f64 * source.frame_time)
        } else {
            0.0
        };
        feet[f][i][1] <= floors[f] + CONTACT_HEIGHT * source.height && speed < fast
    };
    frames.iter().map(|&f| [in_contact(f, 0), in_contact(f, 1)]).collect()
}

/// `q^w` along the shortest arc.
fn partial(q: Quat, w: f64) -> Quat {
    quat::exp(scale(quat::log(quat::fold(q)), w))
}

/// Foot locking over the output (see the module docs). `shown[t]` is None for a frame copied
/// from source frame `frames[t]`, whose pose is `raw(t)`.
pub(crate) fn lock(
    source: &Motion,
    frames: &[usize],
    shown: &mut [Option<Pose>],
    raw: impl Fn(usize) -> Pose,
) {
    let skeleton = &source.skeleton;
    let Some(legs) = legs(skeleton) else { return };
    let contact = contacts(source, frames, &legs);
    let hinges = legs.map(|l| hinge(source, l));
    let release_frames = ((RELEASE_SECONDS / source.frame_time).round() as usize).max(1);
    let tiny = 1e-9 * source.height;
    let leash = LEASH * source.height;
    // The weight of a correction `k` frames after the frame it was last set on.
    let weight = |k: usize| {
        let u = k as f64 / (release_frames + 1) as f64;
        if u >= 1.0 {
            0.0
        } else {
            1.0 - u * u * (3.0 - 2.0 * u)
        }
    };
    for (i, leg) in legs.iter().enumerate() {
        let joints = leg.joints();
        // The point held during the current run (None outside a run).
        let mut held: Option<[f64; 3]> = None;
        // The correction of the previous frame: per leg joint the local offset `q_new * q^-1`.
        let mut last = [quat::IDENTITY; 3];
        // A correction being let go, and how many frames of it have gone.
        let mut release: Option<([Quat; 3], usize)> = None;
        for t in 0..frames.len() {
            let in_run = contact[t][i];
            if held.is_some() && !in_run {
                // The run ended on the previous frame: let its last correction go.
                held = None;
                release = (last != [quat::IDENTITY; 3]).then_some((last, 0));
            }
            let mut pose = shown[t].clone().unwrap_or_else(|| raw(t));
            let before = joints.map(|j| pose.rot[j]);
            let mut changed = false;
            // What is left of a release, also on the frames of a run that starts during it
            // (the IK then corrects from there, so the leg does not jump).
            if let Some((from, k)) = release {
                let w = weight(k + 1);
                release = (w > 0.0).then_some((from, k + 1));
                if w > 0.0 {
                    for (k, &j) in joints.iter().enumerate() {
                        pose.rot[j] = quat::mul(partial(from[k], w), pose.rot[j]);
                    }
                    changed = true;
                }
            }
            if in_run {
                let foot = position(skeleton, &pose, leg.foot);
                match held {
                    // A run starts: hold the foot where it is shown now.
                    None => held = Some(foot),
                    Some(mut goal) => {
                        // On a leash: never more than `LEASH` from where the foot would be.
                        let (dx, dz) = (goal[0] - foot[0], goal[2] - foot[2]);
                        let off = dx.hypot(dz);
                        if off > leash {
                            let k = leash / off;
                            goal = [foot[0] + dx * k, goal[1], foot[2] + dz * k];
                            held = Some(goal);
                        }
                        let goal = [goal[0], foot[1], goal[2]];
                        if (foot[0] - goal[0]).hypot(foot[2] - goal[2]) > tiny {
                            let new = two_bone(skeleton, &pose, *leg, hinges[i], goal);
                            let turn = |k: usize| {
                                2.0 * quat::dot(new[k], pose.rot[joints[k]]).abs().min(1.0).acos()
                            };
                            if (0..3).all(|k| turn(k) <= MAX_CORRECTION) {
                                for (k, &j) in joints.iter().enumerate() {
                                    pose.rot[j] = new[k];
                                }
                                changed = true;
                            } else {
                                // A solution that turns a leg joint this far is a flip (a
                                // straight leg's hinge, a pose the leash cannot follow):
                                // hold the foot where it is shown now instead.
                                held = Some(foot);
                            }
                        }
                    }
                }
                last = if changed {
                    [0, 1, 2].map(|k| quat::mul(pose.rot[joints[k]], quat::conj(before[k])))
                } else {
                    [quat::IDENTITY; 3]
                };
            }
            if changed {
                shown[t] = Some(pose);
            }
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::needless_range_loop)]
    use super::*;
    use crate::{postprocess, Blend, Heading, PostSettings, RootMode};
    use reseq_artifacts::euler::joint_rotation;
    use reseq_artifacts::{Channel, Joint, Path};

    use Channel::{Xposition, Xrotation, Yposition, Yrotation, Zposition, Zrotation};

    fn close3(a: [f64; 3], b: [f64; 3], tol: f64) -> bool {
        (0..3).all(|i| (a[i] - b[i]).abs() <= tol)
    }

    /// Equal as rotations (`q` and `-q` are one rotation).
    fn same_rotation(a: Quat, b: Quat, tol: f64) -> bool {
        1.0 - quat::dot(a, b).abs() <= tol
    }

    fn joint(name: &str, parent: Option<usize>, offset: [f64; 3], end: Option<[f64; 3]>) -> Joint {
        let channels = if parent.is_none() {
            vec![Xposition, Yposition, Zposition, Zrotation, Xrotation, Yrotation]
        } else {
            vec![Zrotation, Xrotation, Yrotation]
        };
        Joint { name: name.into(), parent, offset, channels, end_site: end }
    }

    /// A root and two legs (thigh 9, shin 9, a toe End Site pointing +Z), MotionBuilder
    /// names. Row layout: root `[x, y, z, rz, rx, ry]`, then `[rz, rx, ry]` per leg joint.
    fn legs_skeleton() -> Skeleton {
        let toe = Some([0.0, -1.0, 3.0]);
        Skeleton {
            joints: vec![
                joint("Hips", None, [0.0; 3], None),
                joint("LeftUpLeg", Some(0), [2.0, -1.0, 0.0], None),
                joint("LeftLeg", Some(1), [0.0, -9.0, 0.0], None),
                joint("LeftFoot", Some(2), [0.0, -9.0, 0.0], toe),
                joint("RightUpLeg", Some(0), [-2.0, -1.0, 0.0], None),
                joint("RightLeg", Some(4), [0.0, -9.0, 0.0], None),
                joint("RightFoot", Some(5), [0.0, -9.0, 0.0], toe),
            ],
        }
    }

    /// A Motion at 30 frames per second from channel rows, with rotations and root positions
    /// as the parser makes them.
    fn motion(skeleton: Skeleton, rows: &[Vec<f64>]) -> Motion {
        let offsets = skeleton.channel_offsets();
        let m = skeleton.joints.len();
        let mut rotations: Vec<Quat> = Vec::new();
        for (f, row) in rows.iter().enumerate() {
            for (j, joint) in skeleton.joints.iter().enumerate() {
                let at = offsets[j];
                let mut q = joint_rotation(&joint.channels, &row[at..at + joint.channels.len()]);
                if f > 0 && quat::dot(rotations[(f - 1) * m + j], q) < 0.0 {
                    q = quat::neg(q);
                }
                rotations.push(q);
            }
        }
        Motion {
            sources: vec!["synthetic".into()],
            skeleton,
            frame_time: 1.0 / 30.0,
            frames: rows.len(),
            channels: rows.iter().flatten().copied().collect(),
            value_text: Default::default(),
            rotations,
            root_positions: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
            height: 20.0,
            clip_starts: vec![0],
            source_frames: (0..rows.len()).collect(),
            lead_in_dropped: vec![0],
            every: 1,
            up: reseq_artifacts::Up::Y,
            up_given: false,
        }
    }

    /// A standing pose: root at `(x, y, 0)`, both knees bent 30 degrees (thigh forward 15,
    /// shin back 30, foot level again).
    fn stand(x: f64, y: f64) -> Vec<f64> {
        let leg = [0.0, -15.0, 0.0, 0.0, 30.0, 0.0, 0.0, -15.0, 0.0];
        let mut row = vec![x, y, 0.0, 0.0, 0.0, 0.0];
        row.extend(leg);
        row.extend(leg);
        row
    }

    fn path(frames: Vec<usize>, total_frames: usize) -> Path {
        Path { frames, waypoints: vec![], cost: 0.0, jumps: 0, total_frames, notes: vec![] }
    }

    fn settings(root: RootMode, blend: Blend, foot_lock: bool) -> PostSettings {
        PostSettings { root, blend, blend_window: 0.2, heading: Heading::Free, foot_lock }
    }

    fn feet_of(m: &Motion, t: usize) -> [[f64; 3]; 2] {
        let p = kinematics::motion_pose(m, t);
        [p.joints[3], p.joints[6]]
    }

    /// A bare leg: root, hip (thigh 1), knee (shin 1), foot with a toe.
    fn bare_leg() -> Skeleton {
        Skeleton {
            joints: vec![
                joint("root", None, [0.0; 3], None),
                joint("hip", Some(0), [0.2, 0.0, 0.0], None),
                joint("knee", Some(1), [0.0, -1.0, 0.0], None),
                joint("foot", Some(2), [0.0, -1.0, 0.0], Some([0.0, 0.0, 0.3])),
            ],
        }
    }

    #[test]
    fn two_bone_ik_reaches_a_reachable_target_exactly_and_keeps_the_foot_orientation() {
        let skeleton = bare_leg();
        let leg = Leg { hip: 1, knee: 2, foot: 3 };
        let x = [1.0, 0.0, 0.0];
        let pose = Pose {
            rot: vec![
                quat::IDENTITY,
                quat::from_axis_angle(x, -0.3),
                quat::from_axis_angle(x, 0.7),
                quat::from_axis_angle([0.0, 1.0, 0.0], 0.2),
            ],
            pos: [0.5, 3.0, -1.0],
        };
        let hip = position(&skeleton, &pose, 1);
        let foot_world = |rot: &[Quat]| world_rotation(&skeleton, rot, 3);
        // In the bend plane (x = hip's), off it, near and far; with the hinge given (the
        // knee turns about its local X) and found from the bend.
        let targets = [
            add_scaled(hip, [0.0, -1.5, 0.3], 1.0),
            add_scaled(hip, [0.4, -1.2, -0.6], 1.0),
            add_scaled(hip, [0.0, -0.6, 0.2], 1.0),
            add_scaled(hip, [-0.3, -1.9, 0.1], 1.0),
        ];
        for hinge in [Some(x), None] {
            for (k, &target) in targets.iter().enumerate() {
                let new = two_bone(&skeleton, &pose, leg, hinge, target);
                let mut rot = pose.rot.clone();
                rot[1..4].copy_from_slice(&new);
                let out = Pose { rot, pos: pose.pos };
                let fk = kinematics::pose(&skeleton, &out.rot, out.pos);
                assert!(close3(fk.joints[3], target, 1e-9), "{hinge:?} {k}: {:?}", fk.joints[3]);
                assert!(same_rotation(foot_world(&out.rot), foot_world(&pose.rot), 1e-12));
                // Known answer: the bend from the law of cosines, |thigh| = |shin| = 1.
                let d = quat::norm3(sub(target, hip));
                let (u, v) = (sub(fk.joints[2], hip), sub(fk.joints[3], fk.joints[2]));
                let bend = (dot3(u, v) / (quat::norm3(u) * quat::norm3(v))).acos();
                assert!((bend - ((d * d - 2.0) / 2.0).acos()).abs() < 1e-9, "{k}: {bend}");
                // The knee still bends about its hinge (local X), forwards as before.
                let knee = quat::fold(new[1]);
                assert!(knee[2].abs() < 1e-9 && knee[3].abs() < 1e-9, "{k}: {knee:?}");
                assert!(knee[1] > 0.0);
                if k == 0 {
                    // A target in the bend plane keeps the knee in it.
                    assert!((fk.joints[2][0] - hip[0]).abs() < 1e-9);
                }
            }
        }
        // Out of reach: the leg stretches to REACH of its length, towards the target.
        let far = add_scaled(hip, [0.0, -3.0, 1.0], 1.0);
        let new = two_bone(&skeleton, &pose, leg, Some(x), far);
        let mut rot = pose.rot.clone();
        rot[1..4].copy_from_slice(&new);
        let foot = kinematics::pose(&skeleton, &rot, pose.pos).joints[3];
        let aim = unit(sub(far, hip)).unwrap();
        assert!(close3(foot, add_scaled(hip, aim, 2.0 * REACH), 1e-9), "{foot:?}");
    }

    #[test]
    fn the_hinge_is_the_axis_the_source_bends_the_knee_about() {
        let rows: Vec<Vec<f64>> = (0..20)
            .map(|f| {
                let mut r = stand(0.0, 17.0);
                r[6 + 3 + 1] = 10.0 + 3.0 * f as f64; // left knee, X rotation, degrees
                r
            })
            .collect();
        let m = motion(legs_skeleton(), &rows);
        let [left, right] = legs(&m.skeleton).unwrap();
        assert_eq!(left, Leg { hip: 1, knee: 2, foot: 3 });
        let h = hinge(&m, left).unwrap();
        assert!(close3(h, [1.0, 0.0, 0.0], 1e-9), "{h:?}");
        assert!(close3(hinge(&m, right).unwrap(), [1.0, 0.0, 0.0], 1e-9));
    }

    #[test]
    fn a_planted_foot_that_slides_in_the_input_is_held_during_contact() {
        // The root drifts 0.01 a frame (0.015 H/s) with the legs still: both feet slide
        // while low and slow, so in contact on every frame.
        let rows: Vec<Vec<f64>> = (0..30).map(|f| stand(0.01 * f as f64, 17.0)).collect();
        let m = motion(legs_skeleton(), &rows);
        let n = m.frames;
        // The source's own playback has no jump and is left a copy of it, sliding feet and all.
        let identity = path((0..n).collect(), n);
        let settings_on = settings(RootMode::Reintegrate, Blend::None, true);
        let off = postprocess(&m, &identity, &settings(RootMode::Reintegrate, Blend::None, false));
        assert_eq!(postprocess(&m, &identity, &settings_on).unwrap(), off.unwrap());
        let cases = [
            ((0..15).chain(16..n).collect::<Vec<_>>(), Blend::None),
            ((0..20).chain(5..20).collect(), Blend::Inertialize),
        ];
        for (frames, blend) in cases {
            let p = path(frames.clone(), n);
            let off = postprocess(&m, &p, &settings(RootMode::Reintegrate, blend, false)).unwrap();
            let on = postprocess(&m, &p, &settings(RootMode::Reintegrate, blend, true)).unwrap();
            let start = feet_of(&on, 0);
            assert!((feet_of(&off, frames.len() - 1)[0][0] - start[0][0]).abs() > 0.1);
            for t in 0..frames.len() {
                let feet = feet_of(&on, t);
                for i in 0..2 {
                    let d = (feet[i][0] - start[i][0]).hypot(feet[i][2] - start[i][2]);
                    assert!(d < 1e-6, "{blend:?} frame {t} foot {i}: moved {d}");
                    assert!((feet[i][1] - feet_of(&off, t)[i][1]).abs() < 1e-9);
                }
                // The feet keep their world orientation.
                for foot in [3, 6] {
                    let w = |mm: &Motion| {
                        let rot: Vec<Quat> = (0..7).map(|j| mm.rotation(t, j)).collect();
                        world_rotation(&mm.skeleton, &rot, foot)
                    };
                    assert!(same_rotation(w(&on), w(&off), 1e-9), "frame {t}");
                }
            }
        }
    }

    #[test]
    fn frames_far_from_contact_with_no_blend_are_untouched() {
        // Feet on the floor and sliding (contact) for frames 0..15, then the body 5 (0.25 H)
        // higher: no contact, and after the 0.1 s (3 frame) release nothing is changed.
        let rows: Vec<Vec<f64>> =
            (0..40).map(|f| stand(0.01 * f as f64, if f < 15 { 17.0 } else { 22.0 })).collect();
        let m = motion(legs_skeleton(), &rows);
        let legs = legs(&m.skeleton).unwrap();
        let frames: Vec<usize> = (0..40).collect();
        let contact = contacts(&m, &frames, &legs);
        assert!(contact[..15].iter().all(|c| *c == [true, true]));
        assert!(contact[15..].iter().all(|c| *c == [false, false]));

        let raw = |t: usize| Pose {
            rot: m.rotations[t * 7..(t + 1) * 7].to_vec(),
            pos: m.root_positions[t],
        };
        let mut shown: Vec<Option<Pose>> = vec![None; 40];
        lock(&m, &frames, &mut shown, raw);
        assert!(shown[0].is_none(), "a run's first frame needs no correction");
        assert!(shown[1..15].iter().all(Option::is_some));
        assert!(shown[15..18].iter().all(Option::is_some), "the release");
        assert!(shown[18..].iter().all(Option::is_none));

        let out =
            postprocess(&m, &path(frames, 40), &settings(RootMode::Reintegrate, Blend::None, true))
                .unwrap();
        for t in 18..40 {
            let bits = |r: &[f64]| r.iter().map(|v| v.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(out.channel_row(t)), bits(m.channel_row(t)), "frame {t}");
        }
        // The release is smooth: the foot lets go over the three frames, no jump.
        let x: Vec<f64> = (12..20).map(|t| feet_of(&out, t)[0][0]).collect();
        let steps: Vec<f64> = x.windows(2).map(|w| w[1] - w[0]).collect();
        assert!(steps.iter().all(|&s| (-1e-9..0.1).contains(&s)), "{steps:?}");
    }

    /// ../shared/mocap/cmu/bvh/16_15.bvh, or None (SKIP) when the shared folder is missing;
    /// a failure when RESEQ_REQUIRE_SHARED is set.
    fn shared_clip(name: &str) -> Option<Motion> {
        let dir =
            std::path::PathBuf::from(concat!(env!("CARGO_MANIFEST_DIR"), "/../../../shared/mocap"));
        if !dir.is_dir() {
            if std::env::var_os("RESEQ_REQUIRE_SHARED").is_some() {
                panic!("{} is missing and RESEQ_REQUIRE_SHARED is set", dir.display());
            }
            eprintln!(
                "SKIP: ../shared/mocap not found (set RESEQ_REQUIRE_SHARED=1 to make this an error)"
            );
            return None;
        }
        let opts = reseq_mocap::ReadOptions::default();
        Some(reseq_mocap::read_bvh_file(&dir.join("cmu/bvh").join(name), &opts).unwrap())
    }

    #[test]
    fn foot_lock_lowers_the_foot_skate_of_a_real_resequence() {
        let Some(m) = shared_clip("16_15.bvh") else { return };
        // Runs of 40..120 frames from pseudo-random starts: a path with many jumps.
        let mut state = 0x9e37_79b9_7f4a_7c15_u64;
        let mut next = |k: usize| {
            state ^= state << 13;
            state ^= state >> 7;
            state ^= state << 17;
            (state % k as u64) as usize
        };
        let mut frames = Vec::new();
        while frames.len() < 1500 {
            let run = 40 + next(81);
            let start = next(m.frames - run);
            frames.extend(start..start + run);
        }
        let p = path(frames.clone(), m.frames);
        let base = PostSettings {
            root: RootMode::Reintegrate,
            blend: Blend::Inertialize,
            ..PostSettings::default()
        };
        assert!(base.foot_lock);
        let score = |s: &PostSettings| {
            let out = postprocess(&m, &p, s).unwrap();
            let q = reseq_quality::quality(&out, Some(&frames), &m, &Default::default()).unwrap();
            (q.foot_skate.unwrap(), q.discontinuity_max)
        };
        let (skate_on, disc_on) = score(&base);
        let (skate_off, disc_off) = score(&PostSettings { foot_lock: false, ..base.clone() });
        let source = reseq_quality::quality(
            &m,
            Some(&(0..m.frames).collect::<Vec<_>>()),
            &m,
            &Default::default(),
        )
        .unwrap();
        eprintln!(
            "16_15: foot skate {skate_off:.4} -> {skate_on:.4} H/s (source {:.4}); \
             discontinuity max {disc_off:.3} -> {disc_on:.3} (source {:.3})",
            source.foot_skate.unwrap(),
            source.discontinuity_max
        );
        assert!(skate_on < skate_off, "{skate_on} >= {skate_off}");
        assert!(disc_on <= 1.5 * source.discontinuity_max.max(disc_off));
    }
}
