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
        value_text: Default::default(),
        rotations,
        root_positions,
        height: H,
        clip_starts: vec![0],
        source_frames: (0..n).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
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
    assert_eq!(QualityError::ZeroTvwin.to_string(), "tvwin must be at least 1 frame");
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
fn serialises_the_new_figures_by_name() {
    let m = travelling(0.0, [0.0, 0.0, 10.0], 40);
    let json = serde_json::to_value(score(&m)).unwrap();
    assert!(json["segment_mean_seconds"].is_null() && json["segment_p10_seconds"].is_null());
    for key in [
        "coverage",
        "coverage_threshold",
        "heading_drift_degrees",
        "backward_root_fraction",
        "tempo",
        "root_teleports",
    ] {
        assert!(json[key].is_number(), "{key}: {json}");
    }
}

#[test]
fn deterministic() {
    let m = steady(30, Some(12));
    assert_eq!(score(&m), score(&m));
}

// ---------- copied segments, coverage, heading, backward root, tempo, teleports ----------

/// `frames` of `m` in the given order, as a new one-clip Motion (no root re-integration).
fn replay(m: &Motion, frames: &[usize]) -> Motion {
    let j = m.joint_count();
    let rows = frames
        .iter()
        .map(|&f| (m.root_positions[f], m.rotations[f * j..(f + 1) * j].to_vec()))
        .collect();
    let mut out = clip(m.skeleton.clone(), rows);
    out.frame_time = m.frame_time;
    out.height = m.height;
    out
}

/// `../shared/mocap/cmu/bvh/NAME` read with the lead-in dropped, or None (SKIP) when the
/// shared folder is missing; a failure when RESEQ_REQUIRE_SHARED is set.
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
    let opts = reseq_mocap::ReadOptions {
        lead_in: reseq_mocap::LeadIn::Auto,
        ..reseq_mocap::ReadOptions::default()
    };
    Some(reseq_mocap::read_bvh_file(&dir.join("cmu/bvh").join(name), &opts).unwrap())
}

/// The first `n` frames of `m` (one clip).
fn truncated(m: &Motion, n: usize) -> Motion {
    let frames: Vec<usize> = (0..n).collect();
    replay(m, &frames)
}

/// A deterministic pseudo-random re-sequence of `len` frames: runs of 30..150 consecutive
/// frames from pseudo-random starts.
fn shuffled_runs(n: usize, len: usize) -> Vec<usize> {
    let mut state = 0x2545_f491_4f6c_dd1d_u64;
    let mut next = |k: usize| {
        state ^= state << 13;
        state ^= state >> 7;
        state ^= state << 17;
        (state % k as u64) as usize
    };
    let mut out = Vec::with_capacity(len);
    while out.len() < len {
        let run = 30 + next(121);
        let start = next(n - run);
        out.extend((start..start + run).take(len - out.len()));
    }
    out
}

#[test]
#[ignore = "slow in debug builds: cargo test --release -p reseq-quality -- --ignored"]
fn coverage_of_a_20x_output_of_a_2000_frame_clip_is_fast() {
    for name in ["14_08.bvh", "94_01_max.bvh"] {
        let Some(m) = shared_clip(name) else { return };
        let source = truncated(&m, 2000);
        let path = shuffled_runs(2000, 40_000);
        let output = replay(&source, &path);
        let moving = rotating_joints(&source);
        let all: Vec<usize> = (1..source.joint_count()).collect();
        for joints in [moving, all] {
            let t0 = std::time::Instant::now();
            let c = coverage::coverage(&output, &source, &joints);
            let t1 = t0.elapsed().as_secs_f64();
            // Nothing covered: every block of every diagonal is searched.
            let mut far = output.clone();
            let j = far.joint_count();
            for t in 0..far.frames {
                for &k in &joints {
                    let r = far.rotations[t * j + k];
                    far.rotations[t * j + k] = quat::mul(axis_angle([1.0, 0.0, 0.0], 90.0), r);
                }
            }
            let t0 = std::time::Instant::now();
            let c_far = coverage::coverage(&far, &source, &joints);
            let t2 = t0.elapsed().as_secs_f64();
            eprintln!(
                "{name}, {} joints, 40000 x 2000 frames: re-sequence coverage {c:.4} in {t1:.2} s, \
                 nothing covered {c_far:.4} in {t2:.2} s",
                joints.len()
            );
            assert_eq!(c_far, 0.0);
        }
    }
}

/// `m` with its frame time set to `dt`.
fn with_dt(mut m: Motion, dt: f64) -> Motion {
    m.frame_time = dt;
    m
}

#[test]
fn copied_segments_of_a_hand_made_path() {
    // Runs 0,1,2 | 10,11 | 5: 3, 2 and 1 frames of 0.1 s.
    let source = with_dt(travelling(0.0, [0.0, 0.0, 5.0], 12), 0.1);
    let path = [0, 1, 2, 10, 11, 5];
    let out = with_dt(replay(&source, &path), 0.1);
    let q = quality(&out, Some(&path), &source, &QualitySettings::default()).unwrap();
    assert!((q.segment_mean_seconds.unwrap() - 0.2).abs() < 1e-12, "{q:?}");
    // Nearest rank: ceil(0.1 x 3) = 1st smallest.
    assert!((q.segment_p10_seconds.unwrap() - 0.1).abs() < 1e-12, "{q:?}");
    // Unknown source frames: unknown segments.
    let q = quality(&out, None, &source, &QualitySettings::default()).unwrap();
    assert_eq!((q.segment_mean_seconds, q.segment_p10_seconds), (None, None));
    // The source scored with source frames 0..n is one segment, the whole clip.
    let all: Vec<usize> = (0..12).collect();
    let q = quality(&source, Some(&all), &source, &QualitySettings::default()).unwrap();
    assert!((q.segment_mean_seconds.unwrap() - 1.2).abs() < 1e-12);
    assert!((q.segment_p10_seconds.unwrap() - 1.2).abs() < 1e-12);
    assert_eq!((q.jumps, q.backward_steps), (Some(0), Some(0)));
}

#[test]
fn copied_segments_break_at_reference_clip_starts_and_p10_is_nearest_rank() {
    // Two clips, 0..6 and 6..12: 4, 5, 6, 7 is two runs although the numbers are consecutive.
    let mut source = with_dt(travelling(0.0, [0.0, 0.0, 5.0], 12), 0.1);
    source.clip_starts = vec![0, 6];
    assert_eq!(segments(&[4, 5, 6, 7], &source.clip_starts), vec![2, 2]);
    let all: Vec<usize> = (0..12).collect();
    assert_eq!(segments(&all, &source.clip_starts), vec![6, 6]);
    // Nearest rank: 10 lengths give the smallest, 11 the second smallest.
    let ten: Vec<f64> = (1..=10).map(f64::from).collect();
    assert_eq!(nearest_rank(ten, 0.1), Some(1.0));
    let eleven: Vec<f64> = (1..=11).rev().map(f64::from).collect();
    assert_eq!(nearest_rank(eleven, 0.1), Some(2.0));
    assert_eq!(nearest_rank(vec![], 0.1), None);
}

/// 240 frames (2 s): the first half swings the left shoulder; in the second half every
/// non-root joint is also turned 90 degrees, so no second-half frame is near a first-half one.
fn two_halves() -> Motion {
    let frames = (0..240)
        .map(|t| {
            let mut r = pose(t);
            if t >= 120 {
                for q in r.iter_mut().skip(1) {
                    *q = quat::mul(axis_angle([1.0, 0.0, 0.0], 90.0), *q);
                }
            }
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    clip(skeleton(["lFoot", "rFoot"]), frames)
}

#[test]
fn coverage_of_a_clip_against_itself_is_one() {
    for m in [two_halves(), steady(100, None), travelling(30.0, [0.0, 0.0, 40.0], 50)] {
        let q = score(&m);
        assert_eq!(q.coverage, 1.0);
        assert_eq!(q.coverage_threshold, COVERAGE_THRESHOLD);
        // The same clip as a separate copy goes through the window search, and finds it all.
        let copy = m.clone();
        let q = quality(&copy, None, &m, &QualitySettings::default()).unwrap();
        assert_eq!(q.coverage, 1.0);
    }
}

#[test]
fn coverage_of_an_output_playing_only_the_first_half_is_about_half() {
    let m = two_halves();
    let first: Vec<usize> = (0..120).collect();
    let out = replay(&m, &first);
    let q = quality(&out, Some(&first), &m, &QualitySettings::default()).unwrap();
    // 30-frame windows start at 0..=210 (211); those whose strided frames (offsets 0, 4, ..,
    // 28) all lie in the first half start at 0..=91 (92). One second-half frame alone puts a
    // window at least 1.41 / 8 = 0.18 rad away.
    assert_eq!(q.coverage, 92.0 / 211.0);
}

/// A reference of three clips and an output of the same kind of motion at another speed and
/// amplitude, so that many windows lie near the threshold.
fn near_threshold() -> (Motion, Motion) {
    let make = |n: usize, speed: f64, amplitude: f64| {
        let frames = (0..n)
            .map(|t| {
                let u = t as f64 * speed;
                let mut r = vec![quat::IDENTITY; JOINTS];
                r[L_THIGH] = axis_angle([1.0, 0.0, 0.0], amplitude * (u * 0.05).sin());
                r[R_THIGH] = axis_angle([1.0, 0.0, 0.0], amplitude * (u * 0.05 + 1.0).sin());
                r[L_SHLDR] = axis_angle([0.0, 0.0, 1.0], 0.5 * amplitude * (u * 0.03).cos());
                r[2] = axis_angle([1.0, 0.0, 0.0], 20.0 + 10.0 * (u * 0.11).sin());
                ([0.0, 90.0, 0.0], r)
            })
            .collect();
        clip(skeleton(["lFoot", "rFoot"]), frames)
    };
    let mut reference = make(150, 1.0, 40.0);
    reference.clip_starts = vec![0, 50, 100];
    let output = make(200, 1.3, 28.0);
    (output, reference)
}

#[test]
fn coverage_search_matches_the_direct_definition() {
    let (output, reference) = near_threshold();
    let joints = rotating_joints(&reference);
    assert_eq!(joints.len(), 4);
    let (w, _) = coverage::window(&reference, output.frames);
    // Windows never cross a reference clip boundary: 3 x (50 - 30 + 1).
    let starts: Vec<usize> =
        (0..3).flat_map(|c| (c * 50..=c * 50 + 50 - w).collect::<Vec<_>>()).collect();
    assert_eq!(starts.len(), 63);
    let nearest: Vec<f64> = starts
        .iter()
        .map(|&a| {
            (0..=output.frames - w)
                .map(|b| coverage::window_distance(&output, b, &reference, a, &joints))
                .fold(f64::INFINITY, f64::min)
        })
        .collect();
    let within =
        |margin: f64| nearest.iter().filter(|&&d| d <= COVERAGE_THRESHOLD + margin).count();
    let fast = coverage::coverage(&output, &reference, &joints) * 63.0;
    // Up to the polynomial arccosine and f32 rounding (1e-4 rad), the same windows.
    let (lo, hi) = (within(-1e-4), within(1e-4));
    assert!(lo as f64 <= fast + 1e-9 && fast <= hi as f64 + 1e-9, "{lo} {fast} {hi}");
    eprintln!("covered: {lo}..={hi} by the definition, {fast} by the search, of 63");
    // Not a trivial case: some windows are covered and some are not.
    assert!(lo > 5 && hi < 58, "{lo} {hi}: {nearest:?}");
}

#[test]
fn polynomial_arccosine_is_within_7e_5_radians() {
    let worst = (0..=1_000_000)
        .map(|i| {
            let x = i as f64 * 1e-6;
            (f64::from(coverage::acos01(x as f32)) - x.acos()).abs()
        })
        .fold(0.0, f64::max);
    assert!(worst < 7e-5, "{worst}");
    assert_eq!(coverage::acos01(1.0), 0.0);
}

/// 240 frames whose root yaw is 0 for the first 0.5 s, `turn` degrees for the last 0.5 s,
/// and turns steadily in between.
fn turning(turn: f64, n: usize, hold: usize) -> Motion {
    let frames = (0..n)
        .map(|t| {
            let f = (t.saturating_sub(hold) as f64 / (n - 2 * hold) as f64).min(1.0);
            let mut r = pose(t);
            r[0] = axis_angle([0.0, 1.0, 0.0], turn * f);
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    clip(skeleton(["lFoot", "rFoot"]), frames)
}

#[test]
fn heading_drift_of_a_clip_turning_90_degrees_is_90() {
    let q = score(&turning(90.0, 240, 60));
    assert!((q.heading_drift_degrees - 90.0).abs() < 1e-9, "{}", q.heading_drift_degrees);
    // Either way round, and the smaller angle past 180.
    assert!((score(&turning(-90.0, 240, 60)).heading_drift_degrees - 90.0).abs() < 1e-9);
    assert!((score(&turning(200.0, 240, 60)).heading_drift_degrees - 160.0).abs() < 1e-9);
    assert_eq!(score(&turning(0.0, 240, 60)).heading_drift_degrees, 0.0);
    // Shorter than 1 s (40 frames): the first and last quarter (10 frames each).
    assert!((score(&turning(45.0, 40, 10)).heading_drift_degrees - 45.0).abs() < 1e-9);
}

#[test]
fn backward_root_fraction_walking_backwards_is_one_forwards_zero() {
    let yaw = 30.0f64;
    let f = [yaw.to_radians().sin(), 0.0, yaw.to_radians().cos()];
    let along = |v: f64| [v * f[0], 0.0, v * f[2]];
    assert_eq!(score(&travelling(yaw, along(-70.0), 60)).backward_root_fraction, 1.0);
    assert_eq!(score(&travelling(yaw, along(70.0), 60)).backward_root_fraction, 0.0);
    // Standing, or creeping back slower than 0.05 H/s (7 units/s): no frame counts.
    assert_eq!(score(&travelling(yaw, along(0.0), 60)).backward_root_fraction, 0.0);
    assert_eq!(score(&travelling(yaw, along(-6.0), 60)).backward_root_fraction, 0.0);
    // Forwards for 60 frames then backwards for 60: the smoothed velocity (+-12 frames) turns
    // at the switch, so half the frames, give or take the smoothing window.
    let fwd = travelling(yaw, along(70.0), 60);
    let mut m = travelling(yaw, along(70.0), 120);
    for t in 60..120 {
        let p = fwd.root_positions[119 - t];
        m.root_positions[t] = p;
    }
    let b = score(&m).backward_root_fraction;
    assert!((b - 0.5).abs() <= 12.0 / 120.0, "{b}");
}

#[test]
fn tempo_of_a_clip_played_at_every_second_frame_is_two() {
    let m = steady(80, None);
    let every_second: Vec<usize> = (0..80).step_by(2).collect();
    let out = replay(&m, &every_second);
    let q = quality(&out, Some(&every_second), &m, &QualitySettings::default()).unwrap();
    assert!((q.tempo - 2.0).abs() < 1e-6, "{}", q.tempo);
    assert_eq!(score(&m).tempo, 1.0);
    // Playing each frame twice halves it (every other step does not move).
    let doubled: Vec<usize> = (0..80).flat_map(|f| [f, f]).collect();
    let q = quality(&replay(&m, &doubled), Some(&doubled), &m, &QualitySettings::default());
    assert!((q.unwrap().tempo - 79.0 / 159.0).abs() < 1e-6);
}

/// Tempo measures speed, not which part was chosen: looping the fast half of a clip that is
/// slow in its first half and fast in its second plays every step at the source's speed there,
/// so only the two loop seams raise it; against the clip's overall pace it reads higher.
#[test]
fn tempo_compares_with_the_source_at_the_frames_played() {
    let frames = (0..80)
        .map(|t: usize| {
            let mut r = vec![quat::IDENTITY; JOINTS];
            // 1 degree a frame for 40 frames, then 2 degrees a frame.
            let angle = if t < 40 { t as f64 } else { 40.0 + 2.0 * (t - 40) as f64 };
            r[L_THIGH] = axis_angle([1.0, 0.0, 0.0], angle);
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    let m = clip(skeleton(["lFoot", "rFoot"]), frames);
    let fast_loop: Vec<usize> = (0..3).flat_map(|_| 40..79).collect();
    let out = replay(&m, &fast_loop);
    let q = quality(&out, Some(&fast_loop), &m, &QualitySettings::default()).unwrap();
    // Every step plays 2 degrees against the source's 2 there, except the two loop seams
    // (78 -> 40: a step of 76 degrees against 2).
    let expected = (114.0 * 2.0 + 2.0 * 76.0) / (116.0 * 2.0);
    assert!((q.tempo - expected).abs() < 1e-6, "{} against {expected}", q.tempo);
    // Without source frames the reference is the whole clip's pace: 118/79 degrees a frame.
    let q = quality(&out, None, &m, &QualitySettings::default()).unwrap();
    let overall = (114.0 * 2.0 + 2.0 * 76.0) / 116.0 / (118.0 / 79.0);
    assert!((q.tempo - overall).abs() < 1e-6, "{} against {overall}", q.tempo);
}

#[test]
fn one_big_root_jump_without_reintegration_is_one_teleport() {
    // 50 units/s: 0.42 a frame, so the limit is the floor 0.01 H = 1.4; 19 -> 100 moves 34.
    let source = travelling(0.0, [0.0, 0.0, 50.0], 120);
    let path: Vec<usize> = (0..20).chain(100..120).collect();
    let out = replay(&source, &path);
    let q = quality(&out, Some(&path), &source, &QualitySettings::default()).unwrap();
    assert_eq!((q.root_teleports, q.jumps), (1, Some(1)));
    assert_eq!(score(&source).root_teleports, 0);
    // A fast source (300 units/s, 2.5 a frame): twice its step (5) is the limit; a step of
    // 4.9 is not a teleport, one of 5.1 is.
    let fast = travelling(0.0, [0.0, 0.0, 300.0], 120);
    let mut out = replay(&fast, &(0..120).collect::<Vec<_>>());
    for t in 60..120 {
        out.root_positions[t][2] += 2.4;
    }
    let q = quality(&out, None, &fast, &QualitySettings::default()).unwrap();
    assert_eq!(q.root_teleports, 0);
    for t in 60..120 {
        out.root_positions[t][2] += 0.2;
    }
    let q = quality(&out, None, &fast, &QualitySettings::default()).unwrap();
    assert_eq!(q.root_teleports, 1);
}

#[test]
fn the_walk_16_15_against_itself() {
    let Some(m) = shared_clip("16_15.bvh") else { return };
    let all: Vec<usize> = (0..m.frames).collect();
    let q = quality(&m, Some(&all), &m, &QualitySettings::default()).unwrap();
    eprintln!("16_15 against itself: {q:?}");
    assert_eq!(q.coverage, 1.0);
    assert_eq!(q.tempo, 1.0);
    assert_eq!(q.root_teleports, 0);
    assert!(q.backward_root_fraction < 0.05, "{}", q.backward_root_fraction);
    assert_eq!((q.jumps, q.backward_steps), (Some(0), Some(0)));
    assert!((q.segment_mean_seconds.unwrap() - m.frames as f64 * m.frame_time).abs() < 1e-9);
    // Every applicable check of the verdict passes for the source itself.
    let v = verdict(&q, &q, 1.0);
    assert!(v.iter().all(|c| c.pass != Some(false)), "{v:#?}");
}

/// The gait cycle of 16_15 in frames: the shift in 60..250 whose windows are nearest to the
/// unshifted ones (median over windows).
fn gait_cycle(m: &Motion, joints: &[usize]) -> usize {
    let (w, _) = coverage::window(m, m.frames);
    let median_at = |delta: usize| {
        median(
            (0..m.frames - w - delta)
                .map(|a| coverage::window_distance(m, a + delta, m, a, joints))
                .collect(),
        )
    };
    (60..250).min_by(|&a, &b| median_at(a).total_cmp(&median_at(b))).unwrap()
}

#[test]
fn coverage_threshold_separates_half_a_gait_cycle_on_16_15() {
    let Some(m) = shared_clip("16_15.bvh") else { return };
    let joints = rotating_joints(&m);
    let (w, s) = coverage::window(&m, m.frames);
    assert_eq!((w, s), (30, 4));
    let cycle = gait_cycle(&m, &joints);
    let shifted = |delta: usize| {
        let mut d: Vec<f64> = (0..m.frames - w - delta)
            .map(|a| coverage::window_distance(&m, a + delta, &m, a, &joints))
            .collect();
        d.sort_by(f64::total_cmp);
        (d[0], d[d.len() / 2], d[d.len() - 1])
    };
    let half = shifted(cycle / 2);
    let whole = shifted(cycle);
    eprintln!(
        "16_15: {} moving joints, cycle {cycle} frames; half a cycle on: {half:.3?}, a whole \
         cycle on: {whole:.3?} (min, median, max rad)",
        joints.len()
    );
    assert!((120..=160).contains(&cycle), "{cycle}");
    // Half a cycle on (the other leg leading) is never within the threshold ...
    assert!(half.0 > COVERAGE_THRESHOLD, "{half:?}");
    // ... a whole cycle on (the same step again) mostly is.
    assert!(whole.1 < COVERAGE_THRESHOLD, "{whole:?}");
    // So the threshold counts a repeated step as the same motion: the clip's first half
    // alone covers (almost) all of it, the second half's steps being the first half's again.
    let firsthalf: Vec<usize> = (0..m.frames / 2).collect();
    let c = coverage::coverage(&replay(&m, &firsthalf), &m, &joints);
    eprintln!("16_15: its first half covers {c:.3}");
    assert!(c > 0.95, "{c}");
}

fn base() -> Quality {
    let m = steady(100, None);
    let all: Vec<usize> = (0..100).collect();
    quality(&m, Some(&all), &m, &QualitySettings::default()).unwrap()
}

#[test]
fn verdict_of_a_source_against_itself() {
    let q = base();
    let v = verdict(&q, &q, 1.0);
    let names: Vec<&str> = v.iter().map(|c| c.figure).collect();
    assert_eq!(
        names,
        [
            "backward steps",
            "root teleports",
            "copied segment mean (s)",
            "copied segment p10 (s)",
            "discontinuity mean",
            "discontinuity max",
            "foot skate (H/s)",
            "heading drift (deg)",
            "backward root fraction",
            "tempo",
            "coverage",
        ]
    );
    for c in &v {
        match c.figure {
            "coverage" => {
                assert_eq!((c.pass, c.limit.as_str()), (None, "n/a below 4.9x"));
            }
            _ => assert_eq!(c.pass, Some(true), "{c:?}"),
        }
    }
    let v = verdict(&q, &q, 5.0);
    let coverage = v.iter().find(|c| c.figure == "coverage").unwrap();
    assert_eq!((coverage.pass, coverage.limit.as_str()), (Some(true), ">= 0.6"));
    assert_eq!((coverage.value, coverage.source), (Some(1.0), Some(1.0)));
}

#[test]
fn verdict_applies_each_limit() {
    let source = base();
    let pass = |o: &Quality, figure: &str, ratio: f64| {
        verdict(o, &source, ratio).into_iter().find(|c| c.figure == figure).unwrap().pass
    };
    let with = |f: &dyn Fn(&mut Quality)| {
        let mut q = source.clone();
        f(&mut q);
        q
    };
    assert_eq!(pass(&with(&|q| q.backward_steps = Some(1)), "backward steps", 1.0), Some(false));
    assert_eq!(pass(&with(&|q| q.backward_steps = None), "backward steps", 1.0), None);
    assert_eq!(pass(&with(&|q| q.root_teleports = 1), "root teleports", 1.0), Some(false));
    let seg = |v: f64| with(&move |q: &mut Quality| q.segment_mean_seconds = Some(v));
    assert_eq!(pass(&seg(0.25), "copied segment mean (s)", 1.0), Some(true));
    assert_eq!(pass(&seg(0.24), "copied segment mean (s)", 1.0), Some(false));
    let p10 = with(&|q| q.segment_p10_seconds = Some(0.05));
    assert_eq!(pass(&p10, "copied segment p10 (s)", 1.0), Some(false));
    // 12 frames at a 120 Hz file's rounded frame time (0.00833333) are the 0.1 s limit; 11
    // are not.
    let frames =
        |k: f64| with(&move |q: &mut Quality| q.segment_p10_seconds = Some(k * 0.00833333));
    assert_eq!(pass(&frames(12.0), "copied segment p10 (s)", 1.0), Some(true));
    assert_eq!(pass(&frames(11.0), "copied segment p10 (s)", 1.0), Some(false));
    assert_eq!(pass(&with(&|q| q.segment_p10_seconds = None), "copied segment p10 (s)", 1.0), None);
    let dm = source.discontinuity_mean;
    let mean = |r: f64| with(&move |q: &mut Quality| q.discontinuity_mean = r * dm);
    assert_eq!(pass(&mean(1.29), "discontinuity mean", 1.0), Some(true));
    assert_eq!(pass(&mean(1.31), "discontinuity mean", 1.0), Some(false));
    let dx = source.discontinuity_max;
    let max = |r: f64| with(&move |q: &mut Quality| q.discontinuity_max = r * dx);
    assert_eq!(pass(&max(1.49), "discontinuity max", 1.0), Some(true));
    assert_eq!(pass(&max(1.51), "discontinuity max", 1.0), Some(false));
    // Foot skate: 1.2 x the source's; unknown on either side is no verdict.
    let skate = |v: Option<f64>| with(&move |q: &mut Quality| q.foot_skate = v);
    let mut skating = source.clone();
    skating.foot_skate = Some(0.1);
    let check = |o: &Quality, s: &Quality| {
        verdict(o, s, 1.0).into_iter().find(|c| c.figure == "foot skate (H/s)").unwrap().pass
    };
    assert_eq!(check(&skate(Some(0.119)), &skating), Some(true));
    assert_eq!(check(&skate(Some(0.121)), &skating), Some(false));
    assert_eq!(check(&skate(None), &skating), None);
    assert_eq!(check(&skate(Some(0.1)), &skate(None)), None);
    let drift = |v: f64| with(&move |q: &mut Quality| q.heading_drift_degrees = v);
    let sd = source.heading_drift_degrees;
    assert_eq!(pass(&drift(sd + 9.9), "heading drift (deg)", 1.0), Some(true));
    assert_eq!(pass(&drift(sd + 10.1), "heading drift (deg)", 1.0), Some(false));
    let back = |v: f64| with(&move |q: &mut Quality| q.backward_root_fraction = v);
    let sb = source.backward_root_fraction;
    assert_eq!(pass(&back(sb + 0.04), "backward root fraction", 1.0), Some(true));
    assert_eq!(pass(&back(sb + 0.06), "backward root fraction", 1.0), Some(false));
    let tempo = |v: f64| with(&move |q: &mut Quality| q.tempo = v);
    assert_eq!(pass(&tempo(0.9), "tempo", 1.0), Some(true));
    assert_eq!(pass(&tempo(1.1), "tempo", 1.0), Some(true));
    assert_eq!(pass(&tempo(0.89), "tempo", 1.0), Some(false));
    assert_eq!(pass(&tempo(1.11), "tempo", 1.0), Some(false));
    let cov = |v: f64| with(&move |q: &mut Quality| q.coverage = v);
    assert_eq!(pass(&cov(0.59), "coverage", 20.0), Some(false));
    assert_eq!(pass(&cov(0.6), "coverage", 20.0), Some(true));
    // From 5x less the 2% a length may be short.
    assert_eq!(pass(&cov(0.1), "coverage", 4.89), None);
    assert_eq!(pass(&cov(0.1), "coverage", 4.9), Some(false));
    // The checks carry both values and the rule as text.
    let v = verdict(&mean(2.0), &source, 1.0);
    let c = v.iter().find(|c| c.figure == "discontinuity mean").unwrap();
    assert_eq!(c.limit, "<= 1.3 x source");
    assert_eq!((c.value, c.source), (Some(2.0 * dm), Some(dm)));
    let json = serde_json::to_value(&v).unwrap();
    assert_eq!(json[4]["figure"], "discontinuity mean");
    assert_eq!(json[4]["pass"], false);
}

// ---------- the source at the played frames ----------

#[test]
fn the_source_at_the_played_frames_counts_copied_steps_only_as_often_as_played() {
    let m = two_halves();
    let (_, joints) = lee_joints(&m.skeleton).unwrap();
    let steps = frame_steps(&m, &joints, &clip_ranges(&m));
    let unit = median(steps.iter().flatten().copied().collect());
    // Frames 0..50, a jump to 150..200, then 180..200 again: copied steps 0..49, 150..199
    // and 180..199; the jumps 49 -> 150 and 199 -> 180 count nothing.
    let frames: Vec<usize> = (0..50).chain(150..200).chain(180..200).collect();
    let out = replay(&m, &frames);
    let q = quality(&out, Some(&frames), &m, &QualitySettings::default()).unwrap();
    let played: Vec<f64> =
        (0..49).chain(150..199).chain(180..199).map(|f| steps[f].unwrap() / unit).collect();
    let p = q.played_source.clone().unwrap();
    assert!((p.discontinuity_mean - mean(&played)).abs() < 1e-12, "{p:?}");
    // The flip at 119 -> 120 is not played: the baseline is the calm steps' (near 1), while
    // the clip's own mean includes the flip.
    let whole = score(&m);
    assert!(p.discontinuity_mean < whole.discontinuity_mean, "{p:?} {whole:?}");
    let backward = backward_root_frames(&m);
    let expect = frames.iter().filter(|&&f| backward[f]).count() as f64 / frames.len() as f64;
    assert_eq!(p.backward_root_fraction, expect);

    // Playing the flip makes the baseline the flip's: the verdict then judges the output by
    // what it added, and says which baseline it used.
    let through: Vec<usize> = (100..140).collect();
    let out = replay(&m, &through);
    let q = quality(&out, Some(&through), &m, &QualitySettings::default()).unwrap();
    let p = q.played_source.clone().unwrap();
    let expect: Vec<f64> = (100..139).map(|f| steps[f].unwrap() / unit).collect();
    assert!((p.discontinuity_mean - mean(&expect)).abs() < 1e-12);
    assert!(p.discontinuity_mean > whole.discontinuity_mean);
    let v = verdict(&q, &whole, 1.0);
    let disc = v.iter().find(|c| c.figure == "discontinuity mean").unwrap();
    assert_eq!(disc.source, Some(p.discontinuity_mean));
    assert!(disc.limit.ends_with("source at the played frames"), "{}", disc.limit);
    let max = v.iter().find(|c| c.figure == "discontinuity max").unwrap();
    assert_eq!(max.source, Some(whole.discontinuity_max));
}

#[test]
fn no_played_baseline_without_copied_steps_or_for_the_source_itself() {
    let m = two_halves();
    assert_eq!(score(&m).played_source, None);
    let all = (0..m.frames).collect::<Vec<_>>();
    assert_eq!(
        quality(&m, Some(&all), &m, &QualitySettings::default()).unwrap().played_source,
        None
    );
    // Every step a jump.
    let frames: Vec<usize> = (0..20).map(|i| (i * 7) % m.frames).collect();
    let out = replay(&m, &frames);
    let q = quality(&out, Some(&frames), &m, &QualitySettings::default()).unwrap();
    assert_eq!(q.played_source, None);
    let v = verdict(&q, &score(&m), 1.0);
    let disc = v.iter().find(|c| c.figure == "discontinuity mean").unwrap();
    assert!(disc.limit.ends_with("x source"), "{}", disc.limit);
}

/// The root turning about the vertical at a constant rate, `degrees` over `n` frames.
fn turning_evenly(degrees: f64, n: usize) -> Motion {
    let frames = (0..n)
        .map(|t| {
            let mut r = pose(t);
            r[0] = axis_angle([0.0, 1.0, 0.0], degrees * t as f64 / n as f64);
            ([0.0, 90.0, 0.0], r)
        })
        .collect();
    clip(skeleton(["lFoot", "rFoot"]), frames)
}

#[test]
fn the_played_heading_drift_is_the_turning_of_the_played_material() {
    // 2 s at 120 Hz turning 90 degrees; the drift windows are the first and last 0.5 s.
    let m = turning_evenly(90.0, 240);
    // A verbatim section: the played drift is the output's own.
    let section: Vec<usize> = (0..180).collect();
    let out = replay(&m, &section);
    let q = quality(&out, Some(&section), &m, &QualitySettings::default()).unwrap();
    let p = q.played_source.clone().unwrap();
    assert!((p.heading_drift_degrees - q.heading_drift_degrees).abs() < 1e-9, "{p:?}");
    assert!((q.heading_drift_degrees - 90.0 * 120.0 / 240.0).abs() < 1e-6, "{q:?}");
    // Two segments with a jump between them (89 -> 150): the output's last 0.5 s faces as
    // source frames 180..240 do, 67.5 degrees from its first; the played material turns one
    // step of 0.375 degrees less per output step, and not at all over the jump: 119 steps,
    // 44.625 degrees.
    let jumped: Vec<usize> = (0..90).chain(150..240).collect();
    let out = replay(&m, &jumped);
    let q = quality(&out, Some(&jumped), &m, &QualitySettings::default()).unwrap();
    let p = q.played_source.clone().unwrap();
    assert!((q.heading_drift_degrees - 67.5).abs() < 1e-6, "{q:?}");
    assert!((p.heading_drift_degrees - 44.625).abs() < 1e-6, "{p:?}");
    // The verdict holds an output no longer than its source to the played drift, a longer one
    // to the clip's own.
    let whole = score(&m);
    let limit = |ratio: f64| {
        let v = verdict(&q, &whole, ratio);
        let c = v.into_iter().find(|c| c.figure == "heading drift (deg)").unwrap();
        (c.source, c.limit)
    };
    assert_eq!(
        limit(0.75),
        (Some(p.heading_drift_degrees), "<= source at the played frames + 10".into())
    );
    assert_eq!(limit(2.0), (Some(whole.heading_drift_degrees), "<= source + 10".into()));
}

/// The words of each refusal (issue 13: every message read by a test).
#[test]
fn each_refusal_reads_as_it_should() {
    let m = travelling(0.0, [0.0, 0.0, 10.0], 10);
    let d = QualitySettings::default();
    let msg = |out: &Motion, src: Option<&[usize]>, reference: &Motion, s: &QualitySettings| {
        quality(out, src, reference, s).unwrap_err().to_string()
    };
    let nan = QualitySettings { foot_height: Some(-1.0), ..d.clone() };
    assert_eq!(msg(&m, None, &m, &nan), "foot height must be a finite number >= 0, not -1");
    assert_eq!(
        msg(&m, Some(&[0, 1]), &m, &d),
        "2 source frame numbers were given for 10 output frames"
    );
    let one = travelling(0.0, [0.0, 0.0, 10.0], 1);
    assert_eq!(
        msg(&m, None, &one, &d),
        "the reference clip has 1 frame(s); the quality figures need at least 2"
    );
    let still = clip(
        skeleton(["lFoot", "rFoot"]),
        (0..5).map(|_| ([0.0, 90.0, 0.0], vec![quat::IDENTITY; JOINTS])).collect(),
    );
    assert_eq!(
        msg(&still, None, &still, &d),
        "the reference clip does not move (its median frame-to-frame distance is 0), so the \
         discontinuity has no unit"
    );
    // An output that turns, played from reference frames where no joint turns (the
    // reference turns only from frame 3 on).
    let frame = |t: usize| if t < 3 { vec![quat::IDENTITY; JOINTS] } else { pose(t) };
    let reference = clip(
        skeleton(["lFoot", "rFoot"]),
        (0..5).map(|t| ([t as f64, 90.0, 0.0], frame(t))).collect(),
    );
    let turning = clip(
        skeleton(["lFoot", "rFoot"]),
        (0..5).map(|t| ([t as f64, 90.0, 0.0], pose(t))).collect(),
    );
    assert_eq!(
        msg(&turning, Some(&[0, 1, 0, 1, 0]), &reference, &d),
        "no joint of the reference clip rotates (its mean frame-to-frame joint rotation is 0), \
         so the tempo has no unit"
    );
    let mut broken = m.clone();
    broken.root_positions[3][1] = f64::INFINITY;
    let e = msg(&broken, None, &m, &d);
    assert!(
        e.starts_with("the output clip is not a consistent motion: frame 3: root position"),
        "{e}"
    );
    let other =
        clip(skeleton(["lToe", "rToe"]), (0..5).map(|t| ([0.0, 90.0, 0.0], pose(t))).collect());
    let e = msg(&m, None, &other, &d);
    assert!(e.starts_with("the output and reference skeletons differ ("), "{e}");
}

// ---------- the floor, clip boundaries, and a verbatim section against its baseline ----------

#[test]
fn feet_gliding_up_a_slope_stay_in_contact_on_the_local_floor() {
    // The root rises 0.03 H a second for 3 s (0.09 H in all, beyond the 0.05 H contact band
    // above the clip's lowest foot) while it accelerates along Z: both feet stand on a sloped
    // floor and glide with it. Every step is a contact, so the skate is the mean horizontal
    // speed over all steps, (z_last - z_0) / duration; against the clip's lowest foot only
    // the slow first second would count.
    let (n, rise, a) = (361, 0.03 * H, 20.0);
    let z = |t: usize| a * (t as f64 * DT).powi(2);
    let frames =
        (0..n).map(|t| ([0.0, 90.0 + rise * t as f64 * DT, z(t)], pose(t))).collect::<Vec<_>>();
    let m = clip(skeleton(["lFoot", "rFoot"]), frames);
    let expect = (z(n - 1) - z(0)) / ((n - 1) as f64 * DT) / H;
    let skate = score(&m).foot_skate.unwrap();
    assert!((skate - expect).abs() < 1e-9, "{skate} against {expect}");
}

/// A library of two clips of `travelling` forward motion, the second starting again where
/// the first started (its root jumps back across the boundary).
fn two_walks() -> Motion {
    let one = travelling(0.0, [0.0, 0.0, 50.0], 40);
    let frames: Vec<usize> = (0..40).chain(0..40).collect();
    let mut m = replay(&one, &frames);
    m.clip_starts = vec![0, 40];
    m
}

#[test]
fn no_figure_is_taken_across_a_clip_boundary() {
    // Feet on the floor gliding at 50 units/s, then back 1.6 s of travel at the boundary:
    // a step across it would count a contact at 120 times that speed and a backward root.
    let m = two_walks();
    let q = score(&m);
    assert!((q.foot_skate.unwrap() - 50.0 / H).abs() < 1e-9, "{q:?}");
    assert_eq!(q.backward_root_fraction, 0.0);
}

#[test]
fn a_verbatim_section_scores_exactly_as_its_played_baseline() {
    // The played baseline is the output's own figures on the source's frames, so a section
    // copied verbatim has exactly them: on a synthetic clip with a flip, a library, and every
    // clip in ../shared, sections at the start, middle and end (most miss the clip's lowest
    // foot, so a floor of their own would differ from the source's).
    let same = |name: &str, out: &Motion, frames: &[usize], source: &Motion| {
        let q = quality(out, Some(frames), source, &QualitySettings::default()).unwrap();
        let p = q.played_source.clone().unwrap();
        let close = |a: f64, b: f64| (a - b).abs() <= 1e-9 * (1.0 + b.abs());
        assert!(close(q.discontinuity_mean, p.discontinuity_mean), "{name}: {q:?}");
        assert!(close(q.backward_root_fraction, p.backward_root_fraction), "{name}: {q:?}");
        assert!(close(q.heading_drift_degrees, p.heading_drift_degrees), "{name}: {q:?}");
        match (q.foot_skate, p.foot_skate) {
            (Some(a), Some(b)) => assert!(close(a, b), "{name}: skate {a} against {b}"),
            (a, b) => assert_eq!(a, b, "{name}"),
        }
        assert_eq!(q.jumps, Some(0));
    };
    let sections = |n: usize| [(0, n / 3), (n / 3, 2 * n / 3), (n / 2, n)];
    for (name, m) in [("two halves", two_halves()), ("two walks", two_walks())] {
        for (a, b) in sections(m.frames) {
            let b = clip_ranges(&m).iter().find(|r| r.0 <= a && a < r.1).map_or(b, |r| b.min(r.1));
            let frames: Vec<usize> = (a..b).collect();
            same(&format!("{name} {a}..{b}"), &replay(&m, &frames), &frames, &m);
        }
    }
    let dir = std::path::PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../../../shared/mocap/cmu/bvh"
    ));
    let Some(_) = shared_clip("16_15.bvh") else { return };
    let mut names: Vec<String> = std::fs::read_dir(&dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .filter(|n| n.ends_with(".bvh"))
        .collect();
    names.sort();
    assert!(names.len() >= 30, "{names:?}");
    for name in names {
        let m = shared_clip(&name).unwrap();
        for (a, b) in sections(m.frames) {
            let frames: Vec<usize> = (a..b).collect();
            same(&format!("{name} {a}..{b}"), &replay(&m, &frames), &frames, &m);
        }
    }
}
