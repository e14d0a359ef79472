//! Forward kinematics: world positions of a skeleton's joints from local rotations.
//!
//! BVH convention: a joint's world rotation is its parent's world rotation times its own
//! local rotation; its position is its parent's position plus the parent's world rotation
//! applied to its offset. The root sits at its offset plus the root translation. Position
//! channels of non-root joints are not used (METHOD section 1).
//!
//! Each joint's world transform is a nalgebra `Isometry3` (a unit quaternion and a
//! translation), the parent's composed with the joint's own `(offset, local rotation)`: the
//! product `parent * local` is exactly that rule.

use crate::quat::{self, Quat};
use crate::{Motion, Skeleton};
use nalgebra::{Isometry3, Point3, Translation3, Vector3};

/// World positions of one pose.
#[derive(Debug, Clone, PartialEq)]
pub struct Pose {
    /// Per joint, in skeleton order.
    pub joints: Vec<[f64; 3]>,
    /// Per joint, the End Site position of a leaf (None for other joints).
    pub end_sites: Vec<Option<[f64; 3]>>,
}

/// World positions for local `rotations` (one per joint) and the root's translation, in the
/// skeleton's own axes.
///
/// `rotations` must have one entry per joint; joints are in file order, so a parent is
/// always computed before its children.
pub fn pose(skeleton: &Skeleton, rotations: &[Quat], root_translation: [f64; 3]) -> Pose {
    let m = skeleton.joints.len().min(rotations.len());
    let root = Isometry3::from_parts(
        Translation3::from(Vector3::from(root_translation)),
        quat::unit(quat::IDENTITY),
    );
    let mut world: Vec<Isometry3<f64>> = Vec::with_capacity(m);
    let mut end_sites = vec![None; m];
    for (j, joint) in skeleton.joints.iter().take(m).enumerate() {
        let parent = match joint.parent {
            Some(p) if p < j => &world[p],
            _ => &root,
        };
        let local = Isometry3::from_parts(
            Translation3::from(Vector3::from(joint.offset)),
            quat::unit(rotations[j]),
        );
        let w = parent * local;
        if let Some(e) = joint.end_site {
            end_sites[j] = Some((w * Point3::from(e)).coords.into());
        }
        world.push(w);
    }
    let joints = world.iter().map(|w| w.translation.vector.into()).collect();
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

    /// A joint with the usual rotation channels.
    fn j(name: &str, parent: Option<usize>, offset: [f64; 3], end: Option<[f64; 3]>) -> Joint {
        Joint {
            name: name.into(),
            parent,
            offset,
            channels: vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation],
            end_site: end,
        }
    }

    fn arm() -> Skeleton {
        Skeleton {
            joints: vec![
                j("root", None, [0.0, 0.0, 0.0], None),
                j("upper", Some(0), [1.0, 0.0, 0.0], None),
                j("lower", Some(1), [2.0, 0.0, 0.0], Some([3.0, 0.0, 0.0])),
            ],
        }
    }

    #[test]
    fn isometry_chain_matches_the_bvh_rule_written_out() {
        // A branching skeleton (root, a chain of two, a second child of the root with an End
        // Site) in a rotated pose, against position = parent position + parent world rotation
        // applied to the offset, world rotation = parent world rotation * local, by hand.
        let skeleton = Skeleton {
            joints: vec![
                j("root", None, [0.5, 1.0, -0.25], None),
                j("a", Some(0), [0.0, 2.0, 0.0], None),
                j("b", Some(1), [1.5, 0.0, 0.5], Some([0.0, 0.0, 2.0])),
                j("c", Some(0), [-1.0, 0.0, 0.0], Some([0.0, -1.0, 0.0])),
            ],
        };
        let rot = |axis: [f64; 3], angle: f64| {
            let n = quat::norm3(axis);
            quat::from_axis_angle(axis.map(|a| a / n), angle)
        };
        let rotations = [
            rot([0.0, 1.0, 0.2], 0.8),
            rot([1.0, 0.0, 0.0], -1.1),
            rot([0.3, 0.4, 0.5], 2.3),
            rot([0.0, 0.0, 1.0], 0.6),
        ];
        let root = [10.0, 85.0, -3.0];
        let p = pose(&skeleton, &rotations, root);
        let sandwich = |q: Quat, v: [f64; 3]| {
            let r = quat::mul(quat::mul(q, [0.0, v[0], v[1], v[2]]), quat::conj(q));
            [r[1], r[2], r[3]]
        };
        let add = |a: [f64; 3], b: [f64; 3]| [a[0] + b[0], a[1] + b[1], a[2] + b[2]];
        let mut world = [quat::IDENTITY; 4];
        let mut at = [[0.0; 3]; 4];
        for (k, joint) in skeleton.joints.iter().enumerate() {
            let (pr, pp) = joint.parent.map_or((quat::IDENTITY, root), |q| (world[q], at[q]));
            at[k] = add(pp, sandwich(pr, joint.offset));
            world[k] = quat::mul(pr, rotations[k]);
        }
        let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-12);
        for (k, (&got, &want)) in p.joints.iter().zip(&at).enumerate() {
            assert!(close(got, want), "joint {k}: {got:?} vs {want:?}");
        }
        assert_eq!(p.joints.len(), 4);
        let end_b = add(at[2], sandwich(world[2], [0.0, 0.0, 2.0]));
        let end_c = add(at[3], sandwich(world[3], [0.0, -1.0, 0.0]));
        assert!(close(p.end_sites[2].unwrap(), end_b) && close(p.end_sites[3].unwrap(), end_c));
        assert_eq!((p.end_sites[0], p.end_sites[1]), (None, None));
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
