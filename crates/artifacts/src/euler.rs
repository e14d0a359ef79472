//! BVH Euler angles <-> quaternions.
//!
//! A joint's rotation channels are applied in the order listed, each about the joint's own
//! (already rotated) axes: `Zrotation Yrotation Xrotation` is `Rz * Ry * Rx` (METHOD
//! section 1). Angles are degrees in the file.
//!
//! The rotations are nalgebra's (`UnitQuaternion`, `Rotation3`, `Vector3`). What stays
//! hand-written, and why: nalgebra's `from_euler_angles` / `euler_angles` are the one order
//! Z-Y-X (`Rz * Ry * Rx`), while a BVH joint may list any of the six orders (or one or two
//! rotation channels), so a rotation is built as the product of its channels' axis rotations
//! and taken apart by the closed forms below. `Rotation3::euler_angles_ordered` handles any
//! order, but takes the middle angle from an `acos` (ill-conditioned near gimbal lock, where
//! our `atan2` is not), and at gimbal lock sets the third angle to 0 where we keep the
//! previous frame's; nor does it choose, of the two solutions, the one nearest the previous
//! frame, the sign-continuity rule that keeps a written clip free of 360-degree jumps.

use crate::quat::{self, Quat};
use crate::{Channel, Joint};
use nalgebra::{Matrix3, Rotation3, Unit, UnitQuaternion, Vector3};

/// The unit axis of channel axis index `axis` (0 = X, 1 = Y, 2 = Z).
fn axis(axis: usize) -> Unit<Vector3<f64>> {
    Unit::new_unchecked(Vector3::ith(axis, 1.0))
}

/// The rotation of one joint from its channel values (`values[k]` belongs to `channels[k]`):
/// the product, left to right, of the rotation channels' axis rotations. Position channels
/// are skipped; a joint without rotation channels gets the identity.
pub fn joint_rotation(channels: &[Channel], values: &[f64]) -> Quat {
    let mut q = UnitQuaternion::identity();
    for (c, &v) in channels.iter().zip(values) {
        if c.is_rotation() {
            q *= UnitQuaternion::from_axis_angle(&axis(c.axis()), v.to_radians());
        }
    }
    quat::from_na(q.quaternion())
}

/// The quaternion `[w, x, y, z]` of Euler angles in degrees, `degrees[k]` about `order[k]`,
/// applied in the listed order (`[Z, Y, X]` is `Rz * Ry * Rx`). Position channels in `order`
/// contribute nothing.
pub fn euler_to_quat(order: [Channel; 3], degrees: [f64; 3]) -> [f64; 4] {
    joint_rotation(&order, &degrees)
}

/// The joint's three rotation channels in listed order, if it has exactly one rotation channel
/// per axis (what [`quat_to_euler`] needs and what the writer requires of a rotating joint).
pub fn rotation_order(joint: &Joint) -> Option<[Channel; 3]> {
    let rot: Vec<Channel> = joint.channels.iter().copied().filter(|c| c.is_rotation()).collect();
    match rot.as_slice() {
        &[a, b, c] if a.axis() != b.axis() && b.axis() != c.axis() && a.axis() != c.axis() => {
            Some([a, b, c])
        }
        _ => None,
    }
}

/// The angles in degrees, one per rotation channel of `rotation` (the joint's rotation
/// channels in listed order: one, two or three, distinct axes), of the rotation `q`, each
/// unwrapped to the nearest multiple of 360 of `previous` (the same channels' previous
/// values) when given. Three channels are [`quat_to_euler`]. One channel about axis `a`
/// gets `q`'s twist about `a`; two channels `a, b` (`Ra * Rb`) get the `a` angle that turns
/// the `b` axis where `q` turns it, then the twist about `b` of the rest. Both are exact for
/// a rotation the channels can express (a copied or blended hinge) and otherwise the
/// closest such rotation in those terms. None for anything else (no rotation channel, a
/// repeated axis, a position channel). The angles are not checked: a rotation or a previous
/// value that is not finite gives angles that are not (the caller says so).
pub fn joint_angles(q: Quat, rotation: &[Channel], previous: Option<&[f64]>) -> Option<Vec<f64>> {
    if rotation.iter().any(|c| !c.is_rotation()) {
        return None;
    }
    let prev = |i: usize| previous.and_then(|p| p.get(i).copied());
    let unwrap = |x: f64, i: usize| prev(i).map_or(x, |p| unwrap_near(x, p));
    let q = quat::unit(quat::normalize(q));
    // The swing-twist decomposition's twist about a coordinate axis (nalgebra has none).
    let twist = |q: &UnitQuaternion<f64>, axis: usize| 2.0 * q.imag()[axis].atan2(q.w);
    match *rotation {
        [a] => Some(vec![unwrap(twist(&q, a.axis()).to_degrees(), 0)]),
        [a, b] if a.axis() != b.axis() => {
            let (ea, eb) = (axis(a.axis()), axis(b.axis()));
            let v = q * eb.into_inner();
            let c = ea.cross(&eb);
            let alpha = v.dot(&c).atan2(v.dot(&eb));
            let rest = UnitQuaternion::from_axis_angle(&ea, -alpha) * q;
            let beta = twist(&rest, b.axis());
            Some(vec![unwrap(alpha.to_degrees(), 0), unwrap(beta.to_degrees(), 1)])
        }
        [a, b, c] if a.axis() != b.axis() && b.axis() != c.axis() && a.axis() != c.axis() => {
            let p = previous.filter(|p| p.len() == 3).map(|p| [p[0], p[1], p[2]]);
            Some(quat_to_euler(quat::from_na(q.quaternion()), [a, b, c], p).to_vec())
        }
        _ => None,
    }
}

/// The rotation matrix of `q`, normalised first.
fn matrix(q: Quat) -> Rotation3<f64> {
    quat::unit(quat::normalize(q)).to_rotation_matrix()
}

/// Moves `x` by a multiple of 360 to the value closest to `near`.
fn unwrap_near(x: f64, near: f64) -> f64 {
    x + 360.0 * ((near - x) / 360.0).round()
}

/// Euler angles in degrees, in the channel order `order` (`result[k]` is about `order[k]`),
/// of the rotation `q` (normalised first).
///
/// Of the two Euler solutions, each shifted by any multiple of 360 degrees, the one closest
/// to `previous_degrees` is returned, so a sequence of frames has no 360-degree jumps. With
/// no previous frame, the principal solution (middle angle in [-90, 90], others in
/// (-180, 180]). At gimbal lock the third angle keeps its previous value (or 0).
///
/// `order` must be the three rotation channels, one per axis, in any order (see
/// [`rotation_order`]); for anything else, or a zero quaternion, the result is NaN, which the
/// writers refuse.
pub fn quat_to_euler(
    q: [f64; 4],
    order: [Channel; 3],
    previous_degrees: Option<[f64; 3]>,
) -> [f64; 3] {
    let [i, j, k] = order.map(Channel::axis);
    if order.iter().any(|c| !c.is_rotation()) || i == j || j == k || i == k {
        return [f64::NAN; 3];
    }
    let rot = matrix(q);
    let r: &Matrix3<f64> = rot.matrix();
    // Even permutations (XYZ, YZX, ZXY) have s = 1.
    let s = if j == (i + 1) % 3 { 1.0 } else { -1.0 };
    let cos_b = (r[(i, i)] * r[(i, i)] + r[(i, j)] * r[(i, j)]).sqrt();
    let b = (s * r[(i, k)]).clamp(-1.0, 1.0).atan2(cos_b);
    let (a, c) = if cos_b > 1e-9 {
        ((-s * r[(j, k)]).atan2(r[(k, k)]), (-s * r[(i, j)]).atan2(r[(i, i)]))
    } else {
        // Gimbal lock: only a + c (or a - c) is defined. Keep c and solve for a from
        // Ra(a) = R Rc(-c) Rb(-b).
        let c = previous_degrees.map_or(0.0, |p| p[2].to_radians());
        let m = rot
            * Rotation3::from_axis_angle(&axis(k), -c)
            * Rotation3::from_axis_angle(&axis(j), -b);
        let (p, n) = ((i + 2) % 3, (i + 1) % 3);
        (m[(p, n)].atan2(m[(n, n)]), c)
    };
    let first = [a.to_degrees(), b.to_degrees(), c.to_degrees()];
    let Some(prev) = previous_degrees else {
        return first;
    };
    // The other solution: (a + 180, 180 - b, c + 180).
    let second = [first[0] + 180.0, 180.0 - first[1], first[2] + 180.0];
    let near = |sol: [f64; 3]| -> ([f64; 3], f64) {
        let u = [
            unwrap_near(sol[0], prev[0]),
            unwrap_near(sol[1], prev[1]),
            unwrap_near(sol[2], prev[2]),
        ];
        let d = (0..3).map(|t| (u[t] - prev[t]).powi(2)).sum();
        (u, d)
    };
    let (u1, d1) = near(first);
    let (u2, d2) = near(second);
    if d2 < d1 {
        u2
    } else {
        u1
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use Channel::{Xrotation as X, Yrotation as Y, Zrotation as Z};

    const ORDERS: [[Channel; 3]; 6] =
        [[X, Y, Z], [X, Z, Y], [Y, X, Z], [Y, Z, X], [Z, X, Y], [Z, Y, X]];

    /// Rotation matrices written out by hand (right handed, counter-clockwise for a positive
    /// angle looking down the axis), independent of the quaternion code.
    fn hand_matrix(c: Channel, degrees: f64) -> [[f64; 3]; 3] {
        let (s, co) = degrees.to_radians().sin_cos();
        match c {
            X => [[1.0, 0.0, 0.0], [0.0, co, -s], [0.0, s, co]],
            Y => [[co, 0.0, s], [0.0, 1.0, 0.0], [-s, 0.0, co]],
            Z => [[co, -s, 0.0], [s, co, 0.0], [0.0, 0.0, 1.0]],
            _ => unreachable!(),
        }
    }

    fn mat_mul(a: &[[f64; 3]; 3], b: &[[f64; 3]; 3]) -> [[f64; 3]; 3] {
        let mut out = [[0.0; 3]; 3];
        for (r, row) in out.iter_mut().enumerate() {
            for (c, v) in row.iter_mut().enumerate() {
                *v = (0..3).map(|k| a[r][k] * b[k][c]).sum();
            }
        }
        out
    }

    fn apply(m: &[[f64; 3]; 3], v: [f64; 3]) -> [f64; 3] {
        [0, 1, 2].map(|r| m[r][0] * v[0] + m[r][1] * v[1] + m[r][2] * v[2])
    }

    const ANGLES: [[f64; 3]; 7] = [
        [10.0, 20.0, 30.0],
        [-45.0, 60.0, 170.0],
        [179.0, -89.0, -179.0],
        [0.0, 0.0, 0.0],
        [90.0, 0.0, -90.0],
        [-120.0, 35.5, 12.25],
        [33.0, -71.0, 150.0],
    ];

    #[test]
    fn euler_to_quat_matches_the_matrix_product_for_all_orders() {
        let vectors = [[1.0, 0.0, 0.0], [0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.3, -1.2, 2.5]];
        for order in ORDERS {
            for angles in ANGLES {
                let m = mat_mul(
                    &mat_mul(&hand_matrix(order[0], angles[0]), &hand_matrix(order[1], angles[1])),
                    &hand_matrix(order[2], angles[2]),
                );
                let q = euler_to_quat(order, angles);
                assert!((quat::dot(q, q) - 1.0).abs() < 1e-12);
                for v in vectors {
                    let a = apply(&m, v);
                    let b = quat::rotate(q, v);
                    for t in 0..3 {
                        assert!(
                            (a[t] - b[t]).abs() < 1e-12,
                            "{order:?} {angles:?} {v:?}: {a:?} vs {b:?}"
                        );
                    }
                }
            }
        }
    }

    #[test]
    fn zyx_is_rz_ry_rx_in_that_order() {
        // Rz(90) * Rx(90) takes y to x-direction? Rx(90) y = z, then Rz(90) z = z.
        // Rx(90) * Rz(90): Rz(90) y = -x, then Rx(90) -x = -x. Distinguishes the orders.
        let q = euler_to_quat([Z, Y, X], [90.0, 0.0, 90.0]);
        let v = quat::rotate(q, [0.0, 1.0, 0.0]);
        assert!((v[2] - 1.0).abs() < 1e-12, "{v:?}");
        let q = euler_to_quat([X, Y, Z], [90.0, 0.0, 90.0]);
        let v = quat::rotate(q, [0.0, 1.0, 0.0]);
        assert!((v[0] + 1.0).abs() < 1e-12, "{v:?}");
    }

    fn same_rotation(a: Quat, b: Quat) -> bool {
        quat::dot(a, b).abs() > 1.0 - 1e-12
    }

    #[test]
    fn quat_to_euler_round_trips_for_all_orders() {
        for order in ORDERS {
            for angles in ANGLES {
                let q = euler_to_quat(order, angles);
                let e = quat_to_euler(q, order, None);
                assert!(same_rotation(euler_to_quat(order, e), q), "{order:?} {angles:?} -> {e:?}");
                // Away from gimbal lock the principal solution is the input itself.
                if angles[1].abs() < 89.5 && angles.iter().all(|a| a.abs() < 180.0) {
                    for t in 0..3 {
                        assert!((e[t] - angles[t]).abs() < 1e-9, "{order:?} {angles:?} -> {e:?}");
                    }
                }
                // With the input as the previous frame, the input comes back.
                let e = quat_to_euler(q, order, Some(angles));
                for t in 0..3 {
                    assert!((e[t] - angles[t]).abs() < 1e-6, "{order:?} {angles:?} -> {e:?}");
                }
            }
        }
    }

    #[test]
    fn gimbal_lock_keeps_the_rotation() {
        for order in ORDERS {
            for prev in [None, Some([10.0, 89.0, 25.0])] {
                let angles = [40.0, 90.0, 25.0];
                let q = euler_to_quat(order, angles);
                let e = quat_to_euler(q, order, prev);
                assert!(same_rotation(euler_to_quat(order, e), q), "{order:?} -> {e:?}");
                assert!((e[1] - 90.0).abs() < 1e-6);
            }
        }
    }

    #[test]
    fn sequence_crossing_180_stays_continuous() {
        for order in ORDERS {
            let mut prev: Option<[f64; 3]> = None;
            for step in 0..=120 {
                // The first angle turns 170 -> 230 degrees, past 180; the others wobble.
                let t = f64::from(step);
                let angles = [170.0 + 0.5 * t, 20.0 * (t / 15.0).sin(), -175.0 - 0.2 * t];
                let q = euler_to_quat(order, angles);
                let e = quat_to_euler(q, order, prev);
                assert!(same_rotation(euler_to_quat(order, e), q));
                if let Some(p) = prev {
                    for k in 0..3 {
                        assert!((e[k] - p[k]).abs() < 5.0, "{order:?} step {step}: {p:?} -> {e:?}");
                    }
                }
                // Unwrapped, the sequence is the input itself.
                for k in 0..3 {
                    assert!(
                        (e[k] - angles[k]).abs() < 1e-6,
                        "{order:?} step {step}: {e:?} vs {angles:?}"
                    );
                }
                prev = Some(e);
            }
        }
    }

    #[test]
    fn bad_orders_give_nan() {
        let q = quat::IDENTITY;
        assert!(quat_to_euler(q, [X, X, Z], None)[0].is_nan());
        assert!(quat_to_euler(q, [Channel::Xposition, Y, Z], None)[0].is_nan());
    }

    #[test]
    fn angles_of_one_and_two_channel_joints_are_exact() {
        use Channel::{Xrotation as X, Yrotation as Y, Zrotation as Z};
        // One channel: the angle back, unwrapped near the previous value.
        let q = joint_rotation(&[X], &[-130.0]);
        let a = joint_angles(q, &[X], None).unwrap();
        assert!((a[0] + 130.0).abs() < 1e-9, "{a:?}");
        let a = joint_angles(q, &[X], Some(&[220.0])).unwrap();
        assert!((a[0] - 230.0).abs() < 1e-9, "{a:?}");
        // Two channels, in both orders, with a middle angle past 90 degrees.
        for order in [[Z, X], [X, Y], [Y, Z], [X, Z]] {
            let q = joint_rotation(&order, &[35.0, 120.0]);
            let a = joint_angles(q, &order, None).unwrap();
            let back = joint_rotation(&order, &a);
            assert!(quat::dot(q, back).abs() > 1.0 - 1e-12, "{order:?} {a:?}");
            assert!((a[0] - 35.0).abs() < 1e-9 && (a[1] - 120.0).abs() < 1e-9, "{a:?}");
        }
        // Three channels are quat_to_euler; a repeated axis or a position is no order.
        let q = joint_rotation(&[Z, X, Y], &[10.0, 20.0, 30.0]);
        let a = joint_angles(q, &[Z, X, Y], None).unwrap();
        assert!((a[1] - 20.0).abs() < 1e-9, "{a:?}");
        assert_eq!(joint_angles(q, &[X, X], None), None);
        assert_eq!(joint_angles(q, &[X, Y, X], None), None);
        // A rotation that is not finite gives angles that are not, for the caller to refuse.
        let nan = [f64::NAN; 4];
        for order in [&[X][..], &[Z, X], &[Z, X, Y]] {
            let a = joint_angles(nan, order, None).unwrap();
            assert!(a.iter().any(|v| v.is_nan()), "{order:?}: {a:?}");
        }
        assert_eq!(joint_angles(q, &[Channel::Xposition], None), None);
        assert_eq!(joint_angles(q, &[], None), None);
    }

    #[test]
    fn rotation_order_of_joints() {
        let j = Joint {
            name: "a".into(),
            parent: None,
            offset: [0.0; 3],
            channels: vec![Channel::Xposition, Channel::Yposition, Channel::Zposition, Z, X, Y],
            end_site: None,
        };
        assert_eq!(rotation_order(&j), Some([Z, X, Y]));
        let j = Joint { channels: vec![Z, X], ..j };
        assert_eq!(rotation_order(&j), None);
    }
}
