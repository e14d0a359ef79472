#![allow(clippy::unwrap_used, clippy::needless_range_loop)]

use super::*;
use reseq_artifacts::{Channel, Joint, Skeleton};

use Channel::{Xposition, Xrotation, Yposition, Yrotation, Zposition, Zrotation};

/// Root (positions, then Y X Z rotations) and one leg (Z X Y rotations). Row layout:
/// `[x, y, z, ry, rx, rz, leg_z, leg_x, leg_y]`.
fn skeleton() -> Skeleton {
    Skeleton {
        joints: vec![
            Joint {
                name: "hips".into(),
                parent: None,
                offset: [0.0; 3],
                channels: vec![Xposition, Yposition, Zposition, Yrotation, Xrotation, Zrotation],
                end_site: None,
            },
            Joint {
                name: "leg".into(),
                parent: Some(0),
                offset: [0.0, -10.0, 0.0],
                channels: vec![Zrotation, Xrotation, Yrotation],
                end_site: Some([0.0, -10.0, 0.0]),
            },
        ],
    }
}

const LEG_Z: usize = 6;

/// A Motion from channel rows, with rotations and root positions as the parser makes them.
fn motion(rows: &[[f64; 9]], clip_starts: Vec<usize>) -> Motion {
    let skeleton = skeleton();
    let offsets = skeleton.channel_offsets();
    let mut rotations: Vec<Quat> = Vec::new();
    for (f, row) in rows.iter().enumerate() {
        for (j, joint) in skeleton.joints.iter().enumerate() {
            let at = offsets[j];
            let mut q = joint_rotation(&joint.channels, &row[at..at + joint.channels.len()]);
            if f > 0 && quat::dot(rotations[(f - 1) * 2 + j], q) < 0.0 {
                q = quat::neg(q);
            }
            rotations.push(q);
        }
    }
    Motion {
        sources: vec!["synthetic".into()],
        skeleton,
        frame_time: 1.0 / 30.0,
        frames: rows.len(),
        channels: rows.iter().flatten().copied().collect(),
        value_text: Default::default(),
        rotations,
        root_positions: rows.iter().map(|r| [r[0], r[1], r[2]]).collect(),
        height: 20.0,
        clip_starts,
        source_frames: (0..rows.len()).collect(),
        lead_in_dropped: vec![0],
        every: 1,
        up: reseq_artifacts::Up::Y,
        up_given: false,
    }
}

fn path(frames: Vec<usize>, total_frames: usize) -> Path {
    Path { frames, waypoints: vec![], cost: 0.0, jumps: 0, total_frames, notes: vec![] }
}

fn settings(root: RootMode, blend: Blend, blend_window: f64) -> PostSettings {
    PostSettings { root, blend, blend_window, heading: Heading::Free, foot_lock: false }
}

fn all_settings() -> Vec<PostSettings> {
    let mut out = Vec::new();
    for root in [RootMode::Source, RootMode::Reintegrate] {
        for blend in [Blend::None, Blend::Inertialize, Blend::Crossfade] {
            for w in [0.2, 1.0] {
                out.push(settings(root, blend, w));
            }
        }
    }
    out
}

/// A wobbly walk along the heading (yaw 30 degrees plus a sway).
fn walk(n: usize) -> Vec<[f64; 9]> {
    (0..n)
        .map(|f| {
            let t = f as f64;
            [
                3.0 + 0.75 * t,
                30.0 + (t / 3.0).sin(),
                -2.0 + 1.3 * t,
                30.0 + 5.0 * (t / 5.0).sin(),
                3.0 * (t / 2.0).sin(),
                2.0 * (t / 4.0).cos(),
                40.0 * (t / 4.0).sin(),
                10.0 * (t / 3.0).cos(),
                -5.0,
            ]
        })
        .collect()
}

fn row(m: &Motion, t: usize) -> &[f64] {
    m.channel_row(t)
}

fn bits(v: &[f64]) -> Vec<u64> {
    v.iter().map(|x| x.to_bits()).collect()
}

#[test]
fn the_identity_resequence_is_unchanged_bit_for_bit() {
    let src = motion(&walk(40), vec![0]);
    let two_clips = motion(&walk(40), vec![0, 20]);
    let cases = [
        (&src, (0..40).collect::<Vec<_>>()),
        (&src, (5..=30).collect()),
        (&two_clips, (2..=15).collect()),
        (&two_clips, (22..=39).collect()),
    ];
    for (m, frames) in cases {
        for s in all_settings() {
            let out = postprocess(m, &path(frames.clone(), m.frames), &s).unwrap();
            assert_eq!(out.frames, frames.len());
            out.validate().unwrap();
            for (t, &f) in frames.iter().enumerate() {
                assert_eq!(bits(row(&out, t)), bits(row(m, f)), "{s:?} frame {t}");
                assert_eq!(out.root_positions[t], m.root_positions[f]);
                for j in 0..2 {
                    assert_eq!(out.rotation(t, j), m.rotation(f, j), "{s:?} frame {t} joint {j}");
                }
            }
            assert_eq!(out.source_frames, frames);
            assert_eq!(out.clip_starts, vec![0]);
            assert_eq!((out.frame_time, out.height), (m.frame_time, m.height));
        }
    }
    // Crossing a clip boundary is a jump: with a post-process on, the rows change.
    let frames: Vec<usize> = (15..=25).collect();
    let s = settings(RootMode::Reintegrate, Blend::None, 0.2);
    let out = postprocess(&two_clips, &path(frames, 40), &s).unwrap();
    assert_ne!(bits(row(&out, 6)), bits(row(&two_clips, 21)));
}

fn heading_dir(psi_degrees: f64) -> [f64; 3] {
    let p = psi_degrees.to_radians();
    [p.sin(), 0.0, p.cos()]
}

/// A walk at constant speed `v` along its heading, which turns `turn` degrees per frame from
/// `psi0`; the root pitches back and forth (pitch does not change the heading).
fn heading_walk(n: usize, psi0: f64, turn: f64, v: f64) -> Vec<[f64; 9]> {
    let mut pos = [10.0, 35.0, -4.0];
    (0..n)
        .map(|f| {
            let t = f as f64;
            let psi = psi0 + turn * t;
            let row = [
                pos[0],
                35.0 + (t / 2.0).sin(),
                pos[2],
                psi,
                4.0 * t.sin(),
                0.0,
                30.0 * (t / 3.0).sin(),
                5.0,
                0.0,
            ];
            let d = heading_dir(psi);
            pos = [pos[0] + v * d[0], pos[1], pos[2] + v * d[2]];
            row
        })
        .collect()
}

fn planar_step(m: &Motion, t: usize) -> [f64; 2] {
    let (a, b) = (m.root_positions[t - 1], m.root_positions[t]);
    [b[0] - a[0], b[2] - a[2]]
}

#[test]
fn a_straight_walk_stays_straight_and_keeps_its_speed_when_reordered() {
    let (v, psi) = (2.0, 30.0);
    let src = motion(&heading_walk(30, psi, 0.0, v), vec![0]);
    // Jumps back and forth, and one from the clip's last frame (backward difference).
    let frames: Vec<usize> =
        (0..=14).chain(5..=19).chain(2..=11).chain(25..=29).chain(3..=8).collect();
    let p = path(frames.clone(), 30);
    let d = heading_dir(psi);
    let on_line = |m: &Motion| {
        (1..m.frames).all(|t| {
            let s = planar_step(m, t);
            (s[0] - v * d[0]).abs() < 1e-9 && (s[1] - v * d[2]).abs() < 1e-9
        })
    };
    // Without re-integration the root slides back at every jump.
    let plain = postprocess(&src, &p, &settings(RootMode::Source, Blend::None, 0.2)).unwrap();
    assert!(!on_line(&plain));
    for blend in [Blend::None, Blend::Inertialize, Blend::Crossfade] {
        let out = postprocess(&src, &p, &settings(RootMode::Reintegrate, blend, 0.2)).unwrap();
        assert!(on_line(&out), "{blend:?}: the reintegrated walk leaves its line");
        for (t, &f) in frames.iter().enumerate() {
            // Heading as in the source.
            assert!((quat::yaw(out.rotation(t, 0)) - psi.to_radians()).abs() < 1e-9);
            if blend == Blend::None {
                // Height from the source frame (a blend also smooths the height).
                assert!((out.root_positions[t][1] - src.root_positions[f][1]).abs() < 1e-9);
                // The whole pose but the floor position is the source frame's.
                for k in 3..9 {
                    assert!((row(&out, t)[k] - row(&src, f)[k]).abs() < 1e-9, "t {t} k {k}");
                }
            }
        }
        // It starts at the first output frame's source pose, copied.
        assert_eq!(bits(row(&out, 0)), bits(row(&src, 0)));
    }
}

#[test]
fn a_turning_walk_keeps_its_speed_and_turn_rate_when_reordered() {
    let (v, turn) = (1.5, 3.0);
    let src = motion(&heading_walk(30, 10.0, turn, v), vec![0]);
    let frames: Vec<usize> = (0..=9).chain(20..=28).chain(5..=14).collect();
    let s = settings(RootMode::Reintegrate, Blend::None, 0.2);
    let out = postprocess(&src, &path(frames.clone(), 30), &s).unwrap();
    let angle = |s: [f64; 2]| s[0].atan2(s[1]).to_degrees();
    for t in 1..out.frames {
        let step = planar_step(&out, t);
        assert!((step[0].hypot(step[1]) - v).abs() < 1e-9, "speed at {t}");
        // The step leaving output frame t-1 points along the output heading there.
        let heading = quat::yaw(out.rotation(t - 1, 0)).to_degrees();
        assert!((wrap((angle(step) - heading).to_radians())).abs() < 1e-9, "direction at {t}");
        if t >= 2 {
            let turned = angle(step) - angle(planar_step(&out, t - 1));
            assert!((turned - turn).abs() < 1e-9, "turn at {t}: {turned}");
        }
    }
    // The heading keeps turning through the jumps: 10 + 3t degrees at output frame t.
    for t in 0..out.frames {
        let expect = (10.0 + turn * t as f64).to_radians();
        assert!(wrap(quat::yaw(out.rotation(t, 0)) - expect).abs() < 1e-9, "heading at {t}");
    }
}

/// The leg turns 2 degrees a frame up to frame 50 and 1 degree a frame after; the root
/// moves 1 unit a frame along X.
fn two_speeds(n: usize) -> Vec<[f64; 9]> {
    (0..n)
        .map(|f| {
            let t = f as f64;
            let a = if f < 50 { 2.0 * t } else { 100.0 + (t - 50.0) };
            [t, 30.0, 0.0, 0.0, 0.0, 0.0, a, 0.0, 0.0]
        })
        .collect()
}

#[test]
fn an_inertialized_jump_is_smooth_and_reaches_the_target_exactly() {
    let src = motion(&two_speeds(100), vec![0]);
    let frames: Vec<usize> = (0..=20).chain(60..=99).collect();
    let p = path(frames.clone(), 100);
    let leg = |m: &Motion| (0..m.frames).map(|t| row(m, t)[LEG_Z]).collect::<Vec<_>>();
    let steps = |a: &[f64]| a.windows(2).map(|w| w[1] - w[0]).collect::<Vec<_>>();

    let plain = leg(&postprocess(&src, &p, &settings(RootMode::Source, Blend::None, 1.0)).unwrap());
    assert_eq!(steps(&plain)[20], 70.0); // 40 -> 110 degrees at the jump

    let out = postprocess(&src, &p, &settings(RootMode::Source, Blend::Inertialize, 1.0)).unwrap();
    let a = leg(&out);
    let d = steps(&a);
    // Value: the jump frame is the frame the source was heading to (frame 21, 42 degrees).
    assert!((a[21] - 42.0).abs() < 1e-9, "{}", a[21]);
    assert!((out.root_positions[21][0] - 21.0).abs() < 1e-9);
    // First derivative: the steps into the jump frame (d[20]) and out of it (d[21]) match
    // the 2-degree pre-jump step (without blending d[20] is 70); later steps grow smoothly as
    // the 68-degree offset decays (bounded below).
    for k in 19..=21 {
        assert!((d[k] - 2.0).abs() < 0.05, "step {k}: {}", d[k]);
    }
    let dx: Vec<f64> = (1..out.frames).map(|t| planar_step(&out, t)[0]).collect();
    for k in 19..=21 {
        assert!((dx[k] - 1.0).abs() < 0.05, "root step {k}: {}", dx[k]);
    }
    // Smooth over the whole window: bounded steps and second differences.
    assert!(d.iter().all(|s| s.abs() < 6.0), "{d:?}");
    assert!(d.windows(2).all(|w| (w[1] - w[0]).abs() < 1.0), "{d:?}");
    // The window is 30 frames: from output frame 21 + 30 on, exactly the target rows.
    for t in 51..out.frames {
        assert_eq!(bits(row(&out, t)), bits(row(&src, frames[t])), "frame {t}");
        assert_eq!(out.rotation(t, 1), src.rotation(frames[t], 1));
    }
    assert_ne!(bits(row(&out, 50)), bits(row(&src, frames[50])));
    // Before the jump nothing changed.
    for t in 0..=20 {
        assert_eq!(bits(row(&out, t)), bits(row(&src, t)));
    }
}

#[test]
fn an_inertialized_jump_from_a_clips_end_heads_to_the_extrapolated_frame() {
    // Two clips of 50 frames; the first clip's leg turns 2 degrees a frame.
    let src = motion(&two_speeds(100), vec![0, 50]);
    let frames: Vec<usize> = (40..=49).chain(10..=40).collect();
    let out =
        postprocess(&src, &path(frames, 100), &settings(RootMode::Source, Blend::Inertialize, 0.5))
            .unwrap();
    // Frame "50" of the first clip, extrapolated: 100 degrees, root at x = 50.
    assert!((row(&out, 10)[LEG_Z] - 100.0).abs() < 1e-9);
    assert!((out.root_positions[10][0] - 50.0).abs() < 1e-9);
}

#[test]
fn crossfade_endpoints_are_the_two_clips() {
    let src = motion(&two_speeds(100), vec![0]);
    let frames: Vec<usize> = (0..=20).chain(60..=99).collect();
    let s = settings(RootMode::Source, Blend::Crossfade, 0.2); // 6 frames
    let out = postprocess(&src, &path(frames.clone(), 100), &s).unwrap();
    // First blended frame: the old clip's next frame (21: 42 degrees, x = 21).
    assert!((row(&out, 21)[LEG_Z] - 42.0).abs() < 1e-9);
    assert!((out.root_positions[21][0] - 21.0).abs() < 1e-9);
    // Half way (3 frames on, weight 1/2): between old frame 24 (48) and new frame 63 (113).
    assert!((row(&out, 24)[LEG_Z] - 80.5).abs() < 1e-9, "{}", row(&out, 24)[LEG_Z]);
    assert!((out.root_positions[24][0] - 43.5).abs() < 1e-9);
    // From the end of the window on: the new clip, exactly.
    for t in 27..out.frames {
        assert_eq!(bits(row(&out, t)), bits(row(&src, frames[t])), "frame {t}");
    }
    assert_ne!(bits(row(&out, 26)), bits(row(&src, frames[26])));

    // From a clip's last frame the old clip is extrapolated (2 degrees a frame past 49).
    let src = motion(&two_speeds(100), vec![0, 50]);
    let frames: Vec<usize> = (40..=49).chain(10..=40).collect();
    let out = postprocess(&src, &path(frames, 100), &s).unwrap();
    assert!((row(&out, 10)[LEG_Z] - 100.0).abs() < 1e-9);
    assert!((out.root_positions[10][0] - 50.0).abs() < 1e-9);
}

#[test]
fn many_close_jumps_stay_finite_and_continuous() {
    let src = motion(&walk(60), vec![0, 30]);
    // A jump every 3 frames, so each blend starts inside the previous one.
    let frames: Vec<usize> = (0..20)
        .flat_map(|k| {
            let f = (k * 7) % 55;
            [f, f + 1, f + 2]
        })
        .collect();
    for s in all_settings() {
        let out = postprocess(&src, &path(frames.clone(), 60), &s).unwrap();
        out.validate().unwrap();
        assert!(out.channels.iter().all(|v| v.is_finite()));
        // Euler angles stay continuous (no 360-degree wraps) frame to frame.
        for t in 1..out.frames {
            for k in 3..9 {
                let step = (row(&out, t)[k] - row(&out, t - 1)[k]).abs();
                assert!(step < 180.0, "{s:?}: channel {k} jumps {step} at {t}");
            }
        }
    }
}

#[test]
fn yaw_is_the_twist_about_world_y() {
    for psi in [-170.0_f64, -30.0, 0.0, 45.0, 120.0] {
        for swing in [[1.0, 0.0, 0.0], [0.0, 0.0, 1.0], [0.6, 0.0, 0.8]] {
            let q = quat::mul(yaw_quat(psi.to_radians()), quat::from_axis_angle(swing, 0.4));
            assert!(wrap(quat::yaw(q) - psi.to_radians()).abs() < 1e-12, "{psi} {swing:?}");
        }
    }
    assert_eq!(wrap(3.0 * std::f64::consts::PI), std::f64::consts::PI);
}

#[test]
fn bad_input_is_refused() {
    let src = motion(&walk(10), vec![0]);
    let s = PostSettings::default();
    for w in [-0.1, f64::NAN, f64::INFINITY] {
        let s = PostSettings { blend_window: w, ..PostSettings::default() };
        let err = postprocess(&src, &path(vec![0, 1], 10), &s).unwrap_err();
        assert!(matches!(err, PostError::Setting(_)), "{err}");
    }
    let err = postprocess(&src, &path(vec![], 10), &s).unwrap_err();
    assert!(matches!(err, PostError::EmptyPath));
    let err = postprocess(&src, &path(vec![0], 12), &s).unwrap_err();
    assert!(err.to_string().contains("12 motion frames but the motion has 10"), "{err}");
    let err = postprocess(&src, &path(vec![0, 10], 10), &s).unwrap_err();
    assert!(matches!(err, PostError::FrameOutOfRange { frame: 10, frames: 10 }));
    let mut broken = src.clone();
    broken.rotations.pop();
    let err = postprocess(&broken, &path(vec![0], 10), &s).unwrap_err();
    assert!(matches!(err, PostError::BadMotion(_)));
}

/// The words of each refusal (issue 13: every message read by a test).
#[test]
fn each_refusal_reads_as_it_should() {
    let src = motion(&walk(10), vec![0]);
    let s = PostSettings::default();
    let msg =
        |m: &Motion, p: &Path, s: &PostSettings| postprocess(m, p, s).unwrap_err().to_string();
    let w = PostSettings { blend_window: -0.1, ..PostSettings::default() };
    assert_eq!(
        msg(&src, &path(vec![0, 1], 10), &w),
        "invalid setting: blend_window must be a finite number >= 0, not -0.1"
    );
    assert_eq!(msg(&src, &path(vec![], 10), &s), "the path has no frames");
    assert_eq!(
        msg(&src, &path(vec![0, 10], 10), &s),
        "path frame 10 is past the motion's 10 frames"
    );
    let mut broken = src.clone();
    broken.rotations.pop();
    let e = msg(&broken, &path(vec![0], 10), &s);
    assert!(e.starts_with("the source motion is inconsistent: "), "{e}");
    // Finite root positions whose steps overflow: the re-integrated root is not finite.
    let mut rows = walk(10);
    for (f, r) in rows.iter_mut().enumerate() {
        r[0] = if f.is_multiple_of(2) { -1e308 } else { 1e308 };
    }
    let huge = motion(&rows, vec![0]);
    for s in all_settings().into_iter().filter(|s| s.root == RootMode::Reintegrate) {
        for heading in [Heading::Free, Heading::MatchSource] {
            let s = PostSettings { heading, ..s.clone() };
            let e = msg(&huge, &path(vec![0, 1, 2, 7, 8], 10), &s);
            let frame = e
                .strip_prefix("output frame ")
                .and_then(|r| {
                    r.strip_suffix(" has a non-finite channel value (source values too large)")
                })
                .and_then(|f| f.parse::<usize>().ok());
            assert!(frame.is_some_and(|f| f < 5), "{s:?}: {e}");
        }
    }
}

#[test]
fn header_records_every_setting() {
    let h = header(&settings(RootMode::Reintegrate, Blend::Crossfade, 0.25));
    assert_eq!(h.kind, ArtifactKind::Motion);
    assert_eq!(h.producer, "reseq-postprocess");
    let get = |k: &str| h.settings.get(k).unwrap().as_str();
    assert_eq!(
        (get("root"), get("blend"), get("blend_window")),
        ("reintegrate", "crossfade", "0.25")
    );
    assert!(PostSettings::default().is_off());
    assert_eq!(PostSettings::default().blend_window, 0.2);
    assert_eq!(get("foot_lock"), "false");
    let on = PostSettings { blend: Blend::Inertialize, ..PostSettings::default() };
    assert!(on.foot_lock);
    let h = header(&on);
    assert_eq!(h.settings.get("foot_lock").map(String::as_str), Some("true"));
    assert_eq!(h.settings.get("heading").map(String::as_str), Some("match-source"));
    assert_eq!(h.settings.len(), 5, "every field: {:?}", h.settings);
}

/// The turn (radians) between two rotations.
fn turn(a: Quat, b: Quat) -> f64 {
    2.0 * quat::dot(a, b).abs().min(1.0).acos()
}

/// The signed turn (degrees) of the leg about its Z axis from output frame `t - 1` to `t`
/// (for a leg that only turns about Z).
fn leg_z_step(m: &Motion, t: usize) -> f64 {
    let r = quat::fold(quat::relative(m.rotation(t - 1, 1), m.rotation(t, 1)));
    (2.0 * r[3].atan2(r[0])).to_degrees()
}

#[test]
fn rotvec_near_picks_the_branch_nearest_the_reference() {
    let z = [0.0, 0.0, 1.0];
    let d = |v: [f64; 3]| v.map(f64::to_degrees);
    let q = quat::from_axis_angle(z, 179f64.to_radians());
    let close = |a: [f64; 3], b: [f64; 3]| (0..3).all(|i| (a[i] - b[i]).abs() < 1e-9);
    // Shortest arc +179; nearest -179 (about z) is -181; nearest +170 stays +179.
    assert!(close(d(rotvec(q)), [0.0, 0.0, 179.0]), "{:?}", d(rotvec(q)));
    let near = [0.0, 0.0, (-179f64).to_radians()];
    assert!(close(d(rotvec_near(q, near)), [0.0, 0.0, -181.0]));
    assert!(close(d(rotvec_near(q, [0.0, 0.0, 170f64.to_radians()])), [0.0, 0.0, 179.0]));
    // No turn stays zero whatever the reference.
    assert_eq!(rotvec_near(quat::IDENTITY, [0.0, 0.0, -3.0]), [0.0; 3]);
}

#[test]
fn an_inertialized_jump_across_a_half_turn_keeps_its_velocity() {
    // The leg turns 4 degrees a frame up to frame 50, then 2 a frame from -97 degrees at
    // frame 60. Jumping from frame 20 (80 degrees) to 60: the offset at the jump, from the
    // target (-97) to the continuation (frame 21, 84), is 181 = -179 degrees on the shortest
    // arc, while the offset a frame earlier, frame 20 against frame 59 (-99), is +179. Their
    // difference must be taken on one branch: -179 - (-181) = 2 degrees a frame (the 4-degree
    // step before the jump less the target's 2), not -358.
    let rows: Vec<[f64; 9]> = (0..100)
        .map(|f| {
            let t = f as f64;
            let a = if f < 50 { 4.0 * t } else { 2.0 * t - 217.0 };
            [t, 30.0, 0.0, 0.0, 0.0, 0.0, a, 0.0, 0.0]
        })
        .collect();
    let src = motion(&rows, vec![0]);
    let frames: Vec<usize> = (0..=20).chain(60..=99).collect();
    let s = settings(RootMode::Source, Blend::Inertialize, 1.0); // 30 frames
    let out = postprocess(&src, &path(frames.clone(), 100), &s).unwrap();
    let d: Vec<f64> = (1..out.frames).map(|t| leg_z_step(&out, t)).collect(); // d[k]: k -> k+1
                                                                              // Value: the jump frame shows the continuation, 84 degrees (Euler continuous from 80).
    assert!((row(&out, 21)[LEG_Z] - 84.0).abs() < 1e-9, "{}", row(&out, 21)[LEG_Z]);
    // First derivative: 4 degrees a frame into the jump frame and out of it (the quintic's
    // first step is v0 H1(1/30) W + x0 (H0(1/30) - 1) = 1.98725 + 0.06303 on top of the
    // target's 2).
    assert!((d[19] - 4.0).abs() < 1e-9 && (d[20] - 4.0).abs() < 1e-9, "{:?}", &d[19..21]);
    assert!((d[21] - 4.05028).abs() < 1e-5, "step out of the jump frame: {}", d[21]);
    // Through the window the leg catches up 179 degrees on top of the target's 2 a frame:
    // every step is at most 2 + 2 + 1.875 * 179 / 30 = 15.2 degrees, the same sign, and the
    // steps change by at most 1.3 degrees a frame (the quintic's acceleration: 179 * 5.77 /
    // 30^2 from x0, and the velocity term's 2 * 4 / 30).
    assert!(d.iter().all(|&s| (0.0..15.2).contains(&s)), "{d:?}");
    assert!(d.windows(2).all(|w| (w[1] - w[0]).abs() < 1.3), "{d:?}");
    let caught_up: f64 = d[21..51].iter().sum::<f64>() - 2.0 * 30.0;
    assert!((caught_up - 179.0).abs() < 1e-6, "{caught_up}");
    // From output frame 21 + 30 on, exactly the target rows; before the jump, the source.
    for t in 51..out.frames {
        assert_eq!(bits(row(&out, t)), bits(row(&src, frames[t])), "frame {t}");
    }
    assert_ne!(bits(row(&out, 50)), bits(row(&src, frames[50])));
    for t in 0..=20 {
        assert_eq!(bits(row(&out, t)), bits(row(&src, t)));
    }
}

/// A clip whose leg keeps turning (4 +- 2.5 degrees a frame about Z, wobbling about X and Y),
/// so frames far apart differ by up to a half turn, while the root walks and turns.
fn spinning_walk(n: usize) -> Vec<[f64; 9]> {
    (0..n)
        .map(|f| {
            let t = f as f64;
            [
                0.5 * t,
                30.0 + (t / 4.0).sin(),
                0.2 * t,
                2.0 * t,
                5.0 * (t / 9.0).sin(),
                0.0,
                4.0 * t + 15.0 * (t / 6.0).sin(),
                20.0 * (t / 7.0).sin(),
                10.0 * (t / 5.0).cos(),
            ]
        })
        .collect()
}

#[test]
fn close_jumps_with_half_turn_offsets_keep_every_step_within_its_bound() {
    // The pattern of the 05_20 defect: a run, then the clip played backwards (a jump every
    // frame: each blend starts from the continuation, so the offset grows by about two source
    // steps a frame and passes a half turn), then several jumps inside one window.
    //
    // Bound. In a blend from output frame s the output is exp(o(e)) * target(t), e = t - s,
    // o(e) = x0 H0(e/W) + v0 W H1(e/W) (zero from e = W on). Rotations are 1-Lipschitz in
    // their rotation vectors and the turn is bi-invariant, so a step turns at most the
    // target's step plus |o(e+1) - o(e)| <= 1.875 |x0| / W + |v0| (max |H0'| = 30/16,
    // max |H1'| = 1); a jump frame shows the continuation, one source step on. |x0| <= pi
    // (shortest arc), and v0 is the rotation-vector difference, on one branch, of two offsets
    // at most two source steps apart (the continuation's step and the target's), with the log
    // map's stretch at most (pi/2 + S) / cos S within a turn of pi + 2S. So with S the
    // joint's largest source step, every output step of that joint is at most
    //   S (1 + 2 (pi/2 + S) / cos S) + 1.875 pi / W.
    let n = 120;
    let sources = [motion(&spinning_walk(n), vec![0]), motion(&spinning_walk(n), vec![0, 70])];
    let largest_step = |m: &Motion, j: usize| -> f64 {
        let ends = m.clip_starts.iter().skip(1).copied().chain([m.frames]);
        let clips: Vec<(usize, usize)> = m.clip_starts.iter().copied().zip(ends).collect();
        clips
            .iter()
            .flat_map(|&(a, b)| (a + 1..b).map(move |f| (f - 1, f)))
            .map(|(a, b)| turn(m.rotation(a, j), m.rotation(b, j)))
            .fold(0.0, f64::max)
    };
    // Every hop target: the offsets at the hops then cover every angle, and where the
    // continuation and the target turn at different speeds, some offset passes the half turn
    // between the frame before a hop and the hop.
    let mut paths: Vec<Vec<usize>> = Vec::new();
    for s in (30..=70).step_by(10) {
        for back in [12, 26] {
            for f in 0..75 {
                // The last hop lands in 70..80, so its run of 40 stays inside the second clip.
                let (g, h) = ((f * 7 + 41) % 75, 70 + f % 10);
                let frames: Vec<usize> = (s - 10..=s)
                    .chain((s - back..s).rev())
                    .chain([f, f + 1, g, g + 1, g + 2, h])
                    .chain(h + 1..h + 40)
                    .collect();
                paths.push(frames);
            }
        }
    }
    let mut largest_offset: f64 = 0.0;
    for src in &sources {
        let limit: Vec<f64> = (0..2)
            .map(|j| {
                let s = largest_step(src, j);
                s * (1.0 + 2.0 * (std::f64::consts::FRAC_PI_2 + s) / s.cos())
            })
            .collect();
        for frames in &paths {
            for root in [RootMode::Source, RootMode::Reintegrate] {
                for w in [0.2, 0.5, 1.0] {
                    let s = settings(root, Blend::Inertialize, w);
                    let out = postprocess(src, &path(frames.clone(), n), &s).unwrap();
                    let spread = 1.875 * std::f64::consts::PI / (w / src.frame_time);
                    for t in 1..out.frames {
                        for j in 0..2 {
                            let step = turn(out.rotation(t - 1, j), out.rotation(t, j));
                            assert!(
                                step <= limit[j] + spread + 1e-9,
                                "{s:?} {frames:?}: joint {j} turns {} degrees at output frame \
                                 {t}, bound {}",
                                step.to_degrees(),
                                (limit[j] + spread).to_degrees()
                            );
                        }
                        let f = frames[t];
                        largest_offset =
                            largest_offset.max(turn(out.rotation(t, 1), src.rotation(f, 1)));
                    }
                    // After the last jump's window: the target rows, exactly.
                    let in_clip = |a: usize, b: usize| b == a + 1 && !src.clip_starts.contains(&b);
                    let last_jump = (1..frames.len())
                        .filter(|&t| !in_clip(frames[t - 1], frames[t]))
                        .max()
                        .unwrap();
                    let over = last_jump + (w / src.frame_time).ceil() as usize;
                    if root == RootMode::Source {
                        assert!(over < out.frames);
                        for t in over..out.frames {
                            assert_eq!(bits(row(&out, t)), bits(row(src, frames[t])));
                        }
                    }
                }
            }
        }
    }
    // The pattern does reach offsets near a half turn (else the test would prove nothing).
    assert!(largest_offset.to_degrees() > 175.0, "{}", largest_offset.to_degrees());
}
