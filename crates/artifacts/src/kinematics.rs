//! Forward kinematics: world positions of a skeleton's joints from local rotations.
//!
//! BVH convention: a joint's world rotation is its parent's world rotation times its own
//! local rotation; its position is its parent's position plus the parent's world rotation
//! applied to its offset. The root sits at its offset plus the root translation. Position
//! channels of non-root joints are not used (METHOD section 1).

use crate::quat::{self, Quat};
use crate::{Motion, Skeleton};

/// World positions of one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Per joint, in skeleton order.
    pub joints: Vec<[f64; 3]>,
    /// Per joint, the End Site position of a leaf (None for other joints).
    pub end_sites: Vec<Option<[f64; 3]>>,
}

fn add(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// World positions for local `rotations` (one per joint) and the root's translation, in the
/// skeleton's own axes.
///
/// `rotations` must have one entry per joint; joints are in file order, so a parent is
/// always computed before its children.
pub fn pose(skeleton: &Skeleton, rotations: &[Quat], root_translation: [f64; 3]) -> Pose {
    let m = skeleton.joints.len().min(rotations.len());
    let mut world_rot = vec![quat::IDENTITY; m];
    let mut joints = vec![[0.0; 3]; m];
    let mut end_sites = vec![None; m];
    for (j, joint) in skeleton.joints.iter().take(m).enumerate() {
        let (parent_rot, parent_pos) = match joint.parent {
            Some(p) if p < j => (world_rot[p], joints[p]),
            _ => (quat::IDENTITY, root_translation),
        };
        joints[j] = add(parent_pos, quat::rotate(parent_rot, joint.offset));
        world_rot[j] = quat::mul(parent_rot, rotations[j]);
        if let Some(e) = joint.end_site {
            end_sites[j] = Some(add(joints[j], quat::rotate(world_rot[j], e)));
        }
    }
    Pose { joints, end_sites }
}

/// World positions of frame `frame` of a motion, in Y-up coordinates whatever the file's up
/// axis ([`crate::Up`]: the same points as [`pose`] of the motion's [`Motion::y_up`] view).
pub fn motion_pose(motion: &Motion, frame: usize) -> Pose {
    let m = motion.joint_count();
    let start = frame * m;
    let rotations = motion.rotations.get(start..start + m).unwrap_or(&[]);
    let root = motion.root_positions.get(frame).copied().unwrap_or([0.0; 3]);
    let mut p = pose(&motion.skeleton, rotations, root);
    if motion.up != crate::Up::Y {
        for v in p.joints.iter_mut().chain(p.end_sites.iter_mut().flatten()) {
            *v = motion.up.to_y_up(*v);
        }
    }
    p
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::{Channel, Joint};

    fn arm() -> Skeleton {
        let j = |name: &str, parent, offset, end| Joint {
            name: name.into(),
            parent,
            offset,
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: end,
        };
        Skeleton {
            joints: vec![
                j("root", None, [0.0, 0.0, 0.0], None),
                j("upper", Some(0), [1.0, 0.0, 0.0], None),
                j("lower", Some(1), [2.0, 0.0, 0.0], Some([3.0, 0.0, 0.0])),
            ],
        }
    }

    #[test]
    fn rest_pose_sums_offsets() {
        let p = pose(&arm(), &[quat::IDENTITY; 3], [10.0, 0.0, 0.0]);
        assert_eq!(p.joints, vec![[10.0, 0.0, 0.0], [11.0, 0.0, 0.0], [13.0, 0.0, 0.0]]);
        assert_eq!(p.end_sites[2], Some([16.0, 0.0, 0.0]));
        assert_eq!(p.end_sites[0], None);
    }

    #[test]
    fn a_quarter_turn_at_the_elbow_bends_only_what_follows() {
        let z90 = quat::from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2);
        let p = pose(&arm(), &[quat::IDENTITY, z90, quat::IDENTITY], [0.0; 3]);
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12);
        assert!(close(p.joints[1], [1.0, 0.0, 0.0]));
        // The lower arm hangs off the rotated upper arm: offset (2,0,0) turned to (0,2,0).
        assert!(close(p.joints[2], [1.0, 2.0, 0.0]), "{:?}", p.joints[2]);
        assert!(close(p.end_sites[2].unwrap(), [1.0, 5.0, 0.0]));
    }
}
