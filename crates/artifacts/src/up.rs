//! The vertical axis of a clip's file coordinates, and the one conversion to Y up.
//!
//! BVH has no up-axis field: most files are Y up, Blender's exports are Z up. Every figure,
//! feature and edit that needs "vertical" or "heading" (root height, the floor plane, yaw,
//! foot contact, the render's floor) is written for Y up, and a Z-up motion is seen through
//! [`Motion::y_up`]: a rigid change of basis of the whole motion (offsets, End Sites, every
//! joint's rotation, root translation). The change `Rx(-90 deg)` maps file `(x, y, z)` to
//! `(x, z, -y)`: a signed permutation, so it is exact in floating point and exactly
//! inverted by [`Up::from_y_up`], and a rotation `(w, v)` changes basis to `(w, R v)`, also
//! exact. Raw channel values stay in the file's own axes, so copied rows are written back bit
//! for bit and the output of a Z-up file is a Z-up file.

use crate::quat::Quat;
use crate::Motion;
use serde::{Deserialize, Serialize};
use std::borrow::Cow;

/// The file's vertical axis (always the positive direction).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[cfg_attr(feature = "clap", derive(clap::ValueEnum))]
#[serde(rename_all = "kebab-case")]
pub enum Up {
    #[default]
    Y,
    /// Z up, as Blender exports.
    Z,
}

impl Up {
    pub fn name(self) -> &'static str {
        match self {
            Up::Y => "y",
            Up::Z => "z",
        }
    }

    /// The index of the vertical axis in file coordinates.
    pub fn index(self) -> usize {
        match self {
            Up::Y => 1,
            Up::Z => 2,
        }
    }

    /// A file-coordinate vector in Y-up coordinates.
    pub fn to_y_up(self, v: [f64; 3]) -> [f64; 3] {
        match self {
            Up::Y => v,
            Up::Z => [v[0], v[2], -v[1]],
        }
    }

    /// A Y-up vector back in file coordinates (the exact inverse of [`Up::to_y_up`]).
    pub fn from_y_up(self, v: [f64; 3]) -> [f64; 3] {
        match self {
            Up::Y => v,
            Up::Z => [v[0], -v[2], v[1]],
        }
    }

    /// A rotation expressed in file axes, expressed in Y-up axes (`C q C^-1`).
    pub fn rotation_to_y_up(self, q: Quat) -> Quat {
        let [x, y, z] = self.to_y_up([q[1], q[2], q[3]]);
        [q[0], x, y, z]
    }

    /// A Y-up rotation back in file axes.
    pub fn rotation_from_y_up(self, q: Quat) -> Quat {
        let [x, y, z] = self.from_y_up([q[1], q[2], q[3]]);
        [q[0], x, y, z]
    }
}

impl std::fmt::Display for Up {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for Up {
    type Err = String;
    fn from_str(s: &str) -> Result<Up, String> {
        match s.to_ascii_lowercase().as_str() {
            "y" => Ok(Up::Y),
            "z" => Ok(Up::Z),
            _ => Err(format!("up axis `{s}` is neither y nor z")),
        }
    }
}

impl Motion {
    /// A note for reports when the up axis is not the silent default (Z up, or given with
    /// `--up`), else None.
    pub fn up_note(&self) -> Option<String> {
        let how = if self.up_given {
            format!("given with --up {}", self.up)
        } else {
            "detected from the rest pose".to_owned()
        };
        match self.up {
            Up::Z => Some(format!(
                "the clip is Z up ({how}): heights, headings and the floor are taken along Z, \
                 and a written BVH is Z up like it"
            )),
            Up::Y if self.up_given => Some(format!("the clip is read as Y up ({how})")),
            Up::Y => None,
        }
    }

    /// The motion in Y-up coordinates: itself when it is Y up, else a converted copy whose
    /// `up` is Y. Its `channels` stay the file's raw values (in the file's axes): read the
    /// rotations and root positions of the view, and copy rows from the original.
    pub fn y_up(&self) -> Cow<'_, Motion> {
        if self.up == Up::Y {
            return Cow::Borrowed(self);
        }
        let up = self.up;
        let mut m = self.clone();
        for joint in &mut m.skeleton.joints {
            joint.offset = up.to_y_up(joint.offset);
            joint.end_site = joint.end_site.map(|e| up.to_y_up(e));
        }
        for q in &mut m.rotations {
            *q = up.rotation_to_y_up(*q);
        }
        for p in &mut m.root_positions {
            *p = up.to_y_up(*p);
        }
        m.up = Up::Y;
        Cow::Owned(m)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::quat;

    #[test]
    fn z_up_is_a_right_handed_quarter_turn_about_x() {
        // Rx(-90 deg) takes Z (up in the file) to Y, Y to -Z, and leaves X.
        assert_eq!(Up::Z.to_y_up([0.0, 0.0, 1.0]), [0.0, 1.0, 0.0]);
        assert_eq!(Up::Z.to_y_up([0.0, 1.0, 0.0]), [0.0, 0.0, -1.0]);
        let c = quat::from_axis_angle([1.0, 0.0, 0.0], -std::f64::consts::FRAC_PI_2);
        let v = [0.3, -1.7, 2.9];
        let r = quat::rotate(c, v);
        let w = Up::Z.to_y_up(v);
        assert!((0..3).all(|i| (r[i] - w[i]).abs() < 1e-12), "{r:?} {w:?}");
        assert_eq!(Up::Z.from_y_up(Up::Z.to_y_up(v)), v);
        assert_eq!(Up::Y.to_y_up(v), v);
    }

    #[test]
    fn a_rotation_changes_basis_by_conjugation() {
        let c = quat::from_axis_angle([1.0, 0.0, 0.0], -std::f64::consts::FRAC_PI_2);
        let q = quat::normalize([0.8, 0.1, -0.4, 0.3]);
        let conj = quat::mul(quat::mul(c, q), quat::conj(c));
        let got = Up::Z.rotation_to_y_up(q);
        assert!((0..4).all(|i| (conj[i] - got[i]).abs() < 1e-12), "{conj:?} {got:?}");
        assert_eq!(Up::Z.rotation_from_y_up(got), q);
        assert_eq!("Z".parse::<Up>(), Ok(Up::Z));
        assert!("x".parse::<Up>().is_err());
    }
}
