//! Unit-quaternion arithmetic shared by the stages that read a [`crate::Motion`].
//!
//! Quaternions are `[w, x, y, z]`. The logarithm is the HALF-angle map of METHOD section 2:
//! for `q = (cos a, u sin a)`, `log q = a u`, so a rotation by angle `t` has a log of norm
//! `t / 2`. (nalgebra's `UnitQuaternion::ln` is the full-angle map; it is not used here.)

pub type Quat = [f64; 4];

pub const IDENTITY: Quat = [1.0, 0.0, 0.0, 0.0];

/// Hamilton product `a * b`.
pub fn mul(a: Quat, b: Quat) -> Quat {
    let [aw, ax, ay, az] = a;
    let [bw, bx, by, bz] = b;
    [
        aw * bw - ax * bx - ay * by - az * bz,
        aw * bx + ax * bw + ay * bz - az * by,
        aw * by - ax * bz + ay * bw + az * bx,
        aw * bz + ax * by - ay * bx + az * bw,
    ]
}

/// The inverse of a unit quaternion (its conjugate).
pub fn conj(q: Quat) -> Quat {
    [q[0], -q[1], -q[2], -q[3]]
}

pub fn dot(a: Quat, b: Quat) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2] + a[3] * b[3]
}

pub fn neg(q: Quat) -> Quat {
    [-q[0], -q[1], -q[2], -q[3]]
}

/// The shortest-arc representative: `q` with `w >= 0`.
pub fn fold(q: Quat) -> Quat {
    if q[0] < 0.0 {
        neg(q)
    } else {
        q
    }
}

pub fn normalize(q: Quat) -> Quat {
    let n = dot(q, q).sqrt();
    [q[0] / n, q[1] / n, q[2] / n, q[3] / n]
}

/// `a^-1 * b`, the rotation that takes `a` to `b`.
pub fn relative(a: Quat, b: Quat) -> Quat {
    mul(conj(a), b)
}

/// Half-angle logarithm of a unit quaternion: `(cos a, u sin a) -> a u`.
///
/// The sign of `q` is respected (no folding): callers fold first when they want the
/// shortest arc. Near the identity the series `a / sin a ~ 1 + s^2 / 6` avoids 0/0.
pub fn log(q: Quat) -> [f64; 3] {
    let v = [q[1], q[2], q[3]];
    let s = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    let w = q[0].clamp(-1.0, 1.0);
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
    [v[0] * scale, v[1] * scale, v[2] * scale]
}

/// Half-angle exponential: `v -> (cos |v|, v/|v| sin |v|)`.
pub fn exp(v: [f64; 3]) -> Quat {
    let a = (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt();
    // sin(a)/a ~ 1 - a^2/6 near zero.
    let sinc = if a < 1e-8 { 1.0 - a * a / 6.0 } else { a.sin() / a };
    [a.cos(), v[0] * sinc, v[1] * sinc, v[2] * sinc]
}

/// Rotation by `angle` radians about a unit `axis`.
pub fn from_axis_angle(axis: [f64; 3], angle: f64) -> Quat {
    let h = angle / 2.0;
    let s = h.sin();
    [h.cos(), axis[0] * s, axis[1] * s, axis[2] * s]
}

/// Rotates vector `v` by the unit quaternion `q`.
/// The yaw (radians about world Y, BVH's up) of a rotation: the angle of the twist of its
/// swing-twist decomposition about Y, `2 atan2(y, w)`. A half turn about a horizontal axis has
/// no defined twist; it is called no yaw.
pub fn yaw(q: Quat) -> f64 {
    if q[0].abs() < 1e-12 && q[2].abs() < 1e-12 {
        return 0.0;
    }
    2.0 * q[2].atan2(q[0])
}

pub fn rotate(q: Quat, v: [f64; 3]) -> [f64; 3] {
    let p = mul(mul(q, [0.0, v[0], v[1], v[2]]), conj(q));
    [p[1], p[2], p[3]]
}

pub fn norm3(v: [f64; 3]) -> f64 {
    (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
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
