//! Skeleton naming profiles and the paper's Table 1 joint weights (METHOD section 3).
//!
//! Which joint is the hip, knee, shoulder and elbow depends on the skeleton's naming, and the
//! same name can mean different bones (`LeftShoulder` is the clavicle in the MotionBuilder
//! release and the upper arm in the 3dsMax release), so joints are found through these
//! profiles: the first whose eight names all exist in the skeleton is used. Shared here by
//! the metric stage and the quality figures, which may not depend on each other.

use crate::Skeleton;

/// Table 1 (Wang & Bodenheimer's optimal weights), in profile order: hips, knees, shoulders,
/// elbows, each left then right. Every other joint weighs 0.
pub const TABLE1_WEIGHTS: [f64; 8] = [1.0, 1.0, 0.0901, 0.0901, 0.7884, 0.7884, 0.0247, 0.0247];

/// One naming convention of a motion-capture skeleton.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct NamingProfile {
    pub name: &'static str,
    /// The eight weighted joints, in the order of [`TABLE1_WEIGHTS`].
    pub weighted: [&'static str; 8],
    /// The ankle joints (left, right), for foot-contact figures.
    pub feet: [&'static str; 2],
}

/// The built-in profiles, in METHOD's order.
pub const PROFILES: [NamingProfile; 4] = [
    NamingProfile {
        name: "MotionBuilder/Mixamo",
        weighted: [
            "LeftUpLeg",
            "RightUpLeg",
            "LeftLeg",
            "RightLeg",
            "LeftArm",
            "RightArm",
            "LeftForeArm",
            "RightForeArm",
        ],
        feet: ["LeftFoot", "RightFoot"],
    },
    NamingProfile {
        name: "Daz",
        weighted: [
            "lThigh", "rThigh", "lShin", "rShin", "lShldr", "rShldr", "lForeArm", "rForeArm",
        ],
        feet: ["lFoot", "rFoot"],
    },
    NamingProfile {
        name: "3dsMax",
        weighted: [
            "LeftHip",
            "RightHip",
            "LeftKnee",
            "RightKnee",
            "LeftShoulder",
            "RightShoulder",
            "LeftElbow",
            "RightElbow",
        ],
        feet: ["LeftAnkle", "RightAnkle"],
    },
    NamingProfile {
        name: "CMU ASF",
        weighted: [
            "lfemur", "rfemur", "ltibia", "rtibia", "lhumerus", "rhumerus", "lradius", "rradius",
        ],
        feet: ["lfoot", "rfoot"],
    },
];

/// The first profile whose eight weighted joints all exist in `skeleton`, with their joint
/// indices in the order of [`TABLE1_WEIGHTS`].
pub fn find(skeleton: &Skeleton) -> Option<(&'static NamingProfile, [usize; 8])> {
    PROFILES.iter().find_map(|p| {
        let mut found = [0; 8];
        for (slot, name) in found.iter_mut().zip(p.weighted) {
            *slot = skeleton.joint_index(name)?;
        }
        Some((p, found))
    })
}

/// The profile names, for error messages.
pub fn names() -> String {
    PROFILES.iter().map(|p| p.name).collect::<Vec<_>>().join(", ")
}
