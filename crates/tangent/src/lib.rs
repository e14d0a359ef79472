//! Lee-Shin tangent-space linearisation of a Motion into frame vectors (METHOD section 2).
//!
//! Each joint's rotation track is unrolled into a path in R^3 by summing the half-angle logs
//! of the frame-to-frame relative rotations. The frame vector of frame `i` stacks those
//! per-joint points, so the L2 metric can compare frames with a plain Euclidean distance.

use reseq_artifacts::{quat, ArtifactKind, GlobalDof, Header, Motion, Payload, Tangent};

/// How the Motion is linearised.
#[derive(Debug, Clone, Copy, PartialEq, Eq, serde::Serialize)]
pub struct TangentSettings {
    /// Whether the root orientation and translation are appended to each frame vector.
    pub global: GlobalDof,
}

/// Global degrees of freedom excluded: the pose alone, wherever the figure stands.
impl Default for TangentSettings {
    fn default() -> Self {
        TangentSettings { global: GlobalDof::Exclude }
    }
}

/// Why a Motion could not be linearised.
#[derive(Debug, thiserror::Error)]
pub enum TangentError {
    #[error("the motion has no frames; there is nothing to linearise")]
    NoFrames,
    #[error("inconsistent motion: {0}")]
    InvalidMotion(String),
    #[error(
        "the skeleton has only its root joint ({root}); with global degrees of freedom excluded \
         the frame vectors would be empty (include them, or use a skeleton with more joints)"
    )]
    OnlyRoot { root: String },
}

/// The artifact header for a Tangent made with `settings` (the CLI adds input digests).
pub fn header(settings: &TangentSettings) -> Header {
    Header::new(ArtifactKind::Tangent, env!("CARGO_PKG_NAME"), env!("CARGO_PKG_VERSION"))
        .settings_of(settings)
}

/// Linearises `motion` into one frame vector per frame.
///
/// Layout of a row: `nu[i,k]` (3 values) for the non-root joints `k = 1..m-1` in skeleton
/// order; with [`GlobalDof::Include`] then the root's `nu[i,0]` (3) and the root translation
/// relative to the clip's first frame divided by the rest height `H` (3).
///
/// A Motion made of several clips (`clip_starts`) is linearised clip by clip: `nu` restarts
/// at 0 at each clip start and the translation is taken relative to the clip's first frame.
/// The frames of two clips are not consecutive in time, so a relative rotation across the
/// boundary would be meaningless (and the time chain never crosses a boundary either).
pub fn linearise(motion: &Motion, settings: &TangentSettings) -> Result<Tangent, TangentError> {
    motion.validate().map_err(TangentError::InvalidMotion)?;
    let n = motion.frames;
    if n == 0 {
        return Err(TangentError::NoFrames);
    }
    let m = motion.joint_count();
    let include = settings.global == GlobalDof::Include;
    if m == 1 && !include {
        return Err(TangentError::OnlyRoot { root: motion.skeleton.joints[0].name.clone() });
    }

    let dim = 3 * (m - 1) + if include { 6 } else { 0 };
    let mut values = vec![0.0; n * dim];
    let h = motion.height;
    for (start, end) in clip_ranges(&motion.clip_starts, n) {
        // Frame `start` keeps nu = 0 and translation 0: the row is already zero.
        for i in start + 1..end {
            let (done, rest) = values.split_at_mut(i * dim);
            let prev = &done[(i - 1) * dim..];
            let row = &mut rest[..dim];
            for k in 0..m {
                // The root's nu goes after the other joints (only when included).
                let at = if k == 0 {
                    if !include {
                        continue;
                    }
                    3 * (m - 1)
                } else {
                    3 * (k - 1)
                };
                let step = quat::log(quat::fold(quat::relative(
                    motion.rotation(i - 1, k),
                    motion.rotation(i, k),
                )));
                for c in 0..3 {
                    row[at + c] = prev[at + c] + step[c];
                }
            }
            if include {
                let at = 3 * (m - 1) + 3;
                let p = motion.root_positions[i];
                let p0 = motion.root_positions[start];
                for c in 0..3 {
                    row[at + c] = (p[c] - p0[c]) / h;
                }
            }
        }
    }
    Ok(Tangent { frames: n, dim, values, global: settings.global })
}

/// `[start, end)` of each clip (`clip_starts` is validated by `Motion::validate`).
fn clip_ranges(clip_starts: &[usize], n: usize) -> Vec<(usize, usize)> {
    reseq_artifacts::clips::ranges(clip_starts, n)
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use reseq_artifacts::{Joint, Skeleton};

    /// A Motion from per-frame per-joint quaternions (`rots[frame][joint]`) and root positions.
    fn motion(rots: &[Vec<[f64; 4]>], pos: &[[f64; 3]], height: f64, clips: &[usize]) -> Motion {
        let n = rots.len();
        let m = rots.first().map_or(2, |r| r.len());
        let joints = (0..m)
            .map(|k| Joint {
                name: format!("j{k}"),
                parent: if k == 0 { None } else { Some(k - 1) },
                offset: [0.0, 1.0, 0.0],
                channels: Vec::new(),
                end_site: None,
            })
            .collect();
        let mo = Motion {
            sources: vec!["test".into()],
            skeleton: Skeleton { joints },
            frame_time: 1.0 / 120.0,
            frames: n,
            channels: Vec::new(),
            value_text: Default::default(),
            rotations: rots.iter().flatten().copied().collect(),
            root_positions: pos.to_vec(),
            height,
            clip_starts: clips.to_vec(),
            source_frames: (0..n).collect(),
            lead_in_dropped: vec![0],
            every: 1,
            up: reseq_artifacts::Up::Y,
            up_given: false,
        };
        mo.validate().unwrap();
        mo
    }

    fn still(n: usize, m: usize) -> (Vec<Vec<[f64; 4]>>, Vec<[f64; 3]>) {
        (vec![vec![quat::IDENTITY; m]; n], vec![[0.0; 3]; n])
    }

    const EXCLUDE: TangentSettings = TangentSettings { global: GlobalDof::Exclude };
    const INCLUDE: TangentSettings = TangentSettings { global: GlobalDof::Include };

    fn unit(v: [f64; 3]) -> [f64; 3] {
        let n = quat::norm3(v);
        [v[0] / n, v[1] / n, v[2] / n]
    }

    #[test]
    fn constant_rate_rotation_is_linear_in_time() {
        // 100 steps of 0.1 rad: 10 rad in all, so the stored quaternion changes sign on the way
        // (from_axis_angle past 2 pi) and nu must keep growing linearly regardless.
        let axis = unit([1.0, 2.0, -2.0]);
        let step = 0.1;
        let n = 100;
        let (mut rots, pos) = still(n, 3);
        for (i, r) in rots.iter_mut().enumerate() {
            r[2] = quat::from_axis_angle(axis, step * i as f64);
        }
        let t = linearise(&motion(&rots, &pos, 1.0, &[0]), &EXCLUDE).unwrap();
        assert_eq!(t.dim, 6);
        for i in 0..n {
            let row = t.row(i);
            assert_eq!(&row[..3], &[0.0; 3], "joint 1 does not move");
            for c in 0..3 {
                let want = i as f64 * (step / 2.0) * axis[c];
                assert!((row[3 + c] - want).abs() < 1e-12, "frame {i}: {row:?} vs {want}");
            }
        }
    }

    #[test]
    fn a_1_2_rad_step_gives_a_log_step_of_norm_0_6() {
        let (mut rots, pos) = still(2, 2);
        rots[1][1] = quat::from_axis_angle(unit([0.0, 3.0, 4.0]), 1.2);
        let t = linearise(&motion(&rots, &pos, 1.0, &[0]), &EXCLUDE).unwrap();
        let r = t.row(1);
        assert!((quat::norm3([r[0], r[1], r[2]]) - 0.6).abs() < 1e-12, "{r:?}");
        assert!((r[1] - 0.36).abs() < 1e-12 && (r[2] - 0.48).abs() < 1e-12, "{r:?}");
    }

    #[test]
    fn dimensions_and_the_root_is_counted_once() {
        let m = 5;
        let n = 4;
        let (mut rots, mut pos) = still(n, m);
        // Only the root moves: rotation about z by 0.2 per frame, translation along x.
        for i in 0..n {
            rots[i][0] = quat::from_axis_angle([0.0, 0.0, 1.0], 0.2 * i as f64);
            pos[i] = [i as f64, 0.0, 0.0];
        }
        let mo = motion(&rots, &pos, 2.0, &[0]);
        let ex = linearise(&mo, &EXCLUDE).unwrap();
        assert_eq!(ex.dim, 3 * (m - 1));
        assert_eq!(ex.global, GlobalDof::Exclude);
        assert!(ex.values.iter().all(|&v| v == 0.0), "the root leaks into excluded vectors");

        let inc = linearise(&mo, &INCLUDE).unwrap();
        assert_eq!(inc.dim, 3 * (m - 1) + 6);
        assert_eq!(inc.global, GlobalDof::Include);
        for i in 0..n {
            let row = inc.row(i);
            // Non-root block untouched by the root's motion: the root is not among them.
            assert!(row[..3 * (m - 1)].iter().all(|&v| v == 0.0), "frame {i}: {row:?}");
            let nu = &row[3 * (m - 1)..3 * (m - 1) + 3];
            assert!(nu[0] == 0.0 && nu[1] == 0.0 && (nu[2] - 0.1 * i as f64).abs() < 1e-12);
            let tr = &row[3 * (m - 1) + 3..];
            assert_eq!(tr, &[i as f64 / 2.0, 0.0, 0.0]);
        }
    }

    #[test]
    fn translation_is_relative_to_frame_0_over_h() {
        let (rots, _) = still(3, 2);
        let pos = [[10.0, 20.0, 30.0], [12.0, 20.0, 27.0], [9.0, 24.0, 30.5]];
        let t = linearise(&motion(&rots, &pos, 2.0, &[0]), &INCLUDE).unwrap();
        assert_eq!(t.dim, 9);
        assert_eq!(&t.row(0)[6..], &[0.0, 0.0, 0.0]);
        assert_eq!(&t.row(1)[6..], &[1.0, 0.0, -1.5]);
        assert_eq!(&t.row(2)[6..], &[-0.5, 2.0, 0.25]);
    }

    #[test]
    fn sign_flips_of_stored_quaternions_give_the_same_nu() {
        let n = 12;
        let (mut rots, pos) = still(n, 4);
        for (i, r) in rots.iter_mut().enumerate() {
            let x = i as f64;
            r[0] = quat::from_axis_angle(unit([1.0, 0.5, 0.0]), 0.3 * x);
            r[1] = quat::from_axis_angle(unit([0.2, -1.0, 0.7]), 0.5 * x.sin() + 0.1 * x);
            r[2] = quat::normalize([1.0, 0.3 * x.cos(), 0.1 * x, -0.05 * x * x]);
            r[3] = quat::from_axis_angle([0.0, 0.0, 1.0], 0.4 * x);
        }
        let mut flipped = rots.clone();
        for (i, r) in flipped.iter_mut().enumerate() {
            for (k, q) in r.iter_mut().enumerate() {
                if (i + k) % 2 == 1 || i % 5 == 0 {
                    *q = quat::neg(*q);
                }
            }
        }
        for s in [EXCLUDE, INCLUDE] {
            let a = linearise(&motion(&rots, &pos, 1.0, &[0]), &s).unwrap();
            let b = linearise(&motion(&flipped, &pos, 1.0, &[0]), &s).unwrap();
            for (x, y) in a.values.iter().zip(&b.values) {
                assert!((x - y).abs() < 1e-12, "{x} vs {y}");
            }
            assert!(a.values.iter().any(|&v| v.abs() > 0.1), "the test motion must move");
        }
    }

    #[test]
    fn nu_restarts_at_each_clip_start() {
        let axis = [0.0, 1.0, 0.0];
        let n = 6;
        let (mut rots, mut pos) = still(n, 2);
        for i in 0..n {
            rots[i][1] = quat::from_axis_angle(axis, 0.2 * i as f64);
            pos[i] = [0.0, 0.0, 3.0 * i as f64];
        }
        let t = linearise(&motion(&rots, &pos, 3.0, &[0, 4]), &INCLUDE).unwrap();
        for i in 0..n {
            let (local, start) = if i < 4 { (i, 0) } else { (i - 4, 4) };
            let row = t.row(i);
            assert!((row[1] - 0.1 * local as f64).abs() < 1e-12, "frame {i}: {row:?}");
            assert_eq!(row[8], (3.0 * i as f64 - 3.0 * start as f64) / 3.0, "frame {i}");
        }
    }

    #[test]
    fn one_frame_is_all_zeros_and_zero_frames_is_an_error() {
        let (rots, pos) = still(1, 3);
        let t = linearise(&motion(&rots, &pos, 1.0, &[0]), &INCLUDE).unwrap();
        assert_eq!((t.frames, t.dim), (1, 12));
        assert!(t.values.iter().all(|&v| v == 0.0));

        let empty = motion(&[], &[], 1.0, &[]);
        assert!(matches!(linearise(&empty, &EXCLUDE), Err(TangentError::NoFrames)));
        let e = linearise(&empty, &EXCLUDE).unwrap_err().to_string();
        assert_eq!(e, "the motion has no frames; there is nothing to linearise");
    }

    #[test]
    fn bad_inputs_are_errors_not_panics() {
        let (rots, pos) = still(2, 1);
        let only_root = motion(&rots, &pos, 1.0, &[0]);
        let e = linearise(&only_root, &EXCLUDE).unwrap_err();
        assert!(matches!(e, TangentError::OnlyRoot { .. }), "{e}");
        assert_eq!(linearise(&only_root, &INCLUDE).unwrap().dim, 6);

        // Valid motions, then a stored value broken as a crafted artifact could break it.
        let (rots, pos) = still(3, 3);
        let mut bad = motion(&rots, &pos, 1.0, &[0]);
        bad.rotations[2 * 3 + 1] = [2.0, 0.0, 0.0, 0.0];
        let e = linearise(&bad, &EXCLUDE).unwrap_err();
        assert!(
            matches!(&e, TangentError::InvalidMotion(m) if m.contains("frame 2, joint 1")),
            "{e}"
        );
        bad.rotations[2 * 3 + 1] = [f64::NAN, 0.0, 0.0, 0.0];
        assert!(linearise(&bad, &EXCLUDE).is_err());

        let mut bad = motion(&rots, &pos, 1.0, &[0]);
        bad.root_positions[1][2] = f64::INFINITY;
        let e = linearise(&bad, &INCLUDE).unwrap_err();
        assert!(
            matches!(&e, TangentError::InvalidMotion(m) if m.contains("frame 1: root position")),
            "{e}"
        );

        let (rots, pos) = still(3, 3);
        let mut broken = motion(&rots, &pos, 1.0, &[0]);
        broken.rotations.pop();
        let e = linearise(&broken, &EXCLUDE).unwrap_err();
        assert!(matches!(e, TangentError::InvalidMotion(_)), "{e}");
        assert!(e.to_string().starts_with("inconsistent motion: "), "{e}");
    }

    #[test]
    fn header_records_the_setting() {
        let h = header(&INCLUDE);
        assert_eq!(h.kind, ArtifactKind::Tangent);
        assert_eq!(h.producer, "reseq-tangent");
        assert_eq!(h.settings.get("global").map(String::as_str), Some("include"));
        assert_eq!(header(&EXCLUDE).settings["global"], "exclude");
    }
}
