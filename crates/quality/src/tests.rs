#![allow(clippy::unwrap_used)]

use super::*;
use reseq_artifacts::{Channel, Joint};

const DT: f64 = 1.0 / 120.0;

/// A Daz-named skeleton: legs ending in lFoot/rFoot, arms with the weighted joints.
/// Rest-pose extent along Y: shoulders at +50, foot End Sites at -90, so H = 140.
fn skeleton(foot_names: [&str; 2]) -> Skeleton {
    let rot = vec![Channel::Zrotation, Channel::Xrotation, Channel::Yrotation];
    let j = |name: &str, parent: Option<usize>, offset: [f64; 3], end: Option<[f64; 3]>| Joint {
        name: name.into(),
        parent,
        offset,
        channels: if parent.is_none() {
            vec![
                Channel::Xposition,
                Channel::Yposition,
                Channel::Zposition,
                Channel::Zrotation,
                Channel::Yrotation,
                Channel::Xrotation,
            ]
        } else {
            rot.clone()
        },
        end_site: end,
    };
    Skeleton {
        joints: vec![
            j("hip", None, [0.0; 3], None),
            j("lThigh", Some(0), [10.0, -5.0, 0.0], None),
            j("lShin", Some(1), [0.0, -40.0, 0.0], None),
            j(foot_names[0], Some(2), [0.0, -40.0, 0.0], Some([0.0, -5.0, 10.0])),
            j("rThigh", Some(0), [-10.0, -5.0, 0.0], None),
            j("rShin", Some(4), [0.0, -40.0, 0.0], None),
            j(foot_names[1], Some(5), [0.0, -40.0, 0.0], Some([0.0, -5.0, 10.0])),
            j("lShldr", Some(0), [15.0, 50.0, 0.0], None),
            j("lForeArm", Some(7), [25.0, 0.0, 0.0], Some([25.0, 0.0, 0.0])),
            j("rShldr", Some(0), [-15.0, 50.0, 0.0], None),
            j("rForeArm", Some(9), [-25.0, 0.0, 0.0], Some([-25.0, 0.0, 0.0])),
        ],
    }
}

const H: f64 = 140.0;
const JOINTS: usize = 11;
const L_THIGH: usize = 1;
const R_THIGH: usize = 4;
const L_SHLDR: usize = 7;

/// A clip of the Daz skeleton from per-frame root positions and joint rotations.
fn clip(skeleton: Skeleton, frames: Vec<([f64; 3], Vec<Quat>)>) -> Motion {
    let n = frames.len();
    let channels = vec![0.0; n * skeleton.channel_count()];
    let mut rotations = Vec::new();
    let mut root_positions = Vec::new();
    for (p, r) in frames {
        assert_eq!(r.len(), skeleton.joints.len());
        root_positions.push(p);
        rotations.extend(r);
    }
    Motion {
        sources: vec!["test".into()],
        skeleton,
        frame_time: DT,
        frames: n,
        channels,
        rotations,
        root_positions,
        height: H,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
    }
}

fn axis_angle(axis: [f64; 3], degrees: f64) -> Quat {
    quat::from_axis_angle(axis, degrees.to_radians())
}

/// Rest pose except a left shoulder swinging at a constant rate, so the clip always moves
/// (the discontinuity needs a nonzero reference median) without touching the feet.
fn pose(t: usize) -> Vec<Quat> {
    let mut r = vec![quat::IDENTITY; JOINTS];
    r[L_SHLDR] = axis_angle([0.0, 0.0, 1.0], t as f64);
    r
}

/// The root turned by `yaw` degrees and translated by `velocity` (file units per second) each
/// frame, at standing height 90 (the left foot joint 85 below the root).
fn travelling(yaw: f64, velocity: [f64; 3], n: usize) -> Motion {
    let frames = (0..n)
        .map(|t| {
            let s = t as f64 * DT;
            let mut r = pose(t);
            r[0] = axis_angle([0.0, 1.0, 0.0], yaw);
            ([velocity[0] * s, 90.0 + velocity[1] * s, velocity[2] * s], r)
        })
        .collect();
    clip(skeleton(["lFoot", "rFoot"]), frames)
}

fn score(m: &Motion) -> Quality {
    quality(m, None, m, &QualitySettings::default()).unwrap()
}

#[test]
fn sliding_backwards_at_a_known_speed_is_reported_exactly() {
    // Facing is local +Z turned by the yaw: (sin 30, 0, cos 30). Move at 70 units/s against it.
    let yaw = 30.0f64;
    let f = [yaw.to_radians().sin(), 0.0, yaw.to_radians().cos()];
    let v = 70.0;
    let m = travelling(yaw, [-v * f[0], 0.0, -v * f[2]], 60);
    let q = score(&m);
    assert!((q.root_sliding - v / H).abs() < 1e-9, "{}", q.root_sliding);
}

#[test]
fn moving_forwards_or_sideways_is_no_sliding() {
    let yaw = -50.0f64;
    let f = [yaw.to_radians().sin(), 0.0, yaw.to_radians().cos()];
    let forward = travelling(yaw, [80.0 * f[0], 0.0, 80.0 * f[2]], 40);
    assert_eq!(score(&forward).root_sliding, 0.0);
    // Perpendicular to the facing, on the floor: (f_z, -f_x). Rounding may leave ~1e-15.
    let sideways = travelling(yaw, [80.0 * f[2], 0.0, -80.0 * f[0]], 40);
    assert!(score(&sideways).root_sliding < 1e-12);
}

#[test]
fn vertical_root_motion_is_not_sliding() {
    let m = travelling(0.0, [0.0, -30.0, 0.0], 40);
    assert_eq!(score(&m).root_sliding, 0.0);
}

#[test]
fn a_foot_skating_on_the_floor_gives_its_speed() {
    // Root (and so the standing left foot) glides forward at 28 units/s = 0.2 H/s; the right
    // thigh is lifted 90 degrees, its foot far above the contact threshold (7 units).
    let u = 28.0;
    let frames = (0..50)
        .map(|t| {
            let mut r = pose(t);
            r[R_THIGH] = axis_angle([1.0, 0.0, 0.0], -90.0);
            ([0.0, 90.0, u * t as f64 * DT], r)
        })
        .collect();
    let m = clip(skeleton(["lFoot", "rFoot"]), frames);
    let q = score(&m);
    assert_eq!(q.feet, Some(["lFoot".to_owned(), "rFoot".to_owned()]));
    assert!((q.foot_height - 0.05 * H).abs() < 1e-12);
    let skate = q.foot_skate.unwrap();
    assert!((skate - u / H).abs() < 1e-9, "{skate}");
    // Both feet on the floor and gliding: the same mean.
    let both = travelling(0.0, [0.0, 0.0, u], 50);
    assert!((score(&both).foot_skate.unwrap() - u / H).abs() < 1e-9);
}

#[test]
fn a_planted_foot_does_not_skate_while_the_other_swings_in_the_air() {
    // The right thigh swings between 60 and 100 degrees: its foot moves fast but stays at
    // least 40 units up; the left foot stands still.
    let frames = (0..80)
        .map(|t| {
            let mut r = pose(t);
            r[R_THIGH] = axis_angle([1.0, 0.0, 0.0], -(80.0 + 20.0 * (t as f64 * 0.2).sin()));
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    let m = clip(skeleton(["lFoot", "rFoot"]), frames);
    let q = score(&m);
    assert_eq!(q.foot_skate, Some(0.0));
    assert_eq!(q.root_sliding, 0.0);
}

#[test]
fn a_low_threshold_can_leave_no_contact() {
    // A foot moving up and down never stays within 0 of the lowest height over a whole step.
    let frames = (0..10).map(|t| ([0.0, 90.0 + t as f64, 0.0], pose(t))).collect();
    let m = clip(skeleton(["lFoot", "rFoot"]), frames);
    let s = QualitySettings { foot_height: Some(0.0), ..QualitySettings::default() };
    let q = quality(&m, None, &m, &s).unwrap();
    assert_eq!(q.foot_skate, None);
    assert!(q.foot_skate_note.unwrap().contains("contact"));
}

#[test]
fn jumps_and_backward_steps_on_hand_made_source_frames() {
    let source = travelling(0.0, [0.0, 0.0, 50.0], 10);
    let path = [0, 1, 2, 1, 0, 5, 6];
    let frames = path.iter().map(|&f| (source.root_positions[f], pose(f))).collect();
    let out = clip(skeleton(["lFoot", "rFoot"]), frames);
    let s = QualitySettings { tvwin: Some(2), ..QualitySettings::default() };
    let q = quality(&out, Some(&path), &source, &s).unwrap();
    assert_eq!((q.jumps, q.backward_steps, q.tvwin), (Some(3), Some(2), 2));
    // 2 -> 1 and 1 -> 0 play backwards; with tvwin 1 both still count, a step back by 2
    // does not.
    let path2 = [4, 2, 3, 4, 5, 6, 0];
    let frames = path2.iter().map(|&f| (source.root_positions[f], pose(f))).collect();
    let out2 = clip(skeleton(["lFoot", "rFoot"]), frames);
    let s1 = QualitySettings { tvwin: Some(1), ..QualitySettings::default() };
    let q2 = quality(&out2, Some(&path2), &source, &s1).unwrap();
    assert_eq!((q2.jumps, q2.backward_steps), (Some(2), Some(0)));
    let q2 = quality(&out2, Some(&path2), &source, &s).unwrap();
    assert_eq!((q2.jumps, q2.backward_steps), (Some(2), Some(1)));
    // Unknown source frames: no jump figures; default window floor(0.15 * 120) = 18.
    let q3 = score(&source);
    assert_eq!((q3.jumps, q3.backward_steps, q3.tvwin), (None, None, 18));
}

/// The left thigh turning 1 degree per frame about X, everything else still.
fn steady(n: usize, flip_from: Option<usize>) -> Motion {
    let frames = (0..n)
        .map(|t| {
            let mut r = vec![quat::IDENTITY; JOINTS];
            r[L_THIGH] = axis_angle([1.0, 0.0, 0.0], t as f64);
            if flip_from.is_some_and(|f| t >= f) {
                r[L_THIGH] = quat::mul(axis_angle([0.0, 1.0, 0.0], 180.0), r[L_THIGH]);
            }
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    clip(skeleton(["lFoot", "rFoot"]), frames)
}

#[test]
fn a_steady_clip_scored_against_itself_has_discontinuity_one() {
    // Every step is the same 1-degree turn and the velocity never changes: every normalised
    // step is exactly the median.
    let m = steady(40, None);
    let q = score(&m);
    assert!((q.discontinuity_mean - 1.0).abs() < 1e-9, "{}", q.discontinuity_mean);
    assert!((q.discontinuity_max - 1.0).abs() < 1e-9, "{}", q.discontinuity_max);
    // The unit is the hip weight (1.0) times the squared half angle of 1 degree.
    let half = 0.5f64.to_radians();
    assert!((q.reference_median - half * half).abs() < 1e-12);
    assert_eq!(q.profile, "Daz");
}

#[test]
fn a_half_turn_pose_jump_stands_far_above_one() {
    let smooth = steady(40, None);
    let jumpy = steady(40, Some(20));
    let q = quality(&jumpy, None, &smooth, &QualitySettings::default()).unwrap();
    // The flip is a half angle of 90 degrees against 0.5: (90 / 0.5)^2 = 32400 in the pose term.
    assert!(q.discontinuity_max > 30_000.0, "{}", q.discontinuity_max);
    assert!(q.discontinuity_mean > 100.0);
    // Against a reference twice as fast (2 degrees a frame) the unit is 4 times larger.
    let fast = {
        let mut m = steady(40, None);
        for t in 0..40 {
            m.rotations[t * JOINTS + L_THIGH] = axis_angle([1.0, 0.0, 0.0], 2.0 * t as f64);
        }
        m
    };
    let q_fast = quality(&jumpy, None, &fast, &QualitySettings::default()).unwrap();
    assert!((q.discontinuity_max / q_fast.discontinuity_max - 4.0).abs() < 1e-6);
}

#[test]
fn a_playback_reversal_shows_in_the_velocity_term() {
    // Frames 0..=20 then back down to 10: each step is the same 1-degree turn, but at the
    // turn the angular velocity flips, so that step exceeds the median.
    let m = steady(21, None);
    let path: Vec<usize> = (0..=20).chain((10..20).rev()).collect();
    let frames = path
        .iter()
        .map(|&f| (m.root_positions[f], m.rotations[f * JOINTS..(f + 1) * JOINTS].to_vec()))
        .collect();
    let out = clip(skeleton(["lFoot", "rFoot"]), frames);
    let q = quality(&out, Some(&path), &m, &QualitySettings::default()).unwrap();
    // Every one of the ten steps back down is a jump and a backward step.
    assert_eq!((q.jumps, q.backward_steps), (Some(10), Some(10)));
    // Velocity difference at the reversal: |w - (-w)|^2 = 4 w^2, pose term w^2: 5x.
    assert!((q.discontinuity_max - 5.0).abs() < 1e-6, "{}", q.discontinuity_max);
}

#[test]
fn feet_by_name_or_none_with_a_reason() {
    let frames = (0..10).map(|t| ([0.0, 90.0, t as f64], pose(t))).collect::<Vec<_>>();
    let m = clip(skeleton(["lToe", "rToe"]), frames);
    let q = score(&m);
    assert_eq!(q.foot_skate, None);
    assert_eq!(q.feet, None);
    assert!(q.foot_skate_note.as_deref().unwrap().contains("lFoot/rFoot"));
    let named = QualitySettings {
        feet: Some(["lToe".to_owned(), "rToe".to_owned()]),
        ..QualitySettings::default()
    };
    let q = quality(&m, None, &m, &named).unwrap();
    assert!((q.foot_skate.unwrap() - 120.0 / H).abs() < 1e-9);
    let missing = QualitySettings {
        feet: Some(["lToe".to_owned(), "nope".to_owned()]),
        ..QualitySettings::default()
    };
    let e = quality(&m, None, &m, &missing).unwrap_err();
    assert!(matches!(e, QualityError::FootMissing { ref name, .. } if name == "nope"), "{e}");
    let same = QualitySettings {
        feet: Some(["lToe".to_owned(), "lToe".to_owned()]),
        ..QualitySettings::default()
    };
    assert_eq!(quality(&m, None, &m, &same), Err(QualityError::SameFoot("lToe".into())));
}

#[test]
fn bad_settings_and_inputs_are_errors_not_panics() {
    let m = travelling(0.0, [0.0, 0.0, 10.0], 10);
    let d = QualitySettings::default();
    let zero = QualitySettings { tvwin: Some(0), ..d.clone() };
    assert_eq!(quality(&m, None, &m, &zero), Err(QualityError::ZeroTvwin));
    let nan = QualitySettings { foot_height: Some(f64::NAN), ..d.clone() };
    assert!(matches!(quality(&m, None, &m, &nan), Err(QualityError::FootHeight(_))));
    assert_eq!(
        quality(&m, Some(&[0, 1]), &m, &d),
        Err(QualityError::SourceFrames { given: 2, frames: 10 })
    );

    let one = travelling(0.0, [0.0, 0.0, 10.0], 1);
    assert_eq!(
        quality(&one, None, &one, &d),
        Err(QualityError::TooShort { what: "output", frames: 1 })
    );
    assert_eq!(
        quality(&m, None, &one, &d),
        Err(QualityError::TooShort { what: "reference", frames: 1 })
    );

    let still = clip(
        skeleton(["lFoot", "rFoot"]),
        (0..5).map(|_| ([0.0, 90.0, 0.0], vec![quat::IDENTITY; JOINTS])).collect(),
    );
    assert_eq!(quality(&still, None, &still, &d), Err(QualityError::StillReference));
    // A still OUTPUT against a moving reference is fine: nothing moves, nothing is wrong.
    let q = quality(&still, None, &m, &d).unwrap();
    assert_eq!((q.discontinuity_max, q.root_sliding, q.foot_skate), (0.0, 0.0, Some(0.0)));

    let mut broken = m.clone();
    broken.root_positions[3][1] = f64::INFINITY;
    assert!(matches!(
        quality(&broken, None, &m, &d),
        Err(QualityError::InvalidMotion { what: "output", problem })
            if problem.starts_with("frame 3: root position")
    ));
    let mut short = m.clone();
    short.rotations.pop();
    assert!(matches!(
        quality(&m, None, &short, &d),
        Err(QualityError::InvalidMotion { what: "reference", .. })
    ));

    let other =
        clip(skeleton(["lToe", "rToe"]), (0..5).map(|t| ([0.0, 90.0, 0.0], pose(t))).collect());
    assert!(matches!(quality(&m, None, &other, &d), Err(QualityError::SkeletonMismatch(_))));

    let mut unnamed = m.clone();
    unnamed.skeleton.joints[L_SHLDR].name = "shoulder".into();
    let e = quality(&unnamed, None, &unnamed, &d).unwrap_err();
    assert!(e.to_string().contains("shoulder"), "{e}");
}

#[test]
fn reference_clip_boundaries_are_not_steps() {
    // Two steady clips concatenated, the second starting 30 degrees on: the seam is not a
    // step of the reference, so the median stays the 1-degree step.
    let mut m = steady(20, None);
    m.clip_starts = vec![0, 10];
    for t in 10..20 {
        m.rotations[t * JOINTS + L_THIGH] = axis_angle([1.0, 0.0, 0.0], 30.0 + t as f64);
    }
    let half = 0.5f64.to_radians();
    let out = steady(20, None);
    let q = quality(&out, None, &m, &QualitySettings::default()).unwrap();
    assert!((q.reference_median - half * half).abs() < 1e-12);
}

#[test]
fn serialises_with_nulls_for_unknown_figures() {
    let m = travelling(0.0, [0.0, 0.0, 10.0], 10);
    let json = serde_json::to_value(score(&m)).unwrap();
    assert!(json["jumps"].is_null() && json["backward_steps"].is_null());
    for key in ["frames", "discontinuity_mean", "discontinuity_max", "root_sliding", "foot_skate"] {
        assert!(json[key].is_number(), "{key}: {json}");
    }
}

#[test]
fn deterministic() {
    let m = steady(30, Some(12));
    assert_eq!(score(&m), score(&m));
}
