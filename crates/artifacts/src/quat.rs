//! Unit-quaternion arithmetic shared by the stages that read a [`crate::Motion`], on
//! nalgebra's `Quaternion` / `UnitQuaternion` / `Vector3`.
//!
//! Quaternions are stored and passed as `[w, x, y, z]` arrays (the artifact format and every
//! caller use that order; nalgebra stores `[x, y, z, w]`, so [`na`] and [`from_na`] convert).
//!
//! The logarithm is the HALF-angle map of METHOD section 2: for `q = (cos a, u sin a)`,
//! `log q = a u`, so a rotation by angle `t` has a log of norm `t / 2`, and [`exp`] is its
//! inverse, nalgebra's exponential of the pure quaternion `(0, v)`. nalgebra's
//! `UnitQuaternion::ln` is the FULL-angle map (`t u`, its `scaled_axis`) and folds the sign,
//! so it is not used; nor is `Quaternion::ln`, whose `acos(w)` loses about half the digits
//! near the identity, where frame-to-frame rotations live, and whose `normalize` of a zero
//! vector makes the identity's log NaN: [`log`] stays hand-written (atan2 with a series).

use nalgebra::{Quaternion, Unit, UnitQuaternion, Vector3};

pub type Quat = [f64; 4];

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// nalgebra's quaternion of a `[w, x, y, z]` array.
pub(crate) fn na(q: Quat) -> Quaternion<f64> {
    Quaternion::new(q[0], q[1], q[2], q[3])
}

/// The `[w, x, y, z]` array of a nalgebra quaternion.
pub(crate) fn from_na(q: &Quaternion<f64>) -> Quat {
    [q.w, q.i, q.j, q.k]
}

/// `q` as a unit quaternion, without normalising: every rotation a [`crate::Motion`] holds is
/// unit (`Payload::validate` checks it), and a renormalisation here would move the last bits
/// of every product.
pub(crate) fn unit(q: Quat) -> UnitQuaternion<f64> {
    UnitQuaternion::new_unchecked(na(q))
}

/// Hamilton product `a * b`.
pub fn mul(a: Quat, b: Quat) -> Quat {
    from_na(&(na(a) * na(b)))
}

/// The inverse of a unit quaternion (its conjugate).
pub fn conj(q: Quat) -> Quat {
    from_na(&na(q).conjugate())
}

/// The 4-D dot product, summed in `w, x, y, z` order. Hand-written: nalgebra's
/// `Quaternion::dot` sums `(x x + z z) + (y y + w w)`, and this product feeds the Lee distance
/// `arccos |q_i . q_j|` of every distance artifact, whose values should not move in their
/// last bits for a change of library.
pub fn dot(a: Quat, b: Quat) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

pub fn neg(q: Quat) -> Quat {
    from_na(&-na(q))
}

/// The shortest-arc representative: `q` with `w >= 0` (a hemisphere rule nalgebra has no
/// name for).
pub fn fold(q: Quat) -> Quat {
    if q[0] < 0.0 {
        neg(q)
    } else {
        q
    }
}

/// `q / |q|` (NaN for the zero quaternion, which the callers' validation refuses).
pub fn normalize(q: Quat) -> Quat {
    from_na(&na(q).normalize())
}

/// `a^-1 * b`, the rotation that takes `a` to `b`.
pub fn relative(a: Quat, b: Quat) -> Quat {
    mul(conj(a), b)
}

/// Half-angle logarithm of a unit quaternion: `(cos a, u sin a) -> a u`.
///
/// The sign of `q` is respected (no folding): callers fold first when they want the
/// shortest arc. Near the identity the series `a / sin a ~ 1 + s^2 / 6` avoids 0/0.
/// Hand-written (see the module notes): nalgebra's logarithms are the full-angle map or lose
/// precision near the identity.
pub fn log(q: Quat) -> [f64; 3] {
    let q = na(q);
    let v = q.imag();
    let s = v.norm();
    let w = q.w.clamp(-1.0, 1.0);
    let scale = if s < 1e-8 {
        // a = atan2(s, w) with w ~ 1: a / s = 1 + s^2/6 + ...
        if w >= 0.0 {
            1.0 + s * s / 6.0
        } else {
            // Angle near pi with an undefined axis: the log has norm ~ pi/2 along v.
            std::f64::consts::PI / s.max(f64::MIN_POSITIVE)
        }
    } else {
        s.atan2(w) / s
    };
    (v * scale).into()
}

/// Half-angle exponential: `v -> (cos |v|, v/|v| sin |v|)`, the exponential of the pure
/// quaternion `(0, v)` (nalgebra's `Quaternion::exp`, which gives the identity below
/// `|v| = f64::EPSILON`, where `cos |v|` is 1 and `v` is below the last bit of `w`).
pub fn exp(v: [f64; 3]) -> Quat {
    from_na(&Quaternion::from_imag(Vector3::from(v)).exp())
}

/// Rotation by `angle` radians about a unit `axis`.
pub fn from_axis_angle(axis: [f64; 3], angle: f64) -> Quat {
    let axis = Unit::new_unchecked(Vector3::from(axis));
    from_na(UnitQuaternion::from_axis_angle(&axis, angle).quaternion())
}

/// The yaw (radians about world Y, BVH's up) of a rotation: the angle of the twist of its
/// swing-twist decomposition about Y, `2 atan2(y, w)`. A half turn about a horizontal axis has
/// no defined twist; it is called no yaw. Hand-written: nalgebra has no swing-twist
/// decomposition, and its `euler_angles` are the Z-Y-X order, whose "yaw" is about Z.
pub fn yaw(q: Quat) -> f64 {
    if q[0].abs() < 1e-12 && q[2].abs() < 1e-12 {
        return 0.0;
    }
    2.0 * q[2].atan2(q[0])
}

/// Rotates vector `v` by the unit quaternion `q` (nalgebra's `UnitQuaternion * Vector3`:
/// `v + w t + u x t` with `t = 2 u x v`, cheaper than the product `q (0, v) q^-1`).
pub fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    (unit(q) * Vector3::from(v)).into()
}

pub fn norm3(v: [f64; 3]) -> f64 {
    Vector3::from(v).norm()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn close(a: f64, b: f64) -> bool {
        (a - b).abs() < 1e-12
    }

    #[test]
    fn yaw_is_the_twist_about_y() {
        assert!(close(yaw(from_axis_angle([0.0, 1.0, 0.0], 0.7)), 0.7));
        // A pitch after the yaw does not change it; a half turn about X has none.
        let pitched =
            mul(from_axis_angle([0.0, 1.0, 0.0], -1.1), from_axis_angle([1.0, 0.0, 0.0], 0.4));
        assert!(close(yaw(pitched), -1.1));
        assert_eq!(yaw(from_axis_angle([1.0, 0.0, 0.0], std::f64::consts::PI)), 0.0);
    }

    #[test]
    fn log_of_a_rotation_has_half_its_angle() {
        let q = from_axis_angle([0.0, 0.0, 1.0], 1.2);
        let l = log(q);
        assert!(close(norm3(l), 0.6), "{l:?}");
        assert!(close(l[2], 0.6));
    }

    #[test]
    fn log_hand_computed() {
        // 90 degrees about x: q = (cos 45, sin 45, 0, 0), log = (pi/4, 0, 0).
        let h = std::f64::consts::FRAC_1_SQRT_2;
        let l = log([h, h, 0.0, 0.0]);
        assert!(close(l[0], std::f64::consts::FRAC_PI_4) && l[1] == 0.0 && l[2] == 0.0);
        assert_eq!(log(IDENTITY), [0.0, 0.0, 0.0]);
    }

    #[test]
    fn exp_log_round_trip() {
        for &(x, y, z) in
            &[(0.1, -0.2, 0.3), (1.0, 0.5, -0.25), (1e-10, 0.0, 2e-10), (0.0, 1.5, 0.0)]
        {
            let v = [x, y, z];
            let back = log(exp(v));
            for i in 0..3 {
                assert!((back[i] - v[i]).abs() < 1e-12, "{v:?} -> {back:?}");
            }
        }
    }

    /// Unit quaternions away from any special case, for the comparisons below.
    fn samples() -> Vec<Quat> {
        let mut out = Vec::new();
        for k in 0..24 {
            let t = f64::from(k);
            let axis = [(0.7 * t).sin(), (1.3 * t + 0.2).cos(), 0.5 + (0.4 * t).sin()];
            let n = norm3(axis);
            out.push(from_axis_angle(axis.map(|a| a / n), -3.0 + 0.26 * t));
        }
        out
    }

    #[test]
    fn log_is_half_of_nalgebras_full_angle_log() {
        // nalgebra's UnitQuaternion::ln (and scaled_axis) is axis times the whole angle, with
        // the sign folded; ours is the half angle of METHOD section 2 and keeps the sign.
        for q in samples() {
            let full = unit(q).scaled_axis();
            let nl = unit(q).ln().imag();
            let l = log(fold(q));
            for i in 0..3 {
                assert!((2.0 * l[i] - full[i]).abs() < 1e-12, "{q:?}: {l:?} vs {full:?}");
                assert!((nl[i] - full[i]).abs() < 1e-12, "{q:?}: ln {nl:?} vs {full:?}");
            }
            // Unfolded, the other hemisphere's log is the long way round, of norm pi - |l|.
            let long = log(neg(fold(q)));
            assert!((norm3(long) - (std::f64::consts::PI - norm3(l))).abs() < 1e-12);
        }
    }

    #[test]
    fn log_keeps_its_digits_near_the_identity() {
        // A frame-to-frame rotation of 2e-7 rad about (0.6, 0, 0.8): the log is 1e-7 along
        // it, to the last few bits (an acos of w would keep about half of them).
        let q = from_axis_angle([0.6, 0.0, 0.8], 2e-7);
        let l = log(q);
        assert!((l[0] - 0.6e-7).abs() < 1e-21 && (l[2] - 0.8e-7).abs() < 1e-21, "{l:?}");
        assert_eq!(l[1], 0.0);
        assert_eq!(exp([0.0; 3]), IDENTITY);
    }

    #[test]
    fn rotate_matches_the_sandwich_product() {
        // nalgebra's q * v (two cross products) against q (0, v) q^-1 written out.
        for q in samples() {
            for v in [[1.0, 0.0, 0.0], [0.0, -2.0, 0.5], [3.25, 1.5, -7.0]] {
                let p = mul(mul(q, [0.0, v[0], v[1], v[2]]), conj(q));
                let r = rotate(q, v);
                for i in 0..3 {
                    assert!((r[i] - p[i + 1]).abs() < 1e-12, "{q:?} {v:?}: {r:?} vs {p:?}");
                }
            }
        }
    }

    #[test]
    fn products_are_hamiltons() {
        // i j = k, j i = -k, and the product is associative on the samples.
        let (i, j) = ([0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0]);
        assert_eq!(mul(i, j), [0.0, 0.0, 0.0, 1.0]);
        assert_eq!(mul(j, i), [0.0, 0.0, 0.0, -1.0]);
        let s = samples();
        for w in s.windows(3) {
            let (a, b) = (mul(mul(w[0], w[1]), w[2]), mul(w[0], mul(w[1], w[2])));
            assert!((0..4).all(|k| (a[k] - b[k]).abs() < 1e-12), "{a:?} vs {b:?}");
        }
        assert!(s.iter().all(|&q| (dot(normalize(q), normalize(q)) - 1.0).abs() < 1e-15));
    }

    #[test]
    fn fold_and_relative() {
        let a = from_axis_angle([0.0, 1.0, 0.0], 0.3);
        let b = from_axis_angle([0.0, 1.0, 0.0], 0.7);
        let r = log(fold(relative(a, neg(b))));
        assert!(close(r[1], 0.2), "{r:?}");
        let v =
            rotate(from_axis_angle([0.0, 0.0, 1.0], std::f64::consts::FRAC_PI_2), [1.0, 0.0, 0.0]);
        assert!(close(v[0], 0.0) && close(v[1], 1.0));
    }
}
